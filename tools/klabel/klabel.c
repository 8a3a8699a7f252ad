/* SPDX-License-Identifier: MIT */
/* klabel.c - foot-contact and phase labels, from a label file or detected */
#include <config.h>

#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ksk.h"
#include "common.h"
#include "klabel.h"

#define MAX_FRAMES (1L << 21)
/* Bytes klabel holds per frame: the frame itself and its derived series
 * (man/klabel.1 says about 2.5 KB). */
#define FRAME_BYTES (sizeof(ksk_frame) + 64)
/* --max-frames: checked before allocating, so a small deflated stream
 * cannot make klabel take gigabytes. */
static long max_frames = 200000;
#define TWO_PI 6.283185307179586

typedef struct params {
	double h_on, h_off;	/* mm above the resting height */
	double v_on, v_off;	/* m/s = mm/ms, horizontal */
	double min_run;		/* ms */
	double span;		/* ms each side of a frame for its speed */
	double rest[2];		/* mm; NaN: estimate */
	double rest_pct;	/* percentile for the estimate */
	double rest_win;	/* ms each side for the local resting height; 0: the take's */
	int fixed;		/* thresholds as given, not adapted to the take */
	int view;
} params;

struct thresholds {
	double h_on, h_off, v_on, v_off;
	double gait;		/* m/s; NaN: none */
};

typedef struct take {
	ksk_frame *f;
	long n, cap;
	const ksk_header *h;
	double period;		/* µs */
	/* --auto scratch, per frame */
	double *t;		/* µs */
	unsigned char *brk;	/* not contiguous with the frame before */
	unsigned char *ok;	/* view tracked, floor known */
	double (*plane)[4];
} take;

typedef struct score {
	long tp, fp, fn, tn;
} score;

static void
usage(FILE *fp, int status)
{
	fprintf(fp, "usage: %s [-af] [-l LABELS [-p]] [-v VIEW] [-c REF] [--height-on MM]\n"
	    "              [--height-off MM] [--speed-on MPS] [--speed-off MPS]\n"
	    "              [--speed-span MS] [--min-run MS] [--rest MM] [--rest-window MS]\n"
	    "              [--fixed] [--max-frames N] [-o FILE] [FILE]\n",
	    progname);
	if (status == EXIT_SUCCESS)
		fputs("Label foot contacts and phase, from a label file or detected from the feet.\n\n"
		    "  -l, --labels FILE     contact intervals and phase keyframes (see klabel(1))\n"
		    "  -p, --auto-phase      extend the phase of one labelled cycle to the others\n"
		    "  -a, --auto            detect contacts from foot height and horizontal speed\n"
		    "  -v, --view VIEW       view the detection uses (default 0)\n"
		    "      --height-on MM    contact starts below this height (default 30)\n"
		    "      --height-off MM   contact ends above this height (default 50)\n"
		    "      --speed-on MPS    contact starts below this speed, m/s (default 0.3)\n"
		    "      --speed-off MPS   contact ends above this speed, m/s (default 0.5)\n"
		    "      --speed-span MS   speed over MS ms each side of a frame (default 33.3)\n"
		    "      --min-run MS      shortest contact or swing, ms (default 100)\n"
		    "      --rest MM         resting height of the foot joints (default: estimated)\n"
		    "      --rest-window MS  estimate it over MS ms each side of a frame (1000;\n"
		    "                        0: over the whole take)\n"
		    "      --fixed           do not raise the thresholds to suit the take's gait\n"
		    "  -c, --compare REF     report precision, recall and F1 against REF's contacts\n"
		    "  -o, --output FILE     write to FILE instead of standard output\n"
		    "  -f, --force           write binary data even to a terminal\n"
		    "      --max-frames N    refuse streams longer than N frames (200000)\n"
		    "  -h, --help            display this help and exit\n"
		    "  -V, --version         output version information and exit\n", fp);
	exit(status);
}

/* Reads the label file PATH into LF; reports and returns -1 on failure. */
static int
read_labels(const char *path, klabel_file *lf)
{
	FILE *fp;
	char *buf = NULL, msg[160];
	size_t len = 0, cap = 0;
	long line;
	int rc;

	memset(lf, 0, sizeof *lf);
	if ((fp = tool_fopen_in(path)) == NULL)
		return -1;
	for (;;) {
		size_t got;

		if (len == cap) {
			size_t ncap = cap ? cap * 2 : 4096;
			char *q;

			if (cap >= KLABEL_MAX_BYTES) {
				tool_error("%s: label file too large (over %u bytes)",
				    tool_name(path), KLABEL_MAX_BYTES);
				goto fail;
			}
			if ((q = realloc(buf, ncap)) == NULL) {
				tool_error("out of memory");
				goto fail;
			}
			buf = q;
			cap = ncap;
		}
		got = fread(buf + len, 1, cap - len, fp);
		len += got;
		if (got == 0)
			break;
	}
	if (ferror(fp)) {
		errno = EIO;
		tool_syserror("%s: read error", tool_name(path));
		goto fail;
	}
	tool_fclose_in(fp);
	fp = NULL;
	rc = klabel_parse(buf, len, lf, &line, msg, sizeof msg);
	free(buf);
	if (rc == -2) {
		tool_error("out of memory");
		return -1;
	}
	if (rc < 0) {
		tool_line_error(tool_name(path), line, "%s", msg);
		return -1;
	}
	return 0;
fail:
	if (fp != NULL)
		tool_fclose_in(fp);
	free(buf);
	return -1;
}

static int
load(take *tk, tool_in *in)
{
	int rc;

	for (;;) {
		if (tk->n == tk->cap) {
			long ncap = tk->cap ? tk->cap * 2 : 256;
			ksk_frame *q;

			if (tk->n >= max_frames) {
				tool_frame_error(tool_name(in->path), tk->n,
				    "more than %ld frames of %zu bytes; raise "
				    "--max-frames", max_frames, FRAME_BYTES);
				return -1;
			}
			if (ncap > max_frames)
				ncap = max_frames;
			if ((q = realloc(tk->f, (size_t)ncap * sizeof *q)) == NULL) {
				tool_error("out of memory");
				return -1;
			}
			tk->f = q;
			tk->cap = ncap;
		}
		rc = tool_in_next(in, &tk->f[tk->n]);
		if (rc < 0)
			return -1;
		if (rc == 0)
			return 0;
		tk->n++;
	}
}

