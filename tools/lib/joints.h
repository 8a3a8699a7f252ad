/* SPDX-License-Identifier: MIT */
/*
 * joints.h - the roles of a joint set's joints (torso, shoulders, hips,
 * feet ...), resolved once per header.
 *
 * A stream may carry any joint set (ksk.h); the tools that need to know
 * which joint is the left foot or the torso find it by its NiTE name
 * (ksk_nite_joint_name()).  They do so here, once, instead of each tool
 * looking up its own list of names: joint_roles_find() maps every NiTE
 * role to the index of the joint of that name in the header, or -1.
 *
 *	joint_roles jr;
 *	const char *miss;
 *
 *	joint_roles_find(&jr, h);
 *	if ((miss = joint_roles_missing(&jr, JOINT_ROLES_FEET)) != NULL)
 *		fail("no joint '%s'", miss);
 *	foot = jr.j[KSK_J_L_FOOT];
 */
#ifndef KSKEL_JOINTS_H
#define KSKEL_JOINTS_H

#include "ksk.h"

typedef struct joint_roles {
	int j[KSK_NITE_JOINTS];	/* KSK_J_* -> joint index, or -1 */
	int nite;		/* the joint set is NiTE's, in NiTE's order */
} joint_roles;

/* Sides, for the paired roles: ROLE[JOINT_LEFT] etc. */
enum { JOINT_LEFT, JOINT_RIGHT };

/* The bit of role KSK_J_* J, for joint_roles_missing()'s NEED. */
#define JOINT_ROLE(j) (1u << (j))
#define JOINT_ROLES_FEET (JOINT_ROLE(KSK_J_L_FOOT) | JOINT_ROLE(KSK_J_R_FOOT))
#define JOINT_ROLES_HIPS (JOINT_ROLE(KSK_J_L_HIP) | JOINT_ROLE(KSK_J_R_HIP))
#define JOINT_ROLES_SHOULDERS (JOINT_ROLE(KSK_J_L_SHOULDER) | JOINT_ROLE(KSK_J_R_SHOULDER))
/* What a body frame needs: the root and the two pairs that give its
 * facing (featmap's layout, the metrics' root-relative poses). */
#define JOINT_ROLES_BODY (JOINT_ROLE(KSK_J_TORSO) | JOINT_ROLES_HIPS | JOINT_ROLES_SHOULDERS)
#define JOINT_ROLES_ALL ((1u << KSK_NITE_JOINTS) - 1)

/* Fills R from H's joint set.  A header whose joint set has two joints of
 * one name maps the role to the first. */
void joint_roles_find(joint_roles *r, const ksk_header *h);
/* The NiTE name of the first role (in KSK_J_* order) set in NEED that R
 * lacks, or NULL when R has them all. */
const char *joint_roles_missing(const joint_roles *r, unsigned need);
/* The joint of role KSK_J_L_* L on SIDE (JOINT_LEFT or JOINT_RIGHT):
 * joint_roles_side(r, KSK_J_L_FOOT, JOINT_RIGHT) is the right foot.  The
 * KSK_J_* enum lists every pair left first. */
int joint_roles_side(const joint_roles *r, int l, int side);

#endif
