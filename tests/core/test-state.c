/* test-state.c - exact state: save, load, continue bit for bit; the saved
 * calendar against one rebuilt from the saved state; damaged buffers. */
#include <math.h>
#include <string.h>
#include "../check.h"
#include "granflow/granflow.h"
#include "engine_impl.h"

static gf_run *start(gf_scene *s, uint64_t collisions)
{
	char err[512];
	gf_run *r;
	CHECKF(gf_run_new(s, &r, err, sizeof(err)) == 0, "%s", err);
	CHECK(gf_run_step(r, collisions, 0.0) == 0);
	return r;
}

static void finish(gf_run *r)
{
	while (gf_run_phase(r) <= GF_PHASE_MEASURING)
		CHECK(gf_run_step(r, 7777, 1.0) == 0);
}

static void continuation(double rate, double e, double nu)
{
	gf_scene s;
	gf_scene_defaults(&s);
	s.count = 300; s.shear_rate = rate; s.restitution = e; s.area_fraction = nu;
	s.equilibrate = 20; s.measure = 200; s.series_every = 37;
	s.observables = GF_OBS_TEMPERATURE | GF_OBS_SHEAR_RATE | GF_OBS_STRESS | GF_OBS_PAIR_DISTRIBUTION |
			GF_OBS_COLLISION_ANGLES | GF_OBS_CRYSTAL;
	s.gr_rmax = 3.0;
	gf_run *a = start(&s, 3000), *ref = start(&s, 3000);
	/* save in the equilibration phase and again while measuring */
	for (int stage = 0; stage < 2; stage++) {
		void *buf; size_t len;
		CHECK(gf_run_save_state(a, &buf, &len) == 0);
		gf_run *b;
		char err[512];
		CHECKF(gf_run_load_state(&s, buf, len, &b, err, sizeof(err)) == 0, "%s", err);
		CHECK(gf_run_digest(a) == gf_run_digest(b));
		CHECK(gf_run_phase(a) == gf_run_phase(b));
		free(buf);
		gf_run_free(a);
		a = b;
		CHECK(gf_run_step(a, 40000, 2.0) == 0);
		CHECK(gf_run_step(ref, 40000, 2.0) == 0);
		CHECK(gf_run_digest(a) == gf_run_digest(ref));
	}
	finish(a);
	finish(ref);
	CHECK(gf_run_digest(a) == gf_run_digest(ref));
	gf_report ra, rb;
	gf_run_report(a, &ra);
	gf_run_report(ref, &rb);
	for (int k = 0; k < GF_AVG_COUNT; k++) {
		CHECK(memcmp(&ra.avg[k], &rb.avg[k], sizeof(ra.avg[k])) == 0);
		CHECK(memcmp(&ra.drift_z[k], &rb.drift_z[k], sizeof(double)) == 0);
	}
	printf("continuation rate=%g e=%g nu=%g: digest %016llx after %llu collisions\n", rate, e, nu,
	       (unsigned long long)gf_run_digest(a), (unsigned long long)ra.collisions);
	gf_run_free(a);
	gf_run_free(ref);
}

/* The saved calendar, and the calendar rebuilt by predicting every disk
 * afresh from the saved state, give the same next collisions. */
static void calendar_rebuilt(void)
{
	gf_scene s;
	gf_scene_defaults(&s);
	s.count = 400; s.area_fraction = 0.6; s.equilibrate = 50;
	gf_run *a = start(&s, 12345);
	void *buf; size_t len;
	CHECK(gf_run_save_state(a, &buf, &len) == 0);
	gf_run *b, *c;
	char err[512];
	CHECK(gf_run_load_state(&s, buf, len, &b, err, sizeof(err)) == 0);
	CHECK(gf_run_load_state(&s, buf, len, &c, err, sizeof(err)) == 0);
	engine_resync(gf_run_engine(c));    /* every disk synchronised, every event predicted anew */
	gf_engine *eb = gf_run_engine(b), *ec = gf_run_engine(c);
	/* 3000 collisions: 15 per disk, before round-off differences between the two
	 * (chaotic dynamics amplify them) reach 1e-9 */
	for (int k = 0; k < 3000; k++) {
		CHECK(gf_engine_advance(eb, 1, INFINITY) == 0);
		CHECK(gf_engine_advance(ec, 1, INFINITY) == 0);
		int64_t bi, bj, ci, cj;
		double tb = gf_engine_last_collision(eb, &bi, &bj), tc = gf_engine_last_collision(ec, &ci, &cj);
		if (bi > bj) { int64_t t = bi; bi = bj; bj = t; }
		if (ci > cj) { int64_t t = ci; ci = cj; cj = t; }
		CHECKF(bi == ci && bj == cj && fabs(tb - tc) < 1e-9,
		       "collision %d: saved calendar %lld-%lld at %.15g, rebuilt %lld-%lld at %.15g", k,
		       (long long)bi, (long long)bj, tb, (long long)ci, (long long)cj, tc);
	}
	printf("calendar: saved and rebuilt agree on the next 3000 collisions\n");
	/* damaged buffers are refused, never half-loaded */
	unsigned char *p = buf;
	gf_run *d = (gf_run *)0x1;
	for (size_t off = 0; off < len; off += len / 37 + 1) {
		p[off] ^= 0x40;
		CHECK(gf_run_load_state(&s, buf, len, &d, err, sizeof(err)) == -EINVAL);
		CHECK(d == (gf_run *)0x1);
		p[off] ^= 0x40;
	}
	CHECK(gf_run_load_state(&s, buf, len / 2, &d, err, sizeof(err)) == -EINVAL);
	CHECK(gf_run_load_state(&s, buf, 3, &d, err, sizeof(err)) == -EINVAL);
	gf_scene other = s;
	other.seed = 43;
	CHECK(gf_run_load_state(&other, buf, len, &d, err, sizeof(err)) == -EINVAL);
	CHECKF(strstr(err, "another scene") != NULL, "%s", err);
	CHECK(d == (gf_run *)0x1);
	free(buf);
	gf_run_free(a); gf_run_free(b); gf_run_free(c);
}

int main(void)
{
	continuation(1.0, 0.7, 0.5);
	continuation(0.0, 0.9, 0.3);   /* unsheared: compensated time base */
	continuation(1.0, 0.8, 0.75);  /* lattice start, melted */
	calendar_rebuilt();
	return 0;
}
