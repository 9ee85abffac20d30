/* test-engine.c - the calendar finds every collision: against an O(N^2) search;
 * determinism; bookkeeping invariants. */
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "../check.h"
#include "../bruteforce.h"
#include "granflow/granflow.h"
#include "engine_impl.h"   /* engine_set_simd */
#include "lees_edwards.h"

static gf_engine *make_mode(int64_t n, double nu, double e, double rate, uint64_t seed, int small,
			    int neighbour, double tc)
{
	gf_engine_config c = {
		.n = n, .area_fraction = nu, .restitution = e, .tc_time = tc, .shear_rate = rate,
		.temperature = 1.0, .melt = 5, .init = GF_INIT_RANDOM, .seed = seed,
		.acc_flags = GF_ACC_KINETIC | GF_ACC_VIRIAL | GF_ACC_ANGLES, .angle_bins = 18,
		.force_small = small, .neighbour = neighbour,
	};
	char err[512];
	gf_engine *g = NULL;
	int rc = gf_engine_new(&c, &g, err, sizeof(err));
	CHECKF(rc == 0, "gf_engine_new: %s", err);
	return g;
}

static gf_engine *make(int64_t n, double nu, double e, double rate, uint64_t seed, int small)
{
	return make_mode(n, nu, e, rate, seed, small, GF_NEIGHBOUR_AUTO, 0.0);
}

/* At each of `steps` collisions, the O(N^2) search over all pairs and
 * images from the synchronous state must name the collision the engine
 * then performs: same pair, same time within 1e-10. */
static void bruteforce_steps(gf_engine *g, int64_t n, double nu, double e, double rate, int steps, int small);

static void against_bruteforce(int64_t n, double nu, double e, double rate, int steps, int small)
{
	bruteforce_steps(make(n, nu, e, rate, 1234 + (uint64_t)n, small), n, nu, e, rate, steps, small);
}

/* A dilute scene (nu = 1e-3: 700 sigma-sized cells per disk) gets a grid
 * capped at CELLS_PER_DISK (128) cells per disk, cells ~2.6 sigma: against
 * brute force as it is, and with nine disks moved into one cell (a 3 x 3
 * square of spacing 1.05 sigma), more than CELL_CAP, so the cells' room
 * grows (cells_grow). */
static void capped_grid(double rate, double e, int steps)
{
	const int64_t n = 32;
	const double nu = 1e-3;
	gf_engine *g = make(n, nu, e, rate, 77, 0);
	CHECKF(g->capped && !g->small && (int64_t)g->ncol * g->nrow <= 128 * n,
	       "nu = 1e-3: grid %d x %d, capped %d", g->ncol, g->nrow, g->capped);
	bruteforce_steps(g, n, nu, e, rate, steps, 0);

	g = make(n, nu, e, rate, 78, 0);
	for (int32_t i = 0; i < g->n; i++)
		CHECK(g->p[i].t == g->now);   /* a synchronous start */
	/* the centre of cell (10, 10) in the sheared frame s = x - tau y */
	double tau = gf_engine_le_offset(g), y0 = -0.5 + 10.5 * g->hrow, s0 = -0.5 + 10.5 * g->wcol;
	for (int k = 0; k < 9; k++) {
		g->p[k].y = y0 + (k / 3 - 1) * 1.05 * g->sigma;
		g->p[k].x = s0 + (k % 3 - 1) * 1.05 * g->sigma + tau * g->p[k].y;
	}
	engine_rebuild(g);
	int same = 0;
	for (int k = 0; k < 9; k++)
		same += g->d[k].cell == g->d[0].cell;
	CHECKF(same > CELL_CAP && g->ccap > CELL_CAP && !g->failed, "%d of the cluster in one cell, cell room %d (%s)",
	       same, g->ccap, g->failed ? gf_engine_error(g) : "");
	CHECKF(gf_engine_min_distance(g) >= 1.0, "the cluster overlaps another disk");
	bruteforce_steps(g, n, nu, e, rate, steps, 0);
}

/* So dilute (nu = 1e-20) that a sigma-sized grid has more cells on a side
 * than an int32 holds: the capped grid all the same (the side was cast to
 * int32 before capping, which on x86 gave INT32_MIN and all-pairs mode). */
static void extreme_dilute(void)
{
	gf_engine_config c = {
		.n = 32, .area_fraction = 1e-20, .restitution = 1.0, .shear_rate = 0.0, .temperature = 1.0,
		.melt = 0, .init = GF_INIT_RANDOM, .seed = 5, .acc_flags = GF_ACC_KINETIC, .angle_bins = 18,
	};
	char err[512];
	gf_engine *g = NULL;
	int rc = gf_engine_new(&c, &g, err, sizeof(err));
	CHECKF(rc == 0, "gf_engine_new at nu = 1e-20: %s", err);
	if (rc < 0)
		return;
	CHECKF(g->capped && !g->small && g->ncol >= 4 && g->nrow >= 4 && (int64_t)g->ncol * g->nrow <= 128 * 32,
	       "nu = 1e-20: grid %d x %d, capped %d, small %d", g->ncol, g->nrow, g->capped, g->small);
	CHECK(gf_engine_min_distance(g) >= 1.0);
	gf_engine_free(g);
}

