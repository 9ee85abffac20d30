/* observe.h - the observe layer: every observable as one module of its own.
 *
 * An observable (one file here) owns its block variables, its value
 * functions and its rows of the state table, and sees of the run only what
 * it asks for: the collisions the engine hands out (gf_collision: pair,
 * impulse, contact vector, time; in batches, all of them before
 * gf_engine_advance returns), the series tick (every
 * sampling.series_every collisions, with the synchronous state if it asks
 * for it), the structure tick (every STRUCT_PER_DISK collisions per disk,
 * with the synchronous state), the start of the measurement and the close
 * of each elementary block.  The run (src/core/run*.c) drives them through the table
 * obs_table (registry.c) and knows none of their physics; the engine knows
 * nothing of them but the collision hook (gf_engine_observe).
 *
 * Adding an observable: its file here with its obs_def, one row in
 * obs_table, its GF_OBS_* bit and GF_AVG_* entries in granflow.h (the
 * public arrays are sized by them) and their rows in scene.c's avg_info.
 * Part of libgranflow_core: pure computation, no I/O.
 */
#ifndef GF_OBSERVE_H
#define GF_OBSERVE_H

#include <stddef.h>
#include <stdint.h>
#include "granflow/granflow.h"
#include "granflow/stats.h"
#include "../core/state_impl.h"
#include "../core/blob.h"

/* The main blocks' first variables, in the order state format 3 saved
 * them (blocks/main); an observable added since appends its own after
 * V_LEGACY (obs_def.nvar), only in scenes that list it. */
enum { V_DUR, V_KXX, V_KXY, V_KYY, V_CXX, V_CXY, V_CYY, V_DISS, V_NCOLL, V_TH, V_NUP,
       V_NG, V_G, V_NS, V_PSI, V_CRY,
       /* the box's longest shear mode (k = 2 pi / L): samples, the cos and sin
	* amplitudes of the peculiar u_x(y) / (gamma L) and their squares' sum */
       V_NM, V_MC, V_MS, V_ME, V_LEGACY };

/* What an observable sees of the run. */
typedef struct obs_run {
	const gf_scene *scene;
	gf_engine *eng;
	int n;
	double sigma, gs;         /* gs: the shear rate used for scaling (1 without shear) */
	int measuring;            /* the run is in GF_PHASE_MEASURING */
	gf_series *series;        /* the run's series, GF_SERIES_COUNT of them */
	const double *xy, *v;     /* at a tick of an observable with needs_state
				   * OBS_STATE_FULL: the synchronous state
				   * (gf_engine_state), else NULL */
	const double *y, *vx;     /* at a series tick of one with OBS_STATE_PROFILE: the
				   * state's y and v_x columns (gf_engine_profile) */
} obs_run;

/* obs_def.needs_state: what its series tick reads of the synchronous state */
enum { OBS_STATE_NONE, OBS_STATE_FULL, OBS_STATE_PROFILE };

typedef struct obs_def {
	const char *name;         /* its name in the scene's observables list */
	unsigned bit;             /* GF_OBS_* */
	unsigned on;              /* runs when the scene lists any of these bits */
	int (*nvar)(const gf_scene *s); /* main-block variables it appends (NULL: none, legacy slots) */
	size_t size;              /* its own state, zeroed, allocated for every run */
	/* Set up for the run (c->scene; var0: its first appended variable):
	 * 0, or -errno with one sentence in err. */
	int (*init)(void *self, const obs_run *c, int var0, char *err, size_t errlen);
	void (*done)(void *self);
	gf_collisions_fn collisions;  /* the collisions, a batch at a time, in order
				       * (ctx = self; gf_engine_observe_batch); NULL: none */
	int needs_state;              /* its tick reads c->xy, c->v (OBS_STATE_FULL) or
				       * only c->y, c->vx (OBS_STATE_PROFILE) */
	void (*tick)(void *self, const obs_run *c);         /* series tick */
	/* Structure tick (every STRUCT_PER_DISK collisions per disk, from the
	 * start, with the synchronous state in c->xy, c->v): the samples too
	 * costly for every series tick (pair distances, neighbour bonds). */
	void (*structure)(void *self, const obs_run *c);
	void (*start)(void *self, const obs_run *c);        /* measuring begins */
	/* An elementary block closes: add its sums to the row x (the main
	 * blocks' variables) and begin the next block. */
	void (*block)(void *self, const obs_run *c, double *x);
	/* Its rows of the state table; active: the scene lists it (a format-3
	 * row it had in every scene is declared either way). */
	void (*state)(void *self, gf_state *st, int active);
	/* Digest of what it holds outside the main blocks (0 fields: NULL). */
	uint64_t (*digest)(const void *self, uint64_t h);
	/* The averages it gives (-1 terminated) and their value from summed
	 * main-block variables s (paper units). */
	const int *avgs;
	double (*value)(const void *self, const obs_run *c, int avg, const double *s);
} obs_def;

