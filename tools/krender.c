/* SPDX-License-Identifier: MIT */
/* krender.c - stick-figure pictures and video of skeleton streams (cairo) */
#include <config.h>

#include <ctype.h>
#include <dlfcn.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cairo.h>
#include <cairo-pdf.h>
#include <cairo-svg.h>

#include "ksk.h"
#include "common.h"
#include "options.h"
#include "joints.h"
#include "krender/avatar.h"

enum { O_PNG = 1, O_SVG, O_PDF, O_Y4M };
enum { V_FRONT, V_SIDE, V_TOP };
#define MAX_PANELS 3
#define MAX_DIM 8192
#define MAX_OUT_FRAMES 10000000      /* 92 hours at 30 Hz */

/* --max-frames: frames held per input stream, checked before allocating
 * (FRAME_BYTES each, as man/krender.1 says), so that a small deflated
 * stream cannot make krender take gigabytes. */
static long max_frames = 1000000;

typedef struct sframe {
	double t;               /* seconds from the first frame */
	uint32_t segment;
	int8_t contact[2];
	float phase;
	int state;
	int64_t index;
} sframe;

typedef struct stream {
	const char *path;
	int nj;
	int parent[KSK_MAX_JOINTS];
	int side[KSK_MAX_JOINTS];       /* -1 left, 1 right, 0 centre */
	int lfoot, rfoot, head, neck, torso, lsh, rsh;
	int role[KSK_MAX_JOINTS];       /* for --body */
	int64_t n, cap;
	sframe *f;
	float (*p)[KSK_MAX_JOINTS][3];
	double floor_y;
	int have_floor;
	int space;
	double rate;
	/* The pose at the current output time. */
	float cur[KSK_MAX_JOINTS][3];
	sframe curf;
	int64_t cursor;
} stream;

typedef struct box {
	double h0, h1, v0, v1;
} box;

static void
usage(FILE *fp, int status)
{
	fprintf(fp, "usage: %s [-bcf] [-v VIEWS] [-s WxH] [-T TYPE] [-F FPS] [-n FRAME] [-o FILE]\n"
	    "       [FILE [FILE2]]\n", progname);
	if (status == EXIT_SUCCESS)
		fputs("Draw stick figures of one skeleton stream, or two overlaid.\n\n"
		    "  -v, --views LIST   front, side and top, comma-separated (default all three)\n"
		    "  -s, --size WxH     picture size in pixels (default 320 per view x 320)\n"
		    "  -T, --type TYPE    png, svg, pdf or y4m (default: from -o, else y4m)\n"
		    "  -F, --fps HZ       output frame rate; frames in between are interpolated\n"
		    "  -n, --frame N      draw only output frame N\n"
		    "  -c, --caption      write frame, time, phase and contacts on the picture\n"
		    "  -b, --body         draw shaded bodies instead of stick figures\n"
		    "  -o, --output FILE  PNG: a name with %d for the frame number\n"
		    "  -f, --force        write video even to a terminal\n"
		    "      --max-frames N refuse inputs longer than N frames (1000000)\n"
		    "  -h, --help         display this help and exit\n"
		    "  -V, --version      output version information and exit\n", fp);
	exit(status);
}

/* S's joint set from header H: parents, sides, --body's roles, and the
 * joints the fit and the floor use. */
static void
load_joints(stream *s, const ksk_header *h)
{
	joint_roles jr;
	int j;

	s->nj = ksk_header_joints(h);
	for (j = 0; j < s->nj; j++) {
		const char *nm = ksk_header_joint_name(h, j);

		s->parent[j] = ksk_header_joint_parent(h, j);
		s->side[j] = strncmp(nm, "l_", 2) == 0 ? -1 : strncmp(nm, "r_", 2) == 0 ? 1 : 0;
		s->role[j] = avatar_role(nm);
	}
	joint_roles_find(&jr, h);
	s->lfoot = jr.j[KSK_J_L_FOOT];
	s->rfoot = jr.j[KSK_J_R_FOOT];
	s->head = jr.j[KSK_J_HEAD];
	s->neck = jr.j[KSK_J_NECK];
	s->torso = jr.j[KSK_J_TORSO];
	s->lsh = jr.j[KSK_J_L_SHOULDER];
	s->rsh = jr.j[KSK_J_R_SHOULDER];
}

/* Room for one more frame in S, whose frames come from PATH, within
 * --max-frames.  Returns 0, or -1 after a message. */
static int
make_room(stream *s, const char *path)
{
	int64_t ncap = s->cap ? s->cap * 2 : 1024;
	void *a, *b;

	if (s->n < s->cap)
		return 0;
	if (s->n >= max_frames) {
		tool_frame_error(tool_name(path), s->n, "more than %ld "
		    "frames; raise --max-frames", max_frames);
		return -1;
	}
	if (ncap > max_frames)
		ncap = max_frames;
	a = realloc(s->f, (size_t)ncap * sizeof *s->f);
	if (a != NULL)
		s->f = a;
	b = realloc(s->p, (size_t)ncap * sizeof *s->p);
	if (b != NULL)
		s->p = b;
	if (a == NULL || b == NULL) {
		tool_error("out of memory");
		return -1;
	}
	s->cap = ncap;
	return 0;
}

/* The clock and floor of a stream as its frames are read. */
typedef struct reading {
	int use_time;           /* device times so far increase */
	int64_t t0, prev;       /* the first and the last device time */
	double minfoot;         /* the lowest foot of a tracked frame */
} reading;

/* Appends F (of header H) to S: its time, labels and pose, a tracked
 * frame with a non-finite joint taken as untracked; the first confident
 * floor plane gives the floor under the torso. */
