/* test-scene.c - scene defaults, validation, YAML loading, --set and format.
 *
 * Usage: test-scene SCENES_DIR (the fixtures in tests/io/scenes).
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "granflow/io.h"
#include "granflow/scene_keys.h"

#include "../check.h"

static const char *dir;
static char err[2048];

static const char *fixture(const char *name)
{
	static char path[4096];
	snprintf(path, sizeof path, "%s/%s", dir, name);
	return path;
}

static int same(const gf_scene *a, const gf_scene *b)
{
	return memcmp(a, b, sizeof *a) == 0;
}

static void test_defaults(void)
{
	gf_scene s;
	gf_scene_defaults(&s);
	CHECK(strcmp(s.name, "usf-nu0.50-e0.70") == 0);
	CHECK(s.count == 1024);
	CHECK(s.area_fraction == 0.5);
	CHECK(s.init == GF_INIT_RANDOM);
	CHECK(s.temperature == 1.0);
	CHECK(s.melt == 20);
	CHECK(s.restitution == 0.7);
	CHECK(s.tc_time == 1e-6);
	CHECK(s.shear_rate == 1.0);
	CHECK(s.seed == 42);
	CHECK(s.equilibrate == 1000);
	CHECK(s.measure == 15000);
	CHECK(s.until_time == 0 && s.stop_after_crystal == 0);
	for (int i = 0; i < GF_AVG_COUNT; i++)
		CHECK(s.target_error[i] == 0);
	CHECK(s.observables == (GF_OBS_TEMPERATURE | GF_OBS_SHEAR_RATE | GF_OBS_STRESS |
				GF_OBS_COLLISION_ANGLES));
	CHECK(s.series_every == 400);
	CHECK(s.profile_bins == 20);
	CHECK(s.gr_rmax == 5.0);
	CHECK(s.gr_bins == 200);
	CHECK(s.angle_bins == 72);
	CHECK(s.snap_every_collisions == 0);
	CHECK(s.snap_every_seconds == 600);
	CHECK(s.snap_keep == 3);
	CHECK(gf_scene_validate(&s, err, sizeof err) == 0);
}

static void test_names(void)
{
	static const char *avg[GF_AVG_COUNT] = {
		"T", "gamma_cal", "p", "mu", "N1", "N1_k", "N1_c", "f_p", "f_mu", "Z",
		"theta_av", "P_k_xx", "P_k_xy", "P_k_yy", "P_c_xx", "P_c_xy", "P_c_yy",
		"dissipation", "shear_work", "f_D", "collision_frequency", "g_contact", "psi6",
		"crystalline_fraction", "T_local", "N1_local", "N1_k_local",
	};
	for (int i = 0; i < GF_AVG_COUNT; i++) {
		CHECK(strcmp(gf_avg_name(i), avg[i]) == 0);
		CHECK(gf_avg_lookup(avg[i]) == i);
	}
	CHECK(gf_avg_name(-1) == NULL && gf_avg_name(GF_AVG_COUNT) == NULL);
	CHECK(gf_avg_lookup("N2") == -1);
	CHECK(gf_obs_lookup("stress") == GF_OBS_STRESS);
	CHECK(gf_obs_lookup("crystal") == GF_OBS_CRYSTAL);
	CHECK(gf_obs_lookup("entropy") == 0);
	CHECK(strcmp(gf_obs_name(GF_OBS_PAIR_DISTRIBUTION), "pair_distribution") == 0);
	CHECK(gf_obs_name(3) == NULL && gf_obs_name(0) == NULL);
	CHECK(gf_obs_lookup("local_flow") == GF_OBS_LOCAL_FLOW);
	/* granflow's own error codes have a text, errno values strerror's */
	CHECK(strcmp(gf_strerror(-GF_EOVERLAP), "disks overlap") == 0);
	CHECK(strstr(gf_strerror(GF_ECOLLAPSE), "collapse") != NULL);
	CHECK(strstr(gf_strerror(-GF_ENONFINITE), "non-finite") != NULL);
	CHECK(strcmp(gf_strerror(-ENOMEM), strerror(ENOMEM)) == 0);
	/* local_flow needs stress (its N1_local takes the collisional stress) */
	{
		gf_scene s;
		char msg[512];
		gf_scene_defaults(&s);
		s.observables = GF_OBS_TEMPERATURE | GF_OBS_LOCAL_FLOW;
		CHECK(gf_scene_validate(&s, msg, sizeof msg) == -EINVAL);
		CHECK(strstr(msg, "'local_flow' only together with 'stress'") != NULL);
		s.observables |= GF_OBS_STRESS;
		CHECK(gf_scene_validate(&s, msg, sizeof msg) == 0);
	}
	/* sections of the table are contiguous (format and the children lists rely on it) */
	for (size_t i = 1; i < GF_SCENE_NKEYS; i++) {
		const char *a = gf_scene_keys[i - 1].name, *b = gf_scene_keys[i].name;
		size_t sa = strrchr(a, '.') ? (size_t)(strrchr(a, '.') - a) : 0;
		size_t sb = strrchr(b, '.') ? (size_t)(strrchr(b, '.') - b) : 0;
		if (sa == sb && memcmp(a, b, sa) == 0)
			continue;
		for (size_t j = i + 1; j < GF_SCENE_NKEYS; j++)
			CHECK(!(sa && strncmp(gf_scene_keys[j].name, a, sa + 1) == 0));
	}
}

