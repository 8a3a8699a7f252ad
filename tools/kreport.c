/* SPDX-License-Identifier: MIT */
/* kreport.c - a Markdown report of an experiment: metrics, correlations, figures */
#include <config.h>

#include <ctype.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "common.h"
#include "options.h"
#include "kcorr-table.h"

#define MAX_FIGURES 64
#define MAX_TABLES 64
#define MAX_SELECT 256
#define MAX_PAIRS 1000000
#define MAX_WHERE 8

struct cmdline {
	const char *corr, *agree, *output, *title;
	/* section headings, so a report can say where its numbers come from */
	const char *metrics_heading, *corr_heading;
	char *figures[MAX_FIGURES];
	size_t nfig;
	char *cols[MAX_SELECT];
	size_t ncols;
	char *where[MAX_WHERE], *where_value[MAX_WHERE];
	size_t nwhere;
	long precision;
	char **tables;
	size_t ntables;
};

static void
usage(FILE *fp, int status)
{
	fprintf(fp, "usage: %s [-c LIST] [-w COL=VALUE] [-k FILE] [-a FILE] [-F FIGURE] "
	    "[-l TITLE] [-p N] [-o FILE] [METRICS ...]\n", progname);
	if (status == EXIT_SUCCESS)
		fputs("Write a Markdown report of an experiment: the metric table per\n"
		    "movement, the correlations with human scores and the figures.\n\n"
		    "  -c, --columns LIST      metric columns to show (default all)\n"
		    "  -w, --where COL=VALUE   show only the metric rows with VALUE in COL\n"
		    "  -k, --correlations FILE kcorr's output\n"
		    "  -a, --agreement FILE    kcorr's rater agreement (kcorr -a)\n"
		    "  -F, --figure PATH[=CAPTION]  link a figure (repeatable)\n"
		    "  -l, --title TITLE       title (default \"Experiment report\")\n"
		    "  -M, --metrics-heading TEXT       heading of the metric table\n"
		    "  -K, --correlations-heading TEXT  heading of the correlations\n"
		    "  -p, --precision N       significant digits of metrics (default 3)\n"
		    "  -o, --output FILE       write to FILE instead of standard output\n"
		    "  -h, --help              display this help and exit\n"
		    "  -V, --version           output version information and exit\n", fp);
	exit(status);
}

