/* engine.c - event-driven dynamics of inelastic hard disks under Lees-Edwards shear.
 *
 * One pending event per disk (its next collision, cell crossing or, in the
 * all-pairs mode of tiny boxes, a re-prediction horizon) in an indexed heap;
 * stale collision events are recognised by the partner's collision counter.
 * Cells are kept in the sheared frame s = x - tau y, so a disk carried by
 * the flow never crosses cells; once per unit strain the tilt tau wraps from
 * +1/2 to -1/2, all disks are synchronised, times are re-based and the
 * cells re-mapped.  See engine_impl.h for the invariants.
 */
#include <errno.h>
#include <stddef.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef __GLIBC__
#include <malloc.h>   /* malloc_trim */
#endif

#include <gsl/gsl_errno.h>
#include "engine_impl.h"
#include "collide.h"
#include "lees_edwards.h"
#include "bigmem.h"

/* The prediction's candidate scan in AVX2, chosen at run time (scan_avx2);
 * the crossing roots in SSE2 (first_upcross2), part of every x86-64. */
#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define GF_HAVE_AVX2 1
#else
#define GF_HAVE_AVX2 0
#endif
#if defined(__SSE2__)
#include <emmintrin.h>
#define GF_HAVE_SSE2 1
#else
#define GF_HAVE_SSE2 0
#endif

#define SHEAR_CELL_FACTOR 1.1181   /* > sqrt(1 + 1/4): contact span in s at |tau| <= 1/2 */
#define CELLS_PER_DISK 128         /* at most this many cells per disk (cell_geometry) */
#define OVERLAP_TOL 2e-9           /* relative in d^2: d < sigma (1 - 1e-9) is an error */
#define PREFETCH_N 100000         /* prefetch candidates' records above this many disks */
#define COLLAPSE_RATIO 1e-7        /* a window of collisions this much faster than usual */

static inline double tau_at(const gf_engine *e, double t) { return e->gamma * t; }

/* The absolute time of local time 0: epoch / gamma under shear, else the
 * re-based origin.  Kept in abs0 (origin_refresh after every change of
 * epoch, base or gamma): the division is not paid per event. */
static void origin_refresh(gf_engine *e)
{
	e->abs0 = e->gamma > 0 ? (double)e->epoch / e->gamma : e->base;
}

double engine_abs_time(const gf_engine *e, double t)
{
	return e->abs0 + t;
}

