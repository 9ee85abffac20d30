/* engine_impl.h - the engine's state, shared by the engine's files and init.c.
 *
 * The engine is engine.c (the event loop, events, epochs; it includes the
 * prediction, engine_predict-inl.h), engine_cells.c and engine_cells-inl.h
 * (cells, crossing roots, kept crossings), engine_pair-inl.h (a pair's
 * contact time), engine_new.c (creation), engine_query.c (queries) and
 * engine_state.c (the exact state, the digest).
 *
 * Invariants (checked by tests/core/test-engine.c and bench/stress-check,
 * not asserted at run time):
 * - Time is kept per epoch: every time stored here is local, t_abs =
 *   epoch_base + t.  Under shear an epoch spans local t in
 *   [-1/(2 gamma), 1/(2 gamma)) and the tilt tau = gamma t gives the
 *   Lees-Edwards offset; at its end all disks are synchronised, times shift
 *   by -1/gamma and the cells are re-mapped (a global event, id n).
 *   Without shear an epoch ends after rebase_every collisions.
 * - Each disk has exactly one pending event in the calendar (collision,
 *   cell crossing, horizon or none); a collision event is valid only while
 *   the partner's collision counter equals ev_pcount.
 * - Cells live in the sheared frame (s = x - tau y, y): a disk is listed in
 *   cell col + ncol*row and moves only through crossing events, so cell
 *   bookkeeping does not grow with the box height.
 * - A disk's (x, y) is its position at its own time t; y stays in its row
 *   (so in [-1/2, 1/2) up to round-off); x is wrapped when the disk is updated.
 * - Storage is re-sorted by cell at every synchronisation; a disk's identity
 *   is d->id, and everything that leaves the engine (positions, pairs,
 *   messages) is by id.  Ties between equal event times go by storage index,
 *   a deterministic function of the state.
 * - Neighbour-list mode (e->nlist, engine_nlist.c): no crossings; each disk
 *   has a list centre c (its position at the list's build, rounded to
 *   float: the disk starts within 2^-25 of it) and stays within
 *   NL_SKIN sigma / 2 (NL_SKIN_SHEAR under shear) of that stored centre
 *   until its exit event (EV_EXIT) rebuilds its list; the list of i is
 *   exactly { j != i : |c_i - c_j| < rcut } (the minimum image, rcut =
 *   (1 + skin) sigma + 2 NL_CENTRE_ERR), kept symmetric, so it is a
 *   function of the centres alone (a snapshot saves the centres; the order
 *   of entries never matters).  The cells hold the disks by their centres.
 *   Positions are wrapped in x and y (le_wrap under shear).  Under shear a
 *   centre moves with the flow: nl_c holds its sheared coordinates (s, y),
 *   the shell is about its lab position (s + tau y, y), and a list holds
 *   the partners whose centres come within rcut at some tau of the epoch.
 */
#ifndef GF_ENGINE_IMPL_H
#define GF_ENGINE_IMPL_H

#include <stdint.h>
#include <gsl/gsl_rng.h>
#include "granflow/granflow.h"
#include "calendar.h"

/* The prediction's candidate scan in AVX2, chosen at run time (scan_avx2,
 * engine_set_simd); the crossing roots in SSE2 (first_upcross2), part of
 * every x86-64. */
#if defined(__x86_64__) && defined(__GNUC__)
#define GF_HAVE_AVX2 1
#else
#define GF_HAVE_AVX2 0
#endif
/* The list-mode predictions also built for AVX-512 (predict_lists_512),
 * chosen at run time too: functions with a target attribute, so the default
 * x86-64-v3 build has them */
#define GF_HAVE_AVX512 GF_HAVE_AVX2
/* engine_set_simd's levels (e->simd): the scans, all bitwise the same */
enum { SIMD_SCALAR = 0, SIMD_AVX2 = 1, SIMD_AVX512 = 2, SIMD_BEST = 3 };
#if defined(__SSE2__)
#define GF_HAVE_SSE2 1
#else
#define GF_HAVE_SSE2 0
#endif

enum { EV_NONE = 0, EV_COLL = 1, EV_CROSS = 2, EV_HORIZON = 3, EV_EXIT = 4 };

