/* SPDX-License-Identifier: MIT */
/* metrics.c - the thesis' performance metrics and the peers' variants */
#include <config.h>

#include <math.h>
#include <string.h>

#include "ksk.h"
#include "joints.h"
#include "metrics.h"

int
met_skel_roles(met_skel *s, const joint_roles *r)
{
	s->root = r->j[KSK_J_TORSO];
	s->foot[0] = joint_roles_side(r, KSK_J_L_FOOT, JOINT_LEFT);
	s->foot[1] = joint_roles_side(r, KSK_J_L_FOOT, JOINT_RIGHT);
	s->shoulder[0] = joint_roles_side(r, KSK_J_L_SHOULDER, JOINT_LEFT);
	s->shoulder[1] = joint_roles_side(r, KSK_J_L_SHOULDER, JOINT_RIGHT);
	s->hip[0] = joint_roles_side(r, KSK_J_L_HIP, JOINT_LEFT);
	s->hip[1] = joint_roles_side(r, KSK_J_L_HIP, JOINT_RIGHT);
	return joint_roles_missing(r, MET_SKEL_ROLES) != NULL ? -1 : 0;
}

void
met_skel_nite(met_skel *s)
{
	joint_roles r;
	int j;

	memset(s, 0, sizeof(*s));
	s->njoints = KSK_NITE_JOINTS;
	for (j = 0; j < KSK_NITE_JOINTS; j++) {
		r.j[j] = j;
		if (ksk_nite_joint_parent(j) >= 0) {
			s->bone[s->nbones][0] = j;
			s->bone[s->nbones][1] = ksk_nite_joint_parent(j);
			s->nbones++;
		}
	}
	r.nite = 1;
	met_skel_roles(s, &r);
}

int
met_skel_from_header(met_skel *s, const ksk_header *h)
{
	joint_roles r;
	int j, n;

	memset(s, 0, sizeof(*s));
	n = ksk_header_joints(h);
	if (n < 0)
		n = 0;
	if (n > KSK_MAX_JOINTS)
		n = KSK_MAX_JOINTS;
	s->njoints = n;
	for (j = 0; j < n; j++) {
		int p = ksk_header_joint_parent(h, j);
		if (p >= 0 && p < n) {
			s->bone[s->nbones][0] = j;
			s->bone[s->nbones][1] = p;
			s->nbones++;
		}
	}
	joint_roles_find(&r, h);
	return met_skel_roles(s, &r);
}

double
met_mse(int n, const float *pred, const float *truth)
{
	/* A weight of 1.0 multiplies exactly: the same sums as unweighted. */
	return met_wmse(n, pred, truth, NULL);
}

double
met_mae(int n, const float *pred, const float *truth)
{
	double s = 0;
	int i;

	if (n <= 0)
		return NAN;
	for (i = 0; i < n; i++)
		s += fabs((double)pred[i] - truth[i]);
	return s / n;
}

double
met_wmse(int n, const float *pred, const float *truth, const float *w)
{
	double s = 0;
	int i;

	if (n <= 0)
		return NAN;
	for (i = 0; i < n; i++) {
		double d = (double)pred[i] - truth[i];
		s += (w != NULL ? w[i] : 1.0) * d * d;
	}
	return s / n;
}

static double
dist2(const float a[3], const float b[3])
{
	double dx = (double)a[0] - b[0];
	double dy = (double)a[1] - b[1];
	double dz = (double)a[2] - b[2];

	return dx * dx + dy * dy + dz * dz;
}

void
met_bone_lengths(const met_skel *s, const float (*p)[3], double *len)
{
	int b;

	for (b = 0; b < s->nbones; b++)
		len[b] = sqrt(dist2(p[s->bone[b][0]], p[s->bone[b][1]]));
}

double
met_lle(const met_skel *s, const float (*p)[3], const double *ref)
{
	double sum = 0;
	int b;

	if (s->nbones == 0)
		return 0;
	for (b = 0; b < s->nbones; b++) {
		double d = sqrt(dist2(p[s->bone[b][0]], p[s->bone[b][1]])) - ref[b];
		sum += d * d;
	}
	return sum / s->nbones;
}

/* The mean over the joints of their distance (SQUARED: of its square);
 * NaN for no joints. */
static double
joint_mean(int njoints, const float (*a)[3], const float (*b)[3], int squared)
{
	double sum = 0;
	int j;

	if (njoints <= 0)
		return NAN;
	for (j = 0; j < njoints; j++)
		sum += squared ? dist2(a[j], b[j]) : sqrt(dist2(a[j], b[j]));
	return sum / njoints;
}

double
met_joint_mse(int njoints, const float (*a)[3], const float (*b)[3])
{
	return joint_mean(njoints, a, b, 1);
}

