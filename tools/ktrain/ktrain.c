/* SPDX-License-Identifier: MIT */
/* ktrain.c - train a recurrent net on feature windows; the thesis' grid search */
#include <config.h>

#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "blas.h"
#include "common.h"
#include "options.h"
#include "ktrain.h"
#include "nn.h"
#include "nn-model.h"

#define MAX_KEYS 8
#define MAX_VALS 16
#define MAX_CONFIGS 4096

static const char *const stage_grid[3] = {
	"cell=rnn,lstm,gru;activation=tanh,relu",
	"layers=1,2;units=1024,512;dense-layers=1,2;dense-units=512,256",
	"dropout=0.1,0.2,0.3;recurrent-dropout=0.1,0.2,0.3",
};

static void
usage(FILE *fp, int status)
{
	fprintf(fp,
	    "usage: %s [-f] [-o FILE] [options] [FILE]\n"
	    "       %s --grid GRID [--folds K] [--results FILE] [-f] [-o FILE] [options] [FILE]\n"
	    "       %s --grid GRID --emit-jobs [--folds K] [--job-dir DIR] [options] FILE\n"
	    "       %s --fold I [--folds K] [-o SCORE] [options] [FILE]\n"
	    "       %s --merge [--override-dropout[=D,R]] [--results FILE] SCORE...\n",
	    progname, progname, progname, progname, progname);
	if (status == EXIT_SUCCESS)
		fputs("Train a recurrent net on the windows of a feature stream.\n"
		    "\nNet:\n"
		    "      --cell TYPE            rnn, lstm or gru (lstm)\n"
		    "      --activation ACT       tanh or relu (relu)\n"
		    "      --layers N             recurrent layers, 1 or 2 (2)\n"
		    "      --units N              units per recurrent layer (1024)\n"
		    "      --dense-layers N       dense relu layers, 1 or 2 (2)\n"
		    "      --dense-units N        units per dense layer (512)\n"
		    "      --dropout P            dropout on recurrent inputs (0.3)\n"
		    "      --recurrent-dropout P  dropout on recurrent states (0.2)\n"
		    "      --steps N              window length in frames (5)\n"
		    "\nTraining:\n"
		    "  -b, --batch N              windows per batch (32)\n"
		    "  -e, --epochs N             most epochs (150)\n"
		    "      --patience N           stop after N epochs without a lower loss (10)\n"
		    "      --min-delta D          least decrease that counts (0)\n"
		    "      --lr LR                initial learning rate (1e-4)\n"
		    "      --decay-rate R         learning-rate decay (0.9)\n"
		    "      --decay-steps N        ... per N batches (10000)\n"
		    "      --beta1 B, --beta2 B, --epsilon E   Adam (0.9, 0.999, 1e-7)\n"
		    "  -s, --seed N               random seed (1)\n"
		    "  -w, --weight GLOB=W        loss weight of matching target channels\n"
		    "      --validation FILE      validation stream\n"
		    "      --validation-split F   validate on the last fraction F of windows\n"
		    "      --log FILE             per-epoch TSV log\n"
		    "      --checkpoint FILE      write a checkpoint after every epoch\n"
		    "      --resume FILE          continue from a checkpoint\n"
		    "      --max-memory MIB       refuse data needing more (1024)\n"
		    "      --predict FILE         write the net's one-step predictions on the\n"
		    "                             validation windows (or all) as features\n"
		    "      --keep-every N         keep the weights of every N-th epoch ...\n"
		    "      --keep-dir DIR         ... as DIR/epoch-NNNN.ksm\n"
		    "  -j, --threads N            threads (all cores)\n"
		    "      --bf16                 products in bfloat16 (CPUs with AVX512-BF16 or AMX)\n"
		    "\nGrid search:\n"
		    "      --grid GRID            stage1, stage2, stage3 or KEY=V,V;KEY=V,...\n"
		    "      --folds K              cross-validation folds (3)\n"
		    "      --fold I               train one fold (0..K-1), write its score\n"
		    "      --emit-jobs            print one command per configuration and fold\n"
		    "      --job-dir DIR          where the emitted jobs write scores (.)\n"
		    "      --results FILE         the grid's scores as TSV\n"
		    "      --merge                pick the best configuration from SCORE files\n"
		    "      --override-dropout[=D,R]  then use dropout D, recurrent R (0.3,0.2)\n"
		    "\n"
		    "  -f, --force                write binary data even to a terminal\n"
		    "  -o, --output FILE          write to FILE instead of standard output\n"
		    "  -h, --help                 display this help and exit\n"
		    "  -V, --version              output version information and exit\n", fp);
	exit(status);
}

static void
usage_error(const char *fmt, const char *a, const char *b)
{
	char buf[512];

	snprintf(buf, sizeof buf, fmt, a, b);
	tool_error("%s", buf);
	usage(stderr, EXIT_USAGE);
}

/* Sets net option KEY (a long option name) of C; NULL or why not. */
static const char *
set_net_option(nn_config *c, const char *key, const char *val)
{
	long n;
	double p;

	if (strcmp(key, "cell") == 0)
		return (c->cell = nn_parse_cell(val)) < 0 ? "expected rnn, lstm or gru" : NULL;
	if (strcmp(key, "activation") == 0)
		return (c->act = nn_parse_act(val)) < 0 ? "expected tanh or relu" : NULL;
	if (strcmp(key, "dropout") == 0 || strcmp(key, "recurrent-dropout") == 0) {
		if (parse_double(val, &p) < 0 || p < 0 || p >= 1)
			return "expected a probability in [0, 1)";
		*(key[0] == 'd' ? &c->dropout : &c->rdropout) = p;
		return NULL;
	}
	if (strcmp(key, "layers") == 0 || strcmp(key, "dense-layers") == 0) {
		if (parse_long(val, &n) < 0 || n < 1 || n > 2)
			return "expected 1 or 2";
		*(key[0] == 'l' ? &c->layers : &c->dense_layers) = (int)n;
		return NULL;
	}
	if (strcmp(key, "units") == 0 || strcmp(key, "dense-units") == 0) {
		if (parse_long(val, &n) < 0 || n < 1 || n > NN_MAX_UNITS)
			return "expected a count from 1 to 8192";
		*(key[0] == 'u' ? &c->units : &c->dense_units) = (int)n;
		return NULL;
	}
	return "unknown net option";
}

