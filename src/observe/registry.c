/* registry.c - the table of observables: one row each, in the order they run.
 *
 * The row is all the run knows of an observable (observe.h); its name is
 * the one the scene's observables list, /observables and the protocol use.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "observe.h"

extern const obs_def obs_temperature, obs_stress, obs_shear_rate, obs_angles, obs_local_flow,
	obs_pair_distribution, obs_crystal;

const obs_def *const obs_table[OBS_NDEFS] = {
	[OBS_TEMPERATURE] = &obs_temperature,
	[OBS_STRESS]      = &obs_stress,
	[OBS_SHEAR_RATE]  = &obs_shear_rate,
	[OBS_ANGLES]      = &obs_angles,
	[OBS_LOCAL_FLOW]  = &obs_local_flow,
	/* after the others: their main-block variables come after local_flow's */
	[OBS_PAIR_DISTRIBUTION] = &obs_pair_distribution,
	[OBS_CRYSTAL]     = &obs_crystal,
};

int obs_of_avg(int avg)
{
	for (int k = 0; k < OBS_NDEFS; k++)
		for (const int *a = obs_table[k]->avgs; a && *a >= 0; a++)
			if (*a == avg)
				return k;
	return -1;
}

const char *gf_obs_name(unsigned bit)
{
	for (int k = 0; k < OBS_NDEFS; k++)
		if (obs_table[k]->bit == bit)
			return obs_table[k]->name;
	return NULL;
}

unsigned gf_obs_lookup(const char *name)
{
	for (unsigned i = 0; i < GF_OBS_COUNT; i++) {
		const char *n = gf_obs_name(1u << i);
		if (n && strcmp(n, name) == 0)
			return 1u << i;
	}
	return 0;
}

/* Measured (docs/scene.md): a tick that reads the state costs 13-20 ns per
 * disk (gf_engine_state's copy, the binning, cos and sin of k y), a
 * collision 0.5-2 us with the default observables, so one tick is the work
 * of N/100 to N/30 collisions; N/40 errs towards warning.  Since session 7
 * (docs/benchmarks-engine.md section 4) the shear_rate tick is ~65
 * instructions a disk against ~2600 a collision at N = 1024: N/40 still. */
double gf_scene_series_overhead(const gf_scene *s, char *msg, size_t len)
{
	const char *who = NULL;
	for (int k = 0; k < OBS_NDEFS && !who; k++)
		if ((s->observables & obs_table[k]->on) && obs_table[k]->tick && obs_table[k]->needs_state)
			who = obs_table[k]->name;
	double f = who && s->series_every > 0
			   ? (double)s->count / GF_SERIES_DISKS_PER_COLLISION / (double)s->series_every
			   : 0.0;
	if (msg && len)
		msg[0] = 0;
	if (msg && len && f > 1.0) {
		/* rounded up: the value named keeps it at most a tenth for any N */
		long long keep = (long long)ceil(10.0 * (double)s->count / GF_SERIES_DISKS_PER_COLLISION);
		snprintf(msg, len, "sampling.series_every = %lld at N = %lld: every series point passes "
			 "over all disks (%s), about the work of N/%d collisions, so the sampling "
			 "would take ~%.3g times the collisions' CPU time; sampling.series_every >= "
			 "%lld keeps it under a tenth", (long long)s->series_every, (long long)s->count,
			 who, GF_SERIES_DISKS_PER_COLLISION, f, keep);
	}
	return f;
}
