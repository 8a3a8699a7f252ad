/* SPDX-License-Identifier: MIT */
/*
 * check.c - kinfo --check: the plausibility checks of a skeleton take.
 *
 * Each check looks at what a recording of a real person cannot do:
 * stand perfectly still (a frozen pose: a stalled tracker or a padded
 * mocap export), move a joint faster than a limb moves (a jump: the
 * tracker lost a joint and found another), change its bones' lengths
 * (the skeleton of a person is rigid), sink below the floor, lose the
 * body, or tick irregularly (a header rate that the times do not keep,
 * jittered or dropped intervals).  One pass over the frames, constant
 * memory; frame numbers in the messages are the frames' index.
 */
#include <config.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common.h"
#include "check.h"
#include "frozen.h"

/* A jump: a joint faster than JUMP_MM_PER_MS (10 m/s: a punch's hand and
 * a kick's foot in the mocap takes stay near 8) over more than JUMP_MM
 * between consecutive frames. */
#define JUMP_MM_PER_MS 10.0
#define JUMP_MM 100.0
/* A bone whose length's standard deviation exceeds BONE_SD of its mean. */
#define BONE_SD 0.10
/* World space: a joint more than BELOW_MM under the floor (y = 0). */
#define BELOW_MM 50.0
/* Tracking lost in more than LOST_PART of the frames, or for LOST_S. */
#define LOST_PART 0.05
#define LOST_S 0.5
/* Rate: the header's rate off the times' by more than RATE_OFF, the
 * intervals' standard deviation above RATE_SD of their mean, or more than
 * DROP_PART of them longer than DROP_X periods (dropped frames). */
#define RATE_OFF 0.01
#define RATE_SD 0.05
#define DROP_X 1.5
#define DROP_PART 0.01

typedef struct run {
	int64_t first, last, n;         /* frame indexes, frames */
	int64_t t0, t1;                 /* times of first and last */
} run;

typedef struct vcheck {
	/* The previous tracked frame. */
	int have_prev;
	float prev[KSK_MAX_JOINTS][3];
	int64_t prev_t, prev_index;
	/* Frozen stretches: the current one and its first pose. */
	float anchor[KSK_MAX_JOINTS][3];
	run cur, longest;
	int64_t frozen_runs, frozen_frames;
	/* Jumps. */
	int64_t jumps, jump_index;
	double jump_mm, jump_ms;
	int jump_joint;
	/* Bone lengths: per joint, the bone to its parent. */
	double bsum[KSK_MAX_JOINTS], bsq[KSK_MAX_JOINTS];
	float bmin[KSK_MAX_JOINTS], bmax[KSK_MAX_JOINTS];
	int64_t tracked;
	/* Below the floor. */
	int64_t below, below_index;
	double below_y;
	int below_joint;
	/* Tracking losses: untracked frames, and the longest run of them. */
	int64_t lost, lost_run, lost_longest, lost_t0;
	double lost_longest_s;
} vcheck;

struct kcheck {
	const ksk_header *h;
	int views, joints, world;
	int64_t frames, missing;        /* missing: index gaps in a segment */
	/* Intervals between consecutive frames of a segment. */
	int have_t;
	int64_t last_t, last_index;
	uint32_t last_segment;
	int64_t nint, drops;
	double isum, isq, imin, imax;
	vcheck v[KSK_MAX_VIEWS];
};

kcheck *
kcheck_new(const ksk_header *h)
{
	kcheck *c = calloc(1, sizeof *c);

	if (c == NULL)
		return NULL;
	c->h = h;
	c->views = ksk_header_views(h);
	c->joints = ksk_header_joints(h);
	c->world = ksk_header_space(h) == KSK_SPACE_WORLD;
	return c;
}

void
kcheck_free(kcheck *c)
{
	free(c);
}

static double
dist(const float a[3], const float b[3])
{
	double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];

	return sqrt(dx * dx + dy * dy + dz * dz);
}

/* The nominal period in microseconds: the header's, else the times'. */
static double
period_us(const kcheck *c)
{
	double r = ksk_header_rate(c->h);

	if (r > 0)
		return 1e6 / r;
	return c->nint > 0 ? c->isum / (double)c->nint : 0;
}

/* Ends V's current frozen stretch. */
static void
frozen_close(kcheck *c, vcheck *v)
{
	double secs = (double)(v->cur.t1 - v->cur.t0) / 1e6, p = period_us(c);

	/* A stretch of n frames lasts n periods, the last included. */
	if (p > 0)
		secs = (double)v->cur.n * p / 1e6;
	if (frozen_long_enough(v->cur.n, secs)) {
		v->frozen_runs++;
		v->frozen_frames += v->cur.n;
		if (v->cur.n > v->longest.n)
			v->longest = v->cur;
	}
	v->cur.n = 0;
}

