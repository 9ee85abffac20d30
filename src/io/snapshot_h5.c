/* snapshot_h5.c - writes, checks, loads and prunes STATE_DIR/snapshots/snap-<collisions>.h5.
 *
 * Layout (every state field: docs/state-format.md):
 *   /h5md                     version = [1, 1]; creator {name, version}; author {name}
 *   /parameters               time, collisions, sigma, box_length, shear_rate,
 *                             restitution, area_fraction, le_offset (as results.h5),
 *                             format_version (= GF_STATE_VERSION), program_version
 *   /particles/all/position   N x 2, each disk at its own time     } state fields
 *   /particles/all/velocity   N x 2, lab frame                     } (module
 *   /particles/all/local_time N, own time within the epoch; @origin } "particles"), by id
 *   /particles/all/position_sync  N x 2, synchronous and wrapped, for viewers
 *   /particles/all/psi6       N, |psi6| of each disk in the synchronous state (gf_psi6)
 *   /particles/all/energy     N, |c - gamma y x|^2 / (2 sigma^2 gamma^2) per disk, synchronous
 *   /particles/all/box        dimension = 2, boundary = [periodic, periodic];
 *                             dataset edges = [1, 1]
 *   /granflow                 checksum, digest, fields; run_id, parent_*,
 *                             cpu_seconds when the daemon set them (outside
 *                             the checksum and the digest)
 *   /granflow/scene           the resolved scene text (gf_scene_format)
 *   /granflow/state/<module>  one group per module of the state table
 *                             (include/granflow/state.h): scalars as
 *                             attributes, arrays as datasets, little-endian
 *                             fixed-width types
 *
 * The reading side (the checks a loaded file must pass, gf_snapshot_load*,
 * gf_snapshot_read_parent and _run_id) is in snapshot_read.c.
 */
#include "granflow/io.h"
#include "granflow/state.h"
#include "granflow/structure.h"
#include "h5util.h"
#include "snapshot_impl.h"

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

#define SNAP_PREFIX "snap-"
#define SNAP_SUFFIX ".h5"
#define TMP_MARK ".tmp-"

typedef struct snap_ctx {
	gf_results_meta meta;
	size_t n;
	double *pos_sync;
	double *psi6, *energy;   /* per disk, synchronous state: |psi6|, granular energy */
	double origin;           /* absolute time of local time 0 (local_time@origin) */
	gf_state *state;
	char *scene;
	size_t scene_len;
	uint64_t checksum, digest;
} snap_ctx;

uint64_t snapshot_checksum(const gf_state *state, const char *scene, size_t scene_len)
{
	return gf_fnv1a(gf_state_checksum(state, 0xcbf29ce484222325ull), scene, scene_len);
}

/* ------------------------------------------------------------ fields */

static hid_t file_type(int t)
{
	switch (t) {
	case GF_FT_F64: return H5T_IEEE_F64LE;
	case GF_FT_U64: return H5T_STD_U64LE;
	case GF_FT_I64: return H5T_STD_I64LE;
	case GF_FT_U32: return H5T_STD_U32LE;
	default: return H5T_STD_I32LE;
	}
}

hid_t snap_mem_type(int t)
{
	switch (t) {
	case GF_FT_F64: return H5T_NATIVE_DOUBLE;
	case GF_FT_U64: return H5T_NATIVE_UINT64;
	case GF_FT_I64: return H5T_NATIVE_INT64;
	case GF_FT_U32: return H5T_NATIVE_UINT32;
	default: return H5T_NATIVE_INT32;
	}
}

/* The group holding field f ("/granflow/state/<module>" or "/particles/all"). */
static void field_group(const gf_field *f, char *buf, size_t len)
{
	if (!strcmp(f->module, "particles"))
		snprintf(buf, len, "/particles/all");
	else
		snprintf(buf, len, "/granflow/state/%s", f->module);
}