/* Neighbour-list mode against the brute force: elastic, and inelastic
 * with the TC model; without shear and under it (rate > 0). */
static void lists_against_bruteforce(int64_t n, double nu, double e, double tc, int neighbour, int steps)
{
	gf_engine *g = make_mode(n, nu, e, 0.0, 4321 + (uint64_t)n, 0, neighbour, tc);
	CHECKF(g->nlist && !g->small, "N=%lld nu=%g: neighbour lists not in force", (long long)n, nu);
	bruteforce_steps(g, n, nu, e, 0.0, steps, 0);   /* (frees g) */
}

/* The re-bases without shear in list mode against the brute force, one
 * every `per_disk` collisions per disk (gf_engine_config.rebase_every):
 * keeping the lists (and centres) through them, and, with resort set,
 * re-sorting the storage and building every list anew at each, as above
 * 4096 disks (e->resort_lists, engine_new.c). */
static void lists_rebase_bruteforce(int64_t n, double nu, int per_disk, int resort, int steps)
{
	gf_engine_config c = {
		.n = n, .area_fraction = nu, .restitution = 1.0, .temperature = 1.0, .melt = 5,
		.init = GF_INIT_RANDOM, .seed = 2468 + (uint64_t)n, .acc_flags = GF_ACC_KINETIC,
		.rebase_every = (uint64_t)per_disk * (uint64_t)n,
	};
	char err[512];
	gf_engine *g = NULL;
	CHECKF(gf_engine_new(&c, &g, err, sizeof(err)) == 0, "gf_engine_new: %s", err);
	CHECK(g->nlist && g->rebase_every == c.rebase_every && !g->resort_lists);   /* (N = 64: kept) */
	g->resort_lists = resort;
	printf("lists, a re-base every %d N collisions, %s: ", per_disk, resort ? "re-sorted" : "lists kept");
	bruteforce_steps(g, n, nu, 1.0, 0.0, steps, 0);   /* (frees g) */
}

/* Under shear: the lists across the Lees-Edwards edge hold the image
 * whose lab offset drifts with tau.  Counts the pairs of lists that meet
 * across the edge (their centres' y more than 1/2 apart) at the start, and
 * the shell exits of the run, so the case says what it covered. */
static void sheared_lists_against_bruteforce(int64_t n, double nu, double e, double tc, double rate,
					     int neighbour, int steps)
{
	gf_engine *g = make_mode(n, nu, e, rate, 8765 + (uint64_t)n, 0, neighbour, tc);
	CHECKF(g->nlist && !g->small, "N=%lld nu=%g rate=%g: neighbour lists not in force", (long long)n, nu, rate);
	int64_t pairs = 0, edge = 0;
	for (int32_t i = 0; i < g->n; i++) {
		int32_t v[NL_MAX + NL_SLOT], k = nlist_get(g, i, v);
		for (int32_t q = 0; q < k; q++) {
			int32_t j = v[q];
			pairs++;
			edge += fabs((double)g->nl_c[j].y - g->nl_c[i].y) > 0.5;
		}
	}
	printf("sheared lists N=%lld nu=%.3g rate=%g: %lld of %lld list entries across the y edge\n",
	       (long long)n, nu, rate, (long long)edge, (long long)pairs);
	CHECK(edge > 0);
	bruteforce_steps(g, n, nu, e, rate, steps, 0);   /* (frees g) */
}

static void bruteforce_steps(gf_engine *g, int64_t n, double nu, double e, double rate, int steps, int small)
{
	int mism = 0;
	for (int k = 0; k < steps; k++) {
		int64_t bi, bj, ei, ej;
		double tb, te;
		bruteforce_step(g, &bi, &bj, &tb, &ei, &ej, &te);
		double tol = 1e-10 * (1.0 + fabs(tb));
		CHECKF(fabs(te - tb) <= tol,
		       "N=%lld nu=%g rate=%g small=%d step %d: engine collided %lld-%lld at %.15g, "
		       "brute force says %lld-%lld at %.15g", (long long)n, nu, rate, small, k,
		       (long long)ei, (long long)ej, te, (long long)bi, (long long)bj, tb);
		if (ei != bi || ej != bj) {
			/* only an exact tie may pick another pair */
			CHECKF(fabs(te - tb) <= 1e-13 * (1.0 + fabs(tb)), "pair differs at step %d", k);
			mism++;
		}
	}
	CHECKF(mism < steps / 1000 + 2, "%d tie mismatches", mism);
	printf("bruteforce N=%lld nu=%.3g e=%.2f rate=%g %s: %d collisions match (t=%.4g, %d ties, "
	       "%llu made elastic by TC)\n", (long long)n, nu, e, rate, gf_engine_small_mode(g) ? "all-pairs"
	       : g->nlist ? "neighbour lists" : g->capped ? "capped cells" : "cells",
	       steps, gf_engine_time(g), mism, (unsigned long long)gf_engine_tc_count(g));
	gf_engine_free(g);
}

