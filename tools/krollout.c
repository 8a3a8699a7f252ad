/* SPDX-License-Identifier: MIT */
/* krollout.c - generate motion from a net by feeding its predictions back */
#include <config.h>

#include <getopt.h>
#include <stdarg.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "blas.h"
#include "common.h"
#include "options.h"
#include "featmap.h"
#include "krollout/push.h"
#include "nn.h"
#include "nn-model.h"

static void
usage(FILE *fp, int status)
{
	fprintf(fp, "usage: %s [-fk] [-o FILE]... [-S TAKE]... [-O N] [-t SECONDS | -n STEPS]\n"
	    "       [--yaw-abs W] [--pos-abs W] [--root-abs W] [-F FILE]...\n"
	    "       [--push SECONDS [--push-size S] [--push-type TYPE] [--push-joint J]\n"
	    "       [--push-axis AXIS]] MODEL [TAKE...]\n",
	    progname);
	if (status == EXIT_SUCCESS)
		fputs("Generate motion from a model: feed each prediction back as the newest\n"
		    "input step and rebuild world skeletons from the predicted features.\n\n"
		    "  -S, --start FILE      take to start from: a world skeleton or a feature\n"
		    "                        stream (default: the TAKE operands, or stdin);\n"
		    "                        several takes roll out together, one -o each;\n"
		    "                        -s, --seed FILE is its old, deprecated name\n"
		    "  -O, --offset N        the seed window starts at frame N (0)\n"
		    "  -t, --seconds S       generate S seconds (60)\n"
		    "  -n, --steps N         generate N frames\n"
		    "      --yaw-abs W       weight of the absolute root yaw (1)\n"
		    "      --pos-abs W       weight of the predicted positions (1)\n"
		    "      --root-abs W      weight of the absolute root position (0.5)\n"
		    "  -F, --features FILE   also write the predicted features (one per seed)\n"
		    "      --push SECONDS    push the body this long after the seed window\n"
		    "      --push-size S     mm for an offset, mm/s for an impulse (100)\n"
		    "      --push-type TYPE  offset or impulse (offset)\n"
		    "      --push-joint J    the joint pushed (root: the torso, default)\n"
		    "      --push-axis AXIS  x, y, z or -x, -y, -z of the body's frame (x)\n"
		    "  -k, --keep-seed       write the seed window's frames first\n"
		    "  -j, --threads N       threads sharing large products (1)\n"
		    "      --bf16            products of batches in bfloat16 (AVX512-BF16, AMX)\n"
		    "  -f, --force           write binary data even to a terminal\n"
		    "  -o, --output FILE     write to FILE instead of standard output (one per\n"
		    "                        seed)\n"
		    "  -h, --help            display this help and exit\n"
		    "  -V, --version         output version information and exit\n", fp);
	exit(status);
}

/* A bad command line: the message, the usage, exit 2. */
static void __attribute__((format(printf, 1, 2), noreturn))
usage_error(const char *fmt, ...)
{
	char msg[256];
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(msg, sizeof msg, fmt, ap);
	va_end(ap);
	tool_error("%s", msg);
	usage(stderr, EXIT_USAGE);
	abort();
}

typedef struct seed {
	float *v;		/* steps x nout: the window's features */
	int64_t t_us;		/* time of its last frame */
	uint32_t segment;
	int have_a0;
	ksk_frame a0;		/* the segment's first skeleton frame */
} seed;

/* Reads the seed window from a skeleton stream (features computed with
 * the model's layout) or a feature stream (channels found by name). */
