/* io.h - scene files (libyaml), results and snapshots (HDF5).
 *
 * The one place where files are read and written; lives in libgranflow_io.
 * Errors are negative errno values with one sentence in err naming the file,
 * line, key and the allowed range.
 */
#ifndef GRANFLOW_IO_H
#define GRANFLOW_IO_H

#include <stddef.h>
#include "granflow/granflow.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Parse a scene file on top of the values already in *s (start from
 * gf_scene_defaults).  Unknown key, wrong type, out-of-range value, bad YAML
 * or an unreadable file: -EINVAL (or -errno for the file) and a sentence
 * "FILE:LINE: key 'particles.area_fraction' must be ... (got ...)". */
int gf_scene_load_file(const char *path, gf_scene *s, char *err, size_t errlen);
/* The same, also giving for each key of gf_scene_keys the line of the file
 * that set it (ret_lines[GF_SCENE_NKEYS]; 0 for a key the file leaves out). */
int gf_scene_load_file_lines(const char *path, gf_scene *s, size_t *ret_lines, char *err,
			     size_t errlen);
/* Same from a buffer; origin names it in messages (e.g. "<default>"). */
int gf_scene_load_string(const char *text, size_t len, const char *origin,
			 gf_scene *s, char *err, size_t errlen);
/* Apply one "--set KEY=VALUE" (dotted key, VALUE read as YAML). */
int gf_scene_set(gf_scene *s, const char *assignment, char *err, size_t errlen);
/* Write the fully resolved scene as YAML that gf_scene_load_string reads
 * back to the same gf_scene.  Returns the length it needs (like snprintf). */
int gf_scene_format(const gf_scene *s, char *buf, size_t len);

/* Run-level values written to /parameters of results.h5 and snapshots. */
typedef struct gf_results_meta {
	double time;              /* absolute simulated time */
	uint64_t collisions;
	double sigma;
	double box_length;        /* 1 */
	double shear_rate;
	double restitution;
	double area_fraction;
	double le_offset;
	const char *scene_text;   /* resolved scene (gf_scene_format) */
	const char *program;      /* "granflow" */
	const char *version;      /* GF_VERSION_STRING */
	/* The series store (STATE_DIR/series.h5) holding the whole series, or
	 * NULL: the series come from the series[] given to gf_results_write.
	 * With series_link the results file gets HDF5 external links to the
	 * store's /observables/<name> (a live results.h5: its size and writing
	 * time do not grow with the run); without, the store's points are
	 * copied chunk by chunk (a final results.h5, memory O(chunk)). */
	const char *series_store;
	int series_link;
} gf_results_meta;

/* Write results.h5 (H5MD 1.1 layout of DESIGN.md and the README) to a
 * temporary file beside path, fsync, rename into place.  series[k] for
 * k < GF_SERIES_COUNT may be NULL when the scene did not ask for it.
 * Only averages with report->have[i] are written.  run (may be NULL: none
 * of these are written) supplies what its scene measures of g(r), C(theta)
 * with the appendix theory (gf_run_hist), the y-profiles (gf_run_profiles)
 * and the latest crystal status (gf_run_crystal); each is left out while
 * the run has no data for it. */
int gf_results_write(const char *path, const gf_results_meta *meta,
		     const gf_report *report, const gf_series *const series[GF_SERIES_COUNT],
		     const gf_run *run, char *err, size_t errlen);

/* ---------------------------------------------------------------- snapshots */

/* Write STATE_DIR/snapshots/snap-<collisions>.h5 the safe way (temporary file
 * in the same directory, fsync, rename, directory fsync), holding the H5MD
 * particle data, /parameters, the resolved scene text and the exact run
 * state (gf_run_save_state) under /granflow/, with a checksum over the
 * content.  Afterwards the oldest snapshots beyond `keep` (never fewer than
 * 2) are removed.  On failure nothing older is touched, -errno is returned
 * and err names the file and the failing step.  ret_path (may be NULL)
 * receives the path written. */
int gf_snapshot_write(const char *state_dir, gf_run *run, int keep,
		      char *ret_path, size_t pathlen, char *err, size_t errlen);
/* Load a snapshot: checks the checksum, format and program versions, shapes,
 * then the scene text (parsed with gf_scene_load_string) and the state
 * (gf_run_load_state).  -EINVAL (damaged or foreign file) / -errno, with one
 * sentence naming the file; *ret_run and *ret_scene set only on success. */
int gf_snapshot_load(const char *path, gf_scene *ret_scene, gf_run **ret_run,
		     char *err, size_t errlen);
/* Resolve "latest": the newest snapshot in STATE_DIR/snapshots that loads;
 * damaged newer ones are skipped and each is described in `log` (one line
 * each, may be NULL).  -ENOENT if there is none. */
int gf_snapshot_load_latest(const char *state_dir, gf_scene *ret_scene, gf_run **ret_run,
			    char *ret_path, size_t pathlen, char *log, size_t loglen,
			    char *err, size_t errlen);

/* ------------------------------------------------------------- series store */

/* The append-only store of the run's series: raw columns in
 * STATE_DIR/series.d/ and their H5MD index STATE_DIR/series.h5 (layout in
 * src/io/store_h5.c and docs/state-format.md, crash safety in
 * docs/reliability.md): snapshots carry only how many points of each series
 * it holds, so their size does not grow with the run. */
