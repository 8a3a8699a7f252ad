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
#include "geom.h"
#include "rng.h"
#include "spool.h"

#define RAD2DEG (180.0 / M_PI)

enum { M_STATIC, M_DYNAMIC };
enum { C_AUTO, C_LABELS, C_LOWEST };
enum { F_NONE, F_LINE, F_FEW, F_RANSAC, F_TILT, F_AREA, F_SENSOR, F_NOSENSOR };
static const char *const fallback_name[] = { "no", "collinear", "few", "ransac", "tilted", "small",
	"sensor-tilted", "no-sensor" };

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
	double max_tilt;	/* deg between a plane and the body axis */
	double min_spread;	/* mm, second singular value of the contacts */
	double block_s;		/* bootstrap block length, s */
	long boot;		/* bootstrap replicates */
	double doubt_angle, doubt_height;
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
	int body;		/* the plane came from the body axis */
	int fallback;		/* why static was used where dynamic was asked for */
	double angle_sd, height_sd;	/* block bootstrap; NaN: not estimated */
	size_t nblocks;		/* time blocks with contact points */
	double body_angle;	/* deg between the normal and the body axis; NaN: none */
};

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

/*
 * Time blocks for the bootstrap.  Frame i belongs to block i / L; a
 * block holds the body axes of its frames and the contact points from
 * FIRST up to the next block's FIRST (points are added in frame order).
 * Resampling whole blocks, not points, keeps the correlation between
 * neighbouring frames (a foot standing still gives many points that are
 * one measurement), so the spread of the refits is the uncertainty of
 * the plane over takes, not the much smaller one of independent points.
 */
struct block {
	size_t first;		/* first contact point */
	bodyup axis;		/* torso axes of its frames */
	double low;		/* low foot height along the body axis; NaN: no points */
};

struct blocks {
	struct block *b;
	size_t n, cap;
	size_t len;		/* frames per block */
};

/* Makes block K exist; returns 0, or -1 after a message. */
static int
blk_need(struct blocks *B, size_t k)
{
	while (B->n <= k) {
		if (B->n == B->cap) {
			size_t ncap = B->cap ? 2 * B->cap : 64;
			struct block *q = realloc(B->b, ncap * sizeof *q);

			if (q == NULL) {
				tool_error("out of memory");
				return -1;
			}
			B->b = q;
			B->cap = ncap;
		}
		memset(&B->b[B->n], 0, sizeof B->b[B->n]);
		B->b[B->n].low = NAN;
		B->n++;
	}
	return 0;
}

static size_t
blk_end(const struct blocks *B, const struct points *P, size_t k)
{
	return k + 1 < B->n ? B->b[k + 1].first : P->n;
}

/* Sums of the selected points of one block: count, sum, sum of products. */
struct mom {
	double n, s[3], ss[3][3];
};

static void
mom_add(struct mom *m, const struct mom *a)
{
	int r, l;

	m->n += a->n;
	for (r = 0; r < 3; r++) {
		m->s[r] += a->s[r];
		for (l = 0; l < 3; l++)
			m->ss[r][l] += a->ss[r][l];
	}
}

/* The moments of every block's points that SEL selects (see selected()),
 * into M[B->n].  Returns 0, or -1 after a message. */
static int
blk_moments(struct points *P, const struct blocks *B, const struct plane *sel, double tol,
    struct mom *m)
{
	size_t i, k = 0;
	long j, len;

	memset(m, 0, B->n * sizeof *m);
	for (i = 0; i < P->n; i += (size_t)len) {
		if ((len = pts_chunk(P, i)) < 0)
			return -1;
		for (j = 0; j < len; j++) {
			double u[3];
			int r, l;

			while (k + 1 < B->n && B->b[k + 1].first <= i + (size_t)j)
				k++;
			if (!selected(sel, tol, P->buf[j]))
				continue;
			u[0] = P->buf[j].x, u[1] = P->buf[j].y, u[2] = P->buf[j].z;
			m[k].n++;
			for (r = 0; r < 3; r++) {
				m[k].s[r] += u[r];
				for (l = 0; l < 3; l++)
					m[k].ss[r][l] += u[r] * u[l];
			}
		}
	}
	return 0;
}

