/* engine_nlist.c - neighbour lists with a shell ("bounding neighbourhoods").
 *
 * Donev, Torquato & Stillinger, J. Comput. Phys. 202, 737 (2005), in two
 * dimensions: each disk i has a list centre c_i, its
 * position when its list was built, and stays within h = NL_SKIN sigma / 2
 * of it until its exit event (predict(): a single quadratic root).  Two
 * disks can only touch while |c_i - c_j| < sigma + 2 h, so i's list holds
 * exactly the j with |c_i - c_j| < rcut = (1 + NL_SKIN) sigma (with a 1e-9
 * margin in the square for round-off), and a prediction scans only it.  At
 * an exit event the disk's centre moves to its position and its list is
 * rebuilt from the cells, which hold the disks by centre (cells of side
 * >= rcut, so the 3 x 3 cells around a centre hold every listed partner).
 * The lists are symmetric (i in j's iff j in i's): a rebuild removes i from
 * its old partners' lists and adds it to the new ones'.  So every list is a
 * function of the centres alone, whatever the order of its entries: a
 * restored engine rebuilds them from the saved centres (nlist_build_all)
 * and continues bit for bit.  See engine_impl.h for the invariants, and
 * docs/benchmarks-engine.md section 10 for what it buys.
 *
 * Under Lees-Edwards shear (section 11) a centre moves with the flow: it
 * keeps its sheared coordinates (s, y), s = x - tau y, stored in nl_c, and
 * its lab position at tilt tau is (s + tau y, y).  A disk's shell is about
 * that moving point (its exit: engine_predict-inl.h, le_comoving), so a
 * disk carried by the flow does not leave it, whatever the box height.
 * In (s, y) the box is a plain torus and two centres keep their sheared
 * separation (ds, dy); their lab separation (ds + tau dy, dy) changes with
 * tau.  So i's list holds the j whose centres come nearer than rcut at
 * some tau of the epoch, [-1/2, 1/2] (nl_near_sheared: 1 + 1/pi times the
 * area of the unsheared criterion), and every list stays exact until the
 * epoch's end, where all are built anew as at every synchronisation.  The
 * cells hold the centres by (s, y): listed partners are within
 * rcut sqrt(1 + 1/4) in s (cell_geometry).
 */
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "engine_impl.h"
#include "engine_cells-inl.h"
#include "bigmem.h"

#define NL_CAP0 16          /* entries per list at first (12 and the scan's padding of 4) */

int nlist_wanted(const gf_engine *e)
{
	if (e->cfg.force_small)
		return 0;
	switch (e->cfg.neighbour) {
	case GF_NEIGHBOUR_LISTS: return 1;
	case GF_NEIGHBOUR_CELLS: return 0;
	default: return e->cfg.area_fraction >= (e->gamma > 0 ? NL_AUTO_NU_SHEAR : NL_AUTO_NU);
	}
}

void nlist_free(gf_engine *e)
{
	free(e->nl);
	free(e->nln);
	free(e->nl_c);
	e->nl = NULL;
	e->nln = NULL;
	e->nl_c = NULL;
	e->nl_cap = 0;
}

int nlist_alloc(gf_engine *e)
{
	nlist_free(e);
	e->nl_cap = NL_CAP0;
	e->nl = big_alloc(sizeof(*e->nl) * (size_t)e->n * NL_CAP0);
	e->nln = calloc((size_t)e->n, 1);
	e->nl_c = big_alloc(sizeof(*e->nl_c) * (size_t)e->n);
	return e->nl && e->nln && e->nl_c ? 0 : -ENOMEM;
}

/* A list is full (its entries and the padding): twice the room in every
 * list (at most 255 entries, the counts are bytes), entries kept. */
static int nlist_grow(gf_engine *e)
{
	int32_t cap = e->nl_cap * 2 > 256 ? 256 : e->nl_cap * 2;
	if (cap <= e->nl_cap)
		return -ENOSPC;
	int32_t *v = big_alloc(sizeof(*v) * (size_t)e->n * (size_t)cap);
	if (!v)
		return -ENOMEM;
	for (int32_t i = 0; i < e->n; i++)
		memcpy(&v[(size_t)i * cap], &e->nl[(size_t)i * e->nl_cap], sizeof(*v) * e->nln[i]);
	free(e->nl);
	e->nl = v;
	e->nl_cap = cap;
	return 0;
}

static void nl_add(gf_engine *e, int32_t i, int32_t j)
{
	if (e->nln[i] + 4 >= e->nl_cap && nlist_grow(e) < 0) {
		engine_fail(e, ENOMEM, "the neighbour list of disk %d cannot hold more than %d "
			    "entries (out of memory, or the disks overlap)", e->d[i].id, e->nl_cap - 4);
		return;
	}
	e->nl[(size_t)i * e->nl_cap + e->nln[i]++] = j;
}

static void nl_remove(gf_engine *e, int32_t i, int32_t j)
{
	int32_t *v = &e->nl[(size_t)i * e->nl_cap], k = e->nln[i];
	for (int32_t q = 0; q < k; q++)
		if (v[q] == j) {
			v[q] = v[k - 1];
			e->nln[i] = (uint8_t)(k - 1);
			return;
		}
}

