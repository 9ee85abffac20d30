/* calendar.c - the event calendar: a small 4-ary heap for the near future and
 * unsorted time buckets beyond it (after Paul, J. Comput. Phys. 221, 615, 2007).
 *
 * Invariants, with q(t) = (t - base) / width (monotone in t in floating
 * point, so no round-off can reorder two keys):
 * - every id is in exactly one place: the near heap (q < cur), bucket
 *   floor(q) (cur <= q < nb), or the overflow list (q >= nb, or infinite);
 * - so every key outside the heap is at least as late as every key in it,
 *   and the heap's top is the global minimum in (time, id) order whenever
 *   the heap is not empty; when it is, the next non-empty bucket is poured.
 * Pop order is therefore a function of the keys alone, whatever base and
 * width are (a calendar rebuilt from saved keys pops in the same order).
 */
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include "calendar.h"

#define ARITY 4
enum { WHERE_HEAP = -1, WHERE_OVERFLOW = -2 };

static inline int node_less(const cal_node *a, const cal_node *b)
{
	return a->t < b->t || (a->t == b->t && a->id < b->id);
}

int calendar_init(calendar *c, int32_t n)
{
	c->n = n;
	c->nheap = 0;
	c->heap = malloc(sizeof(*c->heap) * (size_t)n);
	c->pos = malloc(sizeof(*c->pos) * (size_t)n);
	c->key = malloc(sizeof(*c->key) * (size_t)n);
	c->where = malloc(sizeof(*c->where) * (size_t)n);
	c->next = malloc(sizeof(*c->next) * (size_t)n);
	c->prev = malloc(sizeof(*c->prev) * (size_t)n);
	c->nb = n / 4 + 2;
	c->bucket = malloc(sizeof(*c->bucket) * (size_t)c->nb);
	if (!c->heap || !c->pos || !c->key || !c->where || !c->next || !c->prev || !c->bucket) {
		calendar_done(c);
		return -ENOMEM;
	}
	for (int32_t i = 0; i < n; i++)
		c->key[i] = INFINITY;
	c->base = 0.0;
	c->width = 1.0;
	calendar_heapify(c);
	return 0;
}

void calendar_done(calendar *c)
{
	free(c->heap);
	free(c->pos);
	free(c->key);
	free(c->where);
	free(c->next);
	free(c->prev);
	free(c->bucket);
	*c = (calendar){ 0 };
}

/* ---------------------------------------------------------- near heap */

static void sift_up(calendar *c, int32_t k)
{
	cal_node x = c->heap[k];
	while (k > 0) {
		int32_t p = (k - 1) / ARITY;
		if (!node_less(&x, &c->heap[p]))
			break;
		c->heap[k] = c->heap[p];
		c->pos[c->heap[k].id] = k;
		k = p;
	}
	c->heap[k] = x;
	c->pos[x.id] = k;
}

static void sift_down(calendar *c, int32_t k)
{
	cal_node x = c->heap[k];
	int32_t n = c->nheap;
	for (;;) {
		int32_t l = ARITY * k + 1;
		if (l >= n)
			break;
		int32_t m = l, end = l + ARITY < n ? l + ARITY : n;
		for (int32_t q = l + 1; q < end; q++)
			if (node_less(&c->heap[q], &c->heap[m]))
				m = q;
		if (!node_less(&c->heap[m], &x))
			break;
		c->heap[k] = c->heap[m];
		c->pos[c->heap[k].id] = k;
		k = m;
	}
	c->heap[k] = x;
	c->pos[x.id] = k;
}

static void heap_insert(calendar *c, int32_t id)
{
	int32_t k = c->nheap++;
	c->heap[k] = (cal_node){ c->key[id], id, 0 };
	c->where[id] = WHERE_HEAP;
	sift_up(c, k);
}

static void heap_remove(calendar *c, int32_t id)
{
	int32_t k = c->pos[id], last = --c->nheap;
	if (k == last)
		return;
	c->heap[k] = c->heap[last];
	c->pos[c->heap[k].id] = k;
	if (k > 0 && node_less(&c->heap[k], &c->heap[(k - 1) / ARITY]))
		sift_up(c, k);
	else
		sift_down(c, k);
}

/* ------------------------------------------------------------ buckets */

static inline int32_t *list_head(calendar *c, int32_t w)
{
	return w == WHERE_OVERFLOW ? &c->overflow : &c->bucket[w];
}

static void list_push(calendar *c, int32_t id, int32_t w)
{
	int32_t *h = list_head(c, w);
	c->where[id] = w;
	c->prev[id] = -1;
	c->next[id] = *h;
	if (*h >= 0)
		c->prev[*h] = id;
	*h = id;
}

static void list_unlink(calendar *c, int32_t id)
{
	int32_t w = c->where[id];
	if (c->prev[id] >= 0)
		c->next[c->prev[id]] = c->next[id];
	else
		*list_head(c, w) = c->next[id];
	if (c->next[id] >= 0)
		c->prev[c->next[id]] = c->prev[id];
}

