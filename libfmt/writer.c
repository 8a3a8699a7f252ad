/* SPDX-License-Identifier: MIT */
/*
 * writer.c - writing a KSK stream: prologue, header chunk, frame or tensor
 * chunks, end marker.  Frames are collected into chunks of about 64 KiB so
 * the CRC and chunk overhead stay small, but a chunk is also cut when it
 * has waited 50 ms, so that a live capture reaches the next tool in a
 * pipe promptly.
 */
#include <config.h>

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <zlib.h>

#include "ksk-internal.h"

#define CHUNK_TARGET (64u * 1024)
#define CHUNK_WAIT_US 50000

struct ksk_writer {
	FILE *fp;
	ksk_header *h;
	unsigned flags;
	int timed;              /* cut chunks by time too (not a regular file) */
	int err;
	char msg[256];
	size_t frame_size;
	ksk__buf frames;        /* encoded frames waiting for a chunk */
	uint32_t pending;       /* how many */
	int64_t first_us;       /* when the first of them was put */
	ksk__buf chunk;         /* scratch for one whole chunk */
	int64_t count;          /* frames or tensors written */
};

static int64_t
now_us(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

static int
wfail(ksk_writer *w, int code, const char *fmt, ...)
{
	va_list ap;

	if (w->err != KSK_OK)
		return w->err;
	va_start(ap, fmt);
	vsnprintf(w->msg, sizeof(w->msg), fmt, ap);
	va_end(ap);
	w->err = code;
	return code;
}

/* Writes one chunk: tag, length, payload, CRC over all three. */
static int
put_chunk(ksk_writer *w, const char *tag, const unsigned char *payload,
    size_t len)
{
	unsigned char head[KSK_CHUNK_HEAD], tail[KSK_CHUNK_TAIL];
	uLong crc;

	if (len > KSK_MAX_CHUNK)
		return wfail(w, KSK_E_LIMIT, "chunk '%s' would be %zu bytes (at most %u)",
		    tag, len, KSK_MAX_CHUNK);
	memcpy(head, tag, 4);
	ksk__put_u32(head + 4, (uint32_t)len);
	crc = crc32(0L, head, KSK_CHUNK_HEAD);
	if (len > 0)
		crc = crc32(crc, payload, (uInt)len);
	ksk__put_u32(tail, (uint32_t)crc);
	if (fwrite(head, 1, sizeof(head), w->fp) != sizeof(head) ||
	    (len > 0 && fwrite(payload, 1, len, w->fp) != len) ||
	    fwrite(tail, 1, sizeof(tail), w->fp) != sizeof(tail))
		return wfail(w, KSK_E_IO, "write error: %s", strerror(errno));
	return KSK_OK;
}

static int
flush_frames(ksk_writer *w)
{
	int rc;

	if (w->pending == 0)
		return KSK_OK;
	w->chunk.len = 0;
	if (w->flags & KSK_WRITE_DEFLATE) {
		uLongf zlen = compressBound(w->frames.len);

		if (ksk__buf_reserve(&w->chunk, 8 + zlen) != KSK_OK)
			return wfail(w, KSK_E_NOMEM, "out of memory");
		ksk__put_u32(w->chunk.data, w->pending);
		ksk__put_u32(w->chunk.data + 4, (uint32_t)w->frames.len);
		if (compress2(w->chunk.data + 8, &zlen, w->frames.data,
		    w->frames.len, 6) != Z_OK)
			return wfail(w, KSK_E_NOMEM, "deflate failed");
		rc = put_chunk(w, KSK_TAG_ZFRAMES, w->chunk.data, 8 + zlen);
	} else {
		if (ksk__buf_reserve(&w->chunk, 4 + w->frames.len) != KSK_OK)
			return wfail(w, KSK_E_NOMEM, "out of memory");
		ksk__put_u32(w->chunk.data, w->pending);
		memcpy(w->chunk.data + 4, w->frames.data, w->frames.len);
		rc = put_chunk(w, KSK_TAG_FRAMES, w->chunk.data, 4 + w->frames.len);
	}
	w->frames.len = 0;
	w->pending = 0;
	if (rc == KSK_OK && fflush(w->fp) != 0)
		rc = wfail(w, KSK_E_IO, "write error: %s", strerror(errno));
	return rc;
}

ksk_writer *
ksk_writer_open(FILE *fp, const ksk_header *h, unsigned flags)
{
	ksk_writer *w = calloc(1, sizeof(*w));
	unsigned char pro[KSK_PROLOGUE_LEN];
	ksk__buf hb = { NULL, 0, 0 };
	int rc;

	if (w == NULL)
		return NULL;
	w->fp = fp;
	w->flags = flags;
	{
		struct stat st;
		int fd = fileno(fp);

		w->timed = fd >= 0 && fstat(fd, &st) == 0 && !S_ISREG(st.st_mode);
	}
	w->h = ksk_header_dup(h);
	if (w->h == NULL) {
		free(w);
		return NULL;
	}
	w->frame_size = ksk__frame_size(w->h);
	if (flags & ~(unsigned)(KSK_WRITE_DEFLATE | KSK_WRITE_LIVE)) {
		wfail(w, KSK_E_USAGE, "unknown writer flags 0x%x", flags);
		return w;
	}
	if (w->frame_size > KSK_MAX_CHUNK - 4) {
		wfail(w, KSK_E_LIMIT, "a frame would be %zu bytes", w->frame_size);
		return w;
	}
	memcpy(pro, ksk__magic, KSK_MAGIC_LEN);
	ksk__put_u16(pro + 8, KSK_FORMAT_MAJOR);
	ksk__put_u16(pro + 10, KSK_FORMAT_MINOR);
	ksk__put_u32(pro + 12, 0);
	ksk__put_u32(pro + 16, (uint32_t)crc32(0L, pro, 16));
	rc = ksk__header_encode(w->h, &hb);
	if (rc != KSK_OK) {
		ksk__buf_free(&hb);
		wfail(w, rc, rc == KSK_E_LIMIT ? "header over %u bytes" :
		    "out of memory", KSK_MAX_HEADER);
		return w;
	}
	if (fwrite(pro, 1, sizeof(pro), fp) != sizeof(pro))
		wfail(w, KSK_E_IO, "write error: %s", strerror(errno));
	else
		put_chunk(w, KSK_TAG_HEADER, hb.data, hb.len);
	ksk__buf_free(&hb);
	/* The header goes out at once, so a reader can start. */
	if (w->err == KSK_OK && fflush(fp) != 0)
		wfail(w, KSK_E_IO, "write error: %s", strerror(errno));
	return w;
}

const ksk_header *
ksk_writer_header(const ksk_writer *w)
{
	return w->h;
}

int
ksk_writer_put(ksk_writer *w, const ksk_frame *f)
{
	int64_t t;
	int rc;

	if (w->err != KSK_OK)
		return w->err;
	if (ksk_header_kind(w->h) == KSK_KIND_MODEL)
		return wfail(w, KSK_E_USAGE, "frames put into a model stream");
	if (ksk__buf_reserve(&w->frames, w->frame_size) != KSK_OK)
		return wfail(w, KSK_E_NOMEM, "out of memory");
	rc = ksk__frame_encode(w->h, f, w->frames.data + w->frames.len, w->msg,
	    sizeof(w->msg));
	if (rc != KSK_OK) {
		w->err = rc;
		return rc;
	}
	w->frames.len += w->frame_size;
	if (w->pending++ == 0)
		w->first_us = now_us();
	w->count++;
	t = w->timed && !(w->flags & KSK_WRITE_LIVE) ? now_us() : w->first_us;
	if ((w->flags & KSK_WRITE_LIVE) || w->frames.len >= CHUNK_TARGET ||
	    w->frames.len + w->frame_size > KSK_MAX_CHUNK - 8 ||
	    t - w->first_us >= CHUNK_WAIT_US)
		return flush_frames(w);
	return KSK_OK;
}

int
ksk_writer_put_tensor(ksk_writer *w, const ksk_tensor *t)
{
	size_t n, len, i;
	unsigned char *p;
	int k, rc;

	if (w->err != KSK_OK)
		return w->err;
	if (ksk_header_kind(w->h) != KSK_KIND_MODEL)
		return wfail(w, KSK_E_USAGE, "tensor put into a non-model stream");
	n = strlen(t->name);
	if (n == 0 || n > KSK_MAX_NAME || t->ndim < 1 || t->ndim > KSK_MAX_DIMS)
		return wfail(w, KSK_E_USAGE, "tensor '%.63s' has a bad name or rank",
		    t->name);
	/* The names a reader takes: printable ASCII without a space. */
	for (i = 0; i < n; i++)
		if ((unsigned char)t->name[i] <= ' ' || (unsigned char)t->name[i] >= 0x7f)
			return wfail(w, KSK_E_USAGE, "tensor name contains byte 0x%02x",
			    (unsigned char)t->name[i]);
	n = 1;
	for (k = 0; k < t->ndim; k++) {
		if (t->dim[k] != 0 && n > (KSK_MAX_CHUNK / 4) / t->dim[k])
			return wfail(w, KSK_E_LIMIT, "tensor '%s' is too large",
			    t->name);
		n *= t->dim[k];
	}
	len = 1 + strlen(t->name) + 1 + 4 * (size_t)t->ndim + 4 * n;
	if (len > KSK_MAX_CHUNK)
		return wfail(w, KSK_E_LIMIT, "tensor '%s' is too large", t->name);
	w->chunk.len = 0;
	if (ksk__buf_reserve(&w->chunk, len) != KSK_OK)
		return wfail(w, KSK_E_NOMEM, "out of memory");
	p = w->chunk.data;
	*p++ = (unsigned char)strlen(t->name);
	memcpy(p, t->name, strlen(t->name));
	p += strlen(t->name);
	*p++ = (unsigned char)t->ndim;
	for (k = 0; k < t->ndim; k++, p += 4)
		ksk__put_u32(p, t->dim[k]);
	for (i = 0; i < n; i++, p += 4) {
		if (!isfinite(t->data[i]))
			return wfail(w, KSK_E_USAGE, "tensor '%s' element %zu is not finite",
			    t->name, i);
		ksk__put_f32(p, t->data[i]);
	}
	rc = put_chunk(w, KSK_TAG_TENSOR, w->chunk.data, len);
	if (rc == KSK_OK)
		w->count++;
	return rc;
}

int
ksk_writer_flush(ksk_writer *w)
{
	int rc;

	if (w->err != KSK_OK)
		return w->err;
	rc = flush_frames(w);
	if (rc == KSK_OK && fflush(w->fp) != 0)
		rc = wfail(w, KSK_E_IO, "write error: %s", strerror(errno));
	return rc;
}

int
ksk_writer_close(ksk_writer *w)
{
	unsigned char end[8];
	int rc;

	if (w == NULL)
		return KSK_E_USAGE;
	if (w->err == KSK_OK && flush_frames(w) == KSK_OK) {
		ksk__put_u64(end, (uint64_t)w->count);
		if (put_chunk(w, KSK_TAG_END, end, sizeof(end)) == KSK_OK &&
		    fflush(w->fp) != 0)
			wfail(w, KSK_E_IO, "write error: %s", strerror(errno));
	}
	rc = w->err;
	ksk_writer_abort(w);
	return rc;
}

void
ksk_writer_abort(ksk_writer *w)
{
	if (w == NULL)
		return;
	ksk__buf_free(&w->frames);
	ksk__buf_free(&w->chunk);
	ksk_header_free(w->h);
	free(w);
}

int
ksk_writer_error(const ksk_writer *w)
{
	return w->err;
}

const char *
ksk_writer_errmsg(const ksk_writer *w)
{
	return w->err == KSK_OK ? "" : w->msg;
}

int64_t
ksk_writer_frame(const ksk_writer *w)
{
	return w->count;
}
