/* engine_nlist-inl.h - reading a compact neighbour list (engine_nlist.c).
 *
 * A compact list of disk i is a chain of nodes of NL_SLOT int16: its slot
 * (e->nls) and, for more than NL_SLOT entries, chunks of the pool (e->nlp).
 * A node with r entries left holds them all if r <= NL_SLOT, else
 * NL_SLOT - 2 of them and, in its last two int16, the uint32 index of the
 * next chunk.  An entry is j - i (mod n), in [-32768, 32767]: storage is
 * re-sorted by cell at every synchronisation, so a listed partner is a few
 * rows of cells away in storage (~3.4 sqrt(N) at nu = 0.8).  Decoding adds
 * i and wraps by n, eight entries at a time; the entries past the count
 * come out as garbage, which the scan never reads (it pads from nc on).
 * Included by engine_nlist.c and engine_predict-inl.h.
 */
#ifndef GF_ENGINE_NLIST_INL_H
#define GF_ENGINE_NLIST_INL_H

#include <stdint.h>
#include <string.h>
#include "engine_impl.h"

#if defined(__AVX2__)
#include <immintrin.h>
#elif defined(__SSE2__)
#include <emmintrin.h>
#endif

static inline uint32_t nl_link(const int16_t *node)
{
	uint32_t c;
	memcpy(&c, node + NL_SLOT - 2, sizeof(c));
	return c;
}

static inline void nl_set_link(int16_t *node, uint32_t c)
{
	memcpy(node + NL_SLOT - 2, &c, sizeof(c));
}

/* The NL_SLOT entries of node as storage indices i + v, wrapped into
 * [0, n) (i + v lies in (-n, 2n): see nl_encode), into out[0..NL_SLOT). */
static inline void nl_decode8(const int16_t *node, int32_t i, int32_t n, int32_t *out)
{
#if defined(__AVX2__)
	/* as unsigned, min(j, j + n) is j + n for j < 0 and j otherwise;
	 * min(j, j - n) is j - n for j >= n and j otherwise */
	const __m256i vn = _mm256_set1_epi32(n);
	__m256i j = _mm256_add_epi32(_mm256_cvtepi16_epi32(_mm_loadu_si128((const __m128i *)node)),
				     _mm256_set1_epi32(i));
	j = _mm256_min_epu32(j, _mm256_add_epi32(j, vn));
	j = _mm256_min_epu32(j, _mm256_sub_epi32(j, vn));
	_mm256_storeu_si256((__m256i *)out, j);
#elif defined(__SSE2__)
	const __m128i vn = _mm_set1_epi32(n), vn1 = _mm_set1_epi32(n - 1), vi = _mm_set1_epi32(i);
	const __m128i zero = _mm_setzero_si128();
	__m128i w = _mm_loadu_si128((const __m128i *)node);
	__m128i h[2] = { _mm_srai_epi32(_mm_unpacklo_epi16(w, w), 16), _mm_srai_epi32(_mm_unpackhi_epi16(w, w), 16) };
	for (int k = 0; k < 2; k++) {
		__m128i j = _mm_add_epi32(h[k], vi);
		j = _mm_add_epi32(j, _mm_and_si128(_mm_cmplt_epi32(j, zero), vn));
		j = _mm_sub_epi32(j, _mm_and_si128(_mm_cmpgt_epi32(j, vn1), vn));
		_mm_storeu_si128((__m128i *)&out[4 * k], j);
	}
#else
	for (int k = 0; k < NL_SLOT; k++) {
		int32_t j = i + node[k];
		out[k] = j < 0 ? j + n : j >= n ? j - n : j;
	}
#endif
}

/* A centre coordinate as a float, in [-1/2, 1/2) (a coordinate just
 * below 1/2 may round up to it). */
static inline float nl_float(double v)
{
	float f = (float)v;
	return f >= 0.5f ? f - 1.0f : f;
}

/* The list centre of the disk at p, tilt tau: its position (under shear
 * its sheared coordinates (s, y), s = x - tau y), as the floats nl_c
 * holds (nl_centre, and engine_rebuild's cell of it). */
static inline struct nl_ctr nl_centre_of(const gf_engine *e, const gf_pos *p, double tau)
{
	return (struct nl_ctr){ nl_float(e->gamma > 0 ? le_wrap1(p->x - tau * p->y) : p->x), nl_float(p->y) };
}

/* Disk i's compact list into out (room for nln[i] + NL_SLOT); returns nln[i]. */
static inline int32_t nl_decode(const gf_engine *e, int32_t i, int32_t *out)
{
	int32_t nc = e->nln[i], left = nc;
	const int16_t *node = &e->nls[(size_t)i * NL_SLOT];
	while (__builtin_expect(left > NL_SLOT, 0)) {
		nl_decode8(node, i, e->n, out);
		out += NL_SLOT - 2;
		left -= NL_SLOT - 2;
		node = &e->nlp[(size_t)nl_link(node) * NL_SLOT];
	}
	nl_decode8(node, i, e->n, out);
	return nc;
}

#endif
