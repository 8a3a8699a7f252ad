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
#include "options.h"
#include "klabel.h"
#include "stats.h"
#include "take.h"
#include "spool-error.h"

#define MAX_FRAMES (1L << 21)
/* Bytes a frame costs the reader, which the --max-frames message names
 * (kept as it was when klabel held the frames in memory). */
#define FRAME_BYTES (sizeof(ksk_frame) + 64)
/* --max-frames: a small deflated stream cannot fill the disk with the
 * spooled take, nor memory with its per-frame series. */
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

/*
 * The take being labelled.  Its frames stay on disk (take.h); memory holds
 * only what the passes need at every frame: the labels made so far (the
 * input's until replaced) and, for --auto, the tracking, floor plane and
 * one joint's positions.
 */
typedef struct work {
	struct take tk;		/* frames, times, breaks, period */
	const ksk_header *h;
	long n;			/* frames */
	int8_t (*contact)[2];	/* [n] the labels written */
	float *phase;		/* [n] */
	long cap;		/* of contact and phase */
	/* --auto scratch, per frame */
	unsigned char *ok;	/* view tracked, floor known */
	double (*plane)[4];
	float (*pos)[3];	/* joint POSJOINT of the view, [n] */
	int posjoint;		/* -1: none read yet */
} work;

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

/* Grows the label arrays of WK to hold frame N.  Returns 0, -1 when out
 * of memory. */
static int
grow_labels(work *wk, long n)
{
	long ncap = wk->cap ? wk->cap * 2 : 1024;
	int8_t (*c)[2];
	float *p;

	if (n < wk->cap)
		return 0;
	if ((c = realloc(wk->contact, (size_t)ncap * sizeof *c)) == NULL)
		return -1;
	wk->contact = c;
	if ((p = realloc(wk->phase, (size_t)ncap * sizeof *p)) == NULL)
		return -1;
	wk->phase = p;
	wk->cap = ncap;
	return 0;
}

/* Reads the whole of IN into WK: the frames to disk, their labels to
 * memory.  Reports and returns -1 on failure. */
static int
load(work *wk, tool_in *in)
{
	static ksk_frame f;
	int rc;

	wk->h = in->h;
	wk->posjoint = -1;
	if (take_open(&wk->tk, in->h, (size_t)max_frames) < 0) {
		return spool_error(SPOOL_CREATE);
	}
	while ((rc = tool_in_next(in, &f)) > 0) {
		if (grow_labels(wk, wk->n) < 0) {
			tool_error("out of memory");
			return -1;
		}
		rc = take_add(&wk->tk, &f);
		if (rc == -1) {
			tool_frame_error(tool_name(in->path), wk->n,
			    "more than %ld frames of %zu bytes; raise "
			    "--max-frames", max_frames, FRAME_BYTES);
			return -1;
		}
		if (rc == -2) {
			return spool_error(SPOOL_WRITE);
		}
		if (rc < 0) {
			tool_error("out of memory");
			return -1;
		}
		wk->contact[wk->n][0] = f.contact[0];
		wk->contact[wk->n][1] = f.contact[1];
		wk->phase[wk->n] = f.phase;
		wk->n++;
	}
	return rc;
}

/* The nominal period and the breaks of the take (take.h: a step over 1.5
 * periods breaks).  Reports and returns -1 when there is no period. */
static int
find_period(work *wk, const char *name)
{
	int rc = take_finish(&wk->tk, 1.5);

	if (rc == -2)
		tool_error("out of memory");
	else if (rc < 0 && !wk->tk.timed)
		tool_header_error(name, "no frame times and no rate");
	else if (rc < 0)
		tool_header_error(name, "no rate, and frame times do not move");
	return rc < 0 ? -1 : 0;
}

/* Reads the positions of JOINT in VIEW at every frame into wk->pos,
 * unless they are there already.  Returns 0, or -1 after a message. */
static int
load_joint(work *wk, int view, int joint)
{
	static struct fbuf_frame fr;
	long i;

	if (wk->posjoint == joint)
		return 0;
	wk->posjoint = -1;
	for (i = 0; i < wk->n; i++) {
		if (take_read(&wk->tk, (size_t)i, &fr) < 0)
			return -1;
		memcpy(wk->pos[i], fr.pos[view] + 3 * joint, sizeof wk->pos[i]);
	}
	wk->posjoint = joint;
	return 0;
}

/*
 * Tracking and the floor of every frame (the breaks are the take's).  The
 * floor is world y = 0 in world space, else the frame's floor plane when
 * its confidence is above 0, else the nearest earlier (or, at the start,
 * later) confident plane.
 */
