/* SPDX-License-Identifier: MIT */
/* kalign.c - combine the two views of a synchronised stream into one */
#include <config.h>

#include <getopt.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ksk.h"
#include "common.h"
#include "options.h"
#include "geom.h"
#include "posemeta.h"
#include "spool.h"
#include "spool-error.h"

enum { M_DESCENT, M_HORN };
static const char *const method_name[] = { "descent", "horn" };

struct opts {
	const char *out;
	const char *report;
	const char *root;
	int force;
	int quiet;
	int method;
	int use_conf;
	int drop;
	double step;
	double tol;
	double reject;
	long iters;
	long max_frames;
	int strict;
};

/* What the passes find of a frame's pair of views: its record in the
 * pair spool, one per frame. */
struct pair {
	quat q;			/* the pair's rotation (the chosen method) */
	quat qh;		/* Horn's closed form */
	double res;		/* weighted RMS residual of q, mm */
	double horn_deg;	/* angle between descent and Horn */
	double dev_deg;		/* angle between q and the average */
	int iters;
	int converged;
	int64_t index;		/* the frame's index */
	int valid;		/* both views tracked, weight > 0, residual finite */
	int rejected;
	/* Rejected pairs: per joint -1 (mean of the views), or the view
	 * used alone because the other strays from the nearest good frame. */
	signed char pick[KSK_MAX_JOINTS];
};

static void
usage(FILE *fp, int status)
{
	fprintf(fp, "usage: %s [-fq] [-m descent|horn] [-o FILE] [--report FILE] [--root NAME]\n"
	    "       [--step S] [--iterations N] [--tolerance RAD] [--reject K] [--no-conf]\n"
	    "       [--drop-rejected] [--max-frames N] [--strict] [FILE]\n", progname);
	if (status == EXIT_SUCCESS)
		fputs("Rotate view 1 of a two-view stream onto view 0 and average the views.\n\n"
		    "  -m, --method M        descent (gradient descent, default) or horn\n"
		    "  -o, --output FILE     write the combined stream to FILE\n"
		    "      --report FILE     write the quality report (TSV) to FILE\n"
		    "      --root NAME       root joint of the relative poses (torso)\n"
		    "      --step S          descent step in units of the largest safe step (1)\n"
		    "      --iterations N    descent iterations at most (1000)\n"
		    "      --tolerance RAD   stop when a step turns less than RAD (1e-9)\n"
		    "      --reject K        reject pairs above K times the median residual\n"
		    "                        (3; 0 keeps all)\n"
		    "      --no-conf         weight all joints equally, not by confidence\n"
		    "      --drop-rejected   leave rejected pairs out of the output\n"
		    "      --max-frames N    refuse streams longer than N frames (10000000)\n"
		    "      --strict          exit 1 unless the verdict is good\n"
		    "  -q, --quiet           no summary or per-frame notes on stderr\n"
		    "  -f, --force           write binary data even to a terminal\n"
		    "  -h, --help            display this help and exit\n"
		    "  -V, --version         output version information and exit\n", fp);
	exit(status);
}

/*
 * One pair as a pass sees it: the frame's ordinal, its record in the pair
 * spool and, loaded by the passes that need them, the frame and what the
 * fits take from it.  The joints are finite and the confidences in
 * [0, 1]: the reader refuses a stream whose frame breaks either (ksk.h),
 * and the spool gives back what was put in it, so no pass checks them.
 */
struct pairrec {
	size_t i;			/* ordinal of the frame */
	struct pair p;
	struct fbuf_frame fr;
	double w[KSK_MAX_JOINTS];	/* joint weights */
	vec3 a[KSK_MAX_JOINTS];		/* root-relative joints of view 0 */
	vec3 b[KSK_MAX_JOINTS];		/* and of view 1 */
};

/*
 * The joint weights of X's frame into X->w: the product of the two views'
 * confidences (or 1), 0 for the root.  Returns the sum of the weights, or
 * 0 when the pair cannot be used (a view not tracked; X->w is then left
 * as it was).
 */
static double
pair_weights(int nj, struct pairrec *x, int root, int use_conf)
{
	const struct fbuf_frame *fr = &x->fr;
	double sum = 0;
	int j;

	if (fr->view[0].state != KSK_STATE_TRACKED || fr->view[1].state != KSK_STATE_TRACKED)
		return 0;
	for (j = 0; j < nj; j++) {
		double wj = 1;

		if (use_conf) {
			wj = (double)fr->conf[0][j] * fr->conf[1][j];
			if (!(wj > 0))
				wj = 0;
		}
		if (j == root)
			wj = 0;
		x->w[j] = wj;
		sum += wj;
	}
	return sum;
}

/*
 * The weights of the fits of absolute positions: those of pair_weights()
 * and the root's own, since absolute positions do not lose the root.
 */
static void
accepted_weights(int nj, struct pairrec *x, int root, int use_conf)
{
	pair_weights(nj, x, root, use_conf);
	x->w[root] = use_conf ? (double)x->fr.conf[0][root] * x->fr.conf[1][root] : 1;
	if (!(x->w[root] > 0))
		x->w[root] = 0;
}

/* The root-relative joints of X's frame into X->a (view 0) and X->b (view 1). */
static void
pair_relative(int nj, struct pairrec *x, int root)
{
	const float *p0 = x->fr.pos[0], *p1 = x->fr.pos[1];
	vec3 r0 = v3_from_f(p0 + 3 * root), r1 = v3_from_f(p1 + 3 * root);
	int j;

	for (j = 0; j < nj; j++) {
		x->a[j] = v3_sub(v3_from_f(p0 + 3 * j), r0);
		x->b[j] = v3_sub(v3_from_f(p1 + 3 * j), r1);
	}
}

static quat
canon(quat q)
{
	if (q.w < 0) {
		q.w = -q.w;
		q.x = -q.x;
		q.y = -q.y;
		q.z = -q.z;
	}
	return q;
}

/* Weighted RMS of |A - Q B|. */
static double
residual(int n, const vec3 *a, const vec3 *b, const double *w, quat q)
{
	double e = 0, sw = 0;
	int j;

	for (j = 0; j < n; j++) {
		vec3 d;

		if (w[j] <= 0)
			continue;
		d = v3_sub(a[j], quat_rotate(q, b[j]));
		e += w[j] * v3_dot(d, d);
		sw += w[j];
	}
	return sw > 0 ? sqrt(e / sw) : 0;
}

