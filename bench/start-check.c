/* start-check.c - the initial state: its creation time, and its effect on results.
 *
 *   start-check create N NU random|lattice [MELT]
 *   start-check effect [SEEDS [MEASURE [CASE [SEED0]]]]
 *   start-check cands N NU elastic|sheared
 *
 * create: builds the engine for N disks at area fraction NU (e = 0.7,
 * sheared, the scene defaults otherwise) with init: random (above nu = 0.45
 * the dense random start: a lattice and MELT hard-disk Monte Carlo sweeps)
 * or init: lattice (a lattice melted by MELT elastic collisions per disk,
 * which was also init: random's start above 0.45 before the dense random
 * start), MELT defaulting to the scene's particles.melt.  Prints the
 * creation time (CLOCK_MONOTONIC, and the process's CPU seconds), bytes
 * per disk (VmRSS growth / N) and the start's global |<psi6>| and mean
 * |psi6| (gf_psi6).
 *
 * effect: for N = 1024 and the cases {nu = 0.5, e = 0.7, sheared},
 * {nu = 0.7, elastic, unsheared}, {nu = 0.8, elastic, unsheared}, runs the
 * scene (defaults: run.equilibrate 1000 collisions per disk; run.measure
 * MEASURE, default 3000; observables: the defaults plus pair_distribution
 * and crystal) from both starts (init: random = the dense random start,
 * init: lattice = the old start) for SEEDS seeds (default 6: SEED0, default
 * 1000, and on; CASE 0, 1, 2 runs only that case), and prints per
 * case and observable the mean over seeds of each start with its standard
 * error from the seed-to-seed scatter, the difference random - lattice and
 * its z = difference / combined error.  The seeds are independent runs, so
 * the scatter is an honest error even where the within-run error is not.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <sys/resource.h>

#include "granflow/granflow.h"
#include "granflow/structure.h"
#include "benchutil.h"

/* CPU seconds (user + system) of this process: on a shared machine the
 * creation's cost, where wall time also counts the other jobs. */
static double cpu_s(void)
{
	struct rusage u;
	getrusage(RUSAGE_SELF, &u);
	return (double)u.ru_utime.tv_sec + 1e-6 * (double)u.ru_utime.tv_usec +
	       (double)u.ru_stime.tv_sec + 1e-6 * (double)u.ru_stime.tv_usec;
}

/* Global |<psi6>| and mean |psi6| of the engine's current state. */
static int start_psi6(gf_engine *e, double *glob, double *mabs)
{
	int n = (int)gf_engine_n(e);
	double *xy = malloc(sizeof(double) * 2 * (size_t)n);
	double *re = malloc(sizeof(double) * (size_t)n), *im = malloc(sizeof(double) * (size_t)n);
	gf_structure_workspace *ws = gf_structure_workspace_new(n);
	int rc = -1;
	if (xy && re && im && ws) {
		gf_engine_state(e, xy, NULL);
		rc = gf_psi6(ws, xy, n, gf_engine_sigma(e), gf_engine_le_offset(e), re, im, NULL);
		if (rc == 0)
			rc = gf_psi6_summary(re, im, n, glob, mabs);
	}
	gf_structure_workspace_free(ws);
	free(xy); free(re); free(im);
	return rc;
}

static int create(long long n, double nu, int init, double melt)
{
	gf_scene s;
	gf_scene_defaults(&s);
	gf_engine_config cfg = {
		.n = n, .area_fraction = nu, .restitution = s.restitution, .tc_time = s.tc_time,
		.shear_rate = s.shear_rate, .temperature = s.temperature,
		.melt = melt >= 0 ? melt : s.melt, .init = init, .seed = s.seed,
		.acc_flags = GF_ACC_KINETIC | GF_ACC_VIRIAL,
	};
	char err[1024];
	gf_engine *e = NULL;
	long long r0 = vmrss();
	double t0 = now(), c0 = cpu_s();
	int rc = gf_engine_new(&cfg, &e, err, sizeof(err));
	double t = now() - t0, cpu = cpu_s() - c0;
	long long r1 = vmrss();
	if (rc < 0) {
		fprintf(stderr, "start-check: %s\n", err);
		return 1;
	}
	double g = NAN, m = NAN;
	start_psi6(e, &g, &m);
	printf("create N=%lld nu=%.3f init=%s melt=%g: %.3f s wall, %.3f s CPU, %.0f bytes/disk, start psi6 global %.4f "
	       "mean|psi6| %.4f\n", n, nu, init ? "lattice" : "random",
	       cfg.melt, t, cpu, (double)(r1 - r0) / (double)n, g, m);
	gf_engine_free(e);
	return 0;
}

