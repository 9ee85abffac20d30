/* init.c - initial states: non-overlapping disks at any density, velocities.
 *
 * init: random.  Up to RSA_MAX_NU disks are placed by random sequential
 * addition (the RSA jamming limit in 2D is about 0.547, and attempts grow
 * steeply before it).  Above it, up to FLUID_MIN_NU (hard-disk melting),
 * or if RSA runs out of attempts, the dense random start: the lattice
 * below, then cfg.melt hard-disk Metropolis sweeps (mc_melt: cfg.melt * N
 * single-disk trial moves), which sample the equilibrium hard-disk
 * positions at this density.  From FLUID_MIN_NU to FLUID_MAX_NU the dense
 * fluid start (compress_start): a fluid compressed from nu = 0.3 past
 * freezing, then the cfg.melt sweeps; a lattice would never melt there.
 * The velocities are then Maxwellian, independent of the positions as in
 * equilibrium.  No event-driven melt: at N = 10^6 a sweep costs ~0.15 CPU
 * seconds, an elastic collision per disk ~3.5 (docs/benchmarks-engine.md).
 * init: lattice.  The densest near-triangular lattice with an even number
 * of rows that fits N in the square box, with randomly chosen vacant sites;
 * the engine then melts it (elastic, unsheared) for cfg.melt collisions per
 * disk (gf_engine_new).
 * Everything draws from the engine's GSL RNG, so the state is a function of
 * the seed.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <gsl/gsl_randist.h>

#include "engine_impl.h"
#include "lees_edwards.h"

#define RSA_MAX_NU 0.45
#define RSA_ATTEMPTS_PER_DISK 20000
#define RSA_AHEAD 8

/* Random sequential addition of disks of diameter sigma (e->sigma for the
 * start itself, smaller for the dense fluid start's seed) with a temporary
 * grid of cells >= sigma.  Returns 0, or -EAGAIN when the attempts run out. */
/* The addition's cell (of m a side, width w) of the coordinate u in [-1/2, 1/2). */
static inline int32_t rsa_cell(double u, double w, int32_t m)
{
	int32_t c = (int32_t)((u + 0.5) / w);
	return c >= m ? m - 1 : c;
}

/* Whether (x, y), in cell (cx, cy), is at least sigma (lim = sigma^2 with
 * the margin) from each of the placed disks, listed by cell in head/next:
 * the 3 x 3 cells around it, or in boxes of fewer than 3 cells a side its
 * own cell and then everyone. */
static int rsa_free(const gf_engine *e, const int32_t *head, const int32_t *next, int32_t m,
		    int32_t placed, double x, double y, double lim, int32_t cx, int32_t cy)
{
	int reach = m < 3 ? 0 : 1;
	for (int dy = -reach; dy <= reach; dy++)
		for (int dx = -reach; dx <= reach; dx++) {
			int32_t ux_ = cx + dx, uy_ = cy + dy;   /* (cx + dx) mod m, (cy + dy) mod m */
			ux_ = ux_ < 0 ? ux_ + m : ux_ >= m ? ux_ - m : ux_;
			uy_ = uy_ < 0 ? uy_ + m : uy_ >= m ? uy_ - m : uy_;
			for (int32_t j = head[ux_ + m * uy_]; j >= 0; j = next[j]) {
				double ux = le_wrap1(e->p[j].x - x), uy = le_wrap1(e->p[j].y - y);
				if (ux * ux + uy * uy < lim)
					return 0;
			}
			if (m < 3) { /* tiny boxes: check everyone */
				for (int32_t j = 0; j < placed; j++) {
					double ux = le_wrap1(e->p[j].x - x), uy = le_wrap1(e->p[j].y - y);
					if (ux * ux + uy * uy < lim)
						return 0;
				}
			}
		}
	return 1;
}

