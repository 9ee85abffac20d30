/* main.c - granflowd: load, resume, extend or branch the scene's run, drive
 * it in slices, serve the control socket between slices, snapshot, write
 * results.
 *
 * main() is a chain of set-up steps in dependency order (options, scene,
 * state directory, control socket, run, store) and the loop; each step
 * returns -1 to go on or the exit status.  Exit status: 0 finished or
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
#include <errno.h>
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

#include "granflow/protocol.h"
#include "granflow/scene_keys.h"
#include "daemon.h"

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


double cpu_clock(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

double wall_clock(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int progress_visible;

void logmsg(const char *fmt, ...)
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

char *scene_text(const gf_scene *s)
{
	int need = gf_scene_format(s, NULL, 0);
	char *text = malloc((size_t)need + 1);
	if (text)
		gf_scene_format(s, text, (size_t)need + 1);
	return text;
}

/* ------------------------------------------------------------ control socket */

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


/* ------------------------------------------------------------ the scene */

/* base, then the scene file, then every --set, validated.  lines[k]: the
 * file's line of key k (0 when the file does not set it).  -1 or 2. */
static int build_scene(const struct options *o, const gf_scene *base, gf_scene *ret,
		       size_t lines[GF_SCENE_NKEYS])
{
	char err[8192];
	*ret = *base;
	memset(lines, 0, sizeof(size_t) * GF_SCENE_NKEYS);
	if (o->scene_file && gf_scene_load_file_lines(o->scene_file, ret, lines, err, sizeof(err)) < 0) {
		fprintf(stderr, "granflowd: %s\n", err);
		return EXIT_BADINPUT;
	}
	for (int k = 0; k < o->nsets; k++)
		if (gf_scene_set(ret, o->sets[k], err, sizeof(err)) < 0) {
			fprintf(stderr, "granflowd: %s\n", err);
			return EXIT_BADINPUT;
		}
	if (gf_scene_validate(ret, err, sizeof(err)) < 0) {
		fprintf(stderr, "granflowd: %s\n", err);
		return EXIT_BADINPUT;
	}
	return -1;
}

/* Where key k was given: "FILE:LINE: " when the scene file sets it, else "". */
static void key_origin(const struct options *o, const size_t *lines, int k, char *buf, size_t len)
{
	buf[0] = 0;
	if (k >= 0 && o->scene_file && lines[k])
		snprintf(buf, len, "%s:%zu: ", o->scene_file, lines[k]);
}

/* A resumed run: the scene file and --set on top of the snapshot's scene,
 * changing the run-length keys only (issue 11: extend).  -1 or 2. */
static int extend_run(struct daemon *d, const gf_scene *snap_scene, const char *path)
{
	const struct options *o = &d->opt;
	gf_scene scene;
	size_t lines[GF_SCENE_NKEYS];
	char err[2048], where[4200];
	int key = -1, rc;
	if (!o->scene_file && o->nsets == 0)
		return -1;
	if ((rc = build_scene(o, snap_scene, &scene, lines)) >= 0)
		return rc;
	if (gf_scene_extend_check(snap_scene, &scene, &key, err, sizeof(err)) < 0) {
		key_origin(o, lines, key, where, sizeof(where));
		logmsg("%scannot resume %s with this scene: %s", where, path, err);
		return EXIT_BADINPUT;
	}
	for (int k = 0; k < GF_SCENE_NKEYS; k++)
		if (gf_scene_key_differs(snap_scene, &scene, k))
			logmsg("extending the run: %s changed", gf_scene_keys[k].name);
	int was = gf_run_phase(d->run);
	if (gf_run_extend(d->run, &scene, err, sizeof(err)) < 0) {
		logmsg("cannot extend %s: %s", path, err);
		return EXIT_BADINPUT;
	}
	if (was == GF_PHASE_DONE && gf_run_phase(d->run) != GF_PHASE_DONE)
		logmsg("the run was done; extended, it goes on %s",
		       gf_phase_name(gf_run_phase(d->run)));
	return -1;
}

/* ------------------------------------------------------------ start-up */

