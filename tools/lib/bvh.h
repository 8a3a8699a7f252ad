/* SPDX-License-Identifier: MIT */
/*
 * bvh.h - a BVH (Biovision hierarchy) reader and its forward kinematics.
 *
 * The reader takes a whole file in memory, accepts LF, CR and CRLF line
 * ends (mixed too), any channel order, 3- and 6-channel joints and numbers
 * in scientific notation, and reads one frame per non-blank motion line.
 * It never prints: an error leaves a line number and a message.
 */
#ifndef KSKEL_BVH_H
#define KSKEL_BVH_H

#include <stddef.h>

#define BVH_MAX_JOINTS 512
#define BVH_MAX_DEPTH 128
#define BVH_MAX_NAME 63

enum { BVH_XPOS, BVH_YPOS, BVH_ZPOS, BVH_XROT, BVH_YROT, BVH_ZROT };
/* A channel's name in a file ("Xposition" for BVH_XPOS), NULL out of
 * range. */
const char *bvh_channel_name(int ch);
/* The BVH_* channel of NAME (case as written), or -1. */
int bvh_channel_parse(const char *name);

typedef struct bvh_joint {
	char name[BVH_MAX_NAME + 1];
	int parent;             /* -1 for the root */
	double offset[3];
	int nch;                /* 0..6 */
	int ch[6];              /* BVH_* in file order */
	int ch0;                /* index of its first channel in a frame */
	long line;              /* where it is declared */
} bvh_joint;

/* An End Site: a point at OFFSET in its joint's frame, no channels. */
typedef struct bvh_site {
	int parent;             /* the joint it ends */
	double offset[3];
} bvh_site;

typedef struct bvh {
	int njoints;
	bvh_joint *j;           /* parents come before children; end sites are not joints */
	int nsites;
	bvh_site *site;         /* in file order */
	int nch;                /* channels per frame */
	long nframes;           /* frames read */
	long declared;          /* the "Frames:" count */
	long frames_line;       /* where "Frames:" is */
	double frame_time;      /* seconds */
	double *data;           /* nframes x nch */
	long cap;
	long err_line;
	char err[200];
} bvh;

void bvh_init(bvh *b);
void bvh_free(bvh *b);
/* Parses DATA; 0, or -1 with b->err_line and b->err set. */
int bvh_parse(bvh *b, const char *data, size_t len);
/* Index of the joint whose lower-case alphanumeric name is NAME, or -1. */
int bvh_find(const bvh *b, const char *normalized_name);
/*
 * World positions of all joints in FRAME, in file units: a joint's local
 * transform is a translation (its OFFSET, each axis replaced by a position
 * channel where it has one) and the product of its rotations in channel
 * order (Zrotation Xrotation Yrotation is Rz Rx Ry), applied child first.
 * ROT is scratch space of njoints matrices.
 */
void bvh_pose(const bvh *b, long frame, double (*pos)[3], double (*rot)[3][3]);
/* One joint's step of that: its local translation T and rotation R from
 * its channels CH[0 .. NCH) (BVH_*), their values VALS and its OFFSET. */
void bvh_joint_local(const int *ch, int nch, const double *vals, const double offset[3],
    double t[3], double r[3][3]);
/* POS = PPOS + PROT T: where a point at T in the frame of a joint at
 * PPOS, PROT (world) is. */
void bvh_place(const double ppos[3], const double prot[3][3], const double t[3],
    double pos[3]);
/* Where end site S is, from bvh_pose()'s POS and ROT of the same frame. */
void bvh_site_pos(const bvh *b, int s, const double (*pos)[3], const double (*rot)[3][3],
    double out[3]);

#endif
