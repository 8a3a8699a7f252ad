/* SPDX-License-Identifier: MIT */
/* kplot.c - figures of metric tables and training logs through gnuplot */
#include <config.h>

#include <ctype.h>
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include "common.h"
#include "options.h"
#include "kcorr-table.h"
#include "stats.h"

#define MAX_SERIES 64
#define MAX_WHERE 8

enum { T_SCATTER, T_EPOCHS, T_LONG };
enum { F_PNG, F_SVG };

struct cmdline {
	int type, format, script, force, inner, logy;
	const char *x, *by, *scores, *table, *output, *title;
	char *ys[MAX_SERIES];
	size_t nys;
	char *where[MAX_WHERE], *where_value[MAX_WHERE];
	size_t nwhere;
	int has_xr, has_yr;
	double xr[2], yr[2];
	long width, height;
};

static void
usage(FILE *fp, int status)
{
	fprintf(fp, "usage: %s [-fgiL] [-t TYPE] [-x COL] [-y LIST] [-b COL] [-s SCORES] "
	    "[-w COL=VALUE] [-T FORMAT] [-l TITLE] [-X LO:HI] [-Y LO:HI] [-W WxH] "
	    "[-o FILE] [TABLE]\n", progname);
	if (status == EXIT_SUCCESS)
		fputs("Plot a metric table or a training log as PNG or SVG with gnuplot.\n\n"
		    "  -t, --type TYPE       scatter (default), epochs or long\n"
		    "  -x, --x COL           column on the x axis (epochs: default the first)\n"
		    "  -y, --y LIST          columns on the y axis (long: column prefixes)\n"
		    "  -b, --by COL          epochs: one curve per value of COL\n"
		    "  -s, --scores FILE     scatter: take the y column from these scores\n"
		    "  -i, --inner           scatter: drop keys missing from either table\n"
		    "  -w, --where COL=VALUE plot only the rows with VALUE in COL\n"
		    "  -T, --format FORMAT   png or svg (default from -o's suffix, else png)\n"
		    "  -g, --script          write the gnuplot script instead of running it\n"
		    "  -l, --title TITLE     title of the figure\n"
		    "  -X, --xrange LO:HI    range of the x axis (either end may be empty)\n"
		    "  -Y, --yrange LO:HI    range of the y axis\n"
		    "  -L, --logy            logarithmic y axis\n"
		    "  -W, --size WxH        size in pixels (default 800x600)\n"
		    "  -f, --force           write binary data even to a terminal\n"
		    "  -o, --output FILE     write to FILE instead of standard output\n"
		    "  -h, --help            display this help and exit\n"
		    "  -V, --version         output version information and exit\n", fp);
	exit(status);
}

static void
bad_value(const char *opt, const char *arg, const char *why)
{
	tool_error("invalid value '%s' for --%s: %s", arg, opt, why);
	exit(EXIT_USAGE);
}

/* "LO:HI" with either end empty (then NaN: gnuplot's autoscale). */
static void
parse_range(const char *opt, const char *arg, double r[2])
{
	char buf[128], *colon;

	if (strlen(arg) >= sizeof buf || (colon = strchr(strcpy(buf, arg), ':')) == NULL)
		bad_value(opt, arg, "expected LO:HI");
	*colon = '\0';
	r[0] = r[1] = NAN;
	if ((buf[0] != '\0' && ktab_parse_number(buf, &r[0]) < 0) ||
	    (colon[1] != '\0' && ktab_parse_number(colon + 1, &r[1]) < 0))
		bad_value(opt, arg, "expected LO:HI");
	if (!isnan(r[0]) && !isnan(r[1]) && r[0] >= r[1])
		bad_value(opt, arg, "LO must be below HI");
}

/* One case per option, then the checks between options: long, but read
 * straight down. */
