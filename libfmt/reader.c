/* SPDX-License-Identifier: MIT */
/*
 * reader.c - reading a KSK stream strictly sequentially, so that it works
 * on pipes.  Every length is checked against its limit before anything is
 * allocated, and chunk payloads are read in steps that grow only as data
 * actually arrives, so a lying length in a short file costs nothing.
 */
#include <config.h>

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

#include "ksk-internal.h"

/* First read step for a payload; doubled after each step. */
#define READ_STEP (64u * 1024)

struct ksk_reader {
	FILE *fp;
	ksk_header *h;
	int err;
	int ended;
	char msg[320];
	uint64_t offset;        /* bytes consumed so far */
	uint64_t chunk_offset;  /* where the current chunk began */
	int64_t count;          /* frames or tensors returned */
	size_t frame_size;
	ksk__buf payload;       /* the current chunk's payload */
	ksk__buf raw;           /* inflated frames of a kzfr chunk */
	const unsigned char *next;      /* next frame in payload or raw */
	uint32_t left;          /* frames left in the current chunk */
	float *values;          /* feature values handed out */
	float *tensor;          /* tensor data handed out */
	size_t tensor_cap;
};

static int
rfail(ksk_reader *r, int code, const char *fmt, ...)
{
	va_list ap;

	if (r->err != KSK_OK)
		return r->err;
	va_start(ap, fmt);
	vsnprintf(r->msg, sizeof(r->msg), fmt, ap);
	va_end(ap);
	r->err = code;
	return code;
}

/* Reads exactly N bytes, or fails as truncated (naming WHAT) or i/o. */
static int
read_exact(ksk_reader *r, void *p, size_t n, size_t *got, const char *what)
{
	size_t k = fread(p, 1, n, r->fp);

	r->offset += k;
	if (got != NULL)
		*got = k;
	if (k == n)
		return KSK_OK;
	if (ferror(r->fp))
		return rfail(r, KSK_E_IO, "read error: %s", strerror(errno));
	return rfail(r, KSK_E_TRUNCATED, "stream ends inside %s (got %zu of %zu bytes)",
	    what, k, n);
}

static int
is_ancillary(const unsigned char *tag)
{
	return tag[0] >= 'A' && tag[0] <= 'Z';
}

static void
tag_text(const unsigned char *tag, char out[5])
{
	int i;

	for (i = 0; i < 4; i++)
		out[i] = tag[i] >= 0x20 && tag[i] < 0x7f && tag[i] != '\'' ? (char)tag[i] : '?';
	out[4] = '\0';
}

#ifdef KSK_FUZZ_NO_CRC
#define KSK_CHECK_CRC_OFF 1
#else
#define KSK_CHECK_CRC_OFF 0
#endif

/*
 * Reads one chunk into r->payload.  TAG receives its tag.  MAX bounds the
 * payload length.  Returns KSK_OK, or an error; a clean end of file
 * before the chunk starts is KSK_E_TRUNCATED ("no end marker").
 */
static int
read_chunk(ksk_reader *r, unsigned char tag[4], uint32_t max)
{
	unsigned char head[KSK_CHUNK_HEAD], tail[KSK_CHUNK_TAIL];
	uint32_t len, crc;
	size_t got, step = READ_STEP;
	uLong want;
	char t[5];
	int rc;

	r->chunk_offset = r->offset;
	r->payload.len = 0;
	got = fread(head, 1, sizeof(head), r->fp);
	r->offset += got;
	if (got == 0 && !ferror(r->fp))
		return rfail(r, KSK_E_TRUNCATED, "stream ends without an end marker");
	if (got < sizeof(head)) {
		if (ferror(r->fp))
			return rfail(r, KSK_E_IO, "read error: %s", strerror(errno));
		return rfail(r, KSK_E_TRUNCATED,
		    "stream ends inside a chunk header (got %zu of 8 bytes)", got);
	}
	memcpy(tag, head, 4);
	tag_text(tag, t);
	len = ksk__get_u32(head + 4);
	if (len > max)
		return rfail(r, KSK_E_LIMIT, "chunk '%s' is %u bytes long (at most %u)",
		    t, len, max);
	r->payload.len = 0;
	while (r->payload.len < len) {
		size_t n = len - r->payload.len;

		if (n > step)
			n = step;
		if (ksk__buf_reserve(&r->payload, n) != KSK_OK)
			return rfail(r, KSK_E_NOMEM, "out of memory");
		rc = read_exact(r, r->payload.data + r->payload.len, n, &got,
		    "a chunk");
		r->payload.len += got;
		if (rc == KSK_E_TRUNCATED) {
			r->err = KSK_OK;
			return rfail(r, KSK_E_TRUNCATED,
			    "stream ends inside chunk '%s' (got %zu of %u bytes)", t,
			    r->payload.len, len);
		}
		if (rc != KSK_OK)
			return rc;
		step *= 2;
	}
	if ((rc = read_exact(r, tail, sizeof(tail), NULL, "a chunk's CRC")) != KSK_OK)
		return rc;
	want = crc32(0L, head, sizeof(head));
	if (len > 0)
		want = crc32(want, r->payload.data, len);
	crc = ksk__get_u32(tail);
	/* KSK_FUZZ_NO_CRC is defined only when building the fuzzing harnesses
	 * (make fuzz): random mutations almost never keep a CRC right, so the
	 * fuzzer could not reach the decoders behind it.  Never in a release. */
	if (crc != (uint32_t)want && !KSK_CHECK_CRC_OFF)
		return rfail(r, KSK_E_CORRUPT, "chunk '%s' CRC is 0x%08x, expected 0x%08x",
		    t, crc, (uint32_t)want);
	return KSK_OK;
}