static void determinism(void)
{
	gf_engine *a = make(300, 0.6, 0.8, 1.0, 99, 0), *b = make(300, 0.6, 0.8, 1.0, 99, 0);
	CHECK(gf_engine_digest(a) == gf_engine_digest(b));
	for (int k = 0; k < 20; k++) {
		CHECK(gf_engine_advance(a, 5000, INFINITY) == 0);
		CHECK(gf_engine_advance(b, 5000, INFINITY) == 0);
		CHECK(gf_engine_digest(a) == gf_engine_digest(b));
	}
	/* one big advance equals many small ones */
	gf_engine *c = make(300, 0.6, 0.8, 1.0, 99, 0);
	CHECK(gf_engine_advance(c, 100000, INFINITY) == 0);
	CHECK(gf_engine_digest(a) == gf_engine_digest(c));
	gf_accum x, y;
	gf_engine_take_accum(a, &x);
	gf_engine_take_accum(b, &y);
	CHECK(memcmp(&x, &y, sizeof(x)) == 0);
	/* another seed gives another run */
	gf_engine *d = make(300, 0.6, 0.8, 1.0, 100, 0);
	CHECK(gf_engine_advance(d, 100000, INFINITY) == 0);
	CHECK(gf_engine_digest(a) != gf_engine_digest(d));
	gf_engine_free(a); gf_engine_free(b); gf_engine_free(c); gf_engine_free(d);
	printf("determinism: ok\n");
}

/* The AVX2, the AVX-512 build of it (list mode, if the CPU has it) and the
 * scalar candidate scans give bitwise the same run: copies of one state,
 * advanced with one scan each, stay equal. */
static void scans_agree(int64_t n, double nu, double e, double rate, int neighbour)
{
	gf_engine *a = make_mode(n, nu, e, rate, 7, 0, neighbour, 0.0);
	gf_engine *b = make_mode(n, nu, e, rate, 7, 0, neighbour, 0.0);
	gf_engine *c = make_mode(n, nu, e, rate, 7, 0, neighbour, 0.0);
	if (engine_set_simd(a, SIMD_AVX2) != SIMD_AVX2) {
		printf("scans: this CPU has no AVX2, only the scalar scan runs\n");
		gf_engine_free(a); gf_engine_free(b); gf_engine_free(c);
		return;
	}
	engine_set_simd(b, SIMD_SCALAR);
	int wide = engine_set_simd(c, SIMD_AVX512) == SIMD_AVX512;
	for (int k = 0; k < 10; k++) {
		CHECK(gf_engine_advance(a, 20000, INFINITY) == 0);
		CHECK(gf_engine_advance(b, 20000, INFINITY) == 0);
		CHECKF(gf_engine_digest(a) == gf_engine_digest(b), "N=%lld nu=%g rate=%g: AVX2 and scalar "
		       "scans differ after %d x 20000 collisions", (long long)n, nu, rate, k + 1);
		if (wide) {
			CHECK(gf_engine_advance(c, 20000, INFINITY) == 0);
			CHECKF(gf_engine_digest(c) == gf_engine_digest(b), "N=%lld nu=%g rate=%g: AVX-512 and "
			       "scalar scans differ after %d x 20000 collisions", (long long)n, nu, rate, k + 1);
		}
	}
	printf("scans N=%lld nu=%.2f e=%.2f rate=%g %s: AVX2%s and scalar agree over 2e5 collisions\n",
	       (long long)n, nu, e, rate, a->nlist ? "lists" : "cells",
	       wide && a->nlist ? ", AVX-512" : wide ? ", AVX-512 (the AVX2 copies in cell mode)" : "");
	gf_engine_free(a); gf_engine_free(b); gf_engine_free(c);
}

/* The large-N event loop (the prefetch pipeline over the next events and
 * the calendar's near run kept PREFETCH_AHEAD long, engine.c and
 * engine_new.c) gives bitwise the same run as the plain one: two copies of
 * one state, one with it and one without, stay equal. */
static void prefetch_agrees(int64_t n, double nu, double e, double rate, int neighbour, int rounds)
{
	gf_engine *a = make_mode(n, nu, e, rate, 9, 0, neighbour, 0.0);
	gf_engine *b = make_mode(n, nu, e, rate, 9, 0, neighbour, 0.0);
	a->prefetch = 1;
	calendar_set_ahead(&a->cal, 6);
	b->prefetch = 0;
	calendar_set_ahead(&b->cal, 1);
	CHECK(gf_engine_digest(a) == gf_engine_digest(b));
	for (int k = 0; k < rounds; k++) {
		CHECK(gf_engine_advance(a, 20000, INFINITY) == 0);
		CHECK(gf_engine_advance(b, 20000, INFINITY) == 0);
		CHECKF(gf_engine_digest(a) == gf_engine_digest(b), "N=%lld nu=%g rate=%g: the prefetching "
		       "loop differs after %d x 20000 collisions", (long long)n, nu, rate, k + 1);
		CHECK(calendar_check(&a->cal) == 0);
	}
	printf("prefetch N=%lld nu=%.2f e=%.2f rate=%g %s: the same run over %d x 20000 collisions\n",
	       (long long)n, nu, e, rate, a->nlist ? "lists" : "cells", rounds);
	gf_engine_free(a); gf_engine_free(b);
}