static void fail(gf_engine *e, int code, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static void fail(gf_engine *e, int code, const char *fmt, ...)
{
	if (e->failed)
		return;
	va_list ap;
	va_start(ap, fmt);
	vsnprintf(e->err, sizeof(e->err), fmt, ap);
	va_end(ap);
	e->failed = code;
}

/* ------------------------------------------------------------------ cells */

static inline int32_t cell_index(const gf_engine *e, int32_t col, int32_t row)
{
	return col + e->ncol * row;
}

static int cells_grow(gf_engine *e);

/* Cells hold up to CELL_CAP disk indices in a small array: a cell is at most
 * 1.4 x 1.25 sigma, which four disks can't be packed beyond (split it in
 * 2 x 2 parts, each with a diagonal below sigma); more means an overlap.
 * Cells of a capped grid (cell_geometry) are larger: there a full cell
 * gets more room for all (cells_grow). */
static void cell_insert(gf_engine *e, int32_t i, int32_t c)
{
	e->d[i].cell = c;
	int32_t k = e->cnt[c];
	if (k >= e->ccap && (!e->capped || cells_grow(e) < 0)) {
		if (e->capped)   /* 255 disks in a cell of a dilute scene, or out of memory */
			fail(e, GF_EOVERLAP, "cell %d of the dilute grid cannot hold more than %d disks (disk "
			     "%d joining) at t = %.12g", c, e->ccap, i, engine_abs_time(e, e->now));
		else
			fail(e, GF_EOVERLAP, "cell %d would hold more than %d disks (disk %d joining): disks "
			     "overlap at t = %.12g", c, CELL_CAP, i, engine_abs_time(e, e->now));
		return;
	}
	e->cellv[(size_t)c * e->ccap + k] = i;
	e->cnt[c] = (uint8_t)(k + 1);
}

static void cell_remove(gf_engine *e, int32_t i)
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

static void cells_clear(gf_engine *e)
{
	memset(e->cnt, 0, (size_t)e->ncol * (size_t)e->nrow);
}

static int cells_alloc(gf_engine *e)
{
	free(e->cellv);
	free(e->cnt);
	free(e->cand);
	e->cand = NULL;
	e->ccap = CELL_CAP;
	size_t nc = (size_t)e->ncol * (size_t)e->nrow;
	e->cellv = big_alloc(sizeof(*e->cellv) * nc * CELL_CAP);
	e->cnt = calloc(nc, 1);
	return e->cellv && e->cnt ? 0 : -ENOMEM;
}

/* A cell of a capped grid is full: twice the room in every cell (at most
 * 255, the counts are bytes), the disks kept in their cells and order. */
static int cells_grow(gf_engine *e)
{
	int32_t cap = e->ccap * 2 > 255 ? 255 : e->ccap * 2;
	size_t nc = (size_t)e->ncol * (size_t)e->nrow;
	if (cap <= e->ccap)
		return -ENOSPC;
	int32_t *v = big_alloc(sizeof(*v) * nc * (size_t)cap);
	int32_t *cand = malloc(sizeof(*cand) * (size_t)(9 * cap + CELL_CAP));
	if (!v || !cand) {
		free(v);
		free(cand);
		return -ENOMEM;
	}
	for (size_t c = 0; c < nc; c++)
		memcpy(&v[c * (size_t)cap], &e->cellv[c * (size_t)e->ccap], sizeof(*v) * e->cnt[c]);
	free(e->cellv);
	free(e->cand);
	e->cellv = v;
	e->cand = cand;
	e->ccap = cap;
	return 0;
}

static int32_t cell_of_position(const gf_engine *e, double x, double y, double tau)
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
/* first_upcross for the two s faces of crossing_time at once, f = a u^2 +
 * b u + c with (a, b, c) = (A, B, c0) and (-A, -B, c1), A != 0: the square
 * roots and divisions of both run side by side in one SSE2 register (they
 * are the latency of a crossing), the case analysis after them is
 * first_upcross's, so each result is bitwise what first_upcross returns. */
static inline void first_upcross2(double A, double B, double c0, double c1, double *r_up, double *r_dn)
{
	const __m128d a = _mm_set_pd(-A, A), b = _mm_set_pd(-B, B), c = _mm_set_pd(c1, c0);
	const __m128d sign = _mm_set1_pd(-0.0);
	__m128d D = _mm_sub_pd(_mm_mul_pd(b, b), _mm_mul_pd(_mm_mul_pd(_mm_set1_pd(4.0), a), c));
	__m128d sq = _mm_sqrt_pd(_mm_max_pd(D, _mm_setzero_pd()));
	__m128d cs = _mm_or_pd(_mm_andnot_pd(sign, sq), _mm_and_pd(sign, b));   /* copysign(sq, b) */
	__m128d q = _mm_mul_pd(_mm_set1_pd(-0.5), _mm_add_pd(b, cs));
	__m128d r1 = _mm_div_pd(q, a), r2 = _mm_div_pd(c, q);
	double vD[2], vr1[2], vr2[2], vq[2], vc[2] = { c0, c1 }, va[2] = { A, -A };
	_mm_storeu_pd(vD, D); _mm_storeu_pd(vr1, r1); _mm_storeu_pd(vr2, r2); _mm_storeu_pd(vq, q);
	double out[2];
	for (int k = 0; k < 2; k++) {
		if (vc[k] > 0.0 || vD[k] < 0.0) {   /* the rare cases: as first_upcross */
			out[k] = first_upcross(va[k], k ? -B : B, vc[k]);
			continue;
		}
		double x1 = vr1[k], x2 = vq[k] != 0.0 ? vr2[k] : 0.0;
		if (x1 > x2) { double t = x1; x1 = x2; x2 = t; }
		if (va[k] > 0.0)
			out[k] = x2 > 0.0 ? x2 : 0.0;
		else
			out[k] = x1 >= 0.0 ? x1 : INFINITY;
	}
	*r_up = out[0];
	*r_dn = out[1];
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
	double up, dn;
#if GF_HAVE_SSE2
	if (A != 0.0)
		first_upcross2(A, B, us - e->wcol, -us, &up, &dn);
	else
#endif
	{
		up = first_upcross(A, B, us - e->wcol);
		dn = first_upcross(-A, -B, -us);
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

static int xo_grow(gf_engine *e)
{
	int32_t cap = e->xo_cap ? 2 * e->xo_cap : 64;
	xover *old = e->xo, *nw = calloc((size_t)cap, sizeof(*nw));
	if (!nw)
		return -ENOMEM;
	int32_t ocap = e->xo_cap;
	e->xo = nw;
	e->xo_cap = cap;
	for (int32_t k = 0; k < ocap; k++)
		if (old[k].used)
			*xo_find(e, old[k].i) = old[k];
	free(old);
	return 0;
}

/* Keep crossing (t, cell, wrap) for disk i. */
static void xo_put(gf_engine *e, int32_t i, double t, int32_t cell, int32_t wrap)
{
	if (2 * (e->xo_n + 1) > e->xo_cap && xo_grow(e) < 0) {
		fail(e, ENOMEM, "out of memory for the kept crossings (%d)", e->xo_n);
		return;
	}
	xover *x = xo_find(e, i);
	if (!x->used)
		e->xo_n++;
	*x = (xover){ t, i, cell, wrap, 1 };
	e->d[i].flags |= DF_XO;
}

/* Forget disk i's kept crossing (linear probing: shift the cluster back). */
static void xo_del(gf_engine *e, int32_t i)
{
	xover *x = xo_find(e, i);
	e->d[i].flags &= (uint8_t)~DF_XO;
	if (!x->used)
		return;
	uint32_t m = (uint32_t)(e->xo_cap - 1), h = (uint32_t)(x - e->xo);
	e->xo[h].used = 0;
	e->xo_n--;
	for (uint32_t k = (h + 1) & m; e->xo[k].used; k = (k + 1) & m) {
		uint32_t home = xo_hash(e->xo[k].i, e->xo_cap);
		/* entry k may move to the hole h if its home is not in (h, k] */
		if (((k - home) & m) >= ((k - h) & m)) {
			e->xo[h] = e->xo[k];
			e->xo[k].used = 0;
			h = k;
		}
	}
}

static void xo_clear(gf_engine *e)
{
	for (int32_t i = 0; i < e->n; i++)
		e->d[i].flags &= (uint8_t)~DF_XO;
	if (e->xo)
		memset(e->xo, 0, sizeof(*e->xo) * (size_t)e->xo_cap);
	e->xo_n = 0;
}

/* Disk i's next crossing: kept, or from its position and cell. */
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

/* Disk i is about to move on without a new crossing (a collision refused
 * by round-off): keep the crossing of where it is now. */
static void crossing_keep(gf_engine *e, int32_t i, const gf_pos *was)
{
	if (e->small || (e->d[i].flags & DF_XO))
		return;
	int32_t cell, wrap;
	double t = crossing_time(e, was, e->d[i].cell, &cell, &wrap);
	xo_put(e, i, t, cell, wrap);
}

/* ------------------------------------------------------------- prediction */

/* Collision time of the pair (i, j) after t_now for the image given by the
 * separation (dx, dy) and relative velocity (wx, wy) at t_now. */
static inline double contact_time(gf_engine *e, double dx, double dy, double wx, double wy,
				  double t_now, int32_t i, int32_t j)
{
	double b = dx * wx + dy * wy;
	if (b >= 0.0)
		return INFINITY;
	double c = dx * dx + dy * dy - e->sigma2;
	if (c < 0.0) {
		if (c < -OVERLAP_TOL * e->sigma2)
			fail(e, GF_EOVERLAP,
			     "disks %d and %d overlap: distance %.12g sigma at t = %.12g (collision %llu)",
			     e->d[i].id, e->d[j].id, sqrt(dx * dx + dy * dy) / e->sigma, engine_abs_time(e, t_now),
			     (unsigned long long)e->ncollisions);
		return t_now;
	}
	double a = wx * wx + wy * wy;
	double D = b * b - a * c;
	if (D <= 0.0)
		return INFINITY;
	return t_now + c / (-b + sqrt(D));
}

static inline void pair_at(const gf_pos *di, const gf_pos *dj, double t_now,
			   double *dx, double *dy, double *wx, double *wy)
{
	double ti = t_now - di->t, tj = t_now - dj->t;
	*dx = (dj->x + dj->vx * tj) - (di->x + di->vx * ti);
	*dy = (dj->y + dj->vy * tj) - (di->y + di->vy * ti);
	*wx = dj->vx - di->vx;
	*wy = dj->vy - di->vy;
}

/* Small mode: the image of j nearest to i (separation and relative velocity). */
static void nearest_image(const gf_engine *e, double tau, double *dx, double *dy, double *wx)
{
	double k = floor(*dy + 0.5);
	*dy -= k;
	*dx -= k * tau;
	*wx -= k * e->gamma;
	*dx -= floor(*dx + 0.5);
	double best = (*dx) * (*dx) + (*dy) * (*dy);
	double bx = *dx, by = *dy, bw = *wx;
	for (int my = -1; my <= 1; my++)
		for (int mx = -1; mx <= 1; mx++) {
			double ex = *dx + mx + my * tau, ey = *dy + my;
			double r = ex * ex + ey * ey;
			if (r < best) { best = r; bx = ex; by = ey; bw = *wx + my * e->gamma; }
		}
	*dx = bx; *dy = by; *wx = bw;
}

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
 * A root is needed when the pair approaches (b < 0) and its time, which is
 * at least c2 / (-2 b) after t_now since sqrt(D) <= -b, could beat the best
 * so far (with the best infinite and b = 0 the product is NaN: not taken).
 * Disk i is among the candidates with exactly zero separation and b = 0. */
static void scan_scalar(gf_engine *e, int32_t i, const int32_t *cand, int32_t nc,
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
		if ((bb < 0.0) & (c2 * (1.0 - 1e-9) <= -2.0 * bb * (p->best - t_now)) &
		    ((D > 0.0) | (c2 < 0.0)))
			pick_offer(p, pair_root(e, dx, dy, wx, wy, bb, c2, D, t_now, i, j), j);
	}
}

#if GF_HAVE_AVX2
/* scan_scalar, four candidates at a time: the same operations in the same
 * order on each lane (IEEE arithmetic, no fused multiply-add), so every
 * value is bitwise what scan_scalar computes.  The four lanes are tested
 * against the best before them; a lane scan_scalar would have skipped after
 * a better time earlier in the group is offered and loses, so the pick is
 * the same.  cand must have room for 4 entries past nc (padded with i). */
__attribute__((target("avx2")))
static void scan_avx2(gf_engine *e, int32_t i, int32_t *cand, int32_t nc,
		      const double ref[4], double t_now, double tau, pick *p)
{
	_mm_storeu_si128((__m128i *)&cand[nc], _mm_set1_epi32(i));
	const double *bx = (const double *)((const char *)e->p + offsetof(gf_pos, x));
	const double *by = (const double *)((const char *)e->p + offsetof(gf_pos, y));
	const double *bvx = (const double *)((const char *)e->p + offsetof(gf_pos, vx));
	const double *bvy = (const double *)((const char *)e->p + offsetof(gf_pos, vy));
	const double *bt = (const double *)((const char *)e->p + offsetof(gf_pos, t));
	const __m256d xi = _mm256_set1_pd(ref[0]), yi = _mm256_set1_pd(ref[1]);
	const __m256d vxi = _mm256_set1_pd(ref[2]), vyi = _mm256_set1_pd(ref[3]);
	const __m256d tn = _mm256_set1_pd(t_now), vtau = _mm256_set1_pd(tau);
	const __m256d vg = _mm256_set1_pd(e->gamma), vs2 = _mm256_set1_pd(e->sigma2);
	const __m256d half = _mm256_set1_pd(0.5), mhalf = _mm256_set1_pd(-0.5);
	const __m256d one = _mm256_set1_pd(1.0), zero = _mm256_setzero_pd();
	const __m256d m2 = _mm256_set1_pd(-2.0), shrink = _mm256_set1_pd(1.0 - 1e-9);
	enum { STRIDE = sizeof(gf_pos) / sizeof(double) };
	_Static_assert(sizeof(gf_pos) % sizeof(double) == 0, "disk records in whole doubles");
	for (int32_t q = 0; q < nc; q += 4) {
		__m256i idx = _mm256_cvtepi32_epi64(_mm_loadu_si128((const __m128i *)&cand[q]));
		idx = _mm256_mul_epi32(idx, _mm256_set1_epi64x(STRIDE));
		__m256d x = _mm256_i64gather_pd(bx, idx, 8), y = _mm256_i64gather_pd(by, idx, 8);
		__m256d vx = _mm256_i64gather_pd(bvx, idx, 8), vy = _mm256_i64gather_pd(bvy, idx, 8);
		__m256d uj = _mm256_sub_pd(tn, _mm256_i64gather_pd(bt, idx, 8));
		__m256d dx = _mm256_sub_pd(_mm256_add_pd(x, _mm256_mul_pd(vx, uj)), xi);
		__m256d dy = _mm256_sub_pd(_mm256_add_pd(y, _mm256_mul_pd(vy, uj)), yi);
		__m256d wx = _mm256_sub_pd(vx, vxi), wy = _mm256_sub_pd(vy, vyi);
		__m256d ky = _mm256_sub_pd(_mm256_and_pd(_mm256_cmp_pd(dy, half, _CMP_GT_OQ), one),
					   _mm256_and_pd(_mm256_cmp_pd(dy, mhalf, _CMP_LT_OQ), one));
		dy = _mm256_sub_pd(dy, ky);
		dx = _mm256_sub_pd(dx, _mm256_mul_pd(ky, vtau));
		wx = _mm256_sub_pd(wx, _mm256_mul_pd(ky, vg));
		__m256d ds = _mm256_sub_pd(dx, _mm256_mul_pd(vtau, dy));
		__m256d kx = _mm256_sub_pd(_mm256_and_pd(_mm256_cmp_pd(ds, half, _CMP_GT_OQ), one),
					   _mm256_and_pd(_mm256_cmp_pd(ds, mhalf, _CMP_LT_OQ), one));
		dx = _mm256_sub_pd(dx, kx);
		__m256d bb = _mm256_add_pd(_mm256_mul_pd(dx, wx), _mm256_mul_pd(dy, wy));
		__m256d c2 = _mm256_sub_pd(_mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)), vs2);
		__m256d a = _mm256_add_pd(_mm256_mul_pd(wx, wx), _mm256_mul_pd(wy, wy));
		__m256d D = _mm256_sub_pd(_mm256_mul_pd(bb, bb), _mm256_mul_pd(a, c2));
		__m256d lim = _mm256_mul_pd(_mm256_mul_pd(m2, bb), _mm256_set1_pd(p->best - t_now));
		__m256d take = _mm256_and_pd(
			_mm256_and_pd(_mm256_cmp_pd(bb, zero, _CMP_LT_OQ),
				      _mm256_cmp_pd(_mm256_mul_pd(c2, shrink), lim, _CMP_LE_OQ)),
			_mm256_or_pd(_mm256_cmp_pd(D, zero, _CMP_GT_OQ), _mm256_cmp_pd(c2, zero, _CMP_LT_OQ)));
		int bits = _mm256_movemask_pd(take);
		if (__builtin_expect(bits == 0, 1))
			continue;
		double ax[4], ay[4], awx[4], awy[4], ab[4], ac[4], aD[4];
		_mm256_storeu_pd(ax, dx); _mm256_storeu_pd(ay, dy);
		_mm256_storeu_pd(awx, wx); _mm256_storeu_pd(awy, wy);
		_mm256_storeu_pd(ab, bb); _mm256_storeu_pd(ac, c2); _mm256_storeu_pd(aD, D);
		for (; bits; bits &= bits - 1) {
			int l = __builtin_ctz((unsigned)bits);
			int32_t j = cand[q + l];
			pick_offer(p, pair_root(e, ax[l], ay[l], awx[l], awy[l], ab[l], ac[l], aD[l], t_now, i, j), j);
		}
	}
}
#endif

