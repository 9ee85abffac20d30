/* engine_cells-inl.h - the cells and crossing roots on the engine's hot path.
 *
 * Included by the engine's files (engine.c, engine_cells.c, engine_query.c,
 * engine_state.c): the cell arithmetic, removing a disk from its cell, the
 * crossing roots and the kept-crossing look-up, which predict() and the
 * events inline (engine_predict-inl.h; a call from predict() costs the
 * registers it saves).  The rest (allocation, inserting a disk and the
 * capped grid's growth, the cell geometry, the re-sort, the side table's
 * changes) is engine_cells.c.  See engine_impl.h for the invariants.
 */
#ifndef GF_ENGINE_CELLS_INL_H
#define GF_ENGINE_CELLS_INL_H

#include <math.h>
#include <string.h>
#include "engine_impl.h"
#include "lees_edwards.h"

#if GF_HAVE_SSE2
#include <emmintrin.h>
#endif
#if defined(__SSE4_1__)
#include <smmintrin.h>
#endif

static inline int32_t cell_index(const gf_engine *e, int32_t col, int32_t row)
{
	return col + e->ncol * row;
}

static inline void cell_remove(gf_engine *e, int32_t i)
{
	int32_t c = e->d[i].cell, k = e->cnt[c];
	int32_t *v = &e->cellv[(size_t)c * e->ccap];
	for (int32_t q = 0; q < k; q++)
		if (v[q] == i) {
			v[q] = v[k - 1];   /* order within a cell never matters: ties go by index */
			e->cnt[c] = (uint8_t)(k - 1);
			return;
		}
}

static inline int32_t cell_of_position(const gf_engine *e, double x, double y, double tau)
{
	double s = le_wrap1(x - tau * y);
	int32_t col = (int32_t)floor((s + 0.5) / e->wcol);
	int32_t row = (int32_t)floor((y + 0.5) / e->hrow);
	if (col < 0) col = 0;
	if (col >= e->ncol) col = e->ncol - 1;
	if (row < 0) row = 0;
	if (row >= e->nrow) row = e->nrow - 1;
	return cell_index(e, col, row);
}

/* Column and row of a cell (a multiply instead of two integer divisions:
 * exact, cell + 1/2 keeps the quotient away from an integer). */
static inline void cell_col_row(const gf_engine *e, int32_t cell, int32_t *col, int32_t *row)
{
	int32_t r = (int32_t)(((double)cell + 0.5) * e->inv_ncol);
	*row = r;
	*col = cell - r * e->ncol;
}

/* The 3 x 3 cells around cell, row by row (periodic in both directions). */
static inline void neighbour_cells(const gf_engine *e, int32_t cell, int32_t nb[9])
{
	int32_t col, row, nx = e->ncol;
	cell_col_row(e, cell, &col, &row);
	if (col > 0 && col < nx - 1 && row > 0 && row < e->nrow - 1) {
		for (int k = 0; k < 3; k++) {
			int32_t m = cell + (k - 1) * nx;
			nb[3 * k] = m - 1; nb[3 * k + 1] = m; nb[3 * k + 2] = m + 1;
		}
		return;
	}
	int32_t cs[3], rs[3];
	for (int k = 0; k < 3; k++) {
		int32_t c = col + k - 1, r = row + k - 1;
		cs[k] = c < 0 ? c + nx : c >= nx ? c - nx : c;
		rs[k] = (r < 0 ? r + e->nrow : r >= e->nrow ? r - e->nrow : r) * nx;
	}
	for (int kr = 0; kr < 3; kr++)
		for (int kc = 0; kc < 3; kc++)
			nb[3 * kr + kc] = rs[kr] + cs[kc];
}

/* Smallest t >= 0 at which f(t) = a t^2 + b t + c crosses zero upwards,
 * i.e. the disk leaves through that face (f = distance beyond the face).
 * f(0) > 0 can only be round-off at the face: moving out, it leaves now;
 * moving in, it is treated as exactly on the face (c = 0), which is what
 * makes a crossing followed by the reverse check in the new cell terminate. */
