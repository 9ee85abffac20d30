/* statedir.c - the state directory: its lock, stale temporaries, the run id
 * and --resume latest (docs/reliability.md). */
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "daemon.h"

/* ------------------------------------------------------------ state directory */

/* Take STATE_DIR/lock (flock, exclusive, for the life of the process) and
 * write our pid into it.  -EWOULDBLOCK with *ret_holder the pid written by
 * the process holding it (0 if unreadable), or -errno. */
int state_lock(const char *dir, int *ret_fd, long *ret_holder)
{
	char path[PATH_MAX + 16], buf[32];
	snprintf(path, sizeof(path), "%s/lock", dir);
	int fd = open(path, O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK, 0600);
	if (fd < 0)
		return -errno;
	if (flock(fd, LOCK_EX | LOCK_NB) < 0) {
		int e = errno;
		ssize_t n = pread(fd, buf, sizeof(buf) - 1, 0);
		buf[n > 0 ? n : 0] = 0;
		*ret_holder = strtol(buf, NULL, 10);
		close(fd);
		return e == EWOULDBLOCK ? -EWOULDBLOCK : -e;
	}
	int len = snprintf(buf, sizeof(buf), "%ld\n", (long)getpid());
	if (ftruncate(fd, 0) < 0 || pwrite(fd, buf, (size_t)len, 0) != len) {
		int e = errno;
		close(fd);
		return -e;
	}
	*ret_fd = fd;
	return 0;
}

/* Remove the temporary files (NAME.tmp-PID) that writers killed before
 * their rename left in dir; we hold the lock, so no live granflowd owns
 * any.  Only regular files are touched. */
void remove_stale_tmp(const char *dir)
{
	DIR *dp = opendir(dir);
	struct dirent *de;
	if (!dp)
		return;
	while ((de = readdir(dp))) {
		char path[PATH_MAX + 300];
		struct stat st;
		if (!strstr(de->d_name, ".tmp-"))
			continue;
		snprintf(path, sizeof(path), "%s/%s", dir, de->d_name);
		if (lstat(path, &st) < 0 || !S_ISREG(st.st_mode))
			continue;
		if (unlink(path) == 0)
			logmsg("removed %s, left by a writer that did not finish", path);
	}
	closedir(dp);
}

/* A fresh run id: 16 hex digits from getrandom, else from time and pid. */
void new_run_id(char *buf, size_t len)
{
	uint64_t x;
	if (getrandom(&x, sizeof(x), GRND_NONBLOCK) != (ssize_t)sizeof(x)) {
		struct timespec ts;
		clock_gettime(CLOCK_REALTIME, &ts);
		x = ((uint64_t)ts.tv_sec * 1000000007ull) ^ ((uint64_t)ts.tv_nsec << 20) ^
		    (uint64_t)getpid();
	}
	snprintf(buf, len, "%016llx", (unsigned long long)x);
}

/* STATE_DIR/run-id: the id of the run the directory holds ("" if none). */
void read_run_id_file(const char *dir, char *buf, size_t len)
{
	char path[PATH_MAX + 16];
	snprintf(path, sizeof(path), "%s/run-id", dir);
	buf[0] = 0;
	int fd = open(path, O_RDONLY | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK);
	if (fd < 0)
		return;
	struct stat st;
	ssize_t n = fstat(fd, &st) == 0 && S_ISREG(st.st_mode) ? read(fd, buf, len - 1) : -1;
	close(fd);
	buf[n > 0 ? n : 0] = 0;
	buf[strcspn(buf, " \t\r\n")] = 0;
}

int write_run_id_file(const char *dir, const char *id)
{
	char path[PATH_MAX + 16], tmp[PATH_MAX + 48];
	snprintf(path, sizeof(path), "%s/run-id", dir);
	snprintf(tmp, sizeof(tmp), "%s.tmp-%ld", path, (long)getpid());
	FILE *f = fopen(tmp, "w");
	if (!f)
		return -errno;
	int ok = fprintf(f, "%s\n", id) > 0;
	ok = fflush(f) == 0 && fsync(fileno(f)) == 0 && ok;
	if (fclose(f) != 0 || !ok || rename(tmp, path) < 0) {
		int e = errno ? errno : EIO;
		unlink(tmp);
		return -e;
	}
	return 0;
}

static int name_cmp(const void *a, const void *b)
{
	return strcmp(*(char *const *)a, *(char *const *)b);
}

/* The names snap-*.h5 in dir, sorted (so by collision count): 0, -ENOENT
 * (no directory), -ENOMEM.  Free with free_names. */
static int list_snapshots(const char *dir, char ***ret, size_t *ret_n)
{
	DIR *dp = opendir(dir);
	char **names = NULL;
	size_t n = 0, cap = 0;
	struct dirent *de;
	int rc = 0;
	if (!dp)
		return -ENOENT;
	while ((de = readdir(dp))) {
		size_t l = strlen(de->d_name);
		if (strncmp(de->d_name, "snap-", 5) || l < 9 || strcmp(de->d_name + l - 3, ".h5"))
			continue;
		if (n == cap) {
			cap = cap ? 2 * cap : 16;
			char **g = realloc(names, cap * sizeof(*g));
			if (!g) {
				rc = -ENOMEM;
				break;
			}
			names = g;
		}
		if (!(names[n] = strdup(de->d_name))) {
			rc = -ENOMEM;
			break;
		}
		n++;
	}
	closedir(dp);
	if (n > 1)
		qsort(names, n, sizeof(*names), name_cmp);
	*ret = names;
	*ret_n = n;
	return rc;
}

