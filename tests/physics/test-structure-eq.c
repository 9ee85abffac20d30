/* test-structure-eq.c - g(r) and C(theta) at equilibrium (e = 1, no shear):
 * the contact value from g(r) against the one the collisional pressure
 * implies, (Z - 1)/(2 nu); C(theta) uniform, 1/pi. */
#include <stdio.h>
#include "common.h"

int main(void)
{
	gf_scene s;
	gf_scene_defaults(&s);
	s.area_fraction = 0.5;
	s.restitution = 1.0;
	s.shear_rate = 0.0;
	s.equilibrate = 100;
	s.measure = 600;
	s.observables = GF_OBS_STRESS | GF_OBS_PAIR_DISTRIBUTION | GF_OBS_COLLISION_ANGLES | GF_OBS_CRYSTAL;
	gf_run *r;
	char err[512];
	CHECKF(gf_run_new(&s, &r, err, sizeof(err)) == 0, "%s", err);
	while (gf_run_phase(r) <= GF_PHASE_MEASURING)
		CHECK(gf_run_step(r, 1000000, 0.0) == 0);
	gf_report rep;
	gf_run_report(r, &rep);
	const gf_estimate *Z = &rep.avg[GF_AVG_Z], *gc = &rep.avg[GF_AVG_G_CONTACT];
	double nu = s.area_fraction, gz = (Z->mean - 1) / (2 * nu), ez = Z->err / (2 * nu);
	printf("g(sigma+) = %.4f +- %.4f from g(r); (Z - 1)/(2 nu) = %.4f +- %.4f\n", gc->mean, gc->err, gz, ez);
	CHECK(isfinite(gc->err) && gc->err > 0);
	double tol = 3 * sqrt(gc->err * gc->err + ez * ez);
	CHECKF(fabs(gc->mean - gz) <= tol, "contact values differ by %.4f (tolerance %.4f)", gc->mean - gz, tol);

	int nb = gf_run_hist_bins(r, GF_HIST_CTHETA);
	CHECK(nb == s.angle_bins);
	double x[nb], c[nb], e[nb], chi2 = 0, integral = 0;
	CHECK(gf_run_hist(r, GF_HIST_CTHETA, x, c, e) == 0);
	for (int b = 0; b < nb; b++) {
		chi2 += pow((c[b] - 1 / M_PI) / e[b], 2);
		integral += c[b] * M_PI / nb;
	}
	/* chi^2 with nb degrees of freedom: mean nb, standard deviation sqrt(2 nb);
	 * refuse beyond 4 standard deviations */
	printf("C(theta): integral %.12f, chi^2 against 1/pi = %.1f for %d bins\n", integral, chi2, nb);
	CHECK(fabs(integral - 1.0) < 1e-12);
	CHECKF(chi2 < nb + 4 * sqrt(2.0 * nb), "chi^2 = %.1f", chi2);
	/* theta_av of a uniform C over [pi/2, pi) is -45 degrees */
	const gf_estimate *th = &rep.avg[GF_AVG_THETA_AV];
	CHECKF(fabs(th->mean + 45.0) <= 3 * th->err, "theta_av = %.3f +- %.3f", th->mean, th->err);
	/* the fluid is no crystal */
	gf_crystal_report cr;
	CHECK(gf_run_crystal(r, &cr) == 0);
	printf("crystal status %s, crystalline fraction %.3f, psi6 %.3f\n", gf_crystal_state_name(cr.state),
	       cr.fraction, cr.psi6);
	CHECK(cr.state == 0);
	CHECK(rep.avg[GF_AVG_PSI6].mean < 0.1);
	gf_run_free(r);
	return 0;
}
