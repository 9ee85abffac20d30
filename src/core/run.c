/* run.c - the run driver: phases, sampling, block averages and the report.
 *
 * A run equilibrates for scene.equilibrate collisions per disk (T(t) and
 * gamma_cal(t) are sampled all along), then measures in elementary blocks
 * of BLOCK_PER_DISK collisions per disk: each block holds the time
 * integrals and collision sums of every observable the scene lists, and
 * every reported average is a function of block sums, with its error from
 * gf_blocks (jackknife + blocking).  Pure computation: the caller passes
 * the wall clock in and does all I/O.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "granflow/granflow.h"
#include "branch.h"
#include "granflow/stats.h"
#include "engine_impl.h"
#include "granflow/scene_keys.h"
#include "granflow/structure.h"
#include "state_impl.h"

#define BLOCK_CAP 512
/* collisions per disk between structure samples (g(r), psi6, crystal status):
 * one g(r) sample costs about 80 pair distances per disk, so sampling more
 * often would cost more than the dynamics; configurations this far apart
 * are still strongly correlated, so little is lost */
#define STRUCT_PER_DISK 5

/* Summed variables of one block. */
enum { V_DUR, V_KXX, V_KXY, V_KYY, V_CXX, V_CXY, V_CYY, V_DISS, V_NCOLL, V_TH, V_NUP,
       V_NG, V_G, V_NS, V_PSI, V_CRY,
       /* the box's longest shear mode (k = 2 pi / L): samples, the cos and sin
	* amplitudes of the peculiar u_x(y) / (gamma L) and their squares' sum */
       V_NM, V_MC, V_MS, V_ME, V_COUNT };

struct gf_run {
	gf_scene scene;
	gf_engine *eng;
	int phase;
	int n;
	double sigma, gs;          /* gs: shear rate used for scaling (1 without shear) */
	uint64_t eq_end;           /* collision count where measuring starts */
	uint64_t meas_target;      /* measured collisions wanted; 0 = open-ended */
	uint64_t meas_start;
	uint64_t block_len;        /* collisions per elementary block */
	uint64_t next_block;       /* collision count where the current block ends */
	uint64_t next_sample;
	gf_blocks *blk, *wall;
	double block_g[2];         /* gamma_cal samples in the current block: count, sum */
	double block_m[4];         /* shear-mode samples in the current block (V_NM..V_ME) */
	double wall_mark;          /* wall clock at the last block end */
	int wall_started;
	int targets_met;
	gf_series series[GF_SERIES_COUNT];
	double *xy, *v;            /* scratch for gamma_cal */
	double *bin_v, *bin_n, *bin_y;
	/* structure (pair_distribution, crystal): sampled every STRUCT_PER_DISK N collisions */
	gf_structure_workspace *ws;
	gf_profiles *prof;
	uint64_t next_struct;
	uint64_t *gr_tmp;          /* one sample's histogram */
	double *gr_pending;        /* gr_bins counts + samples, current block */
	double *gr_norm;           /* g_k = counts_k * gr_norm[k] / samples */
	double *gr_scratch;        /* gr_bins, for the contact value */
	gf_blocks *gr_blk;         /* gr_bins + 1 */
	gf_blocks *ang_blk;        /* angle_bins + 1 (counts, total) */
	uint64_t *ang_prev;        /* engine histogram at the last block close */
	double *ang_buf;           /* angle_bins + 1 scratch */
	double *prof_sum;          /* 5 x profile_bins sums over measured samples */
	double prof_n;
	double block_s[3];         /* structure samples in the block: count, psi6, crystalline */
	gf_crystal_report crys;
	int have_crys;
	uint64_t scene_hash;       /* scene_hash(&scene): a loaded state must carry the same */
};

static uint64_t scene_hash(const gf_scene *s);

static inline int wants(const gf_run *r, unsigned obs) { return (r->scene.observables & obs) != 0; }

const char *gf_phase_name(int phase)
{
	switch (phase) {
	case GF_PHASE_EQUILIBRATING: return "equilibrating";
	case GF_PHASE_MEASURING: return "measuring";
	case GF_PHASE_DONE: return "done";
	default: return "failed";
	}
}

/* ------------------------------------------------------------ series */

static int series_init(gf_series *s, int64_t every)
{
	memset(s, 0, sizeof(*s));
	s->cap = 1024;
	s->every = every;
	s->hash = FNV_INIT;
	s->step = malloc(sizeof(*s->step) * (size_t)s->cap);
	s->time = malloc(sizeof(*s->time) * (size_t)s->cap);
	s->value = malloc(sizeof(*s->value) * (size_t)s->cap);
	return s->step && s->time && s->value ? 0 : -ENOMEM;
}

static void series_done(gf_series *s)
{
	free(s->step);
	free(s->time);
	free(s->value);
	memset(s, 0, sizeof(*s));
}

/* Room for cap points: 0 or -ENOMEM (s unchanged). */
static int series_reserve(gf_series *s, int64_t cap)
{
	if (cap <= s->cap)
		return 0;
	uint64_t *a = realloc(s->step, sizeof(*a) * (size_t)cap);
	if (a) s->step = a;
	double *b = realloc(s->time, sizeof(*b) * (size_t)cap);
	if (b) s->time = b;
	double *d = realloc(s->value, sizeof(*d) * (size_t)cap);
	if (d) s->value = d;
	if (!a || !b || !d)
		return -ENOMEM;
	s->cap = cap;
	return 0;
}

/* Forget the oldest k points held (the caller has stored them). */
static void series_drop(gf_series *s, int64_t k)
{
	if (k <= 0)
		return;
	s->n -= k;
	memmove(s->step, s->step + k, sizeof(*s->step) * (size_t)s->n);
	memmove(s->time, s->time + k, sizeof(*s->time) * (size_t)s->n);
	memmove(s->value, s->value + k, sizeof(*s->value) * (size_t)s->n);
}

/* Append a point.  Points the caller has stored (gf_run_series_stored)
 * are forgotten but for the last GF_SERIES_TAIL; the others are kept, so
 * without a store the whole series stays in memory. */
static void series_push(gf_series *s, uint64_t step, double t, double v)
{
	s->hash = fnv1a(s->hash, &step, sizeof(step));
	s->hash = fnv1a(s->hash, &t, sizeof(t));
	s->hash = fnv1a(s->hash, &v, sizeof(v));
	s->count++;
	s->last_step = step;
	s->last_time = t;
	s->last_value = v;
	if (s->n == s->cap) {
		int64_t first = s->count - 1 - s->n, drop = s->stored - first;
		if (drop > s->n - GF_SERIES_TAIL)
			drop = s->n - GF_SERIES_TAIL;
		if (drop >= s->n / 4)
			series_drop(s, drop);
		else if (series_reserve(s, 2 * s->cap) < 0)
			series_drop(s, 1);   /* out of memory: lose the oldest point held */
	}
	s->step[s->n] = step;
	s->time[s->n] = t;
	s->value[s->n] = v;
	s->n++;
}

/* ----------------------------------------------------- instantaneous */

static double inst_temperature(const gf_run *r)
{
	double s[3];
	gf_engine_kinetic(r->eng, s);
	return (s[0] + s[2]) / (2.0 * r->n * r->sigma * r->sigma * r->gs * r->gs);
}

/* Slope of the mean streamwise velocity over profile_bins bins across y. */
static double inst_gamma_cal(gf_run *r)
{
	int nb = r->scene.profile_bins;
	gf_engine_state(r->eng, r->xy, r->v);
	memset(r->bin_v, 0, sizeof(*r->bin_v) * (size_t)nb);
	memset(r->bin_n, 0, sizeof(*r->bin_n) * (size_t)nb);
	memset(r->bin_y, 0, sizeof(*r->bin_y) * (size_t)nb);
	for (int i = 0; i < r->n; i++) {
		int b = (int)((r->xy[2 * i + 1] + 0.5) * nb);
		if (b < 0) b = 0;
		if (b >= nb) b = nb - 1;
		r->bin_v[b] += r->v[2 * i];
		r->bin_y[b] += r->xy[2 * i + 1];
		r->bin_n[b] += 1.0;
	}
	double sw = 0, sy = 0, su = 0, syy = 0, syu = 0;
	for (int b = 0; b < nb; b++) {
		if (r->bin_n[b] == 0)
			continue;
		/* the bin's mean position, not its centre: no bias from uneven filling */
		double y = r->bin_y[b] / r->bin_n[b], u = r->bin_v[b] / r->bin_n[b];
		sw += 1; sy += y; su += u; syy += y * y; syu += y * u;
	}
	double den = sw * syy - sy * sy;
	if (sw < 2 || den <= 0)
		return NAN;
	return (sw * syu - sy * su) / den / r->gs;
}

/* Amplitudes of the k = 2 pi / L mode of the peculiar streamwise velocity
 * u_x = v_x - gamma y (positions and velocities as inst_gamma_cal left
 * them in r->xy, r->v), in units of gamma L, added to the block's sums. */
static void mode_sample(gf_run *r)
{
	double c = 0, s = 0, k = 2.0 * M_PI;
	for (int i = 0; i < r->n; i++) {
		double y = r->xy[2 * i + 1], u = r->v[2 * i] - r->gs * y;
		c += u * cos(k * y);
		s += u * sin(k * y);
	}
	c *= 2.0 / (r->n * r->gs);
	s *= 2.0 / (r->n * r->gs);
	r->block_m[0] += 1;
	r->block_m[1] += c;
	r->block_m[2] += s;
	r->block_m[3] += c * c + s * s;
}

