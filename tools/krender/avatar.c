/* SPDX-License-Identifier: MIT */
/* krender/avatar.c - the shaded volumetric body of krender --body */
#include <config.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avatar.h"

#define MAX_SPH 5               /* spheres in one solid */
#define MAX_SOLIDS (KSK_MAX_JOINTS + 8)
#define HULL_SEG 20             /* points per circle in a hull of 3 or more */
#define FLOOR_K 0.22            /* the floor band's foreshortening */
#define FLOOR_HALF 1500.0       /* the band covers this many mm either side */

/* The light, in pixel space (x right, y down, z towards the viewer). */
static const double LIGHT[3] = { -0.42, -0.52, 0.74 };
/* Shadows fall this far right (H) and away (D) per mm of height. */
#define SHADOW_H 0.25
#define SHADOW_D 0.3

typedef struct solid {
	int n;
	double c[MAX_SPH][3];   /* world mm */
	double r[MAX_SPH];      /* mm */
	int ball;               /* shaded as a sphere, not a cylinder */
	int axis0, axis1;       /* spheres whose line is the cylinder's axis */
	double tint;            /* towards white: right side lighter */
	double depth;
} solid;

int
avatar_role(const char *name)
{
	static const char *const names[AV_NROLES] = {
		"", "head", "neck", "torso", "l_shoulder", "r_shoulder", "l_elbow",
		"r_elbow", "l_hand", "r_hand", "l_hip", "r_hip", "l_knee", "r_knee",
		"l_foot", "r_foot"
	};
	int i;

	for (i = 1; i < AV_NROLES; i++)
		if (strcmp(name, names[i]) == 0)
			return i;
	return AV_OTHER;
}

static double
clampd(double v, double lo, double hi)
{
	return !(v >= lo) ? lo : v > hi ? hi : v;
}

static int
is_trunk(int role)
{
	return role == AV_NECK || role == AV_TORSO || role == AV_L_SHOULDER ||
	    role == AV_R_SHOULDER || role == AV_L_HIP || role == AV_R_HIP;
}

static double
dist3(const float a[3], const float b[3])
{
	double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];

	return sqrt(dx * dx + dy * dy + dz * dz);
}

/* The mean over P of the distance between joints A and B, or 0. */
static double
mean_dist(int64_t n, const float (*p)[KSK_MAX_JOINTS][3], int a, int b)
{
	double sum = 0;
	int64_t i, k = 0;

	if (a < 0 || b < 0)
		return 0;
	for (i = 0; i < n; i++) {
		double d = dist3(p[i][a], p[i][b]);

		if (isfinite(d) && d < 5000) {
			sum += d;
			k++;
		}
	}
	return k > 0 ? sum / k : 0;
}

/*
 * Widths as fractions of bone lengths, from adult proportions (upper arm
 * 280 mm and 45 mm thick at the shoulder, thigh 430 mm and 75 mm at the
 * hip ...), each clamped so that a bad bone cannot make a giant.
 */