static void
config_words(const nn_config *c, char *buf, size_t n)
{
	snprintf(buf, n, "--cell %s --activation %s --layers %d --units %d "
	    "--dense-layers %d --dense-units %d --dropout %.15g "
	    "--recurrent-dropout %.15g", nn_cell_name(c->cell), nn_act_name(c->act),
	    c->layers, c->units, c->dense_layers, c->dense_units, c->dropout,
	    c->rdropout);
}

/* Parses CONFIG_WORDS output back (for --merge). */
static int
parse_config_words(const char *s, nn_config *c)
{
	char buf[512], *p, *key, *val, *save = NULL;

	if (strlen(s) >= sizeof buf)
		return -1;
	strcpy(buf, s);
	for (p = buf; (key = strtok_r(p, " ", &save)) != NULL; p = NULL) {
		if (strncmp(key, "--", 2) != 0 || (val = strtok_r(NULL, " ", &save)) == NULL ||
		    set_net_option(c, key + 2, val) != NULL)
			return -1;
	}
	return 0;
}

typedef struct grid {
	int nkeys;
	char key[MAX_KEYS][32];
	int nval[MAX_KEYS];
	char val[MAX_KEYS][MAX_VALS][32];
	int total;
	const char *name;
} grid;

static int
grid_parse(grid *g, const char *spec)
{
	char buf[1024], *p, *part, *s1 = NULL;
	nn_config dummy;
	int i;

	memset(g, 0, sizeof *g);
	g->name = "grid";
	for (i = 0; i < 3; i++) {
		char name[8];
		snprintf(name, sizeof name, "stage%d", i + 1);
		if (strcmp(spec, name) == 0) {
			static const char *const names[3] = { "stage1", "stage2", "stage3" };
			g->name = names[i];
			spec = stage_grid[i];
		}
	}
	if (strlen(spec) >= sizeof buf)
		return -1;
	strcpy(buf, spec);
	g->total = 1;
	for (p = buf; (part = strtok_r(p, ";", &s1)) != NULL; p = NULL) {
		char *eq = strchr(part, '='), *v, *s2 = NULL, *q;
		if (eq == NULL || g->nkeys == MAX_KEYS || eq - part >= 32)
			return -1;
		*eq = '\0';
		snprintf(g->key[g->nkeys], sizeof g->key[0], "%s", part);
		for (q = eq + 1; (v = strtok_r(q, ",", &s2)) != NULL; q = NULL) {
			int k = g->nkeys;
			memset(&dummy, 0, sizeof dummy);
			if (g->nval[k] == MAX_VALS || strlen(v) >= 32 ||
			    set_net_option(&dummy, g->key[k], v) != NULL)
				return -1;
			strcpy(g->val[k][g->nval[k]++], v);
		}
		if (g->nval[g->nkeys] == 0)
			return -1;
		g->total *= g->nval[g->nkeys++];
	}
	return g->nkeys > 0 && g->total <= MAX_CONFIGS ? 0 : -1;
}

/* Configuration I of grid G over BASE (the last key varies fastest). */
static nn_config
grid_config(const grid *g, const nn_config *base, int i)
{
	nn_config c = *base;
	int k;

	for (k = g->nkeys - 1; k >= 0; k--) {
		set_net_option(&c, g->key[k], g->val[k][i % g->nval[k]]);
		i /= g->nval[k];
	}
	return c;
}

/* Fold K of K folds over N windows: [*lo, *hi), scikit-learn's KFold. */
static void
fold_range(int n, int folds, int k, int *lo, int *hi)
{
	int i, start = 0;

	for (i = 0; i < k; i++)
		start += n / folds + (i < n % folds);
	*lo = start;
	*hi = start + n / folds + (k < n % folds);
}

static void
put_word(FILE *fp, const char *w)
{
	const char *p;

	for (p = w; *p != '\0'; p++)
		if (!strchr("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
		    "0123456789._/=,:+-", *p))
			break;
	if (*p == '\0' && *w != '\0') {
		fputs(w, fp);
		return;
	}
	fputc('\'', fp);
	for (p = w; *p != '\0'; p++)
		if (*p == '\'')
			fputs("'\\''", fp);
		else
			fputc(*p, fp);
	fputc('\'', fp);
}

enum {
	OPT_CELL = 256, OPT_ACT, OPT_LAYERS, OPT_UNITS, OPT_DLAYERS, OPT_DUNITS,
	OPT_DROP, OPT_RDROP, OPT_STEPS, OPT_PATIENCE, OPT_MINDELTA, OPT_LR,
	OPT_DRATE, OPT_DSTEPS, OPT_BETA1, OPT_BETA2, OPT_EPS, OPT_VAL, OPT_VSPLIT,
	OPT_LOG, OPT_CKPT, OPT_RESUME, OPT_GRID, OPT_FOLDS, OPT_FOLD, OPT_EMIT,
	OPT_JOBDIR, OPT_RESULTS, OPT_MERGE, OPT_OVERRIDE, OPT_PREDICT,
	OPT_KEEPEVERY, OPT_KEEPDIR, OPT_BF16, OPT_MAXMEM
};

