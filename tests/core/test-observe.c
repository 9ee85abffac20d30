/* test-observe.c - the observe layer: the local-flow temperature and stress.
 *
 * 1. A synthetic plug flow (two bands sliding at +-U, not gamma y): the
 *    local-flow sums give, computed by hand, the thermal part only, while
 *    the temperature about gamma y also counts the bands' motion.
 * 2. The default scene (uniform shear) with local_flow at N = 256: the
 *    run's T_local equals a brute-force computation from gf_engine_state at
 *    the same series ticks, and T_local agrees with T within their errors.
 * 3. The series points' cost estimate (gf_scene_series_overhead): small at
 *    the default scene, above 1 with a sentence naming the key at N = 10^6,
 *    0 when only T (O(1) per point) is sampled.
 * 4. The collision-angle bins without atan2 (both half-planes) are atan2's;
 *    the shear mode's sin and cos of 2 pi y and theta_av's atan2 are within
 *    1.6 ulp of the exact values; gf_engine_profile is gf_engine_state's
 *    y and v_x bit for bit.
 */
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "../check.h"
#include "granflow/granflow.h"
#include "granflow/state.h"
#include "../../src/observe/observe.h"

/* Two bands: y < 0 moves at -U, y >= 0 at +U; each slab holds an even
 * number of disks with thermal velocities +-w (x) and +-w2 (y) in
 * alternation, so every slab's mean is exactly its band's velocity. */
static void plug(void)
{
	enum { NB = 8, PER = 6, N = NB * PER };
	const double U = 0.37, w = 0.021, w2 = 0.013, gamma = 1.0;
	double xy[2 * N], v[2 * N];
	for (int b = 0; b < NB; b++)
		for (int q = 0; q < PER; q++) {
			int i = b * PER + q;
			double y = -0.5 + (b + (q + 0.5) / PER) / NB, sgn = q % 2 ? 1.0 : -1.0;
			xy[2 * i] = 0.1 * q;
			xy[2 * i + 1] = y;
			v[2 * i] = (y < 0 ? -U : U) + sgn * w;
			v[2 * i + 1] = -sgn * w2;
		}
	double p[4 + 3 * NB] = { 0 };
	local_flow_add(p, NB, xy, v, N, gamma);
	local_flow_add(p, NB, xy, v, N, gamma);   /* two ticks of the same configuration */
	double k[3];
	local_flow_kinetic(p, NB, k);
	/* by hand: c = (v_x - gamma y, v_y); the reference is gamma y plus the
	 * slab's mean of c, so what is left is the thermal part and the slope
	 * gamma (y - ybar_b) of the reference inside each slab */
	double hxx = 0, hxy = 0, hyy = 0, gxx = 0, gyy = 0;
	for (int b = 0; b < NB; b++) {
		double ybar = 0;
		for (int q = 0; q < PER; q++)
			ybar += xy[2 * (b * PER + q) + 1] / PER;
		for (int q = 0; q < PER; q++) {
			int i = b * PER + q;
			double sgn = q % 2 ? 1.0 : -1.0, y = xy[2 * i + 1];
			double cx = sgn * w - gamma * (y - ybar), cy = -sgn * w2;
			hxx += cx * cx; hxy += cx * cy; hyy += cy * cy;
			double gx = v[2 * i] - gamma * y;
			gxx += gx * gx; gyy += v[2 * i + 1] * v[2 * i + 1];
		}
	}
	CHECKF(fabs(k[0] - hxx) < 1e-12 * hxx && fabs(k[1] - hxy) < 1e-12 * hxx &&
	       fabs(k[2] - hyy) < 1e-12 * hyy, "K_local %.15g %.15g %.15g, by hand %.15g %.15g %.15g",
	       k[0], k[1], k[2], hxx, hxy, hyy);
	/* about gamma y the bands' motion is heat: many times the thermal part */
	CHECKF(gxx + gyy > 20 * (hxx + hyy), "T about gamma y %.6g against local %.6g", gxx + gyy, hxx + hyy);
	printf("plug: K_local = (%.6g, %.3g, %.6g) as by hand; about gamma y %.4g times more\n",
	       k[0], k[1], k[2], (gxx + gyy) / (hxx + hyy));
}

