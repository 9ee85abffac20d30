/* angles.c - the collision angles: C(theta) and theta_av.
 *
 * theta is the direction of the contact vector k (from disk 2 to disk 1)
 * folded into [0, pi); C(theta) is its histogram (angle_bins bins, in
 * HIST_BLOCKS super-blocks, with batch-means errors per bin: hist.h) and theta_av the mean of theta - pi
 * over the collisions with theta in [pi/2, pi), in degrees (the paper's
 * Fig. 7: the preferred direction of collisions under shear).
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "observe.h"
#include "../core/hist.h"
#include "../core/vec4.h"

typedef struct angles {
	int nb;               /* angle_bins (0: not measured) */
	uint64_t *hist;       /* counts since the run began */
	uint64_t *prev;       /* hist at the last block close */
	double *buf;          /* nb + 1 scratch */
	double theta_up;      /* since the last block close: sum of theta - pi, theta in [pi/2, pi) */
	uint64_t n_up;        /* number of those */
	gf_blocks *blk;       /* per block: counts per bin, then their total */
	/* bin_fast: the sines sb[b] of the boundaries b pi / nb below pi / 2
	 * (b = 1 .. nh; sb[0] = -1, sb[nh + 1] = 2 stop the search), guess[q],
	 * the number of them <= q / ng, and for each bin b = 0 .. nh its safe
	 * interval (zone[b].lo, zone[b].hi): s - sb[b] > 1e-9 exactly where
	 * s > lo and sb[b + 1] - s > 1e-9 exactly where s < hi (both
	 * differences are monotone in s), with zone[b].next = sb[b + 1] */
	double *sb;
	struct angle_zone { double lo, hi, next, pad; } *zone;
	int32_t *guess;
	int nh, ng;
	int one_step;         /* a guess is at most one bin below (bin_zone1) */
	double ngd, nbd;      /* ng, nb */
} angles;