static void
parse_command_line(int argc, char *argv[], struct cmdline *cl)
{
	static const struct option longopts[] = {
		{ "type",    required_argument, NULL, 't' },
		{ "x",       required_argument, NULL, 'x' },
		{ "y",       required_argument, NULL, 'y' },
		{ "by",      required_argument, NULL, 'b' },
		{ "scores",  required_argument, NULL, 's' },
		{ "inner",   no_argument,       NULL, 'i' },
		{ "where",   required_argument, NULL, 'w' },
		{ "format",  required_argument, NULL, 'T' },
		{ "script",  no_argument,       NULL, 'g' },
		{ "title",   required_argument, NULL, 'l' },
		{ "xrange",  required_argument, NULL, 'X' },
		{ "yrange",  required_argument, NULL, 'Y' },
		{ "logy",    no_argument,       NULL, 'L' },
		{ "size",    required_argument, NULL, 'W' },
		TOOL_LONGOPT_FORCE, TOOL_LONGOPT_OUTPUT,
		TOOL_LONGOPTS_END
	};
	int c, fmt = -1;
	long k;
	char *end;

	memset(cl, 0, sizeof *cl);
	cl->width = 800;
	cl->height = 600;
	while ((c = getopt_long(argc, argv, "t:x:y:b:s:iw:T:gl:X:Y:LW:fo:hV", longopts, NULL)) != -1) {
		switch (c) {
		case 't':
			if (strcmp(optarg, "scatter") == 0)
				cl->type = T_SCATTER;
			else if (strcmp(optarg, "epochs") == 0)
				cl->type = T_EPOCHS;
			else if (strcmp(optarg, "long") == 0)
				cl->type = T_LONG;
			else
				bad_value("type", optarg, "expected scatter, epochs or long");
			break;
		case 'x': cl->x = optarg; break;
		case 'b': cl->by = optarg; break;
		case 'y':
			k = ktab_split_list(optarg, cl->ys + cl->nys, MAX_SERIES - cl->nys);
			if (k < 0)
				bad_value("y", optarg, "empty name or too many columns");
			cl->nys += (size_t)k;
			break;
		case 's': cl->scores = optarg; break;
		case 'i': cl->inner = 1; break;
		case 'w':
			if (cl->nwhere == MAX_WHERE || strchr(optarg, '=') == NULL ||
			    *optarg == '=')
				bad_value("where", optarg, "expected COL=VALUE, at most 8");
			cl->where[cl->nwhere] = optarg;
			cl->where_value[cl->nwhere] = strchr(optarg, '=') + 1;
			cl->where_value[cl->nwhere][-1] = '\0';
			cl->nwhere++;
			break;
		case 'T':
			if (strcmp(optarg, "png") == 0)
				fmt = F_PNG;
			else if (strcmp(optarg, "svg") == 0)
				fmt = F_SVG;
			else
				bad_value("format", optarg, "expected png or svg");
			break;
		case 'g': cl->script = 1; break;
		case 'l': cl->title = optarg; break;
		case 'X': parse_range("xrange", optarg, cl->xr); cl->has_xr = 1; break;
		case 'Y': parse_range("yrange", optarg, cl->yr); cl->has_yr = 1; break;
		case 'L': cl->logy = 1; break;
		case 'W':
			errno = 0;
			cl->width = strtol(optarg, &end, 10);
			if (end == optarg || *end != 'x' || cl->width < 16 || cl->width > 10000)
				bad_value("size", optarg, "expected WxH, 16 to 10000 pixels");
			cl->height = strtol(end + 1, &end, 10);
			if (*end != '\0' || cl->height < 16 || cl->height > 10000)
				bad_value("size", optarg, "expected WxH, 16 to 10000 pixels");
			break;
		default: tool_std_option(c, &cl->output, &cl->force, usage); break;
		}
	}
	if (argc - optind > 1) {
		tool_error("more than one table");
		usage(stderr, EXIT_USAGE);
	}
	cl->table = optind < argc ? argv[optind] : "-";
	if (cl->scores != NULL && strcmp(cl->scores, "-") == 0 && strcmp(cl->table, "-") == 0) {
		tool_error("the table and the scores cannot both be standard input");
		exit(EXIT_USAGE);
	}
	if (cl->type == T_SCATTER && (cl->x == NULL || cl->nys != 1)) {
		tool_error("a scatter plot needs -x COL and one -y COL");
		usage(stderr, EXIT_USAGE);
	}
	if (cl->type != T_EPOCHS && cl->by != NULL) {
		tool_error("-b is for epochs plots");
		usage(stderr, EXIT_USAGE);
	}
	if (cl->type != T_SCATTER && cl->scores != NULL) {
		tool_error("-s is for scatter plots");
		usage(stderr, EXIT_USAGE);
	}
	if (cl->type == T_LONG && cl->nys == 0) {
		tool_error("a long-term plot needs -y with the metric prefixes");
		usage(stderr, EXIT_USAGE);
	}
	if (fmt < 0) {
		size_t n = cl->output != NULL ? strlen(cl->output) : 0;

		fmt = n > 4 && strcmp(cl->output + n - 4, ".svg") == 0 ? F_SVG : F_PNG;
	}
	cl->format = fmt;
}


