/* test-results.c - gf_results_write: layout and values of results.h5 (synthetic and from a short run), and its error paths. */
#include "granflow/io.h"

#include <dirent.h>
#include <errno.h>
#include <hdf5.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../check.h"

#define NPTS 37

static const char scene_text[] =
	"name: usf-nu0.50-e0.70\n"
	"particles: {count: 1024, area_fraction: 0.5, init: random}\n"
	"collisions: {restitution: 0.7, tc_time: 1.0e-6}\n";

static uint64_t t_step[NPTS], g_step[NPTS];
static double t_time[NPTS], t_value[NPTS], g_time[NPTS], g_value[NPTS];

static void fill_series(gf_series *t, gf_series *g)
{
	int i;

	for (i = 0; i < NPTS; i++) {
		t_step[i] = g_step[i] = 400u * (uint64_t)(i + 1);
		t_time[i] = g_time[i] = 0.125 * (i + 1);
		t_value[i] = 2.385 + 0.001 * i;
		g_value[i] = 0.93 - 0.0005 * i;
	}
	*t = (gf_series){.n = NPTS, .cap = 64, .every = 400, .step = t_step,
			 .time = t_time, .value = t_value};
	*g = (gf_series){.n = NPTS, .cap = 64, .every = 400, .step = g_step,
			 .time = g_time, .value = g_value};
}

static void fill_report(gf_report *r, double t_mean)
{
	int i, k;

	memset(r, 0, sizeof *r);
	r->phase = GF_PHASE_DONE;
	r->collisions = 16384000;
	r->measured_collisions = 15360000;
	r->time = 1234.5;
	r->measured_time = 1157.25;
	r->tc_elastic = 17;
	for (i = 0; i < GF_AVG_COUNT; i++) {
		r->have[i] = i <= GF_AVG_THETA_AV; /* the DESIGN.md list */
		r->avg[i] = (gf_estimate){.mean = 0.5 + i, .err = 0.01 * (i + 1),
					  .blocks = 32 + i, .level = 2};
		r->drift_z[i] = -0.25 * i;
	}
	r->avg[GF_AVG_T].mean = t_mean;
	r->avg[GF_AVG_T].err = 0.0123;
	r->avg[GF_AVG_N1].mean = 0.0675;
	r->avg[GF_AVG_N1].err = 0.0042;
	r->stationary = 1;
	snprintf(r->verdict, sizeof r->verdict, "stationary: every drift below 4 errors");
	r->targets_met = 1;
	r->nrows = GF_ERVT_ROWS;
	for (k = 0; k < GF_ERVT_ROWS; k++) {
		r->rows[k].fraction = 1.0 / (double)(1 << (2 * (GF_ERVT_ROWS - 1 - k)));
		r->rows[k].collisions_per_disk = 15000.0 * r->rows[k].fraction;
		r->rows[k].sim_time = 1157.25 * r->rows[k].fraction;
		r->rows[k].wall_seconds = 60.5 * r->rows[k].fraction;
		for (i = 0; i < GF_AVG_COUNT; i++)
			r->rows[k].err[i] = k == 0 ? NAN : 0.01 * (i + 1) / (k + 1);
	}
}

static void fill_meta(gf_results_meta *m)
{
	*m = (gf_results_meta){
		.time = 1234.5,
		.collisions = 16384000,
		.sigma = 0.02493389,
		.box_length = 1.0,
		.shear_rate = 1.0,
		.restitution = 0.7,
		.area_fraction = 0.5,
		.le_offset = -0.125,
		.scene_text = scene_text,
		.program = "granflow",
		.version = GF_VERSION_STRING,
	};
}

/* ---------------------------------------------------------------- reading */

static int exists(hid_t f, const char *path)
{
	return H5Lexists(f, path, H5P_DEFAULT) > 0 && H5Oexists_by_name(f, path, H5P_DEFAULT) > 0;
}

static int has_attr(hid_t f, const char *obj, const char *name)
{
	return H5Aexists_by_name(f, obj, name, H5P_DEFAULT) > 0;
}

static void read_attr(hid_t f, const char *obj, const char *name, hid_t mem, void *buf)
{
	hid_t a = H5Aopen_by_name(f, obj, name, H5P_DEFAULT, H5P_DEFAULT);

	if (a < 0)
		fprintf(stderr, "missing attribute %s@%s\n", obj, name);
	CHECK(a >= 0);
	CHECK(H5Aread(a, mem, buf) >= 0);
	CHECK(H5Aclose(a) >= 0);
}

static double attr_double(hid_t f, const char *obj, const char *name)
{
	double v;

	read_attr(f, obj, name, H5T_NATIVE_DOUBLE, &v);
	return v;
}

