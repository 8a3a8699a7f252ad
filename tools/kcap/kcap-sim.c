/* SPDX-License-Identifier: MIT */
/*
 * kcap-sim.c - the two-Kinect simulator behind kcap --sim.
 *
 * An actor performs one of the thesis' five movements (6.1) as a function
 * of phase; the skeleton is built from fixed bone lengths (feet and hands
 * placed by two-bone inverse kinematics, so bones never stretch and planted
 * feet never slide), in a world with +Y up and the floor at y = 0.  Each
 * virtual sensor sees it in its own camera space with the faults of 4.1 and
 * 4.2: per-frame jitter, more error along depth, folded knees and elbows,
 * swapped legs, loss of tracking once the body turns more than 45 degrees
 * from the sensor, confidences of 0.6 or more that say nothing about the
 * error, an imperfect floor plane and jittered timestamps.
 */
#include <config.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ksk.h"
#include "geom.h"
#include "kcap.h"
#include "posemeta.h"
#include "rng.h"

#define NJ KSK_NITE_JOINTS
#define DEG (M_PI / 180.0)
#define FRAME_US (1e6 / KCAP_RATE)

/*
 * Random numbers (rng.h), one generator per purpose, so that a view's
 * stream does not depend on how many views run.
 */
static void
sim_seed(rng_state *r, uint64_t seed, uint64_t stream)
{
	rng_seed(r, seed ^ (stream * 0xd1b54a32d192ed03ull));
}

/*
 * Movements.  A movement is a cycle in u = phase / 2 pi in [0, 1): foot
 * swings (everything else about the feet is planted), punches, and how much
 * the pelvis and chest turn.
 */
enum { LEFT, RIGHT };
enum { P_JAB, P_HOOK };

typedef struct swing {
	int foot;
	double u0, u1;          /* off the floor from u0 to u1 */
	double dx, dz;          /* displacement, in units of the height */
	double lift;            /* peak height of the foot, in units of height */
} swing;

typedef struct punch {
	int hand;
	int kind;
	double uc;              /* full extension */
	double hw;              /* half width of the punch in u */
} punch;

typedef struct movement {
	const char *name;
	double period;          /* seconds per cycle */
	double foot[2][2];      /* start positions x, z (units of height) */
	int nswing;
	swing sw[8];
	int npunch;
	punch pu[4];
	double arms_down;       /* 1: arms hang (stepping), 0: guard */
} move_def;

/*
 * Body-local coordinates: x to the actor's right, y up, z to the actor's
 * back; the actor faces -z.  In the world the actor faces the sensors.
 */
static const move_def moves[SIM_MOVEMENTS] = {
	{ "lr-punch", 1.2, { { -0.085, -0.03 }, { 0.085, 0.03 } },
	  0, { { 0 } },
	  2, { { LEFT, P_JAB, 0.0, 0.15 }, { RIGHT, P_JAB, 0.5, 0.15 } },
	  0 },
	/* Phase 0: rightmost, both feet down; pi: leftmost, both feet down. */
	{ "lr-step", 3.0, { { 0.04, 0.0 }, { 0.16, 0.0 } },
	  4, { { LEFT, 0.05, 0.20, -0.20, 0.0, 0.14 },
	       { RIGHT, 0.27, 0.42, -0.20, 0.0, 0.14 },
	       { RIGHT, 0.55, 0.70, 0.20, 0.0, 0.14 },
	       { LEFT, 0.77, 0.92, 0.20, 0.0, 0.14 } },
	  0, { { 0 } },
	  1 },
	{ "llrr-step", 5.0, { { 0.06, 0.0 }, { 0.18, 0.0 } },
	  8, { { LEFT, 0.03, 0.11, -0.12, 0.0, 0.10 },
	       { RIGHT, 0.14, 0.22, -0.12, 0.0, 0.10 },
	       { LEFT, 0.27, 0.35, -0.12, 0.0, 0.10 },
	       { RIGHT, 0.38, 0.46, -0.12, 0.0, 0.10 },
	       { RIGHT, 0.53, 0.61, 0.12, 0.0, 0.10 },
	       { LEFT, 0.64, 0.72, 0.12, 0.0, 0.10 },
	       { RIGHT, 0.77, 0.85, 0.12, 0.0, 0.10 },
	       { LEFT, 0.88, 0.96, 0.12, 0.0, 0.10 } },
	  0, { { 0 } },
	  1 },
	/* Phase 0: the second left jab lands; pi: the right hook lands. */
	{ "llr-punch1", 2.4, { { -0.085, -0.08 }, { 0.085, 0.08 } },
	  0, { { 0 } },
	  3, { { LEFT, P_JAB, 0.0, 0.09 }, { LEFT, P_JAB, 0.78, 0.09 },
	       { RIGHT, P_HOOK, 0.5, 0.14 } },
	  0 },
	{ "llr-punch2", 2.8, { { -0.085, -0.08 }, { 0.085, 0.08 } },
	  2, { { LEFT, 0.08, 0.22, 0.0, 0.12, 0.07 },
	       { LEFT, 0.60, 0.72, 0.0, -0.12, 0.07 } },
	  3, { { LEFT, P_JAB, 0.0, 0.09 }, { LEFT, P_JAB, 0.78, 0.09 },
	       { RIGHT, P_HOOK, 0.5, 0.14 } },
	  0 },
};

