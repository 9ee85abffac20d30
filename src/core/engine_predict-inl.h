/* engine_predict-inl.h - the prediction: a disk's next event.
 *
 * Included by engine.c only, so that predict(), its candidate scans and the
 * crossing root (engine_cells-inl.h) are one translation unit with the
 * event loop that calls them: the hot loop is inlined as one piece.
 * Static functions, for engine.c alone.
 */
#ifndef GF_ENGINE_PREDICT_INL_H
#define GF_ENGINE_PREDICT_INL_H

#include <stddef.h>
#include <string.h>
#include "engine_impl.h"
#include "engine_cells-inl.h"
#include "engine_pair-inl.h"
#include "engine_nlist-inl.h"

#if GF_HAVE_AVX2
#include <immintrin.h>
#endif

static double horizon(const gf_engine *e)
{
	double vmax = 0.0;
	for (int32_t k = 0; k < e->n; k++) {
		double v = e->p[k].vx * e->p[k].vx + e->p[k].vy * e->p[k].vy;
		if (v > vmax) vmax = v;
	}
	return 0.125 / (2.0 * sqrt(vmax) + e->gamma + 1e-300);
}

/* The best event found so far in predict(). */
typedef struct pick { double best; int32_t type, partner; } pick;

/* Offer candidate j's event time t: earliest wins, ties go to the smaller
 * index (a function of the state, so the order of candidates never matters). */
static inline void pick_offer(pick *p, double t, int32_t j)
{
	if (t < p->best || (t == p->best && p->type == EV_COLL && j < p->partner)) {
		p->best = t;
		p->type = EV_COLL;
		p->partner = j;
	}
}

/* A candidate whose separation (dx, dy), relative velocity (wx, wy) and
 * b = d.w, c2 = d^2 - sigma^2, D = b^2 - w^2 c2 passed the test below: its
 * contact time (an overlapping approaching pair collides now). */
static inline double pair_root(gf_engine *e, double dx, double dy, double wx, double wy,
			       double bb, double c2, double D, double t_now, int32_t i, int32_t j)
{
	return c2 < 0.0 ? contact_time(e, dx, dy, wx, wy, t_now, i, j) : t_now + c2 / (-bb + sqrt(D));
}

/* Contact times of disk i (position and velocity ref = x, y, vx, vy at
 * t_now) with the candidates cand[0..nc): one branch decides whether a root
 * is needed at all, the rest is arithmetic on comparisons (half of the pairs
 * recede, at random: a branch on that alone is mispredicted half the time).
 * A root is needed when the pair approaches (b < 0) and meets (D > 0, or
 * it overlaps).  Every such root is offered: a bound on it against the
 * best so far (the time is at least c2 / (-2 b) after t_now) would skip a
 * partner whose time rounds to the best's (t_now + u rounds to an ulp of
 * t_now, the bound's margin is relative to u), and then the pick would
 * depend on the order of the candidates (tests/core/test-scan), not on the
 * state alone as pick_offer's ties do.  Disk i is among the candidates
 * with exactly zero separation and b = 0. */
__attribute__((always_inline))
static inline void scan_scalar(gf_engine *e, int32_t i, const int32_t *cand, int32_t nc,
			const double ref[4], double t_now, double tau, pick *p)
{
	double g = e->gamma, s2 = e->sigma2;
	for (int32_t q = 0; q < nc; q++) {
		int32_t j = cand[q];
		const gf_pos *dj = &e->p[j];
		double uj = t_now - dj->t;
		double dx = dj->x + dj->vx * uj - ref[0], dy = dj->y + dj->vy * uj - ref[1];
		double wx = dj->vx - ref[2], wy = dj->vy - ref[3];
		/* le_min_image without branches: the same shifts, exactly */
		double ky = (double)((dy > 0.5) - (dy < -0.5));
		dy -= ky; dx -= ky * tau; wx -= ky * g;
		double ds = dx - tau * dy;
		dx -= (double)((ds > 0.5) - (ds < -0.5));
		double bb = dx * wx + dy * wy;
		double c2 = dx * dx + dy * dy - s2;
		double a = wx * wx + wy * wy, D = bb * bb - a * c2;
		if ((bb < 0.0) & ((D > 0.0) | (c2 < 0.0)))
			pick_offer(p, pair_root(e, dx, dy, wx, wy, bb, c2, D, t_now, i, j), j);
	}
}

