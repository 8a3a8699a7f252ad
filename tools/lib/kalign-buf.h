/* SPDX-License-Identifier: MIT */
/*
 * kalign-buf.h - a compact in-memory copy of a skeleton stream, for the
 * tools that need every frame before they can write the first (kalign,
 * kfloor).  A frame costs about 16 bytes per joint and view plus 40 per
 * view and 40 per frame, against some 2 KiB for a ksk_frame, and the
 * buffer refuses to grow past a frame limit the caller sets.
 */
#ifndef KSKEL_KALIGN_BUF_H
#define KSKEL_KALIGN_BUF_H

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "ksk.h"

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

struct fbuf {
	size_t n, cap, max;
	int nj, nv;
	struct fbuf_meta *meta;		/* [n] */
	struct fbuf_view *view;		/* [n][nv] */
	float *pos;			/* [n][nv][nj][3] */
	float *conf;			/* [n][nv][nj] */
};

static inline void
fbuf_init(struct fbuf *b, int nviews, int njoints, size_t max)
{
	memset(b, 0, sizeof *b);
	b->nv = nviews;
	b->nj = njoints;
	b->max = max;
}

static inline void
fbuf_free(struct fbuf *b)
{
	free(b->meta);
	free(b->view);
	free(b->pos);
	free(b->conf);
	memset(b, 0, sizeof *b);
}

static inline float *
fbuf_pos(const struct fbuf *b, size_t i, int v)
{
	return b->pos + ((i * (size_t)b->nv + (size_t)v) * (size_t)b->nj) * 3;
}

static inline float *
fbuf_conf(const struct fbuf *b, size_t i, int v)
{
	return b->conf + (i * (size_t)b->nv + (size_t)v) * (size_t)b->nj;
}

static inline struct fbuf_view *
fbuf_view(const struct fbuf *b, size_t i, int v)
{
	return b->view + i * (size_t)b->nv + (size_t)v;
}

/* Appends F.  Returns 0, -1 when the buffer holds its maximum already,
 * -2 when out of memory.  Grows geometrically (amortised O(1)). */
static inline int
fbuf_add(struct fbuf *b, const ksk_frame *f)
{
	size_t per = (size_t)b->nv * (size_t)b->nj;
	struct fbuf_meta *m;
	int v, j;

	if (b->n == b->cap) {
		size_t cap = b->cap ? b->cap * 2 : 256;
		void *p;

		if (cap > b->max)
			cap = b->max;
		if (cap <= b->n)
			return -1;
		if (!(p = realloc(b->meta, cap * sizeof *b->meta)))
			return -2;
		b->meta = p;
		if (!(p = realloc(b->view, cap * (size_t)b->nv * sizeof *b->view)))
			return -2;
		b->view = p;
		if (!(p = realloc(b->pos, cap * per * 3 * sizeof *b->pos)))
			return -2;
		b->pos = p;
		if (!(p = realloc(b->conf, cap * per * sizeof *b->conf)))
			return -2;
		b->conf = p;
		b->cap = cap;
	}
	m = &b->meta[b->n];
	m->index = f->index;
	m->device_us = f->device_us;
	m->host_us = f->host_us;
	m->segment = f->segment;
	m->contact[0] = f->contact[0];
	m->contact[1] = f->contact[1];
	m->phase = f->phase;
	for (v = 0; v < b->nv; v++) {
		const ksk_view *fv = &f->view[v];
		struct fbuf_view *bv = fbuf_view(b, b->n, v);
		float *p = fbuf_pos(b, b->n, v);
		float *c = fbuf_conf(b, b->n, v);

		bv->state = fv->state;
		bv->user = fv->user;
		bv->avg_conf = fv->avg_conf;
		memcpy(bv->floor, fv->floor, sizeof bv->floor);
		bv->floor_conf = fv->floor_conf;
		for (j = 0; j < b->nj; j++) {
			memcpy(p + 3 * j, fv->joint[j], 3 * sizeof *p);
			c[j] = fv->conf[j];
		}
	}
	b->n++;
	return 0;
}

/* Copies frame I back into F (F->nviews is left as it is). */
static inline void
fbuf_get(const struct fbuf *b, size_t i, ksk_frame *f)
{
	const struct fbuf_meta *m = &b->meta[i];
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
		const struct fbuf_view *bv = fbuf_view(b, i, v);
		const float *p = fbuf_pos(b, i, v);
		const float *c = fbuf_conf(b, i, v);

		fv->state = bv->state;
		fv->user = bv->user;
		fv->avg_conf = bv->avg_conf;
		memcpy(fv->floor, bv->floor, sizeof fv->floor);
		fv->floor_conf = bv->floor_conf;
		for (j = 0; j < b->nj; j++) {
			memcpy(fv->joint[j], p + 3 * j, 3 * sizeof *p);
			fv->conf[j] = c[j];
		}
	}
}

#endif
