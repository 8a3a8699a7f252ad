/* SPDX-License-Identifier: MIT */
/*
 * blas-check.c - tools/lib/blas.c's single-precision products against a
 * double-precision loop, for the shapes it treats differently: one call,
 * column blocks for OpenBLAS' small-matrix kernels (few rows, just over
 * 10^6 multiply-adds), products split between threads, and a row vector
 * (gemv).  Each is also run with 1 and 2 threads and from inside a
 * blas_parallel() part, which must give the same bits.  TAP.
 */
#include <config.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "blas.h"
#include "products.h"
#include "tap.h"

static const struct product shapes[] = {
	{ 0, 0, 16, 512, 128, 0, "one shard's recurrent step (blocks)" },
	{ 0, 0, 16, 512, 128, 1, "the same, accumulating (beta 1)" },
	{ 0, 1, 16, 128, 512, 0, "its gradient through U^T (blocks)" },
	{ 1, 0, 128, 512, 80, 0, "a weight gradient (one call)" },
	{ 0, 0, 8, 300, 500, 0, "a width that is no multiple of 16" },
	{ 0, 0, 32, 4096, 1024, 0, "the thesis' step (split by columns)" },
	{ 0, 1, 160, 1024, 4096, 0, "the thesis' input gradient (split)" },
	{ 0, 0, 1, 4096, 1024, 0, "a row vector (gemv)" },
	{ 0, 1, 1, 1024, 4096, 0, "a row vector, B transposed (gemv)" },
};

/* The worst error against a double loop, relative to the sum of the
 * terms' magnitudes. */
static double
worst_error(const struct product *p, const float *c)
{
	int lda = p->ta ? p->m : p->k, ldb = p->tb ? p->k : p->n, i, j, l;
	double worst = 0;

	for (i = 0; i < p->m; i++)
		for (j = 0; j < p->n; j++) {
			double s = p->beta * C0[(size_t)i * p->n + j];
			double mag = fabs(s);
			for (l = 0; l < p->k; l++) {
				double a = p->ta ? A[(size_t)l * lda + i] : A[(size_t)i * lda + l];
				double b = p->tb ? B[(size_t)j * ldb + l] : B[(size_t)l * ldb + j];
				s += a * b;
				mag += fabs(a * b);
			}
			s = fabs(c[(size_t)i * p->n + j] - s) / mag;
			if (s > worst)
				worst = s;
		}
	return worst;
}

struct in_part {
	const struct product *p;
	float *c;
};

static void
part_fn(void *arg, int part, int nparts)
{
	const struct in_part *j = arg;

	(void)nparts;
	if (part == 0)
		product(j->p, j->c);
}

int
main(int argc, char *argv[])
{
	size_t n = sizeof shapes / sizeof shapes[0], i, sz = 160 * 4096;
	size_t big = 4096 * 1024, out_max = 160 * 1024;
	float *c1 = malloc(out_max * sizeof *c1);
	float *c2 = malloc(out_max * sizeof *c2);

	/* As ktrain does: OpenBLAS' fast kernels, whose small-matrix path is
	 * what the column blocks are for. */
	(void)argc;
	blas_fix_kernels(argv);
	if (operands_alloc(sz, big, out_max) < 0 || c1 == NULL || c2 == NULL)
		return 99;
	printf("1..%zu\n", 3 * n);
	printf("# %s\n", blas_describe());
	for (i = 0; i < n; i++) {
		const struct product *p = &shapes[i];
		size_t out = (size_t)p->m * p->n;
		struct in_part j;
		double e;

		blas_set_threads(1);
		memcpy(c1, C0, out * sizeof *c1);
		product(p, c1);
		e = worst_error(p, c1);
		verdict(e < 1e-5, "%s, %d x %d x %d: worst relative error %.2g "
		    "< 1e-5", p->what, p->m, p->n, p->k, e);
		blas_set_threads(2);
		memcpy(c2, C0, out * sizeof *c2);
		product(p, c2);
		verdict(memcmp(c1, c2, out * sizeof *c1) == 0, "%s: the same "
		    "bits with 2 threads", p->what);
		memcpy(c2, C0, out * sizeof *c2);
		j.p = p;
		j.c = c2;
		blas_parallel(part_fn, &j, 2);
		verdict(memcmp(c1, c2, out * sizeof *c1) == 0, "%s: the same "
		    "bits inside a parallel part", p->what);
	}
	operands_free();
	free(c1);
	free(c2);
	return tap_failed;
}
