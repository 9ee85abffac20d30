/* granflow.h - the engine API: scene, event-driven engine, run driver, statistics.
 *
 * Everything declared here lives in libgranflow_core, which uses libm and GSL
 * only and performs no I/O.  Units are the paper's (Alam & Luding 2003,
 * section II): box side L = 1, shear rate gamma, disk mass m = 1,
 * sigma = sqrt(4 nu / (pi N)).  Errors are negative errno values; a
 * human-readable sentence is left in a caller-supplied or engine-owned
 * buffer, never printed.
 */
#ifndef GRANFLOW_GRANFLOW_H
#define GRANFLOW_GRANFLOW_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define GF_VERSION_STRING "0.1.0"
#define GF_CLOSE_PACKING  0.9068996821171089 /* pi / (2 sqrt 3) */

/* ------------------------------------------------------------------ scene */

/* Observables a scene may ask for (bit set). */
enum {
	GF_OBS_TEMPERATURE       = 1u << 0, /* T(t) series and time-averaged T */
	GF_OBS_SHEAR_RATE        = 1u << 1, /* gamma_cal(t) series and average */
	GF_OBS_STRESS            = 1u << 2, /* P^k, P^c, p, mu, N1..., f_p, f_mu, Z, dissipation */
	GF_OBS_PAIR_DISTRIBUTION = 1u << 3, /* g(r) */
	GF_OBS_COLLISION_ANGLES  = 1u << 4, /* C(theta), theta_av */
	GF_OBS_CRYSTAL           = 1u << 5, /* psi6, profiles, crystal status */
	GF_OBS_LOCAL_FLOW        = 1u << 6, /* T_local, N1_local, N1_k_local (needs stress) */
};
#define GF_OBS_COUNT 7

enum { GF_INIT_RANDOM = 0, GF_INIT_LATTICE = 1 };

/* Averaged quantities: index into gf_run_report arrays and target errors. */
enum {
	GF_AVG_T = 0,
	GF_AVG_GAMMA_CAL,
	GF_AVG_P,
	GF_AVG_MU,
	GF_AVG_N1,
	GF_AVG_N1_K,
	GF_AVG_N1_C,
	GF_AVG_F_P,
	GF_AVG_F_MU,
	GF_AVG_Z,
	GF_AVG_THETA_AV,
	GF_AVG_P_K_XX,
	GF_AVG_P_K_XY,
	GF_AVG_P_K_YY,
	GF_AVG_P_C_XX,
	GF_AVG_P_C_XY,
	GF_AVG_P_C_YY,
	GF_AVG_DISSIPATION,  /* collisional loss per area, units rho_p sigma^2 gamma^3 */
	GF_AVG_SHEAR_WORK,   /* -P_xy gamma, same units: equals DISSIPATION in steady state */
	GF_AVG_F_D,          /* dissipation / T^{3/2}, the paper's f_D */
	GF_AVG_COLL_FREQ,    /* collisions per disk per unit time */
	GF_AVG_G_CONTACT,    /* g(sigma+), extrapolated from g(r) (pair_distribution) */
	GF_AVG_PSI6,         /* global |<psi6>| (crystal) */
	GF_AVG_CRYSTALLINE,  /* fraction of crystalline disks (crystal) */
	/* averages added after state format 3 (a scene's run.target_error hash
	 * covers them only when set: GF_AVG_FORMAT3) */
	GF_AVG_T_LOCAL,      /* T about the measured profile (local_flow) */
	GF_AVG_N1_LOCAL,     /* N1 with the kinetic stress about it */
	GF_AVG_N1_K_LOCAL,   /* its kinetic part */
	GF_AVG_COUNT
};

#define GF_AVG_FORMAT3 (GF_AVG_CRYSTALLINE + 1)

