/* structure_impl.h - between structure.c (the pair search, g(r), psi6) and
 * structure_profiles.c (summaries, profiles, crystal status): the workspace,
 * the box arithmetic both use and psi6 into given arrays. */
#ifndef GF_STRUCTURE_IMPL_H
#define GF_STRUCTURE_IMPL_H

#include <math.h>
#include "granflow/structure.h"

struct gf_structure_workspace {
	int nmax;
	int mmax;        /* largest cells per side */
	int *head;       /* mmax^2: first disk of each cell, -1 if none */
	int *next;       /* nmax: next disk in the same cell */
	double *re, *im; /* nmax: psi6 for gf_crystal_profiles */
	int *nn;         /* nmax: neighbour counts */
	double *bmin, *bmax; /* nmax: x buckets for the span test */
};

/* u wrapped into [-1/2, 1/2); the cell (or slab) of u in [-1/2, 1/2) among
 * m, clamped; a mod m in [0, m). */
static inline double wrap1(double u)
{
	u -= floor(u + 0.5);
	if (u >= 0.5)
		u -= 1.0;
	return u;
}

static inline int cell_of(double u, int m)
{
	int c = (int)floor((u + 0.5) * m);
	if (c < 0)
		c = 0;
	if (c >= m)
		c = m - 1;
	return c;
}

static inline int imod(int a, int m)
{
	a %= m;
	return a < 0 ? a + m : a;
}

/* psi6 of every disk into re, im (the mean of exp(6 i theta) over its bonds
 * shorter than GF_PSI6_RCUT sigma, 0 without any) and its bond count into nn;
 * the arguments are the caller's to check (gf_psi6). */
int structure_psi6_into(gf_structure_workspace *ws, const double *xy, int n, double sigma, double off,
			double *re, double *im, int *nn);

#endif
