/* blob.h - FNV-1a 64, the hash of digests and state checksums. */
#ifndef GF_BLOB_H
#define GF_BLOB_H

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/* FNV-1a 64 over bytes, chained through h. */
static inline uint64_t fnv1a(uint64_t h, const void *data, size_t n)
{
	const unsigned char *p = data;
	for (size_t k = 0; k < n; k++) { h ^= p[k]; h *= 1099511628211ull; }
	return h;
}
#define FNV_INIT 1469598103934665603ull

#endif
