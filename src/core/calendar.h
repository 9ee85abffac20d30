/* calendar.h - the event calendar: a sorted near-future run plus time buckets, keyed (time, id).
 *
 * One entry per id (each disk's single pending event, plus global events).
 * Ties in time are broken by the smaller id, so the order of events is a
 * function of the keys alone and a calendar rebuilt from saved keys pops
 * in exactly the same order.
 *
 * Keys: any double.  +inf means "no event" (popped only when every key is
 * infinite or NaN).  A NaN key never comes before a finite one.  A key of
 * -inf (never made by the engine) is stored as -DBL_MAX by calendar_set
 * and calendar_update (calendar_key then reads -DBL_MAX): it comes before
 * every finite key above -DBL_MAX, and ties by id with any other -inf or
 * -DBL_MAX key (taken as it is, an earliest key of -inf made the bucket
 * slots of every key infinite or NaN and the rebuild loop for ever).
 */
#ifndef GF_CALENDAR_H
#define GF_CALENDAR_H

#include <stdint.h>
#ifdef __SSE2__
#include <emmintrin.h>
#endif

typedef struct cal_node { double t; int32_t id; int32_t pad; } cal_node;

/* Free slots on either side of the near run after a pour or a rebuild. */
enum { CAL_GAP = 16 };

/* Everything the calendar keeps per id, in one 16-byte record so that an
 * update touches one cache line per id (separate arrays cost one line each
 * at large n).  Where the id is, from prev:
 * - prev == CAL_IN_HEAP: in the near run (found there by its key), link unused;
 * - prev <= -2: first in list -2 - prev (a bucket, or the overflow at nb),
 *   link = the next id in the list, -1 at its end;
 * - prev >= 0: in a list after id prev, link = the next id, -1 at the end. */
enum { CAL_IN_HEAP = -1 };
typedef struct cal_entry { double key; int32_t link; int32_t prev; } cal_entry;

/* A prefetch walk along one bucket's list (calendar_prefetch_step): id the
 * entry reached, -1 before the head, -2 past the end. */
typedef struct cal_walk { int32_t b, id; } cal_walk;

typedef struct calendar {
	int32_t n;        /* ids 0..n-1, all always present */
	cal_entry *e;     /* e[id]; e[-1] a dummy */
	cal_entry *e_mem; /* the allocation: e - 1 */
	/* near future: run[lo..hi) sorted by (key, id), room for n + 2 CAL_GAP */
	cal_node *run;
	int32_t lo, hi;
	/* later: buckets of width 1 / rwidth from `base`, then the overflow */
	int32_t *head;    /* list heads: buckets 0..nb-1, then the overflow at nb */
	int32_t nb, cur;  /* buckets below cur have been poured into the run */
	int all_heap;     /* every key infinite: all of them in the run */
	cal_walk pw[2];   /* calendar_prefetch_step's walks along buckets cur and cur + 1 */
	int32_t ahead;    /* buckets are poured while the run holds fewer (1: when it is
	                     empty; calendar_set_ahead) */
	double base, rwidth;
} calendar;

/* Allocate for n ids, every key +INFINITY; 0 or -ENOMEM. */
int calendar_init(calendar *c, int32_t n);
/* Keep at least k entries in the near run while buckets are left (k >= 1;
 * 1, the default, pours a bucket only into the empty run): the ids of the
 * next k events are then known for prefetching (calendar_next).  The pop
 * order is the same for every k. */
void calendar_set_ahead(calendar *c, int32_t k);
void calendar_done(calendar *c);
/* calendar.c: calendar_update's other cases; pour buckets into the empty run. */
void calendar_update_slow(calendar *c, int32_t id, double t);
void calendar_refill(calendar *c);

/* Where key t belongs: bucket floor(q) if cur <= q < nb (calendar.c, top). */
static inline double cal_slot(const calendar *c, double t)
{
	return (t - c->base) * c->rwidth;
}

/* q < nb ? q : nb (so nb for NaN), without a branch: whether a key lies
 * beyond the buckets is hard to predict, and compilers turn the ternary
 * into one. */
