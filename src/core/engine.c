/* engine.c - event-driven dynamics of inelastic hard disks under Lees-Edwards shear.
 *
 * One pending event per disk (its next collision, cell crossing or, in the
 * all-pairs mode of tiny boxes, a re-prediction horizon) in an indexed heap;
 * stale collision events are recognised by the partner's collision counter.
 * Cells are kept in the sheared frame s = x - tau y, so a disk carried by
 * the flow never crosses cells; once per unit strain the tilt tau wraps from
 * +1/2 to -1/2, all disks are synchronised, times are re-based and the
 * cells re-mapped.  See engine_impl.h for the invariants.
 *
 * This file: the event loop and its events (collisions with their observer
 * hook, crossings), the epochs (shear) and re-bases (no shear), and the
 * rebuild at each.  The prediction is engine_predict-inl.h, included here so
 * that the hot loop is one translation unit; the cells engine_cells*.
 * Creation: engine_new.c; queries: engine_query.c; the exact state and the
 * digest: engine_state.c.
 */
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "engine_impl.h"
#include "engine_cells-inl.h"
#include "engine_predict-inl.h"
#include "collide.h"
#include "lees_edwards.h"

#define COLLAPSE_RATIO 1e-7        /* a window of collisions this much faster than usual */

double engine_abs_time(const gf_engine *e, double t)
{
	return e->abs0 + t;
}

void engine_fail(gf_engine *e, int code, const char *fmt, ...)
{
	if (e->failed)
		return;
	va_list ap;
	va_start(ap, fmt);
	vsnprintf(e->err, sizeof(e->err), fmt, ap);
	va_end(ap);
	e->failed = code;
}

/* --------------------------------------------------------------- motion */

