/* engine_new.c - creating and freeing an engine.
 *
 * The configuration checked, the disks placed (init.c) and, from a lattice,
 * melted by the engine itself, the clock reset and the cells built for the
 * dynamics in force; the RNG set from the seed.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef __GLIBC__
#include <malloc.h>   /* malloc_trim */
#endif

#include <gsl/gsl_errno.h>
#include "engine_impl.h"
#include "lees_edwards.h"
#include "bigmem.h"

/* Above this many disks the event loop prefetches along the next events
 * (engine.c, prefetch_next) and the calendar keeps PREFETCH_AHEAD of them
 * in its near run for it.  Measured (docs/benchmarks-engine.md section
 * 21): +75-110 % at N = 10^6, +7-20 % at 10^5; at 3 10^4 +5 % in list
 * mode (nu = 0.8) but -7 % in cell mode (0.5), at 10^4 and below nothing
 * or a loss (the records are in the L2 there). */
#define PREFETCH_N 50000
#define PREFETCH_AHEAD 6
/* List mode without shear: above this many disks a re-base re-sorts the
 * storage by cell (and so builds the lists anew); at most this many keep
 * their storage order and lists through it (about 0.8 MB of records,
 * lists and calendar: the L2).  docs/benchmarks-engine.md section 14. */
#define RESORT_LISTS_N 4096

/* Set the dynamics in force (restitution, shear) and rebuild from a
 * synchronous state at local time 0. */
static int engine_configure(gf_engine *e, double restitution, double gamma, int lists)
{
	e->e = restitution;
	e->gamma = gamma;
	origin_refresh(e);
	e->epoch_half = gamma > 0 ? 0.5 / gamma : INFINITY;
	e->nlist = lists && nlist_wanted(e);
	cell_geometry(e);   /* (may turn the lists off: a grid too small) */
	if (!e->small && cells_alloc(e) < 0)
		return -ENOMEM;
	if (!e->nlist)
		nlist_free(e);
	else if (nlist_alloc(e) < 0)
		return -ENOMEM;
	engine_rebuild(e);
	return 0;
}

static void reset_clock(gf_engine *e)
{
	for (int32_t i = 0; i < e->n; i++) {
		e->p[i].t = 0.0;
		e->d[i].t_last = -INFINITY;
		e->d[i].ncoll = 0;
	}
	e->now = 0.0;
	e->epoch = 0;
	e->base = e->base_c = 0.0;
	origin_refresh(e);
	e->ncollisions = e->nevents = e->ntc = 0;
	e->last_i = e->last_j = -1;
	e->last_t = NAN;
	e->win_count = 0;
	e->win_start = 0.0;
	e->win_avg = 0.0;
	e->acc_t = 0.0;
	memset(&e->A, 0, sizeof(e->A));
}