/* Compute disk i's next event from time e->now; returns its time. */
static double predict(gf_engine *e, int32_t i)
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
		best = crossing_of(e, i, &partner, &wrap);
		if (best < t_now)
			best = t_now;
		type = EV_CROSS;
		/* disk i at t_now, once */
		double ui = t_now - di->t;
		double xi = di->x + di->vx * ui, yi = di->y + di->vy * ui, vxi = di->vx, vyi = di->vy;
		/* gather the candidates of the 3 x 3 cells without branching on the
		 * counts: each cell's whole array is copied, the count says how much
		 * of it is kept */
		int32_t own[9 * CELL_CAP + CELL_CAP], nc = 0, nb[9];   /* room for 4 past the end */
		int32_t *cand = own;
		neighbour_cells(e, dd->cell, nb);
		const int32_t *cellv = e->cellv;
		const uint8_t *cnt = e->cnt;
		if (e->ccap == CELL_CAP) {
#pragma GCC unroll 9
			for (int k = 0; k < 9; k++) {
				memcpy(&cand[nc], &cellv[(size_t)nb[k] * CELL_CAP], sizeof(int32_t) * CELL_CAP);
				nc += cnt[nb[k]];
			}
		} else {   /* a capped grid whose cells grew */
			cand = e->cand;
			for (int k = 0; k < 9; k++) {
				memcpy(&cand[nc], &cellv[(size_t)nb[k] * e->ccap], sizeof(int32_t) * cnt[nb[k]]);
				nc += cnt[nb[k]];
			}
		}
		pick pk = { best, type, partner };
		const double ref[4] = { xi, yi, vxi, vyi };
#if GF_HAVE_AVX2
		if (e->simd)
			scan_avx2(e, i, cand, nc, ref, t_now, tau, &pk);
		else
#endif
			scan_scalar(e, i, cand, nc, ref, t_now, tau, &pk);
		best = pk.best;
		type = pk.type;
		partner = pk.partner;
		if (type == EV_COLL)
			wrap = 0;
	}
	if (isnan(best))
		fail(e, GF_ENONFINITE, "disk %d got a non-finite event time at t = %.12g", i,
		     engine_abs_time(e, t_now));
	dd->ev_type = (int8_t)type;
	dd->ev_partner = partner;
	dd->ev_wrap = (int8_t)wrap;
	dd->ev_pcount = type == EV_COLL ? e->d[partner].ncoll : 0;
	return best;
}

static inline void repredict(gf_engine *e, int32_t i)
{
	calendar_update(&e->cal, i, predict(e, i));
}

/* --------------------------------------------------------------- motion */

static inline void disk_advance(gf_engine *e, gf_pos *d, double t)
{
	double u = t - d->t;
	d->x += d->vx * u;
	d->y += d->vy * u;
	d->t = t;
	if (e->small)
		le_wrap(&d->x, &d->y, &d->vx, tau_at(e, t), e->gamma);
	else
		d->x = le_wrap1(d->x);
}

/* Peculiar-velocity coordinates of a disk relative to local time 0. */
static inline double kin_a(const gf_engine *e, const gf_pos *d)
{
	return d->vx - e->gamma * (d->y - d->vy * d->t);
}

static void sums_recompute(gf_engine *e)
{
	double A1 = 0, B1 = 0, A2 = 0, AB = 0, B2 = 0;
	for (int32_t i = 0; i < e->n; i++) {
		double a = kin_a(e, &e->p[i]), b = e->p[i].vy;
		A1 += a; B1 += b; A2 += a * a; AB += a * b; B2 += b * b;
	}
	e->sA1 = A1; e->sB1 = B1; e->sA2 = A2; e->sAB = AB; e->sB2 = B2;
}

/* Advance the time integrals of the accumulators to local time t. */
static void accum_integrate(gf_engine *e, double t)
{
	double t1 = e->acc_t;
	if (!(t > t1))
		return;
	double dt = t - t1;
	if (e->acc & GF_ACC_KINETIC) {
		double g = e->gamma, d2 = t * t - t1 * t1, d3 = t * t * t - t1 * t1 * t1;
		e->A.kin[0] += e->sA2 * dt - g * e->sAB * d2 + g * g * e->sB2 * d3 / 3.0;
		e->A.kin[1] += e->sAB * dt - 0.5 * g * e->sB2 * d2;
		e->A.kin[2] += e->sB2 * dt;
	}
	e->A.duration += dt;
	e->acc_t = t;
}

/* ----------------------------------------------------------- the events */

static void collide(gf_engine *e, int32_t i, int32_t j, double t)
{
	gf_disk *di = &e->d[i], *dj = &e->d[j];
	gf_pos *pi = &e->p[i], *pj = &e->p[j];
	const gf_pos wi = *pi, wj = *pj;   /* for crossing_keep */
	disk_advance(e, pi, t);
	disk_advance(e, pj, t);
	double tau = tau_at(e, t);
	double dx = pj->x - pi->x, dy = pj->y - pi->y;
	double wx = pj->vx - pi->vx, wy = pj->vy - pi->vy;
	if (e->small)
		nearest_image(e, tau, &dx, &dy, &wx);
	else
		le_min_image(&dx, &dy, &wx, tau, e->gamma);

	double ea = e->e;
	int tc = 0;
	if (e->tc > 0.0 && e->e < 1.0 && (t - di->t_last < e->tc || t - dj->t_last < e->tc)) {
		ea = 1.0;
		tc = 1;
	}
	double ai = kin_a(e, pi), bi = pi->vy, aj = kin_a(e, pj), bj = pj->vy;
	accum_integrate(e, t);
	collide_result r;
	if (collide_pair(dx, dy, wx, wy, ea, &pi->vx, &pi->vy, &pj->vx, &pj->vy, &r) == 0) {
		if (!isfinite(r.J))
			fail(e, GF_ENONFINITE, "disks %d and %d got a non-finite impulse at t = %.12g",
			     di->id, dj->id, engine_abs_time(e, t));
		double ai2 = kin_a(e, pi), bi2 = pi->vy, aj2 = kin_a(e, pj), bj2 = pj->vy;
		e->sA1 += (ai2 - ai) + (aj2 - aj);
		e->sB1 += (bi2 - bi) + (bj2 - bj);
		e->sA2 += (ai2 * ai2 - ai * ai) + (aj2 * aj2 - aj * aj);
		e->sAB += (ai2 * bi2 - ai * bi) + (aj2 * bj2 - aj * bj);
		e->sB2 += (bi2 * bi2 - bi * bi) + (bj2 * bj2 - bj * bj);
		e->A.collisions++;
		e->A.diss += r.dE;
		e->A.tc_elastic += (uint64_t)tc;
		e->ntc += (uint64_t)tc;
		di->t_last = dj->t_last = t;
		di->ncoll++;
		dj->ncoll++;
		e->ncollisions++;
		e->last_i = di->id;
		e->last_j = dj->id;
		e->last_t = engine_abs_time(e, t);
		if (e->nobs) {
			/* the observers' view: the event, nothing of the engine */
			r.t = e->last_t;
			r.i = di->id;
			r.j = dj->id;
			r.tc = tc;
			for (int k = 0; k < e->nobs; k++)
				e->obs[k].fn(e->obs[k].ctx, &r);
		}
		crossing_refresh(e, i);
		crossing_refresh(e, j);
	} else {
		crossing_keep(e, i, &wi);
		crossing_keep(e, j, &wj);
	}
	repredict(e, i);
	repredict(e, j);
}

