/* SPDX-License-Identifier: MIT */
/* kcontact.c - train the foot-contact classifier on labelled takes, and label takes with it */
#include <config.h>

#include <getopt.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ksk.h"
#include "blas.h"
#include "common.h"
#include "posemeta.h"
#include "options.h"
#include "contact.h"
#include "metrics.h"
#include "nn.h"
#include "rng.h"

/* Frames one take may hold (kept in memory: about 2 KB each for apply). */
#define KC_MAX_FRAMES (1L << 21)
#define KC_MAX_TAKES 256

static void
usage(FILE *fp, int status)
{
	fprintf(fp,
	    "usage: %s train [-f] [-o MODEL] [-e N] [-b N] [-s N] [--lr X] [--cell TYPE]\n"
	    "                [--units N] [--dense-units N] [--half N] [--period-ms MS]\n"
	    "                TAKE...\n"
	    "       %s apply -m MODEL [-f] [-o FILE] [--prob FILE] [TAKE]\n",
	    progname, progname);
	if (status == EXIT_SUCCESS)
		fputs("Train a classifier that tells foot contacts from a window of poses, on\n"
		    "world-space takes with contact labels (train), or replace a take's\n"
		    "contact labels with the classifier's (apply).\n\n"
		    "  -o, --output=FILE      write the model (train) or stream (apply) to FILE\n"
		    "  -m, --model=FILE       the classifier to apply\n"
		    "      --prob=FILE        apply: also write frame, index, p_l, p_r as TSV\n"
		    "  -e, --epochs=N         passes over the windows (default 20)\n"
		    "  -b, --batch=N          windows per batch (default 64)\n"
		    "  -s, --seed=N           seed of the weights and the shuffling (default 1)\n"
		    "      --lr=X             Adam's learning rate (default 0.003)\n"
		    "      --cell=TYPE        gru, lstm or rnn (default gru)\n"
		    "      --units=N          recurrent units (default 16)\n"
		    "      --dense-units=N    units of the dense layer (default 16)\n"
		    "      --half=N           window of 2N+1 samples around the frame (default 4)\n"
		    "      --period-ms=MS     time between samples of a window (default 33.333)\n"
		    "  -f, --force            write binary data even to a terminal\n"
		    "  -h, --help             display this help and exit\n"
		    "  -V, --version          output version information and exit\n", fp);
	exit(status);
}

/* A take read into memory, with its frames when they are to be written
 * back. */
typedef struct take {
	const char *path;
	ksk_header *h;
	met_skel skel;
	cn_joints j;
	long n, cap;
	float *pose;
	int64_t *index;
	uint32_t *segment;
	int8_t (*label)[2];
	ksk_frame *frame;	/* apply only */
	cn_data d;
} take;

static void
take_free(take *t)
{
	if (t->h != NULL)
		ksk_header_free(t->h);
	free(t->pose);
	free(t->index);
	free(t->segment);
	free(t->label);
	free(t->frame);
	cn_data_free(&t->d);
	memset(t, 0, sizeof *t);
}

static int
take_grow(take *t, int keep)
{
	long cap = t->cap ? 2 * t->cap : 1024;
	void *p;

	if (cap > KC_MAX_FRAMES)
		cap = KC_MAX_FRAMES;
	if ((p = realloc(t->pose, (size_t)cap * t->skel.njoints * 3 * sizeof *t->pose)) == NULL)
		return -1;
	t->pose = p;
	if ((p = realloc(t->index, (size_t)cap * sizeof *t->index)) == NULL)
		return -1;
	t->index = p;
	if ((p = realloc(t->segment, (size_t)cap * sizeof *t->segment)) == NULL)
		return -1;
	t->segment = p;
	if ((p = realloc(t->label, (size_t)cap * sizeof *t->label)) == NULL)
		return -1;
	t->label = p;
	if (keep) {
		if ((p = realloc(t->frame, (size_t)cap * sizeof *t->frame)) == NULL)
			return -1;
		t->frame = p;
	}
	t->cap = cap;
	return 0;
}

/* Reads PATH (world space, a rate, a torso, feet and knees); its features
 * are computed by the caller, at the model's stride.  KEEP keeps the
 * frames.  0, or -1 after a message. */
