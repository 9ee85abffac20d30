/* snapshot_read.c - checks and loads STATE_DIR/snapshots/snap-<collisions>.h5
 * (their layout: snapshot_h5.c, which writes them).
 *
 * Invariants a loaded file must satisfy, all checked before anything is
 * built: format_version GF_STATE_VERSION_MIN to GF_STATE_VERSION (an
 * older one converted by gf_state_load; a version-1 file, the raw byte
 * dump of earlier releases, is refused with a sentence saying so);
 * every field of the scene's table exists with exactly its type and shape;
 * the scene text is at most SCENE_MAX bytes; checksum == FNV-1a 64 over
 * the fields (gf_state_checksum) followed by the scene text; every value
 * within its bounds and the cross-checks of gf_state_load; and the rebuilt
 * run's digest (gf_state_digest: in the file's format) equals the digest
 * attribute.
 */
#include "granflow/io.h"
#include "granflow/state.h"
#include "granflow/structure.h"
#include "h5util.h"
#include "snapshot_impl.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* ------------------------------------------------------------ fields */

static const struct { const char *name; } type_names[GF_FT_COUNT] = {
	[GF_FT_F64] = {"float64"}, [GF_FT_U64] = {"uint64"}, [GF_FT_I64] = {"int64"},
	[GF_FT_U32] = {"uint32"}, [GF_FT_I32] = {"int32"},
};

/* Describe HDF5 type t ("float64", "int32", "a string") into buf. */
static void type_name(hid_t t, char *buf, size_t len)
{
	H5T_class_t cls = H5Tget_class(t);
	size_t size = H5Tget_size(t);

	if (cls == H5T_FLOAT)
		snprintf(buf, len, "float%zu", 8 * size);
	else if (cls == H5T_INTEGER)
		snprintf(buf, len, "%sint%zu", H5Tget_sign(t) == H5T_SGN_NONE ? "u" : "", 8 * size);
	else
		snprintf(buf, len, "HDF5 class %d", (int)cls);
}

/* Whether the file's type t is exactly field type ft (class, size, sign;
 * either byte order, HDF5 converts). */
static int type_matches(hid_t t, int ft)
{
	H5T_class_t cls = H5Tget_class(t);
	size_t size = H5Tget_size(t);

	if (ft == GF_FT_F64)
		return cls == H5T_FLOAT && size == 8;
	if (cls != H5T_INTEGER || size != gf_field_type_size(ft))
		return 0;
	return (H5Tget_sign(t) == H5T_SGN_NONE) == (ft == GF_FT_U64 || ft == GF_FT_U32);
}

/* An open field: its attribute (rank 0) or dataset, type and space. */
typedef struct field_io {
	gf_field *f;
	char path[256];
	hid_t g, o, t, s;
} field_io;

/* Open field f's group and its attribute or dataset, with type and space;
 * field_close closes whatever was opened. */
static int field_open(hid_t file, gf_field *f, field_io *io, char *err, size_t errlen)
{
	*io = (field_io){ .f = f, .g = -1, .o = -1, .t = -1, .s = -1 };
	gf_field_path(f, io->path, sizeof io->path);
	io->g = snap_open_field_group(file, f, 0);
	if (io->g < 0) {
		snprintf(err, errlen, "state field %s is missing (no group)", io->path);
		return -EINVAL;
	}
	if (f->rank == 0) {
		if (H5Aexists(io->g, f->name) <= 0 || (io->o = H5Aopen(io->g, f->name, H5P_DEFAULT)) < 0) {
			snprintf(err, errlen, "state field %s is missing (an attribute of its group)", io->path);
			return -EINVAL;
		}
		io->t = H5Aget_type(io->o);
		io->s = H5Aget_space(io->o);
	} else {
		if (H5Lexists(io->g, f->name, H5P_DEFAULT) <= 0 ||
		    (io->o = H5Dopen2(io->g, f->name, H5P_DEFAULT)) < 0) {
			snprintf(err, errlen, "state field %s is missing (a dataset)", io->path);
			return -EINVAL;
		}
		io->t = H5Dget_type(io->o);
		io->s = H5Dget_space(io->o);
	}
	if (io->t < 0 || io->s < 0) {
		snprintf(err, errlen, "state field %s cannot be inspected", io->path);
		return -EINVAL;
	}
	if (!type_matches(io->t, f->type)) {
		char got[64];
		type_name(io->t, got, sizeof got);
		snprintf(err, errlen, "state field %s has type %s; the format says %s", io->path, got,
			 type_names[f->type].name);
		return -EINVAL;
	}
	return 0;
}

