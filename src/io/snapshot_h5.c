/* snapshot_h5.c - writes, checks, loads and prunes STATE_DIR/snapshots/snap-<collisions>.h5.
 *
 * Layout (documented in README.md, "Snapshots"):
 *   /h5md                     version = [1, 1]; creator {name, version}; author {name}
 *   /parameters               time, collisions, sigma, box_length, shear_rate,
 *                             restitution, area_fraction, le_offset (as results.h5),
 *                             format_version (= GF_STATE_VERSION), program_version
 *   /particles/all/position   N x 2, each disk at its own time (gf_engine_raw)
 *   /particles/all/velocity   N x 2, lab frame
 *   /particles/all/local_time N, each disk's own absolute time
 *   /particles/all/position_sync  N x 2, synchronous and wrapped, for viewers
 *   /particles/all/psi6       N, |psi6| of each disk in the synchronous state (gf_psi6)
 *   /particles/all/energy     N, |c - gamma y x|^2 / (2 sigma^2 gamma^2) per disk, synchronous
 *   /particles/all/box        dimension = 2, boundary = [periodic, periodic];
 *                             dataset edges = [1, 1]
 *   /granflow                 checksum, digest, state_bytes
 *   /granflow/scene           the resolved scene text (gf_scene_format)
 *   /granflow/state           the exact run state (gf_run_save_state), uint8
 *
 * Invariants a loaded file must satisfy, all checked before anything is
 * built: format_version == GF_STATE_VERSION; state_bytes equals the extent
 * of /granflow/state and is at most STATE_MAX; the scene text is at most
 * SCENE_MAX bytes; checksum == FNV-1a 64 over the state bytes followed by
 * the scene text bytes; the particle datasets have the scene's N rows; and
 * the rebuilt run's gf_run_digest equals the digest attribute.  The
 * particle datasets are copies for other tools; only /granflow/state is
 * read back into the run.
 */
#include "granflow/io.h"
#include "granflow/structure.h"
#include "h5util.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define STATE_MAX (16ull << 30) /* bytes of /granflow/state we accept */
#define SCENE_MAX (1u << 20)    /* bytes of scene text, as gf_scene_load_string */
#define SNAP_PREFIX "snap-"
#define SNAP_SUFFIX ".h5"
#define TMP_MARK ".tmp-"

typedef struct snap_ctx {
	gf_results_meta meta;
	size_t n;
	double *pos, *vel, *local_time, *pos_sync;
	double *psi6, *energy;   /* per disk, synchronous state: |psi6|, granular energy */
	void *state;
	size_t state_len;
	char *scene;
	size_t scene_len;
	uint64_t checksum, digest;
} snap_ctx;

/* FNV-1a 64 continued from h over n bytes. */
static uint64_t fnv1a(uint64_t h, const void *p, size_t n)
{
	const unsigned char *b = p;

	for (size_t i = 0; i < n; i++) {
		h ^= b[i];
		h *= 0x100000001b3ull;
	}
	return h;
}

static uint64_t snapshot_checksum(const void *state, size_t state_len, const char *scene,
				  size_t scene_len)
{
	return fnv1a(fnv1a(0xcbf29ce484222325ull, state, state_len), scene, scene_len);
}

/* ------------------------------------------------------------ directory */

static int has_suffix(const char *s, const char *suffix)
{
	size_t n = strlen(s), m = strlen(suffix);

	return n >= m && strcmp(s + n - m, suffix) == 0;
}

static int is_snapshot_name(const char *name)
{
	return strncmp(name, SNAP_PREFIX, strlen(SNAP_PREFIX)) == 0 &&
	       strlen(name) > strlen(SNAP_PREFIX) + strlen(SNAP_SUFFIX) &&
	       has_suffix(name, SNAP_SUFFIX);
}

static int name_cmp(const void *a, const void *b)
{
	return strcmp(*(char *const *)a, *(char *const *)b);
}

