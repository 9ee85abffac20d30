/* test-state.c - exact state: save, load, continue bit for bit; the saved
 * calendar against one rebuilt from the saved state; damaged fields. */
#include <math.h>
#include <string.h>
#include "../check.h"
#include "../bruteforce.h"
#include "granflow/granflow.h"
#include "granflow/state.h"
#include "engine_impl.h"

#include "state_copy.h"

/* Set value number `at` of a field (converted to its type). */
static void set_value(gf_state *st, void *ctx)
{
	const struct { const char *module, *name; size_t at; double v; } *ed = ctx;
	for (size_t k = 0; k < gf_state_count(st); k++) {
		gf_field *f = gf_state_at(st, k);
		if (strcmp(f->module, ed->module) || strcmp(f->name, ed->name))
			continue;
		char *p = (char *)f->data + ed->at * gf_field_type_size(f->type);
		switch (f->type) {
		case GF_FT_F64: { double v = ed->v; memcpy(p, &v, 8); break; }
		case GF_FT_U64: { uint64_t v = (uint64_t)ed->v; memcpy(p, &v, 8); break; }
		case GF_FT_I64: { int64_t v = (int64_t)ed->v; memcpy(p, &v, 8); break; }
		case GF_FT_U32: { uint32_t v = (uint32_t)ed->v; memcpy(p, &v, 4); break; }
		default: { int32_t v = (int32_t)ed->v; memcpy(p, &v, 4); break; }
		}
		return;
	}
	CHECKF(0, "no field %s/%s", ed->module, ed->name);
}

static gf_run *start(gf_scene *s, uint64_t collisions)
{
	char err[512];
	gf_run *r;
	CHECKF(gf_run_new(s, &r, err, sizeof(err)) == 0, "%s", err);
	CHECK(gf_run_step(r, collisions, 0.0) == 0);
	return r;
}

static void finish(gf_run *r)
{
	while (gf_run_phase(r) <= GF_PHASE_MEASURING)
		CHECK(gf_run_step(r, 7777, 1.0) == 0);
}

static void continuation(double rate, double e, double nu)
{
	gf_scene s;
	gf_scene_defaults(&s);
	s.count = 300; s.shear_rate = rate; s.restitution = e; s.area_fraction = nu;
	s.equilibrate = 20; s.measure = 200; s.series_every = 37;
	s.observables = GF_OBS_TEMPERATURE | GF_OBS_SHEAR_RATE | GF_OBS_STRESS | GF_OBS_PAIR_DISTRIBUTION |
			GF_OBS_COLLISION_ANGLES | GF_OBS_CRYSTAL;
	s.gr_rmax = 3.0;
	gf_run *a = start(&s, 3000), *ref = start(&s, 3000);
	/* save in the equilibration phase and again while measuring */
	for (int stage = 0; stage < 2; stage++) {
		gf_run *b;
		char err[512];
		CHECKF(copy_run(&s, a, &b, err, sizeof(err), NULL, NULL) == 0, "%s", err);
		CHECK(gf_run_digest(a) == gf_run_digest(b));
		CHECK(gf_run_phase(a) == gf_run_phase(b));
		gf_run_free(a);
		a = b;
		CHECK(gf_run_step(a, 40000, 2.0) == 0);
		CHECK(gf_run_step(ref, 40000, 2.0) == 0);
		CHECK(gf_run_digest(a) == gf_run_digest(ref));
	}
	finish(a);
	finish(ref);
	CHECK(gf_run_digest(a) == gf_run_digest(ref));
	gf_report ra, rb;
	gf_run_report(a, &ra);
	gf_run_report(ref, &rb);
	for (int k = 0; k < GF_AVG_COUNT; k++) {
		CHECK(memcmp(&ra.avg[k], &rb.avg[k], sizeof(ra.avg[k])) == 0);
		CHECK(memcmp(&ra.drift_z[k], &rb.drift_z[k], sizeof(double)) == 0);
	}
	gf_crystal_report ca, cb;   /* not in the digest: the whole report, bit for bit */
	CHECK(gf_run_crystal(a, &ca) == 0 && gf_run_crystal(ref, &cb) == 0);
	CHECK(memcmp(&ca, &cb, sizeof(ca)) == 0);
	printf("continuation rate=%g e=%g nu=%g: digest %016llx after %llu collisions\n", rate, e, nu,
	       (unsigned long long)gf_run_digest(a), (unsigned long long)ra.collisions);
	gf_run_free(a);
	gf_run_free(ref);
}

/* The saved calendar, and the calendar rebuilt by predicting every disk
 * afresh from the saved state, give the same next collisions. */
