/* SPDX-License-Identifier: MIT */
/*
 * web.c - what ksurvey's pages are made of: growing buffers, HTML
 * escaping, the urlencoded forms browsers submit, and the pages.  No I/O,
 * so that everything a participant can send is checked here in one place.
 */
#include <config.h>

#include <ctype.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#include "ksurvey.h"

void
ks_buf_add(ks_buf *b, const char *s, size_t n)
{
	if (b->failed)
		return;
	if (b->len + n + 1 > b->cap) {
		size_t cap = b->cap ? b->cap : 1024;
		char *p;

		while (cap < b->len + n + 1)
			cap *= 2;
		if ((p = realloc(b->p, cap)) == NULL) {
			b->failed = 1;
			return;
		}
		b->p = p;
		b->cap = cap;
	}
	memcpy(b->p + b->len, s, n);
	b->len += n;
	b->p[b->len] = '\0';
}

void
ks_buf_puts(ks_buf *b, const char *s)
{
	ks_buf_add(b, s, strlen(s));
}

void
ks_buf_printf(ks_buf *b, const char *fmt, ...)
{
	char small[512], *big;
	va_list ap;
	int n;

	va_start(ap, fmt);
	n = vsnprintf(small, sizeof small, fmt, ap);
	va_end(ap);
	if (n < 0) {
		b->failed = 1;
		return;
	}
	if ((size_t)n < sizeof small) {
		ks_buf_add(b, small, (size_t)n);
		return;
	}
	if ((big = malloc((size_t)n + 1)) == NULL) {
		b->failed = 1;
		return;
	}
	va_start(ap, fmt);
	vsnprintf(big, (size_t)n + 1, fmt, ap);
	va_end(ap);
	ks_buf_add(b, big, (size_t)n);
	free(big);
}

void
ks_buf_html(ks_buf *b, const char *s)
{
	const char *run = s;

	for (; *s != '\0'; s++) {
		const char *ent;

		switch (*s) {
		case '&': ent = "&amp;"; break;
		case '<': ent = "&lt;"; break;
		case '>': ent = "&gt;"; break;
		case '"': ent = "&quot;"; break;
		case '\'': ent = "&#39;"; break;
		default: continue;
		}
		ks_buf_add(b, run, (size_t)(s - run));
		ks_buf_puts(b, ent);
		run = s + 1;
	}
	ks_buf_add(b, run, (size_t)(s - run));
}

void
ks_buf_free(ks_buf *b)
{
	free(b->p);
	memset(b, 0, sizeof *b);
}

int
ks_utf8_ok(const char *str, size_t n)
{
	const unsigned char *s = (const unsigned char *)str, *end = s + n;

	while (s < end) {
		unsigned c = *s++;
		int more;
		unsigned long cp;

		if (c < 0x80) {
			if (c < 0x20 && c != '\t' && c != '\n' && c != '\r')
				return 0;
			if (c == 0x7f)
				return 0;
			continue;
		}
		if (c >= 0xc2 && c <= 0xdf)
			more = 1, cp = c & 0x1f;
		else if (c >= 0xe0 && c <= 0xef)
			more = 2, cp = c & 0x0f;
		else if (c >= 0xf0 && c <= 0xf4)
			more = 3, cp = c & 0x07;
		else
			return 0;
		if (end - s < more)
			return 0;
		while (more-- > 0) {
			if ((*s & 0xc0) != 0x80)
				return 0;
			cp = cp << 6 | (*s++ & 0x3f);
		}
		/* overlong forms, surrogates, beyond U+10FFFF */
		if ((c >= 0xe0 && c <= 0xef && cp < 0x800) || (c >= 0xf0 && cp < 0x10000) ||
		    (cp >= 0xd800 && cp <= 0xdfff) || cp > 0x10ffff)
			return 0;
	}
	return 1;
}

static int
hexval(int c)
{
	if (c >= '0' && c <= '9')
		return c - '0';
	if (c >= 'a' && c <= 'f')
		return c - 'a' + 10;
	if (c >= 'A' && c <= 'F')
		return c - 'A' + 10;
	return -1;
}

/* Decodes the N bytes at S (+ is a space, %XX a byte) into OUT, which has
 * room for N + 1.  The length, or -1 for a bad escape. */
static long
urldecode(const char *s, size_t n, char *out)
{
	size_t i, o = 0;

	for (i = 0; i < n; i++) {
		if (s[i] == '+')
			out[o++] = ' ';
		else if (s[i] == '%') {
			int h, l;

			if (i + 2 >= n || (h = hexval(s[i + 1])) < 0 || (l = hexval(s[i + 2])) < 0)
				return -1;
			out[o++] = (char)(h << 4 | l);
			i += 2;
		} else
			out[o++] = s[i];
	}
	out[o] = '\0';
	return (long)o;
}

void
ks_answer_free(const ks_study *s, ks_answer *a)
{
	int i;

	for (i = 0; i < KS_MAX_QUESTIONS; i++) {
		free(a->text[i]);
		a->text[i] = NULL;
	}
	(void)s;
}

