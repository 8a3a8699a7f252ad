/* SPDX-License-Identifier: MIT */
/* kcorr.c - correlate metric columns with human scores */
#include <config.h>

#include <getopt.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common.h"
#include "options.h"
#include "kcorr-table.h"
#include "stats.h"

#define MAX_SELECT 256
#define MAX_WHERE 8

struct cmdline {
	const char *scores, *metrics, *output, *agreement;
	char *mets[MAX_SELECT], *qs[MAX_SELECT];
	size_t nmets, nqs;
	char *where[MAX_WHERE], *where_value[MAX_WHERE];
	size_t nwhere;
	int inner;
	long boot, exact, perms;
	double level;
	unsigned long seed;
};

static void
usage(FILE *fp, int status)
{
	fprintf(fp, "usage: %s -s SCORES [-i] [-w COL=VALUE] [-m LIST] [-q LIST] "
	    "[-a FILE] [-b N] [-c LEVEL] [-e N] [-n N] [-S SEED] [-o FILE] [METRICS]\n",
	    progname);
	if (status == EXIT_SUCCESS)
		fputs("Correlate metric columns with human scores: covariance, Pearson,\n"
		    "Spearman, Kendall, permutation p-values, bootstrap intervals.\n\n"
		    "  -s, --scores FILE       scores: item, question, rater, score rows, or\n"
		    "                          a key column and averaged score columns\n"
		    "  -i, --inner             drop keys missing from either table\n"
		    "  -w, --where COL=VALUE   use only the metric rows with VALUE in COL\n"
		    "  -m, --metrics LIST      metric columns to use (default all)\n"
		    "  -q, --questions LIST    score columns to use (default all)\n"
		    "  -a, --agreement FILE    write rater agreement (Krippendorff's alpha) to FILE\n"
		    "  -b, --bootstrap N       bootstrap resamples (default 2000, 0 for none)\n"
		    "  -c, --confidence LEVEL  interval level (default 0.95)\n"
		    "  -e, --exact N           exact permutation test up to N points (default 8)\n"
		    "  -n, --permutations N    random permutations above that (default 10000)\n"
		    "  -S, --seed SEED         seed of the resampling (default 1)\n"
		    "  -o, --output FILE       write to FILE instead of standard output\n"
		    "  -h, --help              display this help and exit\n"
		    "  -V, --version           output version information and exit\n", fp);
	exit(status);
}

static void
add_list(char *arg, char **names, size_t *n, const char *opt)
{
	long k = ktab_split_list(arg, names + *n, MAX_SELECT - *n);

	if (k < 0) {
		tool_error("invalid value '%s' for --%s: empty name or more than %d",
		    arg, opt, MAX_SELECT);
		exit(EXIT_USAGE);
	}
	*n += (size_t)k;
}

static void
parse_command_line(int argc, char *argv[], struct cmdline *cl)
{
	static const struct option longopts[] = {
		{ "scores",       required_argument, NULL, 's' },
		{ "inner",        no_argument,       NULL, 'i' },
		{ "where",        required_argument, NULL, 'w' },
		{ "metrics",      required_argument, NULL, 'm' },
		{ "questions",    required_argument, NULL, 'q' },
		{ "agreement",    required_argument, NULL, 'a' },
		{ "bootstrap",    required_argument, NULL, 'b' },
		{ "confidence",   required_argument, NULL, 'c' },
		{ "exact",        required_argument, NULL, 'e' },
		{ "permutations", required_argument, NULL, 'n' },
		{ "seed",         required_argument, NULL, 'S' },
		TOOL_LONGOPT_OUTPUT,
		TOOL_LONGOPTS_END
	};
	int c;

	memset(cl, 0, sizeof *cl);
	cl->boot = 2000;
	cl->exact = 8;
	cl->perms = 10000;
	cl->level = 0.95;
	cl->seed = 1;
	while ((c = getopt_long(argc, argv, "s:iw:m:q:a:b:c:e:n:S:o:hV", longopts, NULL)) != -1) {
		switch (c) {
		case 's': cl->scores = optarg; break;
		case 'i': cl->inner = 1; break;
		case 'w': opt_where(optarg, cl->where, cl->where_value, &cl->nwhere, MAX_WHERE); break;
		case 'm': add_list(optarg, cl->mets, &cl->nmets, "metrics"); break;
		case 'q': add_list(optarg, cl->qs, &cl->nqs, "questions"); break;
		case 'a': cl->agreement = optarg; break;
		case 'b': cl->boot = opt_long("bootstrap", optarg, 0, 1000000); break;
		case 'c': cl->level = opt_double("confidence", optarg, 0.5, 0.9999); break;
		case 'e': cl->exact = opt_long("exact", optarg, 0, STATS_EXACT_LIMIT); break;
		case 'n': cl->perms = opt_long("permutations", optarg, 0, 100000000); break;
		case 'S': cl->seed = (unsigned long)opt_long("seed", optarg, 0, LONG_MAX); break;
		default: tool_std_option(c, &cl->output, NULL, usage); break;
		}
	}
	if (cl->scores == NULL) {
		tool_error("no scores file; use -s FILE");
		usage(stderr, EXIT_USAGE);
	}
	if (argc - optind > 1) {
		tool_error("more than one metric table");
		usage(stderr, EXIT_USAGE);
	}
	cl->metrics = optind < argc ? argv[optind] : "-";
	if (strcmp(cl->metrics, "-") == 0 && strcmp(cl->scores, "-") == 0) {
		tool_error("the metrics and the scores cannot both be standard input");
		exit(EXIT_USAGE);
	}
}

