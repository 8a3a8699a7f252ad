/* SPDX-License-Identifier: MIT */
/* geom.c - vectors, quaternions and small symmetric eigen-problems. */
#include <config.h>

#include <math.h>
#include <string.h>

#include "geom.h"

vec3
v3(double x, double y, double z)
{
	vec3 v = { x, y, z };

	return v;
}

vec3
v3_add(vec3 a, vec3 b)
{
	return v3(a.x + b.x, a.y + b.y, a.z + b.z);
}

vec3
v3_sub(vec3 a, vec3 b)
{
	return v3(a.x - b.x, a.y - b.y, a.z - b.z);
}

vec3
v3_scale(vec3 a, double s)
{
	return v3(a.x * s, a.y * s, a.z * s);
}

double
v3_dot(vec3 a, vec3 b)
{
	return a.x * b.x + a.y * b.y + a.z * b.z;
}

vec3
v3_cross(vec3 a, vec3 b)
{
	return v3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z,
	    a.x * b.y - a.y * b.x);
}

double
v3_norm(vec3 a)
{
	return sqrt(v3_dot(a, a));
}

vec3
v3_unit(vec3 a)
{
	double n = v3_norm(a);

	return n > 0 ? v3_scale(a, 1 / n) : v3(0, 0, 0);
}

double
v3_dist(vec3 a, vec3 b)
{
	return v3_norm(v3_sub(a, b));
}

vec3
v3_from_f(const float p[3])
{
	return v3(p[0], p[1], p[2]);
}

void
v3_to_f(vec3 a, float p[3])
{
	p[0] = (float)a.x;
	p[1] = (float)a.y;
	p[2] = (float)a.z;
}

quat
quat_identity(void)
{
	quat q = { 1, 0, 0, 0 };

	return q;
}

quat
quat_mul(quat a, quat b)
{
	quat q;

	q.w = a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z;
	q.x = a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y;
	q.y = a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x;
	q.z = a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w;
	return q;
}

quat
quat_conj(quat q)
{
	quat c = { q.w, -q.x, -q.y, -q.z };

	return c;
}

double
quat_dot(quat a, quat b)
{
	return a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z;
}

quat
quat_normalize(quat q)
{
	double n = sqrt(quat_dot(q, q));
	quat r;

	if (n == 0)
		return quat_identity();
	r.w = q.w / n;
	r.x = q.x / n;
	r.y = q.y / n;
	r.z = q.z / n;
	return r;
}

quat
quat_axis_angle(vec3 axis, double angle)
{
	vec3 u = v3_unit(axis);
	double s = sin(angle / 2);
	quat q = { cos(angle / 2), u.x * s, u.y * s, u.z * s };

	return q;
}

quat
quat_swing(quat parent, vec3 rest, vec3 seen)
{
	vec3 local = quat_rotate(quat_conj(parent), seen);

	if (v3_norm(local) < 1e-9 || v3_norm(rest) < 1e-9)
		return parent;
	return quat_normalize(quat_mul(parent, quat_between(rest, local)));
}

quat
quat_between(vec3 from, vec3 to)
{
	vec3 a = v3_unit(from), b = v3_unit(to), c = v3_cross(a, b);
	double d = v3_dot(a, b);
	quat q;

	if (d < -1 + 1e-12) {
		/* Opposite: any axis perpendicular to A will do. */
		vec3 axis = v3_cross(a, fabs(a.x) < 0.9 ? v3(1, 0, 0) : v3(0, 1, 0));

		return quat_axis_angle(axis, M_PI);
	}
	q.w = 1 + d;
	q.x = c.x;
	q.y = c.y;
	q.z = c.z;
	return quat_normalize(q);
}

vec3
quat_rotate(quat q, vec3 v)
{
	/* v + 2 w (u x v) + 2 u x (u x v), with u the vector part. */
	vec3 u = v3(q.x, q.y, q.z);
	vec3 t = v3_scale(v3_cross(u, v), 2);

	return v3_add(v3_add(v, v3_scale(t, q.w)), v3_cross(u, t));
}

double
quat_angle(quat q)
{
	double w = fabs(quat_normalize(q).w);

	return 2 * acos(w > 1 ? 1 : w);
}