/* Open (creating it and its parents when `create`) the group of f. */
hid_t snap_open_field_group(hid_t file, const gf_field *f, int create)
{
	char path[256];
	hid_t g, lcpl;

	field_group(f, path, sizeof path);
	h5u_quiet();
	g = H5Gopen2(file, path, H5P_DEFAULT);
	if (g >= 0 || !create)
		return g;
	lcpl = H5Pcreate(H5P_LINK_CREATE);
	if (lcpl < 0)
		return -1;
	H5Pset_create_intermediate_group(lcpl, 1);
	g = H5Gcreate2(file, path, lcpl, H5P_DEFAULT, H5P_DEFAULT);
	H5Pclose(lcpl);
	return g;
}

/* One field: a scalar as an attribute of its module's group, an array as a
 * dataset in it, stored with the field's little-endian fixed-width type. */
static int write_field(hid_t file, const gf_field *f, char *err, size_t errlen)
{
	hsize_t dims[2] = {f->dims[0], f->dims[1]};
	char path[256];
	hid_t g, s, a;
	int r = 0;

	g = snap_open_field_group(file, f, 1);
	if (g < 0) {
		gf_field_path(f, path, sizeof path);
		snprintf(err, errlen, "H5Gcreate2 failed for the group of %s", path);
		return -EIO;
	}
	if (f->rank > 0) {
		r = h5u_dataset(g, f->name, file_type(f->type), snap_mem_type(f->type), f->rank, dims,
				f->data, err, errlen);
		if (r == 0)
			r = h5u_dataset_unit(g, f->name, f->unit && *f->unit ? f->unit : "1", err, errlen);
	} else {
		s = H5Screate(H5S_SCALAR);
		a = s < 0 ? -1 : H5Acreate2(g, f->name, file_type(f->type), s, H5P_DEFAULT, H5P_DEFAULT);
		if (a < 0 || H5Awrite(a, snap_mem_type(f->type), f->data) < 0)
			r = h5u_fail(err, errlen, "H5Acreate2/H5Awrite", "attribute", g, f->name);
		if (a >= 0)
			H5Aclose(a);
		if (s >= 0)
			H5Sclose(s);
	}
	H5Gclose(g);
	return r;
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

void snap_names_free(char **names, size_t n)
{
	for (size_t i = 0; i < n; i++)
		free(names[i]);
	free(names);
}

/* Names of the snap-*.h5 entries of dir, sorted by name (= by age, oldest
 * first).  -errno of opendir, or -ENOMEM. */
int snap_list(const char *dir, char ***ret_names, size_t *ret_n)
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
	snap_names_free(names, n);
	return r;
}

/* "<dir>/<name>" in a fresh buffer, or NULL. */
char *snap_path_join(const char *dir, const char *name)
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

	if (snap_list(dir, &names, &n) == 0) {
		for (i = 0; i + nkeep < n; i++) {
			if (strcmp(names[i], just) == 0)
				continue;
			p = snap_path_join(dir, names[i]);
			if (p)
				unlink(p);
			free(p);
		}
		snap_names_free(names, n);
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
		p = snap_path_join(dir, de->d_name);
		if (p)
			unlink(p);
		free(p);
	}
	closedir(d);
}

/* ------------------------------------------------------------ write */

/* Every state field, then the origin of local_time. */
static int write_state(hid_t file, const snap_ctx *c, char *err, size_t errlen)
{
	size_t n = gf_state_count(c->state);
	hid_t d;
	int r;

	for (size_t k = 0; k < n; k++)
		if ((r = write_field(file, gf_state_at(c->state, k), err, errlen)) < 0)
			return r;
	d = H5Dopen2(file, "/particles/all/local_time", H5P_DEFAULT);
	if (d < 0)
		return h5u_fail(err, errlen, "H5Dopen2", "dataset", file, "/particles/all/local_time");
	r = h5u_attr_double(d, "origin", c->origin, err, errlen);
	H5Dclose(d);
	return r;
}

