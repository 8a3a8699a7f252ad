/* SPDX-License-Identifier: MIT */
/*
 * shared-rules-check.c - unit tests of the rules several tools share:
 * libksk's NiTE joint table, tools/lib/joints.c (joint roles) and
 * tools/lib/posemeta.c (pose metadata).  Prints TAP.
 */
#include <config.h>

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "ksk.h"
#include "joints.h"
#include "posemeta.h"
#include "tap.h"

/* One TAP line per check (tap.h); DESC is printed as it is. */
static void
check(int cond, const char *desc)
{
	verdict(cond, "%s", desc);
}

static void
nite_table(void)
{
	check(strcmp(ksk_nite_joint_name(KSK_J_HEAD), "head") == 0, "NiTE joint 0 is head");
	check(strcmp(ksk_nite_joint_name(KSK_J_R_FOOT), "r_foot") == 0, "NiTE joint 14 is r_foot");
	check(ksk_nite_joint_name(-1) == NULL && ksk_nite_joint_name(KSK_NITE_JOINTS) == NULL,
	    "NiTE joint names out of range are NULL");
	check(ksk_nite_joint_parent(KSK_J_TORSO) == -1 &&
	    ksk_nite_joint_parent(KSK_J_L_FOOT) == KSK_J_L_KNEE &&
	    ksk_nite_joint_parent(99) == -1, "NiTE parents: torso root, l_foot on l_knee");
}

static void
roles(void)
{
	static const char *const names[] = { "pelvis", "torso", "r_foot", "l_foot", "l_hip" };
	static const int parents[] = { -1, 0, 0, 0, 0 };
	ksk_header *h = ksk_header_new(KSK_KIND_SKELETON);
	joint_roles r;

	ksk_header_set_nite_joints(h);
	joint_roles_find(&r, h);
	check(r.nite && r.j[KSK_J_TORSO] == KSK_J_TORSO && r.j[KSK_J_R_FOOT] == KSK_J_R_FOOT,
	    "NiTE joint set: every role at its own index, nite set");
	check(joint_roles_missing(&r, JOINT_ROLES_ALL) == NULL, "NiTE joint set lacks no role");
	ksk_header_set_joints(h, 5, names, parents);
	joint_roles_find(&r, h);
	check(!r.nite && r.j[KSK_J_TORSO] == 1 && r.j[KSK_J_L_FOOT] == 3 &&
	    r.j[KSK_J_R_FOOT] == 2 && r.j[KSK_J_HEAD] == -1,
	    "other joint set: roles found by name, absent ones -1");
	check(joint_roles_side(&r, KSK_J_L_FOOT, JOINT_LEFT) == 3 &&
	    joint_roles_side(&r, KSK_J_L_FOOT, JOINT_RIGHT) == 2, "joint_roles_side picks the side");
	check(joint_roles_missing(&r, JOINT_ROLES_FEET) == NULL, "feet present");
	check(joint_roles_missing(&r, JOINT_ROLES_BODY) != NULL &&
	    strcmp(joint_roles_missing(&r, JOINT_ROLES_BODY), "l_shoulder") == 0,
	    "body roles: the first missing one (KSK_J_* order) is named");
	ksk_header_free(h);
	joint_roles_from_names(&r, 5, names);
	check(!r.nite && r.j[KSK_J_TORSO] == 1 && r.j[KSK_J_L_HIP] == 4 &&
	    r.j[KSK_J_R_HIP] == -1, "roles from names alone: as from a header of those names");
	{
		const char *nite[KSK_NITE_JOINTS];
		int k;

		for (k = 0; k < KSK_NITE_JOINTS; k++)
			nite[k] = ksk_nite_joint_name(k);
		joint_roles_from_names(&r, KSK_NITE_JOINTS, nite);
		check(r.nite && r.j[KSK_J_HEAD] == 0 && r.j[KSK_J_R_FOOT] == 14,
		    "NiTE's names in NiTE's order: nite, without parents");
		nite[0] = "neck";
		joint_roles_from_names(&r, KSK_NITE_JOINTS, nite);
		check(!r.nite && r.j[KSK_J_NECK] == 0 && r.j[KSK_J_HEAD] == -1,
		    "a repeated name: the first joint takes the role");
	}
}

static void
poses(void)
{
	ksk_header *h = ksk_header_new(KSK_KIND_SKELETON);
	quat q = { 0.5, 0.5, -0.5, 0.5 }, gq;
	vec3 t = { -300, 1100.25, 0 }, gt;
	char buf[POSE_META_LEN];

	pose_meta_format(buf, sizeof buf, q, t);
	check(strcmp(buf, "0.5 0.5 -0.5 0.5 -300.000000 1100.250000 0.000000") == 0,
	    "pose text: %.9g quaternion, %.6f translation");
	check(pose_meta_parse(buf, &gq, &gt) == 0 && gq.w == 0.5 && gq.y == -0.5 &&
	    gt.x == -300 && gt.y == 1100.25, "pose text parses back exactly");
	check(pose_meta_parse("1 0 0 0 1 2", &gq, &gt) < 0, "six numbers are not a pose");
	check(pose_meta_parse("1 0 0 0 1 2 3 4", &gq, &gt) < 0, "eight numbers are not a pose");
	check(pose_meta_parse("2 0 0 0 1 2 3", &gq, &gt) < 0, "a quaternion of norm 2 is not a pose");
	check(pose_meta_parse("1 0 0 0 nan 2 3", &gq, &gt) < 0, "a NaN is not a pose");
	check(pose_meta_parse("1.0000001 0 0 0 1 2 3 ", &gq, &gt) == 0 && gq.w == 1,
	    "a quaternion off by 1e-7 is normalised; trailing blank allowed");

	check(pose_meta_sensor_of(h) == -1, "no sensor keys: sensor unknown");
	pose_meta_set(h, "sensor.3.pose", q, t);
	check(pose_meta_sensor_of(h) == 3, "the only sensor.N.pose names the sensor");
	pose_meta_sensor_key(buf, sizeof buf, 12);
	check(strcmp(buf, "sensor.12.pose") == 0, "sensor key text");
	pose_meta_set(h, buf, q, t);
	check(pose_meta_sensor_of(h) == -1, "two sensor.N.pose keys: sensor unknown");
	ksk_header_set_meta(h, "kcap.sensor", "1");
	check(pose_meta_sensor_of(h) == 1, "kcap.sensor wins over pose keys");
	check(pose_meta_get(h, "sensor.12.pose", &gq, &gt) == 1 && gt.y == 1100.25,
	    "pose_meta_get finds a pose");
	check(pose_meta_get(h, "floor.pose", &gq, &gt) == 0, "pose_meta_get: absent key is 0");
	ksk_header_set_meta(h, "floor.pose", "up");
	check(pose_meta_get(h, "floor.pose", &gq, &gt) == -1, "pose_meta_get: not a pose is -1");
	check(meta_set_num(h, "align.pairs", "%.0f", 42.4) == KSK_OK &&
	    strcmp(ksk_header_get_meta(h, "align.pairs"), "42") == 0, "meta_set_num prints with FMT");
	ksk_header_free(h);
}

int
main(void)
{
	nite_table();
	roles();
	poses();
	printf("1..%d\n", tap_count);
	return tap_failed;
}