/* The registry (registry.c): every observable, in the order they run. */
enum { OBS_TEMPERATURE, OBS_STRESS, OBS_SHEAR_RATE, OBS_ANGLES, OBS_LOCAL_FLOW, OBS_PAIR_DISTRIBUTION,
       OBS_CRYSTAL, OBS_NDEFS };
extern const obs_def *const obs_table[OBS_NDEFS];
/* The observable that gives average avg (its index in obs_table), or -1. */
int obs_of_avg(int avg);

/* Helpers the observables share (run_state.c, run_series.c). */
void obs_state_blocks(gf_state *st, const char *mod, gf_blocks *k, const char *what);
void obs_series_push(gf_series *s, uint64_t step, double t, double v);
/* The series' allocator (realloc; tests inject failures through it). */
extern void *(*obs_series_realloc)(void *, size_t);

/* Stress in the paper's units from summed variables: the kinetic and
 * collisional tensors (xx, xy, yy), rho_p sigma^2 gamma^2, and T. */
typedef struct obs_tensors { double k[3], c[3], T; } obs_tensors;
void obs_stress_of(const obs_run *c, const double *s, obs_tensors *ret);

/* The collision-angle observable's C(theta) blocks (NULL if not measured). */
gf_blocks *obs_angles_blocks(void *self);
/* The bin of the contact direction (kx, ky) folded into [0, pi) for the
 * collision-angle observable's state self, where that is surely the one
 * atan2 gives; -1 where atan2 must decide (for tests). */
int angles_bin_fast(const void *self, double kx, double ky);
/* atan2(a, b) for a, b > 0 as theta_av's sum takes it (for tests: within
 * about 1 ulp of atan2). */
double angles_atan_pos(double a, double b);
/* atan_pos on four lanes at once as the batch takes it (for tests: bitwise
 * angles_atan_pos on each). */
void angles_atan_pos4(const double a[4], const double b[4], double ret[4]);
extern const obs_def obs_angles;
/* sin and cos of 2 pi y as the shear mode computes them (shear_rate.c; for
 * tests: within about 1 ulp of the exact values). */
void shear_rate_sincos_2pi(double y, double *s, double *c);

/* The pair-distribution observable's g(r) super-blocks (NULL if not
 * measured), its normalisation (g_b = counts_b norm[b] / samples), its
 * first main-block variable, and g(sigma+)'s weighted sum of counts. */
gf_blocks *obs_gr_blocks(void *self);
const double *obs_gr_norm(const void *self);
int obs_gr_var0(const void *self);
double obs_gr_contact_sum(const void *self, const double *counts);
/* The crystal observable's latest status (NULL before the first), and its
 * profile sums (5 x *ret_bins, over *ret_n samples; NULL if not measured). */
const gf_crystal_report *obs_crystal_report(const void *self);
const double *obs_crystal_profiles(const void *self, int *ret_bins, double *ret_n);

/* The local-flow observable's sums (local_flow.c), for tests: add one
 * configuration to p (L_BINS + 3 nb values: ticks, sum c (x) c, per slab
 * disks and sum c), and K_local per tick (xx, xy, yy) from them. */
void local_flow_add(double *p, int nb, const double *xy, const double *v, int n, double gamma);
void local_flow_kinetic(const double *p, int nb, double ret[3]);

#endif