/*
 * Gradient descent for the unit quaternion Q minimising
 * f(Q) = sum w |a - R(Q) b|^2.  The gradient is taken with respect to a
 * small rotation OMEGA applied after Q: df/dOMEGA = 2 sum w (a x R b).  A
 * step is OMEGA = -STEP * grad / (2 sum w |b|^2), i.e. STEP times the
 * Newton step of a body whose points lie all at right angles to the axis,
 * so that STEP = 1 never overshoots (the curvature is at most 2 sum w |b|^2)
 * and the step is dimensionless.  The iteration stops when a step turns
 * less than TOL radians.
 */
static quat
descend(int n, const vec3 *a, const vec3 *b, const double *w, double step,
    double tol, long maxit, int *iters, int *converged)
{
	quat q = quat_identity();
	double s = 0;
	long it;
	int j;

	*converged = 0;
	for (j = 0; j < n; j++)
		s += w[j] * v3_dot(b[j], b[j]);
	if (!(s > 0)) {
		*iters = 0;
		return q;
	}
	for (it = 0; it < maxit; it++) {
		vec3 g = v3(0, 0, 0), om;
		double ang;

		for (j = 0; j < n; j++)
			if (w[j] > 0)
				g = v3_add(g, v3_scale(v3_cross(a[j], quat_rotate(q, b[j])), w[j]));
		/* OMEGA = -STEP * (2 g) / (2 s) */
		om = v3_scale(g, -step / s);
		ang = v3_norm(om);
		if (ang > 0)
			q = quat_normalize(quat_mul(quat_axis_angle(om, ang), q));
		if (!(ang >= tol)) {
			*converged = isfinite(ang);
			it++;
			break;
		}
	}
	*iters = (int)it;
	return canon(q);
}

/*
 * The rotation that best maps the points whose weighted cross-covariance
 * is M[k][l] = sum w b_k a_l onto each other.  Horn's method depends on
 * the points only through M, so horn_rotation() on the three pairs
 * (e_k, row k of M) gives the rigid fit of any number of points without
 * storing them.
 */
static quat
horn_from_cov(double m[3][3])
{
	vec3 a[3], b[3];
	int k;

	for (k = 0; k < 3; k++) {
		a[k] = v3(m[k][0], m[k][1], m[k][2]);
		b[k] = v3(k == 0, k == 1, k == 2);
	}
	return horn_rotation(3, a, b, NULL);
}

struct result {
	quat q;			/* view 1 -> view 0 rotation */
	vec3 t;			/* view 1 -> view 0 translation */
	quat q_rigid;		/* rigid fit of absolute positions */
	vec3 t_rigid;
	quat q_horn;		/* average of Horn's pair rotations */
	size_t valid, rejected, converged;
	double median, threshold;
	double mean_iters;
	int max_iters;
	double max_horn_deg;
	double spread_deg;
	double rigid_rms;	/* residual of the rigid fit, mm */
	double align_rms;	/* residual of (q, t) on the same points, mm */
	int verdict;		/* V_GOOD, V_DOUBTFUL, V_BAD */
	char reasons[512];	/* why not good, '; '-separated */
};

enum { V_GOOD, V_DOUBTFUL, V_BAD };
static const char *const verdict_name[] = { "good", "doubtful", "bad" };

/* Per joint, the disagreement of the aligned views over the accepted pairs. */
struct jstat {
	double abs_sq, rel_sq, max;
	size_t n;
};

/*
 * The floor plane of the combined view O: view 0's, view 1's moved into
 * view 0 by (R, t), or their mean weighted by the floor confidences.
 */
static void
combine_floor(const struct fbuf_view *v0, const struct fbuf_view *v1, const struct result *r,
    ksk_view *o)
{
	vec3 n0 = v3(v0->floor[0], v0->floor[1], v0->floor[2]);
	vec3 n1 = quat_rotate(r->q, v3(v1->floor[0], v1->floor[1], v1->floor[2]));
	double d0 = v0->floor[3];
	double d1 = v1->floor[3] - v3_dot(n1, r->t);
	double w0 = v0->floor_conf > 0 ? v0->floor_conf : 0;
	double w1 = v1->floor_conf > 0 ? v1->floor_conf : 0;
	vec3 n;
	double d, nn;

	if (w0 + w1 > 0) {
		n = v3_add(v3_scale(n0, w0), v3_scale(n1, w1));
		d = (w0 * d0 + w1 * d1);
		nn = v3_norm(n);
		if (nn > 0) {
			n = v3_scale(n, 1 / nn);
			d /= nn;
		} else {
			n = n0;
			d = d0;
		}
		o->floor_conf = (float)(w0 > w1 ? w0 : w1);
	} else {
		n = n0;
		d = d0;
		o->floor_conf = 0;
	}
	o->floor[0] = (float)n.x;
	o->floor[1] = (float)n.y;
	o->floor[2] = (float)n.z;
	o->floor[3] = (float)d;
}

/*
 * The combined frame of X into F (one view): the clock and labels of the
 * input, view 1 moved by (R, t), each joint the confidence-weighted mean
 * of the views or, in a rejected pair, the view repairs() picked, and
 * the floor of combine_floor().  A frame with one view tracked takes
 * that view, one with neither view 0.
 */
static void
combine(const struct fbuf *s, const struct pairrec *x, const struct result *r, int use_conf,
    ksk_frame *f)
{
	const struct fbuf_frame *fr = &x->fr;
	const struct fbuf_view *v0 = &fr->view[0], *v1 = &fr->view[1];
	const float *p0 = fr->pos[0], *p1 = fr->pos[1];
	const float *c0 = fr->conf[0], *c1 = fr->conf[1];
	const signed char *pick = x->p.rejected ? x->p.pick : NULL;
	int t0 = v0->state == KSK_STATE_TRACKED;
	int t1 = v1->state == KSK_STATE_TRACKED;
	ksk_view *o = &f->view[0];
	double csum = 0;
	int j, src;

	/* Both views go into F; view 0 is then replaced. */
	fbuf_get(s, fr, f);
	src = !t0 && t1;
	o->state = src ? v1->state : v0->state;
	o->user = src ? v1->user : v0->user;
	for (j = 0; j < s->nj; j++) {
		vec3 a = v3_from_f(p0 + 3 * j);
		vec3 b = v3_add(quat_rotate(r->q, v3_from_f(p1 + 3 * j)), r->t);
		double w0 = use_conf ? c0[j] : 1, w1 = use_conf ? c1[j] : 1;
		vec3 p;
		double c;

		if (t0 && t1 && pick && pick[j] >= 0) {
			p = pick[j] ? b : a;
			c = pick[j] ? c1[j] : c0[j];
		} else if (t0 && t1) {
			if (w0 + w1 > 0)
				p = v3_scale(v3_add(v3_scale(a, w0), v3_scale(b, w1)), 1 / (w0 + w1));
			else
				p = v3_scale(v3_add(a, b), 0.5);
			c = 0.5 * ((double)c0[j] + c1[j]);
		} else if (t1) {
			p = b;
			c = c1[j];
		} else {
			p = a;
			c = c0[j];
		}
		v3_to_f(p, o->joint[j]);
		o->conf[j] = (float)c;
		csum += c;
	}
	o->avg_conf = s->nj > 0 ? (float)(csum / s->nj) : 0;

	combine_floor(v0, v1, r, o);
}

