/* test-calendar.c - pop order (time, then id) against a brute-force minimum:
 * random updates with ties and infinite keys, an engine-like stream (pop the
 * first, give it a later key, move a partner), buckets of equal keys (the
 * qsort path), NaN keys, -inf keys (stored as -DBL_MAX, calendar.h), and a
 * calendar rebuilt from the keys popping exactly as the one that was
 * updated; all of it again with a near run kept AHEAD long
 * (calendar_set_ahead, the engine's at large N), the rebuilt calendar then
 * pouring only into the empty run. */
#include <float.h>
#include <math.h>
#include <signal.h>
#include <string.h>
#include <unistd.h>
#include <gsl/gsl_rng.h>
#include "../check.h"
#include "calendar.h"

/* calendar_set_ahead of every calendar made here (1: the default). */
static int32_t ahead = 1;

static void init_ahead(calendar *c, int32_t n, int32_t k)
{
	CHECK(calendar_init(c, n) == 0);
	calendar_set_ahead(c, k);
}

/* The first in (time, id) order among the non-NaN keys, or -1. */
static int32_t brute_min(const double *key, int32_t n)
{
	int32_t b = -1;
	for (int32_t i = 0; i < n; i++)
		if (!isnan(key[i]) && (b < 0 || key[i] < key[b]))
			b = i;
	return b;
}

/* The calendar's first entry is the reference's (any infinite or NaN key
 * when nothing finite is left). */
static void check_top(const calendar *c, const double *key, int32_t n, const char *what, long step)
{
	int32_t b = brute_min(key, n);
	if (b >= 0 && key[b] < INFINITY)
		CHECKF(calendar_top(c) == b && calendar_top_time(c) == key[b],
		       "%s, step %ld: top %d (%.17g), want %d (%.17g)", what, step, calendar_top(c),
		       calendar_top_time(c), b, key[b]);
	else
		CHECKF(!(calendar_top_time(c) < INFINITY), "%s, step %ld: top %d (%g) with nothing finite",
		       what, step, calendar_top(c), calendar_top_time(c));
}

/* A calendar of n ids with these keys, built at once, keeping k ahead. */
static void build_ahead(calendar *c, const double *key, int32_t n, int32_t k)
{
	init_ahead(c, n, k);
	for (int32_t i = 0; i < n; i++)
		calendar_set(c, i, key[i]);
	calendar_heapify(c);
	CHECK(calendar_check(c) == 0);
}

static void build_from(calendar *c, const double *key, int32_t n)
{
	build_ahead(c, key, n, ahead);
}

/* A calendar built from the keys pops in the same order as c, under the
 * same further updates (each popped id gets a key `later` ahead); it keeps
 * another number of entries ahead (1 if c keeps more, else 5). */
static void rebuilt_pops_alike(calendar *c, double *key, int32_t n, gsl_rng *rng, int steps)
{
	calendar d;
	build_ahead(&d, key, n, ahead > 1 ? 1 : 5);
	for (int k = 0; k < steps; k++) {
		int32_t id = calendar_top(c);
		CHECKF(calendar_top(&d) == id && calendar_top_time(&d) == calendar_top_time(c),
		       "rebuilt, step %d: %d against %d", k, calendar_top(&d), id);
		double t = calendar_top_time(c);
		double nt = t < INFINITY ? t + gsl_rng_uniform(rng) : INFINITY;
		if (k % 5 == 0 && t < INFINITY)
			nt = t;   /* the same time again: a tie with the others at t, by id */
		calendar_update(c, id, nt);
		calendar_update(&d, id, nt);
		key[id] = nt;
	}
	CHECK(calendar_check(&d) == 0);
	calendar_done(&d);
}

