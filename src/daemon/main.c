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
 * on; the older snapshots stay.  A failed final snapshot (on `stop`, a
 * stopping signal or at the end of the run) makes the exit status 3.  A
 * failed (numerical) state is never snapshotted.
 *
 * Reliability (docs/reliability.md): an flock on STATE_DIR/lock for the
 * life of the process, stale temporaries removed at start, a run id in
 * STATE_DIR/run-id, snapshots and results, --resume latest restricted to
 * this run's consistent regular files, every catchable terminating signal
 * saving, umask 077, slices bounded by wall time.
 */
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <limits.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/random.h>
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

/* Slices are bounded by wall time: each one gets a collision budget and a
 * simulated-time budget (gf_run_step_until), both re-estimated after every
 * slice from what the last one took, so that a slice lasts about
 * SLICE_SECONDS whatever the scene (a dense run makes many collisions per
 * second, a dilute one spends its time in cell crossings between them).
 * Where a slice ends never changes the run (gf_run_step_until). */
#define SLICE_SECONDS 0.02      /* the socket and signals are served this often */
#define SLICE_GROW 4.0          /* a budget grows at most this much per slice */
#define SLICE_MAX 100000000ull
#define REPLY_SHARE 0.06        /* large replies: this share of the last slice's CPU time */
#define NOTIFY_STATUS_SECONDS 5.0

/* Set by signal handlers, read by the main loop. */
static volatile sig_atomic_t stop_signal;      /* first stopping signal */
static volatile sig_atomic_t stop_signals;     /* how many arrived */
static volatile sig_atomic_t checkpoint_signal; /* SIGUSR1 */
static volatile sig_atomic_t status_signal;    /* SIGUSR2 */
static volatile sig_atomic_t final_written;    /* the final snapshot is on disk */

/* Monotonic seconds of the first stopping signal (clock_gettime is
 * async-signal-safe). */
static volatile double stop_first_at;
#define STOP_REPEAT_GRACE 5.0   /* a repeat this soon after the first is the same request */

