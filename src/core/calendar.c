/* calendar.c - the event calendar: a short sorted run for the near future and
 * unsorted time buckets beyond it (after Paul, J. Comput. Phys. 221, 615, 2007).
 *
 * Invariants, with q(t) = (t - base) * rwidth (rwidth = 1 / width, rounded;
 * a rounded subtraction and a rounded multiplication by a positive constant
 * are both monotone in t, so no round-off can reorder two keys; place(),
 * the fast path of calendar_update() and calendar_check() all use this
 * same slot(), cal_slot in calendar.h):
 * - every id is in exactly one place: the near run (q < cur), bucket
 *   floor(q) (cur <= q < nb), or the overflow list (q >= nb, or infinite);
 * - so every key outside the run is at least as late as every key in it,
 *   and the run's first entry is the global minimum in (time, id) order
 *   whenever the run is not empty; when it holds fewer than `ahead`
 *   entries (1: when it is empty), the next non-empty bucket is poured
 *   and appended: its keys are all later than the run's, so the run stays
 *   sorted and the invariants hold whatever `ahead` is.
 * Pop order is therefore a function of the keys alone, whatever base and
 * width are (a calendar rebuilt from saved keys pops in the same order), and
 * whatever the order of the buckets' lists: (time, id) is a total order on
 * the finite keys, and NaN keys only reach the run in all_heap mode (q(NaN)
 * is never < cur), when nothing finite is left: whether +inf or NaN is
 * first then depends on the order of the updates, as it always has.
 */
#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "calendar.h"
#include "bigmem.h"

/* Buckets poured with at most this many keys are sorted by insertion,
 * larger ones (equal keys by the thousand, say) by qsort.  (Counting ranks
 * without branches was measured slower: section 12 of
 * docs/benchmarks-engine.md.) */
#define INSERTION_MAX 48

/* Bucket width width_factor() d_q / (q n_f), d_q the QUANTILE of the
 * distances of the n_f finite keys ahead of the earliest: for exponentially
 * distributed keys of mean m (d_q / q = 1.15 m at q = 1/4) nearly
 * width_factor() m / n, and a tail of late keys (late crossings, the epoch
 * end) does not widen the buckets at the front as the mean would.  The
 * 2 n / width_factor() buckets cover about twice m.  With the calendar in
 * the caches (up to SMALL_N ids) a factor of 2, some 3 keys per pour and
 * 4 bytes per id: on the machine measured (AMD Zen 5) an insertion sort of
 * a few keys costs less than callgrind's branch model says, and at
 * N = 1024 2 was 2-3 % faster than 4, 3 or 8; beyond, 16 (some 22 keys
 * per pour, 0.5 bytes per id): at N = 10^6, with the engine's prefetching
 * and the pours' list walks prefetched (calendar_prefetch_step), what is
 * left is the bucket head each key is pushed onto, a cache miss unless the
 * head array stays in the L2 (2 MB at the factor 4 before, 0.5 MB at 16):
 * 16 was 2-16 % faster than 4, 32 about as fast (sections 12, 17 and 21
 * of docs/benchmarks-engine.md; the width never changes the pop order). */
#define SMALL_N 100000
static inline double width_factor(int32_t n)
{
	return n <= SMALL_N ? 2.0 : 16.0;
}
#define QUANTILE 0.25

static inline int node_less(const cal_node *a, const cal_node *b)
{
	return a->t < b->t || (a->t == b->t && a->id < b->id);
}

int calendar_init(calendar *c, int32_t n)
{
	*c = (calendar){ 0 };
	c->n = n;
	c->pw[0].b = c->pw[1].b = -1;
	c->ahead = 1;
	c->nb = (int32_t)(2.0 * n / width_factor(n)) + 2;
	c->run = big_alloc(sizeof(*c->run) * ((size_t)n + 2 * CAL_GAP));
	/* e[-1] is a dummy: a list's end (-1) can be written to without a test */
	c->e_mem = big_alloc(sizeof(*c->e) * ((size_t)n + 1));
	c->e = c->e_mem ? c->e_mem + 1 : NULL;
	c->head = malloc(sizeof(*c->head) * ((size_t)c->nb + 1));
	if (!c->run || !c->e || !c->head) {
		calendar_done(c);
		return -ENOMEM;
	}
	for (int32_t i = 0; i < n; i++)
		c->e[i].key = INFINITY;
	calendar_heapify(c);
	return 0;
}

void calendar_done(calendar *c)
{
	free(c->run);
	free(c->e_mem);
	free(c->head);
	*c = (calendar){ 0 };
}

/* ----------------------------------------------------------- near run */

