/* control_cmds.c - the commands of the control protocol (protocol.h).
 *
 * One row per command in commands[] (name, usage, doc, handler), and
 * handle_line, which splits a request line into words and calls the
 * handler.  The handlers build their replies with jansson only and ask
 * every simulation question through control_ops; a large `series` reply is
 * handed back (c->deferred) for control.c to write incrementally.
 */
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <jansson.h>

#include "granflow/protocol.h"
#include "control.h"
#include "control_impl.h"

#define MAX_WORDS 8


/* ------------------------------------------------------------ JSON helpers */

/* A JSON number, or null when x is not finite. */
static json_t *jnum(double x)
{
	return isfinite(x) ? json_real(x) : json_null();
}

/* A JSON string; text that is not valid UTF-8 is replaced by a note. */
static json_t *jstr(const char *s)
{
	json_t *j = json_string(s);
	return j ? j : json_string("(not valid UTF-8)");
}

json_t *reply_error(const char *fmt, ...)
{
	char msg[1024];
	va_list ap;
	va_start(ap, fmt);
	vsnprintf(msg, sizeof(msg), fmt, ap);
	va_end(ap);
	return json_pack("{s:o}", GF_PF_ERROR, jstr(msg));
}

/* Length of the longest prefix of s (at most max bytes) that ends on a
 * UTF-8 character boundary, for quoting user input in an error. */
static size_t utf8_prefix(const char *s, size_t max)
{
	size_t n = strlen(s);
	if (n <= max)
		return n;
	n = max;
	while (n > 0 && ((unsigned char)s[n] & 0xC0) == 0x80)
		n--;
	return n;
}

/* 1 if buf[0..len) is well-formed UTF-8 (no overlongs, surrogates or
 * code points above U+10FFFF). */
static int utf8_valid(const unsigned char *s, size_t len)
{
	size_t i = 0;
	while (i < len) {
		unsigned c = s[i];
		size_t k;
		unsigned cp, min;
		if (c < 0x80) {
			i++;
			continue;
		} else if ((c & 0xE0) == 0xC0) {
			k = 1; cp = c & 0x1F; min = 0x80;
		} else if ((c & 0xF0) == 0xE0) {
			k = 2; cp = c & 0x0F; min = 0x800;
		} else if ((c & 0xF8) == 0xF0) {
			k = 3; cp = c & 0x07; min = 0x10000;
		} else {
			return 0;
		}
		if (i + k >= len)
			return 0;
		for (size_t j = 1; j <= k; j++) {
			if ((s[i + j] & 0xC0) != 0x80)
				return 0;
			cp = (cp << 6) | (s[i + j] & 0x3F);
		}
		if (cp < min || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF))
			return 0;
		i += k + 1;
	}
	return 1;
}

/* ------------------------------------------------------------ commands */

/* The commands, one row each (the handlers are below): name, usage, doc
 * (what `help` returns), handler. */
static json_t *cmd_status(control *c, int argc, char **argv);
static json_t *cmd_get(control *c, int argc, char **argv);
static json_t *cmd_series(control *c, int argc, char **argv);
static json_t *cmd_observables(control *c, int argc, char **argv);
static json_t *cmd_crystal(control *c, int argc, char **argv);
static json_t *cmd_checkpoint(control *c, int argc, char **argv);
static json_t *cmd_stop(control *c, int argc, char **argv);
static json_t *cmd_help(control *c, int argc, char **argv);

static const struct {
	const char *name, *usage, *doc;
	json_t *(*fn)(control *c, int argc, char **argv);
} commands[] = {
	{ GF_CMD_STATUS, "status",
	  "scene, phase, collisions, time, collisions per second, ETA, last snapshot, digest", cmd_status },
	{ GF_CMD_GET, "get NAME [blocks]",
	  "T, gamma_cal: latest sample; an average (N1, p, ...): its latest block value; with its time and collision count",
	  cmd_get },
	{ GF_CMD_SERIES, "series NAME [since=TIME] [limit=N] [blocks]",
	  "T, gamma_cal: sampled points; an average (or with blocks): its block values (at most 512); "
	  "those with time > TIME (default all), the last N of them (default 1000, at most 100000)",
	  cmd_series },
	{ GF_CMD_OBSERVABLES, "observables",
	  "every measured average so far with its unit, standard error, blocks, n_eff, drift z; "
	  "the slow shear mode; stationarity verdict", cmd_observables },
	{ GF_CMD_CRYSTAL, "crystal",
	  "latest crystal status (fluid|ordering|crystal), crystalline fraction, psi6, band {centre, width} or null, since, time, "
	  "orientation, band_area_fraction, plug_velocity, onset", cmd_crystal },
	{ GF_CMD_CHECKPOINT, "checkpoint", "write a snapshot (and the live results.h5) now and return its path",
	  cmd_checkpoint },
	{ GF_CMD_STOP, "stop", "write a final snapshot and results.h5, then exit 0", cmd_stop },
	{ GF_CMD_HELP, "help", "this list, and the unit of every field", cmd_help },
};

