/* SPDX-License-Identifier: MIT */
/*
 * features-check.c - checks of tools/lib/featmap.c on hand-built skeletons with
 * known answers.  Prints one line per check, "PASS what" or "FAIL what:
 * detail", for tests/kfeat.test to turn into TAP; exits 1 if any failed.
 */
#include <config.h>

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ksk.h"
#include "geom.h"
#include "featmap.h"

static int failures;

static void
check(int cond, const char *what, const char *fmt, ...)
{
	va_list ap;

	if (cond) {
		printf("PASS %s\n", what);
		return;
	}
	failures++;
	printf("FAIL %s: ", what);
	va_start(ap, fmt);
	vprintf(fmt, ap);
	va_end(ap);
	putchar('\n');
}

/* A standing body, torso at the origin, facing +Z, its left at +X. */
static const double body[KSK_NITE_JOINTS][3] = {
	{ 0, 450, 20 },		/* head */
	{ 0, 300, 0 },		/* neck */
	{ 170, 280, 0 },	/* l_shoulder */
	{ -170, 280, 0 },	/* r_shoulder */
	{ 200, 20, 40 },	/* l_elbow */
	{ -200, 20, 40 },	/* r_elbow */
	{ 220, -200, 120 },	/* l_hand */
	{ -220, -200, 120 },	/* r_hand */
	{ 0, 0, 0 },		/* torso */
	{ 100, -200, 0 },	/* l_hip */
	{ -100, -200, 0 },	/* r_hip */
	{ 110, -600, 30 },	/* l_knee */
	{ -110, -600, 30 },	/* r_knee */
	{ 110, -1000, -20 },	/* l_foot */
	{ -110, -1000, -20 }	/* r_foot */
};

/* R(a) p about +Y, as featmap.h defines it. */
static vec3
yaw_rot(double a, vec3 p)
{
	return v3(cos(a) * p.x + sin(a) * p.z, p.y, -sin(a) * p.x + cos(a) * p.z);
}

/* Frame F: BODY (each joint J offset by WIGGLE[J]) turned by YAW about +Y
 * and moved to ROOT, at time T_US in SEGMENT. */
static void
pose(ksk_frame *f, vec3 root, double yaw, const double (*wiggle)[3],
    int64_t t_us, uint32_t segment)
{
	int j;

	for (j = 0; j < KSK_NITE_JOINTS; j++) {
		vec3 p = v3(body[j][0], body[j][1], body[j][2]);

		if (wiggle != NULL && j != KSK_J_TORSO)
			p = v3_add(p, v3(wiggle[j][0], wiggle[j][1], wiggle[j][2]));
		v3_to_f(v3_add(root, yaw_rot(yaw, p)), f->view[0].joint[j]);
	}
	f->device_us = t_us;
	f->segment = segment;
}

static double
maxabs(const float *v, int n)
{
	double m = 0;
	int i;

	for (i = 0; i < n; i++)
		if (fabs(v[i]) > m)
			m = fabs(v[i]);
	return m;
}

static ksk_header *
nite_header(void)
{
	ksk_header *h = ksk_header_new(KSK_KIND_SKELETON);

	if (h == NULL || ksk_header_set_nite_joints(h) != KSK_OK ||
	    ksk_header_set_space(h, KSK_SPACE_WORLD) != KSK_OK ||
	    ksk_header_set_fields(h, KSK_F_TIME | KSK_F_LABELS) != KSK_OK ||
	    ksk_header_set_views(h, 1) != KSK_OK) {
		fprintf(stderr, "features-check: cannot build a header\n");
		exit(99);
	}
	return h;
}

