/* branch.c - extend a run, or branch a new run from another run's configuration.
 *
 * The service issue (#11 items 1 and 2).  Extending changes only the keys
 * that say how long a run goes on (gf_scene_extend_check); branching keeps
 * the parent's disks (positions and velocities, bit for bit) and gives them
 * other dynamics (engine_branch, called by gf_run_branch in run.c).
 *
 * Why the branch's clock does not start at 0: under shear the parent's
 * disks sit in a Lees-Edwards box whose images are displaced by the offset
 * tau = gamma t (mod 1) of the parent's time.  Resetting the offset to 0
 * would move the images and could make disks near y = +-1/2 overlap their
 * neighbours' images.  So the branch starts at the time where its own
 * offset equals the parent's: t0 = tau / gamma' (plus 1/gamma' when tau < 0),
 * a time in [0, 1/gamma').  For the same reason a branch cannot switch the
 * shear on or off.  Pure computation: no I/O (src/core).
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "engine_impl.h"
#include "granflow/scene_keys.h"

/* The keys that may change when a run is extended: they say when it ends
 * and how it is saved, nothing of what it computes up to there. */
static int extend_key(const char *name)
{
	static const char *const keys[] = { "run.measure", "run.target_error", "run.until_time",
					    "run.stop_after_crystal" };
	for (size_t k = 0; k < sizeof(keys) / sizeof(keys[0]); k++)
		if (!strcmp(name, keys[k]))
			return 1;
	return !strncmp(name, "snapshots.", 10);
}

int gf_scene_key_differs(const gf_scene *a, const gf_scene *b, int k)
{
	const gf_scene_key *key = &gf_scene_keys[k];
	const char *p = (const char *)a + key->offset, *q = (const char *)b + key->offset;
	if (key->type == GF_KEY_STRING)
		return strncmp(p, q, key->size) != 0;
	return memcmp(p, q, key->size) != 0;
}

int gf_scene_extend_check(const gf_scene *old, const gf_scene *s, int *ret_key, char *err,
			  size_t errlen)
{
	for (int k = 0; k < GF_SCENE_NKEYS; k++) {
		if (!gf_scene_key_differs(old, s, k) || extend_key(gf_scene_keys[k].name))
			continue;
		if (ret_key)
			*ret_key = k;
		snprintf(err, errlen, "key '%s' differs from the snapshot's; extending a run may change "
			 "only run.measure, run.target_error, run.until_time, run.stop_after_crystal "
			 "and snapshots.* (granflowd --from SNAPSHOT starts a new run with other "
			 "dynamics)", gf_scene_keys[k].name);
		return -EINVAL;
	}
	if (ret_key)
		*ret_key = -1;
	return 0;
}

/* Every disk at local time `now`: positions advanced, nothing else. */
static void sync_all(gf_engine *e)
{
	for (int32_t i = 0; i < e->n; i++) {
		gf_pos *d = &e->p[i];
		double u = e->now - d->t;
		d->x += d->vx * u;
		d->y += d->vy * u;
		d->t = e->now;
	}
}

/* The new clock: local time t1 in epoch `epoch` (under shear), or 0 with
 * base 0 (without); every disk's own time moves with it. */
static void set_clock(gf_engine *e, double gamma)
{
	double t1 = 0.0;
	int64_t epoch = 0;
	if (gamma > 0) {
		double tau = e->gamma * e->now;    /* the parent's offset, in [-1/2, 1/2] */
		/* the same shear rate keeps the local time, so tau stays bit for bit */
		t1 = gamma == e->gamma ? e->now : tau / gamma;
		epoch = t1 < 0 ? 1 : 0;
	}
	for (int32_t i = 0; i < e->n; i++) {
		gf_disk *d = &e->d[i];
		d->t_last = isfinite(d->t_last) ? d->t_last - e->now + t1 : d->t_last;
		d->ncoll = 0;
		e->p[i].t = t1;
	}
	e->now = t1;
	e->epoch = epoch;
	e->base = e->base_c = 0.0;
	e->gamma = gamma;
	e->epoch_half = gamma > 0 ? 0.5 / gamma : INFINITY;
	origin_refresh(e);
}

int engine_branch(gf_engine *e, const gf_engine_config *cfg, char *err, size_t errlen)
{
	if ((cfg->shear_rate > 0) != (e->gamma > 0)) {
		snprintf(err, errlen, "shear.rate = %g: a branch of a run %s shear must keep it %s "
			 "(the parent's Lees-Edwards images fix where the disks may sit)",
			 cfg->shear_rate, e->gamma > 0 ? "with" : "without", e->gamma > 0 ? "on" : "off");
		return -EINVAL;
	}
	if (e->failed) {
		snprintf(err, errlen, "the parent run failed: %s", e->err);
		return -EINVAL;
	}
	int r = engine_rebase_check(cfg, err, errlen);
	if (r < 0)
		return r;
	/* the parent run's collision observers point into the parent: the
	 * branch's run attaches its own */
	e->nobs = 0;
	e->cb_next = e->cb;
	sync_all(e);
	/* a shear rate of its own: the peculiar velocities stay, the profile is the new one */
	if (cfg->shear_rate != e->gamma)
		for (int32_t i = 0; i < e->n; i++)
			e->p[i].vx += (cfg->shear_rate - e->gamma) * e->p[i].y;
	set_clock(e, cfg->shear_rate);
	e->cfg = *cfg;
	e->e = cfg->restitution;
	e->tc = cfg->tc_time;
	e->acc = cfg->acc_flags;
	e->rebase_every = engine_rebase_every(cfg);   /* a new run: the interval its configuration asks for */
	e->ncollisions = e->nevents = e->ntc = 0;
	e->last_i = e->last_j = -1;
	e->last_t = NAN;
	e->win_count = 0;
	e->win_start = engine_abs_time(e, e->now);
	e->win_avg = 0.0;
	e->acc_t = e->now;
	memset(&e->A, 0, sizeof(e->A));
	gsl_rng_set(e->rng, (unsigned long)(cfg->seed ^ (cfg->seed >> 32)));
	engine_rebuild(e);
	return 0;
}