/* A disk is two records, both indexed by storage index: what predict()
 * reads for every candidate (gf_pos, 40 bytes, in e->p) and the rest
 * (gf_disk, 32 bytes, in e->d); with the calendar entry and the cells
 * 113-126 bytes per disk at N = 10^6 in cell mode, about 125 with the
 * neighbour lists (docs/benchmarks-engine.md, sections 7 and 15).  At
 * N = 1024 the scan's records (40 KB) stay in the L1d.  The next cell
 * crossing is not stored: predict() computes it from gf_pos and the cell
 * (crossing_time), bitwise the value a cache refreshed after every
 * collision and crossing held, except after a collision refused by
 * round-off (collide_pair: the pair recedes), which advances both disks
 * without refreshing; the crossing of the position before that advance is
 * kept for such disks in a small side table (e->xo, flag DF_XO) until
 * their next collision, crossing or rebuild.  So the event sequence is the
 * one of the cached crossing, and snapshots keep their disks/cross_*
 * fields (derived on saving, compared on loading). */
typedef struct gf_pos {
	double x, y;        /* lab position at t */
	double vx, vy;      /* lab velocity */
	double t;           /* own time (local) */
} gf_pos;

enum { DF_XO = 1 };      /* gf_disk.flags: the crossing is in the side table */

/* The collision counters are 32 bits and wrap: they are only compared for
 * equality (a collision event of i is valid while its partner's ncoll
 * equals i's ev_pcount), so a wrap misleads only if the partner collided
 * a multiple of 2^32 times between i's prediction and i's event -- 4.3e9
 * collisions of one disk before one pending event comes due, which only an
 * inelastic collapse could approach, and the collapse guard (engine.c,
 * COLLAPSE_RATIO) stops the run long before.  Snapshots keep them as
 * uint64 (disks/ncoll, disks/ev_pcount); the digest hashes them widened,
 * as before, so every digest recorded stays (a disk reaching 2^32
 * collisions, ~2e12 collisions at N = 1024, would change from there). */
typedef struct gf_disk {
	double t_last;      /* local time of the last collision (TC model) */
	uint32_t ncoll;     /* collision counter (mod 2^32): invalidates partners' events */
	uint32_t ev_pcount; /* EV_COLL: partner's ncoll at prediction */
	int32_t cell;       /* current cell (cell mode; list mode: its centre's) */
	int32_t id;         /* the disk's identity (its index at creation): storage is
	                       re-sorted by cell at every epoch, outputs use id */
	int32_t ev_partner; /* EV_COLL: partner; EV_CROSS: target cell */
	int8_t ev_type;     /* EV_* */
	int8_t ev_wrap;     /* EV_CROSS: y image shift applied when crossing (-1, 0, 1) */
	uint8_t flags;      /* DF_* */
	uint8_t pad;
} gf_disk;

/* A crossing kept for a disk whose position moved on without it (see above). */
typedef struct xover { double t; int32_t i, cell, wrap, used; } xover;

#define CELL_CAP 4

struct gf_engine {
	gf_engine_config cfg;
	int32_t n;
	double sigma, sigma2;
	double e;            /* restitution in force */
	double gamma;        /* shear rate in force */
	double tc;           /* TC duration */
	gf_pos *p;           /* kinematics by storage index */
	gf_disk *d;          /* the rest, same index */
	xover *xo;           /* open-addressing table by storage index, xo_cap slots */
	int32_t xo_cap, xo_n;
	calendar cal;        /* ids 0..n-1 disks, n the epoch end */

	/* cells (cell mode) */
	int small;           /* all-pairs mode */
	int32_t ncol, nrow;
	double wcol, hrow;
	double inv_ncol;     /* 1 / ncol, for cell_col_row() */
	int32_t *cellv;      /* ncol*nrow cells of ccap disk indices */
	uint8_t *cnt;        /* disks in each cell */
	int32_t ccap;        /* room per cell: CELL_CAP; more only on a capped grid (cells_grow) */
	int capped;          /* the grid was capped at CELLS_PER_DISK cells per disk: cells
	                        larger than the packing bound of CELL_CAP */
	int32_t *cand;       /* capped grid with ccap > CELL_CAP: 9 * ccap + CELL_CAP candidates */

