/* table.c - the units of every average and series, and the table of averages.
 *
 * One table of units (docs/files.md, "The names <name> of averages"): the
 * `unit` attributes of results.h5 and snapshots, the `unit` fields of the
 * control replies and the unit column of the summary all come from here.
 * One table of averages (the service issue, #11 item 5): granflowctl summary
 * (from a file or a running daemon) and granflowd's end-of-run summary print
 * gf_table_format's text.  Pure formatting into memory: no I/O (src/core).
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "granflow/granflow.h"

static const char *const avg_units[GF_AVG_COUNT] = {
	[GF_AVG_T] = "sigma^2 gamma^2",
	[GF_AVG_GAMMA_CAL] = "gamma",
	[GF_AVG_P] = "rho_p sigma^2 gamma^2",
	[GF_AVG_MU] = "rho_p sigma^2 gamma",
	[GF_AVG_N1] = "1",
	[GF_AVG_N1_K] = "1",
	[GF_AVG_N1_C] = "1",
	[GF_AVG_F_P] = "1",
	[GF_AVG_F_MU] = "1",
	[GF_AVG_Z] = "1",
	[GF_AVG_THETA_AV] = "degree",
	[GF_AVG_P_K_XX] = "rho_p sigma^2 gamma^2",
	[GF_AVG_P_K_XY] = "rho_p sigma^2 gamma^2",
	[GF_AVG_P_K_YY] = "rho_p sigma^2 gamma^2",
	[GF_AVG_P_C_XX] = "rho_p sigma^2 gamma^2",
	[GF_AVG_P_C_XY] = "rho_p sigma^2 gamma^2",
	[GF_AVG_P_C_YY] = "rho_p sigma^2 gamma^2",
	[GF_AVG_DISSIPATION] = "rho_p sigma^2 gamma^3",
	[GF_AVG_SHEAR_WORK] = "rho_p sigma^2 gamma^3",
	[GF_AVG_F_D] = "1",
	[GF_AVG_COLL_FREQ] = "gamma",
	[GF_AVG_G_CONTACT] = "1",
	[GF_AVG_PSI6] = "1",
	[GF_AVG_CRYSTALLINE] = "1",
	[GF_AVG_T_LOCAL] = "sigma^2 gamma^2",
	[GF_AVG_N1_LOCAL] = "1",
	[GF_AVG_N1_K_LOCAL] = "1",
};

const char *gf_avg_unit(int avg)
{
	return avg >= 0 && avg < GF_AVG_COUNT && avg_units[avg] ? avg_units[avg] : "";
}

const char *gf_avg_unit_by_name(const char *name)
{
	int k = gf_avg_lookup(name);
	return k >= 0 ? gf_avg_unit(k) : "";
}

const char *gf_series_unit(int which)
{
	static const char *const u[GF_SERIES_COUNT] = {
		[GF_SERIES_T] = "sigma^2 gamma^2", [GF_SERIES_GAMMA_CAL] = "gamma",
		[GF_SERIES_CRYSTAL_STATE] = "1", [GF_SERIES_CRYSTAL_FRACTION] = "1",
		[GF_SERIES_BAND_CENTRE] = "L", [GF_SERIES_BAND_WIDTH] = "L", [GF_SERIES_PSI6] = "1",
	};
	return which >= 0 && which < GF_SERIES_COUNT && u[which] ? u[which] : "";
}

char *gf_format_mean_error(char *buf, size_t len, double mean, double err, const char *status)
{
	if (!isfinite(mean)) {
		snprintf(buf, len, "-");
		return buf;
	}
	int trusted = !status || !*status || !strcmp(status, "ok");
	if (!trusted || !isfinite(err) || !(err > 0)) {
		snprintf(buf, len, "%.4g ± %s", mean, trusted ? "too short" : status);
		return buf;
	}
	/* the error to two significant digits; the mean to the same place */
	double big = fmax(fabs(mean), err);
	int e10 = (int)floor(log10(big));
	int scale = (e10 < -3 || e10 > 5) ? e10 : 0;
	double m = mean / pow(10, scale), s = err / pow(10, scale);
	/* an error more than ~1e15 times below the mean has no digits to show
	 * beside it (and may underflow): the plain numbers */
	if (!(s > 0) || !isfinite(m) || !isfinite(s) || log10(s) < -15) {
		snprintf(buf, len, "%.6g ± %.2g", mean, err);
		return buf;
	}
	int place = (int)floor(log10(s)) - 1; /* decimal place of the second digit */
	/* rounding can carry the error to the next decade (0.0996 -> 0.10) */
	if (s / pow(10, place) >= 99.5)
		place++;
	int dec = place < 0 ? -place : 0;
	if (scale)
		snprintf(buf, len, "(%.*f ± %.*f)e%+03d", dec, m, dec, s, scale);
	else
		snprintf(buf, len, "%.*f ± %.*f", dec, m, dec, s);
	return buf;
}

