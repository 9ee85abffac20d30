/* structure.c - the pair search and what is counted over pairs: g(r) and psi6 of one configuration. */
/*
 * Pair search.  Every function here visits the pairs closer than a cutoff rc
 * (box units), each unordered pair of distinct disks and each Lees-Edwards
 * image once, a disk and its own images once per (+d, -d) pair.  The image
 * of disk j in box (kx, ky) sits at (x_j + kx + ky off, y_j + ky).
 *   - rc <= 1/4: square cells of side 1/m >= rc, m = floor(1/rc) >= 4 (capped
 *     by the workspace).  Disk i scans the 3 x 3 block around its cell, except
 *     that the row across y = +-1/2 is shifted by the offset and is scanned
 *     over 4 cells; m >= 4 keeps the scanned cells distinct, so each pair is
 *     met exactly twice and kept once (i < j).  At most one image of a pair
 *     lies within rc < 1/2, found by the minimum-image rule (shift j by
 *     k = round(dy) boxes in y, dy -= k, dx -= k off, then wrap dx).
 *   - rc > 1/4: all pairs and all images within rc, O(n^2 images).
 *
 * psi6 neighbour rule: distance < 1.5 sigma.  A triangular lattice has its
 * first shell at a = sigma sqrt(0.9069/nu) (<= 1.10 sigma for nu >= 0.75,
 * 1.5 sigma at nu = 0.366) and its second at sqrt(3) a >= 1.73 sigma, so the
 * rule keeps exactly the first shell from close packing down to nu ~ 0.37.
 *
 * What follows from the per-disk psi6 (summaries, the lattice orientation,
 * the y-profiles, the crystal status) and the C(theta) theory are in
 * structure_profiles.c; the workspace they share is structure_impl.h's.
 */
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "granflow/structure.h"
#include "structure_impl.h"

/* What a pair visit does. */
typedef void (*pair_fn)(int i, int j, double dx, double dy, double r2, void *ctx);

gf_structure_workspace *gf_structure_workspace_new(int nmax)
{
	gf_structure_workspace *ws;
	int m;

	if (nmax < 1)
		return NULL;
	ws = calloc(1, sizeof(*ws));
	if (!ws)
		return NULL;
	/* About one disk per cell at most: more cells would only cost memory. */
	m = (int)sqrt((double)nmax);
	if (m < 4)
		m = 4;
	ws->nmax = nmax;
	ws->mmax = m;
	ws->head = malloc((size_t)m * (size_t)m * sizeof(int));
	ws->next = malloc((size_t)nmax * sizeof(int));
	ws->re = malloc((size_t)nmax * sizeof(double));
	ws->im = malloc((size_t)nmax * sizeof(double));
	ws->nn = malloc((size_t)nmax * sizeof(int));
	ws->bmin = malloc((size_t)nmax * sizeof(double));
	ws->bmax = malloc((size_t)nmax * sizeof(double));
	if (!ws->head || !ws->next || !ws->re || !ws->im || !ws->nn || !ws->bmin || !ws->bmax)
		return gf_structure_workspace_free(ws);
	return ws;
}

gf_structure_workspace *gf_structure_workspace_free(gf_structure_workspace *ws)
{
	if (!ws)
		return NULL;
	free(ws->head);
	free(ws->next);
	free(ws->re);
	free(ws->im);
	free(ws->nn);
	free(ws->bmin);
	free(ws->bmax);
	free(ws);
	return NULL;
}
/* Minimum image of j relative to i, for pairs whose image within rc < 1/2 is unique. */
static inline void min_image(const double *xy, int i, int j, double off, double *ret_dx, double *ret_dy)
{
	double dx = xy[2 * j] - xy[2 * i], dy = xy[2 * j + 1] - xy[2 * i + 1];
	double k = round(dy);

	dy -= k;
	dx -= k * off;
	*ret_dx = wrap1(dx);
	*ret_dy = dy;
}

/* All pairs and images within rc, any rc. */
static void pairs_images(const double *xy, int n, double off, double rc, pair_fn fn, void *ctx)
{
	int ky_max = (int)ceil(rc) + 1;
	double rc2 = rc * rc;

	for (int i = 0; i < n; i++)
		for (int j = i; j < n; j++) {
			double dx0 = xy[2 * j] - xy[2 * i], dy0 = xy[2 * j + 1] - xy[2 * i + 1];
			for (int ky = -ky_max; ky <= ky_max; ky++) {
				double dy = dy0 + ky;
				if (fabs(dy) >= rc)
					continue;
				double dxk = dx0 + ky * off;
				int kx_lo = (int)ceil(-rc - dxk), kx_hi = (int)floor(rc - dxk);
				for (int kx = kx_lo; kx <= kx_hi; kx++) {
					if (i == j && (ky < 0 || (ky == 0 && kx <= 0)))
						continue;
					double dx = dxk + kx, r2 = dx * dx + dy * dy;
					if (r2 < rc2)
						fn(i, j, dx, dy, r2, ctx);
				}
			}
		}
}