static void test_design_example(void)
{
	gf_scene s, d;
	gf_scene_defaults(&s);
	CHECK(gf_scene_load_file(fixture("design.yaml"), &s, err, sizeof err) == 0);
	gf_scene_defaults(&d);
	d.target_error[GF_AVG_N1] = 0.005;
	d.observables |= GF_OBS_PAIR_DISTRIBUTION | GF_OBS_CRYSTAL;
	d.snap_every_collisions = 1e6;   /* the example's own; the default is 0 */
	CHECK(same(&s, &d));
}

/* Issue 9, item 6: the shipped default scene file resolves to the built-in
 * default scene (so it runs the paper's 1000 + 15000 collisions per disk). */
static void test_shipped_default(void)
{
	gf_scene s, d;
	gf_scene_defaults(&s);
	gf_scene_defaults(&d);
	int r = gf_scene_load_file(fixture("../../../etc/granflow/scenes/usf-nu0.50-e0.70.yaml"), &s,
				   err, sizeof err);
	if (r)
		fprintf(stderr, "%s\n", err);
	CHECK(r == 0 && same(&s, &d));
}

static void test_full(gf_scene *ret)
{
	gf_scene s;
	gf_scene_defaults(&s);
	int r = gf_scene_load_file(fixture("full.yaml"), &s, err, sizeof err);
	if (r)
		fprintf(stderr, "%s\n", err);
	CHECK(r == 0);
	CHECK(strcmp(s.name, "crystal-nu0.70-e0.90") == 0);
	CHECK(s.count == 4096 && s.area_fraction == 0.7 && s.init == GF_INIT_LATTICE);
	CHECK(s.temperature == 2.385 && s.melt == 35.5);
	CHECK(s.restitution == 0.9 && s.tc_time == 0 && s.shear_rate == 0.25);
	CHECK(s.seed == UINT64_MAX && s.equilibrate == 2500.5 && s.measure == 0);
	CHECK(s.target_error[GF_AVG_N1] == 0.005 && s.target_error[GF_AVG_T] == 1e-3);
	CHECK(s.target_error[GF_AVG_THETA_AV] == 0.25 && s.target_error[GF_AVG_MU] == 0);
	CHECK(s.until_time == 1000 && s.stop_after_crystal == 200);
	CHECK(s.observables == (GF_OBS_STRESS | GF_OBS_COLLISION_ANGLES | GF_OBS_CRYSTAL));
	CHECK(s.series_every == 1000000 && s.profile_bins == 64 && s.gr_rmax == 7.5);
	CHECK(s.gr_bins == 500 && s.angle_bins == 180);
	CHECK(s.snap_every_collisions == 2.5e7 && s.snap_every_seconds == 3600 && s.snap_keep == 10);
	*ret = s;
}

