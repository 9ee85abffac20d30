/* test-structure.c - unit test of src/core/structure.c and structure_profiles.c: g(r), psi6, profiles, crystal status, C(theta) theory. */
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>

#include "granflow/structure.h"

#include "../check.h"

static gsl_rng *rng;

static double sigma_of(double nu, int n)
{
	return sqrt(4.0 * nu / (M_PI * n));
}

static double wrap1(double u)
{
	u -= floor(u + 0.5);
	if (u >= 0.5)
		u -= 1.0;
	return u;
}

static void *xmalloc(size_t sz)
{
	void *p = calloc(1, sz);
	CHECK(p);
	return p;
}

/* ------------------------------------------------ configurations for tests */

static void uniform_points(double *xy, int n)
{
	for (int i = 0; i < 2 * n; i++)
		xy[i] = gsl_rng_uniform(rng) - 0.5;
}

/* Hard-disk grid in the plain periodic box (offset 0), for random
 * sequential addition and Metropolis Monte Carlo. */
#define GRID_CAP 12
typedef struct {
	int m, n, nmax;
	double sig;
	double *xy;
	int *cnt, *idx, *cell;
} hgrid;

static void grid_init(hgrid *g, int nmax, double sig, double *xy)
{
	g->m = (int)floor(1.0 / sig);
	CHECK(g->m >= 3);
	g->n = 0;
	g->nmax = nmax;
	g->sig = sig;
	g->xy = xy;
	g->cnt = xmalloc((size_t)g->m * g->m * sizeof(int));
	g->idx = xmalloc((size_t)g->m * g->m * GRID_CAP * sizeof(int));
	g->cell = xmalloc((size_t)nmax * sizeof(int));
}

static void grid_done(hgrid *g)
{
	free(g->cnt);
	free(g->idx);
	free(g->cell);
}

static int grid_cell(const hgrid *g, double x, double y)
{
	int cx = (int)floor((x + 0.5) * g->m), cy = (int)floor((y + 0.5) * g->m);
	if (cx >= g->m) cx = g->m - 1;
	if (cy >= g->m) cy = g->m - 1;
	return cy * g->m + cx;
}

static void grid_put(hgrid *g, int i)
{
	int c = grid_cell(g, g->xy[2 * i], g->xy[2 * i + 1]);
	CHECK(g->cnt[c] < GRID_CAP);
	g->idx[c * GRID_CAP + g->cnt[c]++] = i;
	g->cell[i] = c;
}

static void grid_remove(hgrid *g, int i)
{
	int c = g->cell[i];
	for (int k = 0; k < g->cnt[c]; k++)
		if (g->idx[c * GRID_CAP + k] == i) {
			g->idx[c * GRID_CAP + k] = g->idx[c * GRID_CAP + --g->cnt[c]];
			return;
		}
	CHECK(0);
}

/* Would a disk at (x, y) overlap any disk but `skip`? */
static int grid_overlap(const hgrid *g, double x, double y, int skip)
{
	int c = grid_cell(g, x, y), cx = c % g->m, cy = c / g->m;
	double s2 = g->sig * g->sig;

	for (int dy = -1; dy <= 1; dy++)
		for (int dx = -1; dx <= 1; dx++) {
			int q = ((cy + dy + g->m) % g->m) * g->m + (cx + dx + g->m) % g->m;
			for (int k = 0; k < g->cnt[q]; k++) {
				int j = g->idx[q * GRID_CAP + k];
				if (j == skip)
					continue;
				double ex = wrap1(g->xy[2 * j] - x), ey = wrap1(g->xy[2 * j + 1] - y);
				if (ex * ex + ey * ey < s2)
					return 1;
			}
		}
	return 0;
}

/* Add disk at (x, y) if it fits; returns 1 if added. */
static int grid_try_add(hgrid *g, double x, double y)
{
	if (g->n >= g->nmax || grid_overlap(g, x, y, -1))
		return 0;
	g->xy[2 * g->n] = x;
	g->xy[2 * g->n + 1] = y;
	grid_put(g, g->n);
	g->n++;
	return 1;
}

/* Random sequential addition up to `target` disks, positions drawn with y
 * outside [ylo, yhi) (ylo = yhi: anywhere). */
static void rsa_fill(hgrid *g, int target, double ylo, double yhi)
{
	long tries = 0;
	while (g->n < target) {
		double x = gsl_rng_uniform(rng) - 0.5, y = gsl_rng_uniform(rng) - 0.5;
		CHECK(++tries < 200000000L);
		if (y >= ylo && y < yhi)
			continue;
		grid_try_add(g, x, y);
	}
}

/* Metropolis sweeps of hard disks, steps uniform in [-delta, delta]^2. */
static double mc_sweeps(hgrid *g, int sweeps, double delta)
{
	long acc = 0;
	for (int s = 0; s < sweeps; s++)
		for (int t = 0; t < g->n; t++) {
			int i = (int)gsl_rng_uniform_int(rng, (unsigned long)g->n);
			double x = wrap1(g->xy[2 * i] + delta * (2 * gsl_rng_uniform(rng) - 1));
			double y = wrap1(g->xy[2 * i + 1] + delta * (2 * gsl_rng_uniform(rng) - 1));
			if (grid_overlap(g, x, y, i))
				continue;
			grid_remove(g, i);
			g->xy[2 * i] = x;
			g->xy[2 * i + 1] = y;
			grid_put(g, i);
			acc++;
		}
	return (double)acc / ((double)sweeps * g->n);
}

/* A patch of triangular lattice, spacing a, one bond along angle alpha,
 * cols x rows sites centred at the origin; returns the count. */
static int tri_patch(double *xy, int cols, int rows, double a, double alpha)
{
	double h = a * sqrt(3.0) / 2.0, ca = cos(alpha), sa = sin(alpha);
	int n = 0;
	for (int r = 0; r < rows; r++)
		for (int c = 0; c < cols; c++) {
			double x = (c + 0.5 * (r & 1) - 0.5 * (cols - 1)) * a, y = (r - 0.5 * (rows - 1)) * h;
			xy[2 * n] = wrap1(ca * x - sa * y);
			xy[2 * n + 1] = wrap1(sa * x + ca * y);
			n++;
		}
	return n;
}

/* Square lattice filling the box, m x m sites. */
static int square_box(double *xy, int m)
{
	int n = 0;
	for (int r = 0; r < m; r++)
		for (int c = 0; c < m; c++) {
			xy[2 * n] = wrap1(-0.5 + (c + 0.25) / m);
			xy[2 * n + 1] = wrap1(-0.5 + (r + 0.25) / m);
			n++;
		}
	return n;
}

/* Triangular lattice filling the box: M per row, R (even) rows at spacing
 * 1/R, which is sqrt(3)/2 a to the relative error |2M/(sqrt 3 R) - 1|. */
static int tri_box(double *xy, int M, int R)
{
	int n = 0;
	for (int r = 0; r < R; r++)
		for (int c = 0; c < M; c++) {
			xy[2 * n] = wrap1(-0.5 + (c + 0.25 + 0.5 * (r & 1)) / M);
			xy[2 * n + 1] = wrap1(-0.5 + (r + 0.25) / R);
			n++;
		}
	return n;
}

/* -------------------------------------------------------- brute reference */

/* Independent O(n^2 images) pair histogram: explicit image loops. */
static void brute_hist(const double *xy, int n, double sig, double off, double rmax, int bins,
		       uint64_t *hist)
{
	double rc = rmax * sig;
	int K = (int)ceil(rc) + 2;
	for (int i = 0; i < n; i++)
		for (int j = i; j < n; j++)
			for (int ky = -K; ky <= K; ky++)
				for (int kx = -K - 1; kx <= K + 1; kx++) {
					if (i == j && (ky < 0 || (ky == 0 && kx <= 0)))
						continue;
					double dx = xy[2 * j] + kx + ky * off - xy[2 * i];
					double dy = xy[2 * j + 1] + ky - xy[2 * i + 1];
					double r = sqrt(dx * dx + dy * dy) / sig;
					if (r < rmax) {
						int b = (int)(r / rmax * bins);
						hist[b < bins ? b : bins - 1]++;
					}
				}
}

/* ------------------------------------------------------------------ tests */