/* A gnuplot single-quoted string: '' for ', control characters as ?. */
static void
gp_string(FILE *fp, const char *s)
{
	putc('\'', fp);
	for (; *s != '\0'; s++) {
		if (*s == '\'')
			fputs("''", fp);
		else
			putc(iscntrl((unsigned char)*s) ? '?' : *s, fp);
	}
	putc('\'', fp);
}

/* A double-quoted label inside a datablock (no " or \ allowed there). */
static void
gp_label(FILE *fp, const char *s)
{
	putc('"', fp);
	for (; *s != '\0'; s++)
		putc(*s == '"' || *s == '\\' || iscntrl((unsigned char)*s) ? '?' : *s, fp);
	putc('"', fp);
}

static void
gp_number(FILE *fp, double v)
{
	char buf[32];

	if (isnan(v)) {
		fputs("NaN", fp);
		return;
	}
	if (v == 0)
		v = 0;
	/* the shortest of %.15g and %.17g that reads back as V */
	snprintf(buf, sizeof buf, "%.15g", v);
	if (strtod(buf, NULL) != v)
		snprintf(buf, sizeof buf, "%.17g", v);
	fputs(buf, fp);
}

/* NAME, with " (UNIT)" when there is a unit. */
static void
gp_axis(FILE *fp, const char *axis, const char *name, const char *unit)
{
	char buf[512];

	if (unit != NULL && *unit != '\0')
		snprintf(buf, sizeof buf, "%s (%s)", name, unit);
	else
		snprintf(buf, sizeof buf, "%s", name);
	fprintf(fp, "set %s ", axis);
	gp_string(fp, buf);
	putc('\n', fp);
}

static void
gp_range(FILE *fp, const char *axis, const double r[2])
{
	fprintf(fp, "set %s [", axis);
	if (!isnan(r[0]))
		gp_number(fp, r[0]);
	putc(':', fp);
	if (!isnan(r[1]))
		gp_number(fp, r[1]);
	fputs("]\n", fp);
}

static void
gp_preamble(FILE *fp, const struct cmdline *cl, const char *what)
{
	fprintf(fp, "# kplot: %s of %s; the image goes to standard output\n", what,
	    tool_name(cl->table));
	if (cl->format == F_SVG)
		fprintf(fp, "set terminal svg size %ld,%ld noenhanced font 'sans,12' background '#ffffff'\n",
		    cl->width, cl->height);
	else
		fprintf(fp, "set terminal pngcairo size %ld,%ld noenhanced font 'sans,10' background '#ffffff'\n",
		    cl->width, cl->height);
	fputs("set encoding utf8\nset grid\n", fp);
	if (cl->has_xr)
		gp_range(fp, "xrange", cl->xr);
	if (cl->has_yr)
		gp_range(fp, "yrange", cl->yr);
	if (cl->logy)
		fputs("set logscale y\n", fp);
}

