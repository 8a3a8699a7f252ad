/* SPDX-License-Identifier: MIT */
/* featmap.c - the feature vector of thesis 6.5 and its inverse (featmap.h) */
#include <config.h>

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "ksk.h"
#include "geom.h"
#include "joints.h"
#include "featmap.h"

static const char *const part_name[] = { "x", "y", "z" };

const char *
feat_strerror(int err)
{
	switch (err) {
	case FEAT_OK: return "success";
	case FEAT_E_VALUE: return "a value is not finite or out of range";
	case FEAT_E_ORIENT: return "root orientation undefined (shoulders and hips give no right vector)";
	case FEAT_E_TIME: return "time does not increase";
	case FEAT_E_LAYOUT: return "not a feature layout";
	default: return "unknown error";
	}
}

/* Angle A mapped into (-pi, pi]. */
static double
wrap(double a)
{
	a = remainder(a, 2.0 * M_PI);
	if (a <= -M_PI)
		a += 2.0 * M_PI;
	return a;
}

/* R(a) p: rotation by A about +Y, taking +Z onto (sin a, 0, cos a). */
static vec3
yaw_rotate(double a, vec3 p)
{
	double c = cos(a), s = sin(a);

	return v3(c * p.x + s * p.z, p.y, -s * p.x + c * p.z);
}

static void
set_offsets(feat_layout *L)
{
	L->pos = 0;
	L->vel = 3 * L->njoints;
	L->yaw_rate = 6 * L->njoints;
	L->trans_rate = L->yaw_rate + 1;
	L->yaw = L->trans_rate + 3;
	L->trans = L->yaw + 1;
	L->contact = L->trans + 3;
	L->phase = L->contact + 2;
	L->nchannels = L->phase + (L->phase_mode == FEAT_PHASE_ANGLE ? 1 : 2);
}

/* Sets L's roles from R.  Returns the NiTE name of the first one R lacks
 * (the root first, then the shoulders and the hips, the order the
 * messages have always named them in), or NULL. */
static const char *
set_roles(feat_layout *L, const joint_roles *r)
{
	const char *miss;

	L->root = r->j[KSK_J_TORSO];
	L->l_shoulder = r->j[KSK_J_L_SHOULDER];
	L->r_shoulder = r->j[KSK_J_R_SHOULDER];
	L->l_hip = r->j[KSK_J_L_HIP];
	L->r_hip = r->j[KSK_J_R_HIP];
	miss = joint_roles_missing(r, JOINT_ROLE(KSK_J_TORSO));
	return miss != NULL ? miss : joint_roles_missing(r, JOINT_ROLES_BODY);
}

/* The roles of L's joints, known by name only. */
static void
layout_roles(const feat_layout *L, joint_roles *r)
{
	const char *names[KSK_MAX_JOINTS];
	int j;

	for (j = 0; j < L->njoints; j++)
		names[j] = L->joint[j];
	joint_roles_from_names(r, L->njoints, names);
}

int
feat_layout_init(feat_layout *L, const ksk_header *skel, int phase_mode,
    const char **missing)
{
	int j, n = ksk_header_joints(skel);
	joint_roles r;
	const char *miss;

	memset(L, 0, sizeof *L);
	if (missing != NULL)
		*missing = NULL;
	if (n <= 0 || n > KSK_MAX_JOINTS) {
		if (missing != NULL)
			*missing = "torso";
		return FEAT_E_LAYOUT;
	}
	L->njoints = n;
	for (j = 0; j < n; j++) {
		snprintf(L->joint[j], sizeof L->joint[j], "%s",
		    ksk_header_joint_name(skel, j));
		L->parent[j] = ksk_header_joint_parent(skel, j);
	}
	L->phase_mode = phase_mode == FEAT_PHASE_ANGLE ? FEAT_PHASE_ANGLE :
	    FEAT_PHASE_SINCOS;
	set_offsets(L);
	joint_roles_find(&r, skel);
	if ((miss = set_roles(L, &r)) == NULL)
		return FEAT_OK;
	if (missing != NULL)
		*missing = miss;
	return FEAT_E_LAYOUT;
}

