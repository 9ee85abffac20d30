/* test-snapshot.c - gf_snapshot_write/load/load_latest: exact continuation, keep rule, damaged files, failed writes. */
#include "granflow/io.h"
#include "granflow/state.h"
#include "granflow/structure.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <ftw.h>
#include <hdf5.h>
#include <inttypes.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "../check.h"
#include "../bruteforce.h"

/* Like CHECK, printing the message a failed call left. */
#define CHECKM(cond, msg)                                                             \
	do {                                                                          \
		if (!(cond)) {                                                        \
			fprintf(stderr, "%s:%d: CHECK failed: %s (%s)\n", __FILE__,   \
				__LINE__, #cond, (msg));                              \
			exit(1);                                                      \
		}                                                                     \
	} while (0)

#define NDISKS 200

static char err[2048];

/* No HDF5 object of any file may stay open after a snapshot call. */
static void check_no_open_ids(void)
{
	CHECK(H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL) == 0);
}

static void small_scene(gf_scene *s)
{
	gf_scene_defaults(s);
	s->count = NDISKS;
	s->equilibrate = 5;
	s->measure = 50;
	CHECKM(gf_scene_set(s, "name=snapshot-test", err, sizeof err) == 0, err);
}

static gf_run *new_run(void)
{
	gf_scene s;
	gf_run *r = NULL;

	small_scene(&s);
	CHECKM(gf_run_new(&s, &r, err, sizeof err) == 0, err);
	return r;
}

static uint64_t collisions(gf_run *r)
{
	return gf_engine_collisions(gf_run_engine(r));
}

static void step(gf_run *r, uint64_t n)
{
	CHECK(gf_run_step(r, n, 2.385) == 0);
}

static void run_to_end(gf_run *r)
{
	int guard = 0;

	while (gf_run_phase(r) != GF_PHASE_DONE) {
		CHECK(gf_run_phase(r) != GF_PHASE_FAILED);
		CHECK(gf_run_step(r, 997, 7.25) == 0);
		CHECK(++guard < 100000);
	}
}

/* ------------------------------------------------------------ files */

static char *make_tmpdir(void)
{
	char tmpl[] = "/tmp/granflow-snap-XXXXXX", *d;

	d = mkdtemp(tmpl);
	CHECK(d != NULL);
	d = strdup(d);
	CHECK(d != NULL);
	return d;
}

static int rm_one(const char *p, const struct stat *st, int flag, struct FTW *f)
{
	(void)st;
	(void)flag;
	(void)f;
	return remove(p);
}

static void rm_tree(char *dir)
{
	CHECK(nftw(dir, rm_one, 16, FTW_DEPTH | FTW_PHYS) == 0);
	free(dir);
}

static char *join(const char *a, const char *b)
{
	char *p;

	CHECK(asprintf(&p, "%s/%s", a, b) >= 0);
	return p;
}

static int file_exists(const char *p)
{
	struct stat st;

	return stat(p, &st) == 0;
}

static unsigned char *read_all(const char *p, size_t *ret_len)
{
	unsigned char *buf;
	struct stat st;
	FILE *f;

	CHECK(stat(p, &st) == 0);
	buf = malloc((size_t)st.st_size + 1);
	CHECK(buf != NULL);
	f = fopen(p, "rb");
	CHECK(f != NULL);
	CHECK(fread(buf, 1, (size_t)st.st_size, f) == (size_t)st.st_size);
	fclose(f);
	*ret_len = (size_t)st.st_size;
	return buf;
}

static void write_all(const char *p, const void *buf, size_t len)
{
	FILE *f = fopen(p, "wb");

	CHECK(f != NULL);
	CHECK(fwrite(buf, 1, len, f) == len);
	CHECK(fclose(f) == 0);
}

static void copy_file(const char *from, const char *to)
{
	size_t len;
	unsigned char *buf = read_all(from, &len);

	write_all(to, buf, len);
	free(buf);
}

/* Sorted entry names of dir (excluding . and ..); count in *ret_n. */
static int list_cmp(const void *a, const void *b)
{
	return strcmp(*(char *const *)a, *(char *const *)b);
}

static char **list_dir(const char *dir, size_t *ret_n)
{
	char **names = NULL;
	size_t n = 0;
	struct dirent *de;
	DIR *d = opendir(dir);

	CHECK(d != NULL);
	while ((de = readdir(d))) {
		if (!strcmp(de->d_name, ".") || !strcmp(de->d_name, ".."))
			continue;
		names = realloc(names, (n + 1) * sizeof *names);
		CHECK(names != NULL);
		names[n] = strdup(de->d_name);
		CHECK(names[n] != NULL);
		n++;
	}
	closedir(d);
	if (n > 1)
		qsort(names, n, sizeof *names, list_cmp);
	*ret_n = n;
	return names;
}

static void free_list(char **names, size_t n)
{
	for (size_t i = 0; i < n; i++)
		free(names[i]);
	free(names);
}

static void snap_name(char *buf, size_t len, uint64_t c)
{
	snprintf(buf, len, "snap-%015" PRIu64 ".h5", c);
}

/* ------------------------------------------------------------ helpers */

static int load(const char *path, gf_run **ret)
{
	gf_scene s;
	gf_run *r = NULL;
	int rc;

	err[0] = '\0';
	rc = gf_snapshot_load(path, &s, &r, err, sizeof err);
	check_no_open_ids();
	*ret = r;
	return rc;
}

/* A damaged or foreign file: -EINVAL, one sentence naming the file, and
 * nothing set. */
static void expect_invalid(const char *path, const char *word)
{
	gf_scene s, before;
	gf_run *r = (gf_run *)&s;
	int rc;

	memset(&s, 0xa5, sizeof s);
	before = s;
	err[0] = '\0';
	rc = gf_snapshot_load(path, &s, &r, err, sizeof err);
	check_no_open_ids();
	CHECKM(rc == -EINVAL, err);
	CHECK(r == (gf_run *)&s);
	CHECK(memcmp(&s, &before, sizeof s) == 0);
	CHECKM(strncmp(err, "snapshot ", 9) == 0 && strstr(err, path), err);
	CHECKM(!word || strstr(err, word), err);
	CHECK(err[strlen(err) - 1] == '.');
}

/* Byte offset of dataset name's data in the file, and its size in bytes. */
static void dataset_extent(const char *path, const char *name, haddr_t *ret_off, hsize_t *ret_len)
{
	hid_t f, d, s;

	f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
	CHECK(f >= 0);
	d = H5Dopen2(f, name, H5P_DEFAULT);
	CHECK(d >= 0);
	s = H5Dget_space(d);
	CHECK(s >= 0);
	*ret_len = H5Dget_storage_size(d);
	*ret_off = H5Dget_offset(d);
	CHECK(*ret_off != HADDR_UNDEF);
	H5Sclose(s);
	H5Dclose(d);
	H5Fclose(f);
}

static void flip_byte(const char *path, size_t off)
{
	size_t len;
	unsigned char *buf = read_all(path, &len);

	CHECK(off < len);
	buf[off] ^= 0x5a;
	write_all(path, buf, len);
	free(buf);
}

/* Replace attribute name of object obj by an int32 or uint64 value. */
static void patch_attr_int(const char *path, const char *obj, const char *name,
			   hid_t type, const void *v)
{
	hid_t f, o, s, a;

	f = H5Fopen(path, H5F_ACC_RDWR, H5P_DEFAULT);
	CHECK(f >= 0);
	o = H5Oopen(f, obj, H5P_DEFAULT);
	CHECK(o >= 0);
	CHECK(H5Adelete(o, name) >= 0);
	s = H5Screate(H5S_SCALAR);
	a = H5Acreate2(o, name, type, s, H5P_DEFAULT, H5P_DEFAULT);
	CHECK(a >= 0);
	CHECK(H5Awrite(a, type, v) >= 0);
	H5Aclose(a);
	H5Sclose(s);
	H5Oclose(o);
	CHECK(H5Fclose(f) >= 0);
}

static void delete_link(const char *path, const char *link)
{
	hid_t f = H5Fopen(path, H5F_ACC_RDWR, H5P_DEFAULT);

	CHECK(f >= 0);
	CHECK(H5Ldelete(f, link, H5P_DEFAULT) >= 0);
	CHECK(H5Fclose(f) >= 0);
}

/* The checksum a snapshot of st with scene text has. */
static uint64_t checksum_of(const gf_state *st, const char *scene)
{
	return gf_fnv1a(gf_state_checksum(st, 0xcbf29ce484222325ull), scene, strlen(scene));
}

/* Rewrite /granflow/scene with a consistent checksum for the state fields
 * of run: passes the file checks, so what remains is for the scene loader
 * and gf_state_load to refuse. */
