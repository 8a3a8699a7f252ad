/* SPDX-License-Identifier: MIT */
/* bme.c - vantage-point tree for exact nearest-pose search */
#include <config.h>

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "bme.h"

/*
 * The tree is implicit: the subtree of the index range [lo, hi) of perm[]
 * has its vantage point at perm[lo]; the points in [lo + 1, m) with
 * m = (lo + 1 + hi) / 2 are at most mu[lo] from it (the inside), those in
 * [m, hi) at least mu[lo] (the outside).  Balanced, so both the build and
 * the search recurse only log2(N) deep.
 */
struct bme_index {
	const float *data;
	float *pts;             /* the points in tree order, for locality
	                         * (NULL for large sets: then via perm) */
	int n, dim;
	int *perm;
	double *mu;
};

/* Subtrees this small are scanned: cheaper than their bookkeeping. */
#define LEAF 8
/* Point sets up to this many bytes are copied into tree order. */
#define COPY_MAX (64u << 20)

/* Point I of the tree order. */
static const float *
point(const bme_index *x, int i)
{
	return x->pts != NULL ? x->pts + (size_t)i * x->dim :
	    x->data + (size_t)x->perm[i] * x->dim;
}

double
bme_dist2(const float *a, const float *b, int dim)
{
	double s0 = 0, s1 = 0, s2 = 0, s3 = 0;
	int i;

	/* four independent sums (a fixed order, so every caller gets the
	 * same bits) let the CPU overlap the additions */
	for (i = 0; i + 4 <= dim; i += 4) {
		double d0 = (double)a[i] - b[i], d1 = (double)a[i + 1] - b[i + 1];
		double d2 = (double)a[i + 2] - b[i + 2], d3 = (double)a[i + 3] - b[i + 3];
		s0 += d0 * d0;
		s1 += d1 * d1;
		s2 += d2 * d2;
		s3 += d3 * d3;
	}
	for (; i < dim; i++) {
		double d = (double)a[i] - b[i];
		s0 += d * d;
	}
	return (s0 + s1) + (s2 + s3);
}

static void
swap2(int *perm, double *d, int i, int j)
{
	int t = perm[i];
	double u = d[i];

	perm[i] = perm[j];
	perm[j] = t;
	d[i] = d[j];
	d[j] = u;
}

/* Quickselect on d[lo, hi) carrying perm: afterwards d[k] is the k-th
 * smallest, those before it no larger, those after no smaller. */
static void
select_k(int *perm, double *d, int lo, int hi, int k)
{
	hi--;
	while (lo < hi) {
		int mid = lo + (hi - lo) / 2, i, j;
		double pivot;

		/* median of three as the pivot */
		if (d[mid] < d[lo])
			swap2(perm, d, mid, lo);
		if (d[hi] < d[lo])
			swap2(perm, d, hi, lo);
		if (d[hi] < d[mid])
			swap2(perm, d, hi, mid);
		pivot = d[mid];
		i = lo;
		j = hi;
		while (i <= j) {
			while (d[i] < pivot)
				i++;
			while (d[j] > pivot)
				j--;
			if (i <= j) {
				swap2(perm, d, i, j);
				i++;
				j--;
			}
		}
		if (k <= j)
			hi = j;
		else if (k >= i)
			lo = i;
		else
			return;
	}
}

static void
build(bme_index *x, double *d, uint32_t *seed, int lo, int hi)
{
	const float *vp;
	int i, m, pick;

	while (hi - lo > LEAF) {
		/* A pseudo-random vantage point keeps the tree good on
		 * ordered data (a take's poses come in time order). */
		*seed = *seed * 1103515245u + 12345u;
		pick = lo + (int)((*seed >> 8) % (uint32_t)(hi - lo));
		swap2(x->perm, d, lo, pick);
		vp = x->data + (size_t)x->perm[lo] * x->dim;
		for (i = lo + 1; i < hi; i++)
			d[i] = sqrt(bme_dist2(vp, x->data + (size_t)x->perm[i] * x->dim,
			    x->dim));
		m = (lo + 1 + hi) / 2;
		select_k(x->perm, d, lo + 1, hi, m);
		x->mu[lo] = d[m];
		build(x, d, seed, lo + 1, m);
		lo = m;
	}
	for (i = lo; i < hi; i++)
		x->mu[i] = 0;
}

