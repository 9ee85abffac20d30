/* bench.c - engine throughput benchmark.
 *
 *   bench [WINDOW OPTIONS] [--quick] [--out FILE]
 *   bench [WINDOW OPTIONS] --case N NU elastic|sheared
 *   bench [WINDOW OPTIONS] [--sizes "N ..."] --scaling [--out FILE]
 *   bench --obs [N [NU [elastic]]]
 *   bench --obs-count WAY K [N [NU [elastic]]]
 *
 * For N in {1024, 16384, 262144, 1000000} (--quick: 1024 and 16384) x
 * nu in {0.5, 0.8} x {elastic unsheared (e = 1, rate 0), sheared e = 0.7
 * rate 1}: create the engine (timed on its own: it includes the initial
 * placement, above nu = 0.45 the dense random start's Monte Carlo sweeps),
 * run a warm-up of 2 collisions per disk, then time three windows of at
 * least 7 collisions per disk and 2 CPU seconds each.  Rates are per CPU
 * second of this process (CLOCK_PROCESS_CPUTIME_ID: the machine is shared,
 * and wall seconds count the other jobs' slices), the wall-clock rate
 * (CLOCK_MONOTONIC) beside it; creation is timed by both clocks too.
 * Reports collisions per CPU second (the median window), per wall second,
 * the best window (a window that another job's cache traffic disturbed
 * shows up as the low one), events per collision (gf_engine_events /
 * collisions over the timed part), bytes per disk ((VmRSS after creation -
 * VmRSS before) / N, from /proc/self/status) and the peak RSS (VmHWM at the
 * end) / N.  WINDOW OPTIONS, before the mode: --windows K (1-3),
 * --window-per-disk X, --warmup-per-disk X, --window-s S (CPU seconds),
 * --no-digest (--case without the digest, for short windows at large N),
 * --neighbour cells|lists|auto (the engine's candidate search, default
 * auto: lists without shear from nu = 0.7), --rebase-per-disk X (without
 * shear: re-base every X N collisions, 0 the engine's default).
 *
 * Each case runs in a child process (fork), so every case starts from the
 * same resident-memory baseline.  Prints a markdown table on stdout (and
 * into FILE with --out), one row per case as it finishes.  Exit 0, or 1 if
 * a case failed (its row says why).
 *
 * --case runs one case in this process and adds the engine's digest after
 * the row: two builds that give the same digest made the same events, so
 * an optimisation can be checked for exactness and timed in one go
 * (scripts/bench runs every case this way, and the peer beside it).
 *
 * --scaling: elastic unsheared at nu = 0.5 and 0.8 for N = 10^3, 3 10^3,
 * ..., 10^7 (or the --sizes list), one window of at least 2 collisions
 * per disk and 2 CPU s after a warm-up of 1 per disk unless the window
 * options say otherwise (the same row layout).
 *
 * --obs: the paper's scene (scene defaults, N = 1024) run three ways -- the
 * bare engine without accumulators, the engine with the accumulators of the
 * default observables, and gf_run measuring them -- in interleaved windows;
 * prints the median rates and the cost against the bare engine.
 * --obs-count WAY K runs only way WAY (0, 1, 2) for K collisions after the
 * warm-up inside bench_measured(), for callgrind --toggle-collect.
 * elastic: e = 1 without shear instead of the scene's e = 0.7 sheared.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "granflow/granflow.h"
#include "benchutil.h"

static void emit(FILE *out, const char *row)
{
	fputs(row, stdout);
	fflush(stdout);
	if (out) {
		fputs(row, out);
		fflush(out);
	}
}

#define WINDOWS_MAX 3        /* timed windows per case */
/* the default table: 3 windows of at least 7 collisions per disk and 2 CPU
 * seconds after a warm-up of 2 per disk; --scaling: 1 window of 2 per disk
 * after 1 (--window-per-disk, --warmup-per-disk, --window-s change them) */
static int n_windows = 3;
static double window_per_disk = 7, warmup_per_disk = 2;
static double window_s = 2.0;   /* CPU seconds in a window, at least */
#define DIGEST_PER_DISK 10   /* --case: digest after this many collisions per disk */

#define TABLE_HEAD "| N | nu | case | create s | create CPU s | collisions/CPU s | collisions/s (wall) | " \
	"best window /CPU s | events/collision | bytes/disk | peak RSS/N | timed collisions | timed CPU s | timed s |\n" \
	"| ---: | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n"
