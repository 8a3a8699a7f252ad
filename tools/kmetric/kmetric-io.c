/* SPDX-License-Identifier: MIT */
/* kmetric-io.c - kmetric's inputs (streams, weights) and its table */
#include <config.h>

#include <ctype.h>
#include <fnmatch.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ksk.h"
#include "common.h"
#include "kmetric.h"
#include "metrics.h"
#include "nn-model.h"

/* Adds the rule of pattern GLOB (GLEN bytes; matched as is when EXACT)
 * and weight W; FILE and LINE as for km_weights_rule(). */
static int
rule_add(km_weights *ws, const char *glob, size_t glen, double w, int exact,
    const char *file, long line)
{
	if (ws->n == ws->cap) {
		int cap = ws->cap ? ws->cap * 2 : 16;
		km_rule *r;

		if (cap > KSK_MAX_CHANNELS * 4) {
			if (file != NULL)
				tool_line_error(file, line, "more than %d weight rules",
				    KSK_MAX_CHANNELS * 4);
			return -1;
		}
		r = realloc(ws->rule, (size_t)cap * sizeof(*r));
		if (r == NULL) {
			tool_error("out of memory");
			return -1;
		}
		ws->rule = r;
		ws->cap = cap;
	}
	ws->rule[ws->n].glob = malloc(glen + 1);
	if (ws->rule[ws->n].glob == NULL) {
		tool_error("out of memory");
		return -1;
	}
	memcpy(ws->rule[ws->n].glob, glob, glen);
	ws->rule[ws->n].glob[glen] = '\0';
	ws->rule[ws->n].w = w;
	ws->rule[ws->n].exact = exact;
	ws->n++;
	return 0;
}

int
km_weights_rule(km_weights *ws, const char *text, const char *file, long line)
{
	const char *b = text, *e, *eq;
	double w;
	char num[64];
	size_t glen;

	while (isspace((unsigned char)*b))
		b++;
	e = b + strlen(b);
	while (e > b && isspace((unsigned char)e[-1]))
		e--;
	eq = NULL;
	for (const char *p = b; p < e; p++)
		if (*p == '=')
			eq = p;
	if (eq == NULL || eq == b || (size_t)(e - eq - 1) >= sizeof(num) ||
	    e - eq - 1 == 0) {
		if (file != NULL)
			tool_line_error(file, line, "expected GLOB=W");
		return -1;
	}
	memcpy(num, eq + 1, (size_t)(e - eq - 1));
	num[e - eq - 1] = '\0';
	/* The bound of ktrain's loss weights (NN_MAX_LOSS_W): beyond it a
	 * weighted sum of squares in mm^2 could overflow. */
	if (parse_double(num, &w) < 0 || w < 0 || w > 1e6) {
		if (file != NULL)
			tool_line_error(file, line, "weight '%s' is not a number in 0..1e6", num);
		return -1;
	}
	glen = (size_t)(eq - b);
	while (glen > 0 && isspace((unsigned char)b[glen - 1]))
		glen--;
	return rule_add(ws, b, glen, w, 0, file, line);
}

/* Rules from TEXT, one per line; FILE names them in messages. */
static int
rules_from_text(km_weights *ws, const char *text, const char *file)
{
	const char *p = text;
	long line = 0;
	char buf[1024];

	while (*p != '\0') {
		const char *nl = strchr(p, '\n');
		size_t len = nl != NULL ? (size_t)(nl - p) : strlen(p);
		const char *q;

		line++;
		if (len >= sizeof(buf)) {
			tool_line_error(file, line, "line too long");
			return -1;
		}
		memcpy(buf, p, len);
		buf[len] = '\0';
		if (len > 0 && buf[len - 1] == '\r')
			buf[len - 1] = '\0';
		for (q = buf; isspace((unsigned char)*q); q++)
			;
		if (*q != '\0' && *q != '#' && km_weights_rule(ws, buf, file, line) < 0)
			return -1;
		p += len;
		if (*p == '\n')
			p++;
	}
	return 0;
}

