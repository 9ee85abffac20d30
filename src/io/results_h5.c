/* results_h5.c - writes results.h5 (H5MD 1.1 where it has a place, granflow groups for the rest).
 *
 * Layout (documented in README.md, "Files"):
 *   /h5md              version = [1, 1]; creator {name, version}; author {name}
 *   /parameters        time, collisions, sigma, box_length, shear_rate,
 *                      restitution, area_fraction, le_offset, run_id, parent_*,
 *                      cpu_seconds (the daemon's, over the run's lives); dataset scene
 *   /observables/T, /observables/gamma_cal, and with `crystal`
 *   /observables/crystal_state, crystalline_fraction, band_centre,
 *   band_width, psi6
 *                      H5MD time-dependent elements: step, time, value
 *   /observables/g_r   r (sigma), value, stderr          (pair_distribution)
 *   /observables/C_theta theta (rad), value, stderr, theory (collision_angles)
 *   /observables/profiles y, density, u, shear, T, crystalline_fraction (crystal)
 *   /observables/crystal attributes state, since, time, fraction, psi6,
 *                      centre, width, orientation, band_area_fraction,
 *                      plug_velocity, onset: the latest status (crystal)
 *                      (these four only when a run is given and has data)
 *   /averages          phase, stationary, verdict, targets_met, stop_reason, stopped, measured_collisions,
 *                      measured_time, tc_elastic
 *   /averages/<name>   mean, stderr, blocks, drift_z
 *   /error_vs_runtime  fraction, collisions_per_disk, sim_time, wall_seconds,
 *                      and one stderr column per measured average
 */
#include "granflow/io.h"
#include "h5util.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <unistd.h>

typedef struct results_ctx {
	const gf_results_meta *meta;
	const gf_report *report;
	const gf_series *const *series;
	const gf_run *run;       /* NULL: no binned observables */
} results_ctx;


static char run_id[64];

void gf_io_set_run_id(const char *id)
{
	snprintf(run_id, sizeof run_id, "%s", id ? id : "");
}

const char *gf_io_run_id(void)
{
	return run_id;
}

/* The run's CPU seconds before this process (gf_io_set_cpu_base); < 0: not
 * recorded (programs other than the daemon, the tests).  spent_base: those
 * of every life in the state directory before this process
 * (gf_io_set_cpu_spent_base), < 0 or below cpu_base: cpu_base. */
static double cpu_base = -1.0, spent_base = -1.0;

void gf_io_set_cpu_base(double seconds)
{
	cpu_base = seconds >= 0 && isfinite(seconds) ? seconds : -1.0;
	spent_base = -1.0;
}

void gf_io_set_cpu_spent_base(double seconds)
{
	spent_base = seconds >= 0 && isfinite(seconds) ? seconds : -1.0;
}

/* base + this process's user + system CPU seconds; NAN without a base. */
static double cpu_from(double base)
{
	struct rusage ru;
	if (cpu_base < 0 || getrusage(RUSAGE_SELF, &ru) < 0)
		return NAN;
	return base + (double)ru.ru_utime.tv_sec + 1e-6 * (double)ru.ru_utime.tv_usec +
	       (double)ru.ru_stime.tv_sec + 1e-6 * (double)ru.ru_stime.tv_usec;
}

double gf_io_cpu_seconds(void)
{
	return cpu_from(cpu_base);
}

double gf_io_cpu_spent(void)
{
	return cpu_from(spent_base > cpu_base ? spent_base : cpu_base);
}

int h5u_write_cpu_seconds(hid_t g, char *err, size_t errlen)
{
	double s = gf_io_cpu_seconds(), all = gf_io_cpu_spent();
	if (isnan(s))
		return 0;
	int r = h5u_attr_double(g, "cpu_seconds", s, err, errlen);
	return r < 0 ? r : h5u_attr_double(g, "cpu_seconds_spent", all, err, errlen);
}

static gf_io_parent parent;

void gf_io_set_parent(const gf_io_parent *p)
{
	if (p)
		parent = *p;
	else
		memset(&parent, 0, sizeof parent);
}

