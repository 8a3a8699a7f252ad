/* SPDX-License-Identifier: MIT */
/* kexport.c - export a KSK skeleton stream as BVH, CSV, TSV or a NumPy .npy array */
#include <config.h>

#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ksk.h"
#include "common.h"
#include "options.h"
#include "grow.h"
#include "stats.h"
#include "geom.h"
#include "joints.h"
#include "kexport/skel.h"

enum { T_BVH = 1, T_CSV, T_TSV, T_NPY };

/* The BVH hierarchy: NiTE's joints and bones (ksk_nite_joint_parent()),
 * parents first. */
/* --max-memory: the bytes of frames BVH and .npy export hold, since both
 * write the frame count before the frames. */
static size_t max_bytes = (size_t)1024 << 20;

static const int bvh_order[KSK_NITE_JOINTS] = {
	KSK_J_TORSO, KSK_J_NECK, KSK_J_HEAD, KSK_J_L_SHOULDER, KSK_J_L_ELBOW,
	KSK_J_L_HAND, KSK_J_R_SHOULDER, KSK_J_R_ELBOW, KSK_J_R_HAND, KSK_J_L_HIP,
	KSK_J_L_KNEE, KSK_J_L_FOOT, KSK_J_R_HIP, KSK_J_R_KNEE, KSK_J_R_FOOT
};
/* Joints whose rotation is fitted to several children (Horn), and those
 * children; the limbs' joints have one child each.  Roles as KSK_J_*:
 * has_nite() makes them the stream's joint indices too. */
static const int hub_child[2][3] = {
	{ KSK_J_NECK, KSK_J_L_HIP, KSK_J_R_HIP },
	{ KSK_J_HEAD, KSK_J_L_SHOULDER, KSK_J_R_SHOULDER }
};
static const int hub_joint[2] = { KSK_J_TORSO, KSK_J_NECK };
static const int hub_lr[2][2] = { { KSK_J_L_HIP, KSK_J_R_HIP },
	{ KSK_J_L_SHOULDER, KSK_J_R_SHOULDER } };

typedef struct pose {
	float p[KSK_NITE_JOINTS][3];
	int64_t us;
	int ok;                 /* tracked and not degenerate */
} pose;

static void
usage(FILE *fp, int status)
{
	fprintf(fp, "usage: %s [-c] [-t bvh|csv|tsv|npy] [-u UNIT] [-w VIEW] [--up AXIS]\n"
	    "       [--max-memory MIB] [-o FILE] [FILE]\n",
	    progname);
	if (status == EXIT_SUCCESS)
		fputs("Export a skeleton stream as BVH (the 15 NiTE joints, or the hierarchy that\n"
		    "kimport --all-joints keeps), CSV, TSV or .npy.\n\n"
		    "  -t, --type TYPE    bvh, csv, tsv or npy (default: from the -o extension)\n"
		    "  -u, --unit UNIT    BVH and npy length unit: mm, cm (BVH default), m (npy\n"
		    "                     default), in or mm per unit\n"
		    "      --up AXIS      npy: the up axis to write, y (default) or z\n"
		    "  -w, --view N       the view to export (default 0)\n"
		    "  -c, --conf         CSV/TSV: add a confidence column per joint\n"
		    "      --max-memory MIB  BVH, npy: refuse a take needing more (1024)\n"
		    "  -o, --output FILE  write to FILE (default: standard output)\n"
		    "  -h, --help         display this help and exit\n"
		    "  -V, --version      output version information and exit\n", fp);
	exit(status);
}

static double
median(double *v, size_t n)
{
	if (n == 0)
		return 0;
	qsort(v, n, sizeof *v, stats_cmp_double);
	return n % 2 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2;
}

static vec3
jp(const pose *p, int j)
{
	return v3_from_f(p->p[j]);
}