static void names_free(char **names, size_t n)
{
	for (size_t i = 0; i < n; i++)
		free(names[i]);
	free(names);
}

/* Names of the snap-*.h5 entries of dir, sorted by name (= by age, oldest
 * first).  -errno of opendir, or -ENOMEM. */
static int list_snapshots(const char *dir, char ***ret_names, size_t *ret_n)
{
	char **names = NULL, **grown;
	size_t n = 0, cap = 0;
	struct dirent *de;
	DIR *d;
	int r = 0;

	d = opendir(dir);
	if (!d)
		return -errno;
	while ((errno = 0, de = readdir(d))) {
		if (!is_snapshot_name(de->d_name))
			continue;
		if (n == cap) {
			cap = cap ? 2 * cap : 16;
			grown = realloc(names, cap * sizeof *names);
			if (!grown) {
				r = -ENOMEM;
				goto fail;
			}
			names = grown;
		}
		names[n] = strdup(de->d_name);
		if (!names[n]) {
			r = -ENOMEM;
			goto fail;
		}
		n++;
	}
	if (errno) {
		r = -errno;
		goto fail;
	}
	closedir(d);
	if (n > 1)
		qsort(names, n, sizeof *names, name_cmp);
	*ret_names = names;
	*ret_n = n;
	return 0;
fail:
	closedir(d);
	names_free(names, n);
	return r;
}

/* "<dir>/<name>" in a fresh buffer, or NULL. */
static char *path_join(const char *dir, const char *name)
{
	char *p = NULL;

	if (asprintf(&p, "%s/%s", dir, name) < 0)
		return NULL;
	return p;
}

/* Keep the newest max(keep, 2) snapshots and the one just written (name
 * `just`), remove older ones, and remove temporary files left by other
 * processes.  Best effort: a file that cannot be removed is skipped. */
static void prune(const char *dir, const char *just, int keep)
{
	char **names = NULL, *p, *end;
	size_t n = 0, i, nkeep = keep > 2 ? (size_t)keep : 2;
	struct dirent *de;
	const char *mark;
	long pid;
	DIR *d;

	if (list_snapshots(dir, &names, &n) == 0) {
		for (i = 0; i + nkeep < n; i++) {
			if (strcmp(names[i], just) == 0)
				continue;
			p = path_join(dir, names[i]);
			if (p)
				unlink(p);
			free(p);
		}
		names_free(names, n);
	}

	d = opendir(dir);
	if (!d)
		return;
	while ((de = readdir(d))) {
		mark = strstr(de->d_name, TMP_MARK);
		if (!mark)
			continue;
		errno = 0;
		pid = strtol(mark + strlen(TMP_MARK), &end, 10);
		if (errno == 0 && *end == '\0' && end != mark + strlen(TMP_MARK) &&
		    pid == (long)getpid())
			continue;
		p = path_join(dir, de->d_name);
		if (p)
			unlink(p);
		free(p);
	}
	closedir(d);
}

/* ------------------------------------------------------------ write */

