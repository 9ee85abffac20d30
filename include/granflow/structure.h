/* structure.h - structure of a configuration: g(r), bond order psi6, y-profiles, crystal status, C(theta) theory.
 *
 * Pure computation on a synchronous configuration (gf_engine_state): xy[2n]
 * wrapped into the box [-1/2, 1/2)^2 (L = 1), lab-frame v[2n], Lees-Edwards
 * offset off in [-1/2, 1/2) (gf_engine_le_offset; the image box above is
 * displaced by +off in x and moves with +gamma), sigma = sqrt(4 nu/(pi n)).
 * Scratch memory lives in a gf_structure_workspace, so repeated calls
 * allocate nothing.  Errors are negative errno values; out-parameters are
 * untouched on failure.  Part of libgranflow_core (libm and GSL only).
 *
 * Rules used throughout (see structure.c and structure_profiles.c for the reasoning):
 *   neighbours (psi6): every disk, own images included, closer than
 *     GF_PSI6_RCUT sigma;
 *   crystalline disk: |psi6| > GF_CRYSTAL_PSI6 and at least
 *     GF_CRYSTAL_NEIGH neighbours (a full first shell: with 5 an
 *     equilibrium hard-disk fluid at nu = 0.6 counts 22-25 % of its disks
 *     crystalline, with 6 about 10 %);
 *   crystal band: a core, a periodic run of at least GF_BAND_CORE_MIN
 *     profile bins each with a crystalline fraction > 0.5 and a nearly
 *     unsheared central difference |du/dy| < 0.25 gamma (0.25 if gamma =
 *     0), extended on either side by the neighbouring bin if that is > 0.5
 *     crystalline and its face to the core is nearly unsheared (the
 *     one-sided difference across that face < 0.25 gamma); the crystalline
 *     disks of the band must leave no gap wider than 3 sigma in x.  The
 *     central difference stored in gf_profiles.shear spans two faces, so
 *     at a band's edge it mixes the crystal's face with the fluid's and
 *     dropped the edge bins (a band read two bins too thin); the one-sided
 *     difference for every bin instead lets two bins that happen to move
 *     together for a moment read as a band (at nu = 0.8, e = 0.9, N = 1024
 *     a sheared fluid read CRYSTAL in 8-22 % of its samples that way,
 *     against 0-1 % with a central-difference core).
 */
#ifndef GRANFLOW_STRUCTURE_H
#define GRANFLOW_STRUCTURE_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define GF_PSI6_RCUT      1.5  /* neighbour distance for psi6, units of sigma */
#define GF_CRYSTAL_PSI6   0.7  /* |psi6| above which a disk may be crystalline */
#define GF_CRYSTAL_NEIGH  6    /* fewest neighbours of a crystalline disk */
#define GF_BAND_CORE_MIN  2    /* fewest bins of a crystal band's core (rule above) */
#define GF_GR_RMAX_BOX    2.0  /* largest g(r) range, in box lengths */

/* Scratch for all functions below: cell lists and per-disk arrays. */
typedef struct gf_structure_workspace gf_structure_workspace;

/* Profiles across y in equal slabs, and per-disk data for gf_crystal_status.
 * Filled by gf_crystal_profiles; arrays have `bins` or `nmax` entries. */
typedef struct gf_profiles {
	int bins;              /* slabs across y, bin b covers [-1/2 + b/bins, -1/2 + (b+1)/bins) */
	int nmax;              /* capacity of the per-disk arrays */
	int n;                 /* disks in the last call */
	double sigma, gamma;   /* as passed to the last call */
	double *count;         /* bins: disks whose centre lies in the slab */
	double *density;       /* bins: area fraction, count pi sigma^2/4 over the slab area */
	double *u;             /* bins: mean vx (NAN if empty) */
	double *shear;         /* bins: du/dy, central difference, LE jump gamma across y = +-1/2 (NAN if undefined);
	                        * the band's edge bins are tested one-sided instead (rules above) */
	double *T;             /* bins: <|c - <c>_bin|^2> / (2 sigma^2 gamma^2), gamma -> 1 if 0 (NAN if empty) */
	double *cryst;         /* bins: fraction of the slab's disks that are crystalline (NAN if empty) */
	double cryst_global;   /* crystalline disks / n */
	double psi6_global;    /* |(1/n) sum_j psi6(j)| */
	double psi6_mean_abs;  /* (1/n) sum_j |psi6(j)| */
	int *disk_bin;         /* nmax: bin of each disk */
	unsigned char *disk_cryst; /* nmax: 1 if crystalline */
	double *disk_x;        /* nmax: x of each disk */
	double *disk_y;        /* nmax: y of each disk */
	double *disk_vx;       /* nmax: vx of each disk (lab frame) */
	double *disk_psi;      /* 2 nmax: psi6 of each disk, re and im interleaved */
} gf_profiles;

