/* SPDX-License-Identifier: MIT */
/* kmetric-long.c - the long-term metrics (thesis 7.2): rollouts vs reference */
#include <config.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ksk.h"
#include "common.h"
#include "bme.h"
#include "kmetric.h"
#include "metrics.h"

/* The reference set, prepared for one rollout rate. */
struct ref {
	km_take take[KM_MAX_REFS];
	int ntake;
	double rate;            /* rollout rate it was prepared for, 0 = not yet */
	int nj, dim;            /* dim = nj * 3 */
	/* every tracked pose, re-faced */
	float *pose;
	long npose;
	bme_index *pix;
	/* windows of W poses at the rollout rate, re-faced */
	int W;
	float *win;
	long nwin;
	long *win_first;        /* first frame of each window, in all frames */
	long *win_last;         /* last frame */
	long nframes;           /* frames of all takes together */
	long coverable;         /* frames inside at least one window */
	bme_index *wix;
	double energy;          /* mean energy per step at the rollout rate */
};

/* Stride that samples a stream of rate FROM at rate TO, or -1 after a
 * message when FROM is not a whole multiple of TO. */
static long
stride_of(const char *path, double from, double to)
{
	double r = from / to;
	long s = lround(r);

	if (s < 1 || fabs(r - s) > 0.01 * r) {
		tool_header_error(path, "rate %g Hz is not a whole multiple of %g Hz",
		    from, to);
		return -1;
	}
	return s;
}

static void
ref_free(struct ref *rf)
{
	int i;

	for (i = 0; i < rf->ntake; i++)
		km_take_free(&rf->take[i]);
	bme_index_free(rf->pix);
	bme_index_free(rf->wix);
	free(rf->pose);
	free(rf->win);
	free(rf->win_first);
	free(rf->win_last);
}

/* Poses k, k + s, ..., k + (W - 1) s of T are one window: all tracked,
 * one segment. */
static int
window_ok(const km_take *t, long k, long s, int W)
{
	long last = k + (long)(W - 1) * s, i;

	if (last >= t->n)
		return 0;
	for (i = k; i <= last; i++)
		if (!t->tracked[i] || t->segment[i] != t->segment[k])
			return 0;
	return 1;
}

