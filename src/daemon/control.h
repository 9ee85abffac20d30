/* control.h - the control socket server: clients, request lines, JSON replies.
 *
 * Speaks include/granflow/protocol.h over a Unix stream socket.  It holds
 * no simulation logic: everything it reports or does goes through the
 * control_ops the daemon hands it.  Served from the daemon's main loop
 * between simulation slices; never blocks there.
 */
#ifndef GRANFLOW_DAEMON_CONTROL_H
#define GRANFLOW_DAEMON_CONTROL_H

#include <stddef.h>
#include <stdint.h>

#include "granflow/granflow.h"

/* Limits on what clients may hold. */
#define CONTROL_MAX_CLIENTS 256
#define CONTROL_MAX_BACKLOG (1u << 20) /* unsent reply bytes before a client is dropped */

/* What `status` reports; filled by the daemon. */
typedef struct control_status {
	const char *scene;
	const char *phase;           /* gf_phase_name */
	uint64_t collisions;
	double time;
	double rate;                 /* collisions per wall second, recent */
	double eta;                  /* seconds; NAN if unknown or open-ended */
	const char *last_snapshot;   /* NULL if none yet */
	uint64_t digest;             /* gf_run_digest */
} control_status;

/* The daemon's side.  checkpoint and stop return 0 and the snapshot path, or
 * -errno with one sentence in err; stop asks the daemon to exit after the
 * pending replies are sent whatever the checkpoint gave. */
typedef struct control_ops {
	void *ctx;
	void (*status)(void *ctx, control_status *ret);
	const gf_series *(*series)(void *ctx, int which); /* NULL: not measured */
	/* the block values of average avg (gf_run_avg_blocks); may be NULL */
	int (*blocks)(void *ctx, int avg, double *time, double *value, uint64_t *collisions,
		      uint64_t *ret_width);
	void (*report)(void *ctx, gf_report *ret);
	/* the latest crystal report (gf_run_crystal): 0, or -ENODATA; may be NULL */
	int (*crystal)(void *ctx, gf_crystal_report *ret);
	int (*checkpoint)(void *ctx, char *ret_path, size_t pathlen, char *err, size_t errlen);
	int (*stop)(void *ctx, char *ret_path, size_t pathlen, char *err, size_t errlen);
} control_ops;

typedef struct control control;

/* Answer one request line as a client's connection does (line without
 * its '\n', len < GF_PROTO_MAX_REQUEST, else the over-long error): the
 * reply's compact JSON text without the '\n', malloc'd (free it), or NULL
 * when out of memory.  Pure: no socket, only ops; used by the fuzzer. */
char *control_answer(const control_ops *ops, const char *line, size_t len);
/* Bind the socket at path (mode 0600; missing parent directories are made
 * 0700).  A stale socket is removed, a live one (another daemon answers) is
 * refused with -EADDRINUSE.  -errno and one sentence in err on failure. */
int control_init(const char *path, const control_ops *ops, control **ret, char *err, size_t errlen);
/* Before control_init: with on, the socket is mode 0660 and clients of
 * granflowd's group (gid or supplementary) are accepted too. */
void control_set_group_access(int on);
/* Whether group access was asked for. */
int control_group_access(void);
/* Accept, read, answer and write whatever is ready, waiting at most
 * timeout_ms (0: never wait).  Returns the number of requests answered. */
int control_poll(control *c, int timeout_ms);
/* CPU seconds (of the calling thread) each later control_poll may spend
 * formatting large `series` replies, over all clients (default 1.5 ms; at
 * least 256 points per pending reply and poll are formatted anyway). */
void control_set_work_budget(control *c, double cpu_seconds);
/* Try for at most timeout_ms to send every pending reply. */
void control_flush(control *c, int timeout_ms);
/* Close every client and the socket and remove the socket file; accepts
 * NULL; returns NULL. */
control *control_finish(control *c);

#endif