/*
 * The temporary files of a run -- the frames S, one struct pair per frame
 * in PS and the residuals of the valid pairs in RS -- and the pairs in
 * memory: X, the one a pass is at, and NEAR, the nearest accepted pair
 * that repairs() compares a rejected one with.
 */
struct work {
	struct fbuf s;
	struct spool ps, rs;
	int root;		/* index of --root */
	struct pairrec x, near;
};

static int
getf(struct work *wk, size_t i, struct fbuf_frame *fr)
{
	return fbuf_read(&wk->s, i, fr) < 0 ? spool_error(SPOOL_READ) : 0;
}

static int
getp(struct work *wk, size_t i, struct pair *p)
{
	return spool_get(&wk->ps, i, p) < 0 ? spool_error(SPOOL_READ) : 0;
}

static int
putp(struct work *wk, size_t i, const struct pair *p)
{
	return spool_put(&wk->ps, i, p) < 0 ? spool_error(SPOOL_WRITE) : 0;
}

/*
 * Loads into X the first accepted pair from X->i on, with its frame and
 * accepted_weights().  Returns 1, 0 when none is left, -1 after a message.
 */
static int
next_accepted(struct work *wk, struct pairrec *x, int use_conf)
{
	for (; x->i < wk->s.n; x->i++) {
		if (getp(wk, x->i, &x->p) < 0)
			return -1;
		if (x->p.valid && !x->p.rejected)
			break;
	}
	if (x->i >= wk->s.n)
		return 0;
	if (getf(wk, x->i, &x->fr) < 0)
		return -1;
	accepted_weights(wk->s.nj, x, wk->root, use_conf);
	return 1;
}

/* Doubles as unsigned keys in the same order. */
static uint64_t
dkey(double x)
{
	uint64_t u;

	memcpy(&u, &x, sizeof u);
	return u >> 63 ? ~u : u | (UINT64_C(1) << 63);
}

static double
kdouble(uint64_t k)
{
	uint64_t u = k >> 63 ? k & ~(UINT64_C(1) << 63) : ~k;
	double x;

	memcpy(&x, &u, sizeof x);
	return x;
}

/*
 * The K-th smallest (from 0) of the N doubles spooled in RS: a radix
 * selection, one byte of the key per pass over the file, so that the
 * median needs no array of all residuals.
 */
static int
select_kth(struct spool *rs, size_t n, size_t k, double *out)
{
	uint64_t prefix = 0, mask = 0;
	int shift;

	for (shift = 56; shift >= 0; shift -= 8) {
		size_t cnt[256] = { 0 }, i;
		int b;

		for (i = 0; i < n; i++) {
			double x;
			uint64_t key;

			if (spool_get(rs, i, &x) < 0)
				return spool_error(SPOOL_READ);
			key = dkey(x);
			if ((key & mask) == prefix)
				cnt[(key >> shift) & 255]++;
		}
		for (b = 0; b < 255 && k >= cnt[b]; b++)
			k -= cnt[b];
		prefix |= (uint64_t)b << shift;
		mask |= (uint64_t)255 << shift;
	}
	*out = kdouble(prefix);
	return 0;
}

/*
 * The alignment is a chain of passes over the spooled pairs, each of
 * which needs a result that an earlier pass has only after its last
 * pair: the pair rotations, their median residual, the average of the
 * accepted ones, the translation, the rigid fit, its residuals and the
 * repairs of the rejected pairs.  A pass reads each pair record once
 * (repairs() also looks ahead for the next accepted pair) and writes it
 * back at most once: pair_rotations() writes every record, translation()
 * the valid ones and repairs() the rejected ones; the others only read.
 */

/*
 * The rotation of pair X, whose weights and relative positions are
 * loaded: Horn's closed form, and the descent unless --method horn, with
 * the residual and the angle between the two.  A descent that does not
 * converge or ends far from Horn's solution is named on standard error.
 */
static void
fit_pair(int nj, struct pairrec *x, const char *name, const struct opts *o)
{
	struct pair *p = &x->p;

	p->qh = canon(horn_rotation(nj, x->a, x->b, x->w));
	if (o->method == M_HORN) {
		p->q = p->qh;
		p->converged = 1;
	} else {
		p->q = descend(nj, x->a, x->b, x->w, o->step, o->tol, o->iters,
		    &p->iters, &p->converged);
		if (!p->converged && !o->quiet)
			tool_frame_error(name, (int64_t)x->i,
			    "descent did not converge in %ld iterations", o->iters);
	}
	p->res = residual(nj, x->a, x->b, x->w, p->q);
	p->horn_deg = quat_angle_between(p->q, p->qh) * RAD2DEG;
	if (o->method == M_DESCENT && p->horn_deg > 1 && !o->quiet)
		tool_frame_error(name, (int64_t)x->i,
		    "descent ended %.2f deg from horn's solution (residual %.1f mm against %.1f mm)",
		    p->horn_deg, p->res, residual(nj, x->a, x->b, x->w, p->qh));
}

/*
 * Pass 1, over the frames: the rotation of every pair in which both views
 * are tracked (fit_pair()) and the descent's statistics.  Writes the
 * record of every frame, and the residual of every valid pair to RS,
 * since the median residual that decides which pairs count is known only
 * after the last pair.
 */