static void test_errors(void)
{
	gf_structure_workspace *ws = gf_structure_workspace_new(4);
	double xy[8] = { 0.1, 0.1, -0.2, 0.3, 0.3, -0.4, 0.0, 0.0 }, v[8] = {0};
	double re[4], im[4], g[10], val = 7.0;
	uint64_t hist[10] = {0};
	gf_profiles *p = gf_profiles_new(4, 2);
	gf_crystal cr;

	CHECK(gf_structure_workspace_new(0) == NULL);
	CHECK(gf_structure_workspace_free(NULL) == NULL);
	CHECK(gf_profiles_new(0, 4) == NULL && gf_profiles_new(4, 0) == NULL);
	CHECK(gf_profiles_free(NULL) == NULL);
	CHECK(ws && p);
	/* g(r) */
	CHECK(gf_gr_accumulate(ws, xy, 5, 0.1, 0, 3, 10, hist) == -EINVAL);
	CHECK(gf_gr_accumulate(ws, xy, 0, 0.1, 0, 3, 10, hist) == -EINVAL);
	CHECK(gf_gr_accumulate(ws, xy, 4, 0.1, 0, 3, 0, hist) == -EINVAL);
	CHECK(gf_gr_accumulate(ws, xy, 4, 0.0, 0, 3, 10, hist) == -EINVAL);
	CHECK(gf_gr_accumulate(ws, xy, 4, 0.1, 0, NAN, 10, hist) == -EINVAL);
	CHECK(gf_gr_accumulate(ws, xy, 4, 0.1, NAN, 3, 10, hist) == -EINVAL);
	CHECK(gf_gr_accumulate(ws, xy, 4, 0.1, 0, 20.5, 10, hist) == -EINVAL); /* 2.05 L */
	for (int b = 0; b < 10; b++)
		CHECK(hist[b] == 0);
	CHECK(gf_gr_accumulate(ws, xy, 4, 0.1, 0, 20.0, 10, hist) == 0); /* 2 L: allowed */
	CHECK(gf_gr_normalize(hist, 10, 3, 4, 0.5, 0, g) == -EINVAL);
	CHECK(gf_gr_normalize(hist, 10, 3, 1, 0.5, 1, g) == -EINVAL);
	CHECK(gf_gr_normalize(hist, 0, 3, 4, 0.5, 1, g) == -EINVAL);
	CHECK(gf_gr_normalize(hist, 10, 3, 4, 0.0, 1, g) == -EINVAL);
	CHECK(gf_gr_normalize(hist, 10, -3, 4, 0.5, 1, g) == -EINVAL);
	for (int b = 0; b < 10; b++)
		g[b] = 1.0;
	/* bins of width 0.3: none lies inside [1, 1.1] */
	CHECK(gf_gr_contact(g, 10, 3.0, 0.1, &val) == -EINVAL && val == 7.0);
	CHECK(gf_gr_contact(g, 10, 3.0, 0.0, &val) == -EINVAL);
	CHECK(gf_gr_contact(g, 0, 3.0, 0.1, &val) == -EINVAL);
	/* width 0.01 of rmax 1.2: bins [1.0, 1.01) .. 2 bins in [1, 1.02] -> too few */
	{
		double gg[120];
		for (int b = 0; b < 120; b++)
			gg[b] = 2.0;
		CHECK(gf_gr_contact(gg, 120, 1.2, 0.02, &val) == -EINVAL && val == 7.0);
		CHECK(gf_gr_contact(gg, 120, 1.2, 0.03, &val) == 0 && fabs(val - 2.0) < 1e-12);
		gg[101] = NAN;
		CHECK(gf_gr_contact(gg, 120, 1.2, 0.03, &val) == -EINVAL);
	}
	/* psi6 */
	CHECK(gf_psi6(ws, xy, 5, 0.1, 0, re, im, NULL) == -EINVAL);
	CHECK(gf_psi6(ws, xy, 0, 0.1, 0, re, im, NULL) == -EINVAL);
	CHECK(gf_psi6(ws, xy, 4, -1, 0, re, im, NULL) == -EINVAL);
	CHECK(gf_psi6(ws, xy, 4, 0.1, 0, re, im, NULL) == 0);
	CHECK(gf_psi6_summary(re, im, 0, &val, NULL) == -EINVAL);
	/* profiles and status */
	CHECK(gf_crystal_status(ws, p, &cr) == -EINVAL); /* no data yet */
	CHECK(gf_crystal_profiles(ws, xy, v, 3, 0.1, 0, 1, p) == -EINVAL); /* p holds 2 */
	CHECK(gf_crystal_profiles(ws, xy, v, 2, 0.1, 0, INFINITY, p) == -EINVAL);
	CHECK(gf_crystal_profiles(ws, xy, v, 2, 0, 0, 1, p) == -EINVAL);
	CHECK(gf_crystal_profiles(ws, xy, v, 2, 0.1, 0, 1, p) == 0);
	{
		gf_structure_workspace *w1 = gf_structure_workspace_new(1);
		CHECK(gf_crystal_status(w1, p, &cr) == -EINVAL); /* p->n = 2 > 1 */
		gf_structure_workspace_free(w1);
	}
	CHECK(gf_crystal_status(ws, p, &cr) == 0 && cr.state == GF_CRYSTAL_FLUID);
	/* theory */
	CHECK(gf_ctheta_theory(1.0, 0.7, 10, g) == -EINVAL);
	CHECK(gf_ctheta_theory(0.0, 0.7, 10, g) == -EINVAL);
	CHECK(gf_ctheta_theory(0.5, 1.5, 10, g) == -EINVAL);
	CHECK(gf_ctheta_theory(0.5, 0.7, 0, g) == -EINVAL);
	CHECK(isnan(gf_theory_temperature(0.5, -0.1)) && isnan(gf_theory_temperature(1.0, 0.5)));
	CHECK(isinf(gf_theory_temperature(0.5, 1.0)));
	gf_profiles_free(p);
	gf_structure_workspace_free(ws);
}

/* Ideal gas: every bin within its Poisson error of 1; cells against brute force. */
static void test_gr_ideal(void)
{
	const int n = 500, bins = 50, samples = 200;
	const double nu = 0.5, rmax = 5.0, off = 0.2371;
	double sig = sigma_of(nu, n), *xy = xmalloc(2 * n * sizeof(double)), g[50], worst = 0, chi2 = 0;
	uint64_t hist[50] = {0}, h1[50] = {0}, h2[50] = {0};
	gf_structure_workspace *ws = gf_structure_workspace_new(n);

	CHECK(rmax * sig < 0.25); /* the cell-list path */
	for (int s = 0; s < samples; s++) {
		uniform_points(xy, n);
		CHECK(gf_gr_accumulate(ws, xy, n, sig, off, rmax, bins, hist) == 0);
	}
	CHECK(gf_gr_normalize(hist, bins, rmax, n, nu, samples, g) == 0);
	for (int b = 0; b < bins; b++) {
		/* expected count: pairs n(n-1)/2 times the annulus area over the box */
		double r1 = b * rmax / bins * sig, r2 = (b + 1) * rmax / bins * sig;
		double expect = samples * 0.5 * n * (n - 1) * M_PI * (r2 * r2 - r1 * r1);
		double z = (g[b] - 1.0) * sqrt(expect);
		CHECKF(fabs(z) < 4.5, "bin %d g %.5f expect %.0f z %.2f", b, g[b], expect, z);
		if (fabs(z) > worst)
			worst = fabs(z);
		chi2 += z * z;
	}
	/* chi^2 with 50 dof: mean 50, sd 10 */
	CHECKF(chi2 < 50 + 5 * 10, "chi2 %.1f", chi2);
	printf("g(r) ideal gas: N=%d, %d samples, %d bins to %.0f sigma: max |z| %.2f, chi2 %.1f/50, "
	       "g[0] %.4f g[49] %.4f\n", n, samples, bins, rmax, worst, chi2, g[0], g[49]);

	/* Cells against explicit images, and pair-order symmetry (each pair once). */
	uniform_points(xy, n);
	CHECK(gf_gr_accumulate(ws, xy, n, sig, off, rmax, bins, h1) == 0);
	brute_hist(xy, n, sig, off, rmax, bins, h2);
	uint64_t tot = 0;
	for (int b = 0; b < bins; b++) {
		CHECKF(h1[b] == h2[b], "bin %d cells %llu brute %llu", b,
		       (unsigned long long)h1[b], (unsigned long long)h2[b]);
		tot += h1[b];
	}
	for (int i = 0; i < n / 2; i++) { /* reverse the order of the disks */
		double t0 = xy[2 * i], t1 = xy[2 * i + 1];
		xy[2 * i] = xy[2 * (n - 1 - i)];
		xy[2 * i + 1] = xy[2 * (n - 1 - i) + 1];
		xy[2 * (n - 1 - i)] = t0;
		xy[2 * (n - 1 - i) + 1] = t1;
	}
	memset(h2, 0, sizeof h2);
	CHECK(gf_gr_accumulate(ws, xy, n, sig, off, rmax, bins, h2) == 0);
	for (int b = 0; b < bins; b++)
		CHECK(h1[b] == h2[b]);
	printf("g(r) cells == explicit images, reversed order identical: %llu pairs\n",
	       (unsigned long long)tot);

	/* Ranges beyond 1/4 and beyond the box: small N against explicit images. */
	{
		const double rr[3] = { 12.0, 20.0, 1.9 / 0.35 };
		const int nn[3] = { 60, 10, 3 };
		for (int t = 0; t < 3; t++) {
			double s = t < 2 ? 0.025 : 0.35;
			if (t == 1)
				s = 0.06; /* 1.2 L */
			memset(h1, 0, sizeof h1);
			memset(h2, 0, sizeof h2);
			uniform_points(xy, nn[t]);
			CHECK(gf_gr_accumulate(ws, xy, nn[t], s, off, rr[t], bins, h1) == 0);
			brute_hist(xy, nn[t], s, off, rr[t], bins, h2);
			for (int b = 0; b < bins; b++)
				CHECKF(h1[b] == h2[b], "range %.2f L bin %d: %llu vs %llu", rr[t] * s, b,
				       (unsigned long long)h1[b], (unsigned long long)h2[b]);
		}
		/* one disk alone: its images at distances 1 (x) and |(off, 1)| */
		memset(h1, 0, sizeof h1);
		xy[0] = 0.1; xy[1] = 0.2;
		CHECK(gf_gr_accumulate(ws, xy, 1, 0.1, 0.3, 11.0, 44, h1) == 0); /* bins of 0.25 sigma */
		CHECK(h1[40] == 1);                 /* kx = 1: r = 10 sigma */
		CHECK(h1[(int)(sqrt(1.09) * 10 / 0.25)] == 1); /* ky = 1: (0.3, 1) */
		uint64_t t1 = 0;
		for (int b = 0; b < 44; b++)
			t1 += h1[b];
		CHECK(t1 == 2); /* (-0.7, 1) is 12.2 sigma away */
	}
	free(xy);
	gf_structure_workspace_free(ws);
}