typedef struct cmdline {
	nn_config net;
	kt_opts o;
	int steps, threads, folds, fold, emit, merge, override, force;
	double odrop, ordrop, vsplit;
	const char *grid, *results, *job_dir, *output, *validation, *resume;
	const char *predict;
	int threads_set;
	int bf16;		/* --bf16: products in bfloat16 */
	long max_mib;
	unsigned char given[512];	/* options on the command line, by code */
} cmdline;

/* The training options that take a real number: their ranges, which
 * parse_args() holds the command line to and resume_check() a
 * checkpoint's metadata (which a hand-made or damaged file would pass
 * by), that metadata's key, and where a cmdline keeps the value. */
static const struct real_opt {
	int code;
	const char *opt, *meta;
	size_t off;
	double lo, hi;
} real_opts[] = {
	{ OPT_LR, "lr", "train.lr", offsetof(cmdline, o.adam.lr), 0, 1e3 },
	{ OPT_DRATE, "decay-rate", "train.decay_rate", offsetof(cmdline, o.adam.decay_rate), 1e-9, 1 },
	{ OPT_DSTEPS, "decay-steps", "train.decay_steps", offsetof(cmdline, o.adam.decay_steps), 1, 1e15 },
	{ OPT_BETA1, "beta1", "train.beta1", offsetof(cmdline, o.adam.beta1), 0, 0.999999999 },
	{ OPT_BETA2, "beta2", "train.beta2", offsetof(cmdline, o.adam.beta2), 0, 0.999999999 },
	{ OPT_EPS, "epsilon", "train.epsilon", offsetof(cmdline, o.adam.eps), 1e-30, 1 },
	{ OPT_MINDELTA, "min-delta", "train.min_delta", offsetof(cmdline, o.min_delta), 0, 1e30 },
};
#define N_REAL_OPTS (sizeof real_opts / sizeof real_opts[0])

/* The largest --seed, and of a checkpoint's train.seed: 2^31 - 1. */
#define SEED_MAX 0x7fffffffL

/* Where CL keeps the value of real_opts[I]. */
static double *
real_opt_value(cmdline *cl, size_t i)
{
	return (double *)((char *)cl + real_opts[i].off);
}

/* The entry of real_opts for option CODE, or -1. */
static int
real_opt_find(int code)
{
	size_t i;

	for (i = 0; i < N_REAL_OPTS; i++)
		if (real_opts[i].code == code)
			return (int)i;
	return -1;
}

static void
train_words(FILE *fp, const cmdline *cl)
{
	const kt_opts *o = &cl->o;
	int i;

	fprintf(fp, "--steps %d --batch %d --epochs %d --patience %d "
	    "--min-delta %.17g --lr %.17g --decay-rate %.17g --decay-steps %.17g "
	    "--beta1 %.17g --beta2 %.17g --epsilon %.17g --seed %llu",
	    cl->steps, o->batch, o->epochs, o->patience, o->min_delta, o->adam.lr,
	    o->adam.decay_rate, o->adam.decay_steps, o->adam.beta1, o->adam.beta2,
	    o->adam.eps, (unsigned long long)o->seed);
	if (cl->threads_set)
		fprintf(fp, " --threads %d", cl->threads);
	if (cl->bf16)
		fputs(" --bf16", fp);
	for (i = 0; i < o->nweights; i++) {
		fputs(" --weight ", fp);
		put_word(fp, o->weights[i]);
	}
}

static int
emit_jobs(const cmdline *cl, const grid *g, const char *data)
{
	char words[512];
	int i, k;

	for (i = 0; i < g->total; i++) {
		nn_config c = grid_config(g, &cl->net, i);
		config_words(&c, words, sizeof words);
		for (k = 0; k < cl->folds; k++) {
			char score[4096];
			fputs("ktrain ", stdout);
			train_words(stdout, cl);
			printf(" %s --folds %d --fold %d -o ", words, cl->folds, k);
			snprintf(score, sizeof score, "%s/%s-c%02d-f%d.tsv",
			    cl->job_dir, g->name, i, k);
			put_word(stdout, score);
			fputc(' ', stdout);
			put_word(stdout, data);
			fputc('\n', stdout);
		}
	}
	return close_stdout() < 0 ? EXIT_DATA : EXIT_SUCCESS;
}

static const char score_header[] = "config\tfold\tfolds\tval_loss\tloss\tepochs\n";

/* Trains configuration C on all folds but K and scores it on fold K. */
static int
run_fold(const cmdline *cl, const nn_config *c, const kt_data *d, int k,
    double *val, double *loss, int *epochs)
{
	kt_opts o = cl->o;
	int32_t *tw;
	nn_model m;
	kt_state st;
	int lo, hi, ntw, rc;

	fold_range(d->nwin, cl->folds, k, &lo, &hi);
	if ((tw = malloc((size_t)d->nwin * sizeof *tw)) == NULL) {
		tool_error("out of memory");
		return -1;
	}
	memcpy(tw, d->win, (size_t)lo * sizeof *tw);
	memcpy(tw + lo, d->win + hi, (size_t)(d->nwin - hi) * sizeof *tw);
	ntw = d->nwin - (hi - lo);
	o.log = o.checkpoint = NULL;
	if (kt_model_new(&m, &st, &o, *c, d, tw, ntw) < 0) {
		free(tw);
		return -1;
	}
	rc = kt_train(&m, &st, &o, d, tw, ntw, NULL, d->win + lo, hi - lo);
	*val = st.val_loss;
	*loss = st.loss;
	*epochs = st.epoch;
	nn_model_free(&m);
	kt_state_free(&st);
	free(tw);
	return rc;
}

