/* SPDX-License-Identifier: MIT */
/* joints.c - joint roles by NiTE name (see joints.h) */
#include <config.h>

#include <string.h>

#include "joints.h"

void
joint_roles_find(joint_roles *r, const ksk_header *h)
{
	int k, n = ksk_header_joints(h);

	r->nite = n == KSK_NITE_JOINTS;
	for (k = 0; k < KSK_NITE_JOINTS; k++) {
		r->j[k] = ksk_header_find_joint(h, ksk_nite_joint_name(k));
		if (r->j[k] != k || ksk_header_joint_parent(h, k) != ksk_nite_joint_parent(k))
			r->nite = 0;
	}
}

const char *
joint_roles_missing(const joint_roles *r, unsigned need)
{
	int k;

	for (k = 0; k < KSK_NITE_JOINTS; k++)
		if ((need & JOINT_ROLE(k)) && r->j[k] < 0)
			return ksk_nite_joint_name(k);
	return NULL;
}

int
joint_roles_side(const joint_roles *r, int l, int side)
{
	return r->j[l + (side == JOINT_RIGHT)];
}