static int
take_read(take *t, const char *path, int keep)
{
	static ksk_frame f;
	const char *why;
	tool_in in;
	int rc, j;

	memset(t, 0, sizeof *t);
	t->path = path;
	if (tool_in_open(&in, path, KSK_KIND_SKELETON) < 0)
		return -1;
	if ((t->h = ksk_header_dup(in.h)) == NULL) {
		tool_error("out of memory");
		goto bad;
	}
	if (ksk_header_space(in.h) != KSK_SPACE_WORLD) {
		tool_header_error(path, "camera-space stream; the classifier needs world "
		    "space, floor at y = 0 (kfloor -w)");
		goto bad;
	}
	if (!(ksk_header_rate(in.h) > 0)) {
		tool_header_error(path, "no frame rate");
		goto bad;
	}
	met_skel_from_header(&t->skel, in.h);
	if (t->skel.njoints <= 0 || cn_joints_from_skel(&t->j, &t->skel, &why) < 0) {
		tool_header_error(path, "joint set lacks %s", t->skel.njoints > 0 ?
		    why : "joints");
		goto bad;
	}
	while ((rc = tool_in_next(&in, &f)) == 1) {
		float *p;

		if (t->n == t->cap) {
			if (t->n == KC_MAX_FRAMES) {
				tool_frame_error(path, t->n, "more than %ld frames", KC_MAX_FRAMES);
				goto bad;
			}
			if (take_grow(t, keep) < 0) {
				tool_error("out of memory");
				goto bad;
			}
		}
		p = t->pose + (size_t)t->n * t->skel.njoints * 3;
		for (j = 0; j < t->skel.njoints; j++) {
			p[3 * j] = f.view[0].joint[j][0];
			p[3 * j + 1] = f.view[0].joint[j][1];
			p[3 * j + 2] = f.view[0].joint[j][2];
		}
		t->index[t->n] = f.index;
		t->segment[t->n] = f.segment;
		if (ksk_header_fields(in.h) & KSK_F_LABELS) {
			t->label[t->n][0] = f.contact[0];
			t->label[t->n][1] = f.contact[1];
		} else
			t->label[t->n][0] = t->label[t->n][1] = KSK_CONTACT_UNKNOWN;
		if (keep)
			t->frame[t->n] = f;
		t->n++;
	}
	if (rc < 0)
		goto bad;
	tool_in_close(&in);
	return 0;
bad:
	tool_in_close(&in);
	take_free(t);
	return -1;
}

static int
take_features(take *t, double period_ms)
{
	cn_motion m = { t->n, t->skel.njoints, t->pose, t->index, t->segment,
	    ksk_header_rate(t->h) };

	return cn_features(&t->d, t->path, &m, &t->j, period_ms);
}

/* ---- train ---- */

typedef struct topts {
	const char *output;
	int force, epochs, batch, cell, units, dense_units, half;
	double lr, period_ms;
	uint64_t seed;
} topts;

/* Window (take, frame) pairs of the training data. */
typedef struct win {
	int take;
	long k;
	int foot;	/* 0 left, 1 right: the frame seen mirrored */
} win;

/* A training run: the takes, their labelled windows (one per labelled
 * foot and frame), the input statistics and the model being trained. */
typedef struct trainer {
	const topts *o;
	int ntakes;
	take *tk;
	win *wn;
	long nw, nfr, pos[2], known[2];
	double sum[CN_NFEAT], sq[CN_NFEAT], rate0, loss;
	nn_model m;
	nn_config c;
	char hist[8192];
} trainer;

/* Reads the takes ARGV[0 .. ARGC - 1] into TR and lists their labelled
 * windows; 0, or -1 after a message. */
static int
collect_windows(trainer *tr, int argc, char **argv)
{
	long cap = 0, i;
	int t, f, q;

	if ((tr->tk = calloc((size_t)argc, sizeof *tr->tk)) == NULL) {
		tool_error("out of memory");
		return -1;
	}
	tr->ntakes = argc;
	for (t = 0; t < argc; t++) {
		take *tt = &tr->tk[t];

		if (take_read(tt, argv[t], 0) < 0 || take_features(tt, tr->o->period_ms) < 0)
			return -1;
		if (tr->rate0 == 0)
			tr->rate0 = ksk_header_rate(tt->h);
		for (i = 0; i < tt->n; i++) {
			if (tr->nw + 2 > cap) {
				win *p = realloc(tr->wn, (size_t)(cap = cap ? 2 * cap : 4096) *
				    sizeof *tr->wn);

				if (p == NULL) {
					tool_error("out of memory");
					return -1;
				}
				tr->wn = p;
			}
			/* A window per labelled foot, the right one's mirrored:
			 * one net for both feet, which treats them alike whatever
			 * the training movements did with each. */
			for (f = 0; f < 2; f++)
				if (tt->label[i][f] != KSK_CONTACT_UNKNOWN) {
					tr->known[f]++;
					tr->pos[f] += tt->label[i][f] == KSK_CONTACT_YES;
					tr->wn[tr->nw].take = t;
					tr->wn[tr->nw].k = i;
					tr->wn[tr->nw++].foot = f;
				}
			for (q = 0; q < CN_NFEAT; q++) {
				double x = tt->d.x[(size_t)i * CN_NFEAT + q];

				tr->sum[q] += x;
				tr->sq[q] += x * x;
			}
			tr->nfr++;
		}
	}
	if (tr->nw == 0) {
		tool_error("no labelled frames to train on (klabel labels takes)");
		return -1;
	}
	return 0;
}