static int write_particles(hid_t file, const snap_ctx *c, char *err, size_t errlen)
{
	static const char *const boundary[2] = {"periodic", "periodic"};
	static const double edges[2] = {1.0, 1.0};
	hsize_t dims[2] = {c->n, 2};
	hid_t particles, all, box;
	int r;

	particles = h5u_group(file, "particles", err, errlen);
	if (particles < 0)
		return (int)particles;
	all = h5u_group(particles, "all", err, errlen);
	if (all < 0) {
		r = (int)all;
		goto close_particles;
	}
	if ((r = h5u_dataset(all, "position", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 2, dims,
			     c->pos, err, errlen)) < 0 ||
	    (r = h5u_dataset(all, "velocity", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 2, dims,
			     c->vel, err, errlen)) < 0 ||
	    (r = h5u_dataset_double(all, "local_time", c->local_time, c->n, err, errlen)) < 0 ||
	    (r = h5u_dataset(all, "position_sync", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 2, dims,
			     c->pos_sync, err, errlen)) < 0 ||
	    (r = h5u_dataset_double(all, "psi6", c->psi6, c->n, err, errlen)) < 0 ||
	    (r = h5u_dataset_double(all, "energy", c->energy, c->n, err, errlen)) < 0)
		goto close_all;
	box = h5u_group(all, "box", err, errlen);
	if (box < 0) {
		r = (int)box;
		goto close_all;
	}
	/* H5MD 1.1: dimension and boundary are attributes, edges an element
	 * (here a fixed dataset); Lees-Edwards has no H5MD name, see
	 * /parameters le_offset and shear_rate. */
	if ((r = h5u_attr_int(box, "dimension", 2, err, errlen)) == 0 &&
	    (r = h5u_attr_string_array(box, "boundary", boundary, 2, err, errlen)) == 0)
		r = h5u_dataset_double(box, "edges", edges, 2, err, errlen);
	H5Gclose(box);
close_all:
	H5Gclose(all);
close_particles:
	H5Gclose(particles);
	return r;
}

static int write_granflow(hid_t file, const snap_ctx *c, char *err, size_t errlen)
{
	hsize_t dim = c->state_len;
	hid_t g;
	int r;

	g = h5u_group(file, "granflow", err, errlen);
	if (g < 0)
		return (int)g;
	if ((r = h5u_attr_uint64(g, "checksum", c->checksum, err, errlen)) < 0 ||
	    (r = h5u_attr_uint64(g, "digest", c->digest, err, errlen)) < 0 ||
	    (r = h5u_attr_uint64(g, "state_bytes", (uint64_t)c->state_len, err, errlen)) < 0 ||
	    (r = h5u_dataset_string(g, "scene", c->scene, err, errlen)) < 0)
		goto close_group;
	r = h5u_dataset(g, "state", H5T_STD_U8LE, H5T_NATIVE_UINT8, 1, &dim, c->state, err,
			errlen);
close_group:
	H5Gclose(g);
	return r;
}

/* /granflow@run_id, when the daemon has set one (gf_io_set_run_id). */
static int write_run_id(hid_t file, char *err, size_t errlen)
{
	hid_t g;
	int r;

	if (!*gf_io_run_id())
		return 0;
	g = h5u_open_group(file, "granflow", err, errlen);
	if (g < 0)
		return (int)g;
	r = h5u_attr_string(g, "run_id", gf_io_run_id(), err, errlen);
	H5Gclose(g);
	return r;
}

int gf_snapshot_read_run_id(const char *path, char *buf, size_t len, char *err, size_t errlen)
{
	struct stat st;
	hid_t file, g;
	int r;

	if (lstat(path, &st) < 0) {
		r = -errno;
		snprintf(err, errlen, "%s: %s", path, strerror(-r));
		return r;
	}
	if (!S_ISREG(st.st_mode)) {
		snprintf(err, errlen, "%s is not a regular file", path);
		return -EINVAL;
	}
	h5u_quiet();
	file = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
	if (file < 0) {
		snprintf(err, errlen, "HDF5 cannot open %s", path);
		return -EINVAL;
	}
	g = h5u_open_group(file, "granflow", err, errlen);
	if (g < 0) {
		H5Fclose(file);
		return -EINVAL;
	}
	if (H5Aexists(g, "run_id") <= 0) {
		r = -ENODATA;
		snprintf(err, errlen, "%s has no /granflow@run_id", path);
	} else {
		r = h5u_read_attr_string(g, "run_id", buf, len, err, errlen);
	}
	H5Gclose(g);
	H5Fclose(file);
	return r;
}

