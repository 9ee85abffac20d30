/* output.c - what granflowd writes: snapshots, results.h5, log lines, the summary.
 *
 * results.h5 is written at the start of a run that goes on and after every
 * snapshot (periodic, `checkpoint`, SIGUSR1) as a live file (so a reader
 * finds one from the start): averages, errors, histograms and profiles, all
 * O(bins), and the series as HDF5 external links into STATE_DIR/series.h5,
 * so what a snapshot costs does not grow with the run (issue 10).  At the
 * end the series are copied into it chunk by chunk (memory O(chunk)).
 * Log lines are O(1) each: none of them walks the series or the blocks
 * beyond gf_run_report.
 */
#include <errno.h>
#include <limits.h>
#include <math.h>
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

#include "daemon.h"

void notify(const char *fmt, ...)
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

static void fmt_eta(char *buf, size_t len, double s)
{
	if (!isfinite(s) || s < 0) {
		snprintf(buf, len, "--:--:--");
		return;
	}
	long t = (long)s;
	snprintf(buf, len, "%02ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
}

/* ------------------------------------------------------------ snapshots */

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

int daemon_snapshot(struct daemon *d, char *ret_path, size_t pathlen, char *err, size_t errlen)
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
	/* the live results.h5 beside it; a failure leaves the snapshot good */
	write_results_live(d);
	return 0;
}

/* The log line of every snapshot: "WHAT snapshot PATH: C collisions,
 * B bytes, written in S s, RSS R kB" (R: the daemon's resident memory). */
void log_snapshot(const struct daemon *d, const char *what)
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
int daemon_snapshot_logged(struct daemon *d, const char *why)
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
void daemon_store_open(struct daemon *d)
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
void daemon_store_append(struct daemon *d)
{
	char err[1024];
	if (d->store && gf_store_append(d->store, d->run, 0, err, sizeof(err)) < 0) {
		logmsg("%s The series continue in memory and in the snapshots.", err);
		d->store = gf_store_close(d->store);
	}
}


/* ------------------------------------------------------------ results.h5 */

/* final: the series copied from the store; else linked (a live file). */
int write_results(struct daemon *d, const gf_report *rep, int final)
{
	char path[PATH_MAX + 32], store_path[PATH_MAX + 32], err[512];
	gf_run *r = d->run;
	const gf_scene *s = gf_run_scene(r);
	gf_engine *e = gf_run_engine(r);
	char *text = scene_text(s);
	if (!text)
		return -ENOMEM;
	snprintf(path, sizeof(path), "%s/results.h5", d->state_dir);
	snprintf(store_path, sizeof(store_path), "%s/series.h5", d->state_dir);
	/* every point in the store first: the file then holds the whole series */
	if (final && d->store && gf_store_append(d->store, r, 1, err, sizeof(err)) < 0) {
		logmsg("%s The results take the series from memory.", err);
		d->store = gf_store_close(d->store);
	}
	gf_results_meta meta = {
		.time = rep->time, .collisions = rep->collisions, .sigma = gf_engine_sigma(e),
		.box_length = 1.0, .shear_rate = s->shear_rate, .restitution = s->restitution,
		.area_fraction = s->area_fraction, .le_offset = gf_engine_le_offset(e),
		.scene_text = text, .program = "granflow", .version = GF_VERSION_STRING,
		.series_store = d->store ? store_path : NULL, .series_link = !final,
	};
	const gf_series *series[GF_SERIES_COUNT];
	for (int k = 0; k < GF_SERIES_COUNT; k++)
		series[k] = gf_run_series(r, k);
	double t0 = wall_clock(), cpu0 = cpu_clock();
	int rc = gf_results_write(path, &meta, rep, series, r, err, sizeof(err));
	free(text);
	if (rc < 0) {
		logmsg("Failed to write %s results: %s", final ? "the" : "live", err);
		return rc;
	}
	if (final) {
		struct stat st;
		logmsg("results %s: %lld bytes, written in %.3f s (%.3f s CPU)", path,
		       stat(path, &st) == 0 ? (long long)st.st_size : -1LL, wall_clock() - t0,
		       cpu_clock() - cpu0);
		printf("\n  results: %s\n", path);
	}
	return 0;
}

