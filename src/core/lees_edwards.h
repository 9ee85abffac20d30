/* lees_edwards.h - Lees-Edwards boundary arithmetic in the unit box (pure, inline).
 *
 * Box [-1/2, 1/2)^2, L = 1.  The image box above is displaced by +off in x
 * and moves with +gamma in x; off = gamma * t (mod 1) is kept as the tilt
 * tau = gamma * t_local in [-1/2, 1/2] of the current epoch, so off = tau.
 * Sheared coordinates s = x - tau y make the system a plain torus.
 */
#ifndef GF_LEES_EDWARDS_H
#define GF_LEES_EDWARDS_H

#include <math.h>

/* Wrap a coordinate into [-1/2, 1/2). */
static inline double le_wrap1(double u)
{
	u -= floor(u + 0.5);
	if (u >= 0.5) /* round-off at the upper edge */
		u -= 1.0;
	return u;
}

/* Minimum image of a separation u in (-1, 1) on the plain torus (no
 * shear): odd in u bit for bit, so d(j, i) = -d(i, j) exactly. */
static inline double le_min_image1(double u)
{
	return u - (double)((u > 0.5) - (u < -0.5));
}

/* Wrap position and velocity of one disk into the box: crossing y = +1/2
 * re-enters at y - 1 with x - off and vx - gamma (and the reverse). */
static inline void le_wrap(double *x, double *y, double *vx, double off, double gamma)
{
	double k = floor(*y + 0.5);
	if (k != 0.0) {
		*y -= k;
		*x -= k * off;
		*vx -= k * gamma;
		if (*y >= 0.5) { *y -= 1.0; *x -= off; *vx -= gamma; }
	}
	*x = le_wrap1(*x);
}

/* Minimum-image separation d = r_j - r_i and relative velocity w = v_j - v_i
 * (both already in the lab frame at one time) for a pair whose true
 * separation is known to be below 1/2 in y and in sheared x: shifts j by one
 * image in y when needed (with its x offset and velocity jump), then wraps
 * the sheared-frame x separation. */
static inline void le_min_image(double *dx, double *dy, double *dvx, double tau, double gamma)
{
	if (*dy > 0.5) {
		*dy -= 1.0; *dx -= tau; *dvx -= gamma;
	} else if (*dy < -0.5) {
		*dy += 1.0; *dx += tau; *dvx += gamma;
	}
	double ds = *dx - tau * *dy;
	if (ds > 0.5)
		*dx -= 1.0;
	else if (ds < -0.5)
		*dx += 1.0;
}

/* A disk at (x, y) with lab velocity vx, at tilt tau, against a point c
 * that moves with the flow (co-moving: its sheared coordinate s_c = x_c -
 * tau y_c stays, its lab x velocity is gamma y_c): the lab separation
 * (px, py) = r - c of the nearest image of c, and the x velocity of r
 * relative to that image, wx = vx - gamma (y - py) (the image's height is
 * y - py).  So r(t) - c(t) = (px + wx u, py + vy u) after a time u: the
 * neighbour lists' shells under shear (engine_nlist.c). */
static inline void le_comoving(double x, double y, double vx, double s_c, double y_c, double tau,
			       double gamma, double *px, double *py, double *wx)
{
	double dy = le_min_image1(y - y_c), ds = x - tau * y - s_c;
	ds -= floor(ds + 0.5);
	*px = ds + tau * dy;
	*py = dy;
	*wx = vx - gamma * (y - dy);
}

#endif