static int fill_snapshot(hid_t file, void *ctx, char *err, size_t errlen)
{
	const snap_ctx *c = ctx;
	hid_t par;
	int r;

	r = h5u_write_h5md(file, c->meta.program, c->meta.version, err, errlen);
	if (r < 0)
		return r;
	par = h5u_write_parameters(file, &c->meta, err, errlen);
	if (par < 0)
		return (int)par;
	if ((r = h5u_attr_int(par, "format_version", GF_STATE_VERSION, err, errlen)) == 0)
		r = h5u_attr_string(par, "program_version", c->meta.version, err, errlen);
	H5Gclose(par);
	if (r < 0)
		return r;
	if ((r = write_particles(file, c, err, errlen)) < 0 ||
	    (r = write_granflow(file, c, err, errlen)) < 0 ||
	    (r = write_run_id(file, err, errlen)) < 0)
		return r;
	return 0;
}

static void snap_ctx_done(snap_ctx *c)
{
	free(c->pos);
	free(c->vel);
	free(c->local_time);
	free(c->pos_sync);
	free(c->psi6);
	free(c->energy);
	free(c->state);
	free(c->scene);
}

/* Per-disk pictures of the synchronous state (positions pos_sync, lab
 * velocities v): |psi6| by gf_psi6 and the granular energy
 * |c - gamma y x|^2 / (2 sigma^2 gamma^2) about the imposed profile, in
 * units of sigma^2 gamma^2 like T (gamma -> 1 without shear), so the mean
 * over disks is the instantaneous T.  0, -ENOMEM or -EINVAL. */
static int snap_pictures(snap_ctx *c, const double *v, double off, double gamma)
{
	size_t n = c->n;
	double gs = gamma != 0.0 ? fabs(gamma) : 1.0, s2 = c->meta.sigma * c->meta.sigma;
	gf_structure_workspace *ws;
	double *im;
	int r;

	for (size_t i = 0; i < n; i++) {
		double cx = v[2 * i] - gamma * c->pos_sync[2 * i + 1], cy = v[2 * i + 1];
		c->energy[i] = (cx * cx + cy * cy) / (2.0 * s2 * gs * gs);
	}
	if (n > (size_t)INT32_MAX)
		return -EINVAL;
	ws = gf_structure_workspace_new((int)n);
	im = malloc(sizeof(double) * n);
	if (!ws || !im) {
		free(im);
		gf_structure_workspace_free(ws);
		return -ENOMEM;
	}
	r = gf_psi6(ws, c->pos_sync, (int)n, c->meta.sigma, off, c->psi6, im, NULL);
	for (size_t i = 0; r == 0 && i < n; i++)
		c->psi6[i] = hypot(c->psi6[i], im[i]);
	free(im);
	gf_structure_workspace_free(ws);
	return r;
}

/* Everything the file holds, taken from the run; 0, -ENOMEM, -EFBIG (state
 * too large) or -EDOM (the scene text does not read back to the run's
 * scene byte for byte). */
