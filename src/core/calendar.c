/* calendar.c - the event calendar: a small binary heap for the near future and
 * unsorted time buckets beyond it (after Paul, J. Comput. Phys. 221, 615, 2007).
 *
 * Invariants, with q(t) = (t - base) * rwidth (rwidth = 1 / width, rounded;
 * a rounded subtraction and a rounded multiplication by a positive constant
 * are both monotone in t, so no round-off can reorder two keys; place(),
 * the fast path of calendar_update() and calendar_check() all use this
 * same slot()):
 * - every id is in exactly one place: the near heap (q < cur), bucket
 *   floor(q) (cur <= q < nb), or the overflow list (q >= nb, or infinite);
 * - so every key outside the heap is at least as late as every key in it,
 *   and the heap's top is the global minimum in (time, id) order whenever
 *   the heap is not empty; when it is, the next non-empty bucket is poured.
 * Pop order is therefore a function of the keys alone, whatever base and
 * width are (a calendar rebuilt from saved keys pops in the same order), and
 * whatever the order of the heap's array: (time, id) is a total order on the
 * finite keys, and NaN keys only reach the heap in all_heap mode (q(NaN) is
 * never < cur), when nothing finite is left: whether +inf or NaN is on top
 * then depends on the heap's shape, as it always has.
 */
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include "calendar.h"
#include "bigmem.h"
#ifdef __SSE2__
#include <emmintrin.h>
#endif

/* Binary, not 4-ary: the heap holds about a bucket's worth of keys (some 13
 * after a pour, 8 on average), nearly every operation on it is the removal
 * of its top, and with Floyd's deletion below a binary heap compares less
 * (measured: fewer instructions and mispredictions than the 4-ary one). */
#define ARITY 2

static inline int node_less(const cal_node *a, const cal_node *b)
{
	return a->t < b->t || (a->t == b->t && a->id < b->id);
}

/* Index of the smaller of h[i] and h[j] (j on a tie, if node_less says so),
 * exactly node_less(&h[j], &h[i]) ? j : i, but with the times compared by a
 * conditional move: which child is smaller is a coin toss, costly when
 * predicted; equal times are rare, so that branch predicts well. */
static inline int32_t min_of(const cal_node *h, int32_t i, int32_t j)
{
	double ti = h[i].t, tj = h[j].t;
	/* arithmetic, or the compiler makes it a branch */
	int32_t m = i ^ ((i ^ j) & -(int32_t)(tj < ti));
	if (__builtin_expect(ti == tj, 0))
		m = h[j].id < h[i].id ? j : i;
	return m;
}

/* The smaller of the children l and l + 1 of a node, in a heap of n. */
static inline int32_t min_child(const cal_node *h, int32_t l, int32_t n)
{
	return l + 1 < n ? min_of(h, l, l + 1) : l;
}

