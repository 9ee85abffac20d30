/* engine_nlist.c - neighbour lists with a shell ("bounding neighbourhoods").
 *
 * Donev, Torquato & Stillinger, J. Comput. Phys. 202, 737 (2005), in two
 * dimensions: each disk i has a list centre c_i, its
 * position when its list was built, and stays within h = NL_SKIN sigma / 2
 * of it until its exit event (predict(): a single quadratic root).  Two
 * disks can only touch while |c_i - c_j| < sigma + 2 h, so i's list holds
 * exactly the j with |c_i - c_j| < rcut = (1 + NL_SKIN) sigma + 2
 * NL_CENTRE_ERR (with a 1e-9 margin in the square for round-off), and a
 * prediction scans only it.  The centres are floats (8 bytes a disk, not
 * 16): a centre is the position rounded, which the disk starts 2^-26 from
 * at most, and both the criterion and the exit read the stored value, so
 * the argument holds as it is.  NL_CENTRE_ERR covers a state saved with
 * double centres (before the floats): rounded on loading, such a centre
 * may have its disk up to 2^-25 outside the shell until its next exit.  At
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
 * tau.  So i's list holds the j whose centres come nearer than rcut (with
 * the shell NL_SKIN_SHEAR = 0.4: rcut = 1.4 sigma, h = 0.2 sigma) at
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
#include "engine_nlist-inl.h"
#include "bigmem.h"

#define NL_CAP0 16          /* wide lists: entries per list at first (12 and the scan's padding of 4) */
#define NL_POOL0 64         /* pool chunks at first (more as lists overflow their slots) */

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

/* ------------------------------------------------------------- storage
 *
 * Compact lists (engine_nlist-inl.h has the node layout and the decoding):
 * from NL_COMPACT_MIN disks on (below, int32 lists as before: no
 * decoding), 16 bytes of slot per disk hold lists of up to NL_SLOT entries (at
 * nu = 0.8 they hold 4-9, mean 6-7), longer ones continue in chunks of a
 * shared pool, so no list's length sets the room of all.  An entry is
 * j - i (mod n) in 16 bits; if one does not fit (n > 65536 and the pair
 * far apart in storage: a disk whose centre wandered since the last
 * re-sort), every list turns wide -- int32 storage indices, nl_cap per
 * list -- until the next full build (nlist_build_all) tries compact again.
 * The lists hold the same entries either way, so the events do not
 * depend on it. */

static void compact_free(gf_engine *e)
{
	free(e->nls);
	free(e->nlp);
	e->nls = e->nlp = NULL;
	e->nlp_cap = e->nlp_top = 0;
	e->nlp_free = -1;
}

static int compact_alloc(gf_engine *e)
{
	compact_free(e);
	e->nls = big_alloc(sizeof(*e->nls) * NL_SLOT * (size_t)e->n);
	e->nlp = malloc(sizeof(*e->nlp) * NL_SLOT * NL_POOL0);
	e->nlp_cap = NL_POOL0;
	return e->nls && e->nlp ? 0 : -ENOMEM;
}

void nlist_drop_saved(gf_engine *e)
{
	free(e->nl_c_saved);
	e->nl_c_saved = NULL;
}

void nlist_free(gf_engine *e)
{
	compact_free(e);
	free(e->nlw);
	free(e->nln);
	free(e->nl_c);
	nlist_drop_saved(e);
	e->nlw = NULL;
	e->nln = NULL;
	e->nl_c = NULL;
	e->nl_cap = 0;
}

/* Compact lists for this many disks and more: below, the arrays fit in
 * the L2 cache either way and reading int32 entries in place saves the
 * decoding (~20 instructions per prediction, +3 % per collision at
 * N = 1024; docs/benchmarks-engine.md section 15). */
static int compact_wanted(const gf_engine *e)
{
	return e->n >= e->nl_compact_min;
}

static int wide_alloc(gf_engine *e)
{
	compact_free(e);
	free(e->nlw);
	e->nl_cap = NL_CAP0;
	e->nlw = big_alloc(sizeof(*e->nlw) * (size_t)e->n * NL_CAP0);
	return e->nlw ? 0 : -ENOMEM;
}