static long long attr_ll(hid_t f, const char *obj, const char *name)
{
	long long v;

	read_attr(f, obj, name, H5T_NATIVE_LLONG, &v);
	return v;
}

/* Fixed-length string attribute (or scalar string dataset if name is NULL). */
static char *read_string(hid_t f, const char *obj, const char *name)
{
	hid_t o, t;
	size_t size;
	char *buf;

	if (name)
		o = H5Aopen_by_name(f, obj, name, H5P_DEFAULT, H5P_DEFAULT);
	else
		o = H5Dopen2(f, obj, H5P_DEFAULT);
	CHECK(o >= 0);
	t = name ? H5Aget_type(o) : H5Dget_type(o);
	CHECK(t >= 0);
	CHECK(H5Tget_class(t) == H5T_STRING);
	CHECK(H5Tis_variable_str(t) == 0);
	size = H5Tget_size(t);
	CHECK(size > 0);
	buf = calloc(1, size + 1);
	CHECK(buf);
	if (name)
		CHECK(H5Aread(o, t, buf) >= 0);
	else
		CHECK(H5Dread(o, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf) >= 0);
	CHECK(H5Tclose(t) >= 0);
	CHECK((name ? H5Aclose(o) : H5Dclose(o)) >= 0);
	return buf;
}

/* 1-D dataset length; -1 if not 1-D. */
static long long ds_len(hid_t f, const char *path)
{
	hid_t d = H5Dopen2(f, path, H5P_DEFAULT), s;
	hsize_t dim = 0;
	int rank;

	if (d < 0)
		fprintf(stderr, "missing dataset %s\n", path);
	CHECK(d >= 0);
	s = H5Dget_space(d);
	CHECK(s >= 0);
	rank = H5Sget_simple_extent_ndims(s);
	if (rank == 1)
		CHECK(H5Sget_simple_extent_dims(s, &dim, NULL) == 1);
	CHECK(H5Sclose(s) >= 0);
	CHECK(H5Dclose(d) >= 0);
	return rank == 1 ? (long long)dim : -1;
}

static void read_ds(hid_t f, const char *path, hid_t mem, void *buf)
{
	hid_t d = H5Dopen2(f, path, H5P_DEFAULT);

	CHECK(d >= 0);
	CHECK(H5Dread(d, mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf) >= 0);
	CHECK(H5Dclose(d) >= 0);
}

/* Class and size of a dataset's stored type. */
static void ds_type(hid_t f, const char *path, H5T_class_t *cls, size_t *size, H5T_sign_t *sign)
{
	hid_t d = H5Dopen2(f, path, H5P_DEFAULT), t;

	CHECK(d >= 0);
	t = H5Dget_type(d);
	CHECK(t >= 0);
	*cls = H5Tget_class(t);
	*size = H5Tget_size(t);
	*sign = *cls == H5T_INTEGER ? H5Tget_sign(t) : H5T_SGN_ERROR;
	CHECK(H5Tclose(t) >= 0);
	CHECK(H5Dclose(d) >= 0);
}

static hid_t open_file(const char *path)
{
	hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);

	CHECK(f >= 0);
	return f;
}

/* Number of directory entries other than . and .. */
static int dir_entries(const char *dir)
{
	DIR *d = opendir(dir);
	struct dirent *e;
	int n = 0;

	CHECK(d);
	while ((e = readdir(d)))
		if (strcmp(e->d_name, ".") && strcmp(e->d_name, ".."))
			n++;
	closedir(d);
	return n;
}

/* ------------------------------------------------------------------ tests */

