/* state.h - a run's exact state as a table of named, typed, fixed-width fields.
 *
 * Each module of the core (engine, calendar, rng, blocks, series, run
 * phases, crystal report) declares its state once, as rows of one table:
 * module, name, type, shape, unit, meaning, and the bounds a loaded value
 * must satisfy.  The same rows drive saving (gf_state_save gathers every
 * field into its own contiguous buffer), loading (gf_state_open makes the
 * empty table a scene's run has, the caller fills it, gf_state_load checks
 * bounds, scatters and cross-checks), and the checksum.  Pure memory: the
 * file format (one HDF5 dataset or attribute per field) is in
 * src/io/snapshot_h5.c; docs/state-format.md lists every field.
 * Part of libgranflow_core: no I/O.
 */
#ifndef GRANFLOW_STATE_H
#define GRANFLOW_STATE_H

#include <stddef.h>
#include <stdint.h>
#include "granflow/granflow.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Element types: fixed width, little-endian in files. */
enum { GF_FT_F64 = 0, GF_FT_U64, GF_FT_I64, GF_FT_U32, GF_FT_I32, GF_FT_COUNT };

enum {
	GF_FF_FINITE = 1u << 0,   /* every value finite (F64) */
	GF_FF_RANGE  = 1u << 1,   /* every value in [lo, hi] */
	GF_FF_VARLEN = 1u << 2,   /* dims[0] is set by the loader, 0..maxlen */
	GF_FF_NOINF  = 1u << 4,   /* F64: NaN refused, +-inf allowed (with GF_FF_RANGE: NaN refused) */
};

typedef struct gf_field {
	const char *module;       /* "engine", "rng", "series/T", ... ("particles": /particles/all) */
	const char *name;
	const char *unit;         /* "" when dimensionless or a count */
	const char *meaning;
	int type;                 /* GF_FT_* */
	int rank;                 /* 0 (scalar), 1 or 2 */
	uint64_t dims[2];
	uint64_t maxlen;          /* GF_FF_VARLEN: largest dims[0] accepted */
	size_t len_of;            /* GF_FF_VARLEN: 0, or 1 + the index of an earlier integer
				   * scalar whose loaded value bounds dims[0] too (a series'
				   * count bounds the points it holds) */
	unsigned flags;           /* GF_FF_* */
	double lo, hi;            /* GF_FF_RANGE */
	void *data;               /* dims[0] x dims[1] values, contiguous, owned by the state */
	/* where the values live in the run (internal) */
	void *base;               /* first element in the run, NULL: handled by its module */
	size_t stride;            /* bytes between rows in the run */
	const int32_t *row_of;    /* if set, storage record i is row row_of[i * row_stride / 4] */
	size_t row_stride;
} gf_field;

typedef struct gf_state gf_state;

/* Every field of the run, each gathered into its own buffer: 0 or -ENOMEM. */
int gf_state_save(const gf_run *r, gf_state **ret);
/* The table a run of scene s has, every buffer zeroed (GF_FF_VARLEN fields
 * empty), bound to a freshly allocated run without a state; 0, -EINVAL or
 * -ENOMEM with a sentence in err. */
int gf_state_open(const gf_scene *s, gf_state **ret, char *err, size_t errlen);
/* The same for a state written in format `format` (GF_STATE_VERSION_MIN to
 * GF_STATE_VERSION): the table then has that format's fields and shapes,
 * and gf_state_load converts them into the run (format 3: its 512-block
 * histogram sums into super-blocks).  -EINVAL with a sentence for another. */
int gf_state_open_format(const gf_scene *s, int format, gf_state **ret, char *err, size_t errlen);
size_t gf_state_count(const gf_state *st);
gf_field *gf_state_at(gf_state *st, size_t k);
const gf_field *gf_state_find(const gf_state *st, const char *module, const char *name);
/* The most rows GF_FF_VARLEN field k may be given: maxlen, or less when its
 * len_of field (loaded before it) says so; *ret_by (if given) is that field,
 * or NULL when maxlen is the bound. */
uint64_t gf_state_max_rows(const gf_state *st, size_t k, const gf_field **ret_by);
/* Give a GF_FF_VARLEN field len rows (len <= gf_state_max_rows); 0, -EINVAL, -ENOMEM. */
int gf_state_resize(gf_state *st, size_t k, uint64_t len);
/* Size in bytes of one element of type t. */
size_t gf_field_type_size(int t);
/* Number of elements of f. */
uint64_t gf_field_count(const gf_field *f);
/* The field's place in a snapshot: "/granflow/state/<module>/<name>", or
 * "/particles/all/<name>" for module "particles"; like snprintf. */
int gf_field_path(const gf_field *f, char *buf, size_t len);
/* FNV-1a 64 chained from h over every field's module, name, type, shape
 * and little-endian values, in the format's order (format 3's fields in
 * their order, src/core/state_order.h, then the others in table order). */
uint64_t gf_state_checksum(const gf_state *st, uint64_t h);
/* Check every field against its bounds, put the values into the run made
 * by gf_state_open and cross-check what one field cannot (sizes against the
 * scene, indices, times, no overlap); on success *ret is the run (the state
 * keeps nothing of it); on failure -EINVAL with one sentence naming the
 * field, and nothing is returned.  Call once. */
int gf_state_load(gf_state *st, gf_run **ret, char *err, size_t errlen);
/* After a successful gf_state_load: the run's digest as the file's format
 * computes it (gf_run_digest of the run for the current format; for a
 * converted one, the digest its writer recorded must equal), so that a
 * loaded file is checked against its /granflow@digest. */
uint64_t gf_state_digest(const gf_state *st);
gf_state *gf_state_free(gf_state *st);
/* FNV-1a 64 over n bytes at p, chained from h (0xcbf29ce484222325 to
 * start): the hash of the checksum and the digests, for the callers that
 * chain more onto them (the snapshot's scene text). */
uint64_t gf_fnv1a(uint64_t h, const void *p, size_t n);

#ifdef __cplusplus
}
#endif
#endif
