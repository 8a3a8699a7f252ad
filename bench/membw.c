/* SPDX-License-Identifier: MIT */
/*
 * membw.c - the memory read bandwidth of one core (and of THREADS cores
 * together): the floor a batch-1 rollout stands on, since each step reads
 * every weight matrix of the net from memory (tens of MB, far beyond the
 * caches).  It sums a 512 MB array of floats, warm (already faulted in),
 * with 8 accumulators so that the loop is bound by loads, not by adds,
 * and prints GB/s, the best of 5 passes.
 *
 *	cc -O2 -march=native membw.c -o membw -lpthread
 *	./membw [THREADS]
 */
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#define N ((size_t)128 << 20)	/* floats: 512 MB */

static float *a;
static int nthreads = 1;
static volatile float sink;

static double
now(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static void *
sum_part(void *arg)
{
	size_t part = (size_t)arg, lo = N / nthreads * part;
	size_t hi = lo + N / nthreads, i;
	float s[8] = { 0 };
	int k;

	for (i = lo; i + 8 <= hi; i += 8)
		for (k = 0; k < 8; k++)
			s[k] += a[i + k];
	for (k = 1; k < 8; k++)
		s[0] += s[k];
	sink = s[0];
	return NULL;
}

int
main(int argc, char **argv)
{
	pthread_t tid[64];
	double best = 0;
	size_t i;
	int pass, t;

	if (argc > 1)
		nthreads = atoi(argv[1]);
	if (nthreads < 1 || nthreads > 64 || (a = malloc(N * sizeof *a)) == NULL)
		return 1;
	for (i = 0; i < N; i++)
		a[i] = (float)(i & 7);
	for (pass = 0; pass < 5; pass++) {
		double t0 = now(), gbs;
		for (t = 0; t < nthreads; t++)
			pthread_create(&tid[t], NULL, sum_part, (void *)(size_t)t);
		for (t = 0; t < nthreads; t++)
			pthread_join(tid[t], NULL);
		gbs = N * sizeof *a / (now() - t0) * 1e-9;
		if (gbs > best)
			best = gbs;
	}
	printf("%.1f\n", best);
	return 0;
}
