/* control.c - the control socket server of granflowd (protocol.h).
 *
 * One listening Unix stream socket, up to CONTROL_MAX_CLIENTS connections,
 * all non-blocking and served by poll() from the daemon's main loop.  Each
 * client owns a fixed input buffer of GF_PROTO_MAX_REQUEST bytes (a line
 * that does not fit is refused and the connection closed after the reply)
 * and an output queue that may hold at most CONTROL_MAX_BACKLOG unsent bytes
 * before another reply is queued (a client that never reads is dropped).
 * One call answers requests for at most POLL_BUDGET_SECONDS (at least one
 * request), starting at a different client each time, so chatty or costly
 * clients cannot hold up the simulation and none is starved.  Replies are built with
 * jansson only.  Every simulation question goes through control_ops.  The
 * commands and their replies are in control_cmds.c.
 */
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include <jansson.h>

#include "granflow/protocol.h"
#include "control.h"
#include "control_impl.h"
#include "mkdirs.h"

#define POLL_BUDGET_SECONDS 0.01
/* Large `series` replies (over DEFER_POINTS, control_impl.h) are written
 * incrementally: the request copies the points (a memcpy), then each poll
 * formats them for at most the work budget (CPU seconds of this thread;
 * GEN_BUDGET_SECONDS unless the daemon sets it with control_set_work_budget,
 * which it does to a fixed share of the CPU time of its last slice) over all
 * clients, and only while the client has fewer than GEN_WATERMARK unsent
 * bytes.  So a client looping on the largest legal series costs the run that
 * share however busy the machine is. */
#define GEN_BUDGET_SECONDS 0.0015
#define GEN_WATERMARK (256u << 10)
#define GEN_CHUNK (64u << 10)
#define STALL_SECONDS 5.0  /* a series reply that makes no progress this long: dropped */
#define ACCEPTS_PER_POLL 64
#define CLOSE_GRACE_SECONDS 5.0

