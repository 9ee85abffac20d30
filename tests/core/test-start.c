/* test-start.c - the dense random start (init: random above nu = 0.45): a
 * lattice melted by hard-disk Monte Carlo sweeps up to nu = 0.72, the
 * dense fluid start (compressed from nu = 0.3) from 0.72 to 0.82.  No two
 * disks overlap (the closest pair over all pairs, by brute force here, and
 * the engine's own check), the sweeps do melt the lattice's global
 * orientational order, the fluid start at nu = 0.75 and 0.8 is as
 * disordered as an equilibrium hard-disk fluid, and the start is a function
 * of the seed. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "../check.h"
#include "granflow/granflow.h"
#include "granflow/structure.h"
#include "engine_impl.h"   /* engine_alloc, engine_set_simd, init_positions */

static gf_engine *make(int64_t n, double nu, int init, double melt, uint64_t seed)
{
	gf_engine_config c = {
		.n = n, .area_fraction = nu, .restitution = 0.7, .tc_time = 1e-6, .shear_rate = 1.0,
		.temperature = 1.0, .melt = melt, .init = init, .seed = seed,
	};
	char err[512];
	gf_engine *g = NULL;
	int rc = gf_engine_new(&c, &g, err, sizeof(err));
	CHECKF(rc == 0, "gf_engine_new N=%lld nu=%g: %s", (long long)n, nu, err);
	return g;
}

/* Global |<psi6>| of the configuration, and into *cryst (if not NULL) the
 * crystalline fraction by the crystal status's rule (structure.h: |psi6| >
 * GF_CRYSTAL_PSI6 and at least GF_CRYSTAL_NEIGH neighbours). */
static double order(gf_engine *g, double *cryst)
{
	int n = (int)gf_engine_n(g);
	double *xy = malloc(sizeof(double) * 2 * (size_t)n);
	double *re = malloc(sizeof(double) * (size_t)n), *im = malloc(sizeof(double) * (size_t)n);
	int *nn = malloc(sizeof(int) * (size_t)n);
	gf_structure_workspace *ws = gf_structure_workspace_new(n);
	CHECK(xy && re && im && nn && ws);
	gf_engine_state(g, xy, NULL);
	double glob = NAN, mabs = NAN;
	CHECK(gf_psi6(ws, xy, n, gf_engine_sigma(g), gf_engine_le_offset(g), re, im, nn) == 0);
	CHECK(gf_psi6_summary(re, im, n, &glob, &mabs) == 0);
	int c = 0;
	for (int i = 0; i < n; i++)
		c += hypot(re[i], im[i]) > GF_CRYSTAL_PSI6 && nn[i] >= GF_CRYSTAL_NEIGH;
	if (cryst)
		*cryst = (double)c / n;
	gf_structure_workspace_free(ws);
	free(xy); free(re); free(im); free(nn);
	return glob;
}

static double global_psi6(gf_engine *g)
{
	return order(g, NULL);
}

/* Closest pair over all pairs of the start (time 0: the Lees-Edwards offset
 * is 0, so the nearest image is the periodic one), in sigma. */
static double closest_pair(gf_engine *g)
{
	int n = (int)gf_engine_n(g);
	double *xy = malloc(sizeof(double) * 2 * (size_t)n), best = INFINITY;
	CHECK(xy && gf_engine_le_offset(g) == 0.0);
	gf_engine_state(g, xy, NULL);
	for (int i = 0; i < n; i++)
		for (int j = i + 1; j < n; j++) {
			double dx = xy[2 * j] - xy[2 * i], dy = xy[2 * j + 1] - xy[2 * i + 1];
			dx -= floor(dx + 0.5);
			dy -= floor(dy + 0.5);
			best = fmin(best, dx * dx + dy * dy);
		}
	free(xy);
	return sqrt(best) / gf_engine_sigma(g);
}

/* The start's checks four disks at a time (init.c: mc_near, mc_room) and
 * one by one give bitwise the same positions: the dense fluid start (the
 * push's one-by-one check, the growth sweeps' and the melt's checks), the
 * melted lattice, random sequential addition, with and without the
 * periodic wrap (small boxes). */
