/* SPDX-License-Identifier: MIT */
/*
 * spool.h - spooled copies of a stream, for the tools that need every
 * frame before they can write the first (kalign, kfloor) or that hold
 * their output back until its header is known (ksync).
 *
 * A spool is an array of fixed-size records in an unlinked temporary file
 * in $TMPDIR (else /tmp): disk instead of memory, so that a tool's memory
 * stays the same whatever the length of its input, and nothing is left
 * behind however the tool ends.  Records are read and written by index;
 * sequential access costs no seek.  The file is private to the process
 * that made it, so records are its own structs, byte for byte.
 *
 * An fbuf is a spool of skeleton frames, packed to the joints and views
 * in use (16 bytes per joint and view, 32 per view, 40 per frame),
 * read back one frame at a time into a struct fbuf_frame.
 */
#ifndef KSKEL_SPOOL_H
#define KSKEL_SPOOL_H

#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "ksk.h"

struct spool {
	FILE *fp;
	size_t size;		/* bytes per record */
	size_t n;		/* records written */
	size_t at;		/* record the file position is at */
	int writing;		/* the last access was a write */
};

/* The directory of temporary files: $TMPDIR, else /tmp. */
static inline const char *
spool_dir(void)
{
	const char *d = getenv("TMPDIR");

	return d != NULL && *d != '\0' ? d : "/tmp";
}

/* Opens an empty spool of records of SIZE bytes.  Returns 0, or -1 with
 * errno set. */
static inline int
spool_open(struct spool *s, size_t size)
{
	char path[4096];
	int fd, e;

	memset(s, 0, sizeof *s);
	/* mkstemp's template: the name followed by six 'X' it replaces. */
	if ((size_t)snprintf(path, sizeof path, "%s/kskel-spool-%6s", spool_dir(), "") >= sizeof path) {
		errno = ENAMETOOLONG;
		return -1;
	}
	memset(path + strlen(path) - 6, 'X', 6);
	if ((fd = mkstemp(path)) < 0)
		return -1;
	unlink(path);
	if ((s->fp = fdopen(fd, "w+b")) == NULL) {
		e = errno;
		close(fd);
		errno = e;
		return -1;
	}
	s->size = size;
	return 0;
}

static inline void
spool_close(struct spool *s)
{
	if (s->fp != NULL)
		fclose(s->fp);
	memset(s, 0, sizeof *s);
}

/* Set when writes a spool had buffered failed as it turned to reading, so
 * that the message says "write" (a full TMPDIR), not "read". */
static inline int *
spool_write_failed(void)
{
	static int failed;

	return &failed;
}

static inline int
spool_seek(struct spool *s, size_t i, int writing)
{
	if (s->writing && !writing && fflush(s->fp) != 0) {
		*spool_write_failed() = 1;
		return -1;
	}
	/* C wants a seek between a write and a read on one stream. */
	if (i != s->at || writing != s->writing) {
		if (i > (size_t)INT64_MAX / s->size ||
		    fseeko(s->fp, (off_t)(i * s->size), SEEK_SET) != 0)
			return -1;
		s->at = i;
	}
	s->writing = writing;
	return 0;
}

/* Writes record I (I == n appends).  Returns 0, or -1 with errno set. */
static inline int
spool_put(struct spool *s, size_t i, const void *rec)
{
	if (i > s->n) {
		errno = EINVAL;
		return -1;
	}
	if (spool_seek(s, i, 1) < 0)
		return -1;
	if (fwrite(rec, s->size, 1, s->fp) != 1) {
		s->at = SIZE_MAX;
		return -1;
	}
	s->at++;
	if (i == s->n)
		s->n++;
	return 0;
}

/* Reads record I < n.  Returns 0, or -1 with errno set. */
static inline int
spool_get(struct spool *s, size_t i, void *rec)
{
	if (i >= s->n) {
		errno = EINVAL;
		return -1;
	}
	if (spool_seek(s, i, 0) < 0)
		return -1;
	if (fread(rec, s->size, 1, s->fp) != 1) {
		if (!ferror(s->fp))
			errno = EIO;
		s->at = SIZE_MAX;
		return -1;
	}
	s->at++;
	return 0;
}

/* Reads the M records I .. I+M-1 (all < n) into RECS.  Returns 0, or -1
 * with errno set. */
static inline int
spool_getn(struct spool *s, size_t i, size_t m, void *recs)
{
	if (i > s->n || m > s->n - i) {
		errno = EINVAL;
		return -1;
	}
	if (m == 0)
		return 0;
	if (spool_seek(s, i, 0) < 0)
		return -1;
	if (fread(recs, s->size, m, s->fp) != m) {
		if (!ferror(s->fp))
			errno = EIO;
		s->at = SIZE_MAX;
		return -1;
	}
	s->at += m;
	return 0;
}

struct fbuf_view {
	int32_t state;
	uint32_t user;
	float avg_conf;
	float floor[4];
	float floor_conf;
};

struct fbuf_meta {
	int64_t index;
	int64_t device_us;
	int64_t host_us;
	uint32_t segment;
	int8_t contact[2];
	float phase;
};

