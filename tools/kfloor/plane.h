/* SPDX-License-Identifier: MIT */
/*
 * kfloor/plane.h - kfloor's floor fit, apart from its streams.
 *
 * kfloor.c reads a take once (pass 1) into a struct take: its frames
 * spooled, the sensor's mean floor plane and the torso axes of every
 * time block.  floor_fit() then takes the contact points of the feet,
 * fits the plane through them (least squares or RANSAC), checks it
 * against the body axis and the spread of the points, falls back to the
 * sensor's plane or to the body axis through the low feet, estimates the
 * uncertainty by a block bootstrap and gives the verdict; kfloor.c writes
 * the result into every frame (pass 2).  Every function that fails says
 * why on stderr first.
 */
#ifndef KSKEL_KFLOOR_PLANE_H
#define KSKEL_KFLOOR_PLANE_H

#include <stddef.h>

#include "ksk.h"
#include "bodyup.h"
#include "geom.h"
#include "spool.h"

enum { M_STATIC, M_DYNAMIC };
enum { C_AUTO, C_LABELS, C_LOWEST };
/* Why the plane is not the dynamic one (floor.fallback; fallback_name[]). */
enum { F_NONE, F_LINE, F_FEW, F_RANSAC, F_TILT, F_AREA, F_SENSOR, F_NOSENSOR };
extern const char *const fallback_name[];

struct opts {
	const char *out;
	int force;
	int quiet;
	int method;
	int contacts;
	int ransac;
	int world;
	double ransac_tol;
	long ransac_iters;
	unsigned long long seed;
	double line_ratio;
	double foot_offset;
	long max_frames;
	double max_tilt;	/* deg between a plane and the body axis */
	double min_spread;	/* mm, second singular value of the contacts */
	double block_s;		/* bootstrap block length, s */
	long boot;		/* bootstrap replicates */
	double doubt_angle, doubt_height;
};

struct plane {
	vec3 n;			/* unit up normal */
	double d;		/* n . p + d = 0 */
};

/*
 * The contact points, spooled to a temporary file and read back a chunk
 * at a time, so that a fit over an hour's contacts needs no more memory
 * than one over a minute's.
 */
#define CHUNK 1024

struct points {
	struct spool sp;
	size_t n;
	vec3 buf[CHUNK];
};

/*
 * Time blocks for the bootstrap.  Frame i belongs to block i / L; a
 * block holds the body axes of its frames and the contact points from
 * FIRST up to the next block's FIRST (points are added in frame order).
 * Resampling whole blocks, not points, keeps the correlation between
 * neighbouring frames (a foot standing still gives many points that are
 * one measurement), so the spread of the refits is the uncertainty of
 * the plane over takes, not the much smaller one of independent points.
 */
struct block {
	size_t first;		/* first contact point */
	bodyup axis;		/* torso axes of its frames */
	double low;		/* low foot height along the body axis; NaN: no points */
};

struct blocks {
	struct block *b;
	size_t n, cap;
	size_t len;		/* frames per block */
};

/* A take, as pass 1 leaves it for floor_fit(). */
struct take {
	const char *path;	/* the input, for messages */
	struct fbuf b;		/* its frames */
	struct fbuf_frame fr;	/* one of them read back */
	struct points P;	/* the contact points (floor_fit() adds them) */
	struct blocks blk;	/* the time blocks */
	int lf, rf;		/* the foot joints */
	int labels;		/* some frame has a contact label */
	struct plane sensor;	/* the sensor's mean floor plane ... */
	int have_sensor;	/* ... when a frame has one */
	double sensor_conf;	/* its mean confidence */
	bodyup body;		/* the torso axes of the take */
	vec3 bup;		/* their mean, the body axis ... */
	double bspread;		/* ... their spread, deg ... */
	int have_body;		/* ... when they agree (see take_body_axis()) */
};

struct fit {
	struct plane pl;
	double conf;
	double ratio;		/* second to first singular value */
	double flat;		/* third to second singular value */
	double rms;		/* distance of the (inlier) points from the plane */
	double tilt_sd;		/* standard error of the normal across the line, deg */
	size_t npoints, inliers;
	int dynamic;		/* the plane came from the dynamic fit */
	int body;		/* the plane came from the body axis */
	int fallback;		/* why static was used where dynamic was asked for */
	double angle_sd, height_sd;	/* block bootstrap; NaN: not estimated */
	size_t nblocks;		/* time blocks with contact points */
	double body_angle;	/* deg between the normal and the body axis; NaN: none */
	const char *src;	/* where the points came from (floor.contacts) */
	int world;		/* a world-space stream passed through */
	char why[256];		/* why the plane is doubtful; "": it is good */
};

/* Makes time block K exist; returns 0, or -1 after a message. */
int blk_need(struct blocks *B, size_t k);
/* Degrees between A and B. */
double angle_deg(vec3 a, vec3 b);

/* Sets T's body axis from its torso axes: usable when at least 10 frames
 * have one and they agree (a take of people lying down has no up). */
void take_body_axis(struct take *t);
/* The plane of a world-space take: y = 0, once its body axis agrees that
 * +Y is up.  Returns 0, or -1 after a message. */
int fit_world(const struct take *t, const struct opts *o, struct fit *ft);
/* The floor plane of camera-space take T, with its uncertainty, verdict
 * and (unless O->quiet) the messages of its fallbacks.  Returns 0, or -1
 * after a message. */
int floor_fit(struct take *t, const struct opts *o, struct fit *ft);

#endif
