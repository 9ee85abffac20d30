/* socket-load.c - control-socket load generator for scripts/bench-socket.
 *
 * Usage: socket_load SOCKET CLIENTS RATE SECONDS [PID [COMMAND]]
 * Opens CLIENTS connections to granflowd's control socket (a local Unix
 * socket, nothing else) and, from one poll loop, sends `status` on each RATE
 * times a second for SECONDS (staggered, pipelined: a client sends on
 * schedule even if a reply is still due; at most MAX_INFLIGHT outstanding),
 * timing every reply.  A separate meter connection asks `status` before and
 * after, so the daemon's collision rate over the interval is
 * (collisions after - before) / (wall time between the two replies).
 * With PID (granflowd's), the daemon's CPU time (utime + stime from
 * /proc/PID/stat) is read at both meter replies too, for the collisions
 * per CPU second, which the machine's other load does not change.
 * COMMAND (default status) is what the clients send, for diagnosis.
 * CLIENTS = 0 only meters.  RATE = 0 is a closed loop: each client sends
 * its next request as soon as the reply to the previous one is in (e.g.
 * `series T limit=100000` as fast as the daemon answers).  With the
 * environment variable SOCKET_LOAD_PROBE=R (R per second, <= 1000) one more
 * connection sends `status` R times a second meanwhile and its reply
 * latencies are reported apart (probe_*).  Reply lines of any length are
 * read.  Everything is bounded: CLIENTS <= 256, RATE <= 1000, SECONDS <=
 * 600, and the run ends at most DRAIN_SECONDS after the last send.  Prints
 * one line of key=value pairs:
 *   rate=<collisions/s> seconds=<metered wall s> [cpu=<daemon CPU share>
 *   rate_cpu=<collisions per daemon CPU s>] sent=<n> replies=<n>
 *   errors=<n> skipped=<n> p50_ms= p90_ms= p99_ms= max_ms=
 *   [probe_replies=<n> probe_p50_ms= probe_p90_ms= probe_p99_ms= probe_max_ms=]
 * Exit status 0, or 1 when the daemon could not be reached or a reply was
 * missing or malformed.
 */
#include <errno.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#define MAX_CLIENTS 256
#define MAX_INFLIGHT 64
#define DRAIN_SECONDS 5.0
#define METER_TIMEOUT 10.0

struct conn {
	int fd;
	int probe;                    /* the status probe (SOCKET_LOAD_PROBE) */
	int long_line;                /* inside a reply line longer than buf */
	int long_error;               /* and that line is an error */
	double period;                /* 0: closed loop */
	double next_send;
	double sent_at[MAX_INFLIGHT]; /* ring of outstanding requests */
	int head, count;
	char buf[1 << 16];
	size_t len;
};