#define EMPTY_TAIL " | | | | | | | | |\n"

static int show_digest;   /* --case: print the digest after the row */
static int neighbour_mode = GF_NEIGHBOUR_AUTO;   /* --neighbour cells|lists|auto */
static double rebase_per_disk;   /* --rebase-per-disk X: gf_engine_config.rebase_every = X N (0: default) */

static void sort3(double *r, int k)
{
	for (int a = 0; a < k; a++)
		for (int b = a + 1; b < k; b++)
			if (r[b] < r[a]) { double t = r[a]; r[a] = r[b]; r[b] = t; }
}

/* One case: returns 0, or 1 if it failed (its row says why). */
static int run_case(FILE *out, int64_t n_disks, double nu, const char *name, double e_rest, double rate)
{
	char row[2048];
	gf_scene s;
	gf_scene_defaults(&s);
	gf_engine_config cfg = {
		.n = n_disks, .area_fraction = nu, .restitution = e_rest,
		.tc_time = s.tc_time, .shear_rate = rate,
		.temperature = s.temperature, .melt = s.melt, .init = s.init,
		.seed = s.seed, .acc_flags = GF_ACC_KINETIC | GF_ACC_VIRIAL, .neighbour = neighbour_mode,
		.rebase_every = (uint64_t)(rebase_per_disk * (double)n_disks),
	};
	char err[1024];
	gf_engine *e = NULL;
	long long r0 = vmrss();
	double t0 = now(), p0 = cpu_now();
	int rc = gf_engine_new(&cfg, &e, err, sizeof(err));
	double tcreate = now() - t0, pcreate = cpu_now() - p0;
	long long r1 = vmrss();
	if (rc < 0) {
		snprintf(row, sizeof(row), "| %lld | %.2f | %s | failed: %s | |" EMPTY_TAIL,
			 (long long)n_disks, nu, name, err);
		emit(out, row);
		return 1;
	}
	uint64_t n = (uint64_t)n_disks;
	rc = gf_engine_advance(e, (uint64_t)(warmup_per_disk * (double)n), INFINITY);
	/* n_windows timed windows, each of at least window_per_disk collisions
	 * per disk and window_s CPU seconds.  The rate is per CPU second of
	 * this process (the machine is shared: wall seconds include the other
	 * jobs' slices); the wall rate stands beside it.  The median window is
	 * the rate, the best shows the least disturbed one (cache contention
	 * from neighbours slows CPU seconds too). */
	uint64_t c0 = gf_engine_collisions(e), ev0 = gf_engine_events(e);
	uint64_t mark = show_digest ? c0 + DIGEST_PER_DISK * n : 0, digest = 0;
	double rates[WINDOWS_MAX], wrates[WINDOWS_MAX], wall = 0.0, cpu = 0.0;
	uint64_t chunk = n > 100000 ? n : 100000;
	for (int k = 0; k < n_windows && rc == 0; k++) {
		uint64_t cw = gf_engine_collisions(e);
		double w0 = now(), q0 = cpu_now(), w = 0.0, q = 0.0;
		while (rc == 0) {
			uint64_t cur = gf_engine_collisions(e), step = chunk;
			if (cur < mark && cur + step > mark)
				step = mark - cur;   /* stop exactly at the digest mark */
			rc = gf_engine_advance(e, step, INFINITY);
			if (gf_engine_collisions(e) == mark)
				digest = gf_engine_digest(e);
			w = now() - w0;
			q = cpu_now() - q0;
			if ((double)(gf_engine_collisions(e) - cw) >= window_per_disk * (double)n &&
			    q >= window_s && (!show_digest || gf_engine_collisions(e) >= mark))
				break;
		}
		rates[k] = (double)(gf_engine_collisions(e) - cw) / q;
		wrates[k] = (double)(gf_engine_collisions(e) - cw) / w;
		wall += w;
		cpu += q;
	}
	uint64_t dc = gf_engine_collisions(e) - c0, dev = gf_engine_events(e) - ev0;
	long long hwm = proc_status_bytes("VmHWM:");
	if (rc < 0)
		snprintf(row, sizeof(row), "| %lld | %.2f | %s | %.3f | %.3f | failed: %s" EMPTY_TAIL,
			 (long long)n_disks, nu, name, tcreate, pcreate, gf_engine_error(e));
	else {
		/* median and best of the windows (at most 3: sort them) */
		sort3(rates, n_windows);
		sort3(wrates, n_windows);
		snprintf(row, sizeof(row),
			 "| %lld | %.2f | %s | %.3f | %.3f | %.3g | %.3g | %.3g | %.3f | %.0f | %.0f | %llu | %.2f | %.2f |\n",
			 (long long)n_disks, nu, name, tcreate, pcreate, rates[n_windows / 2],
			 wrates[n_windows / 2], rates[n_windows - 1],
			 dc ? (double)dev / (double)dc : NAN,
			 r0 >= 0 && r1 >= 0 ? (double)(r1 - r0) / (double)n : NAN,
			 hwm >= 0 ? (double)hwm / (double)n : NAN,
			 (unsigned long long)dc, cpu, wall);
	}
	emit(out, row);
	if (show_digest && rc == 0)
		printf("digest %016llx after %llu collisions (creation, warm-up of %g per disk, then %d per disk)\n",
		       (unsigned long long)digest, (unsigned long long)mark, warmup_per_disk, DIGEST_PER_DISK);
	gf_engine_free(e);
	return rc < 0;
}