double
met_mpjpe(int njoints, const float (*a)[3], const float (*b)[3])
{
	return joint_mean(njoints, a, b, 0);
}

double
met_energy(int njoints, const float (*prev)[3], const float (*cur)[3])
{
	return met_joint_mse(njoints, cur, prev);
}

double
met_energy_rel(int njoints, int root, const float (*prev)[3],
    const float (*cur)[3])
{
	double sum = 0;
	int j, k;

	if (njoints <= 0)
		return NAN;
	if (root < 0 || root >= njoints)
		return met_energy(njoints, prev, cur);
	for (j = 0; j < njoints; j++)
		for (k = 0; k < 3; k++) {
			double d = ((double)cur[j][k] - cur[root][k]) -
			    ((double)prev[j][k] - prev[root][k]);
			sum += d * d;
		}
	return sum / njoints;
}

double
met_reface(const met_skel *s, const float (*p)[3], float (*out)[3])
{
	double o[3] = { 0, 0, 0 }, lx, lz, fx, fz, n, yaw = 0, c = 1, sn = 0;
	int j, k;

	if (s->root >= 0 && s->root < s->njoints)
		for (k = 0; k < 3; k++)
			o[k] = p[s->root][k];
	if (s->shoulder[0] >= 0 && s->shoulder[1] >= 0 && s->hip[0] >= 0 &&
	    s->hip[1] >= 0) {
		/* left - right, averaged over shoulders and hips; only its
		 * horizontal part matters for the yaw.  forward = L x up with
		 * up = +Y: (lx, ., lz) x (0, 1, 0) = (-lz, 0, lx). */
		lx = ((double)p[s->shoulder[0]][0] - p[s->shoulder[1]][0] +
		    (double)p[s->hip[0]][0] - p[s->hip[1]][0]) / 2;
		lz = ((double)p[s->shoulder[0]][2] - p[s->shoulder[1]][2] +
		    (double)p[s->hip[0]][2] - p[s->hip[1]][2]) / 2;
		fx = -lz;
		fz = lx;
		n = sqrt(fx * fx + fz * fz);
		if (n > 1e-9) {
			yaw = atan2(fx, fz);
			c = fz / n;     /* cos(yaw) */
			sn = fx / n;    /* sin(yaw) */
		}
	}
	/* Rotate by -yaw about +Y: x' = x cos - z sin, z' = x sin + z cos. */
	for (j = 0; j < s->njoints; j++) {
		double x = p[j][0] - o[0], y = p[j][1] - o[1], z = p[j][2] - o[2];
		out[j][0] = (float)(x * c - z * sn);
		out[j][1] = (float)y;
		out[j][2] = (float)(x * sn + z * c);
	}
	return yaw;
}

void
met_feet_init(met_feet *f, double rate)
{
	memset(f, 0, sizeof(*f));
	f->rate = rate;
	f->skate_height = 50;
	f->skate_speed = 500;
}

void
met_feet_add(met_feet *f, const met_skel *s, const float (*prev)[3],
    const int8_t cprev[2], const float (*cur)[3], const int8_t ccur[2])
{
	double sq = 0, sq_xy = 0, sq_xz = 0;
	int i, n = 0;

	for (i = 0; i < 2; i++) {
		int j = s->foot[i];
		double dx, dy, dz, h;

		if (j < 0 || j >= s->njoints)
			continue;
		dx = (double)cur[j][0] - prev[j][0];
		dy = (double)cur[j][1] - prev[j][1];
		dz = (double)cur[j][2] - prev[j][2];
		h = sqrt(dx * dx + dz * dz);
		f->foot_steps++;
		if (prev[j][1] < f->skate_height && cur[j][1] < f->skate_height &&
		    h * f->rate > f->skate_speed)
			f->skate_n++;
		if (cprev[i] == KSK_CONTACT_YES && ccur[i] == KSK_CONTACT_YES) {
			double d2 = dx * dx + dy * dy + dz * dz;
			sq += d2;
			sq_xy += dx * dx + dy * dy;
			sq_xz += dx * dx + dz * dz;
			n++;
			f->slide_sum += sqrt(d2);
			f->slide_h_sum += h;
			f->slide_n++;
		}
	}
	if (n > 0) {
		f->fse_sum += sq / n;
		f->fse_xy_sum += sq_xy / n;
		f->fse_xz_sum += sq_xz / n;
		f->fse_steps++;
	}
}

double
met_feet_fse(const met_feet *f)
{
	return f->fse_steps > 0 ? f->fse_sum / f->fse_steps : NAN;
}

double
met_feet_fse_xy(const met_feet *f)
{
	return f->fse_steps > 0 ? f->fse_xy_sum / f->fse_steps : NAN;
}

double
met_feet_fse_xz(const met_feet *f)
{
	return f->fse_steps > 0 ? f->fse_xz_sum / f->fse_steps : NAN;
}