static void
check_layout(const ksk_header *sk)
{
	feat_layout L, M, A;
	ksk_header *fh = ksk_header_new(KSK_KIND_FEATURE);
	const char *why = NULL;
	int r;

	r = feat_layout_init(&L, sk, FEAT_PHASE_SINCOS, NULL);
	check(r == FEAT_OK && L.nchannels == 102, "layout: 102 channels with sin/cos phase",
	    "r %d, %d channels", r, L.nchannels);
	r = feat_layout_init(&A, sk, FEAT_PHASE_ANGLE, NULL);
	check(r == FEAT_OK && A.nchannels == 101, "layout: 101 channels with the phase as an angle",
	    "r %d, %d channels", r, A.nchannels);
	check(L.pos == 0 && L.vel == 45 && L.yaw_rate == 90 && L.trans_rate == 91 &&
	    L.yaw == 94 && L.trans == 95 && L.contact == 98 && L.phase == 100,
	    "layout: part offsets 0 45 90 91 94 95 98 100",
	    "%d %d %d %d %d %d %d %d", L.pos, L.vel, L.yaw_rate, L.trans_rate,
	    L.yaw, L.trans, L.contact, L.phase);
	check(L.root == KSK_J_TORSO && L.l_shoulder == KSK_J_L_SHOULDER &&
	    L.r_hip == KSK_J_R_HIP, "layout: roles found by name", "root %d", L.root);

	/* Two groups in one header, as kaugment writes them. */
	feat_layout_add_channels(&L, fh, "in.");
	check(L.base == 0, "layout: in. group starts at 0", "base %d", L.base);
	feat_layout_add_channels(&L, fh, "");
	check(L.base == 102 && ksk_header_channels(fh) == 204,
	    "layout: clean group follows at 102", "base %d, %d channels", L.base,
	    ksk_header_channels(fh));
	check(strcmp(ksk_header_channel_name(fh, 102 + 90), "rootvel.yaw.y") == 0 &&
	    strcmp(ksk_header_channel_unit(fh, 102 + 90), "rad/ms") == 0 &&
	    strcmp(ksk_header_channel_name(fh, 45), "in.vel.head.x") == 0 &&
	    strcmp(ksk_header_channel_unit(fh, 45), "mm/ms") == 0 &&
	    strcmp(ksk_header_channel_name(fh, 102 + 97), "root.trans.z") == 0 &&
	    strcmp(ksk_header_channel_unit(fh, 102 + 97), "mm") == 0 &&
	    strcmp(ksk_header_channel_name(fh, 102 + 101), "phase.cycle.cos") == 0,
	    "layout: channel names and units", "%s", ksk_header_channel_name(fh, 192));
	r = feat_layout_from_header(&M, fh, "", &why);
	check(r == FEAT_OK && M.base == 102 && M.nchannels == 102 && M.njoints == 15 &&
	    M.root == KSK_J_TORSO && M.parent[KSK_J_HEAD] == KSK_J_NECK,
	    "layout: read back from the header (clean group, NiTE bones)",
	    "r %d (%s) base %d", r, why ? why : "", M.base);
	r = feat_layout_from_header(&M, fh, "in.", &why);
	check(r == FEAT_OK && M.base == 0, "layout: read back the in. group",
	    "r %d (%s) base %d", r, why ? why : "", M.base);
	r = feat_layout_from_header(&M, fh, "out.", &why);
	check(r == FEAT_E_LAYOUT && why != NULL && strcmp(why, "no channel 'out.pos.*'") == 0,
	    "layout: a missing group is refused", "r %d (%s)", r, why ? why : "");
	ksk_header_free(fh);
}

/* The forward map of SK's frames (sincos phase) in *L and *S, and a frame
 * *F of SK for pose() to fill. */
static void
fwd_start(const ksk_header *sk, feat_layout *L, feat_fwd *s, ksk_frame *f)
{
	feat_layout_init(L, sk, FEAT_PHASE_SINCOS, NULL);
	feat_fwd_init(s, L, sk);
	ksk_frame_init(f, sk);
}

