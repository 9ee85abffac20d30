/* stats.c - block sums of correlated series, jackknife errors read off a blocking plateau. */
/*
 * Invariants of a gf_blocks between calls:
 *   0 <= n < cap, width a power of two, 0 <= pending_n < width,
 *   total == n * width + pending_n,
 *   stored block k holds the sums over elementary blocks [k*width, (k+1)*width).
 * All sums are plain double additions in a fixed order, so a run (and a run
 * restored from a snapshot of this struct) is reproducible bit for bit.
 *
 * f must not depend on the overall scale of the sums (a ratio of sums; for a
 * plain mean carry a count as one of the variables): the jackknife applies it
 * to sums over nb-1 blocks and over nb blocks alike.
 */
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "granflow/stats.h"

/* Fewest blocks a jackknife error is computed from. */
#define MIN_BLOCKS 8
/* Blocking levels are bounded by log2(cap) < 31. */
#define MAX_LEVELS 32

gf_blocks *gf_blocks_new(int nvar, int cap)
{
	gf_blocks *b;

	if (nvar < 1 || cap < 32 || cap % 2)
		return NULL;
	b = calloc(1, sizeof(*b));
	if (!b)
		return NULL;
	b->nvar = nvar;
	b->cap = cap;
	b->width = 1;
	b->sum = calloc((size_t)cap * (size_t)nvar, sizeof(double));
	b->pending = calloc((size_t)nvar, sizeof(double));
	if (!b->sum || !b->pending)
		return gf_blocks_free(b);
	return b;
}

gf_blocks *gf_blocks_free(gf_blocks *b)
{
	if (b) {
		free(b->sum);
		free(b->pending);
		free(b);
	}
	return NULL;
}

void gf_blocks_reset(gf_blocks *b)
{
	memset(b->sum, 0, (size_t)b->cap * (size_t)b->nvar * sizeof(double));
	memset(b->pending, 0, (size_t)b->nvar * sizeof(double));
	b->n = 0;
	b->width = 1;
	b->pending_n = 0;
	b->total = 0;
}

/* Merge neighbours pairwise in place: nb blocks of nvar sums become nb/2
 * (an odd last block is dropped).  Block j only reads 2j, 2j+1 >= j. */
static int merge_pairs(double *s, int nb, size_t nvar)
{
	for (size_t j = 0; j < (size_t)nb / 2; j++)
		for (size_t v = 0; v < nvar; v++)
			s[j * nvar + v] = s[2 * j * nvar + v] + s[(2 * j + 1) * nvar + v];
	return nb / 2;
}

/* Fold the elementary block into the pending one; a full pending block is
 * stored, and a full store is halved by merging neighbours. */
void gf_blocks_add(gf_blocks *b, const double *x)
{
	for (int v = 0; v < b->nvar; v++)
		b->pending[v] += x[v];
	b->total++;
	if (++b->pending_n < b->width)
		return;
	memcpy(b->sum + (size_t)b->n * b->nvar, b->pending, (size_t)b->nvar * sizeof(double));
	memset(b->pending, 0, (size_t)b->nvar * sizeof(double));
	b->pending_n = 0;
	if (++b->n == b->cap) {
		b->n = merge_pairs(b->sum, b->n, b->nvar);
		b->width *= 2;
	}
}

/* Total of nb blocks into tot, added in block order. */
static void sum_blocks(const double *s, int nb, size_t nvar, double *tot)
{
	memset(tot, 0, nvar * sizeof(double));
	for (size_t j = 0; j < (size_t)nb; j++)
		for (size_t v = 0; v < nvar; v++)
			tot[v] += s[j * nvar + v];
}

/* Jackknife standard error of f over nb blocks: tot and tmp are nvar
 * scratch, fk nb scratch.  NAN if f is NAN on any leave-one-out sum. */
