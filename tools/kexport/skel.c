/* SPDX-License-Identifier: MIT */
/* skel.c - BVH of a stream's own hierarchy, rotations from positions */
#include <config.h>

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "skel.h"
#include "bvh.h"
#include "geom.h"
#include "grow.h"


typedef struct sjoint {
	int end;                /* an End Site: no channels, no children */
	vec3 off;               /* mm, in the parent's frame */
	int nch, ch[6];         /* channels written, in order */
	int rot[3];             /* the rotation axes (0..2) in order */
} sjoint;

/* A joint's children that fit() fits its rotation to, which depend on
 * the hierarchy only: those away from it, their weights, the one that
 * weighs most, and whether their OFFSETs span a plane. */
typedef struct kids {
	int n, best, planar;
	int k[KSK_MAX_JOINTS];
	double w[KSK_MAX_JOINTS];
} kids;

typedef struct skel {
	int nj, root;
	int parent[KSK_MAX_JOINTS];
	int order[KSK_MAX_JOINTS];      /* parents first */
	sjoint j[KSK_MAX_JOINTS];
	kids kid[KSK_MAX_JOINTS];
} skel;

int
skel_wanted(const ksk_header *h)
{
	return ksk_header_get_meta(h, "bvh.joint.0") != NULL;
}

/* One bvh.joint.N value: "JOINT x y z CHANNELS..." or "End x y z". */
static int
parse_joint(const char *path, int n, const char *v, sjoint *j)
{
	char buf[256], *tok, *save = NULL;
	double o[3];
	int k, c, seen = 0, nrot = 0;

	if (strlen(v) >= sizeof buf) {
		tool_header_error(path, "bvh.joint.%d: value too long", n);
		return -1;
	}
	strcpy(buf, v);
	tok = strtok_r(buf, " ", &save);
	if (tok == NULL || (strcmp(tok, "JOINT") != 0 && strcmp(tok, "End") != 0)) {
		tool_header_error(path, "bvh.joint.%d: not 'JOINT x y z CHANNELS...' or 'End x y z'", n);
		return -1;
	}
	j->end = strcmp(tok, "End") == 0;
	for (k = 0; k < 3; k++) {
		tok = strtok_r(NULL, " ", &save);
		if (tok == NULL || parse_double(tok, &o[k]) < 0 || !(fabs(o[k]) < 1e9)) {
			tool_header_error(path, "bvh.joint.%d: bad offset", n);
			return -1;
		}
	}
	j->off = v3(o[0], o[1], o[2]);
	j->nch = 0;
	while ((tok = strtok_r(NULL, " ", &save)) != NULL) {
		c = bvh_channel_parse(tok);
		if (c < 0 || j->end || (seen & 1 << c)) {
			tool_header_error(path, "bvh.joint.%d: bad channel '%.20s'", n, tok);
			return -1;
		}
		seen |= 1 << c;
		j->ch[j->nch++] = c;
		if (c >= BVH_XROT)
			j->rot[nrot++] = c - BVH_XROT;
	}
	/*
	 * A rotation needs three distinct axes: a joint with fewer keeps its
	 * position channels and gets Zrotation Xrotation Yrotation.
	 */
	if (!j->end && nrot != 3) {
		static const int zxy[3] = { 2, 0, 1 };

		for (k = c = 0; k < j->nch; k++)
			if (j->ch[k] <= BVH_ZPOS)
				j->ch[c++] = j->ch[k];
		for (k = 0; k < 3; k++) {
			j->rot[k] = zxy[k];
			j->ch[c++] = BVH_XROT + zxy[k];
		}
		j->nch = c;
	}
	return 0;
}

static int
preorder(skel *s, int j, int *n, int depth, const char *path)
{
	int k;

	if (depth > KSK_MAX_JOINTS)
		return -1;      /* not reached: libksk's parents form a forest */
	s->order[(*n)++] = j;
	for (k = 0; k < s->nj; k++)
		if (s->parent[k] == j) {
			if (s->j[j].end) {
				tool_header_error(path, "bvh.joint.%d: an end site with a child", j);
				return -1;
			}
			if (preorder(s, k, n, depth + 1, path) < 0)
				return -1;
		}
	return 0;
}

/* Whether joint J has a position channel (its place is then free). */
static int
has_position(const sjoint *j)
{
	int c;

	for (c = 0; c < j->nch; c++)
		if (j->ch[c] <= BVH_ZPOS)
			return 1;
	return 0;
}