static void rewrite_scene(const char *path, const gf_run *run, const char *scene)
{
	uint64_t sum;
	gf_state *st;
	hid_t f, g, s, d, t;

	f = H5Fopen(path, H5F_ACC_RDWR, H5P_DEFAULT);
	CHECK(f >= 0);
	g = H5Gopen2(f, "/granflow", H5P_DEFAULT);
	CHECK(g >= 0);
	CHECK(H5Ldelete(g, "scene", H5P_DEFAULT) >= 0);
	t = H5Tcopy(H5T_C_S1);
	H5Tset_size(t, strlen(scene) + 1);
	s = H5Screate(H5S_SCALAR);
	d = H5Dcreate2(g, "scene", t, s, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
	CHECK(d >= 0);
	CHECK(H5Dwrite(d, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, scene) >= 0);
	H5Dclose(d);
	H5Sclose(s);
	H5Tclose(t);
	H5Gclose(g);
	CHECK(H5Fclose(f) >= 0);
	CHECK(gf_state_save(run, &st) == 0);
	sum = checksum_of(st, scene);
	gf_state_free(st);
	patch_attr_int(path, "/granflow", "checksum", H5T_NATIVE_UINT64, &sum);
}

static hid_t mem_type_of(int t)
{
	switch (t) {
	case GF_FT_F64: return H5T_NATIVE_DOUBLE;
	case GF_FT_U64: return H5T_NATIVE_UINT64;
	case GF_FT_I64: return H5T_NATIVE_INT64;
	case GF_FT_U32: return H5T_NATIVE_UINT32;
	default: return H5T_NATIVE_INT32;
	}
}

/* Field f's group and values in file fh: compares type and values with f. */
static void check_field_in_file(hid_t fh, const gf_field *f)
{
	char path[256], group[256];
	size_t bytes = (size_t)gf_field_count(f) * gf_field_type_size(f->type);
	void *got = malloc(bytes ? bytes : 1);
	hid_t o, t;

	CHECK(got != NULL);
	gf_field_path(f, path, sizeof path);
	snprintf(group, sizeof group, "%.*s", (int)(strrchr(path, '/') - path), path);
	if (f->rank == 0) {
		o = H5Aopen_by_name(fh, group, f->name, H5P_DEFAULT, H5P_DEFAULT);
		CHECKF(o >= 0, "%s", path);
		t = H5Aget_type(o);
		CHECK(H5Aread(o, mem_type_of(f->type), got) >= 0);
	} else {
		o = H5Dopen2(fh, path, H5P_DEFAULT);
		CHECKF(o >= 0, "%s", path);
		t = H5Dget_type(o);
		if (bytes)
			CHECK(H5Dread(o, mem_type_of(f->type), H5S_ALL, H5S_ALL, H5P_DEFAULT, got) >= 0);
	}
	CHECKF(H5Tget_size(t) == gf_field_type_size(f->type) && H5Tget_order(t) == H5T_ORDER_LE &&
	       H5Tget_class(t) == (f->type == GF_FT_F64 ? H5T_FLOAT : H5T_INTEGER), "%s", path);
	CHECKF(memcmp(got, f->data, bytes) == 0, "%s", path);
	H5Tclose(t);
	if (f->rank == 0)
		H5Aclose(o);
	else
		H5Dclose(o);
	free(got);
}

static char *read_string_dataset(hid_t f, const char *name)
{
	hid_t d = H5Dopen2(f, name, H5P_DEFAULT), t;
	char *buf;

	CHECK(d >= 0);
	t = H5Dget_type(d);
	buf = calloc(1, H5Tget_size(t) + 1);
	CHECK(buf != NULL);
	CHECK(H5Dread(d, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf) >= 0);
	H5Tclose(t);
	H5Dclose(d);
	return buf;
}

static double attr_double(hid_t loc, const char *obj, const char *name)
{
	double v = NAN;

	CHECK(H5Aexists_by_name(loc, obj, name, H5P_DEFAULT) > 0);
	hid_t a = H5Aopen_by_name(loc, obj, name, H5P_DEFAULT, H5P_DEFAULT);
	CHECK(a >= 0);
	CHECK(H5Aread(a, H5T_NATIVE_DOUBLE, &v) >= 0);
	H5Aclose(a);
	return v;
}

static uint64_t attr_u64(hid_t loc, const char *obj, const char *name)
{
	uint64_t v = 0;
	hid_t a = H5Aopen_by_name(loc, obj, name, H5P_DEFAULT, H5P_DEFAULT);

	CHECK(a >= 0);
	CHECK(H5Aread(a, H5T_NATIVE_UINT64, &v) >= 0);
	H5Aclose(a);
	return v;
}

/* ------------------------------------------------------------ tests */

/* The file holds what the README says, with the run's values. */
/* Read the per-disk dataset name of f into got, checking its shape: NDISKS
 * values (cols 1) or NDISKS x cols. */
static void read_disk_doubles(hid_t f, const char *name, int cols, double *got)
{
	hsize_t dims[2];
	hid_t d = H5Dopen2(f, name, H5P_DEFAULT), s;
	CHECKF(d >= 0, "%s", name);
	s = H5Dget_space(d);
	if (cols == 1)
		CHECKF(H5Sget_simple_extent_dims(s, dims, NULL) == 1 && dims[0] == NDISKS, "%s", name);
	else
		CHECKF(H5Sget_simple_extent_dims(s, dims, NULL) == 2 && dims[0] == NDISKS &&
		       dims[1] == (hsize_t)cols, "%s", name);
	H5Sclose(s);
	CHECKF(H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, got) >= 0, "%s", name);
	H5Dclose(d);
}

static void test_layout(const char *path, gf_run *run)
{
	double *xy = malloc(sizeof(double) * 2 * NDISKS), *v = malloc(sizeof(double) * 2 * NDISKS);
	double *t = malloc(sizeof(double) * NDISKS), *got = malloc(sizeof(double) * 2 * NDISKS);
	gf_engine *e = gf_run_engine(run);
	int version[2] = {0, 0}, fmt = 0, dimension = 0;
	char *scene_text, *want_scene, bnd[2][16];
	hid_t f, d, a, tp;
	gf_state *state;
	int len;

	CHECK(xy && v && t && got);
	gf_engine_raw(e, xy, v, t);
	f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
	CHECK(f >= 0);

	a = H5Aopen_by_name(f, "/h5md", "version", H5P_DEFAULT, H5P_DEFAULT);
	CHECK(a >= 0 && H5Aread(a, H5T_NATIVE_INT, version) >= 0);
	H5Aclose(a);
	CHECK(version[0] == 1 && version[1] == 1);
	CHECK(H5Aexists_by_name(f, "/h5md/creator", "name", H5P_DEFAULT) > 0);
	CHECK(H5Aexists_by_name(f, "/h5md/author", "name", H5P_DEFAULT) > 0);

	CHECK(attr_double(f, "/parameters", "time") == gf_engine_time(e));
	CHECK(attr_u64(f, "/parameters", "collisions") == collisions(run));
	CHECK(attr_double(f, "/parameters", "sigma") == gf_engine_sigma(e));
	CHECK(attr_double(f, "/parameters", "box_length") == 1.0);
	CHECK(attr_double(f, "/parameters", "le_offset") == gf_engine_le_offset(e));
	CHECK(attr_double(f, "/parameters", "area_fraction") == gf_run_scene(run)->area_fraction);
	CHECK(attr_double(f, "/parameters", "restitution") == gf_run_scene(run)->restitution);
	CHECK(attr_double(f, "/parameters", "shear_rate") == gf_run_scene(run)->shear_rate);
	a = H5Aopen_by_name(f, "/parameters", "format_version", H5P_DEFAULT, H5P_DEFAULT);
	CHECK(a >= 0 && H5Aread(a, H5T_NATIVE_INT, &fmt) >= 0);
	H5Aclose(a);
	CHECK(fmt == GF_STATE_VERSION);
	CHECK(H5Aexists_by_name(f, "/parameters", "program_version", H5P_DEFAULT) > 0);

	read_disk_doubles(f, "/particles/all/position", 2, got);
	CHECK(memcmp(got, xy, sizeof(double) * 2 * NDISKS) == 0);
	d = H5Dopen2(f, "/particles/all/velocity", H5P_DEFAULT);
	CHECK(d >= 0 && H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, got) >= 0);
	CHECK(memcmp(got, v, sizeof(double) * 2 * NDISKS) == 0);
	H5Dclose(d);
	/* local_time: within the epoch, absolute = @origin + local_time exactly as the engine adds */
	d = H5Dopen2(f, "/particles/all/local_time", H5P_DEFAULT);
	CHECK(d >= 0 && H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, got) >= 0);
	H5Dclose(d);
	for (int i = 0; i < NDISKS; i++)
		CHECK(attr_double(f, "/particles/all/local_time", "origin") + got[i] == t[i]);
	gf_engine_state(e, xy, NULL);
	d = H5Dopen2(f, "/particles/all/position_sync", H5P_DEFAULT);
	CHECK(d >= 0 && H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, got) >= 0);
	CHECK(memcmp(got, xy, sizeof(double) * 2 * NDISKS) == 0);
	for (int i = 0; i < 2 * NDISKS; i++)
		CHECK(got[i] >= -0.5 && got[i] < 0.5);
	H5Dclose(d);

	/* |psi6| per disk: gf_psi6 on the synchronous state, with the offset */
	{
		gf_structure_workspace *ws = gf_structure_workspace_new(NDISKS);
		double re[NDISKS], im[NDISKS], vs[2 * NDISKS], kin[3], sum = 0, big = 0;
		double sig = gf_engine_sigma(e), gam = gf_run_scene(run)->shear_rate;
		double gs = gam != 0 ? fabs(gam) : 1.0;
		CHECK(ws != NULL);
		CHECK(gf_psi6(ws, xy, NDISKS, sig, gf_engine_le_offset(e), re, im, NULL) == 0);
		gf_structure_workspace_free(ws);
		read_disk_doubles(f, "/particles/all/psi6", 1, got);
		for (int i = 0; i < NDISKS; i++) {
			CHECK(got[i] == hypot(re[i], im[i]));
			CHECK(got[i] >= 0 && got[i] <= 1 + 1e-12);
			big += got[i] > 0.7;
		}
		/* granular energy per disk about the imposed profile; its mean is T */
		gf_engine_state(e, NULL, vs);
		read_disk_doubles(f, "/particles/all/energy", 1, got);
		for (int i = 0; i < NDISKS; i++) {
			double cx = vs[2 * i] - gam * xy[2 * i + 1], cy = vs[2 * i + 1];
			double want = (cx * cx + cy * cy) / (2 * sig * sig * gs * gs);
			CHECK(fabs(got[i] - want) <= 1e-12 * want);
			sum += got[i];
		}
		gf_engine_kinetic(e, kin);
		double T = (kin[0] + kin[2]) / (2.0 * NDISKS * sig * sig * gs * gs);
		CHECK(fabs(sum / NDISKS - T) <= 1e-9 * T);
		printf("snapshot pictures: mean energy %.6f = T %.6f; %.0f of %d disks with |psi6| > 0.7\n",
		       sum / NDISKS, T, big, NDISKS);
	}

	a = H5Aopen_by_name(f, "/particles/all/box", "dimension", H5P_DEFAULT, H5P_DEFAULT);
	CHECK(a >= 0 && H5Aread(a, H5T_NATIVE_INT, &dimension) >= 0);
	H5Aclose(a);
	CHECK(dimension == 2);
	a = H5Aopen_by_name(f, "/particles/all/box", "boundary", H5P_DEFAULT, H5P_DEFAULT);
	CHECK(a >= 0);
	tp = H5Tcopy(H5T_C_S1);
	H5Tset_size(tp, sizeof bnd[0]);
	H5Tset_cset(tp, H5T_CSET_UTF8);
	CHECK(H5Aread(a, tp, bnd) >= 0);
	H5Tclose(tp);
	H5Aclose(a);
	CHECK(!strcmp(bnd[0], "periodic") && !strcmp(bnd[1], "periodic"));
	d = H5Dopen2(f, "/particles/all/box/edges", H5P_DEFAULT);
	CHECK(d >= 0 && H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, got) >= 0);
	CHECK(got[0] == 1.0 && got[1] == 1.0);
	H5Dclose(d);

	/* the scene text and the exact state buffer */
	scene_text = read_string_dataset(f, "/granflow/scene");
	len = gf_scene_format(gf_run_scene(run), NULL, 0);
	want_scene = malloc((size_t)len + 1);
	CHECK(want_scene != NULL);
	gf_scene_format(gf_run_scene(run), want_scene, (size_t)len + 1);
	CHECK(strcmp(scene_text, want_scene) == 0);
	/* every state field, at its path, with its type and values */
	CHECK(gf_state_save(run, &state) == 0);
	for (size_t k = 0; k < gf_state_count(state); k++)
		check_field_in_file(f, gf_state_at(state, k));
	CHECK(attr_u64(f, "/granflow", "fields") == gf_state_count(state));
	CHECK(attr_u64(f, "/granflow", "digest") == gf_run_digest(run));
	CHECK(attr_u64(f, "/granflow", "checksum") == checksum_of(state, want_scene));
	printf("snapshot layout: %zu state fields at their paths with their types\n", gf_state_count(state));
	gf_state_free(state);
	free(scene_text);
	free(want_scene);
	CHECK(H5Fclose(f) >= 0);
	free(xy);
	free(v);
	free(t);
	free(got);
}