static int series_lookup(const char *name)
{
	if (!strcmp(name, GF_SERIES_NAME_T))
		return GF_SERIES_T;
	if (!strcmp(name, GF_SERIES_NAME_GAMMA_CAL))
		return GF_SERIES_GAMMA_CAL;
	return -1;
}

/* The series named by word, or NULL with *ret_err set to an error reply. */
static const gf_series *want_series(control *c, const char *cmd, const char *word, json_t **ret_err)
{
	int which = series_lookup(word);
	if (which < 0) {
		*ret_err = reply_error("%s: unknown series '%.*s'; known: T, gamma_cal", cmd,
				       (int)utf8_prefix(word, 64), word);
		return NULL;
	}
	const gf_series *s = c->ops.series(c->ops.ctx, which);
	if (!s) {
		*ret_err = reply_error("%s: this scene does not measure %s (its observables "
				       "must list %s)", cmd, word,
				       which == GF_SERIES_T ? "temperature or stress" : "shear_rate");
		return NULL;
	}
	if (s->n == 0) {
		*ret_err = reply_error("%s: no %s sample yet", cmd, word);
		return NULL;
	}
	return s;
}

static json_t *status_targets(control *c);

static json_t *cmd_status(control *c, int argc, char **argv)
{
	control_status st;
	char digest[32];
	if (argc != 1)
		return reply_error("usage: status (no arguments)");
	memset(&st, 0, sizeof(st));
	c->ops.status(c->ops.ctx, &st);
	snprintf(digest, sizeof(digest), "0x%016llx", (unsigned long long)st.digest);
	return json_pack("{s:i,s:o,s:o,s:I,s:o,s:o,s:o,s:o,s:s,s:I,s:o*}",
			 GF_PF_PROTOCOL, GF_PROTOCOL_VERSION,
			 GF_PF_SCENE, jstr(st.scene ? st.scene : ""),
			 GF_PF_PHASE, jstr(st.phase ? st.phase : ""),
			 GF_PF_COLLISIONS, (json_int_t)st.collisions,
			 GF_PF_TIME, jnum(st.time),
			 GF_PF_RATE, jnum(st.rate),
			 GF_PF_ETA, jnum(st.eta),
			 GF_PF_LAST_SNAP, st.last_snapshot ? jstr(st.last_snapshot) : json_null(),
			 GF_PF_DIGEST, digest,
			 GF_PF_PID, (json_int_t)getpid(),
			 GF_PF_TARGETS, status_targets(c));
}

/* Issue 11 item 4: the block values of an average (gf_run_avg_blocks). */
struct avg_blocks {
	int n;
	uint64_t width;
	double t[GF_RUN_BLOCKS_MAX], v[GF_RUN_BLOCKS_MAX];
	uint64_t c[GF_RUN_BLOCKS_MAX];
};

/* The block values of the average named by word into *b (malloc'd, free
 * it), or NULL with *ret_err set to an error reply (or NULL: out of memory). */
static struct avg_blocks *want_blocks(control *c, const char *cmd, const char *word, json_t **ret_err)
{
	int k = gf_avg_lookup(word);
	*ret_err = NULL;
	if (k < 0) {
		*ret_err = reply_error("%s: unknown series or average '%.*s'; known: the series T, gamma_cal "
				       "and every average `observables` lists (N1, p, mu, ...)", cmd,
				       (int)utf8_prefix(word, 64), word);
		return NULL;
	}
	if (!c->ops.blocks) {
		*ret_err = reply_error("%s: block values are not available here", cmd);
		return NULL;
	}
	struct avg_blocks *b = malloc(sizeof(*b));
	if (!b)
		return NULL;
	b->n = c->ops.blocks(c->ops.ctx, k, b->t, b->v, b->c, &b->width);
	if (b->n < 0 || b->n > GF_RUN_BLOCKS_MAX)
		*ret_err = reply_error("%s: this scene does not measure %s (see `observables`)", cmd, word);
	else if (b->n == 0)
		*ret_err = reply_error("%s: no measured block of %s yet", cmd, word);
	if (*ret_err) {
		free(b);
		return NULL;
	}
	return b;
}

