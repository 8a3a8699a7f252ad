/* SPDX-License-Identifier: MIT */
/* common.c - messages, files and options shared by every kskel tool. */
#include <config.h>

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "common.h"

const char *progname = "kskel";
static char *command_line;

void
tool_init(int argc, char *argv[])
{
	const char *p = argc > 0 && argv[0] != NULL ? argv[0] : "kskel";
	const char *slash = strrchr(p, '/');
	size_t n = 1;
	int i;

	progname = slash != NULL ? slash + 1 : p;
	/* libtool's uninstalled wrappers run "lt-kfoo". */
	if (strncmp(progname, "lt-", 3) == 0)
		progname += 3;
	for (i = 0; i < argc; i++)
		n += strlen(argv[i]) + 1;
	command_line = malloc(n);
	if (command_line == NULL)
		return;
	strcpy(command_line, progname);
	for (i = 1; i < argc; i++) {
		char *q;

		strcat(command_line, " ");
		q = command_line + strlen(command_line);
		strcat(command_line, argv[i]);
		/* A history line is one line. */
		for (; *q != '\0'; q++)
			if (*q == '\n' || *q == '\r')
				*q = ' ';
	}
}

const char *
tool_command_line(void)
{
	return command_line != NULL ? command_line : progname;
}

void
print_version(void)
{
	printf("%s (kskel) %s\nlibksk %s\n", progname, PACKAGE_VERSION, ksk_version());
}

/* Writes S to stderr with control characters replaced by '?'. */
static void
put_clean(const char *s)
{
	for (; *s != '\0'; s++)
		fputc((unsigned char)*s < 0x20 || *s == 0x7f ? '?' : *s, stderr);
}

void
tool_vmessage(const char *prefix, const char *fmt, va_list ap)
{
	char buf[2048];

	vsnprintf(buf, sizeof(buf), fmt, ap);
	fprintf(stderr, "%s: ", progname);
	if (prefix != NULL)
		put_clean(prefix);
	put_clean(buf);
	fputc('\n', stderr);
}

void
tool_error(const char *fmt, ...)
{
	va_list ap;

	va_start(ap, fmt);
	tool_vmessage(NULL, fmt, ap);
	va_end(ap);
}

void
tool_syserror(const char *fmt, ...)
{
	char buf[2048];
	int e = errno;
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(buf, sizeof(buf), fmt, ap);
	va_end(ap);
	tool_error("%s: %s", buf, strerror(e));
}

void
tool_warn(const char *fmt, ...)
{
	va_list ap;

	va_start(ap, fmt);
	tool_vmessage("warning: ", fmt, ap);
	va_end(ap);
}

void
tool_frame_error(const char *file, int64_t frame, const char *fmt, ...)
{
	char prefix[PATH_MAX + 64];
	va_list ap;

	if (frame >= 0)
		snprintf(prefix, sizeof(prefix), "%s: frame %lld: ", tool_name(file),
		    (long long)frame);
	else
		snprintf(prefix, sizeof(prefix), "%s: ", tool_name(file));
	va_start(ap, fmt);
	tool_vmessage(prefix, fmt, ap);
	va_end(ap);
}

void
tool_line_error(const char *file, long line, const char *fmt, ...)
{
	char prefix[PATH_MAX + 64];
	va_list ap;

	snprintf(prefix, sizeof(prefix), "%s: line %ld: ", tool_name(file), line);
	va_start(ap, fmt);
	tool_vmessage(prefix, fmt, ap);
	va_end(ap);
}

void
tool_header_error(const char *file, const char *fmt, ...)
{
	char prefix[PATH_MAX + 64];
	va_list ap;

	snprintf(prefix, sizeof(prefix), "%s: header: ", tool_name(file));
	va_start(ap, fmt);
	tool_vmessage(prefix, fmt, ap);
	va_end(ap);
}

void
tool_reader_error(const char *file, const ksk_reader *r)
{
	int err = ksk_reader_error(r);
	const char *why = ksk_reader_errmsg(r);

	if (*why == '\0')
		why = ksk_strerror(err);
	if (ksk_reader_header(r) == NULL) {
		tool_header_error(file, "%s", why);
	} else if (ksk_header_kind(ksk_reader_header(r)) == KSK_KIND_MODEL) {
		/* A model holds tensors, not frames. */
		char prefix[PATH_MAX + 64];

		snprintf(prefix, sizeof(prefix), "%s: tensor %lld: ", tool_name(file),
		    (long long)ksk_reader_frame(r));
		tool_error("%s%s (at byte %llu)", prefix, why,
		    (unsigned long long)ksk_reader_offset(r));
	} else {
		tool_frame_error(file, ksk_reader_frame(r), "%s (at byte %llu)", why,
		    (unsigned long long)ksk_reader_offset(r));
	}
}