static void
check_still(const ksk_header *sk)
{
	feat_layout L;
	feat_fwd s;
	ksk_frame f;
	float v[3][102];
	int i, j, k, ok = 1;

	fwd_start(sk, &L, &s, &f);
	for (i = 0; i < 3; i++) {
		pose(&f, v3(500, 1000, 2000), 0, NULL, 1000000 + 33333 * i, 0);
		f.contact[0] = KSK_CONTACT_YES;
		f.contact[1] = KSK_CONTACT_NO;
		f.phase = (float)(M_PI / 2);
		feat_forward(&s, &f, v[i]);
	}
	for (j = 0; j < 15; j++)
		for (k = 0; k < 3; k++)
			if (fabs(v[2][3 * j + k] - body[j][k]) > 1e-3)
				ok = 0;
	check(ok, "still: positions are the body relative to the torso", "pos.head.y %g",
	    v[2][1]);
	check(maxabs(v[2] + L.vel, 45) == 0 && v[2][L.yaw_rate] == 0 &&
	    maxabs(v[2] + L.trans_rate, 3) == 0, "still: velocities and rates are 0",
	    "max vel %g", maxabs(v[2] + L.vel, 45));
	check(v[2][L.yaw] == 0 && maxabs(v[2] + L.trans, 3) == 0,
	    "still: absolute yaw and translation are 0", "yaw %g", v[2][L.yaw]);
	check(v[2][L.contact] == 1 && v[2][L.contact + 1] == 0 &&
	    fabs(v[2][L.phase] - 1) < 1e-7 && fabs(v[2][L.phase + 1]) < 1e-7,
	    "still: contacts 1 0, phase pi/2 as sin 1 cos 0", "%g %g %g %g",
	    v[2][L.contact], v[2][L.contact + 1], v[2][L.phase], v[2][L.phase + 1]);
}

static void
check_turn(const ksk_header *sk)
{
	feat_layout L;
	feat_fwd s;
	ksk_frame f;
	float v[102];
	double w = 0.001, yaw = 0;	/* rad/ms, a left turn seen from above */
	int i, j, ok = 1;

	fwd_start(sk, &L, &s, &f);
	for (i = 0; i <= 10; i++) {
		yaw = 0.3 + w * 200.0 * i;
		pose(&f, v3(-300, 1000, 1500), yaw, NULL, 200000 * (int64_t)i, 7);
		feat_forward(&s, &f, v);
		for (j = 0; j < 45; j++)
			if (fabs(v[j] - body[j / 3][j % 3]) > 1e-3)
				ok = 0;
	}
	check(ok, "turn: positions stay the body's at every frame", "pos.l_hand.x %g", v[18]);
	check(fabs(v[L.yaw_rate] - -w) < 1e-9, "turn: yaw rate -0.001 rad/ms (left turn is negative)",
	    "%.9g", v[L.yaw_rate]);
	check(fabs(v[L.yaw] - -2.0) < 1e-6, "turn: absolute yaw -2 rad after 2 s",
	    "%.9g", v[L.yaw]);
	check(maxabs(v + L.vel, 45) < 1e-6 && maxabs(v + L.trans_rate, 3) < 1e-6 &&
	    maxabs(v + L.trans, 3) < 1e-3, "turn: no joint velocity, no translation",
	    "vel %g trans %g", maxabs(v + L.vel, 45), maxabs(v + L.trans, 3));

	/* A turn past pi: the absolute yaw wraps into (-pi, pi]. */
	feat_fwd_init(&s, &L, sk);
	for (i = 0; i <= 4; i++) {
		pose(&f, v3(0, 1000, 0), -1.0 * i, NULL, 100000 * (int64_t)i, 0);
		feat_forward(&s, &f, v);
	}
	check(fabs(v[L.yaw_rate] - 0.01) < 1e-7 && fabs(v[L.yaw] - (4.0 - 2 * M_PI)) < 1e-6,
	    "turn: right turn of 4 rad gives rate +0.01 rad/ms, yaw 4 - 2 pi",
	    "rate %.9g yaw %.9g", v[L.yaw_rate], v[L.yaw]);
}

