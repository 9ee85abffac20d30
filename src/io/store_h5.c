/* store_h5.c - the append-only series store STATE_DIR/series.h5.
 *
 * Layout (H5MD 1.1 time-dependent elements, as /observables of results.h5):
 *   /h5md                            version, creator, author
 *   /observables/<name>/step         int64[n], chunked, unlimited: collision count
 *   /observables/<name>/time         float64[n]: time in 1/gamma
 *   /observables/<name>/value        float64[n]
 *   /observables/<name>@every        collisions between points
 * for every series of the run (T, gamma_cal, crystal_state,
 * crystalline_fraction, band_centre, band_width, psi6), empty ones included.
 *
 * Why: the series grow with the run's length; snapshots record only how
 * many points of each series the store holds (gf_series.stored, the state
 * field series/<name>/count less the points the snapshot carries), so a
 * snapshot stays O(N + bins).  Crash safety: the file is opened, extended,
 * written, flushed and closed in one call (gf_store_append) and stays closed
 * in between, so a kill -9 outside that call leaves a consistent file, and
 * one inside it at worst leaves points beyond the last snapshot, which the
 * next resume cuts off (H5Dset_extent) before appending again: a resumed
 * run's store is bitwise the uninterrupted run's.  Readers may open the
 * file between appends (single writer; SWMR is not used because the file
 * is not kept open).
 */
#include "granflow/io.h"
#include "h5util.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define STORE_NAME "series.h5"
#define STORE_CHUNK 4096     /* points per chunk */
#define STORE_BATCH 8192     /* gf_store_append without force waits for this many new points */

static const char *const column[3] = {"step", "time", "value"};

struct gf_store {
	char *path;
	int64_t len[GF_SERIES_COUNT];   /* points in the file */
};

/* The run's series k whatever the scene measures (gf_run_series hides
 * the ones it does not; those stay empty). */
static const gf_series *series_of(const gf_run *run, int k)
{
	return gf_run_series(run, k);
}

static hid_t col_file_type(int c) { return c == 0 ? H5T_STD_I64LE : H5T_IEEE_F64LE; }
static hid_t col_mem_type(int c) { return c == 0 ? H5T_NATIVE_UINT64 : H5T_NATIVE_DOUBLE; }

