/* bench.c - engine throughput benchmark.
 *
 *   bench [--quick] [--out FILE]
 *   bench --case N NU elastic|sheared
 *
 * For N in {1024, 16384, 262144, 1000000} (--quick: 1024 and 16384) x
 * nu in {0.5, 0.8} x {elastic unsheared (e = 1, rate 0), sheared e = 0.7
 * rate 1}: create the engine (timed on its own: it includes the initial
 * placement and, above nu = 0.45, melting the lattice start), run a warm-up of
 * 2 collisions per disk, then time three windows of at least 7 collisions
 * per disk and 2 s each with CLOCK_MONOTONIC.  Reports collisions/s (the
 * median window) and the best window (the machine is shared: a window that
 * another job disturbed shows up as the low one), events per collision
 * (gf_engine_events / collisions over the timed part) and bytes per disk
 * ((VmRSS after creation - VmRSS before) / N, from /proc/self/status).
 *
 * Each case runs in a child process (fork), so every case starts from the
 * same resident-memory baseline.  Prints a markdown table on stdout (and
 * into FILE with --out), one row per case as it finishes.  Exit 0, or 1 if a case failed (its row says why).
 *
 * --case runs one case in this process and adds the engine's digest after
 * the row: two builds that give the same digest made the same events, so
 * an optimisation can be checked for exactness and timed in one go.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "granflow/granflow.h"

static double now(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Resident set size in bytes, or -1. */
static long long vmrss(void)
{
	FILE *f = fopen("/proc/self/status", "r");
	char line[256];
	long long kb = -1;
	if (!f)
		return -1;
	while (fgets(line, sizeof(line), f))
		if (!strncmp(line, "VmRSS:", 6)) {
			kb = strtoll(line + 6, NULL, 10);
			break;
		}
	fclose(f);
	return kb < 0 ? -1 : kb * 1024;
}

static void emit(FILE *out, const char *row)
{
	fputs(row, stdout);
	fflush(stdout);
	if (out) {
		fputs(row, out);
		fflush(out);
	}
}

#define WINDOWS 3            /* timed windows per case */
#define WINDOW_PER_DISK 7    /* collisions per disk in a window, at least */
#define WINDOW_S 2.0         /* seconds in a window, at least */
#define DIGEST_PER_DISK 10   /* --case: digest after this many collisions per disk */

#define TABLE_HEAD "| N | nu | case | create s | collisions/s | best window | events/collision | " \
	"bytes/disk | timed collisions | timed s |\n" \
	"| ---: | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n"

static int show_digest;   /* --case: print the digest after the row */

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
		.seed = s.seed, .acc_flags = GF_ACC_KINETIC | GF_ACC_VIRIAL,
	};
	char err[1024];
	gf_engine *e = NULL;
	long long r0 = vmrss();
	double t0 = now();
	int rc = gf_engine_new(&cfg, &e, err, sizeof(err));
	double tcreate = now() - t0;
	long long r1 = vmrss();
	if (rc < 0) {
		snprintf(row, sizeof(row), "| %lld | %.2f | %s | failed: %s | | | | | | |\n",
			 (long long)n_disks, nu, name, err);
		emit(out, row);
		return 1;
	}
	uint64_t n = (uint64_t)n_disks;
	rc = gf_engine_advance(e, 2 * n, INFINITY);
	/* WINDOWS timed windows, each of at least WINDOW_PER_DISK collisions
	 * per disk and WINDOW_S seconds: the median is the rate, the best
	 * shows what the machine gives when nothing else disturbs it */
	uint64_t c0 = gf_engine_collisions(e), ev0 = gf_engine_events(e);
	uint64_t mark = c0 + DIGEST_PER_DISK * n, digest = 0;
	double rates[WINDOWS], wall = 0.0;
	uint64_t chunk = n > 100000 ? n : 100000;
	for (int k = 0; k < WINDOWS && rc == 0; k++) {
		uint64_t cw = gf_engine_collisions(e);
		double w0 = now(), w = 0.0;
		while (rc == 0) {
			uint64_t cur = gf_engine_collisions(e), step = chunk;
			if (cur < mark && cur + step > mark)
				step = mark - cur;   /* stop exactly at the digest mark */
			rc = gf_engine_advance(e, step, INFINITY);
			if (gf_engine_collisions(e) == mark)
				digest = gf_engine_digest(e);
			w = now() - w0;
			if (gf_engine_collisions(e) - cw >= WINDOW_PER_DISK * n && w >= WINDOW_S)
				break;
		}
		rates[k] = (double)(gf_engine_collisions(e) - cw) / w;
		wall += w;
	}
	uint64_t dc = gf_engine_collisions(e) - c0, dev = gf_engine_events(e) - ev0;
	if (rc < 0)
		snprintf(row, sizeof(row), "| %lld | %.2f | %s | %.3f | failed: %s | | | | | |\n",
			 (long long)n_disks, nu, name, tcreate, gf_engine_error(e));
	else {
		/* median and best of the windows (WINDOWS = 3: sort three) */
		for (int a = 0; a < WINDOWS; a++)
			for (int b = a + 1; b < WINDOWS; b++)
				if (rates[b] < rates[a]) { double t = rates[a]; rates[a] = rates[b]; rates[b] = t; }
		snprintf(row, sizeof(row),
			 "| %lld | %.2f | %s | %.3f | %.3g | %.3g | %.3f | %.0f | %llu | %.2f |\n",
			 (long long)n_disks, nu, name, tcreate, rates[WINDOWS / 2], rates[WINDOWS - 1],
			 dc ? (double)dev / (double)dc : NAN,
			 r0 >= 0 && r1 >= 0 ? (double)(r1 - r0) / (double)n : NAN,
			 (unsigned long long)dc, wall);
	}
	emit(out, row);
	if (show_digest && rc == 0)
		printf("digest %016llx after %llu collisions (creation, warm-up of 2 per disk, then %d per disk)\n",
		       (unsigned long long)digest, (unsigned long long)mark, DIGEST_PER_DISK);
	gf_engine_free(e);
	return rc < 0;
}

