/* test-equilibrium.c - elastic disks without shear: energy conservation,
 * equation of state and collision frequency against REFERENCES.md sec. 1. */
#include <stdio.h>
#include "common.h"

/* Kolafa & Rottner values (REFERENCES.md): Z and g(sigma+) */
static const struct { double nu, Z, g; } ref[] = {
	{ 0.2, 1.5704, 1.4259 }, { 0.4, 2.8293, 2.2867 }, { 0.5, 4.1064, 3.1064 },
};

/* Finite-size allowance: for N = 1024 the pressure of hard disks differs from
 * the thermodynamic limit by O(1/N) (REFERENCES.md: 10.24 at N = 870 against
 * 10.31 at 10^6 near nu = 0.7, i.e. 0.7 %; an order of magnitude less at
 * nu <= 0.5 where correlations are short).  We allow 0.2 % of Z. */
#define FINITE_SIZE 0.002

static void energy_conservation(void)
{
	gf_engine_config c = { .n = 1024, .area_fraction = 0.5, .restitution = 1.0, .shear_rate = 0.0,
			       .temperature = 1.0, .melt = 20, .seed = 17, .acc_flags = 0 };
	gf_engine *e;
	char err[256];
	CHECK(gf_engine_new(&c, &e, err, sizeof(err)) == 0);
	double K0 = gf_engine_kinetic_energy(e);
	CHECK(gf_engine_advance(e, 1000000, INFINITY) == 0);
	double K1 = gf_engine_kinetic_energy(e);
	printf("energy: K0 = %.17g K1 = %.17g relative change %.3g over 10^6 collisions\n", K0, K1,
	       (K1 - K0) / K0);
	CHECK(fabs(K1 - K0) <= 1e-10 * K0);
	CHECK(gf_engine_collisions(e) == 1000000);
	gf_engine_free(e);
}

int main(void)
{
	energy_conservation();
	for (size_t k = 0; k < sizeof(ref) / sizeof(ref[0]); k++) {
		gf_scene s;
		gf_scene_defaults(&s);
		s.area_fraction = ref[k].nu;
		s.restitution = 1.0;
		s.shear_rate = 0.0;
		s.observables = GF_OBS_STRESS;
		s.equilibrate = 100;
		s.measure = 1500;
		s.seed = 1000 + k;
		gf_report rep;
		run_scene(&s, &rep);
		char tag[32];
		snprintf(tag, sizeof(tag), "nu=%.2f", ref[k].nu);
		print_avg(tag, &rep, GF_AVG_Z);
		print_avg(tag, &rep, GF_AVG_COLL_FREQ);
		const gf_estimate *Z = &rep.avg[GF_AVG_Z], *w = &rep.avg[GF_AVG_COLL_FREQ];
		CHECK(isfinite(Z->err) && Z->err > 0 && Z->blocks >= 16);
		double tol = 3.0 * Z->err + FINITE_SIZE * ref[k].Z;
		CHECKF(fabs(Z->mean - ref[k].Z) <= tol, "Z = %.5f +- %.5f, reference %.4f (tolerance %.5f)",
		       Z->mean, Z->err, ref[k].Z, tol);
		/* Enskog frequency per disk, exact at equilibrium: 2 sqrt(pi) n sigma g sqrt(T);
		 * here n sigma^2 = 4 nu / pi and sqrt(T_phys) = sigma (T* = 1): 8 nu g / sqrt(pi) */
		double wE = 8.0 * ref[k].nu * ref[k].g / sqrt(M_PI);
		double wtol = 3.0 * w->err + FINITE_SIZE * wE;
		CHECKF(fabs(w->mean - wE) <= wtol, "collision frequency %.5f +- %.5f, Enskog %.5f",
		       w->mean, w->err, wE);
		/* temperature exactly conserved */
		CHECK(fabs(rep.avg[GF_AVG_T].mean - 1.0) < 1e-9);
		/* isotropy: no normal stress difference at equilibrium */
		CHECKF(fabs(rep.avg[GF_AVG_N1].mean) <= 4.0 * rep.avg[GF_AVG_N1].err,
		       "N1 = %g +- %g at equilibrium", rep.avg[GF_AVG_N1].mean, rep.avg[GF_AVG_N1].err);
		CHECK(rep.stationary);
	}
	return 0;
}
