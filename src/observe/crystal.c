/* crystal.c - the crystal detector: status, series, profiles, psi6 and the crystalline fraction.
 *
 * At every structure tick (the synchronous state, every STRUCT_PER_DISK
 * collisions per disk, equilibration included): the y profiles and the
 * crystal status of gf_crystal_status (fluid, ordering, crystal, with the
 * band), pushed to the crystal series; while measuring, the profiles summed
 * over the samples and the block sums of psi6 and the crystalline fraction
 * (format 3's main-block slots V_NS, V_PSI, V_CRY).  The onset of a crystal
 * episode decides run.stop_after_crystal (the run asks obs_crystal_report).
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "observe.h"
#include "granflow/structure.h"

typedef struct crystal {
	gf_structure_workspace *ws;
	gf_profiles *prof;
	double *prof_sum;          /* 5 x profile_bins sums over measured samples */
	double prof_n;
	double block_s[3];         /* structure samples in the block: count, psi6, crystalline */
	gf_crystal_report crys;
	int have;
} crystal;

const char *gf_crystal_state_name(int state)
{
	switch (state) {
	case GF_CRYSTAL_FLUID: return "fluid";
	case GF_CRYSTAL_ORDERING: return "ordering";
	case GF_CRYSTAL_CRYSTAL: return "crystal";
	default: return "unknown";
	}
}

static int crystal_init(void *self, const obs_run *c, int var0, char *err, size_t errlen)
{
	(void)var0;
	crystal *o = self;
	int nb = c->scene->profile_bins;
	o->ws = gf_structure_workspace_new(c->n);
	o->prof = gf_profiles_new(nb, c->n);
	o->prof_sum = calloc(5 * (size_t)nb, sizeof(double));
	if (!o->ws || !o->prof || !o->prof_sum) {
		snprintf(err, errlen, "out of memory for the crystal detector of %d disks", c->n);
		return -ENOMEM;
	}
	return 0;
}

static void crystal_done(void *self)
{
	crystal *o = self;
	gf_structure_workspace_free(o->ws);
	gf_profiles_free(o->prof);
	free(o->prof_sum);
}

/* The onset of the current crystal episode (gf_crystal_report) after a
 * sample at time t; `had` is 0 before the first sample. */
static void crystal_onset(gf_crystal_report *c, int had, double t, int crys)
{
	if (!had)
		c->onset = c->last_crystal = NAN;
	if (crys) {
		if (!(t - c->last_crystal <= GF_CRYSTAL_GAP)) /* none open (NAN too) */
			c->onset = t;
		c->last_crystal = t;
	} else if (!(t - c->last_crystal <= GF_CRYSTAL_GAP)) {
		c->onset = NAN;
	}
}

/* The status of one sample into the report and the crystal series. */
static void crystal_status(crystal *o, const obs_run *c, const gf_crystal *cs)
{
	double t = gf_engine_time(c->eng) * c->gs;
	uint64_t n = gf_engine_collisions(c->eng);
	if (!o->have || (int)cs->state != o->crys.state)
		o->crys.since = t;
	crystal_onset(&o->crys, o->have, t, cs->state == GF_CRYSTAL_CRYSTAL);
	o->crys.orientation = cs->orientation;
	o->crys.band_area_fraction = cs->area_fraction;
	o->crys.plug_velocity = cs->plug_velocity;
	o->crys.state = (int)cs->state;
	o->crys.fraction = cs->fraction;
	o->crys.psi6 = cs->psi6_global;
	o->crys.centre = cs->centre;
	o->crys.width = cs->width;
	o->crys.time = t;
	o->have = 1;
	obs_series_push(&c->series[GF_SERIES_CRYSTAL_STATE], n, t, (double)cs->state);
	obs_series_push(&c->series[GF_SERIES_CRYSTAL_FRACTION], n, t, cs->fraction);
	obs_series_push(&c->series[GF_SERIES_BAND_CENTRE], n, t, cs->centre);
	obs_series_push(&c->series[GF_SERIES_BAND_WIDTH], n, t, cs->width);
	obs_series_push(&c->series[GF_SERIES_PSI6], n, t, cs->psi6_global);
}

static void crystal_structure(void *self, const obs_run *c)
{
	crystal *o = self;
	if (gf_crystal_profiles(o->ws, c->xy, c->v, c->n, c->sigma, gf_engine_le_offset(c->eng),
				c->scene->shear_rate, o->prof) != 0)
		return;
	gf_crystal cs;
	if (gf_crystal_status(o->ws, o->prof, &cs) == 0)
		crystal_status(o, c, &cs);
	if (!c->measuring)
		return;
	int nb = c->scene->profile_bins;
	const gf_profiles *p = o->prof;
	const double *col[5] = { p->density, p->u, p->shear, p->T, p->cryst };
	for (int q = 0; q < 5; q++)
		for (int b = 0; b < nb; b++)
			o->prof_sum[q * nb + b] += isfinite(col[q][b]) ? col[q][b] : 0.0;
	o->prof_n += 1;
	o->block_s[0] += 1;
	o->block_s[1] += p->psi6_global;
	o->block_s[2] += p->cryst_global;
}