/* Two disks across y = +-1/2: the distance follows the Lees-Edwards offset. */
static void test_le_pair(void)
{
	gf_structure_workspace *ws = gf_structure_workspace_new(2);
	const double sig = 0.01, rmax = 5.0;
	const int bins = 40;
	double re[2], im[2];
	int nn[2];
	/* {off, xA}: B sits so that its image above is (0.012, 0.02) from A */
	const double cases[3][2] = { { 0.3, 0.1 }, { -0.45, 0.45 }, { 0.49, -0.495 } };

	for (int c = 0; c < 3; c++) {
		double off = cases[c][0], xa = cases[c][1];
		double xy[4] = { xa, 0.49, wrap1(xa + 0.012 - off), -0.49 };
		uint64_t h[40] = {0}, h0[40] = {0}, tot = 0, tot0 = 0;
		int b = (int)(sqrt(0.012 * 0.012 + 0.02 * 0.02) / sig / (rmax / bins));

		CHECK(gf_gr_accumulate(ws, xy, 2, sig, off, rmax, bins, h) == 0);
		CHECK(gf_gr_accumulate(ws, xy, 2, sig, 0.0, rmax, bins, h0) == 0);
		for (int k = 0; k < bins; k++) {
			tot += h[k];
			tot0 += h0[k];
		}
		CHECKF(h[b] == 1 && tot == 1, "case %d", c);
		CHECK(tot0 == 0); /* without the offset they are far apart */
		/* the image path (range > 1/4) agrees */
		memset(h, 0, sizeof h);
		CHECK(gf_gr_accumulate(ws, xy, 2, sig, off, 30.0, 6, h) == 0);
		CHECK(h[0] == 1 && h[1] == 0);
		/* psi6 sees the pair too: one bond at atan2(0.02, 0.012) from A */
		CHECK(gf_psi6(ws, xy, 2, 0.02, off, re, im, nn) == 0);
		double th = atan2(0.02, 0.012);
		CHECK(nn[0] == 1 && nn[1] == 1);
		CHECK(fabs(re[0] - cos(6 * th)) < 1e-9 && fabs(im[0] - sin(6 * th)) < 1e-9);
		CHECK(fabs(re[1] - cos(6 * th)) < 1e-9 && fabs(im[1] - sin(6 * th)) < 1e-9);
	}
	printf("LE pair across y = +-1/2: found at r = 2.332 sigma for offsets 0.3, -0.45, 0.49\n");
	gf_structure_workspace_free(ws);
}

/* Perfect triangular lattice: first g(r) peak at a; |psi6| = 1. */
static void test_lattices(void)
{
	const int cols = 30, rows = 30, nmax = 40 * 40;
	double *xy = xmalloc(2 * nmax * sizeof(double)), *re = xmalloc(nmax * sizeof(double)),
	       *im = xmalloc(nmax * sizeof(double));
	int *nn = xmalloc(nmax * sizeof(int));
	gf_structure_workspace *ws = gf_structure_workspace_new(nmax);
	const double a = 0.02, sig = a / 1.105, alpha[2] = { 0.0, 0.1234 };
	uint64_t h[300] = {0};

	for (int t = 0; t < 2; t++) {
		int n = tri_patch(xy, cols, rows, a, alpha[t]), interior = 0;
		CHECK(gf_psi6(ws, xy, n, sig, 0.0, re, im, nn) == 0);
		for (int r = 2; r < rows - 2; r++)
			for (int c = 2; c < cols - 2; c++) {
				int i = r * cols + c;
				CHECK(nn[i] == 6);
				CHECKF(fabs(hypot(re[i], im[i]) - 1.0) < 1e-12, "|psi6| - 1 = %g",
				       hypot(re[i], im[i]) - 1.0);
				CHECK(fabs(re[i] - cos(6 * alpha[t])) < 1e-12);
				CHECK(fabs(im[i] - sin(6 * alpha[t])) < 1e-12);
				interior++;
			}
		CHECK(interior == 26 * 26);
		if (t == 0) {
			/* g(r) histogram with bins of 0.01 sigma to 3 sigma */
			CHECK(gf_gr_accumulate(ws, xy, n, sig, 0.0, 3.0, 300, h) == 0);
			int first = -1, peak = 0;
			for (int b = 0; b < 300; b++) {
				if (first < 0 && h[b])
					first = b;
				if (b < 150 && h[b] > h[peak]) /* the first shell below 1.5 sigma */
					peak = b;
			}
			CHECKF(first == 110 && peak == 110, "first %d peak %d", first, peak);
			/* every bond once: rows (cols - 1) in rows, (rows - 1)(2 cols - 1) between */
			CHECK(h[110] == (uint64_t)(rows * (cols - 1) + (rows - 1) * (2 * cols - 1)));
			/* next shell at sqrt(3) a = 1.914 sigma */
			int second = -1;
			for (int b = 111; b < 300 && second < 0; b++)
				if (h[b])
					second = b;
			CHECKF(second == (int)(sqrt(3.0) * 1.105 * 100), "second %d", second);
		}
	}
	/* Square lattice filling the box: psi6 = 0 with 4 and with 8 neighbours. */
	{
		const int m = 40;
		int n = square_box(xy, m);
		const double q[2] = { 1.2, 1.02 };
		for (int t = 0; t < 2; t++) {
			CHECK(gf_psi6(ws, xy, n, (1.0 / m) / q[t], 0.0, re, im, nn) == 0);
			for (int i = 0; i < n; i++) {
				CHECK(nn[i] == (t == 0 ? 4 : 8));
				CHECKF(hypot(re[i], im[i]) < 1e-12, "|psi6| %g", hypot(re[i], im[i]));
			}
		}
	}
	printf("lattices: triangular |psi6| = 1 (1e-12) on all interior sites, g(r) first peak in "
	       "[1.10, 1.11) = a, second at sqrt 3 a; square psi6 = 0 with 4 and 8 neighbours\n");
	free(xy);
	free(re);
	free(im);
	free(nn);
	gf_structure_workspace_free(ws);
}