static void cross(gf_engine *e, int32_t i, double t)
{
	gf_disk *d = &e->d[i];
	gf_pos *p = &e->p[i];
	disk_advance(e, p, t);
	if (d->ev_wrap) {
		double k = d->ev_wrap;
		p->y -= k;
		p->x = le_wrap1(p->x - k * tau_at(e, t));
		p->vx -= k * e->gamma;
	}
	cell_remove(e, i);
	cell_insert(e, i, d->ev_partner);
	crossing_refresh(e, i);
	repredict(e, i);
}

/* Re-sort disk storage by cell (row-major), so that neighbours in space are
 * neighbours in memory: a counting sort into perm, then an in-place cycle
 * permutation of the records.  Only at synchronisation points, where every
 * event is predicted afresh afterwards, so no stored index survives it. */
static int cell_key_cmp(const void *a, const void *b)
{
	const int32_t *p = a, *q = b;   /* (cell, index) pairs */
	return p[0] != q[0] ? (p[0] > q[0]) - (p[0] < q[0]) : (p[1] > q[1]) - (p[1] < q[1]);
}

/* Far more cells than disks (dilute scenes: at nu = 1e-5 about 10^5 per
 * disk): the order of the counting sort, by (cell, index), from a sort of
 * the disks, so a rebuild costs O(N log N) and not O(cells). */
static int sparse_cells(const gf_engine *e)
{
	return (int64_t)e->ncol * e->nrow > 8 * (int64_t)e->n;
}

static void perm_by_sort(gf_engine *e, int32_t *perm, int32_t *key)
{
	int32_t n = e->n;
	for (int32_t i = 0; i < n; i++) {
		key[2 * i] = e->d[i].cell;
		key[2 * i + 1] = i;
	}
	qsort(key, (size_t)n, 2 * sizeof(*key), cell_key_cmp);
	for (int32_t k = 0; k < n; k++)
		perm[k] = key[2 * k + 1];
}

/* The scratch of the sort (perm, and the counting sort's starts or the
 * sorted keys) lives in the cell arrays, which engine_rebuild refills right
 * after: a temporary as large as the cells, freed again, would stay in the
 * process (malloc keeps it) and count ~10 bytes per disk.  A separate
 * allocation only when the cells are too few for it. */
static void resort_by_cell(gf_engine *e)
{
	int32_t ncell = e->ncol * e->nrow, n = e->n;
	int sparse = sparse_cells(e);
	size_t need = (size_t)n + (sparse ? 2 * (size_t)n : (size_t)ncell + 1);
	size_t have = (size_t)ncell * CELL_CAP;
	int32_t *scratch = need <= have ? e->cellv : malloc(sizeof(*scratch) * need);
	if (!scratch)   /* no memory: keep the order, lose nothing */
		return;
	int32_t *perm = scratch, *rest = scratch + n;
	if (sparse) {
		perm_by_sort(e, perm, rest);
		goto apply;
	}
	int32_t *start = rest;
	memset(start, 0, sizeof(*start) * ((size_t)ncell + 1));
	for (int32_t i = 0; i < n; i++)
		start[e->d[i].cell + 1]++;
	for (int32_t c = 0; c < ncell; c++)
		start[c + 1] += start[c];
	for (int32_t i = 0; i < n; i++)
		perm[start[e->d[i].cell]++] = i;   /* perm[new] = old */
apply:
	/* apply: record at new position k comes from old position perm[k] */
	for (int32_t k = 0; k < n; k++) {
		if (perm[k] < 0 || perm[k] == k)
			continue;
		gf_disk tmp = e->d[k];
		gf_pos ptmp = e->p[k];
		int32_t dst = k;
		for (;;) {
			int32_t src = perm[dst];
			perm[dst] = -1;
			if (src == k) {
				e->d[dst] = tmp;
				e->p[dst] = ptmp;
				break;
			}
			e->d[dst] = e->d[src];
			e->p[dst] = e->p[src];
			dst = src;
		}
	}
	if (scratch != e->cellv)
		free(scratch);
}

/* Cells from positions, kinetic sums, every disk's event, the epoch event. */
void engine_rebuild(gf_engine *e)
{
	double tau = tau_at(e, e->now);
	int32_t ncell = e->ncol * e->nrow;
	int sparse = !e->small && sparse_cells(e);
	if (sparse)   /* every occupied cell is some disk's: empty those, not all */
		for (int32_t i = 0; i < e->n; i++)
			if (e->d[i].cell >= 0 && e->d[i].cell < ncell)
				e->cnt[e->d[i].cell] = 0;
	if (!e->small) {
		for (int32_t i = 0; i < e->n; i++) {
			gf_pos *p = &e->p[i];
			le_wrap(&p->x, &p->y, &p->vx, tau, e->gamma);
			e->d[i].cell = cell_of_position(e, p->x, p->y, tau);
		}
		xo_clear(e);   /* every crossing from the positions now */
		resort_by_cell(e);
		if (!sparse)
			cells_clear(e);
		for (int32_t i = 0; i < e->n; i++)
			cell_insert(e, i, e->d[i].cell);
	}
	sums_recompute(e);
	for (int32_t i = 0; i < e->n; i++)
		calendar_set(&e->cal, i, predict(e, i));
	calendar_set(&e->cal, e->n, e->gamma > 0 ? e->epoch_half : INFINITY);
	calendar_heapify(&e->cal);
	e->since_rebase = 0;
}

/* Synchronise every disk at local time t, then shift all times by -shift. */
static void sync_and_shift(gf_engine *e, double t, double shift)
{
	accum_integrate(e, t);
	for (int32_t i = 0; i < e->n; i++) {
		gf_pos *d = &e->p[i];
		double u = t - d->t;
		d->x += d->vx * u;
		d->y += d->vy * u;
		d->t = t - shift;
		e->d[i].t_last -= shift;
	}
	e->now = t - shift;
	e->acc_t = e->now;
}

/* Bring every disk to the current time and predict all events afresh. */
void engine_resync(gf_engine *e)
{
	sync_and_shift(e, e->now, 0.0);
	engine_rebuild(e);
}

/* End of a shear epoch: tau wraps from +1/2 to -1/2. */
static void epoch_end(gf_engine *e)
{
	double t = e->epoch_half;
	sync_and_shift(e, t, 2.0 * e->epoch_half);
	e->epoch++;
	origin_refresh(e);
	engine_rebuild(e);
}

/* Without shear: re-base local time to 0 at the last event. */
static void rebase_noshear(gf_engine *e)
{
	double t = e->now;
	sync_and_shift(e, t, t);
	/* compensated sum keeps base exact enough for 10^10 collisions */
	double y = t - e->base_c;
	double s = e->base + y;
	e->base_c = (s - e->base) - y;
	e->base = s;
	origin_refresh(e);
	engine_rebuild(e);
}

static void collapse_check(gf_engine *e)
{
	if (++e->win_count < e->win_len)
		return;
	double t = engine_abs_time(e, e->now);
	double dur = t - e->win_start;
	if (!(dur > 0.0) || (e->win_avg > 0.0 && dur < COLLAPSE_RATIO * e->win_avg))
		fail(e, GF_ECOLLAPSE,
		     "inelastic collapse: the last %llu collisions took %.3g time units against %.3g "
		     "usually (at t = %.12g, collision %llu, last pair %lld-%lld); the TC model "
		     "(collisions.tc_time) did not prevent it",
		     (unsigned long long)e->win_len, dur, e->win_avg, t,
		     (unsigned long long)e->ncollisions, (long long)e->last_i, (long long)e->last_j);
	e->win_avg = e->win_avg > 0.0 ? 0.9 * e->win_avg + 0.1 * dur : dur;
	e->win_start = t;
	e->win_count = 0;
}

int engine_run(gf_engine *e, uint64_t max_collisions, double max_time)
{
	if (e->failed)
		return -e->failed;
	uint64_t target = max_collisions > UINT64_MAX - e->ncollisions ? UINT64_MAX
			  : e->ncollisions + max_collisions;
	/* events without a collision: crossings and stale pops are a few per
	 * collision; this many in a row means the dynamics is stuck */
	uint64_t idle = 0, idle_max = 1000 * (uint64_t)e->n + 1000000;
	while (e->ncollisions < target) {
		if (++idle > idle_max) {
			fail(e, GF_ECOLLAPSE, "no progress: %llu events without a collision at t = %.12g "
			     "(collision %llu); the dynamics is stuck", (unsigned long long)idle,
			     engine_abs_time(e, e->now), (unsigned long long)e->ncollisions);
			break;
		}
		int32_t id = calendar_top(&e->cal);
		double t = calendar_top_time(&e->cal);
		if (!(t < INFINITY)) {
			if (isnan(t))
				fail(e, GF_ENONFINITE, "the calendar holds a non-finite time after collision %llu",
				     (unsigned long long)e->ncollisions);
			break;  /* nothing will ever happen */
		}
		if (max_time < INFINITY && engine_abs_time(e, t) > max_time)
			break;
		if (t < e->now)
			t = e->now;
		e->now = t;
		e->nevents++;
		if (id == e->n) {
			epoch_end(e);
			continue;
		}
		gf_disk *d = &e->d[id];
		if (e->prefetch) {
			/* the next event is most likely the second in the calendar now:
			 * fetch its record while this one is handled */
			int32_t nx = calendar_second(&e->cal);
			if (nx >= 0 && nx < e->n) {
				__builtin_prefetch(&e->d[nx]);
				__builtin_prefetch(&e->p[nx]);
			}
			calendar_prefetch_step(&e->cal);
		}
		switch (d->ev_type) {
		case EV_COLL: {
			int32_t j = d->ev_partner;
			if (e->d[j].ncoll != d->ev_pcount) {
				repredict(e, id);
				break;
			}
			uint64_t before = e->ncollisions;
			collide(e, id, j, t);
			if (e->ncollisions != before) {
				idle = 0;
				collapse_check(e);
				if (e->gamma == 0.0 && ++e->since_rebase >= e->rebase_every)
					rebase_noshear(e);
			}
			break;
		}
		case EV_CROSS:
			cross(e, id, t);
			break;
		case EV_HORIZON:
			disk_advance(e, &e->p[id], t);
			repredict(e, id);
			break;
		default:
			repredict(e, id);
			break;
		}
		if (e->failed)
			return -e->failed;
	}
	return e->failed ? -e->failed : 0;
}