/* Writes the name of channel I of L (without prefix) into BUF. */
static void
channel_name(const feat_layout *L, int i, char *buf, size_t len)
{
	static const char *const fixed[] = {
		"rootvel.yaw.y", "rootvel.trans.x", "rootvel.trans.y",
		"rootvel.trans.z", "root.yaw.y", "root.trans.x", "root.trans.y",
		"root.trans.z", "contact.l_foot.c", "contact.r_foot.c"
	};

	if (i < L->vel)
		snprintf(buf, len, "pos.%s.%s", L->joint[i / 3], part_name[i % 3]);
	else if (i < L->yaw_rate)
		snprintf(buf, len, "vel.%s.%s", L->joint[(i - L->vel) / 3],
		    part_name[(i - L->vel) % 3]);
	else if (i < L->phase)
		snprintf(buf, len, "%s", fixed[i - L->yaw_rate]);
	else if (L->phase_mode == FEAT_PHASE_ANGLE)
		snprintf(buf, len, "phase.cycle.a");
	else
		snprintf(buf, len, i == L->phase ? "phase.cycle.sin" :
		    "phase.cycle.cos");
}

static const char *
channel_unit(const feat_layout *L, int i)
{
	if (i < L->vel)
		return "mm";
	if (i < L->yaw_rate || (i >= L->trans_rate && i < L->yaw))
		return "mm/ms";
	if (i == L->yaw_rate)
		return "rad/ms";
	if (i == L->yaw)
		return "rad";
	if (i < L->contact)
		return "mm";
	if (i >= L->phase && L->phase_mode == FEAT_PHASE_ANGLE)
		return "rad";
	return "1";
}

int
feat_layout_add_channels(feat_layout *L, ksk_header *h, const char *prefix)
{
	char name[2 * KSK_MAX_NAME + 32], full[sizeof name + 8];
	int i, r;

	for (i = 0; i < L->nchannels; i++) {
		channel_name(L, i, name, sizeof name);
		snprintf(full, sizeof full, "%s%s", prefix, name);
		r = ksk_header_add_channel(h, full, channel_unit(L, i));
		if (r < 0)
			return r;
		if (i == 0)
			L->base = r;
	}
	return FEAT_OK;
}