static void
check_translation(const ksk_header *sk)
{
	feat_layout L;
	feat_fwd s;
	ksk_frame f;
	float v[102];
	int i;

	fwd_start(sk, &L, &s, &f);
	/* Facing +X (yaw pi/2), walking at (1, 0, 2) mm/ms in the world. */
	for (i = 0; i <= 5; i++) {
		double t = 40.0 * i;

		pose(&f, v3(100 + t, 1000, 200 + 2 * t), M_PI / 2, NULL,
		    40000 * (int64_t)i, 0);
		feat_forward(&s, &f, v);
	}
	check(fabs(v[L.trans_rate] - -2) < 1e-5 && fabs(v[L.trans_rate + 1]) < 1e-5 &&
	    fabs(v[L.trans_rate + 2] - 1) < 1e-5,
	    "translation: relative velocity (-2, 0, 1) mm/ms in the root frame",
	    "%g %g %g", v[L.trans_rate], v[L.trans_rate + 1], v[L.trans_rate + 2]);
	check(fabs(v[L.trans] - -400) < 1e-3 && fabs(v[L.trans + 1]) < 1e-3 &&
	    fabs(v[L.trans + 2] - 200) < 1e-3,
	    "translation: absolute (-400, 0, 200) mm in A0's frame after 200 ms",
	    "%g %g %g", v[L.trans], v[L.trans + 1], v[L.trans + 2]);
	check(fabs(v[L.yaw]) < 1e-7 && fabs(v[L.yaw_rate]) < 1e-9 &&
	    maxabs(v + L.vel, 45) < 1e-5, "translation: no yaw, no joint velocity",
	    "yaw %g", v[L.yaw]);
}

static void
check_segments(const ksk_header *sk)
{
	feat_layout L;
	feat_fwd s;
	ksk_frame f;
	float v[102];
	int r;

	fwd_start(sk, &L, &s, &f);
	pose(&f, v3(0, 1000, 0), 0, NULL, 0, 1);
	feat_forward(&s, &f, v);
	pose(&f, v3(100, 1000, 0), 0.5, NULL, 100000, 1);
	feat_forward(&s, &f, v);
	check(v[L.yaw_rate] != 0 && v[L.trans_rate] != 0, "segments: a step inside a segment moves",
	    "%g", v[L.yaw_rate]);
	/* New segment, earlier time, far away: no difference is taken. */
	pose(&f, v3(5000, 1000, 5000), 2.0, NULL, 50000, 2);
	r = feat_forward(&s, &f, v);
	check(r == FEAT_OK && v[L.yaw_rate] == 0 && maxabs(v + L.trans_rate, 3) == 0 &&
	    maxabs(v + L.vel, 45) == 0 && v[L.yaw] == 0 && maxabs(v + L.trans, 3) == 0,
	    "segments: the first frame of a segment is its A0, all rates 0",
	    "r %d rate %g", r, v[L.yaw_rate]);
	pose(&f, v3(5000, 1000, 5100), 2.0, NULL, 150000, 2);
	feat_forward(&s, &f, v);
	check(fabs(v[L.trans + 0] - 100 * sin(-2.0)) < 1e-3 &&
	    fabs(v[L.trans + 2] - 100 * cos(-2.0)) < 1e-3,
	    "segments: absolute translation from the new segment's A0",
	    "%g %g", v[L.trans], v[L.trans + 2]);
	r = feat_forward(&s, &f, v);
	check(r == FEAT_E_TIME, "segments: a repeated time inside a segment is refused", "r %d", r);
}

static void
check_errors(const ksk_header *sk)
{
	feat_layout L;
	feat_fwd s;
	ksk_frame f;
	float v[102];
	int j, r;

	fwd_start(sk, &L, &s, &f);
	pose(&f, v3(0, 1000, 0), 0, NULL, 0, 0);
	for (j = 0; j < 15; j++)
		f.view[0].joint[j][0] = 0;
	r = feat_forward(&s, &f, v);
	check(r == FEAT_E_ORIENT, "errors: a body with no width has no orientation", "r %d", r);
	pose(&f, v3(0, 1000, 0), 0, NULL, 0, 0);
	f.view[0].joint[KSK_J_L_KNEE][1] = NAN;
	r = feat_forward(&s, &f, v);
	check(r == FEAT_E_VALUE && !s.prev.started, "errors: a NaN joint is refused, state kept",
	    "r %d", r);
}