int nlist_alloc(gf_engine *e)
{
	nlist_free(e);
	if (!e->nl_span)
		e->nl_span = INT16_MAX;
	if (!e->nl_compact_min)
		e->nl_compact_min = NL_COMPACT_MIN;
	e->nln = calloc((size_t)e->n, 1);
	e->nl_c = big_alloc(sizeof(*e->nl_c) * (size_t)e->n);
	int rc = compact_wanted(e) ? compact_alloc(e) : wide_alloc(e);
	return rc == 0 && e->nln && e->nl_c ? 0 : -ENOMEM;
}

static inline int16_t *nl_chunk(const gf_engine *e, uint32_t c)
{
	return &e->nlp[(size_t)c * NL_SLOT];
}

/* A chunk of the pool (from the free list, else the pool's end, doubled
 * when full), or -1 without memory. */
static int32_t chunk_get(gf_engine *e)
{
	int32_t c = e->nlp_free;
	if (c >= 0) {
		e->nlp_free = (int32_t)nl_link(nl_chunk(e, (uint32_t)c));
		return c;
	}
	if (e->nlp_top == e->nlp_cap) {
		if (e->nlp_cap > INT32_MAX / 2)
			return -1;
		int16_t *v = realloc(e->nlp, sizeof(*v) * NL_SLOT * 2 * (size_t)e->nlp_cap);
		if (!v)
			return -1;
		e->nlp = v;
		e->nlp_cap *= 2;
	}
	return e->nlp_top++;
}

static void chunk_put(gf_engine *e, uint32_t c)
{
	nl_set_link(nl_chunk(e, c), (uint32_t)e->nlp_free);
	e->nlp_free = (int32_t)c;
}

/* The node of list i that holds entry k of nc, and k's place in it. */
static int16_t *nl_node(const gf_engine *e, int32_t i, int32_t k, int32_t nc, int32_t *at)
{
	int16_t *node = &e->nls[(size_t)i * NL_SLOT];
	int32_t base = 0;
	while (nc - base > NL_SLOT && k >= base + NL_SLOT - 2) {
		node = nl_chunk(e, nl_link(node));
		base += NL_SLOT - 2;
	}
	*at = k - base;
	return node;
}

/* j - i (mod n) in [-nl_span - 1, nl_span] into *v, or 0 if it does not
 * fit.  For n <= 65536 it always does (|j - i| < n, and the shorter way
 * round is at most n / 2); decoding i + v then lies in (-n, 2n). */
static inline int nl_encode(const gf_engine *e, int32_t i, int32_t j, int16_t *v)
{
	int32_t d = j - i;
	if (d > e->nl_span)
		d -= e->n;
	else if (d < -e->nl_span - 1)
		d += e->n;
	*v = (int16_t)d;
	return d >= -e->nl_span - 1 && d <= e->nl_span;
}

static int compact_add(gf_engine *e, int32_t i, int16_t v)
{
	int32_t nc = e->nln[i], at = -1;
	int16_t *node = nc ? nl_node(e, i, nc - 1, nc, &at) : &e->nls[(size_t)i * NL_SLOT];
	if (at == NL_SLOT - 1) {   /* the last node is full: its last two entries move on */
		int32_t c = chunk_get(e);
		if (c < 0)
			return -ENOMEM;
		node = nl_node(e, i, nc - 1, nc, &at);   /* (it may be a chunk: the pool may have moved) */
		int16_t *ch = nl_chunk(e, (uint32_t)c);
		ch[0] = node[NL_SLOT - 2];
		ch[1] = node[NL_SLOT - 1];
		ch[2] = v;
		nl_set_link(node, (uint32_t)c);
	} else
		node[at + 1] = v;
	e->nln[i] = (uint8_t)(nc + 1);
	return 0;
}

/* Entry q of i's compact list replaced by the last, one entry fewer: a
 * last chunk left with two entries goes back into the node before it. */