typedef enum gf_crystal_state {
	GF_CRYSTAL_FLUID = 0,    /* global crystalline fraction <= 0.2 and no bin > 0.5 */
	GF_CRYSTAL_ORDERING = 1, /* ordered, but no crystal band */
	GF_CRYSTAL_CRYSTAL = 2,  /* a crystal band (rule above) */
} gf_crystal_state;

typedef struct gf_crystal {
	gf_crystal_state state;
	double fraction;       /* global crystalline fraction */
	double psi6_global;    /* |mean psi6| */
	double centre;         /* band centre y in [-1/2, 1/2) (NAN unless CRYSTAL) */
	double width;          /* band width, a multiple of 1/bins (0 unless CRYSTAL) */
	int band_bins;         /* bins in the band (0 unless CRYSTAL) */
	int first_bin;         /* lowest bin of the band, periodic (-1 unless CRYSTAL) */
	/* The band (NAN unless CRYSTAL); "band disks" are those whose centres
	 * lie in the band's bins. */
	double orientation;    /* degrees in (-30, 30]: a bond direction of the band's lattice
	                        * against +x, counter-clockwise (gf_bond_orientation over the
	                        * band's crystalline disks) */
	double order;          /* |mean psi6| of the band's crystalline disks: 1 for one perfect
	                        * lattice, lower for noise or several grains */
	double area_fraction;  /* band disks pi sigma^2/4 over the band's area width x 1 */
	double plug_velocity;  /* mean vx of the band disks over gamma (raw vx if gamma = 0), each
	                        * disk taken in the image nearest the band centre (vx + k gamma
	                        * for the image k boxes up), so a band carried by the imposed
	                        * profile has plug_velocity = centre */
} gf_crystal;

/* A workspace for configurations of up to nmax disks; NULL if nmax < 1 or
 * out of memory. */
gf_structure_workspace *gf_structure_workspace_new(int nmax);
/* Free a workspace (NULL is fine); returns NULL. */
gf_structure_workspace *gf_structure_workspace_free(gf_structure_workspace *ws);

/* Pair distribution, step 1: add to hist[bins] the number of pairs, each
 * unordered pair and each Lees-Edwards image once (a disk and its own image
 * count once per +-image pair), whose distance r/sigma lies in [0, rmax_sigma),
 * bin width rmax_sigma/bins.  O(n) with cell lists for rmax_sigma*sigma <
 * 1/4, O(n^2 images) beyond.  -EINVAL if n > nmax, n < 1, bins < 1, sigma or
 * rmax_sigma not positive and finite, or rmax_sigma*sigma > GF_GR_RMAX_BOX
 * (the box is too small for the range asked); hist is untouched then. */
int gf_gr_accumulate(gf_structure_workspace *ws, const double *xy, int n, double sigma,
		     double off, double rmax_sigma, int bins, uint64_t *hist);
/* Pair distribution, step 2: g[b] = hist[b] / (samples (n/2) rho 4 (r2^2 - r1^2)) over the
 * annulus [r1, r2) of bin b in sigma units, rho = ((n-1)/n) 4 nu/pi the density
 * seen by one disk in sigma^-2 (so an ideal gas of n points gives g = 1 for
 * r < L/2 exactly on average).  -EINVAL if bins < 1, n < 2, samples == 0, or
 * nu, rmax_sigma not positive. */
int gf_gr_normalize(const uint64_t *hist, int bins, double rmax_sigma, int n, double nu,
		    uint64_t samples, double *g);
/* Contact value g(sigma+): least-squares quadratic in (r - 1) through the
 * bins lying wholly inside [1, 1 + width] (bin centres as abscissae,
 * equal weights), evaluated at r = 1.  width = 0.1 is the usual choice.
 * -EINVAL if fewer than 3 bins qualify or the fit is singular. */
