/* engine_state.c - the engine's exact state: the digest and the field table.
 *
 * The digest of the disks, calendar, clock, counters and RNG, and the
 * engine's rows of the state table (state_impl.h): the same table saves,
 * loads and validates them; engine_state_finish rebuilds what is derived
 * (cells, kept crossings, the calendar's order) and checks the rest.
 */
#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "engine_impl.h"
#include "engine_cells-inl.h"
#include "engine_nlist-inl.h"
#include "state_impl.h"

/* The disk fields a snapshot holds that are not stored as they are saved:
 * ev_type and ev_wrap (bytes in gf_disk, I32 in the file), ncoll and
 * ev_pcount (uint32 in gf_disk, U64 in the file) and the crossing
 * (not stored at all, see engine_impl.h), filled by engine_state_gather
 * and read back by engine_state_finish. */
typedef struct disk_scratch {
	uint64_t ncoll, ev_pcount;   /* 32 bits in gf_disk (engine_impl.h), 64 in the file */
	double cross_t;
	int32_t ev_type, ev_wrap, cross_cell, cross_wrap;
	double cx, cy;   /* list centre (list mode; 0 in cell mode), format 5 on */
} disk_scratch;

/* The digest covers the disks, the calendar keys, the clock, the counters
 * and the RNG (the order of disks within a cell never changes an outcome:
 * ties are broken by disk index, and a restored engine refills the cells).
 * It leaves out since_rebase and rebase_every, which without shear decide
 * where the next re-base of local time falls and so the round-off after it: two engines
 * equal but for it have equal digests and may part later.  Adding it would
 * change every digest recorded (tests, fixtures, docs); the saved state
 * carries both (engine/since_rebase, engine/rebase_every), so a resumed run
 * is exact. */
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
	if (e->small || e->nlist) {
		*cell = *wrap = 0;
		return 0.0;
	}
	return crossing_of(e, i, cell, wrap);
}

static uint64_t engine_digest(const gf_engine *e, const disk_scratch *wide);
uint64_t gf_engine_digest(const gf_engine *e)
{
	return engine_digest(e, NULL);
}

/* The disks' collision counters are the engine's (32 bits, widened), or
 * wide's (the file's 64 bits) if given. */