static void check_layout(const char *path, const gf_report *rep)
{
	static const char *const pnames[] = {"time", "collisions", "sigma", "box_length",
		"shear_rate", "restitution", "area_fraction", "le_offset"};
	static const char *const anames[] = {"stationary", "verdict", "targets_met",
		"measured_collisions", "measured_time", "tc_elastic"};
	static const char *const enames[] = {"fraction", "collisions_per_disk", "sim_time",
		"wall_seconds"};
	static const char *const sets[] = {"step", "time", "value"};
	char p[256], *s;
	int version[2] = {0, 0}, i, k;
	double d[NPTS];
	long long st[NPTS];
	H5T_class_t cls;
	H5T_sign_t sign;
	size_t size;
	hid_t f = open_file(path);

	/* /h5md */
	CHECK(exists(f, "/h5md"));
	CHECK(exists(f, "/h5md/creator"));
	CHECK(exists(f, "/h5md/author"));
	read_attr(f, "/h5md", "version", H5T_NATIVE_INT, version);
	CHECK(version[0] == 1 && version[1] == 1);
	s = read_string(f, "/h5md/creator", "name");
	CHECK(strcmp(s, "granflow") == 0);
	free(s);
	s = read_string(f, "/h5md/creator", "version");
	CHECK(strcmp(s, GF_VERSION_STRING) == 0);
	free(s);
	s = read_string(f, "/h5md/author", "name");
	CHECK(strlen(s) > 0);
	free(s);

	/* /parameters */
	for (i = 0; i < (int)(sizeof pnames / sizeof pnames[0]); i++)
		CHECK(has_attr(f, "/parameters", pnames[i]));
	CHECK(attr_double(f, "/parameters", "time") == 1234.5);
	CHECK(attr_ll(f, "/parameters", "collisions") == 16384000);
	CHECK(attr_double(f, "/parameters", "sigma") == 0.02493389);
	CHECK(attr_double(f, "/parameters", "box_length") == 1.0);
	CHECK(attr_double(f, "/parameters", "shear_rate") == 1.0);
	CHECK(attr_double(f, "/parameters", "restitution") == 0.7);
	CHECK(attr_double(f, "/parameters", "area_fraction") == 0.5);
	CHECK(attr_double(f, "/parameters", "le_offset") == -0.125);
	s = read_string(f, "/parameters/scene", NULL);
	CHECK(strcmp(s, scene_text) == 0);
	free(s);

	/* /observables */
	for (k = 0; k < 2; k++) {
		const char *obs = k ? "gamma_cal" : "T";

		for (i = 0; i < 3; i++) {
			snprintf(p, sizeof p, "/observables/%s/%s", obs, sets[i]);
			CHECK(ds_len(f, p) == NPTS);
		}
		snprintf(p, sizeof p, "/observables/%s/step", obs);
		ds_type(f, p, &cls, &size, &sign);
		CHECK(cls == H5T_INTEGER && size == 8 && sign == H5T_SGN_2);
		read_ds(f, p, H5T_NATIVE_LLONG, st);
		CHECK(st[0] == 400 && st[NPTS - 1] == 400LL * NPTS);
		snprintf(p, sizeof p, "/observables/%s/time", obs);
		ds_type(f, p, &cls, &size, &sign);
		CHECK(cls == H5T_FLOAT && size == 8);
		read_ds(f, p, H5T_NATIVE_DOUBLE, d);
		CHECK(d[NPTS - 1] == 0.125 * NPTS);
		snprintf(p, sizeof p, "/observables/%s/value", obs);
		read_ds(f, p, H5T_NATIVE_DOUBLE, d);
		CHECK(d[NPTS - 1] == (k ? g_value : t_value)[NPTS - 1]);
	}

	/* /averages */
	for (i = 0; i < (int)(sizeof anames / sizeof anames[0]); i++)
		CHECK(has_attr(f, "/averages", anames[i]));
	CHECK(attr_ll(f, "/averages", "stationary") == 1);
	CHECK(attr_ll(f, "/averages", "targets_met") == 1);
	CHECK(attr_ll(f, "/averages", "measured_collisions") == 15360000);
	CHECK(attr_ll(f, "/averages", "tc_elastic") == 17);
	CHECK(attr_double(f, "/averages", "measured_time") == 1157.25);
	s = read_string(f, "/averages", "verdict");
	CHECK(strcmp(s, rep->verdict) == 0);
	free(s);
	for (i = 0; i < GF_AVG_COUNT; i++) {
		CHECK(gf_avg_name(i) != NULL);
		snprintf(p, sizeof p, "/averages/%s", gf_avg_name(i));
		CHECK(exists(f, p) == rep->have[i]);
		if (!rep->have[i])
			continue;
		CHECK(attr_double(f, p, "mean") == rep->avg[i].mean);
		CHECK(attr_double(f, p, "stderr") == rep->avg[i].err);
		CHECK(attr_ll(f, p, "blocks") == rep->avg[i].blocks);
		CHECK(attr_double(f, p, "drift_z") == rep->drift_z[i]);
	}
	snprintf(p, sizeof p, "/averages/%s", gf_avg_name(GF_AVG_T));
	CHECK(attr_double(f, p, "mean") == rep->avg[GF_AVG_T].mean);
	CHECK(attr_double(f, p, "stderr") == 0.0123);
	snprintf(p, sizeof p, "/averages/%s", gf_avg_name(GF_AVG_N1));
	CHECK(attr_double(f, p, "mean") == 0.0675);
	CHECK(attr_double(f, p, "stderr") == 0.0042);

	/* /error_vs_runtime */
	for (i = 0; i < (int)(sizeof enames / sizeof enames[0]); i++) {
		snprintf(p, sizeof p, "/error_vs_runtime/%s", enames[i]);
		CHECK(ds_len(f, p) == rep->nrows);
	}
	read_ds(f, "/error_vs_runtime/fraction", H5T_NATIVE_DOUBLE, d);
	CHECK(d[0] == 1.0 / 256 && d[GF_ERVT_ROWS - 1] == 1.0);
	read_ds(f, "/error_vs_runtime/wall_seconds", H5T_NATIVE_DOUBLE, d);
	CHECK(d[GF_ERVT_ROWS - 1] == 60.5);
	for (i = 0; i < GF_AVG_COUNT; i++) {
		snprintf(p, sizeof p, "/error_vs_runtime/%s", gf_avg_name(i));
		CHECK(exists(f, p) == rep->have[i]);
		if (!rep->have[i])
			continue;
		CHECK(ds_len(f, p) == rep->nrows);
		read_ds(f, p, H5T_NATIVE_DOUBLE, d);
		CHECK(isnan(d[0]));
		CHECK(d[GF_ERVT_ROWS - 1] == rep->rows[GF_ERVT_ROWS - 1].err[i]);
	}
	CHECK(H5Fclose(f) >= 0);
}

