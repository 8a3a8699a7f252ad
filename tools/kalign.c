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
#include "geom.h"
#include "spool.h"

#define RAD2DEG (180.0 / M_PI)

enum { M_DESCENT, M_HORN };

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

struct pair {
	quat q;			/* the pair's rotation (the chosen method) */
	quat qh;		/* Horn's closed form */
	double res;		/* weighted RMS residual of q, mm */
	double horn_deg;	/* angle between descent and Horn */
	double dev_deg;		/* angle between q and the average */
	int iters;
	int converged;
	int64_t index;		/* the frame's index */
	int valid;		/* both views tracked, finite, weight > 0 */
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

static const float *
spos(const struct fbuf_frame *fr, int v)
{
	return fr->pos[v];
}

static const float *
sconf(const struct fbuf_frame *fr, int v)
{
	return fr->conf[v];
}

static int
finite3(const float *p)
{
	return isfinite(p[0]) && isfinite(p[1]) && isfinite(p[2]);
}

/*
 * Joint weights of pair I: the product of the two views' confidences
 * (or 1), 0 for the root and for joints that are not finite.  Returns the
 * sum of the weights, or 0 when the pair cannot be used.
 */
static double
pair_weights(const struct fbuf *s, const struct fbuf_frame *fr, int root, int use_conf, double *w)
{
	const float *p0 = spos(fr, 0), *p1 = spos(fr, 1);
	const float *c0 = sconf(fr, 0), *c1 = sconf(fr, 1);
	double sum = 0;
	int j;

	if (fr->view[0].state != KSK_STATE_TRACKED ||
	    fr->view[1].state != KSK_STATE_TRACKED ||
	    !finite3(p0 + 3 * root) || !finite3(p1 + 3 * root))
		return 0;
	for (j = 0; j < s->nj; j++) {
		double wj = 1;

		if (use_conf) {
			wj = (double)c0[j] * c1[j];
			if (!(wj > 0) || !isfinite(wj))
				wj = 0;
		}
		if (j == root || !finite3(p0 + 3 * j) || !finite3(p1 + 3 * j))
			wj = 0;
		w[j] = wj;
		sum += wj;
	}
	return sum;
}

/* Root-relative positions of pair I: A from view 0, B from view 1. */
static void
pair_relative(const struct fbuf *s, const struct fbuf_frame *fr, int root, vec3 *a, vec3 *b)
{
	const float *p0 = spos(fr, 0), *p1 = spos(fr, 1);
	vec3 r0 = v3_from_f(p0 + 3 * root), r1 = v3_from_f(p1 + 3 * root);
	int j;

	for (j = 0; j < s->nj; j++) {
		a[j] = finite3(p0 + 3 * j) ? v3_sub(v3_from_f(p0 + 3 * j), r0) : v3(0, 0, 0);
		b[j] = finite3(p1 + 3 * j) ? v3_sub(v3_from_f(p1 + 3 * j), r1) : v3(0, 0, 0);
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

struct jstat {
	double abs_sq, rel_sq, max, w;
	size_t n;
};

static void
fmt_pose(char *buf, size_t len, quat q, vec3 t)
{
	snprintf(buf, len, "%.9g %.9g %.9g %.9g %.6f %.6f %.6f",
	    q.w, q.x, q.y, q.z, t.x, t.y, t.z);
}

static int
set_meta_num(ksk_header *h, const char *key, const char *fmt, double x)
{
	char buf[64];

	snprintf(buf, sizeof buf, fmt, x);
	return ksk_header_set_meta(h, key, buf);
}

/* Writes the combined frame I into F. */
static void
combine(const struct fbuf *s, const struct fbuf_frame *fr, const struct result *r, int use_conf,
    const signed char *pick, ksk_frame *f)
{
	const struct fbuf_meta *m = &fr->meta;
	const struct fbuf_view *v0 = &fr->view[0], *v1 = &fr->view[1];
	const float *p0 = spos(fr, 0), *p1 = spos(fr, 1);
	const float *c0 = sconf(fr, 0), *c1 = sconf(fr, 1);
	int t0 = v0->state == KSK_STATE_TRACKED;
	int t1 = v1->state == KSK_STATE_TRACKED;
	ksk_view *o = &f->view[0];
	double csum = 0;
	int j, src;

	f->index = m->index;
	f->device_us = m->device_us;
	f->host_us = m->host_us;
	f->segment = m->segment;
	f->contact[0] = m->contact[0];
	f->contact[1] = m->contact[1];
	f->phase = m->phase;
	src = !t0 && t1;
	o->state = src ? v1->state : v0->state;
	o->user = src ? v1->user : v0->user;
	for (j = 0; j < s->nj; j++) {
		vec3 a = v3_from_f(p0 + 3 * j);
		vec3 b = v3_add(quat_rotate(r->q, v3_from_f(p1 + 3 * j)), r->t);
		int ok0 = t0 && finite3(p0 + 3 * j), ok1 = t1 && finite3(p1 + 3 * j);
		double w0 = use_conf ? c0[j] : 1, w1 = use_conf ? c1[j] : 1;
		vec3 p;
		double c;

		if (!(w0 >= 0))
			w0 = 0;
		if (!(w1 >= 0))
			w1 = 0;
		if (ok0 && ok1 && pick && pick[j] >= 0) {
			p = pick[j] ? b : a;
			c = pick[j] ? c1[j] : c0[j];
		} else if (ok0 && ok1) {
			if (w0 + w1 > 0)
				p = v3_scale(v3_add(v3_scale(a, w0), v3_scale(b, w1)), 1 / (w0 + w1));
			else
				p = v3_scale(v3_add(a, b), 0.5);
			c = 0.5 * ((double)c0[j] + c1[j]);
		} else if (ok1 || (!t0 && t1)) {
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

	/* The floor: view 0's, view 1's moved into view 0, or their mean. */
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
}

/*
 * The temporary files of a run: the frames, one struct pair per frame,
 * and the residuals of the valid pairs; frame I and the nearest accepted
 * frame are the only frames in memory.
 */
struct work {
	struct fbuf *s;
	struct spool ps, rs;
	struct fbuf_frame fr, fk;
};

static int
io_error(int writing)
{
	tool_syserror("cannot %s a temporary file in %s",
	    writing || *spool_write_failed() ? "write" : "read", spool_dir());
	return -1;
}

static int
getf(struct work *wk, size_t i, struct fbuf_frame *fr)
{
	return fbuf_read(wk->s, i, fr) < 0 ? io_error(0) : 0;
}

static int
getp(struct work *wk, size_t i, struct pair *p)
{
	return spool_get(&wk->ps, i, p) < 0 ? io_error(0) : 0;
}

/*
 * Loads pair I and its frame when the pair was accepted, with the joint
 * weights of the absolute-position fit: those of pair_weights() plus the
 * root itself.  Returns 1, 0 for a pair that was not accepted, -1 on error.
 */
static int
load_accepted(struct work *wk, size_t i, struct pair *p, struct fbuf_frame *fr,
    int root, int use_conf, double *w)
{
	if (getp(wk, i, p) < 0)
		return -1;
	if (!p->valid || p->rejected)
		return 0;
	if (getf(wk, i, fr) < 0)
		return -1;
	pair_weights(wk->s, fr, root, use_conf, w);
	w[root] = use_conf ? (double)sconf(fr, 0)[root] * sconf(fr, 1)[root] : 1;
	if (!(w[root] > 0))
		w[root] = 0;
	return 1;
}

static int
putp(struct work *wk, size_t i, const struct pair *p)
{
	return spool_put(&wk->ps, i, p) < 0 ? io_error(1) : 0;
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
				return io_error(0);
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

/* Returns 0, -1 on a write error of FP, -2 after a message. */
static int
write_report(FILE *fp, struct work *wk, const ksk_header *h,
    const struct result *r, const struct jstat *js, const struct opts *o)
{
	const struct fbuf *s = wk->s;
	vec3 ax = v3_unit(v3(r->q.x, r->q.y, r->q.z));
	size_t i;
	int j;

	fprintf(fp, "#summary\tkey\tvalue\n");
	fprintf(fp, "summary\tmethod\t%s\n", o->method == M_HORN ? "horn" : "descent");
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
		struct pair pp, *p = &pp;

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

/*
 * A rejected pair usually has one view wrong in a few joints (a folded
 * leg, swapped legs), and averaging would carry the error into the
 * output.  Each joint on which the aligned root-relative views disagree by
 * more than K times that joint's RMS disagreement (at least K * 10 mm) is
 * taken from the view nearer to the joint in the nearest accepted frame
 * (the mean of its aligned views; the earlier one of two as near); the
 * other joints are averaged.
 */
static int
repairs(struct work *wk, const ksk_header *h, const char *name,
    const struct opts *o, const struct result *r, const struct jstat *js)
{
	const struct fbuf *s = wk->s;
	vec3 a[KSK_MAX_JOINTS], b[KSK_MAX_JOINTS], ra[KSK_MAX_JOINTS], rb[KSK_MAX_JOINTS];
	int root = ksk_header_find_joint(h, o->root);
	size_t i, k, prev = SIZE_MAX, next = 0;
	int have_next = 0, j;

	if (r->rejected == 0)
		return 0;
	for (i = 0; i < s->n; i++) {
		struct pair pp, q, *p = &pp;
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
				if (getp(wk, next, &q) < 0)
					return -1;
				if (q.valid && !q.rejected)
					break;
			}
			if (next >= s->n)
				next = SIZE_MAX;
		}
		k = prev;
		if (next != SIZE_MAX && (prev == SIZE_MAX || next - i < i - prev))
			k = next;
		memset(p->pick, -1, sizeof p->pick);
		list[0] = '\0';
		if (getf(wk, i, &wk->fr) < 0)
			return -1;
		pair_relative(s, &wk->fr, root, a, b);
		if (k != SIZE_MAX) {
			if (getf(wk, k, &wk->fk) < 0)
				return -1;
			pair_relative(s, &wk->fk, root, ra, rb);
		}
		for (j = 0; k != SIZE_MAX && j < s->nj; j++) {
			double lim = js[j].n ? o->reject * sqrt(js[j].rel_sq / (double)js[j].n) : 0;
			vec3 x0 = a[j], x1 = quat_rotate(r->q, b[j]);
			vec3 ref = v3_scale(v3_add(ra[j], quat_rotate(r->q, rb[j])), 0.5);

			if (lim < o->reject * 10)
				lim = o->reject * 10;
			if (j == root || v3_dist(x0, x1) <= lim)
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

/*
 * The alignment, in passes over the spooled frames and pairs: the pair
 * rotations, their median residual, the average of the accepted ones,
 * the translation, the rigid fit, the residuals, the per-joint
 * disagreement and the repairs of rejected pairs.
 */
static int
align(struct work *wk, const ksk_header *h, const char *name, const struct opts *o,
    struct result *r, struct jstat *js)
{
	struct fbuf *s = wk->s;
	struct fbuf_frame *fr = &wk->fr;
	vec3 a[KSK_MAX_JOINTS], b[KSK_MAX_JOINTS];
	double w[KSK_MAX_JOINTS] = { 0 };
	int root = ksk_header_find_joint(h, o->root);
	double sumit = 0;
	quat_avg aq = QUAT_AVG_INIT, ah = QUAT_AVG_INIT;
	struct pair pp, *p = &pp;
	size_t i, nv = 0, na;
	int j;

	memset(r, 0, sizeof *r);

	/* One rotation per pair. */
	for (i = 0; i < s->n; i++) {
		if (getf(wk, i, fr) < 0)
			return -1;
		memset(p, 0, sizeof *p);
		p->index = fr->meta.index;
		if (pair_weights(s, fr, root, o->use_conf, w) > 0) {
			pair_relative(s, fr, root, a, b);
			p->qh = canon(horn_rotation(s->nj, a, b, w));
			if (o->method == M_HORN) {
				p->q = p->qh;
				p->converged = 1;
			} else {
				p->q = descend(s->nj, a, b, w, o->step, o->tol, o->iters,
				    &p->iters, &p->converged);
				if (!p->converged && !o->quiet)
					tool_frame_error(name, (int64_t)i,
					    "descent did not converge in %ld iterations", o->iters);
			}
			p->res = residual(s->nj, a, b, w, p->q);
			p->horn_deg = quat_angle_between(p->q, p->qh) * RAD2DEG;
			if (o->method == M_DESCENT && p->horn_deg > 1 && !o->quiet)
				tool_frame_error(name, (int64_t)i,
				    "descent ended %.2f deg from horn's solution (residual %.1f mm against %.1f mm)",
				    p->horn_deg, p->res, residual(s->nj, a, b, w, p->qh));
			if (isfinite(p->res)) {
				p->valid = 1;
				if (spool_put(&wk->rs, nv, &p->res) < 0)
					return io_error(1);
				nv++;
				r->converged += p->converged;
				sumit += p->iters;
				if (p->iters > r->max_iters)
					r->max_iters = p->iters;
				if (p->horn_deg > r->max_horn_deg)
					r->max_horn_deg = p->horn_deg;
			}
		}
		if (putp(wk, i, p) < 0)
			return -1;
	}
	r->valid = nv;
	if (nv == 0) {
		tool_frame_error(name, -1, "no frame where both views are tracked");
		return -1;
	}
	r->mean_iters = sumit / (double)nv;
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

	/* Reject the outliers and average the rest. */
	na = 0;
	memset(&aq, 0, sizeof aq);
	memset(&ah, 0, sizeof ah);
	for (i = 0; i < s->n; i++) {
		if (getp(wk, i, p) < 0)
			return -1;
		if (!p->valid)
			continue;
		if (p->res > r->threshold) {
			p->rejected = 1;
			r->rejected++;
			if (putp(wk, i, p) < 0)
				return -1;
			continue;
		}
		quat_avg_add(&aq, p->q, 1);
		quat_avg_add(&ah, p->qh, 1);
		na++;
	}
	if (na == 0) {
		tool_frame_error(name, -1, "every pair was rejected (raise --reject)");
		return -1;
	}
	r->q = canon(quat_avg_result(&aq));
	r->q_horn = canon(quat_avg_result(&ah));

	/* Spread of the pair rotations around the average. */
	{
		double sq = 0;

		for (i = 0; i < s->n; i++) {
			if (getp(wk, i, p) < 0)
				return -1;
			if (!p->valid)
				continue;
			p->dev_deg = quat_angle_between(p->q, r->q) * RAD2DEG;
			if (putp(wk, i, p) < 0)
				return -1;
			if (!p->rejected)
				sq += p->dev_deg * p->dev_deg;
		}
		r->spread_deg = sqrt(sq / (double)na);
	}

	/*
	 * The translation given the rotation: the weighted mean of
	 * p0 - R p1 over all joints of the accepted pairs.  At the same time
	 * the sums for the rigid fit of the absolute positions: centroids
	 * and the cross-covariance sum w p1 p0^T.
	 */
	{
		double sw = 0, m[3][3] = { { 0 } };
		vec3 st = v3(0, 0, 0), c0 = v3(0, 0, 0), c1 = v3(0, 0, 0);
		double e_rigid = 0, e_align = 0;
		int pass, rc;

		for (i = 0; i < s->n; i++) {
			const float *p0 = spos(fr, 0), *p1 = spos(fr, 1);

			if ((rc = load_accepted(wk, i, p, fr, root, o->use_conf, w)) < 0)
				return -1;
			if (rc == 0)
				continue;
			for (j = 0; j < s->nj; j++) {
				vec3 x0, x1;

				if (w[j] <= 0)
					continue;
				x0 = v3_from_f(p0 + 3 * j);
				x1 = v3_from_f(p1 + 3 * j);
				st = v3_add(st, v3_scale(v3_sub(x0, quat_rotate(r->q, x1)), w[j]));
				c0 = v3_add(c0, v3_scale(x0, w[j]));
				c1 = v3_add(c1, v3_scale(x1, w[j]));
				sw += w[j];
			}
		}
		if (sw > 0) {
			r->t = v3_scale(st, 1 / sw);
			c0 = v3_scale(c0, 1 / sw);
			c1 = v3_scale(c1, 1 / sw);
		}
		/* Two more passes: the cross-covariance, then the residuals. */
		for (pass = 0; pass < 2; pass++) {
			double ew = 0;

			for (i = 0; i < s->n; i++) {
				const float *p0 = spos(fr, 0), *p1 = spos(fr, 1);

				if ((rc = load_accepted(wk, i, p, fr, root, o->use_conf, w)) < 0)
					return -1;
				if (rc == 0)
					continue;
				for (j = 0; j < s->nj; j++) {
					vec3 x0, x1;
					int k, l;

					if (w[j] <= 0)
						continue;
					x0 = v3_from_f(p0 + 3 * j);
					x1 = v3_from_f(p1 + 3 * j);
					if (pass == 0) {
						double u[3], v[3];

						x0 = v3_sub(x0, c0);
						x1 = v3_sub(x1, c1);
						u[0] = x1.x, u[1] = x1.y, u[2] = x1.z;
						v[0] = x0.x, v[1] = x0.y, v[2] = x0.z;
						for (k = 0; k < 3; k++)
							for (l = 0; l < 3; l++)
								m[k][l] += w[j] * u[k] * v[l];
					} else {
						vec3 dr = v3_sub(x0, v3_add(quat_rotate(r->q_rigid, x1), r->t_rigid));
						vec3 da = v3_sub(x0, v3_add(quat_rotate(r->q, x1), r->t));

						e_rigid += w[j] * v3_dot(dr, dr);
						e_align += w[j] * v3_dot(da, da);
						ew += w[j];
					}
				}
			}
			if (pass == 0) {
				r->q_rigid = canon(horn_from_cov(m));
				r->t_rigid = v3_sub(c0, quat_rotate(r->q_rigid, c1));
			} else if (ew > 0) {
				r->rigid_rms = sqrt(e_rigid / ew);
				r->align_rms = sqrt(e_align / ew);
			}
		}
	}

	/* Per-joint disagreement of the aligned views. */
	memset(js, 0, (size_t)s->nj * sizeof *js);
	for (i = 0; i < s->n; i++) {
		const float *p0 = spos(fr, 0), *p1 = spos(fr, 1);

		if (getp(wk, i, p) < 0)
			return -1;
		if (!p->valid || p->rejected)
			continue;
		if (getf(wk, i, fr) < 0)
			return -1;
		pair_relative(s, fr, root, a, b);
		for (j = 0; j < s->nj; j++) {
			vec3 x0, x1;
			double da, dr;

			if (!finite3(p0 + 3 * j) || !finite3(p1 + 3 * j))
				continue;
			x0 = v3_from_f(p0 + 3 * j);
			x1 = v3_add(quat_rotate(r->q, v3_from_f(p1 + 3 * j)), r->t);
			da = v3_dist(x0, x1);
			dr = v3_dist(a[j], quat_rotate(r->q, b[j]));
			js[j].abs_sq += da * da;
			js[j].rel_sq += dr * dr;
			if (da > js[j].max)
				js[j].max = da;
			js[j].n++;
		}
	}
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

int
main(int argc, char *argv[])
{
	enum { O_REPORT = 256, O_ROOT, O_STEP, O_ITERS, O_TOL, O_REJECT, O_NOCONF,
		O_DROP, O_MAXF, O_STRICT };
	static const struct option longopts[] = {
		{ "method",        required_argument, NULL, 'm' },
		{ "output",        required_argument, NULL, 'o' },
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
		{ "force",         no_argument,       NULL, 'f' },
		{ "help",          no_argument,       NULL, 'h' },
		{ "version",       no_argument,       NULL, 'V' },
		{ NULL, 0, NULL, 0 }
	};
	struct opts o = {
		.root = "torso", .method = M_DESCENT, .use_conf = 1, .step = 1,
		.tol = 1e-9, .reject = 3, .iters = 1000, .max_frames = 10000000
	};
	struct fbuf s;
	static struct work wk;
	struct pair pp;
	struct jstat js[KSK_MAX_JOINTS];
	struct result r;
	const char *inpath;
	tool_in in;
	tool_out *out, *rep = NULL;
	ksk_header *oh = NULL;
	ksk_writer *w = NULL;
	ksk_frame f;
	char buf[256];
	int c, rc;
	size_t i;

	tool_init(argc, argv);
	memset(&s, 0, sizeof s);
	wk.s = &s;
	while ((c = getopt_long(argc, argv, "m:o:qfhV", longopts, NULL)) != -1) {
		switch (c) {
		case 'm':
			if (strcmp(optarg, "descent") == 0)
				o.method = M_DESCENT;
			else if (strcmp(optarg, "horn") == 0)
				o.method = M_HORN;
			else {
				tool_error("invalid value '%s' for --method: expected descent or horn", optarg);
				usage(stderr, EXIT_USAGE);
			}
			break;
		case 'o': o.out = optarg; break;
		case O_REPORT: o.report = optarg; break;
		case O_ROOT: o.root = optarg; break;
		case O_STEP: o.step = opt_double("step", optarg, 1e-6, 2); break;
		case O_ITERS: o.iters = opt_long("iterations", optarg, 1, 1000000); break;
		case O_TOL: o.tol = opt_double("tolerance", optarg, 0, 1); break;
		case O_REJECT: o.reject = opt_double("reject", optarg, 0, 1e6); break;
		case O_NOCONF: o.use_conf = 0; break;
		case O_DROP: o.drop = 1; break;
		case O_MAXF: o.max_frames = opt_long("max-frames", optarg, 1, 1000000000); break;
		case 'q': o.quiet = 1; break;
		case O_STRICT: o.strict = 1; break;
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
	if (o.report && strcmp(o.report, "-") == 0 && (!o.out || strcmp(o.out, "-") == 0)) {
		tool_error("the report and the stream cannot both go to standard output");
		usage(stderr, EXIT_USAGE);
	}

	if (!(out = tool_out_open(o.out, 1, o.force)))
		return tool_out_refused() ? EXIT_USAGE : EXIT_DATA;
	if (tool_in_open(&in, inpath, KSK_KIND_SKELETON) < 0) {
		tool_out_discard(out);
		return EXIT_DATA;
	}
	if (ksk_header_views(in.h) != 2) {
		tool_header_error(inpath, "expected two views, got %d (pair two streams with ksync first)",
		    ksk_header_views(in.h));
		goto fail_in;
	}
	if (ksk_header_space(in.h) == KSK_SPACE_ROOT) {
		tool_header_error(inpath, "stream is root-relative; kalign needs each view's camera space");
		goto fail_in;
	}
	if (ksk_header_find_joint(in.h, o.root) < 0) {
		tool_header_error(inpath, "no joint '%s' in the joint set", o.root);
		goto fail_in;
	}
	if (ksk_header_joints(in.h) < 4) {
		tool_header_error(inpath, "%d joints: kalign needs the root and at least 3 more",
		    ksk_header_joints(in.h));
		goto fail_in;
	}
	if (!(ksk_header_fields(in.h) & KSK_F_CONF))
		o.use_conf = 0;
	if (fbuf_open(&s, 2, ksk_header_joints(in.h), (size_t)o.max_frames) < 0 ||
	    spool_open(&wk.ps, sizeof(struct pair)) < 0 || spool_open(&wk.rs, sizeof(double)) < 0) {
		tool_syserror("cannot create a temporary file in %s", spool_dir());
		goto fail_in;
	}

	/* Pass 1: buffer the frames. */
	ksk_frame_init(&f, in.h);
	while ((rc = tool_in_next(&in, &f)) > 0) {
		int e = fbuf_add(&s, &f);

		if (e == -1) {
			tool_frame_error(inpath, (int64_t)s.n,
			    "more than %ld frames; raise --max-frames", o.max_frames);
			goto fail_in;
		}
		if (e < 0) {
			io_error(1);
			goto fail_in;
		}
	}
	if (rc < 0)
		goto fail_in;

	if (align(&wk, in.h, inpath, &o, &r, js) < 0)
		goto fail_in;
	judge(&r);
	if (!o.quiet)
		summarise(inpath, &s, in.h, &r, js, &o);
	if (o.strict && r.verdict != V_GOOD) {
		tool_frame_error(inpath, -1, "the alignment is %s (--strict): %s", verdict_name[r.verdict],
		    r.reasons);
		goto fail_in;
	}

	if (o.report) {
		if (!(rep = tool_out_open(o.report, 0, 1)))
			goto fail_in;
		/* Flushed now, so that a failing report leaves no stream behind. */
		if ((rc = write_report(tool_out_fp(rep), &wk, in.h, &r, js, &o)) == -2)
			goto fail_in;
		if (rc < 0 || fflush(tool_out_fp(rep)) != 0) {
			tool_syserror("%s: write error", tool_out_name(rep));
			goto fail_in;
		}
	}

	/* Pass 2: the combined stream. */
	if (!(oh = ksk_header_dup(in.h)) || ksk_header_set_views(oh, 1) != KSK_OK) {
		tool_error("out of memory");
		goto fail_in;
	}
	rc = KSK_OK;
	fmt_pose(buf, sizeof buf, r.q, r.t);
	rc |= ksk_header_set_meta(oh, "align.pose", buf);
	fmt_pose(buf, sizeof buf, r.q_rigid, r.t_rigid);
	rc |= ksk_header_set_meta(oh, "align.rigid_pose", buf);
	rc |= ksk_header_set_meta(oh, "align.method", o.method == M_HORN ? "horn" : "descent");
	rc |= set_meta_num(oh, "align.pairs", "%.0f", (double)r.valid);
	rc |= set_meta_num(oh, "align.rejected", "%.0f", (double)r.rejected);
	rc |= set_meta_num(oh, "align.residual_mm", "%.3f", r.median);
	rc |= set_meta_num(oh, "align.spread_deg", "%.4f", r.spread_deg);
	rc |= ksk_header_set_meta(oh, "align.verdict", verdict_name[r.verdict]);
	if (r.verdict)
		rc |= ksk_header_set_meta(oh, "align.verdict_reasons", r.reasons);
	if (rc != KSK_OK) {
		tool_error("cannot set the metadata: %s", ksk_strerror(rc));
		goto fail_in;
	}
	if (!(w = tool_writer_open(out, oh, 0)))
		goto fail_in;
	ksk_frame_init(&f, oh);
	for (i = 0; i < s.n; i++) {
		if (getp(&wk, i, &pp) < 0)
			goto fail_in;
		if (o.drop && pp.rejected)
			continue;
		if (getf(&wk, i, &wk.fr) < 0)
			goto fail_in;
		combine(&s, &wk.fr, &r, o.use_conf, pp.rejected ? pp.pick : NULL, &f);
		if (tool_writer_put(w, out, &f) < 0)
			goto fail_in;
	}
	if (tool_writer_finish(w, out) < 0) {
		out = NULL;
		goto fail_rep;
	}
	if (rep && tool_out_commit(rep) < 0) {
		rep = NULL;
		goto fail;
	}
	tool_in_close(&in);
	ksk_header_free(oh);
	spool_close(&wk.ps);
	spool_close(&wk.rs);
	fbuf_free(&s);
	return EXIT_SUCCESS;

fail_in:
	if (w)
		tool_writer_discard(w, out);
	else if (out)
		tool_out_discard(out);
fail_rep:
	if (rep)
		tool_out_discard(rep);
fail:
	tool_in_close(&in);
	ksk_header_free(oh);
	spool_close(&wk.ps);
	spool_close(&wk.rs);
	fbuf_free(&s);
	return EXIT_DATA;
}