const gf_io_parent *gf_io_get_parent(void)
{
	return parent.file[0] ? &parent : NULL;
}

int h5u_write_parent(hid_t g, char *err, size_t errlen)
{
	const gf_io_parent *p = gf_io_get_parent();
	int r = 0;
	if (!p)
		return 0;
	if ((r = h5u_attr_string(g, "parent_file", p->file, err, errlen)) == 0 &&
	    (r = h5u_attr_string(g, "parent_run_id", p->run_id, err, errlen)) == 0)
		r = h5u_attr_uint64(g, "parent_collisions", p->collisions, err, errlen);
	return r;
}

/* /parameters: the shared attributes, plus the resolved scene as a dataset
 * (the scene text may outgrow the 64 KiB an attribute can hold in the 1.8
 * file format). */
static int write_parameters(hid_t file, const gf_results_meta *m, char *err, size_t errlen)
{
	hid_t g = h5u_write_parameters(file, m, err, errlen);
	if (g < 0)
		return (int)g;
	int r = h5u_dataset_string(g, "scene", m->scene_text, err, errlen);
	if (r == 0 && *gf_io_run_id())
		r = h5u_attr_string(g, "run_id", gf_io_run_id(), err, errlen);
	if (r == 0)
		r = h5u_write_parent(g, err, errlen);
	if (r == 0)
		r = h5u_write_cpu_seconds(g, err, errlen);
	H5Gclose(g);
	return r;
}

/* One H5MD time-dependent element: group name with step, time, value. */
static int write_series(hid_t obs, const char *name, const gf_series *s, const char *unit,
			char *err, size_t errlen)
{
	size_t n;
	hid_t g;
	int r;

	if (s->n < 0 || (s->n > 0 && (!s->step || !s->time || !s->value))) {
		snprintf(err, errlen, "series '%s' has %lld points but no data", name,
			 (long long)s->n);
		return -EINVAL;
	}
	n = (size_t)s->n;
	g = h5u_group(obs, name, err, errlen);
	if (g < 0)
		return (int)g;
	if ((r = h5u_dataset_uint64_as_int64(g, "step", s->step, n, err, errlen)) < 0 ||
	    (r = h5u_dataset_double(g, "time", s->time, n, err, errlen)) < 0 ||
	    (r = h5u_dataset_double(g, "value", s->value, n, err, errlen)) < 0 ||
	    (r = h5u_dataset_unit(g, "time", "1/gamma", err, errlen)) < 0 ||
	    (r = h5u_dataset_unit(g, "value", unit, err, errlen)) < 0)
		goto close_group;
	/* granflow extra: collisions between stored points at the end. */
	r = h5u_attr_int64(g, "every", s->every, err, errlen);
close_group:
	H5Gclose(g);
	return r;
}

/* Group name in obs holding n-point columns: names[k] from cols[k]. */
static int write_columns(hid_t obs, const char *name, size_t n, int ncols,
			 const char *const *names, const char *const *units, double *const *cols,
			 char *err, size_t errlen)
{
	hid_t g;
	int r = 0;

	g = h5u_group(obs, name, err, errlen);
	if (g < 0)
		return (int)g;
	for (int k = 0; k < ncols && r == 0; k++)
		if ((r = h5u_dataset_double(g, names[k], cols[k], n, err, errlen)) == 0)
			r = h5u_dataset_unit(g, names[k], units[k], err, errlen);
	H5Gclose(g);
	return r;
}

/* Issue 9: like the averages' stderr_status, the per-bin errors of a
 * histogram say "too short" when no bin has a trusted (finite) error yet,
 * with the number of bins that have one. */
static int hist_flag(hid_t obs, const char *name, const double *err_col, int nb, char *err,
		     size_t errlen)
{
	int finite = 0, r;
	char path[64];
	for (int b = 0; b < nb; b++)
		finite += isfinite(err_col[b]) != 0;
	snprintf(path, sizeof path, "%s/stderr", name);
	hid_t d = H5Dopen2(obs, path, H5P_DEFAULT);
	if (d < 0)
		return h5u_fail(err, errlen, "H5Dopen2", "dataset", obs, path);
	if ((r = h5u_attr_string(d, "stderr_status", finite ? "ok" : "too short", err, errlen)) == 0)
		r = h5u_attr_int(d, "trusted_bins", finite, err, errlen);
	H5Dclose(d);
	return r;
}