/* The body frame of hub H in pose P: columns right, up, forward. */
static int
hub_frame(const pose *p, int h, double m[3][3])
{
	vec3 o = jp(p, hub_joint[h]);
	vec3 up = v3_unit(v3_sub(jp(p, hub_child[h][0]), o));
	vec3 right = v3_sub(jp(p, hub_lr[h][1]), jp(p, hub_lr[h][0]));
	vec3 fwd;
	int i;

	right = v3_unit(v3_sub(right, v3_scale(up, v3_dot(right, up))));
	if (v3_norm(up) == 0 || v3_norm(right) == 0)
		return -1;
	fwd = v3_cross(right, up);
	for (i = 0; i < 3; i++) {
		m[i][0] = i == 0 ? right.x : i == 1 ? right.y : right.z;
		m[i][1] = i == 0 ? up.x : i == 1 ? up.y : up.z;
		m[i][2] = i == 0 ? fwd.x : i == 1 ? fwd.y : fwd.z;
	}
	return 0;
}

/*
 * Rest offsets (mm).  Each bone's length is its median over the usable
 * frames.  The directions from the torso to neck and hips, and from the
 * neck to head and shoulders, are the per-axis medians of those bones in
 * the hub's own body frame (right = from left to right hip or shoulder,
 * up = towards neck or head), so a rigid body is rebuilt exactly; the
 * arms continue the shoulder line (a T-pose) and the legs point down.
 * The rest pose stands on +Y, faces +Z and has its left on +X.
 */
static int
rest_offsets(const pose *ps, size_t n, vec3 off[KSK_NITE_JOINTS])
{
	double *buf = malloc((n ? n : 1) * sizeof *buf), len[KSK_NITE_JOINTS];
	int j, h, c, k;
	size_t i, m;

	if (buf == NULL)
		return -1;
	for (j = 0; j < KSK_NITE_JOINTS; j++) {
		len[j] = 0;
		if (ksk_nite_joint_parent(j) < 0)
			continue;
		for (i = m = 0; i < n; i++)
			if (ps[i].ok)
				buf[m++] = v3_dist(jp(&ps[i], j),
				    jp(&ps[i], ksk_nite_joint_parent(j)));
		len[j] = median(buf, m);
	}
	for (j = 0; j < KSK_NITE_JOINTS; j++)
		off[j] = v3(0, 0, 0);
	for (h = 0; h < 2; h++)
		for (c = 0; c < 3; c++) {
			int ch = hub_child[h][c];
			double comp[3];

			for (k = 0; k < 3; k++) {
				for (i = m = 0; i < n; i++) {
					double f[3][3];
					vec3 d;

					if (!ps[i].ok || hub_frame(&ps[i], h, f) < 0)
						continue;
					d = v3_sub(jp(&ps[i], ch), jp(&ps[i], hub_joint[h]));
					buf[m++] = f[0][k] * d.x + f[1][k] * d.y + f[2][k] * d.z;
				}
				comp[k] = median(buf, m);
			}
			/* Body right to -X, up to +Y: the rest pose faces +Z, its
			 * left on +X, as BVH rigs usually stand. */
			off[ch] = v3_scale(v3_unit(v3(-comp[0], comp[1], -comp[2])), len[ch]);
			if (v3_norm(off[ch]) == 0)
				off[ch] = v3(0, c == 0 ? len[ch] : 0, 0);
		}
	{
		vec3 ls = v3_unit(off[KSK_J_L_SHOULDER]), rs = v3_unit(off[KSK_J_R_SHOULDER]);

		if (v3_norm(ls) == 0)
			ls = v3(-1, 0, 0);
		if (v3_norm(rs) == 0)
			rs = v3(1, 0, 0);
		off[KSK_J_L_ELBOW] = v3_scale(ls, len[KSK_J_L_ELBOW]);
		off[KSK_J_L_HAND] = v3_scale(ls, len[KSK_J_L_HAND]);
		off[KSK_J_R_ELBOW] = v3_scale(rs, len[KSK_J_R_ELBOW]);
		off[KSK_J_R_HAND] = v3_scale(rs, len[KSK_J_R_HAND]);
	}
	off[KSK_J_L_KNEE] = v3(0, -len[KSK_J_L_KNEE], 0);
	off[KSK_J_L_FOOT] = v3(0, -len[KSK_J_L_FOOT], 0);
	off[KSK_J_R_KNEE] = v3(0, -len[KSK_J_R_KNEE], 0);
	off[KSK_J_R_FOOT] = v3(0, -len[KSK_J_R_FOOT], 0);
	free(buf);
	return 0;
}