/* Body proportions, in units of the height (after Winter's tables). */
#define B_ANKLE 0.039   /* foot joint above the floor */
#define B_SHANK 0.246
#define B_THIGH 0.245
#define B_HIP 0.052     /* half the hip width */
#define B_TORSO 0.13    /* hip centre to torso joint */
#define B_NECK 0.16     /* torso joint to neck */
#define B_HEAD 0.09
#define B_SHOULDER 0.10 /* neck to shoulder */
#define B_UPPER 0.172
#define B_FORE 0.165

/* Faults: mean lengths of an episode, in frames. */
#define FOLD_FRAMES 12.0
#define SWAP_FRAMES 30.0
#define LOSS_FRAMES 45.0
#define CALIB_FRAMES 15
#define TURN_LOST 45.0  /* degrees: tracking is lost beyond */
#define TURN_POOR 30.0  /* degrees: tracking degrades beyond */
#define TURN_PERIOD 8.0 /* seconds per cycle of --turn */
#define HOST_LAG_US 32000.0

typedef struct view_state {
	rng_state r;
	quat q;                 /* sensor pose: camera to world */
	vec3 t;
	quat qinv;
	vec3 floor_n;           /* reported floor normal in camera space */
	double floor_d;
	double floor_conf;
	double conf[NJ];        /* slowly varying confidences */
	int64_t dev_base;
	double dev_period;
	double host_lag;        /* us */
	int state;              /* KSK_STATE_* */
	uint32_t user;
	int lost;               /* in a spontaneous loss */
	int turn_lost;          /* lost because of the turn */
	int calib_left;
	int fold;               /* 0 none, else 1 + limb (0 lk, 1 rk, 2 le, 3 re) */
	int swap;
	int64_t last_host;
} view_state;

struct sim {
	sim_opts o;
	const move_def *m;
	double h;               /* height in mm */
	double period;
	double base_yaw;
	vec3 centre;            /* actor's place on the floor */
	double sway_ph[6];
	int64_t host_base;
	int64_t k;
	view_state v[KCAP_MAX_SENSORS];
};

int
sim_movement(const char *name)
{
	int i;

	for (i = 0; i < SIM_MOVEMENTS; i++)
		if (strcmp(name, moves[i].name) == 0)
			return i;
	return -1;
}

const char *
sim_movement_name(int movement)
{
	return movement >= 0 && movement < SIM_MOVEMENTS ? moves[movement].name : NULL;
}

void
sim_defaults(sim_opts *o)
{
	memset(o, 0, sizeof *o);
	o->movement = SIM_LR_PUNCH;
	o->views = 2;
	o->seed = 1;
	o->actor_scale = 1.0;
	o->jitter = 5.0;
	o->depth_error = 10.0;
	o->fold_rate = 0.0;
	o->swap_rate = 0.0;
	o->loss_rate = 0.0;
	o->drop_rate = 0.0;
	o->turn = 0.0;
	o->floor_tilt = 0.5;
	o->floor_offset = 40.0;
	o->ts_jitter = 4.0;
	o->clock_offset = 0.0;
}

static double
clamp(double x, double lo, double hi)
{
	return x < lo ? lo : x > hi ? hi : x;
}

static double
smoothstep(double s)
{
	s = clamp(s, 0.0, 1.0);
	return s * s * (3.0 - 2.0 * s);
}

/* Distance from U to C on the cycle, in [-0.5, 0.5). */
static double
cyc(double u, double c)
{
	double d = u - c;

	return d - floor(d + 0.5);
}

/* A punch's extension: 0 at rest, 1 at full extension (u = uc). */
static double
pulse(double u, double uc, double hw)
{
	double d = cyc(u, uc);

	if (fabs(d) >= hw)
		return 0.0;
	return 0.5 * (1.0 + cos(M_PI * d / hw));
}

static vec3
yaw_rot(double a, vec3 p)
{
	double c = cos(a), s = sin(a);

	return v3(c * p.x + s * p.z, p.y, -s * p.x + c * p.z);
}

/* Rotation about the local x axis; positive leans the top backwards. */
static vec3
pitch_rot(double a, vec3 p)
{
	double c = cos(a), s = sin(a);

	return v3(p.x, c * p.y - s * p.z, s * p.y + c * p.z);
}

