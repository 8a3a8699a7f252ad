/* SPDX-License-Identifier: MIT */
/*
 * shared-rules-check.c - unit tests of the rules several tools share:
 * libksk's NiTE joint table, tools/lib/joints.c (joint roles) and
 * tools/lib/posemeta.c (pose metadata) and the frame times of the
 * contact classifier's speeds (tools/lib/contact.c).  Prints TAP.
 */
#include <config.h>

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "ksk.h"
#include "contact.h"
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

/* A foot that moves 1 mm/ms along x, seen at the source frames INDEX
 * (SRC_HZ) of a stream at RATE: the classifier's speed of the foot at
 * every frame, which must be 1 whatever the frames' numbers say.  The
 * largest error, or -1 when the features could not be made. */
static double
foot_speed_error(const int64_t *index, long n, double src_hz, double rate)
{
	enum { NJ = 5 };
	static float pose[200 * NJ * 3];
	static uint32_t seg[200];
	cn_joints j = { 0, { 1, 2 }, { 3, 4 } };
	cn_motion m = { n, NJ, pose, index, seg, rate };
	cn_data d;
	double worst = 0;
	long k, bad;
	int q;

	for (k = 0; k < n; k++)
		for (q = 0; q < NJ; q++) {
			float *p = pose + ((size_t)k * NJ + (size_t)q) * 3;

			p[0] = q == 1 ? (float)((double)index[k] * 1000 / src_hz) : 0;
			p[1] = q == 0 ? 900 : q >= 3 ? 450 : 80;
			p[2] = 0;
		}
	if (cn_data_make(&d, &m, &j, cn_stride(rate, 1000 / rate), &bad) != 0)
		return -1;
	for (k = 0; k < n; k++) {
		double e = fabs(d.x[(size_t)k * CN_NFEAT + 1] - 1);

		if (e > worst)
			worst = e;
	}
	cn_data_free(&d);
	return worst;
}

static void
contact_clock(void)
{
	int64_t idx[200];
	long k, n;
	double e;

	for (k = 0; k < 100; k++)
		idx[k] = k;
	e = foot_speed_error(idx, 100, 30, 30);
	check(e >= 0 && e < 1e-4, "contact speeds: consecutive 30 Hz frames");
	for (k = 0; k < 50; k++)
		idx[k] = 6 * k;
	e = foot_speed_error(idx, 50, 30, 5);
	check(e >= 0 && e < 1e-4, "contact speeds: every 6th frame of 30 Hz at 5 Hz, the source's numbers kept");
	/* what ksync -r 7 picks from 30 Hz: steps of 4 and 5 */
	for (k = 0; k < 70; k++)
		idx[k] = (int64_t)floor(k * 30.0 / 7 + 0.5);
	e = foot_speed_error(idx, 70, 30, 7);
	check(e >= 0 && e < 2e-3, "contact speeds: 30 Hz frames picked at 7 Hz (steps of 4 and 5)");
	/* a dropped frame: two periods, within the 1 % of one gap in 98 */
	for (k = n = 0; k < 100; k++)
		if (k != 50)
			idx[n++] = k;
	e = foot_speed_error(idx, n, 30, 30);
	check(e >= 0 && e < 0.011, "contact speeds: a dropped 30 Hz frame counts as two periods");
}

int
main(void)
{
	nite_table();
	roles();
	poses();
	contact_clock();
	printf("1..%d\n", tap_count);
	return tap_failed;
}
