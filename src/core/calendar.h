/* calendar.h - the event calendar: an indexed binary min-heap of (time, id).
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
	cal_node *heap;   /* n nodes */
	int32_t *pos;     /* pos[id] = index in heap */
} calendar;

/* Allocate for n ids, every key +INFINITY; 0 or -ENOMEM. */
int calendar_init(calendar *c, int32_t n);
void calendar_done(calendar *c);
/* Set the key of id and restore heap order. */
void calendar_update(calendar *c, int32_t id, double t);
/* Rebuild heap order from scratch after setting many keys with calendar_set. */
void calendar_set(calendar *c, int32_t id, double t);
void calendar_heapify(calendar *c);
static inline int32_t calendar_top(const calendar *c) { return c->heap[0].id; }
static inline double calendar_top_time(const calendar *c) { return c->heap[0].t; }
static inline double calendar_key(const calendar *c, int32_t id) { return c->heap[c->pos[id]].t; }
/* Check heap order and index consistency (tests): 0 or -1. */
int calendar_check(const calendar *c);

#endif
