/* shear_rate.c - the measured shear rate gamma_cal and the box's longest shear mode.
 *
 * At every series tick: the slope of the mean streamwise velocity over
 * profile_bins slabs across y (gamma_cal(t), and its average over the
 * measured ticks), and, under shear, the cos and sin amplitudes of the
 * k = 2 pi / L mode of the peculiar u_x(y), whose slow decay the error
 * analysis needs (docs/errors.md).  Both from the synchronous state.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "observe.h"
#include "../core/vec4.h"

typedef struct shear_rate {
	double block_g[2];    /* gamma_cal samples in the current block: count, sum */
	double block_m[4];    /* shear-mode samples in the block (V_NM..V_ME) */
	v4d *bin;               /* the profile's bins: sum of v_x, sum of y, disks, 0 */
} shear_rate;

static int shear_rate_init(void *self, const obs_run *c, int var0, char *err, size_t errlen)
{
	(void)var0;
	shear_rate *o = self;
	size_t nb = (size_t)c->scene->profile_bins;
	o->bin = aligned_alloc(sizeof(v4d), sizeof(v4d) * nb);
	if (!o->bin) {
		snprintf(err, errlen, "out of memory for %zu profile bins", nb);
		return -ENOMEM;
	}
	return 0;
}

static void shear_rate_done(void *self)
{
	shear_rate *o = self;
	free(o->bin);
}

/* sin and cos of 2 pi y on four lanes, for |y| < 2^49 (beyond, 4 y +
 * 1.5 2^52 loses q's last bit), within 1.61 ulp of the exact values
 * (absolute 1.61 * 2^-57 where they are below 1/16;
 * tests/core/test-observe).  glibc's sincos of the rounded 2 pi y, which
 * this replaces, is further from them near the zeros (the rounding of
 * 2 pi y: up to 50 * 2^-57 at y = 1/2); the two differ in the last bits of
 * about 40 % of the values.  4 y = q + 4 r with q the nearest integer
 * (ties to even: the low bits of 4 y + 1.5 2^52 are q's two's complement)
 * and 4 y - q exact (4 y and q are within a factor 2 of each other unless
 * q = 0: Sterbenz), |r| <= 1/8; then the Taylor series of sin and cos of
 * 2 pi r to within 1e-20 (the first terms left off: (pi/4)^19 / 19! and
 * (pi/4)^20 / 20!) and the quadrant q mod 4: 2 pi y = q pi / 2 + 2 pi r.
 * glibc's sincos cost ~120 instructions a disk at every series tick, 2.5
 * disks per collision at N = 1024 (docs/benchmarks-engine.md section 4). */
static inline void sincos_2pi(v4d y, v4d *sp, v4d *cp)
{
	v4d t = 4.0 * y, m = t + 0x1.8p52;
	v4u qi = (v4u)m;
	v4d r = (t - (m - 0x1.8p52)) * 0.25, r2 = r * r;
	v4d s = r * (0x1.921fb54442d18p+2 + r2 * (-0x1.4abbce625be53p+5 + r2 * (0x1.466bc6775aae2p+6 +
		r2 * (-0x1.32d2cce62bd86p+6 + r2 * (0x1.50783487ee782p+5 + r2 * (-0x1.e3074fde8871fp+3 +
		r2 * (0x1.e8f434d018d63p+1 + r2 * (-0x1.6fadb9f155744p-1 + r2 * 0x1.aaec32af93359p-4))))))));
	v4d c = 1.0 + r2 * (-0x1.3bd3cc9be45dep+4 + r2 * (0x1.03c1f081b5ac4p+6 + r2 * (-0x1.55d3c7e3cbffap+6 +
		r2 * (0x1.e1f506891babbp+5 + r2 * (-0x1.a6d1f2a204a8cp+4 + r2 * (0x1.f9d38a3763cc3p+2 +
		r2 * (-0x1.b6e24f44b128fp+0 + r2 * (0x1.20c62c2f2d7f5p-2 + r2 * -0x1.2a0c591af8314p-5))))))));
	/* q odd: sin and cos swap; sin's sign flips for q mod 4 in {2, 3}, cos's in {1, 2} */
	v4u odd = -(qi & 1), sign = { 1ull << 63, 1ull << 63, 1ull << 63, 1ull << 63 };
	v4u sa = ((v4u)c & odd) | ((v4u)s & ~odd), ca = ((v4u)s & odd) | ((v4u)c & ~odd);
	*sp = (v4d)(sa ^ (((qi >> 1) & 1) * sign));
	*cp = (v4d)(ca ^ ((((qi + 1) >> 1) & 1) * sign));
}