typedef struct gf_store gf_store;
/* For a run that has no series point yet: create the store anew (replacing
 * an old one).  For a resumed run: cut every series of the store back to
 * the points the snapshot says are stored (gf_series.stored), put the last
 * GF_SERIES_TAIL of them back into the run (gf_run_series_refill) and
 * rewrite the index.  What it repaired (points after the snapshot cut off,
 * a missing or damaged index rebuilt, an old store converted) is put in
 * log as sentences ("" if nothing; log may be NULL).  -EINVAL (points the
 * snapshot covers missing, or a store of another run), -EIO, -ENOMEM, with
 * one sentence in err naming the file. */
int gf_store_open(const char *state_dir, gf_run *run, gf_store **ret, char *log, size_t loglen,
		  char *err, size_t errlen);
/* Append the points the store lacks (with force = 0 only once there are
 * several thousand) and rewrite the index, and tell the run
 * (gf_run_series_stored), which then forgets all but a tail of them.
 * Call with force = 1 before every snapshot: the points are then on disk
 * (fdatasync) before the snapshot says they are stored. */
int gf_store_append(gf_store *st, gf_run *run, int force, char *err, size_t errlen);
/* Points [from, from + n) of series `which` from the store (it holds the
 * first gf_series.stored of them) into step, time, value. */
int gf_store_read(const gf_store *st, int which, int64_t from, int64_t n, uint64_t *step, double *time,
		  double *value, char *err, size_t errlen);
/* The whole series `which` (the store's points, then the run's newer ones)
 * as a malloc'd gf_series for gf_results_write; *ret = NULL when the scene
 * does not measure it.  Free with gf_store_series_free. */
int gf_store_series(gf_store *st, const gf_run *run, int which, gf_series **ret,
		    char *err, size_t errlen);
void gf_store_series_free(gf_series *s);
gf_store *gf_store_close(gf_store *st);

/* The run id (at most 63 bytes, "" for none) that every snapshot written
 * from now on stores as the attribute /granflow@run_id and results.h5 as
 * /parameters@run_id; the daemon sets it once per run. */
void gf_io_set_run_id(const char *run_id);
const char *gf_io_run_id(void);
/* Read /granflow@run_id of the snapshot at path into buf: 0, -ENODATA if the
 * snapshot has none (written before run ids), -EINVAL if path is not a
 * regular HDF5 file (never opens a FIFO or a device), -errno. */
int gf_snapshot_read_run_id(const char *path, char *buf, size_t len, char *err, size_t errlen);

/* The run's CPU time over its lives.  Once a base is set, every snapshot and
 * results.h5 written from now on store base + this process's user + system
 * CPU seconds (getrusage) as /granflow@cpu_seconds and /parameters@cpu_seconds;
 * without one (the default; a negative base clears it) neither is written.
 * The daemon sets it once per life: 0 for a fresh run or a branch, the
 * resumed snapshot's cpu_seconds otherwise.  gf_io_cpu_seconds is NAN
 * without a base. */
void gf_io_set_cpu_base(double seconds);
double gf_io_cpu_seconds(void);
/* The CPU time spent in the state directory, over every life: a life that
 * continues an older snapshot than the newest (a hand `--resume FILE`)
 * counts in cpu_seconds only the lives that led to that snapshot, but the
 * work done past it was spent all the same.  With a base (set after
 * gf_io_set_cpu_base, which clears it; below the cpu base it is the cpu
 * base), the same files also store base + this process's CPU seconds as
 * /granflow@cpu_seconds_spent and /parameters@cpu_seconds_spent.  The
 * daemon sets it at a resume to the largest count of the directory's
 * snapshots (gf_state_dir_cpu_spent). */
void gf_io_set_cpu_spent_base(double seconds);
double gf_io_cpu_spent(void);
/* Read /granflow@cpu_seconds of the snapshot at path: 0, -ENODATA if it has
 * none (written before it was recorded, or not by the daemon), -EINVAL. */
int gf_snapshot_read_cpu_seconds(const char *path, double *ret, char *err, size_t errlen);
/* The largest /granflow@cpu_seconds_spent (cpu_seconds where a snapshot has
 * none) of STATE_DIR/snapshots/snap-*.h5 into *ret, if above it: 0, or
 * -ENOENT (no snapshots directory; *ret unchanged).  Snapshots without
 * either count, or unreadable, are passed over. */
int gf_state_dir_cpu_spent(const char *state_dir, double *ret);

/* The parent of a branched run (granflowd --from): the snapshot it started
 * from, that run's id and its collisions there.  Once set, every snapshot
 * stores it as /granflow@parent_file, parent_run_id, parent_collisions and
 * results.h5 as the same attributes of /parameters; NULL clears it. */
typedef struct gf_io_parent {
	char file[4096];
	char run_id[64];
	uint64_t collisions;
} gf_io_parent;
void gf_io_set_parent(const gf_io_parent *p);
const gf_io_parent *gf_io_get_parent(void);   /* NULL when the run is no branch */
/* The parent recorded in a snapshot: 0, -ENODATA if it is no branch, -EINVAL. */
int gf_snapshot_read_parent(const char *path, gf_io_parent *ret, char *err, size_t errlen);

#ifdef __cplusplus
}
#endif
#endif