double
quat_angle_between(quat a, quat b)
{
	return quat_angle(quat_mul(quat_conj(a), b));
}

void
quat_to_matrix(quat q, double m[3][3])
{
	double w = q.w, x = q.x, y = q.y, z = q.z;

	m[0][0] = 1 - 2 * (y * y + z * z);
	m[0][1] = 2 * (x * y - w * z);
	m[0][2] = 2 * (x * z + w * y);
	m[1][0] = 2 * (x * y + w * z);
	m[1][1] = 1 - 2 * (x * x + z * z);
	m[1][2] = 2 * (y * z - w * x);
	m[2][0] = 2 * (x * z - w * y);
	m[2][1] = 2 * (y * z + w * x);
	m[2][2] = 1 - 2 * (x * x + y * y);
}

quat
quat_from_matrix(const double m[3][3])
{
	double tr = m[0][0] + m[1][1] + m[2][2], s;
	quat q;

	if (tr > 0) {
		s = sqrt(tr + 1) * 2;
		q.w = s / 4;
		q.x = (m[2][1] - m[1][2]) / s;
		q.y = (m[0][2] - m[2][0]) / s;
		q.z = (m[1][0] - m[0][1]) / s;
	} else if (m[0][0] > m[1][1] && m[0][0] > m[2][2]) {
		s = sqrt(1 + m[0][0] - m[1][1] - m[2][2]) * 2;
		q.w = (m[2][1] - m[1][2]) / s;
		q.x = s / 4;
		q.y = (m[0][1] + m[1][0]) / s;
		q.z = (m[0][2] + m[2][0]) / s;
	} else if (m[1][1] > m[2][2]) {
		s = sqrt(1 + m[1][1] - m[0][0] - m[2][2]) * 2;
		q.w = (m[0][2] - m[2][0]) / s;
		q.x = (m[0][1] + m[1][0]) / s;
		q.y = s / 4;
		q.z = (m[1][2] + m[2][1]) / s;
	} else {
		s = sqrt(1 + m[2][2] - m[0][0] - m[1][1]) * 2;
		q.w = (m[1][0] - m[0][1]) / s;
		q.x = (m[0][2] + m[2][0]) / s;
		q.y = (m[1][2] + m[2][1]) / s;
		q.z = s / 4;
	}
	return quat_normalize(q);
}

void
sym_eigen(int n, double a[][8], double val[], double vec[][8])
{
	int i, j, k, p, q, sweep;

	for (i = 0; i < n; i++)
		for (j = 0; j < n; j++)
			vec[i][j] = i == j;
	for (sweep = 0; sweep < 100; sweep++) {
		double off = 0;

		for (p = 0; p < n; p++)
			for (q = p + 1; q < n; q++)
				off += a[p][q] * a[p][q];
		if (off < 1e-30)
			break;
		for (p = 0; p < n; p++)
			for (q = p + 1; q < n; q++) {
				double th, t, c, s;

				if (a[p][q] == 0)
					continue;
				th = (a[q][q] - a[p][p]) / (2 * a[p][q]);
				t = (th >= 0 ? 1 : -1) / (fabs(th) + sqrt(th * th + 1));
				c = 1 / sqrt(t * t + 1);
				s = t * c;
				for (k = 0; k < n; k++) {
					double akp = a[k][p], akq = a[k][q];

					a[k][p] = c * akp - s * akq;
					a[k][q] = s * akp + c * akq;
				}
				for (k = 0; k < n; k++) {
					double apk = a[p][k], aqk = a[q][k];

					a[p][k] = c * apk - s * aqk;
					a[q][k] = s * apk + c * aqk;
				}
				for (k = 0; k < n; k++) {
					double vkp = vec[k][p], vkq = vec[k][q];

					vec[k][p] = c * vkp - s * vkq;
					vec[k][q] = s * vkp + c * vkq;
				}
			}
	}
	for (i = 0; i < n; i++)
		val[i] = a[i][i];
	/* Sort by decreasing eigenvalue, moving the columns along. */
	for (i = 0; i < n; i++) {
		int best = i;

		for (j = i + 1; j < n; j++)
			if (val[j] > val[best])
				best = j;
		if (best != i) {
			double t = val[i];

			val[i] = val[best];
			val[best] = t;
			for (k = 0; k < n; k++) {
				t = vec[k][i];
				vec[k][i] = vec[k][best];
				vec[k][best] = t;
			}
		}
	}
}