/* The live results.h5: averages, errors, histograms, the series over the
 * store's files; a failure is logged (the run goes on).  Not while the
 * final one is due (finish, stop). */
void write_results_live(struct daemon *d)
{
	gf_report *rep = d->finishing || d->stop_requested ? NULL : malloc(sizeof(*rep));
	if (rep) {
		gf_run_report(d->run, rep);
		write_results(d, rep, 0);
		free(rep);
	}
}

/* ------------------------------------------------------------ log lines */

void log_start(const struct daemon *d, const char *socket_path)
{
	const gf_scene *s = gf_run_scene(d->run);
	logmsg("start: pid %ld, granflow %s, scene %s, N = %lld, nu = %g, e = %g, shear rate = %g, "
	       "socket %s, state directory %s, run id %s%s%s", (long)getpid(), GF_VERSION_STRING,
	       s->name, (long long)s->count, s->area_fraction, s->restitution, s->shear_rate,
	       socket_path, d->state_dir, d->run_id, d->origin[0] ? ", " : ", fresh run",
	       d->origin);
}

/* The N1 part of a status line: "N1 = m ± e", "N1 = m ± too short", or "". */
static void n1_text(const gf_report *rep, char *buf, size_t len)
{
	char me[96];
	buf[0] = 0;
	if (rep->have[GF_AVG_N1] && isfinite(rep->avg[GF_AVG_N1].mean))
		snprintf(buf, len, ", N1 = %s", gf_format_mean_error(me, sizeof(me),
			 rep->avg[GF_AVG_N1].mean, rep->avg[GF_AVG_N1].err,
			 gf_err_reason(rep->avg[GF_AVG_N1].status)));
}

void log_periodic(struct daemon *d)
{
	gf_report *rep = malloc(sizeof(*rep));
	if (!rep)
		return;
	gf_run_report(d->run, rep);
	const gf_series *ts = gf_run_series(d->run, GF_SERIES_T);
	double T = ts && ts->n ? ts->value[ts->n - 1] : NAN;
	double rate = d->rate > 0 ? d->rate : d->slice_rate;
	uint64_t rem = gf_run_remaining(d->run);
	char eta[32], n1[128];
	fmt_eta(eta, sizeof(eta), rem > 0 && rate > 0 ? (double)rem / rate : NAN);
	n1_text(rep, n1, sizeof(n1));
	logmsg("status: %llu collisions, %.3g collisions/s, %s, t = %.6g, T = %.4g%s, ETA %s",
	       (unsigned long long)rep->collisions, rate, gf_phase_name(rep->phase), rep->time, T, n1,
	       rem > 0 ? eta : "open-ended");
	free(rep);
}

void log_end(const struct daemon *d, const gf_report *rep, int status)
{
	char n1[128];
	n1_text(rep, n1, sizeof(n1));
	/* why it ended by name only: the sentence is the summary's (stdout) */
	logmsg("end: exit status %d, %s%s%s%s, %llu collisions, t = %.6g%s, last snapshot %s", status,
	       gf_phase_name(rep->phase), rep->stop_reason != GF_STOP_NONE ? " (" : "",
	       rep->stop_reason != GF_STOP_NONE ? gf_stop_name(rep->stop_reason) : "",
	       rep->stop_reason != GF_STOP_NONE ? ")" : "", (unsigned long long)rep->collisions,
	       rep->time, n1, d->last_snap[0] ? d->last_snap : "none");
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

void progress(struct daemon *d, int final)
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
	char n1[128];
	n1_text(&rep, n1, sizeof(n1));
	fprintf(stderr, "%s", n1);
	progress_targets(&rep);
	fprintf(stderr, "\033[K%s", final ? "\n" : "");
	progress_visible = !final;
}