static void
add_frame(stream *s, const ksk_header *h, const ksk_frame *f, reading *rd)
{
	sframe *sf = &s->f[s->n];
	int j;

	if (s->n == 0)
		rd->t0 = f->device_us;
	if (rd->use_time && s->n > 0 && f->device_us <= rd->prev)
		rd->use_time = 0;   /* not increasing: fall back to the rate */
	rd->prev = f->device_us;
	sf->t = rd->use_time ? (f->device_us - rd->t0) / 1e6 : 0;
	sf->index = f->index;
	sf->segment = f->segment;
	sf->contact[0] = f->contact[0];
	sf->contact[1] = f->contact[1];
	sf->phase = f->phase;
	sf->state = f->view[0].state;
	memcpy(s->p[s->n], f->view[0].joint, sizeof s->p[0]);
	for (j = 0; j < s->nj; j++)
		if (!isfinite(s->p[s->n][j][0]) || !isfinite(s->p[s->n][j][1]) ||
		    !isfinite(s->p[s->n][j][2]))
			sf->state = KSK_STATE_NONE;
	if (!s->have_floor && (ksk_header_fields(h) & KSK_F_FLOOR) &&
	    f->view[0].floor_conf > 0 && fabs(f->view[0].floor[1]) > 0.5) {
		const float *pl = f->view[0].floor;
		int r = s->nj > KSK_J_TORSO ? KSK_J_TORSO : 0;

		s->floor_y = -(pl[0] * s->p[s->n][r][0] + pl[2] * s->p[s->n][r][2] + pl[3]) / pl[1];
		s->have_floor = isfinite(s->floor_y);
	}
	if (sf->state != KSK_STATE_NONE) {
		if (s->lfoot >= 0)
			rd->minfoot = fmin(rd->minfoot, s->p[s->n][s->lfoot][1]);
		if (s->rfoot >= 0)
			rd->minfoot = fmin(rd->minfoot, s->p[s->n][s->rfoot][1]);
	}
	s->n++;
}

/* Times from the frame indices at the stream's rate (30 Hz without one),
 * kept increasing: for streams whose device times do not increase. */
static void
times_from_rate(stream *s)
{
	double r = s->rate > 0 ? s->rate : 30;
	int64_t i;

	for (i = 0; i < s->n; i++)
		s->f[i].t = ((double)s->f[i].index - (double)s->f[0].index) / r;
	for (i = 1; i < s->n; i++)
		if (s->f[i].t <= s->f[i - 1].t)
			s->f[i].t = s->f[i - 1].t + 1 / r;
}

/* Reads the whole stream PATH into S.  Returns 0, or -1 after a message. */
static int
load(stream *s, const char *path)
{
	tool_in in;
	ksk_frame f;
	int rc;
	reading rd = { 0, 0, 0, HUGE_VAL };

	memset(s, 0, sizeof *s);
	s->path = path;
	s->lfoot = s->rfoot = s->head = s->neck = s->torso = s->lsh = s->rsh = -1;
	if (tool_in_open(&in, path, KSK_KIND_SKELETON) < 0)
		return -1;
	s->space = ksk_header_space(in.h);
	s->rate = ksk_header_rate(in.h);
	rd.use_time = (ksk_header_fields(in.h) & KSK_F_TIME) != 0;
	load_joints(s, in.h);
	ksk_frame_init(&f, in.h);
	while ((rc = tool_in_next(&in, &f)) == 1) {
		if (make_room(s, path) < 0)
			goto fail;
		add_frame(s, in.h, &f, &rd);
	}
	if (rc < 0)
		goto fail;
	tool_in_close(&in);
	if (s->n == 0) {
		tool_frame_error(tool_name(path), -1, "no frames");
		return -1;
	}
	if (!rd.use_time)
		times_from_rate(s);
	if (!s->have_floor) {
		s->floor_y = s->space == KSK_SPACE_WORLD ? 0 : isfinite(rd.minfoot) ? rd.minfoot : 0;
		s->have_floor = s->space == KSK_SPACE_WORLD || isfinite(rd.minfoot);
	}
	return 0;
fail:
	tool_in_close(&in);
	return -1;
}

/* The pose of S at time T, interpolated within a segment, held at the ends. */
static void
sample(stream *s, double t)
{
	int64_t i;
	int j, k;

	if (s->cursor >= s->n || s->f[s->cursor].t > t)
		s->cursor = 0;
	while (s->cursor + 1 < s->n && s->f[s->cursor + 1].t <= t)
		s->cursor++;
	i = s->cursor;
	s->curf = s->f[i];
	if (i + 1 < s->n && t > s->f[i].t && s->f[i + 1].segment == s->f[i].segment &&
	    s->f[i].state != KSK_STATE_NONE && s->f[i + 1].state != KSK_STATE_NONE) {
		double a = (t - s->f[i].t) / (s->f[i + 1].t - s->f[i].t);

		for (j = 0; j < s->nj; j++)
			for (k = 0; k < 3; k++)
				s->cur[j][k] = (float)((1 - a) * s->p[i][j][k] + a * s->p[i + 1][j][k]);
	} else {
		memcpy(s->cur, s->p[i], sizeof s->cur);
	}
}

static void
project(int view, const float p[3], double *h, double *v)
{
	switch (view) {
	case V_FRONT: *h = p[0]; *v = p[1]; break;
	case V_SIDE: *h = p[2]; *v = p[1]; break;
	default: *h = p[0]; *v = p[2]; break;
	}
}

static void
grow(box *b, double h, double v)
{
	b->h0 = fmin(b->h0, h);
	b->h1 = fmax(b->h1, h);
	b->v0 = fmin(b->v0, v);
	b->v1 = fmax(b->v1, v);
}