static inline void disk_advance(gf_engine *e, gf_pos *d, double t)
{
	double u = t - d->t;
	d->x += d->vx * u;
	d->y += d->vy * u;
	d->t = t;
	if (e->wrap_le)   /* all-pairs mode, or lists under shear: no crossings bring y back */
		le_wrap(&d->x, &d->y, &d->vx, tau_at(e, t), e->gamma);
	else {
		d->x = le_wrap1(d->x);
		if (e->nlist)   /* no crossings bring y back: without shear, a plain torus */
			d->y = le_wrap1(d->y);
	}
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
static inline __attribute__((always_inline)) void accum_integrate(gf_engine *e, double t)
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

/* The collisions held for the observers, to each in the order added: one
 * call per batch (two indirect calls per collision were 30 instructions of
 * it at N = 1024: docs/benchmarks-engine.md section 4). */
void engine_observe_flush(gf_engine *e)
{
	int n = (int)(e->cb_next - e->cb);
	e->cb_next = e->cb;
	for (int k = 0; k < e->nobs && n > 0; k++) {
		if (e->obs[k].batch)
			e->obs[k].batch(e->obs[k].ctx, e->cb, n);
		else
			for (int q = 0; q < n; q++)
				e->obs[k].fn(e->obs[k].ctx, &e->cb[q]);
	}
}

static void collide(gf_engine *e, int32_t i, int32_t j, double t)
{
	gf_disk *di = &e->d[i], *dj = &e->d[j];
	gf_pos *pi = &e->p[i], *pj = &e->p[j];
	/* for crossing_keep: the positions before the advance (the velocities
	 * stay, except in the all-pairs mode, which keeps no crossings) */
	const double wix = pi->x, wiy = pi->y, wit = pi->t, wjx = pj->x, wjy = pj->y, wjt = pj->t;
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
	/* the event goes straight into the observers' batch (the next slot;
	 * without observers slot 0, never handed out) */
	collide_result *r = e->cb_next;
	if (collide_pair(dx, dy, wx, wy, ea, &pi->vx, &pi->vy, &pj->vx, &pj->vy, r) == 0) {
		if (!isfinite(r->J))
			engine_fail(e, GF_ENONFINITE, "disks %d and %d got a non-finite impulse at t = %.12g",
			            di->id, dj->id, engine_abs_time(e, t));
		double ai2 = kin_a(e, pi), bi2 = pi->vy, aj2 = kin_a(e, pj), bj2 = pj->vy;
		e->sA1 += (ai2 - ai) + (aj2 - aj);
		e->sB1 += (bi2 - bi) + (bj2 - bj);
		e->sA2 += (ai2 * ai2 - ai * ai) + (aj2 * aj2 - aj * aj);
		e->sAB += (ai2 * bi2 - ai * bi) + (aj2 * bj2 - aj * bj);
		e->sB2 += (bi2 * bi2 - bi * bi) + (bj2 * bj2 - bj * bj);
		e->A.collisions++;
		e->A.diss += r->dE;
		e->A.tc_elastic += (uint64_t)tc;
		e->ntc += (uint64_t)tc;
		di->t_last = dj->t_last = t;
		di->ncoll++;
		dj->ncoll++;
		e->ncollisions++;
		e->last_i = di->id;
		e->last_j = dj->id;
		e->last_t = e->abs0 + t;   /* engine_abs_time, not inlined in a shared library */
		if (e->nobs) {
			/* the observers' view: the event, nothing of the engine */
			r->t = e->last_t;
			r->i = di->id;
			r->j = dj->id;
			r->tc = tc;
			if (++e->cb_next == e->cb + GF_ENGINE_BATCH)
				engine_observe_flush(e);
		}
		crossing_refresh(e, i);
		crossing_refresh(e, j);
	} else {
		const gf_pos wi = { wix, wiy, pi->vx, pi->vy, wit }, wj = { wjx, wjy, pj->vx, pj->vy, wjt };
		crossing_keep(e, i, &wi);
		crossing_keep(e, j, &wj);
	}
	repredict_pair(e, i, j);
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

/* Disk i leaves its shell (list mode): its list anew from where it is. */
static void exit_shell(gf_engine *e, int32_t i, double t)
{
	disk_advance(e, &e->p[i], t);
	nlist_rebuild(e, i);
	repredict(e, i);
}

/* The kinetic sums, every disk's event and the epoch event, predicted
 * afresh (the calendar rebuilt from the keys): what every rebuild ends with. */
__attribute__((noinline))   /* (out of engine_run's loop, as engine_rebuild) */
static void repredict_all(gf_engine *e)
{
	sums_recompute(e);
	for (int32_t i = 0; i < e->n; i++)
		calendar_set(&e->cal, i, predict(e, i));
	calendar_set(&e->cal, e->n, e->gamma > 0 ? e->epoch_half : INFINITY);
	calendar_heapify(&e->cal);
	e->since_rebase = 0;
}

/* Cells from positions, kinetic sums, every disk's event, the epoch event
 * (list mode: the centres are the positions, every list anew). */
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
			/* list mode: the cell of the centre as nl_centre stores it
			 * (floats), the one nlist_rebuild and nlist_restore find */
			if (e->nlist) {
				struct nl_ctr c = nl_centre_of(e, p, tau);
				e->d[i].cell = cell_of_position(e, c.x, c.y, 0.0);
			} else {
				e->d[i].cell = cell_of_position(e, p->x, p->y, tau);
			}
		}
		xo_clear(e);   /* every crossing from the positions now */
		resort_by_cell(e);
		if (!sparse)
			cells_clear(e);
		for (int32_t i = 0; i < e->n; i++)
			cell_insert(e, i, e->d[i].cell);
		if (e->nlist) {
			nlist_centres(e);
			nlist_build_all(e);
		}
	}
	repredict_all(e);
}

/* Synchronise every disk at local time t, then shift all times by -shift. */
void engine_sync(gf_engine *e, double t, double shift)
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
	engine_sync(e, e->now, 0.0);
	engine_rebuild(e);
}

/* A state of format <= 5 loaded in list mode without shear has the cells
 * and lists of NL_SKIN_V5 (its disks/cell are of that grid): this build's
 * grid, and every disk synchronised, its list built and its event
 * predicted anew (a full rebuild, as at a re-base: the run continues
 * validly, not as the writer would have continued it).  Called once the
 * loaded state's digest is taken, so the file's digest is checked. */