static void
parse_command_line(int argc, char *argv[], struct cmdline *cl)
{
	static const struct option longopts[] = {
		{ "columns",      required_argument, NULL, 'c' },
		{ "where",        required_argument, NULL, 'w' },
		{ "correlations", required_argument, NULL, 'k' },
		{ "agreement",    required_argument, NULL, 'a' },
		{ "figure",       required_argument, NULL, 'F' },
		{ "title",        required_argument, NULL, 'l' },
		{ "metrics-heading", required_argument, NULL, 'M' },
		{ "correlations-heading", required_argument, NULL, 'K' },
		{ "precision",    required_argument, NULL, 'p' },
		TOOL_LONGOPT_OUTPUT,
		TOOL_LONGOPTS_END
	};
	static char *stdin_only[] = { "-" };
	int c, nstdin = 0;
	long k;
	size_t i;

	memset(cl, 0, sizeof *cl);
	cl->precision = 3;
	cl->title = "Experiment report";
	cl->metrics_heading = "Metrics";
	cl->corr_heading = "Correlation with human scores";
	while ((c = getopt_long(argc, argv, "c:w:k:a:F:l:M:K:p:o:hV", longopts, NULL)) != -1) {
		switch (c) {
		case 'c':
			k = ktab_split_list(optarg, cl->cols + cl->ncols, MAX_SELECT - cl->ncols);
			if (k < 0) {
				tool_error("invalid value '%s' for --columns: empty name or "
				    "more than %d", optarg, MAX_SELECT);
				exit(EXIT_USAGE);
			}
			cl->ncols += (size_t)k;
			break;
		case 'w': opt_where(optarg, cl->where, cl->where_value, &cl->nwhere, MAX_WHERE); break;
		case 'k': cl->corr = optarg; break;
		case 'a': cl->agree = optarg; break;
		case 'F':
			if (cl->nfig == MAX_FIGURES) {
				tool_error("more than %d figures", MAX_FIGURES);
				exit(EXIT_USAGE);
			}
			if (*optarg == '\0' || *optarg == '=') {
				tool_error("invalid value '%s' for --figure: no path", optarg);
				exit(EXIT_USAGE);
			}
			cl->figures[cl->nfig++] = optarg;
			break;
		case 'l': cl->title = optarg; break;
		case 'M': cl->metrics_heading = optarg; break;
		case 'K': cl->corr_heading = optarg; break;
		case 'p': cl->precision = opt_long("precision", optarg, 1, 15); break;
		default: tool_std_option(c, &cl->output, NULL, usage); break;
		}
	}
	cl->tables = argv + optind;
	cl->ntables = (size_t)(argc - optind);
	if (cl->ntables == 0 && cl->corr == NULL && cl->agree == NULL) {
		cl->tables = stdin_only;
		cl->ntables = 1;
	}
	if (cl->ntables > MAX_TABLES) {
		tool_error("more than %d metric tables", MAX_TABLES);
		exit(EXIT_USAGE);
	}
	for (i = 0; i < cl->ntables; i++)
		nstdin += strcmp(cl->tables[i], "-") == 0;
	nstdin += cl->corr != NULL && strcmp(cl->corr, "-") == 0;
	nstdin += cl->agree != NULL && strcmp(cl->agree, "-") == 0;
	if (nstdin > 1) {
		tool_error("standard input can be read only once");
		exit(EXIT_USAGE);
	}
}


/* A table cell: '|' escaped, control characters as '?'. */
static void
md_text(FILE *fp, const char *s)
{
	const char *p;

	for (p = s; *p != '\0'; p++) {
		/* an underscore inside a word (val_MSE) cannot start emphasis */
		int inword = *p == '_' && p > s && isalnum((unsigned char)p[-1]) &&
		    isalnum((unsigned char)p[1]);

		if (*p == '|' || *p == '\\' || *p == '*' || *p == '`' ||
		    (*p == '_' && !inword))
			putc('\\', fp);
		putc((unsigned char)*p < 0x20 || *p == 0x7f ? '?' : *p, fp);
	}
}

/* V to P significant digits, without an exponent from 1e-4 up, trailing
 * zeros dropped: 2.48, 0.58, 1, 2700, 6708. */
static void
fmt_sig(char *buf, size_t n, double v, int p)
{
	int e, d;
	char *dot, *end;

	if (v == 0) {
		snprintf(buf, n, "0");
		return;
	}
	e = (int)floor(log10(fabs(v)));
	if (e < -4) {
		snprintf(buf, n, "%.*e", p - 1, v);
		return;
	}
	d = p - 1 - e;
	if (d < 0)
		d = 0;
	snprintf(buf, n, "%.*f", d, v);
	if ((dot = strchr(buf, '.')) != NULL) {
		for (end = buf + strlen(buf) - 1; end > dot && *end == '0'; end--)
			*end = '\0';
		if (end == dot)
			*end = '\0';
	}
	if (strcmp(buf, "-0") == 0)
		snprintf(buf, n, "0");
}

/* A numeric cell in the way of FMT ("sig", "%.2f", "%.2E", "%.3f"). */
static void
md_number(FILE *fp, const char *cell, const char *fmt, int p, int bold)
{
	double v;
	char buf[64];

	if (ktab_is_missing(cell)) {
		fputs(strcmp(cell, "undefined") == 0 ? "undefined" : "–", fp);
		return;
	}
	if (ktab_parse_number(cell, &v) < 0) {
		md_text(fp, cell);
		return;
	}
	if (strcmp(fmt, "sig") == 0)
		fmt_sig(buf, sizeof buf, v, p);
	else
		snprintf(buf, sizeof buf, fmt, v == 0 ? 0 : v);
	if (strncmp(buf, "-0.", 3) == 0 && strspn(buf + 3, "0") == strlen(buf + 3))
		memmove(buf, buf + 1, strlen(buf));	/* no "-0.00" */
	fprintf(fp, bold ? "**%s**" : "%s", buf);
}