/* Run one case in a child process, so that VmRSS starts from the same
 * baseline (no heap reused from the previous case).  Returns 0 or 1. */
static int fork_case(FILE *out, int64_t n, double nu, const char *name, double e_rest, double rate)
{
	char row[2048];
	fflush(stdout);
	if (out)
		fflush(out);
	pid_t pid = fork();
	if (pid < 0) {
		perror("fork");
		return 1;
	}
	if (pid == 0)
		_exit(run_case(out, n, nu, name, e_rest, rate));
	int ws = 0;
	if (waitpid(pid, &ws, 0) < 0 || !WIFEXITED(ws) || WEXITSTATUS(ws) != 0) {
		if (!WIFEXITED(ws)) {
			snprintf(row, sizeof(row), "| %lld | %.2f | %s | crashed (signal %d) | |" EMPTY_TAIL,
				 (long long)n, nu, name, WIFSIGNALED(ws) ? WTERMSIG(ws) : 0);
			emit(out, row);
		}
		return 1;
	}
	return 0;
}

/* ------------------------------------------------ cost of the observables */

/* The three ways of running the paper's scene (scene defaults: N = 1024,
 * nu = 0.5, e = 0.7, sheared, observables temperature, shear_rate, stress,
 * collision_angles) compared by --obs: */
enum { OBS_BARE, OBS_ACCUM, OBS_RUN, OBS_WAYS };
static const char *const obs_way[OBS_WAYS] = {
	"bare engine (no accumulators)",
	"engine + the default observables' accumulators",
	"gf_run, default observables (measuring)",
};

typedef struct obs_case {
	gf_engine *e;
	gf_run *r;
} obs_case;

static int obs_open(obs_case *c, int way, int64_t n, double nu, int elastic)
{
	gf_scene s;
	gf_scene_defaults(&s);
	s.count = n;
	s.area_fraction = nu;
	if (elastic) {
		s.restitution = 1.0;
		s.shear_rate = 0.0;
	}
	s.equilibrate = 0;
	s.measure = 0;                    /* open-ended */
	s.snap_every_collisions = 0;
	char err[1024];
	memset(c, 0, sizeof(*c));
	if (way == OBS_RUN) {
		if (gf_run_new(&s, &c->r, err, sizeof(err)) < 0) {
			fprintf(stderr, "bench: %s\n", err);
			return -1;
		}
		c->e = gf_run_engine(c->r);
		return 0;
	}
	gf_engine_config cfg = {
		.n = n, .area_fraction = nu, .restitution = s.restitution, .tc_time = s.tc_time,
		.shear_rate = s.shear_rate, .temperature = s.temperature, .melt = s.melt,
		.init = s.init, .seed = s.seed,
		/* the only accumulator the engine runs itself (granflow.h: the
		 * virial and angle flags only record the run's observers) */
		.acc_flags = way == OBS_BARE ? 0 : GF_ACC_KINETIC, .neighbour = neighbour_mode,
		.rebase_every = (uint64_t)(rebase_per_disk * (double)n),
	};
	if (gf_engine_new(&cfg, &c->e, err, sizeof(err)) < 0) {
		fprintf(stderr, "bench: %s\n", err);
		return -1;
	}
	return 0;
}

