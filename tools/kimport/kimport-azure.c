/* SPDX-License-Identifier: MIT */
/*
 * kimport-azure.c - the JSON that the Azure Kinect offline processor
 * (k4abt) writes: {"frames": [{"bodies": [{"body_id", "joint_positions",
 * "confidence_level"}], "timestamp_usec"}], "joint_names": [...]}.
 * Unknown keys are skipped; keys may come in any order.
 */
#include <config.h>

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "kimport.h"

#define AZ_JOINTS 32
#define MAX_DEPTH 64

/* Default k4abt joint order, for files without "joint_names". */
static const char *const az_default[AZ_JOINTS] = {
	"pelvis", "spinenavel", "spinechest", "neck", "clavicleleft", "shoulderleft",
	"elbowleft", "wristleft", "handleft", "handtipleft", "thumbleft", "clavicleright",
	"shoulderright", "elbowright", "wristright", "handright", "handtipright",
	"thumbright", "hipleft", "kneeleft", "ankleleft", "footleft", "hipright",
	"kneeright", "ankleright", "footright", "head", "nose", "eyeleft", "earleft",
	"eyeright", "earright"
};

static const char *const az_want[KSK_NITE_JOINTS] = {
	"head", "neck", "shoulderleft", "shoulderright", "elbowleft", "elbowright",
	"handleft", "handright", "spinenavel", "hipleft", "hipright", "kneeleft",
	"kneeright", "footleft", "footright"
};

enum { T_EOF, T_LBRACE, T_RBRACE, T_LBRACK, T_RBRACK, T_COLON, T_COMMA, T_STRING,
	T_NUMBER, T_WORD, T_BAD };

typedef struct json {
	const char *p, *end;
	long line;
	int tok;
	long tokline;
	const char *s;          /* string contents (raw, escapes kept) or number text */
	size_t len;
	double num;
	kimp_motion *m;
} json;

typedef struct raw {
	uint64_t id;
	int64_t src, time;
	long line;              /* where the body starts */
	int nj, nc;
	float p[AZ_JOINTS][3];
	float c[AZ_JOINTS];
} raw;

typedef struct state {
	raw *r;
	size_t n, cap;
	int names;                      /* joint_names seen */
	char name[AZ_JOINTS][KSK_MAX_NAME + 1];
	int nnames;
	int64_t frames;
} state;

static int
lex(json *j)
{
	char c;

	for (;;) {
		if (j->p >= j->end) {
			j->tok = T_EOF;
			j->tokline = j->line;
			return T_EOF;
		}
		c = *j->p;
		if (c == '\n') {
			j->line++;
			j->p++;
		} else if (c == '\r') {
			j->p++;
			if (j->p >= j->end || *j->p != '\n')
				j->line++;
		} else if (c == ' ' || c == '\t') {
			j->p++;
		} else {
			break;
		}
	}
	j->tokline = j->line;
	c = *j->p;
	switch (c) {
	case '{': j->p++; return j->tok = T_LBRACE;
	case '}': j->p++; return j->tok = T_RBRACE;
	case '[': j->p++; return j->tok = T_LBRACK;
	case ']': j->p++; return j->tok = T_RBRACK;
	case ':': j->p++; return j->tok = T_COLON;
	case ',': j->p++; return j->tok = T_COMMA;
	case '"':
		j->s = ++j->p;
		while (j->p < j->end && *j->p != '"') {
			if (*j->p == '\n' || *j->p == '\r')
				return j->tok = T_BAD;
			if (*j->p == '\\' && j->p + 1 < j->end)
				j->p++;
			j->p++;
		}
		if (j->p >= j->end)
			return j->tok = T_BAD;
		j->len = (size_t)(j->p - j->s);
		j->p++;
		return j->tok = T_STRING;
	}
	if (c == '-' || isdigit((unsigned char)c)) {
		j->s = j->p;
		while (j->p < j->end && (isalnum((unsigned char)*j->p) || *j->p == '.' ||
		    *j->p == '-' || *j->p == '+'))
			j->p++;
		j->len = (size_t)(j->p - j->s);
		if (kimp_number(j->s, j->len, &j->num) < 0)
			return j->tok = T_BAD;
		return j->tok = T_NUMBER;
	}
	if (isalpha((unsigned char)c)) {
		j->s = j->p;
		while (j->p < j->end && isalpha((unsigned char)*j->p))
			j->p++;
		j->len = (size_t)(j->p - j->s);
		if ((j->len == 4 && (!memcmp(j->s, "true", 4) || !memcmp(j->s, "null", 4))) ||
		    (j->len == 5 && !memcmp(j->s, "false", 5)))
			return j->tok = T_WORD;
	}
	return j->tok = T_BAD;
}