/* Write part way, load, continue both: bitwise the same run. */
static void test_roundtrip(void)
{
	char *dir = make_tmpdir(), path[4096], want[64], *want_path;
	gf_report ra, rb;
	gf_run *run = new_run(), *copy = NULL;
	gf_scene s;
	int rc;

	step(run, 20 * NDISKS + 17);   /* into the measuring phase, mid-block */
	CHECK(gf_run_phase(run) == GF_PHASE_MEASURING);
	rc = gf_snapshot_write(dir, run, 3, path, sizeof path, err, sizeof err);
	check_no_open_ids();
	CHECKM(rc == 0, err);
	snap_name(want, sizeof want, collisions(run));
	want_path = join(dir, "snapshots");
	free(want_path);
	CHECK(asprintf(&want_path, "%s/snapshots/%s", dir, want) >= 0);
	CHECK(strcmp(path, want_path) == 0);
	CHECK(file_exists(path));
	free(want_path);
	test_layout(path, run);

	rc = gf_snapshot_load(path, &s, &copy, err, sizeof err);
	check_no_open_ids();
	CHECKM(rc == 0, err);
	CHECK(copy != NULL);
	CHECK(gf_run_digest(copy) == gf_run_digest(run));
	CHECK(collisions(copy) == collisions(run));
	CHECK(gf_run_phase(copy) == gf_run_phase(run));
	CHECK(s.count == NDISKS && strcmp(s.name, "snapshot-test") == 0);
	CHECK(memcmp(gf_run_scene(copy), gf_run_scene(run), sizeof s) == 0);

	run_to_end(run);
	run_to_end(copy);
	CHECK(gf_run_digest(copy) == gf_run_digest(run));
	gf_run_report(run, &ra);
	gf_run_report(copy, &rb);
	CHECK(ra.collisions == rb.collisions && ra.time == rb.time);
	CHECK(memcmp(ra.have, rb.have, sizeof ra.have) == 0);
	for (int i = 0; i < GF_AVG_COUNT; i++) {
		CHECK(memcmp(&ra.avg[i].mean, &rb.avg[i].mean, sizeof(double)) == 0);
		CHECK(memcmp(&ra.avg[i].err, &rb.avg[i].err, sizeof(double)) == 0);
	}
	CHECK(ra.have[GF_AVG_T] && isfinite(ra.avg[GF_AVG_T].mean));

	gf_run_free(run);
	gf_run_free(copy);
	rm_tree(dir);
}

/* keep: newest max(keep, 2) stay; same name overwritten; stale tmp removed. */
static void test_keep(void)
{
	char *dir = make_tmpdir(), *snaps, *p, name[64], path[4096], stale[128], ours[128];
	uint64_t at[6];
	char **names;
	size_t n;
	gf_run *run = new_run(), *back;
	int rc, k;

	for (k = 0; k < 5; k++) {
		step(run, 100 + 7 * (uint64_t)k);
		at[k] = collisions(run);
		rc = gf_snapshot_write(dir, run, 3, path, sizeof path, err, sizeof err);
		CHECKM(rc == 0, err);
		check_no_open_ids();
	}
	snaps = join(dir, "snapshots");
	names = list_dir(snaps, &n);
	CHECK(n == 3);
	for (k = 0; k < 3; k++) {
		snap_name(name, sizeof name, at[2 + k]);
		CHECK(strcmp(names[k], name) == 0);
	}
	free_list(names, n);

	/* the same collision count again: overwritten in place, still loads */
	rc = gf_snapshot_write(dir, run, 3, path, sizeof path, err, sizeof err);
	CHECKM(rc == 0, err);
	names = list_dir(snaps, &n);
	CHECK(n == 3);
	free_list(names, n);
	CHECKM(load(path, &back) == 0, err);
	CHECK(gf_run_digest(back) == gf_run_digest(run));
	gf_run_free(back);

	/* temporary files of other processes go, ours stay */
	snprintf(stale, sizeof stale, "%s/snap-000000000000001.h5.tmp-%d", snaps, 1 << 22);
	snprintf(ours, sizeof ours, "%s/snap-000000000000002.h5.tmp-%ld", snaps, (long)getpid());
	write_all(stale, "x", 1);
	write_all(ours, "y", 1);

	/* keep 1 means 2 */
	step(run, 50);
	at[5] = collisions(run);
	rc = gf_snapshot_write(dir, run, 1, NULL, 0, err, sizeof err);
	CHECKM(rc == 0, err);
	CHECK(!file_exists(stale));
	CHECK(file_exists(ours));
	CHECK(unlink(ours) == 0);
	names = list_dir(snaps, &n);
	CHECK(n == 2);
	snap_name(name, sizeof name, at[4]);
	CHECK(strcmp(names[0], name) == 0);
	snap_name(name, sizeof name, at[5]);
	CHECK(strcmp(names[1], name) == 0);
	free_list(names, n);

	/* the file just written stays even when newer names exist */
	p = join(snaps, "snap-999999999999999.h5");
	copy_file(path, p);
	free(p);
	p = join(snaps, "snap-999999999999998.h5");
	copy_file(path, p);
	free(p);
	step(run, 30);
	rc = gf_snapshot_write(dir, run, 2, path, sizeof path, err, sizeof err);
	CHECKM(rc == 0, err);
	CHECK(file_exists(path));
	names = list_dir(snaps, &n);
	CHECK(n == 3);
	free_list(names, n);

	/* ret_path too short: refused before anything is written */
	step(run, 30);
	snap_name(name, sizeof name, collisions(run));
	rc = gf_snapshot_write(dir, run, 2, path, 8, err, sizeof err);
	CHECK(rc == -ENAMETOOLONG);
	p = join(snaps, name);
	CHECK(!file_exists(p));
	free(p);

	free(snaps);
	gf_run_free(run);
	rm_tree(dir);
}

/* Replace field `name` of group `group` (a dataset, or an attribute if
 * attr) by one of file type `type` with rank/dims, filled with value v
 * converted by HDF5 (NaN stays NaN in a float type). */
