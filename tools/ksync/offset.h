/* SPDX-License-Identifier: MIT */
/* ksync/offset.h - ksync -e: the clock offset of two views from joint speeds */
#ifndef KSYNC_OFFSET_H
#define KSYNC_OFFSET_H

#include <stdint.h>

#define OFFSET_GRID_US 10000.0	/* step of the resampled speed signals */
#define OFFSET_MAX_GRID (1L << 21)	/* grid points of both windows together */

/* A tracked frame of an estimation window. */
typedef struct offset_frame {
	int64_t host_us;
	uint32_t segment;
} offset_frame;

/* One joint of a tracked frame: how far it moved since the window's
 * previous tracked frame, and the lower of the two frames' confidences. */
typedef struct offset_joint {
	float dist;		/* mm */
	float conf;		/* 0..1 */
} offset_joint;

/* One input's window: N tracked frames, NJ joints each in JT. */
typedef struct offset_track {
	const offset_frame *fr;
	const offset_joint *jt;
	long n;
	int nj;
} offset_track;

typedef struct offset_result {
	double offset;		/* µs to add to track 1's host times */
	double uncertainty;	/* µs, one standard error; NaN if not known */
	double corr;		/* confidence-weighted mean of the joints' correlations */
} offset_result;

enum {
	OFFSET_OK = 0,
	OFFSET_NOMEM = -1,	/* out of memory */
	OFFSET_TOO_LONG = -2,	/* the windows exceed OFFSET_MAX_GRID */
	OFFSET_NO_LAG = -3	/* no lag overlaps enough (within MAX_OFFSET) */
};

/* Estimates the offset of T[1] against T[0], searching within
 * +-MAX_OFFSET µs (0: no limit).  Returns an OFFSET_* code. */
int offset_estimate(const offset_track t[2], double max_offset, offset_result *r);

#endif