static void test_empty(void)
{
	gf_scene s, d;
	gf_scene_defaults(&s);
	gf_scene_defaults(&d);
	CHECK(gf_scene_load_file(fixture("empty.yaml"), &s, err, sizeof err) == 0);
	CHECK(gf_scene_load_file(fixture("comment.yaml"), &s, err, sizeof err) == 0);
	CHECK(gf_scene_load_string("", 0, NULL, &s, err, sizeof err) == 0);
	CHECK(gf_scene_load_string("~\n", 2, NULL, &s, err, sizeof err) == 0);
	CHECK(same(&s, &d));
	/* a file applies on top of *s */
	s.count = 4096;
	CHECK(gf_scene_load_string("shear: {rate: 0.5}", 18, "x", &s, err, sizeof err) == 0);
	CHECK(s.count == 4096 && s.shear_rate == 0.5);
}

static void round_trip(const gf_scene *s)
{
	char buf[8192];
	gf_scene t;
	int n = gf_scene_format(s, buf, sizeof buf);
	CHECK(n > 0 && (size_t)n < sizeof buf);
	CHECK(gf_scene_format(s, NULL, 0) == n);
	char small[16];
	CHECK(gf_scene_format(s, small, sizeof small) == n && strlen(small) == sizeof small - 1);
	gf_scene_defaults(&t);
	int r = gf_scene_load_string(buf, (size_t)n, "<format>", &t, err, sizeof err);
	if (r)
		fprintf(stderr, "%s\n%s", err, buf);
	CHECK(r == 0);
	CHECK(same(s, &t));
	/* every key has its comment */
	for (size_t i = 0; i < GF_SCENE_NKEYS; i++)
		CHECK(strstr(buf, gf_scene_keys[i].doc));
}

/* A random valid value for every key, drawn from a fixed-seed LCG. */
static uint64_t lcg = 2385;
static double uniform(void)
{
	lcg = lcg * 6364136223846793005ULL + 1442695040888963407ULL;
	return (double)(lcg >> 11) / 9007199254740992.0;
}

static void random_scene(gf_scene *s)
{
	gf_scene_defaults(s);
	for (size_t i = 0; i < GF_SCENE_NKEYS; i++) {
		const gf_scene_key *k = &gf_scene_keys[i];
		double hi = k->flags & GF_KEY_NO_MAX ? k->min + 1e6 * uniform() : k->max;
		double v = k->min + (hi - k->min) * uniform();
		if (k->type == GF_KEY_INT)
			v = fmin(floor(v) + 1, hi);
		if (k->type == GF_KEY_INT || k->type == GF_KEY_DOUBLE) {
			if (gf_scene_key_accepts(k, v))
				gf_scene_key_store(k, s, v);
		} else if (k->type == GF_KEY_UINT64) {
			s->seed = lcg;
		} else if (k->type == GF_KEY_ENUM) {
			s->init = uniform() < 0.5;
		}
	}
	s->observables = GF_OBS_STRESS | GF_OBS_TEMPERATURE | GF_OBS_SHEAR_RATE |
			 GF_OBS_COLLISION_ANGLES | GF_OBS_PAIR_DISTRIBUTION | GF_OBS_CRYSTAL |
			 GF_OBS_LOCAL_FLOW;
	s->shear_rate = 0.1 + 0.1 * 0.2;  /* not exactly representable */
	for (int a = 0; a < GF_AVG_COUNT; a++)
		if (uniform() < 0.5)
			s->target_error[a] = uniform() * 1e-3;
	CHECK(gf_scene_validate(s, err, sizeof err) == 0);
}

static void test_round_trip(const gf_scene *full)
{
	gf_scene s;
	gf_scene_defaults(&s);
	round_trip(&s);
	round_trip(full);
	for (int i = 0; i < 200; i++) {
		random_scene(&s);
		round_trip(&s);
	}
	gf_scene_defaults(&s);
	s.restitution = 5e-324;
	s.tc_time = 1.7976931348623157e308;
	s.area_fraction = GF_CLOSE_PACKING * (1 - 1e-16);
	s.observables = 0;
	round_trip(&s);
}

