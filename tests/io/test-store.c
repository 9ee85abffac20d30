/* test-store.c - the series store survives a failed append: after a write
 * that fails (file size limit, as on a full disk) the next append stores
 * every point, at the right place, equal to a run that kept everything in
 * memory (same scene and seed: bitwise the same series).  The run forgets
 * stored points but for GF_SERIES_TAIL, so a store that lost track of
 * what it holds cannot be repaired from the run.  The index series.h5
 * gives time and value the unit attribute results.h5 gives them. */
#include <signal.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <hdf5.h>
#include "../check.h"
#include "granflow/granflow.h"
#include "granflow/io.h"

static gf_run *make(void)
{
	gf_scene s;
	char err[512];
	gf_run *r = NULL;
	gf_scene_defaults(&s);
	s.count = 64;
	s.equilibrate = 10;
	s.measure = 0;
	s.series_every = 1;   /* a point per collision: many points fast */
	CHECKF(gf_scene_validate(&s, err, sizeof(err)) == 0, "scene: %s", err);
	CHECKF(gf_run_new(&s, &r, err, sizeof(err)) == 0, "gf_run_new: %s", err);
	return r;
}

static int64_t file_points(const char *dir, int k, const char *col)
{
	char path[4200];
	struct stat sb;
	snprintf(path, sizeof path, "%s/series.d/%s.%s", dir, gf_series_name(k), col);
	CHECKF(stat(path, &sb) == 0, "stat %s", path);
	return (int64_t)sb.st_size / 8;
}

/* The unit attribute of dataset obj in f ("" if it has none). */
static void unit_of(hid_t f, const char *obj, char *buf, size_t len)
{
	buf[0] = 0;
	if (H5Aexists_by_name(f, obj, "unit", H5P_DEFAULT) <= 0)
		return;
	hid_t a = H5Aopen_by_name(f, obj, "unit", H5P_DEFAULT, H5P_DEFAULT);
	CHECK(a >= 0);
	hid_t t = H5Aget_type(a);
	CHECK(t >= 0 && H5Tget_class(t) == H5T_STRING && H5Tis_variable_str(t) == 0);
	size_t n = H5Tget_size(t);
	char *s = calloc(1, n + 1);
	CHECK(s && H5Aread(a, t, s) >= 0);
	snprintf(buf, len, "%s", s);
	free(s);
	H5Tclose(t);
	H5Aclose(a);
}

/* Every series of the index has the unit of results.h5 on time and value
 * (gf_series_unit), none on step. */
static void check_units(const char *dir)
{
	char path[4200], obj[256], u[128];
	snprintf(path, sizeof path, "%s/series.h5", dir);
	hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
	CHECKF(f >= 0, "open %s", path);
	for (int k = 0; k < GF_SERIES_COUNT; k++) {
		snprintf(obj, sizeof obj, "/observables/%s/step", gf_series_name(k));
		unit_of(f, obj, u, sizeof u);
		CHECKF(!strcmp(u, ""), "%s@unit is '%s', want none", obj, u);
		snprintf(obj, sizeof obj, "/observables/%s/time", gf_series_name(k));
		unit_of(f, obj, u, sizeof u);
		CHECKF(!strcmp(u, "1/gamma"), "%s@unit is '%s', want '1/gamma'", obj, u);
		snprintf(obj, sizeof obj, "/observables/%s/value", gf_series_name(k));
		unit_of(f, obj, u, sizeof u);
		CHECKF(gf_series_unit(k)[0] && !strcmp(u, gf_series_unit(k)), "%s@unit is '%s', want '%s'",
		       obj, u, gf_series_unit(k));
	}
	H5Fclose(f);
}

int main(void)
{
	char dir[] = "/tmp/granflow-test-store-XXXXXX", err[1024], log[1024];
	CHECK(mkdtemp(dir) != NULL);
	gf_run *r = make(), *ref = make();
	gf_store *st = NULL;

	/* more points than the run keeps once they are stored (GF_SERIES_TAIL) */
	CHECK(gf_run_step(r, 150000, 0.0) == 0);
	CHECKF(gf_store_open(dir, r, &st, log, sizeof(log), err, sizeof(err)) == 0, "open: %s", err);
	CHECKF(gf_store_append(st, r, 1, err, sizeof(err)) == 0, "append: %s", err);
	int64_t before = file_points(dir, GF_SERIES_T, "step");
	CHECKF(before == gf_run_series(r, GF_SERIES_T)->count, "%lld points stored", (long long)before);

	/* the next append cannot grow the files */
	CHECK(gf_run_step(r, 20000, 0.0) == 0);
	struct rlimit was, lim;
	CHECK(getrlimit(RLIMIT_FSIZE, &was) == 0);
	lim = was;
	lim.rlim_cur = (rlim_t)before * 8;
	signal(SIGXFSZ, SIG_IGN);
	CHECK(setrlimit(RLIMIT_FSIZE, &lim) == 0);
	int rc = gf_store_append(st, r, 1, err, sizeof(err));
	CHECK(setrlimit(RLIMIT_FSIZE, &was) == 0);
	CHECKF(rc < 0 && err[0], "an append beyond the file size limit: rc %d", rc);

	/* then it works again, and the store holds every point exactly once */
	CHECK(gf_run_step(r, 5000, 0.0) == 0);
	CHECKF(gf_store_append(st, r, 1, err, sizeof(err)) == 0, "append after the failure: %s", err);
	CHECK(gf_run_step(ref, 175000, 0.0) == 0);
	int measured = 0;
	for (int k = 0; k < GF_SERIES_COUNT; k++) {
		const gf_series *want = gf_run_series(ref, k);
		gf_series *got = NULL;
		CHECKF(gf_store_series(st, r, k, &got, err, sizeof(err)) == 0, "series %d: %s", k, err);
		CHECK((want == NULL) == (got == NULL));
		if (!want)
			continue;
		measured++;
		CHECKF(want->n == want->count && got->n == want->count,
		       "%s: %lld points from the store, %lld in the reference run", gf_series_name(k),
		       (long long)got->n, (long long)want->count);
		CHECKF(!memcmp(got->step, want->step, sizeof(*got->step) * (size_t)got->n) &&
		       !memcmp(got->time, want->time, sizeof(*got->time) * (size_t)got->n) &&
		       !memcmp(got->value, want->value, sizeof(*got->value) * (size_t)got->n),
		       "%s: the stored points differ from the reference run's", gf_series_name(k));
		static const char *const col[3] = {"step", "time", "value"};
		for (int c = 0; c < 3; c++)
			CHECKF(file_points(dir, k, col[c]) == want->count, "%s.%s holds %lld points, not %lld",
			       gf_series_name(k), col[c], (long long)file_points(dir, k, col[c]),
			       (long long)want->count);
		gf_store_series_free(got);
	}
	CHECKF(measured >= 2, "only %d series measured", measured);
	check_units(dir);
	gf_store_close(st);
	gf_run_free(r);
	gf_run_free(ref);
	char cmd[4200];
	snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
	CHECK(system(cmd) == 0);
	return 0;
}