struct keyref {
	const char *key;
	size_t table;
	long line;
};

static int
cmp_keyref(const void *pa, const void *pb)
{
	const struct keyref *a = pa, *b = pb;
	int c = strcmp(a->key, b->key);

	if (c != 0)
		return c;
	if (a->table != b->table)
		return a->table < b->table ? -1 : 1;
	return (a->line > b->line) - (a->line < b->line);
}

static int
metrics_section(FILE *out, const struct cmdline *cl, ktab *t)
{
	const char *col[KTAB_MAX_COLS];
	const char *unit[KTAB_MAX_COLS];
	size_t ncol = 0, i, k, r, total = 0;
	struct keyref *refs;
	char q[48];

	/* the columns: those asked for, or the union in order of appearance */
	if (cl->ncols > 0) {
		for (k = 0; k < cl->ncols; k++) {
			long c = -1;

			for (i = 0; i < cl->ntables && c < 0; i++)
				if ((c = ktab_col(&t[i], cl->cols[k])) == 0)
					c = -1;
			if (c < 0) {
				tool_error("no metric table has a column '%s'",
				    ktab_quote(cl->cols[k], q, sizeof q));
				return -1;
			}
			col[ncol] = cl->cols[k];
			unit[ncol++] = t[i - 1].unit[c];
		}
	} else {
		for (i = 0; i < cl->ntables; i++)
			for (k = 1; k < t[i].ncols; k++) {
				size_t j;

				for (j = 0; j < ncol && strcmp(col[j], t[i].name[k]) != 0; j++)
					;
				if (j < ncol)
					continue;
				for (j = 0; j < cl->nwhere && strcmp(cl->where[j], t[i].name[k]) != 0; j++)
					;
				if (j < cl->nwhere)
					continue;
				if (ncol == KTAB_MAX_COLS) {
					tool_error("more than %d metric columns", KTAB_MAX_COLS);
					return -1;
				}
				col[ncol] = t[i].name[k];
				unit[ncol++] = t[i].unit[k];
			}
	}

	/* no movement twice, within or across tables */
	for (i = 0; i < cl->ntables; i++)
		total += t[i].nrows;
	if ((refs = malloc((total ? total : 1) * sizeof *refs)) == NULL) {
		tool_error("out of memory");
		return -1;
	}
	for (i = 0, k = 0; i < cl->ntables; i++)
		for (r = 0; r < t[i].nrows; r++, k++) {
			refs[k].key = ktab_cell(&t[i], r, 0);
			refs[k].table = i;
			refs[k].line = t[i].line[r];
		}
	qsort(refs, total, sizeof *refs, cmp_keyref);
	for (k = 1; k < total; k++)
		if (strcmp(refs[k].key, refs[k - 1].key) == 0) {
			if (refs[k].table == refs[k - 1].table)
				tool_line_error(tool_name(cl->tables[refs[k].table]), refs[k].line,
				    "duplicate key '%s' (first on line %ld)",
				    ktab_quote(refs[k].key, q, sizeof q), refs[k - 1].line);
			else
				tool_line_error(tool_name(cl->tables[refs[k].table]), refs[k].line,
				    "duplicate key '%s' (first in %s, line %ld)",
				    ktab_quote(refs[k].key, q, sizeof q),
				    tool_name(cl->tables[refs[k - 1].table]), refs[k - 1].line);
			free(refs);
			return -1;
		}
	free(refs);

	fputs("## ", out);
	md_text(out, cl->metrics_heading);
	fputs("\n\n| ", out);
	md_text(out, t[0].name[0][0] != '\0' ? t[0].name[0] : "item");
	for (k = 0; k < ncol; k++) {
		fputs(" | ", out);
		md_text(out, col[k]);
		if (*unit[k] != '\0') {
			fputs(" (", out);
			md_text(out, unit[k]);
			putc(')', out);
		}
	}
	fputs(" |\n|:---", out);
	for (k = 0; k < ncol; k++)
		fputs("|---:", out);
	fputs("|\n", out);
	for (i = 0; i < cl->ntables; i++) {
		long idx[KTAB_MAX_COLS];

		for (k = 0; k < ncol; k++)
			idx[k] = ktab_col(&t[i], col[k]);
		for (r = 0; r < t[i].nrows; r++) {
			fputs("| ", out);
			md_text(out, ktab_cell(&t[i], r, 0));
			for (k = 0; k < ncol; k++) {
				fputs(" | ", out);
				if (idx[k] > 0)
					md_number(out, ktab_cell(&t[i], r, (size_t)idx[k]), "sig",
					    (int)cl->precision, 0);
				else
					fputs("–", out);
			}
			fputs(" |\n", out);
		}
	}
	fputs("\nFrom ", out);
	for (i = 0; i < cl->ntables; i++) {
		fputs(i == 0 ? "" : i + 1 == cl->ntables ? " and " : ", ", out);
		md_text(out, tool_name(cl->tables[i]));
	}
	fputs(".\n\n", out);
	return 0;
}