static uint64_t engine_digest(const gf_engine *e, const disk_scratch *wide)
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
		if (wide) {
			d.ncoll = wide[i].ncoll;
			d.ev_pcount = wide[i].ev_pcount;
		}
		d.cross_t = crossing_state(e, i, &d.cross_cell, &d.cross_wrap);
		h = fnv1a(h, &d, sizeof(d));
	}
	/* list mode: the centres (the lists are a function of them); cell-mode
	 * digests stay those recorded before the lists */
	if (e->nlist)
		for (int32_t i = 0; i < e->n; i++) {
			double c[2] = { e->nl_c[i].x, e->nl_c[i].y };   /* as doubles, as before the floats */
			if (e->nl_c_saved)
				memcpy(c, &e->nl_c_saved[2 * (size_t)i], sizeof(c));
			h = fnv1a(h, c, sizeof(c));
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

/* ------------------------------------------------------- exact state */

/* GSL's MT19937 state (gsl/rng/mt.c): saved as 624 fixed-width words and
 * the position, not as the ABI's unsigned longs. */
typedef struct mt_state { unsigned long mt[GF_MT_N]; int mti; } mt_state;

_Static_assert(sizeof(int) == 4 && sizeof(unsigned) == 4, "state fields assume 32-bit int");
/* A field added to one of these structs must be added to engine_state_table
 * (or declared derived) before this compiles again. */
_Static_assert(sizeof(gf_disk) == 32, "gf_disk changed: update engine_state_table");
_Static_assert(sizeof(gf_pos) == 40, "gf_pos changed: update engine_state_table");

_Static_assert(sizeof(gf_accum) == 7 * 8, "gf_accum changed: update engine_state_table");
/* (gf_engine_config.rebase_every is not in engine/config: the interval in
 * force is engine/rebase_every, and a state may continue with another
 * interval than its scene's engine would start with) */
_Static_assert(sizeof(gf_engine_config) == 12 * 8, "gf_engine_config changed: update engine_state_table");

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
	STATE_MEMBER(st, "disks", "ncoll", GF_FT_U64, x, n, ncoll, "", "collisions of the disk");
	field_range(STATE_MEMBER(st, "disks", "ev_type", GF_FT_I32, x, n, ev_type, "",
				 "pending event: 0 none, 1 collision, 2 crossing, 3 horizon, 4 shell exit"), EV_NONE, EV_EXIT);
	STATE_MEMBER(st, "disks", "ev_partner", GF_FT_I32, d, n, ev_partner, "", "collision partner or target cell");
	field_range(STATE_MEMBER(st, "disks", "ev_wrap", GF_FT_I32, x, n, ev_wrap, "", "image shift of a crossing"), -1, 1);
	STATE_MEMBER(st, "disks", "ev_pcount", GF_FT_U64, x, n, ev_pcount, "", "partner's ncoll at prediction");
	field_nan(field_flags(STATE_MEMBER(st, "disks", "t_last", GF_FT_F64, d, n, t_last, "t", "local time of the last collision"),
		    GF_FF_NOINF));
	field_nan(field_flags(STATE_MEMBER(st, "disks", "cross_t", GF_FT_F64, x, n, cross_t, "t", "cached next cell crossing"),
		    GF_FF_NOINF));
	STATE_MEMBER(st, "disks", "cross_cell", GF_FT_I32, x, n, cross_cell, "", "cached crossing's target cell");
	field_range(STATE_MEMBER(st, "disks", "cross_wrap", GF_FT_I32, x, n, cross_wrap, "", "cached crossing's image shift"), -1, 1);
	/* format 5: the neighbour-list mode and the centres (a format-4 state
	 * was written in cell mode: e->nlist stays 0, as engine_alloc left it) */
	if (!st->loading || st->format >= 5) {
		field_range(STATE_SCALAR(st, "engine", "neighbour_lists", GF_FT_I32, &e->nlist, "",
					 "1: neighbour lists and shell exits, 0: cells and crossings"), 0, 1);
		f = state_add(st, "disks", "list_centre", GF_FT_F64, 2, (uint64_t)n, 2, &x[0].cx, sizeof(*x), "L",
			      "list mode: the centre of the disk's neighbour list (0 in cell mode)");
		field_range(f, -1.0, 1.0);
	}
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
	/* +inf: no event; not -inf, which as the calendar's base would leave
	 * every key's slot NaN or infinite (rebuilt for ever) */
	field_nan(field_range(f, -DBL_MAX, INFINITY));
	/* clock and counters */
	field_range(STATE_SCALAR(st, "engine", "restitution", GF_FT_F64, &e->e, "", "restitution in force"), 0, 1);
	field_range(STATE_SCALAR(st, "engine", "shear_rate", GF_FT_F64, &e->gamma, "1/t", "shear rate in force"), 0, 1e300);
	STATE_SCALAR(st, "engine", "now", GF_FT_F64, &e->now, "t", "local time of the last event");
	STATE_SCALAR(st, "engine", "epoch", GF_FT_I64, &e->epoch, "", "epochs under shear: t_abs = epoch / gamma + t");
	STATE_SCALAR(st, "engine", "base", GF_FT_F64, &e->base, "t", "time origin without shear");
	STATE_SCALAR(st, "engine", "base_c", GF_FT_F64, &e->base_c, "t", "compensation term of base");
	STATE_SCALAR(st, "engine", "since_rebase", GF_FT_U64, &e->since_rebase, "", "collisions since the last re-base");
	/* format 6: the re-base interval (up to format 5 every engine re-based every 10 N) */
	if (!st->loading || st->format >= 6)
		field_range(STATE_SCALAR(st, "engine", "rebase_every", GF_FT_U64, &e->rebase_every, "",
					 "without shear: collisions between re-bases of local time"),
			    1, (double)GF_REBASE_MAX_PER_DISK * (double)n);
	else
		e->rebase_every = GF_REBASE_PER_DISK_V5 * (uint64_t)n;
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
		x[i].ncoll = e->d[i].ncoll;
		x[i].ev_pcount = e->d[i].ev_pcount;
		x[i].cross_t = crossing_state(e, i, &x[i].cross_cell, &x[i].cross_wrap);
		x[i].cx = e->nlist ? e->nl_c[i].x : 0.0;
		x[i].cy = e->nlist ? e->nl_c[i].y : 0.0;
		if (e->nl_c_saved) {   /* a loaded state not yet run: saved as it was loaded */
			x[i].cx = e->nl_c_saved[2 * (size_t)i];
			x[i].cy = e->nl_c_saved[2 * (size_t)i + 1];
		}
	}
}