/* Each bad fixture: the errno, the line and the text the message must hold. */
static void test_bad_files(void)
{
	static const struct {
		const char *file;
		int line;
		const char *key;
	} bad[] = {
		{ "unknown-key.yaml", 3, "'particles.cout'" },
		{ "unknown-section.yaml", 2, "'foo'" },
		{ "type-string.yaml", 2, "'particles.count'" },
		{ "type-float.yaml", 1, "'particles.count'" },
		{ "type-mapping.yaml", 2, "'collisions.restitution'" },
		{ "type-section.yaml", 2, "'particles'" },
		{ "type-quoted.yaml", 2, "'particles.count'" },
		{ "nu-zero.yaml", 2, "'particles.area_fraction'" },
		{ "nu-negative.yaml", 2, "'particles.area_fraction'" },
		{ "nu-close.yaml", 3, "'particles.area_fraction'" },
		{ "nu-nan.yaml", 2, "'particles.area_fraction'" },
		{ "e-negative.yaml", 1, "'collisions.restitution'" },
		{ "e-above.yaml", 3, "'collisions.restitution'" },
		{ "count-1.yaml", 2, "'particles.count'" },
		{ "shear-negative.yaml", 2, "'shear.rate'" },
		{ "tc-negative.yaml", 1, "'collisions.tc_time'" },
		{ "equilibrate-negative.yaml", 3, "'run.equilibrate'" },
		{ "keep-1.yaml", 2, "'snapshots.keep'" },
		{ "observable-unknown.yaml", 2, "'observables'" },
		{ "observable-twice.yaml", 1, "'observables'" },
		{ "target-unknown.yaml", 4, "'run.target_error'" },
		{ "target-unlisted.yaml", 3, "'run.target_error'" },
		{ "target-noshear.yaml", 2, "'run.target_error'" },
		{ "target-negative.yaml", 2, "'run.target_error.N1'" },
		{ "until-negative.yaml", 2, "'run.until_time'" },
		{ "crystal-stop-unlisted.yaml", 2, "'run.stop_after_crystal'" },
		{ "syntax.yaml", 3, "bad YAML syntax" },
		{ "duplicate.yaml", 3, "'particles'" },
		{ "duplicate-key.yaml", 3, "'particles.count'" },
		{ "not-mapping.yaml", 1, "mapping" },
		{ "two-documents.yaml", 2, "document" },
		{ "alias.yaml", 3, "alias" },
		{ "name-slash.yaml", 1, "'name'" },
	};
	static const struct {
		const char *file, *allowed;
	} ranges[] = {
		{ "nu-zero.yaml", "(0, 0.9069)" },
		{ "nu-close.yaml", "(0, 0.9069)" },
		{ "e-negative.yaml", "[0, 1]" },
		{ "e-above.yaml", "[0, 1]" },
		{ "count-1.yaml", "[2, 100000000]" },
		{ "keep-1.yaml", "[2, 1000]" },
		{ "shear-negative.yaml", ">= 0" },
		{ "until-negative.yaml", ">= 0" },
		{ "crystal-stop-unlisted.yaml", "lists 'crystal'" },
		{ "type-string.yaml", "(got many)" },
		{ "type-mapping.yaml", "(got a mapping)" },
		{ "nu-close.yaml", "(got 0.9069)" },
		{ "unknown-key.yaml", "count, area_fraction, init, temperature, melt" },
		{ "observable-unknown.yaml", "'entropy'" },
		{ "target-unknown.yaml", "'N2'" },
		{ "target-unlisted.yaml", "'stress'" },
		{ "target-noshear.yaml", "'shear.rate'" },
	};
	for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
		gf_scene s, d;
		char where[4200];
		gf_scene_defaults(&s);
		d = s;
		int r = gf_scene_load_file(fixture(bad[i].file), &s, err, sizeof err);
		snprintf(where, sizeof where, "%s:%d: ", fixture(bad[i].file), bad[i].line);
		if (r != -EINVAL || strncmp(err, where, strlen(where)) != 0 || !strstr(err, bad[i].key)) {
			fprintf(stderr, "%s: rc %d, message: %s\n", bad[i].file, r, err);
			CHECK(0);
		}
		CHECK(err[strlen(err) - 1] == '.');
		CHECK(same(&s, &d));  /* untouched on failure */
	}
	for (size_t i = 0; i < sizeof ranges / sizeof ranges[0]; i++) {
		gf_scene s;
		gf_scene_defaults(&s);
		CHECK(gf_scene_load_file(fixture(ranges[i].file), &s, err, sizeof err) == -EINVAL);
		if (!strstr(err, ranges[i].allowed)) {
			fprintf(stderr, "%s: '%s' not in: %s\n", ranges[i].file, ranges[i].allowed, err);
			CHECK(0);
		}
	}
}