static void field_close(field_io *io)
{
	if (io->s >= 0)
		H5Sclose(io->s);
	if (io->t >= 0)
		H5Tclose(io->t);
	if (io->o >= 0)
		(io->f->rank == 0 ? H5Aclose : H5Dclose)(io->o);
	if (io->g >= 0)
		H5Gclose(io->g);
}

/* Does the dataset store all the bytes of rows rows?  One that does not (a
 * crafted extent, a file cut short) is damage, not a request for memory. */
static int stores_rows(const field_io *io, uint64_t rows)
{
	const gf_field *f = io->f;
	uint64_t per_row = (f->rank == 2 ? f->dims[1] : 1) * gf_field_type_size(f->type);
	return (hsize_t)H5Dget_storage_size(io->o) >= (hsize_t)(rows * per_row);
}

/* The loaded value of the integer scalar f (a bound gf_state_max_rows named:
 * below its maxlen, or not positive) as the file has it. */
static long long bound_value(const gf_field *f)
{
	switch (f->type) {
	case GF_FT_I64: return (long long)*(const int64_t *)f->data;
	case GF_FT_U64: return (long long)*(const uint64_t *)f->data;
	case GF_FT_I32: return (long long)*(const int32_t *)f->data;
	default: return (long long)*(const uint32_t *)f->data;
	}
}

/* A GF_FF_VARLEN field takes the file's length, within what the state
 * allows (gf_state_max_rows: maxlen, or the count of its series) and what
 * the dataset stores, before any memory is sized from it. */
static int field_take_length(gf_state *st, size_t k, const field_io *io, uint64_t rows, char *err,
			     size_t errlen)
{
	const gf_field *by;
	uint64_t most = gf_state_max_rows(st, k, &by);
	if (rows > most) {
		if (by) {
			snprintf(err, errlen, "state field %s has %llu rows, more than the points pushed: its "
				 "group's %s is %lld (the file is damaged)", io->path,
				 (unsigned long long)rows, by->name, bound_value(by));
		} else {
			snprintf(err, errlen, "state field %s has %llu rows, more than the %llu it may hold "
				 "(the file is damaged)", io->path, (unsigned long long)rows,
				 (unsigned long long)most);
		}
		return -EINVAL;
	}
	if (!stores_rows(io, rows)) {
		snprintf(err, errlen, "state field %s does not store its %llu rows (the file is damaged)",
			 io->path, (unsigned long long)rows);
		return -EINVAL;
	}
	if (gf_state_resize(st, k, rows) < 0) {
		snprintf(err, errlen, "out of memory for state field %s (%llu rows)", io->path,
			 (unsigned long long)rows);
		return -ENOMEM;
	}
	return 0;
}

/* The file's shape of the field against the format's (a GF_FF_VARLEN field
 * first takes the file's length). */
static int field_shape(gf_state *st, size_t k, const field_io *io, char *err, size_t errlen)
{
	const gf_field *f = io->f;
	hsize_t dims[2] = {0, 0};
	int r, rank = H5Sget_simple_extent_ndims(io->s);
	if (rank >= 0 && rank <= 2)
		H5Sget_simple_extent_dims(io->s, dims, NULL);
	if (rank == f->rank && f->rank >= 1 && (f->flags & GF_FF_VARLEN) &&
	    (rank == 1 || dims[1] == f->dims[1]) &&
	    (r = field_take_length(st, k, io, dims[0], err, errlen)) < 0)
		return r;
	if (rank == f->rank && (rank < 1 || dims[0] == f->dims[0]) && (rank < 2 || dims[1] == f->dims[1]))
		return 0;
	if (f->rank == 0)
		snprintf(err, errlen, "state field %s has rank %d; a scalar expected", io->path, rank);
	else if (f->rank == 1)
		snprintf(err, errlen, "state field %s has rank %d, %llu rows; [%llu] expected%s",
			 io->path, rank, (unsigned long long)dims[0], (unsigned long long)f->dims[0],
			 f->flags & GF_FF_VARLEN ? " (or any length)" : "");
	else
		snprintf(err, errlen, "state field %s has rank %d, shape [%llu][%llu]; [%llu][%llu] "
			 "expected", io->path, rank, (unsigned long long)dims[0],
			 (unsigned long long)dims[1], (unsigned long long)f->dims[0],
			 (unsigned long long)f->dims[1]);
	return -EINVAL;
}

