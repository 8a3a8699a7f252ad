/* SPDX-License-Identifier: MIT */
/* kfeat.c - skeleton stream to feature stream (thesis 6.5), and back */
#include <config.h>

#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ksk.h"
#include "common.h"
#include "options.h"
#include "geom.h"
#include "featmap.h"

enum {
	OPT_ORIGIN = 256,
	OPT_YAW_BLEND,
	OPT_POS_BLEND,
	OPT_ROOT_BLEND
};

static void
usage(FILE *fp, int status)
{
	fprintf(fp,
	    "usage: %s [-f] [-p sincos|angle] [-o FILE] [FILE]\n"
	    "       %s -i [-f] [-s START | --origin X,Y,Z,YAW] [--yaw-blend W]\n"
	    "             [--pos-blend W] [--root-blend W] [-o FILE] [FILE]\n",
	    progname, progname);
	if (status == EXIT_SUCCESS)
		fputs("Turn a world-space skeleton stream into feature frames (root-relative\n"
		    "positions, velocities, root yaw and translation, contacts, phase), or\n"
		    "with -i rebuild skeletons from feature frames.\n\n"
		    "  -p, --phase=MODE       phase as 'sincos' (default, 2 channels) or 'angle'\n"
		    "  -i, --inverse          rebuild world skeletons from a feature stream\n"
		    "  -s, --start=START      skeleton stream whose first frame of each segment\n"
		    "                         gives that segment's starting root pose\n"
		    "      --origin=X,Y,Z,YAW starting root position (mm) and yaw (rad) of every\n"
		    "                         segment (default 0,0,0,0)\n"
		    "      --yaw-blend=W      weight of the absolute yaw (default 1)\n"
		    "      --pos-blend=W      weight of the predicted positions (default 1)\n"
		    "      --root-blend=W     weight of the absolute root translation (default 0.5)\n"
		    "  -o, --output=FILE      write to FILE instead of standard output\n"
		    "  -f, --force            write binary data even to a terminal\n"
		    "  -h, --help             display this help and exit\n"
		    "  -V, --version          output version information and exit\n", fp);
	exit(status);
}

/* The output stream of header H on OUTPATH into *W and *O: 0, or the exit
 * status after a message. */
static int
open_output(const char *outpath, int force, const ksk_header *h, tool_out **o,
    ksk_writer **w)
{
	int ost;

	*w = NULL;
	if ((ost = tool_out_create(o, outpath, 1, force)) != 0)
		return ost;
	if ((*w = tool_writer_open(*o, h, 0)) == NULL) {
		tool_out_discard(*o);
		return EXIT_DATA;
	}
	return 0;
}

/* Ends the output W on O after the frame loop: R 0 (every frame written)
 * finishes it, anything else discards it.  Returns the exit status. */
static int
close_output(int r, ksk_writer *w, tool_out *o)
{
	if (r != 0) {
		tool_writer_discard(w, o);
		return EXIT_DATA;
	}
	return tool_writer_finish(w, o) == 0 ? EXIT_SUCCESS : EXIT_DATA;
}