static int
check_folds(const cmdline *cl, const kt_data *d)
{
	if (d->nwin < cl->folds) {
		tool_error("%s: %d windows, fewer than the %d folds",
		    tool_name(d->path), d->nwin, cl->folds);
		return -1;
	}
	return 0;
}

static int
one_fold(const cmdline *cl, const kt_data *d)
{
	char words[512];
	double val, loss;
	int epochs;
	tool_out *out;
	FILE *fp;

	if (check_folds(cl, d) < 0)
		return EXIT_DATA;
	if ((out = tool_out_open(cl->output, 0, 1)) == NULL)
		return EXIT_DATA;
	if (run_fold(cl, &cl->net, d, cl->fold, &val, &loss, &epochs) < 0) {
		tool_out_discard(out);
		return EXIT_DATA;
	}
	config_words(&cl->net, words, sizeof words);
	fp = tool_out_fp(out);
	fputs(score_header, fp);
	fprintf(fp, "%s\t%d\t%d\t%.9g\t%.9g\t%d\n", words, cl->fold, cl->folds,
	    val, loss, epochs);
	return tool_out_commit(out) < 0 ? EXIT_DATA : EXIT_SUCCESS;
}

/* Per configuration: fold scores seen and their sum. */
typedef struct result {
	char words[512];
	int folds, seen;
	unsigned char got[64];
	double sum;
} result;

static int
pick_best(const result *r, int n)
{
	int i, best = -1;

	for (i = 0; i < n; i++)
		if (isfinite(r[i].sum) && (best < 0 || r[i].sum / r[i].folds <
		    r[best].sum / r[best].folds))
			best = i;
	return best;
}

static void
apply_override(const cmdline *cl, nn_config *c)
{
	if (cl->override) {
		c->dropout = cl->odrop;
		c->rdropout = cl->ordrop;
	}
}

static int
grid_search(cmdline *cl, const grid *g, const kt_data *d, const kt_data *vd)
{
	int ost;
	result *res;
	tool_out *out = NULL, *rout = NULL;
	nn_config best;
	nn_model m;
	kt_state st;
	char words[512];
	int i, k, b, status = EXIT_DATA;

	if (check_folds(cl, d) < 0)
		return EXIT_DATA;
	if ((ost = tool_out_create(&out, cl->output, 1, cl->force)) != 0)
		return ost;
	if (cl->results != NULL && (rout = tool_out_open(cl->results, 0, 1)) == NULL) {
		tool_out_discard(out);
		return EXIT_DATA;
	}
	if ((res = calloc((size_t)g->total, sizeof *res)) == NULL) {
		tool_error("out of memory");
		goto out;
	}
	if (rout != NULL)
		fputs(score_header, tool_out_fp(rout));
	for (i = 0; i < g->total; i++) {
		nn_config c = grid_config(g, &cl->net, i);
		config_words(&c, res[i].words, sizeof res[i].words);
		res[i].folds = cl->folds;
		for (k = 0; k < cl->folds; k++) {
			double val, loss;
			int epochs;
			if (run_fold(cl, &c, d, k, &val, &loss, &epochs) < 0)
				goto out;
			res[i].sum += val;
			if (rout != NULL)
				fprintf(tool_out_fp(rout), "%s\t%d\t%d\t%.9g\t%.9g\t%d\n",
				    res[i].words, k, cl->folds, val, loss, epochs);
		}
	}
	if ((b = pick_best(res, g->total)) < 0) {
		tool_error("%s: no configuration has a finite validation loss",
		    tool_name(d->path));
		goto out;
	}
	best = grid_config(g, &cl->net, b);
	apply_override(cl, &best);
	config_words(&best, words, sizeof words);
	if (rout != NULL) {
		fprintf(tool_out_fp(rout), "# best: %s\n", words);
		if (tool_out_commit(rout) < 0) {
			rout = NULL;
			goto out;
		}
		rout = NULL;
	}
	/* Refit the best on all windows, as GridSearchCV's refit does. */
	if (kt_model_new(&m, &st, &cl->o, best, d, d->win, d->nwin) < 0)
		goto out;
	if (kt_train(&m, &st, &cl->o, d, d->win, d->nwin, vd, vd ? vd->win : NULL,
	    vd ? vd->nwin : 0) == 0) {
		tool_out_discard(out);
		out = NULL;
		if (kt_model_save(&m, &st, &cl->o, cl->output, cl->force, 0) == 0)
			status = EXIT_SUCCESS;
	}
	nn_model_free(&m);
	kt_state_free(&st);
out:
	free(res);
	if (rout != NULL)
		tool_out_discard(rout);
	if (out != NULL)
		tool_out_discard(out);
	return status;
}