static int setup_state_dir(struct daemon *d)
{
	long holder = 0;
	char snapdir[PATH_MAX + 16];
	int rc = mkdir_p(d->opt.state_dir, 0);
	if (rc < 0) {
		fprintf(stderr, "granflowd: cannot create state directory %s: %s\n", d->opt.state_dir,
			strerror(-rc));
		return EXIT_IO;
	}
	/* absolute, so snapshot paths in replies mean the same to every client */
	d->state_dir = realpath(d->opt.state_dir, d->state_abs) ? d->state_abs : d->opt.state_dir;
	/* one daemon per state directory, for its whole life */
	rc = state_lock(d->state_dir, &d->lock_fd, &holder);
	if (rc == -EWOULDBLOCK) {
		fprintf(stderr, "granflowd: state directory %s is in use by granflowd pid %ld "
			"(it holds %s/lock); stop it first or use another --state-dir\n",
			d->state_dir, holder, d->state_dir);
		return EXIT_BADINPUT;
	}
	if (rc < 0) {
		fprintf(stderr, "granflowd: cannot lock state directory %s (%s/lock): %s\n",
			d->state_dir, d->state_dir, strerror(-rc));
		return EXIT_IO;
	}
	snprintf(snapdir, sizeof(snapdir), "%s/snapshots", d->state_dir);
	remove_stale_tmp(d->state_dir);
	remove_stale_tmp(snapdir);
	install_signals();
	return -1;
}

/* The control socket: binding it first also keeps a second daemon off a
 * state directory whose socket is live. */
static int setup_socket(struct daemon *d, char *socket_buf, size_t len)
{
	static control_ops ops;
	char err[2048];
	ops = (control_ops){ .ctx = d, .status = ctl_status, .series = ctl_series,
			     .blocks = ctl_blocks, .report = ctl_report, .crystal = ctl_crystal,
			     .checkpoint = ctl_checkpoint, .stop = ctl_stop };
	if (!d->opt.socket_path) {
		const char *rt = getenv("RUNTIME_DIRECTORY");
		snprintf(socket_buf, len, "%s/%s", rt && *rt ? rt : d->state_dir, GF_PROTO_SOCKET_NAME);
		d->opt.socket_path = socket_buf;
	}
	int rc = control_init(d->opt.socket_path, &ops, &d->ctl, err, sizeof(err));
	if (rc < 0) {
		fprintf(stderr, "granflowd: Failed to set up the control socket: %s\n", err);
		return rc == -EADDRINUSE ? EXIT_BADINPUT : EXIT_IO;
	}
	return -1;
}

/* The snapshot named by --resume FILE, with its run id. */
static int load_named(struct daemon *d, gf_scene *scene, char *path, size_t len)
{
	char err[8192];
	struct stat st;
	snprintf(path, len, "%s", d->opt.resume);
	if (stat(path, &st) == 0 && !S_ISREG(st.st_mode)) {
		logmsg("--resume %s: not a regular file", path);
		return EXIT_BADINPUT;
	}
	int rc = gf_snapshot_load(path, scene, &d->run, err, sizeof(err));
	if (rc < 0) {
		logmsg("%s", err);
		return rc == -EINVAL || rc == -ENOENT ? EXIT_BADINPUT : EXIT_IO;
	}
	if (gf_snapshot_read_run_id(path, d->run_id, sizeof(d->run_id), err, sizeof(err)) < 0)
		d->run_id[0] = 0;
	return -1;
}

