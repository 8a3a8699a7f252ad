/* SPDX-License-Identifier: MIT */
/* bme.c - vantage-point tree for exact nearest-pose search */
#include <config.h>

#include <math.h>
#include <stdint.h>
#include <stdlib.h>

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
	int n, dim;
	int *perm;
	double *mu;
};

double
bme_dist2(const float *a, const float *b, int dim)
{
	double s = 0;
	int i;

	for (i = 0; i < dim; i++) {
		double d = (double)a[i] - b[i];
		s += d * d;
	}
	return s;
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

	while (hi - lo > 1) {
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
	if (hi - lo == 1)
		x->mu[lo] = 0;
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
search(const bme_index *x, const float *q, int lo, int hi, struct best *b)
{
	while (hi - lo > 0) {
		int p = x->perm[lo], m = (lo + 1 + hi) / 2;
		double d2 = bme_dist2(q, x->data + (size_t)p * x->dim, x->dim);
		double dq = sqrt(d2), mu = x->mu[lo];

		b->visits++;
		if (d2 < b->d2 || (d2 == b->d2 && p < b->idx)) {
			b->d2 = d2;
			b->idx = p;
			b->tau = sqrt(d2);
		}
		if (hi - lo == 1)
			return;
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
	struct best b;

	b.d2 = INFINITY;
	b.tau = INFINITY;
	b.idx = -1;
	b.visits = 0;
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