/* kcorr's output, indexed by metric and score. */
struct corr {
	const ktab *t;
	const char *path;
	size_t nm, ns;
	const char **met, **sc;
	long *row;		/* NM x NS row index, -1 none */
	long c_metric, c_score, c_n, c_cov, c_r, c_rho, c_tau, c_p[3], c_method;
	long c_level, c_lo[3], c_hi[3], c_slope, c_icept;
};

static long
find_name(const char **names, size_t n, const char *s)
{
	size_t i;

	for (i = 0; i < n; i++)
		if (strcmp(names[i], s) == 0)
			return (long)i;
	return -1;
}

static int
corr_index(struct corr *c, const ktab *t, const char *path)
{
	size_t r, total;
	char q1[48], q2[48];

	memset(c, 0, sizeof *c);
	c->t = t;
	c->path = path;
	c->c_metric = ktab_col(t, "metric");
	c->c_score = ktab_col(t, "score");
	c->c_r = ktab_col(t, "pearson");
	c->c_rho = ktab_col(t, "spearman");
	if (c->c_metric != 0 || c->c_score < 0 || c->c_r < 0 || c->c_rho < 0) {
		tool_line_error(tool_name(path), t->header_line,
		    "not kcorr output: need columns metric (first), score, pearson, spearman");
		return -1;
	}
	c->c_n = ktab_col(t, "n");
	c->c_cov = ktab_col(t, "cov");
	c->c_tau = ktab_col(t, "kendall");
	c->c_p[0] = ktab_col(t, "p_pearson");
	c->c_p[1] = ktab_col(t, "p_spearman");
	c->c_p[2] = ktab_col(t, "p_kendall");
	c->c_method = ktab_col(t, "p_method");
	c->c_level = ktab_col(t, "level");
	c->c_lo[0] = ktab_col(t, "pearson_lo");
	c->c_hi[0] = ktab_col(t, "pearson_hi");
	c->c_lo[1] = ktab_col(t, "spearman_lo");
	c->c_hi[1] = ktab_col(t, "spearman_hi");
	c->c_lo[2] = ktab_col(t, "kendall_lo");
	c->c_hi[2] = ktab_col(t, "kendall_hi");
	c->c_slope = ktab_col(t, "slope");
	c->c_icept = ktab_col(t, "intercept");
	c->met = malloc((t->nrows ? t->nrows : 1) * sizeof *c->met);
	c->sc = malloc((t->nrows ? t->nrows : 1) * sizeof *c->sc);
	if (c->met == NULL || c->sc == NULL) {
		tool_error("out of memory");
		return -1;
	}
	for (r = 0; r < t->nrows; r++) {
		const char *m = ktab_cell(t, r, (size_t)c->c_metric);
		const char *s = ktab_cell(t, r, (size_t)c->c_score);

		if (find_name(c->met, c->nm, m) < 0)
			c->met[c->nm++] = m;
		if (find_name(c->sc, c->ns, s) < 0)
			c->sc[c->ns++] = s;
		if (c->nm > 4096 || c->ns > 4096) {
			tool_line_error(tool_name(path), t->line[r],
			    "more than 4096 metrics or scores");
			return -1;
		}
	}
	total = c->nm * c->ns;
	if (total > MAX_PAIRS) {
		tool_error("%s: more than %d metric and score pairs", tool_name(path), MAX_PAIRS);
		return -1;
	}
	if ((c->row = malloc((total ? total : 1) * sizeof *c->row)) == NULL) {
		tool_error("out of memory");
		return -1;
	}
	for (r = 0; r < total; r++)
		c->row[r] = -1;
	for (r = 0; r < t->nrows; r++) {
		const char *m = ktab_cell(t, r, (size_t)c->c_metric);
		const char *s = ktab_cell(t, r, (size_t)c->c_score);
		long *slot = &c->row[(size_t)find_name(c->met, c->nm, m) * c->ns +
		    (size_t)find_name(c->sc, c->ns, s)];

		if (*slot >= 0) {
			tool_line_error(tool_name(path), t->line[r],
			    "duplicate pair '%s' and '%s' (first on line %ld)",
			    ktab_quote(m, q1, sizeof q1), ktab_quote(s, q2, sizeof q2),
			    t->line[*slot]);
			return -1;
		}
		*slot = (long)r;
	}
	return 0;
}

