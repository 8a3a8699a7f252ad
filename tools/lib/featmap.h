/* SPDX-License-Identifier: MIT */
/*
 * featmap.h - the feature vector of thesis 6.5 and its exact inverse.
 *
 * kfeat, kaugment, krollout and kmetric share this code: the forward map
 * turns skeleton frames into feature frames, the inverse rebuilds world
 * skeletons from feature frames one step at a time.  Neither direction
 * allocates per frame; all state lives in the caller's structs.  Link
 * tools/featmap.c (and libcommon for geom.c) into the program.
 *
 * A rollout, in outline (error checks left out):
 *
 *	feat_layout L;  feat_fwd fw;  feat_inv iv;  float v[KSK_MAX_CHANNELS];
 *	feat_layout_init(&L, seed_header, FEAT_PHASE_SINCOS, NULL);
 *	  (or feat_layout_from_header(&L, model_header, "", &why))
 *	feat_fwd_init(&fw, &L, seed_header);
 *	feat_inv_init(&iv, &L, &blend);
 *	feat_inv_start_frame(&iv, &seed[0]);
 *	for each seed frame f:  feat_forward(&fw, f, v);  (v is a net input)
 *	                        feat_inverse(&iv, v, f->device_us, f->segment, &out);
 *	for each prediction p:  feat_inverse(&iv, p, t_us += step, segment, &out);
 *
 * Feeding the seed through the inverse leaves it in the state of the last
 * seed frame, so the first prediction continues from there.  feat_fwd and
 * feat_inv are plain values: a copy of one is an independent fork of the
 * sequence (kmetric rebuilds each prediction from a copy of the truth's
 * state).
 *
 * Definitions (thesis 6.5).  The root is the torso.  Per frame
 *
 *	right   = ((l_shoulder - r_shoulder) + (l_hip - r_hip)) / 2, unit
 *	up      = the floor normal: +Y in world space
 *	forward = right x up, made horizontal and unit
 *	yaw     = atan2(forward.x, forward.z): the right-handed angle about +Y
 *	          that takes +Z onto forward
 *
 * A frame is first rotated by the shortest rotation q taking up onto +Y
 * (the quaternion of 6.5; the thesis prints w = s/2 with s = 1/sqrt(2(1+c)),
 * which is not a unit quaternion: we use the intended w = sqrt(2(1+c))/2).
 * In world space (kfloor's output) q is the identity.  Then, with R(a) the
 * rotation by a about +Y, dt the time since the previous frame in ms and
 * A0 the first frame of the segment:
 *
 *	pos.J     = R(-yaw) (J - root)                      mm, facing +Z
 *	vel.J     = (pos.J - prev pos.J) / dt               mm/ms
 *	rootvel.yaw.y   = -wrap(yaw - prev yaw) / dt        rad/ms, clockwise
 *	rootvel.trans.* = R(-yaw) (root - prev root) / dt   mm/ms, current frame
 *	root.yaw.y      = -wrap(yaw - yaw0)                 rad, clockwise
 *	root.trans.*    = R(-yaw0) (root - root0)           mm, A0's frame
 *	contact.l_foot.c, contact.r_foot.c   1 yes, 0 no, 0.5 unknown
 *	phase           angle (rad, -1 unknown) or sin and cos (0, 0 unknown)
 *
 * "Clockwise" is seen from above (+Y), so a left turn is negative; wrap()
 * maps an angle into (-pi, pi].
 *
 * Segments: the first frame of a segment (the first frame, or one whose
 * segment differs from the previous frame's) is that segment's A0.  It has
 * zero velocities, zero yaw rate and zero relative translation, and zero
 * absolute yaw and translation; no difference is ever taken across a
 * change of segment.
 *
 * Layout, channel by channel, for a joint set of N joints (15 for NiTE):
 *
 *	pos.J.x pos.J.y pos.J.z      for each joint J, in the header's order
 *	vel.J.x vel.J.y vel.J.z      for each joint J
 *	rootvel.yaw.y
 *	rootvel.trans.x rootvel.trans.y rootvel.trans.z
 *	root.yaw.y
 *	root.trans.x root.trans.y root.trans.z
 *	contact.l_foot.c contact.r_foot.c
 *	phase.cycle.sin phase.cycle.cos   (FEAT_PHASE_SINCOS, the default)
 *	phase.cycle.a                     (FEAT_PHASE_ANGLE)
 *
 * With 15 joints that is 6 N + 10 = 100 channels plus the phase: 101 with
 * the phase as an angle, 102 with sin/cos.  The thesis says 100, but its
 * listed parts add up to 101 (45 + 45 + 1 + 3 + 1 + 3 + 2 + 1).  Sin/cos
 * is the default because the angle jumps from 2 pi to 0 once per cycle,
 * which a net trained with MSE cannot reproduce, and because an unknown
 * phase then has a natural code, (0, 0), rather than the arbitrary -1 the
 * angle needs (stream values must be finite).  The inverse reads an angle
 * below -0.5 as unknown and wraps others into [0, 2 pi).
 *
 * The pos and vel channels of the root itself are always 0; they are kept
 * so the layout has the thesis' shape.
 */
