/* SPDX-License-Identifier: MIT */
/* kcorr-table.c - tab-separated tables and the metric/score join */
#include <config.h>

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "kcorr-table.h"

static int
fail(ktab_err *e, long line, const char *fmt, ...)
{
	va_list ap;

	e->line = line;
	va_start(ap, fmt);
	vsnprintf(e->msg, sizeof e->msg, fmt, ap);
	va_end(ap);
	return -1;
}

const char *
ktab_quote(const char *text, char *out, size_t n)
{
	size_t i, max = n - 1 < 40 ? n - 1 : 40;

	for (i = 0; text[i] != '\0' && i < max; i++)
		out[i] = iscntrl((unsigned char)text[i]) ? '?' : text[i];
	out[i] = '\0';
	if (text[i] != '\0' && n > 44)
		memcpy(out + i, "...", 4);
	return out;
}

int
ktab_is_missing(const char *s)
{
	if (strcmp(s, "-") == 0)
		return 1;
	if (*s == '+' || *s == '-')
		return (strcasecmp(s + 1, "inf") == 0 ||
		    strcasecmp(s + 1, "infinity") == 0);
	return *s == '\0' || strcasecmp(s, "na") == 0 || strcasecmp(s, "nan") == 0 ||
	    strcasecmp(s, "inf") == 0 || strcasecmp(s, "infinity") == 0 ||
	    strcmp(s, "undefined") == 0;
}

int
ktab_parse_number(const char *s, double *v)
{
	const char *p = s;
	char *end;
	int digits = 0;
	double d;

	if (*p == '+' || *p == '-')
		p++;
	for (; isdigit((unsigned char)*p); p++)
		digits++;
	if (*p == '.')
		for (p++; isdigit((unsigned char)*p); p++)
			digits++;
	if (digits == 0)
		return -1;
	if (*p == 'e' || *p == 'E') {
		p++;
		if (*p == '+' || *p == '-')
			p++;
		if (!isdigit((unsigned char)*p))
			return -1;
		while (isdigit((unsigned char)*p))
			p++;
	}
	if (*p != '\0')
		return -1;
	errno = 0;
	d = strtod(s, &end);
	if (*end != '\0' || !isfinite(d))
		return -1;
	*v = d;
	return 0;
}

static size_t
count_fields(const char *s)
{
	size_t n = 1;

	for (; *s != '\0'; s++)
		n += *s == '\t';
	return n;
}

/* Splits S in place at tabs into F[0..N-1]. */
static void
split(char *s, char **f, size_t n)
{
	size_t i = 0;

	f[i++] = s;
	for (; *s != '\0' && i < n; s++)
		if (*s == '\t') {
			*s = '\0';
			f[i++] = s + 1;
		}
}

static int
all_numeric(char *line)
{
	char *s = line, *t;
	double v;
	int first = 1, ok = 1;

	for (;;) {
		char save;

		t = strchr(s, '\t');
		if (t == NULL)
			t = s + strlen(s);
		save = *t;
		*t = '\0';
		if (first ? ktab_parse_number(s, &v) < 0 :
		    (!ktab_is_missing(s) && ktab_parse_number(s, &v) < 0))
			ok = 0;
		*t = save;
		first = 0;
		if (!ok || save == '\0')
			return ok;
		s = t + 1;
	}
}

static char *
skip_hash(char *s)
{
	if (*s == '#')
		s++;
	while (*s == ' ')
		s++;
	return s;
}

static int
set_header(ktab *t, char *line, long lineno, ktab_err *e)
{
	size_t i, j;
	char q[48];

	t->ncols = count_fields(line);
	if (t->ncols > KTAB_MAX_COLS)
		return fail(e, lineno, "more than %d columns", KTAB_MAX_COLS);
	t->name = malloc(t->ncols * sizeof *t->name);
	t->unit = malloc(t->ncols * sizeof *t->unit);
	if (t->name == NULL || t->unit == NULL)
		return fail(e, lineno, "out of memory");
	split(line, t->name, t->ncols);
	for (i = 0; i < t->ncols; i++)
		t->unit[i] = line + strlen(line);	/* "" */
	t->header_line = lineno;
	for (i = 1; i < t->ncols; i++) {
		if (t->name[i][0] == '\0')
			return fail(e, lineno, "column %zu has no name", i + 1);
		for (j = 0; j < i; j++)
			if (strcmp(t->name[i], t->name[j]) == 0)
				return fail(e, lineno, "duplicate column '%s'",
				    ktab_quote(t->name[i], q, sizeof q));
	}
	return 0;
}

