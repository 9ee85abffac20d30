/* state_copy.h - a run copied through its field table, as a snapshot
 * writes and reads it (test-state, test-state-big, test-observe).
 * Include after check.h, granflow/granflow.h and granflow/state.h. */
#ifndef GF_TEST_STATE_COPY_H
#define GF_TEST_STATE_COPY_H
#include <string.h>

/* A copy of r through its field table (what a snapshot writes and reads);
 * mutate, if given, edits the copied fields before loading. */
static inline int copy_run(const gf_scene *s, const gf_run *r, gf_run **ret, char *err, size_t errlen,
		    void (*mutate)(gf_state *dst, void *ctx), void *ctx)
{
	gf_state *src, *dst;
	CHECK(gf_state_save(r, &src) == 0);
	CHECKF(gf_state_open(s, &dst, err, errlen) == 0, "%s", err);
	CHECK(gf_state_count(src) == gf_state_count(dst));
	for (size_t k = 0; k < gf_state_count(src); k++) {
		gf_field *a = gf_state_at(src, k), *b = gf_state_at(dst, k);
		CHECK(!strcmp(a->module, b->module) && !strcmp(a->name, b->name) && a->type == b->type);
		if (b->flags & GF_FF_VARLEN)
			CHECK(gf_state_resize(dst, k, a->dims[0]) == 0);
		CHECKF(a->rank == b->rank && a->dims[0] == b->dims[0] && a->dims[1] == b->dims[1], "%s/%s: rank %d/%d dims %llu,%llu / %llu,%llu", a->module, a->name, a->rank, b->rank, (unsigned long long)a->dims[0], (unsigned long long)a->dims[1], (unsigned long long)b->dims[0], (unsigned long long)b->dims[1]);
		memcpy(b->data, a->data, gf_field_count(a) * gf_field_type_size(a->type));
	}
	CHECK(gf_state_checksum(src, 1) == gf_state_checksum(dst, 1));
	if (mutate)
		mutate(dst, ctx);
	int rc = gf_state_load(dst, ret, err, errlen);
	gf_state_free(src);
	gf_state_free(dst);
	return rc;
}
#endif
