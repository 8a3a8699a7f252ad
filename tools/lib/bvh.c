/* SPDX-License-Identifier: MIT */
/* bvh.c - BVH reader and forward kinematics */
#include <config.h>

#include <ctype.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "bvh.h"
#include "geom.h"
#include "common.h"

typedef struct lexer {
	const char *p, *end;
	long line;
	const char *tok;
	size_t len;
	long tokline;
} lexer;

static int
fail(bvh *b, long line, const char *fmt, ...)
{
	va_list ap;

	b->err_line = line;
	va_start(ap, fmt);
	vsnprintf(b->err, sizeof b->err, fmt, ap);
	va_end(ap);
	return -1;
}

/* Skips blanks, counting LF, CR and CRLF as one line end each. */
static void
skip_space(lexer *x, int stop_at_eol)
{
	while (x->p < x->end) {
		char c = *x->p;

		if (c == '\n' || c == '\r') {
			if (stop_at_eol)
				return;
			x->p++;
			if (c == '\r' && x->p < x->end && *x->p == '\n')
				x->p++;
			x->line++;
		} else if (c == ' ' || c == '\t' || c == '\f' || c == '\v') {
			x->p++;
		} else {
			return;
		}
	}
}

/* The next token on any line; 0 at the end of the data. */
static int
next(lexer *x)
{
	skip_space(x, 0);
	if (x->p >= x->end)
		return 0;
	x->tok = x->p;
	x->tokline = x->line;
	while (x->p < x->end && !isspace((unsigned char)*x->p))
		x->p++;
	x->len = (size_t)(x->p - x->tok);
	return 1;
}

static int
is(const lexer *x, const char *word)
{
	size_t n = strlen(word);

	return x->len == n && strncasecmp(x->tok, word, n) == 0;
}

static const char *
show(const lexer *x, char *buf, size_t n)
{
	size_t len = x->len < n - 1 ? x->len : n - 1, i;

	for (i = 0; i < len; i++)
		buf[i] = isprint((unsigned char)x->tok[i]) ? x->tok[i] : '?';
	buf[len] = '\0';
	return buf;
}

static int
expect_number(bvh *b, lexer *x, double *v, const char *what)
{
	char buf[40];

	if (!next(x))
		return fail(b, x->line, "unexpected end of file in %s", what);
	if (parse_double_span(x->tok, x->len, v) < 0)
		return fail(b, x->tokline, "'%s' is not a number in %s", show(x, buf, sizeof buf), what);
	return 0;
}

static int
parse_offset(bvh *b, lexer *x, double off[3])
{
	char buf[40];
	int i;

	if (!next(x))
		return fail(b, x->line, "unexpected end of file, expected OFFSET");
	if (!is(x, "OFFSET"))
		return fail(b, x->tokline, "expected OFFSET, found '%s'", show(x, buf, sizeof buf));
	for (i = 0; i < 3; i++)
		if (expect_number(b, x, &off[i], "OFFSET") < 0)
			return -1;
	return 0;
}

static const char *const channel_names[] = { "Xposition", "Yposition", "Zposition",
	"Xrotation", "Yrotation", "Zrotation" };

const char *
bvh_channel_name(int ch)
{
	return ch >= 0 && ch < 6 ? channel_names[ch] : NULL;
}

int
bvh_channel_parse(const char *name)
{
	int k;

	for (k = 0; k < 6; k++)
		if (strcmp(name, channel_names[k]) == 0)
			return k;
	return -1;
}

static int
parse_channels(bvh *b, lexer *x, bvh_joint *j)
{
	char buf[40];
	double v;
	int i, k;

	if (!next(x))
		return fail(b, x->line, "unexpected end of file, expected CHANNELS");
	if (!is(x, "CHANNELS"))
		return fail(b, x->tokline, "expected CHANNELS, found '%s'", show(x, buf, sizeof buf));
	if (expect_number(b, x, &v, "CHANNELS") < 0)
		return -1;
	if (v != floor(v) || v < 0 || v > 6)
		return fail(b, x->tokline, "channel count %s is not 0 to 6", show(x, buf, sizeof buf));
	j->nch = (int)v;
	for (i = 0; i < j->nch; i++) {
		if (!next(x))
			return fail(b, x->line, "unexpected end of file in CHANNELS");
		for (k = 0; k < 6 && !is(x, channel_names[k]); k++)
			;
		if (k == 6)
			return fail(b, x->tokline, "unknown channel '%s'", show(x, buf, sizeof buf));
		j->ch[i] = k;
	}
	j->ch0 = b->nch;
	b->nch += j->nch;
	return 0;
}