typedef struct scene {
	int nviews, view[MAX_PANELS];
	int w, h;
	double scale;           /* pixels per mm, one for all views */
	box b[MAX_PANELS];
	int follow[MAX_PANELS][2];      /* the centre follows the figure in h, v */
	double ch[MAX_PANELS], cv[MAX_PANELS];  /* centre now, mm */
	double floor_y;
	int have_floor;
	int caption;
	int nstreams;
	stream *s[2];
	int body;               /* --body: krender-avatar.c draws the figures */
	avatar_body bodies[2];
} scene;

/*
 * One scale for all views.  A view shows the box of every pose of both
 * streams, unless the figure travels more than 2.5 times its own size
 * along an axis: then that axis follows the figure (the mean of the first
 * stream's joints) and shows 1.5 times the figure's largest size.
 */
static void
fit(scene *sc)
{
	int v, k, j;
	int64_t i;
	double pw = (double)sc->w / sc->nviews, ph = sc->h * (sc->caption ? 0.84 : 0.92);

	sc->scale = HUGE_VAL;
	for (v = 0; v < sc->nviews; v++) {
		box *b = &sc->b[v];
		double bh = 0, bv = 0, wh, wv;

		b->h0 = b->v0 = HUGE_VAL;
		b->h1 = b->v1 = -HUGE_VAL;
		for (k = 0; k < sc->nstreams; k++) {
			stream *s = sc->s[k];

			for (i = 0; i < s->n; i++) {
				box one = { HUGE_VAL, -HUGE_VAL, HUGE_VAL, -HUGE_VAL };

				if (s->f[i].state == KSK_STATE_NONE)
					continue;
				for (j = 0; j < s->nj; j++) {
					double hh, vv;

					project(sc->view[v], s->p[i][j], &hh, &vv);
					grow(b, hh, vv);
					grow(&one, hh, vv);
				}
				bh = fmax(bh, one.h1 - one.h0);
				bv = fmax(bv, one.v1 - one.v0);
			}
		}
		if (!(b->h1 >= b->h0)) {
			b->h0 = b->v0 = -1000;
			b->h1 = b->v1 = 1000;
		}
		if (sc->have_floor && sc->view[v] != V_TOP) {
			b->v0 = fmin(b->v0, sc->floor_y);
			b->v1 = fmax(b->v1, sc->floor_y);
		}
		bh += 200;
		bv += 200;
		wh = b->h1 - b->h0 + 200;
		wv = b->v1 - b->v0 + 200;
		sc->follow[v][0] = wh > 2.5 * bh;
		sc->follow[v][1] = wv > 2.5 * bv;
		if (sc->follow[v][0])
			wh = 1.5 * fmax(bh, bv);
		if (sc->follow[v][1])
			wv = 1.5 * fmax(bh, bv);
		sc->ch[v] = (b->h0 + b->h1) / 2;
		sc->cv[v] = (b->v0 + b->v1) / 2;
		sc->scale = fmin(sc->scale, fmin(pw * 0.92 / wh, ph / wv));
	}
}

/* Moves the centres that follow the figure to the first stream's pose now. */
static void
recentre(scene *sc)
{
	const stream *s = sc->s[0];
	float mean[3] = { 0, 0, 0 };
	int v, j, k;

	if (s->curf.state == KSK_STATE_NONE || s->nj == 0)
		return;
	for (j = 0; j < s->nj; j++)
		for (k = 0; k < 3; k++)
			mean[k] += s->cur[j][k] / s->nj;
	for (v = 0; v < sc->nviews; v++) {
		double hh, vv;

		project(sc->view[v], mean, &hh, &vv);
		if (sc->follow[v][0])
			sc->ch[v] = hh;
		if (sc->follow[v][1])
			sc->cv[v] = vv;
	}
}

static void
to_px(const scene *sc, int v, double hh, double vv, double *x, double *y)
{
	double pw = (double)sc->w / sc->nviews;

	*x = pw * v + pw / 2 + (hh - sc->ch[v]) * sc->scale;
	*y = sc->h / 2.0 + (sc->caption ? sc->h * 0.04 : 0) - (vv - sc->cv[v]) * sc->scale;
}

/* Floor line with a tick every 250 mm (front, side), 500 mm squares (top). */
static void
draw_grid(cairo_t *cr, const scene *sc, int v)
{
	double pw = (double)sc->w / sc->nviews;
	double hr = pw / 2 / sc->scale, vr = sc->h / 2.0 / sc->scale + 1;
	double h0 = sc->ch[v] - hr, h1 = sc->ch[v] + hr, v0 = sc->cv[v] - vr, v1 = sc->cv[v] + vr;
	double x0, y0, x1, y1, g, step = 500;

	cairo_set_source_rgb(cr, 0.78, 0.78, 0.78);
	cairo_set_line_width(cr, 1);
	/* At most about 200 lines a direction whatever the scale: coarser
	 * steps for a wide view, so the trip count cannot blow up. */
	while (((h1 - h0) / step > 200 || (v1 - v0) / step > 200) && step < 1e12)
		step *= 10;
	if (sc->view[v] == V_TOP) {
		for (g = floor(h0 / step) * step; g <= h1; g += step) {
			to_px(sc, v, g, v0, &x0, &y0);
			to_px(sc, v, g, v1, &x1, &y1);
			cairo_move_to(cr, x0, y0);
			cairo_line_to(cr, x1, y1);
		}
		for (g = floor(v0 / step) * step; g <= v1; g += step) {
			to_px(sc, v, h0, g, &x0, &y0);
			to_px(sc, v, h1, g, &x1, &y1);
			cairo_move_to(cr, x0, y0);
			cairo_line_to(cr, x1, y1);
		}
		cairo_stroke(cr);
		return;
	}
	if (!sc->have_floor)
		return;
	to_px(sc, v, h0, sc->floor_y, &x0, &y0);
	to_px(sc, v, h1, sc->floor_y, &x1, &y1);
	cairo_move_to(cr, x0, y0);
	cairo_line_to(cr, x1, y1);
	step = 250;
	while ((h1 - h0) / step > 200 && step < 1e12)
		step *= 10;
	for (g = ceil(h0 / step) * step; g <= h1; g += step) {
		to_px(sc, v, g, sc->floor_y, &x0, &y0);
		cairo_move_to(cr, x0, y0);
		cairo_line_to(cr, x0, y0 + 6);
	}
	cairo_stroke(cr);
}

