/* state.c - the run's state as a table of named fields: gather, bounds, scatter, checksum.
 *
 * The modules declare their rows (run.c, engine_state.c: run_state_table and
 * engine_state_table); this file owns what is common to all of them.
 * Pure memory, no I/O.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "state_impl.h"
#include "blob.h"

static const size_t type_size[GF_FT_COUNT] = {
	[GF_FT_F64] = 8, [GF_FT_U64] = 8, [GF_FT_I64] = 8, [GF_FT_U32] = 4, [GF_FT_I32] = 4,
};

size_t gf_field_type_size(int t) { return t >= 0 && t < GF_FT_COUNT ? type_size[t] : 0; }

static uint64_t rows_of(const gf_field *f) { return f->rank == 0 ? 1 : f->dims[0]; }
static uint64_t cols_of(const gf_field *f) { return f->rank == 2 ? f->dims[1] : 1; }
uint64_t gf_field_count(const gf_field *f) { return rows_of(f) * cols_of(f); }

gf_field *state_add(gf_state *st, const char *module, const char *name, int type,
		    int rank, uint64_t d0, uint64_t d1, void *base, size_t stride,
		    const char *unit, const char *meaning)
{
	if (st->oom)
		return NULL;
	if (st->n == st->cap) {
		size_t c = st->cap ? 2 * st->cap : 64;
		gf_field *g = realloc(st->f, sizeof(*g) * c);
		if (!g) {
			st->oom = 1;
			return NULL;
		}
		st->f = g;
		st->cap = c;
	}
	gf_field *f = &st->f[st->n++];
	memset(f, 0, sizeof(*f));
	f->module = module;
	f->name = name;
	f->unit = unit;
	f->meaning = meaning;
	f->type = type;
	f->rank = rank;
	f->dims[0] = d0;
	f->dims[1] = d1;
	f->base = base;
	f->stride = stride;
	if (type == GF_FT_F64)
		f->flags |= GF_FF_FINITE;   /* the default; fields that may hold NaN or inf say so */
	return f;
}

int gf_field_path(const gf_field *f, char *buf, size_t len)
{
	if (!strcmp(f->module, "particles"))
		return snprintf(buf, len, "/particles/all/%s", f->name);
	return snprintf(buf, len, "/granflow/state/%s/%s", f->module, f->name);
}

static size_t row_bytes(const gf_field *f) { return (size_t)cols_of(f) * type_size[f->type]; }

/* Copy between the run (base, stride, row_of) and the field's buffer. */
static void move_rows(gf_field *f, int to_run)
{
	if (!f->base || !f->data)
		return;
	size_t rb = row_bytes(f), stride = f->stride ? f->stride : rb;
	uint64_t rows = rows_of(f);
	for (uint64_t i = 0; i < rows; i++) {
		uint64_t k = f->row_of ? (uint64_t)*(const int32_t *)((const char *)f->row_of + i * f->row_stride) : i;
		char *run = (char *)f->base + i * stride, *buf = (char *)f->data + k * rb;
		if (to_run)
			memcpy(run, buf, rb);
		else
			memcpy(buf, run, rb);
	}
}

static int alloc_data(gf_field *f)
{
	size_t bytes = (size_t)gf_field_count(f) * type_size[f->type];
	free(f->data);
	f->data = calloc(bytes ? bytes : 1, 1);
	return f->data ? 0 : -ENOMEM;
}

gf_state *gf_state_free(gf_state *st)
{
	if (!st)
		return NULL;
	for (size_t k = 0; k < st->n; k++)
		free(st->f[k].data);
	free(st->f);
	free(st->disks);
	for (int k = 0; k < st->nconv; k++)
		gf_blocks_free(st->conv[k].from);
	gf_run_free(st->run);
	free(st);
	return NULL;
}

int gf_state_save(const gf_run *r, gf_state **ret)
{
	gf_state *st = calloc(1, sizeof(*st));
	if (!st)
		return -ENOMEM;
	gf_run *w = (gf_run *)r;   /* only read: the table is built from the live run */
	run_state_table(w, st);
	engine_state_gather(gf_run_engine(w), st);
	for (size_t k = 0; k < st->n && !st->oom; k++) {
		if (alloc_data(&st->f[k]) < 0)
			st->oom = 1;
		else
			move_rows(&st->f[k], 0);
	}
	if (st->oom) {
		gf_state_free(st);
		return -ENOMEM;
	}
	*ret = st;
	return 0;
}