static void
corr_free(struct corr *c)
{
	free(c->met);
	free(c->sc);
	free(c->row);
}

static const char *
cellof(const struct corr *c, size_t m, size_t s, long col)
{
	long r = c->row[m * c->ns + s];

	return r < 0 || col < 0 ? "" : ktab_cell(c->t, (size_t)r, (size_t)col);
}

/* The largest |value| of column COL for score S, or -1 when none. */
static double
best_abs(const struct corr *c, size_t s, long col)
{
	double best = -1, v;
	size_t m;

	for (m = 0; m < c->nm; m++)
		if (ktab_parse_number(cellof(c, m, s, col), &v) == 0 && fabs(v) > best)
			best = fabs(v);
	return best;
}

static int
is_best(const struct corr *c, size_t m, size_t s, long col)
{
	double v, best = best_abs(c, s, col);
	char buf[32], bb[32];

	if (c->nm < 2 || ktab_parse_number(cellof(c, m, s, col), &v) < 0)
		return 0;
	/* equal as printed (two decimals) counts as a tie */
	snprintf(buf, sizeof buf, "%.2f", fabs(v));
	snprintf(bb, sizeof bb, "%.2f", best);
	return strcmp(buf, bb) == 0;
}

static const char *const stat_name[] = { "Pearson", "Spearman", "Kendall" };

/* The table of coefficients: one row per metric, a column per group
 * (covariance, Pearson, Spearman) and score. */
static void
corr_coefficients(FILE *out, const struct corr *c, const char *heading)
{
	size_t m, s, g, ngroups = 0;
	long group[4];
	const char *gname[4];

	if (c->c_cov >= 0) {
		group[ngroups] = c->c_cov;
		gname[ngroups++] = "cov";
	}
	group[ngroups] = c->c_r;
	gname[ngroups++] = "Pearson";
	group[ngroups] = c->c_rho;
	gname[ngroups++] = "Spearman";

	fputs("## ", out);
	md_text(out, heading);
	fputs("\n\n| metric", out);
	for (g = 0; g < ngroups; g++)
		for (s = 0; s < c->ns; s++) {
			fprintf(out, " | %s ", gname[g]);
			md_text(out, c->sc[s]);
		}
	fputs(" |\n|:---", out);
	for (g = 0; g < ngroups * c->ns; g++)
		fputs("|---:", out);
	fputs("|\n", out);
	for (m = 0; m < c->nm; m++) {
		fputs("| ", out);
		md_text(out, c->met[m]);
		for (g = 0; g < ngroups; g++)
			for (s = 0; s < c->ns; s++) {
				int cov = group[g] == c->c_cov;

				fputs(" | ", out);
				md_number(out, cellof(c, m, s, group[g]), cov ? "%.2E" : "%.2f", 3,
				    !cov && is_best(c, m, s, group[g]));
			}
		fputs(" |\n", out);
	}
	fprintf(out, "\nFrom %s. ", tool_name(c->path));
	if (c->c_cov >= 0)
		fputs("cov is the sample covariance (divisor n - 1). ", out);
	fputs("Bold: the largest absolute coefficient for each score.\n\n", out);
}

