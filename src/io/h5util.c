/* h5util.c - checked HDF5 attribute/dataset writers and the tmp -> fsync -> rename file write. */
#include "h5util.h"

#include <errno.h>
#include <fcntl.h>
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

int h5u_write_file(const char *path, h5u_fill_fn fill, void *ctx, char *err, size_t errlen)
{
	char inner[512] = "";
	char *tmp = NULL, *dir = NULL;
	hid_t fapl = -1, file = -1;
	ssize_t open_objs;
	size_t len;
	int fd, r = 0;

	h5u_quiet();
	if (!path || !*path || !fill) {
		if (err && errlen)
			snprintf(err, errlen, "Cannot write an HDF5 file: no path given.");
		return -EINVAL;
	}
	len = strlen(path) + 32;
	tmp = malloc(len);
	dir = dir_of(path);
	if (!tmp || !dir) {
		r = -ENOMEM;
		snprintf(inner, sizeof inner, "out of memory");
		goto free_names;
	}
	snprintf(tmp, len, "%s.tmp-%ld", path, (long)getpid());

	/* Create the temporary file ourselves so a missing directory or a
	 * permission problem comes back as its errno. */
	fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
	if (fd < 0) {
		r = -errno;
		snprintf(inner, sizeof inner, "open of temporary file %s failed: %s",
			 tmp, strerror(-r));
		goto free_names;
	}
	close(fd);

	fapl = H5Pcreate(H5P_FILE_ACCESS);
	if (fapl < 0) {
		r = -EIO;
		snprintf(inner, sizeof inner, "H5Pcreate(H5P_FILE_ACCESS) failed");
		goto remove_tmp;
	}
	/* Strong close: H5Fclose really closes the file, so the fsync below
	 * covers everything.  File format of HDF5 1.8 as H5MD recommends. */
	if (H5Pset_fclose_degree(fapl, H5F_CLOSE_STRONG) < 0 ||
	    H5Pset_libver_bounds(fapl, H5F_LIBVER_V18, H5F_LIBVER_V18) < 0) {
		r = -EIO;
		snprintf(inner, sizeof inner, "H5Pset_fclose_degree/H5Pset_libver_bounds failed");
		goto close_fapl;
	}
#if H5_VERSION_GE(1, 10, 7)
	/* Lock where the file system can, carry on where it cannot. */
	if (H5Pset_file_locking(fapl, 1, 1) < 0) {
		r = -EIO;
		snprintf(inner, sizeof inner, "H5Pset_file_locking failed");
		goto close_fapl;
	}
#endif
	file = H5Fcreate(tmp, H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
	if (file < 0) {
		r = -EIO;
		snprintf(inner, sizeof inner, "H5Fcreate of temporary file %s failed", tmp);
		goto close_fapl;
	}
	r = fill(file, ctx, inner, sizeof inner);
	if (r < 0)
		goto close_file;
	open_objs = H5Fget_obj_count(file, H5F_OBJ_ALL | H5F_OBJ_LOCAL);
	if (open_objs != 1) {
		r = -EIO;
		snprintf(inner, sizeof inner,
			 "H5Fget_obj_count found %zd HDF5 objects still open before H5Fclose",
			 open_objs - 1);
		goto close_file;
	}
	if (H5Fflush(file, H5F_SCOPE_GLOBAL) < 0) {
		r = -EIO;
		snprintf(inner, sizeof inner, "H5Fflush of %s failed", tmp);
		goto close_file;
	}
	if (H5Fclose(file) < 0) {
		file = -1;
		r = -EIO;
		snprintf(inner, sizeof inner, "H5Fclose of %s failed", tmp);
		goto close_fapl;
	}
	file = -1;
	H5Pclose(fapl);
	fapl = -1;

	r = fsync_path(tmp, O_RDONLY);
	if (r < 0) {
		snprintf(inner, sizeof inner, "fsync of %s failed: %s", tmp, strerror(-r));
		goto remove_tmp;
	}
	if (rename(tmp, path) < 0) {
		r = -errno;
		snprintf(inner, sizeof inner, "rename of %s failed: %s", tmp, strerror(-r));
		goto remove_tmp;
	}
	/* From here the new file is in place; a failed directory fsync only
	 * means its name may not yet be durable. */
	r = fsync_path(dir, O_RDONLY | O_DIRECTORY);
	if (r < 0)
		snprintf(inner, sizeof inner, "fsync of directory %s failed: %s", dir,
			 strerror(-r));
	goto free_names;

close_file:
	H5Fclose(file);
close_fapl:
	if (fapl >= 0)
		H5Pclose(fapl);
remove_tmp:
	unlink(tmp);
free_names:
	if (r < 0 && err && errlen)
		snprintf(err, errlen, "Cannot write %s: %s.", path, inner);
	free(tmp);
	free(dir);
	return r;
}