/*
 * Two-bone inverse kinematics: the middle joint of the chain A-M-E with
 * bone lengths L1, L2, the end as near TARGET as the bones allow, bent
 * towards POLE.  Bone lengths are kept exactly.
 */
static void
two_bone(vec3 a, vec3 target, double l1, double l2, vec3 pole, vec3 *mid,
    vec3 *end)
{
	vec3 d = v3_sub(target, a), dir, perp;
	double n = v3_norm(d), ca, sa;

	n = clamp(n, fabs(l1 - l2) + 1e-3 * (l1 + l2), 0.999 * (l1 + l2));
	dir = v3_unit(d);
	if (v3_norm(dir) == 0.0)
		dir = v3(0, -1, 0);
	perp = v3_sub(pole, v3_scale(dir, v3_dot(pole, dir)));
	if (v3_norm(perp) < 1e-9)
		perp = v3_sub(v3(0, 0, -1), v3_scale(dir, -dir.z));
	perp = v3_unit(perp);
	ca = (l1 * l1 + n * n - l2 * l2) / (2.0 * l1 * n);
	ca = clamp(ca, -1.0, 1.0);
	sa = sqrt(1.0 - ca * ca);
	*mid = v3_add(a, v3_add(v3_scale(dir, l1 * ca), v3_scale(perp, l1 * sa)));
	*end = v3_add(a, v3_scale(dir, n));
}

/* Where foot F is at cycle point U (local, in units of the height), its
 * lift above the planted height and whether it touches the floor. */
static void
foot_at(const move_def *m, int f, double u, double *x, double *z,
    double *lift, int *contact)
{
	int i;

	*x = m->foot[f][0];
	*z = m->foot[f][1];
	*lift = 0.0;
	*contact = 1;
	for (i = 0; i < m->nswing; i++) {
		const swing *w = &m->sw[i];
		double s;

		if (w->foot != f || u < w->u0)
			continue;
		if (u >= w->u1) {
			*x += w->dx;
			*z += w->dz;
			continue;
		}
		s = (u - w->u0) / (w->u1 - w->u0);
		*x += w->dx * smoothstep(s);
		*z += w->dz * smoothstep(s);
		*lift = w->lift * sin(M_PI * s);
		*contact = 0;
	}
}

/* The swing weight of foot F at U: 0 planted, near 1 mid-swing. */
static double
swing_weight(const move_def *m, int f, double u)
{
	int i;

	for (i = 0; i < m->nswing; i++) {
		const swing *w = &m->sw[i];

		if (w->foot == f && u > w->u0 && u < w->u1)
			return sin(M_PI * (u - w->u0) / (w->u1 - w->u0));
	}
	return 0.0;
}

/* What drives the body at one instant of the movement. */
typedef struct drive {
	double u;               /* phase / 2 pi, in [0, 1) */
	double turn;            /* the extra slow body turn (radians) */
	double ext[2];          /* each hand's jab, 0 guard to 1 full */
	double hook;            /* the right hook, 0 to 1 */
	double twist;           /* chest yaw against the pelvis (radians) */
	double yaw_p;           /* pelvis yaw (radians) */
	double lean;            /* chest pitch (radians) */
} drive;

/* The drive of the movement at time T (seconds). */
static void
drive_at(const sim *s, double t, drive *d)
{
	const move_def *m = s->m;
	double u = t / s->period;
	int i;

	u -= floor(u);
	d->u = u;
	d->turn = s->o.turn * DEG * sin(2.0 * M_PI * t / TURN_PERIOD);
	d->ext[0] = d->ext[1] = 0.0;
	d->hook = 0.0;
	for (i = 0; i < m->npunch; i++) {
		double e = pulse(u, m->pu[i].uc, m->pu[i].hw);

		if (m->pu[i].kind == P_HOOK)
			d->hook = e > d->hook ? e : d->hook;
		else if (e > d->ext[m->pu[i].hand])
			d->ext[m->pu[i].hand] = e;
	}
	/* A left punch turns the chest to the right (negative yaw). */
	d->twist = (22.0 * (d->ext[RIGHT] - d->ext[LEFT]) + 30.0 * d->hook) * DEG;
	d->yaw_p = 0.35 * d->twist + d->turn;
	d->lean = (-4.0 - 2.0 * (d->ext[0] + d->ext[1] + d->hook)) * DEG
	    + 1.0 * DEG * sin(2.0 * M_PI * t / 2.9 + s->sway_ph[0]);
}

/*
 * The legs at time T under drive D (body coordinates): the feet where the
 * movement puts them (CONTACT: planted), the pelvis PEL over the
 * supporting foot and low enough for both feet to be in reach, then the
 * hips, knees and the feet as the legs reach them (LFOOT).
 */
