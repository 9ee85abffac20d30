/* scene.c - the scene key table, defaults, validation and the names of
 * observables and averages.
 *
 * Every scene key is one row of gf_scene_keys (Redis config.c style); the
 * defaults are the paper's Fig. 1 state.  Pure C: no I/O, messages go to
 * caller buffers.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "granflow/granflow.h"
#include "granflow/scene_keys.h"

/* ------------------------------------------------------------- names */

/* Each average with the observables that measure it (any one suffices) and
 * whether it is meaningless without shear. */
static const struct {
	const char *name;
	unsigned needs;
	int needs_shear;
} avg_info[GF_AVG_COUNT] = {
	[GF_AVG_T]           = { "T", GF_OBS_TEMPERATURE | GF_OBS_STRESS, 0 },
	[GF_AVG_GAMMA_CAL]   = { "gamma_cal", GF_OBS_SHEAR_RATE, 0 },
	[GF_AVG_P]           = { "p", GF_OBS_STRESS, 0 },
	[GF_AVG_MU]          = { "mu", GF_OBS_STRESS, 1 },
	[GF_AVG_N1]          = { "N1", GF_OBS_STRESS, 0 },
	[GF_AVG_N1_K]        = { "N1_k", GF_OBS_STRESS, 0 },
	[GF_AVG_N1_C]        = { "N1_c", GF_OBS_STRESS, 0 },
	[GF_AVG_F_P]         = { "f_p", GF_OBS_STRESS, 0 },
	[GF_AVG_F_MU]        = { "f_mu", GF_OBS_STRESS, 1 },
	[GF_AVG_Z]           = { "Z", GF_OBS_STRESS, 0 },
	[GF_AVG_THETA_AV]    = { "theta_av", GF_OBS_COLLISION_ANGLES, 0 },
	[GF_AVG_P_K_XX]      = { "P_k_xx", GF_OBS_STRESS, 0 },
	[GF_AVG_P_K_XY]      = { "P_k_xy", GF_OBS_STRESS, 0 },
	[GF_AVG_P_K_YY]      = { "P_k_yy", GF_OBS_STRESS, 0 },
	[GF_AVG_P_C_XX]      = { "P_c_xx", GF_OBS_STRESS, 0 },
	[GF_AVG_P_C_XY]      = { "P_c_xy", GF_OBS_STRESS, 0 },
	[GF_AVG_P_C_YY]      = { "P_c_yy", GF_OBS_STRESS, 0 },
	[GF_AVG_DISSIPATION] = { "dissipation", GF_OBS_STRESS, 0 },
	[GF_AVG_SHEAR_WORK]  = { "shear_work", GF_OBS_STRESS, 1 },
	[GF_AVG_F_D]         = { "f_D", GF_OBS_STRESS, 0 },
	[GF_AVG_COLL_FREQ]   = { "collision_frequency", GF_OBS_STRESS, 0 },
	[GF_AVG_G_CONTACT]   = { "g_contact", GF_OBS_PAIR_DISTRIBUTION, 0 },
	[GF_AVG_PSI6]        = { "psi6", GF_OBS_CRYSTAL, 0 },
	[GF_AVG_CRYSTALLINE] = { "crystalline_fraction", GF_OBS_CRYSTAL, 0 },
	[GF_AVG_T_LOCAL]     = { "T_local", GF_OBS_LOCAL_FLOW, 0 },
	[GF_AVG_N1_LOCAL]    = { "N1_local", GF_OBS_LOCAL_FLOW, 0 },
	[GF_AVG_N1_K_LOCAL]  = { "N1_k_local", GF_OBS_LOCAL_FLOW, 0 },
};

const char *gf_avg_name(int avg)
{
	return avg >= 0 && avg < GF_AVG_COUNT ? avg_info[avg].name : NULL;
}

int gf_avg_lookup(const char *name)
{
	for (int i = 0; i < GF_AVG_COUNT; i++)
		if (strcmp(name, avg_info[i].name) == 0)
			return i;
	return -1;
}

/* gf_obs_name and gf_obs_lookup: src/observe/registry.c, the observables' table. */

const char *gf_strerror(int err)
{
	int e = err < 0 ? -err : err;
	switch (e) {
	case GF_EOVERLAP: return "disks overlap";
	case GF_ECOLLAPSE: return "inelastic collapse (or no progress)";
	case GF_ENONFINITE: return "a non-finite number in the dynamics";
	}
	return strerror(e);
}

/* ------------------------------------------------------------- the table */

static const char *const init_names[] = { "random", "lattice", NULL };

