/* SPDX-License-Identifier: MIT */
/*
 * sgemm-blocks.c - one core's sgemm rate for a product of few rows, in
 * one call and in column blocks of a given width: what tools/lib/blas.c's
 * small_block() rests on (OpenBLAS' SkylakeX kernels multiply products of
 * at most 10^6 multiply-adds without packing the operands).
 *
 *	cc -O2 $(pkg-config --cflags openblas) sgemm-blocks.c \
 *	    $(pkg-config --libs openblas) -o sgemm-blocks
 *	OPENBLAS_NUM_THREADS=1 OPENBLAS_CORETYPE=SkylakeX \    (AVX-512 CPUs only)
 *	    ./sgemm-blocks M N K WIDTH [nt]
 *
 * C (M x N) = A (M x K) B (K x N), or with "nt" C = A B^T (B N x K), is
 * computed column block by column block, WIDTH columns at a time, for
 * about 2 GFLOP; it prints the GFLOP/s.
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

int
main(int argc, char **argv)
{
	int m, n, k, w, nt, r, rep, j;
	float *a, *b, *c;
	double t0, s;
	size_t i;

	if (argc < 5 || argc > 6) {
		fprintf(stderr, "usage: sgemm-blocks M N K WIDTH [nt]\n");
		return 2;
	}
	m = atoi(argv[1]);
	n = atoi(argv[2]);
	k = atoi(argv[3]);
	w = atoi(argv[4]);
	nt = argc == 6 && strcmp(argv[5], "nt") == 0;
	if (m < 1 || n < 1 || k < 1 || w < 1) {
		fprintf(stderr, "sgemm-blocks: sizes must be positive\n");
		return 2;
	}
	a = malloc((size_t)m * k * sizeof *a);
	b = malloc((size_t)k * n * sizeof *b);
	c = calloc((size_t)m * n, sizeof *c);
	if (a == NULL || b == NULL || c == NULL)
		return 1;
	for (i = 0; i < (size_t)m * k; i++)
		a[i] = (float)(i % 7) * 0.1f;
	for (i = 0; i < (size_t)k * n; i++)
		b[i] = (float)(i % 5) * 0.1f;
	rep = (int)(2e9 / (2.0 * m * n * k)) + 1;
	t0 = now();
	for (r = 0; r < rep; r++)
		for (j = 0; j < n; j += w) {
			int wj = n - j < w ? n - j : w;
			if (nt)
				cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, m,
				    wj, k, 1, a, k, b + (size_t)j * k, k, 0, c + j, n);
			else
				cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, m,
				    wj, k, 1, a, k, b + j, n, 0, c + j, n);
		}
	s = now() - t0;
	printf("%d x %d x %d%s in blocks of %d: %.1f GFLOP/s\n", m, n, k,
	    nt ? " (B transposed)" : "", w, 2.0 * m * n * k * rep / s * 1e-9);
	free(a);
	free(b);
	free(c);
	return 0;
}
