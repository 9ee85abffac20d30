/* scene_yaml.c - scene files: YAML in (file, string, --set) and out (format).
 *
 * The one file that includes yaml.h.  Keys, types, bounds and docs all come
 * from the table behind scene_keys.h; this file only maps YAML onto it.
 * The loader reads libyaml events and works on a copy of the scene, which it
 * stores only once the whole input and the resulting scene are valid.
 * Hostile input is bounded: at most TEXT_MAX bytes, keys of at most
 * GF_SCENE_KEY_MAX characters, no aliases, and nesting no deeper than the
 * schema (the first node of a wrong kind stops the parse, so libyaml never
 * reads far past it).
 */
#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <yaml.h>

#include "granflow/io.h"
#include "granflow/scene_keys.h"

#define TEXT_MAX ((size_t)1 << 20)  /* bytes of one scene text */
#define PATH_MAX_LEN (2 * GF_SCENE_KEY_MAX + 2)

typedef struct loader {
	yaml_parser_t parser;
	yaml_event_t ev;             /* the current event, valid if have_ev */
	int have_ev;
	const char *origin;          /* file name or "<string>" */
	const char *set_key;         /* the KEY of --set KEY=VALUE, else NULL */
	gf_scene s;                  /* working copy */
	size_t line[GF_SCENE_NKEYS]; /* where each key was set; 0 = not in this input */
	char *err;
	size_t errlen;
} loader;

/* ------------------------------------------------------------- messages */

/* Copy at most dlen - 1 bytes of src for a message: control and non-ASCII
 * bytes become '?', a cut is marked with "...". */
static void clean(char *dst, size_t dlen, const char *src, size_t n)
{
	size_t room = dlen - 1, i;
	if (n > room)
		room = room > 3 ? room - 3 : 0;
	for (i = 0; i < n && i < room; i++) {
		unsigned char c = (unsigned char)src[i];
		dst[i] = c < 0x20 || c >= 0x7f ? '?' : (char)c;
	}
	if (i < n)
		for (int d = 0; d < 3 && i < dlen - 1; d++)
			dst[i++] = '.';
	dst[i] = '\0';
}

static size_t ev_line(const loader *L)
{
	return L->ev.start_mark.line + 1;
}

/* Write "ORIGIN:LINE: MESSAGE" (or "--set KEY: MESSAGE") and return -EINVAL. */
static int ld_fail(loader *L, size_t line, const char *fmt, ...)
	__attribute__((format(printf, 3, 4)));
static int ld_fail(loader *L, size_t line, const char *fmt, ...)
{
	char msg[1024];
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(msg, sizeof msg, fmt, ap);
	va_end(ap);
	if (L->set_key)
		snprintf(L->err, L->errlen, "--set %s: %s", L->set_key, msg);
	else if (line)
		snprintf(L->err, L->errlen, "%s:%zu: %s", L->origin, line, msg);
	else
		snprintf(L->err, L->errlen, "%s: %s", L->origin, msg);
	return -EINVAL;
}

static int is_scalar(const loader *L)
{
	return L->ev.type == YAML_SCALAR_EVENT;
}

/* Plain scalars may be numbers or null; quoted or !!str-tagged ones are strings. */
static int scalar_quoted(const loader *L)
{
	const char *tag = (const char *)L->ev.data.scalar.tag;
	return L->ev.data.scalar.style != YAML_PLAIN_SCALAR_STYLE ||
	       (tag && strcmp(tag, YAML_STR_TAG) == 0);
}

static int scalar_null(const loader *L)
{
	const char *t = (const char *)L->ev.data.scalar.value;
	size_t n = L->ev.data.scalar.length;
	return is_scalar(L) && !scalar_quoted(L) &&
	       (n == 0 || (n == 1 && t[0] == '~') ||
		(n == 4 && (!memcmp(t, "null", 4) || !memcmp(t, "Null", 4) || !memcmp(t, "NULL", 4))));
}