static int
add_row(ktab *t, char *line, long lineno, size_t *cap, ktab_err *e)
{
	size_t n = count_fields(line);

	if (n != t->ncols)
		return fail(e, lineno, "expected %zu fields, got %zu", t->ncols, n);
	if (t->nrows >= KTAB_MAX_ROWS)
		return fail(e, lineno, "more than %d rows", KTAB_MAX_ROWS);
	if (t->nrows == *cap) {
		size_t nc = *cap ? *cap * 2 : 16;
		char **c;
		long *l;

		if (nc > KTAB_MAX_ROWS)
			nc = KTAB_MAX_ROWS;
		if ((c = realloc(t->cell, nc * t->ncols * sizeof *c)) == NULL)
			return fail(e, lineno, "out of memory");
		t->cell = c;
		if ((l = realloc(t->line, nc * sizeof *l)) == NULL)
			return fail(e, lineno, "out of memory");
		t->line = l;
		*cap = nc;
	}
	split(line, t->cell + t->nrows * t->ncols, n);
	if (t->cell[t->nrows * t->ncols][0] == '\0')
		return fail(e, lineno, "empty key");
	t->line[t->nrows++] = lineno;
	return 0;
}

int
ktab_parse(ktab *t, char *buf, size_t len, ktab_err *e)
{
	char *pending = NULL;
	long lineno = 0, pending_line = 0;
	size_t pos = 0, cap = 0;
	int have_header = 0, expect_units = 0;

	memset(t, 0, sizeof *t);
	t->buf = buf;
	e->line = 0;
	e->msg[0] = '\0';
	if (len > (size_t)KTAB_MAX_BYTES)
		return fail(e, 0, "table is larger than %ld MiB", KTAB_MAX_BYTES >> 20);
	buf[len] = '\0';
	while (pos < len) {
		char *line = buf + pos, *nl = memchr(line, '\n', len - pos);
		size_t l = nl != NULL ? (size_t)(nl - line) : len - pos;

		lineno++;
		pos += l + (nl != NULL);
		if (memchr(line, '\0', l) != NULL)
			return fail(e, lineno, "NUL byte in line");
		line[l] = '\0';
		if (l > 0 && line[l - 1] == '\r')
			line[--l] = '\0';
		if (l > KTAB_MAX_LINE)
			return fail(e, lineno, "line is longer than %d bytes", KTAB_MAX_LINE);
		if (l == 0) {
			expect_units = 0;
			continue;
		}
		if (line[0] == '#') {
			if (!have_header) {
				pending = line;
				pending_line = lineno;
			} else if (expect_units && count_fields(line) == t->ncols) {
				split(line, t->unit, t->ncols);
				t->unit[0] = skip_hash(t->unit[0]);
				t->units_line = lineno;
			}
			expect_units = 0;
			continue;
		}
		expect_units = 0;
		if (have_header) {
			if (add_row(t, line, lineno, &cap, e) < 0)
				return -1;
			continue;
		}
		have_header = 1;
		if (pending != NULL && count_fields(pending) == count_fields(line) &&
		    all_numeric(line)) {
			if (set_header(t, skip_hash(pending), pending_line, e) < 0 ||
			    add_row(t, line, lineno, &cap, e) < 0)
				return -1;
		} else {
			if (set_header(t, line, lineno, e) < 0)
				return -1;
			expect_units = 1;
		}
	}
	if (!have_header)
		return fail(e, 0, "no header line");
	return 0;
}

