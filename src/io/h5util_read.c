/* h5util_read.c - checked HDF5 readers: groups, scalar attributes and
 * datasets of the expected class, size and shape, each failure a sentence
 * naming the object and its file (the writers and the file write are in
 * h5util.c). */
#include "h5util.h"

#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* "WHAT 'NAME' of PATH <problem>" in err; returns rc. */
static int bad(char *err, size_t errlen, int rc, hid_t loc, const char *what,
	       const char *name, const char *fmt, ...)
{
	char where[256] = "?", problem[160];
	va_list ap;

	if (!err || !errlen)
		return rc;
	if (loc >= 0 && H5Iget_name(loc, where, sizeof where) < 0)
		snprintf(where, sizeof where, "?");
	va_start(ap, fmt);
	vsnprintf(problem, sizeof problem, fmt, ap);
	va_end(ap);
	snprintf(err, errlen, "%s '%s' of %s %s", what, name, where, problem);
	return rc;
}

hid_t h5u_open_group(hid_t loc, const char *name, char *err, size_t errlen)
{
	hid_t g;

	if (H5Lexists(loc, name, H5P_DEFAULT) <= 0)
		return bad(err, errlen, -EINVAL, loc, "group", name, "is missing");
	g = H5Gopen2(loc, name, H5P_DEFAULT);
	if (g < 0)
		return bad(err, errlen, -EINVAL, loc, "group", name,
			   "is not a group or cannot be opened");
	return g;
}

/* Open attribute name of loc, check it holds one value of class cls and
 * return it with its file type (caller closes both). */
static int attr_open_scalar(hid_t loc, const char *name, H5T_class_t cls, hid_t *ret_attr,
			    hid_t *ret_type, char *err, size_t errlen)
{
	hid_t a, t = -1, s = -1;
	int r = 0;

	if (H5Aexists(loc, name) <= 0)
		return bad(err, errlen, -EINVAL, loc, "attribute", name, "is missing");
	a = H5Aopen(loc, name, H5P_DEFAULT);
	if (a < 0)
		return bad(err, errlen, -EINVAL, loc, "attribute", name, "cannot be opened");
	t = H5Aget_type(a);
	s = H5Aget_space(a);
	if (t < 0 || s < 0) {
		r = bad(err, errlen, -EINVAL, loc, "attribute", name, "cannot be inspected");
		goto fail;
	}
	if (H5Tget_class(t) != cls) {
		r = bad(err, errlen, -EINVAL, loc, "attribute", name, "has the wrong type");
		goto fail;
	}
	if (H5Sget_simple_extent_npoints(s) != 1) {
		r = bad(err, errlen, -EINVAL, loc, "attribute", name,
			"has the wrong shape (one value expected)");
		goto fail;
	}
	H5Sclose(s);
	*ret_attr = a;
	*ret_type = t;
	return 0;
fail:
	if (s >= 0)
		H5Sclose(s);
	if (t >= 0)
		H5Tclose(t);
	H5Aclose(a);
	return r;
}

/* Read a checked scalar attribute as mem_type into buf. */
static int attr_read_scalar(hid_t loc, const char *name, H5T_class_t cls, size_t max_size,
			    int need_unsigned, hid_t mem_type, void *buf, char *err,
			    size_t errlen)
{
	hid_t a, t;
	int r = 0;

	r = attr_open_scalar(loc, name, cls, &a, &t, err, errlen);
	if (r < 0)
		return r;
	if (H5Tget_size(t) > max_size ||
	    (need_unsigned && (H5Tget_size(t) != 8 || H5Tget_sign(t) != H5T_SGN_NONE))) {
		r = bad(err, errlen, -EINVAL, loc, "attribute", name, "has the wrong type");
		goto close;
	}
	if (H5Aread(a, mem_type, buf) < 0)
		r = bad(err, errlen, -EIO, loc, "attribute", name, "cannot be read");
close:
	H5Tclose(t);
	H5Aclose(a);
	return r;
}

int h5u_read_attr_int64(hid_t loc, const char *name, int64_t *ret, char *err, size_t errlen)
{
	int64_t v;
	int r = attr_read_scalar(loc, name, H5T_INTEGER, 8, 0, H5T_NATIVE_INT64, &v, err, errlen);

	if (r == 0)
		*ret = v;
	return r;
}

int h5u_read_attr_uint64(hid_t loc, const char *name, uint64_t *ret, char *err, size_t errlen)
{
	uint64_t v;
	int r = attr_read_scalar(loc, name, H5T_INTEGER, 8, 1, H5T_NATIVE_UINT64, &v, err,
				 errlen);

	if (r == 0)
		*ret = v;
	return r;
}

int h5u_read_attr_double(hid_t loc, const char *name, double *ret, char *err, size_t errlen)
{
	double v;
	int r = attr_read_scalar(loc, name, H5T_FLOAT, 16, 0, H5T_NATIVE_DOUBLE, &v, err, errlen);

	if (r == 0)
		*ret = v;
	return r;
}

int h5u_read_attr_string(hid_t loc, const char *name, char *buf, size_t len,
			 char *err, size_t errlen)
{
	hid_t a, t;
	size_t size;
	char *tmp;
	int r;

	r = attr_open_scalar(loc, name, H5T_STRING, &a, &t, err, errlen);
	if (r < 0)
		return r;
	size = H5Tget_size(t);
	if (H5Tis_variable_str(t) != 0 || size == 0 || size >= len) {
		r = bad(err, errlen, -EINVAL, loc, "attribute", name,
			"has the wrong type (a fixed-length string under %zu bytes expected)", len);
		goto close;
	}
	tmp = calloc(1, size + 1);
	if (!tmp) {
		r = bad(err, errlen, -ENOMEM, loc, "attribute", name, "does not fit in memory");
		goto close;
	}
	if (H5Aread(a, t, tmp) < 0)
		r = bad(err, errlen, -EIO, loc, "attribute", name, "cannot be read");
	else
		memcpy(buf, tmp, size + 1);
	free(tmp);
close:
	H5Tclose(t);
	H5Aclose(a);
	return r;
}