static int angles_init(void *self, const obs_run *c, int var0, char *err, size_t errlen)
{
	(void)var0;
	angles *o = self;
	if (!(c->scene->observables & GF_OBS_COLLISION_ANGLES))
		return 0;
	int nb = o->nb = c->scene->angle_bins;
	o->nbd = nb;
	o->hist = calloc((size_t)nb, sizeof(*o->hist));
	o->prev = calloc((size_t)nb, sizeof(*o->prev));
	o->buf = calloc((size_t)nb + 1, sizeof(*o->buf));
	o->blk = gf_blocks_new(nb + 1, HIST_BLOCKS);   /* super-blocks: O(bins) */
	if (!o->hist || !o->prev || !o->buf || !o->blk) {
		snprintf(err, errlen, "out of memory for %d collision-angle bins", nb);
		return -ENOMEM;
	}
	o->nh = (nb - 1) / 2;   /* b pi / nb < pi / 2 */
	o->sb = malloc(sizeof(double) * ((size_t)o->nh + 2));
	if (!o->sb) {
		snprintf(err, errlen, "out of memory for %d collision-angle bins", nb);
		return -ENOMEM;
	}
	o->sb[0] = -1.0;
	for (int b = 1; b <= o->nh; b++)
		o->sb[b] = sin(b * M_PI / nb);
	o->sb[o->nh + 1] = 2.0;
	/* the guess table: 2 nb cells, or, where that is at most GUESS_MAX
	 * cells, finer than the closest two boundaries (near pi / 2), so that
	 * a guess is at most one bin below (checked below): bin_zone1 then
	 * settles it without a loop (its exit was a mispredicted branch for a
	 * quarter of the collisions).  The cells never change a bin, only
	 * where the search starts. */
	enum { GUESS_MAX = 4096 };
	double gap = 1.0;
	for (int b = 0; b < o->nh; b++)
		if (o->sb[b + 1] - (b ? o->sb[b] : 0.0) < gap)
			gap = o->sb[b + 1] - (b ? o->sb[b] : 0.0);
	double fine = ceil(1.25 / gap);
	o->ng = fine <= GUESS_MAX && fine > 2.0 * nb ? (int)fine : 2 * nb;
	o->guess = malloc(sizeof(int32_t) * ((size_t)o->ng + 1));
	o->zone = malloc(sizeof(*o->zone) * ((size_t)o->nh + 1));
	if (!o->guess || !o->zone) {
		snprintf(err, errlen, "out of memory for %d collision-angle bins", nb);
		return -ENOMEM;
	}
	o->ngd = o->ng;
	for (int q = 0, b = 0; q <= o->ng; q++) {
		while (b < o->nh && o->sb[b + 1] <= (double)q / o->ng)
			b++;
		o->guess[q] = b;
	}
	/* a sine in [q / ng, (q + 1) / ng) is in bin guess[q] ... guess[q + 1]
	 * (or, an ulp below q / ng if s ng rounds up to q, in guess[q] - 1:
	 * then within an ulp of a boundary, -1 either way) */
	o->one_step = 1;
	for (int q = 0; q < o->ng; q++)
		if (o->guess[q + 1] - o->guess[q] > 1)
			o->one_step = 0;
	for (int b = 0; b <= o->nh; b++) {
		/* lo: the largest double with lo - sb[b] <= 1e-9; hi: the smallest
		 * with sb[b + 1] - hi <= 1e-9 (found from a guess, an ulp at a time) */
		double a = o->sb[b], z = o->sb[b + 1], lo = a + 1e-9, hi = z - 1e-9;
		while (lo - a > 1e-9)
			lo = nextafter(lo, -INFINITY);
		while (nextafter(lo, INFINITY) - a <= 1e-9)
			lo = nextafter(lo, INFINITY);
		while (z - hi > 1e-9)
			hi = nextafter(hi, INFINITY);
		while (z - nextafter(hi, -INFINITY) <= 1e-9)
			hi = nextafter(hi, -INFINITY);
		o->zone[b] = (struct angle_zone){ lo, hi, z, 0 };
	}
	return 0;
}

static void angles_done(void *self)
{
	angles *o = self;
	free(o->hist);
	free(o->prev);
	free(o->buf);
	free(o->sb);
	free(o->guess);
	free(o->zone);
	gf_blocks_free(o->blk);
}

/* The direction of (kx, ky) folded into [0, pi), by atan2, and its bin. */
static inline double theta_of(double kx, double ky)
{
	double th = atan2(ky, kx);
	if (th < 0.0) th += M_PI;
	if (th >= M_PI) th -= M_PI;
	return th;
}

static inline int bin_of_theta(const angles *o, double th)
{
	int b = (int)(th / M_PI * o->nbd);
	return b >= o->nb ? o->nb - 1 : b;
}

/* The bin of an angle in (0, pi/2) from its sine s: a table lookup
 * guesses it, the sines of the boundaries settle it.  For a contact
 * direction with |kx|, |ky| > 1e-3 the exact angle of (|kx|, |ky|) is
 * within 3e-13 of asin s (|k| = 1 to an ulp), so where s is more than 1e-9
 * from every boundary's sine the angle is more than 1e-9 from the
 * boundary, while atan2, the folding by + pi and theta / pi * nb err by a
 * few 1e-16: the bin atan2 gives (mirrored, b -> nb - 1 - b, in the other
 * half).  -1 near a boundary (the caller uses atan2). */
static inline int bin_zone(const int32_t *guess, const struct angle_zone *zone, double ngd, double s)
{
	/* the bin b with sb[b] <= s < sb[b + 1] from the guess up, -1 if
	 * s - sb[b] <= 1e-9 or sb[b + 1] - s <= 1e-9: by the safe intervals,
	 * two comparisons where s is inside one */
	int b = guess[(int)(s * ngd)];
	for (;;) {
		const struct angle_zone *z = &zone[b];
		if (s < z->hi)
			return s > z->lo ? b : -1;
		if (s < z->next)
			return -1;
		b++;
	}
}