static int
scatter(FILE *fp, const struct cmdline *cl, const ktab *t, const ktab *s)
{
	char *mets[2], *qs[1], title[512];
	kjoin j;
	kjoin_err je;
	double *x = NULL, *y = NULL, r = 0, rho = 0, slope = 0, icept = 0;
	const char *yname, *yunit;
	size_t i, n = 0;
	int rc_r, rc_rho, rc_l, rc = -1;
	stats_work *w = NULL;

	mets[0] = (char *)cl->x;
	mets[1] = cl->ys[0];
	qs[0] = cl->ys[0];
	if (kjoin_build(&j, t, s, mets, s != NULL ? 1 : 2, qs, s != NULL ? 1 : 0,
	    cl->inner, &je) < 0) {
		const char *f = tool_name(je.which == KJOIN_METRICS ? cl->table : cl->scores);

		if (je.e.line > 0)
			tool_line_error(f, je.e.line, "%s", je.e.msg);
		else
			tool_frame_error(f, -1, "%s", je.e.msg);
		return -1;
	}
	yname = s != NULL ? j.sc[0] : j.met[1];
	yunit = s != NULL ? "" : j.met_unit[1];
	x = malloc((j.n ? j.n : 1) * sizeof *x);
	y = malloc((j.n ? j.n : 1) * sizeof *y);
	w = stats_work_new(j.n ? j.n : 1);
	if (x == NULL || y == NULL || w == NULL) {
		tool_error("out of memory");
		goto out;
	}
	gp_preamble(fp, cl, "scatter plot");
	fputs("$points << EOD\n", fp);
	for (i = 0; i < j.n; i++) {
		double xv = j.mv[i * j.nmet], yv = s != NULL ? j.sv[i] : j.mv[i * j.nmet + 1];

		if (isnan(xv) || isnan(yv))
			continue;
		x[n] = xv;
		y[n] = yv;
		n++;
		gp_number(fp, xv);
		putc(' ', fp);
		gp_number(fp, yv);
		putc(' ', fp);
		gp_label(fp, j.key[i]);
		putc('\n', fp);
	}
	fputs("EOD\n", fp);
	rc_r = stats_pearson(x, y, n, &r);
	rc_rho = stats_spearman(x, y, n, &rho, w);
	rc_l = stats_linreg(x, y, n, &slope, &icept);
	if (cl->title != NULL) {
		snprintf(title, sizeof title, "%s", cl->title);
	} else if (rc_r == STATS_OK && rc_rho == STATS_OK) {
		snprintf(title, sizeof title, "%s against %s: Pearson %.2f, Spearman %.2f, n = %zu",
		    yname, j.met[0], r == 0 ? 0 : r, rho == 0 ? 0 : rho, n);
	} else {
		snprintf(title, sizeof title, "%s against %s: n = %zu", yname, j.met[0], n);
	}
	fputs("set title ", fp);
	gp_string(fp, title);
	putc('\n', fp);
	gp_axis(fp, "xlabel", j.met[0], j.met_unit[0]);
	gp_axis(fp, "ylabel", yname, yunit);
	fputs("set key bottom left box opaque\n"
	    "set offsets graph 0.08, graph 0.08, graph 0.12, graph 0.12\n", fp);
	if (n == 0) {
		tool_error("%s: no complete points to plot", tool_name(cl->table));
		goto out;
	}
	fputs("plot $points using 1:2 with points pt 7 ps 1.5 lc rgb '#1f77b4' title 'items', \\\n"
	    "     $points using 1:2:3 with labels offset char 0,1 notitle", fp);
	if (rc_l == STATS_OK) {
		char eq[128];

		snprintf(eq, sizeof eq, "y = %.4g %c %.4g x", icept == 0 ? 0 : icept,
		    slope < 0 ? '-' : '+', fabs(slope));
		fputs(", \\\n     ", fp);
		gp_number(fp, icept);
		fputs(" + ", fp);
		gp_number(fp, slope);
		fputs(" * x with lines lw 2 lc rgb '#d62728' title ", fp);
		gp_string(fp, eq);
	} else {
		tool_warn("%s: '%s' is constant or has fewer than 2 points: no regression line",
		    tool_name(cl->table), j.met[0]);
	}
	fputs("\n", fp);
	rc = 0;
out:
	free(x);
	free(y);
	stats_work_free(w);
	kjoin_free(&j);
	return rc;
}

/* Columns of a long-term plot: PREFIX followed by one of "._-@" and more. */
static int
long_match(const char *name, const char *prefix)
{
	size_t n = strlen(prefix);

	return strncmp(name, prefix, n) == 0 && name[n] != '\0' &&
	    strchr("._-@", name[n]) != NULL && name[n + 1] != '\0';
}

/* The curves of an epochs or long-term plot: the x column, the y columns
 * with their titles, and the groups of --by in order of first appearance
 * (one group of all rows without it). */
struct curveset {
	long xc, bc;
	size_t col[KTAB_MAX_COLS], ncol;
	const char *label[KTAB_MAX_COLS];
	const char *gval[MAX_SERIES];
	size_t ng;
};

/* Finds the y columns: -y's names (long-term: the columns of each prefix
 * and a duration), or else ktrain's losses, or else every column. */