#if GF_HAVE_AVX2
/* scan_scalar, four candidates at a time, without a branch per lane: every
 * lane's contact time is computed (contact_time's value, the same IEEE
 * operations in the same order, no fused multiply-add) and the earliest
 * (time, then index) of all lanes is kept lane by lane, then offered once.
 * pick_offer takes the smallest (time, index) in any order, and a lane that
 * scan_scalar skips (receding or missing) has no time, so the pick is
 * scan_scalar's.  The four records of
 * a group are read by four 32-byte loads of (x, y, vx, vy) and a transpose,
 * with the four times, instead of five gathers (slow on AMD; callgrind counts
 * a gather as one instruction).  shear is a constant: without it (tau =
 * gamma = 0) the products by tau and gamma are left out (they only change
 * the sign of a zero) and the nearest image is a rounding (|dx|, |dy| < 3/2
 * there: wrapped positions, each within a cell or shell of where it was).
 * cand must have room for 4 entries past nc (padded with i). */
#if defined(__AVX2__)   /* the unit is built for AVX2 (-march=x86-64-v3): into every copy of predict */
#define SCAN_AVX2_FN __attribute__((target("avx2"), always_inline)) inline
#else                   /* a generic build: a call (an AVX2 function cannot be inlined there) */
#define SCAN_AVX2_FN __attribute__((target("avx2"), noinline))
#endif
/* One disk's scan state: its reference (position and velocity at t_now)
 * and, per lane, the earliest (time, index) so far. */
typedef struct scan4 {
	__m256d xi, yi, vxi, vyi;
	__m256d tb;
	__m256i jb;
} scan4;

__attribute__((target("avx2"), always_inline))
static inline void scan4_init(scan4 *s, const double ref[4])
{
	s->xi = _mm256_set1_pd(ref[0]);
	s->yi = _mm256_set1_pd(ref[1]);
	s->vxi = _mm256_set1_pd(ref[2]);
	s->vyi = _mm256_set1_pd(ref[3]);
	s->tb = _mm256_set1_pd(INFINITY);
	s->jb = _mm256_set1_epi64x(INT64_MAX);
}

/* The four candidates cq[0..4) of disk i: their contact times kept in s.
 * Returns whether one of them overlaps i (approaching, c2 below the
 * tolerance): the caller reports it (scan4_overlap). */
