/* test-stats.c - unit test of the block statistics (src/core/stats.c) on seeded synthetic series. */
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "granflow/stats.h"

#include "../check.h"
#include "../splitmix.h"

/* splitmix64: small, seedable, good enough for test inputs. */
static uint64_t rng_state;

static uint64_t rng_next(void) { return splitmix64(&rng_state); }

/* Uniform on (0, 1). */
static double rng_uniform(void)
{
	return ((rng_next() >> 11) + 0.5) * 0x1p-53;
}

/* Standard normal by Box-Muller (one of the pair is enough here). */
static double rng_normal(void)
{
	return sqrt(-2 * log(rng_uniform())) * cos(2 * M_PI * rng_uniform());
}

/* AR(1) x_t = phi x_{t-1} + eps_t, eps ~ N(0,1), started in its stationary law. */
typedef struct ar1 {
	double phi, x;
} ar1;

static ar1 ar1_start(double phi)
{
	return (ar1){ phi, rng_normal() / sqrt(1 - phi * phi) };
}

static double ar1_next(ar1 *a)
{
	return a->x = a->phi * a->x + rng_normal();
}

/* The ratio of the summed variables 1 and 0: with variable 0 a count (or a
 * weight), the (weighted) mean of variable 1. */
static double ratio(const double *s, void *ctx)
{
	(void)ctx;
	return s[1] / s[0];
}

static double nan_fn(const double *s, void *ctx)
{
	(void)s, (void)ctx;
	return NAN;
}

/* gf_blocks of {1, x_t} for t < n from an AR(1) with the given phi. */
static gf_blocks *ar1_blocks(int cap, double phi, int n, double trend)
{
	gf_blocks *b = gf_blocks_new(2, cap);
	ar1 a = ar1_start(phi);

	CHECK(b);
	for (int t = 0; t < n; t++)
		gf_blocks_add(b, (double[]){ 1, ar1_next(&a) + trend * t });
	return b;
}

/* (1) Stored and pending sums equal brute-force sums over their ranges.
 * Integer data below 2^20 keep every partial sum exact, so the check can
 * be == whatever order the merges add in. */
static void test_merge(void)
{
	enum { N = 10007, CAP = 64 };
	static double x[N][2];
	gf_blocks *b = gf_blocks_new(2, CAP);

	CHECK(b && b->n == 0 && b->width == 1 && b->total == 0);
	rng_state = 1;
	for (int t = 0; t < N; t++) {
		x[t][0] = (double)(rng_next() >> 44);
		x[t][1] = -(double)(rng_next() >> 45);
		gf_blocks_add(b, x[t]);
		CHECK(b->total == (uint64_t)t + 1);
		CHECK(b->n < CAP && b->pending_n < b->width);
		CHECK((uint64_t)b->n * b->width + b->pending_n == b->total);
	}
	/* Merges at total 64, 128, ..., 8192 leave width 256: 39 * 256 + 23. */
	CHECK(b->width == 256 && b->n == 39 && b->pending_n == 23);
	for (int k = 0; k <= b->n; k++) {
		uint64_t lo = k * b->width, hi = k < b->n ? lo + b->width : b->total;
		const double *got = k < b->n ? b->sum + 2 * k : b->pending;

		for (int v = 0; v < 2; v++) {
			double s = 0;

			for (uint64_t t = lo; t < hi; t++)
				s += x[t][v];
			CHECK(got[v] == s);
		}
	}
	gf_blocks_reset(b);
	CHECK(b->n == 0 && b->width == 1 && b->pending_n == 0 && b->total == 0);
	CHECK(b->pending[0] == 0 && b->pending[1] == 0);
	CHECK(b->nvar == 2 && b->cap == CAP);
	gf_blocks_add(b, x[0]);
	CHECK(b->n == 1 && b->sum[0] == x[0][0] && b->sum[1] == x[0][1]);
	b = gf_blocks_free(b);
	CHECK(b == NULL);
}

/* (2a) Error of the mean of one long AR(1), phi = 0.9, 2^16 samples, cap 256:
 * exact asymptotic error sigma_eps / (1 - phi) / sqrt(n) = 10 / 256.  The
 * store ends with 128 blocks of 512 samples, ~27 integrated correlation
 * times each, so neighbouring blocks are nearly independent and the window
 * stays short (W ~ 1-3): the error's relative scatter is about
 * sqrt((2W + 1) / 128) < 0.25 (Madras & Sokal), 25 % is > 1 sigma at the
 * worst window and 2-3 sigma at the usual one.  The seed is fixed, so the
 * test is deterministic; the margin says it is not tuned to the seed. */