int
feat_layout_from_header(feat_layout *L, const ksk_header *h,
    const char *prefix, const char **why)
{
	char *msg = L->err;
	char want[2 * KSK_MAX_NAME + 40], name[sizeof want];
	size_t plen = strlen(prefix);
	int n = ksk_header_channels(h), first = -1, i, j;
	const char *c, *dot, *miss;
	joint_roles r;

	memset(L, 0, sizeof *L);
	if (why != NULL)
		*why = NULL;
	if (plen > KSK_MAX_NAME) {
		snprintf(msg, sizeof L->err, "prefix too long");
		goto bad;
	}
	for (i = 0; i < n && first < 0; i++) {
		c = ksk_header_channel_name(h, i);
		if (strncmp(c, prefix, plen) == 0 && strncmp(c + plen, "pos.", 4) == 0)
			first = i;
	}
	if (first < 0) {
		snprintf(msg, sizeof L->err, "no channel '%spos.*'", prefix);
		goto bad;
	}
	/* The joints, from pos.J.x pos.J.y pos.J.z triples. */
	for (i = first; i + 2 < n; i += 3) {
		c = ksk_header_channel_name(h, i);
		if (strncmp(c, prefix, plen) != 0 || strncmp(c + plen, "pos.", 4) != 0)
			break;
		c += plen + 4;
		dot = strrchr(c, '.');
		if (dot == NULL || dot == c || (size_t)(dot - c) > KSK_MAX_NAME) {
			snprintf(msg, sizeof L->err, "bad channel name '%.63s'",
			    ksk_header_channel_name(h, i));
			goto bad;
		}
		if (L->njoints == KSK_MAX_JOINTS) {
			snprintf(msg, sizeof L->err, "more than %d joints", KSK_MAX_JOINTS);
			goto bad;
		}
		memcpy(L->joint[L->njoints], c, (size_t)(dot - c));
		L->joint[L->njoints][dot - c] = '\0';
		L->parent[L->njoints] = -1;
		L->njoints++;
	}
	/* The phase mode, from the channel after the contacts. */
	L->phase_mode = FEAT_PHASE_SINCOS;
	set_offsets(L);
	if (first + L->phase < n) {
		c = ksk_header_channel_name(h, first + L->phase);
		if (strncmp(c, prefix, plen) == 0 && strcmp(c + plen, "phase.cycle.a") == 0)
			L->phase_mode = FEAT_PHASE_ANGLE;
	}
	set_offsets(L);
	if (first + L->nchannels > n) {
		snprintf(msg, sizeof L->err, "%d channels from '%.63s', expected %d",
		    n - first, ksk_header_channel_name(h, first), L->nchannels);
		goto bad;
	}
	for (i = 0; i < L->nchannels; i++) {
		channel_name(L, i, name, sizeof name);
		snprintf(want, sizeof want, "%s%s", prefix, name);
		c = ksk_header_channel_name(h, first + i);
		if (strcmp(c, want) != 0) {
			snprintf(msg, sizeof L->err, "channel %d is '%.63s', expected '%.63s'",
			    first + i, c, want);
			goto bad;
		}
		if (strcmp(ksk_header_channel_unit(h, first + i), channel_unit(L, i)) != 0) {
			snprintf(msg, sizeof L->err, "channel '%.63s' has unit '%s', expected '%s'",
			    c, ksk_header_channel_unit(h, first + i), channel_unit(L, i));
			goto bad;
		}
	}
	L->base = first;
	/* Bones: from H's own joint set if it matches, else NiTE's. */
	layout_roles(L, &r);
	if (ksk_header_joints(h) == L->njoints) {
		for (j = 0; j < L->njoints; j++)
			if (strcmp(ksk_header_joint_name(h, j), L->joint[j]) != 0)
				break;
		if (j == L->njoints)
			for (j = 0; j < L->njoints; j++)
				L->parent[j] = ksk_header_joint_parent(h, j);
		else
			j = -1;
	} else
		j = -1;
	if (j < 0 && r.nite)
		for (j = 0; j < L->njoints; j++)
			L->parent[j] = ksk_nite_joint_parent(j);
	if ((miss = set_roles(L, &r)) != NULL) {
		snprintf(msg, sizeof L->err, "no channel '%spos.%s.x'", prefix, miss);
		goto bad;
	}
	return FEAT_OK;
bad:
	if (why != NULL)
		*why = msg;
	return FEAT_E_LAYOUT;
}

ksk_header *
feat_skeleton_header(const feat_layout *L, double rate)
{
	const char *names[KSK_MAX_JOINTS];
	ksk_header *h = ksk_header_new(KSK_KIND_SKELETON);
	joint_roles roles;
	int j, r;

	if (h == NULL)
		return NULL;
	for (j = 0; j < L->njoints; j++)
		names[j] = L->joint[j];
	layout_roles(L, &roles);
	if (roles.nite)
		r = ksk_header_set_nite_joints(h);
	else
		r = ksk_header_set_joints(h, L->njoints, names, L->parent);
	if (r == KSK_E_USAGE) {
		int none[KSK_MAX_JOINTS];

		for (j = 0; j < L->njoints; j++)
			none[j] = -1;
		r = ksk_header_set_joints(h, L->njoints, names, none);
	}
	if (r != KSK_OK || ksk_header_set_space(h, KSK_SPACE_WORLD) != KSK_OK ||
	    ksk_header_set_fields(h, KSK_F_TIME | KSK_F_LABELS) != KSK_OK ||
	    ksk_header_set_views(h, 1) != KSK_OK ||
	    ksk_header_set_rate(h, isfinite(rate) && rate > 0 && rate <= 1e6 ? rate : 0) != KSK_OK) {
		ksk_header_free(h);
		return NULL;
	}
	return h;
}

/*
 * Joints of view 0 of F as doubles, rotated by Q when LEVEL; FEAT_E_VALUE
 * when one is not finite.
 */