__attribute__((target("avx2"), always_inline))
static inline int scan4_group(const gf_engine *e, const int32_t *cq, double t_now, double tau,
			      scan4 *s, const int shear)
{
	const gf_pos *P = e->p;
	const __m256d tn = _mm256_set1_pd(t_now), vs2 = _mm256_set1_pd(e->sigma2);
	const __m256d zero = _mm256_setzero_pd(), inf = _mm256_set1_pd(INFINITY);
	const __m256d ovl = _mm256_set1_pd(-OVERLAP_TOL * e->sigma2);
	const gf_pos *r0 = &P[cq[0]], *r1 = &P[cq[1]], *r2 = &P[cq[2]], *r3 = &P[cq[3]];
	__m256d a0 = _mm256_loadu_pd(&r0->x), a1 = _mm256_loadu_pd(&r1->x);
	__m256d a2 = _mm256_loadu_pd(&r2->x), a3 = _mm256_loadu_pd(&r3->x);
	__m256d l01 = _mm256_unpacklo_pd(a0, a1), h01 = _mm256_unpackhi_pd(a0, a1);  /* x0 x1 vx0 vx1 | y.. vy.. */
	__m256d l23 = _mm256_unpacklo_pd(a2, a3), h23 = _mm256_unpackhi_pd(a2, a3);
	__m256d x = _mm256_permute2f128_pd(l01, l23, 0x20), vx = _mm256_permute2f128_pd(l01, l23, 0x31);
	__m256d y = _mm256_permute2f128_pd(h01, h23, 0x20), vy = _mm256_permute2f128_pd(h01, h23, 0x31);
	__m128d t01 = _mm_loadh_pd(_mm_load_sd(&r0->t), &r1->t), t23 = _mm_loadh_pd(_mm_load_sd(&r2->t), &r3->t);
	__m256d uj = _mm256_sub_pd(tn, _mm256_insertf128_pd(_mm256_castpd128_pd256(t01), t23, 1));
	__m256d dx = _mm256_sub_pd(_mm256_add_pd(x, _mm256_mul_pd(vx, uj)), s->xi);
	__m256d dy = _mm256_sub_pd(_mm256_add_pd(y, _mm256_mul_pd(vy, uj)), s->yi);
	__m256d wx = _mm256_sub_pd(vx, s->vxi), wy = _mm256_sub_pd(vy, s->vyi);
	if (shear) {
		const __m256d half = _mm256_set1_pd(0.5), mhalf = _mm256_set1_pd(-0.5), one = _mm256_set1_pd(1.0);
		const __m256d vtau = _mm256_set1_pd(tau), vg = _mm256_set1_pd(e->gamma);
		__m256d ky = _mm256_sub_pd(_mm256_and_pd(_mm256_cmp_pd(dy, half, _CMP_GT_OQ), one),
					   _mm256_and_pd(_mm256_cmp_pd(dy, mhalf, _CMP_LT_OQ), one));
		dy = _mm256_sub_pd(dy, ky);
		dx = _mm256_sub_pd(dx, _mm256_mul_pd(ky, vtau));
		wx = _mm256_sub_pd(wx, _mm256_mul_pd(ky, vg));
		__m256d ds = _mm256_sub_pd(dx, _mm256_mul_pd(vtau, dy));
		__m256d kx = _mm256_sub_pd(_mm256_and_pd(_mm256_cmp_pd(ds, half, _CMP_GT_OQ), one),
					   _mm256_and_pd(_mm256_cmp_pd(ds, mhalf, _CMP_LT_OQ), one));
		dx = _mm256_sub_pd(dx, kx);
	} else {
		/* round to nearest (half to even): (d > 1/2) - (d < -1/2) for |d| < 3/2 */
		dy = _mm256_sub_pd(dy, _mm256_round_pd(dy, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC));
		dx = _mm256_sub_pd(dx, _mm256_round_pd(dx, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC));
	}
	__m256d bb = _mm256_add_pd(_mm256_mul_pd(dx, wx), _mm256_mul_pd(dy, wy));
	__m256d c2 = _mm256_sub_pd(_mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)), vs2);
	__m256d a = _mm256_add_pd(_mm256_mul_pd(wx, wx), _mm256_mul_pd(wy, wy));
	__m256d D = _mm256_sub_pd(_mm256_mul_pd(bb, bb), _mm256_mul_pd(a, c2));
	/* contact_time: receding (b >= 0) or missing (D <= 0) never, an
	 * overlapping approaching pair now, else t_now + c2 / (-b + sqrt D) */
	__m256d in = _mm256_cmp_pd(c2, zero, _CMP_LT_OQ), ap = _mm256_cmp_pd(bb, zero, _CMP_LT_OQ);
	__m256d hit = _mm256_and_pd(ap, _mm256_or_pd(_mm256_cmp_pd(D, zero, _CMP_GT_OQ), in));
	__m256d t = _mm256_add_pd(tn, _mm256_div_pd(c2, _mm256_sub_pd(_mm256_sqrt_pd(D), bb)));
	t = _mm256_blendv_pd(inf, _mm256_blendv_pd(t, tn, in), hit);
	int overlap = _mm256_movemask_pd(_mm256_and_pd(ap, _mm256_cmp_pd(c2, ovl, _CMP_LT_OQ)));
	__m256i j = _mm256_cvtepi32_epi64(_mm_loadu_si128((const __m128i *)cq));
	__m256d take = _mm256_or_pd(_mm256_cmp_pd(t, s->tb, _CMP_LT_OQ),
				    _mm256_and_pd(_mm256_cmp_pd(t, s->tb, _CMP_EQ_OQ),
						  _mm256_castsi256_pd(_mm256_cmpgt_epi64(s->jb, j))));
	s->tb = _mm256_blendv_pd(s->tb, t, take);
	s->jb = _mm256_castpd_si256(_mm256_blendv_pd(_mm256_castsi256_pd(s->jb), _mm256_castsi256_pd(j), take));
	return overlap;
}

/* An overlap in the group cq of disk i (scan4_group said so): contact_time
 * reports it (then the run stops), with scan_scalar's arithmetic. */
__attribute__((noinline, cold))
static void scan4_overlap(gf_engine *e, int32_t i, const int32_t *cq, const double ref[4], double t_now, double tau)
{
	pick p = { INFINITY, EV_NONE, -1 };
	scan_scalar(e, i, cq, 4, ref, t_now, tau, &p);
}

/* The earliest of the four lanes (ties by index). */
__attribute__((target("avx2"), always_inline))
static inline double scan4_reduce(const scan4 *s, int32_t *jret)
{
	__m256d tb = s->tb;
	__m256i jb = s->jb;
	__m256d t2 = _mm256_permute_pd(tb, 0x5);
	__m256i j2 = _mm256_castpd_si256(_mm256_permute_pd(_mm256_castsi256_pd(jb), 0x5));
	__m256d m = _mm256_or_pd(_mm256_cmp_pd(t2, tb, _CMP_LT_OQ),
				 _mm256_and_pd(_mm256_cmp_pd(t2, tb, _CMP_EQ_OQ), _mm256_castsi256_pd(_mm256_cmpgt_epi64(jb, j2))));
	tb = _mm256_blendv_pd(tb, t2, m);
	jb = _mm256_castpd_si256(_mm256_blendv_pd(_mm256_castsi256_pd(jb), _mm256_castsi256_pd(j2), m));
	__m128d tl = _mm256_castpd256_pd128(tb), th = _mm256_extractf128_pd(tb, 1);
	__m128i jl = _mm256_castsi256_si128(jb), jh = _mm256_extracti128_si256(jb, 1);
	__m128d mh = _mm_or_pd(_mm_cmplt_pd(th, tl), _mm_and_pd(_mm_cmpeq_pd(th, tl), _mm_castsi128_pd(_mm_cmpgt_epi64(jl, jh))));
	tl = _mm_blendv_pd(tl, th, mh);
	jl = _mm_castpd_si128(_mm_blendv_pd(_mm_castsi128_pd(jl), _mm_castsi128_pd(jh), mh));
	*jret = (int32_t)_mm_cvtsi128_si64(jl);
	return _mm_cvtsd_f64(tl);
}