static int
form_fail(char *err, size_t n, const char *fmt, const char *arg)
{
	char q[48];
	size_t i;

	for (i = 0; arg[i] != '\0' && i < 40; i++)
		q[i] = isprint((unsigned char)arg[i]) ? arg[i] : '?';
	q[i] = '\0';
	snprintf(err, n, fmt, q);
	return -1;
}

int
ks_form_parse(const ks_study *s, const char *body, size_t len, ks_answer *a,
    char *err, size_t errn)
{
	unsigned char seen[KS_MAX_QUESTIONS] = { 0 };
	char *key = NULL, *val = NULL;
	size_t i = 0;
	int q, rc = -1;

	memset(a, 0, sizeof *a);
	if (len > KS_MAX_BODY)
		return form_fail(err, errn, "the form is too large%s", "");
	if ((key = malloc(len + 1)) == NULL || (val = malloc(len + 1)) == NULL) {
		snprintf(err, errn, "out of memory");
		goto out;
	}
	while (i < len) {
		size_t start = i, eq = (size_t)-1, j;
		long kl, vl;
		char *end;
		long v;

		while (i < len && body[i] != '&') {
			if (body[i] == '=' && eq == (size_t)-1)
				eq = i;
			i++;
		}
		j = i++;	/* the field is [start, j) */
		if (j == start)
			continue;
		if (eq == (size_t)-1) {
			form_fail(err, errn, "malformed form field%s", "");
			goto out;
		}
		if ((kl = urldecode(body + start, eq - start, key)) < 0 ||
		    (vl = urldecode(body + eq + 1, j - eq - 1, val)) < 0) {
			form_fail(err, errn, "malformed form field%s", "");
			goto out;
		}
		if ((size_t)kl != strlen(key) || (q = ks_question_index(s, key)) < 0) {
			form_fail(err, errn, "no question '%s' in this study", key);
			goto out;
		}
		switch (s->q[q].kind) {
		case KS_SCALE:
			if (seen[q]) {
				form_fail(err, errn, "question '%s' answered twice", key);
				goto out;
			}
			if (vl == 0 || vl > 6 || (!isdigit((unsigned char)val[0]) && val[0] != '-') ||
			    (v = strtol(val, &end, 10), *end != '\0') ||
			    v < s->q[q].lo || v > s->q[q].hi) {
				snprintf(err, errn, "question '%s' takes a whole number from %d to %d",
				    s->q[q].name, s->q[q].lo, s->q[q].hi);
				goto out;
			}
			a->value[q] = (int)v;
			break;
		case KS_CHECK: {
			int o;

			for (o = 0; o < s->q[q].noption; o++)
				if (strcmp(s->q[q].option[o].name, val) == 0)
					break;
			if (o == s->q[q].noption || (size_t)vl != strlen(val)) {
				form_fail(err, errn, "no such option of this question: '%s'", val);
				goto out;
			}
			if (a->value[q] & 1 << o) {
				form_fail(err, errn, "option '%s' ticked twice", val);
				goto out;
			}
			a->value[q] |= 1 << o;
			break;
		}
		case KS_TEXT:
			if (seen[q]) {
				form_fail(err, errn, "question '%s' answered twice", key);
				goto out;
			}
			if (vl > KS_MAX_COMMENT) {
				snprintf(err, errn, "answer to '%s' longer than %d bytes",
				    s->q[q].name, KS_MAX_COMMENT);
				goto out;
			}
			if (!ks_utf8_ok(val, (size_t)vl)) {
				form_fail(err, errn, "answer to '%s' is not UTF-8 text", key);
				goto out;
			}
			if ((a->text[q] = strdup(val)) == NULL) {
				snprintf(err, errn, "out of memory");
				goto out;
			}
			break;
		}
		seen[q] = 1;
	}
	for (q = 0; q < s->nq; q++)
		if (s->q[q].kind == KS_SCALE && !seen[q]) {
			form_fail(err, errn, "question '%s' is not answered", s->q[q].name);
			goto out;
		}
	rc = 0;
out:
	free(key);
	free(val);
	if (rc != 0)
		ks_answer_free(s, a);
	return rc;
}

const char ks_stylesheet[] =
    "body{font-family:sans-serif;max-width:60em;margin:1em auto;padding:0 1em;"
    "line-height:1.4;color:#222;background:#fff}\n"
    "h1{font-size:1.4em}\n"
    ".progress{color:#555}\n"
    "video{width:100%;max-height:60vh;background:#000}\n"
    "fieldset{margin:1em 0;border:1px solid #bbb;border-radius:4px}\n"
    "legend{font-weight:bold;padding:0 .3em}\n"
    ".scale{display:flex;flex-wrap:wrap;gap:.2em;align-items:flex-end}\n"
    ".scale label{display:flex;flex-direction:column;align-items:center;min-width:2.2em}\n"
    ".anchor{font-size:.8em;color:#555;max-width:8em;text-align:center}\n"
    ".option{display:block}\n"
    "textarea{width:100%;min-height:5em}\n"
    "button{font-size:1.1em;padding:.4em 1.5em}\n"
    ".answered{background:#eef6ee;padding:.5em;border-radius:4px}\n"
    ".error{background:#fbeaea;padding:.5em;border-radius:4px}\n";