/* The net of TR's options, its standardisation from the windows'
 * statistics and its first weights; 0, or -1 out of memory. */
static int
make_model(trainer *tr, rng_state *rng)
{
	const topts *o = tr->o;
	nn_model *m = &tr->m;
	nn_config *c = &tr->c;
	int q;

	memset(c, 0, sizeof *c);
	c->cell = o->cell;
	c->act = NN_TANH;
	c->layers = 1;
	c->units = o->units;
	c->dense_layers = 1;
	c->dense_units = o->dense_units;
	c->steps = 2 * o->half + 1;
	c->nin = CN_NFEAT;
	c->nout = 1;
	if (nn_net_init(&m->net, c, o->batch) < 0 || nn_net_adam_init(&m->net) < 0 ||
	    (m->h = ksk_header_new(KSK_KIND_MODEL)) == NULL ||
	    ksk_header_add_channel(m->h, CN_OUTPUT, "1") < 0 ||
	    ksk_header_set_rate(m->h, tr->rate0) < 0 ||
	    nn_config_to_header(c, m->h) < 0)
		return -1;
	m->in_src = calloc(CN_NFEAT, sizeof *m->in_src);
	m->in_mean = malloc(CN_NFEAT * sizeof *m->in_mean);
	m->in_std = malloc(CN_NFEAT * sizeof *m->in_std);
	m->out_mean = calloc(1, sizeof *m->out_mean);
	m->out_std = malloc(sizeof *m->out_std);
	m->loss_w = malloc(sizeof *m->loss_w);
	if (m->in_src == NULL || m->in_mean == NULL || m->in_std == NULL ||
	    m->out_mean == NULL || m->out_std == NULL || m->loss_w == NULL)
		return -1;
	/* over the mirrored windows too: the same for both feet */
	for (q = 0; q < CN_NFEAT; q++) {
		double mu = (tr->sum[q] + tr->sum[cn_mirror(q)]) / (2.0 * tr->nfr);
		double var = (tr->sq[q] + tr->sq[cn_mirror(q)]) / (2.0 * tr->nfr) - mu * mu;
		double sd = var > 0 ? sqrt(var) : 0;

		m->in_mean[q] = (float)mu;
		m->in_std[q] = sd > 1e-6 ? (float)sd : 1;
	}
	m->out_std[0] = 1;
	m->loss_w[0] = 1;
	nn_net_init_weights(&m->net, rng);
	nn_no_masks(&m->net);
	return 0;
}

/* One batch of B windows from I: inputs into the net, targets into TGT. */
static void
load_batch(trainer *tr, long i, int b, nn_real *tgt)
{
	const topts *o = tr->o;
	int s, k, q;

	for (s = 0; s < tr->c.steps; s++)
		for (k = 0; k < b; k++) {
			const win *wk = &tr->wn[i + k];
			const take *tt = &tr->tk[wk->take];
			nn_real *row = nn_input_row(&tr->m.net, b, s, k);
			const float *x = tt->d.x + (size_t)cn_window_frame(&tt->d,
			    wk->k, s, o->half) * CN_NFEAT;

			for (q = 0; q < CN_NFEAT; q++) {
				int src = wk->foot ? cn_mirror(q) : q;

				row[q] = (x[src] - tr->m.in_mean[q]) / tr->m.in_std[q];
			}
		}
	for (k = 0; k < b; k++)
		tgt[k] = tr->tk[tr->wn[i + k].take].label[tr->wn[i + k].k][tr->wn[i + k].foot] ==
		    KSK_CONTACT_YES;
}

