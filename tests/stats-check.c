/* SPDX-License-Identifier: MIT */
/*
 * stats-check.c - tools/lib/stats.c against cases worked out by hand (the
 * arithmetic is in the comments).  Prints one "ok - DESC" or
 * "not ok - DESC # DIAGNOSIS" line per check; tests/kcorr.test relays
 * them as TAP.  Exits 0 when every check passed.
 */
#include <config.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "stats.h"

static int failures;

static void
check(int cond, const char *desc, double got, double want)
{
	if (cond)
		printf("ok - %s\n", desc);
	else {
		printf("not ok - %s # got %.17g, expected %.17g\n", desc, got, want);
		failures++;
	}
}

static void
near(const char *desc, int code, double got, double want, double tol)
{
	if (code != STATS_OK) {
		printf("not ok - %s # undefined: %s\n", desc, stats_reason(code));
		failures++;
		return;
	}
	check(fabs(got - want) <= tol, desc, got, want);
}

static void
undefined(const char *desc, int code, int want)
{
	check(code == want, desc, code, want);
}

/* Kendall's tau-b by its definition, O(n^2), to check Knight's method. */
static double
kendall_slow(const double *x, const double *y, size_t n)
{
	double c = 0, tx = 0, ty = 0, p = (double)n * (double)(n - 1) / 2;
	size_t i, j;

	for (i = 0; i < n; i++)
		for (j = i + 1; j < n; j++) {
			int a = (x[j] > x[i]) - (x[j] < x[i]);
			int b = (y[j] > y[i]) - (y[j] < y[i]);

			c += a * b;
			tx += a == 0;
			ty += b == 0;
		}
	return c / sqrt((p - tx) * (p - ty));
}