/* The near future is one sorted run, not a heap: nearly every operation on
 * it is the removal of its first entry (the event just popped, whose next
 * event is later than the window), which a run does by moving lo; a bucket
 * poured into it is sorted once (some 5 keys); keys that land in the
 * window (a few per hundred updates) and removals from its middle (a
 * partner whose event was in the window) shift the shorter side.  Measured
 * against the binary heap with Floyd's deletion: docs/benchmarks-engine.md,
 * section 12. */

/* Where id is in the run: the run is sorted and its entries hold the keys,
 * so a binary search on (key, id) finds it (no index per entry to keep up
 * when entries shift); in all_heap mode, where NaN keys may break the
 * order, a linear search. */
/* The first place in the run whose entry is not before (key of id, id). */
static int32_t run_lower_bound(const calendar *c, int32_t id)
{
	const cal_node *r = c->run;
	cal_node x = { c->e[id].key, id, 0 };
	int32_t a = c->lo, b = c->hi;
	while (a < b) {
		int32_t m = a + (b - a) / 2;
		if (node_less(&r[m], &x))
			a = m + 1;
		else
			b = m;
	}
	return a;
}

static int32_t run_find(const calendar *c, int32_t id)
{
	const cal_node *r = c->run;
	if (__builtin_expect(c->all_heap, 0)) {
		int32_t k = c->lo;
		while (r[k].id != id)
			k++;
		return k;
	}
	return run_lower_bound(c, id);
}

/* Remove the entry at k. */
static void run_remove(calendar *c, int32_t k)
{
	cal_node *r = c->run;
	if (k - c->lo <= c->hi - 1 - k) {
		memmove(&r[c->lo + 1], &r[c->lo], sizeof(*r) * (size_t)(k - c->lo));
		c->lo++;
	} else {
		c->hi--;
		memmove(&r[k], &r[k + 1], sizeof(*r) * (size_t)(c->hi - k));
	}
}

/* Insert id (its key set) where its key belongs. */
static void run_insert(calendar *c, int32_t id)
{
	cal_node x = { c->e[id].key, id, 0 }, *r = c->run;
	int32_t a = run_lower_bound(c, id);
	/* the shorter side moves, if it has room (one side always has: the run
	 * holds fewer than n entries here and has room for n + 2 CAL_GAP) */
	int32_t cap = c->n + 2 * CAL_GAP;
	if (c->lo > 0 && (a - c->lo <= c->hi - a || c->hi == cap)) {
		memmove(&r[c->lo - 1], &r[c->lo], sizeof(*r) * (size_t)(a - c->lo));
		c->lo--;
		a--;
	} else {
		memmove(&r[a + 1], &r[a], sizeof(*r) * (size_t)(c->hi - a));
		c->hi++;
	}
	r[a] = x;
	c->e[id].prev = CAL_IN_HEAP;
}

static int node_cmp(const void *pa, const void *pb)
{
	const cal_node *a = pa, *b = pb;
	return node_less(a, b) ? -1 : node_less(b, a) ? 1 : 0;
}

/* Sort r[0..m) by (time, id): a total order on the keys poured (finite,
 * see the top of the file), so the result does not depend on the order of
 * the bucket's list. */
static void run_sort(cal_node *r, int32_t m)
{
	if (m > INSERTION_MAX) {
		qsort(r, (size_t)m, sizeof(*r), node_cmp);
		return;
	}
	for (int32_t i = 1; i < m; i++) {
		cal_node x = r[i];
		int32_t j = i;
		for (; j > 0 && node_less(&x, &r[j - 1]); j--)
			r[j] = r[j - 1];
		r[j] = x;
	}
}

/* ------------------------------------------------------------ buckets */

/* The lists (cal_list_push, cal_list_unlink) and slot() (cal_slot) are in
 * calendar.h, for calendar_update's inline part. */
#define list_push cal_list_push
#define list_unlink cal_list_unlink
#define slot cal_slot

#define min_nb cal_min_nb

/* Put id where its key belongs. */
static void place(calendar *c, int32_t id)
{
	double q = slot(c, c->e[id].key);
	if (q < (double)c->cur)
		run_insert(c, id);
	else
		list_push(c, id, (int32_t)min_nb(q, (double)c->nb));
}

/* Pour bucket k into the run: its ids appended after the run's (moved back
 * to CAL_GAP first, so that there is room: the run holds at most n ids),
 * sorted among themselves (every key of bucket k is later than every key
 * of the run; the order of the bucket's list does not matter, see the top). */
static void pour(calendar *c, int32_t k)
{
	int32_t have = c->hi - c->lo;
	if (have > 0 && c->lo != CAL_GAP)
		memmove(c->run + CAL_GAP, c->run + c->lo, sizeof(*c->run) * (size_t)have);
	cal_node *r = c->run + CAL_GAP + have;
	int32_t m = 0;
	for (int32_t id = c->head[k], nx; id >= 0; id = nx, m++) {
		cal_entry *x = &c->e[id];
		nx = x->link;
		r[m] = (cal_node){ x->key, id, 0 };
		x->prev = CAL_IN_HEAP;
	}
	c->head[k] = -1;
	run_sort(r, m);
	c->lo = CAL_GAP;
	c->hi = CAL_GAP + have + m;
}