static void replace_object(const char *path, const char *group, const char *name, int attr,
			   hid_t type, int rank, const hsize_t *dims, double v)
{
	hid_t f, g, sp, o;
	hsize_t n = 1;

	for (int k = 0; k < rank; k++)
		n *= dims[k];
	double *buf = malloc(sizeof(double) * (n ? n : 1));
	CHECK(buf != NULL);
	for (hsize_t k = 0; k < n; k++)
		buf[k] = v;
	f = H5Fopen(path, H5F_ACC_RDWR, H5P_DEFAULT);
	CHECK(f >= 0);
	g = H5Gopen2(f, group, H5P_DEFAULT);
	CHECK(g >= 0);
	CHECK((attr ? H5Adelete(g, name) : H5Ldelete(g, name, H5P_DEFAULT)) >= 0);
	sp = rank == 0 ? H5Screate(H5S_SCALAR) : H5Screate_simple(rank, dims, NULL);
	if (attr) {
		o = H5Acreate2(g, name, type, sp, H5P_DEFAULT, H5P_DEFAULT);
		CHECK(o >= 0 && H5Awrite(o, H5T_NATIVE_DOUBLE, buf) >= 0);
		H5Aclose(o);
	} else {
		o = H5Dcreate2(g, name, type, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
		CHECK(o >= 0 && (n == 0 || H5Dwrite(o, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf) >= 0));
		H5Dclose(o);
	}
	H5Sclose(sp);
	H5Gclose(g);
	CHECK(H5Fclose(f) >= 0);
	free(buf);
}

/* Set value number `at` of a state field in the file to v and make the
 * checksum consistent again, so that the bounds are what refuses it. */
static void patch_field_value(const char *path, const gf_run *run, const char *module,
			      const char *name, size_t at, double v)
{
	char fpath[256];
	gf_state *st;
	gf_field *f = NULL;
	hid_t fh, o;
	uint64_t sum;
	char *scene;

	CHECK(gf_state_save(run, &st) == 0);
	for (size_t k = 0; k < gf_state_count(st); k++) {
		gf_field *g = gf_state_at(st, k);
		if (!strcmp(g->module, module) && !strcmp(g->name, name))
			f = g;
	}
	CHECKF(f != NULL, "%s/%s", module, name);
	char *p = (char *)f->data + at * gf_field_type_size(f->type);
	switch (f->type) {
	case GF_FT_F64: memcpy(p, &v, 8); break;
	case GF_FT_U64: { uint64_t x = (uint64_t)v; memcpy(p, &x, 8); break; }
	case GF_FT_I64: { int64_t x = (int64_t)v; memcpy(p, &x, 8); break; }
	case GF_FT_U32: { uint32_t x = (uint32_t)v; memcpy(p, &x, 4); break; }
	default: { int32_t x = (int32_t)v; memcpy(p, &x, 4); break; }
	}
	fh = H5Fopen(path, H5F_ACC_RDWR, H5P_DEFAULT);
	CHECK(fh >= 0);
	gf_field_path(f, fpath, sizeof fpath);
	if (f->rank == 0) {
		char group[256];
		snprintf(group, sizeof group, "%.*s", (int)(strrchr(fpath, '/') - fpath), fpath);
		hid_t g = H5Gopen2(fh, group, H5P_DEFAULT);
		CHECK(g >= 0);
		CHECK(H5Adelete(g, f->name) >= 0);
		hid_t sp = H5Screate(H5S_SCALAR);
		hid_t t = f->type == GF_FT_F64 ? H5T_IEEE_F64LE : f->type == GF_FT_U64 ? H5T_STD_U64LE :
			  f->type == GF_FT_I64 ? H5T_STD_I64LE : f->type == GF_FT_U32 ? H5T_STD_U32LE : H5T_STD_I32LE;
		o = H5Acreate2(g, f->name, t, sp, H5P_DEFAULT, H5P_DEFAULT);
		CHECKF(o >= 0 && H5Awrite(o, mem_type_of(f->type), f->data) >= 0, "%s", fpath);
		H5Sclose(sp);
		H5Gclose(g);
		H5Aclose(o);
	} else {
		o = H5Dopen2(fh, fpath, H5P_DEFAULT);
		CHECK(o >= 0 && H5Dwrite(o, mem_type_of(f->type), H5S_ALL, H5S_ALL, H5P_DEFAULT, f->data) >= 0);
		H5Dclose(o);
	}
	scene = read_string_dataset(fh, "/granflow/scene");
	CHECK(H5Fclose(fh) >= 0);
	sum = checksum_of(st, scene);
	patch_attr_int(path, "/granflow", "checksum", H5T_NATIVE_UINT64, &sum);
	free(scene);
	gf_state_free(st);
}

/* Dataset name of the file at p replaced by one of 2^30 rows of type that
 * stores none of them (chunked, nothing written). */
static void crafted_extent(const char *p, const char *name, hid_t type)
{
	hsize_t big = (hsize_t)1 << 30, chunk = 1024;
	hid_t fh = H5Fopen(p, H5F_ACC_RDWR, H5P_DEFAULT), sp, dcpl, ds;
	CHECK(fh >= 0 && H5Ldelete(fh, name, H5P_DEFAULT) >= 0);
	sp = H5Screate_simple(1, &big, NULL);
	dcpl = H5Pcreate(H5P_DATASET_CREATE);
	CHECK(H5Pset_chunk(dcpl, 1, &chunk) >= 0);
	ds = H5Dcreate2(fh, name, type, sp, H5P_DEFAULT, dcpl, H5P_DEFAULT);
	CHECK(ds >= 0);
	H5Dclose(ds);
	H5Pclose(dcpl);
	H5Sclose(sp);
	CHECK(H5Fclose(fh) >= 0);
}

/* Field by field: wrong type, wrong shape, missing, out of range, NaN:
 * refused with a sentence naming the field. */
static void test_fields_damaged(void)
{
	char *dir = make_tmpdir(), path[4096], *p;
	unsigned char *buf;
	size_t len;
	gf_run *run = new_run();
	hsize_t d1[1] = {NDISKS}, d2[2] = {NDISKS, 3}, d3[1] = {NDISKS - 1};
	int rc, n = 0;

	step(run, 12 * NDISKS);
	rc = gf_snapshot_write(dir, run, 3, path, sizeof path, err, sizeof err);
	CHECKM(rc == 0, err);
	buf = read_all(path, &len);
	p = join(dir, "snap-000000000000100.h5");
	/* wrong type */
	write_all(p, buf, len);
	replace_object(p, "/granflow/state/disks", "ncoll", 0, H5T_IEEE_F64LE, 1, d1, 3);
	expect_invalid(p, "state field /granflow/state/disks/ncoll has type float64; the format says uint64");
	n++;
	/* a signed counter (negative here) is no counter: named, not reduced mod 2^32 */
	write_all(p, buf, len);
	replace_object(p, "/granflow/state/disks", "ev_pcount", 0, H5T_STD_I64LE, 1, d1, -1);
	expect_invalid(p, "state field /granflow/state/disks/ev_pcount has type int64; the format says uint64");
	n++;
	write_all(p, buf, len);
	replace_object(p, "/granflow/state/engine", "collisions", 1, H5T_STD_I64LE, 0, NULL, 3);
	expect_invalid(p, "state field /granflow/state/engine/collisions has type int64; the format says uint64");
	n++;
	write_all(p, buf, len);
	replace_object(p, "/granflow/state/rng", "mt", 0, H5T_STD_U64LE, 1, (hsize_t[]){624}, 3);
	expect_invalid(p, "state field /granflow/state/rng/mt has type uint64; the format says uint32");
	n++;
	/* wrong shape */
	write_all(p, buf, len);
	replace_object(p, "/particles/all", "position", 0, H5T_IEEE_F64LE, 2, d2, 0.1);
	expect_invalid(p, "state field /particles/all/position has rank 2, shape [200][3]; [200][2] expected");
	n++;
	write_all(p, buf, len);
	replace_object(p, "/particles/all", "local_time", 0, H5T_IEEE_F64LE, 1, d3, 0);
	expect_invalid(p, "state field /particles/all/local_time has rank 1, 199 rows; [200] expected");
	n++;
	write_all(p, buf, len);
	replace_object(p, "/granflow/state/engine", "now", 1, H5T_IEEE_F64LE, 1, (hsize_t[]){2}, 0);
	expect_invalid(p, "state field /granflow/state/engine/now has rank 1; a scalar expected");
	n++;
	/* a crafted extent: 2^30 points of T that the file does not store */
	write_all(p, buf, len);
	crafted_extent(p, "/granflow/state/series/T/time", H5T_IEEE_F64LE);
	expect_invalid(p, "state field /granflow/state/series/T/time has 1073741824 rows, more than "
		       "the points pushed: its group's count is ");
	n++;
	/* a series holding more points than its count says: refused by that
	 * bound, before the points' memory is sized from the file (it used to
	 * be sized up to 2^40 points and refused only after the read) */
	write_all(p, buf, len);
	{
		int64_t count = -1;
		hid_t fh = H5Fopen(p, H5F_ACC_RDONLY, H5P_DEFAULT);
		hid_t g = H5Gopen2(fh, "/granflow/state/series/T", H5P_DEFAULT);
		hid_t a = H5Aopen(g, "count", H5P_DEFAULT);
		CHECK(a >= 0 && H5Aread(a, H5T_NATIVE_INT64, &count) >= 0 && count > 0);
		H5Aclose(a);
		H5Gclose(g);
		H5Fclose(fh);
		hsize_t more[1] = { (hsize_t)count + 10 };
		replace_object(p, "/granflow/state/series/T", "step", 0, H5T_STD_U64LE, 1, more, 400);
		replace_object(p, "/granflow/state/series/T", "time", 0, H5T_IEEE_F64LE, 1, more, 0.5);
		replace_object(p, "/granflow/state/series/T", "value", 0, H5T_IEEE_F64LE, 1, more, 0.5);
		char want[160];
		snprintf(want, sizeof want, "state field /granflow/state/series/T/step has %lld rows, more "
			 "than the points pushed: its group's count is %lld (the file is damaged)",
			 (long long)count + 10, (long long)count);
		expect_invalid(p, want);
		n++;
		/* with the count raised to match, a dataset that does not store its
		 * rows is damage too, named before any memory is taken for them */
		write_all(p, buf, len);
		replace_object(p, "/granflow/state/series/T", "count", 1, H5T_STD_I64LE, 0, NULL, 1073741824.0);
		crafted_extent(p, "/granflow/state/series/T/step", H5T_STD_U64LE);
		expect_invalid(p, "state field /granflow/state/series/T/step does not store its 1073741824 "
			       "rows (the file is damaged)");
		n++;
		/* a negative count is named as the file has it, not as the bound 0 */
		write_all(p, buf, len);
		replace_object(p, "/granflow/state/series/T", "count", 1, H5T_STD_I64LE, 0, NULL, -3.0);
		snprintf(want, sizeof want, "state field /granflow/state/series/T/step has %lld rows, more "
			 "than the points pushed: its group's count is -3 (the file is damaged)",
			 (long long)count);
		expect_invalid(p, want);
		n++;
	}
	/* missing */
	write_all(p, buf, len);
	{
		hid_t fh = H5Fopen(p, H5F_ACC_RDWR, H5P_DEFAULT);
		CHECK(fh >= 0 && H5Adelete_by_name(fh, "/granflow/state/engine", "now", H5P_DEFAULT) >= 0);
		CHECK(H5Fclose(fh) >= 0);
	}
	expect_invalid(p, "state field /granflow/state/engine/now is missing");
	n++;
	write_all(p, buf, len);
	delete_link(p, "/granflow/state/calendar/key");
	expect_invalid(p, "state field /granflow/state/calendar/key is missing");
	n++;
	write_all(p, buf, len);
	delete_link(p, "/granflow/state/blocks/main");
	expect_invalid(p, "state field /granflow/state/blocks/main/nvar is missing");
	n++;
	/* out of range, NaN (with a consistent checksum) */
	write_all(p, buf, len);
	patch_field_value(p, run, "disks", "ev_type", 17, 9);
	expect_invalid(p, "state field /granflow/state/disks/ev_type[17] is out of range: 9 (allowed 0 to 4)");
	n++;
	write_all(p, buf, len);
	patch_field_value(p, run, "rng", "mti", 0, 700);
	expect_invalid(p, "state field /granflow/state/rng/mti is out of range");
	n++;
	write_all(p, buf, len);
	patch_field_value(p, run, "particles", "velocity", 9, NAN);
	expect_invalid(p, "state field /particles/all/velocity[4][1] is not a number");
	n++;
	write_all(p, buf, len);
	patch_field_value(p, run, "engine/accum", "kin", 1, INFINITY);
	expect_invalid(p, "state field /granflow/state/engine/accum/kin[1] is infinite");
	n++;
	write_all(p, buf, len);
	patch_field_value(p, run, "disks", "id", 3, 4);
	expect_invalid(p, "outside 0..199 or twice");
	n++;
	/* the patch helper itself is right: the same value loads */
	write_all(p, buf, len);
	patch_field_value(p, run, "engine", "collisions", 0, (double)collisions(run));
	{
		gf_run *back;
		CHECKM(load(p, &back) == 0, err);
		gf_run_free(back);
	}
	printf("damaged fields: %d refused with the field named\n", n);
	CHECK(unlink(p) == 0);
	free(p);
	free(buf);
	gf_run_free(run);
	rm_tree(dir);
}

/* Damaged and foreign files are refused with a sentence naming them. */
static void test_damaged(void)
{
	char *dir = make_tmpdir(), path[4096], *p, *good_text;
	unsigned char *buf;
	size_t len, off, i;
	haddr_t soff;
	hsize_t slen;
	gf_run *run = new_run(), *back;
	uint64_t digest, u;
	int v, rc, refused = 0, loaded = 0;
	hid_t f;

	step(run, 12 * NDISKS);
	rc = gf_snapshot_write(dir, run, 3, path, sizeof path, err, sizeof err);
	CHECKM(rc == 0, err);
	digest = gf_run_digest(run);
	buf = read_all(path, &len);

	/* truncated to half */
	p = join(dir, "snap-000000000000100.h5");
	write_all(p, buf, len / 2);
	expect_invalid(p, NULL);
	/* empty */
	write_all(p, buf, 0);
	expect_invalid(p, NULL);
	/* text file with a snapshot's name */
	write_all(p, "granflow snapshot? no.\n", 23);
	expect_invalid(p, "not an HDF5 file");
	/* missing file: its errno */
	CHECK(unlink(p) == 0);
	CHECK(load(p, &back) == -ENOENT && strstr(err, p));

	/* one byte flipped inside the state data: the checksum says so */
	static const char *const flipped[3] = { "/particles/all/position", "/granflow/state/disks/ncoll",
						"/granflow/state/calendar/key" };
	for (i = 0; i < 6; i++) {
		dataset_extent(path, flipped[i % 3], &soff, &slen);
		CHECK(slen > 100 && soff + slen <= len);
		write_all(p, buf, len);
		flip_byte(p, (size_t)soff + (size_t)(slen * (2 * i + 1) / 12));
		expect_invalid(p, "checksum");
	}
	/* flips all over the file: refused, or (padding, viewer copies) the
	 * very same run; never a crash, never another run */
	for (off = 0; off < len; off += len / 97 + 1) {
		write_all(p, buf, len);
		flip_byte(p, off);
		rc = load(p, &back);
		if (rc == 0) {
			CHECK(gf_run_digest(back) == digest);
			gf_run_free(back);
			loaded++;
		} else {
			CHECKM(rc == -EINVAL && strstr(err, p), err);
			refused++;
		}
	}
	CHECK(refused > 0);
	printf("byte flips: %d refused, %d loaded the same run\n", refused, loaded);

	/* another format version */
	write_all(p, buf, len);
	v = GF_STATE_VERSION + 1;
	patch_attr_int(p, "/parameters", "format_version", H5T_NATIVE_INT, &v);
	expect_invalid(p, "format_version");
	/* version 1 (the byte dump): refused with a sentence saying so */
	write_all(p, buf, len);
	v = 1;
	patch_attr_int(p, "/parameters", "format_version", H5T_NATIVE_INT, &v);
	expect_invalid(p, "a version-1 snapshot cannot be resumed");
	/* format_version of a wrong type */
	write_all(p, buf, len);
	f = H5Fopen(p, H5F_ACC_RDWR, H5P_DEFAULT);
	CHECK(f >= 0 && H5Adelete_by_name(f, "/parameters", "format_version", H5P_DEFAULT) >= 0);
	CHECK(H5Fclose(f) >= 0);
	expect_invalid(p, "format_version");
	/* checksum stored as a signed integer: wrong type */
	write_all(p, buf, len);
	{
		int64_t sv = 5;
		patch_attr_int(p, "/granflow", "checksum", H5T_NATIVE_INT64, &sv);
	}
	expect_invalid(p, "checksum");
	/* checksum off by one */
	write_all(p, buf, len);
	f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
	CHECK(f >= 0);
	u = attr_u64(f, "/granflow", "checksum") + 1;
	CHECK(H5Fclose(f) >= 0);
	patch_attr_int(p, "/granflow", "checksum", H5T_NATIVE_UINT64, &u);
	expect_invalid(p, "checksum");
	/* digest not reproduced */
	write_all(p, buf, len);
	u = digest ^ 1;
	patch_attr_int(p, "/granflow", "digest", H5T_NATIVE_UINT64, &u);
	expect_invalid(p, "digest");
	/* missing datasets and groups */
	write_all(p, buf, len);
	delete_link(p, "/granflow/state");
	expect_invalid(p, "state");
	write_all(p, buf, len);
	delete_link(p, "/granflow/scene");
	expect_invalid(p, "scene");
	write_all(p, buf, len);
	delete_link(p, "/particles/all/velocity");
	expect_invalid(p, "velocity");
	write_all(p, buf, len);
	delete_link(p, "/granflow");
	expect_invalid(p, "granflow");

	/* consistent checksum but a scene the loaders refuse */
	f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
	CHECK(f >= 0);
	good_text = read_string_dataset(f, "/granflow/scene");
	H5Fclose(f);
	write_all(p, buf, len);
	rewrite_scene(p, run, "particles: {count: 1}\n");
	expect_invalid(p, ":/granflow/scene");
	/* a scene of another N than the state fields */
	write_all(p, buf, len);
	rewrite_scene(p, run, "particles: {count: 300}\n");
	expect_invalid(p, "disks");
	/* a scene of the same N but another seed: the configuration differs */
	write_all(p, buf, len);
	{
		char *other = NULL;
		CHECK(asprintf(&other, "%s\nrun: {seed: 4242}\n", good_text) >= 0);
		gf_scene sc;
		gf_scene_defaults(&sc);
		if (gf_scene_load_string(other, strlen(other), "x", &sc, err, sizeof err) == 0) {
			rewrite_scene(p, run, other);
			expect_invalid(p, "another");
		}
		free(other);
	}
	/* the rewritten file with the same content still loads: the patch
	 * helpers themselves are right */
	write_all(p, buf, len);
	rewrite_scene(p, run, good_text);
	CHECKM(load(p, &back) == 0, err);
	CHECK(gf_run_digest(back) == digest);
	gf_run_free(back);

	free(good_text);
	CHECK(unlink(p) == 0);
	free(p);
	free(buf);
	gf_run_free(run);
	rm_tree(dir);
}

/* latest: skips damaged newer files, says so; none: -ENOENT. */
static void test_latest(void)
{
	char *dir = make_tmpdir(), *snaps, path[4096] = "", got[4096], prev[4096], log[4096], *p;
	uint64_t prev_digest = 0;
	gf_scene s;
	gf_run *run = new_run(), *back = NULL;
	size_t len;
	unsigned char *buf;
	haddr_t soff;
	hsize_t slen;
	int k, rc;

	/* nothing at all: no snapshots dir, then an empty one */
	rc = gf_snapshot_load_latest(dir, &s, &back, got, sizeof got, log, sizeof log, err,
				     sizeof err);
	CHECK(rc == -ENOENT && back == NULL && strstr(err, dir));
	snaps = join(dir, "snapshots");
	CHECK(mkdir(snaps, 0755) == 0);
	rc = gf_snapshot_load_latest(dir, &s, &back, got, sizeof got, log, sizeof log, err,
				     sizeof err);
	CHECK(rc == -ENOENT && back == NULL && strstr(err, "no snapshot"));
	check_no_open_ids();

	for (k = 0; k < 3; k++) {
		step(run, 300);
		snprintf(prev, sizeof prev, "%s", path);
		if (k == 2)
			prev_digest = gf_run_digest(run);
		rc = gf_snapshot_write(dir, run, 5, path, sizeof path, err, sizeof err);
		CHECKM(rc == 0, err);
	}
	/* all good: the newest */
	rc = gf_snapshot_load_latest(dir, &s, &back, got, sizeof got, log, sizeof log, err,
				     sizeof err);
	CHECKM(rc == 0, err);
	CHECK(strcmp(got, path) == 0 && log[0] == '\0');
	CHECK(gf_run_digest(back) == gf_run_digest(run));
	back = gf_run_free(back);

	/* the newest damaged, plus a text file under an even newer name */
	dataset_extent(path, "/particles/all/velocity", &soff, &slen);
	flip_byte(path, (size_t)(soff + slen / 2));
	p = join(snaps, "snap-999999999999999.h5");
	write_all(p, "not hdf5\n", 9);
	strcpy(log, "stale text from the caller");
	rc = gf_snapshot_load_latest(dir, &s, &back, got, sizeof got, log, sizeof log, err,
				     sizeof err);
	check_no_open_ids();
	CHECKM(rc == 0, err);
	(void)prev_digest;
	CHECK(strcmp(got, prev) == 0);
	CHECK(strstr(log, "skipping damaged snapshot ") == log);
	CHECKM(strstr(log, path) && strstr(log, p) && strstr(log, "checksum"), log);
	CHECK(strstr(log, "stale text") == NULL);
	CHECK(log[strlen(log) - 1] == '\n');
	gf_run_free(back);
	back = NULL;

	/* every one damaged: -EINVAL naming the newest */
	buf = read_all(p, &len);
	free(buf);
	{
		char **names;
		size_t n, i;
		names = list_dir(snaps, &n);
		for (i = 0; i < n; i++) {
			char *q = join(snaps, names[i]);
			write_all(q, "x", 1);
			free(q);
		}
		free_list(names, n);
	}
	rc = gf_snapshot_load_latest(dir, &s, &back, NULL, 0, NULL, 0, err, sizeof err);
	CHECKM(rc == -EINVAL && back == NULL, err);
	CHECKM(strstr(err, "damaged") && strstr(err, "snap-999999999999999.h5"), err);

	free(p);
	free(snaps);
	gf_run_free(run);
	rm_tree(dir);
}

/* A write that fails leaves nothing behind and nothing older touched. */
static void test_write_failure(void)
{
	char *dir = make_tmpdir(), *snaps, path[4096], *p, **before, **after;
	size_t nb, na, i, la, lb;
	unsigned char *a, *b;
	gf_run *run = new_run();
	pid_t pid;
	int rc, status, k;

	step(run, 2 * NDISKS);
	/* a state directory that cannot hold one */
	rc = gf_snapshot_write("/proc/granflow-no-such-dir", run, 3, path, sizeof path, err,
			       sizeof err);
	CHECKM(rc < 0 && strstr(err, "/proc/granflow-no-such-dir"), err);
	CHECK(!file_exists("/proc/granflow-no-such-dir"));
	rc = gf_snapshot_write("/proc/self", run, 3, path, sizeof path, err, sizeof err);
	CHECKM(rc < 0 && strstr(err, "/proc/self/snapshots"), err);
	CHECK(!file_exists("/proc/self/snapshots"));
	/* snapshots is a file, not a directory */
	p = join(dir, "snapshots");
	write_all(p, "x", 1);
	rc = gf_snapshot_write(dir, run, 3, path, sizeof path, err, sizeof err);
	CHECKM(rc < 0 && strstr(err, p), err);
	CHECK(unlink(p) == 0);
	free(p);
	/* a state directory that does not exist */
	p = join(dir, "missing");
	rc = gf_snapshot_write(p, run, 3, path, sizeof path, err, sizeof err);
	CHECKM(rc == -ENOENT && strstr(err, p), err);
	CHECK(!file_exists(p));
	free(p);
	/* a scene that would not load back (bytes after the name's NUL):
	 * refused at write time, nothing left */
	{
		gf_scene js;
		gf_run *jr = NULL;
		char **names;
		size_t nn;

		small_scene(&js);
		memcpy(js.name, "ab\0junk", 8);
		CHECKM(gf_run_new(&js, &jr, err, sizeof err) == 0, err);
		rc = gf_snapshot_write(dir, jr, 3, path, sizeof path, err, sizeof err);
		CHECKM(rc == -EINVAL && strstr(err, "read back"), err);
		p = join(dir, "snapshots");
		names = list_dir(p, &nn);
		CHECK(nn == 0);
		free_list(names, nn);
		free(p);
		gf_run_free(jr);
	}
	check_no_open_ids();

	/* two good snapshots, then a file-size limit */
	for (k = 0; k < 2; k++) {
		step(run, 111);
		rc = gf_snapshot_write(dir, run, 3, path, sizeof path, err, sizeof err);
		CHECKM(rc == 0, err);
	}
	snaps = join(dir, "snapshots");
	before = list_dir(snaps, &nb);
	for (k = 0; k < 2; k++) {
		fflush(NULL);
		pid = fork();
		CHECK(pid >= 0);
		if (pid == 0) {
			struct rlimit rl = {.rlim_cur = 4096, .rlim_max = 4096};
			char cerr[1024];

			signal(SIGXFSZ, SIG_IGN);
			if (setrlimit(RLIMIT_FSIZE, &rl) != 0)
				_exit(2);
			/* k = 0: a new name; k = 1: overwrite the newest */
			if (k == 0 && gf_run_step(run, 77, 0) != 0)
				_exit(3);
			rc = gf_snapshot_write(dir, run, 3, NULL, 0, cerr, sizeof cerr);
			if (rc >= 0)
				_exit(4);
			if (!strstr(cerr, snaps))
				_exit(5);
			_exit(0);
		}
		CHECK(waitpid(pid, &status, 0) == pid);
		CHECK(WIFEXITED(status));
		CHECKM(WEXITSTATUS(status) == 0, "child write with RLIMIT_FSIZE");
		after = list_dir(snaps, &na);
		CHECK(na == nb);
		for (i = 0; i < na; i++) {
			CHECK(strcmp(before[i], after[i]) == 0);
			CHECK(strstr(after[i], ".tmp-") == NULL);
		}
		free_list(after, na);
	}
	/* the newest is byte for byte what it was and loads */
	p = join(snaps, before[nb - 1]);
	CHECK(strcmp(p, path) == 0);
	a = read_all(p, &la);
	{
		gf_run *back;
		CHECKM(load(p, &back) == 0, err);
		CHECK(gf_run_digest(back) == gf_run_digest(run));
		gf_run_free(back);
	}
	b = read_all(p, &lb);
	CHECK(la == lb && memcmp(a, b, la) == 0);
	free(a);
	free(b);
	free(p);
	free_list(before, nb);
	free(snaps);
	gf_run_free(run);
	rm_tree(dir);
}

/* ------------------------------------------------------------ fixtures */

/* The scene of tests/snapshot/fixtures/v3-n64.h5 (written by
 * `test-snapshot --write-fixture FILE` at GF_STATE_VERSION 3). */
static void fixture_scene(gf_scene *s)
{
	gf_scene_defaults(s);
	s->count = 64;
	s->equilibrate = 5;
	s->measure = 60;
	s->series_every = 50;
	s->observables = GF_OBS_TEMPERATURE | GF_OBS_SHEAR_RATE | GF_OBS_STRESS | GF_OBS_CRYSTAL;
	/* the fixture's own values of keys whose defaults may change later; a
	 * lattice start, which the default random start (melted by Monte Carlo
	 * above nu = 0.45) may change beneath it, is kept as it is */
	s->init = GF_INIT_LATTICE;
	s->snap_every_collisions = 1e6;
	s->snap_every_seconds = 0;
	s->snap_keep = 3;
	CHECKM(gf_scene_set(s, "name=fixture-v3", err, sizeof err) == 0, err);
}
#define FIXTURE_AT 1500   /* collisions when the fixture was written: measuring, mid-block */
/* gf_run_digest at the end of the fixture's run, recorded when the fixture
 * was written; a change that breaks old snapshots or the dynamics changes it.
 * Recorded again in session 7 (0xb5e53f4aba6049ab before): the shear mode's
 * sin and cos are computed otherwise since (check_same_run), its block sums
 * differ in their last bits, and the digest covers them. */
#define FIXTURE_DIGEST 0xd3db38e1093148f5ull

/* Write the snapshot of scene(s) at `at` collisions to file, then print the
 * digest the uninterrupted run ends with (to record). */
static void write_fixture_of(const char *file, void (*scene)(gf_scene *), uint64_t at)
{
	char *dir = make_tmpdir(), path[4096];
	gf_scene s;
	gf_run *r;

	scene(&s);
	CHECKM(gf_run_new(&s, &r, err, sizeof err) == 0, err);
	CHECK(gf_run_step(r, at, 1.0) == 0);
	CHECKM(gf_snapshot_write(dir, r, 2, path, sizeof path, err, sizeof err) == 0, err);
	copy_file(path, file);
	run_to_end(r);
	printf("fixture %s written at %llu collisions; final digest 0x%016llx after %llu\n", file,
	       (unsigned long long)at, (unsigned long long)gf_run_digest(r),
	       (unsigned long long)collisions(r));
	gf_run_free(r);
	rm_tree(dir);
}

/* The scene of the fixtures with histograms, v3-hist-n64.h5 (written by the
 * state-format-3 code, 512 blocks of g(r) and C(theta) sums) and
 * v4-hist-n64.h5 (format 4, 32 super-blocks): `test-snapshot
 * --write-fixture-hist FILE`.  Written after 37 blocks and part of the 38th,
 * so converting format 3's 512 blocks to 32 merges them and leaves a pending
 * block. */
static void fixture_hist_scene(gf_scene *s)
{
	fixture_scene(s);
	s->observables = GF_OBS_TEMPERATURE | GF_OBS_SHEAR_RATE | GF_OBS_STRESS | GF_OBS_PAIR_DISTRIBUTION |
			 GF_OBS_COLLISION_ANGLES;
	s->gr_bins = 40;
	s->gr_rmax = 4.0;
	s->angle_bins = 24;
	CHECKM(gf_scene_set(s, "name=fixture-hist", err, sizeof err) == 0, err);
}
#define FIXTURE_HIST_AT 1514

/* gf_run_digest at the end of the hist fixtures' run (by this code, state
 * format 4): v4-hist-n64.h5 continues to the uninterrupted run's, and so does
 * the format-3 v3-hist-n64.h5, converted: its 37 blocks of width 1 become 18
 * of width 2 and a pending one, the pairs summed as the 32-block store of an
 * uninterrupted run summed them (with wider format-3 blocks the sums may
 * differ in their last bits, the run then only by them). */
/* Recorded again in session 7 (0x4e168bcfcb5376c3 before), as FIXTURE_DIGEST:
 * the shear mode's and theta_av's sums differ in their last bits. */
#define FIXTURE_HIST_DIGEST 0xc5275cf3a33dfd98ull

/* A fixture written by older code, continued, against the uninterrupted
 * run of this code: the same events (engine digest) and every average the
 * same but for round-off.  Not bitwise: the fixtures hold the shear mode's
 * block sums (and theta_av's) of the collisions before they were written
 * as that code computed them, with glibc's sincos and atan2, which since
 * session 7 (src/observe/shear_rate.c, angles.c) are computed within 1.6
 * ulp by cheaper code; the mode's sums enter only the errors. */
static void check_same_run(gf_run *r, gf_run *ref, const char *what)
{
	gf_report a, b;
	CHECKF(gf_engine_digest(gf_run_engine(r)) == gf_engine_digest(gf_run_engine(ref)),
	       "%s: other events than the uninterrupted run's", what);
	gf_run_report(r, &a);
	gf_run_report(ref, &b);
	for (int k = 0; k < GF_AVG_COUNT; k++) {
		double m = a.avg[k].mean, n = b.avg[k].mean, e = a.avg[k].err, f = b.avg[k].err;
		CHECKF((isnan(m) && isnan(n)) || fabs(m - n) <= 1e-13 * fabs(n), "%s: average %d: %.17g, "
		       "uninterrupted %.17g", what, k, m, n);
		CHECKF((isnan(e) && isnan(f)) || fabs(e - f) <= 1e-9 * fabs(f), "%s: error of average %d: %.17g, "
		       "uninterrupted %.17g", what, k, e, f);
	}
}

/* Per bin of blocks/<mod> in a snapshot: the sums of its stored and pending
 * blocks (every elementary block added), into tot (nvar values). */
static int file_block_totals(const char *path, const char *mod, double *tot, int maxvar)
{
	char name[256];
	hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT), d, sp;
	hsize_t dims[2];
	CHECK(f >= 0);
	snprintf(name, sizeof name, "/granflow/state/blocks/%s/sum", mod);
	CHECK((d = H5Dopen2(f, name, H5P_DEFAULT)) >= 0);
	sp = H5Dget_space(d);
	CHECK(H5Sget_simple_extent_dims(sp, dims, NULL) == 2 && dims[1] <= (hsize_t)maxvar);
	H5Sclose(sp);
	double *all = malloc(sizeof(double) * dims[0] * dims[1]), pend[maxvar];
	CHECK(all && H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, all) >= 0);
	H5Dclose(d);
	snprintf(name, sizeof name, "/granflow/state/blocks/%s/pending", mod);
	CHECK((d = H5Dopen2(f, name, H5P_DEFAULT)) >= 0);
	CHECK(H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, pend) >= 0);
	H5Dclose(d);
	snprintf(name, sizeof name, "/granflow/state/blocks/%s", mod);
	uint64_t n = attr_u64(f, name, "n");
	for (hsize_t v = 0; v < dims[1]; v++) {
		tot[v] = pend[v];
		for (uint64_t q = 0; q < n; q++)
			tot[v] += all[q * dims[1] + v];
	}
	free(all);
	H5Fclose(f);
	return (int)dims[1];
}