static int
ref_prepare(struct ref *rf, const km_opts *o, double rate)
{
	long total = 0, nwin = 0, base, k, npairs = 0;
	double esum = 0;
	long stride[KM_MAX_REFS];
	int i, W;
	char *mark;

	rf->rate = rate;
	rf->nj = rf->take[0].nj;
	rf->dim = rf->nj * 3;
	W = (int)lround(o->match_window * rate);
	if (W < 2)
		W = 2;
	rf->W = W;
	for (i = 0; i < rf->ntake; i++) {
		double r = km_rate(rf->take[i].path, rf->take[i].rate, o->rate);
		if (r < 0 || (stride[i] = stride_of(rf->take[i].path, r, rate)) < 0)
			return -1;
		total += rf->take[i].n;
	}
	rf->nframes = total;
	if ((double)total * rf->dim > (double)KM_MAX_VALUES) {
		tool_error("reference of %ld frames is too large", total);
		return -1;
	}
	rf->pose = malloc((size_t)(total > 0 ? total : 1) * rf->dim * sizeof(float));
	if (rf->pose == NULL) {
		tool_error("out of memory");
		return -1;
	}
	/* every tracked pose, and the energy at the rollout's rate */
	for (i = 0; i < rf->ntake; i++) {
		const km_take *t = &rf->take[i];
		long s = stride[i];

		for (k = 0; k < t->n; k++) {
			if (!t->tracked[k])
				continue;
			met_reface(&t->skel, km_pose(t, k),
			    (float (*)[3])(rf->pose + (size_t)rf->npose * rf->dim));
			rf->npose++;
			if (k + s < t->n && t->tracked[k + s] && t->segment[k + s] == t->segment[k]) {
				esum += met_energy(t->nj, km_pose(t, k), km_pose(t, k + s));
				npairs++;
			}
			if (window_ok(t, k, s, W))
				nwin++;
		}
	}
	if (rf->npose == 0) {
		tool_error("no tracked frame in the reference");
		return -1;
	}
	if (npairs == 0) {
		tool_error("reference too short for its energy at %g Hz", rate);
		return -1;
	}
	rf->energy = esum / npairs;
	rf->pix = bme_index_new(rf->pose, (int)rf->npose, rf->dim);
	if (rf->pix == NULL) {
		tool_error("out of memory");
		return -1;
	}
	if (nwin == 0) {
		tool_error("reference has no window of %d frames at %g Hz", W, rate);
		return -1;
	}
	if ((double)nwin * W * rf->dim > (double)KM_MAX_VALUES) {
		tool_error("reference too large for windows of %d frames; "
		    "use a shorter --match-window", W);
		return -1;
	}
	rf->win = malloc((size_t)nwin * W * rf->dim * sizeof(float));
	rf->win_first = malloc((size_t)nwin * sizeof(long));
	rf->win_last = malloc((size_t)nwin * sizeof(long));
	mark = calloc((size_t)total + 1, 1);
	if (rf->win == NULL || rf->win_first == NULL || rf->win_last == NULL ||
	    mark == NULL) {
		free(mark);
		tool_error("out of memory");
		return -1;
	}
	base = 0;
	for (i = 0; i < rf->ntake; i++) {
		const km_take *t = &rf->take[i];
		long s = stride[i];

		for (k = 0; k < t->n; k++) {
			float *v;
			int w;

			if (!window_ok(t, k, s, W))
				continue;
			v = rf->win + (size_t)rf->nwin * W * rf->dim;
			for (w = 0; w < W; w++)
				met_reface(&t->skel, km_pose(t, k + w * s),
				    (float (*)[3])(v + (size_t)w * rf->dim));
			rf->win_first[rf->nwin] = base + k;
			rf->win_last[rf->nwin] = base + k + (long)(W - 1) * s;
			for (long f = rf->win_first[rf->nwin]; f <= rf->win_last[rf->nwin]; f++)
				mark[f] = 1;
			rf->nwin++;
		}
		base += t->n;
	}
	for (k = 0; k < total; k++)
		rf->coverable += mark[k];
	free(mark);
	rf->wix = bme_index_new(rf->win, (int)rf->nwin, W * rf->dim);
	if (rf->wix == NULL) {
		tool_error("out of memory");
		return -1;
	}
	return 0;
}

/* Per-frame series of one rollout. */
struct series {
	long n;
	double *energy;         /* step k-1 -> k, NaN for k = 0 or a new segment */
	double *smooth;         /* energy averaged over the last second, normalised */
	double *ke;             /* root-relative kinetic energy, mm^2/s^2 */
	double *lle;
	double *bme;            /* nearest pose, mm^2 */
	double *bmew;           /* nearest window starting here, mm^2, or NaN */
	long *match;            /* index of that window, or -1 */
	char *cover;            /* scratch for coverage over the reference's frames */
	float *buf;             /* re-faced poses, n x dim */
};

static void
series_free(struct series *s)
{
	free(s->energy);
	free(s->smooth);
	free(s->ke);
	free(s->lle);
	free(s->bme);
	free(s->bmew);
	free(s->match);
	free(s->cover);
	free(s->buf);
	memset(s, 0, sizeof(*s));
}