/* "blocks" as the last word: block values even for T and gamma_cal. */
static int want_block_values(int *argc, char **argv)
{
	if (*argc > 2 && !strcmp(argv[*argc - 1], "blocks")) {
		(*argc)--;
		return 1;
	}
	return 0;
}

static json_t *cmd_get(control *c, int argc, char **argv)
{
	json_t *err = NULL;
	int blocks = want_block_values(&argc, argv);
	if (argc != 2)
		return reply_error("usage: get NAME [blocks] (NAME: T, gamma_cal or an average)");
	if (blocks || series_lookup(argv[1]) < 0) {
		struct avg_blocks *b = want_blocks(c, "get", argv[1], &err);
		if (!b)
			return err;
		int i = b->n - 1;
		json_t *r = json_pack("{s:s,s:s,s:o,s:o,s:I,s:I}", GF_PF_NAME, argv[1], GF_PF_KIND, "blocks",
				      GF_PF_VALUE, jnum(b->v[i]), GF_PF_TIME, jnum(b->t[i]),
				      GF_PF_COLLISIONS, (json_int_t)b->c[i], GF_PF_BLOCK_WIDTH, (json_int_t)b->width);
		free(b);
		return r;
	}
	const gf_series *s = want_series(c, "get", argv[1], &err);
	if (!s)
		return err;
	int64_t i = s->n - 1;
	return json_pack("{s:s,s:s,s:o,s:o,s:I}", GF_PF_NAME, argv[1], GF_PF_KIND, "samples",
			 GF_PF_VALUE, jnum(s->value[i]), GF_PF_TIME, jnum(s->time[i]),
			 GF_PF_COLLISIONS, (json_int_t)s->step[i]);
}

/* The block values with time > since, the last limit of them (at most
 * GF_RUN_BLOCKS_MAX: a bounded reply, formatted at once). */
static json_t *series_blocks(control *c, const char *name, double since, long long limit)
{
	json_t *err = NULL;
	struct avg_blocks *b = want_blocks(c, "series", name, &err);
	if (!b)
		return err;
	int lo = 0;
	while (lo < b->n && !(b->t[lo] > since))
		lo++;
	if (b->n - lo > limit)
		lo = b->n - (int)limit;
	json_t *t = json_array(), *v = json_array(), *n = json_array();
	for (int i = lo; t && v && n && i < b->n; i++) {
		json_array_append_new(t, jnum(b->t[i]));
		json_array_append_new(v, jnum(b->v[i]));
		json_array_append_new(n, json_integer((json_int_t)b->c[i]));
	}
	uint64_t width = b->width;
	free(b);
	if (!t || !v || !n) {
		json_decref(t);
		json_decref(v);
		json_decref(n);
		return NULL;
	}
	return json_pack("{s:s,s:s,s:I,s:o,s:o,s:o}", GF_PF_NAME, name, GF_PF_KIND, "blocks",
			 GF_PF_BLOCK_WIDTH, (json_int_t)width, GF_PF_T, t, GF_PF_VALUE, v,
			 GF_PF_COLLISIONS, n);
}