static void calendar_rebuilt(void)
{
	gf_scene s;
	gf_scene_defaults(&s);
	s.count = 400; s.area_fraction = 0.6; s.equilibrate = 50;
	gf_run *a = start(&s, 12345);
	gf_run *b, *c;
	char err[512];
	CHECK(copy_run(&s, a, &b, err, sizeof(err), NULL, NULL) == 0);
	CHECK(copy_run(&s, a, &c, err, sizeof(err), NULL, NULL) == 0);
	engine_resync(gf_run_engine(c));    /* every disk synchronised, every event predicted anew */
	gf_engine *eb = gf_run_engine(b), *ec = gf_run_engine(c);
	/* 3000 collisions: 15 per disk, before round-off differences between the two
	 * (chaotic dynamics amplify them) reach 1e-9 */
	for (int k = 0; k < 3000; k++) {
		CHECK(gf_engine_advance(eb, 1, INFINITY) == 0);
		CHECK(gf_engine_advance(ec, 1, INFINITY) == 0);
		int64_t bi, bj, ci, cj;
		double tb = gf_engine_last_collision(eb, &bi, &bj), tc = gf_engine_last_collision(ec, &ci, &cj);
		if (bi > bj) { int64_t t = bi; bi = bj; bj = t; }
		if (ci > cj) { int64_t t = ci; ci = cj; cj = t; }
		CHECKF(bi == ci && bj == cj && fabs(tb - tc) < 1e-9,
		       "collision %d: saved calendar %lld-%lld at %.15g, rebuilt %lld-%lld at %.15g", k,
		       (long long)bi, (long long)bj, tb, (long long)ci, (long long)cj, tc);
	}
	printf("calendar: saved and rebuilt agree on the next 3000 collisions\n");
	/* damaged fields are refused with a sentence naming them, never half-loaded */
	static const struct { const char *module, *name; size_t at; double v; const char *word; } bad[] = {
		{ "particles", "position", 7, NAN, "/particles/all/position[3][1] is not a number" },
		{ "particles", "position", 0, 3.0, "/particles/all/position[0][0] is out of range" },
		{ "particles", "velocity", 5, INFINITY, "/particles/all/velocity[2][1] is infinite" },
		{ "engine", "now", 0, NAN, "/granflow/state/engine/now is not a number" },
		{ "engine", "restitution", 0, 1.5, "/granflow/state/engine/restitution is out of range" },
		{ "disks", "ev_type", 11, 9, "/granflow/state/disks/ev_type[11] is out of range" },
		{ "disks", "id", 4, 1000, "/granflow/state/disks/id[4] is out of range" },
		{ "disks", "id", 4, 5, "is 5, outside 0..399 or twice" },
		{ "rng", "mti", 0, 625, "/granflow/state/rng/mti is out of range" },
		{ "run", "phase", 0, 3, "/granflow/state/run/phase is out of range" },
		{ "blocks/main", "cap", 0, 256, "/granflow/state/blocks/main/cap is out of range" },
		{ "blocks/main", "total", 0, 3, "/granflow/state/blocks/main is inconsistent" },
		{ "engine/config", "seed", 0, 43, "/granflow/state/engine/config belongs to another configuration" },
		{ "run", "scene_hash", 0, 1, "/granflow/state/run/scene_hash says the state was made by another scene" },
		{ "calendar", "key", 2, NAN, "/granflow/state/calendar/key[2] is not a number" },
		/* -inf would be the calendar's base: every slot NaN or infinite, rebuilt for ever */
		{ "calendar", "key", 5, -INFINITY, "/granflow/state/calendar/key[5] is out of range" },
	};
	for (size_t k = 0; k < sizeof(bad) / sizeof(bad[0]); k++) {
		gf_run *d = (gf_run *)0x1;
		struct edit { const char *module, *name; size_t at; double v; } ed = {
			bad[k].module, bad[k].name, bad[k].at, bad[k].v };
		CHECK(copy_run(&s, a, &d, err, sizeof(err), set_value, &ed) == -EINVAL);
		CHECKF(strstr(err, bad[k].word) != NULL, "%s.%s: '%s' lacks '%s'", bad[k].module, bad[k].name, err,
		       bad[k].word);
		CHECK(d == (gf_run *)0x1);
	}
	printf("calendar: %zu damaged fields refused, each named\n", sizeof(bad) / sizeof(bad[0]));
	/* a series stored but for its last 2 points: the store refills it only
	 * with the points just before them (one series_every before the first
	 * held), not with earlier ones that merely come before */
	{
		const gf_series *t = gf_run_series(a, GF_SERIES_T);
		int64_t cnt = t->count, n = t->n;
		CHECK(cnt > 6 && n == cnt && t->every > 0);
		gf_run_series_stored(a, GF_SERIES_T, cnt - 2);
		gf_run *e;
		CHECK(copy_run(&s, a, &e, err, sizeof(err), NULL, NULL) == 0);
		CHECK(gf_run_series(e, GF_SERIES_T)->n == 2);
		/* points n-6 .. n-4: a gap of one point before the held ones */
		CHECK(gf_run_series_refill(e, GF_SERIES_T, 3, t->step + n - 6, t->time + n - 6, t->value + n - 6) == -EINVAL);
		CHECK(gf_run_series(e, GF_SERIES_T)->n == 2);
		CHECK(gf_run_series_refill(e, GF_SERIES_T, 3, t->step + n - 5, t->time + n - 5, t->value + n - 5) == 0);
		const gf_series *u = gf_run_series(e, GF_SERIES_T);
		CHECK(u->n == 5 && memcmp(u->step, t->step + n - 5, 5 * sizeof(*u->step)) == 0);
		gf_run_free(e);
		printf("calendar: a store refills a series only with the points just before those held\n");
	}
	/* a stored series: the state carries no point of it; refilling from a
	 * store checks that the store ends with the series' last point */
	{
		const gf_series *t = gf_run_series(a, GF_SERIES_T);
		int64_t cnt = t->count, n = t->n;
		CHECK(cnt > 3 && n == cnt);
		uint64_t *st = malloc(sizeof(*st) * (size_t)n);
		double *tt = malloc(sizeof(*tt) * (size_t)n), *vv = malloc(sizeof(*vv) * (size_t)n);
		CHECK(st && tt && vv);
		memcpy(st, t->step, sizeof(*st) * (size_t)n);
		memcpy(tt, t->time, sizeof(*tt) * (size_t)n);
		memcpy(vv, t->value, sizeof(*vv) * (size_t)n);
		gf_run_series_stored(a, GF_SERIES_T, cnt);
		gf_run *e;
		CHECK(copy_run(&s, a, &e, err, sizeof(err), NULL, NULL) == 0);
		CHECK(gf_run_series(e, GF_SERIES_T)->n == 0 && gf_run_series(e, GF_SERIES_T)->count == cnt);
		CHECK(gf_run_digest(e) == gf_run_digest(a));
		vv[n - 1] += 1e-9;   /* another run's store */
		CHECK(gf_run_series_refill(e, GF_SERIES_T, 3, st + n - 3, tt + n - 3, vv + n - 3) == -EINVAL);
		vv[n - 1] -= 1e-9;
		CHECK(gf_run_series_refill(e, GF_SERIES_T, 3, st + n - 3, tt + n - 3, vv + n - 3) == 0);
		CHECK(gf_run_series(e, GF_SERIES_T)->n == 3 &&
		      gf_run_series(e, GF_SERIES_T)->value[2] == t->value[t->n - 1]);
		gf_run_free(e);
		free(st);
		free(tt);
		free(vv);
		printf("calendar: a stored series is refilled only from a store that ends with its last point\n");
	}
	/* another scene */
	gf_scene other = s;
	other.equilibrate = 51;
	gf_run *d = (gf_run *)0x1;
	CHECK(copy_run(&other, a, &d, err, sizeof(err), NULL, NULL) == -EINVAL);
	CHECKF(strstr(err, "another scene") != NULL, "%s", err);
	CHECK(d == (gf_run *)0x1);
	gf_run_free(a); gf_run_free(b); gf_run_free(c);
}