static void
legs(const sim *s, const drive *d, double t, int contact[2], vec3 *pel,
    vec3 hip[2], vec3 knee[2], vec3 lfoot[2])
{
	const move_def *m = s->m;
	double h = s->h, u = d->u, fx[2], fz[2], lift[2], w[2], drop;
	vec3 foot[2];
	int f;

	for (f = 0; f < 2; f++) {
		int c;

		foot_at(m, f, u, &fx[f], &fz[f], &lift[f], &c);
		contact[f] = c;
		foot[f] = v3(fx[f] * h, (B_ANKLE + lift[f]) * h, fz[f] * h);
		w[f] = 1.0 - 0.85 * swing_weight(m, f, u);
	}
	/* The pelvis rides over the supporting foot. */
	pel->x = (w[0] * foot[0].x + w[1] * foot[1].x) / (w[0] + w[1]);
	pel->z = (w[0] * foot[0].z + w[1] * foot[1].z) / (w[0] + w[1]);
	pel->x += 6.0 * sin(2.0 * M_PI * t / 3.7 + s->sway_ph[1]);
	pel->z += 5.0 * sin(2.0 * M_PI * t / 4.3 + s->sway_ph[2]) - 0.02 * h * d->hook;
	pel->y = (B_ANKLE + B_SHANK + B_THIGH - 0.012) * h
	    + 4.0 * sin(2.0 * M_PI * t / 3.1 + s->sway_ph[3]);
	/* Lower the pelvis until both feet are in reach. */
	drop = 0.0;
	for (f = 0; f < 2; f++) {
		double lmax = 0.97 * (B_SHANK + B_THIGH) * h, dx, dz, need, hh;

		hip[f] = v3_add(*pel, yaw_rot(d->yaw_p, v3((f == LEFT ? -1 : 1) * B_HIP * h, 0, 0)));
		dx = hip[f].x - foot[f].x;
		dz = hip[f].z - foot[f].z;
		hh = dx * dx + dz * dz;
		if (hh > 0.9 * lmax * lmax)
			hh = 0.9 * lmax * lmax;
		need = hip[f].y - foot[f].y - sqrt(lmax * lmax - hh);
		if (need > drop)
			drop = need;
	}
	pel->y -= drop;
	for (f = 0; f < 2; f++) {
		vec3 pole = yaw_rot(d->yaw_p, v3((f == LEFT ? -0.15 : 0.15), 0.0, -1.0));

		hip[f].y -= drop;
		two_bone(hip[f], foot[f], B_THIGH * h, B_SHANK * h, pole, &knee[f], &lfoot[f]);
	}
}

/*
 * Arm F under drive D (body coordinates), from the neck and pelvis:
 * its shoulder SH, elbow and hand.  Stepping, the arms hang and swing out
 * for balance; boxing, the hand keeps guard in front of the chin, a jab
 * goes straight ahead of the shoulder and a hook ends in front of the
 * body's centre line.
 */
static void
arm(const sim *s, const drive *d, int f, vec3 neck, vec3 pel, vec3 *sh,
    vec3 *elbow, vec3 *hand)
{
	const move_def *m = s->m;
	double h = s->h, side = f == LEFT ? -1.0 : 1.0, e;
	double reach = (B_UPPER + B_FORE) * h, yaw_c = d->yaw_p + d->twist;
	vec3 tgt, pole, guard, full;

	*sh = v3_add(neck, yaw_rot(d->yaw_p + d->twist,
	    pitch_rot(d->lean, v3(side * B_SHOULDER * h, -0.01 * h, 0))));
	if (m->arms_down) {
		double bal = swing_weight(m, 0, d->u) + swing_weight(m, 1, d->u);

		tgt = v3(side * (0.04 + 0.06 * bal) * h, -0.94 * reach, -0.03 * h);
		pole = v3(side * 0.3, 0.0, 1.0);
		tgt = v3_add(*sh, yaw_rot(yaw_c, tgt));
	} else {
		/* The guard in the chest's frame, the jab in the feet's. */
		guard = yaw_rot(yaw_c, v3(-side * 0.05 * h, 0.03 * h, -0.15 * h));
		full = yaw_rot(d->turn, v3(-side * 0.03 * h, 0.01 * h, -0.95 * reach));
		e = d->ext[f];
		tgt = v3_add(v3_scale(guard, 1.0 - e), v3_scale(full, e));
		pole = v3(side * 0.5, -1.0, 0.3);
		if (f == RIGHT && d->hook > 0.0) {
			double hook = d->hook;
			vec3 impact = v3_sub(v3_add(pel, yaw_rot(d->turn,
			    v3(-0.03 * h, 0.0, -0.25 * h))), *sh);

			impact.y = 0.02 * h;
			tgt = v3_add(v3_scale(guard, 1.0 - hook), v3_scale(impact, hook));
			tgt = v3_add(tgt, yaw_rot(yaw_c,
			    v3(side * 0.12 * h * 4.0 * hook * (1.0 - hook), 0, 0)));
			pole = v3_add(v3_scale(pole, 1.0 - hook), v3_scale(v3(1.0, 0.3, 0.2), hook));
		}
		tgt = v3_add(*sh, tgt);
	}
	pole = yaw_rot(yaw_c, pole);
	two_bone(*sh, tgt, B_UPPER * h, B_FORE * h, pole, elbow, hand);
}