static void simd_agrees(void)
{
	static const struct { int64_t n; double nu; } cases[] = {
		{ 5000, 0.3 }, { 4096, 0.6 }, { 4096, 0.8 }, { 1000, 0.76 }, { 40, 0.8 }, { 20, 0.76 },
	};
	for (size_t k = 0; k < sizeof(cases) / sizeof(cases[0]); k++) {
		gf_engine_config c = {
			.n = cases[k].n, .area_fraction = cases[k].nu, .restitution = 0.7, .tc_time = 1e-6,
			.shear_rate = 1.0, .temperature = 1.0, .melt = 20, .init = GF_INIT_RANDOM, .seed = 11 + k,
		};
		gf_engine *v = engine_alloc(&c), *s = engine_alloc(&c);
		CHECK(v && s);
		if (!engine_set_simd(v, 1)) {
			printf("start checks: this CPU has no AVX2, only the scalar checks run\n");
			gf_engine_free(v); gf_engine_free(s);
			return;
		}
		engine_set_simd(s, 0);
		char err[512];
		CHECKF(init_positions(v, err, sizeof(err)) == 0, "%s", err);
		CHECKF(init_positions(s, err, sizeof(err)) == 0, "%s", err);
		int same = 1;
		for (int32_t i = 0; i < v->n; i++)
			same &= memcmp(&v->p[i].x, &s->p[i].x, sizeof(double)) == 0 &&
				memcmp(&v->p[i].y, &s->p[i].y, sizeof(double)) == 0;
		CHECKF(same, "N=%lld nu=%g: the AVX2 and the scalar start differ", (long long)cases[k].n,
		       cases[k].nu);
		gf_engine_free(v); gf_engine_free(s);
	}
	printf("start checks: AVX2 and scalar give the same starts\n");
}