static int
prepare(work *wk, const params *pp, const char *name)
{
	static struct fbuf_frame fr;
	int space = ksk_header_space(wk->h);
	int has_floor = (ksk_header_fields(wk->h) & KSK_F_FLOOR) != 0;
	long i, first = -1;

	if (space == KSK_SPACE_ROOT) {
		tool_header_error(name, "root-relative stream: no floor to detect contacts on");
		return -1;
	}
	if (space != KSK_SPACE_WORLD && !has_floor) {
		tool_header_error(name, "camera-space stream without floor planes (run kfloor)");
		return -1;
	}
	for (i = 0; i < wk->n; i++) {
		const struct fbuf_view *v = &fr.view[pp->view];

		if (take_read(&wk->tk, (size_t)i, &fr) < 0)
			return -1;
		wk->ok[i] = v->state == KSK_STATE_TRACKED;
		if (space == KSK_SPACE_WORLD) {
			wk->plane[i][0] = 0;
			wk->plane[i][1] = 1;
			wk->plane[i][2] = 0;
			wk->plane[i][3] = 0;
		} else if (v->floor_conf > 0) {
			const float *p = v->floor;
			double nn = sqrt((double)p[0] * p[0] + (double)p[1] * p[1] + (double)p[2] * p[2]);

			if (!(nn > 0) || !isfinite(nn) || !isfinite(p[3])) {
				tool_frame_error(name, i, "bad floor plane");
				return -1;
			}
			wk->plane[i][0] = p[0] / nn;
			wk->plane[i][1] = p[1] / nn;
			wk->plane[i][2] = p[2] / nn;
			wk->plane[i][3] = p[3] / nn;
			if (first < 0)
				first = i;
		} else if (first >= 0) {
			memcpy(wk->plane[i], wk->plane[i - 1], sizeof wk->plane[i]);
		} else {
			wk->plane[i][0] = NAN;
		}
	}
	if (space != KSK_SPACE_WORLD) {
		if (first < 0) {
			tool_header_error(name, "no frame has a floor plane with confidence above 0");
			return -1;
		}
		for (i = 0; i < first; i++)
			memcpy(wk->plane[i], wk->plane[first], sizeof wk->plane[i]);
	}
	return 0;
}

/* The P-th percentile of the finite values of HH at tracked frames. */
static double
percentile(const work *wk, const double *hh, double *tmp, double p)
{
	long i, n = 0;

	for (i = 0; i < wk->n; i++)
		if (wk->ok[i] && isfinite(hh[i]))
			tmp[n++] = hh[i];
	if (n == 0)
		return NAN;
	qsort(tmp, (size_t)n, sizeof *tmp, stats_cmp_double);
	return tmp[(long)floor(p / 100 * (double)(n - 1) + 0.5)];
}

/* Frames in SPAN ms at the take's period, at most N (a tiny period
 * cannot make a count that overflows or outruns the take). */
static long
frames_in(const work *wk, double span, long n)
{
	double f = floor(span * 1000 / wk->tk.period + 0.5);

	return !(f < (double)n) ? n : f < 0 ? 0 : (long)f;
}

/*
 * A multiset of the M sorted values SORTED (duplicates allowed), as
 * counts per slot in a Fenwick tree, so that adding, removing and the
 * K-th smallest cost O(log M) each: the local resting height of every
 * frame costs O(n log n) whatever the window, where selecting in each
 * window cost n (2w + 1), 2 * 10^10 for a crafted take of 200000 frames
 * at 50 kHz (tests/klabel-hostile.test).
 */
typedef struct multiset {
	const double *sorted;
	int32_t *cnt;		/* [m + 1], 1-based */
	long m, top;		/* top: the highest power of 2 <= m */
	long n;			/* values held */
} multiset;

/* The slot of V, which must be one of the sorted values: the first. */
static long
ms_slot(const multiset *ms, double v)
{
	long lo = 0, hi = ms->m - 1;

	while (lo < hi) {
		long mid = lo + (hi - lo) / 2;

		if (ms->sorted[mid] < v)
			lo = mid + 1;
		else
			hi = mid;
	}
	return lo;
}

static void
ms_add(multiset *ms, double v, int d)
{
	long i;

	for (i = ms_slot(ms, v) + 1; i <= ms->m; i += i & -i)
		ms->cnt[i] += d;
	ms->n += d;
}

/* The slot of the K-th smallest value held (0-based, K < n). */
static long
ms_kth(const multiset *ms, long k)
{
	long pos = 0, step;

	for (step = ms->top; step > 0; step >>= 1)
		if (pos + step <= ms->m && ms->cnt[pos + step] <= k) {
			pos += step;
			k -= ms->cnt[pos];
		}
	return pos;
}

/*
 * Heights of the joint in wk->pos (load_joint()) above the floor, less
 * its resting height: REST when it is a number, else the P-th percentile
 * of the joint's own heights within REST_WIN ms either side of each
 * frame, so that a foot that rests higher for a while (a mocap floor that
 * is not level, a marker that slipped) is still at rest there.  TMP holds
 * n + 1 doubles.  Returns 0, or -1 after a message (out of memory).
 */
static int
heights(work *wk, const params *pp, double rest, double *hh, double *tmp)
{
	long i, w = frames_in(wk, pp->rest_win, wk->n);
	multiset ms;
	int32_t *at;
	long m = 0;

	for (i = 0; i < wk->n; i++) {
		const double *pl = wk->plane[i];
		const float *p = wk->pos[i];

		hh[i] = pl[0] * p[0] + pl[1] * p[1] + pl[2] * p[2] + pl[3];
		if (!wk->ok[i] || !isfinite(hh[i]))
			hh[i] = NAN;
	}
	if (!isnan(rest)) {
		for (i = 0; i < wk->n; i++)
			hh[i] -= rest;
		return 0;
	}
	/* One rest for the take without a window, or with one as long. */
	if (pp->rest_win <= 0 || w < 1 || 2 * w + 1 >= wk->n) {
		double r = percentile(wk, hh, tmp, pp->rest_pct);

		for (i = 0; i < wk->n; i++)
			hh[i] -= r;
		return 0;
	}
	/* TMP: the known heights, sorted; AT: the slot of each frame's
	 * rest. */
	for (i = 0; i < wk->n; i++)
		if (!isnan(hh[i]))
			tmp[m++] = hh[i];
	if (m == 0)
		return 0;	/* every height NaN already */
	qsort(tmp, (size_t)m, sizeof *tmp, stats_cmp_double);
	memset(&ms, 0, sizeof ms);
	ms.sorted = tmp;
	ms.m = m;
	for (ms.top = 1; ms.top * 2 <= m; ms.top *= 2)
		;
	ms.cnt = calloc((size_t)m + 1, sizeof *ms.cnt);
	at = malloc((size_t)wk->n * sizeof *at);
	if (ms.cnt == NULL || at == NULL) {
		free(ms.cnt);
		free(at);
		tool_error("out of memory");
		return -1;
	}
	/* The window [i - w, i + w], cut at the ends, slides one frame a
	 * step: the same k-th smallest of its known heights as selecting
	 * in it, and so the same rest. */
	for (i = 0; i <= w; i++)
		if (!isnan(hh[i]))
			ms_add(&ms, hh[i], 1);
	for (i = 0; i < wk->n; i++) {
		if (i > 0 && i + w < wk->n && !isnan(hh[i + w]))
			ms_add(&ms, hh[i + w], 1);
		if (i - w - 1 >= 0 && !isnan(hh[i - w - 1]))
			ms_add(&ms, hh[i - w - 1], -1);
		at[i] = -1;
		if (!isnan(hh[i]))
			at[i] = (int32_t)ms_kth(&ms, (long)floor(pp->rest_pct / 100 * (double)(ms.n - 1) + 0.5));
	}
	for (i = 0; i < wk->n; i++)
		if (at[i] >= 0)
			hh[i] -= tmp[at[i]];
	free(ms.cnt);
	free(at);
	return 0;
}

