/* stats.c - block sums of correlated series; errors by the Gamma method (an AR spectrum where it anticorrelates) on jackknife pseudo-values. */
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

/* Jackknife pseudo-values of f over nb blocks: y[k] = nb f(all) -
 * (nb - 1) f(all but block k), the block's linearised contribution to f
 * (their mean is the bias-corrected f, their scatter that of f's
 * influence function).  tot and tmp are nvar scratch.  Returns f(all), or
 * NAN (y untouched beyond the first non-finite value) if f is not finite
 * on some leave-one-out sum. */
static double pseudo_values(const double *s, int nb, size_t nvar, gf_stat_fn f, void *ctx,
			    double *tot, double *tmp, double *y)
{
	double fall;

	sum_blocks(s, nb, nvar, tot);
	fall = f(tot, ctx);
	if (!isfinite(fall))
		return NAN;
	for (int k = 0; k < nb; k++) {
		for (size_t v = 0; v < nvar; v++)
			tmp[v] = tot[v] - s[(size_t)k * nvar + v];
		double fk = f(tmp, ctx);
		if (!isfinite(fk))
			return NAN;
		y[k] = nb * fall - (nb - 1.0) * fk;
	}
	return fall;
}

/* Mean of the nb values y (summed in order: every estimator below removes
 * the same mean). */
static double mean_of(const double *y, int nb)
{
	double m = 0;

	for (int k = 0; k < nb; k++)
		m += y[k];
	return m / nb;
}

/* Autocovariance of y (mean ybar) at lag t, normalised by the nb - t pairs. */
static double autocov(const double *y, int nb, double ybar, int t)
{
	double c = 0;

	for (int k = 0; k + t < nb; k++)
		c += (y[k] - ybar) * (y[k + t] - ybar);
	return c / (nb - t);
}

/* Error of the mean of the series y of nb (correlated) values by the Gamma
 * method (U. Wolff, Comput. Phys. Commun. 156, 143 (2004); the windowing
 * idea is Madras & Sokal, J. Stat. Phys. 50, 109 (1988)): the variance of
 * the mean is C(W) / nb with C(W) = Gamma(0) + 2 sum_{t=1..W} Gamma(t), the
 * window W the first one at which exp(-W/tau_W) - tau_W / sqrt(W nb) < 0,
 * tau_W = GAMMA_S / ln((2 tau + 1) / (2 tau - 1)) from the integrated time
 * tau(W) = C(W) / (2 Gamma(0)) so far (a truncation bias exp(-W/tau) traded
 * against the statistical error of the sum, which grows like sqrt(W/nb)),
 * and C(W) multiplied by 1 + (2W + 1) / nb for the bias of the subtracted
 * mean.  Lags up to nb / 2 are tried; if the criterion is not met by then
 * the series is shorter than its correlation can be measured on and
 * *ret_found is 0.  Sets *ret_tau (in units of one element) and *ret_w;
 * *ret_neg is 1 if the window was closed because the running sum fell to
 * or below that of independent values (tau(W) <= 1/2: the autocorrelation
 * turned negative, which the exponential model behind the window rule does
 * not describe; estimate_range then asks ar_spectrum0). */