static void test_bad_io(void)
{
	gf_scene s, d;
	gf_scene_defaults(&s);
	d = s;
	CHECK(gf_scene_load_file(fixture("no-such-scene.yaml"), &s, err, sizeof err) == -ENOENT);
	CHECK(strstr(err, "no-such-scene.yaml"));
	CHECK(gf_scene_load_file(dir, &s, err, sizeof err) == -EISDIR);
	CHECK(strstr(err, dir));
	if (geteuid() != 0) {
		char path[] = "/tmp/test-scene-XXXXXX";
		int fd = mkstemp(path);
		CHECK(fd >= 0);
		close(fd);
		CHECK(chmod(path, 0) == 0);
		CHECK(gf_scene_load_file(path, &s, err, sizeof err) == -EACCES);
		unlink(path);
	}
	CHECK(same(&s, &d));

	/* hostile text: too long, NUL bytes, deep nesting, long keys, tiny err */
	size_t big = (1u << 20) + 1;
	char *text = malloc(big);
	CHECK(text);
	memset(text, ' ', big);
	CHECK(gf_scene_load_string(text, big, "big", &s, err, sizeof err) == -EINVAL);
	CHECK(strstr(err, "1 MiB"));
	memset(text, '[', big - 1);
	CHECK(gf_scene_load_string(text, big - 1, "deep", &s, err, sizeof err) == -EINVAL);
	memcpy(text, "particles: ", 11);
	CHECK(gf_scene_load_string(text, big - 1, "deep", &s, err, sizeof err) == -EINVAL);
	CHECK(strstr(err, "deep:1: key 'particles' must be a mapping"));
	memset(text, 'k', 200);
	memcpy(text + 200, ": 1", 4);
	CHECK(gf_scene_load_string(text, 203, "long", &s, err, sizeof err) == -EINVAL);
	CHECK(strstr(err, "longer than"));
	free(text);
	CHECK(gf_scene_load_string("name: a\0b", 9, "nul", &s, err, sizeof err) == -EINVAL);
	CHECK(gf_scene_load_string("name: \"a\\0b\"", 12, "nul", &s, err, sizeof err) == -EINVAL);
	CHECK(gf_scene_load_string("foo: 1", 6, "tiny", &s, err, 4) == -EINVAL);
	CHECK(strcmp(err, "tin") == 0);
	CHECK(gf_scene_load_string("foo: 1", 6, "none", &s, NULL, 0) == -EINVAL);
	CHECK(same(&s, &d));
}

