/* test-haff.c - homogeneous cooling (REFERENCES.md sec. 2): nu = 0.1, e = 0.9,
 * N = 100, averaged over replicas.
 *
 * System size.  A cooling gas in a periodic box is homogeneous only while
 * its long shear modes are stable: at nu = 0.1, e = 0.9 the replica mean of
 * T/Haff at t = 60 is 0.996 +- 0.004 at N = 50, 1.000 +- 0.004 at N = 100,
 * 1.020 +- 0.004 at 200 and 1.030 +- 0.003 at 800 (REFERENCES sec. 2): the
 * drift at N >= 200 is that collective effect, not Haff's law, so the test
 * runs N = 100.
 *
 * Theory with the finite-N and Sonine terms written out (no allowance).
 *   - The initial velocities have exactly zero total momentum and
 *     T0 = sum c^2 / (2 N) = 1 (init_velocities), which collisions keep:
 *     2(N - 1) degrees of freedom, so the kinetic temperature that sets
 *     the relative speeds is T_th = T N/(N - 1).  Each collision loses
 *     (m/4)(1 - e^2) <g_n^2>, <g_n^2> = 4 T_th over collisions, so
 *     T/T0 = exp[-(1 - e^2)(1 + a2/4) Nc/(N - 1)]: ( 1 + 3 a2/16)/(1 - a2/16)
 *     is the Sonine factor of the loss per collision (cooling rate over
 *     collision frequency, both to first order in a2; a Monte Carlo
 *     integral over two 2D Sonine velocities gives -0.060 +- 0.003 and
 *     0.190 for the coefficients -1/16 and 3/16).
 *   - Haff's time form: T/T0 = 1/(1 + t/t0)^2 with
 *     t0 = 2/[(1 - e^2)(1 + 3 a2/16) sqrt(pi) n' sigma g sqrt(T_th0)],
 *     n' = (N - 1)/L^2 the density one disk sees, T_th0 = N/(N - 1):
 *     t0 = t0_inf sqrt(N/(N - 1)) / (1 + 3 a2/16), t0_inf = 39.50 with
 *     g(sigma+) = 1.1807 (REFERENCES sec. 1, nu = 0.1), sigma = T0 = m = 1.
 *   - a2: the homogeneous cooling state's, 2D (van Noije & Ernst 1998),
 *     a2 = 16(1 - e)(1 - 2e^2)/[57 - 25e + 30(1 - e)e^2] = -0.0269 at
 *     e = 0.9; the run starts Maxwellian (a2 = 0) and relaxes towards it
 *     over a few collisions per disk, so the theory is the band between
 *     a2 = 0 and a2 = a2_HCS (1.0 % wide at Nc/N = 8, 0.6 % at t = 60).
 * Tolerance: the replica mean must lie within 3 standard errors of the
 * mean (over REPLICAS independent runs) of that band; nothing else.
 *
 * What is checked.  Haff's law (the time form) at t = 10, 30, 60, and the
 * loss per collision at Nc/N = 2 and 4.  At Nc/N = 8 (T/T0 = 0.22, t ~ 45)
 * the measured T lies 1.2 %, 1.3 %, 0.8 % above the band's HCS edge at
 * N = 50, 100, 200 (3.0, 4.8, 4.2 SE with 400 replicas): the energy lost
 * per collision falls below molecular chaos's by about 1 % whatever N,
 * while the collision frequency rises about as much (the time form stays
 * within 0.5 %): precollision velocity correlations and clustering that a
 * cooling gas builds up, which Haff's homogeneous theory leaves out.
 * That stop is printed, not checked (docs/crystal.md, "Haff test").
 * Replicas are cheap at N = 100 (about 10 collisions per disk to t = 60),
 * so 400 of them give a standard error of about 0.2 %. */
#include <stdio.h>
#include "common.h"

#define REPLICAS 400
#ifndef N
#define N 100
#endif

static double temperature(gf_engine *e)
{
	double s[3], sg = gf_engine_sigma(e);
	gf_engine_kinetic(e, s);
	return (s[0] + s[2]) / (2.0 * N * sg * sg);
}

