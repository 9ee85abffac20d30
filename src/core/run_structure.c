/* run_structure.c - the structure samples: g(r), psi6, profiles and the crystal status.
 *
 * Every STRUCT_PER_DISK collisions per disk, from the synchronous state:
 * the crystal status and its series (crystal), and while measuring the
 * y profiles and the block sums of psi6 and the crystalline fraction
 * (crystal) and the g(r) histogram (pair_distribution).  Not yet modules of
 * src/observe/: they share the structure workspace and the sample tick.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "run_impl.h"

const char *gf_crystal_state_name(int state)
{
	switch (state) {
	case GF_CRYSTAL_FLUID: return "fluid";
	case GF_CRYSTAL_ORDERING: return "ordering";
	case GF_CRYSTAL_CRYSTAL: return "crystal";
	default: return "unknown";
	}
}

/* The onset of the current crystal episode (gf_crystal_report) after a
 * sample at time t; `had` is 0 before the first sample. */
static void crystal_onset(gf_crystal_report *c, int had, double t, int crystal)
{
	if (!had)
		c->onset = c->last_crystal = NAN;
	if (crystal) {
		if (!(t - c->last_crystal <= GF_CRYSTAL_GAP)) /* none open (NAN too) */
			c->onset = t;
		c->last_crystal = t;
	} else if (!(t - c->last_crystal <= GF_CRYSTAL_GAP)) {
		c->onset = NAN;
	}
}

/* g(r) and the crystal status from the synchronous state. */
void run_structure_sample(gf_run *r)
{
	gf_engine *e = r->eng;
	double off = gf_engine_le_offset(e), t = gf_engine_time(e) * r->gs;
	uint64_t c = gf_engine_collisions(e);
	int measuring = r->phase == GF_PHASE_MEASURING;
	gf_engine_state(e, r->xy, r->v);
	if (wants(r, GF_OBS_CRYSTAL) &&
	    gf_crystal_profiles(r->ws, r->xy, r->v, r->n, r->sigma, off, r->scene.shear_rate, r->prof) == 0) {
		gf_crystal cs;
		if (gf_crystal_status(r->ws, r->prof, &cs) == 0) {
			if (!r->have_crys || (int)cs.state != r->crys.state)
				r->crys.since = t;
			crystal_onset(&r->crys, r->have_crys, t, cs.state == GF_CRYSTAL_CRYSTAL);
			r->crys.orientation = cs.orientation;
			r->crys.band_area_fraction = cs.area_fraction;
			r->crys.plug_velocity = cs.plug_velocity;
			r->crys.state = (int)cs.state;
			r->crys.fraction = cs.fraction;
			r->crys.psi6 = cs.psi6_global;
			r->crys.centre = cs.centre;
			r->crys.width = cs.width;
			r->crys.time = t;
			r->have_crys = 1;
			obs_series_push(&r->series[GF_SERIES_CRYSTAL_STATE], c, t, (double)cs.state);
			obs_series_push(&r->series[GF_SERIES_CRYSTAL_FRACTION], c, t, cs.fraction);
			obs_series_push(&r->series[GF_SERIES_BAND_CENTRE], c, t, cs.centre);
			obs_series_push(&r->series[GF_SERIES_BAND_WIDTH], c, t, cs.width);
			obs_series_push(&r->series[GF_SERIES_PSI6], c, t, cs.psi6_global);
		}
		if (measuring) {
			int nb = r->scene.profile_bins;
			const gf_profiles *p = r->prof;
			const double *col[5] = { p->density, p->u, p->shear, p->T, p->cryst };
			for (int q = 0; q < 5; q++)
				for (int b = 0; b < nb; b++)
					r->prof_sum[q * nb + b] += isfinite(col[q][b]) ? col[q][b] : 0.0;
			r->prof_n += 1;
			r->block_s[0] += 1;
			r->block_s[1] += p->psi6_global;
			r->block_s[2] += p->cryst_global;
		}
	}
	if (wants(r, GF_OBS_PAIR_DISTRIBUTION) && measuring) {
		int nb = r->scene.gr_bins;
		memset(r->gr_tmp, 0, sizeof(*r->gr_tmp) * (size_t)nb);
		if (gf_gr_accumulate(r->ws, r->xy, r->n, r->sigma, off, r->scene.gr_rmax, nb, r->gr_tmp) == 0) {
			for (int b = 0; b < nb; b++)
				r->gr_pending[b] += (double)r->gr_tmp[b];
			r->gr_pending[nb] += 1;
		}
	}
}

int gf_run_crystal(const gf_run *r, gf_crystal_report *ret)
{
	if (!r->have_crys)
		return -ENODATA;
	*ret = r->crys;
	return 0;
}

int gf_run_profiles(const gf_run *r, double *y, double *density, double *u, double *shear,
		    double *T, double *cryst)
{
	if (!r->prof_sum || r->prof_n == 0)
		return -ENODATA;
	int nb = r->scene.profile_bins;
	double *out[5] = { density, u, shear, T, cryst };
	for (int b = 0; b < nb; b++) {
		if (y)
			y[b] = -0.5 + (b + 0.5) / nb;
		for (int q = 0; q < 5; q++)
			if (out[q])
				out[q][b] = r->prof_sum[q * nb + b] / r->prof_n;
	}
	return 0;
}