static int
series_compute(struct series *s, const km_take *t, const struct ref *rf,
    const km_opts *o, double rate)
{
	size_t n = (size_t)t->n;
	double lenref[KSK_MAX_JOINTS], cur[KSK_MAX_JOINTS];
	long k, L, nstart;
	int b, W = rf->W, dim = rf->dim;
	float *q;

	memset(s, 0, sizeof(*s));
	s->n = t->n;
	s->energy = malloc(n * sizeof(double));
	s->smooth = malloc(n * sizeof(double));
	s->ke = malloc(n * sizeof(double));
	s->lle = malloc(n * sizeof(double));
	s->bme = malloc(n * sizeof(double));
	s->bmew = malloc(n * sizeof(double));
	s->match = malloc(n * sizeof(long));
	s->cover = calloc((size_t)rf->nframes + 1, 1);
	s->buf = malloc(n * dim * sizeof(float));
	q = malloc((size_t)W * dim * sizeof(float));
	if (s->energy == NULL || s->smooth == NULL || s->ke == NULL ||
	    s->lle == NULL || s->bme == NULL || s->bmew == NULL ||
	    s->match == NULL || s->cover == NULL || s->buf == NULL || q == NULL) {
		free(q);
		tool_error("out of memory");
		return -1;
	}
	/* LLE against the bone lengths of the first frames */
	nstart = o->start_frames < t->n ? o->start_frames : t->n;
	for (b = 0; b < t->skel.nbones; b++)
		lenref[b] = 0;
	for (k = 0; k < nstart; k++) {
		met_bone_lengths(&t->skel, km_pose(t, k), cur);
		for (b = 0; b < t->skel.nbones; b++)
			lenref[b] += cur[b] / nstart;
	}
	L = lround(rate);
	if (L < 1)
		L = 1;
	for (k = 0; k < t->n; k++) {
		const float (*p)[3] = km_pose(t, k);
		double sum = 0, v2 = 0;
		long i, cnt = 0;
		int j;

		s->lle[k] = met_lle(&t->skel, p, lenref);
		s->energy[k] = k > 0 && t->segment[k - 1] == t->segment[k] ?
		    met_energy(t->nj, km_pose(t, k - 1), p) : NAN;
		/* mean energy of the last L steps of this segment, normalised */
		for (i = k; i > 0 && i > k - L && !isnan(s->energy[i]); i--) {
			sum += s->energy[i];
			cnt++;
		}
		s->smooth[k] = cnt > 0 ? sum / cnt / rf->energy : NAN;
		/* velocity averaged over the 5 steps around k (fairmotion's
		 * sliding window of 2), root-relative, per second */
		for (j = 0; j < t->nj; j++) {
			double d[3] = { 0, 0, 0 };
			int c, m = 0;

			for (i = k - 2; i <= k + 2; i++) {
				if (i - 1 < 0 || i >= t->n || t->segment[i] != t->segment[k] ||
				    t->segment[i - 1] != t->segment[k])
					continue;
				for (c = 0; c < 3; c++)
					d[c] += ((double)km_pose(t, i)[j][c] - km_pose(t, i)[t->skel.root][c]) -
					    ((double)km_pose(t, i - 1)[j][c] - km_pose(t, i - 1)[t->skel.root][c]);
				m++;
			}
			if (m > 0)
				for (c = 0; c < 3; c++) {
					double vc = d[c] / m * rate;
					v2 += vc * vc;
				}
			else
				v2 = NAN;
		}
		s->ke[k] = v2 / t->nj;
		met_reface(&t->skel, p, (float (*)[3])(s->buf + (size_t)k * dim));
		s->bme[k] = 0;
		bme_index_nearest(rf->pix, s->buf + (size_t)k * dim, &s->bme[k], NULL);
		s->bme[k] /= t->nj;
	}
	for (k = 0; k < t->n; k++) {
		double d2;
		int w;

		s->bmew[k] = NAN;
		s->match[k] = -1;
		if (!window_ok(t, k, 1, W))
			continue;
		for (w = 0; w < W; w++)
			memcpy(q + (size_t)w * dim, s->buf + (size_t)(k + w) * dim,
			    (size_t)dim * sizeof(float));
		s->match[k] = bme_index_nearest(rf->wix, q, &d2, NULL);
		s->bmew[k] = d2 / ((double)t->nj * W);
	}
	free(q);
	return 0;
}

static void
mean_over(const double *v, long n, double *mean, double *min, double *max)
{
	double sum = 0, lo = INFINITY, hi = -INFINITY;
	long k, cnt = 0;

	for (k = 0; k < n; k++) {
		if (isnan(v[k]))
			continue;
		sum += v[k];
		cnt++;
		if (v[k] < lo)
			lo = v[k];
		if (v[k] > hi)
			hi = v[k];
	}
	if (mean != NULL)
		*mean = cnt > 0 ? sum / cnt : NAN;
	if (min != NULL)
		*min = cnt > 0 ? lo : NAN;
	if (max != NULL)
		*max = cnt > 0 ? hi : NAN;
}