/* Triangular lattice with Gaussian noise: mean |psi6| per noise level. */
static void test_noisy_lattice(void)
{
	const int M = 26, R = 30, n = M * R, reps = 20;
	const double a = 1.0 / M, eta[3] = { 0.05, 0.10, 0.15 }, ref[3] = { 0.92, 0.72, 0.50 };
	const double q[4] = { 1.0, 1.1, 1.2, 1.3 }; /* a / sigma */
	double *xy = xmalloc(2 * n * sizeof(double)), *x0 = xmalloc(2 * n * sizeof(double));
	double *re = xmalloc(n * sizeof(double)), *im = xmalloc(n * sizeof(double));
	gf_structure_workspace *ws = gf_structure_workspace_new(n);
	double meas[4][3], err[4][3];

	CHECK(tri_box(x0, M, R) == n); /* rows 1/30 = 1.00074 sqrt(3)/2 a */
	for (int k = 0; k < 4; k++) {
		double m0;
		CHECK(gf_psi6(ws, x0, n, a / q[k], 0.0, re, im, NULL) == 0);
		CHECK(gf_psi6_summary(re, im, n, NULL, &m0) == 0);
		CHECK(m0 > 0.99999);
	}
	for (int e = 0; e < 3; e++) {
		double s[4] = {0}, s2[4] = {0};
		for (int r = 0; r < reps; r++) {
			for (int i = 0; i < 2 * n; i++)
				xy[i] = wrap1(x0[i] + gsl_ran_gaussian(rng, eta[e] * a));
			for (int k = 0; k < 4; k++) {
				double m;
				CHECK(gf_psi6(ws, xy, n, a / q[k], 0.0, re, im, NULL) == 0);
				CHECK(gf_psi6_summary(re, im, n, NULL, &m) == 0);
				s[k] += m;
				s2[k] += m * m;
			}
		}
		for (int k = 0; k < 4; k++) {
			meas[k][e] = s[k] / reps;
			err[k][e] = sqrt((s2[k] / reps - meas[k][e] * meas[k][e]) / (reps - 1));
		}
	}
	printf("noisy triangular lattice, N=%d, %d realizations, <|psi6|> +- stderr (REFERENCES: %.2f %.2f %.2f):\n",
	       n, reps, ref[0], ref[1], ref[2]);
	for (int k = 0; k < 4; k++)
		printf("  a = %.1f sigma: %.4f +- %.4f, %.4f +- %.4f, %.4f +- %.4f\n", q[k],
		       meas[k][0], err[k][0], meas[k][1], err[k][1], meas[k][2], err[k][2]);
	/* Monotone in the noise at every spacing; at a = 1.1 sigma (nu = 0.75)
	 * the measured values are pinned to +-5 stderr + 0.005 (regression), and
	 * compared with REFERENCES in the report. */
	const double pin[3] = { 0.9197, 0.7183, 0.5085 };
	for (int k = 0; k < 4; k++)
		CHECK(meas[k][0] > meas[k][1] && meas[k][1] > meas[k][2]);
	for (int e = 0; e < 3; e++)
		if (!isnan(pin[e]))
			CHECKF(fabs(meas[1][e] - pin[e]) < 5 * err[1][e] + 0.005, "eta %.2f: %.4f vs %.4f",
			       eta[e], meas[1][e], pin[e]);
	free(xy);
	free(x0);
	free(re);
	free(im);
	gf_structure_workspace_free(ws);
}

/* Lattice orientation (gf_bond_orientation, gf_fold60).
 *
 * Tolerance.  A displacement noise of s lattice spacings per component
 * turns a bond by delta ~ N(0, v), v = 2 s^2 (relative displacement across
 * the bond, small angles).  If the N_b bonds in S were independent, the
 * phase of S = sum exp(6 i (phi + delta_b)) would scatter about 6 phi with
 * variance Var(sin 6 delta) / (N_b E[cos 6 delta]^2) =
 * (1 - exp(-72 v)) / (2 N_b exp(-36 v)), and the orientation (phase / 6)
 * with SE = sqrt of that / 6.  N_b = 3 x (disks used) (6 bonds each, shared
 * by 2).  Bonds that share a disk are correlated so that the first-order
 * turns cancel (a disk displaced sideways turns its 6 bonds by amounts
 * that sum to 0 over the 6 directions); the patch's rim keeps some, so the
 * measured scatter is below SE but not zero: each realization must lie
 * within 4 SE, and the RMS over realizations below SE (printed). */
static void test_orientation(void)
{
	const int cols = 20, rows = 20, nmax = cols * rows, reps = 20;
	const double a = 0.02, sig = a / 1.05;
	const double angles[] = { 0.0, 8.8, 17.5, 29.0, 30.0, -29.0, 45.0, 68.8, 100.0, -130.0, 179.0 };
	const int nang = (int)(sizeof(angles) / sizeof(angles[0]));
	const double noise[2] = { 0.05, 0.10 };
	double *xy = xmalloc(2 * nmax * sizeof(double)), *re = xmalloc(nmax * sizeof(double)),
	       *im = xmalloc(nmax * sizeof(double)), deg, order;
	int *nn = xmalloc(nmax * sizeof(int));
	unsigned char *mask = xmalloc(nmax);
	gf_structure_workspace *ws = gf_structure_workspace_new(nmax);

	/* folding to (-30, 30] modulo 60 */
	{
		const double in[] = { 0, 30, -30, 30.5, 35, -31, 89, 90, 100, 360, -60, -90, 1e-9, -29.999 };
		const double out[] = { 0, 30, 30, -29.5, -25, 29, 29, 30, -20, 0, 0, 30, 1e-9, -29.999 };
		for (int k = 0; k < (int)(sizeof(in) / sizeof(in[0])); k++)
			CHECKF(fabs(gf_fold60(in[k]) - out[k]) < 1e-9, "fold60(%g) = %.12g, want %g", in[k],
			       gf_fold60(in[k]), out[k]);
		CHECK(isnan(gf_fold60(NAN)));
		for (int k = -1000; k <= 1000; k++) {
			double f = gf_fold60(k * 0.731);
			CHECK(f > -30.0 && f <= 30.0);
			CHECK(fabs(remainder(f - k * 0.731, 60.0)) < 1e-9);
		}
	}
	CHECK(gf_bond_orientation(re, im, NULL, 0, &deg, NULL) == -EINVAL);
	/* a perfect patch: every angle exactly, interior disks (6 neighbours) */
	for (int k = 0; k < nang; k++) {
		int n = tri_patch(xy, cols, rows, a, angles[k] * M_PI / 180.0);
		CHECK(gf_psi6(ws, xy, n, sig, 0.0, re, im, nn) == 0);
		for (int i = 0; i < n; i++)
			mask[i] = nn[i] == 6;
		CHECK(gf_bond_orientation(re, im, mask, n, &deg, &order) == 0);
		CHECKF(fabs(gf_fold60(deg - angles[k])) < 1e-9 && deg > -30 && deg <= 30,
		       "perfect patch at %g: orientation %.12g", angles[k], deg);
		CHECK(fabs(order - 1.0) < 1e-12);
		memset(mask, 0, (size_t)n);
		CHECK(gf_bond_orientation(re, im, mask, n, &deg, &order) == -ENODATA);
	}
	printf("orientation: perfect patches at %d angles exact (1e-9 deg); noisy %dx%d patch, %d realizations"
	       " per angle:\n", nang, cols, rows, reps);
	for (int q = 0; q < 2; q++) {
		double v = 2.0 * noise[q] * noise[q], worst = 0, ss = 0, se_mean = 0;
		int cnt = 0;
		for (int k = 0; k < nang; k++)
			for (int r = 0; r < reps; r++) {
				int n = tri_patch(xy, cols, rows, a, angles[k] * M_PI / 180.0), used = 0;
				for (int i = 0; i < 2 * n; i++)
					xy[i] = wrap1(xy[i] + gsl_ran_gaussian(rng, noise[q] * a));
				CHECK(gf_psi6(ws, xy, n, sig, 0.0, re, im, nn) == 0);
				for (int i = 0; i < n; i++) {
					mask[i] = nn[i] >= 6 && hypot(re[i], im[i]) > 0.7;
					used += mask[i];
				}
				CHECK(used > 100);
				CHECK(gf_bond_orientation(re, im, mask, n, &deg, NULL) == 0);
				double nb = 3.0 * used;
				double se = sqrt((1.0 - exp(-72.0 * v)) / (2.0 * nb * exp(-36.0 * v))) / 6.0 *
					    180.0 / M_PI;
				double err = gf_fold60(deg - angles[k]);
				CHECKF(fabs(err) <= 4.0 * se, "noise %.2f, angle %g: orientation %.4f, error %.4f"
				       " > 4 SE = %.4f deg", noise[q], angles[k], deg, err, 4.0 * se);
				CHECK(deg > -30 && deg <= 30);
				if (fabs(err / se) > worst)
					worst = fabs(err / se);
				ss += err * err;
				se_mean += se;
				cnt++;
			}
		se_mean /= cnt;
		printf("  noise %.2f a: RMS error %.4f deg, independent-bond SE %.4f deg (RMS/SE %.2f), worst %.2f SE\n",
		       noise[q], sqrt(ss / cnt), se_mean, sqrt(ss / cnt) / se_mean, worst);
		CHECK(sqrt(ss / cnt) < se_mean);
	}
	free(xy);
	free(re);
	free(im);
	free(nn);
	free(mask);
	gf_structure_workspace_free(ws);
}