/* The hist fixtures: format 4 continues exactly; format 3 is converted
 * (nothing of its histograms lost: C(theta) and g(r) are those of its
 * 512-block sums) and continues to its recorded digest. */
static void test_fixtures_hist(const char *dir)
{
	char *v4 = join(dir, "v4-hist-n64.h5"), *v3 = join(dir, "v3-hist-n64.h5");
	gf_scene s, want;
	gf_run *r, *ref;

	fixture_hist_scene(&want);
	CHECKM(gf_run_new(&want, &ref, err, sizeof err) == 0, err);
	CHECK(gf_run_step(ref, FIXTURE_HIST_AT, 1.0) == 0);
	run_to_end(ref);
	CHECKM(gf_snapshot_load(v4, &s, &r, err, sizeof err) == 0, err);
	CHECK(memcmp(&s, &want, sizeof s) == 0);
	run_to_end(r);
	check_same_run(r, ref, "fixture v4-hist");
	CHECKF(gf_run_digest(r) == FIXTURE_HIST_DIGEST, "fixture v4-hist continued to digest 0x%016llx, "
	       "recorded 0x%016llx", (unsigned long long)gf_run_digest(r), (unsigned long long)FIXTURE_HIST_DIGEST);
	gf_run_free(r);
	gf_run_free(ref);
	printf("fixture v4-hist: continued to digest 0x%016llx as recorded\n", (unsigned long long)FIXTURE_HIST_DIGEST);

	CHECKM(gf_snapshot_load(v3, &s, &r, err, sizeof err) == 0, err);
	CHECK(memcmp(&s, &want, sizeof s) == 0 && collisions(r) == FIXTURE_HIST_AT);
	int na = want.angle_bins, ng = want.gr_bins;
	double ta[na + 1], tg[ng + 1], x[ng], v[ng], e[ng], g[ng];
	CHECK(file_block_totals(v3, "angles", ta, na + 1) == na + 1);
	CHECK(file_block_totals(v3, "gr", tg, ng + 1) == ng + 1);
	CHECK(gf_run_hist(r, GF_HIST_CTHETA, x, v, e) == 0);
	for (int b = 0; b < na; b++)
		CHECKF(fabs(v[b] - ta[b] / ta[na] * na / M_PI) <= 1e-12 * v[b], "C(theta) bin %d: %.17g", b, v[b]);
	uint64_t cnt[ng];
	for (int b = 0; b < ng; b++)
		cnt[b] = (uint64_t)tg[b];
	CHECK(gf_gr_normalize(cnt, ng, want.gr_rmax, (int)want.count, want.area_fraction, (uint64_t)tg[ng], g) == 0);
	CHECK(gf_run_hist(r, GF_HIST_GR, x, v, e) == 0);
	for (int b = 0; b < ng; b++)
		CHECKF(fabs(v[b] - g[b]) <= 1e-12 * fabs(g[b]), "g(r) bin %d: %.17g, %.17g from the file", b, v[b], g[b]);
	run_to_end(r);
	CHECKF(gf_run_digest(r) == FIXTURE_HIST_DIGEST, "fixture v3-hist continued to digest 0x%016llx, "
	       "recorded 0x%016llx", (unsigned long long)gf_run_digest(r), (unsigned long long)FIXTURE_HIST_DIGEST);
	printf("fixture v3-hist: converted, C(theta) and g(r) as its 512-block sums; continued to 0x%016llx\n",
	       (unsigned long long)gf_run_digest(r));
	gf_run_free(r);
	free(v3);
	free(v4);
}