/* --resume: the snapshot (or none: a fresh run), then the extension. */
static int setup_resume(struct daemon *d)
{
	gf_scene snap_scene;
	gf_io_parent parent;
	char path[4096], err[8192], dir_id[64];
	int rc;
	if (!strcmp(d->opt.resume, "latest")) {
		read_run_id_file(d->state_dir, dir_id, sizeof(dir_id));
		rc = resume_latest(d->state_dir, dir_id, &snap_scene, &d->run, path, sizeof(path),
				   d->run_id, sizeof(d->run_id), err, sizeof(err));
		if (rc == -ENOENT) {
			logmsg("--resume latest: %s; starting a fresh run", err);
			d->run = NULL;
			return -1;
		}
		if (rc < 0) {
			/* every snapshot damaged (-EINVAL) needs a human: exit 2
			 * keeps systemd from restarting into the same refusal */
			logmsg("%s", err);
			return rc == -EINVAL ? EXIT_BADINPUT : EXIT_IO;
		}
	} else if ((rc = load_named(d, &snap_scene, path, sizeof(path))) >= 0) {
		return rc;
	}
	if ((rc = extend_run(d, &snap_scene, path)) >= 0)
		return rc;
	snprintf(d->last_snap, sizeof(d->last_snap), "%s", path);
	d->last_snap_collisions = gf_engine_collisions(gf_run_engine(d->run));
	logmsg("resuming from %s (%llu collisions, %s)", path,
	       (unsigned long long)d->last_snap_collisions, gf_phase_name(gf_run_phase(d->run)));
	/* the CPU seconds of the lives before this one go on (none recorded:
	 * a snapshot older than the count, which then starts here) */
	double cpu = 0;
	if ((rc = gf_snapshot_read_cpu_seconds(path, &cpu, err, sizeof(err))) < 0 && rc != -ENODATA)
		logmsg("%s; counting CPU seconds from this start", err);
	gf_io_set_cpu_base(cpu);
	/* and the directory's, over every life: more than cpu when this one
	 * continues an older snapshot than the newest (a hand --resume FILE) */
	double spent = cpu;
	(void)gf_state_dir_cpu_spent(d->state_dir, &spent);
	gf_io_set_cpu_spent_base(spent);
	int n = snprintf(d->origin, sizeof(d->origin), "resumed from %.1000s", path);
	/* a branch stays one: its parent goes on into every later file */
	if (gf_snapshot_read_parent(path, &parent, err, sizeof(err)) == 0) {
		gf_io_set_parent(&parent);
		snprintf(d->origin + n, sizeof(d->origin) - (size_t)n, ", a branch of %.1000s (run %s, "
			 "%llu collisions)", parent.file, parent.run_id,
			 (unsigned long long)parent.collisions);
	}
	return -1;
}

/* --from: a new run from the snapshot's disks with the scene on top of its scene. */
static int setup_branch(struct daemon *d)
{
	const struct options *o = &d->opt;
	gf_scene parent_scene, scene;
	gf_run *parent = NULL;
	gf_io_parent p = { .collisions = 0 };
	size_t lines[GF_SCENE_NKEYS];
	char err[8192], where[4200];
	int rc;
	if (state_has_snapshots(d->state_dir)) {
		logmsg("--from %s: %s/snapshots already holds a run; a branch is a new run and needs "
		       "a state directory of its own (another --state-dir)", o->from, d->state_dir);
		return EXIT_BADINPUT;
	}
	rc = gf_snapshot_load(o->from, &parent_scene, &parent, err, sizeof(err));
	if (rc < 0) {
		logmsg("--from: %s", err);
		return rc == -EINVAL || rc == -ENOENT ? EXIT_BADINPUT : EXIT_IO;
	}
	if (gf_snapshot_read_run_id(o->from, p.run_id, sizeof(p.run_id), err, sizeof(err)) < 0)
		p.run_id[0] = 0;
	if (!realpath(o->from, p.file))
		snprintf(p.file, sizeof(p.file), "%s", o->from);
	p.collisions = gf_engine_collisions(gf_run_engine(parent));
	if ((rc = build_scene(o, &parent_scene, &scene, lines)) < 0 &&
	    gf_run_branch(parent, &scene, &d->run, err, sizeof(err)) < 0) {
		/* the key the refusal names, for its line in the scene file */
		static const char *const named[] = { "particles.count", "particles.area_fraction",
						     "shear.rate" };
		int key = -1;
		for (size_t k = 0; k < sizeof(named) / sizeof(named[0]) && key < 0; k++)
			if (strstr(err, named[k]) == err)
				key = (int)(gf_scene_key_find(named[k], strlen(named[k])) - gf_scene_keys);
		key_origin(o, lines, key, where, sizeof(where));
		logmsg("%scannot branch from %s: %s", where, o->from, err);
		rc = EXIT_BADINPUT;
	}
	gf_run_free(parent);
	if (rc >= 0)
		return rc;
	gf_io_set_parent(&p);
	snprintf(d->origin, sizeof(d->origin), "branched from %.1000s (run %s, %llu collisions)", p.file,
		 p.run_id[0] ? p.run_id : "without id", (unsigned long long)p.collisions);
	logmsg("%s", d->origin);
	return -1;
}

/* A warning when the series points would cost more than the collisions
 * (gf_scene_series_overhead: each one passes over every disk). */