static void
head(ks_buf *b, const char *title, const char *up)
{
	ks_buf_puts(b, "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
	    "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>");
	ks_buf_html(b, title);
	/* Relative links only, so that a reverse proxy can mount the
	 * server under any prefix. */
	ks_buf_printf(b, "</title>\n<link rel=\"stylesheet\" href=\"%sstyle.css\">\n</head>\n<body>\n", up);
}

static const char *
anchor_text(const ks_question *q, int v)
{
	int i;

	for (i = 0; i < q->nanchor; i++)
		if (q->anchor[i].value == v)
			return q->anchor[i].text;
	return NULL;
}

void
ks_page_item(ks_buf *b, const ks_study *s, const ks_participant *p, int pos,
    const ks_answer *done)
{
	const ks_item *it = &s->item[p->order[pos]];
	const char *dis = done != NULL ? " disabled" : "";
	int i, v;

	head(b, s->title, "../../");
	ks_buf_puts(b, "<header>\n<h1>");
	ks_buf_html(b, s->title);
	ks_buf_printf(b, "</h1>\n<p class=\"progress\" id=\"progress\">Item %d of %d</p>\n</header>\n",
	    pos + 1, p->npos);
	if (s->intro != NULL && pos == 0) {
		ks_buf_puts(b, "<p class=\"intro\">");
		ks_buf_html(b, s->intro);
		ks_buf_puts(b, "</p>\n");
	}
	/* The item's key is not shown: raters judge the motion, not its
	 * name; the media URL is the item's position in the study. */
	if (it->media != NULL)
		ks_buf_printf(b, "<video id=\"video\" src=\"m/%d\" controls muted preload=\"auto\" "
		    "playsinline></video>\n", p->order[pos] + 1);
	if (done != NULL)
		ks_buf_printf(b, "<p class=\"answered\" id=\"answered\">You have answered this item. "
		    "<a href=\"./\">Continue</a></p>\n");
	ks_buf_printf(b, "<form method=\"post\" action=\"%d\" id=\"form\">\n", pos + 1);
	for (i = 0; i < s->nq; i++) {
		const ks_question *q = &s->q[i];

		ks_buf_printf(b, "<fieldset id=\"q-%s\">\n<legend>", q->name);
		ks_buf_html(b, q->text);
		ks_buf_puts(b, "</legend>\n");
		switch (q->kind) {
		case KS_SCALE:
			ks_buf_puts(b, "<div class=\"scale\">\n");
			for (v = q->lo; v <= q->hi; v++) {
				const char *at = anchor_text(q, v);

				ks_buf_printf(b, "<label>");
				if (at != NULL) {
					ks_buf_puts(b, "<span class=\"anchor\">");
					ks_buf_html(b, at);
					ks_buf_puts(b, "</span>");
				}
				ks_buf_printf(b, "<input type=\"radio\" name=\"%s\" value=\"%d\"%s%s%s>%d</label>\n",
				    q->name, v, v == q->lo ? " required" : "",
				    done != NULL && done->value[i] == v ? " checked" : "", dis, v);
			}
			ks_buf_puts(b, "</div>\n");
			break;
		case KS_CHECK:
			for (v = 0; v < q->noption; v++) {
				ks_buf_printf(b, "<label class=\"option\"><input type=\"checkbox\" "
				    "name=\"%s\" value=\"%s\"%s%s> ", q->name, q->option[v].name,
				    done != NULL && (done->value[i] & 1 << v) ? " checked" : "", dis);
				ks_buf_html(b, q->option[v].text);
				ks_buf_puts(b, "</label>\n");
			}
			break;
		case KS_TEXT:
			ks_buf_printf(b, "<textarea name=\"%s\" maxlength=\"%d\"%s>", q->name,
			    KS_MAX_COMMENT, dis);
			if (done != NULL && done->text[i] != NULL)
				ks_buf_html(b, done->text[i]);
			ks_buf_puts(b, "</textarea>\n");
			break;
		}
		ks_buf_puts(b, "</fieldset>\n");
	}
	if (done == NULL)
		ks_buf_puts(b, "<button type=\"submit\" id=\"submit\">Next</button>\n");
	ks_buf_puts(b, "</form>\n</body>\n</html>\n");
}

void
ks_page_done(ks_buf *b, const ks_study *s, const ks_participant *p, int answered)
{
	head(b, s->title, "../../");
	ks_buf_puts(b, "<h1>");
	ks_buf_html(b, s->title);
	ks_buf_printf(b, "</h1>\n<p id=\"done\">Thank you: you have answered all %d items. "
	    "You may close this page.</p>\n</body>\n</html>\n", answered);
	(void)p;
}

void
ks_page_error(ks_buf *b, int status, const char *msg)
{
	ks_buf_printf(b, "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
	    "<title>Error %d</title>\n</head>\n<body>\n<p class=\"error\" id=\"error\">", status);
	ks_buf_html(b, msg);
	ks_buf_puts(b, "</p>\n</body>\n</html>\n");
}