static double cpu_now(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double mono_now(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* ------------------------------------------------------------ clients */

static void gen_free(struct series_gen *g)
{
	if (g)
		free(g->t);
	free(g);
}

/* A double as jansson's json_dumps writes a real (%.17g, at least one '.'
 * or 'e', no '+' or leading zeros in the exponent), null if not finite:
 * the incremental reply is byte for byte the one control_answer builds. */
static int format_real(char *buf, double x)
{
	if (!isfinite(x)) {
		memcpy(buf, "null", 4);
		return 4;
	}
	int n = snprintf(buf, 40, "%.17g", x);
	if (!strchr(buf, '.') && !strchr(buf, 'e')) {
		memcpy(buf + n, ".0", 3);
		n += 2;
	}
	char *e = strchr(buf, 'e');
	if (e) {
		char *start = e + 1, *end = start + 1;
		if (*start == '-')
			start++;
		while (*end == '0')
			end++;
		if (end != start) {
			memmove(start, end, strlen(end) + 1);
			n -= (int)(end - start);
		}
	}
	return n;
}

/* Append up to GEN_CHUNK bytes of cl's series reply, until deadline (of
 * cpu_now; 256 points at least); frees
 * the generator after the last byte.  -ENOMEM. */
static int gen_step(struct client *cl, double deadline)
{
	struct series_gen *g = cl->gen;
	if (cl->out_off > 0) {
		memmove(cl->out, cl->out + cl->out_off, cl->out_len - cl->out_off);
		cl->out_len -= cl->out_off;
		cl->out_off = 0;
	}
	size_t need = cl->out_len + GEN_CHUNK + 128;
	if (need > cl->out_cap) {
		size_t cap = cl->out_cap ? cl->out_cap : 4096;
		while (cap < need)
			cap *= 2;
		char *p = realloc(cl->out, cap);
		if (!p)
			return -ENOMEM;
		cl->out = p;
		cl->out_cap = cap;
	}
	char *o = cl->out + cl->out_len, *end = cl->out + cl->out_len + GEN_CHUNK;
	int k = 0;
	while (g->stage < 3 && o < end) {
		if (g->stage == 0) {
			o += sprintf(o, "{\"%s\":\"%s\",\"%s\":[", GF_PF_NAME, g->name, GF_PF_T);
			g->stage = 1;
			g->i = 0;
			continue;
		}
		const double *a = g->stage == 1 ? g->t : g->v;
		if (g->i == g->n) {
			o += g->stage == 1 ? sprintf(o, "],\"%s\":[", GF_PF_VALUE) : sprintf(o, "]}\n");
			g->stage++;
			g->i = 0;
			continue;
		}
		if (g->i > 0)
			*o++ = ',';
		o += format_real(o, a[g->i++]);
		if (++k % 256 == 0 && cpu_now() > deadline)
			break;
	}
	cl->out_len = (size_t)(o - cl->out);
	if (g->stage == 3) {
		gen_free(g);
		cl->gen = NULL;
	}
	return 0;
}

static void client_close(control *c, int idx)
{
	struct client *cl = c->clients[idx];
	char sink[4096];
	/* Discard what the client sent after its last answered request: closing
	 * with unread input would hand it ECONNRESET instead of a clean EOF. */
	for (int k = 0; k < 16 && recv(cl->fd, sink, sizeof(sink), MSG_DONTWAIT) > 0; k++)
		;
	close(cl->fd);
	gen_free(cl->gen);
	free(cl->out);
	free(cl);
	c->clients[idx] = c->clients[--c->nclients];
	c->clients[c->nclients] = NULL;
}

/* The reply's compact text (malloc'd, no '\n'), taking the reference to
 * reply; a NULL reply becomes the out-of-memory error.  NULL on ENOMEM. */
static char *reply_text(json_t *reply)
{
	if (!reply)
		reply = reply_error("out of memory building the reply");
	if (!reply)
		return NULL;
	char *text = json_dumps(reply, JSON_COMPACT);
	json_decref(reply);
	return text;
}

char *control_answer(const control_ops *ops, const char *line, size_t len)
{
	control c = { .fd = -1, .ops = *ops };
	if (len >= GF_PROTO_MAX_REQUEST)
		return reply_text(reply_error("request longer than %d bytes", GF_PROTO_MAX_REQUEST));
	return reply_text(handle_line(&c, line, len));
}

/* Queue one reply line; -ENOBUFS if the client's backlog is full (it is
 * then to be dropped), -ENOMEM. */
static int client_queue(struct client *cl, json_t *reply)
{
	char *text = reply_text(reply);
	if (!text)
		return -ENOMEM;
	size_t n = strlen(text);
	if (cl->out_len - cl->out_off >= CONTROL_MAX_BACKLOG) {
		free(text);
		return -ENOBUFS;
	}
	if (cl->out_off > 0) {
		memmove(cl->out, cl->out + cl->out_off, cl->out_len - cl->out_off);
		cl->out_len -= cl->out_off;
		cl->out_off = 0;
	}
	if (cl->out_len + n + 1 > cl->out_cap) {
		size_t cap = cl->out_cap ? cl->out_cap : 4096;
		while (cap < cl->out_len + n + 1)
			cap *= 2;
		char *p = realloc(cl->out, cap);
		if (!p) {
			free(text);
			return -ENOMEM;
		}
		cl->out = p;
		cl->out_cap = cap;
	}
	memcpy(cl->out + cl->out_len, text, n);
	cl->out[cl->out_len + n] = '\n';
	cl->out_len += n + 1;
	free(text);
	return 0;
}

/* Send what the socket takes; -errno if the client is gone. */
static int client_write(struct client *cl)
{
	while (cl->out_off < cl->out_len) {
		ssize_t w = send(cl->fd, cl->out + cl->out_off, cl->out_len - cl->out_off,
				 MSG_NOSIGNAL | MSG_DONTWAIT);
		if (w < 0) {
			if (errno == EINTR)
				continue;
			if (errno == EAGAIN || errno == EWOULDBLOCK)
				return 0;
			return -errno;
		}
		cl->out_off += (size_t)w;
	}
	cl->out_off = cl->out_len = 0;
	return 0;
}

static void client_start_closing(struct client *cl)
{
	cl->closing = 1;
	cl->close_by = mono_now() + CLOSE_GRACE_SECONDS;
}

/* Answer complete lines until the deadline (one at least if *answered is
 * 0); at eof also a final line without '\n'.  Adds to *answered; returns
 * 0 or -errno to drop the client. */
static int client_process(control *c, struct client *cl, double deadline, int *answered)
{
	int eof = cl->eof;
	while (!cl->closing && !cl->gen && (*answered == 0 || mono_now() < deadline)) {
		char *nl = memchr(cl->in, '\n', cl->in_len);
		size_t len;
		if (nl) {
			len = (size_t)(nl - cl->in);
		} else if (cl->in_len == sizeof(cl->in)) {
			int rc = client_queue(cl, reply_error("request longer than %d bytes",
							       GF_PROTO_MAX_REQUEST));
			client_start_closing(cl);
			++*answered;
			return rc < 0 ? rc : 0;
		} else if (eof && cl->in_len > 0) {
			len = cl->in_len;
		} else {
			break;
		}
		json_t *reply = handle_line(c, cl->in, len);
		int rc = 0;
		if (c->deferred) {
			json_decref(reply);
			cl->gen = c->deferred;
			c->deferred = NULL;
		} else {
			rc = client_queue(cl, reply);
		}
		++*answered;
		if (rc < 0)
			return rc;
		size_t used = nl ? len + 1 : len;
		memmove(cl->in, cl->in + used, cl->in_len - used);
		cl->in_len -= used;
	}
	if (eof && !cl->closing && !cl->gen && cl->in_len == 0)
		client_start_closing(cl);
	return 0;
}

/* 1 if the client has a complete request waiting in its buffer. */
static int client_has_request(const struct client *cl)
{
	return !cl->closing && !cl->gen && (cl->eof || memchr(cl->in, '\n', cl->in_len) ||
					    cl->in_len == sizeof(cl->in));
}

/* Group access (granflowd --group-access, for the granflow group of the
 * systemd unit): the socket is bound mode 0660 instead of 0600, and a client
 * of another uid is accepted when it belongs to granflowd's group (its gid,
 * or one of its supplementary groups: SO_PEERGROUPS). */
static int group_access;

void control_set_group_access(int on)
{
	group_access = on;
}

int control_group_access(void)
{
	return group_access;
}

static int peer_in_group(int fd, const struct ucred *cred)
{
	gid_t mine = getegid(), groups[256];
	if (cred->gid == mine)
		return 1;
	socklen_t len = sizeof(groups);
	if (getsockopt(fd, SOL_SOCKET, SO_PEERGROUPS, groups, &len) < 0)
		return 0;
	for (size_t k = 0; k < len / sizeof(gid_t); k++)
		if (groups[k] == mine)
			return 1;
	return 0;
}

static void accept_clients(control *c)
{
	for (int k = 0; k < ACCEPTS_PER_POLL; k++) {
		int fd = accept4(c->fd, NULL, NULL, SOCK_NONBLOCK | SOCK_CLOEXEC);
		if (fd < 0) {
			if (errno == EINTR || errno == ECONNABORTED)
				continue;
			return; /* EAGAIN, or EMFILE and the like: retried at the next poll */
		}
		struct ucred cred;
		socklen_t clen = sizeof(cred);
		if (getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cred, &clen) < 0) {
			fprintf(stderr, "granflowd: Failed to read the credentials of a control client: %s\n",
				strerror(errno));
			close(fd);
			continue;
		}
		if (cred.uid != 0 && cred.uid != geteuid() && !(group_access && peer_in_group(fd, &cred))) {
			fprintf(stderr, "granflowd: refusing client uid %u\n", (unsigned)cred.uid);
			close(fd);
			continue;
		}
		struct client *cl = NULL;
		if (c->nclients < CONTROL_MAX_CLIENTS)
			cl = calloc(1, sizeof(*cl));
		if (!cl) {
			/* best effort: one error line, then close */
			struct client tmp = { .fd = fd };
			if (client_queue(&tmp, reply_error("too many clients (at most %d); try again later",
							   CONTROL_MAX_CLIENTS)) == 0)
				client_write(&tmp);
			free(tmp.out);
			close(fd);
			continue;
		}
		cl->fd = fd;
		cl->uid = (unsigned)cred.uid;
		c->clients[c->nclients++] = cl;
	}
}

/* ------------------------------------------------------------ socket */

/* Something exists at the socket's path: a socket nobody answers on is
 * removed; a live one (another daemon) is -EADDRINUSE; anything else -EEXIST. */
static int clear_stale(const char *path, const struct sockaddr_un *sa, const struct stat *st,
		       char *err, size_t errlen)
{
	int rc;
	if (!S_ISSOCK(st->st_mode)) {
		snprintf(err, errlen, "control socket path %s exists and is not a socket", path);
		return -EEXIST;
	}
	int probe = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
	if (probe < 0) {
		rc = -errno;
		snprintf(err, errlen, "cannot create a socket: %s", strerror(-rc));
		return rc;
	}
	if (connect(probe, (const struct sockaddr *)sa, sizeof(*sa)) == 0) {
		close(probe);
		snprintf(err, errlen, "another granflowd is listening on %s", path);
		return -EADDRINUSE;
	}
	rc = -errno;
	close(probe);
	if (rc != -ECONNREFUSED && rc != -ENOENT) {
		snprintf(err, errlen, "cannot probe the existing socket %s: %s", path, strerror(-rc));
		return rc;
	}
	if (unlink(path) < 0 && errno != ENOENT) {
		rc = -errno;
		snprintf(err, errlen, "cannot remove the stale socket %s: %s", path, strerror(-rc));
		return rc;
	}
	return 0;
}

int control_init(const char *path, const control_ops *ops, control **ret, char *err, size_t errlen)
{
	struct sockaddr_un sa = { .sun_family = AF_UNIX };
	struct stat st;
	int rc;
	if (strlen(path) >= sizeof(sa.sun_path)) {
		snprintf(err, errlen, "control socket path %s is longer than %zu bytes", path,
			 sizeof(sa.sun_path) - 1);
		return -ENAMETOOLONG;
	}
	snprintf(sa.sun_path, sizeof(sa.sun_path), "%s", path);
	control *c = calloc(1, sizeof(*c));
	if (!c) {
		snprintf(err, errlen, "out of memory for the control socket");
		return -ENOMEM;
	}
	c->fd = -1;
	c->ops = *ops;
	c->allow_defer = 1;
	c->gen_budget = GEN_BUDGET_SECONDS;
	snprintf(c->path, sizeof(c->path), "%s", path);

	rc = mkdir_p(path, 1);
	if (rc < 0) {
		snprintf(err, errlen, "cannot create the directory of control socket %s: %s", path,
			 strerror(-rc));
		goto fail;
	}
	if (lstat(path, &st) == 0 && (rc = clear_stale(path, &sa, &st, err, errlen)) < 0)
		goto fail;
	c->fd = socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
	if (c->fd < 0) {
		rc = -errno;
		snprintf(err, errlen, "cannot create a socket: %s", strerror(-rc));
		goto fail;
	}
	mode_t old = umask(group_access ? 0117 : 0177);
	rc = bind(c->fd, (struct sockaddr *)&sa, sizeof(sa)) < 0 ? -errno : 0;
	umask(old);
	if (rc < 0) {
		snprintf(err, errlen, "cannot bind control socket %s: %s", path, strerror(-rc));
		goto fail;
	}
	if (stat(path, &st) < 0 || listen(c->fd, SOMAXCONN) < 0) {
		rc = errno ? -errno : -EIO;
		const char *why = strerror(-rc);   /* (gcc -O2 -fsanitize: not null, say so) */
		snprintf(err, errlen, "cannot listen on control socket %s: %s", path, why ? why : "?");
		unlink(path);
		goto fail;
	}
	c->dev = st.st_dev;
	c->ino = st.st_ino;
	*ret = c;
	return 0;
fail:
	if (c->fd >= 0)
		close(c->fd);
	free(c);
	return rc;
}

int control_poll(control *c, int timeout_ms)
{
	int answered = 0, n = 0;
	double now = mono_now();
	c->pfd[n++] = (struct pollfd){ .fd = c->fd, .events = POLLIN };
	for (int k = 0; k < c->nclients; k++) {
		struct client *cl = c->clients[k];
		short ev = 0;
		if (!cl->closing && cl->in_len < sizeof(cl->in))
			ev |= POLLIN;
		if (cl->out_len > cl->out_off)
			ev |= POLLOUT;
		if (client_has_request(cl))
			timeout_ms = 0;
		c->pfd[n++] = (struct pollfd){ .fd = cl->fd, .events = ev };
	}
	int np = poll(c->pfd, (nfds_t)n, timeout_ms);
	if (np < 0)
		return errno == EINTR ? 0 : -errno;
	double deadline = mono_now() + POLL_BUDGET_SECONDS, gen_deadline = cpu_now() + c->gen_budget;
	int nold = c->nclients;
	for (int k = 0; k < nold; k++)
		c->clients[k]->revents = c->pfd[k + 1].revents;
	/* new clients first, and read at once: a request sent right after
	 * connect() is answered in this call, not the next */
	if (c->pfd[0].revents & POLLIN)
		accept_clients(c);
	for (int k = nold; k < c->nclients; k++)
		c->clients[k]->revents = POLLIN;
	int nc = c->nclients, first = nc ? (int)(c->rr++ % (unsigned)nc) : 0;
	for (int j = 0; j < nc; j++) {
		struct client *cl = c->clients[(first + j) % nc];
		short re = cl->revents;
		int rc = 0;
		if ((re & (POLLIN | POLLHUP | POLLERR)) && !cl->closing && !cl->eof &&
		    cl->in_len < sizeof(cl->in)) {
			ssize_t r = recv(cl->fd, cl->in + cl->in_len, sizeof(cl->in) - cl->in_len, MSG_DONTWAIT);
			if (r > 0)
				cl->in_len += (size_t)r;
			else if (r == 0)
				cl->eof = 1;
			else if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)
				rc = -errno;
		}
		if (rc == 0 && (cl->eof || cl->in_len > 0) && !cl->closing && !cl->gen &&
		    (answered == 0 || mono_now() < deadline))
			rc = client_process(c, cl, deadline, &answered);
		if (rc == 0 && cl->gen && cl->out_len - cl->out_off < GEN_WATERMARK &&
		    cpu_now() < gen_deadline)
			rc = gen_step(cl, gen_deadline);
		if (rc == 0 && !cl->gen && (cl->eof || cl->in_len > 0) && !cl->closing &&
		    mono_now() < deadline)
			rc = client_process(c, cl, deadline, &answered);
		if (rc == 0 && cl->out_len > cl->out_off)
			rc = client_write(cl);
		/* a client that does not read a series reply holds its copy of the
		 * points: dropped like one whose backlog is full */
		if (rc == 0 && cl->gen && cl->out_len - cl->out_off >= GEN_WATERMARK) {
			if (cl->stall_since == 0)
				cl->stall_since = now;
			else if (now - cl->stall_since > STALL_SECONDS)
				rc = -ENOBUFS;
		} else {
			cl->stall_since = 0;
		}
		if (rc == 0 && (re & (POLLERR | POLLNVAL)) && cl->closing)
			rc = -EPIPE;
		if (rc == -ENOBUFS)
			fprintf(stderr, "granflowd: dropping a control client that does not read its "
				"replies (more than %u bytes queued, or a series reply stalled for %.0f s)\n",
				CONTROL_MAX_BACKLOG, STALL_SECONDS);
		if (rc < 0 || (cl->closing && (cl->out_len == cl->out_off || now > cl->close_by)))
			cl->dead = 1;
	}
	/* backwards: closing swaps the last client into the slot */
	for (int k = c->nclients - 1; k >= 0; k--)
		if (c->clients[k]->dead)
			client_close(c, k);
	return answered;
}

