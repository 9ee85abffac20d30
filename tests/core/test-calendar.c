/* test-calendar.c - heap order, ties by id, against a brute-force minimum. */
#include <math.h>
#include <gsl/gsl_rng.h>
#include "../check.h"
#include "calendar.h"

static int32_t brute_min(const double *key, int32_t n)
{
	int32_t b = 0;
	for (int32_t i = 1; i < n; i++)
		if (key[i] < key[b])
			b = i;
	return b;
}

int main(void)
{
	gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
	gsl_rng_set(rng, 11);
	for (int32_t n = 1; n <= 300; n += 37) {
		calendar c;
		CHECK(calendar_init(&c, n) == 0);
		double key[300];
		for (int32_t i = 0; i < n; i++)
			key[i] = INFINITY;
		for (int k = 0; k < 20000; k++) {
			int32_t id = (int32_t)gsl_rng_uniform_int(rng, (unsigned long)n);
			/* coarse keys make many exact ties */
			double t = floor(gsl_rng_uniform(rng) * 16.0) / 4.0;
			if (k % 97 == 0) t = INFINITY;
			calendar_update(&c, id, t);
			key[id] = t;
			CHECK(calendar_check(&c) == 0);
			int32_t b = brute_min(key, n);
			CHECKF((calendar_top(&c) == b && calendar_top_time(&c) == key[b]) ||
			       (isinf(key[b]) && isinf(calendar_top_time(&c))),
			       "top %d (%g), want %d (%g)", calendar_top(&c), calendar_top_time(&c), b, key[b]);
			CHECK(calendar_key(&c, id) == t);
		}
		/* rebuilding from the same keys pops in the same order */
		calendar d;
		CHECK(calendar_init(&d, n) == 0);
		for (int32_t i = 0; i < n; i++)
			calendar_set(&d, i, key[i]);
		calendar_heapify(&d);
		CHECK(calendar_check(&d) == 0);
		for (int32_t k = 0; k < n; k++) {
			CHECK(calendar_top(&d) == calendar_top(&c));
			int32_t id = calendar_top(&c);
			calendar_update(&c, id, INFINITY);
			calendar_update(&d, id, INFINITY);
		}
		calendar_done(&c);
		calendar_done(&d);
	}
	gsl_rng_free(rng);
	printf("calendar: ok\n");
	return 0;
}
