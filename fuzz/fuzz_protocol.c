/* fuzz_protocol.c - libFuzzer harness for granflowd's control protocol.
 *
 * The first input byte configures the fake daemon and the mode, the rest is
 * the byte stream a client sends:
 *   bit 0  socket mode: the stream goes through a real control socket
 *          (control_init, control_poll) in chunks of pseudo-random sizes,
 *          the replies are read back and must equal the pure mode's;
 *   bit 1  checkpoint fails          bit 2  stop fails
 *   bit 3  no series is measured     bit 4  the series are empty
 *   bit 5  scene, paths and verdict are not valid UTF-8
 *   bit 7  client mode (only when built with -DFUZZ_CLIENT): the stream is
 *          JSON, formatted by granflowctl --human for every command.
 * Pure mode splits the stream into lines as a connection does (a line of
 * GF_PROTO_MAX_REQUEST bytes or more without its '\n' gets the over-long
 * error and ends the connection; a final line without '\n' is answered at
 * EOF) and calls control_answer for each.  Every reply must be exactly one
 * JSON object without a newline (json_loads); each is also formatted by
 * granflowctl's --human printer, to /dev/null.  Anything else aborts.
 */
#include <errno.h>
#include <math.h>
#include <poll.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <jansson.h>

#include "granflow/protocol.h"
#include "../src/daemon/control.h"

/* granflowctl's printers, without its main. */
#define GFCTL_NO_SUMMARY /* the printers only: no HDF5 in the harness */
#define main granflowctl_main
#include "../src/client/granflowctl.c"
#undef main

enum { CFG_SOCKET = 1, CFG_CKPT_FAILS = 2, CFG_STOP_FAILS = 4, CFG_NO_SERIES = 8,
       CFG_EMPTY_SERIES = 16, CFG_BAD_UTF8 = 32, CFG_CLIENT = 128 };

static unsigned cfg;

/* ------------------------------------------------------------ fake daemon */

static uint64_t steps[4] = { 1000, 2000, 3000, 4000 };
static double times[4] = { 0.5, 1.0, 1.5, 2.25 };
static double t_vals[4] = { 0.0123, 0.0125, NAN, 0.0119 };
static double g_vals[4] = { 1.0, 0.998, 1.002, INFINITY };
static double state_vals[4] = { 0, 1, 2, 2 };
static double frac_vals[4] = { 0.1, 0.4, 0.7, 0.72 };
static double centre_vals[4] = { NAN, NAN, 0.31, 0.33 };
static double width_vals[4] = { 0, 0, 0.2, 0.21 };
static double psi6_vals[4] = { 0.05, 0.3, 0.6, 0.61 };
static gf_series series[GF_SERIES_COUNT];

static const char bad_utf8[] = "bad\xff\xfe\xc0\x80name";

static void fake_status(void *ctx, control_status *ret)
{
	ret->scene = cfg & CFG_BAD_UTF8 ? bad_utf8 : "usf-nu0.50-e0.70";
	ret->phase = "measuring";
	ret->collisions = 123456789;
	ret->time = 42.5;
	ret->rate = 1.5e6;
	ret->eta = cfg & CFG_EMPTY_SERIES ? NAN : 3600.25;
	ret->last_snapshot = cfg & CFG_NO_SERIES ? NULL :
			     cfg & CFG_BAD_UTF8 ? bad_utf8 : "/var/lib/granflow/x/snapshots/snap.h5";
	ret->digest = 0x0123456789abcdefull;
}

static const gf_series *fake_series(void *ctx, int which)
{
	if ((cfg & CFG_NO_SERIES) || which < 0 || which >= GF_SERIES_COUNT)
		return NULL;
	gf_series *s = &series[which];
	double *vals[GF_SERIES_COUNT] = {
		[GF_SERIES_T] = t_vals, [GF_SERIES_GAMMA_CAL] = g_vals,
		[GF_SERIES_CRYSTAL_STATE] = state_vals, [GF_SERIES_CRYSTAL_FRACTION] = frac_vals,
		[GF_SERIES_BAND_CENTRE] = centre_vals, [GF_SERIES_BAND_WIDTH] = width_vals,
		[GF_SERIES_PSI6] = psi6_vals,
	};
	*s = (gf_series){ .n = cfg & CFG_EMPTY_SERIES ? 0 : 4, .cap = 4, .every = 1000,
			  .step = steps, .time = times, .value = vals[which] };
	return s;
}