static void test_ar1_error(void)
{
	const int n = 1 << 16;
	const double exact = 1 / (1 - 0.9) / sqrt(n);
	gf_blocks *b;
	gf_estimate e;

	rng_state = 2385;
	b = ar1_blocks(256, 0.9, n, 0);
	CHECK(b->n == 128 && b->width == 512);
	CHECK(gf_blocks_estimate(b, b->total, ratio, NULL, &e) == 0);
	printf("ar1 phi=0.9 n=2^16: mean %.5f err %.5f exact %.5f (ratio %.3f) blocks %d tau %.1f n_eff %.1f\n",
	       e.mean, e.err, exact, e.err / exact, e.blocks, e.tau, e.n_eff);
	CHECK(e.blocks == 128 && e.status == GF_ERR_OK);
	/* tau = (1 + phi) / (2 (1 - phi)) = 9.5 samples is far below the stored
	 * block (512): tau is only resolved to about half a block, an upper
	 * bound; n_eff counts independent blocks */
	CHECK(e.tau >= 9.5 && e.tau <= 512 && fabs(e.n_eff * 2 * e.tau - n) < 1e-6 * n);
	CHECK(fabs(e.err / exact - 1) < 0.25);
	CHECK(fabs(e.mean) < 4 * exact);
	gf_blocks_free(b);
}

/* (2b) Coverage over 400 replicas of 2^14 samples, phi = 0.5, cap 256 (128
 * blocks of 128 samples, ~40 tau each), among the trusted ones.  The
 * window sum has (2W + 1) / 128 relative variance, so the t-ratio is
 * roughly Student-t with ~40 degrees of freedom: P(|mean| < 1.96 err) ~
 * 0.945.  The observed fraction is binomial with sd sqrt(0.945 * 0.055 /
 * 400) = 0.011; 0.91-0.98 is +-3.2 sd (a false failure ~1e-3 per seed),
 * while an error off by 25 % moves the coverage to 0.88 or 0.99 and fails.
 * (With 32 blocks the same series gives 0.86: a few blocks give a noisy
 * error, as docs/errors.md says.) */
#define COV_CAP 256
#define COV_N (1 << 14)
static void test_coverage(void)
{
	enum { R = 400 };
	int hit = 0, short_ = 0;

	rng_state = 77;
	for (int r = 0; r < R; r++) {
		gf_blocks *b = ar1_blocks(COV_CAP, 0.5, COV_N, 0);
		gf_estimate e;

		CHECK(gf_blocks_estimate(b, b->total, ratio, NULL, &e) == 0);
		CHECK(e.blocks == COV_CAP / 2);
		if (e.status != GF_ERR_OK) {
			CHECK(e.status == GF_ERR_TOO_SHORT && isnan(e.err) && e.n_eff < GF_MIN_NEFF);
			short_ += 1;
			continue;
		}
		hit += fabs(e.mean) < 1.96 * e.err;
		gf_blocks_free(b);
	}
	printf("coverage phi=0.5 n=2^14, %d replicas (%d too short): %.4f\n", R, short_,
	       (double)hit / (R - short_));
	/* 128 nearly independent blocks: n_eff ~ 128, never below 20 */
	CHECK(short_ == 0);
	CHECK(hit >= 0.91 * R && hit <= 0.98 * R);
}

/* (3) Weighted mean sum(w y) / sum(w) with weights w ~ U(0.5, 1.5) per sample
 * and y = 2.385 + AR(1), phi = 0.5; 300 replicas of 2^12 samples, cap 128
 * (64 blocks of 64 samples).  The rms reported error is compared with the sd
 * of the estimates across replicas.  That sd has a relative uncertainty
 * 1/sqrt(2 * 299) = 4 %; the rms error averages 300 estimates of ~9 %
 * scatter each, < 1 %; the blocking bias at 64 samples (~20 tau) is ~5 %.
 * 20 % is thus ~4 sigma beyond the bias.  The mean of the estimates must be
 * within 4 standard errors (sd / sqrt(300)) of 2.385: the ratio bias is
 * O(1/n) and negligible here. */
static void test_ratio(void)
{
	enum { R = 300, N = 1 << 12 };
	const double mu = 2.385;
	double s1 = 0, s2 = 0, se2 = 0, sd, rms;
	int ok = 0;

	rng_state = 4242;
	for (int r = 0; r < R; r++) {
		gf_blocks *b = gf_blocks_new(2, 128);
		ar1 a = ar1_start(0.5);
		gf_estimate e;

		CHECK(b);
		for (int t = 0; t < N; t++) {
			double w = 0.5 + rng_uniform();

			gf_blocks_add(b, (double[]){ w, w * (mu + ar1_next(&a)) });
		}
		CHECK(gf_blocks_estimate(b, b->total, ratio, NULL, &e) == 0);
		s1 += e.mean;
		s2 += e.mean * e.mean;
		if (e.status == GF_ERR_OK) {
			se2 += e.err * e.err;
			ok++;
		}
		gf_blocks_free(b);
	}
	/* 64 nearly independent blocks are trusted, but noise now and then
	 * shapes them like an oscillation, whose memory the AR branch counts
	 * (1 of 300 with this seed): at most 1 % too short */
	CHECK(ok >= R - R / 100);
	sd = sqrt((s2 - s1 * s1 / R) / (R - 1));
	rms = sqrt(se2 / ok);
	printf("ratio: mean %.5f (exact %.3f, +- %.5f) sd over replicas %.5f rms err %.5f (ratio %.3f)\n",
	       s1 / R, mu, sd / sqrt(R), sd, rms, rms / sd);
	CHECK(fabs(s1 / R - mu) < 4 * sd / sqrt(R));
	CHECK(fabs(rms / sd - 1) < 0.20);
}