static int
pair_rotations(struct work *wk, const char *name, const struct opts *o, struct result *r)
{
	const struct fbuf *s = &wk->s;
	struct pairrec *x = &wk->x;
	struct pair *p = &x->p;
	double sumit = 0;

	for (x->i = 0; x->i < s->n; x->i++) {
		if (getf(wk, x->i, &x->fr) < 0)
			return -1;
		memset(p, 0, sizeof *p);
		p->index = x->fr.meta.index;
		if (pair_weights(s->nj, x, wk->root, o->use_conf) > 0) {
			pair_relative(s->nj, x, wk->root);
			fit_pair(s->nj, x, name, o);
			if (isfinite(p->res)) {
				p->valid = 1;
				if (spool_put(&wk->rs, r->valid, &p->res) < 0)
					return spool_error(SPOOL_WRITE);
				r->valid++;
				r->converged += p->converged;
				sumit += p->iters;
				if (p->iters > r->max_iters)
					r->max_iters = p->iters;
				if (p->horn_deg > r->max_horn_deg)
					r->max_horn_deg = p->horn_deg;
			}
		}
		if (putp(wk, x->i, p) < 0)
			return -1;
	}
	if (r->valid == 0) {
		tool_frame_error(name, -1, "no frame where both views are tracked");
		return -1;
	}
	r->mean_iters = sumit / (double)r->valid;
	return 0;
}

/*
 * Passes over RS alone (select_kth(), eight each): the median residual of
 * the valid pairs and the threshold of rejection it gives.
 */
static int
median_residual(struct work *wk, const struct opts *o, struct result *r)
{
	size_t nv = r->valid;

	if (nv % 2) {
		if (select_kth(&wk->rs, nv, nv / 2, &r->median) < 0)
			return -1;
	} else {
		double lo, hi;

		if (select_kth(&wk->rs, nv, nv / 2 - 1, &lo) < 0 ||
		    select_kth(&wk->rs, nv, nv / 2, &hi) < 0)
			return -1;
		r->median = 0.5 * (lo + hi);
	}
	r->threshold = o->reject > 0 ? o->reject * (r->median > 1 ? r->median : 1) : INFINITY;
	return 0;
}

/*
 * Pass 2, over the records: the average of the rotations of the pairs
 * under the threshold (and of their Horn rotations, as a check), and the
 * count of those above.  It writes nothing: the pairs are marked by the
 * next pass, which needs the average to write their deviation from it.
 */
static int
average_rotation(struct work *wk, const char *name, struct result *r)
{
	struct pair *p = &wk->x.p;
	quat_avg aq = QUAT_AVG_INIT, ah = QUAT_AVG_INIT;
	size_t i;

	for (i = 0; i < wk->s.n; i++) {
		if (getp(wk, i, p) < 0)
			return -1;
		if (!p->valid)
			continue;
		if (p->res > r->threshold) {
			r->rejected++;
			continue;
		}
		quat_avg_add(&aq, p->q, 1);
		quat_avg_add(&ah, p->qh, 1);
	}
	if (r->rejected == r->valid) {
		tool_frame_error(name, -1, "every pair was rejected (raise --reject)");
		return -1;
	}
	r->q = canon(quat_avg_result(&aq));
	r->q_horn = canon(quat_avg_result(&ah));
	return 0;
}

/*
 * Pass 3, given the average rotation R: every valid pair is marked
 * rejected or not and given its angle to R, and the spread of the
 * accepted ones around R follows.  The translation t is the weighted
 * mean of p0 - R p1 over all joints of the accepted pairs (the pair
 * rotations were of root-relative joints, so t needs R first); the
 * centroids C of the same joints, for the rigid fit, come with it.
 */
static int
translation(struct work *wk, const struct opts *o, struct result *r, vec3 c[2])
{
	const struct fbuf *s = &wk->s;
	struct pairrec *x = &wk->x;
	struct pair *p = &x->p;
	const float *p0 = x->fr.pos[0], *p1 = x->fr.pos[1];
	vec3 st = v3(0, 0, 0);
	double sq = 0, sw = 0;
	int j;

	c[0] = c[1] = v3(0, 0, 0);
	for (x->i = 0; x->i < s->n; x->i++) {
		if (getp(wk, x->i, p) < 0)
			return -1;
		if (!p->valid)
			continue;
		p->rejected = p->res > r->threshold;
		p->dev_deg = quat_angle_between(p->q, r->q) * RAD2DEG;
		if (putp(wk, x->i, p) < 0)
			return -1;
		if (p->rejected)
			continue;
		sq += p->dev_deg * p->dev_deg;
		if (getf(wk, x->i, &x->fr) < 0)
			return -1;
		accepted_weights(s->nj, x, wk->root, o->use_conf);
		for (j = 0; j < s->nj; j++) {
			vec3 x0, x1;

			if (x->w[j] <= 0)
				continue;
			x0 = v3_from_f(p0 + 3 * j);
			x1 = v3_from_f(p1 + 3 * j);
			st = v3_add(st, v3_scale(v3_sub(x0, quat_rotate(r->q, x1)), x->w[j]));
			c[0] = v3_add(c[0], v3_scale(x0, x->w[j]));
			c[1] = v3_add(c[1], v3_scale(x1, x->w[j]));
			sw += x->w[j];
		}
	}
	r->spread_deg = sqrt(sq / (double)(r->valid - r->rejected));
	if (sw > 0) {
		r->t = v3_scale(st, 1 / sw);
		c[0] = v3_scale(c[0], 1 / sw);
		c[1] = v3_scale(c[1], 1 / sw);
	}
	return 0;
}

/*
 * Pass 4, over the accepted pairs, given the centroids C and (R, t): the
 * rigid fit of their absolute positions, from the cross-covariance
 * sum w (p1 - c1) (p0 - c0)^T of the centred joints (horn_from_cov()),
 * and the disagreement JS of the aligned views per joint, absolute and
 * root-relative, which repairs() measures the rejected pairs by.
 */
static int
rigid_fit(struct work *wk, const struct opts *o, const vec3 c[2], struct result *r,
    struct jstat *js)
{
	const struct fbuf *s = &wk->s;
	struct pairrec *x = &wk->x;
	const float *p0 = x->fr.pos[0], *p1 = x->fr.pos[1];
	double m[3][3] = { { 0 } };
	int j, k, l, rc;