static double jackknife(const double *s, int nb, size_t nvar, gf_stat_fn f, void *ctx,
			double *tot, double *tmp, double *fk)
{
	double fbar = 0, ss = 0;

	sum_blocks(s, nb, nvar, tot);
	for (int k = 0; k < nb; k++) {
		for (size_t v = 0; v < nvar; v++)
			tmp[v] = tot[v] - s[(size_t)k * nvar + v];
		fk[k] = f(tmp, ctx);
		fbar += fk[k];
	}
	fbar /= nb;
	for (int k = 0; k < nb; k++)
		ss += (fk[k] - fbar) * (fk[k] - fbar);
	return sqrt((nb - 1.0) / nb * ss);
}

/* Plateau rule (after Flyvbjerg & Petersen): the error estimate at level l,
 * from nb_l blocks, has a relative uncertainty of about 1/sqrt(2(nb_l-1)).
 * Take the first level whose successor does not exceed it by more than two
 * such uncertainties; while the error keeps growing (no plateau within the
 * levels available) take the largest, the least biased one.  A NAN level
 * is returned as it stands, so NAN propagates. */
static int plateau(const double *err, const int *nb, int nlev)
{
	int best = 0;

	for (int l = 0; l < nlev; l++)
		if (isnan(err[l]))
			return l;
	for (int l = 0; l + 1 < nlev; l++)
		if (err[l + 1] <= err[l] * (1 + 2 / sqrt(2.0 * (nb[l] - 1))))
			return l;
	for (int l = 1; l < nlev; l++)
		if (err[l] > err[best])
			best = l;
	return best;
}

/* Estimate f and its error over stored blocks [k0, k1): mean from the sum of
 * all of them, error from jackknives at levels 0, 1, ... (blocks merged
 * pairwise l times) while at least MIN_BLOCKS remain, read at the plateau.
 * Works on a copy, so the stored blocks are only read, and only in range. */
static int estimate_range(const gf_blocks *b, int k0, int k1, gf_stat_fn f, void *ctx,
			  gf_estimate *ret)
{
	size_t nvar = (size_t)b->nvar;
	int m = k1 - k0, nlev = 0, nb[MAX_LEVELS], l;
	double err[MAX_LEVELS], *s, *tot, *tmp, *fk;

	if (m < 1)
		return -EINVAL;
	s = malloc(((size_t)(m + 2) * nvar + (size_t)m) * sizeof(double));
	if (!s)
		return -ENOMEM;
	tot = s + (size_t)m * nvar;
	tmp = tot + nvar;
	fk = tmp + nvar;
	memcpy(s, b->sum + (size_t)k0 * nvar, (size_t)m * nvar * sizeof(double));

	sum_blocks(s, m, nvar, tot);
	ret->mean = f(tot, ctx);
	for (int n = m; n >= MIN_BLOCKS && nlev < MAX_LEVELS; n = merge_pairs(s, n, nvar)) {
		nb[nlev] = n;
		err[nlev++] = jackknife(s, n, nvar, f, ctx, tot, tmp, fk);
	}
	if (nlev == 0) {
		ret->err = NAN;
		ret->blocks = m;
		ret->level = 0;
	} else {
		l = plateau(err, nb, nlev);
		ret->err = err[l];
		ret->blocks = nb[l];
		ret->level = l;
	}
	free(s);
	return 0;
}

int gf_blocks_estimate(const gf_blocks *b, uint64_t upto, gf_stat_fn f, void *ctx,
		       gf_estimate *ret)
{
	uint64_t m = upto / b->width;

	return estimate_range(b, 0, m < (uint64_t)b->n ? (int)m : b->n, f, ctx, ret);
}

/* Compare f over the first and the last n/2 stored blocks (an odd middle
 * one is left out): z is their difference in combined standard errors. */
int gf_blocks_drift(const gf_blocks *b, gf_stat_fn f, void *ctx,
		    double *ret_f1, double *ret_f2, double *ret_z)
{
	int h = b->n / 2, r;
	gf_estimate e1, e2;

	r = estimate_range(b, 0, h, f, ctx, &e1);
	if (r < 0)
		return r;
	r = estimate_range(b, b->n - h, b->n, f, ctx, &e2);
	if (r < 0)
		return r;
	*ret_f1 = e1.mean;
	*ret_f2 = e2.mean;
	*ret_z = (e2.mean - e1.mean) / sqrt(e1.err * e1.err + e2.err * e2.err);
	return 0;
}
