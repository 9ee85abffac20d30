/* killshim.c - LD_PRELOAD library that SIGKILLs the process at its K-th write to the series store.
 *
 * For tests/daemon/test-longrun-kill.sh.  It wraps the calls that change a
 * file (write, pwrite, ftruncate, fsync, fdatasync, rename) made through the
 * dynamic linker, by granflowd itself and by libhdf5 alike, and counts those
 * on a file whose path contains GF_KILLSHIM_MATCH (default "/series": the
 * raw files in series.d/, series.h5 and its temporary file).  At event
 * number GF_KILLSHIM_AT (1 = the first) it kills the process with SIGKILL,
 * nothing flushed, per GF_KILLSHIM_MODE:
 *   before  the call is not made,
 *   torn    a write or pwrite of more than one byte writes its first half,
 *           then the kill (a torn write; other calls: as before),
 *   after   the call is made, then the kill.
 * Before dying it writes one line to stderr: "killshim: SIGKILL at event K
 * (MODE): CALL PATH [bytes]".  Without GF_KILLSHIM_AT it only passes calls on.
 */
/* plain names: with _FILE_OFFSET_BITS=64 the headers would map pwrite onto pwrite64 (both are wrapped) */
#undef _FILE_OFFSET_BITS
#ifndef _GNU_SOURCE
#define _GNU_SOURCE
#endif
#include <dlfcn.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/syscall.h>
#include <sys/types.h>
#include <unistd.h>

enum { BEFORE, TORN, AFTER };

static long kill_at = -1, events;
static int mode = BEFORE;
static const char *match = "/series";

__attribute__((constructor)) static void shim_init(void)
{
	const char *at = getenv("GF_KILLSHIM_AT"), *m = getenv("GF_KILLSHIM_MODE"), *p = getenv("GF_KILLSHIM_MATCH");
	if (at && *at)
		kill_at = strtol(at, NULL, 10);
	if (m && !strcmp(m, "torn"))
		mode = TORN;
	else if (m && !strcmp(m, "after"))
		mode = AFTER;
	if (p && *p)
		match = p;
}

static int path_matches(const char *path)
{
	return path && strstr(path, match);
}

static int fd_path(int fd, char *buf, size_t len)
{
	char link[64];
	snprintf(link, sizeof link, "/proc/self/fd/%d", fd);
	ssize_t n = readlink(link, buf, len - 1);
	if (n < 0)
		return -1;
	buf[n] = '\0';
	return 0;
}

static void die(const char *call, const char *path, size_t bytes)
{
	static const char *const name[] = {"before", "torn", "after"};
	char msg[4400];
	/* a torn fsync, truncate or rename is one not made */
	int m = mode == TORN && strncmp(call, "write", 5) && strncmp(call, "pwrite", 6) ? BEFORE : mode;
	int n = snprintf(msg, sizeof msg, "killshim: SIGKILL at event %ld (%s): %s %s %zu\n", events,
			 name[m], call, path, bytes);
	if (n > 0)
		syscall(SYS_write, 2, msg, (size_t)n < sizeof msg ? (size_t)n : sizeof msg - 1);
	syscall(SYS_kill, getpid(), SIGKILL);
	for (;;)
		pause();
}

/* Count the event; 1 if this is the one to kill at. */
static int hit(void)
{
	return kill_at > 0 && ++events == kill_at;
}

#define REAL(ret, fn, ...) \
	static ret (*real)(__VA_ARGS__); \
	if (!real) \
		real = (ret (*)(__VA_ARGS__))dlsym(RTLD_NEXT, fn)

/* write / pwrite: fd, buffer, length (and offset for pwrite, off < 0: write) */
static ssize_t do_write(ssize_t (*wr)(int, const void *, size_t), ssize_t (*pwr)(int, const void *, size_t, off_t),
			const char *call, int fd, const void *buf, size_t n, off_t off)
{
	char path[4096];
	if (kill_at > 0 && fd > 2 && fd_path(fd, path, sizeof path) == 0 && path_matches(path) && hit()) {
		if (mode == TORN && n > 1) {
			if (off < 0)
				wr(fd, buf, n / 2);
			else
				pwr(fd, buf, n / 2, off);
		} else if (mode == AFTER) {
			if (off < 0)
				wr(fd, buf, n);
			else
				pwr(fd, buf, n, off);
		}
		die(call, path, n);
	}
	return off < 0 ? wr(fd, buf, n) : pwr(fd, buf, n, off);
}

ssize_t write(int fd, const void *buf, size_t n)
{
	REAL(ssize_t, "write", int, const void *, size_t);
	return do_write(real, NULL, "write", fd, buf, n, -1);
}

ssize_t pwrite(int fd, const void *buf, size_t n, off_t off)
{
	REAL(ssize_t, "pwrite", int, const void *, size_t, off_t);
	return do_write(NULL, real, "pwrite", fd, buf, n, off);
}

ssize_t pwrite64(int fd, const void *buf, size_t n, off_t off)
{
	REAL(ssize_t, "pwrite64", int, const void *, size_t, off_t);
	return do_write(NULL, real, "pwrite64", fd, buf, n, off);
}

/* calls on a file descriptor without data */
static int fd_event(int (*fn)(int), const char *call, int fd)
{
	char path[4096];
	if (kill_at > 0 && fd_path(fd, path, sizeof path) == 0 && path_matches(path) && hit()) {
		if (mode == AFTER)
			fn(fd);
		die(call, path, 0);
	}
	return fn(fd);
}

int fsync(int fd)
{
	REAL(int, "fsync", int);
	return fd_event(real, "fsync", fd);
}

int fdatasync(int fd)
{
	REAL(int, "fdatasync", int);
	return fd_event(real, "fdatasync", fd);
}

static int trunc_event(int (*fn)(int, off_t), const char *call, int fd, off_t len)
{
	char path[4096];
	if (kill_at > 0 && fd_path(fd, path, sizeof path) == 0 && path_matches(path) && hit()) {
		if (mode == AFTER)
			fn(fd, len);
		die(call, path, (size_t)len);
	}
	return fn(fd, len);
}

int ftruncate(int fd, off_t len)
{
	REAL(int, "ftruncate", int, off_t);
	return trunc_event(real, "ftruncate", fd, len);
}

int ftruncate64(int fd, off_t len)
{
	REAL(int, "ftruncate64", int, off_t);
	return trunc_event(real, "ftruncate64", fd, len);
}

int rename(const char *from, const char *to)
{
	REAL(int, "rename", const char *, const char *);
	if ((path_matches(from) || path_matches(to)) && hit()) {
		if (mode == AFTER)
			real(from, to);
		die("rename", to, 0);
	}
	return real(from, to);
}
