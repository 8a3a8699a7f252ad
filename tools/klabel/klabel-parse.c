/* SPDX-License-Identifier: MIT */
/* klabel-parse.c - the label file of klabel(1) */
#include <config.h>

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "klabel.h"

#define TWO_PI 6.283185307179586
#define MAX_TOKENS 64
#define TOKEN_SHOWN 32

typedef struct token {
	const char *s;
	size_t n;
} token;

typedef struct parser {
	klabel_file *lf;
	long line;
	char *msg;
	size_t msgsize;
	size_t items;
} parser;

static int
fail(parser *p, const char *fmt, ...)
{
	va_list ap;

	if (p->msgsize > 0) {
		va_start(ap, fmt);
		vsnprintf(p->msg, p->msgsize, fmt, ap);
		va_end(ap);
	}
	return -1;
}

/* A printable copy of T for messages: at most TOKEN_SHOWN bytes, control
 * and non-ASCII bytes shown as '?'. */
static const char *
shown(const token *t, char buf[TOKEN_SHOWN + 4])
{
	size_t i, n = t->n < TOKEN_SHOWN ? t->n : TOKEN_SHOWN;

	for (i = 0; i < n; i++) {
		unsigned char c = (unsigned char)t->s[i];
		buf[i] = c >= 0x20 && c < 0x7f ? (char)c : '?';
	}
	if (t->n > TOKEN_SHOWN) {
		memcpy(buf + n, "...", 3);
		n += 3;
	}
	buf[n] = '\0';
	return buf;
}

static int
is(const token *t, const char *word)
{
	size_t n = strlen(word);

	return t->n == n && memcmp(t->s, word, n) == 0;
}

/* Digits only, no sign, at most KLABEL_MAX_FRAME. */
static int
parse_frame(const char *s, size_t n, int64_t *out)
{
	int64_t v = 0;
	size_t i;

	if (n == 0)
		return -1;
	for (i = 0; i < n; i++) {
		if (s[i] < '0' || s[i] > '9')
			return -1;
		v = v * 10 + (s[i] - '0');
		if (v > KLABEL_MAX_FRAME)
			return -1;
	}
	*out = v;
	return 0;
}

/* "N" or "N-M" with N <= M. */
static int
parse_range(parser *p, const token *t, klabel_interval *iv)
{
	char b[TOKEN_SHOWN + 4];
	const char *dash = memchr(t->s, '-', t->n);

	if (dash == NULL) {
		if (parse_frame(t->s, t->n, &iv->first) < 0)
			return fail(p, "bad frame range '%s'", shown(t, b));
		iv->last = iv->first;
		return 0;
	}
	if (parse_frame(t->s, (size_t)(dash - t->s), &iv->first) < 0 ||
	    parse_frame(dash + 1, t->n - (size_t)(dash - t->s) - 1, &iv->last) < 0)
		return fail(p, "bad frame range '%s'", shown(t, b));
	if (iv->last < iv->first)
		return fail(p, "frame range '%s' ends before it starts", shown(t, b));
	return 0;
}

/* "pi", a decimal number of radians, or a decimal number followed by "pi"
 * ("0.5pi"); the value must be in [0, 2 pi). */
static int
parse_phase(parser *p, const token *t, double *out)
{
	char b[TOKEN_SHOWN + 4], num[TOKEN_SHOWN + 1];
	size_t n = t->n, i, digits = 0, dots = 0;
	int pi = 0;
	double v = 1.0;

	if (n >= 2 && memcmp(t->s + n - 2, "pi", 2) == 0) {
		pi = 1;
		n -= 2;
	}
	if (n > TOKEN_SHOWN)
		return fail(p, "bad phase '%s'", shown(t, b));
	for (i = 0; i < n; i++) {
		if (t->s[i] >= '0' && t->s[i] <= '9')
			digits++;
		else if (t->s[i] == '.' && dots++ == 0)
			continue;
		else
			return fail(p, "bad phase '%s'", shown(t, b));
	}
	if (n > 0) {
		if (digits == 0)
			return fail(p, "bad phase '%s'", shown(t, b));
		memcpy(num, t->s, n);
		num[n] = '\0';
		v = strtod(num, NULL);
	} else if (!pi) {
		return fail(p, "bad phase '%s'", shown(t, b));
	}
	if (pi)
		v *= TWO_PI / 2;
	if (!(v >= 0 && v < TWO_PI))
		return fail(p, "phase '%s' is not in [0, 2pi)", shown(t, b));
	*out = v;
	return 0;
}