static void
draw_figure(cairo_t *cr, const scene *sc, int v, const stream *s, const double rgb[3])
{
	double x0, y0, x1, y1, hh, vv;
	int j, k;

	if (s->curf.state == KSK_STATE_NONE)
		return;
	cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
	cairo_set_line_width(cr, 3);
	for (j = 0; j < s->nj; j++) {
		int p = s->parent[j];
		double m = s->side[j] > 0 ? 0.45 : 0;   /* right side lighter */

		if (p < 0)
			continue;
		project(sc->view[v], s->cur[j], &hh, &vv);
		to_px(sc, v, hh, vv, &x0, &y0);
		project(sc->view[v], s->cur[p], &hh, &vv);
		to_px(sc, v, hh, vv, &x1, &y1);
		cairo_set_source_rgb(cr, rgb[0] + (1 - rgb[0]) * m, rgb[1] + (1 - rgb[1]) * m,
		    rgb[2] + (1 - rgb[2]) * m);
		cairo_move_to(cr, x0, y0);
		cairo_line_to(cr, x1, y1);
		cairo_stroke(cr);
	}
	for (j = 0; j < s->nj; j++) {
		double r = j == s->head ? fmax(4, 90 * sc->scale) : 3;

		project(sc->view[v], s->cur[j], &hh, &vv);
		to_px(sc, v, hh, vv, &x0, &y0);
		cairo_set_source_rgb(cr, rgb[0], rgb[1], rgb[2]);
		cairo_new_sub_path(cr);
		cairo_arc(cr, x0, y0, r, 0, 2 * M_PI);
		if (j == s->head) {
			cairo_set_line_width(cr, 2);
			cairo_stroke(cr);
		} else {
			cairo_fill(cr);
		}
	}
	/*
	 * A nose: 150 mm from the head the way the figure faces, up x right
	 * with up from the torso to the neck and right from the left to the
	 * right shoulder.
	 */
	if (s->head >= 0 && s->neck >= 0 && s->torso >= 0 && s->lsh >= 0 && s->rsh >= 0) {
		double up[3], rt[3], fw[3], n, tip[3];
		float tipf[3];

		for (k = 0; k < 3; k++) {
			up[k] = s->cur[s->neck][k] - s->cur[s->torso][k];
			rt[k] = s->cur[s->rsh][k] - s->cur[s->lsh][k];
		}
		fw[0] = up[1] * rt[2] - up[2] * rt[1];
		fw[1] = up[2] * rt[0] - up[0] * rt[2];
		fw[2] = up[0] * rt[1] - up[1] * rt[0];
		n = sqrt(fw[0] * fw[0] + fw[1] * fw[1] + fw[2] * fw[2]);
		if (n > 1e-6) {
			for (k = 0; k < 3; k++) {
				tip[k] = s->cur[s->head][k] + 150 * fw[k] / n;
				tipf[k] = (float)tip[k];
			}
			project(sc->view[v], s->cur[s->head], &hh, &vv);
			to_px(sc, v, hh, vv, &x0, &y0);
			project(sc->view[v], tipf, &hh, &vv);
			to_px(sc, v, hh, vv, &x1, &y1);
			cairo_set_source_rgb(cr, rgb[0], rgb[1], rgb[2]);
			cairo_set_line_width(cr, 2);
			cairo_move_to(cr, x0, y0);
			cairo_line_to(cr, x1, y1);
			cairo_stroke(cr);
		}
	}
	/* Feet in contact: a red disc with the stream's colour around it. */
	for (k = 0; k < 2; k++) {
		int j2 = k == 0 ? s->lfoot : s->rfoot;

		if (j2 < 0 || s->curf.contact[k] != KSK_CONTACT_YES)
			continue;
		project(sc->view[v], s->cur[j2], &hh, &vv);
		to_px(sc, v, hh, vv, &x0, &y0);
		cairo_new_sub_path(cr);
		cairo_arc(cr, x0, y0, 6, 0, 2 * M_PI);
		cairo_set_source_rgb(cr, 0.85, 0.1, 0.1);
		cairo_fill_preserve(cr);
		cairo_set_source_rgb(cr, rgb[0], rgb[1], rgb[2]);
		cairo_set_line_width(cr, 1.5);
		cairo_stroke(cr);
	}
}