/* ------------------------------------------------------------ public API */

/* Cells at least f sigma wide and sigma high, as small as that allows, but
 * at most CELLS_PER_DISK per disk: at nu = 1e-5 the sigma-sized grid has
 * pi / (4 f nu) ~ 7e4 cells per disk (1.2 GB and seconds to build at
 * N = 1024, and ~10^4 crossings per collision).  The cap binds below
 * nu = pi / (4 f CELLS_PER_DISK) = 0.0055 (0.0061 without shear); larger
 * cells find the same neighbours, they only hold more disks (cells_grow). */
static void cell_geometry(gf_engine *e)
{
	double f = e->gamma > 0 ? SHEAR_CELL_FACTOR : 1.0;
	e->ncol = (int32_t)floor(1.0 / (f * e->sigma) * (1.0 - 1e-12));
	e->nrow = (int32_t)floor(1.0 / e->sigma * (1.0 - 1e-12));
	double cells = (double)e->ncol * e->nrow, most = (double)CELLS_PER_DISK * e->n;
	e->capped = cells > most;
	if (e->capped) {
		double s = sqrt(most / cells);
		e->ncol = (int32_t)floor(e->ncol * s);
		e->nrow = (int32_t)floor(e->nrow * s);
	}
	if (e->ncol < 1) e->ncol = 1;
	if (e->nrow < 1) e->nrow = 1;
	e->wcol = 1.0 / e->ncol;
	e->inv_ncol = 1.0 / e->ncol;
	e->hrow = 1.0 / e->nrow;
	e->small = e->cfg.force_small || e->ncol < 4 || e->nrow < 4;
}

/* Set the dynamics in force (restitution, shear) and rebuild from a
 * synchronous state at local time 0. */
static int engine_configure(gf_engine *e, double restitution, double gamma)
{
	e->e = restitution;
	e->gamma = gamma;
	origin_refresh(e);
	e->epoch_half = gamma > 0 ? 0.5 / gamma : INFINITY;
	cell_geometry(e);
	if (!e->small && cells_alloc(e) < 0)
		return -ENOMEM;
	engine_rebuild(e);
	return 0;
}

static void reset_clock(gf_engine *e)
{
	for (int32_t i = 0; i < e->n; i++) {
		e->p[i].t = 0.0;
		e->d[i].t_last = -INFINITY;
		e->d[i].ncoll = 0;
	}
	e->now = 0.0;
	e->epoch = 0;
	e->base = e->base_c = 0.0;
	origin_refresh(e);
	e->ncollisions = e->nevents = e->ntc = 0;
	e->last_i = e->last_j = -1;
	e->last_t = NAN;
	e->win_count = 0;
	e->win_start = 0.0;
	e->win_avg = 0.0;
	e->acc_t = 0.0;
	memset(&e->A, 0, sizeof(e->A));
}

int engine_set_simd(gf_engine *e, int on)
{
#if GF_HAVE_AVX2
	__builtin_cpu_init();
	e->simd = on && __builtin_cpu_supports("avx2");
#else
	e->simd = 0;
#endif
	return e->simd;
}

/* Allocate an engine for cfg with no state yet. */
gf_engine *engine_alloc(const gf_engine_config *cfg)
{
	gf_engine *e = calloc(1, sizeof(*e));
	if (!e)
		return NULL;
	e->cfg = *cfg;
	e->n = (int32_t)cfg->n;
	e->sigma = sqrt(4.0 * cfg->area_fraction / (M_PI * (double)cfg->n));
	e->sigma2 = e->sigma * e->sigma;
	e->tc = cfg->tc_time;
	e->acc = cfg->acc_flags;
	e->win_len = (uint64_t)(e->n > 1000 ? e->n : 1000);
	e->rebase_every = 10 * (uint64_t)e->n;
	engine_set_simd(e, 1);
	e->prefetch = e->n > PREFETCH_N;
	e->d = big_alloc(sizeof(*e->d) * (size_t)e->n);
	e->p = big_alloc(sizeof(*e->p) * (size_t)e->n);
	if (e->d)
		memset(e->d, 0, sizeof(*e->d) * (size_t)e->n);
	if (e->p)
		memset(e->p, 0, sizeof(*e->p) * (size_t)e->n);
	/* GSL's default handler aborts on an error (here: gsl_rng_alloc out of
	 * memory); the library reports its errors itself */
	gsl_set_error_handler_off();
	e->rng = gsl_rng_alloc(gsl_rng_mt19937);
	if (e->d)
		for (int32_t i = 0; i < e->n; i++)
			e->d[i].id = i;
	if (!e->d || !e->p || !e->rng || calendar_init(&e->cal, e->n + 1) < 0)
		return gf_engine_free(e);
	gsl_rng_set(e->rng, (unsigned long)(cfg->seed ^ (cfg->seed >> 32)));
	return e;
}

int gf_engine_new(const gf_engine_config *cfg, gf_engine **ret, char *err, size_t errlen)
{
	int r;
	if (cfg->n < 2 || cfg->n > INT32_MAX - 1 || !(cfg->area_fraction > 0) ||
	    !(cfg->area_fraction < GF_CLOSE_PACKING) || !(cfg->restitution >= 0) ||
	    !(cfg->restitution <= 1) || !(cfg->shear_rate >= 0) || !(cfg->tc_time >= 0) ||
	    !(cfg->temperature > 0) || !isfinite(cfg->shear_rate)) {
		snprintf(err, errlen, "engine configuration out of range (N=%lld, nu=%g, e=%g, rate=%g, "
			 "tc=%g, T=%g)", (long long)cfg->n, cfg->area_fraction, cfg->restitution,
			 cfg->shear_rate, cfg->tc_time, cfg->temperature);
		return -EINVAL;
	}
	gf_engine *e = engine_alloc(cfg);
	if (!e) {
		snprintf(err, errlen, "out of memory for %lld disks", (long long)cfg->n);
		return -ENOMEM;
	}
	reset_clock(e);

	int lattice;
	r = init_positions(e, err, errlen);
	if (r < 0)
		goto fail;
	lattice = r;   /* 1 if the disks start on a lattice */
	if (lattice && cfg->melt > 0) {
		/* melt: elastic, unsheared, T0, then keep the fluctuations */
		init_velocities(e, cfg->temperature, 0.0);
		r = engine_configure(e, 1.0, 0.0);
		if (r < 0)
			goto oom;
		uint64_t m = (uint64_t)(cfg->melt * (double)e->n);
		r = engine_run(e, m, INFINITY);
		if (r < 0) {
			snprintf(err, errlen, "melting the initial lattice failed: %s", e->err);
			goto fail;
		}
		sync_and_shift(e, e->now, e->now);
		for (int32_t i = 0; i < e->n; i++)
			le_wrap(&e->p[i].x, &e->p[i].y, &e->p[i].vx, 0.0, 0.0);
		/* the melted state has the fluctuations; add the shear profile */
		init_velocities(e, cfg->temperature, -1.0);
		for (int32_t i = 0; i < e->n; i++)
			e->p[i].vx += cfg->shear_rate * e->p[i].y;
	} else {
		init_velocities(e, cfg->temperature, cfg->shear_rate);
	}
	reset_clock(e);
	r = engine_configure(e, cfg->restitution, cfg->shear_rate);
	if (r < 0)
		goto oom;
	if (e->failed) {
		snprintf(err, errlen, "initial state rejected: %s", e->err);
		r = -EDOM;
		goto fail;
	}
#ifdef __GLIBC__
	/* the start's temporaries (lattice sites, Monte Carlo cells: some 4 MB at
	 * N = 10^6) fall below malloc's raised mmap threshold and would stay in
	 * the process after their free: ~4 bytes per disk for nothing */
	malloc_trim(0);
#endif
	*ret = e;
	return 0;
oom:
	snprintf(err, errlen, "out of memory for the cells of %lld disks", (long long)cfg->n);
fail:
	gf_engine_free(e);
	return r;
}

gf_engine *gf_engine_free(gf_engine *e)
{
	if (!e)
		return NULL;
	calendar_done(&e->cal);
	if (e->rng)
		gsl_rng_free(e->rng);
	free(e->cellv);
	free(e->cnt);
	free(e->xo);
	free(e->p);
	free(e->cand);
	free(e->d);
	free(e);
	return NULL;
}

int gf_engine_advance(gf_engine *e, uint64_t max_collisions, double max_time)
{
	return engine_run(e, max_collisions, max_time);
}

