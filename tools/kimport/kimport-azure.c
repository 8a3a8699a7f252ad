/* SPDX-License-Identifier: MIT */
/*
 * kimport-azure.c - the JSON that the Azure Kinect offline processor
 * (k4abt) writes: {"frames": [{"bodies": [{"body_id", "joint_positions",
 * "confidence_level"}], "timestamp_usec"}], "joint_names": [...]}.
 * Unknown keys are skipped; keys may come in any order.
 *
 * The JSON itself is read by yajl (libyajl-dev), a streaming parser: the
 * offline processor's files grow by about 1.5 KB per body and frame, and a
 * parser that builds a tree holds all of it at once.  Peak memory reading
 * a generated 57 MiB file (20 000 frames of 2 bodies) after loading it
 * into memory, as kimport does: the file alone 58.1 MiB; with yajl
 * 58.1 MiB; jansson 437.8 MiB; json-c 760.5 MiB (GNU time's maximum RSS,
 * Debian 12: yajl 2.1.0, jansson 2.14, json-c 0.16).  kimport as a whole
 * on that file: 89.7 MiB, as with the hand-written parser yajl replaced.
 */
#include <config.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <yajl/yajl_parse.h>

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

/*
 * yajl calls back once per token; where in the document the token is
 * tells what it means.  IN[] is the stack of the containers open, WANT
 * what the value after the last key is, SKIP the depth inside a value
 * that is not ours (skipped whole).
 */
enum { C_TOP, C_FRAMES, C_FRAME, C_BODIES, C_BODY, C_POSITIONS, C_POS, C_CONF, C_NAMES };
enum { W_NONE, W_SKIP, W_FRAMES, W_NAMES, W_BODIES, W_TIME, W_ID, W_POS, W_CONF };

static const char *const in_what[] = {
	"the top object", "frames", "a frame", "bodies", "a body", "joint_positions",
	"a joint position", "confidence_level", "joint_names"
};

typedef struct az {
	kimp_motion *m;
	state *st;
	yajl_handle h;
	const char *data;
	size_t len;
	size_t lpos;            /* lines counted up to here */
	long line;
	int depth, skip, want, started;
	int in[MAX_DEPTH + 1];
	int ncoord;             /* coordinates in the position being read */
	int seen_time, seen_pos;
	size_t frame_b0;        /* first body of the frame being read */
	double time;
} az;

/* The line of byte END (CR, LF and CRLF end lines); END never goes back. */
static long
line_at(az *a, size_t end)
{
	for (; a->lpos < end; a->lpos++) {
		char c = a->data[a->lpos];

		if (c == '\n' || (c == '\r' && (a->lpos + 1 == a->len || a->data[a->lpos + 1] != '\n')))
			a->line++;
	}
	return a->line;
}

/* The line of the token yajl has just read. */
static long
line_now(az *a)
{
	return line_at(a, yajl_get_bytes_consumed(a->h));
}

/* Fails at the current token; returns 0 so that yajl stops. */
static int
fail(az *a, const char *fmt, const char *arg)
{
	kimp_fail(a->m, line_now(a), fmt, arg);
	return 0;
}

static int
cur(const az *a)
{
	return a->depth > 0 ? a->in[a->depth] : -1;
}

/* Before any value: what it is for, and whether it may be a container. */
static int
value_ok(az *a, const char *kind)
{
	if (!a->started) {
		a->started = 1;
		if (strcmp(kind, "{") != 0)
			return fail(a, "expected '{' at the start", NULL);
	}
	return 1;
}

static int
open_container(az *a, int c)
{
	if (a->depth >= MAX_DEPTH)
		return fail(a, "nested deeper than 64", NULL);
	a->in[++a->depth] = c;
	a->want = W_NONE;
	return 1;
}

/* A scalar in a place that wants a container, or the reverse. */
static int
misplaced(az *a)
{
	switch (a->want) {
	case W_FRAMES: return fail(a, "expected '[' for frames", NULL);
	case W_NAMES: return fail(a, "expected '[' for joint_names", NULL);
	case W_BODIES: return fail(a, "expected '[' for bodies", NULL);
	case W_POS: return fail(a, "expected '[' for joint_positions", NULL);
	case W_CONF: return fail(a, "expected '[' for confidence_level", NULL);
	case W_TIME: case W_ID: return fail(a, "expected a number", NULL);
	}
	switch (cur(a)) {
	case C_FRAMES: return fail(a, "expected '{' for a frame", NULL);
	case C_BODIES: return fail(a, "expected '{' for a body", NULL);
	case C_POSITIONS: return fail(a, "expected '[' for a joint position", NULL);
	case C_POS: return fail(a, "expected a number in a joint position", NULL);
	case C_CONF: return fail(a, "expected a confidence level", NULL);
	case C_NAMES: return fail(a, "expected a joint name", NULL);
	}
	return fail(a, "unexpected value", NULL);
}

