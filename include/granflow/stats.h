/* stats.h - block averages of correlated time series and their errors.
 *
 * A gf_blocks holds the sums of nvar variables over consecutive blocks of
 * equal length (length counted in "elementary" blocks that the caller
 * adds one at a time).  Derived quantities (ratios such as N1 = (Pxx-Pyy)/p)
 * are functions of the summed variables; their standard error comes from a
 * jackknife over blocks, repeated at coarser and coarser blocking levels
 * (Flyvbjerg & Petersen 1989) and read off where it stops growing.
 * Memory is bounded: when cap blocks are stored, neighbours are merged
 * pairwise and every stored block becomes twice as long.
 * Pure computation, no I/O; part of libgranflow_core.
 */
#ifndef GRANFLOW_STATS_H
#define GRANFLOW_STATS_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Public so that snapshots can save and restore it exactly. */
typedef struct gf_blocks {
	int nvar;             /* variables per block */
	int cap;              /* stored blocks before a pairwise merge (even, >= 32) */
	int n;                /* blocks stored */
	uint64_t width;       /* elementary blocks per stored block (power of two) */
	uint64_t pending_n;   /* elementary blocks in the pending (incomplete) block */
	uint64_t total;       /* elementary blocks added in all */
	double *sum;          /* cap x nvar: sums of stored blocks */
	double *pending;      /* nvar: sums of the pending block */
} gf_blocks;

/* A derived quantity from summed variables (e.g. sums[1]/sums[0]).  It must
 * not depend on the overall scale of the sums, since the jackknife applies it
 * to sums over fewer blocks: for a plain mean, carry a count as a variable. */
typedef double (*gf_stat_fn)(const double *sums, void *ctx);

/* Result of an estimate. */
typedef struct gf_estimate {
	double mean;          /* f(sum over all used blocks) */
	double err;           /* standard error; NAN if fewer than 8 blocks */
	int blocks;           /* blocks at the level the error was read at */
	int level;            /* blocking level (0 = stored blocks) */
} gf_estimate;

gf_blocks *gf_blocks_new(int nvar, int cap);
gf_blocks *gf_blocks_free(gf_blocks *b);
/* Add one elementary block's sums (nvar values). */
void gf_blocks_add(gf_blocks *b, const double *x);
/* Estimate f and its error from the stored blocks that lie within the first
 * `upto` elementary blocks (upto = b->total for all).  Only whole stored
 * blocks are used; the pending block is left out.  Returns -EINVAL when no
 * stored block qualifies, -ENOMEM when scratch (m+2 x nvar + m doubles)
 * cannot be allocated; ret is untouched on failure. */
int gf_blocks_estimate(const gf_blocks *b, uint64_t upto, gf_stat_fn f, void *ctx,
		       gf_estimate *ret);
/* Stationarity: estimate f over the first and the second half of the stored
 * blocks (an odd middle block left out); ret_z = (f2 - f1) / sqrt(e1^2 + e2^2)
 * (NAN if a half has fewer than 8 blocks).  -EINVAL if fewer than 2 blocks. */
int gf_blocks_drift(const gf_blocks *b, gf_stat_fn f, void *ctx,
		    double *ret_f1, double *ret_f2, double *ret_z);
/* Drop all data, keep nvar and cap. */
void gf_blocks_reset(gf_blocks *b);

#ifdef __cplusplus
}
#endif
#endif
