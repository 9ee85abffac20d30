/* stress-check.c - run one stress case through the engine API and check the
 * invariants after every slice of collisions.
 *
 *   stress_check [--n N] [--nu NU] [--e E] [--rate GAMMA] [--tc TC]
 *                [--seed S] [--collisions C] [--slice K] [--init random|lattice]
 *
 * Defaults are the scene defaults (gf_scene_defaults).  --collisions is the
 * total number of collisions per disk, --slice the collisions per disk
 * between two checks (default: 10 per disk, but at most 10^4 slices).
 * After each slice it checks:
 *
 *   - minimum pair distance >= 1 - 1e-9 sigma (gf_engine_min_distance is
 *     O(N^2), so only for N <= 4096; otherwise skipped, and the line says so);
 *   - total peculiar momentum |p| < 1e-9 N sigma (it is conserved exactly
 *     under Lees-Edwards and starts at zero);
 *   - every position and velocity, the kinetic energy and the accumulators
 *     are finite;
 *   - the energy balance over the slice.  With K = sum_i C_i^2 / 2 (m = 1):
 *     in free flight dC_x/dt = -gamma C_y, so dK/dt = -gamma sum C_x C_y,
 *     whose time integral is -gamma kin[1]; a collision changes the lab-frame
 *     energy by -dE (accumulated in diss) and the peculiar energy in
 *     addition by -gamma (r12 (x) I)_xy (the two disks sit at different
 *     heights, so their streaming velocities differ), summed in vir[1].  So
 *         K(t1) - K(t0) = W - D,   W = -gamma (kin[1] + vir[1]),  D = diss,
 *     exactly up to round-off, since the accumulators are exact integrals
 *     over the slice.  (Per unit time and box area 1: W / duration is the
 *     shear work, D / duration the dissipation.)  The check is
 *     |dK - (W - D)| <= 1e-6 D for e < 1 under shear, and
 *     |dK - (W - D)| <= 1e-6 max(|W|, 1e-9 K) otherwise (elastic or
 *     unsheared: dK = W, or 0).
 *
 * Output: one line.  "invariants ok (...)" or "invariant violated: ..." for
 * the first violated one, or "engine: SENTENCE" when gf_engine_advance fails
 * with -GF_ECOLLAPSE / -GF_EOVERLAP / -GF_ENONFINITE.
 * Exit status: 0 invariants held (to the end), 1 an invariant was violated,
 * 2 bad usage or the engine could not be created, 4 the engine reported a
 * numerical failure (overlap, collapse, non-finite) with its sentence --
 * the invariants held up to that point.
 */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "granflow/granflow.h"

#define MIN_DIST_MAX_N 4096