#define GAMMA_S 3.0
/* Relative scatter below which a series is constant up to rounding. */
#define ROUNDOFF 1e-12
static double gamma_method(const double *y, int nb, double *ret_tau, int *ret_w, int *ret_found,
			   int *ret_neg)
{
	double ybar = mean_of(y, nb), g0, cw, tau = 0.5;
	int w, wmax = nb / 2;

	*ret_neg = 0;

	g0 = autocov(y, nb, ybar, 0);
	*ret_found = 1;
	if (!isfinite(g0)) {
		/* values so large (near DBL_MAX) that their spread overflows: no
		 * error can be computed, and inf is no error (estimate_range
		 * reports GF_ERR_NOT_FINITE) */
		*ret_found = 0;
		*ret_tau = NAN;
		*ret_w = 0;
		return NAN;
	}
	if (!(sqrt(g0) > ROUNDOFF * fabs(ybar))) {   /* (ybar^2 could overflow) */
		/* constant up to rounding (e.g. T of elastic disks without shear):
		 * the error is the rounding scale, so that rounding drift is no drift */
		*ret_tau = 0.5;
		*ret_w = 0;
		return fmax(sqrt(g0 / nb), ROUNDOFF * fabs(ybar));
	}
	cw = g0;
	for (w = 1; w <= wmax; w++) {
		cw += 2 * autocov(y, nb, ybar, w);
		tau = cw / (2 * g0);
		if (tau <= 0.5) {
			*ret_neg = 1;   /* the sum so far is anticorrelated: not an exponential decay */
			break;
		}
		double tw = GAMMA_S / log((2 * tau + 1) / (2 * tau - 1));
		if (exp(-w / tw) - tw / sqrt((double)w * nb) < 0)
			break;
	}
	if (w > wmax) {
		w = wmax;
		*ret_found = 0;
	}
	cw *= 1 + (2.0 * w + 1) / nb;
	if (!(cw > 0)) {
		/* anticorrelation noise swamped the sum: no usable estimate */
		*ret_found = 0;
		cw = g0;
	}
	*ret_tau = cw / (2 * g0);
	*ret_w = w;
	return sqrt(cw / nb);
}

/* Gamma(0) + 2 sum_{t=1..w} Gamma(t) of the series y (mean removed). */
static double cov_sum(const double *y, int nb, int w)
{
	double ybar = mean_of(y, nb), c;

	c = autocov(y, nb, ybar, 0);
	for (int t = 1; t <= w && t < nb; t++)
		c += 2 * autocov(y, nb, ybar, t);
	return c;
}

/* Variance of the mean of y times nb (the spectral density at zero frequency,
 * in units of y^2) from an autoregressive model, for series whose
 * autocorrelation oscillates or has a negative lobe (docs/errors.md, "Negative
 * lobes"): AR(p) fitted by Yule-Walker (Levinson-Durbin on the biased
 * autocovariances, so the fit is stationary), p <= min(nb/8, AR_PMAX) chosen
 * by the Bayesian (Schwarz) criterion nb ln s2_p + p ln nb (with Akaike's,
 * noise picks p >= 2 in ~4 % of independent series, with this in < 1 %), and
 * S(0) = s2_p / (1 - sum phi)^2, times 1 + (2p + 1) / nb for the subtracted
 * mean as in the Gamma method.  *ret_p: the order; *ret_g0: Gamma(0);
 * *ret_mem: the model's memory 1/2 + sum_{t=1..nb/2} |rho(t)| (its implied
 * autocorrelation: the sample one up to lag p, which a Yule-Walker fit
 * reproduces, then the AR recursion), the time the trust rule counts
 * instead of tau, which an oscillating or anticorrelated series makes
 * small however long its memory. */