/* Read a 1-D double dataset of n points into a fresh buffer. */
static double *ds_doubles(hid_t f, const char *path, long long n)
{
	double *v = malloc(sizeof(double) * (size_t)(n > 0 ? n : 1));

	CHECK(v);
	CHECK(ds_len(f, path) == n);
	read_ds(f, path, H5T_NATIVE_DOUBLE, v);
	return v;
}

/* Equal as doubles, NaN equal to NaN (the file holds the run's values bit for bit). */
static int same(double a, double b)
{
	return (isnan(a) && isnan(b)) || a == b;
}

/* A short real run with every observable: the binned observables, profiles,
 * crystal series and status in the file equal what the run reports; a run
 * without them writes none of those groups. */
/* The unit attribute of dataset or group path equals want. */
static void check_unit(hid_t f, const char *path, const char *want)
{
	char *u = read_string(f, path, "unit");
	CHECKF(!strcmp(u, want), "%s@unit is '%s', want '%s'", path, u, want);
	free(u);
}

/* The series store: a final results.h5 copies the store's points (more than
 * one copy chunk of 2^18) bit for bit; a live one reads the store's raw files. */
static void check_store(const char *dir)
{
	char path[700], live[700], store[700], err[1024];
	const gf_series *series[GF_SERIES_COUNT];
	gf_series *full = NULL;
	gf_results_meta meta;
	gf_store *st = NULL;
	gf_report rep;
	gf_scene sc;
	gf_run *run;
	hid_t f;

	snprintf(path, sizeof path, "%s/final.h5", dir);
	snprintf(live, sizeof live, "%s/live.h5", dir);
	snprintf(store, sizeof store, "%s/series.h5", dir);
	gf_scene_defaults(&sc);
	sc.count = 64;
	sc.area_fraction = 0.3;
	sc.equilibrate = 10;
	sc.measure = 0;
	sc.series_every = 1;
	sc.observables = GF_OBS_TEMPERATURE | GF_OBS_STRESS;
	CHECK(gf_run_new(&sc, &run, err, sizeof err) == 0);
	CHECKF(gf_store_open(dir, run, &st, NULL, 0, err, sizeof err) == 0, "%s", err);
	while (gf_engine_collisions(gf_run_engine(run)) < 300000) {
		CHECK(gf_run_step(run, 50000, 0.0) == 0);
		CHECKF(gf_store_append(st, run, 0, err, sizeof err) == 0, "%s", err);
	}
	CHECKF(gf_store_append(st, run, 1, err, sizeof err) == 0, "%s", err);
	CHECK(gf_store_series(st, run, GF_SERIES_T, &full, err, sizeof err) == 0 && full);
	CHECKF(full->n > 262144, "only %lld points", (long long)full->n);
	gf_run_report(run, &rep);
	fill_meta(&meta);
	meta.series_store = store;
	for (int k = 0; k < GF_SERIES_COUNT; k++)
		series[k] = gf_run_series(run, k);
	CHECKF(gf_results_write(path, &meta, &rep, series, run, err, sizeof err) == 0, "%s", err);
	meta.series_link = 1;
	CHECKF(gf_results_write(live, &meta, &rep, series, run, err, sizeof err) == 0, "%s", err);

	f = open_file(path);
	H5L_info_t li;
	CHECK(H5Lget_info(f, "/observables/T", &li, H5P_DEFAULT) >= 0 && li.type == H5L_TYPE_HARD);
	CHECK(ds_len(f, "/observables/T/value") == full->n);
	double *v = ds_doubles(f, "/observables/T/value", full->n);
	double *t = ds_doubles(f, "/observables/T/time", full->n);
	long long *stp = malloc(sizeof(*stp) * (size_t)full->n);
	CHECK(stp);
	read_ds(f, "/observables/T/step", H5T_NATIVE_LLONG, stp);
	for (int64_t i = 0; i < full->n; i++)
		CHECK(same(v[i], full->value[i]) && same(t[i], full->time[i]) &&
		      (uint64_t)stp[i] == full->step[i]);
	check_unit(f, "/observables/T/value", "sigma^2 gamma^2");
	check_unit(f, "/observables/T/time", "1/gamma");
	CHECK(attr_ll(f, "/observables/T", "every") == 1);
	CHECK(!exists(f, "/observables/gamma_cal"));
	CHECK(H5Fclose(f) >= 0);
	free(v);
	free(t);
	free(stp);

	/* the live file's series are datasets over the store's raw files, named
	 * absolutely: read from another working directory, bit for bit */
	char cwd[4096];
	CHECK(getcwd(cwd, sizeof cwd) != NULL && chdir("/") == 0);
	f = open_file(live);
	CHECK(H5Lget_info(f, "/observables/T", &li, H5P_DEFAULT) >= 0 && li.type == H5L_TYPE_HARD);
	CHECK(ds_len(f, "/observables/T/value") == full->n);
	v = ds_doubles(f, "/observables/T/value", full->n);
	for (int64_t i = 0; i < full->n; i++)
		CHECK(same(v[i], full->value[i]));
	check_unit(f, "/observables/T/value", "sigma^2 gamma^2");
	CHECK(attr_ll(f, "/observables/T", "every") == 1);
	free(v);
	CHECK(H5Fclose(f) >= 0);
	CHECK(chdir(cwd) == 0);
	gf_store_series_free(full);
	gf_store_close(st);
	gf_run_free(run);
	CHECK(unlink(path) == 0 && unlink(live) == 0 && unlink(store) == 0);
	/* a store that keeps its columns as raw files beside series.h5 */
	char raw[800];
	snprintf(raw, sizeof raw, "%s/series.d", dir);
	DIR *dp = opendir(raw);
	if (dp) {
		struct dirent *de;
		char fp[1200];
		while ((de = readdir(dp)))
			if (de->d_name[0] != '.') {
				snprintf(fp, sizeof fp, "%s/%s", raw, de->d_name);
				CHECK(unlink(fp) == 0);
			}
		closedir(dp);
		CHECK(rmdir(raw) == 0);
	}
}

