/* SPDX-License-Identifier: MIT */
/* kfloor/plane.c - kfloor's floor fit: contact points, planes, bootstrap, verdict (plane.h) */
#include <config.h>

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
#include "spool-error.h"
#include "stats.h"
#include "plane.h"

const char *const fallback_name[] = { "no", "collinear", "few", "ransac", "tilted", "small",
	"sensor-tilted", "no-sensor" };

static int
pts_add(struct points *P, vec3 p)
{
	if (spool_put(&P->sp, P->n, &p) < 0)
		return spool_error(SPOOL_WRITE);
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
		return spool_error(SPOOL_READ);
	return (long)m;
}

static int
pts_get(struct points *P, size_t i, vec3 *p)
{
	return spool_get(&P->sp, i, p) < 0 ? spool_error(SPOOL_READ) : 0;
}

/* Whether P is selected: all points when SEL is NULL, else those within
 * TOL of the plane SEL. */
static int
selected(const struct plane *sel, double tol, vec3 p)
{
	return sel == NULL || fabs(v3_dot(sel->n, p) + sel->d) <= tol;
}

/*
 * Sums over the selected points, by pts_each(): their number and sum;
 * their scatter about C (psum_scatter); their squared distances from PL
 * (psum_dist).  A[][] is 8 x 8 for sym_eigen().
 */
struct psum {
	size_t n;
	vec3 s;
	vec3 c;
	double a[8][8];
	const struct plane *pl;
	double e;
};

static void
psum_add(struct psum *ps, vec3 p)
{
	ps->s = v3_add(ps->s, p);
	ps->n++;
}

static void
psum_scatter(struct psum *ps, vec3 p)
{
	vec3 q = v3_sub(p, ps->c);
	double u[3];
	int r, l;

	u[0] = q.x, u[1] = q.y, u[2] = q.z;
	for (r = 0; r < 3; r++)
		for (l = 0; l < 3; l++)
			ps->a[r][l] += u[r] * u[l];
}

static void
psum_dist(struct psum *ps, vec3 p)
{
	double h = v3_dot(ps->pl->n, p) + ps->pl->d;

	ps->e += h * h;
}

/* Calls FN(PS, p) for every point p that SEL selects within TOL (see
 * selected()), in order.  Returns 0, or -1 after a message. */
static int
pts_each(struct points *P, const struct plane *sel, double tol,
    void (*fn)(struct psum *, vec3), struct psum *ps)
{
	size_t i;
	long k, len;

	for (i = 0; i < P->n; i += (size_t)len) {
		if ((len = pts_chunk(P, i)) < 0)
			return -1;
		for (k = 0; k < len; k++)
			if (selected(sel, tol, P->buf[k]))
				fn(ps, P->buf[k]);
	}
	return 0;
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
	struct psum ps;
	double vec[8][8], val[8];
	int k;

	memset(&ps, 0, sizeof ps);
	*count = 0;
	if (pts_each(P, sel, tol, psum_add, &ps) < 0)
		return -1;
	if (ps.n == 0)
		return 0;
	ps.c = v3_scale(ps.s, 1 / (double)ps.n);
	if (pts_each(P, sel, tol, psum_scatter, &ps) < 0)
		return -1;
	sym_eigen(3, ps.a, val, vec);
	for (k = 0; k < 3; k++)
		sv[k] = val[k] > 0 ? sqrt(val[k] / (double)ps.n) : 0;
	pl->n = v3_unit(v3(vec[0][2], vec[1][2], vec[2][2]));
	if (v3_dot(pl->n, up) < 0)
		pl->n = v3_scale(pl->n, -1);
	pl->d = -v3_dot(pl->n, ps.c);
	*count = ps.n;
	return 0;
}