static int
read_seed(seed *sd, const char *path, const nn_model *m, const feat_layout *L,
    long offset)
{
	const nn_config *c = &m->net.c;
	tool_in in;
	ksk_frame f;
	feat_fwd fw;
	float *v;
	int *map = NULL, rc, i, got = 0, kind;
	int64_t n = 0;
	uint32_t seg = 0;

	if (tool_in_open(&in, path, 0) < 0)
		return -1;
	kind = ksk_header_kind(in.h);
	if ((v = malloc((size_t)c->nout * sizeof *v)) == NULL ||
	    (map = malloc((size_t)c->nout * sizeof *map)) == NULL) {
		tool_error("out of memory");
		goto bad;
	}
	if (kind == KSK_KIND_SKELETON) {
		if (ksk_header_space(in.h) != KSK_SPACE_WORLD) {
			tool_header_error(path, "the seed must be a world-space skeleton "
			    "stream (kfloor's output) or a feature stream");
			goto bad;
		}
		if (ksk_header_joints(in.h) != L->njoints)
			goto joints;
		for (i = 0; i < L->njoints; i++)
			if (strcmp(ksk_header_joint_name(in.h, i), L->joint[i]) != 0)
				goto joints;
		if ((rc = feat_fwd_init(&fw, L, in.h)) != FEAT_OK) {
			tool_header_error(path, "%s", feat_strerror(rc));
			goto bad;
		}
	} else if (kind == KSK_KIND_FEATURE) {
		for (i = 0; i < c->nout; i++) {
			const char *name = ksk_header_channel_name(m->h, i);
			if ((map[i] = ksk_header_find_channel(in.h, name)) < 0) {
				tool_header_error(path, "no channel '%s' that the model "
				    "predicts", name);
				goto bad;
			}
		}
	} else {
		tool_header_error(path, "a model stream cannot seed a rollout");
		goto bad;
	}
	ksk_frame_init(&f, in.h);
	while (got < c->steps && (rc = tool_in_next(&in, &f)) == 1) {
		int first = n == 0 || f.segment != seg;
		if (kind == KSK_KIND_SKELETON) {
			int r = feat_forward(&fw, &f, v);
			if (r != FEAT_OK) {
				tool_frame_error(path, n, "%s", feat_strerror(r));
				goto bad;
			}
			if (first) {
				sd->a0 = f;
				sd->have_a0 = 1;
			}
			sd->t_us = feat_fwd_time(&fw, &f);
		} else {
			for (i = 0; i < c->nout; i++)
				v[i] = f.values[map[i]];
			sd->t_us = f.device_us;
		}
		if (first && got > 0) {
			tool_frame_error(path, n, "the segment changes inside the "
			    "seed window");
			goto bad;
		}
		seg = f.segment;
		if (n >= offset) {
			for (i = 0; i < c->nout; i++)
				if (!isfinite(v[i])) {
					tool_frame_error(path, n, "feature '%s' is not finite",
					    ksk_header_channel_name(m->h, i));
					goto bad;
				}
			memcpy(sd->v + (size_t)got * c->nout, v, (size_t)c->nout * sizeof *v);
			got++;
		}
		n++;
	}
	if (got < c->steps) {
		if (ksk_reader_error(in.r) == KSK_OK)
			tool_error("%s: %" PRId64 " frames, fewer than the %ld + %d the "
			    "seed window needs", tool_name(path), n, offset, c->steps);
		goto bad;
	}
	/* Read on to the end marker: a seed cut short is refused, not used. */
	while ((rc = tool_in_next(&in, &f)) == 1)
		;
	if (rc < 0)
		goto bad;
	sd->segment = seg;
	free(v);
	free(map);
	tool_in_close(&in);
	return 0;
joints:
	tool_header_error(path, "the seed's joints differ from the model's");
bad:
	free(v);
	free(map);
	tool_in_close(&in);
	return -1;
}

/* Thresholded contacts and a unit phase vector, as the net was trained. */
static void
tidy(const feat_layout *L, float *v)
{
	int k;

	for (k = 0; k < 2; k++)
		v[L->contact + k] = v[L->contact + k] > 0.5f ? 1.0f : 0.0f;
	if (L->phase_mode == FEAT_PHASE_SINCOS) {
		float s = v[L->phase], co = v[L->phase + 1];
		float r = sqrtf(s * s + co * co);
		if (r > 0) {
			v[L->phase] = s / r;
			v[L->phase + 1] = co / r;
		}
	} else {
		float a = fmodf(v[L->phase], (float)(2 * M_PI));
		v[L->phase] = a < 0 ? a + (float)(2 * M_PI) : a;
	}
}