	memset(js, 0, (size_t)s->nj * sizeof *js);
	for (x->i = 0; (rc = next_accepted(wk, x, o->use_conf)) > 0; x->i++) {
		for (j = 0; j < s->nj; j++) {
			vec3 x0, x1;
			double u[3], v[3];

			if (x->w[j] <= 0)
				continue;
			x0 = v3_sub(v3_from_f(p0 + 3 * j), c[0]);
			x1 = v3_sub(v3_from_f(p1 + 3 * j), c[1]);
			u[0] = x1.x, u[1] = x1.y, u[2] = x1.z;
			v[0] = x0.x, v[1] = x0.y, v[2] = x0.z;
			for (k = 0; k < 3; k++)
				for (l = 0; l < 3; l++)
					m[k][l] += x->w[j] * u[k] * v[l];
		}
		pair_relative(s->nj, x, wk->root);
		for (j = 0; j < s->nj; j++) {
			vec3 x0 = v3_from_f(p0 + 3 * j);
			vec3 x1 = v3_add(quat_rotate(r->q, v3_from_f(p1 + 3 * j)), r->t);
			double da = v3_dist(x0, x1);
			double dr = v3_dist(x->a[j], quat_rotate(r->q, x->b[j]));

			js[j].abs_sq += da * da;
			js[j].rel_sq += dr * dr;
			if (da > js[j].max)
				js[j].max = da;
			js[j].n++;
		}
	}
	if (rc < 0)
		return -1;
	r->q_rigid = canon(horn_from_cov(m));
	r->t_rigid = v3_sub(c[0], quat_rotate(r->q_rigid, c[1]));
	return 0;
}

/*
 * Pass 5, over the accepted pairs, given the rigid fit: the weighted RMS
 * residuals of the rigid fit and of (R, t) on the same joints.
 */
static int
fit_residuals(struct work *wk, const struct opts *o, struct result *r)
{
	const struct fbuf *s = &wk->s;
	struct pairrec *x = &wk->x;
	const float *p0 = x->fr.pos[0], *p1 = x->fr.pos[1];
	double e_rigid = 0, e_align = 0, ew = 0;
	int j, rc;

	for (x->i = 0; (rc = next_accepted(wk, x, o->use_conf)) > 0; x->i++) {
		for (j = 0; j < s->nj; j++) {
			vec3 x0, x1, dr, da;

			if (x->w[j] <= 0)
				continue;
			x0 = v3_from_f(p0 + 3 * j);
			x1 = v3_from_f(p1 + 3 * j);
			dr = v3_sub(x0, v3_add(quat_rotate(r->q_rigid, x1), r->t_rigid));
			da = v3_sub(x0, v3_add(quat_rotate(r->q, x1), r->t));
			e_rigid += x->w[j] * v3_dot(dr, dr);
			e_align += x->w[j] * v3_dot(da, da);
			ew += x->w[j];
		}
	}
	if (rc < 0)
		return -1;
	if (ew > 0) {
		r->rigid_rms = sqrt(e_rigid / ew);
		r->align_rms = sqrt(e_align / ew);
	}
	return 0;
}

/*
 * Pass 6, over the rejected pairs, given the disagreement JS: a rejected
 * pair usually has one view wrong in a few joints (a folded leg, swapped
 * legs), and averaging would carry the error into the output.  Each
 * joint on which the aligned root-relative views disagree by more than K
 * times that joint's RMS disagreement (at least K * 10 mm) is taken from
 * the view nearer to the joint in the nearest accepted frame (the mean of
 * its aligned views; the earlier one of two as near); the other joints
 * are averaged.  The picks are written into the pair records, and each
 * rejected pair is named on standard error.
 */
static int
repairs(struct work *wk, const ksk_header *h, const char *name,
    const struct opts *o, const struct result *r, const struct jstat *js)
{
	const struct fbuf *s = &wk->s;
	struct pairrec *x = &wk->x, *near = &wk->near;
	struct pair *p = &x->p;
	size_t prev = SIZE_MAX, next = 0;
	int have_next = 0, j;

	if (r->rejected == 0)
		return 0;
	for (x->i = 0; x->i < s->n; x->i++) {
		size_t i = x->i;
		char list[256];
		size_t len = 0;

		if (getp(wk, i, p) < 0)
			return -1;
		if (p->valid && !p->rejected)
			prev = i;
		if (!p->rejected)
			continue;
		/* The next accepted pair, found once for a run of rejected ones. */
		if (!have_next || (next != SIZE_MAX && next < i)) {
			have_next = 1;
			for (next = i + 1; next < s->n; next++) {
				if (getp(wk, next, &near->p) < 0)
					return -1;
				if (near->p.valid && !near->p.rejected)
					break;
			}
			if (next >= s->n)
				next = SIZE_MAX;
		}
		near->i = prev;
		if (next != SIZE_MAX && (prev == SIZE_MAX || next - i < i - prev))
			near->i = next;
		memset(p->pick, -1, sizeof p->pick);
		list[0] = '\0';
		if (getf(wk, i, &x->fr) < 0)
			return -1;
		pair_relative(s->nj, x, wk->root);
		if (near->i != SIZE_MAX) {
			if (getf(wk, near->i, &near->fr) < 0)
				return -1;
			pair_relative(s->nj, near, wk->root);
		}
		for (j = 0; near->i != SIZE_MAX && j < s->nj; j++) {
			double lim = js[j].n ? o->reject * sqrt(js[j].rel_sq / (double)js[j].n) : 0;
			vec3 x0 = x->a[j], x1 = quat_rotate(r->q, x->b[j]);
			vec3 ref = v3_scale(v3_add(near->a[j], quat_rotate(r->q, near->b[j])), 0.5);

			if (lim < o->reject * 10)
				lim = o->reject * 10;
			if (j == wk->root || v3_dist(x0, x1) <= lim)
				continue;
			p->pick[j] = v3_dist(x1, ref) < v3_dist(x0, ref);
			if (len < sizeof list - KSK_MAX_NAME - 16)
				len += (size_t)snprintf(list + len, sizeof list - len, "%s'%s' from view %d",
				    len ? ", " : "", ksk_header_joint_name(h, j), p->pick[j]);
		}
		if (!o->quiet)
			tool_frame_error(name, (int64_t)i,
			    "pair rejected: residual %.1f mm is above %.1f mm (%.1f times the median)%s%s",
			    p->res, r->threshold, r->median > 0 ? p->res / r->median : INFINITY,
			    len ? "; " : "", list);
		if (putp(wk, i, p) < 0)
			return -1;
	}
	return 0;
}

/* The passes in their order; returns 0, or -1 after a message. */
static int
align(struct work *wk, const ksk_header *h, const char *name, const struct opts *o,
    struct result *r, struct jstat *js)
{
	vec3 c[2];

	memset(r, 0, sizeof *r);
	if (pair_rotations(wk, name, o, r) < 0 || median_residual(wk, o, r) < 0 ||
	    average_rotation(wk, name, r) < 0 || translation(wk, o, r, c) < 0 ||
	    rigid_fit(wk, o, c, r, js) < 0 || fit_residuals(wk, o, r) < 0)
		return -1;
	return repairs(wk, h, name, o, r, js);
}