static int
merge(const cmdline *cl, int argc, char **argv)
{
	result *res = NULL;
	int nres = 0, cap = 0, i, b;
	char line[2048];
	nn_config c;
	char words[512];

	if (argc == 0)
		usage_error("--merge needs score files%s%s", "", "");
	for (i = 0; i < argc; i++) {
		FILE *fp = tool_fopen_in(argv[i]);
		long ln = 0;
		if (fp == NULL)
			goto bad;
		while (fgets(line, sizeof line, fp) != NULL) {
			char *f[7], *save = NULL, *p = line;
			long fold, folds;
			double val;
			int n = 0, j;
			ln++;
			line[strcspn(line, "\n")] = '\0';
			if (line[0] == '#' || line[0] == '\0' ||
			    strncmp(line, "config\t", 7) == 0)
				continue;
			while (n < 7 && (f[n] = strtok_r(p, "\t", &save)) != NULL) {
				n++;
				p = NULL;
			}
			memset(&c, 0, sizeof c);
			if (n != 6 || parse_long(f[1], &fold) < 0 ||
			    parse_long(f[2], &folds) < 0 || folds < 2 || folds > 64 ||
			    fold < 0 || fold >= folds || parse_config_words(f[0], &c) < 0 ||
			    (parse_double(f[3], &val) < 0 && strcmp(f[3], "nan") != 0)) {
				tool_line_error(tool_name(argv[i]), ln, "not a score line");
				tool_fclose_in(fp);
				goto bad;
			}
			if (strcmp(f[3], "nan") == 0)
				val = NAN;
			for (j = 0; j < nres; j++)
				if (strcmp(res[j].words, f[0]) == 0)
					break;
			if (j == nres) {
				if (nres == cap) {
					result *r = realloc(res, (size_t)(cap = cap ? 2 * cap : 16) *
					    sizeof *r);
					if (r == NULL) {
						tool_error("out of memory");
						tool_fclose_in(fp);
						goto bad;
					}
					res = r;
				}
				memset(&res[nres], 0, sizeof res[nres]);
				snprintf(res[nres].words, sizeof res[nres].words, "%s", f[0]);
				res[nres++].folds = (int)folds;
			}
			if (res[j].folds != folds || res[j].got[fold]) {
				tool_line_error(tool_name(argv[i]), ln, "fold %ld of %ld "
				    "of this configuration again", fold, folds);
				tool_fclose_in(fp);
				goto bad;
			}
			res[j].got[fold] = 1;
			res[j].seen++;
			res[j].sum += val;
		}
		if (ferror(fp)) {
			tool_syserror("%s: read error", tool_name(argv[i]));
			tool_fclose_in(fp);
			goto bad;
		}
		tool_fclose_in(fp);
	}
	for (i = 0; i < nres; i++)
		if (res[i].seen != res[i].folds) {
			tool_error("configuration '%s' has %d of %d folds",
			    res[i].words, res[i].seen, res[i].folds);
			goto bad;
		}
	if ((b = pick_best(res, nres)) < 0) {
		tool_error("no configuration has a finite validation loss");
		goto bad;
	}
	if (cl->results != NULL) {
		tool_out *out = tool_out_open(cl->results, 0, 1);
		if (out == NULL)
			goto bad;
		fputs("config\tfolds\tval_loss\n", tool_out_fp(out));
		for (i = 0; i < nres; i++)
			fprintf(tool_out_fp(out), "%s\t%d\t%.9g\n", res[i].words,
			    res[i].folds, res[i].sum / res[i].folds);
		if (tool_out_commit(out) < 0)
			goto bad;
	}
	memset(&c, 0, sizeof c);
	parse_config_words(res[b].words, &c);
	apply_override(cl, &c);
	config_words(&c, words, sizeof words);
	puts(words);
	free(res);
	return close_stdout() < 0 ? EXIT_DATA : EXIT_SUCCESS;
bad:
	free(res);
	return EXIT_DATA;
}

/*
 * A resumed run goes on with the checkpoint's net and optimiser.  An option
 * given on the command line that says otherwise is refused rather than
 * silently ignored (or silently obeyed half-way through a schedule); the
 * optimiser options not given are taken from the checkpoint, so that
 * `ktrain --resume FILE` alone goes on as the run began.  Only --epochs
 * and --patience may differ: they say how much longer to train.
 * 0, or after a message the exit status: EXIT_USAGE for an option that
 * differs, EXIT_DATA for a checkpoint value out of its option's range.
 */
static int
resume_check(cmdline *cl, const nn_model *m)
{
	const nn_config *c = &m->net.c;
	struct { int code; const char *opt; double given, ckpt; } n[] = {
		{ OPT_CELL, "cell", cl->net.cell, c->cell },
		{ OPT_ACT, "activation", cl->net.act, c->act },
		{ OPT_LAYERS, "layers", cl->net.layers, c->layers },
		{ OPT_UNITS, "units", cl->net.units, c->units },
		{ OPT_DLAYERS, "dense-layers", cl->net.dense_layers, c->dense_layers },
		{ OPT_DUNITS, "dense-units", cl->net.dense_units, c->dense_units },
		{ OPT_DROP, "dropout", cl->net.dropout, c->dropout },
		{ OPT_RDROP, "recurrent-dropout", cl->net.rdropout, c->rdropout },
	};
	const char *v;
	char *end;
	double x;
	size_t i;

	for (i = 0; i < sizeof n / sizeof n[0]; i++)
		if (cl->given[n[i].code] && fabs(n[i].given - n[i].ckpt) > 1e-12) {
			tool_header_error(cl->resume, "--%s differs from the checkpoint's "
			    "net; resume without it or start afresh", n[i].opt);
			return EXIT_USAGE;
		}
	for (i = 0; i < N_REAL_OPTS; i++) {
		const struct real_opt *t = &real_opts[i];
		double *val = real_opt_value(cl, i);

		if ((v = ksk_header_get_meta(m->h, t->meta)) == NULL)
			continue;	/* an older checkpoint: the command line's */
		x = strtod(v, &end);
		if (end == v)
			continue;
		if (!(x >= t->lo && x <= t->hi)) {
			tool_header_error(cl->resume, "'%s' is %.40s, not within %g to %g",
			    t->meta, v, t->lo, t->hi);
			return EXIT_DATA;
		}
		if (!cl->given[t->code])
			*val = x;
		else if (*val != x) {
			tool_header_error(cl->resume, "--%s %.17g differs from the "
			    "checkpoint's %.17g", t->opt, *val, x);
			return EXIT_USAGE;
		}
	}
	/* the batch sized the checkpoint's buffers when it was read */
	if ((v = ksk_header_get_meta(m->h, "train.batch")) != NULL &&
	    strtol(v, &end, 10) != cl->o.batch && end != v) {
		tool_header_error(cl->resume, "--batch %d differs from the "
		    "checkpoint's %s; resume with --batch %s", cl->o.batch, v, v);
		return EXIT_USAGE;
	}
	if ((v = ksk_header_get_meta(m->h, "train.seed")) != NULL &&
	    (x = strtod(v, &end), end != v)) {
		if (!(x >= 0 && x <= SEED_MAX && x == floor(x))) {
			tool_header_error(cl->resume, "'train.seed' is %.40s, not an "
			    "integer within 0 to %ld", v, SEED_MAX);
			return EXIT_DATA;
		}
		if (!cl->given['s'])
			cl->o.seed = (uint64_t)x;
		else if ((double)cl->o.seed != x) {
			tool_header_error(cl->resume, "--seed %llu differs from the "
			    "checkpoint's %s", (unsigned long long)cl->o.seed, v);
			return EXIT_USAGE;
		}
	}
	return 0;
}

