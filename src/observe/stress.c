/* stress.c - the stress tensor, its ratios and the collisional budget.
 *
 * The collisional (virial) part sums r12 (x) I over collisions (the
 * engine's collision hook); the kinetic part is the engine's time integral
 * of sum C (x) C, the dissipation its sum of the energy lost.  The values
 * are the paper's (section II, in rho_p sigma^2 gamma^2 units, box area 1):
 * p, mu = -P_xy, N1 = (P_xx - P_yy) / p and its kinetic and collisional
 * parts, f_p = p / T, f_mu = mu / sqrt T, Z, the dissipation and f_D.
 */
#include <math.h>
#include "observe.h"

typedef struct stress {
	double vir[3];        /* since the last block close: sum of r12 (x) I, xx xy yy */
} stress;

static void stress_collisions(void *self, const gf_collision *ev, int n)
{
	stress *o = self;
	double v0 = o->vir[0], v1 = o->vir[1], v2 = o->vir[2];
	for (int q = 0; q < n; q++) {
		double s = ev[q].dist * ev[q].J, kx = ev[q].kx, ky = ev[q].ky;
		v0 += s * kx * kx;
		v1 += s * kx * ky;
		v2 += s * ky * ky;
	}
	o->vir[0] = v0;
	o->vir[1] = v1;
	o->vir[2] = v2;
}

static void stress_start(void *self, const obs_run *c)
{
	(void)c;
	stress *o = self;
	o->vir[0] = o->vir[1] = o->vir[2] = 0;
}

static void stress_block(void *self, const obs_run *c, double *x)
{
	(void)c;
	stress *o = self;
	for (int q = 0; q < 3; q++)
		x[V_CXX + q] = o->vir[q];
	stress_start(self, c);
}

static void stress_state(void *self, gf_state *st, int active)
{
	(void)active;
	stress *o = self;
	/* format 3's name: the engine accumulated it then */
	STATE_ARRAY(st, "engine/accum", "vir", GF_FT_F64, o->vir, 3, "L^2/t", "sum of r12 (x) I: xx, xy, yy");
}

static double stress_value(const void *self, const obs_run *c, int avg, const double *s)
{
	(void)self;
	obs_tensors q;
	obs_stress_of(c, s, &q);
	double g = c->gs, N = c->n, dur = s[V_DUR];
	double pxx = q.k[0] + q.c[0], pyy = q.k[2] + q.c[2], pxy = q.k[1] + q.c[1];
	double p = 0.5 * (pxx + pyy), mu = -pxy, T = q.T;
	double D = s[V_DISS] / dur * M_PI / (4.0 * g * g * g);
	switch (avg) {
	case GF_AVG_P: return p;
	case GF_AVG_MU: return mu;
	case GF_AVG_N1: return (pxx - pyy) / p;
	case GF_AVG_N1_K: return (q.k[0] - q.k[2]) / p;
	case GF_AVG_N1_C: return (q.c[0] - q.c[2]) / p;
	case GF_AVG_F_P: return p / T;
	case GF_AVG_F_MU: return mu / sqrt(T);
	case GF_AVG_Z: return p / T / c->scene->area_fraction;
	case GF_AVG_P_K_XX: return q.k[0];
	case GF_AVG_P_K_XY: return q.k[1];
	case GF_AVG_P_K_YY: return q.k[2];
	case GF_AVG_P_C_XX: return q.c[0];
	case GF_AVG_P_C_XY: return q.c[1];
	case GF_AVG_P_C_YY: return q.c[2];
	case GF_AVG_DISSIPATION: return D;
	case GF_AVG_SHEAR_WORK: return mu;
	case GF_AVG_F_D: return D / pow(T, 1.5);
	case GF_AVG_COLL_FREQ: return 2.0 * s[V_NCOLL] / (N * dur) / g;
	}
	return NAN;
}

static const int stress_avgs[] = {
	GF_AVG_P, GF_AVG_MU, GF_AVG_N1, GF_AVG_N1_K, GF_AVG_N1_C, GF_AVG_F_P, GF_AVG_F_MU,
	GF_AVG_Z, GF_AVG_P_K_XX, GF_AVG_P_K_XY, GF_AVG_P_K_YY, GF_AVG_P_C_XX, GF_AVG_P_C_XY,
	GF_AVG_P_C_YY, GF_AVG_DISSIPATION, GF_AVG_SHEAR_WORK, GF_AVG_F_D, GF_AVG_COLL_FREQ, -1,
};

const obs_def obs_stress = {
	.name = "stress", .bit = GF_OBS_STRESS, .on = GF_OBS_STRESS,
	.size = sizeof(stress),
	.collisions = stress_collisions, .start = stress_start, .block = stress_block,
	.state = stress_state,
	.avgs = stress_avgs, .value = stress_value,
};