static void
frozen_add(kcheck *c, vcheck *v, const ksk_view *w, const ksk_frame *f, int contiguous)
{
	int still = contiguous && v->cur.n > 0 &&
	    frozen_near((const float (*)[3])w->joint, (const float (*)[3])v->anchor, c->joints);

	if (!still) {
		if (v->cur.n > 0)
			frozen_close(c, v);
		memcpy(v->anchor, w->joint, sizeof v->anchor);
		v->cur.first = f->index;
		v->cur.t0 = f->device_us;
	}
	v->cur.last = f->index;
	v->cur.t1 = f->device_us;
	v->cur.n++;
}

static void
jumps_add(kcheck *c, vcheck *v, const ksk_view *w, const ksk_frame *f)
{
	double ms = (double)(f->device_us - v->prev_t) / 1e3;
	int j;

	if (!(ms > 0))
		ms = period_us(c) / 1e3 * ((double)f->index - (double)v->prev_index);
	if (!(ms > 0))
		return;
	for (j = 0; j < c->joints; j++) {
		double d = dist(w->joint[j], v->prev[j]);

		if (d > JUMP_MM && d / ms > JUMP_MM_PER_MS) {
			if (v->jumps == 0 || d / ms > v->jump_mm / v->jump_ms) {
				v->jump_mm = d;
				v->jump_ms = ms;
				v->jump_joint = j;
				v->jump_index = f->index;
			}
			v->jumps++;
		}
	}
}

static void
bones_add(kcheck *c, vcheck *v, const ksk_view *w)
{
	int j;

	for (j = 0; j < c->joints; j++) {
		int p = ksk_header_joint_parent(c->h, j);
		double d;

		if (p < 0)
			continue;
		d = dist(w->joint[j], w->joint[p]);
		v->bsum[j] += d;
		v->bsq[j] += d * d;
		if (v->tracked == 0 || d < v->bmin[j])
			v->bmin[j] = (float)d;
		if (v->tracked == 0 || d > v->bmax[j])
			v->bmax[j] = (float)d;
	}
}

static void
below_add(kcheck *c, vcheck *v, const ksk_view *w, const ksk_frame *f)
{
	int j, any = 0;

	for (j = 0; j < c->joints; j++)
		if (w->joint[j][1] < -BELOW_MM) {
			if (v->below == 0 || w->joint[j][1] < v->below_y) {
				v->below_y = w->joint[j][1];
				v->below_joint = j;
				v->below_index = f->index;
			}
			any = 1;
		}
	v->below += any;
}

static void
lost_close(vcheck *v, int64_t t_end)
{
	double s = (double)(t_end - v->lost_t0) / 1e6;

	if (v->lost_run > v->lost_longest) {
		v->lost_longest = v->lost_run;
		v->lost_longest_s = s;
	}
	v->lost_run = 0;
}

/* Frames missing between two consecutive frames of a segment, D µs
 * apart, the second's index GAP_INDEX after the first's (0 when it is not
 * after it): by the clock where the stream has frame times, an interval
 * of k periods (rounded) missing k - 1 frames, since a take that ksync or
 * a cut made from a faster one keeps its source's indices (steps of 6
 * from 30 Hz at 5 Hz) but misses none; else the frames the index skips. */
static uint64_t
frames_missing(const kcheck *c, double d, uint64_t gap_index)
{
	double p = period_us(c), k;

	if (!(ksk_header_fields(c->h) & KSK_F_TIME) || !(d > 0) || !(p > 0))
		return gap_index > 0 ? gap_index - 1 : 0;
	k = floor(d / p + 0.5) - 1;
	return k <= 0 ? 0 : k >= 9.2e18 ? (uint64_t)INT64_MAX : (uint64_t)k;
}

/* The times: intervals inside segments, missing frames.  Returns the
 * frames missing between the frame before and F (0 at a new segment). */