/* What the current node is, for "(got ...)". */
static const char *ev_got(const loader *L, char *buf, size_t len)
{
	if (L->ev.type == YAML_MAPPING_START_EVENT)
		return "a mapping";
	if (L->ev.type == YAML_SEQUENCE_START_EVENT)
		return "a list";
	if (!is_scalar(L))
		return "no value";
	if (scalar_null(L))
		return "null";
	char t[48];
	clean(t, sizeof t, (const char *)L->ev.data.scalar.value, L->ev.data.scalar.length);
	snprintf(buf, len, scalar_quoted(L) ? "the string '%s'" : "%s", t);
	return buf;
}

static int ld_refuse(loader *L, const gf_scene_key *k, size_t line, const char *got)
{
	char msg[512];
	gf_scene_key_refuse(k, got, msg, sizeof msg);
	return ld_fail(L, line, "%s", msg);
}

static int ld_refuse_node(loader *L, const gf_scene_key *k)
{
	char got[64];
	return ld_refuse(L, k, ev_line(L), ev_got(L, got, sizeof got));
}

/* "unknown key 'a.b' (known keys of 'a': ...)" for the deepest section of path. */
static int ld_unknown(loader *L, size_t line, const char *path)
{
	char sect[PATH_MAX_LEN + 1], known[512], shown[PATH_MAX_LEN + 1];
	size_t n = strlen(path);

	clean(shown, sizeof shown, path, n);
	do {
		while (n > 0 && path[n - 1] != '.')
			n--;
		n = n ? n - 1 : 0;
	} while (n > 0 && gf_scene_key_section(path, n) < 0);
	memcpy(sect, path, n);
	sect[n] = '\0';
	gf_scene_key_children(sect, known, sizeof known);
	if (n)
		return ld_fail(L, line, "unknown key '%s' (known keys of '%s': %s).", shown, sect, known);
	return ld_fail(L, line, "unknown key '%s' (known keys: %s).", shown, known);
}

/* ------------------------------------------------------------- parsing */

/* Advance to the next event; libyaml's own problems and aliases are refused. */
static int ld_next(loader *L)
{
	if (L->have_ev)
		yaml_event_delete(&L->ev);
	L->have_ev = 0;
	if (!yaml_parser_parse(&L->parser, &L->ev)) {
		const yaml_parser_t *p = &L->parser;
		if (p->error == YAML_MEMORY_ERROR) {
			snprintf(L->err, L->errlen, "%s: out of memory reading the scene.", L->origin);
			return -ENOMEM;
		}
		return ld_fail(L, p->problem_mark.line + 1, "bad YAML syntax: %s%s%s%s.",
			       p->problem ? p->problem : "unknown error",
			       p->context ? " (" : "", p->context ? p->context : "",
			       p->context ? ")" : "");
	}
	L->have_ev = 1;
	if (L->ev.type == YAML_ALIAS_EVENT)
		return ld_fail(L, ev_line(L), "YAML aliases are not supported in scenes.");
	return 0;
}

/* A YAML number as written: an integer (decimal, 0x, 0o) keeps its exact
 * magnitude; anything else is a double.  .inf and .nan parse, so that the
 * range checks refuse them as not finite. */
typedef struct number {
	int is_int, neg;
	uint64_t mag;
	double d;
} number;

static int digits(const char *s, const char *set)
{
	size_t n = strspn(s, set);
	return (int)n;
}