static int snap_ctx_fill(snap_ctx *c, gf_run *run)
{
	const gf_scene *s = gf_run_scene(run);
	gf_engine *e = gf_run_engine(run);
	int64_t n = gf_engine_n(e);
	char inner[512];
	gf_scene back;
	int len, r;

	if (n < 0)
		return -EINVAL;
	c->n = (size_t)n;
	c->meta = (gf_results_meta){
		.time = gf_engine_time(e), .collisions = gf_engine_collisions(e),
		.sigma = gf_engine_sigma(e), .box_length = 1.0, .shear_rate = s->shear_rate,
		.restitution = s->restitution, .area_fraction = s->area_fraction,
		.le_offset = gf_engine_le_offset(e), .program = "granflow",
		.version = GF_VERSION_STRING,
	};
	c->pos = malloc(sizeof(double) * 2 * (c->n ? c->n : 1));
	c->vel = malloc(sizeof(double) * 2 * (c->n ? c->n : 1));
	c->local_time = malloc(sizeof(double) * (c->n ? c->n : 1));
	c->pos_sync = malloc(sizeof(double) * 2 * (c->n ? c->n : 1));
	c->psi6 = malloc(sizeof(double) * (c->n ? c->n : 1));
	c->energy = malloc(sizeof(double) * (c->n ? c->n : 1));
	if (!c->pos || !c->vel || !c->local_time || !c->pos_sync || !c->psi6 || !c->energy)
		return -ENOMEM;
	gf_engine_raw(e, c->pos, c->vel, c->local_time);
	{
		/* synchronous lab velocities: a disk wrapped across y = +-1/2 has vx -+ gamma */
		double *vsync = malloc(sizeof(double) * 2 * (c->n ? c->n : 1));
		if (!vsync)
			return -ENOMEM;
		gf_engine_state(e, c->pos_sync, vsync);
		r = snap_pictures(c, vsync, c->meta.le_offset, s->shear_rate);
		free(vsync);
		if (r < 0)
			return r;
	}

	len = gf_scene_format(s, NULL, 0);
	if (len < 0 || (size_t)len > SCENE_MAX)
		return -EINVAL;
	c->scene = malloc((size_t)len + 1);
	if (!c->scene)
		return -ENOMEM;
	gf_scene_format(s, c->scene, (size_t)len + 1);
	c->scene_len = strlen(c->scene);
	c->meta.scene_text = c->scene;
	/* gf_run_load_state wants the very scene the run holds: refuse now
	 * what could never be loaded back (e.g. bytes after a name's NUL). */
	gf_scene_defaults(&back);
	if (gf_scene_load_string(c->scene, c->scene_len, "<snapshot>", &back, inner,
				 sizeof inner) < 0 || memcmp(&back, s, sizeof back) != 0)
		return -EDOM;

	r = gf_run_save_state(run, &c->state, &c->state_len);
	if (r < 0)
		return r;
	if (c->state_len > STATE_MAX)
		return -EFBIG;
	c->checksum = snapshot_checksum(c->state, c->state_len, c->scene, c->scene_len);
	c->digest = gf_run_digest(run);
	return 0;
}

int gf_snapshot_write(const char *state_dir, gf_run *run, int keep,
		      char *ret_path, size_t pathlen, char *err, size_t errlen)
{
	char *dir = NULL, *path = NULL, name[64];
	snap_ctx c = {0};
	int r;

	if (!state_dir || !*state_dir || !run) {
		snprintf(err, errlen, "Cannot write a snapshot: no state directory or run given.");
		return -EINVAL;
	}
	snprintf(name, sizeof name, SNAP_PREFIX "%015" PRIu64 SNAP_SUFFIX,
		 gf_engine_collisions(gf_run_engine(run)));
	dir = path_join(state_dir, "snapshots");
	path = dir ? path_join(dir, name) : NULL;
	if (!dir || !path) {
		r = -ENOMEM;
		snprintf(err, errlen, "Cannot write a snapshot in %s: out of memory.", state_dir);
		goto free_names;
	}
	if (ret_path && strlen(path) >= pathlen) {
		r = -ENAMETOOLONG;
		snprintf(err, errlen, "Cannot write %s: the path needs %zu bytes, %zu given.",
			 path, strlen(path) + 1, pathlen);
		goto free_names;
	}
	if (mkdir(dir, 0755) < 0 && errno != EEXIST) {
		r = -errno;
		snprintf(err, errlen, "Cannot write %s: mkdir of %s failed: %s.", path, dir,
			 strerror(-r));
		goto free_names;
	}
	r = snap_ctx_fill(&c, run);
	if (r < 0) {
		snprintf(err, errlen, "Cannot write %s: %s.", path,
			 r == -ENOMEM ? "out of memory collecting the run state" :
			 r == -EFBIG ? "the run state exceeds 16 GiB" :
			 r == -EDOM ? "the run's scene does not read back from its own text byte "
				      "for byte, so the snapshot could not be loaded" :
			 "the run state or scene cannot be serialized");
		if (r == -EDOM)
			r = -EINVAL;
		goto free_ctx;
	}
	r = h5u_write_file(path, fill_snapshot, &c, err, errlen);
	if (r < 0)
		goto free_ctx;
	prune(dir, name, keep);
	if (ret_path)
		snprintf(ret_path, pathlen, "%s", path);
free_ctx:
	snap_ctx_done(&c);
free_names:
	free(path);
	free(dir);
	return r;
}