static int
bad(json *j, const char *what)
{
	if (j->tok == T_EOF)
		return kimp_fail(j->m, j->tokline, "unexpected end of file, expected %s", what);
	return kimp_fail(j->m, j->tokline, "expected %s", what);
}

static int
expect(json *j, int tok, const char *what)
{
	if (lex(j) != tok)
		return bad(j, what);
	return 0;
}

/* Skips the value whose first token has just been read. */
static int
skip_value(json *j)
{
	int depth = 0;

	for (;;) {
		switch (j->tok) {
		case T_LBRACE: case T_LBRACK:
			if (++depth > MAX_DEPTH)
				return kimp_fail(j->m, j->tokline, "nested deeper than %d", MAX_DEPTH);
			break;
		case T_RBRACE: case T_RBRACK:
			if (--depth < 0)
				return bad(j, "a value");
			break;
		case T_STRING: case T_NUMBER: case T_WORD: case T_COLON: case T_COMMA:
			break;
		default:
			return bad(j, "a value");
		}
		if (depth == 0)
			return 0;
		lex(j);
	}
}

static int
is_key(const json *j, const char *k)
{
	return j->len == strlen(k) && memcmp(j->s, k, j->len) == 0;
}

/*
 * Iterates over an object: call with the '{' read; each call reads one key
 * and its ':' and returns 1 (the value's first token then read), or 0 at
 * '}', or -1.
 */
static int
object_next(json *j, int *first)
{
	if (!*first) {
		lex(j);
		if (j->tok == T_RBRACE)
			return 0;
		if (j->tok != T_COMMA)
			return bad(j, "',' or '}'");
	}
	lex(j);
	if (*first && j->tok == T_RBRACE)
		return 0;
	*first = 0;
	if (j->tok != T_STRING)
		return bad(j, "a key");
	{
		const char *ks = j->s;
		size_t kl = j->len;

		if (expect(j, T_COLON, "':'") < 0)
			return -1;
		lex(j);
		j->s = ks;      /* is_key() looks at the key; the value's text is re-read */
		j->len = kl;
	}
	return 1;
}

/* Like object_next() for arrays: 1 with the element's first token read. */
static int
array_next(json *j, int *first)
{
	lex(j);
	if (j->tok == T_RBRACK && *first)
		return 0;
	if (!*first) {
		if (j->tok == T_RBRACK)
			return 0;
		if (j->tok != T_COMMA)
			return bad(j, "',' or ']'");
		lex(j);
	}
	*first = 0;
	return 1;
}

/* The value token's own text after object_next() swapped in the key. */
static int
value_number(json *j, double *v)
{
	if (j->tok != T_NUMBER)
		return bad(j, "a number");
	*v = j->num;
	return 0;
}

static int
parse_positions(json *j, raw *r)
{
	int first = 1, rc;

	if (j->tok != T_LBRACK)
		return bad(j, "'[' for joint_positions");
	r->nj = 0;
	while ((rc = array_next(j, &first)) == 1) {
		int k;

		if (r->nj >= AZ_JOINTS)
			return kimp_fail(j->m, j->tokline, "more than %d joints", AZ_JOINTS);
		if (j->tok != T_LBRACK)
			return bad(j, "'[' for a joint position");
		for (k = 0; k < 3; k++) {
			if (k > 0 && expect(j, T_COMMA, "',' in a joint position") < 0)
				return -1;
			if (lex(j) != T_NUMBER)
				return bad(j, "a number in a joint position");
			if (!(fabs(j->num) < 1e9))
				return kimp_fail(j->m, j->tokline, "joint position out of range");
			r->p[r->nj][k] = (float)j->num;
		}
		if (expect(j, T_RBRACK, "']' after 3 coordinates") < 0)
			return -1;
		r->nj++;
	}
	return rc;
}

