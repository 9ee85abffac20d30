/* structure_profiles.c - what follows from per-disk psi6 and positions: psi6 summaries, the lattice
 * orientation, y-profiles and the crystal status of one configuration; the C(theta) theory. */
/*
 * Crystalline disk: |psi6| > 0.7 and at least 6 such neighbours.  A disk
 * inside a triangular crystal has its full first shell of 6; in a dense
 * fluid many disks have 4 or 5 neighbours within 1.5 sigma, and with 5 of
 * them |psi6| exceeds 0.7 often (5 bonds spread over about 2 pi/5 each
 * already give a large sum of exp(6 i theta)), so "at least 5" made an
 * equilibrium hard-disk fluid at nu = 0.6 read 22-25 % crystalline and
 * ORDERING; with 6 it reads about 10 % (tests/structure).
 *
 * Theory (appendix of Alam & Luding 2003): with s = sin(theta) cos(theta) and
 * a = sqrt(f_D/f_mu) = 1/sqrt(T*),
 *   g(theta) = erfc(s a/sqrt 2),  C ~ [exp(-s^2 a^2/2) - g(theta) s a] g(theta).
 * C has period pi in theta, so its restriction to [0, pi) is the fold of the
 * [0, 2 pi) function.  The bracket is exp(-w^2) - sqrt(2) w erfc(w), w = s a/sqrt 2,
 * positive for all w (it tends to (1 - sqrt(2/pi)) exp(-w^2) as w -> inf), so
 * the clamp at 0 below never acts in exact arithmetic; it guards round-off.
 *
 * The pair search and psi6 itself are structure.c's.
 */
#include <errno.h>
#include <math.h>
#include <stdlib.h>

#include <gsl/gsl_sf_erf.h>

#include "granflow/structure.h"
#include "structure_impl.h"

int gf_psi6_summary(const double *re, const double *im, int n, double *ret_global,
		    double *ret_mean_abs)
{
	double sr = 0, si = 0, sa = 0;

	if (!re || !im || n < 1)
		return -EINVAL;
	for (int i = 0; i < n; i++) {
		sr += re[i];
		si += im[i];
		sa += hypot(re[i], im[i]);
	}
	if (ret_global)
		*ret_global = hypot(sr, si) / n;
	if (ret_mean_abs)
		*ret_mean_abs = sa / n;
	return 0;
}

double gf_fold60(double deg)
{
	double f = deg - 60.0 * floor(deg / 60.0); /* [0, 60], 60 only by round-off */

	return f > 30.0 ? f - 60.0 : f;
}

/* arg(S)/6 folded, and |S|/used, for S = sr + i si summed over `used` disks. */
static int orientation_of(double sr, double si, int used, double *ret_deg, double *ret_order)
{
	if (used == 0 || (sr == 0.0 && si == 0.0))
		return -ENODATA;
	*ret_deg = gf_fold60(atan2(si, sr) * (180.0 / M_PI) / 6.0);
	if (ret_order)
		*ret_order = hypot(sr, si) / used;
	return 0;
}

/* Bond directions of a triangular lattice lie at phi + k 60 degrees, and
 * exp(6 i theta) is the same for all of them, so the mean psi6 of lattice
 * disks is |psi6| exp(6 i phi): its phase over 6 recovers phi modulo 60.
 * The sum over disks weighs each disk once; noise that turns bonds either
 * way averages out in S rather than in the angles, so no circular-mean
 * wrap-around can bias it. */
int gf_bond_orientation(const double *re, const double *im, const unsigned char *mask, int n,
			double *ret_deg, double *ret_order)
{
	double sr = 0, si = 0;
	int used = 0;

	if (!re || !im || !ret_deg || n < 1)
		return -EINVAL;
	for (int i = 0; i < n; i++)
		if (!mask || mask[i]) {
			sr += re[i];
			si += im[i];
			used++;
		}
	return orientation_of(sr, si, used, ret_deg, ret_order);
}

/* ---------------------------------------------------------------- profiles */

gf_profiles *gf_profiles_new(int bins, int nmax)
{
	gf_profiles *p;
	double *blk;

	if (bins < 1 || nmax < 1)
		return NULL;
	p = calloc(1, sizeof(*p));
	if (!p)
		return NULL;
	p->bins = bins;
	p->nmax = nmax;
	blk = calloc((size_t)6 * (size_t)bins, sizeof(double));
	p->disk_bin = malloc((size_t)nmax * sizeof(int));
	p->disk_cryst = malloc((size_t)nmax);
	p->disk_x = malloc((size_t)nmax * sizeof(double));
	p->disk_y = malloc((size_t)nmax * sizeof(double));
	p->disk_vx = malloc((size_t)nmax * sizeof(double));
	p->disk_psi = malloc((size_t)nmax * 2 * sizeof(double));
	if (!blk || !p->disk_bin || !p->disk_cryst || !p->disk_x || !p->disk_y || !p->disk_vx ||
	    !p->disk_psi) {
		free(blk);
		return gf_profiles_free(p);
	}
	p->count = blk;
	p->density = blk + bins;
	p->u = blk + 2 * bins;
	p->shear = blk + 3 * bins;
	p->T = blk + 4 * bins;
	p->cryst = blk + 5 * bins;
	return p;
}