/* (4) Drift.  Stationary: 200 replicas of 2^14 samples, phi = 0.5, cap 256
 * (128 blocks of 128 samples, 64 per half, each half n_eff ~ 64 > 20).  z
 * is roughly Student-t with ~30 degrees of freedom or more: P(|z| > 4) ~
 * 4e-4, so 2 or more of 200 (allowed: 1 %) has probability ~3e-3.  Trend: a
 * ramp a*t with a*n/2 = 10 * 4/sqrt(n), ten times the combined error of the
 * two half means (each sigma_inf/sqrt(n/2), sigma_inf = 2); the ramp also
 * inflates the errors (it looks like a slow mode within each half), so z
 * ends lower than 10, but well above 4. */
static void test_drift(void)
{
	enum { R = 200, N = 1 << 14 };
	double f1, f2, z, s1 = 0, s2 = 0;
	int bad = 0, unjudged = 0;
	gf_blocks *b;

	rng_state = 99;
	for (int r = 0; r < R; r++) {
		b = ar1_blocks(256, 0.5, N, 0);
		CHECK(gf_blocks_drift(b, ratio, NULL, &f1, &f2, &z) == 0);
		unjudged += !isfinite(z);
		bad += fabs(z) >= 4;
		gf_blocks_free(b);
	}
	printf("drift stationary: %d of %d with |z| >= 4, %d too short\n", bad, R, unjudged);
	/* a half of 64 blocks is judged "too short" when noise in the window sum
	 * makes tau look 1.6 times too long (n_eff < 20) or the window does not
	 * close within 32 lags: a few per cent (4 of 200 with this seed) */
	CHECK(bad <= R / 100 && unjudged <= R / 20);

	/* the ramp: never judged steady (z > 4, or each half too short to tell) */
	b = ar1_blocks(256, 0.5, N, 80 / pow(N, 1.5));
	CHECK(gf_blocks_drift(b, ratio, NULL, &f1, &f2, &z) == 0);
	printf("drift trend: f1 %.4f f2 %.4f z %.2f\n", f1, f2, z);
	CHECK(f2 > f1 && !(z <= 4));
	gf_blocks_free(b);

	/* a step of 10 combined errors between the halves: z ~ 10, > 4 */
	b = gf_blocks_new(2, 256);
	CHECK(b);
	ar1 a = ar1_start(0.5);
	for (int t = 0; t < N; t++)
		gf_blocks_add(b, (double[]){ 1, ar1_next(&a) + (t >= N / 2) * 40 / sqrt(N) });
	CHECK(gf_blocks_drift(b, ratio, NULL, &f1, &f2, &z) == 0);
	printf("drift step: f1 %.4f f2 %.4f z %.2f\n", f1, f2, z);
	CHECK(f2 > f1 && z > 4);
	gf_blocks_free(b);

	/* 15 blocks: halves of 7, too few for an error; the middle block is left out. */
	b = ar1_blocks(128, 0.5, 15, 0);
	CHECK(gf_blocks_drift(b, ratio, NULL, &f1, &f2, &z) == 0);
	CHECK(isnan(z));
	for (int k = 0; k < 7; k++) {
		s1 += b->sum[2 * k + 1];
		s2 += b->sum[2 * (k + 8) + 1];
	}
	CHECK(f1 == s1 / 7 && f2 == s2 / 7);
	gf_blocks_free(b);
}

static int same_estimate(const gf_estimate *a, const gf_estimate *b)
{
	return a->mean == b->mean && (a->err == b->err || (isnan(a->err) && isnan(b->err))) &&
	       a->blocks == b->blocks && a->status == b->status && a->tau == b->tau;
}

/* (5) upto: estimating over the first quarter equals estimating a separate
 * store fed only that quarter, when both hold the same blocks.  Without
 * merges (width 1) that holds for any data.  With merges the two stores
 * block the quarter identically only if the small one has cap/4 (here 128
 * and 32, both ending at width 64), and they add in different orders, so
 * the data are multiples of 2^-10 of size ~1, whose sums are exact. */