/* The least-squares plane of summed moments M, normal along UP; 0 when
 * fewer than 3 points. */
static int
mom_plane(const struct mom *m, vec3 up, struct plane *pl)
{
	double a[8][8] = { { 0 } }, vec[8][8], val[8];
	int r, l;

	if (m->n < 3)
		return 0;
	for (r = 0; r < 3; r++)
		for (l = 0; l < 3; l++)
			a[r][l] = m->ss[r][l] - m->s[r] * m->s[l] / m->n;
	sym_eigen(3, a, val, vec);
	pl->n = v3_unit(v3(vec[0][2], vec[1][2], vec[2][2]));
	if (v3_dot(pl->n, up) < 0)
		pl->n = v3_scale(pl->n, -1);
	pl->d = -v3_dot(pl->n, v3(m->s[0] / m->n, m->s[1] / m->n, m->s[2] / m->n));
	return 1;
}

static double
angle_deg(vec3 a, vec3 b)
{
	return acos(fmin(1, fmax(-1, v3_dot(v3_unit(a), v3_unit(b))))) * RAD2DEG;
}

static int
cmp_dbl(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;

	return x < y ? -1 : x > y;
}

/* The median of the N values V (sorted in place). */
static double
median(double *v, size_t n)
{
	qsort(v, n, sizeof *v, cmp_dbl);
	return n % 2 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2;
}

/*
 * The low foot height of every block along UP: the 10th percentile of
 * its points' heights, so that a frame or two of a foot tracked through
 * the floor does not set it.  Returns 0, or -1 after a message.
 */
static int
blk_lows(struct points *P, struct blocks *B, vec3 up)
{
	double *h = NULL;
	size_t k, cap = 0;

	for (k = 0; k < B->n; k++) {
		size_t a = B->b[k].first, e = blk_end(B, P, k), i;

		B->b[k].low = NAN;
		if (e <= a)
			continue;
		if (e - a > cap) {
			double *q = realloc(h, (e - a) * sizeof *h);

			if (q == NULL) {
				free(h);
				tool_error("out of memory");
				return -1;
			}
			h = q;
			cap = e - a;
		}
		for (i = a; i < e; i++) {
			vec3 p;

			if (pts_get(P, i, &p) < 0) {
				free(h);
				return -1;
			}
			h[i - a] = v3_dot(up, p);
		}
		qsort(h, e - a, sizeof *h, cmp_dbl);
		B->b[k].low = h[(size_t)floor(0.1 * (double)(e - a - 1) + 0.5)];
	}
	free(h);
	return 0;
}

/*
 * The block bootstrap of the plane EST fitted by method KIND (0: least
 * squares through the moments M, 1: the sensor's normal through the mean
 * point, 2: the body axis through the median block low): the RMS angle
 * between the refitted normals and EST's and the RMS height of the
 * refitted planes at the point C.  NaN when fewer than two blocks have
 * points.
 */
