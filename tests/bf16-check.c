/* SPDX-License-Identifier: MIT */
/*
 * bf16-check.c - the bf16 products (tools/lib/blas-bf16.c) against an
 * emulation that runs on any CPU: the operands rounded to bfloat16 here
 * by other means (frexp and nearbyint, not bit tricks), multiplied and
 * summed in double.  On every CPU it checks the emulation's error budget
 * against float32; where the CPU has bf16 instructions it checks the real
 * path against the emulation, that it is not float32 in disguise, that
 * kept weight copies follow blas_bf16_changed(), and the same bits for 1
 * and 2 threads.  Without them, that blas_set_bf16(1) refuses and says
 * why.  TAP.
 */
#include <config.h>

#include <fenv.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "blas.h"
#include "products.h"
#include "tap.h"

static const struct product shapes[] = {
	{ 0, 0, 32, 4096, 1024, 0, "a recurrent step of the thesis' net", 1 },
	{ 0, 1, 32, 1024, 4096, 0, "its gradient through U^T", 1 },
	{ 1, 0, 1024, 512, 160, 0, "a weight gradient (A transposed)", 0 },
	{ 0, 0, 16, 300, 500, 1, "accumulating (beta 1), odd width", 1 },
};

/* bf16 by rounding the significand to 8 bits, to nearest, ties to even
 * (nearbyint in the default rounding mode). */
static double
emulate(float x)
{
	int e;
	double m = frexp(x, &e);

	return ldexp(nearbyint(ldexp(m, 8)), e - 8);
}

/* The worst error of C against the product of the operands rounded by
 * ROUND (or not), in double, relative to the sum of the terms'
 * magnitudes; over the first 8 rows. */
static double
worst(const struct product *p, const float *c, int round)
{
	int lda = p->ta ? p->m : p->k, ldb = p->tb ? p->k : p->n, i, j, l;
	double w = 0;

	for (i = 0; i < p->m && i < 8; i++)
		for (j = 0; j < p->n; j++) {
			double s = p->beta * C0[(size_t)i * p->n + j], mag = fabs(s);
			for (l = 0; l < p->k; l++) {
				float a = p->ta ? A[(size_t)l * lda + i] : A[(size_t)i * lda + l];
				float b = p->tb ? B[(size_t)j * ldb + l] : B[(size_t)l * ldb + j];
				double t = round ? emulate(a) * emulate(b) : (double)a * b;
				s += t;
				mag += fabs(t);
			}
			s = fabs(c[(size_t)i * p->n + j] - s) / mag;
			if (s > w)
				w = s;
		}
	return w;
}

int
main(void)
{
	size_t n = sizeof shapes / sizeof shapes[0], i, sz = 1024 * 4096;
	float *c1 = malloc(sz * sizeof *c1), *c2 = malloc(sz * sizeof *c2);
	const char *why;
	int hw;

	fesetround(FE_TONEAREST);
	if (operands_alloc(sz, sz, sz) < 0 || c1 == NULL || c2 == NULL)
		return 99;
	hw = blas_bf16_supported(&why);
	printf("1..%zu\n", 2 + n * (hw ? 4 : 1));
	verdict(emulate(1.00390625f) == 1 && emulate(1.01171875f) == 1.015625 &&
	    emulate(-3.14159265f) == -3.140625 && emulate(1e-3f) == 0.00099945068359375,
	    "the emulation rounds to 8 significant bits, ties to even");
	for (i = 0; i < n; i++) {
		const struct product *p = &shapes[i];
		size_t out = (size_t)p->m * p->n;
		double e32, eb, ef;

		/* The budget: float32 against the rounded operands.  Each term
		 * is off by at most 2^-8 relative (two roundings of 2^-9), so
		 * the sum by at most 2^-8 of the magnitudes. */
		blas_set_bf16(0);
		blas_set_threads(1);
		memcpy(c1, C0, out * sizeof *c1);
		product(p, c1);
		e32 = worst(p, c1, 1);
		verdict(e32 > 1e-4 && e32 <= 1.0 / 256, "%s, %d x %d x %d: float32 "
		    "is %.2g from the bf16 emulation, within 2^-8", p->what, p->m,
		    p->n, p->k, e32);
		if (!hw)
			continue;
		blas_set_bf16(1);
		blas_bf16_weights(p->weights ? B : NULL, p->weights ? sz : 0);
		memcpy(c2, C0, out * sizeof *c2);
		product(p, c2);
		eb = worst(p, c2, 1);
		ef = worst(p, c2, 0);
		/* float32 sums of float32-exact products (bf16 x bf16 has 16
		 * significant bits): the error of a float32 sum, under 1e-5 of
		 * the magnitudes as for the float32 products (tests/blas.test). */
		verdict(eb < 1e-5, "%s: bf16 products within 1e-5 of the emulation "
		    "(%.2g)", p->what, eb);
		verdict(ef > 1e-4, "%s: and really in bf16: %.2g from float32",
		    p->what, ef);
		blas_set_threads(2);
		memcpy(c1, C0, out * sizeof *c1);
		product(p, c1);
		verdict(memcmp(c1, c2, out * sizeof *c1) == 0, "%s: the same bits "
		    "with 2 threads", p->what);
		blas_set_threads(1);
	}
	if (hw) {
		/* A kept copy of the weights follows blas_bf16_changed(). */
		const struct product *p = &shapes[0];
		size_t out = (size_t)p->m * p->n, j;
		blas_set_bf16(1);
		blas_bf16_weights(B, sz);
		memcpy(c1, C0, out * sizeof *c1);
		product(p, c1);
		for (j = 0; j < sz; j++)
			B[j] = -B[j];
		blas_bf16_changed();
		memcpy(c1, C0, out * sizeof *c1);
		product(p, c1);
		verdict(worst(p, c1, 1) < 1e-5, "new weights are converted after "
		    "blas_bf16_changed() (%.2g)", worst(p, c1, 1));
	} else {
		printf("# %s\n", why);
		verdict(blas_set_bf16(1) < 0, "without bf16 instructions "
		    "blas_set_bf16(1) refuses: %s", why);
	}
	operands_free();
	free(c1);
	free(c2);
	return tap_failed;
}
