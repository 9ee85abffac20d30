/* benchutil.h - the clocks and the resident-memory probes shared by the bench tools. */
#ifndef GF_BENCHUTIL_H
#define GF_BENCHUTIL_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* CLOCK_MONOTONIC in seconds. */
static inline double now(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* CPU seconds of this process (CLOCK_PROCESS_CPUTIME_ID): on a shared
 * machine the wall clock counts the other jobs' time slices too. */
static inline double cpu_now(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* A size line of /proc/self/status in bytes ("VmRSS:" now, "VmHWM:" the
 * peak), or -1. */
static inline long long proc_status_bytes(const char *key)
{
	FILE *f = fopen("/proc/self/status", "r");
	char line[256];
	long long kb = -1;
	if (!f)
		return -1;
	while (fgets(line, sizeof(line), f))
		if (!strncmp(line, key, strlen(key))) {
			kb = strtoll(line + strlen(key), NULL, 10);
			break;
		}
	fclose(f);
	return kb < 0 ? -1 : kb * 1024;
}

/* Resident set size in bytes (VmRSS), or -1. */
static inline long long vmrss(void)
{
	return proc_status_bytes("VmRSS:");
}

#endif
