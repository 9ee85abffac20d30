/* common.h - helpers for the physics tests: run a scene through gf_run. */
#ifndef GF_TEST_PHYSICS_COMMON_H
#define GF_TEST_PHYSICS_COMMON_H
#include <math.h>
#include "../check.h"
#include "granflow/granflow.h"

/* Run scene s to the end; fill the report. */
static inline void run_scene(const gf_scene *s, gf_report *rep)
{
	gf_run *r = NULL;
	char err[512];
	int rc = gf_run_new(s, &r, err, sizeof(err));
	CHECKF(rc == 0, "gf_run_new: %s", err);
	while (gf_run_phase(r) <= GF_PHASE_MEASURING) {
		rc = gf_run_step(r, 1000000, 0.0);
		CHECKF(rc == 0, "run failed: %s", gf_engine_error(gf_run_engine(r)));
	}
	gf_run_report(r, rep);
	gf_run_free(r);
}

static inline void print_avg(const char *tag, const gf_report *rep, int k)
{
	printf("%s %-10s %.6f +- %.6f (%d blocks)\n", tag, gf_avg_name(k), rep->avg[k].mean,
	       rep->avg[k].err, rep->avg[k].blocks);
}
#endif
