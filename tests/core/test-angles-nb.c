/* test-angles-nb.c - C(theta)'s bins without atan2 (angles.c: the guess
 * table, finer where that makes a guess at most one bin below, and
 * bin_zone1 then, bin_zone's loop otherwise) for every number of bins from
 * 1 to 400 and some up to 100000 (the key's range): angles_bin_fast is
 * the bin the sines of the boundaries give (the largest b with
 * sin(b pi / nb) <= s), -1 exactly where s is within 1e-9 of a boundary's
 * sine, as the rule always was, in both half-planes; the sines tried are
 * random, a few ulp about every boundary's 1e-9 margins, and a few ulp
 * about the guess table's cell edges q / ng (both 2 nb and the finer
 * table's), where a guess is off by one.  And the batch path
 * (obs_angles.collisions) counts atan2's bins and sums theta_av's terms
 * bitwise as one collision at a time, for each nb (atan_pos where k_x k_y
 * < 0 and both components are above 1e-3, near a boundary too; atan2's
 * theta - pi otherwise).
 * (A review test: src/observe/angles.c as of session 9.) */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "../check.h"
#include "../splitmix.h"
#include "granflow/granflow.h"
#include "granflow/state.h"
#include "../../src/observe/observe.h"

static uint64_t rng = 0xa4093822299f31d0u;

static uint64_t next64(void) { return splitmix64(&rng); }

static double uniform(void) { return (double)(next64() >> 11) * 0x1p-53; }

#include "angles_new.h"

/* The rule, from the boundaries' sines sb[1..nh] alone: the bin of s in
 * (0, 1], or -1 within 1e-9 of a boundary. */
static int bin_rule(const double *sb, int nh, double s)
{
	int b = 0, top = nh;   /* the largest b in [0, nh] with sb[b] <= s (sb[0] = -1) */
	while (b < top) {
		int m = b + (top - b + 1) / 2;
		if (sb[m] <= s)
			b = m;
		else
			top = m - 1;
	}
	return s - sb[b] <= 1e-9 || sb[b + 1] - s <= 1e-9 ? -1 : b;   /* (sb[0] = -1, sb[nh + 1] = 2) */
}

static double nudge(double s, int u)
{
	for (; u != 0; u += u > 0 ? -1 : 1)
		s = nextafter(s, u > 0 ? 2.0 : -2.0);
	return s;
}

static long tried, near_edge, bad;

/* angles_bin_fast at sine s, both half-planes, against the rule. */
static void try_sine(void *self, const double *sb, int nb, int nh, double s)
{
	if (!(s > 1e-3 && s < 1.0 - 1e-6))
		return;
	double ax = sqrt(1.0 - s * s);
	if (!(ax > 1e-3))
		return;
	int b = bin_rule(sb, nh, s);
	for (int h = 0; h < 2; h++) {
		double kx = h ? -ax : ax;
		int want = b < 0 ? -1 : h ? nb - 1 - b : b;
		int got = angles_bin_fast(self, kx, s);
		tried++;
		near_edge += want < 0;
		if (got != want && bad++ < 10)
			printf("nb %d, sine %a (kx %a): bin %d, the rule gives %d\n", nb, s, kx, got, want);
	}
}