bme_index *
bme_index_new(const float *data, int n, int dim)
{
	bme_index *x;
	double *d;
	uint32_t seed = 12345u;
	int i;

	if (data == NULL || n <= 0 || dim <= 0)
		return NULL;
	x = calloc(1, sizeof(*x));
	d = malloc((size_t)n * sizeof(*d));
	if (x == NULL || d == NULL)
		goto fail;
	x->data = data;
	x->n = n;
	x->dim = dim;
	x->perm = malloc((size_t)n * sizeof(*x->perm));
	x->mu = malloc((size_t)n * sizeof(*x->mu));
	if (x->perm == NULL || x->mu == NULL)
		goto fail;
	for (i = 0; i < n; i++) {
		x->perm[i] = i;
		d[i] = 0;
	}
	build(x, d, &seed, 0, n);
	if ((double)n * dim * sizeof(float) <= COPY_MAX &&
	    (x->pts = malloc((size_t)n * dim * sizeof(float))) != NULL)
		for (i = 0; i < n; i++)
			memcpy(x->pts + (size_t)i * dim, data + (size_t)x->perm[i] * dim,
			    (size_t)dim * sizeof(float));
	free(d);
	return x;
fail:
	free(d);
	bme_index_free(x);
	return NULL;
}

void
bme_index_free(bme_index *x)
{
	if (x == NULL)
		return;
	free(x->perm);
	free(x->mu);
	free(x->pts);
	free(x);
}

struct best {
	double d2, tau;
	int idx;
	int64_t visits;
};

/* A slack that covers the rounding of the square roots and sums, so that a
 * subtree is pruned only when it surely holds nothing nearer. */
static double
slack(double a, double b)
{
	return 1e-9 * (a + b) + 1e-12;
}

static void
consider(const bme_index *x, const float *q, int i, double d2, struct best *b)
{
	int p = x->perm[i];

	b->visits++;
	if (d2 < b->d2 || (d2 == b->d2 && p < b->idx)) {
		b->d2 = d2;
		b->idx = p;
		b->tau = sqrt(d2);
	}
}

static void
search(const bme_index *x, const float *q, int lo, int hi, struct best *b)
{
	while (hi - lo > 0) {
		int m = (lo + 1 + hi) / 2;
		double d2, dq, mu;

		if (hi - lo <= LEAF) {
			for (; lo < hi; lo++)
				consider(x, q, lo, bme_dist2(q, point(x, lo), x->dim), b);
			return;
		}
		d2 = bme_dist2(q, point(x, lo), x->dim);
		dq = sqrt(d2);
		mu = x->mu[lo];
		consider(x, q, lo, d2, b);
		if (dq <= mu) {
			/* inside first; outside only if the ball crosses mu */
			search(x, q, lo + 1, m, b);
			if (dq + b->tau + slack(dq, b->tau) < mu)
				return;
			lo = m;
		} else {
			search(x, q, m, hi, b);
			if (dq - b->tau - slack(dq, b->tau) > mu)
				return;
			hi = m;
			lo = lo + 1;
		}
	}
}

int
bme_index_nearest(const bme_index *x, const float *q, double *d2,
    int64_t *visits)
{
	return bme_index_nearest_hint(x, q, -1, d2, visits);
}

int
bme_index_nearest_hint(const bme_index *x, const float *q, int hint,
    double *d2, int64_t *visits)
{
	struct best b;

	b.d2 = INFINITY;
	b.tau = INFINITY;
	b.idx = -1;
	b.visits = 0;
	/* A likely neighbour first: the search then starts with a small
	 * radius and prunes more.  It is a real point, so the answer stays
	 * exact. */
	if (hint >= 0 && hint < x->n) {
		b.d2 = bme_dist2(q, x->data + (size_t)hint * x->dim, x->dim);
		b.tau = sqrt(b.d2);
		b.idx = hint;
		b.visits++;
	}
	search(x, q, 0, x->n, &b);
	if (d2 != NULL)
		*d2 = b.d2;
	if (visits != NULL)
		*visits += b.visits;
	return b.idx;
}

int
bme_brute_nearest(const float *data, int n, int dim, const float *q,
    double *d2)
{
	double best = INFINITY;
	int i, idx = -1;

	for (i = 0; i < n; i++) {
		double e = bme_dist2(q, data + (size_t)i * dim, dim);
		if (e < best) {
			best = e;
			idx = i;
		}
	}
	if (d2 != NULL)
		*d2 = best;
	return idx;
}