/* bin_zone where a guess is at most one bin below (o->one_step): the same
 * comparisons (s >= next: the loop's step; then the safe interval) without
 * a loop or a branch. */
static inline int bin_zone1(const int32_t *guess, const struct angle_zone *zone, double ngd, double s)
{
	int b = guess[(int)(s * ngd)];
	b += s >= zone[b].next;
	const struct angle_zone *z = &zone[b];
	return (s > z->lo) & (s < z->hi) ? b : -1;
}

static inline int bin_half(const angles *o, double s)
{
	return o->one_step ? bin_zone1(o->guess, o->zone, o->ngd, s) : bin_zone(o->guess, o->zone, o->ngd, s);
}

/* The bin of the folded angle without atan2, where that is sure to be the
 * bin atan2 gives (both components above 1e-3 and the angle off the
 * boundaries, bin_half); -1 otherwise. */
static inline int bin_fast(const angles *o, double kx, double ky)
{
	double ax = fabs(kx), ay = fabs(ky);
	if (!(ax > 1e-3 && ay > 1e-3))
		return -1;
	int b = bin_half(o, ay);
	return b < 0 || kx * ky > 0 ? b : o->nb - 1 - b;
}

int angles_bin_fast(const void *self, double kx, double ky) { return bin_fast(self, kx, ky); }

/* atan(k / 16), then pi/2 - atan(k / 16), k = 0 ... 16 */
static const double atan_hi[34] = {
	0x0.0p+0, 0x1.ff55bb72cfdeap-5, 0x1.fd5ba9aac2f6ep-4, 0x1.7b97b4bce5b02p-3,
	0x1.f5b75f92c80ddp-3, 0x1.362773707ebccp-2, 0x1.6f61941e4def1p-2, 0x1.a64eec3cc23fdp-2,
	0x1.dac670561bb4fp-2, 0x1.0657e94db30d0p-1, 0x1.1e00babdefeb4p-1, 0x1.345f01cce37bbp-1,
	0x1.4978fa3269ee1p-1, 0x1.5d58987169b18p-1, 0x1.700a7c5784634p-1, 0x1.819d0b7158a4dp-1,
	0x1.921fb54442d18p-1, 0x1.921fb54442d18p+0, 0x1.82250768ac529p+0, 0x1.7249faa996a21p+0,
	0x1.62acbeaca61b8p+0, 0x1.5368c951e9cfdp+0, 0x1.4495d86823225p+0, 0x1.3647503caf55cp+0,
	0x1.288bfa3512419p+0, 0x1.1b6e192ebbe44p+0, 0x1.0ef3c09d694b0p+0, 0x1.031f57e54adbep+0,
	0x1.efe068bba2275p-1, 0x1.dac670561bb4fp-1, 0x1.c6e6d2171bf18p-1, 0x1.b434ee31013fdp-1,
	0x1.a2a25f172cfe4p-1, 0x1.921fb54442d18p-1,
};
static const double atan_lo[34] = {
	0x0.0p+0, -0x1.c934d86d23f1dp-60, -0x1.cd37686760c17p-59, 0x1.347b0b4f881cap-58,
	0x1.8ab6e3cf7afbdp-57, -0x1.963a544b672d8p-57, -0x1.c63aae6f6e918p-56, -0x1.24dec1b50b7ffp-56,
	0x1.a2b7f222f65e2p-56, -0x1.d5b495f6349e6p-56, -0x1.928df287a668fp-58, 0x1.1021137c71102p-55,
	0x1.2419a87f2a458p-56, 0x1.0028e4bc5e7cap-57, -0x1.8c34d25aadef6p-56, -0x1.bf76229d3b917p-56,
	0x1.1a62633145c07p-55, 0x1.1a62633145c07p-54, -0x1.e78c96d05afcbp-58, 0x1.a8cc1e7480c68p-54,
	0x1.c6ac9f134fa91p-60, -0x1.96f47948a99f1p-54, 0x1.4d29adbab2a62p-54, 0x1.17e21d9a42c9ap-55,
	0x1.8e684e7a2281bp-56, 0x1.b1b466a88828ep-54, 0x1.8fcf88aed2e80p-54, 0x1.338b4259c0270p-54,
	0x1.24a3b2e61a70bp-55, 0x1.a2b7f222f65e2p-55, 0x1.f4ba8d3373e1bp-55, -0x1.0520d0701d877p-55,
	-0x1.d700509dad6cep-56, 0x1.1a62633145c07p-55,
};