/* Pairs within rc <= 1/4 through cell lists (see the head of the file). */
static void pairs_cells(gf_structure_workspace *ws, const double *xy, int n, double off, double rc,
			pair_fn fn, void *ctx)
{
	int m = (int)floor(1.0 / rc);
	double rc2 = rc * rc, s;

	if (m > ws->mmax)
		m = ws->mmax;
	s = off * m; /* offset in cell units */
	for (int c = 0; c < m * m; c++)
		ws->head[c] = -1;
	/* Build in reverse so each cell lists its disks in increasing order. */
	for (int i = n - 1; i >= 0; i--) {
		int c = cell_of(xy[2 * i + 1], m) * m + cell_of(xy[2 * i], m);
		ws->next[i] = ws->head[c];
		ws->head[c] = i;
	}
	for (int i = 0; i < n; i++) {
		int cx = cell_of(xy[2 * i], m), cy = cell_of(xy[2 * i + 1], m);
		for (int dr = -1; dr <= 1; dr++) {
			int row = cy + dr, lo = cx - 1, ncol = 3;
			if (row == m) {          /* image row above: bottom row shifted by +off */
				lo = (int)floor(cx - 1 - s);
				ncol = 4;
			} else if (row == -1) {  /* image row below: top row shifted by -off */
				lo = (int)floor(cx - 1 + s);
				ncol = 4;
			}
			row = imod(row, m);
			for (int q = 0; q < ncol; q++) {
				int c = row * m + imod(lo + q, m);
				for (int j = ws->head[c]; j >= 0; j = ws->next[j]) {
					double dx, dy, r2;
					if (j <= i)
						continue;
					min_image(xy, i, j, off, &dx, &dy);
					r2 = dx * dx + dy * dy;
					if (r2 < rc2)
						fn(i, j, dx, dy, r2, ctx);
				}
			}
		}
	}
}

static void pairs_visit(gf_structure_workspace *ws, const double *xy, int n, double off, double rc,
			pair_fn fn, void *ctx)
{
	if (rc <= 0.25)
		pairs_cells(ws, xy, n, off, rc, fn, ctx);
	else
		pairs_images(xy, n, off, rc, fn, ctx);
}

/* ---------------------------------------------------------------- g(r) */

struct gr_ctx {
	uint64_t *hist;
	int bins;
	double scale; /* bins / rc */
};

static void gr_visit(int i, int j, double dx, double dy, double r2, void *ctx)
{
	struct gr_ctx *g = ctx;
	int b = (int)(sqrt(r2) * g->scale);

	(void)i; (void)j; (void)dx; (void)dy;
	if (b >= g->bins) /* round-off at r just below rc */
		b = g->bins - 1;
	g->hist[b]++;
}

int gf_gr_accumulate(gf_structure_workspace *ws, const double *xy, int n, double sigma,
		     double off, double rmax_sigma, int bins, uint64_t *hist)
{
	struct gr_ctx g;
	double rc;

	if (!ws || !xy || !hist || n < 1 || n > ws->nmax || bins < 1 ||
	    !(sigma > 0 && isfinite(sigma)) || !(rmax_sigma > 0 && isfinite(rmax_sigma)) ||
	    !isfinite(off))
		return -EINVAL;
	rc = rmax_sigma * sigma;
	if (rc > GF_GR_RMAX_BOX)
		return -EINVAL;
	g.hist = hist;
	g.bins = bins;
	g.scale = bins / rc;
	pairs_visit(ws, xy, n, off, rc, gr_visit, &g);
	return 0;
}

int gf_gr_normalize(const uint64_t *hist, int bins, double rmax_sigma, int n, double nu,
		    uint64_t samples, double *g)
{
	double dr, rho, pairs;

	if (!hist || !g || bins < 1 || n < 2 || samples == 0 ||
	    !(nu > 0 && isfinite(nu)) || !(rmax_sigma > 0 && isfinite(rmax_sigma)))
		return -EINVAL;
	dr = rmax_sigma / bins;
	rho = (double)(n - 1) / n * 4.0 * nu / M_PI;
	pairs = (double)samples * 0.5 * n * rho;
	for (int b = 0; b < bins; b++) {
		double r1 = b * dr, r2 = (b + 1) * dr;
		g[b] = (double)hist[b] / (pairs * M_PI * (r2 * r2 - r1 * r1));
	}
	return 0;
}

/* The fit of gf_gr_contact as weights: y = c0 + c1 t + c2 t^2 with t = (r - 1)
 * / width at the centres of the bins lying wholly inside [1, 1 + width]; c0
 * = e0 . A^-1 sum_b (1, t_b, t_b^2) g_b, A the normal matrix, so the bin's
 * weight is w0 + w1 t_b + w2 t_b^2 with (w0, w1, w2) the first row of A^-1
 * (its cofactors over the determinant).  Bins [*b0, *b1) hold the fit's;
 * the number used, or -EINVAL (fewer than 3, singular). */
