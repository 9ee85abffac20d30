/* run_series.c - the run's sampled series: points in memory, the caller's store, their state.
 *
 * A series holds the points since the run began, or, once the caller says
 * it has stored them (gf_run_series_stored), only the last GF_SERIES_TAIL
 * of those and the unstored ones; its running FNV-1a hash stands for every
 * point in the digest.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "run_impl.h"

/* ------------------------------------------------------------ series */

int series_init(gf_series *s, int64_t every)
{
	memset(s, 0, sizeof(*s));
	s->cap = 1024;
	s->every = every;
	s->hash = FNV_INIT;
	s->step = malloc(sizeof(*s->step) * (size_t)s->cap);
	s->time = malloc(sizeof(*s->time) * (size_t)s->cap);
	s->value = malloc(sizeof(*s->value) * (size_t)s->cap);
	return s->step && s->time && s->value ? 0 : -ENOMEM;
}

void series_done(gf_series *s)
{
	free(s->step);
	free(s->time);
	free(s->value);
	memset(s, 0, sizeof(*s));
}

void *(*obs_series_realloc)(void *, size_t) = realloc;

/* Room for cap points: 0 or -ENOMEM (s unchanged). */
int series_reserve(gf_series *s, int64_t cap)
{
	if (cap <= s->cap)
		return 0;
	uint64_t *a = obs_series_realloc(s->step, sizeof(*a) * (size_t)cap);
	if (a) s->step = a;
	double *b = obs_series_realloc(s->time, sizeof(*b) * (size_t)cap);
	if (b) s->time = b;
	double *d = obs_series_realloc(s->value, sizeof(*d) * (size_t)cap);
	if (d) s->value = d;
	if (!a || !b || !d)
		return -ENOMEM;
	s->cap = cap;
	return 0;
}

/* Forget the oldest k points held (the caller has stored them). */
static void series_drop(gf_series *s, int64_t k)
{
	if (k <= 0)
		return;
	s->n -= k;
	memmove(s->step, s->step + k, sizeof(*s->step) * (size_t)s->n);
	memmove(s->time, s->time + k, sizeof(*s->time) * (size_t)s->n);
	memmove(s->value, s->value + k, sizeof(*s->value) * (size_t)s->n);
}

/* Append a point.  Points the caller has stored (gf_run_series_stored)
 * are forgotten but for the last GF_SERIES_TAIL; the others are kept, so
 * without a store the whole series stays in memory.  Out of memory for
 * twice the room, a sixteenth more is tried; only when not even that can be
 * had is the oldest point held forgotten: a stored one if any is held (the
 * tail only mirrors the store), else one that is nowhere else, from the
 * front, so the points held keep their places (count - n on) and a store's
 * next append refuses the gap ("no longer holds points") instead of
 * writing a shifted series. */
void obs_series_push(gf_series *s, uint64_t step, double t, double v)
{
	s->hash = fnv1a(s->hash, &step, sizeof(step));
	s->hash = fnv1a(s->hash, &t, sizeof(t));
	s->hash = fnv1a(s->hash, &v, sizeof(v));
	s->count++;
	s->last_step = step;
	s->last_time = t;
	s->last_value = v;
	if (s->n == s->cap) {
		int64_t first = s->count - 1 - s->n, drop = s->stored - first;
		if (drop > s->n - GF_SERIES_TAIL)
			drop = s->n - GF_SERIES_TAIL;
		if (drop >= s->n / 4)
			series_drop(s, drop);
		else if (series_reserve(s, 2 * s->cap) < 0 && series_reserve(s, s->cap + s->cap / 16 + 1) < 0)
			series_drop(s, 1);   /* out of memory: the oldest held */
	}
	s->step[s->n] = step;
	s->time[s->n] = t;
	s->value[s->n] = v;
	s->n++;
}

/* ------------------------------------------------------- exact state */

/* Modules of the series, as under /observables in results.h5. */
const char *const run_series_module[GF_SERIES_COUNT] = {
	[GF_SERIES_T] = "series/T",
	[GF_SERIES_GAMMA_CAL] = "series/gamma_cal",
	[GF_SERIES_CRYSTAL_STATE] = "series/crystal_state",
	[GF_SERIES_CRYSTAL_FRACTION] = "series/crystalline_fraction",
	[GF_SERIES_BAND_CENTRE] = "series/band_centre",
	[GF_SERIES_BAND_WIDTH] = "series/band_width",
	[GF_SERIES_PSI6] = "series/psi6",
};
const char *gf_series_name(int which)
{
	return which >= 0 && which < GF_SERIES_COUNT ? run_series_module[which] + strlen("series/") : NULL;
}
_Static_assert(sizeof(gf_series) == 12 * 8, "gf_series changed: update series_table");

