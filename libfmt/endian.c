/* SPDX-License-Identifier: MIT */
/* endian.c - little-endian byte helpers and a growable buffer. */
#include <config.h>

#include <stdlib.h>
#include <string.h>

#include "ksk-internal.h"

const unsigned char ksk__magic[KSK_MAGIC_LEN] = {
	0x89, 'K', 'S', 'K', 0x0d, 0x0a, 0x1a, 0x0a
};

void
ksk__put_u16(unsigned char *p, uint16_t v)
{
	p[0] = v & 0xff;
	p[1] = v >> 8;
}

void
ksk__put_u32(unsigned char *p, uint32_t v)
{
	int i;

	for (i = 0; i < 4; i++)
		p[i] = (v >> (8 * i)) & 0xff;
}

void
ksk__put_u64(unsigned char *p, uint64_t v)
{
	int i;

	for (i = 0; i < 8; i++)
		p[i] = (v >> (8 * i)) & 0xff;
}

void
ksk__put_f32(unsigned char *p, float v)
{
	uint32_t u;

	memcpy(&u, &v, 4);
	ksk__put_u32(p, u);
}

void
ksk__put_f64(unsigned char *p, double v)
{
	uint64_t u;

	memcpy(&u, &v, 8);
	ksk__put_u64(p, u);
}

uint16_t
ksk__get_u16(const unsigned char *p)
{
	return (uint16_t)(p[0] | (p[1] << 8));
}

uint32_t
ksk__get_u32(const unsigned char *p)
{
	return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 |
	    (uint32_t)p[3] << 24;
}

uint64_t
ksk__get_u64(const unsigned char *p)
{
	return (uint64_t)ksk__get_u32(p) | (uint64_t)ksk__get_u32(p + 4) << 32;
}

float
ksk__get_f32(const unsigned char *p)
{
	uint32_t u = ksk__get_u32(p);
	float v;

	memcpy(&v, &u, 4);
	return v;
}

double
ksk__get_f64(const unsigned char *p)
{
	uint64_t u = ksk__get_u64(p);
	double v;

	memcpy(&v, &u, 8);
	return v;
}

int
ksk__buf_reserve(ksk__buf *b, size_t extra)
{
	size_t cap;
	unsigned char *p;

	if (extra > SIZE_MAX / 2 - b->len)
		return KSK_E_NOMEM;
	if (b->len + extra <= b->cap)
		return KSK_OK;
	cap = b->cap ? b->cap : 4096;
	while (cap < b->len + extra)
		cap *= 2;
	p = realloc(b->data, cap);
	if (p == NULL)
		return KSK_E_NOMEM;
	b->data = p;
	b->cap = cap;
	return KSK_OK;
}

int
ksk__buf_put(ksk__buf *b, const void *p, size_t n)
{
	int rc = ksk__buf_reserve(b, n);

	if (rc != KSK_OK)
		return rc;
	if (n > 0)
		memcpy(b->data + b->len, p, n);
	b->len += n;
	return KSK_OK;
}

void
ksk__buf_free(ksk__buf *b)
{
	free(b->data);
	b->data = NULL;
	b->len = b->cap = 0;
}