/* The resolved scene: every key of DESIGN.md's scene file. */
typedef struct gf_scene {
	char name[128];
	/* particles */
	int64_t count;
	double area_fraction;
	int init;                /* GF_INIT_* */
	double temperature;      /* initial T of the Gaussian part (paper units) */
	double melt;             /* per disk: init lattice, elastic collisions; init random above 0.45, MC sweeps */
	/* collisions */
	double restitution;
	double tc_time;          /* TC model duration; 0 disables */
	/* shear */
	double shear_rate;       /* 0: periodic box without shear */
	/* run */
	uint64_t seed;
	double equilibrate;      /* collisions per disk, not measured */
	double measure;          /* collisions per disk measured; 0 = until stopped */
	double target_error[GF_AVG_COUNT]; /* 0 = none */
	double until_time;       /* simulated time (1/gamma) at which the run ends; 0 = off */
	double stop_after_crystal; /* end once a crystal episode has held this long (1/gamma); 0 = off */
	/* observables */
	unsigned observables;    /* GF_OBS_* bit set */
	/* sampling */
	int64_t series_every;    /* collisions between T(t), gamma_cal(t) samples */
	int profile_bins;
	double gr_rmax;          /* g(r) range in sigma */
	int gr_bins;
	int angle_bins;          /* C(theta) bins on [0, pi) */
	/* snapshots */
	double snap_every_collisions; /* 0 = only on request */
	double snap_every_seconds;    /* 0 = off */
	int snap_keep;
} gf_scene;

/* Fill *s with every documented default (the paper's Fig. 1 scene). */
void gf_scene_defaults(gf_scene *s);
/* Check ranges and consistency; on failure return -EINVAL and write one
 * sentence naming the key and the allowed range into err. */
int gf_scene_validate(const gf_scene *s, char *err, size_t errlen);
/* Name of an average (e.g. "N1_k") and its index; -1 if unknown. */
const char *gf_avg_name(int avg);
int gf_avg_lookup(const char *name);
/* Name of an observable bit (e.g. "stress") and lookup; 0 if unknown. */
const char *gf_obs_name(unsigned bit);
unsigned gf_obs_lookup(const char *name);
/* The series points' estimated cost against the collisions': T(t) is O(1),
 * but a series tick of an observable that reads the synchronous state
 * (shear_rate's binned velocity profile and shear mode, local_flow's slab
 * sums) passes over all N disks, about the work of N / GF_SERIES_DISKS_PER_COLLISION
 * collisions (docs/scene.md).  Returns that cost over the series_every
 * collisions between two ticks (0: no such observable); above 1 the
 * sampling, not the collisions, sets the run's speed, and msg (if given)
 * gets one sentence naming sampling.series_every and a value that keeps
 * the sampling under a tenth. */
#define GF_SERIES_DISKS_PER_COLLISION 40
double gf_scene_series_overhead(const gf_scene *s, char *msg, size_t len);

/* ----------------------------------------------------------------- engine */

typedef struct gf_engine gf_engine;

/* What the engine accumulates between two calls of gf_engine_take_accum:
 * the time integral of its own kinetic sums, the energy its collisions
 * lost and its collision counters.
 * Times are simulated times; tensors are raw sums in engine units
 * (m = 1, L = 1); gf_run converts to the paper's scaling.  Everything a
 * collision contributes beyond that (virial, angles) is the
 * observers' (gf_collision, src/observe/). */
typedef struct gf_accum {
	double duration;      /* simulated time covered */
	double kin[3];        /* integral over time of sum_i C_i (x) C_i: xx, xy, yy */
	double diss;          /* sum over collisions of the kinetic energy lost */
	uint64_t collisions;  /* collisions in the interval */
	uint64_t tc_elastic;  /* of which made elastic by the TC model */
} gf_accum;

/* Accumulator flags of the engine configuration.  The engine itself reads
 * only GF_ACC_KINETIC (the kinetic time integral); the other two record,
 * in the configuration and so in a saved state, which collision observers
 * the run attached (stress, collision angles). */
