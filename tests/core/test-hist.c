/* test-hist.c - the histograms' batch-means errors and the format-3 block conversion (src/core/hist.c).
 *
 * 1. Independent elementary blocks of multinomial counts (8 bins, 50 events
 *    each): over 400 replicas, the reported error of each bin against the
 *    scatter of the bin's value (ratio within 10 %: its own sampling error
 *    is about 4 %), and the value against the exact probability.
 * 2. The rules: fewer than GF_MIN_BLOCKS super-blocks, or super-blocks
 *    shorter than HIST_WIDTH_TAU tau, give NAN errors and say why; the
 *    values stay.
 * 3. hist_blocks_convert: a 512-block store into 32 super-blocks keeps
 *    every sum (stored + pending), the invariants and the total.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "../check.h"
#include "hist.h"

enum { NB = 8, EVENTS = 50, BLOCKS = 600, REPS = 400 };

static uint64_t rng = 0x9e3779b97f4a7c15ull;
static double uniform(void)
{
	rng ^= rng << 13;
	rng ^= rng >> 7;
	rng ^= rng << 17;
	return (rng >> 11) * 0x1.0p-53;
}

/* One elementary block: EVENTS events into bin b with probability p[b]
 * (the cumulative cp), then the total. */
static void block(const double *cp, double *x)
{
	memset(x, 0, sizeof(double) * (NB + 1));
	for (int e = 0; e < EVENTS; e++) {
		double u = uniform();
		int b = 0;
		while (b < NB - 1 && u >= cp[b])
			b++;
		x[b] += 1;
	}
	x[NB] = EVENTS;
}

int main(void)
{
	double p[NB], cp[NB], sum = 0, x[NB + 1];
	for (int b = 0; b < NB; b++)
		sum += p[b] = 1.0 + b;
	for (int b = 0; b < NB; b++)
		cp[b] = (b ? cp[b - 1] : 0) + (p[b] /= sum);
	double s1[NB] = {0}, s2[NB] = {0}, e2[NB] = {0}, v[NB], err[NB];
	for (int k = 0; k < REPS; k++) {
		gf_blocks *h = gf_blocks_new(NB + 1, HIST_BLOCKS);
		CHECK(h);
		for (int q = 0; q < BLOCKS; q++) {
			block(cp, x);
			gf_blocks_add(h, x);
		}
		CHECK(h->n >= GF_MIN_BLOCKS && h->pending_n > 0);   /* 18 of width 32, 24 pending */
		CHECK(hist_batch_means(h, NB, NULL, 1.0, 0.5, v, err) == GF_ERR_OK);
		for (int b = 0; b < NB; b++) {
			s1[b] += v[b];
			s2[b] += v[b] * v[b];
			e2[b] += err[b] * err[b];
		}
		gf_blocks_free(h);
	}
	double worst = 0;
	for (int b = 0; b < NB; b++) {
		double mean = s1[b] / REPS, scatter = sqrt((s2[b] - REPS * mean * mean) / (REPS - 1));
		double ratio = sqrt(e2[b] / REPS) / scatter, exact = sqrt(p[b] * (1 - p[b]) / (BLOCKS * EVENTS));
		printf("bin %d: p %.4f, mean %.4f, scatter %.5f (exact %.5f), reported/scatter %.3f\n", b, p[b], mean,
		       scatter, exact, ratio);
		CHECKF(fabs(mean - p[b]) < 4 * exact / sqrt(REPS), "bin %d: mean %.5f, p %.5f", b, mean, p[b]);
		CHECKF(fabs(ratio - 1) < 0.1, "bin %d: reported/scatter %.3f", b, ratio);
		worst = fabs(ratio - 1) > worst ? fabs(ratio - 1) : worst;
	}
	printf("batch means: reported/scatter within %.3f of 1 in every bin (%d replicas)\n", worst, REPS);

	/* the rules */
	gf_blocks *h = gf_blocks_new(NB + 1, HIST_BLOCKS);
	for (int q = 0; q < 10; q++) {
		block(cp, x);
		gf_blocks_add(h, x);
	}
	CHECK(hist_batch_means(h, NB, NULL, 1.0, 0.5, v, err) == GF_ERR_FEW_BLOCKS && isnan(err[0]) && v[0] > 0);
	for (int q = 10; q < BLOCKS; q++) {
		block(cp, x);
		gf_blocks_add(h, x);
	}
	/* width 32: tau 3.2 passes, 3.3 does not, an unknown tau never */
	CHECK(h->width == 32);
	CHECK(hist_batch_means(h, NB, NULL, 1.0, 3.2, v, err) == GF_ERR_OK && err[3] > 0);
	CHECK(hist_batch_means(h, NB, NULL, 1.0, 3.3, v, err) == GF_ERR_TOO_SHORT && isnan(err[3]) && v[3] > 0);
	CHECK(hist_batch_means(h, NB, NULL, 1.0, NAN, v, err) == GF_ERR_TOO_SHORT);
	gf_blocks_free(h);
	printf("rules: too few super-blocks and too short ones give no error, the values stay\n");

	/* conversion of a format-3 store (512 blocks): 437 of width 2 and one pending */
	gf_blocks *from = gf_blocks_new(NB + 1, 512), *to = gf_blocks_new(NB + 1, HIST_BLOCKS);
	CHECK(from && to);
	double tot[NB + 1] = {0};
	for (int q = 0; q < 512 + 2 * 181 + 1; q++) {
		block(cp, x);
		gf_blocks_add(from, x);
		for (int b = 0; b <= NB; b++)
			tot[b] += x[b];
	}
	CHECK(from->n == 437 && from->width == 2 && from->pending_n == 1);
	CHECK(hist_blocks_convert(from, to) == 0);
	/* 437 >> 4 = 27 groups of 16 blocks (width 32); 5 blocks and the pending one pending */
	CHECK(to->n == 27 && to->width == 32 && to->pending_n == 5 * 2 + 1 && to->total == from->total);
	CHECK(to->total == (uint64_t)to->n * to->width + to->pending_n);
	for (int b = 0; b <= NB; b++) {
		double t = to->pending[b];
		for (int q = 0; q < to->n; q++)
			t += to->sum[q * (NB + 1) + b];
		CHECKF(t == tot[b], "variable %d: %.17g after, %.17g before", b, t, tot[b]);   /* integer counts: exact */
	}
	gf_blocks *small = gf_blocks_new(NB + 1, HIST_BLOCKS);
	CHECK(hist_blocks_convert(to, small) == 0);   /* a 32-block store into 32: as it is */
	CHECK(small->n == to->n && small->width == to->width && small->pending_n == to->pending_n &&
	      memcmp(small->sum, to->sum, sizeof(double) * (size_t)to->n * (NB + 1)) == 0);
	CHECK(hist_blocks_convert(to, to) == -EINVAL);     /* not empty */
	gf_blocks_free(small);
	gf_blocks_free(from);
	gf_blocks_free(to);
	printf("conversion: 437 blocks of width 2 into 27 of 32 and a pending one, every count kept\n");
	printf("test-hist: all passed\n");
	return 0;
}