/* atan2(a, b) for a, b > 0 (the angle in (0, pi/2) of the folded contact
 * direction's mirror), within 1 ulp (0.87 measured; tests/core/test-observe).  With
 * x = min / max <= 1 and c = k / 16 the nearest sixteenth (0 for x below
 * 3/32, so that t's rounding stays small beside the result),
 *   atan x = atan c + atan t,   t = (x - c) / (1 + x c) = (min - c max) / (max + c min),
 * |t| <= 3/32, and atan t = t - t^3/3 + t^5/5 - ... to t^19 / 19 (the first
 * term left off, t^21 / 21, is below 2^-64 t); pi/2 less it for a > b.
 * atan(k / 16) and pi/2 - atan(k / 16) are tabled as the nearest double
 * and the nearest double to the rest (computed to 200 bits with mpmath),
 * so the sum is rounded once in the end.  About 50
 * instructions where glibc's atan2 takes ~140 (and most collisions under
 * shear are in this half: docs/benchmarks-engine.md section 4); theta_av's
 * sum moves by its round-off (atan2's theta, folded by + pi and less pi,
 * rounded twice more). */
static inline double atan_pos(double a, double b)
{
	int flip = a > b;
	double mn = flip ? b : a, mx = flip ? a : b;
	int k = (int)(mn / mx * 16.0 + 0.5);
	/* 1: 0 (see above); out of [0, 16] only for NaN or inf / inf, never
	 * passed (the caller's components are above 1e-3 in a unit vector):
	 * 0 keeps the table read in bounds, the result NaN */
	k = k == 1 || (unsigned)k > 16 ? 0 : k;
	double c = k * 0.0625;
	/* t = th + tl to about 2^-53 |t| (the denominator's rounding): the
	 * numerator min - c max is d - pe exactly (pe the product's rounding
	 * error; d exact by Sterbenz, min / (c max) in [3/4, 5/4] for k >= 2,
	 * and min itself for k = 0), the quotient's remainder by a fused
	 * multiply-add */
	double p = c * mx, pe = fma(c, mx, -p), d = mn - p, den = fma(c, mn, mx);
	double th = d / den, tl = (fma(-th, den, d) - pe) / den, z = th * th, z2 = z * z;
	/* -t^2/3 + t^4/5 - ... - t^18/19 in z = t^2, by pairs (shorter chains) */
	double q = z * ((-1.0 / 3 + z * (1.0 / 5)) +
			z2 * ((-1.0 / 7 + z * (1.0 / 9)) +
			      z2 * ((-1.0 / 11 + z * (1.0 / 13)) +
				    z2 * ((-1.0 / 15 + z * (1.0 / 17)) + z2 * (-1.0 / 19)))));
	double sg = flip ? -1.0 : 1.0;
	k += 17 * flip;
	return atan_hi[k] + (sg * th + (atan_lo[k] + sg * (tl + th * q)));
}

double angles_atan_pos(double a, double b) { return atan_pos(a, b); }

/* atan_pos on four lanes, bit for bit (the same operations in the same
 * order on each lane; tests/core/test-observe checks it): a third of the
 * instructions per angle of the scalar code. */