/* g(r) (r in sigma) and C(theta) (theta in radians on [0, pi), with the
 * appendix theory), each with its per-bin block error; skipped when the
 * scene does not measure it or no block is complete yet. */
static int write_hists(hid_t obs, const gf_run *run, char *err, size_t errlen)
{
	static const char *const gr_names[3] = {"r", "value", "stderr"};
	static const char *const gr_units[3] = {"sigma", "1", "1"};
	static const char *const ct_names[4] = {"theta", "value", "stderr", "theory"};
	static const char *const ct_units[4] = {"rad", "1/rad", "1/rad", "1/rad"};
	int nb, r = 0;
	double *buf;

	nb = gf_run_hist_bins(run, GF_HIST_GR);
	if (nb > 0) {
		buf = malloc(sizeof(double) * 3 * (size_t)nb);
		if (!buf)
			return -ENOMEM;
		double *cols[3] = {buf, buf + nb, buf + 2 * nb};
		if (gf_run_hist(run, GF_HIST_GR, cols[0], cols[1], cols[2]) == 0)
			if ((r = write_columns(obs, "g_r", (size_t)nb, 3, gr_names, gr_units, cols, err,
					       errlen)) == 0)
				r = hist_flag(obs, "g_r", cols[2], nb, err, errlen);
		free(buf);
		if (r < 0)
			return r;
	}
	nb = gf_run_hist_bins(run, GF_HIST_CTHETA);
	if (nb > 0) {
		buf = malloc(sizeof(double) * 6 * (size_t)nb);
		if (!buf)
			return -ENOMEM;
		double *cols[4] = {buf, buf + nb, buf + 2 * nb, buf + 3 * nb};
		double *tx = buf + 4 * nb, *terr = buf + 5 * nb;
		if (gf_run_hist(run, GF_HIST_CTHETA, cols[0], cols[1], cols[2]) == 0 &&
		    gf_run_hist(run, GF_HIST_CTHETA_THEORY, tx, cols[3], terr) == 0)
			if ((r = write_columns(obs, "C_theta", (size_t)nb, 4, ct_names, ct_units, cols,
					       err, errlen)) == 0)
				r = hist_flag(obs, "C_theta", cols[2], nb, err, errlen);
		free(buf);
	}
	return r;
}

/* Profiles across y averaged over the measured samples; skipped before the first. */
static int write_profiles(hid_t obs, const gf_run *run, char *err, size_t errlen)
{
	static const char *const names[6] = {"y", "density", "u", "shear", "T",
					     "crystalline_fraction"};
	static const char *const units[6] = {"L", "1", "gamma L", "gamma", "sigma^2 gamma^2", "1"};
	const gf_scene *s = gf_run_scene(run);
	size_t nb = s->profile_bins > 0 ? (size_t)s->profile_bins : 0;
	double *buf;
	int r = 0;

	if (!(s->observables & GF_OBS_CRYSTAL) || nb == 0)
		return 0;
	buf = malloc(sizeof(double) * 6 * nb);
	if (!buf)
		return -ENOMEM;
	double *cols[6] = {buf, buf + nb, buf + 2 * nb, buf + 3 * nb, buf + 4 * nb, buf + 5 * nb};
	if (gf_run_profiles(run, cols[0], cols[1], cols[2], cols[3], cols[4], cols[5]) == 0)
		r = write_columns(obs, "profiles", nb, 6, names, units, cols, err, errlen);
	free(buf);
	return r;
}