/* Z X Y Euler angles (degrees) of R = Rz(a) Rx(b) Ry(c). */
static void
euler_zxy(quat q, double out[3])
{
	static const int zxy[3] = { 2, 0, 1 };
	double m[3][3];

	quat_to_matrix(q, m);
	mat3_euler(m, zxy, out);
}

static void
solve(const pose *p, const vec3 off[KSK_NITE_JOINTS], quat world[KSK_NITE_JOINTS], quat prev_root,
    quat prev_neck)
{
	int h, c, j;

	for (j = 0; j < KSK_NITE_JOINTS; j++)
		world[j] = quat_identity();
	for (h = 0; h < 2; h++) {
		vec3 a[3], b[3];
		int good = 1;

		for (c = 0; c < 3; c++) {
			a[c] = v3_sub(jp(p, hub_child[h][c]), jp(p, hub_joint[h]));
			b[c] = off[hub_child[h][c]];
			if (v3_norm(a[c]) < 1e-9)
				good = 0;
		}
		world[hub_joint[h]] = good ? quat_normalize(horn_rotation(3, a, b, NULL))
		    : h == 0 ? prev_root : prev_neck;
	}
	world[KSK_J_HEAD] = world[KSK_J_NECK];
	for (j = 0; j < KSK_NITE_JOINTS; j++) {
		int ch = -1, k;

		/* The limb joints, parents first: shoulder, elbow, hip, knee. */
		if (j != KSK_J_L_SHOULDER && j != KSK_J_R_SHOULDER && j != KSK_J_L_HIP &&
		    j != KSK_J_R_HIP)
			continue;
		for (k = 0; k < 2; k++) {
			int jj = k == 0 ? j : ch;

			for (ch = 0; ch < KSK_NITE_JOINTS && ksk_nite_joint_parent(ch) != jj; ch++)
				;
			world[jj] = quat_swing(world[ksk_nite_joint_parent(jj)], off[ch],
			    v3_sub(jp(p, ch), jp(p, jj)));
			world[ch] = world[jj];  /* the leaf below: no rotation of its own */
		}
	}
}

/* Nonzero when H's joints are the 15 NiTE joints by name, in NiTE's order
 * (whatever their parents: the BVH has NiTE's bones), so that each role
 * KSK_J_* is the joint of that index. */
static int
has_nite(const ksk_header *h)
{
	joint_roles r;
	int k;

	if (ksk_header_joints(h) != KSK_NITE_JOINTS)
		return 0;
	joint_roles_find(&r, h);
	for (k = 0; k < KSK_NITE_JOINTS; k++)
		if (r.j[k] != k)
			return 0;
	return 1;
}

