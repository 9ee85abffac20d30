/* run.c - the run driver: set-up, phases, the step loop and the stops.
 *
 * A run equilibrates for scene.equilibrate collisions per disk (T(t) and
 * gamma_cal(t) are sampled all along), then measures in elementary blocks
 * of N/2 collisions: each block holds the time integrals and collision
 * sums of every observable the scene lists (src/observe/), and every
 * reported average is a function of block sums, with its error from
 * gf_blocks (jackknife + blocking): run_report.c.  The series are
 * run_series.c's, the exact state run_state.c's; the structure samples
 * (g(r), crystal) are observables with a structure tick (src/observe/).  Pure computation: the caller passes the wall clock in and
 * does all I/O.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "run_impl.h"
#include "branch.h"

const char *gf_phase_name(int phase)
{
	switch (phase) {
	case GF_PHASE_EQUILIBRATING: return "equilibrating";
	case GF_PHASE_MEASURING: return "measuring";
	case GF_PHASE_DONE: return "done";
	default: return "failed";
	}
}

/* ------------------------------------------------------ series ticks */

/* Every observable with a tick, in table order, with the synchronous
 * state if one of them reads it: the whole (gf_engine_state) or only its
 * y and v_x columns (gf_engine_profile, a third cheaper), or both. */
static void sample(gf_run *r)
{
	int state = 0, profile = 0;
	for (int k = 0; k < OBS_NDEFS; k++)
		if (obs_active(r, k) && obs_table[k]->tick) {
			state |= obs_table[k]->needs_state == OBS_STATE_FULL;
			profile |= obs_table[k]->needs_state == OBS_STATE_PROFILE;
		}
	if (state)
		gf_engine_state(r->eng, r->xy, r->v);
	if (profile)
		gf_engine_profile(r->eng, r->py, r->pvx);
	obs_run c = obs_view(r, state ? r->xy : NULL, state ? r->v : NULL);
	for (int k = 0; k < OBS_NDEFS; k++)
		if (obs_active(r, k) && obs_table[k]->tick)
			obs_table[k]->tick(r->obs[k], &c);
}

/* Every observable with a structure tick, in table order, on the
 * synchronous state. */
static void structure_tick(gf_run *r)
{
	gf_engine_state(r->eng, r->xy, r->v);
	obs_run c = obs_view(r, r->xy, r->v);
	for (int k = 0; k < OBS_NDEFS; k++)
		if (obs_active(r, k) && obs_table[k]->structure)
			obs_table[k]->structure(r->obs[k], &c);
}

/* Does an observable of the scene have a tick of this kind (0 series, 1
 * structure)? */
static int wants_tick(const gf_run *r, int structure)
{
	for (int k = 0; k < OBS_NDEFS; k++)
		if (obs_active(r, k) && (structure ? obs_table[k]->structure != NULL : obs_table[k]->tick != NULL))
			return 1;
	return 0;
}

/* ------------------------------------------------------------- blocks */

static void block_close(gf_run *r, double wall_now)
{
	gf_accum a;
	gf_engine_take_accum(r->eng, &a);
	double *x = r->row;
	memset(x, 0, sizeof(double) * (size_t)r->nvar);
	x[V_DUR] = a.duration;
	x[V_KXX] = a.kin[0]; x[V_KXY] = a.kin[1]; x[V_KYY] = a.kin[2];
	x[V_DISS] = a.diss;
	x[V_NCOLL] = (double)a.collisions;
	obs_run c = obs_view(r, NULL, NULL);
	for (int k = 0; k < OBS_NDEFS; k++)
		if (obs_active(r, k) && obs_table[k]->block)
			obs_table[k]->block(r->obs[k], &c, x);
	gf_blocks_add(r->blk, x);
	double w = r->wall_started ? wall_now - r->wall_mark : 0.0;
	r->wall_mark = wall_now;
	r->wall_started = 1;
	gf_blocks_add(r->wall, &w);
}

static void start_measuring(gf_run *r, double wall_now)
{
	gf_accum discard;
	gf_engine_take_accum(r->eng, &discard);
	r->phase = GF_PHASE_MEASURING;
	r->meas_start = gf_engine_collisions(r->eng);
	obs_run c = obs_view(r, NULL, NULL);
	for (int k = 0; k < OBS_NDEFS; k++)
		if (obs_active(r, k) && obs_table[k]->start)
			obs_table[k]->start(r->obs[k], &c);
	r->next_block = r->meas_start + r->block_len;
	r->wall_mark = wall_now;
	r->wall_started = 1;
}

/* ------------------------------------------------------------ public */

