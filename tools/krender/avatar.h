/* SPDX-License-Identifier: MIT */
/*
 * krender/avatar.h - the shaded volumetric body that krender --body draws
 * instead of the stick figure (thesis 12: "a more lifelike avatar ...
 * would improve the evaluation process for the participants").
 *
 * The body is made of solids, each the convex hull of a few spheres:
 * tapered capsules (two spheres) for the limbs and the neck, one hull for
 * the torso and pelvis, one per foot, balls for the head, the nose and
 * the hands.  Orthographic projection keeps a sphere a circle of the same
 * radius, so a solid's outline is the 2-D hull of its spheres' circles.
 * Solids are drawn far to near (painter's order) and shaded as cylinders
 * (balls as spheres) under one directional light; a ground shadow is the
 * body's projection along that light onto the floor.
 */
#ifndef KSKEL_KRENDER_AVATAR_H
#define KSKEL_KRENDER_AVATAR_H

#include <stdint.h>

#include <cairo.h>

#include "ksk.h"

/* What a joint is to the body, from its name (NiTE's 15 names). */
enum {
	AV_OTHER, AV_HEAD, AV_NECK, AV_TORSO,
	AV_L_SHOULDER, AV_R_SHOULDER, AV_L_ELBOW, AV_R_ELBOW, AV_L_HAND, AV_R_HAND,
	AV_L_HIP, AV_R_HIP, AV_L_KNEE, AV_R_KNEE, AV_L_FOOT, AV_R_FOOT,
	AV_NROLES
};

/* The views krender draws, in its own order. */
enum { AV_FRONT, AV_SIDE, AV_TOP };

/* A body's proportions, fixed for a whole stream. */
typedef struct avatar_body {
	int nj;
	int parent[KSK_MAX_JOINTS];
	int role[KSK_MAX_JOINTS];
	int at[AV_NROLES];              /* the joint of each role, or -1 */
	double len[KSK_MAX_JOINTS];     /* mean length of the bone to the parent, mm */
	double r0[KSK_MAX_JOINTS];      /* its capsule's radius at the parent, mm */
	double r1[KSK_MAX_JOINTS];      /* and at the joint, mm */
	double head_r, hand_r, neck_r, torso_r, shoulder_r, hip_r;
	double ankle_r, toe_r, foot_len;
} avatar_body;

/*
 * How a view maps world coordinates to pixels: the two axes shown are
 * krender's (front x,y; side z,y; top x,z), pixel = (x0 + h scale,
 * y0 - v scale); the panel spans px0..px1 by 0..height pixels.
 */
typedef struct avatar_view {
	int view;                       /* AV_FRONT, AV_SIDE or AV_TOP */
	double x0, y0, scale;
	double px0, px1, height;
	double floor_y;
	int have_floor;
} avatar_view;

/* The role of a joint named NAME. */
int avatar_role(const char *name);

/*
 * Fits B to a stream: NJ joints with parents PARENT and roles ROLE, and
 * the mean length of each bone over the N poses P whose coordinates are
 * finite (widths follow from lengths, so a child and an adult differ).
 */
void avatar_fit(avatar_body *b, int nj, const int parent[], const int role[], int64_t n,
    const float (*p)[KSK_MAX_JOINTS][3]);

/* The floor seen slightly from above (front and side views): a band of
 * 500 mm squares around the figure's depth DEPTH_MM.  Nothing in the top
 * view, where krender's grid already is the floor. */
void avatar_floor(cairo_t *cr, const avatar_view *v, double depth_mm);

/* The depth coordinate (world mm, larger is farther) of POSE's centre. */
double avatar_depth_centre(const avatar_body *b, const float pose[][3], int view);

/* POSE's shadow on the floor, as avatar_floor() shows it (DEPTH_MM the
 * same) or, in the top view, offset along the light. */
void avatar_shadow(cairo_t *cr, const avatar_body *b, const float pose[][3],
    const avatar_view *v, double depth_mm);

/* POSE as a shaded body in colour RGB; feet whose CONTACT is
 * KSK_CONTACT_YES get krender's red contact disc on top. */
void avatar_draw(cairo_t *cr, const avatar_body *b, const float pose[][3],
    const int8_t contact[2], const avatar_view *v, const double rgb[3]);

#endif