static quat
dominant_quat(double m[][8])
{
	double val[4], vec[4][8];
	quat q;

	sym_eigen(4, m, val, vec);
	q.w = vec[0][0];
	q.x = vec[1][0];
	q.y = vec[2][0];
	q.z = vec[3][0];
	if (q.w < 0) {
		q.w = -q.w;
		q.x = -q.x;
		q.y = -q.y;
		q.z = -q.z;
	}
	return quat_normalize(q);
}

quat
horn_rotation(int n, const vec3 *a, const vec3 *b, const double *w)
{
	double s[3][3] = { { 0 } }, m[4][8];
	int i;

	/* S = sum w b a^T; the rotation maximising sum w a . R b is the
	 * dominant eigenvector of Horn's 4x4 matrix built from S. */
	for (i = 0; i < n; i++) {
		double wi = w != NULL ? w[i] : 1;
		double bb[3] = { b[i].x, b[i].y, b[i].z }, aa[3] = { a[i].x, a[i].y, a[i].z };
		int r, c;

		for (r = 0; r < 3; r++)
			for (c = 0; c < 3; c++)
				s[r][c] += wi * bb[r] * aa[c];
	}
	m[0][0] = s[0][0] + s[1][1] + s[2][2];
	m[0][1] = m[1][0] = s[1][2] - s[2][1];
	m[0][2] = m[2][0] = s[2][0] - s[0][2];
	m[0][3] = m[3][0] = s[0][1] - s[1][0];
	m[1][1] = s[0][0] - s[1][1] - s[2][2];
	m[1][2] = m[2][1] = s[0][1] + s[1][0];
	m[1][3] = m[3][1] = s[2][0] + s[0][2];
	m[2][2] = -s[0][0] + s[1][1] - s[2][2];
	m[2][3] = m[3][2] = s[1][2] + s[2][1];
	m[3][3] = -s[0][0] - s[1][1] + s[2][2];
	return dominant_quat(m);
}

void
quat_avg_add(quat_avg *a, quat q, double w)
{
	double v[4] = { q.w, q.x, q.y, q.z };
	int r, c;

	for (r = 0; r < 4; r++)
		for (c = 0; c < 4; c++)
			a->m[r][c] += w * v[r] * v[c];
	a->n++;
}

quat
quat_avg_result(const quat_avg *a)
{
	double m[4][8];

	if (a->n == 0)
		return quat_identity();
	memcpy(m, a->m, sizeof(m));
	return dominant_quat(m);
}

void
mat3_mul(double a[3][3], const double b[3][3], const double c[3][3])
{
	int i, k;

	for (i = 0; i < 3; i++)
		for (k = 0; k < 3; k++)
			a[i][k] = b[i][0] * c[0][k] + b[i][1] * c[1][k] + b[i][2] * c[2][k];
}

/* With s = +1 for a cyclic order (XYZ, YZX, ZXY), else -1, M[i][k] is
 * s sin b, and a and c come from the row and the column of M[i][k]. */
void
mat3_euler(const double m[3][3], const int ax[3], double out[3])
{
	int i = ax[0], j = ax[1], k = ax[2], q;
	double s = (j == (i + 1) % 3) ? 1 : -1, sb = fmax(-1, fmin(1, s * m[i][k]));

	out[1] = asin(sb);
	if (fabs(sb) < 0.9999999) {
		out[0] = atan2(-s * m[j][k], m[k][k]);
		out[2] = atan2(-s * m[i][j], m[i][i]);
	} else {
		out[0] = atan2(s * m[k][j], m[j][j]);
		out[2] = 0;
	}
	for (q = 0; q < 3; q++)
		out[q] *= 180 / M_PI;
}

void
mat3_axis_rotation(double m[3][3], int axis, double deg)
{
	double r = deg * (M_PI / 180), c = cos(r), s = sin(r);
	int a = (axis + 1) % 3, b = (axis + 2) % 3;

	memset(m, 0, 9 * sizeof(double));
	m[axis][axis] = 1;
	m[a][a] = c;
	m[a][b] = -s;
	m[b][a] = s;
	m[b][b] = c;
}