/* The significance table's heading and alignment rows: the p-value and
 * interval columns the table has. */
static void
significance_head(FILE *out, const struct corr *c)
{
	double level = NAN;
	size_t g;

	if (c->c_level >= 0 && c->t->nrows > 0)
		ktab_parse_number(ktab_cell(c->t, 0, (size_t)c->c_level), &level);
	fputs("### Significance\n\n| metric | score | n | Kendall tau-b", out);
	for (g = 0; g < 3; g++)
		if (c->c_p[g] >= 0)
			fprintf(out, " | p %s", stat_name[g]);
	for (g = 0; g < 3; g++)
		if (c->c_lo[g] >= 0 && c->c_hi[g] >= 0) {
			if (isnan(level))
				fprintf(out, " | %s interval", stat_name[g]);
			else
				fprintf(out, " | %s %g%% interval", stat_name[g], level * 100);
		}
	fputs(" | regression line |\n|:---|:---|---:|---:", out);
	for (g = 0; g < 3; g++)
		if (c->c_p[g] >= 0)
			fputs("|---:", out);
	for (g = 0; g < 3; g++)
		if (c->c_lo[g] >= 0 && c->c_hi[g] >= 0)
			fputs("|:---:", out);
	fputs("|:---|\n", out);
}

/* One row of the significance table: metric M against score S. */
static void
significance_row(FILE *out, const struct corr *c, size_t m, size_t s)
{
	double a, b;
	size_t g;

	fputs("| ", out);
	md_text(out, c->met[m]);
	fputs(" | ", out);
	md_text(out, c->sc[s]);
	fputs(" | ", out);
	md_text(out, cellof(c, m, s, c->c_n));
	fputs(" | ", out);
	md_number(out, cellof(c, m, s, c->c_tau), "%.2f", 3, 0);
	for (g = 0; g < 3; g++)
		if (c->c_p[g] >= 0) {
			fputs(" | ", out);
			md_number(out, cellof(c, m, s, c->c_p[g]), "%.3f", 3, 0);
		}
	for (g = 0; g < 3; g++)
		if (c->c_lo[g] >= 0 && c->c_hi[g] >= 0) {
			const char *lo = cellof(c, m, s, c->c_lo[g]);
			const char *hi = cellof(c, m, s, c->c_hi[g]);

			fputs(" | ", out);
			if (ktab_is_missing(lo) || ktab_is_missing(hi)) {
				md_number(out, lo, "%.2f", 3, 0);
			} else {
				putc('[', out);
				md_number(out, lo, "%.2f", 3, 0);
				fputs(", ", out);
				md_number(out, hi, "%.2f", 3, 0);
				putc(']', out);
			}
		}
	fputs(" | ", out);
	if (ktab_parse_number(cellof(c, m, s, c->c_icept), &a) == 0 &&
	    ktab_parse_number(cellof(c, m, s, c->c_slope), &b) == 0) {
		char sa[64], sb[64];

		fmt_sig(sa, sizeof sa, a, 4);
		fmt_sig(sb, sizeof sb, fabs(b), 4);
		fprintf(out, "y = %s %c %s x", sa, b < 0 ? '-' : '+', sb);
	} else {
		fputs("undefined", out);
	}
	fputs(" |\n", out);
}