static int place_rsa(gf_engine *e, double sigma)
{
	int32_t n = e->n, m = (int32_t)floor(1.0 / sigma);
	double lim = sigma * sigma * (1.0 + 1e-9);
	if (m < 1) m = 1;
	if (m > 4096) m = 4096;
	double w = 1.0 / m;
	int32_t *head = malloc(sizeof(*head) * (size_t)m * (size_t)m);
	int32_t *next = malloc(sizeof(*next) * (size_t)n);
	if (!head || !next) {
		free(head);
		free(next);
		return -ENOMEM;
	}
	for (int32_t c = 0; c < m * m; c++)
		head[c] = -1;
	uint64_t budget = (uint64_t)RSA_ATTEMPTS_PER_DISK * (uint64_t)n;
	int32_t placed = 0;
	/* The trial positions are drawn up to RSA_AHEAD attempts ahead, as many
	 * as will surely be made (each attempt places at most one disk), so the
	 * draws are the same as one by one, and the cells of each are
	 * prefetched when it is drawn (at N = 10^6 the grid is 10 MB, visited
	 * at random). */
	double qx[RSA_AHEAD], qy[RSA_AHEAD];
	int nq = 0, qh = 0;
	while (placed < n && budget-- > 0) {
		double x, y;
		if (nq == 0) {
			x = gsl_rng_uniform(e->rng) - 0.5;
			y = gsl_rng_uniform(e->rng) - 0.5;
		} else {
			x = qx[qh];
			y = qy[qh];
			qh = (qh + 1) % RSA_AHEAD;
			nq--;
		}
		while (nq < RSA_AHEAD && (uint64_t)nq < budget && nq < n - placed - 1) {
			int t = (qh + nq++) % RSA_AHEAD;
			qx[t] = gsl_rng_uniform(e->rng) - 0.5;
			qy[t] = gsl_rng_uniform(e->rng) - 0.5;
			int32_t px = rsa_cell(qx[t], w, m), py = rsa_cell(qy[t], w, m);
			for (int d = -1; d <= 1; d++)
				__builtin_prefetch(&head[(size_t)m * (size_t)((py + d + m) % m) + (size_t)px]);
		}
		int32_t cx = rsa_cell(x, w, m), cy = rsa_cell(y, w, m);
		if (!rsa_free(e, head, next, m, placed, x, y, lim, cx, cy))
			continue;
		int32_t c = cx + m * cy;
		e->p[placed].x = x;
		e->p[placed].y = y;
		next[placed] = head[c];
		head[c] = placed;
		placed++;
	}
	free(head);
	free(next);
	return placed == n ? 0 : -EAGAIN;
}

/* Smallest distance between sites of a lattice of ncol x nrow sites with
 * every other row shifted by half a spacing (nrow even keeps it periodic). */
static double lattice_spacing(int32_t ncol, int32_t nrow)
{
	double ax = 1.0 / ncol, ay = 1.0 / nrow;
	double d = ax;
	double diag = sqrt(0.25 * ax * ax + ay * ay);
	if (diag < d) d = diag;
	if (2.0 * ay < d) d = 2.0 * ay;   /* same column, two rows apart */
	return d;
}

static int place_lattice(gf_engine *e, double *spacing, char *err, size_t errlen)
{
	int32_t n = e->n, best_c = 0, best_r = 0;
	double best = 0.0;
	int32_t cmax = (int32_t)(2.0 * sqrt((double)n)) + 4;
	for (int32_t nc = 1; nc <= cmax; nc++) {
		int32_t nr = (n + nc - 1) / nc;
		if (nr % 2) nr++;
		if (nr < 2) nr = 2;
		for (int k = 0; k < 2; k++, nr += 2) {
			double d = lattice_spacing(nc, nr);
			if (d > best) { best = d; best_c = nc; best_r = nr; }
		}
	}
	if (!(best > e->sigma * (1.0 + 1e-9))) {
		double nu_max = M_PI * best * best * n / 4.0;
		snprintf(err, errlen, "cannot place %d disks at area fraction %.6g in the square box "
			 "(the densest lattice start here allows %.4g); lower "
			 "particles.area_fraction or change particles.count", n,
			 M_PI * e->sigma2 * n / 4.0, nu_max);
		return -EINVAL;
	}
	*spacing = best;
	int32_t sites = best_c * best_r;
	int32_t *idx = malloc(sizeof(*idx) * (size_t)sites);
	if (!idx)
		return -ENOMEM;
	for (int32_t k = 0; k < sites; k++)
		idx[k] = k;
	/* choose n occupied sites: partial Fisher-Yates, then keep site order */
	for (int32_t k = 0; k < n; k++) {
		int32_t r = k + (int32_t)gsl_rng_uniform_int(e->rng, (unsigned long)(sites - k));
		int32_t t = idx[k]; idx[k] = idx[r]; idx[r] = t;
	}
	for (int32_t k = 0; k < n; k++) {
		int32_t s = idx[k], col = s % best_c, row = s / best_c;
		double ax = 1.0 / best_c, ay = 1.0 / best_r;
		e->p[k].x = le_wrap1(-0.5 + (col + 0.25 + 0.5 * (row % 2)) * ax);
		e->p[k].y = -0.5 + (row + 0.5) * ay;
	}
	free(idx);
	return 0;
}

/* Cell of coordinate u in [-1/2, 1/2) on m cells. */
static inline int32_t mc_cell1(double u, int32_t m)
{
	int32_t c = (int32_t)((u + 0.5) * m);
	return c < 0 ? 0 : c >= m ? m - 1 : c;
}

/* le_wrap1(u) where the caller knows |u| < 1/4 (wrap = 0): there it is u
 * exactly (floor(u + 1/2) = 0), so the checks below skip the rounding in
 * the interior of the box and stay bitwise what they were. */
static inline double mc_wrap(double u, int wrap)
{
	return wrap ? le_wrap1(u) : u;
}

/* Whether a trial position in cell (cx, cy) of m may need the periodic
 * wrap against the disks listed in the 3 x 3 cells around it, which moved
 * less than a cell since they were listed (a step <= MC_DMAX sigma, cells
 * >= (1 + MC_DMAX) sigma): not if those cells are a cell from the box's
 * edge (no disk of theirs crossed it) and 3 cells are below 1/4 (every
 * difference is below 3 cells). */