/* Horizontal speed in m/s of the joint in wk->pos (load_joint()): the
 * central difference over SPAN frames each side (fewer where a contiguous
 * run ends); NaN where untracked.  Where a frame period is longer than 1.5 times --speed-span
 * (5 Hz), the central difference would span most of a swing: the slower
 * of the backward and the forward difference is taken instead, since a
 * foot that lands or lifts rests on one side of its frame (the faster,
 * with SWING, for the speed of the swings). */
static void
speeds(work *wk, const params *pp, int swing, double *vv)
{
	long i, span = frames_in(wk, pp->span, wk->n), run = 0, end = -1;

	if (span < 1)
		span = 1;
	/* RUN and END, the first and the last frame of the run of contiguous
	 * tracked frames up to and from frame i: END is found again only once
	 * i passes it, so O(n) in all whatever the span. */
	for (i = 0; i < wk->n; i++) {
		long a, b;
		double d[3], dn;
		int k;

		if (i == 0 || wk->tk.brk[i] || !wk->ok[i - 1])
			run = i;
		if (i > end)
			for (end = i; end + 1 < wk->n && !wk->tk.brk[end + 1] && wk->ok[end + 1]; end++)
				;
		a = i - span > run ? i - span : run;
		b = i + span < end ? i + span : end;
		vv[i] = NAN;
		if (!wk->ok[i])
			continue;
		if (a == b)
			continue;
		{
			long e[3][2] = { { a, b }, { a, i }, { i, b } };
			int side, sparse = wk->tk.period > 1.5 * pp->span * 1000;

			for (side = sparse; side < (sparse ? 3 : 1); side++) {
				long x = e[side][0], y = e[side][1];
				double sp;

				if (x == y)
					continue;
				for (k = 0; k < 3; k++)
					d[k] = (double)wk->pos[y][k] - wk->pos[x][k];
				dn = d[0] * wk->plane[i][0] + d[1] * wk->plane[i][1] + d[2] * wk->plane[i][2];
				for (k = 0; k < 3; k++)
					d[k] -= dn * wk->plane[i][k];
				/* mm/µs * 1000 = m/s */
				sp = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) * 1000 / (wk->tk.t[y] - wk->tk.t[x]);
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
 *
 * That quarter is the ankle's speed at an instant, reached for about
 * ROLL_MS of the roll.  Where a frame period (PERIOD, µs) is longer, a
 * frame's speed is the mean over a whole period on its slower side
 * (speeds()), of which the roll fills at most ROLL_MS, so the raised
 * 'off' speed shrinks by ROLL_MS / PERIOD.  Unscaled, at 5 Hz a 4 m/s
 * gait (a take that runs) would pass a foot that moved 200 mm on its
 * slower side, one that had lifted early in the period: the PFNN take's
 * slow turning steps were counted as stances.  At 20 Hz and above
 * nothing changes.
 */
#define ROLL_MS 50.0

static void
adapt(const params *pp, double gait, double period, struct thresholds *th)
{
	th->h_on = pp->h_on;
	th->h_off = pp->h_off;
	th->v_on = pp->v_on;
	th->v_off = pp->v_off;
	th->gait = gait;
	if (pp->fixed || !isfinite(gait))
		return;
	th->v_on = fmax(th->v_on, 0.10 * gait);
	th->v_off = fmax(th->v_off, 0.25 * gait * fmin(1, ROLL_MS * 1000 / period));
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
hysteresis(const work *wk, const double *hh, const double *vv, const struct thresholds *th,
    int8_t *out)
{
	long s = 0, i;

	while (s < wk->n) {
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
		for (e = s; e < wk->n && (e == s || !wk->tk.brk[e]) && !isnan(vv[e]) && !isnan(hh[e]) &&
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
 * Returns 0, or -1 after a message (the take could not be read).
 */
static int
detect(work *wk, const params *pp, int foot, const int *jt, int nj, double rest, double gait,
    double *hh, double *vv, double *tmp, int8_t *lab, struct thresholds *th)
{
	long i, m = (long)floor(pp->min_run * 1000 / wk->tk.period + 0.5);
	int pass, q;

	if (m < 1)
		m = 1;
	for (q = 0; q < nj; q++) {
		struct thresholds t;

		if (load_joint(wk, pp->view, jt[q]) < 0)
			return -1;
		if (heights(wk, pp, q == 0 ? rest : NAN, hh, tmp) < 0)
			return -1;
		speeds(wk, pp, 0, vv);
		adapt(pp, gait, wk->tk.period, &t);
		hysteresis(wk, hh, vv, &t, lab);
		if (q == 0)
			*th = t;
		for (i = 0; i < wk->n; i++) {
			int8_t *c = &wk->contact[i][foot];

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

		while (s < wk->n) {
			long e = s;
			int8_t c = wk->contact[s][foot];

			while (e + 1 < wk->n && !wk->tk.brk[e + 1] && wk->contact[e + 1][foot] == c)
				e++;
			if (c != KSK_CONTACT_UNKNOWN && e - s + 1 < m && s > 0 && !wk->tk.brk[s] &&
			    e + 1 < wk->n && !wk->tk.brk[e + 1] &&
			    wk->contact[s - 1][foot] == !c && wk->contact[e + 1][foot] == !c) {
				for (i = s; i <= e; i++)
					wk->contact[i][foot] = (int8_t)!c;
			}
			s = e + 1;
		}
	}
	return 0;
}

static int
auto_contacts(work *wk, const params *pp, const char *name, double rest_out[2],
    struct thresholds th[2], int njoints[2])
{
	static const char *const jn[2][3] = { { "l_foot", "l_heel", "l_toe" }, { "r_foot", "r_heel", "r_toe" } };
	double *hh = NULL, *vv = NULL, *tmp = NULL;
	int8_t *lab = NULL;
	double gait = NAN;
	int foot, status = -1;

	if (pp->view >= ksk_header_views(wk->h)) {
		tool_header_error(name, "no view %d (the stream has %d)", pp->view, ksk_header_views(wk->h));
		return -1;
	}
	for (foot = 0; foot < 2; foot++)
		if (ksk_header_find_joint(wk->h, jn[foot][0]) < 0) {
			tool_header_error(name, "no '%s' joint", jn[foot][0]);
			return -1;
		}
	if (wk->n == 0)
		return 0;
	wk->ok = malloc((size_t)wk->n);
	wk->plane = malloc((size_t)wk->n * sizeof *wk->plane);
	wk->pos = malloc((size_t)wk->n * sizeof *wk->pos);
	hh = malloc((size_t)(wk->n + 1) * sizeof *hh);
	vv = malloc((size_t)(wk->n + 1) * sizeof *vv);
	tmp = malloc((size_t)(wk->n + 1) * sizeof *tmp);
	lab = malloc((size_t)wk->n);
	if (wk->ok == NULL || wk->plane == NULL || wk->pos == NULL ||
	    hh == NULL || vv == NULL || tmp == NULL || lab == NULL) {
		tool_error("out of memory");
		goto out;
	}
	if (prepare(wk, pp, name) < 0)
		goto out;
	/* The gait's swing speed, shared by both feet (a foot that mostly
	 * stands would otherwise set its own thresholds too tight); at 5 Hz
	 * from the faster side of each frame, since a central difference
	 * there averages a swing with the stances around it. */
	for (foot = 0; foot < 2; foot++) {
		double v;

		if (load_joint(wk, pp->view, ksk_header_find_joint(wk->h, jn[foot][0])) < 0)
			goto out;
		speeds(wk, pp, 1, vv);
		v = percentile(wk, vv, tmp, 95);
		if (isfinite(v) && !(v <= gait))
			gait = v;
	}
	for (foot = 0; foot < 2; foot++) {
		int jt[3], nj = 0, q;

		for (q = 0; q < 3; q++)
			if ((jt[nj] = ksk_header_find_joint(wk->h, jn[foot][q])) >= 0)
				nj++;
		njoints[foot] = nj;
		/* The recorded resting height: the given one, else the take's
		 * percentile (the detection itself rests on local ones). */
		rest_out[foot] = pp->rest[foot];
		if (isnan(rest_out[foot])) {
			if (load_joint(wk, pp->view, jt[0]) < 0)
				goto out;
			if (heights(wk, pp, 0, hh, tmp) < 0)
				goto out;
			rest_out[foot] = percentile(wk, hh, tmp, pp->rest_pct);
			if (isnan(rest_out[foot])) {
				tool_error("%s: no tracked frame in view %d", name, pp->view);
				goto out;
			}
		}
		if (detect(wk, pp, foot, jt, nj, pp->rest[foot], gait, hh, vv, tmp, lab, &th[foot]) < 0)
			goto out;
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
 *
 * Memory holds the template's poses and those of one search window (about
 * 2.3 cycle lengths of poses), not the take's.
 */
typedef struct cycle {
	long s, e;		/* stream positions of the boundaries */
} cycle;

/* The poses of frames first .. first+n-1 of one view: nj * 3 floats each. */
typedef struct poses {
	float *p;
	long first, n, cap;
} poses;

typedef struct phaser {
	work *wk;
	const klabel_file *lf;
	int view, nj, root;
	long ts, te, L;		/* the labelled cycle */
	unsigned char *trk;	/* [n] view tracked */
	long *run;		/* [n] breaks and untracked frames up to each */
	poses tpl, win;		/* the template's, the search window's */
	double var;		/* the template's pose variance */
	cycle *cy;
	long nc, cap;
} phaser;

static const float *
pose(const poses *ps, int nj, long i)
{
	return ps->p + (size_t)(i - ps->first) * (size_t)nj * 3;
}

/* Reads the poses of frames A .. B (A <= B) into PS.  Returns 0, or -1
 * after a message. */
static int
load_poses(phaser *ph, poses *ps, long a, long b)
{
	static struct fbuf_frame fr;
	size_t rec = (size_t)ph->nj * 3;
	long i;

	if (b - a + 1 > ps->cap) {
		float *q = realloc(ps->p, (size_t)(b - a + 1) * rec * sizeof *q);

		if (q == NULL) {
			tool_error("out of memory");
			return -1;
		}
		ps->p = q;
		ps->cap = b - a + 1;
	}
	for (i = a; i <= b; i++) {
		if (take_read(&ph->wk->tk, (size_t)i, &fr) < 0)
			return -1;
		memcpy(ps->p + (size_t)(i - a) * rec, fr.pos[ph->view], rec * sizeof(float));
	}
	ps->first = a;
	ps->n = b - a + 1;
	return 0;
}

/* Mean squared root-relative joint distance of two poses. */
static double
pose_dist(const float *va, const float *vb, int nj, int root)
{
	double sum = 0;
	int j, k;

	for (j = 0; j < nj; j++)
		for (k = 0; k < 3; k++) {
			double d = ((double)va[3 * j + k] - va[3 * root + k]) -
			    ((double)vb[3 * j + k] - vb[3 * root + k]);

			sum += d * d;
		}
	return sum / nj;
}

/* Cost of matching the template onto the span [s, e] of the stream, held
 * in the search window (either direction: e may be before s). */
static double
match_cost(const phaser *ph, long s, long e)
{
	long L = ph->L, i, step = L > 40 ? L / 40 : 1, cnt = 0;
	double sum = 0;

	for (i = 0; i <= L; i += step) {
		double u = (double)i / (double)L;
		long p = s + (long)floor(u * (double)(e - s) + 0.5);

		sum += pose_dist(pose(&ph->tpl, ph->nj, ph->ts + i), pose(&ph->win, ph->nj, p),
		    ph->nj, ph->root);
		cnt++;
	}
	return sum / (double)cnt;
}

/* Whether frames A and B lie in one run of contiguous tracked frames. */
static int
contiguous(const phaser *ph, long a, long b)
{
	return ph->run[a] == ph->run[b];
}

/* Checks the label file's cycle and finds it in the take: tracking, runs
 * and the positions ts, te.  Returns 0, or -1 after a message. */
static int
find_cycle(phaser *ph, const char *lname, const char *name)
{
	static struct fbuf_frame fr;
	const klabel_file *lf = ph->lf;
	work *wk = ph->wk;
	long i;

	if (lf->nkey < 2 || fabs(lf->key[0].phase - lf->key[lf->nkey - 1].phase) > 1e-9) {
		tool_error("%s: --auto-phase needs keyframes of one whole cycle (first and last phase equal)",
		    lname);
		return -1;
	}
	if (ph->root < 0) {
		tool_header_error(name, "no 'torso' joint for --auto-phase");
		return -1;
	}
	if ((ph->trk = malloc((size_t)wk->n + 1)) == NULL ||
	    (ph->run = malloc(((size_t)wk->n + 1) * sizeof *ph->run)) == NULL) {
		tool_error("out of memory");
		return -1;
	}
	/* The first frame of each keyframe's index, as the label file means. */
	ph->ts = ph->te = -1;
	for (i = 0; i < wk->n; i++) {
		if (take_read(&wk->tk, (size_t)i, &fr) < 0)
			return -1;
		if (ph->ts < 0 && fr.meta.index == lf->key[0].frame)
			ph->ts = i;
		if (ph->te < 0 && fr.meta.index == lf->key[lf->nkey - 1].frame)
			ph->te = i;
		ph->trk[i] = fr.view[ph->view].state == KSK_STATE_TRACKED;
		ph->run[i] = (i > 0 ? ph->run[i - 1] : 0) + (i > 0 && (wk->tk.brk[i] || !ph->trk[i]));
	}
	if (ph->ts < 0 || ph->te < 0 || ph->te - ph->ts < 4) {
		tool_error("%s: the labelled cycle (frames %lld-%lld) is not in '%s' or is too short",
		    lname, (long long)lf->key[0].frame, (long long)lf->key[lf->nkey - 1].frame, name);
		return -1;
	}
	ph->L = ph->te - ph->ts;
	if (!contiguous(ph, ph->ts, ph->te)) {
		tool_error("%s: the labelled cycle spans a gap or untracked frames", lname);
		return -1;
	}
	return 0;
}

/* The template: the labelled cycle's poses and their variance about
 * their mean.  Returns 0, or -1 after a message. */
static int
make_template(phaser *ph)
{
	int nj = ph->nj, root = ph->root, j, k;
	double *mean;
	long i, L = ph->L;

	if (load_poses(ph, &ph->tpl, ph->ts, ph->te) < 0)
		return -1;
	if ((mean = calloc((size_t)nj * 3, sizeof *mean)) == NULL) {
		tool_error("out of memory");
		return -1;
	}
	for (i = ph->ts; i <= ph->te; i++) {
		const float *p = pose(&ph->tpl, nj, i);

		for (j = 0; j < nj; j++)
			for (k = 0; k < 3; k++)
				mean[j * 3 + k] += (double)p[3 * j + k] - p[3 * root + k];
	}
	for (i = 0; i < nj * 3; i++)
		mean[i] /= (double)(L + 1);
	ph->var = 0;
	for (i = ph->ts; i <= ph->te; i++) {
		const float *p = pose(&ph->tpl, nj, i);

		for (j = 0; j < nj; j++)
			for (k = 0; k < 3; k++) {
				double d = (double)p[3 * j + k] - p[3 * root + k] - mean[j * 3 + k];

				ph->var += d * d;
			}
	}
	ph->var /= (double)(L + 1) * nj;
	free(mean);
	return 0;
}

/* Appends the cycle S .. E.  Returns 0, or -1 after a message. */
static int
add_cycle(phaser *ph, long s, long e)
{
	if (ph->nc == ph->cap) {
		long ncap = ph->cap ? ph->cap * 2 : 64;
		cycle *q = realloc(ph->cy, (size_t)ncap * sizeof *q);

		if (q == NULL) {
			tool_error("out of memory");
			return -1;
		}
		ph->cy = q;
		ph->cap = ncap;
	}
	ph->cy[ph->nc].s = s;
	ph->cy[ph->nc].e = e;
	ph->nc++;
	return 0;
}

/* Finds the cycles after the labelled one (DIR 1) or before it (DIR -1),
 * one boundary at a time.  Returns 0, or -1 after a message. */
static int
propagate(phaser *ph, int dir)
{
	long L = ph->L, n = ph->wk->n, at = dir > 0 ? ph->te : ph->ts;

	for (;;) {
		long lo = at + dir * (long)ceil(0.7 * (double)L);
		long hi = at + dir * (long)floor(1.3 * (double)L);
		long best = -1, e, last = -1;
		long wa = dir > 0 ? at : (hi < 0 ? 0 : hi), wb = dir > 0 ? (hi >= n ? n - 1 : hi) : at;
		double bc = INFINITY;
		int cut = 0;

		/* The frames any match from AT can reach. */
		if (load_poses(ph, &ph->win, wa, wb) < 0)
			return -1;
		for (e = lo; dir > 0 ? e <= hi : e >= hi; e += dir) {
			double cost;

			if (e < 0 || e >= n || !contiguous(ph, at, e)) {
				cut = 1;
				break;
			}
			cost = dir > 0 ? match_cost(ph, at, e) : match_cost(ph, e, at);
			last = e;
			if (cost < bc) {
				bc = cost;
				best = e;
			}
		}
		/* A best match at a window cut short by the end of the
		 * take or a break may lie beyond it: stop there. */
		if (best < 0 || (cut && best == last) || !(bc <= 0.25 * ph->var))
			return 0;
		if (add_cycle(ph, dir > 0 ? at : best, dir > 0 ? best : at) < 0)
			return -1;
		at = best;
	}
}

/* The phase of position U (0..1) of a cycle: the keyframes at their
 * relative places in the template. */
static float
cycle_phase(const klabel_file *lf, long L, double u)
{
	double frac = u * (double)L, ph;
	size_t k = 0, hi = lf->nkey - 1;

	/* Interpolate at the fractional template position: K is the last
	 * keyframe at or before it (binary search). */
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
	return (float)ph;
}

/* The partial cycles before the first and after the last found one, as
 * long as their neighbours, and the phase of every frame of the block of
 * contiguous tracked frames around the labelled cycle.  Returns 0, or -1
 * after a message. */
static int
assign_phase(phaser *ph)
{
	work *wk = ph->wk;
	long first = 0, lastc = 0, bs = ph->ts, be = ph->te, nc = ph->nc, c, i;

	for (c = 1; c < nc; c++) {
		if (ph->cy[c].s < ph->cy[first].s)
			first = c;
		if (ph->cy[c].e > ph->cy[lastc].e)
			lastc = c;
	}
	while (bs > 0 && !wk->tk.brk[bs] && ph->trk[bs - 1])
		bs--;
	while (be + 1 < wk->n && !wk->tk.brk[be + 1] && ph->trk[be + 1])
		be++;
	{
		cycle f = ph->cy[first], l = ph->cy[lastc];

		if (add_cycle(ph, f.s - (f.e - f.s), f.s) < 0 ||
		    add_cycle(ph, l.e, l.e + (l.e - l.s)) < 0)
			return -1;
	}
	for (c = 0; c < ph->nc; c++) {
		long s = ph->cy[c].s, e = ph->cy[c].e;

		for (i = s < bs ? bs : s; i <= e && i <= be; i++)
			wk->phase[i] = cycle_phase(ph->lf, ph->L, (double)(i - s) / (double)(e - s));
	}
	return 0;
}

static int
auto_phase(work *wk, const klabel_file *lf, int view, const char *lname, const char *name,
    long *ncycles)
{
	phaser ph;
	int status = -1;

	if (view >= ksk_header_views(wk->h)) {
		tool_header_error(name, "no view %d (the stream has %d)", view, ksk_header_views(wk->h));
		return -1;
	}
	memset(&ph, 0, sizeof ph);
	ph.wk = wk;
	ph.lf = lf;
	ph.view = view;
	ph.nj = ksk_header_joints(wk->h);
	ph.root = ksk_header_find_joint(wk->h, "torso");
	*ncycles = 0;
	if (find_cycle(&ph, lname, name) < 0 || make_template(&ph) < 0 ||
	    add_cycle(&ph, ph.ts, ph.te) < 0)
		goto out;
	/* Forward, then backward. */
	if (propagate(&ph, 1) < 0 || propagate(&ph, -1) < 0)
		goto out;
	*ncycles = ph.nc;
	if (assign_phase(&ph) < 0)
		goto out;
	status = 0;
out:
	free(ph.trk);
	free(ph.run);
	free(ph.tpl.p);
	free(ph.win.p);
	free(ph.cy);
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

/* Compares the contacts of WK with REF's, matching frames by index. */
static int
compare(work *wk, const char *refpath)
{
	static struct fbuf_frame fr;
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
	for (i = 0; i < wk->n; i++) {
		reflabel key, *r;

		if (take_read(&wk->tk, (size_t)i, &fr) < 0) {
			free(rl);
			return -1;
		}
		key.index = fr.meta.index;
		r = n > 0 ? bsearch(&key, rl, (size_t)n, sizeof *rl, cmp_ref) : NULL;
		if (r == NULL)
			continue;
		for (foot = 0; foot < 2; foot++) {
			int p = wk->contact[i][foot], t = r->contact[foot];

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

/* The labels of the label file LF at every frame it says something of.
 * Returns 0, or -1 after a message. */
static int
apply_file(work *wk, const klabel_file *lf)
{
	static struct fbuf_frame fr;
	long i;
	int foot;

	for (i = 0; i < wk->n; i++) {
		int64_t index;
		int in;

		if (take_read(&wk->tk, (size_t)i, &fr) < 0)
			return -1;
		index = fr.meta.index;
		in = klabel_in_range(lf, index);
		for (foot = 0; foot < 2; foot++)
			if (lf->has_foot[foot])
				wk->contact[i][foot] = !in ? KSK_CONTACT_UNKNOWN :
				    klabel_in_contact(lf, foot, index) ? KSK_CONTACT_YES : KSK_CONTACT_NO;
		if (lf->nkey > 0) {
			double ph = in ? klabel_phase(lf, index) : NAN;

			if (!isnan(ph) && (float)ph >= (float)TWO_PI)
				ph = 0;
			wk->phase[i] = (float)ph;
		}
	}
	return 0;
}

static double
opt_num(const char *name, double min, double max)
{
	return opt_double(name, optarg, min, max);
}

/* What the command line asks for. */
typedef struct options {
	params pp;
	const char *path, *outpath, *lpath, *refpath;
	int force, autoc, autoph;
} options;

/* What the labelling found, for the header. */
typedef struct findings {
	double rest_used[2];
	struct thresholds th[2];
	int njoints[2];
	long ncycles;
} findings;

/* Reads the command line into OP.  Returns 0, or EXIT_USAGE after a
 * message (--help, --version and bad options exit here). */
static int
parse_options(int argc, char *argv[], options *op)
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
		TOOL_LONGOPT_OUTPUT, TOOL_LONGOPT_FORCE,
		{ "max-frames", required_argument, NULL, O_MAXF },
		TOOL_LONGOPTS_END
	};
	params *pp = &op->pp;
	int c;

	memset(op, 0, sizeof *op);
	op->path = op->outpath = "-";
	pp->h_on = 30;
	pp->h_off = 50;
	pp->v_on = 0.3;
	pp->v_off = 0.5;
	pp->min_run = 100;
	pp->span = 33.3;
	pp->rest_win = 1000;
	pp->fixed = 0;
	pp->rest[0] = pp->rest[1] = NAN;
	pp->rest_pct = 5;
	pp->view = 0;
	while ((c = getopt_long(argc, argv, "l:pav:c:o:fhV", longopts, NULL)) != -1) {
		switch (c) {
		case 'l': op->lpath = optarg; break;
		case 'p': op->autoph = 1; break;
		case 'a': op->autoc = 1; break;
		case 'v': pp->view = (int)opt_long("view", optarg, 0, KSK_MAX_VIEWS - 1); break;
		case O_HON: pp->h_on = opt_num("height-on", -1000, 1000); break;
		case O_HOFF: pp->h_off = opt_num("height-off", -1000, 1000); break;
		case O_VON: pp->v_on = opt_num("speed-on", 0, 100); break;
		case O_VOFF: pp->v_off = opt_num("speed-off", 0, 100); break;
		case O_MINRUN: pp->min_run = opt_num("min-run", 0, 1e6); break;
		case O_SPAN: pp->span = opt_num("speed-span", 0, 1e6); break;
		case O_REST: pp->rest[0] = pp->rest[1] = opt_num("rest", -1000, 1000); break;
		case O_RWIN: pp->rest_win = opt_num("rest-window", 0, 1e7); break;
		case O_FIXED: pp->fixed = 1; break;
		case 'c': op->refpath = optarg; break;
		case O_MAXF: max_frames = opt_long("max-frames", optarg, 1, MAX_FRAMES); break;
		default: tool_std_option(c, &op->outpath, &op->force, usage); break;
		}
	}
	if (tool_operand(argc, argv, &op->path) < 0)
		usage(stderr, EXIT_USAGE);
	if (op->lpath == NULL && !op->autoc) {
		tool_error("nothing to do: give --labels FILE or --auto");
		return EXIT_USAGE;
	}
	if (op->autoph && op->lpath == NULL) {
		tool_error("--auto-phase needs --labels FILE");
		return EXIT_USAGE;
	}
	if (pp->h_off < pp->h_on || pp->v_off < pp->v_on) {
		tool_error("the 'off' thresholds must not be below the 'on' ones");
		return EXIT_USAGE;
	}
	if (op->lpath != NULL && ((strcmp(op->lpath, "-") == 0 && strcmp(op->path, "-") == 0) ||
	    (op->refpath != NULL && strcmp(op->lpath, "-") == 0 && strcmp(op->refpath, "-") == 0))) {
		tool_error("only one input can be standard input");
		return EXIT_USAGE;
	}
	if (op->refpath != NULL && strcmp(op->refpath, "-") == 0 && strcmp(op->path, "-") == 0) {
		tool_error("only one input can be standard input");
		return EXIT_USAGE;
	}
	return 0;
}

/* Labels the loaded take: contacts detected, then the label file's,
 * then its phase carried to the other cycles.  Returns 0, or -1 after a
 * message. */
static int
label_take(work *wk, const options *op, const klabel_file *lf, findings *fd)
{
	const char *name = tool_name(op->path);

	if ((op->autoc || op->autoph) && wk->n > 0 && find_period(wk, name) < 0)
		return -1;
	if (op->autoc && auto_contacts(wk, &op->pp, name, fd->rest_used, fd->th, fd->njoints) < 0)
		return -1;
	if (op->lpath != NULL && apply_file(wk, lf) < 0)
		return -1;
	if (op->autoph && auto_phase(wk, lf, op->pp.view, tool_name(op->lpath), name, &fd->ncycles) < 0)
		return -1;
	return 0;
}

/* The output header: IN's with labels, and the label.* keys that say how
 * they were made.  NULL after a message. */
static ksk_header *
out_header(const ksk_header *in, const options *op, const findings *fd)
{
	const params *pp = &op->pp;
	const struct thresholds *th = fd->th;
	ksk_header *h;
	char buf[256];
	int ok;

	if ((h = ksk_header_dup(in)) == NULL)
		goto nomem;
	ok = ksk_header_set_fields(h, ksk_header_fields(in) | KSK_F_LABELS) == KSK_OK;
	if (ok && op->autoc) {
		snprintf(buf, sizeof buf, "view %d height-on %g height-off %g speed-on %g speed-off %g "
		    "speed-span %g min-run %g rest %.1f %.1f rest-window %g%s", pp->view, pp->h_on, pp->h_off,
		    pp->v_on, pp->v_off, pp->span, pp->min_run, fd->rest_used[0], fd->rest_used[1],
		    pp->rest_win, pp->fixed ? " fixed" : "");
		ok = ksk_header_set_meta(h, "label.auto", buf) == KSK_OK;
		/* The thresholds the take's own motion set, per foot. */
		snprintf(buf, sizeof buf, "gait %.2f left %.1f %.1f %.3f %.3f joints %d right %.1f %.1f %.3f %.3f joints %d",
		    th[0].gait, th[0].h_on, th[0].h_off, th[0].v_on, th[0].v_off, fd->njoints[0],
		    th[1].h_on, th[1].h_off, th[1].v_on, th[1].v_off, fd->njoints[1]);
		ok = ok && ksk_header_set_meta(h, "label.thresholds", buf) == KSK_OK;
	}
	if (ok && op->lpath != NULL)
		ok = ksk_header_set_meta(h, "label.file", tool_name(op->lpath)) == KSK_OK;
	if (ok && op->autoph) {
		snprintf(buf, sizeof buf, "%ld", fd->ncycles);
		ok = ksk_header_set_meta(h, "label.cycles", buf) == KSK_OK;
	}
	if (ok)
		return h;
	ksk_header_free(h);
nomem:
	tool_error("out of memory");
	return NULL;
}

/* Writes the take with its labels to O under header H; O is closed or
 * discarded either way.  Returns 0, or -1 after a message. */
static int
write_take(work *wk, tool_out *o, const ksk_header *h)
{
	static ksk_frame f;
	ksk_writer *w;
	long i;

	if ((w = tool_writer_open(o, h, 0)) == NULL) {
		tool_out_discard(o);	/* a failed open leaves O to us */
		return -1;
	}
	ksk_frame_init(&f, wk->h);
	for (i = 0; i < wk->n; i++) {
		if (take_frame(&wk->tk, (size_t)i, &f) < 0) {
			tool_writer_discard(w, o);
			return -1;
		}
		f.contact[0] = wk->contact[i][0];
		f.contact[1] = wk->contact[i][1];
		f.phase = wk->phase[i];
		if (tool_writer_put(w, o, &f) < 0) {
			tool_writer_discard(w, o);
			return -1;
		}
	}
	return tool_writer_finish(w, o) < 0 ? -1 : 0;
}

static void
work_free(work *wk)
{
	take_close(&wk->tk);
	free(wk->contact);
	free(wk->phase);
	free(wk->ok);
	free(wk->plane);
	free(wk->pos);
}

int
main(int argc, char *argv[])
{
	int ost;
	options op;
	findings fd = { { NAN, NAN }, { { 0, 0, 0, 0, NAN }, { 0, 0, 0, 0, NAN } }, { 1, 1 }, 0 };
	work wk;
	tool_in in;
	tool_out *o = NULL;
	ksk_header *h = NULL;
	klabel_file lf;
	int status = EXIT_DATA, in_open = 0;

	tool_init(argc, argv);
	memset(&wk, 0, sizeof wk);
	memset(&lf, 0, sizeof lf);
	if (parse_options(argc, argv, &op) != 0)
		return EXIT_USAGE;
	if ((ost = tool_out_create(&o, op.outpath, 1, op.force)) != 0)
		return ost;
	if (op.lpath != NULL && read_labels(op.lpath, &lf) < 0)
		goto out;
	if (tool_in_open(&in, op.path, KSK_KIND_SKELETON) < 0)
		goto out;
	in_open = 1;
	if (load(&wk, &in) < 0 || label_take(&wk, &op, &lf, &fd) < 0 ||
	    (h = out_header(in.h, &op, &fd)) == NULL)
		goto out;
	if (op.refpath != NULL && compare(&wk, op.refpath) < 0)
		goto out;
	status = write_take(&wk, o, h) < 0 ? EXIT_DATA : EXIT_SUCCESS;
	o = NULL;
out:
	if (o != NULL)
		tool_out_discard(o);
	if (h != NULL)
		ksk_header_free(h);
	if (in_open)
		tool_in_close(&in);
	klabel_file_free(&lf);
	work_free(&wk);
	return status;
}
