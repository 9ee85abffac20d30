/* test-scan.c - the candidate scans of the prediction, called directly
 * (engine_predict-inl.h's static functions, a copy of their own here): the
 * AVX2 scans pick what scan_scalar picks, also where two partners' contact
 * times round to the same double. */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "../check.h"
#include "granflow/granflow.h"
#include "engine_impl.h"
#pragma GCC diagnostic ignored "-Wunused-function"   /* the header's other statics */
#include "engine_predict-inl.h"

#if GF_HAVE_AVX512
/* The AVX2 scan as the AVX-512 copies of the prediction build it (EVEX
 * encodings, 32 registers: predict_lists_512), inlined here. */
__attribute__((target(SCAN512_TARGET), noinline))
static void scan_512(gf_engine *e, int32_t *cand, const double ref[4], double T, pick *w)
{
	scan_avx2_in(e, 0, cand, 2, ref, T, 0.0, w, 0, 0);   /* (scan_avx2_flat is a call in this build) */
}
#else
static void scan_512(gf_engine *e, int32_t *cand, const double ref[4], double T, pick *w) {}
#endif

/* Disk i (storage 0) at rest at the origin at local time T; disk k
 * (storage 2) below it and disk j (storage 1) above it, both at their own
 * time T and moving towards it at speed 1, gaps gk and gj.  Scanned in the
 * order k, j (as a gather may order them): scan_scalar, once k's time is
 * the best, skips j if j's bound (c2 / (-2 b)) is beyond it, even when j's
 * contact time rounds to k's; the AVX2 scans compute every lane's time and
 * break the tie by the smaller index.  Both must pick the same. */
static int picks_agree(gf_engine *e, double T, double gk, double gj, int *ties)
{
	double s = e->sigma;
	e->p[0] = (gf_pos){ 0.0, 0.0, 0.0, 0.0, T };
	e->p[1] = (gf_pos){ 0.0, s + gj, 0.0, -1.0, T };
	e->p[2] = (gf_pos){ 0.0, -(s + gk), 0.0, 1.0, T };
	const double ref[4] = { 0.0, 0.0, 0.0, 0.0 };
	int32_t cand[2 + 4] = { 2, 1 };
	pick a = { INFINITY, EV_CROSS, -1 }, b = a, c = a, w = a;
	scan_scalar(e, 0, cand, 2, ref, T, 0.0, &a);
	scan_avx2_flat(e, 0, cand, 2, ref, T, &b, 1);
	scan_avx2(e, 0, cand, 2, ref, T, 0.0, &c, 0);
	if (e->simd == SIMD_AVX512)
		scan_512(e, cand, ref, T, &w);
	else
		w = a;
	double tk = contact_time(e, 0.0, -(s + gk), 0.0, 1.0, T, 0, 2);
	double tj = contact_time(e, 0.0, s + gj, 0.0, -1.0, T, 0, 1);
	*ties += tk == tj;
	if (a.partner != b.partner || a.best != b.best || a.partner != c.partner || a.best != c.best ||
	    a.partner != w.partner || a.best != w.best) {
		printf("T = %.17g gk = %.17g gj = %.17g: t_k %s t_j; scalar picks %d at %.17g, AVX2 "
		       "flat %d at %.17g, AVX2 %d at %.17g, AVX-512 build %d at %.17g\n", T, gk, gj,
		       tk == tj ? "==" : "!=", a.partner, a.best, b.partner, b.best, c.partner, c.best,
		       w.partner, w.best);
		return 0;
	}
	return 1;
}

int main(void)
{
	if (!__builtin_cpu_supports("avx2")) {
		printf("no AVX2 on this CPU: nothing to compare\n");
		return 77;
	}
	gf_engine_config cfg = {
		.n = 256, .area_fraction = 0.05, .restitution = 1.0, .temperature = 1.0,
		.init = GF_INIT_RANDOM, .seed = 5,
	};
	char err[512];
	gf_engine *e = NULL;
	CHECKF(gf_engine_new(&cfg, &e, err, sizeof(err)) == 0, "%s", err);
	/* local time 2^20 (a long epoch of a slowly sheared run, or a dense
	 * one): an ulp of the time is 2^-32, and gaps of 1e-6 sigma */
	double T = 0x1p20, gk = 1e-6;
	int bad = 0, ties = 0;
	for (int m = 1; m <= 4000; m++)
		bad += !picks_agree(e, T, gk, gk + m * 1e-13, &ties);
	printf("scans: %d of 4000 pairs of partners picked differently (%d with tied times)\n", bad, ties);
	CHECKF(bad == 0, "the AVX2 scan and scan_scalar pick different partners in %d cases", bad);
	if (e->simd == SIMD_AVX512)
		printf("scans: the AVX-512 build of the AVX2 scan compared too\n");
	gf_engine_free(e);
	return 0;
}