static void compact_del(gf_engine *e, int32_t i, int32_t q)
{
	int32_t nc = e->nln[i], a, b;
	int16_t *last = nl_node(e, i, nc - 1, nc, &b), *node = nl_node(e, i, q, nc, &a);
	node[a] = last[b];
	if (b == 2 && nc > NL_SLOT) {   /* the last node is a chunk holding 3 entries */
		int16_t *prev = nl_node(e, i, nc - 4, nc, &a);
		uint32_t c = nl_link(prev);
		prev[NL_SLOT - 2] = last[0];
		prev[NL_SLOT - 1] = last[1];
		chunk_put(e, c);
	}
	e->nln[i] = (uint8_t)(nc - 1);
}

/* i's list emptied (its chunks back to the pool; each chunk's link is
 * read before chunk_put overwrites it). */
static void nl_clear(gf_engine *e, int32_t i)
{
	if (!e->nlw) {
		const int16_t *node = &e->nls[(size_t)i * NL_SLOT];
		uint32_t c = 0;
		int held = 0;
		for (int32_t left = e->nln[i]; left > NL_SLOT; left -= NL_SLOT - 2) {
			uint32_t nx = nl_link(node);
			if (held)
				chunk_put(e, c);
			c = nx;
			held = 1;
			node = nl_chunk(e, c);
		}
		if (held)
			chunk_put(e, c);
	}
	e->nln[i] = 0;
}

int32_t nlist_get(const gf_engine *e, int32_t i, int32_t *out)
{
	if (e->nlw) {
		memcpy(out, &e->nlw[(size_t)i * e->nl_cap], sizeof(*out) * e->nln[i]);
		return e->nln[i];
	}
	return nl_decode(e, i, out);
}

/* Every list from compact to wide (an entry did not fit in 16 bits). */
static int nlist_widen(gf_engine *e)
{
	int32_t most = 0;
	for (int32_t i = 0; i < e->n; i++)
		most = e->nln[i] > most ? e->nln[i] : most;
	int32_t cap = NL_CAP0;
	while (cap < most + 5 && cap < 256)
		cap *= 2;
	int32_t *v = big_alloc(sizeof(*v) * (size_t)e->n * (size_t)cap), buf[NL_MAX + NL_SLOT];
	if (!v)
		return -ENOMEM;
	for (int32_t i = 0; i < e->n; i++) {
		nl_decode(e, i, buf);
		memcpy(&v[(size_t)i * cap], buf, sizeof(*v) * e->nln[i]);
	}
	compact_free(e);
	e->nlw = v;
	e->nl_cap = cap;
	return 0;
}

/* A wide list is full (its entries and the padding): twice the room in
 * every list (at most 255 entries, the counts are bytes), entries kept. */
static int nlist_grow(gf_engine *e)
{
	int32_t cap = e->nl_cap * 2 > 256 ? 256 : e->nl_cap * 2;
	if (cap <= e->nl_cap)
		return -ENOSPC;
	int32_t *v = big_alloc(sizeof(*v) * (size_t)e->n * (size_t)cap);
	if (!v)
		return -ENOMEM;
	for (int32_t i = 0; i < e->n; i++)
		memcpy(&v[(size_t)i * cap], &e->nlw[(size_t)i * e->nl_cap], sizeof(*v) * e->nln[i]);
	free(e->nlw);
	e->nlw = v;
	e->nl_cap = cap;
	return 0;
}

void nlist_add(gf_engine *e, int32_t i, int32_t j)
{
	int16_t v;
	int rc = 0;
	if (e->nln[i] >= NL_MAX - 4)
		rc = -ENOSPC;
	else if (!e->nlw && nl_encode(e, i, j, &v))
		rc = compact_add(e, i, v);
	else if (!e->nlw && (rc = nlist_widen(e)) < 0)
		;
	else if (e->nln[i] + 4 >= e->nl_cap)
		rc = nlist_grow(e);
	if (rc == 0 && e->nlw)
		e->nlw[(size_t)i * e->nl_cap + e->nln[i]++] = j;
	if (rc < 0)
		engine_fail(e, ENOMEM, "the neighbour list of disk %d cannot hold more than %d "
			    "entries (out of memory, or the disks overlap)", e->d[i].id, e->nln[i]);
}