void shear_rate_sincos_2pi(double y, double *s, double *c)
{
	v4d sv, cv;
	sincos_2pi((v4d){ y, y, y, y }, &sv, &cv);
	*s = sv[0];
	*c = cv[0];
}

/* The mode's sums over the disks at a tick: cos and sin of the k = 2 pi /
 * L mode of u_x = v_x - gs y, disk i into partial sum i mod 4 (the four
 * lanes), in disk order.  A loop of its own, apart from the bins' scalar
 * stores, so that the coefficients stay vector constants (memory operands,
 * not a broadcast each) and nothing round-trips through the stack: the
 * same IEEE operations on each lane as one loop with the bins gave. */
static void mode_sums(const double *restrict ys, const double *restrict vs, int n, double gs,
		      v4d *ret_c, v4d *ret_s)
{
	v4d cs4 = { 0, 0, 0, 0 }, sn4 = { 0, 0, 0, 0 }, g4 = { gs, gs, gs, gs };
	int i = 0;
	for (; i + 4 <= n; i += 4) {
		v4d yv, vv, sk, ck;
		memcpy(&yv, ys + i, sizeof(yv));
		memcpy(&vv, vs + i, sizeof(vv));
		v4d u = vv - g4 * yv;
		sincos_2pi(yv, &sk, &ck);
		cs4 += u * ck;
		sn4 += u * sk;
	}
	if (i < n) {
		/* the last few; the lanes left hold zeros: u = 0, +0 to each
		 * mode sum (no bit changes) */
		v4d yv = { 0, 0, 0, 0 }, vv = { 0, 0, 0, 0 }, sk, ck;
		for (int m = 0; i + m < n; m++) {
			yv[m] = ys[i + m];
			vv[m] = vs[i + m];
		}
		v4d u = vv - g4 * yv;
		sincos_2pi(yv, &sk, &ck);
		cs4 += u * ck;
		sn4 += u * sk;
	}
	*ret_c = cs4;
	*ret_s = sn4;
}

/* The bin (int)((y + 1/2) nb), clamped to [0, nb), of four disks. */
static inline v4i bins4(v4d yv, int nb)
{
	v4i b = __builtin_convertvector((yv + 0.5) * (double)nb, v4i);
	b &= ~(b >> 31);                      /* < 0: 0 */
	v4i over = b >= nb;                   /* >= nb: nb - 1 */
	return (b & ~over) | ((nb - 1) & over);
}

/* The slope of the mean streamwise velocity over profile_bins bins across
 * y (NAN if fewer than two bins hold disks); with `mode`, also the
 * amplitudes of the k = 2 pi / L mode of the peculiar streamwise velocity
 * u_x = v_x - gamma y in units of gamma L, added to the block's sums
 * (mode_sums).  The bins are added to in disk order (gamma_cal bitwise as
 * one disk at a time gave it), their counts as sums of ones (exact). */