enum { Q_Z, Q_T, Q_N1, Q_PSI6, Q_CRYST, Q_GC, Q_N };
static const int q_avg[Q_N] = { GF_AVG_Z, GF_AVG_T, GF_AVG_N1, GF_AVG_PSI6, GF_AVG_CRYSTALLINE,
				GF_AVG_G_CONTACT };

static int effect(int seeds, double measure, int only, uint64_t seed0)
{
	static const struct { const char *name; double nu, e, rate; } cases[] = {
		{ "nu=0.5 e=0.7 sheared", 0.5, 0.7, 1.0 },
		{ "nu=0.7 elastic", 0.7, 1.0, 0.0 },
		{ "nu=0.8 elastic", 0.8, 1.0, 0.0 },
	};
	printf("N = 1024, run.equilibrate 1000, run.measure %g, %d seeds per start (%llu on); "
	       "mean over seeds +- seed-to-seed standard error\n\n", measure, seeds,
	       (unsigned long long)seed0);
	printf("| case | observable | dense random start | lattice start (old) | random - lattice | z |\n");
	printf("| --- | --- | ---: | ---: | ---: | ---: |\n");
	for (size_t c = 0; c < sizeof(cases) / sizeof(cases[0]); c++) {
		if (only >= 0 && (size_t)only != c)
			continue;
		double sum[2][Q_N] = { { 0 } }, sum2[2][Q_N] = { { 0 } }, wall[2] = { 0, 0 };
		double sp[2] = { 0, 0 };
		for (int init = 0; init < 2; init++)
			for (int k = 0; k < seeds; k++) {
				gf_scene s;
				gf_scene_defaults(&s);
				s.count = 1024;
				s.area_fraction = cases[c].nu;
				s.restitution = cases[c].e;
				s.shear_rate = cases[c].rate;
				s.init = init;
				s.seed = seed0 + (uint64_t)k;
				s.measure = measure;
				s.observables |= GF_OBS_PAIR_DISTRIBUTION | GF_OBS_CRYSTAL;
				char err[512];
				gf_run *r = NULL;
				double t0 = now();
				if (gf_run_new(&s, &r, err, sizeof(err)) < 0) {
					fprintf(stderr, "start-check: %s\n", err);
					return 1;
				}
				double g = NAN, m = NAN;
				start_psi6(gf_run_engine(r), &g, &m);
				sp[init] += g / seeds;
				while (gf_run_phase(r) <= GF_PHASE_MEASURING)
					if (gf_run_step(r, 1000000, now()) < 0) {
						fprintf(stderr, "start-check: run failed: %s\n",
							gf_engine_error(gf_run_engine(r)));
						return 1;
					}
				gf_report rep;
				gf_run_report(r, &rep);
				gf_run_free(r);
				wall[init] += now() - t0;
				fprintf(stderr, "%s %s seed %d:", cases[c].name, init ? "lattice" : "random", k);
				for (int q = 0; q < Q_N; q++) {
					double v = rep.have[q_avg[q]] ? rep.avg[q_avg[q]].mean : NAN;
					sum[init][q] += v;
					sum2[init][q] += v * v;
					fprintf(stderr, " %s %.5g +- %.2g", gf_avg_name(q_avg[q]), v,
						rep.avg[q_avg[q]].err);
				}
				fprintf(stderr, " (start psi6 %.3f)\n", g);
			}
		for (int q = 0; q < Q_N; q++) {
			double m[2], se[2];
			for (int init = 0; init < 2; init++) {
				m[init] = sum[init][q] / seeds;
				double var = (sum2[init][q] / seeds - m[init] * m[init]) * seeds / (seeds - 1.0);
				se[init] = sqrt(var > 0 ? var / seeds : 0);
			}
			double d = m[0] - m[1], de = sqrt(se[0] * se[0] + se[1] * se[1]);
			printf("| %s | %s | %.5g ± %.2g | %.5g ± %.2g | %.3g ± %.2g | %.2f |\n", cases[c].name,
			       gf_avg_name(q_avg[q]), m[0], se[0], m[1], se[1], d, de, de > 0 ? d / de : NAN);
		}
		printf("| %s | start's global psi6 (not an average) | %.3f | %.3f | | |\n", cases[c].name,
		       sp[0], sp[1]);
		printf("| %s | wall s per run (creation included) | %.2f | %.2f | | |\n", cases[c].name,
		       wall[0] / seeds, wall[1] / seeds);
		fflush(stdout);
	}
	return 0;
}

/* cands: the candidates a prediction scans, from the state after a warm-up
 * of 2 collisions per disk: the engine's cell geometry (columns of the
 * sheared frame s = x - tau y, of width >= 1.1181 sigma under shear, sigma
 * without; rows >= sigma), and per disk the disks listed in its 3 x 3 cells,
 * itself included (predict() scans them all; the AVX2 scan in groups of 4). */