static void uniform_shear(void)
{
	gf_scene s;
	gf_scene_defaults(&s);
	s.count = 256;
	s.equilibrate = 200;
	s.measure = 3000;
	s.observables |= GF_OBS_LOCAL_FLOW;
	char err[512];
	gf_run *r;
	CHECKF(gf_run_new(&s, &r, err, sizeof err) == 0, "%s", err);
	gf_engine *e = gf_run_engine(r);
	int nb = s.profile_bins, n = (int)s.count;
	double *p = calloc((size_t)(4 + 3 * nb), sizeof(double));
	double *xy = malloc(sizeof(double) * 2 * (size_t)n), *v = malloc(sizeof(double) * 2 * (size_t)n);
	uint64_t eq_end = (uint64_t)(s.equilibrate * n);
	CHECK(p && xy && v);
	/* the run samples at every series_every collisions from the start, at
	 * the end of a step of that many; the samples of the measurement are
	 * those after eq_end up to its end (where the last block closes) */
	uint64_t end = eq_end + (uint64_t)(s.measure * n);
	while (gf_run_phase(r) <= GF_PHASE_MEASURING) {
		CHECK(gf_run_step(r, (uint64_t)s.series_every, 0.0) == 0);
		uint64_t c = gf_engine_collisions(e);
		CHECK(c % (uint64_t)s.series_every == 0);
		if (c > eq_end && c <= end) {
			gf_engine_state(e, xy, v);
			local_flow_add(p, nb, xy, v, n, s.shear_rate);
		}
	}
	gf_report rep;
	gf_run_report(r, &rep);
	CHECK(rep.have[GF_AVG_T_LOCAL] && rep.have[GF_AVG_N1_LOCAL] && rep.have[GF_AVG_N1_K_LOCAL]);
	double k[3];
	local_flow_kinetic(p, nb, k);
	double sigma = gf_engine_sigma(e);
	double T_bf = (k[0] + k[2]) / (2.0 * n * sigma * sigma);
	const gf_estimate *tl = &rep.avg[GF_AVG_T_LOCAL], *t = &rep.avg[GF_AVG_T];
	CHECKF(fabs(tl->mean - T_bf) < 1e-9 * T_bf, "T_local %.15g, brute force %.15g", tl->mean, T_bf);
	double err2 = isfinite(t->err) ? t->err : 0.01 * t->mean;
	CHECKF(fabs(tl->mean - t->mean) < 3 * err2, "T_local %.6g against T %.6g +- %.3g", tl->mean,
	       t->mean, t->err);
	printf("uniform shear N=%d: T = %.5g +- %.2g, T_local = %.5g +- %.2g (brute force %.5g), "
	       "N1 = %.4g, N1_local = %.4g, N1_k = %.4g, N1_k_local = %.4g\n", n, t->mean, t->err,
	       tl->mean, tl->err, T_bf, rep.avg[GF_AVG_N1].mean, rep.avg[GF_AVG_N1_LOCAL].mean,
	       rep.avg[GF_AVG_N1_K].mean, rep.avg[GF_AVG_N1_K_LOCAL].mean);
	free(p); free(xy); free(v);
	gf_run_free(r);
}

#include "angles_new.h"


/* angles_bin_fast gives atan2's bin wherever it gives one: random
 * directions, and directions a few ulp either side of every boundary. */
