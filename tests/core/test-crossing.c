/* test-crossing.c - the crossing roots of the cell mode, called directly
 * (engine_cells-inl.h's static functions): first_upcross2, the two s faces
 * of a sheared disk at once without a branch, returns bitwise what
 * first_upcross returns for each face, over random crossings of a sheared
 * cell and the edge cases (a disk on a face or past it by round-off, a
 * double root, B = 0, tiny and huge A).  Built twice (meson.build): with
 * the core's instruction set (the blends of an x86-64-v3 build) and without
 * (SSE2's and/andnot/or selects). */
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
static uint64_t rng = 0x9e3779b97f4a7c15u;

static double uniform(void) { return splitmix_uniform(&rng); }

static int same(double a, double b)
{
	return memcmp(&a, &b, sizeof(a)) == 0;
}

/* One pair of faces: 1 if first_upcross2 agrees bitwise with first_upcross. */
static int agree(double A, double B, double c0, double c1, long *cases)
{
	double up, dn;
	first_upcross2(A, B, c0, c1, &up, &dn);
	double u = first_upcross(A, B, c0), d = first_upcross(-A, -B, c1);
	cases[0] += c0 > 0.0 || c1 > 0.0;
	cases[1] += (B * B - 4.0 * A * c0 < 0.0) || (B * B + 4.0 * A * c1 < 0.0);
	cases[2] += isinf(u) + isinf(d);
	if (same(u, up) && same(d, dn))
		return 1;
	printf("A = %a B = %a c0 = %a c1 = %a: first_upcross %a %a, first_upcross2 %a %a\n",
	       A, B, c0, c1, u, d, up, dn);
	return 0;
}

int main(void)
{
	long cases[3] = { 0, 0, 0 }, n = 0;
	int bad = 0;
	/* a sheared cell of width w: s - lo = us in [0, w], A = -gamma vy,
	 * B = the s velocity, as crossing_time makes them */
	for (int k = 0; k < 2000000; k++) {
		double w = 0.05 + 0.2 * uniform(), g = uniform() < 0.1 ? 1e-6 : 1.0;
		double vy = 4.0 * (uniform() - 0.5), vx = 4.0 * (uniform() - 0.5);
		double us = w * uniform();
		int edge = (int)(uniform() * 8);
		if (edge == 1) us = 0.0;                       /* on a face */
		if (edge == 2) us = w;
		if (edge == 3) us = -1e-17 * uniform();       /* past a face by round-off */
		if (edge == 4) us = w + 1e-17 * uniform();
		if (edge == 5) vx = 0.0;                       /* B = 0 */
		double A = -g * vy, B = vx;
		if (A == 0.0)
			continue;
		bad += !agree(A, B, us - w, -us, cases);
		n++;
	}
	/* double roots (D = 0 exactly) and a root at u = 0 */
	for (int k = 1; k <= 1000; k++) {
		double A = k * 0x1p-10, B = 2.0 * k * 0x1p-12;
		bad += !agree(A, B, -B * B / (4.0 * A), -0.25, cases);
		bad += !agree(-A, B, -0.25, -B * B / (4.0 * A), cases);
		bad += !agree(A, -B, 0.0, -0.0, cases);
		bad += !agree(-A, 0.0, -0.0, 0.0, cases);
		bad += !agree(A * 1e-300, B, -0.1, -0.1, cases);
		bad += !agree(A * 1e300, B, -0.1, -0.1, cases);
		n += 6;
	}
	printf("first_upcross2: %d of %ld pairs of faces differ from first_upcross "
	       "(%ld with a face past by round-off, %ld never reached, %ld infinite roots)\n",
	       bad, n, cases[0], cases[1], cases[2]);
	CHECK(cases[0] > 1000 && cases[1] > 100000);   /* the branchy cases were exercised */
	CHECKF(bad == 0, "first_upcross2 and first_upcross differ in %d cases", bad);
	return 0;
}
#else
int main(void)
{
	printf("no SSE2: first_upcross2 is not built\n");
	return 77;
}
#endif
