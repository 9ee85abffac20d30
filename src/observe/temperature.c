/* temperature.c - the granular temperature T about the imposed profile gamma y.
 *
 * T(t) is sampled at every series tick from the engine's running kinetic
 * sums (O(1)); the average T is the time integral of sum_i C_i^2 / 2N that
 * the engine keeps (gf_accum.kin, blocks/main's V_KXX, V_KYY), so nothing
 * here runs per collision.  Also on when the scene lists stress, whose
 * ratios need T.
 */
#include <math.h>
#include "observe.h"

static void temperature_tick(void *self, const obs_run *c)
{
	(void)self;
	double s[3];
	gf_engine_kinetic(c->eng, s);
	double T = (s[0] + s[2]) / (2.0 * c->n * c->sigma * c->sigma * c->gs * c->gs);
	obs_series_push(&c->series[GF_SERIES_T], gf_engine_collisions(c->eng),
			gf_engine_time(c->eng) * c->gs, T);
}

void obs_stress_of(const obs_run *c, const double *s, obs_tensors *ret)
{
	double dur = s[V_DUR], g = c->gs, s2 = c->sigma * c->sigma;
	double ps = M_PI / (4.0 * g * g) / dur;   /* raw sum -> rho_p sigma^2 gamma^2 units, A = 1 */
	for (int q = 0; q < 3; q++) {
		ret->k[q] = s[V_KXX + q] * ps;
		ret->c[q] = s[V_CXX + q] * ps;
	}
	ret->T = (s[V_KXX] + s[V_KYY]) / dur / (2.0 * c->n * s2 * g * g);
}

static double temperature_value(const void *self, const obs_run *c, int avg, const double *s)
{
	(void)self;
	(void)avg;
	obs_tensors p;
	obs_stress_of(c, s, &p);
	return p.T;
}

static const int temperature_avgs[] = { GF_AVG_T, -1 };

const obs_def obs_temperature = {
	.name = "temperature", .bit = GF_OBS_TEMPERATURE, .on = GF_OBS_TEMPERATURE | GF_OBS_STRESS,
	.tick = temperature_tick,
	.avgs = temperature_avgs, .value = temperature_value,
};