/* Puts features V (outputs' order) as step T of window W of a batch of
 * B, standardised. */
static void
put_step(nn_model *m, int b, int t, int w, const float *v)
{
	nn_net *net = &m->net;
	nn_real *x = nn_input_row(net, b, t, w);
	int j;

	for (j = 0; j < net->c.nin; j++)
		x[j] = (v[m->in_src[j]] - m->in_mean[j]) / m->in_std[j];
}

/* Most seeds in one batch: each holds two open outputs. */
#define MAX_SEEDS 256
/* The most frames one rollout generates, by --steps or --seconds. */
#define MAX_STEPS 100000000L

/*
 * One rollout of a batch: its seed, the inverse map that rebuilds its
 * skeletons, and its outputs.  All of a batch's windows go through the
 * net together, one row each, so that N rollouts cost one matrix
 * product per layer and step instead of N matrix-vector ones.
 */
typedef struct rollout {
	const char *seed_path, *out_path, *feat_path;
	seed sd;
	feat_inv inv;
	tool_out *out, *fout;
	ksk_writer *w, *fw;
	ksk_frame of, ff;
	float *v;		/* the step's prediction, nout */
} rollout;

typedef struct run {
	nn_model m;
	const char *model_path;
	feat_layout L;
	feat_blend blend;
	double rate;
	long offset, steps;
	int keep, force, n;
	rollout *ro;
	ksk_header *sh, *fh;	/* skeleton and feature output headers */
	push pu;		/* --push: the same push for every rollout */
} run;

/* Opens writers on rollout R's outputs. */
static int
rollout_open(run *u, rollout *r)
{
	if ((r->w = tool_writer_open(r->out, u->sh, 0)) == NULL)
		return -1;
	ksk_frame_init(&r->of, u->sh);
	if (r->fout == NULL)
		return 0;
	if ((r->fw = tool_writer_open(r->fout, u->fh, 0)) == NULL)
		return -1;
	ksk_frame_init(&r->ff, u->fh);
	r->ff.nvalues = u->m.net.c.nout;
	r->ff.segment = r->sd.segment;
	return 0;
}

/* Reads rollout R's seed and puts its window as row W of the batch; the
 * seed's frames go out first with --keep-seed. */
static int
rollout_seed(run *u, rollout *r, int w)
{
	int T = u->m.net.c.steps, t;

	if ((r->sd.v = malloc((size_t)T * u->m.net.c.nout * sizeof *r->sd.v)) == NULL ||
	    (r->v = malloc((size_t)u->m.net.c.nout * sizeof *r->v)) == NULL) {
		tool_error("out of memory");
		return -1;
	}
	if (read_seed(&r->sd, r->seed_path, &u->m, &u->L, u->offset) < 0)
		return -1;
	feat_inv_init(&r->inv, &u->L, &u->blend);
	if (r->sd.have_a0 && feat_inv_start_frame(&r->inv, &r->sd.a0) != FEAT_OK) {
		tool_frame_error(r->seed_path, 0, "the first frame of the seed's "
		    "segment has no orientation");
		return -1;
	}
	if (rollout_open(u, r) < 0)
		return -1;
	for (t = 0; t < T; t++) {
		const float *sv = r->sd.v + (size_t)t * u->m.net.c.nout;
		int64_t ts = r->sd.t_us - (int64_t)((T - 1 - t) * 1e6 / u->rate + 0.5);
		int rc = feat_inverse(&r->inv, sv, ts, r->sd.segment, &r->of);
		if (rc != FEAT_OK) {
			tool_frame_error(r->seed_path, u->offset + t, "%s",
			    feat_strerror(rc));
			return -1;
		}
		put_step(&u->m, u->n, t, w, sv);
		if (u->keep) {
			r->of.index = u->offset + t;
			if (tool_writer_put(r->w, r->out, &r->of) < 0)
				return -1;
		}
	}
	return 0;
}

/* Step K of rollout R from its row Y of the net's output: rebuild, write,
 * and feed it back as the newest step of window W. */