static void
put_joint(FILE *fp, int j, const vec3 off[], double unit, int depth)
{
	int c, d, kids = 0;

	for (d = 0; d < depth; d++)
		fputc('\t', fp);
	fprintf(fp, "%s %s\n", depth == 0 ? "ROOT" : "JOINT", ksk_nite_joint_name(j));
	for (d = 0; d < depth; d++)
		fputc('\t', fp);
	fputs("{\n", fp);
	for (d = 0; d <= depth; d++)
		fputc('\t', fp);
	fprintf(fp, "OFFSET %.6f %.6f %.6f\n", off[j].x / unit + 0.0, off[j].y / unit + 0.0,
	    off[j].z / unit + 0.0);
	for (d = 0; d <= depth; d++)
		fputc('\t', fp);
	if (depth == 0)
		fputs("CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n", fp);
	else
		fputs("CHANNELS 3 Zrotation Xrotation Yrotation\n", fp);
	for (c = 0; c < KSK_NITE_JOINTS; c++)
		if (ksk_nite_joint_parent(bvh_order[c]) == j) {
			put_joint(fp, bvh_order[c], off, unit, depth + 1);
			kids++;
		}
	if (kids == 0) {
		/* End Site: a quarter of the last bone further on. */
		vec3 e = v3_scale(off[j], 0.25 / unit);

		for (d = 0; d <= depth; d++)
			fputc('\t', fp);
		fputs("End Site\n", fp);
		for (d = 0; d <= depth; d++)
			fputc('\t', fp);
		fputs("{\n", fp);
		for (d = 0; d <= depth + 1; d++)
			fputc('\t', fp);
		fprintf(fp, "OFFSET %.6f %.6f %.6f\n", e.x + 0.0, e.y + 0.0, e.z + 0.0);
		for (d = 0; d <= depth; d++)
			fputc('\t', fp);
		fputs("}\n", fp);
	}
	for (d = 0; d < depth; d++)
		fputc('\t', fp);
	fputs("}\n", fp);
}

static int
cmp_i64(const void *a, const void *b)
{
	int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;

	return (x > y) - (x < y);
}

/*
 * How far the 15-joint BVH moves a joint.  Its skeleton has fixed bone
 * lengths and rigid hubs (torso to neck and hips, neck to head and
 * shoulders), so a source whose spine bends or whose clavicles move (a
 * mocap rig imported by kimport) does not come back where it was: the
 * largest distance between a joint of the input and the same joint of the
 * BVH's forward kinematics is reported, so that the change is not silent.
 */
static void
moved_add(moved *mv, const pose *p, size_t frame, const vec3 off[KSK_NITE_JOINTS],
    const quat world[KSK_NITE_JOINTS])
{
	vec3 at[KSK_NITE_JOINTS];
	int k;

	if (!p->ok)
		return;
	for (k = 0; k < KSK_NITE_JOINTS; k++) {
		int j = bvh_order[k], par = ksk_nite_joint_parent(j);

		at[j] = par < 0 ? jp(p, j) : v3_add(at[par], quat_rotate(world[par], off[j]));
		moved_note(mv, v3_dist(at[j], jp(p, j)), j, frame);
	}
}

/*
 * Whether to report it: for a stream kimport read from a BVH file, whose
 * user expects the BVH back (import.format bvh).  Other streams (sensor
 * takes, the simulator's) never had a rigid skeleton, and kexport(1) says
 * that theirs comes back with median bones.
 */
static int
moved_wanted(const ksk_header *h)
{
	const char *f = ksk_header_get_meta(h, "import.format");

	return f != NULL && strcmp(f, "bvh") == 0;
}

/* A warning when the BVH of a stream with header H moved a joint by 1 mm
 * or more: the 15-joint BVH, or the stream's own hierarchy's. */
static void
moved_report(const moved *mv, const ksk_header *h, const char *path)
{
	if (mv->joint >= 0 && mv->max >= 1)
		tool_warn("%s: the %sBVH moves joints by up to %.1f mm (%s, frame %zu)",
		    tool_name(path), skel_wanted(h) ? "" : "15-joint ", mv->max,
		    ksk_header_joint_name(h, mv->joint), mv->frame);
}

