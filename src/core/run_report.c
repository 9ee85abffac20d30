/* run_report.c - averages, errors, drift and the error-against-run-time table.
 *
 * Every average is a function of summed block variables, its value the
 * observable's that gives it (obs_table, src/observe/); gf_blocks gives the
 * error (jackknife + blocking), the slow-mode guards decide whether it is
 * trusted (docs/errors.md).
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "run_impl.h"

/* ------------------------------------------------------ derived values */

typedef struct avg_ctx { const gf_run *r; int which; } avg_ctx;

/* Value of average `which` from block sums s (paper units): the
 * observable's that gives it. */
static double avg_value(const gf_run *r, int which, const double *s)
{
	int k = obs_of_avg(which);
	if (k >= 0) {
		obs_run c = obs_view(r, NULL, NULL);
		return obs_table[k]->value(r->obs[k], &c, which, s);
	}
	return NAN;
}

static double avg_fn(const double *sums, void *ctx)
{
	const avg_ctx *c = ctx;
	return avg_value(c->r, c->which, sums);
}

/* What the slow-mode guards (below, before targets_reached) need for one range. */
typedef struct guard {
	gf_estimate t;
	double mode_tau, mode_max, mode_len;   /* elementary blocks */
	int have_t, covered, mode_ok;
} guard;
/* The slow variables of the main blocks (the box's shear mode), on the stack. */
typedef struct slow_spec { avg_ctx c[3]; void *p[3]; gf_slow s; } slow_spec;
static const gf_slow *slow_init(const gf_run *r, slow_spec *sp);
static void guard_range(const gf_run *r, uint64_t upto, guard *g);
static void slow_guard(gf_estimate *e, int k, const guard *g);
static double prefix_sum(const gf_blocks *b, int m, int v);
static int avg_estimate(const gf_run *r, int k, uint64_t upto, gf_estimate *e);

/* The correlation time (elementary blocks) a histogram's super-blocks must
 * exceed HIST_WIDTH_TAU-fold for its bins' batch-means errors (hist.h):
 * the longest of the temperature's (the slow variable) and that of the
 * average summarising the same histogram (theta_av for C(theta),
 * g(sigma+) for g(r)), each from the main blocks' Gamma method; NAN (no
 * trusted bin error) while either of them, or the slow-mode guards, does
 * not trust its own error.  A summary average that is undefined (g(sigma+)
 * with fewer than 3 bins in its fit) is left out. */
/* The time an estimate's trust rule counted: tau, or the AR model's longer
 * memory for an oscillating series; NAN if tau is unknown. */
static double longest_memory(const gf_estimate *e)
{
	return e->tau_memory > e->tau ? e->tau_memory : e->tau;
}

static double hist_tau(const gf_run *r, int which)
{
	guard g;
	guard_range(r, UINT64_MAX, &g);
	gf_estimate e = { .status = GF_ERR_OK, .err = 0 };
	slow_guard(&e, -1, &g);
	if (e.status != GF_ERR_OK)
		return NAN;
	double tau = g.have_t ? longest_memory(&g.t) : 0;
	int k = which == GF_HIST_GR ? GF_AVG_G_CONTACT : GF_AVG_THETA_AV;
	if (avg_estimate(r, k, UINT64_MAX, &e) == 0 && e.status != GF_ERR_UNDEFINED) {
		slow_guard(&e, k, &g);
		if (e.status != GF_ERR_OK)
			return NAN;
		/* the memory the trust rule counted: for an oscillating series
		 * (the AR branch) longer than tau, and a super-block must span it */
		double m = longest_memory(&e);
		tau = m > tau ? m : tau;   /* a NAN tau (unknown) stays NAN */
	} else if (!g.have_t) {
		return NAN;
	}
	return tau;
}

