/* hist.c - per-bin errors of a histogram from a few coarse super-blocks (hist.h).
 *
 * Batch means: with m super-blocks each much longer than the correlation
 * time, the bins' block values are nearly independent, and the jackknife
 * over them (the ratio counts / normaliser needs it) is the whole estimate.
 * One pass over the stored rows per sum, row by row (the stored layout), so
 * a histogram of nb bins costs O(m nb) time and O(nb) scratch.
 * Pure computation, no I/O.
 */
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "hist.h"

int hist_batch_means(const gf_blocks *k, int nb, const double *scale, double s1, double tau,
		     double *value, double *err)
{
	if (k->total == 0)
		return -ENODATA;
	size_t nv = (size_t)k->nvar;
	int m = k->n;
	/* c: the stored counts per bin, then S1, S2 of the pseudo-values about f */
	double *c = calloc(3 * (size_t)nb + 1, sizeof(double));
	if (!c)
		return -ENOMEM;
	double *s1s = c + nb, *s2s = s1s + nb, d = 0;
	for (int q = 0; q < m; q++) {
		const double *row = k->sum + (size_t)q * nv;
		for (int b = 0; b < nb; b++)
			c[b] += row[b];
		d += row[nb];
	}
	double dall = d + k->pending[nb];
	for (int b = 0; b < nb; b++) {
		double sb = scale ? scale[b] : s1;
		value[b] = dall > 0 ? sb * (c[b] + k->pending[b]) / dall : NAN;
		err[b] = NAN;
	}
	int status = GF_ERR_OK;
	if (m < GF_MIN_BLOCKS)
		status = GF_ERR_FEW_BLOCKS;
	else if (!((double)k->width >= HIST_WIDTH_TAU * tau))   /* tau NAN too */
		status = GF_ERR_TOO_SHORT;
	for (int q = 0; q < m && status == GF_ERR_OK; q++)
		if (!(d - k->sum[(size_t)q * nv + nb] > 0))
			status = GF_ERR_UNDEFINED;
	if (status != GF_ERR_OK) {
		free(c);
		return status;
	}
	/* pseudo-values y_q = m f - (m - 1) f_q of f = scale C / D, f_q without
	 * super-block q; summed about f (their mean, to first order) */
	for (int q = 0; q < m; q++) {
		const double *row = k->sum + (size_t)q * nv;
		double dq = 1.0 / (d - row[nb]);
		for (int b = 0; b < nb; b++) {
			double sb = scale ? scale[b] : s1;
			double f = sb * c[b] / d, fq = sb * (c[b] - row[b]) * dq;
			double y = (m - 1.0) * (f - fq);   /* y_q - f */
			s1s[b] += y;
			s2s[b] += y * y;
		}
	}
	/* stored elementary blocks against all: the error of the mean of all */
	double shrink = sqrt((double)((uint64_t)m * k->width) / (double)k->total);
	for (int b = 0; b < nb; b++) {
		double var = (s2s[b] - s1s[b] * s1s[b] / m) / (m - 1.0) / m;
		err[b] = sqrt(var > 0 ? var : 0) * shrink;
	}
	free(c);
	return GF_ERR_OK;
}

int hist_blocks_convert(const gf_blocks *from, gf_blocks *to)
{
	if (from->nvar != to->nvar || to->cap > from->cap || to->n != 0 || to->total != 0)
		return -EINVAL;
	size_t nv = (size_t)from->nvar;
	int j = 0;
	while ((from->n >> j) >= to->cap)
		j++;
	int n2 = from->n >> j, g = 1 << j;
	memset(to->sum, 0, sizeof(double) * (size_t)to->cap * nv);
	memset(to->pending, 0, sizeof(double) * nv);
	for (int q = 0; q < from->n; q++) {
		const double *row = from->sum + (size_t)q * nv;
		double *dst = q / g < n2 ? to->sum + (size_t)(q / g) * nv : to->pending;
		for (size_t v = 0; v < nv; v++)
			dst[v] += row[v];
	}
	for (size_t v = 0; v < nv; v++)
		to->pending[v] += from->pending[v];
	to->n = n2;
	to->width = from->width << j;
	to->pending_n = (uint64_t)(from->n - n2 * g) * from->width + from->pending_n;
	to->total = from->total;
	return 0;
}
