/* run_state.c - the run's exact state: its rows of the state table, loading, the digest.
 *
 * run_state_table lists every module's fields (engine, observables,
 * blocks, series, phases, crystal report) for gf_state_save and
 * gf_state_load (state.c); the digest is the bitwise identity of a run.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "run_impl.h"

static const char *const blocks_module[4] = { "blocks/main", "blocks/wall", "blocks/gr", "blocks/angles" };

/* Loading format 3: a histogram's super-blocks (cap HIST_BLOCKS) were 512
 * blocks then; read them into a store of that shape, converted after the
 * scatter (run_state_finish).  NULL (st->oom) without memory. */
static gf_blocks *stage_v3(gf_state *st, const char *mod, gf_blocks *k, int nvar)
{
	gf_blocks *from = st->nconv < 4 ? gf_blocks_new(nvar, GF_RUN_BLOCKS_MAX) : NULL;
	if (!from) {
		st->oom = 1;
		return NULL;
	}
	st->conv[st->nconv++] = (struct state_conv){ from, k, mod };
	return from;
}

void obs_state_blocks(gf_state *st, const char *mod, gf_blocks *k, const char *what)
{
	if (st->loading && st->format == 3 && k->cap == HIST_BLOCKS && !(k = stage_v3(st, mod, k, k->nvar)))
		return;
	field_range(STATE_SCALAR(st, mod, "nvar", GF_FT_I32, &k->nvar, "", "variables per block"), k->nvar, k->nvar);
	field_range(STATE_SCALAR(st, mod, "cap", GF_FT_I32, &k->cap, "", "blocks stored before a merge"), k->cap, k->cap);
	/* below cap: a full store is merged at once (gf_blocks_add), and the
	 * next block is written at row n */
	field_range(STATE_SCALAR(st, mod, "n", GF_FT_I32, &k->n, "", "blocks stored"), 0, k->cap - 1);
	STATE_SCALAR(st, mod, "width", GF_FT_U64, &k->width, "", "elementary blocks per stored block");
	STATE_SCALAR(st, mod, "pending_n", GF_FT_U64, &k->pending_n, "", "elementary blocks in the pending block");
	STATE_SCALAR(st, mod, "total", GF_FT_U64, &k->total, "", "elementary blocks added");
	state_add(st, mod, "sum", GF_FT_F64, 2, (uint64_t)k->cap, (uint64_t)k->nvar, k->sum, 0, "", what);
	STATE_ARRAY(st, mod, "pending", GF_FT_F64, k->pending, k->nvar, "", "sums of the pending block");
}

/* The invariants of stats.c, with n x width + pending_n computed without
 * wrapping around 2^64 (a file's sizes: a wrapped total would pass). */
static int blocks_consistent(const gf_blocks *k)
{
	return k->width > 0 && !(k->width & (k->width - 1)) && k->pending_n < k->width &&
	       (k->n == 0 || k->width <= (UINT64_MAX - k->pending_n) / (uint64_t)k->n) &&
	       k->total == (uint64_t)k->n * k->width + k->pending_n;
}

static uint64_t run_digest(const gf_run *r, uint64_t h, const gf_blocks *main, const gf_blocks *gr,
			   const gf_blocks *ang);

/* A field added to one of these structs must be added to the table below
 * (or declared derived) before this compiles again. */
_Static_assert(sizeof(gf_blocks) == 4 * 3 + 4 + 3 * 8 + 2 * 8, "gf_blocks changed: update blocks_table");