static void check_run(const char *dir)
{
	static const char *const snames[5] = {"crystal_state", "crystalline_fraction",
		"band_centre", "band_width", "psi6"};
	char path[700], p[256], err[1024];
	const gf_series *series[GF_SERIES_COUNT];
	gf_results_meta meta;
	gf_report rep;
	gf_scene sc;
	gf_run *run;
	hid_t f;

	snprintf(path, sizeof path, "%s/run.h5", dir);
	gf_scene_defaults(&sc);
	sc.count = 256;
	sc.area_fraction = 0.8;
	sc.restitution = 0.9;
	sc.equilibrate = 10;
	sc.measure = 60;
	sc.observables = GF_OBS_TEMPERATURE | GF_OBS_SHEAR_RATE | GF_OBS_STRESS |
			 GF_OBS_PAIR_DISTRIBUTION | GF_OBS_COLLISION_ANGLES | GF_OBS_CRYSTAL;
	sc.gr_bins = 150;
	sc.angle_bins = 36;
	sc.profile_bins = 16;
	CHECK(gf_run_new(&sc, &run, err, sizeof err) == 0);
	while (gf_run_phase(run) <= GF_PHASE_MEASURING)
		CHECK(gf_run_step(run, 100000, 0.0) == 0);
	gf_run_report(run, &rep);
	fill_meta(&meta);
	for (int k = 0; k < GF_SERIES_COUNT; k++)
		series[k] = gf_run_series(run, k);
	err[0] = '\0';
	if (gf_results_write(path, &meta, &rep, series, run, err, sizeof err) != 0)
		fprintf(stderr, "gf_results_write: %s\n", err);
	CHECK(access(path, F_OK) == 0);

	f = open_file(path);
	/* g(r) */
	{
		int nb = gf_run_hist_bins(run, GF_HIST_GR);
		double x[150], v[150], e[150], *fx, *fv, *fe;
		CHECK(nb == 150 && gf_run_hist(run, GF_HIST_GR, x, v, e) == 0);
		fx = ds_doubles(f, "/observables/g_r/r", nb);
		fv = ds_doubles(f, "/observables/g_r/value", nb);
		fe = ds_doubles(f, "/observables/g_r/stderr", nb);
		for (int b = 0; b < nb; b++)
			CHECK(same(fx[b], x[b]) && same(fv[b], v[b]) && same(fe[b], e[b]));
		CHECK(fabs(fx[0] - 0.5 * sc.gr_rmax / nb) < 1e-15); /* bin centres in sigma */
		CHECK(fv[0] == 0.0 && fv[nb - 1] > 0.5);                /* no overlaps; g -> ~1 */
		check_unit(f, "/observables/g_r/r", "sigma");
		int finite = 0;
		for (int b = 0; b < nb; b++)
			finite += isfinite(e[b]) != 0;
		char *status = read_string(f, "/observables/g_r/stderr", "stderr_status");
		CHECK(!strcmp(status, finite ? "ok" : "too short"));
		CHECK(attr_ll(f, "/observables/g_r/stderr", "trusted_bins") == finite);
		free(status);
		check_unit(f, "/averages/T", "sigma^2 gamma^2");
		check_unit(f, "/averages/theta_av", "degree");
		check_unit(f, "/error_vs_runtime/wall_seconds", "s");
		CHECK(has_attr(f, "/averages", "slow_tau_time") && has_attr(f, "/averages", "slow_trusted"));
		free(fx);
		free(fv);
		free(fe);
	}
	/* C(theta) and the theory */
	{
		int nb = gf_run_hist_bins(run, GF_HIST_CTHETA);
		double x[36], v[36], e[36], th[36], *fx, *fv, *fe, *ft, sum = 0, tsum = 0;
		CHECK(nb == 36 && gf_run_hist(run, GF_HIST_CTHETA, x, v, e) == 0);
		CHECK(gf_run_hist(run, GF_HIST_CTHETA_THEORY, x, th, e) == 0);
		CHECK(gf_run_hist(run, GF_HIST_CTHETA, x, v, e) == 0);
		fx = ds_doubles(f, "/observables/C_theta/theta", nb);
		fv = ds_doubles(f, "/observables/C_theta/value", nb);
		fe = ds_doubles(f, "/observables/C_theta/stderr", nb);
		ft = ds_doubles(f, "/observables/C_theta/theory", nb);
		for (int b = 0; b < nb; b++) {
			CHECK(same(fx[b], x[b]) && same(fv[b], v[b]) && same(fe[b], e[b]) &&
			      same(ft[b], th[b]));
			sum += fv[b] * M_PI / nb;
			tsum += ft[b] * M_PI / nb;
		}
		CHECK(fabs(fx[nb - 1] - (nb - 0.5) * M_PI / nb) < 1e-15); /* radians, bin centres */
		CHECK(fabs(sum - 1) < 1e-9 && fabs(tsum - 1) < 1e-12);
		free(fx);
		free(fv);
		free(fe);
		free(ft);
	}
	/* profiles */
	{
		static const char *const pn[6] = {"y", "density", "u", "shear", "T",
			"crystalline_fraction"};
		double col[6][16], *fc, dens = 0;
		CHECK(gf_run_profiles(run, col[0], col[1], col[2], col[3], col[4], col[5]) == 0);
		for (int q = 0; q < 6; q++) {
			snprintf(p, sizeof p, "/observables/profiles/%s", pn[q]);
			fc = ds_doubles(f, p, 16);
			for (int b = 0; b < 16; b++)
				CHECK(same(fc[b], col[q][b]));
			free(fc);
		}
		for (int b = 0; b < 16; b++)
			dens += col[1][b] / 16;
		CHECK(fabs(dens - 0.8) < 1e-9 && fabs(col[0][0] + 0.5 - 0.5 / 16) < 1e-15);
	}
	/* crystal series: H5MD time-dependent elements */
	for (int k = 0; k < 5; k++) {
		const gf_series *sr = gf_run_series(run, GF_SERIES_CRYSTAL_STATE + k);
		long long st[4096];
		H5T_class_t cls;
		H5T_sign_t sign;
		size_t size;
		double *fv;
		CHECK(sr && sr->n > 10 && sr->n <= 4096);
		snprintf(p, sizeof p, "/observables/%s/step", snames[k]);
		CHECK(ds_len(f, p) == sr->n);
		ds_type(f, p, &cls, &size, &sign);
		CHECK(cls == H5T_INTEGER && size == 8 && sign == H5T_SGN_2);
		read_ds(f, p, H5T_NATIVE_LLONG, st);
		snprintf(p, sizeof p, "/observables/%s/time", snames[k]);
		fv = ds_doubles(f, p, sr->n);
		for (int64_t i = 0; i < sr->n; i++)
			CHECK((uint64_t)st[i] == sr->step[i] && fv[i] == sr->time[i]);
		free(fv);
		snprintf(p, sizeof p, "/observables/%s/value", snames[k]);
		fv = ds_doubles(f, p, sr->n);
		for (int64_t i = 0; i < sr->n; i++)
			CHECK(same(fv[i], sr->value[i]));
		free(fv);
		snprintf(p, sizeof p, "/observables/%s", snames[k]);
		CHECK(attr_ll(f, p, "every") == sr->every);
	}
	/* the latest status */
	{
		gf_crystal_report c;
		char *state;
		CHECK(gf_run_crystal(run, &c) == 0);
		state = read_string(f, "/observables/crystal", "state");
		CHECK(strcmp(state, gf_crystal_state_name(c.state)) == 0);
		free(state);
		CHECK(same(attr_double(f, "/observables/crystal", "since"), c.since));
		CHECK(same(attr_double(f, "/observables/crystal", "time"), c.time));
		CHECK(same(attr_double(f, "/observables/crystal", "fraction"), c.fraction));
		CHECK(same(attr_double(f, "/observables/crystal", "psi6"), c.psi6));
		CHECK(same(attr_double(f, "/observables/crystal", "centre"), c.centre));
		CHECK(same(attr_double(f, "/observables/crystal", "width"), c.width));
		CHECK(same(attr_double(f, "/observables/crystal", "orientation"), c.orientation));
		CHECK(same(attr_double(f, "/observables/crystal", "band_area_fraction"), c.band_area_fraction));
		CHECK(same(attr_double(f, "/observables/crystal", "plug_velocity"), c.plug_velocity));
		CHECK(same(attr_double(f, "/observables/crystal", "onset"), c.onset));
		printf("run N=256 nu=0.8: crystal %s since t = %.3f, fraction %.3f, %lld status samples\n",
		       gf_crystal_state_name(c.state), c.since, c.fraction,
		       (long long)gf_run_series(run, GF_SERIES_CRYSTAL_STATE)->n);
	}
	CHECK(H5Fclose(f) >= 0);
	gf_run_free(run);

	/* Without pair_distribution, collision_angles and crystal: none of it. */
	sc.observables = GF_OBS_TEMPERATURE | GF_OBS_STRESS;
	sc.measure = 10;
	CHECK(gf_run_new(&sc, &run, err, sizeof err) == 0);
	while (gf_run_phase(run) <= GF_PHASE_MEASURING)
		CHECK(gf_run_step(run, 100000, 0.0) == 0);
	gf_run_report(run, &rep);
	for (int k = 0; k < GF_SERIES_COUNT; k++)
		series[k] = gf_run_series(run, k);
	CHECK(gf_results_write(path, &meta, &rep, series, run, err, sizeof err) == 0);
	f = open_file(path);
	CHECK(exists(f, "/observables/T"));
	CHECK(!exists(f, "/observables/g_r") && !exists(f, "/observables/C_theta") &&
	      !exists(f, "/observables/profiles") && !exists(f, "/observables/crystal") &&
	      !exists(f, "/observables/crystal_state") && !exists(f, "/observables/psi6"));
	CHECK(H5Fclose(f) >= 0);
	gf_run_free(run);

	/* Before measuring: the crystal status is there (sampled from the
	 * start), the measured averages of g(r), C(theta) and profiles not. */
	sc.observables = GF_OBS_PAIR_DISTRIBUTION | GF_OBS_COLLISION_ANGLES | GF_OBS_CRYSTAL;
	sc.equilibrate = 20;
	CHECK(gf_run_new(&sc, &run, err, sizeof err) == 0);
	CHECK(gf_run_step(run, 256 * 5, 0.0) == 0 && gf_run_phase(run) == GF_PHASE_EQUILIBRATING);
	gf_run_report(run, &rep);
	for (int k = 0; k < GF_SERIES_COUNT; k++)
		series[k] = gf_run_series(run, k);
	CHECK(gf_results_write(path, &meta, &rep, series, run, err, sizeof err) == 0);
	f = open_file(path);
	CHECK(!exists(f, "/observables/g_r") && !exists(f, "/observables/C_theta") &&
	      !exists(f, "/observables/profiles"));
	CHECK(exists(f, "/observables/crystal") && exists(f, "/observables/crystal_state/value"));
	CHECK(H5Fclose(f) >= 0);
	gf_run_free(run);
	CHECK(unlink(path) == 0);
	CHECK(H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL) == 0);
}