static void sample(gf_run *r)
{
	uint64_t c = gf_engine_collisions(r->eng);
	double t = gf_engine_time(r->eng);
	if (r->scene.observables & (GF_OBS_TEMPERATURE | GF_OBS_STRESS))
		series_push(&r->series[GF_SERIES_T], c, t * r->gs, inst_temperature(r));
	if (r->scene.observables & GF_OBS_SHEAR_RATE) {
		double g = inst_gamma_cal(r);
		series_push(&r->series[GF_SERIES_GAMMA_CAL], c, t * r->gs, g);
		if (r->phase == GF_PHASE_MEASURING && isfinite(g)) {
			r->block_g[0] += 1;
			r->block_g[1] += g;
		}
		if (r->phase == GF_PHASE_MEASURING && r->scene.shear_rate > 0)
			mode_sample(r);
	}
}

const char *gf_crystal_state_name(int state)
{
	switch (state) {
	case GF_CRYSTAL_FLUID: return "fluid";
	case GF_CRYSTAL_ORDERING: return "ordering";
	case GF_CRYSTAL_CRYSTAL: return "crystal";
	default: return "unknown";
	}
}

/* The onset of the current crystal episode (gf_crystal_report) after a
 * sample at time t; `had` is 0 before the first sample. */
static void crystal_onset(gf_crystal_report *c, int had, double t, int crystal)
{
	if (!had)
		c->onset = c->last_crystal = NAN;
	if (crystal) {
		if (!(t - c->last_crystal <= GF_CRYSTAL_GAP)) /* none open (NAN too) */
			c->onset = t;
		c->last_crystal = t;
	} else if (!(t - c->last_crystal <= GF_CRYSTAL_GAP)) {
		c->onset = NAN;
	}
}

/* g(r) and the crystal status from the synchronous state. */
static void structure_sample(gf_run *r)
{
	gf_engine *e = r->eng;
	double off = gf_engine_le_offset(e), t = gf_engine_time(e) * r->gs;
	uint64_t c = gf_engine_collisions(e);
	int measuring = r->phase == GF_PHASE_MEASURING;
	gf_engine_state(e, r->xy, r->v);
	if (wants(r, GF_OBS_CRYSTAL) &&
	    gf_crystal_profiles(r->ws, r->xy, r->v, r->n, r->sigma, off, r->scene.shear_rate, r->prof) == 0) {
		gf_crystal cs;
		if (gf_crystal_status(r->ws, r->prof, &cs) == 0) {
			if (!r->have_crys || (int)cs.state != r->crys.state)
				r->crys.since = t;
			crystal_onset(&r->crys, r->have_crys, t, cs.state == GF_CRYSTAL_CRYSTAL);
			r->crys.orientation = cs.orientation;
			r->crys.band_area_fraction = cs.area_fraction;
			r->crys.plug_velocity = cs.plug_velocity;
			r->crys.state = (int)cs.state;
			r->crys.fraction = cs.fraction;
			r->crys.psi6 = cs.psi6_global;
			r->crys.centre = cs.centre;
			r->crys.width = cs.width;
			r->crys.time = t;
			r->have_crys = 1;
			series_push(&r->series[GF_SERIES_CRYSTAL_STATE], c, t, (double)cs.state);
			series_push(&r->series[GF_SERIES_CRYSTAL_FRACTION], c, t, cs.fraction);
			series_push(&r->series[GF_SERIES_BAND_CENTRE], c, t, cs.centre);
			series_push(&r->series[GF_SERIES_BAND_WIDTH], c, t, cs.width);
			series_push(&r->series[GF_SERIES_PSI6], c, t, cs.psi6_global);
		}
		if (measuring) {
			int nb = r->scene.profile_bins;
			const gf_profiles *p = r->prof;
			const double *col[5] = { p->density, p->u, p->shear, p->T, p->cryst };
			for (int q = 0; q < 5; q++)
				for (int b = 0; b < nb; b++)
					r->prof_sum[q * nb + b] += isfinite(col[q][b]) ? col[q][b] : 0.0;
			r->prof_n += 1;
			r->block_s[0] += 1;
			r->block_s[1] += p->psi6_global;
			r->block_s[2] += p->cryst_global;
		}
	}
	if (wants(r, GF_OBS_PAIR_DISTRIBUTION) && measuring) {
		int nb = r->scene.gr_bins;
		memset(r->gr_tmp, 0, sizeof(*r->gr_tmp) * (size_t)nb);
		if (gf_gr_accumulate(r->ws, r->xy, r->n, r->sigma, off, r->scene.gr_rmax, nb, r->gr_tmp) == 0) {
			for (int b = 0; b < nb; b++)
				r->gr_pending[b] += (double)r->gr_tmp[b];
			r->gr_pending[nb] += 1;
		}
	}
}

/* ------------------------------------------------------ derived values */

typedef struct avg_ctx { const gf_run *r; int which; } avg_ctx;

/* Value of average `which` from block sums s (paper units). */
static double avg_value(const gf_run *r, int which, const double *s)
{
	double dur = s[V_DUR], g = r->gs, N = r->n, s2 = r->sigma * r->sigma;
	double ps = M_PI / (4.0 * g * g) / dur;   /* raw sum -> rho_p sigma^2 gamma^2 units, A = 1 */
	double kxx = s[V_KXX] * ps, kxy = s[V_KXY] * ps, kyy = s[V_KYY] * ps;
	double cxx = s[V_CXX] * ps, cxy = s[V_CXY] * ps, cyy = s[V_CYY] * ps;
	double T = (s[V_KXX] + s[V_KYY]) / dur / (2.0 * N * s2 * g * g);
	double pxx = kxx + cxx, pyy = kyy + cyy, pxy = kxy + cxy;
	double p = 0.5 * (pxx + pyy);
	double mu = -pxy;
	double D = s[V_DISS] / dur * M_PI / (4.0 * g * g * g);
	switch (which) {
	case GF_AVG_T: return T;
	case GF_AVG_GAMMA_CAL: return s[V_G] / s[V_NG];
	case GF_AVG_P: return p;
	case GF_AVG_MU: return mu;
	case GF_AVG_N1: return (pxx - pyy) / p;
	case GF_AVG_N1_K: return (kxx - kyy) / p;
	case GF_AVG_N1_C: return (cxx - cyy) / p;
	case GF_AVG_F_P: return p / T;
	case GF_AVG_F_MU: return mu / sqrt(T);
	case GF_AVG_Z: return p / T / r->scene.area_fraction;
	case GF_AVG_THETA_AV: return s[V_TH] / s[V_NUP] * 180.0 / M_PI;
	case GF_AVG_P_K_XX: return kxx;
	case GF_AVG_P_K_XY: return kxy;
	case GF_AVG_P_K_YY: return kyy;
	case GF_AVG_P_C_XX: return cxx;
	case GF_AVG_P_C_XY: return cxy;
	case GF_AVG_P_C_YY: return cyy;
	case GF_AVG_DISSIPATION: return D;
	case GF_AVG_SHEAR_WORK: return mu;
	case GF_AVG_F_D: return D / pow(T, 1.5);
	case GF_AVG_COLL_FREQ: return 2.0 * s[V_NCOLL] / (N * dur) / g;
	case GF_AVG_PSI6: return s[V_PSI] / s[V_NS];
	case GF_AVG_CRYSTALLINE: return s[V_CRY] / s[V_NS];
	}
	return NAN;
}

static double avg_fn(const double *sums, void *ctx)
{
	const avg_ctx *c = ctx;
	return avg_value(c->r, c->which, sums);
}

/* g(sigma+) from summed g(r) histograms (counts..., samples). */
static double gcontact_fn(const double *sums, void *ctx)
{
	gf_run *r = ctx;
	int nb = r->scene.gr_bins;
	double samples = sums[nb];
	for (int b = 0; b < nb; b++)
		r->gr_scratch[b] = sums[b] * r->gr_norm[b] / samples;
	double gc;
	if (gf_gr_contact(r->gr_scratch, nb, r->scene.gr_rmax, 0.1, &gc) < 0)
		return NAN;
	return gc;
}

typedef struct bin_ctx { const gf_run *r; int which, bin; } bin_ctx;

/* One bin of a histogram, on gf_run_hist's two-variable copy of the
 * blocks: sums[0] the bin's count, sums[1] the normaliser. */
static double bin_fn(const double *sums, void *ctx)
{
	const bin_ctx *c = ctx;
	if (c->which == GF_HIST_GR)
		return sums[0] * c->r->gr_norm[c->bin] / sums[1];
	int nb = c->r->scene.angle_bins;
	return sums[0] / sums[1] / (M_PI / nb);
}

/* What the slow-mode guards (below, before targets_reached) need for one range. */
typedef struct guard { gf_estimate t; double mode_tau; int have_t, covered, mode_ok; } guard;
/* The slow variables of the main blocks (the box's shear mode), on the stack. */
typedef struct slow_spec { avg_ctx c[3]; void *p[3]; gf_slow s; } slow_spec;
static const gf_slow *slow_init(const gf_run *r, slow_spec *sp);
static void guard_range(const gf_run *r, uint64_t upto, guard *g);
static void slow_guard(gf_estimate *e, int k, const guard *g);
static double prefix_sum(const gf_blocks *b, int m, int v);
static int avg_estimate(const gf_run *r, int k, uint64_t upto, gf_estimate *e);

int gf_run_hist_bins(const gf_run *r, int which)
{
	switch (which) {
	case GF_HIST_GR: return r->gr_blk ? r->scene.gr_bins : 0;
	case GF_HIST_CTHETA: case GF_HIST_CTHETA_THEORY: return r->ang_blk ? r->scene.angle_bins : 0;
	}
	return 0;
}

