/* bruteforce.h - a run's next collisions against the brute force (tests). */
#ifndef GF_TEST_BRUTEFORCE_H
#define GF_TEST_BRUTEFORCE_H
#include <math.h>
#include "check.h"
#include "granflow/granflow.h"

/* One collision of g: the pair and time the brute force over every pair
 * predicts for it (O(N^2)), then the pair (ordered, *ei < *ej) and time
 * the engine made. */
static inline void bruteforce_step(gf_engine *g, int64_t *bi, int64_t *bj, double *tb,
				   int64_t *ei, int64_t *ej, double *te)
{
	*tb = gf_engine_bruteforce_next(g, bi, bj);
	CHECK(gf_engine_advance(g, 1, INFINITY) == 0);
	*te = gf_engine_last_collision(g, ei, ej);
	if (*ei > *ej) { int64_t t = *ei; *ei = *ej; *ej = t; }
}

/* Advance g by steps collisions; returns how many were not the pair and
 * time (within 1e-10, relative) that the brute force predicted (keep steps
 * small). */
static inline int bruteforce_mismatches(gf_engine *g, int steps)
{
	int mism = 0;
	for (int k = 0; k < steps; k++) {
		int64_t bi, bj, ei, ej;
		double tb, te;
		bruteforce_step(g, &bi, &bj, &tb, &ei, &ej, &te);
		mism += !(bi == ei && bj == ej && fabs(tb - te) <= 1e-10 * (1.0 + fabs(tb)));
	}
	return mism;
}
#endif