/* ------------------------------------------------------------ load */

/* What a snapshot holds once its checks pass. */
typedef struct snap_data {
	void *state;
	size_t state_len;
	char *scene;
	size_t scene_len;
	uint64_t digest;
	hsize_t n_pos, n_vel, n_time; /* rows of the particle datasets */
} snap_data;

static void snap_data_done(snap_data *d)
{
	free(d->state);
	free(d->scene);
	memset(d, 0, sizeof *d);
}

/* Particle datasets: float, N x 2, N x 2, N; the row counts go to d. */
static int read_particles(hid_t file, snap_data *d, char *err, size_t errlen)
{
	hsize_t dims[2];
	hid_t particles, all;
	int r;

	particles = h5u_open_group(file, "particles", err, errlen);
	if (particles < 0)
		return (int)particles;
	all = h5u_open_group(particles, "all", err, errlen);
	if (all < 0) {
		r = (int)all;
		goto close_particles;
	}
	if ((r = h5u_dataset_shape(all, "position", H5T_FLOAT, 2, dims, err, errlen)) < 0)
		goto close_all;
	d->n_pos = dims[1] == 2 ? dims[0] : (hsize_t)-1;
	if ((r = h5u_dataset_shape(all, "velocity", H5T_FLOAT, 2, dims, err, errlen)) < 0)
		goto close_all;
	d->n_vel = dims[1] == 2 ? dims[0] : (hsize_t)-1;
	if ((r = h5u_dataset_shape(all, "local_time", H5T_FLOAT, 1, dims, err, errlen)) < 0)
		goto close_all;
	d->n_time = dims[0];
close_all:
	H5Gclose(all);
close_particles:
	H5Gclose(particles);
	return r;
}

/* /granflow: attributes, scene text, state bytes, and the checksum. */
static int read_granflow(hid_t file, snap_data *d, char *err, size_t errlen)
{
	uint64_t checksum, state_bytes;
	hid_t g;
	int r;

	g = h5u_open_group(file, "granflow", err, errlen);
	if (g < 0)
		return (int)g;
	if ((r = h5u_read_attr_uint64(g, "checksum", &checksum, err, errlen)) < 0 ||
	    (r = h5u_read_attr_uint64(g, "digest", &d->digest, err, errlen)) < 0 ||
	    (r = h5u_read_attr_uint64(g, "state_bytes", &state_bytes, err, errlen)) < 0)
		goto close_group;
	if (state_bytes == 0 || state_bytes > STATE_MAX || state_bytes > SIZE_MAX) {
		r = -EINVAL;
		snprintf(err, errlen, "attribute 'state_bytes' of /granflow is %" PRIu64
			 " (1 to 16 GiB allowed)", state_bytes);
		goto close_group;
	}
	r = h5u_read_dataset_string(g, "scene", SCENE_MAX, &d->scene, &d->scene_len, err,
				    errlen);
	if (r < 0)
		goto close_group;
	d->state_len = (size_t)state_bytes;
	r = h5u_read_dataset_bytes(g, "state", d->state_len, &d->state, err, errlen);
	if (r < 0)
		goto close_group;
	if (snapshot_checksum(d->state, d->state_len, d->scene, d->scene_len) != checksum) {
		r = -EINVAL;
		snprintf(err, errlen, "the checksum over /granflow/state and /granflow/scene "
			 "does not match (the file is damaged)");
	}
close_group:
	H5Gclose(g);
	return r;
}