static void fake_report(void *ctx, gf_report *ret)
{
	memset(ret, 0, sizeof(*ret));
	ret->phase = (int)(cfg >> 3) & 3;
	ret->collisions = 123456789;
	ret->measured_collisions = 100000000;
	ret->time = 42.5;
	ret->measured_time = 30.0;
	for (int k = 0; k < GF_AVG_COUNT; k++) {
		ret->have[k] = (k + (int)cfg) % 3 != 0;
		ret->avg[k].mean = k % 5 == 0 ? NAN : 0.1 * k;
		ret->avg[k].err = k % 4 == 0 ? INFINITY : 0.001 * k;
		ret->avg[k].blocks = k;
	}
	ret->stationary = (cfg >> 1) & 1;
	snprintf(ret->verdict, sizeof(ret->verdict), "%s",
		 cfg & CFG_BAD_UTF8 ? bad_utf8 : "stationary; targets met (N1 ± 0.4 %)");
}

static int fake_snapshot(unsigned fails, char *ret_path, size_t pathlen, char *err, size_t errlen)
{
	if (cfg & fails) {
		snprintf(err, errlen, "%s: cannot write the snapshot: No space left on device",
			 cfg & CFG_BAD_UTF8 ? bad_utf8 : "/var/lib/granflow/x/snapshots/.tmp");
		return -ENOSPC;
	}
	snprintf(ret_path, pathlen, "%s",
		 cfg & CFG_BAD_UTF8 ? bad_utf8 : "/var/lib/granflow/x/snapshots/snap-0000123456789.h5");
	return 0;
}

static int fake_checkpoint(void *ctx, char *ret_path, size_t pathlen, char *err, size_t errlen)
{
	return fake_snapshot(CFG_CKPT_FAILS, ret_path, pathlen, err, errlen);
}

static int fake_stop(void *ctx, char *ret_path, size_t pathlen, char *err, size_t errlen)
{
	return fake_snapshot(CFG_STOP_FAILS, ret_path, pathlen, err, errlen);
}

static const control_ops ops = {
	.ctx = NULL, .status = fake_status, .series = fake_series, .report = fake_report,
	.checkpoint = fake_checkpoint, .stop = fake_stop,
};

/* ------------------------------------------------------------ replies */

struct replies {
	char **text;
	size_t n, cap;
};

static void replies_add(struct replies *r, char *text)
{
	if (r->n == r->cap) {
		r->cap = r->cap ? 2 * r->cap : 64;
		r->text = realloc(r->text, r->cap * sizeof(*r->text));
		if (!r->text)
			abort();
	}
	r->text[r->n++] = text;
}

static void replies_free(struct replies *r)
{
	for (size_t k = 0; k < r->n; k++)
		free(r->text[k]);
	free(r->text);
	*r = (struct replies){ 0 };
}

/* The reply must be one JSON object on one line; format it as granflowctl
 * --human would for the request's first word. */
static void check_reply(const char *text, const char *cmd)
{
	json_error_t jerr;
	if (!text || strchr(text, '\n'))
		abort();
	json_t *j = json_loads(text, JSON_REJECT_DUPLICATES, &jerr);
	if (!json_is_object(j)) {
		fprintf(stderr, "not a JSON object: %s (%s)\n", text, jerr.text);
		abort();
	}
	print_human(cmd, j);
	json_decref(j);
}

/* The request's first word (as the daemon splits it), for the printer. */
static void first_word(const uint8_t *line, size_t len, char *ret, size_t retlen)
{
	size_t i = 0, n = 0;
	while (i < len && (line[i] == ' ' || line[i] == '\t'))
		i++;
	while (i < len && line[i] != ' ' && line[i] != '\t' && line[i] != '\r' && n + 1 < retlen)
		ret[n++] = line[i] ? (char)line[i] : '?', i++;
	ret[n] = 0;
}

/* Split as a connection does and answer each line; *ret_cmds gets the first
 * word of each request. */
static void answer_pure(const uint8_t *data, size_t size, struct replies *ret, struct replies *ret_cmds)
{
	size_t pos = 0;
	while (pos < size) {
		const uint8_t *nl = memchr(data + pos, '\n', size - pos);
		size_t len = nl ? (size_t)(nl - (data + pos)) : size - pos;
		char cmd[32];
		char *text;
		first_word(data + pos, len, cmd, sizeof(cmd));
		/* the input buffer holds GF_PROTO_MAX_REQUEST bytes, '\n' included */
		text = control_answer(&ops, (const char *)data + pos,
				      len >= GF_PROTO_MAX_REQUEST ? GF_PROTO_MAX_REQUEST : len);
		if (!text)
			abort();
		check_reply(text, cmd);
		replies_add(ret, text);
		replies_add(ret_cmds, strdup(cmd));
		if (len >= GF_PROTO_MAX_REQUEST || !nl)
			break;
		pos += len + 1;
	}
}

/* ------------------------------------------------------------ socket mode */

static control *ctl;
static char sock_path[108];

static void socket_done(void)
{
	ctl = control_finish(ctl);
}

static void socket_init(void)
{
	char err[512];
	snprintf(sock_path, sizeof(sock_path), "/tmp/gf-fuzz-protocol-%d.sock", (int)getpid());
	if (control_init(sock_path, &ops, &ctl, err, sizeof(err)) < 0) {
		fprintf(stderr, "fuzz_protocol: %s\n", err);
		exit(1);
	}
	atexit(socket_done);
}