#define FIELD(f) offsetof(gf_scene, f), sizeof(((gf_scene *)0)->f)
#define NUM(key, type, f, lo, hi, fl, d, doc) \
	{ key, type, FIELD(f), lo, hi, fl, d, NULL, NULL, doc }
#define ALL_OBS ((1u << GF_OBS_COUNT) - 1)

/* Unsized, so that a row count other than GF_SCENE_NKEYS conflicts with
 * the header's declaration. */
const gf_scene_key gf_scene_keys[] = {
	{ "name", GF_KEY_STRING, FIELD(name), 0, 0, 0, 0, "usf-nu0.50-e0.70", NULL,
	  "scene name, used in file names and status replies" },
	NUM("particles.count", GF_KEY_INT, count, 2, 1e8, 0, 1024,
	    "number of disks N"),
	NUM("particles.area_fraction", GF_KEY_DOUBLE, area_fraction, 0, GF_CLOSE_PACKING,
	    GF_KEY_MIN_OPEN | GF_KEY_MAX_OPEN, 0.5,
	    "area fraction nu, below close packing pi/(2 sqrt 3)"),
	{ "particles.init", GF_KEY_ENUM, FIELD(init), 0, 0, 0, GF_INIT_RANDOM, NULL, init_names,
	  "initial positions: random (RSA up to nu = 0.45, above it a lattice melted by "
	  "hard-disk Monte Carlo) or lattice (melted by collisions)" },
	NUM("particles.temperature", GF_KEY_DOUBLE, temperature, 0, 0,
	    GF_KEY_MIN_OPEN | GF_KEY_NO_MAX, 1.0,
	    "initial granular temperature T of the Gaussian velocity part"),
	NUM("particles.melt", GF_KEY_DOUBLE, melt, 0, 0, GF_KEY_NO_MAX, 20,
	    "per disk: with init: lattice, elastic unsheared collisions after the lattice start; "
	    "with init: random above nu = 0.45, hard-disk Monte Carlo sweeps"),
	NUM("collisions.restitution", GF_KEY_DOUBLE, restitution, 0, 1, 0, 0.7,
	    "normal coefficient of restitution e"),
	NUM("collisions.tc_time", GF_KEY_DOUBLE, tc_time, 0, 0, GF_KEY_NO_MAX, 1e-6,
	    "TC model: collisions within this time of the previous one are elastic; 0 disables"),
	NUM("shear.rate", GF_KEY_DOUBLE, shear_rate, 0, 0, GF_KEY_NO_MAX, 1.0,
	    "shear rate gamma of the Lees-Edwards boundaries; 0: periodic box without shear"),
	{ "run.seed", GF_KEY_UINT64, FIELD(seed), 0, 0, 0, 42, NULL, NULL,
	  "seed of the GSL random number generator" },
	NUM("run.equilibrate", GF_KEY_DOUBLE, equilibrate, 0, 0, GF_KEY_NO_MAX, 1000,
	    "collisions per disk before measuring, not measured"),
	NUM("run.measure", GF_KEY_DOUBLE, measure, 0, 0, GF_KEY_NO_MAX, 15000,
	    "collisions per disk measured; 0 = until stopped"),
	{ "run.target_error", GF_KEY_TARGET_MAP, FIELD(target_error), 0, 0, 0, 0, NULL, NULL,
	  "stop early once every listed average has reached this standard error" },
	NUM("run.until_time", GF_KEY_DOUBLE, until_time, 0, 0, GF_KEY_NO_MAX | GF_KEY_LATE, 0,
	    "simulated time (1/gamma) at which the run ends, whatever it has measured; 0 = off"),
	NUM("run.stop_after_crystal", GF_KEY_DOUBLE, stop_after_crystal, 0, 0,
	    GF_KEY_NO_MAX | GF_KEY_LATE, 0,
	    "end once a crystal episode has held this long since its onset (1/gamma); 0 = off"),
	{ "observables", GF_KEY_OBS_LIST, FIELD(observables), 0, 0, 0,
	  GF_OBS_TEMPERATURE | GF_OBS_SHEAR_RATE | GF_OBS_STRESS | GF_OBS_COLLISION_ANGLES,
	  NULL, NULL, "observables computed and written; the others are skipped" },
	NUM("sampling.series_every", GF_KEY_INT, series_every, 1, 1e15, 0, 400,
	    "collisions between two points of the T(t) and gamma_cal(t) series"),
	NUM("sampling.profile_bins", GF_KEY_INT, profile_bins, 2, 100000, 0, 20,
	    "bins across y of the velocity profile behind gamma_cal"),
	NUM("sampling.gr_rmax", GF_KEY_DOUBLE, gr_rmax, 1, 1000, GF_KEY_MIN_OPEN, 5.0,
	    "range of g(r) in units of sigma"),
	NUM("sampling.gr_bins", GF_KEY_INT, gr_bins, 1, 100000, 0, 200,
	    "bins of g(r)"),
	NUM("sampling.angle_bins", GF_KEY_INT, angle_bins, 1, 100000, 0, 72,
	    "bins of the collision angle distribution C(theta) on [0, pi)"),
	NUM("snapshots.every_collisions", GF_KEY_DOUBLE, snap_every_collisions, 0, 0,
	    GF_KEY_NO_MAX, 0, "collisions between snapshots; 0 = off"),
	NUM("snapshots.every_seconds", GF_KEY_DOUBLE, snap_every_seconds, 0, 0,
	    GF_KEY_NO_MAX, 600, "wall-clock seconds between snapshots; 0 = off"),
	NUM("snapshots.keep", GF_KEY_INT, snap_keep, 2, 1000, 0, 3,
	    "number of newest snapshots kept"),
};

