/* test-shear.c - steady uniform shear: energy balance (REFERENCES.md sec. 3),
 * the imposed shear rate, the paper's T at Fig. 1, and no steady state at e = 1. */
#include <stdio.h>
#include "common.h"

int main(void)
{
	gf_scene s;
	gf_scene_defaults(&s);            /* Fig. 1: N = 1024, nu = 0.5, e = 0.7 */
	s.equilibrate = 300;
	s.measure = 10000;      /* the half row covers 2 GF_MIN_NEFF box shear times (docs/errors.md) */
	gf_report rep;
	run_scene(&s, &rep);
	print_avg("fig1", &rep, GF_AVG_T);
	print_avg("fig1", &rep, GF_AVG_SHEAR_WORK);
	print_avg("fig1", &rep, GF_AVG_DISSIPATION);
	print_avg("fig1", &rep, GF_AVG_GAMMA_CAL);
	print_avg("fig1", &rep, GF_AVG_N1);
	/* no drift beyond GF_DRIFT_Z for any average that can be judged; T, N1 and
	 * the stresses can be at this length (gamma_cal, with a correlation time
	 * ~150/gamma at N = 1024, cannot: docs/errors.md) */
	for (int k = 0; k < GF_AVG_COUNT; k++)
		CHECKF(!rep.have[k] || !(fabs(rep.drift_z[k]) > GF_DRIFT_Z), "%s drifts: z = %.2f",
		       gf_avg_name(k), rep.drift_z[k]);
	CHECK(isfinite(rep.drift_z[GF_AVG_T]) && isfinite(rep.drift_z[GF_AVG_N1]));
	CHECK(rep.judged ? rep.stationary : !rep.stationary);
	/* energy balance: -P_xy gamma = collisional loss rate, both measured independently
	 * (kinetic + collisional stress against the sum of (1 - e^2) kc^2 / 4) */
	const gf_estimate *W = &rep.avg[GF_AVG_SHEAR_WORK], *D = &rep.avg[GF_AVG_DISSIPATION];
	double tol = 3.0 * sqrt(W->err * W->err + D->err * D->err);
	CHECKF(fabs(W->mean - D->mean) <= tol, "shear work %.6f, dissipation %.6f (tolerance %.2g)",
	       W->mean, D->mean, tol);
	/* the imposed shear rate is recovered: the paper sees 1 % fluctuations; we check
	 * the mean within 3 standard errors plus 0.1 % for the binned estimator */
	const gf_estimate *G = &rep.avg[GF_AVG_GAMMA_CAL];
	if (G->status == GF_ERR_OK)
		CHECKF(fabs(G->mean - 1.0) <= 3 * G->err + 1e-3, "gamma_cal = %.5f +- %.5f", G->mean, G->err);
	else	/* too short to tell its error: the paper's 1 % */
		CHECKF(fabs(G->mean - 1.0) <= 1e-2, "gamma_cal = %.5f (error too short to tell)", G->mean);
	/* the paper's T = 0.6121 +- 0.022 (Fig. 1) */
	const gf_estimate *T = &rep.avg[GF_AVG_T];
	double ttol = 3.0 * sqrt(T->err * T->err + 0.022 * 0.022);
	CHECKF(fabs(T->mean - 0.6121) <= ttol, "T = %.4f +- %.4f against 0.6121 +- 0.022", T->mean, T->err);
	/* N1 = N1_k + N1_c exactly */
	CHECK(fabs(rep.avg[GF_AVG_N1].mean - rep.avg[GF_AVG_N1_K].mean - rep.avg[GF_AVG_N1_C].mean) < 1e-12);
	/* errors shrink with run time: last row's error below the first trusted row's */
	CHECK(rep.nrows == GF_ERVT_ROWS);
	int q0 = 0;
	while (q0 < rep.nrows - 1 && rep.rows[q0].status[GF_AVG_N1] != GF_ERR_OK)
		q0++;
	CHECKF(q0 < rep.nrows - 1 && rep.rows[rep.nrows - 1].err[GF_AVG_N1] < rep.rows[q0].err[GF_AVG_N1],
	       "N1 error %.3g at row %d and %.3g at the end", rep.rows[q0].err[GF_AVG_N1], q0,
	       rep.rows[rep.nrows - 1].err[GF_AVG_N1]);

	/* e = 1 under shear: T grows without bound, the run must say it is not steady */
	gf_scene h;
	gf_scene_defaults(&h);
	h.restitution = 1.0;
	h.count = 256;
	h.equilibrate = 0;
	h.measure = 400;
	gf_report hr;
	run_scene(&h, &hr);
	printf("elastic shear: %s\n", hr.verdict);
	CHECKF(!hr.stationary, "e = 1 under shear reported as steady (drift z = %g)", hr.drift_z[GF_AVG_T]);
	return 0;
}