/* Several values at once (a list ended by a NULL module), so that a damaged
 * block store can be made consistent in every other respect. */
struct edit { const char *module, *name; size_t at; double v; };
static void set_values(gf_state *st, void *ctx)
{
	for (const struct edit *ed = ctx; ed->module; ed++)
		set_value(st, (void *)ed);
}

/* A block store's sizes from a file are checked before use: n below cap
 * (gf_blocks_add writes row n before it merges at cap: n == cap would be
 * written past the store), and n x width + pending_n without wrapping
 * around 2^64 (a wrapped total passes the consistency check). */
static void blocks_bounds(void)
{
	gf_scene s;
	gf_scene_defaults(&s);
	s.count = 100; s.equilibrate = 50;
	s.observables = GF_OBS_TEMPERATURE | GF_OBS_STRESS | GF_OBS_PAIR_DISTRIBUTION | GF_OBS_COLLISION_ANGLES;
	gf_run *a = start(&s, 2000);
	char err[512];
	static const struct { struct edit ed[5]; const char *word; } bad[] = {
		{ { { "blocks/main", "n", 0, 512 }, { "blocks/main", "width", 0, 1 }, { "blocks/main", "pending_n", 0, 0 },
		    { "blocks/main", "total", 0, 512 } }, "/granflow/state/blocks/main/n is out of range" },
		{ { { "blocks/gr", "n", 0, 32 }, { "blocks/gr", "width", 0, 1 }, { "blocks/gr", "pending_n", 0, 0 },
		    { "blocks/gr", "total", 0, 32 } }, "/granflow/state/blocks/gr/n is out of range" },
		{ { { "blocks/angles", "n", 0, 32 }, { "blocks/angles", "width", 0, 1 },
		    { "blocks/angles", "pending_n", 0, 0 }, { "blocks/angles", "total", 0, 32 } },
		  "/granflow/state/blocks/angles/n is out of range" },
		/* 2 x 2^63 wraps to 0 */
		{ { { "blocks/main", "n", 0, 2 }, { "blocks/main", "width", 0, 0x1p63 }, { "blocks/main", "pending_n", 0, 0 },
		    { "blocks/main", "total", 0, 0 } }, "/granflow/state/blocks/main is inconsistent" },
		{ { { "blocks/gr", "n", 0, 4 }, { "blocks/gr", "width", 0, 0x1p62 }, { "blocks/gr", "pending_n", 0, 0 },
		    { "blocks/gr", "total", 0, 0 } }, "/granflow/state/blocks/gr is inconsistent" },
	};
	for (size_t k = 0; k < sizeof(bad) / sizeof(bad[0]); k++) {
		gf_run *d = (gf_run *)0x1;
		int rc = copy_run(&s, a, &d, err, sizeof(err), set_values, (void *)bad[k].ed);
		CHECKF(rc == -EINVAL, "damaged store %zu loaded (rc %d)", k, rc);
		CHECKF(strstr(err, bad[k].word) != NULL, "store %zu: '%s' lacks '%s'", k, err, bad[k].word);
		CHECK(d == (gf_run *)0x1);
	}
	/* the largest n that is valid still loads and runs */
	static const struct edit ok[] = {
		{ "blocks/gr", "n", 0, 31 }, { "blocks/gr", "width", 0, 1 }, { "blocks/gr", "pending_n", 0, 0 },
		{ "blocks/gr", "total", 0, 31 }, { NULL, NULL, 0, 0 } };
	gf_run *d;
	CHECKF(copy_run(&s, a, &d, err, sizeof(err), set_values, (void *)ok) == 0, "%s", err);
	CHECK(gf_run_step(d, 20000, 1.0) == 0);
	gf_run_free(d);
	gf_run_free(a);
	printf("blocks: %zu damaged block stores (n = cap, a wrapped total) refused, each named\n",
	       sizeof(bad) / sizeof(bad[0]));
}