/* The engine configuration a scene asks for (zeroed first: it is saved
 * byte for byte in snapshots). */
static gf_engine_config engine_config(const gf_scene *s)
{
	gf_engine_config c;
	memset(&c, 0, sizeof(c));
	unsigned o = s->observables, acc = 0;
	if (o & (GF_OBS_TEMPERATURE | GF_OBS_STRESS))
		acc |= GF_ACC_KINETIC;
	if (o & GF_OBS_STRESS)
		acc |= GF_ACC_VIRIAL;
	if (o & GF_OBS_COLLISION_ANGLES)
		acc |= GF_ACC_ANGLES;
	c.n = s->count;
	c.area_fraction = s->area_fraction;
	c.restitution = s->restitution;
	c.tc_time = s->tc_time;
	c.shear_rate = s->shear_rate;
	c.temperature = s->temperature;
	c.melt = s->melt;
	c.init = s->init;
	c.seed = s->seed;
	c.acc_flags = acc;
	c.angle_bins = (o & GF_OBS_COLLISION_ANGLES) ? s->angle_bins : 0;
	return c;
}

/* Every observable's state (all of them: a format-3 row is in every
 * scene's table), set up for those the scene lists, their collision hooks
 * attached, their block variables counted into r->nvar. */
static int obs_alloc(gf_run *r, char *err, size_t errlen)
{
	obs_run c = obs_view(r, NULL, NULL);
	r->nvar = V_LEGACY;
	for (int k = 0; k < OBS_NDEFS; k++) {
		const obs_def *d = obs_table[k];
		r->obs[k] = calloc(1, d->size ? d->size : 1);
		if (!r->obs[k]) {
			snprintf(err, errlen, "out of memory for the observable %s", d->name);
			return -ENOMEM;
		}
		if (!obs_active(r, k))
			continue;
		if (d->init) {
			int rc = d->init(r->obs[k], &c, r->nvar, err, errlen);
			if (rc < 0)
				return rc;
		}
		if (d->nvar)
			r->nvar += d->nvar(&r->scene);
		if (d->collisions && gf_engine_observe_batch(r->eng, d->collisions, r->obs[k]) < 0) {
			snprintf(err, errlen, "more than %d collision observers", GF_ENGINE_OBSERVERS);
			return -ENOSPC;
		}
	}
	return 0;
}

/* Everything but the engine state: sizes, blocks, series, scratch.  On a
 * resume (r->eng == NULL) also the engine's memory, without a state. */
int run_alloc(gf_run *r, char *err, size_t errlen)
{
	const gf_scene *s = &r->scene;
	if (!r->eng) {
		gf_engine_config c = engine_config(s);
		r->eng = engine_alloc(&c);
		if (!r->eng)
			goto oom;
	}
	r->sigma = gf_engine_sigma(r->eng);
	r->eq_end = (uint64_t)llround(s->equilibrate * s->count);
	r->meas_target = (uint64_t)llround(s->measure * s->count);
	r->block_len = (uint64_t)(s->count / 2 > 0 ? s->count / 2 : 1);
	int rc = obs_alloc(r, err, errlen);
	if (rc < 0)
		return rc;
	r->blk = gf_blocks_new(r->nvar, BLOCK_CAP);
	r->wall = gf_blocks_new(1, BLOCK_CAP);
	r->row = calloc((size_t)r->nvar, sizeof(double));
	r->xy = malloc(sizeof(double) * 2 * (size_t)r->n);
	r->v = malloc(sizeof(double) * 2 * (size_t)r->n);
	r->py = malloc(sizeof(double) * (size_t)r->n);
	r->pvx = malloc(sizeof(double) * (size_t)r->n);
	if (!r->blk || !r->wall || !r->row || !r->xy || !r->v || !r->py || !r->pvx)
		goto oom;
	for (int k = 0; k < GF_SERIES_COUNT; k++)
		if (series_init(&r->series[k], k <= GF_SERIES_GAMMA_CAL ? s->series_every
					   : STRUCT_PER_DISK * (int64_t)r->n) < 0)
			goto oom;
	return 0;
oom:
	snprintf(err, errlen, "out of memory setting up the run of %lld disks", (long long)s->count);
	return -ENOMEM;
}

/* A run for a validated scene, with nothing allocated yet. */
int run_create(const gf_scene *s, gf_run **ret, char *err, size_t errlen)
{
	int rc = gf_scene_validate(s, err, errlen);
	if (rc < 0)
		return rc;
	gf_run *r = calloc(1, sizeof(*r));
	if (!r)
		return -ENOMEM;
	r->scene = *s;
	r->scene_hash = run_scene_hash(s);
	r->n = (int)s->count;
	r->gs = s->shear_rate > 0 ? s->shear_rate : 1.0;
	*ret = r;
	return 0;
}