/* Issue 10: a snapshot is O(N + bins).  Snapshots with B, 2B and 4B bins of
 * both g(r) and C(theta): the histogram part doubles with the bins and is
 * about (32 super-blocks + 4 arrays) x 8 bytes per bin and histogram
 * (state format 4), far below the 512 blocks x 8 bytes of format 3. */
static void test_hist_size(void)
{
	enum { B = 2000 };
	char *dir = make_tmpdir(), path[4096];
	double size[3];
	for (int k = 0; k < 3; k++) {
		gf_scene s;
		gf_run *r;
		struct stat sb;
		gf_scene_defaults(&s);
		s.count = 64;
		s.equilibrate = 1;
		s.measure = 100;
		s.observables = GF_OBS_TEMPERATURE | GF_OBS_PAIR_DISTRIBUTION | GF_OBS_COLLISION_ANGLES;
		s.gr_bins = s.angle_bins = B << k;
		CHECKM(gf_run_new(&s, &r, err, sizeof err) == 0, err);
		CHECK(gf_run_step(r, 64 + 40 * 32, 1.0) == 0);   /* 40 blocks: the super-blocks merged */
		CHECKM(gf_snapshot_write(dir, r, 2, path, sizeof path, err, sizeof err) == 0, err);
		CHECK(stat(path, &sb) == 0);
		size[k] = (double)sb.st_size;
		gf_run_free(r);
	}
	double h1 = size[1] - size[0], h2 = size[2] - size[1], per_bin = h1 / B;
	printf("snapshot size with %d, %d, %d bins of g(r) and C(theta): %.0f, %.0f, %.0f bytes; "
	       "%.1f bytes per bin\n", B, 2 * B, 4 * B, size[0], size[1], size[2], per_bin);
	CHECKF(h2 <= 2.2 * h1 && h2 >= 1.8 * h1, "the histogram part grows from %.0f to %.0f bytes "
	       "when the bins double", h1, h2);
	CHECKF(per_bin <= 1.25 * 2 * (32 + 4) * 8, "%.1f bytes per bin", per_bin);
	CHECKF(per_bin < 0.1 * 2 * 512 * 8, "%.1f bytes per bin", per_bin);
	rm_tree(dir);
}