/* run.until_time ends a run at the same state however it is sliced: by
 * collision counts, by simulated-time budgets, or in one call. */
static void until_time_slicing(void)
{
	gf_scene s;
	gf_scene_defaults(&s);
	s.count = 200; s.equilibrate = 10; s.measure = 0; s.series_every = 23;
	s.until_time = 7.25;
	uint64_t d[3];
	double t[3];
	for (int way = 0; way < 3; way++) {
		char err[512];
		gf_run *r;
		CHECKF(gf_run_new(&s, &r, err, sizeof(err)) == 0, "%s", err);
		while (gf_run_phase(r) <= GF_PHASE_MEASURING) {
			if (way == 0)
				CHECK(gf_run_step(r, UINT64_MAX / 4, 0.0) == 0);
			else if (way == 1)
				CHECK(gf_run_step(r, 97, 0.0) == 0);
			else
				CHECK(gf_run_step_until(r, UINT64_MAX / 4, gf_engine_time(gf_run_engine(r)) + 0.0137, 0.0) == 0);
		}
		CHECK(gf_run_phase(r) == GF_PHASE_DONE);
		d[way] = gf_run_digest(r);
		t[way] = gf_engine_time(gf_run_engine(r));
		gf_run_free(r);
	}
	CHECKF(d[0] == d[1] && d[0] == d[2], "until_time: digests %016llx %016llx %016llx",
	       (unsigned long long)d[0], (unsigned long long)d[1], (unsigned long long)d[2]);
	CHECK(t[0] >= 7.25 && t[0] < 7.25 + 0.05);
	printf("until_time: the same digest %016llx at t = %.6f in three slicings\n",
	       (unsigned long long)d[0], t[0]);
}

/* Every saved disks/cross_t one ulp later: no longer the crossing of the
 * saved position, so each is kept in the engine's side table on loading. */
static void later_crossings(gf_state *st, void *ctx)
{
	(void)ctx;
	for (size_t k = 0; k < gf_state_count(st); k++) {
		gf_field *f = gf_state_at(st, k);
		if (strcmp(f->module, "disks") || strcmp(f->name, "cross_t"))
			continue;
		double *v = f->data;
		for (uint64_t i = 0; i < f->dims[0]; i++)
			if (isfinite(v[i]))
				v[i] = nextafter(v[i], INFINITY);
	}
}

/* The side table's invariants: one flag per entry, and every entry
 * reachable by linear probing from its home slot. */
static void kept_consistent(const gf_engine *e)
{
	int32_t flagged = 0, used = 0;
	for (int32_t i = 0; i < e->n; i++)
		flagged += (e->d[i].flags & DF_XO) != 0;
	for (int32_t h = 0; h < e->xo_cap; h++) {
		if (!e->xo[h].used)
			continue;
		used++;
		int32_t i = e->xo[h].i;
		CHECKF(i >= 0 && i < e->n && (e->d[i].flags & DF_XO), "slot %d: disk %d not flagged", h, i);
		uint32_t m = (uint32_t)e->xo_cap - 1, k = ((uint32_t)i * 2654435761u) & m;
		for (; k != (uint32_t)h; k = (k + 1) & m)
			CHECKF(e->xo[k].used, "slot %d (disk %d) unreachable from its home", h, i);
	}
	CHECKF(flagged == used && used == e->xo_n, "flags %d, entries %d, count %d", flagged, used, e->xo_n);
}

/* Crossings that are not the ones of the disks' positions (what a collision
 * refused by round-off leaves, engine_impl.h): kept on loading, saved again
 * as they were, dropped at each disk's next collision or crossing, and a
 * run holding them resumes bit for bit. */
