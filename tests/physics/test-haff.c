/* test-haff.c - homogeneous cooling (REFERENCES.md sec. 2): nu = 0.1, e = 0.9,
 * N = 200 (small enough to stay homogeneous), averaged over replicas. */
#include <stdio.h>
#include "common.h"

#define REPLICAS 24
#define N 200

static double temperature(gf_engine *e)
{
	double s[3], sg = gf_engine_sigma(e);
	gf_engine_kinetic(e, s);
	return (s[0] + s[2]) / (2.0 * N * sg * sg);
}

int main(void)
{
	const double e_rest = 0.9;
	/* collision-count form, free of g: T = T0 exp[-(1 - e^2) Nc / N] */
	const int stops[] = { 2, 4, 8 };   /* collisions per disk */
	/* time form: t0 = 39.50 sigma sqrt(m/T0) (+0.5 % Sonine); here sigma sqrt(m/T0) = 1 */
	const double times[] = { 10.0, 30.0, 60.0 };
	const double t0 = 39.50 * 1.005;
	double rc[3][REPLICAS], rt[3][REPLICAS];
	for (int k = 0; k < REPLICAS; k++) {
		gf_engine_config c = { .n = N, .area_fraction = 0.1, .restitution = e_rest, .shear_rate = 0,
				       .temperature = 1.0, .seed = 500 + (uint64_t)k, .melt = 0 };
		char err[256];
		gf_engine *g;
		CHECKF(gf_engine_new(&c, &g, err, sizeof(err)) == 0, "%s", err);
		for (int q = 0; q < 3; q++) {
			uint64_t want = (uint64_t)stops[q] * N;
			CHECK(gf_engine_advance(g, want - gf_engine_collisions(g), INFINITY) == 0);
			rc[q][k] = temperature(g) / exp(-(1 - e_rest * e_rest) * stops[q]);
		}
		gf_engine_free(g);
		CHECK(gf_engine_new(&c, &g, err, sizeof(err)) == 0);
		for (int q = 0; q < 3; q++) {
			CHECK(gf_engine_advance(g, UINT64_MAX, times[q]) == 0);
			double tt = gf_engine_time(g);   /* time of the last event before times[q] */
			rt[q][k] = temperature(g) / (1.0 / ((1 + tt / t0) * (1 + tt / t0)));
		}
		gf_engine_free(g);
	}
	for (int form = 0; form < 2; form++)
		for (int q = 0; q < 3; q++) {
			double m = 0, v = 0, *x = form ? rt[q] : rc[q];
			for (int k = 0; k < REPLICAS; k++) m += x[k];
			m /= REPLICAS;
			for (int k = 0; k < REPLICAS; k++) v += (x[k] - m) * (x[k] - m);
			double se = sqrt(v / (REPLICAS - 1) / REPLICAS);
			/* tolerance: 3 standard errors over replicas, plus 1 % for the velocity
			 * distribution's departure from a Maxwellian (a2 of the cooling state,
			 * which enters both the loss per collision and the Sonine factor) */
			double tol = 3 * se + 0.01;
			printf("haff %s %g: T / theory = %.4f +- %.4f\n", form ? "t =" : "Nc/N =",
			       form ? times[q] : (double)stops[q], m, se);
			CHECKF(fabs(m - 1.0) <= tol, "T / theory = %.4f +- %.4f (tolerance %.4f)", m, se, tol);
		}
	return 0;
}