gf_profiles *gf_profiles_free(gf_profiles *p)
{
	if (!p)
		return NULL;
	free(p->count); /* the block of all per-bin arrays */
	free(p->disk_bin);
	free(p->disk_cryst);
	free(p->disk_x);
	free(p->disk_y);
	free(p->disk_vx);
	free(p->disk_psi);
	free(p);
	return NULL;
}

int gf_crystal_profiles(gf_structure_workspace *ws, const double *xy, const double *v, int n,
			double sigma, double off, double gamma, gf_profiles *ret)
{
	int bins;
	double gs, slab, area, ncr = 0;
	double *vy; /* mean vy per bin, kept in T until the second pass */

	if (!ws || !xy || !v || !ret || n < 1 || n > ws->nmax || n > ret->nmax ||
	    !(sigma > 0 && isfinite(sigma)) || !isfinite(off) || !isfinite(gamma))
		return -EINVAL;
	bins = ret->bins;
	gs = gamma != 0.0 ? fabs(gamma) : 1.0;
	slab = 1.0 / bins;
	area = M_PI * sigma * sigma / 4.0;
	structure_psi6_into(ws, xy, n, sigma, off, ws->re, ws->im, ws->nn);

	vy = ret->T;
	for (int b = 0; b < bins; b++)
		ret->count[b] = ret->u[b] = vy[b] = ret->cryst[b] = 0.0;
	for (int i = 0; i < n; i++) {
		int b = cell_of(xy[2 * i + 1], bins);
		int c = ws->nn[i] >= GF_CRYSTAL_NEIGH &&
			hypot(ws->re[i], ws->im[i]) > GF_CRYSTAL_PSI6;
		ret->disk_bin[i] = b;
		ret->disk_cryst[i] = (unsigned char)c;
		ret->disk_x[i] = xy[2 * i];
		ret->disk_y[i] = xy[2 * i + 1];
		ret->disk_vx[i] = v[2 * i];
		ret->disk_psi[2 * i] = ws->re[i];
		ret->disk_psi[2 * i + 1] = ws->im[i];
		ret->count[b] += 1.0;
		ret->u[b] += v[2 * i];
		vy[b] += v[2 * i + 1];
		ret->cryst[b] += c;
		ncr += c;
	}
	for (int b = 0; b < bins; b++) {
		double k = ret->count[b];
		ret->density[b] = k * area / slab;
		if (k > 0) {
			ret->u[b] /= k;
			vy[b] /= k;
			ret->cryst[b] /= k;
		} else {
			ret->u[b] = vy[b] = ret->cryst[b] = NAN;
		}
	}
	/* Second pass: fluctuations about each bin's mean velocity.  shear[]
	 * holds the sums until it is filled below. */
	for (int b = 0; b < bins; b++)
		ret->shear[b] = 0.0;
	for (int i = 0; i < n; i++) {
		int b = ret->disk_bin[i];
		double cx = v[2 * i] - ret->u[b], cy = v[2 * i + 1] - vy[b];
		ret->shear[b] += cx * cx + cy * cy;
	}
	for (int b = 0; b < bins; b++)
		ret->T[b] = ret->count[b] > 0 ?
			ret->shear[b] / ret->count[b] / (2.0 * sigma * sigma * gs * gs) : NAN;
	/* du/dy: central difference; across y = +1/2 the image slab moves with +gamma. */
	for (int b = 0; b < bins; b++) {
		/* With one or two bins this degenerates to the mean rate gamma. */
		double up = b + 1 < bins ? ret->u[b + 1] : ret->u[0] + gamma;
		double dn = b > 0 ? ret->u[b - 1] : ret->u[bins - 1] - gamma;
		ret->shear[b] = (up - dn) / (2.0 * slab);
	}
	ret->n = n;
	ret->sigma = sigma;
	ret->gamma = gamma;
	ret->cryst_global = ncr / n;
	gf_psi6_summary(ws->re, ws->im, n, &ret->psi6_global, &ret->psi6_mean_abs);
	return 0;
}