int gf_run_hist(const gf_run *r, int which, double *x, double *value, double *err)
{
	int nb = gf_run_hist_bins(r, which);
	if (nb == 0)
		return -ENODATA;
	double range = which == GF_HIST_GR ? r->scene.gr_rmax : M_PI;
	for (int b = 0; b < nb; b++) {
		x[b] = (b + 0.5) * range / nb;
		value[b] = err[b] = NAN;
	}
	if (which == GF_HIST_CTHETA_THEORY) {
		gf_ctheta_theory(r->scene.area_fraction, r->scene.restitution, nb, value);
		for (int b = 0; b < nb; b++)
			err[b] = 0.0;
		return 0;
	}
	const gf_blocks *k = which == GF_HIST_GR ? r->gr_blk : r->ang_blk;
	if (k->n == 0)
		return -ENODATA;
	/* Each bin's estimate needs only its own count and the normaliser
	 * (variable nb): run it on a two-variable copy of the blocks, so the
	 * whole histogram costs O(bins x blocks), not O(bins^2 x blocks).  The
	 * per-variable sums are the same additions, so the values are too.
	 * Bins are read 64 at a time (a tile), row by row, to stay in cache. */
	enum { TILE = 64 };
	guard tg;
	guard_range(r, UINT64_MAX, &tg);
	int m = k->n;
	double *two = malloc(sizeof(double) * ((size_t)2 * m + 2 + (size_t)(TILE + 1) * m));
	if (!two)
		return -ENOMEM;
	double *norm = two + 2 * (size_t)m + 2, *tile = norm + m;
	for (int q = 0; q < m; q++)
		norm[q] = k->sum[(size_t)q * k->nvar + nb];
	gf_blocks kb = { .nvar = 2, .cap = k->cap, .n = m, .width = k->width,
			 .pending_n = k->pending_n, .total = k->total, .sum = two,
			 .pending = two + 2 * (size_t)m };
	kb.pending[0] = kb.pending[1] = 0;
	for (int b0 = 0; b0 < nb; b0 += TILE) {
		int nt = nb - b0 < TILE ? nb - b0 : TILE;
		for (int q = 0; q < m; q++)
			for (int t = 0; t < nt; t++)
				tile[(size_t)t * m + q] = k->sum[(size_t)q * k->nvar + b0 + t];
		for (int t = 0; t < nt; t++) {
			bin_ctx c = { r, which, b0 + t };
			gf_estimate e;
			for (int q = 0; q < m; q++) {
				two[2 * q] = tile[(size_t)t * m + q];
				two[2 * q + 1] = norm[q];
			}
			if (gf_blocks_estimate(&kb, kb.total, bin_fn, &c, &e) == 0) {
				slow_guard(&e, -1, &tg);
				value[b0 + t] = e.mean;
				err[b0 + t] = e.err;
			}
		}
	}
	free(two);
	return 0;
}

int gf_run_crystal(const gf_run *r, gf_crystal_report *ret)
{
	if (!r->have_crys)
		return -ENODATA;
	*ret = r->crys;
	return 0;
}

int gf_run_profiles(const gf_run *r, double *y, double *density, double *u, double *shear,
		    double *T, double *cryst)
{
	if (!r->prof_sum || r->prof_n == 0)
		return -ENODATA;
	int nb = r->scene.profile_bins;
	double *out[5] = { density, u, shear, T, cryst };
	for (int b = 0; b < nb; b++) {
		if (y)
			y[b] = -0.5 + (b + 0.5) / nb;
		for (int q = 0; q < 5; q++)
			if (out[q])
				out[q][b] = r->prof_sum[q * nb + b] / r->prof_n;
	}
	return 0;
}

/* Which averages the scene's observables give. */
static int avg_measured(const gf_run *r, int which)
{
	unsigned o = r->scene.observables;
	int shear = r->scene.shear_rate > 0;
	switch (which) {
	case GF_AVG_T: return (o & (GF_OBS_TEMPERATURE | GF_OBS_STRESS)) != 0;
	case GF_AVG_GAMMA_CAL: return (o & GF_OBS_SHEAR_RATE) && shear;
	case GF_AVG_THETA_AV: return (o & GF_OBS_COLLISION_ANGLES) != 0;
	case GF_AVG_COLL_FREQ: return 1;
	case GF_AVG_G_CONTACT: return (o & GF_OBS_PAIR_DISTRIBUTION) != 0;
	case GF_AVG_PSI6: case GF_AVG_CRYSTALLINE: return (o & GF_OBS_CRYSTAL) != 0;
	case GF_AVG_MU: case GF_AVG_F_MU: case GF_AVG_SHEAR_WORK:
		return (o & GF_OBS_STRESS) && shear;
	default: return (o & GF_OBS_STRESS) != 0;
	}
}

/* ------------------------------------------------------------- blocks */

static void block_close(gf_run *r, double wall_now)
{
	gf_accum a;
	gf_engine_take_accum(r->eng, &a);
	double x[V_COUNT] = { 0 };
	x[V_DUR] = a.duration;
	x[V_KXX] = a.kin[0]; x[V_KXY] = a.kin[1]; x[V_KYY] = a.kin[2];
	x[V_CXX] = a.vir[0]; x[V_CXY] = a.vir[1]; x[V_CYY] = a.vir[2];
	x[V_DISS] = a.diss;
	x[V_NCOLL] = (double)a.collisions;
	x[V_TH] = a.theta_up;
	x[V_NUP] = (double)a.n_up;
	x[V_NG] = r->block_g[0];
	x[V_G] = r->block_g[1];
	r->block_g[0] = r->block_g[1] = 0;
	x[V_NM] = r->block_m[0]; x[V_MC] = r->block_m[1];
	x[V_MS] = r->block_m[2]; x[V_ME] = r->block_m[3];
	memset(r->block_m, 0, sizeof(r->block_m));
	x[V_NS] = r->block_s[0];
	x[V_PSI] = r->block_s[1];
	x[V_CRY] = r->block_s[2];
	r->block_s[0] = r->block_s[1] = r->block_s[2] = 0;
	gf_blocks_add(r->blk, x);
	if (r->gr_blk) {
		gf_blocks_add(r->gr_blk, r->gr_pending);
		memset(r->gr_pending, 0, sizeof(double) * (size_t)(r->scene.gr_bins + 1));
	}
	if (r->ang_blk) {
		int nb = r->scene.angle_bins;
		const uint64_t *h = gf_engine_angle_hist(r->eng);
		double tot = 0, *buf = r->ang_buf;
		for (int b = 0; b < nb; b++) {
			buf[b] = (double)(h[b] - r->ang_prev[b]);
			tot += buf[b];
			r->ang_prev[b] = h[b];
		}
		buf[nb] = tot;
		gf_blocks_add(r->ang_blk, buf);
	}
	double w = r->wall_started ? wall_now - r->wall_mark : 0.0;
	r->wall_mark = wall_now;
	r->wall_started = 1;
	gf_blocks_add(r->wall, &w);
}

/* The slow-mode guards (docs/errors.md).  An error computed on a range of
 * the measurement is trusted only if, besides its own criteria,
 *  - the temperature's error on the same range is trusted: T is the slow
 *    hydrodynamic variable every other average scales with, so while its
 *    autocorrelation is not resolved, no other average's is; and
 *  - under shear with the stress measured, the range covers 2 GF_MIN_NEFF
 *    decay times of the box's longest shear mode (k = 2 pi / L),
 *    tau_box = rho L^2 / (4 pi^2 eta) = N / (16 pi mu) in 1/gamma, with the
 *    viscosity mu from the same range: a mode that slow is invisible in a
 *    shorter series, however short-correlated it looks.
 */
static double mode_fn(const double *sums, void *ctx)
{
	const avg_ctx *c = ctx;
	return sums[V_MC + c->which] / sums[V_NM];
}

/* The measured decay time of the box's longest shear mode over the first
 * upto elementary blocks, in elementary blocks: the mean integrated
 * autocorrelation time of its cos and sin amplitudes (for an exponential
 * decay, the exponential time).  *trusted: both amplitudes' errors are
 * trusted, i.e. the range covers 2 GF_MIN_NEFF such times.  NAN (and 0)
 * where it is not measured (no shear, no shear_rate observable). */
static double mode_tau(const gf_run *r, uint64_t upto, int *trusted)
{
	double tau = 0;
	*trusted = 0;
	if (!avg_measured(r, GF_AVG_GAMMA_CAL))
		return NAN;
	*trusted = 1;
	for (int k = 0; k < 2; k++) {
		avg_ctx c = { r, k };
		gf_estimate e;
		if (gf_blocks_estimate(r->blk, upto, mode_fn, &c, &e) < 0 || !isfinite(e.tau)) {
			*trusted = 0;
			return NAN;
		}
		*trusted &= e.status == GF_ERR_OK;
		tau += 0.5 * e.tau;
	}
	return tau;
}

static void guard_range(const gf_run *r, uint64_t upto, guard *g)
{
	avg_ctx c = { r, GF_AVG_T };
	slow_spec sp;
	g->mode_tau = mode_tau(r, upto, &g->mode_ok);
	g->have_t = avg_measured(r, GF_AVG_T) &&
		gf_blocks_estimate_slow(r->blk, upto, avg_fn, &c, slow_init(r, &sp), &g->t) == 0;
	g->covered = 1;
	if (avg_measured(r, GF_AVG_MU)) {
		uint64_t m = upto / r->blk->width;
		int mb = m < (uint64_t)r->blk->n ? (int)m : r->blk->n;
		double sums[V_COUNT] = { 0 };
		for (int v = 0; v < V_COUNT; v++)
			sums[v] = prefix_sum(r->blk, mb, v);
		double mu = avg_value(r, GF_AVG_MU, sums), dur = sums[V_DUR] * r->gs;
		double tau_box = r->n / (16.0 * M_PI * mu);
		g->covered = mb > 0 && mu > 0 && dur >= 2.0 * GF_MIN_NEFF * tau_box;
	}
}