enum {
	GF_ACC_KINETIC   = 1u << 0,
	GF_ACC_VIRIAL    = 1u << 1,
	GF_ACC_ANGLES    = 1u << 2,
};

/* One collision as the engine hands it to its observers, after the
 * velocities changed (the observers see nothing else of the engine). */
typedef struct gf_collision {
	double t;             /* absolute simulated time */
	double kx, ky;        /* unit vector from disk 2 to disk 1 at contact */
	double kc;            /* k . c21 before the collision (> 0: approaching) */
	double J;             /* impulse on disk 1 along k, (1 + e) kc / 2 (m = 1) */
	double dist;          /* |r1 - r2| at contact */
	double dE;            /* kinetic energy lost */
	int32_t i, j;         /* the disks' identities */
	int tc;               /* 1 if the TC model made it elastic */
} gf_collision;
typedef void (*gf_collision_fn)(void *ctx, const gf_collision *c);
/* The collisions c[0 .. n-1], in the order they happened. */
typedef void (*gf_collisions_fn)(void *ctx, const gf_collision *c, int n);
#define GF_ENGINE_OBSERVERS 8
#define GF_ENGINE_BATCH 64   /* collisions the engine holds for its observers at most */

typedef struct gf_engine_config {
	int64_t n;
	double area_fraction;
	double restitution;
	double tc_time;
	double shear_rate;
	double temperature;
	double melt;          /* per disk: lattice start, elastic unsheared collisions; dense random start, MC sweeps */
	int init;
	uint64_t seed;
	unsigned acc_flags;   /* GF_ACC_* */
	int angle_bins;       /* the run's C(theta) bins (recorded, not used by the engine); 0 = none */
	int force_small;      /* tests: 1 = all-pairs mode even for large N */
	int neighbour;        /* GF_NEIGHBOUR_*: how a prediction finds its candidates */
	uint64_t rebase_every; /* without shear: collisions between re-bases of local time;
	                          0 = the default, GF_REBASE_PER_DISK N (at most GF_REBASE_MAX_PER_DISK N) */
} gf_engine_config;

/* gf_engine_config.rebase_every: without shear the engine re-bases local
 * time to 0 (every disk synchronised, every event predicted afresh) every
 * rebase_every collisions, GF_REBASE_PER_DISK N by default.  The melt of a
 * lattice start re-bases every GF_REBASE_PER_DISK_V5 N, as every engine did
 * up to state format 5, so every start is the one of before; a state of
 * format 5 or older continues with that interval, a newer one with the
 * interval it saved (engine/rebase_every).  docs/benchmarks-engine.md
 * section 14. */
#define GF_REBASE_PER_DISK 100
#define GF_REBASE_PER_DISK_V5 10
#define GF_REBASE_MAX_PER_DISK 1000

/* gf_engine_config.neighbour: GF_NEIGHBOUR_AUTO (0, the default) uses
 * neighbour lists at area fraction >= 0.7 (with or without shear) and cells
 * otherwise; the others force one (the melt of a lattice start always uses
 * cells).  docs/benchmarks-engine.md sections 10 and 11. */
#define GF_NEIGHBOUR_AUTO  0
#define GF_NEIGHBOUR_CELLS 1
#define GF_NEIGHBOUR_LISTS 2

/* Numerical failure codes returned (negated) by gf_engine_advance. */
#define GF_EOVERLAP  1001
#define GF_ECOLLAPSE 1002
#define GF_ENONFINITE 1003
/* What an error code (errno or GF_E*, either sign) means: "disks overlap"
 * for GF_EOVERLAP, strerror's text for an errno. */
const char *gf_strerror(int err);

/* Create an engine and its initial state; on failure return -errno and
 * write one sentence into err. */
int gf_engine_new(const gf_engine_config *cfg, gf_engine **ret, char *err, size_t errlen);
/* Free; accepts NULL; returns NULL. */
gf_engine *gf_engine_free(gf_engine *e);
/* Process events until max_collisions more collisions have happened or the
 * next event lies beyond max_time (absolute simulated time; use INFINITY for
 * no limit).  Returns 0, or -GF_EOVERLAP / -GF_ECOLLAPSE / -GF_ENONFINITE with
 * gf_engine_error() saying what happened, where and when. */