/* Random points: <|psi6|> against its exact expectation for independent
 * neighbours, sum over k of Binomial(k; n-1, p) E|sum of k unit phasors|/k. */
static void test_random_points(void)
{
	const int n = 4000, reps = 5, draws = 10000;
	const double nus[2] = { 0.45, 2.0 / 3.0 };
	double *xy = xmalloc(2 * n * sizeof(double)), *re = xmalloc(n * sizeof(double)),
	       *im = xmalloc(n * sizeof(double));
	gf_structure_workspace *ws = gf_structure_workspace_new(n);
	double ek[41];

	/* E|S_k|/k by Monte Carlo with its own stream */
	gsl_rng *r2 = gsl_rng_alloc(gsl_rng_mt19937);
	gsl_rng_set(r2, 777);
	ek[0] = 0.0;
	ek[1] = 1.0;
	for (int k = 2; k <= 40; k++) {
		double acc = 0;
		for (int d = 0; d < draws; d++) {
			double sx = 0, sy = 0;
			for (int j = 0; j < k; j++) {
				double ph = 2 * M_PI * gsl_rng_uniform(r2);
				sx += cos(ph);
				sy += sin(ph);
			}
			acc += hypot(sx, sy) / k;
		}
		ek[k] = acc / draws;
	}
	gsl_rng_free(r2);
	for (int t = 0; t < 2; t++) {
		double sig = sigma_of(nus[t], n), p = M_PI * pow(1.5 * sig, 2), pred = 0, m = 0, glob = 0;
		for (int k = 1; k <= 40; k++)
			pred += gsl_ran_binomial_pdf((unsigned)k, p, (unsigned)(n - 1)) * ek[k];
		for (int r = 0; r < reps; r++) {
			double mm, gg;
			uniform_points(xy, n);
			CHECK(gf_psi6(ws, xy, n, sig, 0.1, re, im, NULL) == 0);
			CHECK(gf_psi6_summary(re, im, n, &gg, &mm) == 0);
			m += mm / reps;
			glob += gg / reps;
		}
		/* stderr of the mean over 20000 disks ~ 0.25/sqrt(20000) = 0.002; MC of E|S_k| ~ 0.001 */
		CHECKF(fabs(m - pred) < 0.012, "nu %.3f: %.4f vs %.4f", nus[t], m, pred);
		CHECK(glob < 0.05);
		printf("random points, mean neighbours %.2f: <|psi6|> = %.4f (independent-neighbour "
		       "expectation %.4f; REFERENCES 0.37 with Voronoi), Psi6 = %.4f\n",
		       (n - 1) * p, m, pred, glob);
	}
	free(xy);
	free(re);
	free(im);
	gf_structure_workspace_free(ws);
}

/* Hard-disk Monte Carlo at nu = 0.3: contact value from the quadratic fit. */
static void test_gr_contact(void)
{
	/* exact on a quadratic */
	{
		double g[100], val;
		for (int b = 0; b < 100; b++) {
			double r = (b + 0.5) * 0.02;
			g[b] = r < 1.0 ? 0.0 : 3.0 - 2.0 * (r - 1) + 5.0 * (r - 1) * (r - 1);
		}
		CHECK(gf_gr_contact(g, 100, 2.0, 0.1, &val) == 0);
		CHECKF(fabs(val - 3.0) < 1e-12, "%.15f", val);
	}
	const int n = 400, blocks = 16, per = 60, bins = 150;
	const double nu = 0.3, rmax = 3.0, ref = 1.7721;
	double sig = sigma_of(nu, n), *xy = xmalloc(2 * n * sizeof(double)), g[150];
	double s = 0, s2 = 0, accept;
	gf_structure_workspace *ws = gf_structure_workspace_new(n);
	hgrid hg;

	grid_init(&hg, n, sig, xy);
	rsa_fill(&hg, n, 0, 0);
	accept = mc_sweeps(&hg, 200, 0.5 * sig);
	for (int b = 0; b < blocks; b++) {
		uint64_t h[150] = {0};
		double c;
		for (int k = 0; k < per; k++) {
			mc_sweeps(&hg, 2, 0.5 * sig);
			CHECK(gf_gr_accumulate(ws, xy, n, sig, 0.0, rmax, bins, h) == 0);
		}
		CHECK(gf_gr_normalize(h, bins, rmax, n, nu, per, g) == 0);
		for (int k = 0; k < 50; k++)
			CHECK(h[k] == 0); /* no overlaps: nothing below r = 1 */
		CHECK(gf_gr_contact(g, bins, rmax, 0.1, &c) == 0);
		s += c;
		s2 += c * c;
		/* the same fit as weights: sum_b w_b g_b, zero outside [1, 1.1] sigma */
		double w[150], cw = 0;
		CHECK(gf_gr_contact_weights(bins, rmax, 0.1, w) == 5);
		for (int k = 0; k < bins; k++) {
			double r = (k + 0.5) * rmax / bins;
			CHECK(w[k] == 0.0 || (r > 1.0 && r < 1.1));
			cw += w[k] * g[k];
		}
		CHECKF(fabs(cw - c) <= 1e-12 * fabs(c), "weights give %.17g, the fit %.17g", cw, c);
	}
	{
		double w[10];
		CHECK(gf_gr_contact_weights(10, 3.0, 0.1, w) == -EINVAL);   /* no 3 bins in the fit */
	}
	double mean = s / blocks, err = sqrt((s2 / blocks - mean * mean) / (blocks - 1));
	printf("hard-disk MC nu=0.3, N=%d (acceptance %.2f): g(sigma+) = %.4f +- %.4f (%d blocks), "
	       "reference 1.7721\n", n, accept, mean, err, blocks);
	CHECKF(fabs(mean - ref) < 4 * err + 0.01, "%.4f +- %.4f", mean, err);
	grid_done(&hg);
	free(xy);
	gf_structure_workspace_free(ws);
}

/* Velocities u = gamma y + Gaussian noise of sd sigma gamma per component. */
static void shear_velocities(const double *xy, double *v, int n, double sig, double gamma)
{
	for (int i = 0; i < n; i++) {
		v[2 * i] = gamma * xy[2 * i + 1] + gsl_ran_gaussian(rng, sig * gamma);
		v[2 * i + 1] = gsl_ran_gaussian(rng, sig * gamma);
	}
}

