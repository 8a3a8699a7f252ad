/* SPDX-License-Identifier: MIT */
/* study.c - the study file of ksurvey(1) and the thesis' questionnaire */
#include <config.h>

#include <ctype.h>
#include <errno.h>
#include <limits.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "common.h"
#include "ksurvey.h"

/* Chapter 10 of the thesis: per movement a video, then these questions. */
const char ks_thesis_template[] =
    "# The questionnaire of the thesis (chapter 10).\n"
    "title How natural is generated motion?\n"
    "intro Each video shows the reference movement, then the animation a net"
    " generated from it, seen from the front, the side and above.  Please watch"
    " it to the end and answer the questions.\n"
    "scale sim 1 10 How similar is the animation to the reference video?\n"
    "anchor sim 1 Not similar at all\n"
    "anchor sim 10 The same movement\n"
    "check degrade Does the animation degrade over time?  Tick every defect you see.\n"
    "option degrade slows Animation slows down or comes to a standstill\n"
    "option degrade speeds Animation speeds up\n"
    "option degrade size Avatar grows or shrinks in size\n"
    "option degrade chaotic Animation becomes chaotic\n"
    "scale slide 1 10 How much foot sliding is observed from the front view?\n"
    "anchor slide 1 No sense of contact\n"
    "anchor slide 10 No sliding\n"
    "scale nat 1 10 Does the animation \"feel\" natural?\n"
    "anchor nat 1 Not natural at all\n"
    "anchor nat 10 Completely natural\n"
    "text comments Additional comments (defects we missed, anything you noticed)\n"
    "repeat 1\n";

static int
bad(const char *name, long line, const char *msg, const char *arg)
{
	char q[48];

	if (arg != NULL) {
		size_t i;

		for (i = 0; arg[i] != '\0' && i < 40; i++)
			q[i] = iscntrl((unsigned char)arg[i]) ? '?' : arg[i];
		q[i] = '\0';
		tool_line_error(name, line, "%s '%s'", msg, q);
	} else
		tool_line_error(name, line, "%s", msg);
	return -1;
}

static int
valid_name(const char *s)
{
	size_t n = strlen(s);

	if (n == 0 || n > KS_MAX_NAME)
		return 0;
	for (; *s != '\0'; s++)
		if (!islower((unsigned char)*s) && !isdigit((unsigned char)*s) && *s != '_')
			return 0;
	return 1;
}

/* Item keys become rows of kcorr's tables and parts of HTML: printable
 * ASCII without blanks, tabs or markup. */
static int
valid_key(const char *s)
{
	size_t n = strlen(s);

	if (n == 0 || n > KS_MAX_KEY)
		return 0;
	for (; *s != '\0'; s++)
		if (!isgraph((unsigned char)*s) || strchr("<>&\"'#", *s) != NULL)
			return 0;
	return 1;
}

int
ks_question_index(const ks_study *s, const char *name)
{
	int i;

	for (i = 0; i < s->nq; i++)
		if (strcmp(s->q[i].name, name) == 0)
			return i;
	return -1;
}

/* Splits off the next blank-separated word of *P. */
static char *
word(char **p)
{
	char *s = *p, *w;

	while (*s == ' ' || *s == '\t')
		s++;
	if (*s == '\0')
		return NULL;
	w = s;
	while (*s != '\0' && *s != ' ' && *s != '\t')
		s++;
	if (*s != '\0')
		*s++ = '\0';
	while (*s == ' ' || *s == '\t')
		s++;
	*p = s;
	return w;
}

static int
small_int(const char *w, int *v)
{
	long l;

	if (w == NULL || parse_long(w, &l) != 0 || l < -1000 || l > 1000)
		return -1;
	*v = (int)l;
	return 0;
}