static uint64_t
clock_add(kcheck *c, const ksk_frame *f)
{
	uint64_t gap = 0;

	if (c->have_t && f->segment == c->last_segment) {
		/* no overflow: |device_us| <= KSK_MAX_TIME_US (ksk.h) */
		double d = (double)(f->device_us - c->last_t);
		/* Any two indices may follow each other: the gap is taken
		 * unsigned (exact) and the sum saturates, so neither overflows. */
		gap = frames_missing(c, d, f->index > c->last_index ?
		    (uint64_t)f->index - (uint64_t)c->last_index : 0);

		c->missing = gap > (uint64_t)(INT64_MAX - c->missing) ? INT64_MAX :
		    c->missing + (int64_t)gap;
		if (d > 0) {
			double p = period_us(c);

			if (c->nint == 0 || d < c->imin)
				c->imin = d;
			if (c->nint == 0 || d > c->imax)
				c->imax = d;
			c->isum += d;
			c->isq += d * d;
			c->nint++;
			if (p > 0 && d > DROP_X * p)
				c->drops++;
		}
	}
	c->have_t = 1;
	c->last_t = f->device_us;
	c->last_index = f->index;
	c->last_segment = f->segment;
	return gap;
}

void
kcheck_frame(kcheck *c, const ksk_frame *f)
{
	/* Before clock_add(), which makes F the last frame.  F continues the
	 * frame before when none is missing between them, by the rule of
	 * frames_missing(): a cut or ksync'd take's frames do. */
	int same_segment = c->have_t && f->segment == c->last_segment;
	int advanced = same_segment && f->index > c->last_index;
	int contiguous = clock_add(c, f) == 0 && advanced;
	int i;

	for (i = 0; i < c->views; i++) {
		const ksk_view *w = &f->view[i];
		vcheck *v = &c->v[i];

		if (w->state != KSK_STATE_TRACKED) {
			if (v->lost_run++ == 0)
				v->lost_t0 = f->device_us;
			v->lost++;
			if (v->cur.n > 0)
				frozen_close(c, v);
			v->have_prev = 0;
			continue;
		}
		if (v->lost_run > 0)
			lost_close(v, f->device_us);
		frozen_add(c, v, w, f, contiguous && v->have_prev);
		if (v->have_prev && same_segment && f->index > v->prev_index)
			jumps_add(c, v, w, f);
		bones_add(c, v, w);
		if (c->world)
			below_add(c, v, w, f);
		memcpy(v->prev, w->joint, sizeof v->prev);
		v->prev_t = f->device_us;
		v->prev_index = f->index;
		v->have_prev = 1;
		v->tracked++;
	}
	c->frames++;
}

/* "check: NAME: " or "check: view N: NAME: " when there are views. */
static void
put_label(const kcheck *c, int view, const char *name)
{
	if (c->views > 1)
		printf("check: view %d: %s: ", view, name);
	else
		printf("check: %s: ", name);
}

static int
report_rate(const kcheck *c, const char *path)
{
	double hr = ksk_header_rate(c->h), mean, sd, tr;
	int bad = 0;

	printf("check: rate: ");
	if (c->nint == 0) {
		printf("no intervals\n");
		return 0;
	}
	mean = c->isum / (double)c->nint;
	sd = sqrt(fmax(0, c->isq / (double)c->nint - mean * mean));
	tr = 1e6 / mean;
	if (hr > 0)
		printf("header %.3f Hz, ", hr);
	else
		printf("header unknown, ");
	printf("times %.3f Hz; intervals %.1f-%.1f ms, sd %.2f ms (%.1f%%), %lld long\n",
	    tr, c->imin / 1e3, c->imax / 1e3, sd / 1e3, 100 * sd / mean, (long long)c->drops);
	if (hr > 0 && fabs(hr - tr) > RATE_OFF * tr) {
		tool_frame_error(path, -1, "the header says %.3f Hz, the times %.3f Hz", hr, tr);
		bad = 1;
	}
	if (sd > RATE_SD * mean) {
		tool_frame_error(path, -1, "irregular intervals: sd %.2f ms, %.1f%% of the mean %.2f ms",
		    sd / 1e3, 100 * sd / mean, mean / 1e3);
		bad = 1;
	}
	if ((double)c->drops > DROP_PART * (double)c->nint) {
		tool_frame_error(path, -1, "%lld of %lld intervals are over %.1f periods (dropped frames)",
		    (long long)c->drops, (long long)c->nint, DROP_X);
		bad = 1;
	}
	return bad;
}

static int
report_frozen(const kcheck *c, int view, const vcheck *v, const char *path)
{
	double p = period_us(c);

	put_label(c, view, "frozen");
	if (v->frozen_runs == 0) {
		printf("none\n");
		return 0;
	}
	printf("%lld stretches, %lld frames; longest frames %lld-%lld (%lld frames, %.3f s)\n",
	    (long long)v->frozen_runs, (long long)v->frozen_frames, (long long)v->longest.first,
	    (long long)v->longest.last, (long long)v->longest.n, (double)v->longest.n * p / 1e6);
	tool_frame_error(path, v->longest.first, "frozen pose for %lld frames (%.3f s): "
	    "no joint moves over %.1f mm", (long long)v->longest.n,
	    (double)v->longest.n * p / 1e6, FROZEN_MM);
	return 1;
}