/* Fluids: RSA at 0.45, random points, and a lattice melted by MC at 0.6. */
static void test_fluids(void)
{
	const int nmax = 1600, bins = 20;
	const double gamma = 1.0;
	double *xy = xmalloc(2 * nmax * sizeof(double)), *v = xmalloc(2 * nmax * sizeof(double));
	gf_structure_workspace *ws = gf_structure_workspace_new(nmax);
	gf_profiles *p = gf_profiles_new(bins, nmax);
	gf_crystal cr;
	hgrid hg;

	/* RSA, nu = 0.45, N = 1500 */
	{
		const int n = 1500;
		double sig = sigma_of(0.45, n), above = 0;
		grid_init(&hg, n, sig, xy);
		rsa_fill(&hg, n, 0, 0);
		grid_done(&hg);
		shear_velocities(xy, v, n, sig, gamma);
		CHECK(gf_crystal_profiles(ws, xy, v, n, sig, 0.0, gamma, p) == 0);
		CHECK(gf_crystal_status(ws, p, &cr) == 0);
		for (int i = 0; i < n; i++)
			above += p->disk_cryst[i];
		printf("RSA nu=0.45 N=%d: Psi6 = %.4f, <|psi6|> = %.4f, crystalline %.4f, status %d\n",
		       n, p->psi6_global, p->psi6_mean_abs, p->cryst_global, cr.state);
		CHECK(p->psi6_global < 0.1);
		CHECK(cr.state == GF_CRYSTAL_FLUID && cr.band_bins == 0 && isnan(cr.centre));
		CHECK(cr.fraction == p->cryst_global && above / n == p->cryst_global);
		/* profiles: total area fraction, u(y) = gamma y, du/dy = gamma,
		 * T = 1 + (slab width)^2/(24 sigma^2) from the shear inside a slab */
		double dens = 0, tmean = 0;
		for (int b = 0; b < bins; b++) {
			double yc = -0.5 + (b + 0.5) / bins;
			dens += p->density[b] / bins;
			CHECKF(fabs(p->u[b] - gamma * yc) < 0.015, "bin %d u %.4f", b, p->u[b]);
			CHECKF(fabs(p->shear[b] - gamma) < 0.2, "bin %d shear %.4f", b, p->shear[b]);
			tmean += p->T[b] / bins;
		}
		double texp = 1.0 + pow(1.0 / bins, 2) / (24.0 * sig * sig);
		CHECKF(fabs(dens - 0.45) < 1e-12, "%.15f", dens);
		CHECKF(fabs(tmean / texp - 1) < 0.08, "T %.4f expected %.4f", tmean, texp);
		printf("  profiles: mean T %.4f (expected %.4f with in-slab shear)\n", tmean, texp);
	}
	/* random points, "nu" = 0.6, N = 1500 */
	{
		const int n = 1500;
		double sig = sigma_of(0.6, n);
		uniform_points(xy, n);
		shear_velocities(xy, v, n, sig, gamma);
		CHECK(gf_crystal_profiles(ws, xy, v, n, sig, 0.31, gamma, p) == 0);
		CHECK(gf_crystal_status(ws, p, &cr) == 0);
		printf("random points nu=0.6 N=%d: Psi6 = %.4f, <|psi6|> = %.4f, crystalline %.4f, status %d\n",
		       n, p->psi6_global, p->psi6_mean_abs, p->cryst_global, cr.state);
		CHECK(p->psi6_global < 0.1 && cr.state == GF_CRYSTAL_FLUID);
	}
	/* triangular lattice melted by hard-disk MC at nu = 0.55 and 0.6, N = 33 x 38.
	 * Both are equilibrium fluids (freezing starts near 0.70) and must read
	 * FLUID.  By the rule |psi6| > 0.7 with >= 6 neighbours within 1.5 sigma
	 * about 5 % (0.55) and 10 % (0.6) of the disks are crystalline; the
	 * former rule with >= 5 neighbours gave 15 % and 24 %, and ORDERING at
	 * 0.6. */
	for (int t = 0; t < 2; t++) {
		const int n = 33 * 38;
		const double nu = t == 0 ? 0.55 : 0.6;
		double sig = sigma_of(nu, n), acc, g0, m0;
		CHECK(n <= nmax);
		CHECK(tri_box(xy, 33, 38) == n);
		grid_init(&hg, n, sig, xy);
		for (int i = 0; i < n; i++)
			grid_put(&hg, i);
		hg.n = n;
		for (int i = 0; i < n; i++)
			CHECK(!grid_overlap(&hg, xy[2 * i], xy[2 * i + 1], i));
		shear_velocities(xy, v, n, sig, gamma);
		CHECK(gf_crystal_profiles(ws, xy, v, n, sig, 0.0, gamma, p) == 0);
		g0 = p->psi6_global;
		m0 = p->psi6_mean_abs;
		acc = mc_sweeps(&hg, 1000, 0.15 * sig);
		grid_done(&hg);
		CHECK(gf_crystal_profiles(ws, xy, v, n, sig, 0.0, gamma, p) == 0);
		CHECK(gf_crystal_status(ws, p, &cr) == 0);
		printf("lattice melted by MC nu=%.2f N=%d (1000 sweeps, acceptance %.2f): Psi6 %.4f -> %.4f, "
		       "<|psi6|> %.4f -> %.4f, crystalline %.4f, status %d\n", nu, n, acc, g0,
		       p->psi6_global, m0, p->psi6_mean_abs, p->cryst_global, cr.state);
		CHECK(p->psi6_global < 0.1);
		CHECKF(cr.state == GF_CRYSTAL_FLUID && p->cryst_global < 0.2,
		       "nu %.2f: status %d, crystalline %.4f", nu, cr.state, p->cryst_global);
		/* the five-neighbour count of the former rule, for the record */
		{
			double *re = xmalloc(n * sizeof(double)), *im = xmalloc(n * sizeof(double));
			int *nn = xmalloc(n * sizeof(int)), c5 = 0, c6 = 0;
			CHECK(gf_psi6(ws, xy, n, sig, 0.0, re, im, nn) == 0);
			for (int i = 0; i < n; i++) {
				int hi = hypot(re[i], im[i]) > GF_CRYSTAL_PSI6;
				c5 += hi && nn[i] >= 5;
				c6 += hi && nn[i] >= 6;
			}
			CHECK((double)c6 / n == p->cryst_global);
			CHECK(c5 > c6);
			printf("  |psi6| > 0.7 with >= 5 neighbours: %.4f, with >= 6: %.4f\n",
			       (double)c5 / n, (double)c6 / n);
			free(re);
			free(im);
			free(nn);
		}
	}
	free(xy);
	free(v);
	gf_profiles_free(p);
	gf_structure_workspace_free(ws);
}

/* A crystalline slab of width 0.3 centred at y = 0.1 in a sheared RSA fluid. */
static void slab_config(int square, double *xy, double *v, int nmax, double sig, double gamma,
			int *ret_n)
{
	const int M = 77; /* a = 1/77 = 1.082 sigma for sigma = 0.012 */
	const double a = 1.0 / M, ylo = -0.05, yhi = 0.25;
	double h = square ? a : a * sqrt(3.0) / 2.0;
	hgrid hg;
	int ns;

	grid_init(&hg, nmax, sig, xy);
	for (int r = 0; ylo + (r + 0.5) * h < yhi; r++)
		for (int c = 0; c < M; c++)
			CHECK(grid_try_add(&hg, wrap1(-0.5 + (c + 0.5 * (square ? 0 : (r & 1))) * a),
					   ylo + (r + 0.5) * h));
	ns = hg.n;
	/* fluid at about 0.45 outside the slab */
	rsa_fill(&hg, ns + (int)(0.45 * 0.7 / (M_PI * sig * sig / 4)), ylo, yhi);
	for (int i = 0; i < hg.n; i++) {
		if (i < ns) {
			v[2 * i] = gamma * 0.1;
			v[2 * i + 1] = 0.0;
		} else {
			v[2 * i] = gamma * xy[2 * i + 1] + gsl_ran_gaussian(rng, sig * gamma);
			v[2 * i + 1] = gsl_ran_gaussian(rng, sig * gamma);
		}
	}
	*ret_n = hg.n;
	grid_done(&hg);
}