static char *
dup_text(const char *name, long line, const char *t)
{
	char *d;

	if (*t == '\0') {
		bad(name, line, "missing text", NULL);
		return NULL;
	}
	if (strlen(t) > KS_MAX_TEXT) {
		bad(name, line, "text longer than 1000 bytes", NULL);
		return NULL;
	}
	if (!ks_utf8_ok(t, strlen(t))) {
		bad(name, line, "text is not UTF-8", NULL);
		return NULL;
	}
	if ((d = strdup(t)) == NULL)
		tool_syserror("out of memory");
	return d;
}

/* "scale NAME LO HI TEXT", "check NAME TEXT" or "text NAME TEXT" (KW). */
static int
parse_question(ks_study *s, const char *kw, char *p, const char *name, long line)
{
	ks_question *q;
	char *w;

	if ((w = word(&p)) == NULL || !valid_name(w))
		return bad(name, line, "question names are 1-32 of a-z 0-9 _, not", w ? w : "");
	if (ks_question_index(s, w) >= 0)
		return bad(name, line, "repeated question", w);
	if (s->nq == KS_MAX_QUESTIONS)
		return bad(name, line, "more than 32 questions", NULL);
	q = &s->q[s->nq];
	memset(q, 0, sizeof *q);
	strcpy(q->name, w);
	q->kind = kw[0] == 's' ? KS_SCALE : kw[0] == 'c' ? KS_CHECK : KS_TEXT;
	if (q->kind == KS_SCALE) {
		if (small_int(word(&p), &q->lo) != 0 || small_int(word(&p), &q->hi) != 0 ||
		    q->hi <= q->lo || q->hi - q->lo >= KS_MAX_SCALE)
			return bad(name, line, "a scale needs LO < HI, integers at most 99 apart", NULL);
	}
	if ((q->text = dup_text(name, line, p)) == NULL)
		return -1;
	s->nq++;
	return 0;
}

/* "anchor QUESTION VALUE TEXT": P is what follows QUESTION (W). */
static int
parse_anchor(ks_question *q, const char *w, char *p, const char *name, long line)
{
	int i, k;

	if (q->kind != KS_SCALE)
		return bad(name, line, "anchors belong to scale questions, not", w);
	if (small_int(word(&p), &k) != 0 || k < q->lo || k > q->hi)
		return bad(name, line, "anchor outside the scale of", w);
	for (i = 0; i < q->nanchor; i++)
		if (q->anchor[i].value == k)
			return bad(name, line, "repeated anchor of", w);
	q->anchor[q->nanchor].value = k;
	if ((q->anchor[q->nanchor].text = dup_text(name, line, p)) == NULL)
		return -1;
	q->nanchor++;
	return 0;
}

/* "option QUESTION NAME TEXT": P is what follows QUESTION (QW). */
static int
parse_option(ks_question *q, const char *qw, char *p, const char *name, long line)
{
	char *w;
	int i;

	if (q->kind != KS_CHECK)
		return bad(name, line, "options belong to check questions, not", qw);
	if ((w = word(&p)) == NULL || !valid_name(w))
		return bad(name, line, "option names are 1-32 of a-z 0-9 _, not", w ? w : "");
	for (i = 0; i < q->noption; i++)
		if (strcmp(q->option[i].name, w) == 0)
			return bad(name, line, "repeated option", w);
	if (q->noption == KS_MAX_OPTIONS)
		return bad(name, line, "more than 16 options", NULL);
	strcpy(q->option[q->noption].name, w);
	if ((q->option[q->noption].text = dup_text(name, line, p)) == NULL)
		return -1;
	q->noption++;
	return 0;
}

/* The media file P of item KEY, relative to DIR (NULL: taken as given).
 * Returns a path to free, or NULL after a message. */