int engine_lists_regrid(gf_engine *e)
{
	if (!e->nl_skin_v5)
		return 0;
	e->nl_skin_v5 = 0;
	cell_geometry(e);   /* (lists, or cells if the wider shell leaves fewer than 4 a side) */
	if (!e->nlist)
		nlist_free(e);
	if (cells_alloc(e) < 0)
		return -ENOMEM;
	engine_resync(e);
	return e->failed ? -e->failed : 0;
}

/* End of a shear epoch: tau wraps from +1/2 to -1/2. */
static void epoch_end(gf_engine *e)
{
	double t = e->epoch_half;
	engine_sync(e, t, 2.0 * e->epoch_half);
	e->epoch++;
	origin_refresh(e);
	engine_rebuild(e);
}

/* Without shear: re-base local time to 0 at the last event.  In list mode
 * the lists stay as they are, a function of the centres, which do not move
 * (each disk stays within its shell through the synchronisation): only the
 * positions are wrapped and every event predicted afresh, unless the
 * storage is re-sorted by cell (e->resort_lists), which renumbers the disks
 * and so builds every list anew from centres at the positions
 * (engine_rebuild).  docs/benchmarks-engine.md section 14. */
__attribute__((noinline, cold))
static void rebase_noshear(gf_engine *e)
{
	double t = e->now;
	engine_sync(e, t, t);
	/* compensated sum keeps base exact enough for 10^10 collisions */
	double y = t - e->base_c;
	double s = e->base + y;
	e->base_c = (s - e->base) - y;
	e->base = s;
	origin_refresh(e);
	if (!e->nlist || e->resort_lists) {
		engine_rebuild(e);
		return;
	}
	for (int32_t i = 0; i < e->n; i++) {
		gf_pos *p = &e->p[i];
		le_wrap(&p->x, &p->y, &p->vx, 0.0, 0.0);
	}
	repredict_all(e);
}

static void collapse_check(gf_engine *e)
{
	if (++e->win_count < e->win_len)
		return;
	double t = engine_abs_time(e, e->now);
	double dur = t - e->win_start;
	if (!(dur > 0.0) || (e->win_avg > 0.0 && dur < COLLAPSE_RATIO * e->win_avg))
		engine_fail(e, GF_ECOLLAPSE,
		            "inelastic collapse: the last %llu collisions took %.3g time units against %.3g "
		            "usually (at t = %.12g, collision %llu, last pair %lld-%lld); the TC model "
		            "(collisions.tc_time) did not prevent it",
		            (unsigned long long)e->win_len, dur, e->win_avg, t,
		            (unsigned long long)e->ncollisions, (long long)e->last_i, (long long)e->last_j);
	e->win_avg = e->win_avg > 0.0 ? 0.9 * e->win_avg + 0.1 * dur : dur;
	e->win_start = t;
	e->win_count = 0;
}

/* Large N: a software pipeline over the next events, most likely the ones
 * after the top in the calendar's near run (which keeps PREFETCH_AHEAD
 * entries for it: engine_new.c).  Each event, the k-th one ahead advances
 * by one stage, so that every stage's loads were issued an event earlier
 * (an event takes several memory latencies) and the misses of one event
 * overlap instead of following each other:
 * - 4th: its disk record (event type, partner, cell);
 * - 3rd: its kinematics and calendar entry, and its partner's records and
 *   calendar entry; in list mode both lists and centres;
 * - 2nd: cells, the 3 x 3 cells' arrays and counts around its cell (the
 *   target cell of a crossing) and its partner's; lists, the candidates'
 *   kinematics from both lists; the calendar entries the partner's unlink
 *   writes;
 * - 1st (cells): the candidates' kinematics, from the cells now cached.
 * Only hints: every index read here is checked to be in range, and a
 * wrong guess (a key moved meanwhile) costs a few loads. */