void
tool_writer_error(const char *file, const ksk_writer *w)
{
	const char *why = ksk_writer_errmsg(w);

	if (*why == '\0')
		why = ksk_strerror(ksk_writer_error(w));
	if (ksk_writer_error(w) == KSK_E_IO)
		tool_error("%s: %s", tool_name(file), why);
	else
		tool_frame_error(file, ksk_writer_frame(w), "%s", why);
}

const char *
tool_name(const char *path)
{
	return path == NULL || strcmp(path, "-") == 0 ? "<stdin>" : path;
}

FILE *
tool_fopen_in(const char *path)
{
	FILE *fp;

	if (path == NULL || strcmp(path, "-") == 0)
		return stdin;
	fp = fopen(path, "rb");
	if (fp == NULL)
		tool_syserror("%s", path);
	return fp;
}

void
tool_fclose_in(FILE *fp)
{
	if (fp != NULL && fp != stdin)
		fclose(fp);
}

static const char *
kind_name(int kind)
{
	switch (kind) {
	case KSK_KIND_SKELETON: return "skeleton";
	case KSK_KIND_FEATURE: return "feature";
	case KSK_KIND_MODEL: return "model";
	}
	return "unknown";
}

int
tool_in_open(tool_in *in, const char *path, int kind)
{
	memset(in, 0, sizeof(*in));
	in->path = path;
	in->fp = tool_fopen_in(path);
	if (in->fp == NULL)
		return -1;
	in->r = ksk_reader_open(in->fp);
	if (in->r == NULL) {
		tool_error("%s: out of memory", tool_name(path));
		tool_in_close(in);
		return -1;
	}
	if (ksk_reader_error(in->r) != KSK_OK) {
		tool_reader_error(path, in->r);
		tool_in_close(in);
		return -1;
	}
	in->h = ksk_reader_header(in->r);
	if (kind != 0 && ksk_header_kind(in->h) != kind) {
		tool_header_error(path, "is a %s stream, expected a %s stream",
		    kind_name(ksk_header_kind(in->h)), kind_name(kind));
		tool_in_close(in);
		return -1;
	}
	return 0;
}

int
tool_in_next(tool_in *in, ksk_frame *f)
{
	int rc = ksk_reader_next(in->r, f);

	if (rc < 0) {
		tool_reader_error(in->path, in->r);
		return -1;
	}
	return rc;
}

void
tool_in_close(tool_in *in)
{
	ksk_reader_close(in->r);
	tool_fclose_in(in->fp);
	in->r = NULL;
	in->fp = NULL;
	in->h = NULL;
}

/*
 * Temporary output files, removed at exit or on a fatal signal unless
 * committed.  A fixed table keeps the signal handler async-signal-safe:
 * it only calls unlink() on strings that are complete before they are
 * published.
 */
#define MAX_TEMPS 256
/* Temporary names a writer tries (take_name()): concurrent writers of one
 * PATH. */
#define TEMP_NAMES 100

struct tool_out {
	char *path;             /* NULL: stdout */
	char *tmp;
	FILE *fp;
	int slot;
	int anon;               /* an O_TMPFILE: named TMP only at commit */
};

static char *volatile temps[MAX_TEMPS];
static int handlers_set;

static void
remove_temps(void)
{
	int i;

	for (i = 0; i < MAX_TEMPS; i++)
		if (temps[i] != NULL)
			unlink(temps[i]);
}

static void
on_signal(int sig)
{
	remove_temps();
	signal(sig, SIG_DFL);
	raise(sig);
}

static void
set_handlers(void)
{
	static const int sigs[] = { SIGINT, SIGTERM, SIGHUP };
	size_t i;

	if (handlers_set)
		return;
	handlers_set = 1;
	atexit(remove_temps);
	for (i = 0; i < sizeof(sigs) / sizeof(sigs[0]); i++) {
		struct sigaction sa, old;

		sigaction(sigs[i], NULL, &old);
		/* Leave alone signals a tool (kcap) handles itself or that
		 * were ignored when we started (nohup). */
		if (old.sa_handler != SIG_DFL)
			continue;
		memset(&sa, 0, sizeof(sa));
		sa.sa_handler = on_signal;
		sigemptyset(&sa.sa_mask);
		sigaction(sigs[i], &sa, NULL);
	}
}

