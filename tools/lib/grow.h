/* SPDX-License-Identifier: MIT */
/*
 * grow.h - the frames a tool must hold in memory (it writes their count
 * first, or needs every frame twice), in an array grown by doubling
 * within a stated number of bytes: no stream, however well it deflates,
 * makes a tool allocate more than its --max-memory.
 */
#ifndef KSKEL_GROW_H
#define KSKEL_GROW_H

#include <stddef.h>

/*
 * Room for frame N (0-based) of PATH in *BUF, an array of *CAP elements of
 * SIZE bytes each: when N < *CAP nothing happens; otherwise the array is
 * doubled (from 1024 elements), never past MAX_BYTES in all.  Returns 0,
 * or -1 after a message: "PATH: frame N: more than M frames of SIZE
 * bytes; raise --max-memory (MIB MiB)" or "out of memory".  *BUF and
 * *CAP are unchanged on failure, for the caller to free.
 */
int grow_frames(void **buf, size_t *cap, size_t n, size_t size, size_t max_bytes,
    const char *path);

#endif