/* One frame read back from an fbuf. */
struct fbuf_frame {
	struct fbuf_meta meta;
	struct fbuf_view view[KSK_MAX_VIEWS];
	float pos[KSK_MAX_VIEWS][KSK_MAX_JOINTS * 3];
	float conf[KSK_MAX_VIEWS][KSK_MAX_JOINTS];
};

struct fbuf {
	size_t n, max;
	int nj, nv;
	struct spool sp;
	unsigned char *rec;	/* one packed record */
};

static inline size_t
fbuf_recsize(int nviews, int njoints)
{
	return sizeof(struct fbuf_meta) + (size_t)nviews * (sizeof(struct fbuf_view) +
	    (size_t)njoints * 4 * sizeof(float));
}

/* An empty buffer that refuses more than MAX frames.  Returns 0, or -1
 * with errno set (no temporary file, out of memory). */
static inline int
fbuf_open(struct fbuf *b, int nviews, int njoints, size_t max)
{
	memset(b, 0, sizeof *b);
	if (nviews < 1 || nviews > KSK_MAX_VIEWS || njoints < 0 || njoints > KSK_MAX_JOINTS) {
		errno = EINVAL;
		return -1;
	}
	b->nv = nviews;
	b->nj = njoints;
	b->max = max;
	if ((b->rec = malloc(fbuf_recsize(nviews, njoints))) == NULL)
		return -1;
	if (spool_open(&b->sp, fbuf_recsize(nviews, njoints)) < 0) {
		int e = errno;

		free(b->rec);
		b->rec = NULL;
		errno = e;
		return -1;
	}
	return 0;
}

static inline void
fbuf_free(struct fbuf *b)
{
	spool_close(&b->sp);
	free(b->rec);
	memset(b, 0, sizeof *b);
}

/* Appends F.  Returns 0, -1 when the buffer holds its maximum already,
 * -2 on a write error (errno set). */
static inline int
fbuf_add(struct fbuf *b, const ksk_frame *f)
{
	unsigned char *p = b->rec;
	struct fbuf_meta m;
	int v, j;

	if (b->n >= b->max)
		return -1;
	memset(&m, 0, sizeof m);
	m.index = f->index;
	m.device_us = f->device_us;
	m.host_us = f->host_us;
	m.segment = f->segment;
	m.contact[0] = f->contact[0];
	m.contact[1] = f->contact[1];
	m.phase = f->phase;
	memcpy(p, &m, sizeof m);
	p += sizeof m;
	for (v = 0; v < b->nv; v++) {
		const ksk_view *fv = &f->view[v];
		struct fbuf_view bv;

		memset(&bv, 0, sizeof bv);
		bv.state = fv->state;
		bv.user = fv->user;
		bv.avg_conf = fv->avg_conf;
		memcpy(bv.floor, fv->floor, sizeof bv.floor);
		bv.floor_conf = fv->floor_conf;
		memcpy(p, &bv, sizeof bv);
		p += sizeof bv;
		for (j = 0; j < b->nj; j++) {
			memcpy(p, fv->joint[j], 3 * sizeof(float));
			p += 3 * sizeof(float);
		}
		memcpy(p, fv->conf, (size_t)b->nj * sizeof(float));
		p += (size_t)b->nj * sizeof(float);
	}
	if (spool_put(&b->sp, b->n, b->rec) < 0)
		return -2;
	b->n++;
	return 0;
}

/* Reads frame I into FR.  Returns 0, or -1 on a read error (errno set). */
static inline int
fbuf_read(struct fbuf *b, size_t i, struct fbuf_frame *fr)
{
	const unsigned char *p = b->rec;
	int v;

	if (spool_get(&b->sp, i, b->rec) < 0)
		return -1;
	memcpy(&fr->meta, p, sizeof fr->meta);
	p += sizeof fr->meta;
	for (v = 0; v < b->nv; v++) {
		memcpy(&fr->view[v], p, sizeof fr->view[v]);
		p += sizeof fr->view[v];
		memcpy(fr->pos[v], p, (size_t)b->nj * 3 * sizeof(float));
		p += (size_t)b->nj * 3 * sizeof(float);
		memcpy(fr->conf[v], p, (size_t)b->nj * sizeof(float));
		p += (size_t)b->nj * sizeof(float);
	}
	return 0;
}

/* Copies FR (read from B) into F (F->nviews is left as it is). */
static inline void
fbuf_get(const struct fbuf *b, const struct fbuf_frame *fr, ksk_frame *f)
{
	const struct fbuf_meta *m = &fr->meta;
	int v, j;

	f->index = m->index;
	f->device_us = m->device_us;
	f->host_us = m->host_us;
	f->segment = m->segment;
	f->contact[0] = m->contact[0];
	f->contact[1] = m->contact[1];
	f->phase = m->phase;
	for (v = 0; v < b->nv; v++) {
		ksk_view *fv = &f->view[v];
		const struct fbuf_view *bv = &fr->view[v];

		fv->state = bv->state;
		fv->user = bv->user;
		fv->avg_conf = bv->avg_conf;
		memcpy(fv->floor, bv->floor, sizeof fv->floor);
		fv->floor_conf = bv->floor_conf;
		for (j = 0; j < b->nj; j++) {
			memcpy(fv->joint[j], fr->pos[v] + 3 * j, 3 * sizeof(float));
			fv->conf[j] = fr->conf[v][j];
		}
	}
}

#endif