static int
train_plain(cmdline *cl, const kt_data *d, const kt_data *vd)
{
	int ost;
	tool_out *out;
	nn_model m;
	kt_state st;
	const int32_t *vw = NULL;
	int ntw = d->nwin, nvw = 0, rc;

	if ((ost = tool_out_create(&out, cl->output, 1, cl->force)) != 0)
		return ost;
	tool_out_discard(out);
	if (vd != NULL) {
		vw = vd->win;
		nvw = vd->nwin;
	} else if (cl->vsplit > 0) {
		nvw = (int)(d->nwin * cl->vsplit);
		ntw = d->nwin - nvw;
		vw = d->win + ntw;
		vd = NULL;
	}
	if (ntw == 0) {
		tool_error("%s: no windows of %d frames within one segment",
		    tool_name(d->path), d->steps + 1);
		return EXIT_DATA;
	}
	if (cl->resume != NULL) {
		const char *bad = NULL;
		int i;
		if (kt_checkpoint_load(&m, &st, cl->resume, cl->o.batch) < 0)
			return EXIT_DATA;
		if (m.net.c.nin != d->nin || m.net.c.nout != d->nout ||
		    m.net.c.steps != d->steps)
			bad = "shape";
		for (i = 0; bad == NULL && i < d->nout; i++)
			if (strcmp(ksk_header_channel_name(m.h, i),
			    ksk_header_channel_name(d->h, d->out_ch[i])) != 0)
				bad = "channels";
		for (i = 0; bad == NULL && i < d->nin; i++)
			if (m.in_src[i] != d->in_src[i])
				bad = "inputs";
		if (bad != NULL) {
			tool_header_error(cl->resume, "the checkpoint's %s differ from "
			    "those of '%s'", bad, tool_name(d->path));
			nn_model_free(&m);
			kt_state_free(&st);
			return EXIT_DATA;
		}
		if ((ost = resume_check(cl, &m)) != 0) {
			nn_model_free(&m);
			kt_state_free(&st);
			return ost;
		}
	} else if (kt_model_new(&m, &st, &cl->o, cl->net, d, d->win, ntw) < 0)
		return EXIT_DATA;
	rc = kt_train(&m, &st, &cl->o, d, d->win, ntw, vd, vw, nvw);
	if (rc == 0 && cl->predict != NULL) {
		/* the validation windows, or every window without any */
		if (vd != NULL)
			rc = kt_predict(&m, vd, vw, nvw, cl->predict, 1);
		else if (nvw > 0)
			rc = kt_predict(&m, d, vw, nvw, cl->predict, 1);
		else
			rc = kt_predict(&m, d, d->win, d->nwin, cl->predict, 1);
	}
	if (rc == 0)
		rc = kt_model_save(&m, &st, &cl->o, cl->output, cl->force, 0);
	nn_model_free(&m);
	kt_state_free(&st);
	return rc < 0 ? EXIT_DATA : EXIT_SUCCESS;
}

static int
parse_override(cmdline *cl, const char *arg)
{
	char *end;

	cl->override = 1;
	cl->odrop = 0.3;
	cl->ordrop = 0.2;
	if (arg == NULL)
		return 0;
	cl->odrop = strtod(arg, &end);
	if (end == arg || *end != ',')
		return -1;
	arg = end + 1;
	cl->ordrop = strtod(arg, &end);
	if (end == arg || *end != '\0' || !(cl->odrop >= 0 && cl->odrop < 1) ||
	    !(cl->ordrop >= 0 && cl->ordrop < 1))
		return -1;
	return 0;
}



/* The defaults: thesis 7.2's net and Keras' Adam. */
static void
cmdline_defaults(cmdline *cl)
{
	long ncpu;

	memset(cl, 0, sizeof *cl);
	cl->net.cell = NN_LSTM;
	cl->net.act = NN_RELU;
	cl->net.layers = 2;
	cl->net.units = 1024;
	cl->net.dense_layers = 2;
	cl->net.dense_units = 512;
	cl->net.dropout = 0.3;
	cl->net.rdropout = 0.2;
	cl->steps = 5;
	cl->o.batch = 32;
	cl->o.epochs = 150;
	cl->o.patience = 10;
	cl->o.adam.lr = 1e-4;
	cl->o.adam.decay_rate = 0.9;
	cl->o.adam.decay_steps = 10000;
	cl->o.adam.beta1 = 0.9;
	cl->o.adam.beta2 = 0.999;
	cl->o.adam.eps = 1e-7;
	cl->o.seed = 1;
	cl->folds = 3;
	cl->fold = -1;
	cl->job_dir = ".";
	cl->max_mib = 1024;
	ncpu = sysconf(_SC_NPROCESSORS_ONLN);
	cl->threads = ncpu > 0 ? (int)ncpu : 1;
}