int gf_engine_advance(gf_engine *e, uint64_t max_collisions, double max_time);
const char *gf_engine_error(const gf_engine *e);

int64_t gf_engine_n(const gf_engine *e);
double gf_engine_sigma(const gf_engine *e);
double gf_engine_time(const gf_engine *e);        /* absolute time of the last event */
double gf_engine_time_origin(const gf_engine *e); /* absolute time of local time 0 (the epoch's start) */
double gf_engine_le_offset(const gf_engine *e);   /* Lees-Edwards offset at that time, in [-L/2, L/2) */
uint64_t gf_engine_collisions(const gf_engine *e);
uint64_t gf_engine_events(const gf_engine *e);    /* all events, stale and bookkeeping included */
double gf_engine_next_time(const gf_engine *e);   /* absolute time of the next event; INFINITY if none */
uint64_t gf_engine_tc_count(const gf_engine *e);  /* collisions made elastic by TC */
int gf_engine_small_mode(const gf_engine *e);     /* 1 if all-pairs (no cell lists) */

/* Synchronous state at the time of the last event: positions wrapped into
 * [-1/2, 1/2)^2 and lab-frame velocities (either pointer may be NULL). */
void gf_engine_state(const gf_engine *e, double *xy, double *v);
/* Its y and v_x columns only (n values each, by identity), bitwise the
 * same: the velocity profile's input. */
void gf_engine_profile(const gf_engine *e, double *y, double *vx);
/* Each disk as stored: position at its own time (not wrapped beyond what the
 * engine did), lab velocity and its own absolute time; free flight to
 * gf_engine_time() gives the synchronous state.  Any pointer may be NULL. */
void gf_engine_raw(const gf_engine *e, double *xy, double *v, double *t_abs);
/* Instantaneous sum_i C_i (x) C_i (xx, xy, yy) at the last event, O(1). */
void gf_engine_kinetic(const gf_engine *e, double ret_s[3]);
/* Fetch the accumulators since the previous call (or creation) and reset. */
void gf_engine_take_accum(gf_engine *e, gf_accum *ret);
/* Change which accumulators run (GF_ACC_*); takes effect at once. */
void gf_engine_set_accum(gf_engine *e, unsigned acc_flags);
/* Call fn(ctx, collision) for every collision from now on (at most
 * GF_ENGINE_OBSERVERS, called in the order added); 0 or -ENOSPC.  The
 * engine hands the collisions out in batches (GF_ENGINE_BATCH at most, and
 * all of them before gf_engine_advance returns), so an observer sees the
 * collision, not the engine at that moment.  Observers are not part of the
 * engine's state: a loaded engine has none. */
int gf_engine_observe(gf_engine *e, gf_collision_fn fn, void *ctx);
/* The same with one call per batch: fn(ctx, c, n), c[0 .. n-1] in order. */
int gf_engine_observe_batch(gf_engine *e, gf_collisions_fn fn, void *ctx);

/* Tests and diagnostics. */
/* O(N^2) search over all pairs and images for the next collision from the
 * synchronous state; returns its time (absolute) and the pair, or INFINITY. */
double gf_engine_bruteforce_next(const gf_engine *e, int64_t *ret_i, int64_t *ret_j);
/* Absolute time and pair (i, j) of the last collision processed; NAN and
 * -1 before the first. */
double gf_engine_last_collision(const gf_engine *e, int64_t *ret_i, int64_t *ret_j);
/* Smallest pair distance over all pairs and images at the last event, in
 * units of sigma (O(N) with cells, O(N^2) in small mode). */