static void kept_crossings(void)
{
	gf_scene s;
	gf_scene_defaults(&s);
	s.count = 400; s.equilibrate = 50;
	gf_run *a = start(&s, 5000), *b, *c;
	char err[512];
	CHECKF(copy_run(&s, a, &b, err, sizeof(err), later_crossings, NULL) == 0, "%s", err);
	gf_engine *eb = gf_run_engine(b);
	int32_t kept = eb->xo_n;
	CHECKF(kept > eb->n / 2, "%d of %d crossings kept", kept, eb->n);
	kept_consistent(eb);
	CHECKF(copy_run(&s, b, &c, err, sizeof(err), NULL, NULL) == 0, "%s", err);
	CHECK(gf_run_digest(b) == gf_run_digest(c) && gf_run_engine(c)->xo_n == kept);
	CHECK(gf_run_digest(a) != gf_run_digest(b));   /* the digest sees the kept crossings */
	for (int k = 0; k < 20; k++) {
		CHECK(gf_run_step(b, 300, 2.0) == 0);
		CHECK(gf_run_step(c, 300, 2.0) == 0);
		CHECK(gf_run_digest(b) == gf_run_digest(c));
		kept_consistent(eb);
		if (k == 9) {   /* resume again while entries remain */
			gf_run *d;
			CHECKF(copy_run(&s, c, &d, err, sizeof(err), NULL, NULL) == 0, "%s", err);
			CHECK(gf_run_digest(c) == gf_run_digest(d) && gf_run_engine(d)->xo_n == gf_run_engine(c)->xo_n);
			gf_run_free(c);
			c = d;
		}
	}
	CHECKF(eb->xo_n < kept / 10, "%d of %d kept crossings left after 6000 collisions", eb->xo_n, kept);
	printf("kept crossings: %d on loading, %d left after 6000 collisions, runs agree\n", kept, eb->xo_n);
	gf_run_free(a);
	gf_run_free(b);
	gf_run_free(c);
}

/* Copy the fields of src that dst has, by name (dst of another format). */
static void copy_by_name(gf_state *src, gf_state *dst)
{
	for (size_t k = 0; k < gf_state_count(dst); k++) {
		gf_field *b = gf_state_at(dst, k);
		size_t q = 0;
		while (q < gf_state_count(src) && (strcmp(gf_state_at(src, q)->module, b->module) ||
						   strcmp(gf_state_at(src, q)->name, b->name)))
			q++;
		CHECKF(q < gf_state_count(src), "%s/%s not saved", b->module, b->name);
		gf_field *a = gf_state_at(src, q);
		if (b->flags & GF_FF_VARLEN)
			CHECK(gf_state_resize(dst, k, a->dims[0]) == 0);
		memcpy(b->data, a->data, gf_field_count(a) * gf_field_type_size(a->type));
	}
}

/* Neighbour-list mode (nu = 0.8, without shear and under it): a state
 * saved mid-run has the centres, the restored run rebuilds the lists from
 * them and goes on bit for bit; a centre too far from its disk is refused.
 * Without shear, a format-4 state of the same scene (cell mode, as every
 * format-4 writer ran) loads in cell mode and goes on as the run in cell
 * mode does. */
/* The column of x as cell_of_position finds it (no shear, x in [-1/2, 1/2)). */
static int32_t column_of(const gf_engine *g, double x)
{
	int32_t c = (int32_t)floor((x + 0.5) / g->wcol);
	return c < 0 ? 0 : c >= g->ncol ? g->ncol - 1 : c;
}

/* A list-mode state saved right after a full rebuild loads, even when a
 * disk sits just below a column boundary (its cell is its position's,
 * and its list centre must be in that cell for nlist_restore): the whole
 * box shifted in x so that disk 0 lies on the last double below a
 * boundary that a float rounding of it would cross. */
static void centre_at_cell_edge(void)
{
	gf_scene s;
	gf_scene_defaults(&s);
	s.count = 400; s.shear_rate = 0.0; s.restitution = 1.0; s.area_fraction = 0.8;
	s.equilibrate = 20; s.measure = 200;
	gf_run *a = start(&s, 5000), *b;
	gf_engine *g = gf_run_engine(a);
	CHECK(g->nlist && g->gamma == 0.0);
	engine_sync(g, g->now, 0.0);
	double x0 = NAN;
	for (int32_t k = 1; k < g->ncol && isnan(x0); k++) {
		double y = -0.5 + k * g->wcol;   /* the first double of column k */
		while (column_of(g, y) >= k)
			y = nextafter(y, -INFINITY);
		while (column_of(g, y) < k)
			y = nextafter(y, INFINITY);
		double x = nextafter(y, -INFINITY);   /* column k - 1, its float in column k? */
		if (column_of(g, x) == k - 1 && column_of(g, (double)(float)x) == k)
			x0 = x;
	}
	CHECK(!isnan(x0));
	double delta = x0 - g->p[0].x;
	for (int32_t i = 0; i < g->n; i++)
		g->p[i].x += delta;
	g->p[0].x = x0;
	engine_rebuild(g);
	char err[512];
	CHECKF(copy_run(&s, a, &b, err, sizeof(err), NULL, NULL) == 0,
	       "a state with a disk at a cell's edge does not load: %s", err);
	CHECK(gf_run_digest(a) == gf_run_digest(b));
	printf("list state: a disk just below a cell boundary at the rebuild, saved and loaded\n");
	gf_run_free(a); gf_run_free(b);
}

/* The saved list centres made doubles that are not floats (as an earlier
 * build saved them): each moved by -2^-27, 0 or 2^-27. */