void
avatar_fit(avatar_body *b, int nj, const int parent[], const int role[], int64_t n,
    const float (*p)[KSK_MAX_JOINTS][3])
{
	int j;
	double shin, fore, span_s, span_h, neck;

	memset(b, 0, sizeof *b);
	b->nj = nj;
	for (j = 0; j < AV_NROLES; j++)
		b->at[j] = -1;
	for (j = 0; j < nj; j++) {
		b->parent[j] = parent[j];
		b->role[j] = role[j];
		if (role[j] != AV_OTHER && b->at[role[j]] < 0)
			b->at[role[j]] = j;
	}
	for (j = 0; j < nj; j++) {
		double f0 = 0.12, f1 = 0.10, len;

		len = b->len[j] = parent[j] >= 0 ? mean_dist(n, p, j, parent[j]) : 0;
		switch (role[j]) {
		case AV_L_ELBOW: case AV_R_ELBOW: f0 = 0.16; f1 = 0.12; break;
		case AV_L_HAND: case AV_R_HAND: f0 = 0.13; f1 = 0.09; break;
		case AV_L_KNEE: case AV_R_KNEE: f0 = 0.17; f1 = 0.12; break;
		case AV_L_FOOT: case AV_R_FOOT: f0 = 0.12; f1 = 0.085; break;
		case AV_HEAD: f0 = f1 = 0.2; break;
		}
		b->r0[j] = clampd(f0 * len, 6, 120);
		b->r1[j] = clampd(f1 * len, 5, 100);
	}
	shin = fmax(b->at[AV_L_FOOT] >= 0 ? b->len[b->at[AV_L_FOOT]] : 0,
	    b->at[AV_R_FOOT] >= 0 ? b->len[b->at[AV_R_FOOT]] : 0);
	fore = fmax(b->at[AV_L_HAND] >= 0 ? b->len[b->at[AV_L_HAND]] : 0,
	    b->at[AV_R_HAND] >= 0 ? b->len[b->at[AV_R_HAND]] : 0);
	span_s = mean_dist(n, p, b->at[AV_L_SHOULDER], b->at[AV_R_SHOULDER]);
	span_h = mean_dist(n, p, b->at[AV_L_HIP], b->at[AV_R_HIP]);
	neck = mean_dist(n, p, b->at[AV_HEAD], b->at[AV_NECK]);
	if (shin == 0)
		shin = 420;
	if (fore == 0)
		fore = 250;
	if (span_s == 0)
		span_s = 340;
	if (span_h == 0)
		span_h = 0.6 * span_s;
	if (neck == 0)
		neck = 220;
	b->head_r = clampd(fmax(0.5 * neck, 0.22 * shin), 60, 140);
	b->neck_r = clampd(0.22 * neck, 25, 70);
	b->hand_r = clampd(0.17 * fore, 18, 60);
	b->shoulder_r = clampd(0.17 * span_s, 30, 90);
	b->torso_r = clampd(0.36 * span_s, 50, 150);
	b->hip_r = clampd(0.45 * span_h, 40, 110);
	b->ankle_r = clampd(0.095 * shin, 18, 60);
	b->toe_r = clampd(0.06 * shin, 12, 40);
	b->foot_len = clampd(0.48 * shin, 100, 300);
}

static const float *
at(const avatar_body *b, const float pose[][3], int role)
{
	int j = b->at[role];

	if (j < 0 || !isfinite(pose[j][0]) || !isfinite(pose[j][1]) || !isfinite(pose[j][2]))
		return NULL;
	return pose[j];
}

/* Depth: world mm along the way the view looks, larger is farther. */
static double
depth_of(int view, const double c[3])
{
	return view == AV_FRONT ? c[2] : view == AV_SIDE ? -c[0] : -c[1];
}

static void
project(const avatar_view *v, const double c[3], double *x, double *y)
{
	double h = v->view == AV_SIDE ? c[2] : c[0];
	double vv = v->view == AV_TOP ? c[2] : c[1];

	*x = v->x0 + h * v->scale;
	*y = v->y0 - vv * v->scale;
}

/* The horizontal way the body faces, up x right (as krender's nose). */
static int
facing(const avatar_body *b, const float pose[][3], double fw[3])
{
	const float *nk = at(b, pose, AV_NECK), *to = at(b, pose, AV_TORSO);
	const float *l = at(b, pose, AV_L_HIP), *r = at(b, pose, AV_R_HIP);
	double up[3], rt[3], n;
	int k;

	if (l == NULL || r == NULL) {
		l = at(b, pose, AV_L_SHOULDER);
		r = at(b, pose, AV_R_SHOULDER);
	}
	if (nk == NULL || to == NULL || l == NULL || r == NULL)
		return -1;
	for (k = 0; k < 3; k++) {
		up[k] = nk[k] - to[k];
		rt[k] = r[k] - l[k];
	}
	fw[0] = up[1] * rt[2] - up[2] * rt[1];
	fw[1] = 0;
	fw[2] = up[0] * rt[1] - up[1] * rt[0];
	n = hypot(fw[0], fw[2]);
	if (!(n > 1e-6))
		return -1;
	fw[0] /= n;
	fw[2] /= n;
	return 0;
}