static inline v4d atan_pos4(v4d a, v4d b)
{
	v4l flip = a > b;
	v4d mn = sel4(flip, b, a), mx = sel4(flip, a, b);
	v4i k = __builtin_convertvector(mn / mx * 16.0 + 0.5, v4i);
	k &= ~((k == 1) | (k < 0) | (k > 16));
	v4d c = __builtin_convertvector(k, v4d) * 0.0625;
	v4d p = c * mx, pe = fma4(c, mx, -p), d = mn - p, den = fma4(c, mn, mx);
	v4d th = d / den, tl = (fma4(-th, den, d) - pe) / den, z = th * th, z2 = z * z;
	v4d q = z * ((-1.0 / 3 + z * (1.0 / 5)) +
		     z2 * ((-1.0 / 7 + z * (1.0 / 9)) +
			   z2 * ((-1.0 / 11 + z * (1.0 / 13)) +
				 z2 * ((-1.0 / 15 + z * (1.0 / 17)) + z2 * (-1.0 / 19)))));
	v4d one = { 1.0, 1.0, 1.0, 1.0 };
	v4d sg = sel4(flip, -one, one);
	v4i kk = k + (17 & __builtin_convertvector(flip, v4i));
	v4d h = { atan_hi[kk[0]], atan_hi[kk[1]], atan_hi[kk[2]], atan_hi[kk[3]] };
	v4d lo = { atan_lo[kk[0]], atan_lo[kk[1]], atan_lo[kk[2]], atan_lo[kk[3]] };
	return h + (sg * th + (lo + sg * (tl + th * q)));
}

void angles_atan_pos4(const double a[4], const double b[4], double ret[4])
{
	v4d av, bv;
	memcpy(&av, a, sizeof(av));
	memcpy(&bv, b, sizeof(bv));
	v4d r = atan_pos4(av, bv);
	memcpy(ret, &r, sizeof(r));
}

/* A batch of collisions: the bins one by one (integer counts: any order),
 * theta_av's terms in collision order.  The terms of the half with k_x k_y
 * < 0 (72 % of the collisions under shear) are queued, their atan_pos
 * taken four at a time, also where atan2 decides the bin (near a bin
 * boundary); a term atan2 decides (a component within 1e-3 of 0, or NaN)
 * is queued as its value, negated: theta_up - (-x) is theta_up + x
 * exactly, so the sum is bitwise the one batches of one collision give. */
static void angles_collisions(void *self, const gf_collision *ev, int n)
{
	enum { Q = GF_ENGINE_BATCH };
	angles *o = self;
	double qa[Q + 3], qb[Q + 3], qt[Q + 3], sv[Q];
	int si[Q];
	/* the tables in locals: the counts' stores cannot move them */
	const int32_t *guess = o->guess;
	const struct angle_zone *zone = o->zone;
	const double ngd = o->ngd;
	const int one = o->one_step;
	uint64_t *restrict hist = o->hist;
	const int nb1 = o->nb - 1;
	for (int q0 = 0; q0 < n; q0 += Q) {
		int q1 = n - q0 < Q ? n : q0 + Q, m = 0, ns = 0;
		for (int q = q0; q < q1; q++) {
			double kx = ev[q].kx, ky = ev[q].ky, ax = fabs(kx), ay = fabs(ky);
			if (ax > 1e-3 && ay > 1e-3) {
				int b = one ? bin_zone1(guess, zone, ngd, ay) : bin_zone(guess, zone, ngd, ay);
				int neg = kx * ky < 0;
				if (b >= 0) {
					/* the half (a coin toss, 72 : 28 under shear) by
					 * arithmetic: theta in (pi/2, pi) mirrors the bin
					 * and queues theta - pi = -atan2(|ky|, |kx|) */
					hist[b + ((nb1 - 2 * b) & -neg)]++;   /* neg ? nb1 - b : b (GCC branched) */
					qa[m] = ay;
					qb[m] = ax;
					m += neg;
					continue;
				}
				if (neg) {
					hist[bin_of_theta(o, theta_of(kx, ky))]++;
					qa[m] = ay;
					qb[m] = ax;
					m++;
					continue;
				}
			}
			/* near a bin boundary, a component within 1e-3 of 0, or NaN: atan2 decides */
			double th = theta_of(kx, ky);
			hist[bin_of_theta(o, th)]++;
			if (th >= 0.5 * M_PI) {
				qa[m] = qb[m] = 1.0;   /* a placeholder lane */
				sv[ns] = -(th - M_PI);
				si[ns++] = m++;
			}
		}
		for (int l = m; l < m + 3; l++)
			qa[l] = qb[l] = 1.0;
		for (int l = 0; l < m; l += 4) {
			v4d av, bv;
			memcpy(&av, qa + l, sizeof(av));
			memcpy(&bv, qb + l, sizeof(bv));
			v4d r = atan_pos4(av, bv);
			memcpy(qt + l, &r, sizeof(r));
		}
		for (int k = 0; k < ns; k++)
			qt[si[k]] = sv[k];
		double up = o->theta_up;
		for (int l = 0; l < m; l++)
			up -= qt[l];
		o->theta_up = up;
		o->n_up += (uint64_t)m;
	}
}