#define AR_PMAX 32
static double ar_spectrum0(const double *y, int nb, int *ret_p, double *ret_g0, double *ret_mem)
{
	double g[AR_PMAX + 1] = { 0 }, phi[AR_PMAX], tmp[AR_PMAX], best[AR_PMAX], ring[AR_PMAX];
	double ybar = mean_of(y, nb), s2, s2best, bicbest, sp = 1, mem = 0.5;
	int pmax = nb / 8 < AR_PMAX ? nb / 8 : AR_PMAX, pbest = 0;

	for (int t = 0; t <= pmax; t++)
		g[t] = autocov(y, nb, ybar, t) * (nb - t) / nb;
	*ret_g0 = g[0];
	s2 = s2best = g[0];
	bicbest = nb * log(s2);
	for (int p = 1; p <= pmax; p++) {
		double k = g[p];
		for (int j = 0; j < p - 1; j++)
			k -= phi[j] * g[p - 1 - j];
		k /= s2;
		if (!(fabs(k) < 1))
			break;
		for (int j = 0; j < p - 1; j++)
			tmp[j] = phi[j] - k * phi[p - 2 - j];
		memcpy(phi, tmp, (size_t)(p - 1) * sizeof(double));
		phi[p - 1] = k;
		s2 *= 1 - k * k;
		if (!(s2 > 0))
			break;
		double bic = nb * log(s2) + p * log((double)nb);
		if (bic < bicbest) {
			bicbest = bic;
			s2best = s2;
			pbest = p;
			memcpy(best, phi, (size_t)p * sizeof(double));
		}
	}
	for (int j = 0; j < pbest; j++)
		sp -= best[j];
	/* implied autocorrelation: rho(t) = g[t]/g[0] for t <= p, then
	 * rho(t) = sum_j phi_j rho(t - j), the last p values in a ring */
	for (int t = 1; t <= nb / 2; t++) {
		double r;
		if (t <= pbest) {
			r = g[t] / g[0];
		} else {
			r = 0;
			for (int j = 0; j < pbest; j++)
				r += best[j] * ring[(t - 1 - j) % pbest];
		}
		if (pbest > 0)
			ring[t % pbest] = r;
		mem += fabs(r);
	}
	*ret_p = pbest;
	*ret_mem = mem;
	return s2best / (sp * sp) * (1 + (2.0 * pbest + 1) / nb);
}

/* The slow part of the error of f (docs/errors.md, "Slow variables"): y, the
 * pseudo-values of f, regressed on the pseudo-values x_j of the slow
 * variables (least squares, centred), z = sum_j beta_j (x_j - mean); z
 * carries y's slow part, so its autocovariances beyond y's window w, summed
 * up to z's own window, are what y's window left out.  Returns that sum
 * (>= 0; 0 if nothing is to add) in units of y^2, to be added to y's
 * Gamma(0) + 2 sum Gamma(t); *ret_found is 0 if z's window was not found.
 * x holds n x nb values, z nb scratch. */
#define SLOW_MAX 4
static double slow_part(const double *y, const double *x, int n, int nb, int w, double *z,
			int *ret_found)
{
	double a[SLOW_MAX][SLOW_MAX + 1], xbar[SLOW_MAX], ybar = mean_of(y, nb), tz;
	int wz;

	*ret_found = 1;
	for (int i = 0; i < n; i++)
		xbar[i] = mean_of(x + (size_t)i * nb, nb);
	for (int i = 0; i < n; i++) {
		for (int j = 0; j <= n; j++) {
			double c = 0;
			for (int k = 0; k < nb; k++)
				c += (x[(size_t)i * nb + k] - xbar[i]) *
					(j < n ? x[(size_t)j * nb + k] - xbar[j] : y[k] - ybar);
			a[i][j] = c;
		}
	}
	/* Gaussian elimination with partial pivoting; a degenerate variable
	 * (constant, or a combination of the others) gets beta 0 */
	int piv[SLOW_MAX];
	double beta[SLOW_MAX] = { 0 };
	for (int i = 0; i < n; i++)
		piv[i] = -1;
	for (int c = 0, r = 0; c < n && r < n; c++) {
		int best = r;
		for (int i = r + 1; i < n; i++)
			if (fabs(a[i][c]) > fabs(a[best][c]))
				best = i;
		if (!(fabs(a[best][c]) > 1e-12 * (fabs(a[c][c]) + 1e-300)))
			continue;
		for (int j = 0; j <= n; j++) {
			double t = a[r][j]; a[r][j] = a[best][j]; a[best][j] = t;
		}
		for (int i = 0; i < n; i++) {
			if (i == r)
				continue;
			double q = a[i][c] / a[r][c];
			for (int j = 0; j <= n; j++)
				a[i][j] -= q * a[r][j];
		}
		piv[r++] = c;
	}
	for (int r = 0; r < n; r++)
		if (piv[r] >= 0)
			beta[piv[r]] = a[r][n] / a[r][piv[r]];
	for (int k = 0; k < nb; k++) {
		z[k] = 0;
		for (int i = 0; i < n; i++)
			z[k] += beta[i] * (x[(size_t)i * nb + k] - xbar[i]);
	}
	int negz;
	gamma_method(z, nb, &tz, &wz, ret_found, &negz);
	if (wz <= w)
		return 0;
	double extra = (cov_sum(z, nb, wz) - cov_sum(z, nb, w)) * (1 + (2.0 * wz + 1) / nb);
	return extra > 0 ? extra : 0;
}