void nlist_remove(gf_engine *e, int32_t i, int32_t j)
{
	int32_t k = e->nln[i];
	if (e->nlw) {
		int32_t *v = &e->nlw[(size_t)i * e->nl_cap];
		for (int32_t q = 0; q < k; q++)
			if (v[q] == j) {
				v[q] = v[k - 1];
				e->nln[i] = (uint8_t)(k - 1);
				return;
			}
		return;
	}
	int32_t buf[NL_MAX + NL_SLOT];
	nl_decode(e, i, buf);
	for (int32_t q = 0; q < k; q++)
		if (buf[q] == j) {
			compact_del(e, i, q);
			return;
		}
}

/* The list criterion between two centres (minimum image, no shear):
 * symmetric bit for bit, since d(j, i) = -d(i, j) exactly. */
static inline int nl_near(const gf_engine *e, const struct nl_ctr *a, const struct nl_ctr *b)
{
	double dx = le_min_image1((double)b->x - a->x), dy = le_min_image1((double)b->y - a->y);
	return dx * dx + dy * dy < e->nl_rc2;
}

/* The list criterion under shear between two centres (s, y): their lab
 * separation (ds + tau dy, dy) comes below rcut at some tau in [-1/2, 1/2]
 * (the least square at tau = -ds / dy, clamped).  Symmetric bit for bit:
 * (-ds) / (-dy) = ds / dy and the sum changes sign exactly. */
static inline int nl_near_sheared(const gf_engine *e, const struct nl_ctr *a, const struct nl_ctr *b)
{
	double ds = le_min_image1((double)b->x - a->x), dy = le_min_image1((double)b->y - a->y);
	double t = dy != 0.0 ? -ds / dy : 0.0;
	t = t < -0.5 ? -0.5 : t > 0.5 ? 0.5 : t;
	double dx = ds + t * dy;
	return dx * dx + dy * dy < e->nl_rc2;
}

/* nlist_add, its usual cases inline (a list with room: in its slot if
 * compact; the full build at each synchronisation makes ~7 per disk). */
static inline void nl_add(gf_engine *e, int32_t i, int32_t j)
{
	int32_t nc = e->nln[i];
	int16_t v;
	if (e->nlw && nc + 4 < e->nl_cap) {
		e->nlw[(size_t)i * e->nl_cap + nc] = j;
		e->nln[i] = (uint8_t)(nc + 1);
	} else if (!e->nlw && nc < NL_SLOT && nl_encode(e, i, j, &v)) {
		e->nls[(size_t)i * NL_SLOT + nc] = v;
		e->nln[i] = (uint8_t)(nc + 1);
	} else
		nlist_add(e, i, j);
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
	nlist_drop_saved(e);
	/* wide since an entry did not fit: compact again, if they all do now */
	int want = compact_wanted(e), rc = 0;
	if (want && e->nlw) {
		free(e->nlw);
		e->nlw = NULL;
		rc = compact_alloc(e);
	} else if (!want && !e->nlw)
		rc = wide_alloc(e);
	if (rc < 0) {
		engine_fail(e, ENOMEM, "out of memory for the neighbour lists");
		return;
	}
	e->nlp_top = 0;
	e->nlp_free = -1;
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
 * its sheared coordinates (s, y), s = x - tau y wrapped, each rounded to a
 * float (2^-26 at most, so the disk starts well inside its shell; the
 * criterion and the exit read the stored value).  Its cell is the stored
 * centre's (cell_of_position of the floats: engine_rebuild, nlist_rebuild),
 * which the rounding may put across a cell boundary from the position's:
 * nlist_restore checks the saved cells against the saved centres. */
static inline void nl_centre(gf_engine *e, int32_t i)
{
	e->nl_c[i] = nl_centre_of(e, &e->p[i], tau_at(e, e->p[i].t));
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
	int32_t v[NL_MAX + NL_SLOT], k = nlist_get(e, i, v);
	for (int32_t q = 0; q < k; q++)
		nlist_remove(e, v[q], i);
	nl_clear(e, i);
	nl_centre(e, i);
	int32_t c = cell_of_position(e, e->nl_c[i].x, e->nl_c[i].y, 0.0);
	if (c != e->d[i].cell) {
		cell_remove(e, i);
		cell_insert(e, i, c);
	}
	nl_gather(e, i);
}