static inline void pf_pos(const gf_engine *e, int32_t j)
{
	const char *r = (const char *)&e->p[j];
	__builtin_prefetch(r);
	__builtin_prefetch(r + sizeof(gf_pos) - 1);   /* a record may straddle two lines */
}

/* The partner of disk u's pending collision, or -1. */
static inline int32_t pf_partner(const gf_engine *e, int32_t u)
{
	const gf_disk *d = &e->d[u];
	int32_t j = d->ev_partner;
	return d->ev_type == EV_COLL && j >= 0 && j < e->n ? j : -1;
}

/* The cell disk u predicts from after its event. */
static inline int32_t pf_cell(const gf_engine *e, int32_t u)
{
	const gf_disk *d = &e->d[u];
	return d->ev_type == EV_CROSS ? d->ev_partner : d->cell;
}

static inline void pf_cells(const gf_engine *e, int32_t cell)
{
	int32_t nx = e->ncol, ncell = e->ncol * e->nrow;
	if (cell < nx + 1 || cell >= ncell - nx - 1 || e->ccap != CELL_CAP)
		return;   /* (the grid's first and last rows: not worth the wrap) */
	for (int k = -1; k <= 1; k++) {
		int32_t m = cell + k * nx;
		__builtin_prefetch(&e->cellv[(size_t)(m - 1) * CELL_CAP]);
		__builtin_prefetch(&e->cellv[(size_t)(m + 1) * CELL_CAP + CELL_CAP - 1]);
		__builtin_prefetch(&e->cnt[m - 1]);
		__builtin_prefetch(&e->cnt[m + 1]);
	}
}

/* A candidate: its kinematics (the scan) and its record (the counter read
 * if it becomes the partner). */
static inline void pf_cand(const gf_engine *e, int32_t j)
{
	pf_pos(e, j);
	__builtin_prefetch(&e->d[j]);
}

static inline void pf_candidates_cells(const gf_engine *e, int32_t cell)
{
	int32_t own[10 * CELL_CAP], *cand;
	if (cell < 0 || cell >= e->ncol * e->nrow)
		return;
	int32_t nc = gather_cells(e, cell, own, &cand);
	for (int32_t q = 0; q < nc; q++)
		if ((uint32_t)cand[q] < (uint32_t)e->n)
			pf_cand(e, cand[q]);
}

static inline void pf_lists(const gf_engine *e, int32_t u)
{
	__builtin_prefetch(e->nlw ? (const void *)&e->nlw[(size_t)u * e->nl_cap]
			   : (const void *)&e->nls[(size_t)u * NL_SLOT]);
	__builtin_prefetch(&e->nln[u]);
	__builtin_prefetch(&e->nl_c[u]);
}

static inline void pf_candidates_list(const gf_engine *e, int32_t u)
{
	int32_t own[NL_SLOT];
	const int32_t *cand = own;
	int32_t nc = e->nln[u];
	if (e->nlw)
		cand = &e->nlw[(size_t)u * e->nl_cap];
	else {
		nl_decode8(&e->nls[(size_t)u * NL_SLOT], u, e->n, own);
		nc = nc < NL_SLOT ? nc : NL_SLOT;   /* (the slot's part of a longer list) */
	}
	for (int32_t q = 0; q < nc; q++)
		if ((uint32_t)cand[q] < (uint32_t)e->n)
			pf_cand(e, cand[q]);
}

/* The calendar entries unlinking id from its list writes. */
static inline void pf_unlink(const gf_engine *e, int32_t id)
{
	const cal_entry *x = &e->cal.e[id];
	if (x->prev >= 0 && x->prev < e->cal.n)
		__builtin_prefetch(&e->cal.e[x->prev]);
	if (x->link >= 0 && x->link < e->cal.n)
		__builtin_prefetch(&e->cal.e[x->link]);
}