int
ktab_read(ktab *t, FILE *fp, ktab_err *e)
{
	size_t len = 0, cap = 65536;
	char *buf = malloc(cap + 1);

	memset(t, 0, sizeof *t);
	if (buf == NULL)
		return fail(e, 0, "out of memory");
	for (;;) {
		size_t got;

		if (len == cap) {
			char *nb;

			if (cap >= (size_t)KTAB_MAX_BYTES) {
				free(buf);
				return fail(e, 0, "table is larger than %ld MiB",
				    KTAB_MAX_BYTES >> 20);
			}
			cap *= 2;
			if ((nb = realloc(buf, cap + 1)) == NULL) {
				free(buf);
				return fail(e, 0, "out of memory");
			}
			buf = nb;
		}
		got = fread(buf + len, 1, cap - len, fp);
		len += got;
		if (got == 0) {
			if (ferror(fp)) {
				int err = errno;

				free(buf);
				errno = err;
				return fail(e, 0, "read error: %s", strerror(err));
			}
			break;
		}
	}
	return ktab_parse(t, buf, len, e);
}

void
ktab_free(ktab *t)
{
	free(t->buf);
	free(t->name);
	free(t->unit);
	free(t->cell);
	free(t->line);
	memset(t, 0, sizeof *t);
}

long
ktab_col(const ktab *t, const char *name)
{
	size_t i;

	for (i = 0; i < t->ncols; i++)
		if (strcmp(t->name[i], name) == 0)
			return (long)i;
	return -1;
}

long
ktab_filter(ktab *t, const char *name, const char *value, ktab_err *e)
{
	long c = ktab_col(t, name);
	size_t r, kept = 0;
	double want, v;
	int numeric = ktab_parse_number(value, &want) == 0;
	char q[48];

	if (c < 0)
		return fail(e, t->header_line, "no column '%s'", ktab_quote(name, q, sizeof q));
	for (r = 0; r < t->nrows; r++) {
		const char *s = ktab_cell(t, r, (size_t)c);

		if (strcmp(s, value) != 0 && !(numeric && ktab_parse_number(s, &v) == 0 &&
		    v == want))
			continue;
		if (kept != r) {
			memmove(t->cell + kept * t->ncols, t->cell + r * t->ncols,
			    t->ncols * sizeof *t->cell);
			t->line[kept] = t->line[r];
		}
		kept++;
	}
	t->nrows = kept;
	return (long)kept;
}

int
ktab_number(const ktab *t, size_t row, size_t col, double *v, ktab_err *e)
{
	const char *s = ktab_cell(t, row, col);
	char q1[48], q2[48];

	if (ktab_is_missing(s)) {
		*v = NAN;
		return 0;
	}
	if (ktab_parse_number(s, v) < 0)
		return fail(e, t->line[row], "column '%s': '%s' is not a number",
		    ktab_quote(t->name[col], q1, sizeof q1), ktab_quote(s, q2, sizeof q2));
	return 1;
}

long
ktab_split_list(char *list, char **names, size_t max)
{
	size_t n = 0;
	char *s = list;

	for (;;) {
		char *c = strchr(s, ',');

		if (c != NULL)
			*c = '\0';
		if (*s == '\0' || n == max)
			return -1;
		names[n++] = s;
		if (c == NULL)
			return (long)n;
		s = c + 1;
	}
}

/*
 * A string -> index map, open addressing with FNV-1a.
 */
struct smap {
	size_t cap, n;
	const char **key;
	size_t *val;
};

static uint64_t
fnv(const char *s)
{
	uint64_t h = UINT64_C(14695981039346656037);

	for (; *s != '\0'; s++)
		h = (h ^ (unsigned char)*s) * UINT64_C(1099511628211);
	return h;
}

static int
smap_init(struct smap *m, size_t n)
{
	m->cap = 16;
	while (m->cap < 2 * n + 1)
		m->cap *= 2;
	m->n = 0;
	m->key = calloc(m->cap, sizeof *m->key);
	m->val = calloc(m->cap, sizeof *m->val);
	return m->key != NULL && m->val != NULL ? 0 : -1;
}

static void
smap_free(struct smap *m)
{
	free(m->key);
	free(m->val);
}

/* Slot of KEY: holding it, or the empty one where it would go. */
static size_t
smap_slot(const struct smap *m, const char *key)
{
	size_t i = (size_t)fnv(key) & (m->cap - 1);

	while (m->key[i] != NULL && strcmp(m->key[i], key) != 0)
		i = (i + 1) & (m->cap - 1);
	return i;
}

static long
smap_get(const struct smap *m, const char *key)
{
	size_t i = smap_slot(m, key);

	return m->key[i] != NULL ? (long)m->val[i] : -1;
}

