/* nlist-check.c - neighbour lists against cells: the same physics.
 *
 *   nlist_check NU SEEDS
 *
 * Elastic disks without shear at area fraction NU (N = 1024, the scene
 * defaults otherwise, observable stress), equilibrated 100 and measured
 * 1000 collisions per disk, for seeds 500 ... 500 + SEEDS - 1, once in the
 * engine's default mode (neighbour lists from nu = 0.7) and once switched
 * to cells before the first collision.  Prints Z and the collision
 * frequency per run and their seed-to-seed mean and standard error per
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
	if (argc != 3 || atof(argv[1]) <= 0 || atoi(argv[2]) < 2) {
		fprintf(stderr, "usage: nlist_check NU SEEDS (SEEDS >= 2)\n");
		return 2;
	}
	double nu = atof(argv[1]);
	int seeds = atoi(argv[2]);
	for (int mode = 0; mode < 2; mode++) {
		double sZ = 0, sZ2 = 0, sw = 0, sw2 = 0;
		for (int k = 0; k < seeds; k++) {
			gf_scene s;
			gf_scene_defaults(&s);
			s.area_fraction = nu; s.restitution = 1.0; s.shear_rate = 0.0;
			s.observables = GF_OBS_STRESS; s.equilibrate = 100; s.measure = 1000; s.seed = 500 + k;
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
			double Z = rep.avg[GF_AVG_Z].mean, w = rep.avg[GF_AVG_COLL_FREQ].mean;
			printf("%s seed %d: Z %.5f, collision frequency %.5f\n", lists ? "lists" : "cells", 500 + k, Z, w);
			sZ += Z; sZ2 += Z * Z; sw += w; sw2 += w * w;
			gf_run_free(r);
		}
		double m = sZ / seeds, se = sqrt(fmax(sZ2 / seeds - m * m, 0) / (seeds - 1));
		double mw = sw / seeds, sew = sqrt(fmax(sw2 / seeds - mw * mw, 0) / (seeds - 1));
		printf("%s: Z %.5f +- %.5f, collision frequency %.5f +- %.5f (%d seeds)\n",
		       mode ? "cells" : "default", m, se, mw, sew, seeds);
	}
	return 0;
}
