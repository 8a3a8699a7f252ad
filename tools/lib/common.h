/* SPDX-License-Identifier: MIT */
/*
 * common.h - what every kskel tool shares: its name, messages, input and
 * output files, option parsing.  Tools print through these functions only,
 * so that every message has the form
 *
 *	tool: FILE: frame N: message
 *	tool: FILE: header: message
 *	tool: FILE: line N: message
 *	tool: message
 *
 * in lower case, without a final period, control characters from the input
 * replaced by '?'.
 */
#ifndef KSKEL_COMMON_H
#define KSKEL_COMMON_H

#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>

#include "ksk.h"

#define EXIT_DATA 1	/* bad input, or an I/O or write failure */
#define EXIT_USAGE 2	/* bad command line, or binary to a terminal */

extern const char *progname;

/* Sets progname from ARGV[0] and remembers the command line for the
 * history line that tool_writer_open() appends.  Call first in main(). */
void tool_init(int argc, char *argv[]);
/* "kfoo -x 1 in.ksk", the invocation as recorded in headers' history. */
const char *tool_command_line(void);
/* Prints "TOOL (kskel) VERSION" to stdout. */
void print_version(void);

/* "prog: MESSAGE\n" on stderr. */
void tool_error(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
/* Like tool_error(), with ": strerror(errno)" appended. */
void tool_syserror(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
/* "prog: warning: MESSAGE\n". */
void tool_warn(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
/* "prog: FILE: frame N: MESSAGE" (FRAME >= 0), or "prog: FILE: MESSAGE". */
void tool_frame_error(const char *file, int64_t frame, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
/* "prog: FILE: line N: MESSAGE". */
void tool_line_error(const char *file, long line, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
/* "prog: FILE: header: MESSAGE". */
void tool_header_error(const char *file, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));
void tool_vmessage(const char *prefix, const char *fmt, va_list ap);

/* Reports a reader's sticky error: where (header, or frame N -- tensor N
 * in a model -- and byte offset) and why.  FILE is the name as given ("-" is shown as <stdin>). */
void tool_reader_error(const char *file, const ksk_reader *r);
/* Reports a writer's error, naming the output FILE. */
void tool_writer_error(const char *file, const ksk_writer *w);

/* "<stdin>" for "-" or NULL, otherwise PATH. */
const char *tool_name(const char *path);
/* Opens PATH ("-" or NULL: stdin) for reading in binary; reports and
 * returns NULL on failure. */
FILE *tool_fopen_in(const char *path);
/* Closes FP unless it is stdin. */
void tool_fclose_in(FILE *fp);

/*
 * An input stream: a file and its reader, opened and checked in one go.
 * KIND is the KSK_KIND_* required, or 0 for any.
 */
typedef struct tool_in {
	const char *path;
	FILE *fp;
	ksk_reader *r;
	const ksk_header *h;
} tool_in;
/* Returns 0, or -1 after a message (bad file, bad header, wrong kind). */
int tool_in_open(tool_in *in, const char *path, int kind);
/* ksk_reader_next() with the error reported: 1 frame, 0 end, -1 error. */
int tool_in_next(tool_in *in, ksk_frame *f);
void tool_in_close(tool_in *in);

/*
 * Output files.  A named output is written to a temporary file in the same
 * directory and renamed over PATH only by tool_out_commit(), so a failed
 * or interrupted run never leaves a partial file behind: temporary files
 * are removed at exit and on SIGINT, SIGTERM and SIGHUP.  "-" or NULL is
 * standard output.  A PATH that exists and is not a regular file (a
 * device such as /dev/null, a FIFO) is written in place, since renaming
 * over it would replace it with a plain file.  The temporary file is
 * unnamed where the file system allows it (O_TMPFILE) and named only while
 * it is committed; its name is PATH.tmp000000 or the next number free, and
 * its writer holds it locked (flock) until it is renamed or removed.  One
 * that no process holds, left by a writer killed with SIGKILL, is removed
 * by the next writer of PATH that needs its name.
 */
typedef struct tool_out tool_out;
/* BINARY nonzero: refuse a terminal unless FORCE.  NULL after a message. */
tool_out *tool_out_open(const char *path, int binary, int force);
/* tool_out_open() into *O for a tool that exits on failure: returns 0, or
 * the exit status the failure calls for, after its message: EXIT_USAGE
 * when binary data was refused to a terminal, EXIT_DATA otherwise. */
int tool_out_create(tool_out **o, const char *path, int binary, int force);
FILE *tool_out_fp(const tool_out *o);
const char *tool_out_name(const tool_out *o);
/* Flushes, checks for write errors, renames into place and closes.
 * Returns 0, or -1 after a message (PATH then has no partial file).  Frees
 * O in both cases. */
int tool_out_commit(tool_out *o);
/* Removes the temporary file and frees O. */
void tool_out_discard(tool_out *o);

/* Opens a writer on O with a copy of H plus this tool's history line.
 * NULL after a message. */
ksk_writer *tool_writer_open(tool_out *o, const ksk_header *h, unsigned flags);
/* ksk_writer_put() with the error reported; returns 0 or -1. */
int tool_writer_put(ksk_writer *w, tool_out *o, const ksk_frame *f);
/* Closes W (end marker) and commits O; returns 0, or -1 after a message
 * (the output is then discarded). */
int tool_writer_finish(ksk_writer *w, tool_out *o);
/* Closes W (end marker) and frees it; returns 0, or -1 after a message
 * naming FILE (with strerror's text for an I/O failure). */
int tool_writer_close(ksk_writer *w, const char *file);
/* Aborts W (which may be NULL: no writer opened yet) and discards O. */
void tool_writer_discard(ksk_writer *w, tool_out *o);

/* Copies FROM's metadata into TO, for a tool that makes a new header
 * (another kind of stream from its input): every key except those starting
 * with one of the NULL-terminated SKIP prefixes (SKIP may be NULL), the
 * history appended to TO's own.  Returns KSK_OK or a KSK_E_* code. */
int tool_copy_meta(ksk_header *to, const ksk_header *from, const char *const *skip);

/* After getopt_long(): the one optional operand of a filter (its input
 * file) into *PATH, which keeps its value when there is none.  Returns 0,
 * or -1 when there is more than one (a usage error). */
int tool_operand(int argc, char *argv[], const char **path);

/* Flushes and closes stdout, reporting "write error" (for text tools). */
int close_stdout(void);

/*
 * Option values.  Each exits EXIT_USAGE with "prog: invalid value 'ARG'
 * for --NAME: reason" when ARG is not a number in [MIN, MAX].
 */
double opt_double(const char *name, const char *arg, double min, double max);
long opt_long(const char *name, const char *arg, long min, long max);
/* --where COL=VALUE (kcorr, kreport): splits ARG in place into COL[*N] and
 * VALUE[*N] and counts it; exits EXIT_USAGE when ARG has no '=', starts
 * with one, or MAX pairs are already there. */
void opt_where(char *arg, char **col, char **value, size_t *n, size_t max);
/* Strict parsers for data: the whole string must be a finite number. */
int parse_double(const char *s, double *out);
int parse_long(const char *s, long *out);
/* parse_double() of the LEN bytes at S (a token in a larger buffer), which
 * must be 1 to PARSE_SPAN_MAX bytes long. */
#define PARSE_SPAN_MAX 79
int parse_double_span(const char *s, size_t len, double *out);

/* Wall-clock seconds from CLOCK_MONOTONIC. */
double tool_now(void);
/* Nonzero when stderr is a terminal (progress lines are shown only then). */
int tool_stderr_tty(void);

#endif