/* The epochs: shuffled windows in batches, binary cross-entropy on the
 * logit (the engine's backward pass takes any d loss / d y); the loss of
 * each epoch goes to TR's history.  0, or -1 out of memory. */
static int
train_epochs(trainer *tr, rng_state *rng)
{
	const topts *o = tr->o;
	nn_adam adam = { o->lr, 0.9, 0.999, 1e-7, 1, 1 };
	nn_real *tgt = malloc((size_t)o->batch * sizeof *tgt);
	nn_real *dy = malloc((size_t)o->batch * sizeof *dy);
	int64_t step = 0;
	size_t hl = 0;
	long i;
	int e, k;

	if (tgt == NULL || dy == NULL) {
		free(tgt);
		free(dy);
		return -1;
	}
	tr->hist[0] = '\0';
	for (e = 0; e < o->epochs; e++) {
		double lsum = 0, lcnt = 0;

		for (i = tr->nw - 1; i > 0; i--) {
			long j = (long)rng_below(rng, (size_t)i + 1);
			win tmp = tr->wn[i];

			tr->wn[i] = tr->wn[j];
			tr->wn[j] = tmp;
		}
		for (i = 0; i < tr->nw; i += o->batch) {
			int b = tr->nw - i < o->batch ? (int)(tr->nw - i) : o->batch;
			const nn_real *y;

			load_batch(tr, i, b, tgt);
			y = nn_forward(&tr->m.net, b);
			for (k = 0; k < b; k++) {
				double z = y[k], p = 1 / (1 + exp(-z));
				/* log(1 + e^-|z|) form: finite for any z */
				double l = (z > 0 ? z : 0) - z * tgt[k] + log1p(exp(-fabs(z)));

				dy[k] = (nn_real)((p - tgt[k]) / b);
				lsum += l;
			}
			lcnt += b;
			nn_backward_adam(&tr->m.net, b, dy, &adam, step++);
		}
		tr->loss = lsum / lcnt;
		if (hl < sizeof tr->hist - 64)
			hl += (size_t)snprintf(tr->hist + hl, sizeof tr->hist - hl, "%s%d %.6g",
			    e ? "\n" : "", e + 1, tr->loss);
	}
	free(tgt);
	free(dy);
	return 0;
}

/* The model's contact.* and train.* metadata; 0, or -1 out of memory. */
static int
train_meta(trainer *tr, int argc)
{
	const topts *o = tr->o;
	ksk_header *h = tr->m.h;

	if (ksk_header_set_meta(h, "model.task", CN_TASK) < 0 ||
	    meta_set_fmt(h, "contact.half", "%d", o->half) < 0 ||
	    meta_set_fmt(h, "contact.period_ms", "%.17g", o->period_ms) < 0 ||
	    ksk_header_set_meta(h, "contact.features", CN_FEATURES) < 0 ||
	    meta_set_fmt(h, "train.epochs", "%d", o->epochs) < 0 ||
	    meta_set_fmt(h, "train.batch", "%d", o->batch) < 0 ||
	    meta_set_fmt(h, "train.lr", "%.17g", o->lr) < 0 ||
	    meta_set_fmt(h, "train.seed", "%" PRIu64, o->seed) < 0 ||
	    meta_set_fmt(h, "train.takes", "%d", argc) < 0 ||
	    meta_set_fmt(h, "train.windows", "%ld", tr->nw) < 0 ||
	    meta_set_fmt(h, "train.contact_fraction", "%.6f %.6f",
	    tr->known[0] ? (double)tr->pos[0] / tr->known[0] : 0,
	    tr->known[1] ? (double)tr->pos[1] / tr->known[1] : 0) < 0 ||
	    meta_set_fmt(h, "train.loss", "%.9g", tr->loss) < 0 ||
	    ksk_header_set_meta(h, "train.history", tr->hist) < 0)
		return -1;
	return 0;
}

/* Writes TR's model to its output; the exit status. */
static int
write_model(trainer *tr)
{
	tool_out *out;
	ksk_writer *w;
	int ost;

	if ((ost = tool_out_create(&out, tr->o->output, 1, tr->o->force)) != 0)
		return ost;
	if ((w = tool_writer_open(out, tr->m.h, 0)) == NULL) {
		tool_out_discard(out);
		return EXIT_DATA;
	}
	if (nn_model_write_tensors(&tr->m, w, 0) != KSK_OK) {
		tool_writer_error(tool_out_name(out), w);
		tool_writer_discard(w, out);
		return EXIT_DATA;
	}
	return tool_writer_finish(w, out) == 0 ? EXIT_SUCCESS : EXIT_DATA;
}

