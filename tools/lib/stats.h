/* SPDX-License-Identifier: MIT */
/*
 * stats.h - the statistics behind kcorr: covariance, Pearson, Spearman,
 * Kendall's tau-b, least-squares line, permutation tests, bootstrap
 * intervals and Krippendorff's alpha.  Pure functions: no I/O, no global
 * state, no allocation except in stats_work_new().
 *
 * Every statistic returns STATS_OK and stores its value, or a positive
 * STATS_U_* code saying why the value is undefined (and stores nothing).
 * No function ever returns a NaN or an infinity as a value.
 */
#ifndef KSKEL_STATS_H
#define KSKEL_STATS_H

#include <stddef.h>
#include <stdint.h>

#include "rng.h"

/* qsort() order of doubles, ascending (NaNs are the callers' to keep out:
 * they compare equal to everything). */
static inline int
stats_cmp_double(const void *pa, const void *pb)
{
	double a = *(const double *)pa, b = *(const double *)pb;

	return (a > b) - (a < b);
}

enum {
	STATS_OK = 0,
	STATS_U_FEW = 1,	/* too few points (or pairable values) */
	STATS_U_CONST_X = 2,	/* the first variable is constant */
	STATS_U_CONST_Y = 3,	/* the second variable is constant */
	STATS_U_CONST = 4,	/* all values are equal (alpha) */
	STATS_U_RESAMPLES = 5	/* most resamples were undefined (bootstrap) */
};

/* Lower-case reason for a STATS_U_* code, e.g. "first variable is constant". */
const char *stats_reason(int code);

/*
 * Workspace for N points: the rank, sort and resample buffers that the
 * functions below need, allocated once so that repeated calls (bootstrap,
 * permutations) allocate nothing.  NULL when N is 0, over STATS_MAX_N or
 * out of memory.
 */
#define STATS_MAX_N 1000000
typedef struct stats_work stats_work;
stats_work *stats_work_new(size_t n);
void stats_work_free(stats_work *w);

/* Arithmetic mean; STATS_U_FEW when N is 0. */
int stats_mean(const double *x, size_t n, double *mean);
/* Sample covariance, divisor N - 1 (not the 1/N of the thesis' formula). */
int stats_covariance(const double *x, const double *y, size_t n, double *cov);
/* Pearson's r in [-1, 1]. */
int stats_pearson(const double *x, const double *y, size_t n, double *r);
/*
 * Ranks 1..N of X into RANKS, ties given the average of the ranks they
 * span (so 10, 20, 20, 30 ranks 1, 2.5, 2.5, 4).  W must hold N points.
 */
void stats_ranks(const double *x, size_t n, double *ranks, stats_work *w);
/* Spearman's rho: Pearson's r of the average ranks. */
int stats_spearman(const double *x, const double *y, size_t n, double *rho,
    stats_work *w);
/*
 * Kendall's tau-b, (C - D) / sqrt((P - Tx) (P - Ty)) with P = N (N - 1) / 2
 * pairs, Tx and Ty the pairs tied in X and in Y.  Knight's O(N log N)
 * algorithm.  S (may be NULL) receives C - D.
 */
int stats_kendall(const double *x, const double *y, size_t n, double *tau,
    double *s, stats_work *w);
/* Least-squares line y = INTERCEPT + SLOPE x. */
int stats_linreg(const double *x, const double *y, size_t n, double *slope,
    double *intercept);

/* The three correlation statistics, indexed in arrays of STATS_NCORR. */
enum { STATS_PEARSON, STATS_SPEARMAN, STATS_KENDALL, STATS_NCORR };

/*
 * Two-sided permutation test of no association for each statistic: the
 * share of permutations of Y whose |statistic| is at least the observed
 * one.  When N <= EXACT_MAX all N! permutations are enumerated (exact p);
 * otherwise NPERM random ones drawn from G give p = (1 + k) / (1 + NPERM).
 * CODE[i] receives STATS_OK or why P[i] is undefined.  Returns the number
 * of permutations evaluated (0 when every statistic is undefined).
 * EXACT_MAX is at most STATS_EXACT_LIMIT.
 */
#define STATS_EXACT_LIMIT 10
uint64_t stats_permutation(const double *x, const double *y, size_t n,
    size_t exact_max, uint64_t nperm, rng_state *g, double p[STATS_NCORR],
    int code[STATS_NCORR], stats_work *w);

/*
 * Percentile bootstrap intervals at LEVEL (e.g. 0.95): B resamples of the
 * N pairs with replacement drawn from G; resamples where a statistic is
 * undefined are left out of its interval, which is undefined
 * (STATS_U_RESAMPLES) when they are more than half.  N < 3 is STATS_U_FEW.
 * BUF must hold STATS_NCORR * B doubles.
 */
void stats_bootstrap(const double *x, const double *y, size_t n, size_t b,
    double level, rng_state *g, double lo[STATS_NCORR], double hi[STATS_NCORR],
    int code[STATS_NCORR], double *buf, stats_work *w);

/* The P-quantile (0 <= P <= 1) of sorted S[0..N-1], linear interpolation
 * between order statistics (Hyndman and Fan type 7). N > 0. */
double stats_quantile(const double *s, size_t n, double p);

/*
 * Krippendorff's alpha for interval data.  V is a UNITS x CODERS matrix,
 * row-major, with missing values given as NaN; only units with at least
 * two values count.  alpha = 1 - Do / De, with Do the observed and De the
 * expected squared-difference disagreement.  PAIRABLE (may be NULL)
 * receives the number of values in units with two or more.
 */
int stats_kalpha_interval(const double *v, size_t units, size_t coders,
    double *alpha, size_t *pairable);

/*
 * Intraclass correlations of a complete N x K matrix (N items rated by
 * the same K raters, no NaN), two-way random effects, absolute agreement
 * (Shrout and Fleiss' ICC(2,1) and ICC(2,K)): with the mean squares of
 * items MSR, raters MSC and residual MSE,
 *   ICC(2,1) = (MSR - MSE) / (MSR + (K - 1) MSE + K (MSC - MSE) / N)
 *   ICC(2,K) = (MSR - MSE) / (MSR + (MSC - MSE) / N).
 * ICC(2,1) is the reliability of one rater, ICC(2,K) that of the mean of
 * the K raters.  N or K below 2 is STATS_U_FEW; no variance at all is
 * STATS_U_CONST.
 */
int stats_icc2(const double *v, size_t n, size_t k, double *icc1, double *icck);

#endif