/* A fresh store at path with every series empty. */
static int create_store(const char *path, const gf_run *run, char *err, size_t errlen)
{
	hsize_t zero = 0, unlimited = H5S_UNLIMITED, chunk = STORE_CHUNK;
	hid_t file, obs = -1, g = -1, sp = -1, dcpl = -1, d;
	char tmp[4200];
	int r = 0;

	snprintf(tmp, sizeof tmp, "%s.tmp-%ld", path, (long)getpid());
	h5u_quiet();
	file = H5Fcreate(tmp, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
	if (file < 0) {
		snprintf(err, errlen, "Cannot create the series store %s: H5Fcreate failed.", tmp);
		return -EIO;
	}
	if ((r = h5u_write_h5md(file, NULL, NULL, err, errlen)) < 0)
		goto close;
	obs = h5u_group(file, "observables", err, errlen);
	sp = H5Screate_simple(1, &zero, &unlimited);
	dcpl = H5Pcreate(H5P_DATASET_CREATE);
	if (obs < 0 || sp < 0 || dcpl < 0 || H5Pset_chunk(dcpl, 1, &chunk) < 0) {
		r = -EIO;
		snprintf(err, errlen, "Cannot set up the series store %s.", tmp);
		goto close;
	}
	for (int k = 0; k < GF_SERIES_COUNT && r == 0; k++) {
		const gf_series *s = series_of(run, k);
		g = h5u_group(obs, gf_series_name(k), err, errlen);
		if (g < 0) {
			r = (int)g;
			break;
		}
		r = h5u_attr_int64(g, "every", s ? s->every : 0, err, errlen);
		for (int c = 0; c < 3 && r == 0; c++) {
			d = H5Dcreate2(g, column[c], col_file_type(c), sp, H5P_DEFAULT, dcpl, H5P_DEFAULT);
			if (d < 0)
				r = h5u_fail(err, errlen, "H5Dcreate2", "dataset", g, column[c]);
			else
				H5Dclose(d);
		}
		H5Gclose(g);
	}
close:
	if (dcpl >= 0)
		H5Pclose(dcpl);
	if (sp >= 0)
		H5Sclose(sp);
	if (obs >= 0)
		H5Gclose(obs);
	if (H5Fclose(file) < 0 && r == 0) {
		r = -EIO;
		snprintf(err, errlen, "Cannot write the series store %s: H5Fclose failed.", tmp);
	}
	if (r == 0 && rename(tmp, path) < 0) {
		r = -errno;
		snprintf(err, errlen, "Cannot rename %s to %s: %s.", tmp, path, strerror(-r));
	}
	if (r < 0)
		unlink(tmp);
	return r;
}

/* Rows of dataset d; -1 on failure. */
static int64_t rows_of(hid_t d)
{
	hsize_t n = 0;
	hid_t sp = H5Dget_space(d);
	int ok = sp >= 0 && H5Sget_simple_extent_ndims(sp) == 1 && H5Sget_simple_extent_dims(sp, &n, NULL) == 1;

	if (sp >= 0)
		H5Sclose(sp);
	return ok ? (int64_t)n : -1;
}

/* Read (write = 0) or write rows [from, from + n) of dataset d (column c)
 * from or into buf; writing first extends d to from + n rows. */
static int rows_io(hid_t d, int c, int64_t from, int64_t n, void *buf, int write)
{
	hsize_t size = (hsize_t)(from + n), start = (hsize_t)from, count = (hsize_t)n;
	hid_t fs = -1, ms = -1;
	int r = 0;

	if (n == 0)
		return 0;
	if (write && H5Dset_extent(d, &size) < 0)
		return -EIO;
	fs = H5Dget_space(d);
	ms = H5Screate_simple(1, &count, NULL);
	if (fs < 0 || ms < 0 || H5Sselect_hyperslab(fs, H5S_SELECT_SET, &start, NULL, &count, NULL) < 0 ||
	    (write ? H5Dwrite(d, col_mem_type(c), ms, fs, H5P_DEFAULT, buf)
		   : H5Dread(d, col_mem_type(c), ms, fs, H5P_DEFAULT, buf)) < 0)
		r = -EIO;
	if (ms >= 0)
		H5Sclose(ms);
	if (fs >= 0)
		H5Sclose(fs);
	return r;
}

static hid_t open_column(hid_t file, int k, int c)
{
	char p[128];

	snprintf(p, sizeof p, "/observables/%s/%s", gf_series_name(k), column[c]);
	return H5Dopen2(file, p, H5P_DEFAULT);
}

/* A resumed run: cut every series back to what the run has stored, and put
 * the last GF_SERIES_TAIL points back into the run. */
static int resume_store(gf_store *st, gf_run *run, char *err, size_t errlen)
{
	hid_t file, d[3];
	int r = 0;

	h5u_quiet();
	file = H5Fopen(st->path, H5F_ACC_RDWR, H5P_DEFAULT);
	if (file < 0) {
		snprintf(err, errlen, "Cannot open the series store %s (missing or damaged), which the "
			 "snapshot's series continue.", st->path);
		return -EINVAL;
	}
	for (int k = 0; k < GF_SERIES_COUNT && r == 0; k++) {
		const gf_series *s = series_of(run, k);
		int64_t want = s ? s->stored : 0, tail;
		uint64_t *step = NULL;
		double *time = NULL, *value = NULL;
		for (int c = 0; c < 3; c++)
			d[c] = open_column(file, k, c);
		if (d[0] < 0 || d[1] < 0 || d[2] < 0) {
			r = -EINVAL;
			snprintf(err, errlen, "The series store %s lacks /observables/%s.", st->path, gf_series_name(k));
			goto next;
		}
		for (int c = 0; c < 3 && r == 0; c++) {
			int64_t have = rows_of(d[c]);
			hsize_t size = (hsize_t)want;
			if (have < want) {
				r = -EINVAL;
				snprintf(err, errlen, "The series store %s holds %lld points of %s/%s, fewer than "
					 "the %lld the snapshot covers.", st->path, (long long)have,
					 gf_series_name(k), column[c], (long long)want);
			} else if (have > want && H5Dset_extent(d[c], &size) < 0) {
				r = -EIO;
				snprintf(err, errlen, "Cannot cut %s/%s of %s back to %lld points: H5Dset_extent "
					 "failed.", gf_series_name(k), column[c], st->path, (long long)want);
			}
		}
		if (r < 0 || !s)
			goto next;
		st->len[k] = want;
		tail = want < GF_SERIES_TAIL ? want : GF_SERIES_TAIL;
		step = malloc(sizeof(*step) * (size_t)(tail ? tail : 1));
		time = malloc(sizeof(*time) * (size_t)(tail ? tail : 1));
		value = malloc(sizeof(*value) * (size_t)(tail ? tail : 1));
		if (!step || !time || !value) {
			r = -ENOMEM;
			snprintf(err, errlen, "Out of memory reading the series store %s.", st->path);
		} else if (rows_io(d[0], 0, want - tail, tail, step, 0) < 0 ||
			   rows_io(d[1], 1, want - tail, tail, time, 0) < 0 ||
			   rows_io(d[2], 2, want - tail, tail, value, 0) < 0) {
			r = -EINVAL;
			snprintf(err, errlen, "Cannot read %s of the series store %s (damaged).", gf_series_name(k),
				 st->path);
		} else if (gf_run_series_refill(run, k, tail, step, time, value) < 0) {
			r = -EINVAL;
			snprintf(err, errlen, "The series store %s does not continue into the snapshot's %s.",
				 st->path, gf_series_name(k));
		}
		free(step);
		free(time);
		free(value);
next:
		for (int c = 0; c < 3; c++)
			if (d[c] >= 0)
				H5Dclose(d[c]);
	}
	if (H5Fclose(file) < 0 && r == 0) {
		r = -EIO;
		snprintf(err, errlen, "Cannot close the series store %s: H5Fclose failed.", st->path);
	}
	return r;
}

int gf_store_open(const char *state_dir, gf_run *run, gf_store **ret, char *err, size_t errlen)
{
	gf_store *st = calloc(1, sizeof(*st));
	int r, resumed = 0;

	if (!st || asprintf(&st->path, "%s/%s", state_dir, STORE_NAME) < 0) {
		free(st);
		snprintf(err, errlen, "Out of memory opening the series store.");
		return -ENOMEM;
	}
	for (int k = 0; k < GF_SERIES_COUNT; k++) {
		const gf_series *s = series_of(run, k);
		if (s && s->count > 0)
			resumed = 1;
	}
	if (resumed)
		r = resume_store(st, run, err, errlen);
	else
		r = create_store(st->path, run, err, errlen);
	if (r < 0) {
		gf_store_close(st);
		return r;
	}
	*ret = st;
	return 0;
}

int gf_store_append(gf_store *st, gf_run *run, int force, char *err, size_t errlen)
{
	int64_t todo = 0;
	hid_t file, d;
	int r = 0;

	for (int k = 0; k < GF_SERIES_COUNT; k++) {
		const gf_series *s = series_of(run, k);
		if (s)
			todo += s->count - st->len[k];
	}
	if (todo == 0 || (!force && todo < STORE_BATCH))
		return 0;
	h5u_quiet();
	file = H5Fopen(st->path, H5F_ACC_RDWR, H5P_DEFAULT);
	if (file < 0) {
		snprintf(err, errlen, "Cannot open the series store %s to append (missing or damaged).",
			 st->path);
		return -EIO;
	}
	for (int k = 0; k < GF_SERIES_COUNT && r == 0; k++) {
		const gf_series *s = series_of(run, k);
		if (!s || s->count == st->len[k])
			continue;
		int64_t first = s->count - s->n, from = st->len[k] - first, n = s->count - st->len[k];
		if (from < 0) {
			r = -EINVAL;
			snprintf(err, errlen, "The run no longer holds points %lld.. of %s for the store.",
				 (long long)st->len[k], gf_series_name(k));
			break;
		}
		void *col[3] = {s->step + from, s->time + from, s->value + from};
		for (int c = 0; c < 3 && r == 0; c++) {
			d = open_column(file, k, c);
			if (d < 0 || rows_io(d, c, st->len[k], n, col[c], 1) < 0) {
				r = -EIO;
				snprintf(err, errlen, "Cannot append %lld points to %s/%s of %s.", (long long)n,
					 gf_series_name(k), column[c], st->path);
			}
			if (d >= 0)
				H5Dclose(d);
		}
	}
	if (r == 0 && H5Fflush(file, H5F_SCOPE_LOCAL) < 0) {
		r = -EIO;
		snprintf(err, errlen, "Cannot flush the series store %s.", st->path);
	}
	if (H5Fclose(file) < 0 && r == 0) {
		r = -EIO;
		snprintf(err, errlen, "Cannot close the series store %s.", st->path);
	}
	if (r < 0)
		return r;
	for (int k = 0; k < GF_SERIES_COUNT; k++) {
		const gf_series *s = series_of(run, k);
		if (s && s->count > st->len[k]) {
			st->len[k] = s->count;
			gf_run_series_stored(run, k, s->count);
		}
	}
	return 0;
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
	hid_t file = -1, d;
	int r = 0;

	*ret = NULL;
	if (!s)
		return 0;
	/* points 0..stored-1 from the file, the rest from the run */
	int64_t stored = st->len[which], n = s->count, first = s->count - s->n;
	if (stored < first) {
		snprintf(err, errlen, "The run no longer holds points %lld.. of %s.", (long long)stored,
			 gf_series_name(which));
		return -EINVAL;
	}
	out = calloc(1, sizeof(*out));
	if (!out)
		return -ENOMEM;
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
	void *col[3] = {out->step, out->time, out->value};
	if (stored > 0) {
		h5u_quiet();
		file = H5Fopen(st->path, H5F_ACC_RDONLY, H5P_DEFAULT);
		for (int c = 0; c < 3 && r == 0; c++) {
			d = file < 0 ? -1 : open_column(file, which, c);
			if (d < 0 || rows_of(d) < stored || rows_io(d, c, 0, stored, col[c], 0) < 0)
				r = -EIO;
			if (d >= 0)
				H5Dclose(d);
		}
		if (file >= 0)
			H5Fclose(file);
		if (r < 0) {
			gf_store_series_free(out);
			snprintf(err, errlen, "Cannot read %s from the series store %s.", gf_series_name(which),
				 st->path);
			return r;
		}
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
		free(st->path);
		free(st);
	}
	return NULL;
}
