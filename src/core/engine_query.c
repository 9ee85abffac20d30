/* engine_query.c - what the engine tells about its state, without changing it.
 *
 * Counters and clock, positions and velocities by identity, the kinetic
 * sums, momentum and energy, the closest pair, and the brute-force next
 * collision the tests check the calendar against (all pairs and images,
 * independent of the cells).
 */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "engine_impl.h"
#include "engine_cells-inl.h"
#include "engine_pair-inl.h"
#include "lees_edwards.h"
#include "vec4.h"

const char *gf_engine_error(const gf_engine *e) { return e->err; }
int64_t gf_engine_n(const gf_engine *e) { return e->n; }
double gf_engine_sigma(const gf_engine *e) { return e->sigma; }
double gf_engine_time(const gf_engine *e) { return engine_abs_time(e, e->now); }
double gf_engine_time_origin(const gf_engine *e) { return e->abs0; }
uint64_t gf_engine_collisions(const gf_engine *e) { return e->ncollisions; }
uint64_t gf_engine_events(const gf_engine *e) { return e->nevents; }
double gf_engine_next_time(const gf_engine *e)
{
	double t = calendar_top_time(&e->cal);
	return t < INFINITY ? engine_abs_time(e, t) : t;
}
uint64_t gf_engine_tc_count(const gf_engine *e) { return e->ntc; }
int gf_engine_small_mode(const gf_engine *e) { return e->small; }

double gf_engine_le_offset(const gf_engine *e)
{
	return le_wrap1(tau_at(e, e->now));
}

double gf_engine_last_collision(const gf_engine *e, int64_t *ret_i, int64_t *ret_j)
{
	*ret_i = e->last_i;
	*ret_j = e->last_j;
	return e->last_t;
}

void gf_engine_state(const gf_engine *e, double *xy, double *v)
{
	double tau = tau_at(e, e->now);
	for (int32_t i = 0; i < e->n; i++) {
		const gf_pos *d = &e->p[i];
		double u = e->now - d->t;
		double x = d->x + d->vx * u, y = d->y + d->vy * u, vx = d->vx;
		le_wrap(&x, &y, &vx, tau, e->gamma);
		int32_t k = e->d[i].id;
		if (xy) { xy[2 * k] = x; xy[2 * k + 1] = y; }
		if (v) { v[2 * k] = vx; v[2 * k + 1] = d->vy; }
	}
}

/* gf_engine_state's y and v_x only, each bitwise the same (le_wrap's y and
 * v_x, on four disks at a time: where k = floor(y + 1/2) is 0 the lane
 * keeps its values, as le_wrap's branch does): the series tick's velocity
 * profile needs nothing else, and half the stores, no x wrap and four
 * disks at a time are half the copy's cost (docs/benchmarks-engine.md
 * section 4). */
void gf_engine_profile(const gf_engine *e, double *restrict y, double *restrict vx)
{
	const gf_pos *p = e->p;
	const gf_disk *d = e->d;
	const double now = e->now, g = e->gamma;
	const v4d half = { 0.5, 0.5, 0.5, 0.5 }, one = { 1.0, 1.0, 1.0, 1.0 }, zero = { 0, 0, 0, 0 };
	int32_t i = 0, n = e->n;
	/* y, vx, vy, t next to each other in the record (engine_impl.h): each
	 * disk's four in one load, then a 4 x 4 transpose */
	const int packed = offsetof(gf_pos, vx) == offsetof(gf_pos, y) + sizeof(double) &&
			   offsetof(gf_pos, vy) == offsetof(gf_pos, y) + 2 * sizeof(double) &&
			   offsetof(gf_pos, t) == offsetof(gf_pos, y) + 3 * sizeof(double);
	for (; i + 4 <= n; i += 4) {
		const gf_pos *q = p + i;
		v4d py, v, vy, t;
		if (packed) {
			v4d r0, r1, r2, r3;
			memcpy(&r0, &q[0].y, sizeof(r0));
			memcpy(&r1, &q[1].y, sizeof(r1));
			memcpy(&r2, &q[2].y, sizeof(r2));
			memcpy(&r3, &q[3].y, sizeof(r3));
			v4d a = SHUF4(r0, r1, 0, 4, 2, 6);   /* y0 y1 vy0 vy1 */
			v4d b = SHUF4(r0, r1, 1, 5, 3, 7);   /* vx0 vx1 t0 t1 */
			v4d c = SHUF4(r2, r3, 0, 4, 2, 6);
			v4d d2 = SHUF4(r2, r3, 1, 5, 3, 7);
			py = SHUF4(a, c, 0, 1, 4, 5);
			vy = SHUF4(a, c, 2, 3, 6, 7);
			v = SHUF4(b, d2, 0, 1, 4, 5);
			t = SHUF4(b, d2, 2, 3, 6, 7);
		} else {
			py = (v4d){ q[0].y, q[1].y, q[2].y, q[3].y };
			v = (v4d){ q[0].vx, q[1].vx, q[2].vx, q[3].vx };
			vy = (v4d){ q[0].vy, q[1].vy, q[2].vy, q[3].vy };
			t = (v4d){ q[0].t, q[1].t, q[2].t, q[3].t };
		}
		v4d yy = py + vy * (now - t);
		v4d k = floor4(yy + half);
		v4l wrap = k != zero;
		yy = sel4(wrap, yy - k, yy);
		v = sel4(wrap, v - k * g, v);
		v4l up = wrap & (yy >= half);   /* round-off at the upper edge */
		yy = sel4(up, yy - one, yy);
		v = sel4(up, v - g, v);
		for (int l = 0; l < 4; l++) {
			int32_t k2 = d[i + l].id;
			y[k2] = yy[l];
			vx[k2] = v[l];
		}
	}
	double tau = tau_at(e, now);
	for (; i < n; i++) {
		const gf_pos *q = &p[i];
		double x = q->x, yy = q->y + q->vy * (now - q->t), v = q->vx;
		le_wrap(&x, &yy, &v, tau, g);
		int32_t k = d[i].id;
		y[k] = yy;
		vx[k] = v;
	}
}

