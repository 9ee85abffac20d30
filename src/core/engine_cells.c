/* engine_cells.c - the engine's cells: geometry, storage, re-sort; the kept crossings.
 *
 * The cold half of the cells (the hot half, inlined into the events and the
 * prediction, is engine_cells-inl.h): the cell geometry and the capped grid
 * of dilute scenes, allocating and growing the cells, re-sorting the disk
 * storage by cell at a synchronisation, and the side table of crossings
 * kept for disks moved on by a refused collision (engine_impl.h).
 */
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "engine_impl.h"
#include "engine_cells-inl.h"
#include "bigmem.h"

#define SHEAR_CELL_FACTOR 1.1181   /* > sqrt(1 + 1/4): contact span in s at |tau| <= 1/2 */
#define CELLS_PER_DISK 128         /* at most this many cells per disk (cell_geometry) */

/* ------------------------------------------------------------------ cells */

void cells_clear(gf_engine *e)
{
	memset(e->cnt, 0, (size_t)e->ncol * (size_t)e->nrow);
}

int cells_alloc(gf_engine *e)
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

/* A cell of a capped grid is full: more room in every cell (2 more up to
 * 8, then twice; at most 255, the counts are bytes), the disks kept in
 * their cells and order.  (List mode at nu = 0.8: a few of 10^6 cells of
 * 1.6 sigma hold 5 centres; 6 slots a cell are 9.6 bytes a disk, 8 were
 * 12.6: docs/benchmarks-engine.md section 15.) */