static json_t *cmd_series(control *c, int argc, char **argv)
{
	json_t *err = NULL;
	double since = -INFINITY;
	long long limit = GF_PROTO_SERIES_LIMIT;
	int blocks = want_block_values(&argc, argv);
	if (argc < 2)
		return reply_error("usage: series NAME [since=TIME] [limit=N] [blocks]");
	for (int k = 2; k < argc; k++) {
		char *eq = strchr(argv[k], '='), *end;
		if (eq && !strncmp(argv[k], GF_OPT_SINCE "=", eq - argv[k] + 1)) {
			errno = 0;
			since = strtod(eq + 1, &end);
			if (end == eq + 1 || *end || errno || !isfinite(since))
				return reply_error("series: since must be a finite number (got '%.*s')",
						   (int)utf8_prefix(eq + 1, 64), eq + 1);
		} else if (eq && !strncmp(argv[k], GF_OPT_LIMIT "=", eq - argv[k] + 1)) {
			errno = 0;
			limit = strtoll(eq + 1, &end, 10);
			if (end == eq + 1 || *end || errno || limit < 1 || limit > GF_PROTO_SERIES_LIMIT_MAX)
				return reply_error("series: limit must be an integer from 1 to %d (got '%.*s')",
						   GF_PROTO_SERIES_LIMIT_MAX,
						   (int)utf8_prefix(eq + 1, 64), eq + 1);
		} else {
			return reply_error("series: unknown argument '%.*s'; allowed: since=TIME, limit=N, blocks (last)",
					   (int)utf8_prefix(argv[k], 64), argv[k]);
		}
	}
	if (blocks || series_lookup(argv[1]) < 0)
		return series_blocks(c, argv[1], since, limit);
	const gf_series *s = want_series(c, "series", argv[1], &err);
	if (!s)
		return err;
	/* first point with time > since (times ascend) */
	int64_t lo = 0, hi = s->n;
	while (lo < hi) {
		int64_t mid = lo + (hi - lo) / 2;
		if (s->time[mid] > since)
			hi = mid;
		else
			lo = mid + 1;
	}
	if (s->n - lo > limit)
		lo = s->n - limit;
	if (c->allow_defer && s->n - lo > DEFER_POINTS) {
		struct series_gen *g = calloc(1, sizeof(*g));
		size_t m = (size_t)(s->n - lo);
		if (g)
			g->t = malloc(2 * m * sizeof(double));
		if (!g || !g->t) {
			free(g);
			return NULL;
		}
		g->v = g->t + m;
		memcpy(g->t, s->time + lo, m * sizeof(double));
		memcpy(g->v, s->value + lo, m * sizeof(double));
		g->n = (int64_t)m;
		snprintf(g->name, sizeof(g->name), "%s", argv[1]);
		c->deferred = g;
		return json_null();   /* a placeholder: the client writes g instead */
	}
	json_t *t = json_array(), *v = json_array();
	if (!t || !v) {
		json_decref(t);
		json_decref(v);
		return NULL;
	}
	for (int64_t i = lo; i < s->n; i++) {
		json_array_append_new(t, jnum(s->time[i]));
		json_array_append_new(v, jnum(s->value[i]));
	}
	return json_pack("{s:s,s:o,s:o}", GF_PF_NAME, argv[1], GF_PF_T, t, GF_PF_VALUE, v);
}

/* Issue 9: add to v (an average's or a target's object) why its stderr is
 * what it is, and what its run.target_error still needs (null: no target,
 * or the error is too short to tell); with all, also n_eff and the
 * correlation time.  Returns v. */
static json_t *error_fields(json_t *v, const gf_report *rep, int k, int all)
{
	json_t *need = json_null();
	if (!v)
		return NULL;
	if (rep->target[k] > 0 && isfinite(rep->need_collisions[k]))
		need = json_pack("{s:o,s:o,s:o,s:o}", GF_PF_TARGET, jnum(rep->target[k]),
				 GF_PF_COLLISIONS, jnum(rep->need_collisions[k]),
				 GF_PF_TIME, jnum(rep->need_time[k]),
				 GF_PF_WALL_SECONDS, jnum(rep->need_wall[k]));
	json_object_set_new(v, GF_PF_STDERR_REASON, json_string(gf_err_reason(rep->avg[k].status)));
	json_object_set_new(v, GF_PF_NEEDED, need ? need : json_null());
	if (all) {
		json_object_set_new(v, GF_PF_N_EFF, jnum(rep->avg[k].n_eff));
		json_object_set_new(v, GF_PF_TAU_TIME, jnum(rep->tau_time[k]));
		json_object_set_new(v, GF_PF_TAU_COLL, jnum(rep->tau_collisions[k]));
	}
	return v;
}

/* Issue 9: status's `targets`: each run.target_error entry with its current
 * error and what it still needs. */
static json_t *status_targets(control *c)
{
	gf_report *rep = malloc(sizeof(*rep));
	json_t *t = json_object();
	if (!rep || !t) {
		free(rep);
		return t;
	}
	c->ops.report(c->ops.ctx, rep);
	for (int k = 0; k < GF_AVG_COUNT; k++)
		if (rep->target[k] > 0)
			json_object_set_new(t, gf_avg_name(k),
					    error_fields(json_pack("{s:o,s:o}", GF_PF_TARGET, jnum(rep->target[k]),
								   GF_PF_STDERR, jnum(rep->avg[k].err)),
							 rep, k, 0));
	free(rep);
	return t;
}