static int
forward(const char *path, const char *outpath, int force, int phase_mode)
{
	int ost;
	tool_in in;
	tool_out *o = NULL;
	ksk_writer *w = NULL;
	ksk_header *fh = NULL;
	feat_layout L;
	feat_fwd s;
	ksk_frame f, g;
	float *v = NULL;
	const char *missing, *name;
	int64_t n = 0;
	int r, e, status = EXIT_DATA;
	const char *pnames[KSK_MAX_JOINTS];
	int parents[KSK_MAX_JOINTS], j;

	if (tool_in_open(&in, path, KSK_KIND_SKELETON) < 0)
		return EXIT_DATA;
	name = tool_name(path);
	if (ksk_header_views(in.h) != 1) {
		tool_header_error(name, "%d views; kfeat reads one (merge them with kalign)",
		    ksk_header_views(in.h));
		goto out;
	}
	if (feat_layout_init(&L, in.h, phase_mode, &missing) != FEAT_OK) {
		tool_header_error(name, "no joint '%s'", missing);
		goto out;
	}
	if (feat_fwd_init(&s, &L, in.h) != FEAT_OK) {
		tool_header_error(name, "no timestamps and no frame rate");
		goto out;
	}
	/* Features are heights and yaws about +Y: a camera-space stream
	 * without floor planes has neither, and its inverse would be labelled
	 * world space all the same. */
	if (ksk_header_space(in.h) == KSK_SPACE_ROOT) {
		tool_header_error(name, "root-relative stream; kfeat needs world space or floor planes");
		goto out;
	}
	if (ksk_header_space(in.h) != KSK_SPACE_WORLD && !(ksk_header_fields(in.h) & KSK_F_FLOOR)) {
		tool_header_error(name, "camera-space stream without floor planes (run kfloor -w)");
		goto out;
	}
	if ((fh = ksk_header_new(KSK_KIND_FEATURE)) == NULL ||
	    (v = calloc((size_t)L.nchannels, sizeof *v)) == NULL) {
		tool_error("out of memory");
		goto out;
	}
	for (j = 0; j < L.njoints; j++) {
		pnames[j] = L.joint[j];
		parents[j] = L.parent[j];
	}
	/* Feature headers may carry the joint set; keep it when they can. */
	(void)ksk_header_set_joints(fh, L.njoints, pnames, parents);
	/* The positions are root-relative; say so. */
	if (ksk_header_set_space(fh, KSK_SPACE_ROOT) != KSK_OK ||
	    ksk_header_set_rate(fh, ksk_header_rate(in.h)) != KSK_OK ||
	    tool_copy_meta(fh, in.h, NULL) != KSK_OK ||
	    ksk_header_set_meta(fh, "feat.phase",
	    phase_mode == FEAT_PHASE_ANGLE ? "angle" : "sincos") != KSK_OK ||
	    ksk_header_set_meta(fh, "feat.root", L.joint[L.root]) != KSK_OK) {
		tool_error("out of memory");
		goto out;
	}
	if ((r = feat_layout_add_channels(&L, fh, "")) != FEAT_OK) {
		tool_header_error(name, "cannot add channels: %s", ksk_strerror(r));
		goto out;
	}
	if ((ost = open_output(outpath, force, fh, &o, &w)) != 0) {
		status = ost;
		goto out;
	}
	ksk_frame_init(&g, fh);
	g.values = v;
	g.nvalues = L.nchannels;
	while ((r = tool_in_next(&in, &f)) == 1) {
		if ((e = feat_forward(&s, &f, v)) != FEAT_OK) {
			tool_frame_error(name, n, "%s", feat_strerror(e));
			break;
		}
		g.index = f.index;
		g.device_us = feat_fwd_time(&s, &f);
		g.host_us = f.host_us;
		g.segment = f.segment;
		g.contact[0] = f.contact[0];
		g.contact[1] = f.contact[1];
		g.phase = f.phase;
		if (tool_writer_put(w, o, &g) < 0)
			break;
		n++;
	}
	status = close_output(r, w, o);
out:	/* every jump here comes before the output is opened */
	free(v);
	ksk_header_free(fh);
	tool_in_close(&in);
	return status;
}

struct inv_opts {
	const char *start;
	int have_origin;
	double origin[4];
	feat_blend blend;
};

/* Positions START (with layout SL) at its first frame of SEGMENT and tells
 * S to start there.  Returns 0, or -1 after a message. */
static int
seek_start(tool_in *st, const feat_layout *SL, uint32_t segment, feat_inv *s)
{
	ksk_frame f;
	vec3 root;
	double yaw;
	int r, e;

	while ((r = tool_in_next(st, &f)) == 1)
		if (f.segment == segment)
			break;
	if (r == 0) {
		tool_frame_error(tool_name(st->path), -1, "no frame of segment %lu",
		    (unsigned long)segment);
		return -1;
	}
	if (r < 0)
		return -1;
	if ((e = feat_root_pose(SL, &f, &root, &yaw)) != FEAT_OK) {
		tool_frame_error(tool_name(st->path), ksk_reader_frame(st->r) - 1,
		    "%s", feat_strerror(e));
		return -1;
	}
	feat_inv_start(s, root, yaw);
	return 0;
}

static int
inverse(const char *path, const char *outpath, int force, const struct inv_opts *opt)
{
	int ost;
	tool_in in, st;
	tool_out *o = NULL;
	ksk_writer *w = NULL;
	ksk_header *sh = NULL;
	feat_layout L, SL;
	feat_inv s;
	ksk_frame f, g;
	const char *why, *missing, *name;
	int64_t n = 0;
	uint32_t seg = 0;
	int r = -1, e, status = EXIT_DATA, have_st = 0;

	if (tool_in_open(&in, path, KSK_KIND_FEATURE) < 0)
		return EXIT_DATA;
	name = tool_name(path);
	if (feat_layout_from_header(&L, in.h, "", &why) != FEAT_OK) {
		tool_header_error(name, "%s", why);
		goto out;
	}
	if (opt->start != NULL) {
		if (tool_in_open(&st, opt->start, KSK_KIND_SKELETON) < 0)
			goto out;
		have_st = 1;
		if (feat_layout_init(&SL, st.h, FEAT_PHASE_SINCOS, &missing) != FEAT_OK) {
			tool_header_error(tool_name(opt->start), "no joint '%s'", missing);
			goto out;
		}
	}
	if ((sh = feat_skeleton_header(&L, ksk_header_rate(in.h))) == NULL ||
	    tool_copy_meta(sh, in.h, NULL) != KSK_OK ||
	    ksk_header_set_meta(sh, "feat.phase", NULL) != KSK_OK ||
	    ksk_header_set_meta(sh, "feat.root", NULL) != KSK_OK) {
		tool_error("out of memory");
		goto out;
	}
	feat_inv_init(&s, &L, &opt->blend);
	if (opt->have_origin)
		feat_inv_start(&s, v3(opt->origin[0], opt->origin[1], opt->origin[2]),
		    opt->origin[3]);
	if ((ost = open_output(outpath, force, sh, &o, &w)) != 0) {
		status = ost;
		goto out;
	}
	ksk_frame_init(&g, sh);
	while ((r = tool_in_next(&in, &f)) == 1) {
		if (have_st && (n == 0 || f.segment != seg) &&
		    seek_start(&st, &SL, f.segment, &s) < 0) {
			r = -1;
			break;
		}
		seg = f.segment;
		if ((e = feat_inverse(&s, f.values + L.base, f.device_us, f.segment,
		    &g)) != FEAT_OK) {
			tool_frame_error(name, n, "%s", feat_strerror(e));
			r = -1;
			break;
		}
		g.index = f.index;
		g.host_us = f.host_us;
		if (tool_writer_put(w, o, &g) < 0) {
			r = -1;
			break;
		}
		n++;
	}
	status = close_output(r, w, o);
out:	/* every jump here comes before the output is opened */
	ksk_header_free(sh);
	if (have_st)
		tool_in_close(&st);
	tool_in_close(&in);
	return status;
}