int calendar_init(calendar *c, int32_t n)
{
	*c = (calendar){ 0 };
	c->n = n;
	c->pf = -1;
	c->nb = n / 4 + 2;
	c->heap = big_alloc(sizeof(*c->heap) * (size_t)n);
	c->e = big_alloc(sizeof(*c->e) * (size_t)n);
	c->head = malloc(sizeof(*c->head) * ((size_t)c->nb + 1));
	if (!c->heap || !c->e || !c->head) {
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
	free(c->heap);
	free(c->e);
	free(c->head);
	*c = (calendar){ 0 };
}

/* ---------------------------------------------------------- near heap */

static void sift_up(calendar *c, int32_t k)
{
	cal_node *h = c->heap, x = h[k];
	while (k > 0) {
		int32_t p = (k - 1) / ARITY;
		if (!node_less(&x, &h[p]))
			break;
		h[k] = h[p];
		c->e[h[k].id].link = k;
		k = p;
	}
	h[k] = x;
	c->e[x.id].link = k;
}

static void sift_down(calendar *c, int32_t k)
{
	cal_node *h = c->heap, x = h[k];
	int32_t n = c->nheap;
	for (;;) {
		int32_t l = ARITY * k + 1;
		if (l >= n)
			break;
		int32_t m = min_child(h, l, n);
		if (!node_less(&h[m], &x))
			break;
		h[k] = h[m];
		c->e[h[k].id].link = k;
		k = m;
	}
	h[k] = x;
	c->e[x.id].link = k;
}

static void heap_insert(calendar *c, int32_t id)
{
	int32_t k = c->nheap++;
	c->heap[k] = (cal_node){ c->e[id].key, id, 0 };
	c->e[id].prev = CAL_IN_HEAP;
	sift_up(c, k);
}

/* Floyd's deletion: the hole left by id goes down along the smaller
 * children to a leaf without comparing with the last entry, which is then
 * sifted up from there.  The last entry was a leaf, so it rarely rises far,
 * and that saves a comparison (and its misprediction) per level. */
static void heap_remove(calendar *c, int32_t id)
{
	int32_t k = c->e[id].link, n = --c->nheap;
	if (k == n)
		return;
	cal_node *h = c->heap;
	for (;;) {
		int32_t l = ARITY * k + 1;
		if (l >= n)
			break;
		int32_t m = min_child(h, l, n);
		h[k] = h[m];
		c->e[h[k].id].link = k;
		k = m;
	}
	h[k] = h[n];
	sift_up(c, k);
}

/* ------------------------------------------------------------ buckets */

/* Lists are doubly linked through e[].link and e[].prev; the first entry's
 * prev names its list, so unlinking needs no list index of its own. */
static void list_push(calendar *c, int32_t id, int32_t w)
{
	int32_t h = c->head[w];
	c->e[id].prev = -2 - w;
	c->e[id].link = h;
	if (h >= 0)
		c->e[h].prev = id;
	c->head[w] = id;
}

static void list_unlink(calendar *c, int32_t id)
{
	int32_t nx = c->e[id].link, pv = c->e[id].prev;
	if (pv >= 0)
		c->e[pv].link = nx;
	else
		c->head[-2 - pv] = nx;
	if (nx >= 0)
		c->e[nx].prev = pv;
}

/* A multiplication, not a division: several times shorter a latency, and
 * just as monotone (see the top of the file). */
static inline double slot(const calendar *c, double t)
{
	return (t - c->base) * c->rwidth;
}

/* q < nb ? q : nb (so nb for NaN), without a branch: whether a key lies
 * beyond the buckets is hard to predict, and compilers turn the ternary
 * into one. */
static inline double min_nb(double q, double nb)
{
#ifdef __SSE2__
	return _mm_cvtsd_f64(_mm_min_sd(_mm_set_sd(q), _mm_set_sd(nb)));
#else
	return q < nb ? q : nb;
#endif
}

/* Put id where its key belongs. */
static void place(calendar *c, int32_t id)
{
	double q = slot(c, c->e[id].key);
	if (q < (double)c->cur)
		heap_insert(c, id);
	else
		list_push(c, id, (int32_t)min_nb(q, (double)c->nb));
}

/* Pour bucket k into the empty heap: append its ids, then heapify the heap
 * bottom-up (the order of the heap's array does not matter, see the top). */
static void pour(calendar *c, int32_t k)
{
	cal_node *h = c->heap;
	int32_t n = 0;
	c->pf = -1;   /* calendar_prefetch_step starts on the next bucket */
	for (int32_t id = c->head[k]; id >= 0; id = c->e[id].link, n++)
		h[n] = (cal_node){ c->e[id].key, id, 0 };
	c->head[k] = -1;
	c->nheap = n;
	for (int32_t i = 0; i < n; i++) {
		c->e[h[i].id].prev = CAL_IN_HEAP;
		c->e[h[i].id].link = i;
	}
	for (int32_t i = (n - 2) / ARITY; i >= 0; i--)
		sift_down(c, i);
}

/* The heap has room for every id (all of them are in it while every key is
 * infinite, as after calendar_init), but holds some 13 once there are
 * finite keys: give the pages beyond the first 64 KiB back, or they stay
 * resident at 16 bytes per id (they come back zeroed if ever touched again). */
static void heap_release(calendar *c)
{
#ifdef MADV_DONTNEED
	size_t page = 4096, keep = 65536;
	size_t bytes = sizeof(*c->heap) * (size_t)c->n;
	uintptr_t lo = ((uintptr_t)c->heap + keep + page - 1) / page * page;
	uintptr_t hi = ((uintptr_t)c->heap + bytes) / page * page;
	if (hi > lo)
		(void)madvise((void *)lo, hi - lo, MADV_DONTNEED);
#else
	(void)c;
#endif
}

/* Rebuild everything from the keys, heap left empty unless every key is
 * infinite.  The bucket width is 8 / n times the mean distance of the
 * finite keys ahead of the earliest, which in the engine's runs pours some
 * 13 keys at a time into the heap (narrower buckets keep the heap shallow,
 * wider ones mean fewer pours and rebuilds; 16 / n was measured slower,
 * 4 / n no faster), and the nb = n / 4 + 2 buckets cover twice that mean
 * distance. */
static void rebuild(calendar *c)
{
	double tmin = INFINITY, sum = 0.0;
	int32_t nfin = 0;
	for (int32_t i = 0; i < c->n; i++)
		if (c->e[i].key < tmin)
			tmin = c->e[i].key;
	for (int32_t i = 0; i < c->n; i++)
		if (c->e[i].key < INFINITY) {
			sum += c->e[i].key - tmin;
			nfin++;
		}
	double mean = nfin > 0 ? sum / nfin : 0.0;
	double width = mean > 0 ? 8.0 * mean / (double)c->n : 1.0;
	/* a subnormal width would make rwidth infinite, and q(base) NaN */
	if (!(width > 0) || !isfinite(width) || !isfinite(1.0 / width))
		width = 1.0;
	c->rwidth = 1.0 / width;
	if (c->all_heap)
		heap_release(c);
	c->nheap = 0;
	c->pf = -1;
	for (int32_t k = 0; k <= c->nb; k++)
		c->head[k] = -1;
	if (!(tmin < INFINITY)) {
		/* only infinite keys: keep them all in the heap, inserted in id
		 * order (the order matters only for NaN keys) */
		c->cur = c->nb;
		c->base = -INFINITY;   /* q = +inf < nb is false: hence the flag */
		c->all_heap = 1;
		for (int32_t i = 0; i < c->n; i++)
			heap_insert(c, i);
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

/* Pour buckets into the empty heap until it holds something (or all is
 * infinite).  When the buckets run out, every id is in the overflow: start
 * a new window from all the keys, read in array order rather than by
 * chasing the overflow list (which at large n misses the cache at each
 * step), with a width fitted to the keys as they are now. */
static void refill(calendar *c)
{
	while (c->nheap == 0) {
		while (c->cur < c->nb && c->head[c->cur] < 0)
			c->cur++;
		if (c->cur < c->nb) {
			pour(c, c->cur++);
			continue;
		}
		rebuild(c);
		if (c->all_heap)
			return;
	}
}

/* ---------------------------------------------------------------- API */

void calendar_update(calendar *c, int32_t id, double t)
{
	cal_entry *x = &c->e[id];
	if (x->prev == CAL_IN_HEAP) {
		/* fast path: stays in the near heap */
		if (c->all_heap || slot(c, t) < (double)c->cur) {
			int32_t k = x->link;
			double old = x->key;
			x->key = t;
			c->heap[k].t = t;
			if (t < old)
				sift_up(c, k);
			else
				sift_down(c, k);
			return;
		}
		heap_remove(c, id);
	} else {
		list_unlink(c, id);
	}
	x->key = t;
	if (c->all_heap && t < INFINITY) {
		/* the first finite key after an all-infinite calendar: rebuild */
		calendar_heapify(c);
		return;
	}
	if (c->all_heap)
		heap_insert(c, id);
	else
		place(c, id);
	if (c->nheap == 0)
		refill(c);
}

void calendar_set(calendar *c, int32_t id, double t)
{
	c->e[id].key = t;
}

void calendar_heapify(calendar *c)
{
	rebuild(c);
	refill(c);
}

int calendar_check(const calendar *c)
{
	int32_t seen = 0;
	for (int32_t k = 0; k < c->nheap; k++) {
		int32_t id = c->heap[k].id;
		if (id < 0 || id >= c->n)
			return -1;
		const cal_entry *x = &c->e[id];
		if (x->link != k || x->prev != CAL_IN_HEAP || c->heap[k].t != x->key)
			return -1;
		if (!c->all_heap && !(slot(c, x->key) < (double)c->cur))
			return -1;
		if (k > 0 && node_less(&c->heap[k], &c->heap[(k - 1) / ARITY]))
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
	/* the heap's top is the global minimum */
	if (c->nheap > 0)
		for (int32_t i = 0; i < c->n; i++)
			if (node_less(&(cal_node){ c->e[i].key, i, 0 }, &c->heap[0]))
				return -1;
	return 0;
}