int gf_gr_contact(const double *g, int bins, double rmax_sigma, double width, double *ret_g);
/* The same fit as a linear function of the bins: gf_gr_contact(g) =
 * sum_b w[b] g[b] (w[b] = 0 outside [1, 1 + width] sigma), so that the
 * contact value of summed histograms is a ratio of two block sums.
 * Returns the number of bins used, or -EINVAL where gf_gr_contact would. */
int gf_gr_contact_weights(int bins, double rmax_sigma, double width, double *w);

/* Local bond order of every disk: psi6(j) = (1/n_j) sum_k exp(6 i theta_jk),
 * theta_jk the angle of r_k - r_j from +x, over the n_j neighbours closer
 * than GF_PSI6_RCUT sigma (own images included); 0 with no neighbours.
 * re, im, nneigh: n entries each (nneigh may be NULL).  -EINVAL as for
 * gf_gr_accumulate (n > nmax, n < 1, sigma not positive and finite). */
int gf_psi6(gf_structure_workspace *ws, const double *xy, int n, double sigma, double off,
	    double *re, double *im, int *nneigh);
/* Global order from local psi6: ret_global = |(1/n) sum psi6|, ret_mean_abs =
 * (1/n) sum |psi6|.  -EINVAL if n < 1. */
int gf_psi6_summary(const double *re, const double *im, int n, double *ret_global,
		    double *ret_mean_abs);

/* Lattice orientation from local bond order: with S = sum of psi6(j) over
 * the disks with mask[j] != 0 (all n if mask is NULL), the angle arg(S)/6 in
 * degrees folded to (-30, 30] -- a bond direction of a triangular lattice
 * against +x, counter-clockwise, defined modulo 60 degrees -- into *ret_deg,
 * and |S| / (disks used) into *ret_order (may be NULL).  psi6 as from
 * gf_psi6: re[j], im[j].  -EINVAL if n < 1; -ENODATA if no disk is masked
 * in or S = 0 (no direction). */
int gf_bond_orientation(const double *re, const double *im, const unsigned char *mask, int n,
			double *ret_deg, double *ret_order);
/* An angle in degrees folded to (-30, 30] modulo 60 (NAN stays NAN). */
double gf_fold60(double deg);

/* A profiles holder for `bins` slabs and up to nmax disks; NULL if bins < 1,
 * nmax < 1 or out of memory. */
gf_profiles *gf_profiles_new(int bins, int nmax);
/* Free a profiles holder (NULL is fine); returns NULL. */
gf_profiles *gf_profiles_free(gf_profiles *p);
/* Fill ret (ret->bins slabs) from one configuration: psi6 of every disk,
 * crystalline flags, and per slab count, density, u, du/dy, T and
 * crystalline fraction; global fraction and psi6.  -EINVAL if n > nmax of ws
 * or of ret, n < 1, sigma not positive and finite, or gamma not finite. */
int gf_crystal_profiles(gf_structure_workspace *ws, const double *xy, const double *v, int n,
			double sigma, double off, double gamma, gf_profiles *ret);
/* Classify the configuration behind p (last gf_crystal_profiles call) as
 * FLUID, ORDERING or CRYSTAL (rules above); of several qualifying bands the
 * widest (then the lowest) is reported, with its orientation, order, area
 * fraction and plug velocity (gf_crystal; NAN unless CRYSTAL).  -EINVAL if p holds no data or
 * p->n exceeds the workspace. */
int gf_crystal_status(gf_structure_workspace *ws, const gf_profiles *p, gf_crystal *ret);

/* Kinetic theory of the paper's appendix, g_c = Henderson's
 * (1 - 7nu/16)/(1 - nu)^2: T* = f_mu(nu)/f_D(nu, e).  +INFINITY at e = 1, NAN
 * if nu is outside (0, 1) or e outside [0, 1]. */
double gf_theory_temperature(double nu, double e);
/* Collision-angle distribution C(theta; nu, e) of the appendix (eq.
 * eqn_colang1) at the bin centres (b + 1/2) pi/bins of [0, pi), normalized
 * so that sum_b c[b] pi/bins = 1.  -EINVAL for nu outside (0, 1), e outside
 * [0, 1] or bins < 1. */
int gf_ctheta_theory(double nu, double e, int bins, double *c);

#ifdef __cplusplus
}
#endif
#endif
