/* SPDX-License-Identifier: MIT */
/*
 * bodyup.h - what a skeleton says is up: the torso axis (hip centre to
 * neck) of every tracked frame, averaged over a take.  A floor plane or a
 * "world" stream whose up direction disagrees with it by tens of degrees
 * is a wall or a mislabelled space, whatever its fit residual says.
 */
#ifndef KSKEL_BODYUP_H
#define KSKEL_BODYUP_H

#include "ksk.h"
#include "geom.h"

typedef struct bodyup_joints {
	int neck, l_hip, r_hip;
} bodyup_joints;

typedef struct bodyup {
	vec3 sum;		/* sum of the unit torso axes */
	double n;		/* how many */
} bodyup;

/* Finds the joints of the torso axis in H; -1 when one is missing. */
int bodyup_find(const ksk_header *h, bodyup_joints *bj);
/* The unit torso axis of one frame's joints POS (x y z per joint, mm);
 * 0 when a joint is not finite or the axis is shorter than 100 mm. */
int bodyup_axis(const bodyup_joints *bj, const float *pos, vec3 *u);
void bodyup_add(bodyup *b, vec3 u);
/* The mean axis (unit) and, in *SPREAD, acos of the mean resultant
 * length in degrees (0: every frame the same axis); 0 when B is empty. */
int bodyup_mean(const bodyup *b, vec3 *up, double *spread);

#endif