/* List mode: the centres as saved, each disk within its shell and in its
 * centre's cell, then every list from the centres (the lists are a
 * function of them: the run goes on bit for bit).  The centres are floats
 * (engine_impl.h), and a state of this build saves floats; one saved as
 * doubles by an earlier build is rounded, which moves a centre by 2^-26
 * at most: the criterion allows for that (NL_CENTRE_ERR), and the saved
 * doubles stay in nl_c_saved for the digest (the file's) and a save
 * until the engine runs.  Such a run continues validly, not as the
 * earlier build would have continued it (its lists came from the doubles). */
static int nlist_restore(gf_engine *e, const disk_scratch *x, char *err, size_t errlen)
{
	if (nlist_alloc(e) < 0) {
		snprintf(err, errlen, "out of memory for the neighbour lists");
		return -ENOMEM;
	}
	for (int32_t i = 0; i < e->n; i++) {
		const gf_pos *p = &e->p[i];
		double dx = p->x - x[i].cx, dy = p->y - x[i].cy, wx;
		if (e->gamma > 0)   /* the centre (s, y) moves with the flow */
			le_comoving(p->x, p->y, p->vx, x[i].cx, x[i].cy, tau_at(e, p->t), e->gamma, &dx, &dy, &wx);
		dx -= (double)((dx > 0.5) - (dx < -0.5));
		dy -= (double)((dy > 0.5) - (dy < -0.5));
		int32_t c = cell_of_position(e, x[i].cx, x[i].cy, 0.0);
		double hs = sqrt(e->nl_h2) + NL_CENTRE_ERR;
		if (dx * dx + dy * dy > hs * hs * (1.0 + 1e-6) || c != e->d[i].cell) {
			snprintf(err, errlen, "disk record %d is %.6g sigma from its list centre "
				 "(disks/list_centre; at most %g) or not in its cell (disks/cell %d, the "
				 "centre's %d)", i, sqrt(dx * dx + dy * dy) / e->sigma, sqrt(e->nl_h2) / e->sigma,
				 e->d[i].cell, c);
			return -EINVAL;
		}
		e->nl_c[i].x = nl_float(x[i].cx);
		e->nl_c[i].y = nl_float(x[i].cy);
		if ((e->nl_c[i].x != x[i].cx || e->nl_c[i].y != x[i].cy) && !e->nl_c_saved) {
			e->nl_c_saved = malloc(sizeof(double) * 2 * (size_t)e->n);
			if (!e->nl_c_saved) {
				snprintf(err, errlen, "out of memory for the saved list centres");
				return -ENOMEM;
			}
			for (int32_t k = 0; k < e->n; k++) {
				e->nl_c_saved[2 * (size_t)k] = x[k].cx;
				e->nl_c_saved[2 * (size_t)k + 1] = x[k].cy;
			}
		}
		cell_insert(e, i, c);   /* (the saved centre's cell: the cells allow for the rounding) */
	}
	if (!e->failed) {
		double *saved = e->nl_c_saved;
		e->nl_c_saved = NULL;   /* (nlist_build_all forgets it) */
		nlist_build_all(e);
		e->nl_c_saved = saved;
	}
	if (e->failed) {
		snprintf(err, errlen, "the saved list centres are impossible: %s", e->err);
		return -EINVAL;
	}
	return 0;
}

/* Every disks/id once, in 0 .. n - 1: 0, or -EINVAL / -ENOMEM with err. */
static int ids_once(const gf_engine *e, char *err, size_t errlen)
{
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
	return 0;
}

/* Cell mode: the saved cells filled and the saved crossings kept (ncell
 * cells); 0, or -EINVAL / -ENOMEM with err. */
static int cells_restore(gf_engine *e, const disk_scratch *x, int32_t ncell, char *err, size_t errlen)
{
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
	return 0;
}