static int
read_prologue(ksk_reader *r)
{
	unsigned char p[KSK_PROLOGUE_LEN];
	size_t got, i;
	uint16_t major;
	uint32_t flags, crc;

	/* Compare the magic byte by byte as it arrives, so short garbage is
	 * reported as bad magic rather than truncation. */
	for (i = 0; i < KSK_MAGIC_LEN; i++) {
		got = fread(p + i, 1, 1, r->fp);
		r->offset += got;
		if (got == 0) {
			if (ferror(r->fp))
				return rfail(r, KSK_E_IO, "read error: %s", strerror(errno));
			if (i == 0)
				return rfail(r, KSK_E_TRUNCATED, "empty stream");
			return rfail(r, KSK_E_TRUNCATED, "stream ends inside the magic");
		}
		if (p[i] != ksk__magic[i]) {
			if (i == 4 && p[i] == 0x0a)
				return rfail(r, KSK_E_MAGIC,
				    "bad magic: CR LF became LF (damaged by a text-mode transfer)");
			if (i == 5 && p[4] == 0x0d && p[5] == 0x0d)
				return rfail(r, KSK_E_MAGIC,
				    "bad magic: LF became CR LF (damaged by a text-mode transfer)");
			if (i == 0 && p[0] == 0x09)
				return rfail(r, KSK_E_MAGIC,
				    "bad magic: high bit stripped (damaged by a 7-bit transfer)");
			return rfail(r, KSK_E_MAGIC, "bad magic: not a KSK stream");
		}
	}
	if (read_exact(r, p + 8, sizeof(p) - 8, NULL, "the prologue") != KSK_OK)
		return r->err;
	crc = (uint32_t)crc32(0L, p, 16);
	if (ksk__get_u32(p + 16) != crc && !KSK_CHECK_CRC_OFF)
		return rfail(r, KSK_E_CORRUPT, "prologue CRC is 0x%08x, expected 0x%08x",
		    ksk__get_u32(p + 16), crc);
	major = ksk__get_u16(p + 8);
	if (major != KSK_FORMAT_MAJOR)
		return rfail(r, KSK_E_VERSION,
		    "format version %u.%u (this library reads %d.x)", major,
		    ksk__get_u16(p + 10), KSK_FORMAT_MAJOR);
	flags = ksk__get_u32(p + 12);
	if (flags & 0xffffu)
		return rfail(r, KSK_E_UNSUPPORTED,
		    "unknown must-understand flags 0x%04x", flags & 0xffffu);
	return KSK_OK;
}

ksk_reader *
ksk_reader_open(FILE *fp)
{
	ksk_reader *r = calloc(1, sizeof(*r));
	unsigned char tag[4];
	char t[5];
	int rc;

	if (r == NULL)
		return NULL;
	r->fp = fp;
	if (read_prologue(r) != KSK_OK)
		return r;
	if (read_chunk(r, tag, KSK_MAX_HEADER) != KSK_OK) {
		if (r->err == KSK_E_TRUNCATED && r->payload.len == 0 &&
		    r->offset == KSK_PROLOGUE_LEN) {
			r->err = KSK_OK;
			rfail(r, KSK_E_TRUNCATED, "stream ends before the header");
		}
		return r;
	}
	if (memcmp(tag, KSK_TAG_HEADER, 4) != 0) {
		tag_text(tag, t);
		rfail(r, KSK_E_CORRUPT, "first chunk is '%s', expected 'khdr'", t);
		return r;
	}
	rc = ksk__header_decode(r->payload.data, r->payload.len, &r->h, r->msg,
	    sizeof(r->msg));
	if (rc != KSK_OK) {
		r->err = rc;
		return r;
	}
	r->frame_size = ksk__frame_size(r->h);
	if (ksk_header_kind(r->h) == KSK_KIND_FEATURE) {
		r->values = calloc(ksk_header_channels(r->h) + 1, sizeof(float));
		if (r->values == NULL)
			rfail(r, KSK_E_NOMEM, "out of memory");
	}
	return r;
}