static inline double cal_min_nb(double q, double nb)
{
#ifdef __SSE2__
	return _mm_cvtsd_f64(_mm_min_sd(_mm_set_sd(q), _mm_set_sd(nb)));
#else
	return q < nb ? q : nb;
#endif
}

/* Lists are doubly linked through e[].link and e[].prev; the first entry's
 * prev names its list, so unlinking needs no list index of its own. */
static inline void cal_list_push(calendar *c, int32_t id, int32_t w)
{
	int32_t h = c->head[w];
	c->e[id].prev = -2 - w;
	c->e[id].link = h;
	c->e[h].prev = id;   /* the dummy e[-1] if the list was empty */
	c->head[w] = id;
}

static inline void cal_list_unlink(calendar *c, int32_t id)
{
	int32_t nx = c->e[id].link, pv = c->e[id].prev;
	if (pv >= 0)
		c->e[pv].link = nx;
	else
		c->head[-2 - pv] = nx;
	c->e[nx].prev = pv;   /* the dummy e[-1] at the end */
}

/* Set the key of id and restore the order.  Inline, the two usual cases of
 * the engine: a key that goes to a bucket or the overflow from the run's
 * first place (the event just popped) or from a list (a partner).  The
 * test q >= cur fails for a NaN key and in all_heap mode (base is NaN). */
static inline void calendar_update(calendar *c, int32_t id, double t)
{
	cal_entry *x = &c->e[id];
	double q = cal_slot(c, t);
	if (q >= (double)c->cur) {
		if (x->prev != CAL_IN_HEAP)
			cal_list_unlink(c, id);
		else if (c->run[c->lo].id == id)
			c->lo++;
		else {
			calendar_update_slow(c, id, t);
			return;
		}
		x->key = t;
		cal_list_push(c, id, (int32_t)cal_min_nb(q, (double)c->nb));
		if (c->hi - c->lo < c->ahead)
			calendar_refill(c);
		return;
	}
	calendar_update_slow(c, id, t);
}

/* Set a key without ordering (then calendar_heapify, before any other call),
 * and rebuild the whole structure from the keys. */
void calendar_set(calendar *c, int32_t id, double t);
void calendar_heapify(calendar *c);
static inline int32_t calendar_top(const calendar *c) { return c->run[c->lo].id; }
static inline double calendar_top_time(const calendar *c) { return c->run[c->lo].t; }
static inline double calendar_key(const calendar *c, int32_t id) { return c->e[id].key; }
/* The ids most likely to be popped after the top: the k-th in the near run
 * (k = 1 the second; unless keys change before), or -1 if the run is
 * shorter.  Only a hint for prefetching. */
static inline int32_t calendar_next(const calendar *c, int32_t k)
{
	return c->hi - c->lo > k ? c->run[c->lo + k].id : -1;
}
/* One step of two prefetch walks along the next two buckets' lists, for
 * large n: pouring a bucket follows its list from id to id, a chain of
 * cache misses when nothing is cached.  Called once per event, each walk
 * reads the entry its previous step prefetched and prefetches the next;
 * the walk on bucket cur + 1 becomes the one on cur when cur is poured, so
 * each bucket is walked for two pours' time (as many events as keys
 * poured, on average: one walk would barely keep up).  Only a hint: a walk
 * may follow a list that changed meanwhile (any id it meets is in range). */
static inline void cal_walk_step(calendar *c, cal_walk *w)
{
	if (w->id == -2)
		return;
	int32_t nx = w->id >= 0 ? c->e[w->id].link : w->b < c->nb ? c->head[w->b] : -1;
	if (nx < 0 || nx >= c->n) {
		w->id = -2;
		return;
	}
	w->id = nx;
	__builtin_prefetch(&c->e[nx]);
}

static inline void calendar_prefetch_step(calendar *c)
{
	if (c->pw[0].b != c->cur) {
		c->pw[0] = c->pw[1].b == c->cur ? c->pw[1] : (cal_walk){ c->cur, -1 };
		c->pw[1] = (cal_walk){ c->cur + 1, -1 };
	}
	cal_walk_step(c, &c->pw[0]);
	cal_walk_step(c, &c->pw[1]);
}
/* Check the run's order and index consistency (tests): 0 or -1. */
int calendar_check(const calendar *c);

#endif