/*
 * Columns of kmetric(1)'s long-term tables that say what was measured
 * (the window asked for, the duration and frames it had), not how well:
 * correlating them with scores would only say which rollouts were longer.
 */
static int
descriptive(const char *name)
{
	static const char *const names[] = { "window_s", "dur_s", "frames" };
	size_t i;

	for (i = 0; i < sizeof(names) / sizeof(names[0]); i++)
		if (strcmp(name, names[i]) == 0)
			return 1;
	return 0;
}

/*
 * Keeps the metric rows that --where selects; without -m, the metrics are
 * then every column but the key, the --where columns and the descriptive
 * ones.
 */
static int
apply_where(struct cmdline *cl, ktab *t)
{
	ktab_err e;
	size_t i, c;

	for (i = 0; i < cl->nwhere; i++) {
		long n = ktab_filter(t, cl->where[i], cl->where_value[i], &e);

		if (n < 0) {
			tool_line_error(tool_name(cl->metrics), e.line, "%s", e.msg);
			return -1;
		}
		if (n == 0) {
			tool_frame_error(tool_name(cl->metrics), -1, "no row has %s = %s",
			    cl->where[i], cl->where_value[i]);
			return -1;
		}
	}
	if (cl->nmets > 0)
		return 0;
	for (c = 1; c < t->ncols && cl->nmets < MAX_SELECT; c++) {
		for (i = 0; i < cl->nwhere && strcmp(t->name[c], cl->where[i]) != 0; i++)
			;
		if (i == cl->nwhere && !descriptive(t->name[c]))
			cl->mets[cl->nmets++] = t->name[c];
	}
	if (cl->nmets == 0) {
		tool_line_error(tool_name(cl->metrics), t->header_line, "no metric column");
		return -1;
	}
	if (c < t->ncols) {
		tool_line_error(tool_name(cl->metrics), t->header_line,
		    "more than %d metric columns; choose some with -m", MAX_SELECT);
		return -1;
	}
	return 0;
}


/* A number as kcorr prints it: %.6g, "undefined" when CODE says so. */
static const char *
num(char *buf, double v, int code)
{
	if (code != STATS_OK)
		return "undefined";
	if (v == 0)
		v = 0;	/* no "-0" */
	snprintf(buf, 32, "%.6g", v);
	return buf;
}

static void
warn_undefined(int code, const char *met, const char *sc)
{
	switch (code) {
	case STATS_U_FEW:
		tool_warn("'%s' and '%s' have fewer than 2 complete pairs: "
		    "correlations are undefined", met, sc);
		break;
	case STATS_U_CONST_X:
		tool_warn("'%s' is constant: correlations with '%s' are undefined",
		    met, sc);
		break;
	case STATS_U_CONST_Y:
		tool_warn("'%s' is constant: correlations with '%s' are undefined",
		    sc, met);
		break;
	default:
		break;
	}
}