static void angle_bins(void)
{
	static const int nbs[] = { 1, 2, 3, 7, 72, 180, 1000, 4096 };
	uint64_t x = 88172645463325252ull, fast = 0, all = 0;
	for (size_t q = 0; q < sizeof nbs / sizeof nbs[0]; q++) {
		int nb = nbs[q];
		void *self = angles_new(nb);
		for (int k = 0; k < 400000; k++) {
			x ^= x << 13; x ^= x >> 7; x ^= x << 17;
			double a = (double)(x >> 11) / 9007199254740992.0 * 2.0 * M_PI - M_PI;
			if (k % 2) {   /* at a boundary, nudged by up to 8 ulp, in either half-plane */
				int b = (int)(x % (uint64_t)(nb + 1));
				a = b * M_PI / nb - (x >> 63 ? M_PI : 0.0);
				for (int u = (int)(x >> 40) % 17 - 8; u != 0; u += u > 0 ? -1 : 1)
					a = nextafter(a, u > 0 ? 10.0 : -10.0);
			}
			double kx = cos(a), ky = sin(a);
			int f = angles_bin_fast(self, kx, ky);
			all++;
			if (f < 0)
				continue;
			fast++;
			CHECKF(f == bin_atan2(kx, ky, nb), "nb %d angle %.17g: fast bin %d, atan2 bin %d",
			       nb, a, f, bin_atan2(kx, ky, nb));
		}
		obs_angles.done(self);
		free(self);
	}
	printf("angle bins: %llu of %llu directions binned without atan2, each as atan2 bins it\n",
	       (unsigned long long)fast, (unsigned long long)all);
}

/* bin_fast's rule as session 7 wrote it (the guess, the search up, the
 * 1e-9 margins by subtraction), for angle_zones: the bin of s in (0, 1]
 * or -1. */
static int bin_half_ref(int nb, double s)
{
	int nh = (nb - 1) / 2, ng = 2 * nb, q = (int)(s * (double)ng);
	double sb[nh + 2];
	sb[0] = -1.0;
	for (int b = 1; b <= nh; b++)
		sb[b] = sin(b * M_PI / nb);
	sb[nh + 1] = 2.0;
	int g = 0;
	for (int r = 0, b = 0; r <= q; r++) {
		while (b < nh && sb[b + 1] <= (double)r / ng)
			b++;
		g = b;
	}
	while (sb[g + 1] <= s)
		g++;
	if (s - sb[g] <= 1e-9 || sb[g + 1] - s <= 1e-9)
		return -1;
	return g;
}

/* angles_bin_fast (its safe intervals) decides as the subtractions did,
 * at every boundary's 1e-9 margins to the ulp and on random sines, in
 * both half-planes. */
static void angle_zones(void)
{
	static const int nbs[] = { 1, 2, 3, 7, 180, 1000 };
	uint64_t x = 0x9e3779b97f4a7c15ull, n = 0, near = 0;
	for (size_t k = 0; k < sizeof nbs / sizeof nbs[0]; k++) {
		int nb = nbs[k], nh = (nb - 1) / 2;
		void *self = angles_new(nb);
		for (int q = 0; q < 20000 + 40 * (nh + 1); q++) {
			double ay;
			if (q < 20000) {
				x ^= x << 13; x ^= x >> 7; x ^= x << 17;
				ay = 1e-3 + (double)(x >> 11) / 9007199254740992.0 * (1.0 - 2e-3);
			} else {   /* sb[b] + 1e-9 and sb[b + 1] - 1e-9, +-10 ulp */
				int r = q - 20000, b = r / 40, j = r % 20 - 10;
				double edge = (r % 40 < 20) ? (b ? sin(b * M_PI / nb) : 0.0) + 1e-9
							    : (b < nh ? sin((b + 1) * M_PI / nb) : 1.0) - 1e-9;
				ay = edge;
				for (; j != 0; j += j > 0 ? -1 : 1)
					ay = nextafter(ay, j > 0 ? 2.0 : -2.0);
				if (!(ay > 1e-3 && ay < 1.0 - 1e-6))
					continue;
			}
			double ax = sqrt(1.0 - ay * ay);
			for (int h = 0; h < 2; h++) {
				double kx = h ? -ax : ax, ky = ay;
				int b = bin_half_ref(nb, ay), want = b < 0 || kx * ky > 0 ? b : nb - 1 - b;
				int got = angles_bin_fast(self, kx, ky);
				CHECKF(got == want, "nb %d, sine %.17g: bin %d, the subtractions give %d", nb, ay, got, want);
				n++;
				near += want < 0;
			}
		}
		obs_angles.done(self);
		free(self);
	}
	printf("angle zones: %llu sines (%llu near a boundary) binned as the subtractions bin them\n",
	       (unsigned long long)n, (unsigned long long)near);
}