/* JOINT or ROOT body after its name: { OFFSET CHANNELS (JOINT|End Site)* } */
static int
parse_joint(bvh *b, lexer *x, int parent, int depth)
{
	char buf[40];
	bvh_joint *j;
	int self;

	if (depth > BVH_MAX_DEPTH)
		return fail(b, x->tokline, "hierarchy deeper than %d", BVH_MAX_DEPTH);
	if (b->njoints >= BVH_MAX_JOINTS)
		return fail(b, x->tokline, "more than %d joints", BVH_MAX_JOINTS);
	self = b->njoints++;
	j = &b->j[self];
	memset(j, 0, sizeof *j);
	j->parent = parent;
	j->line = x->tokline;
	if (!next(x))
		return fail(b, x->line, "unexpected end of file, expected a joint name");
	if (x->len > BVH_MAX_NAME)
		return fail(b, x->tokline, "joint name longer than %d bytes", BVH_MAX_NAME);
	memcpy(j->name, x->tok, x->len);
	j->name[x->len] = '\0';
	if (!next(x) || !is(x, "{"))
		return fail(b, x->tokline, "expected '{' after joint '%s'", j->name);
	if (parse_offset(b, x, j->offset) < 0 || parse_channels(b, x, j) < 0)
		return -1;
	for (;;) {
		if (!next(x))
			return fail(b, x->line, "unexpected end of file in joint '%s'", b->j[self].name);
		if (is(x, "}"))
			return 0;
		if (is(x, "JOINT")) {
			if (parse_joint(b, x, self, depth + 1) < 0)
				return -1;
		} else if (is(x, "End")) {
			bvh_site *st;

			if (b->nsites >= BVH_MAX_JOINTS)
				return fail(b, x->tokline, "more than %d end sites", BVH_MAX_JOINTS);
			st = &b->site[b->nsites++];
			st->parent = self;
			if (!next(x) || !is(x, "Site"))
				return fail(b, x->tokline, "expected 'Site' after 'End'");
			if (!next(x) || !is(x, "{"))
				return fail(b, x->tokline, "expected '{' after 'End Site'");
			if (parse_offset(b, x, st->offset) < 0)
				return -1;
			if (!next(x) || !is(x, "}"))
				return fail(b, x->tokline, "expected '}' after End Site OFFSET");
		} else {
			return fail(b, x->tokline, "expected JOINT, End Site or '}', found '%s'",
			    show(x, buf, sizeof buf));
		}
	}
}

static int
parse_motion(bvh *b, lexer *x)
{
	char buf[40];
	double v;

	if (!next(x) || !is(x, "MOTION"))
		return fail(b, x->tokline, "expected MOTION after the hierarchy");
	if (!next(x) || !is(x, "Frames:"))
		return fail(b, x->tokline, "expected 'Frames:'");
	b->frames_line = x->tokline;
	if (expect_number(b, x, &v, "Frames:") < 0)
		return -1;
	if (v != floor(v) || v < 0 || v > 1e12)
		return fail(b, x->tokline, "bad frame count '%s'", show(x, buf, sizeof buf));
	b->declared = (long)v;
	if (!next(x) || !is(x, "Frame"))
		return fail(b, x->tokline, "expected 'Frame Time:'");
	if (!next(x) || !is(x, "Time:"))
		return fail(b, x->tokline, "expected 'Frame Time:'");
	if (expect_number(b, x, &b->frame_time, "Frame Time:") < 0)
		return -1;
	if (!(b->frame_time > 0 && b->frame_time < 3600))
		return fail(b, x->tokline, "frame time %s is not positive", show(x, buf, sizeof buf));
	/* The rest of the "Frame Time" line must be empty. */
	skip_space(x, 1);
	if (x->p < x->end && *x->p != '\n' && *x->p != '\r')
		return fail(b, x->line, "unexpected text after 'Frame Time:'");
	for (;;) {
		double *row;
		int k = 0;
		long line;

		skip_space(x, 0);
		if (x->p >= x->end)
			break;
		line = x->line;
		if (b->nframes == b->cap) {
			long ncap = b->cap ? b->cap * 2 : 256;
			double *nd;

			if (b->nch > 0 && (size_t)ncap > ((size_t)-1 / sizeof(double)) / (size_t)b->nch)
				return fail(b, line, "too many frames");
			nd = realloc(b->data, (size_t)ncap * (size_t)(b->nch ? b->nch : 1) * sizeof *nd);
			if (nd == NULL)
				return fail(b, line, "out of memory");
			b->data = nd;
			b->cap = ncap;
		}
		row = b->data + (size_t)b->nframes * (size_t)b->nch;
		for (;;) {
			skip_space(x, 1);
			if (x->p >= x->end || *x->p == '\n' || *x->p == '\r')
				break;
			x->tok = x->p;
			while (x->p < x->end && !isspace((unsigned char)*x->p))
				x->p++;
			x->len = (size_t)(x->p - x->tok);
			if (k >= b->nch)
				return fail(b, line, "frame %ld has more than %d values", b->nframes, b->nch);
			if (parse_double_span(x->tok, x->len, &row[k]) < 0)
				return fail(b, line, "'%s' is not a number", show(x, buf, sizeof buf));
			k++;
		}
		if (k != b->nch)
			return fail(b, line, "frame %ld has %d values, expected %d", b->nframes, k, b->nch);
		b->nframes++;
	}
	return 0;
}