/* Estimate f and its error over stored blocks [k0, k1): mean from the sum
 * of all of them, error from the Gamma method on their jackknife
 * pseudo-values; trusted when there are GF_MIN_BLOCKS blocks or more, the
 * window was found and the run holds GF_MIN_NEFF independent samples.
 * Works on a copy, so the stored blocks are only read, and only in range. */
static int estimate_range(const gf_blocks *b, int k0, int k1, gf_stat_fn f, void *ctx,
			  const gf_slow *slow, gf_estimate *ret)
{
	size_t nvar = (size_t)b->nvar;
	int m = k1 - k0, found, w;
	double *s, *tot, *tmp, *y, fall, err, tau;

	if (m < 1)
		return -EINVAL;
	int ns = slow && slow->n > 0 ? (slow->n < SLOW_MAX ? slow->n : SLOW_MAX) : 0;
	s = malloc(((size_t)(m + 2) * nvar + (size_t)m * (size_t)(ns + 2)) * sizeof(double));
	if (!s)
		return -ENOMEM;
	tot = s + (size_t)m * nvar;
	tmp = tot + nvar;
	y = tmp + nvar;
	memcpy(s, b->sum + (size_t)k0 * nvar, (size_t)m * nvar * sizeof(double));

	sum_blocks(s, m, nvar, tot);
	ret->mean = f(tot, ctx);
	ret->err = ret->err_raw = ret->tau = ret->n_eff = ret->tau_memory = NAN;
	ret->blocks = m;
	ret->level = 0;
	ret->window = 0;
	if (m < GF_MIN_BLOCKS) {
		ret->status = GF_ERR_FEW_BLOCKS;
	} else if (fall = pseudo_values(s, m, nvar, f, ctx, tot, tmp, y), isnan(fall)) {
		ret->status = GF_ERR_UNDEFINED;
	} else {
		int neg, p;
		double tau_trust;
		err = gamma_method(y, m, &tau, &w, &found, &neg);
		tau_trust = tau;
		if (neg && w >= 2) {
			/* a positive lobe, then the sum fell to that of independent
			 * values: an oscillating or anticorrelated series, which the
			 * AR model describes where the window rule does not; an order
			 * below 2 is no oscillation the data support (noise) */
			double g0, mem, c = ar_spectrum0(y, m, &p, &g0, &mem);
			if (p >= 2 && c > 0 && g0 > 0) {
				err = sqrt(c / m);
				tau = c / (2 * g0);
				tau_trust = fmax(mem, tau);
				found = 1;
			}
		}
		if (ns > 0 && found) {
			/* the slow variables' pseudo-values after y's, then z scratch */
			double *x = y + m, *z = x + (size_t)ns * m;
			int ok = 1, fz;
			for (int i = 0; i < ns && ok; i++)
				ok = !isnan(pseudo_values(s, m, nvar, slow->f, slow->ctx[i], tot, tmp,
							  x + (size_t)i * m));
			/* an exactly constant y (error 0) has no slow part to add:
			 * the rescaling below would be 0/0 */
			if (ok && err > 0) {
				double c = err * err * m, extra = slow_part(y, x, ns, m, w, z, &fz);
				/* tau scales with the variance it is read from */
				tau *= (c + extra) / c;
				tau_trust *= (c + extra) / c;
				err = sqrt((c + extra) / m);
				found = fz;
			}
		}
		if (!isfinite(err) || !isfinite(tau)) {
			/* an overflowing spread (gamma_method), or a slow part or
			 * AR spectrum that overflowed: unknown, with its reason */
			ret->status = GF_ERR_NOT_FINITE;
			free(s);
			return 0;
		}
		ret->err_raw = err;
		ret->tau = tau * (double)b->width;
		ret->tau_memory = tau_trust * (double)b->width;
		ret->n_eff = m / (2 * tau);
		ret->window = w;
		/* trusted only on GF_MIN_NEFF memory times: tau, or for an
		 * oscillating series the AR model's 1/2 + sum |rho| */
		/* tau is resolved only down to half a stored block: a smaller one
		 * (anticorrelated noise) counts as 1/2, else 16-19 blocks that
		 * happened to look anticorrelated were trusted, with errors 0.3-0.8
		 * of the replica scatter (docs/errors.md, "Too short to tell") */
		tau_trust = fmax(tau_trust, 0.5);
		ret->status = found && m / (2 * tau_trust) >= GF_MIN_NEFF ? GF_ERR_OK : GF_ERR_TOO_SHORT;
		if (ret->status == GF_ERR_OK)
			ret->err = err;
	}
	free(s);
	return 0;
}