#ifndef KSKEL_FEATMAP_H
#define KSKEL_FEATMAP_H

#include <stdint.h>

#include "ksk.h"
#include "geom.h"

/* Phase encodings. */
enum {
	FEAT_PHASE_SINCOS = 0,	/* phase.cycle.sin, phase.cycle.cos (default) */
	FEAT_PHASE_ANGLE = 1	/* phase.cycle.a in radians [0, 2 pi) */
};

/* Errors of the forward and inverse maps (negative). */
enum {
	FEAT_OK = 0,
	FEAT_E_VALUE = -1,	/* a joint or feature is not finite */
	FEAT_E_ORIENT = -2,	/* shoulders and hips give no right vector */
	FEAT_E_TIME = -3,	/* time does not increase within a segment */
	FEAT_E_LAYOUT = -4	/* header lacks a joint or channel the layout needs */
};

/* A static lower-case description of a FEAT_E_* code. */
const char *feat_strerror(int err);

/*
 * The layout of one group of channels.  Offsets are relative to the
 * group's first channel (BASE in the stream's channel list): the values of
 * a group are v[0 .. nchannels-1] with v = frame->values + base.
 */
typedef struct feat_layout {
	int njoints;
	char joint[KSK_MAX_JOINTS][KSK_MAX_NAME + 1];
	int parent[KSK_MAX_JOINTS];	/* -1 for a root or when unknown */
	int root, l_shoulder, r_shoulder, l_hip, r_hip;	/* joint indices */
	int phase_mode;			/* FEAT_PHASE_* */
	int nchannels;			/* 6 njoints + 10 + (1 or 2) */
	int base;			/* index of the group's first channel */
	/* first channel of each part, relative to base */
	int pos, vel, yaw_rate, trans_rate, yaw, trans, contact, phase;
	char err[256];			/* feat_layout_from_header()'s reason */
} feat_layout;

/* Builds the layout for skeleton header SKEL (it needs joints named torso,
 * l_shoulder, r_shoulder, l_hip and r_hip).  Returns FEAT_OK or
 * FEAT_E_LAYOUT; *MISSING (if not NULL) then names the missing joint. */
int feat_layout_init(feat_layout *L, const ksk_header *skel, int phase_mode,
    const char **missing);
/* Appends L's channels, each name prefixed by PREFIX ("" or "in."), to the
 * feature header H and sets L->base to the first one's index.  Returns
 * FEAT_OK or a negative KSK_E_* from ksk_header_add_channel(). */
int feat_layout_add_channels(feat_layout *L, ksk_header *h, const char *prefix);
/* Reads the layout of the group with PREFIX from feature (or model) header
 * H: the channels must be exactly the sequence above, contiguous.  Joint
 * parents come from H's joint set when it has the same names, else the
 * NiTE bones when the names are NiTE's, else -1.  Returns FEAT_OK or
 * FEAT_E_LAYOUT; *WHY (if not NULL) then says what is wrong (it points
 * into L). */
int feat_layout_from_header(feat_layout *L, const ksk_header *h,
    const char *prefix, const char **why);
/* A new skeleton header (one view, world space, fields TIME|LABELS,
 * RATE) with L's joint set, for the inverse's output; NULL when out of
 * memory. */
ksk_header *feat_skeleton_header(const feat_layout *L, double rate);

/*
 * What both maps keep of the frame before, for velocities and A0: whether
 * a segment has begun, its id, the frame's time, root yaw and position,
 * the segment's first frame's (A0's) yaw and root, and the root-relative
 * joints.
 */
typedef struct feat_track {
	int started;
	uint32_t segment;
	int64_t t_us;
	double yaw, yaw0;
	vec3 root, root0;
	double rel[KSK_MAX_JOINTS][3];
} feat_track;

/*
 * Forward map: skeleton frames -> feature frames.
 */