static int
cmp_double(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;

	return x < y ? -1 : x > y;
}

/* A frame's time in µs: device clock, host clock where the device clock
 * did not move, else its position at the nominal rate. */
static void
frame_times(take *tk)
{
	int timed = (ksk_header_fields(tk->h) & KSK_F_TIME) != 0;
	long i;

	for (i = 0; i < tk->n; i++) {
		const ksk_frame *f = &tk->f[i];

		if (!timed)
			tk->t[i] = (double)i * tk->period;
		else if (i > 0 && f->device_us == tk->f[i - 1].device_us)
			tk->t[i] = tk->t[i - 1] + (double)(f->host_us - tk->f[i - 1].host_us);
		else
			tk->t[i] = (double)f->device_us;
	}
}

/* The nominal period: the header's rate, else the median time step. */
static int
find_period(take *tk, const char *name)
{
	double *d;
	long i, nd = 0;

	if (ksk_header_rate(tk->h) > 0) {
		tk->period = 1e6 / ksk_header_rate(tk->h);
		return 0;
	}
	if (!(ksk_header_fields(tk->h) & KSK_F_TIME)) {
		tool_header_error(name, "no frame times and no rate");
		return -1;
	}
	if ((d = malloc((size_t)(tk->n + 1) * sizeof *d)) == NULL) {
		tool_error("out of memory");
		return -1;
	}
	for (i = 1; i < tk->n; i++)
		if (tk->f[i].device_us > tk->f[i - 1].device_us)
			d[nd++] = (double)(tk->f[i].device_us - tk->f[i - 1].device_us);
		else if (tk->f[i].host_us > tk->f[i - 1].host_us)
			d[nd++] = (double)(tk->f[i].host_us - tk->f[i - 1].host_us);
	if (nd == 0) {
		free(d);
		tool_header_error(name, "no rate, and frame times do not move");
		return -1;
	}
	qsort(d, (size_t)nd, sizeof *d, cmp_double);
	tk->period = d[nd / 2];
	free(d);
	return 0;
}

/*
 * Contiguity, tracking and the floor of every frame.  A frame breaks from
 * the one before on a change of segment or a time step that is not in
 * (0, 1.5 periods].  The floor is world y = 0 in world space, else the
 * frame's floor plane when its confidence is above 0, else the nearest
 * earlier (or, at the start, later) confident plane.
 */
static int
prepare(take *tk, const params *pp, const char *name)
{
	int space = ksk_header_space(tk->h);
	int has_floor = (ksk_header_fields(tk->h) & KSK_F_FLOOR) != 0;
	long i, first = -1;

	if (space == KSK_SPACE_ROOT) {
		tool_header_error(name, "root-relative stream: no floor to detect contacts on");
		return -1;
	}
	if (space != KSK_SPACE_WORLD && !has_floor) {
		tool_header_error(name, "camera-space stream without floor planes (run kfloor)");
		return -1;
	}
	for (i = 0; i < tk->n; i++) {
		const ksk_frame *f = &tk->f[i];
		double dt = i > 0 ? tk->t[i] - tk->t[i - 1] : 0;

		tk->brk[i] = i == 0 || f->segment != tk->f[i - 1].segment ||
		    dt <= 0 || dt > 1.5 * tk->period;
		tk->ok[i] = f->view[pp->view].state == KSK_STATE_TRACKED;
		if (space == KSK_SPACE_WORLD) {
			tk->plane[i][0] = 0;
			tk->plane[i][1] = 1;
			tk->plane[i][2] = 0;
			tk->plane[i][3] = 0;
		} else if (f->view[pp->view].floor_conf > 0) {
			const float *p = f->view[pp->view].floor;
			double nn = sqrt((double)p[0] * p[0] + (double)p[1] * p[1] + (double)p[2] * p[2]);

			if (!(nn > 0) || !isfinite(nn) || !isfinite(p[3])) {
				tool_frame_error(name, i, "bad floor plane");
				return -1;
			}
			tk->plane[i][0] = p[0] / nn;
			tk->plane[i][1] = p[1] / nn;
			tk->plane[i][2] = p[2] / nn;
			tk->plane[i][3] = p[3] / nn;
			if (first < 0)
				first = i;
		} else if (first >= 0) {
			memcpy(tk->plane[i], tk->plane[i - 1], sizeof tk->plane[i]);
		} else {
			tk->plane[i][0] = NAN;
		}
	}
	if (space != KSK_SPACE_WORLD) {
		if (first < 0) {
			tool_header_error(name, "no frame has a floor plane with confidence above 0");
			return -1;
		}
		for (i = 0; i < first; i++)
			memcpy(tk->plane[i], tk->plane[first], sizeof tk->plane[i]);
	}
	return 0;
}

/* The P-th percentile of the finite values of HH at tracked frames. */
static double
percentile(const take *tk, const double *hh, double *tmp, double p)
{
	long i, n = 0;

	for (i = 0; i < tk->n; i++)
		if (tk->ok[i] && isfinite(hh[i]))
			tmp[n++] = hh[i];
	if (n == 0)
		return NAN;
	qsort(tmp, (size_t)n, sizeof *tmp, cmp_double);
	return tmp[(long)floor(p / 100 * (double)(n - 1) + 0.5)];
}