/* ------------------------------------------------------------ the table */

typedef struct sbuf {
	char *p;
	size_t n, cap;
	int oom;
} sbuf;

static void put(sbuf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void put(sbuf *b, const char *fmt, ...)
{
	va_list ap;
	va_start(ap, fmt);
	int need = vsnprintf(NULL, 0, fmt, ap);
	va_end(ap);
	if (b->oom || need < 0)
		return;
	if (b->n + (size_t)need + 1 > b->cap) {
		size_t cap = (b->cap ? 2 * b->cap : 1024) + (size_t)need;
		char *p = realloc(b->p, cap);
		if (!p) {
			b->oom = 1;
			return;
		}
		b->p = p;
		b->cap = cap;
	}
	va_start(ap, fmt);
	vsnprintf(b->p + b->n, b->cap - b->n, fmt, ap);
	va_end(ap);
	b->n += (size_t)need;
}

/* The display width of a UTF-8 string (code points). */
static int width(const char *s)
{
	int w = 0;
	for (; *s; s++)
		w += ((unsigned char)*s & 0xc0) != 0x80;
	return w;
}

static void pad(sbuf *b, const char *s, int w)
{
	int n = w - width(s);
	put(b, "%s%*s", s, n > 0 ? n : 0, "");
}

char *gf_table_format(const gf_table_row *rows, int n)
{
	sbuf b = { 0 };
	char value[128], num[32];
	int have_neff = 0, wn = 7, wv = 12, wu = 4;
	for (int k = 0; k < n; k++) {
		const gf_table_row *r = &rows[k];
		gf_format_mean_error(value, sizeof(value), r->mean, r->err, r->status);
		have_neff |= isfinite(r->n_eff);
		wn = width(r->name) > wn ? width(r->name) : wn;
		wv = width(value) > wv ? width(value) : wv;
		wu = width(r->unit) > wu ? width(r->unit) : wu;
	}
	put(&b, "  ");
	pad(&b, "average", wn);
	put(&b, "  ");
	pad(&b, "mean ± error", wv);
	put(&b, "  ");
	pad(&b, "unit", wu);
	put(&b, "  %6s%s  %7s\n", "blocks", have_neff ? "    n_eff" : "", "drift z");
	for (int k = 0; k < n; k++) {
		const gf_table_row *r = &rows[k];
		put(&b, "  ");
		pad(&b, r->name, wn);
		put(&b, "  ");
		pad(&b, gf_format_mean_error(value, sizeof(value), r->mean, r->err, r->status), wv);
		put(&b, "  ");
		pad(&b, r->unit, wu);
		if (isfinite(r->blocks))
			put(&b, "  %6.0f", r->blocks);
		else
			put(&b, "  %6s", "-");
		if (have_neff) {
			if (isfinite(r->n_eff))
				put(&b, "  %7.0f", r->n_eff);
			else
				put(&b, "  %7s", "-");
		}
		if (isfinite(r->drift))
			snprintf(num, sizeof(num), "%+.2f", fabs(r->drift) < 0.005 ? 0.0 : r->drift);
		else
			snprintf(num, sizeof(num), "-");
		put(&b, "  %7s\n", num);
	}
	if (n == 0)
		put(&b, "  (no averages yet)\n");
	if (b.oom || !b.p) {
		free(b.p);
		return NULL;
	}
	return b.p;
}

int gf_table_rows_from_report(const gf_report *rep, gf_table_row *rows)
{
	int n = 0;
	for (int k = 0; k < GF_AVG_COUNT; k++) {
		if (!rep->have[k])
			continue;
		gf_table_row *r = &rows[n++];
		snprintf(r->name, sizeof(r->name), "%s", gf_avg_name(k));
		snprintf(r->unit, sizeof(r->unit), "%s", gf_avg_unit(k));
		snprintf(r->status, sizeof(r->status), "%s",
			 rep->avg[k].status == GF_ERR_OK ? "ok" : gf_err_reason(rep->avg[k].status));
		r->mean = rep->avg[k].mean;
		r->err = rep->avg[k].err;
		r->blocks = rep->avg[k].blocks;
		r->n_eff = rep->avg[k].n_eff;
		r->drift = rep->drift_z[k];
	}
	return n;
}

void gf_slow_mode_text(const gf_report *rep, char *buf, size_t len)
{
	if (!isfinite(rep->slow_tau_time))
		snprintf(buf, len, "slow shear mode (k = 2 pi/L): not measured");
	else
		snprintf(buf, len, "slow shear mode (k = 2 pi/L): decay time %.3g 1/gamma (%.3g collisions "
			 "per disk)%s", rep->slow_tau_time, rep->slow_tau_collisions,
			 rep->slow_trusted ? "" : ", too short");
}
