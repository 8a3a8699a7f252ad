/* SPDX-License-Identifier: MIT */
/* stats.c - correlation statistics, tests and intervals for kcorr */
#include <config.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "stats.h"

struct pair {
	double a, b;
	size_t i;
};

struct stats_work {
	size_t n;
	struct pair *p;		/* sort buffer */
	double *tmp;		/* merge buffer */
	double *rx, *ry;	/* ranks */
	double *bx, *by;	/* a resample */
	double *qy, *qr;	/* permuted y and its ranks */
	size_t *c;		/* Heap's algorithm counters */
};

const char *
stats_reason(int code)
{
	switch (code) {
	case STATS_OK: return "defined";
	case STATS_U_FEW: return "too few points";
	case STATS_U_CONST_X: return "first variable is constant";
	case STATS_U_CONST_Y: return "second variable is constant";
	case STATS_U_CONST: return "all values are equal";
	case STATS_U_RESAMPLES: return "most resamples are undefined";
	default: return "undefined";
	}
}

stats_work *
stats_work_new(size_t n)
{
	stats_work *w;

	if (n == 0 || n > STATS_MAX_N || (w = calloc(1, sizeof *w)) == NULL)
		return NULL;
	w->n = n;
	w->p = malloc(n * sizeof *w->p);
	w->tmp = malloc(n * sizeof *w->tmp);
	w->rx = malloc(n * sizeof *w->rx);
	w->ry = malloc(n * sizeof *w->ry);
	w->bx = malloc(n * sizeof *w->bx);
	w->by = malloc(n * sizeof *w->by);
	w->qy = malloc(n * sizeof *w->qy);
	w->qr = malloc(n * sizeof *w->qr);
	w->c = malloc(n * sizeof *w->c);
	if (w->p == NULL || w->tmp == NULL || w->rx == NULL || w->ry == NULL ||
	    w->bx == NULL || w->by == NULL || w->qy == NULL || w->qr == NULL ||
	    w->c == NULL) {
		stats_work_free(w);
		return NULL;
	}
	return w;
}

void
stats_work_free(stats_work *w)
{
	if (w == NULL)
		return;
	free(w->p);
	free(w->tmp);
	free(w->rx);
	free(w->ry);
	free(w->bx);
	free(w->by);
	free(w->qy);
	free(w->qr);
	free(w->c);
	free(w);
}

static int
constant(const double *x, size_t n)
{
	size_t i;

	for (i = 1; i < n; i++)
		if (x[i] != x[0])
			return 0;
	return 1;
}

/* Why a resampling test of X and Y (N points, ENOUGH: the caller's own
 * conditions hold) is undefined, set in every CODE; STATS_OK if not. */
static int
resampling_defined(const double *x, const double *y, size_t n, int enough,
    int code[STATS_NCORR])
{
	int k, why = STATS_OK;

	if (!enough)
		why = STATS_U_FEW;
	else if (constant(x, n))
		why = STATS_U_CONST_X;
	else if (constant(y, n))
		why = STATS_U_CONST_Y;
	for (k = 0; k < STATS_NCORR; k++)
		code[k] = why;
	return why;
}

int
stats_mean(const double *x, size_t n, double *mean)
{
	double s = 0;
	size_t i;

	if (n == 0)
		return STATS_U_FEW;
	if (constant(x, n)) {
		*mean = x[0];
		return STATS_OK;
	}
	for (i = 0; i < n; i++)
		s += x[i];
	*mean = s / (double)n;
	return STATS_OK;
}

/* Centered sums of squares and products. */
static void
moments(const double *x, const double *y, size_t n, double *mx, double *my,
    double *sxx, double *syy, double *sxy)
{
	size_t i;

	stats_mean(x, n, mx);
	stats_mean(y, n, my);
	*sxx = *syy = *sxy = 0;
	for (i = 0; i < n; i++) {
		double dx = x[i] - *mx, dy = y[i] - *my;

		*sxx += dx * dx;
		*syy += dy * dy;
		*sxy += dx * dy;
	}
}

int
stats_covariance(const double *x, const double *y, size_t n, double *cov)
{
	double mx, my, sxx, syy, sxy;

	if (n < 2)
		return STATS_U_FEW;
	moments(x, y, n, &mx, &my, &sxx, &syy, &sxy);
	if (fabs(sxy) <= 1e-14 * sqrt(sxx * syy))
		sxy = 0;
	*cov = sxy / (double)(n - 1);
	return STATS_OK;
}