static int
rollout_step(run *u, rollout *r, int w, long k, const nn_real *y)
{
	nn_model *m = &u->m;
	int T = m->net.c.steps, i, t, rc;
	int64_t t_us;

	for (i = 0; i < m->net.c.nout; i++)
		r->v[i] = (float)(y[i] * m->out_std[i] + m->out_mean[i]);
	tidy(&u->L, r->v);
	if (u->pu.on && k == u->pu.step)
		push_apply(&u->pu, &u->L, r->v, 1 / u->rate);
	t_us = r->sd.t_us + (int64_t)(k * 1e6 / u->rate + 0.5);
	if ((rc = feat_inverse(&r->inv, r->v, t_us, r->sd.segment, &r->of)) != FEAT_OK) {
		if (u->n > 1)
			tool_frame_error(tool_name(u->model_path), u->offset + T - 1 + k,
			    "the model predicts a frame that cannot be made from "
			    "%s: %s", tool_name(r->seed_path), feat_strerror(rc));
		else
			tool_frame_error(tool_name(u->model_path), u->offset + T - 1 + k,
			    "the model predicts a frame that cannot be made: %s",
			    feat_strerror(rc));
		return -1;
	}
	r->of.index = u->offset + T - 1 + k;
	if (tool_writer_put(r->w, r->out, &r->of) < 0)
		return -1;
	if (r->fw != NULL) {
		r->ff.index = r->of.index;
		r->ff.device_us = t_us;
		r->ff.values = r->v;
		if (tool_writer_put(r->fw, r->fout, &r->ff) < 0)
			return -1;
	}
	for (t = 0; t + 1 < T; t++)
		memcpy(nn_input_row(&m->net, u->n, t, w),
		    nn_input_row(&m->net, u->n, t + 1, w),
		    (size_t)m->net.c.nin * sizeof(nn_real));
	put_step(m, u->n, T - 1, w, r->v);
	return 0;
}

/* Predict, write, shift the windows: no allocation per step. */
static int
roll(run *u)
{
	size_t nout = (size_t)u->m.net.c.nout;
	long k;
	int i;

	nn_no_masks(&u->m.net);
	for (k = 1; k <= u->steps; k++) {
		const nn_real *y = nn_forward(&u->m.net, u->n);
		for (i = 0; i < u->n; i++)
			if (rollout_step(u, &u->ro[i], i, k, y + i * nout) < 0)
				return -1;
	}
	return 0;
}

/* Finishes every output (0), or discards every one not yet finished. */
static int
finish(run *u, int ok)
{
	int i, rc = ok ? 0 : -1;

	for (i = 0; i < u->n; i++) {
		rollout *r = &u->ro[i];
		if (r->fw != NULL) {
			if (rc == 0 && tool_writer_finish(r->fw, r->fout) < 0)
				rc = -1;
			else if (rc < 0)
				tool_writer_discard(r->fw, r->fout);
		} else if (r->fout != NULL)
			tool_out_discard(r->fout);
		r->fw = NULL;
		r->fout = NULL;
		if (r->w != NULL) {
			if (rc == 0 && tool_writer_finish(r->w, r->out) < 0)
				rc = -1;
			else if (rc < 0)
				tool_writer_discard(r->w, r->out);
		} else if (r->out != NULL)
			tool_out_discard(r->out);
		r->w = NULL;
		r->out = NULL;
	}
	return rc;
}

/* The output headers: skeletons, and the model's target channels. */
static int
make_headers(run *u)
{
	int i;

	if ((u->sh = feat_skeleton_header(&u->L, u->rate)) == NULL)
		goto nomem;
	if (u->pu.on) {
		char d[256];

		push_describe(&u->pu, d, sizeof d);
		if (ksk_header_set_meta(u->sh, "rollout.push", d) < 0)
			goto nomem;
	}
	for (i = 0; i < u->n && u->ro[i].feat_path == NULL; i++)
		;
	if (i == u->n)
		return 0;
	if ((u->fh = ksk_header_new(KSK_KIND_FEATURE)) == NULL ||
	    ksk_header_set_rate(u->fh, u->rate) < 0)
		goto nomem;
	for (i = 0; i < u->m.net.c.nout; i++)
		if (ksk_header_add_channel(u->fh, ksk_header_channel_name(u->m.h, i),
		    ksk_header_channel_unit(u->m.h, i)) < 0)
			goto nomem;
	return 0;
nomem:
	tool_error("out of memory");
	return -1;
}