/* The K-th smallest of the N values V (reordered): Hoare's selection. */
static double
select_kth(double *v, long n, long k)
{
	long lo = 0, hi = n - 1;

	while (lo < hi) {
		double piv = v[(lo + hi) / 2];
		long i = lo, j = hi;

		while (i <= j) {
			while (v[i] < piv)
				i++;
			while (v[j] > piv)
				j--;
			if (i <= j) {
				double t = v[i];

				v[i] = v[j];
				v[j] = t;
				i++;
				j--;
			}
		}
		if (k <= j)
			hi = j;
		else if (k >= i)
			lo = i;
		else
			break;
	}
	return v[k];
}

/*
 * Heights of JOINT above the floor, less its resting height: REST when
 * it is a number, else the P-th percentile of the joint's own heights
 * within REST_WIN ms either side of each frame, so that a foot that
 * rests higher for a while (a mocap floor that is not level, a marker
 * that slipped) is still at rest there.  TMP holds n + 1 doubles.
 */
static void
heights(take *tk, const params *pp, int joint, double rest, double *hh, double *tmp)
{
	long i, w = (long)floor(pp->rest_win * 1000 / tk->period + 0.5);

	for (i = 0; i < tk->n; i++) {
		const double *pl = tk->plane[i];
		const float *p = tk->f[i].view[pp->view].joint[joint];

		hh[i] = pl[0] * p[0] + pl[1] * p[1] + pl[2] * p[2] + pl[3];
		if (!tk->ok[i] || !isfinite(hh[i]))
			hh[i] = NAN;
	}
	if (!isnan(rest)) {
		for (i = 0; i < tk->n; i++)
			hh[i] -= rest;
		return;
	}
	{
		double *loc = tmp, *win = NULL;
		long m;

		/* One rest for the take without a window (or the memory for
		 * one). */
		if (pp->rest_win <= 0 || w < 1 || 2 * w + 1 >= tk->n ||
		    (win = malloc((size_t)(2 * w + 2) * sizeof *win)) == NULL) {
			double r = percentile(tk, hh, tmp, pp->rest_pct);

			for (i = 0; i < tk->n; i++)
				hh[i] -= r;
			return;
		}
		for (i = 0; i < tk->n; i++) {
			long a = i - w < 0 ? 0 : i - w, b = i + w >= tk->n ? tk->n - 1 : i + w, k;

			loc[i] = NAN;
			if (isnan(hh[i]))
				continue;
			for (m = 0, k = a; k <= b; k++)
				if (!isnan(hh[k]))
					win[m++] = hh[k];
			loc[i] = select_kth(win, m, (long)floor(pp->rest_pct / 100 * (double)(m - 1) + 0.5));
		}
		free(win);
		for (i = 0; i < tk->n; i++)
			hh[i] -= loc[i];
	}
}

/* Horizontal speed of JOINT in m/s: the central difference over SPAN
 * frames each side (fewer where a contiguous run ends); NaN where
 * untracked.  Where a frame period is longer than 1.5 times --speed-span
 * (5 Hz), the central difference would span most of a swing: the slower
 * of the backward and the forward difference is taken instead, since a
 * foot that lands or lifts rests on one side of its frame (the faster,
 * with SWING, for the speed of the swings). */
static void
speeds(take *tk, const params *pp, int joint, int swing, double *vv)
{
	long i, span = (long)floor(pp->span * 1000 / tk->period + 0.5);
	int view = pp->view;

	if (span < 1)
		span = 1;
	for (i = 0; i < tk->n; i++) {
		long a = i, b = i;
		double d[3], dn;
		int k;

		vv[i] = NAN;
		if (!tk->ok[i])
			continue;
		while (a > 0 && i - a < span && !tk->brk[a] && tk->ok[a - 1])
			a--;
		while (b + 1 < tk->n && b - i < span && !tk->brk[b + 1] && tk->ok[b + 1])
			b++;
		if (a == b)
			continue;
		{
			long e[3][2] = { { a, b }, { a, i }, { i, b } };
			int side, sparse = tk->period > 1.5 * pp->span * 1000;

			for (side = sparse; side < (sparse ? 3 : 1); side++) {
				long x = e[side][0], y = e[side][1];
				double sp;

				if (x == y)
					continue;
				for (k = 0; k < 3; k++)
					d[k] = (double)tk->f[y].view[view].joint[joint][k] -
					    tk->f[x].view[view].joint[joint][k];
				dn = d[0] * tk->plane[i][0] + d[1] * tk->plane[i][1] + d[2] * tk->plane[i][2];
				for (k = 0; k < 3; k++)
					d[k] -= dn * tk->plane[i][k];
				/* mm/µs * 1000 = m/s */
				sp = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) * 1000 / (tk->t[y] - tk->t[x]);
				if (isnan(vv[i]) || (swing ? sp > vv[i] : sp < vv[i]))
					vv[i] = sp;
			}
		}
	}
}

/*
 * The thresholds, adapted to the take's gait: GAIT is the 95th
 * percentile of the faster foot's speed (m/s), the speed of its swings.
 * A fast gait rolls onto the toes while the ankle already moves at a
 * quarter of that speed and has risen about 30 mm per m/s (at most
 * 100 mm), and lands at a tenth of it; the options are the floors, and
 * a slow take (the simulator's steps, 1.1 m/s) keeps them as they are.
 * --fixed keeps the options whatever the gait.
 */
static void
adapt(const params *pp, double gait, struct thresholds *th)
{
	th->h_on = pp->h_on;
	th->h_off = pp->h_off;
	th->v_on = pp->v_on;
	th->v_off = pp->v_off;
	th->gait = gait;
	if (pp->fixed || !isfinite(gait))
		return;
	th->v_on = fmax(th->v_on, 0.10 * gait);
	th->v_off = fmax(th->v_off, 0.25 * gait);
	th->h_off = fmax(th->h_off, fmin(100, 30 * gait));
}

/*
 * Hysteresis over each contiguous run of known frames, in both
 * directions: a frame is in contact when it lies in a stretch of frames
 * inside the 'off' thresholds that holds at least one frame inside the
 * 'on' thresholds.  Both the heel strike (before the foot is slow) and
 * the roll onto the toes (after it starts to move) stay in the stance,
 * and noise around one threshold cannot flicker.  OUT gets 1, 0 or -1
 * (unknown) per frame.
 */