__attribute__((target("avx2"), always_inline))
static inline void scan_avx2_in(gf_engine *e, int32_t i, int32_t *cand, int32_t nc,
				const double ref[4], double t_now, double tau, pick *p, const int shear,
				const int nobranch)
{
	_mm_storeu_si128((__m128i *)&cand[nc], _mm_set1_epi32(i));
	scan4 s;
	scan4_init(&s, ref);
	for (int32_t q = 0; q < nc; q += 4)
		if (__builtin_expect(scan4_group(e, &cand[q], t_now, tau, &s, shear), 0))
			scan4_overlap(e, i, &cand[q], ref, t_now, tau);
	int32_t j;
	double tl = scan4_reduce(&s, &j);
	if (!nobranch) {
		pick_offer(p, tl, j);
		return;
	}
	/* pick_offer without a branch (in cell mode the crossing or the
	 * collision first is a coin toss; with lists the collision mostly
	 * wins, and the branch is cheaper): the same test, the same values */
	__m128d bv = _mm_set1_pd(p->best), tv = _mm_set_sd(tl);
	int take = (_mm_movemask_pd(_mm_cmplt_pd(tv, bv)) & 1) |
		   (_mm_movemask_pd(_mm_cmpeq_pd(tv, bv)) & (p->type == EV_COLL) & (j < p->partner));
	int32_t mk = -take;
	p->best = _mm_cvtsd_f64(_mm_blendv_pd(bv, tv, _mm_castsi128_pd(_mm_set1_epi64x(-(int64_t)take))));
	p->type = (EV_COLL & mk) | (p->type & ~mk);
	p->partner = (j & mk) | (p->partner & ~mk);
}

/* Two disks' scans in one loop (list mode: the pair of a collision), their
 * groups alternating so that the two chains of loads, roots and divisions
 * overlap; each pick is scan_avx2_in's.  An overlap anywhere: both scans
 * again one after the other, so that the first one reported is the one
 * the single scans report. */
__attribute__((target("avx2"), always_inline))
static inline void scan_avx2_pair(gf_engine *e, int32_t i, int32_t *ci, int32_t nci, const double refi[4],
				  pick *pi, int32_t j, int32_t *cj, int32_t ncj, const double refj[4],
				  pick *pj, double t_now, double tau, const int shear)
{
	_mm_storeu_si128((__m128i *)&ci[nci], _mm_set1_epi32(i));
	_mm_storeu_si128((__m128i *)&cj[ncj], _mm_set1_epi32(j));
	scan4 si, sj;
	scan4_init(&si, refi);
	scan4_init(&sj, refj);
	int32_t q = 0, overlap = 0;
	for (; q < nci && q < ncj; q += 4) {
		overlap |= scan4_group(e, &ci[q], t_now, tau, &si, shear);
		overlap |= scan4_group(e, &cj[q], t_now, tau, &sj, shear);
	}
	for (int32_t r = q; r < nci; r += 4)
		overlap |= scan4_group(e, &ci[r], t_now, tau, &si, shear);
	for (int32_t r = q; r < ncj; r += 4)
		overlap |= scan4_group(e, &cj[r], t_now, tau, &sj, shear);
	if (__builtin_expect(overlap, 0)) {
		scan_avx2_in(e, i, ci, nci, refi, t_now, tau, pi, shear, 0);
		scan_avx2_in(e, j, cj, ncj, refj, t_now, tau, pj, shear, 0);
		return;
	}
	int32_t ki, kj;
	double ti = scan4_reduce(&si, &ki), tj = scan4_reduce(&sj, &kj);
	pick_offer(pi, ti, ki);
	pick_offer(pj, tj, kj);
}
/* (a call in a generic build, as scan_avx2) */
static SCAN_AVX2_FN void scan_pair(gf_engine *e, int32_t i, int32_t *ci, int32_t nci, const double refi[4],
				   pick *pi, int32_t j, int32_t *cj, int32_t ncj, const double refj[4],
				   pick *pj, double t_now, double tau)
{
	scan_avx2_pair(e, i, ci, nci, refi, pi, j, cj, ncj, refj, pj, t_now, tau, 1);
}
static SCAN_AVX2_FN void scan_pair_flat(gf_engine *e, int32_t i, int32_t *ci, int32_t nci, const double refi[4],
					pick *pi, int32_t j, int32_t *cj, int32_t ncj, const double refj[4],
					pick *pj, double t_now)
{
	scan_avx2_pair(e, i, ci, nci, refi, pi, j, cj, ncj, refj, pj, t_now, 0.0, 0);
}
/* cells: the offer without a branch (cell mode, constant in each copy of
 * predict). */