/* MV NULL: no report is wanted (moved_wanted()), so no forward kinematics. */
static int
export_bvh(tool_in *in, FILE *fp, int view, double unit, moved *mv)
{
	pose *ps = NULL;
	size_t n = 0, cap = 0, i;
	vec3 off[KSK_NITE_JOINTS];
	double frame_time = 0;
	quat prev_root = quat_identity(), prev_neck = quat_identity();
	ksk_frame f;
	int rc, j, k;

	if (skel_wanted(in->h))
		return skel_export_bvh(in, fp, view, unit, max_bytes, mv);
	if (!has_nite(in->h)) {
		tool_header_error(in->path, "BVH export needs the 15 NiTE joints or a hierarchy "
		    "(kimport --all-joints)");
		return -1;
	}
	ksk_frame_init(&f, in->h);
	while ((rc = tool_in_next(in, &f)) == 1) {
		if (grow_frames((void **)&ps, &cap, n, sizeof *ps, max_bytes, in->path) < 0) {
			free(ps);
			return -1;
		}
		memcpy(ps[n].p, f.view[view].joint, sizeof ps[n].p);
		ps[n].us = f.device_us;
		ps[n].ok = f.view[view].state == KSK_STATE_TRACKED;
		for (j = 0; j < KSK_NITE_JOINTS && ps[n].ok; j++)
			for (k = 0; k < 3; k++)
				if (!isfinite(ps[n].p[j][k]))
					ps[n].ok = 0;
		n++;
	}
	if (rc < 0) {
		free(ps);
		return -1;
	}
	if (rest_offsets(ps, n, off) < 0) {
		tool_error("out of memory");
		free(ps);
		return -1;
	}
	if (ksk_header_rate(in->h) > 0) {
		frame_time = 1 / ksk_header_rate(in->h);
	} else if (n > 1) {
		int64_t *d = malloc(n * sizeof *d);
		size_t m = 0;

		if (d != NULL) {
			for (i = 1; i < n; i++)
				if (ps[i].us > ps[i - 1].us)
					d[m++] = ps[i].us - ps[i - 1].us;
			if (m > 0) {
				qsort(d, m, sizeof *d, cmp_i64);
				frame_time = d[m / 2] / 1e6;
			}
			free(d);
		}
	}
	if (!(frame_time > 0))
		frame_time = 1.0 / 30;
	fputs("HIERARCHY\n", fp);
	put_joint(fp, KSK_J_TORSO, off, unit, 0);
	fprintf(fp, "MOTION\nFrames: %zu\nFrame Time: %.10f\n", n, frame_time);
	for (i = 0; i < n; i++) {
		quat w[KSK_NITE_JOINTS];
		vec3 root = jp(&ps[i], KSK_J_TORSO);

		solve(&ps[i], off, w, prev_root, prev_neck);
		if (mv != NULL)
			moved_add(mv, &ps[i], i, off, w);
		prev_root = w[KSK_J_TORSO];
		prev_neck = w[KSK_J_NECK];
		fprintf(fp, "%.6f %.6f %.6f", root.x / unit + 0.0, root.y / unit + 0.0, root.z / unit + 0.0);
		for (k = 0; k < KSK_NITE_JOINTS; k++) {
			int jj = bvh_order[k], par = ksk_nite_joint_parent(jj);
			quat local = par < 0 ? w[jj] : quat_mul(quat_conj(w[par]), w[jj]);
			double e[3];

			euler_zxy(quat_normalize(local), e);
			fprintf(fp, " %.6f %.6f %.6f", e[0], e[1], e[2]);
		}
		fputc('\n', fp);
	}
	free(ps);
	return 0;
}

static int
export_table(tool_in *in, FILE *fp, int view, char sep, int conf)
{
	const ksk_header *h = in->h;
	int nj = ksk_header_joints(h), j, rc;
	ksk_frame f;

	fprintf(fp, "index%ctime_us%csegment%cstate", sep, sep, sep);
	for (j = 0; j < nj; j++) {
		const char *nm = ksk_header_joint_name(h, j);

		fprintf(fp, "%c%s.x%c%s.y%c%s.z", sep, nm, sep, nm, sep, nm);
		if (conf)
			fprintf(fp, "%c%s.conf", sep, nm);
	}
	fputc('\n', fp);
	ksk_frame_init(&f, h);
	while ((rc = tool_in_next(in, &f)) == 1) {
		const ksk_view *v = &f.view[view];

		fprintf(fp, "%lld%c%lld%c%lu%c%d", (long long)f.index, sep, (long long)f.device_us,
		    sep, (unsigned long)f.segment, sep, (int)v->state);
		for (j = 0; j < nj; j++) {
			fprintf(fp, "%c%.3f%c%.3f%c%.3f", sep, v->joint[j][0] + 0.0, sep,
			    v->joint[j][1] + 0.0, sep, v->joint[j][2] + 0.0);
			if (conf)
				fprintf(fp, "%c%.4f", sep, v->conf[j] + 0.0);
		}
		fputc('\n', fp);
	}
	return rc < 0 ? -1 : 0;
}

