/* fuzz_scene.c - libFuzzer harness for the scene loader, --set and format.
 *
 * Feeds the input to gf_scene_load_string and, NUL-terminated, to
 * gf_scene_set.  Whatever loads must validate and survive a format/load
 * round trip unchanged; anything else aborts so the fuzzer reports it.
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "granflow/io.h"

static void round_trip(const gf_scene *s)
{
	char buf[8192], err[512];
	gf_scene t;
	int n = gf_scene_format(s, buf, sizeof buf);

	if (n <= 0 || (size_t)n >= sizeof buf || gf_scene_validate(s, err, sizeof err) != 0)
		abort();
	gf_scene_defaults(&t);
	if (gf_scene_load_string(buf, (size_t)n, "<format>", &t, err, sizeof err) != 0 ||
	    memcmp(s, &t, sizeof t) != 0)
		abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	char err[1024];
	gf_scene s, before;

	gf_scene_defaults(&s);
	before = s;
	if (gf_scene_load_string((const char *)data, size, "<fuzz>", &s, err, sizeof err) == 0)
		round_trip(&s);
	else if (memcmp(&s, &before, sizeof s) != 0 || !memchr(err, '\0', sizeof err))
		abort();

	char *text = malloc(size + 1);
	if (!text)
		return 0;
	memcpy(text, data, size);
	text[size] = '\0';
	gf_scene_defaults(&s);
	if (gf_scene_set(&s, text, err, sizeof err) == 0)
		round_trip(&s);
	else if (memcmp(&s, &before, sizeof s) != 0)
		abort();
	free(text);
	return 0;
}