/* Whether every saved disks/cell is the cell of the disk's saved list
 * centre in the grid cell_geometry set (list mode, no shear). */
static int cells_fit_centres(const gf_engine *e, const disk_scratch *x)
{
	for (int32_t i = 0; i < e->n; i++)
		if (cell_of_position(e, x[i].cx, x[i].cy, 0.0) != e->d[i].cell)
			return 0;
	return 1;
}

/* The digest of a state just loaded (engine_state_finish, not yet run), as
 * its writer computed it: with the file's 64-bit counters where some were
 * reduced mod 2^32 (the engine's own digest hashes the reduced ones, as
 * does every digest of the continuation). */
uint64_t engine_state_digest(const gf_engine *e, const gf_state *st)
{
	return engine_digest(e, st->counters_reduced ? st->disks : NULL);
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
	int lists = e->nlist;
	if (lists && e->small) {
		snprintf(err, errlen, "state field engine/neighbour_lists is 1 in the all-pairs mode");
		return -EINVAL;
	}
	e->nl_skin_v5 = 0;
	cell_geometry(e);
	if (lists && e->nlist && e->gamma == 0.0 && st->format <= 5 && !cells_fit_centres(e, st->disks)) {
		/* a format-5 state without shear, written with the shell of
		 * NL_SKIN_V5: its cells (disks/cell) are of that grid, checked
		 * and restored in it, and the digest is the file's;
		 * engine_lists_regrid then moves it to this build's.  (Cells
		 * of this build's grid, as a state converted by this build
		 * has, load as they are: the shells are the wider ones.) */
		e->nl_skin_v5 = 1;
		cell_geometry(e);
	}
	if (lists != e->nlist) {
		snprintf(err, errlen, "state field engine/neighbour_lists is 1 but the box is too small "
			 "for neighbour lists");
		return -EINVAL;
	}
	int32_t ncell = e->small ? 0 : e->ncol * e->nrow;
	const disk_scratch *x = st->disks;
	for (int32_t i = 0; i < e->n; i++) {
		gf_disk *d = &e->d[i];
		d->ev_type = (int8_t)x[i].ev_type;   /* both range-checked on loading */
		d->ev_wrap = (int8_t)x[i].ev_wrap;
		d->flags = 0;
		/* a 64-bit writer's counters of 2^32 or more (engine_impl.h): both
		 * reduced mod 2^32, which keeps every equality the writer's
		 * validity test saw (engine_state_digest still hashes the file's) */
		st->counters_reduced += x[i].ncoll > UINT32_MAX || x[i].ev_pcount > UINT32_MAX;
		d->ncoll = (uint32_t)x[i].ncoll;
		d->ev_pcount = (uint32_t)x[i].ev_pcount;
		if (e->p[i].t > e->now || (d->ev_type == EV_COLL && (d->ev_partner < 0 || d->ev_partner >= e->n)) ||
		    (!e->small && (d->cell < 0 || d->cell >= ncell ||
				   (d->ev_type == EV_CROSS && (d->ev_partner < 0 || d->ev_partner >= ncell)))) ||
		    (d->ev_type == EV_EXIT && !e->nlist) || (d->ev_type == EV_CROSS && e->nlist)) {
			snprintf(err, errlen, "disk record %d has an impossible state (own time %g after "
				 "engine/now %g, or disks/cell %d, disks/ev_type %d, disks/ev_partner %d out "
				 "of range)", i, e->p[i].t, e->now, d->cell, d->ev_type, d->ev_partner);
			return -EINVAL;
		}
	}
	int rc = ids_once(e, err, errlen);
	if (rc < 0)
		return rc;
	if (!e->small) {
		if (cells_alloc(e) < 0) {
			snprintf(err, errlen, "out of memory for the cells");
			return -ENOMEM;
		}
		rc = e->nlist ? nlist_restore(e, x, err, errlen) : cells_restore(e, x, ncell, err, errlen);
		if (rc < 0)
			return rc;
	}
	calendar_heapify(&e->cal);
	double md = engine_min_distance(e);
	if (md < 1.0 - 1e-9) {
		snprintf(err, errlen, "two disks overlap in the saved state (closest pair at %.12g sigma)", md);
		return -EINVAL;
	}
	return 0;
}