static int parse_number(const char *text, size_t n, number *ret)
{
	char buf[128];
	number v = { 0 };
	const char *q = buf;
	char *end;

	if (n == 0 || n >= sizeof buf || memchr(text, '\0', n))
		return -EINVAL;
	memcpy(buf, text, n);
	buf[n] = '\0';
	if (*q == '+' || *q == '-')
		v.neg = *q++ == '-';
	if (!strcmp(q, ".inf") || !strcmp(q, ".Inf") || !strcmp(q, ".INF")) {
		v.d = v.neg ? -INFINITY : INFINITY;
	} else if (q == buf && (!strcmp(q, ".nan") || !strcmp(q, ".NaN") || !strcmp(q, ".NAN"))) {
		v.d = NAN;
	} else if (q == buf && q[0] == '0' && (q[1] == 'x' || q[1] == 'o')) {
		int hex = q[1] == 'x';
		q += 2;
		if (!*q || q[digits(q, hex ? "0123456789abcdefABCDEF" : "01234567")])
			return -EINVAL;
		errno = 0;
		v.mag = strtoull(q, &end, hex ? 16 : 8);
		v.is_int = errno != ERANGE;
		v.d = v.is_int ? (double)v.mag : INFINITY;
	} else if (q[digits(q, "0123456789")] == '\0' && *q) {
		errno = 0;
		v.mag = strtoull(q, &end, 10);
		v.is_int = errno != ERANGE;
		v.d = v.is_int ? (double)v.mag : INFINITY;
		if (v.neg)
			v.d = -v.d;
	} else {
		/* [0-9]* ('.' [0-9]*)? ([eE] [-+]? [0-9]+)? with some digit before the exponent */
		const char *p = q;
		int dig = digits(p, "0123456789");
		p += dig;
		if (*p == '.') {
			int frac = digits(++p, "0123456789");
			dig += frac;
			p += frac;
		}
		if (!dig)
			return -EINVAL;
		if (*p == 'e' || *p == 'E') {
			p++;
			if (*p == '+' || *p == '-')
				p++;
			if (!digits(p, "0123456789"))
				return -EINVAL;
			p += digits(p, "0123456789");
		}
		if (*p)
			return -EINVAL;
		v.d = strtod(buf, &end);
	}
	*ret = v;
	return 0;
}

static int ld_scalar(loader *L, const gf_scene_key *k)
{
	char *field = (char *)&L->s + k->offset;
	char got[64];
	number v;

	if (!is_scalar(L))
		return ld_refuse_node(L, k);
	const char *t = (const char *)L->ev.data.scalar.value;
	size_t n = L->ev.data.scalar.length, line = ev_line(L);
	switch (k->type) {
	case GF_KEY_STRING: {
		if (scalar_null(L))
			n = 0;
		if (n >= k->size || memchr(t, '\0', n))
			return ld_refuse_node(L, k);
		memset(field, 0, k->size);
		memcpy(field, t, n);
		if (gf_scene_key_check(k, &L->s, got, 0) < 0)
			return ld_refuse_node(L, k);
		return 0;
	}
	case GF_KEY_ENUM:
		for (int i = 0; k->names[i]; i++)
			if (strlen(k->names[i]) == n && memcmp(k->names[i], t, n) == 0) {
				*(int *)field = i;
				return 0;
			}
		return ld_refuse_node(L, k);
	}
	if (scalar_quoted(L) || parse_number(t, n, &v) < 0)
		return ld_refuse_node(L, k);
	if (k->type == GF_KEY_UINT64) {
		uint64_t u;
		if (v.is_int && (!v.neg || v.mag == 0))
			u = v.mag;
		else if (!v.is_int && v.d >= 0 && v.d < 18446744073709551616.0 && v.d == floor(v.d))
			u = (uint64_t)v.d;
		else
			return ld_refuse(L, k, line, ev_got(L, got, sizeof got));
		*(uint64_t *)field = u;
		return 0;
	}
	if (!gf_scene_key_accepts(k, v.d))
		return ld_refuse(L, k, line, ev_got(L, got, sizeof got));
	gf_scene_key_store(k, &L->s, v.d);
	return 0;
}

/* Copy a scalar name of at most 47 bytes for a lookup; "" if longer. */
static const char *scalar_name(const loader *L, char *buf, size_t len)
{
	size_t n = L->ev.data.scalar.length;
	if (n >= len || memchr(L->ev.data.scalar.value, '\0', n))
		n = 0;
	memcpy(buf, L->ev.data.scalar.value, n);
	buf[n] = '\0';
	return buf;
}