/* The figures of every stream as shaded bodies (--body). */
static void
draw_bodies(cairo_t *cr, const scene *sc, int v, const double col[2][3])
{
	double pw = (double)sc->w / sc->nviews, depth;
	avatar_view av;
	int i;

	to_px(sc, v, 0, 0, &av.x0, &av.y0);
	av.view = sc->view[v] == V_FRONT ? AV_FRONT : sc->view[v] == V_SIDE ? AV_SIDE : AV_TOP;
	av.scale = sc->scale;
	av.px0 = pw * v;
	av.px1 = pw * (v + 1);
	av.height = sc->h;
	av.floor_y = sc->floor_y;
	av.have_floor = sc->have_floor;
	depth = avatar_depth_centre(&sc->bodies[0], (const float (*)[3])sc->s[0]->cur, av.view);
	avatar_floor(cr, &av, depth);
	for (i = sc->nstreams - 1; i >= 0; i--)
		if (sc->s[i]->curf.state != KSK_STATE_NONE)
			avatar_shadow(cr, &sc->bodies[i], (const float (*)[3])sc->s[i]->cur, &av, depth);
	for (i = sc->nstreams - 1; i >= 0; i--)
		if (sc->s[i]->curf.state != KSK_STATE_NONE)
			avatar_draw(cr, &sc->bodies[i], (const float (*)[3])sc->s[i]->cur,
			    sc->s[i]->curf.contact, &av, col[i]);
}

static const char *
contact_text(int c)
{
	return c == KSK_CONTACT_YES ? "down" : c == KSK_CONTACT_NO ? "up" : "?";
}

static void
draw(cairo_t *cr, scene *sc, int64_t k, double t)
{
	static const double col[2][3] = { { 0.10, 0.25, 0.75 }, { 0.90, 0.45, 0.05 } };
	static const char *const vname[] = { "front", "side", "top" };
	double pw = (double)sc->w / sc->nviews;
	int v, i;

	recentre(sc);
	cairo_set_source_rgb(cr, 1, 1, 1);
	cairo_paint(cr);
	for (v = 0; v < sc->nviews; v++) {
		cairo_save(cr);
		cairo_rectangle(cr, pw * v, 0, pw, sc->h);
		cairo_clip(cr);
		draw_grid(cr, sc, v);
		if (sc->body)
			draw_bodies(cr, sc, v, col);
		for (i = sc->nstreams - 1; i >= 0 && !sc->body; i--)
			draw_figure(cr, sc, v, sc->s[i], col[i]);
		if (sc->caption) {
			cairo_set_source_rgb(cr, 0.3, 0.3, 0.3);
			cairo_set_font_size(cr, fmax(8, sc->h / 28.0));
			cairo_move_to(cr, pw * v + 6, sc->h - 6);
			cairo_show_text(cr, vname[sc->view[v]]);
		}
		cairo_restore(cr);
		if (v > 0) {
			cairo_set_source_rgb(cr, 0.6, 0.6, 0.6);
			cairo_set_line_width(cr, 1);
			cairo_move_to(cr, pw * v, 0);
			cairo_line_to(cr, pw * v, sc->h);
			cairo_stroke(cr);
		}
	}
	if (sc->caption) {
		const sframe *f = &sc->s[0]->curf;
		char buf[160], ph[24];

		if (isnan(f->phase))
			snprintf(ph, sizeof ph, "?");
		else
			snprintf(ph, sizeof ph, "%.2f", f->phase);
		snprintf(buf, sizeof buf, "frame %lld (source %lld)  t %.3f s  phase %s  left %s  right %s",
		    (long long)k, (long long)f->index, t, ph, contact_text(f->contact[0]),
		    contact_text(f->contact[1]));
		cairo_set_source_rgb(cr, 0, 0, 0);
		cairo_set_font_size(cr, fmax(8, sc->h / 24.0));
		cairo_move_to(cr, 6, 6 + fmax(8, sc->h / 24.0));
		cairo_show_text(cr, buf);
	}
}

static cairo_status_t
write_fp(void *closure, const unsigned char *data, unsigned int len)
{
	return fwrite(data, 1, len, closure) == len ? CAIRO_STATUS_SUCCESS : CAIRO_STATUS_WRITE_ERROR;
}

static int
clamp255(double v)
{
	return v < 0 ? 0 : v > 255 ? 255 : (int)lrint(v);
}

/* BT.601 limited range, 4:2:0 with the chroma of each 2x2 block averaged. */
static int
put_y4m(FILE *fp, cairo_surface_t *img, int w, int h, unsigned char *y, unsigned char *u,
    unsigned char *vv)
{
	const unsigned char *data;
	int stride, i, j;

	cairo_surface_flush(img);
	data = cairo_image_surface_get_data(img);
	stride = cairo_image_surface_get_stride(img);
	for (j = 0; j < h; j++) {
		const uint32_t *row = (const uint32_t *)(data + (size_t)j * stride);

		for (i = 0; i < w; i++) {
			uint32_t px = row[i];
			double r = (px >> 16) & 255, g = (px >> 8) & 255, b = px & 255;

			y[(size_t)j * w + i] = (unsigned char)clamp255(16 + 0.257 * r + 0.504 * g + 0.098 * b);
		}
	}
	for (j = 0; j < h / 2; j++)
		for (i = 0; i < w / 2; i++) {
			double r = 0, g = 0, b = 0;
			int dy, dx;

			for (dy = 0; dy < 2; dy++)
				for (dx = 0; dx < 2; dx++) {
					uint32_t px = ((const uint32_t *)(data + (size_t)(2 * j + dy) * stride))[2 * i + dx];

					r += (px >> 16) & 255;
					g += (px >> 8) & 255;
					b += px & 255;
				}
			r /= 4;
			g /= 4;
			b /= 4;
			u[(size_t)j * (w / 2) + i] = (unsigned char)clamp255(128 - 0.148 * r - 0.291 * g + 0.439 * b);
			vv[(size_t)j * (w / 2) + i] = (unsigned char)clamp255(128 + 0.439 * r - 0.368 * g - 0.071 * b);
		}
	fputs("FRAME\n", fp);
	fwrite(y, 1, (size_t)w * h, fp);
	fwrite(u, 1, (size_t)(w / 2) * (h / 2), fp);
	fwrite(vv, 1, (size_t)(w / 2) * (h / 2), fp);
	return ferror(fp) ? -1 : 0;
}

