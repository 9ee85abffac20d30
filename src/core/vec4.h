/* vec4.h - four doubles at a time, the same IEEE operations on each lane (core internal).
 *
 * GCC's and clang's vector extension: AVX2 where the core is built for it
 * (-march=x86-64-v3), SSE2 pairs or scalar code elsewhere, the same bits
 * either way.  What C's vector extension lacks (a select, a shuffle both
 * compilers spell, fma and floor on the lanes) is here, for the
 * observables' loops (src/observe/) and the profile copy (engine_query.c).
 */
#ifndef GF_VEC4_H
#define GF_VEC4_H

#include <math.h>

typedef double v4d __attribute__((vector_size(32)));
typedef long long v4l __attribute__((vector_size(32)));
typedef unsigned long long v4u __attribute__((vector_size(32)));
typedef int v4i __attribute__((vector_size(16)));

/* Lanes of a where m is all ones, of b where it is 0 (m from a comparison). */
static inline v4d sel4(v4l m, v4d a, v4d b) { return (v4d)(((v4l)a & m) | ((v4l)b & ~m)); }

/* The lanes (i0, i1, i2, i3) of a's four followed by b's (0..7), constants. */
#if defined(__clang__)
#define SHUF4(a, b, i0, i1, i2, i3) __builtin_shufflevector(a, b, i0, i1, i2, i3)
#else
#define SHUF4(a, b, i0, i1, i2, i3) __builtin_shuffle(a, b, (v4l){ i0, i1, i2, i3 })
#endif

/* fma on each lane: one instruction where the core has FMA, else fma()
 * on each (correctly rounded either way: the same bits). */
static inline v4d fma4(v4d a, v4d b, v4d c)
{
#if defined(__FMA__)
	return __builtin_ia32_vfmaddpd256(a, b, c);
#else
	v4d r;
	for (int l = 0; l < 4; l++)
		r[l] = fma(a[l], b[l], c[l]);
	return r;
#endif
}

/* floor on each lane (exact either way). */
static inline v4d floor4(v4d a)
{
#if defined(__AVX__)
	return __builtin_ia32_roundpd256(a, 0x9);   /* toward -inf, no exception */
#else
	for (int l = 0; l < 4; l++)
		a[l] = floor(a[l]);
	return a;
#endif
}

#endif