static int
train(const topts *o, int argc, char **argv)
{
	static trainer tr;	/* static: the history is 8 KiB */
	rng_state rng;
	int t, status = EXIT_DATA;

	memset(&tr, 0, sizeof tr);
	tr.o = o;
	if (collect_windows(&tr, argc, argv) < 0)
		goto done;
	rng_seed(&rng, o->seed);
	if (make_model(&tr, &rng) < 0 || train_epochs(&tr, &rng) < 0 ||
	    train_meta(&tr, argc) < 0) {
		tool_error("out of memory");
		goto done;
	}
	status = write_model(&tr);
done:
	for (t = 0; t < tr.ntakes; t++)
		take_free(&tr.tk[t]);
	free(tr.tk);
	free(tr.wn);
	nn_model_free(&tr.m);
	return status;
}

/* ---- apply ---- */

static int
apply(const char *model, const char *path, const char *output,
    const char *probpath, int force)
{
	int ost;
	cn_model cm;
	take t;
	float *prob = NULL;
	int8_t (*contact)[2] = NULL;
	ksk_header *h = NULL;
	tool_out *out = NULL, *po = NULL;
	ksk_writer *w = NULL;
	int status = EXIT_DATA;
	long k;

	if (cn_model_load(&cm, model, 256) < 0)
		return EXIT_DATA;
	if (take_read(&t, path, 1) < 0) {
		cn_model_free(&cm);
		return EXIT_DATA;
	}
	if (take_features(&t, cm.period_ms) < 0)
		goto done;
	contact = malloc((size_t)(t.n ? t.n : 1) * sizeof *contact);
	prob = malloc((size_t)(t.n ? t.n : 1) * 2 * sizeof *prob);
	if (contact == NULL || prob == NULL || (h = ksk_header_dup(t.h)) == NULL ||
	    ksk_header_set_fields(h, ksk_header_fields(h) | KSK_F_LABELS) < 0) {
		tool_error("out of memory");
		goto done;
	}
	cn_predict(&cm, &t.d, contact, prob);
	ksk_header_set_meta(h, "contact.model", model);
	if (probpath != NULL) {
		FILE *fp;
		if ((po = tool_out_open(probpath, 0, 1)) == NULL)
			goto done;
		fp = tool_out_fp(po);
		fprintf(fp, "frame\tindex\tp_l\tp_r\n");
		for (k = 0; k < t.n; k++)
			fprintf(fp, "%ld\t%" PRId64 "\t%.6f\t%.6f\n", k, t.index[k],
			    prob[2 * k], prob[2 * k + 1]);
	}
	if ((ost = tool_out_create(&out, output, 1, force)) != 0) {
		status = ost;
		goto done;
	}
	if ((w = tool_writer_open(out, h, 0)) == NULL) {
		tool_out_discard(out);
		out = NULL;
		goto done;
	}
	for (k = 0; k < t.n; k++) {
		ksk_frame *f = &t.frame[k];
		if (!(ksk_header_fields(t.h) & KSK_F_LABELS))
			f->phase = NAN;
		f->contact[0] = contact[k][0];
		f->contact[1] = contact[k][1];
		if (tool_writer_put(w, out, f) < 0) {
			w = NULL;
			out = NULL;
			goto done;
		}
	}
	/* the table first: a failed stream then takes it away too */
	if (po != NULL && tool_out_commit(po) < 0) {
		po = NULL;
		tool_writer_discard(w, out);
		out = NULL;
		goto done;
	}
	po = NULL;
	status = tool_writer_finish(w, out) == 0 ? EXIT_SUCCESS : EXIT_DATA;
	out = NULL;
done:
	if (out != NULL)
		tool_writer_discard(w, out);
	if (po != NULL)
		tool_out_discard(po);
	if (h != NULL)
		ksk_header_free(h);
	free(contact);
	free(prob);
	take_free(&t);
	cn_model_free(&cm);
	return status;
}