/* Significance, intervals and the regression lines, then a note on the
 * methods the table's rows used. */
static void
corr_significance(FILE *out, const struct corr *c)
{
	int any_exact = 0, any_random = 0;
	size_t m, s;

	significance_head(out, c);
	for (m = 0; m < c->nm; m++)
		for (s = 0; s < c->ns; s++) {
			const char *meth = cellof(c, m, s, c->c_method);

			if (c->row[m * c->ns + s] < 0)
				continue;
			any_exact |= strcmp(meth, "exact") == 0;
			any_random |= strcmp(meth, "random") == 0;
			significance_row(out, c, m, s);
		}
	fputs("\n", out);
	if (any_exact || any_random)
		fprintf(out, "p: two-sided permutation test of no association (%s%s%s). ",
		    any_exact ? "exact" : "", any_exact && any_random ? " or " : "",
		    any_random ? "random permutations" : "");
	if (c->c_lo[0] >= 0)
		fputs("Intervals: percentile bootstrap. ", out);
	fputs("Regression lines: least squares of the score on the metric.\n\n", out);
}

static void
corr_section(FILE *out, const struct corr *c, const char *heading)
{
	corr_coefficients(out, c, heading);
	corr_significance(out, c);
}

static int
agreement_section(FILE *out, const ktab *t, const char *path)
{
	static const char *need[] = { "question", "items", "raters", "values", "alpha" };
	long c[5], ci = ktab_col(t, "icc_items"), c1 = ktab_col(t, "icc");
	long ck = ktab_col(t, "icc_mean");
	int icc = ci >= 0 && c1 >= 0 && ck >= 0;
	size_t i, r;

	for (i = 0; i < 5; i++)
		if ((c[i] = ktab_col(t, need[i])) < 0) {
			tool_line_error(tool_name(path), t->header_line,
			    "not kcorr agreement output: no column '%s'", need[i]);
			return -1;
		}
	fputs("## Rater agreement\n\n| question | items | raters | pairable ratings | "
	    "Krippendorff's alpha (interval) |", out);
	if (icc)
		fputs(" items rated by all | ICC(2,1) | ICC(2,k) |", out);
	fputs("\n|:---|---:|---:|---:|---:|", out);
	if (icc)
		fputs("---:|---:|---:|", out);
	putc('\n', out);
	for (r = 0; r < t->nrows; r++) {
		for (i = 0; i < 4; i++) {
			fputs("| ", out);
			md_text(out, ktab_cell(t, r, (size_t)c[i]));
			putc(' ', out);
		}
		fputs("| ", out);
		md_number(out, ktab_cell(t, r, (size_t)c[4]), "%.3f", 3, 0);
		if (icc) {
			fputs(" | ", out);
			md_text(out, ktab_cell(t, r, (size_t)ci));
			fputs(" | ", out);
			md_number(out, ktab_cell(t, r, (size_t)c1), "%.3f", 3, 0);
			fputs(" | ", out);
			md_number(out, ktab_cell(t, r, (size_t)ck), "%.3f", 3, 0);
		}
		fputs(" |\n", out);
	}
	fprintf(out, "\nFrom %s.%s\n\n", tool_name(path), icc ? " ICC: two-way random "
	    "effects, absolute agreement, of one rater (2,1) and of the mean of the "
	    "k raters (2,k), over the items every rater rated." : "");
	return 0;
}

static int
is_video(const char *path, size_t len)
{
	static const char *const ext[] = { ".mp4", ".webm", ".mkv", ".y4m", ".avi" };
	size_t i, n;

	for (i = 0; i < sizeof(ext) / sizeof(ext[0]); i++) {
		n = strlen(ext[i]);
		if (len >= n && strncasecmp(path + len - n, ext[i], n) == 0)
			return 1;
	}
	return 0;
}