static void obs_close(obs_case *c)
{
	if (c->r)
		gf_run_free(c->r);
	else
		gf_engine_free(c->e);
}

/* The measured part: k collisions.  Not inlined, so that callgrind can
 * count it alone (--toggle-collect=bench_measured). */
__attribute__((noinline)) int bench_measured(obs_case *c, uint64_t k)
{
	if (c->r) {
		uint64_t stop = gf_engine_collisions(c->e) + k;
		while (gf_engine_collisions(c->e) < stop) {
			int rc = gf_run_step(c->r, stop - gf_engine_collisions(c->e), now());
			if (rc < 0 || gf_run_phase(c->r) > GF_PHASE_MEASURING)
				return -1;
		}
		return 0;
	}
	return gf_engine_advance(c->e, k, INFINITY);
}

/* --obs: rates of the three ways, in interleaved windows of at least 7
 * collisions per disk and 2 CPU s after a warm-up of 2 per disk each; the median
 * of 3 windows per way.  --obs-count WAY K: warm-up, then only K collisions
 * of way WAY in bench_measured, for callgrind. */
static int obs_bench(int64_t n, double nu, int elastic, int count_way, uint64_t count)
{
	obs_case c[OBS_WAYS];
	int ways = count_way >= 0 ? 1 : OBS_WAYS;
	for (int w = 0; w < ways; w++) {
		int way = count_way >= 0 ? count_way : w;
		if (obs_open(&c[w], way, n, nu, elastic) < 0 || bench_measured(&c[w], 2 * (uint64_t)n) < 0)
			return 1;
	}
	if (count_way >= 0) {
		int rc = bench_measured(&c[0], count);
		printf("%s: %llu collisions measured, rc %d, digest %016llx\n", obs_way[count_way],
		       (unsigned long long)count, rc, (unsigned long long)gf_engine_digest(c[0].e));
		obs_close(&c[0]);
		return rc < 0;
	}
	double rates[OBS_WAYS][3];
	uint64_t chunk = n > 100000 ? (uint64_t)n : 100000;
	for (int k = 0; k < 3; k++)
		for (int w = 0; w < OBS_WAYS; w++) {
			uint64_t c0 = gf_engine_collisions(c[w].e);
			double t0 = cpu_now(), t = 0;
			do {
				if (bench_measured(&c[w], chunk) < 0)
					return 1;
				t = cpu_now() - t0;
			} while (gf_engine_collisions(c[w].e) - c0 < 7 * (uint64_t)n || t < window_s);
			rates[w][k] = (double)(gf_engine_collisions(c[w].e) - c0) / t;
		}
	printf("| way | collisions/CPU s (median of 3) | windows | cost against bare |\n"
	       "| --- | ---: | --- | ---: |\n");
	double bare = 0;
	for (int w = 0; w < OBS_WAYS; w++) {
		double *r = rates[w];
		double lo = fmin(r[0], fmin(r[1], r[2])), hi = fmax(r[0], fmax(r[1], r[2]));
		double med = r[0] + r[1] + r[2] - lo - hi;
		if (w == OBS_BARE)
			bare = med;
		printf("| %s | %.3g | %.3g %.3g %.3g | %+.1f %% |\n", obs_way[w], med, r[0], r[1], r[2],
		       100.0 * (bare / med - 1.0));
		obs_close(&c[w]);
	}
	return 0;
}

static void usage(FILE *f)
{
	fprintf(f, "Usage: bench [WINDOW OPTIONS] [--quick] [--out FILE]\n"
		"       bench [WINDOW OPTIONS] --case N NU elastic|sheared\n"
		"       bench [WINDOW OPTIONS] [--sizes \"N ...\"] --scaling [--out FILE]\n"
		"       bench --obs [N [NU [elastic]]]\n"
		"       bench --obs-count WAY K [N [NU [elastic]]]   (WAY 0 bare, 1 accumulators, 2 gf_run)\n"
		"Engine throughput for N x nu x {elastic unsheared, sheared e=0.7};\n"
		"prints a markdown table (and writes it to FILE).  --case runs one\n"
		"case and prints the engine digest after it (same digest, same events).\n"
		"--scaling: elastic unsheared nu = 0.5 and 0.8 for N = 10^3 ... 10^7, one\n"
		"window of 2 collisions per disk after a warm-up of 1.  --obs: the default\n"
		"observables' cost against the bare engine (paper's scene, default N = 1024).\n"
		"Rates are per CPU second of the process (CLOCK_PROCESS_CPUTIME_ID), the wall\n"
		"rate beside it.  WINDOW OPTIONS (before the mode): --windows K (1-3),\n"
		"--window-per-disk X, --warmup-per-disk X (collisions per disk), --window-s S\n"
		"(CPU seconds per window, at least), --no-digest (--case: no digest, so the\n"
		"windows need not reach 10 collisions per disk past the warm-up).\n"
		"--sizes: --scaling's N instead of 10^3 ... 10^7.  Before the mode too:\n"
		"--neighbour cells|lists|auto (the candidate search), --rebase-per-disk X\n"
		"(without shear: re-base every X N collisions, 0 the engine's default).\n");
}

