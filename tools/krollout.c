/* SPDX-License-Identifier: MIT */
/* krollout.c - generate motion from a net by feeding its predictions back */
#include <config.h>

#include <getopt.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "blas.h"
#include "common.h"
#include "featmap.h"
#include "krollout-push.h"
#include "nn.h"

static void
usage(FILE *fp, int status)
{
	fprintf(fp, "usage: %s [-fk] [-o FILE] [-s SEED] [-O N] [-t SECONDS | -n STEPS]\n"
	    "       [--yaw-abs W] [--pos-abs W] [--root-abs W] [-F FILE]\n"
	    "       [--push SECONDS [--push-size S] [--push-type TYPE] [--push-joint J]\n"
	    "       [--push-axis AXIS]] MODEL [SEED]\n",
	    progname);
	if (status == EXIT_SUCCESS)
		fputs("Generate motion from a model: feed each prediction back as the newest\n"
		    "input step and rebuild world skeletons from the predicted features.\n\n"
		    "  -s, --seed FILE       take to start from: a world skeleton or a feature\n"
		    "                        stream (default: the SEED operand, or stdin)\n"
		    "  -O, --offset N        the seed window starts at frame N (0)\n"
		    "  -t, --seconds S       generate S seconds (60)\n"
		    "  -n, --steps N         generate N frames\n"
		    "      --yaw-abs W       weight of the absolute root yaw (1)\n"
		    "      --pos-abs W       weight of the predicted positions (1)\n"
		    "      --root-abs W      weight of the absolute root position (0.5)\n"
		    "  -F, --features FILE   also write the predicted features\n"
		    "      --push SECONDS    push the body this long after the seed window\n"
		    "      --push-size S     mm for an offset, mm/s for an impulse (100)\n"
		    "      --push-type TYPE  offset or impulse (offset)\n"
		    "      --push-joint J    the joint pushed (root: the torso, default)\n"
		    "      --push-axis AXIS  x, y, z or -x, -y, -z of the body's frame (x)\n"
		    "  -k, --keep-seed       write the seed window's frames first\n"
		    "  -j, --threads N       threads sharing large products (1)\n"
		    "  -f, --force           write binary data even to a terminal\n"
		    "  -o, --output FILE     write to FILE instead of standard output\n"
		    "  -h, --help            display this help and exit\n"
		    "  -V, --version         output version information and exit\n", fp);
	exit(status);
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

/* Puts features V (outputs' order) as the window's step T, standardised. */
static void
put_step(nn_model *m, int t, const float *v)
{
	nn_net *net = &m->net;
	nn_real *x = nn_input_row(net, 1, t, 0);
	int j;

	for (j = 0; j < net->c.nin; j++)
		x[j] = (v[m->in_src[j]] - m->in_mean[j]) / m->in_std[j];
}

enum { OPT_YAW = 256, OPT_POS, OPT_ROOT, OPT_PUSH, OPT_PUSH_SIZE, OPT_PUSH_TYPE,
	OPT_PUSH_JOINT, OPT_PUSH_AXIS };

int
main(int argc, char *argv[])
{
	static const struct option longopts[] = {
		{ "seed", required_argument, NULL, 's' },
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
		{ "force", no_argument, NULL, 'f' },
		{ "output", required_argument, NULL, 'o' },
		{ "help", no_argument, NULL, 'h' },
		{ "version", no_argument, NULL, 'V' },
		{ NULL, 0, NULL, 0 }
	};
	feat_blend blend = FEAT_BLEND_DEFAULT;
	const char *seed_path = NULL, *model_path, *out_path = NULL, *feat_path = NULL;
	double seconds = 60, rate;
	long offset = 0, steps = -1, k;
	int c, force = 0, keep = 0, threads = 1, status = EXIT_DATA, i, t, T;
	char why[256];
	tool_in min;
	nn_model m;
	feat_layout L;
	feat_inv inv;
	seed sd;
	ksk_header *sh = NULL, *fh = NULL;
	tool_out *out = NULL, *fout = NULL;
	ksk_writer *w = NULL, *fw = NULL;
	ksk_frame of, ff;
	float *v = NULL;
	const char *lwhy;
	int64_t t_us;
	push pu = { 0, 0, 100, PUSH_OFFSET, NULL, 0, 1, -1, 0 };

	tool_init(argc, argv);
	blas_fix_kernels(argv);
	while ((c = getopt_long(argc, argv, "s:O:t:n:F:kj:fo:hV", longopts, NULL)) != -1) {
		switch (c) {
		case 's': seed_path = optarg; break;
		case 'O': offset = opt_long("offset", optarg, 0, 1000000000L); break;
		case 't': seconds = opt_double("seconds", optarg, 0, 1e7); steps = -1; break;
		case 'n': steps = opt_long("steps", optarg, 0, 100000000L); break;
		case OPT_YAW: blend.yaw_abs = opt_double("yaw-abs", optarg, 0, 1); break;
		case OPT_POS: blend.pos_abs = opt_double("pos-abs", optarg, 0, 1); break;
		case OPT_ROOT: blend.root_abs = opt_double("root-abs", optarg, 0, 1); break;
		case OPT_PUSH: pu.on = 1; pu.at_s = opt_double("push", optarg, 0, 1e7); break;
		case OPT_PUSH_SIZE: pu.size = opt_double("push-size", optarg, -1e5, 1e5); break;
		case OPT_PUSH_TYPE:
			if ((pu.type = push_parse_type(optarg)) < 0) {
				tool_error("invalid value '%s' for --push-type: not offset or impulse", optarg);
				return EXIT_USAGE;
			}
			break;
		case OPT_PUSH_JOINT: pu.joint = optarg; break;
		case OPT_PUSH_AXIS:
			if (push_parse_axis(&pu, optarg) < 0) {
				tool_error("invalid value '%s' for --push-axis: not x, y, z, -x, -y or -z", optarg);
				return EXIT_USAGE;
			}
			break;
		case 'F': feat_path = optarg; break;
		case 'k': keep = 1; break;
		case 'j': threads = (int)opt_long("threads", optarg, 1, 256); break;
		case 'f': force = 1; break;
		case 'o': out_path = optarg; break;
		case 'h': usage(stdout, EXIT_SUCCESS); break;
		case 'V': print_version(); return EXIT_SUCCESS;
		default: usage(stderr, EXIT_USAGE); break;
		}
	}
	argc -= optind;
	argv += optind;
	if (argc < 1 || argc > 2 || (argc == 2 && seed_path != NULL)) {
		tool_error(argc < 1 ? "missing the MODEL operand" : "too many operands");
		usage(stderr, EXIT_USAGE);
	}
	model_path = argv[0];
	if (argc == 2)
		seed_path = argv[1];
	if (seed_path == NULL)
		seed_path = "-";
	if (strcmp(model_path, "-") == 0 && strcmp(seed_path, "-") == 0) {
		tool_error("the model and the seed cannot both be standard input");
		usage(stderr, EXIT_USAGE);
	}
	blas_set_threads(threads);
	if ((out = tool_out_open(out_path, 1, force)) == NULL)
		return tool_out_refused() ? EXIT_USAGE : EXIT_DATA;

	/* The model, and the feature layout its outputs must have. */
	if (tool_in_open(&min, model_path, KSK_KIND_MODEL) < 0) {
		tool_out_discard(out);
		return EXIT_DATA;
	}
	if (nn_model_read(&m, min.r, 1, why, sizeof why) < 0) {
		if (why[0] != '\0')
			tool_frame_error(model_path, ksk_reader_frame(min.r), "%s", why);
		else
			tool_reader_error(model_path, min.r);
		tool_in_close(&min);
		tool_out_discard(out);
		return EXIT_DATA;
	}
	tool_in_close(&min);
	memset(&sd, 0, sizeof sd);
	T = m.net.c.steps;
	rate = ksk_header_rate(m.h);
	if (feat_layout_from_header(&L, m.h, "", &lwhy) != FEAT_OK) {
		tool_header_error(model_path, "the model does not predict kfeat's "
		    "features: %s", lwhy);
		goto done;
	}
	if (!(rate > 0)) {
		tool_header_error(model_path, "the model has no frame rate");
		goto done;
	}
	if (steps < 0)
		steps = (long)floor(seconds * rate + 0.5);
	if (pu.on && push_resolve(&pu, &L, rate, &lwhy) < 0) {
		tool_error("invalid value '%s' for --push-joint: %s", pu.joint, lwhy);
		status = EXIT_USAGE;
		goto done;
	}
	if ((sd.v = malloc((size_t)T * m.net.c.nout * sizeof *sd.v)) == NULL ||
	    (v = malloc((size_t)m.net.c.nout * sizeof *v)) == NULL) {
		tool_error("out of memory");
		goto done;
	}
	if (read_seed(&sd, seed_path, &m, &L, offset) < 0)
		goto done;

	/* The inverse map, primed with the seed window. */
	feat_inv_init(&inv, &L, &blend);
	if (sd.have_a0 && feat_inv_start_frame(&inv, &sd.a0) != FEAT_OK) {
		tool_frame_error(seed_path, 0, "the first frame of the seed's "
		    "segment has no orientation");
		goto done;
	}
	if ((sh = feat_skeleton_header(&L, rate)) == NULL) {
		tool_error("out of memory");
		goto done;
	}
	if (pu.on) {
		char d[256];

		push_describe(&pu, d, sizeof d);
		if (ksk_header_set_meta(sh, "rollout.push", d) < 0) {
			tool_error("out of memory");
			goto done;
		}
	}
	if ((w = tool_writer_open(out, sh, 0)) == NULL)
		goto done;
	if (feat_path != NULL) {
		if ((fh = ksk_header_new(KSK_KIND_FEATURE)) == NULL ||
		    ksk_header_set_rate(fh, rate) < 0) {
			tool_error("out of memory");
			goto done;
		}
		for (i = 0; i < m.net.c.nout; i++)
			if (ksk_header_add_channel(fh, ksk_header_channel_name(m.h, i),
			    ksk_header_channel_unit(m.h, i)) < 0) {
				tool_error("out of memory");
				goto done;
			}
		if ((fout = tool_out_open(feat_path, 1, 1)) == NULL ||
		    (fw = tool_writer_open(fout, fh, 0)) == NULL)
			goto done;
		ksk_frame_init(&ff, fh);
		ff.nvalues = m.net.c.nout;
		ff.segment = sd.segment;
	}
	ksk_frame_init(&of, sh);
	for (t = 0; t < T; t++) {
		const float *sv = sd.v + (size_t)t * m.net.c.nout;
		int64_t ts = sd.t_us - (int64_t)((T - 1 - t) * 1e6 / rate + 0.5);
		int r = feat_inverse(&inv, sv, ts, sd.segment, &of);
		if (r != FEAT_OK) {
			tool_frame_error(seed_path, offset + t, "%s", feat_strerror(r));
			goto done;
		}
		put_step(&m, t, sv);
		if (keep) {
			of.index = offset + t;
			if (tool_writer_put(w, out, &of) < 0)
				goto done;
		}
	}

	/* Predict, write, shift the window: no allocation per step. */
	nn_no_masks(&m.net);
	for (k = 1; k <= steps; k++) {
		const nn_real *y = nn_forward(&m.net, 1);
		int r;

		for (i = 0; i < m.net.c.nout; i++)
			v[i] = (float)(y[i] * m.out_std[i] + m.out_mean[i]);
		tidy(&L, v);
		if (pu.on && k == pu.step)
			push_apply(&pu, &L, v, 1 / rate);
		t_us = sd.t_us + (int64_t)(k * 1e6 / rate + 0.5);
		r = feat_inverse(&inv, v, t_us, sd.segment, &of);
		if (r != FEAT_OK) {
			tool_error("%s: step %ld: the prediction %s", tool_name(model_path),
			    k, feat_strerror(r));
			goto done;
		}
		of.index = offset + T - 1 + k;
		if (tool_writer_put(w, out, &of) < 0)
			goto done;
		if (fw != NULL) {
			ff.index = of.index;
			ff.device_us = t_us;
			ff.values = v;
			if (tool_writer_put(fw, fout, &ff) < 0)
				goto done;
		}
		for (t = 0; t + 1 < T; t++)
			memcpy(nn_input_row(&m.net, 1, t, 0), nn_input_row(&m.net, 1, t + 1, 0),
			    (size_t)m.net.c.nin * sizeof(nn_real));
		put_step(&m, T - 1, v);
	}
	if (fw != NULL) {
		int r = tool_writer_finish(fw, fout);
		fw = NULL;
		fout = NULL;
		if (r < 0)
			goto done;
	}
	status = tool_writer_finish(w, out) < 0 ? EXIT_DATA : EXIT_SUCCESS;
	w = NULL;
	out = NULL;
done:
	if (fw != NULL)
		tool_writer_discard(fw, fout);
	else if (fout != NULL)
		tool_out_discard(fout);
	if (w != NULL)
		tool_writer_discard(w, out);
	else if (out != NULL)
		tool_out_discard(out);
	if (sh != NULL)
		ksk_header_free(sh);
	if (fh != NULL)
		ksk_header_free(fh);
	free(sd.v);
	free(v);
	nn_model_free(&m);
	return status;
}