/* Reads the model, sized for a batch of U->n windows, and its layout. */
static int
load_model(run *u)
{
	nn_model_err err;
	const char *lwhy;
	tool_in min;

	if (tool_in_open(&min, u->model_path, KSK_KIND_MODEL) < 0)
		return -1;
	if (nn_model_read(&u->m, min.r, u->n, &err) < 0) {
		nn_model_error(u->model_path, min.r, &err);
		tool_in_close(&min);
		return -1;
	}
	tool_in_close(&min);
	u->rate = ksk_header_rate(u->m.h);
	if (feat_layout_from_header(&u->L, u->m.h, "", &lwhy) != FEAT_OK) {
		tool_header_error(u->model_path, "the model does not predict kfeat's "
		    "features: %s", lwhy);
		return -1;
	}
	if (!(u->rate > 0)) {
		tool_header_error(u->model_path, "the model has no frame rate");
		return -1;
	}
	/* Below this, step times (steps / rate) would leave int64 microseconds. */
	if (u->rate < 1e-3) {
		tool_header_error(u->model_path, "frame rate %g Hz is under 0.001", u->rate);
		return -1;
	}
	return 0;
}

enum { OPT_YAW = 256, OPT_POS, OPT_ROOT, OPT_BF16, OPT_OLDSEED, OPT_PUSH,
	OPT_PUSH_SIZE, OPT_PUSH_TYPE, OPT_PUSH_JOINT, OPT_PUSH_AXIS };

/* The command line's seeds, outputs and settings that are not U's. */
typedef struct cmdline {
	const char *seeds[MAX_SEEDS], *outs[MAX_SEEDS], *feats[MAX_SEEDS];
	int nseed, nouts, nfeat, threads, bf16;
	double seconds;
} cmdline;

static const struct option longopts[] = {
	{ "start", required_argument, NULL, 'S' },
	{ "seed", required_argument, NULL, OPT_OLDSEED },
	{ "offset", required_argument, NULL, 'O' },
	{ "seconds", required_argument, NULL, 't' },
	{ "steps", required_argument, NULL, 'n' },
	{ "yaw-abs", required_argument, NULL, OPT_YAW },
	{ "pos-abs", required_argument, NULL, OPT_POS },
	{ "root-abs", required_argument, NULL, OPT_ROOT },
	{ "push", required_argument, NULL, OPT_PUSH },
	{ "push-size", required_argument, NULL, OPT_PUSH_SIZE },
	{ "push-type", required_argument, NULL, OPT_PUSH_TYPE },
	{ "push-joint", required_argument, NULL, OPT_PUSH_JOINT },
	{ "push-axis", required_argument, NULL, OPT_PUSH_AXIS },
	{ "features", required_argument, NULL, 'F' },
	{ "keep-seed", no_argument, NULL, 'k' },
	{ "threads", required_argument, NULL, 'j' },
	{ "bf16", no_argument, NULL, OPT_BF16 },
	TOOL_LONGOPT_FORCE, TOOL_LONGOPT_OUTPUT,
	TOOL_LONGOPTS_END
};

