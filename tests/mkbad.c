/* SPDX-License-Identifier: MIT */
/*
 * mkbad - write the malformed-stream corpus of samples/bad/ into a
 * directory.  Each file is a small valid stream damaged in one precise
 * way (CRCs recomputed where the damage is meant to pass them), so that
 * the readers' error paths can be tested one by one.  bad.test runs it
 * and compares the result with the committed corpus.
 */
#include <config.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

#include "ksk.h"

static unsigned char buf[1 << 16];
static size_t len;

/* A two-frame, two-joint skeleton stream in BUF. */
static void
make_valid(void)
{
	static const char *names[] = { "torso", "head" };
	static const int parents[] = { -1, 0 };
	ksk_header *h = ksk_header_new(KSK_KIND_SKELETON);
	ksk_frame f;
	ksk_writer *w;
	FILE *fp = fmemopen(buf, sizeof(buf), "wb");
	int i;

	ksk_header_set_joints(h, 2, names, parents);
	ksk_header_set_rate(h, 30);
	ksk_header_set_fields(h, KSK_F_TIME | KSK_F_LABELS);
	ksk_header_set_meta(h, "source", "tests/mkbad.c");
	w = ksk_writer_open(fp, h, 0);
	for (i = 0; i < 2; i++) {
		ksk_frame_init(&f, h);
		f.index = i;
		f.device_us = f.host_us = i * 33333;
		f.view[0].joint[1][1] = 500;
		ksk_writer_put(w, &f);
		ksk_writer_flush(w);    /* one chunk per frame */
	}
	if (ksk_writer_close(w) != KSK_OK) {
		fprintf(stderr, "mkbad: cannot build the valid stream\n");
		exit(1);
	}
	len = (size_t)ftell(fp);
	fclose(fp);
	ksk_header_free(h);
}

static void
put_u32(unsigned char *p, uint32_t v)
{
	int i;

	for (i = 0; i < 4; i++)
		p[i] = (v >> (8 * i)) & 0xff;
}

static uint32_t
get_u32(const unsigned char *p)
{
	return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 |
	    (uint32_t)p[3] << 24;
}

/* Offset of the Nth chunk (0 = header chunk). */
static size_t
chunk_at(const unsigned char *p, int n)
{
	size_t off = 20;

	while (n-- > 0)
		off += 12 + get_u32(p + off + 4);
	return off;
}

static void
fix_prologue_crc(unsigned char *p)
{
	put_u32(p + 16, (uint32_t)crc32(0L, p, 16));
}

static void
fix_chunk_crc(unsigned char *p, size_t off)
{
	uint32_t n = get_u32(p + off + 4);

	put_u32(p + off + 8 + n, (uint32_t)crc32(0L, p + off, 8 + n));
}

static void
save(const char *dir, const char *name, const void *p, size_t n)
{
	char path[4096];
	FILE *fp;

	snprintf(path, sizeof(path), "%s/%s", dir, name);
	fp = fopen(path, "wb");
	if (fp == NULL || fwrite(p, 1, n, fp) != n || fclose(fp) != 0) {
		perror(path);
		exit(1);
	}
}

int
main(int argc, char *argv[])
{
	static unsigned char b[sizeof(buf) + 64];
	const char *dir = argc > 1 ? argv[1] : ".";
	size_t h0, f0, f1, end, off;

	make_valid();
	h0 = chunk_at(buf, 0);
	f0 = chunk_at(buf, 1);
	f1 = chunk_at(buf, 2);
	end = chunk_at(buf, 3);

	save(dir, "empty.ksk", "", 0);
	save(dir, "text.ksk", "index\tx\ty\tz\n0\t1\t2\t3\n", 21);
	memcpy(b, "GIF89a\x01\x00\x01\x00\x80\x00\x00", 13);
	save(dir, "magic.ksk", b, 13);

	/* CR LF at bytes 4-5 turned into LF by a text-mode transfer. */
	memcpy(b, buf, 4);
	memcpy(b + 4, buf + 5, len - 5);
	save(dir, "crlf-mangled.ksk", b, len - 1);

	memcpy(b, buf, len);
	b[8] = 2;
	fix_prologue_crc(b);
	save(dir, "future-major.ksk", b, len);

	memcpy(b, buf, len);
	b[12] = 0x08;
	fix_prologue_crc(b);
	save(dir, "unknown-critical.ksk", b, len);

	/* A must-understand chunk 'kxyz' before the first frame chunk. */
	memcpy(b, buf, f0);
	memcpy(b + f0, "kxyz\0\0\0\0", 8);
	put_u32(b + f0 + 8, (uint32_t)crc32(0L, b + f0, 8));
	memcpy(b + f0 + 12, buf + f0, len - f0);
	save(dir, "unknown-chunk.ksk", b, len + 12);

	/* A skippable chunk 'Note' is not an error. */
	memcpy(b, buf, f0);
	memcpy(b + f0, "Note\3\0\0\0abc", 11);
	put_u32(b + f0 + 11, (uint32_t)crc32(0L, b + f0, 11));
	memcpy(b + f0 + 15, buf + f0, len - f0);
	save(dir, "ancillary.ksk", b, len + 15);

	save(dir, "trunc-prologue.ksk", buf, 14);
	save(dir, "trunc-header.ksk", buf, h0 + 30);
	save(dir, "trunc-frame.ksk", buf, f1 + 20);
	save(dir, "no-end.ksk", buf, end);

	memcpy(b, buf, len);
	b[f1 + 20] ^= 0x40;
	save(dir, "bad-crc.ksk", b, len);

	/* A frame chunk claiming 4 GiB - 16 bytes. */
	memcpy(b, buf, f1 + 12);
	put_u32(b + f0 + 4, 0xfffffff0u);
	save(dir, "huge-chunk.ksk", b, f1 + 12);

	/* The joint count (after kind, space, fields, views, rate, units)
	 * set to a billion, CRC recomputed. */
	memcpy(b, buf, len);
	off = h0 + 8 + 16 + 8 + 3;
	put_u32(b + off, 1000000000u);
	fix_chunk_crc(b, h0);
	save(dir, "huge-count.ksk", b, len);

	/* A frame chunk declaring 2^31 frames, CRC recomputed. */
	memcpy(b, buf, len);
	put_u32(b + f0 + 8, 0x80000000u);
	fix_chunk_crc(b, f0);
	save(dir, "huge-frames.ksk", b, len);

	/* A joint coordinate set to NaN, CRC recomputed. */
	memcpy(b, buf, len);
	off = f1 + 8 + 4 + 8 + 4 + 16 + 6;
	put_u32(b + off, 0x7fc00000u);
	fix_chunk_crc(b, f1);
	save(dir, "nan-joint.ksk", b, len);

	/* The end marker counting 3 frames where there are 2. */
	memcpy(b, buf, len);
	b[end + 8] = 3;
	fix_chunk_crc(b, end);
	save(dir, "bad-end-count.ksk", b, len);
	return 0;
}