int gf_state_open(const gf_scene *s, gf_state **ret, char *err, size_t errlen)
{
	return gf_state_open_format(s, GF_STATE_VERSION, ret, err, errlen);
}

int gf_state_open_format(const gf_scene *s, int format, gf_state **ret, char *err, size_t errlen)
{
	if (format < GF_STATE_VERSION_MIN || format > GF_STATE_VERSION) {
		snprintf(err, errlen, "state format %d is not one this granflow reads (%d to %d)", format,
			 GF_STATE_VERSION_MIN, GF_STATE_VERSION);
		return -EINVAL;
	}
	gf_state *st = calloc(1, sizeof(*st));
	if (!st)
		return -ENOMEM;
	st->format = format;
	int rc = run_state_shell(s, &st->run, err, errlen);
	if (rc < 0) {
		free(st);
		return rc;
	}
	st->loading = 1;
	run_state_table(st->run, st);
	for (size_t k = 0; k < st->n && !st->oom; k++) {
		gf_field *f = &st->f[k];
		if (f->flags & GF_FF_VARLEN)
			f->dims[0] = 0;
		if (alloc_data(f) < 0)
			st->oom = 1;
	}
	if (st->oom) {
		gf_state_free(st);
		snprintf(err, errlen, "out of memory for the run state of %lld disks", (long long)s->count);
		return -ENOMEM;
	}
	*ret = st;
	return 0;
}

size_t gf_state_count(const gf_state *st) { return st->n; }
uint64_t gf_state_digest(const gf_state *st) { return st->digest; }
gf_field *gf_state_at(gf_state *st, size_t k) { return k < st->n ? &st->f[k] : NULL; }

const gf_field *gf_state_find(const gf_state *st, const char *module, const char *name)
{
	for (size_t k = 0; k < st->n; k++)
		if (!strcmp(st->f[k].module, module) && !strcmp(st->f[k].name, name))
			return &st->f[k];
	return NULL;
}

static double value_at(const gf_field *f, uint64_t i);

uint64_t gf_state_max_rows(const gf_state *st, size_t k, const gf_field **ret_by)
{
	if (ret_by)
		*ret_by = NULL;
	if (k >= st->n || !(st->f[k].flags & GF_FF_VARLEN))
		return 0;
	const gf_field *f = &st->f[k], *by = f->len_of && f->len_of <= k ? &st->f[f->len_of - 1] : NULL;
	if (!by || by->rank != 0 || by->type == GF_FT_F64 || !by->data)
		return f->maxlen;
	double v = value_at(by, 0);
	uint64_t most = !(v > 0) ? 0 : v >= (double)f->maxlen ? f->maxlen : (uint64_t)v;
	if (ret_by && most < f->maxlen)
		*ret_by = by;
	return most;
}

int gf_state_resize(gf_state *st, size_t k, uint64_t len)
{
	if (k >= st->n || !(st->f[k].flags & GF_FF_VARLEN) || len > gf_state_max_rows(st, k, NULL))
		return -EINVAL;
	st->f[k].dims[0] = len;
	return alloc_data(&st->f[k]);
}

/* Value number i of f as a double (integers above 2^53 rounded: only
 * compared against bounds far below that). */
static double value_at(const gf_field *f, uint64_t i)
{
	const char *p = (const char *)f->data + i * type_size[f->type];
	switch (f->type) {
	case GF_FT_F64: { double v; memcpy(&v, p, 8); return v; }
	case GF_FT_U64: { uint64_t v; memcpy(&v, p, 8); return (double)v; }
	case GF_FT_I64: { int64_t v; memcpy(&v, p, 8); return (double)v; }
	case GF_FT_U32: { uint32_t v; memcpy(&v, p, 4); return (double)v; }
	default: { int32_t v; memcpy(&v, p, 4); return (double)v; }
	}
}

