/* SPDX-License-Identifier: MIT */
/*
 * ktrain-sgemm.c - the rate the BLAS reaches on the matrix products of one
 * ktrain batch: for a net (cell, H, D) and batch 32, 5 steps, 100
 * features, it times every sgemm shape ktrain calls in one training step
 * (forward, backward; no dropout) and prints the FLOP-weighted GFLOP/s.
 *
 *	cc -O2 $(pkg-config --cflags openblas) ktrain-sgemm.c \
 *	    $(pkg-config --libs openblas) -o ktrain-sgemm
 *	./ktrain-sgemm lstm 1024 512
 *	./ktrain-sgemm lstm 1024 512 rollout 32
 *
 *	./ktrain-sgemm peak 2048
 *
 * "peak N" times one N x N x N sgemm (the best of 5): the rate OpenBLAS
 * reaches where nothing but the FMA units limits it, the machine's
 * practical peak beside which the other figures are read.
 *
 * With "rollout N" it times instead the forward shapes of one krollout
 * step of N rollouts in one batch (a window of 5 steps each) and prints
 * the GFLOP/s and the FLOPs of that step: their quotient is the ceiling
 * on batched rollout steps per second that the BLAS allows.
 */
#include <cblas.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double
now(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static float *A, *B, *C;
static double flops, secs;

/* Times C = op(A) op(B) of M x N x K, REP times. */
static void
shape(int ta, int tb, int m, int n, int k, int rep)
{
	double t0;
	int i;

	t0 = now();
	for (i = 0; i < rep; i++)
		cblas_sgemm(CblasRowMajor, ta ? CblasTrans : CblasNoTrans,
		    tb ? CblasTrans : CblasNoTrans, m, n, k, 1, A, ta ? m : k,
		    B, tb ? k : n, 0, C, n);
	secs += now() - t0;
	flops += 2.0 * m * n * k * rep;
}

int
main(int argc, char **argv)
{
	int G, H, D, nin = 100, nout = 100, Bt = 32, T = 5, L = 2, l, rep, r;
	size_t big;

	int roll = 0;

	if (argc == 3 && strcmp(argv[1], "peak") == 0) {
		int N = atoi(argv[2]), i;
		double best = 0;
		if (N < 64 || N > 8192)
			return 2;
		A = calloc((size_t)N * N, sizeof *A);
		B = calloc((size_t)N * N, sizeof *B);
		C = calloc((size_t)N * N, sizeof *C);
		if (A == NULL || B == NULL || C == NULL)
			return 1;
		for (i = 0; i < N * N; i++)
			A[i] = B[i] = (float)(i % 7) * 0.1f;
		for (i = 0; i < 6; i++) {
			double t0 = now(), r;
			cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, N, N, N,
			    1, A, N, B, N, 0, C, N);
			r = 2.0 * N * N * N / (now() - t0) * 1e-9;
			if (i > 0 && r > best)
				best = r;
		}
		printf("%.1f\n", best);
		return 0;
	}
	if (argc == 6 && strcmp(argv[4], "rollout") == 0)
		roll = atoi(argv[5]);
	if ((argc != 4 && roll < 1) || roll > 4096) {
		fprintf(stderr, "usage: ktrain-sgemm lstm|gru|rnn H D [rollout N]\n");
		return 2;
	}
	G = strcmp(argv[1], "lstm") == 0 ? 4 : strcmp(argv[1], "gru") == 0 ? 3 : 1;
	H = atoi(argv[2]);
	D = atoi(argv[3]);
	big = (size_t)(G * H + 1024) * (G * H + 1024) + 4096 * 160;
	A = calloc(big, sizeof *A);
	B = calloc(big, sizeof *B);
	C = calloc(big, sizeof *C);
	if (A == NULL || B == NULL || C == NULL)
		return 1;
	rep = H >= 1024 ? 1 : H >= 512 ? 3 : 20;
	shape(0, 0, Bt, G * H, H, 1);	/* warm up */
	if (roll > 0) {
		double step;
		/* nn_forward() on a batch of ROLL windows: each layer's input
		 * projection for the 5 steps at once, then 4 recurrent steps
		 * (the first state is zero), then the dense layers. */
		rep *= 4;
		flops = secs = 0;
		for (r = 0; r < 3; r++) {
			for (l = 0; l < L; l++) {
				int in = l == 0 ? nin : H;
				shape(0, 0, T * roll, G * H, in, rep);
				shape(0, 0, roll, G * H, H, rep * (T - 1));
			}
			shape(0, 0, roll, D, H, rep);
			shape(0, 0, roll, D, D, rep);
			shape(0, 0, roll, nout, D, rep);
		}
		step = flops / (3.0 * rep);
		printf("%.1f GFLOP/s, %.4g FLOP a step of %d rollouts\n",
		    flops / secs * 1e-9, step, roll);
		return 0;
	}
	flops = secs = 0;
	for (r = 0; r < 3; r++) {
		for (l = 0; l < L; l++) {
			int in = l == 0 ? nin : H;
			shape(0, 0, T * Bt, G * H, in, rep);		/* input projection */
			shape(0, 0, Bt, G * H, H, rep * (T - 1));	/* recurrent steps */
			shape(0, 1, Bt, H, G * H, rep * (T - 1));	/* dh_{t-1} */
			shape(1, 0, in, G * H, T * Bt, rep);		/* dW */
			shape(1, 0, H, G * H, T * Bt, rep);		/* dU */
			if (l > 0)
				shape(0, 1, T * Bt, in, G * H, rep);	/* dx */
		}
		shape(0, 0, Bt, D, H, rep);
		shape(0, 0, Bt, D, D, rep);
		shape(0, 0, Bt, nout, D, rep);
		shape(1, 0, H, D, Bt, rep);
		shape(0, 1, Bt, H, D, rep);
	}
	printf("%.1f\n", flops / secs * 1e-9);
	return 0;
}
