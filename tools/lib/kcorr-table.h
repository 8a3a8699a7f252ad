/* SPDX-License-Identifier: MIT */
/*
 * kcorr-table.h - the tab-separated tables of kcorr, kplot and kreport:
 * kmetric's metric tables, questionnaire scores, ktrain's epoch logs and
 * kcorr's own output.  No printing here: errors come back as a line
 * number and a message for tool_line_error().
 *
 * The format (kcorr(1) documents it for users):
 *  - lines end in LF (a CR before it is dropped); fields are separated by
 *    single tabs; an empty line is skipped;
 *  - lines starting with '#' are comments, except that a '#' line right
 *    after the header with as many fields as the header gives the units
 *    (its first field without the '#');
 *  - the header is the first other line; when it is all numbers and the
 *    comment just before it has as many fields, that comment (without the
 *    '#') is the header, as in logs written for gnuplot;
 *  - every row has as many fields as the header; the first is the row's
 *    key; a numeric cell may be missing: empty, "-", "NA", "nan",
 *    "undefined", or infinite ("inf", "-inf": no use to a correlation).
 */
#ifndef KSKEL_KCORR_TABLE_H
#define KSKEL_KCORR_TABLE_H

#include <stddef.h>
#include <stdio.h>

#define KTAB_MAX_BYTES (64L << 20)	/* whole table */
#define KTAB_MAX_LINE 65536		/* bytes of one line */
#define KTAB_MAX_COLS 4096
#define KTAB_MAX_ROWS 1000000
#define KTAB_MAX_RATINGS 10000000	/* items x questions x raters */

typedef struct ktab_err {
	long line;		/* 0: not about one line */
	char msg[256];
} ktab_err;

typedef struct ktab {
	char *buf;		/* the text, split in place */
	size_t ncols, nrows;
	char **name;		/* NCOLS column names */
	char **unit;		/* NCOLS units, "" where none */
	char **cell;		/* NROWS x NCOLS fields, row-major */
	long *line;		/* line number of each row */
	long header_line;
	long units_line;	/* 0 when there is no units row */
} ktab;

/* Parses LEN bytes at BUF, which T takes over (it is freed by
 * ktab_free(), also on failure).  Returns 0, or -1 with E filled in. */
int ktab_parse(ktab *t, char *buf, size_t len, ktab_err *e);
/* Reads FP to its end (at most KTAB_MAX_BYTES) and parses it.  An I/O
 * error gives -1 with E->line 0 and errno kept. */
int ktab_read(ktab *t, FILE *fp, ktab_err *e);
/* ktab_read() of the file PATH ("-": stdin), reporting a failure with
 * the tools' messages (ktab-file.c, needs common.c); 0 or -1. */
int ktab_read_path(const char *path, ktab *t);
void ktab_free(ktab *t);

/* Index of column NAME, or -1. */
long ktab_col(const ktab *t, const char *name);
static inline const char *
ktab_cell(const ktab *t, size_t row, size_t col)
{
	return t->cell[row * t->ncols + col];
}
/*
 * Keeps only the rows whose column NAME holds VALUE (the same text, or
 * the same number: "20" matches "20.0").  Returns the rows kept, or -1
 * with E filled in when there is no such column.
 */
long ktab_filter(ktab *t, const char *name, const char *value, ktab_err *e);
/* Checks that no two rows share a key: 0, or -1 naming both lines. */
int ktab_unique_keys(const ktab *t, ktab_err *e);
/* The number in a cell: 1 and *V, 0 for a missing value (*V = NaN), or
 * -1 with E filled in ("column 'x': 'abc' is not a number"). */
int ktab_number(const ktab *t, size_t row, size_t col, double *v, ktab_err *e);
/* Strict number syntax: [+-]digits[.digits][(e|E)[+-]digits], finite. */
int ktab_parse_number(const char *s, double *v);
/* Nonzero for the spellings of a missing value. */
int ktab_is_missing(const char *s);

/*
 * Splits a comma-separated LIST into at most MAX names, in place.
 * Returns the count, or -1 when there are more or one is empty.
 */
long ktab_split_list(char *list, char **names, size_t max);

/*
 * A metric table joined with human scores.  Items are the metric table's
 * rows, in its order; values missing in either table are NaN.
 */
typedef struct kjoin {
	size_t n;		/* items */
	const char **key;	/* N item keys */
	long *mline;		/* metric-table line of each item */
	size_t nmet, nsc;
	const char **met;	/* metric column names */
	const char **met_unit;
	const char **sc;	/* score (question) names */
	double *mv;		/* N x NMET */
	double *sv;		/* N x NSC, averaged per item and question */
	/* long-form scores only (NULL/0 otherwise): */
	size_t nraters;
	const char **rater;
	double *rv;		/* NSC x N x NRATERS, NaN where not rated */
	long ratings;		/* rows of ratings read */
} kjoin;

enum { KJOIN_METRICS = 0, KJOIN_SCORES = 1 };

typedef struct kjoin_err {
	int which;		/* KJOIN_METRICS or KJOIN_SCORES */
	ktab_err e;
} kjoin_err;

/*
 * Joins metric table M with score table S (long form when S has columns
 * item, question, rater and score, any case; otherwise wide: key and
 * averaged score columns).  METS/NMETS and QS/NQS select columns by name
 * (NULL/0: all but the key).  A metric row without scores, or a scored
 * item missing from M, is an error unless INNER, which drops it.  S may
 * be NULL: then J has only metrics.  Returns 0, or -1 with E filled in.
 * J points into M and S, which must outlive it.
 */
int kjoin_build(kjoin *j, const ktab *m, const ktab *s, char **mets,
    size_t nmets, char **qs, size_t nqs, int inner, kjoin_err *e);
void kjoin_free(kjoin *j);

/* Copies TEXT into OUT (size N) for a message: control characters as
 * '?', cut to 40 bytes with "...". */
const char *ktab_quote(const char *text, char *out, size_t n);

#endif