/*
 * A named temporary file is PATH.tmp000000, or the next number free (up to
 * TEMP_NAMES of them, for concurrent writers of one PATH).  Its writer
 * holds an flock() on it from before it has the name until after it is
 * renamed over PATH or unlinked, so that a name whose file no process
 * holds locked was left by a writer killed with SIGKILL (which no handler
 * sees): with O_TMPFILE only in the moment between linkat() and rename(),
 * without it at any time.  Such a leftover is looked at only when a writer
 * finds its name taken (take_name()): nothing is paid for it on the common
 * path, where krender opens a file per frame, and a leftover at a number
 * no writer reaches again stays until one does.
 */

/* Removes NAME if it is a leftover: returns 1 when it is gone (removed,
 * or already gone: the name is free again), 0 when it is kept (a live
 * writer's, not a regular file, or not ours to open). */
static int
remove_stale(const char *name)
{
	struct stat fs, ls;
	int fd, gone = 0;

	/* O_NONBLOCK: a FIFO of that name must not block the open; O_NOFOLLOW:
	 * a symbolic link is not followed (and is kept). */
	fd = open(name, O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC);
	if (fd < 0)
		return errno == ENOENT;
	/* Unlinked by name only while its lock is held here and the name is
	 * still this file: every writer and remover of a temporary file
	 * unlinks it only under its lock, so the name cannot change in
	 * between, and a file linked under that name since the open() is
	 * not touched. */
	if (fstat(fd, &fs) == 0 && S_ISREG(fs.st_mode) &&
	    flock(fd, LOCK_EX | LOCK_NB) == 0 && lstat(name, &ls) == 0 &&
	    ls.st_dev == fs.st_dev && ls.st_ino == fs.st_ino)
		gone = unlink(name) == 0;
	close(fd);
	return gone;
}

/* Creates the temporary name O->tmp: a link to the open file FD (an
 * O_TMPFILE) or, where FD < 0, a new file.  Returns the file's descriptor,
 * or -1 with errno set; O->tmp is not published here. */
static int
take_name(tool_out *o, int fd)
{
	char proc[64];
	size_t plen = strlen(o->path);
	int k = 0, cleaned = 0, nfd;
	struct stat st;

	if (fd >= 0)
		snprintf(proc, sizeof proc, "/proc/self/fd/%d", fd);
	while (k < TEMP_NAMES) {
		snprintf(o->tmp + plen, 11, ".tmp%06x", (unsigned)k);
		if (fd >= 0) {
			/* The unnamed file is locked already. */
			if (linkat(AT_FDCWD, proc, AT_FDCWD, o->tmp,
			    AT_SYMLINK_FOLLOW) == 0)
				return fd;
		} else if ((nfd = open(o->tmp, O_WRONLY | O_CREAT | O_EXCL |
		    O_NOFOLLOW | O_CLOEXEC, 0666)) >= 0) {
			/* Another writer can have met the new file in the
			 * moment before the lock and removed it as stale
			 * (then the lock shows it unlinked) or be about to
			 * (then it holds the lock): take the next name.  A
			 * file system without flock() keeps it unlocked. */
			if (flock(nfd, LOCK_EX | LOCK_NB) == 0 ?
			    fstat(nfd, &st) == 0 && st.st_nlink > 0 :
			    errno != EWOULDBLOCK)
				return nfd;
			close(nfd);
			errno = EEXIST;
		}
		if (errno != EEXIST)
			return -1;
		/* Taken: by a leftover, removed once and the name tried
		 * again, or by a live writer, and the next number tried. */
		if (!cleaned && remove_stale(o->tmp)) {
			cleaned = 1;
			continue;
		}
		cleaned = 0;
		k++;
	}
	errno = EEXIST;
	return -1;
}

/* PATH opened for writing (see tool_out_open()), the terminal check
 * done; NULL after a message. */
