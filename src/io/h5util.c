/* h5util.c - checked HDF5 attribute/dataset writers and the tmp -> fsync ->
 * rename file write (the readers are in h5util_read.c). */
#include "h5util.h"

#include <errno.h>
#include <fcntl.h>
#include <pwd.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

void h5u_quiet(void)
{
	H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
}

int h5u_fail(char *err, size_t errlen, const char *call, const char *what,
	     hid_t loc, const char *name)
{
	char where[256] = "?";

	if (loc >= 0 && H5Iget_name(loc, where, sizeof where) < 0)
		snprintf(where, sizeof where, "?");
	if (err && errlen)
		snprintf(err, errlen, "%s failed for %s '%s' of %s", call, what,
			 name ? name : "", where);
	return -EIO;
}

hid_t h5u_group(hid_t loc, const char *name, char *err, size_t errlen)
{
	hid_t g = H5Gcreate2(loc, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);

	if (g < 0)
		return h5u_fail(err, errlen, "H5Gcreate2", "group", loc, name);
	return g;
}

/* Write one attribute of the given type and dataspace. */
static int attr_write(hid_t loc, const char *name, hid_t file_type, hid_t mem_type,
		      hid_t space, const void *buf, char *err, size_t errlen)
{
	hid_t a;
	int r = 0;

	a = H5Acreate2(loc, name, file_type, space, H5P_DEFAULT, H5P_DEFAULT);
	if (a < 0)
		return h5u_fail(err, errlen, "H5Acreate2", "attribute", loc, name);
	if (H5Awrite(a, mem_type, buf) < 0)
		r = h5u_fail(err, errlen, "H5Awrite", "attribute", loc, name);
	if (H5Aclose(a) < 0 && r == 0)
		r = h5u_fail(err, errlen, "H5Aclose", "attribute", loc, name);
	return r;
}

static int attr_scalar(hid_t loc, const char *name, hid_t file_type, hid_t mem_type,
		       const void *buf, char *err, size_t errlen)
{
	hid_t s;
	int r;

	s = H5Screate(H5S_SCALAR);
	if (s < 0)
		return h5u_fail(err, errlen, "H5Screate", "attribute", loc, name);
	r = attr_write(loc, name, file_type, mem_type, s, buf, err, errlen);
	H5Sclose(s);
	return r;
}

int h5u_attr_double(hid_t loc, const char *name, double v, char *err, size_t errlen)
{
	return attr_scalar(loc, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &v, err, errlen);
}

int h5u_attr_int(hid_t loc, const char *name, int v, char *err, size_t errlen)
{
	return attr_scalar(loc, name, H5T_STD_I32LE, H5T_NATIVE_INT, &v, err, errlen);
}

int h5u_attr_int64(hid_t loc, const char *name, int64_t v, char *err, size_t errlen)
{
	return attr_scalar(loc, name, H5T_STD_I64LE, H5T_NATIVE_INT64, &v, err, errlen);
}

int h5u_attr_uint64(hid_t loc, const char *name, uint64_t v, char *err, size_t errlen)
{
	return attr_scalar(loc, name, H5T_STD_U64LE, H5T_NATIVE_UINT64, &v, err, errlen);
}

/* A fixed-length NUL-terminated UTF-8 string type holding s; caller closes. */
static hid_t string_type(const char *s)
{
	hid_t t = H5Tcopy(H5T_C_S1);

	if (t < 0)
		return t;
	if (H5Tset_size(t, strlen(s) + 1) < 0 || H5Tset_strpad(t, H5T_STR_NULLTERM) < 0 ||
	    H5Tset_cset(t, H5T_CSET_UTF8) < 0) {
		H5Tclose(t);
		return -1;
	}
	return t;
}

int h5u_attr_string(hid_t loc, const char *name, const char *s, char *err, size_t errlen)
{
	hid_t t;
	int r;

	if (!s)
		s = "";
	t = string_type(s);
	if (t < 0)
		return h5u_fail(err, errlen, "H5Tcopy/H5Tset_size", "attribute", loc, name);
	r = attr_scalar(loc, name, t, t, s, err, errlen);
	H5Tclose(t);
	return r;
}

int h5u_attr_int_array(hid_t loc, const char *name, const int *v, size_t n,
		       char *err, size_t errlen)
{
	hsize_t dim = n;
	hid_t s;
	int r;

	s = H5Screate_simple(1, &dim, NULL);
	if (s < 0)
		return h5u_fail(err, errlen, "H5Screate_simple", "attribute", loc, name);
	r = attr_write(loc, name, H5T_STD_I32LE, H5T_NATIVE_INT, s, v, err, errlen);
	H5Sclose(s);
	return r;
}