static void
add_sph(solid *s, const float *p, const double *pd, double r)
{
	int k;

	for (k = 0; k < 3; k++)
		s->c[s->n][k] = p != NULL ? p[k] : pd[k];
	s->r[s->n++] = r;
}

/* The body's solids in POSE; returns their number. */
static int
build(const avatar_body *b, const float pose[][3], solid *out)
{
	int j, n = 0, k, side;
	double fw[3];
	int have_fw = facing(b, pose, fw) == 0;
	const float *head = at(b, pose, AV_HEAD);

	/* Limbs and neck: a tapered capsule per bone outside the trunk. */
	for (j = 0; j < b->nj; j++) {
		int p = b->parent[j];
		solid *s = &out[n];

		if (p < 0 || (is_trunk(b->role[j]) && is_trunk(b->role[p])) ||
		    !isfinite(pose[j][0] + pose[j][1] + pose[j][2]) ||
		    !isfinite(pose[p][0] + pose[p][1] + pose[p][2]))
			continue;
		memset(s, 0, sizeof *s);
		if (b->role[j] == AV_HEAD) {
			add_sph(s, pose[p], NULL, b->neck_r);
			add_sph(s, pose[j], NULL, b->neck_r * 0.9);
		} else {
			add_sph(s, pose[p], NULL, b->r0[j]);
			add_sph(s, pose[j], NULL, b->r1[j]);
		}
		s->axis1 = 1;
		s->tint = b->role[j] == AV_R_ELBOW || b->role[j] == AV_R_HAND ||
		    b->role[j] == AV_R_KNEE || b->role[j] == AV_R_FOOT ? 0.4 : 0;
		n++;
	}
	/*
	 * The trunk: a chest (shoulders, the neck's base, the torso joint) and
	 * a pelvis (hips and torso joint), so that the waist narrows.
	 */
	for (side = 0; side < 2; side++) {
		const float *l = at(b, pose, side ? AV_L_HIP : AV_L_SHOULDER);
		const float *r = at(b, pose, side ? AV_R_HIP : AV_R_SHOULDER);
		const float *to = at(b, pose, AV_TORSO), *nk = at(b, pose, AV_NECK);
		double rr = side ? b->hip_r : b->shoulder_r;
		solid *s = &out[n];

		memset(s, 0, sizeof *s);
		if (l != NULL)
			add_sph(s, l, NULL, rr);
		if (r != NULL)
			add_sph(s, r, NULL, rr);
		if (to != NULL)
			add_sph(s, to, NULL, b->torso_r);
		if (side == 0 && nk != NULL)
			add_sph(s, nk, NULL, b->neck_r * 1.4);
		if (s->n < 2)
			continue;
		/* the axis runs down the body: first sphere to the torso's */
		s->axis0 = 0;
		s->axis1 = to != NULL && l != NULL && r != NULL ? 2 : 1;
		n++;
	}
	/* Hands and head: balls; a nose shows the way the head faces. */
	for (side = 0; side < 2; side++) {
		const float *h = at(b, pose, side ? AV_R_HAND : AV_L_HAND);

		if (h != NULL) {
			memset(&out[n], 0, sizeof out[n]);
			add_sph(&out[n], h, NULL, b->hand_r);
			out[n].ball = 1;
			out[n].tint = side ? 0.4 : 0;
			n++;
		}
	}
	if (head != NULL) {
		memset(&out[n], 0, sizeof out[n]);
		add_sph(&out[n], head, NULL, b->head_r);
		out[n].ball = 1;
		n++;
		if (have_fw) {
			double nose[3];

			for (k = 0; k < 3; k++)
				nose[k] = head[k] + fw[k] * 0.9 * b->head_r;
			nose[1] -= 0.1 * b->head_r;
			memset(&out[n], 0, sizeof out[n]);
			add_sph(&out[n], NULL, nose, 0.28 * b->head_r);
			out[n].ball = 1;
			n++;
		}
	}
	/* Feet: heel, ankle and toe, the toe on the way the body faces. */
	for (side = 0; have_fw && side < 2; side++) {
		const float *a = at(b, pose, side ? AV_R_FOOT : AV_L_FOOT);
		double heel[3], toe[3];
		solid *s = &out[n];

		if (a == NULL)
			continue;
		memset(s, 0, sizeof *s);
		for (k = 0; k < 3; k++) {
			heel[k] = a[k] - fw[k] * 0.2 * b->foot_len;
			toe[k] = a[k] + fw[k] * 0.8 * b->foot_len;
		}
		heel[1] -= 0.35 * b->ankle_r;
		toe[1] -= b->ankle_r - b->toe_r;
		add_sph(s, NULL, heel, b->ankle_r * 0.9);
		add_sph(s, a, NULL, b->ankle_r);
		add_sph(s, NULL, toe, b->toe_r);
		s->axis0 = 0;
		s->axis1 = 2;
		s->tint = side ? 0.4 : 0;
		n++;
	}
	return n;
}