void gf_engine_kinetic(const gf_engine *e, double s[3])
{
	double g = e->gamma, t = e->now;
	s[0] = e->sA2 - 2.0 * g * t * e->sAB + g * g * t * t * e->sB2;
	s[1] = e->sAB - g * t * e->sB2;
	s[2] = e->sB2;
}

void gf_engine_momentum(const gf_engine *e, double p[2])
{
	double px = 0, py = 0;
	for (int32_t i = 0; i < e->n; i++) {
		const gf_pos *d = &e->p[i];
		double y = d->y + d->vy * (e->now - d->t);
		px += d->vx - e->gamma * y;
		py += d->vy;
	}
	p[0] = px;
	p[1] = py;
}

double gf_engine_kinetic_energy(const gf_engine *e)
{
	double k = 0;
	for (int32_t i = 0; i < e->n; i++) {
		const gf_pos *d = &e->p[i];
		double y = d->y + d->vy * (e->now - d->t);
		double cx = d->vx - e->gamma * y;
		k += 0.5 * (cx * cx + d->vy * d->vy);
	}
	return k;
}

/* Smallest pair distance over all pairs and images, in sigma: all pairs in
 * small mode, else the 3x3 cell neighbourhoods (exact whenever the closest
 * pair is nearer than a cell, which includes every overlap). */
double engine_min_distance(const gf_engine *e)
{
	double tau = tau_at(e, e->now), best = INFINITY;
	for (int32_t i = 0; i < e->n; i++) {
		const gf_pos *di = &e->p[i];
		if (e->small) {
			for (int32_t j = i + 1; j < e->n; j++) {
				double dx, dy, wx, wy;
				pair_at(di, &e->p[j], e->now, &dx, &dy, &wx, &wy);
				nearest_image(e, tau, &dx, &dy, &wx);
				best = fmin(best, dx * dx + dy * dy);
			}
			continue;
		}
		int32_t nb[9];
		neighbour_cells(e, e->d[i].cell, nb);
		for (int k = 0; k < 9; k++)
			for (int32_t q = 0; q < e->cnt[nb[k]]; q++) {
				int32_t j = e->cellv[(size_t)nb[k] * e->ccap + q];
				if (j <= i)
					continue;
				double dx, dy, wx, wy;
				pair_at(di, &e->p[j], e->now, &dx, &dy, &wx, &wy);
				le_min_image(&dx, &dy, &wx, tau, e->gamma);
				best = fmin(best, dx * dx + dy * dy);
			}
	}
	return sqrt(best) / e->sigma;
}

double gf_engine_min_distance(const gf_engine *e)
{
	return engine_min_distance(e);
}

/* Independent of the cells and the calendar: all pairs, every image within
 * R boxes of the nearest one, R grown until no image further out could be
 * reached before the earliest collision found (relative speeds bounded by
 * twice the fastest disk plus the image velocities). */
double gf_engine_bruteforce_next(const gf_engine *e, int64_t *ret_i, int64_t *ret_j)
{
	double tau = tau_at(e, e->now), best = INFINITY, vmax = 0.0;
	int64_t bi = -1, bj = -1;
	gf_engine *m = (gf_engine *)e; /* contact_time may only record an overlap */
	for (int32_t k = 0; k < e->n; k++)
		vmax = fmax(vmax, hypot(e->p[k].vx, e->p[k].vy));
	for (int R = 1; R <= 64; R++) {
		best = INFINITY;
		for (int32_t i = 0; i < e->n; i++)
			for (int32_t j = i + 1; j < e->n; j++) {
				double dx, dy, wx, wy;
				pair_at(&e->p[i], &e->p[j], e->now, &dx, &dy, &wx, &wy);
				double k = floor(dy + 0.5);
				dy -= k; dx -= k * tau; wx -= k * e->gamma;
				dx -= floor(dx + 0.5);
				for (int my = -R; my <= R; my++)
					for (int mx = -R; mx <= R; mx++) {
						double t = contact_time(m, dx + mx + my * tau, dy + my,
									wx + my * e->gamma, wy, e->now, i, j);
						if (t < best) { best = t; bi = i; bj = j; }
					}
			}
		double dt = best - e->now;
		/* images beyond ring R start at least 0.8 (R + 1) - 0.71 away */
		if (dt < INFINITY && e->gamma * dt < 0.8 &&
		    (2.0 * vmax + (R + 1) * e->gamma) * dt + e->sigma < 0.8 * (R + 1) - 0.71)
			break;
	}
	*ret_i = bi >= 0 ? e->d[bi].id : -1;
	*ret_j = bj >= 0 ? e->d[bj].id : -1;
	if (*ret_i > *ret_j) { int64_t t = *ret_i; *ret_i = *ret_j; *ret_j = t; }
	return best < INFINITY ? engine_abs_time(e, best) : INFINITY;
}

void gf_engine_raw(const gf_engine *e, double *xy, double *v, double *t_abs)
{
	for (int32_t i = 0; i < e->n; i++) {
		const gf_pos *d = &e->p[i];
		int32_t k = e->d[i].id;
		if (xy) { xy[2 * k] = d->x; xy[2 * k + 1] = d->y; }
		if (v) { v[2 * k] = d->vx; v[2 * k + 1] = d->vy; }
		if (t_abs) t_abs[k] = engine_abs_time(e, d->t);
	}
}