static void
hysteresis(const take *tk, const double *hh, const double *vv, const struct thresholds *th,
    int8_t *out)
{
	long s = 0, i;

	while (s < tk->n) {
		long e;
		int core = 0;

		if (isnan(vv[s]) || isnan(hh[s])) {
			out[s++] = KSK_CONTACT_UNKNOWN;
			continue;
		}
		if (!(hh[s] <= th->h_off && vv[s] <= th->v_off)) {
			out[s++] = 0;
			continue;
		}
		for (e = s; e < tk->n && (e == s || !tk->brk[e]) && !isnan(vv[e]) && !isnan(hh[e]) &&
		    hh[e] <= th->h_off && vv[e] <= th->v_off; e++)
			core |= hh[e] < th->h_on && vv[e] < th->v_on;
		for (i = s; i < e; i++)
			out[i] = (int8_t)core;
		s = e;
	}
}

/*
 * Detects the contacts of one foot (label FOOT) from its joints J[0..NJ)
 * (the foot joint, then a heel or toe where the stream has them): a
 * foot is down when any of its joints is.  Short runs are then merged
 * into their neighbours.  HH, VV, TMP are scratch arrays of n + 1
 * doubles, LAB of n bytes; TH gets the thresholds of the foot joint.
 */
static void
detect(take *tk, const params *pp, int foot, const int *jt, int nj, double rest, double gait,
    double *hh, double *vv, double *tmp, int8_t *lab, struct thresholds *th)
{
	long i, m = (long)floor(pp->min_run * 1000 / tk->period + 0.5);
	int pass, q;

	if (m < 1)
		m = 1;
	for (q = 0; q < nj; q++) {
		struct thresholds t;

		heights(tk, pp, jt[q], q == 0 ? rest : NAN, hh, tmp);
		speeds(tk, pp, jt[q], 0, vv);
		adapt(pp, gait, &t);
		hysteresis(tk, hh, vv, &t, lab);
		if (q == 0)
			*th = t;
		for (i = 0; i < tk->n; i++) {
			int8_t *c = &tk->f[i].contact[foot];

			if (q == 0 || *c == KSK_CONTACT_UNKNOWN)
				*c = lab[i];
			else if (lab[i] == 1)
				*c = 1;
		}
	}
	/* Runs shorter than M frames between two runs of the other label
	 * take their neighbours' label; twice, since a flip can leave a new
	 * short run. */
	for (pass = 0; pass < 2; pass++) {
		long s = 0;

		while (s < tk->n) {
			long e = s;
			int8_t c = tk->f[s].contact[foot];

			while (e + 1 < tk->n && !tk->brk[e + 1] && tk->f[e + 1].contact[foot] == c)
				e++;
			if (c != KSK_CONTACT_UNKNOWN && e - s + 1 < m && s > 0 && !tk->brk[s] &&
			    e + 1 < tk->n && !tk->brk[e + 1] &&
			    tk->f[s - 1].contact[foot] == !c && tk->f[e + 1].contact[foot] == !c) {
				for (i = s; i <= e; i++)
					tk->f[i].contact[foot] = (int8_t)!c;
			}
			s = e + 1;
		}
	}
}

static int
auto_contacts(take *tk, const params *pp, const char *name, double rest_out[2],
    struct thresholds th[2], int njoints[2])
{
	static const char *const jn[2][3] = { { "l_foot", "l_heel", "l_toe" }, { "r_foot", "r_heel", "r_toe" } };
	double *hh = NULL, *vv = NULL, *tmp = NULL;
	int8_t *lab = NULL;
	double gait = NAN;
	int foot, status = -1;

	if (pp->view >= ksk_header_views(tk->h)) {
		tool_header_error(name, "no view %d (the stream has %d)", pp->view, ksk_header_views(tk->h));
		return -1;
	}
	for (foot = 0; foot < 2; foot++)
		if (ksk_header_find_joint(tk->h, jn[foot][0]) < 0) {
			tool_header_error(name, "no '%s' joint", jn[foot][0]);
			return -1;
		}
	if (tk->n == 0)
		return 0;
	tk->t = malloc((size_t)tk->n * sizeof *tk->t);
	tk->brk = malloc((size_t)tk->n);
	tk->ok = malloc((size_t)tk->n);
	tk->plane = malloc((size_t)tk->n * sizeof *tk->plane);
	hh = malloc((size_t)(tk->n + 1) * sizeof *hh);
	vv = malloc((size_t)(tk->n + 1) * sizeof *vv);
	tmp = malloc((size_t)(tk->n + 1) * sizeof *tmp);
	lab = malloc((size_t)tk->n);
	if (tk->t == NULL || tk->brk == NULL || tk->ok == NULL || tk->plane == NULL ||
	    hh == NULL || vv == NULL || tmp == NULL || lab == NULL) {
		tool_error("out of memory");
		goto out;
	}
	frame_times(tk);
	if (prepare(tk, pp, name) < 0)
		goto out;
	/* The gait's swing speed, shared by both feet (a foot that mostly
	 * stands would otherwise set its own thresholds too tight); at 5 Hz
	 * from the faster side of each frame, since a central difference
	 * there averages a swing with the stances around it. */
	for (foot = 0; foot < 2; foot++) {
		double v;

		speeds(tk, pp, ksk_header_find_joint(tk->h, jn[foot][0]), 1, vv);
		v = percentile(tk, vv, tmp, 95);
		if (isfinite(v) && !(v <= gait))
			gait = v;
	}
	for (foot = 0; foot < 2; foot++) {
		int jt[3], nj = 0, q;

		for (q = 0; q < 3; q++)
			if ((jt[nj] = ksk_header_find_joint(tk->h, jn[foot][q])) >= 0)
				nj++;
		njoints[foot] = nj;
		/* The recorded resting height: the given one, else the take's
		 * percentile (the detection itself rests on local ones). */
		rest_out[foot] = pp->rest[foot];
		if (isnan(rest_out[foot])) {
			heights(tk, pp, jt[0], 0, hh, tmp);
			rest_out[foot] = percentile(tk, hh, tmp, pp->rest_pct);
			if (isnan(rest_out[foot])) {
				tool_error("%s: no tracked frame in view %d", name, pp->view);
				goto out;
			}
		}
		detect(tk, pp, foot, jt, nj, pp->rest[foot], gait, hh, vv, tmp, lab, &th[foot]);
	}
	status = 0;
out:
	free(hh);
	free(vv);
	free(tmp);
	free(lab);
	return status;
}