static inline int mc_edge(int32_t cx, int32_t cy, int32_t m)
{
	return m < 13 || cx < 2 || cy < 2 || cx > m - 3 || cy > m - 3;
}

/* The interior checks of mc_melt and compress_start: disks lo..hi-1 of the
 * cell-sorted arrays (a row's three cells, contiguous there) against a
 * trial position (px, py) of disk k, with no wrap (mc_edge).  Which disk
 * is checked first does not change the answer (whether any overlaps; the
 * least room), so four are checked at once where the core is built for
 * AVX2 (simd: engine_set_simd), with the scalar check's operations on each
 * lane (no fused multiply-add, IEEE sqrt): the same answers bitwise. */
#if defined(__AVX2__)
#include <immintrin.h>
#define MC_AVX2 1
/* Lanes of the four disks from j that are below hi and not k. */
static inline unsigned mc_lanes(int32_t j, int32_t hi, int32_t k)
{
	unsigned v = hi - j >= 4 ? 15u : (1u << (hi - j)) - 1u;
	if ((uint32_t)(k - j) < 4u)
		v &= ~(1u << (k - j));
	return v;
}
#else
#define MC_AVX2 0
#endif

/* Whether a disk of lo..hi-1 other than k is closer than sqrt(lim). */
static inline int mc_near(const double *x, const double *y, int32_t lo, int32_t hi, int32_t k,
			  double px, double py, double lim, int simd)
{
#if MC_AVX2
	if (simd) {
		__m256d X = _mm256_set1_pd(px), Y = _mm256_set1_pd(py), L = _mm256_set1_pd(lim);
		for (int32_t j = lo; j < hi; j += 4) {
			__m256d dx = _mm256_sub_pd(_mm256_loadu_pd(x + j), X);
			__m256d dy = _mm256_sub_pd(_mm256_loadu_pd(y + j), Y);
			__m256d d2 = _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy));
			if ((unsigned)_mm256_movemask_pd(_mm256_cmp_pd(d2, L, _CMP_LT_OQ)) & mc_lanes(j, hi, k))
				return 1;
		}
		return 0;
	}
#endif
	for (int32_t j = lo; j < hi; j++) {
		double ux = x[j] - px, uy = y[j] - py;
		if (j != k && ux * ux + uy * uy < lim)
			return 1;
	}
	return 0;
}

/* min(room, 2 r_j - g_j) over the disks j of lo..hi-1 other than k at
 * distance r_j < sqrt(lim) (compress_start). */
static inline double mc_room(const double *x, const double *y, const double *g, int32_t lo, int32_t hi,
			     int32_t k, double px, double py, double lim, double room, int simd)
{
#if MC_AVX2
	if (simd) {
		__m256d X = _mm256_set1_pd(px), Y = _mm256_set1_pd(py), L = _mm256_set1_pd(lim);
		__m256d R = _mm256_set1_pd(room), two = _mm256_set1_pd(2.0);
		for (int32_t j = lo; j < hi; j += 4) {
			__m256d dx = _mm256_sub_pd(_mm256_loadu_pd(x + j), X);
			__m256d dy = _mm256_sub_pd(_mm256_loadu_pd(y + j), Y);
			__m256d d2 = _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy));
			unsigned near = (unsigned)_mm256_movemask_pd(_mm256_cmp_pd(d2, L, _CMP_LT_OQ)) &
					mc_lanes(j, hi, k);
			if (!near)
				continue;
			__m256d r = _mm256_sub_pd(_mm256_mul_pd(two, _mm256_sqrt_pd(d2)), _mm256_loadu_pd(g + j));
			const __m256i bit = _mm256_set_epi64x(8, 4, 2, 1);
			__m256i sel = _mm256_cmpeq_epi64(_mm256_and_si256(_mm256_set1_epi64x(near), bit), bit);
			R = _mm256_min_pd(R, _mm256_blendv_pd(R, r, _mm256_castsi256_pd(sel)));
		}
		__m128d h = _mm_min_pd(_mm256_castpd256_pd128(R), _mm256_extractf128_pd(R, 1));
		return _mm_cvtsd_f64(_mm_min_sd(h, _mm_unpackhi_pd(h, h)));
	}
#endif
	for (int32_t j = lo; j < hi; j++) {
		double ux = x[j] - px, uy = y[j] - py, d2 = ux * ux + uy * uy;
		if (j != k && d2 < lim) {
			double rj = 2.0 * sqrt(d2) - g[j];
			if (rj < room) room = rj;
		}
	}
	return room;
}

/* Sort the positions (x, y) by cell into (ox, oy), and g into og along
 * with them unless g is NULL (the diameters of compress_start), cell
 * ranges in start[0..m*m] (counting sort; cnt: m*m scratch). */