typedef struct feat_fwd {
	const feat_layout *L;
	int level;		/* rotate each frame's floor normal onto +Y */
	int have_time;		/* the stream carries device_us */
	double us_per_index;	/* otherwise time = index * this */
	feat_track prev;
} feat_fwd;

/* Prepares S for frames of skeleton header SKEL with layout L (which must
 * outlive S).  Up is +Y unless SKEL is in camera space and carries floor
 * planes; then it is view 0's floor normal, frame by frame.  A frame's
 * time is device_us when SKEL has KSK_F_TIME, else index / rate (rate 0:
 * FEAT_E_TIME).  Returns FEAT_OK or FEAT_E_TIME. */
int feat_fwd_init(feat_fwd *s, const feat_layout *L, const ksk_header *skel);
/* The time in microseconds that S gives to skeleton frame F. */
int64_t feat_fwd_time(const feat_fwd *s, const ksk_frame *f);
/* Computes the features of skeleton frame F (view 0) into V[0 ..
 * L->nchannels-1].  Returns FEAT_OK, or FEAT_E_VALUE (a joint, or a
 * feature as float, is not finite) / FEAT_E_ORIENT / FEAT_E_TIME (then S
 * is unchanged, so the caller may skip the frame). */
int feat_forward(feat_fwd *s, const ksk_frame *f, float *v);

/*
 * Inverse map: feature frames -> world skeletons (thesis 8.2).  Each of
 * the three weights is in [0, 1]:
 *
 *	yaw_abs   1: yaw from root.yaw.y (absolute, from A0);
 *	          0: previous yaw + rootvel.yaw.y dt (relative)
 *	pos_abs   1: joints from pos.J (predicted positions);
 *	          0: previous pos.J + vel.J dt (previous + velocity)
 *	root_abs  1: root from root.trans (absolute, from A0);
 *	          0: previous root + R(yaw) rootvel.trans dt (relative)
 *
 * and blends linearly in between (the yaw along the shorter arc).  On the
 * first frame of a segment only the absolute parts exist and are used.
 * The defaults (FEAT_BLEND_DEFAULT) are 1, 1, 0.5: the thesis found the
 * animation much better with the bias on the absolute rotation and on the
 * predicted positions, and kept both ways of predicting the root.  On
 * features made by feat_forward() every blend gives back the input.
 */
typedef struct feat_blend {
	double yaw_abs, pos_abs, root_abs;
} feat_blend;
#define FEAT_BLEND_DEFAULT { 1.0, 1.0, 0.5 }

typedef struct feat_inv {
	const feat_layout *L;
	feat_blend b;
	vec3 origin;		/* A0's root for the next segment */
	double origin_yaw;
	feat_track prev;
} feat_inv;

/* Prepares S with layout L (which must outlive S) and blend B (NULL:
 * FEAT_BLEND_DEFAULT; weights are clamped to [0, 1]).  A0's root is put
 * at the origin facing +Z until feat_inv_start() says otherwise. */
void feat_inv_init(feat_inv *s, const feat_layout *L, const feat_blend *b);
/* Sets A0's root pose (world root position and yaw, as defined above) for
 * the next segment the inverse meets, and makes the next frame start one
 * even if its segment is the current one. */
void feat_inv_start(feat_inv *s, vec3 root0, double yaw0);
/* feat_inv_start() with the root pose of world skeleton frame F (view 0).
 * Returns FEAT_OK, FEAT_E_VALUE or FEAT_E_ORIENT (then nothing changes). */
int feat_inv_start_frame(feat_inv *s, const ksk_frame *f);
/* Rebuilds the skeleton of the feature values V (the group's channels, as
 * laid out by L) at time T_US in SEGMENT into OUT's view 0, and sets OUT's
 * device_us, segment, contacts and phase; other fields of OUT are left as
 * they are (initialise it once with ksk_frame_init()).  Returns FEAT_OK,
 * FEAT_E_VALUE (a position, velocity, yaw or translation is not finite,
 * or a joint lands beyond 1e30 mm) or FEAT_E_TIME (then S and OUT are
 * unchanged). */
int feat_inverse(feat_inv *s, const float *v, int64_t t_us, uint32_t segment,
    ksk_frame *out);

/* Root pose of world skeleton frame F (view 0) under layout L: the torso
 * position and the yaw of its forward.  Returns FEAT_OK, FEAT_E_VALUE or
 * FEAT_E_ORIENT. */
int feat_root_pose(const feat_layout *L, const ksk_frame *f, vec3 *root,
    double *yaw);

#endif
