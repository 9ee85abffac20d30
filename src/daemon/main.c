/* main.c - granflowd: load or resume the scene, drive the run in slices,
 * serve the control socket between slices, snapshot, write results.
 *
 * Modules are set up in dependency order (scene, state directory, control
 * socket, run) and torn down in reverse.  Exit status: 0 finished or
 * stopped with a final snapshot, 2 bad input, 3 I/O failure (including a
 * failed final snapshot), 4 numerical failure (DESIGN.md).
 *
 * Snapshot rule: a failed periodic snapshot (every snapshots.every_collisions
 * collisions, every snapshots.every_seconds wall seconds, `checkpoint`,
 * SIGUSR1) is reported and retried at the next interval while the run goes
 * on; the older snapshots stay.  A failed final snapshot (on `stop`,
 * SIGTERM/SIGINT or at the end of the run) makes the exit status 3.  A
 * failed (numerical) state is never snapshotted.
 */
#include <errno.h>
#include <getopt.h>
#include <limits.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#ifdef GF_HAVE_SYSTEMD
#include <systemd/sd-daemon.h>
#endif

#include "granflow/granflow.h"
#include "granflow/io.h"
#include "granflow/protocol.h"
#include "control.h"

#define EXIT_BADINPUT 2
#define EXIT_IO 3
#define EXIT_NUMERIC 4

#define SLICE_SECONDS 0.05      /* the socket is served at least this often */
#define SLICE_MIN 1000
#define SLICE_MAX 100000000ull
#define NOTIFY_STATUS_SECONDS 5.0

/* Set by signal handlers, read by the main loop. */
static volatile sig_atomic_t stop_signal;      /* first SIGTERM/SIGINT */
static volatile sig_atomic_t stop_signals;     /* how many arrived */
static volatile sig_atomic_t checkpoint_signal; /* SIGUSR1 */
static volatile sig_atomic_t final_written;    /* the final snapshot is on disk */

static void on_stop_signal(int sig)
{
	/* The second one exits at once: 0 if the final snapshot is already
	 * written, else 3 (the older snapshots are intact). */
	if (stop_signals++ > 0)
		_exit(final_written ? 0 : EXIT_IO);
	stop_signal = sig;
}

static void on_usr1(int sig) { (void)sig; checkpoint_signal = 1; }