void run_state_table(gf_run *r, gf_state *st)
{
	const char *R = "run";
	engine_state_table(r->eng, st);
	field_range(STATE_SCALAR(st, R, "phase", GF_FT_I32, &r->phase, "", "0 equilibrating, 1 measuring, 2 done"),
		    GF_PHASE_EQUILIBRATING, GF_PHASE_DONE);
	STATE_SCALAR(st, R, "meas_start", GF_FT_U64, &r->meas_start, "", "collision count where measuring began");
	STATE_SCALAR(st, R, "next_block", GF_FT_U64, &r->next_block, "", "collision count closing the current block");
	STATE_SCALAR(st, R, "next_sample", GF_FT_U64, &r->next_sample, "", "collision count of the next series sample");
	STATE_SCALAR(st, R, "next_struct", GF_FT_U64, &r->next_struct, "", "collision count of the next structure sample");
	field_range(STATE_SCALAR(st, R, "targets_met", GF_FT_I32, &r->targets_met, "", "1 when the target errors were reached"), 0, 1);
	/* the scene the state belongs to: FNV-1a over every key's value */
	STATE_SCALAR(st, R, "scene_hash", GF_FT_U64, st->loading ? &st->scene_hash : &r->scene_hash, "",
		     "FNV-1a 64 over the scene's keys (gf_scene_keys order)");
	gf_blocks *blk[2] = { r->blk, r->wall };
	static const char *const what[2] = {
		("per stored block: duration, kinetic xx xy yy, collisional xx xy yy, dissipation, "
		 "collisions, theta sum, n_up, gamma_cal samples and sum, structure samples, psi6, crystalline, "
		 "shear-mode samples, cos and sin amplitude sums, energy sum; then the variables of "
		 "the observables added since format 3 that the scene lists (src/observe/)"),
		"per stored block: wall-clock seconds",
	};
	for (int k = 0; k < 2; k++) {
		gf_blocks *b = blk[k];
		/* format 3 had no g(sigma+) variables in the main blocks: read
		 * them without, computed from its g(r) blocks on conversion */
		if (k == 0 && obs_active(r, OBS_PAIR_DISTRIBUTION) && st->loading && st->format == 3 &&
		    !(b = stage_v3(st, blocks_module[0], b, r->nvar - 2)))
			continue;
		if (b)
			obs_state_blocks(st, blocks_module[k], b, what[k]);
	}
	for (int k = 0; k < OBS_NDEFS; k++)
		if (obs_table[k]->state)
			obs_table[k]->state(r->obs[k], st, obs_active(r, k));
	for (int k = 0; k < GF_SERIES_COUNT; k++)
		run_series_table(st, run_series_module[k], &r->series[k]);
}

/* FNV-1a over each scene key's value (strings up to their end; a GF_KEY_LATE key
 * only when off its default). */
uint64_t run_scene_hash(const gf_scene *s)
{
	uint64_t h = FNV_INIT;
	for (int k = 0; k < GF_SCENE_NKEYS; k++) {
		const gf_scene_key *key = &gf_scene_keys[k];
		const char *p = (const char *)s + key->offset;
		if ((key->flags & GF_KEY_LATE) && *(const double *)p == key->def)
			continue;
		h = fnv1a(h, key->name, strlen(key->name) + 1);
		if (key->type == GF_KEY_TARGET_MAP) {
			/* format 3's averages as then; a later one only when set */
			const double *t = (const double *)p;
			h = fnv1a(h, t, sizeof(double) * GF_AVG_FORMAT3);
			for (int a = GF_AVG_FORMAT3; a < GF_AVG_COUNT; a++)
				if (t[a] != 0) {
					h = fnv1a(h, gf_avg_name(a), strlen(gf_avg_name(a)) + 1);
					h = fnv1a(h, &t[a], sizeof(t[a]));
				}
			continue;
		}
		h = fnv1a(h, p, key->type == GF_KEY_STRING ? strnlen(p, key->size) : key->size);
	}
	return h;
}

int run_state_shell(const gf_scene *s, gf_run **ret, char *err, size_t errlen)
{
	/* the same set-up as gf_run_new, without building an initial state */
	gf_run *r;
	int rc = run_create(s, &r, err, errlen);
	if (rc < 0)
		return rc;
	rc = run_alloc(r, err, errlen);
	if (rc < 0) {
		gf_run_free(r);
		return rc;
	}
	*ret = r;
	return 0;
}

/* The staged format-3 store converted into b (NULL: none staged). */
static const gf_blocks *staged(const gf_state *st, const gf_blocks *b)
{
	for (int k = 0; k < st->nconv; k++)
		if (st->conv[k].to == b)
			return st->conv[k].from;
	return NULL;
}

/* Format 3's main blocks and its g(r) blocks (closed together, so the same
 * count and widths) into the main blocks with g(sigma+)'s two variables. */
static int main_from_v3(gf_run *r, const gf_blocks *m3, const gf_blocks *g3)
{
	gf_blocks *k = r->blk;
	const void *gr = r->obs[OBS_PAIR_DISTRIBUTION];
	int nb = r->scene.gr_bins, v0 = obs_gr_var0(gr);
	if (g3->n != m3->n || g3->width != m3->width || g3->pending_n != m3->pending_n || g3->total != m3->total)
		return -EINVAL;
	/* format 3's variables are the first nvar - 2 of format 4's only while
	 * g(sigma+)'s two are the last ones (no observable after it adds any) */
	if (v0 != k->nvar - 2 || m3->nvar != k->nvar - 2)
		return -EINVAL;
	for (int q = 0; q <= m3->n; q++) {   /* the stored rows, then the pending one */
		const double *a = q < m3->n ? m3->sum + (size_t)q * m3->nvar : m3->pending;
		const double *g = q < m3->n ? g3->sum + (size_t)q * g3->nvar : g3->pending;
		double *x = q < m3->n ? k->sum + (size_t)q * k->nvar : k->pending;
		memcpy(x, a, sizeof(double) * (size_t)m3->nvar);
		x[v0] = obs_gr_contact_sum(gr, g);
		x[v0 + 1] = g[nb];
	}
	k->n = m3->n;
	k->width = m3->width;
	k->pending_n = m3->pending_n;
	k->total = m3->total;
	return 0;
}