/* "1000 1e4,1e5" -> up to max sizes; returns the count, or -1. */
static int parse_sizes(const char *text, int64_t *sizes, int max)
{
	int k = 0;
	const char *p = text;
	while (*p) {
		char *end;
		if (*p == ' ' || *p == ',') {
			p++;
			continue;
		}
		double v = strtod(p, &end);
		if (end == p || k == max || !(v >= 2 && v <= 1e9) || v != (double)(int64_t)v)
			return -1;
		sizes[k++] = (int64_t)v;
		p = end;
	}
	return k;
}

/* --name VALUE for the window options: 1 if taken (k moved past it), 0 if
 * not this option, -1 for a bad value. */
static int window_option(int argc, char **argv, int *k, int *set)
{
	static const char *const names[] = { "--windows", "--window-per-disk", "--warmup-per-disk",
					     "--window-s" };
	for (int a = 0; a < 4; a++) {
		if (strcmp(argv[*k], names[a]))
			continue;
		char *end;
		double v = *k + 1 < argc ? strtod(argv[*k + 1], &end) : NAN;
		if (*k + 1 >= argc || *end || !(v >= 0 && v <= 1e6) ||
		    (a == 0 && (v < 1 || v > WINDOWS_MAX || v != (int)v))) {
			fprintf(stderr, "bench: %s needs a number (%s)\n", names[a],
				a == 0 ? "1 to 3" : "0 to 10^6");
			return -1;
		}
		if (a == 0)
			n_windows = (int)v;
		else if (a == 1)
			window_per_disk = v;
		else if (a == 2)
			warmup_per_disk = v;
		else
			window_s = v;
		set[a] = 1;
		++*k;
		return 1;
	}
	return 0;
}

