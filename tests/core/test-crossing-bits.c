/* test-crossing-bits.c - first_upcross2 (engine_cells-inl.h, the two s
 * faces at once without a branch) returns bitwise what first_upcross
 * returns for each face, on adversarial operands rather than the crossings
 * of a cell: random bit patterns of every exponent up to 2^±500 (so that
 * B^2 - 4 A c stays finite), +0 and -0 in every operand but A, the
 * smallest subnormals, DBL_MIN, c just above 0 (a face passed by
 * round-off), exact double roots, B = ±0 with either sign of c, and huge
 * and tiny ratios (infinite and zero roots).  Built with the core's
 * instruction set and without (meson.build), as test-crossing.
 * (A review test: engine_cells-inl.h as of session 9.) */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include "../check.h"
#include "../splitmix.h"
#include "engine_impl.h"
#pragma GCC diagnostic ignored "-Wunused-function"   /* the header's other statics */
#include "engine_cells-inl.h"

#if GF_HAVE_SSE2
static uint64_t rng = 0x13198a2e03707344u;

static uint64_t next64(void) { return splitmix64(&rng); }

/* A double of any sign, mantissa and exponent in [2^-1074, 2^500), or a
 * special value. */
static double operand(void)
{
	static const double special[] = { 0.0, -0.0, 0x1p-1074, -0x1p-1074, 0x1p-1022, -0x1p-1022,
					  1.0, -1.0, 0.5, -0.5, 0x1p-537, -0x1p-537, 0x1p499, -0x1p499 };
	uint64_t r = next64();
	if (r % 4 == 0)
		return special[(r >> 8) % (sizeof special / sizeof special[0])];
	uint64_t e = (r >> 8) % (1023 + 500);   /* biased exponent 0 .. 1522 */
	uint64_t bits = (next64() & 0x800fffffffffffffu) | (e << 52);
	double x;
	memcpy(&x, &bits, sizeof x);
	return x;
}

static int same(double a, double b)
{
	return memcmp(&a, &b, sizeof(a)) == 0;
}

static long n, bad;

static void agree(double A, double B, double c0, double c1)
{
	if (A == 0.0)
		return;   /* (crossing_time calls first_upcross2 only for A != 0) */
	double up, dn;
	first_upcross2(A, B, c0, c1, &up, &dn);
	double u = first_upcross(A, B, c0), d = first_upcross(-A, -B, c1);
	n++;
	if (same(u, up) && same(d, dn))
		return;
	if (bad++ < 10)
		printf("A = %a B = %a c0 = %a c1 = %a: first_upcross %a %a, first_upcross2 %a %a\n",
		       A, B, c0, c1, u, d, up, dn);
}

int main(void)
{
	for (int k = 0; k < 3000000; k++) {
		double A = operand(), B = operand(), c0 = operand(), c1 = operand();
		agree(A, B, c0, c1);
		agree(A, B, -fabs(c0), -fabs(c1));   /* inside the cell */
	}
	/* exact double roots: B^2 = 4 A c with A, B powers of two */
	for (int e = -200; e <= 200; e++) {
		double A = ldexp(1.0, e), B = ldexp(1.0, -e / 2);
		double c = -B * B / (4.0 * A);
		agree(A, B, c, c);
		agree(-A, B, c, c);
		agree(A, -B, c, -c);
		agree(-A, -B, -c, c);
	}
	/* B = +-0 and c = +-0 in every combination, either sign of A */
	static const double z[] = { 0.0, -0.0, 0x1p-1074, -0x1p-1074, 1.0, -1.0 };
	for (int a = 0; a < 6; a++)
		for (int b = 0; b < 6; b++)
			for (int c = 0; c < 6; c++)
				for (int d = 0; d < 6; d++)
					agree(z[a], z[b], z[c], z[d]);
	printf("first_upcross2: %ld of %ld pairs of faces differ from first_upcross\n", bad, n);
	CHECKF(bad == 0, "first_upcross2 and first_upcross differ in %ld cases", bad);
	return 0;
}
#else
int main(void)
{
	printf("no SSE2: first_upcross2 is not built\n");
	return 77;
}
#endif