/* Inserts KEY with value N (the next index) unless present; returns its
 * value.  The map was sized for every key it will get. */
static size_t
smap_add(struct smap *m, const char *key)
{
	size_t i = smap_slot(m, key);

	if (m->key[i] == NULL) {
		m->key[i] = key;
		m->val[i] = m->n++;
	}
	return m->val[i];
}

int
ktab_unique_keys(const ktab *t, ktab_err *e)
{
	struct smap m;
	size_t r;
	char q[48];

	if (smap_init(&m, t->nrows) < 0)
		return fail(e, 0, "out of memory");
	for (r = 0; r < t->nrows; r++) {
		const char *k = ktab_cell(t, r, 0);
		size_t before = m.n, v = smap_add(&m, k);

		if (m.n == before) {
			fail(e, t->line[r], "duplicate key '%s' (first on line %ld)",
			    ktab_quote(k, q, sizeof q), t->line[v]);
			smap_free(&m);
			return -1;
		}
	}
	smap_free(&m);
	return 0;
}

static long
col_ci(const ktab *t, const char *name)
{
	size_t i;

	for (i = 0; i < t->ncols; i++)
		if (strcasecmp(t->name[i], name) == 0)
			return (long)i;
	return -1;
}

/* Resolves a column selection into IDX (all but the key when N is 0). */
static long
select_cols(const ktab *t, char **names, size_t n, size_t *idx, ktab_err *e)
{
	size_t i;
	char q[48];

	if (n == 0) {
		for (i = 1; i < t->ncols; i++)
			idx[i - 1] = i;
		return (long)t->ncols - 1;
	}
	for (i = 0; i < n; i++) {
		long c = ktab_col(t, names[i]);

		if (c < 0)
			return fail(e, t->header_line, "no column '%s'",
			    ktab_quote(names[i], q, sizeof q));
		if (c == 0)
			return fail(e, t->header_line, "'%s' is the key column",
			    ktab_quote(names[i], q, sizeof q));
		idx[i] = (size_t)c;
	}
	return (long)n;
}

void
kjoin_free(kjoin *j)
{
	free(j->key);
	free(j->mline);
	free(j->met);
	free(j->met_unit);
	free(j->sc);
	free(j->mv);
	free(j->sv);
	free(j->rater);
	free(j->rv);
	memset(j, 0, sizeof *j);
}

/* Long-form scores: one rating per row. */
struct ratings {
	struct smap items, qs, raters;
	size_t ni, nq, nr;
	long *first;		/* NQ x NI x NR line of the rating, 0 none */
	double *val;		/* same shape, NaN none */
	long *item_line;	/* first line of each item */
	const char **item, **q, **rater;
	long rows;
};

static void
ratings_free(struct ratings *R)
{
	smap_free(&R->items);
	smap_free(&R->qs);
	smap_free(&R->raters);
	free(R->first);
	free(R->val);
	free(R->item_line);
	free(R->item);
	free(R->q);
	free(R->rater);
}

