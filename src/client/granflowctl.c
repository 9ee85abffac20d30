/* granflowctl.c - the control client: one request to a running granflowd,
 * its reply printed as the JSON line or, with --human, in readable form.
 *
 * Exit status: 0 success, 1 error reply (or an unreadable reply), 2 usage
 * error, 3 no daemon listening (or no reply in time).
 */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include <jansson.h>

#include "granflow/granflow.h"
#include "granflow/protocol.h"
#ifndef GFCTL_NO_SUMMARY
#include "summary.h"
#endif

#define EXIT_REPLY_ERROR 1
#define EXIT_USAGE 2
#define EXIT_NO_DAEMON 3

/* Where the unit granflowd@NAME keeps its socket and its state
 * (RuntimeDirectory=, StateDirectory= of systemd/granflowd@.service.in). */
#define GFCTL_RUN_DIR "/run/granflow"
#define GFCTL_STATE_DIR "/var/lib/granflow"

/* A reply can be long (series of up to GF_PROTO_SERIES_LIMIT_MAX points). */
#define MAX_REPLY (64u << 20)

static void usage(FILE *f)
{
	fprintf(f,
"Usage: granflowctl [OPTIONS] COMMAND [ARGS] [OPTIONS]\n"
"       granflowctl summary [RESULTS.h5]\n"
"\n"
"Send one request to a running granflowd and print its reply: one JSON object\n"
"on one line, or with --human a readable form.  Protocol version %d.\n"
"Options may come before or after the command; '--' ends them.\n"
"\n"
"Commands:\n"
"  status                       scene, phase, collisions, time, rate, ETA, last snapshot\n"
"  get T|gamma_cal              latest sampled value and its time\n"
"  series T|gamma_cal [since=TIME] [limit=N]\n"
"                               sampled points with time > TIME, the last N\n"
"                               (default %d, at most %d)\n"
"  observables                  every measured average with its unit, standard\n"
"                               error, blocks, n_eff, drift z; the slow shear mode\n"
"  crystal                      crystal status\n"
"  checkpoint                   write a snapshot now; prints its path\n"
"  stop                         final snapshot and results.h5, then granflowd exits 0\n"
"  help                         the daemon's own list of commands and the units\n"
"  summary [RESULTS.h5]         the table of averages: of the results file, or\n"
"                               without one of the running daemon the options\n"
"                               name (when none listens: its results.h5, else\n"
"                               ./granflow-state/results.h5)\n"
"\n"
"Options:\n"
"  --socket PATH     control socket (default $RUNTIME_DIRECTORY/%s, else\n"
"                    ./granflow-state/%s)\n"
"  --state-dir DIR   the daemon's state directory: DIR/%s\n"
"  --instance NAME   the systemd instance granflowd@NAME: %s/NAME/%s\n"
"                    (results in %s/NAME)\n"
"  --human           readable output: status as key: value lines, observables as\n"
"                    the summary's table (mean ± error with matching digits,\n"
"                    unit, drift z), series as two columns\n"
"  --timeout SEC     wait at most SEC seconds for the reply (default 30)\n"
"  -h, --help        this text\n"
"  --version         program and protocol version\n"
"\n"
"Exit status: 0 success, 1 the daemon answered with an error (summary: the file\n"
"is unreadable or not a results file), 2 usage error, 3 no granflowd reachable\n"
"on the socket (none listening, permission denied, or no reply in time).\n",
		GF_PROTOCOL_VERSION, GF_PROTO_SERIES_LIMIT, GF_PROTO_SERIES_LIMIT_MAX,
		GF_PROTO_SOCKET_NAME, GF_PROTO_SOCKET_NAME, GF_PROTO_SOCKET_NAME,
		GFCTL_RUN_DIR, GF_PROTO_SOCKET_NAME, GFCTL_STATE_DIR);
}

/* One line for a usage error, then where to read more. */
static int usage_error(const char *fmt, const char *what)
{
	fprintf(stderr, "granflowctl: ");
	fprintf(stderr, fmt, what);
	fprintf(stderr, "; see 'granflowctl --help'\n");
	return EXIT_USAGE;
}