const ksk_header *
ksk_reader_header(const ksk_reader *r)
{
	return r->h;
}

enum { CHUNK_FRAMES = 1, CHUNK_ZFRAMES, CHUNK_TENSOR };

/*
 * Reads chunks until one with data of the expected kind (frames or a
 * tensor), the end marker, or an error.  Ancillary chunks are skipped.
 */
static int
next_chunk(ksk_reader *r, int want_tensor)
{
	unsigned char tag[4];
	char t[5];
	int rc;

	for (;;) {
		if ((rc = read_chunk(r, tag, KSK_MAX_CHUNK)) != KSK_OK) {
			if (rc == KSK_E_TRUNCATED && r->payload.len == 0 &&
			    r->offset == r->chunk_offset) {
				r->err = KSK_OK;
				return rfail(r, KSK_E_TRUNCATED,
				    "stream ends after %lld %s without an end marker",
				    (long long)r->count, want_tensor ? "tensors" : "frames");
			}
			return rc;
		}
		tag_text(tag, t);
		if (memcmp(tag, KSK_TAG_END, 4) == 0) {
			uint64_t n;

			if (r->payload.len != 8)
				return rfail(r, KSK_E_CORRUPT, "end marker is %zu bytes, expected 8",
				    r->payload.len);
			n = ksk__get_u64(r->payload.data);
			if (n != (uint64_t)r->count)
				return rfail(r, KSK_E_CORRUPT,
				    "end marker counts %llu items, the stream had %lld",
				    (unsigned long long)n, (long long)r->count);
			r->ended = 1;
			return 0;
		}
		if (!want_tensor && memcmp(tag, KSK_TAG_FRAMES, 4) == 0)
			return CHUNK_FRAMES;
		if (!want_tensor && memcmp(tag, KSK_TAG_ZFRAMES, 4) == 0)
			return CHUNK_ZFRAMES;
		if (want_tensor && memcmp(tag, KSK_TAG_TENSOR, 4) == 0)
			return CHUNK_TENSOR;
		if (is_ancillary(tag))
			continue;
		if (memcmp(tag, KSK_TAG_FRAMES, 4) == 0 || memcmp(tag, KSK_TAG_ZFRAMES, 4) == 0 ||
		    memcmp(tag, KSK_TAG_TENSOR, 4) == 0 || memcmp(tag, KSK_TAG_HEADER, 4) == 0)
			return rfail(r, KSK_E_CORRUPT, "unexpected chunk '%s' in a %s stream", t,
			    ksk_header_kind(r->h) == KSK_KIND_MODEL ? "model" :
			    ksk_header_kind(r->h) == KSK_KIND_FEATURE ? "feature" : "skeleton");
		return rfail(r, KSK_E_UNSUPPORTED, "unknown must-understand chunk '%s'", t);
	}
}

/*
 * Sets up r->next and r->left from the frame chunk in r->payload, inflating
 * a kzfr chunk into r->raw first.
 */
static int
open_frames(ksk_reader *r, int kind)
{
	const unsigned char *p = r->payload.data;
	size_t len = r->payload.len, hdr = kind == CHUNK_ZFRAMES ? 8 : 4;
	uint64_t need;
	uint32_t count;

	if (len < hdr)
		return rfail(r, KSK_E_CORRUPT, "frame chunk of %zu bytes", len);
	count = ksk__get_u32(p);
	if (count == 0)
		return rfail(r, KSK_E_CORRUPT, "frame chunk holds no frames");
	need = (uint64_t)count * r->frame_size;
	if (need > KSK_MAX_CHUNK)
		return rfail(r, KSK_E_LIMIT, "frame chunk declares %u frames of %zu bytes",
		    count, r->frame_size);
	if (kind == CHUNK_FRAMES) {
		if (need != len - 4)
			return rfail(r, KSK_E_CORRUPT,
			    "frame chunk declares %u frames (%llu bytes) but holds %zu bytes",
			    count, (unsigned long long)need, len - 4);
		r->next = p + 4;
	} else {
		uLongf out = (uLongf)need;
		uint32_t raw = ksk__get_u32(p + 4);

		if (raw != need)
			return rfail(r, KSK_E_CORRUPT,
			    "deflated chunk declares %u frames but %u bytes", count, raw);
		/* zlib cannot inflate beyond this ratio: a larger claim is a lie,
		 * and refusing it bounds the allocation by the input's size. */
		if (need > (uint64_t)(len - 8) * KSK_DEFLATE_RATIO + 64)
			return rfail(r, KSK_E_CORRUPT,
			    "deflated chunk of %zu bytes cannot hold %llu bytes", len - 8,
			    (unsigned long long)need);
		r->raw.len = 0;
		if (ksk__buf_reserve(&r->raw, need) != KSK_OK)
			return rfail(r, KSK_E_NOMEM, "out of memory");
		if (uncompress(r->raw.data, &out, p + 8, len - 8) != Z_OK ||
		    out != need)
			return rfail(r, KSK_E_CORRUPT, "deflated frames do not inflate to %llu bytes",
			    (unsigned long long)need);
		r->next = r->raw.data;
	}
	r->left = count;
	return KSK_OK;
}