double gf_engine_min_distance(const gf_engine *e);
/* Total momentum sum_i C_i (peculiar, so conserved under Lees-Edwards). */
void gf_engine_momentum(const gf_engine *e, double ret_p[2]);
/* Kinetic energy of the peculiar motion, sum_i C_i^2 / 2. */
double gf_engine_kinetic_energy(const gf_engine *e);
/* Bitwise digest of the whole dynamic state (FNV-1a over particle records). */
uint64_t gf_engine_digest(const gf_engine *e);


/* -------------------------------------------------------------- run driver */

#include "granflow/stats.h"

enum { GF_PHASE_EQUILIBRATING = 0, GF_PHASE_MEASURING, GF_PHASE_DONE, GF_PHASE_FAILED };
enum { GF_SERIES_T = 0, GF_SERIES_GAMMA_CAL,
       GF_SERIES_CRYSTAL_STATE,     /* 0 fluid, 1 ordering, 2 crystal */
       GF_SERIES_CRYSTAL_FRACTION, GF_SERIES_BAND_CENTRE, GF_SERIES_BAND_WIDTH, GF_SERIES_PSI6,
       GF_SERIES_COUNT };

/* A sampled time series: point k (from 0) is the k-th sample of the run.
 * In memory are the last n of the count points pushed (point count - n
 * first); all of them unless the caller stores the series elsewhere and
 * says so with gf_run_series_stored, after which only the last
 * GF_SERIES_TAIL stored points and the unstored ones stay. */
typedef struct gf_series {
	int64_t n, cap;       /* points held, room */
	int64_t every;        /* collisions between points */
	uint64_t *step;       /* collision count at each point held */
	double *time;
	double *value;
	uint64_t hash;        /* FNV-1a chained over every point ever pushed (digests) */
	int64_t count;        /* points pushed since the run began */
	int64_t stored;       /* points 0 .. stored-1 are in the caller's store */
	uint64_t last_step;   /* the last point pushed (0, 0, 0 before the first): */
	double last_time;     /* a resumed run checks that its store ends with it */
	double last_value;
} gf_series;
#define GF_SERIES_TAIL 100000

/* One row of the error-against-run-time table. */
typedef struct gf_ervt_row {
	double fraction;              /* of the measured blocks: 1/16 ... 1 */
	double collisions_per_disk;   /* measured collisions per disk up to here */
	double sim_time;              /* measured simulated time up to here */
	double wall_seconds;          /* wall-clock seconds spent measuring up to here */
	double err[GF_AVG_COUNT];     /* NAN where not measured or not trusted */
	int status[GF_AVG_COUNT];     /* GF_ERR_* of err (GF_ERR_OK where trusted) */
	double mean[GF_AVG_COUNT];    /* the average over the same prefix */
} gf_ervt_row;
#define GF_ERVT_ROWS 5