int h5u_attr_string_array(hid_t loc, const char *name, const char *const *s, size_t n,
			  char *err, size_t errlen)
{
	hsize_t dim = n;
	size_t i, w = 1;
	char *buf;
	hid_t t, sp;
	int r;

	for (i = 0; i < n; i++)
		if (strlen(s[i]) + 1 > w)
			w = strlen(s[i]) + 1;
	buf = calloc(n ? n : 1, w);
	if (!buf) {
		if (err && errlen)
			snprintf(err, errlen, "out of memory for attribute '%s'", name);
		return -ENOMEM;
	}
	for (i = 0; i < n; i++)
		memcpy(buf + i * w, s[i], strlen(s[i]));
	t = H5Tcopy(H5T_C_S1);
	if (t < 0 || H5Tset_size(t, w) < 0 || H5Tset_strpad(t, H5T_STR_NULLTERM) < 0 ||
	    H5Tset_cset(t, H5T_CSET_UTF8) < 0) {
		r = h5u_fail(err, errlen, "H5Tcopy/H5Tset_size", "attribute", loc, name);
		goto close_type;
	}
	sp = H5Screate_simple(1, &dim, NULL);
	if (sp < 0) {
		r = h5u_fail(err, errlen, "H5Screate_simple", "attribute", loc, name);
		goto close_type;
	}
	r = attr_write(loc, name, t, t, sp, buf, err, errlen);
	H5Sclose(sp);
close_type:
	if (t >= 0)
		H5Tclose(t);
	free(buf);
	return r;
}

/* Login name of the effective user for /h5md/author, else "unknown". */
static void author_name(char *buf, size_t len)
{
	struct passwd pw, *res = NULL;
	char pwbuf[1024];
	const char *user = getenv("USER");

	if (getpwuid_r(geteuid(), &pw, pwbuf, sizeof pwbuf, &res) == 0 && res && res->pw_name &&
	    *res->pw_name)
		user = res->pw_name;
	snprintf(buf, len, "%s", user && *user ? user : "unknown");
}

int h5u_write_h5md(hid_t file, const char *program, const char *version,
		   char *err, size_t errlen)
{
	static const int h5md_version[2] = {1, 1};
	char author[256];
	hid_t h5md, sub;
	int r;

	h5md = h5u_group(file, "h5md", err, errlen);
	if (h5md < 0)
		return (int)h5md;
	r = h5u_attr_int_array(h5md, "version", h5md_version, 2, err, errlen);
	if (r < 0)
		goto close_h5md;

	sub = h5u_group(h5md, "creator", err, errlen);
	if (sub < 0) {
		r = (int)sub;
		goto close_h5md;
	}
	r = h5u_attr_string(sub, "name", program ? program : "granflow", err, errlen);
	if (r == 0)
		r = h5u_attr_string(sub, "version", version ? version : GF_VERSION_STRING,
				    err, errlen);
	H5Gclose(sub);
	if (r < 0)
		goto close_h5md;

	sub = h5u_group(h5md, "author", err, errlen);
	if (sub < 0) {
		r = (int)sub;
		goto close_h5md;
	}
	author_name(author, sizeof author);
	r = h5u_attr_string(sub, "name", author, err, errlen);
	H5Gclose(sub);
close_h5md:
	H5Gclose(h5md);
	return r;
}

hid_t h5u_write_parameters(hid_t file, const gf_results_meta *m, char *err, size_t errlen)
{
	hid_t g;
	int r;

	g = h5u_group(file, "parameters", err, errlen);
	if (g < 0)
		return g;
	if ((r = h5u_attr_double(g, "time", m->time, err, errlen)) < 0 ||
	    (r = h5u_attr_uint64(g, "collisions", m->collisions, err, errlen)) < 0 ||
	    (r = h5u_attr_double(g, "sigma", m->sigma, err, errlen)) < 0 ||
	    (r = h5u_attr_double(g, "box_length", m->box_length, err, errlen)) < 0 ||
	    (r = h5u_attr_double(g, "shear_rate", m->shear_rate, err, errlen)) < 0 ||
	    (r = h5u_attr_double(g, "restitution", m->restitution, err, errlen)) < 0 ||
	    (r = h5u_attr_double(g, "area_fraction", m->area_fraction, err, errlen)) < 0 ||
	    (r = h5u_attr_double(g, "le_offset", m->le_offset, err, errlen)) < 0) {
		H5Gclose(g);
		return r;
	}
	return g;
}