static int ld_obs_list(loader *L, const gf_scene_key *k)
{
	unsigned bits = 0;
	char name[48], shown[48], known[256], got[64];

	if (scalar_null(L))
		goto done;
	if (L->ev.type != YAML_SEQUENCE_START_EVENT)
		return ld_refuse_node(L, k);
	for (int r;;) {
		if ((r = ld_next(L)) < 0)
			return r;
		if (L->ev.type == YAML_SEQUENCE_END_EVENT)
			break;
		if (!is_scalar(L))
			return ld_fail(L, ev_line(L), "key '%s' must be a list of observable names "
				       "(got %s as an item).", k->name, ev_got(L, got, sizeof got));
		unsigned bit = gf_obs_lookup(scalar_name(L, name, sizeof name));
		clean(shown, sizeof shown, (const char *)L->ev.data.scalar.value,
		      L->ev.data.scalar.length);
		if (!bit) {
			known[0] = '\0';
			for (int i = 0; i < GF_OBS_COUNT; i++)
				snprintf(known + strlen(known), sizeof known - strlen(known), "%s%s",
					 i ? ", " : "", gf_obs_name(1u << i));
			return ld_fail(L, ev_line(L), "unknown observable '%s' in key '%s' (known: %s).",
				       shown, k->name, known);
		}
		if (bits & bit)
			return ld_fail(L, ev_line(L), "observable '%s' is listed twice in key '%s'.",
				       shown, k->name);
		bits |= bit;
	}
done:
	*(unsigned *)((char *)&L->s + k->offset) = bits;
	return 0;
}

static int ld_targets(loader *L, const gf_scene_key *k)
{
	double t[GF_AVG_COUNT] = { 0 };
	char name[48], shown[48], known[512], got[64];

	if (scalar_null(L))
		goto done;
	if (L->ev.type != YAML_MAPPING_START_EVENT)
		return ld_refuse_node(L, k);
	for (int r;;) {
		if ((r = ld_next(L)) < 0)
			return r;
		if (L->ev.type == YAML_MAPPING_END_EVENT)
			break;
		if (!is_scalar(L))
			return ld_fail(L, ev_line(L), "keys of '%s' must be average names (got %s).",
				       k->name, ev_got(L, got, sizeof got));
		int a = gf_avg_lookup(scalar_name(L, name, sizeof name));
		clean(shown, sizeof shown, (const char *)L->ev.data.scalar.value,
		      L->ev.data.scalar.length);
		if (a < 0) {
			known[0] = '\0';
			for (int i = 0; i < GF_AVG_COUNT; i++)
				snprintf(known + strlen(known), sizeof known - strlen(known), "%s%s",
					 i ? ", " : "", gf_avg_name(i));
			return ld_fail(L, ev_line(L), "unknown average '%s' in key '%s' (known: %s).",
				       shown, k->name, known);
		}
		if (t[a] != 0)
			return ld_fail(L, ev_line(L), "duplicate key '%s.%s'.", k->name, shown);
		if ((r = ld_next(L)) < 0)
			return r;
		number v;
		if (!is_scalar(L) || scalar_quoted(L) ||
		    parse_number((const char *)L->ev.data.scalar.value, L->ev.data.scalar.length, &v) < 0 ||
		    !isfinite(v.d) || !(v.d > 0))
			return ld_fail(L, ev_line(L), "key '%s.%s' must be a standard error > 0 (got %s).",
				       k->name, shown, ev_got(L, got, sizeof got));
		t[a] = v.d;
	}
done:
	memcpy((char *)&L->s + k->offset, t, sizeof t);
	return 0;
}