static int
grow(void **arr, size_t *cap, size_t n, size_t size)
{
	size_t ncap;
	void *q;

	if (n < *cap)
		return 0;
	ncap = *cap ? *cap * 2 : 16;
	if (ncap > KLABEL_MAX_ITEMS)
		ncap = KLABEL_MAX_ITEMS;
	q = realloc(*arr, ncap * size);
	if (q == NULL)
		return -2;
	*arr = q;
	*cap = ncap;
	return 0;
}

static int
count_item(parser *p)
{
	if (p->items >= KLABEL_MAX_ITEMS)
		return fail(p, "too many labels (at most %d)", KLABEL_MAX_ITEMS);
	p->items++;
	return 0;
}

static int
do_line(parser *p, token *tok, int ntok)
{
	klabel_file *lf = p->lf;
	char b[TOKEN_SHOWN + 4];
	int i, foot, rc;

	if (is(&tok[0], "left") || is(&tok[0], "right")) {
		foot = is(&tok[0], "right");
		if (ntok < 2)
			return fail(p, "'%s' needs at least one frame range", shown(&tok[0], b));
		lf->has_foot[foot] = 1;
		for (i = 1; i < ntok; i++) {
			klabel_interval iv;

			if (parse_range(p, &tok[i], &iv) < 0 || count_item(p) < 0)
				return -1;
			if ((rc = grow((void **)&lf->iv[foot], &lf->capiv[foot],
			    lf->niv[foot], sizeof iv)) < 0)
				return rc;
			lf->iv[foot][lf->niv[foot]++] = iv;
		}
		return 0;
	}
	if (is(&tok[0], "phase")) {
		klabel_key k;

		if (ntok != 3)
			return fail(p, "'phase' needs a frame and a phase");
		if (parse_frame(tok[1].s, tok[1].n, &k.frame) < 0)
			return fail(p, "bad frame '%s'", shown(&tok[1], b));
		if (parse_phase(p, &tok[2], &k.phase) < 0 || count_item(p) < 0)
			return -1;
		if (lf->nkey > 0 && k.frame <= lf->key[lf->nkey - 1].frame)
			return fail(p, "phase keyframe %lld is not after keyframe %lld",
			    (long long)k.frame, (long long)lf->key[lf->nkey - 1].frame);
		if ((rc = grow((void **)&lf->key, &lf->capkey, lf->nkey, sizeof k)) < 0)
			return rc;
		lf->key[lf->nkey++] = k;
		return 0;
	}
	if (is(&tok[0], "frames")) {
		klabel_interval iv;

		if (lf->has_range)
			return fail(p, "second 'frames' line");
		if (ntok != 2)
			return fail(p, "'frames' needs one frame range");
		if (parse_range(p, &tok[1], &iv) < 0)
			return -1;
		lf->has_range = 1;
		lf->range_first = iv.first;
		lf->range_last = iv.last;
		return 0;
	}
	return fail(p, "unknown keyword '%s'", shown(&tok[0], b));
}

static int
cmp_interval(const void *a, const void *b)
{
	const klabel_interval *x = a, *y = b;

	return x->first < y->first ? -1 : x->first > y->first;
}

/* Sorts FOOT's intervals and merges the ones that overlap or touch. */
static void
merge(klabel_file *lf, int foot)
{
	klabel_interval *iv = lf->iv[foot];
	size_t i, n = 0;

	if (lf->niv[foot] == 0)
		return;
	qsort(iv, lf->niv[foot], sizeof *iv, cmp_interval);
	for (i = 1; i < lf->niv[foot]; i++) {
		if (iv[i].first <= iv[n].last + 1) {
			if (iv[i].last > iv[n].last)
				iv[n].last = iv[i].last;
		} else {
			iv[++n] = iv[i];
		}
	}
	lf->niv[foot] = n + 1;
}