int
km_weights_from_file(km_weights *ws, const char *path)
{
	FILE *fp = tool_fopen_in(path);
	char *text = NULL;
	size_t len = 0, cap = 0;
	int c, rc;

	if (fp == NULL)
		return -1;
	while ((c = getc(fp)) != EOF) {
		if (len + 1 >= cap) {
			char *t;

			if (cap >= KSK_MAX_VALUE) {
				tool_frame_error(path, -1, "weights file larger than %u bytes",
				    (unsigned)KSK_MAX_VALUE);
				free(text);
				tool_fclose_in(fp);
				return -1;
			}
			cap = cap ? cap * 2 : 4096;
			t = realloc(text, cap);
			if (t == NULL) {
				tool_error("out of memory");
				free(text);
				tool_fclose_in(fp);
				return -1;
			}
			text = t;
		}
		if (c == '\0')
			c = ' ';
		text[len++] = (char)c;
	}
	if (ferror(fp)) {
		tool_syserror("%s: read error", tool_name(path));
		free(text);
		tool_fclose_in(fp);
		return -1;
	}
	tool_fclose_in(fp);
	if (text == NULL)
		return 0;
	text[len] = '\0';
	rc = rules_from_text(ws, text, path);
	free(text);
	return rc;
}

int
km_weights_from_model(km_weights *ws, const char *path)
{
	nn_model_err err;
	tool_in in;
	float *w;
	int i, rc = 0;

	if (tool_in_open(&in, path, KSK_KIND_MODEL) < 0)
		return -1;
	/* The tensor ktrain trained with, one weight per output channel,
	 * read to the end marker: a model cut short is damaged, and its
	 * weights are not to be trusted either. */
	if (nn_model_read_loss_weights(in.r, &w, &err) < 0) {
		nn_model_error(path, in.r, &err);
		tool_in_close(&in);
		return -1;
	}
	for (i = 0; rc == 0 && i < ksk_header_channels(in.h); i++) {
		const char *name = ksk_header_channel_name(in.h, i);
		rc = rule_add(ws, name, strlen(name), w[i], 1, path, 0);
	}
	free(w);
	tool_in_close(&in);
	return rc;
}

double
km_weight_of(const km_weights *ws, const char *channel)
{
	double w = 1;
	int i;

	for (i = 0; i < ws->n; i++)
		if (ws->rule[i].exact ? strcmp(ws->rule[i].glob, channel) == 0 :
		    fnmatch(ws->rule[i].glob, channel, 0) == 0)
			w = ws->rule[i].w;
	return w;
}

void
km_weights_free(km_weights *ws)
{
	int i;

	for (i = 0; i < ws->n; i++)
		free(ws->rule[i].glob);
	free(ws->rule);
	ws->rule = NULL;
	ws->n = ws->cap = 0;
}

static int
take_grow(km_take *t)
{
	long cap = t->cap ? t->cap * 2 : 1024;
	float *pose;
	int8_t (*contact)[2];
	uint32_t *segment;
	int64_t *index;
	unsigned char *tracked;

	if (cap > KM_MAX_FRAMES)
		cap = KM_MAX_FRAMES;
	if (cap <= t->cap)
		return -1;
	pose = realloc(t->pose, (size_t)cap * t->nj * 3 * sizeof(float));
	if (pose != NULL)
		t->pose = pose;
	contact = realloc(t->contact, (size_t)cap * sizeof(*contact));
	if (contact != NULL)
		t->contact = contact;
	segment = realloc(t->segment, (size_t)cap * sizeof(*segment));
	if (segment != NULL)
		t->segment = segment;
	index = realloc(t->index, (size_t)cap * sizeof(*index));
	if (index != NULL)
		t->index = index;
	tracked = realloc(t->tracked, (size_t)cap);
	if (tracked != NULL)
		t->tracked = tracked;
	if (pose == NULL || contact == NULL || segment == NULL || index == NULL ||
	    tracked == NULL)
		return -2;
	t->cap = cap;
	return 0;
}

