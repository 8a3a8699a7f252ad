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

/* RUN[k] = the number of frames from k on that are tracked and in k's
 * segment (0 if k is not tracked).  NULL after a message. */
static long *
run_lengths(const km_take *t)
{
	long *run = malloc((size_t)(t->n > 0 ? t->n : 1) * sizeof(long)), k;

	if (run == NULL) {
		tool_error("out of memory");
		return NULL;
	}
	for (k = t->n - 1; k >= 0; k--)
		run[k] = !t->tracked[k] ? 0 : k + 1 < t->n &&
		    t->segment[k + 1] == t->segment[k] ? run[k + 1] + 1 : 1;
	return run;
}

/* Poses k, k + s, ..., k + (W - 1) s are one window: the frames from the
 * first to the last all tracked and in one segment. */
static int
window_ok(const long *run, long k, long s, int W)
{
	return run[k] >= (long)(W - 1) * s + 1;
}

/* Marks frames FIRST..LAST in the difference array DIFF. */
static void
span_add(long *diff, long first, long last)
{
	diff[first]++;
	diff[last + 1]--;
}

/* Frames of N marked at least once in DIFF (which is cleared). */
static long
span_count(long *diff, long n)
{
	long k, c = 0, cnt = 0;

	for (k = 0; k < n; k++) {
		c += diff[k];
		if (c > 0)
			cnt++;
		diff[k] = 0;
	}
	diff[n] = 0;
	return cnt;
}

static int
ref_prepare(struct ref *rf, const km_opts *o, double rate)
{
	long total = 0, nwin = 0, base, k, npairs = 0;
	double esum = 0;
	long stride[KM_MAX_REFS], *run[KM_MAX_REFS] = { NULL }, *diff = NULL;
	int i, W, rc = -1;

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
			goto out;
		if ((run[i] = run_lengths(&rf->take[i])) == NULL)
			goto out;
		total += rf->take[i].n;
	}
	rf->nframes = total;
	if ((double)total * rf->dim > (double)KM_MAX_VALUES) {
		tool_error("reference of %ld frames is too large", total);
		goto out;
	}
	rf->pose = malloc((size_t)(total > 0 ? total : 1) * rf->dim * sizeof(float));
	if (rf->pose == NULL) {
		tool_error("out of memory");
		goto out;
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
			if (window_ok(run[i], k, s, 2)) {
				esum += met_energy(t->nj, km_pose(t, k), km_pose(t, k + s));
				npairs++;
			}
			if (window_ok(run[i], k, s, W))
				nwin++;
		}
	}
	if (rf->npose == 0) {
		tool_frame_error(tool_name(rf->take[0].path), -1, "no tracked frame in "
		    "the reference%s", rf->ntake > 1 ? " or the ones after it" : "");
		goto out;
	}
	if (npairs == 0) {
		tool_frame_error(tool_name(rf->take[0].path), -1, "reference too short "
		    "for its energy at %g Hz", rate);
		goto out;
	}
	rf->energy = esum / npairs;
	rf->pix = bme_index_new(rf->pose, (int)rf->npose, rf->dim);
	if (rf->pix == NULL) {
		tool_error("out of memory");
		goto out;
	}
	if (nwin == 0) {
		tool_error("reference has no window of %d frames at %g Hz; "
		    "use a shorter --match-window (now %g s)", W, rate, o->match_window);
		goto out;
	}
	if ((double)nwin * W * rf->dim > (double)KM_MAX_VALUES) {
		tool_error("reference too large for windows of %d frames; "
		    "use a shorter --match-window", W);
		goto out;
	}
	rf->win = malloc((size_t)nwin * W * rf->dim * sizeof(float));
	rf->win_first = malloc((size_t)nwin * sizeof(long));
	rf->win_last = malloc((size_t)nwin * sizeof(long));
	diff = calloc((size_t)total + 1, sizeof(long));
	if (rf->win == NULL || rf->win_first == NULL || rf->win_last == NULL ||
	    diff == NULL) {
		tool_error("out of memory");
		goto out;
	}
	base = 0;
	for (i = 0; i < rf->ntake; i++) {
		const km_take *t = &rf->take[i];
		long s = stride[i];

		for (k = 0; k < t->n; k++) {
			float *v;
			int w;

			if (!window_ok(run[i], k, s, W))
				continue;
			v = rf->win + (size_t)rf->nwin * W * rf->dim;
			for (w = 0; w < W; w++)
				met_reface(&t->skel, km_pose(t, k + w * s),
				    (float (*)[3])(v + (size_t)w * rf->dim));
			rf->win_first[rf->nwin] = base + k;
			rf->win_last[rf->nwin] = base + k + (long)(W - 1) * s;
			span_add(diff, rf->win_first[rf->nwin], rf->win_last[rf->nwin]);
			rf->nwin++;
		}
		base += t->n;
	}
	rf->coverable = span_count(diff, total);
	rf->wix = bme_index_new(rf->win, (int)rf->nwin, W * rf->dim);
	if (rf->wix == NULL) {
		tool_error("out of memory");
		goto out;
	}
	rc = 0;