/* The run has room for every id (all of them are in it while every key is
 * infinite, as after calendar_init), but holds some 10 once there are
 * finite keys: give the pages beyond the first 64 KiB back, or they stay
 * resident at 16 bytes per id (they come back zeroed if ever touched again). */
static void run_release(calendar *c)
{
#ifdef MADV_DONTNEED
	size_t page = 4096, keep = 65536;
	size_t bytes = sizeof(*c->run) * ((size_t)c->n + 2 * CAL_GAP);
	uintptr_t lo = ((uintptr_t)c->run + keep + page - 1) / page * page;
	uintptr_t hi = ((uintptr_t)c->run + bytes) / page * page;
	if (hi > lo)
		(void)madvise((void *)lo, hi - lo, MADV_DONTNEED);
#else
	(void)c;
#endif
}

/* About the k-th smallest (0-based) distance key - tmin of the finite keys,
 * all below hi but for fewer than n_f - k: a histogram of 64 bins over
 * [0, hi), narrowed to the first bin while the k-th falls in it (keys
 * bunched near the earliest), at most 4 times; the upper edge of its bin.
 * No scratch memory: at large n the keys are read again instead. */
static double key_quantile(const calendar *c, double tmin, double hi, int32_t k)
{
	enum { NBIN = 64 };
	for (int pass = 0;; pass++) {
		int32_t h[NBIN] = { 0 };
		double s = NBIN / hi;
		for (int32_t i = 0; i < c->n; i++) {
			double d = c->e[i].key - tmin;
			if (d < hi) {   /* false for NaN and infinite keys */
				/* f is NaN or infinite if s is (hi subnormal): the last bin */
				double f = d * s;
				h[f < NBIN ? (int32_t)f : NBIN - 1]++;
			}
		}
		int32_t b = 0, cum = h[0];
		while (cum <= k && b < NBIN - 1)
			cum += h[++b];
		if (b > 0 || pass == 3)
			return (b + 1) * (hi / NBIN);
		hi /= NBIN;
	}
}

/* Rebuild everything from the keys, the run left empty unless every key is
 * infinite, with the width of width_factor() (above). */
static void rebuild(calendar *c)
{
	/* one pass: the earliest, and the mean distance to it as the mean key
	 * less the earliest (its round-off only moves the width a little) */
	double tmin = INFINITY, sum = 0.0;
	int32_t nfin = 0;
	for (int32_t i = 0; i < c->n; i++) {
		double t = c->e[i].key;
		if (t < INFINITY) {
			tmin = t < tmin ? t : tmin;
			sum += t;
			nfin++;
		}
	}
	double width = 1.0, mean = nfin > 0 ? sum / nfin - tmin : 0.0;
	if (mean > 0) {
		/* at least half the distances are below twice the mean */
		int32_t k = (int32_t)(QUANTILE * nfin);
		width = width_factor(c->n) * key_quantile(c, tmin, 2.0 * mean, k) / (double)(k + 1);
	}
	/* a subnormal width would make rwidth infinite, and q(base) NaN */
	if (!(width > 0) || !isfinite(width) || !isfinite(1.0 / width))
		width = 1.0;
	c->rwidth = 1.0 / width;
	if (c->all_heap)
		run_release(c);
	c->lo = c->hi = CAL_GAP;
	c->pw[0].b = c->pw[1].b = -1;   /* the walks start again */
	for (int32_t k = 0; k <= c->nb; k++)
		c->head[k] = -1;
	if (!(tmin < INFINITY)) {
		/* only infinite keys: keep them all in the run, in id order (the
		 * order matters only for NaN keys) */
		c->cur = c->nb;
		c->base = NAN;   /* q = NaN: never in a bucket, nor >= cur (calendar_update) */
		c->all_heap = 1;
		for (int32_t i = 0; i < c->n; i++) {
			c->run[c->hi] = (cal_node){ c->e[i].key, i, 0 };
			c->e[i].prev = CAL_IN_HEAP;
			c->hi++;
		}
		return;
	}
	c->base = tmin;
	c->cur = 0;
	c->all_heap = 0;
	/* pushed in decreasing id order, lists are in id order; the order
	 * within lists never affects pop order */
	for (int32_t i = c->n - 1; i >= 0; i--)
		place(c, i);
}

/* Pour buckets into the run until it holds `ahead` entries (or all is
 * infinite).  When the buckets run out, every id not in the run is in the
 * overflow: once the run is empty, start a new window from all the keys,
 * read in array order rather than by chasing the overflow list (which at
 * large n misses the cache at each step), with a width fitted to the keys
 * as they are now. */
