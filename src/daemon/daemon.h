/* daemon.h - what granflowd's parts share: options, the daemon, logging.
 *
 * main.c: signals, the start-up chain and the loop; options.c: the command
 * line; statedir.c: the state directory (lock, run id, --resume latest);
 * output.c: snapshots, results.h5, the log lines and the summary.
 */
#ifndef GRANFLOW_DAEMON_DAEMON_H
#define GRANFLOW_DAEMON_DAEMON_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "granflow/granflow.h"
#include "granflow/io.h"
#include "control.h"
#include "mkdirs.h"

#define EXIT_BADINPUT 2
#define EXIT_IO 3
#define EXIT_NUMERIC 4

/* The command line. */
struct options {
	const char *state_dir;
	const char *resume;          /* --resume FILE|latest */
	const char *from;            /* --from SNAPSHOT: branch */
	const char *socket_path;
	const char *scene_file;      /* SCENE.yaml, NULL for none */
	char **sets;                 /* --set KEY=VALUE, in order */
	int nsets;
	int check;
	int show_progress;
	double log_every;            /* seconds between periodic log lines; 0 = none */
};

struct daemon {
	struct options opt;
	gf_run *run;
	const char *state_dir;       /* absolute */
	char state_abs[4096];
	control *ctl;
	int lock_fd;
	char run_id[64];
	char origin[4200];           /* "resumed from ...", "branched from ...", or "" */
	double rate;                 /* collisions per wall second, 1 s windows */
	double slice_rate;           /* smoothed rate of the slices themselves */
	char last_snap[4096];        /* newest snapshot written or loaded; "" if none */
	uint64_t last_snap_collisions;
	long long last_snap_bytes;   /* its size, -1 if unknown */
	double last_snap_seconds;    /* and how long writing it took */
	int stop_requested;          /* by `stop` */
	int stop_snapshot_failed;    /* the snapshot of `stop` failed */
	int finishing;               /* the final snapshot and results are being written */
	uint64_t digest_at;          /* collisions at which digest was computed */
	double digest_wall;          /* and when: status recomputes it at most every 5 s */
	uint64_t digest;
	int digest_valid;
	gf_store *store;             /* STATE_DIR/series.h5, NULL if it could not be opened */
	double w0;                   /* wall clock at the start of the loop */
	uint64_t c_start;            /* collisions this process started from */
};

void logmsg(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
extern int progress_visible;     /* a progress line without '\n' is on stderr */
double wall_clock(void);
double cpu_clock(void);
char *scene_text(const gf_scene *s);

/* options.c: parse argv into *o; returns -1 to go on, else the exit status. */
int options_parse(int argc, char **argv, struct options *o);

/* statedir.c */
int state_lock(const char *dir, int *ret_fd, long *ret_holder);
void remove_stale_tmp(const char *dir);
void new_run_id(char *buf, size_t len);
void read_run_id_file(const char *dir, char *buf, size_t len);
int write_run_id_file(const char *dir, const char *id);
int resume_latest(const char *state_dir, const char *want_id, gf_scene *ret_scene,
		  gf_run **ret_run, char *ret_path, size_t pathlen, char *ret_id, size_t idlen,
		  char *err, size_t errlen);
int state_has_snapshots(const char *state_dir);

/* output.c */
int daemon_snapshot(struct daemon *d, char *ret_path, size_t pathlen, char *err, size_t errlen);
void log_snapshot(const struct daemon *d, const char *what);
int daemon_snapshot_logged(struct daemon *d, const char *why);
void daemon_store_open(struct daemon *d);
void daemon_store_append(struct daemon *d);
int write_results(struct daemon *d, const gf_report *rep, int final);
void write_results_live(struct daemon *d);
void print_summary(struct daemon *d, const gf_report *rep, double wall);
void progress(struct daemon *d, int final);
void notify_status(struct daemon *d);
void notify(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
void log_start(const struct daemon *d, const char *socket_path);
void log_periodic(struct daemon *d);
void log_end(const struct daemon *d, const gf_report *rep, int status);

#endif
