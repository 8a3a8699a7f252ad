/* SPDX-License-Identifier: MIT */
/*
 * ktab-file.c - read a TSV table from a named file with the tools' usual
 * messages.  Kept apart from kcorr-table.c, which is libc only so that its
 * fuzzing harness needs nothing else.
 */
#include <config.h>

#include <stdio.h>

#include "common.h"
#include "kcorr-table.h"

int
ktab_read_path(const char *path, ktab *t)
{
	ktab_err e;
	FILE *fp = tool_fopen_in(path);
	int rc;

	if (fp == NULL)
		return -1;
	rc = ktab_read(t, fp, &e);
	tool_fclose_in(fp);
	if (rc < 0) {
		if (e.line > 0)
			tool_line_error(tool_name(path), e.line, "%s", e.msg);
		else
			tool_frame_error(tool_name(path), -1, "%s", e.msg);
		ktab_free(t);
	}
	return rc;
}