/* An overlapping approaching pair is an error, from either scan and in
 * every mode (the AVX2 scan tests for it per group, off its usual path):
 * disk 1 moved to 0.9 sigma beside disk 0, moving towards it. */
static void overlap_reported(double nu, double rate, int neighbour, int simd)
{
	gf_engine *g = make_mode(256, nu, 1.0, rate, 11, 0, neighbour, 0.0);
	engine_set_simd(g, simd);
	engine_sync(g, g->now, 0.0);
	gf_pos *a = &g->p[0], *b = &g->p[1];
	b->x = a->x + 0.9 * g->sigma;
	b->y = a->y;
	b->vx = a->vx - 1.0;
	b->vy = a->vy;
	engine_rebuild(g);
	CHECKF(gf_engine_advance(g, 10, INFINITY) == -GF_EOVERLAP && strstr(g->err, "overlap"),
	       "nu=%g rate=%g %s, %s scan: an overlap not reported (%s)", nu, rate,
	       g->nlist ? "lists" : "cells", simd == SIMD_AVX512 ? "AVX-512" : simd ? "AVX2" : "scalar", g->err);
	gf_engine_free(g);
}

/* An overlap that a collision brings about, found by the prediction of
 * the collision's two disks together (list mode: predict_pair, whose scan
 * falls back to one disk after the other then): disk a meets disk k head on
 * at once, and disk b, 0.9 sigma on k's other side and receding from it,
 * approaches k after that collision.  Every scan reports the same
 * sentence (the pair scan's as the single scans'). */
static void overlap_after_collision(double rate, int simd, char *msg, size_t len)
{
	gf_engine *g = make_mode(64, 0.3, 1.0, rate, 13, 0, GF_NEIGHBOUR_LISTS, 0.0);
	CHECK(g->nlist);
	engine_set_simd(g, simd);
	engine_sync(g, g->now, 0.0);
	double s = g->sigma;
	int32_t k = 0, a = 1, b = 2;
	for (;; k++) {   /* a disk k with room for a and b beside it */
		CHECK(k < g->n);
		a = (k + 1) % g->n;
		b = (k + 2) % g->n;
		int room = 1;
		for (int32_t m = 0; m < g->n && room; m++) {
			if (m == k || m == a || m == b)
				continue;
			for (int side = 0; side < 2 && room; side++) {   /* where a and b go */
				double dx = le_min_image1(g->p[m].x - (g->p[k].x + (side ? -0.9 : 1.0) * s));
				double dy = le_min_image1(g->p[m].y - g->p[k].y);
				room = dx * dx + dy * dy > 1.21 * s * s;
			}
		}
		if (room)
			break;
	}
	gf_pos *pk = &g->p[k], *pa = &g->p[a], *pb = &g->p[b];
	pk->vx = pk->vy = 0.0;
	*pa = (gf_pos){ le_wrap1(pk->x + s * (1.0 + 1e-6)), pk->y, -1.0, 0.0, pk->t };
	*pb = (gf_pos){ le_wrap1(pk->x - 0.9 * s), pk->y, -0.1, 0.0, pk->t };
	int64_t ik = g->d[k].id, ia = g->d[a].id, ib = g->d[b].id;   /* (the rebuild re-sorts the storage) */
	engine_rebuild(g);
	CHECKF(g->failed == 0, "rate=%g: the receding overlap reported before the collision (%s)", rate, g->err);
	int rc = gf_engine_advance(g, 10, INFINITY);
	int64_t li = -1, lj = -1;
	gf_engine_last_collision(g, &li, &lj);
	char kb[64], bk[64];
	snprintf(kb, sizeof(kb), "disks %lld and %lld overlap", (long long)ik, (long long)ib);
	snprintf(bk, sizeof(bk), "disks %lld and %lld overlap", (long long)ib, (long long)ik);
	CHECKF(rc == -GF_EOVERLAP && (strstr(g->err, kb) || strstr(g->err, bk)) && g->ncollisions == 1 &&
	       ((li == ik && lj == ia) || (li == ia && lj == ik)),
	       "rate=%g scan %d: the overlap after the collision not reported (%llu collisions: %s)", rate,
	       simd, (unsigned long long)g->ncollisions, g->err);
	snprintf(msg, len, "%s", g->err);
	gf_engine_free(g);
}

static void overlaps_after_collision(void)
{
	for (int r = 0; r <= 1; r++) {
		char ref[512], msg[512];
		overlap_after_collision(r, SIMD_SCALAR, ref, sizeof(ref));
		for (int simd = SIMD_AVX2; simd <= SIMD_AVX512; simd++) {
			overlap_after_collision(r, simd, msg, sizeof(msg));
			CHECKF(!strcmp(ref, msg), "rate=%d: the scans report different overlaps:\n  %s\n  %s", r, ref, msg);
		}
	}
	printf("overlaps after a collision: the same report from every scan, with and without shear\n");
}

