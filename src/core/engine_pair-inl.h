/* engine_pair-inl.h - a pair's separation, nearest image and contact time.
 *
 * Shared by the prediction (engine_predict-inl.h, included by engine.c) and
 * the queries that check it (engine_query.c: the closest pair, the brute
 * force), so both compute the same contact time bit for bit.
 */
#ifndef GF_ENGINE_PAIR_INL_H
#define GF_ENGINE_PAIR_INL_H

#include <math.h>
#include "engine_impl.h"

#define OVERLAP_TOL 2e-9           /* relative in d^2: d < sigma (1 - 1e-9) is an error */

/* Collision time of the pair (i, j) after t_now for the image given by the
 * separation (dx, dy) and relative velocity (wx, wy) at t_now. */
static inline double contact_time(gf_engine *e, double dx, double dy, double wx, double wy,
				  double t_now, int32_t i, int32_t j)
{
	double b = dx * wx + dy * wy;
	if (b >= 0.0)
		return INFINITY;
	double c = dx * dx + dy * dy - e->sigma2;
	if (c < 0.0) {
		if (c < -OVERLAP_TOL * e->sigma2)
			engine_fail(e, GF_EOVERLAP,
			            "disks %d and %d overlap: distance %.12g sigma at t = %.12g (collision %llu)",
			            e->d[i].id, e->d[j].id, sqrt(dx * dx + dy * dy) / e->sigma,
			            engine_abs_time(e, t_now),
			            (unsigned long long)e->ncollisions);
		return t_now;
	}
	double a = wx * wx + wy * wy;
	double D = b * b - a * c;
	if (D <= 0.0)
		return INFINITY;
	return t_now + c / (-b + sqrt(D));
}

static inline void pair_at(const gf_pos *di, const gf_pos *dj, double t_now,
			   double *dx, double *dy, double *wx, double *wy)
{
	double ti = t_now - di->t, tj = t_now - dj->t;
	*dx = (dj->x + dj->vx * tj) - (di->x + di->vx * ti);
	*dy = (dj->y + dj->vy * tj) - (di->y + di->vy * ti);
	*wx = dj->vx - di->vx;
	*wy = dj->vy - di->vy;
}

/* Small mode: the image of j nearest to i (separation and relative velocity). */
static void nearest_image(const gf_engine *e, double tau, double *dx, double *dy, double *wx)
{
	double k = floor(*dy + 0.5);
	*dy -= k;
	*dx -= k * tau;
	*wx -= k * e->gamma;
	*dx -= floor(*dx + 0.5);
	double best = (*dx) * (*dx) + (*dy) * (*dy);
	double bx = *dx, by = *dy, bw = *wx;
	for (int my = -1; my <= 1; my++)
		for (int mx = -1; mx <= 1; mx++) {
			double ex = *dx + mx + my * tau, ey = *dy + my;
			double r = ex * ex + ey * ey;
			if (r < best) { best = r; bx = ex; by = ey; bw = *wx + my * e->gamma; }
		}
	*dx = bx; *dy = by; *wx = bw;
}

#endif
