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
	double *cosk, *sink;  /* n: cos and sin of k y per disk (one tick) */
} shear_rate;

static int shear_rate_init(void *self, const obs_run *c, int var0, char *err, size_t errlen)
{
	(void)var0;
	shear_rate *o = self;
	size_t nb = (size_t)c->scene->profile_bins;
	o->bin_v = malloc(sizeof(double) * nb);
	o->bin_n = malloc(sizeof(double) * nb);
	o->bin_y = malloc(sizeof(double) * nb);
	o->cosk = malloc(sizeof(double) * (size_t)c->n);
	o->sink = malloc(sizeof(double) * (size_t)c->n);
	if (!o->bin_v || !o->bin_n || !o->bin_y || !o->cosk || !o->sink) {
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
	free(o->cosk);
	free(o->sink);
}

static inline int bin_of(double y, int nb)
{
	int b = (int)((y + 0.5) * nb);
	if (b < 0) b = 0;
	if (b >= nb) b = nb - 1;
	return b;
}

/* The slope of the mean streamwise velocity over profile_bins bins across
 * y (NAN if fewer than two bins hold disks); with `mode`, also the
 * amplitudes of the k = 2 pi / L mode of the peculiar streamwise velocity
 * u_x = v_x - gamma y in units of gamma L, added to the block's sums.  One
 * pass over the disks for both: each sum is added to in disk order, as by
 * two passes. */
static double gamma_cal(shear_rate *o, const obs_run *c, int mode)
{
	int nb = c->scene->profile_bins;
	memset(o->bin_v, 0, sizeof(*o->bin_v) * (size_t)nb);
	memset(o->bin_n, 0, sizeof(*o->bin_n) * (size_t)nb);
	memset(o->bin_y, 0, sizeof(*o->bin_y) * (size_t)nb);
	if (mode) {
		double cs = 0, sn = 0, k = 2.0 * M_PI, gs = c->gs;
		/* the trigonometry first: a loop without calls keeps the sums in registers */
		for (int i = 0; i < c->n; i++) {
			double a = k * c->xy[2 * i + 1];
			o->cosk[i] = cos(a);
			o->sink[i] = sin(a);
		}
		for (int i = 0; i < c->n; i++) {
			double y = c->xy[2 * i + 1], vx = c->v[2 * i];
			int b = bin_of(y, nb);
			o->bin_v[b] += vx;
			o->bin_y[b] += y;
			o->bin_n[b] += 1.0;
			double u = vx - gs * y;
			cs += u * o->cosk[i];
			sn += u * o->sink[i];
		}
		cs *= 2.0 / (c->n * c->gs);
		sn *= 2.0 / (c->n * c->gs);
		o->block_m[0] += 1;
		o->block_m[1] += cs;
		o->block_m[2] += sn;
		o->block_m[3] += cs * cs + sn * sn;
	} else {
		for (int i = 0; i < c->n; i++) {
			double y = c->xy[2 * i + 1];
			int b = bin_of(y, nb);
			o->bin_v[b] += c->v[2 * i];
			o->bin_y[b] += y;
			o->bin_n[b] += 1.0;
		}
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

static void shear_rate_tick(void *self, const obs_run *c)
{
	shear_rate *o = self;
	double g = gamma_cal(o, c, c->measuring && c->scene->shear_rate > 0);
	obs_series_push(&c->series[GF_SERIES_GAMMA_CAL], gf_engine_collisions(c->eng),
			gf_engine_time(c->eng) * c->gs, g);
	if (c->measuring && isfinite(g)) {
		o->block_g[0] += 1;
		o->block_g[1] += g;
	}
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