/* The children of joint J that fit() uses (see there). */
static void
find_kids(skel *s, int j)
{
	kids *kd = &s->kid[j];
	int k, q;

	kd->n = kd->best = kd->planar = 0;
	for (k = 0; k < s->nj; k++)
		if (s->parent[k] == j && v3_norm(s->j[k].off) > 1e-6) {
			kd->k[kd->n] = k;
			kd->w[kd->n] = has_position(&s->j[k]) ? 1e-6 : 1;
			if (kd->w[kd->n] > kd->w[kd->best])
				kd->best = kd->n;
			kd->n++;
		}
	for (q = 1; q < kd->n && !kd->planar; q++)
		if (v3_norm(v3_cross(v3_unit(s->j[kd->k[0]].off), v3_unit(s->j[kd->k[q]].off))) > 1e-3)
			kd->planar = 1;
}

/* The hierarchy from H's joints and metadata; -1 after a message. */
static int
skel_read(skel *s, const ksk_header *h, const char *path)
{
	int i, k, n = 0;

	s->nj = ksk_header_joints(h);
	s->root = -1;
	for (i = 0; i < s->nj; i++) {
		char key[32];
		const char *v;

		snprintf(key, sizeof key, "bvh.joint.%d", i);
		if ((v = ksk_header_get_meta(h, key)) == NULL) {
			tool_header_error(path, "no %s for joint '%s'", key, ksk_header_joint_name(h, i));
			return -1;
		}
		if (parse_joint(path, i, v, &s->j[i]) < 0)
			return -1;
		s->parent[i] = ksk_header_joint_parent(h, i);
		if (s->parent[i] < 0) {
			if (s->root >= 0 || s->j[i].end) {
				tool_header_error(path, "BVH export needs one root joint");
				return -1;
			}
			s->root = i;
		}
	}
	if (s->root < 0) {
		tool_header_error(path, "BVH export needs one root joint");
		return -1;
	}
	/* Depth first from the root, children in index order: the order in
	 * which put_joint() writes the joints, so that of a motion line. */
	if (preorder(s, s->root, &n, 0, path) < 0)
		return -1;
	/* The root gets all three positions, so the body can travel. */
	{
		sjoint *r = &s->j[s->root];
		int ch[6], c = 0;

		for (k = 0; k < 3; k++)
			ch[c++] = k;
		for (k = 0; k < r->nch; k++)
			if (r->ch[k] >= BVH_XROT)
				ch[c++] = r->ch[k];
		memcpy(r->ch, ch, sizeof ch);
		r->nch = c;
	}
	for (i = 0; i < s->nj; i++)
		find_kids(s, i);
	return 0;
}

static void
indent(FILE *fp, int depth)
{
	while (depth-- > 0)
		fputc('\t', fp);
}

static void
put_joint(FILE *fp, const skel *s, const ksk_header *h, int j, double unit, int depth)
{
	const sjoint *jt = &s->j[j];
	int c, k;

	indent(fp, depth);
	if (jt->end)
		fputs("End Site\n", fp);
	else
		fprintf(fp, "%s %s\n", depth == 0 ? "ROOT" : "JOINT", ksk_header_joint_name(h, j));
	indent(fp, depth);
	fputs("{\n", fp);
	indent(fp, depth + 1);
	fprintf(fp, "OFFSET %.6f %.6f %.6f\n", jt->off.x / unit + 0.0, jt->off.y / unit + 0.0,
	    jt->off.z / unit + 0.0);
	if (!jt->end) {
		indent(fp, depth + 1);
		fprintf(fp, "CHANNELS %d", jt->nch);
		for (c = 0; c < jt->nch; c++)
			fprintf(fp, " %s", bvh_channel_name(jt->ch[c]));
		fputc('\n', fp);
	}
	for (k = 0; k < s->nj; k++)
		if (s->parent[k] == j)
			put_joint(fp, s, h, k, unit, depth + 1);
	indent(fp, depth);
	fputs("}\n", fp);
}

/*
 * The world rotation of joint J: the one that carries its children's
 * OFFSETs onto the children seen (Horn), where they span a plane; where
 * they lie on one line (a limb bone), the parent's rotation and then the
 * shortest arc onto the bone seen, since a twist about the bone moves no
 * point; where no child is away from the joint, the parent's.  A child
 * with position channels goes wherever its channels say, so it weighs a
 * millionth of one without: it settles only what the others leave open
 * (all of it on a rig whose every joint has them, as Bandai-Namco's).
 */
static quat
fit(const skel *s, int j, const vec3 *p, quat parent)
{
	const kids *kd = &s->kid[j];
	vec3 a[KSK_MAX_JOINTS], b[KSK_MAX_JOINTS];
	int q;

	if (kd->n == 0)
		return parent;
	for (q = 0; q < kd->n; q++) {
		a[q] = v3_sub(p[kd->k[q]], p[j]);
		b[q] = s->j[kd->k[q]].off;
	}
	if (kd->planar)
		return quat_normalize(horn_rotation(kd->n, a, b, kd->w));
	return quat_swing(parent, b[kd->best], a[kd->best]);
}