/* The batch of collisions (obs_angles.collisions, atan_pos four at a
 * time) gives theta_av's sum and count bitwise as one collision at a time
 * by the rule: atan_pos where the fast bin holds and k_x k_y < 0, atan2's
 * theta - pi where atan2 decides; and the C(theta) counts atan2's bins.
 * Random directions, directions at bin boundaries and near the axes, in
 * batches of 1 to 150. */
static void angle_batches(int nb)
{
	gf_scene s;
	gf_scene_defaults(&s);
	if (nb > 0)
		s.angle_bins = nb;
	nb = s.angle_bins;
	obs_run c = { .scene = &s, .n = 2 };
	char err[256];
	void *self = calloc(1, obs_angles.size);
	CHECK(self && obs_angles.init(self, &c, 0, err, sizeof err) == 0);
	enum { NEV = 200000 };
	gf_collision *ev = calloc(NEV, sizeof(*ev));
	uint64_t *want = calloc((size_t)nb, sizeof(*want));
	CHECK(ev && want);
	uint64_t x = 0x2545f4914f6cdd1dull, n_up = 0, slow = 0;
	double up = 0;
	for (int k = 0; k < NEV; k++) {
		x ^= x << 13; x ^= x >> 7; x ^= x << 17;
		double a = (double)(x >> 11) / 9007199254740992.0 * 2.0 * M_PI - M_PI;
		if (k % 5 == 1) {   /* at a boundary, nudged by up to 8 ulp */
			int b = (int)(x % (uint64_t)(nb + 1));
			a = b * M_PI / nb - (x >> 63 ? M_PI : 0.0);
			for (int u = (int)(x >> 40) % 17 - 8; u != 0; u += u > 0 ? -1 : 1)
				a = nextafter(a, u > 0 ? 10.0 : -10.0);
		} else if (k % 5 == 2)   /* within 2e-3 of an axis */
			a = (int)(x % 4) * M_PI / 2 - M_PI + ((double)(x >> 40) / 16777216.0 - 0.5) * 4e-3;
		double kx = cos(a), ky = sin(a);
		ev[k].kx = kx;
		ev[k].ky = ky;
		want[bin_atan2(kx, ky, nb)]++;
		/* theta_av's term: atan_pos where both components exceed 1e-3
		 * and k_x k_y < 0, also where atan2 decides the bin (near a
		 * boundary, f < 0); else atan2's angle where it decides */
		int f = angles_bin_fast(self, kx, ky);
		int big = fabs(kx) > 1e-3 && fabs(ky) > 1e-3;
		slow += f < 0;
		if (big && kx * ky < 0) {
			up -= angles_atan_pos(fabs(ky), fabs(kx));
			n_up++;
		} else if (f < 0) {
			double th = atan2(ky, kx);
			if (th < 0.0) th += M_PI;
			if (th >= M_PI) th -= M_PI;
			if (th >= 0.5 * M_PI) {
				up += th - M_PI;
				n_up++;
			}
		}
	}
	for (int k = 0, len = 1; k < NEV; k += len, len = len % 150 + 7)
		obs_angles.collisions(self, ev + k, NEV - k < len ? NEV - k : len);
	double row[V_LEGACY] = { 0 };
	obs_angles.block(self, &c, row);
	CHECKF(!memcmp(&row[V_TH], &up, sizeof(up)) && row[V_NUP] == (double)n_up,
	       "theta_up %.17g (%g terms), one at a time %.17g (%llu)", row[V_TH], row[V_NUP], up,
	       (unsigned long long)n_up);
	const gf_blocks *blk = obs_angles_blocks(self);
	const double *got = blk->n ? blk->sum : blk->pending;
	for (int b = 0; b < nb; b++)
		CHECKF(got[b] == (double)want[b], "bin %d: %g collisions, atan2 bins %llu", b, got[b],
		       (unsigned long long)want[b]);
	/* atan_pos4 on each lane is atan_pos, at the table's edges too */
	uint64_t lanes = 0;
	for (int k = 0; k < 400000; k++) {
		double av[4], bv[4], r[4];
		for (int l = 0; l < 4; l++) {
			x ^= x << 13; x ^= x >> 7; x ^= x << 17;
			double q = (double)(x >> 11) / 9007199254740992.0;
			if (k % 2)   /* a ratio near (2 j + 1) / 32 or 3/32 */
				q = ((double)(2 * (int)(x % 16) + 1) + ((double)(x >> 40) / 16777216.0 - 0.5) * 1e-6) / 32.0;
			double mx = 1e-3 + (double)(x >> 44) / 1048576.0, mn = q * mx;
			av[l] = x & 1 ? mx : mn;
			bv[l] = x & 1 ? mn : mx;
		}
		angles_atan_pos4(av, bv, r);
		for (int l = 0; l < 4; l++, lanes++) {
			double want1 = angles_atan_pos(av[l], bv[l]);
			CHECKF(!memcmp(&r[l], &want1, sizeof(double)), "atan_pos4(%.17g, %.17g) = %.17g, atan_pos %.17g",
			       av[l], bv[l], r[l], want1);
		}
	}
	obs_angles.done(self);
	free(self);
	free(ev);
	free(want);
	printf("angle batches: theta_av's sum of %llu terms (%llu by atan2) bitwise one at a time; "
	       "atan_pos4 = atan_pos on %llu lanes\n", (unsigned long long)n_up, (unsigned long long)slow,
	       (unsigned long long)lanes);
}