static void
add_feet(km_table *tb, const km_take *t, long nt, long stride, double rate)
{
	met_feet f;
	char rn[32], name[48];
	long k;

	met_feet_init(&f, rate);
	for (k = 0; k + stride < nt; k++)
		if (t->segment[k] == t->segment[k + stride])
			met_feet_add(&f, &t->skel, km_pose(t, k), t->contact[k],
			    km_pose(t, k + stride), t->contact[k + stride]);
	km_rate_name(rn, sizeof(rn), rate);
	snprintf(name, sizeof(name), "fse_%shz_mm2", rn);
	km_row_add(tb, name, met_feet_fse(&f));
	snprintf(name, sizeof(name), "slide_%shz_mm_s", rn);
	km_row_add(tb, name, met_feet_slide(&f));
	snprintf(name, sizeof(name), "slideh_%shz_mm_s", rn);
	km_row_add(tb, name, met_feet_slide_h(&f));
	snprintf(name, sizeof(name), "skate_%shz", rn);
	km_row_add(tb, name, t->space == KSK_SPACE_WORLD ? met_feet_skate(&f) : NAN);
}

static int
long_rows(km_table *tb, const km_opts *o, const km_take *t, struct series *s,
    const struct ref *rf, double rate, const char *key)
{
	char rn[32], name[48];
	int wi, fi;

	km_rate_name(rn, sizeof(rn), rate);
	for (wi = 0; wi < o->nwindows; wi++) {
		long nt = (long)ceil(o->windows[wi] * rate - 1e-9), k, covered = 0;
		double e, emin, emax, v;

		if (nt > t->n)
			nt = t->n;
		km_row_begin(tb, key);
		km_row_add(tb, "window_s", o->windows[wi]);
		km_row_add(tb, "dur_s", nt / rate);
		km_row_add(tb, "frames", (double)nt);
		add_feet(tb, t, nt, 1, rate);
		for (fi = 0; fi < o->nfoot_rates; fi++) {
			long st = lround(rate / o->foot_rates[fi]);
			add_feet(tb, t, nt, st, rate / st);
		}
		mean_over(s->lle, nt, &v, NULL, NULL);
		km_row_add(tb, "lle_mm2", v);
		mean_over(s->energy, nt, &e, NULL, NULL);
		snprintf(name, sizeof(name), "tbe_%shz_mm2", rn);
		km_row_add(tb, name, e);
		km_row_add(tb, "tbe_norm", e / rf->energy);
		mean_over(s->smooth, nt, NULL, &emin, &emax);
		km_row_add(tb, "tbe_min_norm", emin);
		km_row_add(tb, "tbe_max_norm", emax);
		km_row_add(tb, "deadlock", isnan(emin) ? NAN : emin < o->deadlock);
		km_row_add(tb, "chaos", isnan(emax) ? NAN : emax > o->chaos);
		mean_over(s->ke, nt, &v, NULL, NULL);
		km_row_add(tb, "ke_mm2_s2", v);
		mean_over(s->bme, nt, &v, NULL, NULL);
		km_row_add(tb, "bme_mm2", v);
		/* windows that end inside the first NT frames */
		memset(s->cover, 0, (size_t)rf->nframes);
		for (k = 0; k + rf->W <= nt; k++) {
			long m = s->match[k], f;
			if (m < 0 || !(s->bmew[k] <= o->cover_mse))
				continue;
			for (f = rf->win_first[m]; f <= rf->win_last[m]; f++)
				if (!s->cover[f]) {
					s->cover[f] = 1;
					covered++;
				}
		}
		mean_over(s->bmew, nt - rf->W + 1 > 0 ? nt - rf->W + 1 : 0, &v, NULL, NULL);
		snprintf(name, sizeof(name), "bmew_%df_mm2", rf->W);
		km_row_add(tb, name, v);
		km_row_add(tb, "coverage", (double)covered / rf->coverable);
		if (km_row_end(tb, t->path) < 0)
			return -1;
	}
	return 0;
}

