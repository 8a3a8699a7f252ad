/* SPDX-License-Identifier: MIT */
/*
 * spool-error.h - the one wording of a failed spool (spool.h), for the
 * tools that spool their input (ksync, kalign, kfloor, klabel through
 * take.c):
 *
 *	prog: cannot create a temporary file in DIR: strerror(errno)
 *	prog: cannot read a temporary file in DIR: strerror(errno)
 *	prog: cannot write a temporary file in DIR: strerror(errno)
 *
 * Header-only like spool.h, and for the same file's sake: a read that
 * fails because the writes it flushed failed (a full TMPDIR) is told by
 * spool_write_failed(), whose flag is private to each translation unit
 * that includes spool.h, so the message must be made in the same one.
 */
#ifndef KSKEL_SPOOL_ERROR_H
#define KSKEL_SPOOL_ERROR_H

#include "common.h"
#include "spool.h"

enum { SPOOL_CREATE, SPOOL_READ, SPOOL_WRITE };

/* Reports the failure of OP (SPOOL_*) on a spool, with errno's text; a
 * read whose buffered writes failed is reported as a write.  Returns -1,
 * for "return spool_error(...)". */
static inline int
spool_error(int op)
{
	static const char *const verb[] = { "create", "read", "write" };

	if (op == SPOOL_READ && *spool_write_failed())
		op = SPOOL_WRITE;
	tool_syserror("cannot %s a temporary file in %s", verb[op], spool_dir());
	return -1;
}

#endif