/* k: the average (-1 for a histogram bin).  gamma_cal is the shear mode's
 * sin amplitude (their block means correlate by 0.9), so its error is
 * trusted only if both mode amplitudes' errors are: a replica whose gamma_cal
 * alone looks short-correlated is the one whose tau is underestimated. */
static void slow_guard(gf_estimate *e, int k, const guard *g)
{
	if (e->status == GF_ERR_OK && (!g->covered || (g->have_t && g->t.status != GF_ERR_OK) ||
				       (k == GF_AVG_GAMMA_CAL && !g->mode_ok))) {
		e->status = GF_ERR_TOO_SHORT;
		e->err = NAN;
	}
}

/* Every run.target_error entry reached by a trusted error (an error that
 * is "too short to tell" never stops a run). */
static int targets_reached(const gf_run *r)
{
	int any = 0;
	for (int k = 0; k < GF_AVG_COUNT; k++) {
		if (!(r->scene.target_error[k] > 0))
			continue;
		any = 1;
		gf_estimate est;
		guard g;
		guard_range(r, r->blk->total, &g);
		if ((k == GF_AVG_G_CONTACT && !r->gr_blk) || avg_estimate(r, k, r->blk->total, &est) < 0)
			return 0;
		slow_guard(&est, k, &g);
		if (est.status != GF_ERR_OK || !(est.err <= r->scene.target_error[k]))
			return 0;
	}
	return any;
}

static void start_measuring(gf_run *r, double wall_now)
{
	gf_accum discard;
	gf_engine_take_accum(r->eng, &discard);
	r->phase = GF_PHASE_MEASURING;
	r->meas_start = gf_engine_collisions(r->eng);
	if (r->ang_prev)
		memcpy(r->ang_prev, gf_engine_angle_hist(r->eng),
		       sizeof(*r->ang_prev) * (size_t)r->scene.angle_bins);
	r->next_block = r->meas_start + r->block_len;
	r->wall_mark = wall_now;
	r->wall_started = 1;
	r->block_g[0] = r->block_g[1] = 0;
	memset(r->block_m, 0, sizeof(r->block_m));
}

/* ------------------------------------------------------------ public */

/* The engine configuration a scene asks for (zeroed first: it is saved
 * byte for byte in snapshots). */
static gf_engine_config engine_config(const gf_scene *s)
{
	gf_engine_config c;
	memset(&c, 0, sizeof(c));
	unsigned o = s->observables, acc = 0;
	if (o & (GF_OBS_TEMPERATURE | GF_OBS_STRESS))
		acc |= GF_ACC_KINETIC;
	if (o & GF_OBS_STRESS)
		acc |= GF_ACC_VIRIAL;
	if (o & GF_OBS_COLLISION_ANGLES)
		acc |= GF_ACC_ANGLES;
	c.n = s->count;
	c.area_fraction = s->area_fraction;
	c.restitution = s->restitution;
	c.tc_time = s->tc_time;
	c.shear_rate = s->shear_rate;
	c.temperature = s->temperature;
	c.melt = s->melt;
	c.init = s->init;
	c.seed = s->seed;
	c.acc_flags = acc;
	c.angle_bins = (o & GF_OBS_COLLISION_ANGLES) ? s->angle_bins : 0;
	return c;
}

/* Everything but the engine state: sizes, blocks, series, scratch.  On a
 * resume (r->eng == NULL) also the engine's memory, without a state. */
static int run_alloc(gf_run *r, char *err, size_t errlen)
{
	const gf_scene *s = &r->scene;
	if (!r->eng) {
		gf_engine_config c = engine_config(s);
		r->eng = engine_alloc(&c);
		if (!r->eng)
			goto oom;
	}
	r->sigma = gf_engine_sigma(r->eng);
	r->eq_end = (uint64_t)llround(s->equilibrate * s->count);
	r->meas_target = (uint64_t)llround(s->measure * s->count);
	r->block_len = (uint64_t)(s->count / 2 > 0 ? s->count / 2 : 1);
	r->blk = gf_blocks_new(V_COUNT, BLOCK_CAP);
	r->wall = gf_blocks_new(1, BLOCK_CAP);
	r->xy = malloc(sizeof(double) * 2 * (size_t)r->n);
	r->v = malloc(sizeof(double) * 2 * (size_t)r->n);
	r->bin_v = malloc(sizeof(double) * (size_t)s->profile_bins);
	r->bin_n = malloc(sizeof(double) * (size_t)s->profile_bins);
	r->bin_y = malloc(sizeof(double) * (size_t)s->profile_bins);
	if (!r->blk || !r->wall || !r->xy || !r->v || !r->bin_v || !r->bin_n || !r->bin_y)
		goto oom;
	for (int k = 0; k < GF_SERIES_COUNT; k++)
		if (series_init(&r->series[k], k <= GF_SERIES_GAMMA_CAL ? s->series_every
					   : STRUCT_PER_DISK * (int64_t)r->n) < 0)
			goto oom;
	if (s->observables & (GF_OBS_PAIR_DISTRIBUTION | GF_OBS_CRYSTAL)) {
		r->ws = gf_structure_workspace_new(r->n);
		if (!r->ws)
			goto oom;
	}
	if (s->observables & GF_OBS_CRYSTAL) {
		r->prof = gf_profiles_new(s->profile_bins, r->n);
		r->prof_sum = calloc(5 * (size_t)s->profile_bins, sizeof(double));
		if (!r->prof || !r->prof_sum)
			goto oom;
	}
	if (s->observables & GF_OBS_PAIR_DISTRIBUTION) {
		int nb = s->gr_bins;
		r->gr_tmp = calloc((size_t)nb, sizeof(*r->gr_tmp));
		r->gr_pending = calloc((size_t)nb + 1, sizeof(double));
		r->gr_norm = calloc((size_t)nb, sizeof(double));
		r->gr_scratch = calloc((size_t)nb, sizeof(double));
		r->gr_blk = gf_blocks_new(nb + 1, BLOCK_CAP);
		if (!r->gr_tmp || !r->gr_pending || !r->gr_norm || !r->gr_scratch || !r->gr_blk)
			goto oom;
		/* normalisation per bin: g of a histogram of ones, one sample */
		for (int b = 0; b < nb; b++)
			r->gr_tmp[b] = 1;
		if (gf_gr_normalize(r->gr_tmp, nb, s->gr_rmax, r->n, s->area_fraction, 1, r->gr_norm) < 0) {
			snprintf(err, errlen, "sampling.gr_rmax = %g sigma is too long for this box "
				 "(at most %g box lengths)", s->gr_rmax, GF_GR_RMAX_BOX);
			return -EINVAL;
		}
		if (s->gr_rmax * r->sigma > GF_GR_RMAX_BOX) {
			snprintf(err, errlen, "sampling.gr_rmax = %g sigma is %g box lengths, more than "
				 "the %g g(r) allows; lower it", s->gr_rmax, s->gr_rmax * r->sigma, GF_GR_RMAX_BOX);
			return -EINVAL;
		}
	}
	if (s->observables & GF_OBS_COLLISION_ANGLES) {
		r->ang_blk = gf_blocks_new(s->angle_bins + 1, BLOCK_CAP);
		r->ang_prev = calloc((size_t)s->angle_bins, sizeof(*r->ang_prev));
		r->ang_buf = calloc((size_t)s->angle_bins + 1, sizeof(double));
		if (!r->ang_blk || !r->ang_prev || !r->ang_buf)
			goto oom;
	}
	return 0;
oom:
	snprintf(err, errlen, "out of memory setting up the run of %lld disks", (long long)s->count);
	return -ENOMEM;
}

/* A run for a validated scene, with nothing allocated yet. */
static int run_create(const gf_scene *s, gf_run **ret, char *err, size_t errlen)
{
	int rc = gf_scene_validate(s, err, errlen);
	if (rc < 0)
		return rc;
	gf_run *r = calloc(1, sizeof(*r));
	if (!r)
		return -ENOMEM;
	r->scene = *s;
	r->scene_hash = scene_hash(s);
	r->n = (int)s->count;
	r->gs = s->shear_rate > 0 ? s->shear_rate : 1.0;
	*ret = r;
	return 0;
}

int gf_run_new(const gf_scene *s, gf_run **ret, char *err, size_t errlen)
{
	gf_run *r;
	int rc = run_create(s, &r, err, errlen);
	if (rc < 0)
		return rc;
	gf_engine_config c = engine_config(s);
	rc = gf_engine_new(&c, &r->eng, err, errlen);
	if (rc < 0)
		goto fail;
	rc = run_alloc(r, err, errlen);
	if (rc < 0)
		goto fail;
	r->phase = GF_PHASE_EQUILIBRATING;
	r->next_sample = 0;
	*ret = r;
	return 0;
fail:
	gf_run_free(r);
	return rc;
}

gf_run *gf_run_free(gf_run *r)
{
	if (!r)
		return NULL;
	gf_engine_free(r->eng);
	gf_blocks_free(r->blk);
	gf_blocks_free(r->wall);
	for (int k = 0; k < GF_SERIES_COUNT; k++)
		series_done(&r->series[k]);
	free(r->xy);
	free(r->v);
	free(r->bin_v);
	free(r->bin_n);
	free(r->bin_y);
	gf_structure_workspace_free(r->ws);
	gf_profiles_free(r->prof);
	free(r->gr_tmp);
	free(r->gr_pending);
	free(r->gr_norm);
	free(r->gr_scratch);
	gf_blocks_free(r->gr_blk);
	gf_blocks_free(r->ang_blk);
	free(r->ang_prev);
	free(r->ang_buf);
	free(r->prof_sum);
	free(r);
	return NULL;
}

