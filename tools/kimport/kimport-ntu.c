/* SPDX-License-Identifier: MIT */
/* kimport-ntu.c - NTU RGB+D / Kinect v2 .skeleton text */
#include <config.h>

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "kimport.h"

#define NTU_JOINTS 25
#define MAX_FIELDS 16

/* Kinect v2 joint (0-based) for each NiTE joint (reference/sensors.md). */
static const int ntu_map[KSK_NITE_JOINTS] = {
	[KSK_J_HEAD] = 3, [KSK_J_NECK] = 2,
	[KSK_J_L_SHOULDER] = 4, [KSK_J_R_SHOULDER] = 8,
	[KSK_J_L_ELBOW] = 5, [KSK_J_R_ELBOW] = 9,
	[KSK_J_L_HAND] = 7, [KSK_J_R_HAND] = 11,
	[KSK_J_TORSO] = 1,
	[KSK_J_L_HIP] = 12, [KSK_J_R_HIP] = 16,
	[KSK_J_L_KNEE] = 13, [KSK_J_R_KNEE] = 17,
	[KSK_J_L_FOOT] = 15, [KSK_J_R_FOOT] = 19,
};

typedef struct fields {
	int n;                  /* fields on the line (may exceed MAX_FIELDS) */
	const char *s[MAX_FIELDS];
	size_t len[MAX_FIELDS];
} fields;

static void
split(const char *s, size_t len, fields *f)
{
	const char *end = s + len;

	f->n = 0;
	for (;;) {
		const char *b;

		while (s < end && isspace((unsigned char)*s))
			s++;
		if (s >= end)
			return;
		for (b = s; s < end && !isspace((unsigned char)*s); s++)
			;
		if (f->n < MAX_FIELDS) {
			f->s[f->n] = b;
			f->len[f->n] = (size_t)(s - b);
		}
		f->n++;
	}
}

/* The next non-blank line, split; 0 at the end. */
static int
next_line(kimp_lines *c, fields *f)
{
	const char *s;
	size_t len;

	while (kimp_lines_next(c, &s, &len)) {
		split(s, len, f);
		if (f->n > 0)
			return 1;
	}
	return 0;
}

static int
count_line(kimp_motion *m, kimp_lines *c, fields *f, const char *what, long max, long *out)
{
	double v;

	if (!next_line(c, f))
		return kimp_fail(m, c->line + 1, "unexpected end of file, expected a %s", what);
	if (f->n != 1 || kimp_number(f->s[0], f->len[0], &v) < 0 || v != floor(v) || v < 0)
		return kimp_fail(m, c->line, "expected a %s", what);
	if (v > max)
		return kimp_fail(m, c->line, "%s %.0f is over %ld", what, v, max);
	*out = (long)v;
	return 0;
}

int
kimp_parse_ntu(kimp_motion *m, const char *data, size_t len, const kimp_opts *o)
{
	double rate = o != NULL && o->rate > 0 ? o->rate : 30;
	double unit = o != NULL && o->unit > 0 ? o->unit : 1000;
	long nframes, nbodies, njoints, i, b, j;
	kimp_lines c;
	fields f;

	m->space = KSK_SPACE_CAMERA;
	m->rate = rate;
	m->unit = unit;
	kimp_lines_init(&c, data, len);
	if (count_line(m, &c, &f, "frame count", 100000000L, &nframes) < 0)
		return -1;
	for (i = 0; i < nframes; i++) {
		if (count_line(m, &c, &f, "body count", 64, &nbodies) < 0)
			return -1;
		for (b = 0; b < nbodies; b++) {
			float pos[NTU_JOINTS][3], conf[NTU_JOINTS];
			unsigned long long id;
			kimp_frame *fr;
			kimp_track *t;
			char buf[32], *e;

			if (!next_line(&c, &f))
				return kimp_fail(m, c.line + 1, "unexpected end of file, expected a body line");
			if (f.n != 10)
				return kimp_fail(m, c.line, "body line has %d fields, expected 10", f.n);
			if (f.len[0] >= sizeof buf || !isdigit((unsigned char)f.s[0][0]))
				return kimp_fail(m, c.line, "bad body id");
			memcpy(buf, f.s[0], f.len[0]);
			buf[f.len[0]] = '\0';
			errno = 0;
			id = strtoull(buf, &e, 10);
			if (*e != '\0' || errno == ERANGE)
				return kimp_fail(m, c.line, "bad body id '%s'", buf);
			if (count_line(m, &c, &f, "joint count", 1000, &njoints) < 0)
				return -1;
			if (njoints != NTU_JOINTS)
				return kimp_fail(m, c.line, "%ld joints, expected %d", njoints, NTU_JOINTS);
			for (j = 0; j < NTU_JOINTS; j++) {
				double v[3], st;
				int k;

				if (!next_line(&c, &f))
					return kimp_fail(m, c.line + 1, "unexpected end of file, expected joint %ld", j + 1);
				if (f.n != 12)
					return kimp_fail(m, c.line, "joint line has %d fields, expected 12", f.n);
				for (k = 0; k < 3; k++) {
					if (kimp_number(f.s[k], f.len[k], &v[k]) < 0)
						return kimp_fail(m, c.line, "field %d is not a number", k + 1);
					if (!(fabs(v[k] * unit) < 1e9))
						return kimp_fail(m, c.line, "field %d is out of range", k + 1);
					pos[j][k] = (float)(v[k] * unit);
				}
				if (kimp_number(f.s[11], f.len[11], &st) < 0 || (st != 0 && st != 1 && st != 2))
					return kimp_fail(m, c.line, "tracking state is not 0, 1 or 2");
				conf[j] = (float)(st / 2);
				for (k = 3; k < 11; k++)
					if (kimp_number(f.s[k], f.len[k], &st) < 0)
						return kimp_fail(m, c.line, "field %d is not a number", k + 1);
			}
			if ((t = kimp_track_get(m, id)) == NULL || (fr = kimp_frame_add(m, t)) == NULL)
				return -1;
			fr->src = i;
			fr->time_us = llround(i * 1e6 / rate);
			for (j = 0; j < KSK_NITE_JOINTS; j++) {
				memcpy(fr->joint[j], pos[ntu_map[j]], sizeof fr->joint[j]);
				fr->conf[j] = conf[ntu_map[j]];
			}
		}
	}
	m->nsrc = nframes;
	if (next_line(&c, &f))
		return kimp_fail(m, c.line, "text after the last of %ld frames", nframes);
	return 0;
}