/*
 * A NumPy .npy file, version 1.0: float32, little-endian, C order, shape
 * (frames, joints, 3), the header padded with spaces to a multiple of 64
 * bytes as numpy.save does, so the file is the one np.save would write.
 * Frames whose view is not tracked are NaN (kimport skips such frames).
 * The frame count comes first, so the frames are held in memory
 * (12 bytes per joint and frame).
 */
static int
export_npy(tool_in *in, FILE *fp, int view, double unit, int up_z)
{
	const ksk_header *h = in->h;
	int nj = ksk_header_joints(h), j, k, rc;
	size_t n = 0, cap = 0, per = (size_t)nj * 3, i, hl;
	float *v = NULL;
	char head[256];
	ksk_frame f;

	ksk_frame_init(&f, h);
	while ((rc = tool_in_next(in, &f)) == 1) {
		const ksk_view *w = &f.view[view];

		if (grow_frames((void **)&v, &cap, n, per * sizeof *v, max_bytes, in->path) < 0) {
			free(v);
			return -1;
		}
		for (j = 0; j < nj; j++) {
			float *p = v + n * per + (size_t)j * 3;
			double x = w->joint[j][0] / unit, y = w->joint[j][1] / unit, z = w->joint[j][2] / unit;

			if (w->state != KSK_STATE_TRACKED) {
				p[0] = p[1] = p[2] = NAN;
				continue;
			}
			/* Y up to Z up, right-handed: (x, y, z) -> (x, -z, y). */
			p[0] = (float)x;
			p[1] = (float)(up_z ? -z : y);
			p[2] = (float)(up_z ? y : z);
		}
		n++;
	}
	if (rc < 0) {
		free(v);
		return -1;
	}
	hl = (size_t)snprintf(head, sizeof head,
	    "{'descr': '<f4', 'fortran_order': False, 'shape': (%zu, %d, 3), }", n, nj);
	fwrite("\x93NUMPY\x01\x00", 1, 8, fp);
	k = (int)(64 - (10 + hl + 1) % 64) % 64;
	fputc((int)((hl + (size_t)k + 1) & 0xff), fp);
	fputc((int)((hl + (size_t)k + 1) >> 8), fp);
	fputs(head, fp);
	fprintf(fp, "%*s\n", k, "");
	for (i = 0; i < n * per; i++) {
		uint32_t u;
		unsigned char b[4];

		memcpy(&u, &v[i], sizeof u);
		b[0] = (unsigned char)u;
		b[1] = (unsigned char)(u >> 8);
		b[2] = (unsigned char)(u >> 16);
		b[3] = (unsigned char)(u >> 24);
		fwrite(b, 1, 4, fp);
	}
	free(v);
	return 0;
}