/* Read field k of st from the file, checking it exists with exactly the
 * field's type and shape (a GF_FF_VARLEN field takes the file's length). */
static int read_field(hid_t file, gf_state *st, size_t k, char *err, size_t errlen)
{
	gf_field *f = gf_state_at(st, k);
	field_io io;
	int r;

	if ((r = field_open(file, f, &io, err, errlen)) < 0 ||
	    (r = field_shape(st, k, &io, err, errlen)) < 0)
		goto close;
	f = gf_state_at(st, k);   /* resized: the same field, new data */
	if (f->rank > 0 && !stores_rows(&io, f->dims[0])) {
		snprintf(err, errlen, "state field %s does not store its %llu values (the file is damaged)",
			 io.path, (unsigned long long)gf_field_count(f));
		r = -EINVAL;
		goto close;
	}
	if (gf_field_count(f) > 0 &&
	    (f->rank == 0 ? H5Aread(io.o, snap_mem_type(f->type), f->data)
			  : H5Dread(io.o, snap_mem_type(f->type), H5S_ALL, H5S_ALL, H5P_DEFAULT, f->data)) < 0) {
		snprintf(err, errlen, "state field %s cannot be read (the file is damaged)", io.path);
		r = -EINVAL;
	}
close:
	field_close(&io);
	return r;
}

/* ------------------------------------------------------------ parent and run id */

/* Open the /granflow group of the regular HDF5 file at path (never a FIFO or
 * a device) and require its attribute attr: 0 with *ret_file and *ret_g
 * (close both), -ENODATA (nothing left open; the message is "<path> " and
 * missing, or "has no /granflow@<attr>"), -errno or -EINVAL. */
static int open_granflow(const char *path, const char *attr, const char *missing,
			 hid_t *ret_file, hid_t *ret_g, char *err, size_t errlen)
{
	struct stat st;
	hid_t file, g;
	int r;

	if (lstat(path, &st) < 0) {
		r = -errno;
		snprintf(err, errlen, "%s: %s", path, strerror(-r));
		return r;
	}
	if (!S_ISREG(st.st_mode)) {
		snprintf(err, errlen, "%s is not a regular file", path);
		return -EINVAL;
	}
	h5u_quiet();
	file = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
	if (file < 0) {
		snprintf(err, errlen, "HDF5 cannot open %s", path);
		return -EINVAL;
	}
	g = h5u_open_group(file, "granflow", err, errlen);
	if (g < 0) {
		H5Fclose(file);
		return -EINVAL;
	}
	if (H5Aexists(g, attr) <= 0) {
		if (missing)
			snprintf(err, errlen, "%s %s", path, missing);
		else
			snprintf(err, errlen, "%s has no /granflow@%s", path, attr);
		H5Gclose(g);
		H5Fclose(file);
		return -ENODATA;
	}
	*ret_file = file;
	*ret_g = g;
	return 0;
}

int gf_snapshot_read_parent(const char *path, gf_io_parent *ret, char *err, size_t errlen)
{
	hid_t file, g;
	int r;

	memset(ret, 0, sizeof *ret);
	if ((r = open_granflow(path, "parent_file", "is not a branch (no /granflow@parent_file)",
			       &file, &g, err, errlen)) < 0)
		return r;
	if ((r = h5u_read_attr_string(g, "parent_file", ret->file, sizeof ret->file, err,
				      errlen)) == 0 &&
	    (r = h5u_read_attr_string(g, "parent_run_id", ret->run_id, sizeof ret->run_id, err,
				      errlen)) == 0)
		r = h5u_read_attr_uint64(g, "parent_collisions", &ret->collisions, err, errlen);
	H5Gclose(g);
	H5Fclose(file);
	if (r < 0)
		memset(ret, 0, sizeof *ret);
	return r;
}