int
stats_pearson(const double *x, const double *y, size_t n, double *r)
{
	double mx, my, sxx, syy, sxy, v;

	if (n < 2)
		return STATS_U_FEW;
	if (constant(x, n))
		return STATS_U_CONST_X;
	if (constant(y, n))
		return STATS_U_CONST_Y;
	moments(x, y, n, &mx, &my, &sxx, &syy, &sxy);
	if (sxx <= 0)
		return STATS_U_CONST_X;
	if (syy <= 0)
		return STATS_U_CONST_Y;
	v = sxy / sqrt(sxx * syy);
	if (fabs(v) <= 1e-14)
		v = 0;
	*r = v > 1 ? 1 : v < -1 ? -1 : v;
	return STATS_OK;
}

static int
cmp_pair(const void *pa, const void *pb)
{
	const struct pair *a = pa, *b = pb;

	if (a->a != b->a)
		return a->a < b->a ? -1 : 1;
	if (a->b != b->b)
		return a->b < b->b ? -1 : 1;
	return a->i < b->i ? -1 : a->i > b->i;
}

void
stats_ranks(const double *x, size_t n, double *ranks, stats_work *w)
{
	size_t i, j, k;

	for (i = 0; i < n; i++) {
		w->p[i].a = x[i];
		w->p[i].b = 0;
		w->p[i].i = i;
	}
	qsort(w->p, n, sizeof *w->p, cmp_pair);
	for (i = 0; i < n; i = j) {
		double r;

		for (j = i + 1; j < n && w->p[j].a == w->p[i].a; j++)
			;
		/* positions i..j-1 hold ranks i+1..j */
		r = ((double)(i + 1) + (double)j) / 2;
		for (k = i; k < j; k++)
			ranks[w->p[k].i] = r;
	}
}

int
stats_spearman(const double *x, const double *y, size_t n, double *rho,
    stats_work *w)
{
	if (n < 2)
		return STATS_U_FEW;
	if (w == NULL || n > w->n)
		return STATS_U_FEW;
	stats_ranks(x, n, w->rx, w);
	stats_ranks(y, n, w->ry, w);
	return stats_pearson(w->rx, w->ry, n, rho);
}

/* Sorts A[0..N-1] ascending with TMP, returning the number of inversions. */
static uint64_t
merge_count(double *a, double *tmp, size_t n)
{
	uint64_t swaps = 0;
	size_t width, lo;

	for (width = 1; width < n; width *= 2) {
		for (lo = 0; lo < n; lo += 2 * width) {
			size_t mid = lo + width < n ? lo + width : n;
			size_t hi = lo + 2 * width < n ? lo + 2 * width : n;
			size_t i = lo, j = mid, k = lo;

			while (i < mid && j < hi) {
				if (a[i] <= a[j]) {
					tmp[k++] = a[i++];
				} else {
					swaps += mid - i;
					tmp[k++] = a[j++];
				}
			}
			while (i < mid)
				tmp[k++] = a[i++];
			while (j < hi)
				tmp[k++] = a[j++];
		}
		memcpy(a, tmp, n * sizeof *a);
	}
	return swaps;
}

/* Pairs tied within runs of equal values of sorted A. */
static uint64_t
tied_pairs(const double *a, size_t n)
{
	uint64_t t = 0;
	size_t i, j;

	for (i = 0; i < n; i = j) {
		for (j = i + 1; j < n && a[j] == a[i]; j++)
			;
		t += (uint64_t)(j - i) * (j - i - 1) / 2;
	}
	return t;
}

