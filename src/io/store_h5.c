/* store_h5.c - the append-only series store: STATE_DIR/series.d/ and its index STATE_DIR/series.h5.
 *
 * Layout:
 *   series.d/<name>.step    raw int64 (native), one per point: collision count
 *   series.d/<name>.time    raw float64: time in 1/gamma
 *   series.d/<name>.value   raw float64
 * for every series the run measures (T, gamma_cal, crystal_state,
 * crystalline_fraction, band_centre, band_width, psi6), and
 *   series.h5               H5MD 1.1: /h5md, /observables/<name>/{step,
 *                           time, value} (HDF5 external storage: the raw
 *                           files above, relative names; time and value
 *                           with the unit attribute of the live results.h5,
 *                           from gf_series_unit) and
 *                           /observables/<name>@every
 * (series the run does not measure are empty datasets in series.h5).
 *
 * Why: the series grow with the run's length; snapshots record only how
 * many points of each series the store holds (gf_series.stored), so a
 * snapshot stays O(N + bins).
 *
 * Crash safety (docs/reliability.md "Series store"): a byte of a raw file
 * that a snapshot covers is never written again, only appended after or
 * cut off; series.h5 is never modified, only replaced whole (temporary
 * file, rename).  So a kill -9 at any moment (inside a raw write, inside
 * HDF5 writing the index, between the two) leaves every covered point
 * intact: at worst points beyond the last snapshot, which the next resume
 * cuts off (ftruncate), and an old or a new index, which the resume
 * rewrites anyway from the raw files and the snapshot.  Appending into a
 * real HDF5 dataset in place (H5Dset_extent, H5Dwrite, H5Fclose) rewrites
 * B-tree nodes and object headers that also describe the old points, and a
 * kill in the middle of that can make the whole history unreadable.
 * Before a snapshot the raw files are fdatasync'ed (the snapshot promises
 * they hold what it covers, also after a power cut); other appends are
 * not (a kill -9 keeps what was written; a power cut loses at most points
 * the next resume would cut off anyway).
 */
#include "granflow/io.h"
#include "h5util.h"

#include <errno.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define STORE_NAME "series.h5"
#define STORE_RAW "series.d"
#define STORE_CHUNK 4096     /* points per chunk of an empty (unmeasured) series */
#define STORE_BATCH 8192     /* gf_store_append without force waits for this many new points */
#define POINT 8              /* bytes per point in each raw column */

static const char *const column[3] = {"step", "time", "value"};

/* The unit attribute of column c of series k (none for the step), as in
 * results.h5 (src/io/results_h5.c: the one table, gf_series_unit). */
static const char *column_unit(int k, int c)
{
	return c == 0 ? NULL : c == 1 ? "1/gamma" : gf_series_unit(k);
}

struct gf_store {
	char *dir;                      /* the state directory */
	char *path;                     /* DIR/series.h5 */
	int fd[GF_SERIES_COUNT][3];     /* raw columns of the measured series, -1 for the others */
	int64_t len[GF_SERIES_COUNT];   /* points in the store (what series.h5 says) */
};

/* The run's series k whatever the scene measures (gf_run_series hides
 * the ones it does not; those stay empty). */
static const gf_series *series_of(const gf_run *run, int k)
{
	return gf_run_series(run, k);
}

static hid_t col_type(int c) { return c == 0 ? H5T_NATIVE_INT64 : H5T_NATIVE_DOUBLE; }

/* "series.d/T.value": the raw file's name relative to the state directory
 * (also its name in series.h5's external file list). */
static void raw_name(char *buf, size_t len, int k, int c)
{
	snprintf(buf, len, STORE_RAW "/%s.%s", gf_series_name(k), column[c]);
}

static int fsync_path(const char *path, int dir)
{
	int fd = open(path, (dir ? O_DIRECTORY : 0) | O_RDONLY | O_CLOEXEC), r = 0;
	if (fd < 0)
		return -errno;
	if (fsync(fd) < 0)
		r = -errno;
	close(fd);
	return r;
}

static int pwrite_all(int fd, const void *buf, size_t n, off_t off)
{
	const char *p = buf;
	while (n > 0) {
		ssize_t w = pwrite(fd, p, n, off);
		if (w < 0 && errno == EINTR)
			continue;
		if (w <= 0)
			return w < 0 ? -errno : -EIO;
		p += w;
		n -= (size_t)w;
		off += w;
	}
	return 0;
}