static void
bootstrap(const struct blocks *B, const struct mom *m, int kind, const struct plane *est,
    vec3 c, vec3 up, const struct opts *o, double *asd, double *hsd)
{
	rng_state rs;
	double sa = 0, sh = 0, *lows = NULL;
	size_t *use = NULL, nu = 0, k;
	long r, good = 0;

	*asd = *hsd = NAN;
	if ((use = malloc((B->n + 1) * sizeof *use)) == NULL ||
	    (lows = malloc((B->n + 1) * sizeof *lows)) == NULL)
		goto out;
	for (k = 0; k < B->n; k++)
		if (kind == 2 ? isfinite(B->b[k].low) && B->b[k].axis.n > 0 : m[k].n > 0)
			use[nu++] = k;
	if (nu < 2 || o->boot < 1)
		goto out;
	rng_seed(&rs, o->seed);
	for (r = 0; r < o->boot; r++) {
		struct plane pl = *est;
		struct mom sum;
		bodyup ax;
		size_t q;

		memset(&sum, 0, sizeof sum);
		memset(&ax, 0, sizeof ax);
		for (q = 0; q < nu; q++) {
			size_t b = use[rng_below(&rs, nu)];

			if (kind == 2) {
				ax.sum = v3_add(ax.sum, B->b[b].axis.sum);
				ax.n += B->b[b].axis.n;
				lows[q] = B->b[b].low;
			} else {
				mom_add(&sum, &m[b]);
			}
		}
		if (kind == 0 && !mom_plane(&sum, up, &pl))
			continue;
		if (kind == 1) {
			if (!(sum.n > 0))
				continue;
			pl.d = -v3_dot(pl.n, v3(sum.s[0] / sum.n, sum.s[1] / sum.n, sum.s[2] / sum.n));
		}
		if (kind == 2) {
			double spread;

			if (!bodyup_mean(&ax, &pl.n, &spread))
				continue;
			/* The lows were taken along the take's axis: tilting the
			 * plane about C leaves its height there. */
			pl.d = -median(lows, nu);
			pl.d = pl.d - v3_dot(pl.n, c) + v3_dot(est->n, c);
		}
		{
			double a = angle_deg(pl.n, est->n), h = v3_dot(pl.n, c) + pl.d -
			    (v3_dot(est->n, c) + est->d);

			sa += a * a;
			sh += h * h;
			good++;
		}
	}
	if (good > 0) {
		*asd = sqrt(sa / (double)good);
		*hsd = sqrt(sh / (double)good);
	}
out:
	free(use);
	free(lows);
}

static void
fmt_plane(char *buf, size_t len, const struct plane *pl)
{
	snprintf(buf, len, "%.9f %.9f %.9f %.3f", pl->n.x, pl->n.y, pl->n.z, pl->d);
}

