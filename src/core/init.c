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

/* Random sequential addition of disks of diameter sigma (e->sigma for the
 * start itself, smaller for the dense fluid start's seed) with a temporary
 * grid of cells >= sigma.  Returns 0, or -EAGAIN when the attempts run out. */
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
	while (placed < n && budget-- > 0) {
		double x = gsl_rng_uniform(e->rng) - 0.5, y = gsl_rng_uniform(e->rng) - 0.5;
		int32_t cx = (int32_t)((x + 0.5) / w), cy = (int32_t)((y + 0.5) / w);
		if (cx >= m) cx = m - 1;
		if (cy >= m) cy = m - 1;
		int ok = 1;
		int reach = m < 3 ? 0 : 1;
		for (int dy = -reach; dy <= reach && ok; dy++)
			for (int dx = -reach; dx <= reach && ok; dx++) {
				int32_t c = ((cx + dx + m) % m) + m * ((cy + dy + m) % m);
				for (int32_t j = head[c]; j >= 0 && ok; j = next[j]) {
					double ux = le_wrap1(e->p[j].x - x), uy = le_wrap1(e->p[j].y - y);
					if (ux * ux + uy * uy < lim)
						ok = 0;
				}
				if (m < 3) { /* tiny boxes: check everyone */
					for (int32_t j = 0; j < placed && ok; j++) {
						double ux = le_wrap1(e->p[j].x - x), uy = le_wrap1(e->p[j].y - y);
						if (ux * ux + uy * uy < lim)
							ok = 0;
					}
				}
			}
		if (!ok)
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
	double *x = malloc(sizeof(*x) * (size_t)n), *y = malloc(sizeof(*y) * (size_t)n);
	double *tx = malloc(sizeof(*tx) * (size_t)n), *ty = malloc(sizeof(*ty) * (size_t)n);
	int32_t *start = malloc(sizeof(*start) * ((size_t)cells + 1));
	int32_t *cnt = malloc(sizeof(*cnt) * (size_t)cells);
	if (!x || !y || !tx || !ty || !start || !cnt) {
		free(x); free(y); free(tx); free(ty); free(start); free(cnt);
		return -ENOMEM;
	}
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
			int ok = 1;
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
static int push_apart(gf_engine *e, double sigma, double maxpush)
{
	int32_t n = e->n, m = (int32_t)floor(1.0 / e->sigma);
	if (m > 16384) m = 16384;
	if (m < 3) m = 1;   /* small boxes: one cell, every pair */
	int32_t cells = m * m;
	int32_t *head = malloc(sizeof(*head) * (size_t)cells);
	int32_t *next = malloc(sizeof(*next) * (size_t)n), *prev = malloc(sizeof(*prev) * (size_t)n);
	int32_t *cell = malloc(sizeof(*cell) * (size_t)n), *queue = malloc(sizeof(*queue) * (size_t)n);
	unsigned char *queued = malloc((size_t)n);
	/* positions in flat arrays: a position record is 40 bytes, and the
	 * pushes jump about (half the cost at N = 10^6) */
	double *px = malloc(sizeof(*px) * (size_t)n), *py = malloc(sizeof(*py) * (size_t)n);
	if (!head || !next || !prev || !cell || !queue || !queued || !px || !py) {
		free(head); free(next); free(prev); free(cell); free(queue); free(queued);
		free(px); free(py);
		return -ENOMEM;
	}
	for (int32_t i = 0; i < n; i++) {
		px[i] = e->p[i].x;
		py[i] = e->p[i].y;
	}
	for (int32_t c = 0; c < cells; c++)
		head[c] = -1;
	for (int32_t i = n - 1; i >= 0; i--) {
		int32_t c = mc_cell1(px[i], m) + m * mc_cell1(py[i], m);
		cell[i] = c;
		prev[i] = -1;
		next[i] = head[c];
		if (head[c] >= 0) prev[head[c]] = i;
		head[c] = i;
		queue[i] = i;
		queued[i] = 1;
	}
	double lim = sigma * sigma * (1.0 + 1e-9), to = sigma * (1.0 + PUSH_MARGIN);
	uint64_t pushes = 0, budget = (uint64_t)(maxpush * (double)n);
	int32_t qhead = 0, qlen = n;
	while (qlen > 0 && pushes < budget) {
		int32_t k = queue[qhead];
		qhead = qhead + 1 == n ? 0 : qhead + 1;
		qlen--;
		queued[k] = 0;
		int32_t cx = mc_cell1(px[k], m), cy = mc_cell1(py[k], m), nb = m > 1 ? 3 : 1;
		int32_t cols[3] = { cx, cx > 0 ? cx - 1 : m - 1, cx < m - 1 ? cx + 1 : 0 };
		int32_t rows[3] = { cy, cy > 0 ? cy - 1 : m - 1, cy < m - 1 ? cy + 1 : 0 };
		for (int32_t a = 0; a < nb; a++)
			for (int32_t b = 0; b < nb; b++) {
				int32_t c = cols[b] + m * rows[a];
				for (int32_t j = head[c], jn; j >= 0; j = jn) {
					jn = next[j];
					double ux = le_wrap1(px[j] - px[k]), uy = le_wrap1(py[j] - py[k]);
					double d2 = ux * ux + uy * uy;
					if (j == k || !(d2 < lim))
						continue;
					double d = sqrt(d2);
					if (d < 1e-12 * sigma) { ux = 1.0; uy = 0.0; d = 1.0; }
					double h = 0.5 * (to - d) * PUSH_OMEGA / d;
					int32_t pair[2] = { k, j };
					double sgn[2] = { -h, h };
					for (int q = 0; q < 2; q++) {
						int32_t i = pair[q];
						px[i] = le_wrap1(px[i] + sgn[q] * ux);
						py[i] = le_wrap1(py[i] + sgn[q] * uy);
						int32_t ci = mc_cell1(px[i], m) + m * mc_cell1(py[i], m);
						if (ci != cell[i]) {   /* relink; the walk goes on in j's old cell via jn */
							if (prev[i] >= 0) next[prev[i]] = next[i];
							else head[cell[i]] = next[i];
							if (next[i] >= 0) prev[next[i]] = prev[i];
							if (i == jn) jn = next[i];
							cell[i] = ci;
							prev[i] = -1;
							next[i] = head[ci];
							if (head[ci] >= 0) prev[head[ci]] = i;
							head[ci] = i;
						}
						if (!queued[i]) {
							int32_t t = qhead + qlen;
							queue[t >= n ? t - n : t] = i;
							qlen++;
							queued[i] = 1;
						}
					}
					pushes++;
				}
			}
	}
	for (int32_t i = 0; i < n; i++) {
		e->p[i].x = px[i];
		e->p[i].y = py[i];
	}
	free(head); free(next); free(prev); free(cell); free(queue); free(queued);
	free(px); free(py);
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
	double *x = malloc(sizeof(*x) * (size_t)n), *y = malloc(sizeof(*y) * (size_t)n);
	double *g = malloc(sizeof(*g) * (size_t)n), *tx = malloc(sizeof(*tx) * (size_t)n);
	double *ty = malloc(sizeof(*ty) * (size_t)n), *tg = malloc(sizeof(*tg) * (size_t)n);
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