static const struct option longopts[] = {
	{ "cell", required_argument, NULL, OPT_CELL },
	{ "activation", required_argument, NULL, OPT_ACT },
	{ "layers", required_argument, NULL, OPT_LAYERS },
	{ "units", required_argument, NULL, OPT_UNITS },
	{ "dense-layers", required_argument, NULL, OPT_DLAYERS },
	{ "dense-units", required_argument, NULL, OPT_DUNITS },
	{ "dropout", required_argument, NULL, OPT_DROP },
	{ "recurrent-dropout", required_argument, NULL, OPT_RDROP },
	{ "steps", required_argument, NULL, OPT_STEPS },
	{ "batch", required_argument, NULL, 'b' },
	{ "epochs", required_argument, NULL, 'e' },
	{ "patience", required_argument, NULL, OPT_PATIENCE },
	{ "min-delta", required_argument, NULL, OPT_MINDELTA },
	{ "lr", required_argument, NULL, OPT_LR },
	{ "decay-rate", required_argument, NULL, OPT_DRATE },
	{ "decay-steps", required_argument, NULL, OPT_DSTEPS },
	{ "beta1", required_argument, NULL, OPT_BETA1 },
	{ "beta2", required_argument, NULL, OPT_BETA2 },
	{ "epsilon", required_argument, NULL, OPT_EPS },
	{ "seed", required_argument, NULL, 's' },
	{ "weight", required_argument, NULL, 'w' },
	{ "validation", required_argument, NULL, OPT_VAL },
	{ "validation-split", required_argument, NULL, OPT_VSPLIT },
	{ "log", required_argument, NULL, OPT_LOG },
	{ "checkpoint", required_argument, NULL, OPT_CKPT },
	{ "resume", required_argument, NULL, OPT_RESUME },
	{ "predict", required_argument, NULL, OPT_PREDICT },
	{ "keep-every", required_argument, NULL, OPT_KEEPEVERY },
	{ "keep-dir", required_argument, NULL, OPT_KEEPDIR },
	{ "threads", required_argument, NULL, 'j' },
	{ "bf16", no_argument, NULL, OPT_BF16 },
	{ "grid", required_argument, NULL, OPT_GRID },
	{ "folds", required_argument, NULL, OPT_FOLDS },
	{ "fold", required_argument, NULL, OPT_FOLD },
	{ "emit-jobs", no_argument, NULL, OPT_EMIT },
	{ "job-dir", required_argument, NULL, OPT_JOBDIR },
	{ "results", required_argument, NULL, OPT_RESULTS },
	{ "merge", no_argument, NULL, OPT_MERGE },
	{ "override-dropout", optional_argument, NULL, OPT_OVERRIDE },
	{ "max-memory", required_argument, NULL, OPT_MAXMEM },
	TOOL_LONGOPT_FORCE, TOOL_LONGOPT_OUTPUT,
	TOOL_LONGOPTS_END
};

/* Reads the options into CL (defaults set, cl->o.weights room for ARGC);
 * returns the index of the first operand. */
static int
parse_options(cmdline *cl, int argc, char *argv[])
{
	static const char *const netkey[] = { "cell", "activation", "layers",
	    "units", "dense-layers", "dense-units", "dropout", "recurrent-dropout" };
	const char *why;
	int c;

	while ((c = getopt_long(argc, argv, "b:e:s:w:j:fo:hV", longopts, NULL)) != -1) {
		if (c >= 0 && c < (int)sizeof cl->given)
			cl->given[c] = 1;
		switch (c) {
		case OPT_CELL: case OPT_ACT: case OPT_LAYERS: case OPT_UNITS:
		case OPT_DLAYERS: case OPT_DUNITS: case OPT_DROP: case OPT_RDROP:
			if ((why = set_net_option(&cl->net, netkey[c - OPT_CELL], optarg)) != NULL) {
				tool_error("invalid value '%s' for --%s: %s", optarg,
				    netkey[c - OPT_CELL], why);
				usage(stderr, EXIT_USAGE);
			}
			break;
		case OPT_STEPS: cl->steps = (int)opt_long("steps", optarg, 1, NN_MAX_STEPS); break;
		case 'b': cl->o.batch = (int)opt_long("batch", optarg, 1, NN_MAX_BATCH); break;
		case 'e': cl->o.epochs = (int)opt_long("epochs", optarg, 1, 1000000); break;
		case OPT_PATIENCE: cl->o.patience = (int)opt_long("patience", optarg, 1, 1000000); break;
		case 's': cl->o.seed = (uint64_t)opt_long("seed", optarg, 0, SEED_MAX); break;
		case 'w': {
			const char *eq = strrchr(optarg, '=');
			double v;
			if (eq == NULL || eq == optarg || eq - optarg > 255 ||
			    parse_double(eq + 1, &v) < 0 || v < 0)
				usage_error("invalid value '%s' for --weight: expected "
				    "GLOB=W with W >= 0%s", optarg, "");
			cl->o.weights[cl->o.nweights++] = optarg;
			break;
		}
		case OPT_VAL: cl->validation = optarg; break;
		case OPT_VSPLIT: cl->vsplit = opt_double("validation-split", optarg, 0, 0.99); break;
		case OPT_LOG: cl->o.log = optarg; break;
		case OPT_CKPT: cl->o.checkpoint = optarg; break;
		case OPT_RESUME: cl->resume = optarg; break;
		case OPT_PREDICT: cl->predict = optarg; break;
		case OPT_KEEPEVERY: cl->o.keep_every = (int)opt_long("keep-every", optarg, 1, 1000000); break;
		case OPT_KEEPDIR: cl->o.keep_dir = optarg; break;
		case 'j': cl->threads = (int)opt_long("threads", optarg, 1, 256); cl->threads_set = 1; break;
		case OPT_BF16: cl->bf16 = 1; break;
		case OPT_GRID: cl->grid = optarg; break;
		case OPT_FOLDS: cl->folds = (int)opt_long("folds", optarg, 2, 64); break;
		case OPT_FOLD: cl->fold = (int)opt_long("fold", optarg, 0, 63); break;
		case OPT_EMIT: cl->emit = 1; break;
		case OPT_JOBDIR: cl->job_dir = optarg; break;
		case OPT_RESULTS: cl->results = optarg; break;
		case OPT_MERGE: cl->merge = 1; break;
		case OPT_MAXMEM: cl->max_mib = opt_long("max-memory", optarg, 1, 1L << 20); break;
		case OPT_OVERRIDE:
			if (parse_override(cl, optarg) < 0)
				usage_error("invalid value '%s' for --override-dropout: "
				    "expected D,R with both in [0, 1)%s", optarg, "");
			break;
		default: {
			/* the real-valued options, from their table */
			int i = real_opt_find(c);

			if (i >= 0)
				*real_opt_value(cl, (size_t)i) = opt_double(real_opts[i].opt,
				    optarg, real_opts[i].lo, real_opts[i].hi);
			else
				tool_std_option(c, &cl->output, &cl->force, usage);
			break;
		}
		}
	}
	return optind;
}