static inline uint64_t umin(uint64_t a, uint64_t b) { return a < b ? a : b; }

/* The early stops of run.stop_after_crystal and run.until_time: functions
 * of the saved state only, so that a resumed run stops where the
 * uninterrupted one does and a done run can say why it ended. */
static int crystal_held(const gf_run *r)
{
	const gf_crystal_report *c = &r->crys;
	return r->scene.stop_after_crystal > 0 && r->have_crys && c->state == GF_CRYSTAL_CRYSTAL &&
	       c->time - c->onset >= r->scene.stop_after_crystal; /* false while onset is NAN */
}

static int time_up(const gf_run *r)
{
	return r->scene.until_time > 0 && gf_engine_time(r->eng) * r->gs >= r->scene.until_time;
}

/* run.until_time in engine time (INFINITY when off). */
static double until_engine_time(const gf_run *r)
{
	return r->scene.until_time > 0 ? r->scene.until_time / r->gs : INFINITY;
}

const char *gf_stop_name(int reason)
{
	static const char *const names[GF_STOP_COUNT] = {
		"none", "measure", "targets", "until_time", "crystal", "no_collisions",
	};
	return reason >= 0 && reason < GF_STOP_COUNT ? names[reason] : NULL;
}

/* Why a done run ended, in the order gf_run_step checks. */
static void stop_reason(const gf_run *r, gf_report *ret)
{
	const gf_scene *s = &r->scene;
	uint64_t c = gf_engine_collisions(r->eng);
	int why = GF_STOP_NONE;
	if (r->phase == GF_PHASE_DONE) {
		if (crystal_held(r))
			why = GF_STOP_CRYSTAL;
		else if (r->targets_met)
			why = GF_STOP_TARGETS;
		else if (s->measure > 0 && c >= r->eq_end && c - r->meas_start >= r->meas_target)
			why = GF_STOP_MEASURE;
		else if (time_up(r))
			why = GF_STOP_UNTIL_TIME;
		else
			why = GF_STOP_NO_COLLISIONS;
	}
	ret->stop_reason = why;
	switch (why) {
	case GF_STOP_CRYSTAL:
		snprintf(ret->stopped, sizeof(ret->stopped), "ended at t = %.6g: the crystal has held "
			 "since its onset at t = %.6g, at least run.stop_after_crystal = %g",
			 r->crys.time, r->crys.onset, s->stop_after_crystal);
		break;
	case GF_STOP_TARGETS:
		snprintf(ret->stopped, sizeof(ret->stopped), "ended at t = %.6g: every run.target_error "
			 "was reached", ret->time);
		break;
	case GF_STOP_MEASURE:
		snprintf(ret->stopped, sizeof(ret->stopped), "ended at t = %.6g: run.measure = %g "
			 "collisions per disk measured", ret->time, s->measure);
		break;
	case GF_STOP_UNTIL_TIME:
		snprintf(ret->stopped, sizeof(ret->stopped), "ended at t = %.6g: run.until_time = %g "
			 "reached", ret->time, s->until_time);
		break;
	case GF_STOP_NO_COLLISIONS:
		snprintf(ret->stopped, sizeof(ret->stopped), "ended at t = %.6g: no disks can collide "
			 "any more", ret->time);
		break;
	default:
		ret->stopped[0] = '\0';
	}
}

int gf_run_step(gf_run *r, uint64_t max_collisions, double wall_now)
{
	return gf_run_step_until(r, max_collisions, INFINITY, wall_now);
}

int gf_run_step_until(gf_run *r, uint64_t max_collisions, double max_time, double wall_now)
{
	if (r->phase == GF_PHASE_DONE || r->phase == GF_PHASE_FAILED)
		return 0;
	uint64_t c = gf_engine_collisions(r->eng);
	uint64_t stop = c + max_collisions;
	if (!r->wall_started && r->phase == GF_PHASE_MEASURING) {
		/* resumed: wall time restarts from this process's clock */
		r->wall_mark = wall_now;
		r->wall_started = 1;
	}
	int want_series = (r->scene.observables &
			   (GF_OBS_TEMPERATURE | GF_OBS_STRESS | GF_OBS_SHEAR_RATE)) != 0;
	while (r->phase <= GF_PHASE_MEASURING) {
		c = gf_engine_collisions(r->eng);
		if (want_series && c >= r->next_sample) {
			sample(r);
			r->next_sample = c + (uint64_t)r->scene.series_every;
		}
		if (r->phase == GF_PHASE_EQUILIBRATING && c >= r->eq_end)
			start_measuring(r, wall_now);
		if (r->ws && c >= r->next_struct) {
			structure_sample(r);
			r->next_struct = c + (uint64_t)STRUCT_PER_DISK * (uint64_t)r->n;
			if (crystal_held(r)) {
				r->phase = GF_PHASE_DONE;
				break;
			}
		}
		if (r->phase == GF_PHASE_MEASURING && c >= r->next_block) {
			block_close(r, wall_now);
			r->next_block += r->block_len;
			if (r->scene.measure > 0 && c - r->meas_start >= r->meas_target) {
				r->phase = GF_PHASE_DONE;
				break;
			}
			if (r->blk->n % 16 == 0 && r->blk->pending_n == 0 && targets_reached(r)) {
				r->targets_met = 1;
				r->phase = GF_PHASE_DONE;
				break;
			}
		}
		if (time_up(r)) {
			r->phase = GF_PHASE_DONE;
			break;
		}
		if (c >= stop)
			break;
		uint64_t next = stop;
		if (want_series)
			next = umin(next, r->next_sample);
		if (r->ws)
			next = umin(next, r->next_struct);
		if (r->phase == GF_PHASE_EQUILIBRATING)
			next = umin(next, r->eq_end);
		else
			next = umin(next, r->next_block);
		if (next <= c)
			next = c + 1;
		/* run.until_time caps the engine's time too, so where the run ends
		 * never depends on how the caller slices it: every event up to
		 * until_time, then the first collision after it */
		double until = until_engine_time(r), tmax = max_time < until ? max_time : until;
		int rc = gf_engine_advance(r->eng, next - c, tmax);
		if (rc < 0) {
			r->phase = GF_PHASE_FAILED;
			return rc;
		}
		if (gf_engine_collisions(r->eng) < next && gf_engine_next_time(r->eng) < INFINITY) {
			if (tmax < until || !(gf_engine_next_time(r->eng) > until))
				break;  /* the time limit: the next event lies beyond max_time */
			rc = gf_engine_advance(r->eng, 1, INFINITY);
			if (rc < 0) {
				r->phase = GF_PHASE_FAILED;
				return rc;
			}
			if (time_up(r)) {
				r->phase = GF_PHASE_DONE;
				break;
			}
			continue;
		}
		if (gf_engine_collisions(r->eng) < next) {
			/* nothing can collide any more (e.g. two disks flying apart) */
			r->phase = GF_PHASE_DONE;
			break;
		}
	}
	return 0;
}

/* ------------------------------------------------------------ extend, branch */

/* Why a done run stopped, with the scene it holds (GF_STOP_*). */
static int stop_why(const gf_run *r)
{
	gf_report tmp;
	tmp.time = gf_engine_time(r->eng);
	stop_reason(r, &tmp);
	return tmp.stop_reason;
}

int gf_run_extend(gf_run *r, const gf_scene *s, char *err, size_t errlen)
{
	int rc = gf_scene_validate(s, err, errlen);
	if (rc < 0 || (rc = gf_scene_extend_check(&r->scene, s, NULL, err, errlen)) < 0)
		return rc;
	if (r->phase == GF_PHASE_FAILED) {
		snprintf(err, errlen, "a failed run cannot be extended");
		return -EINVAL;
	}
	int why = r->phase == GF_PHASE_DONE ? stop_why(r) : GF_STOP_NONE;
	r->scene = *s;
	r->scene_hash = scene_hash(s);
	r->meas_target = (uint64_t)llround(s->measure * s->count);
	if (why == GF_STOP_NONE || why == GF_STOP_NO_COLLISIONS)
		return 0;   /* going on anyway, or nothing can collide: as it was */
	uint64_t c = gf_engine_collisions(r->eng);
	r->targets_met = r->targets_met && targets_reached(r);
	int done = crystal_held(r) || r->targets_met || time_up(r) ||
		   (s->measure > 0 && c >= r->eq_end && c - r->meas_start >= r->meas_target);
	if (!done)
		r->phase = c >= r->eq_end ? GF_PHASE_MEASURING : GF_PHASE_EQUILIBRATING;
	return 0;
}