/* An instance name is a scene name: A-Z a-z 0-9 . _ - + (no '/', not "." or ".."). */
static int valid_instance(const char *s)
{
	if (!*s || !strcmp(s, ".") || !strcmp(s, "..") || strlen(s) > 100)
		return 0;
	for (; *s; s++)
		if (!strchr("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789._-+", *s))
			return 0;
	return 1;
}

static double mono_now(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* ------------------------------------------------------------ output */

static void print_value(FILE *f, const json_t *v)
{
	switch (json_typeof(v)) {
	case JSON_STRING: fputs(json_string_value(v), f); break;
	case JSON_INTEGER: fprintf(f, "%lld", (long long)json_integer_value(v)); break;
	case JSON_REAL: fprintf(f, "%.10g", json_real_value(v)); break;
	case JSON_TRUE: fputs("yes", f); break;
	case JSON_FALSE: fputs("no", f); break;
	case JSON_NULL: fputs("-", f); break;
	default: {
		char *s = json_dumps(v, JSON_COMPACT);
		fputs(s ? s : "?", f);
		free(s);
	}
	}
}

static void print_keyvals(const json_t *o)
{
	const char *key;
	json_t *v;
	int w = 0;
	json_object_foreach((json_t *)o, key, v) {
		int n = (int)strlen(key);
		if (n > w)
			w = n;
	}
	json_object_foreach((json_t *)o, key, v) {
		/* the colon right after the key, then aligned values */
		printf("%s:%*s", key, w - (int)strlen(key) + 1, "");
		double eta = json_is_number(v) ? json_number_value(v) : NAN;
		if (!strcmp(key, GF_PF_ETA) && eta >= 0 && eta < 1e15) {   /* else printed as is */
			long t = (long)eta;
			printf("%.0f s (%02ld:%02ld:%02ld)", json_number_value(v), t / 3600, (t / 60) % 60, t % 60);
		} else {
			print_value(stdout, v);
		}
		printf("\n");
	}
}

/* The rows of the table of averages from an `observables` reply. */
static int reply_rows(const json_t *r, gf_table_row *rows, int max)
{
	const json_t *obs = json_object_get(r, GF_PF_OBSERVABLES);
	const char *key;
	json_t *v;
	int n = 0;
	json_object_foreach((json_t *)obs, key, v) {
		if (n == max)
			break;
		gf_table_row *row = &rows[n++];
		const json_t *m = json_object_get(v, GF_PF_MEAN), *e = json_object_get(v, GF_PF_STDERR);
		const json_t *b = json_object_get(v, GF_PF_BLOCKS), *ne = json_object_get(v, GF_PF_N_EFF);
		const json_t *dz = json_object_get(v, GF_PF_DRIFT_Z);
		const char *st = json_string_value(json_object_get(v, GF_PF_STDERR_REASON));
		const char *u = json_string_value(json_object_get(v, GF_PF_UNIT));
		snprintf(row->name, sizeof(row->name), "%s", key);
		snprintf(row->unit, sizeof(row->unit), "%s", u ? u : gf_avg_unit_by_name(key));
		snprintf(row->status, sizeof(row->status), "%s", st ? st : "ok");
		row->mean = json_is_number(m) ? json_number_value(m) : NAN;
		row->err = json_is_number(e) ? json_number_value(e) : NAN;
		row->blocks = json_is_number(b) ? json_number_value(b) : NAN;
		row->n_eff = json_is_number(ne) ? json_number_value(ne) : NAN;
		row->drift = json_is_number(dz) ? json_number_value(dz) : NAN;
	}
	return n;
}

/* The table, the slow mode and the verdict from an `observables` reply:
 * what `summary` and `observables --human` print (the table is the one of
 * granflowctl summary FILE and of granflowd's end-of-run summary). */
static void print_observables(const json_t *r)
{
	gf_table_row rows[GF_AVG_COUNT + 16];
	char *table = gf_table_format(rows, reply_rows(r, rows, GF_AVG_COUNT + 16));
	const json_t *slow = json_object_get(r, GF_PF_SLOW_MODE), *st = json_object_get(r, GF_PF_STATIONARY);
	const char *verdict = json_string_value(json_object_get(r, GF_PF_VERDICT));
	fputs(table ? table : "  (out of memory for the table)\n", stdout);
	free(table);
	if (json_is_object(slow) && json_is_number(json_object_get(slow, GF_PF_TAU_TIME)))
		printf("  slow shear mode (k = 2 pi/L): decay time %.3g 1/gamma (%.3g collisions per "
		       "disk)%s\n", json_number_value(json_object_get(slow, GF_PF_TAU_TIME)),
		       json_number_value(json_object_get(slow, GF_PF_TAU_COLL)),
		       json_is_true(json_object_get(slow, GF_PF_TRUSTED)) ? "" : ", too short");
	printf("\nstationary: %s\n", json_is_true(st) ? "yes" : json_is_false(st) ? "no" : "-");
	if (verdict && *verdict)
		printf("verdict: %s\n", verdict);
}

/* `granflowctl summary` against a running daemon: 0, or 1 for an error reply. */
static int summary_reply(const char *path, const char *text)
{
	json_error_t jerr;
	json_t *r = json_loads(text, 0, &jerr);
	const json_t *error = json_object_get(r, GF_PF_ERROR);
	if (!json_is_object(r) || error || !json_is_object(json_object_get(r, GF_PF_OBSERVABLES))) {
		fprintf(stderr, "granflowctl: granflowd on %s: %s\n", path,
			json_is_string(error) ? json_string_value(error) : "unreadable observables reply");
		json_decref(r);
		return EXIT_REPLY_ERROR;
	}
	const json_t *mc = json_object_get(r, GF_PF_MEASURED_COLLISIONS);
	const json_t *mt = json_object_get(r, GF_PF_MEASURED_TIME);
	const char *phase = json_string_value(json_object_get(r, GF_PF_PHASE));
	printf("granflowd on %s (running)\n", path);
	printf("phase %s; measured %.0f collisions over t = %g\n\n", phase ? phase : "-",
	       json_is_number(mc) ? json_number_value(mc) : NAN,
	       json_is_number(mt) ? json_number_value(mt) : NAN);
	print_observables(r);
	json_decref(r);
	if (fflush(stdout) != 0 || ferror(stdout)) {
		fprintf(stderr, "granflowctl: Failed to write the summary: %s\n", strerror(errno));
		return EXIT_REPLY_ERROR;
	}
	return 0;
}

static void print_series(const json_t *r)
{
	const json_t *t = json_object_get(r, GF_PF_T), *v = json_object_get(r, GF_PF_VALUE);
	const char *name = json_string_value(json_object_get(r, GF_PF_NAME));
	printf("# %-20s %22s\n", "t", name ? name : "value");
	for (size_t i = 0; i < json_array_size(t) && i < json_array_size(v); i++) {
		const json_t *a = json_array_get(t, i), *b = json_array_get(v, i);
		printf("  %-20.12g ", json_is_number(a) ? json_number_value(a) : NAN);
		if (json_is_number(b))
			printf("%22.12g\n", json_number_value(b));
		else
			printf("%22s\n", "-");
	}
}

static void print_help(const json_t *r)
{
	const json_t *cmds = json_object_get(r, GF_PF_COMMANDS);
	printf("granflowd control protocol %lld\n",
	       (long long)json_integer_value(json_object_get(r, GF_PF_PROTOCOL)));
	for (size_t i = 0; i < json_array_size(cmds); i++) {
		const json_t *c = json_array_get(cmds, i);
		const char *u = json_string_value(json_object_get(c, GF_PF_USAGE));
		const char *d = json_string_value(json_object_get(c, GF_PF_DOC));
		printf("  %-44s %s\n", u ? u : "?", d ? d : "");
	}
}

static void print_human(const char *cmd, const json_t *r)
{
	if (!strcmp(cmd, GF_CMD_OBSERVABLES) && json_is_object(json_object_get(r, GF_PF_OBSERVABLES)))
		print_observables(r);
	else if (!strcmp(cmd, GF_CMD_SERIES) && json_is_array(json_object_get(r, GF_PF_T)))
		print_series(r);
	else if (!strcmp(cmd, GF_CMD_HELP) && json_is_array(json_object_get(r, GF_PF_COMMANDS)))
		print_help(r);
	else
		print_keyvals(r);
}

/* Send the request line req (len bytes, '\n' included) to the socket at
 * path and read one reply line into *ret (malloc'd, NUL-terminated, without
 * the '\n').  0, or the exit status with one line on stderr; with quiet, a
 * socket nobody listens on (ENOENT, ECONNREFUSED) returns EXIT_NO_DAEMON
 * without a word (summary then reads the results file). */
/* Connect to the socket at path: 0 with *ret_fd, or the exit status (see
 * request for quiet). */
static int connect_to(const char *path, int quiet, int *ret_fd)
{
	struct sockaddr_un sa = { .sun_family = AF_UNIX };
	if (strlen(path) >= sizeof(sa.sun_path)) {
		fprintf(stderr, "granflowctl: socket path %s is longer than %zu bytes\n", path,
			sizeof(sa.sun_path) - 1);
		return EXIT_USAGE;
	}
	memcpy(sa.sun_path, path, strlen(path) + 1);
	int fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
	if (fd < 0) {
		fprintf(stderr, "granflowctl: Failed to create a socket: %s\n", strerror(errno));
		return EXIT_NO_DAEMON;
	}
	if (connect(fd, (struct sockaddr *)&sa, sizeof(sa)) < 0) {
		int e = errno;
		if (quiet && (e == ECONNREFUSED || e == ENOENT || e == ENOTDIR))
			;
		else if (e == ECONNREFUSED || e == ENOENT || e == ENOTDIR)
			fprintf(stderr, "granflowctl: no granflowd listening on %s (%s)\n", path,
				e == ECONNREFUSED ? "connection refused" : "no such file");
		else if (e == EACCES || e == EPERM)
			fprintf(stderr, "granflowctl: permission denied on %s: the socket or its directory is "
				"not open to this user (a service instance: join the group granflow, "
				"docs/service.md)\n", path);
		else
			fprintf(stderr, "granflowctl: cannot connect to %s: %s\n", path, strerror(e));
		close(fd);
		return EXIT_NO_DAEMON;
	}
	*ret_fd = fd;
	return 0;
}

static int request(const char *path, const char *req, size_t len, double timeout, int quiet,
		   char **ret)
{
	int fd = -1, rc = connect_to(path, quiet, &fd);
	if (rc)
		return rc;
	/* send, then read one line */
	double deadline = mono_now() + timeout;
	for (size_t off = 0; off < len;) {
		ssize_t w = send(fd, req + off, len - off, MSG_NOSIGNAL);
		if (w < 0) {
			if (errno == EINTR)
				continue;
			fprintf(stderr, "granflowctl: Failed to send the request to %s: %s\n", path,
				strerror(errno));
			close(fd);
			return EXIT_NO_DAEMON;
		}
		off += (size_t)w;
	}
	shutdown(fd, SHUT_WR);
	char *buf = NULL;
	size_t blen = 0, bcap = 0;
	char *nl = NULL;
	while (!nl) {
		double left = deadline - mono_now();
		struct pollfd p = { .fd = fd, .events = POLLIN };
		int np = left > 0 ? poll(&p, 1, (int)(left * 1e3) + 1) : 0;
		if (np < 0 && errno == EINTR)
			continue;
		if (np <= 0) {
			fprintf(stderr, "granflowctl: no reply from granflowd on %s within %g s\n", path, timeout);
			free(buf);
			close(fd);
			return EXIT_NO_DAEMON;
		}
		if (blen + 65536 > bcap) {
			if (bcap >= MAX_REPLY) {
				fprintf(stderr, "granflowctl: the reply is longer than %u bytes\n", MAX_REPLY);
				free(buf);
				close(fd);
				return EXIT_REPLY_ERROR;
			}
			bcap = bcap ? 2 * bcap : 65536 * 2;
			char *nb = realloc(buf, bcap);
			if (!nb) {
				fprintf(stderr, "granflowctl: out of memory reading the reply\n");
				free(buf);
				close(fd);
				return EXIT_REPLY_ERROR;
			}
			buf = nb;
		}
		ssize_t r = recv(fd, buf + blen, bcap - blen - 1, 0);
		if (r < 0 && errno == EINTR)
			continue;
		if (r <= 0) {
			fprintf(stderr, "granflowctl: granflowd on %s closed the connection without a reply%s%s\n",
				path, r < 0 ? ": " : "", r < 0 ? strerror(errno) : "");
			free(buf);
			close(fd);
			return EXIT_NO_DAEMON;
		}
		nl = memchr(buf + blen, '\n', (size_t)r);
		blen += (size_t)r;
	}
	close(fd);
	*nl = 0;
	*ret = buf;
	return 0;
}

/* ------------------------------------------------------------ main */

/* The command line. */
struct cli {
	const char *socket_path, *state_dir, *instance;
	int human;
	double timeout;
	char path[sizeof(((struct sockaddr_un *)0)->sun_path) + 64]; /* the socket */
};

/* Options anywhere (GNU permutation): `granflowctl status --human` never
 * sends --human to the daemon; `--` ends the options.  ":" first: report a
 * missing argument ourselves, in one line.  -1 to go on, else the exit status. */
static int parse_options(int argc, char **argv, struct cli *o)
{
	enum { OPT_SOCKET = 256, OPT_STATE, OPT_INSTANCE, OPT_HUMAN, OPT_TIMEOUT, OPT_VERSION };
	static const struct option opts[] = {
		{ "socket", required_argument, NULL, OPT_SOCKET },
		{ "state-dir", required_argument, NULL, OPT_STATE },
		{ "instance", required_argument, NULL, OPT_INSTANCE },
		{ "human", no_argument, NULL, OPT_HUMAN },
		{ "timeout", required_argument, NULL, OPT_TIMEOUT },
		{ "help", no_argument, NULL, 'h' },
		{ "version", no_argument, NULL, OPT_VERSION },
		{ NULL, 0, NULL, 0 },
	};
	int c;
	char *end;
	opterr = 0;
	while ((c = getopt_long(argc, argv, ":h", opts, NULL)) != -1) {
		switch (c) {
		case OPT_SOCKET: o->socket_path = optarg; break;
		case OPT_STATE: o->state_dir = optarg; break;
		case OPT_INSTANCE:
			if (!valid_instance(optarg))
				return usage_error("--instance wants a scene name of A-Z a-z 0-9 . _ - + "
						   "(got '%s')", optarg);
			o->instance = optarg;
			break;
		case OPT_HUMAN: o->human = 1; break;
		case OPT_TIMEOUT:
			o->timeout = strtod(optarg, &end);
			if (end == optarg || *end || !(o->timeout > 0) || o->timeout > 1e6)
				return usage_error("--timeout must be a number of seconds in (0, 1e6] (got '%s')",
						   optarg);
			break;
		case 'h': usage(stdout); return 0;
		case OPT_VERSION:
			printf("granflowctl %s (control protocol %d)\n", GF_VERSION_STRING, GF_PROTOCOL_VERSION);
			return 0;
		case ':':
			return usage_error("option '%s' needs an argument", argv[optind - 1]);
		default: {
			char shortopt[3] = { '-', (char)optopt, 0 };
			return usage_error("unknown option '%s'", optopt ? shortopt : argv[optind - 1]);
		}
		}
	}
	if ((o->socket_path != NULL) + (o->state_dir != NULL) + (o->instance != NULL) > 1)
		return usage_error("%s", "--socket, --state-dir and --instance name the same thing: give one");
	if (optind >= argc)
		return usage_error("%s", "no command given");
	return -1;
}

/* The socket the options name. */
static void socket_of(struct cli *o)
{
	size_t len = sizeof(o->path);
	const char *rt = getenv("RUNTIME_DIRECTORY");
	if (o->socket_path)
		snprintf(o->path, len, "%s", o->socket_path);
	else if (o->instance)
		snprintf(o->path, len, "%s/%s/%s", GFCTL_RUN_DIR, o->instance, GF_PROTO_SOCKET_NAME);
	else if (o->state_dir)
		snprintf(o->path, len, "%s/%s", o->state_dir, GF_PROTO_SOCKET_NAME);
	else if (rt && *rt)
		snprintf(o->path, len, "%s/%s", rt, GF_PROTO_SOCKET_NAME);
	else
		snprintf(o->path, len, "./granflow-state/%s", GF_PROTO_SOCKET_NAME);
}

/* `summary [FILE]`: without a file the running daemon's table, else (or when
 * no daemon listens) the results file's. */
static int cmd_summary(const struct cli *o, int nargs, char **args)
{
	char file[4096];
	if (nargs > 1)
		return usage_error("%s", "summary takes at most one file");
	if (nargs == 1)
		snprintf(file, sizeof(file), "%s", args[0]);
	else if (o->state_dir)
		snprintf(file, sizeof(file), "%s/results.h5", o->state_dir);
	else if (o->instance)
		snprintf(file, sizeof(file), "%s/%s/results.h5", GFCTL_STATE_DIR, o->instance);
	else
		snprintf(file, sizeof(file), "./granflow-state/results.h5");
	if (nargs == 0) {
		char *reply = NULL;
		int rc = request(o->path, "observables\n", 12, o->timeout, 1, &reply);
		if (rc == 0) {
			rc = summary_reply(o->path, reply);
			free(reply);
			return rc;
		}
		if (rc != EXIT_NO_DAEMON)
			return rc;
	}
#ifndef GFCTL_NO_SUMMARY
	int rc = gfctl_summary(file, stdout);
	if (fflush(stdout) != 0 || ferror(stdout)) {
		fprintf(stderr, "granflowctl: Failed to write the summary: %s\n", strerror(errno));
		return EXIT_REPLY_ERROR;
	}
	return rc;
#else
	return EXIT_USAGE;
#endif
}

/* The request line of the words args[0 .. n-1], '\n' included: its length, or -1. */
static int request_line(int n, char **args, char *req)
{
	size_t len = 0;
	for (int k = 0; k < n; k++) {
		size_t w = strlen(args[k]);
		if (w == 0 || strpbrk(args[k], " \t\r\n")) {
			fprintf(stderr, "granflowctl: argument '%s' is empty or contains blanks or newlines\n",
				args[k]);
			return -1;
		}
		if (len + w + 2 > GF_PROTO_MAX_REQUEST) {
			fprintf(stderr, "granflowctl: the request is longer than %d bytes\n",
				GF_PROTO_MAX_REQUEST);
			return -1;
		}
		if (len)
			req[len++] = ' ';
		memcpy(req + len, args[k], w);
		len += w;
	}
	req[len++] = '\n';
	return (int)len;
}

/* Print the reply line buf as it came or, with human, readable. */
static int print_reply(const struct cli *o, const char *cmd, const char *buf)
{
	json_error_t jerr;
	json_t *reply = json_loads(buf, 0, &jerr);
	if (!json_is_object(reply)) {
		fprintf(stderr, "granflowctl: unreadable reply from granflowd (%s): %.200s\n",
			reply ? "not a JSON object" : jerr.text, buf);
		json_decref(reply);
		return EXIT_REPLY_ERROR;
	}
	const json_t *error = json_object_get(reply, GF_PF_ERROR);
	int status = error ? EXIT_REPLY_ERROR : 0;
	if (!o->human)
		puts(buf);
	else if (error)
		fprintf(stderr, "granflowctl: %s\n", json_is_string(error) ? json_string_value(error) : buf);
	else
		print_human(cmd, reply);
	json_decref(reply);
	if (fflush(stdout) != 0 || ferror(stdout)) {
		fprintf(stderr, "granflowctl: Failed to write the reply: %s\n", strerror(errno));
		return EXIT_REPLY_ERROR;
	}
	return status;
}

int main(int argc, char **argv)
{
	struct cli o = { .timeout = 30 };
	char req[GF_PROTO_MAX_REQUEST + 1], *buf = NULL;
	int rc = parse_options(argc, argv, &o);
	if (rc >= 0)
		return rc;
	const char *cmd = argv[optind];
	socket_of(&o);
	if (!strcmp(cmd, "summary"))
		return cmd_summary(&o, argc - optind - 1, argv + optind + 1);
	int len = request_line(argc - optind, argv + optind, req);
	if (len < 0)
		return EXIT_USAGE;
	rc = request(o.path, req, (size_t)len, o.timeout, 0, &buf);
	if (rc)
		return rc;
	rc = print_reply(&o, cmd, buf);
	free(buf);
	return rc;
}