/* Every value of every field within its bounds: 0, or -EINVAL naming it. */
static int check_bounds(const gf_state *st, char *err, size_t errlen)
{
	char path[256], at[64];
	for (size_t k = 0; k < st->n; k++) {
		const gf_field *f = &st->f[k];
		uint64_t n = gf_field_count(f), cols = cols_of(f);
		for (uint64_t i = 0; i < n; i++) {
			double v = value_at(f, i);
			const char *why = NULL;
			if (f->type == GF_FT_F64 && isnan(v) && (f->flags & (GF_FF_FINITE | GF_FF_NOINF | GF_FF_RANGE)))
				why = "is not a number";
			else if (f->type == GF_FT_F64 && isinf(v) && (f->flags & GF_FF_FINITE))
				why = "is infinite";
			else if ((f->flags & GF_FF_RANGE) && !(v >= f->lo && v <= f->hi))
				why = "is out of range";
			if (!why)
				continue;
			gf_field_path(f, path, sizeof(path));
			at[0] = '\0';
			if (f->rank == 1)
				snprintf(at, sizeof(at), "[%llu]", (unsigned long long)i);
			else if (f->rank == 2)
				snprintf(at, sizeof(at), "[%llu][%llu]", (unsigned long long)(i / cols),
					 (unsigned long long)(i % cols));
			if (f->flags & GF_FF_RANGE)
				snprintf(err, errlen, "state field %s%s %s: %.17g (allowed %.17g to %.17g)",
					 path, at, why, v, f->lo, f->hi);
			else
				snprintf(err, errlen, "state field %s%s %s (%g)", path, at, why, v);
			return -EINVAL;
		}
	}
	return 0;
}

int gf_state_load(gf_state *st, gf_run **ret, char *err, size_t errlen)
{
	if (!st->loading || !st->run) {
		snprintf(err, errlen, "the run state was not opened for loading, or was loaded already");
		return -EINVAL;
	}
	int rc = check_bounds(st, err, errlen);
	if (rc < 0)
		return rc;
	for (size_t k = 0; k < st->n; k++)
		if (!(st->f[k].flags & GF_FF_VARLEN))
			move_rows(&st->f[k], 1);
	rc = run_state_finish(st->run, st, err, errlen);
	if (rc < 0)
		return rc;
	*ret = st->run;
	st->run = NULL;
	st->loading = 0;
	return 0;
}

static uint64_t hash_le(uint64_t h, const void *p, size_t n, size_t width)
{
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
	const unsigned char *b = p;
	for (size_t i = 0; i < n; i += width)
		for (size_t j = width; j-- > 0;)
			h = fnv1a(h, b + i + j, 1);
	return h;
#else
	(void)width;
	return fnv1a(h, p, n);
#endif
}

static uint64_t field_hash(uint64_t h, const gf_field *f)
{
	h = fnv1a(h, f->module, strlen(f->module) + 1);
	h = fnv1a(h, f->name, strlen(f->name) + 1);
	uint64_t head[3] = { (uint64_t)f->type, rows_of(f), cols_of(f) };
	h = hash_le(h, head, sizeof(head), 8);
	return hash_le(h, f->data, (size_t)gf_field_count(f) * type_size[f->type], type_size[f->type]);
}

/* Is f the field named by path ("module/name")? */
static int field_is(const gf_field *f, const char *path)
{
	size_t ml = strlen(f->module);
	return strncmp(path, f->module, ml) == 0 && path[ml] == '/' && strcmp(path + ml + 1, f->name) == 0;
}

#include "state_order.h"
#define V3_FIELDS (sizeof(state_v3_order) / sizeof(state_v3_order[0]))

/* The format's order (state_order.h), not the table's: the fields of
 * format 3 in their order, then the others in table order. */
uint64_t gf_state_checksum(const gf_state *st, uint64_t h)
{
	for (size_t q = 0; q < V3_FIELDS; q++)
		for (size_t k = 0; k < st->n; k++)
			if (field_is(&st->f[k], state_v3_order[q])) {
				h = field_hash(h, &st->f[k]);
				break;
			}
	for (size_t k = 0; k < st->n; k++) {
		size_t q = 0;
		while (q < V3_FIELDS && !field_is(&st->f[k], state_v3_order[q]))
			q++;
		if (q == V3_FIELDS)
			h = field_hash(h, &st->f[k]);
	}
	return h;
}

uint64_t gf_fnv1a(uint64_t h, const void *p, size_t n) { return fnv1a(h, p, n); }
