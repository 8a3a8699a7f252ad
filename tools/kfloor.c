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
#include "common.h"
#include "geom.h"
#include "rng.h"
#include "spool.h"

#define RAD2DEG (180.0 / M_PI)

enum { M_STATIC, M_DYNAMIC };
enum { C_AUTO, C_LABELS, C_LOWEST };
enum { F_NONE, F_LINE, F_FEW, F_RANSAC };
static const char *const fallback_name[] = { "no", "collinear", "few", "ransac" };

struct opts {
	const char *out;
	int force;
	int quiet;
	int method;
	int contacts;
	int ransac;
	int world;
	double ransac_tol;
	long ransac_iters;
	unsigned long long seed;
	double line_ratio;
	double foot_offset;
	long max_frames;
};

struct plane {
	vec3 n;			/* unit up normal */
	double d;		/* n . p + d = 0 */
};

struct fit {
	struct plane pl;
	double conf;
	double ratio;		/* second to first singular value */
	double flat;		/* third to second singular value */
	double rms;		/* distance of the (inlier) points from the plane */
	double tilt_sd;		/* standard error of the normal across the line, deg */
	size_t npoints, inliers;
	int dynamic;		/* the plane came from the dynamic fit */
	int fallback;		/* why static was used where dynamic was asked for */
};

static void
usage(FILE *fp, int status)
{
	fprintf(fp, "usage: %s [-fqw] [-m static|dynamic] [-c auto|labels|lowest] [--ransac]\n"
	    "       [--ransac-tol MM] [--ransac-iterations N] [--seed N] [--line-ratio R]\n"
	    "       [--foot-offset MM] [--max-frames N] [-o FILE] [FILE]\n", progname);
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
		    "  -o, --output FILE         write to FILE\n"
		    "  -q, --quiet               no summary on stderr\n"
		    "  -f, --force               write binary data even to a terminal\n"
		    "  -h, --help                display this help and exit\n"
		    "  -V, --version             output version information and exit\n", fp);
	exit(status);
}

static int
finite3(const float *p)
{
	return isfinite(p[0]) && isfinite(p[1]) && isfinite(p[2]);
}

/*
 * The contact points, spooled to a temporary file and read back a chunk
 * at a time, so that a fit over an hour's contacts needs no more memory
 * than one over a minute's.
 */
#define CHUNK 1024

struct points {
	struct spool sp;
	size_t n;
	vec3 buf[CHUNK];
};

static int
io_error(int writing)
{
	tool_syserror("cannot %s a temporary file in %s",
	    writing || *spool_write_failed() ? "write" : "read", spool_dir());
	return -1;
}

static int
pts_add(struct points *P, vec3 p)
{
	if (spool_put(&P->sp, P->n, &p) < 0)
		return io_error(1);
	P->n++;
	return 0;
}

/* Reads the chunk of points from I into P->buf; returns its length, or
 * -1 after a message. */
static long
pts_chunk(struct points *P, size_t i)
{
	size_t m = P->n - i < CHUNK ? P->n - i : CHUNK;

	if (spool_getn(&P->sp, i, m, P->buf) < 0)
		return io_error(0);
	return (long)m;
}

static int
pts_get(struct points *P, size_t i, vec3 *p)
{
	return spool_get(&P->sp, i, p) < 0 ? io_error(0) : 0;
}

/* Whether P is selected: all points when SEL is NULL, else those within
 * TOL of the plane SEL. */
static int
selected(const struct plane *sel, double tol, vec3 p)
{
	return sel == NULL || fabs(v3_dot(sel->n, p) + sel->d) <= tol;
}

/*
 * Least-squares plane through the selected points: the centroid and the
 * eigenvector of the smallest eigenvalue of the scatter matrix.  SV[]
 * gets the singular values of the centred points (square roots of the
 * eigenvalues / n), largest first.  The normal is turned to point along
 * UP.  *COUNT gets the number of points.  Returns 0, or -1 after a
 * message.
 */
static int
ls_plane(struct points *P, const struct plane *sel, double tol, vec3 up,
    struct plane *pl, double sv[3], size_t *count)
{
	double a[8][8] = { { 0 } }, vec[8][8], val[8];
	vec3 c = v3(0, 0, 0);
	size_t i, m = 0;
	long k, len;