static int
by_depth(const void *a, const void *b)
{
	double da = ((const solid *)a)->depth, db = ((const solid *)b)->depth;

	return da > db ? -1 : da < db ? 1 : 0;
}

static double
cross2(const double o[2], const double a[2], const double b[2])
{
	return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
}

static int
cmp_pt(const void *a, const void *b)
{
	const double *p = a, *q = b;

	return p[0] < q[0] ? -1 : p[0] > q[0] ? 1 : p[1] < q[1] ? -1 : p[1] > q[1];
}

/*
 * The outline of the circles (X[i], Y[i], R[i]) as a new sub-path, always
 * turning the same way (the way cairo_arc() does), so that a fill of many
 * with the nonzero rule covers their union once.
 */
static void
hull_path(cairo_t *cr, int n, const double *x, const double *y, const double *r)
{
	double pt[MAX_SPH * HULL_SEG][2], hull[MAX_SPH * HULL_SEG * 2][2];
	int i, k, m = 0, h = 0, lo;

	cairo_new_sub_path(cr);
	if (n == 1) {
		cairo_arc(cr, x[0], y[0], r[0], 0, 2 * M_PI);
		cairo_close_path(cr);
		return;
	}
	if (n == 2) {
		/* a tapered capsule: two arcs joined by the outer tangents */
		double dx = x[1] - x[0], dy = y[1] - y[0], d = hypot(dx, dy), th, be;

		if (d <= fabs(r[1] - r[0]) + 1e-9) {
			k = r[1] > r[0];
			cairo_arc(cr, x[k], y[k], r[k], 0, 2 * M_PI);
			cairo_close_path(cr);
			return;
		}
		th = atan2(dy, dx);
		be = acos((r[0] - r[1]) / d);
		cairo_arc(cr, x[0], y[0], r[0], th + be, th + 2 * M_PI - be);
		cairo_arc(cr, x[1], y[1], r[1], th - be, th + be);
		cairo_close_path(cr);
		return;
	}
	for (i = 0; i < n; i++)
		for (k = 0; k < HULL_SEG; k++) {
			double a = 2 * M_PI * k / HULL_SEG;

			/* a polygon around the circle, not inside it */
			pt[m][0] = x[i] + r[i] / cos(M_PI / HULL_SEG) * cos(a);
			pt[m][1] = y[i] + r[i] / cos(M_PI / HULL_SEG) * sin(a);
			m++;
		}
	/* Andrew's monotone chain */
	qsort(pt, (size_t)m, sizeof pt[0], cmp_pt);
	for (i = 0; i < m; i++) {
		while (h >= 2 && cross2(hull[h - 2], hull[h - 1], pt[i]) <= 0)
			h--;
		memcpy(hull[h++], pt[i], sizeof pt[i]);
	}
	for (i = m - 2, lo = h + 1; i >= 0; i--) {
		while (h >= lo && cross2(hull[h - 2], hull[h - 1], pt[i]) <= 0)
			h--;
		memcpy(hull[h++], pt[i], sizeof pt[i]);
	}
	for (i = 0; i + 1 < h; i++)
		(i == 0 ? cairo_move_to : cairo_line_to)(cr, hull[i][0], hull[i][1]);
	cairo_close_path(cr);
}