/* The batch path for nb: counts and theta_av's sum as one at a time. */
static void batch(void *self, int nb)
{
	enum { NEV = 3000 };
	gf_collision ev[NEV];
	uint64_t *want = calloc((size_t)nb, sizeof(*want));
	CHECK(want);
	uint64_t n_up = 0;
	double up = 0;
	for (int k = 0; k < NEV; k++) {
		double a = uniform() * 2.0 * M_PI - M_PI;
		if (k % 3 == 1) {   /* at a boundary, nudged by up to 8 ulp */
			int b = (int)(next64() % (uint64_t)(nb + 1));
			a = nudge(b * M_PI / nb - (next64() & 1 ? M_PI : 0.0), (int)(next64() % 17) - 8);
		}
		double kx = cos(a), ky = sin(a);
		memset(&ev[k], 0, sizeof ev[k]);
		ev[k].kx = kx;
		ev[k].ky = ky;
		want[bin_atan2(kx, ky, nb)]++;
		/* (k_x k_y < 0 with both components above 1e-3: atan_pos, near a
		 * boundary too, as the batch path did before session 9 as well) */
		if (fabs(kx) > 1e-3 && fabs(ky) > 1e-3 && kx * ky < 0) {
			up -= angles_atan_pos(fabs(ky), fabs(kx));
			n_up++;
		} else if (angles_bin_fast(self, kx, ky) < 0) {
			double th = atan2(ky, kx);
			if (th < 0.0) th += M_PI;
			if (th >= M_PI) th -= M_PI;
			if (th >= 0.5 * M_PI) {
				up += th - M_PI;
				n_up++;
			}
		}
	}
	gf_scene s;
	gf_scene_defaults(&s);
	s.angle_bins = nb;
	obs_run c = { .scene = &s, .n = 2 };
	obs_angles.start(self, &c);
	for (int k = 0, len = 1; k < NEV; k += len, len = len % 150 + 7)
		obs_angles.collisions(self, ev + k, NEV - k < len ? NEV - k : len);
	double row[V_LEGACY] = { 0 };
	obs_angles.block(self, &c, row);
	CHECKF(!memcmp(&row[V_TH], &up, sizeof(up)) && row[V_NUP] == (double)n_up,
	       "nb %d: theta_up %.17g (%g terms), one at a time %.17g (%llu)", nb, row[V_TH], row[V_NUP],
	       up, (unsigned long long)n_up);
	const gf_blocks *blk = obs_angles_blocks(self);
	const double *got = blk->n ? blk->sum : blk->pending;
	for (int b = 0; b < nb; b++)
		CHECKF(got[b] == (double)want[b], "nb %d bin %d: %g collisions, atan2 bins %llu", nb, b,
		       got[b], (unsigned long long)want[b]);
	free(want);
}

static void one_nb(int nb, int nrand)
{
	int nh = (nb - 1) / 2;
	double *sb = malloc(sizeof(double) * ((size_t)nh + 2));
	CHECK(sb);
	sb[0] = -1.0;
	for (int b = 1; b <= nh; b++)
		sb[b] = sin(b * M_PI / nb);
	sb[nh + 1] = 2.0;
	/* the finer table's size, as angles_init computes it */
	double gap = 1.0;
	for (int b = 0; b < nh; b++)
		if (sb[b + 1] - (b ? sb[b] : 0.0) < gap)
			gap = sb[b + 1] - (b ? sb[b] : 0.0);
	double fine = ceil(1.25 / gap);
	int ngs[2] = { 2 * nb, fine <= 4096 && fine > 2.0 * nb ? (int)fine : 2 * nb };
	void *self = angles_new(nb);
	for (int k = 0; k < nrand; k++)
		try_sine(self, sb, nb, nh, uniform());
	for (int b = 0; b <= nh; b++) {   /* the 1e-9 margins, +-10 ulp */
		double lo = (b ? sb[b] : 0.0) + 1e-9, hi = (b < nh ? sb[b + 1] : 1.0) - 1e-9;
		for (int u = -10; u <= 10; u++) {
			try_sine(self, sb, nb, nh, nudge(lo, u));
			try_sine(self, sb, nb, nh, nudge(hi, u));
		}
		if (b)
			for (int u = -3; u <= 3; u++)
				try_sine(self, sb, nb, nh, nudge(sb[b], u));
	}
	for (int t = 0; t < 2; t++)   /* the guess cells' edges, +-4 ulp */
		for (int q = 1; q < ngs[t]; q += ngs[t] > 2000 ? 7 : 1)
			for (int u = -4; u <= 4; u++)
				try_sine(self, sb, nb, nh, nudge((double)q / ngs[t], u));
	batch(self, nb);
	obs_angles.done(self);
	free(self);
	free(sb);
}

int main(void)
{
	for (int nb = 1; nb <= 400; nb++)
		one_nb(nb, 2000);
	static const int big[] = { 511, 512, 720, 1000, 1024, 2047, 4096, 10000, 100000 };
	for (size_t k = 0; k < sizeof big / sizeof big[0]; k++)
		one_nb(big[k], 20000);
	printf("angle bins: %ld sines in both half-planes (%ld near a boundary), %ld binned "
	       "otherwise than the rule; the batch path as one at a time for each nb\n",
	       tried, near_edge, bad);
	CHECKF(bad == 0, "angles_bin_fast differs from the rule in %ld cases", bad);
	return 0;
}