/* v5-lists-n64.h5: a format-5 snapshot in list mode without shear,
 * written by the code before NL_SKIN 0.6 (granflowd of main at 87f528a:
 * N = 64, nu = 0.8, e = 1, no shear, at 3000 collisions, measuring), whose
 * disks/cell are cells of that code's grid (lists of 1.5 sigma).  It
 * loads (the digest of the file's state), its run continues to the end,
 * each of its next 2000 collisions the brute force's. */
static void test_fixture_lists(const char *dir)
{
	char *p = join(dir, "v5-lists-n64.h5");
	gf_scene s;
	gf_run *r;
	CHECKM(gf_snapshot_load(p, &s, &r, err, sizeof err) == 0, err);
	CHECK(collisions(r) == 3000);
	gf_engine *g = gf_run_engine(r);
	int mism = bruteforce_mismatches(g, 2000);   /* (O(N^2) each: 2e3 of them) */
	CHECKF(mism == 0, "fixture v5-lists: %d of 2000 collisions not the brute force's", mism);
	gf_run_free(r);
	CHECKM(gf_snapshot_load(p, &s, &r, err, sizeof err) == 0, err);
	run_to_end(r);
	gf_run_free(r);
	free(p);
	printf("fixture v5-lists: a format-5 list-mode state of NL_SKIN 0.5 loads and continues "
	       "(2000 collisions as the brute force)\n");
}