static void
correlate(FILE *out, const kjoin *j, const struct cmdline *cl, double *x,
    double *y, double *buf, stats_work *w)
{
	size_t a, b, i;

	fprintf(out, "# kcorr: cov is the sample covariance (divisor n - 1), as in the thesis' Table 11.4\n"
	    "# p: two-sided permutation test, exact up to %ld points, else %ld random permutations\n"
	    "# lo, hi: percentile bootstrap interval, %ld resamples, seed %lu\n",
	    cl->exact, cl->perms, cl->boot, cl->seed);
	fputs("metric\tscore\tn\tcov\tpearson\tspearman\tkendall\tp_pearson\t"
	    "p_spearman\tp_kendall\tp_method\tlevel\tpearson_lo\tpearson_hi\t"
	    "spearman_lo\tspearman_hi\tkendall_lo\tkendall_hi\tslope\tintercept\n", out);
	for (a = 0; a < j->nmet; a++) {
		for (b = 0; b < j->nsc; b++) {
			double cov = 0, r[STATS_NCORR] = { 0 }, p[STATS_NCORR] = { 0 };
			double lo[STATS_NCORR] = { 0 }, hi[STATS_NCORR] = { 0 };
			double slope = 0, icept = 0, ks;
			int cc, rc[STATS_NCORR], pc[STATS_NCORR], bc[STATS_NCORR], lc, k;
			char nb[20][32];
			rng_state g;
			size_t n = 0;
			uint64_t np;

			for (i = 0; i < j->n; i++) {
				double mv = j->mv[i * j->nmet + a], sv = j->sv[i * j->nsc + b];

				if (isnan(mv) || isnan(sv))
					continue;
				x[n] = mv;
				y[n] = sv;
				n++;
			}
			cc = stats_covariance(x, y, n, &cov);
			rc[STATS_PEARSON] = stats_pearson(x, y, n, &r[STATS_PEARSON]);
			rc[STATS_SPEARMAN] = stats_spearman(x, y, n, &r[STATS_SPEARMAN], w);
			rc[STATS_KENDALL] = stats_kendall(x, y, n, &r[STATS_KENDALL], &ks, w);
			rng_seed(&g, (uint64_t)cl->seed ^ UINT64_C(0x5bd1e9955bd1e995));
			np = stats_permutation(x, y, n, (size_t)cl->exact, (uint64_t)cl->perms,
			    &g, p, pc, w);
			rng_seed(&g, (uint64_t)cl->seed);
			stats_bootstrap(x, y, n, (size_t)cl->boot, cl->level, &g, lo, hi,
			    bc, buf, w);
			lc = stats_linreg(x, y, n, &slope, &icept);
			warn_undefined(rc[STATS_PEARSON], j->met[a], j->sc[b]);
			for (k = 0; k < STATS_NCORR; k++)
				if (bc[k] == STATS_U_RESAMPLES)
					tool_warn("'%s' and '%s': most bootstrap resamples are "
					    "constant: intervals are undefined", j->met[a], j->sc[b]);
			fprintf(out, "%s\t%s\t%zu\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%g\t"
			    "%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n",
			    j->met[a], j->sc[b], n, num(nb[0], cov, cc),
			    num(nb[1], r[0], rc[0]), num(nb[2], r[1], rc[1]),
			    num(nb[3], r[2], rc[2]), num(nb[4], p[0], pc[0]),
			    num(nb[5], p[1], pc[1]), num(nb[6], p[2], pc[2]),
			    np == 0 ? "undefined" : n <= (size_t)cl->exact ? "exact" : "random",
			    cl->level,
			    num(nb[7], lo[0], bc[0]), num(nb[8], hi[0], bc[0]),
			    num(nb[9], lo[1], bc[1]), num(nb[10], hi[1], bc[1]),
			    num(nb[11], lo[2], bc[2]), num(nb[12], hi[2], bc[2]),
			    num(nb[13], slope, lc), num(nb[14], icept, lc));
		}
	}
}

/*
 * Rater agreement per question, as comments in OUT and a table in AG:
 * Krippendorff's alpha over every rating, and the ICCs over the items
 * that every rater of the question rated.  M holds 2 N x NRATERS values.
 */
static void
agreement(FILE *out, FILE *ag, const kjoin *j, double *m)
{
	size_t q, i, r, nr = j->nraters;
	double *c = m + j->n * nr;

	if (ag != NULL)
		fputs("question\titems\traters\tvalues\talpha\ticc_items\ticc\ticc_mean\n", ag);
	for (q = 0; q < j->nsc; q++) {
		size_t raters = 0, pairable = 0, complete = 0, k;
		double alpha = 0, icc1 = 0, icck = 0;
		int code, icode;
		char nb[3][32];
		const char *sa, *s1, *sk;

		for (i = 0; i < j->n * nr; i++)
			m[i] = j->rv[q * j->n * nr + i];
		/* the raters of this question, compacted to the left */
		for (r = 0; r < nr; r++) {
			for (i = 0; i < j->n && isnan(m[i * nr + r]); i++)
				;
			if (i == j->n)
				continue;
			for (i = 0; i < j->n; i++)
				m[i * nr + raters] = m[i * nr + r];
			raters++;
		}
		for (i = 0; i < j->n; i++)
			for (r = raters; r < nr; r++)
				m[i * nr + r] = NAN;
		code = stats_kalpha_interval(m, j->n, nr, &alpha, &pairable);
		for (i = 0; i < j->n; i++) {
			for (k = 0; k < raters && !isnan(m[i * nr + k]); k++)
				;
			if (k < raters || raters == 0)
				continue;
			memcpy(c + complete * raters, m + i * nr, raters * sizeof *c);
			complete++;
		}
		icode = stats_icc2(c, complete, raters, &icc1, &icck);
		if (code != STATS_OK)
			tool_warn("'%s': rater agreement is undefined: %s", j->sc[q],
			    code == STATS_U_FEW ? "fewer than 2 pairable ratings" :
			    "all ratings are equal");
		sa = num(nb[0], alpha, code);
		s1 = num(nb[1], icc1, icode);
		sk = num(nb[2], icck, icode);
		fprintf(out, "# agreement %s: Krippendorff's alpha (interval) %s, "
		    "%zu items, %zu raters, %zu pairable ratings\n", j->sc[q], sa, j->n,
		    raters, pairable);
		fprintf(out, "# agreement %s: ICC(2,1) %s, ICC(2,%zu) %s, %zu items rated "
		    "by all %zu raters\n", j->sc[q], s1, raters, sk, complete, raters);
		if (ag != NULL)
			fprintf(ag, "%s\t%zu\t%zu\t%zu\t%s\t%zu\t%s\t%s\n", j->sc[q], j->n,
			    raters, pairable, sa, complete, s1, sk);
	}
}

