/* summary.c - `granflowctl summary RESULTS.h5`: the table of averages of a
 * results file, read with HDF5 alone (no daemon, no granflow I/O library).
 *
 * Reads /averages/<name> attributes mean, stderr, blocks and drift_z, and
 * where present unit (H5MD), n_eff (effective independent samples) and
 * stderr_status ("ok", or why the error is not given: "too short", ...;
 * docs/errors.md); /averages attributes slow_tau_time, slow_tau_collisions,
 * slow_trusted (the box's slow shear mode),
 * phase, measured_collisions, measured_time, stationary, verdict; and
 * /parameters attributes for the header line.  Layout: docs/files.md.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <hdf5.h>

#include "granflow/granflow.h"
#include "summary.h"

/* ------------------------------------------------------------ attributes */

/* A scalar numeric attribute as double; NAN when absent or not numeric. */
static double attr_num(hid_t obj, const char *name)
{
	double v = NAN;
	if (H5Aexists(obj, name) <= 0)
		return NAN;
	hid_t a = H5Aopen(obj, name, H5P_DEFAULT);
	if (a < 0)
		return NAN;
	hid_t t = H5Aget_type(a), sp = H5Aget_space(a);
	H5T_class_t cls = H5Tget_class(t);
	if ((cls == H5T_FLOAT || cls == H5T_INTEGER) && H5Sget_simple_extent_npoints(sp) == 1 &&
	    H5Aread(a, H5T_NATIVE_DOUBLE, &v) < 0)
		v = NAN;
	H5Sclose(sp);
	H5Tclose(t);
	H5Aclose(a);
	return v;
}

/* A string attribute (fixed or variable length) into buf; "" when absent. */
static void attr_str(hid_t obj, const char *name, char *buf, size_t len)
{
	buf[0] = 0;
	if (H5Aexists(obj, name) <= 0)
		return;
	hid_t a = H5Aopen(obj, name, H5P_DEFAULT);
	if (a < 0)
		return;
	hid_t t = H5Aget_type(a), sp = H5Aget_space(a);
	if (H5Tget_class(t) == H5T_STRING && H5Sget_simple_extent_npoints(sp) == 1) {
		if (H5Tis_variable_str(t) > 0) {
			char *s = NULL;
			hid_t mt = H5Tcopy(H5T_C_S1);
			H5Tset_size(mt, H5T_VARIABLE);
			H5Tset_cset(mt, H5Tget_cset(t));
			if (H5Aread(a, mt, &s) >= 0 && s) {
				snprintf(buf, len, "%s", s);
				H5free_memory(s);
			}
			H5Tclose(mt);
		} else {
			size_t n = H5Tget_size(t);
			char *s = calloc(1, n + 1);
			hid_t mt = H5Tcopy(H5T_C_S1);
			H5Tset_size(mt, n + 1);
			H5Tset_strpad(mt, H5T_STR_NULLTERM);
			H5Tset_cset(mt, H5Tget_cset(t));
			if (s && H5Aread(a, mt, s) >= 0)
				snprintf(buf, len, "%s", s);
			free(s);
			H5Tclose(mt);
		}
	}
	H5Sclose(sp);
	H5Tclose(t);
	H5Aclose(a);
}

/* ------------------------------------------------------------ the table */

struct rows {
	gf_table_row *r;
	size_t n, cap;
};

static int add_row(struct rows *rs, hid_t avg, const char *name)
{
	if (H5Lexists(avg, name, H5P_DEFAULT) <= 0)
		return 0;
	for (size_t k = 0; k < rs->n; k++)
		if (!strcmp(rs->r[k].name, name))
			return 0;
	hid_t g = H5Gopen2(avg, name, H5P_DEFAULT); /* fails for anything but a group */
	if (g < 0)
		return 0;
	if (rs->n == rs->cap) {
		size_t cap = rs->cap ? 2 * rs->cap : 32;
		gf_table_row *nr = realloc(rs->r, cap * sizeof(*nr));
		if (!nr) {
			H5Gclose(g);
			return -ENOMEM;
		}
		rs->r = nr;
		rs->cap = cap;
	}
	gf_table_row *r = &rs->r[rs->n++];
	snprintf(r->name, sizeof(r->name), "%s", name);
	attr_str(g, "stderr_status", r->status, sizeof(r->status));
	r->mean = attr_num(g, "mean");
	r->err = attr_num(g, "stderr");
	/* files written before averages carried their unit: the program's table */
	attr_str(g, "unit", r->unit, sizeof(r->unit));
	if (!r->unit[0])
		snprintf(r->unit, sizeof(r->unit), "%s", gf_avg_unit_by_name(name));
	r->blocks = attr_num(g, "blocks");
	r->n_eff = attr_num(g, "n_eff");
	r->drift = attr_num(g, "drift_z");
	H5Gclose(g);
	return 0;
}