/* Does the band of bins [first, first + len) (periodic) hold crystalline
 * disks that leave no gap wider than 3 sigma in x (periodic)?  Buckets of
 * width 1/K <= 3 sigma keep the smallest and largest x; gaps inside a bucket
 * are below 3 sigma, so only gaps between occupied buckets matter.  With
 * m < K = ceil(1/(3 sigma)) disks the widest gap is at least 1/m > 3 sigma
 * (pigeonhole), so the test needs only K <= m <= nmax buckets. */
static int band_spans(gf_structure_workspace *ws, const gf_profiles *p, int first, int len)
{
	double gap = 3.0 * p->sigma, prev_max = NAN, first_min = NAN;
	long kk = (long)ceil(1.0 / gap);
	int K, m = 0;

	for (int i = 0; i < p->n; i++)
		if (p->disk_cryst[i] && imod(p->disk_bin[i] - first, p->bins) < len)
			m++;
	if (m == 0 || kk < 1 || (long)m < kk)
		return 0;
	K = (int)kk;
	for (int k = 0; k < K; k++) {
		ws->bmin[k] = INFINITY;
		ws->bmax[k] = -INFINITY;
	}
	for (int i = 0; i < p->n; i++) {
		if (!p->disk_cryst[i] || imod(p->disk_bin[i] - first, p->bins) >= len)
			continue;
		double x = p->disk_x[i];
		int k = cell_of(x, K);
		if (x < ws->bmin[k])
			ws->bmin[k] = x;
		if (x > ws->bmax[k])
			ws->bmax[k] = x;
	}
	for (int k = 0; k < K; k++) {
		if (ws->bmin[k] > ws->bmax[k])
			continue;
		if (isnan(first_min))
			first_min = ws->bmin[k];
		else if (ws->bmin[k] - prev_max > gap)
			return 0;
		prev_max = ws->bmax[k];
	}
	return first_min + 1.0 - prev_max <= gap; /* the gap across x = +-1/2 */
}

/* du/dy across the upper face of bin b (between b and b + 1), the image
 * slab above y = +1/2 moving with +gamma; NAN if either bin is empty. */
static double face_shear(const gf_profiles *p, int b)
{
	int bins = p->bins;
	double up = b + 1 < bins ? p->u[b + 1] : p->u[0] + p->gamma;

	return (up - p->u[b]) * bins;
}

/* A crystal band (structure.h): a core, a periodic run of at least
 * GF_BAND_CORE_MIN bins each > 0.5 crystalline with a central difference below
 * 0.25 gamma (both faces together quiet), extended by the neighbouring bin
 * on either side that is > 0.5 crystalline and whose face to the core is
 * quiet (the one-sided difference: an edge bin's other face is the fluid's);
 * at least 2 bins in all, with no gap in x (band_spans).  The widest band,
 * then the lowest first bin, in *ret_first, *ret_len; 0 bins if none. */
static void band_search(gf_structure_workspace *ws, const gf_profiles *p, double thr,
			int *ret_first, int *ret_len)
{
	int bins = p->bins, all = 1, start, best_first = -1, best_len = 0;

#define CORE(b) (p->cryst[b] > 0.5 && fabs(p->shear[b]) < thr)
	for (int b = 0; b < bins; b++)
		if (!CORE(b))
			all = 0;
	if (all) {
		if (bins >= 2 && band_spans(ws, p, 0, bins)) {
			best_first = 0;
			best_len = bins;
		}
		*ret_first = best_first;
		*ret_len = best_len;
		return;
	}
	/* Start just after a non-core bin so no run is split by the wrap. */
	start = 0;
	while (CORE(start))
		start++;
	for (int q = 1; q <= bins; q++) {
		int b = (start + q) % bins, len = 0, first, lo, hi;
		if (!CORE(b) || CORE((b + bins - 1) % bins))
			continue;
		while (CORE((b + len) % bins))
			len++;
		if (len < GF_BAND_CORE_MIN)
			continue;
		first = b;
		lo = (b + bins - 1) % bins;
		hi = (b + len) % bins;
		if (p->cryst[lo] > 0.5 && fabs(face_shear(p, lo)) < thr) {
			first = lo;
			len++;
		}
		if (hi != first && p->cryst[hi] > 0.5 &&
		    fabs(face_shear(p, (hi + bins - 1) % bins)) < thr)
			len++;
		if (len >= 2 && (len > best_len || (len == best_len && first < best_first)) &&
		    band_spans(ws, p, first, len)) {
			best_first = first;
			best_len = len;
		}
	}
#undef CORE
	*ret_first = best_first;
	*ret_len = best_len;
}

/* Orientation, order, area fraction and plug velocity of the band
 * r->first_bin, r->band_bins, r->centre (structure.h).  A disk of the band
 * at y is taken in its image at y' = centre + wrap1(y - centre), k = y' - y
 * boxes up, where it moves with vx + k gamma: a band across y = +-1/2 is
 * then one plug, not two halves a shear rate apart. */