/* Options to U and CM.  The first operand's index comes back. */
static int
parse_options(run *u, cmdline *cm, int argc, char *argv[])
{
	int c;

	while ((c = getopt_long(argc, argv, "S:s:O:t:n:F:kj:fo:hV", longopts, NULL)) != -1) {
		switch (c) {
		case 's': case OPT_OLDSEED:
			/* the suite's other --seed options take a random seed */
			tool_warn("%s FILE is deprecated: use -S/--start FILE (elsewhere "
			    "--seed is a random seed)", c == 's' ? "-s" : "--seed");
			/* FALLTHROUGH */
		case 'S':
			if (cm->nseed == MAX_SEEDS)
				usage_error("at most %d seeds", MAX_SEEDS);
			cm->seeds[cm->nseed++] = optarg;
			break;
		case 'O': u->offset = opt_long("offset", optarg, 0, 1000000000L); break;
		case 't': cm->seconds = opt_double("seconds", optarg, 0, 1e7); u->steps = -1; break;
		case 'n': u->steps = opt_long("steps", optarg, 0, MAX_STEPS); break;
		case OPT_YAW: u->blend.yaw_abs = opt_double("yaw-abs", optarg, 0, 1); break;
		case OPT_POS: u->blend.pos_abs = opt_double("pos-abs", optarg, 0, 1); break;
		case OPT_ROOT: u->blend.root_abs = opt_double("root-abs", optarg, 0, 1); break;
		case 'F':
			if (cm->nfeat == MAX_SEEDS)
				usage_error("at most %d -F outputs", MAX_SEEDS);
			cm->feats[cm->nfeat++] = optarg;
			break;
		case 'k': u->keep = 1; break;
		case 'j': cm->threads = (int)opt_long("threads", optarg, 1, 256); break;
		case OPT_BF16: cm->bf16 = 1; break;
		case OPT_PUSH: u->pu.on = 1; u->pu.at_s = opt_double("push", optarg, 0, 1e7); break;
		case OPT_PUSH_SIZE: u->pu.size = opt_double("push-size", optarg, -1e5, 1e5); break;
		case OPT_PUSH_TYPE:
			if ((u->pu.type = push_parse_type(optarg)) < 0)
				usage_error("invalid value '%s' for --push-type: not offset or impulse", optarg);
			break;
		case OPT_PUSH_JOINT: u->pu.joint = optarg; break;
		case OPT_PUSH_AXIS:
			if (push_parse_axis(&u->pu, optarg) < 0)
				usage_error("invalid value '%s' for --push-axis: not x, y, z, -x, -y or -z", optarg);
			break;
		case 'o':
			if (cm->nouts == MAX_SEEDS)
				usage_error("at most %d -o outputs", MAX_SEEDS);
			cm->outs[cm->nouts++] = optarg;
			break;
		default: tool_std_option(c, NULL, &u->force, usage); break;
		}
	}
	return optind;
}

/* The MODEL and SEED operands, and the usage errors of seeds against
 * outputs. */
static void
take_operands(run *u, cmdline *cm, int argc, char *argv[])
{
	int i, stdin_seeds = 0;

	if (argc < 1) {
		tool_error("missing the MODEL operand");
		usage(stderr, EXIT_USAGE);
	}
	u->model_path = argv[0];
	if (argc > 1 && cm->nseed > 0) {
		tool_error("takes given both with -S and as operands");
		usage(stderr, EXIT_USAGE);
	}
	for (i = 1; i < argc; i++) {
		if (cm->nseed == MAX_SEEDS)
			usage_error("at most %d seeds", MAX_SEEDS);
		cm->seeds[cm->nseed++] = argv[i];
	}
	if (cm->nseed == 0)
		cm->seeds[cm->nseed++] = "-";
	for (i = 0; i < cm->nseed; i++)
		stdin_seeds += strcmp(cm->seeds[i], "-") == 0;
	if (stdin_seeds > (strcmp(u->model_path, "-") == 0 ? 0 : 1)) {
		tool_error(stdin_seeds > 1 ? "only one seed can be standard input" :
		    "the model and the seed cannot both be standard input");
		usage(stderr, EXIT_USAGE);
	}
	if (cm->nseed > 1 && cm->nouts != cm->nseed)
		usage_error("%d seeds need %d -o outputs, one each (%d given)",
		    cm->nseed, cm->nseed, cm->nouts);
	if (cm->nseed == 1 && cm->nouts > 1)
		usage_error("%d -o outputs for one seed", cm->nouts);
	if (cm->nfeat > 0 && cm->nfeat != cm->nseed)
		usage_error("%d seeds need %d -F outputs, or none (%d given)",
		    cm->nseed, cm->nseed, cm->nfeat);
}