	/* neighbour lists (nlist mode, engine_nlist.c) */
	int nlist;           /* on: lists and exit events instead of cell crossings */
	int nl_shear;        /* lists under shear (centres in the sheared frame): set with
	                        wrap_le by cell_geometry, tested once per prediction */
	int wrap_le;         /* disk_advance wraps y through le_wrap: all-pairs mode, or
	                        lists under shear (no crossings bring y back) */
	/* the lists, compact (engine_nlist.c): disk i's entries are j - i
	 * (mod n) as int16 (storage is sorted by cell: listed partners are
	 * near in storage), in a slot of NL_SLOT and, past NL_SLOT entries,
	 * a chain of chunks of a shared pool; or wide (nlw != NULL) when an
	 * entry did not fit in 16 bits, until the next full build */
	int16_t *nls;        /* n slots of NL_SLOT */
	int16_t *nlp;        /* the pool: nlp_cap chunks of NL_SLOT, nlp_top used, free list nlp_free */
	int32_t nlp_cap, nlp_top, nlp_free;
	int32_t nl_span;     /* compact entries in [-nl_span - 1, nl_span]: 32767 (tests set less) */
	int32_t nl_compact_min;   /* compact lists from this many disks: NL_COMPACT_MIN (tests: 1) */
	int32_t *nlw;        /* wide: n lists of nl_cap storage indices, the last 4 the scan's padding */
	int32_t nl_cap;
	uint8_t *nln;        /* entries in each list */
	struct nl_ctr { float x, y; } *nl_c;   /* list centres by storage index (under shear: s, y) */
	double *nl_c_saved;  /* a loaded state's centres as saved, if they were not floats
	                        (digest and gather only, until the engine runs: engine_nlist.c) */
	double nl_rc2;       /* list criterion: |c_i - c_j|^2 < nl_rc2 */
	double nl_h2;        /* exit: |r - c|^2 = nl_h2 */

	/* time */
	double now;          /* local time of the last event */
	int64_t epoch;       /* under shear: t_abs = epoch / gamma + t */
	double base, base_c; /* without shear: t_abs = base + t (compensated sum) */
	double abs0;         /* t_abs = abs0 + t: epoch / gamma, or base */
	double epoch_half;   /* 1/(2 gamma) under shear */
	uint64_t rebase_every, since_rebase;
	int resort_lists;    /* list mode without shear: a re-base re-sorts the storage (and so
	                        rebuilds the lists), else it keeps them (engine.c, rebase_noshear) */
	int nl_skin_v5;      /* loading a state of format <= 5 in list mode without shear: its
	                        cells and lists are of NL_SKIN_V5 (cell_geometry) until
	                        engine_lists_regrid gives this build's */

	/* counters */
	uint64_t ncollisions, nevents, ntc;
	int64_t last_i, last_j;
	double last_t;

	/* collapse guard */
	uint64_t win_len, win_count;
	double win_start, win_avg;

	/* kinetic sums relative to local time 0: a = vx - gamma y(0), b = vy */
	double sA1, sB1, sA2, sAB, sB2;
	/* accumulators */
	unsigned acc;
	double acc_t;        /* local time the kinetic integral has reached */
	gf_accum A;
	/* collision observers (gf_engine_observe, _batch): not part of the
	 * state; the collisions not yet handed to them (engine_observe_flush) */
	struct { gf_collision_fn fn; gf_collisions_fn batch; void *ctx; } obs[GF_ENGINE_OBSERVERS];
	int nobs;
	gf_collision *cb_next;   /* the next free slot of cb (cb itself without observers) */
	gf_collision cb[GF_ENGINE_BATCH];

	int simd;            /* predict() scans candidates with AVX2 or AVX-512 (SIMD_*, engine_set_simd) */
	int prefetch;        /* large N: the event loop prefetches along the next events
	                        (engine.c, prefetch_next; engine_new.c, PREFETCH_N) */
	gsl_rng *rng;
	int failed;
	char err[512];
};

static inline double tau_at(const gf_engine *e, double t) { return e->gamma * t; }

/* The absolute time of local time 0: epoch / gamma under shear, else the
 * re-based origin.  Kept in abs0 (origin_refresh after every change of
 * epoch, base or gamma): the division is not paid per event. */
static inline void origin_refresh(gf_engine *e)
{
	e->abs0 = e->gamma > 0 ? (double)e->epoch / e->gamma : e->base;
}

/* engine.c: the events, used by init.c, branch.c and the other engine files */
void engine_rebuild(gf_engine *e);          /* cells from positions, sums, predict all */
void engine_resync(gf_engine *e);           /* synchronise every disk, then rebuild */
int engine_lists_regrid(gf_engine *e);      /* after loading a format <= 5 list-mode state: this
                                               build's cells and lists (0 or -ENOMEM) */
void engine_sync(gf_engine *e, double t, double shift);   /* every disk to t, times shifted by -shift */
int engine_run(gf_engine *e, uint64_t max_collisions, double max_time_local);
void engine_observe_flush(gf_engine *e);    /* the held collisions to the observers */
double engine_abs_time(const gf_engine *e, double t_local);
/* The first error stays: code (GF_E* or an errno) and message in e->err. */
void engine_fail(gf_engine *e, int code, const char *fmt, ...) __attribute__((format(printf, 3, 4)));