/* Random keys on a coarse grid (many exact ties), some infinite. */
static void random_updates(gsl_rng *rng)
{
	for (int32_t n = 1; n <= 300; n += 37) {
		calendar c;
		init_ahead(&c, n, ahead);
		double key[300];
		for (int32_t i = 0; i < n; i++)
			key[i] = INFINITY;
		for (int k = 0; k < 20000; k++) {
			int32_t id = (int32_t)gsl_rng_uniform_int(rng, (unsigned long)n);
			double t = floor(gsl_rng_uniform(rng) * 16.0) / 4.0;
			if (k % 97 == 0) t = INFINITY;
			calendar_update(&c, id, t);
			key[id] = t;
			CHECK(calendar_check(&c) == 0);
			check_top(&c, key, n, "random", k);
			CHECK(calendar_key(&c, id) == t);
		}
		rebuilt_pops_alike(&c, key, n, rng, 3 * n);
		calendar_done(&c);
	}
}

/* The engine's pattern: the first id is popped and gets a later key, a
 * partner's key moves too (later or earlier, into the window or not), and
 * now and then a key lands right after the present (in the near run). */
static void engine_stream(gsl_rng *rng, int32_t n, long steps)
{
	calendar c;
	double *key = malloc(sizeof(double) * (size_t)n);
	for (int32_t i = 0; i < n; i++)
		key[i] = gsl_rng_uniform(rng) * 2.0;
	build_from(&c, key, n);
	double now = 0.0;
	for (long k = 0; k < steps; k++) {
		check_top(&c, key, n, "stream", k);
		int32_t id = calendar_top(&c);
		now = calendar_top_time(&c);
		/* exponential-ish waiting times, a few at exactly now (ties) */
		double u = gsl_rng_uniform_pos(rng);
		double t = k % 13 == 0 ? now : now - log(u) * 2.0;
		if (k % 1009 == 0)
			t = INFINITY;
		calendar_update(&c, id, t);
		key[id] = t;
		int32_t j = (int32_t)gsl_rng_uniform_int(rng, (unsigned long)n);
		double tj = now + (k % 3 == 0 ? 1e-3 * gsl_rng_uniform(rng) : -log(gsl_rng_uniform_pos(rng)) * 2.0);
		calendar_update(&c, j, tj);
		key[j] = tj;
		if (k % 101 == 0)
			CHECK(calendar_check(&c) == 0);
	}
	CHECK(calendar_check(&c) == 0);
	rebuilt_pops_alike(&c, key, n, rng, 4 * n);
	free(key);
	calendar_done(&c);
}

/* Keys bunched right after the earliest with a long tail (the bucket width
 * comes from a histogram narrowed several times), and keys far apart in
 * magnitude: popped in order as they are moved further on. */
static void bunched_keys(gsl_rng *rng)
{
	int32_t n = 3000;
	calendar c;
	double *key = malloc(sizeof(double) * (size_t)n);
	for (int32_t i = 0; i < n; i++) {
		double u = gsl_rng_uniform(rng);
		key[i] = i % 10 == 0 ? 1e3 * u : i % 10 == 1 ? 1e-300 * u : 1e-9 * u;
	}
	build_from(&c, key, n);
	for (long k = 0; k < 30000; k++) {
		check_top(&c, key, n, "bunched", k);
		int32_t id = calendar_top(&c);
		double t = calendar_top_time(&c);
		double nt = t + (k % 7 == 0 ? 1e2 : 1e-9) * gsl_rng_uniform(rng);
		calendar_update(&c, id, nt);
		key[id] = nt;
		if (k % 997 == 0)
			CHECK(calendar_check(&c) == 0);
	}
	rebuilt_pops_alike(&c, key, n, rng, n);
	free(key);
	calendar_done(&c);
}

/* Pop every finite key in order (each popped id's key made infinite),
 * checking the structure every `every` pops; nothing finite is left. */
static void pop_all(calendar *c, double *key, int32_t n, const char *what, int every)
{
	for (int32_t k = 0; k < n; k++) {
		check_top(c, key, n, what, k);
		int32_t id = calendar_top(c);
		calendar_update(c, id, INFINITY);
		key[id] = INFINITY;
		if (k % every == 0)
			CHECK(calendar_check(c) == 0);
	}
	CHECK(!(calendar_top_time(c) < INFINITY));
}

/* Subnormal keys (a subnormal mean distance: the width's histogram scale
 * overflows), popped in order. */