double
met_feet_slide(const met_feet *f)
{
	return f->slide_n > 0 ? f->slide_sum / f->slide_n * f->rate : NAN;
}

double
met_feet_slide_h(const met_feet *f)
{
	return f->slide_n > 0 ? f->slide_h_sum / f->slide_n * f->rate : NAN;
}

double
met_feet_skate(const met_feet *f)
{
	return f->foot_steps > 0 ? (double)f->skate_n / f->foot_steps : NAN;
}

void
met_contacts_init(met_contacts *c)
{
	memset(c, 0, sizeof(*c));
}

void
met_contacts_add(met_contacts *c, const int8_t pred[2], const int8_t truth[2])
{
	int i;

	for (i = 0; i < 2; i++) {
		int p = pred[i] == KSK_CONTACT_YES;

		if (truth[i] == KSK_CONTACT_UNKNOWN)
			continue;
		c->total++;
		if (truth[i] == KSK_CONTACT_YES) {
			if (p) {
				c->tp[i]++;
				c->agree++;
			} else
				c->fn[i]++;
		} else {
			if (p)
				c->fp[i]++;
			else {
				c->tn[i]++;
				c->agree++;
			}
		}
	}
}

double
met_contacts_accuracy(const met_contacts *c)
{
	return c->total > 0 ? (double)c->agree / c->total : NAN;
}

double
met_contacts_f1(const met_contacts *c, int foot)
{
	int64_t d = 2 * c->tp[foot] + c->fp[foot] + c->fn[foot];

	return d > 0 ? 2.0 * c->tp[foot] / d : NAN;
}

int8_t
met_contact_from_value(float v)
{
	return v > 0.5f ? KSK_CONTACT_YES : v < 0.5f ? KSK_CONTACT_NO :
	    KSK_CONTACT_UNKNOWN;
}

void
met_direct_init(met_direct *m, double rate)
{
	memset(m, 0, sizeof(*m));
	met_contacts_init(&m->contacts);
	met_feet_init(&m->feet, rate);
}

void
met_direct_add_features(met_direct *m, int n, const float *pred,
    const float *truth, const float *w)
{
	int i;

	for (i = 0; i < n; i++) {
		double d = (double)pred[i] - truth[i];
		m->se += d * d;
		m->ae += fabs(d);
		m->wse += (w != NULL ? w[i] : 1.0) * d * d;
	}
	if (n > 0) {
		m->nval += n;
		m->vectors++;
	}
}

void
met_direct_add_pose(met_direct *m, const met_skel *s,
    const float (*last)[3], const int8_t clast[2],
    const float (*pred)[3], const int8_t cpred[2],
    const float (*truth)[3], const int8_t ctruth[2], const double *ref)
{
	met_contacts_add(&m->contacts, cpred, ctruth);
	if (last != NULL) {
		met_feet_add(&m->feet, s, last, clast, pred, cpred);
		m->tbe_sum += met_energy(s->njoints, last, pred);
		m->tbe_truth_sum += met_energy(s->njoints, last, truth);
		m->steps++;
	}
	if (ref != NULL) {
		m->lle_sum += met_lle(s, pred, ref);
		m->lle_n++;
	}
	m->tb_se += met_joint_mse(s->njoints, pred, truth);
	m->tb_e += met_mpjpe(s->njoints, pred, truth);
	m->poses++;
}

void
met_direct_result_get(const met_direct *m, met_direct_result *r)
{
	double np = (double)m->poses;

	r->samples = m->poses > 0 ? m->poses : m->vectors;
	r->mse = m->nval > 0 ? m->se / m->nval : NAN;
	r->mae = m->nval > 0 ? m->ae / m->nval : NAN;
	r->wmse = m->nval > 0 ? m->wse / m->nval : NAN;
	r->accuracy = met_contacts_accuracy(&m->contacts);
	r->f1[0] = met_contacts_f1(&m->contacts, 0);
	r->f1[1] = met_contacts_f1(&m->contacts, 1);
	r->fse = met_feet_fse(&m->feet);
	r->fse_xy = met_feet_fse_xy(&m->feet);
	r->fse_xz = met_feet_fse_xz(&m->feet);
	r->slide = met_feet_slide(&m->feet);
	r->slide_h = met_feet_slide_h(&m->feet);
	r->skate = met_feet_skate(&m->feet);
	r->lle = m->lle_n > 0 ? m->lle_sum / m->lle_n : NAN;
	r->tbmse = m->poses > 0 ? m->tb_se / np : NAN;
	r->mpjpe = m->poses > 0 ? m->tb_e / np : NAN;
	r->tbe = m->steps > 0 ? m->tbe_sum / m->steps : NAN;
	r->tbe_truth = m->steps > 0 ? m->tbe_truth_sum / m->steps : NAN;
}