static SCAN_AVX2_FN void scan_avx2(gf_engine *e, int32_t i, int32_t *cand, int32_t nc,
				   const double ref[4], double t_now, double tau, pick *p, const int cells)
{
	scan_avx2_in(e, i, cand, nc, ref, t_now, tau, p, 1, cells);
}
/* Without shear (tau = gamma = 0). */
static SCAN_AVX2_FN void scan_avx2_flat(gf_engine *e, int32_t i, int32_t *cand, int32_t nc,
					const double ref[4], double t_now, pick *p, const int cells)
{
	scan_avx2_in(e, i, cand, nc, ref, t_now, 0.0, p, 0, cells);
}
#endif

/* List mode: when disk d, at (px, py) from its list centre with velocity
 * (vx, vy) relative to it, leaves the disk of radius h about the centre
 * (|r - c|^2 = nl_h2, the larger root; now if round-off put it outside and
 * it moves out). */
static inline double exit_root(const gf_engine *e, const gf_pos *d, double px, double py, double vx, double vy)
{
	double a = vx * vx + vy * vy, b = px * vx + py * vy;
	double cc = px * px + py * py - e->nl_h2, u;
	if (cc >= 0.0 && b >= 0.0)
		u = 0.0;
	else if (!(a > 0.0))
		u = INFINITY;
	else {
		double D = b * b - a * cc, sq = sqrt(D > 0.0 ? D : 0.0);
		/* no cancellation either way: -cc / (b + sq) for b > 0, else
		 * (sq - b) / a.  The sign of b is a coin toss (~1 mispredicted
		 * branch per collision), so both operands are selected and
		 * divided once: the same operations, bit for bit. */
#if GF_HAVE_AVX2 && defined(__SSE4_1__)   /* x86-64-v3: one blend of (sq - b, a), (-cc, b + sq) */
		__m128d m = _mm_cmpgt_pd(_mm_set1_pd(b), _mm_setzero_pd());
		__m128d r = _mm_blendv_pd(_mm_setr_pd(sq - b, a), _mm_setr_pd(-cc, b + sq), m);
		u = _mm_cvtsd_f64(_mm_div_sd(r, _mm_unpackhi_pd(r, r)));
#else                     /* a generic build keeps the branch */
		u = b > 0.0 ? -cc / (b + sq) : (sq - b) / a;
#endif
		if (u < 0.0)
			u = 0.0;
	}
	return d->t + u;
}

/* le_min_image1 for |u| < 3/2 (a disk and its centre, both wrapped):
 * u - rint(u), half to even, is u - ((u > 1/2) - (u < -1/2)) there, one
 * rounding instead of two compares and a conversion (only -0 comes out as
 * +0, which no later operation of exit_root tells apart). */
static inline double exit_image1(double u)
{
#if GF_HAVE_AVX2 && defined(__SSE4_1__)
	__m128d v = _mm_set_sd(u);
	return _mm_cvtsd_f64(_mm_sub_sd(v, _mm_round_sd(v, v, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC)));
#else
	return le_min_image1(u);
#endif
}

/* Without shear: the centre is still. */
static inline double exit_time(const gf_engine *e, const gf_pos *d, const struct nl_ctr *c)
{
	return exit_root(e, d, exit_image1(d->x - c->x), exit_image1(d->y - c->y), d->vx, d->vy);
}

/* Under shear: the centre (s, y) moves with the flow (le_comoving). */
static inline double exit_time_sheared(const gf_engine *e, const gf_pos *d, const struct nl_ctr *c)
{
	double px, py, wx;
	le_comoving(d->x, d->y, d->vx, c->x, c->y, tau_at(e, d->t), e->gamma, &px, &py, &wx);
	return exit_root(e, d, px, py, wx, d->vy);
}

/* Cell mode: the candidates of the 3 x 3 cells around cell into own (or,
 * on a capped grid whose cells grew, e->cand: *cand says which), gathered
 * without branching on the counts: each cell's whole array is copied, the
 * count says how much of it is kept.  Returns their number. */