/* Distance of a from the exact value ref in units of 2^-57 below 1/16 and
 * of ref's ulp above. */
static double err_units(double a, long double ref)
{
	long double e = fabsl((long double)a - ref);
	if (fabsl(ref) < 0.0625L)
		return (double)(e / 0x1p-57L);
	double r = fabs((double)ref);
	return (double)(e / (long double)(nextafter(r, INFINITY) - r));
}

/* The shear mode's sin and cos of 2 pi y (shear_rate.c) within 1.6 ulp of
 * sinl/cosl of the long-double 2 pi y, on random y in [-1/2, 1/2), small y
 * and every quarter and its neighbours; and theta_av's atan2 of a positive
 * pair (angles.c) within 1 ulp of atan2l. */
static void trig(void)
{
	const long double tp = 6.283185307179586476925286766559L;
	uint64_t x = 0x2545f4914f6cdd1dull;
	double es = 0, ec = 0, ea = 0;
	for (int k = 0; k < 2000000; k++) {
		x ^= x << 13; x ^= x >> 7; x ^= x << 17;
		double y = (double)(x >> 11) / 9007199254740992.0 - 0.5;
		if (k % 4 == 1)
			y = ldexp(y, -(int)(x % 40));
		else if (k % 4 == 2) {   /* a quarter, nudged by up to 8 ulp */
			y = ((int)(x % 5) - 2) * 0.25;
			for (int u = (int)(x >> 40) % 17 - 8; u != 0; u += u > 0 ? -1 : 1)
				y = nextafter(y, u > 0 ? 1.0 : -1.0);
		}
		double sv, cv;
		shear_rate_sincos_2pi(y, &sv, &cv);
		long double a = tp * (long double)y;
		es = fmax(es, err_units(sv, sinl(a)));
		ec = fmax(ec, err_units(cv, cosl(a)));
		double ph = (double)(x >> 11) / 9007199254740992.0 * M_PI / 2, kx = cos(ph), ky = sin(ph);
		if (kx > 1e-3 && ky > 1e-3)
			ea = fmax(ea, err_units(angles_atan_pos(ky, kx), atan2l(ky, kx)));
	}
	/* far from the box, |y| up to 2^49 (against the exact reduction
	 * y - rint(y)), and the worst cosine found (1.606 ulp) */
	for (int k = 0; k < 200000; k++) {
		x ^= x << 13; x ^= x >> 7; x ^= x << 17;
		double y = k == 0 ? 0x1.554e0196d824p-2 : ldexp((double)(x >> 11) / 9007199254740992.0 - 0.5, 1 + (int)(x % 50));
		double sv, cv;
		shear_rate_sincos_2pi(y, &sv, &cv);
		long double a = tp * (long double)(y - rint(y));
		es = fmax(es, err_units(sv, sinl(a)));
		ec = fmax(ec, err_units(cv, cosl(a)));
	}
	CHECKF(es <= 1.61 && ec <= 1.61, "sin/cos of 2 pi y: %.3f and %.3f ulp", es, ec);
	CHECKF(ea <= 1.0, "theta_av's atan2: %.3f ulp", ea);
	printf("trig: sin, cos of 2 pi y within %.2f, %.2f ulp; theta_av's atan2 within %.2f ulp\n", es, ec, ea);
}

