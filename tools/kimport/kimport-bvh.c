/* SPDX-License-Identifier: MIT */
/* kimport-bvh.c - BVH to NiTE joints by forward kinematics */
#include <config.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "bvh.h"
#include "kimport.h"

/*
 * Built-in names, normalized (lower-case alphanumerics, namespace dropped),
 * first match wins: NiTE's own names (what kexport writes), then the CMU
 * (cgspeed), Bandai-Namco, Mixamo/PFNN and MotionBuilder-style names.
 * Where a rig calls its clavicle "LeftShoulder" (Mixamo), its upper arm
 * has a name of its own that comes first.
 */
static const char *const bvh_alias[KSK_NITE_JOINTS][10] = {
	[KSK_J_HEAD] = { "head", NULL },
	[KSK_J_NECK] = { "neck", "lowerneck", "neck1", NULL },
	[KSK_J_L_SHOULDER] = { "lshoulder", "leftarm", "upperarml", "leftupperarm",
		"lupperarm", "leftshoulder", "shoulderl", NULL },
	[KSK_J_R_SHOULDER] = { "rshoulder", "rightarm", "upperarmr", "rightupperarm",
		"rupperarm", "rightshoulder", "shoulderr", NULL },
	[KSK_J_L_ELBOW] = { "lelbow", "leftforearm", "lowerarml", "leftlowerarm",
		"leftelbow", "elbowl", NULL },
	[KSK_J_R_ELBOW] = { "relbow", "rightforearm", "lowerarmr", "rightlowerarm",
		"rightelbow", "elbowr", NULL },
	[KSK_J_L_HAND] = { "lhand", "lefthand", "handl", "leftwrist", "wristl", NULL },
	[KSK_J_R_HAND] = { "rhand", "righthand", "handr", "rightwrist", "wristr", NULL },
	[KSK_J_TORSO] = { "torso", "spine", "ab", "chest", "spine1", NULL },
	[KSK_J_L_HIP] = { "lhip", "leftupleg", "upperlegl", "leftupperleg", "lefthip",
		"leftthigh", "hipl", NULL },
	[KSK_J_R_HIP] = { "rhip", "rightupleg", "upperlegr", "rightupperleg", "righthip",
		"rightthigh", "hipr", NULL },
	[KSK_J_L_KNEE] = { "lknee", "leftleg", "lowerlegl", "leftlowerleg", "leftknee",
		"leftshin", "kneel", NULL },
	[KSK_J_R_KNEE] = { "rknee", "rightleg", "lowerlegr", "rightlowerleg", "rightknee",
		"rightshin", "kneer", NULL },
	[KSK_J_L_FOOT] = { "lfoot", "leftfoot", "footl", "leftankle", "anklel", NULL },
	[KSK_J_R_FOOT] = { "rfoot", "rightfoot", "footr", "rightankle", "ankler", NULL },
};

/* Whether NAME is one of the first N joint names of M. */
static int
name_taken(const kimp_motion *m, int n, const char *name)
{
	int i;

	for (i = 0; i < n; i++)
		if (strcmp(m->jname[i], name) == 0)
			return 1;
	return 0;
}

/*
 * --all-joints: the hierarchy's joints as the stream's, then its end
 * sites (named after their joint: "Head_End", "Head_End2" for a second
 * one), and room for their positions in every frame.  The end sites are
 * kept because a leaf joint's rotation shows only in them: without them
 * kexport could not put them back.
 */
static int
all_joints_init(kimp_motion *m, const bvh *b)
{
	int n = b->njoints + b->nsites, i;

	if (n > KSK_MAX_JOINTS)
		return kimp_fail(m, 0, "%d joints and end sites in the hierarchy, more than %d for "
		    "--all-joints", n, KSK_MAX_JOINTS);
	m->jname = calloc((size_t)n, sizeof *m->jname);
	m->jparent = calloc((size_t)n, sizeof *m->jparent);
	m->jbvh = calloc((size_t)n, sizeof *m->jbvh);
	m->all = calloc((size_t)(b->nframes > 0 ? b->nframes : 1) * (size_t)n, sizeof *m->all);
	if (m->jname == NULL || m->jparent == NULL || m->jbvh == NULL || m->all == NULL)
		return kimp_fail(m, 0, "out of memory");
	for (i = 0; i < b->njoints; i++) {
		if (strlen(b->j[i].name) > KSK_MAX_NAME)
			return kimp_fail(m, b->j[i].line, "joint name longer than %d bytes", KSK_MAX_NAME);
		strcpy(m->jname[i], b->j[i].name);
		m->jparent[i] = b->j[i].parent;
	}
	for (i = 0; i < b->nsites; i++) {
		int self = b->njoints + i, k;

		for (k = 1;; k++) {
			char suffix[16];
			int keep;

			snprintf(suffix, sizeof suffix, k == 1 ? "_End" : "_End%d", k);
			keep = KSK_MAX_NAME - (int)strlen(suffix);
			snprintf(m->jname[self], sizeof m->jname[self], "%.*s%s", keep,
			    b->j[b->site[i].parent].name, suffix);
			if (!name_taken(m, self, m->jname[self]))
				break;
		}
		m->jparent[self] = b->site[i].parent;
	}
	m->nj = n;
	return 0;
}

/* Each stream joint's metadata value (bvh.joint.N): its OFFSET in mm
 * (M's unit applied) and channels, for kexport's BVH of the stream. */