/* /parameters: format and program versions. */
static int read_versions(hid_t file, char *err, size_t errlen)
{
	char version[64];
	int64_t format;
	hid_t g;
	int r;

	g = h5u_open_group(file, "parameters", err, errlen);
	if (g < 0)
		return (int)g;
	r = h5u_read_attr_int64(g, "format_version", &format, err, errlen);
	if (r == 0 && format != GF_STATE_VERSION) {
		r = -EINVAL;
		snprintf(err, errlen, "format_version is %" PRId64 " but this granflow reads "
			 "version %d only", format, GF_STATE_VERSION);
	}
	if (r == 0)
		r = h5u_read_attr_string(g, "program_version", version, sizeof version, err,
					 errlen);
	H5Gclose(g);
	return r;
}

/* Open path read-only and read everything the checks need into d. */
static int read_snapshot(const char *path, snap_data *d, char *err, size_t errlen)
{
	hid_t fapl, file;
	htri_t is_h5;
	int fd, r;

	/* open(2) first, so a missing or unreadable file reports its errno. */
	fd = open(path, O_RDONLY | O_CLOEXEC);
	if (fd < 0) {
		r = -errno;
		snprintf(err, errlen, "cannot open it: %s", strerror(-r));
		return r;
	}
	close(fd);
	h5u_quiet();
	is_h5 = H5Fis_hdf5(path);
	if (is_h5 <= 0) {
		snprintf(err, errlen, "it is not an HDF5 file");
		return -EINVAL;
	}
	fapl = H5Pcreate(H5P_FILE_ACCESS);
	if (fapl < 0) {
		snprintf(err, errlen, "H5Pcreate(H5P_FILE_ACCESS) failed");
		return -EIO;
	}
#if H5_VERSION_GE(1, 10, 7)
	H5Pset_file_locking(fapl, 1, 1);
#endif
	file = H5Fopen(path, H5F_ACC_RDONLY, fapl);
	H5Pclose(fapl);
	if (file < 0) {
		snprintf(err, errlen, "HDF5 cannot open it (truncated or damaged)");
		return -EINVAL;
	}
	if ((r = read_versions(file, err, errlen)) == 0 &&
	    (r = read_granflow(file, d, err, errlen)) == 0)
		r = read_particles(file, d, err, errlen);
	if (H5Fclose(file) < 0 && r == 0) {
		r = -EIO;
		snprintf(err, errlen, "H5Fclose failed");
	}
	if (r < 0)
		snap_data_done(d);
	return r;
}

int gf_snapshot_load(const char *path, gf_scene *ret_scene, gf_run **ret_run,
		     char *err, size_t errlen)
{
	char inner[512] = "", *origin = NULL;
	snap_data d = {0};
	gf_run *run = NULL;
	gf_scene scene;
	int r;

	if (!path || !*path || !ret_scene || !ret_run) {
		snprintf(err, errlen, "Cannot load a snapshot: no path given.");
		return -EINVAL;
	}
	r = read_snapshot(path, &d, inner, sizeof inner);
	if (r < 0) {
		/* Whatever HDF5 fails to read in a regular file is damage. */
		if (r == -EIO)
			r = -EINVAL;
		goto fail;
	}
	if (asprintf(&origin, "%s:/granflow/scene", path) < 0) {
		origin = NULL;
		r = -ENOMEM;
		snprintf(inner, sizeof inner, "out of memory");
		goto free_data;
	}
	gf_scene_defaults(&scene);
	r = gf_scene_load_string(d.scene, d.scene_len, origin, &scene, inner, sizeof inner);
	if (r < 0) {
		if (r != -ENOMEM)
			r = -EINVAL;
		goto free_data;
	}
	if (d.n_pos != (hsize_t)scene.count || d.n_vel != (hsize_t)scene.count ||
	    d.n_time != (hsize_t)scene.count) {
		r = -EINVAL;
		snprintf(inner, sizeof inner, "/particles/all does not hold %" PRId64
			 " disks as N x 2 position and velocity and N local_time", scene.count);
		goto free_data;
	}
	r = gf_run_load_state(&scene, d.state, d.state_len, &run, inner, sizeof inner);
	if (r < 0) {
		if (r != -ENOMEM)
			r = -EINVAL;
		goto free_data;
	}
	if (gf_run_digest(run) != d.digest) {
		r = -EINVAL;
		snprintf(inner, sizeof inner, "the loaded state does not reproduce the digest "
			 "recorded in /granflow");
		run = gf_run_free(run);
		goto free_data;
	}
	*ret_scene = scene;
	*ret_run = run;
free_data:
	snap_data_done(&d);
	free(origin);
fail:
	if (r < 0) {
		size_t n = strlen(inner);

		/* one sentence: drop a full stop the inner message brought */
		if (n && inner[n - 1] == '.')
			inner[n - 1] = '\0';
		snprintf(err, errlen, "snapshot %s: %s.", path, inner);
	}
	return r;
}