static void mc_sort(const double *x, const double *y, const double *g, int32_t n, int32_t m,
		    int32_t *start, int32_t *cnt, double *ox, double *oy, double *og)
{
	int32_t cells = m * m;
	memset(cnt, 0, sizeof(*cnt) * (size_t)cells);
	for (int32_t i = 0; i < n; i++)
		cnt[mc_cell1(x[i], m) + m * mc_cell1(y[i], m)]++;
	start[0] = 0;
	for (int32_t c = 0; c < cells; c++) {
		start[c + 1] = start[c] + cnt[c];
		cnt[c] = start[c];
	}
	for (int32_t i = 0; i < n; i++) {
		int32_t k = cnt[mc_cell1(x[i], m) + m * mc_cell1(y[i], m)]++;
		ox[k] = x[i];
		oy[k] = y[i];
		if (g)
			og[k] = g[i];
	}
}

/* Hard-disk Metropolis from the current (non-overlapping) positions, disks
 * of diameter sigma (<= e->sigma): sweeps * N trial moves, each sweep over
 * the disks in cell order, each disk displaced uniformly in [-delta,
 * delta]^2 and kept if it overlaps nobody.  *delta is the first sweep's
 * step (the caller's choice) and is rescaled after each sweep towards an
 * acceptance of MC_ACCEPT, within [1e-3, MC_DMAX] sigma; the last step is
 * returned in it.  The disks are sorted by cell (side >= e->sigma +
 * MC_DMAX e->sigma) at the start of each sweep and stay in their
 * sweep-start cell's list while they move: a disk moves by at most delta
 * per coordinate in a sweep, so every disk within sigma of a trial
 * position is listed in the 3 x 3 cells around the trial position's cell.
 * The positions are written back in cell order (storage sorted by cell, as
 * the engine likes it).  Returns 0 or -ENOMEM. */
#define MC_ACCEPT 0.3
#define MC_DMAX 0.5

/* The next sweep's step after acc of tried moves were kept: scaled by the
 * acceptance over MC_ACCEPT (by 0.5 to 2), within [1e-3, MC_DMAX] sigma. */
static double mc_step(double delta, uint64_t acc, uint64_t tried, double sigma)
{
	double f = (double)acc / (double)tried / MC_ACCEPT;
	f = f < 0.5 ? 0.5 : f > 2.0 ? 2.0 : f;
	delta *= f;
	if (delta > MC_DMAX * sigma) delta = MC_DMAX * sigma;
	if (delta < 1e-3 * sigma) delta = 1e-3 * sigma;
	return delta;
}
static int mc_melt(gf_engine *e, double sigma, double sweeps, double *delta_io)
{
	int32_t n = e->n, m = (int32_t)floor(1.0 / ((1.0 + MC_DMAX) * e->sigma));
	uint64_t moves = (uint64_t)(sweeps * (double)n);
	if (moves == 0)
		return 0;
	if (m > 16384) m = 16384;
	if (m < 3) m = 1;   /* small boxes: one cell, every pair */
	int32_t cells = m * m;
	size_t na = (size_t)n + 3;   /* mc_near reads up to 3 past the last disk */
	double *x = calloc(na, sizeof(*x)), *y = calloc(na, sizeof(*y));
	double *tx = calloc(na, sizeof(*tx)), *ty = calloc(na, sizeof(*ty));
	int32_t *start = malloc(sizeof(*start) * ((size_t)cells + 1));
	int32_t *cnt = malloc(sizeof(*cnt) * (size_t)cells);
	if (!x || !y || !tx || !ty || !start || !cnt) {
		free(x); free(y); free(tx); free(ty); free(start); free(cnt);
		return -ENOMEM;
	}
	int simd = e->simd;
	for (int32_t i = 0; i < n; i++) {
		tx[i] = e->p[i].x;
		ty[i] = e->p[i].y;
	}
	double lim = sigma * sigma * (1.0 + 1e-9);
	double delta = *delta_io;
	for (uint64_t done = 0; done < moves;) {
		mc_sort(tx, ty, NULL, n, m, start, cnt, x, y, NULL);
		uint64_t acc = 0, tried = 0;
		for (int32_t k = 0; k < n && done < moves; k++, done++, tried++) {
			double px = le_wrap1(x[k] + delta * (2.0 * gsl_rng_uniform(e->rng) - 1.0));
			double py = le_wrap1(y[k] + delta * (2.0 * gsl_rng_uniform(e->rng) - 1.0));
			int32_t cx = mc_cell1(px, m), cy = mc_cell1(py, m), nb = m > 1 ? 3 : 1;
			int32_t cols[3] = { cx, cx > 0 ? cx - 1 : m - 1, cx < m - 1 ? cx + 1 : 0 };
			int32_t rows[3] = { cy, cy > 0 ? cy - 1 : m - 1, cy < m - 1 ? cy + 1 : 0 };
			int ok = 1, wrap = mc_edge(cx, cy, m);
			if (!wrap) {   /* each row's three cells are contiguous */
				for (int32_t a = 0; a < 3 && ok; a++)
					ok = !mc_near(x, y, start[rows[a] * m + cx - 1], start[rows[a] * m + cx + 2], k,
						      px, py, lim, simd);
				nb = 0;   /* done */
			}
			for (int32_t a = 0; a < nb && ok; a++)
				for (int32_t b = 0; b < nb && ok; b++) {
					int32_t c = cols[b] + m * rows[a];
					for (int32_t j = start[c]; j < start[c + 1]; j++) {
						double ux = le_wrap1(x[j] - px), uy = le_wrap1(y[j] - py);
						if (j != k && ux * ux + uy * uy < lim) {
							ok = 0;
							break;
						}
					}
				}
			if (ok) {
				x[k] = px;
				y[k] = py;
				acc++;
			}
		}
		delta = mc_step(delta, acc, tried, sigma);
		double *t;
		t = tx; tx = x; x = t;
		t = ty; ty = y; y = t;
	}
	for (int32_t i = 0; i < n; i++) {
		e->p[i].x = tx[i];
		e->p[i].y = ty[i];
	}
	*delta_io = delta;
	free(x); free(y); free(tx); free(ty); free(start); free(cnt);
	return 0;
}