static int
load_joints(const feat_layout *L, const ksk_frame *f, int level, vec3 *p)
{
	const ksk_view *v = &f->view[0];
	quat q = quat_identity();
	int j;

	if (level) {
		vec3 up = v3(v->floor[0], v->floor[1], v->floor[2]);
		double n = v3_norm(up);

		if (isfinite(n) && n > 0.5)
			q = quat_between(v3_scale(up, 1.0 / n), v3(0, 1, 0));
	}
	for (j = 0; j < L->njoints; j++) {
		if (!isfinite(v->joint[j][0]) || !isfinite(v->joint[j][1]) ||
		    !isfinite(v->joint[j][2]))
			return FEAT_E_VALUE;
		p[j] = v3_from_f(v->joint[j]);
		if (level)
			p[j] = quat_rotate(q, p[j]);
	}
	return FEAT_OK;
}

/* Yaw of the forward direction of joints P (up = +Y). */
static int
orient(const feat_layout *L, const vec3 *p, double *yaw)
{
	vec3 right = v3_scale(v3_add(v3_sub(p[L->l_shoulder], p[L->r_shoulder]),
	    v3_sub(p[L->l_hip], p[L->r_hip])), 0.5);
	/* forward = right x (0, 1, 0) = (-right.z, 0, right.x) */
	double fx = -right.z, fz = right.x;

	if (!(hypot(fx, fz) >= 1e-3))
		return FEAT_E_ORIENT;
	*yaw = atan2(fx, fz);
	return FEAT_OK;
}

int
feat_root_pose(const feat_layout *L, const ksk_frame *f, vec3 *root,
    double *yaw)
{
	vec3 p[KSK_MAX_JOINTS];
	int r;

	if ((r = load_joints(L, f, 0, p)) != FEAT_OK || (r = orient(L, p, yaw)) != FEAT_OK)
		return r;
	*root = p[L->root];
	return FEAT_OK;
}

int
feat_fwd_init(feat_fwd *s, const feat_layout *L, const ksk_header *skel)
{
	unsigned fields = ksk_header_fields(skel);
	double rate = ksk_header_rate(skel);

	memset(s, 0, sizeof *s);
	s->L = L;
	s->level = ksk_header_space(skel) == KSK_SPACE_CAMERA &&
	    (fields & KSK_F_FLOOR) != 0;
	s->have_time = (fields & KSK_F_TIME) != 0;
	if (!s->have_time) {
		if (!(rate > 0))
			return FEAT_E_TIME;
		s->us_per_index = 1e6 / rate;
	}
	return FEAT_OK;
}

int64_t
feat_fwd_time(const feat_fwd *s, const ksk_frame *f)
{
	double t;

	if (s->have_time)
		return f->device_us;
	t = (double)f->index * s->us_per_index;
	if (!(t > -9e18 && t < 9e18))
		return 0;
	return (int64_t)llround(t);
}

static float
contact_value(int c)
{
	return c == KSK_CONTACT_YES ? 1.0f : c == KSK_CONTACT_NO ? 0.0f : 0.5f;
}

/* Whether a frame at T of SEGMENT after the one P keeps starts a segment
 * (1) or continues it (0, *DT its step in ms, else 0); -1 when it does not
 * come after P in time. */
static int
track_step(const feat_track *p, uint32_t segment, int64_t t, double *dt)
{
	*dt = 0;
	if (!p->started || segment != p->segment)
		return 1;
	if (t <= p->t_us)
		return -1;
	*dt = ((double)t - (double)p->t_us) / 1000.0;
	return 0;
}

/* Keeps a frame that was mapped in P, for the next one. */
static void
track_keep(feat_track *p, uint32_t segment, int64_t t, double yaw, vec3 root,
    double yaw0, vec3 root0, const double rel[KSK_MAX_JOINTS][3])
{
	p->started = 1;
	p->segment = segment;
	p->t_us = t;
	p->yaw = yaw;
	p->root = root;
	p->yaw0 = yaw0;
	p->root0 = root0;
	memcpy(p->rel, rel, sizeof p->rel);
}