int
ksk_reader_next(ksk_reader *r, ksk_frame *f)
{
	int rc;

	if (r->err != KSK_OK)
		return r->err;
	if (r->ended)
		return 0;
	if (ksk_header_kind(r->h) == KSK_KIND_MODEL)
		return KSK_E_USAGE;
	if (r->left == 0) {
		rc = next_chunk(r, 0);
		if (rc <= 0)
			return rc;
		if ((rc = open_frames(r, rc)) != KSK_OK)
			return rc;
	}
	rc = ksk__frame_decode(r->h, r->next, f, r->values, r->msg, sizeof(r->msg));
	if (rc != KSK_OK) {
		r->err = rc;
		return rc;
	}
	r->next += r->frame_size;
	r->left--;
	r->count++;
	return 1;
}

int
ksk_reader_next_tensor(ksk_reader *r, ksk_tensor *t)
{
	const unsigned char *p;
	size_t len, n = 1, i, nlen;
	int k, rc;

	if (r->err != KSK_OK)
		return r->err;
	if (r->ended)
		return 0;
	if (ksk_header_kind(r->h) != KSK_KIND_MODEL)
		return KSK_E_USAGE;
	rc = next_chunk(r, 1);
	if (rc <= 0)
		return rc;
	p = r->payload.data;
	len = r->payload.len;
	if (len < 2 || (nlen = p[0]) == 0 || nlen > KSK_MAX_NAME || len < nlen + 2)
		return rfail(r, KSK_E_CORRUPT, "tensor chunk has a bad name");
	for (i = 0; i < nlen; i++) {
		if (p[1 + i] <= ' ' || p[1 + i] >= 0x7f)
			return rfail(r, KSK_E_CORRUPT, "tensor name contains byte 0x%02x",
			    p[1 + i]);
		t->name[i] = (char)p[1 + i];
	}
	t->name[nlen] = '\0';
	p += 1 + nlen;
	t->ndim = *p++;
	if (t->ndim < 1 || t->ndim > KSK_MAX_DIMS)
		return rfail(r, KSK_E_CORRUPT, "tensor '%s' has %d dimensions", t->name,
		    t->ndim);
	if (len < 2 + nlen + 4 * (size_t)t->ndim)
		return rfail(r, KSK_E_CORRUPT, "tensor '%s' chunk is too short", t->name);
	for (k = 0; k < t->ndim; k++, p += 4) {
		t->dim[k] = ksk__get_u32(p);
		if (t->dim[k] != 0 && n > (KSK_MAX_CHUNK / 4) / t->dim[k])
			return rfail(r, KSK_E_LIMIT, "tensor '%s' is too large", t->name);
		n *= t->dim[k];
	}
	for (; k < KSK_MAX_DIMS; k++)
		t->dim[k] = 0;
	if ((size_t)(r->payload.data + len - p) != 4 * n)
		return rfail(r, KSK_E_CORRUPT, "tensor '%s' has %zu bytes of data, expected %zu",
		    t->name, (size_t)(r->payload.data + len - p), 4 * n);
	if (n > r->tensor_cap) {
		float *d = realloc(r->tensor, n * sizeof(float));

		if (d == NULL)
			return rfail(r, KSK_E_NOMEM, "out of memory");
		r->tensor = d;
		r->tensor_cap = n;
	}
	for (i = 0; i < n; i++, p += 4) {
		r->tensor[i] = ksk__get_f32(p);
		if (!isfinite(r->tensor[i]))
			return rfail(r, KSK_E_CORRUPT, "tensor '%s' element %zu is not finite",
			    t->name, i);
	}
	t->data = r->tensor;
	r->count++;
	return 1;
}

int
ksk_reader_error(const ksk_reader *r)
{
	return r->err;
}

const char *
ksk_reader_errmsg(const ksk_reader *r)
{
	return r->err == KSK_OK ? "" : r->msg;
}

int64_t
ksk_reader_frame(const ksk_reader *r)
{
	return r->count;
}

uint64_t
ksk_reader_offset(const ksk_reader *r)
{
	return r->err != KSK_OK ? r->chunk_offset : r->offset;
}

void
ksk_reader_close(ksk_reader *r)
{
	if (r == NULL)
		return;
	ksk_header_free(r->h);
	ksk__buf_free(&r->payload);
	ksk__buf_free(&r->raw);
	free(r->values);
	free(r->tensor);
	free(r);
}
