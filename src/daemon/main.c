/* main.c - granflowd: load the scene, drive the run in slices, write results.
 *
 * Modules are set up in dependency order (scene, state directory, run) and
 * torn down in reverse.  Exit status: 0 finished, 2 bad input, 3 I/O
 * failure, 4 numerical failure (DESIGN.md).
 */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "granflow/granflow.h"
#include "granflow/io.h"

#define EXIT_BADINPUT 2
#define EXIT_IO 3
#define EXIT_NUMERIC 4

static volatile sig_atomic_t stop_requested;

static void on_signal(int sig) { (void)sig; stop_requested = 1; }

static double wall_clock(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void usage(FILE *f)
{
	fprintf(f,
"Usage: granflowd [OPTIONS] [SCENE.yaml]\n"
"\n"
"Event-driven simulation of smooth inelastic hard disks in uniform shear flow\n"
"(Lees-Edwards boundaries), after Alam & Luding, Phys. Fluids 15, 2298 (2003).\n"
"Runs one scene in the foreground; without SCENE.yaml it runs the built-in\n"
"default scene (the paper's Fig. 1: N=1024, nu=0.5, e=0.7, 1000 + 15000\n"
"collisions per disk).  At the end it writes STATE_DIR/results.h5 and prints\n"
"every average with its standard error.\n"
"\n"
"Options:\n"
"  --set KEY=VALUE   override one scene key (dotted path, VALUE read as YAML,\n"
"                    e.g. --set particles.count=4096 --set observables=[stress]);\n"
"                    repeatable, applied in order after the scene file\n"
"  --state-dir DIR   where results (and snapshots) go\n"
"                    (default $STATE_DIRECTORY under systemd, else ./granflow-state)\n"
"  --socket PATH     control socket (default $RUNTIME_DIRECTORY/control.sock or\n"
"                    STATE_DIR/control.sock)\n"
"  --resume FILE|latest  continue a run from a snapshot\n"
"  --check           validate the scene, print it fully resolved, exit\n"
"  --progress / --no-progress  force the progress line on or off\n"
"                    (default: on when stderr is a terminal)\n"
"  -h, --help        this text\n"
"  --version         program version\n"
"\n"
"Exit status: 0 finished, 2 bad input, 3 I/O failure, 4 numerical failure\n"
"(overlap, non-finite value, or inelastic collapse the TC model did not stop).\n");
}

static int mkdir_p(const char *path)
{
	char buf[4096];
	if (snprintf(buf, sizeof(buf), "%s", path) >= (int)sizeof(buf))
		return -ENAMETOOLONG;
	for (char *p = buf + 1; *p; p++) {
		if (*p != '/')
			continue;
		*p = 0;
		if (mkdir(buf, 0755) < 0 && errno != EEXIST)
			return -errno;
		*p = '/';
	}
	if (mkdir(buf, 0755) < 0 && errno != EEXIST)
		return -errno;
	return 0;
}

static void fmt_eta(char *buf, size_t len, double s)
{
	if (!isfinite(s) || s < 0) {
		snprintf(buf, len, "--:--:--");
		return;
	}
	long t = (long)s;
	snprintf(buf, len, "%02ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
}

static void progress(gf_run *r, double rate, int final)
{
	gf_report rep;
	gf_run_report(r, &rep);
	const gf_series *ts = gf_run_series(r, GF_SERIES_T);
	double T = ts && ts->n ? ts->value[ts->n - 1] : NAN;
	char eta[32];
	uint64_t rem = gf_run_remaining(r);
	fmt_eta(eta, sizeof(eta), rem > 0 && rate > 0 ? (double)rem / rate : NAN);
	fprintf(stderr, "\r[%s] %.4g collisions  %.3g/s  ETA %s  T=%.4g", gf_phase_name(rep.phase),
		(double)rep.collisions, rate, eta, T);
	if (rep.have[GF_AVG_N1] && isfinite(rep.avg[GF_AVG_N1].mean))
		fprintf(stderr, "  N1=%.4f±%.4f", rep.avg[GF_AVG_N1].mean, rep.avg[GF_AVG_N1].err);
	fprintf(stderr, "\033[K%s", final ? "\n" : "");
}

static void print_summary(gf_run *r, const gf_report *rep, double wall)
{
	const gf_scene *s = gf_run_scene(r);
	gf_engine *e = gf_run_engine(r);
	printf("granflow %s: scene %s\n", GF_VERSION_STRING, s->name);
	printf("  N = %lld, nu = %.4f, e = %.4f, shear rate = %g, sigma = %.6g%s\n",
	       (long long)s->count, s->area_fraction, s->restitution, s->shear_rate,
	       gf_engine_sigma(e), gf_engine_small_mode(e) ? " (all-pairs mode)" : "");
	printf("  phase %s after %llu collisions (%.1f per disk), t = %.6g, %.1f s wall, %.3g collisions/s\n",
	       gf_phase_name(rep->phase), (unsigned long long)rep->collisions,
	       (double)rep->collisions / (double)s->count, rep->time, wall,
	       wall > 0 ? (double)rep->collisions / wall : 0.0);
	printf("  measured: %llu collisions over t = %.6g; TC model made %llu collisions elastic\n",
	       (unsigned long long)rep->measured_collisions, rep->measured_time,
	       (unsigned long long)rep->tc_elastic);
	printf("  %s\n", rep->verdict);
	if (rep->targets_met)
		printf("  stopped early: every run.target_error was reached\n");
	printf("\n  %-20s %14s %12s %8s %8s\n", "average", "mean", "stderr", "blocks", "drift z");
	for (int k = 0; k < GF_AVG_COUNT; k++) {
		if (!rep->have[k])
			continue;
		printf("  %-20s %14.6g %12.3g %8d %8.2f\n", gf_avg_name(k), rep->avg[k].mean,
		       rep->avg[k].err, rep->avg[k].blocks, rep->drift_z[k]);
	}
	if (rep->nrows > 0) {
		static const int show[] = { GF_AVG_T, GF_AVG_P, GF_AVG_MU, GF_AVG_N1, GF_AVG_N1_K, GF_AVG_N1_C };
		printf("\n  standard error against run time:\n  %8s %12s %10s %9s", "fraction",
		       "coll/disk", "time", "wall s");
		for (size_t q = 0; q < sizeof(show) / sizeof(show[0]); q++)
			if (rep->have[show[q]])
				printf(" %10s", gf_avg_name(show[q]));
		printf("\n");
		for (int i = 0; i < rep->nrows; i++) {
			const gf_ervt_row *row = &rep->rows[i];
			printf("  %8.4f %12.1f %10.4g %9.2f", row->fraction, row->collisions_per_disk,
			       row->sim_time, row->wall_seconds);
			for (size_t q = 0; q < sizeof(show) / sizeof(show[0]); q++)
				if (rep->have[show[q]])
					printf(" %10.3g", row->err[show[q]]);
			printf("\n");
		}
	}
	fflush(stdout);
}

static int write_results(gf_run *r, const char *state_dir, const gf_report *rep)
{
	char path[4096], err[512];
	char *scene_text = NULL;
	const gf_scene *s = gf_run_scene(r);
	gf_engine *e = gf_run_engine(r);
	int need = gf_scene_format(s, NULL, 0);
	scene_text = malloc((size_t)need + 1);
	if (!scene_text)
		return -ENOMEM;
	gf_scene_format(s, scene_text, (size_t)need + 1);
	snprintf(path, sizeof(path), "%s/results.h5", state_dir);
	gf_results_meta meta = {
		.time = rep->time, .collisions = rep->collisions, .sigma = gf_engine_sigma(e),
		.box_length = 1.0, .shear_rate = s->shear_rate, .restitution = s->restitution,
		.area_fraction = s->area_fraction, .le_offset = gf_engine_le_offset(e),
		.scene_text = scene_text, .program = "granflow", .version = GF_VERSION_STRING,
	};
	const gf_series *series[GF_SERIES_COUNT];
	for (int k = 0; k < GF_SERIES_COUNT; k++)
		series[k] = gf_run_series(r, k);
	int rc = gf_results_write(path, &meta, rep, series, err, sizeof(err));
	free(scene_text);
	if (rc < 0) {
		fprintf(stderr, "granflowd: %s\n", err);
		return rc;
	}
	printf("\n  results: %s\n", path);
	return 0;
}

int main(int argc, char **argv)
{
	enum { OPT_SET = 256, OPT_STATE, OPT_SOCKET, OPT_RESUME, OPT_CHECK, OPT_PROGRESS,
	       OPT_NOPROGRESS, OPT_VERSION };
	static const struct option opts[] = {
		{ "set", required_argument, NULL, OPT_SET },
		{ "state-dir", required_argument, NULL, OPT_STATE },
		{ "socket", required_argument, NULL, OPT_SOCKET },
		{ "resume", required_argument, NULL, OPT_RESUME },
		{ "check", no_argument, NULL, OPT_CHECK },
		{ "progress", no_argument, NULL, OPT_PROGRESS },
		{ "no-progress", no_argument, NULL, OPT_NOPROGRESS },
		{ "help", no_argument, NULL, 'h' },
		{ "version", no_argument, NULL, OPT_VERSION },
		{ NULL, 0, NULL, 0 },
	};
	char err[1024];
	const char *state_dir = getenv("STATE_DIRECTORY");
	const char *resume = NULL;
	int check = 0, show_progress = isatty(2);
	char **sets = calloc((size_t)argc + 1, sizeof(*sets));
	int nsets = 0, c;
	if (!sets)
		return EXIT_IO;
	while ((c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
		switch (c) {
		case OPT_SET: sets[nsets++] = optarg; break;
		case OPT_STATE: state_dir = optarg; break;
		case OPT_SOCKET: break; /* the control socket is served by a later version */
		case OPT_RESUME: resume = optarg; break;
		case OPT_CHECK: check = 1; break;
		case OPT_PROGRESS: show_progress = 1; break;
		case OPT_NOPROGRESS: show_progress = 0; break;
		case 'h': usage(stdout); free(sets); return 0;
		case OPT_VERSION: printf("granflowd %s\n", GF_VERSION_STRING); free(sets); return 0;
		default: usage(stderr); free(sets); return EXIT_BADINPUT;
		}
	}
	if (optind < argc - 1) {
		fprintf(stderr, "granflowd: only one scene file may be given (got '%s' and '%s')\n",
			argv[optind], argv[optind + 1]);
		free(sets);
		return EXIT_BADINPUT;
	}
	if (!state_dir || !*state_dir)
		state_dir = "./granflow-state";

	gf_scene scene;
	gf_scene_defaults(&scene);
	if (optind < argc && gf_scene_load_file(argv[optind], &scene, err, sizeof(err)) < 0) {
		fprintf(stderr, "granflowd: %s\n", err);
		free(sets);
		return EXIT_BADINPUT;
	}
	for (int k = 0; k < nsets; k++)
		if (gf_scene_set(&scene, sets[k], err, sizeof(err)) < 0) {
			fprintf(stderr, "granflowd: %s\n", err);
			free(sets);
			return EXIT_BADINPUT;
		}
	free(sets);
	if (gf_scene_validate(&scene, err, sizeof(err)) < 0) {
		fprintf(stderr, "granflowd: %s\n", err);
		return EXIT_BADINPUT;
	}
	if (check) {
		int need = gf_scene_format(&scene, NULL, 0);
		char *text = malloc((size_t)need + 1);
		if (!text)
			return EXIT_IO;
		gf_scene_format(&scene, text, (size_t)need + 1);
		fputs(text, stdout);
		free(text);
		return 0;
	}
	if (resume) {
		fprintf(stderr, "granflowd: --resume %s: snapshots are not implemented in this version "
			"(%s); start the run afresh\n", resume, GF_VERSION_STRING);
		return EXIT_BADINPUT;
	}
	int rc = mkdir_p(state_dir);
	if (rc < 0) {
		fprintf(stderr, "granflowd: cannot create state directory %s: %s\n", state_dir, strerror(-rc));
		return EXIT_IO;
	}

	struct sigaction sa = { .sa_handler = on_signal };
	sigemptyset(&sa.sa_mask);
	sigaction(SIGINT, &sa, NULL);
	sigaction(SIGTERM, &sa, NULL);

	gf_run *run = NULL;
	double w0 = wall_clock();
	rc = gf_run_new(&scene, &run, err, sizeof(err));
	if (rc < 0) {
		fprintf(stderr, "granflowd: %s\n", err);
		return rc == -ENOMEM ? EXIT_IO : rc == -EDOM ? EXIT_NUMERIC : EXIT_BADINPUT;
	}
	uint64_t slice = (uint64_t)scene.count * 4;
	if (slice < 20000) slice = 20000;
	double last_print = 0, t_prog = wall_clock(), rate = 0;
	uint64_t c_prog = 0;
	int status = 0;
	while (gf_run_phase(run) <= GF_PHASE_MEASURING && !stop_requested) {
		rc = gf_run_step(run, slice, wall_clock());
		double now = wall_clock();
		if (rc < 0) {
			if (show_progress)
				fputc('\n', stderr);
			fprintf(stderr, "granflowd: numerical failure: %s\n",
				gf_engine_error(gf_run_engine(run)));
			status = EXIT_NUMERIC;
			break;
		}
		if (now - t_prog > 1.0) {
			uint64_t cc = gf_engine_collisions(gf_run_engine(run));
			rate = (double)(cc - c_prog) / (now - t_prog);
			c_prog = cc;
			t_prog = now;
		}
		if (show_progress && now - last_print > 0.5) {
			progress(run, rate, 0);
			last_print = now;
		}
	}
	double wall = wall_clock() - w0;
	if (show_progress)
		progress(run, rate, 1);
	if (stop_requested)
		fprintf(stderr, "granflowd: stopped by signal; writing what was measured so far\n");
	gf_report rep;
	gf_run_report(run, &rep);
	print_summary(run, &rep, wall);
	if (write_results(run, state_dir, &rep) < 0 && status == 0)
		status = EXIT_IO;
	gf_run_free(run);
	return status;
}