int gf_run_new(const gf_scene *s, gf_run **ret, char *err, size_t errlen)
{
	gf_run *r;
	int rc = run_create(s, &r, err, errlen);
	if (rc < 0)
		return rc;
	gf_engine_config c = engine_config(s);
	rc = gf_engine_new(&c, &r->eng, err, errlen);
	if (rc < 0)
		goto fail;
	rc = run_alloc(r, err, errlen);
	if (rc < 0)
		goto fail;
	r->phase = GF_PHASE_EQUILIBRATING;
	r->next_sample = 0;
	*ret = r;
	return 0;
fail:
	gf_run_free(r);
	return rc;
}

gf_run *gf_run_free(gf_run *r)
{
	if (!r)
		return NULL;
	gf_engine_free(r->eng);
	gf_blocks_free(r->blk);
	gf_blocks_free(r->wall);
	for (int k = 0; k < GF_SERIES_COUNT; k++)
		series_done(&r->series[k]);
	for (int k = 0; k < OBS_NDEFS; k++) {
		if (r->obs[k] && obs_table[k]->done)
			obs_table[k]->done(r->obs[k]);
		free(r->obs[k]);
	}
	free(r->row);
	free(r->xy);
	free(r->v);
	free(r->py);
	free(r->pvx);
	free(r);
	return NULL;
}

static inline uint64_t umin(uint64_t a, uint64_t b) { return a < b ? a : b; }

/* The early stops of run.stop_after_crystal and run.until_time: functions
 * of the saved state only, so that a resumed run stops where the
 * uninterrupted one does and a done run can say why it ended. */
static int crystal_held(const gf_run *r)
{
	const gf_crystal_report *c = obs_crystal_report(r->obs[OBS_CRYSTAL]);
	return r->scene.stop_after_crystal > 0 && c && c->state == GF_CRYSTAL_CRYSTAL &&
	       c->time - c->onset >= r->scene.stop_after_crystal; /* false while onset is NAN */
}

static int time_up(const gf_run *r)
{
	return r->scene.until_time > 0 && gf_engine_time(r->eng) * r->gs >= r->scene.until_time;
}

/* run.until_time in engine time (INFINITY when off). */
static double until_engine_time(const gf_run *r)
{
	return r->scene.until_time > 0 ? r->scene.until_time / r->gs : INFINITY;
}

const char *gf_stop_name(int reason)
{
	static const char *const names[GF_STOP_COUNT] = {
		"none", "measure", "targets", "until_time", "crystal", "no_collisions",
	};
	return reason >= 0 && reason < GF_STOP_COUNT ? names[reason] : NULL;
}

/* Why a done run ended, in the order gf_run_step checks. */
void run_stop_reason(const gf_run *r, gf_report *ret)
{
	const gf_scene *s = &r->scene;
	uint64_t c = gf_engine_collisions(r->eng);
	int why = GF_STOP_NONE;
	if (r->phase == GF_PHASE_DONE) {
		if (crystal_held(r))
			why = GF_STOP_CRYSTAL;
		else if (r->targets_met)
			why = GF_STOP_TARGETS;
		else if (s->measure > 0 && c >= r->eq_end && c - r->meas_start >= r->meas_target)
			why = GF_STOP_MEASURE;
		else if (time_up(r))
			why = GF_STOP_UNTIL_TIME;
		else
			why = GF_STOP_NO_COLLISIONS;
	}
	ret->stop_reason = why;
	switch (why) {
	case GF_STOP_CRYSTAL:
		snprintf(ret->stopped, sizeof(ret->stopped), "ended at t = %.6g: the crystal has held "
			 "since its onset at t = %.6g, at least run.stop_after_crystal = %g",
			 obs_crystal_report(r->obs[OBS_CRYSTAL])->time,
			 obs_crystal_report(r->obs[OBS_CRYSTAL])->onset, s->stop_after_crystal);
		break;
	case GF_STOP_TARGETS:
		snprintf(ret->stopped, sizeof(ret->stopped), "ended at t = %.6g: every run.target_error "
			 "was reached", ret->time);
		break;
	case GF_STOP_MEASURE:
		snprintf(ret->stopped, sizeof(ret->stopped), "ended at t = %.6g: run.measure = %g "
			 "collisions per disk measured", ret->time, s->measure);
		break;
	case GF_STOP_UNTIL_TIME:
		snprintf(ret->stopped, sizeof(ret->stopped), "ended at t = %.6g: run.until_time = %g "
			 "reached", ret->time, s->until_time);
		break;
	case GF_STOP_NO_COLLISIONS:
		snprintf(ret->stopped, sizeof(ret->stopped), "ended at t = %.6g: no disks can collide "
			 "any more", ret->time);
		break;
	default:
		ret->stopped[0] = '\0';
	}
}