static double first_upcross(double a, double b, double c)
{
	if (c > 0.0) {
		if (b > 0.0)
			return 0.0;
		return a > 0.0 ? -b / a : INFINITY;
	}
	if (a == 0.0)
		return b > 0.0 ? -c / b : INFINITY;
	double D = b * b - 4.0 * a * c;
	if (D < 0.0)
		return INFINITY;                 /* only a < 0: f stays below zero */
	double q = -0.5 * (b + copysign(sqrt(D), b));
	double r1 = q / a, r2 = (q != 0.0) ? c / q : 0.0;
	if (r1 > r2) { double t = r1; r1 = r2; r2 = t; }
	if (a > 0.0)
		return r2 > 0.0 ? r2 : 0.0;      /* roots straddle 0: up at the larger */
	return r1 >= 0.0 ? r1 : INFINITY;    /* a < 0: up at the smaller, if ahead */
}

#if GF_HAVE_SSE2
/* (m ? y : x) lane by lane, m all ones or all zeros: blendv with SSE4.1,
 * and/andnot/or without (the same bits). */
static inline __m128d sel_pd(__m128d x, __m128d y, __m128d m)
{
#if defined(__SSE4_1__)
	return _mm_blendv_pd(x, y, m);
#else
	return _mm_or_pd(_mm_andnot_pd(m, x), _mm_and_pd(m, y));
#endif
}

/* first_upcross for the two s faces of crossing_time at once, f = a u^2 +
 * b u + c with (a, b, c) = (A, B, c0) and (-A, -B, c1), A != 0, without a
 * branch: every case of first_upcross is computed in the lanes and the
 * one that applies is selected by masks.  Under shear the cases are coin
 * tosses (a lane with c > 0 or D < 0 was ~35 % of them, the sign of a
 * 50 %): the per-lane branches were ~2.4 mispredictions per collision on
 * the paper's scene (docs/benchmarks-engine.md section 22).  The same IEEE
 * operations on the same operands, so each result is bitwise what
 * first_upcross returns:
 *   c > 0:  b > 0 ? 0 : a > 0 ? -b / a : inf  (-b / a is the division of
 *           the lane's numerator, -b there instead of q);
 *   else:   D < 0 ? inf : the roots q / a and (q != 0 ? c / q : 0),
 *           ordered as first_upcross's swap, then a > 0 ? max(r2, 0)
 *           (MAXSD: r2 > 0 ? r2 : +0) : r1 >= 0 ? r1 : inf. */
static inline void first_upcross2(double A, double B, double c0, double c1, double *r_up, double *r_dn)
{
	const __m128d a = _mm_set_pd(-A, A), b = _mm_set_pd(-B, B), c = _mm_set_pd(c1, c0);
	const __m128d sign = _mm_set1_pd(-0.0), zero = _mm_setzero_pd(), inf = _mm_set1_pd(INFINITY);
	__m128d D = _mm_sub_pd(_mm_mul_pd(b, b), _mm_mul_pd(_mm_mul_pd(_mm_set1_pd(4.0), a), c));
	__m128d sq = _mm_sqrt_pd(_mm_max_pd(D, zero));
	__m128d cs = _mm_or_pd(_mm_andnot_pd(sign, sq), _mm_and_pd(sign, b));   /* copysign(sq, b) */
	__m128d q = _mm_mul_pd(_mm_set1_pd(-0.5), _mm_add_pd(b, cs));
	__m128d cpos = _mm_cmpgt_pd(c, zero), apos = _mm_cmpgt_pd(a, zero);
	__m128d r1 = _mm_div_pd(sel_pd(q, _mm_xor_pd(b, sign), cpos), a);   /* q / a, or -b / a */
	__m128d r2 = sel_pd(_mm_div_pd(c, q), zero, _mm_cmpeq_pd(q, zero));  /* q != 0 ? c / q : 0 */
	__m128d sw = _mm_cmpgt_pd(r1, r2);                                    /* if (r1 > r2) swap */
	__m128d lo = sel_pd(r1, r2, sw), hi = sel_pd(r2, r1, sw);
	__m128d root = sel_pd(sel_pd(inf, lo, _mm_cmpge_pd(lo, zero)), _mm_max_pd(hi, zero), apos);
	root = sel_pd(root, inf, _mm_cmplt_pd(D, zero));
	__m128d out = sel_pd(root, sel_pd(sel_pd(inf, r1, apos), zero, _mm_cmpgt_pd(b, zero)), cpos);
	*r_up = _mm_cvtsd_f64(out);
	*r_dn = _mm_cvtsd_f64(_mm_unpackhi_pd(out, out));
}
#endif