	*count = 0;
	for (i = 0; i < P->n; i += (size_t)len) {
		if ((len = pts_chunk(P, i)) < 0)
			return -1;
		for (k = 0; k < len; k++)
			if (selected(sel, tol, P->buf[k])) {
				c = v3_add(c, P->buf[k]);
				m++;
			}
	}
	if (m == 0)
		return 0;
	c = v3_scale(c, 1 / (double)m);
	for (i = 0; i < P->n; i += (size_t)len) {
		if ((len = pts_chunk(P, i)) < 0)
			return -1;
		for (k = 0; k < len; k++) {
			vec3 q;
			double u[3];
			int r, l;

			if (!selected(sel, tol, P->buf[k]))
				continue;
			q = v3_sub(P->buf[k], c);
			u[0] = q.x, u[1] = q.y, u[2] = q.z;
			for (r = 0; r < 3; r++)
				for (l = 0; l < 3; l++)
					a[r][l] += u[r] * u[l];
		}
	}
	sym_eigen(3, a, val, vec);
	for (k = 0; k < 3; k++)
		sv[k] = val[k] > 0 ? sqrt(val[k] / (double)m) : 0;
	pl->n = v3_unit(v3(vec[0][2], vec[1][2], vec[2][2]));
	if (v3_dot(pl->n, up) < 0)
		pl->n = v3_scale(pl->n, -1);
	pl->d = -v3_dot(pl->n, c);
	*count = m;
	return 0;
}

/* The number of points within TOL of the plane N . p + D = 0. */
static int
count_near(struct points *P, vec3 n, double d, double tol, size_t *cnt)
{
	size_t i;
	long k, len;

	*cnt = 0;
	for (i = 0; i < P->n; i += (size_t)len) {
		if ((len = pts_chunk(P, i)) < 0)
			return -1;
		for (k = 0; k < len; k++)
			*cnt += fabs(v3_dot(n, P->buf[k]) + d) <= tol;
	}
	return 0;
}

/*
 * RANSAC (Fischler and Bolles): planes through three random points, the
 * one with most points within TOL wins, then the least-squares plane of
 * its inliers, whose inliers are taken once more.  *COUNT gets the number
 * of final inliers (0: no plane).  Returns 0, or -1 after a message.
 */
static int
ransac_plane(struct points *P, vec3 up, const struct opts *o, struct plane *pl,
    double sv[3], size_t *count)
{
	uint64_t rs = o->seed;
	size_t best = 0, cnt, n = P->n, m;
	struct plane bp = { v3(0, 1, 0), 0 };
	long it;
	int round;

	*count = 0;
	for (it = 0; it < o->ransac_iters; it++) {
		size_t i0 = (size_t)(rng_splitmix64(&rs) % n);
		size_t i1 = (size_t)(rng_splitmix64(&rs) % n);
		size_t i2 = (size_t)(rng_splitmix64(&rs) % n);
		vec3 nn, p0, p1, p2;
		double d, len;

		if (i0 == i1 || i1 == i2 || i0 == i2)
			continue;
		if (pts_get(P, i0, &p0) < 0 || pts_get(P, i1, &p1) < 0 || pts_get(P, i2, &p2) < 0)
			return -1;
		nn = v3_cross(v3_sub(p1, p0), v3_sub(p2, p0));
		len = v3_norm(nn);
		if (!(len > 1e-3))
			continue;
		nn = v3_scale(nn, 1 / len);
		d = -v3_dot(nn, p0);
		if (count_near(P, nn, d, o->ransac_tol, &cnt) < 0)
			return -1;
		if (cnt > best) {
			best = cnt;
			bp.n = nn;
			bp.d = d;
		}
	}
	if (best < 3)
		return 0;
	for (round = 0; round < 2; round++) {
		struct plane sel = bp;

		if (count_near(P, sel.n, sel.d, o->ransac_tol, &cnt) < 0)
			return -1;
		if (cnt < 3)
			return 0;
		if (ls_plane(P, &sel, o->ransac_tol, up, &bp, sv, &m) < 0)
			return -1;
		if (m < 3)
			return 0;
	}
	*pl = bp;
	*count = cnt;
	return 0;
}