__attribute__((always_inline))
static inline int32_t gather_cells(const gf_engine *e, int32_t cell, int32_t *own, int32_t **ret)
{
	int32_t *cand = own, nc = 0, nb[9];
	const int32_t *cellv = e->cellv;
	const uint8_t *cnt = e->cnt;
	int32_t col, row, nx = e->ncol;
	cell_col_row(e, cell, &col, &row);
	if (e->ccap == CELL_CAP) {
		/* the 3 x 3 cells in neighbour_cells's order (rows below, at,
		 * above; columns left to right), wrapped by masks: an interior
		 * cell or an edge (a quarter of the cells at N = 1024) was a
		 * mispredicted branch for one prediction in ten */
		int32_t ny = e->nrow;
		int32_t cl = col - 1 + (nx & -(col == 0)), cr = col + 1 - (nx & -(col == nx - 1));
		int32_t rb = (row - 1 + (ny & -(row == 0))) * nx, rm = row * nx;
		int32_t rt = (row + 1 - (ny & -(row == ny - 1))) * nx;
		nb[0] = rb + cl; nb[1] = rb + col; nb[2] = rb + cr;
		nb[3] = rm + cl; nb[4] = rm + col; nb[5] = rm + cr;
		nb[6] = rt + cl; nb[7] = rt + col; nb[8] = rt + cr;
#pragma GCC unroll 9
		for (int k = 0; k < 9; k++) {
			memcpy(&cand[nc], &cellv[(size_t)nb[k] * CELL_CAP], sizeof(int32_t) * CELL_CAP);
			nc += cnt[nb[k]];
		}
	} else {   /* a capped grid whose cells grew */
		neighbour_cells(e, cell, nb);
		cand = e->cand;
		for (int k = 0; k < 9; k++) {
			memcpy(&cand[nc], &cellv[(size_t)nb[k] * e->ccap], sizeof(int32_t) * cnt[nb[k]]);
			nc += cnt[nb[k]];
		}
	}
	*ret = cand;
	return nc;
}

/* Compute disk i's next event from time e->now; returns its time.  lists
 * is 0 (cells), 1 (lists) or 2 (lists under shear), shear 0 when gamma is
 * 0: constants in each of the four copies below, so that the cell mode's
 * code is what it was before the lists, and the scan of a scene without
 * shear leaves out the products by tau and gamma.  wide: a copy built for
 * AVX-512 (the AVX2 scan, always). */
__attribute__((always_inline))
static inline double predict_in(gf_engine *e, int32_t i, const int lists, const int shear, const int wide)
{
	gf_pos *di = &e->p[i];
	gf_disk *dd = &e->d[i];
	double t_now = e->now, tau = tau_at(e, t_now);
	double best;
	int32_t type, partner = -1, wrap = 0;
	if (e->small) {
		best = t_now + horizon(e);
		type = EV_HORIZON;
		for (int32_t j = 0; j < e->n; j++) {
			if (j == i)
				continue;
			double dx, dy, wx, wy;
			pair_at(di, &e->p[j], t_now, &dx, &dy, &wx, &wy);
			double k = floor(dy + 0.5);
			dy -= k; dx -= k * tau; wx -= k * e->gamma;
			dx -= floor(dx + 0.5);
			for (int my = -1; my <= 1; my++)
				for (int mx = -1; mx <= 1; mx++) {
					double t = contact_time(e, dx + mx + my * tau, dy + my,
								wx + my * e->gamma, wy, t_now, i, j);
					if (t < best || (t == best && type == EV_COLL && j < partner)) {
						best = t; type = EV_COLL; partner = j;
					}
				}
		}
	} else {
		/* room for 4 past the end: 9 cells of CELL_CAP, or a list decoded */
		int32_t own[NL_MAX + NL_SLOT > 10 * CELL_CAP ? NL_MAX + NL_SLOT : 10 * CELL_CAP], nc;
		int32_t *cand = own;
		if (lists) {
			/* list mode: the exit from the shell, and the list decoded
			 * into own (a wide list is read in place: its room has the
			 * scan's padding) */
			best = lists == 2 ? exit_time_sheared(e, di, &e->nl_c[i]) : exit_time(e, di, &e->nl_c[i]);
			type = EV_EXIT;
			if (e->nlw) {
				cand = &e->nlw[(size_t)i * e->nl_cap];
				nc = e->nln[i];
			} else
				nc = nl_decode(e, i, own);
		} else {
			best = crossing_of(e, i, &partner, &wrap);
			type = EV_CROSS;
			nc = gather_cells(e, dd->cell, own, &cand);
		}
		if (best < t_now)
			best = t_now;
		/* disk i at t_now, once */
		double ui = t_now - di->t;
		double xi = di->x + di->vx * ui, yi = di->y + di->vy * ui, vxi = di->vx, vyi = di->vy;
		pick pk = { best, type, partner };
		const double ref[4] = { xi, yi, vxi, vyi };
#if GF_HAVE_AVX2
		if (wide || e->simd) {
			if (shear)
				scan_avx2(e, i, cand, nc, ref, t_now, tau, &pk, !lists);
			else
				scan_avx2_flat(e, i, cand, nc, ref, t_now, &pk, !lists);
		} else
#endif
			scan_scalar(e, i, cand, nc, ref, t_now, tau, &pk);
		best = pk.best;
		type = pk.type;
		partner = pk.partner;
		if (!lists)   /* a collision has no image shift (without a branch: a coin toss) */
			wrap &= -(type != EV_COLL);
	}
	if (isnan(best))
		engine_fail(e, GF_ENONFINITE, "disk %d got a non-finite event time at t = %.12g", i,
		            engine_abs_time(e, t_now));
	dd->ev_type = (int8_t)type;
	dd->ev_partner = partner;
	dd->ev_wrap = (int8_t)wrap;
	if (lists) {
		dd->ev_pcount = type == EV_COLL ? e->d[partner].ncoll : 0;
	} else {   /* the partner's counter, read without a branch (disk i's own otherwise) */
		int coll = type == EV_COLL;
		dd->ev_pcount = e->d[i + ((partner - i) & -coll)].ncoll & -(uint64_t)coll;
	}
	return best;
}