void
bvh_init(bvh *b)
{
	memset(b, 0, sizeof *b);
}

void
bvh_free(bvh *b)
{
	free(b->j);
	free(b->site);
	free(b->data);
	bvh_init(b);
}

int
bvh_parse(bvh *b, const char *data, size_t len)
{
	lexer x = { data, data + len, 1, NULL, 0, 1 };

	b->j = calloc(BVH_MAX_JOINTS, sizeof *b->j);
	b->site = calloc(BVH_MAX_JOINTS, sizeof *b->site);
	if (b->j == NULL || b->site == NULL)
		return fail(b, 0, "out of memory");
	if (!next(&x))
		return fail(b, 1, "empty file");
	if (!is(&x, "HIERARCHY"))
		return fail(b, x.tokline, "not a BVH file (no HIERARCHY)");
	if (!next(&x) || !is(&x, "ROOT"))
		return fail(b, x.tokline, "expected ROOT after HIERARCHY");
	if (parse_joint(b, &x, -1, 0) < 0)
		return -1;
	return parse_motion(b, &x);
}

int
bvh_find(const bvh *b, const char *want)
{
	char norm[BVH_MAX_NAME + 1];
	int i;

	for (i = 0; i < b->njoints; i++) {
		const char *s = strrchr(b->j[i].name, ':');
		size_t k = 0;

		for (s = s ? s + 1 : b->j[i].name; *s && k < sizeof norm - 1; s++)
			if (isalnum((unsigned char)*s))
				norm[k++] = (char)tolower((unsigned char)*s);
		norm[k] = '\0';
		if (strcmp(norm, want) == 0)
			return i;
	}
	return -1;
}

void
bvh_joint_local(const int *ch, int nch, const double *vals, const double offset[3],
    double t[3], double r[3][3])
{
	double m[3][3], tmp[3][3];
	int c;

	memcpy(t, offset, 3 * sizeof *t);
	memset(r, 0, 9 * sizeof(double));
	r[0][0] = r[1][1] = r[2][2] = 1;
	for (c = 0; c < nch; c++) {
		if (ch[c] <= BVH_ZPOS) {
			t[ch[c]] = vals[c];
		} else {
			mat3_axis_rotation(m, ch[c] - BVH_XROT, vals[c]);
			mat3_mul(tmp, (const double (*)[3])r, (const double (*)[3])m);
			memcpy(r, tmp, sizeof tmp);
		}
	}
}

void
bvh_place(const double ppos[3], const double prot[3][3], const double t[3], double pos[3])
{
	int k;

	for (k = 0; k < 3; k++)
		pos[k] = ppos[k] + prot[k][0] * t[0] + prot[k][1] * t[1] + prot[k][2] * t[2];
}

void
bvh_pose(const bvh *b, long frame, double (*pos)[3], double (*rot)[3][3])
{
	const double *row = b->data + (size_t)frame * (size_t)b->nch;
	int i;

	for (i = 0; i < b->njoints; i++) {
		const bvh_joint *j = &b->j[i];
		double t[3], r[3][3];

		bvh_joint_local(j->ch, j->nch, row + j->ch0, j->offset, t, r);
		if (j->parent < 0) {
			memcpy(pos[i], t, sizeof t);
			memcpy(rot[i], r, sizeof r);
		} else {
			const double (*pr)[3] = rot[j->parent];

			bvh_place(pos[j->parent], pr, t, pos[i]);
			mat3_mul(rot[i], pr, (const double (*)[3])r);
		}
	}
}

void
bvh_site_pos(const bvh *b, int s, const double (*pos)[3], const double (*rot)[3][3], double out[3])
{
	const bvh_site *st = &b->site[s];

	bvh_place(pos[st->parent], rot[st->parent], st->offset, out);
}