/* Append a formatted line to log (bounded, NUL-terminated). */
static void log_append(char *log, size_t loglen, const char *line)
{
	size_t used;

	if (!log || !loglen)
		return;
	used = strnlen(log, loglen);
	if (used >= loglen - 1)
		return;
	snprintf(log + used, loglen - used, "%s", line);
}

int gf_snapshot_load_latest(const char *state_dir, gf_scene *ret_scene, gf_run **ret_run,
			    char *ret_path, size_t pathlen, char *log, size_t loglen,
			    char *err, size_t errlen)
{
	char **names = NULL, *dir = NULL, *path = NULL, *line = NULL, inner[1024];
	size_t n = 0, i;
	int r;

	if (log && loglen)
		log[0] = '\0';
	if (!state_dir || !*state_dir || !ret_scene || !ret_run) {
		snprintf(err, errlen, "Cannot resume from the latest snapshot: no state directory given.");
		return -EINVAL;
	}
	dir = path_join(state_dir, "snapshots");
	if (!dir) {
		snprintf(err, errlen, "Cannot resume from the latest snapshot: out of memory.");
		return -ENOMEM;
	}
	r = list_snapshots(dir, &names, &n);
	if (r == -ENOENT || (r == 0 && n == 0)) {
		r = -ENOENT;
		snprintf(err, errlen, "Cannot resume from the latest snapshot: there is no "
			 "snapshot (snap-*.h5) in %s.", dir);
		goto free_names;
	}
	if (r < 0) {
		snprintf(err, errlen, "Cannot resume from the latest snapshot: cannot list %s: %s.",
			 dir, strerror(-r));
		goto free_names;
	}
	for (i = n; i-- > 0;) {
		path = path_join(dir, names[i]);
		if (!path) {
			r = -ENOMEM;
			snprintf(err, errlen, "Cannot resume from the latest snapshot: out of memory.");
			goto free_names;
		}
		if (ret_path && strlen(path) >= pathlen) {
			r = -ENAMETOOLONG;
			snprintf(err, errlen, "Cannot resume from %s: the path needs %zu bytes, "
				 "%zu given.", path, strlen(path) + 1, pathlen);
			goto free_names;
		}
		r = gf_snapshot_load(path, ret_scene, ret_run, inner, sizeof inner);
		if (r == 0) {
			if (ret_path)
				snprintf(ret_path, pathlen, "%s", path);
			goto free_names;
		}
		if (r == -ENOMEM) {
			snprintf(err, errlen, "%s", inner);
			goto free_names;
		}
		if (asprintf(&line, "skipping damaged %s\n", inner) >= 0) {
			log_append(log, loglen, line);
			free(line);
			line = NULL;
		}
		free(path);
		path = NULL;
	}
	r = -EINVAL;
	snprintf(err, errlen, "Cannot resume from the latest snapshot: all %zu snapshots in %s "
		 "are damaged, the newest being %s/%s.", n, dir, dir, names[n - 1]);
free_names:
	free(path);
	names_free(names, n);
	free(dir);
	return r;
}