/* Momentum (peculiar) stays zero; the O(1) kinetic sums equal a direct sum. */
static void invariants(double rate)
{
	gf_engine *g = make(500, 0.45, 0.7, rate, 5, 0);
	double sig = gf_engine_sigma(g);
	for (int k = 0; k < 10; k++) {
		CHECK(gf_engine_advance(g, 20000, INFINITY) == 0);
		double p[2], s[3];
		gf_engine_momentum(g, p);
		CHECKF(fabs(p[0]) < 1e-10 * sig * 500 && fabs(p[1]) < 1e-10 * sig * 500, "p = %g %g", p[0], p[1]);
		gf_engine_kinetic(g, s);
		double K = gf_engine_kinetic_energy(g);
		CHECKF(fabs(0.5 * (s[0] + s[2]) - K) < 1e-9 * K, "sums %.17g direct %.17g", 0.5 * (s[0] + s[2]), K);
	}
	gf_engine_free(g);
}

/* The time limit stops before an event beyond it; time advances monotonically. */
static void time_limit(void)
{
	gf_engine *g = make(200, 0.3, 0.9, 1.0, 3, 0);
	CHECK(gf_engine_advance(g, UINT64_MAX, 2.75) == 0);
	double t = gf_engine_time(g);
	CHECKF(t <= 2.75 && t > 2.6, "t = %g", t);
	CHECKF(gf_engine_collisions(g) > 200, "%llu collisions", (unsigned long long)gf_engine_collisions(g));
	gf_engine_free(g);
}

/* The auto rule: lists from nu = 0.7 (NL_AUTO_NU, NL_AUTO_NU_SHEAR under
 * shear), cells otherwise (and in a box too small for them); a mode out of
 * range is refused. */
static void mode_choice(void)
{
	struct { double nu, rate; int mode; int64_t n; int lists; } c[] = {
		{ 0.8, 0.0, GF_NEIGHBOUR_AUTO, 1024, 1 }, { 0.7, 0.0, GF_NEIGHBOUR_AUTO, 1024, 1 },
		{ 0.69, 0.0, GF_NEIGHBOUR_AUTO, 1024, 0 }, { 0.5, 0.0, GF_NEIGHBOUR_AUTO, 1024, 0 },
		{ 0.8, 1.0, GF_NEIGHBOUR_AUTO, 1024, NL_AUTO_NU_SHEAR <= 0.8 },
		{ 0.5, 1.0, GF_NEIGHBOUR_AUTO, 1024, NL_AUTO_NU_SHEAR <= 0.5 },
		{ 0.5, 1.0, GF_NEIGHBOUR_LISTS, 1024, 1 }, { 0.8, 1.0, GF_NEIGHBOUR_CELLS, 1024, 0 },
		{ 0.8, 1.0, GF_NEIGHBOUR_AUTO, 16, 0 }, { 0.8, 0.0, GF_NEIGHBOUR_CELLS, 1024, 0 },
		{ 0.5, 0.0, GF_NEIGHBOUR_LISTS, 1024, 1 }, { 0.8, 0.0, GF_NEIGHBOUR_AUTO, 16, 0 },
	};
	for (size_t k = 0; k < sizeof(c) / sizeof(c[0]); k++) {
		gf_engine *g = make_mode(c[k].n, c[k].nu, 1.0, c[k].rate, 3, 0, c[k].mode, 0.0);
		CHECKF(g && g->nlist == c[k].lists, "case %zu: nu=%g rate=%g mode %d: lists %d", k, c[k].nu,
		       c[k].rate, c[k].mode, g ? g->nlist : -1);
		gf_engine_free(g);
	}
	gf_engine_config bad = { .n = 1024, .area_fraction = 0.8, .restitution = 1.0, .shear_rate = 1.0,
				 .temperature = 1.0, .init = GF_INIT_RANDOM, .seed = 1, .neighbour = GF_NEIGHBOUR_LISTS + 1 };
	char err[512];
	gf_engine *g = NULL;
	CHECK(gf_engine_new(&bad, &g, err, sizeof(err)) == -EINVAL && !g);
	/* the re-base interval: 0 the default, at most GF_REBASE_MAX_PER_DISK N */
	bad.neighbour = GF_NEIGHBOUR_AUTO;
	bad.shear_rate = 0.0;
	bad.rebase_every = GF_REBASE_MAX_PER_DISK * 1024 + 1;
	CHECK(gf_engine_new(&bad, &g, err, sizeof(err)) == -EINVAL && !g);
	CHECKF(strstr(err, "rebase_every") != NULL, "%s", err);
	for (uint64_t every = 0; every <= GF_REBASE_MAX_PER_DISK * 1024; every += GF_REBASE_MAX_PER_DISK * 1024) {
		bad.rebase_every = every;
		CHECKF(gf_engine_new(&bad, &g, err, sizeof(err)) == 0, "%s", err);
		CHECK(g->rebase_every == (every ? every : GF_REBASE_PER_DISK * 1024));
		g = gf_engine_free(g);
	}
	printf("mode choice: ok\n");
}

/* ---------------------------------------------- list storage (engine_nlist.c) */

/* Chunks a compact list of nc entries takes beyond its slot. */
static int32_t chunks_of(int32_t nc)
{
	return nc <= NL_SLOT ? 0 : 1 + chunks_of(nc - (NL_SLOT - 2));
}