static void test_upto(void)
{
	enum { N = 6400 };
	static double x[N];
	gf_blocks *big, *small;
	gf_estimate e1, e2;

	rng_state = 5;
	for (int t = 0; t < N; t++)
		x[t] = rng_normal();
	big = gf_blocks_new(2, 256);
	small = gf_blocks_new(2, 256);
	CHECK(big && small);
	for (int t = 0; t < 200; t++) {
		gf_blocks_add(big, (double[]){ 1, x[t] });
		if (t < 50)
			gf_blocks_add(small, (double[]){ 1, x[t] });
	}
	CHECK(big->width == 1 && big->n == 200);
	CHECK(gf_blocks_estimate(big, big->total / 4, ratio, NULL, &e1) == 0);
	CHECK(gf_blocks_estimate(small, small->total, ratio, NULL, &e2) == 0);
	CHECK(e1.blocks >= 8 && same_estimate(&e1, &e2));
	gf_blocks_free(big);
	gf_blocks_free(small);

	for (int t = 0; t < N; t++)
		x[t] = ldexp(round(ldexp(x[t], 10)), -10);
	big = gf_blocks_new(2, 128);
	small = gf_blocks_new(2, 32);
	CHECK(big && small);
	for (int t = 0; t < N; t++) {
		gf_blocks_add(big, (double[]){ 1, x[t] });
		if (t < N / 4)
			gf_blocks_add(small, (double[]){ 1, x[t] });
	}
	CHECK(big->width == 64 && small->width == 64 && big->n == 100 && small->n == 25);
	CHECK(gf_blocks_estimate(big, big->total / 4, ratio, NULL, &e1) == 0);
	CHECK(gf_blocks_estimate(small, small->total, ratio, NULL, &e2) == 0);
	CHECK(e1.blocks >= 8 && same_estimate(&e1, &e2));
	/* upto beyond total uses all stored blocks; a partial block is left out. */
	CHECK(gf_blocks_estimate(big, UINT64_MAX, ratio, NULL, &e1) == 0);
	CHECK(gf_blocks_estimate(big, big->total, ratio, NULL, &e2) == 0);
	CHECK(same_estimate(&e1, &e2));
	CHECK(gf_blocks_estimate(small, 25 * 64 - 1, ratio, NULL, &e1) == 0);
	CHECK(gf_blocks_estimate(small, 24 * 64, ratio, NULL, &e2) == 0);
	CHECK(same_estimate(&e1, &e2) && e1.blocks == 24);
	gf_blocks_free(big);
	gf_blocks_free(small);
}

/* (6) Error paths and degenerate inputs. */
static void test_errors(void)
{
	gf_blocks *b;
	gf_estimate e = { .mean = 2.385, .err = 2.385, .blocks = -1, .level = -1 };
	double f1 = 2.385, f2 = 2.385, z = 2.385;

	CHECK(gf_blocks_new(1, 33) == NULL);
	CHECK(gf_blocks_new(1, 30) == NULL);
	CHECK(gf_blocks_new(1, 0) == NULL);
	CHECK(gf_blocks_new(0, 32) == NULL);
	CHECK(gf_blocks_free(NULL) == NULL);

	b = gf_blocks_new(2, 32);
	CHECK(b);
	CHECK(gf_blocks_estimate(b, b->total, ratio, NULL, &e) == -EINVAL);
	CHECK(gf_blocks_drift(b, ratio, NULL, &f1, &f2, &z) == -EINVAL);
	CHECK(e.mean == 2.385 && e.blocks == -1 && f1 == 2.385 && z == 2.385);

	rng_state = 6;
	for (int t = 0; t < GF_MIN_BLOCKS - 1; t++)
		gf_blocks_add(b, (double[]){ 1, 2.385 + rng_normal() });
	CHECK(gf_blocks_estimate(b, 0, ratio, NULL, &e) == -EINVAL);
	CHECK(gf_blocks_estimate(b, b->total, ratio, NULL, &e) == 0);
	CHECK(isfinite(e.mean) && isnan(e.err) && e.blocks == GF_MIN_BLOCKS - 1 && e.level == 0);
	CHECK(e.status == GF_ERR_FEW_BLOCKS && strcmp(gf_err_reason(e.status), "too few blocks") == 0);
	CHECK(strcmp(gf_err_reason(GF_ERR_TOO_SHORT), "too short") == 0);

	/* A constant series (dyadic, so every sum is exact) has the rounding-scale
	 * error 1e-12 relative (and a rounding drift is no drift). */
	gf_blocks_reset(b);
	for (int t = 0; t < 100; t++)
		gf_blocks_add(b, (double[]){ 1, 2.375 });
	CHECK(gf_blocks_estimate(b, b->total, ratio, NULL, &e) == 0);
	CHECK(e.mean == 2.375 && e.err == 1e-12 * 2.375 && e.level == 0 && e.status == GF_ERR_OK);

	/* NAN from f propagates, it does not break the estimate. */
	CHECK(gf_blocks_estimate(b, b->total, nan_fn, NULL, &e) == 0);
	CHECK(isnan(e.mean) && isnan(e.err) && e.status == GF_ERR_UNDEFINED);
	CHECK(gf_blocks_drift(b, nan_fn, NULL, &f1, &f2, &z) == 0);
	CHECK(isnan(f1) && isnan(f2) && isnan(z));

	/* Values near DBL_MAX: f and its pseudo-values are finite, their spread
	 * (Gamma(0)) overflows.  That is no error, least of all a trusted
	 * infinite one (before: the "constant" branch reported err = inf, ok). */
	gf_blocks_reset(b);
	rng_state = 7;
	for (int t = 0; t < 100; t++)
		gf_blocks_add(b, (double[]){ 1, 1e300 * (1 + rng_normal()) });
	CHECK(gf_blocks_estimate(b, b->total, ratio, NULL, &e) == 0);
	CHECK(isfinite(e.mean) && isnan(e.err) && e.status == GF_ERR_NOT_FINITE);
	CHECK(strcmp(gf_err_reason(e.status), "not finite") == 0);
	CHECK(gf_blocks_drift(b, ratio, NULL, &f1, &f2, &z) == 0);
	CHECK(isfinite(f1) && isfinite(f2) && isnan(z));
	/* 18 blocks of an anticorrelated MA(1), x_k = e_k - 0.5 e_{k-1}
	 * (rho(1) = -0.4: tau ~ 0.1 block): tau is not resolved below half a
	 * block, so 18 blocks are 18 independent samples at most, fewer than
	 * GF_MIN_NEFF (before: n_eff = 18 / (2 tau) ~ 90, trusted) */
	gf_blocks_reset(b);
	{
		double eprev = rng_normal();
		for (int t = 0; t < 18; t++) {
			double e1 = rng_normal();
			gf_blocks_add(b, (double[]){ 1, 2.385 + e1 - 0.5 * eprev });
			eprev = e1;
		}
	}
	CHECK(gf_blocks_estimate(b, b->total, ratio, NULL, &e) == 0);
	printf("MA(1) anticorrelated, 18 blocks: status %s, tau %.2f, n_eff %.1f\n",
	       gf_err_reason(e.status), e.tau, e.n_eff);
	CHECK(e.status == GF_ERR_TOO_SHORT && isnan(e.err));
	/* large but representable spread (sd 0.1 % of 1e155: mean^2 overflows,
	 * Gamma(0) does not) is no constant: a finite, trusted error */
	gf_blocks_free(b);
	b = gf_blocks_new(2, 512);
	CHECK(b);
	for (int t = 0; t < 400; t++)
		gf_blocks_add(b, (double[]){ 1, 1e155 * (1 + 0.001 * rng_normal()) });
	CHECK(gf_blocks_estimate(b, b->total, ratio, NULL, &e) == 0);
	printf("1e155 +- 0.1 %%: status %d err %g (exact %g), n_eff %.1f\n", e.status, e.err, 1e152 / 20, e.n_eff);
	CHECK(e.status == GF_ERR_OK && fabs(e.err / (1e152 / 20) - 1) < 0.3);
	gf_blocks_free(b);
}