/* Saved: the count, the hash and the points not yet in the caller's store
 * (all of them without a store); loaded: those points are held again, at
 * most count of them (checked before their memory is sized from the file). */
void run_series_table(gf_state *st, const char *mod, gf_series *s)
{
	int64_t held = s->count - s->stored;
	if (held > s->n)
		held = s->n;
	if (held < 0)
		held = 0;
	field_range(STATE_SCALAR(st, mod, "count", GF_FT_I64, &s->count, "", "points pushed since the start"), 0, 9e18);
	size_t count_of = gf_state_count(st);   /* 1 + the index of count */
	field_range(STATE_SCALAR(st, mod, "every", GF_FT_I64, &s->every, "", "collisions between points"), 1, 9e18);
	STATE_SCALAR(st, mod, "hash", GF_FT_U64, &s->hash, "", "FNV-1a 64 over every point pushed (digest)");
	STATE_SCALAR(st, mod, "last_step", GF_FT_U64, &s->last_step, "", "the last point pushed: its collision count");
	STATE_SCALAR(st, mod, "last_time", GF_FT_F64, &s->last_time, "1/gamma", "its time");
	field_nan(STATE_SCALAR(st, mod, "last_value", GF_FT_F64, &s->last_value, "", "its value (may be NaN)"));
	uint64_t at = (uint64_t)(s->n - held);
	/* each field's flags are set before the next state_add: that may move
	 * the table (realloc), so a pointer it returned lives only until then */
	static const char *const name[3] = { "step", "time", "value" };
	static const char *const unit[3] = { "", "1/gamma", "" };
	static const char *const meaning[3] = { "collision count of the points not in the store",
						"their time", "their value" };
	void *base[3] = { s->step + at, s->time + at, s->value + at };
	for (int q = 0; q < 3; q++) {
		gf_field *f = STATE_ARRAY(st, mod, name[q], q ? GF_FT_F64 : GF_FT_U64, base[q], held,
					  unit[q], meaning[q]);
		if (!f)
			continue;
		f->flags |= GF_FF_VARLEN;
		/* a loaded snapshot holds at most the count's points (count - stored,
		 * the store's share being unknown until the store is opened) */
		f->maxlen = (uint64_t)1 << 40;
		field_len_of(f, count_of);
		if (q == 2)
			f->flags &= ~GF_FF_FINITE;   /* gamma_cal and the band may be NaN */
	}
}

void gf_run_series_stored(gf_run *r, int which, int64_t upto)
{
	if (which < 0 || which >= GF_SERIES_COUNT)
		return;
	gf_series *s = &r->series[which];
	if (upto > s->count)
		upto = s->count;
	if (upto > s->stored)
		s->stored = upto;
	/* forget what is stored, but for the tail */
	int64_t first = s->count - s->n, drop = s->stored - first;
	if (drop > s->n - GF_SERIES_TAIL)
		drop = s->n - GF_SERIES_TAIL;
	if (drop > 0 && drop >= s->n / 4)
		series_drop(s, drop);
}

int gf_run_series_refill(gf_run *r, int which, int64_t n, const uint64_t *step,
			 const double *time, const double *value)
{
	if (which < 0 || which >= GF_SERIES_COUNT)
		return -EINVAL;
	gf_series *s = &r->series[which];
	int64_t first = s->count - s->n;
	/* the store's points must end just before the first held one */
	if (n < 0 || n > first || (n > 0 && s->n > 0 && step[n - 1] + (uint64_t)s->every != s->step[0]))
		return -EINVAL;
	/* nothing held: the store's last point must be the series' last (bitwise) */
	if (n > 0 && s->n == 0 &&
	    (step[n - 1] != s->last_step || memcmp(&time[n - 1], &s->last_time, sizeof(double)) ||
	     memcmp(&value[n - 1], &s->last_value, sizeof(double))))
		return -EINVAL;
	if (series_reserve(s, s->n + n) < 0)
		return -ENOMEM;
	memmove(s->step + n, s->step, sizeof(*s->step) * (size_t)s->n);
	memmove(s->time + n, s->time, sizeof(*s->time) * (size_t)s->n);
	memmove(s->value + n, s->value, sizeof(*s->value) * (size_t)s->n);
	memcpy(s->step, step, sizeof(*s->step) * (size_t)n);
	memcpy(s->time, time, sizeof(*s->time) * (size_t)n);
	memcpy(s->value, value, sizeof(*s->value) * (size_t)n);
	s->n += n;
	return 0;
}