static double wall_clock(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* ------------------------------------------------------------ logging */

static int progress_visible; /* a progress line without '\n' is on stderr */

static void logmsg(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
static void logmsg(const char *fmt, ...)
{
	va_list ap;
	if (progress_visible) {
		fputs("\r\033[K", stderr);
		progress_visible = 0;
	}
	fputs("granflowd: ", stderr);
	va_start(ap, fmt);
	vfprintf(stderr, fmt, ap);
	va_end(ap);
	fputc('\n', stderr);
}

static void notify(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
static void notify(const char *fmt, ...)
{
#ifdef GF_HAVE_SYSTEMD
	char buf[512];
	va_list ap;
	va_start(ap, fmt);
	vsnprintf(buf, sizeof(buf), fmt, ap);
	va_end(ap);
	sd_notify(0, buf);
#else
	(void)fmt;
#endif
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
"every average with its standard error.  While it runs, granflowctl talks to\n"
"it over the control socket (status, get, series, observables, checkpoint,\n"
"stop, help).\n"
"\n"
"Options:\n"
"  --set KEY=VALUE   override one scene key (dotted path, VALUE read as YAML,\n"
"                    e.g. --set particles.count=4096 --set observables=[stress]);\n"
"                    repeatable, applied in order after the scene file\n"
"  --state-dir DIR   where results and snapshots go\n"
"                    (default $STATE_DIRECTORY under systemd, else ./granflow-state)\n"
"  --socket PATH     control socket, mode 0600 (default $RUNTIME_DIRECTORY/control.sock\n"
"                    under systemd, else STATE_DIR/control.sock)\n"
"  --group-access    socket mode 0660: members of granflowd's group may use it too\n"
"  --resume FILE|latest  continue a run from a snapshot; `latest` takes the newest\n"
"                    STATE_DIR/snapshots/snap-*.h5 that loads (damaged ones are\n"
"                    skipped and logged) and starts a fresh run if there is none\n"
"                    (exit 2 if every one is damaged).\n"
"                    The scene comes from the snapshot; a SCENE.yaml or --set given\n"
"                    as well must resolve to the same scene, else exit 2\n"
"  --check           validate the scene, print it fully resolved, exit\n"
"  --progress / --no-progress  force the progress line on or off\n"
"                    (default: on when stderr is a terminal)\n"
"  -h, --help        this text\n"
"  --version         program version\n"
"\n"
"Snapshots (STATE_DIR/snapshots/snap-<collisions>.h5, the newest snapshots.keep\n"
"kept) are written every snapshots.every_collisions collisions and every\n"
"snapshots.every_seconds wall seconds (0 = off), on `granflowctl checkpoint`, on\n"
"SIGUSR1 (the run goes on), at the end of the run, and on `granflowctl stop` or\n"
"the first SIGTERM/SIGINT (then results.h5 is written and granflowd exits 0).\n"
"A second SIGTERM/SIGINT exits at once: status 0 if the final snapshot was\n"
"already written, else 3.  A failed periodic snapshot is reported and retried at\n"
"the next interval, the older snapshots stay; a failed final snapshot on\n"
"stop/SIGTERM/end of run makes the exit status 3.  A numerically failed state\n"
"is never snapshotted.\n"
"\n"
"Exit status: 0 finished (or stopped after a final snapshot), 2 bad input,\n"
"3 I/O failure, 4 numerical failure (overlap, non-finite value, or inelastic\n"
"collapse the TC model did not stop; the last good snapshot is kept).\n");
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

static char *scene_text(const gf_scene *s)
{
	int need = gf_scene_format(s, NULL, 0);
	char *text = malloc((size_t)need + 1);
	if (text)
		gf_scene_format(s, text, (size_t)need + 1);
	return text;
}

/* ------------------------------------------------------------ the daemon */

struct daemon {
	gf_run *run;
	const char *state_dir;
	int show_progress;
	double rate;                 /* collisions per wall second, 1 s windows */
	double slice_rate;           /* smoothed rate of the slices themselves */
	char last_snap[4096];        /* newest snapshot written or loaded; "" if none */
	uint64_t last_snap_collisions;
	int stop_requested;          /* by `stop` */
	int stop_snapshot_failed;    /* the snapshot of `stop` failed */
	uint64_t digest_at;          /* collisions at which digest was computed */
	double digest_wall;          /* and when: status recomputes it at most every 5 s */
	uint64_t digest;
	int digest_valid;
	gf_store *store;             /* STATE_DIR/series.h5, NULL if it could not be opened */
};

static int daemon_snapshot(struct daemon *d, char *ret_path, size_t pathlen, char *err, size_t errlen)
{
	char path[4096];
	if (gf_run_phase(d->run) == GF_PHASE_FAILED) {
		snprintf(err, errlen, "the run failed (%s); a failed state is never snapshotted",
			 gf_engine_error(gf_run_engine(d->run)));
		return -EINVAL;
	}
	/* the series store first: the snapshot records how much of it is written */
	int rc = d->store ? gf_store_append(d->store, d->run, 1, err, errlen) : 0;
	if (rc < 0)
		return rc;
	rc = gf_snapshot_write(d->state_dir, d->run, gf_run_scene(d->run)->snap_keep,
			       path, sizeof(path), err, errlen);
	if (rc < 0)
		return rc;
	snprintf(d->last_snap, sizeof(d->last_snap), "%s", path);
	d->last_snap_collisions = gf_engine_collisions(gf_run_engine(d->run));
	if (ret_path)
		snprintf(ret_path, pathlen, "%s", path);
	return 0;
}

/* A snapshot outside the control socket; logs a failure once. */
static int daemon_snapshot_logged(struct daemon *d, const char *why, int quiet)
{
	char err[1024];
	int rc = daemon_snapshot(d, NULL, 0, err, sizeof(err));
	if (rc < 0)
		logmsg("Failed to write the %s snapshot: %s", why, err);
	else if (!quiet)
		logmsg("%s snapshot %s", why, d->last_snap);
	return rc;
}

/* The series store (state helper): opened once the run is made or resumed.
 * Without it (a resumed run whose store is missing or damaged, a full disk)
 * the run keeps its series in memory and in its snapshots, and results.h5
 * has only what the run holds: said once in the log. */
static void daemon_store_open(struct daemon *d)
{
	char err[1024];
	if (gf_store_open(d->state_dir, d->run, &d->store, err, sizeof(err)) < 0) {
		d->store = NULL;
		logmsg("%s The series continue in memory and in the snapshots; results.h5 will hold "
		       "only their points from now on.", err);
	}
}

/* Hand new series points to the store once enough have gathered. */
static void daemon_store_append(struct daemon *d)
{
	char err[1024];
	if (d->store && gf_store_append(d->store, d->run, 0, err, sizeof(err)) < 0) {
		logmsg("%s The series continue in memory and in the snapshots.", err);
		d->store = gf_store_close(d->store);
	}
}

static void ctl_status(void *ctx, control_status *ret)
{
	struct daemon *d = ctx;
	gf_engine *e = gf_run_engine(d->run);
	uint64_t c = gf_engine_collisions(e), rem = gf_run_remaining(d->run);
	double rate = d->rate > 0 ? d->rate : d->slice_rate;
	/* the digest is O(N): for polling clients, recompute it at most every 5 s
	 * (and whenever the run has finished); `digest_at` says which state it is */
	double w = wall_clock();
	if (!d->digest_valid || (d->digest_at != c &&
				 (w - d->digest_wall > 5.0 || gf_run_phase(d->run) >= GF_PHASE_DONE))) {
		d->digest = gf_run_digest(d->run);
		d->digest_at = c;
		d->digest_wall = w;
		d->digest_valid = 1;
	}
	ret->scene = gf_run_scene(d->run)->name;
	ret->phase = gf_phase_name(gf_run_phase(d->run));
	ret->collisions = c;
	ret->time = gf_engine_time(e);
	ret->rate = rate;
	ret->eta = gf_run_phase(d->run) >= GF_PHASE_DONE ? 0 :
		   rem > 0 && rate > 0 ? (double)rem / rate : NAN;
	ret->last_snapshot = d->last_snap[0] ? d->last_snap : NULL;
	ret->digest = d->digest;
}

static const gf_series *ctl_series(void *ctx, int which)
{
	struct daemon *d = ctx;
	return gf_run_series(d->run, which);
}

static void ctl_report(void *ctx, gf_report *ret)
{
	struct daemon *d = ctx;
	gf_run_report(d->run, ret);
}

static int ctl_crystal(void *ctx, gf_crystal_report *ret)
{
	struct daemon *d = ctx;
	return gf_run_crystal(d->run, ret);
}

static int ctl_checkpoint(void *ctx, char *ret_path, size_t pathlen, char *err, size_t errlen)
{
	struct daemon *d = ctx;
	int rc = daemon_snapshot(d, ret_path, pathlen, err, errlen);
	if (rc < 0)
		logmsg("Failed to write the requested snapshot: %s", err);
	else
		logmsg("checkpoint: snapshot %s", d->last_snap);
	return rc;
}

static int ctl_stop(void *ctx, char *ret_path, size_t pathlen, char *err, size_t errlen)
{
	struct daemon *d = ctx;
	d->stop_requested = 1;
	int rc = daemon_snapshot(d, ret_path, pathlen, err, errlen);
	if (rc < 0) {
		d->stop_snapshot_failed = 1;
		logmsg("stop requested; Failed to write the final snapshot: %s", err);
	} else {
		logmsg("stop requested; final snapshot %s", d->last_snap);
	}
	return rc;
}

/* --------------------------------------------------------- progress, summary */

/* Issue 9: what each run.target_error entry still needs, for the progress line. */
static void progress_targets(const gf_report *rep)
{
	for (int k = 0; k < GF_AVG_COUNT; k++) {
		if (!rep->have[k] || !(rep->target[k] > 0))
			continue;
		if (!isfinite(rep->need_collisions[k]))
			fprintf(stderr, "  %s→%g: too short to tell", gf_avg_name(k), rep->target[k]);
		else if (rep->need_collisions[k] == 0)
			fprintf(stderr, "  %s→%g: reached", gf_avg_name(k), rep->target[k]);
		else
			fprintf(stderr, "  %s→%g: needs %.3g coll, t %.3g, %.0f s", gf_avg_name(k),
				rep->target[k], rep->need_collisions[k], rep->need_time[k], rep->need_wall[k]);
	}
}

static void progress(struct daemon *d, int final)
{
	gf_run *r = d->run;
	gf_report rep;
	gf_run_report(r, &rep);
	const gf_series *ts = gf_run_series(r, GF_SERIES_T);
	double T = ts && ts->n ? ts->value[ts->n - 1] : NAN;
	char eta[32];
	uint64_t rem = gf_run_remaining(r);
	fmt_eta(eta, sizeof(eta), rem > 0 && d->rate > 0 ? (double)rem / d->rate : NAN);
	fprintf(stderr, "\r[%s] %.4g collisions  %.3g/s  ETA %s  T=%.4g", gf_phase_name(rep.phase),
		(double)rep.collisions, d->rate, eta, T);
	if (rep.have[GF_AVG_N1] && isfinite(rep.avg[GF_AVG_N1].mean)) {
		if (rep.avg[GF_AVG_N1].status == GF_ERR_OK)
			fprintf(stderr, "  N1=%.4f±%.4f", rep.avg[GF_AVG_N1].mean, rep.avg[GF_AVG_N1].err);
		else
			fprintf(stderr, "  N1=%.4f±(too short)", rep.avg[GF_AVG_N1].mean);
	}
	progress_targets(&rep);
	fprintf(stderr, "\033[K%s", final ? "\n" : "");
	progress_visible = !final;
}

static void notify_status(struct daemon *d)
{
	gf_report rep;
	gf_run_report(d->run, &rep);
	const gf_series *ts = gf_run_series(d->run, GF_SERIES_T);
	double T = ts && ts->n ? ts->value[ts->n - 1] : NAN;
	if (rep.have[GF_AVG_N1] && isfinite(rep.avg[GF_AVG_N1].mean))
		notify("STATUS=%s: %llu collisions, T=%.4g, N1=%.4f±%.4f", gf_phase_name(rep.phase),
		       (unsigned long long)rep.collisions, T, rep.avg[GF_AVG_N1].mean,
		       rep.avg[GF_AVG_N1].err);
	else
		notify("STATUS=%s: %llu collisions, T=%.4g", gf_phase_name(rep.phase),
		       (unsigned long long)rep.collisions, T);
}

/* The summary's table of averages (issue 9): a mean, its error or "too
 * short" (with the reason), effective independent samples, correlation
 * time in 1/gamma and collisions per disk, drift z; then what each
 * run.target_error entry still needs. */
static void print_averages(const gf_report *rep)
{
	printf("\n  %-20s %14s %12s %8s %9s %9s %8s\n", "average", "mean", "stderr", "n_eff",
	       "tau", "tau coll", "drift z");
	for (int k = 0; k < GF_AVG_COUNT; k++) {
		const gf_estimate *e = &rep->avg[k];
		if (!rep->have[k])
			continue;
		printf("  %-20s %14.6g ", gf_avg_name(k), e->mean);
		if (e->status == GF_ERR_OK)
			printf("%12.3g", e->err);
		else
			printf("%12s", e->status == GF_ERR_TOO_SHORT ? "too short" : gf_err_reason(e->status));
		printf(" %8.1f %9.3g %9.3g %8.2f\n", e->n_eff, rep->tau_time[k], rep->tau_collisions[k],
		       rep->drift_z[k]);
	}
	for (int k = 0; k < GF_AVG_COUNT; k++) {
		if (!rep->have[k] || !(rep->target[k] > 0))
			continue;
		if (rep->avg[k].status != GF_ERR_OK)
			printf("  target %s +-%g: error too short to tell; needed: unknown\n",
			       gf_avg_name(k), rep->target[k]);
		else if (rep->need_collisions[k] == 0)
			printf("  target %s +-%g: reached (%.3g)\n", gf_avg_name(k), rep->target[k],
			       rep->avg[k].err);
		else
			printf("  target %s +-%g: needed %.4g more collisions, t = %.4g, %.4g wall s\n",
			       gf_avg_name(k), rep->target[k], rep->need_collisions[k], rep->need_time[k],
			       rep->need_wall[k]);
	}
}

/* wall: seconds this process ran, c_start: collisions it started from */
static void print_summary(gf_run *r, const gf_report *rep, double wall, uint64_t c_start)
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
	       wall > 0 ? (double)(rep->collisions - c_start) / wall : 0.0);
	if (c_start > 0)
		printf("  resumed at %llu collisions\n", (unsigned long long)c_start);
	printf("  measured: %llu collisions over t = %.6g; TC model made %llu collisions elastic\n",
	       (unsigned long long)rep->measured_collisions, rep->measured_time,
	       (unsigned long long)rep->tc_elastic);
	printf("  digest 0x%016llx\n", (unsigned long long)gf_run_digest(r));
	printf("  %s\n", rep->verdict);
	if (rep->stop_reason != GF_STOP_NONE)
		printf("  %s (%s)\n", rep->stopped, gf_stop_name(rep->stop_reason));
	if (rep->targets_met)
		printf("  stopped early: every run.target_error was reached\n");
	print_averages(rep);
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
				if (rep->have[show[q]]) {
					if (row->status[show[q]] == GF_ERR_OK)
						printf(" %10.3g", row->err[show[q]]);
					else
						printf(" %10s", "too short");
				}
			printf("\n");
		}
	}
	fflush(stdout);
}