int
main(int argc, char *argv[])
{
	int ost;
	struct cmdline cl;
	ktab mt, st;
	kjoin j;
	kjoin_err je;
	tool_out *o = NULL, *ao = NULL;
	stats_work *w = NULL;
	double *x = NULL, *y = NULL, *buf = NULL, *m = NULL;
	int status = EXIT_DATA;

	tool_init(argc, argv);
	parse_command_line(argc, argv, &cl);
	if (ktab_read_path(cl.metrics, &mt) < 0)
		return EXIT_DATA;
	if (ktab_read_path(cl.scores, &st) < 0) {
		ktab_free(&mt);
		return EXIT_DATA;
	}
	memset(&j, 0, sizeof j);
	if (apply_where(&cl, &mt) < 0)
		goto out;
	if (kjoin_build(&j, &mt, &st, cl.mets, cl.nmets, cl.qs, cl.nqs, cl.inner, &je) < 0) {
		const char *f = tool_name(je.which == KJOIN_METRICS ? cl.metrics : cl.scores);

		if (je.e.line > 0)
			tool_line_error(f, je.e.line, "%s", je.e.msg);
		else
			tool_frame_error(f, -1, "%s", je.e.msg);
		goto out;
	}
	if (j.n == 0) {
		tool_error("no key is in both '%s' and '%s'", tool_name(cl.metrics),
		    tool_name(cl.scores));
		goto out;
	}
	if (cl.agreement != NULL && j.nraters == 0) {
		tool_error("%s: no per-rater scores for --agreement (columns item, "
		    "question, rater, score)", tool_name(cl.scores));
		goto out;
	}
	w = stats_work_new(j.n);
	x = malloc(j.n * sizeof *x);
	y = malloc(j.n * sizeof *y);
	buf = malloc((size_t)(cl.boot ? cl.boot : 1) * STATS_NCORR * sizeof *buf);
	if (j.nraters > 0)
		m = malloc(2 * j.n * j.nraters * sizeof *m);
	if (w == NULL || x == NULL || y == NULL || buf == NULL ||
	    (j.nraters > 0 && m == NULL)) {
		tool_error("out of memory");
		goto out;
	}
	if ((ost = tool_out_create(&o, cl.output, 0, 0)) != 0) {
		status = ost;
		goto out;
	}
	if (cl.agreement != NULL && (ost = tool_out_create(&ao, cl.agreement, 0, 0)) != 0) {
		status = ost;
		goto out;
	}
	correlate(tool_out_fp(o), &j, &cl, x, y, buf, w);
	if (j.nraters > 0)
		agreement(tool_out_fp(o), ao != NULL ? tool_out_fp(ao) : NULL, &j, m);
	status = EXIT_SUCCESS;
	if (ao != NULL && tool_out_commit(ao) < 0)
		status = EXIT_DATA;
	ao = NULL;
	if (tool_out_commit(o) < 0)
		status = EXIT_DATA;
	o = NULL;
out:
	if (ao != NULL)
		tool_out_discard(ao);
	if (o != NULL)
		tool_out_discard(o);
	stats_work_free(w);
	free(x);
	free(y);
	free(buf);
	free(m);
	kjoin_free(&j);
	ktab_free(&mt);
	ktab_free(&st);
	if (status == EXIT_SUCCESS && close_stdout() < 0)
		status = EXIT_DATA;
	return status;
}