/*
 * The verdict on one view pair: good, doubtful or bad, the worst of four
 * checks, with the reasons.  The limits sit between what the simulator
 * and a near-frontal Kinect pair give (NTU C001-C002: 52-56 mm, 4-5 deg
 * spread, rigid fit 3-4 deg off) and what a pair with a side view gives
 * (C003: 82-106 mm, 7-9 deg, up to 10 deg): the Kinect guesses the depth
 * of the limbs it sees edge-on, so a side view fits worse and its
 * rotation moves between takes of unmoved cameras.
 */
static void
judge(struct result *r)
{
	double rigid = quat_angle_between(r->q, r->q_rigid) * RAD2DEG;
	double apart = quat_angle(r->q) * RAD2DEG;
	size_t len = 0;

	r->verdict = V_GOOD;
	r->reasons[0] = '\0';
#define CHECK(val, good, bad, fmt) do { \
		int v_ = !((val) <= (good)) ? (!((val) <= (bad)) ? V_BAD : V_DOUBTFUL) : V_GOOD; \
		if (v_ != V_GOOD && len < sizeof r->reasons) \
			len += (size_t)snprintf(r->reasons + len, sizeof r->reasons - len, \
			    "%s" fmt, len ? "; " : "", (val), v_ == V_BAD ? (bad) : (good)); \
		if (v_ > r->verdict) \
			r->verdict = v_; \
	} while (0)
	CHECK(r->median, 75.0, 150.0, "median residual %.1f mm above %.0f");
	CHECK(r->spread_deg, 6.0, 15.0, "pair rotations spread %.2f deg above %.0f");
	CHECK(rigid, 6.0, 15.0, "rotation-only and rigid fits differ by %.2f deg, above %.0f");
	/* Views more than 40 degrees apart: one sees the body from the side. */
	CHECK(apart, 40.0, 180.0, "views %.1f deg apart, above %.0f: a side view");
#undef CHECK
}

static void
summarise(const char *name, const struct fbuf *s, const ksk_header *h,
    const struct result *r, const struct jstat *js, const struct opts *o)
{
	vec3 ax = v3_unit(v3(r->q.x, r->q.y, r->q.z));
	int j, worst = -1;
	double wv = -1;

	tool_frame_error(name, -1, "%zu pairs of %zu frames, %zu rejected above %.1f mm, median residual %.1f mm",
	    r->valid, s->n, r->rejected, r->threshold, r->median);
	tool_frame_error(name, -1, "rotation %.2f deg about (%.3f, %.3f, %.3f), translation (%.1f, %.1f, %.1f) mm",
	    quat_angle(r->q) * RAD2DEG, ax.x, ax.y, ax.z, r->t.x, r->t.y, r->t.z);
	if (o->method == M_DESCENT)
		tool_frame_error(name, -1, "descent converged in %zu of %zu pairs (mean %.1f, max %d iterations), at most %.4f deg from horn",
		    r->converged, r->valid, r->mean_iters, r->max_iters, r->max_horn_deg);
	tool_frame_error(name, -1, "pair rotations spread %.2f deg rms around the mean",
	    r->spread_deg);
	tool_frame_error(name, -1, "rigid fit of absolute positions differs by %.2f deg and %.1f mm (rms %.1f mm against %.1f mm)",
	    quat_angle_between(r->q, r->q_rigid) * RAD2DEG, v3_dist(r->t, r->t_rigid),
	    r->rigid_rms, r->align_rms);
	for (j = 0; j < s->nj; j++) {
		double v = js[j].n ? sqrt(js[j].abs_sq / (double)js[j].n) : 0;

		if (v > wv) {
			wv = v;
			worst = j;
		}
	}
	if (worst >= 0)
		tool_frame_error(name, -1, "views disagree most at '%s': %.1f mm rms",
		    ksk_header_joint_name(h, worst), wv);
	{
		char line[KSK_MAX_JOINTS * (KSK_MAX_NAME + 16)];
		size_t len = 0;

		line[0] = '\0';
		for (j = 0; j < s->nj && len < sizeof line; j++)
			len += (size_t)snprintf(line + len, sizeof line - len, "%s%s %.1f",
			    j ? ", " : "", ksk_header_joint_name(h, j),
			    js[j].n ? sqrt(js[j].abs_sq / (double)js[j].n) : 0.0);
		tool_frame_error(name, -1, "disagreement per joint (mm rms): %s", line);
	}
	tool_frame_error(name, -1, "verdict: %s%s%s", verdict_name[r->verdict],
	    r->verdict ? ": " : "", r->reasons);
}

/* Returns 0, -1 on a write error of FP, -2 after a message. */
static int
write_report(FILE *fp, struct work *wk, const ksk_header *h,
    const struct result *r, const struct jstat *js, const struct opts *o)
{
	const struct fbuf *s = &wk->s;
	struct pair *p = &wk->x.p;
	vec3 ax = v3_unit(v3(r->q.x, r->q.y, r->q.z));
	size_t i;
	int j;

	fprintf(fp, "#summary\tkey\tvalue\n");
	fprintf(fp, "summary\tmethod\t%s\n", method_name[o->method]);
	fprintf(fp, "summary\tframes\t%zu\n", s->n);
	fprintf(fp, "summary\tpairs\t%zu\n", r->valid);
	fprintf(fp, "summary\trejected\t%zu\n", r->rejected);
	fprintf(fp, "summary\tmedian_residual_mm\t%.3f\n", r->median);
	fprintf(fp, "summary\treject_above_mm\t%.3f\n", r->threshold);
	fprintf(fp, "summary\trotation\t%.9f %.9f %.9f %.9f\n", r->q.w, r->q.x, r->q.y, r->q.z);
	fprintf(fp, "summary\tangle_deg\t%.4f\n", quat_angle(r->q) * RAD2DEG);
	fprintf(fp, "summary\taxis\t%.6f %.6f %.6f\n", ax.x, ax.y, ax.z);
	fprintf(fp, "summary\ttranslation_mm\t%.3f %.3f %.3f\n", r->t.x, r->t.y, r->t.z);
	fprintf(fp, "summary\tspread_deg\t%.4f\n", r->spread_deg);
	fprintf(fp, "summary\tconverged\t%zu\n", r->converged);
	fprintf(fp, "summary\tmean_iterations\t%.1f\n", r->mean_iters);
	fprintf(fp, "summary\tmax_iterations\t%d\n", r->max_iters);
	fprintf(fp, "summary\thorn_max_deg\t%.6f\n", r->max_horn_deg);
	fprintf(fp, "summary\thorn_mean_deg\t%.6f\n",
	    quat_angle_between(r->q, r->q_horn) * RAD2DEG);
	fprintf(fp, "summary\trigid_deg\t%.4f\n",
	    quat_angle_between(r->q, r->q_rigid) * RAD2DEG);
	fprintf(fp, "summary\trigid_mm\t%.3f\n", v3_dist(r->t, r->t_rigid));
	fprintf(fp, "summary\trigid_rms_mm\t%.3f\n", r->rigid_rms);
	fprintf(fp, "summary\talign_rms_mm\t%.3f\n", r->align_rms);
	fprintf(fp, "summary\tverdict\t%s\n", verdict_name[r->verdict]);
	fprintf(fp, "summary\tverdict_reasons\t%s\n", r->verdict ? r->reasons : "-");

	fprintf(fp, "#joint\tname\tabs_rms_mm\trel_rms_mm\tmax_mm\tpairs\n");
	for (j = 0; j < s->nj; j++) {
		const struct jstat *q = &js[j];
		double n = q->n ? (double)q->n : 1;

		fprintf(fp, "joint\t%s\t%.3f\t%.3f\t%.3f\t%zu\n", ksk_header_joint_name(h, j),
		    sqrt(q->abs_sq / n), sqrt(q->rel_sq / n), q->max, q->n);
	}

	fprintf(fp, "#pair\tframe\tindex\tresidual_mm\titerations\tconverged\thorn_deg\tdev_deg\trejected\n");
	for (i = 0; i < s->n; i++) {
		if (getp(wk, i, p) < 0)
			return -2;
		if (!p->valid)
			fprintf(fp, "pair\t%zu\t%lld\tnan\t0\t0\tnan\tnan\tunpaired\n", i,
			    (long long)p->index);
		else
			fprintf(fp, "pair\t%zu\t%lld\t%.3f\t%d\t%d\t%.6f\t%.4f\t%d\n", i,
			    (long long)p->index, p->res, p->iters, p->converged,
			    p->horn_deg, p->dev_deg, p->rejected);
	}
	return ferror(fp) ? -1 : 0;
}

