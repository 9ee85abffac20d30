/* test-state-big.c - a state saved and loaded above PREFETCH_N disks (the
 * prefetch pipeline on, the calendar's near run kept PREFETCH_AHEAD long:
 * engine.c, engine_new.c) goes on bit for bit as the run it was copied
 * from: in cell mode under shear (epoch ends: a calendar rebuild at each)
 * and in list mode without it (compact lists, re-bases every 25000
 * collisions: a storage re-sort by cell at each); the loaded engine
 * keeps the pipeline and the longer run.  Saved twice (the second time
 * from the loaded copy).  (A review test: session 9's large-N changes.) */
#include <math.h>
#include <string.h>
#include "../check.h"
#include "granflow/granflow.h"
#include "granflow/state.h"
#include "engine_impl.h"

#include "state_copy.h"

static gf_run *copy_of(const gf_scene *s, const gf_run *r)
{
	gf_run *ret;
	char err[512];
	CHECKF(copy_run(s, r, &ret, err, sizeof err, NULL, NULL) == 0, "%s", err);
	return ret;
}

static void big_state(double nu, double rate, double e)
{
	gf_scene s;
	gf_scene_defaults(&s);
	s.count = 100003; s.area_fraction = nu; s.shear_rate = rate; s.restitution = e;
	s.equilibrate = 1; s.measure = 2;
	char err[512];
	gf_run *a, *ref;
	CHECKF(gf_run_new(&s, &a, err, sizeof err) == 0, "%s", err);
	CHECKF(gf_run_new(&s, &ref, err, sizeof err) == 0, "%s", err);
	/* re-bases within the test, in both (engine/rebase_every: saved with the state) */
	gf_run_engine(a)->rebase_every = gf_run_engine(ref)->rebase_every = 25000;
	CHECK(gf_run_digest(a) == gf_run_digest(ref));
	for (int stage = 0; stage < 2; stage++) {
		CHECK(gf_run_step(a, 30000, 0.0) == 0);
		CHECK(gf_run_step(ref, 30000, 0.0) == 0);
		gf_run *b = copy_of(&s, a);
		const gf_engine *g = gf_run_engine(b);
		CHECK(g->prefetch && g->cal.ahead > 1);
		CHECKF(gf_run_digest(b) == gf_run_digest(a), "nu %g rate %g: the loaded state's digest", nu, rate);
		gf_run_free(a);
		a = b;
		for (int q = 0; q < 2; q++) {
			CHECK(gf_run_step(a, 30000, 0.0) == 0);
			CHECK(gf_run_step(ref, 30000, 0.0) == 0);
			CHECKF(gf_run_digest(a) == gf_run_digest(ref), "nu %g rate %g, stage %d: the loaded run "
			       "parts from the run within %d x 30000 collisions", nu, rate, stage, q + 1);
			CHECK(calendar_check(&gf_run_engine(a)->cal) == 0);
		}
	}
	const gf_engine *g = gf_run_engine(a);
	printf("state N=%d nu=%.2f rate=%g %s: saved, loaded and continued bit for bit, twice "
	       "(%llu collisions, epoch %lld, re-base every %llu collisions, base %g)\n", (int)s.count, nu,
	       rate, g->nlist ? "lists" : "cells", (unsigned long long)gf_engine_collisions(g),
	       (long long)g->epoch, (unsigned long long)g->rebase_every, g->base);
	gf_run_free(a);
	gf_run_free(ref);
}

int main(void)
{
	big_state(0.5, 1.0, 0.7);   /* cells under shear */
	big_state(0.8, 0.0, 1.0);   /* compact lists */
	return 0;
}
