/* pair_distribution.c - g(r) and its contact value g(sigma+).
 *
 * At every structure tick of the measurement (the synchronous state, every
 * STRUCT_PER_DISK collisions per disk) the pair distances up to gr_rmax
 * sigma are binned into gr_bins bins; each elementary block's counts go to
 * HIST_BLOCKS super-blocks, from which g(r) and its per-bin batch-means
 * errors come (src/core/hist.c).  g(sigma+), the quadratic fit over
 * [1, 1.1] sigma, is linear in the bins: it is the ratio of two variables
 * this observable appends to the main blocks (the fit's weighted counts,
 * the samples), an average like any other.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "observe.h"
#include "granflow/structure.h"
#include "../core/hist.h"

/* The fit's width above contact, in sigma (gf_gr_contact's usual choice). */
#define GC_WIDTH 0.1

typedef struct pair_dist {
	int nb;                    /* gr_bins (0: not measured) */
	gf_structure_workspace *ws;
	uint64_t *tmp;             /* one sample's histogram */
	double *pending;           /* nb counts + samples, the current block */
	double *norm;              /* g_b = counts_b * norm[b] / samples */
	gf_blocks *blk;            /* nb + 1, HIST_BLOCKS super-blocks */
	/* g(sigma+) = sum_b w[b] counts_b / samples over bins [b0, b1); ok: the
	 * fit has its 3 bins; var0: its two main-block variables */
	double *w;
	int b0, b1, ok, var0;
} pair_dist;

static int pd_nvar(const gf_scene *s) { (void)s; return 2; }

static int pd_init(void *self, const obs_run *c, int var0, char *err, size_t errlen)
{
	pair_dist *o = self;
	const gf_scene *s = c->scene;
	int nb = o->nb = s->gr_bins;
	o->var0 = var0;
	o->ws = gf_structure_workspace_new(c->n);
	o->tmp = calloc((size_t)nb, sizeof(*o->tmp));
	o->pending = calloc((size_t)nb + 1, sizeof(double));
	o->norm = calloc((size_t)nb, sizeof(double));
	o->w = calloc((size_t)nb, sizeof(double));
	o->blk = gf_blocks_new(nb + 1, HIST_BLOCKS);   /* super-blocks: O(bins) */
	if (!o->ws || !o->tmp || !o->pending || !o->norm || !o->w || !o->blk) {
		snprintf(err, errlen, "out of memory for %d g(r) bins of %d disks", nb, c->n);
		return -ENOMEM;
	}
	/* normalisation per bin: g of a histogram of ones, one sample */
	for (int b = 0; b < nb; b++)
		o->tmp[b] = 1;
	if (gf_gr_normalize(o->tmp, nb, s->gr_rmax, c->n, s->area_fraction, 1, o->norm) < 0) {
		snprintf(err, errlen, "sampling.gr_rmax = %g sigma is too long for this box "
			 "(at most %g box lengths)", s->gr_rmax, GF_GR_RMAX_BOX);
		return -EINVAL;
	}
	if (s->gr_rmax * c->sigma > GF_GR_RMAX_BOX) {
		snprintf(err, errlen, "sampling.gr_rmax = %g sigma is %g box lengths, more than "
			 "the %g g(r) allows; lower it", s->gr_rmax, s->gr_rmax * c->sigma, GF_GR_RMAX_BOX);
		return -EINVAL;
	}
	/* g(sigma+) = sum_b w_b g_b = sum_b (w_b norm_b) counts_b / samples */
	o->ok = gf_gr_contact_weights(nb, s->gr_rmax, GC_WIDTH, o->w) >= 3;
	if (!o->ok)   /* too few bins in the fit: g(sigma+) is NAN */
		memset(o->w, 0, sizeof(double) * (size_t)nb);
	o->b0 = nb;
	o->b1 = 0;
	for (int b = 0; b < nb; b++) {
		o->w[b] *= o->norm[b];
		if (o->w[b] != 0.0) {
			o->b0 = b < o->b0 ? b : o->b0;
			o->b1 = b + 1;
		}
	}
	return 0;
}

static void pd_done(void *self)
{
	pair_dist *o = self;
	gf_structure_workspace_free(o->ws);
	free(o->tmp);
	free(o->pending);
	free(o->norm);
	free(o->w);
	gf_blocks_free(o->blk);
}

static void pd_structure(void *self, const obs_run *c)
{
	pair_dist *o = self;
	if (!c->measuring)
		return;
	memset(o->tmp, 0, sizeof(*o->tmp) * (size_t)o->nb);
	if (gf_gr_accumulate(o->ws, c->xy, c->n, c->sigma, gf_engine_le_offset(c->eng), c->scene->gr_rmax,
			     o->nb, o->tmp) == 0) {
		for (int b = 0; b < o->nb; b++)
			o->pending[b] += (double)o->tmp[b];
		o->pending[o->nb] += 1;
	}
}

double obs_gr_contact_sum(const void *self, const double *counts)
{
	const pair_dist *o = self;
	double g = 0;
	for (int b = o->b0; b < o->b1; b++)
		g += o->w[b] * counts[b];
	return g;
}

static void pd_block(void *self, const obs_run *c, double *x)
{
	(void)c;
	pair_dist *o = self;
	x[o->var0] = obs_gr_contact_sum(o, o->pending);
	x[o->var0 + 1] = o->pending[o->nb];
	gf_blocks_add(o->blk, o->pending);
	memset(o->pending, 0, sizeof(double) * (size_t)(o->nb + 1));
}

static void pd_state(void *self, gf_state *st, int active)
{
	pair_dist *o = self;
	if (!active)
		return;
	/* format 3's names: the run held them then */
	STATE_ARRAY(st, "run", "gr_pending", GF_FT_F64, o->pending, o->nb + 1, "",
		    "g(r) counts of the current block, then its samples");
	obs_state_blocks(st, "blocks/gr", o->blk, "per stored block: g(r) counts per bin, then samples");
}

static double pd_value(const void *self, const obs_run *c, int avg, const double *s)
{
	(void)c;
	(void)avg;
	const pair_dist *o = self;
	return o->ok ? s[o->var0] / s[o->var0 + 1] : NAN;
}

gf_blocks *obs_gr_blocks(void *self) { return ((pair_dist *)self)->blk; }
const double *obs_gr_norm(const void *self) { return ((const pair_dist *)self)->norm; }
int obs_gr_var0(const void *self) { return ((const pair_dist *)self)->var0; }

static const int pd_avgs[] = { GF_AVG_G_CONTACT, -1 };

const obs_def obs_pair_distribution = {
	.name = "pair_distribution", .bit = GF_OBS_PAIR_DISTRIBUTION, .on = GF_OBS_PAIR_DISTRIBUTION,
	.nvar = pd_nvar, .size = sizeof(pair_dist),
	.init = pd_init, .done = pd_done, .structure = pd_structure,
	.block = pd_block, .state = pd_state, .avgs = pd_avgs, .value = pd_value,
};