int h5u_dataset(hid_t loc, const char *name, hid_t file_type, hid_t mem_type,
		int rank, const hsize_t *dims, const void *buf, char *err, size_t errlen)
{
	hid_t s, d;
	hssize_t count;
	int r = 0;

	s = rank == 0 ? H5Screate(H5S_SCALAR) : H5Screate_simple(rank, dims, NULL);
	if (s < 0)
		return h5u_fail(err, errlen, "H5Screate_simple", "dataset", loc, name);
	d = H5Dcreate2(loc, name, file_type, s, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
	if (d < 0) {
		r = h5u_fail(err, errlen, "H5Dcreate2", "dataset", loc, name);
		goto close_space;
	}
	count = H5Sget_simple_extent_npoints(s);
	if (count < 0) {
		r = h5u_fail(err, errlen, "H5Sget_simple_extent_npoints", "dataset", loc, name);
		goto close_dataset;
	}
	if (count > 0) {
		if (!buf) {
			r = -EINVAL;
			if (err && errlen)
				snprintf(err, errlen, "no data given for dataset '%s'", name);
			goto close_dataset;
		}
		if (H5Dwrite(d, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf) < 0) {
			r = h5u_fail(err, errlen, "H5Dwrite", "dataset", loc, name);
			goto close_dataset;
		}
	}
close_dataset:
	if (H5Dclose(d) < 0 && r == 0)
		r = h5u_fail(err, errlen, "H5Dclose", "dataset", loc, name);
close_space:
	H5Sclose(s);
	return r;
}

int h5u_dataset_double(hid_t loc, const char *name, const double *v, size_t n,
		       char *err, size_t errlen)
{
	hsize_t dim = n;

	return h5u_dataset(loc, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 1, &dim, v,
			   err, errlen);
}

int h5u_dataset_uint64_as_int64(hid_t loc, const char *name, const uint64_t *v, size_t n,
				char *err, size_t errlen)
{
	hsize_t dim = n;

	return h5u_dataset(loc, name, H5T_STD_I64LE, H5T_NATIVE_UINT64, 1, &dim, v,
			   err, errlen);
}

int h5u_dataset_string(hid_t loc, const char *name, const char *s, char *err, size_t errlen)
{
	hid_t t;
	int r;

	if (!s)
		s = "";
	t = string_type(s);
	if (t < 0)
		return h5u_fail(err, errlen, "H5Tcopy/H5Tset_size", "dataset", loc, name);
	r = h5u_dataset(loc, name, t, t, 0, NULL, s, err, errlen);
	H5Tclose(t);
	return r;
}

/* Directory part of path ("." if none) in a fresh buffer; NULL on ENOMEM. */
static char *dir_of(const char *path)
{
	const char *slash = strrchr(path, '/');
	char *d;

	if (!slash)
		return strdup(".");
	if (slash == path)
		return strdup("/");
	d = strndup(path, (size_t)(slash - path));
	return d;
}

/* open(2) + fsync(2) + close(2) of an existing file or directory. */
static int fsync_path(const char *p, int flags)
{
	int fd, r = 0;

	fd = open(p, flags | O_CLOEXEC);
	if (fd < 0)
		return -errno;
	if (fsync(fd) < 0)
		r = -errno;
	if (close(fd) < 0 && r == 0)
		r = -errno;
	return r;
}

/* The file access list of every file written: strong close (H5Fclose
 * really closes the file, so the fsync after it covers everything), the
 * file format of HDF5 1.8 as H5MD recommends, and locking where the file
 * system can.  The list, or -1 with one clause in inner. */
static hid_t write_access(char *inner, size_t len)
{
	hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
	if (fapl < 0) {
		snprintf(inner, len, "H5Pcreate(H5P_FILE_ACCESS) failed");
		return -1;
	}
	if (H5Pset_fclose_degree(fapl, H5F_CLOSE_STRONG) < 0 ||
	    H5Pset_libver_bounds(fapl, H5F_LIBVER_V18, H5F_LIBVER_V18) < 0) {
		snprintf(inner, len, "H5Pset_fclose_degree/H5Pset_libver_bounds failed");
		H5Pclose(fapl);
		return -1;
	}
#if H5_VERSION_GE(1, 10, 7)
	/* Lock where the file system can, carry on where it cannot. */
	if (H5Pset_file_locking(fapl, 1, 1) < 0) {
		snprintf(inner, len, "H5Pset_file_locking failed");
		H5Pclose(fapl);
		return -1;
	}
#endif
	return fapl;
}

/* Let fill write the open file, check that it left nothing open, flush and
 * close it (closed in every case). */
static int fill_and_close(hid_t file, const char *tmp, h5u_fill_fn fill, void *ctx, char *inner,
			  size_t len)
{
	int r = fill(file, ctx, inner, len);
	if (r == 0) {
		ssize_t open_objs = H5Fget_obj_count(file, H5F_OBJ_ALL | H5F_OBJ_LOCAL);
		if (open_objs != 1) {
			r = -EIO;
			snprintf(inner, len,
				 "H5Fget_obj_count found %zd HDF5 objects still open before H5Fclose",
				 open_objs - 1);
		} else if (H5Fflush(file, H5F_SCOPE_GLOBAL) < 0) {
			r = -EIO;
			snprintf(inner, len, "H5Fflush of %s failed", tmp);
		}
	}
	if (r < 0) {
		H5Fclose(file);
		return r;
	}
	if (H5Fclose(file) < 0) {
		snprintf(inner, len, "H5Fclose of %s failed", tmp);
		return -EIO;
	}
	return 0;
}

/* The temporary file tmp, created by open(2) first so that a missing
 * directory or a permission problem comes back as its errno, then written
 * by fill through HDF5 and closed; removed again on failure. */
static int write_tmp(const char *tmp, h5u_fill_fn fill, void *ctx, char *inner, size_t len)
{
	int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
	if (fd < 0) {
		int r = -errno;
		snprintf(inner, len, "open of temporary file %s failed: %s", tmp, strerror(-r));
		return r;
	}
	close(fd);
	hid_t fapl = write_access(inner, len);
	if (fapl < 0) {
		unlink(tmp);
		return -EIO;
	}
	hid_t file = H5Fcreate(tmp, H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
	int r;
	if (file < 0) {
		r = -EIO;
		snprintf(inner, len, "H5Fcreate of temporary file %s failed", tmp);
	} else {
		r = fill_and_close(file, tmp, fill, ctx, inner, len);
	}
	H5Pclose(fapl);
	if (r < 0)
		unlink(tmp);
	return r;
}

/* fsync tmp, rename it onto path, fsync dir.  tmp is removed if it is not
 * renamed; from the rename on the new file is in place, and a failed
 * directory fsync only means its name may not yet be durable. */
static int publish(const char *tmp, const char *path, const char *dir, char *inner, size_t len)
{
	int r = fsync_path(tmp, O_RDONLY);
	if (r < 0) {
		snprintf(inner, len, "fsync of %s failed: %s", tmp, strerror(-r));
		unlink(tmp);
		return r;
	}
	if (rename(tmp, path) < 0) {
		r = -errno;
		snprintf(inner, len, "rename of %s failed: %s", tmp, strerror(-r));
		unlink(tmp);
		return r;
	}
	r = fsync_path(dir, O_RDONLY | O_DIRECTORY);
	if (r < 0)
		snprintf(inner, len, "fsync of directory %s failed: %s", dir, strerror(-r));
	return r;
}

int h5u_write_file(const char *path, h5u_fill_fn fill, void *ctx, char *err, size_t errlen)
{
	char inner[512] = "";
	int r;

	h5u_quiet();
	if (!path || !*path || !fill) {
		if (err && errlen)
			snprintf(err, errlen, "Cannot write an HDF5 file: no path given.");
		return -EINVAL;
	}
	size_t len = strlen(path) + 32;
	char *tmp = malloc(len), *dir = dir_of(path);
	if (!tmp || !dir) {
		r = -ENOMEM;
		snprintf(inner, sizeof inner, "out of memory");
	} else {
		snprintf(tmp, len, "%s.tmp-%ld", path, (long)getpid());
		r = write_tmp(tmp, fill, ctx, inner, sizeof inner);
		if (r == 0)
			r = publish(tmp, path, dir, inner, sizeof inner);
	}
	if (r < 0 && err && errlen)
		snprintf(err, errlen, "Cannot write %s: %s.", path, inner);
	free(tmp);
	free(dir);
	return r;
}

int h5u_dataset_unit(hid_t loc, const char *name, const char *unit, char *err, size_t errlen)
{
	hid_t d = H5Dopen2(loc, name, H5P_DEFAULT);
	int r;

	if (d < 0)
		return h5u_fail(err, errlen, "H5Dopen2", "dataset", loc, name);
	r = h5u_attr_string(d, "unit", unit, err, errlen);
	H5Dclose(d);
	return r;
}