static inline double slot(const calendar *c, double t)
{
	return (t - c->base) / c->width;
}

/* Put id where its key belongs. */
static void place(calendar *c, int32_t id)
{
	double q = slot(c, c->key[id]);
	if (q < (double)c->cur)
		heap_insert(c, id);
	else if (q < (double)c->nb)
		list_push(c, id, (int32_t)q);
	else
		list_push(c, id, WHERE_OVERFLOW);
}

/* Pour buckets into the empty heap until it holds something (or all is
 * infinite); re-bucket the overflow when the buckets run out. */
static void refill(calendar *c)
{
	while (c->nheap == 0) {
		while (c->cur < c->nb && c->bucket[c->cur] < 0)
			c->cur++;
		if (c->cur < c->nb) {
			int32_t k = c->cur++;
			for (int32_t id = c->bucket[k], nx; id >= 0; id = nx) {
				nx = c->next[id];
				heap_insert(c, id);
			}
			c->bucket[k] = -1;
			continue;
		}
		/* buckets exhausted: start a new window at the overflow's minimum */
		double tmin = INFINITY;
		for (int32_t id = c->overflow; id >= 0; id = c->next[id])
			if (c->key[id] < tmin)
				tmin = c->key[id];
		if (!(tmin < INFINITY)) {
			/* only infinite keys: keep them all in the heap */
			c->cur = c->nb;
			c->base = -INFINITY;   /* q = +inf < nb is false: hence the flag below */
			c->all_heap = 1;
			for (int32_t id = c->overflow, nx; id >= 0; id = nx) {
				nx = c->next[id];
				heap_insert(c, id);
			}
			c->overflow = -1;
			return;
		}
		c->base = tmin;
		c->cur = 0;
		int32_t list = c->overflow;
		c->overflow = -1;
		for (int32_t id = list, nx; id >= 0; id = nx) {
			nx = c->next[id];
			place(c, id);
		}
	}
}

/* ---------------------------------------------------------------- API */

void calendar_update(calendar *c, int32_t id, double t)
{
	if (c->where[id] == WHERE_HEAP) {
		/* fast path: stays in the near heap */
		if (c->all_heap || slot(c, t) < (double)c->cur) {
			int32_t k = c->pos[id];
			double old = c->key[id];
			c->key[id] = t;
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
	c->key[id] = t;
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
	c->key[id] = t;
}

/* Rebuild everything from the keys: the bucket width is chosen so that the
 * near heap holds a few dozen events (32 times the mean spacing of the
 * finite keys ahead of the earliest), and the buckets cover about twice the
 * mean distance of the keys ahead. */
void calendar_heapify(calendar *c)
{
	double tmin = INFINITY, sum = 0.0;
	int32_t nfin = 0;
	for (int32_t i = 0; i < c->n; i++)
		if (c->key[i] < tmin)
			tmin = c->key[i];
	for (int32_t i = 0; i < c->n; i++)
		if (c->key[i] < INFINITY) {
			sum += c->key[i] - tmin;
			nfin++;
		}
	double mean = nfin > 0 ? sum / nfin : 0.0;
	c->width = mean > 0 ? 16.0 * mean / (double)c->n : 1.0;
	if (!(c->width > 0) || !isfinite(c->width))
		c->width = 1.0;
	c->base = tmin < INFINITY ? tmin : 0.0;
	c->cur = 0;
	c->all_heap = 0;
	c->nheap = 0;
	c->overflow = -1;
	for (int32_t k = 0; k < c->nb; k++)
		c->bucket[k] = -1;
	/* place in id order: list order within buckets never affects pop order */
	for (int32_t i = c->n - 1; i >= 0; i--)
		place(c, i);
	refill(c);
}

int calendar_check(const calendar *c)
{
	int32_t seen = 0;
	for (int32_t k = 0; k < c->nheap; k++) {
		int32_t id = c->heap[k].id;
		if (c->pos[id] != k || c->where[id] != WHERE_HEAP || c->heap[k].t != c->key[id])
			return -1;
		if (!c->all_heap && !(slot(c, c->key[id]) < (double)c->cur))
			return -1;
		if (k > 0 && node_less(&c->heap[k], &c->heap[(k - 1) / ARITY]))
			return -1;
		seen++;
	}
	for (int32_t w = -1; w < c->nb; w++) {
		int32_t head = w < 0 ? c->overflow : c->bucket[w];
		for (int32_t id = head; id >= 0; id = c->next[id]) {
			double q = slot(c, c->key[id]);
			if (c->where[id] != (w < 0 ? WHERE_OVERFLOW : w) || q < (double)c->cur)
				return -1;
			if (w >= 0 && (int32_t)q != w)
				return -1;
			seen++;
		}
	}
	if (seen != c->n)
		return -1;
	/* the heap's top is the global minimum */
	if (c->nheap > 0)
		for (int32_t i = 0; i < c->n; i++)
			if (node_less(&(cal_node){ c->key[i], i, 0 }, &c->heap[0]))
				return -1;
	return 0;
}