const char *gf_err_reason(int status)
{
	switch (status) {
	case GF_ERR_OK: return "ok";
	case GF_ERR_TOO_SHORT: return "too short";
	case GF_ERR_FEW_BLOCKS: return "too few blocks";
	case GF_ERR_UNDEFINED: return "undefined";
	case GF_ERR_NOT_FINITE: return "not finite";
	}
	return "unknown";
}

int gf_blocks_estimate_slow(const gf_blocks *b, uint64_t upto, gf_stat_fn f, void *ctx,
			    const gf_slow *slow, gf_estimate *ret)
{
	uint64_t m = upto / b->width;

	return estimate_range(b, 0, m < (uint64_t)b->n ? (int)m : b->n, f, ctx, slow, ret);
}

int gf_blocks_estimate(const gf_blocks *b, uint64_t upto, gf_stat_fn f, void *ctx,
		       gf_estimate *ret)
{
	return gf_blocks_estimate_slow(b, upto, f, ctx, NULL, ret);
}

/* Compare f over the first and the last n/2 stored blocks (an odd middle
 * one is left out): z is their difference in combined standard errors. */
int gf_blocks_drift_slow(const gf_blocks *b, gf_stat_fn f, void *ctx, const gf_slow *slow,
			 double *ret_f1, double *ret_f2, double *ret_z)
{
	int h = b->n / 2, r;
	gf_estimate e1, e2;

	r = estimate_range(b, 0, h, f, ctx, slow, &e1);
	if (r < 0)
		return r;
	r = estimate_range(b, b->n - h, b->n, f, ctx, slow, &e2);
	if (r < 0)
		return r;
	*ret_f1 = e1.mean;
	*ret_f2 = e2.mean;
	if (e1.err == 0 && e2.err == 0)    /* two exact values: equal or not */
		*ret_z = e2.mean == e1.mean ? 0.0 : copysign(INFINITY, e2.mean - e1.mean);
	else
		*ret_z = (e2.mean - e1.mean) / sqrt(e1.err * e1.err + e2.err * e2.err);
	return 0;
}

int gf_blocks_drift(const gf_blocks *b, gf_stat_fn f, void *ctx,
		    double *ret_f1, double *ret_f2, double *ret_z)
{
	return gf_blocks_drift_slow(b, f, ctx, NULL, ret_f1, ret_f2, ret_z);
}