int gf_run_step(gf_run *r, uint64_t max_collisions, double wall_now)
{
	return gf_run_step_until(r, max_collisions, INFINITY, wall_now);
}

/* The ticks, the phase change and the block close due at collision count
 * c, in the order the run has always taken them; 1 when the run is done
 * (a crystal held, run.measure measured, every target reached, or
 * run.until_time reached). */
static int run_due(gf_run *r, uint64_t c, int want_series, int want_struct, double wall_now)
{
	if (want_series && c >= r->next_sample) {
		sample(r);
		r->next_sample = c + (uint64_t)r->scene.series_every;
	}
	if (r->phase == GF_PHASE_EQUILIBRATING && c >= r->eq_end)
		start_measuring(r, wall_now);
	if (want_struct && c >= r->next_struct) {
		structure_tick(r);
		r->next_struct = c + (uint64_t)STRUCT_PER_DISK * (uint64_t)r->n;
		if (crystal_held(r))
			return 1;
	}
	if (r->phase == GF_PHASE_MEASURING && c >= r->next_block) {
		block_close(r, wall_now);
		r->next_block += r->block_len;
		if (r->scene.measure > 0 && c - r->meas_start >= r->meas_target)
			return 1;
		if (r->blk->n % 16 == 0 && r->blk->pending_n == 0 && run_targets_reached(r)) {
			r->targets_met = 1;
			return 1;
		}
	}
	return time_up(r);
}

/* The collision count of the next thing due after c (at most stop). */
static uint64_t next_due(const gf_run *r, uint64_t c, uint64_t stop, int want_series, int want_struct)
{
	uint64_t next = stop;
	if (want_series)
		next = umin(next, r->next_sample);
	if (want_struct)
		next = umin(next, r->next_struct);
	next = umin(next, r->phase == GF_PHASE_EQUILIBRATING ? r->eq_end : r->next_block);
	return next <= c ? c + 1 : next;
}

enum { ADV_ON, ADV_LIMIT, ADV_DONE };

/* The engine from collision c toward collision next, within max_time:
 * ADV_ON, ADV_LIMIT (the next event lies beyond max_time), ADV_DONE
 * (run.until_time reached, or nothing can collide any more), or -errno. */
static int advance(gf_run *r, uint64_t c, uint64_t next, double max_time)
{
	/* run.until_time caps the engine's time too, so where the run ends
	 * never depends on how the caller slices it: every event up to
	 * until_time, then the first collision after it */
	double until = until_engine_time(r), tmax = max_time < until ? max_time : until;
	int rc = gf_engine_advance(r->eng, next - c, tmax);
	if (rc < 0)
		return rc;
	if (gf_engine_collisions(r->eng) < next && gf_engine_next_time(r->eng) < INFINITY) {
		if (tmax < until || !(gf_engine_next_time(r->eng) > until))
			return ADV_LIMIT;
		rc = gf_engine_advance(r->eng, 1, INFINITY);
		if (rc < 0)
			return rc;
		return time_up(r) ? ADV_DONE : ADV_ON;
	}
	/* short of next: nothing can collide any more (e.g. two disks flying apart) */
	return gf_engine_collisions(r->eng) < next ? ADV_DONE : ADV_ON;
}

int gf_run_step_until(gf_run *r, uint64_t max_collisions, double max_time, double wall_now)
{
	if (r->phase == GF_PHASE_DONE || r->phase == GF_PHASE_FAILED)
		return 0;
	uint64_t stop = gf_engine_collisions(r->eng) + max_collisions;
	if (!r->wall_started && r->phase == GF_PHASE_MEASURING) {
		/* resumed: wall time restarts from this process's clock */
		r->wall_mark = wall_now;
		r->wall_started = 1;
	}
	int want_series = wants_tick(r, 0), want_struct = wants_tick(r, 1);
	while (r->phase <= GF_PHASE_MEASURING) {
		uint64_t c = gf_engine_collisions(r->eng);
		if (run_due(r, c, want_series, want_struct, wall_now)) {
			r->phase = GF_PHASE_DONE;
			break;
		}
		if (c >= stop)
			break;
		int rc = advance(r, c, next_due(r, c, stop, want_series, want_struct), max_time);
		if (rc < 0) {
			r->phase = GF_PHASE_FAILED;
			return rc;
		}
		if (rc == ADV_DONE)
			r->phase = GF_PHASE_DONE;
		if (rc != ADV_ON)
			break;
	}
	return 0;
}