int
main(int argc, char *argv[])
{
	static const struct option longopts[] = {
		{ "type", required_argument, NULL, 't' },
		{ "unit", required_argument, NULL, 'u' },
		{ "view", required_argument, NULL, 'w' },
		{ "conf", no_argument, NULL, 'c' },
		{ "up", required_argument, NULL, 'U' },
		{ "max-memory", required_argument, NULL, 'M' },
		TOOL_LONGOPT_OUTPUT,
		TOOL_LONGOPTS_END
	};
	const char *out = NULL, *in_path = "-";
	int c, type = 0, view = 0, conf = 0, rc, up_z = 0;
	double unit = 0;
	tool_in in;
	tool_out *o;
	moved mv = MOVED_NONE;
	int report = 0;

	tool_init(argc, argv);
	while ((c = getopt_long(argc, argv, "t:u:w:co:hV", longopts, NULL)) != -1) {
		switch (c) {
		case 't':
			if (strcmp(optarg, "bvh") == 0)
				type = T_BVH;
			else if (strcmp(optarg, "csv") == 0)
				type = T_CSV;
			else if (strcmp(optarg, "tsv") == 0)
				type = T_TSV;
			else if (strcmp(optarg, "npy") == 0)
				type = T_NPY;
			else {
				tool_error("invalid value '%s' for --type: not bvh, csv, tsv or npy", optarg);
				return EXIT_USAGE;
			}
			break;
		case 'u':
			if (strcmp(optarg, "mm") == 0)
				unit = 1;
			else if (strcmp(optarg, "cm") == 0)
				unit = 10;
			else if (strcmp(optarg, "m") == 0)
				unit = 1000;
			else if (strcmp(optarg, "in") == 0)
				unit = 25.4;
			else
				unit = opt_double("unit", optarg, 1e-6, 1e6);
			break;
		case 'w': view = (int)opt_long("view", optarg, 0, KSK_MAX_VIEWS - 1); break;
		case 'c': conf = 1; break;
		case 'M': max_bytes = (size_t)opt_long("max-memory", optarg, 1, 1L << 20) << 20; break;
		case 'U':
			if (strcmp(optarg, "y") != 0 && strcmp(optarg, "z") != 0) {
				tool_error("invalid value '%s' for --up: not y or z", optarg);
				return EXIT_USAGE;
			}
			up_z = optarg[0] == 'z';
			break;
		default: tool_std_option(c, &out, NULL, usage); break;
		}
	}
	if (tool_operand(argc, argv, &in_path) < 0)
		usage(stderr, EXIT_USAGE);
	if (type == 0 && out != NULL) {
		const char *ext = strrchr(out, '.');

		if (ext != NULL && strcmp(ext, ".bvh") == 0)
			type = T_BVH;
		else if (ext != NULL && strcmp(ext, ".csv") == 0)
			type = T_CSV;
		else if (ext != NULL && strcmp(ext, ".tsv") == 0)
			type = T_TSV;
		else if (ext != NULL && strcmp(ext, ".npy") == 0)
			type = T_NPY;
	}
	if (type == 0) {
		tool_error("no output type; use -t bvh, csv, tsv or npy");
		return EXIT_USAGE;
	}
	if (unit == 0)
		unit = type == T_NPY ? 1000 : 10;
	if (tool_in_open(&in, in_path, KSK_KIND_SKELETON) < 0)
		return EXIT_DATA;
	if (view >= ksk_header_views(in.h)) {
		tool_header_error(in_path, "no view %d (the stream has %d)", view, ksk_header_views(in.h));
		tool_in_close(&in);
		return EXIT_USAGE;
	}
	if ((o = tool_out_open(out, 0, 1)) == NULL) {
		tool_in_close(&in);
		return EXIT_DATA;
	}
	report = moved_wanted(in.h);
	if (type == T_BVH)
		rc = export_bvh(&in, tool_out_fp(o), view, unit, report ? &mv : NULL);
	else if (type == T_NPY)
		rc = export_npy(&in, tool_out_fp(o), view, unit, up_z);
	else
		rc = export_table(&in, tool_out_fp(o), view, type == T_CSV ? ',' : '\t', conf);
	if (rc < 0) {
		tool_out_discard(o);
		tool_in_close(&in);
		return EXIT_DATA;
	}
	if (tool_out_commit(o) < 0) {
		tool_in_close(&in);
		return EXIT_DATA;
	}
	if (report)	/* the header names the joint */
		moved_report(&mv, in.h, in_path);
	tool_in_close(&in);
	return EXIT_SUCCESS;
}