/* A format-3 state's staged blocks into the run's: its digest first (the
 * one its writer recorded), then the 512 histogram blocks into super-blocks
 * (hist_blocks_convert) and g(sigma+)'s variables into the main blocks. */
static int convert_v3(gf_run *r, gf_state *st, char *err, size_t errlen)
{
	for (int k = 0; k < st->nconv; k++)
		if (!blocks_consistent(st->conv[k].from)) {
			const gf_blocks *b = st->conv[k].from;
			snprintf(err, errlen, "state group /granflow/state/%s is inconsistent (n %d, width %llu, "
				 "pending_n %llu, total %llu)", st->conv[k].mod, b->n, (unsigned long long)b->width,
				 (unsigned long long)b->pending_n, (unsigned long long)b->total);
			return -EINVAL;
		}
	const gf_blocks *gr = obs_gr_blocks(r->obs[OBS_PAIR_DISTRIBUTION]), *ang = obs_angles_blocks(r->obs[OBS_ANGLES]);
	const gf_blocks *m3 = staged(st, r->blk), *g3 = gr ? staged(st, gr) : NULL, *a3 = ang ? staged(st, ang) : NULL;
	st->digest = run_digest(r, engine_state_digest(r->eng, st), m3 ? m3 : r->blk, g3 ? g3 : gr, a3 ? a3 : ang);
	if (m3 && (!g3 || main_from_v3(r, m3, g3) < 0)) {
		snprintf(err, errlen, "state groups /granflow/state/blocks/main and blocks/gr of state format 3 "
			 "do not hold the same blocks");
		return -EINVAL;
	}
	for (int k = 0; k < st->nconv; k++)
		if (st->conv[k].to != r->blk && hist_blocks_convert(st->conv[k].from, st->conv[k].to) < 0) {
			snprintf(err, errlen, "state group /granflow/state/%s cannot be converted from state "
				 "format 3", st->conv[k].mod);
			return -EINVAL;
		}
	return 0;
}

int run_state_finish(gf_run *r, gf_state *st, char *err, size_t errlen)
{
	if (st->scene_hash != r->scene_hash) {
		snprintf(err, errlen, "state field /granflow/state/run/scene_hash says the state was made "
			 "by another scene than the one given");
		return -EINVAL;
	}
	int rc = engine_state_finish(r->eng, st, err, errlen);
	if (rc < 0)
		return rc;
	r->sigma = gf_engine_sigma(r->eng);
	gf_blocks *blk[4] = { r->blk, r->wall, obs_gr_blocks(r->obs[OBS_PAIR_DISTRIBUTION]),
			      obs_angles_blocks(r->obs[OBS_ANGLES]) };
	for (int k = 0; k < 4; k++)
		if (blk[k] && !blocks_consistent(blk[k])) {
			snprintf(err, errlen, "state group /granflow/state/%s is inconsistent (n %d, width %llu, "
				 "pending_n %llu, total %llu)", blocks_module[k], blk[k]->n,
				 (unsigned long long)blk[k]->width, (unsigned long long)blk[k]->pending_n,
				 (unsigned long long)blk[k]->total);
			return -EINVAL;
		}
	for (int k = 0; k < GF_SERIES_COUNT; k++) {
		gf_series *s = &r->series[k];
		const gf_field *f[3] = { gf_state_find(st, run_series_module[k], "step"),
					 gf_state_find(st, run_series_module[k], "time"),
					 gf_state_find(st, run_series_module[k], "value") };
		int64_t held = (int64_t)f[0]->dims[0];
		if ((int64_t)f[1]->dims[0] != held || (int64_t)f[2]->dims[0] != held || held > s->count) {
			snprintf(err, errlen, "state group /granflow/state/%s holds %lld, %lld and %lld points "
				 "in step, time and value for a count of %lld", run_series_module[k],
				 (long long)f[0]->dims[0], (long long)f[1]->dims[0], (long long)f[2]->dims[0],
				 (long long)s->count);
			return -EINVAL;
		}
		if (series_reserve(s, held) < 0) {
			snprintf(err, errlen, "out of memory for %lld points of %s", (long long)held, run_series_module[k]);
			return -ENOMEM;
		}
		memcpy(s->step, f[0]->data, sizeof(*s->step) * (size_t)held);
		memcpy(s->time, f[1]->data, sizeof(*s->time) * (size_t)held);
		memcpy(s->value, f[2]->data, sizeof(*s->value) * (size_t)held);
		s->n = held;
		s->stored = s->count - held;
	}
	r->wall_started = 0;
	if (st->nconv)
		return convert_v3(r, st, err, errlen);
	/* the file's state (its counters, its list grid); then this build's grid, if it differs */
	st->digest = run_digest(r, engine_state_digest(r->eng, st), r->blk, obs_gr_blocks(r->obs[OBS_PAIR_DISTRIBUTION]),
				obs_angles_blocks(r->obs[OBS_ANGLES]));
	int rc2 = engine_lists_regrid(r->eng);
	if (rc2 < 0)
		snprintf(err, errlen, "rebuilding the neighbour lists of a format-%d state: %s", st->format,
			 rc2 == -ENOMEM ? "out of memory" : gf_engine_error(r->eng));
	return rc2;
}