/*
 * The actor at time T (seconds): world joints J, contacts, phase, and the
 * yaw of the body (average of the hip and shoulder lines, radians, 0 =
 * facing the sensors).
 */
static void
actor(const sim *s, double t, vec3 j[NJ], int contact[2], double *phase,
    double *body_yaw)
{
	double h = s->h, hy;
	vec3 hip[2], pel, torso, neck, knee[2], lfoot[2];
	drive d;
	int i, f;

	drive_at(s, t, &d);
	*phase = 2.0 * M_PI * d.u;
	if (*phase >= 2.0 * M_PI)
		*phase = 0.0;
	legs(s, &d, t, contact, &pel, hip, knee, lfoot);
	torso = v3_add(pel, yaw_rot(d.yaw_p, v3(0, B_TORSO * h, 0)));
	neck = v3_add(torso, yaw_rot(d.yaw_p + d.twist, pitch_rot(d.lean, v3(0, B_NECK * h, 0))));
	j[KSK_J_HEAD] = v3_add(neck, yaw_rot(d.yaw_p + 1.2 * d.twist,
	    pitch_rot(d.lean + 6.0 * DEG, v3(0, B_HEAD * h, 0))));
	for (f = 0; f < 2; f++) {
		arm(s, &d, f, neck, pel, &j[KSK_J_L_SHOULDER + f], &j[KSK_J_L_ELBOW + f],
		    &j[KSK_J_L_HAND + f]);
		j[KSK_J_L_HIP + f] = hip[f];
		j[KSK_J_L_KNEE + f] = knee[f];
		j[KSK_J_L_FOOT + f] = lfoot[f];
	}
	j[KSK_J_NECK] = neck;
	j[KSK_J_TORSO] = torso;
	*body_yaw = s->base_yaw + d.yaw_p + 0.5 * d.twist;
	hy = s->base_yaw;
	for (i = 0; i < NJ; i++)
		j[i] = v3_add(s->centre, yaw_rot(hy, j[i]));
}

static vec3
to_camera(const view_state *v, vec3 p)
{
	return quat_rotate(v->qinv, v3_sub(p, v->t));
}

/* Starting probability of episodes of mean length LEN frames that cover a
 * fraction RATE of the frames. */
static double
episode_start(double rate, double len)
{
	if (rate <= 0.0)
		return 0.0;
	if (rate >= 1.0)
		return 1.0;
	return rate / (len * (1.0 - rate));
}

static void
sensor_pose(sim *s, int i, rng_state *r)
{
	view_state *v = &s->v[i];
	double side = i == 0 ? -1.0 : 1.0;
	vec3 pos = v3(side * 300.0 + 10.0 * rng_normal(r), 1100.0 + 10.0 * rng_normal(r),
	    5.0 * rng_normal(r));
	vec3 aim = v3(0.0, 950.0, 2300.0), z, x, y;
	double m[3][3], roll = 0.5 * DEG * rng_normal(r);
	quat qr;

	/* Camera axes in the world: z towards the crossing point, y up. */
	z = v3_unit(v3_sub(aim, pos));
	z = v3_unit(quat_rotate(quat_axis_angle(v3(0, 1, 0), 0.7 * DEG * rng_normal(r)), z));
	x = v3_unit(v3_cross(v3(0, 1, 0), z));
	y = v3_cross(z, x);
	m[0][0] = x.x; m[0][1] = y.x; m[0][2] = z.x;
	m[1][0] = x.y; m[1][1] = y.y; m[1][2] = z.y;
	m[2][0] = x.z; m[2][1] = y.z; m[2][2] = z.z;
	qr = quat_axis_angle(z, roll);
	v->q = quat_normalize(quat_mul(qr, quat_from_matrix(m)));
	if (v->q.w < 0.0) {
		v->q.w = -v->q.w; v->q.x = -v->q.x; v->q.y = -v->q.y; v->q.z = -v->q.z;
	}
	v->qinv = quat_conj(v->q);
	v->t = pos;
}

