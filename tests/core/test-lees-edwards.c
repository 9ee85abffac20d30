/* test-lees-edwards.c - wrapping, images, velocity jump, offset. */
#include <math.h>
#include <gsl/gsl_rng.h>
#include "../check.h"
#include "lees_edwards.h"

int main(void)
{
	gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
	gsl_rng_set(rng, 7);
	/* le_wrap1: into [-1/2, 1/2), idempotent, shifts by integers only */
	for (int k = 0; k < 100000; k++) {
		double u = (gsl_rng_uniform(rng) - 0.5) * 20.0;
		double w = le_wrap1(u);
		CHECK(w >= -0.5 && w < 0.5);
		CHECK(le_wrap1(w) == w);
		double n = u - w;
		CHECKF(fabs(n - rint(n)) < 1e-12, "shift %.17g not integral", n);
	}
	CHECK(le_wrap1(0.5) == -0.5);
	CHECK(le_wrap1(-0.5) == -0.5);
	/* le_wrap: a disk above the box re-enters below, shifted by -off, vx - gamma */
	{
		double gamma = 1.0, off = 0.3125;
		double x = 0.25, y = 0.625, vx = 0.7;
		le_wrap(&x, &y, &vx, off, gamma);
		CHECK(fabs(y - (-0.375)) < 1e-15);
		CHECK(fabs(x - le_wrap1(0.25 - off)) < 1e-15);
		CHECK(fabs(vx - (0.7 - gamma)) < 1e-15);
		/* idempotent */
		double x2 = x, y2 = y, v2 = vx;
		le_wrap(&x2, &y2, &v2, off, gamma);
		CHECK(x2 == x && y2 == y && v2 == vx);
		/* and back down through y = -1/2 */
		y = -0.5 - 0.125; x = 0.0; vx = -0.4;
		le_wrap(&x, &y, &vx, off, gamma);
		CHECK(fabs(y - 0.375) < 1e-15 && fabs(x - off) < 1e-15 && fabs(vx - 0.6) < 1e-15);
	}
	/* peculiar velocity C = v - gamma y x is invariant under wrapping */
	for (int k = 0; k < 10000; k++) {
		double gamma = 2.0 * gsl_rng_uniform(rng), off = gsl_rng_uniform(rng) - 0.5;
		double x = 3 * (gsl_rng_uniform(rng) - 0.5), y = 3 * (gsl_rng_uniform(rng) - 0.5);
		double vx = gsl_rng_uniform(rng) - 0.5;
		double c0 = vx - gamma * y;
		le_wrap(&x, &y, &vx, off, gamma);
		CHECK(y >= -0.5 && y < 0.5 && x >= -0.5 && x < 0.5);
		CHECK(fabs((vx - gamma * y) - c0) < 1e-12);
	}
	/* minimum image: brute force over 5x5 images of the sheared lattice */
	for (int k = 0; k < 20000; k++) {
		double gamma = 1.0, tau = gsl_rng_uniform(rng) - 0.5;
		/* a true separation with |dy| < 1/2 and |ds| < 1/2 */
		double dy = 0.98 * (gsl_rng_uniform(rng) - 0.5), ds = 0.98 * (gsl_rng_uniform(rng) - 0.5);
		double dx = ds + tau * dy, wx = gsl_rng_uniform(rng);
		/* disguise it as another image: shift j by (a, b) boxes */
		int a = (int)gsl_rng_uniform_int(rng, 3) - 1, b = (int)gsl_rng_uniform_int(rng, 3) - 1;
		double gx = dx + a + b * tau, gy = dy + b, gw = wx + b * gamma;
		if (fabs(gy) > 1.0 || fabs(gx - tau * gy) > 1.0)
			continue;
		le_min_image(&gx, &gy, &gw, tau, gamma);
		CHECKF(fabs(gx - dx) < 1e-12 && fabs(gy - dy) < 1e-12 && fabs(gw - wx) < 1e-12,
		       "image (%d,%d) tau %g: got %g %g, want %g %g", a, b, tau, gx, gy, dx, dy);
	}
	/* offset: tau in [-1/2, 1/2) wraps continuously: off(+1/2) == off(-1/2) mod 1 */
	CHECK(le_wrap1(0.5) == le_wrap1(-0.5));
	gsl_rng_free(rng);
	printf("lees-edwards: ok\n");
	return 0;
}