static void
parse_origin(const char *arg, double out[4])
{
	char buf[256], *p, *q;
	int i;

	if (strlen(arg) >= sizeof buf) {
		tool_error("invalid value '%.40s...' for --origin: too long", arg);
		exit(EXIT_USAGE);
	}
	strcpy(buf, arg);
	p = buf;
	for (i = 0; i < 4; i++) {
		q = strchr(p, ',');
		if ((q == NULL) != (i == 3)) {
			tool_error("invalid value '%s' for --origin: expected X,Y,Z,YAW", arg);
			exit(EXIT_USAGE);
		}
		if (q != NULL)
			*q = '\0';
		out[i] = opt_double("origin", p, -1e9, 1e9);
		p = q + 1;
	}
}

int
main(int argc, char *argv[])
{
	static const struct option longopts[] = {
		{ "phase",      required_argument, NULL, 'p' },
		{ "inverse",    no_argument,       NULL, 'i' },
		{ "start",      required_argument, NULL, 's' },
		{ "origin",     required_argument, NULL, OPT_ORIGIN },
		{ "yaw-blend",  required_argument, NULL, OPT_YAW_BLEND },
		{ "pos-blend",  required_argument, NULL, OPT_POS_BLEND },
		{ "root-blend", required_argument, NULL, OPT_ROOT_BLEND },
		TOOL_LONGOPT_OUTPUT, TOOL_LONGOPT_FORCE,
		TOOL_LONGOPTS_END
	};
	static const feat_blend def = FEAT_BLEND_DEFAULT;
	struct inv_opts inv;
	const char *outpath = NULL;
	int c, force = 0, inverse_mode = 0, phase_mode = FEAT_PHASE_SINCOS;
	int inverse_only = 0, forward_only = 0;

	tool_init(argc, argv);
	memset(&inv, 0, sizeof inv);
	inv.blend = def;
	while ((c = getopt_long(argc, argv, "p:is:o:fhV", longopts, NULL)) != -1) {
		switch (c) {
		case 'p':
			if (strcmp(optarg, "sincos") == 0)
				phase_mode = FEAT_PHASE_SINCOS;
			else if (strcmp(optarg, "angle") == 0)
				phase_mode = FEAT_PHASE_ANGLE;
			else {
				tool_error("invalid value '%s' for --phase: expected 'sincos' or 'angle'",
				    optarg);
				return EXIT_USAGE;
			}
			forward_only = 1;
			break;
		case 'i': inverse_mode = 1; break;
		case 's': inv.start = optarg; inverse_only = 1; break;
		case OPT_ORIGIN:
			parse_origin(optarg, inv.origin);
			inv.have_origin = 1;
			inverse_only = 1;
			break;
		case OPT_YAW_BLEND:
			inv.blend.yaw_abs = opt_double("yaw-blend", optarg, 0, 1);
			inverse_only = 1;
			break;
		case OPT_POS_BLEND:
			inv.blend.pos_abs = opt_double("pos-blend", optarg, 0, 1);
			inverse_only = 1;
			break;
		case OPT_ROOT_BLEND:
			inv.blend.root_abs = opt_double("root-blend", optarg, 0, 1);
			inverse_only = 1;
			break;
		default: tool_std_option(c, &outpath, &force, usage); break;
		}
	}
	argc -= optind;
	argv += optind;
	if (argc > 1) {
		tool_error("too many operands");
		usage(stderr, EXIT_USAGE);
	}
	if (inverse_only && !inverse_mode) {
		tool_error("--start, --origin and the blends need --inverse");
		return EXIT_USAGE;
	}
	if (forward_only && inverse_mode) {
		tool_error("--phase does not go with --inverse (the stream says which)");
		return EXIT_USAGE;
	}
	if (inv.start != NULL && inv.have_origin) {
		tool_error("--start and --origin exclude each other");
		return EXIT_USAGE;
	}
	if (inverse_mode)
		return inverse(argc == 1 ? argv[0] : "-", outpath, force, &inv);
	return forward(argc == 1 ? argv[0] : "-", outpath, force, phase_mode);
}