/* Push overlapping disks of diameter sigma apart until none overlaps: a
 * work queue of disks to check (at first all, in storage order), each
 * checked against the disks of the 3 x 3 cells around it (cells of side
 * >= e->sigma, kept exact as disks move: doubly linked lists); a pair at
 * distance d < sigma is moved apart along its line of centres to d +
 * PUSH_OMEGA (sigma (1 + PUSH_MARGIN) - d), both disks by half, and both
 * are queued again.  The over-relaxation (1.7: measured at nu = 0.8, N =
 * 4096 and 10^5, 0.3 to 0.8 in one go: 75-85 pushes per disk, against
 * ~500 with 1.0 and 60-70 with 1.8; 1.85 jammed one seed in six) is the
 * point: a pushed disk goes on into the next neighbour, and pushing
 * each pair just apart ends in long chains of near contacts.  When the
 * queue is empty no pair overlaps: of any pair, the disk checked last was
 * checked after both had made their last move, and that check found the
 * pair apart.  Only disks near an overlap are visited, so the cost is the
 * number of pushes, not passes over all N.  Returns 0, -EAGAIN after
 * maxpush * N pushes (a jammed packing), or -ENOMEM. */
#define PUSH_MARGIN 3e-3
#define PUSH_OMEGA 1.7

/* A disk during the push: one 32-byte record, so that a disk checked
 * costs one cache line (flat position and list arrays cost three: at N =
 * 10^6 the push's data do not fit the cache). */
typedef struct {
	double x, y;
	int32_t next, prev;   /* its cell's list */
	int32_t cell;
	int32_t queued;
} push_disk;

/* The first disk from j on in its cell's list that overlaps k (not k
 * itself), or -1; its separation from k in *ux, *uy, *d2.  wrap: a
 * constant at each call (mc_wrap), so that the walk's loop is a tight one
 * in the box's interior. */
static inline int32_t push_find(const push_disk *P, int32_t j, int32_t k, double lim, int wrap,
				double *ux, double *uy, double *d2)
{
	double xk = P[k].x, yk = P[k].y;
	for (; j >= 0; j = P[j].next) {
		double dx = mc_wrap(P[j].x - xk, wrap), dy = mc_wrap(P[j].y - yk, wrap);
		double r2 = dx * dx + dy * dy;
		if (r2 < lim && j != k) {
			*ux = dx;
			*uy = dy;
			*d2 = r2;
			return j;
		}
	}
	return -1;
}

/* Move disk i by (dx, dy), keep its cell's list exact, queue it.  *jn, the
 * walk's next disk, becomes its successor if it is i and leaves the cell:
 * the walk goes on in the old cell. */
static inline void push_move(push_disk *P, int32_t *head, int32_t i, double dx, double dy, int32_t m,
			     int32_t *jn, int32_t *queue, int32_t qhead, int32_t *qlen, int32_t n)
{
	push_disk *d = &P[i];
	d->x = le_wrap1(d->x + dx);
	d->y = le_wrap1(d->y + dy);
	int32_t ci = mc_cell1(d->x, m) + m * mc_cell1(d->y, m);
	if (ci != d->cell) {
		if (d->prev >= 0) P[d->prev].next = d->next;
		else head[d->cell] = d->next;
		if (d->next >= 0) P[d->next].prev = d->prev;
		if (i == *jn) *jn = d->next;
		d->cell = ci;
		d->prev = -1;
		d->next = head[ci];
		if (head[ci] >= 0) P[head[ci]].prev = i;
		head[ci] = i;
	}
	if (!d->queued) {
		int32_t t = qhead + *qlen;
		queue[t >= n ? t - n : t] = i;
		(*qlen)++;
		d->queued = 1;
	}
}

/* Prefetch for the checks ahead in the queue (the queue's order has
 * locality, but a pass over it visits all N, whose data do not fit the
 * cache at N = 10^6): the record of the disk PUSH_AHEAD checks ahead, the
 * heads of the 3 x 3 cells of the disk PUSH_AHEAD / 2 ahead, and the first
 * disk of each of those cells for the disk PUSH_AHEAD / 4 ahead.  Only
 * hints: a disk moved since is prefetched at its old place. */