static int write_results(gf_run *r, const char *state_dir, const gf_report *rep, gf_store *store)
{
	char path[PATH_MAX + 32], err[512];
	const gf_scene *s = gf_run_scene(r);
	gf_engine *e = gf_run_engine(r);
	char *text = scene_text(s);
	if (!text)
		return -ENOMEM;
	snprintf(path, sizeof(path), "%s/results.h5", state_dir);
	gf_results_meta meta = {
		.time = rep->time, .collisions = rep->collisions, .sigma = gf_engine_sigma(e),
		.box_length = 1.0, .shear_rate = s->shear_rate, .restitution = s->restitution,
		.area_fraction = s->area_fraction, .le_offset = gf_engine_le_offset(e),
		.scene_text = text, .program = "granflow", .version = GF_VERSION_STRING,
	};
	/* whole series: from the store, the run holds only their tails */
	const gf_series *series[GF_SERIES_COUNT];
	gf_series *full[GF_SERIES_COUNT] = { NULL };
	int rc = 0;
	for (int k = 0; k < GF_SERIES_COUNT; k++) {
		series[k] = gf_run_series(r, k);
		if (store && rc == 0 && (rc = gf_store_series(store, r, k, &full[k], err, sizeof(err))) == 0)
			series[k] = full[k];
	}
	if (rc == 0)
		rc = gf_results_write(path, &meta, rep, series, r, err, sizeof(err));
	for (int k = 0; k < GF_SERIES_COUNT; k++)
		gf_store_series_free(full[k]);
	free(text);
	if (rc < 0) {
		logmsg("Failed to write results: %s", err);
		return rc;
	}
	printf("\n  results: %s\n", path);
	return 0;
}