/* U's rollouts, one per seed, with their outputs open: a terminal is
 * refused before anything is read.  An exit status, EXIT_SUCCESS when
 * all are open. */
static int
rollouts_open(run *u, const cmdline *cm)
{
	int i;

	u->n = cm->nseed;
	if ((u->ro = calloc((size_t)cm->nseed, sizeof *u->ro)) == NULL) {
		tool_error("out of memory");
		return EXIT_DATA;
	}
	for (i = 0; i < cm->nseed; i++) {
		u->ro[i].seed_path = cm->seeds[i];
		u->ro[i].out_path = cm->nouts > 0 ? cm->outs[i] : NULL;
		u->ro[i].feat_path = cm->nfeat > 0 ? cm->feats[i] : NULL;
	}
	for (i = 0; i < cm->nseed; i++) {
		rollout *r = &u->ro[i];
		int ost;

		if ((ost = tool_out_create(&r->out, r->out_path, 1, u->force)) != 0 ||
		    (r->feat_path != NULL &&
		    (ost = tool_out_create(&r->fout, r->feat_path, 1, 1)) != 0))
			return ost;
	}
	return EXIT_SUCCESS;
}

/* Loads the model and runs every rollout of U for SECONDS (or U->steps
 * frames); an exit status. */
static int
rollout_all(run *u, double seconds)
{
	const char *why;
	int i;

	if (load_model(u) < 0)
		return EXIT_DATA;
	if (u->pu.on && push_resolve(&u->pu, &u->L, u->rate, &why) < 0) {
		tool_error("invalid value '%s' for --push-joint: %s", u->pu.joint, why);
		return EXIT_USAGE;
	}
	if (u->steps < 0) {
		/* --steps' own bound: the model's rate (up to 1e6 Hz) times
		 * --seconds would otherwise set any trip count. */
		double n = floor(seconds * u->rate + 0.5);

		if (n > (double)MAX_STEPS) {
			tool_header_error(u->model_path, "%g s at the model's %g Hz is more "
			    "than %ld frames", seconds, u->rate, MAX_STEPS);
			return EXIT_DATA;
		}
		u->steps = (long)n;
	}
	if (make_headers(u) < 0)
		return EXIT_DATA;
	for (i = 0; i < u->n; i++)
		if (rollout_seed(u, &u->ro[i], i) < 0)
			return EXIT_DATA;
	if (roll(u) < 0)
		return EXIT_DATA;
	return finish(u, 1) < 0 ? EXIT_DATA : EXIT_SUCCESS;
}

int
main(int argc, char *argv[])
{
	static cmdline cm;
	const char *why;
	int first, status, i;
	run u;

	tool_init(argc, argv);
	blas_fix_kernels(argv);
	memset(&u, 0, sizeof u);
	u.blend = (feat_blend)FEAT_BLEND_DEFAULT;
	u.steps = -1;
	u.pu = (push){ 0, 0, 100, PUSH_OFFSET, NULL, 0, 1, -1, 0 };
	cm.seconds = 60;
	cm.threads = 1;
	first = parse_options(&u, &cm, argc, argv);
	take_operands(&u, &cm, argc - first, argv + first);
	blas_set_threads(cm.threads);
	if (cm.bf16 && blas_set_bf16(1) < 0) {
		blas_bf16_supported(&why);
		tool_error("--bf16: %s", why);
		return EXIT_USAGE;
	}
	if ((status = rollouts_open(&u, &cm)) == EXIT_SUCCESS)
		status = rollout_all(&u, cm.seconds);
	if (status != EXIT_SUCCESS && u.ro != NULL)
		finish(&u, 0);
	for (i = 0; u.ro != NULL && i < u.n; i++) {
		free(u.ro[i].sd.v);
		free(u.ro[i].v);
	}
	free(u.ro);
	if (u.sh != NULL)
		ksk_header_free(u.sh);
	if (u.fh != NULL)
		ksk_header_free(u.fh);
	nn_model_free(&u.m);
	return status;
}