static int
ratings_read(struct ratings *R, const ktab *s, char **qs, size_t nqs,
    ktab_err *e)
{
	long ci = col_ci(s, "item"), cq = col_ci(s, "question");
	long cr = col_ci(s, "rater"), cs = col_ci(s, "score");
	size_t r, i, total;
	char q1[48], q2[48], q3[48];

	memset(R, 0, sizeof *R);
	if (smap_init(&R->items, s->nrows) < 0 || smap_init(&R->qs, s->nrows + nqs) < 0 ||
	    smap_init(&R->raters, s->nrows) < 0)
		return fail(e, 0, "out of memory");
	for (i = 0; i < nqs; i++)
		smap_add(&R->qs, qs[i]);
	for (r = 0; r < s->nrows; r++) {
		const char *it = ktab_cell(s, r, (size_t)ci);
		const char *qq = ktab_cell(s, r, (size_t)cq);
		const char *ra = ktab_cell(s, r, (size_t)cr);

		if (*it == '\0')
			return fail(e, s->line[r], "empty item");
		if (*qq == '\0')
			return fail(e, s->line[r], "empty question");
		if (*ra == '\0')
			return fail(e, s->line[r], "empty rater");
		if (nqs > 0 && smap_get(&R->qs, qq) < 0)
			continue;
		smap_add(&R->items, it);
		smap_add(&R->qs, qq);
		smap_add(&R->raters, ra);
	}
	R->ni = R->items.n;
	R->nq = R->qs.n;
	R->nr = R->raters.n;
	if (R->nq == 0)
		return fail(e, 0, "no ratings");
	if (R->ni > KTAB_MAX_RATINGS / R->nq ||
	    R->ni * R->nq > KTAB_MAX_RATINGS / (R->nr ? R->nr : 1))
		return fail(e, 0, "more than %d items x questions x raters",
		    KTAB_MAX_RATINGS);
	total = R->ni * R->nq * R->nr;
	R->first = calloc(total ? total : 1, sizeof *R->first);
	R->val = malloc((total ? total : 1) * sizeof *R->val);
	R->item_line = calloc(R->ni ? R->ni : 1, sizeof *R->item_line);
	R->item = calloc(R->ni ? R->ni : 1, sizeof *R->item);
	R->q = calloc(R->nq, sizeof *R->q);
	R->rater = calloc(R->nr ? R->nr : 1, sizeof *R->rater);
	if (R->first == NULL || R->val == NULL || R->item_line == NULL ||
	    R->item == NULL || R->q == NULL || R->rater == NULL)
		return fail(e, 0, "out of memory");
	for (i = 0; i < total; i++)
		R->val[i] = NAN;
	for (i = 0; i < R->qs.cap; i++)
		if (R->qs.key[i] != NULL)
			R->q[R->qs.val[i]] = R->qs.key[i];
	for (i = 0; i < R->raters.cap; i++)
		if (R->raters.key[i] != NULL)
			R->rater[R->raters.val[i]] = R->raters.key[i];
	for (r = 0; r < s->nrows; r++) {
		const char *it = ktab_cell(s, r, (size_t)ci);
		const char *qq = ktab_cell(s, r, (size_t)cq);
		const char *ra = ktab_cell(s, r, (size_t)cr);
		long qi = smap_get(&R->qs, qq);
		size_t ii, ri, k;
		double v;
		int got;

		if (qi < 0)
			continue;
		ii = (size_t)smap_get(&R->items, it);
		ri = (size_t)smap_get(&R->raters, ra);
		if (R->item_line[ii] == 0) {
			R->item_line[ii] = s->line[r];
			R->item[ii] = it;
		}
		if ((got = ktab_number(s, r, (size_t)cs, &v, e)) < 0)
			return -1;
		k = ((size_t)qi * R->ni + ii) * R->nr + ri;
		if (R->first[k] != 0)
			return fail(e, s->line[r], "duplicate rating of '%s' on '%s' by '%s' (first on line %ld)",
			    ktab_quote(it, q1, sizeof q1), ktab_quote(qq, q2, sizeof q2),
			    ktab_quote(ra, q3, sizeof q3), R->first[k]);
		R->first[k] = s->line[r];
		if (got)
			R->val[k] = v;
		R->rows++;
	}
	for (i = 0; i < nqs; i++) {
		size_t q, ii, ri, seen = 0;

		q = (size_t)smap_get(&R->qs, qs[i]);
		for (ii = 0; ii < R->ni && !seen; ii++)
			for (ri = 0; ri < R->nr && !seen; ri++)
				seen = R->first[(q * R->ni + ii) * R->nr + ri] != 0;
		if (!seen)
			return fail(e, s->header_line, "no ratings on question '%s'",
			    ktab_quote(qs[i], q1, sizeof q1));
	}
	return 0;
}

/* What kjoin_build() works with: the two tables, the columns chosen,
 * long-form ratings, and for each metric row its score row (wide) or item
 * (long), -1 when it has none. */
struct joinwork {
	const ktab *m, *s;
	size_t *mcol, *scol;
	long *item_of;
	struct ratings R;
	int islong, inner;
};

/* The metric columns and their names; every metric row its own item
 * until scores are matched. */