static void angles_start(void *self, const obs_run *c)
{
	(void)c;
	angles *o = self;
	o->theta_up = 0;
	o->n_up = 0;
	if (o->prev)
		memcpy(o->prev, o->hist, sizeof(*o->prev) * (size_t)o->nb);
}

static void angles_block(void *self, const obs_run *c, double *x)
{
	(void)c;
	angles *o = self;
	x[V_TH] = o->theta_up;
	x[V_NUP] = (double)o->n_up;
	o->theta_up = 0;
	o->n_up = 0;
	if (!o->blk)
		return;
	double tot = 0;
	for (int b = 0; b < o->nb; b++) {
		o->buf[b] = (double)(o->hist[b] - o->prev[b]);
		tot += o->buf[b];
		o->prev[b] = o->hist[b];
	}
	o->buf[o->nb] = tot;
	gf_blocks_add(o->blk, o->buf);
}

static void angles_state(void *self, gf_state *st, int active)
{
	angles *o = self;
	/* format 3's names: the engine held the histogram and the sums then */
	if (active)
		STATE_ARRAY(st, "engine", "angle_hist", GF_FT_U64, o->hist, o->nb, "",
			    "collision angles folded into [0, pi), counts since the start");
	STATE_SCALAR(st, "engine/accum", "theta_up", GF_FT_F64, &o->theta_up, "rad", "sum of theta - pi, theta in [pi/2, pi)");
	STATE_SCALAR(st, "engine/accum", "n_up", GF_FT_U64, &o->n_up, "", "number of those");
	if (active) {
		STATE_ARRAY(st, "run", "ang_prev", GF_FT_U64, o->prev, o->nb, "",
			    "angle histogram at the last block close");
		obs_state_blocks(st, "blocks/angles", o->blk, "per stored block: angle counts per bin, then their total");
	}
}

gf_blocks *obs_angles_blocks(void *self) { return ((angles *)self)->blk; }

static double angles_value(const void *self, const obs_run *c, int avg, const double *s)
{
	(void)self;
	(void)c;
	(void)avg;
	return s[V_TH] / s[V_NUP] * 180.0 / M_PI;
}

static const int angles_avgs[] = { GF_AVG_THETA_AV, -1 };

const obs_def obs_angles = {
	.name = "collision_angles", .bit = GF_OBS_COLLISION_ANGLES, .on = GF_OBS_COLLISION_ANGLES,
	.size = sizeof(angles),
	.init = angles_init, .done = angles_done, .collisions = angles_collisions,
	.start = angles_start, .block = angles_block, .state = angles_state,
	.avgs = angles_avgs, .value = angles_value,
};