int
klabel_parse(const char *buf, size_t len, klabel_file *lf, long *line,
    char *msg, size_t msgsize)
{
	parser p;
	token tok[MAX_TOKENS];
	size_t pos = 0;
	int rc;

	memset(lf, 0, sizeof *lf);
	p.lf = lf;
	p.line = 0;
	p.msg = msg;
	p.msgsize = msgsize;
	p.items = 0;
	if (msgsize > 0)
		msg[0] = '\0';
	*line = 0;
	while (pos < len) {
		int ntok = 0, comment = 0;

		p.line++;
		*line = p.line;
		while (pos < len && buf[pos] != '\n') {
			unsigned char c = (unsigned char)buf[pos];

			if (comment || c == ' ' || c == '\t' || c == '\r') {
				pos++;
				continue;
			}
			if (c == '#') {
				comment = 1;
				pos++;
				continue;
			}
			if (c < 0x20 || c >= 0x7f)
				return fail(&p, "invalid byte 0x%02x", c);
			if (ntok == MAX_TOKENS)
				return fail(&p, "too many words (at most %d)", MAX_TOKENS);
			tok[ntok].s = buf + pos;
			while (pos < len && buf[pos] != '\n' && buf[pos] != ' ' &&
			    buf[pos] != '\t' && buf[pos] != '\r' && buf[pos] != '#' &&
			    (unsigned char)buf[pos] >= 0x20 && (unsigned char)buf[pos] < 0x7f)
				pos++;
			tok[ntok].n = (size_t)(buf + pos - tok[ntok].s);
			ntok++;
		}
		pos++;
		if (ntok > 0 && (rc = do_line(&p, tok, ntok)) < 0) {
			if (rc == -2 && msgsize > 0)
				snprintf(msg, msgsize, "out of memory");
			return rc;
		}
	}
	merge(lf, 0);
	merge(lf, 1);
	*line = 0;
	return 0;
}

void
klabel_file_free(klabel_file *lf)
{
	free(lf->iv[0]);
	free(lf->iv[1]);
	free(lf->key);
	memset(lf, 0, sizeof *lf);
}

int
klabel_in_contact(const klabel_file *lf, int foot, int64_t frame)
{
	const klabel_interval *iv = lf->iv[foot];
	size_t lo = 0, hi = lf->niv[foot];

	/* The last interval that starts at or before FRAME. */
	while (lo < hi) {
		size_t mid = lo + (hi - lo) / 2;

		if (iv[mid].first <= frame)
			lo = mid + 1;
		else
			hi = mid;
	}
	return lo > 0 && frame <= iv[lo - 1].last;
}

double
klabel_phase(const klabel_file *lf, int64_t frame)
{
	const klabel_key *k = lf->key;
	size_t lo = 0, hi = lf->nkey;
	double step, ph;

	if (lf->nkey == 0 || frame < k[0].frame || frame > k[lf->nkey - 1].frame)
		return NAN;
	while (lo < hi) {
		size_t mid = lo + (hi - lo) / 2;

		if (k[mid].frame <= frame)
			lo = mid + 1;
		else
			hi = mid;
	}
	lo--;
	if (k[lo].frame == frame)
		return k[lo].phase;
	step = k[lo + 1].phase - k[lo].phase;
	if (step <= 0)
		step += TWO_PI;
	ph = k[lo].phase + step * (double)(frame - k[lo].frame) /
	    (double)(k[lo + 1].frame - k[lo].frame);
	if (ph >= TWO_PI)
		ph -= TWO_PI;
	return ph;
}

int
klabel_in_range(const klabel_file *lf, int64_t frame)
{
	return !lf->has_range || (frame >= lf->range_first && frame <= lf->range_last);
}