static void on_stop_signal(int sig)
{
	/* A second one exits at once: 0 if the final snapshot is already
	 * written, else 3 (the older snapshots are intact).  Repeats within
	 * STOP_REPEAT_GRACE seconds of the first are taken as the same request:
	 * Slurm's scancel, for one, signals every process of a job, so a
	 * daemon under a batch shell that passes the signal on gets it twice. */
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	double now = (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
	if (stop_signals++ > 0) {
		if (now - stop_first_at < STOP_REPEAT_GRACE)
			return;
		_exit(final_written ? 0 : EXIT_IO);
	}
	stop_first_at = now;
	stop_signal = sig;
}

static void on_usr1(int sig) { (void)sig; checkpoint_signal = 1; }
static void on_usr2(int sig) { (void)sig; status_signal = 1; }

/* Signals whose default action ends the process and that are not faults of
 * the process itself: each ends the run like SIGTERM (final snapshot,
 * results, exit 0).  The fault signals (SIGSEGV, SIGBUS, SIGFPE, SIGILL,
 * SIGABRT, SIGSYS, SIGTRAP) keep their default action: the state may be
 * broken, so nothing is saved; the snapshots on disk stay. */
static const struct { int sig; const char *name; } stop_signals_list[] = {
	{ SIGTERM, "SIGTERM" }, { SIGINT, "SIGINT" }, { SIGHUP, "SIGHUP" },
	{ SIGQUIT, "SIGQUIT" }, { SIGALRM, "SIGALRM" }, { SIGVTALRM, "SIGVTALRM" },
	{ SIGPROF, "SIGPROF" }, { SIGXCPU, "SIGXCPU" }, { SIGPWR, "SIGPWR" },
	{ SIGIO, "SIGIO" },
#ifdef SIGSTKFLT
	{ SIGSTKFLT, "SIGSTKFLT" },
#endif
};

static const char *signal_name(int sig, char *buf, size_t len)
{
	for (size_t k = 0; k < sizeof(stop_signals_list) / sizeof(stop_signals_list[0]); k++)
		if (stop_signals_list[k].sig == sig)
			return stop_signals_list[k].name;
	if (sig >= SIGRTMIN && sig <= SIGRTMAX)
		snprintf(buf, len, "SIGRTMIN+%d", sig - SIGRTMIN);
	else
		snprintf(buf, len, "signal %d", sig);
	return buf;
}

static void install_signals(void)
{
	struct sigaction sa = { .sa_handler = on_stop_signal };
	sigemptyset(&sa.sa_mask);
	for (size_t k = 0; k < sizeof(stop_signals_list) / sizeof(stop_signals_list[0]); k++)
		sigaction(stop_signals_list[k].sig, &sa, NULL);
	for (int sig = SIGRTMIN; sig <= SIGRTMAX; sig++)
		sigaction(sig, &sa, NULL);
	sa.sa_handler = on_usr1;
	sigaction(SIGUSR1, &sa, NULL);
	sa.sa_handler = on_usr2;
	sigaction(SIGUSR2, &sa, NULL);
	/* a client gone mid-reply is an error of that send, not of the run;
	 * a file-size limit makes the write fail with EFBIG (exit 3 at the end) */
	signal(SIGPIPE, SIG_IGN);
	signal(SIGXFSZ, SIG_IGN);
}

static double cpu_clock(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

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
"  --group-access    socket mode 0660, files 0640, directories 0750: members of\n"
"                    granflowd's group may use the socket and read the results\n"
"  --resume FILE|latest  continue a run from a snapshot; `latest` takes the newest\n"
"                    STATE_DIR/snapshots/snap-*.h5 of this run that loads (damaged,\n"
"                    foreign or renamed ones are skipped and logged) and starts a\n"
"                    fresh run if there is none (exit 2 if every one is damaged).\n"
"                    The scene comes from the snapshot; a SCENE.yaml or --set given\n"
"                    as well must resolve to the same scene, else exit 2\n"
"  --check           validate the scene, print it fully resolved, exit\n"
"  --progress / --no-progress  force the progress line on or off\n"
"                    (default: on when stderr is a terminal)\n"
"  -h, --help        this text\n"
"  --version         program version\n"
"\n"
"Snapshots (STATE_DIR/snapshots/snap-<collisions>.h5, the newest snapshots.keep\n"
"kept) are written every snapshots.every_seconds wall seconds (default 600) and\n"
"every snapshots.every_collisions collisions (default 0 = off), on `granflowctl\n"
"checkpoint`, on SIGUSR1 (the run goes on), at the end of the run, and on\n"
"`granflowctl stop` or the first SIGTERM, SIGINT, SIGHUP, SIGQUIT (or SIGALRM,\n"
"SIGXCPU, SIGPWR, real-time signals): then results.h5 is written and granflowd\n"
"exits 0.  Each snapshot is logged with its size, write time and RSS.  SIGUSR2\n"
"logs a status line.  A second stopping signal exits at once: status 0 if the\n"
"final snapshot was already written, else 3.  A failed periodic snapshot is\n"
"reported and retried at the next interval, the older snapshots stay; a failed\n"
"final snapshot on stop/signal/end of run makes the exit status 3.  A\n"
"numerically failed state is never snapshotted.\n"
"\n"
"One granflowd per state directory: it holds an flock on STATE_DIR/lock (with\n"
"its pid) while it runs; a second one exits 2 naming the holder's pid.  Every\n"
"run has a run id (STATE_DIR/run-id, /granflow@run_id in snapshots,\n"
"/parameters@run_id in results.h5); --resume latest takes only snapshots of this\n"
"run whose content matches their name and skips (and logs) anything else,\n"
"non-regular files included.  Files are created 0600, directories 0700.\n"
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
		if (mkdir(buf, 0700) < 0 && errno != EEXIST)
			return -errno;
		*p = '/';
	}
	if (mkdir(buf, 0700) < 0 && errno != EEXIST)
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
	long long last_snap_bytes;   /* its size, -1 if unknown */
	double last_snap_seconds;    /* and how long writing it took */
	int stop_requested;          /* by `stop` */
	int stop_snapshot_failed;    /* the snapshot of `stop` failed */
	uint64_t digest_at;          /* collisions at which digest was computed */
	double digest_wall;          /* and when: status recomputes it at most every 5 s */
	uint64_t digest;
	int digest_valid;
	gf_store *store;             /* STATE_DIR/series.h5, NULL if it could not be opened */
};

/* The name the snapshot of the current state gets must be free for a
 * regular file: something else there (a directory, say) is moved aside to
 * NAME.not-a-snapshot-<time> and logged, so the snapshot can be written. */