int gf_run_branch(gf_run *parent, const gf_scene *s, gf_run **ret, char *err, size_t errlen)
{
	if (s->count != parent->scene.count || s->area_fraction != parent->scene.area_fraction) {
		int n = s->count != parent->scene.count;
		snprintf(err, errlen, "%s = %.17g differs from the snapshot's %.17g: a branch takes "
			 "N and the area fraction from its parent (leave the key out or set it to "
			 "the parent's)", n ? "particles.count" : "particles.area_fraction",
			 n ? (double)s->count : s->area_fraction,
			 n ? (double)parent->scene.count : parent->scene.area_fraction);
		return -EINVAL;
	}
	if (!parent->eng) {
		snprintf(err, errlen, "the parent run has no engine (branched already)");
		return -EINVAL;
	}
	gf_run *r;
	int rc = run_create(s, &r, err, errlen);
	if (rc < 0)
		return rc;
	gf_engine_config c = engine_config(s);
	rc = engine_branch(parent->eng, &c, err, errlen);
	if (rc < 0) {
		gf_run_free(r);
		return rc;
	}
	r->eng = parent->eng;  /* the parent gives its disks away: it can only be freed now */
	parent->eng = NULL;
	rc = run_alloc(r, err, errlen);
	if (rc < 0) {
		gf_run_free(r);
		return rc;
	}
	r->phase = GF_PHASE_EQUILIBRATING;
	*ret = r;
	return 0;
}

int gf_run_phase(const gf_run *r) { return r->phase; }
const gf_scene *gf_run_scene(const gf_run *r) { return &r->scene; }
gf_engine *gf_run_engine(gf_run *r) { return r->eng; }

const gf_series *gf_run_series(const gf_run *r, int which)
{
	if (which == GF_SERIES_T && !(r->scene.observables & (GF_OBS_TEMPERATURE | GF_OBS_STRESS)))
		return NULL;
	if (which == GF_SERIES_GAMMA_CAL && !(r->scene.observables & GF_OBS_SHEAR_RATE))
		return NULL;
	if (which >= GF_SERIES_CRYSTAL_STATE && !(r->scene.observables & GF_OBS_CRYSTAL))
		return NULL;
	return which >= 0 && which < GF_SERIES_COUNT ? &r->series[which] : NULL;
}

uint64_t gf_run_remaining(const gf_run *r)
{
	uint64_t c = gf_engine_collisions(r->eng);
	if (r->phase == GF_PHASE_EQUILIBRATING)
		return (r->eq_end > c ? r->eq_end - c : 0) + r->meas_target;
	if (r->phase == GF_PHASE_MEASURING && r->meas_target > 0) {
		uint64_t done = c - r->meas_start;
		return r->meas_target > done ? r->meas_target - done : 0;
	}
	return 0;
}

/* Sum of variable v over the first m stored blocks. */
static double prefix_sum(const gf_blocks *b, int m, int v)
{
	double s = 0;
	for (int k = 0; k < m && k < b->n; k++)
		s += b->sum[(size_t)k * b->nvar + v];
	return s;
}

/* Estimate of average k over the first upto elementary blocks (g(sigma+)
 * from the g(r) blocks, the rest from the main ones); -1 if none. */
/* The shear mode's cos and sin amplitudes and energy (V_MC, V_MS, V_ME) as
 * slow variables of the main blocks, where they are sampled (the shear_rate
 * observable under shear); none otherwise.  The g(r) and C(theta) stores
 * hold other sums, so their estimates go without. */
static const gf_slow *slow_init(const gf_run *r, slow_spec *sp)
{
	for (int i = 0; i < 3; i++) {
		sp->c[i].r = r;
		sp->c[i].which = i;
		sp->p[i] = &sp->c[i];
	}
	sp->s.n = avg_measured(r, GF_AVG_GAMMA_CAL) ? 3 : 0;
	sp->s.f = mode_fn;
	sp->s.ctx = sp->p;
	return &sp->s;
}

/* Estimate of average k over the first upto elementary blocks (g(sigma+)
 * from the g(r) blocks, the rest from the main ones); -1 if none. */
static int avg_estimate(const gf_run *r, int k, uint64_t upto, gf_estimate *e)
{
	avg_ctx c = { r, k };
	slow_spec sp;
	const gf_slow *sl = slow_init(r, &sp);
	if (k == GF_AVG_G_CONTACT)
		return r->gr_blk->n == 0 ? -1
			: gf_blocks_estimate(r->gr_blk, upto, gcontact_fn, (void *)r, e) < 0 ? -1 : 0;
	return gf_blocks_estimate_slow(r->blk, upto, avg_fn, &c, sl, e) < 0 ? -1 : 0;
}

static int avg_drift(const gf_run *r, int k, double *z)
{
	avg_ctx c = { r, k };
	slow_spec sp;
	const gf_slow *sl = slow_init(r, &sp);
	double f1, f2;
	if (k == GF_AVG_G_CONTACT)
		return r->gr_blk->n == 0 ? -1
			: gf_blocks_drift(r->gr_blk, gcontact_fn, (void *)r, &f1, &f2, z);
	return gf_blocks_drift_slow(r->blk, avg_fn, &c, sl, &f1, &f2, z);
}

/* The verdict: NOT STEADY if some measured average drifts by more than
 * GF_DRIFT_Z (trusted) errors between the halves; steady only if every
 * measured average could be judged; otherwise it cannot be told yet. */
static void report_verdict(const gf_run *r, gf_report *ret, int m)
{
	double worst = 0;
	int worst_k = -1, unjudged = 0, first_unjudged = -1;
	for (int k = 0; k < GF_AVG_COUNT; k++) {
		if (!ret->have[k])
			continue;
		if (!isfinite(ret->drift_z[k])) {
			if (unjudged++ == 0)
				first_unjudged = k;
		} else if (fabs(ret->drift_z[k]) > worst) {
			worst = fabs(ret->drift_z[k]);
			worst_k = k;
		}
	}
	ret->stationary = 0;
	ret->judged = 1;
	if (worst > GF_DRIFT_Z) {
		snprintf(ret->verdict, sizeof(ret->verdict),
			 "NOT STEADY: %s differs between the first and second half of the measurement "
			 "by %.1f standard errors; the averages are not steady-state values%s",
			 gf_avg_name(worst_k), worst,
			 r->scene.restitution == 1.0 && r->scene.shear_rate > 0
				 ? " (elastic disks under shear heat up without bound)" : "");
	} else if (m == 0) {
		ret->judged = 0;
		snprintf(ret->verdict, sizeof(ret->verdict),
			 "no measured block yet: stationarity cannot be judged");
	} else if (unjudged > 0) {
		ret->judged = 0;
		snprintf(ret->verdict, sizeof(ret->verdict),
			 "too short to tell: %d average%s (%s first) %s no trusted error in each half of "
			 "the measurement yet (%d blocks)", unjudged, unjudged > 1 ? "s" : "",
			 gf_avg_name(first_unjudged), unjudged > 1 ? "have" : "has", m);
	} else {
		ret->stationary = 1;
		snprintf(ret->verdict, sizeof(ret->verdict),
			 "steady: no average drifts beyond %.0f standard errors between the halves of "
			 "the measurement", GF_DRIFT_Z);
	}
}

void gf_run_report(const gf_run *r, gf_report *ret)
{
	memset(ret, 0, sizeof(*ret));
	ret->phase = r->phase;
	ret->collisions = gf_engine_collisions(r->eng);
	ret->time = gf_engine_time(r->eng) * r->gs;
	ret->tc_elastic = gf_engine_tc_count(r->eng);
	int m = r->blk->n;
	double meas_coll = prefix_sum(r->blk, m, V_NCOLL), meas_time = prefix_sum(r->blk, m, V_DUR);
	double meas_wall = prefix_sum(r->wall, m, 0);
	ret->measured_collisions = (uint64_t)meas_coll;
	ret->measured_time = meas_time * r->gs;
	ret->wall_per_collision = meas_coll > 0 ? meas_wall / meas_coll : NAN;
	/* elementary blocks of the stored ones -> collisions per disk, time */
	uint64_t used = (uint64_t)m * r->blk->width;
	double coll_per_el = used ? meas_coll / r->n / (double)used : NAN;
	double time_per_el = used ? meas_time * r->gs / (double)used : NAN;
	guard tg;
	guard_range(r, UINT64_MAX, &tg);
	for (int k = 0; k < GF_AVG_COUNT; k++) {
		gf_estimate *e = &ret->avg[k];
		e->mean = e->err = e->err_raw = e->tau = e->n_eff = NAN;
		e->status = GF_ERR_FEW_BLOCKS;
		ret->drift_z[k] = ret->tau_time[k] = ret->tau_collisions[k] = NAN;
		ret->target[k] = r->scene.target_error[k];
		ret->need_collisions[k] = ret->need_time[k] = ret->need_wall[k] = NAN;
		if (!avg_measured(r, k) || m == 0)
			continue;
		ret->have[k] = 1;
		if (avg_estimate(r, k, UINT64_MAX, e) < 0) {
			e->mean = e->err = NAN;
			e->status = GF_ERR_FEW_BLOCKS;
			continue;
		}
		slow_guard(e, k, &tg);
		/* g(r) blocks are as long as the main ones (closed together) */
		ret->tau_time[k] = e->tau * time_per_el;
		ret->tau_collisions[k] = e->tau * coll_per_el;
		double z;
		if (avg_drift(r, k, &z) == 0 && isfinite(z))
			ret->drift_z[k] = z;
		if (ret->target[k] > 0 && e->status == GF_ERR_OK) {
			double more = e->err <= ret->target[k] ? 0.0
				: (e->err / ret->target[k]) * (e->err / ret->target[k]) - 1.0;
			ret->need_collisions[k] = more * meas_coll;
			ret->need_time[k] = more * meas_time * r->gs;
			ret->need_wall[k] = more * meas_wall;
		}
	}
	ret->slow_tau_time = tg.mode_tau * time_per_el;
	ret->slow_tau_collisions = tg.mode_tau * coll_per_el;
	ret->slow_trusted = tg.mode_ok;
	ret->targets_met = r->targets_met;
	report_verdict(r, ret, m);
	/* error against run time: 1/16, 1/8, ..., 1 of the measured blocks */
	uint64_t total = r->blk->total;
	ret->nrows = 0;
	for (int q = GF_ERVT_ROWS - 1; q >= 0 && total > 0; q--) {
		gf_ervt_row *row = &ret->rows[ret->nrows];
		uint64_t upto = total >> q;
		int mb = (int)(upto / r->blk->width);
		if (mb < 1)
			continue;
		row->fraction = 1.0 / (double)(1u << q);
		row->collisions_per_disk = prefix_sum(r->blk, mb, V_NCOLL) / r->n;
		row->sim_time = prefix_sum(r->blk, mb, V_DUR) * r->gs;
		row->wall_seconds = prefix_sum(r->wall, mb, 0);
		guard trow;
		guard_range(r, upto, &trow);
		for (int k = 0; k < GF_AVG_COUNT; k++) {
			gf_estimate e;
			row->err[k] = row->mean[k] = NAN;
			row->status[k] = GF_ERR_FEW_BLOCKS;
			if (!ret->have[k] || avg_estimate(r, k, upto, &e) < 0)
				continue;
			slow_guard(&e, k, &trow);
			row->err[k] = e.err;
			row->mean[k] = e.mean;
			row->status[k] = e.status;
		}
		ret->nrows++;
	}
	stop_reason(r, ret);
}