static int pread_all(int fd, void *buf, size_t n, off_t off)
{
	char *p = buf;
	while (n > 0) {
		ssize_t got = pread(fd, p, n, off);
		if (got < 0 && errno == EINTR)
			continue;
		if (got <= 0)
			return got < 0 ? -errno : -ENODATA;
		p += got;
		n -= (size_t)got;
		off += got;
	}
	return 0;
}

/* Append "fmt ..." to the log buffer (a sentence per call). */
static void log_add(char *log, size_t loglen, const char *fmt, ...)
{
	size_t used = strlen(log);
	va_list ap;
	if (used + 2 >= loglen)
		return;
	if (used > 0)
		log[used++] = ' ', log[used] = '\0';
	va_start(ap, fmt);
	vsnprintf(log + used, loglen - used, fmt, ap);
	va_end(ap);
}

/* Write the index series.h5 for the points in st->len: a fresh file beside
 * it, renamed into place (fsync'ed first, and the directory after, when
 * sync is set).  Never touches the raw files. */
static int write_index(gf_store *st, const gf_run *run, int sync, char *err, size_t errlen)
{
	hsize_t zero = 0, unlimited = H5S_UNLIMITED, chunk = STORE_CHUNK;
	hid_t file, obs = -1, g = -1, sp = -1, dcpl = -1, d;
	char tmp[4200], name[128], why[512] = "";
	int r = 0;

	snprintf(tmp, sizeof tmp, "%s.tmp-%ld", st->path, (long)getpid());
	h5u_quiet();
	file = H5Fcreate(tmp, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
	if (file < 0) {
		snprintf(err, errlen, "Cannot create the series store index %s: H5Fcreate failed.", tmp);
		return -EIO;
	}
	if ((r = h5u_write_h5md(file, NULL, NULL, why, sizeof why)) < 0 ||
	    (r = h5u_attr_string(file, "store", "granflow series store 2: the points are in the raw files "
				 "series.d/<name>.{step,time,value} beside this file (HDF5 external storage, "
				 "names relative to this file: readers set HDF5_EXTFILE_PREFIX='${ORIGIN}')",
				 why, sizeof why)) < 0 ||
	    (obs = h5u_group(file, "observables", why, sizeof why)) < 0) {
		r = r < 0 ? r : (int)obs;
		goto close;
	}
	for (int k = 0; k < GF_SERIES_COUNT && r == 0; k++) {
		const gf_series *s = series_of(run, k);
		g = h5u_group(obs, gf_series_name(k), why, sizeof why);
		if (g < 0) {
			r = (int)g;
			break;
		}
		r = h5u_attr_int64(g, "every", s ? s->every : 0, why, sizeof why);
		for (int c = 0; c < 3 && r == 0; c++) {
			/* a measured series: its raw file; the others: an empty chunked dataset */
			hsize_t n = (hsize_t)st->len[k];
			sp = H5Screate_simple(1, s ? &n : &zero, &unlimited);
			dcpl = H5Pcreate(H5P_DATASET_CREATE);
			raw_name(name, sizeof name, k, c);
			if (sp < 0 || dcpl < 0 ||
			    (s ? H5Pset_external(dcpl, name, 0, H5F_UNLIMITED) : H5Pset_chunk(dcpl, 1, &chunk)) < 0)
				r = h5u_fail(why, sizeof why, s ? "H5Pset_external" : "H5Pset_chunk", "dataset", g,
					     column[c]);
			else if ((d = H5Dcreate2(g, column[c], col_type(c), sp, H5P_DEFAULT, dcpl, H5P_DEFAULT)) < 0)
				r = h5u_fail(why, sizeof why, "H5Dcreate2", "dataset", g, column[c]);
			else {
				if (column_unit(k, c))
					r = h5u_attr_string(d, "unit", column_unit(k, c), why, sizeof why);
				H5Dclose(d);
			}
			if (dcpl >= 0)
				H5Pclose(dcpl);
			if (sp >= 0)
				H5Sclose(sp);
			dcpl = sp = -1;
		}
		H5Gclose(g);
	}
close:
	if (obs >= 0)
		H5Gclose(obs);
	if (H5Fclose(file) < 0 && r == 0) {
		r = -EIO;
		snprintf(why, sizeof why, "H5Fclose failed");
	}
	if (r < 0)
		snprintf(err, errlen, "Cannot write the series store index %s: %s.", tmp, why);
	if (r == 0 && sync && (r = fsync_path(tmp, 0)) < 0)
		snprintf(err, errlen, "Cannot fsync %s: %s.", tmp, strerror(-r));
	if (r == 0 && rename(tmp, st->path) < 0) {
		r = -errno;
		snprintf(err, errlen, "Cannot rename %s to %s: %s.", tmp, st->path, strerror(-r));
	}
	if (r < 0)
		unlink(tmp);
	else if (sync)
		fsync_path(st->dir, 1);
	return r;
}

/* Points of column c of series k that the index at path holds, and for an
 * old (version 1: chunked datasets holding the points themselves) index,
 * rows [from, from + n) of it into buf when buf is not NULL.  -1 when the
 * index cannot be opened or lacks the column; -2 when reading the rows
 * failed or the index is not a version-1 store. */
static int64_t index_column(const char *path, int k, int c, int64_t from, int64_t n, void *buf)
{
	char p[128];
	hsize_t rows = 0, start = (hsize_t)from, count = (hsize_t)n;
	hid_t file, d = -1, sp = -1, ms = -1, dcpl = -1;
	int64_t r = -1;

	h5u_quiet();
	file = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
	if (file < 0)
		return -1;
	snprintf(p, sizeof p, "/observables/%s/%s", gf_series_name(k), column[c]);
	if (H5Lexists(file, "/observables", H5P_DEFAULT) > 0 && H5Lexists(file, p, H5P_DEFAULT) > 0)
		d = H5Dopen2(file, p, H5P_DEFAULT);
	if (d >= 0)
		sp = H5Dget_space(d);
	if (sp >= 0 && H5Sget_simple_extent_ndims(sp) == 1 && H5Sget_simple_extent_dims(sp, &rows, NULL) == 1)
		r = (int64_t)rows;
	if (r >= 0 && buf) {
		dcpl = H5Dget_create_plist(d);
		ms = H5Screate_simple(1, &count, NULL);
		if (dcpl < 0 || H5Pget_layout(dcpl) != H5D_CHUNKED || r < from + n || ms < 0 || n == 0 ||
		    H5Sselect_hyperslab(sp, H5S_SELECT_SET, &start, NULL, &count, NULL) < 0 ||
		    H5Dread(d, col_type(c), ms, sp, H5P_DEFAULT, buf) < 0)
			r = -2;
	}
	if (ms >= 0)
		H5Sclose(ms);
	if (dcpl >= 0)
		H5Pclose(dcpl);
	if (sp >= 0)
		H5Sclose(sp);
	if (d >= 0)
		H5Dclose(d);
	H5Fclose(file);
	return r;
}

static int open_raw(gf_store *st, int k, int c, int trunc, char *err, size_t errlen)
{
	char rel[128], path[4400];

	raw_name(rel, sizeof rel, k, c);
	snprintf(path, sizeof path, "%s/%s", st->dir, rel);
	st->fd[k][c] = open(path, O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW | (trunc ? O_TRUNC : 0), 0666);
	if (st->fd[k][c] < 0) {
		int r = -errno;
		snprintf(err, errlen, "Cannot open the series store file %s: %s.", path, strerror(-r));
		return r;
	}
	return 0;
}

static int read_rows(const gf_store *st, int k, int64_t from, int64_t n, uint64_t *step, double *time,
		     double *value)
{
	void *col[3] = {step, time, value};
	for (int c = 0; c < 3; c++) {
		int r = st->fd[k][c] < 0 ? -EBADF
					 : pread_all(st->fd[k][c], col[c], (size_t)n * POINT, (off_t)from * POINT);
		if (r < 0)
			return r;
	}
	return 0;
}

/* Make every raw column of series k hold exactly want points: cut off what
 * lies beyond (points after the snapshot), or fill a column that is too
 * short from a version-1 index (a store written before series.d/).  Adds
 * what it did to log. */
static int raw_fit(gf_store *st, int k, int64_t want, char *log, size_t loglen, char *err, size_t errlen)
{
	for (int c = 0; c < 3; c++) {
		struct stat sb;
		char rel[128];
		int fd = st->fd[k][c];
		raw_name(rel, sizeof rel, k, c);
		if (fstat(fd, &sb) < 0)
			return -errno;
		int64_t have = (int64_t)sb.st_size / POINT;
		if (have < want) {
			/* a version-1 store holds the points in series.h5 itself */
			int64_t n = want - have;
			void *buf = malloc((size_t)n * POINT);
			int64_t got = buf ? index_column(st->path, k, c, have, n, buf) : -1;
			int r = got >= want && pwrite_all(fd, buf, (size_t)n * POINT, (off_t)have * POINT) == 0 ? 0 : -EINVAL;
			free(buf);
			if (r < 0) {
				snprintf(err, errlen, "The series store %s/%s holds %lld points, fewer than the %lld "
					 "the snapshot covers (deleted or damaged outside granflowd); its history "
					 "before the snapshot is lost.", st->dir, rel, (long long)have, (long long)want);
				return r;
			}
			if (c == 0)
				log_add(log, loglen, "Copied %lld points of %s from the old series store %s into "
					"%s/" STORE_RAW "/.", (long long)n, gf_series_name(k), st->path, st->dir);
		} else if (sb.st_size != (off_t)want * POINT) {
			if (ftruncate(fd, (off_t)want * POINT) < 0) {
				int r = -errno;
				snprintf(err, errlen, "Cannot cut %s/%s back to the snapshot's %lld points: %s.", st->dir,
					 rel, (long long)want, strerror(-r));
				return r;
			}
			if (c == 0)
				log_add(log, loglen, "Cut %s back to the snapshot's %lld points (%lld after it dropped).",
					gf_series_name(k), (long long)want, (long long)(have - want));
		}
	}
	return 0;
}

/* A resumed run: fit every raw column to the points the snapshot says are
 * stored, put the last GF_SERIES_TAIL of them back into the run, and
 * rewrite the index (saying so when it was missing, damaged or short). */
static int resume_store(gf_store *st, gf_run *run, char *log, size_t loglen, char *err, size_t errlen)
{
	int r = 0, index_bad = 0;
	char why[256] = "";

	for (int k = 0; k < GF_SERIES_COUNT && r == 0; k++) {
		const gf_series *s = series_of(run, k);
		if (!s)
			continue;
		int64_t want = s->stored, tail = want < GF_SERIES_TAIL ? want : GF_SERIES_TAIL;
		for (int c = 0; c < 3; c++) {
			int64_t rows = index_column(st->path, k, c, 0, 0, NULL);
			if (!index_bad && rows < want) {
				index_bad = 1;
				if (rows == -1)
					snprintf(why, sizeof why, "missing, unreadable or without /observables/%s/%s",
						 gf_series_name(k), column[c]);
				else
					snprintf(why, sizeof why, "it lists %lld points of %s, the snapshot covers %lld",
						 (long long)rows, gf_series_name(k), (long long)want);
			}
		}
		for (int c = 0; c < 3 && r == 0; c++)
			r = open_raw(st, k, c, 0, err, errlen);
		if (r == 0)
			r = raw_fit(st, k, want, log, loglen, err, errlen);
		if (r < 0)
			break;
		st->len[k] = want;
		uint64_t *step = malloc(sizeof(*step) * (size_t)(tail ? tail : 1));
		double *time = malloc(sizeof(*time) * (size_t)(tail ? tail : 1));
		double *value = malloc(sizeof(*value) * (size_t)(tail ? tail : 1));
		if (!step || !time || !value) {
			r = -ENOMEM;
			snprintf(err, errlen, "Out of memory reading the series store %s.", st->dir);
		} else if (read_rows(st, k, want - tail, tail, step, time, value) < 0) {
			r = -EIO;
			snprintf(err, errlen, "Cannot read %s from the series store %s/" STORE_RAW ".",
				 gf_series_name(k), st->dir);
		} else if ((r = gf_run_series_refill(run, k, tail, step, time, value)) == -ENOMEM) {
			snprintf(err, errlen, "Out of memory refilling %s from the series store %s.",
				 gf_series_name(k), st->dir);
		} else if (r < 0) {
			r = -EINVAL;
			snprintf(err, errlen, "The series store %s/" STORE_RAW " does not continue into the "
				 "snapshot's %s (the store of another run?); its history before the snapshot is "
				 "lost.", st->dir, gf_series_name(k));
		}
		free(step);
		free(time);
		free(value);
	}
	if (r < 0)
		return r;
	if ((r = write_index(st, run, 1, err, errlen)) < 0)
		return r;
	if (index_bad)
		log_add(log, loglen, "The series store index %s was damaged (%s); rebuilt it from %s/" STORE_RAW
			" and the snapshot, no point lost.", st->path, why, st->dir);
	return 0;
}

static gf_store *store_new(const char *state_dir)
{
	gf_store *st = calloc(1, sizeof(*st));
	if (!st)
		return NULL;
	for (int k = 0; k < GF_SERIES_COUNT; k++)
		for (int c = 0; c < 3; c++)
			st->fd[k][c] = -1;
	st->dir = strdup(state_dir);
	if (!st->dir || asprintf(&st->path, "%s/%s", state_dir, STORE_NAME) < 0) {
		st->path = NULL;
		return gf_store_close(st);
	}
	return st;
}

int gf_store_open(const char *state_dir, gf_run *run, gf_store **ret, char *log, size_t loglen,
		  char *err, size_t errlen)
{
	gf_store *st = store_new(state_dir);
	char raw[4200], scratch[1024];
	int r = 0, resumed = 0;
	struct stat sb;

	*ret = NULL;
	if (!log || !loglen)
		log = scratch, loglen = sizeof scratch;   /* not reported */
	log[0] = '\0';
	err[0] = '\0';
	if (!st) {
		snprintf(err, errlen, "Out of memory opening the series store.");
		return -ENOMEM;
	}
	snprintf(raw, sizeof raw, "%s/" STORE_RAW, state_dir);
	if (mkdir(raw, 0777) < 0 && errno != EEXIST) {
		r = -errno;
		snprintf(err, errlen, "Cannot create the series store directory %s: %s.", raw, strerror(-r));
	} else if (lstat(raw, &sb) < 0 || !S_ISDIR(sb.st_mode)) {
		r = -ENOTDIR;
		snprintf(err, errlen, "The series store %s is not a directory.", raw);
	}
	for (int k = 0; k < GF_SERIES_COUNT; k++) {
		const gf_series *s = series_of(run, k);
		if (s && s->count > 0)
			resumed = 1;
	}
	if (r == 0 && resumed) {
		r = resume_store(st, run, log, loglen, err, errlen);
	} else if (r == 0) {
		/* a fresh run: every series empty, a store of an earlier run replaced */
		for (int k = 0; k < GF_SERIES_COUNT && r == 0; k++) {
			char rel[128], path[4400];
			for (int c = 0; c < 3 && r == 0; c++) {
				if (series_of(run, k)) {
					r = open_raw(st, k, c, 1, err, errlen);
					continue;
				}
				raw_name(rel, sizeof rel, k, c);
				snprintf(path, sizeof path, "%s/%s", state_dir, rel);
				unlink(path);
			}
		}
		if (r == 0)
			fsync_path(raw, 1);
		if (r == 0)
			r = write_index(st, run, 1, err, errlen);
	}
	if (r < 0) {
		gf_store_close(st);
		return r;
	}
	*ret = st;
	return 0;
}

int gf_store_append(gf_store *st, gf_run *run, int force, char *err, size_t errlen)
{
	int64_t todo = 0, was[GF_SERIES_COUNT];
	int r = 0;

	for (int k = 0; k < GF_SERIES_COUNT; k++) {
		const gf_series *s = series_of(run, k);
		if (s)
			todo += s->count - st->len[k];
	}
	if (todo == 0 || (!force && todo < STORE_BATCH))
		return 0;
	/* all of them: the loop below stops at the first failure */
	memcpy(was, st->len, sizeof(was));
	/* the raw points first, after the stored ones (never over them) */
	for (int k = 0; k < GF_SERIES_COUNT && r == 0; k++) {
		const gf_series *s = series_of(run, k);
		if (!s || s->count == st->len[k])
			continue;
		int64_t first = s->count - s->n, from = st->len[k] - first, n = s->count - st->len[k];
		if (from < 0 || st->fd[k][0] < 0) {
			r = -EINVAL;
			snprintf(err, errlen, "The run no longer holds points %lld.. of %s for the store.",
				 (long long)st->len[k], gf_series_name(k));
			break;
		}
		const void *col[3] = {s->step + from, s->time + from, s->value + from};
		for (int c = 0; c < 3 && r == 0; c++) {
			r = pwrite_all(st->fd[k][c], col[c], (size_t)n * POINT, (off_t)st->len[k] * POINT);
			if (r < 0)
				snprintf(err, errlen, "Cannot append %lld points to %s/" STORE_RAW "/%s.%s: %s.",
					 (long long)n, st->dir, gf_series_name(k), column[c], strerror(-r));
		}
	}
	/* then an index that lists them */
	for (int k = 0; k < GF_SERIES_COUNT && r == 0; k++) {
		const gf_series *s = series_of(run, k);
		if (s)
			st->len[k] = s->count;
	}
	/* before a snapshot: durable, also what earlier appends wrote */
	if (r == 0 && force)
		for (int k = 0; k < GF_SERIES_COUNT && r == 0; k++)
			for (int c = 0; c < 3 && r == 0 && st->fd[k][c] >= 0; c++)
				if (fdatasync(st->fd[k][c]) < 0) {
					r = -errno;
					snprintf(err, errlen, "Cannot fdatasync %s/" STORE_RAW "/%s.%s: %s.", st->dir,
						 gf_series_name(k), column[c], strerror(-r));
				}
	if (r == 0)
		r = write_index(st, run, force, err, errlen);
	if (r < 0) {
		memcpy(st->len, was, sizeof(was));
		return r;
	}
	for (int k = 0; k < GF_SERIES_COUNT; k++)
		if (series_of(run, k) && st->len[k] > was[k])
			gf_run_series_stored(run, k, st->len[k]);
	return 0;
}

int gf_store_read(const gf_store *st, int which, int64_t from, int64_t n, uint64_t *step, double *time,
		  double *value, char *err, size_t errlen)
{
	if (which < 0 || which >= GF_SERIES_COUNT || from < 0 || n < 0 || from + n > st->len[which]) {
		snprintf(err, errlen, "Points %lld..%lld of series %d are not in the series store (it holds %lld).",
			 (long long)from, (long long)(from + n), which,
			 (long long)(which >= 0 && which < GF_SERIES_COUNT ? st->len[which] : 0));
		return -EINVAL;
	}
	if (n == 0)
		return 0;
	int r = read_rows(st, which, from, n, step, time, value);
	if (r < 0)
		snprintf(err, errlen, "Cannot read %s from the series store %s/" STORE_RAW ": %s.",
			 gf_series_name(which), st->dir, strerror(-r));
	return r;
}

void gf_store_series_free(gf_series *s)
{
	if (!s)
		return;
	free(s->step);
	free(s->time);
	free(s->value);
	free(s);
}

int gf_store_series(gf_store *st, const gf_run *run, int which, gf_series **ret,
		    char *err, size_t errlen)
{
	const gf_series *s = series_of(run, which);
	gf_series *out;
	int r;

	*ret = NULL;
	if (!s)
		return 0;
	/* points 0..stored-1 from the store, the rest from the run */
	int64_t stored = st->len[which], n = s->count, first = s->count - s->n;
	if (stored < first) {
		snprintf(err, errlen, "The run no longer holds points %lld.. of %s.", (long long)stored,
			 gf_series_name(which));
		return -EINVAL;
	}
	out = calloc(1, sizeof(*out));
	if (!out) {
		snprintf(err, errlen, "Out of memory for the series %s.", gf_series_name(which));
		return -ENOMEM;
	}
	*out = *s;
	out->n = out->cap = n;
	out->step = malloc(sizeof(*out->step) * (size_t)(n ? n : 1));
	out->time = malloc(sizeof(*out->time) * (size_t)(n ? n : 1));
	out->value = malloc(sizeof(*out->value) * (size_t)(n ? n : 1));
	if (!out->step || !out->time || !out->value) {
		gf_store_series_free(out);
		snprintf(err, errlen, "Out of memory for %lld points of %s.", (long long)n, gf_series_name(which));
		return -ENOMEM;
	}
	if ((r = gf_store_read(st, which, 0, stored, out->step, out->time, out->value, err, errlen)) < 0) {
		gf_store_series_free(out);
		return r;
	}
	int64_t from = stored - first;
	memcpy(out->step + stored, s->step + from, sizeof(*s->step) * (size_t)(n - stored));
	memcpy(out->time + stored, s->time + from, sizeof(*s->time) * (size_t)(n - stored));
	memcpy(out->value + stored, s->value + from, sizeof(*s->value) * (size_t)(n - stored));
	*ret = out;
	return 0;
}

gf_store *gf_store_close(gf_store *st)
{
	if (st) {
		for (int k = 0; k < GF_SERIES_COUNT; k++)
			for (int c = 0; c < 3; c++)
				if (st->fd[k][c] >= 0)
					close(st->fd[k][c]);
		free(st->dir);
		free(st->path);
		free(st);
	}
	return NULL;
}