int
main(int argc, char *argv[])
{
	enum { O_LR = 256, O_CELL, O_UNITS, O_DENSE, O_HALF, O_PERIOD, O_PROB };
	static const struct option longopts[] = {
		TOOL_LONGOPT_OUTPUT,
		{ "model",       required_argument, NULL, 'm' },
		{ "prob",        required_argument, NULL, O_PROB },
		{ "epochs",      required_argument, NULL, 'e' },
		{ "batch",       required_argument, NULL, 'b' },
		{ "seed",        required_argument, NULL, 's' },
		{ "lr",          required_argument, NULL, O_LR },
		{ "cell",        required_argument, NULL, O_CELL },
		{ "units",       required_argument, NULL, O_UNITS },
		{ "dense-units", required_argument, NULL, O_DENSE },
		{ "half",        required_argument, NULL, O_HALF },
		{ "period-ms",   required_argument, NULL, O_PERIOD },
		TOOL_LONGOPT_FORCE,
		TOOL_LONGOPTS_END
	};
	topts o = { NULL, 0, 20, 64, NN_GRU, 16, 16, 4, 0.003, 100.0 / 3, 1 };
	const char *cmd, *model = NULL, *prob = NULL;
	int c, is_train, trained_opt = 0;

	tool_init(argc, argv);
	blas_fix_kernels(argv);
	if (argc > 1 && (strcmp(argv[1], "-h") == 0 || strcmp(argv[1], "--help") == 0))
		usage(stdout, EXIT_SUCCESS);
	if (argc > 1 && (strcmp(argv[1], "-V") == 0 || strcmp(argv[1], "--version") == 0)) {
		print_version();
		return EXIT_SUCCESS;
	}
	if (argc < 2) {
		tool_error("no command: use 'train' or 'apply'");
		usage(stderr, EXIT_USAGE);
	}
	cmd = argv[1];
	if (strcmp(cmd, "train") == 0)
		is_train = 1;
	else if (strcmp(cmd, "apply") == 0)
		is_train = 0;
	else {
		tool_error("unknown command '%s': use 'train' or 'apply'", cmd);
		usage(stderr, EXIT_USAGE);
	}
	argc--;
	argv++;
	while ((c = getopt_long(argc, argv, "o:m:e:b:s:fhV", longopts, NULL)) != -1) {
		switch (c) {
		case 'm': model = optarg; break;
		case O_PROB: prob = optarg; break;
		case 'e': o.epochs = (int)opt_long("epochs", optarg, 1, 100000); trained_opt = 1; break;
		case 'b': o.batch = (int)opt_long("batch", optarg, 1, NN_MAX_BATCH); trained_opt = 1; break;
		case 's': o.seed = (uint64_t)opt_long("seed", optarg, 0, 0x7fffffffL); trained_opt = 1; break;
		case O_LR: o.lr = opt_double("lr", optarg, 1e-7, 1); trained_opt = 1; break;
		case O_CELL:
			if ((o.cell = nn_parse_cell(optarg)) < 0) {
				tool_error("invalid value '%s' for --cell: expected gru, lstm or rnn",
				    optarg);
				return EXIT_USAGE;
			}
			trained_opt = 1;
			break;
		case O_UNITS: o.units = (int)opt_long("units", optarg, 1, 1024); trained_opt = 1; break;
		case O_DENSE: o.dense_units = (int)opt_long("dense-units", optarg, 1, 1024); trained_opt = 1; break;
		case O_HALF: o.half = (int)opt_long("half", optarg, 0, CN_MAX_HALF); trained_opt = 1; break;
		case O_PERIOD: o.period_ms = opt_double("period-ms", optarg, 1, 1e4); trained_opt = 1; break;
		default: tool_std_option(c, &o.output, &o.force, usage); break;
		}
	}
	argc -= optind;
	argv += optind;
	if (is_train) {
		if (model != NULL || prob != NULL) {
			tool_error("-m and --prob belong to 'apply'");
			usage(stderr, EXIT_USAGE);
		}
		if (argc == 0) {
			tool_error("no takes to train on");
			usage(stderr, EXIT_USAGE);
		}
		if (argc > KC_MAX_TAKES) {
			tool_error("more than %d takes", KC_MAX_TAKES);
			return EXIT_USAGE;
		}
		return train(&o, argc, argv);
	}
	if (model == NULL) {
		tool_error("no classifier: use -m MODEL");
		usage(stderr, EXIT_USAGE);
	}
	if (trained_opt) {
		tool_error("the training options belong to 'train'");
		usage(stderr, EXIT_USAGE);
	}
	if (argc > 1) {
		tool_error("one take at a time, not %d", argc);
		usage(stderr, EXIT_USAGE);
	}
	return apply(model, argc ? argv[0] : "-", o.output, prob, o.force);
}