static void test_slabs(void)
{
	const int nmax = 6000, bins = 20;
	const double sig = 0.012, gamma = 1.0;
	double *xy = xmalloc(2 * nmax * sizeof(double)), *v = xmalloc(2 * nmax * sizeof(double));
	gf_structure_workspace *ws = gf_structure_workspace_new(nmax);
	gf_profiles *p = gf_profiles_new(bins, nmax);
	gf_crystal cr;
	int n;

	slab_config(0, xy, v, nmax, sig, gamma, &n);
	CHECK(gf_crystal_profiles(ws, xy, v, n, sig, 0.0, gamma, p) == 0);
	CHECK(gf_crystal_status(ws, p, &cr) == 0);
	printf("triangular slab y in [-0.05, 0.25), N=%d, %d bins:\n  cryst:", n, bins);
	for (int b = 0; b < bins; b++)
		printf(" %.2f", p->cryst[b]);
	printf("\n  shear:");
	for (int b = 0; b < bins; b++)
		printf(" %.2f", p->shear[b]);
	printf("\n  status %d, centre %.4f, width %.4f (%d bins from %d), fraction %.4f, Psi6 %.4f\n",
	       cr.state, cr.centre, cr.width, cr.band_bins, cr.first_bin, cr.fraction, cr.psi6_global);
	CHECK(cr.state == GF_CRYSTAL_CRYSTAL);
	CHECK(fabs(cr.centre - 0.1) <= 1.0 / bins + 1e-12);
	CHECKF(fabs(cr.width - 0.3) <= 1.0 / bins + 1e-12, "width %.4f", cr.width);
	/* The slab's edge bins 9 and 14 read a central shear far above 0.25
	 * gamma (one face to the crystal, one to the fluid); the one-sided test
	 * across their face to the core keeps them in the band. */
	CHECK(p->shear[9] > 0.25 * gamma && p->shear[14] > 0.25 * gamma);
	CHECK(cr.first_bin <= 9 && cr.first_bin + cr.band_bins >= 15);
	/* inside the slab: u = 0.1 gamma, T = 0 */
	for (int b = 10; b < 14; b++)
		CHECK(fabs(p->u[b] - 0.1) < 1e-12 && p->T[b] < 1e-20 && fabs(p->shear[b]) < 1e-9);
	/* The band's own properties.  Its bins [-0.05, 0.25) hold exactly the
	 * lattice: rows at ylo + (r + 1/2) h < yhi of 77 disks, no fluid (RSA
	 * stays outside), so the area fraction is rows 77 pi sigma^2/4 / 0.3,
	 * within 1/rows of the lattice's pi sigma^2 / (4 a h); every band disk
	 * moves with 0.1 gamma (the band centre's gamma y: no slip); its rows
	 * lie along x, so the orientation is 0 (fluid neighbours of the slab's
	 * edge rows could turn it, printed). */
	{
		const double a = 1.0 / 77, h = a * sqrt(3.0) / 2.0;
		int rows_in = 0;
		while (-0.05 + (rows_in + 0.5) * h < 0.25)
			rows_in++;
		double want = rows_in * 77 * M_PI * sig * sig / 4.0 / 0.3, lattice = M_PI * sig * sig / (4 * a * h);
		printf("  band: orientation %.2e deg (order %.4f), area fraction %.6f (lattice rows %d: %.6f,"
		       " ideal lattice %.6f), plug velocity %.6f (centre %.6f)\n", cr.orientation, cr.order,
		       cr.area_fraction, rows_in, want, lattice, cr.plug_velocity, cr.centre);
		CHECK(cr.band_bins == 6);
		CHECKF(fabs(cr.area_fraction - want) < 1e-12, "area fraction %.12f, want %.12f", cr.area_fraction, want);
		CHECK(fabs(cr.area_fraction / lattice - 1.0) < 1.0 / rows_in);
		CHECK(fabs(cr.plug_velocity - 0.1) < 1e-12);
		CHECK(fabs(cr.orientation) < 0.5 && cr.order > 0.9);
	}

	/* The same band moved across y = +-1/2 (periodic run) and with an LE offset. */
	{
		const double shift = 0.4, off = 0.237; /* the band's core, bins 10..13, goes to 18..1 */
		const double slip = 0.03, orient0 = cr.orientation, area0 = cr.area_fraction;
		/* the slab (vx = 0.1, vy = 0 exactly) slips ahead of gamma y by 0.03 */
		for (int i = 0; i < n; i++)
			if (v[2 * i + 1] == 0.0 && v[2 * i] == 0.1 * gamma)
				v[2 * i] += slip * gamma;
		for (int i = 0; i < n; i++) {
			double y = xy[2 * i + 1] + shift, k = floor(y + 0.5);
			/* image bookkeeping: moving up by k boxes shifts x by k off and vx by k gamma */
			xy[2 * i + 1] = y - k;
			xy[2 * i] = wrap1(xy[2 * i] - k * off);
			v[2 * i] += gamma * shift - k * gamma;
		}
		CHECK(gf_crystal_profiles(ws, xy, v, n, sig, off, gamma, p) == 0);
		CHECK(gf_crystal_status(ws, p, &cr) == 0);
		printf("  shifted by 0.4 across y = +-1/2, offset %.3f: status %d, centre %.4f, width %.4f\n",
		       off, cr.state, cr.centre, cr.width);
		CHECK(cr.state == GF_CRYSTAL_CRYSTAL);
		CHECK(fabs(wrap1(cr.centre - (0.1 + shift))) <= 1.0 / bins + 1e-12);
		CHECKF(fabs(cr.width - 0.3) <= 1.0 / bins + 1e-12, "width %.4f", cr.width);
		/* Half the band moved through y = +1/2 and lost gamma in vx; taken
		 * in the image nearest the centre it is one plug again: the
		 * centre's gamma y plus the slip (the halves' plain mean would be
		 * about 0.5 - 0.5 = 0 off). */
		printf("  slipping by %.2f: plug velocity %.6f at centre %.6f; orientation %.2e, area fraction %.6f\n",
		       slip, cr.plug_velocity, cr.centre, cr.orientation, cr.area_fraction);
		CHECKF(fabs(cr.plug_velocity - (gamma * cr.centre + slip) / gamma) < 1e-12,
		       "plug %.12f, centre %.12f", cr.plug_velocity, cr.centre);
		CHECK(fabs(cr.area_fraction - area0) < 1e-12);
		CHECK(fabs(gf_fold60(cr.orientation - orient0)) < 1e-9);
	}
	/* A gap in x: remove the slab's disks with x in [0, 0.04) -> not CRYSTAL. */
	{
		slab_config(0, xy, v, nmax, sig, gamma, &n);
		int m = 0;
		for (int i = 0; i < n; i++) {
			int in_slab = xy[2 * i + 1] >= -0.05 && xy[2 * i + 1] < 0.25 && v[2 * i + 1] == 0.0 &&
				      v[2 * i] == 0.1;
			if (in_slab && xy[2 * i] >= 0.0 && xy[2 * i] < 0.04)
				continue;
			xy[2 * m] = xy[2 * i];
			xy[2 * m + 1] = xy[2 * i + 1];
			v[2 * m] = v[2 * i];
			v[2 * m + 1] = v[2 * i + 1];
			m++;
		}
		CHECK(gf_crystal_profiles(ws, xy, v, m, sig, 0.0, gamma, p) == 0);
		CHECK(gf_crystal_status(ws, p, &cr) == 0);
		printf("  slab with a 0.04 = %.1f sigma gap in x: status %d\n", 0.04 / sig, cr.state);
		CHECK(cr.state == GF_CRYSTAL_ORDERING);
	}
	/* Square slabs (a = 1.082 sigma: 4 neighbours) -> not CRYSTAL. */
	slab_config(1, xy, v, nmax, sig, gamma, &n);
	CHECK(gf_crystal_profiles(ws, xy, v, n, sig, 0.0, gamma, p) == 0);
	CHECK(gf_crystal_status(ws, p, &cr) == 0);
	printf("square slab, N=%d: status %d, fraction %.4f, Psi6 %.4f\n", n, cr.state, cr.fraction,
	       cr.psi6_global);
	CHECK(cr.state != GF_CRYSTAL_CRYSTAL);
	/* A whole-box crystal at rest (gamma = 0): one band of all bins. */
	{
		int nb = tri_box(xy, 26, 30);
		for (int i = 0; i < 2 * nb; i++)
			v[i] = 0.0;
		CHECK(gf_crystal_profiles(ws, xy, v, nb, (1.0 / 26) / 1.1, 0.0, 0.0, p) == 0);
		CHECK(gf_crystal_status(ws, p, &cr) == 0);
		CHECK(cr.state == GF_CRYSTAL_CRYSTAL && cr.band_bins == bins && cr.width == 1.0 &&
		      cr.centre == 0.0 && cr.fraction == 1.0);
		/* rows along x: orientation 0; the box-filling lattice is strained
		 * by 2M/(sqrt 3 R) - 1 = 8e-4 along y, which turns the 60 and 120
		 * degree bonds by equal and opposite amounts: 0 up to round-off */
		CHECKF(fabs(cr.orientation) < 1e-9 && cr.plug_velocity == 0.0 &&
		       fabs(cr.area_fraction - nb * M_PI * pow(1.0 / 26 / 1.1, 2) / 4) < 1e-12,
		       "orientation %g, plug %g, area fraction %g", cr.orientation, cr.plug_velocity,
		       cr.area_fraction);
		/* the same lattice transposed (rows along y): bonds at 90 and +-30
		 * degrees, folded to (-30, 30]: +-30 (the fold's edge) */
		for (int i = 0; i < nb; i++) {
			double x = xy[2 * i];
			xy[2 * i] = xy[2 * i + 1];
			xy[2 * i + 1] = x;
		}
		CHECK(gf_crystal_profiles(ws, xy, v, nb, (1.0 / 26) / 1.1, 0.0, 0.0, p) == 0);
		CHECK(gf_crystal_status(ws, p, &cr) == 0);
		CHECKF(cr.state == GF_CRYSTAL_CRYSTAL && fabs(gf_fold60(cr.orientation - 30.0)) < 1e-9 &&
		       cr.orientation > -30.0 && cr.orientation <= 30.0, "transposed: orientation %.12g",
		       cr.orientation);
		tri_box(xy, 26, 30);
		/* the same lattice sheared uniformly: ordered but not a crystal band */
		for (int i = 0; i < nb; i++)
			v[2 * i] = xy[2 * i + 1];
		CHECK(gf_crystal_profiles(ws, xy, v, nb, (1.0 / 26) / 1.1, 0.0, 1.0, p) == 0);
		CHECK(gf_crystal_status(ws, p, &cr) == 0);
		CHECK(cr.state == GF_CRYSTAL_ORDERING);
	}
	free(xy);
	free(v);
	gf_profiles_free(p);
	gf_structure_workspace_free(ws);
}

