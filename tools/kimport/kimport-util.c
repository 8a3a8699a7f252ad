/* SPDX-License-Identifier: MIT */
/* kimport-util.c - what kimport's parsers share */
#include <config.h>

#include <ctype.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common.h"
#include "kimport.h"

void
kimp_motion_init(kimp_motion *m)
{
	memset(m, 0, sizeof *m);
}

void
kimp_motion_free(kimp_motion *m)
{
	int i;

	for (i = 0; i < m->ntracks; i++)
		free(m->t[i].f);
	free(m->t);
	free(m->jname);
	free(m->jparent);
	free(m->all);
	free(m->jbvh);
	m->t = NULL;
	m->jname = NULL;
	m->jparent = NULL;
	m->all = NULL;
	m->jbvh = NULL;
	m->ntracks = m->cap = m->nj = 0;
}

int
kimp_fail(kimp_motion *m, long line, const char *fmt, ...)
{
	va_list ap;

	if (m->err[0] != '\0')
		return -1;
	m->err_line = line;
	va_start(ap, fmt);
	vsnprintf(m->err, sizeof m->err, fmt, ap);
	va_end(ap);
	if (m->err[0] == '\0')
		snprintf(m->err, sizeof m->err, "malformed input");
	return -1;
}

void
kimp_warn(kimp_motion *m, long line, const char *fmt, ...)
{
	char buf[256];
	va_list ap;

	if (m->warn == NULL)
		return;
	va_start(ap, fmt);
	vsnprintf(buf, sizeof buf, fmt, ap);
	va_end(ap);
	m->warn(m->warn_arg, line, buf);
}

kimp_track *
kimp_track_get(kimp_motion *m, uint64_t id)
{
	kimp_track *t;
	int i;

	for (i = m->ntracks - 1; i >= 0; i--)
		if (m->t[i].id == id)
			return &m->t[i];
	if (m->ntracks == KIMP_MAX_BODIES) {
		kimp_fail(m, 0, "more than %d bodies", KIMP_MAX_BODIES);
		return NULL;
	}
	if (m->ntracks == m->cap) {
		int ncap = m->cap ? m->cap * 2 : 4;

		if (ncap > KIMP_MAX_BODIES) {
			kimp_fail(m, 0, "more than %d bodies", KIMP_MAX_BODIES);
			return NULL;
		}
		t = realloc(m->t, (size_t)ncap * sizeof *t);
		if (t == NULL) {
			kimp_fail(m, 0, "out of memory");
			return NULL;
		}
		m->t = t;
		m->cap = ncap;
	}
	t = &m->t[m->ntracks++];
	memset(t, 0, sizeof *t);
	t->id = id;
	return t;
}

kimp_frame *
kimp_frame_add(kimp_motion *m, kimp_track *t)
{
	kimp_frame *f;

	if (t->n == t->cap) {
		int64_t ncap = t->cap ? t->cap * 2 : 64;

		if ((uint64_t)ncap > SIZE_MAX / sizeof *f) {
			kimp_fail(m, 0, "too many frames");
			return NULL;
		}
		f = realloc(t->f, (size_t)ncap * sizeof *f);
		if (f == NULL) {
			kimp_fail(m, 0, "out of memory");
			return NULL;
		}
		t->f = f;
		t->cap = ncap;
	}
	f = &t->f[t->n++];
	memset(f, 0, sizeof *f);
	return f;
}

void
kimp_normalize(const char *s, size_t len, char *out, size_t n)
{
	const char *end = s + len, *p;
	size_t k = 0;

	for (p = end; p > s; p--)
		if (p[-1] == ':') {
			s = p;
			break;
		}
	for (; s < end && k + 1 < n; s++)
		if (isalnum((unsigned char)*s))
			out[k++] = (char)tolower((unsigned char)*s);
	out[k] = '\0';
}

int
kimp_nite_index(const char *name)
{
	int i;

	for (i = 0; i < KSK_NITE_JOINTS; i++)
		if (strcmp(name, ksk_nite_joint_name(i)) == 0)
			return i;
	return -1;
}

int
kimp_number(const char *s, size_t len, double *out)
{
	while (len > 0 && (*s == ' ' || *s == '\t'))
		s++, len--;
	while (len > 0 && (s[len - 1] == ' ' || s[len - 1] == '\t'))
		len--;
	return parse_double_span(s, len, out);
}

double
kimp_guess_unit(double extent, const double *cand, int n)
{
	double best = cand[0], bestd = HUGE_VAL;
	int i;

	if (!(extent > 0))
		return cand[0];
	for (i = 0; i < n; i++) {
		double d = fabs(log(extent * cand[i] / 1700.0));

		if (d < bestd) {
			bestd = d;
			best = cand[i];
		}
	}
	return best;
}

void
kimp_lines_init(kimp_lines *c, const char *data, size_t len)
{
	c->p = data;
	c->end = data + len;
	c->line = 0;
}

int
kimp_lines_next(kimp_lines *c, const char **s, size_t *len)
{
	const char *q;

	if (c->p >= c->end)
		return 0;
	for (q = c->p; q < c->end && *q != '\n' && *q != '\r'; q++)
		;
	*s = c->p;
	*len = (size_t)(q - c->p);
	c->line++;
	/* One terminator: "\n", "\r" or "\r\n". */
	if (q < c->end) {
		if (*q == '\r' && q + 1 < c->end && q[1] == '\n')
			q += 2;
		else
			q++;
	}
	c->p = q;
	return 1;
}
