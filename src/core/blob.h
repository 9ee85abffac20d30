/* blob.h - a growable byte buffer and a bounds-checked reader for exact state. */
#ifndef GF_BLOB_H
#define GF_BLOB_H

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

typedef struct blob { unsigned char *p; size_t len, cap; int oom; } blob;
typedef struct blob_reader { const unsigned char *p; size_t len, pos; int bad; } blob_reader;

static inline void blob_put(blob *b, const void *data, size_t n)
{
	if (b->oom)
		return;
	if (b->len + n > b->cap) {
		size_t c = b->cap ? b->cap : 4096;
		while (c < b->len + n)
			c *= 2;
		unsigned char *q = realloc(b->p, c);
		if (!q) { b->oom = 1; return; }
		b->p = q;
		b->cap = c;
	}
	memcpy(b->p + b->len, data, n);
	b->len += n;
}
#define BLOB_PUT(b, v) blob_put((b), &(v), sizeof(v))

static inline int blob_get(blob_reader *r, void *data, size_t n)
{
	if (r->bad || n > r->len - r->pos) {
		r->bad = 1;
		memset(data, 0, n);
		return -1;
	}
	memcpy(data, r->p + r->pos, n);
	r->pos += n;
	return 0;
}
#define BLOB_GET(r, v) blob_get((r), &(v), sizeof(v))

/* FNV-1a 64 over bytes, chained through h. */
static inline uint64_t fnv1a(uint64_t h, const void *data, size_t n)
{
	const unsigned char *p = data;
	for (size_t k = 0; k < n; k++) { h ^= p[k]; h *= 1099511628211ull; }
	return h;
}
#define FNV_INIT 1469598103934665603ull

#endif
