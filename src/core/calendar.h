/* calendar.h - the event calendar: a near-future heap plus time buckets, keyed (time, id).
 *
 * One entry per id (each disk's single pending event, plus global events).
 * Ties in time are broken by the smaller id, so the order of events is a
 * function of the keys alone and a calendar rebuilt from saved keys pops
 * in exactly the same order.
 */
#ifndef GF_CALENDAR_H
#define GF_CALENDAR_H

#include <stdint.h>

typedef struct cal_node { double t; int32_t id; int32_t pad; } cal_node;

typedef struct calendar {
	int32_t n;        /* ids 0..n-1, all always present */
	double *key;      /* key[id] */
	/* near future: 4-ary heap */
	cal_node *heap;
	int32_t nheap;
	int32_t *pos;     /* pos[id] = index in heap, when where[id] == -1 */
	/* later: buckets of width `width` from `base`, then the overflow list */
	int32_t *where;   /* -1 heap, -2 overflow, else bucket index */
	int32_t *next, *prev;
	int32_t *bucket;  /* heads, nb of them */
	int32_t nb, cur;  /* buckets below cur have been poured into the heap */
	int32_t overflow;
	int all_heap;     /* every key infinite: all of them in the heap */
	double base, width;
} calendar;

/* Allocate for n ids, every key +INFINITY; 0 or -ENOMEM. */
int calendar_init(calendar *c, int32_t n);
void calendar_done(calendar *c);
/* Set the key of id and restore heap order. */
void calendar_update(calendar *c, int32_t id, double t);
/* Set a key without ordering (then calendar_heapify), and rebuild the whole
 * structure from the keys. */
void calendar_set(calendar *c, int32_t id, double t);
void calendar_heapify(calendar *c);
static inline int32_t calendar_top(const calendar *c) { return c->heap[0].id; }
static inline double calendar_top_time(const calendar *c) { return c->heap[0].t; }
static inline double calendar_key(const calendar *c, int32_t id) { return c->key[id]; }
/* Check heap order and index consistency (tests): 0 or -1. */
int calendar_check(const calendar *c);

#endif
