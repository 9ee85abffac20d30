/* h5util.h - small checked HDF5 writers and the crash-safe file write shared by results and snapshots.
 *
 * Internal to libgranflow_io.  Every function returns 0 or a negative errno
 * (-EIO for a failed HDF5 call) and leaves one clause in err naming the HDF5
 * call and the object ("H5Acreate2 failed for attribute 'mean' of
 * /averages/T"); h5u_write_file turns that into a sentence naming the file.
 * No function prints, and none leaves an hid_t open on any path.
 */
#ifndef GRANFLOW_IO_H5UTIL_H
#define GRANFLOW_IO_H5UTIL_H

#include <stddef.h>
#include <stdint.h>
#include <hdf5.h>

#include "granflow/io.h"

/* Switch off HDF5's automatic printing of its error stack (idempotent). */
void h5u_quiet(void);

/* Record "CALL failed for WHAT 'NAME' of OBJECT-PATH" in err; returns -EIO. */
int h5u_fail(char *err, size_t errlen, const char *call, const char *what,
	     hid_t loc, const char *name);

/* Create group name in loc; returns its id (caller closes) or -EIO. */
hid_t h5u_group(hid_t loc, const char *name, char *err, size_t errlen);

/* Scalar attributes on loc (a group or dataset). */
int h5u_attr_double(hid_t loc, const char *name, double v, char *err, size_t errlen);
int h5u_attr_int(hid_t loc, const char *name, int v, char *err, size_t errlen);
int h5u_attr_int64(hid_t loc, const char *name, int64_t v, char *err, size_t errlen);
int h5u_attr_uint64(hid_t loc, const char *name, uint64_t v, char *err, size_t errlen);
/* Fixed-length, NUL-terminated UTF-8 string attribute (scalar). */
int h5u_attr_string(hid_t loc, const char *name, const char *s, char *err, size_t errlen);
/* 1-D int attribute of n values (e.g. H5MD's version = [1, 1]). */
int h5u_attr_int_array(hid_t loc, const char *name, const int *v, size_t n,
		       char *err, size_t errlen);

/* 1-D fixed-length UTF-8 string attribute of n strings (H5MD's box
 * boundary = ["periodic", "periodic"]). */
int h5u_attr_string_array(hid_t loc, const char *name, const char *const *s, size_t n,
			  char *err, size_t errlen);

/* H5MD 1.1 /h5md group in file: version = [1, 1], creator {name, version}
 * (program and version; NULL gives granflow and GF_VERSION_STRING) and
 * author {name} (login name of the effective user). */
int h5u_write_h5md(hid_t file, const char *program, const char *version,
		   char *err, size_t errlen);
/* /parameters group with the attributes time, collisions, sigma,
 * box_length, shear_rate, restitution, area_fraction and le_offset of m;
 * returns the open group (caller adds more and closes) or -errno. */
hid_t h5u_write_parameters(hid_t file, const gf_results_meta *m, char *err, size_t errlen);

/* Contiguous dataset of rank dimensions dims, stored as file_type, filled
 * from buf laid out as mem_type (HDF5 converts); a dataset with zero
 * elements is created empty and buf may be NULL. */
int h5u_dataset(hid_t loc, const char *name, hid_t file_type, hid_t mem_type,
		int rank, const hsize_t *dims, const void *buf, char *err, size_t errlen);
/* 1-D conveniences: doubles (IEEE f64 LE), int64 and uint64 stored as
 * signed 64-bit (H5MD's step), int32. */
int h5u_dataset_double(hid_t loc, const char *name, const double *v, size_t n,
		       char *err, size_t errlen);
int h5u_dataset_uint64_as_int64(hid_t loc, const char *name, const uint64_t *v, size_t n,
				char *err, size_t errlen);
/* Scalar fixed-length UTF-8 string dataset (for texts too long for an attribute). */
int h5u_dataset_string(hid_t loc, const char *name, const char *s, char *err, size_t errlen);

/* Readers for files that may be damaged or foreign.  Each returns 0, or
 * -EINVAL with a clause in err naming the object ("attribute 'checksum' of
 * /granflow is missing", "... has the wrong type", "... has the wrong
 * shape"), -EIO when HDF5 fails reading it, -ENOMEM; no hid_t stays open
 * and ret is set only on success. */
/* Open group name in loc (caller closes); -EINVAL if missing. */
hid_t h5u_open_group(hid_t loc, const char *name, char *err, size_t errlen);
/* Scalar attributes: any integer type fitting int64; exactly an unsigned
 * 64-bit integer; any floating-point type. */
int h5u_read_attr_int64(hid_t loc, const char *name, int64_t *ret, char *err, size_t errlen);
int h5u_read_attr_uint64(hid_t loc, const char *name, uint64_t *ret, char *err, size_t errlen);
int h5u_read_attr_double(hid_t loc, const char *name, double *ret, char *err, size_t errlen);
/* Scalar fixed-length string attribute into buf (NUL-terminated); -EINVAL
 * if it needs more than len bytes. */
int h5u_read_attr_string(hid_t loc, const char *name, char *buf, size_t len,
			 char *err, size_t errlen);
/* Scalar fixed-length string dataset of at most max bytes into a malloc'd,
 * NUL-terminated buffer; *ret_len is its strlen. */
int h5u_read_dataset_string(hid_t loc, const char *name, size_t max, char **ret,
			    size_t *ret_len, char *err, size_t errlen);
/* 1-D unsigned 8-bit dataset of exactly len bytes into a malloc'd buffer
 * (at least 1 byte allocated). */
int h5u_read_dataset_bytes(hid_t loc, const char *name, size_t len, void **ret,
			   char *err, size_t errlen);
/* Check that dataset name exists with type class cls and rank `rank`, and
 * return its dimensions in dims (rank entries). */
int h5u_dataset_shape(hid_t loc, const char *name, H5T_class_t cls, int rank, hsize_t *dims,
		      char *err, size_t errlen);

/* Fills an open, empty HDF5 file; returns 0 or -errno with a clause in err. */
typedef int (*h5u_fill_fn)(hid_t file, void *ctx, char *err, size_t errlen);

/* Crash-safe write of path: create "<path>.tmp-<pid>" beside it, let fill
 * write the content, H5Fflush, H5Fclose, fsync the file, rename it onto
 * path, fsync the directory.  On any failure before the rename the
 * temporary file is removed and a previous file at path is left untouched.
 * Returns 0 or -errno (-EIO for HDF5) with one sentence in err naming path
 * and the failed call. */
int h5u_write_file(const char *path, h5u_fill_fn fill, void *ctx, char *err, size_t errlen);

/* H5MD's unit attribute, a string ("1": dimensionless), on dataset name of loc. */
int h5u_dataset_unit(hid_t loc, const char *name, const char *unit, char *err, size_t errlen);

/* The parent of a branched run (gf_io_set_parent) as attributes parent_file,
 * parent_run_id, parent_collisions of g; nothing for a run that is no branch. */
int h5u_write_parent(hid_t g, char *err, size_t errlen);

/* gf_io_cpu_seconds() as the attribute cpu_seconds of g; nothing when no
 * base was set. */
int h5u_write_cpu_seconds(hid_t g, char *err, size_t errlen);

#endif
