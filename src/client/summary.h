/* summary.h - `granflowctl summary RESULTS.h5`: the table of averages of a
 * results file (docs/files.md), read without a daemon. */
#ifndef GF_CLIENT_SUMMARY_H
#define GF_CLIENT_SUMMARY_H

#include <stdio.h>

/* Format "mean ± error" with the error to two significant digits and the mean
 * rounded to the same decimal place; a common power of ten when the numbers
 * are very large or small.  A non-finite or non-positive error gives the mean
 * to 4 significant digits followed by "± too short"; a status other than
 * NULL, "" or "ok" (results.h5 stderr_status: why the error is not to be
 * trusted) is printed in its place.  Returns buf. */
char *gfctl_format_mean_error(char *buf, size_t len, double mean, double err, const char *status);

/* Print the table of /averages of the results file `path` to `out`.
 * Returns 0, or 1 with one sentence on stderr naming the file and what is
 * wrong (missing, not HDF5, no /averages: e.g. a snapshot). */
int gfctl_summary(const char *path, FILE *out);

#endif