/* The two rules of structure.h on configurations where they decide. */
static void test_rules(void)
{
	const int bins = 20, nmax = 52 * 60;
	double *xy = xmalloc(2 * nmax * sizeof(double)), *v = xmalloc(2 * nmax * sizeof(double));
	gf_structure_workspace *ws = gf_structure_workspace_new(nmax);
	gf_profiles *p = gf_profiles_new(bins, nmax);
	gf_crystal cr;
	int n;

	/* A vacancy in a triangular crystal: its 6 neighbours keep |psi6| = 1
	 * but have 5 neighbours, so they are not crystalline. */
	n = tri_box(xy, 26, 30);
	xy[0] = xy[2 * (n - 1)];
	xy[1] = xy[2 * (n - 1) + 1];
	n--;
	CHECK(gf_crystal_profiles(ws, xy, v, n, (1.0 / 26) / 1.1, 0.0, 0.0, p) == 0);
	CHECKF(fabs(p->cryst_global - (double)(n - 6) / n) < 1e-12, "%.6f", p->cryst_global);

	/* A crystal at rest in rows 0..41 of 60 (3 rows per bin), the rest of
	 * the box empty, gamma = 0: bins 14..19 are empty, so the central
	 * difference is undefined in the band's edge bins 13 and 0; they join
	 * the core (bins 1 .. 12) across their face to it.  The rows at the
	 * crystal's faces have 4 neighbours, so the edge bins are 2/3
	 * crystalline. */
	n = tri_box(xy, 52, 60);
	CHECK(n == 52 * 60);
	{
		int m = 0;
		for (int i = 0; i < n; i++)
			if (xy[2 * i + 1] < -0.5 + 42.0 / 60) {
				xy[2 * m] = xy[2 * i];
				xy[2 * m + 1] = xy[2 * i + 1];
				m++;
			}
		n = m;
	}
	CHECK(n == 52 * 42);
	for (int i = 0; i < 2 * n; i++)
		v[i] = 0.0;
	CHECK(gf_crystal_profiles(ws, xy, v, n, (1.0 / 52) / 1.1, 0.0, 0.0, p) == 0);
	CHECK(gf_crystal_status(ws, p, &cr) == 0);
	CHECK(isnan(p->shear[13]) && isnan(p->shear[0]) && isnan(p->u[14]));
	CHECKF(fabs(p->cryst[13] - 2.0 / 3.0) < 1e-12 && fabs(p->cryst[0] - 2.0 / 3.0) < 1e-12,
	       "%.4f %.4f", p->cryst[13], p->cryst[0]);
	CHECKF(cr.state == GF_CRYSTAL_CRYSTAL && cr.first_bin == 0 && cr.band_bins == 14,
	       "status %d first %d bins %d", cr.state, cr.first_bin, cr.band_bins);
	CHECK(fabs(cr.width - 0.7) < 1e-12 && fabs(cr.centre + 0.15) < 1e-12);
	printf("rules: a vacancy takes its 6 neighbours out of the crystal; a half-empty box's crystal "
	       "band spans its edge bins (width %.2f, centre %.2f)\n", cr.width, cr.centre);

	/* A triangular lattice filling the box, sheared uniformly (u = gamma y)
	 * except for k adjacent bins 5 .. 4 + k that move together at the mean
	 * u of their disks.  Two or three such bins have at most one bin whose
	 * both faces are quiet: no core of 2, not a band (a one-sided test of
	 * every bin would call any 2 of them a band).  Four make a core of 2
	 * and both edges: a band of exactly those 4 bins. */
	for (int k = 2; k <= 4; k++) {
		double um = 0;
		int cnt = 0;
		n = tri_box(xy, 52, 60);
		for (int i = 0; i < n; i++) {
			int b = (int)floor((xy[2 * i + 1] + 0.5) * bins);
			v[2 * i] = xy[2 * i + 1];
			v[2 * i + 1] = 0.0;
			if (b >= 5 && b < 5 + k) {
				um += v[2 * i];
				cnt++;
			}
		}
		um /= cnt;
		for (int i = 0; i < n; i++) {
			int b = (int)floor((xy[2 * i + 1] + 0.5) * bins);
			if (b >= 5 && b < 5 + k)
				v[2 * i] = um;
		}
		CHECK(gf_crystal_profiles(ws, xy, v, n, (1.0 / 52) / 1.1, 0.0, 1.0, p) == 0);
		CHECK(gf_crystal_status(ws, p, &cr) == 0);
		CHECK(p->cryst_global == 1.0);
		if (k < 4)
			CHECKF(cr.state == GF_CRYSTAL_ORDERING, "%d locked bins: status %d", k, cr.state);
		else
			CHECKF(cr.state == GF_CRYSTAL_CRYSTAL && cr.first_bin == 5 && cr.band_bins == 4,
			       "%d locked bins: status %d first %d bins %d", k, cr.state, cr.first_bin,
			       cr.band_bins);
	}
	printf("rules: 2 or 3 bins moving together in a sheared lattice are no band, 4 are a band of 4\n");
	free(xy);
	free(v);
	gf_profiles_free(p);
	gf_structure_workspace_free(ws);
}

static void test_theory(void)
{
	const int bins = 180;
	double c[180], sum, up, dn;
	const double dth = M_PI / bins;

	double t = gf_theory_temperature(0.5, 0.7);
	printf("theory: T*(0.5, 0.7) = %.5f (REFERENCES 1.008)\n", t);
	CHECK(fabs(t - 1.008) < 0.0005);
	const double nus[3] = { 0.3, 0.6, 0.85 }, es[3] = { 0.0, 0.7, 0.999999 };
	for (int a = 0; a < 3; a++)
		for (int b = 0; b < 3; b++) {
			CHECK(gf_ctheta_theory(nus[a], es[b], bins, c) == 0);
			sum = 0;
			for (int k = 0; k < bins; k++) {
				CHECK(c[k] > 0);
				sum += c[k] * dth;
			}
			CHECK(fabs(sum - 1.0) < 1e-12);
		}
	CHECK(gf_ctheta_theory(0.6, 0.999999, bins, c) == 0);
	for (int k = 0; k < bins; k++)
		CHECKF(fabs(c[k] - 1.0 / M_PI) < 1e-3, "%d %.6f", k, c[k]);
	CHECK(gf_ctheta_theory(0.6, 1.0, bins, c) == 0);
	for (int k = 0; k < bins; k++)
		CHECK(fabs(c[k] - 1.0 / M_PI) < 1e-14);
	CHECK(gf_ctheta_theory(0.6, 0.7, bins, c) == 0);
	up = dn = 0;
	for (int k = 0; k < bins; k++)
		if (k < bins / 2)
			dn += c[k] * dth;
		else
			up += c[k] * dth;
	int kmax = 0;
	for (int k = 0; k < bins; k++)
		if (c[k] > c[kmax])
			kmax = k;
	printf("theory C(theta; 0.6, 0.7): P[0, pi/2) = %.4f, P[pi/2, pi) = %.4f, max at %.1f deg, "
	       "C(135 deg)/C(45 deg) = %.4f\n", dn, up, (kmax + 0.5) * 180.0 / bins,
	       c[135] / c[45]);
	CHECK(up > dn);
	CHECK(kmax >= 90);
}

int main(void)
{
	rng = gsl_rng_alloc(gsl_rng_mt19937);
	CHECK(rng);
	gsl_rng_set(rng, 20030801);
	test_errors();
	test_gr_ideal();
	test_le_pair();
	test_lattices();
	test_noisy_lattice();
	test_orientation();
	test_random_points();
	test_gr_contact();
	test_fluids();
	test_slabs();
	test_rules();
	test_theory();
	gsl_rng_free(rng);
	printf("structure: all checks passed\n");
	return 0;
}