static void
figures_section(FILE *out, const struct cmdline *cl)
{
	size_t i;

	if (cl->nfig == 0)
		return;
	fputs("## Figures\n\n", out);
	for (i = 0; i < cl->nfig; i++) {
		const char *arg = cl->figures[i], *eq = strchr(arg, '=');
		const char *base, *dot;
		size_t plen = eq != NULL ? (size_t)(eq - arg) : strlen(arg), k;

		/* Markdown shows images inline; a video can only be linked. */
		fputs(is_video(arg, plen) ? "[" : "![", out);
		if (eq != NULL && eq[1] != '\0') {
			for (k = 1; eq[k] != '\0'; k++) {
				if (eq[k] == '[' || eq[k] == ']' || eq[k] == '\\')
					putc('\\', out);
				putc((unsigned char)eq[k] < 0x20 ? '?' : eq[k], out);
			}
		} else {
			/* the file name without directory and suffix */
			for (base = arg + plen; base > arg && base[-1] != '/'; base--)
				;
			dot = memchr(base, '.', (size_t)(arg + plen - base));
			for (k = 0; base + k < (dot != NULL ? dot : arg + plen); k++) {
				if (base[k] == '[' || base[k] == ']' || base[k] == '\\')
					putc('\\', out);
				putc((unsigned char)base[k] < 0x20 ? '?' : base[k], out);
			}
		}
		fputs("](<", out);
		for (k = 0; k < plen; k++)
			putc(arg[k] == '<' || arg[k] == '>' || (unsigned char)arg[k] < 0x20 ?
			    '?' : arg[k], out);
		fputs(">)\n\n", out);
	}
}

int
main(int argc, char *argv[])
{
	int ost;
	struct cmdline cl;
	ktab *t = NULL, ct, at;
	struct corr corr;
	tool_out *o = NULL;
	FILE *out;
	size_t i, nread = 0;
	int status = EXIT_DATA;

	tool_init(argc, argv);
	parse_command_line(argc, argv, &cl);
	memset(&ct, 0, sizeof ct);
	memset(&at, 0, sizeof at);
	memset(&corr, 0, sizeof corr);
	if ((t = calloc(cl.ntables ? cl.ntables : 1, sizeof *t)) == NULL) {
		tool_error("out of memory");
		return EXIT_DATA;
	}
	for (nread = 0; nread < cl.ntables; nread++) {
		if (ktab_read_path(cl.tables[nread], &t[nread]) < 0)
			goto out;
		for (i = 0; i < cl.nwhere; i++) {
			ktab_err e;

			if (ktab_filter(&t[nread], cl.where[i], cl.where_value[i], &e) < 0) {
				tool_line_error(tool_name(cl.tables[nread]), e.line, "%s", e.msg);
				nread++;
				goto out;
			}
		}
	}
	if (cl.corr != NULL && (ktab_read_path(cl.corr, &ct) < 0 ||
	    corr_index(&corr, &ct, cl.corr) < 0))
		goto out;
	if (cl.agree != NULL && ktab_read_path(cl.agree, &at) < 0)
		goto out;
	if ((ost = tool_out_create(&o, cl.output, 0, 0)) != 0) {
		status = ost;
		goto out;
	}
	out = tool_out_fp(o);
	fputs("# ", out);
	md_text(out, cl.title);
	fputs("\n\n", out);
	if (cl.ntables > 0 && metrics_section(out, &cl, t) < 0)
		goto out;
	if (cl.corr != NULL)
		corr_section(out, &corr, cl.corr_heading);
	if (cl.agree != NULL && agreement_section(out, &at, cl.agree) < 0)
		goto out;
	figures_section(out, &cl);
	status = tool_out_commit(o) < 0 ? EXIT_DATA : EXIT_SUCCESS;
	o = NULL;
out:
	if (o != NULL)
		tool_out_discard(o);
	for (i = 0; i < nread; i++)
		ktab_free(&t[i]);
	free(t);
	corr_free(&corr);
	ktab_free(&ct);
	ktab_free(&at);
	if (status == EXIT_SUCCESS && close_stdout() < 0)
		status = EXIT_DATA;
	return status;
}