int gf_snapshot_read_run_id(const char *path, char *buf, size_t len, char *err, size_t errlen)
{
	hid_t file, g;
	int r;

	if ((r = open_granflow(path, "run_id", NULL, &file, &g, err, errlen)) < 0)
		return r;
	r = h5u_read_attr_string(g, "run_id", buf, len, err, errlen);
	H5Gclose(g);
	H5Fclose(file);
	return r;
}

/* Read /granflow@<attr> (cpu_seconds or cpu_seconds_spent) of path. */
static int read_cpu_attr(const char *path, const char *attr, double *ret, char *err, size_t errlen)
{
	hid_t file, g;
	int r;

	*ret = 0;
	if ((r = open_granflow(path, attr, NULL, &file, &g, err, errlen)) < 0)
		return r;
	if ((r = h5u_read_attr_double(g, attr, ret, err, errlen)) == 0 &&
	    !(*ret >= 0 && isfinite(*ret))) {
		r = -EINVAL;
		snprintf(err, errlen, "%s: /granflow@%s = %g is not a number of seconds", path, attr,
			 *ret);
	}
	if (r < 0)
		*ret = 0;
	H5Gclose(g);
	H5Fclose(file);
	return r;
}

int gf_snapshot_read_cpu_seconds(const char *path, double *ret, char *err, size_t errlen)
{
	return read_cpu_attr(path, "cpu_seconds", ret, err, errlen);
}

int gf_state_dir_cpu_spent(const char *state_dir, double *ret)
{
	char **names = NULL, err[512];
	size_t n = 0;
	char *dir = snap_path_join(state_dir, "snapshots");
	if (!dir)
		return -ENOMEM;
	int r = snap_list(dir, &names, &n);
	for (size_t i = 0; r == 0 && i < n; i++) {
		char *path = snap_path_join(dir, names[i]);
		double v;
		if (path && (read_cpu_attr(path, "cpu_seconds_spent", &v, err, sizeof err) == 0 ||
			     read_cpu_attr(path, "cpu_seconds", &v, err, sizeof err) == 0) && v > *ret)
			*ret = v;
		free(path);
	}
	snap_names_free(names, n);
	free(dir);
	return r;
}

/* ------------------------------------------------------------ load */

/* /granflow attributes and the scene text. */
static int read_granflow(hid_t file, uint64_t *ret_checksum, uint64_t *ret_digest, char **ret_scene,
			 size_t *ret_len, char *err, size_t errlen)
{
	hid_t g;
	int r;

	g = h5u_open_group(file, "granflow", err, errlen);
	if (g < 0)
		return (int)g;
	if ((r = h5u_read_attr_uint64(g, "checksum", ret_checksum, err, errlen)) == 0 &&
	    (r = h5u_read_attr_uint64(g, "digest", ret_digest, err, errlen)) == 0)
		r = h5u_read_dataset_string(g, "scene", SCENE_MAX, ret_scene, ret_len, err, errlen);
	H5Gclose(g);
	return r;
}

/* /parameters: format and program versions. */
static int read_versions(hid_t file, int *ret_format, char *err, size_t errlen)
{
	char version[64];
	int64_t format;
	hid_t g;
	int r;

	g = h5u_open_group(file, "parameters", err, errlen);
	if (g < 0)
		return (int)g;
	r = h5u_read_attr_int64(g, "format_version", &format, err, errlen);
	if (r == 0 && format == 1) {
		r = -EINVAL;
		snprintf(err, errlen, "format_version is 1, the raw byte dump of granflow before state "
			 "format 2; this granflow reads only versions %d to %d (named fields under "
			 "/granflow/state), so a version-1 snapshot cannot be resumed: start the run "
			 "afresh, or resume it with the granflow that wrote it", GF_STATE_VERSION_MIN,
			 GF_STATE_VERSION);
	} else if (r == 0 && (format < GF_STATE_VERSION_MIN || format > GF_STATE_VERSION)) {
		r = -EINVAL;
		snprintf(err, errlen, "format_version is %" PRId64 " but this granflow reads "
			 "versions %d to %d only", format, GF_STATE_VERSION_MIN, GF_STATE_VERSION);
	}
	if (r == 0)
		*ret_format = (int)format;
	if (r == 0)
		r = h5u_read_attr_string(g, "program_version", version, sizeof version, err,
					 errlen);
	H5Gclose(g);
	return r;
}