static int contact_fit(int bins, double rmax_sigma, double width, double w[3], int *b0, int *b1)
{
	double s[5] = {0}, dr, eps;
	int used = 0;

	if (bins < 1 || !(rmax_sigma > 0 && isfinite(rmax_sigma)) || !(width > 0 && isfinite(width)))
		return -EINVAL;
	dr = rmax_sigma / bins;
	eps = 1e-9 * dr;
	*b0 = bins;
	*b1 = 0;
	for (int b = 0; b < bins; b++) {
		double r1 = b * dr, r2 = (b + 1) * dr;
		if (r1 < 1.0 - eps || r2 > 1.0 + width + eps)
			continue;
		double x = (0.5 * (r1 + r2) - 1.0) / width, p = 1.0;
		for (int k = 0; k < 5; k++) {
			s[k] += p;
			p *= x;
		}
		*b0 = b < *b0 ? b : *b0;
		*b1 = b + 1;
		used++;
	}
	if (used < 3)
		return -EINVAL;
	double a00 = s[0], a01 = s[1], a02 = s[2], a11 = s[2], a12 = s[3], a22 = s[4];
	double det = a00 * (a11 * a22 - a12 * a12) - a01 * (a01 * a22 - a12 * a02) +
		     a02 * (a01 * a12 - a11 * a02);
	if (!(fabs(det) > 1e-12 * fabs(a00 * a11 * a22)))
		return -EINVAL;
	w[0] = (a11 * a22 - a12 * a12) / det;
	w[1] = (a02 * a12 - a01 * a22) / det;
	w[2] = (a01 * a12 - a02 * a11) / det;
	return used;
}

/* The abscissa t of bin b in the fit. */
static double contact_x(int b, int bins, double rmax_sigma, double width)
{
	double dr = rmax_sigma / bins;
	return (0.5 * (b * dr + (b + 1) * dr) - 1.0) / width;
}

int gf_gr_contact(const double *g, int bins, double rmax_sigma, double width, double *ret_g)
{
	double w[3], c = 0;
	int b0, b1;

	if (!g || !ret_g || contact_fit(bins, rmax_sigma, width, w, &b0, &b1) < 0)
		return -EINVAL;
	for (int b = b0; b < b1; b++) {
		if (!isfinite(g[b]))
			return -EINVAL;
		double x = contact_x(b, bins, rmax_sigma, width);
		c += (w[0] + x * (w[1] + x * w[2])) * g[b];
	}
	if (!isfinite(c))
		return -EINVAL;
	*ret_g = c;
	return 0;
}

int gf_gr_contact_weights(int bins, double rmax_sigma, double width, double *w)
{
	double c[3];
	int b0, b1, used = w ? contact_fit(bins, rmax_sigma, width, c, &b0, &b1) : -EINVAL;

	if (used < 0)
		return -EINVAL;
	for (int b = 0; b < bins; b++) {
		double x = contact_x(b, bins, rmax_sigma, width);
		w[b] = b >= b0 && b < b1 ? c[0] + x * (c[1] + x * c[2]) : 0.0;
	}
	return used;
}

/* ---------------------------------------------------------------- psi6 */

struct psi_ctx {
	double *re, *im;
	int *nn;
};

static void psi_visit(int i, int j, double dx, double dy, double r2, void *ctx)
{
	struct psi_ctx *p = ctx;
	/* exp(6 i theta) from cos/sin of theta by the multiple-angle recursion:
	 * (c + i s)^6 with c = dx/r, s = dy/r; the reversed bond (theta + pi)
	 * gives the same value, so j gets it too. */
	double c2 = dx * dx / r2, s2 = dy * dy / r2;
	double re = c2 * c2 * c2 - 15.0 * c2 * c2 * s2 + 15.0 * c2 * s2 * s2 - s2 * s2 * s2;
	double cs = dx * dy / r2; /* cos sin */
	double im = 6.0 * cs * c2 * c2 - 20.0 * cs * c2 * s2 + 6.0 * cs * s2 * s2;
	int w = (i == j) ? 2 : 1; /* a disk and its own image: neighbours at +d and -d */

	p->re[i] += w * re;
	p->im[i] += w * im;
	p->nn[i] += w;
	if (j != i) {
		p->re[j] += re;
		p->im[j] += im;
		p->nn[j]++;
	}
}

int structure_psi6_into(gf_structure_workspace *ws, const double *xy, int n, double sigma, double off,
			double *re, double *im, int *nn)
{
	struct psi_ctx p = { re, im, nn };

	for (int i = 0; i < n; i++) {
		re[i] = im[i] = 0.0;
		nn[i] = 0;
	}
	pairs_visit(ws, xy, n, off, GF_PSI6_RCUT * sigma, psi_visit, &p);
	for (int i = 0; i < n; i++)
		if (nn[i] > 0) {
			re[i] /= nn[i];
			im[i] /= nn[i];
		}
	return 0;
}

int gf_psi6(gf_structure_workspace *ws, const double *xy, int n, double sigma, double off,
	    double *re, double *im, int *nneigh)
{
	if (!ws || !xy || !re || !im || n < 1 || n > ws->nmax ||
	    !(sigma > 0 && isfinite(sigma)) || !isfinite(off))
		return -EINVAL;
	structure_psi6_into(ws, xy, n, sigma, off, re, im, ws->nn);
	if (nneigh)
		memcpy(nneigh, ws->nn, (size_t)n * sizeof(int));
	return 0;
}