sim *
sim_new(const sim_opts *o)
{
	sim *s = calloc(1, sizeof *s);
	rng_state r;
	int i, k;

	if (s == NULL)
		return NULL;
	s->o = *o;
	s->m = &moves[o->movement];
	s->h = 1750.0 * o->actor_scale;
	sim_seed(&r, o->seed, 1);
	s->period = s->m->period * (1.0 + 0.02 * clamp(rng_normal(&r), -2.0, 2.0));
	s->base_yaw = 2.0 * DEG * clamp(rng_normal(&r), -2.0, 2.0);
	s->centre = v3(20.0 * rng_normal(&r), 0.0, 2300.0 + 30.0 * rng_normal(&r));
	for (i = 0; i < 6; i++)
		s->sway_ph[i] = 2.0 * M_PI * rng_uniform(&r);
	s->host_base = 1000000000 + (int64_t)(rng_uniform(&r) * 1e10);
	for (i = 0; i < KCAP_MAX_SENSORS; i++) {
		view_state *v = &s->v[i];
		vec3 axis, p0, nc;
		double tilt;

		sensor_pose(s, i, &r);
		sim_seed(&v->r, o->seed, 100 + (uint64_t)i);
		/* NiTE's floor: the true one, tilted and shifted at the actor. */
		nc = quat_rotate(v->qinv, v3(0, 1, 0));
		axis = v3_unit(v3_cross(nc, v3(rng_normal(&r), rng_normal(&r), rng_normal(&r))));
		tilt = o->floor_tilt * DEG;
		v->floor_n = v3_unit(quat_rotate(quat_axis_angle(axis, tilt), nc));
		p0 = to_camera(v, v3(s->centre.x, 0.0, s->centre.z));
		v->floor_d = -v3_dot(v->floor_n, p0)
		    + (rng_uniform(&r) < 0.5 ? -1.0 : 1.0) * o->floor_offset;
		v->floor_conf = 0.75 + 0.2 * rng_uniform(&r);
		for (k = 0; k < NJ; k++)
			v->conf[k] = 0.6 + 0.4 * rng_uniform(&r);
		v->dev_base = 1000000 + (int64_t)(rng_uniform(&r) * 1e9);
		v->dev_period = FRAME_US * (1.0 + 20e-6 * rng_normal(&r));
		/* USB transfer and depth processing before the frame is queued. */
		v->host_lag = HOST_LAG_US + (i == 1 ? o->clock_offset * 1000.0 : 0.0);
		v->state = KSK_STATE_TRACKED;
		v->user = 1;
		v->last_host = INT64_MIN;
	}
	return s;
}

void
sim_free(sim *s)
{
	free(s);
}

/* Sensor I's pose in the rig's frame, as "sensor.I.pose". */
static int
set_pose_meta(ksk_header *h, const sim *s, int i)
{
	char key[32];

	pose_meta_sensor_key(key, sizeof key, i);
	return pose_meta_set(h, key, s->v[i].q, s->v[i].t);
}

ksk_header *
sim_header(const sim *s, int view)
{
	ksk_header *h = ksk_header_new(KSK_KIND_SKELETON);
	char buf[512];
	int i, err = 0;

	if (h == NULL)
		return NULL;
	/* The codes are OR-ed only to know whether any setter failed: with
	 * these keys and values, each can fail only for want of memory, which
	 * is what the caller reports. */
	err |= ksk_header_set_nite_joints(h);
	err |= ksk_header_set_rate(h, KCAP_RATE);
	err |= ksk_header_set_views(h, 1);
	if (view < 0) {
		err |= ksk_header_set_space(h, KSK_SPACE_WORLD);
		err |= ksk_header_set_fields(h, KSK_F_TIME | KSK_F_LABELS | KSK_F_STATE);
	} else {
		err |= ksk_header_set_space(h, KSK_SPACE_CAMERA);
		err |= ksk_header_set_fields(h, KSK_F_ALL);
	}
	for (i = 0; i < s->o.views; i++)
		err |= set_pose_meta(h, s, i);
	if (view >= 0) {
		snprintf(buf, sizeof buf, "%d", view);
		err |= ksk_header_set_meta(h, "kcap.sensor", buf);
		snprintf(buf, sizeof buf, "sim:%d", view);
		err |= ksk_header_set_meta(h, "kcap.device", buf);
	}
	err |= ksk_header_set_meta(h, "sim.movement", s->m->name);
	snprintf(buf, sizeof buf, "%llu", (unsigned long long)s->o.seed);
	err |= ksk_header_set_meta(h, "sim.seed", buf);
	snprintf(buf, sizeof buf, "%g", s->o.actor_scale);
	err |= ksk_header_set_meta(h, "sim.actor-scale", buf);
	snprintf(buf, sizeof buf, "%.6f", s->period);
	err |= ksk_header_set_meta(h, "sim.period", buf);
	snprintf(buf, sizeof buf, "jitter=%g depth-error=%g fold-rate=%g swap-rate=%g "
	    "loss-rate=%g drop-rate=%g turn=%g floor-tilt=%g floor-offset=%g "
	    "ts-jitter=%g clock-offset=%g",
	    s->o.jitter, s->o.depth_error, s->o.fold_rate, s->o.swap_rate,
	    s->o.loss_rate, s->o.drop_rate, s->o.turn, s->o.floor_tilt,
	    s->o.floor_offset, s->o.ts_jitter, s->o.clock_offset);
	err |= ksk_header_set_meta(h, "sim.faults", buf);
	if (err != 0) {
		ksk_header_free(h);
		return NULL;
	}
	return h;
}