/* Open path read-only (-errno of open(2) for a missing or unreadable file,
 * -EINVAL when it is not HDF5). */
static hid_t open_snapshot(const char *path, char *err, size_t errlen)
{
	hid_t fapl, file;
	htri_t is_h5;
	int fd, r;

	fd = open(path, O_RDONLY | O_CLOEXEC);
	if (fd < 0) {
		r = -errno;
		snprintf(err, errlen, "cannot open it: %s", strerror(-r));
		return r;
	}
	close(fd);
	h5u_quiet();
	is_h5 = H5Fis_hdf5(path);
	if (is_h5 <= 0) {
		snprintf(err, errlen, "it is not an HDF5 file");
		return -EINVAL;
	}
	fapl = H5Pcreate(H5P_FILE_ACCESS);
	if (fapl < 0) {
		snprintf(err, errlen, "H5Pcreate(H5P_FILE_ACCESS) failed");
		return -EIO;
	}
#if H5_VERSION_GE(1, 10, 7)
	H5Pset_file_locking(fapl, 1, 1);
#endif
	file = H5Fopen(path, H5F_ACC_RDONLY, fapl);
	H5Pclose(fapl);
	if (file < 0) {
		snprintf(err, errlen, "HDF5 cannot open it (truncated or damaged)");
		return -EINVAL;
	}
	return file;
}

/* Read, check and build: versions, scene, every field, checksum, load, digest. */
static int load_run(hid_t file, const char *path, gf_scene *scene, gf_run **ret_run,
		    char *err, size_t errlen)
{
	uint64_t checksum, digest;
	char *text = NULL, *origin = NULL;
	size_t text_len = 0;
	gf_state *st = NULL;
	gf_run *run = NULL;
	int r, format = 0;

	if ((r = read_versions(file, &format, err, errlen)) < 0 ||
	    (r = read_granflow(file, &checksum, &digest, &text, &text_len, err, errlen)) < 0)
		goto done;
	if (asprintf(&origin, "%s:/granflow/scene", path) < 0) {
		origin = NULL;
		r = -ENOMEM;
		snprintf(err, errlen, "out of memory");
		goto done;
	}
	gf_scene_defaults(scene);
	r = gf_scene_load_string(text, text_len, origin, scene, err, errlen);
	if (r < 0)
		goto done;
	r = gf_state_open_format(scene, format, &st, err, errlen);
	if (r < 0)
		goto done;
	for (size_t k = 0; k < gf_state_count(st); k++)
		if ((r = read_field(file, st, k, err, errlen)) < 0)
			goto done;
	if (snapshot_checksum(st, text, text_len) != checksum) {
		r = -EINVAL;
		snprintf(err, errlen, "the checksum over the state fields and /granflow/scene "
			 "does not match (the file is damaged)");
		goto done;
	}
	r = gf_state_load(st, &run, err, errlen);
	if (r < 0)
		goto done;
	if (gf_state_digest(st) != digest) {   /* as the file's format computes it */
		r = -EINVAL;
		snprintf(err, errlen, "the loaded state does not reproduce the digest "
			 "recorded in /granflow");
		run = gf_run_free(run);
		goto done;
	}
	*ret_run = run;
done:
	gf_state_free(st);
	free(text);
	free(origin);
	return r;
}

