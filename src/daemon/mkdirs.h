/* mkdirs.h - make a directory and its missing parents (the one copy, for
 * the state directory in statedir.c and the socket's directory in control.c;
 * a header so that control.c still builds alone for the fuzzer). */
#ifndef GRANFLOW_DAEMON_MKDIRS_H
#define GRANFLOW_DAEMON_MKDIRS_H

#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

/* Every directory of path (with parents_only, all but its last component),
 * mode 0700 before the umask; 0 or -errno. */
static inline int mkdir_p(const char *path, int parents_only)
{
	char buf[4096];
	if (snprintf(buf, sizeof(buf), "%s", path) >= (int)sizeof(buf))
		return -ENAMETOOLONG;
	if (parents_only) {
		char *slash = strrchr(buf, '/');
		if (!slash || slash == buf)
			return 0;
		*slash = 0;
	}
	for (char *p = buf + 1; *p; p++) {
		if (*p != '/')
			continue;
		*p = 0;
		if (mkdir(buf, 0700) < 0 && errno != EEXIST)
			return -errno;
		*p = '/';
	}
	if (mkdir(buf, 0700) < 0 && errno != EEXIST)
		return -errno;
	return 0;
}

#endif
