/* angles_new.h - the tests' collision-angle helpers (test-observe,
 * test-angles-nb): the observable of nb bins, set up as a run sets it up
 * (obs_angles.done frees it), and the bin atan2 gives.  Include after
 * check.h and observe.h. */
#ifndef GF_TEST_ANGLES_NEW_H
#define GF_TEST_ANGLES_NEW_H
#include <math.h>
#include <stdlib.h>

static void *angles_new(int nb)
{
	gf_scene s;
	gf_scene_defaults(&s);
	s.angle_bins = nb;
	obs_run c = { .scene = &s, .n = 2 };
	char err[256];
	void *self = calloc(1, obs_angles.size);
	CHECKF(self && obs_angles.init(self, &c, 0, err, sizeof err) == 0, "%s", err);
	return self;
}

/* The bin the collision-angle observable took with atan2 before the fast path. */
static int bin_atan2(double kx, double ky, int nb)
{
	double th = atan2(ky, kx);
	if (th < 0.0) th += M_PI;
	if (th >= M_PI) th -= M_PI;
	int b = (int)(th / M_PI * nb);
	return b >= nb ? nb - 1 : b;
}
#endif