static int
curve_columns(const struct cmdline *cl, const ktab *t, struct curveset *cs)
{
	size_t i, k;
	char q[48];

	if (cl->type == T_EPOCHS && cl->nys == 0) {
		/* ktrain's log: loss and val_loss, not step, lr and seconds */
		long cl_loss = ktab_col(t, "loss"), cl_val = ktab_col(t, "val_loss");
		int losses = (cl_loss > 0 && cl_loss != cs->xc) ||
		    (cl_val > 0 && cl_val != cs->xc);

		for (i = 0; i < t->ncols; i++) {
			if (i == 0 || (long)i == cs->xc || (long)i == cs->bc ||
			    (losses && (long)i != cl_loss && (long)i != cl_val))
				continue;
			cs->label[cs->ncol] = t->name[i];
			cs->col[cs->ncol++] = i;
		}
	} else if (cl->type == T_EPOCHS) {
		for (k = 0; k < cl->nys; k++) {
			long c = ktab_col(t, cl->ys[k]);

			if (c < 0) {
				tool_line_error(tool_name(cl->table), t->header_line,
				    "no column '%s'", ktab_quote(cl->ys[k], q, sizeof q));
				return -1;
			}
			cs->label[cs->ncol] = t->name[c];
			cs->col[cs->ncol++] = (size_t)c;
		}
	} else {
		for (k = 0; k < cl->nys; k++) {
			size_t before = cs->ncol;

			for (i = 0; i < t->ncols; i++)
				if ((long)i != cs->xc && long_match(t->name[i], cl->ys[k])) {
					cs->label[cs->ncol] = cl->nys > 1 ? t->name[i] :
					    t->name[i] + strlen(cl->ys[k]) + 1;
					cs->col[cs->ncol++] = i;
				}
			if (cs->ncol == before) {
				tool_line_error(tool_name(cl->table), t->header_line,
				    "no column is named '%s' and a duration (like %s.20s)",
				    ktab_quote(cl->ys[k], q, sizeof q), q);
				return -1;
			}
		}
	}
	if (cs->ncol == 0) {
		tool_line_error(tool_name(cl->table), t->header_line, "nothing to plot");
		return -1;
	}
	if (cs->ncol > MAX_SERIES) {
		tool_error("%s: more than %d curves", tool_name(cl->table), MAX_SERIES);
		return -1;
	}
	return 0;
}

/* The groups of --by's column, in order of first appearance. */
static int
curve_groups(const struct cmdline *cl, const ktab *t, struct curveset *cs)
{
	size_t r, g;

	cs->ng = 0;
	for (r = 0; r < t->nrows; r++) {
		const char *v = ktab_cell(t, r, (size_t)cs->bc);

		for (g = 0; g < cs->ng && strcmp(cs->gval[g], v) != 0; g++)
			;
		if (g < cs->ng)
			continue;
		if (cs->ng == MAX_SERIES || (cs->ng + 1) * cs->ncol > MAX_SERIES) {
			tool_error("%s: more than %d curves", tool_name(cl->table), MAX_SERIES);
			return -1;
		}
		cs->gval[cs->ng++] = v;
	}
	return 0;
}

/* One data block per group: x, then the y columns, rows without an x
 * left out. */
static int
curve_data(FILE *fp, const struct cmdline *cl, const ktab *t,
    const struct curveset *cs)
{
	size_t r, k, g;
	ktab_err e;

	for (g = 0; g < cs->ng; g++) {
		if (cs->bc >= 0)
			fprintf(fp, "$log%zu << EOD\n", g + 1);
		else
			fputs("$log << EOD\n", fp);
		for (r = 0; r < t->nrows; r++) {
			double v;

			if (cs->bc >= 0 &&
			    strcmp(ktab_cell(t, r, (size_t)cs->bc), cs->gval[g]) != 0)
				continue;
			if (ktab_number(t, r, (size_t)cs->xc, &v, &e) < 0) {
				tool_line_error(tool_name(cl->table), e.line, "%s", e.msg);
				return -1;
			}
			if (isnan(v))
				continue;
			gp_number(fp, v);
			for (k = 0; k < cs->ncol; k++) {
				if (ktab_number(t, r, cs->col[k], &v, &e) < 0) {
					tool_line_error(tool_name(cl->table), e.line, "%s", e.msg);
					return -1;
				}
				putc(' ', fp);
				gp_number(fp, v);
			}
			putc('\n', fp);
		}
		fputs("EOD\n", fp);
	}
	return 0;
}

