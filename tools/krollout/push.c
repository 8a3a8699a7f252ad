/* SPDX-License-Identifier: MIT */
/* krollout/push.c - an offset or velocity impulse during a rollout */
#include <config.h>

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "push.h"

int
push_parse_type(const char *s)
{
	return strcmp(s, "offset") == 0 ? PUSH_OFFSET :
	    strcmp(s, "impulse") == 0 ? PUSH_IMPULSE : -1;
}

int
push_parse_axis(push *p, const char *s)
{
	double sign = 1;

	if (*s == '-' || *s == '+') {
		sign = *s == '-' ? -1 : 1;
		s++;
	}
	if (strlen(s) != 1 || s[0] < 'x' || s[0] > 'z')
		return -1;
	p->axis = s[0] - 'x';
	p->sign = sign;
	return 0;
}

int
push_resolve(push *p, const feat_layout *L, double rate, const char **why)
{
	int j;

	p->j = -1;
	if (p->joint != NULL && strcmp(p->joint, "root") != 0) {
		for (j = 0; j < L->njoints; j++)
			if (strcmp(L->joint[j], p->joint) == 0)
				p->j = j;
		if (p->j < 0) {
			*why = "no such joint in the model's layout";
			return -1;
		}
		if (p->j == L->root)
			p->j = -1;
	}
	p->step = lround(p->at_s * rate) + 1;
	return 0;
}

/*
 * The root moves through two paths in the inverse map (the absolute
 * translation in the segment's first frame, and the velocity in the
 * current frame, blended by --root-abs), so both get the push; the
 * absolute one is turned from the body's frame into the first frame's by
 * the absolute yaw.  A joint's position and velocity are both in the
 * body's frame.
 */
void
push_apply(const push *p, const feat_layout *L, float *v, double dt_s)
{
	double d[3] = { 0, 0, 0 }, dpos[3], dvel[3], dt_ms = dt_s * 1000;
	int k;

	d[p->axis] = p->sign;
	for (k = 0; k < 3; k++) {
		if (p->type == PUSH_OFFSET) {
			dpos[k] = d[k] * p->size;
			dvel[k] = dt_ms > 0 ? dpos[k] / dt_ms : 0;
		} else {
			dvel[k] = d[k] * p->size / 1000;        /* mm/s -> mm/ms */
			dpos[k] = dvel[k] * dt_ms;
		}
	}
	if (p->j < 0) {
		/* root.yaw.y is clockwise: the body's frame is R(-a) of the first */
		double a = -v[L->yaw], c = cos(a), s = sin(a);

		for (k = 0; k < 3; k++)
			v[L->trans_rate + k] += (float)dvel[k];
		v[L->trans + 0] += (float)(c * dpos[0] + s * dpos[2]);
		v[L->trans + 1] += (float)dpos[1];
		v[L->trans + 2] += (float)(-s * dpos[0] + c * dpos[2]);
	} else {
		for (k = 0; k < 3; k++) {
			v[L->pos + 3 * p->j + k] += (float)dpos[k];
			v[L->vel + 3 * p->j + k] += (float)dvel[k];
		}
	}
}

void
push_describe(const push *p, char *buf, size_t len)
{
	snprintf(buf, len, "%s %g %s along %c%c on %s at %g s after the seed",
	    p->type == PUSH_OFFSET ? "offset" : "impulse", p->size,
	    p->type == PUSH_OFFSET ? "mm" : "mm/s", p->sign < 0 ? '-' : '+',
	    'x' + p->axis, p->joint != NULL ? p->joint : "root", p->at_s);
}