static void warn_sampling(const gf_scene *s)
{
	char msg[512];
	if (gf_scene_series_overhead(s, msg, sizeof(msg)) > 1.0)
		logmsg("warning: %s", msg);
}

static int setup_run(struct daemon *d)
{
	char err[8192];
	gf_scene scene, defaults;
	size_t lines[GF_SCENE_NKEYS];
	int rc;
	gf_io_set_cpu_base(0);   /* a fresh run or a branch; setup_resume may set more */
	if (d->opt.resume && (rc = setup_resume(d)) >= 0)
		return rc;
	if (d->opt.from && (rc = setup_branch(d)) >= 0)
		return rc;
	if (!d->run) {
		gf_scene_defaults(&defaults);
		if ((rc = build_scene(&d->opt, &defaults, &scene, lines)) >= 0)
			return rc;
		d->run_id[0] = 0;
		rc = gf_run_new(&scene, &d->run, err, sizeof(err));
		if (rc < 0) {
			fprintf(stderr, "granflowd: %s\n", err);
			return rc == -ENOMEM ? EXIT_IO : rc == -EDOM ? EXIT_NUMERIC : EXIT_BADINPUT;
		}
	}
	/* the run id: a resumed run keeps its snapshot's; a fresh one, a branch,
	 * or one resumed from a snapshot older than run ids gets a new one */
	if (!d->run_id[0] || d->opt.from)
		new_run_id(d->run_id, sizeof(d->run_id));
	gf_io_set_run_id(d->run_id);
	rc = write_run_id_file(d->state_dir, d->run_id);
	if (rc < 0)
		logmsg("cannot write %s/run-id: %s (--resume latest then takes the newest consistent "
		       "snapshot of any run)", d->state_dir, strerror(-rc));
	daemon_store_open(d);
	d->c_start = gf_engine_collisions(gf_run_engine(d->run));
	log_start(d, d->opt.socket_path);
	warn_sampling(gf_run_scene(d->run));
	/* a branch's first snapshot: its start, beside the parent's (and results.h5) */
	if (d->opt.from && daemon_snapshot_logged(d, "branch start") < 0)
		return EXIT_IO;
	/* results.h5 from the start, not only from the first snapshot (a run
	 * that is done already writes its final one at once) */
	if (!d->opt.from && gf_run_phase(d->run) <= GF_PHASE_MEASURING)
		write_results_live(d);
	return -1;
}

/* --check: the scene fully resolved on stdout. */
static int check_scene(const struct options *o)
{
	gf_scene scene, defaults;
	size_t lines[GF_SCENE_NKEYS];
	int rc;
	gf_scene_defaults(&defaults);
	if ((rc = build_scene(o, &defaults, &scene, lines)) >= 0)
		return rc;
	char *text = scene_text(&scene);
	if (!text)
		return EXIT_IO;
	fputs(text, stdout);
	free(text);
	warn_sampling(&scene);
	return 0;
}

/* ------------------------------------------------------------ the loop */

/* The two budgets of a slice (see SLICE_SECONDS): the first slices are tiny
 * and the budgets grow by SLICE_GROW per slice to what fits. */
struct slicer {
	double budget_c, budget_t;
};

static void slicer_update(struct slicer *sl, gf_run *run, uint64_t n, uint64_t dc, double dsim,
			  double el)
{
	/* which budget ended the slice, and what would have fitted */
	int by_time = dc < n && gf_run_phase(run) <= GF_PHASE_MEASURING;
	double covered = by_time ? sl->budget_t : dsim;
	double fit = el > 0 ? SLICE_SECONDS / el : SLICE_GROW;
	if (fit > SLICE_GROW)
		fit = SLICE_GROW;
	double fit_c = (double)dc * fit, fit_t = covered * fit;
	if (by_time) {
		sl->budget_t = fit_t > 0 ? fit_t : sl->budget_t * SLICE_GROW;
		sl->budget_c = 2 * fit_c;      /* loose: the time budget binds */
	} else {
		sl->budget_c = fit_c;
		sl->budget_t = fit_t > 0 ? 2 * fit_t : sl->budget_t * SLICE_GROW;
	}
	sl->budget_c = sl->budget_c < 1 ? 1 : sl->budget_c > (double)SLICE_MAX ? (double)SLICE_MAX
									     : sl->budget_c;
	if (!(sl->budget_t > 0) || !isfinite(sl->budget_t))
		sl->budget_t = 1e-9;
}