/* The current event starts the value of path ("" for the whole scene). */
static int ld_node(loader *L, const char *path)
{
	const gf_scene_key *k = gf_scene_key_find(path, strlen(path));
	char child[PATH_MAX_LEN + 1], known[512], got[64];
	uint64_t seen = 0;
	size_t pl = strlen(path);

	if (k) {
		if (k->type == GF_KEY_OBS_LIST)
			return ld_obs_list(L, k);
		if (k->type == GF_KEY_TARGET_MAP)
			return ld_targets(L, k);
		return ld_scalar(L, k);
	}
	if (L->ev.type != YAML_MAPPING_START_EVENT) {
		gf_scene_key_children(path, known, sizeof known);
		if (!pl)
			return ld_fail(L, ev_line(L), "a scene must be a mapping of %s (got %s).",
				       known, ev_got(L, got, sizeof got));
		return ld_fail(L, ev_line(L), "key '%s' must be a mapping of %s (got %s).",
			       path, known, ev_got(L, got, sizeof got));
	}
	for (int r;;) {
		if ((r = ld_next(L)) < 0)
			return r;
		if (L->ev.type == YAML_MAPPING_END_EVENT)
			return 0;
		size_t line = ev_line(L);
		if (!is_scalar(L))
			return ld_fail(L, line, "keys of %s%s%s must be names (got %s).",
				       pl ? "'" : "the scene", path, pl ? "'" : "",
				       ev_got(L, got, sizeof got));
		size_t n = L->ev.data.scalar.length;
		const char *name = (const char *)L->ev.data.scalar.value;
		if (n > GF_SCENE_KEY_MAX) {
			clean(child, 40, name, n);
			return ld_fail(L, line, "key '%s%s%s' is longer than %d characters.",
				       path, pl ? "." : "", child, GF_SCENE_KEY_MAX);
		}
		snprintf(child, sizeof child, "%s%s%.*s", path, pl ? "." : "", (int)n, name);
		const gf_scene_key *ck = NULL;
		int id = -1;
		if (n && !memchr(name, '.', n) && !memchr(name, '\0', n)) {
			ck = gf_scene_key_find(child, strlen(child));
			id = ck ? (int)(ck - gf_scene_keys) : gf_scene_key_section(child, strlen(child));
		}
		if (id < 0)
			return ld_unknown(L, line, child);
		if (seen & (UINT64_C(1) << id))
			return ld_fail(L, line, "duplicate key '%s'.", child);
		seen |= UINT64_C(1) << id;
		if (ck)
			L->line[id] = line;
		if ((r = ld_next(L)) < 0 || (r = ld_node(L, child)) < 0)
			return r;
	}
}

/* Parse one YAML document as the value of path and check the result. */
static int ld_document(loader *L, const char *path)
{
	int r, key = -1, other = -1;
	char msg[1024];

	if ((r = ld_next(L)) < 0 || (r = ld_next(L)) < 0)  /* stream start, document start */
		return r;
	if (L->ev.type == YAML_STREAM_END_EVENT && *path)
		return ld_fail(L, 0, "key '%s' must have a value (got only a comment).", path);
	if (L->ev.type != YAML_STREAM_END_EVENT) {
		if ((r = ld_next(L)) < 0)
			return r;
		if (*path || !scalar_null(L))
			if ((r = ld_node(L, path)) < 0)
				return r;
		if ((r = ld_next(L)) < 0 || (r = ld_next(L)) < 0)  /* document end, then? */
			return r;
		if (L->ev.type != YAML_STREAM_END_EVENT)
			return ld_fail(L, ev_line(L), "a scene is one YAML document (got a second one).");
	}
	if (gf_scene_check(&L->s, &key, &other, msg, sizeof msg) < 0) {
		size_t line = key >= 0 ? L->line[key] : 0;
		if (!line && other >= 0)
			line = L->line[other];
		return ld_fail(L, line, "%s", msg);
	}
	return 0;
}

