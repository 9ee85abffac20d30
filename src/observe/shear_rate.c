/* shear_rate.c - the measured shear rate gamma_cal and the box's longest shear mode.
 *
 * At every series tick: the slope of the mean streamwise velocity over
 * profile_bins slabs across y (gamma_cal(t), and its average over the
 * measured ticks), and, under shear, the cos and sin amplitudes of the
 * k = 2 pi / L mode of the peculiar u_x(y), whose slow decay the error
 * analysis needs (docs/errors.md).  Both from the synchronous state.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "observe.h"

typedef struct shear_rate {
	double block_g[2];    /* gamma_cal samples in the current block: count, sum */
	double block_m[4];    /* shear-mode samples in the block (V_NM..V_ME) */
	double *bin_v, *bin_n, *bin_y;
} shear_rate;

static int shear_rate_init(void *self, const obs_run *c, int var0, char *err, size_t errlen)
{
	(void)var0;
	shear_rate *o = self;
	size_t nb = (size_t)c->scene->profile_bins;
	o->bin_v = malloc(sizeof(double) * nb);
	o->bin_n = malloc(sizeof(double) * nb);
	o->bin_y = malloc(sizeof(double) * nb);
	if (!o->bin_v || !o->bin_n || !o->bin_y) {
		snprintf(err, errlen, "out of memory for %zu profile bins", nb);
		return -ENOMEM;
	}
	return 0;
}

static void shear_rate_done(void *self)
{
	shear_rate *o = self;
	free(o->bin_v);
	free(o->bin_n);
	free(o->bin_y);
}

/* Slope of the mean streamwise velocity over profile_bins bins across y. */
static double gamma_cal(shear_rate *o, const obs_run *c)
{
	int nb = c->scene->profile_bins;
	memset(o->bin_v, 0, sizeof(*o->bin_v) * (size_t)nb);
	memset(o->bin_n, 0, sizeof(*o->bin_n) * (size_t)nb);
	memset(o->bin_y, 0, sizeof(*o->bin_y) * (size_t)nb);
	for (int i = 0; i < c->n; i++) {
		int b = (int)((c->xy[2 * i + 1] + 0.5) * nb);
		if (b < 0) b = 0;
		if (b >= nb) b = nb - 1;
		o->bin_v[b] += c->v[2 * i];
		o->bin_y[b] += c->xy[2 * i + 1];
		o->bin_n[b] += 1.0;
	}
	double sw = 0, sy = 0, su = 0, syy = 0, syu = 0;
	for (int b = 0; b < nb; b++) {
		if (o->bin_n[b] == 0)
			continue;
		/* the bin's mean position, not its centre: no bias from uneven filling */
		double y = o->bin_y[b] / o->bin_n[b], u = o->bin_v[b] / o->bin_n[b];
		sw += 1; sy += y; su += u; syy += y * y; syu += y * u;
	}
	double den = sw * syy - sy * sy;
	if (sw < 2 || den <= 0)
		return NAN;
	return (sw * syu - sy * su) / den / c->gs;
}

/* Amplitudes of the k = 2 pi / L mode of the peculiar streamwise velocity
 * u_x = v_x - gamma y, in units of gamma L, added to the block's sums. */
static void mode_sample(shear_rate *o, const obs_run *c)
{
	double cs = 0, sn = 0, k = 2.0 * M_PI;
	for (int i = 0; i < c->n; i++) {
		double y = c->xy[2 * i + 1], u = c->v[2 * i] - c->gs * y;
		cs += u * cos(k * y);
		sn += u * sin(k * y);
	}
	cs *= 2.0 / (c->n * c->gs);
	sn *= 2.0 / (c->n * c->gs);
	o->block_m[0] += 1;
	o->block_m[1] += cs;
	o->block_m[2] += sn;
	o->block_m[3] += cs * cs + sn * sn;
}

static void shear_rate_tick(void *self, const obs_run *c)
{
	shear_rate *o = self;
	double g = gamma_cal(o, c);
	obs_series_push(&c->series[GF_SERIES_GAMMA_CAL], gf_engine_collisions(c->eng),
			gf_engine_time(c->eng) * c->gs, g);
	if (c->measuring && isfinite(g)) {
		o->block_g[0] += 1;
		o->block_g[1] += g;
	}
	if (c->measuring && c->scene->shear_rate > 0)
		mode_sample(o, c);
}

static void shear_rate_start(void *self, const obs_run *c)
{
	(void)c;
	shear_rate *o = self;
	memset(o->block_g, 0, sizeof(o->block_g));
	memset(o->block_m, 0, sizeof(o->block_m));
}

static void shear_rate_block(void *self, const obs_run *c, double *x)
{
	shear_rate *o = self;
	x[V_NG] = o->block_g[0];
	x[V_G] = o->block_g[1];
	for (int q = 0; q < 4; q++)
		x[V_NM + q] = o->block_m[q];
	shear_rate_start(o, c);
}

static void shear_rate_state(void *self, gf_state *st, int active)
{
	(void)active;
	shear_rate *o = self;
	STATE_ARRAY(st, "run", "block_g", GF_FT_F64, o->block_g, 2, "", "gamma_cal samples in the block: count, sum");
	STATE_ARRAY(st, "run", "block_m", GF_FT_F64, o->block_m, 4, "",
		    "shear-mode samples in the block: count, cos and sin amplitude sums, energy sum");
}

/* The run's digest had these at its head (format 3): run.c hashes them there. */
static uint64_t shear_rate_digest(const void *self, uint64_t h)
{
	const shear_rate *o = self;
	h = fnv1a(h, o->block_g, sizeof(o->block_g));
	return fnv1a(h, o->block_m, sizeof(o->block_m));
}

static double shear_rate_value(const void *self, const obs_run *c, int avg, const double *s)
{
	(void)self;
	(void)c;
	(void)avg;
	return s[V_G] / s[V_NG];
}

static const int shear_rate_avgs[] = { GF_AVG_GAMMA_CAL, -1 };

const obs_def obs_shear_rate = {
	.name = "shear_rate", .bit = GF_OBS_SHEAR_RATE, .on = GF_OBS_SHEAR_RATE,
	.size = sizeof(shear_rate),
	.init = shear_rate_init, .done = shear_rate_done,
	.needs_state = 1, .tick = shear_rate_tick, .start = shear_rate_start,
	.block = shear_rate_block, .state = shear_rate_state, .digest = shear_rate_digest,
	.avgs = shear_rate_avgs, .value = shear_rate_value,
};