/* The engine's observers: a per-collision one (gf_engine_observe) and a
 * batch one (gf_engine_observe_batch) see every collision, in order, each
 * once, all of them by the time gf_engine_advance returns, whatever the
 * slices (batches of GF_ENGINE_BATCH and the rest). */
typedef struct seen { uint64_t n, hash; int maxbatch; double last_t; int ordered; } seen;

static void seen_one(seen *o, const gf_collision *c)
{
	o->ordered &= c->t >= o->last_t;
	o->last_t = c->t;
	o->n++;
	o->hash = (o->hash ^ (uint64_t)(uint32_t)c->i ^ ((uint64_t)(uint32_t)c->j << 32)) * 0x100000001b3ull;
}

static void seen_each(void *ctx, const gf_collision *c) { seen_one(ctx, c); }

static void seen_batch(void *ctx, const gf_collision *c, int n)
{
	seen *o = ctx;
	if (n > o->maxbatch)
		o->maxbatch = n;
	for (int k = 0; k < n; k++)
		seen_one(o, &c[k]);
}

static void observers(void)
{
	gf_scene s;
	gf_scene_defaults(&s);
	gf_engine_config cfg = {
		.n = 200, .area_fraction = 0.5, .restitution = 0.7, .tc_time = s.tc_time, .shear_rate = 1.0,
		.temperature = s.temperature, .melt = s.melt, .init = s.init, .seed = 7,
	};
	gf_engine *e;
	char err[512];
	CHECKF(gf_engine_new(&cfg, &e, err, sizeof err) == 0, "%s", err);
	seen a = { .hash = 14695981039346656037ull, .ordered = 1 }, b = a;
	CHECK(gf_engine_observe(e, seen_each, &a) == 0);
	CHECK(gf_engine_observe_batch(e, seen_batch, &b) == 0);
	uint64_t c0 = gf_engine_collisions(e);
	static const uint64_t slices[] = { 1, 63, 64, 65, 1000, 7, 128 };
	for (size_t k = 0; k < sizeof slices / sizeof slices[0]; k++) {
		CHECK(gf_engine_advance(e, slices[k], INFINITY) == 0);
		uint64_t done = gf_engine_collisions(e) - c0;
		CHECKF(a.n == done && b.n == done, "after %llu collisions: %llu and %llu seen",
		       (unsigned long long)done, (unsigned long long)a.n, (unsigned long long)b.n);
	}
	CHECK(a.hash == b.hash && a.ordered && b.ordered && b.maxbatch == GF_ENGINE_BATCH);
	gf_engine_free(e);
	printf("observers: %llu collisions to each, in order, in batches of at most %d\n",
	       (unsigned long long)a.n, b.maxbatch);
}

/* gf_engine_profile is gf_engine_state's y and v_x, bit for bit, under
 * shear after disks have crossed the y boundary (302 disks: four at a
 * time, and two left over). */
static void profile(void)
{
	gf_scene s;
	gf_run *r;
	char err[512];
	gf_scene_defaults(&s);
	s.count = 302;
	s.equilibrate = 0;
	s.measure = 0;
	CHECKF(gf_run_new(&s, &r, err, sizeof err) == 0, "%s", err);
	gf_engine *e = gf_run_engine(r);
	double xy[604], v[604], y[302], vx[302];
	for (int k = 0; k < 5; k++) {
		CHECK(gf_engine_advance(e, 997, INFINITY) == 0);
		gf_engine_state(e, xy, v);
		gf_engine_profile(e, y, vx);
		for (int i = 0; i < 302; i++)
			CHECKF(!memcmp(&y[i], &xy[2 * i + 1], sizeof(double)) && !memcmp(&vx[i], &v[2 * i], sizeof(double)),
			       "disk %d: profile (%.17g, %.17g), state (%.17g, %.17g)", i, y[i], vx[i], xy[2 * i + 1], v[2 * i]);
	}
	gf_run_free(r);
	printf("profile: y and v_x as gf_engine_state's, bitwise\n");
}