/* Exact variance of the mean of n values of a stationary AR(1) with
 * lag-one correlation phi and variance v. */
static double ar1_var_mean(double phi, double v, double n)
{
	return v / n * ((1 + phi) / (1 - phi) - 2 * phi * (1 - pow(phi, n)) / (n * (1 - phi) * (1 - phi)));
}

/* Estimate the mean of b (the ratio of its variables 1 and 0) and count it:
 * trusted ones into *ok and their reported / exact error into *sr, the
 * rest (which must be "too short" with a NAN error) into *too_short.
 * Returns the estimate's mean. */
static double tally(const gf_blocks *b, double exact, int *ok, int *too_short, double *sr)
{
	gf_estimate e;

	CHECK(gf_blocks_estimate(b, b->total, ratio, NULL, &e) == 0);
	if (e.status == GF_ERR_OK) {
		++*ok;
		*sr += e.err / exact;
	} else {
		CHECK(e.status == GF_ERR_TOO_SHORT && isnan(e.err));
		++*too_short;
	}
	return e.mean;
}

/* R realisations of n samples of x = fast + amp_slow * slow, where fast and
 * slow are unit-variance AR(1)s with exponential correlation times tf and
 * ts samples (ts = 0: no slow part), through a cap-512 store like a run's.
 * Returns the mean over trusted realisations of reported / exact error
 * (NAN if none), the fraction too short in *ret_short, and the scatter of
 * the realisations' means over the exact error in *ret_scatter. */
static double synthetic(int R, long n, double tf, double ts, double amp_slow, double *ret_short,
			double *ret_scatter)
{
	double pf = exp(-1 / tf), ps = ts > 0 ? exp(-1 / ts) : 0;
	double exact = sqrt(ar1_var_mean(pf, 1, n) + (ts > 0 ? ar1_var_mean(ps, amp_slow * amp_slow, n) : 0));
	double sr = 0, sm = 0, sm2 = 0;
	int ok = 0, too_short = 0;

	for (int r = 0; r < R; r++) {
		gf_blocks *b = gf_blocks_new(2, 512);
		double xf = rng_normal(), xs = rng_normal();

		CHECK(b);
		for (long t = 0; t < n; t++) {
			xf = pf * xf + sqrt(1 - pf * pf) * rng_normal();
			xs = ps * xs + sqrt(1 - ps * ps) * rng_normal();
			gf_blocks_add(b, (double[]){ 1, xf + (ts > 0 ? amp_slow * xs : 0) });
		}
		double mean = tally(b, exact, &ok, &too_short, &sr);
		sm += mean;
		sm2 += mean * mean;
		gf_blocks_free(b);
	}
	*ret_short = (double)too_short / R;
	*ret_scatter = sqrt((sm2 - sm * sm / R) / (R - 1)) / exact;
	printf("synthetic tf=%g ts=%g amp=%g n=%ld: %d/%d trusted, reported/exact %.3f, "
	       "scatter/exact %.3f\n", tf, ts, amp_slow, n, ok, R, ok ? sr / ok : NAN, *ret_scatter);
	return ok ? sr / ok : NAN;
}