typedef struct gf_report {
	int phase;
	uint64_t collisions;          /* all, equilibration included */
	uint64_t measured_collisions;
	double time;                  /* absolute simulated time */
	double measured_time;
	uint64_t tc_elastic;          /* collisions made elastic by TC, whole run */
	int have[GF_AVG_COUNT];       /* 1 where the scene measures it */
	gf_estimate avg[GF_AVG_COUNT];   /* err NAN unless avg[k].status == GF_ERR_OK */
	double tau_time[GF_AVG_COUNT];   /* integrated autocorrelation time, simulated time (1/gamma) */
	double tau_collisions[GF_AVG_COUNT]; /* the same in collisions per disk */
	double drift_z[GF_AVG_COUNT]; /* (second half - first half) / error; NAN if a half is too short */
	int stationary;               /* 1 only if every measured average's |drift_z| <= GF_DRIFT_Z */
	int judged;                   /* 1 if a drift was found or every measured average has a
				       * drift z; 0: "too short to tell" (stationary is then 0) */
	char verdict[256];            /* sentence on stationarity / targets */
	int targets_met;
	/* How much longer, per run.target_error entry (target > 0): from the current
	 * trusted error, error ~ 1/sqrt(run length); 0 once reached, NAN while the
	 * error is not trusted or where there is no target. */
	double target[GF_AVG_COUNT];          /* the scene's target_error (0 = none) */
	double need_collisions[GF_AVG_COUNT]; /* more collisions (all disks) */
	double need_time[GF_AVG_COUNT];       /* more simulated time (1/gamma) */
	double need_wall[GF_AVG_COUNT];       /* more wall seconds at the measured pace */
	double wall_per_collision;            /* measured wall seconds / measured collisions */
	/* The box's longest shear mode (k = 2 pi / L of the peculiar u_x(y)), measured
	 * under shear with the shear_rate observable (docs/errors.md): its decay time
	 * (1/gamma; collisions per disk), NAN where not measured, and 1 if its own
	 * error is trusted (the measurement covers 2 GF_MIN_NEFF such times). */
	double slow_tau_time, slow_tau_collisions;
	int slow_trusted;
	int nrows;
	gf_ervt_row rows[GF_ERVT_ROWS];
	int stop_reason;              /* GF_STOP_*: why a done run ended (GF_STOP_NONE before) */
	char stopped[192];            /* that reason as a sentence ("" before the end) */
} gf_report;
/* Why a run ended (gf_report.stop_reason; gf_stop_name: "measure", ...). */
enum { GF_STOP_NONE = 0,     /* not ended (or failed) */
       GF_STOP_MEASURE,      /* run.measure collisions per disk measured */
       GF_STOP_TARGETS,      /* every run.target_error reached */
       GF_STOP_UNTIL_TIME,   /* simulated time reached run.until_time */
       GF_STOP_CRYSTAL,      /* a crystal episode held run.stop_after_crystal */
       GF_STOP_NO_COLLISIONS, /* nothing can collide any more */
       GF_STOP_COUNT };
const char *gf_stop_name(int reason);
#define GF_DRIFT_Z 4.0

typedef struct gf_run gf_run;

/* Build the engine and the measurement machinery for a validated scene. */
int gf_run_new(const gf_scene *s, gf_run **ret, char *err, size_t errlen);
gf_run *gf_run_free(gf_run *r);
/* Advance by at most max_collisions; wall_now is the caller's monotonic
 * clock in seconds (used only for the wall-seconds column).  Returns 0, or
 * a negative engine error (phase becomes GF_PHASE_FAILED). */
int gf_run_step(gf_run *r, uint64_t max_collisions, double wall_now);
/* The same, also stopping before the first event later than max_time
 * (absolute simulated time; INFINITY for no limit).  Where a run stops does
 * not change what it computes: any sequence of steps gives the same events
 * and digest as one long step. */
int gf_run_step_until(gf_run *r, uint64_t max_collisions, double max_time, double wall_now);
int gf_run_phase(const gf_run *r);
const gf_scene *gf_run_scene(const gf_run *r);
gf_engine *gf_run_engine(gf_run *r);
const gf_series *gf_run_series(const gf_run *r, int which);
/* Name of series `which` as in results.h5 and the series store ("T",
 * "gamma_cal", "crystal_state", ...); NULL if out of range. */
const char *gf_series_name(int which);
/* Averages, errors, drift and the error-against-run-time table so far. */
void gf_run_report(const gf_run *r, gf_report *ret);
/* The block values of average k so far, oldest first: the average of each
 * stored block from that block's own sums (blocks of *ret_width elementary
 * blocks of N/2 collisions; the store merges neighbours as the run grows,
 * so there are at most GF_RUN_BLOCKS_MAX), with the simulated time
 * (1/gamma) and the collision count at its end; any output pointer may be
 * NULL, the others hold GF_RUN_BLOCKS_MAX values.  Returns the number of
 * blocks (0 before the first closes), -EINVAL (no such average) or
 * -ENODATA (the scene does not measure it). */