/* Tilted camera space: the floor normal is rotated onto +Y first. */
static void
check_level(void)
{
	ksk_header *cam = ksk_header_new(KSK_KIND_SKELETON), *world = nite_header();
	feat_layout L;
	feat_fwd s, t;
	ksk_frame f, g;
	quat q = quat_axis_angle(v3(1, 0, 0.3), 0.4);
	vec3 up = quat_rotate(q, v3(0, 1, 0));
	float a[102], b[102];
	int i, j;
	double m = 0;

	ksk_header_set_nite_joints(cam);
	ksk_header_set_views(cam, 1);
	ksk_header_set_space(cam, KSK_SPACE_CAMERA);
	ksk_header_set_fields(cam, KSK_F_TIME | KSK_F_FLOOR);
	feat_layout_init(&L, world, FEAT_PHASE_SINCOS, NULL);
	feat_fwd_init(&s, &L, world);
	feat_fwd_init(&t, &L, cam);
	ksk_frame_init(&f, world);
	ksk_frame_init(&g, cam);
	for (i = 0; i < 3; i++) {
		pose(&f, v3(10.0 * i, 1000, 2000), 0.2 * i, NULL, 100000 * (int64_t)i, 0);
		g = f;
		for (j = 0; j < 15; j++)
			v3_to_f(quat_rotate(q, v3_from_f(f.view[0].joint[j])), g.view[0].joint[j]);
		g.view[0].floor[0] = (float)up.x;
		g.view[0].floor[1] = (float)up.y;
		g.view[0].floor[2] = (float)up.z;
		feat_forward(&s, &f, a);
		feat_forward(&t, &g, b);
	}
	for (j = 0; j < 98; j++)
		if (fabs(a[j] - b[j]) > m)
			m = fabs(a[j] - b[j]);
	check(m < 1e-3, "level: a tilted camera-space take gives the world-space features",
	    "max difference %g", m);
	ksk_header_free(cam);
	ksk_header_free(world);
}

/*
 * Round trip over a long take: turning, walking, limbs moving, two
 * segments, every blend.
 */