/* List mode: where disk i's prediction starts (its exit, its candidates
 * in own or in place, its position and velocity at t_now), as predict_in. */
__attribute__((always_inline))
static inline int32_t *pair_begin(gf_engine *e, int32_t i, const int lists, double t_now, int32_t *own,
				  int32_t *nc, double ref[4], pick *pk)
{
	const gf_pos *di = &e->p[i];
	double best = lists == 2 ? exit_time_sheared(e, di, &e->nl_c[i]) : exit_time(e, di, &e->nl_c[i]);
	int32_t *cand = own;
	if (e->nlw) {
		cand = &e->nlw[(size_t)i * e->nl_cap];
		*nc = e->nln[i];
	} else
		*nc = nl_decode(e, i, own);
	if (best < t_now)
		best = t_now;
	double ui = t_now - di->t;
	ref[0] = di->x + di->vx * ui;
	ref[1] = di->y + di->vy * ui;
	ref[2] = di->vx;
	ref[3] = di->vy;
	*pk = (pick){ best, EV_EXIT, -1 };
	return cand;
}

/* And where it ends, as predict_in: the event stored, its time returned. */
__attribute__((always_inline))
static inline double pair_end(gf_engine *e, int32_t i, const pick *pk, double t_now)
{
	gf_disk *dd = &e->d[i];
	if (isnan(pk->best))
		engine_fail(e, GF_ENONFINITE, "disk %d got a non-finite event time at t = %.12g", i,
		            engine_abs_time(e, t_now));
	dd->ev_type = (int8_t)pk->type;
	dd->ev_partner = pk->partner;
	dd->ev_wrap = 0;
	dd->ev_pcount = pk->type == EV_COLL ? e->d[pk->partner].ncoll : 0;
	return pk->best;
}

/* List mode, the two disks of a collision: predict_in for i and for j,
 * their scans in one loop (scan_avx2_pair); the same events as two calls
 * (a prediction reads nothing the other writes). */
__attribute__((always_inline))
static inline void predict_pair_in(gf_engine *e, int32_t i, int32_t j, const int lists, const int shear,
				   double *ti, double *tj)
{
	double t_now = e->now, tau = tau_at(e, t_now);
	int32_t owni[NL_MAX + NL_SLOT], ownj[NL_MAX + NL_SLOT], nci, ncj;
	double refi[4], refj[4];
	pick pi, pj;
	int32_t *ci = pair_begin(e, i, lists, t_now, owni, &nci, refi, &pi);
	int32_t *cj = pair_begin(e, j, lists, t_now, ownj, &ncj, refj, &pj);
	if (shear)
		scan_pair(e, i, ci, nci, refi, &pi, j, cj, ncj, refj, &pj, t_now, tau);
	else
		scan_pair_flat(e, i, ci, nci, refi, &pi, j, cj, ncj, refj, &pj, t_now);
	*ti = pair_end(e, i, &pi, t_now);
	*tj = pair_end(e, j, &pj, t_now);
}

#if GF_HAVE_AVX2
static SCAN_AVX2_FN void predict_pair(gf_engine *e, int32_t i, int32_t j, double *ti, double *tj)
{
	predict_pair_in(e, i, j, 1, 0, ti, tj);
}
static SCAN_AVX2_FN void predict_pair_sheared(gf_engine *e, int32_t i, int32_t j, double *ti, double *tj)
{
	predict_pair_in(e, i, j, 2, 1, ti, tj);
}
#endif