int main(int argc, char **argv)
{
	int quick = 0;
	const char *outpath = NULL;
	for (int k = 1; k < argc; k++) {
		if (!strcmp(argv[k], "--quick"))
			quick = 1;
		else if (!strcmp(argv[k], "--out") && k + 1 < argc)
			outpath = argv[++k];
		else if (!strcmp(argv[k], "--case") && k + 3 < argc) {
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
			show_digest = 1;
			emit(NULL, TABLE_HEAD);
			return run_case(NULL, n, nu, sheared ? "sheared, e = 0.7" : "elastic, unsheared",
					sheared ? 0.7 : 1.0, sheared ? 1.0 : 0.0);
		} else if (!strcmp(argv[k], "--help") || !strcmp(argv[k], "-h")) {
			printf("Usage: bench [--quick] [--out FILE]\n"
			       "       bench --case N NU elastic|sheared\n"
			       "Engine throughput for N x nu x {elastic unsheared, sheared e=0.7};\n"
			       "prints a markdown table (and writes it to FILE).  --case runs one\n"
			       "case and prints the engine digest after it (same digest, same events).\n");
			return 0;
		} else {
			fprintf(stderr, "bench: unknown argument '%s' (usage: bench [--quick] [--out FILE])\n",
				argv[k]);
			return 2;
		}
	}
	FILE *out = NULL;
	if (outpath && !(out = fopen(outpath, "w"))) {
		perror(outpath);
		return 2;
	}
	static const int64_t ns[] = { 1024, 16384, 262144, 1000000 };
	static const double nus[] = { 0.5, 0.8 };
	static const struct { const char *name; double e, rate; } modes[] = {
		{ "elastic, unsheared", 1.0, 0.0 },
		{ "sheared, e = 0.7", 0.7, 1.0 },
	};
	int nn = quick ? 2 : 4, status = 0;
	char row[2048];
	emit(out, TABLE_HEAD);
	for (int a = 0; a < nn; a++)
		for (int b = 0; b < 2; b++)
			for (int m = 0; m < 2; m++) {
				/* each case in its own process, so that VmRSS starts from
				 * the same baseline (no heap reused from the previous case) */
				fflush(stdout);
				if (out)
					fflush(out);
				pid_t pid = fork();
				if (pid < 0) {
					perror("fork");
					return 1;
				}
				if (pid == 0)
					_exit(run_case(out, ns[a], nus[b], modes[m].name, modes[m].e, modes[m].rate));
				int ws = 0;
				if (waitpid(pid, &ws, 0) < 0 || !WIFEXITED(ws) || WEXITSTATUS(ws) != 0) {
					if (!WIFEXITED(ws)) {
						snprintf(row, sizeof(row), "| %lld | %.2f | %s | crashed (signal %d) | | | | | | |\n",
							 (long long)ns[a], nus[b], modes[m].name,
							 WIFSIGNALED(ws) ? WTERMSIG(ws) : 0);
						emit(out, row);
					}
					status = 1;
				}
			}
	if (out)
		fclose(out);
	return status;
}