static void
check_roundtrip(const ksk_header *sk)
{
	static const double blends[][3] = {
		{ 1, 1, 0.5 }, { 0, 0, 0 }, { 1, 1, 1 }, { 0.5, 0.5, 0.5 }, { 0.3, 0.7, 0.1 }
	};
	enum { N = 3000 };
	static float feats[N][102];
	static float joints[N][KSK_NITE_JOINTS][3];
	static uint32_t segs[N];
	static int64_t times[N];
	feat_layout L;
	feat_fwd s;
	feat_inv iv;
	ksk_frame f, g;
	double wig[KSK_NITE_JOINTS][3], yaw = 0.1, worst = 0;
	vec3 root = v3(200, 1000, 1500);
	unsigned b;
	int i, j, k;
	char what[128];

	fwd_start(sk, &L, &s, &f);
	for (i = 0; i < N; i++) {
		double t = i * 33.3;

		if (i == N / 2) {
			root = v3(-3000, 950, 4000);
			yaw = -2.5;
		}
		yaw += 0.02 * sin(t / 900.0) + 0.004;
		root = v3_add(root, yaw_rot(yaw, v3(0.2 * sin(t / 300.0), 0.5 * sin(t / 200.0),
		    2.0 + sin(t / 700.0))));
		for (j = 0; j < KSK_NITE_JOINTS; j++)
			for (k = 0; k < 3; k++)
				wig[j][k] = 60 * sin(t / (150.0 + 13 * j + 5 * k) + j);
		times[i] = (int64_t)llround(t * 1000) + (i % 7) * 900;
		segs[i] = i < N / 2 ? 3 : 4;
		pose(&f, root, yaw, (const double (*)[3])wig, times[i], segs[i]);
		f.contact[0] = (i / 10) % 3 == 0 ? KSK_CONTACT_YES : (i / 10) % 3 == 1 ?
		    KSK_CONTACT_NO : KSK_CONTACT_UNKNOWN;
		f.phase = (float)fmod(t / 500.0, 2 * M_PI);
		memcpy(joints[i], f.view[0].joint, sizeof joints[i]);
		if (feat_forward(&s, &f, feats[i]) != FEAT_OK) {
			check(0, "roundtrip: forward map", "frame %d refused", i);
			return;
		}
	}
	g = f;
	for (b = 0; b < sizeof blends / sizeof blends[0]; b++) {
		feat_blend bl = { blends[b][0], blends[b][1], blends[b][2] };
		double err = 0, ph = 0;
		int cbad = 0;

		feat_inv_init(&iv, &L, &bl);
		for (i = 0; i < N; i++) {
			if (i == 0 || segs[i] != segs[i - 1]) {
				ksk_frame a0 = f;

				memcpy(a0.view[0].joint, joints[i], sizeof joints[i]);
				feat_inv_start_frame(&iv, &a0);
			}
			if (feat_inverse(&iv, feats[i], times[i], segs[i], &g) != FEAT_OK) {
				err = INFINITY;
				break;
			}
			for (j = 0; j < KSK_NITE_JOINTS; j++)
				for (k = 0; k < 3; k++)
					if (fabs(g.view[0].joint[j][k] - joints[i][j][k]) > err)
						err = fabs(g.view[0].joint[j][k] - joints[i][j][k]);
			if (g.contact[0] != ((i / 10) % 3 == 0 ? KSK_CONTACT_YES :
			    (i / 10) % 3 == 1 ? KSK_CONTACT_NO : KSK_CONTACT_UNKNOWN))
				cbad++;
			if (fabs(remainder(g.phase - fmod(i * 33.3 / 500.0, 2 * M_PI), 2 * M_PI)) > ph)
				ph = fabs(remainder(g.phase - fmod(i * 33.3 / 500.0, 2 * M_PI), 2 * M_PI));
		}
		if (err > worst)
			worst = err;
		snprintf(what, sizeof what,
		    "roundtrip: %d frames, blend %g/%g/%g, every joint within 0.1 mm",
		    N, bl.yaw_abs, bl.pos_abs, bl.root_abs);
		check(err <= 0.1, what, "max error %g mm", err);
		snprintf(what, sizeof what, "roundtrip: blend %g/%g/%g, contacts and phase back",
		    bl.yaw_abs, bl.pos_abs, bl.root_abs);
		check(cbad == 0 && ph < 1e-5, what, "%d contacts wrong, phase error %g", cbad, ph);
	}
	printf("INFO roundtrip max error %.3g mm\n", worst);
}

/* Phase codes: unknown is (0, 0) or -1, and both come back as NaN. */
static void
check_phase(const ksk_header *sk)
{
	feat_layout L, A;
	feat_fwd s, t;
	feat_inv iv, ia;
	ksk_frame f, g;
	float v[102], a[101];

	feat_layout_init(&L, sk, FEAT_PHASE_SINCOS, NULL);
	feat_layout_init(&A, sk, FEAT_PHASE_ANGLE, NULL);
	feat_fwd_init(&s, &L, sk);
	feat_fwd_init(&t, &A, sk);
	ksk_frame_init(&f, sk);
	ksk_frame_init(&g, sk);
	pose(&f, v3(0, 1000, 0), 0, NULL, 0, 0);
	f.phase = NAN;
	feat_forward(&s, &f, v);
	feat_forward(&t, &f, a);
	check(v[L.phase] == 0 && v[L.phase + 1] == 0 && a[A.phase] == -1,
	    "phase: unknown is (0, 0) as sin/cos, -1 as an angle", "%g %g %g",
	    v[L.phase], v[L.phase + 1], a[A.phase]);
	feat_inv_init(&iv, &L, NULL);
	feat_inv_init(&ia, &A, NULL);
	g.phase = 1;
	feat_inverse(&iv, v, 0, 0, &g);
	check(isnan(g.phase), "phase: (0, 0) comes back unknown", "%g", g.phase);
	g.phase = 1;
	feat_inverse(&ia, a, 0, 0, &g);
	check(isnan(g.phase), "phase: -1 comes back unknown", "%g", g.phase);
	a[A.phase] = 7.0f;
	feat_inverse(&ia, a, 1000, 0, &g);
	check(fabs(g.phase - (7.0 - 2 * M_PI)) < 1e-6, "phase: an angle of 7 rad wraps to 7 - 2 pi",
	    "%g", g.phase);
	a[A.phase] = -0.1f;
	feat_inverse(&ia, a, 2000, 0, &g);
	check(fabs(g.phase - (2 * M_PI - 0.1)) < 1e-6, "phase: -0.1 rad wraps to 2 pi - 0.1",
	    "%g", g.phase);
	/* 1e37 mm in 1 us does not fit a float: refused. */
	pose(&f, v3(0, 1000, 0), 0, NULL, 10, 0);
	feat_forward(&s, &f, v);
	pose(&f, v3(0, 1e37, 0), 0, NULL, 11, 0);
	check(feat_forward(&s, &f, v) == FEAT_E_VALUE, "errors: a velocity beyond float is refused",
	    "accepted");
}

