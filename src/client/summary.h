/* summary.h - `granflowctl summary RESULTS.h5`: the table of averages of a
 * results file (docs/files.md), read without a daemon. */
#ifndef GF_CLIENT_SUMMARY_H
#define GF_CLIENT_SUMMARY_H

#include <stdio.h>

/* Print the table of /averages of the results file `path` to `out`.
 * Returns 0, or 1 with one sentence on stderr naming the file and what is
 * wrong (missing, not HDF5, no /averages: e.g. a snapshot). */
int gfctl_summary(const char *path, FILE *out);
/* The same table from a running daemon's `observables` reply (a JSON object,
 * jansson's json_t), headed by the socket path. */
struct json_t;
void gfctl_summary_reply(const char *socket_path, const struct json_t *reply, FILE *out);

#endif