int
main(void)
{
	static const double x4[] = { 1, 2, 3, 4 }, y4[] = { 2, 4, 6, 8 };
	static const double r4[] = { 8, 6, 4, 2 }, t4[] = { 1, 2, 2, 3 };
	static const double x3[] = { 1, 2, 3 }, y3[] = { 1, 3, 2 }, c3[] = { 4, 4, 4 };
	static const double l3[] = { 2, 4, 7 };
	static const double tie[] = { 10, 20, 20, 30 };
	static const double kx[] = { 1, 2, 2, 3 }, ky[] = { 1, 3, 2, 2 };
	static const double bx[] = { 1, 1, 2, 2 }, by[] = { 1, 2, 1, 2 };
	static const double p4[] = { 1, 3, 2, 4 };
	static const double x5[] = { 1, 2, 3, 4, 5 }, y5[] = { 2, 1, 4, 3, 5 };
	static const double q4[] = { 1, 2, 3, 4 };
	double v, v2, rk[4], p[STATS_NCORR], lo[STATS_NCORR], hi[STATS_NCORR];
	double buf[STATS_NCORR * 200], rx[200], ry[200];
	int code[STATS_NCORR], c, k, bad;
	stats_work *w = stats_work_new(200);
	rng_state g;
	uint64_t np;
	size_t i;

	if (w == NULL) {
		puts("not ok - workspace # out of memory");
		return 1;
	}

	/* mean (1+2+3+4)/4 = 2.5; no points: undefined */
	c = stats_mean(x4, 4, &v);
	near("mean of 1..4 is 2.5", c, v, 2.5, 1e-15);
	undefined("mean of no points is undefined", stats_mean(x4, 0, &v), STATS_U_FEW);

	/* cov: dx = -1.5 -.5 .5 1.5, dy = -3 -1 1 3, sum 10, / (n - 1) = 10/3 */
	c = stats_covariance(x4, y4, 4, &v);
	near("covariance uses n - 1: 10/3", c, v, 10.0 / 3, 1e-12);
	/* n = 2: dx = -.5 .5, dy = -1 1: sum 1, / 1 */
	c = stats_covariance(x4, y4, 2, &v);
	near("covariance n = 2", c, v, 2 * 0.5 * 1, 1e-15);
	undefined("covariance n = 1 is undefined", stats_covariance(x4, y4, 1, &v),
	    STATS_U_FEW);
	c = stats_covariance(x3, c3, 3, &v);
	near("covariance with a constant is 0", c, v, 0, 0);

	/* Pearson */
	c = stats_pearson(x4, y4, 4, &v);
	near("pearson of y = 2x is 1", c, v, 1, 1e-15);
	c = stats_pearson(x4, r4, 4, &v);
	near("pearson of reversed is -1", c, v, -1, 1e-15);
	/* dx = -1 0 1, dy = -1 1 0: sxy 1, sxx 2, syy 2: 1/2 */
	c = stats_pearson(x3, y3, 3, &v);
	near("pearson of (1,2,3) (1,3,2) is 0.5", c, v, 0.5, 1e-15);
	c = stats_pearson(x4, y4, 2, &v);
	near("pearson n = 2 is 1", c, v, 1, 1e-15);
	undefined("pearson n = 1 is undefined", stats_pearson(x4, y4, 1, &v), STATS_U_FEW);
	undefined("pearson with constant y is undefined",
	    stats_pearson(x3, c3, 3, &v), STATS_U_CONST_Y);
	undefined("pearson with constant x is undefined",
	    stats_pearson(c3, x3, 3, &v), STATS_U_CONST_X);

	/* ranks: 10 20 20 30 -> 1 2.5 2.5 4; 4 4 4 -> 2 2 2 */
	stats_ranks(tie, 4, rk, w);
	check(rk[0] == 1 && rk[1] == 2.5 && rk[2] == 2.5 && rk[3] == 4,
	    "average ranks of tied values", rk[1], 2.5);
	stats_ranks(c3, 3, rk, w);
	check(rk[0] == 2 && rk[1] == 2 && rk[2] == 2, "ranks of a constant are all 2",
	    rk[0], 2);

	/* Spearman of 1..4 and 1 2 2 3: ranks 1 2.5 2.5 4; sxy 4.5, sxx 5,
	 * syy 4.5: 4.5 / sqrt(22.5) = 3 / sqrt(10) */
	c = stats_spearman(x4, t4, 4, &v, w);
	near("spearman with ties is 3/sqrt(10)", c, v, 3 / sqrt(10), 1e-15);
	c = stats_spearman(x4, r4, 4, &v, w);
	near("spearman of reversed is -1", c, v, -1, 1e-15);
	c = stats_spearman(x4, y4, 2, &v, w);
	near("spearman n = 2 is 1", c, v, 1, 1e-15);
	undefined("spearman with constant y is undefined",
	    stats_spearman(x3, c3, 3, &v, w), STATS_U_CONST_Y);

	/* Kendall tau-b.  1..4 vs 1 2 2 3: 5 concordant, 0 discordant, one
	 * pair tied in y: 5 / sqrt(6 * 5) */
	c = stats_kendall(x4, t4, 4, &v, &v2, w);
	near("kendall tau-b with ties in y is 5/sqrt(30)", c, v, 5 / sqrt(30), 1e-15);
	near("kendall S = C - D is 5", c, v2, 5, 0);
	/* (1,2,3) (1,3,2): C 2, D 1: 1/3 */
	c = stats_kendall(x3, y3, 3, &v, NULL, w);
	near("kendall of (1,2,3) (1,3,2) is 1/3", c, v, 1.0 / 3, 1e-15);
	/* 1 2 2 3 vs 1 3 2 2: C 3, D 1, one tie in x, one in y: 2 / 5 */
	c = stats_kendall(kx, ky, 4, &v, NULL, w);
	near("kendall tau-b with ties in x and y is 0.4", c, v, 0.4, 1e-15);
	/* 1 1 2 2 vs 1 2 1 2: C 1, D 1: 0 */
	c = stats_kendall(bx, by, 4, &v, NULL, w);
	near("kendall of a balanced table is 0", c, v, 0, 0);
	c = stats_kendall(x4, r4, 2, &v, NULL, w);
	near("kendall n = 2 is -1", c, v, -1, 0);
	undefined("kendall with constant y is undefined",
	    stats_kendall(x3, c3, 3, &v, NULL, w), STATS_U_CONST_Y);
	undefined("kendall n = 1 is undefined",
	    stats_kendall(x3, y3, 1, &v, NULL, w), STATS_U_FEW);
	/* Knight's algorithm against the definition on data with many ties */
	rng_seed(&g, 42);
	for (i = 0, bad = 0; i < 200; i++) {
		rx[i] = (double)rng_below(&g, 7);
		ry[i] = (double)rng_below(&g, 5) + rx[i] / 2;
	}
	for (k = 2; k <= 200; k += 11) {
		if (stats_kendall(rx, ry, (size_t)k, &v, NULL, w) != STATS_OK ||
		    fabs(v - kendall_slow(rx, ry, (size_t)k)) > 1e-12)
			bad++;
	}
	check(bad == 0, "kendall (Knight) equals the O(n^2) definition", bad, 0);

	/* least squares: (1,2) (2,4) (3,7): sxy 5, sxx 2: slope 2.5,
	 * intercept 13/3 - 5 = -2/3 */
	c = stats_linreg(x3, l3, 3, &v, &v2);
	near("regression slope 2.5", c, v, 2.5, 1e-15);
	near("regression intercept -2/3", c, v2, -2.0 / 3, 1e-15);
	c = stats_linreg(x3, c3, 3, &v, &v2);
	near("regression on a constant y has slope 0", c, v, 0, 0);
	near("regression on a constant y has intercept 4", c, v2, 4, 0);
	undefined("regression on a constant x is undefined",
	    stats_linreg(c3, x3, 3, &v, &v2), STATS_U_CONST_X);

	/* Exact permutation tests.  1..4 vs 1 3 2 4: sum i pi(i) over the 24
	 * permutations takes 30 (1x), 29 (3x), ..., 21 (3x), 20 (1x); |r| >=
	 * 0.8 needs a sum >= 29 or <= 21: 8 of 24.  Same for Spearman (the
	 * values are ranks) and for Kendall (|S| >= 4: 8 of 24). */
	np = stats_permutation(q4, p4, 4, 8, 0, &g, p, code, w);
	check(np == 24, "exact test enumerates 4! permutations", (double)np, 24);
	near("exact p of pearson is 1/3", code[STATS_PEARSON], p[STATS_PEARSON], 1.0 / 3, 1e-15);
	near("exact p of spearman is 1/3", code[STATS_SPEARMAN], p[STATS_SPEARMAN], 1.0 / 3, 1e-15);
	near("exact p of kendall is 1/3", code[STATS_KENDALL], p[STATS_KENDALL], 1.0 / 3, 1e-15);
	/* 1..5 vs 2 1 4 3 5: r = 0.8; 16 of 120 permutations reach it;
	 * Kendall S = 6: 28 of 120 have |S| >= 6 */
	np = stats_permutation(x5, y5, 5, 8, 0, &g, p, code, w);
	check(np == 120, "exact test enumerates 5! permutations", (double)np, 120);
	near("exact p of pearson is 16/120", code[0], p[0], 16.0 / 120, 1e-15);
	near("exact p of kendall is 28/120", code[2], p[2], 28.0 / 120, 1e-15);
	/* n = 2: both orders give |r| = 1 */
	stats_permutation(x4, y4, 2, 8, 0, &g, p, code, w);
	near("exact p with n = 2 is 1", code[0], p[0], 1, 0);
	stats_permutation(x3, c3, 3, 8, 0, &g, p, code, w);
	undefined("p with a constant is undefined", code[0], STATS_U_CONST_Y);
	/* above the exact limit: random permutations, p = (1 + k) / (1 + N);
	 * for 1..5 vs 2 1 4 3 5 it must come near 16/120 */
	rng_seed(&g, 7);
	np = stats_permutation(x5, y5, 5, 4, 20000, &g, p, code, w);
	check(np == 20000, "random test draws the permutations asked for", (double)np, 20000);
	near("random p of pearson is near the exact 2/15", code[0], p[0], 16.0 / 120, 0.01);

	/* bootstrap: with y = 2x every non-constant resample has r = 1 */
	rng_seed(&g, 1);
	stats_bootstrap(x5, x5, 5, 200, 0.95, &g, lo, hi, code, buf, w);
	near("bootstrap interval of a perfect line: lo 1", code[0], lo[0], 1, 1e-15);
	near("bootstrap interval of a perfect line: hi 1", code[0], hi[0], 1, 1e-15);
	near("bootstrap interval of spearman: lo 1", code[1], lo[1], 1, 1e-15);
	stats_bootstrap(x5, y5, 5, 200, 0.95, &g, lo, hi, code, buf, w);
	check(code[0] == STATS_OK && lo[0] < 0.8 && hi[0] <= 1 && lo[0] >= -1,
	    "bootstrap interval holds r = 0.8 below its top", lo[0], 0.8);
	stats_bootstrap(x4, y4, 2, 200, 0.95, &g, lo, hi, code, buf, w);
	undefined("bootstrap with n = 2 is undefined", code[0], STATS_U_FEW);
	stats_bootstrap(x3, c3, 3, 200, 0.95, &g, lo, hi, code, buf, w);
	undefined("bootstrap with a constant is undefined", code[0], STATS_U_CONST_Y);

	/* type-7 quantiles of 1 2 3 4: h = 3p */
	near("quantile 0.5 of 1..4 is 2.5", STATS_OK, stats_quantile(q4, 4, 0.5), 2.5, 0);
	near("quantile 0.25 of 1..4 is 1.75", STATS_OK, stats_quantile(q4, 4, 0.25), 1.75, 0);
	near("quantile 1 of 1..4 is 4", STATS_OK, stats_quantile(q4, 4, 1), 4, 0);

	{
		/* 3 units x 2 coders: (1,2) (3,3) (5,4).  n = 6 values, mean 3,
		 * SS 10: De = 2 SS / (n - 1) = 4; within units 2 m SS_u /
		 * (m - 1) = 2, 0, 2: Do = 4 / 6; alpha = 1 - (2/3) / 4 = 5/6 */
		static const double a[] = { 1, 2, 3, 3, 5, 4 };
		/* Krippendorff's own example (4 coders x 12 units, interval
		 * alpha 0.849 in "Computing Krippendorff's Alpha-Reliability") */
		double kd[12 * 4], N = NAN;
		static const double A[] = { 1, 2, 3, 3, 2, 1, 4, 1, 2, -1, -1, -1 };
		static const double B[] = { 1, 2, 3, 3, 2, 2, 4, 1, 2, 5, -1, 3 };
		static const double C[] = { -1, 3, 3, 3, 2, 3, 4, 2, 2, 5, 1, -1 };
		static const double D[] = { 1, 2, 3, 3, 2, 4, 4, 1, 2, 5, 1, -1 };
		double same[] = { 3, 3, 3, N, 3, 3 };
		size_t pairable;

		c = stats_kalpha_interval(a, 3, 2, &v, &pairable);
		near("krippendorff alpha of a small table is 5/6", c, v, 5.0 / 6, 1e-15);
		for (i = 0; i < 12; i++) {
			kd[i * 4 + 0] = A[i] < 0 ? N : A[i];
			kd[i * 4 + 1] = B[i] < 0 ? N : B[i];
			kd[i * 4 + 2] = C[i] < 0 ? N : C[i];
			kd[i * 4 + 3] = D[i] < 0 ? N : D[i];
		}
		c = stats_kalpha_interval(kd, 12, 4, &v, &pairable);
		near("krippendorff's example: interval alpha 0.849", c, v, 0.849, 0.0005);
		check(pairable == 40, "krippendorff's example has 40 pairable values",
		    (double)pairable, 40);
		undefined("alpha when all ratings are equal is undefined",
		    stats_kalpha_interval(same, 3, 2, &v, NULL), STATS_U_CONST);
		undefined("alpha with one rating per unit is undefined",
		    stats_kalpha_interval(same, 6, 1, &v, NULL), STATS_U_FEW);
	}

	{
		/* Shrout and Fleiss (1979), Table 2: 6 targets x 4 judges;
		 * ICC(2,1) = 0.29 and ICC(2,4) = 0.62 in their Table 4.
		 * By hand: grand mean 127/24; MSR = 11.24, MSC = 32.49, MSE = 1.02
		 * (BMS, JMS, EMS): (11.24 - 1.02) / (11.24 + 3 * 1.02 + 4 *
		 * (32.49 - 1.02) / 6) = 0.290. */
		static const double sf[] = { 9, 2, 5, 8, 6, 1, 3, 2, 8, 4, 6, 8,
		    7, 1, 2, 6, 10, 5, 6, 9, 6, 2, 4, 7 };
		static const double eq[] = { 3, 3, 3, 3 };
		/* 2 items x 2 raters: (1, 1) (3, 3): perfect agreement, 1 */
		static const double pf[] = { 1, 1, 3, 3 };

		c = stats_icc2(sf, 6, 4, &v, &v2);
		near("ICC(2,1) of Shrout and Fleiss' example is 0.290", c, v, 0.2898, 0.0005);
		near("ICC(2,4) of Shrout and Fleiss' example is 0.620", c, v2, 0.6201, 0.0005);
		c = stats_icc2(pf, 2, 2, &v, &v2);
		near("ICC of perfect agreement is 1", c, v, 1, 1e-15);
		undefined("ICC of equal ratings is undefined", stats_icc2(eq, 2, 2, &v, &v2),
		    STATS_U_CONST);
		undefined("ICC of one rater is undefined", stats_icc2(eq, 4, 1, &v, &v2),
		    STATS_U_FEW);
	}

	/* the generator is deterministic and unbiased in range */
	{
		rng_state g1, g2;
		int same = 1, inrange = 1;

		rng_seed(&g1, 99);
		rng_seed(&g2, 99);
		for (i = 0; i < 1000; i++) {
			size_t a = rng_below(&g1, 3), b = rng_below(&g2, 3);

			same &= a == b;
			inrange &= a < 3;
		}
		check(same && inrange, "same seed, same draws, all in range", same, 1);
	}
	stats_work_free(w);
	return failures != 0;
}