/* The blends pick the absolute or the relative parts of inconsistent
 * features. */
static void
check_blends(const ksk_header *sk)
{
	feat_layout L;
	feat_inv iv;
	ksk_frame g;
	float v[102];
	feat_blend rel = { 0, 0, 0 }, abs = { 1, 1, 1 }, half = { 0.5, 0.5, 0.5 };
	const feat_blend *bl[3] = { &rel, &abs, &half };
	double want_yaw[3], want_x[3], want_hx[3];
	int i, ok = 1;

	feat_layout_init(&L, sk, FEAT_PHASE_SINCOS, NULL);
	ksk_frame_init(&g, sk);
	/* Frame 0 at the origin facing +Z; frame 1 100 ms later says: yaw
	 * rate -0.001 (0.1 rad left), absolute yaw 0; relative translation
	 * 1 mm/ms forward (100 mm), absolute 0; head pos.x 0, velocity
	 * 1 mm/ms (100 mm). */
	want_yaw[0] = 0.1;
	want_yaw[1] = 0;
	want_yaw[2] = 0.05;
	for (i = 0; i < 3; i++) {
		vec3 hd, tor;
		double yaw;

		memset(v, 0, sizeof v);
		feat_inv_init(&iv, &L, bl[i]);
		feat_inverse(&iv, v, 0, 0, &g);
		v[L.yaw_rate] = -0.001f;
		v[L.trans_rate + 2] = 1.0f;
		v[L.vel + 0] = 1.0f;
		feat_inverse(&iv, v, 100000, 0, &g);
		tor = v3_from_f(g.view[0].joint[KSK_J_TORSO]);
		hd = v3_sub(v3_from_f(g.view[0].joint[KSK_J_HEAD]), tor);
		yaw = iv.prev.yaw;
		want_x[i] = i == 1 ? 0 : i == 0 ? 100 * sin(0.1) : 50 * sin(0.05);
		want_hx[i] = i == 1 ? 0 : i == 0 ? 100 : 50;
		if (fabs(yaw - want_yaw[i]) > 1e-6 || fabs(tor.x - want_x[i]) > 1e-3 ||
		    fabs(yaw_rot(-yaw, hd).x - want_hx[i]) > 1e-3) {
			ok = 0;
			printf("# blend %d: yaw %g torso.x %g head.x %g\n", i, yaw, tor.x,
			    yaw_rot(-yaw, hd).x);
		}
	}
	check(ok, "blends: 0 takes the relative parts, 1 the absolute, 0.5 halfway", "see above");
}

int
main(void)
{
	ksk_header *sk = nite_header();

	check_layout(sk);
	check_still(sk);
	check_turn(sk);
	check_translation(sk);
	check_segments(sk);
	check_errors(sk);
	check_level();
	check_blends(sk);
	check_phase(sk);
	check_roundtrip(sk);
	ksk_header_free(sk);
	return failures != 0;
}