#define GF_RUN_BLOCKS_MAX 512
int gf_run_avg_blocks(const gf_run *r, int k, double *time, double *value, uint64_t *collisions,
		      uint64_t *ret_width);
/* Collisions still to go in the current plan (for ETA); 0 if open-ended. */
uint64_t gf_run_remaining(const gf_run *r);
const char *gf_phase_name(int phase);

/* Binned observables with errors (block jackknife per bin). */
enum { GF_HIST_GR = 0,        /* g(r), x = r / sigma at bin centres */
       GF_HIST_CTHETA,        /* C(theta) on [0, pi), integral 1 */
       GF_HIST_CTHETA_THEORY, /* the paper's appendix C(theta; nu, e) (err = 0) */
       GF_HIST_COUNT };
/* Number of bins of histogram `which`, 0 if the scene does not measure it. */
int gf_run_hist_bins(const gf_run *r, int which);
/* Fill x, value, err (bins each) from the measured blocks so far. */
int gf_run_hist(const gf_run *r, int which, double *x, double *value, double *err);

/* Crystal status (scene lists `crystal`): the latest sample, and since when
 * (simulated time) the status has been what it is; 0 or -ENODATA. */
typedef struct gf_crystal_report {
	int state;             /* 0 fluid, 1 ordering, 2 crystal */
	double fraction;       /* crystalline disks / N */
	double psi6;           /* global |<psi6>| */
	double centre, width;  /* the band (NAN / 0 unless crystal) */
	double since;          /* time the current state began */
	double time;           /* time of the sample */
	/* the band (NAN unless state is crystal; structure.h gf_crystal) */
	double orientation;    /* degrees in (-30, 30]: a lattice bond against the flow x */
	double band_area_fraction; /* area fraction of the band's disks over the band's area */
	double plug_velocity;  /* mean vx of the band's disks / (gamma L), image nearest the centre */
	/* onset: the first crystal sample of the current crystal episode, an
	 * episode being crystal samples no more than GF_CRYSTAL_GAP apart (a
	 * band that drops out for a few samples goes on); NAN when the latest
	 * crystal sample is older than that (or there was none) */
	double onset;
	double last_crystal;   /* time of the latest crystal sample (NAN if none) */
} gf_crystal_report;
#define GF_CRYSTAL_GAP 1.0 /* strain units (1/gamma; time units without shear) */
int gf_run_crystal(const gf_run *r, gf_crystal_report *ret);
const char *gf_crystal_state_name(int state);
/* Profiles across y averaged over the measurement (bins = profile_bins):
 * density, u, du/dy, T, crystalline fraction; NULL pointers skipped;
 * -ENODATA before any sample. */
int gf_run_profiles(const gf_run *r, double *y, double *density, double *u, double *shear,
		    double *T, double *cryst);

/* Extend (the service issue): give a run, typically one just loaded from a
 * snapshot, the scene s that differs from its own only in the run-length
 * keys (gf_scene_extend_check).  A done run whose end the new keys move
 * (a larger run.measure, a later run.until_time, ...) goes on measuring;
 * extending never changes what the run computed so far.  0 or -EINVAL. */
int gf_run_extend(gf_run *r, const gf_scene *s, char *err, size_t errlen);
/* 0 if s differs from old only in run.measure, run.target_error,
 * run.until_time, run.stop_after_crystal and snapshots.*; else -EINVAL,
 * *ret_key (may be NULL) the index in gf_scene_keys of the first other key
 * that differs, and a sentence naming it. */
int gf_scene_extend_check(const gf_scene *old, const gf_scene *s, int *ret_key, char *err,
			  size_t errlen);
/* 1 if key k of gf_scene_keys has different values in a and b. */
int gf_scene_key_differs(const gf_scene *a, const gf_scene *b, int k);
/* Branch: a new run for scene s (collisions from 0, equilibrating) that
 * starts from the parent's disks, positions and velocities bit for bit,
 * with s's dynamics (restitution, TC time, shear rate, seed, observables,
 * run lengths, sampling).  N and the area fraction must be the parent's
 * (-EINVAL naming the key), and the shear may not be switched on or off.
 * The parent gives its engine away: afterwards it may only be freed.
 * Under shear the branch's clock starts where its Lees-Edwards offset is
 * the parent's (src/core/branch.c), at a time in [0, 1/gamma). */