static double wall(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void usage(FILE *f)
{
	fprintf(f,
		"Usage: stress_check [--n N] [--nu NU] [--e E] [--rate GAMMA] [--tc TC] [--seed S]\n"
		"                    [--collisions C] [--slice K] [--init random|lattice]\n"
		"Runs one case through the engine API and checks after every slice of K\n"
		"collisions per disk: min distance >= 1 - 1e-9 (N <= %d), |momentum| < 1e-9 N sigma,\n"
		"all finite, and the energy balance dK = W - D over the slice.\n"
		"Exit: 0 ok, 1 invariant violated, 2 bad usage, 4 engine numerical failure.\n",
		MIN_DIST_MAX_N);
}

static int parse_double(const char *s, double *ret)
{
	char *end;
	errno = 0;
	double v = strtod(s, &end);
	if (errno || end == s || *end)
		return -1;
	*ret = v;
	return 0;
}

/* sum over collisions of r12 (x) I (xx, xy, yy), as src/observe/stress.c */
static void virial_hook(void *ctx, const gf_collision *c)
{
	double *vir = ctx, w = c->dist * c->J;
	vir[0] += w * c->kx * c->kx;
	vir[1] += w * c->kx * c->ky;
	vir[2] += w * c->ky * c->ky;
}

int main(int argc, char **argv)
{
	enum { O_N = 256, O_NU, O_E, O_RATE, O_TC, O_SEED, O_COLL, O_SLICE, O_INIT };
	static const struct option opts[] = {
		{ "n", required_argument, NULL, O_N },
		{ "nu", required_argument, NULL, O_NU },
		{ "e", required_argument, NULL, O_E },
		{ "rate", required_argument, NULL, O_RATE },
		{ "tc", required_argument, NULL, O_TC },
		{ "seed", required_argument, NULL, O_SEED },
		{ "collisions", required_argument, NULL, O_COLL },
		{ "slice", required_argument, NULL, O_SLICE },
		{ "init", required_argument, NULL, O_INIT },
		{ "help", no_argument, NULL, 'h' },
		{ NULL, 0, NULL, 0 },
	};
	gf_scene s;
	gf_scene_defaults(&s);
	double n = (double)s.count, coll = s.equilibrate + s.measure, slice = 0, seed = (double)s.seed;
	int c;
	while ((c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
		int bad = 0;
		switch (c) {
		case O_N: bad = parse_double(optarg, &n); break;
		case O_NU: bad = parse_double(optarg, &s.area_fraction); break;
		case O_E: bad = parse_double(optarg, &s.restitution); break;
		case O_RATE: bad = parse_double(optarg, &s.shear_rate); break;
		case O_TC: bad = parse_double(optarg, &s.tc_time); break;
		case O_SEED: bad = parse_double(optarg, &seed); break;
		case O_COLL: bad = parse_double(optarg, &coll); break;
		case O_SLICE: bad = parse_double(optarg, &slice); break;
		case O_INIT:
			if (!strcmp(optarg, "random")) s.init = GF_INIT_RANDOM;
			else if (!strcmp(optarg, "lattice")) s.init = GF_INIT_LATTICE;
			else bad = 1;
			break;
		case 'h': usage(stdout); return 0;
		default: usage(stderr); return 2;
		}
		if (bad) {
			fprintf(stderr, "stress_check: bad value '%s'\n", optarg);
			return 2;
		}
	}
	if (optind < argc || !(n >= 2) || !(coll >= 0) || !(slice >= 0)) {
		usage(stderr);
		return 2;
	}
	s.count = (int64_t)n;
	s.seed = (uint64_t)seed;
	uint64_t total = (uint64_t)llround(coll * n);
	/* default slice: 10 collisions per disk, but at most 10^4 slices */
	uint64_t per = slice > 0 ? (uint64_t)llround(slice * n) : (uint64_t)llround(10 * n);
	if (slice <= 0 && total / per > 10000)
		per = total / 10000;
	if (per < 1)
		per = 1;

	gf_engine_config cfg = {
		.n = s.count, .area_fraction = s.area_fraction, .restitution = s.restitution,
		.tc_time = s.tc_time, .shear_rate = s.shear_rate, .temperature = s.temperature,
		.melt = s.melt, .init = s.init, .seed = s.seed,
		.acc_flags = GF_ACC_KINETIC | GF_ACC_VIRIAL,
	};
	char err[1024];
	gf_engine *e = NULL;
	int rc = gf_engine_new(&cfg, &e, err, sizeof(err));
	if (rc < 0) {
		printf("engine: %s\n", err);
		return rc == -EDOM ? 4 : 2;
	}
	const int64_t N = s.count;
	const double sigma = gf_engine_sigma(e), gamma = s.shear_rate;
	const int do_dist = N <= MIN_DIST_MAX_N;
	double *xy = malloc(sizeof(double) * 2 * (size_t)N);
	double *v = malloc(sizeof(double) * 2 * (size_t)N);
	if (!xy || !v) {
		printf("out of memory\n");
		return 2;
	}
	gf_accum a;
	double vir[3] = { 0, 0, 0 };   /* the virial, summed by the collision hook */
	gf_engine_observe(e, virial_hook, vir);
	gf_engine_take_accum(e, &a); /* start clean */
	double K0 = gf_engine_kinetic_energy(e);
	double dmin = INFINITY, pmax = 0, worst_bal = 0;
	uint64_t slices = 0;
	char viol[1024] = "";
	const char *fail = NULL;
	double w0 = wall();

	while (gf_engine_collisions(e) < total) {
		uint64_t want = total - gf_engine_collisions(e);
		if (want > per)
			want = per;
		uint64_t before = gf_engine_collisions(e);
		rc = gf_engine_advance(e, want, INFINITY);
		if (rc < 0) {
			fail = gf_engine_error(e);
			break;
		}
		slices++;
		gf_engine_take_accum(e, &a);
		double avir[3] = { vir[0], vir[1], vir[2] };
		vir[0] = vir[1] = vir[2] = 0;
		double K1 = gf_engine_kinetic_energy(e);
		double t = gf_engine_time(e);

		/* all finite */
		gf_engine_state(e, xy, v);
		int64_t bad = -1;
		for (int64_t i = 0; i < N && bad < 0; i++)
			if (!isfinite(xy[2 * i]) || !isfinite(xy[2 * i + 1]) || !isfinite(v[2 * i]) ||
			    !isfinite(v[2 * i + 1]))
				bad = i;
		if (bad >= 0) {
			snprintf(viol, sizeof(viol), "non-finite state of disk %lld at t = %.12g",
				 (long long)bad, t);
			break;
		}
		if (!isfinite(K1) || !isfinite(a.duration) || !isfinite(a.kin[0]) || !isfinite(a.kin[1]) ||
		    !isfinite(a.kin[2]) || !isfinite(avir[0]) || !isfinite(avir[1]) ||
		    !isfinite(avir[2]) || !isfinite(a.diss) || !isfinite(t)) {
			snprintf(viol, sizeof(viol), "non-finite kinetic energy, time or accumulator at t = %.12g", t);
			break;
		}
		/* min distance */
		if (do_dist) {
			double d = gf_engine_min_distance(e);
			if (d < dmin)
				dmin = d;
			if (!(d >= 1.0 - 1e-9)) {
				snprintf(viol, sizeof(viol), "min distance %.15g sigma < 1 - 1e-9 at t = %.12g "
					 "(collision %llu)", d, t, (unsigned long long)gf_engine_collisions(e));
				break;
			}
		}
		/* momentum */
		double p[2];
		gf_engine_momentum(e, p);
		double pm = hypot(p[0], p[1]);
		if (pm > pmax)
			pmax = pm;
		if (!(pm < 1e-9 * (double)N * sigma)) {
			snprintf(viol, sizeof(viol), "momentum |p| = %.3g >= 1e-9 N sigma = %.3g at t = %.12g",
				 pm, 1e-9 * (double)N * sigma, t);
			break;
		}
		/* energy balance over the slice */
		if (gf_engine_collisions(e) > before || a.duration > 0) {
			double dK = K1 - K0;
			double W = -gamma * (a.kin[1] + avir[1]);
			double D = a.diss;
			double scale = (s.restitution < 1.0 && gamma > 0) ? D : fmax(fabs(W), 1e-9 * K1);
			double mis = fabs(dK - (W - D));
			if (scale > 0 && mis / scale > worst_bal)
				worst_bal = mis / scale;
			if (!(mis <= 1e-6 * scale) && scale > 0) {
				snprintf(viol, sizeof(viol), "energy balance: dK = %.12g but W - D = %.12g - %.12g = "
					 "%.12g over t in [%.12g, %.12g] (mismatch %.3g of %s)",
					 dK, W, D, W - D, t - a.duration, t, mis / scale,
					 (s.restitution < 1.0 && gamma > 0) ? "D" : "|W|");
				break;
			}
		}
		K0 = K1;
		if (gf_engine_collisions(e) == before)
			break; /* nothing will ever happen again */
	}
	double secs = wall() - w0;
	uint64_t done = gf_engine_collisions(e);
	char dist[64];
	if (do_dist)
		snprintf(dist, sizeof(dist), "min dist %.9f", dmin);
	else
		snprintf(dist, sizeof(dist), "min dist skipped (N > %d)", MIN_DIST_MAX_N);
	int status;
	if (viol[0]) {
		printf("invariant violated: %s\n", viol);
		status = 1;
	} else if (fail) {
		printf("engine: %s (invariants held for %llu slices)\n", fail, (unsigned long long)slices);
		status = 4;
	} else {
		printf("invariants ok (%llu slices, %llu collisions, %s, |p| max %.2g, balance %.2g, "
		       "%.3g coll/s)\n", (unsigned long long)slices, (unsigned long long)done, dist, pmax,
		       worst_bal, secs > 0 ? (double)done / secs : 0.0);
		status = 0;
	}
	free(xy);
	free(v);
	gf_engine_free(e);
	return status;
}
