/* SPDX-License-Identifier: MIT */
/* kfloor.c - estimate the floor plane and move a stream into a floor-aligned frame */
#include <config.h>

#include <getopt.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ksk.h"
#include "bodyup.h"
#include "common.h"
#include "options.h"
#include "geom.h"
#include "joints.h"
#include "posemeta.h"
#include "spool.h"
#include "spool-error.h"
#include "kfloor/plane.h"

static void
usage(FILE *fp, int status)
{
	fprintf(fp, "usage: %s [-fqw] [-m static|dynamic] [-c auto|labels|lowest] [--ransac]\n"
	    "       [--ransac-tol MM] [--ransac-iterations N] [--seed N] [--line-ratio R]\n"
	    "       [--foot-offset MM] [--max-frames N] [--max-tilt DEG] [--min-spread MM]\n"
	    "       [--block S] [--bootstrap N] [--doubt-angle DEG] [--doubt-height MM]\n"
	    "       [-o FILE] [FILE]\n", progname);
	if (status == EXIT_SUCCESS)
		fputs("Estimate the floor plane of a one-view stream and store it in every frame.\n\n"
		    "  -m, --method M            dynamic (plane through the foot contacts, the\n"
		    "                            default) or static (sensor normal, mean foot)\n"
		    "  -c, --contacts C          auto (labels if present, else lowest), labels or\n"
		    "                            lowest (the lower foot of every frame)\n"
		    "      --ransac              fit the dynamic plane by RANSAC\n"
		    "      --ransac-tol MM       RANSAC inlier distance (20)\n"
		    "      --ransac-iterations N RANSAC samples (500)\n"
		    "      --seed N              RANSAC random seed (1)\n"
		    "      --line-ratio R        fall back to static below this singular value\n"
		    "                            ratio (0.2)\n"
		    "      --foot-offset MM      height of the foot joint above the sole (0)\n"
		    "  -w, --world               transform into the floor frame (+Y up, y = 0)\n"
		    "      --max-frames N        refuse streams longer than N frames (10000000)\n"
		    "      --max-tilt DEG        reject planes this far from the body axis (20)\n"
		    "      --min-spread MM       reject dynamic planes on contacts spread less (30)\n"
		    "      --block S             bootstrap time blocks, seconds (1)\n"
		    "      --bootstrap N         bootstrap refits (200)\n"
		    "      --doubt-angle DEG     doubtful above this normal uncertainty (3)\n"
		    "      --doubt-height MM     doubtful above this height uncertainty (30)\n"
		    "  -o, --output FILE         write to FILE\n"
		    "  -q, --quiet               no summary on stderr\n"
		    "  -f, --force               write binary data even to a terminal\n"
		    "  -h, --help                display this help and exit\n"
		    "  -V, --version             output version information and exit\n", fp);
	exit(status);
}