/* ------------------------------------------------------------ start-up */

/* Compare the scene given on the command line with the snapshot's; on a
 * difference write a sentence naming the first differing line. */
static int scene_same(const gf_scene *given, const gf_scene *snap, const char *snap_path,
		      char *err, size_t errlen)
{
	char *a = scene_text(given), *b = scene_text(snap);
	int same = a && b && !strcmp(a, b);
	if (a && b && !same) {
		const char *p = a, *q = b;
		int line = 1;
		while (*p && *p == *q) {
			if (*p == '\n')
				line++;
			p++;
			q++;
		}
		while (p > a && p[-1] != '\n') p--;
		while (q > b && q[-1] != '\n') q--;
		int lp = (int)strcspn(p, "\n"), lq = (int)strcspn(q, "\n");
		snprintf(err, errlen, "the scene given on the command line differs from the one in "
			 "snapshot %s (resolved scene line %d: given '%.*s', snapshot '%.*s'); "
			 "resume without SCENE.yaml and --set, or start a fresh run in another "
			 "state directory", snap_path, line, lp > 200 ? 200 : lp, p,
			 lq > 200 ? 200 : lq, q);
	} else if (!same) {
		snprintf(err, errlen, "out of memory comparing scenes");
	}
	free(a);
	free(b);
	return same;
}