void control_set_work_budget(control *c, double cpu_seconds)
{
	c->gen_budget = cpu_seconds > 0 ? cpu_seconds : 0;
}

void control_flush(control *c, int timeout_ms)
{
	if (!c)
		return;
	double end = mono_now() + 1e-3 * timeout_ms;
	for (;;) {
		int n = 0;
		for (int k = c->nclients - 1; k >= 0; k--) {
			struct client *cl = c->clients[k];
			if (cl->out_len > cl->out_off && client_write(cl) < 0) {
				client_close(c, k);
				continue;
			}
			if (cl->out_len > cl->out_off)
				c->pfd[n++] = (struct pollfd){ .fd = cl->fd, .events = POLLOUT };
		}
		double left = end - mono_now();
		if (n == 0 || left <= 0)
			return;
		if (poll(c->pfd, (nfds_t)n, (int)(left * 1e3) + 1) < 0 && errno != EINTR)
			return;
	}
}

control *control_finish(control *c)
{
	struct stat st;
	if (!c)
		return NULL;
	while (c->nclients > 0)
		client_close(c, c->nclients - 1);
	if (c->fd >= 0)
		close(c->fd);
	/* remove the socket file only if it is still ours */
	if (stat(c->path, &st) == 0 && st.st_dev == c->dev && st.st_ino == c->ino)
		unlink(c->path);
	free(c);
	return NULL;
}
