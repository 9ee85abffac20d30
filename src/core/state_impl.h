/* state_impl.h - building the field table of include/granflow/state.h (core internal).
 *
 * A module declares its fields with state_add() and the helpers below, once,
 * in one function that serves both directions: when saving, `base` points at
 * the live values and gf_state_save gathers them; when loading, the same
 * pointers address a run made by gf_state_open and gf_state_load scatters
 * into them.  Values that do not live as they are stored (the GSL state's
 * unsigned longs, the saved configuration that is only compared) go through
 * the scratch members of gf_state, which the module fills before saving or
 * reads after loading.
 */
#ifndef GF_STATE_IMPL_H
#define GF_STATE_IMPL_H

#include "granflow/state.h"
#include "granflow/granflow.h"
#include "granflow/stats.h"

#define GF_MT_N 624

struct gf_state {
	gf_field *f;
	size_t n, cap;
	int oom;
	int loading;             /* 1: built by gf_state_open, values go into run */
	gf_run *run;             /* the run being loaded (owned until gf_state_load) */
	/* scratch: the RNG as fixed-width words and the saved engine configuration */
	uint32_t mt[GF_MT_N];
	int32_t mti;
	gf_engine_config cfg;
	uint64_t scene_hash;
	void *disks;             /* the engine's per-disk scratch (engine_state_table) */
	int format;              /* loading: the file's GF_STATE_VERSION */
	uint64_t digest;         /* after loading: gf_state_digest */
	int64_t counters_reduced; /* loading: disks whose ncoll or ev_pcount was >= 2^32 */
	/* loading an older format: blocks read in its layout (from, owned here)
	 * and converted into the run's (to) by run_state_finish */
	struct state_conv { gf_blocks *from, *to; const char *mod; } conv[4];
	int nconv;
};

/* Add a field of rank 0, 1 (d0 rows) or 2 (d0 x d1); returns it (NULL
 * after an allocation failure, remembered in st->oom). */
gf_field *state_add(gf_state *st, const char *module, const char *name, int type,
		    int rank, uint64_t d0, uint64_t d1, void *base, size_t stride,
		    const char *unit, const char *meaning);
static inline gf_field *field_range(gf_field *f, double lo, double hi)
{
	if (f) { f->flags |= GF_FF_RANGE; f->lo = lo; f->hi = hi; }
	return f;
}
static inline gf_field *field_flags(gf_field *f, unsigned flags)
{
	if (f) f->flags |= flags;
	return f;
}
/* The field may hold NaN (and infinities unless GF_FF_NOINF). */
static inline gf_field *field_nan(gf_field *f)
{
	if (f) f->flags &= ~GF_FF_FINITE;
	return f;
}
/* Storage record i is row row_of[i * stride / 4] of the field. */
static inline gf_field *field_rows_by(gf_field *f, const int32_t *row_of, size_t stride)
{
	if (f) { f->row_of = row_of; f->row_stride = stride; }
	return f;
}
/* A GF_FF_VARLEN field holds at most as many rows as the value of the
 * integer scalar added as the table's field number n - 1 (n: gf_state_count
 * right after adding it; 0 leaves only maxlen). */
static inline gf_field *field_len_of(gf_field *f, size_t n)
{
	if (f) f->len_of = n;
	return f;
}
/* Every helper above takes the NULL an out-of-memory state_add returned. */
/* Rank-1 field whose rows are a struct member of n records (stride bytes apart). */
#define STATE_MEMBER(st, mod, name, type, recs, n, member, unit, meaning) \
	state_add((st), (mod), (name), (type), 1, (uint64_t)(n), 0, \
		  (n) > 0 ? (void *)&(recs)[0].member : NULL, sizeof((recs)[0]), (unit), (meaning))
#define STATE_SCALAR(st, mod, name, type, ptr, unit, meaning) \
	state_add((st), (mod), (name), (type), 0, 0, 0, (void *)(ptr), 0, (unit), (meaning))
#define STATE_ARRAY(st, mod, name, type, ptr, n, unit, meaning) \
	state_add((st), (mod), (name), (type), 1, (uint64_t)(n), 0, (void *)(ptr), 0, (unit), (meaning))

/* The run's fields (run.c): every module's table in order; the run made
 * for loading (engine memory, blocks, series, no state); and the run's
 * cross-checks after the scatter. */
void run_state_table(gf_run *r, gf_state *st);
int run_state_shell(const gf_scene *s, gf_run **ret, char *err, size_t errlen);
int run_state_finish(gf_run *r, gf_state *st, char *err, size_t errlen);

/* The engine's fields (engine_state.c), and after the generic scatter its own
 * cross-checks and rebuild (cells, calendar order, overlap). */
void engine_state_table(gf_engine *e, gf_state *st);
void engine_state_gather(const gf_engine *e, gf_state *st);
int engine_state_finish(gf_engine *e, gf_state *st, char *err, size_t errlen);
/* After engine_state_finish: the digest as the file's writer computed it. */
uint64_t engine_state_digest(const gf_engine *e, const gf_state *st);

#endif