static json_t *cmd_observables(control *c, int argc, char **argv)
{
	if (argc != 1)
		return reply_error("usage: observables (no arguments)");
	gf_report *rep = malloc(sizeof(*rep));
	if (!rep)
		return NULL;
	c->ops.report(c->ops.ctx, rep);
	json_t *obs = json_object();
	for (int k = 0; obs && k < GF_AVG_COUNT; k++) {
		if (!rep->have[k])
			continue;
		json_t *v = json_pack("{s:o,s:o,s:i,s:s,s:o}", GF_PF_MEAN, jnum(rep->avg[k].mean),
				      GF_PF_STDERR, jnum(rep->avg[k].err),
				      GF_PF_BLOCKS, rep->avg[k].blocks, GF_PF_UNIT, gf_avg_unit(k),
				      GF_PF_DRIFT_Z, jnum(rep->drift_z[k]));
		json_object_set_new(obs, gf_avg_name(k), error_fields(v, rep, k, 1));
	}
	json_t *slow = isfinite(rep->slow_tau_time)
		? json_pack("{s:o,s:o,s:b}", GF_PF_TAU_TIME, jnum(rep->slow_tau_time),
			    GF_PF_TAU_COLL, jnum(rep->slow_tau_collisions), GF_PF_TRUSTED, rep->slow_trusted)
		: json_null();
	json_t *r = json_pack("{s:o*,s:o,s:o,s:s,s:I,s:o,s:o*}", GF_PF_OBSERVABLES, obs,
			      GF_PF_STATIONARY, rep->judged ? json_boolean(rep->stationary) : json_null(),
			      GF_PF_VERDICT, jstr(rep->verdict),
			      GF_PF_PHASE, gf_phase_name(rep->phase),
			      GF_PF_MEASURED_COLLISIONS, (json_int_t)rep->measured_collisions,
			      GF_PF_MEASURED_TIME, jnum(rep->measured_time), GF_PF_SLOW_MODE, slow);
	free(rep);
	return r;
}

/* The latest crystal sample (gf_run_crystal's values: the run pushes every
 * status sample to the five crystal series, so their last points are the
 * latest report) and since when the status has been what it is: the time
 * of the first point of the last unbroken run of equal states.  The series
 * also survive a resume, so `since` is the one of the run that never
 * stopped.  Reply fields: status, fraction, psi6, band (object or null),
 * since, time, and from the run's report (ops.crystal) orientation,
 * band_area_fraction, plug_velocity, onset (null when undefined). */
static json_t *cmd_crystal(control *c, int argc, char **argv)
{
	const gf_series *st, *fr, *ps, *ce, *wi;
	if (argc != 1)
		return reply_error("usage: crystal (no arguments)");
	st = c->ops.series(c->ops.ctx, GF_SERIES_CRYSTAL_STATE);
	fr = c->ops.series(c->ops.ctx, GF_SERIES_CRYSTAL_FRACTION);
	ps = c->ops.series(c->ops.ctx, GF_SERIES_PSI6);
	ce = c->ops.series(c->ops.ctx, GF_SERIES_BAND_CENTRE);
	wi = c->ops.series(c->ops.ctx, GF_SERIES_BAND_WIDTH);
	if (!st || !fr || !ps || !ce || !wi)
		return json_pack("{s:s,s:s}", GF_PF_STATUS, "not measured", GF_PF_NOTE,
				 "this scene does not measure the crystal status (its observables "
				 "must list crystal)");
	int64_t n = st->n;
	if (n == 0 || fr->n != n || ps->n != n || ce->n != n || wi->n != n)
		return reply_error("crystal: no crystal sample yet");
	int64_t i = n - 1, k = i;
	double state = st->value[i];
	while (k > 0 && st->value[k - 1] == state)
		k--;
	const char *name = state == 2 ? "crystal" : state == 1 ? "ordering" : "fluid";
	json_t *band = state == 2 ? json_pack("{s:o,s:o}", GF_PF_CENTRE, jnum(ce->value[i]),
					       GF_PF_WIDTH, jnum(wi->value[i])) : json_null();
	json_t *rep = json_pack("{s:s,s:o,s:o,s:o*,s:o,s:o}", GF_PF_STATUS, name,
				GF_PF_FRACTION, jnum(fr->value[i]), GF_PF_PSI6, jnum(ps->value[i]),
				GF_PF_BAND, band, GF_PF_SINCE, jnum(st->time[k]), GF_PF_TIME, jnum(st->time[i]));
	gf_crystal_report cr;
	if (rep && c->ops.crystal && c->ops.crystal(c->ops.ctx, &cr) == 0) {
		/* the band's lattice and plug, and the onset (null when undefined) */
		json_object_set_new(rep, GF_PF_ORIENTATION, jnum(cr.orientation));
		json_object_set_new(rep, GF_PF_BAND_AREA_FRACTION, jnum(cr.band_area_fraction));
		json_object_set_new(rep, GF_PF_PLUG_VELOCITY, jnum(cr.plug_velocity));
		json_object_set_new(rep, GF_PF_ONSET, jnum(cr.onset));
	}
	return rep;
}

