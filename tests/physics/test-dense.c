/* test-dense.c - no overlaps in a dense sheared state; early stop on target errors. */
#include <stdio.h>
#include "common.h"

int main(void)
{
	/* nu = 0.8 under shear, 10^6 collisions: the closest pair over all pairs and
	 * images stays at sigma (1 - 1e-9) or more, and nothing fails */
	gf_engine_config c = { .n = 1024, .area_fraction = 0.8, .restitution = 0.7, .tc_time = 1e-6,
			       .shear_rate = 1.0, .temperature = 1.0, .melt = 20, .seed = 8,
			       .init = GF_INIT_RANDOM };
	gf_engine *e;
	char err[512];
	CHECKF(gf_engine_new(&c, &e, err, sizeof(err)) == 0, "%s", err);
	double worst = INFINITY;
	for (int k = 0; k < 10; k++) {
		int rc = gf_engine_advance(e, 100000, INFINITY);
		CHECKF(rc == 0, "%s", gf_engine_error(e));
		double md = gf_engine_min_distance(e);
		if (md < worst) worst = md;
		CHECKF(md >= 1.0 - 1e-9, "closest pair at %.15g sigma after %llu collisions", md,
		       (unsigned long long)gf_engine_collisions(e));
	}
	double p[2];
	gf_engine_momentum(e, p);
	printf("nu=0.8 sheared: %llu collisions, t = %.4g, closest pair %.12f sigma, TC %llu, p = %.2g %.2g\n",
	       (unsigned long long)gf_engine_collisions(e), gf_engine_time(e), worst,
	       (unsigned long long)gf_engine_tc_count(e), p[0], p[1]);
	CHECK(gf_engine_collisions(e) == 1000000);
	gf_engine_free(e);

	/* run.target_error: measuring stops once the named error is reached */
	gf_scene s;
	gf_scene_defaults(&s);
	s.count = 256;
	s.equilibrate = 100;
	s.measure = 0;                 /* open-ended: only the target stops it */
	s.target_error[GF_AVG_N1] = 0.01;
	gf_report rep;
	run_scene(&s, &rep);
	printf("target N1 error 0.01: stopped at %.0f collisions per disk with N1 = %.4f +- %.4f\n",
	       (double)rep.measured_collisions / s.count, rep.avg[GF_AVG_N1].mean, rep.avg[GF_AVG_N1].err);
	CHECK(rep.targets_met);
	CHECK(rep.avg[GF_AVG_N1].err <= 0.01);
	CHECK(rep.avg[GF_AVG_N1].blocks >= 16);
	return 0;
}