int
main(int argc, char *argv[])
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
		{ "output",            required_argument, NULL, 'o' },
		{ "quiet",             no_argument,       NULL, 'q' },
		{ "force",             no_argument,       NULL, 'f' },
		{ "help",              no_argument,       NULL, 'h' },
		{ "version",           no_argument,       NULL, 'V' },
		{ NULL, 0, NULL, 0 }
	};
	struct opts o = {
		.method = M_DYNAMIC, .contacts = C_AUTO, .ransac_tol = 20,
		.ransac_iters = 500, .seed = 1, .line_ratio = 0.2, .max_frames = 10000000,
		.max_tilt = 20, .min_spread = 30, .block_s = 1, .boot = 200,
		.doubt_angle = 3, .doubt_height = 30
	};
	const char *inpath, *src = "";
	struct fbuf b;
	struct fit ft;
	struct plane sensor = { v3(0, 1, 0), 0 };
	int have_sensor = 0, labels = 0, lf, rf, c, rc;
	double sensor_conf = 0;
	static struct points P;
	static struct fbuf_frame fr;
	struct blocks blk;
	struct mom *mom = NULL;
	bodyup_joints bj;
	bodyup body;
	vec3 up, bup = v3(0, 1, 0), cen = v3(0, 0, 0);
	double bspread = 0;
	int have_bj, have_body = 0, world_in = 0, doubtful = 0;
	size_t nset = 0;
	size_t i, np = 0;
	tool_in in;
	tool_out *out;
	ksk_header *oh = NULL;
	ksk_writer *w = NULL;
	ksk_frame f;
	quat qw;
	char buf[256], why[256] = "";

	tool_init(argc, argv);
	memset(&b, 0, sizeof b);
	memset(&blk, 0, sizeof blk);
	memset(&body, 0, sizeof body);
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
		case O_TILT: o.max_tilt = opt_double("max-tilt", optarg, 0, 90); break;
		case O_SPREAD: o.min_spread = opt_double("min-spread", optarg, 0, 1e5); break;
		case O_BLOCK: o.block_s = opt_double("block", optarg, 0.001, 3600); break;
		case O_BOOT: o.boot = opt_long("bootstrap", optarg, 0, 100000); break;
		case O_DANGLE: o.doubt_angle = opt_double("doubt-angle", optarg, 0, 180); break;
		case O_DHEIGHT: o.doubt_height = opt_double("doubt-height", optarg, 0, 1e5); break;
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
	have_bj = bodyup_find(in.h, &bj) == 0;
	if (fbuf_open(&b, 1, ksk_header_joints(in.h), (size_t)o.max_frames) < 0 ||
	    spool_open(&P.sp, sizeof(vec3)) < 0) {
		tool_syserror("cannot create a temporary file in %s", spool_dir());
		goto fail;
	}

	/* Pass 1: buffer the frames, average the sensor's floor planes, sum
	 * the torso axes per time block. */
	{
		vec3 sn = v3(0, 0, 0);
		double sd = 0, sw = 0, rate = ksk_header_rate(in.h);
		size_t ns = 0;
		int floors = (ksk_header_fields(in.h) & KSK_F_FLOOR) != 0;

		blk.len = (size_t)fmax(1, floor((rate > 0 ? rate : 30) * o.block_s + 0.5));
		ksk_frame_init(&f, in.h);
		while ((rc = tool_in_next(&in, &f)) > 0) {
			const ksk_view *v = &f.view[0];
			int e = fbuf_add(&b, &f);
			vec3 u;

			if (e == -1) {
				tool_frame_error(inpath, (int64_t)b.n,
				    "more than %ld frames; raise --max-frames", o.max_frames);
				goto fail;
			}
			if (e < 0) {
				io_error(1);
				goto fail;
			}
			if (blk_need(&blk, (b.n - 1) / blk.len) < 0)
				goto fail;
			if (have_bj && v->state == KSK_STATE_TRACKED &&
			    bodyup_axis(&bj, &v->joint[0][0], &u)) {
				bodyup_add(&blk.b[(b.n - 1) / blk.len].axis, u);
				bodyup_add(&body, u);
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

	/*
	 * The body axis: the mean torso axis, usable when at least 10 frames
	 * have one and they agree (a take of people lying down has no up).
	 */
	if (body.n >= 10 && bodyup_mean(&body, &bup, &bspread) && bspread <= 45)
		have_body = 1;
	memset(&ft, 0, sizeof ft);
	ft.angle_sd = ft.height_sd = ft.body_angle = NAN;

	/* A stream already in world space has its floor at y = 0 with +Y up;
	 * it passes through once its bodies agree that +Y is up. */
	if (ksk_header_space(in.h) == KSK_SPACE_WORLD) {
		ft.pl.n = v3(0, 1, 0);
		ft.pl.d = 0;
		ft.conf = 1;
		ft.angle_sd = ft.height_sd = 0;
		if (have_body) {
			ft.body_angle = angle_deg(ft.pl.n, bup);
			if (ft.body_angle > o.max_tilt) {
				tool_header_error(inpath, "world-space stream whose body axis is %.1f deg from +Y (at most %g): not a floor frame",
				    ft.body_angle, o.max_tilt);
				goto fail;
			}
		}
		src = "world space";
		world_in = 1;
		if (!o.quiet)
			tool_frame_error(inpath, -1, "world-space stream: floor y = 0 passed through%s",
			    have_body ? "" : " (no body axis to check it against)");
		goto write;
	}
	/* Up for picking the lower foot: the sensor's floor, else the
	 * camera's +Y (NiTE's up; sensors stand roughly level) unless the
	 * bodies say it is far off, since the torso axis leans with the
	 * posture and would make the nearer foot the lower one. */
	up = have_sensor ? sensor.n : !have_body || angle_deg(bup, v3(0, 1, 0)) <= 30 ?
	    v3(0, 1, 0) : bup;

	/* The contact points, each frame's after the points of the frames
	 * before, so that a time block's points are one run. */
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
			while (nset <= i / blk.len)
				blk.b[nset++].first = P.n;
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
			while (nset <= i / blk.len)
				blk.b[nset++].first = P.n;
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
	while (nset < blk.n)
		blk.b[nset++].first = P.n;
	if (np == 0) {
		tool_frame_error(inpath, -1, "no foot contacts for a %s fit",
		    o.method == M_DYNAMIC ? "dynamic" : "static");
		goto fail;
	}
	if ((mom = calloc(blk.n + 1, sizeof *mom)) == NULL) {
		tool_error("out of memory");
		goto fail;
	}

	/*
	 * The plane: dynamic, then static (the sensor's normal), then the body
	 * axis through the low foot points; each candidate must agree with the
	 * body axis, and a dynamic one must rest on contacts that cover an
	 * area, not one foot's jitter.
	 */
	ft.npoints = np;
	if (o.method == M_DYNAMIC) {
		double sv[3] = { 0, 0, 0 };
		size_t m;

		if (np < 3) {
			ft.fallback = F_FEW;
			if (!o.quiet)
				tool_frame_error(inpath, -1, "%zu foot contact%s, too few for a plane: %s plane instead",
				    np, np == 1 ? "" : "s", have_sensor ? "static" : "body-axis");
		} else {
			if ((o.ransac ? ransac_plane(&P, up, &o, &ft.pl, sv, &m) :
			    ls_plane(&P, NULL, 0, up, &ft.pl, sv, &m)) < 0)
				goto fail;
			if (m < 3) {
				ft.fallback = F_RANSAC;
				if (!o.quiet)
					tool_frame_error(inpath, -1, "no plane through 3 or more foot contacts within %g mm: %s plane instead",
					    o.ransac_tol, have_sensor ? "static" : "body-axis");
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
					tool_frame_error(inpath, -1, "contact points lie near a line (singular value ratio %.3f below %.3f): %s plane instead",
					    ft.ratio, o.line_ratio, have_sensor ? "static" : "body-axis");
				if (ft.dynamic && have_body && angle_deg(ft.pl.n, bup) > o.max_tilt) {
					ft.dynamic = 0;
					ft.fallback = F_TILT;
					if (!o.quiet)
						tool_frame_error(inpath, -1, "%s plane rejected: its normal is %.1f deg from the body axis (at most %g): %s plane instead",
						    o.ransac ? "ransac" : "dynamic", angle_deg(ft.pl.n, bup), o.max_tilt,
						    have_sensor ? "static" : "body-axis");
				} else if (ft.dynamic && sv[1] < o.min_spread) {
					ft.dynamic = 0;
					ft.fallback = F_AREA;
					if (!o.quiet)
						tool_frame_error(inpath, -1, "%s plane rejected: the contact points spread %.1f x %.1f mm, no area (at least %g mm across): %s plane instead",
						    o.ransac ? "ransac" : "dynamic", sv[0], sv[1], o.min_spread,
						    have_sensor ? "static" : "body-axis");
				}
			}
		}
		if (ft.dynamic) {
			struct mom tot;
			size_t k;

			if (blk_moments(&P, &blk, o.ransac ? &ft.pl : NULL, o.ransac_tol, mom) < 0)
				goto fail;
			memset(&tot, 0, sizeof tot);
			for (k = 0; k < blk.n; k++)
				mom_add(&tot, &mom[k]);
			cen = v3(tot.s[0] / tot.n, tot.s[1] / tot.n, tot.s[2] / tot.n);
			bootstrap(&blk, mom, 0, &ft.pl, cen, up, &o, &ft.angle_sd, &ft.height_sd);
		}
	}
	if (!ft.dynamic && have_sensor) {
		double e = 0;
		long k, len;

		cen = v3(0, 0, 0);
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
		if (have_body && angle_deg(ft.pl.n, bup) > o.max_tilt) {
			if (!o.quiet)
				tool_frame_error(inpath, -1, "static plane rejected: the sensor's normal is %.1f deg from the body axis (at most %g): body-axis plane instead",
				    angle_deg(ft.pl.n, bup), o.max_tilt);
			ft.fallback = F_SENSOR;
			ft.body = 1;
		} else {
			/* The sensor's normal is taken as given: only the
			 * height has a data-driven uncertainty. */
			if (blk_moments(&P, &blk, NULL, 0, mom) < 0)
				goto fail;
			bootstrap(&blk, mom, 1, &ft.pl, cen, up, &o, &ft.angle_sd, &ft.height_sd);
			ft.angle_sd = 0;
		}
	} else if (!ft.dynamic) {
		if (o.method == M_STATIC) {
			tool_frame_error(inpath, -1, "no floor plane from the sensor for the static fit");
			goto fail;
		}
		ft.body = 1;
		if (!ft.fallback)
			ft.fallback = F_NOSENSOR;
	}
	if (ft.body) {
		size_t k, nl = 0;
		double *lows;

		if (!have_body) {
			if (ft.fallback == F_LINE)
				tool_frame_error(inpath, -1, "no floor plane from the sensor to fall back on (--line-ratio 0 keeps the dynamic plane)");
			else if (ft.fallback == F_SENSOR)
				tool_frame_error(inpath, -1, "no floor plane: the sensor's disagrees with the body axis");
			else
				tool_frame_error(inpath, -1, "no floor plane from the sensor to fall back on");
			if (body.n > 0 && bodyup_mean(&body, &bup, &bspread))
				tool_frame_error(inpath, -1, "and no body axis: the torso axes of %.0f frames spread %.1f deg (at most 45)",
				    body.n, bspread);
			else
				tool_frame_error(inpath, -1, "and no body axis: %.0f frames with neck and hips (at least 10)", body.n);
			goto fail;
		}
		if (blk_lows(&P, &blk, bup) < 0)
			goto fail;
		if ((lows = malloc((blk.n + 1) * sizeof *lows)) == NULL) {
			tool_error("out of memory");
			goto fail;
		}
		for (k = 0; k < blk.n; k++)
			if (isfinite(blk.b[k].low))
				lows[nl++] = blk.b[k].low;
		ft.pl.n = bup;
		ft.pl.d = nl > 0 ? -median(lows, nl) : 0;
		free(lows);
		if (nl == 0) {
			tool_frame_error(inpath, -1, "no foot contacts for a body-axis plane");
			goto fail;
		}
		cen = v3(0, 0, 0);
		{
			long k2, len;
			double e = 0;

			for (i = 0; i < np; i += (size_t)len) {
				if ((len = pts_chunk(&P, i)) < 0)
					goto fail;
				for (k2 = 0; k2 < len; k2++) {
					double h = v3_dot(ft.pl.n, P.buf[k2]) + ft.pl.d;

					cen = v3_add(cen, P.buf[k2]);
					e += h * h;
				}
			}
			ft.rms = sqrt(e / (double)np);
		}
		cen = v3_scale(cen, 1 / (double)np);
		/* Confidence: how well the torso axes agree. */
		ft.conf = cos(bspread / RAD2DEG);
		ft.inliers = np;
		bootstrap(&blk, NULL, 2, &ft.pl, cen, up, &o, &ft.angle_sd, &ft.height_sd);
	}
	if (have_body)
		ft.body_angle = angle_deg(ft.pl.n, bup);
	for (i = 0; i < blk.n; i++)
		ft.nblocks += blk_end(&blk, &P, i) > blk.b[i].first;
	/* Doubtful: the bootstrap says the plane would move by more than the
	 * limits over a like take, or cannot say; or the normal is the torso
	 * axis, which leans with the posture as much as the floor tilts. */
	why[0] = '\0';
	if (!isfinite(ft.angle_sd) && o.boot == 0)
		snprintf(why, sizeof why, "uncertainty not estimated (--bootstrap 0)");
	else if (!isfinite(ft.angle_sd))
		snprintf(why, sizeof why, "uncertainty unknown (contact points in %zu time block%s, at least 2)",
		    ft.nblocks, ft.nblocks == 1 ? "" : "s");
	else if (ft.angle_sd > o.doubt_angle)
		snprintf(why, sizeof why, "normal uncertain by %.2f deg (above %g)", ft.angle_sd, o.doubt_angle);
	else if (ft.height_sd > o.doubt_height)
		snprintf(why, sizeof why, "height uncertain by %.1f mm (above %g)", ft.height_sd, o.doubt_height);
	else if (ft.body)
		snprintf(why, sizeof why, "the normal is the mean torso axis, which leans with the posture (axes spread %.1f deg)",
		    bspread);
	doubtful = why[0] != '\0';
	ft.pl.d += o.foot_offset;
	if (ft.conf < 0)
		ft.conf = 0;
	if (ft.conf > 1)
		ft.conf = 1;

	if (!o.quiet) {
		const char *meth = ft.dynamic ? (o.ransac ? "ransac" : "dynamic") : ft.body ? "body-axis" : "static";

		tool_frame_error(inpath, -1, "%s plane from %zu %s%s: normal (%.4f, %.4f, %.4f), height %.1f mm, confidence %.3f",
		    meth, np, src, ft.fallback ? " (fallback)" : "", ft.pl.n.x, ft.pl.n.y, ft.pl.n.z, ft.pl.d, ft.conf);
		if (ft.dynamic)
			tool_frame_error(inpath, -1, "%zu inliers, %.1f mm rms off the plane, singular value ratios %.3f and %.3f",
			    ft.inliers, ft.rms, ft.ratio, ft.flat);
		if (isfinite(ft.angle_sd))
			tool_frame_error(inpath, -1, "block bootstrap over %zu blocks of %zu frames: normal uncertain by %.2f deg, height by %.1f mm%s",
			    ft.nblocks, blk.len, ft.angle_sd, ft.height_sd,
			    ft.dynamic || ft.body ? "" : " (the sensor's normal taken as given)");
		else if (o.boot > 0)
			tool_frame_error(inpath, -1, "uncertainty unknown: contact points in %zu time block%s of %zu frames (at least 2)",
			    ft.nblocks, ft.nblocks == 1 ? "" : "s", blk.len);
		if (have_body)
			tool_frame_error(inpath, -1, "body axis: %.2f deg from the normal, torso axes spread %.1f deg",
			    ft.body_angle, bspread);
		if (have_sensor)
			tool_frame_error(inpath, -1, "sensor floor: normal %.2f deg away, height %.1f mm",
			    acos(fmin(1, fmax(-1, v3_dot(ft.pl.n, sensor.n)))) * RAD2DEG, sensor.d);
		if (doubtful)
			tool_frame_error(inpath, -1, "plane doubtful: %s", why);
	}

write:
	/* Pass 2: the frames with the plane, optionally in the floor frame. */
	if (!(oh = ksk_header_dup(in.h))) {
		tool_error("out of memory");
		goto fail;
	}
	rc = ksk_header_set_fields(oh, ksk_header_fields(oh) | KSK_F_FLOOR);
	fmt_plane(buf, sizeof buf, &ft.pl);
	rc |= ksk_header_set_meta(oh, "floor.plane", buf);
	rc |= ksk_header_set_meta(oh, "floor.method", world_in ? "world" : ft.dynamic ?
	    (o.ransac ? "ransac" : "dynamic") : ft.body ? "body" : "static");
	rc |= ksk_header_set_meta(oh, "floor.fallback", fallback_name[ft.fallback]);
	rc |= ksk_header_set_meta(oh, "floor.contacts", src);
	snprintf(buf, sizeof buf, "%.4f", ft.conf);
	rc |= ksk_header_set_meta(oh, "floor.confidence", buf);
	snprintf(buf, sizeof buf, "%.4f", ft.ratio);
	rc |= ksk_header_set_meta(oh, "floor.ratio", buf);
	snprintf(buf, sizeof buf, "%zu %zu", ft.npoints, ft.inliers);
	rc |= ksk_header_set_meta(oh, "floor.points", buf);
	if (isfinite(ft.angle_sd))
		snprintf(buf, sizeof buf, "%.3f %.1f", ft.angle_sd, ft.height_sd);
	else
		snprintf(buf, sizeof buf, "unknown");
	rc |= ksk_header_set_meta(oh, "floor.uncertainty", buf);
	rc |= ksk_header_set_meta(oh, "floor.verdict", doubtful ? "doubtful" : "good");
	if (doubtful)
		rc |= ksk_header_set_meta(oh, "floor.doubt", why);
	if (isfinite(ft.body_angle)) {
		snprintf(buf, sizeof buf, "%.2f", ft.body_angle);
		rc |= ksk_header_set_meta(oh, "floor.body_angle", buf);
	}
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
	free(blk.b);
	free(mom);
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
	free(blk.b);
	free(mom);
	return EXIT_DATA;
}