static char *
item_media(const char *key, const char *p, const char *dir, const char *name,
    long line)
{
	char *path, *real;

	if (dir != NULL && *p != '/') {
		size_t n = strlen(dir) + strlen(p) + 2;

		if ((path = malloc(n)) == NULL) {
			tool_syserror("out of memory");
			return NULL;
		}
		snprintf(path, n, "%s/%s", dir, p);
	} else if ((path = strdup(p)) == NULL) {
		tool_syserror("out of memory");
		return NULL;
	}
	if (dir == NULL)
		return path;
	/* Resolved now, once: the server then serves exactly these files and
	 * nothing a URL could name. */
	real = realpath(path, NULL);
	free(path);
	if (real == NULL) {
		tool_line_error(name, line, "item '%s': %s: %s", key, p, strerror(errno));
		return NULL;
	}
	if (access(real, R_OK) != 0) {
		tool_line_error(name, line, "item '%s': %s: %s", key, p, strerror(errno));
		free(real);
		return NULL;
	}
	return real;
}

/* "item KEY [MEDIA]". */
static int
parse_item(ks_study *s, char *p, const char *name, long line, const char *dir,
    int *items_cap)
{
	ks_item *it;
	char *w;
	int i;

	if ((w = word(&p)) == NULL || !valid_key(w))
		return bad(name, line, "item keys are 1-128 printable characters without blanks "
		    "or <>&\"'#, not", w ? w : "");
	for (i = 0; i < s->nitem; i++)
		if (strcmp(s->item[i].key, w) == 0)
			return bad(name, line, "repeated item", w);
	if (s->nitem == KS_MAX_ITEMS)
		return bad(name, line, "more than 10000 items", NULL);
	if (s->nitem == *items_cap) {
		int cap = *items_cap ? 2 * *items_cap : 64;
		ks_item *n = realloc(s->item, (size_t)cap * sizeof *n);

		if (n == NULL) {
			tool_syserror("out of memory");
			return -1;
		}
		s->item = n;
		*items_cap = cap;
	}
	it = &s->item[s->nitem];
	strcpy(it->key, w);
	it->media = NULL;
	if (*p != '\0' && (it->media = item_media(w, p, dir, name, line)) == NULL)
		return -1;
	s->nitem++;
	return 0;
}

static int
parse_line(ks_study *s, char *p, const char *name, long line, const char *dir, int *items_cap)
{
	char *kw = word(&p), *w;
	int k;

	if (kw == NULL || *kw == '#')
		return 0;
	if (strcmp(kw, "title") == 0 || strcmp(kw, "intro") == 0) {
		char **t = kw[0] == 't' ? &s->title : &s->intro;

		if (*t != NULL)
			return bad(name, line, "repeated", kw);
		return (*t = dup_text(name, line, p)) == NULL ? -1 : 0;
	}
	if (strcmp(kw, "repeat") == 0) {
		if (small_int(word(&p), &k) != 0 || k < 0 || k > 10 || *p != '\0')
			return bad(name, line, "repeat needs a count from 0 to 10", NULL);
		s->repeat = k;
		return 0;
	}
	if (strcmp(kw, "scale") == 0 || strcmp(kw, "check") == 0 || strcmp(kw, "text") == 0)
		return parse_question(s, kw, p, name, line);
	if (strcmp(kw, "anchor") == 0 || strcmp(kw, "option") == 0) {
		if ((w = word(&p)) == NULL || (k = ks_question_index(s, w)) < 0)
			return bad(name, line, "no such question", w ? w : "");
		return kw[0] == 'a' ? parse_anchor(&s->q[k], w, p, name, line) :
		    parse_option(&s->q[k], w, p, name, line);
	}
	if (strcmp(kw, "item") == 0)
		return parse_item(s, p, name, line, dir, items_cap);
	return bad(name, line, "unknown keyword", kw);
}

void
ks_study_free(ks_study *s)
{
	int i, j;

	free(s->title);
	free(s->intro);
	for (i = 0; i < s->nq; i++) {
		free(s->q[i].text);
		for (j = 0; j < s->q[i].nanchor; j++)
			free(s->q[i].anchor[j].text);
		for (j = 0; j < s->q[i].noption; j++)
			free(s->q[i].option[j].text);
	}
	for (i = 0; i < s->nitem; i++)
		free(s->item[i].media);
	free(s->item);
	memset(s, 0, sizeof *s);
}

