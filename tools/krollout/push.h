/* SPDX-License-Identifier: MIT */
/*
 * krollout/push.h - an external push during a rollout (thesis 12: "would
 * the animation be able to recover when interrupted by external forces").
 *
 * At one generated step the prediction is changed before it is rebuilt
 * into a skeleton and fed back to the net: the root (or one joint) is
 * moved by an offset, or given a velocity impulse, along one axis of the
 * body's own frame (kfeat's: x towards the left shoulder, y up, z
 * forward).  Every channel that describes the pushed part moves together,
 * so the position and velocity the net reads next agree with each other.
 */
#ifndef KSKEL_KROLLOUT_PUSH_H
#define KSKEL_KROLLOUT_PUSH_H

#include "featmap.h"

enum { PUSH_OFFSET, PUSH_IMPULSE };

typedef struct push {
	int on;
	double at_s;            /* seconds after the seed window's last frame */
	double size;            /* mm (offset) or mm/s (impulse) */
	int type;               /* PUSH_OFFSET or PUSH_IMPULSE */
	const char *joint;      /* NULL: the root */
	int axis;               /* 0 x, 1 y, 2 z */
	double sign;            /* +1 or -1 */
	int j;                  /* the joint's index, -1 for the root */
	long step;              /* the generated step (from 1) it hits */
} push;

/* Parses "offset" or "impulse"; -1 when it is neither. */
int push_parse_type(const char *s);
/* Parses x, y, z, -x, -y, -z (also +x ...); -1 when it is none of them. */
int push_parse_axis(push *p, const char *s);
/* Resolves P's joint in L and its step at RATE; -1 (with *WHY) when the
 * joint is not in the layout. */
int push_resolve(push *p, const feat_layout *L, double rate, const char **why);
/* Applies P to the prediction V (the model's outputs, L's layout) of a
 * step DT_S seconds after the previous one. */
void push_apply(const push *p, const feat_layout *L, float *v, double dt_s);
/* "offset 100 mm along +x on torso at 2 s after the seed", for metadata. */
void push_describe(const push *p, char *buf, size_t len);

#endif