/* The latest crystal status as attributes of /observables/crystal. */
static int write_crystal(hid_t obs, const gf_run *run, char *err, size_t errlen)
{
	gf_crystal_report c;
	hid_t g;
	int r;

	if (!(gf_run_scene(run)->observables & GF_OBS_CRYSTAL) || gf_run_crystal(run, &c) < 0)
		return 0;
	g = h5u_group(obs, "crystal", err, errlen);
	if (g < 0)
		return (int)g;
	if ((r = h5u_attr_string(g, "state", gf_crystal_state_name(c.state), err, errlen)) == 0 &&
	    (r = h5u_attr_double(g, "since", c.since, err, errlen)) == 0 &&
	    (r = h5u_attr_double(g, "time", c.time, err, errlen)) == 0 &&
	    (r = h5u_attr_double(g, "fraction", c.fraction, err, errlen)) == 0 &&
	    (r = h5u_attr_double(g, "psi6", c.psi6, err, errlen)) == 0 &&
	    (r = h5u_attr_double(g, "centre", c.centre, err, errlen)) == 0 &&
	    (r = h5u_attr_double(g, "orientation", c.orientation, err, errlen)) == 0 &&
	    (r = h5u_attr_double(g, "band_area_fraction", c.band_area_fraction, err, errlen)) == 0 &&
	    (r = h5u_attr_double(g, "plug_velocity", c.plug_velocity, err, errlen)) == 0 &&
	    (r = h5u_attr_double(g, "onset", c.onset, err, errlen)) == 0)
		r = h5u_attr_double(g, "width", c.width, err, errlen);
	H5Gclose(g);
	return r;
}

#define COPY_CHUNK ((hsize_t)1 << 18)  /* points per read and write of a copied column */

/* Copy the 1-D column name of group src into group dst, COPY_CHUNK points
 * at a time, so memory stays O(chunk) whatever the series' length. */
