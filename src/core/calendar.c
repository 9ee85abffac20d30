/* calendar.c - indexed binary min-heap of (time, id) with id tie-break. */
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include "calendar.h"

static inline int node_less(const cal_node *a, const cal_node *b)
{
	return a->t < b->t || (a->t == b->t && a->id < b->id);
}

int calendar_init(calendar *c, int32_t n)
{
	c->n = n;
	c->heap = malloc(sizeof(*c->heap) * (size_t)n);
	c->pos = malloc(sizeof(*c->pos) * (size_t)n);
	if (!c->heap || !c->pos) {
		calendar_done(c);
		return -ENOMEM;
	}
	for (int32_t i = 0; i < n; i++) {
		c->heap[i] = (cal_node){ INFINITY, i, 0 };
		c->pos[i] = i;
	}
	return 0;
}

void calendar_done(calendar *c)
{
	free(c->heap);
	free(c->pos);
	c->heap = NULL;
	c->pos = NULL;
	c->n = 0;
}

static void sift_up(calendar *c, int32_t k)
{
	cal_node x = c->heap[k];
	while (k > 0) {
		int32_t p = (k - 1) >> 1;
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
	int32_t n = c->n;
	for (;;) {
		int32_t l = 2 * k + 1;
		if (l >= n)
			break;
		int32_t r = l + 1;
		int32_t m = (r < n && node_less(&c->heap[r], &c->heap[l])) ? r : l;
		if (!node_less(&c->heap[m], &x))
			break;
		c->heap[k] = c->heap[m];
		c->pos[c->heap[k].id] = k;
		k = m;
	}
	c->heap[k] = x;
	c->pos[x.id] = k;
}

void calendar_update(calendar *c, int32_t id, double t)
{
	int32_t k = c->pos[id];
	double old = c->heap[k].t;
	c->heap[k].t = t;
	if (t < old)
		sift_up(c, k);
	else
		sift_down(c, k);
}

void calendar_set(calendar *c, int32_t id, double t)
{
	c->heap[c->pos[id]].t = t;
}

void calendar_heapify(calendar *c)
{
	for (int32_t k = c->n / 2 - 1; k >= 0; k--)
		sift_down(c, k);
}

int calendar_check(const calendar *c)
{
	for (int32_t k = 0; k < c->n; k++) {
		if (c->pos[c->heap[k].id] != k)
			return -1;
		if (k > 0 && node_less(&c->heap[k], &c->heap[(k - 1) >> 1]))
			return -1;
	}
	return 0;
}
