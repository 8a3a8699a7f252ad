/* SPDX-License-Identifier: MIT */
#include <config.h>

#include <stdint.h>
#include <stdlib.h>

#include "common.h"
#include "grow.h"

int
grow_frames(void **buf, size_t *cap, size_t n, size_t size, size_t max_bytes,
    const char *path)
{
	size_t max = size > 0 ? max_bytes / size : 0, ncap;
	void *nb;

	if (n < *cap)
		return 0;
	if (n >= max) {
		tool_frame_error(path, (int64_t)n, "more than %zu frames of %zu bytes; "
		    "raise --max-memory (%zu MiB)", max, size, max_bytes >> 20);
		return -1;
	}
	ncap = *cap ? *cap * 2 : 1024;
	if (ncap > max || ncap <= n)
		ncap = max;
	if ((nb = realloc(*buf, ncap * size)) == NULL) {
		tool_error("out of memory");
		return -1;
	}
	*buf = nb;
	*cap = ncap;
	return 0;
}
