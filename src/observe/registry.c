/* registry.c - the table of observables: one row each, in the order they run.
 *
 * The row is all the run knows of an observable (observe.h); its name is
 * the one the scene's observables list, /observables and the protocol use.
 */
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