static void snapshot_name_clear(const struct daemon *d)
{
	char path[4096], aside[4200];
	struct stat st;
	snprintf(path, sizeof(path), "%s/snapshots/snap-%015llu.h5", d->state_dir,
		 (unsigned long long)gf_engine_collisions(gf_run_engine(d->run)));
	if (lstat(path, &st) < 0 || S_ISREG(st.st_mode))
		return;
	snprintf(aside, sizeof(aside), "%s.not-a-snapshot-%lld", path, (long long)time(NULL));
	if (rename(path, aside) == 0)
		logmsg("%s is not a regular file; moved it aside to %s", path, aside);
	else
		logmsg("%s is not a regular file and cannot be moved aside: %s", path, strerror(errno));
}

static int daemon_snapshot(struct daemon *d, char *ret_path, size_t pathlen, char *err, size_t errlen)
{
	char path[4096];
	if (gf_run_phase(d->run) == GF_PHASE_FAILED) {
		snprintf(err, errlen, "the run failed (%s); a failed state is never snapshotted",
			 gf_engine_error(gf_run_engine(d->run)));
		return -EINVAL;
	}
	snapshot_name_clear(d);
	double t0 = wall_clock();
	/* the series store first: the snapshot records how much of it is written */
	int rc = d->store ? gf_store_append(d->store, d->run, 1, err, errlen) : 0;
	if (rc < 0)
		return rc;
	rc = gf_snapshot_write(d->state_dir, d->run, gf_run_scene(d->run)->snap_keep,
			       path, sizeof(path), err, errlen);
	if (rc < 0)
		return rc;
	d->last_snap_seconds = wall_clock() - t0;
	struct stat st;
	d->last_snap_bytes = stat(path, &st) == 0 ? (long long)st.st_size : -1;
	snprintf(d->last_snap, sizeof(d->last_snap), "%s", path);
	d->last_snap_collisions = gf_engine_collisions(gf_run_engine(d->run));
	if (ret_path)
		snprintf(ret_path, pathlen, "%s", path);
	return 0;
}

/* The log line of every snapshot: "WHAT snapshot PATH: C collisions,
 * B bytes, written in S s, RSS R kB" (R: the daemon's resident memory). */
static void log_snapshot(const struct daemon *d, const char *what)
{
	long long pages = -1, rss = -1;
	FILE *f = fopen("/proc/self/statm", "r");
	if (f) {
		if (fscanf(f, "%lld %lld", &pages, &rss) != 2)
			rss = -1;
		fclose(f);
	}
	logmsg("%s snapshot %s: %llu collisions, %lld bytes, written in %.3f s, RSS %lld kB", what,
	       d->last_snap, (unsigned long long)d->last_snap_collisions, d->last_snap_bytes,
	       d->last_snap_seconds, rss < 0 ? -1 : rss * (sysconf(_SC_PAGESIZE) / 1024));
}

/* A snapshot outside the control socket; logs it, or its failure. */
static int daemon_snapshot_logged(struct daemon *d, const char *why)
{
	char err[1024];
	int rc = daemon_snapshot(d, NULL, 0, err, sizeof(err));
	if (rc < 0)
		logmsg("Failed to write the %s snapshot: %s", why, err);
	else
		log_snapshot(d, why);
	return rc;
}

/* The series store (state helper): opened once the run is made or resumed.
 * Without it (a resumed run whose store is missing or damaged, a full disk)
 * the run keeps its series in memory and in its snapshots, and results.h5
 * has only what the run holds: said once in the log. */