/* Reads the options into *O; returns the input's name ("-": stdin). */
static const char *
parse_opts(int argc, char *argv[], struct opts *o)
{
	enum { O_RANSAC = 256, O_RTOL, O_RITER, O_SEED, O_RATIO, O_OFFSET, O_MAXF, O_TILT,
		O_SPREAD, O_BLOCK, O_BOOT, O_DANGLE, O_DHEIGHT };
	static const struct option longopts[] = {
		{ "method",            required_argument, NULL, 'm' },
		{ "contacts",          required_argument, NULL, 'c' },
		{ "ransac",            no_argument,       NULL, O_RANSAC },
		{ "ransac-tol",        required_argument, NULL, O_RTOL },
		{ "ransac-iterations", required_argument, NULL, O_RITER },
		{ "seed",              required_argument, NULL, O_SEED },
		{ "line-ratio",        required_argument, NULL, O_RATIO },
		{ "foot-offset",       required_argument, NULL, O_OFFSET },
		{ "world",             no_argument,       NULL, 'w' },
		{ "max-frames",        required_argument, NULL, O_MAXF },
		{ "max-tilt",          required_argument, NULL, O_TILT },
		{ "min-spread",        required_argument, NULL, O_SPREAD },
		{ "block",             required_argument, NULL, O_BLOCK },
		{ "bootstrap",         required_argument, NULL, O_BOOT },
		{ "doubt-angle",       required_argument, NULL, O_DANGLE },
		{ "doubt-height",      required_argument, NULL, O_DHEIGHT },
		TOOL_LONGOPT_OUTPUT,
		{ "quiet",             no_argument,       NULL, 'q' },
		TOOL_LONGOPT_FORCE,
		TOOL_LONGOPTS_END
	};
	static const struct opts defaults = {
		.method = M_DYNAMIC, .contacts = C_AUTO, .ransac_tol = 20,
		.ransac_iters = 500, .seed = 1, .line_ratio = 0.2, .max_frames = 10000000,
		.max_tilt = 20, .min_spread = 30, .block_s = 1, .boot = 200,
		.doubt_angle = 3, .doubt_height = 30
	};
	int c;

	*o = defaults;
	while ((c = getopt_long(argc, argv, "m:c:wo:qfhV", longopts, NULL)) != -1) {
		switch (c) {
		case 'm':
			if (strcmp(optarg, "static") == 0)
				o->method = M_STATIC;
			else if (strcmp(optarg, "dynamic") == 0)
				o->method = M_DYNAMIC;
			else {
				tool_error("invalid value '%s' for --method: expected static or dynamic", optarg);
				usage(stderr, EXIT_USAGE);
			}
			break;
		case 'c':
			if (strcmp(optarg, "auto") == 0)
				o->contacts = C_AUTO;
			else if (strcmp(optarg, "labels") == 0)
				o->contacts = C_LABELS;
			else if (strcmp(optarg, "lowest") == 0)
				o->contacts = C_LOWEST;
			else {
				tool_error("invalid value '%s' for --contacts: expected auto, labels or lowest", optarg);
				usage(stderr, EXIT_USAGE);
			}
			break;
		case O_RANSAC: o->ransac = 1; break;
		case O_RTOL: o->ransac_tol = opt_double("ransac-tol", optarg, 0.001, 1e5); break;
		case O_RITER: o->ransac_iters = opt_long("ransac-iterations", optarg, 1, 10000000); break;
		case O_SEED: o->seed = (unsigned long long)opt_long("seed", optarg, 0, 2147483647L); break;
		case O_RATIO: o->line_ratio = opt_double("line-ratio", optarg, 0, 1); break;
		case O_OFFSET: o->foot_offset = opt_double("foot-offset", optarg, -1000, 1000); break;
		case 'w': o->world = 1; break;
		case O_MAXF: o->max_frames = opt_long("max-frames", optarg, 1, 1000000000); break;
		case O_TILT: o->max_tilt = opt_double("max-tilt", optarg, 0, 90); break;
		case O_SPREAD: o->min_spread = opt_double("min-spread", optarg, 0, 1e5); break;
		case O_BLOCK: o->block_s = opt_double("block", optarg, 0.001, 3600); break;
		case O_BOOT: o->boot = opt_long("bootstrap", optarg, 0, 100000); break;
		case O_DANGLE: o->doubt_angle = opt_double("doubt-angle", optarg, 0, 180); break;
		case O_DHEIGHT: o->doubt_height = opt_double("doubt-height", optarg, 0, 1e5); break;
		case 'q': o->quiet = 1; break;
		default: tool_std_option(c, &o->out, &o->force, usage); break;
		}
	}
	if (argc - optind > 1) {
		tool_error("too many operands");
		usage(stderr, EXIT_USAGE);
	}
	return optind < argc ? argv[optind] : "-";
}

/* Checks that H is a one-view stream kfloor can fit, finds the joints
 * it needs and opens T's spools.  Returns 0, or -1 after a message. */