int
km_take_load(km_take *t, const char *path)
{
	tool_in in;
	int rc;

	if (tool_in_open(&in, path, KSK_KIND_SKELETON) < 0)
		return -1;
	rc = km_take_read(t, &in);
	tool_in_close(&in);
	return rc;
}

int
km_take_read(km_take *t, tool_in *in)
{
	static ksk_frame f;
	const char *path = in->path;
	int rc, j;

	memset(t, 0, sizeof(*t));
	t->path = path;
	t->nj = ksk_header_joints(in->h);
	t->rate = ksk_header_rate(in->h);
	t->space = ksk_header_space(in->h);
	t->fields = ksk_header_fields(in->h);
	if (t->nj <= 0 || t->nj > KSK_MAX_JOINTS) {
		tool_header_error(path, "no joints");
		return -1;
	}
	if (met_skel_from_header(&t->skel, in->h) < 0) {
		tool_header_error(path, "joint set lacks one of 'torso', 'l_foot', "
		    "'r_foot', 'l_shoulder', 'r_shoulder', 'l_hip', 'r_hip'");
		return -1;
	}
	while ((rc = tool_in_next(in, &f)) == 1) {
		float *p;

		if (t->n == t->cap) {
			int g = take_grow(t);
			if (g == -1) {
				tool_frame_error(path, t->n, "more than %ld frames", KM_MAX_FRAMES);
				rc = -1;
				break;
			}
			if (g < 0) {
				tool_error("out of memory");
				rc = -1;
				break;
			}
		}
		p = t->pose + (size_t)t->n * t->nj * 3;
		for (j = 0; j < t->nj; j++) {
			if (!isfinite(f.view[0].joint[j][0]) || !isfinite(f.view[0].joint[j][1]) ||
			    !isfinite(f.view[0].joint[j][2])) {
				tool_frame_error(path, t->n, "joint '%s' is not finite",
				    ksk_header_joint_name(in->h, j));
				rc = -1;
				break;
			}
			p[3 * j] = f.view[0].joint[j][0];
			p[3 * j + 1] = f.view[0].joint[j][1];
			p[3 * j + 2] = f.view[0].joint[j][2];
		}
		if (rc < 0)
			break;
		if (t->fields & KSK_F_LABELS) {
			t->contact[t->n][0] = f.contact[0];
			t->contact[t->n][1] = f.contact[1];
		} else
			t->contact[t->n][0] = t->contact[t->n][1] = KSK_CONTACT_UNKNOWN;
		t->segment[t->n] = f.segment;
		t->index[t->n] = f.index;
		t->tracked[t->n] = !(t->fields & KSK_F_STATE) ||
		    f.view[0].state == KSK_STATE_TRACKED;
		t->n++;
	}
	if (rc < 0) {
		km_take_free(t);
		return -1;
	}
	return 0;
}

void
km_take_free(km_take *t)
{
	free(t->pose);
	free(t->contact);
	free(t->segment);
	free(t->index);
	free(t->tracked);
	t->pose = NULL;
	t->contact = NULL;
	t->segment = NULL;
	t->index = NULL;
	t->tracked = NULL;
	t->n = t->cap = 0;
}

int
km_same_joints(const km_take *a, const km_take *b)
{
	return a->nj == b->nj && memcmp(&a->skel, &b->skel, sizeof(a->skel)) == 0;
}

double
km_rate(const char *path, double header_rate, double opt)
{
	if (header_rate > 0)
		return header_rate;
	if (opt > 0)
		return opt;
	tool_header_error(path, "no frame rate; give one with --rate");
	return -1;
}