static void crystal_block(void *self, const obs_run *c, double *x)
{
	(void)c;
	crystal *o = self;
	x[V_NS] = o->block_s[0];
	x[V_PSI] = o->block_s[1];
	x[V_CRY] = o->block_s[2];
	o->block_s[0] = o->block_s[1] = o->block_s[2] = 0;
}

/* A field added to gf_crystal_report must be added to the table below
 * before this compiles again. */
_Static_assert(sizeof(gf_crystal_report) == 8 + 11 * 8, "gf_crystal_report changed: update crystal_state");

static void crystal_state(void *self, gf_state *st, int active)
{
	crystal *o = self;
	/* format 3's names, and its rows of every scene (all but prof_sum) */
	const char *R = "run", *C = "crystal";
	gf_crystal_report *c = &o->crys;
	STATE_ARRAY(st, R, "block_s", GF_FT_F64, o->block_s, 3, "", "structure samples in the block: count, psi6, crystalline");
	STATE_SCALAR(st, R, "prof_n", GF_FT_F64, &o->prof_n, "", "profile samples summed");
	if (active)
		state_add(st, R, "prof_sum", GF_FT_F64, 2, 5, (uint64_t)(o->prof ? o->prof->bins : 0), o->prof_sum, 0, "",
			  "sums over samples of density, u, du/dy, T, crystalline fraction per y bin");
	field_range(STATE_SCALAR(st, C, "have", GF_FT_I32, &o->have, "", "1 once a status was sampled"), 0, 1);
	field_range(STATE_SCALAR(st, C, "state", GF_FT_I32, &c->state, "", "0 fluid, 1 ordering, 2 crystal"), 0, 2);
	STATE_SCALAR(st, C, "fraction", GF_FT_F64, &c->fraction, "", "crystalline disks / N");
	STATE_SCALAR(st, C, "psi6", GF_FT_F64, &c->psi6, "", "global |<psi6>|");
	field_nan(STATE_SCALAR(st, C, "centre", GF_FT_F64, &c->centre, "L", "band centre (NaN unless crystal)"));
	field_nan(STATE_SCALAR(st, C, "width", GF_FT_F64, &c->width, "L", "band width"));
	STATE_SCALAR(st, C, "since", GF_FT_F64, &c->since, "1/gamma", "time the current status began");
	STATE_SCALAR(st, C, "time", GF_FT_F64, &c->time, "1/gamma", "time of the sample");
	field_nan(STATE_SCALAR(st, C, "orientation", GF_FT_F64, &c->orientation, "deg",
		     "band lattice bond against the flow (NaN unless crystal)"));
	field_nan(STATE_SCALAR(st, C, "band_area_fraction", GF_FT_F64, &c->band_area_fraction, "",
		     "area fraction inside the band (NaN unless crystal)"));
	field_nan(STATE_SCALAR(st, C, "plug_velocity", GF_FT_F64, &c->plug_velocity, "gamma L",
		     "mean vx of the band's disks (NaN unless crystal)"));
	field_nan(STATE_SCALAR(st, C, "onset", GF_FT_F64, &c->onset, "1/gamma",
		     "first crystal sample of the current episode (NaN if none open)"));
	field_nan(STATE_SCALAR(st, C, "last_crystal", GF_FT_F64, &c->last_crystal, "1/gamma",
		     "time of the latest crystal sample (NaN if none)"));
}

static double crystal_value(const void *self, const obs_run *c, int avg, const double *s)
{
	(void)self;
	(void)c;
	return avg == GF_AVG_PSI6 ? s[V_PSI] / s[V_NS] : s[V_CRY] / s[V_NS];
}

const gf_crystal_report *obs_crystal_report(const void *self)
{
	const crystal *o = self;
	return o->have ? &o->crys : NULL;
}

const double *obs_crystal_profiles(const void *self, int *ret_bins, double *ret_n)
{
	const crystal *o = self;
	if (ret_bins)
		*ret_bins = o->prof ? o->prof->bins : 0;
	if (ret_n)
		*ret_n = o->prof_n;
	return o->prof_sum;
}

static const int crystal_avgs[] = { GF_AVG_CRYSTALLINE, GF_AVG_PSI6, -1 };

const obs_def obs_crystal = {
	.name = "crystal", .bit = GF_OBS_CRYSTAL, .on = GF_OBS_CRYSTAL,
	.size = sizeof(crystal),
	.init = crystal_init, .done = crystal_done, .structure = crystal_structure,
	.block = crystal_block, .state = crystal_state, .avgs = crystal_avgs, .value = crystal_value,
};