/* A PNG name: TEMPLATE with its one %d (flags, width) replaced by N. */
static int
png_name(const char *tmpl, int64_t n, char *buf, size_t len)
{
	const char *p;
	size_t k = 0;

	for (p = tmpl; *p && k + 1 < len; p++) {
		if (*p != '%') {
			buf[k++] = *p;
			continue;
		}
		if (p[1] == '%') {
			buf[k++] = '%';
			p++;
			continue;
		}
		{
			char spec[16] = "%", num[64];
			size_t sl = 1;

			for (p++; (*p == '0' || *p == '-' || isdigit((unsigned char)*p)) && sl < 10; p++)
				spec[sl++] = *p;
			if (*p != 'd')
				return -1;
			memcpy(spec + sl, "lld", 4);
			snprintf(num, sizeof num, spec, (long long)n);
			if (k + strlen(num) >= len)
				return -1;
			memcpy(buf + k, num, strlen(num));
			k += strlen(num);
		}
	}
	if (*p != '\0')
		return -1;
	buf[k] = '\0';
	return 0;
}

static int
count_conv(const char *t)
{
	int n = 0;

	for (; *t; t++)
		if (*t == '%') {
			if (t[1] == '%')
				t++;
			else
				n++;
		}
	return n;
}

static int
parse_views(const char *arg, scene *sc)
{
	static const char *const names[] = { "front", "side", "top" };
	const char *p = arg;

	sc->nviews = 0;
	while (*p) {
		size_t len = strcspn(p, ",");
		int v, i;

		for (v = 0; v < 3 && !(strlen(names[v]) == len && strncmp(p, names[v], len) == 0); v++)
			;
		if (v == 3 || sc->nviews == MAX_PANELS)
			return -1;
		for (i = 0; i < sc->nviews; i++)
			if (sc->view[i] == v)
				return -1;
		sc->view[sc->nviews++] = v;
		p += len;
		if (*p == ',')
			p++;
	}
	return sc->nviews > 0 ? 0 : -1;
}

/* The command line, as read. */
typedef struct opts {
	const char *out;        /* -o, or NULL */
	int type;               /* O_*, 0 until settled */
	int force;
	int w, h;               /* 0 until settled */
	double fps;             /* 0: one picture per frame of the first stream */
	long long only;         /* --frame, or -1 */
} opts;

/* Settles the output's type (from -o's extension, else y4m) and size,
 * and checks them against each other and -o.  Returns 0, or EXIT_USAGE
 * after a message. */
static int
check_output(opts *op, int nviews)
{
	if (op->type == 0) {
		const char *ext = op->out != NULL ? strrchr(op->out, '.') : NULL;

		op->type = ext == NULL ? O_Y4M : strcmp(ext, ".png") == 0 ? O_PNG :
		    strcmp(ext, ".svg") == 0 ? O_SVG : strcmp(ext, ".pdf") == 0 ? O_PDF : O_Y4M;
	}
	if (op->w == 0) {
		op->w = 320 * nviews;
		op->h = 320;
	}
	if (op->w < 16 * nviews) {
		tool_error("invalid value '%dx%d' for --size: under 16 pixels per view", op->w, op->h);
		return EXIT_USAGE;
	}
	if (op->type == O_Y4M && (op->w % 2 || op->h % 2)) {
		tool_error("invalid value '%dx%d' for --size: video needs an even width and height",
		    op->w, op->h);
		return EXIT_USAGE;
	}
	if (op->type == O_PNG && (op->out == NULL || strcmp(op->out, "-") == 0 ||
	    count_conv(op->out) > 1)) {
		tool_error("PNG output needs -o FILE, with one %%d unless --frame is given");
		return EXIT_USAGE;
	}
	if (op->type == O_PNG && count_conv(op->out) == 1) {
		char tmp[4096];

		if (png_name(op->out, 0, tmp, sizeof tmp) < 0) {
			tool_error("invalid value '%s' for --output: only %%d may be used", op->out);
			return EXIT_USAGE;
		}
	}
	if (op->type == O_PNG && count_conv(op->out) == 0 && op->only < 0)
		op->only = 0;
	if (op->type == O_SVG && op->only < 0)
		op->only = 0;
	return 0;
}

/* Loads the NPATH streams PATH[] (standard input when none) into ST and
 * SC, with their bodies for --body, and picks the floor.  Returns 0, or
 * -1 after a message. */
static int
load_streams(scene *sc, stream st[2], int npath, char *path[])
{
	int i;

	for (i = 0; i < (npath ? npath : 1); i++) {
		if (load(&st[i], npath ? path[i] : "-") < 0)
			return -1;
		sc->s[i] = &st[i];
		sc->nstreams++;
		if (sc->body)
			avatar_fit(&sc->bodies[i], st[i].nj, st[i].parent, st[i].role, st[i].n,
			    (const float (*)[KSK_MAX_JOINTS][3])st[i].p);
	}
	sc->floor_y = st[0].floor_y;
	sc->have_floor = st[0].have_floor;
	/* Without a floor plane or world space, the lowest foot of either stream. */
	if (sc->nstreams == 2 && st[0].space != KSK_SPACE_WORLD && st[1].have_floor &&
	    (!sc->have_floor || st[1].floor_y < sc->floor_y)) {
		sc->floor_y = st[1].floor_y;
		sc->have_floor = 1;
	}
	return 0;
}

/* The output frames FIRST..LAST to draw, and the rate (op->fps): without
 * --fps, one picture per frame of the first stream (*NATIVE) at its rate.
 * Returns 0, or -1 after a message. */