int main(void)
{
	simd_agrees();

	/* no overlaps: from one cell (N = 6, every pair) to dense and large */
	static const struct { int64_t n; double nu; } cases[] = {
		{ 6, 0.5 }, { 40, 0.7 }, { 1000, 0.46 }, { 1000, 0.6 }, { 4096, 0.8 }, { 2000, 0.88 },
		{ 20, 0.76 }, { 40, 0.8 }, { 1000, 0.73 }, { 1024, 0.82 },
	};
	for (size_t k = 0; k < sizeof(cases) / sizeof(cases[0]); k++) {
		gf_engine *g = make(cases[k].n, cases[k].nu, GF_INIT_RANDOM, 20, 7 + k);
		double md = closest_pair(g);
		CHECK(gf_engine_min_distance(g) >= 1.0 - 1e-9);
		printf("dense random start N=%lld nu=%.2f: closest pair %.9f sigma, global psi6 %.3f\n",
		       (long long)cases[k].n, cases[k].nu, md, cases[k].n >= 40 ? global_psi6(g) : NAN);
		CHECKF(md >= 1.0 - 1e-9, "N=%lld nu=%g: closest pair at %.12g sigma", (long long)cases[k].n,
		       cases[k].nu, md);
		CHECKF(gf_engine_advance(g, 20 * (uint64_t)cases[k].n, INFINITY) == 0, "%s", gf_engine_error(g));
		gf_engine_free(g);
	}

	/* the sweeps melt the lattice: at nu = 0.5, N = 4096 the lattice (no
	 * sweeps) has |<psi6>| near 1; 20 sweeps leave little of the orientational
	 * order (0.08 here), 100 less still (0.005) */
	gf_engine *g0 = make(4096, 0.5, GF_INIT_RANDOM, 0, 3);
	gf_engine *g20 = make(4096, 0.5, GF_INIT_RANDOM, 20, 3);
	gf_engine *g100 = make(4096, 0.5, GF_INIT_RANDOM, 100, 3);
	double p0 = global_psi6(g0), p20 = global_psi6(g20), p100 = global_psi6(g100);
	printf("nu=0.5 N=4096 global psi6: no sweeps %.4f, 20 sweeps %.4f, 100 sweeps %.4f\n", p0, p20, p100);
	CHECK(p0 > 0.95);   /* near-triangular, with vacancies: not quite 1 */
	CHECK(p20 < 0.3);
	CHECK(p100 < p20);

	/* the dense fluid start is a fluid.  The independent reference: the
	 * equilibrium hard-disk fluid at nu = 0.68 (below freezing), N = 4096,
	 * from the lattice (init: lattice) melted by 300 elastic unsheared
	 * collisions per disk, then sampled 4 times 100 collisions per disk
	 * apart, 2 seeds.  Global |<psi6>| is a sum of N local phases
	 * correlated over a few spacings, so its scale is that of the fluid's
	 * correlation area over N, not 0: the check is on the RMS over seeds,
	 * at most 3 times the reference's RMS (for independent Rayleigh values
	 * the RMS ratio of 3 over 8 samples exceeds 2.6 with 0.1 %, 3 with
	 * 0.02 % probability; the unmelted lattice reads ~0.95, 14 times it).  The
	 * crystalline fraction of a fluid rises with density; the start's must
	 * stay within 0.1 of the fluid at 0.68 (the lattice start at nu = 0.8
	 * after 20 sweeps read 0.87). */
	double ref2 = 0, refc = 0;
	int refk = 0;
	for (uint64_t seed = 21; seed <= 22; seed++) {
		gf_engine_config c = {
			.n = 4096, .area_fraction = 0.68, .restitution = 1.0, .tc_time = 0, .shear_rate = 0,
			.temperature = 1.0, .melt = 300, .init = GF_INIT_LATTICE, .seed = seed,
		};
		char err[512];
		gf_engine *r = NULL;
		CHECKF(gf_engine_new(&c, &r, err, sizeof(err)) == 0, "%s", err);
		for (int k = 0; k < 4; k++) {
			CHECKF(gf_engine_advance(r, 100 * 4096, INFINITY) == 0, "%s", gf_engine_error(r));
			double cf, p = order(r, &cf);
			ref2 += p * p;
			refc += cf;
			refk++;
		}
		gf_engine_free(r);
	}
	double ref_rms = sqrt(ref2 / refk);
	refc /= refk;
	printf("reference fluid nu=0.68 N=4096 (%d samples): RMS global psi6 %.4f, crystalline %.4f\n", refk,
	       ref_rms, refc);
	CHECK(ref_rms < 0.2);   /* the reference itself melted */
	static const double fluid_nu[] = { 0.75, 0.8 };
	for (int k = 0; k < 2; k++) {
		double p2 = 0, cs = 0;
		for (uint64_t seed = 31; seed <= 33; seed++) {
			gf_engine *f = make(4096, fluid_nu[k], GF_INIT_RANDOM, 20, seed);
			double cf, p = order(f, &cf);
			printf("fluid start nu=%.2f N=4096 seed %llu: global psi6 %.4f, crystalline %.4f\n",
			       fluid_nu[k], (unsigned long long)seed, p, cf);
			p2 += p * p;
			cs += cf;
			gf_engine_free(f);
		}
		double rms = sqrt(p2 / 3), cm = cs / 3;
		printf("fluid start nu=%.2f: RMS global psi6 %.4f (%.2f x the reference), crystalline %.4f "
		       "(reference %+.4f)\n", fluid_nu[k], rms, rms / ref_rms, cm, cm - refc);
		CHECKF(rms <= 3 * ref_rms, "nu=%g: RMS global psi6 %.4f > 3 x %.4f", fluid_nu[k], rms, ref_rms);
		CHECKF(cm <= refc + 0.1, "nu=%g: crystalline %.4f > %.4f + 0.1", fluid_nu[k], cm, refc);
	}

	/* a function of the seed */
	gf_engine *a = make(4096, 0.5, GF_INIT_RANDOM, 20, 3), *b = make(4096, 0.5, GF_INIT_RANDOM, 20, 4);
	CHECK(gf_engine_digest(a) == gf_engine_digest(g20));
	CHECK(gf_engine_digest(b) != gf_engine_digest(g20));
	gf_engine_free(g0); gf_engine_free(g20); gf_engine_free(g100); gf_engine_free(a); gf_engine_free(b);
	return 0;
}