/* The title, the axes and one line per column and group. */
static void
curve_plot(FILE *fp, const struct cmdline *cl, const ktab *t,
    const struct curveset *cs)
{
	size_t k, g;

	fputs("set title ", fp);
	if (cl->title != NULL) {
		gp_string(fp, cl->title);
	} else if (cl->type == T_LONG) {
		char buf[256];

		snprintf(buf, sizeof buf, "%s over epochs, by duration", cl->ys[0]);
		gp_string(fp, buf);
	} else {
		gp_string(fp, "metrics over epochs");
	}
	putc('\n', fp);
	gp_axis(fp, "xlabel", t->name[cs->xc], t->unit[cs->xc]);
	if (cl->type == T_LONG && cl->nys == 1)
		gp_axis(fp, "ylabel", cl->ys[0], t->unit[cs->col[0]]);
	else if (cs->ncol == 1)
		gp_axis(fp, "ylabel", t->name[cs->col[0]], t->unit[cs->col[0]]);
	fputs("set key top right box opaque\nplot ", fp);
	for (g = 0; g < cs->ng; g++)
		for (k = 0; k < cs->ncol; k++) {
			char buf[512];

			fputs(g + k ? ", \\\n     " : "", fp);
			if (cs->bc < 0) {
				fprintf(fp, "$log using 1:%zu with lines lw 2 title ", k + 2);
				gp_string(fp, cs->label[k]);
				continue;
			}
			fprintf(fp, "$log%zu using 1:%zu with lines lw 2 title ", g + 1, k + 2);
			if (cs->ncol > 1)
				snprintf(buf, sizeof buf, "%s, %s %s", cs->label[k],
				    t->name[cs->bc], cs->gval[g]);
			else
				snprintf(buf, sizeof buf, "%s %s", t->name[cs->bc],
				    cs->gval[g]);
			gp_string(fp, buf);
		}
	fputs("\n", fp);
}

static int
curves(FILE *fp, const struct cmdline *cl, const ktab *t)
{
	struct curveset cs;
	char q[48];

	cs.xc = 0;
	cs.bc = -1;
	cs.ncol = 0;
	cs.ng = 1;
	if (cl->x != NULL && (cs.xc = ktab_col(t, cl->x)) < 0) {
		tool_line_error(tool_name(cl->table), t->header_line, "no column '%s'",
		    ktab_quote(cl->x, q, sizeof q));
		return -1;
	}
	if (cl->by != NULL && ((cs.bc = ktab_col(t, cl->by)) < 0 || cs.bc == cs.xc)) {
		tool_line_error(tool_name(cl->table), t->header_line, cs.bc < 0 ?
		    "no column '%s'" : "'%s' is the x column", ktab_quote(cl->by, q, sizeof q));
		return -1;
	}
	if (curve_columns(cl, t, &cs) < 0 ||
	    (cs.bc >= 0 && curve_groups(cl, t, &cs) < 0))
		return -1;
	gp_preamble(fp, cl, cl->type == T_EPOCHS ? "metrics over epochs" :
	    "long-term metrics over epochs");
	if (curve_data(fp, cl, t, &cs) < 0)
		return -1;
	curve_plot(fp, cl, t, &cs);
	return 0;
}

/*
 * Runs gnuplot on SCRIPT (LEN bytes) and copies what it prints to OUT.
 * gnuplot exits 0 even when it cannot write its picture (a full disk,
 * /dev/full), so it never writes OUT itself: it reads the script from an
 * unlinked temporary file and prints into a pipe, and kplot's own writes
 * (checked here and by tool_out_commit) carry the errors.
 */