static int cells_grow(gf_engine *e)
{
	int32_t want = e->ccap < 8 ? e->ccap + 2 : e->ccap * 2;
	int32_t cap = want > 255 ? 255 : want;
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

/* Cells hold up to CELL_CAP disk indices in a small array: a cell is at most
 * 1.4 x 1.25 sigma, which four disks can't be packed beyond (split it in
 * 2 x 2 parts, each with a diagonal below sigma); more means an overlap.
 * Cells of a capped grid (cell_geometry) are larger: there a full cell
 * gets more room for all (cells_grow). */
void cell_insert(gf_engine *e, int32_t i, int32_t c)
{
	e->d[i].cell = c;
	int32_t k = e->cnt[c];
	/* (list mode: centres may be closer than sigma, the cells grow too) */
	if (k >= e->ccap && (!(e->capped || e->nlist) || cells_grow(e) < 0)) {
		if (e->capped || e->nlist)   /* 255 disks in a cell of a dilute scene, or out of memory */
			engine_fail(e, GF_EOVERLAP, "cell %d of the %s cannot hold more than "
			            "%d disks (disk %d joining) at t = %.12g", c,
			            e->nlist ? "neighbour lists' grid" : "dilute grid", e->ccap, i,
			            engine_abs_time(e, e->now));
		else
			engine_fail(e, GF_EOVERLAP, "cell %d would hold more than %d disks (disk %d "
			            "joining): disks overlap at t = %.12g", c, CELL_CAP, i,
			            engine_abs_time(e, e->now));
		return;
	}
	e->cellv[(size_t)c * e->ccap + k] = i;
	e->cnt[c] = (uint8_t)(k + 1);
}

/* Cells at least f sigma wide and sigma high, as small as that allows, but
 * at most CELLS_PER_DISK per disk: at nu = 1e-5 the sigma-sized grid has
 * pi / (4 f nu) ~ 7e4 cells per disk (1.2 GB and seconds to build at
 * N = 1024, and ~10^4 crossings per collision).  The cap binds below
 * nu = pi / (4 f CELLS_PER_DISK) = 0.0055 (0.0061 without shear); larger
 * cells find the same neighbours, they only hold more disks (cells_grow). */
void cell_geometry(gf_engine *e)
{
	if (e->nlist) {
		/* lists: the cells hold centres, side >= rcut (nl_near's margin
		 * within it) and the 2^-25 by which a centre rounded on loading
		 * may lie from the one its cell was found for (engine_state.c,
		 * nlist_restore); under shear the columns (in s) rcut sqrt(1 + 1/4)
		 * wide (engine_nlist.c); not on a grid of fewer than 4 or too
		 * many cells */
		double skin = e->gamma > 0 ? NL_SKIN_SHEAR : e->nl_skin_v5 ? NL_SKIN_V5 : NL_SKIN;
		/* (version 5's grid, for a state it wrote, had no allowance: its
		 * centres were doubles) */
		double err2 = e->nl_skin_v5 ? 0.0 : 2.0 * NL_CENTRE_ERR;
		double rc = (1.0 + skin) * e->sigma + err2, w = rc + err2;
		double m = floor(1.0 / (w * (1.0 + 1e-8)));
		double mc = e->gamma > 0 ? floor(1.0 / (SHEAR_CELL_FACTOR * w * (1.0 + 1e-8))) : m;
		if (mc >= 4 && mc * m <= (double)CELLS_PER_DISK * e->n) {
			e->ncol = (int32_t)mc;
			e->nrow = (int32_t)m;
			e->wcol = e->inv_ncol = 1.0 / mc;
			e->hrow = 1.0 / m;
			e->capped = 0;
			e->small = 0;
			e->nl_rc2 = rc * rc * (1.0 + 1e-9);
			e->nl_h2 = 0.25 * skin * skin * e->sigma2;
			e->nl_shear = e->gamma > 0;
			e->wrap_le = e->nl_shear;
			return;
		}
		e->nlist = 0;
	}
	double f = e->gamma > 0 ? SHEAR_CELL_FACTOR : 1.0;
	/* in doubles until capped: at nu = 1e-20 a side has more cells than an
	 * int32 holds, and cell indices are int32 (so at most INT32_MAX cells,
	 * which binds above N = 1.7e7 in a dilute scene) */
	double nc = floor(1.0 / (f * e->sigma) * (1.0 - 1e-12)), nr = floor(1.0 / e->sigma * (1.0 - 1e-12));
	double cells = nc * nr, most = fmin((double)CELLS_PER_DISK * e->n, (double)INT32_MAX);
	e->capped = cells > most;
	if (e->capped) {
		double s = sqrt(most / cells);
		nc = floor(nc * s);
		nr = floor(nr * s);
	}
	e->ncol = (int32_t)nc;
	e->nrow = (int32_t)nr;
	if (e->ncol < 1) e->ncol = 1;
	if (e->nrow < 1) e->nrow = 1;
	e->wcol = 1.0 / e->ncol;
	e->inv_ncol = 1.0 / e->ncol;
	e->hrow = 1.0 / e->nrow;
	e->small = e->cfg.force_small || e->ncol < 4 || e->nrow < 4;
	e->nl_shear = 0;
	e->wrap_le = e->small;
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
int sparse_cells(const gf_engine *e)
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
void resort_by_cell(gf_engine *e)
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

/* ---------------------------------------------- kept crossings (e->xo) */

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
void xo_put(gf_engine *e, int32_t i, double t, int32_t cell, int32_t wrap)
{
	if (2 * (e->xo_n + 1) > e->xo_cap && xo_grow(e) < 0) {
		engine_fail(e, ENOMEM, "out of memory for the kept crossings (%d)", e->xo_n);
		return;
	}
	xover *x = xo_find(e, i);
	if (!x->used)
		e->xo_n++;
	*x = (xover){ t, i, cell, wrap, 1 };
	e->d[i].flags |= DF_XO;
}

/* Forget disk i's kept crossing (linear probing: shift the cluster back). */
void xo_del(gf_engine *e, int32_t i)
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

void xo_clear(gf_engine *e)
{
	for (int32_t i = 0; i < e->n; i++)
		e->d[i].flags &= (uint8_t)~DF_XO;
	if (e->xo)
		memset(e->xo, 0, sizeof(*e->xo) * (size_t)e->xo_cap);
	e->xo_n = 0;
}

/* Disk i is about to move on without a new crossing (a collision refused
 * by round-off): keep the crossing of where it is now. */
void crossing_keep(gf_engine *e, int32_t i, const gf_pos *was)
{
	if (e->small || e->nlist || (e->d[i].flags & DF_XO))
		return;
	int32_t cell, wrap;
	double t = crossing_time(e, was, e->d[i].cell, &cell, &wrap);
	xo_put(e, i, t, cell, wrap);
}