#include "state_copy.h"

static gf_run *copy_of(const gf_scene *s, const gf_run *r)
{
	gf_run *ret;
	char err[512];
	CHECKF(copy_run(s, r, &ret, err, sizeof err, NULL, NULL) == 0, "%s", err);
	return ret;
}

/* With local_flow, a run saved and loaded mid-measurement (its slab sums
 * pending) goes on bit for bit, and its local-flow state is in the table. */
static void continuation(void)
{
	gf_scene s;
	gf_scene_defaults(&s);
	s.count = 200;
	s.equilibrate = 20;
	s.measure = 300;
	s.series_every = 37;
	s.observables |= GF_OBS_LOCAL_FLOW;
	char err[512];
	gf_run *a, *ref;
	CHECKF(gf_run_new(&s, &a, err, sizeof err) == 0, "%s", err);
	CHECK(gf_run_new(&s, &ref, err, sizeof err) == 0);
	CHECK(gf_run_step(a, 20050, 0.0) == 0 && gf_run_step(ref, 20050, 0.0) == 0);
	CHECK(gf_run_phase(a) == GF_PHASE_MEASURING);
	gf_state *st;
	CHECK(gf_state_save(a, &st) == 0);
	const gf_field *f = gf_state_find(st, "obs/local_flow", "pending");
	CHECK(f && f->dims[0] == (uint64_t)(4 + 3 * s.profile_bins));
	CHECK(((const double *)f->data)[0] > 0);   /* ticks in the open block */
	gf_state_free(st);
	gf_run *b = copy_of(&s, a);
	CHECK(gf_run_digest(a) == gf_run_digest(b));
	gf_run_free(a);
	while (gf_run_phase(b) <= GF_PHASE_MEASURING)
		CHECK(gf_run_step(b, 7777, 1.0) == 0);
	while (gf_run_phase(ref) <= GF_PHASE_MEASURING)
		CHECK(gf_run_step(ref, 5000, 1.0) == 0);
	CHECK(gf_run_digest(b) == gf_run_digest(ref));
	gf_report rb, rr;
	gf_run_report(b, &rb);
	gf_run_report(ref, &rr);
	for (int k = GF_AVG_T_LOCAL; k <= GF_AVG_N1_K_LOCAL; k++)
		CHECK(rb.have[k] && memcmp(&rb.avg[k], &rr.avg[k], sizeof(rb.avg[k])) == 0);
	printf("continuation with local_flow: digest %016llx, T_local %.6g\n",
	       (unsigned long long)gf_run_digest(b), rb.avg[GF_AVG_T_LOCAL].mean);
	gf_run_free(b);
	gf_run_free(ref);
}

/* obs_series_push out of memory: a full series grows by a sixteenth when
 * it cannot double (nothing lost: the old code dropped a point here), and
 * when nothing can be allocated forgets a stored point first, else the
 * oldest, keeping every held point at its place. */
static int fail_allocs;
static void *failing_realloc(void *p, size_t n) { return fail_allocs-- > 0 ? NULL : realloc(p, n); }