/* Signals that only ask for something: SIGUSR1 a snapshot, SIGUSR2 a line. */
static void serve_signals(struct daemon *d)
{
	gf_engine *eng = gf_run_engine(d->run);
	if (checkpoint_signal) {
		checkpoint_signal = 0;
		daemon_snapshot_logged(d, "SIGUSR1");
	}
	if (status_signal) {
		status_signal = 0;
		logmsg("SIGUSR2: %s, %llu collisions, t = %.6g, %.3g collisions/s, last snapshot %s",
		       gf_phase_name(gf_run_phase(d->run)),
		       (unsigned long long)gf_engine_collisions(eng), gf_engine_time(eng),
		       d->rate > 0 ? d->rate : d->slice_rate, d->last_snap[0] ? d->last_snap : "none");
	}
}

/* Wall-clock duties between slices: rate, periodic snapshots, watchdog,
 * STATUS=, the progress line and the periodic log line. */
struct timers {
	uint64_t snap_every, next_snap, c_prog;
	double last_print, t_prog, last_snap_wall, last_status, last_wd, last_log;
	uint64_t wd_usec;
	int notify_socket;
};

static void between_slices(struct daemon *d, struct timers *tm, double now)
{
	gf_run *run = d->run;
	uint64_t c1 = gf_engine_collisions(gf_run_engine(run));
	const gf_scene *s = gf_run_scene(run);
	if (now - tm->t_prog > 1.0) {
		d->rate = (double)(c1 - tm->c_prog) / (now - tm->t_prog);
		tm->c_prog = c1;
		tm->t_prog = now;
	}
	daemon_store_append(d);
	if (gf_run_phase(run) <= GF_PHASE_MEASURING) {
		int due = tm->snap_every && c1 >= tm->next_snap;
		if (due)
			tm->next_snap = (c1 / tm->snap_every + 1) * tm->snap_every;
		if (due || (s->snap_every_seconds > 0 && now - tm->last_snap_wall >= s->snap_every_seconds)) {
			daemon_snapshot_logged(d, "periodic");
			tm->last_snap_wall = wall_clock();
		}
	}
	control_poll(d->ctl, 0);
	if (tm->wd_usec && (now - tm->last_wd) * 1e6 >= (double)tm->wd_usec / 4) {
		notify("WATCHDOG=1");
		tm->last_wd = now;
	}
	/* gf_run_report costs O(blocks x bins) with g(r): only for a service
	 * manager that listens, and at most every few seconds */
	if (tm->notify_socket && now - tm->last_status >= NOTIFY_STATUS_SECONDS) {
		notify_status(d);
		tm->last_status = now;
	}
	if (d->opt.show_progress && now - tm->last_print > 0.5) {
		progress(d, 0);
		tm->last_print = now;
	}
	if (!d->opt.show_progress && d->opt.log_every > 0 && now - tm->last_log >= d->opt.log_every) {
		log_periodic(d);
		tm->last_log = now;
	}
}