/* Print each line of a skipped-snapshot log. */
static void log_lines(const char *text)
{
	while (text && *text) {
		int n = (int)strcspn(text, "\n");
		if (n > 0)
			logmsg("%.*s", n, text);
		text += n;
		if (*text == '\n')
			text++;
	}
}

int main(int argc, char **argv)
{
	enum { OPT_SET = 256, OPT_STATE, OPT_SOCKET, OPT_RESUME, OPT_CHECK, OPT_PROGRESS,
	       OPT_NOPROGRESS, OPT_VERSION, OPT_GROUP };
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
		{ "group-access", no_argument, NULL, OPT_GROUP },
		{ NULL, 0, NULL, 0 },
	};
	char err[8192];
	const char *state_dir = getenv("STATE_DIRECTORY");
	const char *resume = NULL, *socket_path = NULL;
	char socket_buf[PATH_MAX + 64];
	int check = 0, show_progress = isatty(2);
	char **sets = calloc((size_t)argc + 1, sizeof(*sets));
	int nsets = 0, c;
	if (!sets)
		return EXIT_IO;
	opterr = 0; /* a wrong option: one line of our own (below) */
	while ((c = getopt_long(argc, argv, ":h", opts, NULL)) != -1) {
		switch (c) {
		case OPT_GROUP: control_set_group_access(1); break;
		case OPT_SET: sets[nsets++] = optarg; break;
		case OPT_STATE: state_dir = optarg; break;
		case OPT_SOCKET: socket_path = optarg; break;
		case OPT_RESUME: resume = optarg; break;
		case OPT_CHECK: check = 1; break;
		case OPT_PROGRESS: show_progress = 1; break;
		case OPT_NOPROGRESS: show_progress = 0; break;
		case 'h': usage(stdout); free(sets); return 0;
		case OPT_VERSION: printf("granflowd %s\n", GF_VERSION_STRING); free(sets); return 0;
		default:
			if (optopt && c == '?')
				fprintf(stderr, "granflowd: unknown option '-%c'; see 'granflowd --help'\n", optopt);
			else
				fprintf(stderr, "granflowd: %s option '%s'; see 'granflowd --help'\n",
					c == ':' ? "missing the argument of" : "unknown", argv[optind - 1]);
			free(sets);
			return EXIT_BADINPUT;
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
	int scene_given = optind < argc || nsets > 0;

	/* 1. the scene of the command line */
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
		char *text = scene_text(&scene);
		if (!text)
			return EXIT_IO;
		fputs(text, stdout);
		free(text);
		return 0;
	}

	/* 2. the state directory */
	int rc = mkdir_p(state_dir);
	if (rc < 0) {
		fprintf(stderr, "granflowd: cannot create state directory %s: %s\n", state_dir, strerror(-rc));
		return EXIT_IO;
	}
	/* absolute, so snapshot paths in replies mean the same to every client */
	char state_abs[PATH_MAX];
	if (realpath(state_dir, state_abs))
		state_dir = state_abs;

	struct sigaction sa = { .sa_handler = on_stop_signal };
	sigemptyset(&sa.sa_mask);
	sigaction(SIGINT, &sa, NULL);
	sigaction(SIGTERM, &sa, NULL);
	sa.sa_handler = on_usr1;
	sigaction(SIGUSR1, &sa, NULL);
	signal(SIGPIPE, SIG_IGN);

	/* 3. the control socket: binding it first also keeps a second daemon
	 * off a state directory whose socket is live */
	struct daemon d = { .state_dir = state_dir, .show_progress = show_progress };
	control_ops ops = { .ctx = &d, .status = ctl_status, .series = ctl_series,
			    .report = ctl_report, .crystal = ctl_crystal, .checkpoint = ctl_checkpoint, .stop = ctl_stop };
	if (!socket_path) {
		const char *rt = getenv("RUNTIME_DIRECTORY");
		if (rt && *rt)
			snprintf(socket_buf, sizeof(socket_buf), "%s/%s", rt, GF_PROTO_SOCKET_NAME);
		else
			snprintf(socket_buf, sizeof(socket_buf), "%s/%s", state_dir, GF_PROTO_SOCKET_NAME);
		socket_path = socket_buf;
	}
	control *ctl = NULL;
	rc = control_init(socket_path, &ops, &ctl, err, sizeof(err));
	if (rc < 0) {
		fprintf(stderr, "granflowd: Failed to set up the control socket: %s\n", err);
		return rc == -EADDRINUSE ? EXIT_BADINPUT : EXIT_IO;
	}

	/* 4. the run: resumed or new */
	int status = 0;
	gf_run *run = NULL;
	if (resume) {
		gf_scene snap_scene;
		char path[4096], log[8192] = "";
		if (!strcmp(resume, "latest")) {
			rc = gf_snapshot_load_latest(state_dir, &snap_scene, &run, path, sizeof(path),
						     log, sizeof(log), err, sizeof(err));
			log_lines(log);
			if (rc == -ENOENT) {
				logmsg("--resume latest: no snapshot in %s/snapshots yet; starting a fresh run",
				       state_dir);
				run = NULL;
			} else if (rc < 0) {
				/* every snapshot damaged (-EINVAL) needs a human: exit 2
				 * keeps systemd from restarting into the same refusal */
				logmsg("%s", err);
				status = rc == -EINVAL ? EXIT_BADINPUT : EXIT_IO;
				goto out;
			}
		} else {
			snprintf(path, sizeof(path), "%s", resume);
			rc = gf_snapshot_load(resume, &snap_scene, &run, err, sizeof(err));
			if (rc < 0) {
				logmsg("%s", err);
				status = rc == -EINVAL || rc == -ENOENT ? EXIT_BADINPUT : EXIT_IO;
				goto out;
			}
		}
		if (run) {
			if (scene_given && !scene_same(&scene, &snap_scene, path, err, sizeof(err))) {
				logmsg("%s", err);
				status = EXIT_BADINPUT;
				goto out;
			}
			snprintf(d.last_snap, sizeof(d.last_snap), "%s", path);
			d.last_snap_collisions = gf_engine_collisions(gf_run_engine(run));
			logmsg("resuming from %s (%llu collisions, %s)", path,
			       (unsigned long long)d.last_snap_collisions, gf_phase_name(gf_run_phase(run)));
		}
	}
	if (!run) {
		rc = gf_run_new(&scene, &run, err, sizeof(err));
		if (rc < 0) {
			fprintf(stderr, "granflowd: %s\n", err);
			status = rc == -ENOMEM ? EXIT_IO : rc == -EDOM ? EXIT_NUMERIC : EXIT_BADINPUT;
			goto out;
		}
	}
	d.run = run;
	const gf_scene *s = gf_run_scene(run);
	daemon_store_open(&d);

	notify("READY=1");
	uint64_t wd_usec = 0;
#ifdef GF_HAVE_SYSTEMD
	if (sd_watchdog_enabled(0, &wd_usec) <= 0)
		wd_usec = 0;
#endif

	/* 5. the main loop: slices of about SLICE_SECONDS, the socket in between */
	gf_engine *eng = gf_run_engine(run);
	uint64_t snap_every = s->snap_every_collisions > 0 ?
			      (uint64_t)llround(s->snap_every_collisions) : 0;
	if (s->snap_every_collisions > 0 && snap_every == 0)
		snap_every = 1;
	uint64_t next_snap = snap_every ? (gf_engine_collisions(eng) / snap_every + 1) * snap_every : 0;
	double w0 = wall_clock(), last_print = 0, t_prog = w0, last_snap_wall = w0;
	double last_status = 0, last_wd = 0;
	uint64_t c_start = gf_engine_collisions(eng), c_prog = c_start, slice = SLICE_MIN;
	while (gf_run_phase(run) <= GF_PHASE_MEASURING && !stop_signal && !d.stop_requested) {
		if (checkpoint_signal) {
			checkpoint_signal = 0;
			daemon_snapshot_logged(&d, "SIGUSR1", 0);
		}
		uint64_t c0 = gf_engine_collisions(eng), n = slice;
		if (snap_every && next_snap > c0 && next_snap - c0 < n)
			n = next_snap - c0;
		double t0 = wall_clock();
		rc = gf_run_step(run, n, t0);
		double now = wall_clock();
		uint64_t c1 = gf_engine_collisions(eng);
		if (rc < 0) {
			logmsg("numerical failure: %s", gf_engine_error(eng));
			if (d.last_snap[0])
				logmsg("the last good snapshot is %s", d.last_snap);
			status = EXIT_NUMERIC;
			break;
		}
		if (c1 > c0 && now > t0) {
			double r = (double)(c1 - c0) / (now - t0);
			d.slice_rate = d.slice_rate > 0 ? 0.7 * d.slice_rate + 0.3 * r : r;
			double want = d.slice_rate * SLICE_SECONDS;
			slice = want < SLICE_MIN ? SLICE_MIN : want > SLICE_MAX ? SLICE_MAX : (uint64_t)want;
		}
		if (now - t_prog > 1.0) {
			d.rate = (double)(c1 - c_prog) / (now - t_prog);
			c_prog = c1;
			t_prog = now;
		}
		daemon_store_append(&d);
		if (gf_run_phase(run) <= GF_PHASE_MEASURING) {
			if (snap_every && c1 >= next_snap) {
				next_snap = (c1 / snap_every + 1) * snap_every;
				daemon_snapshot_logged(&d, "periodic", 1);
				last_snap_wall = wall_clock();
			}
			if (s->snap_every_seconds > 0 && now - last_snap_wall >= s->snap_every_seconds) {
				daemon_snapshot_logged(&d, "periodic", 1);
				last_snap_wall = wall_clock();
			}
		}
		control_poll(ctl, 0);
		if (wd_usec && (now - last_wd) * 1e6 >= (double)wd_usec / 4) {
			notify("WATCHDOG=1");
			last_wd = now;
		}
		if (now - last_status >= NOTIFY_STATUS_SECONDS) {
			notify_status(&d);
			last_status = now;
		}
		if (show_progress && now - last_print > 0.5) {
			progress(&d, 0);
			last_print = now;
		}
	}
	double wall = wall_clock() - w0;
	notify("STOPPING=1");
	/* the reply to `stop` goes out before the (slower) results */
	control_flush(ctl, 1000);
	if (show_progress)
		progress(&d, 1);

	/* 6. the final snapshot, unless the state failed or is already on disk */
	if (status == 0) {
		const char *why = d.stop_requested ? NULL : stop_signal ? "final (signal)" : "final";
		if (d.stop_requested) {
			if (d.stop_snapshot_failed)
				status = EXIT_IO;
		} else if (d.last_snap[0] && d.last_snap_collisions == gf_engine_collisions(eng) &&
			   access(d.last_snap, F_OK) == 0) {
			/* unchanged since the snapshot written or loaded */
		} else if (daemon_snapshot_logged(&d, why, 0) < 0) {
			status = EXIT_IO;
		}
		final_written = status == 0;
	}
	if (stop_signal)
		logmsg("stopped by %s; writing what was measured so far",
		       stop_signal == SIGINT ? "SIGINT" : "SIGTERM");
	gf_report rep;
	gf_run_report(run, &rep);
	print_summary(run, &rep, wall, c_start);
	if (write_results(run, state_dir, &rep, d.store) < 0 && status == 0)
		status = EXIT_IO;
out:
	control_flush(ctl, 1000);
	control_finish(ctl);
	gf_store_close(d.store);
	gf_run_free(run);
	return status;
}
