/* test-collide.c - the collision rule: momentum, restitution, energy loss. */
#include <math.h>
#include <gsl/gsl_rng.h>
#include <gsl/gsl_randist.h>
#include "../check.h"
#include "collide.h"

int main(void)
{
	gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
	gsl_rng_set(rng, 2385);
	int done = 0;
	for (int k = 0; k < 100000; k++) {
		double e = k % 7 == 0 ? 1.0 : k % 11 == 0 ? 0.0 : gsl_rng_uniform(rng);
		double phi = 2 * M_PI * gsl_rng_uniform(rng), sig = 0.0123 + gsl_rng_uniform(rng);
		double dx = sig * cos(phi), dy = sig * sin(phi);     /* r2 - r1 */
		double v1x = gsl_ran_gaussian(rng, 1.3), v1y = gsl_ran_gaussian(rng, 0.7);
		double v2x = gsl_ran_gaussian(rng, 2.1), v2y = gsl_ran_gaussian(rng, 0.4);
		double shift = (k % 3 - 1) * 0.875; /* a Lees-Edwards image velocity of disk 2 */
		double wx = (v2x + shift) - v1x, wy = v2y - v1y;
		double px = v1x + v2x, py = v1y + v2y;
		double E0 = 0.5 * (v1x * v1x + v1y * v1y + (v2x + shift) * (v2x + shift) + v2y * v2y);
		double kx = -dx / sig, ky = -dy / sig;
		double kc0 = kx * wx + ky * wy;
		collide_result r;
		int rc = collide_pair(dx, dy, wx, wy, e, &v1x, &v1y, &v2x, &v2y, &r);
		if (kc0 <= 0) {
			CHECK(rc == 1);
			continue;
		}
		CHECK(rc == 0);
		done++;
		/* momentum: the impulse is added to one and subtracted from the other */
		CHECKF(fabs((v1x + v2x) - px) <= 4e-16 * (fabs(px) + fabs(v1x) + fabs(v2x)) &&
		       fabs((v1y + v2y) - py) <= 4e-16 * (fabs(py) + fabs(v1y) + fabs(v2y)),
		       "momentum changed by %g, %g", v1x + v2x - px, v1y + v2y - py);
		/* k . c'21 = -e k . c21 */
		double kc1 = kx * ((v2x + shift) - v1x) + ky * (v2y - v1y);
		CHECKF(fabs(kc1 + e * kc0) <= 1e-13 * (fabs(kc0) + fabs(shift) + 4),
		       "k.c'21 = %.17g, -e k.c21 = %.17g", kc1, -e * kc0);
		CHECK(fabs(r.kc - kc0) <= 1e-12 * (fabs(kc0) + 4));
		/* energy loss (m/4)(1 - e^2)(k . c21)^2, also in the image frame */
		double E1 = 0.5 * (v1x * v1x + v1y * v1y + (v2x + shift) * (v2x + shift) + v2y * v2y);
		double want = 0.25 * (1 - e * e) * kc0 * kc0;
		CHECKF(fabs((E0 - E1) - want) <= 1e-12 * (E0 + 1), "lost %.17g, want %.17g", E0 - E1, want);
		CHECK(fabs(r.dE - want) <= 1e-12 * (E0 + 1));
		CHECK(fabs(r.J - 0.5 * (1 + e) * kc0) <= 1e-12 * fabs(kc0) + 1e-15);
		CHECK(fabs(r.dist - sig) <= 1e-15 * sig * 4);
	}
	CHECKF(done > 40000, "only %d approaching pairs", done);
	/* head-on elastic: velocities exchanged */
	{
		double v1x = 1.5, v1y = 0, v2x = -0.25, v2y = 0;
		collide_result r;
		CHECK(collide_pair(0.1, 0, v2x - v1x, 0, 1.0, &v1x, &v1y, &v2x, &v2y, &r) == 0);
		CHECK(v1x == -0.25 && v2x == 1.5 && r.dE == 0.0);
	}
	/* receding pair: untouched */
	{
		double v1x = -1, v1y = 0, v2x = 1, v2y = 0;
		collide_result r;
		CHECK(collide_pair(0.1, 0, 2, 0, 0.5, &v1x, &v1y, &v2x, &v2y, &r) == 1);
		CHECK(v1x == -1 && v2x == 1);
	}
	gsl_rng_free(rng);
	printf("collide: %d collisions checked\n", done);
	return 0;
}