void notify_status(struct daemon *d)
{
	gf_report rep;
	gf_run_report(d->run, &rep);
	const gf_series *ts = gf_run_series(d->run, GF_SERIES_T);
	double T = ts && ts->n ? ts->value[ts->n - 1] : NAN;
	char n1[128];
	n1_text(&rep, n1, sizeof(n1));
	notify("STATUS=%s: %llu collisions, T=%.4g%s", gf_phase_name(rep.phase),
	       (unsigned long long)rep.collisions, T, n1);
}


/* What each run.target_error entry still needs, and the error against run time. */
static void print_targets(const gf_report *rep)
{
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

static void print_ervt(const gf_report *rep)
{
	static const int show[] = { GF_AVG_T, GF_AVG_P, GF_AVG_MU, GF_AVG_N1, GF_AVG_N1_K, GF_AVG_N1_C };
	const size_t nshow = sizeof(show) / sizeof(show[0]);
	if (rep->nrows <= 0)
		return;
	printf("\n  standard error against run time:\n  %8s %12s %10s %9s", "fraction",
	       "coll/disk", "time", "wall s");
	for (size_t q = 0; q < nshow; q++)
		if (rep->have[show[q]])
			printf(" %10s", gf_avg_name(show[q]));
	printf("\n");
	for (int i = 0; i < rep->nrows; i++) {
		const gf_ervt_row *row = &rep->rows[i];
		printf("  %8.4f %12.1f %10.4g %9.2f", row->fraction, row->collisions_per_disk,
		       row->sim_time, row->wall_seconds);
		for (size_t q = 0; q < nshow; q++)
			if (rep->have[show[q]]) {
				if (row->status[show[q]] == GF_ERR_OK)
					printf(" %10.3g", row->err[show[q]]);
				else
					printf(" %10s", "too short");
			}
		printf("\n");
	}
}

/* wall: seconds this process ran.  The table of averages is gf_table_format's,
 * the one granflowctl summary prints. */
void print_summary(struct daemon *d, const gf_report *rep, double wall)
{
	gf_run *r = d->run;
	const gf_scene *s = gf_run_scene(r);
	gf_engine *e = gf_run_engine(r);
	gf_table_row rows[GF_AVG_COUNT];
	char slow[256];
	printf("granflow %s: scene %s\n", GF_VERSION_STRING, s->name);
	printf("  N = %lld, nu = %.4f, e = %.4f, shear rate = %g, sigma = %.6g%s\n",
	       (long long)s->count, s->area_fraction, s->restitution, s->shear_rate,
	       gf_engine_sigma(e), gf_engine_small_mode(e) ? " (all-pairs mode)" : "");
	printf("  phase %s after %llu collisions (%.1f per disk), t = %.6g, %.1f s wall, %.3g collisions/s\n",
	       gf_phase_name(rep->phase), (unsigned long long)rep->collisions,
	       (double)rep->collisions / (double)s->count, rep->time, wall,
	       wall > 0 ? (double)(rep->collisions - d->c_start) / wall : 0.0);
	if (d->c_start > 0)
		printf("  resumed at %llu collisions\n", (unsigned long long)d->c_start);
	if (d->origin[0])
		printf("  %s\n", d->origin);
	printf("  measured: %llu collisions over t = %.6g; TC model made %llu collisions elastic\n",
	       (unsigned long long)rep->measured_collisions, rep->measured_time,
	       (unsigned long long)rep->tc_elastic);
	printf("  digest 0x%016llx\n", (unsigned long long)gf_run_digest(r));
	printf("  %s\n", rep->verdict);
	if (rep->stop_reason != GF_STOP_NONE)
		printf("  %s (%s)\n", rep->stopped, gf_stop_name(rep->stop_reason));
	if (rep->targets_met)
		printf("  stopped early: every run.target_error was reached\n");
	char *table = gf_table_format(rows, gf_table_rows_from_report(rep, rows));
	printf("\n%s", table ? table : "  (out of memory for the table)\n");
	free(table);
	gf_slow_mode_text(rep, slow, sizeof(slow));
	printf("  %s\n", slow);
	print_targets(rep);
	print_ervt(rep);
	fflush(stdout);
}
