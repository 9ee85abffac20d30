/* test-control.c - the incremental `series` reply of the control socket.
 *
 * A reply of more than DEFER_POINTS points is written piecewise from a
 * copy of the points, a bounded slice per control_poll.  This checks, on a
 * real socket, that the bytes are exactly those control_answer (the whole
 * jansson reply) gives, for values that exercise every formatting rule
 * (integers, exponents, negative, tiny, huge, non-finite); that the points
 * are those at the time of the request even if the series changes while
 * the reply is being written; that a second client's `status` is answered
 * in the same poll although a long reply is pending; and that the largest
 * legal reply takes many polls, each one short (no timing asserted).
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

#include "control.h"
#include "../check.h"

#define NPTS 100000

static gf_series ser;

static void op_status(void *ctx, control_status *ret)
{
	(void)ctx;
	ret->scene = "test";
	ret->phase = "measuring";
	ret->collisions = 42;
	ret->time = 1.5;
	ret->rate = 1e6;
	ret->eta = NAN;
	ret->last_snapshot = NULL;
	ret->digest = 0x1234;
}

static const gf_series *op_series(void *ctx, int which)
{
	(void)ctx;
	return which == GF_SERIES_T ? &ser : NULL;
}

static void op_report(void *ctx, gf_report *ret) { (void)ctx; memset(ret, 0, sizeof(*ret)); }
static int op_none(void *ctx, char *p, size_t pl, char *err, size_t el)
{
	(void)ctx; (void)p; (void)pl;
	snprintf(err, el, "not in this test");
	return -ENOTSUP;
}

static int connect_to(const char *path)
{
	struct sockaddr_un sa = { .sun_family = AF_UNIX };
	snprintf(sa.sun_path, sizeof(sa.sun_path), "%s", path);
	int fd = socket(AF_UNIX, SOCK_STREAM, 0);
	CHECK(fd >= 0);
	CHECK(connect(fd, (struct sockaddr *)&sa, sizeof(sa)) == 0);
	return fd;
}

/* Read what is there without blocking; append to *buf. */
static void drain(int fd, char **buf, size_t *len, size_t *cap)
{
	for (;;) {
		if (*len + 65536 > *cap) {
			*cap = (*cap + 65536) * 2;
			*buf = realloc(*buf, *cap);
			CHECK(*buf);
		}
		ssize_t r = recv(fd, *buf + *len, *cap - *len - 1, MSG_DONTWAIT);
		if (r <= 0)
			break;
		*len += (size_t)r;
	}
	(*buf)[*len] = 0;
}

int main(void)
{
	static const double special[] = { 0.0, -0.0, 1.0, -3.0, 1e20, 1e-5, 1.5e-300, 1e300,
					  123456789012345678.0, 0.1, 2.0 / 3.0, -1e-7 };
	ser.cap = ser.n = NPTS;
	ser.every = 1;
	ser.time = malloc(sizeof(double) * NPTS);
	ser.value = malloc(sizeof(double) * NPTS);
	ser.step = malloc(sizeof(uint64_t) * NPTS);
	CHECK(ser.time && ser.value && ser.step);
	srand(7);
	for (int i = 0; i < NPTS; i++) {
		ser.time[i] = 0.001 * i;
		ser.step[i] = (uint64_t)i;
		double r = (double)rand() / RAND_MAX;
		ser.value[i] = i < 12 ? special[i] : i == 12 ? NAN : i == 13 ? INFINITY :
			       r * pow(10.0, (rand() % 40) - 20);
	}
	control_ops ops = { .status = op_status, .series = op_series, .report = op_report,
			    .checkpoint = op_none, .stop = op_none };
	const char *req = "series T limit=100000";
	char *whole = control_answer(&ops, req, strlen(req));
	CHECK(whole);

	char dir[] = "/tmp/gf-test-control-XXXXXX", path[128];
	CHECK(mkdtemp(dir));
	snprintf(path, sizeof(path), "%s/control.sock", dir);
	char err[256];
	control *c = NULL;
	CHECK(control_init(path, &ops, &c, err, sizeof(err)) == 0);
	int a = connect_to(path), b = connect_to(path);
	CHECK(send(a, "series T limit=100000\n", 22, 0) == 22);
	control_poll(c, 100); /* accepts a, takes the request, copies the points */
	/* the series changes after the request: the reply must not */
	double saved = ser.value[NPTS - 1];
	ser.value[NPTS - 1] = 99.0;
	CHECK(send(b, "status\n", 7, 0) == 7);
	char *got = NULL, *st = NULL;
	size_t len = 0, cap = 0, slen = 0, scap = 0;
	int polls = 0, status_poll = -1;
	while ((len == 0 || got[len - 1] != '\n') && polls < 100000) {
		control_poll(c, 10);
		polls++;
		drain(a, &got, &len, &cap);
		if (status_poll < 0) {
			drain(b, &st, &slen, &scap);
			if (slen && st[slen - 1] == '\n')
				status_poll = polls;
		}
	}
	ser.value[NPTS - 1] = saved;
	size_t at = 0;
	while (at < len && whole[at] && got[at] == whole[at])
		at++;
	CHECKF(len == strlen(whole) + 1 && at == len - 1 && got[at] == '\n',
	       "the incremental reply (%zu bytes) differs from control_answer's (%zu bytes) "
	       "at byte %zu", len, strlen(whole) + 1, at);
	CHECK(status_poll >= 1 && status_poll <= 3 && strstr(st, "\"collisions\":42"));
	CHECKF(polls > 5, "the largest reply was written in %d polls; expected it spread over many", polls);
	printf("series reply of %zu bytes: %d polls, identical to control_answer; status "
	       "answered at poll %d\n", len, polls, status_poll);

	/* a small reply stays whole and in order after a large one */
	CHECK(send(a, "series T limit=5\nget T\n", 23, 0) == 23);
	len = 0;
	for (polls = 0; polls < 100 && (len == 0 || !strchr(strchr(got, '\n') + 1, '\n')); polls++) {
		control_poll(c, 10);
		drain(a, &got, &len, &cap);
	}
	char *small = control_answer(&ops, "series T limit=5", 16);
	CHECK(small && !strncmp(got, small, strlen(small)) && got[strlen(small)] == '\n');
	CHECK(strstr(got + strlen(small) + 1, "\"name\":\"T\""));
	free(small);

	/* a client gone mid-reply is dropped without harm */
	CHECK(send(b, "series T limit=100000\n", 22, 0) == 22);
	control_poll(c, 10);
	close(b);
	for (int k = 0; k < 50; k++)
		control_poll(c, 1);
	close(a);
	control_finish(c);
	rmdir(dir);
	free(whole);
	free(got);
	free(st);
	printf("ok\n");
	return 0;
}