_Static_assert(GF_SCENE_NKEYS <= 64, "the loader tracks seen keys in a 64-bit mask");

/* ------------------------------------------------------------- lookups */

const gf_scene_key *gf_scene_key_find(const char *name, size_t len)
{
	for (size_t i = 0; i < GF_SCENE_NKEYS; i++) {
		const char *k = gf_scene_keys[i].name;
		if (strlen(k) == len && memcmp(k, name, len) == 0)
			return &gf_scene_keys[i];
	}
	return NULL;
}

int gf_scene_key_section(const char *name, size_t len)
{
	if (len == 0)
		return 0;
	for (size_t i = 0; i < GF_SCENE_NKEYS; i++) {
		const char *k = gf_scene_keys[i].name;
		if (strlen(k) > len && memcmp(k, name, len) == 0 && k[len] == '.')
			return (int)i;
	}
	return -1;
}

void gf_scene_key_children(const char *section, char *buf, size_t len)
{
	size_t sl = strlen(section), used = 0;
	const char *prev = NULL;
	size_t prevlen = 0;

	if (len)
		buf[0] = '\0';
	for (size_t i = 0; i < GF_SCENE_NKEYS; i++) {
		const char *k = gf_scene_keys[i].name;
		if (sl) {
			if (strncmp(k, section, sl) != 0 || k[sl] != '.')
				continue;
			k += sl + 1;
		}
		size_t cl = strcspn(k, ".");
		/* sections are contiguous, so a repeated child is the previous one */
		if (prev && prevlen == cl && memcmp(prev, k, cl) == 0)
			continue;
		prev = k;
		prevlen = cl;
		int n = snprintf(buf + used, used < len ? len - used : 0, "%s%.*s",
				 used ? ", " : "", (int)cl, k);
		if (n > 0)
			used += (size_t)n;
	}
}

/* ------------------------------------------------------------- values */

static double field_number(const gf_scene_key *k, const gf_scene *s)
{
	const char *p = (const char *)s + k->offset;
	if (k->type == GF_KEY_DOUBLE)
		return *(const double *)p;
	if (k->size == sizeof(int64_t))
		return (double)*(const int64_t *)p;
	return *(const int *)p;
}

void gf_scene_key_store(const gf_scene_key *k, gf_scene *s, double v)
{
	char *p = (char *)s + k->offset;
	if (k->type == GF_KEY_DOUBLE)
		*(double *)p = v;
	else if (k->size == sizeof(int64_t))
		*(int64_t *)p = (int64_t)v;
	else
		*(int *)p = (int)v;
}

int gf_scene_key_accepts(const gf_scene_key *k, double v)
{
	if (!isfinite(v))
		return 0;
	if (k->type == GF_KEY_INT && v != floor(v))
		return 0;
	if (k->flags & GF_KEY_MIN_OPEN ? !(v > k->min) : !(v >= k->min))
		return 0;
	if (k->flags & GF_KEY_NO_MAX)
		return 1;
	return k->flags & GF_KEY_MAX_OPEN ? v < k->max : v <= k->max;
}

int gf_scene_format_double(double v, char *buf, size_t len)
{
	char tmp[40];
	for (int prec = 15; prec < 17; prec++) {
		snprintf(tmp, sizeof tmp, "%.*g", prec, v);
		if (strtod(tmp, NULL) == v)
			return snprintf(buf, len, "%s", tmp);
	}
	return snprintf(buf, len, "%.17g", v);
}