#if defined(__SSE4_1__)
/* The end of crossing_time without a branch on the signs (each one a coin
 * toss: ~2 mispredictions per prediction): the row faces' times (the one
 * the disk moves towards, clamped at 0, the other never), the earliest of
 * the four faces (ties to the first in the order s up, s down, y up, y down:
 * minsd keeps its second operand unless the first is smaller, as the
 * branches did), and the cell beyond it.  The same operations on the same
 * operands: bitwise the branches' values. */
static inline double crossing_pick(const gf_engine *e, const gf_pos *d, int32_t col, int32_t row,
				   double up, double dn, int32_t *ret_cell, int32_t *ret_wrap)
{
	double ylo = -0.5 + row * e->hrow;
	double uy = d->y - ylo;
	const __m128d zero = _mm_setzero_pd(), den = _mm_setr_pd(d->vy, -d->vy);
	__m128d q = _mm_max_pd(zero, _mm_div_pd(_mm_setr_pd(e->hrow - uy, uy), den));  /* max(0, q): q < 0 -> 0 */
	q = _mm_blendv_pd(_mm_set1_pd(INFINITY), q, _mm_cmpgt_pd(den, zero));
	double yu = _mm_cvtsd_f64(q), yd = _mm_cvtsd_f64(_mm_unpackhi_pd(q, q));
	int k1 = dn < up;
	__m128d b = _mm_min_sd(_mm_set1_pd(dn), _mm_set1_pd(up));   /* (set1: valgrind 3.19 lacks vmovq's register form) */
	int k2 = yu < _mm_cvtsd_f64(b);
	b = _mm_min_sd(_mm_set1_pd(yu), b);
	int k3 = yd < _mm_cvtsd_f64(b);
	b = _mm_min_sd(_mm_set1_pd(yd), b);
	int kind = (k1 & ~-k2) | (2 & -k2);   /* k2 ? 2 : k1, k3 ? 3 : that, in masks (GCC branched) */
	kind = (kind & ~-k3) | (3 & -k3);
	static const int8_t dcol[4] = { 1, -1, 0, 0 }, drow[4] = { 0, 0, 1, -1 };
	int32_t nc = col + dcol[kind], nr = row + drow[kind];
	int32_t wrap = (nr == e->nrow) - (nr < 0);
	nc = nc == e->ncol ? 0 : nc;
	nc = nc < 0 ? e->ncol - 1 : nc;
	nr = nr == e->nrow ? 0 : nr;
	nr = nr < 0 ? e->nrow - 1 : nr;
	*ret_cell = cell_index(e, nc, nr);
	*ret_wrap = wrap;
	return d->t + _mm_cvtsd_f64(b);
}
#endif

/* Next crossing of disk i out of its cell: time (local), target cell and the
 * y image shift (+1: through y = +1/2, -1: through y = -1/2). */