static double gamma_cal(shear_rate *o, const obs_run *c, int mode)
{
	int nb = c->scene->profile_bins, n = c->n;
	const double *restrict ys = c->y, *restrict vs = c->vx;
	if (mode) {
		v4d cs4, sn4;
		mode_sums(ys, vs, n, c->gs, &cs4, &sn4);
		double cs = (cs4[0] + cs4[1]) + (cs4[2] + cs4[3]), sn = (sn4[0] + sn4[1]) + (sn4[2] + sn4[3]);
		cs *= 2.0 / (n * c->gs);
		sn *= 2.0 / (n * c->gs);
		o->block_m[0] += 1;
		o->block_m[1] += cs;
		o->block_m[2] += sn;
		o->block_m[3] += cs * cs + sn * sn;
	}
	memset(o->bin, 0, sizeof(*o->bin) * (size_t)nb);
	/* each disk's (v_x, y, 1, 0) added to its bin's four sums at once: the
	 * same additions, in disk order, as one sum at a time (and a count of
	 * ones is exact); the bins' byte offsets computed four at a time */
	char *restrict bins = (char *)o->bin;
	const v4d one = { 0, 0, 1.0, 0 };
	int i = 0;
	for (; i + 4 <= n; i += 4) {
		v4d yv, vv;
		memcpy(&yv, ys + i, sizeof(yv));
		memcpy(&vv, vs + i, sizeof(vv));
		v4i off = bins4(yv, nb) * (int)sizeof(v4d);
		v4d lo = SHUF4(vv, yv, 0, 4, 2, 6);   /* v0 y0 v2 y2 */
		v4d hi = SHUF4(vv, yv, 1, 5, 3, 7);   /* v1 y1 v3 y3 */
		v4d pr[4] = { SHUF4(lo, one, 0, 1, 6, 7),
			      SHUF4(hi, one, 0, 1, 6, 7),
			      SHUF4(lo, one, 2, 3, 6, 7),
			      SHUF4(hi, one, 2, 3, 6, 7) };
		for (int l = 0; l < 4; l++)
			*(v4d *)(bins + (uint32_t)off[l]) += pr[l];
	}
	for (; i < n; i++) {
		v4d yv = { ys[i], ys[i], ys[i], ys[i] };
		o->bin[bins4(yv, nb)[0]] += (v4d){ vs[i], ys[i], 1.0, 0 };
	}
	double sw = 0, sy = 0, su = 0, syy = 0, syu = 0;
	for (int b = 0; b < nb; b++) {
		if (o->bin[b][2] == 0)
			continue;
		/* the bin's mean position, not its centre: no bias from uneven filling */
		double nd = o->bin[b][2], y = o->bin[b][1] / nd, u = o->bin[b][0] / nd;
		sw += 1; sy += y; su += u; syy += y * y; syu += y * u;
	}
	double den = sw * syy - sy * sy;
	if (sw < 2 || den <= 0)
		return NAN;
	return (sw * syu - sy * su) / den / c->gs;
}

static void shear_rate_tick(void *self, const obs_run *c)
{
	shear_rate *o = self;
	double g = gamma_cal(o, c, c->measuring && c->scene->shear_rate > 0);
	obs_series_push(&c->series[GF_SERIES_GAMMA_CAL], gf_engine_collisions(c->eng),
			gf_engine_time(c->eng) * c->gs, g);
	if (c->measuring && isfinite(g)) {
		o->block_g[0] += 1;
		o->block_g[1] += g;
	}
}

static void shear_rate_start(void *self, const obs_run *c)
{
	(void)c;
	shear_rate *o = self;
	memset(o->block_g, 0, sizeof(o->block_g));
	memset(o->block_m, 0, sizeof(o->block_m));
}

static void shear_rate_block(void *self, const obs_run *c, double *x)
{
	shear_rate *o = self;
	x[V_NG] = o->block_g[0];
	x[V_G] = o->block_g[1];
	for (int q = 0; q < 4; q++)
		x[V_NM + q] = o->block_m[q];
	shear_rate_start(o, c);
}

static void shear_rate_state(void *self, gf_state *st, int active)
{
	(void)active;
	shear_rate *o = self;
	STATE_ARRAY(st, "run", "block_g", GF_FT_F64, o->block_g, 2, "", "gamma_cal samples in the block: count, sum");
	STATE_ARRAY(st, "run", "block_m", GF_FT_F64, o->block_m, 4, "",
		    "shear-mode samples in the block: count, cos and sin amplitude sums, energy sum");
}

/* The run's digest had these at its head (format 3): run.c hashes them there. */
static uint64_t shear_rate_digest(const void *self, uint64_t h)
{
	const shear_rate *o = self;
	h = fnv1a(h, o->block_g, sizeof(o->block_g));
	return fnv1a(h, o->block_m, sizeof(o->block_m));
}

static double shear_rate_value(const void *self, const obs_run *c, int avg, const double *s)
{
	(void)self;
	(void)c;
	(void)avg;
	return s[V_G] / s[V_NG];
}

static const int shear_rate_avgs[] = { GF_AVG_GAMMA_CAL, -1 };

const obs_def obs_shear_rate = {
	.name = "shear_rate", .bit = GF_OBS_SHEAR_RATE, .on = GF_OBS_SHEAR_RATE,
	.size = sizeof(shear_rate),
	.init = shear_rate_init, .done = shear_rate_done,
	.needs_state = OBS_STATE_PROFILE, .tick = shear_rate_tick, .start = shear_rate_start,
	.block = shear_rate_block, .state = shear_rate_state, .digest = shear_rate_digest,
	.avgs = shear_rate_avgs, .value = shear_rate_value,
};