/* ------------------------------------------------------------ extend, branch */

/* Why a done run stopped, with the scene it holds (GF_STOP_*). */
static int stop_why(const gf_run *r)
{
	gf_report tmp;
	tmp.time = gf_engine_time(r->eng);
	run_stop_reason(r, &tmp);
	return tmp.stop_reason;
}

int gf_run_extend(gf_run *r, const gf_scene *s, char *err, size_t errlen)
{
	int rc = gf_scene_validate(s, err, errlen);
	if (rc < 0 || (rc = gf_scene_extend_check(&r->scene, s, NULL, err, errlen)) < 0)
		return rc;
	if (r->phase == GF_PHASE_FAILED) {
		snprintf(err, errlen, "a failed run cannot be extended");
		return -EINVAL;
	}
	int why = r->phase == GF_PHASE_DONE ? stop_why(r) : GF_STOP_NONE;
	r->scene = *s;
	r->scene_hash = run_scene_hash(s);
	r->meas_target = (uint64_t)llround(s->measure * s->count);
	if (why == GF_STOP_NONE || why == GF_STOP_NO_COLLISIONS)
		return 0;   /* going on anyway, or nothing can collide: as it was */
	uint64_t c = gf_engine_collisions(r->eng);
	r->targets_met = r->targets_met && run_targets_reached(r);
	int done = crystal_held(r) || r->targets_met || time_up(r) ||
		   (s->measure > 0 && c >= r->eq_end && c - r->meas_start >= r->meas_target);
	if (!done)
		r->phase = c >= r->eq_end ? GF_PHASE_MEASURING : GF_PHASE_EQUILIBRATING;
	return 0;
}

int gf_run_branch(gf_run *parent, const gf_scene *s, gf_run **ret, char *err, size_t errlen)
{
	if (s->count != parent->scene.count || s->area_fraction != parent->scene.area_fraction) {
		int n = s->count != parent->scene.count;
		snprintf(err, errlen, "%s = %.17g differs from the snapshot's %.17g: a branch takes "
			 "N and the area fraction from its parent (leave the key out or set it to "
			 "the parent's)", n ? "particles.count" : "particles.area_fraction",
			 n ? (double)s->count : s->area_fraction,
			 n ? (double)parent->scene.count : parent->scene.area_fraction);
		return -EINVAL;
	}
	if (!parent->eng) {
		snprintf(err, errlen, "the parent run has no engine (branched already)");
		return -EINVAL;
	}
	gf_run *r;
	int rc = run_create(s, &r, err, errlen);
	if (rc < 0)
		return rc;
	gf_engine_config c = engine_config(s);
	rc = engine_branch(parent->eng, &c, err, errlen);
	if (rc < 0) {
		gf_run_free(r);
		return rc;
	}
	r->eng = parent->eng;  /* the parent gives its disks away: it can only be freed now */
	parent->eng = NULL;
	rc = run_alloc(r, err, errlen);
	if (rc < 0) {
		gf_run_free(r);
		return rc;
	}
	r->phase = GF_PHASE_EQUILIBRATING;
	*ret = r;
	return 0;
}

int gf_run_phase(const gf_run *r) { return r->phase; }
const gf_scene *gf_run_scene(const gf_run *r) { return &r->scene; }
gf_engine *gf_run_engine(gf_run *r) { return r->eng; }

const gf_series *gf_run_series(const gf_run *r, int which)
{
	if (which == GF_SERIES_T && !(r->scene.observables & (GF_OBS_TEMPERATURE | GF_OBS_STRESS)))
		return NULL;
	if (which == GF_SERIES_GAMMA_CAL && !(r->scene.observables & GF_OBS_SHEAR_RATE))
		return NULL;
	if (which >= GF_SERIES_CRYSTAL_STATE && !(r->scene.observables & GF_OBS_CRYSTAL))
		return NULL;
	return which >= 0 && which < GF_SERIES_COUNT ? &r->series[which] : NULL;
}

uint64_t gf_run_remaining(const gf_run *r)
{
	uint64_t c = gf_engine_collisions(r->eng);
	if (r->phase == GF_PHASE_EQUILIBRATING)
		return (r->eq_end > c ? r->eq_end - c : 0) + r->meas_target;
	if (r->phase == GF_PHASE_MEASURING && r->meas_target > 0) {
		uint64_t done = c - r->meas_start;
		return r->meas_target > done ? r->meas_target - done : 0;
	}
	return 0;
}