static void test_numbers(void)
{
	static const struct {
		const char *text;
		int ok;
		int64_t count;
	} cases[] = {
		{ "particles: {count: 1e6}", 1, 1000000 },
		{ "particles: {count: 1.0e6}", 1, 1000000 },
		{ "particles: {count: 0x400}", 1, 1024 },
		{ "particles: {count: 0o20}", 1, 16 },
		{ "particles: {count: +12}", 1, 12 },
		{ "particles: {count: 1e300}", 0, 0 },
		{ "particles: {count: 99999999999999999999999}", 0, 0 },
		{ "particles: {count: .inf}", 0, 0 },
		{ "particles: {count: 1_000}", 0, 0 },
		{ "particles: {count: 12abc}", 0, 0 },
		{ "particles: {count: ~}", 0, 0 },
		{ "particles: {count: [3]}", 0, 0 },
		{ "particles: {count: true}", 0, 0 },
		{ "particles: {count: !!str 12}", 0, 0 },
	};
	for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
		gf_scene s;
		gf_scene_defaults(&s);
		int r = gf_scene_load_string(cases[i].text, strlen(cases[i].text), "n", &s, err, sizeof err);
		if ((r == 0) != cases[i].ok) {
			fprintf(stderr, "%s: rc %d %s\n", cases[i].text, r, err);
			CHECK(0);
		}
		CHECK(!cases[i].ok || s.count == cases[i].count);
		CHECK(cases[i].ok || strstr(err, "n:1: key 'particles.count' must be an integer"));
	}
	gf_scene s;
	gf_scene_defaults(&s);
	CHECK(gf_scene_load_string("run: {seed: 1.5e19}", 19, "n", &s, err, sizeof err) == 0);
	CHECK(s.seed == 15000000000000000000ULL);
	CHECK(gf_scene_load_string("run: {seed: 2e19}", 17, "n", &s, err, sizeof err) == -EINVAL);
	CHECK(gf_scene_load_string("run: {seed: -0}", 15, "n", &s, err, sizeof err) == 0 && s.seed == 0);
	CHECK(gf_scene_load_string("shear: {rate: -.inf}", 20, "n", &s, err, sizeof err) == -EINVAL);
	CHECK(gf_scene_load_string("shear: {rate: .5}", 17, "n", &s, err, sizeof err) == 0);
	CHECK(s.shear_rate == 0.5);
	CHECK(gf_scene_load_string("shear: {rate: 2.}", 17, "n", &s, err, sizeof err) == 0);
	CHECK(s.shear_rate == 2);
	CHECK(gf_scene_load_string("particles: {init: crystal}", 26, "n", &s, err, sizeof err) == -EINVAL);
	CHECK(strstr(err, "one of random, lattice"));
}

static void test_set(void)
{
	gf_scene s, d;
	gf_scene_defaults(&s);
	CHECK(gf_scene_set(&s, "name=foo", err, sizeof err) == 0 && strcmp(s.name, "foo") == 0);
	CHECK(gf_scene_set(&s, "particles.count=4096", err, sizeof err) == 0 && s.count == 4096);
	CHECK(gf_scene_set(&s, "particles.count=1e4", err, sizeof err) == 0 && s.count == 10000);
	CHECK(gf_scene_set(&s, "particles.init=lattice", err, sizeof err) == 0);
	CHECK(s.init == GF_INIT_LATTICE);
	CHECK(gf_scene_set(&s, "collisions.restitution=0.9", err, sizeof err) == 0);
	CHECK(s.restitution == 0.9);
	CHECK(gf_scene_set(&s, "run.seed=18446744073709551615", err, sizeof err) == 0);
	CHECK(s.seed == UINT64_MAX);
	CHECK(gf_scene_set(&s, "observables=[stress]", err, sizeof err) == 0);
	CHECK(s.observables == GF_OBS_STRESS);
	CHECK(gf_scene_set(&s, "run.target_error={N1: 0.01, p: 2e-3}", err, sizeof err) == 0);
	CHECK(s.target_error[GF_AVG_N1] == 0.01 && s.target_error[GF_AVG_P] == 2e-3);
	CHECK(gf_scene_set(&s, "run.target_error={N1_k: 0.5}", err, sizeof err) == 0);
	CHECK(s.target_error[GF_AVG_N1] == 0 && s.target_error[GF_AVG_N1_K] == 0.5);
	CHECK(gf_scene_set(&s, "snapshots={keep: 7, every_seconds: 60}", err, sizeof err) == 0);
	CHECK(s.snap_keep == 7 && s.snap_every_seconds == 60);
	CHECK(gf_scene_set(&s, "run.target_error=", err, sizeof err) == 0);
	CHECK(s.target_error[GF_AVG_N1_K] == 0);
	CHECK(gf_scene_set(&s, "observables=[temperature, shear_rate]", err, sizeof err) == 0);
	CHECK(s.observables == (GF_OBS_TEMPERATURE | GF_OBS_SHEAR_RATE));

	static const struct {
		const char *set, *text;
	} bad[] = {
		{ "particles.count", "--set particles.count: an override must have the form KEY=VALUE" },
		{ "particles.cout=5", "--set particles.cout: unknown key 'particles.cout' (known keys of 'particles': count" },
		{ "=5", "unknown key" },
		{ "foo.bar=5", "--set foo.bar: unknown key 'foo.bar' (known keys: name" },
		{ "particles.count=many", "--set particles.count: key 'particles.count' must be an integer in [2, 100000000] (got many)." },
		{ "particles.count=1", "--set particles.count: key 'particles.count' must be an integer" },
		{ "particles.area_fraction=0.95", "(0, 0.9069) (got 0.95)" },
		{ "particles={count: 1}", "--set particles: key 'particles.count'" },
		{ "particles=5", "--set particles: key 'particles' must be a mapping" },
		{ "observables=[entropy]", "--set observables: unknown observable 'entropy'" },
		{ "observables=stress", "--set observables: key 'observables' must be a list" },
		{ "observables=[[stress]]", "must be a list of observable names (got a list as an item)." },
		{ "run.target_error={[N1]: 1}", "keys of 'run.target_error' must be average names (got a list)." },
		{ "run.target_error={N1: {a: 1}}", "'run.target_error.N1' must be a standard error > 0 (got a mapping)." },
		{ "run.target_error={N1: 0.01}", "'observables' lists 'stress'" },
		{ "run.target_error={X: 0.01}", "unknown average 'X'" },
		{ "run.target_error={T: 0}", "--set run.target_error: key 'run.target_error.T' must be" },
		{ "name=a/b", "--set name: key 'name' must be a string" },
		{ "name=\"a", "--set name: bad YAML syntax" },
		{ "name=# nothing", "--set name: key 'name' must have a value" },
		{ "name=a\n---\nb", "one YAML document" },
		{ "collisions.restitution=-0.5", "[0, 1] (got -0.5)" },
	};
	for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
		d = s;
		int r = gf_scene_set(&s, bad[i].set, err, sizeof err);
		if (r != -EINVAL || !strstr(err, bad[i].text)) {
			fprintf(stderr, "--set %s: rc %d, message: %s\n", bad[i].set, r, err);
			CHECK(0);
		}
		CHECK(same(&s, &d));
	}
}