/* The criterion as engine_nlist.c defines the lists (nl_near, nl_near_sheared). */
static int criterion(const gf_engine *g, int32_t i, int32_t j)
{
	double ds = (double)g->nl_c[j].x - g->nl_c[i].x, dy = (double)g->nl_c[j].y - g->nl_c[i].y;
	ds -= floor(ds + 0.5);
	dy -= floor(dy + 0.5);
	double t = g->gamma > 0 && dy != 0.0 ? -ds / dy : 0.0;
	t = t < -0.5 ? -0.5 : t > 0.5 ? 0.5 : t;
	double dx = ds + t * dy;
	return dx * dx + dy * dy < g->nl_rc2;
}

/* The pool's chunks are the `used` the lists hold plus the free list. */
static void pool_check(const gf_engine *g, int64_t used)
{
	int64_t free_n = 0;
	for (int32_t c = g->nlp_free; c >= 0; free_n++) {
		CHECK(c < g->nlp_top && free_n <= g->nlp_top);
		memcpy(&c, &g->nlp[(size_t)c * NL_SLOT + NL_SLOT - 2], sizeof(c));
	}
	CHECKF(used + free_n == g->nlp_top, "pool: %lld chunks in lists + %lld free != %d",
	       (long long)used, (long long)free_n, g->nlp_top);
}

/* Every list is exactly the criterion's set (no duplicates, not itself),
 * and the pool's chunks are those the lists use plus the free list.
 * Returns the longest list. */
static int32_t check_lists(const gf_engine *g)
{
	uint8_t *in = calloc((size_t)g->n, 1);
	int32_t v[NL_MAX + NL_SLOT], most = 0;
	int64_t used = 0;
	for (int32_t i = 0; i < g->n; i++) {
		int32_t k = nlist_get(g, i, v);
		most = k > most ? k : most;
		used += chunks_of(k);
		for (int32_t q = 0; q < k; q++) {
			CHECKF(v[q] >= 0 && v[q] < g->n && v[q] != i && !in[v[q]], "list %d: entry %d is %d", i, q, v[q]);
			in[v[q]] = 1;
		}
		for (int32_t j = 0; j < g->n; j++) {
			CHECKF(in[j] == (j != i && criterion(g, i, j)), "list %d: %d %s", i, j, in[j] ? "listed, not near" : "near, not listed");
			in[j] = 0;
		}
	}
	if (!g->nlw)
		pool_check(g, used);
	free(in);
	return most;
}

/* Lists against a model under random additions and removals, past
 * NL_SLOT entries into chains of chunks (lists of up to ~100 here; the
 * engine's own are 3-10): eight disks' lists in turn, so that the pool
 * (64 chunks at first) grows while a list's last node is a chunk; the
 * order-free content and the pool's count. */
static void list_model(void)
{
	gf_engine *g = make_mode(256, 0.8, 1.0, 0.0, 11, 0, GF_NEIGHBOUR_LISTS, 0.0);
	g->nl_compact_min = 1;   /* compact lists at any N */
	engine_resync(g);
	CHECK(!g->nlw);
	uint8_t *model = calloc((size_t)g->n, 1);
	int32_t v[NL_MAX + NL_SLOT], longest = 0, cap0 = g->nlp_cap;
	uint64_t x = 88172645463325252ull;
	for (int32_t i = 17; i < 17 + 8 * 29; i += 29) {
		int32_t k0 = g->nln[i];
		memset(model, 0, (size_t)g->n);
		CHECK(nlist_get(g, i, v) == k0);
		for (int32_t q = 0; q < k0; q++)
			model[v[q]] = 1;
		for (int step = 0; step < 4000; step++) {
			x ^= x << 13; x ^= x >> 7; x ^= x << 17;
			int32_t j = (int32_t)(x % (uint64_t)g->n), nm = 0;
			for (int32_t q = 0; q < g->n; q++)
				nm += model[q];
			/* up to 100 entries first, then about 77 (adds 30 %, removes 70 %) */
			int grow = (int)((x >> 40) % 100) < (step < 2000 ? (nm < 100 ? 70 : 0) : 30);
			if (j == i)
				continue;
			if (grow && !model[j]) {
				nlist_add(g, i, j);
				model[j] = 1;
			} else if (!grow && model[j]) {
				nlist_remove(g, i, j);
				model[j] = 0;
			}
			int32_t k = nlist_get(g, i, v), seen = 0;
			for (int32_t q = 0; q < k; q++) {
				CHECKF(model[v[q]], "disk %d step %d: %d listed, not in the model", i, step, v[q]);
				seen++;
			}
			nm = 0;
			for (int32_t q = 0; q < g->n; q++)
				nm += model[q];
			CHECKF(seen == nm && k == g->nln[i], "disk %d step %d: %d listed, %d in the model", i, step, seen, nm);
			longest = k > longest ? k : longest;
		}
	}
	/* the pool: what the lists hold plus the free list (the other lists as built) */
	int64_t used = 0;
	for (int32_t q = 0; q < g->n; q++)
		used += chunks_of(g->nln[q]);
	pool_check(g, used);
	CHECK(longest >= 90 && g->nlp_cap > cap0);
	printf("list model: 8 x 4000 additions and removals, lists of up to %d, the pool grown from %d "
	       "to %d chunks, consistent\n", longest, cap0, g->nlp_cap);
	free(model);
	gf_engine_free(g);
}