/* v6-wide-n64.h5: a format-6 snapshot by a build of 64-bit collision
 * counters (main at 0341cfc, written by fixtures/make-v6-wide.c: N = 64,
 * nu = 0.5, sheared, cell mode, at 5000 collisions), every disk's ncoll
 * 2^32 or more.  It loads (its digest is the file's: the counters as
 * stored), the counters reduced mod 2^32, and continues bit for bit as that
 * build did: after WIDE_MORE collisions the digest is that build's state's
 * with its counters reduced, recorded by make-v6-wide. */
#define WIDE_AT 5000
#define WIDE_MORE 4000
#define WIDE_DIGEST 0x4d8eb7589da08f69ull
static void test_fixture_wide(const char *dir)
{
	char *p = join(dir, "v6-wide-n64.h5");
	uint64_t nc[64];
	hid_t f = H5Fopen(p, H5F_ACC_RDONLY, H5P_DEFAULT), d;
	CHECK(f >= 0 && (d = H5Dopen2(f, "/granflow/state/disks/ncoll", H5P_DEFAULT)) >= 0);
	CHECK(H5Dread(d, H5T_NATIVE_UINT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, nc) >= 0);
	H5Dclose(d);
	H5Fclose(f);
	int wide = 0;
	for (int i = 0; i < 64; i++)
		wide += nc[i] >> 32 != 0;
	CHECKF(wide == 64, "fixture v6-wide: %d of 64 counters of 2^32 or more", wide);
	gf_scene s;
	gf_run *r;
	CHECKM(gf_snapshot_load(p, &s, &r, err, sizeof err) == 0, err);
	CHECK(collisions(r) == WIDE_AT);
	step(r, WIDE_MORE);
	CHECKF(gf_run_digest(r) == WIDE_DIGEST, "fixture v6-wide continued to 0x%016llx, its writer's (counters "
	       "mod 2^32) 0x%016llx", (unsigned long long)gf_run_digest(r), (unsigned long long)WIDE_DIGEST);
	run_to_end(r);
	gf_run_free(r);
	free(p);
	printf("fixture v6-wide: 64 counters >= 2^32 of a 64-bit writer load (mod 2^32) and continue as "
	       "it did (0x%016llx after %d)\n", (unsigned long long)WIDE_DIGEST, WIDE_MORE);
}

/* The committed snapshots: version 3 loads and continues to the recorded
 * digest (and to an uninterrupted run's); version 1 is refused, saying so,
 * and version 2 (no shear-mode block sums) by its version. */
static void test_fixtures(const char *dir)
{
	char *v3 = join(dir, "v3-n64.h5"), *v2 = join(dir, "v2-n64.h5"), *v1 = join(dir, "v1-n64.h5");
	gf_scene s, want;
	gf_run *r, *ref;

	CHECKM(gf_snapshot_load(v3, &s, &r, err, sizeof err) == 0, err);
	fixture_scene(&want);
	CHECK(memcmp(&s, &want, sizeof s) == 0);
	CHECK(collisions(r) == FIXTURE_AT);
	run_to_end(r);
	CHECKM(gf_run_new(&want, &ref, err, sizeof err) == 0, err);
	CHECK(gf_run_step(ref, FIXTURE_AT, 1.0) == 0);
	run_to_end(ref);
	check_same_run(r, ref, "fixture v3");
	CHECKF(gf_run_digest(r) == FIXTURE_DIGEST, "fixture continued to digest 0x%016llx, recorded 0x%016llx",
	       (unsigned long long)gf_run_digest(r), (unsigned long long)FIXTURE_DIGEST);
	printf("fixture v3: continued from %d to %llu collisions, digest 0x%016llx as recorded\n", FIXTURE_AT,
	       (unsigned long long)collisions(r), (unsigned long long)gf_run_digest(r));
	gf_run_free(r);
	gf_run_free(ref);
	expect_invalid(v1, "a version-1 snapshot cannot be resumed");
	printf("fixture v1: refused: %s\n", err);
	expect_invalid(v2, "format_version is 2");
	printf("fixture v2: refused: %s\n", err);
	free(v1);
	free(v2);
	free(v3);
}

int main(int argc, char **argv)
{
	H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
	if (argc == 3 && !strcmp(argv[1], "--write-fixture")) {
		write_fixture_of(argv[2], fixture_scene, FIXTURE_AT);
		return 0;
	}
	if (argc == 3 && !strcmp(argv[1], "--write-fixture-hist")) {
		write_fixture_of(argv[2], fixture_hist_scene, FIXTURE_HIST_AT);
		return 0;
	}
	if (argc == 2) {
		test_fixtures(argv[1]);
		test_fixtures_hist(argv[1]);
		test_fixture_lists(argv[1]);
		test_fixture_wide(argv[1]);
		check_no_open_ids();
	}
	test_hist_size();
	test_roundtrip();
	printf("roundtrip ok\n");
	test_keep();
	printf("keep ok\n");
	test_damaged();
	test_fields_damaged();
	printf("damaged ok\n");
	test_latest();
	printf("latest ok\n");
	test_write_failure();
	printf("write failure ok\n");
	check_no_open_ids();
	printf("test-snapshot: all passed\n");
	return 0;
}