int gf_run_branch(gf_run *parent, const gf_scene *s, gf_run **ret, char *err, size_t errlen);

/* Units (src/core/table.c, the one table; docs/files.md): of average avg
 * ("sigma^2 gamma^2", "1", ...; "" if out of range), of an average by name,
 * and of series `which`. */
const char *gf_avg_unit(int avg);
const char *gf_avg_unit_by_name(const char *name);
const char *gf_series_unit(int which);
/* "mean ± error" with the error to two significant digits and the mean to
 * the same decimal place, a common power of ten when the larger is below
 * 1e-3 or at least 1e6; "mean ± STATUS" (mean to 4 digits) when status is
 * not "ok" (NULL or "" count as "ok"), "mean ± too short" when err is not
 * finite. Returns buf. */
char *gf_format_mean_error(char *buf, size_t len, double mean, double err, const char *status);
/* One row of the table of averages. */
typedef struct gf_table_row {
	char name[64], unit[48], status[32];   /* status: "ok" or why the error is not given */
	double mean, err, blocks, n_eff, drift; /* NAN where unknown */
} gf_table_row;
/* The table (columns average, mean ± error, unit, blocks, n_eff when any row
 * has one, drift z), one line per row, as a malloc'd text; NULL when out of
 * memory.  granflowctl summary and granflowd's end-of-run summary print it. */
char *gf_table_format(const gf_table_row *rows, int n);
/* The rows of every average rep measures (rows has room for GF_AVG_COUNT). */
int gf_table_rows_from_report(const gf_report *rep, gf_table_row *rows);
/* One line on the box's slow shear mode (its decay time, "too short"). */
void gf_slow_mode_text(const gf_report *rep, char *buf, size_t len);

/* Exact state for snapshots: everything needed to continue bit for bit
 * (disks with their own times and counters, the calendar keys, cells, the
 * GSL RNG state, epoch and offset, accumulators, block averages, series,
 * phase) is a table of named fields: include/granflow/state.h.  The
 * wall-clock column is saved too but never affects the run.  Version 4:
 * the g(r) and C(theta) block sums in 32 super-blocks (not 512) and
 * g(sigma+)'s two variables in the main blocks; a version-3 snapshot is
 * converted on loading (docs/state-format.md).  Version 5: the engine's
 * neighbour-list mode and each disk's list centre (a version-4 snapshot
 * loads in cell mode, as it was written).  Version 6: the re-base interval
 * without shear (a version-5 or older snapshot continues with 10 N). */
#define GF_STATE_VERSION 6
/* The oldest state format gf_snapshot_load reads (converting it). */
#define GF_STATE_VERSION_MIN 3
/* The caller has stored points 0 .. upto-1 of series `which` (upto <= its
 * count): the run may forget them but for the last GF_SERIES_TAIL, and a
 * snapshot no longer carries them (it records the count a store must be
 * cut back to). */
void gf_run_series_stored(gf_run *r, int which, int64_t upto);
/* After loading a state whose series were stored: put back the last n
 * stored points (from the store) before the points held; 0, -EINVAL (n
 * more than stored, the last one not `every` collisions before the first
 * held, or, when the state held no point, the last one not the series'
 * last point: another run's store) or -ENOMEM. */
int gf_run_series_refill(gf_run *r, int which, int64_t n, const uint64_t *step,
			 const double *time, const double *value);
/* Digest of the dynamic state of the run (engine, blocks, series, phase;
 * wall-clock excluded): equal digests mean bitwise equal runs. */
uint64_t gf_run_digest(const gf_run *r);

#ifdef __cplusplus
}
#endif
#endif