static int cands(long long n, double nu, int sheared)
{
	gf_scene s;
	gf_scene_defaults(&s);
	gf_engine_config cfg = {
		.n = n, .area_fraction = nu, .restitution = sheared ? 0.7 : 1.0, .tc_time = s.tc_time,
		.shear_rate = sheared ? 1.0 : 0.0, .temperature = s.temperature, .melt = s.melt,
		.init = s.init, .seed = s.seed,
	};
	char err[1024];
	gf_engine *e = NULL;
	if (gf_engine_new(&cfg, &e, err, sizeof(err)) < 0 || gf_engine_advance(e, 2 * (uint64_t)n, INFINITY) < 0) {
		fprintf(stderr, "start-check: %s\n", e ? gf_engine_error(e) : err);
		return 1;
	}
	double sig = gf_engine_sigma(e), tau = sheared ? gf_engine_le_offset(e) : 0.0;
	int ncol = (int)floor(1.0 / ((sheared ? 1.1181 : 1.0) * sig) * (1.0 - 1e-12));
	int nrow = (int)floor(1.0 / sig * (1.0 - 1e-12));
	double *xy = malloc(sizeof(double) * 2 * (size_t)n);
	int *cnt = calloc((size_t)ncol * (size_t)nrow, sizeof(int)), *cell = malloc(sizeof(int) * (size_t)n);
	if (!xy || !cnt || !cell)
		return 1;
	gf_engine_state(e, xy, NULL);
	for (long long i = 0; i < n; i++) {
		double y = xy[2 * i + 1], sx = xy[2 * i] - tau * y;
		sx -= floor(sx + 0.5);
		int c = (int)floor((sx + 0.5) * ncol), r = (int)floor((y + 0.5) * nrow);
		c = c < 0 ? 0 : c >= ncol ? ncol - 1 : c;
		r = r < 0 ? 0 : r >= nrow ? nrow - 1 : r;
		cell[i] = c + ncol * r;
		cnt[cell[i]]++;
	}
	double sum = 0, groups = 0;
	for (long long i = 0; i < n; i++) {
		int c0 = cell[i] % ncol, r0 = cell[i] / ncol, k = 0;
		for (int dr = -1; dr <= 1; dr++)
			for (int dc = -1; dc <= 1; dc++)
				k += cnt[(c0 + dc + ncol) % ncol + ncol * ((r0 + dr + nrow) % nrow)];
		sum += k;
		groups += (k + 3) / 4;
	}
	printf("cands N=%lld nu=%.2f %s: cells %d x %d (%.3f x %.3f sigma), %.3f disks per cell, "
	       "%.3f candidates per prediction (itself included), %.3f AVX2 groups of 4\n", n, nu,
	       sheared ? "sheared" : "elastic", ncol, nrow, 1.0 / (ncol * sig), 1.0 / (nrow * sig),
	       (double)n / ((double)ncol * nrow), sum / (double)n, groups / (double)n);
	free(xy); free(cnt); free(cell);
	gf_engine_free(e);
	return 0;
}

int main(int argc, char **argv)
{
	if (argc >= 5 && !strcmp(argv[1], "cands"))
		return cands(strtoll(argv[2], NULL, 10), strtod(argv[3], NULL), !strcmp(argv[4], "sheared"));
	if (argc >= 5 && !strcmp(argv[1], "create")) {
		long long n = strtoll(argv[2], NULL, 10);
		double nu = strtod(argv[3], NULL);
		int init = !strcmp(argv[4], "lattice");
		if (!init && strcmp(argv[4], "random")) {
			fprintf(stderr, "start-check: init must be random or lattice\n");
			return 2;
		}
		return create(n, nu, init, argc >= 6 ? strtod(argv[5], NULL) : -1.0);
	}
	if (argc >= 2 && !strcmp(argv[1], "effect")) {
		int seeds = argc >= 3 ? atoi(argv[2]) : 6;
		double measure = argc >= 4 ? strtod(argv[3], NULL) : 3000;
		if (seeds < 2 || !(measure > 0)) {
			fprintf(stderr, "start-check: SEEDS >= 2 and MEASURE > 0\n");
			return 2;
		}
		int only = argc >= 5 ? atoi(argv[4]) : -1;
		uint64_t seed0 = argc >= 6 ? strtoull(argv[5], NULL, 10) : 1000;
		return effect(seeds, measure, only, seed0);
	}
	fprintf(stderr, "usage: start-check create N NU random|lattice [MELT]\n"
		"       start-check effect [SEEDS [MEASURE [CASE [SEED0]]]]\n"
		"       start-check cands N NU elastic|sheared\n");
	return 2;
}