int engine_set_simd(gf_engine *e, int level)
{
	e->simd = SIMD_SCALAR;
#if GF_HAVE_AVX2
	__builtin_cpu_init();
	if (level >= SIMD_AVX2 && __builtin_cpu_supports("avx2"))
		e->simd = SIMD_AVX2;
#endif
#if GF_HAVE_AVX512
	/* (libgcc's test includes the OS's saving of the zmm registers) */
	if (level >= SIMD_AVX512 && e->simd == SIMD_AVX2 && __builtin_cpu_supports("avx512f") &&
	    __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl"))
		e->simd = SIMD_AVX512;
#endif
	return e->simd;
}

/* cfg's re-base interval is 0 (the default) or 1 to GF_REBASE_MAX_PER_DISK N
 * (gf_engine_new, engine_branch). */
int engine_rebase_check(const gf_engine_config *cfg, char *err, size_t errlen)
{
	if (cfg->rebase_every <= GF_REBASE_MAX_PER_DISK * (uint64_t)cfg->n)
		return 0;
	snprintf(err, errlen, "engine configuration rebase_every = %llu collisions is out of range "
		 "(0 for the default, or 1 to %d N = %llu: local times, and the round-off they "
		 "carry, grow with it)", (unsigned long long)cfg->rebase_every, GF_REBASE_MAX_PER_DISK,
		 (unsigned long long)(GF_REBASE_MAX_PER_DISK * (uint64_t)cfg->n));
	return -EINVAL;
}

/* The re-base interval cfg asks for (gf_engine_config.rebase_every). */
uint64_t engine_rebase_every(const gf_engine_config *cfg)
{
	return cfg->rebase_every ? cfg->rebase_every : GF_REBASE_PER_DISK * (uint64_t)cfg->n;
}

/* Allocate an engine for cfg with no state yet. */
gf_engine *engine_alloc(const gf_engine_config *cfg)
{
	gf_engine *e = calloc(1, sizeof(*e));
	if (!e)
		return NULL;
	e->cfg = *cfg;
	e->cb_next = e->cb;   /* no observers yet: collide() writes slot 0 */
	e->n = (int32_t)cfg->n;
	e->sigma = sqrt(4.0 * cfg->area_fraction / (M_PI * (double)cfg->n));
	e->sigma2 = e->sigma * e->sigma;
	e->tc = cfg->tc_time;
	e->acc = cfg->acc_flags;
	e->win_len = (uint64_t)(e->n > 1000 ? e->n : 1000);
	e->rebase_every = engine_rebase_every(cfg);
	engine_set_simd(e, SIMD_BEST);
	e->prefetch = e->n > PREFETCH_N;
	e->resort_lists = e->n > RESORT_LISTS_N;
	e->d = big_alloc(sizeof(*e->d) * (size_t)e->n);
	e->p = big_alloc(sizeof(*e->p) * (size_t)e->n);
	if (e->d)
		memset(e->d, 0, sizeof(*e->d) * (size_t)e->n);
	if (e->p)
		memset(e->p, 0, sizeof(*e->p) * (size_t)e->n);
	/* GSL's default handler aborts on an error (here: gsl_rng_alloc out of
	 * memory); the library reports its errors itself */
	gsl_set_error_handler_off();
	e->rng = gsl_rng_alloc(gsl_rng_mt19937);
	if (e->d)
		for (int32_t i = 0; i < e->n; i++)
			e->d[i].id = i;
	if (!e->d || !e->p || !e->rng || calendar_init(&e->cal, e->n + 1) < 0)
		return gf_engine_free(e);
	if (e->prefetch)
		calendar_set_ahead(&e->cal, PREFETCH_AHEAD);
	gsl_rng_set(e->rng, (unsigned long)(cfg->seed ^ (cfg->seed >> 32)));
	return e;
}

int gf_engine_new(const gf_engine_config *cfg, gf_engine **ret, char *err, size_t errlen)
{
	int r;
	if (cfg->n < 2 || cfg->n > INT32_MAX - 1 || !(cfg->area_fraction > 0) ||
	    !(cfg->area_fraction < GF_CLOSE_PACKING) || !(cfg->restitution >= 0) ||
	    !(cfg->restitution <= 1) || !(cfg->shear_rate >= 0) || !(cfg->tc_time >= 0) ||
	    !(cfg->temperature > 0) || !isfinite(cfg->shear_rate) || cfg->neighbour < GF_NEIGHBOUR_AUTO ||
	    cfg->neighbour > GF_NEIGHBOUR_LISTS) {
		snprintf(err, errlen, "engine configuration out of range (N=%lld, nu=%g, e=%g, rate=%g, "
			 "tc=%g, T=%g, neighbour mode %d: 0-2)", (long long)cfg->n,
			 cfg->area_fraction, cfg->restitution, cfg->shear_rate, cfg->tc_time,
			 cfg->temperature, cfg->neighbour);
		return -EINVAL;
	}
	if ((r = engine_rebase_check(cfg, err, errlen)) < 0)
		return r;
	gf_engine *e = engine_alloc(cfg);
	if (!e) {
		snprintf(err, errlen, "out of memory for %lld disks", (long long)cfg->n);
		return -ENOMEM;
	}
	reset_clock(e);

	int lattice;
	r = init_positions(e, err, errlen);
	if (r < 0)
		goto fail;
	lattice = r;   /* 1 if the disks start on a lattice */
	if (lattice && cfg->melt > 0) {
		/* melt: elastic, unsheared, T0, then keep the fluctuations */
		init_velocities(e, cfg->temperature, 0.0);
		r = engine_configure(e, 1.0, 0.0, 0);   /* cells: the lattice starts as they were */
		if (r < 0)
			goto oom;
		uint64_t m = (uint64_t)(cfg->melt * (double)e->n);
		/* and the re-bases of format 5's engine: every start is the one of before */
		e->rebase_every = GF_REBASE_PER_DISK_V5 * (uint64_t)e->n;
		r = engine_run(e, m, INFINITY);
		e->rebase_every = engine_rebase_every(cfg);
		if (r < 0) {
			snprintf(err, errlen, "melting the initial lattice failed: %s", e->err);
			goto fail;
		}
		engine_sync(e, e->now, e->now);
		for (int32_t i = 0; i < e->n; i++)
			le_wrap(&e->p[i].x, &e->p[i].y, &e->p[i].vx, 0.0, 0.0);
		/* the melted state has the fluctuations; add the shear profile */
		init_velocities(e, cfg->temperature, -1.0);
		for (int32_t i = 0; i < e->n; i++)
			e->p[i].vx += cfg->shear_rate * e->p[i].y;
	} else {
		init_velocities(e, cfg->temperature, cfg->shear_rate);
	}
	reset_clock(e);
	r = engine_configure(e, cfg->restitution, cfg->shear_rate, 1);
	if (r < 0)
		goto oom;
	if (e->failed) {
		snprintf(err, errlen, "initial state rejected: %s", e->err);
		r = -EDOM;
		goto fail;
	}
#ifdef __GLIBC__
	/* the start's temporaries (lattice sites, Monte Carlo cells: some 4 MB at
	 * N = 10^6) fall below malloc's raised mmap threshold and would stay in
	 * the process after their free: ~4 bytes per disk for nothing */
	malloc_trim(0);
#endif
	*ret = e;
	return 0;
oom:
	snprintf(err, errlen, "out of memory for the cells of %lld disks", (long long)cfg->n);
fail:
	gf_engine_free(e);
	return r;
}

gf_engine *gf_engine_free(gf_engine *e)
{
	if (!e)
		return NULL;
	calendar_done(&e->cal);
	if (e->rng)
		gsl_rng_free(e->rng);
	free(e->cellv);
	free(e->cnt);
	free(e->xo);
	free(e->p);
	free(e->cand);
	nlist_free(e);
	free(e->d);
	free(e);
	return NULL;
}