static void
fmt_plane(char *buf, size_t len, const struct plane *pl)
{
	snprintf(buf, len, "%.9f %.9f %.9f %.3f", pl->n.x, pl->n.y, pl->n.z, pl->d);
}

int
main(int argc, char *argv[])
{
	enum { O_RANSAC = 256, O_RTOL, O_RITER, O_SEED, O_RATIO, O_OFFSET, O_MAXF };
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
		{ "output",            required_argument, NULL, 'o' },
		{ "quiet",             no_argument,       NULL, 'q' },
		{ "force",             no_argument,       NULL, 'f' },
		{ "help",              no_argument,       NULL, 'h' },
		{ "version",           no_argument,       NULL, 'V' },
		{ NULL, 0, NULL, 0 }
	};
	struct opts o = {
		.method = M_DYNAMIC, .contacts = C_AUTO, .ransac_tol = 20,
		.ransac_iters = 500, .seed = 1, .line_ratio = 0.2, .max_frames = 10000000
	};
	const char *inpath, *src = "";
	struct fbuf b;
	struct fit ft;
	struct plane sensor = { v3(0, 1, 0), 0 };
	int have_sensor = 0, labels = 0, lf, rf, c, rc;
	double sensor_conf = 0;
	static struct points P;
	static struct fbuf_frame fr;
	vec3 up;
	size_t i, np = 0;
	tool_in in;
	tool_out *out;
	ksk_header *oh = NULL;
	ksk_writer *w = NULL;
	ksk_frame f;
	quat qw;
	char buf[256];

	tool_init(argc, argv);
	memset(&b, 0, sizeof b);
	while ((c = getopt_long(argc, argv, "m:c:wo:qfhV", longopts, NULL)) != -1) {
		switch (c) {
		case 'm':
			if (strcmp(optarg, "static") == 0)
				o.method = M_STATIC;
			else if (strcmp(optarg, "dynamic") == 0)
				o.method = M_DYNAMIC;
			else {
				tool_error("invalid value '%s' for --method: expected static or dynamic", optarg);
				usage(stderr, EXIT_USAGE);
			}
			break;
		case 'c':
			if (strcmp(optarg, "auto") == 0)
				o.contacts = C_AUTO;
			else if (strcmp(optarg, "labels") == 0)
				o.contacts = C_LABELS;
			else if (strcmp(optarg, "lowest") == 0)
				o.contacts = C_LOWEST;
			else {
				tool_error("invalid value '%s' for --contacts: expected auto, labels or lowest", optarg);
				usage(stderr, EXIT_USAGE);
			}
			break;
		case O_RANSAC: o.ransac = 1; break;
		case O_RTOL: o.ransac_tol = opt_double("ransac-tol", optarg, 0.001, 1e5); break;
		case O_RITER: o.ransac_iters = opt_long("ransac-iterations", optarg, 1, 10000000); break;
		case O_SEED: o.seed = (unsigned long long)opt_long("seed", optarg, 0, 2147483647L); break;
		case O_RATIO: o.line_ratio = opt_double("line-ratio", optarg, 0, 1); break;
		case O_OFFSET: o.foot_offset = opt_double("foot-offset", optarg, -1000, 1000); break;
		case 'w': o.world = 1; break;
		case O_MAXF: o.max_frames = opt_long("max-frames", optarg, 1, 1000000000); break;
		case 'o': o.out = optarg; break;
		case 'q': o.quiet = 1; break;
		case 'f': o.force = 1; break;
		case 'h': usage(stdout, EXIT_SUCCESS); break;
		case 'V': print_version(); return EXIT_SUCCESS;
		default: usage(stderr, EXIT_USAGE); break;
		}
	}
	if (argc - optind > 1) {
		tool_error("too many operands");
		usage(stderr, EXIT_USAGE);
	}
	inpath = optind < argc ? argv[optind] : "-";

	if (!(out = tool_out_open(o.out, 1, o.force)))
		return tool_out_refused() ? EXIT_USAGE : EXIT_DATA;
	if (tool_in_open(&in, inpath, KSK_KIND_SKELETON) < 0) {
		tool_out_discard(out);
		return EXIT_DATA;
	}
	if (ksk_header_views(in.h) != 1) {
		tool_header_error(inpath, "expected one view, got %d (combine the views with kalign first)",
		    ksk_header_views(in.h));
		goto fail;
	}
	if (ksk_header_space(in.h) == KSK_SPACE_ROOT) {
		tool_header_error(inpath, "stream is root-relative; kfloor needs camera or world space");
		goto fail;
	}
	lf = ksk_header_find_joint(in.h, "l_foot");
	rf = ksk_header_find_joint(in.h, "r_foot");
	if (lf < 0 || rf < 0) {
		tool_header_error(inpath, "no joint '%s' in the joint set", lf < 0 ? "l_foot" : "r_foot");
		goto fail;
	}
	if (fbuf_open(&b, 1, ksk_header_joints(in.h), (size_t)o.max_frames) < 0 ||
	    spool_open(&P.sp, sizeof(vec3)) < 0) {
		tool_syserror("cannot create a temporary file in %s", spool_dir());
		goto fail;
	}

	/* Pass 1: buffer the frames, average the sensor's floor planes. */
	{
		vec3 sn = v3(0, 0, 0);
		double sd = 0, sw = 0;
		size_t ns = 0;
		int floors = (ksk_header_fields(in.h) & KSK_F_FLOOR) != 0;

		ksk_frame_init(&f, in.h);
		while ((rc = tool_in_next(&in, &f)) > 0) {
			const ksk_view *v = &f.view[0];
			int e = fbuf_add(&b, &f);

			if (e == -1) {
				tool_frame_error(inpath, (int64_t)b.n,
				    "more than %ld frames; raise --max-frames", o.max_frames);
				goto fail;
			}
			if (e < 0) {
				io_error(1);
				goto fail;
			}
			if (floors && v->floor_conf > 0 && isfinite(v->floor_conf) &&
			    finite3(v->floor) && isfinite(v->floor[3])) {
				vec3 n = v3(v->floor[0], v->floor[1], v->floor[2]);
				double len = v3_norm(n);

				if (len > 0.5 && len < 2) {
					sn = v3_add(sn, v3_scale(n, v->floor_conf / len));
					sd += v->floor_conf * v->floor[3] / len;
					sw += v->floor_conf;
					sensor_conf += v->floor_conf;
					ns++;
				}
			}
			if (f.contact[0] != KSK_CONTACT_UNKNOWN || f.contact[1] != KSK_CONTACT_UNKNOWN)
				labels = 1;
		}
		if (rc < 0)
			goto fail;
		if (sw > 0 && v3_norm(sn) > 0) {
			double len = v3_norm(sn);

			sensor.n = v3_scale(sn, 1 / len);
			sensor.d = sd / len;
			sensor_conf /= (double)ns;
			have_sensor = 1;
		}
	}
	if (!(ksk_header_fields(in.h) & KSK_F_LABELS))
		labels = 0;
	up = sensor.n;

	/* The contact points. */
	if (o.contacts == C_LABELS && !labels) {
		tool_frame_error(inpath, -1, "no contact labels in the stream (label it with klabel, or use --contacts lowest)");
		goto fail;
	}
	if (o.contacts != C_LOWEST && labels) {
		src = "labelled contacts";
		for (i = 0; i < b.n; i++) {
			const float *p = fr.pos[0];
			int k;

			if (fbuf_read(&b, i, &fr) < 0) {
				io_error(0);
				goto fail;
			}
			if (fr.view[0].state != KSK_STATE_TRACKED)
				continue;
			for (k = 0; k < 2; k++) {
				int j = k ? rf : lf;

				if (fr.meta.contact[k] == KSK_CONTACT_YES && finite3(p + 3 * j)) {
					if (pts_add(&P, v3_from_f(p + 3 * j)) < 0)
						goto fail;
					np++;
				}
			}
		}
	} else {
		src = "lower feet";
		for (i = 0; i < b.n; i++) {
			const float *p = fr.pos[0];
			double hl, hr;

			if (fbuf_read(&b, i, &fr) < 0) {
				io_error(0);
				goto fail;
			}
			if (fr.view[0].state != KSK_STATE_TRACKED ||
			    !finite3(p + 3 * lf) || !finite3(p + 3 * rf))
				continue;
			hl = v3_dot(up, v3_from_f(p + 3 * lf));
			hr = v3_dot(up, v3_from_f(p + 3 * rf));
			if (pts_add(&P, v3_from_f(p + 3 * (hl <= hr ? lf : rf))) < 0)
				goto fail;
			np++;
		}
	}
	if (np == 0) {
		tool_frame_error(inpath, -1, "no foot contacts for a %s fit",
		    o.method == M_DYNAMIC ? "dynamic" : "static");
		goto fail;
	}

	/* The plane. */
	memset(&ft, 0, sizeof ft);
	ft.npoints = np;
	if (o.method == M_DYNAMIC) {
		double sv[3] = { 0, 0, 0 };
		size_t m;

		if (np < 3) {
			ft.fallback = F_FEW;
			if (!o.quiet)
				tool_frame_error(inpath, -1, "%zu foot contact%s, too few for a plane: static plane instead",
				    np, np == 1 ? "" : "s");
		} else {
			if ((o.ransac ? ransac_plane(&P, up, &o, &ft.pl, sv, &m) :
			    ls_plane(&P, NULL, 0, up, &ft.pl, sv, &m)) < 0)
				goto fail;
			if (m < 3) {
				ft.fallback = F_RANSAC;
				if (!o.quiet)
					tool_frame_error(inpath, -1, "no plane through 3 or more foot contacts within %g mm: static plane instead",
					    o.ransac_tol);
			} else {
				ft.inliers = m;
				ft.ratio = sv[0] > 0 ? sv[1] / sv[0] : 0;
				ft.flat = sv[1] > 0 ? sv[2] / sv[1] : 1;
				ft.rms = sv[2];
				ft.tilt_sd = sv[1] > 0 ? atan(sv[2] / (sv[1] * sqrt((double)m))) * RAD2DEG : 90;
				ft.dynamic = ft.ratio >= o.line_ratio;
				ft.fallback = ft.dynamic ? F_NONE : F_LINE;
				ft.conf = (1 - ft.flat) * (double)m / (double)np;
				if (ft.fallback && !o.quiet)
					tool_frame_error(inpath, -1, "contact points lie near a line (singular value ratio %.3f below %.3f): static plane instead",
					    ft.ratio, o.line_ratio);
			}
		}
	}
	if (!ft.dynamic) {
		vec3 cen = v3(0, 0, 0);
		double e = 0;
		long k, len;

		if (!have_sensor) {
			if (ft.fallback == F_LINE)
				tool_frame_error(inpath, -1, "no floor plane from the sensor to fall back on (--line-ratio 0 keeps the dynamic plane)");
			else if (ft.fallback)
				tool_frame_error(inpath, -1, "no floor plane from the sensor to fall back on");
			else
				tool_frame_error(inpath, -1, "no floor plane from the sensor for the static fit");
			goto fail;
		}
		for (i = 0; i < np; i += (size_t)len) {
			if ((len = pts_chunk(&P, i)) < 0)
				goto fail;
			for (k = 0; k < len; k++)
				cen = v3_add(cen, P.buf[k]);
		}
		cen = v3_scale(cen, 1 / (double)np);
		ft.pl.n = sensor.n;
		ft.pl.d = -v3_dot(sensor.n, cen);
		for (i = 0; i < np; i += (size_t)len) {
			if ((len = pts_chunk(&P, i)) < 0)
				goto fail;
			for (k = 0; k < len; k++) {
				double h = v3_dot(ft.pl.n, P.buf[k]) + ft.pl.d;

				e += h * h;
			}
		}
		ft.rms = sqrt(e / (double)np);
		ft.conf = sensor_conf;
		if (!o.ransac || o.method == M_STATIC)
			ft.inliers = np;
	}
	ft.pl.d += o.foot_offset;
	if (ft.conf < 0)
		ft.conf = 0;
	if (ft.conf > 1)
		ft.conf = 1;

	if (!o.quiet) {
		tool_frame_error(inpath, -1, "%s plane from %zu %s%s: normal (%.4f, %.4f, %.4f), height %.1f mm, confidence %.3f",
		    ft.dynamic ? (o.ransac ? "ransac" : "dynamic") : "static", np, src,
		    ft.fallback ? " (fallback)" : "", ft.pl.n.x, ft.pl.n.y, ft.pl.n.z, ft.pl.d, ft.conf);
		if (ft.dynamic)
			tool_frame_error(inpath, -1, "%zu inliers, %.1f mm rms off the plane, singular value ratios %.3f and %.3f, normal uncertain by %.2f deg",
			    ft.inliers, ft.rms, ft.ratio, ft.flat, ft.tilt_sd);
		if (have_sensor)
			tool_frame_error(inpath, -1, "sensor floor: normal %.2f deg away, height %.1f mm",
			    acos(fmin(1, fmax(-1, v3_dot(ft.pl.n, sensor.n)))) * RAD2DEG, sensor.d);
	}

	/* Pass 2: the frames with the plane, optionally in the floor frame. */
	if (!(oh = ksk_header_dup(in.h))) {
		tool_error("out of memory");
		goto fail;
	}
	rc = ksk_header_set_fields(oh, ksk_header_fields(oh) | KSK_F_FLOOR);
	fmt_plane(buf, sizeof buf, &ft.pl);
	rc |= ksk_header_set_meta(oh, "floor.plane", buf);
	rc |= ksk_header_set_meta(oh, "floor.method", ft.dynamic ? (o.ransac ? "ransac" : "dynamic") : "static");
	rc |= ksk_header_set_meta(oh, "floor.fallback", fallback_name[ft.fallback]);
	rc |= ksk_header_set_meta(oh, "floor.contacts", src);
	snprintf(buf, sizeof buf, "%.4f", ft.conf);
	rc |= ksk_header_set_meta(oh, "floor.confidence", buf);
	snprintf(buf, sizeof buf, "%.4f", ft.ratio);
	rc |= ksk_header_set_meta(oh, "floor.ratio", buf);
	snprintf(buf, sizeof buf, "%zu %zu", ft.npoints, ft.inliers);
	rc |= ksk_header_set_meta(oh, "floor.points", buf);
	qw = quat_between(ft.pl.n, v3(0, 1, 0));
	snprintf(buf, sizeof buf, "%.9g %.9g %.9g %.9g 0 %.3f 0", qw.w, qw.x, qw.y, qw.z, ft.pl.d);
	rc |= ksk_header_set_meta(oh, "floor.pose", buf);
	if (o.world)
		rc |= ksk_header_set_space(oh, KSK_SPACE_WORLD);
	if (rc != KSK_OK) {
		tool_error("cannot set the header: %s", ksk_strerror(rc));
		goto fail;
	}
	if (!(w = tool_writer_open(out, oh, 0)))
		goto fail;
	ksk_frame_init(&f, oh);
	for (i = 0; i < b.n; i++) {
		ksk_view *v = &f.view[0];

		if (fbuf_read(&b, i, &fr) < 0) {
			io_error(0);
			goto fail;
		}
		fbuf_get(&b, &fr, &f);
		if (o.world) {
			int j;

			/* p_world = Q p + (0, d, 0): y is the height above the floor. */
			for (j = 0; j < b.nj; j++) {
				vec3 p = quat_rotate(qw, v3_from_f(v->joint[j]));

				p.y += ft.pl.d;
				v3_to_f(p, v->joint[j]);
			}
			v->floor[0] = 0;
			v->floor[1] = 1;
			v->floor[2] = 0;
			v->floor[3] = 0;
		} else {
			v->floor[0] = (float)ft.pl.n.x;
			v->floor[1] = (float)ft.pl.n.y;
			v->floor[2] = (float)ft.pl.n.z;
			v->floor[3] = (float)ft.pl.d;
		}
		v->floor_conf = (float)ft.conf;
		if (tool_writer_put(w, out, &f) < 0)
			goto fail;
	}
	rc = tool_writer_finish(w, out);
	w = NULL;
	out = NULL;
	if (rc < 0)
		goto fail;
	tool_in_close(&in);
	ksk_header_free(oh);
	spool_close(&P.sp);
	fbuf_free(&b);
	return EXIT_SUCCESS;

fail:
	if (w)
		tool_writer_discard(w, out);
	else if (out)
		tool_out_discard(out);
	tool_in_close(&in);
	ksk_header_free(oh);
	spool_close(&P.sp);
	fbuf_free(&b);
	return EXIT_DATA;
}