/* Open dataset name of loc with its type and space (caller closes all). */
static int dataset_open(hid_t loc, const char *name, hid_t *ret_d, hid_t *ret_t, hid_t *ret_s,
			char *err, size_t errlen)
{
	hid_t d = -1, t = -1, s = -1;

	if (H5Lexists(loc, name, H5P_DEFAULT) <= 0)
		return bad(err, errlen, -EINVAL, loc, "dataset", name, "is missing");
	d = H5Dopen2(loc, name, H5P_DEFAULT);
	if (d < 0)
		return bad(err, errlen, -EINVAL, loc, "dataset", name,
			   "is not a dataset or cannot be opened");
	t = H5Dget_type(d);
	s = H5Dget_space(d);
	if (t < 0 || s < 0) {
		if (t >= 0)
			H5Tclose(t);
		if (s >= 0)
			H5Sclose(s);
		H5Dclose(d);
		return bad(err, errlen, -EINVAL, loc, "dataset", name, "cannot be inspected");
	}
	*ret_d = d;
	*ret_t = t;
	*ret_s = s;
	return 0;
}

static void dataset_close(hid_t d, hid_t t, hid_t s)
{
	H5Sclose(s);
	H5Tclose(t);
	H5Dclose(d);
}

int h5u_read_dataset_string(hid_t loc, const char *name, size_t max, char **ret,
			    size_t *ret_len, char *err, size_t errlen)
{
	hid_t d = -1, t = -1, s = -1;
	size_t size;
	char *buf = NULL;
	int r;

	r = dataset_open(loc, name, &d, &t, &s, err, errlen);
	if (r < 0)
		return r;
	if (H5Tget_class(t) != H5T_STRING || H5Tis_variable_str(t) != 0) {
		r = bad(err, errlen, -EINVAL, loc, "dataset", name,
			"has the wrong type (a fixed-length string expected)");
		goto close;
	}
	if (H5Sget_simple_extent_npoints(s) != 1) {
		r = bad(err, errlen, -EINVAL, loc, "dataset", name,
			"has the wrong shape (one string expected)");
		goto close;
	}
	size = H5Tget_size(t);
	if (size == 0 || size > max + 1) {
		r = bad(err, errlen, -EINVAL, loc, "dataset", name,
			"is too long (%zu bytes, at most %zu allowed)", size, max);
		goto close;
	}
	buf = malloc(size + 1);
	if (!buf) {
		r = bad(err, errlen, -ENOMEM, loc, "dataset", name, "does not fit in memory");
		goto close;
	}
	if (H5Dread(d, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf) < 0) {
		r = bad(err, errlen, -EIO, loc, "dataset", name, "cannot be read");
		free(buf);
		goto close;
	}
	buf[size] = '\0';
	*ret = buf;
	*ret_len = strlen(buf);
close:
	dataset_close(d, t, s);
	return r;
}

int h5u_read_dataset_bytes(hid_t loc, const char *name, size_t len, void **ret,
			   char *err, size_t errlen)
{
	hsize_t dim = 0;
	hid_t d = -1, t = -1, s = -1;
	void *buf;
	int r;

	r = dataset_open(loc, name, &d, &t, &s, err, errlen);
	if (r < 0)
		return r;
	if (H5Tget_class(t) != H5T_INTEGER || H5Tget_size(t) != 1 ||
	    H5Tget_sign(t) != H5T_SGN_NONE) {
		r = bad(err, errlen, -EINVAL, loc, "dataset", name,
			"has the wrong type (unsigned bytes expected)");
		goto close;
	}
	if (H5Sget_simple_extent_ndims(s) != 1 || H5Sget_simple_extent_dims(s, &dim, NULL) != 1 ||
	    dim != (hsize_t)len) {
		r = bad(err, errlen, -EINVAL, loc, "dataset", name,
			"has the wrong shape (%llu bytes, %zu expected)", (unsigned long long)dim,
			len);
		goto close;
	}
	buf = malloc(len ? len : 1);
	if (!buf) {
		r = bad(err, errlen, -ENOMEM, loc, "dataset", name,
			"does not fit in memory (%zu bytes)", len);
		goto close;
	}
	if (len > 0 && H5Dread(d, H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf) < 0) {
		r = bad(err, errlen, -EIO, loc, "dataset", name, "cannot be read");
		free(buf);
		goto close;
	}
	*ret = buf;
close:
	dataset_close(d, t, s);
	return r;
}

int h5u_dataset_shape(hid_t loc, const char *name, H5T_class_t cls, int rank, hsize_t *dims,
		      char *err, size_t errlen)
{
	hid_t d = -1, t = -1, s = -1;
	int r;

	r = dataset_open(loc, name, &d, &t, &s, err, errlen);
	if (r < 0)
		return r;
	if (H5Tget_class(t) != cls)
		r = bad(err, errlen, -EINVAL, loc, "dataset", name, "has the wrong type");
	else if (H5Sget_simple_extent_ndims(s) != rank ||
		 H5Sget_simple_extent_dims(s, dims, NULL) != rank)
		r = bad(err, errlen, -EINVAL, loc, "dataset", name,
			"has the wrong shape (rank %d expected)", rank);
	dataset_close(d, t, s);
	return r;
}
