/* local_flow.c - temperature and kinetic stress about the measured flow profile.
 *
 * T and the kinetic stress of temperature.c and stress.c are taken about
 * the imposed profile gamma y (the paper's definition, right for uniform
 * shear).  In a banded state (a crystal plug in a fluid) the flow is not
 * gamma y, and the plug's motion relative to it counts as heat.  Here the
 * reference is the measured profile: gamma y plus, in each of the
 * profile_bins slabs across y, the slab's mean peculiar velocity over the
 * whole measurement,
 *     u_ref(y) = gamma y e_x + du_b,   du_b = S1_b / S0_b,
 * with S0_b the disks counted in slab b over the measured series ticks and
 * S1_b the sum of their peculiar velocities c = (v_x - gamma y, v_y).  Over
 * M ticks with K = sum over ticks of sum_i c_i (x) c_i,
 *     K_local = K - sum_b S1_b (x) S1_b / S0_b
 * is the sum of (c - du_b) (x) (c - du_b): so T_local, N1_local and
 * N1_k_local are functions of block sums, and the block jackknife
 * re-estimates the profile in every jackknife sample.  In uniform shear
 * du_b -> 0 and T_local -> T; within a slab the reference keeps the slope
 * gamma, so a plug's own uniform velocity inside one slab still counts as
 * heat by (gamma h)^2 / 24 per disk at slab height h = 1 / profile_bins.
 * The collisional stress does not depend on the reference: N1_local uses
 * the stress observable's.  Sampled at every series tick while measuring,
 * from the synchronous state, like gamma_cal.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "observe.h"

/* Its block variables, from var0: ticks, K xx xy yy, then per slab S0, S1x, S1y. */
enum { L_M, L_KXX, L_KXY, L_KYY, L_BINS };

typedef struct local_flow {
	int var0, nvar, nb;
	double *pend;         /* the current block's sums (nvar) */
} local_flow;

static int local_flow_nvar(int nb) { return L_BINS + 3 * nb; }

static int local_flow_init(void *self, const obs_run *c, int var0, char *err, size_t errlen)
{
	local_flow *o = self;
	o->var0 = var0;
	o->nb = c->scene->profile_bins;
	o->nvar = local_flow_nvar(o->nb);
	o->pend = calloc((size_t)o->nvar, sizeof(double));
	if (!o->pend) {
		snprintf(err, errlen, "out of memory for %d local-flow variables", o->nvar);
		return -ENOMEM;
	}
	return 0;
}

static void local_flow_done(void *self) { free(((local_flow *)self)->pend); }

/* Add one configuration (positions xy in [-1/2, 1/2)^2, lab velocities v,
 * n disks, shear rate gamma) to the sums p (local_flow_nvar(nb) of them). */
void local_flow_add(double *p, int nb, const double *xy, const double *v, int n, double gamma)
{
	p[L_M] += 1;
	double *bin = p + L_BINS;
	for (int i = 0; i < n; i++) {
		double y = xy[2 * i + 1], cx = v[2 * i] - gamma * y, cy = v[2 * i + 1];
		int b = (int)((y + 0.5) * nb);
		if (b < 0) b = 0;
		if (b >= nb) b = nb - 1;
		p[L_KXX] += cx * cx;
		p[L_KXY] += cx * cy;
		p[L_KYY] += cy * cy;
		bin[3 * b] += 1;
		bin[3 * b + 1] += cx;
		bin[3 * b + 2] += cy;
	}
}

/* K_local (xx, xy, yy) per tick, engine units, from the sums p. */
void local_flow_kinetic(const double *p, int nb, double ret[3])
{
	double k[3] = { p[L_KXX], p[L_KXY], p[L_KYY] };
	const double *bin = p + L_BINS;
	for (int b = 0; b < nb; b++) {
		double s0 = bin[3 * b], sx = bin[3 * b + 1], sy = bin[3 * b + 2];
		if (!(s0 > 0))
			continue;
		k[0] -= sx * sx / s0;
		k[1] -= sx * sy / s0;
		k[2] -= sy * sy / s0;
	}
	for (int q = 0; q < 3; q++)
		ret[q] = k[q] / p[L_M];
}

static void local_flow_tick(void *self, const obs_run *c)
{
	local_flow *o = self;
	if (c->measuring)
		local_flow_add(o->pend, o->nb, c->xy, c->v, c->n, c->scene->shear_rate);
}

static void local_flow_start(void *self, const obs_run *c)
{
	(void)c;
	local_flow *o = self;
	memset(o->pend, 0, sizeof(double) * (size_t)o->nvar);
}

static void local_flow_block(void *self, const obs_run *c, double *x)
{
	local_flow *o = self;
	memcpy(x + o->var0, o->pend, sizeof(double) * (size_t)o->nvar);
	local_flow_start(o, c);
}

static void local_flow_state(void *self, gf_state *st, int active)
{
	local_flow *o = self;
	if (active)
		STATE_ARRAY(st, "obs/local_flow", "pending", GF_FT_F64, o->pend, o->nvar, "",
			    "sums of the current block: ticks, sum c (x) c (xx xy yy), then per slab "
			    "disks, sum c_x, sum c_y (c = v - gamma y e_x, engine units)");
}

static uint64_t local_flow_digest(const void *self, uint64_t h)
{
	const local_flow *o = self;
	return o->pend ? fnv1a(h, o->pend, sizeof(double) * (size_t)o->nvar) : h;
}

static double local_flow_value(const void *self, const obs_run *c, int avg, const double *s)
{
	const local_flow *o = self;
	double k[3], g = c->gs;
	local_flow_kinetic(s + o->var0, o->nb, k);
	if (avg == GF_AVG_T_LOCAL)
		return (k[0] + k[2]) / (2.0 * c->n * c->sigma * c->sigma * g * g);
	/* per tick sum -> rho_p sigma^2 gamma^2 units (box area 1), as stress.c */
	double ps = M_PI / (4.0 * g * g), kxx = k[0] * ps, kyy = k[2] * ps;
	obs_tensors q;
	obs_stress_of(c, s, &q);
	double p = 0.5 * (kxx + q.c[0] + kyy + q.c[2]);
	if (avg == GF_AVG_N1_LOCAL)
		return (kxx + q.c[0] - kyy - q.c[2]) / p;
	return (kxx - kyy) / p;
}

static const int local_flow_avgs[] = { GF_AVG_T_LOCAL, GF_AVG_N1_LOCAL, GF_AVG_N1_K_LOCAL, -1 };

static int local_flow_vars(const gf_scene *s) { return local_flow_nvar(s->profile_bins); }

const obs_def obs_local_flow = {
	.name = "local_flow", .bit = GF_OBS_LOCAL_FLOW, .on = GF_OBS_LOCAL_FLOW,
	.nvar = local_flow_vars, .size = sizeof(local_flow),
	.init = local_flow_init, .done = local_flow_done,
	.needs_state = OBS_STATE_FULL, .tick = local_flow_tick, .start = local_flow_start,
	.block = local_flow_block, .state = local_flow_state, .digest = local_flow_digest,
	.avgs = local_flow_avgs, .value = local_flow_value,
};