/* Lambert plus a little specular, for the cosine D of normal and light. */
static void
shade_d(const double rgb[3], double tint, double d, double out[3])
{
	double i = 0.38 + 0.62 * fmax(0, d), sp = pow(fmax(0, d), 24) * 0.35;
	int k;

	for (k = 0; k < 3; k++) {
		double base = rgb[k] + (1 - rgb[k]) * tint;

		out[k] = fmin(1, base * i + sp);
	}
}

static void
shade(const double rgb[3], double tint, const double nrm[3], double out[3])
{
	shade_d(rgb, tint, nrm[0] * LIGHT[0] + nrm[1] * LIGHT[1] + nrm[2] * LIGHT[2], out);
}

static void
fill_solid(cairo_t *cr, const solid *s, const avatar_view *v, const double rgb[3])
{
	double x[MAX_SPH], y[MAX_SPH], r[MAX_SPH], col[3], edge[3];
	cairo_pattern_t *pat;
	int i, k;

	for (i = 0; i < s->n; i++) {
		project(v, s->c[i], &x[i], &y[i]);
		r[i] = s->r[i] * v->scale;
	}
	cairo_new_path(cr);
	hull_path(cr, s->n, x, y, r);
	if (s->ball) {
		/* a sphere: brightest where the normal meets the light */
		double hx = x[0] + LIGHT[0] * r[0] * 0.6, hy = y[0] + LIGHT[1] * r[0] * 0.6;

		pat = cairo_pattern_create_radial(hx, hy, 0, x[0], y[0], r[0]);
		for (k = 0; k <= 4; k++) {
			shade_d(rgb, s->tint, cos(1.75 * k / 4.0), col);
			cairo_pattern_add_color_stop_rgb(pat, k / 4.0, col[0], col[1], col[2]);
		}
	} else {
		/* a cylinder: the normal turns across the axis */
		double ax = x[s->axis1] - x[s->axis0], ay = y[s->axis1] - y[s->axis0];
		double an = hypot(ax, ay), nx, ny, w = 0, cx = 0, cy = 0;

		if (an < 1e-9) {
			ax = 0;
			ay = 1;
			an = 1;
		}
		nx = -ay / an;
		ny = ax / an;
		for (i = 0; i < s->n; i++) {
			cx += x[i] / s->n;
			cy += y[i] / s->n;
		}
		for (i = 0; i < s->n; i++)
			w = fmax(w, fabs((x[i] - cx) * nx + (y[i] - cy) * ny) + r[i]);
		pat = cairo_pattern_create_linear(cx - nx * w, cy - ny * w, cx + nx * w, cy + ny * w);
		for (k = 0; k <= 8; k++) {
			double t = -1 + k / 4.0, nrm[3];

			t = fmax(-0.999, fmin(0.999, t));
			nrm[0] = t * nx;
			nrm[1] = t * ny;
			nrm[2] = sqrt(1 - t * t);
			shade(rgb, s->tint, nrm, col);
			cairo_pattern_add_color_stop_rgb(pat, k / 8.0, col[0], col[1], col[2]);
		}
	}
	cairo_set_source(cr, pat);
	cairo_fill_preserve(cr);
	cairo_pattern_destroy(pat);
	for (k = 0; k < 3; k++)
		edge[k] = (rgb[k] + (1 - rgb[k]) * s->tint) * 0.45;
	cairo_set_source_rgb(cr, edge[0], edge[1], edge[2]);
	cairo_set_line_width(cr, 0.8);
	cairo_stroke(cr);
}