static herr_t collect_other(hid_t avg, const char *name, const H5L_info_t *info, void *data)
{
	(void)info;
	return add_row(data, avg, name) < 0 ? -1 : 0;
}

int gfctl_summary(const char *path, FILE *out)
{
	if (access(path, R_OK) < 0) {
		fprintf(stderr, "granflowctl: cannot read %s: %s\n", path, strerror(errno));
		return 1;
	}
	H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
	if (H5Fis_hdf5(path) <= 0) {
		fprintf(stderr, "granflowctl: %s is not an HDF5 file\n", path);
		return 1;
	}
	hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
	if (f < 0) {
		fprintf(stderr, "granflowctl: cannot open %s as HDF5\n", path);
		return 1;
	}
	if (H5Lexists(f, "averages", H5P_DEFAULT) <= 0) {
		fprintf(stderr, "granflowctl: %s has no /averages group%s\n", path,
			H5Lexists(f, "granflow", H5P_DEFAULT) > 0
				? " (it is a snapshot: summary reads results.h5 in the state directory)"
				: " (summary reads a granflowd results.h5)");
		H5Fclose(f);
		return 1;
	}
	hid_t avg = H5Gopen2(f, "averages", H5P_DEFAULT);
	struct rows rs = { 0 };
	int rc = 0;
	/* the program's order first, then anything else the file holds */
	for (int i = 0; i < GF_AVG_COUNT && rc == 0; i++)
		rc = add_row(&rs, avg, gf_avg_name(i));
	if (rc == 0) {
		hsize_t idx = 0;
		if (H5Literate(avg, H5_INDEX_NAME, H5_ITER_INC, &idx, collect_other, &rs) < 0)
			rc = -ENOMEM;
	}
	if (rc < 0) {
		fprintf(stderr, "granflowctl: out of memory reading %s\n", path);
		free(rs.r);
		H5Gclose(avg);
		H5Fclose(f);
		return 1;
	}

	/* header: the run */
	char phase[64], verdict[1024];
	attr_str(avg, "phase", phase, sizeof(phase));
	attr_str(avg, "verdict", verdict, sizeof(verdict));
	double mc = attr_num(avg, "measured_collisions"), mt = attr_num(avg, "measured_time");
	double stationary = attr_num(avg, "stationary");
	if (H5Lexists(f, "parameters", H5P_DEFAULT) > 0) {
		hid_t p = H5Gopen2(f, "parameters", H5P_DEFAULT);
		double nu = attr_num(p, "area_fraction"), sigma = attr_num(p, "sigma");
		double n = 4 * nu / (M_PI * sigma * sigma);
		fprintf(out, "%s: N = %.0f, nu = %g, e = %g, shear rate = %g, t = %g, %.0f collisions\n",
			path, n, nu, attr_num(p, "restitution"), attr_num(p, "shear_rate"),
			attr_num(p, "time"), attr_num(p, "collisions"));
		H5Gclose(p);
	} else {
		fprintf(out, "%s\n", path);
	}
	fprintf(out, "phase %s; measured %.0f collisions over t = %g\n\n", phase[0] ? phase : "-", mc, mt);

	char *table = gf_table_format(rs.r, (int)rs.n);
	fputs(table ? table : "  (out of memory for the table)\n", out);
	free(table);
	double slow = attr_num(avg, "slow_tau_time");
	if (isfinite(slow))
		fprintf(out, "  slow shear mode (k = 2 pi/L): decay time %.3g 1/gamma (%.3g collisions per "
			"disk)%s\n", slow, attr_num(avg, "slow_tau_collisions"),
			attr_num(avg, "slow_trusted") == 1 ? "" : ", too short");
	fprintf(out, "\nstationary: %s\n", stationary == 1 ? "yes" : stationary == 0 ? "no" : "-");
	if (verdict[0])
		fprintf(out, "verdict: %s\n", verdict);
	free(rs.r);
	H5Gclose(avg);
	H5Fclose(f);
	return 0;
}
