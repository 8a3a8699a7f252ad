/* SPDX-License-Identifier: MIT */
/*
 * kmetric-bench.c - Body Matching Error: the vantage-point tree against a
 * scan of every reference pose, on walking poses like kmetric sees them
 * (re-faced, 15 joints), single poses and 1 s windows.
 *
 *	kmetric-bench [REF_FRAMES [QUERIES [RATE [WINDOW_QUERIES]]]]
 *
 * (bench/kmetric-bench.sh compiles and runs it.)
 *
 * Defaults: 18000 reference frames (10 min at 30 fps), 1800 queries (a 60 s
 * rollout), 30 fps, 1 s windows with 300 window queries (the scan of
 * windows is slow: that is the point).
 * Prints one line per case: sizes, build time, queries per second of both
 * searches, distances computed per query, and whether every answer was the
 * same (it must be: the tree is exact).
 */
#include <config.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "ksk.h"
#include "bme.h"
#include "metrics.h"
#include "rng.h"

/* The suite's one generator (rng.h), seeded at the start of main(). */
static rng_state rng;

static double
now(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static void
rot(double cy, double cz, float *y, float *z, double a)
{
	double c = cos(a), s = sin(a), yy = *y - cy, zz = *z - cz;

	*y = (float)(cy + yy * c - zz * s);
	*z = (float)(cz + yy * s + zz * c);
}

/* A walking pose at time T (s) with arm amplitude AMP, turned by YAW,
 * noise of +-NOISE mm, re-faced into OUT. */
static void
pose(const met_skel *sk, double t, double amp, double yaw, double noise, float *out)
{
	static const float X0[15] = { 0, 0, 180, -180, 200, -200, 210, -210, 0, 100, -100, 100, -100, 100, -100 };
	static const float Y0[15] = { 600, 400, 380, 380, 100, 100, -150, -150, 0, -150, -150, -560, -560, -960, -970 };
	float p[KSK_MAX_JOINTS][3];
	double s = sin(M_PI * t), bl = s > 0 ? 0.4 * s : 0, br = s < 0 ? -0.4 * s : 0;
	int j;

	for (j = 0; j < 15; j++) {
		p[j][0] = X0[j];
		p[j][1] = Y0[j] + 1000;
		p[j][2] = 0;
	}
	for (j = 4; j < 8; j++) {
		int sh = j % 2 == 0 ? 2 : 3;
		rot(p[sh][1], p[sh][2], &p[j][1], &p[j][2], (j % 2 == 0 ? 1 : -1) * amp * s);
	}
	for (j = 11; j < 15; j++) {
		int hp = j % 2 == 1 ? 9 : 10;
		rot(p[hp][1], p[hp][2], &p[j][1], &p[j][2], j % 2 == 1 ? bl : br);
	}
	for (j = 0; j < 15; j++) {
		double x = p[j][0], z = p[j][2];
		p[j][0] = (float)(x * cos(yaw) + z * sin(yaw) + noise * (2 * rng_uniform(&rng) - 1));
		p[j][1] += (float)(noise * (2 * rng_uniform(&rng) - 1));
		p[j][2] = (float)(-x * sin(yaw) + z * cos(yaw) + noise * (2 * rng_uniform(&rng) - 1));
	}
	met_reface(sk, (const float (*)[3])p, (float (*)[3])out);
}

static void
run(const char *what, const float *ref, int n, int dim, const float *q, int nq)
{
	bme_index *x;
	double t0, tb, tt, ts, sum_t = 0, sum_s = 0;
	int64_t visits = 0;
	int k, same = 1, hint;

	t0 = now();
	x = bme_index_new(ref, n, dim);
	tb = now() - t0;
	if (x == NULL) {
		fprintf(stderr, "kmetric-bench: out of memory\n");
		exit(1);
	}
	t0 = now();
	for (k = 0, hint = -1; k < nq; k++) {
		double d2;
		int i = bme_index_nearest_hint(x, q + (size_t)k * dim, hint, &d2, &visits);
		hint = i + 1;   /* the next query most likely follows on */
		sum_t += d2;
	}
	tt = now() - t0;
	t0 = now();
	for (k = 0; k < nq; k++) {
		double d2, d2t;
		bme_brute_nearest(ref, n, dim, q + (size_t)k * dim, &d2);
		bme_index_nearest(x, q + (size_t)k * dim, &d2t, NULL);
		if (d2 != d2t)
			same = 0;
		sum_s += d2;
	}
	ts = now() - t0 - tt;   /* the tree's share of the checking loop */
	printf("%-8s ref %6d dim %5d queries %5d  build %7.3f s  tree %9.0f q/s  scan %8.0f q/s"
	    "  speedup %6.1f  distances/query %8.1f  identical %s  bme %.6g mm^2\n",
	    what, n, dim, nq, tb, nq / tt, nq / ts, ts / tt, (double)visits / nq,
	    same && sum_t == sum_s ? "yes" : "NO", sum_t / nq / (dim / 3));
	bme_index_free(x);
}

int
main(int argc, char *argv[])
{
	int nref = argc > 1 ? atoi(argv[1]) : 18000;    /* 10 min at 30 fps */
	int nq = argc > 2 ? atoi(argv[2]) : 1800;       /* 60 s at 30 fps */
	int rate = argc > 3 ? atoi(argv[3]) : 30;
	int nwq = argc > 4 ? atoi(argv[4]) : 300;
	int dim = 45, W = rate, wdim, k, w;
	float *ref, *q, *wref, *wq;
	met_skel sk;

	if (nref < W + 1 || nq < W + 1 || rate < 2 || nwq < 1) {
		fprintf(stderr, "usage: kmetric-bench [REF_FRAMES [QUERIES [RATE [WINDOW_QUERIES]]]]\n");
		return 2;
	}
	rng_seed(&rng, 88172645);
	met_skel_nite(&sk);
	wdim = W * dim;
	ref = malloc((size_t)nref * dim * sizeof(float));
	q = malloc((size_t)nq * dim * sizeof(float));
	wref = malloc((size_t)(nref - W + 1) * wdim * sizeof(float));
	wq = malloc((size_t)(nq - W + 1) * wdim * sizeof(float));
	if (ref == NULL || q == NULL || wref == NULL || wq == NULL)
		return 1;
	/* reference: takes of 20 s with their own amplitude and heading;
	 * queries: a generated walk drifting in amplitude, 20 mm of noise */
	for (k = 0; k < nref; k++) {
		int take = k / (20 * rate);
		pose(&sk, (double)k / rate, 0.3 + 0.05 * (take % 8), 0.7 * take, 5,
		    ref + (size_t)k * dim);
	}
	for (k = 0; k < nq; k++)
		pose(&sk, (double)k / rate * 1.07, 0.35 + 0.2 * k / nq, 0.01 * k, 20,
		    q + (size_t)k * dim);
	for (k = 0; k + W <= nref; k++)
		for (w = 0; w < W; w++)
			memcpy(wref + (size_t)k * wdim + (size_t)w * dim, ref + (size_t)(k + w) * dim,
			    dim * sizeof(float));
	for (k = 0; k + W <= nq; k++)
		for (w = 0; w < W; w++)
			memcpy(wq + (size_t)k * wdim + (size_t)w * dim, q + (size_t)(k + w) * dim,
			    dim * sizeof(float));
	run("pose", ref, nref, dim, q, nq);
	run("window", wref, nref - W + 1, wdim, wq, nq - W + 1 < nwq ? nq - W + 1 : nwq);
	free(ref);
	free(q);
	free(wref);
	free(wq);
	return 0;
}