static double now_s(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int dial(const char *path)
{
	struct sockaddr_un sa = { .sun_family = AF_UNIX };
	if (strlen(path) >= sizeof(sa.sun_path))
		return -ENAMETOOLONG;
	snprintf(sa.sun_path, sizeof(sa.sun_path), "%s", path);
	int fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
	if (fd < 0)
		return -errno;
	if (connect(fd, (struct sockaddr *)&sa, sizeof(sa)) < 0) {
		int rc = -errno;
		close(fd);
		return rc;
	}
	return fd;
}

/* One `status` on the meter connection: the collisions of the reply and the
 * time it arrived; -1 on failure. */
static int meter(int fd, unsigned long long *ret_coll, double *ret_t)
{
	char buf[8192];
	size_t len = 0;
	if (send(fd, "status\n", 7, MSG_NOSIGNAL) != 7)
		return -1;
	double end = now_s() + METER_TIMEOUT;
	while (!memchr(buf, '\n', len)) {
		struct pollfd p = { .fd = fd, .events = POLLIN };
		double left = end - now_s();
		if (left <= 0 || len == sizeof(buf) - 1 || poll(&p, 1, (int)(left * 1e3) + 1) < 0)
			return -1;
		ssize_t r = recv(fd, buf + len, sizeof(buf) - 1 - len, MSG_DONTWAIT);
		if (r == 0 || (r < 0 && errno != EAGAIN && errno != EINTR))
			return -1;
		if (r > 0)
			len += (size_t)r;
	}
	*ret_t = now_s();
	buf[len] = 0;
	const char *k = strstr(buf, "\"collisions\":");
	if (!k)
		return -1;
	*ret_coll = strtoull(k + strlen("\"collisions\":"), NULL, 10);
	return 0;
}

/* utime + stime of process pid in seconds, or -1. */
static double proc_cpu(int pid)
{
	char path[64], buf[1024];
	snprintf(path, sizeof(path), "/proc/%d/stat", pid);
	FILE *f = fopen(path, "r");
	if (!f)
		return -1;
	size_t n = fread(buf, 1, sizeof(buf) - 1, f);
	fclose(f);
	buf[n] = 0;
	char *p = strrchr(buf, ')');
	unsigned long long ut, st;
	/* after "pid (comm)": state ppid pgrp session tty tpgid flags minflt cminflt majflt cmajflt utime stime */
	if (!p || sscanf(p + 1, " %*c %*d %*d %*d %*d %*d %*u %*u %*u %*u %*u %llu %llu", &ut, &st) != 2)
		return -1;
	return (double)(ut + st) / (double)sysconf(_SC_CLK_TCK);
}

static int cmp_double(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;
	return x < y ? -1 : x > y;
}

static double pct(const double *v, size_t n, double p)
{
	if (n == 0)
		return -1;
	size_t i = (size_t)(p / 100.0 * (double)(n - 1) + 0.5);
	return v[i < n ? i : n - 1];
}

int main(int argc, char **argv)
{
	if (argc < 5 || argc > 7) {
		fprintf(stderr, "usage: socket_load SOCKET CLIENTS RATE SECONDS [PID [COMMAND]]\n");
		return 2;
	}
	const char *path = argv[1];
	int nc = atoi(argv[2]);
	double rate = atof(argv[3]), seconds = atof(argv[4]);
	int pid = argc > 5 ? atoi(argv[5]) : 0;
	char req[256];
	snprintf(req, sizeof(req), "%s\n", argc > 6 ? argv[6] : "status");
	size_t reqlen = strlen(req);
	const char *probe_env = getenv("SOCKET_LOAD_PROBE");
	double probe_rate = probe_env ? atof(probe_env) : 0;
	if (nc < 0 || nc > MAX_CLIENTS || !(rate >= 0 && rate <= 1000) || !(seconds > 0 && seconds <= 600) ||
	    !(probe_rate >= 0 && probe_rate <= 1000)) {
		fprintf(stderr, "socket_load: CLIENTS 0..%d, RATE [0, 1000], SECONDS (0, 600], "
			"SOCKET_LOAD_PROBE [0, 1000]\n", MAX_CLIENTS);
		return 2;
	}
	int nall = nc + (probe_rate > 0);
	int mfd = dial(path);
	if (mfd < 0) {
		fprintf(stderr, "socket_load: cannot connect to %s: %s\n", path, strerror(-mfd));
		return 1;
	}
	struct conn *c = calloc((size_t)(nall ? nall : 1), sizeof(*c));
	size_t lat_cap = (size_t)((double)nc * (rate > 0 ? rate : 1000) * (seconds + 1)) + 16, nlat = 0;
	size_t plat_cap = (size_t)(probe_rate * (seconds + 1)) + 16, nplat = 0;
	double *lat = malloc(lat_cap * sizeof(*lat)), *plat = malloc(plat_cap * sizeof(*plat));
	struct pollfd *pfd = calloc((size_t)nall + 1, sizeof(*pfd));
	if (!c || !lat || !plat || !pfd) {
		fprintf(stderr, "socket_load: out of memory\n");
		return 1;
	}
	for (int k = 0; k < nall; k++) {
		c[k].probe = k == nc;
		c[k].period = c[k].probe ? 1.0 / probe_rate : rate > 0 ? 1.0 / rate : 0;
		c[k].fd = dial(path);
		if (c[k].fd < 0) {
			fprintf(stderr, "socket_load: cannot connect client %d: %s\n", k, strerror(-c[k].fd));
			return 1;
		}
	}
	unsigned long long c0, c1;
	double t0, t1;
	double cpu0 = -1, cpu1 = -1;
	int mrc = meter(mfd, &c0, &t0);
	if (pid > 0)
		cpu0 = proc_cpu(pid);
	if (mrc < 0) {
		fprintf(stderr, "socket_load: no status reply on the meter connection\n");
		return 1;
	}
	double start = now_s(), stop_send = start + seconds;
	long sent = 0, replies = 0, errors = 0, skipped = 0, psent = 0, preplies = 0;
	for (int k = 0; k < nall; k++)
		c[k].next_send = start + c[k].period * k / (nc ? nc : 1);
	if (nall == 0) {
		struct timespec ts = { (time_t)seconds, (long)((seconds - (double)(time_t)seconds) * 1e9) };
		while (nanosleep(&ts, &ts) < 0 && errno == EINTR)
			;
	}
	for (;;) {
		double now = now_s(), wake = now + 1.0;
		int pending = 0;
		for (int k = 0; k < nall; k++) {
			struct conn *q = &c[k];
			const char *rq = q->probe ? "status\n" : req;
			size_t rl = q->probe ? 7 : reqlen;
			while (now < stop_send && q->next_send <= now && (q->period > 0 || q->count == 0)) {
				if (q->count == MAX_INFLIGHT) {
					skipped++;
				} else if (send(q->fd, rq, rl, MSG_NOSIGNAL | MSG_DONTWAIT) == (ssize_t)rl) {
					q->sent_at[(q->head + q->count++) % MAX_INFLIGHT] = now;
					if (q->probe)
						psent++;
					else
						sent++;
				} else {
					fprintf(stderr, "socket_load: send on client %d: %s\n", k, strerror(errno));
					return 1;
				}
				q->next_send = q->period > 0 ? q->next_send + q->period : now;
			}
			if (now < stop_send && q->next_send < wake && (q->period > 0 || q->count == 0))
				wake = q->next_send;
			pending += q->count;
		}
		if (now >= stop_send && (pending == 0 || now > stop_send + DRAIN_SECONDS))
			break;
		for (int k = 0; k < nall; k++)
			pfd[k] = (struct pollfd){ .fd = c[k].fd, .events = POLLIN };
		int ms = (int)((wake - now) * 1e3) + 1;
		if (now >= stop_send)
			ms = 100;
		if (poll(pfd, (nfds_t)nall, ms) < 0 && errno != EINTR)
			return 1;
		double t = now_s();
		for (int k = 0; k < nall; k++) {
			struct conn *q = &c[k];
			if (!(pfd[k].revents & (POLLIN | POLLHUP | POLLERR)))
				continue;
			ssize_t r = recv(q->fd, q->buf + q->len, sizeof(q->buf) - q->len, MSG_DONTWAIT);
			if (r <= 0) {
				if (r < 0 && (errno == EAGAIN || errno == EINTR))
					continue;
				fprintf(stderr, "socket_load: client %d: connection closed by granflowd\n", k);
				return 1;
			}
			q->len += (size_t)r;
			char *line = q->buf, *nl;
			while ((nl = memchr(line, '\n', q->len - (size_t)(line - q->buf)))) {
				*nl = 0;
				int is_error = q->long_line ? q->long_error : strncmp(line, "{\"error\":", 9) == 0;
				q->long_line = 0;
				if (q->count == 0 || is_error) {
					errors++;
				} else {
					double dt = t - q->sent_at[q->head];
					if (q->probe) {
						if (nplat < plat_cap)
							plat[nplat++] = dt;
						preplies++;
					} else {
						if (nlat < lat_cap)
							lat[nlat++] = dt;
						replies++;
					}
				}
				if (q->period == 0)
					q->next_send = t;
				if (q->count > 0) {
					q->head = (q->head + 1) % MAX_INFLIGHT;
					q->count--;
				}
				line = nl + 1;
			}
			q->len -= (size_t)(line - q->buf);
			memmove(q->buf, line, q->len);
			if (q->len == sizeof(q->buf)) {
				/* a long reply (series): keep reading, remember its start */
				if (!q->long_line)
					q->long_error = strncmp(q->buf, "{\"error\":", 9) == 0;
				q->long_line = 1;
				q->len = 0;
			}
		}
	}
	if (meter(mfd, &c1, &t1) < 0) {
		fprintf(stderr, "socket_load: no final status reply on the meter connection\n");
		return 1;
	}
	if (pid > 0)
		cpu1 = proc_cpu(pid);
	qsort(lat, nlat, sizeof(*lat), cmp_double);
	printf("rate=%.0f seconds=%.3f ", (double)(c1 - c0) / (t1 - t0), t1 - t0);
	if (cpu0 >= 0 && cpu1 > cpu0)
		printf("cpu=%.3f rate_cpu=%.0f ", (cpu1 - cpu0) / (t1 - t0), (double)(c1 - c0) / (cpu1 - cpu0));
	printf("sent=%ld replies=%ld errors=%ld skipped=%ld "
	       "p50_ms=%.2f p90_ms=%.2f p99_ms=%.2f max_ms=%.2f",
	       sent, replies, errors, skipped,
	       1e3 * pct(lat, nlat, 50), 1e3 * pct(lat, nlat, 90), 1e3 * pct(lat, nlat, 99),
	       nlat ? 1e3 * lat[nlat - 1] : -1.0);
	if (probe_rate > 0) {
		qsort(plat, nplat, sizeof(*plat), cmp_double);
		printf(" probe_replies=%ld probe_p50_ms=%.2f probe_p90_ms=%.2f probe_p99_ms=%.2f "
		       "probe_max_ms=%.2f", preplies, 1e3 * pct(plat, nplat, 50),
		       1e3 * pct(plat, nplat, 90), 1e3 * pct(plat, nplat, 99),
		       nplat ? 1e3 * plat[nplat - 1] : -1.0);
	}
	printf("\n");
	for (int k = 0; k < nall; k++)
		close(c[k].fd);
	close(mfd);
	free(c);
	free(lat);
	free(plat);
	free(pfd);
	return replies == sent && preplies == psent && errors == 0 ? 0 : 1;
}