/* A value after a key we ignore, or inside one: 1 if it is skipped. */
static int
skipping(az *a, int opens, int closes)
{
	if (a->skip > 0) {
		a->skip += opens - closes;
		return 1;
	}
	if (a->want == W_SKIP) {
		a->skip = opens;
		a->want = W_NONE;
		return 1;
	}
	return 0;
}

static int
scalar(az *a)
{
	if (!value_ok(a, "scalar"))
		return 0;
	if (skipping(a, 0, 0))
		return 1;
	return misplaced(a);
}

static int
cb_null(void *ctx)
{
	return scalar(ctx);
}

static int
cb_bool(void *ctx, int b)
{
	return scalar(ctx);
}

static int
cb_number(void *ctx, const char *s, size_t len)
{
	az *a = ctx;
	double v;

	if (!value_ok(a, "scalar"))
		return 0;
	if (skipping(a, 0, 0))
		return 1;
	if (kimp_number(s, len, &v) < 0)
		return fail(a, "number out of range", NULL);
	if (a->want == W_TIME) {
		if (!(fabs(v) < 9e18))
			return fail(a, "timestamp_usec out of range", NULL);
		a->time = v;
		a->seen_time = 1;
	} else if (a->want == W_ID) {
		if (v < 0 || v > 1e15 || v != floor(v))
			return fail(a, "body_id is not a whole number", NULL);
		a->st->r[a->st->n].id = (uint64_t)v;
	} else if (a->want == W_NONE && cur(a) == C_POS) {
		raw *r = &a->st->r[a->st->n];

		if (a->ncoord >= 3)
			return fail(a, "expected ']' after 3 coordinates", NULL);
		if (!(fabs(v) < 1e9))
			return fail(a, "joint position out of range", NULL);
		r->p[r->nj][a->ncoord++] = (float)v;
		return 1;
	} else if (a->want == W_NONE && cur(a) == C_CONF) {
		raw *r = &a->st->r[a->st->n];

		if (r->nc >= AZ_JOINTS)
			return fail(a, "more than 32 confidences", NULL);
		if (v < 0)
			return fail(a, "expected a confidence level", NULL);
		r->c[r->nc++] = (float)(fmin(v, 2) / 2);
		return 1;
	} else {
		return misplaced(a);
	}
	a->want = W_NONE;
	return 1;
}

static int
cb_string(void *ctx, const unsigned char *s, size_t len)
{
	az *a = ctx;
	state *st = a->st;

	if (!value_ok(a, "scalar"))
		return 0;
	if (skipping(a, 0, 0))
		return 1;
	if (a->want != W_NONE || cur(a) != C_NAMES)
		return misplaced(a);
	if (st->nnames >= AZ_JOINTS)
		return fail(a, "more than 32 joint names", NULL);
	kimp_normalize((const char *)s, len, st->name[st->nnames], sizeof st->name[0]);
	st->nnames++;
	return 1;
}

static int
cb_start_map(void *ctx)
{
	az *a = ctx;
	state *st = a->st;

	if (!value_ok(a, "{"))
		return 0;
	if (skipping(a, 1, 0))
		return 1;
	if (a->depth == 0)
		return open_container(a, C_TOP);
	if (a->want == W_NONE && cur(a) == C_FRAMES) {
		a->seen_time = 0;
		a->frame_b0 = st->n;
		return open_container(a, C_FRAME);
	}
	if (a->want == W_NONE && cur(a) == C_BODIES) {
		raw *r;

		if (st->n == st->cap) {
			size_t ncap = st->cap ? st->cap * 2 : 256;
			raw *nr;

			if (ncap > SIZE_MAX / sizeof *nr || (nr = realloc(st->r, ncap * sizeof *nr)) == NULL)
				return fail(a, "out of memory", NULL);
			st->r = nr;
			st->cap = ncap;
		}
		r = &st->r[st->n];
		memset(r, 0, sizeof *r);
		r->src = st->frames;
		r->line = line_now(a);
		a->seen_pos = 0;
		return open_container(a, C_BODY);
	}
	return misplaced(a);
}

static int
cb_map_key(void *ctx, const unsigned char *k, size_t len)
{
	az *a = ctx;
	static const struct { int in; const char *key; int want; } keys[] = {
		{ C_TOP, "frames", W_FRAMES }, { C_TOP, "joint_names", W_NAMES },
		{ C_FRAME, "bodies", W_BODIES }, { C_FRAME, "timestamp_usec", W_TIME },
		{ C_BODY, "body_id", W_ID }, { C_BODY, "joint_positions", W_POS },
		{ C_BODY, "confidence_level", W_CONF }
	};
	size_t i;

	if (a->skip > 0)
		return 1;
	a->want = W_SKIP;
	for (i = 0; i < sizeof keys / sizeof keys[0]; i++)
		if (keys[i].in == cur(a) && strlen(keys[i].key) == len && memcmp(keys[i].key, k, len) == 0)
			a->want = keys[i].want;
	return 1;
}