/* Reads the command line into O; returns the input's path. */
static const char *
parse_args(int argc, char *argv[], struct opts *o)
{
	enum { O_REPORT = 256, O_ROOT, O_STEP, O_ITERS, O_TOL, O_REJECT, O_NOCONF,
		O_DROP, O_MAXF, O_STRICT };
	static const struct option longopts[] = {
		{ "method",        required_argument, NULL, 'm' },
		TOOL_LONGOPT_OUTPUT,
		{ "report",        required_argument, NULL, O_REPORT },
		{ "root",          required_argument, NULL, O_ROOT },
		{ "step",          required_argument, NULL, O_STEP },
		{ "iterations",    required_argument, NULL, O_ITERS },
		{ "tolerance",     required_argument, NULL, O_TOL },
		{ "reject",        required_argument, NULL, O_REJECT },
		{ "no-conf",       no_argument,       NULL, O_NOCONF },
		{ "drop-rejected", no_argument,       NULL, O_DROP },
		{ "max-frames",    required_argument, NULL, O_MAXF },
		{ "quiet",         no_argument,       NULL, 'q' },
		{ "strict",        no_argument,       NULL, O_STRICT },
		TOOL_LONGOPT_FORCE,
		TOOL_LONGOPTS_END
	};
	int c;

	while ((c = getopt_long(argc, argv, "m:o:qfhV", longopts, NULL)) != -1) {
		switch (c) {
		case 'm':
			if (strcmp(optarg, method_name[M_DESCENT]) == 0)
				o->method = M_DESCENT;
			else if (strcmp(optarg, method_name[M_HORN]) == 0)
				o->method = M_HORN;
			else {
				tool_error("invalid value '%s' for --method: expected descent or horn", optarg);
				usage(stderr, EXIT_USAGE);
			}
			break;
		case O_REPORT: o->report = optarg; break;
		case O_ROOT: o->root = optarg; break;
		case O_STEP: o->step = opt_double("step", optarg, 1e-6, 2); break;
		case O_ITERS: o->iters = opt_long("iterations", optarg, 1, 1000000); break;
		case O_TOL: o->tol = opt_double("tolerance", optarg, 0, 1); break;
		case O_REJECT: o->reject = opt_double("reject", optarg, 0, 1e6); break;
		case O_NOCONF: o->use_conf = 0; break;
		case O_DROP: o->drop = 1; break;
		case O_MAXF: o->max_frames = opt_long("max-frames", optarg, 1, 1000000000); break;
		case 'q': o->quiet = 1; break;
		case O_STRICT: o->strict = 1; break;
		default: tool_std_option(c, &o->out, &o->force, usage); break;
		}
	}
	if (argc - optind > 1) {
		tool_error("too many operands");
		usage(stderr, EXIT_USAGE);
	}
	if (o->report && strcmp(o->report, "-") == 0 && (!o->out || strcmp(o->out, "-") == 0)) {
		tool_error("the report and the stream cannot both go to standard output");
		usage(stderr, EXIT_USAGE);
	}
	return optind < argc ? argv[optind] : "-";
}

/*
 * Whether the input H can be aligned: two views in camera space, the
 * root and three more joints.  Without confidences every joint weighs 1.
 * Returns 0, or -1 after a message.
 */
static int
check_input(const char *name, const ksk_header *h, struct opts *o)
{
	if (ksk_header_views(h) != 2) {
		tool_header_error(name, "expected two views, got %d (pair two streams with ksync first)",
		    ksk_header_views(h));
		return -1;
	}
	if (ksk_header_space(h) == KSK_SPACE_ROOT) {
		tool_header_error(name, "stream is root-relative; kalign needs each view's camera space");
		return -1;
	}
	if (ksk_header_find_joint(h, o->root) < 0) {
		tool_header_error(name, "no joint '%s' in the joint set", o->root);
		return -1;
	}
	if (ksk_header_joints(h) < 4) {
		tool_header_error(name, "%d joints: kalign needs the root and at least 3 more",
		    ksk_header_joints(h));
		return -1;
	}
	if (!(ksk_header_fields(h) & KSK_F_CONF))
		o->use_conf = 0;
	return 0;
}

/*
 * Opens the temporary files of WK and spools every frame of IN into
 * WK->s, since the rotation needs every pair before the first frame can
 * be written.  Returns 0, or -1 after a message.
 */
