/* test-calendar-ahead.c - the calendar with its near run kept `ahead` long
 * (calendar_set_ahead) pops in (time, id) order whatever ahead is, against a
 * brute-force minimum: adversarial keys drawn from a small pool (ties by
 * the dozen, -inf stored as -DBL_MAX, -DBL_MAX and +DBL_MAX together, +0
 * and -0, subnormals, +inf), engine-like pops with later keys, arbitrary
 * keys given to the top and to any other id (earlier than the top too),
 * rebuilds from the keys (calendar_set + calendar_heapify, as a state load
 * does) and changes of ahead in the middle of a stream, ahead from 1 to
 * beyond n, and above calendar.c's SMALL_N (its other bucket width).
 * calendar_check after every step (every 500th at large n); a 60 s alarm
 * names a loop.
 * (A review test: calendar.c and calendar.h as of session 9.) */
#include <float.h>
#include <math.h>
#include <signal.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include "../check.h"
#include "../splitmix.h"
#include "calendar.h"

static uint64_t rng = 0x243f6a8885a308d3u;

static uint64_t next64(void) { return splitmix64(&rng); }

static double uniform(void) { return (double)(next64() >> 11) * 0x1p-53; }
static uint32_t below(uint32_t n) { return (uint32_t)(next64() % n); }

/* A key: from a pool of special values (ties, extremes), or near `now`
 * on a coarse grid (more ties), or anywhere later. */
static double pick_key(double now, int pool)
{
	static const double special[] = { -INFINITY, -DBL_MAX, -1e300, -1.0, -0.0, 0.0, 0x1p-1074,
					  0x1p-1022, 0.5, 1.0, 0x1.0000000000001p0, 2.0, 1e300, DBL_MAX,
					  INFINITY };
	uint32_t r = below(16);
	if (pool && r < 5)
		return special[below(sizeof special / sizeof special[0])];
	if (r < 11)
		return now + (double)below(8) * 0.125;   /* a grid of 1/8: ties */
	return now + uniform() * 4.0;
}

static double stored(double t) { return t == -INFINITY ? -DBL_MAX : t; }

/* The first in (time, id) order, or -1 if every key is +inf. */
static int32_t brute_min(const double *key, int32_t n)
{
	int32_t b = -1;
	for (int32_t i = 0; i < n; i++)
		if (key[i] < INFINITY && (b < 0 || key[i] < key[b]))
			b = i;
	return b;
}

static const char *alarm_case = "";
static void on_alarm(int sig)
{
	(void)sig;
	static const char msg[] = "test-calendar-ahead: no answer within 60 s (a loop) in ";
	ssize_t r = write(2, msg, sizeof(msg) - 1);
	r = write(2, alarm_case, strlen(alarm_case));
	r = write(2, "\n", 1);
	(void)r;
	_exit(1);
}

static void check_all(const calendar *c, const double *key, int32_t n, int32_t ahead, long step)
{
	if (n <= 1000 || step % 500 == 0)   /* (an O(n log n) check: now and then at large n) */
		CHECKF(calendar_check(c) == 0, "n %d ahead %d step %ld: calendar_check fails", n, ahead, step);
	int32_t b = brute_min(key, n);
	if (b >= 0)
		CHECKF(calendar_top(c) == b && calendar_top_time(c) == key[b],
		       "n %d ahead %d step %ld: top %d (%a), brute force %d (%a)", n, ahead, step,
		       calendar_top(c), calendar_top_time(c), b, key[b]);
	else
		CHECKF(!(calendar_top_time(c) < INFINITY), "n %d ahead %d step %ld: top %d (%a), all +inf",
		       n, ahead, step, calendar_top(c), calendar_top_time(c));
	for (int32_t i = 0; i < n && (n <= 1000 || step % 500 == 0); i++)
		CHECKF(calendar_key(c, i) == key[i],
		       "n %d step %ld: key of %d is %a, set %a", n, step, i, calendar_key(c, i), key[i]);
}

/* One stream of `steps` operations on n ids, ahead k (changed now and
 * then when vary), keys from the pool if pool. */
static void stream(int32_t n, int32_t k, int vary, int pool, long steps)
{
	calendar c;
	double *key = malloc(sizeof(double) * (size_t)n);
	CHECK(key);
	CHECK(calendar_init(&c, n) == 0);
	calendar_set_ahead(&c, k);
	for (int32_t i = 0; i < n; i++) {
		key[i] = stored(pick_key(0.0, pool));
		calendar_set(&c, i, key[i]);
	}
	calendar_heapify(&c);
	check_all(&c, key, n, k, -1);
	double now = 0.0;
	for (long s = 0; s < steps; s++) {
		uint32_t op = below(100);
		int32_t top = calendar_top(&c);
		if (calendar_top_time(&c) < INFINITY && calendar_top_time(&c) > now)
			now = calendar_top_time(&c);
		if (!(now < 1e200))
			now = 0.0;   /* (pool keys near DBL_MAX: start again low) */
		if (op < 55) {          /* pop: a later key */
			double t = now + (below(4) ? uniform() * 2.0 : (double)below(4) * 0.25);
			if (!below(20))
				t = INFINITY;
			calendar_update(&c, top, t);
			key[top] = stored(t);
		} else if (op < 70) {   /* the top: any key */
			double t = pick_key(now, pool);
			calendar_update(&c, top, t);
			key[top] = stored(t);
		} else if (op < 93) {   /* any id (a partner): any key */
			int32_t id = (int32_t)below((uint32_t)n);
			double t = pick_key(now, pool);
			calendar_update(&c, id, t);
			key[id] = stored(t);
		} else if (op < 96) {   /* rebuilt from the keys (a state load) */
			for (int32_t i = 0; i < n; i++)
				calendar_set(&c, i, key[i]);
			calendar_heapify(&c);
		} else if (vary) {      /* another ahead */
			static const int32_t ks[] = { 1, 2, 3, 6, 7 };
			k = below(4) ? ks[below(5)] : n + (int32_t)below(3);
			calendar_set_ahead(&c, k);
		}
		check_all(&c, key, n, k, s);
	}
	calendar_done(&c);
	free(key);
}

int main(void)
{
	signal(SIGALRM, on_alarm);
	static const int32_t ns[] = { 1, 2, 3, 5, 8, 17, 64, 300 };
	long cases = 0;
	for (size_t a = 0; a < sizeof ns / sizeof ns[0]; a++) {
		int32_t n = ns[a];
		const int32_t ks[] = { 1, 2, 3, 6, n, n + 3 };
		for (size_t b = 0; b < sizeof ks / sizeof ks[0]; b++)
			for (int pool = 0; pool <= 1; pool++) {
				alarm_case = pool ? "a stream with pool keys" : "a stream";
				alarm(60);
				stream(n, ks[b], 0, pool, n > 100 ? 20000 : 40000);
				alarm(0);
				cases++;
			}
		alarm_case = "a stream with ahead changed";
		alarm(60);
		stream(n, 6, 1, 1, 40000);
		alarm(0);
		cases++;
	}
	/* above calendar.c's SMALL_N: the other bucket width */
	alarm_case = "a stream above SMALL_N";
	alarm(60);
	stream(100003, 6, 0, 1, 6000);
	stream(100003, 2, 1, 0, 6000);
	alarm(0);
	cases += 2;
	printf("calendar ahead: %ld streams pop in (time, id) order, calendar_check holds\n", cases);
	return 0;
}