#define PUSH_AHEAD 16
static inline void push_prefetch(const push_disk *P, const int32_t *head, const int32_t *queue,
				 int32_t qhead, int32_t n, int32_t m)
{
	int32_t q1 = qhead + PUSH_AHEAD, q2 = qhead + PUSH_AHEAD / 2, q3 = qhead + PUSH_AHEAD / 4;
	__builtin_prefetch(&P[queue[q1 >= n ? q1 - n : q1]]);
	const push_disk *d2 = &P[queue[q2 >= n ? q2 - n : q2]], *d3 = &P[queue[q3 >= n ? q3 - n : q3]];
	int32_t cx = mc_cell1(d2->x, m), cy = mc_cell1(d2->y, m);
	int32_t c0 = cx > 0 ? cx - 1 : cx;
	for (int32_t a = -1; a <= 1; a++) {
		int32_t r = cy + a < 0 ? m - 1 : cy + a >= m ? 0 : cy + a;
		__builtin_prefetch(&head[r * m + c0]);
	}
	cx = mc_cell1(d3->x, m);
	cy = mc_cell1(d3->y, m);
	for (int32_t a = -1; a <= 1; a++)
		for (int32_t b = -1; b <= 1; b++) {
			int32_t r = cy + a < 0 ? m - 1 : cy + a >= m ? 0 : cy + a;
			int32_t c = cx + b < 0 ? m - 1 : cx + b >= m ? 0 : cx + b;
			int32_t j = head[r * m + c];
			if (j >= 0)
				__builtin_prefetch(&P[j]);
		}
}

static int push_apart(gf_engine *e, double sigma, double maxpush)
{
	int32_t n = e->n, m = (int32_t)floor(1.0 / e->sigma);
	if (m > 16384) m = 16384;
	if (m < 3) m = 1;   /* small boxes: one cell, every pair */
	int32_t cells = m * m;
	int32_t *head = malloc(sizeof(*head) * (size_t)cells), *queue = malloc(sizeof(*queue) * (size_t)n);
	push_disk *P = malloc(sizeof(*P) * (size_t)n);
	if (!head || !queue || !P) {
		free(head); free(queue); free(P);
		return -ENOMEM;
	}
	for (int32_t c = 0; c < cells; c++)
		head[c] = -1;
	for (int32_t i = n - 1; i >= 0; i--) {   /* each list in storage order */
		int32_t c = mc_cell1(e->p[i].x, m) + m * mc_cell1(e->p[i].y, m);
		P[i] = (push_disk){ .x = e->p[i].x, .y = e->p[i].y, .next = head[c], .prev = -1, .cell = c,
				    .queued = 1 };
		if (head[c] >= 0) P[head[c]].prev = i;
		head[c] = i;
		queue[i] = i;
	}
	double lim = sigma * sigma * (1.0 + 1e-9), to = sigma * (1.0 + PUSH_MARGIN);
	uint64_t pushes = 0, budget = (uint64_t)(maxpush * (double)n);
	int32_t qhead = 0, qlen = n;
	while (qlen > 0 && pushes < budget) {
		if (qlen > PUSH_AHEAD && m > 1)
			push_prefetch(P, head, queue, qhead, n, m);
		int32_t k = queue[qhead];
		qhead = qhead + 1 == n ? 0 : qhead + 1;
		qlen--;
		P[k].queued = 0;
		int32_t cx = mc_cell1(P[k].x, m), cy = mc_cell1(P[k].y, m), nb = m > 1 ? 3 : 1;
		int32_t cols[3] = { cx, cx > 0 ? cx - 1 : m - 1, cx < m - 1 ? cx + 1 : 0 };
		int32_t rows[3] = { cy, cy > 0 ? cy - 1 : m - 1, cy < m - 1 ? cy + 1 : 0 };
		/* no wrap while the 3 x 3 cells are inside the box and k has
		 * moved less than 1/4 - 2 cells (mc_wrap) */
		double x0 = P[k].x, y0 = P[k].y, room = 0.25 - 2.0 / m;
		int wrap = m < 9 || cx < 1 || cy < 1 || cx > m - 2 || cy > m - 2;
		for (int32_t a = 0; a < nb; a++)
			for (int32_t b = 0; b < nb; b++) {
				int32_t c = cols[b] + m * rows[a];
				for (int32_t j = head[c], jn; ; j = jn) {
					double ux, uy, d2;
					j = wrap ? push_find(P, j, k, lim, 1, &ux, &uy, &d2)
						 : push_find(P, j, k, lim, 0, &ux, &uy, &d2);
					if (j < 0)
						break;
					jn = P[j].next;
					double d = sqrt(d2);
					if (d < 1e-12 * sigma) { ux = 1.0; uy = 0.0; d = 1.0; }
					double h = 0.5 * (to - d) * PUSH_OMEGA / d;
					push_move(P, head, k, -h * ux, -h * uy, m, &jn, queue, qhead, &qlen, n);
					push_move(P, head, j, h * ux, h * uy, m, &jn, queue, qhead, &qlen, n);
					pushes++;
					wrap |= !(fabs(P[k].x - x0) < room && fabs(P[k].y - y0) < room);
				}
			}
	}
	for (int32_t i = 0; i < n; i++) {
		e->p[i].x = P[i].x;
		e->p[i].y = P[i].y;
	}
	free(head); free(queue); free(P);
	return qlen > 0 ? -EAGAIN : 0;
}