static void band_properties(const gf_profiles *p, gf_crystal *r)
{
	double sr = 0, si = 0, su = 0, gs = p->gamma != 0.0 ? fabs(p->gamma) : 1.0;
	int nc = 0, nd = 0;

	for (int i = 0; i < p->n; i++) {
		if (imod(p->disk_bin[i] - r->first_bin, p->bins) >= r->band_bins)
			continue;
		double y = p->disk_y[i], k = round(r->centre + wrap1(y - r->centre) - y);
		su += p->disk_vx[i] + k * p->gamma;
		nd++;
		if (p->disk_cryst[i]) {
			sr += p->disk_psi[2 * i];
			si += p->disk_psi[2 * i + 1];
			nc++;
		}
	}
	r->area_fraction = nd * (M_PI * p->sigma * p->sigma / 4.0) / r->width;
	r->plug_velocity = nd > 0 ? su / nd / gs : NAN;
	/* band_spans found crystalline disks in the band, so nc > 0 */
	if (orientation_of(sr, si, nc, &r->orientation, &r->order) < 0)
		r->orientation = r->order = NAN;
}

int gf_crystal_status(gf_structure_workspace *ws, const gf_profiles *p, gf_crystal *ret)
{
	int bins, best_first = -1, best_len = 0, any_bin = 0;
	double gs;
	gf_crystal r;

	if (!ws || !p || !ret || p->n < 1 || p->n > ws->nmax || !(p->sigma > 0))
		return -EINVAL;
	bins = p->bins;
	gs = p->gamma != 0.0 ? fabs(p->gamma) : 1.0;
	for (int b = 0; b < bins; b++)
		if (p->cryst[b] > 0.5)
			any_bin = 1;
	band_search(ws, p, 0.25 * gs, &best_first, &best_len);
	r.fraction = p->cryst_global;
	r.psi6_global = p->psi6_global;
	if (best_len > 0) {
		r.state = GF_CRYSTAL_CRYSTAL;
		r.band_bins = best_len;
		r.first_bin = best_first;
		r.width = (double)best_len / bins;
		r.centre = best_len == bins ? 0.0 :
			wrap1(-0.5 + (double)best_first / bins + 0.5 * r.width);
		band_properties(p, &r);
	} else {
		r.state = (p->cryst_global > 0.2 || any_bin) ? GF_CRYSTAL_ORDERING : GF_CRYSTAL_FLUID;
		r.band_bins = 0;
		r.first_bin = -1;
		r.width = 0.0;
		r.centre = NAN;
		r.orientation = r.order = r.area_fraction = r.plug_velocity = NAN;
	}
	*ret = r;
	return 0;
}

/* ---------------------------------------------------------------- theory */

static double theory_gc(double nu)
{
	return (1.0 - 7.0 * nu / 16.0) / ((1.0 - nu) * (1.0 - nu));
}

static double theory_fmu(double nu)
{
	double ng = nu * theory_gc(nu);
	return sqrt(M_PI) * nu / 8.0 * (1.0 / ng + 2.0 + ng * (1.0 + 8.0 / M_PI));
}

static double theory_fd(double nu, double e)
{
	return 4.0 / sqrt(M_PI) * (1.0 - e * e) * nu * nu * theory_gc(nu);
}

double gf_theory_temperature(double nu, double e)
{
	double fd;

	if (!(nu > 0 && nu < 1) || !(e >= 0 && e <= 1))
		return NAN;
	fd = theory_fd(nu, e);
	return fd > 0 ? theory_fmu(nu) / fd : INFINITY;
}

int gf_ctheta_theory(double nu, double e, int bins, double *c)
{
	double a, sum = 0.0, dth;

	if (!c || bins < 1 || !(nu > 0 && nu < 1) || !(e >= 0 && e <= 1))
		return -EINVAL;
	a = sqrt(theory_fd(nu, e) / theory_fmu(nu)); /* 1/sqrt(T*) */
	dth = M_PI / bins;
	for (int b = 0; b < bins; b++) {
		double th = (b + 0.5) * dth, s = sin(th) * cos(th) * a;
		double g = gsl_sf_erfc(s / M_SQRT2);
		double v = (exp(-0.5 * s * s) - g * s) * g;
		c[b] = v > 0 ? v : 0.0; /* never negative in exact arithmetic (head of file) */
		sum += c[b] * dth;
	}
	if (!(sum > 0) || !isfinite(sum)) /* unreachable: C > 0 at theta = 3 pi/4 */
		return -EINVAL;
	for (int b = 0; b < bins; b++)
		c[b] /= sum;
	return 0;
}
