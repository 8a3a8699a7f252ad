/* SPDX-License-Identifier: MIT */
/*
 * frozen.h - the frozen-pose rule that kinfo --check and kimport share: a
 * stretch of consecutive frames in which no joint is more than FROZEN_MM
 * from where it is in one pose of the stretch (its first for kinfo, which
 * reads forward; its last for kimport, which looks at a take's tail),
 * lasting FROZEN_MIN frames and FROZEN_S seconds at least.  A real sensor
 * jitters by more than that on a still body; a stalled tracker, or a mocap
 * export padded with a copy of one pose (the PFNN take's last 96 frames),
 * does not.
 */
#ifndef KSKEL_FROZEN_H
#define KSKEL_FROZEN_H

#include <math.h>

#define FROZEN_MM 0.5f
#define FROZEN_MIN 10
#define FROZEN_S 0.5

/* Whether each of the NJ joints of A is within FROZEN_MM of B's, on
 * every axis. */
static inline int
frozen_near(const float (*a)[3], const float (*b)[3], int nj)
{
	int j, k;

	for (j = 0; j < nj; j++)
		for (k = 0; k < 3; k++)
			if (!(fabsf(a[j][k] - b[j][k]) <= FROZEN_MM))
				return 0;
	return 1;
}

/* Whether a stretch of N frames lasting SECS seconds is long enough to be
 * a frozen pose; SECS a NaN when the take has no rate to measure it by. */
static inline int
frozen_long_enough(long long n, double secs)
{
	return n >= FROZEN_MIN && !(secs < FROZEN_S);
}

#endif