static int
run_gnuplot(const char *script, size_t len, FILE *out, const char *name)
{
	const char *prog = getenv("GNUPLOT");
	char buf[65536];
	int fds[2], status, sfd, ok = 0;
	uint64_t total = 0;
	FILE *sf;
	ssize_t n;
	pid_t pid;

	if (prog == NULL || *prog == '\0')
		prog = "gnuplot";
	if ((sf = tmpfile()) == NULL) {
		tool_syserror("cannot make a temporary file");
		return -1;
	}
	if (fwrite(script, 1, len, sf) != len || fflush(sf) != 0 ||
	    fseek(sf, 0, SEEK_SET) != 0) {
		tool_syserror("cannot write a temporary file");
		fclose(sf);
		return -1;
	}
	sfd = fileno(sf);
	if (pipe(fds) < 0) {
		tool_syserror("pipe");
		fclose(sf);
		return -1;
	}
	fflush(stderr);
	if ((pid = fork()) < 0) {
		tool_syserror("fork");
		close(fds[0]);
		close(fds[1]);
		fclose(sf);
		return -1;
	}
	if (pid == 0) {
		close(fds[0]);
		if (dup2(sfd, 0) < 0 || dup2(fds[1], 1) < 0)
			_exit(127);
		close(fds[1]);
		execlp(prog, prog, (char *)NULL);
		tool_syserror("cannot run '%s'", prog);
		_exit(127);
	}
	close(fds[1]);
	fclose(sf);
	for (;;) {
		n = read(fds[0], buf, sizeof buf);
		if (n < 0 && errno == EINTR)
			continue;
		if (n <= 0)
			break;
		total += (uint64_t)n;
		/* After a write error, keep draining so gnuplot can finish. */
		if (ok == 0 && fwrite(buf, 1, (size_t)n, out) != (size_t)n)
			ok = errno ? errno : EIO;
	}
	if (n < 0)
		ok = ok ? ok : errno;
	close(fds[0]);
	while (waitpid(pid, &status, 0) < 0)
		if (errno != EINTR) {
			tool_syserror("waitpid");
			return -1;
		}
	if (WIFSIGNALED(status)) {
		tool_error("'%s' was killed by signal %d", prog, WTERMSIG(status));
		return -1;
	}
	if (WEXITSTATUS(status) == 127)
		return -1;	/* reported by the child */
	if (WEXITSTATUS(status) != 0) {
		tool_error("'%s' failed with exit status %d", prog, WEXITSTATUS(status));
		return -1;
	}
	if (ok != 0) {
		errno = ok;
		tool_syserror("%s: write error", name);
		return -1;
	}
	if (total == 0) {
		tool_error("'%s' wrote no image", prog);
		return -1;
	}
	return 0;
}

int
main(int argc, char *argv[])
{
	int ost;
	struct cmdline cl;
	ktab t, s;
	tool_out *o = NULL;
	char *script = NULL;
	size_t len = 0, i;
	FILE *mem;
	int rc, status = EXIT_DATA;

	tool_init(argc, argv);
	parse_command_line(argc, argv, &cl);
	memset(&s, 0, sizeof s);
	if (ktab_read_path(cl.table, &t) < 0)
		return EXIT_DATA;
	if (cl.scores != NULL && ktab_read_path(cl.scores, &s) < 0) {
		ktab_free(&t);
		return EXIT_DATA;
	}
	for (i = 0; i < cl.nwhere; i++) {
		ktab_err e;
		long n = ktab_filter(&t, cl.where[i], cl.where_value[i], &e);

		if (n < 0) {
			tool_line_error(tool_name(cl.table), e.line, "%s", e.msg);
			goto out;
		}
		if (n == 0) {
			tool_frame_error(tool_name(cl.table), -1, "no row has %s = %s",
			    cl.where[i], cl.where_value[i]);
			goto out;
		}
	}
	if ((mem = open_memstream(&script, &len)) == NULL) {
		tool_syserror("open_memstream");
		goto out;
	}
	if (cl.type == T_SCATTER)
		rc = scatter(mem, &cl, &t, cl.scores != NULL ? &s : NULL);
	else
		rc = curves(mem, &cl, &t);
	if (fclose(mem) != 0 || script == NULL) {
		tool_error("out of memory");
		goto out;
	}
	if (rc < 0)
		goto out;
	if ((ost = tool_out_create(&o, cl.output, !cl.script && cl.format == F_PNG,
	    cl.force)) != 0) {
		status = ost;
		goto out;
	}
	if (cl.script)
		rc = fwrite(script, 1, len, tool_out_fp(o)) == len ? 0 : -1;
	else
		rc = run_gnuplot(script, len, tool_out_fp(o), tool_out_name(o));
	if (rc < 0) {
		tool_out_discard(o);
		o = NULL;
		goto out;
	}
	status = tool_out_commit(o) < 0 ? EXIT_DATA : EXIT_SUCCESS;
	o = NULL;
out:
	free(script);
	ktab_free(&t);
	ktab_free(&s);
	if (status == EXIT_SUCCESS && close_stdout() < 0)
		status = EXIT_DATA;
	return status;
}