const char *gf_engine_error(const gf_engine *e) { return e->err; }
int64_t gf_engine_n(const gf_engine *e) { return e->n; }
double gf_engine_sigma(const gf_engine *e) { return e->sigma; }
double gf_engine_time(const gf_engine *e) { return engine_abs_time(e, e->now); }
double gf_engine_time_origin(const gf_engine *e) { return e->abs0; }
uint64_t gf_engine_collisions(const gf_engine *e) { return e->ncollisions; }
uint64_t gf_engine_events(const gf_engine *e) { return e->nevents; }
double gf_engine_next_time(const gf_engine *e)
{
	double t = calendar_top_time(&e->cal);
	return t < INFINITY ? engine_abs_time(e, t) : t;
}
uint64_t gf_engine_tc_count(const gf_engine *e) { return e->ntc; }
int gf_engine_small_mode(const gf_engine *e) { return e->small; }
void gf_engine_set_accum(gf_engine *e, unsigned acc_flags) { e->acc = acc_flags; }

int gf_engine_observe(gf_engine *e, gf_collision_fn fn, void *ctx)
{
	if (e->nobs >= GF_ENGINE_OBSERVERS)
		return -ENOSPC;
	e->obs[e->nobs].fn = fn;
	e->obs[e->nobs].ctx = ctx;
	e->nobs++;
	return 0;
}

double gf_engine_le_offset(const gf_engine *e)
{
	return le_wrap1(tau_at(e, e->now));
}

double gf_engine_last_collision(const gf_engine *e, int64_t *ret_i, int64_t *ret_j)
{
	*ret_i = e->last_i;
	*ret_j = e->last_j;
	return e->last_t;
}

void gf_engine_state(const gf_engine *e, double *xy, double *v)
{
	double tau = tau_at(e, e->now);
	for (int32_t i = 0; i < e->n; i++) {
		const gf_pos *d = &e->p[i];
		double u = e->now - d->t;
		double x = d->x + d->vx * u, y = d->y + d->vy * u, vx = d->vx;
		le_wrap(&x, &y, &vx, tau, e->gamma);
		int32_t k = e->d[i].id;
		if (xy) { xy[2 * k] = x; xy[2 * k + 1] = y; }
		if (v) { v[2 * k] = vx; v[2 * k + 1] = d->vy; }
	}
}

void gf_engine_kinetic(const gf_engine *e, double s[3])
{
	double g = e->gamma, t = e->now;
	s[0] = e->sA2 - 2.0 * g * t * e->sAB + g * g * t * t * e->sB2;
	s[1] = e->sAB - g * t * e->sB2;
	s[2] = e->sB2;
}

void gf_engine_take_accum(gf_engine *e, gf_accum *ret)
{
	accum_integrate(e, e->now);
	*ret = e->A;
	memset(&e->A, 0, sizeof(e->A));
}

void gf_engine_momentum(const gf_engine *e, double p[2])
{
	double px = 0, py = 0;
	for (int32_t i = 0; i < e->n; i++) {
		const gf_pos *d = &e->p[i];
		double y = d->y + d->vy * (e->now - d->t);
		px += d->vx - e->gamma * y;
		py += d->vy;
	}
	p[0] = px;
	p[1] = py;
}

double gf_engine_kinetic_energy(const gf_engine *e)
{
	double k = 0;
	for (int32_t i = 0; i < e->n; i++) {
		const gf_pos *d = &e->p[i];
		double y = d->y + d->vy * (e->now - d->t);
		double cx = d->vx - e->gamma * y;
		k += 0.5 * (cx * cx + d->vy * d->vy);
	}
	return k;
}

/* Smallest pair distance over all pairs and images, in sigma: all pairs in
 * small mode, else the 3x3 cell neighbourhoods (exact whenever the closest
 * pair is nearer than a cell, which includes every overlap). */
double engine_min_distance(const gf_engine *e)
{
	double tau = tau_at(e, e->now), best = INFINITY;
	for (int32_t i = 0; i < e->n; i++) {
		const gf_pos *di = &e->p[i];
		if (e->small) {
			for (int32_t j = i + 1; j < e->n; j++) {
				double dx, dy, wx, wy;
				pair_at(di, &e->p[j], e->now, &dx, &dy, &wx, &wy);
				nearest_image(e, tau, &dx, &dy, &wx);
				best = fmin(best, dx * dx + dy * dy);
			}
			continue;
		}
		int32_t nb[9];
		neighbour_cells(e, e->d[i].cell, nb);
		for (int k = 0; k < 9; k++)
			for (int32_t q = 0; q < e->cnt[nb[k]]; q++) {
				int32_t j = e->cellv[(size_t)nb[k] * e->ccap + q];
				if (j <= i)
					continue;
				double dx, dy, wx, wy;
				pair_at(di, &e->p[j], e->now, &dx, &dy, &wx, &wy);
				le_min_image(&dx, &dy, &wx, tau, e->gamma);
				best = fmin(best, dx * dx + dy * dy);
			}
	}
	return sqrt(best) / e->sigma;
}

double gf_engine_min_distance(const gf_engine *e)
{
	return engine_min_distance(e);
}

/* Independent of the cells and the calendar: all pairs, every image within
 * R boxes of the nearest one, R grown until no image further out could be
 * reached before the earliest collision found (relative speeds bounded by
 * twice the fastest disk plus the image velocities). */
double gf_engine_bruteforce_next(const gf_engine *e, int64_t *ret_i, int64_t *ret_j)
{
	double tau = tau_at(e, e->now), best = INFINITY, vmax = 0.0;
	int64_t bi = -1, bj = -1;
	gf_engine *m = (gf_engine *)e; /* contact_time may only record an overlap */
	for (int32_t k = 0; k < e->n; k++)
		vmax = fmax(vmax, hypot(e->p[k].vx, e->p[k].vy));
	for (int R = 1; R <= 64; R++) {
		best = INFINITY;
		for (int32_t i = 0; i < e->n; i++)
			for (int32_t j = i + 1; j < e->n; j++) {
				double dx, dy, wx, wy;
				pair_at(&e->p[i], &e->p[j], e->now, &dx, &dy, &wx, &wy);
				double k = floor(dy + 0.5);
				dy -= k; dx -= k * tau; wx -= k * e->gamma;
				dx -= floor(dx + 0.5);
				for (int my = -R; my <= R; my++)
					for (int mx = -R; mx <= R; mx++) {
						double t = contact_time(m, dx + mx + my * tau, dy + my,
									wx + my * e->gamma, wy, e->now, i, j);
						if (t < best) { best = t; bi = i; bj = j; }
					}
			}
		double dt = best - e->now;
		/* images beyond ring R start at least 0.8 (R + 1) - 0.71 away */
		if (dt < INFINITY && e->gamma * dt < 0.8 &&
		    (2.0 * vmax + (R + 1) * e->gamma) * dt + e->sigma < 0.8 * (R + 1) - 0.71)
			break;
	}
	*ret_i = bi >= 0 ? e->d[bi].id : -1;
	*ret_j = bj >= 0 ? e->d[bj].id : -1;
	if (*ret_i > *ret_j) { int64_t t = *ret_i; *ret_i = *ret_j; *ret_j = t; }
	return best < INFINITY ? engine_abs_time(e, best) : INFINITY;
}

/* The digest covers the disks, the calendar keys, the clock, the counters
 * and the RNG (the order of disks within a cell never changes an outcome:
 * ties are broken by disk index, and a restored engine refills the cells).
 * It leaves out since_rebase, which without shear decides where the next
 * re-base of local time falls and so the round-off after it: two engines
 * equal but for it have equal digests and may part later.  Adding it would
 * change every digest recorded (tests, fixtures, docs); the saved state
 * carries it (engine/since_rebase), so a resumed run is exact. */
/* The disk as the digest sees it: the single 192-byte record the engine
 * kept before its split into gf_pos and gf_disk (padding zero), with the
 * crossing it cached, so that digests recorded before the split (docs,
 * tests/snapshot's fixture) still name the same states. */
typedef struct digest_disk {
	double x, y, vx, vy, t;
	int32_t cell, id;
	uint64_t ncoll;
	int32_t ev_type, ev_partner, ev_wrap;
	uint64_t ev_pcount;
	double t_last, cross_t;
	int32_t cross_cell, cross_wrap;
	uint64_t pad[3];
	int32_t pad2;
} __attribute__((aligned(64))) digest_disk;
_Static_assert(sizeof(digest_disk) == 192, "the digest's disk record is the old layout");

/* Disk i's next crossing as the state shows it (cell mode; zero in the
 * all-pairs mode, where it was never set). */
static double crossing_state(const gf_engine *e, int32_t i, int32_t *cell, int32_t *wrap)
{
	if (e->small) {
		*cell = *wrap = 0;
		return 0.0;
	}
	return crossing_of(e, i, cell, wrap);
}