static void series_oom(void)
{
	enum { CAP = 64 };
	gf_series s;
	memset(&s, 0, sizeof(s));
	s.cap = CAP;
	s.every = 10;
	s.step = malloc(sizeof(*s.step) * CAP);
	s.time = malloc(sizeof(*s.time) * CAP);
	s.value = malloc(sizeof(*s.value) * CAP);
	CHECK(s.step && s.time && s.value);
	obs_series_realloc = failing_realloc;
	for (int i = 0; i < CAP; i++)
		obs_series_push(&s, 10 * (uint64_t)i, i, i);
	/* doubling fails (3 arrays: the first fails, the other two then succeed
	 * but the room stays CAP), the sixteenth more succeeds: nothing lost */
	fail_allocs = 1;
	obs_series_push(&s, 10 * CAP, CAP, CAP);
	CHECK(s.n == CAP + 1 && s.cap == CAP + CAP / 16 + 1 && s.step[0] == 0 && s.step[CAP] == 10 * CAP);
	while (s.n < s.cap)
		obs_series_push(&s, 10 * (uint64_t)s.count, (double)s.count, (double)s.count);
	/* nothing can be allocated: the caller has stored the first 3, so the
	 * oldest of those is forgotten, and every unstored point kept */
	s.stored = 3;
	int64_t n = s.n;
	fail_allocs = 1000;
	obs_series_push(&s, 10 * (uint64_t)s.count, (double)s.count, (double)s.count);
	CHECK(s.n == n && s.step[0] == 10 && s.step[s.n - 1] == 10 * (uint64_t)(s.count - 1));
	for (int64_t i = 1; i < s.n; i++)
		CHECK(s.step[i] == s.step[i - 1] + 10);
	/* and with none of them stored, the oldest goes from the front: the
	 * points held keep their places, point count - n + i at i */
	s.stored = 1;   /* the one forgotten above */
	obs_series_push(&s, 10 * (uint64_t)s.count, (double)s.count, (double)s.count);
	CHECK(s.n == n);
	for (int64_t i = 0; i < s.n; i++)
		CHECK(s.step[i] == 10 * (uint64_t)(s.count - s.n + i));
	fail_allocs = 0;
	obs_series_realloc = realloc;
	free(s.step);
	free(s.time);
	free(s.value);
	printf("series: out of memory grows by a sixteenth, then forgets a stored point first\n");
}

static void series_cost(void)
{
	gf_scene s;
	char msg[512];
	gf_scene_defaults(&s);
	double f = gf_scene_series_overhead(&s, msg, sizeof(msg));
	CHECKF(f > 0 && f < 0.1 && !msg[0], "default scene: %g '%s'", f, msg);
	s.count = 1000000;
	f = gf_scene_series_overhead(&s, msg, sizeof(msg));
	CHECKF(f > 50 && strstr(msg, "sampling.series_every = 400 at N = 1000000") &&
	       strstr(msg, "(shear_rate)") && strstr(msg, ">= 250000"), "N = 10^6: %g '%s'", f, msg);
	s.series_every = 250000;       /* the value the sentence names: a tenth */
	CHECKF(fabs(gf_scene_series_overhead(&s, msg, sizeof(msg)) - 0.1) < 1e-12 && !msg[0],
	       "at the named value: '%s'", msg);
	/* an N that 4 does not divide: the value named still keeps it at most a
	 * tenth (rounded up, not down) */
	s.count = 1000003;
	s.series_every = 400;
	CHECK(gf_scene_series_overhead(&s, msg, sizeof(msg)) > 1);
	const char *at = strstr(msg, ">= ");
	CHECKF(at && sscanf(at + 3, "%" SCNd64, &s.series_every) == 1, "'%s'", msg);
	f = gf_scene_series_overhead(&s, msg, sizeof(msg));
	CHECKF(f <= 0.1 && !msg[0], "N = 1000003 at the named series_every %lld: %.10g",
	       (long long)s.series_every, f);
	s.count = 1000000;
	s.series_every = 400;
	s.observables = GF_OBS_TEMPERATURE | GF_OBS_STRESS;
	CHECK(gf_scene_series_overhead(&s, NULL, 0) == 0.0);
	s.observables |= GF_OBS_LOCAL_FLOW;
	CHECK(gf_scene_series_overhead(&s, msg, sizeof(msg)) > 50 && strstr(msg, "(local_flow)"));
}

int main(void)
{
	series_cost();
	series_oom();
	continuation();
	angle_bins();
	angle_zones();
	angle_batches(0);   /* the default bins */
	angle_batches(5);
	trig();
	observers();
	profile();
	plug();
	uniform_shear();
	printf("test-observe: all passed\n");
	return 0;
}