int gf_snapshot_load(const char *path, gf_scene *ret_scene, gf_run **ret_run,
		     char *err, size_t errlen)
{
	char inner[512] = "";
	gf_run *run = NULL;
	gf_scene scene;
	hid_t file;
	int r;

	if (!path || !*path || !ret_scene || !ret_run) {
		snprintf(err, errlen, "Cannot load a snapshot: no path given.");
		return -EINVAL;
	}
	file = open_snapshot(path, inner, sizeof inner);
	if (file < 0) {
		r = (int)file;
		if (r == -EIO)
			r = -EINVAL;
		goto fail;
	}
	r = load_run(file, path, &scene, &run, inner, sizeof inner);
	H5Fclose(file);
	/* whatever HDF5 fails to read in a regular file is damage */
	if (r < 0 && r != -ENOMEM)
		r = -EINVAL;
	if (r == 0) {
		*ret_scene = scene;
		*ret_run = run;
	}
fail:
	if (r < 0) {
		size_t n = strlen(inner);

		/* one sentence: drop a full stop the inner message brought */
		if (n && inner[n - 1] == '.')
			inner[n - 1] = '\0';
		snprintf(err, errlen, "snapshot %s: %s.", path, inner);
	}
	return r;
}

/* Append a formatted line to log (bounded, NUL-terminated). */
static void log_append(char *log, size_t loglen, const char *line)
{
	size_t used;

	if (!log || !loglen)
		return;
	used = strnlen(log, loglen);
	if (used >= loglen - 1)
		return;
	snprintf(log + used, loglen - used, "%s", line);
}

int gf_snapshot_load_latest(const char *state_dir, gf_scene *ret_scene, gf_run **ret_run,
			    char *ret_path, size_t pathlen, char *log, size_t loglen,
			    char *err, size_t errlen)
{
	char **names = NULL, *dir = NULL, *path = NULL, *line = NULL, inner[1024];
	size_t n = 0, i;
	int r;

	if (log && loglen)
		log[0] = '\0';
	if (!state_dir || !*state_dir || !ret_scene || !ret_run) {
		snprintf(err, errlen, "Cannot resume from the latest snapshot: no state directory given.");
		return -EINVAL;
	}
	dir = snap_path_join(state_dir, "snapshots");
	if (!dir) {
		snprintf(err, errlen, "Cannot resume from the latest snapshot: out of memory.");
		return -ENOMEM;
	}
	r = snap_list(dir, &names, &n);
	if (r == -ENOENT || (r == 0 && n == 0)) {
		r = -ENOENT;
		snprintf(err, errlen, "Cannot resume from the latest snapshot: there is no "
			 "snapshot (snap-*.h5) in %s.", dir);
		goto free_names;
	}
	if (r < 0) {
		snprintf(err, errlen, "Cannot resume from the latest snapshot: cannot list %s: %s.",
			 dir, strerror(-r));
		goto free_names;
	}
	for (i = n; i-- > 0;) {
		path = snap_path_join(dir, names[i]);
		if (!path) {
			r = -ENOMEM;
			snprintf(err, errlen, "Cannot resume from the latest snapshot: out of memory.");
			goto free_names;
		}
		if (ret_path && strlen(path) >= pathlen) {
			r = -ENAMETOOLONG;
			snprintf(err, errlen, "Cannot resume from %s: the path needs %zu bytes, "
				 "%zu given.", path, strlen(path) + 1, pathlen);
			goto free_names;
		}
		r = gf_snapshot_load(path, ret_scene, ret_run, inner, sizeof inner);
		if (r == 0) {
			if (ret_path)
				snprintf(ret_path, pathlen, "%s", path);
			goto free_names;
		}
		if (r == -ENOMEM) {
			snprintf(err, errlen, "%s", inner);
			goto free_names;
		}
		if (asprintf(&line, "skipping damaged %s\n", inner) >= 0) {
			log_append(log, loglen, line);
			free(line);
			line = NULL;
		}
		free(path);
		path = NULL;
	}
	r = -EINVAL;
	snprintf(err, errlen, "Cannot resume from the latest snapshot: all %zu snapshots in %s "
		 "are damaged, the newest being %s/%s.", n, dir, dir, names[n - 1]);
free_names:
	free(path);
	snap_names_free(names, n);
	free(dir);
	return r;
}
