/* SPDX-License-Identifier: MIT */
/*
 * bme.h - exact nearest-neighbour search for the Body Matching Error.
 *
 * A vantage-point tree (Yianilos 1993) over N points of DIM floats, with
 * the Euclidean distance.  A query returns the same squared distance as a
 * scan of every point, bit for bit: distances are computed by one
 * function, bme_dist2(), and the tree only prunes subtrees that the
 * triangle inequality proves cannot hold a closer point (with a margin for
 * rounding, so it never prunes one that might).
 */
#ifndef KSKEL_BME_H
#define KSKEL_BME_H

#include <stdint.h>

typedef struct bme_index bme_index;

/* Squared Euclidean distance of two DIM-vectors, summed in double in a
 * fixed order. */
double bme_dist2(const float *a, const float *b, int dim);

/* Builds the tree over the N points at DATA (row-major, N x DIM); DATA is
 * not copied and must outlive the index.  NULL when out of memory or N,
 * DIM are not positive. */
bme_index *bme_index_new(const float *data, int n, int dim);
void bme_index_free(bme_index *x);
/* The index of the point nearest to Q (the lowest index among equally
 * near ones is not promised), its squared distance in *D2.  When VISITS is
 * not NULL it is increased by the number of distances computed. */
int bme_index_nearest(const bme_index *x, const float *q, double *d2,
    int64_t *visits);
/* The same, starting from the point HINT (ignored when out of range): a
 * good guess, such as the neighbour of the previous query in a sequence,
 * saves distance computations; the answer does not depend on it. */
int bme_index_nearest_hint(const bme_index *x, const float *q, int hint,
    double *d2, int64_t *visits);
/* The same by scanning every point: the reference for tests and the
 * benchmark.  Returns the lowest index of the nearest points. */
int bme_brute_nearest(const float *data, int n, int dim, const float *q,
    double *d2);

#endif