/* Characters allowed in a scene name: it ends up in file and unit names. */
static int name_char_ok(unsigned char c)
{
	return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') ||
	       (c >= '0' && c <= '9') || c == '.' || c == '_' || c == '-' || c == '+';
}

void gf_scene_key_describe(const gf_scene_key *k, char *buf, size_t len)
{
	char lo[40], hi[40];

	switch (k->type) {
	case GF_KEY_STRING:
		snprintf(buf, len, "a string of 1 to %zu characters from A-Z a-z 0-9 . _ - +, "
			 "not starting with '.'", k->size - 1);
		return;
	case GF_KEY_UINT64:
		snprintf(buf, len, "an integer in [0, 18446744073709551615]");
		return;
	case GF_KEY_ENUM: {
		size_t used = (size_t)snprintf(buf, len, "one of");
		for (int i = 0; k->names[i]; i++)
			used += (size_t)snprintf(buf + (used < len ? used : len),
						 used < len ? len - used : 0,
						 "%s %s", i ? "," : "", k->names[i]);
		return;
	}
	case GF_KEY_OBS_LIST: {
		size_t used = (size_t)snprintf(buf, len, "a list of observables from");
		for (int i = 0; i < GF_OBS_COUNT; i++)
			used += (size_t)snprintf(buf + (used < len ? used : len),
						 used < len ? len - used : 0,
						 "%s %s", i ? "," : "", gf_obs_name(1u << i));
		return;
	}
	case GF_KEY_TARGET_MAP:
		snprintf(buf, len, "a mapping from average names (T, gamma_cal, p, mu, N1, ...) "
			 "to standard errors > 0");
		return;
	}
	const char *what = k->type == GF_KEY_INT ? "an integer" : "a number";
	/* integers in full, limits of numbers readable (close packing: 0.9069) */
	int prec = k->type == GF_KEY_INT ? 17 : 4;
	snprintf(lo, sizeof lo, "%.*g", prec, k->min);
	snprintf(hi, sizeof hi, "%.*g", prec, k->max);
	if (k->flags & GF_KEY_NO_MAX)
		snprintf(buf, len, "%s %s %s", what, k->flags & GF_KEY_MIN_OPEN ? ">" : ">=", lo);
	else
		snprintf(buf, len, "%s in %c%s, %s%c", what, k->flags & GF_KEY_MIN_OPEN ? '(' : '[',
			 lo, hi, k->flags & GF_KEY_MAX_OPEN ? ')' : ']');
}

int gf_scene_key_refuse(const gf_scene_key *k, const char *got, char *err, size_t errlen)
{
	char what[256];
	gf_scene_key_describe(k, what, sizeof what);
	snprintf(err, errlen, "key '%s' must be %s (got %s).", k->name, what, got);
	return -EINVAL;
}

int gf_scene_key_check(const gf_scene_key *k, const gf_scene *s, char *err, size_t errlen)
{
	const char *p = (const char *)s + k->offset;
	char got[64];

	switch (k->type) {
	case GF_KEY_STRING: {
		size_t n = strnlen(p, k->size);
		int ok = n > 0 && n < k->size && p[0] != '.';
		for (size_t i = 0; ok && i < n; i++)
			ok = name_char_ok((unsigned char)p[i]);
		if (ok)
			return 0;
		snprintf(got, sizeof got, "'%.*s'", n < 40 ? (int)n : 40, p);
		for (char *c = got + 1; *c; c++)
			if ((unsigned char)*c < 0x20 || (unsigned char)*c >= 0x7f)
				*c = '?';
		return gf_scene_key_refuse(k, got, err, errlen);
	}
	case GF_KEY_UINT64:
		return 0;
	case GF_KEY_ENUM: {
		int v = *(const int *)p, n = 0;
		while (k->names[n])
			n++;
		if (v >= 0 && v < n)
			return 0;
		snprintf(got, sizeof got, "%d", v);
		return gf_scene_key_refuse(k, got, err, errlen);
	}
	case GF_KEY_OBS_LIST: {
		unsigned v = *(const unsigned *)p;
		if (!(v & ~ALL_OBS))
			return 0;
		snprintf(got, sizeof got, "bits 0x%x", v);
		return gf_scene_key_refuse(k, got, err, errlen);
	}
	case GF_KEY_TARGET_MAP: {
		const double *t = (const double *)p;
		for (int i = 0; i < GF_AVG_COUNT; i++) {
			if (t[i] == 0 || (isfinite(t[i]) && t[i] > 0))
				continue;
			char num[40];
			gf_scene_format_double(t[i], num, sizeof num);
			snprintf(got, sizeof got, "%s: %s", avg_info[i].name, num);
			return gf_scene_key_refuse(k, got, err, errlen);
		}
		return 0;
	}
	}
	double v = field_number(k, s);
	if (gf_scene_key_accepts(k, v))
		return 0;
	gf_scene_format_double(v, got, sizeof got);
	return gf_scene_key_refuse(k, got, err, errlen);
}