int gf_run_hist_bins(const gf_run *r, int which)
{
	switch (which) {
	case GF_HIST_GR: return obs_gr_blocks(r->obs[OBS_PAIR_DISTRIBUTION]) ? r->scene.gr_bins : 0;
	case GF_HIST_CTHETA: case GF_HIST_CTHETA_THEORY:
		return obs_angles_blocks(r->obs[OBS_ANGLES]) ? r->scene.angle_bins : 0;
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
	void *gr = r->obs[OBS_PAIR_DISTRIBUTION];
	const gf_blocks *k = which == GF_HIST_GR ? obs_gr_blocks(gr) : obs_angles_blocks(r->obs[OBS_ANGLES]);
	if (k->n == 0)
		return -ENODATA;
	double tau = hist_tau(r, which);
	int rc = hist_batch_means(k, nb, which == GF_HIST_GR ? obs_gr_norm(gr) : NULL, nb / M_PI, tau, value, err);
	return rc == -ENOMEM ? rc : 0;
}

int gf_run_crystal(const gf_run *r, gf_crystal_report *ret)
{
	const gf_crystal_report *c = obs_crystal_report(r->obs[OBS_CRYSTAL]);
	if (!c)
		return -ENODATA;
	*ret = *c;
	return 0;
}

int gf_run_profiles(const gf_run *r, double *y, double *density, double *u, double *shear,
		    double *T, double *cryst)
{
	int nb;
	double n;
	const double *sum = obs_crystal_profiles(r->obs[OBS_CRYSTAL], &nb, &n);
	if (!sum || n == 0)
		return -ENODATA;
	double *out[5] = { density, u, shear, T, cryst };
	for (int b = 0; b < nb; b++) {
		if (y)
			y[b] = -0.5 + (b + 0.5) / nb;
		for (int q = 0; q < 5; q++)
			if (out[q])
				out[q][b] = sum[q * nb + b] / n;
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
	case GF_AVG_T_LOCAL: case GF_AVG_N1_LOCAL: case GF_AVG_N1_K_LOCAL:
		return (o & GF_OBS_LOCAL_FLOW) != 0;
	case GF_AVG_MU: case GF_AVG_F_MU: case GF_AVG_SHEAR_WORK:
		return (o & GF_OBS_STRESS) && shear;
	default: return (o & GF_OBS_STRESS) != 0;
	}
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

/* Independent samples of the shear mode a range must hold before gamma_cal
 * (the mode's sin amplitude) has a trusted error: twice GF_MIN_NEFF, i.e.
 * 80 mode times, by the longest of the three measured times of the mode
 * (a_c's, a_s's, gamma_cal's own).  The mode decays in ~500/gamma at the
 * default scene (docs/errors.md, "gamma_cal's trust"), and a run covering
 * 10-40 such times measures that to +-40-60 %, so a rule of 40 by the mean
 * trusted just the replicas whose tau, and error, came out low (K = 32 at the
 * default length: 2 trusted, reported/scatter 0.48; at 4 times the length
 * 80 by the mean still trusted 2 of 16 at 0.54).  The three are estimates
 * of one time, and all must pass. */
#define MODE_NEFF (2 * GF_MIN_NEFF)

/* The measured decay time of the box's longest shear mode over the first
 * upto elementary blocks, in elementary blocks: the mean integrated
 * autocorrelation time of its cos and sin amplitudes (the same quantity by
 * the box's translation symmetry in y; for an exponential decay, the
 * exponential time), the longer of the two in g->mode_max (floor if that is
 * longer) and the range's length in g->mode_len.  g->mode_ok: both
 * amplitudes' errors are trusted and the range holds MODE_NEFF independent
 * samples of the mode by mode_max.  NAN (and 0) where it is not measured (no
 * shear, no shear_rate observable). */
static double mode_tau(const gf_run *r, uint64_t upto, double floor, guard *g)
{
	double tau = 0, len = 0, tmax = floor;
	g->mode_ok = 0;
	g->mode_max = g->mode_len = NAN;
	if (!avg_measured(r, GF_AVG_GAMMA_CAL))
		return NAN;
	int ok = 1;
	for (int k = 0; k < 2; k++) {
		avg_ctx c = { r, k };
		gf_estimate e;
		if (gf_blocks_estimate(r->blk, upto, mode_fn, &c, &e) < 0 || !isfinite(e.tau))
			return NAN;
		ok &= e.status == GF_ERR_OK;
		tau += 0.5 * e.tau;
		tmax = e.tau > tmax ? e.tau : tmax;
		len = (double)e.blocks * (double)r->blk->width;
	}
	g->mode_max = tmax;
	g->mode_len = len;
	g->mode_ok = ok && len / (2 * tmax) >= MODE_NEFF;
	return tau;
}

static void guard_range(const gf_run *r, uint64_t upto, guard *g)
{
	avg_ctx c = { r, GF_AVG_T };
	slow_spec sp;
	/* a prefix (a row of the error-against-run-time table) is judged by the
	 * longer of its own mode time and the whole measurement's: the first
	 * half of a run that happened to look short-correlated is not (K = 32,
	 * default scene: 2 replicas at 1/2 with 25/gamma against 105/gamma over
	 * the whole run, reported/scatter 0.29) */
	double floor = 0;
	if (upto < r->blk->total) {
		guard whole;
		mode_tau(r, UINT64_MAX, 0, &whole);
		if (isfinite(whole.mode_max))
			floor = whole.mode_max;
	}
	g->mode_tau = mode_tau(r, upto, floor, g);
	g->have_t = avg_measured(r, GF_AVG_T) &&
		gf_blocks_estimate_slow(r->blk, upto, avg_fn, &c, slow_init(r, &sp), &g->t) == 0;
	g->covered = 1;
	if (avg_measured(r, GF_AVG_MU)) {
		uint64_t m = upto / r->blk->width;
		int mb = m < (uint64_t)r->blk->n ? (int)m : r->blk->n;
		double *sums = r->row;   /* scratch: no block closes meanwhile */
		for (int v = 0; v < r->nvar; v++)
			sums[v] = prefix_sum(r->blk, mb, v);
		double mu = avg_value(r, GF_AVG_MU, sums), dur = sums[V_DUR] * r->gs;
		double tau_box = r->n / (16.0 * M_PI * mu);
		g->covered = mb > 0 && mu > 0 && dur >= 2.0 * GF_MIN_NEFF * tau_box;
	}
}

/* k: the average (-1 for a histogram bin).  gamma_cal is the shear mode's
 * sin amplitude (their block means correlate by 0.9), so its error is
 * trusted only if the mode's is and the range holds MODE_NEFF samples by
 * gamma_cal's own tau too: a replica whose gamma_cal alone looks
 * short-correlated is the one whose tau is underestimated. */
static int mode_holds(const guard *g, const gf_estimate *e, double share);

static void slow_guard(gf_estimate *e, int k, const guard *g)
{
	int gcal_short = k == GF_AVG_GAMMA_CAL && !mode_holds(g, e, 1.0);
	if (e->status == GF_ERR_OK && (!g->covered || (g->have_t && g->t.status != GF_ERR_OK) ||
				       gcal_short)) {
		e->status = GF_ERR_TOO_SHORT;
		e->err = NAN;
	}
}

/* Whether share of the range holds MODE_NEFF mode times by the longest of
 * the mode's and gamma_cal's own times (e->tau; NAN counts as none).
 * slow_guard asks it of the whole range (share 1); gamma_cal's drift of each
 * half (share 1/2): a half that holds fewer has a too small error and
 * inflates |z|. */
static int mode_holds(const guard *g, const gf_estimate *e, double share)
{
	double t = e->tau > g->mode_max ? e->tau : g->mode_max;
	return g->mode_ok && share * g->mode_len / (2 * t) >= MODE_NEFF;
}

/* Every run.target_error entry reached by a trusted error (an error that
 * is "too short to tell" never stops a run). */
int run_targets_reached(const gf_run *r)
{
	int any = 0;
	for (int k = 0; k < GF_AVG_COUNT; k++) {
		if (!(r->scene.target_error[k] > 0))
			continue;
		any = 1;
		gf_estimate est;
		guard g;
		guard_range(r, r->blk->total, &g);
		if (avg_estimate(r, k, r->blk->total, &est) < 0)
			return 0;
		slow_guard(&est, k, &g);
		if (est.status != GF_ERR_OK || !(est.err <= r->scene.target_error[k]))
			return 0;
	}
	return any;
}

/* Sum of variable v over the first m stored blocks. */
static double prefix_sum(const gf_blocks *b, int m, int v)
{
	double s = 0;
	for (int k = 0; k < m && k < b->n; k++)
		s += b->sum[(size_t)k * b->nvar + v];
	return s;
}

/* The shear mode's cos and sin amplitudes and energy (V_MC, V_MS, V_ME) as
 * slow variables of the main blocks, where they are sampled (the shear_rate
 * observable under shear); none otherwise.  The histograms' super-blocks
 * (hist.h) are batch means and go without. */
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

/* Estimate of average k over the first upto elementary blocks (from the
 * main blocks; g(sigma+) too: two of their variables); -1 if none. */
static int avg_estimate(const gf_run *r, int k, uint64_t upto, gf_estimate *e)
{
	avg_ctx c = { r, k };
	slow_spec sp;
	const gf_slow *sl = slow_init(r, &sp);
	return gf_blocks_estimate_slow(r->blk, upto, avg_fn, &c, sl, e) < 0 ? -1 : 0;
}

static int avg_drift(const gf_run *r, int k, double *z)
{
	avg_ctx c = { r, k };
	slow_spec sp;
	const gf_slow *sl = slow_init(r, &sp);
	double f1, f2;
	return gf_blocks_drift_slow(r->blk, avg_fn, &c, sl, &f1, &f2, z);
}

/* Value of average k from one block's own sums (row q of the main blocks). */
static double block_value(const gf_run *r, int k, int q)
{
	return avg_value(r, k, r->blk->sum + (size_t)q * r->blk->nvar);
}

int gf_run_avg_blocks(const gf_run *r, int k, double *time, double *value, uint64_t *collisions,
		      uint64_t *ret_width)
{
	if (k < 0 || k >= GF_AVG_COUNT)
		return -EINVAL;
	if (!avg_measured(r, k))
		return -ENODATA;
	const gf_blocks *b = r->blk;
	if (ret_width)
		*ret_width = b->width;
	if (b->n == 0)
		return 0;
	/* the measurement's start: the engine's accumulators run from the last
	 * elementary block's close; before it lie the stored and the pending
	 * blocks' durations */
	const gf_engine *e = r->eng;
	double t = engine_abs_time(e, e->acc_t) - e->A.duration - b->pending[V_DUR];
	for (int q = 0; q < b->n; q++)
		t -= b->sum[(size_t)q * b->nvar + V_DUR];
	for (int q = 0; q < b->n; q++) {
		t += b->sum[(size_t)q * b->nvar + V_DUR];
		if (time)
			time[q] = t * r->gs;
		if (value)
			value[q] = block_value(r, k, q);
		if (collisions)
			collisions[q] = r->meas_start + (uint64_t)(q + 1) * b->width * r->block_len;
	}
	return b->n;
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

/* The error against run time: 1/16, 1/8, ..., 1 of the measured blocks
 * (ret->have filled). */
static void report_rows(const gf_run *r, gf_report *ret)
{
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
		ret->tau_time[k] = e->tau * time_per_el;
		ret->tau_collisions[k] = e->tau * coll_per_el;
		double z;
		if (avg_drift(r, k, &z) == 0 && isfinite(z) && (k != GF_AVG_GAMMA_CAL || mode_holds(&tg, e, 0.5)))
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
	report_rows(r, ret);
	run_stop_reason(r, ret);
}