/* Angle in degrees between the body's facing and the way to sensor V. */
static double
turn_from(const view_state *v, vec3 torso, double yaw)
{
	vec3 face = yaw_rot(yaw, v3(0, 0, -1)), to = v3_sub(v->t, torso);
	double c;

	to.y = 0.0;
	to = v3_unit(to);
	c = clamp(v3_dot(face, to), -1.0, 1.0);
	return acos(c) / DEG;
}

/* Sensor V's tracking state after this instant, the body turned ANG
 * degrees from it, U_LOSS its draw for a loss: lost past TURN_LOST or
 * spontaneously, then calibrating.  Returns whether the user is tracked. */
static int
track(view_state *v, const sim_opts *o, double ang, double u_loss)
{
	int was = v->state;

	if (ang > TURN_LOST)
		v->turn_lost = 1;
	else if (v->turn_lost && ang < TURN_LOST - 5.0) {
		v->turn_lost = 0;
		v->calib_left = CALIB_FRAMES;
	}
	if (v->lost > 0) {
		if (u_loss < 1.0 / LOSS_FRAMES) {
			v->lost = 0;
			v->calib_left = CALIB_FRAMES;
		}
	} else if (v->state == KSK_STATE_TRACKED && !v->turn_lost
	    && u_loss < episode_start(o->loss_rate, LOSS_FRAMES + CALIB_FRAMES))
		v->lost = 1;
	if (v->turn_lost || v->lost > 0)
		v->state = KSK_STATE_LOST;
	else if (v->calib_left > 0) {
		v->state = KSK_STATE_CALIBRATING;
		v->calib_left--;
	} else
		v->state = KSK_STATE_TRACKED;
	if (was == KSK_STATE_LOST && v->state != KSK_STATE_LOST)
		v->user++;      /* NiTE sees a new user */
	return v->state == KSK_STATE_TRACKED;
}

/*
 * The tracker's faults in sensor V's camera joints CAM: a folded knee or
 * elbow (the foot or hand folded back along the bone above) and swapped
 * legs, each an episode that starts and ends by the draws U (fold start,
 * limb, fold end, swap start, swap end).
 */
static void
faults(const sim *s, view_state *v, const double u[5], vec3 cam[NJ])
{
	const sim_opts *o = &s->o;
	int i;

	if (v->fold) {
		if (u[2] < 1.0 / FOLD_FRAMES)
			v->fold = 0;
	} else if (u[0] < episode_start(o->fold_rate, FOLD_FRAMES))
		v->fold = 1 + (int)(u[1] * 4.0);
	if (v->swap) {
		if (u[4] < 1.0 / SWAP_FRAMES)
			v->swap = 0;
	} else if (u[3] < episode_start(o->swap_rate, SWAP_FRAMES))
		v->swap = 1;

	if (v->fold == 1 || v->fold == 2) {
		int side = v->fold - 1, hp = KSK_J_L_HIP + side, kn = KSK_J_L_KNEE + side;

		cam[KSK_J_L_FOOT + side] = v3_add(cam[kn], v3_scale(v3_unit(
		    v3_sub(cam[hp], cam[kn])), B_SHANK * s->h));
	} else if (v->fold == 3 || v->fold == 4) {
		int side = v->fold - 3, sh = KSK_J_L_SHOULDER + side, el = KSK_J_L_ELBOW + side;

		cam[KSK_J_L_HAND + side] = v3_add(cam[el], v3_scale(v3_unit(
		    v3_sub(cam[sh], cam[el])), B_FORE * s->h));
	}
	if (v->swap) {
		for (i = 0; i < 3; i++) {
			int a = KSK_J_L_HIP + 2 * i;
			vec3 tmp = cam[a];

			cam[a] = cam[a + 1];
			cam[a + 1] = tmp;
		}
	}
}

/* Per-frame noise on CAM, growing as the body turns (ANG degrees) from
 * 30 to 45 degrees, and the wandering confidences of sensor V. */
