/* check.h - test assertions that are never compiled out. */
#ifndef GF_TEST_CHECK_H
#define GF_TEST_CHECK_H
#include <stdio.h>
#include <stdlib.h>

static int check_failures;

#define CHECK(cond) do { if (!(cond)) { \
	fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
	exit(1); } } while (0)

/* Like CHECK, with a printf-style explanation of the values involved. */
#define CHECKF(cond, ...) do { if (!(cond)) { \
	fprintf(stderr, "%s:%d: CHECK failed: %s: ", __FILE__, __LINE__, #cond); \
	fprintf(stderr, __VA_ARGS__); fputc('\n', stderr); exit(1); } } while (0)

static inline void check_unused(void) { (void)check_failures; }
#endif