int main(void)
{
	const double e_rest = 0.9, nu = 0.1, g_contact = 1.1807;
	const double a2_hcs = 16 * (1 - e_rest) * (1 - 2 * e_rest * e_rest) /
			      (57 - 25 * e_rest + 30 * (1 - e_rest) * e_rest * e_rest);
	/* n sigma^2 = 4 nu/pi; sigma = T0 = m = 1 */
	const double t0_inf = 2.0 / ((1 - e_rest * e_rest) * sqrt(M_PI) * (4 * nu / M_PI) * g_contact);
	const int stops[] = { 2, 4, 8 };           /* collisions per disk (8: printed only, see above) */
	const double times[] = { 10.0, 30.0, 60.0 };
	double rc[3][REPLICAS], rt[3][REPLICAS], tt_mean[3] = {0};
	for (int k = 0; k < REPLICAS; k++) {
		gf_engine_config c = { .n = N, .area_fraction = nu, .restitution = e_rest, .shear_rate = 0,
				       .temperature = 1.0, .seed = 500 + (uint64_t)k, .melt = 0 };
		char err[256];
		gf_engine *g;
		CHECKF(gf_engine_new(&c, &g, err, sizeof(err)) == 0, "%s", err);
		CHECK(fabs(temperature(g) - 1.0) < 1e-12);
		for (int q = 0; q < 3; q++) {
			uint64_t want = (uint64_t)stops[q] * N;
			CHECK(gf_engine_advance(g, want - gf_engine_collisions(g), INFINITY) == 0);
			CHECK(gf_engine_collisions(g) == want);
			rc[q][k] = temperature(g);
		}
		gf_engine_free(g);
		CHECK(gf_engine_new(&c, &g, err, sizeof(err)) == 0);
		for (int q = 0; q < 3; q++) {
			CHECK(gf_engine_advance(g, UINT64_MAX, times[q]) == 0);
			rt[q][k] = temperature(g);
			tt_mean[q] += gf_engine_time(g) / REPLICAS; /* the last event before times[q] */
		}
		gf_engine_free(g);
	}
	printf("haff: N = %d, nu = %g, e = %g, %d replicas; a2_HCS = %.4f, t0_inf = %.3f\n", N, nu, e_rest,
	       REPLICAS, a2_hcs, t0_inf);
	int failed = 0;
	for (int form = 0; form < 2; form++)
		for (int q = 0; q < 3; q++) {
			double m = 0, v = 0, *x = form ? rt[q] : rc[q], th[2];
			for (int k = 0; k < REPLICAS; k++) m += x[k];
			m /= REPLICAS;
			for (int k = 0; k < REPLICAS; k++) v += (x[k] - m) * (x[k] - m);
			double se = sqrt(v / (REPLICAS - 1) / REPLICAS);
			for (int s = 0; s < 2; s++) { /* s = 0: Maxwellian, 1: HCS Sonine */
				double a2 = s ? a2_hcs : 0.0;
				if (form == 0) {
					th[s] = exp(-(1 - e_rest * e_rest) * (1 + 3 * a2 / 16) / (1 - a2 / 16) *
						    stops[q] * N / (N - 1.0));
				} else {
					/* at the replicas' mean stopping time: each stops at its
					 * last event before times[q], about 0.05 earlier, and
					 * T(t) is straight enough over that spread */
					double t0 = t0_inf * sqrt(N / (N - 1.0)) / (1 + 3 * a2 / 16);
					double t = tt_mean[q];
					th[s] = 1.0 / ((1 + t / t0) * (1 + t / t0));
				}
			}
			double lo = fmin(th[0], th[1]), hi = fmax(th[0], th[1]);
			double dev = m < lo ? lo - m : m > hi ? m - hi : 0.0;
			printf("haff %s %g: T/T0 = %.5f +- %.5f, theory %.5f (a2 = 0) .. %.5f (a2_HCS);"
			       " T/theory(a2_HCS) = %.4f; outside the band by %.1f SE%s\n",
			       form ? "t =" : "Nc/N =", form ? times[q] : (double)stops[q], m, se, th[0], th[1],
			       m / th[1], dev / se, form == 0 && stops[q] > 4 ? " (not checked)" : "");
			if (form == 0 && stops[q] > 4)
				continue;
			if (dev > 3 * se) {
				fprintf(stderr, "CHECK failed: T/T0 = %.5f +- %.5f outside [%.5f, %.5f] by more than 3 SE\n",
					m, se, lo, hi);
				failed++;
			}
		}
	CHECKF(failed == 0, "%d of 5 checks outside their band", failed);
	return 0;
}