/* Not computed from the state table, although the table holds everything
 * it covers: the recorded digests (tests, fixtures, docs) hash other bytes
 * in another order -- whole gf_disk records with their padding, the
 * calendar keys in storage order, the phase and three counters as int64,
 * a series by its count and running hash rather than its points -- so a
 * table-driven digest would change every one of them.  The table-driven
 * identity is the snapshot checksum (gf_state_checksum). */
uint64_t gf_run_digest(const gf_run *r)
{
	return run_digest(r, gf_engine_digest(r->eng), r->blk, obs_gr_blocks(r->obs[OBS_PAIR_DISTRIBUTION]),
			  obs_angles_blocks(r->obs[OBS_ANGLES]));
}

/* gf_run_digest from the engine's digest h, with the main, g(r) and
 * C(theta) blocks given: for a state just loaded, the digest its writer
 * recorded (the file's counters, engine_state_digest; a format-3 state's
 * blocks before their conversion). */
static uint64_t run_digest(const gf_run *r, uint64_t h, const gf_blocks *main, const gf_blocks *gr,
			   const gf_blocks *ang)
{
	int64_t v[4] = { r->phase, (int64_t)r->meas_start, (int64_t)r->next_block, (int64_t)r->next_sample };
	h = fnv1a(h, v, sizeof(v));
	h = obs_table[OBS_SHEAR_RATE]->digest(r->obs[OBS_SHEAR_RATE], h);   /* format 3's place */
	h = fnv1a(h, main->sum, sizeof(double) * (size_t)main->n * (size_t)main->nvar);
	h = fnv1a(h, main->pending, sizeof(double) * (size_t)main->nvar);
	uint64_t bt[3] = { (uint64_t)main->n, main->width, main->total };
	h = fnv1a(h, bt, sizeof(bt));
	/* series: their running hashes stand for every point ever pushed */
	for (int k = 0; k < GF_SERIES_COUNT; k++) {
		const gf_series *s = &r->series[k];
		h = fnv1a(h, &s->count, sizeof(s->count));   /* = points held, before stores existed */
		h = fnv1a(h, &s->hash, sizeof(s->hash));
	}
	const gf_blocks *hb[2] = { gr, ang };
	for (int k = 0; k < 2; k++)
		if (hb[k]) {
			h = fnv1a(h, hb[k]->sum, sizeof(double) * (size_t)hb[k]->n * (size_t)hb[k]->nvar);
			h = fnv1a(h, &hb[k]->total, sizeof(hb[k]->total));
		}
	const double *prof = obs_crystal_profiles(r->obs[OBS_CRYSTAL], NULL, NULL);
	if (prof)
		h = fnv1a(h, prof, sizeof(double) * 5 * (size_t)r->scene.profile_bins);
	h = fnv1a(h, &r->next_struct, sizeof(r->next_struct));
	/* the observables added since format 3 (absent from its digests) */
	for (int k = 0; k < OBS_NDEFS; k++)
		if (k != OBS_SHEAR_RATE && obs_active(r, k) && obs_table[k]->digest)
			h = obs_table[k]->digest(r->obs[k], h);
	return h;
}