static void test_validate(void)
{
	gf_scene s;
	gf_scene_defaults(&s);
	s.area_fraction = 0.95;
	CHECK(gf_scene_validate(&s, err, sizeof err) == -EINVAL);
	CHECK(strcmp(err, "key 'particles.area_fraction' must be a number in (0, 0.9069) (got 0.95).") == 0);
	gf_scene_defaults(&s);
	s.profile_bins = 1;
	CHECK(gf_scene_validate(&s, err, sizeof err) == -EINVAL && strstr(err, "'sampling.profile_bins'"));
	gf_scene_defaults(&s);
	s.gr_rmax = 1;
	CHECK(gf_scene_validate(&s, err, sizeof err) == -EINVAL && strstr(err, "(1, 1000]"));
	gf_scene_defaults(&s);
	s.series_every = 0;
	CHECK(gf_scene_validate(&s, err, sizeof err) == -EINVAL && strstr(err, "'sampling.series_every'"));
	gf_scene_defaults(&s);
	s.temperature = 0;
	CHECK(gf_scene_validate(&s, err, sizeof err) == -EINVAL && strstr(err, "> 0"));
	gf_scene_defaults(&s);
	s.measure = NAN;
	CHECK(gf_scene_validate(&s, err, sizeof err) == -EINVAL && strstr(err, "'run.measure'"));
	gf_scene_defaults(&s);
	s.init = 2;
	CHECK(gf_scene_validate(&s, err, sizeof err) == -EINVAL && strstr(err, "'particles.init'"));
	gf_scene_defaults(&s);
	s.observables = 1u << GF_OBS_COUNT;
	CHECK(gf_scene_validate(&s, err, sizeof err) == -EINVAL && strstr(err, "'observables'"));
	gf_scene_defaults(&s);
	s.name[0] = '\0';
	CHECK(gf_scene_validate(&s, err, sizeof err) == -EINVAL && strstr(err, "'name'"));
	gf_scene_defaults(&s);
	s.target_error[GF_AVG_P] = -1;
	CHECK(gf_scene_validate(&s, err, sizeof err) == -EINVAL && strstr(err, "p: -1"));

	/* which observable each target needs */
	static const struct {
		int avg;
		unsigned obs;
		int ok;
	} need[] = {
		{ GF_AVG_T, GF_OBS_TEMPERATURE, 1 },
		{ GF_AVG_T, GF_OBS_STRESS, 1 },
		{ GF_AVG_T, GF_OBS_SHEAR_RATE, 0 },
		{ GF_AVG_GAMMA_CAL, GF_OBS_SHEAR_RATE, 1 },
		{ GF_AVG_GAMMA_CAL, GF_OBS_STRESS, 0 },
		{ GF_AVG_THETA_AV, GF_OBS_COLLISION_ANGLES, 1 },
		{ GF_AVG_THETA_AV, GF_OBS_STRESS, 0 },
		{ GF_AVG_N1_C, GF_OBS_STRESS, 1 },
		{ GF_AVG_Z, GF_OBS_TEMPERATURE, 0 },
		{ GF_AVG_COLL_FREQ, GF_OBS_CRYSTAL, 0 },
		{ GF_AVG_DISSIPATION, GF_OBS_STRESS, 1 },
	};
	for (size_t i = 0; i < sizeof need / sizeof need[0]; i++) {
		gf_scene_defaults(&s);
		s.observables = need[i].obs;
		s.target_error[need[i].avg] = 0.01;
		int r = gf_scene_validate(&s, err, sizeof err);
		CHECK(need[i].ok ? r == 0 : r == -EINVAL && strstr(err, "'run.target_error'"));
	}
	int noshear[] = { GF_AVG_MU, GF_AVG_SHEAR_WORK, GF_AVG_F_MU };
	for (size_t i = 0; i < 3; i++) {
		gf_scene_defaults(&s);
		s.target_error[noshear[i]] = 0.01;
		CHECK(gf_scene_validate(&s, err, sizeof err) == 0);
		s.shear_rate = 0;
		CHECK(gf_scene_validate(&s, err, sizeof err) == -EINVAL && strstr(err, "'shear.rate'"));
	}
	gf_scene_defaults(&s);
	s.shear_rate = 0;
	s.target_error[GF_AVG_N1] = 0.01;
	CHECK(gf_scene_validate(&s, err, sizeof err) == 0);
	/* the early stops: >= 0, and the crystal stop needs the crystal status */
	gf_scene_defaults(&s);
	s.until_time = -1;
	CHECK(gf_scene_validate(&s, err, sizeof err) == -EINVAL && strstr(err, "'run.until_time'"));
	s.until_time = INFINITY;
	CHECK(gf_scene_validate(&s, err, sizeof err) == -EINVAL && strstr(err, "'run.until_time'"));
	gf_scene_defaults(&s);
	s.stop_after_crystal = 200;
	int key = -2, other = -2;
	CHECK(gf_scene_check(&s, &key, &other, err, sizeof err) == -EINVAL &&
	      strstr(err, "'run.stop_after_crystal'") && strstr(err, "'crystal'"));
	CHECK(key >= 0 && strcmp(gf_scene_keys[key].name, "run.stop_after_crystal") == 0);
	CHECK(other >= 0 && strcmp(gf_scene_keys[other].name, "observables") == 0);
	s.observables |= GF_OBS_CRYSTAL;
	CHECK(gf_scene_validate(&s, err, sizeof err) == 0);
	s.stop_after_crystal = -0.5;
	CHECK(gf_scene_validate(&s, err, sizeof err) == -EINVAL && strstr(err, "'run.stop_after_crystal'"));
}

int main(int argc, char **argv)
{
	gf_scene full;

	if (argc != 2) {
		fprintf(stderr, "usage: %s SCENES_DIR\n", argv[0]);
		return 2;
	}
	dir = argv[1];
	test_defaults();
	test_names();
	test_design_example();
	test_shipped_default();
	test_full(&full);
	test_empty();
	test_round_trip(&full);
	test_bad_files();
	test_bad_io();
	test_numbers();
	test_set();
	test_validate();
	printf("test-scene: all passed\n");
	return 0;
}