/* The compact lists against the wide ones: three copies of a state, one
 * with compact lists, one with the wide (int32) ones that N < NL_COMPACT_MIN
 * runs, one compact but with entries allowed only within +-nl_span = 2 of
 * their disk (so every list turns wide at its full build), then allowed all
 * again (compact from the next full build); they run the same events, and
 * every list equals the criterion's set throughout. */
static void lists_storage(int64_t n, double nu, double e, double rate, int neighbour)
{
	gf_engine *a = make_mode(n, nu, e, rate, 21, 0, neighbour, 0.0);
	gf_engine *b = make_mode(n, nu, e, rate, 21, 0, neighbour, 0.0);
	gf_engine *c = make_mode(n, nu, e, rate, 21, 0, neighbour, 0.0);
	CHECK(a->nlist && b->nlist && c->nlist && n < NL_COMPACT_MIN && b->nlw);
	a->nl_compact_min = c->nl_compact_min = 1;
	c->nl_span = 2;
	engine_resync(a);
	engine_resync(b);
	engine_resync(c);
	CHECK(!a->nlw && b->nlw && c->nlw);
	int32_t most = 0, wide = 0;
	for (int k = 0; k < 12; k++) {
		CHECK(gf_engine_advance(a, 3 * (uint64_t)n, INFINITY) == 0);
		CHECK(gf_engine_advance(b, 3 * (uint64_t)n, INFINITY) == 0);
		CHECK(gf_engine_advance(c, 3 * (uint64_t)n, INFINITY) == 0);
		CHECKF(gf_engine_digest(a) == gf_engine_digest(b) && gf_engine_digest(a) == gf_engine_digest(c),
		       "N=%lld nu=%g rate=%g: compact and wide lists differ after %d x 3N collisions",
		       (long long)n, nu, rate, k + 1);
		wide += c->nlw != NULL;
		if (k == 5) {   /* every entry fits again: compact from the next full build */
			c->nl_span = INT16_MAX;
			engine_resync(a);
			engine_resync(b);
			engine_resync(c);
			CHECK(!c->nlw);
		}
		int32_t m = check_lists(a);
		check_lists(b);
		check_lists(c);
		most = m > most ? m : most;
	}
	printf("lists N=%lld nu=%.2f rate=%g: compact = wide over 36N collisions (the narrow one wide "
	       "at %d of 12 checks, then compact), lists of up to %d, each the criterion's set\n",
	       (long long)n, nu, rate, wide, most);
	gf_engine_free(a); gf_engine_free(b); gf_engine_free(c);
}

/* The brute force with compact lists (the brute-force cases of the
 * engine tests are small N, which runs wide lists). */
static void compact_against_bruteforce(int64_t n, double nu, double e, double rate, int steps)
{
	gf_engine *g = make_mode(n, nu, e, rate, 31 + (uint64_t)n, 0, GF_NEIGHBOUR_AUTO, rate > 0 ? 1e-4 : 0.0);
	g->nl_compact_min = 1;
	engine_resync(g);
	CHECK(g->nlist && !g->nlw);
	bruteforce_steps(g, n, nu, e, rate, steps, 0);   /* (frees g) */
}

static void list_storage_tests(void)
{
	list_model();
	lists_storage(1024, 0.8, 1.0, 0.0, GF_NEIGHBOUR_AUTO);
	lists_storage(1024, 0.5, 1.0, 0.0, GF_NEIGHBOUR_LISTS);   /* exits often */
	lists_storage(1024, 0.8, 0.7, 1.0, GF_NEIGHBOUR_AUTO);    /* under shear: longer lists */
	lists_storage(1024, 0.72, 0.9, 5.0, GF_NEIGHBOUR_AUTO);
	compact_against_bruteforce(256, 0.8, 1.0, 0.0, 20000);
	compact_against_bruteforce(256, 0.8, 0.7, 1.0, 20000);
}

/* Neighbour lists under shear against the brute force (its own test in
 * tests/core/meson.build, `test-engine sheared-lists`: the brute force
 * under shear is the costly one): inelastic with TC at nu = 0.8 and 0.72;
 * N = 64 (a 5 x 5 grid of list cells, two rows at the Lees-Edwards edge) and
 * N = 256; forced at 0.5 (exits often); a fast shear (rate 5: the image
 * across the edge drifts by sigma in a few collisions).  First the AVX2
 * and scalar scans in the mode. */
static void sheared_lists(void)
{
	scans_agree(2000, 0.8, 0.7, 1.0, GF_NEIGHBOUR_AUTO);    /* lists under shear */
	scans_agree(2000, 0.5, 0.7, 1.0, GF_NEIGHBOUR_LISTS);
	sheared_lists_against_bruteforce(64, 0.8, 0.7, 1e-4, 1.0, GF_NEIGHBOUR_AUTO, 100000);
	sheared_lists_against_bruteforce(64, 0.72, 0.9, 1e-4, 1.0, GF_NEIGHBOUR_AUTO, 100000);
	sheared_lists_against_bruteforce(64, 0.5, 0.8, 1e-4, 1.0, GF_NEIGHBOUR_LISTS, 100000);
	sheared_lists_against_bruteforce(64, 0.75, 0.7, 1e-4, 5.0, GF_NEIGHBOUR_AUTO, 100000);
	sheared_lists_against_bruteforce(256, 0.8, 0.7, 1e-4, 1.0, GF_NEIGHBOUR_AUTO, 100000);
}