/* The usage errors of option combinations; G gets --grid's grid. */
static void
check_options(const cmdline *cl, int argc, grid *g)
{
	if (cl->grid != NULL && grid_parse(g, cl->grid) < 0)
		usage_error("invalid value '%s' for --grid: expected stage1, stage2, "
		    "stage3 or KEY=V,V;KEY=V,... over the net options%s", cl->grid, "");
	if (cl->fold >= cl->folds)
		usage_error("--fold must be below --folds%s%s", "", "");
	if (cl->emit && cl->grid == NULL)
		usage_error("--emit-jobs needs --grid%s%s", "", "");
	if (cl->emit && argc != 1)
		usage_error("--emit-jobs needs the data FILE%s%s", "", "");
	if (cl->resume != NULL && (cl->grid != NULL || cl->fold >= 0))
		usage_error("--resume works on a plain training run%s%s", "", "");
	if ((cl->predict != NULL || cl->o.keep_every > 0) && (cl->grid != NULL || cl->fold >= 0))
		usage_error("--predict and --keep-every work on a plain training run%s%s", "", "");
	if ((cl->o.keep_every > 0) != (cl->o.keep_dir != NULL))
		usage_error("--keep-every and --keep-dir go together%s%s", "", "");
	if (cl->grid != NULL && cl->fold >= 0)
		usage_error("--fold runs one fold of one configuration; use it "
		    "without --grid%s%s", "", "");
	if (cl->validation != NULL && cl->vsplit > 0)
		usage_error("--validation and --validation-split exclude each "
		    "other%s%s", "", "");
}

/* Training, a fold or a grid search on INPUT, by CL. */
static int
run(cmdline *cl, grid *g, const char *input)
{
	kt_data d, vd;
	const char *why;
	int status;

	if (cl->o.keep_dir != NULL && mkdir(cl->o.keep_dir, 0777) < 0 && errno != EEXIST) {
		tool_syserror("%s", cl->o.keep_dir);
		return EXIT_DATA;
	}
	blas_set_threads(cl->threads);
	if (cl->bf16 && blas_set_bf16(1) < 0) {
		blas_bf16_supported(&why);
		tool_error("--bf16: %s", why);
		exit(EXIT_USAGE);
	}
	cl->o.progress = tool_stderr_tty();
	if (kt_data_load(&d, input, cl->steps, (size_t)cl->max_mib << 20) < 0)
		return EXIT_DATA;
	memset(&vd, 0, sizeof vd);
	if (d.nwin == 0) {
		tool_error("%s: no windows of %d frames within one segment",
		    tool_name(input), cl->steps + 1);
		status = EXIT_DATA;
	} else if (cl->validation != NULL && (kt_data_load(&vd, cl->validation,
	    cl->steps, (size_t)cl->max_mib << 20) < 0 || kt_data_same_layout(&d, &vd) < 0))
		status = EXIT_DATA;
	else if (cl->fold >= 0)
		status = one_fold(cl, &d);
	else if (cl->grid != NULL)
		status = grid_search(cl, g, &d, cl->validation ? &vd : NULL);
	else
		status = train_plain(cl, &d, cl->validation ? &vd : NULL);
	kt_data_free(&d);
	kt_data_free(&vd);
	return status;
}

int
main(int argc, char *argv[])
{
	cmdline cl;
	grid g;
	const char *input;
	int first, status;

	tool_init(argc, argv);
	blas_fix_kernels(argv);
	cmdline_defaults(&cl);
	if ((cl.o.weights = calloc((size_t)argc + 1, sizeof *cl.o.weights)) == NULL) {
		tool_error("out of memory");
		return EXIT_DATA;
	}
	first = parse_options(&cl, argc, argv);
	argc -= first;
	argv += first;
	cl.net.steps = cl.steps;
	if (cl.merge)
		status = merge(&cl, argc, argv);
	else {
		if (argc > 1)
			usage_error("too many operands%s%s", "", "");
		input = argc == 1 ? argv[0] : "-";
		check_options(&cl, argc, &g);
		status = cl.emit ? emit_jobs(&cl, &g, input) : run(&cl, &g, input);
	}
	free(cl.o.weights);
	return status;
}