double
avatar_depth_centre(const avatar_body *b, const float pose[][3], int view)
{
	double c[3] = { 0, 0, 0 };
	int j, k, n = 0;

	for (j = 0; j < b->nj; j++) {
		if (!isfinite(pose[j][0] + pose[j][1] + pose[j][2]))
			continue;
		for (k = 0; k < 3; k++)
			c[k] += pose[j][k];
		n++;
	}
	if (n == 0)
		return 0;
	for (k = 0; k < 3; k++)
		c[k] /= n;
	return depth_of(view, c);
}

/* The pixel of the floor point at H (view axis) and depth D. */
static void
floor_px(const avatar_view *v, double h, double d, double depth_mm, double *x, double *y)
{
	*x = v->x0 + h * v->scale;
	*y = v->y0 - v->floor_y * v->scale + (depth_mm - d) * v->scale * FLOOR_K;
}

void
avatar_floor(cairo_t *cr, const avatar_view *v, double depth_mm)
{
	double h0, h1, d, g, x0, y0, x1, y1, step = 500;
	int n;

	if (v->view == AV_TOP || !v->have_floor || !(v->scale > 0) || !isfinite(depth_mm))
		return;
	h0 = (v->px0 - v->x0) / v->scale;
	h1 = (v->px1 - v->x0) / v->scale;
	if (!isfinite(h0) || !isfinite(h1))
		return;
	floor_px(v, h0, depth_mm + FLOOR_HALF, depth_mm, &x0, &y0);
	floor_px(v, h1, depth_mm - FLOOR_HALF, depth_mm, &x1, &y1);
	cairo_save(cr);
	cairo_rectangle(cr, x0, y0, x1 - x0, y1 - y0);
	cairo_set_source_rgba(cr, 0.86, 0.86, 0.82, 0.6);
	cairo_fill(cr);
	cairo_set_source_rgba(cr, 0.74, 0.74, 0.71, 0.8);
	cairo_set_line_width(cr, 0.7);
	/* at most a few hundred lines whatever the coordinates */
	for (g = floor(h0 / step) * step, n = 0; g <= h1 && n < 400; g += step, n++) {
		floor_px(v, g, depth_mm + FLOOR_HALF, depth_mm, &x0, &y0);
		floor_px(v, g, depth_mm - FLOOR_HALF, depth_mm, &x1, &y1);
		cairo_move_to(cr, x0, y0);
		cairo_line_to(cr, x1, y1);
	}
	for (d = -FLOOR_HALF; d <= FLOOR_HALF; d += step) {
		floor_px(v, h0, depth_mm + d, depth_mm, &x0, &y0);
		floor_px(v, h1, depth_mm + d, depth_mm, &x1, &y1);
		cairo_move_to(cr, x0, y0);
		cairo_line_to(cr, x1, y1);
	}
	cairo_stroke(cr);
	cairo_restore(cr);
}

