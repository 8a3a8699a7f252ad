/* SPDX-License-Identifier: MIT */
/*
 * skel.h - kexport's BVH of a stream that carries its own hierarchy: the
 * joints and end sites kimport --all-joints keeps, with each one's OFFSET
 * and channels in the metadata bvh.joint.N (kimport(1)).  The rotations
 * are computed from the joint positions of each frame.
 */
#ifndef KSKEL_KEXPORT_SKEL_H
#define KSKEL_KEXPORT_SKEL_H

#include <stdio.h>

#include "ksk.h"
#include "common.h"

/*
 * How far a BVH's forward kinematics puts a joint from the stream's: the
 * largest distance over the frames, which joint and frame (JOINT -1: no
 * frame compared).  Both of kexport's BVH writers report it.
 */
typedef struct moved {
	double max;             /* mm */
	int joint;
	size_t frame;           /* 0-based frame of the stream */
} moved;
#define MOVED_NONE { 0, -1, 0 }
/* Notes distance D (mm) of JOINT in FRAME. */
void moved_note(moved *mv, double d, int joint, size_t frame);

/* Nonzero when H describes its hierarchy (bvh.joint.0 is there). */
int skel_wanted(const ksk_header *h);
/* Writes the BVH of IN's view VIEW to FP in UNIT mm per BVH unit, its
 * frames held within MAX_BYTES; MV, when not NULL, notes how far the
 * BVH's forward kinematics puts each joint.  0, or -1 after a message. */
int skel_export_bvh(tool_in *in, FILE *fp, int view, double unit, size_t max_bytes,
    moved *mv);

#endif
