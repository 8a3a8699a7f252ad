/* SPDX-License-Identifier: MIT */
/*
 * kalign-out.h - guard for output paths that are not regular files.
 *
 * tool_out_open() writes a named output to a temporary file beside it and
 * renames that over the name, which for a device or a FIFO replaces the
 * node itself: run as root, "-o /dev/null" leaves a regular file called
 * /dev/null.  Until tool_out_open() knows this, kalign and kfloor open
 * such a path as standard output themselves, so that it is written in
 * place (and a terminal is still refused without -f).
 */
#ifndef KSKEL_KALIGN_OUT_H
#define KSKEL_KALIGN_OUT_H

#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

#include "common.h"

/* Nonzero when PATH names something that exists and is not a regular
 * file (nor a directory, which tool_out_open() refuses by itself). */
static inline int
out_is_special(const char *path)
{
	struct stat st;

	return path != NULL && strcmp(path, "-") != 0 && stat(path, &st) == 0 &&
	    !S_ISREG(st.st_mode) && !S_ISDIR(st.st_mode);
}

/* Returns the path to give tool_out_open(): PATH itself, or "-" after
 * standard output was reopened on PATH; NULL after a message. */
static inline const char *
out_path_in_place(const char *path)
{
	if (!out_is_special(path))
		return path;
	if (freopen(path, "wb", stdout) == NULL) {
		tool_syserror("%s", path);
		return NULL;
	}
	return "-";
}

#endif