int main(int argc, char **argv)
{
	int quick = 0, scaling = 0, n_sizes = 0, win_set[4] = { 0 }, no_digest = 0;
	int64_t sizes[32];
	const char *outpath = NULL;
	for (int k = 1; k < argc; k++) {
		int w = window_option(argc, argv, &k, win_set);
		if (w < 0)
			return 2;
		if (w > 0)
			continue;
		if (!strcmp(argv[k], "--neighbour") && k + 1 < argc) {
			const char *m = argv[++k];
			neighbour_mode = !strcmp(m, "cells") ? GF_NEIGHBOUR_CELLS : !strcmp(m, "lists")
					 ? GF_NEIGHBOUR_LISTS : !strcmp(m, "auto") ? GF_NEIGHBOUR_AUTO : -1;
			if (neighbour_mode < 0) {
				fprintf(stderr, "bench: --neighbour is cells, lists or auto (got '%s')\n", m);
				return 2;
			}
			continue;
		}
		if (!strcmp(argv[k], "--rebase-per-disk") && k + 1 < argc) {
			char *end;
			rebase_per_disk = strtod(argv[++k], &end);
			if (*end || !(rebase_per_disk >= 0 && rebase_per_disk <= GF_REBASE_MAX_PER_DISK)) {
				fprintf(stderr, "bench: --rebase-per-disk is 0 (the default) to %d (got '%s')\n",
					GF_REBASE_MAX_PER_DISK, argv[k]);
				return 2;
			}
			continue;
		}
		if (!strcmp(argv[k], "--no-digest")) {
			no_digest = 1;   /* --case: no run to the digest mark (short windows at large N) */
			continue;
		}
		if (!strcmp(argv[k], "--sizes") && k + 1 < argc) {
			if ((n_sizes = parse_sizes(argv[++k], sizes, 32)) <= 0) {
				fprintf(stderr, "bench: --sizes needs 1 to 32 sizes N >= 2 (got '%s')\n", argv[k]);
				return 2;
			}
			continue;
		}
		if (!strcmp(argv[k], "--quick"))
			quick = 1;
		else if (!strcmp(argv[k], "--scaling"))
			scaling = 1;
		else if (!strcmp(argv[k], "--out") && k + 1 < argc)
			outpath = argv[++k];
		else if (!strcmp(argv[k], "--obs") || !strcmp(argv[k], "--obs-count")) {
			int way = -1;
			uint64_t count = 0;
			int a = k + 1;
			if (!strcmp(argv[k], "--obs-count")) {
				if (a + 1 >= argc) {
					usage(stderr);
					return 2;
				}
				way = atoi(argv[a]);
				count = strtoull(argv[a + 1], NULL, 10);
				a += 2;
				if (way < 0 || way >= OBS_WAYS || count == 0) {
					usage(stderr);
					return 2;
				}
			}
			long long n = a < argc ? strtoll(argv[a], NULL, 10) : 1024;
			double nu = a + 1 < argc ? strtod(argv[a + 1], NULL) : 0.5;
			if (n < 2 || !(nu > 0 && nu < 0.9069)) {
				usage(stderr);
				return 2;
			}
			int elastic = a + 2 < argc && !strcmp(argv[a + 2], "elastic");
			return obs_bench(n, nu, elastic, way, count);
		} else if (!strcmp(argv[k], "--case") && k + 3 < argc) {
			char *end1, *end2;
			long long n = strtoll(argv[k + 1], &end1, 10);
			double nu = strtod(argv[k + 2], &end2);
			int sheared = !strcmp(argv[k + 3], "sheared");
			if (*end1 || *end2 || n < 2 || !(nu > 0 && nu < 0.9069) ||
			    (!sheared && strcmp(argv[k + 3], "elastic"))) {
				fprintf(stderr, "bench: --case needs N >= 2, 0 < NU < 0.9069 and elastic or "
					"sheared (got '%s' '%s' '%s')\n", argv[k + 1], argv[k + 2], argv[k + 3]);
				return 2;
			}
			show_digest = !no_digest;
			emit(NULL, TABLE_HEAD);
			return run_case(NULL, n, nu, sheared ? "sheared, e = 0.7" : "elastic, unsheared",
					sheared ? 0.7 : 1.0, sheared ? 1.0 : 0.0);
		} else if (!strcmp(argv[k], "--help") || !strcmp(argv[k], "-h")) {
			usage(stdout);
			return 0;
		} else {
			fprintf(stderr, "bench: unknown argument '%s'\n", argv[k]);
			usage(stderr);
			return 2;
		}
	}
	FILE *out = NULL;
	if (outpath && !(out = fopen(outpath, "w"))) {
		perror(outpath);
		return 2;
	}
	int status = 0;
	emit(out, TABLE_HEAD);
	if (scaling) {
		static const int64_t sn[] = { 1000, 3000, 10000, 30000, 100000, 300000, 1000000,
					      3000000, 10000000 };
		/* the scaling defaults, where no window option was given */
		if (!win_set[0])
			n_windows = 1;
		if (!win_set[1])
			window_per_disk = 2;
		if (!win_set[2])
			warmup_per_disk = 1;
		const int64_t *list = n_sizes ? sizes : sn;
		int count = n_sizes ? n_sizes : (int)(sizeof(sn) / sizeof(sn[0]));
		for (int a = 0; a < count; a++)
			for (int b = 0; b < 2; b++)
				status |= fork_case(out, list[a], b ? 0.8 : 0.5, "elastic, unsheared", 1.0, 0.0);
		if (out)
			fclose(out);
		return status;
	}
	static const int64_t ns[] = { 1024, 16384, 262144, 1000000 };
	static const double nus[] = { 0.5, 0.8 };
	static const struct { const char *name; double e, rate; } modes[] = {
		{ "elastic, unsheared", 1.0, 0.0 },
		{ "sheared, e = 0.7", 0.7, 1.0 },
	};
	int nn = quick ? 2 : 4;
	for (int a = 0; a < nn; a++)
		for (int b = 0; b < 2; b++)
			for (int m = 0; m < 2; m++)
				status |= fork_case(out, ns[a], nus[b], modes[m].name, modes[m].e, modes[m].rate);
	if (out)
		fclose(out);
	return status;
}