/* The dense fluid start (init: random, FLUID_MIN_NU < nu <= FLUID_MAX_NU).
 * Above hard-disk melting (nu ~ 0.72) no equilibrium sampler melts the
 * lattice: it is the stable state, and 20 Metropolis sweeps left 87 % of
 * the disks crystalline at nu = 0.8.  So the start is a fluid compressed
 * past freezing faster than it can order, as a fast Lubachevsky-Stillinger
 * compression makes one (docs/crystal.md, "The dense fluid start"):
 * random sequential addition at nu = FLUID_RSA_NU (no lattice anywhere),
 * FLUID_SWEEPS sweeps in which each disk makes a Metropolis trial move
 * with a diameter of its own (overlap if the distance < (s_i + s_j)/2)
 * and, if it is accepted, grows by FLUID_GROW of the room it has there,
 * min_j (2 r_ij - s_j), capped at sigma (local growth: nothing waits for
 * the closest pair of all N; 0.3 -> ~0.5), then every disk is given sigma
 * and push_apart removes the overlaps.  The caller's melt sweeps at sigma
 * follow.  Above FLUID_MAX_NU the push grows costly (~170 pushes per disk
 * at 0.82, ~600 at 0.84) and the state is a crystal anyway.  *delta: the
 * last Metropolis step.  Returns 0, -EAGAIN if the push jams, or -ENOMEM. */
#define FLUID_MIN_NU 0.72
#define FLUID_MAX_NU 0.82
#define FLUID_RSA_NU 0.3
#define FLUID_SWEEPS 4
#define FLUID_GROW 0.5
#define FLUID_PUSHES 500.0
static int compress_start(gf_engine *e, double *delta)
{
	double st = e->sigma, s0 = st * sqrt(FLUID_RSA_NU / e->cfg.area_fraction);
	int r = place_rsa(e, s0);
	if (r < 0)
		return r;
	int32_t n = e->n, m = (int32_t)floor(1.0 / ((1.0 + MC_DMAX) * st));
	if (m > 16384) m = 16384;
	if (m < 3) m = 1;
	int32_t cells = m * m;
	size_t na = (size_t)n + 3;   /* mc_room reads up to 3 past the last disk */
	double *x = calloc(na, sizeof(*x)), *y = calloc(na, sizeof(*y));
	double *g = calloc(na, sizeof(*g)), *tx = calloc(na, sizeof(*tx));
	double *ty = calloc(na, sizeof(*ty)), *tg = calloc(na, sizeof(*tg));
	int32_t *start = malloc(sizeof(*start) * ((size_t)cells + 1));
	int32_t *cnt = malloc(sizeof(*cnt) * (size_t)cells);
	if (!x || !y || !g || !tx || !ty || !tg || !start || !cnt) {
		free(x); free(y); free(g); free(tx); free(ty); free(tg); free(start); free(cnt);
		return -ENOMEM;
	}
	for (int32_t i = 0; i < n; i++) {
		tx[i] = e->p[i].x;
		ty[i] = e->p[i].y;
		tg[i] = s0;
	}
	double dl = 0.1 * s0, st2 = st * st;
	for (int sw = 0; sw < FLUID_SWEEPS; sw++) {
		mc_sort(tx, ty, tg, n, m, start, cnt, x, y, g);
		uint64_t acc = 0;
		for (int32_t k = 0; k < n; k++) {
			double px = le_wrap1(x[k] + dl * (2.0 * gsl_rng_uniform(e->rng) - 1.0));
			double py = le_wrap1(y[k] + dl * (2.0 * gsl_rng_uniform(e->rng) - 1.0));
			int32_t cx = mc_cell1(px, m), cy = mc_cell1(py, m), nb = m > 1 ? 3 : 1;
			int32_t cols[3] = { cx, cx > 0 ? cx - 1 : m - 1, cx < m - 1 ? cx + 1 : 0 };
			int32_t rows[3] = { cy, cy > 0 ? cy - 1 : m - 1, cy < m - 1 ? cy + 1 : 0 };
			double room = st;   /* the largest diameter k may have at (px, py) */
			int wrap = mc_edge(cx, cy, m);
			if (!wrap) {   /* each row's three cells are contiguous */
				for (int32_t a = 0; a < 3 && room >= g[k] * (1.0 + 1e-9); a++)
					room = mc_room(x, y, g, start[rows[a] * m + cx - 1], start[rows[a] * m + cx + 2],
						       k, px, py, st2, room, e->simd);
				nb = 0;   /* done */
			}
			for (int32_t a = 0; a < nb && room >= g[k]; a++)
				for (int32_t b = 0; b < nb && room >= g[k]; b++) {
					int32_t c = cols[b] + m * rows[a];
					for (int32_t j = start[c]; j < start[c + 1]; j++) {
						double ux = le_wrap1(x[j] - px), uy = le_wrap1(y[j] - py);
						double d2 = ux * ux + uy * uy;
						if (j == k || !(d2 < st2))
							continue;
						double rj = 2.0 * sqrt(d2) - g[j];
						if (rj < room) room = rj;
						if (room < g[k] * (1.0 + 1e-9))
							break;
					}
				}
			if (room >= g[k] * (1.0 + 1e-9)) {
				x[k] = px;
				y[k] = py;
				g[k] += FLUID_GROW * (room - g[k]);
				if (g[k] > st) g[k] = st;
				acc++;
			}
		}
		dl = mc_step(dl, acc, (uint64_t)n, st);
		double *t;
		t = tx; tx = x; x = t;
		t = ty; ty = y; y = t;
		t = tg; tg = g; g = t;
	}
	for (int32_t i = 0; i < n; i++) {
		e->p[i].x = tx[i];
		e->p[i].y = ty[i];
	}
	free(x); free(y); free(g); free(tx); free(ty); free(tg); free(start); free(cnt);
	*delta = dl;
	r = push_apart(e, st, FLUID_PUSHES);
	return r;
}