void calendar_refill(calendar *c)
{
	while (c->hi - c->lo < c->ahead) {
		while (c->cur < c->nb && c->head[c->cur] < 0)
			c->cur++;
		if (c->cur < c->nb) {
			pour(c, c->cur++);
			continue;
		}
		if (c->lo != c->hi)   /* the run's last entries first */
			return;
		rebuild(c);
		if (c->all_heap)
			return;
	}
}

void calendar_set_ahead(calendar *c, int32_t k)
{
	c->ahead = k < 1 ? 1 : k;
	if (!c->all_heap)
		calendar_refill(c);
}

/* ---------------------------------------------------------------- API */

/* A key of -inf is stored as -DBL_MAX (calendar.h): an earliest key of -inf
 * would give every key an infinite or NaN slot, and rebuild() would leave
 * every key in the overflow, for ever.  The engine never makes one; a key
 * of -inf fails calendar_update's inline test (its slot is -inf or NaN),
 * so this costs the fast path nothing. */
static inline double finite_below(double t)
{
	return t == -INFINITY ? -DBL_MAX : t;
}

void calendar_update_slow(calendar *c, int32_t id, double t)
{
	cal_entry *x = &c->e[id];
	t = finite_below(t);
	if (__builtin_expect(c->all_heap, 0)) {
		x->key = t;
		if (t < INFINITY) {
			/* the first finite key after an all-infinite calendar: rebuild */
			calendar_heapify(c);
			return;
		}
		run_remove(c, run_find(c, id));
		run_insert(c, id);
		return;
	}
	if (x->prev == CAL_IN_HEAP) {
		int32_t k = run_find(c, id);
		if (slot(c, t) < (double)c->cur) {
			/* stays in the near run: in place if its neighbours allow */
			cal_node y = { t, id, 0 };
			x->key = t;
			if ((k == c->lo || node_less(&c->run[k - 1], &y)) &&
			    (k == c->hi - 1 || node_less(&y, &c->run[k + 1]))) {
				c->run[k].t = t;
				return;
			}
			run_remove(c, k);
			run_insert(c, id);
			return;
		}
		run_remove(c, k);
	} else {
		list_unlink(c, id);
	}
	x->key = t;
	place(c, id);
	if (c->hi - c->lo < c->ahead)
		calendar_refill(c);
}

void calendar_set(calendar *c, int32_t id, double t)
{
	c->e[id].key = finite_below(t);
}

void calendar_heapify(calendar *c)
{
	rebuild(c);
	calendar_refill(c);
}

int calendar_check(const calendar *c)
{
	int32_t seen = 0;
	if (c->lo < 0 || c->lo > c->hi || c->hi > c->n + 2 * CAL_GAP)
		return -1;
	for (int32_t k = c->lo; k < c->hi; k++) {
		int32_t id = c->run[k].id;
		if (id < 0 || id >= c->n)
			return -1;
		const cal_entry *x = &c->e[id];
		if (x->prev != CAL_IN_HEAP || !(c->run[k].t == x->key || isnan(x->key)) ||
		    (!c->all_heap && run_find(c, id) != k))
			return -1;
		if (!c->all_heap && !(slot(c, x->key) < (double)c->cur))
			return -1;
		/* sorted, strictly for finite keys (NaN only in all_heap mode) */
		if (k > c->lo && (c->all_heap ? node_less(&c->run[k], &c->run[k - 1])
					      : !node_less(&c->run[k - 1], &c->run[k])))
			return -1;
		seen++;
	}
	/* the lists, overflow (w = nb) included */
	for (int32_t w = 0; w <= c->nb; w++) {
		int32_t pv = -2 - w;
		for (int32_t id = c->head[w]; id >= 0; pv = id, id = c->e[id].link) {
			if (id >= c->n || ++seen > c->n || c->e[id].prev != pv)
				return -1;
			double q = slot(c, c->e[id].key);
			if (q < (double)c->cur || c->all_heap)
				return -1;
			if (w < c->nb && (int32_t)q != w)
				return -1;
			if (w == c->nb && q < (double)c->nb)
				return -1;
		}
	}
	if (seen != c->n)
		return -1;
	/* a run shorter than `ahead` only once the buckets are poured */
	if (!c->all_heap && c->hi - c->lo < c->ahead)
		for (int32_t w = c->cur; w < c->nb; w++)
			if (c->head[w] >= 0)
				return -1;
	/* the run's first entry is the global minimum */
	if (c->hi > c->lo)
		for (int32_t i = 0; i < c->n; i++)
			if (node_less(&(cal_node){ c->e[i].key, i, 0 }, &c->run[c->lo]))
				return -1;
	return 0;
}