static json_t *cmd_checkpoint(control *c, int argc, char **argv)
{
	char path[4096], err[1024];
	if (argc != 1)
		return reply_error("usage: checkpoint (no arguments)");
	if (c->ops.checkpoint(c->ops.ctx, path, sizeof(path), err, sizeof(err)) < 0)
		return reply_error("%s", err);
	return json_pack("{s:o}", GF_PF_SNAPSHOT, jstr(path));
}

static json_t *cmd_stop(control *c, int argc, char **argv)
{
	char path[4096], err[1024];
	if (argc != 1)
		return reply_error("usage: stop (no arguments)");
	if (c->ops.stop(c->ops.ctx, path, sizeof(path), err, sizeof(err)) < 0)
		return json_pack("{s:o,s:b}", GF_PF_ERROR, jstr(err), GF_PF_STOPPING, 1);
	return json_pack("{s:o,s:b}", GF_PF_SNAPSHOT, jstr(path), GF_PF_STOPPING, 1);
}

static json_t *cmd_help(control *c, int argc, char **argv)
{
	if (argc != 1)
		return reply_error("usage: help (no arguments)");
	json_t *list = json_array();
	for (size_t k = 0; list && k < sizeof(commands) / sizeof(commands[0]); k++)
		json_array_append_new(list, json_pack("{s:s,s:s,s:s}", GF_PF_NAME, commands[k].name,
						      GF_PF_USAGE, commands[k].usage,
						      GF_PF_DOC, commands[k].doc));
	/* the unit of every field that has one, and of every average and series */
	json_t *units = json_pack("{s:s,s:s,s:s,s:s,s:s,s:s,s:s}", GF_PF_TIME, "1/gamma",
				  GF_PF_MEASURED_TIME, "1/gamma", GF_PF_SINCE, "1/gamma",
				  GF_PF_RATE, "1/s", GF_PF_ETA, "s", GF_PF_TAU_TIME, "1/gamma",
				  GF_PF_TAU_COLL, "collisions per disk");
	for (int k = 0; units && k < GF_AVG_COUNT; k++)
		json_object_set_new(units, gf_avg_name(k), json_string(gf_avg_unit(k)));
	for (int k = 0; units && k < GF_SERIES_COUNT; k++)
		if (!json_object_get(units, gf_series_name(k)))
			json_object_set_new(units, gf_series_name(k), json_string(gf_series_unit(k)));
	return json_pack("{s:i,s:o*,s:o*}", GF_PF_PROTOCOL, GF_PROTOCOL_VERSION, GF_PF_COMMANDS, list,
			 GF_PF_UNITS, units);
}


/* Answer one request line (without its '\n'). */
json_t *handle_line(control *c, const char *line, size_t len)
{
	char buf[GF_PROTO_MAX_REQUEST + 1];
	char *argv[MAX_WORDS + 1];
	int argc = 0;
	if (len > 0 && line[len - 1] == '\r')
		len--;
	if (memchr(line, '\0', len))
		return reply_error("request contains a NUL byte");
	if (!utf8_valid((const unsigned char *)line, len))
		return reply_error("request is not valid UTF-8");
	memcpy(buf, line, len);
	buf[len] = 0;
	for (char *save = NULL, *w = strtok_r(buf, " \t", &save); w; w = strtok_r(NULL, " \t", &save)) {
		if (argc == MAX_WORDS)
			return reply_error("too many words in the request (at most %d)", MAX_WORDS);
		argv[argc++] = w;
	}
	argv[argc] = NULL;
	if (argc == 0)
		return reply_error("empty request; send 'help' for the list of commands");
	for (size_t k = 0; k < sizeof(commands) / sizeof(commands[0]); k++)
		if (!strcmp(argv[0], commands[k].name))
			return commands[k].fn(c, argc, argv);
	return reply_error("unknown command '%.*s'; send 'help' for the list of commands",
			   (int)utf8_prefix(argv[0], 64), argv[0]);
}