static int
parse_conf(json *j, raw *r)
{
	int first = 1, rc;

	if (j->tok != T_LBRACK)
		return bad(j, "'[' for confidence_level");
	r->nc = 0;
	while ((rc = array_next(j, &first)) == 1) {
		if (r->nc >= AZ_JOINTS)
			return kimp_fail(j->m, j->tokline, "more than %d confidences", AZ_JOINTS);
		if (j->tok != T_NUMBER || j->num < 0)
			return bad(j, "a confidence level");
		r->c[r->nc++] = (float)(fmin(j->num, 2) / 2);
	}
	return rc;
}

static int
parse_body(json *j, state *st, int64_t frame)
{
	int first = 1, rc, seen_pos = 0;
	raw *r;
	double v = 0;

	if (j->tok != T_LBRACE)
		return bad(j, "'{' for a body");
	if (st->n == st->cap) {
		size_t ncap = st->cap ? st->cap * 2 : 256;
		raw *nr;

		if (ncap > SIZE_MAX / sizeof *nr || (nr = realloc(st->r, ncap * sizeof *nr)) == NULL)
			return kimp_fail(j->m, j->tokline, "out of memory");
		st->r = nr;
		st->cap = ncap;
	}
	r = &st->r[st->n];
	memset(r, 0, sizeof *r);
	r->src = frame;
	r->line = j->tokline;
	while ((rc = object_next(j, &first)) == 1) {
		if (is_key(j, "body_id")) {
			if (value_number(j, &v) < 0)
				return -1;
			if (v < 0 || v > 1e15 || v != floor(v))
				return kimp_fail(j->m, j->tokline, "body_id is not a whole number");
			r->id = (uint64_t)v;
		} else if (is_key(j, "joint_positions")) {
			if (parse_positions(j, r) < 0)
				return -1;
			seen_pos = 1;
		} else if (is_key(j, "confidence_level")) {
			if (parse_conf(j, r) < 0)
				return -1;
		} else if (skip_value(j) < 0) {
			return -1;
		}
	}
	if (rc < 0)
		return -1;
	if (!seen_pos)
		return kimp_fail(j->m, j->tokline, "body without joint_positions");
	if (r->nc != 0 && r->nc != r->nj)
		return kimp_fail(j->m, j->tokline, "%d confidences for %d joints", r->nc, r->nj);
	st->n++;
	return 0;
}

static int
parse_frame(json *j, state *st)
{
	int first = 1, rc, seen_time = 0;
	size_t b0 = st->n, i;
	double t = 0;

	if (j->tok != T_LBRACE)
		return bad(j, "'{' for a frame");
	while ((rc = object_next(j, &first)) == 1) {
		if (is_key(j, "bodies")) {
			int f2 = 1, r2;

			if (j->tok != T_LBRACK)
				return bad(j, "'[' for bodies");
			while ((r2 = array_next(j, &f2)) == 1)
				if (parse_body(j, st, st->frames) < 0)
					return -1;
			if (r2 < 0)
				return -1;
		} else if (is_key(j, "timestamp_usec")) {
			if (value_number(j, &t) < 0)
				return -1;
			if (!(fabs(t) < 9e18))
				return kimp_fail(j->m, j->tokline, "timestamp_usec out of range");
			seen_time = 1;
		} else if (skip_value(j) < 0) {
			return -1;
		}
	}
	if (rc < 0)
		return -1;
	if (!seen_time)
		return kimp_fail(j->m, j->tokline, "frame %lld has no timestamp_usec",
		    (long long)st->frames);
	for (i = b0; i < st->n; i++)
		st->r[i].time = llround(t);
	st->frames++;
	return 0;
}