int
stats_kendall(const double *x, const double *y, size_t n, double *tau,
    double *s, stats_work *w)
{
	uint64_t n0, n1 = 0, n2, n3 = 0, swaps;
	size_t i, j;
	double num, den;

	if (n < 2 || w == NULL || n > w->n)
		return STATS_U_FEW;
	if (constant(x, n))
		return STATS_U_CONST_X;
	if (constant(y, n))
		return STATS_U_CONST_Y;
	for (i = 0; i < n; i++) {
		w->p[i].a = x[i];
		w->p[i].b = y[i];
		w->p[i].i = i;
	}
	qsort(w->p, n, sizeof *w->p, cmp_pair);
	for (i = 0; i < n; i = j) {
		size_t k, l;

		for (j = i + 1; j < n && w->p[j].a == w->p[i].a; j++)
			;
		n1 += (uint64_t)(j - i) * (j - i - 1) / 2;
		for (k = i; k < j; k = l) {
			for (l = k + 1; l < j && w->p[l].b == w->p[k].b; l++)
				;
			n3 += (uint64_t)(l - k) * (l - k - 1) / 2;
		}
	}
	for (i = 0; i < n; i++)
		w->ry[i] = w->p[i].b;
	swaps = merge_count(w->ry, w->tmp, n);
	n2 = tied_pairs(w->ry, n);
	n0 = (uint64_t)n * (n - 1) / 2;
	num = (double)n0 - (double)n1 - (double)n2 + (double)n3 - 2.0 * (double)swaps;
	den = sqrt((double)(n0 - n1) * (double)(n0 - n2));
	if (s != NULL)
		*s = num;
	*tau = num / den;
	if (*tau > 1)
		*tau = 1;
	else if (*tau < -1)
		*tau = -1;
	return STATS_OK;
}

int
stats_linreg(const double *x, const double *y, size_t n, double *slope,
    double *intercept)
{
	double mx, my, sxx, syy, sxy, b;

	if (n < 2)
		return STATS_U_FEW;
	if (constant(x, n))
		return STATS_U_CONST_X;
	moments(x, y, n, &mx, &my, &sxx, &syy, &sxy);
	if (sxx <= 0)
		return STATS_U_CONST_X;
	b = sxy / sxx;
	if (fabs(sxy) <= 1e-14 * sqrt(sxx * syy))
		b = 0;
	*slope = b;
	*intercept = my - b * mx;
	return STATS_OK;
}

static int
sign(double v)
{
	return (v > 0) - (v < 0);
}

/*
 * The permutation-varying parts of the three statistics for y permuted
 * into QY (values) and QR (ranks): sum of centered products for Pearson
 * and Spearman (the denominators do not change under permutation), and
 * Kendall's C - D (its tie corrections do not change either).
 */
struct perm_state {
	const double *xc, *rxc;
	double obs[STATS_NCORR], tol[STATS_NCORR];
	uint64_t hits[STATS_NCORR];
	signed char sx[STATS_EXACT_LIMIT][STATS_EXACT_LIMIT];
};

static double
dot(const double *a, const double *b, size_t n)
{
	double s = 0;
	size_t i;

	for (i = 0; i < n; i++)
		s += a[i] * b[i];
	return s;
}

static double
kendall_s_small(const struct perm_state *ps, const double *qy, size_t n)
{
	int s = 0;
	size_t i, j;

	for (i = 0; i < n; i++)
		for (j = i + 1; j < n; j++)
			s += ps->sx[i][j] * sign(qy[j] - qy[i]);
	return s;
}

static void
perm_count(struct perm_state *ps, const double *x, size_t n, stats_work *w,
    int exact)
{
	double v[STATS_NCORR], tau;
	int k;

	v[STATS_PEARSON] = dot(ps->xc, w->qy, n);
	v[STATS_SPEARMAN] = dot(ps->rxc, w->qr, n);
	if (exact)
		v[STATS_KENDALL] = kendall_s_small(ps, w->qy, n);
	else if (stats_kendall(x, w->qy, n, &tau, &v[STATS_KENDALL], w) != STATS_OK)
		v[STATS_KENDALL] = 0;
	for (k = 0; k < STATS_NCORR; k++)
		if (fabs(v[k]) >= fabs(ps->obs[k]) - ps->tol[k])
			ps->hits[k]++;
}