out:
	for (i = 0; i < rf->ntake; i++)
		free(run[i]);
	free(diff);
	return rc;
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
	long *cover;            /* difference array over the reference's frames */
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
	double lenref[KSK_MAX_JOINTS], cur[KSK_MAX_JOINTS], sum = 0;
	long k, L, nstart, *run, cnt = 0;
	int b, W = rf->W, dim = rf->dim, hint = -2;

	memset(s, 0, sizeof(*s));
	s->n = t->n;
	s->energy = malloc(n * sizeof(double));
	s->smooth = malloc(n * sizeof(double));
	s->ke = malloc(n * sizeof(double));
	s->lle = malloc(n * sizeof(double));
	s->bme = malloc(n * sizeof(double));
	s->bmew = malloc(n * sizeof(double));
	s->match = malloc(n * sizeof(long));
	s->cover = calloc((size_t)rf->nframes + 1, sizeof(long));
	s->buf = malloc(n * dim * sizeof(float));
	if (s->energy == NULL || s->smooth == NULL || s->ke == NULL ||
	    s->lle == NULL || s->bme == NULL || s->bmew == NULL ||
	    s->match == NULL || s->cover == NULL || s->buf == NULL) {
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
		double v2 = 0;
		long i;
		int j;

		/* the start frames are the LLE's own reference (the seed's
		 * last frame is exactly it): averaging them in would dilute
		 * the error of the generated frames.  Start frames that are
		 * the whole stream make its average bones the reference, and
		 * every frame is measured. */
		s->lle[k] = k < nstart && nstart < t->n ? NAN :
		    met_lle(&t->skel, p, lenref);
		s->energy[k] = k > 0 && t->segment[k - 1] == t->segment[k] ?
		    met_energy(t->nj, km_pose(t, k - 1), p) : NAN;
		/* mean energy of the last L steps of this segment, normalised:
		 * a running sum, restarted at each segment */
		if (isnan(s->energy[k])) {
			sum = 0;
			cnt = 0;
		} else {
			sum += s->energy[k];
			if (++cnt > L) {
				sum -= s->energy[k - L];
				cnt = L;
			}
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
		/* the pose after the previous match is a good first guess */
		hint = o->scan ? bme_brute_nearest(rf->pose, (int)rf->npose, dim,
		    s->buf + (size_t)k * dim, &s->bme[k]) :
		    bme_index_nearest_hint(rf->pix, s->buf + (size_t)k * dim, hint + 1,
		    &s->bme[k], NULL);
		s->bme[k] /= t->nj;
	}
	/* a window of W consecutive re-faced rollout poses is contiguous in
	 * buf, laid out like the reference's windows */
	if ((run = run_lengths(t)) == NULL)
		return -1;
	for (k = 0; k < t->n; k++) {
		double d2;

		s->bmew[k] = NAN;
		s->match[k] = -1;
		if (!window_ok(run, k, 1, W))
			continue;
		s->match[k] = o->scan ? bme_brute_nearest(rf->win, (int)rf->nwin, W * dim,
		    s->buf + (size_t)k * dim, &d2) :
		    bme_index_nearest_hint(rf->wix, s->buf + (size_t)k * dim,
		    k > 0 && s->match[k - 1] >= 0 ? (int)s->match[k - 1] + 1 : -1, &d2, NULL);
		s->bmew[k] = d2 / ((double)t->nj * W);
	}
	free(run);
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

/*
 * How cyclic the energy curve E[0 .. N-1] is (7.2: "a good quality cyclic
 * animation will also show a cycle pattern in the energy"): the highest
 * autocorrelation of E over lags from 0.5 s to 10 s (at most a third of
 * the curve, and 4096 steps), and that lag in seconds.  Steps that are NaN
 * (segment starts) are left out of every sum.  NaN when the curve is too
 * short or constant (a frozen pose).
 */
static void
energy_cycle(const double *e, long n, double rate, double *peak, double *period)
{
	double m = 0, var = 0, best = -INFINITY;
	long k, lag, cnt = 0, lo, hi, at = 0;

	*peak = *period = NAN;
	for (k = 0; k < n; k++)
		if (!isnan(e[k])) {
			m += e[k];
			cnt++;
		}
	if (cnt < 3)
		return;
	m /= cnt;
	for (k = 0; k < n; k++)
		if (!isnan(e[k]))
			var += (e[k] - m) * (e[k] - m);
	lo = lround(0.5 * rate);
	if (lo < 2)
		lo = 2;
	hi = lround(10 * rate);
	if (hi > n / 3)
		hi = n / 3;
	if (hi > 4096)
		hi = 4096;
	if (hi < lo || !(var > 1e-12 * (m * m + 1) * cnt))
		return;
	for (lag = lo; lag <= hi; lag++) {
		double c = 0;

		for (k = 0; k + lag < n; k++)
			if (!isnan(e[k]) && !isnan(e[k + lag]))
				c += (e[k] - m) * (e[k + lag] - m);
		if (c / var > best) {
			best = c / var;
			at = lag;
		}
	}
	*peak = best;
	*period = at / rate;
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
	snprintf(name, sizeof(name), "fse_xy_%shz_mm2", rn);
	km_row_add(tb, name, met_feet_fse_xy(&f));
	snprintf(name, sizeof(name), "fse_xz_%shz_mm2", rn);
	km_row_add(tb, name, met_feet_fse_xz(&f));
	snprintf(name, sizeof(name), "slide_%shz_mm_s", rn);
	km_row_add(tb, name, met_feet_slide(&f));
	snprintf(name, sizeof(name), "slideh_%shz_mm_s", rn);
	km_row_add(tb, name, met_feet_slide_h(&f));
	snprintf(name, sizeof(name), "skate_%shz", rn);
	km_row_add(tb, name, t->space == KSK_SPACE_WORLD ? met_feet_skate(&f) : NAN);
}

/* Whether a foot rate before the FI-th gives the same stride. */
static int
stride_seen(const km_opts *o, int fi, double rate)
{
	long st = lround(rate / o->foot_rates[fi]);
	int i;

	for (i = 0; i < fi; i++)
		if (lround(rate / o->foot_rates[i]) == st)
			return 1;
	return 0;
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

			/* the stream's own rate and a repeated rate give columns
			 * already in the row */
			if (st > 1 && !stride_seen(o, fi, rate))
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
		energy_cycle(s->energy, nt, rate, &v, &e);
		km_row_add(tb, "tbe_cycle", v);
		km_row_add(tb, "tbe_period_s", e);
		km_row_add(tb, "deadlock", isnan(emin) ? NAN : emin < o->deadlock);
		km_row_add(tb, "chaos", isnan(emax) ? NAN : emax > o->chaos);
		mean_over(s->ke, nt, &v, NULL, NULL);
		km_row_add(tb, "ke_mm2_s2", v);
		mean_over(s->bme, nt, &v, NULL, NULL);
		km_row_add(tb, "bme_mm2", v);
		/* windows that end inside the first NT frames */
		for (k = 0; k + rf->W <= nt; k++) {
			long m = s->match[k];
			if (m >= 0 && s->bmew[k] <= o->cover_mse)
				span_add(s->cover, rf->win_first[m], rf->win_last[m]);
		}
		covered = span_count(s->cover, rf->nframes);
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

/* The outputs of --long: the table, and the --curve and --recovery
 * files, each committed only when the whole run succeeds. */
struct long_out {
	km_sink out, curve, recov;
	km_table tb;
	FILE *cfp, *rfp;	/* NULL without --curve, --recovery */
	int open_out, open_curve, open_recov;
	int curve_header, recov_header;
};

/* Opens L's outputs; an exit status, EXIT_SUCCESS when all are open. */
static int
long_open(struct long_out *l, const km_opts *o)
{
	int refused;

	memset(l, 0, sizeof *l);
	if ((l->tb.fp = km_sink_open(&l->out, o->output, &refused)) == NULL)
		return refused ? EXIT_USAGE : EXIT_DATA;
	l->open_out = 1;
	if (o->curve != NULL) {
		if ((l->cfp = km_sink_open(&l->curve, o->curve, &refused)) == NULL)
			return refused ? EXIT_USAGE : EXIT_DATA;
		l->open_curve = 1;
	}
	if (o->recovery != NULL) {
		if ((l->rfp = km_sink_open(&l->recov, o->recovery, &refused)) == NULL)
			return refused ? EXIT_USAGE : EXIT_DATA;
		l->open_recov = 1;
	}
	return EXIT_SUCCESS;
}

/* Commits L's outputs, the table last, so that a failed curve leaves no
 * table behind; 0 or -1. */
static int
long_commit(struct long_out *l)
{
	if (l->open_recov) {
		l->open_recov = 0;
		if (km_sink_commit(&l->recov) < 0)
			return -1;
	}
	if (l->open_curve) {
		l->open_curve = 0;
		if (km_sink_commit(&l->curve) < 0)
			return -1;
	}
	l->open_out = 0;
	return km_sink_commit(&l->out);
}

/* Discards what of L is still open. */
static void
long_discard(struct long_out *l)
{
	if (l->open_recov)
		km_sink_discard(&l->recov);
	if (l->open_curve)
		km_sink_discard(&l->curve);
	if (l->open_out)
		km_sink_discard(&l->out);
}

/* Loads the reference takes of --ref into RF; 0 or -1. */
static int
refs_load(struct ref *rf, const km_opts *o)
{
	int i;

	for (i = 0; i < o->nrefs; i++) {
		if (km_take_load(&rf->take[i], o->refs[i]) < 0)
			return -1;
		rf->ntake++;
		if (!km_same_joints(&rf->take[i], &rf->take[0])) {
			tool_header_error(o->refs[i], "joint set differs from that of '%s'",
			    tool_name(o->refs[0]));
			return -1;
		}
	}
	return 0;
}

/* Loads the rollout PATH into T and checks it against the references;
 * its rate goes to *RATE.  With --contact-height its contacts are the
 * feet below that height.  0, or -1 with T freed. */
static int
rollout_load(km_take *t, const char *path, const km_opts *o,
    const struct ref *rf, double *rate)
{
	int fi;

	if (km_take_load(t, path) < 0)
		return -1;
	if (!km_same_joints(t, &rf->take[0])) {
		tool_header_error(path, "joint set differs from that of '%s'",
		    tool_name(o->refs[0]));
		goto bad;
	}
	if (t->space == KSK_SPACE_CAMERA) {
		tool_header_error(path, "camera-space stream; the foot metrics "
		    "need world space (kfloor)");
		goto bad;
	}
	if (km_contact_apply(o, t) < 0)
		goto bad;
	if (!isnan(o->contact_height)) {
		long k;
		int f;

		for (k = 0; k < t->n; k++)
			for (f = 0; f < 2; f++)
				t->contact[k][f] = km_pose(t, k)[t->skel.foot[f]][1] <
				    o->contact_height ? KSK_CONTACT_YES : KSK_CONTACT_NO;
	}
	*rate = km_rate(path, t->rate, o->rate);
	if (*rate < 0 || t->n == 0) {
		if (t->n == 0 && *rate > 0)
			tool_frame_error(path, -1, "no frames");
		goto bad;
	}
	for (fi = 0; fi < o->nfoot_rates; fi++)
		if (stride_of(path, *rate, o->foot_rates[fi]) < 0)
			goto bad;
	return 0;
bad:
	km_take_free(t);
	return -1;
}

/* The rows of rollout T (PATH, keyed KEY) in L's outputs; 0 or -1. */
static int
rollout_rows(struct long_out *l, const km_opts *o, km_take *t,
    const struct ref *rf, double rate, const char *key, const char *path)
{
	struct series s;
	int rc = series_compute(&s, t, rf, o, rate);

	if (rc == 0)
		rc = long_rows(&l->tb, o, t, &s, rf, rate, key);
	if (rc == 0 && l->cfp != NULL)
		curve_rows(l->cfp, &l->curve_header, &s, rate, key);
	if (rc == 0 && l->rfp != NULL)
		rc = km_recovery_rows(l->rfp, &l->recov_header, o, key, path, s.bmew,
		    s.smooth, s.n, rf->W, rate);
	series_free(&s);
	return rc;
}

int
km_long(km_opts *o, int argc, char **argv)
{
	static struct ref rf;
	struct long_out l;
	double rate0 = 0;
	int i, status;

	memset(&l, 0, sizeof l);
	if (refs_load(&rf, o) < 0) {
		status = EXIT_DATA;
		goto done;
	}
	if ((status = long_open(&l, o)) != EXIT_SUCCESS)
		goto done;
	status = EXIT_DATA;
	for (i = 0; i < argc; i++) {
		const char *key = o->name != NULL ? o->name : tool_name(argv[i]);
		km_take t;
		double rate;
		int rc;

		if (rollout_load(&t, argv[i], o, &rf, &rate) < 0)
			goto done;
		/* The references are resampled once, at the first rollout's
		 * rate, which every other rollout must share. */
		if (rate0 == 0) {
			rate0 = rate;
			rc = ref_prepare(&rf, o, rate);
		} else if ((rc = rate != rate0 ? -1 : 0) < 0)
			tool_header_error(argv[i], "rate %g Hz differs from the first rollout's %g Hz",
			    rate, rate0);
		if (rc == 0)
			rc = rollout_rows(&l, o, &t, &rf, rate, key, argv[i]);
		km_take_free(&t);
		if (rc < 0)
			goto done;
	}
	if (long_commit(&l) == 0)
		status = EXIT_SUCCESS;
done:
	long_discard(&l);
	ref_free(&rf);
	return status;
}