static void unround_centres(gf_state *st, void *ctx)
{
	(void)ctx;
	for (size_t k = 0; k < gf_state_count(st); k++) {
		gf_field *f = gf_state_at(st, k);
		if (strcmp(f->module, "disks") || strcmp(f->name, "list_centre"))
			continue;
		double *v = f->data;
		for (uint64_t q = 0; q < gf_field_count(f); q++)
			v[q] += ldexp((double)(q % 3) - 1.0, -27);
		return;
	}
	CHECKF(0, "no field disks/list_centre");
}

/* How many saved list centres are not floats. */
static uint64_t centres_not_float(const gf_run *r)
{
	gf_state *st;
	CHECK(gf_state_save(r, &st) == 0);
	uint64_t bad = 0;
	for (size_t k = 0; k < gf_state_count(st); k++) {
		gf_field *f = gf_state_at(st, k);
		if (!strcmp(f->module, "disks") && !strcmp(f->name, "list_centre"))
			for (uint64_t q = 0; q < gf_field_count(f); q++)
				bad += ((double *)f->data)[q] != (double)(float)((double *)f->data)[q];
	}
	gf_state_free(st);
	return bad;
}

/* A state with double list centres (an earlier build's) loads with its
 * centres rounded: its digest and a save before it runs are the state's as
 * loaded; it then runs with the floats, the next collision always the
 * brute force's. */
static void double_centres(const gf_scene *s, const gf_run *a, double rate)
{
	char err[512];
	gf_run *b, *c;
	CHECK(centres_not_float(a) == 0);
	CHECKF(copy_run(s, a, &b, err, sizeof(err), unround_centres, NULL) == 0, "%s", err);
	CHECK(gf_run_engine(b)->nl_c_saved && centres_not_float(b) > 0);
	CHECKF(copy_run(s, b, &c, err, sizeof(err), NULL, NULL) == 0, "%s", err);
	CHECK(gf_run_digest(c) == gf_run_digest(b) && gf_run_digest(b) != gf_run_digest(a));
	gf_engine *g = gf_run_engine(b);
	int mism = bruteforce_mismatches(g, 2000);   /* (O(N^2) each: 2e3 of them) */
	CHECKF(mism == 0, "double centres: %d of 2e3 collisions not the brute force's", mism);
	CHECK(!g->nl_c_saved && centres_not_float(b) == 0);
	CHECK(gf_engine_advance(gf_run_engine(c), 2000, INFINITY) == 0);
	CHECK(gf_run_digest(c) == gf_run_digest(b));
	printf("list state rate=%g: double centres (an earlier build's) loaded rounded, the state's digest "
	       "kept until it runs, then 2e3 collisions as the brute force\n", rate);
	gf_run_free(b); gf_run_free(c);
}

static void list_state(double rate, double e)
{
	gf_scene s;
	gf_scene_defaults(&s);
	s.count = 400; s.shear_rate = rate; s.restitution = e; s.area_fraction = 0.8;
	s.equilibrate = 20; s.measure = 200;
	gf_run *a = start(&s, 12345), *ref = start(&s, 12345), *b;
	char err[512];
	CHECK(gf_run_engine(a)->nlist);
	CHECKF(copy_run(&s, a, &b, err, sizeof(err), NULL, NULL) == 0, "%s", err);
	CHECK(gf_run_engine(b)->nlist && gf_run_digest(a) == gf_run_digest(b));
	for (int k = 0; k < 3; k++) {
		CHECK(gf_run_step(b, 30000, 2.0) == 0);
		CHECK(gf_run_step(ref, 30000, 2.0) == 0);
		CHECKF(gf_run_digest(b) == gf_run_digest(ref), "list mode: the restored run parts after %d x 30000", k + 1);
	}
	struct edit { const char *module, *name; size_t at; double v; } ed = { "disks", "list_centre", 6, 0.4 };
	gf_run *d = (gf_run *)0x1;
	CHECK(copy_run(&s, a, &d, err, sizeof(err), set_value, &ed) == -EINVAL);
	CHECKF(strstr(err, "from its list centre") != NULL, "%s", err);
	CHECK(d == (gf_run *)0x1);
	double_centres(&s, a, rate);
	if (rate > 0) {
		printf("list state rate=%g e=%g: restored bit for bit over 9e4 collisions (digest %016llx), "
		       "a far centre refused\n", rate, e, (unsigned long long)gf_run_digest(ref));
		gf_run_free(a); gf_run_free(b); gf_run_free(ref);
		return;
	}
	/* format 4: switch a copy of the run to cell mode and re-bases every
	 * 10 N (what a format-4 writer ran) */
	gf_engine *ea = gf_run_engine(a);
	ea->nlist = 0;
	ea->rebase_every = GF_REBASE_PER_DISK_V5 * (uint64_t)ea->n;
	cell_geometry(ea);
	CHECK(cells_alloc(ea) == 0);
	engine_resync(ea);
	gf_run *c;
	CHECK(copy_run(&s, a, &c, err, sizeof(err), NULL, NULL) == 0);   /* the reference, cell mode */
	gf_state *src, *dst;
	CHECK(gf_state_save(a, &src) == 0);
	CHECKF(gf_state_open_format(&s, 4, &dst, err, sizeof(err)) == 0, "%s", err);
	CHECK(gf_state_count(dst) + 3 == gf_state_count(src));   /* (format 5's two, format 6's one) */
	copy_by_name(src, dst);
	gf_run *v4;
	CHECKF(gf_state_load(dst, &v4, err, sizeof(err)) == 0, "format 4: %s", err);
	CHECK(!gf_run_engine(v4)->nlist && !gf_run_engine(c)->nlist);
	CHECK(gf_run_step(v4, 30000, 2.0) == 0 && gf_run_step(c, 30000, 2.0) == 0);
	CHECK(gf_run_digest(v4) == gf_run_digest(c));
	printf("list state: restored bit for bit over 9e4 collisions (digest %016llx), a far centre "
	       "refused, format 4 in cell mode\n", (unsigned long long)gf_run_digest(ref));
	gf_state_free(src);
	gf_state_free(dst);
	gf_run_free(a); gf_run_free(b); gf_run_free(c); gf_run_free(v4); gf_run_free(ref);
}