/* ------------------------------------------------------- exact state */

/* Modules of the series, as under /observables in results.h5. */
static const char *const series_module[GF_SERIES_COUNT] = {
	[GF_SERIES_T] = "series/T",
	[GF_SERIES_GAMMA_CAL] = "series/gamma_cal",
	[GF_SERIES_CRYSTAL_STATE] = "series/crystal_state",
	[GF_SERIES_CRYSTAL_FRACTION] = "series/crystalline_fraction",
	[GF_SERIES_BAND_CENTRE] = "series/band_centre",
	[GF_SERIES_BAND_WIDTH] = "series/band_width",
	[GF_SERIES_PSI6] = "series/psi6",
};
const char *gf_series_name(int which)
{
	return which >= 0 && which < GF_SERIES_COUNT ? series_module[which] + strlen("series/") : NULL;
}

static const char *const blocks_module[4] = { "blocks/main", "blocks/wall", "blocks/gr", "blocks/angles" };

static void blocks_table(gf_state *st, const char *mod, gf_blocks *k, const char *what)
{
	field_range(STATE_SCALAR(st, mod, "nvar", GF_FT_I32, &k->nvar, "", "variables per block"), k->nvar, k->nvar);
	field_range(STATE_SCALAR(st, mod, "cap", GF_FT_I32, &k->cap, "", "blocks stored before a merge"), k->cap, k->cap);
	field_range(STATE_SCALAR(st, mod, "n", GF_FT_I32, &k->n, "", "blocks stored"), 0, k->cap);
	STATE_SCALAR(st, mod, "width", GF_FT_U64, &k->width, "", "elementary blocks per stored block");
	STATE_SCALAR(st, mod, "pending_n", GF_FT_U64, &k->pending_n, "", "elementary blocks in the pending block");
	STATE_SCALAR(st, mod, "total", GF_FT_U64, &k->total, "", "elementary blocks added");
	state_add(st, mod, "sum", GF_FT_F64, 2, (uint64_t)k->cap, (uint64_t)k->nvar, k->sum, 0, "", what);
	STATE_ARRAY(st, mod, "pending", GF_FT_F64, k->pending, k->nvar, "", "sums of the pending block");
}

static int blocks_consistent(const gf_blocks *k)
{
	return k->width > 0 && !(k->width & (k->width - 1)) && k->pending_n < k->width &&
	       k->total == (uint64_t)k->n * k->width + k->pending_n;
}

/* Saved: the count, the hash and the points not yet in the caller's store
 * (all of them without a store); loaded: those points are held again. */
static void series_table(gf_state *st, const char *mod, gf_series *s)
{
	int64_t held = s->count - s->stored;
	if (held > s->n)
		held = s->n;
	if (held < 0)
		held = 0;
	field_range(STATE_SCALAR(st, mod, "count", GF_FT_I64, &s->count, "", "points pushed since the start"), 0, 9e18);
	field_range(STATE_SCALAR(st, mod, "every", GF_FT_I64, &s->every, "", "collisions between points"), 1, 9e18);
	STATE_SCALAR(st, mod, "hash", GF_FT_U64, &s->hash, "", "FNV-1a 64 over every point pushed (digest)");
	STATE_SCALAR(st, mod, "last_step", GF_FT_U64, &s->last_step, "", "the last point pushed: its collision count");
	STATE_SCALAR(st, mod, "last_time", GF_FT_F64, &s->last_time, "1/gamma", "its time");
	STATE_SCALAR(st, mod, "last_value", GF_FT_F64, &s->last_value, "", "its value (may be NaN)")->flags &= ~GF_FF_FINITE;
	uint64_t at = (uint64_t)(s->n - held);
	/* each field's flags are set before the next state_add: that may move
	 * the table (realloc), so a pointer it returned lives only until then */
	static const char *const name[3] = { "step", "time", "value" };
	static const char *const unit[3] = { "", "1/gamma", "" };
	static const char *const meaning[3] = { "collision count of the points not in the store",
						"their time", "their value" };
	void *base[3] = { s->step + at, s->time + at, s->value + at };
	for (int q = 0; q < 3; q++) {
		gf_field *f = STATE_ARRAY(st, mod, name[q], q ? GF_FT_F64 : GF_FT_U64, base[q], held,
					  unit[q], meaning[q]);
		if (!f)
			continue;
		f->flags |= GF_FF_VARLEN;
		f->maxlen = (uint64_t)1 << 40;
		if (q == 2)
			f->flags &= ~GF_FF_FINITE;   /* gamma_cal and the band may be NaN */
	}
}

/* A field added to one of these structs must be added to the table below
 * (or declared derived) before this compiles again. */
_Static_assert(sizeof(gf_crystal_report) == 8 + 11 * 8, "gf_crystal_report changed: update run_state_table");
_Static_assert(sizeof(gf_blocks) == 4 * 3 + 4 + 3 * 8 + 2 * 8, "gf_blocks changed: update blocks_table");
_Static_assert(sizeof(gf_series) == 12 * 8, "gf_series changed: update series_table");

void run_state_table(gf_run *r, gf_state *st)
{
	const char *R = "run";
	engine_state_table(r->eng, st);
	field_range(STATE_SCALAR(st, R, "phase", GF_FT_I32, &r->phase, "", "0 equilibrating, 1 measuring, 2 done"),
		    GF_PHASE_EQUILIBRATING, GF_PHASE_DONE);
	STATE_SCALAR(st, R, "meas_start", GF_FT_U64, &r->meas_start, "", "collision count where measuring began");
	STATE_SCALAR(st, R, "next_block", GF_FT_U64, &r->next_block, "", "collision count closing the current block");
	STATE_SCALAR(st, R, "next_sample", GF_FT_U64, &r->next_sample, "", "collision count of the next series sample");
	STATE_SCALAR(st, R, "next_struct", GF_FT_U64, &r->next_struct, "", "collision count of the next structure sample");
	STATE_ARRAY(st, R, "block_g", GF_FT_F64, r->block_g, 2, "", "gamma_cal samples in the block: count, sum");
	STATE_ARRAY(st, R, "block_m", GF_FT_F64, r->block_m, 4, "",
		    "shear-mode samples in the block: count, cos and sin amplitude sums, energy sum");
	STATE_ARRAY(st, R, "block_s", GF_FT_F64, r->block_s, 3, "", "structure samples in the block: count, psi6, crystalline");
	field_range(STATE_SCALAR(st, R, "targets_met", GF_FT_I32, &r->targets_met, "", "1 when the target errors were reached"), 0, 1);
	STATE_SCALAR(st, R, "prof_n", GF_FT_F64, &r->prof_n, "", "profile samples summed");
	if (r->prof_sum)
		state_add(st, R, "prof_sum", GF_FT_F64, 2, 5, (uint64_t)r->scene.profile_bins, r->prof_sum, 0, "",
			  "sums over samples of density, u, du/dy, T, crystalline fraction per y bin");
	if (r->gr_pending)
		STATE_ARRAY(st, R, "gr_pending", GF_FT_F64, r->gr_pending, r->scene.gr_bins + 1, "",
			    "g(r) counts of the current block, then its samples");
	if (r->ang_prev)
		STATE_ARRAY(st, R, "ang_prev", GF_FT_U64, r->ang_prev, r->scene.angle_bins, "",
			    "engine angle histogram at the last block close");
	/* the scene the state belongs to: FNV-1a over every key's value */
	STATE_SCALAR(st, R, "scene_hash", GF_FT_U64, st->loading ? &st->scene_hash : &r->scene_hash, "",
		     "FNV-1a 64 over the scene's keys (gf_scene_keys order)");
	const char *C = "crystal";
	gf_crystal_report *c = &r->crys;
	field_range(STATE_SCALAR(st, C, "have", GF_FT_I32, &r->have_crys, "", "1 once a status was sampled"), 0, 1);
	field_range(STATE_SCALAR(st, C, "state", GF_FT_I32, &c->state, "", "0 fluid, 1 ordering, 2 crystal"), 0, 2);
	STATE_SCALAR(st, C, "fraction", GF_FT_F64, &c->fraction, "", "crystalline disks / N");
	STATE_SCALAR(st, C, "psi6", GF_FT_F64, &c->psi6, "", "global |<psi6>|");
	STATE_SCALAR(st, C, "centre", GF_FT_F64, &c->centre, "L", "band centre (NaN unless crystal)")->flags &= ~GF_FF_FINITE;
	STATE_SCALAR(st, C, "width", GF_FT_F64, &c->width, "L", "band width")->flags &= ~GF_FF_FINITE;
	STATE_SCALAR(st, C, "since", GF_FT_F64, &c->since, "1/gamma", "time the current status began");
	STATE_SCALAR(st, C, "time", GF_FT_F64, &c->time, "1/gamma", "time of the sample");
	STATE_SCALAR(st, C, "orientation", GF_FT_F64, &c->orientation, "deg",
		     "band lattice bond against the flow (NaN unless crystal)")->flags &= ~GF_FF_FINITE;
	STATE_SCALAR(st, C, "band_area_fraction", GF_FT_F64, &c->band_area_fraction, "",
		     "area fraction inside the band (NaN unless crystal)")->flags &= ~GF_FF_FINITE;
	STATE_SCALAR(st, C, "plug_velocity", GF_FT_F64, &c->plug_velocity, "gamma L",
		     "mean vx of the band's disks (NaN unless crystal)")->flags &= ~GF_FF_FINITE;
	STATE_SCALAR(st, C, "onset", GF_FT_F64, &c->onset, "1/gamma",
		     "first crystal sample of the current episode (NaN if none open)")->flags &= ~GF_FF_FINITE;
	STATE_SCALAR(st, C, "last_crystal", GF_FT_F64, &c->last_crystal, "1/gamma",
		     "time of the latest crystal sample (NaN if none)")->flags &= ~GF_FF_FINITE;
	gf_blocks *blk[4] = { r->blk, r->wall, r->gr_blk, r->ang_blk };
	static const char *const what[4] = {
		("per stored block: duration, kinetic xx xy yy, collisional xx xy yy, dissipation, "
		 "collisions, theta sum, n_up, gamma_cal samples and sum, structure samples, psi6, crystalline, "
		 "shear-mode samples, cos and sin amplitude sums, energy sum"),
		"per stored block: wall-clock seconds",
		"per stored block: g(r) counts per bin, then samples",
		"per stored block: angle counts per bin, then their total",
	};
	for (int k = 0; k < 4; k++)
		if (blk[k])
			blocks_table(st, blocks_module[k], blk[k], what[k]);
	for (int k = 0; k < GF_SERIES_COUNT; k++)
		series_table(st, series_module[k], &r->series[k]);
}