int
feat_forward(feat_fwd *s, const ksk_frame *f, float *v)
{
	const feat_layout *L = s->L;
	vec3 p[KSK_MAX_JOINTS], root, d;
	double yaw, dt = 0, rel[KSK_MAX_JOINTS][3];
	int64_t t = feat_fwd_time(s, f);
	feat_track *pv = &s->prev;
	double yaw0;
	vec3 root0;
	int j, k, r, start;

	if ((r = load_joints(L, f, s->level, p)) != FEAT_OK ||
	    (r = orient(L, p, &yaw)) != FEAT_OK)
		return r;
	if ((start = track_step(pv, f->segment, t, &dt)) < 0)
		return FEAT_E_TIME;
	root = p[L->root];
	for (j = 0; j < L->njoints; j++) {
		d = yaw_rotate(-yaw, v3_sub(p[j], root));
		rel[j][0] = d.x;
		rel[j][1] = d.y;
		rel[j][2] = d.z;
		for (k = 0; k < 3; k++) {
			v[L->pos + 3 * j + k] = (float)rel[j][k];
			v[L->vel + 3 * j + k] = start ? 0.0f :
			    (float)((rel[j][k] - pv->rel[j][k]) / dt);
		}
	}
	if (start) {
		yaw0 = yaw;
		root0 = root;
		v[L->yaw_rate] = 0.0f;
		for (k = 0; k < 3; k++)
			v[L->trans_rate + k] = 0.0f;
	} else {
		yaw0 = pv->yaw0;
		root0 = pv->root0;
		v[L->yaw_rate] = (float)(-wrap(yaw - pv->yaw) / dt);
		d = yaw_rotate(-yaw, v3_sub(root, pv->root));
		v[L->trans_rate + 0] = (float)(d.x / dt);
		v[L->trans_rate + 1] = (float)(d.y / dt);
		v[L->trans_rate + 2] = (float)(d.z / dt);
	}
	v[L->yaw] = (float)(-wrap(yaw - yaw0));
	d = yaw_rotate(-yaw0, v3_sub(root, root0));
	v[L->trans + 0] = (float)d.x;
	v[L->trans + 1] = (float)d.y;
	v[L->trans + 2] = (float)d.z;
	v[L->contact + 0] = contact_value(f->contact[0]);
	v[L->contact + 1] = contact_value(f->contact[1]);
	if (L->phase_mode == FEAT_PHASE_ANGLE)
		v[L->phase] = isfinite(f->phase) ? f->phase : -1.0f;
	else if (isfinite(f->phase)) {
		v[L->phase] = (float)sin(f->phase);
		v[L->phase + 1] = (float)cos(f->phase);
	} else
		v[L->phase] = v[L->phase + 1] = 0.0f;
	/* Streams carry finite values only: refuse what float cannot hold. */
	for (j = 0; j < L->nchannels; j++)
		if (!isfinite(v[j]))
			return FEAT_E_VALUE;
	track_keep(pv, f->segment, t, yaw, root, yaw0, root0, rel);
	return FEAT_OK;
}

static double
clamp01(double w)
{
	return w > 1 ? 1 : w >= 0 ? w : 0;
}

void
feat_inv_init(feat_inv *s, const feat_layout *L, const feat_blend *b)
{
	static const feat_blend def = FEAT_BLEND_DEFAULT;

	memset(s, 0, sizeof *s);
	s->L = L;
	if (b == NULL)
		b = &def;
	s->b.yaw_abs = clamp01(b->yaw_abs);
	s->b.pos_abs = clamp01(b->pos_abs);
	s->b.root_abs = clamp01(b->root_abs);
	s->origin = v3(0, 0, 0);
}

void
feat_inv_start(feat_inv *s, vec3 root0, double yaw0)
{
	s->origin = root0;
	s->origin_yaw = wrap(yaw0);
	s->prev.started = 0;
}

int
feat_inv_start_frame(feat_inv *s, const ksk_frame *f)
{
	vec3 root;
	double yaw;
	int r;

	if ((r = feat_root_pose(s->L, f, &root, &yaw)) != FEAT_OK)
		return r;
	feat_inv_start(s, root, yaw);
	return FEAT_OK;
}