static int
cb_end_map(void *ctx)
{
	az *a = ctx;
	state *st = a->st;
	size_t i;

	if (skipping(a, 0, 1))
		return 1;
	if (cur(a) == C_FRAME) {
		if (!a->seen_time) {
			char buf[32];

			snprintf(buf, sizeof buf, "%lld", (long long)st->frames);
			return fail(a, "frame %s has no timestamp_usec", buf);
		}
		for (i = a->frame_b0; i < st->n; i++)
			st->r[i].time = llround(a->time);
		st->frames++;
	} else if (cur(a) == C_BODY) {
		raw *r = &st->r[st->n];

		if (!a->seen_pos)
			return fail(a, "body without joint_positions", NULL);
		if (r->nc != 0 && r->nc != r->nj) {
			kimp_fail(a->m, line_now(a), "%d confidences for %d joints", r->nc, r->nj);
			return 0;
		}
		st->n++;
	}
	a->depth--;
	return 1;
}

static int
cb_start_array(void *ctx)
{
	az *a = ctx;
	raw *r;

	if (!value_ok(a, "["))
		return 0;
	if (skipping(a, 1, 0))
		return 1;
	switch (a->want) {
	case W_FRAMES: return open_container(a, C_FRAMES);
	case W_NAMES:
		a->st->nnames = 0;
		a->st->names = 1;
		return open_container(a, C_NAMES);
	case W_BODIES: return open_container(a, C_BODIES);
	case W_POS:
		a->st->r[a->st->n].nj = 0;
		a->seen_pos = 1;
		return open_container(a, C_POSITIONS);
	case W_CONF:
		a->st->r[a->st->n].nc = 0;
		return open_container(a, C_CONF);
	case W_NONE:
		if (cur(a) != C_POSITIONS)
			break;
		r = &a->st->r[a->st->n];
		if (r->nj >= AZ_JOINTS)
			return fail(a, "more than 32 joints", NULL);
		a->ncoord = 0;
		return open_container(a, C_POS);
	}
	return misplaced(a);
}

static int
cb_end_array(void *ctx)
{
	az *a = ctx;

	if (skipping(a, 0, 1))
		return 1;
	if (cur(a) == C_POS) {
		if (a->ncoord != 3)
			return fail(a, "expected a number in a joint position", NULL);
		a->st->r[a->st->n].nj++;
	}
	a->depth--;
	return 1;
}

static const yajl_callbacks callbacks = {
	cb_null, cb_bool, NULL, NULL, cb_number, cb_string,
	cb_start_map, cb_map_key, cb_end_map, cb_start_array, cb_end_array
};

/*
 * Runs yajl over the whole text.  A syntax error is yajl's message (its
 * first line, without the final period) at the line where it stopped,
 * with the place in the document it stopped in.
 */
static int
parse(kimp_motion *m, state *st, const char *data, size_t len)
{
	az a;
	yajl_status s;
	int at_end = 0;

	memset(&a, 0, sizeof a);
	a.m = m;
	a.st = st;
	a.data = data;
	a.len = len;
	a.line = 1;
	if ((a.h = yajl_alloc(&callbacks, NULL, &a)) == NULL)
		return kimp_fail(m, 0, "out of memory");
	s = yajl_parse(a.h, (const unsigned char *)data, len);
	if (s == yajl_status_ok) {
		s = yajl_complete_parse(a.h);
		at_end = 1;
	}
	if (s == yajl_status_error && m->err[0] == '\0') {
		long line = at_end ? line_at(&a, len) : line_now(&a);
		unsigned char *e = yajl_get_error(a.h, 0, (const unsigned char *)data, len);
		char msg[160];
		size_t n;

		snprintf(msg, sizeof msg, "%s", e != NULL ? (const char *)e : "malformed JSON");
		if (e != NULL)
			yajl_free_error(a.h, e);
		msg[strcspn(msg, "\n")] = '\0';
		n = strlen(msg);
		while (n > 0 && (msg[n - 1] == '.' || msg[n - 1] == ' '))
			msg[--n] = '\0';
		if (a.depth > 0)
			kimp_fail(m, line, "%s (in %s)", msg, in_what[cur(&a)]);
		else
			kimp_fail(m, line, "%s", msg);
	}
	yajl_free(a.h);
	return s == yajl_status_ok && m->err[0] == '\0' ? 0 : -1;
}

int
kimp_parse_azure_json(kimp_motion *m, const char *data, size_t len, const kimp_opts *o)
{
	int rc, idx[KSK_NITE_JOINTS], i, k;
	state st;
	size_t n;

	memset(&st, 0, sizeof st);
	m->space = KSK_SPACE_CAMERA;
	m->unit = o != NULL && o->unit > 0 ? o->unit : 1;
	m->rate = o != NULL && o->rate > 0 ? o->rate : 0;
	rc = -1;
	if (parse(m, &st, data, len) < 0)
		goto out;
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