static void
noise(view_state *v, const sim_opts *o, double ang, vec3 cam[NJ])
{
	double poor = ang > TURN_POOR ? 1.0 + 3.0 * (ang - TURN_POOR) / (TURN_LOST - TURN_POOR) : 1.0;
	int i;

	for (i = 0; i < NJ; i++) {
		double ext = (i == KSK_J_L_HAND || i == KSK_J_R_HAND ||
		    i == KSK_J_L_FOOT || i == KSK_J_R_FOOT) ? 1.5 : 1.0;
		double gx = rng_normal(&v->r), gy = rng_normal(&v->r), gz = rng_normal(&v->r);
		double gc = rng_normal(&v->r);

		cam[i].x += o->jitter * ext * poor * gx;
		cam[i].y += o->jitter * ext * poor * gy;
		cam[i].z += o->depth_error * ext * poor * gz;
		/* Confidences wander in [0.6, 1], blind to the error. */
		v->conf[i] = clamp(v->conf[i] + 0.02 * gc + 0.05 * (0.85 - v->conf[i]), 0.6, 1.0);
	}
}

/* Sensor V's view OUT: the joints CAM and their confidences when
 * TRACKED (zeros otherwise), and NiTE's floor with its noise. */
static void
fill_view(view_state *v, const vec3 cam[NJ], int tracked, ksk_view *out)
{
	double sum = 0.0;
	vec3 n;
	int i;

	out->state = v->state;
	out->user = v->user;
	for (i = 0; i < NJ; i++) {
		if (tracked) {
			v3_to_f(cam[i], out->joint[i]);
			out->conf[i] = (float)v->conf[i];
			sum += v->conf[i];
		} else {
			out->joint[i][0] = out->joint[i][1] = out->joint[i][2] = 0.0f;
			out->conf[i] = 0.0f;
		}
	}
	out->avg_conf = (float)(sum / NJ);
	n = v3_unit(v3_add(v->floor_n, v3_scale(v3(rng_normal(&v->r),
	    rng_normal(&v->r), rng_normal(&v->r)), 0.1 * DEG)));
	out->floor[0] = (float)n.x;
	out->floor[1] = (float)n.y;
	out->floor[2] = (float)n.z;
	out->floor[3] = (float)(v->floor_d + 2.0 * rng_normal(&v->r));
	out->floor_conf = (float)v->floor_conf;
}

/*
 * One sensor's frame: what sensor VI reports of the actor (world joints
 * J, body yaw) in F, and *PRESENT = 0 when the stream drops it.  Every
 * call draws the same number of random numbers whatever happens, so that
 * a fault switched on does not reshuffle the noise of later frames.
 */
static void
sense(sim *s, int vi, const vec3 j[NJ], double body_yaw, ksk_frame *f, int *present)
{
	view_state *v = &s->v[vi];
	const sim_opts *o = &s->o;
	double ang, u_loss, u_fault[5], u_drop, u_ts;
	vec3 cam[NJ];
	int i, tracked;

	ang = turn_from(v, j[KSK_J_TORSO], body_yaw);
	u_loss = rng_uniform(&v->r);
	for (i = 0; i < 5; i++)
		u_fault[i] = rng_uniform(&v->r);
	u_drop = rng_uniform(&v->r);
	u_ts = rng_uniform(&v->r);

	tracked = track(v, o, ang, u_loss);
	for (i = 0; i < NJ; i++)
		cam[i] = to_camera(v, j[i]);
	faults(s, v, u_fault, cam);
	noise(v, o, ang, cam);
	fill_view(v, cam, tracked, &f->view[0]);

	f->index = s->k;
	f->device_us = v->dev_base + (int64_t)floor(s->k * v->dev_period + 0.5);
	f->host_us = s->host_base + (int64_t)floor(s->k * FRAME_US + v->host_lag
	    + u_ts * o->ts_jitter * 1000.0 + 0.5);
	if (f->host_us <= v->last_host)
		f->host_us = v->last_host + 1;
	v->last_host = f->host_us;
	*present = u_drop >= o->drop_rate;
}

void
sim_next(sim *s, ksk_frame *truth, ksk_frame *f[], int present[])
{
	vec3 j[NJ];
	int contact[2], i;
	double t = s->k / KCAP_RATE, phase, yaw;

	actor(s, t, j, contact, &phase, &yaw);
	truth->index = s->k;
	truth->device_us = (int64_t)floor(s->k * FRAME_US + 0.5);
	truth->host_us = s->host_base + truth->device_us;
	truth->segment = 0;
	truth->contact[0] = contact[0] ? KSK_CONTACT_YES : KSK_CONTACT_NO;
	truth->contact[1] = contact[1] ? KSK_CONTACT_YES : KSK_CONTACT_NO;
	truth->phase = (float)phase;
	if (truth->phase >= (float)(2.0 * M_PI))
		truth->phase = 0.0f;
	truth->view[0].state = KSK_STATE_TRACKED;
	truth->view[0].user = 1;
	for (i = 0; i < NJ; i++)
		v3_to_f(j[i], truth->view[0].joint[i]);
	for (i = 0; i < s->o.views; i++)
		sense(s, i, j, yaw, f[i], &present[i]);
	s->k++;
}