/* The number of points within TOL of the plane N . p + D = 0. */
static int
count_near(struct points *P, vec3 n, double d, double tol, size_t *cnt)
{
	struct plane pl = { n, d };
	struct psum ps;

	memset(&ps, 0, sizeof ps);
	if (pts_each(P, &pl, tol, psum_add, &ps) < 0)
		return -1;
	*cnt = ps.n;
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

int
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

double
angle_deg(vec3 a, vec3 b)
{
	return acos(fmin(1, fmax(-1, v3_dot(v3_unit(a), v3_unit(b))))) * RAD2DEG;
}

/* The median of the N values V (sorted in place). */
static double
median(double *v, size_t n)
{
	qsort(v, n, sizeof *v, stats_cmp_double);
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
		qsort(h, e - a, sizeof *h, stats_cmp_double);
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


/* The mean of the points into *C (N > 0).  Returns 0, or -1 after a
 * message. */
static int
pts_centroid(struct points *P, vec3 *c)
{
	struct psum ps;

	memset(&ps, 0, sizeof ps);
	if (pts_each(P, NULL, 0, psum_add, &ps) < 0)
		return -1;
	*c = v3_scale(ps.s, 1 / (double)P->n);
	return 0;
}

/* The RMS distance of the points from PL into *RMS (N > 0).  Returns 0,
 * or -1 after a message. */
static int
pts_rms(struct points *P, const struct plane *pl, double *rms)
{
	struct psum ps;

	memset(&ps, 0, sizeof ps);
	ps.pl = pl;
	if (pts_each(P, NULL, 0, psum_dist, &ps) < 0)
		return -1;
	*rms = sqrt(ps.e / (double)P->n);
	return 0;
}

void
take_body_axis(struct take *t)
{
	t->have_body = t->body.n >= 10 && bodyup_mean(&t->body, &t->bup, &t->bspread) &&
	    t->bspread <= 45;
}

static void
fit_init(struct fit *ft)
{
	memset(ft, 0, sizeof *ft);
	ft->angle_sd = ft->height_sd = ft->body_angle = NAN;
}

/* A stream already in world space has its floor at y = 0 with +Y up;
 * it passes through once its bodies agree that +Y is up. */
int
fit_world(const struct take *t, const struct opts *o, struct fit *ft)
{
	fit_init(ft);
	ft->pl.n = v3(0, 1, 0);
	ft->pl.d = 0;
	ft->conf = 1;
	ft->angle_sd = ft->height_sd = 0;
	if (t->have_body) {
		ft->body_angle = angle_deg(ft->pl.n, t->bup);
		if (ft->body_angle > o->max_tilt) {
			tool_header_error(t->path, "world-space stream whose body axis is %.1f deg from +Y (at most %g): not a floor frame",
			    ft->body_angle, o->max_tilt);
			return -1;
		}
	}
	ft->src = "world space";
	ft->world = 1;
	if (!o->quiet)
		tool_frame_error(t->path, -1, "world-space stream: floor y = 0 passed through%s",
		    t->have_body ? "" : " (no body axis to check it against)");
	return 0;
}

/* Up for picking the lower foot: the sensor's floor, else the camera's
 * +Y (NiTE's up; sensors stand roughly level) unless the bodies say it
 * is far off, since the torso axis leans with the posture and would make
 * the nearer foot the lower one. */
static vec3
lower_foot_up(const struct take *t)
{
	return t->have_sensor ? t->sensor.n :
	    !t->have_body || angle_deg(t->bup, v3(0, 1, 0)) <= 30 ? v3(0, 1, 0) : t->bup;
}

/*
 * The contact points into T->P: the labelled contacts of the tracked
 * frames, or the lower foot of each (along UP) when O asks for it or the
 * take has no labels.  Each frame's points follow those of the frames
 * before, so that a time block's points are one run.  The joints need no
 * finiteness check: libksk's reader refuses a frame with a non-finite
 * joint (ksk.h).  Returns 0, or -1 after a message.
 */
static int
contact_points(struct take *t, const struct opts *o, vec3 up, struct fit *ft)
{
	struct points *P = &t->P;
	const float *p = t->fr.pos[0];
	int use_labels = o->contacts != C_LOWEST && t->labels;
	size_t i, nset = 0;
	int k;

	if (o->contacts == C_LABELS && !t->labels) {
		tool_frame_error(t->path, -1, "no contact labels in the stream (label it with klabel, or use --contacts lowest)");
		return -1;
	}
	ft->src = use_labels ? "labelled contacts" : "lower feet";
	for (i = 0; i < t->b.n; i++) {
		if (fbuf_read(&t->b, i, &t->fr) < 0)
			return spool_error(SPOOL_READ);
		while (nset <= i / t->blk.len)
			t->blk.b[nset++].first = P->n;
		if (t->fr.view[0].state != KSK_STATE_TRACKED)
			continue;
		if (use_labels) {
			for (k = 0; k < 2; k++)
				if (t->fr.meta.contact[k] == KSK_CONTACT_YES &&
				    pts_add(P, v3_from_f(p + 3 * (k ? t->rf : t->lf))) < 0)
					return -1;
		} else {
			double hl = v3_dot(up, v3_from_f(p + 3 * t->lf));
			double hr = v3_dot(up, v3_from_f(p + 3 * t->rf));

			if (pts_add(P, v3_from_f(p + 3 * (hl <= hr ? t->lf : t->rf))) < 0)
				return -1;
		}
	}
	while (nset < t->blk.n)
		t->blk.b[nset++].first = P->n;
	ft->npoints = P->n;
	if (P->n == 0) {
		tool_frame_error(t->path, -1, "no foot contacts for a %s fit",
		    o->method == M_DYNAMIC ? "dynamic" : "static");
		return -1;
	}
	return 0;
}

/* What a rejected dynamic plane is replaced by. */
static const char *
instead(const struct take *t)
{
	return t->have_sensor ? "static" : "body-axis";
}

/*
 * Whether the dynamic plane of M inliers with singular values SV stands:
 * its points must not lie near a line and must cover an area, not one
 * foot's jitter, and its normal must agree with the body axis.  Sets
 * FT's shape figures, ->dynamic and ->fallback.
 */
static void
dynamic_checks(const struct take *t, const struct opts *o, const double sv[3], size_t m,
    struct fit *ft)
{
	const char *meth = o->ransac ? "ransac" : "dynamic";

	ft->inliers = m;
	ft->ratio = sv[0] > 0 ? sv[1] / sv[0] : 0;
	ft->flat = sv[1] > 0 ? sv[2] / sv[1] : 1;
	ft->rms = sv[2];
	ft->tilt_sd = sv[1] > 0 ? atan(sv[2] / (sv[1] * sqrt((double)m))) * RAD2DEG : 90;
	ft->dynamic = ft->ratio >= o->line_ratio;
	ft->fallback = ft->dynamic ? F_NONE : F_LINE;
	ft->conf = (1 - ft->flat) * (double)m / (double)ft->npoints;
	if (ft->fallback && !o->quiet)
		tool_frame_error(t->path, -1, "contact points lie near a line (singular value ratio %.3f below %.3f): %s plane instead",
		    ft->ratio, o->line_ratio, instead(t));
	if (ft->dynamic && t->have_body && angle_deg(ft->pl.n, t->bup) > o->max_tilt) {
		ft->dynamic = 0;
		ft->fallback = F_TILT;
		if (!o->quiet)
			tool_frame_error(t->path, -1, "%s plane rejected: its normal is %.1f deg from the body axis (at most %g): %s plane instead",
			    meth, angle_deg(ft->pl.n, t->bup), o->max_tilt, instead(t));
	} else if (ft->dynamic && sv[1] < o->min_spread) {
		ft->dynamic = 0;
		ft->fallback = F_AREA;
		if (!o->quiet)
			tool_frame_error(t->path, -1, "%s plane rejected: the contact points spread %.1f x %.1f mm, no area (at least %g mm across): %s plane instead",
			    meth, sv[0], sv[1], o->min_spread, instead(t));
	}
}

/*
 * The dynamic plane: least squares (or RANSAC) through the contact
 * points, kept if dynamic_checks() let it stand, with its bootstrap
 * uncertainty (MOM: room for the moments of every block).  Otherwise
 * FT->fallback says why not.  Returns 0, or -1 after a message.
 */
static int
fit_dynamic(struct take *t, const struct opts *o, vec3 up, struct mom *mom, struct fit *ft)
{
	double sv[3] = { 0, 0, 0 };
	struct mom tot;
	size_t k, m, np = ft->npoints;
	vec3 cen;

	if (np < 3) {
		ft->fallback = F_FEW;
		if (!o->quiet)
			tool_frame_error(t->path, -1, "%zu foot contact%s, too few for a plane: %s plane instead",
			    np, np == 1 ? "" : "s", instead(t));
		return 0;
	}
	if ((o->ransac ? ransac_plane(&t->P, up, o, &ft->pl, sv, &m) :
	    ls_plane(&t->P, NULL, 0, up, &ft->pl, sv, &m)) < 0)
		return -1;
	if (m < 3) {
		ft->fallback = F_RANSAC;
		if (!o->quiet)
			tool_frame_error(t->path, -1, "no plane through 3 or more foot contacts within %g mm: %s plane instead",
			    o->ransac_tol, instead(t));
		return 0;
	}
	dynamic_checks(t, o, sv, m, ft);
	if (!ft->dynamic)
		return 0;
	if (blk_moments(&t->P, &t->blk, o->ransac ? &ft->pl : NULL, o->ransac_tol, mom) < 0)
		return -1;
	memset(&tot, 0, sizeof tot);
	for (k = 0; k < t->blk.n; k++)
		mom_add(&tot, &mom[k]);
	cen = v3(tot.s[0] / tot.n, tot.s[1] / tot.n, tot.s[2] / tot.n);
	bootstrap(&t->blk, mom, 0, &ft->pl, cen, up, o, &ft->angle_sd, &ft->height_sd);
	return 0;
}

/*
 * The static plane: the sensor's normal through the mean contact point,
 * unless the normal disagrees with the body axis (then FT->body asks for
 * the body-axis plane).  MOM as for fit_dynamic().  Returns 0, or -1
 * after a message.
 */
static int
fit_static(struct take *t, const struct opts *o, vec3 up, struct mom *mom, struct fit *ft)
{
	vec3 cen;

	if (pts_centroid(&t->P, &cen) < 0)
		return -1;
	ft->pl.n = t->sensor.n;
	ft->pl.d = -v3_dot(t->sensor.n, cen);
	if (pts_rms(&t->P, &ft->pl, &ft->rms) < 0)
		return -1;
	ft->conf = t->sensor_conf;
	if (!o->ransac || o->method == M_STATIC)
		ft->inliers = ft->npoints;
	if (t->have_body && angle_deg(ft->pl.n, t->bup) > o->max_tilt) {
		if (!o->quiet)
			tool_frame_error(t->path, -1, "static plane rejected: the sensor's normal is %.1f deg from the body axis (at most %g): body-axis plane instead",
			    angle_deg(ft->pl.n, t->bup), o->max_tilt);
		ft->fallback = F_SENSOR;
		ft->body = 1;
		return 0;
	}
	/* The sensor's normal is taken as given: only the height has a
	 * data-driven uncertainty. */
	if (blk_moments(&t->P, &t->blk, NULL, 0, mom) < 0)
		return -1;
	bootstrap(&t->blk, mom, 1, &ft->pl, cen, up, o, &ft->angle_sd, &ft->height_sd);
	ft->angle_sd = 0;
	return 0;
}

/* The messages of a take that needs the body-axis plane and has no body
 * axis: why the other planes failed, and why there is no axis. */
static void
no_body_error(const struct take *t, const struct fit *ft)
{
	vec3 bup;
	double bspread;

	if (ft->fallback == F_LINE)
		tool_frame_error(t->path, -1, "no floor plane from the sensor to fall back on (--line-ratio 0 keeps the dynamic plane)");
	else if (ft->fallback == F_SENSOR)
		tool_frame_error(t->path, -1, "no floor plane: the sensor's disagrees with the body axis");
	else
		tool_frame_error(t->path, -1, "no floor plane from the sensor to fall back on");
	if (t->body.n > 0 && bodyup_mean(&t->body, &bup, &bspread))
		tool_frame_error(t->path, -1, "and no body axis: the torso axes of %.0f frames spread %.1f deg (at most 45)",
		    t->body.n, bspread);
	else
		tool_frame_error(t->path, -1, "and no body axis: %.0f frames with neck and hips (at least 10)",
		    t->body.n);
}

/*
 * The body-axis plane: the mean torso axis as the normal, through the
 * median of the blocks' low foot heights along it.  Returns 0, or -1
 * after a message.
 */
static int
fit_body(struct take *t, const struct opts *o, vec3 up, struct fit *ft)
{
	size_t k, nl = 0;
	double *lows;
	vec3 cen;

	if (!t->have_body) {
		no_body_error(t, ft);
		return -1;
	}
	if (blk_lows(&t->P, &t->blk, t->bup) < 0)
		return -1;
	if ((lows = malloc((t->blk.n + 1) * sizeof *lows)) == NULL) {
		tool_error("out of memory");
		return -1;
	}
	for (k = 0; k < t->blk.n; k++)
		if (isfinite(t->blk.b[k].low))
			lows[nl++] = t->blk.b[k].low;
	ft->pl.n = t->bup;
	ft->pl.d = nl > 0 ? -median(lows, nl) : 0;
	free(lows);
	if (nl == 0) {
		tool_frame_error(t->path, -1, "no foot contacts for a body-axis plane");
		return -1;
	}
	if (pts_rms(&t->P, &ft->pl, &ft->rms) < 0 || pts_centroid(&t->P, &cen) < 0)
		return -1;
	/* Confidence: how well the torso axes agree. */
	ft->conf = cos(t->bspread / RAD2DEG);
	ft->inliers = ft->npoints;
	bootstrap(&t->blk, NULL, 2, &ft->pl, cen, up, o, &ft->angle_sd, &ft->height_sd);
	return 0;
}

/*
 * The verdict on the plane, in FT->why ("" when good): doubtful when the
 * bootstrap says the plane would move by more than the limits over a
 * like take, or cannot say; or when the normal is the torso axis, which
 * leans with the posture as much as the floor tilts.  Then the foot
 * offset and the confidence's range, for the output.
 */
static void
fit_verdict(const struct take *t, const struct opts *o, struct fit *ft)
{
	size_t k;

	if (t->have_body)
		ft->body_angle = angle_deg(ft->pl.n, t->bup);
	for (k = 0; k < t->blk.n; k++)
		ft->nblocks += blk_end(&t->blk, &t->P, k) > t->blk.b[k].first;
	ft->why[0] = '\0';
	if (!isfinite(ft->angle_sd) && o->boot == 0)
		snprintf(ft->why, sizeof ft->why, "uncertainty not estimated (--bootstrap 0)");
	else if (!isfinite(ft->angle_sd))
		snprintf(ft->why, sizeof ft->why, "uncertainty unknown (contact points in %zu time block%s, at least 2)",
		    ft->nblocks, ft->nblocks == 1 ? "" : "s");
	else if (ft->angle_sd > o->doubt_angle)
		snprintf(ft->why, sizeof ft->why, "normal uncertain by %.2f deg (above %g)",
		    ft->angle_sd, o->doubt_angle);
	else if (ft->height_sd > o->doubt_height)
		snprintf(ft->why, sizeof ft->why, "height uncertain by %.1f mm (above %g)",
		    ft->height_sd, o->doubt_height);
	else if (ft->body)
		snprintf(ft->why, sizeof ft->why, "the normal is the mean torso axis, which leans with the posture (axes spread %.1f deg)",
		    t->bspread);
	ft->pl.d += o->foot_offset;
	if (ft->conf < 0)
		ft->conf = 0;
	if (ft->conf > 1)
		ft->conf = 1;
}

/*
 * The plane: dynamic, then static (the sensor's normal), then the body
 * axis through the low foot points; each candidate must agree with the
 * body axis, and a dynamic one must rest on contacts that cover an area.
 */
int
floor_fit(struct take *t, const struct opts *o, struct fit *ft)
{
	vec3 up = lower_foot_up(t);
	struct mom *mom;
	int rc = 0;

	fit_init(ft);
	if (contact_points(t, o, up, ft) < 0)
		return -1;
	if ((mom = calloc(t->blk.n + 1, sizeof *mom)) == NULL) {
		tool_error("out of memory");
		return -1;
	}
	if (o->method == M_DYNAMIC)
		rc = fit_dynamic(t, o, up, mom, ft);
	if (rc == 0 && !ft->dynamic && t->have_sensor) {
		rc = fit_static(t, o, up, mom, ft);
	} else if (rc == 0 && !ft->dynamic) {
		if (o->method == M_STATIC) {
			tool_frame_error(t->path, -1, "no floor plane from the sensor for the static fit");
			rc = -1;
		}
		ft->body = 1;
		if (!ft->fallback)
			ft->fallback = F_NOSENSOR;
	}
	free(mom);
	if (rc == 0 && ft->body)
		rc = fit_body(t, o, up, ft);
	if (rc == 0)
		fit_verdict(t, o, ft);
	return rc;
}