static tool_out *
open_out(const char *path)
{
	tool_out *o;
	struct stat st;
	int fd, i;

	if (path == NULL || strcmp(path, "-") == 0) {
		o = calloc(1, sizeof(*o));
		if (o == NULL) {
			tool_error("out of memory");
			return NULL;
		}
		o->fp = stdout;
		o->slot = -1;
		return o;
	}
	/* A device, FIFO or socket (/dev/null, /dev/full, a named pipe) is
	 * written in place: renaming a temporary file over it would replace
	 * the device with a plain file. */
	if (stat(path, &st) == 0 && !S_ISREG(st.st_mode)) {
		o = calloc(1, sizeof(*o));
		if (o == NULL || (o->path = strdup(path)) == NULL) {
			tool_error("out of memory");
			free(o);
			return NULL;
		}
		o->fp = fopen(path, "wb");
		if (o->fp == NULL) {
			tool_syserror("%s", path);
			free(o->path);
			free(o);
			return NULL;
		}
		o->slot = -1;
		return o;
	}
	o = calloc(1, sizeof(*o));
	if (o == NULL || (o->path = strdup(path)) == NULL ||
	    (o->tmp = malloc(strlen(path) + 16)) == NULL) {
		tool_error("out of memory");
		goto fail;
	}
	/* PATH, then take_name()'s ".tmp" and six hex digits. */
	strcpy(o->tmp, path);
	set_handlers();
	for (i = 0; i < MAX_TEMPS && temps[i] != NULL; i++)
		;
	if (i == MAX_TEMPS) {
		tool_error("%s: too many output files", path);
		goto fail;
	}
	/* An unnamed file in PATH's directory where the file system allows
	 * it (Linux's O_TMPFILE): a SIGKILL, which no handler sees, then
	 * leaves nothing behind.  It gets its temporary name only for the
	 * moment between linkat() and rename() in tool_out_commit(). */
	fd = -1;
#ifdef O_TMPFILE
	{
		char *dir = strdup(path), *slash;

		if (dir != NULL) {
			slash = strrchr(dir, '/');
			if (slash == NULL)
				strcpy(dir, ".");
			else if (slash == dir)
				slash[1] = '\0';
			else
				*slash = '\0';
			fd = open(dir, O_TMPFILE | O_WRONLY | O_CLOEXEC, 0666);
			free(dir);
		}
		if (fd >= 0)
			o->anon = 1;
	}
#endif
	/* Held until the file is renamed or removed: see remove_stale().
	 * Without O_TMPFILE, take_name() locks the file it creates. */
	if (o->anon)
		(void)flock(fd, LOCK_EX | LOCK_NB);
	else if ((fd = take_name(o, -1)) < 0) {
		tool_syserror("%s", path);
		goto fail;
	} else
		temps[i] = o->tmp;
	o->slot = o->anon ? -1 : i;
	o->fp = fdopen(fd, "wb");
	if (o->fp == NULL) {
		tool_syserror("%s", path);
		tool_out_discard(o);	/* unlinks the name before the close */
		close(fd);
		return NULL;
	}
	return o;
fail:
	if (o != NULL) {
		free(o->path);
		free(o->tmp);
		free(o);
	}
	return NULL;
}

int
tool_out_create(tool_out **o, const char *path, int binary, int force)
{
	*o = NULL;
	if ((path == NULL || strcmp(path, "-") == 0) && binary && !force &&
	    isatty(STDOUT_FILENO)) {
		tool_error("refusing to write binary data to a terminal; use -f to force");
		return EXIT_USAGE;
	}
	return (*o = open_out(path)) != NULL ? 0 : EXIT_DATA;
}

tool_out *
tool_out_open(const char *path, int binary, int force)
{
	tool_out *o;

	tool_out_create(&o, path, binary, force);
	return o;
}

FILE *
tool_out_fp(const tool_out *o)
{
	return o->fp;
}

const char *
tool_out_name(const tool_out *o)
{
	return o->path != NULL ? o->path : "<stdout>";
}

static void
out_free(tool_out *o)
{
	if (o->slot >= 0)
		temps[o->slot] = NULL;
	free(o->path);
	free(o->tmp);
	free(o);
}

/* Gives O's unnamed file its temporary name (see take_name()), published
 * for the signal handler until it is renamed over PATH. */