static int load(const char *text, size_t len, const char *origin, const char *set_key,
		gf_scene *s, size_t *ret_lines, char *err, size_t errlen)
{
	loader L;
	int r;

	memset(&L, 0, sizeof L);
	L.origin = origin;
	L.set_key = set_key;
	L.err = err;
	L.errlen = errlen;
	memcpy(&L.s, s, sizeof *s);
	if (!yaml_parser_initialize(&L.parser)) {
		snprintf(err, errlen, "%s: out of memory reading the scene.", origin);
		return -ENOMEM;
	}
	yaml_parser_set_input_string(&L.parser, (const unsigned char *)text, len);
	r = ld_document(&L, set_key ? set_key : "");
	if (L.have_ev)
		yaml_event_delete(&L.ev);
	yaml_parser_delete(&L.parser);
	if (r == 0)
		memcpy(s, &L.s, sizeof *s);
	if (r == 0 && ret_lines)
		memcpy(ret_lines, L.line, sizeof L.line);
	return r;
}

int gf_scene_load_string(const char *text, size_t len, const char *origin,
			 gf_scene *s, char *err, size_t errlen)
{
	if (!origin)
		origin = "<string>";
	if (len > TEXT_MAX) {
		snprintf(err, errlen, "%s: a scene must be at most 1 MiB (got %zu bytes).", origin, len);
		return -EINVAL;
	}
	return load(text, len, origin, NULL, s, NULL, err, errlen);
}

int gf_scene_load_file(const char *path, gf_scene *s, char *err, size_t errlen)
{
	return gf_scene_load_file_lines(path, s, NULL, err, errlen);
}

int gf_scene_load_file_lines(const char *path, gf_scene *s, size_t *ret_lines, char *err,
			     size_t errlen)
{
	FILE *f = fopen(path, "rb");
	char *buf = NULL;
	size_t n;
	int r;

	if (!f) {
		r = -errno;
		snprintf(err, errlen, "%s: cannot open the scene file: %s.", path, strerror(-r));
		return r;
	}
	buf = malloc(TEXT_MAX + 1);
	if (!buf) {
		r = -ENOMEM;
		snprintf(err, errlen, "%s: out of memory reading the scene.", path);
		goto out_close;
	}
	errno = 0;
	n = fread(buf, 1, TEXT_MAX + 1, f);
	if (ferror(f)) {
		r = errno ? -errno : -EIO;
		snprintf(err, errlen, "%s: cannot read the scene file: %s.", path, strerror(-r));
	} else if (n > TEXT_MAX) {
		r = -EINVAL;
		snprintf(err, errlen, "%s: a scene must be at most 1 MiB.", path);
	} else {
		r = load(buf, n, path, NULL, s, ret_lines, err, errlen);
	}
	free(buf);
out_close:
	fclose(f);
	return r;
}

int gf_scene_set(gf_scene *s, const char *assignment, char *err, size_t errlen)
{
	const char *eq = strchr(assignment, '=');
	char key[GF_SCENE_KEY_MAX + 1], shown[GF_SCENE_KEY_MAX + 1];
	size_t kl = eq ? (size_t)(eq - assignment) : strlen(assignment);
	loader L = { .origin = "--set", .err = err, .errlen = errlen };

	clean(shown, sizeof shown, assignment, kl);
	if (!eq) {
		snprintf(err, errlen, "--set %s: an override must have the form KEY=VALUE "
			 "(got no '=').", shown);
		return -EINVAL;
	}
	if (kl > GF_SCENE_KEY_MAX || kl == 0 || memchr(assignment, '\0', kl) ||
	    (!gf_scene_key_find(assignment, kl) && gf_scene_key_section(assignment, kl) < 0)) {
		L.set_key = shown;
		return ld_unknown(&L, 0, shown);
	}
	memcpy(key, assignment, kl);
	key[kl] = '\0';
	const char *value = eq + 1;
	if (!value[strspn(value, " \t\r\n")])
		value = "~";  /* an empty VALUE is YAML null: an empty list or map */
	size_t vl = strlen(value);
	if (vl > TEXT_MAX) {
		snprintf(err, errlen, "--set %s: a value must be at most 1 MiB (got %zu bytes).", key, vl);
		return -EINVAL;
	}
	return load(value, vl, "--set", key, s, NULL, err, errlen);
}

/* ------------------------------------------------------------- format */

typedef struct out {
	char *buf;
	size_t len, used;
} out;