static void free_names(char **names, size_t n)
{
	for (size_t i = 0; i < n; i++)
		free(names[i]);
	free(names);
}

/* One candidate of --resume latest: 0 with the run loaded, 1 skipped (and
 * logged), 2 damaged (logged), -ENOMEM. */
static int try_snapshot(const char *dir, const char *name, const char *want_id,
			gf_scene *ret_scene, gf_run **ret_run, char *path, size_t pathlen,
			char *got, size_t gotlen, char *err, size_t errlen)
{
	char msg[2048], *end;
	struct stat st;
	if (snprintf(path, pathlen, "%s/%s", dir, name) >= (int)pathlen)
		return 1;
	if (lstat(path, &st) < 0 || !S_ISREG(st.st_mode)) {
		logmsg("skipping %s: not a regular file", path);
		return 1;
	}
	errno = 0;
	unsigned long long named = strtoull(name + 5, &end, 10);
	if (errno || end == name + 5 || strcmp(end, ".h5")) {
		logmsg("skipping %s: the name is not snap-<collisions>.h5", path);
		return 1;
	}
	int r = gf_snapshot_read_run_id(path, got, gotlen, msg, sizeof(msg));
	if (r < 0)
		got[0] = 0; /* none recorded; or the load below says what is wrong */
	if (r == 0 && want_id[0] && strcmp(got, want_id)) {
		logmsg("skipping %s: it belongs to run %s, this directory's run is %s", path, got, want_id);
		return 1;
	}
	gf_run *run = NULL;
	r = gf_snapshot_load(path, ret_scene, &run, msg, sizeof(msg));
	if (r == -ENOMEM) {
		snprintf(err, errlen, "%s", msg);
		return r;
	}
	if (r < 0) {
		logmsg("skipping damaged %s", msg);
		return 2;
	}
	uint64_t c = gf_engine_collisions(gf_run_engine(run));
	if (c != named) {
		logmsg("skipping %s: it holds the state at %llu collisions, not the %llu of its "
		       "name (a renamed or foreign snapshot)", path, (unsigned long long)c, named);
		gf_run_free(run);
		return 1;
	}
	*ret_run = run;
	return 0;
}

/* --resume latest: the newest snapshot under STATE_DIR/snapshots that is a
 * regular file, belongs to this directory's run (the id in STATE_DIR/run-id;
 * without that file, the newest consistent snapshot's), loads, and whose
 * name's collision count is the loaded state's.  Everything else is skipped
 * and logged; nothing is opened before lstat says it is a regular file.
 * 0 with the run, its path and run id ("" for a snapshot older than run
 * ids); -ENOENT if there is no usable snapshot and none was damaged;
 * -EINVAL if some were damaged and none usable; -ENOMEM. */
int resume_latest(const char *state_dir, const char *want_id, gf_scene *ret_scene,
		  gf_run **ret_run, char *ret_path, size_t pathlen, char *ret_id, size_t idlen,
		  char *err, size_t errlen)
{
	char dir[PATH_MAX + 16], path[4096], got[64];
	char **names = NULL;
	size_t n = 0;
	int rc, damaged = 0;
	snprintf(dir, sizeof(dir), "%s/snapshots", state_dir);
	rc = list_snapshots(dir, &names, &n);
	if (rc == -ENOENT) {
		snprintf(err, errlen, "no snapshot directory %s", dir);
		return rc;
	}
	if (rc == -ENOMEM) {
		snprintf(err, errlen, "out of memory listing %s", dir);
		free_names(names, n);
		return rc;
	}
	rc = -ENOENT;
	for (size_t i = n; rc == -ENOENT && i-- > 0;) {
		got[0] = 0;
		int r = try_snapshot(dir, names[i], want_id, ret_scene, ret_run, path, sizeof(path),
				     got, sizeof(got), err, errlen);
		if (r < 0) {
			rc = r;
		} else if (r == 0) {
			snprintf(ret_path, pathlen, "%s", path);
			snprintf(ret_id, idlen, "%s", got);
			rc = 0;
		} else {
			damaged += r == 2;
		}
	}
	if (rc == -ENOENT && damaged > 0) {
		snprintf(err, errlen, "Cannot resume from the latest snapshot: every snapshot of this "
			 "run in %s that could be read is damaged (%d of them)", dir, damaged);
		rc = -EINVAL;
	} else if (rc == -ENOENT) {
		snprintf(err, errlen, "no usable snapshot in %s", dir);
	}
	free_names(names, n);
	return rc;
}

/* 1 if STATE_DIR/snapshots holds a snap-*.h5 (a branch wants a directory of its own). */
int state_has_snapshots(const char *state_dir)
{
	char dir[PATH_MAX + 16];
	snprintf(dir, sizeof(dir), "%s/snapshots", state_dir);
	DIR *dp = opendir(dir);
	struct dirent *de;
	int found = 0;
	if (!dp)
		return 0;
	while (!found && (de = readdir(dp))) {
		size_t l = strlen(de->d_name);
		found = !strncmp(de->d_name, "snap-", 5) && l > 8 && !strcmp(de->d_name + l - 3, ".h5");
	}
	closedir(dp);
	return found;
}