/* (7) The estimator against exact errors of synthetic series with slow modes,
 * 200 realisations each, through a cap-512 store (256-511 stored blocks at
 * the end, as in a run).  The accuracy asked of the mean reported error is
 * 15 % (issue 9); its own sampling error is < 2 % here (the reported error
 * scatters by < 25 % per realisation), so 15 % tests the bias, not luck.
 * The scatter of the realisations' means must match the exact error within
 * 4 / sqrt(2 * 199) = 28 % (a check of the generator and of `exact`).
 *   - AR(1), tau 1 sample: right at any length.
 *   - AR(1), tau 100: right from 82 correlation times on (n_eff ~ 40); too
 *     short at 10 correlation times (n_eff ~ 5, a quarter of GF_MIN_NEFF)
 *     nearly always, and at 20 (n_eff ~ 10) in most realisations.
 *   - fast + slow (tau 1 and 100): with the slow part dominant in the error
 *     (amplitude 0.3: 80 % of the error variance, 8 % of the series
 *     variance) and hidden (amplitude 0.104: half the error variance, 1 % of
 *     the series variance) right from 82 slow correlation times on.  At
 *     fewer the hidden slow mode is invisible to any estimator of this kind
 *     (the error is then too small by up to 25 %: docs/errors.md). */
static void test_synthetic(void)
{
	enum { R = 200 };
	double sh, sc, q;

	rng_state = 2026;
	q = synthetic(R, 4096, 1, 0, 0, &sh, &sc);
	CHECK(sh == 0 && fabs(q - 1) < 0.15 && fabs(sc - 1) < 0.28);
	q = synthetic(R, 1L << 17, 1, 0, 0, &sh, &sc);
	CHECK(sh == 0 && fabs(q - 1) < 0.15 && fabs(sc - 1) < 0.28);
	for (long n = 8192; n <= 16384; n *= 2) {
		q = synthetic(R, n, 100, 0, 0, &sh, &sc);
		CHECK(sh < 0.1 && fabs(q - 1) < 0.15 && fabs(sc - 1) < 0.28);
		q = synthetic(R, n, 1, 100, 0.3, &sh, &sc);
		CHECK(sh < 0.05 && fabs(q - 1) < 0.15 && fabs(sc - 1) < 0.28);
		q = synthetic(R, n, 1, 100, 0.104, &sh, &sc);
		CHECK(sh < 0.05 && fabs(q - 1) < 0.15 && fabs(sc - 1) < 0.28);
	}
	synthetic(R, 1024, 100, 0, 0, &sh, &sc);
	CHECK(sh >= 0.95);
	synthetic(R, 2048, 100, 0, 0, &sh, &sc);
	CHECK(sh >= 0.75);
}

static double slow_var(const double *s, void *ctx)
{
	(void)ctx;
	return s[2] / s[0];
}

/* (8) Slow variables (gf_blocks_estimate_slow): x = fast + amp * slow as in
 * (7), and the slow AR(1) itself, seen through independent unit noise of
 * its own (as a run sees its shear mode), as the slow variable.  Returns the
 * mean reported / exact error over trusted realisations; *ret_plain the same
 * without the slow variable. */
static double synthetic_slow(int R, long n, double ts, double amp, double *ret_short,
			     double *ret_plain)
{
	double pf = exp(-1.0), ps = exp(-1 / ts);
	double exact = sqrt(ar1_var_mean(pf, 1, n) + ar1_var_mean(ps, amp * amp, n));
	double sr = 0, sp = 0;
	int ok = 0, okp = 0, too_short = 0;
	void *ctx[1] = { NULL };
	gf_slow slow = { 1, slow_var, ctx };

	for (int r = 0; r < R; r++) {
		gf_blocks *b = gf_blocks_new(3, 512);
		double xf = rng_normal(), xs = rng_normal();
		gf_estimate e, ep;

		CHECK(b);
		for (long t = 0; t < n; t++) {
			xf = pf * xf + sqrt(1 - pf * pf) * rng_normal();
			xs = ps * xs + sqrt(1 - ps * ps) * rng_normal();
			gf_blocks_add(b, (double[]){ 1, xf + amp * xs, xs + rng_normal() });
		}
		CHECK(gf_blocks_estimate_slow(b, b->total, ratio, NULL, &slow, &e) == 0);
		CHECK(gf_blocks_estimate(b, b->total, ratio, NULL, &ep) == 0);
		if (e.status == GF_ERR_OK) {
			ok++;
			sr += e.err / exact;
		} else {
			too_short++;
		}
		if (ep.status == GF_ERR_OK) {
			okp++;
			sp += ep.err / exact;
		}
		gf_blocks_free(b);
	}
	*ret_short = (double)too_short / R;
	*ret_plain = okp ? sp / okp : NAN;
	printf("slow variable ts=%g amp=%g n=%ld: %d/%d trusted, reported/exact %.3f "
	       "(without the slow variable %.3f)\n", ts, amp, n, ok, R, ok ? sr / ok : NAN, *ret_plain);
	return ok ? sr / ok : NAN;
}

/* The slow variable must make the hidden slow mode's share visible where the
 * plain Gamma method misses it (20 and 40 slow correlation times), and must
 * not inflate the error of a series that does not couple to it (amp 0). */