static void daemon_store_open(struct daemon *d)
{
	char err[1024], log[2048];
	if (gf_store_open(d->state_dir, d->run, &d->store, log, sizeof(log), err, sizeof(err)) < 0) {
		d->store = NULL;
		logmsg("%s The series continue in memory and in the snapshots; results.h5 will hold "
		       "only their points from now on.", err);
	} else if (log[0]) {
		logmsg("series store: %s", log);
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

static int ctl_blocks(void *ctx, int avg, double *time, double *value, uint64_t *collisions,
		      uint64_t *ret_width)
{
	struct daemon *d = ctx;
	return gf_run_avg_blocks(d->run, avg, time, value, collisions, ret_width);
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
		log_snapshot(d, "checkpoint:");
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
		log_snapshot(d, "stop requested; final");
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
	double t0 = wall_clock(), cpu0 = cpu_clock();
	if (rc == 0)
		rc = gf_results_write(path, &meta, rep, series, r, err, sizeof(err));
	for (int k = 0; k < GF_SERIES_COUNT; k++)
		gf_store_series_free(full[k]);
	free(text);
	if (rc < 0) {
		logmsg("Failed to write results: %s", err);
		return rc;
	}
	struct stat st;
	logmsg("results %s: %lld bytes, written in %.3f s (%.3f s CPU)", path,
	       stat(path, &st) == 0 ? (long long)st.st_size : -1LL, wall_clock() - t0,
	       cpu_clock() - cpu0);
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

/* ------------------------------------------------------------ state directory */

/* Take STATE_DIR/lock (flock, exclusive, for the life of the process) and
 * write our pid into it.  -EWOULDBLOCK with *ret_holder the pid written by
 * the process holding it (0 if unreadable), or -errno. */
static int state_lock(const char *dir, int *ret_fd, long *ret_holder)
{
	char path[PATH_MAX + 16], buf[32];
	snprintf(path, sizeof(path), "%s/lock", dir);
	int fd = open(path, O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK, 0600);
	if (fd < 0)
		return -errno;
	if (flock(fd, LOCK_EX | LOCK_NB) < 0) {
		int e = errno;
		ssize_t n = pread(fd, buf, sizeof(buf) - 1, 0);
		buf[n > 0 ? n : 0] = 0;
		*ret_holder = strtol(buf, NULL, 10);
		close(fd);
		return e == EWOULDBLOCK ? -EWOULDBLOCK : -e;
	}
	int len = snprintf(buf, sizeof(buf), "%ld\n", (long)getpid());
	if (ftruncate(fd, 0) < 0 || pwrite(fd, buf, (size_t)len, 0) != len) {
		int e = errno;
		close(fd);
		return -e;
	}
	*ret_fd = fd;
	return 0;
}

/* Remove the temporary files (NAME.tmp-PID) that writers killed before
 * their rename left in dir; we hold the lock, so no live granflowd owns
 * any.  Only regular files are touched. */
static void remove_stale_tmp(const char *dir)
{
	DIR *dp = opendir(dir);
	struct dirent *de;
	if (!dp)
		return;
	while ((de = readdir(dp))) {
		char path[PATH_MAX + 300];
		struct stat st;
		if (!strstr(de->d_name, ".tmp-"))
			continue;
		snprintf(path, sizeof(path), "%s/%s", dir, de->d_name);
		if (lstat(path, &st) < 0 || !S_ISREG(st.st_mode))
			continue;
		if (unlink(path) == 0)
			logmsg("removed %s, left by a writer that did not finish", path);
	}
	closedir(dp);
}

/* A fresh run id: 16 hex digits from getrandom, else from time and pid. */
static void new_run_id(char *buf, size_t len)
{
	uint64_t x;
	if (getrandom(&x, sizeof(x), GRND_NONBLOCK) != (ssize_t)sizeof(x)) {
		struct timespec ts;
		clock_gettime(CLOCK_REALTIME, &ts);
		x = ((uint64_t)ts.tv_sec * 1000000007ull) ^ ((uint64_t)ts.tv_nsec << 20) ^
		    (uint64_t)getpid();
	}
	snprintf(buf, len, "%016llx", (unsigned long long)x);
}

/* STATE_DIR/run-id: the id of the run the directory holds ("" if none). */
static void read_run_id_file(const char *dir, char *buf, size_t len)
{
	char path[PATH_MAX + 16];
	snprintf(path, sizeof(path), "%s/run-id", dir);
	buf[0] = 0;
	int fd = open(path, O_RDONLY | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK);
	if (fd < 0)
		return;
	struct stat st;
	ssize_t n = fstat(fd, &st) == 0 && S_ISREG(st.st_mode) ? read(fd, buf, len - 1) : -1;
	close(fd);
	buf[n > 0 ? n : 0] = 0;
	buf[strcspn(buf, " \t\r\n")] = 0;
}

static int write_run_id_file(const char *dir, const char *id)
{
	char path[PATH_MAX + 16], tmp[PATH_MAX + 48];
	snprintf(path, sizeof(path), "%s/run-id", dir);
	snprintf(tmp, sizeof(tmp), "%s.tmp-%ld", path, (long)getpid());
	FILE *f = fopen(tmp, "w");
	if (!f)
		return -errno;
	int ok = fprintf(f, "%s\n", id) > 0;
	ok = fflush(f) == 0 && fsync(fileno(f)) == 0 && ok;
	if (fclose(f) != 0 || !ok || rename(tmp, path) < 0) {
		int e = errno ? errno : EIO;
		unlink(tmp);
		return -e;
	}
	return 0;
}

static int name_cmp(const void *a, const void *b)
{
	return strcmp(*(char *const *)a, *(char *const *)b);
}

/* --resume latest: the newest snapshot under STATE_DIR/snapshots that is a
 * regular file, belongs to this directory's run (the id in STATE_DIR/run-id;
 * without that file, the newest consistent snapshot's), loads, and whose
 * name's collision count is the loaded state's.  Everything else is skipped
 * and logged; nothing is opened before lstat says it is a regular file.
 * 0 with the run, its path and run id ("" for a snapshot older than run
 * ids); -ENOENT if there is no usable snapshot and none was damaged;
 * -EINVAL if some were damaged and none usable; -ENOMEM. */
static int resume_latest(const char *state_dir, const char *want_id, gf_scene *ret_scene,
			 gf_run **ret_run, char *ret_path, size_t pathlen, char *ret_id, size_t idlen,
			 char *err, size_t errlen)
{
	char dir[PATH_MAX + 16], msg[2048];
	snprintf(dir, sizeof(dir), "%s/snapshots", state_dir);
	DIR *dp = opendir(dir);
	if (!dp) {
		snprintf(err, errlen, "no snapshot directory %s", dir);
		return -ENOENT;
	}
	char **names = NULL;
	size_t n = 0, cap = 0;
	struct dirent *de;
	int rc = -ENOENT, damaged = 0;
	while ((de = readdir(dp))) {
		size_t l = strlen(de->d_name);
		if (strncmp(de->d_name, "snap-", 5) || l < 9 || strcmp(de->d_name + l - 3, ".h5"))
			continue;
		if (n == cap) {
			cap = cap ? 2 * cap : 16;
			char **g = realloc(names, cap * sizeof(*g));
			if (!g) {
				rc = -ENOMEM;
				break;
			}
			names = g;
		}
		if (!(names[n] = strdup(de->d_name))) {
			rc = -ENOMEM;
			break;
		}
		n++;
	}
	closedir(dp);
	if (rc == -ENOMEM) {
		snprintf(err, errlen, "out of memory listing %s", dir);
	} else if (n > 1) {
		qsort(names, n, sizeof(*names), name_cmp);
	}
	for (size_t i = n; rc == -ENOENT && i-- > 0;) {
		char path[4096], got[64] = "", *end;
		struct stat st;
		if (snprintf(path, sizeof(path), "%s/%s", dir, names[i]) >= (int)sizeof(path))
			continue;
		if (lstat(path, &st) < 0 || !S_ISREG(st.st_mode)) {
			logmsg("skipping %s: not a regular file", path);
			continue;
		}
		errno = 0;
		unsigned long long named = strtoull(names[i] + 5, &end, 10);
		if (errno || end == names[i] + 5 || strcmp(end, ".h5")) {
			logmsg("skipping %s: the name is not snap-<collisions>.h5", path);
			continue;
		}
		int r = gf_snapshot_read_run_id(path, got, sizeof(got), msg, sizeof(msg));
		if (r < 0)
			got[0] = 0; /* none recorded; or the load below says what is wrong */
		if (r == 0 && want_id[0] && strcmp(got, want_id)) {
			logmsg("skipping %s: it belongs to run %s, this directory's run is %s", path,
			       got, want_id);
			continue;
		}
		gf_run *run = NULL;
		r = gf_snapshot_load(path, ret_scene, &run, msg, sizeof(msg));
		if (r == -ENOMEM) {
			snprintf(err, errlen, "%s", msg);
			rc = r;
			break;
		}
		if (r < 0) {
			logmsg("skipping damaged %s", msg);
			damaged++;
			continue;
		}
		uint64_t c = gf_engine_collisions(gf_run_engine(run));
		if (c != named) {
			logmsg("skipping %s: it holds the state at %llu collisions, not the %llu of its "
			       "name (a renamed or foreign snapshot)", path, (unsigned long long)c, named);
			gf_run_free(run);
			continue;
		}
		snprintf(ret_path, pathlen, "%s", path);
		snprintf(ret_id, idlen, "%s", got);
		*ret_run = run;
		rc = 0;
	}
	if (rc == -ENOENT && damaged > 0) {
		snprintf(err, errlen, "Cannot resume from the latest snapshot: every snapshot of this "
			 "run in %s that could be read is damaged (%d of them)", dir, damaged);
		rc = -EINVAL;
	} else if (rc == -ENOENT) {
		snprintf(err, errlen, "no usable snapshot in %s", dir);
	}
	for (size_t i = 0; i < n; i++)
		free(names[i]);
	free(names);
	return rc;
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
	/* owner-only files and directories (snapshots, results, socket, lock);
	 * with --group-access the group may read them too (0640, 0750) */
	umask(control_group_access() ? 027 : 077);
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

	/* one daemon per state directory, for its whole life */
	int lock_fd = -1;
	long holder = 0;
	rc = state_lock(state_dir, &lock_fd, &holder);
	if (rc == -EWOULDBLOCK) {
		fprintf(stderr, "granflowd: state directory %s is in use by granflowd pid %ld "
			"(it holds %s/lock); stop it first or use another --state-dir\n",
			state_dir, holder, state_dir);
		return EXIT_BADINPUT;
	}
	if (rc < 0) {
		fprintf(stderr, "granflowd: cannot lock state directory %s (%s/lock): %s\n",
			state_dir, state_dir, strerror(-rc));
		return EXIT_IO;
	}
	char snapdir[PATH_MAX + 16];
	snprintf(snapdir, sizeof(snapdir), "%s/snapshots", state_dir);
	remove_stale_tmp(state_dir);
	remove_stale_tmp(snapdir);
	install_signals();

	/* 3. the control socket: binding it first also keeps a second daemon
	 * off a state directory whose socket is live */
	struct daemon d = { .state_dir = state_dir, .show_progress = show_progress };
	control_ops ops = { .ctx = &d, .status = ctl_status, .series = ctl_series, .blocks = ctl_blocks,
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
	char run_id[64] = "";
	if (resume) {
		gf_scene snap_scene;
		char path[4096], dir_id[64];
		if (!strcmp(resume, "latest")) {
			read_run_id_file(state_dir, dir_id, sizeof(dir_id));
			rc = resume_latest(state_dir, dir_id, &snap_scene, &run, path, sizeof(path),
					   run_id, sizeof(run_id), err, sizeof(err));
			if (rc == -ENOENT) {
				logmsg("--resume latest: %s; starting a fresh run", err);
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
			struct stat st;
			if (stat(resume, &st) == 0 && !S_ISREG(st.st_mode)) {
				logmsg("--resume %s: not a regular file", resume);
				status = EXIT_BADINPUT;
				goto out;
			}
			rc = gf_snapshot_load(resume, &snap_scene, &run, err, sizeof(err));
			if (rc < 0) {
				logmsg("%s", err);
				status = rc == -EINVAL || rc == -ENOENT ? EXIT_BADINPUT : EXIT_IO;
				goto out;
			}
			if (gf_snapshot_read_run_id(resume, run_id, sizeof(run_id), err, sizeof(err)) < 0)
				run_id[0] = 0;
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
		run_id[0] = 0;
		rc = gf_run_new(&scene, &run, err, sizeof(err));
		if (rc < 0) {
			fprintf(stderr, "granflowd: %s\n", err);
			status = rc == -ENOMEM ? EXIT_IO : rc == -EDOM ? EXIT_NUMERIC : EXIT_BADINPUT;
			goto out;
		}
	}
	d.run = run;
	const gf_scene *s = gf_run_scene(run);
	/* the run id: a resumed run keeps its snapshot's; a fresh one, or one
	 * resumed from a snapshot older than run ids, gets a new one */
	if (!run_id[0])
		new_run_id(run_id, sizeof(run_id));
	gf_io_set_run_id(run_id);
	rc = write_run_id_file(state_dir, run_id);
	if (rc < 0)
		logmsg("cannot write %s/run-id: %s (--resume latest then takes the newest consistent "
		       "snapshot of any run)", state_dir, strerror(-rc));
	logmsg("run id %s", run_id);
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
#ifdef GF_HAVE_SYSTEMD
	int notify_socket = getenv("NOTIFY_SOCKET") != NULL;
#else
	int notify_socket = 0;
#endif
	uint64_t c_start = gf_engine_collisions(eng), c_prog = c_start;
	/* the two budgets of a slice (see SLICE_SECONDS); the first slices are
	 * tiny and the budgets grow by SLICE_GROW per slice to what fits */
	double budget_c = 16, budget_t = 1e-9;
	while (gf_run_phase(run) <= GF_PHASE_MEASURING && !stop_signal && !d.stop_requested) {
		if (checkpoint_signal) {
			checkpoint_signal = 0;
			daemon_snapshot_logged(&d, "SIGUSR1");
		}
		if (status_signal) {
			status_signal = 0;
			logmsg("SIGUSR2: %s, %llu collisions, t = %.6g, %.3g collisions/s, last snapshot %s",
			       gf_phase_name(gf_run_phase(run)),
			       (unsigned long long)gf_engine_collisions(eng), gf_engine_time(eng),
			       d.rate > 0 ? d.rate : d.slice_rate, d.last_snap[0] ? d.last_snap : "none");
		}
		uint64_t c0 = gf_engine_collisions(eng), n = (uint64_t)budget_c;
		if (snap_every && next_snap > c0 && next_snap - c0 < n)
			n = next_snap - c0;
		double sim0 = gf_engine_time(eng), max_time = sim0 + budget_t;
		double t0 = wall_clock(), cpu0 = cpu_clock();
		rc = gf_run_step_until(run, n, max_time, t0);
		double now = wall_clock();
		control_set_work_budget(ctl, REPLY_SHARE * (cpu_clock() - cpu0));
		uint64_t c1 = gf_engine_collisions(eng);
		if (rc < 0) {
			logmsg("numerical failure (%s): %s", gf_strerror(rc), gf_engine_error(eng));
			if (d.last_snap[0])
				logmsg("the last good snapshot is %s", d.last_snap);
			status = EXIT_NUMERIC;
			break;
		}
		/* which budget ended the slice, and what would have fitted */
		int by_time = c1 - c0 < n && gf_run_phase(run) <= GF_PHASE_MEASURING;
		double el = now - t0, covered = by_time ? budget_t : gf_engine_time(eng) - sim0;
		double fit = el > 0 ? SLICE_SECONDS / el : SLICE_GROW;
		if (fit > SLICE_GROW)
			fit = SLICE_GROW;
		double fit_c = (double)(c1 - c0) * fit, fit_t = covered * fit;
		if (by_time) {
			budget_t = fit_t > 0 ? fit_t : budget_t * SLICE_GROW;
			budget_c = 2 * fit_c;      /* loose: the time budget binds */
		} else {
			budget_c = fit_c;
			budget_t = fit_t > 0 ? 2 * fit_t : budget_t * SLICE_GROW;
		}
		budget_c = budget_c < 1 ? 1 : budget_c > (double)SLICE_MAX ? (double)SLICE_MAX : budget_c;
		if (!(budget_t > 0) || !isfinite(budget_t))
			budget_t = 1e-9;
		if (c1 > c0 && now > t0) {
			double r = (double)(c1 - c0) / (now - t0);
			d.slice_rate = d.slice_rate > 0 ? 0.7 * d.slice_rate + 0.3 * r : r;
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
				daemon_snapshot_logged(&d, "periodic");
				last_snap_wall = wall_clock();
			}
			if (s->snap_every_seconds > 0 && now - last_snap_wall >= s->snap_every_seconds) {
				daemon_snapshot_logged(&d, "periodic");
				last_snap_wall = wall_clock();
			}
		}
		control_poll(ctl, 0);
		if (wd_usec && (now - last_wd) * 1e6 >= (double)wd_usec / 4) {
			notify("WATCHDOG=1");
			last_wd = now;
		}
		/* gf_run_report costs O(blocks x bins) with g(r): only for a
		 * service manager that listens */
		if (notify_socket && now - last_status >= NOTIFY_STATUS_SECONDS) {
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
		} else if (daemon_snapshot_logged(&d, why) < 0) {
			status = EXIT_IO;
		}
		final_written = status == 0;
	}
	if (stop_signal) {
		char name[32];
		logmsg("stopped by %s; writing what was measured so far",
		       signal_name(stop_signal, name, sizeof(name)));
	}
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
	close(lock_fd); /* the lock file stays; the lock goes with the descriptor */
	return status;
}
