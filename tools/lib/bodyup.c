/* SPDX-License-Identifier: MIT */
/* bodyup.c - the torso axis of a take (see bodyup.h) */
#include <config.h>

#include <math.h>

#include "bodyup.h"

int
bodyup_find(const ksk_header *h, bodyup_joints *bj)
{
	bj->neck = ksk_header_find_joint(h, "neck");
	bj->l_hip = ksk_header_find_joint(h, "l_hip");
	bj->r_hip = ksk_header_find_joint(h, "r_hip");
	return bj->neck < 0 || bj->l_hip < 0 || bj->r_hip < 0 ? -1 : 0;
}

int
bodyup_axis(const bodyup_joints *bj, const float *pos, vec3 *u)
{
	const float *n = pos + 3 * bj->neck, *l = pos + 3 * bj->l_hip, *r = pos + 3 * bj->r_hip;
	vec3 a;
	int k;

	for (k = 0; k < 3; k++)
		if (!isfinite(n[k]) || !isfinite(l[k]) || !isfinite(r[k]))
			return 0;
	a = v3_sub(v3_from_f(n), v3_scale(v3_add(v3_from_f(l), v3_from_f(r)), 0.5));
	/* A torso shorter than 10 cm is a tracking failure, not a body. */
	if (!(v3_norm(a) >= 100))
		return 0;
	*u = v3_unit(a);
	return 1;
}

void
bodyup_add(bodyup *b, vec3 u)
{
	b->sum = v3_add(b->sum, u);
	b->n++;
}

int
bodyup_mean(const bodyup *b, vec3 *up, double *spread)
{
	double len = v3_norm(b->sum);

	if (!(b->n > 0) || !(len > 0))
		return 0;
	*up = v3_scale(b->sum, 1 / len);
	*spread = acos(fmin(1, len / b->n)) * 180 / M_PI;
	return 1;
}