static int
parse_text(ks_study *s, const char *text, const char *name, const char *dir, int *cap)
{
	char *copy = strdup(text), *p, *nl;
	long line = 0;
	int rc = 0;

	if (copy == NULL) {
		tool_syserror("out of memory");
		return -1;
	}
	for (p = copy; rc == 0 && *p != '\0'; p = nl) {
		size_t n;

		line++;
		if ((nl = strchr(p, '\n')) != NULL)
			*nl++ = '\0';
		else
			nl = p + strlen(p);
		n = strlen(p);
		if (n > 0 && p[n - 1] == '\r')
			p[--n] = '\0';
		rc = parse_line(s, p, name, line, dir, cap);
	}
	free(copy);
	return rc;
}

int
ks_study_parse(ks_study *s, const char *text, const char *name, const char *dir)
{
	int cap = 0, nq;

	memset(s, 0, sizeof *s);
	s->repeat = -1;
	if (parse_text(s, text, name, dir, &cap) != 0)
		goto fail;
	nq = s->nq;
	if (nq == 0) {
		/* Only items: the thesis' questions and texts around them. */
		ks_study t;
		int keep = s->repeat;

		if (ks_study_parse(&t, ks_thesis_template, "template", NULL) != 0)
			goto fail;
		memcpy(s->q, t.q, sizeof t.q);
		s->nq = t.nq;
		t.nq = 0;
		if (s->title == NULL) {
			s->title = t.title;
			t.title = NULL;
		}
		if (s->intro == NULL) {
			s->intro = t.intro;
			t.intro = NULL;
		}
		s->repeat = keep >= 0 ? keep : t.repeat;
		ks_study_free(&t);
	}
	if (s->repeat < 0)
		s->repeat = 0;
	if (s->title == NULL && (s->title = strdup("Questionnaire")) == NULL) {
		tool_syserror("out of memory");
		goto fail;
	}
	if (s->nitem > 0 && s->repeat > s->nitem) {
		tool_error("%s: repeat %d is more than the %d items", name, s->repeat, s->nitem);
		goto fail;
	}
	return 0;
fail:
	ks_study_free(s);
	return -1;
}

char *
ks_study_format(const ks_study *s)
{
	ks_buf b = { 0 };
	int i, j;

	ks_buf_printf(&b, "title %s\n", s->title);
	if (s->intro != NULL)
		ks_buf_printf(&b, "intro %s\n", s->intro);
	for (i = 0; i < s->nq; i++) {
		const ks_question *q = &s->q[i];

		if (q->kind == KS_SCALE)
			ks_buf_printf(&b, "scale %s %d %d %s\n", q->name, q->lo, q->hi, q->text);
		else
			ks_buf_printf(&b, "%s %s %s\n", q->kind == KS_CHECK ? "check" : "text",
			    q->name, q->text);
		for (j = 0; j < q->nanchor; j++)
			ks_buf_printf(&b, "anchor %s %d %s\n", q->name, q->anchor[j].value,
			    q->anchor[j].text);
		for (j = 0; j < q->noption; j++)
			ks_buf_printf(&b, "option %s %s %s\n", q->name, q->option[j].name,
			    q->option[j].text);
	}
	ks_buf_printf(&b, "repeat %d\n", s->repeat);
	for (i = 0; i < s->nitem; i++)
		if (s->item[i].media != NULL)
			ks_buf_printf(&b, "item %s %s\n", s->item[i].key, s->item[i].media);
		else
			ks_buf_printf(&b, "item %s\n", s->item[i].key);
	if (b.failed) {
		ks_buf_free(&b);
		tool_syserror("out of memory");
		return NULL;
	}
	return b.p;
}