static int copy_column(hid_t src, hid_t dst, const char *name, const char *unit, char *err,
		       size_t errlen)
{
	hid_t dapl = H5Pcreate(H5P_DATASET_ACCESS), ds, ft = -1, fs = -1, dd = -1, dsp = -1, ms = -1;
	hsize_t n = 0;
	double *buf = NULL;
	int r = 0, is_int;

	/* a store whose columns are HDF5 external raw files names them relative
	 * to series.h5: look for them there, not in the working directory */
	if (dapl >= 0)
		H5Pset_efile_prefix(dapl, "${ORIGIN}");
	ds = H5Dopen2(src, name, dapl >= 0 ? dapl : H5P_DEFAULT);
	if (dapl >= 0)
		H5Pclose(dapl);
	if (ds < 0)
		return h5u_fail(err, errlen, "H5Dopen2", "series store dataset", src, name);
	ft = H5Dget_type(ds);
	fs = H5Dget_space(ds);
	if (ft < 0 || fs < 0 || H5Sget_simple_extent_ndims(fs) != 1 ||
	    H5Sget_simple_extent_dims(fs, &n, NULL) != 1) {
		r = h5u_fail(err, errlen, "H5Dget_space", "series store dataset", src, name);
		goto out;
	}
	is_int = H5Tget_class(ft) == H5T_INTEGER;
	dsp = H5Screate_simple(1, &n, NULL);
	dd = dsp < 0 ? -1 : H5Dcreate2(dst, name, is_int ? H5T_STD_I64LE : H5T_IEEE_F64LE, dsp,
				       H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
	buf = malloc(sizeof(double) * (size_t)(n < COPY_CHUNK ? (n ? n : 1) : COPY_CHUNK));
	if (dd < 0 || !buf) {
		r = buf ? h5u_fail(err, errlen, "H5Dcreate2", "dataset", dst, name) : -ENOMEM;
		goto out;
	}
	for (hsize_t at = 0; at < n && r == 0; at += COPY_CHUNK) {
		hsize_t cnt = n - at < COPY_CHUNK ? n - at : COPY_CHUNK;
		hid_t mt = is_int ? H5T_NATIVE_INT64 : H5T_NATIVE_DOUBLE;
		ms = H5Screate_simple(1, &cnt, NULL);
		if (ms < 0 || H5Sselect_hyperslab(fs, H5S_SELECT_SET, &at, NULL, &cnt, NULL) < 0 ||
		    H5Sselect_hyperslab(dsp, H5S_SELECT_SET, &at, NULL, &cnt, NULL) < 0 ||
		    H5Dread(ds, mt, ms, fs, H5P_DEFAULT, buf) < 0 ||
		    H5Dwrite(dd, mt, ms, dsp, H5P_DEFAULT, buf) < 0)
			r = h5u_fail(err, errlen, "H5Dread/H5Dwrite", "series column", dst, name);
		if (ms >= 0)
			H5Sclose(ms);
		ms = -1;
	}
	if (r == 0 && unit)
		r = h5u_attr_string(dd, "unit", unit, err, errlen);
out:
	free(buf);
	if (dd >= 0)
		H5Dclose(dd);
	if (dsp >= 0)
		H5Sclose(dsp);
	if (fs >= 0)
		H5Sclose(fs);
	if (ft >= 0)
		H5Tclose(ft);
	H5Dclose(ds);
	return r;
}

/* The live file's column `name` of group src: a dataset over the store's
 * own raw file (HDF5 external storage, O(1) whatever the series' length),
 * named by its absolute path dir/<raw name>, so that any reader in any
 * working directory reads it without HDF5_EXTFILE_PREFIX (series.h5 names
 * it relative to itself, which HDF5 resolves against the working directory). */
static int live_column(hid_t src, hid_t dst, const char *name, const char *dir, const char *unit,
		       char *err, size_t errlen)
{
	hid_t ds = H5Dopen2(src, name, H5P_DEFAULT), dcpl = -1, ft = -1, fs = -1, ncpl = -1, dd = -1;
	char raw[4096], path[8192];
	off_t off;
	hsize_t size;
	int r;

	if (ds < 0)
		return h5u_fail(err, errlen, "H5Dopen2", "series store dataset", src, name);
	dcpl = H5Dget_create_plist(ds);
	ft = H5Dget_type(ds);
	fs = H5Dget_space(ds);
	if (dcpl < 0 || ft < 0 || fs < 0 || H5Pget_external_count(dcpl) != 1 ||
	    H5Pget_external(dcpl, 0, sizeof raw, raw, &off, &size) < 0 || raw[0] == '/') {
		r = h5u_fail(err, errlen, "H5Pget_external", "series store column (not a raw file)", src, name);
	} else {
		snprintf(path, sizeof path, "%s/%s", dir, raw);
		ncpl = H5Pcreate(H5P_DATASET_CREATE);
		r = ncpl < 0 || H5Pset_external(ncpl, path, off, size) < 0 ||
		    (dd = H5Dcreate2(dst, name, ft, fs, H5P_DEFAULT, ncpl, H5P_DEFAULT)) < 0
			    ? h5u_fail(err, errlen, "H5Dcreate2", "external dataset", dst, name)
			    : 0;
		if (r == 0 && unit)
			r = h5u_attr_string(dd, "unit", unit, err, errlen);
	}
	if (dd >= 0)
		H5Dclose(dd);
	if (ncpl >= 0)
		H5Pclose(ncpl);
	if (fs >= 0)
		H5Sclose(fs);
	if (ft >= 0)
		H5Tclose(ft);
	if (dcpl >= 0)
		H5Pclose(dcpl);
	H5Dclose(ds);
	return r;
}

/* Series k from the store: live, datasets over the store's raw files in
 * dir (the store's directory, absolute); final, a streamed copy. */
static int store_series(hid_t obs, hid_t store, const gf_results_meta *m, const char *dir, int k,
			char *err, size_t errlen)
{
	const char *name = gf_series_name(k);
	char target[160];
	snprintf(target, sizeof target, "/observables/%s", name);
	hid_t src = H5Gopen2(store, target, H5P_DEFAULT), g;
	int64_t every = 0;
	int r;
	if (src < 0)
		return h5u_fail(err, errlen, "H5Gopen2", "series store group", store, target);
	g = h5u_group(obs, name, err, errlen);
	if (g < 0) {
		H5Gclose(src);
		return (int)g;
	}
	if (m->series_link) {
		if ((r = live_column(src, g, "step", dir, NULL, err, errlen)) == 0 &&
		    (r = live_column(src, g, "time", dir, "1/gamma", err, errlen)) == 0)
			r = live_column(src, g, "value", dir, gf_series_unit(k), err, errlen);
	} else if ((r = copy_column(src, g, "step", NULL, err, errlen)) == 0 &&
		   (r = copy_column(src, g, "time", "1/gamma", err, errlen)) == 0) {
		r = copy_column(src, g, "value", gf_series_unit(k), err, errlen);
	}
	if (r == 0 &&
	    (H5Aexists(src, "every") <= 0 || (r = h5u_read_attr_int64(src, "every", &every, err,
								    errlen)) == 0))
		r = h5u_attr_int64(g, "every", every, err, errlen);
	H5Gclose(g);
	H5Gclose(src);
	return r;
}

static int write_observables(hid_t file, const gf_results_meta *m,
			     const gf_series *const series[GF_SERIES_COUNT],
			     const gf_run *run, char *err, size_t errlen)
{
	hid_t obs, store = -1;
	int k, r = 0;

	obs = h5u_group(file, "observables", err, errlen);
	if (obs < 0)
		return (int)obs;
	char dir[4096] = ".";
	if (m->series_store) {
		/* the store's directory, absolute, for the live file's raw-file names */
		const char *slash = strrchr(m->series_store, '/');
		char *end;
		if (realpath(m->series_store, dir) && (end = strrchr(dir, '/')) != NULL)
			*end = '\0';
		else if (slash)
			snprintf(dir, sizeof dir, "%.*s", (int)(slash - m->series_store), m->series_store);
		else
			snprintf(dir, sizeof dir, ".");
		store = H5Fopen(m->series_store, H5F_ACC_RDONLY, H5P_DEFAULT);
		if (store < 0) {
			snprintf(err, errlen, "cannot open the series store %s", m->series_store);
			H5Gclose(obs);
			return -EIO;
		}
	}
	for (k = 0; series && k < GF_SERIES_COUNT && r == 0; k++)
		if (series[k])
			r = m->series_store ? store_series(obs, store, m, dir, k, err, errlen)
					    : write_series(obs, gf_series_name(k), series[k], gf_series_unit(k),
						   err, errlen);
	if (store >= 0)
		H5Fclose(store);
	if (r == 0 && run && (r = write_hists(obs, run, err, errlen)) == 0 &&
	    (r = write_profiles(obs, run, err, errlen)) == 0)
		r = write_crystal(obs, run, err, errlen);
	if (r == -ENOMEM)
		snprintf(err, errlen, "out of memory for the binned observables");
	H5Gclose(obs);
	return r;
}

/* Name of average i, or NULL with a message when the table has none. */
static const char *avg_name(int i, char *err, size_t errlen)
{
	const char *name = gf_avg_name(i);

	if (!name || !*name)
		snprintf(err, errlen, "average %d has no name", i);
	return name && *name ? name : NULL;
}

/* Issue 9: why stderr is what it is ("ok", or NaN and "too short", ...),
 * the effective independent samples, the correlation time (1/gamma and
 * collisions per disk), the untrusted estimate, and what a target needs. */
static int write_error_attrs(hid_t a, const gf_report *rep, int i, char *err, size_t errlen)
{
	const gf_estimate *e = &rep->avg[i];
	int r;
	if ((r = h5u_attr_string(a, "stderr_status", gf_err_reason(e->status), err, errlen)) < 0 ||
	    (r = h5u_attr_double(a, "n_eff", e->n_eff, err, errlen)) < 0 ||
	    (r = h5u_attr_double(a, "tau_time", rep->tau_time[i], err, errlen)) < 0 ||
	    (r = h5u_attr_double(a, "tau_collisions", rep->tau_collisions[i], err, errlen)) < 0 ||
	    (r = h5u_attr_double(a, "stderr_estimate", e->err_raw, err, errlen)) < 0)
		return r;
	if (rep->target[i] > 0 &&
	    ((r = h5u_attr_double(a, "target_error", rep->target[i], err, errlen)) < 0 ||
	     (r = h5u_attr_double(a, "needed_collisions", rep->need_collisions[i], err, errlen)) < 0 ||
	     (r = h5u_attr_double(a, "needed_time", rep->need_time[i], err, errlen)) < 0 ||
	     (r = h5u_attr_double(a, "needed_wall_seconds", rep->need_wall[i], err, errlen)) < 0))
		return r;
	return 0;
}

static int write_averages(hid_t file, const gf_report *rep, char *err, size_t errlen)
{
	const char *name;
	hid_t g, a;
	int i, r;

	g = h5u_group(file, "averages", err, errlen);
	if (g < 0)
		return (int)g;
	if ((r = h5u_attr_string(g, "phase", gf_phase_name(rep->phase), err, errlen)) < 0 ||
	    (r = h5u_attr_int(g, "stationary", rep->stationary, err, errlen)) < 0 ||
	    (r = h5u_attr_int(g, "judged", rep->judged, err, errlen)) < 0 ||
	    (r = h5u_attr_string(g, "verdict", rep->verdict, err, errlen)) < 0 ||
	    (r = h5u_attr_int(g, "targets_met", rep->targets_met, err, errlen)) < 0 ||
	    (r = h5u_attr_string(g, "stop_reason", gf_stop_name(rep->stop_reason), err, errlen)) < 0 ||
	    (r = h5u_attr_string(g, "stopped", rep->stopped, err, errlen)) < 0 ||
	    (r = h5u_attr_uint64(g, "measured_collisions", rep->measured_collisions, err,
				 errlen)) < 0 ||
	    (r = h5u_attr_double(g, "measured_time", rep->measured_time, err, errlen)) < 0 ||
	    (r = h5u_attr_uint64(g, "tc_elastic", rep->tc_elastic, err, errlen)) < 0 ||
	    (r = h5u_attr_string(g, "measured_time_unit", "1/gamma", err, errlen)) < 0 ||
	    (r = h5u_attr_double(g, "slow_tau_time", rep->slow_tau_time, err, errlen)) < 0 ||
	    (r = h5u_attr_double(g, "slow_tau_collisions", rep->slow_tau_collisions, err,
				 errlen)) < 0 ||
	    (r = h5u_attr_int(g, "slow_trusted", rep->slow_trusted, err, errlen)) < 0)
		goto close_group;
	for (i = 0; i < GF_AVG_COUNT; i++) {
		if (!rep->have[i])
			continue;
		name = avg_name(i, err, errlen);
		if (!name) {
			r = -EINVAL;
			goto close_group;
		}
		a = h5u_group(g, name, err, errlen);
		if (a < 0) {
			r = (int)a;
			goto close_group;
		}
		if ((r = h5u_attr_string(a, "unit", gf_avg_unit(i), err, errlen)) == 0 &&
		    (r = h5u_attr_double(a, "mean", rep->avg[i].mean, err, errlen)) == 0 &&
		    (r = h5u_attr_double(a, "stderr", rep->avg[i].err, err, errlen)) == 0 &&
		    (r = h5u_attr_int(a, "blocks", rep->avg[i].blocks, err, errlen)) == 0 &&
		    (r = write_error_attrs(a, rep, i, err, errlen)) == 0)
			r = h5u_attr_double(a, "drift_z", rep->drift_z[i], err, errlen);
		H5Gclose(a);
		if (r < 0)
			goto close_group;
	}
close_group:
	H5Gclose(g);
	return r;
}

/* Issue 9: column `name` gets an int attribute `trusted` per row (0 where
 * the error is NaN because the prefix is too short to tell), and
 * mean/<name> holds the average over each row's prefix. */
static int write_ervt_flags(hid_t g, const gf_report *rep, int i, const char *name, char *err,
			    size_t errlen)
{
	int ok[GF_ERVT_ROWS];
	double mean[GF_ERVT_ROWS];
	size_t n = (size_t)rep->nrows;
	hid_t ds, mg;
	int r;
	for (size_t j = 0; j < n; j++) {
		ok[j] = rep->rows[j].status[i] == GF_ERR_OK;
		mean[j] = rep->rows[j].mean[i];
	}
	if (n > 0) {
		ds = H5Dopen2(g, name, H5P_DEFAULT);
		if (ds < 0) {
			snprintf(err, errlen, "cannot reopen error_vs_runtime/%s", name);
			return -EIO;
		}
		r = h5u_attr_int_array(ds, "trusted", ok, n, err, errlen);
		H5Dclose(ds);
		if (r < 0)
			return r;
	}
	if (H5Lexists(g, "mean", H5P_DEFAULT) > 0)
		mg = H5Gopen2(g, "mean", H5P_DEFAULT);
	else
		mg = h5u_group(g, "mean", err, errlen);
	if (mg < 0) {
		snprintf(err, errlen, "cannot create error_vs_runtime/mean");
		return -EIO;
	}
	r = h5u_dataset_double(mg, name, mean, n, err, errlen);
	if (r == 0)
		r = h5u_dataset_unit(mg, name, gf_avg_unit(gf_avg_lookup(name)), err, errlen);
	H5Gclose(mg);
	return r;
}

static int write_ervt(hid_t file, const gf_report *rep, char *err, size_t errlen)
{
	double col[GF_ERVT_ROWS];
	const char *name;
	size_t n, j;
	hid_t g;
	int i, r = 0;

	if (rep->nrows < 0 || rep->nrows > GF_ERVT_ROWS) {
		snprintf(err, errlen, "error-against-run-time table has %d rows (at most %d)",
			 rep->nrows, GF_ERVT_ROWS);
		return -EINVAL;
	}
	n = (size_t)rep->nrows;
	g = h5u_group(file, "error_vs_runtime", err, errlen);
	if (g < 0)
		return (int)g;

#define COLUMN(expr, dsname, unit)                                                    \
	do {                                                                    \
		for (j = 0; j < n; j++)                                         \
			col[j] = (expr);                                        \
		r = h5u_dataset_double(g, (dsname), col, n, err, errlen);       \
		if (r == 0)                                                     \
			r = h5u_dataset_unit(g, (dsname), (unit), err, errlen);         \
		if (r < 0)                                                      \
			goto close_group;                                       \
	} while (0)

	COLUMN(rep->rows[j].fraction, "fraction", "1");
	COLUMN(rep->rows[j].collisions_per_disk, "collisions_per_disk", "1");
	COLUMN(rep->rows[j].sim_time, "sim_time", "1/gamma");
	COLUMN(rep->rows[j].wall_seconds, "wall_seconds", "s");
	for (i = 0; i < GF_AVG_COUNT; i++) {
		if (!rep->have[i])
			continue;
		name = avg_name(i, err, errlen);
		if (!name) {
			r = -EINVAL;
			goto close_group;
		}
		COLUMN(rep->rows[j].err[i], name, gf_avg_unit(i));
		if ((r = write_ervt_flags(g, rep, i, name, err, errlen)) < 0)
			goto close_group;
	}
#undef COLUMN
close_group:
	H5Gclose(g);
	return r;
}

static int fill_results(hid_t file, void *ctx, char *err, size_t errlen)
{
	const results_ctx *c = ctx;
	int r;

	if ((r = h5u_write_h5md(file, c->meta->program, c->meta->version, err, errlen)) < 0 ||
	    (r = write_parameters(file, c->meta, err, errlen)) < 0 ||
	    (r = write_observables(file, c->meta, c->series, c->run, err, errlen)) < 0 ||
	    (r = write_averages(file, c->report, err, errlen)) < 0 ||
	    (r = write_ervt(file, c->report, err, errlen)) < 0)
		return r;
	return 0;
}

int gf_results_write(const char *path, const gf_results_meta *meta,
		     const gf_report *report, const gf_series *const series[GF_SERIES_COUNT],
		     const gf_run *run, char *err, size_t errlen)
{
	results_ctx c = {.meta = meta, .report = report, .series = series, .run = run};

	if (!meta || !report) {
		if (err && errlen)
			snprintf(err, errlen, "Cannot write %s: no metadata or report given.",
				 path ? path : "results file");
		return -EINVAL;
	}
	return h5u_write_file(path, fill_results, &c, err, errlen);
}