static int
take_open(struct take *t, const ksk_header *h, const struct opts *o, bodyup_joints *bj,
    int *have_bj)
{
	joint_roles jr;
	const char *miss;

	if (ksk_header_views(h) != 1) {
		tool_header_error(t->path, "expected one view, got %d (combine the views with kalign first)",
		    ksk_header_views(h));
		return -1;
	}
	if (ksk_header_space(h) == KSK_SPACE_ROOT) {
		tool_header_error(t->path, "stream is root-relative; kfloor needs camera or world space");
		return -1;
	}
	joint_roles_find(&jr, h);
	if ((miss = joint_roles_missing(&jr, JOINT_ROLES_FEET)) != NULL) {
		tool_header_error(t->path, "no joint '%s' in the joint set", miss);
		return -1;
	}
	t->lf = jr.j[KSK_J_L_FOOT];
	t->rf = jr.j[KSK_J_R_FOOT];
	*have_bj = bodyup_find(h, bj) == 0;
	if (fbuf_open(&t->b, 1, ksk_header_joints(h), (size_t)o->max_frames) < 0 ||
	    spool_open(&t->P.sp, sizeof(vec3)) < 0) {
		return spool_error(SPOOL_CREATE);
	}
	return 0;
}

/* Frees what take_open() and floor_fit() made of T. */
static void
take_close(struct take *t)
{
	spool_close(&t->P.sp);
	fbuf_free(&t->b);
	free(t->blk.b);
}

/*
 * Pass 1: spools the frames of IN, averages the sensor's floor planes
 * (weighted by their confidence) and sums the torso axes per time block.
 * The floor planes need no finiteness check: libksk's reader refuses a
 * frame whose plane is not finite or whose confidence is not in 0..1
 * (ksk.h).  Returns 0, or -1 after a message.
 */
static int
read_take(struct take *t, tool_in *in, const struct opts *o)
{
	vec3 sn = v3(0, 0, 0);
	double sd = 0, sw = 0, rate = ksk_header_rate(in->h);
	size_t ns = 0;
	int floors = (ksk_header_fields(in->h) & KSK_F_FLOOR) != 0;
	bodyup_joints bj;
	int have_bj, rc;
	ksk_frame f;

	if (take_open(t, in->h, o, &bj, &have_bj) < 0)
		return -1;
	t->blk.len = (size_t)fmax(1, floor((rate > 0 ? rate : 30) * o->block_s + 0.5));
	ksk_frame_init(&f, in->h);
	while ((rc = tool_in_next(in, &f)) > 0) {
		const ksk_view *v = &f.view[0];
		int e = fbuf_add(&t->b, &f);
		size_t k = (t->b.n - 1) / t->blk.len;
		vec3 u;

		if (e == -1) {
			tool_frame_error(t->path, (int64_t)t->b.n,
			    "more than %ld frames; raise --max-frames", o->max_frames);
			return -1;
		}
		if (e < 0)
			return spool_error(SPOOL_WRITE);
		if (blk_need(&t->blk, k) < 0)
			return -1;
		if (have_bj && v->state == KSK_STATE_TRACKED && bodyup_axis(&bj, &v->joint[0][0], &u)) {
			bodyup_add(&t->blk.b[k].axis, u);
			bodyup_add(&t->body, u);
		}
		if (floors && v->floor_conf > 0) {
			vec3 n = v3(v->floor[0], v->floor[1], v->floor[2]);
			double len = v3_norm(n);

			if (len > 0.5 && len < 2) {
				sn = v3_add(sn, v3_scale(n, v->floor_conf / len));
				sd += v->floor_conf * v->floor[3] / len;
				sw += v->floor_conf;
				ns++;
			}
		}
		if (f.contact[0] != KSK_CONTACT_UNKNOWN || f.contact[1] != KSK_CONTACT_UNKNOWN)
			t->labels = 1;
	}
	if (rc < 0)
		return -1;
	if (sw > 0 && v3_norm(sn) > 0) {
		double len = v3_norm(sn);

		t->sensor.n = v3_scale(sn, 1 / len);
		t->sensor.d = sd / len;
		t->sensor_conf = sw / (double)ns;
		t->have_sensor = 1;
	}
	if (!(ksk_header_fields(in->h) & KSK_F_LABELS))
		t->labels = 0;
	take_body_axis(t);
	return 0;
}