/* The list criterion between two centres (minimum image, no shear):
 * symmetric bit for bit, since d(j, i) = -d(i, j) exactly. */
static inline int nl_near(const gf_engine *e, const struct nl_ctr *a, const struct nl_ctr *b)
{
	double dx = le_min_image1(b->x - a->x), dy = le_min_image1(b->y - a->y);
	return dx * dx + dy * dy < e->nl_rc2;
}

/* The list criterion under shear between two centres (s, y): their lab
 * separation (ds + tau dy, dy) comes below rcut at some tau in [-1/2, 1/2]
 * (the least square at tau = -ds / dy, clamped).  Symmetric bit for bit:
 * (-ds) / (-dy) = ds / dy and the sum changes sign exactly. */
static inline int nl_near_sheared(const gf_engine *e, const struct nl_ctr *a, const struct nl_ctr *b)
{
	double ds = le_min_image1(b->x - a->x), dy = le_min_image1(b->y - a->y);
	double t = dy != 0.0 ? -ds / dy : 0.0;
	t = t < -0.5 ? -0.5 : t > 0.5 ? 0.5 : t;
	double dx = ds + t * dy;
	return dx * dx + dy * dy < e->nl_rc2;
}

/* The pair (i, j) into both lists if their centres are near. */
static inline void nl_pair(gf_engine *e, int32_t i, int32_t j)
{
	if (e->gamma > 0 ? nl_near_sheared(e, &e->nl_c[i], &e->nl_c[j]) : nl_near(e, &e->nl_c[i], &e->nl_c[j])) {
		nl_add(e, i, j);
		nl_add(e, j, i);
	}
}

/* Add to i's list (and i to theirs) the disks of the 3 x 3 cells around
 * i's cell near its centre. */
static void nl_gather(gf_engine *e, int32_t i)
{
	int32_t nb[9];
	neighbour_cells(e, e->d[i].cell, nb);
	for (int k = 0; k < 9; k++) {
		const int32_t *v = &e->cellv[(size_t)nb[k] * e->ccap];
		for (int32_t q = 0; q < e->cnt[nb[k]]; q++) {
			if (v[q] != i)
				nl_pair(e, i, v[q]);
		}
	}
}

/* The cells hold the disks (by centre) and the centres are set: every
 * list from them.  Each pair of cells once: a cell with itself and with
 * the four ahead of it (right; below left, below, below right), which on
 * a periodic grid of at least 4 x 4 cells never meet from both sides. */
void nlist_build_all(gf_engine *e)
{
	memset(e->nln, 0, (size_t)e->n);
	int32_t nx = e->ncol, ny = e->nrow, cap = e->ccap;
	for (int32_t row = 0; row < ny; row++)
		for (int32_t col = 0; col < nx; col++) {
			int32_t c = cell_index(e, col, row), na = e->cnt[c];
			if (!na)
				continue;
			int32_t cr = col + 1 == nx ? 0 : col + 1, cl = col == 0 ? nx - 1 : col - 1;
			int32_t ru = row + 1 == ny ? 0 : row + 1;
			const int32_t ahead[4] = { cell_index(e, cr, row), cell_index(e, cl, ru),
						   cell_index(e, col, ru), cell_index(e, cr, ru) };
			const int32_t *va = &e->cellv[(size_t)c * cap];
			for (int32_t qa = 0; qa < na; qa++) {
				for (int32_t qb = qa + 1; qb < na; qb++)
					nl_pair(e, va[qa], va[qb]);
				for (int k = 0; k < 4; k++) {
					const int32_t *vb = &e->cellv[(size_t)ahead[k] * cap];
					for (int32_t qb = 0; qb < e->cnt[ahead[k]]; qb++)
						nl_pair(e, va[qa], vb[qb]);
				}
			}
		}
}

/* Disk i's centre is its position at its own time: (x, y), under shear
 * its sheared coordinates (s, y), s = x - tau y wrapped (the cell of the
 * position at tau is the centre's, cell_of_position). */
static inline void nl_centre(gf_engine *e, int32_t i)
{
	const gf_pos *p = &e->p[i];
	e->nl_c[i].x = e->gamma > 0 ? le_wrap1(p->x - tau_at(e, p->t) * p->y) : p->x;
	e->nl_c[i].y = p->y;
}

void nlist_centres(gf_engine *e)
{
	for (int32_t i = 0; i < e->n; i++)
		nl_centre(e, i);
}

/* Disk i (at its own time e->now) leaves its shell: its position becomes
 * its centre, it changes cell if the centre did, and its list is rebuilt. */
void nlist_rebuild(gf_engine *e, int32_t i)
{
	const int32_t *v = &e->nl[(size_t)i * e->nl_cap];
	for (int32_t q = 0; q < e->nln[i]; q++)
		nl_remove(e, v[q], i);
	e->nln[i] = 0;
	nl_centre(e, i);
	int32_t c = cell_of_position(e, e->nl_c[i].x, e->nl_c[i].y, 0.0);
	if (c != e->d[i].cell) {
		cell_remove(e, i);
		cell_insert(e, i, c);
	}
	nl_gather(e, i);
}