static void
all_joints_meta(kimp_motion *m, const bvh *b)
{
	int i, c;

	for (i = 0; i < m->nj; i++) {
		char *v = m->jbvh[i];
		size_t n = sizeof m->jbvh[i], len;
		const double *off = i < b->njoints ? b->j[i].offset : b->site[i - b->njoints].offset;

		snprintf(v, n, "%s %.9g %.9g %.9g", i < b->njoints ? "JOINT" : "End",
		    off[0] * m->unit + 0.0, off[1] * m->unit + 0.0, off[2] * m->unit + 0.0);
		for (c = 0; i < b->njoints && c < b->j[i].nch; c++) {
			len = strlen(v);
			snprintf(v + len, n - len, " %s", bvh_channel_name(b->j[i].ch[c]));
		}
	}
}

/* Frame F's positions of every joint and end site (POS and ROT, from
 * bvh_pose) into m->all. */
static int
all_joints_frame(kimp_motion *m, const bvh *b, long f, double (*pos)[3], double (*rot)[3][3])
{
	int i, k;

	for (i = 0; i < m->nj; i++) {
		double p[3];

		if (i < b->njoints)
			memcpy(p, pos[i], sizeof p);
		else
			bvh_site_pos(b, i - b->njoints, (const double (*)[3])pos,
			    (const double (*)[3][3])rot, p);
		for (k = 0; k < 3; k++) {
			double v = p[k] * m->unit;

			if (!(fabs(v) < 1e9))
				return kimp_fail(m, 0, "frame %ld: joint '%s' is out of range", f,
				    m->jname[i]);
			m->all[(size_t)f * (size_t)m->nj + (size_t)i][k] = (float)v;
		}
	}
	return 0;
}

int
kimp_parse_bvh(kimp_motion *m, const char *data, size_t len, const kimp_opts *o)
{
	double (*pos)[3] = NULL, (*rot)[3][3] = NULL, lo[3], hi[3], extent = 0;
	static const double units[] = { 1000, 56.44444444444444, 25.4, 10, 1 };
	int map[KSK_NITE_JOINTS], i, k, rc = -1;
	kimp_track *t;
	bvh b;
	long f;

	bvh_init(&b);
	m->space = KSK_SPACE_WORLD;
	if (bvh_parse(&b, data, len) < 0) {
		kimp_fail(m, b.err_line, "%s", b.err);
		goto out;
	}
	if (o != NULL && o->all_joints) {
		if (all_joints_init(m, &b) < 0)
			goto out;
	}
	for (i = 0; i < KSK_NITE_JOINTS && (o == NULL || !o->all_joints); i++) {
		char want[KSK_MAX_NAME + 1];

		map[i] = -1;
		if (o != NULL && o->map.name[i][0] != '\0') {
			kimp_normalize(o->map.name[i], strlen(o->map.name[i]), want, sizeof want);
			map[i] = bvh_find(&b, want);
			if (map[i] < 0) {
				kimp_fail(m, 0, "no joint '%s' (mapped to '%s') in the hierarchy",
				    o->map.name[i], ksk_nite_joint_name(i));
				goto out;
			}
			continue;
		}
		for (k = 0; bvh_alias[i][k] != NULL && map[i] < 0; k++)
			map[i] = bvh_find(&b, bvh_alias[i][k]);
		if (map[i] < 0) {
			kimp_fail(m, 0, "no joint for '%s' in the hierarchy; use --joint %s=NAME",
			    ksk_nite_joint_name(i), ksk_nite_joint_name(i));
			goto out;
		}
	}
	if (b.declared != b.nframes)
		kimp_warn(m, b.frames_line, "'Frames:' says %ld, the data has %ld; using the data",
		    b.declared, b.nframes);
	pos = malloc((size_t)b.njoints * sizeof *pos);
	rot = malloc((size_t)b.njoints * sizeof *rot);
	t = kimp_track_get(m, 0);
	if (pos == NULL || rot == NULL || t == NULL) {
		kimp_fail(m, 0, "out of memory");
		goto out;
	}
	m->rate = o != NULL && o->rate > 0 ? o->rate : 1.0 / b.frame_time;
	m->nsrc = b.nframes;
	m->unit = o != NULL ? o->unit : 0;
	if (m->unit <= 0 && b.nframes > 0) {
		bvh_pose(&b, 0, pos, rot);
		for (k = 0; k < 3; k++)
			lo[k] = hi[k] = pos[0][k];
		for (i = 1; i < b.njoints; i++)
			for (k = 0; k < 3; k++) {
				lo[k] = fmin(lo[k], pos[i][k]);
				hi[k] = fmax(hi[k], pos[i][k]);
			}
		for (k = 0; k < 3; k++)
			extent = fmax(extent, hi[k] - lo[k]);
		m->unit = kimp_guess_unit(extent, units, 5);
	} else if (m->unit <= 0) {
		m->unit = 10;
	}
	if (m->nj > 0)
		all_joints_meta(m, &b);
	for (f = 0; f < b.nframes; f++) {
		kimp_frame *fr = kimp_frame_add(m, t);

		if (fr == NULL)
			goto out;
		bvh_pose(&b, f, pos, rot);
		fr->src = f;
		fr->time_us = llround(f * b.frame_time * 1e6);
		if (m->nj > 0) {
			if (all_joints_frame(m, &b, f, pos, rot) < 0)
				goto out;
			continue;
		}
		for (i = 0; i < KSK_NITE_JOINTS; i++) {
			for (k = 0; k < 3; k++) {
				double v = pos[map[i]][k] * m->unit;

				if (!(fabs(v) < 1e9)) {
					kimp_fail(m, 0, "frame %ld: joint '%s' is out of range", f,
					    b.j[map[i]].name);
					goto out;
				}
				fr->joint[i][k] = (float)v;
			}
			fr->conf[i] = 1;
		}
	}
	rc = 0;
out:
	free(pos);
	free(rot);
	bvh_free(&b);
	return rc;
}