static int
frame_range(const scene *sc, opts *op, int *native, int64_t *first, int64_t *last)
{
	const stream *st = sc->s[0];
	double dur = 0;
	int64_t nout;
	int i;

	*native = op->fps == 0;
	if (*native) {
		op->fps = st->rate > 0 ? st->rate : 30;
		if (fabs(op->fps - floor(op->fps + 0.5)) < 1e-3)
			op->fps = floor(op->fps + 0.5);
		nout = st->n;
	} else {
		for (i = 0; i < sc->nstreams; i++)
			dur = fmax(dur, sc->s[i]->f[sc->s[i]->n - 1].t);
		if (dur * op->fps > MAX_OUT_FRAMES) {
			tool_error("%.0f s at %g Hz would be more than %d frames", dur, op->fps,
			    MAX_OUT_FRAMES);
			return -1;
		}
		nout = (int64_t)floor(dur * op->fps + 1e-6) + 1;
	}
	if (op->only >= nout) {
		tool_error("no output frame %lld: there are %lld", op->only, (long long)nout);
		return -1;
	}
	*first = op->only >= 0 ? op->only : 0;
	*last = op->only >= 0 ? op->only : nout - 1;
	return 0;
}

/* Where the pictures go: one stream (SVG, PDF, y4m) or a PNG file each. */
typedef struct output {
	const opts *op;
	tool_out *o;            /* SVG, PDF and y4m */
	cairo_surface_t *surf;
	cairo_t *cr;
	unsigned char *yb, *ub, *vb;    /* y4m's planes */
} output;

/* Opens the output of OP and its drawing surface, and writes y4m's
 * header.  Returns an exit status, after a message when it is not 0. */
static int
output_open(output *ou, const opts *op)
{
	int w = op->w, h = op->h;

	memset(ou, 0, sizeof *ou);
	ou->op = op;
	if (op->type == O_SVG || op->type == O_PDF || op->type == O_Y4M) {
		int ost = tool_out_create(&ou->o, op->out,
		    op->type == O_Y4M || op->type == O_PDF, op->force);

		if (ost != 0)
			return ost;
	}
	if (op->type == O_SVG)
		ou->surf = cairo_svg_surface_create_for_stream(write_fp, tool_out_fp(ou->o), w, h);
	else if (op->type == O_PDF)
		ou->surf = cairo_pdf_surface_create_for_stream(write_fp, tool_out_fp(ou->o), w, h);
	else
		ou->surf = cairo_image_surface_create(CAIRO_FORMAT_RGB24, w, h);
	if (cairo_surface_status(ou->surf) != CAIRO_STATUS_SUCCESS) {
		tool_error("cannot make a %dx%d picture: %s", w, h,
		    cairo_status_to_string(cairo_surface_status(ou->surf)));
		return EXIT_DATA;
	}
	ou->cr = cairo_create(ou->surf);
	if (op->type == O_Y4M) {
		ou->yb = malloc((size_t)w * h);
		ou->ub = malloc((size_t)(w / 2) * (h / 2));
		ou->vb = malloc((size_t)(w / 2) * (h / 2));
		if (ou->yb == NULL || ou->ub == NULL || ou->vb == NULL) {
			tool_error("out of memory");
			return EXIT_DATA;
		}
		if (op->fps == floor(op->fps))
			fprintf(tool_out_fp(ou->o), "YUV4MPEG2 W%d H%d F%.0f:1 Ip A1:1 C420jpeg\n",
			    w, h, op->fps);
		else
			fprintf(tool_out_fp(ou->o), "YUV4MPEG2 W%d H%d F%.0f:1000 Ip A1:1 C420jpeg\n",
			    w, h, op->fps * 1000);
	}
	return EXIT_SUCCESS;
}

/* Writes the picture drawn as output frame K to its PNG file.  Returns an
 * exit status, after a message when it is not 0. */
static int
put_png(output *ou, int64_t k)
{
	const char *out = ou->op->out;
	char name[4096];
	tool_out *po;
	cairo_status_t cs;

	if (count_conv(out) == 0)
		snprintf(name, sizeof name, "%s", out);
	else if (png_name(out, k, name, sizeof name) < 0) {
		tool_error("invalid value '%s' for --output: only %%d may be used", out);
		return EXIT_USAGE;
	}
	if ((po = tool_out_open(name, 1, 1)) == NULL)
		return EXIT_DATA;
	cs = cairo_surface_write_to_png_stream(ou->surf, write_fp, tool_out_fp(po));
	if (cs != CAIRO_STATUS_SUCCESS) {
		tool_error("%s: %s", name, cairo_status_to_string(cs));
		tool_out_discard(po);
		return EXIT_DATA;
	}
	return tool_out_commit(po) < 0 ? EXIT_DATA : EXIT_SUCCESS;
}

/* Puts the picture drawn as output frame K out: a PDF page, a y4m frame
 * or a PNG file (an SVG is its one picture).  Returns an exit status,
 * after a message when it is not 0. */
static int
output_put(output *ou, int64_t k)
{
	const opts *op = ou->op;

	if (cairo_status(ou->cr) != CAIRO_STATUS_SUCCESS) {
		tool_error("drawing failed: %s", cairo_status_to_string(cairo_status(ou->cr)));
		return EXIT_DATA;
	}
	if (op->type == O_PDF)
		cairo_show_page(ou->cr);
	else if (op->type == O_Y4M) {
		if (put_y4m(tool_out_fp(ou->o), ou->surf, op->w, op->h, ou->yb, ou->ub, ou->vb) < 0) {
			tool_syserror("%s: write error", tool_out_name(ou->o));
			return EXIT_DATA;
		}
	} else if (op->type == O_PNG)
		return put_png(ou, k);
	return EXIT_SUCCESS;
}

