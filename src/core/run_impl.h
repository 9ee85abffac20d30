/* run_impl.h - the run's state, shared by run.c and the files split from it (core internal).
 *
 * run.c (set-up, phases, the step loop), run_series.c, run_report.c and
 * run_state.c each own a part of struct gf_run's work;
 * the observables' own state is theirs (src/observe/), reached through
 * obs_table and r->obs.
 */
#ifndef GF_RUN_IMPL_H
#define GF_RUN_IMPL_H

#include <stdint.h>
#include "granflow/granflow.h"
#include "granflow/stats.h"
#include "engine_impl.h"
#include "granflow/scene_keys.h"
#include "granflow/structure.h"
#include "state_impl.h"
#include "../observe/observe.h"
#include "hist.h"

#define BLOCK_CAP GF_RUN_BLOCKS_MAX
/* collisions per disk between structure ticks (g(r), psi6, crystal status):
 * one g(r) sample costs about 80 pair distances per disk, so sampling more
 * often would cost more than the dynamics; configurations this far apart
 * are still strongly correlated, so little is lost */
#define STRUCT_PER_DISK 5

/* The main blocks' variables: observe.h's V_* (V_LEGACY of them), then
 * those of the observables added since that the scene lists. */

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
	int nvar;                  /* variables of the main blocks */
	double *row;               /* nvar: the block being closed */
	void *obs[OBS_NDEFS];      /* each observable's own state (src/observe/) */
	double wall_mark;          /* wall clock at the last block end */
	int wall_started;
	int targets_met;
	gf_series series[GF_SERIES_COUNT];
	double *xy, *v;            /* the synchronous state at a sample */
	double *py, *pvx;          /* its y and v_x columns (gf_engine_profile) at a series tick */
	uint64_t next_struct;      /* collision count of the next structure tick */
	uint64_t scene_hash;       /* scene_hash(&scene): a loaded state must carry the same */
};

static inline int wants(const gf_run *r, unsigned obs) { return (r->scene.observables & obs) != 0; }
/* Does the scene list observable k of obs_table? */
static inline int obs_active(const gf_run *r, int k) { return wants(r, obs_table[k]->on); }

/* The observables' view of the run. */
static inline obs_run obs_view(const gf_run *r, const double *xy, const double *v)
{
	obs_run c = { .scene = &r->scene, .eng = r->eng, .n = r->n, .sigma = r->sigma, .gs = r->gs,
		      .measuring = r->phase == GF_PHASE_MEASURING, .series = (gf_series *)r->series,
		      .xy = xy, .v = v, .y = r->py, .vx = r->pvx };
	return c;
}

/* run.c */
int run_create(const gf_scene *s, gf_run **ret, char *err, size_t errlen);
int run_alloc(gf_run *r, char *err, size_t errlen);
void run_stop_reason(const gf_run *r, gf_report *ret);
/* run_series.c */
int series_init(gf_series *s, int64_t every);
void series_done(gf_series *s);
int series_reserve(gf_series *s, int64_t cap);
void run_series_table(gf_state *st, const char *mod, gf_series *s);
extern const char *const run_series_module[GF_SERIES_COUNT];
/* run_report.c */
int run_targets_reached(const gf_run *r);
/* run_state.c */
uint64_t run_scene_hash(const gf_scene *s);

#endif