static void out_printf(out *o, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void out_printf(out *o, const char *fmt, ...)
{
	va_list ap;
	va_start(ap, fmt);
	int n = vsnprintf(o->used < o->len ? o->buf + o->used : NULL,
			  o->used < o->len ? o->len - o->used : 0, fmt, ap);
	va_end(ap);
	if (n > 0)
		o->used += (size_t)n;
}

/* The YAML text of one key's value in s. */
static void format_value(const gf_scene_key *k, const gf_scene *s, out *o)
{
	const char *p = (const char *)s + k->offset;
	char num[40];

	switch (k->type) {
	case GF_KEY_STRING:
		out_printf(o, "\"");
		for (size_t i = 0; i < k->size && p[i]; i++) {
			unsigned char c = (unsigned char)p[i];
			if (c == '"' || c == '\\')
				out_printf(o, "\\%c", c);
			else if (c < 0x20 || c == 0x7f)
				out_printf(o, "\\x%02x", c);
			else
				out_printf(o, "%c", c);
		}
		out_printf(o, "\"");
		return;
	case GF_KEY_UINT64:
		out_printf(o, "%" PRIu64, *(const uint64_t *)p);
		return;
	case GF_KEY_ENUM: {
		int v = *(const int *)p, n = 0;
		while (k->names[n])
			n++;
		if (v >= 0 && v < n)
			out_printf(o, "%s", k->names[v]);
		else
			out_printf(o, "%d", v);
		return;
	}
	case GF_KEY_OBS_LIST: {
		unsigned v = *(const unsigned *)p;
		const char *sep = "";
		out_printf(o, "[");
		for (int i = 0; i < GF_OBS_COUNT; i++)
			if (v & (1u << i)) {
				out_printf(o, "%s%s", sep, gf_obs_name(1u << i));
				sep = ", ";
			}
		out_printf(o, "]");
		return;
	}
	case GF_KEY_TARGET_MAP: {
		const double *t = (const double *)p;
		const char *sep = "";
		out_printf(o, "{");
		for (int i = 0; i < GF_AVG_COUNT; i++)
			if (t[i] != 0) {
				gf_scene_format_double(t[i], num, sizeof num);
				out_printf(o, "%s%s: %s", sep, gf_avg_name(i), num);
				sep = ", ";
			}
		out_printf(o, "}");
		return;
	}
	case GF_KEY_INT:
		if (k->size == sizeof(int64_t))
			out_printf(o, "%" PRId64, *(const int64_t *)p);
		else
			out_printf(o, "%d", *(const int *)p);
		return;
	case GF_KEY_DOUBLE:
		gf_scene_format_double(*(const double *)p, num, sizeof num);
		out_printf(o, "%s", num);
		return;
	}
}

int gf_scene_format(const gf_scene *s, char *buf, size_t len)
{
	out o = { buf, len, 0 };
	const char *prev = "";  /* the previous key, to open sections once */

	if (len)
		buf[0] = '\0';
	out_printf(&o, "# granflow %s scene, every key resolved\n", GF_VERSION_STRING);
	for (size_t i = 0; i < GF_SCENE_NKEYS; i++) {
		const gf_scene_key *k = &gf_scene_keys[i];
		const char *name = k->name, *leaf = name;
		int depth = 0;

		/* open every section of name that prev is not in */
		for (const char *dot; (dot = strchr(leaf, '.')); leaf = dot + 1, depth++) {
			size_t pre = (size_t)(dot - name);
			if (strncmp(prev, name, pre + 1) != 0)
				out_printf(&o, "%*s%.*s:\n", 2 * depth, "", (int)(dot - leaf), leaf);
		}
		size_t start = o.used;
		out_printf(&o, "%*s%s: ", 2 * depth, "", leaf);
		format_value(k, s, &o);
		int pad = 40 - (int)(o.used - start);
		out_printf(&o, "%*s  # %s\n", pad > 0 ? pad : 0, "", k->doc);
		prev = name;
	}
	return o.used > INT32_MAX ? INT32_MAX : (int)o.used;
}