/* ------------------------------------------------------------- scene */

static int key_index(const char *name)
{
	const gf_scene_key *k = gf_scene_key_find(name, strlen(name));
	return k ? (int)(k - gf_scene_keys) : -1;
}

void gf_scene_defaults(gf_scene *s)
{
	/* zero the padding too, so resolved scenes compare with memcmp */
	memset(s, 0, sizeof *s);
	for (size_t i = 0; i < GF_SCENE_NKEYS; i++) {
		const gf_scene_key *k = &gf_scene_keys[i];
		char *p = (char *)s + k->offset;
		switch (k->type) {
		case GF_KEY_STRING:
			snprintf(p, k->size, "%s", k->def_str);
			break;
		case GF_KEY_UINT64:
			*(uint64_t *)p = (uint64_t)k->def;
			break;
		case GF_KEY_ENUM:
			*(int *)p = (int)k->def;
			break;
		case GF_KEY_OBS_LIST:
			*(unsigned *)p = (unsigned)k->def;
			break;
		case GF_KEY_TARGET_MAP:
			break; /* no targets */
		default:
			gf_scene_key_store(k, s, k->def);
		}
	}
}

int gf_scene_check(const gf_scene *s, int *ret_key, int *ret_other, char *err, size_t errlen)
{
	int key = -1, other = -1, r = 0;

	for (size_t i = 0; i < GF_SCENE_NKEYS && !r; i++)
		if ((r = gf_scene_key_check(&gf_scene_keys[i], s, err, errlen)) < 0)
			key = (int)i;
	/* targets need an observable that measures them, and some need shear */
	for (int a = 0; a < GF_AVG_COUNT && !r; a++) {
		if (s->target_error[a] == 0)
			continue;
		if (!(s->observables & avg_info[a].needs)) {
			char obs[96] = "";
			for (int b = 0; b < GF_OBS_COUNT; b++)
				if (avg_info[a].needs & (1u << b))
					snprintf(obs + strlen(obs), sizeof obs - strlen(obs), "%s'%s'",
						 obs[0] ? " or " : "", gf_obs_name(1u << b));
			snprintf(err, errlen, "key 'run.target_error' may set a target on '%s' only "
				 "if 'observables' lists %s (got a target on '%s' without it).",
				 avg_info[a].name, obs, avg_info[a].name);
			other = key_index("observables");
			r = -EINVAL;
		} else if (avg_info[a].needs_shear && s->shear_rate == 0) {
			snprintf(err, errlen, "key 'run.target_error' may set a target on '%s' only "
				 "if 'shear.rate' is > 0 (got shear.rate 0).", avg_info[a].name);
			other = key_index("shear.rate");
			r = -EINVAL;
		}
		if (r)
			key = key_index("run.target_error");
	}
	/* the crystal stop needs the crystal status */
	if (!r && s->stop_after_crystal > 0 && !(s->observables & GF_OBS_CRYSTAL)) {
		char num[40];
		gf_scene_format_double(s->stop_after_crystal, num, sizeof num);
		snprintf(err, errlen, "key 'run.stop_after_crystal' may be > 0 only if 'observables' "
			 "lists 'crystal' (got %s without it).", num);
		key = key_index("run.stop_after_crystal");
		other = key_index("observables");
		r = -EINVAL;
	}
	/* N1_local takes the collisional stress from the stress observable */
	if (!r && (s->observables & GF_OBS_LOCAL_FLOW) && !(s->observables & GF_OBS_STRESS)) {
		snprintf(err, errlen, "key 'observables' may list 'local_flow' only together with "
			 "'stress' (its N1_local uses the collisional stress).");
		key = key_index("observables");
		r = -EINVAL;
	}
	if (r) {
		if (ret_key)
			*ret_key = key;
		if (ret_other)
			*ret_other = other;
	}
	return r;
}

int gf_scene_validate(const gf_scene *s, char *err, size_t errlen)
{
	return gf_scene_check(s, NULL, NULL, err, errlen);
}