/* engine_cells.c (the hot half: engine_cells-inl.h) */
void cell_geometry(gf_engine *e);          /* ncol, nrow, capped, small (nl_shear, wrap_le) from N, sigma,
                                              nlist and gamma */
int cells_alloc(gf_engine *e);             /* empty cells of CELL_CAP for the geometry */
void cell_insert(gf_engine *e, int32_t i, int32_t c);   /* disk i into cell c */
void cells_clear(gf_engine *e);
int sparse_cells(const gf_engine *e);      /* far more cells than disks */
void resort_by_cell(gf_engine *e);         /* storage by cell, at a synchronisation */
void xo_put(gf_engine *e, int32_t i, double t, int32_t cell, int32_t wrap);
void xo_del(gf_engine *e, int32_t i);
void xo_clear(gf_engine *e);
void crossing_keep(gf_engine *e, int32_t i, const gf_pos *was);

/* engine_nlist.c: the neighbour lists */
#define NL_SKIN 0.6          /* shell width in sigma: lists of partners within 1.6 sigma (0.6 measured
                                best of 0.35-0.8 at nu = 0.7-0.85: docs/benchmarks-engine.md s. 14) */
#define NL_SKIN_V5 0.5       /* without shear, up to state format 5 (a loaded state's saved
                                disks/cell are of its grid: engine_lists_regrid) */
#define NL_SKIN_SHEAR 0.4    /* under shear (the criterion's area is 1 + 1/pi times larger;
                                0.4 measured best of 0.3-0.5: docs/benchmarks-engine.md s. 11) */
#define NL_SLOT 8            /* int16 entries per slot and pool chunk (one 16-byte load) */
#define NL_COMPACT_MIN 16384 /* compact lists from this N (engine_nlist.c, compact_wanted) */
#define NL_MAX 255           /* entries per list at most (nln are bytes) */
#define NL_CENTRE_ERR 0x1p-25   /* the criterion's allowance for a centre rounded to float on
                                   loading a state that saved it as a double (engine_nlist.c) */
#define NL_AUTO_NU 0.7       /* GF_NEIGHBOUR_AUTO: lists from this area fraction, without shear */
#define NL_AUTO_NU_SHEAR 0.7 /* and under shear */
int nlist_wanted(const gf_engine *e);      /* the mode the configuration asks for */
int nlist_alloc(gf_engine *e);             /* lists for the geometry (nl_cap grows on demand) */
void nlist_free(gf_engine *e);
void nlist_build_all(gf_engine *e);        /* every list from the centres (cells by centre) */
void nlist_centres(gf_engine *e);          /* every centre = its disk's position (synchronised) */
void nlist_rebuild(gf_engine *e, int32_t i);   /* disk i's centre = its position now, its list anew */
int32_t nlist_get(const gf_engine *e, int32_t i, int32_t *out);   /* i's list into out (room
                                              nln[i] + NL_SLOT + 4), returns nln[i] */
void nlist_add(gf_engine *e, int32_t i, int32_t j);      /* j into i's list (one side; tests) */
void nlist_remove(gf_engine *e, int32_t i, int32_t j);   /* j out of i's list, if there */
void nlist_drop_saved(gf_engine *e);       /* forget nl_c_saved (the engine moves on) */

/* engine_new.c: the candidate scan, the best of SIMD_* up to level that
 * the CPU has (SIMD_BEST, the default: AVX-512 or AVX2; SIMD_SCALAR off);
 * returns the level used.  Every scan gives bitwise the same events. */
int engine_set_simd(gf_engine *e, int level);

/* exact state (engine_state.c; its fields: engine_state_table in state_impl.h) */
#include "blob.h"
gf_engine *engine_alloc(const gf_engine_config *cfg);   /* engine_new.c */
uint64_t engine_rebase_every(const gf_engine_config *cfg);   /* engine_new.c: the interval cfg asks for */
int engine_rebase_check(const gf_engine_config *cfg, char *err, size_t errlen);   /* engine_new.c: 0 or -EINVAL with err */
double engine_min_distance(const gf_engine *e);          /* engine_query.c */

/* init.c */
int init_positions(gf_engine *e, char *err, size_t errlen);
void init_velocities(gf_engine *e, double temperature, double gamma);

#endif