/* The re-base interval without shear (state format 6, engine/rebase_every):
 * a run re-based every 10 N (every engine up to format 5), saved in format
 * 5's table, loads with 10 N and goes on as the run does; a format-6 copy
 * keeps the interval it saved; 0 and more than GF_REBASE_MAX_PER_DISK N are
 * refused, naming the field.  In cell mode (nu = 0.5) and list mode (0.8). */
static void rebase_state(double nu)
{
	gf_scene s;
	gf_scene_defaults(&s);
	s.count = 400; s.shear_rate = 0.0; s.restitution = 1.0; s.area_fraction = nu;
	s.equilibrate = 20; s.measure = 200;
	const uint64_t old = GF_REBASE_PER_DISK_V5 * 400;
	gf_run *a = start(&s, 0), *fresh = start(&s, 0), *b, *v5;
	char err[512];
	CHECK(gf_run_engine(fresh)->rebase_every == GF_REBASE_PER_DISK * 400);
	gf_run_engine(a)->rebase_every = old;   /* as a format-5 engine ran from its start */
	CHECK(gf_run_step(a, 12345, 1.0) == 0);
	CHECK(gf_run_engine(a)->nlist == (nu >= NL_AUTO_NU));
	/* format 6: the interval saved is the one restored */
	CHECKF(copy_run(&s, a, &b, err, sizeof(err), NULL, NULL) == 0, "%s", err);
	CHECK(gf_run_engine(b)->rebase_every == old && gf_run_digest(a) == gf_run_digest(b));
	/* format 5: no field, 10 N */
	gf_state *src, *dst;
	CHECK(gf_state_save(a, &src) == 0);
	CHECKF(gf_state_open_format(&s, 5, &dst, err, sizeof(err)) == 0, "%s", err);
	CHECK(gf_state_count(dst) + 1 == gf_state_count(src) && !gf_state_find(dst, "engine", "rebase_every"));
	copy_by_name(src, dst);
	CHECKF(gf_state_load(dst, &v5, err, sizeof(err)) == 0, "format 5: %s", err);
	CHECK(gf_run_engine(v5)->rebase_every == old);
	for (int k = 0; k < 2; k++) {
		CHECK(gf_run_step(a, 30000, 2.0) == 0 && gf_run_step(b, 30000, 2.0) == 0);
		CHECK(gf_run_step(v5, 30000, 2.0) == 0 && gf_run_step(fresh, 30000, 2.0) == 0);
		CHECKF(gf_run_digest(b) == gf_run_digest(a) && gf_run_digest(v5) == gf_run_digest(a),
		       "nu = %g: a restored run (format 6, format 5) parts from the run after %d x 30000", nu, k + 1);
	}
	CHECK(gf_run_digest(fresh) != gf_run_digest(a));   /* the interval changes the round-off */
	static const double bad[] = { 0, GF_REBASE_MAX_PER_DISK * 400 + 1 };
	for (int k = 0; k < 2; k++) {
		struct edit ed = { "engine", "rebase_every", 0, bad[k] };
		gf_run *d = (gf_run *)0x1;
		CHECK(copy_run(&s, a, &d, err, sizeof(err), set_value, &ed) == -EINVAL && d == (gf_run *)0x1);
		CHECKF(strstr(err, "/granflow/state/engine/rebase_every is out of range") != NULL, "%s", err);
	}
	printf("rebase state nu=%g: format 6 keeps the saved interval, format 5 continues with 10 N "
	       "(digest %016llx), 0 and %g refused: %s\n", nu, (unsigned long long)gf_run_digest(a), bad[1], err);
	gf_state_free(src);
	gf_state_free(dst);
	gf_run_free(a); gf_run_free(b); gf_run_free(v5); gf_run_free(fresh);
}

/* A state written with 64-bit collision counters (before session 8), some
 * of 2^32 or more: disk i's ncoll raised by high[i] 2^32, and the ev_pcount
 * of each disk whose collision event names partner j by high[j] 2^32, so
 * that every equality the writer's validity test saw holds. */
