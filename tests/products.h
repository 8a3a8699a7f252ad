/* SPDX-License-Identifier: MIT */
/*
 * products.h - what the product tests (blas-check.c, bf16-check.c) share:
 * a product's shape, the operands A, B and C0 (the first C), filled with
 * uniform values in [-1, 1), and the product through blas_sgemm().  Each
 * test includes it once.
 */
#ifndef KSKEL_PRODUCTS_H
#define KSKEL_PRODUCTS_H

#include <stdlib.h>

#include "blas.h"

struct product {
	int ta, tb, m, n, k;
	float beta;
	const char *what;
	int weights;		/* B stands for weights (bf16-check) */
};

static float *A, *B, *C0;

static void
fill(float *x, size_t n, unsigned seed)
{
	size_t i;

	srand(seed);
	for (i = 0; i < n; i++)
		x[i] = (float)(rand() / (RAND_MAX + 1.0) * 2 - 1);
}

/* Allocates the operands A, B and C0 with NA, NB and NC elements (each
 * test sizes them for its shapes) and fills them, from seeds 1, 2 and 3;
 * 0, or -1 when out of memory. */
static int
operands_alloc(size_t na, size_t nb, size_t nc)
{
	A = malloc(na * sizeof *A);
	B = malloc(nb * sizeof *B);
	C0 = malloc(nc * sizeof *C0);
	if (A == NULL || B == NULL || C0 == NULL)
		return -1;
	fill(A, na, 1);
	fill(B, nb, 2);
	fill(C0, nc, 3);
	return 0;
}

/* Frees the operands A, B and C0. */
static void
operands_free(void)
{
	free(A);
	free(B);
	free(C0);
}

/* C = op(A) op(B) + beta C, with C = C0 copied in beforehand by the
 * caller. */
static void
product(const struct product *p, float *c)
{
	int lda = p->ta ? p->m : p->k, ldb = p->tb ? p->k : p->n;

	blas_sgemm(p->ta, p->tb, p->m, p->n, p->k, 1, A, lda, B, ldb, p->beta,
	    c, p->n);
}

#endif
