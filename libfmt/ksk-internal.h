/* SPDX-License-Identifier: MIT */
/*
 * ksk-internal.h - what the parts of libksk share.  Never installed.
 */
#ifndef KSK_INTERNAL_H
#define KSK_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#include "ksk.h"

#define KSK_MAGIC_LEN 8
#define KSK_PROLOGUE_LEN 20
extern const unsigned char ksk__magic[KSK_MAGIC_LEN];

/* Chunk tags.  A tag whose first byte is an upper-case letter may be
 * skipped by a reader that does not know it; any other must be understood. */
#define KSK_TAG_HEADER "khdr"
#define KSK_TAG_FRAMES "kfrm"
#define KSK_TAG_ZFRAMES "kzfr"
#define KSK_TAG_TENSOR "ktns"
#define KSK_TAG_END "kend"

/* Bytes of a chunk before its payload (tag, length) and after it (CRC). */
#define KSK_CHUNK_HEAD 8
#define KSK_CHUNK_TAIL 4

/* Largest ratio of inflated to deflated size zlib can produce. */
#define KSK_DEFLATE_RATIO 1032u

/* Little-endian encoding, one byte at a time (endian.c). */
void ksk__put_u16(unsigned char *p, uint16_t v);
void ksk__put_u32(unsigned char *p, uint32_t v);
void ksk__put_u64(unsigned char *p, uint64_t v);
void ksk__put_f32(unsigned char *p, float v);
void ksk__put_f64(unsigned char *p, double v);
uint16_t ksk__get_u16(const unsigned char *p);
uint32_t ksk__get_u32(const unsigned char *p);
uint64_t ksk__get_u64(const unsigned char *p);
float ksk__get_f32(const unsigned char *p);
double ksk__get_f64(const unsigned char *p);

/* A growable byte buffer. */
typedef struct ksk__buf {
	unsigned char *data;
	size_t len, cap;
} ksk__buf;
int ksk__buf_reserve(ksk__buf *b, size_t extra);
int ksk__buf_put(ksk__buf *b, const void *p, size_t n);
void ksk__buf_free(ksk__buf *b);

/* Header payload encoding (header.c).  Decoding sets MSG (size MSGLEN) on
 * failure and returns a KSK_E_* code. */
int ksk__header_encode(const ksk_header *h, ksk__buf *out);
int ksk__header_decode(const unsigned char *p, size_t n, ksk_header **out,
    char *msg, size_t msglen);
/* Bytes of one frame in a frame chunk for header H. */
size_t ksk__frame_size(const ksk_header *h);
/* Encode one frame; P has ksk__frame_size() bytes.  Encoding checks values
 * (finite numbers, label ranges) and returns KSK_E_USAGE with MSG on a bad
 * one; decoding returns KSK_E_CORRUPT with MSG. */
int ksk__frame_encode(const ksk_header *h, const ksk_frame *f, unsigned char *p,
    char *msg, size_t msglen);
int ksk__frame_decode(const ksk_header *h, const unsigned char *p, ksk_frame *f,
    float *values, char *msg, size_t msglen);

#endif
