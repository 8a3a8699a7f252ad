/* SPDX-License-Identifier: MIT */
/*
 * geom.h - the small amount of 3-D geometry the tools share: vectors,
 * unit quaternions, 3x3 rotations and a symmetric eigen-solver (for Horn's
 * and Markley's quaternion methods and plane fits).  Doubles throughout;
 * convert from the stream's floats at the edges.
 *
 * Quaternions are (w, x, y, z) and rotate by q v q*; they compose like
 * matrices: quat_mul(a, b) rotates by b first, then a.
 */
#ifndef KSKEL_GEOM_H
#define KSKEL_GEOM_H

#include <math.h>

/* Degrees per radian, for messages and options in degrees around
 * geometry in radians. */
#define RAD2DEG (180.0 / M_PI)

typedef struct vec3 {
	double x, y, z;
} vec3;

typedef struct quat {
	double w, x, y, z;
} quat;

vec3 v3(double x, double y, double z);
vec3 v3_add(vec3 a, vec3 b);
vec3 v3_sub(vec3 a, vec3 b);
vec3 v3_scale(vec3 a, double s);
double v3_dot(vec3 a, vec3 b);
vec3 v3_cross(vec3 a, vec3 b);
double v3_norm(vec3 a);
/* A / |A|, or (0, 0, 0) when |A| is 0. */
vec3 v3_unit(vec3 a);
double v3_dist(vec3 a, vec3 b);
/* Stream floats <-> vec3. */
vec3 v3_from_f(const float p[3]);
void v3_to_f(vec3 a, float p[3]);

quat quat_identity(void);
quat quat_mul(quat a, quat b);
quat quat_conj(quat q);
quat quat_normalize(quat q);
double quat_dot(quat a, quat b);
/* Rotation by ANGLE radians about AXIS (need not be unit). */
quat quat_axis_angle(vec3 axis, double angle);
/* The shortest rotation taking direction FROM onto direction TO. */
quat quat_between(vec3 from, vec3 to);
/* The world rotation of a joint with one bone: its PARENT's, then the
 * shortest arc from the bone at rest (REST, in the joint's frame) to the
 * bone SEEN (world); no twist about the bone, which moves no point.  The
 * parent's when either bone has no length. */
quat quat_swing(quat parent, vec3 rest, vec3 seen);
vec3 quat_rotate(quat q, vec3 v);
/* Angle of the rotation Q in radians, 0..pi. */
double quat_angle(quat q);
/* Angle between the rotations A and B in radians, 0..pi. */
double quat_angle_between(quat a, quat b);
/* A = B C for 3 x 3 matrices (A may not be B or C). */
void mat3_mul(double a[3][3], const double b[3][3], const double c[3][3]);
/* M = the rotation by DEG degrees about axis AXIS (0 x, 1 y, 2 z). */
void mat3_axis_rotation(double m[3][3], int axis, double deg);
/*
 * The Euler angles, in degrees, of the rotation M = R_ax[0](a) R_ax[1](b)
 * R_ax[2](c) for three distinct axes AX (0 x, 1 y, 2 z): OUT = a, b, c,
 * b in [-90, 90]; at b = +-90 (gimbal lock) c is 0.
 */
void mat3_euler(const double m[3][3], const int ax[3], double out[3]);
void quat_to_matrix(quat q, double m[3][3]);
quat quat_from_matrix(const double m[3][3]);

/*
 * Eigen-decomposition of a symmetric N x N matrix (N <= 8) by cyclic
 * Jacobi rotations.  A is destroyed.  On return VAL[] holds the eigenvalues
 * in decreasing order and column i of VEC (VEC[row][i]) the unit
 * eigenvector of VAL[i].  Row stride of A and VEC is 8.
 */
void sym_eigen(int n, double a[][8], double val[], double vec[][8]);

/* Rotation that best maps points B[i] onto A[i] (both already centred),
 * weights W (NULL: all 1), in the least-squares sense: Horn's closed-form
 * quaternion method (1987). */
quat horn_rotation(int n, const vec3 *a, const vec3 *b, const double *w);

/* Average of unit quaternions by Markley et al.'s method (2007): the
 * dominant eigenvector of sum w q q^T, so the sign of each quaternion does
 * not matter.  Accumulated one quaternion at a time, for streams too long
 * to hold: zero a quat_avg (or use QUAT_AVG_INIT), add each with its
 * weight W, then read the result (which leaves the sum unchanged); with
 * nothing added the result is the identity. */
typedef struct quat_avg {
	double m[4][8];
	long n;
} quat_avg;
#define QUAT_AVG_INIT { { { 0 } }, 0 }
void quat_avg_add(quat_avg *a, quat q, double w);
quat quat_avg_result(const quat_avg *a);

#endif
