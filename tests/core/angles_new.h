/* angles_new.h - the tests' collision-angle observable of nb bins, set up
 * as a run sets it up (test-observe, test-angles-nb); obs_angles.done
 * frees it.  Include after check.h and observe.h. */
#ifndef GF_TEST_ANGLES_NEW_H
#define GF_TEST_ANGLES_NEW_H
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
#endif