static void subnormal_keys(gsl_rng *rng)
{
	int32_t n = 200;
	calendar c;
	double key[200];
	for (int32_t i = 0; i < n; i++)
		key[i] = 4e-320 * gsl_rng_uniform(rng);
	build_from(&c, key, n);
	for (int k = 0; k < 2000; k++) {
		check_top(&c, key, n, "subnormal", k);
		int32_t id = calendar_top(&c);
		double t = calendar_top_time(&c) + 1e-321 * (double)gsl_rng_uniform_int(rng, 50);
		calendar_update(&c, id, t);
		key[id] = t;
		CHECK(calendar_check(&c) == 0);
	}
	calendar_done(&c);
}

/* Hundreds of ids at one time (one bucket, sorted by qsort) and at a few
 * times: popped by id within each time. */
static void equal_keys(void)
{
	int32_t n = 700;
	calendar c;
	double key[700];
	for (int32_t i = 0; i < n; i++)
		key[i] = i % 7 == 3 ? 2.0 : 1.0;
	build_from(&c, key, n);
	pop_all(&c, key, n, "equal", 50);
	calendar_done(&c);
}

/* A NaN key never comes before a finite one (it waits in the overflow); once
 * nothing finite is left the first key is infinite or NaN. */
static void nan_keys(gsl_rng *rng)
{
	int32_t n = 64;
	calendar c;
	double key[64];
	for (int32_t i = 0; i < n; i++)
		key[i] = i % 9 == 0 ? NAN : gsl_rng_uniform(rng);
	build_from(&c, key, n);
	for (int k = 0; k < 2000; k++) {
		check_top(&c, key, n, "nan", k);
		int32_t id = calendar_top(&c);
		if (!(calendar_top_time(&c) < INFINITY))
			break;
		double t = k % 17 == 0 ? NAN : k < 1000 ? calendar_top_time(&c) + gsl_rng_uniform(rng) : INFINITY;
		calendar_update(&c, id, t);
		key[id] = t;
		CHECK(calendar_check(&c) == 0);
	}
	CHECK(!(calendar_top_time(&c) < INFINITY));
	calendar_done(&c);
}

/* Keys a few subnormals apart near 0 (the mean distance subnormal, so
 * the bucket width's histogram scale 64 / (2 mean) overflows to infinity)
 * and keys near the largest double: popped in order all the same. */
static void extreme_keys(void)
{
	int32_t n = 40;
	calendar c;
	double key[40];
	for (int pass = 0; pass < 3; pass++) {
		for (int32_t i = 0; i < n; i++)
			key[i] = pass == 0 ? (i % 3) * 0x1p-1074 : pass == 1 ? (i % 5) * 0x1p-1060 + 0x1p-1070
				: 0x1.fffffffffff00p1023 + (i % 4) * 0x1p970;
		build_from(&c, key, n);
		pop_all(&c, key, n, "extreme", 1);
		calendar_done(&c);
	}
}

/* A calendar that loops would hang the test until meson's timeout: fail
 * at once instead, naming the case. */
static const char *alarm_case = "";
static void on_alarm(int sig)
{
	(void)sig;
	static const char msg[] = "test-calendar: no answer within 60 s (a loop) in ";
	ssize_t r = write(2, msg, sizeof(msg) - 1);
	r = write(2, alarm_case, strlen(alarm_case));
	r = write(2, "\n", 1);
	(void)r;
	_exit(1);
}

/* -inf keys, through calendar_set + calendar_heapify and through
 * calendar_update, mixed with finite, +inf and NaN keys (once made
 * calendar_heapify loop: the earliest key -inf gave every key an
 * infinite or NaN slot).  Stored as -DBL_MAX (calendar.h): they pop first,
 * by id among themselves and with keys that are -DBL_MAX. */