void
moved_note(moved *mv, double d, int joint, size_t frame)
{
	if (mv->joint < 0 || d > mv->max) {
		mv->max = d;
		mv->joint = joint;
		mv->frame = frame;
	}
}

/* Writes frame FI; MV (when not NULL) notes how far the BVH's own
 * forward kinematics, bvh.h's, of the values as written puts each joint
 * from where the stream has it. */
static void
write_frame(FILE *fp, const skel *s, const vec3 *p, double unit, moved *mv, size_t fi)
{
	static const double eye[3][3] = { { 1, 0, 0 }, { 0, 1, 0 }, { 0, 0, 1 } };
	double rm[KSK_MAX_JOINTS][3][3], fk[KSK_MAX_JOINTS][3];
	quat w[KSK_MAX_JOINTS];
	int oi, c, first = 1;

	for (oi = 0; oi < s->nj; oi++) {
		int j = s->order[oi], par = s->parent[j];
		const sjoint *jt = &s->j[j];
		const double off[3] = { jt->off.x, jt->off.y, jt->off.z };
		double lm[3][3], e[3], t[3], vals[6], tr[3], rr[3][3];
		vec3 tv;
		int r = 0;

		if (jt->end) {
			if (mv != NULL) {
				bvh_place(fk[par], (const double (*)[3])rm[par], off, fk[j]);
				moved_note(mv, v3_dist(v3(fk[j][0], fk[j][1], fk[j][2]), p[j]), j, fi);
			}
		} else {
			w[j] = fit(s, j, p, par < 0 ? quat_identity() : w[par]);
			quat_to_matrix(quat_normalize(par < 0 ? w[j] : quat_mul(quat_conj(w[par]), w[j])),
			    lm);
			mat3_euler((const double (*)[3])lm, jt->rot, e);
			/* the joint's place in its parent's frame */
			tv = par < 0 ? p[j] : quat_rotate(quat_conj(w[par]), v3_sub(p[j], p[par]));
			t[0] = tv.x;
			t[1] = tv.y;
			t[2] = tv.z;
			for (c = 0; c < jt->nch; c++) {
				char num[64];

				if (jt->ch[c] <= BVH_ZPOS)
					snprintf(num, sizeof num, "%.6f", t[jt->ch[c]] / unit + 0.0);
				else
					snprintf(num, sizeof num, "%.6f", e[r++] + 0.0);
				fprintf(fp, first ? "%s" : " %s", num);
				first = 0;
				/* the value as a reader gets it, in mm */
				vals[c] = strtod(num, NULL) * (jt->ch[c] <= BVH_ZPOS ? unit : 1);
			}
			if (mv == NULL)
				continue;
			bvh_joint_local(jt->ch, jt->nch, vals, off, tr, rr);
			bvh_place(par < 0 ? (const double[3]){ 0, 0, 0 } : fk[par],
			    par < 0 ? eye : (const double (*)[3])rm[par], tr, fk[j]);
			mat3_mul(rm[j], par < 0 ? eye : (const double (*)[3])rm[par], (const double (*)[3])rr);
			moved_note(mv, v3_dist(v3(fk[j][0], fk[j][1], fk[j][2]), p[j]), j, fi);
		}
	}
	fputc('\n', fp);
}

int
skel_export_bvh(tool_in *in, FILE *fp, int view, double unit, size_t max_bytes, moved *mv)
{
	static skel s;	/* 50 KiB: its children tables */
	const ksk_header *h = in->h;
	float *v = NULL;
	size_t n = 0, cap = 0, per, i;
	double frame_time;
	ksk_frame f;
	int rc, j;

	if (skel_read(&s, h, in->path) < 0)
		return -1;
	per = (size_t)s.nj * 3;
	ksk_frame_init(&f, h);
	while ((rc = tool_in_next(in, &f)) == 1) {
		if (grow_frames((void **)&v, &cap, n, per * sizeof *v, max_bytes, in->path) < 0) {
			free(v);
			return -1;
		}
		memcpy(v + n * per, f.view[view].joint, per * sizeof *v);
		n++;
	}
	if (rc < 0) {
		free(v);
		return -1;
	}
	frame_time = ksk_header_rate(h) > 0 ? 1 / ksk_header_rate(h) : 1.0 / 30;
	fputs("HIERARCHY\n", fp);
	put_joint(fp, &s, h, s.root, unit, 0);
	fprintf(fp, "MOTION\nFrames: %zu\nFrame Time: %.10f\n", n, frame_time);
	for (i = 0; i < n; i++) {
		vec3 p[KSK_MAX_JOINTS];

		for (j = 0; j < s.nj; j++)
			p[j] = v3_from_f(v + i * per + (size_t)j * 3);
		write_frame(fp, &s, p, unit, mv, i);
	}
	free(v);
	return 0;
}