/*
 * --auto-phase: the frames from the first to the last keyframe of the
 * label file are one cycle (their phases must be equal).  The cycle's
 * root-relative poses are the template; from each end of the labelled
 * cycle, the next cycle boundary is the frame, 0.7 to 1.3 cycle lengths
 * on, whose span matches the template (resampled to its length) with the
 * least mean squared joint distance.  Propagation stops at a break, when
 * the best match lies at a search window cut short by a break or the end,
 * or when it is worse than a quarter of the template's pose variance.
 * The partial cycles at both ends of the take (or of the run of tracked,
 * contiguous frames) are given the length of their neighbours.  Inside
 * each found cycle the keyframes keep their relative positions.
 */
typedef struct cycle {
	long s, e;		/* stream positions of the boundaries */
} cycle;

static double
pose_dist(const take *tk, int view, int nj, int root, long a, long b)
{
	const ksk_view *va = &tk->f[a].view[view], *vb = &tk->f[b].view[view];
	double sum = 0;
	int j, k;

	for (j = 0; j < nj; j++)
		for (k = 0; k < 3; k++) {
			double d = ((double)va->joint[j][k] - va->joint[root][k]) -
			    ((double)vb->joint[j][k] - vb->joint[root][k]);

			sum += d * d;
		}
	return sum / nj;
}

static long
find_pos(const take *tk, int64_t index)
{
	long i;

	for (i = 0; i < tk->n; i++)
		if (tk->f[i].index == index)
			return i;
	return -1;
}

/* Cost of matching the template [ts, te] onto the span [s, e] of the
 * stream (either direction: e may be before s). */
static double
match_cost(const take *tk, int view, int nj, int root, long ts, long te, long s, long e)
{
	long L = te - ts, i, step = L > 40 ? L / 40 : 1, cnt = 0;
	double sum = 0;

	for (i = 0; i <= L; i += step) {
		double u = (double)i / (double)L;
		long p = s + (long)floor(u * (double)(e - s) + 0.5);

		sum += pose_dist(tk, view, nj, root, ts + i, p);
		cnt++;
	}
	return sum / (double)cnt;
}

/* Whether frames A and B lie in one run of contiguous tracked frames:
 * RUN[i] counts the breaks and untracked frames up to frame i. */
static int
contiguous(const long *run, long a, long b)
{
	return run[a] == run[b];
}

