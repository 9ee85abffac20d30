/* nlist-check.c - neighbour lists against cells: the same physics.
 *
 *   nlist_check NU SEEDS [RATE E]
 *
 * Elastic disks without shear at area fraction NU (N = 1024, the scene
 * defaults otherwise, observable stress), or with RATE > 0 sheared disks
 * of restitution E (observables stress and temperature: also T and N1, the
 * lists under Lees-Edwards shear, section 11), equilibrated 100 and measured
 * 1000 collisions per disk, for seeds 500 ... 500 + SEEDS - 1, once in the
 * engine's default mode (neighbour lists from nu = 0.7) and once switched
 * to cells before the first collision.  Prints Z and the collision
 * frequency (and T, N1) per run and their seed-to-seed mean and standard error per
 * mode: the trajectories differ (another event sequence), the averages
 * must agree within the errors (docs/benchmarks-engine.md section 10).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "granflow/granflow.h"
#include "engine_impl.h"   /* switching a run's engine to cells */

int main(int argc, char **argv)
{
	if ((argc != 3 && argc != 5) || atof(argv[1]) <= 0 || atoi(argv[2]) < 2) {
		fprintf(stderr, "usage: nlist_check NU SEEDS [RATE E] (SEEDS >= 2)\n");
		return 2;
	}
	double nu = atof(argv[1]), rate = argc == 5 ? atof(argv[3]) : 0.0;
	double rest = argc == 5 ? atof(argv[4]) : 1.0;
	int seeds = atoi(argv[2]), nq = rate > 0 ? 4 : 2;
	static const int avg[4] = { GF_AVG_Z, GF_AVG_COLL_FREQ, GF_AVG_T, GF_AVG_N1 };
	static const char *const name[4] = { "Z", "collision frequency", "T", "N1" };
	for (int mode = 0; mode < 2; mode++) {
		double sq[4] = { 0 }, sq2[4] = { 0 };
		for (int k = 0; k < seeds; k++) {
			gf_scene s;
			gf_scene_defaults(&s);
			s.area_fraction = nu; s.restitution = rest; s.shear_rate = rate;
			s.observables = GF_OBS_STRESS | (rate > 0 ? GF_OBS_TEMPERATURE : 0);
			s.equilibrate = 100; s.measure = 1000; s.seed = 500 + k;
			char err[512];
			gf_run *r;
			if (gf_run_new(&s, &r, err, sizeof err)) {
				fprintf(stderr, "nlist_check: %s\n", err);
				return 1;
			}
			gf_engine *e = gf_run_engine(r);
			if (mode == 1 && e->nlist) {
				e->nlist = 0;
				cell_geometry(e);
				if (cells_alloc(e) < 0)
					return 1;
				engine_resync(e);
			}
			int lists = e->nlist;
			while (gf_run_phase(r) <= GF_PHASE_MEASURING)
				if (gf_run_step(r, 100000, 10.0)) {
					fprintf(stderr, "nlist_check: the run failed\n");
					return 1;
				}
			gf_report rep;
			gf_run_report(r, &rep);
			printf("%s seed %d:", lists ? "lists" : "cells", 500 + k);
			for (int q = 0; q < nq; q++) {
				double v = rep.avg[avg[q]].mean;
				printf(" %s %.5f", name[q], v);
				sq[q] += v;
				sq2[q] += v * v;
			}
			printf("\n");
			gf_run_free(r);
		}
		printf("%s (%d seeds):", mode ? "cells" : "default", seeds);
		for (int q = 0; q < nq; q++) {
			double m = sq[q] / seeds, se = sqrt(fmax(sq2[q] / seeds - m * m, 0) / (seeds - 1));
			printf(" %s %.5f +- %.5f", name[q], m, se);
		}
		printf("\n");
	}
	return 0;
}