/* Slices of about SLICE_SECONDS, the socket in between; 0 or EXIT_NUMERIC. */
static int run_loop(struct daemon *d)
{
	gf_run *run = d->run;
	gf_engine *eng = gf_run_engine(run);
	const gf_scene *s = gf_run_scene(run);
	struct slicer sl = { 16, 1e-9 };
	struct timers tm = { 0 };
	tm.snap_every = s->snap_every_collisions > 0 ? (uint64_t)llround(s->snap_every_collisions) : 0;
	if (s->snap_every_collisions > 0 && tm.snap_every == 0)
		tm.snap_every = 1;
	tm.next_snap = tm.snap_every ? (gf_engine_collisions(eng) / tm.snap_every + 1) * tm.snap_every : 0;
	d->w0 = tm.t_prog = tm.last_snap_wall = tm.last_log = wall_clock();
	tm.c_prog = gf_engine_collisions(eng);
#ifdef GF_HAVE_SYSTEMD
	if (sd_watchdog_enabled(0, &tm.wd_usec) <= 0)
		tm.wd_usec = 0;
	tm.notify_socket = getenv("NOTIFY_SOCKET") != NULL;
#endif
	while (gf_run_phase(run) <= GF_PHASE_MEASURING && !stop_signal && !d->stop_requested) {
		serve_signals(d);
		uint64_t c0 = gf_engine_collisions(eng), n = (uint64_t)sl.budget_c;
		if (tm.snap_every && tm.next_snap > c0 && tm.next_snap - c0 < n)
			n = tm.next_snap - c0;
		double sim0 = gf_engine_time(eng);
		double t0 = wall_clock(), cpu0 = cpu_clock();
		int rc = gf_run_step_until(run, n, sim0 + sl.budget_t, t0);
		double now = wall_clock();
		control_set_work_budget(d->ctl, REPLY_SHARE * (cpu_clock() - cpu0));
		uint64_t c1 = gf_engine_collisions(eng);
		if (rc < 0) {
			logmsg("numerical failure (%s): %s", gf_strerror(rc), gf_engine_error(eng));
			if (d->last_snap[0])
				logmsg("the last good snapshot is %s", d->last_snap);
			return EXIT_NUMERIC;
		}
		slicer_update(&sl, run, n, c1 - c0, gf_engine_time(eng) - sim0, now - t0);
		if (c1 > c0 && now > t0) {
			double r = (double)(c1 - c0) / (now - t0);
			d->slice_rate = d->slice_rate > 0 ? 0.7 * d->slice_rate + 0.3 * r : r;
		}
		between_slices(d, &tm, now);
	}
	return 0;
}

/* The final snapshot (unless the state failed or is already on disk), the
 * summary and results.h5; returns the exit status. */
static int finish(struct daemon *d, int status)
{
	gf_engine *eng = gf_run_engine(d->run);
	double wall = wall_clock() - d->w0;
	d->finishing = 1;   /* the final results.h5 follows: no live one before it */
	notify("STOPPING=1");
	/* the reply to `stop` goes out before the (slower) results */
	control_flush(d->ctl, 1000);
	if (d->opt.show_progress)
		progress(d, 1);
	if (status == 0) {
		const char *why = d->stop_requested ? NULL : stop_signal ? "final (signal)" : "final";
		if (d->stop_requested) {
			if (d->stop_snapshot_failed)
				status = EXIT_IO;
		} else if (d->last_snap[0] && d->last_snap_collisions == gf_engine_collisions(eng) &&
			   access(d->last_snap, F_OK) == 0) {
			/* unchanged since the snapshot written or loaded */
		} else if (daemon_snapshot_logged(d, why) < 0) {
			status = EXIT_IO;
		}
		final_written = status == 0;
	}
	if (stop_signal) {
		char name[32];
		logmsg("stopped by %s; writing what was measured so far",
		       signal_name(stop_signal, name, sizeof(name)));
	}
	gf_report *rep = malloc(sizeof(*rep));
	if (!rep)
		return EXIT_IO;
	gf_run_report(d->run, rep);
	print_summary(d, rep, wall);
	if (write_results(d, rep, 1) < 0 && status == 0)
		status = EXIT_IO;
	log_end(d, rep, status);
	free(rep);
	return status;
}

int main(int argc, char **argv)
{
	static struct daemon d = { .lock_fd = -1 };
	char socket_buf[PATH_MAX + 64];
	int status = options_parse(argc, argv, &d.opt);
	if (status < 0 && d.opt.check)
		status = check_scene(&d.opt);
	if (status >= 0) {
		free(d.opt.sets);
		return status;
	}
	/* owner-only files and directories (snapshots, results, socket, lock);
	 * with --group-access the group may read them too (0640, 0750) */
	umask(control_group_access() ? 027 : 077);
	if ((status = setup_state_dir(&d)) < 0 &&
	    (status = setup_socket(&d, socket_buf, sizeof(socket_buf))) < 0 &&
	    (status = setup_run(&d)) < 0) {
		notify("READY=1");
		status = finish(&d, run_loop(&d));
	}
	control_flush(d.ctl, 1000);
	control_finish(d.ctl);
	gf_store_close(d.store);
	gf_run_free(d.run);
	if (d.lock_fd >= 0)
		close(d.lock_fd); /* the lock file stays; the lock goes with the descriptor */
	free(d.opt.sets);
	return status;
}