static int
auto_phase(take *tk, const klabel_file *lf, int view, const char *lname, const char *name,
    long *ncycles)
{
	long ts, te, L, i, cap = 64, nc = 0, c, lo_clip = 0, hi_clip = -1;
	int nj = ksk_header_joints(tk->h), root = ksk_header_find_joint(tk->h, "torso");
	double var = 0, *mean;
	cycle *cy = NULL;
	unsigned char *brk;
	long *run;
	int status = -1;

	*ncycles = 0;
	if (lf->nkey < 2 || fabs(lf->key[0].phase - lf->key[lf->nkey - 1].phase) > 1e-9) {
		tool_error("%s: --auto-phase needs keyframes of one whole cycle (first and last phase equal)",
		    lname);
		return -1;
	}
	if (root < 0) {
		tool_header_error(name, "no 'torso' joint for --auto-phase");
		return -1;
	}
	ts = find_pos(tk, lf->key[0].frame);
	te = find_pos(tk, lf->key[lf->nkey - 1].frame);
	if (ts < 0 || te < 0 || te - ts < 4) {
		tool_error("%s: the labelled cycle (frames %lld-%lld) is not in '%s' or is too short",
		    lname, (long long)lf->key[0].frame, (long long)lf->key[lf->nkey - 1].frame, name);
		return -1;
	}
	L = te - ts;
	brk = malloc((size_t)tk->n);
	run = malloc((size_t)tk->n * sizeof *run);
	mean = calloc((size_t)nj * 3, sizeof *mean);
	cy = malloc((size_t)cap * sizeof *cy);
	if (brk == NULL || run == NULL || mean == NULL || cy == NULL) {
		tool_error("out of memory");
		goto out;
	}
	for (i = 0; i < tk->n; i++) {
		double dt = i > 0 ? (double)(tk->f[i].device_us - tk->f[i - 1].device_us) : 0;
		int timed = (ksk_header_fields(tk->h) & KSK_F_TIME) != 0;

		brk[i] = i == 0 || tk->f[i].segment != tk->f[i - 1].segment ||
		    (timed && dt != 0 && (dt < 0 || dt > 1.5 * tk->period));
		run[i] = (i > 0 ? run[i - 1] : 0) +
		    (i > 0 && (brk[i] || tk->f[i].view[view].state != KSK_STATE_TRACKED));
	}
	if (!contiguous(run, ts, te)) {
		tool_error("%s: the labelled cycle spans a gap or untracked frames", lname);
		goto out;
	}
	for (i = ts; i <= te; i++)
		for (int j = 0; j < nj; j++)
			for (int k = 0; k < 3; k++)
				mean[j * 3 + k] += (double)tk->f[i].view[view].joint[j][k] -
				    tk->f[i].view[view].joint[root][k];
	for (i = 0; i < nj * 3; i++)
		mean[i] /= (double)(L + 1);
	for (i = ts; i <= te; i++)
		for (int j = 0; j < nj; j++)
			for (int k = 0; k < 3; k++) {
				double d = (double)tk->f[i].view[view].joint[j][k] -
				    tk->f[i].view[view].joint[root][k] - mean[j * 3 + k];
				var += d * d;
			}
	var /= (double)(L + 1) * nj;
	cy[nc].s = ts;
	cy[nc].e = te;
	nc++;
	/* Forward, then backward. */
	for (int dir = 1; dir >= -1; dir -= 2) {
		long at = dir > 0 ? te : ts;

		for (;;) {
			long lo = at + dir * (long)ceil(0.7 * (double)L);
			long hi = at + dir * (long)floor(1.3 * (double)L);
			long best = -1, e, last = -1;
			double bc = INFINITY;
			int cut = 0;

			for (e = lo; dir > 0 ? e <= hi : e >= hi; e += dir) {
				double cost;

				if (e < 0 || e >= tk->n || !contiguous(run, at, e)) {
					cut = 1;
					break;
				}
				cost = dir > 0 ? match_cost(tk, view, nj, root, ts, te, at, e) :
				    match_cost(tk, view, nj, root, ts, te, e, at);
				last = e;
				if (cost < bc) {
					bc = cost;
					best = e;
				}
			}
			/* A best match at a window cut short by the end of the
			 * take or a break may lie beyond it: stop there. */
			if (best < 0 || (cut && best == last) || !(bc <= 0.25 * var))
				break;
			if (nc == cap) {
				cycle *q;

				cap *= 2;
				if ((q = realloc(cy, (size_t)cap * sizeof *cy)) == NULL) {
					tool_error("out of memory");
					goto out;
				}
				cy = q;
			}
			cy[nc].s = dir > 0 ? at : best;
			cy[nc].e = dir > 0 ? best : at;
			nc++;
			at = best;
		}
	}
	*ncycles = nc;
	/* The partial cycles before the first and after the last found one,
	 * as long as their neighbours, clipped to the contiguous block. */
	{
		long first = 0, lastc = 0, bs = ts, be = te;

		for (c = 1; c < nc; c++) {
			if (cy[c].s < cy[first].s)
				first = c;
			if (cy[c].e > cy[lastc].e)
				lastc = c;
		}
		while (bs > 0 && !brk[bs] && tk->f[bs - 1].view[view].state == KSK_STATE_TRACKED)
			bs--;
		while (be + 1 < tk->n && !brk[be + 1] && tk->f[be + 1].view[view].state == KSK_STATE_TRACKED)
			be++;
		if (nc + 2 > cap) {
			cycle *q = realloc(cy, (size_t)(nc + 2) * sizeof *cy);

			if (q == NULL) {
				tool_error("out of memory");
				goto out;
			}
			cy = q;
		}
		cy[nc].s = cy[first].s - (cy[first].e - cy[first].s);
		cy[nc].e = cy[first].s;
		cy[nc + 1].s = cy[lastc].e;
		cy[nc + 1].e = cy[lastc].e + (cy[lastc].e - cy[lastc].s);
		nc += 2;
		lo_clip = bs;
		hi_clip = be;
	}
	/* Phase inside each cycle: the keyframes at their relative places. */
	for (c = 0; c < nc; c++) {
		long s = cy[c].s, e = cy[c].e;

		for (i = s < lo_clip ? lo_clip : s; i <= e && i <= hi_clip; i++) {
			double u = (double)(i - s) / (double)(e - s);
			double frac = u * (double)L, ph;
			size_t k = 0, hi = lf->nkey - 1;

			/* Interpolate at the fractional template position: K is
			 * the last keyframe at or before it (binary search). */
			while (hi - k > 1) {
				size_t mid = k + (hi - k) / 2;

				if ((double)(lf->key[mid].frame - lf->key[0].frame) <= frac)
					k = mid;
				else
					hi = mid;
			}
			if (k + 1 < lf->nkey) {
				double a = (double)(lf->key[k].frame - lf->key[0].frame);
				double b = (double)(lf->key[k + 1].frame - lf->key[0].frame);
				double step = lf->key[k + 1].phase - lf->key[k].phase;

				if (step <= 0)
					step += TWO_PI;
				ph = lf->key[k].phase + step * (frac - a) / (b - a);
			} else {
				ph = lf->key[lf->nkey - 1].phase;
			}
			ph = fmod(ph, TWO_PI);
			if ((float)ph >= (float)TWO_PI || ph < 0)
				ph = 0;
			tk->f[i].phase = (float)ph;
		}
	}
	status = 0;
out:
	free(brk);
	free(run);
	free(mean);
	free(cy);
	return status;
}

typedef struct reflabel {
	int64_t index;
	int8_t contact[2];
} reflabel;

static int
cmp_ref(const void *a, const void *b)
{
	const reflabel *x = a, *y = b;

	return x->index < y->index ? -1 : x->index > y->index;
}