static int
report_jumps(const kcheck *c, int view, const vcheck *v, const char *path)
{
	put_label(c, view, "jumps");
	if (v->jumps == 0) {
		printf("none\n");
		return 0;
	}
	printf("%lld; fastest %s, frame %lld: %.0f mm in %.1f ms\n", (long long)v->jumps,
	    ksk_header_joint_name(c->h, v->jump_joint), (long long)v->jump_index, v->jump_mm,
	    v->jump_ms);
	tool_frame_error(path, v->jump_index, "%s jumps %.0f mm in %.1f ms (%lld jumps in all)",
	    ksk_header_joint_name(c->h, v->jump_joint), v->jump_mm, v->jump_ms,
	    (long long)v->jumps);
	return 1;
}

static int
report_bones(const kcheck *c, int view, const vcheck *v, const char *path)
{
	double worst = -1, wm = 0, wsd = 0;
	int j, wj = -1;

	put_label(c, view, "bones");
	for (j = 0; j < c->joints && v->tracked > 0; j++) {
		double m, sd;

		if (ksk_header_joint_parent(c->h, j) < 0)
			continue;
		m = v->bsum[j] / (double)v->tracked;
		sd = sqrt(fmax(0, v->bsq[j] / (double)v->tracked - m * m));
		if (m > 0 && sd / m > worst) {
			worst = sd / m;
			wj = j;
			wm = m;
			wsd = sd;
		}
	}
	if (wj < 0) {
		printf("none\n");
		return 0;
	}
	printf("most variable %s-%s: mean %.1f mm, sd %.1f mm (%.1f%%), %.1f-%.1f mm\n",
	    ksk_header_joint_name(c->h, ksk_header_joint_parent(c->h, wj)),
	    ksk_header_joint_name(c->h, wj), wm, wsd, 100 * worst, v->bmin[wj], v->bmax[wj]);
	if (worst <= BONE_SD)
		return 0;
	tool_frame_error(path, -1, "bone %s-%s changes length: sd %.1f mm, %.1f%% of its mean %.1f mm",
	    ksk_header_joint_name(c->h, ksk_header_joint_parent(c->h, wj)),
	    ksk_header_joint_name(c->h, wj), wsd, 100 * worst, wm);
	return 1;
}

static int
report_below(const kcheck *c, int view, const vcheck *v, const char *path)
{
	if (!c->world)
		return 0;
	put_label(c, view, "below floor");
	if (v->below == 0) {
		printf("none\n");
		return 0;
	}
	printf("%lld frames; lowest %s, frame %lld: y = %.0f mm\n", (long long)v->below,
	    ksk_header_joint_name(c->h, v->below_joint), (long long)v->below_index, v->below_y);
	tool_frame_error(path, v->below_index, "%s is %.0f mm below the floor (%lld frames below)",
	    ksk_header_joint_name(c->h, v->below_joint), -v->below_y, (long long)v->below);
	return 1;
}

static int
report_lost(const kcheck *c, int view, const vcheck *v, const char *path)
{
	double part = c->frames > 0 ? (double)v->lost / (double)c->frames : 0;

	put_label(c, view, "lost");
	printf("%lld frames untracked (%.1f%%), longest %lld frames (%.3f s); %lld frames missing\n",
	    (long long)v->lost, 100 * part, (long long)v->lost_longest, v->lost_longest_s,
	    (long long)c->missing);
	if (part <= LOST_PART && v->lost_longest_s < LOST_S)
		return 0;
	tool_frame_error(path, -1, "tracking lost in %lld frames (%.1f%%), at most %.3f s at a time",
	    (long long)v->lost, 100 * part, v->lost_longest_s);
	return 1;
}

int
kcheck_finish(kcheck *c, const char *path)
{
	int bad = 0, i;

	bad += report_rate(c, path);
	for (i = 0; i < c->views; i++) {
		vcheck *v = &c->v[i];

		if (v->cur.n > 0)
			frozen_close(c, v);
		if (v->lost_run > 0)
			lost_close(v, c->last_t);
		bad += report_frozen(c, i, v, path);
		bad += report_jumps(c, i, v, path);
		bad += report_bones(c, i, v, path);
		bad += report_below(c, i, v, path);
		bad += report_lost(c, i, v, path);
	}
	if (bad == 0)
		printf("check: ok\n");
	else
		printf("check: %d failed\n", bad);
	return bad;
}
