/* hist.h - per-bin errors of a histogram from a few coarse super-blocks (core internal).
 *
 * A histogram's block sums (counts per bin, then the normaliser) are kept
 * in HIST_BLOCKS super-blocks, not in the GF_RUN_BLOCKS_MAX blocks of the
 * scalar averages, so their memory and their snapshot are O(bins), not
 * O(bins x 512).  Too few blocks to resolve a correlation time, so each bin's
 * error is the plain batch-means one (jackknife over the super-blocks), and
 * it is trusted only when every super-block spans HIST_WIDTH_TAU times the
 * correlation time the scalar averages measure (the caller's tau): then the
 * batch means are nearly independent.  Reasoning and numbers:
 * docs/state-format.md, "Histogram super-blocks".
 */
#ifndef GF_HIST_H
#define GF_HIST_H

#include "granflow/stats.h"

/* Super-blocks of a histogram: 16 to 31 stored (gf_blocks halves a full
 * store), so the error of an error is 13 to 18 % (1 / sqrt(2 (m - 1))). */
#define HIST_BLOCKS 32
/* A bin's error is trusted when the super-blocks are at least this many
 * integrated autocorrelation times long: the batch-means variance is then
 * biased low by at most ~5 % (an AR(1) series: 0.93 to 0.97 of the true
 * error at 8 to 16 times, 0.86 at 4). */
#define HIST_WIDTH_TAU 10.0

/* value[b] = scale_b C_b / D, with C_b the counts of bin b and D the
 * normaliser (variable nb) summed over every elementary block added (the
 * stored super-blocks and the pending one); scale_b = scale[b], or s1 when
 * scale is NULL.  err[b]: the jackknife error over the stored super-blocks,
 * scaled to all the blocks added (sqrt(stored / total)), or NAN when fewer
 * than GF_MIN_BLOCKS are stored, when a super-block is shorter than
 * HIST_WIDTH_TAU tau elementary blocks (tau NAN: unknown) or when the
 * normaliser of a leave-one-out sum is 0.  Returns the GF_ERR_* status of
 * every bin's error; -ENODATA when nothing was added. */
int hist_batch_means(const gf_blocks *k, int nb, const double *scale, double s1, double tau,
		     double *value, double *err);

/* The same sums held in fewer, longer blocks: to (empty, to->cap <=
 * from->cap, the same nvar) gets from's stored blocks merged in groups of
 * 2^j (the least j with fewer than to->cap groups), the rest and from's
 * pending block as its pending block; nothing is dropped, total is kept.
 * For a store of state format 3 (512 blocks).  0, or -EINVAL if the shapes
 * do not fit. */
int hist_blocks_convert(const gf_blocks *from, gf_blocks *to);

#endif