/* Compares the contacts of TK with REF's, matching frames by index. */
static int
compare(const take *tk, const char *refpath)
{
	tool_in in;
	reflabel *rl = NULL;
	long n = 0, cap = 0, i;
	ksk_frame f;
	score sc[2];
	int rc, foot;
	static const char *const fname[2] = { "left", "right" };

	if (tool_in_open(&in, refpath, KSK_KIND_SKELETON) < 0)
		return -1;
	if (!(ksk_header_fields(in.h) & KSK_F_LABELS)) {
		tool_header_error(tool_name(refpath), "no labels to compare with");
		tool_in_close(&in);
		return -1;
	}
	while ((rc = tool_in_next(&in, &f)) > 0) {
		if (n == cap) {
			long ncap = cap ? cap * 2 : 1024;
			reflabel *q;

			if (n >= MAX_FRAMES * 4) {
				tool_frame_error(tool_name(refpath), n, "too many frames");
				rc = -1;
				break;
			}
			if ((q = realloc(rl, (size_t)ncap * sizeof *q)) == NULL) {
				tool_error("out of memory");
				rc = -1;
				break;
			}
			rl = q;
			cap = ncap;
		}
		rl[n].index = f.index;
		rl[n].contact[0] = f.contact[0];
		rl[n].contact[1] = f.contact[1];
		n++;
	}
	tool_in_close(&in);
	if (rc < 0) {
		free(rl);
		return -1;
	}
	if (n > 0)
		qsort(rl, (size_t)n, sizeof *rl, cmp_ref);
	memset(sc, 0, sizeof sc);
	for (i = 0; i < tk->n; i++) {
		reflabel key, *r;

		key.index = tk->f[i].index;
		r = n > 0 ? bsearch(&key, rl, (size_t)n, sizeof *rl, cmp_ref) : NULL;
		if (r == NULL)
			continue;
		for (foot = 0; foot < 2; foot++) {
			int p = tk->f[i].contact[foot], t = r->contact[foot];

			if (p == KSK_CONTACT_UNKNOWN || t == KSK_CONTACT_UNKNOWN)
				continue;
			if (p && t)
				sc[foot].tp++;
			else if (p)
				sc[foot].fp++;
			else if (t)
				sc[foot].fn++;
			else
				sc[foot].tn++;
		}
	}
	free(rl);
	for (foot = 0; foot < 2; foot++) {
		const score *s = &sc[foot];
		long tot = s->tp + s->fp + s->fn + s->tn;
		double prec = s->tp + s->fp ? (double)s->tp / (double)(s->tp + s->fp) : 1;
		double rec = s->tp + s->fn ? (double)s->tp / (double)(s->tp + s->fn) : 1;
		double f1 = prec + rec > 0 ? 2 * prec * rec / (prec + rec) : 0;

		if (tot == 0) {
			tool_error("%s foot: no frame with known contacts matches '%s'", fname[foot],
			    tool_name(refpath));
			continue;
		}
		tool_error("%s foot: f1 %.3f precision %.3f recall %.3f accuracy %.3f (%ld frames)",
		    fname[foot], f1, prec, rec, (double)(s->tp + s->tn) / (double)tot, tot);
	}
	return 0;
}

static void
apply_file(take *tk, const klabel_file *lf)
{
	long i;
	int foot;

	for (i = 0; i < tk->n; i++) {
		ksk_frame *f = &tk->f[i];
		int in = klabel_in_range(lf, f->index);

		for (foot = 0; foot < 2; foot++)
			if (lf->has_foot[foot])
				f->contact[foot] = !in ? KSK_CONTACT_UNKNOWN :
				    klabel_in_contact(lf, foot, f->index) ? KSK_CONTACT_YES : KSK_CONTACT_NO;
		if (lf->nkey > 0) {
			double ph = in ? klabel_phase(lf, f->index) : NAN;

			if (!isnan(ph) && (float)ph >= (float)TWO_PI)
				ph = 0;
			f->phase = (float)ph;
		}
	}
}

static double
opt_num(const char *name, double min, double max)
{
	return opt_double(name, optarg, min, max);
}