/* Send the stream in chunks, serve with control_poll, read the replies
 * until the daemon closes the connection. */
static void answer_socket(const uint8_t *data, size_t size, struct replies *ret)
{
	struct sockaddr_un sa = { .sun_family = AF_UNIX };
	snprintf(sa.sun_path, sizeof(sa.sun_path), "%s", sock_path);
	int fd = socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
	if (fd < 0 || connect(fd, (struct sockaddr *)&sa, sizeof(sa)) < 0)
		abort();
	uint32_t seed = 2463534242u ^ (uint32_t)size ^ ((uint32_t)cfg << 16);
	size_t sent = 0, in_len = 0, in_cap = 1 << 16;
	char *in = malloc(in_cap);
	int wr_open = 1;
	if (!in)
		abort();
	for (long iter = 0;; iter++) {
		if (iter > 10000000)
			abort(); /* the daemon never closed the connection */
		if (wr_open && sent < size) {
			seed ^= seed << 13, seed ^= seed >> 17, seed ^= seed << 5;
			size_t chunk = 1 + seed % (seed & 1 ? 17 : 6000);
			if (chunk > size - sent)
				chunk = size - sent;
			ssize_t w = send(fd, data + sent, chunk, MSG_NOSIGNAL | MSG_DONTWAIT);
			if (w > 0)
				sent += (size_t)w;
			else if (w < 0 && errno == EPIPE)
				wr_open = 0; /* closed after an over-long request */
			else if (w < 0 && errno != EAGAIN)
				abort();
		}
		if (wr_open && sent == size) {
			shutdown(fd, SHUT_WR);
			wr_open = 0;
		}
		control_poll(ctl, 0);
		for (;;) {
			if (in_cap - in_len < 4096) {
				in_cap *= 2;
				in = realloc(in, in_cap);
				if (!in)
					abort();
			}
			ssize_t r = recv(fd, in + in_len, in_cap - in_len, MSG_DONTWAIT);
			if (r > 0) {
				in_len += (size_t)r;
				continue;
			}
			if (r == 0)
				goto eof;
			if (errno == EAGAIN)
				break;
			fprintf(stderr, "fuzz_protocol: recv: %s\n", strerror(errno));
			abort(); /* e.g. ECONNRESET: the daemon closed with unread input */
		}
	}
eof:
	close(fd);
	/* every reply line ends in '\n' */
	if (in_len > 0 && in[in_len - 1] != '\n')
		abort();
	for (size_t pos = 0; pos < in_len;) {
		char *nl = memchr(in + pos, '\n', in_len - pos);
		size_t len = (size_t)(nl - (in + pos));
		char *text = strndup(in + pos, len);
		if (!text || strlen(text) != len)
			abort();
		replies_add(ret, text);
		pos += len + 1;
	}
	free(in);
}

/* ------------------------------------------------------------ client mode */

#ifdef FUZZ_CLIENT
static void client_mode(const uint8_t *data, size_t size)
{
	static const char *cmds[] = { GF_CMD_STATUS, GF_CMD_GET, GF_CMD_SERIES, GF_CMD_OBSERVABLES,
				      GF_CMD_CRYSTAL, GF_CMD_CHECKPOINT, GF_CMD_STOP, GF_CMD_HELP };
	json_error_t jerr;
	json_t *j = json_loadb((const char *)data, size, JSON_DISABLE_EOF_CHECK, &jerr);
	if (json_is_object(j))
		for (size_t k = 0; k < sizeof(cmds) / sizeof(cmds[0]); k++)
			print_human(cmds[k], j);
	json_decref(j);
}
#endif

/* ------------------------------------------------------------ entry */

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
	if (!freopen("/dev/null", "w", stdout))
		abort();
	return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	struct replies want = { 0 }, cmds = { 0 }, got = { 0 };
	if (size == 0)
		return 0;
	cfg = data[0];
	data++, size--;
#ifdef FUZZ_CLIENT
	if (cfg & CFG_CLIENT) {
		client_mode(data, size);
		return 0;
	}
#endif
	answer_pure(data, size, &want, &cmds);
	if (cfg & CFG_SOCKET) {
		if (!ctl)
			socket_init();
		answer_socket(data, size, &got);
		if (got.n != want.n) {
			fprintf(stderr, "socket gave %zu replies, the pure split %zu\n", got.n, want.n);
			abort();
		}
		for (size_t k = 0; k < got.n; k++)
			if (strcmp(got.text[k], want.text[k])) {
				fprintf(stderr, "reply %zu differs:\n socket %s\n pure   %s\n", k,
					got.text[k], want.text[k]);
				abort();
			}
	}
	replies_free(&want);
	replies_free(&cmds);
	replies_free(&got);
	return 0;
}