void
km_rate_name(char *buf, size_t size, double hz)
{
	char *p;

	snprintf(buf, size, "%.2f", hz);
	p = buf + strlen(buf) - 1;
	while (p > buf && *p == '0')
		*p-- = '\0';
	if (p > buf && *p == '.')
		*p = '\0';
	for (p = buf; *p != '\0'; p++)
		if (*p == '.')
			*p = 'p';
}

FILE *
km_sink_open(km_sink *s, const char *path, int *refused)
{
	int ost;

	memset(s, 0, sizeof(*s));
	*refused = 0;
	if ((ost = tool_out_create(&s->o, path, 0, 0)) != 0) {
		*refused = ost == EXIT_USAGE;
		return NULL;
	}
	if (path != NULL && strcmp(path, "-") != 0)
		return tool_out_fp(s->o);
	if ((s->mem = open_memstream(&s->buf, &s->len)) == NULL) {
		tool_syserror("cannot buffer the output");
		tool_out_discard(s->o);
		s->o = NULL;
		return NULL;
	}
	return s->mem;
}

int
km_sink_commit(km_sink *s)
{
	int rc = 0;

	if (s->mem != NULL) {
		if (fclose(s->mem) != 0) {
			tool_syserror("cannot buffer the output");
			rc = -1;
		} else if (s->len > 0 && fwrite(s->buf, 1, s->len, tool_out_fp(s->o)) != s->len)
			rc = -1;        /* tool_out_commit() reports the write error */
		s->mem = NULL;
		free(s->buf);
		s->buf = NULL;
	}
	if (tool_out_commit(s->o) < 0)
		rc = -1;
	s->o = NULL;
	return rc;
}

void
km_sink_discard(km_sink *s)
{
	if (s->mem != NULL) {
		fclose(s->mem);
		free(s->buf);
		s->mem = NULL;
		s->buf = NULL;
	}
	if (s->o != NULL)
		tool_out_discard(s->o);
	s->o = NULL;
}

void
km_row_begin(km_table *tb, const char *key)
{
	const char *s;
	size_t i = 0;

	/* a key with tabs or newlines would break the table */
	for (s = key; *s != '\0' && i + 1 < sizeof(tb->key); s++)
		tb->key[i++] = (*s == '\t' || *s == '\n' || *s == '\r') ? '_' : *s;
	tb->key[i] = '\0';
	tb->n = 0;
}

void
km_row_add(km_table *tb, const char *name, double v)
{
	if (tb->n >= KM_MAX_COLS)
		return;
	snprintf(tb->col[tb->n], sizeof(tb->col[0]), "%s", name);
	tb->val[tb->n] = v;
	tb->n++;
}

int
km_row_end(km_table *tb, const char *input)
{
	int i;

	if (tb->ncols == 0) {
		fputs("name", tb->fp);
		for (i = 0; i < tb->n; i++) {
			fprintf(tb->fp, "\t%s", tb->col[i]);
			memcpy(tb->hcol[i], tb->col[i], sizeof(tb->hcol[i]));
		}
		fputc('\n', tb->fp);
		tb->ncols = tb->n;
		tb->first = input;
	} else {
		int same = tb->n == tb->ncols;
		for (i = 0; same && i < tb->n; i++)
			same = strcmp(tb->hcol[i], tb->col[i]) == 0;
		if (!same) {
			tool_frame_error(input, -1, "columns differ from those of '%s' "
			    "(streams of different rates or kinds in one table)",
			    tool_name(tb->first));
			return -1;
		}
	}
	fputs(tb->key, tb->fp);
	for (i = 0; i < tb->n; i++) {
		double v = tb->val[i];

		/* rounding noise of sums that are 0 in exact arithmetic */
		if (fabs(v) < KM_ZERO)
			v = 0;
		if (isnan(v))
			fputs("\tnan", tb->fp);
		else if (isinf(v))
			fputs(v > 0 ? "\tinf" : "\t-inf", tb->fp);
		else
			fprintf(tb->fp, "\t%.6g", v);
	}
	fputc('\n', tb->fp);
	return 0;
}