static int
name_anon(tool_out *o)
{
	int i;

	for (i = 0; i < MAX_TEMPS && temps[i] != NULL; i++)
		;
	if (i == MAX_TEMPS) {
		tool_error("%s: too many output files", o->path);
		return -1;
	}
	if (take_name(o, fileno(o->fp)) < 0) {
		tool_syserror("%s", o->path);
		free(o->tmp);
		o->tmp = NULL;	/* nothing to rename or unlink */
		return -1;
	}
	temps[i] = o->tmp;
	o->slot = i;
	o->anon = 0;
	return 0;
}

int
tool_out_commit(tool_out *o)
{
	int rc = 0, renamed = 0;

	if (o->path == NULL) {
		if (fflush(stdout) != 0 || ferror(stdout)) {
			tool_syserror("<stdout>: write error");
			rc = -1;
		}
		out_free(o);
		return rc;
	}
	if (fflush(o->fp) != 0 || ferror(o->fp)) {
		tool_syserror("%s: write error", o->path);
		rc = -1;
	}
	if (o->anon && rc == 0 && name_anon(o) < 0)
		rc = -1;
	/* Renamed (or unlinked) while the file is still open, its flock
	 * held: closed first, it would look stale to another writer of PATH,
	 * which could remove it before the rename. */
	if (o->tmp != NULL && rc == 0) {
		if (rename(o->tmp, o->path) == 0) {
			renamed = 1;
			/* The name may be another writer's from now on. */
			temps[o->slot] = NULL;
			o->slot = -1;
		} else {
			tool_syserror("%s", o->path);
			rc = -1;
		}
	}
	if (o->tmp != NULL && rc != 0 && !o->anon)
		unlink(o->tmp);
	if (fclose(o->fp) != 0 && rc == 0) {
		/* Late write error (on close, as NFS reports it): the file
		 * renamed over PATH is incomplete. */
		tool_syserror("%s: write error", o->path);
		if (renamed)
			unlink(o->path);
		rc = -1;
	}
	o->fp = NULL;
	out_free(o);
	return rc;
}

void
tool_out_discard(tool_out *o)
{
	if (o == NULL)
		return;
	if (o->path != NULL) {
		/* Unlinked before the close drops its lock: see
		 * remove_stale(). */
		if (o->tmp != NULL && !o->anon)
			unlink(o->tmp);
		if (o->fp != NULL)
			fclose(o->fp);
	}
	out_free(o);
}

ksk_writer *
tool_writer_open(tool_out *o, const ksk_header *h, unsigned flags)
{
	ksk_header *copy = ksk_header_dup(h);
	ksk_writer *w;
	int rc;

	if (copy == NULL) {
		tool_error("out of memory");
		return NULL;
	}
	rc = ksk_header_add_history(copy, tool_command_line());
	if (rc != KSK_OK) {
		tool_error("%s: cannot record history: %s", tool_out_name(o),
		    ksk_strerror(rc));
		ksk_header_free(copy);
		return NULL;
	}
	w = ksk_writer_open(o->fp, copy, flags);
	ksk_header_free(copy);
	if (w == NULL) {
		tool_error("out of memory");
		return NULL;
	}
	if (ksk_writer_error(w) != KSK_OK) {
		tool_writer_error(tool_out_name(o), w);
		ksk_writer_abort(w);
		return NULL;
	}
	return w;
}

int
tool_writer_put(ksk_writer *w, tool_out *o, const ksk_frame *f)
{
	if (ksk_writer_put(w, f) != KSK_OK) {
		tool_writer_error(tool_out_name(o), w);
		return -1;
	}
	return 0;
}

int
tool_writer_close(ksk_writer *w, const char *file)
{
	int rc;

	if (ksk_writer_error(w) != KSK_OK || ksk_writer_flush(w) != KSK_OK) {
		tool_writer_error(file, w);
		ksk_writer_abort(w);
		return -1;
	}
	/* ksk_writer_close frees W, its message with it: what can still fail
	 * (the end marker's write) is an I/O error, whose errno is left. */
	errno = 0;
	if ((rc = ksk_writer_close(w)) == KSK_OK)
		return 0;
	if (rc == KSK_E_IO && errno != 0)
		tool_syserror("%s: write error", tool_name(file));
	else if (rc == KSK_E_IO)        /* one wording, errno or not */
		tool_error("%s: write error", tool_name(file));
	else
		tool_error("%s: %s", tool_name(file), ksk_strerror(rc));
	return -1;
}

int
tool_writer_finish(ksk_writer *w, tool_out *o)
{
	if (tool_writer_close(w, tool_out_name(o)) == 0)
		return tool_out_commit(o);
	tool_out_discard(o);
	return -1;
}