/* Completes the surface and commits the output.  Returns an exit status,
 * after a message when it is not 0. */
static int
output_finish(output *ou)
{
	const char *out = ou->op->out;

	cairo_destroy(ou->cr);
	ou->cr = NULL;
	cairo_surface_finish(ou->surf);
	if (cairo_surface_status(ou->surf) != CAIRO_STATUS_SUCCESS) {
		tool_error("%s: %s", out != NULL ? out : "<stdout>",
		    cairo_status_to_string(cairo_surface_status(ou->surf)));
		return EXIT_DATA;
	}
	if (ou->o != NULL) {
		tool_out *oo = ou->o;

		ou->o = NULL;
		if (tool_out_commit(oo) < 0)
			return EXIT_DATA;
	}
	return EXIT_SUCCESS;
}

/* Lets go of OU, discarding an output not committed. */
static void
output_free(output *ou)
{
	if (ou->cr != NULL)
		cairo_destroy(ou->cr);
	if (ou->surf != NULL)
		cairo_surface_destroy(ou->surf);
	if (ou->o != NULL)
		tool_out_discard(ou->o);
	free(ou->yb);
	free(ou->ub);
	free(ou->vb);
}

/*
 * Lets go of cairo's font caches and fontconfig's (loaded by cairo,
 * so looked up rather than linked), so leak checkers see only ours.
 */
static void
free_font_caches(void)
{
	void *sym = dlsym(RTLD_DEFAULT, "FcFini");
	void (*fini)(void);

	cairo_debug_reset_static_data();
	if (sym != NULL) {
		memcpy(&fini, &sym, sizeof fini);
		fini();
	}
}

int
main(int argc, char *argv[])
{
	static const struct option longopts[] = {
		{ "views", required_argument, NULL, 'v' },
		{ "size", required_argument, NULL, 's' },
		{ "type", required_argument, NULL, 'T' },
		{ "fps", required_argument, NULL, 'F' },
		{ "frame", required_argument, NULL, 'n' },
		{ "caption", no_argument, NULL, 'c' },
		{ "body", no_argument, NULL, 'b' },
		TOOL_LONGOPT_OUTPUT, TOOL_LONGOPT_FORCE,
		{ "max-frames", required_argument, NULL, 'M' },
		TOOL_LONGOPTS_END
	};
	opts op = { NULL, 0, 0, 0, 0, 0, -1 };
	int c, status = EXIT_DATA, i, native;
	int64_t k, first, last;
	scene sc;
	stream st[2];
	output ou;

	tool_init(argc, argv);
	memset(&sc, 0, sizeof sc);
	memset(st, 0, sizeof st);
	memset(&ou, 0, sizeof ou);
	sc.nviews = 3;
	sc.view[0] = V_FRONT;
	sc.view[1] = V_SIDE;
	sc.view[2] = V_TOP;
	while ((c = getopt_long(argc, argv, "v:s:T:F:n:cbo:fhV", longopts, NULL)) != -1) {
		switch (c) {
		case 'v':
			if (parse_views(optarg, &sc) < 0) {
				tool_error("invalid value '%s' for --views: not a list of front, side, top", optarg);
				return EXIT_USAGE;
			}
			break;
		case 's': {
			char extra;

			if (sscanf(optarg, "%dx%d%c", &op.w, &op.h, &extra) != 2 || op.w < 16 ||
			    op.h < 16 || op.w > MAX_DIM || op.h > MAX_DIM) {
				tool_error("invalid value '%s' for --size: not WxH, 16 to %d each", optarg, MAX_DIM);
				return EXIT_USAGE;
			}
			break;
		}
		case 'T':
			op.type = strcmp(optarg, "png") == 0 ? O_PNG : strcmp(optarg, "svg") == 0 ? O_SVG :
			    strcmp(optarg, "pdf") == 0 ? O_PDF : strcmp(optarg, "y4m") == 0 ? O_Y4M : -1;
			if (op.type < 0) {
				tool_error("invalid value '%s' for --type: not png, svg, pdf or y4m", optarg);
				return EXIT_USAGE;
			}
			break;
		case 'F': op.fps = opt_double("fps", optarg, 0.1, 1000); break;
		case 'n': op.only = opt_long("frame", optarg, 0, 1L << 30); break;
		case 'c': sc.caption = 1; break;
		case 'b': sc.body = 1; break;
		case 'M': max_frames = opt_long("max-frames", optarg, 1, 100000000L); break;
		default: tool_std_option(c, &op.out, &op.force, usage); break;
		}
	}
	argc -= optind;
	argv += optind;
	if (argc > 2)
		usage(stderr, EXIT_USAGE);
	if ((status = check_output(&op, sc.nviews)) != 0)
		return status;
	status = EXIT_DATA;
	sc.w = op.w;
	sc.h = op.h;
	if (load_streams(&sc, st, argc, argv) < 0 || frame_range(&sc, &op, &native, &first, &last) < 0)
		goto done;
	fit(&sc);
	if ((status = output_open(&ou, &op)) != EXIT_SUCCESS)
		goto done;
	for (k = first; k <= last && status == EXIT_SUCCESS; k++) {
		double t = native ? st[0].f[k].t : k / op.fps;

		for (i = 0; i < sc.nstreams; i++)
			sample(&st[i], t);
		draw(ou.cr, &sc, k, t);
		status = output_put(&ou, k);
	}
	if (status == EXIT_SUCCESS)
		status = output_finish(&ou);
done:
	output_free(&ou);
	for (i = 0; i < 2; i++) {
		free(st[i].f);
		free(st[i].p);
	}
	free_font_caches();
	return status;
}
