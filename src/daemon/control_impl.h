/* control_impl.h - what control.c (the socket server) and control_cmds.c
 * (the commands) share: the server's and its clients' structs, and the two
 * functions that cross between them.  Private to src/daemon.
 */
#ifndef GRANFLOW_DAEMON_CONTROL_IMPL_H
#define GRANFLOW_DAEMON_CONTROL_IMPL_H

#include <poll.h>
#include <stddef.h>
#include <stdint.h>
#include <sys/types.h>
#include <sys/un.h>

#include <jansson.h>

#include "granflow/protocol.h"
#include "control.h"

/* A `series` reply of more points than this is written incrementally by
 * control.c (its gen_step): cmd_series leaves the copy in c->deferred. */
#define DEFER_POINTS 1000

/* A series reply being written: a private copy of its points. */
struct series_gen {
	char name[32];
	double *t, *v;          /* n points each */
	int64_t n, i;           /* i: next point of the current array */
	int stage;              /* 0 header, 1 t, 2 value, 3 done */
};

struct client {
	int fd;
	struct series_gen *gen; /* a reply in the making; requests wait behind it */
	double stall_since;     /* when its unsent bytes last sat at GEN_WATERMARK; 0 */
	unsigned uid;
	size_t in_len;
	char in[GF_PROTO_MAX_REQUEST];
	char *out;
	size_t out_off, out_len, out_cap;
	int eof;               /* the client shut down its side */
	int dead;              /* to be closed at the end of this poll */
	short revents;         /* of the current poll */
	int closing;           /* read no more; close once the queue is empty */
	double close_by;       /* monotonic deadline for a closing client */
};

struct control {
	int fd;
	char path[sizeof(((struct sockaddr_un *)0)->sun_path)];
	dev_t dev;
	ino_t ino;
	control_ops ops;
	int allow_defer;       /* 0 in control_answer: every reply whole */
	double gen_budget;     /* CPU seconds per poll for series replies */
	struct series_gen *deferred; /* set by cmd_series for the caller to take */
	int nclients;
	unsigned rr;           /* rotates the first client served */
	struct client *clients[CONTROL_MAX_CLIENTS];
	struct pollfd pfd[CONTROL_MAX_CLIENTS + 1];
};

/* An error reply {"error": message}; NULL when out of memory. */
json_t *reply_error(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
/* Answer one request line (without its '\n'); NULL when out of memory. */
json_t *handle_line(control *c, const char *line, size_t len);

#endif