void
tool_writer_discard(ksk_writer *w, tool_out *o)
{
	ksk_writer_abort(w);
	tool_out_discard(o);
}

int
tool_copy_meta(ksk_header *to, const ksk_header *from, const char *const *skip)
{
	int i, rc;

	for (i = 0; i < ksk_header_meta_count(from); i++) {
		const char *k = ksk_header_meta_key(from, i);
		const char *v = ksk_header_meta_value(from, i);
		const char *const *s;

		for (s = skip; s != NULL && *s != NULL; s++)
			if (strncmp(k, *s, strlen(*s)) == 0)
				break;
		if (s != NULL && *s != NULL)
			continue;
		if (strcmp(k, "history") == 0 && ksk_header_get_meta(to, k) != NULL) {
			const char *old = ksk_header_get_meta(to, k);
			size_t n = strlen(old) + strlen(v) + 2;
			char *joined = malloc(n);

			if (joined == NULL)
				return KSK_E_NOMEM;
			snprintf(joined, n, "%s\n%s", old, v);
			rc = ksk_header_set_meta(to, k, joined);
			free(joined);
		} else {
			rc = ksk_header_set_meta(to, k, v);
		}
		if (rc != KSK_OK)
			return rc;
	}
	return KSK_OK;
}

int
close_stdout(void)
{
	int rc = 0;

	if (fflush(stdout) != 0 || ferror(stdout)) {
		tool_syserror("<stdout>: write error");
		rc = -1;
	}
	if (fclose(stdout) != 0 && rc == 0) {
		tool_syserror("<stdout>: write error");
		rc = -1;
	}
	return rc;
}

int
parse_double(const char *s, double *out)
{
	char *end;
	double v;

	if (s == NULL || *s == '\0')
		return -1;
	errno = 0;
	v = strtod(s, &end);
	if (*end != '\0' || errno == ERANGE || !isfinite(v))
		return -1;
	*out = v;
	return 0;
}

int
parse_double_span(const char *s, size_t len, double *out)
{
	char buf[PARSE_SPAN_MAX + 1];

	if (len == 0 || len > PARSE_SPAN_MAX)
		return -1;
	memcpy(buf, s, len);
	buf[len] = '\0';
	return parse_double(buf, out);
}

int
parse_long(const char *s, long *out)
{
	char *end;
	long v;

	if (s == NULL || *s == '\0')
		return -1;
	errno = 0;
	v = strtol(s, &end, 10);
	if (*end != '\0' || errno == ERANGE)
		return -1;
	*out = v;
	return 0;
}

double
opt_double(const char *name, const char *arg, double min, double max)
{
	double v;

	if (parse_double(arg, &v) < 0) {
		tool_error("invalid value '%s' for --%s: not a number", arg, name);
		exit(EXIT_USAGE);
	}
	if (v < min || v > max) {
		tool_error("invalid value '%s' for --%s: not in %g..%g", arg, name, min,
		    max);
		exit(EXIT_USAGE);
	}
	return v;
}

long
opt_long(const char *name, const char *arg, long min, long max)
{
	long v;

	if (parse_long(arg, &v) < 0) {
		tool_error("invalid value '%s' for --%s: not an integer", arg, name);
		exit(EXIT_USAGE);
	}
	if (v < min || v > max) {
		tool_error("invalid value '%s' for --%s: not in %ld..%ld", arg, name,
		    min, max);
		exit(EXIT_USAGE);
	}
	return v;
}

void
opt_where(char *arg, char **col, char **value, size_t *n, size_t max)
{
	char *eq = strchr(arg, '=');

	if (*n == max || eq == NULL || eq == arg) {
		tool_error("invalid value '%s' for --where: expected COL=VALUE, "
		    "at most %zu", arg, max);
		exit(EXIT_USAGE);
	}
	*eq = '\0';
	col[*n] = arg;
	value[(*n)++] = eq + 1;
}

double
tool_now(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return ts.tv_sec + ts.tv_nsec * 1e-9;
}

int
tool_stderr_tty(void)
{
	return isatty(STDERR_FILENO);
}

int
tool_operand(int argc, char *argv[], const char **path)
{
	if (argc - optind > 1)
		return -1;
	if (argc - optind == 1)
		*path = argv[optind];
	return 0;
}