int main(void)
{
	const char *tmpdir = getenv("TMPDIR");
	char dir[512], path[600], bad[700], err[1024];
	gf_series t, g, broken;
	const gf_series *series[GF_SERIES_COUNT];
	gf_results_meta meta;
	gf_report rep;
	hid_t f;
	int r;

	H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
	snprintf(dir, sizeof dir, "%s/test-results-XXXXXX", tmpdir && *tmpdir ? tmpdir : "/tmp");
	CHECK(mkdtemp(dir) != NULL);
	snprintf(path, sizeof path, "%s/results.h5", dir);

	fill_series(&t, &g);
	fill_report(&rep, 2.385);
	fill_meta(&meta);
	for (int k = 0; k < GF_SERIES_COUNT; k++)
		series[k] = NULL;
	series[GF_SERIES_T] = &t;
	series[GF_SERIES_GAMMA_CAL] = &g;

	/* Full write and read-back. */
	err[0] = '\0';
	r = gf_results_write(path, &meta, &rep, series, NULL, err, sizeof err);
	if (r < 0)
		fprintf(stderr, "gf_results_write: %s\n", err);
	CHECK(r == 0);
	CHECK(dir_entries(dir) == 1);
	check_layout(path, &rep);

	/* Nonexistent directory: error naming the path, nothing created. */
	snprintf(bad, sizeof bad, "%s/no-such-dir/results.h5", dir);
	err[0] = '\0';
	r = gf_results_write(bad, &meta, &rep, series, NULL, err, sizeof err);
	CHECK(r == -ENOENT);
	CHECK(strstr(err, bad) != NULL);
	CHECK(dir_entries(dir) == 1);
	CHECK(H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL) == 0);

	/* A failure after the temporary file exists (a series claiming data it
	 * lacks) leaves the previous file untouched and no temporary behind. */
	broken = t;
	broken.value = NULL;
	series[GF_SERIES_T] = &broken;
	fill_report(&rep, 3.5);
	err[0] = '\0';
	r = gf_results_write(path, &meta, &rep, series, NULL, err, sizeof err);
	CHECK(r == -EINVAL);
	CHECK(strstr(err, path) != NULL);
	CHECK(strstr(err, "series 'T'") != NULL);
	CHECK(dir_entries(dir) == 1);
	CHECK(H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL) == 0);
	fill_report(&rep, 2.385);
	check_layout(path, &rep);

	/* Too many error-table rows: refused the same way. */
	series[GF_SERIES_T] = &t;
	fill_report(&rep, 3.5);
	rep.nrows = GF_ERVT_ROWS + 1;
	r = gf_results_write(path, &meta, &rep, series, NULL, err, sizeof err);
	CHECK(r == -EINVAL);
	CHECK(dir_entries(dir) == 1);
	CHECK(H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL) == 0);
	fill_report(&rep, 2.385);
	check_layout(path, &rep);

	/* A successful write replaces the file; absent series are not written,
	 * an empty one is written with zero rows. */
	fill_report(&rep, 3.5);
	rep.have[GF_AVG_THETA_AV] = 0;
	rep.nrows = 0;
	t.n = 0;
	series[GF_SERIES_GAMMA_CAL] = NULL;
	r = gf_results_write(path, &meta, &rep, series, NULL, err, sizeof err);
	if (r < 0)
		fprintf(stderr, "gf_results_write: %s\n", err);
	CHECK(r == 0);
	CHECK(dir_entries(dir) == 1);
	f = open_file(path);
	snprintf(bad, sizeof bad, "/averages/%s", gf_avg_name(GF_AVG_T));
	CHECK(attr_double(f, bad, "mean") == 3.5);
	snprintf(bad, sizeof bad, "/averages/%s", gf_avg_name(GF_AVG_THETA_AV));
	CHECK(!exists(f, bad));
	CHECK(ds_len(f, "/observables/T/value") == 0);
	CHECK(ds_len(f, "/observables/T/step") == 0);
	CHECK(exists(f, "/observables"));
	CHECK(!exists(f, "/observables/gamma_cal"));
	CHECK(ds_len(f, "/error_vs_runtime/fraction") == 0);
	CHECK(H5Fclose(f) >= 0);

	/* Missing arguments. */
	CHECK(gf_results_write(path, NULL, &rep, series, NULL, err, sizeof err) == -EINVAL);
	CHECK(gf_results_write(NULL, &meta, &rep, series, NULL, err, sizeof err) == -EINVAL);

	check_run(dir);
	check_store(dir);

	CHECK(unlink(path) == 0);
	CHECK(rmdir(dir) == 0);
	printf("test-results: ok\n");
	return 0;
}