/* The pictures for viewers beside the state's particle datasets, and the box. */
static int write_particles(hid_t file, const snap_ctx *c, char *err, size_t errlen)
{
	static const char *const boundary[2] = {"periodic", "periodic"};
	static const double edges[2] = {1.0, 1.0};
	hsize_t dims[2] = {c->n, 2};
	hid_t all, box;
	int r;

	all = H5Gopen2(file, "/particles/all", H5P_DEFAULT);
	if (all < 0)
		return h5u_fail(err, errlen, "H5Gopen2", "group", file, "/particles/all");
	if ((r = h5u_dataset(all, "position_sync", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 2, dims,
			     c->pos_sync, err, errlen)) < 0 ||
	    (r = h5u_dataset_double(all, "psi6", c->psi6, c->n, err, errlen)) < 0 ||
	    (r = h5u_dataset_double(all, "energy", c->energy, c->n, err, errlen)) < 0 ||
	    (r = h5u_dataset_unit(all, "position_sync", "L", err, errlen)) < 0 ||
	    (r = h5u_dataset_unit(all, "psi6", "1", err, errlen)) < 0 ||
	    (r = h5u_dataset_unit(all, "energy", "sigma^2 gamma^2", err, errlen)) < 0)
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
	if (r == 0)
		r = h5u_dataset_unit(box, "edges", "L", err, errlen);
	H5Gclose(box);
close_all:
	H5Gclose(all);
	return r;
}

static int write_granflow(hid_t file, const snap_ctx *c, char *err, size_t errlen)
{
	hid_t g;
	int r;

	g = H5Gopen2(file, "/granflow", H5P_DEFAULT);
	if (g < 0)
		return h5u_fail(err, errlen, "H5Gopen2", "group", file, "/granflow");
	if ((r = h5u_attr_uint64(g, "checksum", c->checksum, err, errlen)) < 0 ||
	    (r = h5u_attr_uint64(g, "digest", c->digest, err, errlen)) < 0 ||
	    (r = h5u_attr_uint64(g, "fields", gf_state_count(c->state), err, errlen)) < 0)
		goto close_group;
	r = h5u_dataset_string(g, "scene", c->scene, err, errlen);
close_group:
	H5Gclose(g);
	return r;
}

/* /granflow@run_id, the parent and cpu_seconds, when the daemon has set them
 * (gf_io_set_run_id, gf_io_set_parent, gf_io_set_cpu_base). */
static int write_run_id(hid_t file, char *err, size_t errlen)
{
	hid_t g;
	int r;

	if (!*gf_io_run_id() && !gf_io_get_parent() && isnan(gf_io_cpu_seconds()))
		return 0;
	g = h5u_open_group(file, "granflow", err, errlen);
	if (g < 0)
		return (int)g;
	r = *gf_io_run_id() ? h5u_attr_string(g, "run_id", gf_io_run_id(), err, errlen) : 0;
	if (r == 0)
		r = h5u_write_parent(g, err, errlen);
	if (r == 0)
		r = h5u_write_cpu_seconds(g, err, errlen);
	H5Gclose(g);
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
	if ((r = write_state(file, c, err, errlen)) < 0 ||
	    (r = write_particles(file, c, err, errlen)) < 0 ||
	    (r = write_granflow(file, c, err, errlen)) < 0 ||
	    (r = write_run_id(file, err, errlen)) < 0)
		return r;
	return 0;
}

static void snap_ctx_done(snap_ctx *c)
{
	free(c->pos_sync);
	free(c->psi6);
	free(c->energy);
	gf_state_free(c->state);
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

/* Everything the file holds, taken from the run; 0, -ENOMEM or -EDOM (the scene text does not read back to the run's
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
	c->pos_sync = malloc(sizeof(double) * 2 * (c->n ? c->n : 1));
	c->psi6 = malloc(sizeof(double) * (c->n ? c->n : 1));
	c->energy = malloc(sizeof(double) * (c->n ? c->n : 1));
	if (!c->pos_sync || !c->psi6 || !c->energy)
		return -ENOMEM;
	r = gf_state_save(run, &c->state);
	if (r < 0)
		return r;
	c->origin = gf_engine_time_origin(e);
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

	c->checksum = snapshot_checksum(c->state, c->scene, c->scene_len);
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
	dir = snap_path_join(state_dir, "snapshots");
	path = dir ? snap_path_join(dir, name) : NULL;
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