static int
spool_input(tool_in *in, struct work *wk, const struct opts *o)
{
	ksk_frame f;
	int rc;

	if (fbuf_open(&wk->s, 2, ksk_header_joints(in->h), (size_t)o->max_frames) < 0 ||
	    spool_open(&wk->ps, sizeof(struct pair)) < 0 || spool_open(&wk->rs, sizeof(double)) < 0) {
		return spool_error(SPOOL_CREATE);
	}
	wk->root = ksk_header_find_joint(in->h, o->root);
	ksk_frame_init(&f, in->h);
	while ((rc = tool_in_next(in, &f)) > 0) {
		int e = fbuf_add(&wk->s, &f);

		if (e == -1) {
			tool_frame_error(in->path, (int64_t)wk->s.n,
			    "more than %ld frames; raise --max-frames", o->max_frames);
			return -1;
		}
		if (e < 0)
			return spool_error(SPOOL_WRITE);
	}
	return rc < 0 ? -1 : 0;
}

static void
work_close(struct work *wk)
{
	spool_close(&wk->ps);
	spool_close(&wk->rs);
	fbuf_free(&wk->s);
}

/*
 * Writes the report to O->report and flushes it before the stream is
 * written, so that a failing report leaves no stream behind.  Returns
 * the report, which the caller commits after the stream, or NULL after a
 * message.
 */
static tool_out *
report_out(struct work *wk, const ksk_header *h, const struct result *r,
    const struct jstat *js, const struct opts *o)
{
	tool_out *rep;
	int rc;

	if (!(rep = tool_out_open(o->report, 0, 1)))
		return NULL;
	if ((rc = write_report(tool_out_fp(rep), wk, h, r, js, o)) == -2) {
		tool_out_discard(rep);
		return NULL;
	}
	if (rc < 0 || fflush(tool_out_fp(rep)) != 0) {
		tool_syserror("%s: write error", tool_out_name(rep));
		tool_out_discard(rep);
		return NULL;
	}
	return rep;
}

/*
 * The header of the combined stream: IN's with one view and the result
 * as align.* metadata.  NULL after a message.
 */
static ksk_header *
output_header(const ksk_header *in, const struct result *r, const struct opts *o)
{
	ksk_header *h;
	int rc;

	if (!(h = ksk_header_dup(in)) || ksk_header_set_views(h, 1) != KSK_OK) {
		tool_error("out of memory");
		ksk_header_free(h);
		return NULL;
	}
	/* The first failure is the one reported. */
	if ((rc = pose_meta_set(h, "align.pose", r->q, r->t)) != KSK_OK ||
	    (rc = pose_meta_set(h, "align.rigid_pose", r->q_rigid, r->t_rigid)) != KSK_OK ||
	    (rc = ksk_header_set_meta(h, "align.method", method_name[o->method])) != KSK_OK ||
	    (rc = meta_set_num(h, "align.pairs", "%.0f", (double)r->valid)) != KSK_OK ||
	    (rc = meta_set_num(h, "align.rejected", "%.0f", (double)r->rejected)) != KSK_OK ||
	    (rc = meta_set_num(h, "align.residual_mm", "%.3f", r->median)) != KSK_OK ||
	    (rc = meta_set_num(h, "align.spread_deg", "%.4f", r->spread_deg)) != KSK_OK ||
	    (rc = ksk_header_set_meta(h, "align.verdict", verdict_name[r->verdict])) != KSK_OK ||
	    (r->verdict &&
	    (rc = ksk_header_set_meta(h, "align.verdict_reasons", r->reasons)) != KSK_OK)) {
		tool_error("cannot set the metadata: %s", ksk_strerror(rc));
		ksk_header_free(h);
		return NULL;
	}
	return h;
}

/*
 * The last pass, over the records and frames: the combined stream, with
 * header H, into OUT, which is committed, or discarded on failure.
 * Returns 0, or -1 after a message.
 */
static int
write_combined(struct work *wk, tool_out *out, const ksk_header *h,
    const struct result *r, const struct opts *o)
{
	struct pairrec *x = &wk->x;
	ksk_writer *w;
	ksk_frame f;

	if (!(w = tool_writer_open(out, h, 0))) {
		tool_out_discard(out);
		return -1;
	}
	ksk_frame_init(&f, h);
	for (x->i = 0; x->i < wk->s.n; x->i++) {
		if (getp(wk, x->i, &x->p) < 0)
			goto fail;
		if (o->drop && x->p.rejected)
			continue;
		if (getf(wk, x->i, &x->fr) < 0)
			goto fail;
		combine(&wk->s, x, r, o->use_conf, &f);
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
	struct opts o = {
		.root = "torso", .method = M_DESCENT, .use_conf = 1, .step = 1,
		.tol = 1e-9, .reject = 3, .iters = 1000, .max_frames = 10000000
	};
	static struct work wk;
	struct jstat js[KSK_MAX_JOINTS];
	struct result r;
	const char *inpath;
	tool_in in;
	tool_out *out, *rep = NULL;
	ksk_header *oh = NULL;
	int rc;

	tool_init(argc, argv);
	inpath = parse_args(argc, argv, &o);
	if ((ost = tool_out_create(&out, o.out, 1, o.force)) != 0)
		return ost;
	if (tool_in_open(&in, inpath, KSK_KIND_SKELETON) < 0) {
		tool_out_discard(out);
		return EXIT_DATA;
	}
	if (check_input(inpath, in.h, &o) < 0 || spool_input(&in, &wk, &o) < 0 ||
	    align(&wk, in.h, inpath, &o, &r, js) < 0)
		goto fail;
	judge(&r);
	if (!o.quiet)
		summarise(inpath, &wk.s, in.h, &r, js, &o);
	if (o.strict && r.verdict != V_GOOD) {
		tool_frame_error(inpath, -1, "the alignment is %s (--strict): %s", verdict_name[r.verdict],
		    r.reasons);
		goto fail;
	}
	if (o.report && !(rep = report_out(&wk, in.h, &r, js, &o)))
		goto fail;
	if (!(oh = output_header(in.h, &r, &o)))
		goto fail;
	rc = write_combined(&wk, out, oh, &r, &o);
	out = NULL;
	if (rc < 0)
		goto fail;
	rc = rep ? tool_out_commit(rep) : 0;
	rep = NULL;
	if (rc < 0)
		goto fail;
	tool_in_close(&in);
	ksk_header_free(oh);
	work_close(&wk);
	return EXIT_SUCCESS;

fail:
	if (out)
		tool_out_discard(out);
	if (rep)
		tool_out_discard(rep);
	tool_in_close(&in);
	ksk_header_free(oh);
	work_close(&wk);
	return EXIT_DATA;
}