uint64_t gf_engine_digest(const gf_engine *e)
{
	uint64_t h = FNV_INIT;
	for (int32_t i = 0; i < e->n; i++) {
		digest_disk d;
		memset(&d, 0, sizeof(d));
		const gf_pos *p = &e->p[i];
		const gf_disk *c = &e->d[i];
		d.x = p->x; d.y = p->y; d.vx = p->vx; d.vy = p->vy; d.t = p->t;
		d.cell = c->cell; d.id = c->id; d.ncoll = c->ncoll;
		d.ev_type = c->ev_type; d.ev_partner = c->ev_partner; d.ev_wrap = c->ev_wrap;
		d.ev_pcount = c->ev_pcount; d.t_last = c->t_last;
		d.cross_t = crossing_state(e, i, &d.cross_cell, &d.cross_wrap);
		h = fnv1a(h, &d, sizeof(d));
	}
	for (int32_t i = 0; i <= e->n; i++) {
		double t = calendar_key(&e->cal, i);
		h = fnv1a(h, &t, sizeof(t));
	}
	double extra[3] = { e->now, (double)e->epoch, e->base };
	h = fnv1a(h, extra, sizeof(extra));
	uint64_t cnt[3] = { e->ncollisions, e->nevents, e->ntc };
	h = fnv1a(h, cnt, sizeof(cnt));
	h = fnv1a(h, gsl_rng_state(e->rng), gsl_rng_size(e->rng));
	return h;
}

void gf_engine_raw(const gf_engine *e, double *xy, double *v, double *t_abs)
{
	for (int32_t i = 0; i < e->n; i++) {
		const gf_pos *d = &e->p[i];
		int32_t k = e->d[i].id;
		if (xy) { xy[2 * k] = d->x; xy[2 * k + 1] = d->y; }
		if (v) { v[2 * k] = d->vx; v[2 * k + 1] = d->vy; }
		if (t_abs) t_abs[k] = engine_abs_time(e, d->t);
	}
}

/* ------------------------------------------------------- exact state */

#include "state_impl.h"

/* GSL's MT19937 state (gsl/rng/mt.c): saved as 624 fixed-width words and
 * the position, not as the ABI's unsigned longs. */
typedef struct mt_state { unsigned long mt[GF_MT_N]; int mti; } mt_state;

_Static_assert(sizeof(int) == 4 && sizeof(unsigned) == 4, "state fields assume 32-bit int");
/* A field added to one of these structs must be added to engine_state_table
 * (or declared derived) before this compiles again. */
_Static_assert(sizeof(gf_disk) == 40, "gf_disk changed: update engine_state_table");
_Static_assert(sizeof(gf_pos) == 40, "gf_pos changed: update engine_state_table");

/* The disk fields a snapshot holds that are not stored as they are saved:
 * ev_type and ev_wrap (bytes in gf_disk, I32 in the file) and the crossing
 * (not stored at all, see engine_impl.h), filled by engine_state_gather
 * and read back by engine_state_finish. */
typedef struct disk_scratch { double cross_t; int32_t ev_type, ev_wrap, cross_cell, cross_wrap; } disk_scratch;
_Static_assert(sizeof(gf_accum) == 7 * 8, "gf_accum changed: update engine_state_table");
_Static_assert(sizeof(gf_engine_config) == 11 * 8, "gf_engine_config changed: update engine_state_table");

void engine_state_table(gf_engine *e, gf_state *st)
{
	gf_engine_config *cfg = st->loading ? &st->cfg : &e->cfg;
	int64_t n = e->n;
	gf_disk *d = e->d;
	gf_pos *p = e->p;
	gf_field *f;
	free(st->disks);
	st->disks = calloc(n > 0 ? (size_t)n : 1, sizeof(disk_scratch));
	if (!st->disks) {
		st->oom = 1;
		return;
	}
	disk_scratch *x = st->disks;
	/* the configuration the state was made for: compared on loading */
	STATE_SCALAR(st, "engine/config", "n", GF_FT_I64, &cfg->n, "", "number of disks N");
	STATE_SCALAR(st, "engine/config", "area_fraction", GF_FT_F64, &cfg->area_fraction, "", "nu");
	STATE_SCALAR(st, "engine/config", "restitution", GF_FT_F64, &cfg->restitution, "", "e");
	STATE_SCALAR(st, "engine/config", "tc_time", GF_FT_F64, &cfg->tc_time, "t", "TC model duration");
	STATE_SCALAR(st, "engine/config", "shear_rate", GF_FT_F64, &cfg->shear_rate, "1/t", "gamma");
	STATE_SCALAR(st, "engine/config", "temperature", GF_FT_F64, &cfg->temperature, "", "initial T");
	STATE_SCALAR(st, "engine/config", "melt", GF_FT_F64, &cfg->melt, "", "melting collisions per disk");
	STATE_SCALAR(st, "engine/config", "init", GF_FT_I32, &cfg->init, "", "GF_INIT_*");
	STATE_SCALAR(st, "engine/config", "seed", GF_FT_U64, &cfg->seed, "", "RNG seed");
	STATE_SCALAR(st, "engine/config", "acc_flags", GF_FT_U32, &cfg->acc_flags, "", "GF_ACC_* bits");
	STATE_SCALAR(st, "engine/config", "angle_bins", GF_FT_I32, &cfg->angle_bins, "", "C(theta) bins");
	STATE_SCALAR(st, "engine/config", "force_small", GF_FT_I32, &cfg->force_small, "", "all-pairs mode forced");
	/* the disks in storage order (which decides ties); position, velocity
	 * and own time are the H5MD datasets below, by identity */
	/* (the range check runs before any scatter: the particles' rows are addressed by id) */
	field_range(STATE_MEMBER(st, "disks", "id", GF_FT_I32, d, n, id, "",
				 "identity of storage record i (its row in /particles/all)"), 0, (double)n - 1);
	STATE_MEMBER(st, "disks", "cell", GF_FT_I32, d, n, cell, "", "cell index (cell mode)");
	STATE_MEMBER(st, "disks", "ncoll", GF_FT_U64, d, n, ncoll, "", "collisions of the disk");
	field_range(STATE_MEMBER(st, "disks", "ev_type", GF_FT_I32, x, n, ev_type, "",
				 "pending event: 0 none, 1 collision, 2 crossing, 3 horizon"), EV_NONE, EV_HORIZON);
	STATE_MEMBER(st, "disks", "ev_partner", GF_FT_I32, d, n, ev_partner, "", "collision partner or target cell");
	field_range(STATE_MEMBER(st, "disks", "ev_wrap", GF_FT_I32, x, n, ev_wrap, "", "image shift of a crossing"), -1, 1);
	STATE_MEMBER(st, "disks", "ev_pcount", GF_FT_U64, d, n, ev_pcount, "", "partner's ncoll at prediction");
	field_nan(field_flags(STATE_MEMBER(st, "disks", "t_last", GF_FT_F64, d, n, t_last, "t", "local time of the last collision"),
		    GF_FF_NOINF));
	field_nan(field_flags(STATE_MEMBER(st, "disks", "cross_t", GF_FT_F64, x, n, cross_t, "t", "cached next cell crossing"),
		    GF_FF_NOINF));
	STATE_MEMBER(st, "disks", "cross_cell", GF_FT_I32, x, n, cross_cell, "", "cached crossing's target cell");
	field_range(STATE_MEMBER(st, "disks", "cross_wrap", GF_FT_I32, x, n, cross_wrap, "", "cached crossing's image shift"), -1, 1);
	/* the H5MD particle datasets, rows by identity (after disks/id, which maps them) */
	f = state_add(st, "particles", "position", GF_FT_F64, 2, (uint64_t)n, 2, &p[0].x, sizeof(*p), "L",
		      "lab position at the disk's own time");
	field_rows_by(field_range(f, -2.0, 2.0), &d[0].id, sizeof(*d));
	f = state_add(st, "particles", "velocity", GF_FT_F64, 2, (uint64_t)n, 2, &p[0].vx, sizeof(*p), "L/t",
		      "lab velocity");
	field_rows_by(f, &d[0].id, sizeof(*d));
	f = STATE_MEMBER(st, "particles", "local_time", GF_FT_F64, p, n, t, "t",
			 "the disk's own time within the epoch: absolute time = @origin + local_time");
	field_rows_by(f, &d[0].id, sizeof(*d));
	/* the calendar: one key per disk and the epoch end (order rebuilt from the keys) */
	f = state_add(st, "calendar", "key", GF_FT_F64, 1, (uint64_t)n + 1, 0, &e->cal.e[0].key,
		      sizeof(e->cal.e[0]), "t", "event time of id (disks 0..N-1 in storage order, N the epoch end)");
	field_nan(field_flags(f, GF_FF_NOINF));
	/* clock and counters */
	field_range(STATE_SCALAR(st, "engine", "restitution", GF_FT_F64, &e->e, "", "restitution in force"), 0, 1);
	field_range(STATE_SCALAR(st, "engine", "shear_rate", GF_FT_F64, &e->gamma, "1/t", "shear rate in force"), 0, 1e300);
	STATE_SCALAR(st, "engine", "now", GF_FT_F64, &e->now, "t", "local time of the last event");
	STATE_SCALAR(st, "engine", "epoch", GF_FT_I64, &e->epoch, "", "epochs under shear: t_abs = epoch / gamma + t");
	STATE_SCALAR(st, "engine", "base", GF_FT_F64, &e->base, "t", "time origin without shear");
	STATE_SCALAR(st, "engine", "base_c", GF_FT_F64, &e->base_c, "t", "compensation term of base");
	STATE_SCALAR(st, "engine", "since_rebase", GF_FT_U64, &e->since_rebase, "", "collisions since the last re-base");
	STATE_SCALAR(st, "engine", "collisions", GF_FT_U64, &e->ncollisions, "", "collisions so far");
	STATE_SCALAR(st, "engine", "events", GF_FT_U64, &e->nevents, "", "events so far");
	STATE_SCALAR(st, "engine", "tc_count", GF_FT_U64, &e->ntc, "", "collisions made elastic by TC");
	field_range(STATE_SCALAR(st, "engine", "last_i", GF_FT_I64, &e->last_i, "", "last collision's disk"), -1, (double)n - 1);
	field_range(STATE_SCALAR(st, "engine", "last_j", GF_FT_I64, &e->last_j, "", "last collision's partner"), -1, (double)n - 1);
	field_nan(STATE_SCALAR(st, "engine", "last_t", GF_FT_F64, &e->last_t, "t", "last collision's time (NaN before the first)"));
	STATE_SCALAR(st, "engine", "win_count", GF_FT_U64, &e->win_count, "", "collapse guard: collisions in the window");
	STATE_SCALAR(st, "engine", "win_start", GF_FT_F64, &e->win_start, "t", "collapse guard: window start");
	STATE_SCALAR(st, "engine", "win_avg", GF_FT_F64, &e->win_avg, "t", "collapse guard: mean window duration");
	STATE_SCALAR(st, "engine", "sA1", GF_FT_F64, &e->sA1, "L/t", "kinetic sum of a = vx - gamma y(0)");
	STATE_SCALAR(st, "engine", "sB1", GF_FT_F64, &e->sB1, "L/t", "kinetic sum of b = vy");
	STATE_SCALAR(st, "engine", "sA2", GF_FT_F64, &e->sA2, "L^2/t^2", "kinetic sum of a^2");
	STATE_SCALAR(st, "engine", "sAB", GF_FT_F64, &e->sAB, "L^2/t^2", "kinetic sum of a b");
	STATE_SCALAR(st, "engine", "sB2", GF_FT_F64, &e->sB2, "L^2/t^2", "kinetic sum of b^2");
	field_range(STATE_SCALAR(st, "engine", "acc", GF_FT_U32, &e->acc, "", "GF_ACC_* in force"), 0, 7);
	STATE_SCALAR(st, "engine", "acc_t", GF_FT_F64, &e->acc_t, "t", "local time the kinetic integral has reached");
	/* the accumulators since the last gf_engine_take_accum (the rest of
	 * engine/accum is the observers': src/observe/) */
	gf_accum *A = &e->A;
	STATE_SCALAR(st, "engine/accum", "duration", GF_FT_F64, &A->duration, "t", "time covered");
	STATE_ARRAY(st, "engine/accum", "kin", GF_FT_F64, A->kin, 3, "L^2/t", "integral of sum C (x) C: xx, xy, yy");
	STATE_SCALAR(st, "engine/accum", "diss", GF_FT_F64, &A->diss, "L^2/t^2", "kinetic energy lost");
	STATE_SCALAR(st, "engine/accum", "collisions", GF_FT_U64, &A->collisions, "", "collisions");
	STATE_SCALAR(st, "engine/accum", "tc_elastic", GF_FT_U64, &A->tc_elastic, "", "of which elastic by TC");
	/* the RNG: GSL mt19937 */
	STATE_ARRAY(st, "rng", "mt", GF_FT_U32, st->mt, GF_MT_N, "", "MT19937 state words");
	field_range(STATE_SCALAR(st, "rng", "mti", GF_FT_I32, &st->mti, "", "MT19937 position"), 0, GF_MT_N);
}