static int
parse_names(json *j, state *st)
{
	int first = 1, rc;

	if (j->tok != T_LBRACK)
		return bad(j, "'[' for joint_names");
	st->nnames = 0;
	while ((rc = array_next(j, &first)) == 1) {
		if (j->tok != T_STRING)
			return bad(j, "a joint name");
		if (st->nnames >= AZ_JOINTS)
			return kimp_fail(j->m, j->tokline, "more than %d joint names", AZ_JOINTS);
		kimp_normalize(j->s, j->len, st->name[st->nnames], sizeof st->name[0]);
		st->nnames++;
	}
	st->names = 1;
	return rc;
}

int
kimp_parse_azure_json(kimp_motion *m, const char *data, size_t len, const kimp_opts *o)
{
	json j = { data, data + len, 1, 0, 1, NULL, 0, 0, m };
	int first = 1, rc, idx[KSK_NITE_JOINTS], i, k;
	state st;
	size_t n;

	memset(&st, 0, sizeof st);
	m->space = KSK_SPACE_CAMERA;
	m->unit = o != NULL && o->unit > 0 ? o->unit : 1;
	m->rate = o != NULL && o->rate > 0 ? o->rate : 0;
	rc = -1;
	if (expect(&j, T_LBRACE, "'{' at the start") < 0)
		goto out;
	while ((k = object_next(&j, &first)) == 1) {
		if (is_key(&j, "frames")) {
			int f2 = 1, r2;

			if (j.tok != T_LBRACK) {
				bad(&j, "'[' for frames");
				goto out;
			}
			while ((r2 = array_next(&j, &f2)) == 1)
				if (parse_frame(&j, &st) < 0)
					goto out;
			if (r2 < 0)
				goto out;
		} else if (is_key(&j, "joint_names")) {
			if (parse_names(&j, &st) < 0)
				goto out;
		} else if (skip_value(&j) < 0) {
			goto out;
		}
	}
	if (k < 0)
		goto out;
	if (lex(&j) != T_EOF) {
		kimp_fail(m, j.tokline, "text after the end of the JSON value");
		goto out;
	}
	for (i = 0; i < KSK_NITE_JOINTS; i++) {
		idx[i] = -1;
		for (k = 0; k < (st.names ? st.nnames : AZ_JOINTS) && idx[i] < 0; k++)
			if (strcmp(st.names ? st.name[k] : az_default[k], az_want[i]) == 0)
				idx[i] = k;
		if (idx[i] < 0) {
			kimp_fail(m, 0, "joint_names has no '%s'", az_want[i]);
			goto out;
		}
	}
	for (n = 0; n < st.n; n++) {
		const raw *r = &st.r[n];
		kimp_frame *fr;
		kimp_track *t;

		for (i = 0; i < KSK_NITE_JOINTS; i++)
			if (idx[i] >= r->nj) {
				kimp_fail(m, r->line, "body %llu has %d joints, too few",
				    (unsigned long long)r->id, r->nj);
				goto out;
			}
		if ((t = kimp_track_get(m, r->id)) == NULL || (fr = kimp_frame_add(m, t)) == NULL)
			goto out;
		fr->src = r->src;
		fr->time_us = r->time;
		for (i = 0; i < KSK_NITE_JOINTS; i++) {
			/* k4abt: +X right, +Y down, +Z forward -> +Y up, a turn about Z. */
			fr->joint[i][0] = (float)(-r->p[idx[i]][0] * m->unit);
			fr->joint[i][1] = (float)(-r->p[idx[i]][1] * m->unit);
			fr->joint[i][2] = (float)(r->p[idx[i]][2] * m->unit);
			fr->conf[i] = r->nc ? r->c[idx[i]] : 1;
		}
	}
	m->nsrc = st.frames;
	rc = 0;
out:
	free(st.r);
	return rc;
}
