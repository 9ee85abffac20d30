/* scene_keys.h - the one table of scene keys (name, type, bounds, default, field, doc).
 *
 * Internal to granflow: the table in src/core/scene.c drives gf_scene_defaults,
 * gf_scene_validate, the YAML loader, --set and gf_scene_format, so a key is
 * declared once.  Keys are dotted paths ("particles.area_fraction"); the
 * table lists the keys of one section next to each other.
 */
#ifndef GRANFLOW_SCENE_KEYS_H
#define GRANFLOW_SCENE_KEYS_H

#include <stddef.h>
#include "granflow/granflow.h"

enum gf_key_type {
	GF_KEY_STRING,      /* char array, NUL-terminated, safe for file names */
	GF_KEY_INT,         /* int or int64_t (size says which), integral, in bounds */
	GF_KEY_UINT64,      /* uint64_t, any value */
	GF_KEY_DOUBLE,      /* finite double, in bounds */
	GF_KEY_ENUM,        /* int index into names */
	GF_KEY_OBS_LIST,    /* unsigned GF_OBS_* bit set, written as a list of gf_obs_name */
	GF_KEY_TARGET_MAP,  /* double[GF_AVG_COUNT], written as a map gf_avg_name -> number > 0 */
};

/* Bound flags of GF_KEY_INT and GF_KEY_DOUBLE keys. */
#define GF_KEY_MIN_OPEN 1u  /* value > min rather than >= min */
#define GF_KEY_MAX_OPEN 2u  /* value < max rather than <= max */
#define GF_KEY_NO_MAX   4u  /* no upper bound */
/* A key added after state format 2 (a GF_KEY_DOUBLE): part of the scene hash
 * of a saved state only when set off its default, so that states written
 * before the key existed still belong to their scene. */
#define GF_KEY_LATE     8u

typedef struct gf_scene_key {
	const char *name;          /* dotted path */
	int type;                  /* GF_KEY_* */
	size_t offset, size;       /* of the field in gf_scene */
	double min, max;           /* bounds, see the flags */
	unsigned flags;            /* GF_KEY_MIN_OPEN ... */
	double def;                /* default: number, enum index or GF_OBS_* bits */
	const char *def_str;       /* default of a GF_KEY_STRING key */
	const char *const *names;  /* NULL-terminated names of a GF_KEY_ENUM key */
	const char *doc;           /* one line */
} gf_scene_key;

#define GF_SCENE_NKEYS 24
extern const gf_scene_key gf_scene_keys[GF_SCENE_NKEYS];

/* Longest key the loader looks up (a --set key or one mapping key of a
 * file); longer ones are refused as such. */
#define GF_SCENE_KEY_MAX 64

/* The key with this exact dotted name (len bytes), or NULL. */
const gf_scene_key *gf_scene_key_find(const char *name, size_t len);
/* If name (len bytes; "" is the root) is a section, a proper prefix of
 * dotted keys, the index of its first key; else -1. */
int gf_scene_key_section(const char *name, size_t len);
/* The direct children of a section ("" for the root), comma separated. */
void gf_scene_key_children(const char *section, char *buf, size_t len);
/* What the key allows, e.g. "a number in (0, 0.9069)". */
void gf_scene_key_describe(const gf_scene_key *k, char *buf, size_t len);
/* 1 if v is an allowed value of a GF_KEY_INT or GF_KEY_DOUBLE key. */
int gf_scene_key_accepts(const gf_scene_key *k, double v);
/* Store an accepted number (GF_KEY_INT, GF_KEY_DOUBLE, GF_KEY_ENUM index). */
void gf_scene_key_store(const gf_scene_key *k, gf_scene *s, double v);
/* Write "key 'NAME' must be DESCRIPTION (got GOT)." and return -EINVAL. */
int gf_scene_key_refuse(const gf_scene_key *k, const char *got, char *err, size_t errlen);
/* Check one key's value in s, without the cross-key checks: 0 or -EINVAL. */
int gf_scene_key_check(const gf_scene_key *k, const gf_scene *s, char *err, size_t errlen);
/* gf_scene_validate, also saying which table entries are to blame: the key
 * refused and, for a cross-key check, the other key involved (else -1). */
int gf_scene_check(const gf_scene *s, int *ret_key, int *ret_other, char *err, size_t errlen);
/* The shortest %.Ng text of v that reads back to exactly v (like snprintf). */
int gf_scene_format_double(double v, char *buf, size_t len);

#endif