uint64_t
stats_permutation(const double *x, const double *y, size_t n,
    size_t exact_max, uint64_t nperm, rng_state *g, double p[STATS_NCORR],
    int code[STATS_NCORR], stats_work *w)
{
	struct perm_state ps;
	double mx, my, mrx, sxx, syy, sxy, tau, *xc, *rxc;
	uint64_t total = 0;
	size_t i, j;
	int k, exact;

	if (resampling_defined(x, y, n, n >= 2 && w != NULL && n <= w->n,
	    code) != STATS_OK)
		return 0;
	if (exact_max > STATS_EXACT_LIMIT)
		exact_max = STATS_EXACT_LIMIT;
	exact = n <= exact_max;
	if (!exact && nperm == 0) {
		for (k = 0; k < STATS_NCORR; k++)
			code[k] = STATS_U_FEW;
		return 0;
	}

	/* centered x and x ranks live in bx and by; y and its ranks in qy, qr */
	stats_ranks(x, n, w->rx, w);
	stats_ranks(y, n, w->qr, w);
	xc = w->bx;
	rxc = w->by;
	moments(x, y, n, &mx, &my, &sxx, &syy, &sxy);
	stats_mean(w->rx, n, &mrx);
	for (i = 0; i < n; i++) {
		xc[i] = x[i] - mx;
		rxc[i] = w->rx[i] - mrx;
		w->qy[i] = y[i];
	}
	ps.xc = xc;
	ps.rxc = rxc;
	ps.obs[STATS_PEARSON] = dot(xc, w->qy, n);
	ps.obs[STATS_SPEARMAN] = dot(rxc, w->qr, n);
	ps.tol[STATS_PEARSON] = 1e-9 * sqrt(sxx * syy);
	ps.tol[STATS_SPEARMAN] = 1e-9 * (double)n * (double)n * (double)n;
	ps.tol[STATS_KENDALL] = 0.5;
	if (exact) {
		for (i = 0; i < n; i++)
			for (j = 0; j < n; j++)
				ps.sx[i][j] = (signed char)sign(x[j] - x[i]);
		ps.obs[STATS_KENDALL] = kendall_s_small(&ps, w->qy, n);
	} else {
		stats_kendall(x, y, n, &tau, &ps.obs[STATS_KENDALL], w);
	}
	memset(ps.hits, 0, sizeof ps.hits);

	if (exact) {
		/* Heap's algorithm, iterative: every permutation once */
		memset(w->c, 0, n * sizeof *w->c);
		perm_count(&ps, x, n, w, 1);
		total = 1;
		for (i = 1; i < n;) {
			if (w->c[i] < i) {
				size_t a = i % 2 == 0 ? 0 : w->c[i];
				double t;

				t = w->qy[a]; w->qy[a] = w->qy[i]; w->qy[i] = t;
				t = w->qr[a]; w->qr[a] = w->qr[i]; w->qr[i] = t;
				perm_count(&ps, x, n, w, 1);
				total++;
				w->c[i]++;
				i = 1;
			} else {
				w->c[i] = 0;
				i++;
			}
		}
		for (k = 0; k < STATS_NCORR; k++)
			p[k] = (double)ps.hits[k] / (double)total;
	} else {
		uint64_t it;

		for (it = 0; it < nperm; it++) {
			for (i = n - 1; i > 0; i--) {
				size_t a = rng_below(g, i + 1);
				double t;

				t = w->qy[a]; w->qy[a] = w->qy[i]; w->qy[i] = t;
				t = w->qr[a]; w->qr[a] = w->qr[i]; w->qr[i] = t;
			}
			perm_count(&ps, x, n, w, 0);
		}
		total = nperm;
		for (k = 0; k < STATS_NCORR; k++)
			p[k] = (1.0 + (double)ps.hits[k]) / (1.0 + (double)nperm);
	}
	for (k = 0; k < STATS_NCORR; k++)
		if (p[k] > 1)
			p[k] = 1;
	return total;
}

double
stats_quantile(const double *s, size_t n, double p)
{
	double h = (double)(n - 1) * p;
	size_t lo = (size_t)floor(h);

	if (lo + 1 >= n)
		return s[n - 1];
	return s[lo] + (h - (double)lo) * (s[lo + 1] - s[lo]);
}

void
stats_bootstrap(const double *x, const double *y, size_t n, size_t b,
    double level, rng_state *g, double lo[STATS_NCORR], double hi[STATS_NCORR],
    int code[STATS_NCORR], double *buf, stats_work *w)
{
	size_t cnt[STATS_NCORR] = { 0 }, it, i;
	int k;

	if (resampling_defined(x, y, n, n >= 3 && b != 0 && w != NULL &&
	    n <= w->n, code) != STATS_OK)
		return;
	for (it = 0; it < b; it++) {
		double v;

		for (i = 0; i < n; i++) {
			size_t j = rng_below(g, n);

			w->bx[i] = x[j];
			w->by[i] = y[j];
		}
		if (stats_pearson(w->bx, w->by, n, &v) == STATS_OK)
			buf[STATS_PEARSON * b + cnt[STATS_PEARSON]++] = v;
		if (stats_spearman(w->bx, w->by, n, &v, w) == STATS_OK)
			buf[STATS_SPEARMAN * b + cnt[STATS_SPEARMAN]++] = v;
		if (stats_kendall(w->bx, w->by, n, &v, NULL, w) == STATS_OK)
			buf[STATS_KENDALL * b + cnt[STATS_KENDALL]++] = v;
	}
	for (k = 0; k < STATS_NCORR; k++) {
		double *s = buf + (size_t)k * b, a = (1 - level) / 2;

		if (cnt[k] * 2 <= b) {
			code[k] = STATS_U_RESAMPLES;
			continue;
		}
		qsort(s, cnt[k], sizeof *s, stats_cmp_double);
		lo[k] = stats_quantile(s, cnt[k], a);
		hi[k] = stats_quantile(s, cnt[k], 1 - a);
	}
}