static double predict_cells(gf_engine *e, int32_t i) { return predict_in(e, i, 0, 1, 0); }
static double predict_cells_flat(gf_engine *e, int32_t i) { return predict_in(e, i, 0, 0, 0); }
static double predict_lists(gf_engine *e, int32_t i) { return predict_in(e, i, 1, 0, 0); }
static double predict_lists_sheared(gf_engine *e, int32_t i) { return predict_in(e, i, 2, 1, 0); }
#if GF_HAVE_AVX512
/* The list copies for a CPU with AVX-512 (e->simd == SIMD_AVX512): the
 * same code, the AVX2 scan's 4 lanes, built with EVEX encodings -- 32
 * vector registers, so the scan's dozen broadcast constants stay in
 * registers instead of being spilled and reloaded per group, and three-way
 * logic in one instruction: +7 % per collision at N = 1024, nu = 0.8
 * (docs/benchmarks-engine.md section 20; eight lanes of 512 bits were
 * slower still).  The same IEEE operations (-ffp-contract=off holds in
 * these copies too), so the same events. */
#define SCAN512_TARGET "avx512f,avx512dq,avx512vl"
__attribute__((target(SCAN512_TARGET)))
static double predict_lists_512(gf_engine *e, int32_t i) { return predict_in(e, i, 1, 0, 1); }
__attribute__((target(SCAN512_TARGET)))
static double predict_lists_sheared_512(gf_engine *e, int32_t i) { return predict_in(e, i, 2, 1, 1); }
__attribute__((target(SCAN512_TARGET)))
static void predict_pair_512(gf_engine *e, int32_t i, int32_t j, double *ti, double *tj)
{
	predict_pair_in(e, i, j, 1, 0, ti, tj);
}
__attribute__((target(SCAN512_TARGET)))
static void predict_pair_sheared_512(gf_engine *e, int32_t i, int32_t j, double *ti, double *tj)
{
	predict_pair_in(e, i, j, 2, 1, ti, tj);
}
/* the AVX-512 builds of the predictions (lists and cells) are in use */
#define USE_512(e) ((e)->simd == SIMD_AVX512)
/* The cell mode's copies likewise (the crossing roots and the gather in
 * EVEX too): the paper's sheared scene +2.0 to +2.4 % per CPU s
 * (docs/benchmarks-engine.md section 22). */
__attribute__((target(SCAN512_TARGET)))
static double predict_cells_512(gf_engine *e, int32_t i) { return predict_in(e, i, 0, 1, 1); }
__attribute__((target(SCAN512_TARGET)))
static double predict_cells_flat_512(gf_engine *e, int32_t i) { return predict_in(e, i, 0, 0, 1); }
#else
#define predict_cells_512 predict_cells
#define predict_cells_flat_512 predict_cells_flat
#define predict_lists_512 predict_lists
#define predict_lists_sheared_512 predict_lists_sheared
#define USE_512(e) 0
#endif

/* nl_shear is gamma > 0 (cell_geometry), and a run never changes whether
 * it is sheared (engine_branch): list mode without it has gamma = 0. */
static inline double predict(gf_engine *e, int32_t i)
{
	if (!e->nlist) {
		if (USE_512(e))
			return e->gamma == 0.0 ? predict_cells_flat_512(e, i) : predict_cells_512(e, i);
		return e->gamma == 0.0 ? predict_cells_flat(e, i) : predict_cells(e, i);
	}
	if (USE_512(e))
		return e->nl_shear ? predict_lists_sheared_512(e, i) : predict_lists_512(e, i);
	return e->nl_shear ? predict_lists_sheared(e, i) : predict_lists(e, i);
}

static inline void repredict(gf_engine *e, int32_t i)
{
	calendar_update(&e->cal, i, predict(e, i));
}

/* repredict(i), then repredict(j), for the two disks of a collision. */
static inline void repredict_pair(gf_engine *e, int32_t i, int32_t j)
{
#if GF_HAVE_AVX2
	if (e->nlist && e->simd && !e->small) {
		double ti, tj;
		if (USE_512(e)) {
			if (e->nl_shear)
				predict_pair_sheared_512(e, i, j, &ti, &tj);
			else
				predict_pair_512(e, i, j, &ti, &tj);
		} else if (e->nl_shear)
			predict_pair_sheared(e, i, j, &ti, &tj);
		else
			predict_pair(e, i, j, &ti, &tj);
		calendar_update(&e->cal, i, ti);
		calendar_update(&e->cal, j, tj);
		return;
	}
#endif
	repredict(e, i);
	repredict(e, j);
}

#endif