static void test_slow_variables(void)
{
	enum { R = 200 };
	double sh, qp, q;

	rng_state = 77;
	for (long n = 2048; n <= 4096; n *= 2) {
		q = synthetic_slow(R, n, 100, 0.104, &sh, &qp);
		CHECK(sh < 0.1 && fabs(q - 1) < 0.15);
		q = synthetic_slow(R, n, 100, 0.05, &sh, &qp);
		CHECK(sh < 0.1 && fabs(q - 1) < 0.15);
		q = synthetic_slow(R, n, 100, 0, &sh, &qp);
		CHECK(sh < 0.1 && fabs(q - 1) < 0.15);
	}
}

/* AR(2) x_t = phi1 x_{t-1} + phi2 x_{t-2} + eps_t with complex roots
 * r exp(+-i theta): an autocorrelation r^t cos(theta t - psi) / cos(psi) that
 * oscillates with period 2 pi / theta and decays in -1/ln r.  Exact
 * variance of the mean of n values (eps ~ N(0, 1)) from the Yule-Walker
 * recursion rho(t) = phi1 rho(t-1) + phi2 rho(t-2). */
static double ar2_var_mean(double phi1, double phi2, long n)
{
	double g0 = (1 - phi2) / ((1 + phi2) * ((1 - phi2) * (1 - phi2) - phi1 * phi1));
	double rm2 = 1, rm1 = phi1 / (1 - phi2), s = 0;

	for (long t = 1; t < n; t++) {
		s += (1 - (double)t / n) * rm1;
		double r = phi1 * rm1 + phi2 * rm2;
		rm2 = rm1;
		rm1 = r;
	}
	return g0 / n * (1 + 2 * s);
}

/* R realisations of the AR(2) above (period and decay time in samples),
 * n elementary blocks of `per` samples each (per 1: the samples are the
 * blocks) through a cap-512 store.  Returns the mean reported / exact error
 * over the trusted ones (NAN if none); *ret_short the fraction too short. */
static double oscillating(int R, long n, int per, double period, double decay, double *ret_short)
{
	double r = exp(-1 / decay), th = 2 * M_PI / period;
	double phi1 = 2 * r * cos(th), phi2 = -r * r;
	double exact = sqrt(ar2_var_mean(phi1, phi2, n * per));
	double sr = 0;
	int ok = 0, too_short = 0;

	for (int q = 0; q < R; q++) {
		gf_blocks *b = gf_blocks_new(2, 512);
		double x1 = 0, x2 = 0, acc = 0;

		CHECK(b);
		for (long t = -20 * (long)decay; t < n * per; t++) {
			double x = phi1 * x1 + phi2 * x2 + rng_normal();
			x2 = x1;
			x1 = x;
			if (t < 0)
				continue;   /* burn-in: start near the stationary law */
			acc += x;
			if ((t + 1) % per == 0) {
				gf_blocks_add(b, (double[]){ per, acc });
				acc = 0;
			}
		}
		tally(b, exact, &ok, &too_short, &sr);
		gf_blocks_free(b);
	}
	*ret_short = (double)too_short / R;
	printf("oscillating period %g decay %g, %ld blocks of %d: %d/%d trusted, reported/exact %.3f\n",
	       period, decay, n, per, ok, R, ok ? sr / ok : NAN);
	return ok ? sr / ok : NAN;
}

/* (9) Oscillating, anticorrelated autocorrelation (docs/errors.md, "Negative
 * lobes"): an AR(2) with complex roots, whose running sum C(W) rises over
 * the first positive half-period and falls below the white-noise value in
 * the negative one; the variance of the mean is then far below the positive
 * lobe's (period 8 blocks, decay 8: S(0) is 1/12 of the positive lobe's).
 * The window rule assumes an exponential decay and closes inside the
 * negative lobe (before this branch: reported/exact 0.44-0.84 with the
 * trusted fraction 8-98 %); the AR spectrum must be within 15 % on average,
 * with 400 blocks (25-50 decay times) nearly always trusted, with 100 blocks
 * (6-12 decay times: fewer than GF_MIN_NEFF memory times) mostly too short.
 * Through merges too: period and decay 1024 samples, 49152 samples (384
 * stored blocks of 128, 48 decay times). */
static void test_oscillating(void)
{
	enum { R = 200 };
	double sh, q;

	rng_state = 909;
	q = oscillating(R, 400, 1, 8, 8, &sh);
	CHECK(sh < 0.05 && fabs(q - 1) < 0.15);
	q = oscillating(R, 400, 1, 6, 10, &sh);
	CHECK(sh < 0.05 && fabs(q - 1) < 0.15);
	oscillating(R, 100, 1, 6, 10, &sh);
	CHECK(sh >= 0.9);
	oscillating(R, 100, 1, 8, 8, &sh);
	CHECK(sh >= 0.75);
	q = oscillating(50, 384, 128, 1024, 1024, &sh);
	CHECK(sh < 0.1 && fabs(q - 1) < 0.15);
}

