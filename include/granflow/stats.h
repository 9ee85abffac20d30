/* stats.h - block averages of correlated time series and their errors.
 *
 * A gf_blocks holds the sums of nvar variables over consecutive blocks of
 * equal length (length counted in "elementary" blocks that the caller
 * adds one at a time).  Derived quantities (ratios such as N1 = (Pxx-Pyy)/p)
 * are functions of the summed variables.  Their standard error comes from
 * the integrated autocorrelation time of the jackknife pseudo-values of the
 * stored blocks, summed over an automatically chosen window (the "Gamma
 * method": Madras & Sokal 1988, Wolff 2004), or, where that autocorrelation
 * oscillates or turns negative, from an AR model's spectrum at zero
 * frequency; below GF_MIN_NEFF independent
 * samples the error is reported as unknown (NAN, status GF_ERR_TOO_SHORT).
 * Memory is bounded: when cap blocks are stored, neighbours are merged
 * pairwise and every stored block becomes twice as long.
 * Pure computation, no I/O; part of libgranflow_core.  docs/errors.md
 * describes the method, its tests and its thresholds.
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

/* Fewest effective independent samples (elementary blocks used / 2 tau) an
 * error is trusted from; below it the error is NAN and status
 * GF_ERR_TOO_SHORT.  Chosen from the synthetic tests (docs/errors.md). */
#define GF_MIN_NEFF 20.0
/* Fewest stored blocks an error is computed from at all. */
#define GF_MIN_BLOCKS 16

/* Why an error is what it is. */
enum {
	GF_ERR_OK = 0,        /* trusted */
	GF_ERR_TOO_SHORT,     /* fewer than GF_MIN_NEFF independent samples, or the
			       * autocorrelation did not decay within the series */
	GF_ERR_FEW_BLOCKS,    /* fewer than GF_MIN_BLOCKS stored blocks */
	GF_ERR_UNDEFINED,     /* f is not finite on some block subset */
	GF_ERR_NOT_FINITE,    /* f is finite, but the spread of its block values
			       * overflows (|values| near DBL_MAX): no error */
};
/* One phrase per status ("ok", "too short", ...); "unknown" otherwise. */
const char *gf_err_reason(int status);

/* Result of an estimate. */
typedef struct gf_estimate {
	double mean;          /* f(sum over all used blocks) */
	double err;           /* standard error; NAN unless status == GF_ERR_OK */
	int blocks;           /* stored blocks used */
	int level;            /* always 0 (errors are read on the stored blocks) */
	int status;           /* GF_ERR_* */
	int window;           /* lags (in stored blocks) summed into tau */
	double tau;           /* integrated autocorrelation time in elementary blocks
			       * (1/2 for independent ones); NAN if unknown */
	double n_eff;         /* effective independent samples: elementary blocks / (2 tau) */
	double tau_memory;    /* the time the trust rule counts (elementary blocks): tau,
			       * or for an oscillating series the AR model's longer
			       * memory; NAN if unknown */
	double err_raw;       /* the estimate before the too-short rule (diagnostics only) */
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
/* Slow variables of a series (docs/errors.md, "Slow variables"): n (<= 4) plain
 * means f(sums, ctx[i]) of hydrodynamic modes slower than the series' own
 * correlation looks.  The error of an average is then the Gamma method's on
 * its pseudo-values plus what their regression on the slow variables'
 * pseudo-values (their slow part) correlates beyond that window, summed up to
 * the slow part's own window; the error is trusted only if that window is
 * found too.  tau and n_eff include the slow part. */
typedef struct gf_slow {
	int n;
	gf_stat_fn f;
	void *const *ctx;
} gf_slow;
/* gf_blocks_estimate with slow variables (slow NULL or n 0: none). */
int gf_blocks_estimate_slow(const gf_blocks *b, uint64_t upto, gf_stat_fn f, void *ctx,
			    const gf_slow *slow, gf_estimate *ret);
/* Stationarity: estimate f over the first and the second half of the stored
 * blocks (an odd middle block left out); ret_z = (f2 - f1) / sqrt(e1^2 + e2^2)
 * (NAN unless both halves have a trusted error).  -EINVAL if fewer than 2
 * blocks. */
int gf_blocks_drift(const gf_blocks *b, gf_stat_fn f, void *ctx,
		    double *ret_f1, double *ret_f2, double *ret_z);
/* gf_blocks_drift with slow variables (as gf_blocks_estimate_slow). */
int gf_blocks_drift_slow(const gf_blocks *b, gf_stat_fn f, void *ctx, const gf_slow *slow,
			 double *ret_f1, double *ret_f2, double *ret_z);
/* Drop all data, keep nvar and cap. */
void gf_blocks_reset(gf_blocks *b);

#ifdef __cplusplus
}
#endif
#endif