__attribute__((always_inline))   /* in predict(), a call costs ~30 instructions of saved registers */
static inline double crossing_time(const gf_engine *e, const gf_pos *d, int32_t cell, int32_t *ret_cell,
				   int32_t *ret_wrap)
{
	int32_t col, row;
	cell_col_row(e, cell, &col, &row);
	double g = e->gamma;
	/* s(t_p + u) = s0 + B u + A u^2 */
	double s0 = d->x - g * d->t * d->y;
	double B = d->vx - g * (d->y + d->t * d->vy);
	double A = -g * d->vy;
	double lo = -0.5 + col * e->wcol;
	double off = s0 - (lo + 0.5 * e->wcol);
	off -= floor(off + 0.5);
	double us = off + 0.5 * e->wcol;           /* s - lo, in [0, w] */
	double up, dn, c0 = us - e->wcol, c1 = -us;
#if GF_HAVE_SSE2
	if (A != 0.0)
		first_upcross2(A, B, c0, c1, &up, &dn);
	else
#endif
#if defined(__SSE4_1__)   /* x86-64-v3: without a branch on the signs (coin tosses) */
	if (A == 0.0 && !(c0 > 0.0) && !(c1 > 0.0)) {
		/* no shear, inside the cell: first_upcross's linear case, the
		 * two faces' quotients in one register, each kept where its
		 * divisor is positive */
		const __m128d den = _mm_setr_pd(B, -B);
		__m128d r = _mm_div_pd(_mm_setr_pd(-c0, -c1), den);
		r = _mm_blendv_pd(_mm_set1_pd(INFINITY), r, _mm_cmpgt_pd(den, _mm_setzero_pd()));
		up = _mm_cvtsd_f64(r);
		dn = _mm_cvtsd_f64(_mm_unpackhi_pd(r, r));
	} else {
		up = first_upcross(A, B, c0);
		dn = first_upcross(-A, -B, c1);
	}
	return crossing_pick(e, d, col, row, up, dn, ret_cell, ret_wrap);
#else
	if (A == 0.0 && !(c0 > 0.0) && !(c1 > 0.0)) {
		/* no shear, inside the cell: first_upcross's linear case, inline
		 * (a call per face was ~2 % of a collision at nu = 0.8) */
		up = B > 0.0 ? -c0 / B : INFINITY;
		dn = -B > 0.0 ? -c1 / -B : INFINITY;
	} else {
		up = first_upcross(A, B, c0);
		dn = first_upcross(-A, -B, c1);
	}
	double ylo = -0.5 + row * e->hrow;
	double uy = d->y - ylo;
	double yu = INFINITY, yd = INFINITY;
	if (d->vy > 0.0) {
		yu = (e->hrow - uy) / d->vy;
		if (yu < 0.0) yu = 0.0;
	} else if (d->vy < 0.0) {
		yd = uy / -d->vy;
		if (yd < 0.0) yd = 0.0;
	}
	double best = up;
	int kind = 0;
	if (dn < best) { best = dn; kind = 1; }
	if (yu < best) { best = yu; kind = 2; }
	if (yd < best) { best = yd; kind = 3; }
	int32_t nc = col, nr = row, wrap = 0;
	switch (kind) {
	case 0: nc = col + 1 == e->ncol ? 0 : col + 1; break;
	case 1: nc = col == 0 ? e->ncol - 1 : col - 1; break;
	case 2: if (row + 1 == e->nrow) { nr = 0; wrap = 1; } else nr = row + 1; break;
	case 3: if (row == 0) { nr = e->nrow - 1; wrap = -1; } else nr = row - 1; break;
	}
	*ret_cell = cell_index(e, nc, nr);
	*ret_wrap = wrap;
	return d->t + best;
#endif
}

/* ---------------------------------------------- kept crossings (e->xo) */

static inline uint32_t xo_hash(int32_t i, int32_t cap)
{
	return ((uint32_t)i * 2654435761u) & (uint32_t)(cap - 1);
}

static xover *xo_find(const gf_engine *e, int32_t i)
{
	for (uint32_t h = xo_hash(i, e->xo_cap);; h = (h + 1) & (uint32_t)(e->xo_cap - 1))
		if (!e->xo[h].used || e->xo[h].i == i)
			return &e->xo[h];
}

/* Disk i's next crossing: kept, or from its position and cell. */
__attribute__((always_inline))
static inline double crossing_of(const gf_engine *e, int32_t i, int32_t *cell, int32_t *wrap)
{
	if (__builtin_expect(e->d[i].flags & DF_XO, 0)) {
		const xover *x = xo_find(e, i);
		*cell = x->cell;
		*wrap = x->wrap;
		return x->t;
	}
	return crossing_time(e, &e->p[i], e->d[i].cell, cell, wrap);
}

/* Disk i's position and cell changed together with its crossing (a
 * collision, a crossing): a kept crossing no longer applies. */
static inline void crossing_refresh(gf_engine *e, int32_t i)
{
	if (__builtin_expect(e->d[i].flags & DF_XO, 0))
		xo_del(e, i);
}

#endif