static void neg_inf_keys(gsl_rng *rng)
{
	int32_t n = 100;
	calendar c;
	double key[100];
	alarm_case = "neg_inf_keys, built";
	alarm(60);
	for (int32_t i = 0; i < n; i++)
		key[i] = i % 7 == 2 ? -INFINITY : i == 50 ? NAN : i == 51 ? INFINITY
			: i == 52 ? -DBL_MAX : gsl_rng_uniform(rng);
	CHECK(calendar_init(&c, n) == 0);
	for (int32_t i = 0; i < n; i++)
		calendar_set(&c, i, key[i]);
	calendar_heapify(&c);
	CHECK(calendar_check(&c) == 0);
	for (int32_t i = 0; i < n; i++) {
		if (key[i] == -INFINITY)
			key[i] = -DBL_MAX;   /* the reference holds what is stored */
		CHECK(isnan(key[i]) ? isnan(calendar_key(&c, i)) : calendar_key(&c, i) == key[i]);
	}
	CHECK(calendar_top(&c) == 2 && calendar_top_time(&c) == -DBL_MAX);
	alarm_case = "neg_inf_keys, updated";
	for (int k = 0; k < 3000; k++) {
		check_top(&c, key, n, "-inf", k);
		int32_t id = calendar_top(&c);
		if (!(calendar_top_time(&c) < INFINITY))
			break;
		/* popped ids get -inf again now and then, later a finite key;
		 * from step 2000 on +inf, so that everything drains */
		double t = k < 2000 && k % 11 == 0 ? -INFINITY
			: k < 2000 ? gsl_rng_uniform(rng) + k * 1e-3 : INFINITY;
		/* and a partner (not the top) moved to -inf, as a partner would be */
		int32_t p = (int32_t)gsl_rng_uniform_int(rng, (unsigned long)n);
		calendar_update(&c, id, t);
		key[id] = t == -INFINITY ? -DBL_MAX : t;
		CHECK(calendar_key(&c, id) == key[id]);
		if (k < 2000 && k % 13 == 0 && p != id) {
			calendar_update(&c, p, -INFINITY);
			key[p] = -DBL_MAX;
		}
		CHECK(calendar_check(&c) == 0);
	}
	CHECK(!(calendar_top_time(&c) < INFINITY));
	calendar_done(&c);

	/* every key -inf: all tied at -DBL_MAX, popped in id order */
	alarm_case = "neg_inf_keys, all -inf";
	for (int32_t i = 0; i < n; i++)
		key[i] = -INFINITY;
	CHECK(calendar_init(&c, n) == 0);
	for (int32_t i = 0; i < n; i++)
		calendar_set(&c, i, key[i]);
	calendar_heapify(&c);
	for (int32_t i = 0; i < n; i++)
		key[i] = -DBL_MAX;
	pop_all(&c, key, n, "all -inf", 1);
	calendar_done(&c);

	/* the first finite key after an all-infinite calendar is -inf */
	alarm_case = "neg_inf_keys, after all-infinite";
	CHECK(calendar_init(&c, 8) == 0);
	calendar_update(&c, 5, -INFINITY);
	CHECK(calendar_top(&c) == 5 && calendar_top_time(&c) == -DBL_MAX);
	calendar_update(&c, 5, INFINITY);
	CHECK(!(calendar_top_time(&c) < INFINITY));
	calendar_done(&c);
	alarm(0);
}

/* Everything above, the streams k times as long. */
static void suite(gsl_rng *rng, long k)
{
	random_updates(rng);
	engine_stream(rng, 1, 1000);
	engine_stream(rng, 50, 100000 * k);
	engine_stream(rng, 1025, 100000 * k);
	engine_stream(rng, 20000, 50000 * k);
	equal_keys();
	bunched_keys(rng);
	subnormal_keys(rng);
	nan_keys(rng);
	extreme_keys();
	neg_inf_keys(rng);
	/* above calendar.c's SMALL_N: the other bucket width (last, so the
	 * streams above stay as they were) */
	engine_stream(rng, 100001, 3000);
}

int main(void)
{
	signal(SIGALRM, on_alarm);
	gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
	gsl_rng_set(rng, 11);
	suite(rng, 2);
	/* the near run kept 6 long (the engine's PREFETCH_AHEAD) and 2 */
	for (ahead = 6; ahead >= 2; ahead -= 4)
		suite(rng, 1);
	gsl_rng_free(rng);
	printf("calendar: ok\n");
	return 0;
}