static int
join_metrics(kjoin *j, struct joinwork *w, char **mets, size_t nmets,
    kjoin_err *e)
{
	const ktab *m = w->m;
	size_t r, c;
	long n;

	if (ktab_unique_keys(m, &e->e) < 0)
		return -1;
	if ((w->mcol = malloc((m->ncols + nmets) * sizeof *w->mcol)) == NULL)
		return fail(&e->e, 0, "out of memory");
	if ((n = select_cols(m, mets, nmets, w->mcol, &e->e)) < 0)
		return -1;
	if (n == 0)
		return fail(&e->e, m->header_line, "no metric columns");
	j->nmet = (size_t)n;
	w->item_of = malloc((m->nrows ? m->nrows : 1) * sizeof *w->item_of);
	j->met = malloc(j->nmet * sizeof *j->met);
	j->met_unit = malloc(j->nmet * sizeof *j->met_unit);
	if (w->item_of == NULL || j->met == NULL || j->met_unit == NULL)
		return fail(&e->e, 0, "out of memory");
	for (c = 0; c < j->nmet; c++) {
		j->met[c] = m->name[w->mcol[c]];
		j->met_unit[c] = m->unit[w->mcol[c]];
	}
	for (r = 0; r < m->nrows; r++)
		w->item_of[r] = (long)r;
	return 0;
}

/* The score columns (wide) or questions (long); *NKEYS the scored items. */
static int
join_score_columns(kjoin *j, struct joinwork *w, char **qs, size_t nqs,
    size_t *nkeys, kjoin_err *e)
{
	const ktab *s = w->s;
	long n;

	if (w->islong) {
		if (ratings_read(&w->R, s, qs, nqs, &e->e) < 0)
			return -1;
		j->nsc = w->R.nq;
		*nkeys = w->R.ni;
		return 0;
	}
	if (ktab_unique_keys(s, &e->e) < 0)
		return -1;
	if ((w->scol = malloc((s->ncols + nqs) * sizeof *w->scol)) == NULL)
		return fail(&e->e, 0, "out of memory");
	if ((n = select_cols(s, qs, nqs, w->scol, &e->e)) < 0)
		return -1;
	if (n == 0)
		return fail(&e->e, s->header_line, "no score columns");
	j->nsc = (size_t)n;
	*nkeys = s->nrows;
	return 0;
}

/* Matches each metric row with its scored item, and refuses (unless
 * inner) a metric row without scores or a scored item without metrics. */
static int
join_match_keys(kjoin *j, struct joinwork *w, size_t nkeys, kjoin_err *e)
{
	const ktab *m = w->m, *s = w->s;
	struct smap skeys;
	char *used = NULL, q[48];
	size_t i, r, c;
	int rc = -1;

	memset(&skeys, 0, sizeof skeys);
	if (smap_init(&skeys, nkeys) < 0 ||
	    (used = calloc(nkeys ? nkeys : 1, 1)) == NULL ||
	    (j->sc = malloc(j->nsc * sizeof *j->sc)) == NULL) {
		fail(&e->e, 0, "out of memory");
		goto out;
	}
	for (i = 0; i < nkeys; i++)
		smap_add(&skeys, w->islong ? w->R.item[i] : ktab_cell(s, i, 0));
	for (c = 0; c < j->nsc; c++)
		j->sc[c] = w->islong ? w->R.q[c] : s->name[w->scol[c]];
	e->which = KJOIN_METRICS;
	for (r = 0; r < m->nrows; r++) {
		long k = smap_get(&skeys, ktab_cell(m, r, 0));

		if (k < 0 && !w->inner) {
			fail(&e->e, m->line[r], "key '%s' has no scores",
			    ktab_quote(ktab_cell(m, r, 0), q, sizeof q));
			goto out;
		}
		w->item_of[r] = k;
		if (k >= 0)
			used[k] = 1;
	}
	e->which = KJOIN_SCORES;
	for (i = 0; i < nkeys && !w->inner; i++)
		if (!used[i]) {
			fail(&e->e, w->islong ? w->R.item_line[i] : s->line[i],
			    "unknown key '%s'", ktab_quote(w->islong ? w->R.item[i] :
			    ktab_cell(s, i, 0), q, sizeof q));
			goto out;
		}
	rc = 0;
out:
	smap_free(&skeys);
	free(used);
	return rc;
}