/* Contact code of feature value X: above 0.5 yes, below no, else unknown. */
static int8_t
contact_label(float x)
{
	return x > 0.5f ? KSK_CONTACT_YES : x < 0.5f ? KSK_CONTACT_NO :
	    KSK_CONTACT_UNKNOWN;
}

int
feat_inverse(feat_inv *s, const float *v, int64_t t_us, uint32_t segment,
    ksk_frame *out)
{
	const feat_layout *L = s->L;
	feat_track *pv = &s->prev;
	double dt = 0, yaw, yaw0, rel[KSK_MAX_JOINTS][3], w;
	vec3 root, root0, d, world[KSK_MAX_JOINTS];
	int i, j, k, start;

	for (i = 0; i < L->contact; i++)
		if (!isfinite(v[i]))
			return FEAT_E_VALUE;
	if ((start = track_step(pv, segment, t_us, &dt)) < 0)
		return FEAT_E_TIME;
	if (start) {
		yaw0 = s->origin_yaw;
		root0 = s->origin;
	} else {
		yaw0 = pv->yaw0;
		root0 = pv->root0;
	}
	/* Yaw: absolute from A0 blended with previous + rate dt. */
	yaw = wrap(yaw0 - v[L->yaw]);
	if (!start) {
		double rel_yaw = pv->yaw - v[L->yaw_rate] * dt;

		yaw = wrap(rel_yaw + s->b.yaw_abs * wrap(yaw - rel_yaw));
	}
	/* Root: absolute from A0 blended with previous + velocity dt. */
	root = v3_add(root0, yaw_rotate(yaw0, v3(v[L->trans], v[L->trans + 1],
	    v[L->trans + 2])));
	if (!start) {
		d = yaw_rotate(yaw, v3(v[L->trans_rate] * dt,
		    v[L->trans_rate + 1] * dt, v[L->trans_rate + 2] * dt));
		d = v3_add(pv->root, d);
		w = s->b.root_abs;
		root = v3_add(v3_scale(root, w), v3_scale(d, 1.0 - w));
	}
	/* Joints: predicted positions blended with previous + velocity dt. */
	w = start ? 1.0 : s->b.pos_abs;
	for (j = 0; j < L->njoints; j++) {
		for (k = 0; k < 3; k++) {
			rel[j][k] = v[L->pos + 3 * j + k];
			if (w < 1.0)
				rel[j][k] = w * rel[j][k] + (1.0 - w) *
				    (pv->rel[j][k] + v[L->vel + 3 * j + k] * dt);
		}
		world[j] = v3_add(root, yaw_rotate(yaw, v3(rel[j][0], rel[j][1], rel[j][2])));
		if (!(fabs(world[j].x) < 1e30 && fabs(world[j].y) < 1e30 &&
		    fabs(world[j].z) < 1e30))
			return FEAT_E_VALUE;
	}
	for (j = 0; j < L->njoints; j++)
		v3_to_f(world[j], out->view[0].joint[j]);
	out->device_us = t_us;
	out->segment = segment;
	out->contact[0] = contact_label(v[L->contact]);
	out->contact[1] = contact_label(v[L->contact + 1]);
	if (L->phase_mode == FEAT_PHASE_ANGLE)
		out->phase = isfinite(v[L->phase]) && v[L->phase] >= -0.5f ?
		    (float)(v[L->phase] - 2.0 * M_PI * floor(v[L->phase] / (2.0 * M_PI))) : NAN;
	else if (isfinite(v[L->phase]) && isfinite(v[L->phase + 1]) &&
	    (v[L->phase] != 0.0f || v[L->phase + 1] != 0.0f)) {
		double a = atan2(v[L->phase], v[L->phase + 1]);
		float ph;

		if (a < 0)
			a += 2.0 * M_PI;
		ph = (float)a;
		out->phase = ph >= (float)(2.0 * M_PI) ? 0.0f : ph;
	} else
		out->phase = NAN;

	track_keep(pv, segment, t_us, yaw, root, yaw0, root0, rel);
	return FEAT_OK;
}