int
main(int argc, char *argv[])
{
	enum { O_HON = 256, O_HOFF, O_VON, O_VOFF, O_MINRUN, O_REST, O_SPAN, O_RWIN, O_FIXED, O_MAXF };
	static const struct option longopts[] = {
		{ "labels",     required_argument, NULL, 'l' },
		{ "auto-phase", no_argument,       NULL, 'p' },
		{ "auto",       no_argument,       NULL, 'a' },
		{ "view",       required_argument, NULL, 'v' },
		{ "height-on",  required_argument, NULL, O_HON },
		{ "height-off", required_argument, NULL, O_HOFF },
		{ "speed-on",   required_argument, NULL, O_VON },
		{ "speed-off",  required_argument, NULL, O_VOFF },
		{ "min-run",    required_argument, NULL, O_MINRUN },
		{ "speed-span", required_argument, NULL, O_SPAN },
		{ "rest",       required_argument, NULL, O_REST },
		{ "rest-window", required_argument, NULL, O_RWIN },
		{ "fixed",      no_argument,       NULL, O_FIXED },
		{ "compare",    required_argument, NULL, 'c' },
		{ "output",     required_argument, NULL, 'o' },
		{ "force",      no_argument,       NULL, 'f' },
		{ "max-frames", required_argument, NULL, O_MAXF },
		{ "help",       no_argument,       NULL, 'h' },
		{ "version",    no_argument,       NULL, 'V' },
		{ NULL, 0, NULL, 0 }
	};
	params pp;
	take tk;
	tool_in in;
	tool_out *o = NULL;
	ksk_writer *w = NULL;
	ksk_header *h = NULL;
	klabel_file lf;
	const char *path = "-", *outpath = "-", *lpath = NULL, *refpath = NULL;
	int c, force = 0, autoc = 0, autoph = 0, status = EXIT_DATA, in_open = 0;
	double rest_used[2] = { NAN, NAN };
	struct thresholds th[2] = { { 0, 0, 0, 0, NAN }, { 0, 0, 0, 0, NAN } };
	int njoints[2] = { 1, 1 };
	long ncycles = 0, i;
	char buf[256];

	tool_init(argc, argv);
	memset(&tk, 0, sizeof tk);
	memset(&lf, 0, sizeof lf);
	pp.h_on = 30;
	pp.h_off = 50;
	pp.v_on = 0.3;
	pp.v_off = 0.5;
	pp.min_run = 100;
	pp.span = 33.3;
	pp.rest_win = 1000;
	pp.fixed = 0;
	pp.rest[0] = pp.rest[1] = NAN;
	pp.rest_pct = 5;
	pp.view = 0;
	while ((c = getopt_long(argc, argv, "l:pav:c:o:fhV", longopts, NULL)) != -1) {
		switch (c) {
		case 'l': lpath = optarg; break;
		case 'p': autoph = 1; break;
		case 'a': autoc = 1; break;
		case 'v': pp.view = (int)opt_long("view", optarg, 0, KSK_MAX_VIEWS - 1); break;
		case O_HON: pp.h_on = opt_num("height-on", -1000, 1000); break;
		case O_HOFF: pp.h_off = opt_num("height-off", -1000, 1000); break;
		case O_VON: pp.v_on = opt_num("speed-on", 0, 100); break;
		case O_VOFF: pp.v_off = opt_num("speed-off", 0, 100); break;
		case O_MINRUN: pp.min_run = opt_num("min-run", 0, 1e6); break;
		case O_SPAN: pp.span = opt_num("speed-span", 0, 1e6); break;
		case O_REST: pp.rest[0] = pp.rest[1] = opt_num("rest", -1000, 1000); break;
		case O_RWIN: pp.rest_win = opt_num("rest-window", 0, 1e7); break;
		case O_FIXED: pp.fixed = 1; break;
		case 'c': refpath = optarg; break;
		case 'o': outpath = optarg; break;
		case 'f': force = 1; break;
		case O_MAXF: max_frames = opt_long("max-frames", optarg, 1, MAX_FRAMES); break;
		case 'h': usage(stdout, EXIT_SUCCESS); break;
		case 'V': print_version(); return EXIT_SUCCESS;
		default:  usage(stderr, EXIT_USAGE); break;
		}
	}
	argc -= optind;
	argv += optind;
	if (argc > 1)
		usage(stderr, EXIT_USAGE);
	if (argc == 1)
		path = argv[0];
	if (lpath == NULL && !autoc) {
		tool_error("nothing to do: give --labels FILE or --auto");
		return EXIT_USAGE;
	}
	if (autoph && lpath == NULL) {
		tool_error("--auto-phase needs --labels FILE");
		return EXIT_USAGE;
	}
	if (pp.h_off < pp.h_on || pp.v_off < pp.v_on) {
		tool_error("the 'off' thresholds must not be below the 'on' ones");
		return EXIT_USAGE;
	}
	if (lpath != NULL && ((strcmp(lpath, "-") == 0 && strcmp(path, "-") == 0) ||
	    (refpath != NULL && strcmp(lpath, "-") == 0 && strcmp(refpath, "-") == 0))) {
		tool_error("only one input can be standard input");
		return EXIT_USAGE;
	}
	if (refpath != NULL && strcmp(refpath, "-") == 0 && strcmp(path, "-") == 0) {
		tool_error("only one input can be standard input");
		return EXIT_USAGE;
	}

	if ((o = tool_out_open(outpath, 1, force)) == NULL)
		return tool_out_refused() ? EXIT_USAGE : EXIT_DATA;
	if (lpath != NULL && read_labels(lpath, &lf) < 0)
		goto out;
	if (tool_in_open(&in, path, KSK_KIND_SKELETON) < 0)
		goto out;
	in_open = 1;
	tk.h = in.h;
	if (load(&tk, &in) < 0)
		goto out;
	if ((autoc || autoph) && tk.n > 0 && find_period(&tk, tool_name(path)) < 0)
		goto out;
	if (autoc && auto_contacts(&tk, &pp, tool_name(path), rest_used, th, njoints) < 0)
		goto out;
	if (lpath != NULL)
		apply_file(&tk, &lf);
	if (autoph && auto_phase(&tk, &lf, pp.view, tool_name(lpath), tool_name(path), &ncycles) < 0)
		goto out;

	if ((h = ksk_header_dup(in.h)) == NULL ||
	    ksk_header_set_fields(h, ksk_header_fields(in.h) | KSK_F_LABELS) != KSK_OK) {
		tool_error("out of memory");
		goto out;
	}
	if (autoc) {
		snprintf(buf, sizeof buf, "view %d height-on %g height-off %g speed-on %g speed-off %g "
		    "speed-span %g min-run %g rest %.1f %.1f rest-window %g%s", pp.view, pp.h_on, pp.h_off, pp.v_on,
		    pp.v_off, pp.span, pp.min_run, rest_used[0], rest_used[1], pp.rest_win,
		    pp.fixed ? " fixed" : "");
		if (ksk_header_set_meta(h, "label.auto", buf) != KSK_OK) {
			tool_error("out of memory");
			goto out;
		}
		/* The thresholds the take's own motion set, per foot. */
		snprintf(buf, sizeof buf, "gait %.2f left %.1f %.1f %.3f %.3f joints %d right %.1f %.1f %.3f %.3f joints %d",
		    th[0].gait, th[0].h_on, th[0].h_off, th[0].v_on, th[0].v_off, njoints[0],
		    th[1].h_on, th[1].h_off, th[1].v_on, th[1].v_off, njoints[1]);
		if (ksk_header_set_meta(h, "label.thresholds", buf) != KSK_OK) {
			tool_error("out of memory");
			goto out;
		}
	}
	if (lpath != NULL) {
		if (ksk_header_set_meta(h, "label.file", tool_name(lpath)) != KSK_OK) {
			tool_error("out of memory");
			goto out;
		}
	}
	if (autoph) {
		snprintf(buf, sizeof buf, "%ld", ncycles);
		if (ksk_header_set_meta(h, "label.cycles", buf) != KSK_OK) {
			tool_error("out of memory");
			goto out;
		}
	}
	if (refpath != NULL && compare(&tk, refpath) < 0)
		goto out;
	if ((w = tool_writer_open(o, h, 0)) == NULL) {
		tool_out_discard(o);	/* a failed open leaves O to us */
		o = NULL;
		goto out;
	}
	for (i = 0; i < tk.n; i++)
		if (tool_writer_put(w, o, &tk.f[i]) < 0) {
			tool_writer_discard(w, o);
			o = NULL;
			goto out;
		}
	if (tool_writer_finish(w, o) < 0) {
		o = NULL;
		goto out;
	}
	o = NULL;
	status = EXIT_SUCCESS;
out:
	if (o != NULL)
		tool_out_discard(o);
	if (h != NULL)
		ksk_header_free(h);
	if (in_open)
		tool_in_close(&in);
	klabel_file_free(&lf);
	free(tk.f);
	free(tk.t);
	free(tk.brk);
	free(tk.ok);
	free(tk.plane);
	return status;
}
