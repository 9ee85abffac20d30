/* init.c - initial states: non-overlapping disks at any density, velocities.
 *
 * init: random.  Up to RSA_MAX_NU disks are placed by random sequential
 * addition (the RSA jamming limit in 2D is about 0.547, and attempts grow
 * steeply before it).  Above (or if RSA runs out of attempts) the dense
 * random start: the lattice below, then cfg.melt hard-disk Metropolis
 * sweeps (mc_melt: cfg.melt * N single-disk trial moves), which sample the
 * equilibrium hard-disk positions at this density; the velocities are then
 * Maxwellian, independent of the positions as in equilibrium.  No
 * event-driven melt: at N = 10^6 a sweep costs ~0.15 CPU seconds, an
 * elastic collision per disk ~3.5 (docs/benchmarks-engine.md).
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

/* Random sequential addition with a temporary grid of cells >= sigma.
 * Returns 0, or -EAGAIN when the attempts run out. */
static int place_rsa(gf_engine *e)
{
	int32_t n = e->n, m = (int32_t)floor(1.0 / e->sigma);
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
					if (ux * ux + uy * uy < e->sigma2 * (1.0 + 1e-9))
						ok = 0;
				}
				if (m < 3) { /* tiny boxes: check everyone */
					for (int32_t j = 0; j < placed && ok; j++) {
						double ux = le_wrap1(e->p[j].x - x), uy = le_wrap1(e->p[j].y - y);
						if (ux * ux + uy * uy < e->sigma2 * (1.0 + 1e-9))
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

/* Sort the positions (x, y) by cell into (ox, oy), cell ranges in
 * start[0..m*m] (counting sort; cnt: m*m scratch). */
static void mc_sort(const double *x, const double *y, int32_t n, int32_t m, int32_t *start,
		    int32_t *cnt, double *ox, double *oy)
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
	}
}

/* Hard-disk Metropolis from the current (non-overlapping) positions:
 * sweeps * N trial moves, each sweep over the disks in cell order, each
 * disk displaced uniformly in [-delta, delta]^2 and kept if it overlaps
 * nobody.  delta starts at the free gap of the start (at least 0.01 sigma)
 * and is rescaled after each sweep towards an acceptance of MC_ACCEPT,
 * within [1e-3, MC_DMAX] sigma.  The disks are sorted by cell (side >=
 * sigma + MC_DMAX sigma) at the start of each sweep and stay in their
 * sweep-start cell's list while they move: a disk moves by at most delta
 * per coordinate in a sweep, so every disk within sigma of a trial
 * position is listed in the 3 x 3 cells around the trial position's cell.
 * The positions are written back in cell order (storage sorted by cell, as
 * the engine likes it).  Returns 0 or -ENOMEM. */
#define MC_ACCEPT 0.3
#define MC_DMAX 0.5
static int mc_melt(gf_engine *e, double sweeps, double gap)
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
	double lim = e->sigma2 * (1.0 + 1e-9);
	double delta = gap > 0.01 * e->sigma ? gap : 0.01 * e->sigma;
	if (delta > MC_DMAX * e->sigma) delta = MC_DMAX * e->sigma;
	for (uint64_t done = 0; done < moves;) {
		mc_sort(tx, ty, n, m, start, cnt, x, y);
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
		/* next sweep's step */
		double f = (double)acc / (double)tried / MC_ACCEPT;
		f = f < 0.5 ? 0.5 : f > 2.0 ? 2.0 : f;
		delta *= f;
		if (delta > MC_DMAX * e->sigma) delta = MC_DMAX * e->sigma;
		if (delta < 1e-3 * e->sigma) delta = 1e-3 * e->sigma;
		double *t;
		t = tx; tx = x; x = t;
		t = ty; ty = y; y = t;
	}
	for (int32_t i = 0; i < n; i++) {
		e->p[i].x = tx[i];
		e->p[i].y = ty[i];
	}
	free(x); free(y); free(tx); free(ty); free(start); free(cnt);
	return 0;
}

/* Returns 1 for a lattice start (to be melted by collisions), 0 for a
 * random one, or -errno. */
int init_positions(gf_engine *e, char *err, size_t errlen)
{
	int r;
	if (e->cfg.init == GF_INIT_RANDOM && e->cfg.area_fraction <= RSA_MAX_NU) {
		r = place_rsa(e);
		if (r == 0)
			return 0;
		if (r == -ENOMEM) {
			snprintf(err, errlen, "out of memory placing %d disks", e->n);
			return r;
		}
	}
	double spacing;
	r = place_lattice(e, &spacing, err, errlen);
	if (r < 0 || e->cfg.init == GF_INIT_LATTICE)
		return r < 0 ? r : 1;
	r = mc_melt(e, e->cfg.melt, spacing - e->sigma);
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