/* Returns 1 for a lattice start (to be melted by collisions), 0 for a
 * random one, or -errno. */
int init_positions(gf_engine *e, char *err, size_t errlen)
{
	int r;
	double nu = e->cfg.area_fraction, delta;
	if (e->cfg.init == GF_INIT_RANDOM && nu <= RSA_MAX_NU) {
		r = place_rsa(e, e->sigma);
		if (r == 0)
			return 0;
		if (r == -ENOMEM) {
			snprintf(err, errlen, "out of memory placing %d disks", e->n);
			return r;
		}
	}
	if (e->cfg.init == GF_INIT_RANDOM && nu > FLUID_MIN_NU && nu <= FLUID_MAX_NU) {
		r = compress_start(e, &delta);
		if (r == 0)
			r = mc_melt(e, e->sigma, e->cfg.melt, &delta);
		if (r == -ENOMEM) {
			snprintf(err, errlen, "out of memory compressing the start of %d disks", e->n);
			return r;
		}
		if (r == 0)
			return 0;
		/* jammed: the lattice start below */
	}
	double spacing;
	r = place_lattice(e, &spacing, err, errlen);
	if (r == -EINVAL && e->cfg.init == GF_INIT_RANDOM && nu > FLUID_MIN_NU && nu <= FLUID_MAX_NU) {
		size_t l = strlen(err);
		snprintf(err + l, errlen - l, " (the dense fluid start jammed too)");
	}
	if (r < 0 || e->cfg.init == GF_INIT_LATTICE)
		return r < 0 ? r : 1;
	/* the first step: the lattice's free gap, at least 0.01 sigma */
	delta = spacing - e->sigma;
	if (!(delta > 0.01 * e->sigma)) delta = 0.01 * e->sigma;
	if (delta > MC_DMAX * e->sigma) delta = MC_DMAX * e->sigma;
	r = mc_melt(e, e->sigma, e->cfg.melt, &delta);
	if (r < 0)
		snprintf(err, errlen, "out of memory melting the start of %d disks", e->n);
	return r;
}

/* Gaussian fluctuations with exactly zero mean and granular temperature T
 * (T = sum C^2 / (2 N sigma^2)), plus the shear profile gamma y x.
 * gamma < 0: keep the current fluctuations, only rescale them to T. */
void init_velocities(gf_engine *e, double T, double gamma)
{
	int32_t n = e->n;
	double s = e->sigma * sqrt(T);
	if (gamma >= 0.0)
		for (int32_t i = 0; i < n; i++) {
			e->p[i].vx = gsl_ran_gaussian_ziggurat(e->rng, s);
			e->p[i].vy = gsl_ran_gaussian_ziggurat(e->rng, s);
		}
	double mx = 0, my = 0;
	for (int32_t i = 0; i < n; i++) { mx += e->p[i].vx; my += e->p[i].vy; }
	mx /= n; my /= n;
	double k = 0;
	for (int32_t i = 0; i < n; i++) {
		e->p[i].vx -= mx;
		e->p[i].vy -= my;
		k += e->p[i].vx * e->p[i].vx + e->p[i].vy * e->p[i].vy;
	}
	double f = k > 0 ? sqrt(2.0 * n * e->sigma2 * T / k) : 0.0;
	for (int32_t i = 0; i < n; i++) {
		e->p[i].vx *= f;
		e->p[i].vy *= f;
		if (gamma > 0.0)
			e->p[i].vx += gamma * e->p[i].y;
	}
}