/* FNV-1a over each scene key's value (strings up to their end; a GF_KEY_LATE key
 * only when off its default). */
static uint64_t scene_hash(const gf_scene *s)
{
	uint64_t h = FNV_INIT;
	for (int k = 0; k < GF_SCENE_NKEYS; k++) {
		const gf_scene_key *key = &gf_scene_keys[k];
		const char *p = (const char *)s + key->offset;
		if ((key->flags & GF_KEY_LATE) && *(const double *)p == key->def)
			continue;
		h = fnv1a(h, key->name, strlen(key->name) + 1);
		h = fnv1a(h, p, key->type == GF_KEY_STRING ? strnlen(p, key->size) : key->size);
	}
	return h;
}

int run_state_shell(const gf_scene *s, gf_run **ret, char *err, size_t errlen)
{
	/* the same set-up as gf_run_new, without building an initial state */
	gf_run *r;
	int rc = run_create(s, &r, err, errlen);
	if (rc < 0)
		return rc;
	rc = run_alloc(r, err, errlen);
	if (rc < 0) {
		gf_run_free(r);
		return rc;
	}
	*ret = r;
	return 0;
}

int run_state_finish(gf_run *r, gf_state *st, char *err, size_t errlen)
{
	if (st->scene_hash != r->scene_hash) {
		snprintf(err, errlen, "state field /granflow/state/run/scene_hash says the state was made "
			 "by another scene than the one given");
		return -EINVAL;
	}
	int rc = engine_state_finish(r->eng, st, err, errlen);
	if (rc < 0)
		return rc;
	r->sigma = gf_engine_sigma(r->eng);
	gf_blocks *blk[4] = { r->blk, r->wall, r->gr_blk, r->ang_blk };
	for (int k = 0; k < 4; k++)
		if (blk[k] && !blocks_consistent(blk[k])) {
			snprintf(err, errlen, "state group /granflow/state/%s is inconsistent (n %d, width %llu, "
				 "pending_n %llu, total %llu)", blocks_module[k], blk[k]->n,
				 (unsigned long long)blk[k]->width, (unsigned long long)blk[k]->pending_n,
				 (unsigned long long)blk[k]->total);
			return -EINVAL;
		}
	for (int k = 0; k < GF_SERIES_COUNT; k++) {
		gf_series *s = &r->series[k];
		const gf_field *f[3] = { gf_state_find(st, series_module[k], "step"),
					 gf_state_find(st, series_module[k], "time"),
					 gf_state_find(st, series_module[k], "value") };
		int64_t held = (int64_t)f[0]->dims[0];
		if ((int64_t)f[1]->dims[0] != held || (int64_t)f[2]->dims[0] != held || held > s->count) {
			snprintf(err, errlen, "state group /granflow/state/%s holds %lld, %lld and %lld points "
				 "in step, time and value for a count of %lld", series_module[k],
				 (long long)f[0]->dims[0], (long long)f[1]->dims[0], (long long)f[2]->dims[0],
				 (long long)s->count);
			return -EINVAL;
		}
		if (series_reserve(s, held) < 0) {
			snprintf(err, errlen, "out of memory for %lld points of %s", (long long)held, series_module[k]);
			return -ENOMEM;
		}
		memcpy(s->step, f[0]->data, sizeof(*s->step) * (size_t)held);
		memcpy(s->time, f[1]->data, sizeof(*s->time) * (size_t)held);
		memcpy(s->value, f[2]->data, sizeof(*s->value) * (size_t)held);
		s->n = held;
		s->stored = s->count - held;
	}
	r->wall_started = 0;
	return 0;
}

void gf_run_series_stored(gf_run *r, int which, int64_t upto)
{
	if (which < 0 || which >= GF_SERIES_COUNT)
		return;
	gf_series *s = &r->series[which];
	if (upto > s->count)
		upto = s->count;
	if (upto > s->stored)
		s->stored = upto;
	/* forget what is stored, but for the tail */
	int64_t first = s->count - s->n, drop = s->stored - first;
	if (drop > s->n - GF_SERIES_TAIL)
		drop = s->n - GF_SERIES_TAIL;
	if (drop > 0 && drop >= s->n / 4)
		series_drop(s, drop);
}

int gf_run_series_refill(gf_run *r, int which, int64_t n, const uint64_t *step,
			 const double *time, const double *value)
{
	if (which < 0 || which >= GF_SERIES_COUNT)
		return -EINVAL;
	gf_series *s = &r->series[which];
	int64_t first = s->count - s->n;
	if (n < 0 || n > first || (n > 0 && s->n > 0 && step[n - 1] > s->step[0]))
		return -EINVAL;
	/* nothing held: the store's last point must be the series' last (bitwise) */
	if (n > 0 && s->n == 0 &&
	    (step[n - 1] != s->last_step || memcmp(&time[n - 1], &s->last_time, sizeof(double)) ||
	     memcmp(&value[n - 1], &s->last_value, sizeof(double))))
		return -EINVAL;
	if (series_reserve(s, s->n + n) < 0)
		return -ENOMEM;
	memmove(s->step + n, s->step, sizeof(*s->step) * (size_t)s->n);
	memmove(s->time + n, s->time, sizeof(*s->time) * (size_t)s->n);
	memmove(s->value + n, s->value, sizeof(*s->value) * (size_t)s->n);
	memcpy(s->step, step, sizeof(*s->step) * (size_t)n);
	memcpy(s->time, time, sizeof(*s->time) * (size_t)n);
	memcpy(s->value, value, sizeof(*s->value) * (size_t)n);
	s->n += n;
	return 0;
}

uint64_t gf_run_digest(const gf_run *r)
{
	uint64_t h = gf_engine_digest(r->eng);
	int64_t v[4] = { r->phase, (int64_t)r->meas_start, (int64_t)r->next_block, (int64_t)r->next_sample };
	h = fnv1a(h, v, sizeof(v));
	h = fnv1a(h, r->block_g, sizeof(r->block_g));
	h = fnv1a(h, r->block_m, sizeof(r->block_m));
	h = fnv1a(h, r->blk->sum, sizeof(double) * (size_t)r->blk->n * (size_t)r->blk->nvar);
	h = fnv1a(h, r->blk->pending, sizeof(double) * (size_t)r->blk->nvar);
	uint64_t bt[3] = { (uint64_t)r->blk->n, r->blk->width, r->blk->total };
	h = fnv1a(h, bt, sizeof(bt));
	/* series: their running hashes stand for every point ever pushed */
	for (int k = 0; k < GF_SERIES_COUNT; k++) {
		const gf_series *s = &r->series[k];
		h = fnv1a(h, &s->count, sizeof(s->count));   /* = points held, before stores existed */
		h = fnv1a(h, &s->hash, sizeof(s->hash));
	}
	const gf_blocks *hb[2] = { r->gr_blk, r->ang_blk };
	for (int k = 0; k < 2; k++)
		if (hb[k]) {
			h = fnv1a(h, hb[k]->sum, sizeof(double) * (size_t)hb[k]->n * (size_t)hb[k]->nvar);
			h = fnv1a(h, &hb[k]->total, sizeof(hb[k]->total));
		}
	if (r->prof_sum)
		h = fnv1a(h, r->prof_sum, sizeof(double) * 5 * (size_t)r->scene.profile_bins);
	h = fnv1a(h, &r->next_struct, sizeof(r->next_struct));
	return h;
}