static void
curve_rows(FILE *fp, int *header, const struct series *s, double rate,
    const char *key)
{
	long k;

	if (!*header) {
		fputs("name\tt_s\ttbe_mm2\ttbe_1s_norm\tke_mm2_s2\tlle_mm2\tbme_mm2\tbmew_mm2\n", fp);
		*header = 1;
	}
	for (k = 0; k < s->n; k++) {
		double v[6] = { s->energy[k], s->smooth[k], s->ke[k], s->lle[k],
		    s->bme[k], s->bmew[k] };
		int i;

		for (const char *c = key; *c != '\0'; c++)
			fputc(*c == '\t' || *c == '\n' ? '_' : *c, fp);
		fprintf(fp, "\t%.6g", k / rate);
		for (i = 0; i < 6; i++)
			if (isnan(v[i]))
				fputs("\tnan", fp);
			else if (fabs(v[i]) < KM_ZERO)
				fputs("\t0", fp);
			else
				fprintf(fp, "\t%.6g", v[i]);
		fputc('\n', fp);
	}
}

int
km_long(km_opts *o, int argc, char **argv)
{
	static struct ref rf;
	tool_out *out = NULL, *curve = NULL;
	km_table tb;
	int i, status = EXIT_SUCCESS, curve_header = 0;
	double rate0 = 0;

	memset(&tb, 0, sizeof(tb));
	for (i = 0; i < o->nrefs; i++) {
		if (km_take_load(&rf.take[i], o->refs[i]) < 0)
			goto fail;
		rf.ntake++;
		if (!km_same_joints(&rf.take[i], &rf.take[0])) {
			tool_header_error(o->refs[i], "joint set differs from that of '%s'",
			    tool_name(o->refs[0]));
			goto fail;
		}
	}
	if ((out = tool_out_open(o->output, 0, 0)) == NULL) {
		status = tool_out_refused() ? EXIT_USAGE : EXIT_DATA;
		goto done;
	}
	tb.fp = tool_out_fp(out);
	if (o->curve != NULL && (curve = tool_out_open(o->curve, 0, 0)) == NULL) {
		status = tool_out_refused() ? EXIT_USAGE : EXIT_DATA;
		goto done;
	}
	for (i = 0; i < argc; i++) {
		km_take t;
		struct series s;
		double rate;
		const char *key = o->name != NULL ? o->name : tool_name(argv[i]);
		int fi, rc;

		if (km_take_load(&t, argv[i]) < 0)
			goto fail;
		if (!km_same_joints(&t, &rf.take[0])) {
			tool_header_error(argv[i], "joint set differs from that of '%s'",
			    tool_name(o->refs[0]));
			km_take_free(&t);
			goto fail;
		}
		if (t.space == KSK_SPACE_CAMERA) {
			tool_header_error(argv[i], "camera-space stream; the foot metrics "
			    "need world space (kfloor)");
			km_take_free(&t);
			goto fail;
		}
		rate = km_rate(argv[i], t.rate, o->rate);
		if (rate < 0 || t.n == 0) {
			if (t.n == 0 && rate > 0)
				tool_frame_error(argv[i], -1, "no frames");
			km_take_free(&t);
			goto fail;
		}
		for (fi = 0; fi < o->nfoot_rates; fi++)
			if (stride_of(argv[i], rate, o->foot_rates[fi]) < 0) {
				km_take_free(&t);
				goto fail;
			}
		if (rate0 == 0) {
			rate0 = rate;
			if (ref_prepare(&rf, o, rate) < 0) {
				km_take_free(&t);
				goto fail;
			}
		} else if (rate != rate0) {
			tool_header_error(argv[i], "rate %g Hz differs from the first rollout's %g Hz",
			    rate, rate0);
			km_take_free(&t);
			goto fail;
		}
		rc = series_compute(&s, &t, &rf, o, rate);
		if (rc == 0)
			rc = long_rows(&tb, o, &t, &s, &rf, rate, key);
		if (rc == 0 && curve != NULL)
			curve_rows(tool_out_fp(curve), &curve_header, &s, rate, key);
		series_free(&s);
		km_take_free(&t);
		if (rc < 0)
			goto fail;
	}
	if (curve != NULL) {
		if (tool_out_commit(curve) < 0)
			status = EXIT_DATA;
		curve = NULL;
	}
	if (tool_out_commit(out) < 0)
		status = EXIT_DATA;
	out = NULL;
	goto done;
fail:
	status = EXIT_DATA;
done:
	if (curve != NULL)
		tool_out_discard(curve);
	if (out != NULL)
		tool_out_discard(out);
	ref_free(&rf);
	return status;
}
