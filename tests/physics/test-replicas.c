/* test-replicas.c - the reported standard errors against the scatter of
 * independent replicas (issue 9): K runs of one sheared scene (N = 256,
 * nu = 0.5, e = 0.7) through gf_run_new/step/report with seeds 1..K.
 *
 * For each average the ratio q = sqrt(mean over replicas of err^2) / sd of
 * the replicas' means must be 1 within its own sampling error.  With K
 * independent replicas the sample sd has relative error 1/sqrt(2(K-1));
 * the rms error has relative error sqrt(var(err^2)) / (2 sqrt(K) mean(err^2)),
 * measured from the replicas.  s = sqrt(sum of squares) is the relative error
 * of q, and |ln q| < 3 s is required (each average a 3-sigma test; with K = 24,
 * s ~ 0.15, i.e. q in about [0.64, 1.56], inside the issue's [0.6, 1.6], which
 * is checked too).  Every replica's error must be trusted: the run is long
 * enough (n_eff >= GF_MIN_NEFF) for each of them; but gamma_cal's, the box's
 * shear mode (docs/errors.md, "gamma_cal's trust"), needs 2 GF_MIN_NEFF
 * mode times (80, by the longest of its three measured decay times), which
 * this run (~6600/gamma, mode times 35-110/gamma at N = 256) holds in about
 * half the replicas (14 of 24; ratio over them 1.14): its error must be
 * trusted in half of them, and never where the measurement holds fewer than
 * 80 mode times by their mean (before session 6: trusted from 40, where the
 * default scene's trusted gamma_cal errors were 2x too small; seed 23 was
 * trusted on 38); its ratio is over the trusted ones. */
#include <stdio.h>
#include "common.h"

#define K 24

int main(void)
{
	static const int avg[] = { GF_AVG_T, GF_AVG_N1, GF_AVG_N1_K, GF_AVG_GAMMA_CAL, GF_AVG_P, GF_AVG_MU };
	enum { NA = sizeof(avg) / sizeof(avg[0]) };
	double mean[NA][K], err[NA][K];
	int gcal_ok = 0;
	gf_scene s;

	gf_scene_defaults(&s);
	s.count = 256;
	s.equilibrate = 500;
	s.measure = 20000;
	s.target_error[GF_AVG_N1] = 0;
	for (int i = 0; i < K; i++) {
		gf_report rep;
		s.seed = (uint64_t)i + 1;
		run_scene(&s, &rep);
		double mode_times = rep.measured_time / (2 * rep.slow_tau_time);
		for (int a = 0; a < NA; a++) {
			const gf_estimate *e = &rep.avg[avg[a]];
			if (avg[a] == GF_AVG_GAMMA_CAL) {
				CHECKF(e->status == GF_ERR_OK || e->status == GF_ERR_TOO_SHORT,
				       "seed %d: gamma_cal error %s", i + 1, gf_err_reason(e->status));
				CHECKF(e->status != GF_ERR_OK || mode_times >= 2 * GF_MIN_NEFF,
				       "seed %d: gamma_cal trusted on %.1f mode times", i + 1, mode_times);
				/* its drift z compares the halves: each must hold the
				 * mode times a trusted error needs */
				double half_times = 0.5 * rep.measured_time /
					(2 * fmax(rep.slow_tau_time, rep.tau_time[GF_AVG_GAMMA_CAL]));
				CHECKF(!isfinite(rep.drift_z[GF_AVG_GAMMA_CAL]) || half_times >= 2 * GF_MIN_NEFF,
				       "seed %d: gamma_cal drift z %.2f from halves of %.1f mode times", i + 1,
				       rep.drift_z[GF_AVG_GAMMA_CAL], half_times);
				gcal_ok += e->status == GF_ERR_OK;
			} else {
				CHECKF(e->status == GF_ERR_OK, "seed %d: %s error %s (n_eff %.1f)", i + 1,
				       gf_avg_name(avg[a]), gf_err_reason(e->status), e->n_eff);
			}
			mean[a][i] = e->mean;
			err[a][i] = e->err;   /* NAN where too short */
		}
		printf("seed %2d: T %.5f +- %.5f (n_eff %.0f)  gamma_cal %.5f +- %.5f (n_eff %.0f, tau %.3g; "
		       "mode tau %.3g, %.0f mode times)\n",
		       i + 1, rep.avg[GF_AVG_T].mean, rep.avg[GF_AVG_T].err, rep.avg[GF_AVG_T].n_eff,
		       rep.avg[GF_AVG_GAMMA_CAL].mean, rep.avg[GF_AVG_GAMMA_CAL].err,
		       rep.avg[GF_AVG_GAMMA_CAL].n_eff, rep.tau_time[GF_AVG_GAMMA_CAL],
		       rep.slow_tau_time, mode_times);
	}
	printf("gamma_cal trusted in %d of %d replicas\n", gcal_ok, K);
	CHECK(2 * gcal_ok >= K);
	int fail = 0;
	for (int a = 0; a < NA; a++) {
		double m = 0, v = 0, e2 = 0, e4 = 0;
		int ne = 0;   /* replicas with a trusted error */
		for (int i = 0; i < K; i++) {
			m += mean[a][i] / K;
			if (isfinite(err[a][i])) {
				e2 += err[a][i] * err[a][i];
				ne++;
			}
		}
		e2 /= ne;
		for (int i = 0; i < K; i++) {
			v += (mean[a][i] - m) * (mean[a][i] - m) / (K - 1);
			if (isfinite(err[a][i])) {
				double d = err[a][i] * err[a][i] - e2;
				e4 += d * d / (ne - 1);
			}
		}
		double q = sqrt(e2 / v);
		double srel = sqrt(1.0 / (2.0 * (K - 1)) + e4 / (4.0 * ne * e2 * e2));
		int ok = fabs(log(q)) < 3 * srel && q >= 0.6 && q <= 1.6;
		printf("%-10s mean %.6f  scatter %.3g  rms reported %.3g  ratio %.3f (+- %.3f)%s\n",
		       gf_avg_name(avg[a]), m, sqrt(v), sqrt(e2), q, q * srel, ok ? "" : "  FAIL");
		fail |= !ok;
	}
	CHECK(!fail);
	printf("test-replicas: all checks passed\n");
	return 0;
}