int
stats_kalpha_interval(const double *v, size_t units, size_t coders,
    double *alpha, size_t *pairable)
{
	double sum = 0, mean, ss = 0, d_o = 0, d_e, first = 0;
	size_t u, c, n = 0;
	int allsame = 1;

	for (u = 0; u < units; u++) {
		const double *row = v + u * coders;
		size_t m = 0;

		for (c = 0; c < coders; c++)
			m += !isnan(row[c]);
		if (m < 2)
			continue;
		for (c = 0; c < coders; c++) {
			if (isnan(row[c]))
				continue;
			if (n == 0)
				first = row[c];
			else if (row[c] != first)
				allsame = 0;
			sum += row[c];
			n++;
		}
	}
	if (pairable != NULL)
		*pairable = n;
	if (n < 2)
		return STATS_U_FEW;
	if (allsame)
		return STATS_U_CONST;
	mean = sum / (double)n;
	for (u = 0; u < units; u++) {
		const double *row = v + u * coders;
		double us = 0, um, uss = 0;
		size_t m = 0;

		for (c = 0; c < coders; c++)
			if (!isnan(row[c])) {
				us += row[c];
				m++;
			}
		if (m < 2)
			continue;
		um = us / (double)m;
		for (c = 0; c < coders; c++)
			if (!isnan(row[c])) {
				uss += (row[c] - um) * (row[c] - um);
				ss += (row[c] - mean) * (row[c] - mean);
			}
		/* sum over ordered pairs within the unit: 2 m SS, over m - 1 */
		d_o += 2.0 * (double)m * uss / (double)(m - 1);
	}
	d_o /= (double)n;
	d_e = 2.0 * ss / (double)(n - 1);
	if (d_e <= 0)
		return STATS_U_CONST;
	*alpha = 1 - d_o / d_e;
	return STATS_OK;
}

int
stats_icc2(const double *v, size_t n, size_t k, double *icc1, double *icck)
{
	double gm = 0, ssr = 0, ssc = 0, sst = 0, msr, msc, mse, d1, dk;
	size_t i, j;

	if (n < 2 || k < 2)
		return STATS_U_FEW;
	if (constant(v, n * k))
		return STATS_U_CONST;
	for (i = 0; i < n * k; i++)
		gm += v[i];
	gm /= (double)(n * k);
	for (i = 0; i < n; i++) {
		double m = 0;

		for (j = 0; j < k; j++)
			m += v[i * k + j];
		m = m / (double)k - gm;
		ssr += m * m;
	}
	for (j = 0; j < k; j++) {
		double m = 0;

		for (i = 0; i < n; i++)
			m += v[i * k + j];
		m = m / (double)n - gm;
		ssc += m * m;
	}
	for (i = 0; i < n * k; i++)
		sst += (v[i] - gm) * (v[i] - gm);
	ssr *= (double)k;
	ssc *= (double)n;
	msr = ssr / (double)(n - 1);
	msc = ssc / (double)(k - 1);
	mse = (sst - ssr - ssc) / ((double)(n - 1) * (double)(k - 1));
	if (mse < 0)
		mse = 0;	/* rounding; the residual sum of squares is >= 0 */
	d1 = msr + (double)(k - 1) * mse + (double)k * (msc - mse) / (double)n;
	dk = msr + (msc - mse) / (double)n;
	if (d1 <= 0 || dk <= 0)
		return STATS_U_CONST;
	*icc1 = (msr - mse) / d1;
	*icck = (msr - mse) / dk;
	return STATS_OK;
}