/* The summary on stderr of a fitted plane. */
static void
report(const struct take *t, const struct opts *o, const struct fit *ft)
{
	const char *meth = ft->dynamic ? (o->ransac ? "ransac" : "dynamic") :
	    ft->body ? "body-axis" : "static";
	const char *path = t->path;

	tool_frame_error(path, -1, "%s plane from %zu %s%s: normal (%.4f, %.4f, %.4f), height %.1f mm, confidence %.3f",
	    meth, ft->npoints, ft->src, ft->fallback ? " (fallback)" : "",
	    ft->pl.n.x, ft->pl.n.y, ft->pl.n.z, ft->pl.d, ft->conf);
	if (ft->dynamic)
		tool_frame_error(path, -1, "%zu inliers, %.1f mm rms off the plane, singular value ratios %.3f and %.3f",
		    ft->inliers, ft->rms, ft->ratio, ft->flat);
	if (isfinite(ft->angle_sd))
		tool_frame_error(path, -1, "block bootstrap over %zu blocks of %zu frames: normal uncertain by %.2f deg, height by %.1f mm%s",
		    ft->nblocks, t->blk.len, ft->angle_sd, ft->height_sd,
		    ft->dynamic || ft->body ? "" : " (the sensor's normal taken as given)");
	else if (o->boot > 0)
		tool_frame_error(path, -1, "uncertainty unknown: contact points in %zu time block%s of %zu frames (at least 2)",
		    ft->nblocks, ft->nblocks == 1 ? "" : "s", t->blk.len);
	if (t->have_body)
		tool_frame_error(path, -1, "body axis: %.2f deg from the normal, torso axes spread %.1f deg",
		    ft->body_angle, t->bspread);
	if (t->have_sensor)
		tool_frame_error(path, -1, "sensor floor: normal %.2f deg away, height %.1f mm",
		    acos(fmin(1, fmax(-1, v3_dot(ft->pl.n, t->sensor.n)))) * RAD2DEG, t->sensor.d);
	if (ft->why[0] != '\0')
		tool_frame_error(path, -1, "plane doubtful: %s", ft->why);
}

/* Keeps in *RC the first failure of the header's settings: error codes
 * OR-ed together mean neither (KSK_E_LIMIT | KSK_E_NOMEM is -1, "i/o
 * error"). */
static void
keep_first(int *rc, int e)
{
	if (*rc == KSK_OK)
		*rc = e;
}

/* The output's header: IN's with the floor field, the floor.* metadata
 * of FT (see kfloor(1)) and, for -w, world space.  NULL after a message. */
static ksk_header *
floor_header(const ksk_header *in, const struct opts *o, const struct fit *ft)
{
	const char *meth = ft->world ? "world" : ft->dynamic ? (o->ransac ? "ransac" : "dynamic") :
	    ft->body ? "body" : "static";
	quat qw = quat_between(ft->pl.n, v3(0, 1, 0));
	int doubtful = ft->why[0] != '\0';
	ksk_header *oh;
	char buf[256];
	int rc;

	if (!(oh = ksk_header_dup(in))) {
		tool_error("out of memory");
		return NULL;
	}
	rc = ksk_header_set_fields(oh, ksk_header_fields(oh) | KSK_F_FLOOR);
	snprintf(buf, sizeof buf, "%.9f %.9f %.9f %.3f", ft->pl.n.x, ft->pl.n.y, ft->pl.n.z, ft->pl.d);
	keep_first(&rc, ksk_header_set_meta(oh, "floor.plane", buf));
	keep_first(&rc, ksk_header_set_meta(oh, "floor.method", meth));
	keep_first(&rc, ksk_header_set_meta(oh, "floor.fallback", fallback_name[ft->fallback]));
	keep_first(&rc, ksk_header_set_meta(oh, "floor.contacts", ft->src));
	keep_first(&rc, meta_set_num(oh, "floor.confidence", "%.4f", ft->conf));
	keep_first(&rc, meta_set_num(oh, "floor.ratio", "%.4f", ft->ratio));
	snprintf(buf, sizeof buf, "%zu %zu", ft->npoints, ft->inliers);
	keep_first(&rc, ksk_header_set_meta(oh, "floor.points", buf));
	if (isfinite(ft->angle_sd))
		snprintf(buf, sizeof buf, "%.3f %.1f", ft->angle_sd, ft->height_sd);
	else
		snprintf(buf, sizeof buf, "unknown");
	keep_first(&rc, ksk_header_set_meta(oh, "floor.uncertainty", buf));
	keep_first(&rc, ksk_header_set_meta(oh, "floor.verdict", doubtful ? "doubtful" : "good"));
	if (doubtful)
		keep_first(&rc, ksk_header_set_meta(oh, "floor.doubt", ft->why));
	if (isfinite(ft->body_angle))
		keep_first(&rc, meta_set_num(oh, "floor.body_angle", "%.2f", ft->body_angle));
	keep_first(&rc, pose_meta_set(oh, "floor.pose", qw, v3(0, ft->pl.d, 0)));
	if (o->world)
		keep_first(&rc, ksk_header_set_space(oh, KSK_SPACE_WORLD));
	if (rc != KSK_OK) {
		tool_error("cannot set the header: %s", ksk_strerror(rc));
		ksk_header_free(oh);
		return NULL;
	}
	return oh;
}