struct wide { uint64_t high[3]; };
static gf_field *field_of(gf_state *st, const char *module, const char *name)
{
	for (size_t k = 0; k < gf_state_count(st); k++) {
		gf_field *f = gf_state_at(st, k);
		if (!strcmp(f->module, module) && !strcmp(f->name, name))
			return f;
	}
	CHECKF(0, "no field %s/%s", module, name);
	return NULL;
}
static void widen_counters(gf_state *st, void *ctx)
{
	const struct wide *w = ctx;
	gf_field *nc = field_of(st, "disks", "ncoll"), *pc = field_of(st, "disks", "ev_pcount");
	const gf_field *ty = field_of(st, "disks", "ev_type"), *pa = field_of(st, "disks", "ev_partner");
	uint64_t *ncoll = nc->data, *pcount = pc->data;
	const int32_t *type = ty->data, *partner = pa->data;
	for (uint64_t i = 0; i < nc->dims[0]; i++) {
		ncoll[i] += w->high[i % 3] << 32;
		if (type[i] == EV_COLL)
			pcount[i] += w->high[(uint64_t)partner[i] % 3] << 32;
	}
}

/* Such a state loads (the counters reduced mod 2^32) and goes on bit for bit
 * as the run it was copied from, the digest of what was loaded being the
 * file's (its counters as they are); a state saved from it holds the reduced
 * counters.  In cell mode (nu = 0.5, sheared) and list mode (0.8).  A
 * counter's file type is checked before (tests/snapshot: a signed or float
 * disks/ncoll is refused, naming the field). */
static void wide_counters(double nu)
{
	gf_scene s;
	gf_scene_defaults(&s);
	s.count = 400; s.area_fraction = nu; s.equilibrate = 20; s.measure = 200;
	gf_run *a = start(&s, 23456), *b;
	char err[512];
	gf_state *src, *dst, *again;
	uint64_t dig[2];
	int64_t raised = 0;
	for (int k = 0; k < 2; k++) {
		struct wide w = { { 1, k ? 7 : 2, k ? 0xffffffffull : 3 } };
		CHECK(gf_state_save(a, &src) == 0);
		CHECKF(gf_state_open(&s, &dst, err, sizeof(err)) == 0, "%s", err);
		copy_by_name(src, dst);
		widen_counters(dst, &w);
		const uint64_t *nc = field_of(dst, "disks", "ncoll")->data;
		raised = 0;
		for (uint64_t i = 0; i < field_of(dst, "disks", "ncoll")->dims[0]; i++)
			raised += nc[i] >> 32 != 0;
		CHECK(raised == 400);
		CHECKF(gf_state_load(dst, &b, err, sizeof(err)) == 0, "nu = %g, wide counters: %s", nu, err);
		dig[k] = gf_state_digest(dst);
		CHECKF(gf_run_digest(b) == gf_run_digest(a), "nu = %g: the reduced counters are not the run's", nu);
		CHECK(dig[k] != gf_run_digest(a));   /* the loaded state's digest hashes the file's */
		/* saved again: the reduced counters, whose digest is the run's */
		gf_state_free(src);
		CHECK(gf_state_save(b, &src) == 0);
		const uint64_t *nc2 = field_of(src, "disks", "ncoll")->data;
		for (uint64_t i = 0; i < 400; i++)
			CHECK(nc2[i] <= UINT32_MAX);
		CHECKF(gf_state_open(&s, &again, err, sizeof(err)) == 0, "%s", err);
		copy_by_name(src, again);
		gf_run *c;
		CHECKF(gf_state_load(again, &c, err, sizeof(err)) == 0, "%s", err);
		CHECK(gf_state_digest(again) == gf_run_digest(a));
		gf_state_free(again);
		gf_run_free(c);
		for (int q = 0; q < 2; q++)
			CHECK(gf_run_step(b, 20000, 2.0) == 0 && gf_run_step(a, 20000, 2.0) == 0);
		CHECKF(gf_run_digest(b) == gf_run_digest(a), "nu = %g: a state of wide counters parts from the "
		       "run within 40000 collisions", nu);
		gf_state_free(src);
		gf_state_free(dst);
		gf_run_free(b);
	}
	CHECK(dig[0] != dig[1]);
	printf("wide counters nu=%g: %lld disks of ncoll >= 2^32 reduced mod 2^32, continued bit for bit "
	       "(loaded digests %016llx, %016llx: the files'; run %016llx)\n", nu, (long long)raised,
	       (unsigned long long)dig[0], (unsigned long long)dig[1], (unsigned long long)gf_run_digest(a));
	gf_run_free(a);
}

int main(void)
{
	centre_at_cell_edge();
	continuation(1.0, 0.7, 0.5);
	continuation(0.0, 0.9, 0.3);   /* unsheared: compensated time base */
	continuation(1.0, 0.8, 0.75);  /* lattice start, melted (neighbour lists under shear) */
	calendar_rebuilt();
	blocks_bounds();
	until_time_slicing();
	kept_crossings();
	rebase_state(0.5);
	rebase_state(0.8);
	wide_counters(0.5);
	wide_counters(0.8);
	list_state(0.0, 1.0);
	list_state(1.0, 0.7);          /* neighbour lists under shear */
	continuation(0.0, 1.0, 0.8);   /* neighbour lists */
	continuation(1.0, 0.7, 0.8);   /* neighbour lists under shear */
	return 0;
}