/* R realisations of n blocks of x = AR(2) (period 8, decay 8 blocks: an
 * oscillation, whose negative lobe sends the estimate to the AR branch) +
 * amp * slow, the slow part a unit-variance AR(1) with correlation time ts
 * blocks, seen as a slow variable through unit noise of its own (as in (8));
 * no merges (cap above n).  Returns the mean reported / exact error over the
 * trusted ones (NAN if none); *ret_short the fraction too short. */
static double osc_slow(int R, long n, double ts, double amp, double *ret_short)
{
	double r = exp(-1 / 8.0), th = 2 * M_PI / 8, phi1 = 2 * r * cos(th), phi2 = -r * r;
	double ps = exp(-1 / ts);
	double exact = sqrt(ar2_var_mean(phi1, phi2, n) + ar1_var_mean(ps, amp * amp, n));
	double sr = 0;
	int ok = 0;
	void *ctx[1] = { NULL };
	gf_slow slow = { 1, slow_var, ctx };

	for (int q = 0; q < R; q++) {
		gf_blocks *b = gf_blocks_new(3, 4096);
		double x1 = 0, x2 = 0, xs = rng_normal();
		gf_estimate e;

		CHECK(b && n < 4096);
		for (long t = -160; t < n; t++) {
			double x = phi1 * x1 + phi2 * x2 + rng_normal();
			x2 = x1;
			x1 = x;
			xs = ps * xs + sqrt(1 - ps * ps) * rng_normal();
			if (t >= 0)
				gf_blocks_add(b, (double[]){ 1, x + amp * xs, xs + rng_normal() });
		}
		CHECK(gf_blocks_estimate_slow(b, b->total, ratio, NULL, &slow, &e) == 0);
		if (e.status == GF_ERR_OK) {
			ok++;
			sr += e.err / exact;
		}
		gf_blocks_free(b);
	}
	*ret_short = 1 - (double)ok / R;
	printf("oscillating + slow ts=%g amp=%g n=%ld: %d/%d trusted, reported/exact %.3f\n",
	       ts, amp, n, ok, R, ok ? sr / ok : NAN);
	return ok ? sr / ok : NAN;
}

/* (10) The AR branch with slow variables (docs/errors.md, "Negative lobes"):
 * does the slow part added beyond the Gamma window double count what the AR
 * spectrum already holds?  An oscillation (period 8, decay 8 blocks: the
 * window closes in its negative lobe at W = 3-5 and the AR branch is taken,
 * BIC order 2-3, in 199 of 200 realisations when instrumented) plus a slow
 * AR(1) of correlation time ts holding `share` of the error variance.
 * Measured (2000 blocks, 100-670 slow times): reported/exact 0.85-0.98
 * (ts 5), 0.71-0.88 (ts 20), never above 1: the order-2 model does not
 * hold the slow part (its S(0) is the oscillation's alone), so what is added
 * is not counted twice.  What is lost (up to 30 % at ts 20) is the slow
 * variable's own noise: seen through unit noise per block, its regression
 * weight is halved (errors in variables), and with it the tail it adds; in a
 * run the blocks average that noise down (test (8): 0.93-1.01).  Asserted:
 * no double count (< 1.15) and no collapse (> 0.6). */
static void test_osc_slow(void)
{
	enum { R = 200 };
	double sh, q;

	rng_state = 31;
	for (int i = 0; i < 2; i++) {
		double ts = i ? 20 : 5;
		for (int j = 0; j < 2; j++) {
			double share = j ? 0.85 : 0.5, s0 = 3.55;   /* the oscillation's S(0) */
			q = osc_slow(R, 2000, ts, sqrt(share / (1 - share) * s0 / (2 * ts)), &sh);
			CHECK(sh < 0.05 && q < 1.15 && q > 0.6);
		}
	}
}

/* (11) An average that is exactly constant (a crystalline fraction of 0 in a
 * dilute run) has error 0 with or without slow variables: the slow part's
 * rescaling by (c + extra) / c must not turn its zero spread into 0/0. */
static void test_constant_slow(void)
{
	void *ctx[1] = { NULL };
	gf_slow slow = { 1, slow_var, ctx };
	gf_blocks *b = gf_blocks_new(3, 512);
	gf_estimate e, ep;

	CHECK(b);
	rng_state = 5;
	for (long t = 0; t < 40000; t++)
		gf_blocks_add(b, (double[]){ 1, 0, rng_normal() });
	CHECK(gf_blocks_estimate(b, b->total, ratio, NULL, &ep) == 0);
	CHECK(gf_blocks_estimate_slow(b, b->total, ratio, NULL, &slow, &e) == 0);
	printf("constant series: plain %s %g, with a slow variable %s %g\n",
	       gf_err_reason(ep.status), ep.err, gf_err_reason(e.status), e.err);
	CHECK(ep.status == GF_ERR_OK && ep.err == 0);
	CHECK(e.status == GF_ERR_OK && e.err == 0);
	gf_blocks_free(b);
}

int main(void)
{
	test_merge();
	test_ar1_error();
	test_coverage();
	test_ratio();
	test_drift();
	test_upto();
	test_errors();
	test_synthetic();
	test_slow_variables();
	test_oscillating();
	test_osc_slow();
	test_constant_slow();
	printf("test-stats: all checks passed\n");
	return 0;
}