/*
 * Pass 2: T's frames with the plane of FT, for -w moved into the floor
 * frame, written to OUT under header OH.  OUT is committed, or discarded
 * on failure.  Returns 0, or -1 after a message.
 */
static int
write_take(struct take *t, const struct opts *o, const struct fit *ft, const ksk_header *oh,
    tool_out *out)
{
	quat qw = quat_between(ft->pl.n, v3(0, 1, 0));
	ksk_writer *w;
	ksk_frame f;
	size_t i;

	if (!(w = tool_writer_open(out, oh, 0))) {
		tool_out_discard(out);
		return -1;
	}
	ksk_frame_init(&f, oh);
	for (i = 0; i < t->b.n; i++) {
		ksk_view *v = &f.view[0];

		if (fbuf_read(&t->b, i, &t->fr) < 0) {
			spool_error(SPOOL_READ);
			goto fail;
		}
		fbuf_get(&t->b, &t->fr, &f);
		if (o->world) {
			int j;

			/* p_world = Q p + (0, d, 0): y is the height above the floor. */
			for (j = 0; j < t->b.nj; j++) {
				vec3 p = quat_rotate(qw, v3_from_f(v->joint[j]));

				p.y += ft->pl.d;
				v3_to_f(p, v->joint[j]);
			}
			v->floor[0] = 0;
			v->floor[1] = 1;
			v->floor[2] = 0;
			v->floor[3] = 0;
		} else {
			v->floor[0] = (float)ft->pl.n.x;
			v->floor[1] = (float)ft->pl.n.y;
			v->floor[2] = (float)ft->pl.n.z;
			v->floor[3] = (float)ft->pl.d;
		}
		v->floor_conf = (float)ft->conf;
		if (tool_writer_put(w, out, &f) < 0)
			goto fail;
	}
	return tool_writer_finish(w, out);
fail:
	tool_writer_discard(w, out);
	return -1;
}

int
main(int argc, char *argv[])
{
	int ost;
	static struct take t;	/* static: the points' chunk is 24 KiB */
	struct opts o;
	struct fit ft;
	tool_in in;
	tool_out *out;
	ksk_header *oh = NULL;
	int rc;

	tool_init(argc, argv);
	t.path = parse_opts(argc, argv, &o);
	t.bup = v3(0, 1, 0);
	if ((ost = tool_out_create(&out, o.out, 1, o.force)) != 0)
		return ost;
	if (tool_in_open(&in, t.path, KSK_KIND_SKELETON) < 0) {
		tool_out_discard(out);
		return EXIT_DATA;
	}
	if (read_take(&t, &in, &o) < 0)
		rc = -1;
	else if (ksk_header_space(in.h) == KSK_SPACE_WORLD)
		rc = fit_world(&t, &o, &ft);
	else if ((rc = floor_fit(&t, &o, &ft)) == 0 && !o.quiet)
		report(&t, &o, &ft);
	if (rc == 0 && (oh = floor_header(in.h, &o, &ft)) != NULL)
		rc = write_take(&t, &o, &ft, oh, out);	/* commits or discards OUT */
	else
		tool_out_discard(out);
	tool_in_close(&in);
	ksk_header_free(oh);
	take_close(&t);
	return oh != NULL && rc == 0 ? EXIT_SUCCESS : EXIT_DATA;
}