void engine_state_gather(const gf_engine *e, gf_state *st)
{
	const mt_state *m = gsl_rng_state(e->rng);
	for (int k = 0; k < GF_MT_N; k++)
		st->mt[k] = (uint32_t)m->mt[k];
	st->mti = m->mti;
	disk_scratch *x = st->disks;
	if (!x)
		return;
	for (int32_t i = 0; i < e->n; i++) {
		x[i].ev_type = e->d[i].ev_type;
		x[i].ev_wrap = e->d[i].ev_wrap;
		x[i].cross_t = crossing_state(e, i, &x[i].cross_cell, &x[i].cross_wrap);
	}
}

int engine_state_finish(gf_engine *e, gf_state *st, char *err, size_t errlen)
{
	const gf_engine_config *q = &e->cfg, *c = &st->cfg;
	if (c->n != q->n || c->area_fraction != q->area_fraction || c->restitution != q->restitution ||
	    c->tc_time != q->tc_time || c->shear_rate != q->shear_rate ||
	    c->temperature != q->temperature || c->melt != q->melt || c->init != q->init ||
	    c->seed != q->seed || c->acc_flags != q->acc_flags || c->angle_bins != q->angle_bins ||
	    c->force_small != q->force_small) {
		snprintf(err, errlen, "state group /granflow/state/engine/config belongs to another "
			 "configuration (N=%lld nu=%g e=%g rate=%g seed=%llu) than the scene",
			 (long long)c->n, c->area_fraction, c->restitution, c->shear_rate,
			 (unsigned long long)c->seed);
		return -EINVAL;
	}
	if (strcmp(gsl_rng_name(e->rng), "mt19937") != 0 || gsl_rng_size(e->rng) != sizeof(mt_state)) {
		snprintf(err, errlen, "this build's GSL mt19937 state is not %zu bytes", sizeof(mt_state));
		return -EINVAL;
	}
	mt_state *m = gsl_rng_state(e->rng);
	for (int k = 0; k < GF_MT_N; k++)
		m->mt[k] = st->mt[k];
	m->mti = st->mti;
	/* sanity of what was read: values, indices, times */
	if (!(e->e == c->restitution || e->e == 1.0) || !(e->gamma == c->shear_rate || e->gamma == 0.0)) {
		snprintf(err, errlen, "state fields engine/restitution %g and engine/shear_rate %g do "
			 "not fit the scene", e->e, e->gamma);
		return -EINVAL;
	}
	e->epoch_half = e->gamma > 0 ? 0.5 / e->gamma : INFINITY;
	origin_refresh(e);
	cell_geometry(e);
	int32_t ncell = e->small ? 0 : e->ncol * e->nrow;
	const disk_scratch *x = st->disks;
	for (int32_t i = 0; i < e->n; i++) {
		gf_disk *d = &e->d[i];
		d->ev_type = (int8_t)x[i].ev_type;   /* both range-checked on loading */
		d->ev_wrap = (int8_t)x[i].ev_wrap;
		d->flags = 0;
		if (e->p[i].t > e->now || (d->ev_type == EV_COLL && (d->ev_partner < 0 || d->ev_partner >= e->n)) ||
		    (!e->small && (d->cell < 0 || d->cell >= ncell ||
				   (d->ev_type == EV_CROSS && (d->ev_partner < 0 || d->ev_partner >= ncell))))) {
			snprintf(err, errlen, "disk record %d has an impossible state (own time %g after "
				 "engine/now %g, or disks/cell %d, disks/ev_type %d, disks/ev_partner %d out "
				 "of range)", i, e->p[i].t, e->now, d->cell, d->ev_type, d->ev_partner);
			return -EINVAL;
		}
	}
	/* every identity once */
	uint8_t *seen = calloc(e->n > 0 ? (size_t)e->n : 1, 1);
	if (!seen) {
		snprintf(err, errlen, "out of memory for checking disks/id");
		return -ENOMEM;
	}
	for (int32_t i = 0; i < e->n; i++) {
		int32_t id = e->d[i].id;
		if (id < 0 || id >= e->n || seen[id]++) {
			snprintf(err, errlen, "state field /granflow/state/disks/id[%d] is %d, outside 0..%d "
				 "or twice", i, id, e->n - 1);
			free(seen);
			return -EINVAL;
		}
	}
	free(seen);
	if (!e->small) {
		if (cells_alloc(e) < 0) {
			snprintf(err, errlen, "out of memory for the cells");
			return -ENOMEM;
		}
		for (int32_t i = 0; i < e->n; i++)
			cell_insert(e, i, e->d[i].cell);
		if (e->failed) {
			snprintf(err, errlen, "the saved cells (disks/cell) are impossible: %s", e->err);
			return -EINVAL;
		}
		/* a saved crossing that is not the one of the position (a disk moved
		 * on by a refused collision) is kept as it was */
		xo_clear(e);
		for (int32_t i = 0; i < e->n; i++) {
			int32_t cell, wrap;
			double t = crossing_time(e, &e->p[i], e->d[i].cell, &cell, &wrap);
			if (!memcmp(&t, &x[i].cross_t, sizeof t) && cell == x[i].cross_cell && wrap == x[i].cross_wrap)
				continue;
			if (x[i].cross_cell < 0 || x[i].cross_cell >= ncell) {
				snprintf(err, errlen, "state field /granflow/state/disks/cross_cell[%d] is %d, "
					 "outside 0..%d", i, x[i].cross_cell, ncell - 1);
				return -EINVAL;
			}
			xo_put(e, i, x[i].cross_t, x[i].cross_cell, x[i].cross_wrap);
		}
		if (e->failed) {
			snprintf(err, errlen, "%s", e->err);
			return -ENOMEM;
		}
	}
	calendar_heapify(&e->cal);
	double md = engine_min_distance(e);
	if (md < 1.0 - 1e-9) {
		snprintf(err, errlen, "two disks overlap in the saved state (closest pair at %.12g sigma)", md);
		return -EINVAL;
	}
	return 0;
}