/* The arrays of the joined items. */
static int
join_alloc(kjoin *j, const struct joinwork *w, kjoin_err *e)
{
	size_t r, i, n;

	for (r = 0; r < w->m->nrows; r++)
		j->n += w->item_of[r] >= 0;
	n = j->n ? j->n : 1;
	j->key = malloc(n * sizeof *j->key);
	j->mline = malloc(n * sizeof *j->mline);
	j->mv = malloc(n * j->nmet * sizeof *j->mv);
	if (j->nsc > 0)
		j->sv = malloc(n * j->nsc * sizeof *j->sv);
	if (w->islong && w->R.nr > 0) {
		j->nraters = w->R.nr;
		j->rater = malloc(w->R.nr * sizeof *j->rater);
		j->rv = malloc(n * j->nsc * w->R.nr * sizeof *j->rv);
	}
	if (j->key == NULL || j->mline == NULL || j->mv == NULL ||
	    (j->nsc > 0 && j->sv == NULL) ||
	    (j->nraters > 0 && (j->rater == NULL || j->rv == NULL)))
		return fail(&e->e, 0, "out of memory");
	for (i = 0; i < j->nraters; i++)
		j->rater[i] = w->R.rater[i];
	j->ratings = w->R.rows;
	return 0;
}

/* Item I's score C from long-form ratings of item K: each rater's value
 * into rv, their mean (NaN when none rated it) into sv. */
static void
join_ratings(kjoin *j, const struct joinwork *w, size_t i, size_t k, size_t c)
{
	const struct ratings *R = &w->R;
	double sum = 0;
	size_t ri, cnt = 0;

	for (ri = 0; ri < R->nr; ri++) {
		double v = R->val[(c * R->ni + k) * R->nr + ri];

		j->rv[(c * j->n + i) * R->nr + ri] = v;
		if (!isnan(v)) {
			sum += v;
			cnt++;
		}
	}
	j->sv[i * j->nsc + c] = cnt ? sum / (double)cnt : NAN;
}

/* The joined items' keys and values, in the metric table's order. */
static int
join_fill(kjoin *j, const struct joinwork *w, kjoin_err *e)
{
	const ktab *m = w->m;
	size_t r, i, c;

	e->which = KJOIN_METRICS;
	for (r = 0, i = 0; r < m->nrows; r++) {
		long k = w->item_of[r];

		if (k < 0)
			continue;
		j->key[i] = ktab_cell(m, r, 0);
		j->mline[i] = m->line[r];
		for (c = 0; c < j->nmet; c++)
			if (ktab_number(m, r, w->mcol[c], &j->mv[i * j->nmet + c], &e->e) < 0)
				return -1;
		for (c = 0; c < j->nsc; c++) {
			if (w->islong) {
				join_ratings(j, w, i, (size_t)k, c);
				continue;
			}
			e->which = KJOIN_SCORES;
			if (ktab_number(w->s, (size_t)k, w->scol[c], &j->sv[i * j->nsc + c],
			    &e->e) < 0)
				return -1;
			e->which = KJOIN_METRICS;
		}
		i++;
	}
	return 0;
}

int
kjoin_build(kjoin *j, const ktab *m, const ktab *s, char **mets,
    size_t nmets, char **qs, size_t nqs, int inner, kjoin_err *e)
{
	struct joinwork w;
	size_t nkeys = 0;
	int rc = -1;

	memset(j, 0, sizeof *j);
	memset(&w, 0, sizeof w);
	w.m = m;
	w.s = s;
	w.inner = inner;
	e->which = KJOIN_METRICS;
	if (join_metrics(j, &w, mets, nmets, e) < 0)
		goto out;
	w.islong = s != NULL && col_ci(s, "item") >= 0 && col_ci(s, "question") >= 0 &&
	    col_ci(s, "rater") >= 0 && col_ci(s, "score") >= 0;
	if (s != NULL) {
		e->which = KJOIN_SCORES;
		if (join_score_columns(j, &w, qs, nqs, &nkeys, e) < 0 ||
		    join_match_keys(j, &w, nkeys, e) < 0)
			goto out;
	}
	if (join_alloc(j, &w, e) < 0 || join_fill(j, &w, e) < 0)
		goto out;
	rc = 0;
out:
	if (rc < 0)
		kjoin_free(j);
	if (w.islong)
		ratings_free(&w.R);
	free(w.mcol);
	free(w.scol);
	free(w.item_of);
	return rc;
}