int main(int argc, char **argv)
{
	if (argc == 2 && !strcmp(argv[1], "lists-storage")) {
		list_storage_tests();
		return 0;
	}
	if (argc == 2 && !strcmp(argv[1], "overlaps")) {   /* (those alone, a few seconds) */
		overlaps_after_collision();
		return 0;
	}
	if (argc == 2 && !strcmp(argv[1], "prefetch")) {
		/* 2000 disks: a re-base at the end; sheared: an epoch end every
		 * 2000 / rate collisions or so */
		prefetch_agrees(2000, 0.5, 1.0, 0.0, GF_NEIGHBOUR_AUTO, 10);    /* cells */
		prefetch_agrees(2000, 0.5, 0.7, 1.0, GF_NEIGHBOUR_AUTO, 10);    /* cells under shear */
		prefetch_agrees(2000, 0.8, 1.0, 0.0, GF_NEIGHBOUR_AUTO, 10);    /* lists (wide) */
		prefetch_agrees(2000, 0.8, 0.7, 1.0, GF_NEIGHBOUR_AUTO, 10);    /* lists under shear */
		prefetch_agrees(150000, 0.5, 1.0, 0.0, GF_NEIGHBOUR_AUTO, 5);   /* where it is on */
		prefetch_agrees(150000, 0.8, 1.0, 0.0, GF_NEIGHBOUR_AUTO, 5);   /* compact lists */
		return 0;
	}
	if (argc == 2 && !strcmp(argv[1], "sheared-lists")) {
		sheared_lists();   /* (a failed check exits) */
		return 0;
	}
	/* cell mode (N = 64: 8 x 10 cells) and all-pairs mode (N = 16, and 64 forced) */
	against_bruteforce(64, 0.5, 0.8, 1.0, 100000, 0);
	against_bruteforce(64, 0.5, 1.0, 0.0, 100000, 0);
	against_bruteforce(64, 0.3, 0.7, 1.0, 30000, 1);
	against_bruteforce(16, 0.5, 0.9, 1.0, 100000, 0);
	against_bruteforce(16, 0.4, 1.0, 0.0, 100000, 0);
	against_bruteforce(3, 0.5, 0.9, 1.0, 20000, 0);
	against_bruteforce(2, 0.3, 0.8, 1.0, 5000, 0);
	capped_grid(1.0, 0.8, 500);   /* (brute force under shear is the costly one) */
	capped_grid(0.0, 1.0, 1000);  /* elastic: a gas at rest would cool for ever */
	extreme_dilute();
	determinism();
	scans_agree(2000, 0.5, 0.7, 1.0, GF_NEIGHBOUR_AUTO);
	scans_agree(2000, 0.8, 1.0, 0.0, GF_NEIGHBOUR_CELLS);
	scans_agree(2000, 0.8, 1.0, 0.0, GF_NEIGHBOUR_AUTO);    /* lists */
	scans_agree(2000, 0.5, 1.0, 0.0, GF_NEIGHBOUR_LISTS);
	scans_agree(500, 0.3, 0.9, 1.0, GF_NEIGHBOUR_AUTO);
	for (int simd = SIMD_SCALAR; simd <= SIMD_AVX512; simd++) {   /* (AVX-512: AVX2 without it) */
		overlap_reported(0.5, 0.0, GF_NEIGHBOUR_AUTO, simd);   /* cells */
		overlap_reported(0.5, 1.0, GF_NEIGHBOUR_AUTO, simd);   /* cells under shear */
		overlap_reported(0.8, 0.0, GF_NEIGHBOUR_AUTO, simd);   /* lists */
		overlap_reported(0.8, 1.0, GF_NEIGHBOUR_AUTO, simd);   /* lists under shear */
	}
	printf("overlaps: reported by both scans in every mode\n");
	overlaps_after_collision();
	mode_choice();
	/* neighbour lists: elastic at the auto rule's densities and forced at
	 * 0.5 (an exit every few predictions), inelastic with TC */
	lists_against_bruteforce(64, 0.8, 1.0, 0.0, GF_NEIGHBOUR_AUTO, 100000);
	lists_against_bruteforce(64, 0.72, 1.0, 0.0, GF_NEIGHBOUR_AUTO, 100000);
	lists_against_bruteforce(64, 0.5, 1.0, 0.0, GF_NEIGHBOUR_LISTS, 100000);
	lists_against_bruteforce(64, 0.75, 0.98, 0.05, GF_NEIGHBOUR_AUTO, 100000);   /* cools: to t ~ 1e8 */
	lists_against_bruteforce(256, 0.8, 1.0, 0.0, GF_NEIGHBOUR_AUTO, 20000);
	lists_rebase_bruteforce(64, 0.8, 1, 0, 100000);   /* 1562 re-bases */
	lists_rebase_bruteforce(64, 0.8, 3, 1, 100000);
	invariants(1.0);
	invariants(0.0);
	time_limit();
	return 0;
}