void
avatar_shadow(cairo_t *cr, const avatar_body *b, const float pose[][3],
    const avatar_view *v, double depth_mm)
{
	solid s[MAX_SOLIDS];
	int n, i, k;

	if (!v->have_floor || !(v->scale > 0) || !isfinite(depth_mm))
		return;
	n = build(b, pose, s);
	/*
	 * One path of every solid's shadow, filled once, so that overlaps do
	 * not darken (a group would do the same, but cairo's SVG surface
	 * leaks every group painted with an alpha).
	 */
	cairo_save(cr);
	cairo_new_path(cr);
	for (i = 0; i < n; i++) {
		double x[MAX_SPH] = { 0 }, y[MAX_SPH] = { 0 }, r[MAX_SPH] = { 0 };

		for (k = 0; k < s[i].n; k++) {
			const double *c = s[i].c[k];
			double up = fmax(0, c[1] - v->floor_y), g[3];

			/*
			 * The light comes from the upper left of every view, so the
			 * shadow falls to the right and, in the top view, down.
			 */
			g[0] = c[0] + (v->view == AV_SIDE ? -SHADOW_D : SHADOW_H) * up;
			g[1] = v->floor_y;
			g[2] = c[2] + (v->view == AV_FRONT ? SHADOW_D : v->view == AV_SIDE ?
			    SHADOW_H : -SHADOW_H) * up;
			r[k] = s[i].r[k] * v->scale;
			if (v->view == AV_TOP) {
				project(v, g, &x[k], &y[k]);
			} else {
				floor_px(v, v->view == AV_SIDE ? g[2] : g[0], depth_of(v->view, g),
				    depth_mm, &x[k], &y[k]);
			}
		}
		if (v->view != AV_TOP) {
			/* the floor is foreshortened: circles become ellipses */
			double base = y[0];

			cairo_save(cr);
			cairo_translate(cr, 0, base);
			cairo_scale(cr, 1, FLOOR_K);
			for (k = 0; k < s[i].n; k++)
				y[k] = (y[k] - base) / FLOOR_K;
			hull_path(cr, s[i].n, x, y, r);
			cairo_restore(cr);
		} else {
			hull_path(cr, s[i].n, x, y, r);
		}
	}
	cairo_set_fill_rule(cr, CAIRO_FILL_RULE_WINDING);
	cairo_set_source_rgba(cr, 0.1, 0.1, 0.1, 0.35);
	cairo_fill(cr);
	cairo_restore(cr);
}

void
avatar_draw(cairo_t *cr, const avatar_body *b, const float pose[][3],
    const int8_t contact[2], const avatar_view *v, const double rgb[3])
{
	solid s[MAX_SOLIDS];
	int n, i, k;

	if (!(v->scale > 0))
		return;
	n = build(b, pose, s);
	for (i = 0; i < n; i++) {
		double c[3] = { 0, 0, 0 };

		for (k = 0; k < s[i].n; k++) {
			c[0] += s[i].c[k][0] / s[i].n;
			c[1] += s[i].c[k][1] / s[i].n;
			c[2] += s[i].c[k][2] / s[i].n;
		}
		s[i].depth = depth_of(v->view, c);
	}
	qsort(s, (size_t)n, sizeof s[0], by_depth);
	cairo_save(cr);
	cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
	for (i = 0; i < n; i++)
		fill_solid(cr, &s[i], v, rgb);
	/* Feet in contact: krender's red disc, drawn over the body. */
	for (k = 0; k < 2; k++) {
		const float *f = at(b, pose, k ? AV_R_FOOT : AV_L_FOOT);
		double c[3], x, y;

		if (f == NULL || contact[k] != KSK_CONTACT_YES)
			continue;
		c[0] = f[0];
		c[1] = f[1];
		c[2] = f[2];
		project(v, c, &x, &y);
		cairo_new_path(cr);
		/* krender's 6 pixels, smaller on a small body */
		cairo_arc(cr, x, y, clampd(0.9 * b->ankle_r * v->scale, 3.5, 6), 0, 2 * M_PI);
		cairo_set_source_rgb(cr, 0.85, 0.1, 0.1);
		cairo_fill_preserve(cr);
		cairo_set_source_rgb(cr, rgb[0], rgb[1], rgb[2]);
		cairo_set_line_width(cr, 1.5);
		cairo_stroke(cr);
	}
	cairo_restore(cr);
}