static inline void prefetch_next(gf_engine *e)
{
	const calendar *c = &e->cal;
	int32_t n = e->n, u;
	if ((u = calendar_next(c, 4)) >= 0 && u < n)
		__builtin_prefetch(&e->d[u]);
	if ((u = calendar_next(c, 3)) >= 0 && u < n) {
		pf_pos(e, u);
		__builtin_prefetch(&c->e[u]);
		int32_t j = pf_partner(e, u);
		if (j >= 0) {
			__builtin_prefetch(&e->d[j]);
			pf_pos(e, j);
			__builtin_prefetch(&c->e[j]);
		}
		if (e->nlist) {
			pf_lists(e, u);
			if (j >= 0)
				pf_lists(e, j);
		}
	}
	if ((u = calendar_next(c, 2)) >= 0 && u < n) {
		int32_t j = pf_partner(e, u);
		if (e->nlist) {
			pf_candidates_list(e, u);
			if (j >= 0)
				pf_candidates_list(e, j);
		} else {
			pf_cells(e, pf_cell(e, u));
			if (j >= 0)
				pf_cells(e, e->d[j].cell);
		}
		if (j >= 0)
			pf_unlink(e, j);
	}
	if (!e->nlist && (u = calendar_next(c, 1)) >= 0 && u < n) {
		pf_candidates_cells(e, pf_cell(e, u));
		int32_t j = pf_partner(e, u);
		if (j >= 0)
			pf_candidates_cells(e, e->d[j].cell);
	}
	calendar_prefetch_step(&e->cal);
}

int engine_run(gf_engine *e, uint64_t max_collisions, double max_time)
{
	if (e->failed)
		return -e->failed;
	if (e->nl_c_saved)   /* a loaded state's double centres: the floats from here on */
		nlist_drop_saved(e);
	uint64_t target = max_collisions > UINT64_MAX - e->ncollisions ? UINT64_MAX
			  : e->ncollisions + max_collisions;
	/* events without a collision: crossings and stale pops are a few per
	 * collision; this many in a row means the dynamics is stuck */
	uint64_t idle = 0, idle_max = 1000 * (uint64_t)e->n + 1000000;
	while (e->ncollisions < target) {
		if (++idle > idle_max) {
			engine_fail(e, GF_ECOLLAPSE, "no progress: %llu events without a collision at t = %.12g "
			            "(collision %llu); the dynamics is stuck", (unsigned long long)idle,
			            engine_abs_time(e, e->now), (unsigned long long)e->ncollisions);
			break;
		}
		int32_t id = calendar_top(&e->cal);
		double t = calendar_top_time(&e->cal);
		if (!(t < INFINITY)) {
			if (isnan(t))
				engine_fail(e, GF_ENONFINITE, "the calendar holds a non-finite time after "
				            "collision %llu", (unsigned long long)e->ncollisions);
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
		if (e->prefetch)
			prefetch_next(e);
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
		case EV_EXIT:
			exit_shell(e, id, t);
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

int gf_engine_advance(gf_engine *e, uint64_t max_collisions, double max_time)
{
	int rc = engine_run(e, max_collisions, max_time);
	engine_observe_flush(e);   /* every collision handed out before the caller looks */
	return rc;
}

void gf_engine_set_accum(gf_engine *e, unsigned acc_flags) { e->acc = acc_flags; }

static int observe_add(gf_engine *e, gf_collision_fn fn, gf_collisions_fn batch, void *ctx)
{
	if (e->nobs >= GF_ENGINE_OBSERVERS)
		return -ENOSPC;
	engine_observe_flush(e);   /* none held (gf_engine_advance flushed): a newcomer sees only its own */
	e->obs[e->nobs].fn = fn;
	e->obs[e->nobs].batch = batch;
	e->obs[e->nobs].ctx = ctx;
	e->nobs++;
	return 0;
}

int gf_engine_observe(gf_engine *e, gf_collision_fn fn, void *ctx) { return observe_add(e, fn, NULL, ctx); }

int gf_engine_observe_batch(gf_engine *e, gf_collisions_fn fn, void *ctx)
{
	return observe_add(e, NULL, fn, ctx);
}

void gf_engine_take_accum(gf_engine *e, gf_accum *ret)
{
	accum_integrate(e, e->now);
	*ret = e->A;
	memset(&e->A, 0, sizeof(e->A));
}
