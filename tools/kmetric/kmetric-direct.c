/* SPDX-License-Identifier: MIT */
/* kmetric-direct.c - the direct metrics (thesis 7.1): predictions vs truth */
#include <config.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ksk.h"
#include "common.h"
#include "featmap.h"
#include "kmetric.h"
#include "metrics.h"
#include "pairing.h"

/* A feature stream held in memory. */
typedef struct km_feats {
	const char *path;
	ksk_header *h;
	int nch;
	double rate;
	long n, cap;
	float *val;             /* n x nch */
	uint32_t *segment;
	int64_t *index;
	int64_t *time;          /* device_us */
} km_feats;

static void
feats_free(km_feats *t)
{
	if (t->h != NULL)
		ksk_header_free(t->h);
	free(t->val);
	free(t->segment);
	free(t->index);
	free(t->time);
	memset(t, 0, sizeof(*t));
}

static int
feats_read(km_feats *t, tool_in *in)
{
	static ksk_frame f;
	int rc;

	memset(t, 0, sizeof(*t));
	t->path = in->path;
	t->nch = ksk_header_channels(in->h);
	t->rate = ksk_header_rate(in->h);
	t->h = ksk_header_dup(in->h);
	if (t->h == NULL) {
		tool_error("out of memory");
		return -1;
	}
	if (t->nch <= 0 || t->nch > KSK_MAX_CHANNELS) {
		tool_header_error(t->path, "no channels");
		feats_free(t);
		return -1;
	}
	while ((rc = tool_in_next(in, &f)) == 1) {
		if (f.nvalues != t->nch) {
			tool_frame_error(t->path, t->n, "%d values for %d channels",
			    f.nvalues, t->nch);
			rc = -1;
			break;
		}
		if (t->n == t->cap) {
			long cap = t->cap ? t->cap * 2 : 1024;
			float *val;
			uint32_t *seg;
			int64_t *idx, *tm;

			if (cap > KM_MAX_FRAMES)
				cap = KM_MAX_FRAMES;
			if (cap <= t->cap || (double)cap * t->nch > (double)KM_MAX_VALUES) {
				tool_frame_error(t->path, t->n, "more than %ld values",
				    KM_MAX_VALUES);
				rc = -1;
				break;
			}
			val = realloc(t->val, (size_t)cap * t->nch * sizeof(float));
			if (val != NULL)
				t->val = val;
			seg = realloc(t->segment, (size_t)cap * sizeof(*seg));
			if (seg != NULL)
				t->segment = seg;
			idx = realloc(t->index, (size_t)cap * sizeof(*idx));
			if (idx != NULL)
				t->index = idx;
			tm = realloc(t->time, (size_t)cap * sizeof(*tm));
			if (tm != NULL)
				t->time = tm;
			if (val == NULL || seg == NULL || idx == NULL || tm == NULL) {
				tool_error("out of memory");
				rc = -1;
				break;
			}
			t->cap = cap;
		}
		memcpy(t->val + (size_t)t->n * t->nch, f.values,
		    (size_t)t->nch * sizeof(float));
		t->segment[t->n] = f.segment;
		t->index[t->n] = f.index;
		t->time[t->n] = f.device_us;
		t->n++;
	}
	if (rc < 0) {
		feats_free(t);
		return -1;
	}
	return 0;
}

/* Position lookup by frame index and segment: sorted (index, segment,
 * position) triples. */
struct ipos {
	int64_t index;
	uint32_t segment;
	long pos;
};

static int
ipos_cmp(const void *a, const void *b)
{
	const struct ipos *x = a, *y = b;

	if (x->index != y->index)
		return x->index < y->index ? -1 : 1;
	if (x->segment != y->segment)
		return x->segment < y->segment ? -1 : 1;
	return x->pos < y->pos ? -1 : x->pos > y->pos;
}

static struct ipos *
ipos_build(const int64_t *index, const uint32_t *segment, long n)
{
	struct ipos *v = malloc((size_t)(n > 0 ? n : 1) * sizeof(*v));
	long i;

	if (v == NULL) {
		tool_error("out of memory");
		return NULL;
	}
	for (i = 0; i < n; i++) {
		v[i].index = index[i];
		v[i].segment = segment[i];
		v[i].pos = i;
	}
	qsort(v, (size_t)n, sizeof(*v), ipos_cmp);
	return v;
}

/*
 * The truth frame that prediction frame K of PATH (frame index IDX in
 * segment SEG) predicts: the first with the same index and segment, else
 * the only one with the same index (predictions need not keep the
 * truth's segment numbers).  -1 after a message.
 */
static long
ipos_find(const struct ipos *v, long n, int64_t idx, uint32_t seg,
    const char *path, long k, const char *truth)
{
	long lo = 0, hi = n, first, i;

	while (lo < hi) {
		long mid = lo + (hi - lo) / 2;
		if (v[mid].index < idx)
			lo = mid + 1;
		else
			hi = mid;
	}
	first = lo;
	for (i = first; i < n && v[i].index == idx; i++)
		if (v[i].segment == seg)
			return v[i].pos;
	if (i == first + 1)
		return v[first].pos;
	if (i == first)
		tool_frame_error(path, k, "index %lld is not in '%s'", (long long)idx,
		    tool_name(truth));
	else
		tool_frame_error(path, k, "index %lld of segment %lu is in %ld other "
		    "segments of '%s'", (long long)idx, (unsigned long)seg, i - first,
		    tool_name(truth));
	return -1;
}

/* Average bone lengths over the tracked frames of T into LEN. */
static int
mean_bones(const km_take *t, double *len)
{
	double cur[KSK_MAX_JOINTS];
	long k, n = 0;
	int b;

	for (b = 0; b < t->skel.nbones; b++)
		len[b] = 0;
	for (k = 0; k < t->n; k++) {
		if (!t->tracked[k])
			continue;
		met_bone_lengths(&t->skel, km_pose(t, k), cur);
		for (b = 0; b < t->skel.nbones; b++)
			len[b] += cur[b];
		n++;
	}
	if (n == 0) {
		tool_frame_error(t->path, -1, "no tracked frame to average bone lengths over");
		return -1;
	}
	for (b = 0; b < t->skel.nbones; b++)
		len[b] /= n;
	return 0;
}

static void
add_pose_columns(km_table *tb, const met_direct_result *r, double rate, int world)
{
	char rn[32], name[48];

	km_rate_name(rn, sizeof(rn), rate);
	km_row_add(tb, "ca", r->accuracy);
	km_row_add(tb, "f1_l", r->f1[0]);
	km_row_add(tb, "f1_r", r->f1[1]);
	snprintf(name, sizeof(name), "fse_%shz_mm2", rn);
	km_row_add(tb, name, r->fse);
	snprintf(name, sizeof(name), "fse_xy_%shz_mm2", rn);
	km_row_add(tb, name, r->fse_xy);
	snprintf(name, sizeof(name), "fse_xz_%shz_mm2", rn);
	km_row_add(tb, name, r->fse_xz);
	snprintf(name, sizeof(name), "slide_%shz_mm_s", rn);
	km_row_add(tb, name, r->slide);
	snprintf(name, sizeof(name), "slideh_%shz_mm_s", rn);
	km_row_add(tb, name, r->slide_h);
	snprintf(name, sizeof(name), "skate_%shz", rn);
	km_row_add(tb, name, world ? r->skate : NAN);
	km_row_add(tb, "lle_mm2", r->lle);
	km_row_add(tb, "tbmse_mm2", r->tbmse);
	km_row_add(tb, "mpjpe_mm", r->mpjpe);
	snprintf(name, sizeof(name), "tbe_%shz_mm2", rn);
	km_row_add(tb, name, r->tbe);
	snprintf(name, sizeof(name), "tbe_truth_%shz_mm2", rn);
	km_row_add(tb, name, r->tbe_truth);
}

static int
direct_skeleton(km_opts *o, km_table *tb, const km_take *truth,
    const struct ipos *tpos, const double *ref, tool_in *in)
{
	km_take p;
	met_direct m;
	met_direct_result r;
	double rate;
	long k;
	int rc = 0;

	if (km_take_read(&p, in) < 0)
		return -1;
	if (km_contact_apply(o, &p) < 0) {
		km_take_free(&p);
		return -1;
	}
	if (!km_same_joints(&p, truth)) {
		tool_header_error(in->path, "joint set differs from that of '%s'",
		    tool_name(truth->path));
		km_take_free(&p);
		return -1;
	}
	if ((rate = km_rate(in->path, p.rate > 0 ? p.rate : truth->rate, o->rate)) < 0) {
		km_take_free(&p);
		return -1;
	}
	met_direct_init(&m, rate);
	for (k = 0; k < p.n; k++) {
		long t = ipos_find(tpos, truth->n, p.index[k], p.segment[k], in->path,
		    k, truth->path), l;
		const float (*last)[3] = NULL;

		if (t < 0) {
			rc = -1;
			break;
		}
		l = t - 1;
		if (l >= 0 && truth->segment[l] == truth->segment[t] && truth->tracked[l])
			last = km_pose(truth, l);
		met_direct_add_pose(&m, &p.skel, last, l >= 0 ? truth->contact[l] : truth->contact[t],
		    km_pose(&p, k), p.contact[k], km_pose(truth, t), truth->contact[t], ref);
	}
	if (rc == 0) {
		met_direct_result_get(&m, &r);
		km_row_begin(tb, o->name != NULL ? o->name : tool_name(in->path));
		km_row_add(tb, "frames", (double)p.n);
		add_pose_columns(tb, &r, rate, p.space == KSK_SPACE_WORLD);
		rc = km_row_end(tb, in->path);
	}
	km_take_free(&p);
	return rc;
}

/* Contact channels: the value channel of each foot, or -1. */
static void
contact_channels(const ksk_header *h, int ch[2])
{
	static const char *const names[2][4] = {
		{ "contact.l_foot.c", "contact.l_foot", "contact.l", "contact.left" },
		{ "contact.r_foot.c", "contact.r_foot", "contact.r", "contact.right" }
	};
	int i, k;

	for (i = 0; i < 2; i++) {
		ch[i] = -1;
		for (k = 0; k < 4 && ch[i] < 0; k++)
			ch[i] = ksk_header_find_channel(h, names[i][k]);
	}
}


/* The joint roles of a feature layout, for the metrics. */
static int
skel_from_layout(met_skel *s, const feat_layout *L)
{
	const char *names[KSK_MAX_JOINTS];
	joint_roles r;
	int j;

	memset(s, 0, sizeof(*s));
	s->njoints = L->njoints;
	for (j = 0; j < L->njoints; j++) {
		names[j] = L->joint[j];
		if (L->parent[j] >= 0 && L->parent[j] < L->njoints) {
			s->bone[s->nbones][0] = j;
			s->bone[s->nbones][1] = L->parent[j];
			s->nbones++;
		}
	}
	joint_roles_from_names(&r, L->njoints, names);
	return met_skel_roles(s, &r);
}

static int
same_layout(const feat_layout *a, const feat_layout *b)
{
	int j;

	if (a->njoints != b->njoints || a->phase_mode != b->phase_mode)
		return 0;
	for (j = 0; j < a->njoints; j++)
		if (strcmp(a->joint[j], b->joint[j]) != 0)
			return 0;
	return 1;
}

static void
pose_copy(float *dst, const ksk_frame *f, int nj)
{
	int j;

	for (j = 0; j < nj; j++) {
		dst[3 * j] = f->view[0].joint[j][0];
		dst[3 * j + 1] = f->view[0].joint[j][1];
		dst[3 * j + 2] = f->view[0].joint[j][2];
	}
}

/*
 * Total body metrics of feature streams (thesis 7.1: "after rebuilding
 * both skeletons").  The truth is rebuilt frame by frame with kfeat's
 * inverse; the prediction of frame k is rebuilt from the inverse's state
 * after truth frame k - 1 (the last input), so that it is placed where the
 * net's output would be.  Predictions are handled in the truth's order,
 * so one sweep over the truth serves them all.  Fills M; returns 0, or -1
 * after a message.
 */
static int
rebuild_metrics(const km_feats *p, const km_feats *truth, const long *tpos_of,
    const feat_layout *Lp, const feat_layout *Lt, const met_skel *sk,
    met_direct *m)
{
	static ksk_frame tf, pf;
	ksk_header *sh = NULL;
	feat_inv inv, step;
	float *tposes = NULL, *pposes = NULL;
	int8_t (*tc)[2] = NULL, (*pc)[2] = NULL;
	long *order = NULL, k, j, o;
	double ref[KSK_MAX_JOINTS], cur[KSK_MAX_JOINTS];
	int nj = Lt->njoints, b, rc = -1, e;
	size_t stride = (size_t)nj * 3;

	sh = feat_skeleton_header(Lt, truth->rate);
	tposes = malloc((size_t)(truth->n > 0 ? truth->n : 1) * stride * sizeof(float));
	pposes = malloc((size_t)(p->n > 0 ? p->n : 1) * stride * sizeof(float));
	tc = malloc((size_t)(truth->n > 0 ? truth->n : 1) * sizeof(*tc));
	pc = malloc((size_t)(p->n > 0 ? p->n : 1) * sizeof(*pc));
	order = malloc((size_t)(p->n > 0 ? p->n : 1) * sizeof(long));
	if (sh == NULL || tposes == NULL || pposes == NULL || tc == NULL ||
	    pc == NULL || order == NULL) {
		tool_error("out of memory");
		goto out;
	}
	ksk_frame_init(&tf, sh);
	ksk_frame_init(&pf, sh);
	/* predictions sorted by the truth frame they predict (counting sort) */
	{
		long *cnt = calloc((size_t)truth->n + 1, sizeof(long));
		if (cnt == NULL) {
			tool_error("out of memory");
			goto out;
		}
		for (k = 0; k < p->n; k++)
			cnt[tpos_of[k] + 1]++;
		for (j = 0; j < truth->n; j++)
			cnt[j + 1] += cnt[j];
		for (k = 0; k < p->n; k++)
			order[cnt[tpos_of[k]]++] = k;
		free(cnt);
	}
	feat_inv_init(&inv, Lt, NULL);
	o = 0;
	for (j = 0; j < truth->n; j++) {
		for (; o < p->n && tpos_of[order[o]] == j; o++) {
			k = order[o];
			step = inv;
			step.L = Lp;
			e = feat_inverse(&step, p->val + (size_t)k * p->nch + Lp->base,
			    truth->time[j], truth->segment[j], &pf);
			if (e < 0) {
				tool_frame_error(p->path, k, "cannot rebuild the skeleton: %s",
				    feat_strerror(e));
				goto out;
			}
			pose_copy(pposes + (size_t)k * stride, &pf, nj);
			pc[k][0] = pf.contact[0];
			pc[k][1] = pf.contact[1];
		}
		e = feat_inverse(&inv, truth->val + (size_t)j * truth->nch + Lt->base,
		    truth->time[j], truth->segment[j], &tf);
		if (e < 0) {
			tool_frame_error(truth->path, j, "cannot rebuild the skeleton: %s",
			    feat_strerror(e));
			goto out;
		}
		pose_copy(tposes + (size_t)j * stride, &tf, nj);
		tc[j][0] = tf.contact[0];
		tc[j][1] = tf.contact[1];
	}
	/* LLE against the average bones of the rebuilt truth */
	for (b = 0; b < sk->nbones; b++)
		ref[b] = 0;
	for (j = 0; j < truth->n; j++) {
		met_bone_lengths(sk, (const float (*)[3])(tposes + (size_t)j * stride), cur);
		for (b = 0; b < sk->nbones; b++)
			ref[b] += cur[b] / truth->n;
	}
	for (k = 0; k < p->n; k++) {
		long t = tpos_of[k], l = t - 1;
		const float (*last)[3] = NULL;

		if (l >= 0 && truth->segment[l] == truth->segment[t])
			last = (const float (*)[3])(tposes + (size_t)l * stride);
		met_direct_add_pose(m, sk, last, l >= 0 ? tc[l] : tc[t],
		    (const float (*)[3])(pposes + (size_t)k * stride), pc[k],
		    (const float (*)[3])(tposes + (size_t)t * stride), tc[t], ref);
	}
	rc = 0;
out:
	if (sh != NULL)
		ksk_header_free(sh);
	free(tposes);
	free(pposes);
	free(tc);
	free(pc);
	free(order);
	return rc;
}

static int
direct_features(km_opts *o, km_table *tb, const km_feats *truth,
    const struct ipos *tpos, tool_in *in)
{
	km_feats p;
	met_direct m;
	met_direct_result r;
	feat_layout Lp, Lt;
	met_skel sk;
	int *pch = NULL, *tch = NULL, nm = 0, i, rc = 0, pc[2], tc[2], hascontacts;
	int rebuild;
	float *a = NULL, *b = NULL, *w = NULL;
	long k, *tpos_of = NULL;
	double rate = 1;

	if (feats_read(&p, in) < 0)
		return -1;
	pch = malloc((size_t)p.nch * sizeof(int));
	tch = malloc((size_t)p.nch * sizeof(int));
	a = malloc((size_t)p.nch * sizeof(float));
	b = malloc((size_t)p.nch * sizeof(float));
	w = malloc((size_t)p.nch * sizeof(float));
	if (pch == NULL || tch == NULL || a == NULL || b == NULL || w == NULL) {
		tool_error("out of memory");
		rc = -1;
		goto out;
	}
	/* The target channels: every channel of the prediction that the
	 * truth has under the same name; the truth's "in." copies are what
	 * the net read, not what it predicts. */
	for (i = 0; i < p.nch; i++) {
		const char *name = ksk_header_channel_name(p.h, i);
		int t;

		if (pair_is_input(name))
			continue;
		t = ksk_header_find_channel(truth->h, name);
		if (t < 0)
			continue;
		pch[nm] = i;
		tch[nm] = t;
		w[nm] = (float)km_weight_of(&o->weights, name);
		nm++;
	}
	if (nm == 0) {
		tool_header_error(in->path, "no channel in common with '%s'",
		    tool_name(truth->path));
		rc = -1;
		goto out;
	}
	tpos_of = malloc((size_t)(p.n > 0 ? p.n : 1) * sizeof(long));
	if (tpos_of == NULL) {
		tool_error("out of memory");
		rc = -1;
		goto out;
	}
	for (k = 0; k < p.n; k++)
		if ((tpos_of[k] = ipos_find(tpos, truth->n, p.index[k], p.segment[k],
		    in->path, k, truth->path)) < 0) {
			rc = -1;
			goto out;
		}
	/* Skeletons can be rebuilt when both streams carry kfeat's layout
	 * (the truth's target group, not its "in." copy). */
	rebuild = feat_layout_from_header(&Lp, p.h, "", NULL) == FEAT_OK &&
	    feat_layout_from_header(&Lt, truth->h, "", NULL) == FEAT_OK &&
	    same_layout(&Lp, &Lt) && skel_from_layout(&sk, &Lt) == 0;
	if (rebuild && (rate = km_rate(in->path, p.rate > 0 ? p.rate : truth->rate,
	    o->rate)) < 0) {
		rc = -1;
		goto out;
	}
	contact_channels(p.h, pc);
	contact_channels(truth->h, tc);
	hascontacts = pc[0] >= 0 && pc[1] >= 0 && tc[0] >= 0 && tc[1] >= 0;
	met_direct_init(&m, rate);
	for (k = 0; k < p.n; k++) {
		const float *pv = p.val + (size_t)k * p.nch;
		const float *tv = truth->val + (size_t)tpos_of[k] * truth->nch;

		for (i = 0; i < nm; i++) {
			a[i] = pv[pch[i]];
			b[i] = tv[tch[i]];
		}
		met_direct_add_features(&m, nm, a, b, w);
		if (hascontacts && !rebuild) {
			int8_t cp[2], ct[2];

			for (i = 0; i < 2; i++) {
				cp[i] = met_contact_from_value(pv[pc[i]]);
				ct[i] = met_contact_from_value(tv[tc[i]]);
			}
			met_contacts_add(&m.contacts, cp, ct);
		}
	}
	if (rebuild && rebuild_metrics(&p, truth, tpos_of, &Lp, &Lt, &sk, &m) < 0) {
		rc = -1;
		goto out;
	}
	met_direct_result_get(&m, &r);
	km_row_begin(tb, o->name != NULL ? o->name : tool_name(in->path));
	km_row_add(tb, "frames", (double)p.n);
	km_row_add(tb, "channels", nm);
	km_row_add(tb, "mse", r.mse);
	km_row_add(tb, "mae", r.mae);
	km_row_add(tb, "wmse", r.wmse);
	if (rebuild)
		add_pose_columns(tb, &r, rate, 0);
	else {
		km_row_add(tb, "ca", r.accuracy);
		km_row_add(tb, "f1_l", r.f1[0]);
		km_row_add(tb, "f1_r", r.f1[1]);
	}
	rc = km_row_end(tb, in->path);
out:
	free(tpos_of);
	free(pch);
	free(tch);
	free(a);
	free(b);
	free(w);
	feats_free(&p);
	return rc;
}

int
km_direct(km_opts *o, int argc, char **argv)
{
	km_take truth, bones;
	km_feats ftruth;
	struct ipos *tpos = NULL;
	double ref[KSK_MAX_JOINTS];
	tool_in in;
	km_sink out;
	km_table tb;
	int kind, i, status = EXIT_SUCCESS, refused, open_out = 0;

	memset(&truth, 0, sizeof(truth));
	memset(&ftruth, 0, sizeof(ftruth));
	memset(&tb, 0, sizeof(tb));
	if (tool_in_open(&in, o->truth, 0) < 0)
		return EXIT_DATA;
	kind = ksk_header_kind(in.h);
	if (kind == KSK_KIND_SKELETON) {
		if (km_take_read(&truth, &in) < 0) {
			tool_in_close(&in);
			return EXIT_DATA;
		}
		tpos = ipos_build(truth.index, truth.segment, truth.n);
	} else if (kind == KSK_KIND_FEATURE) {
		if (feats_read(&ftruth, &in) < 0) {
			tool_in_close(&in);
			return EXIT_DATA;
		}
		tpos = ipos_build(ftruth.index, ftruth.segment, ftruth.n);
	} else {
		tool_header_error(o->truth, "a model, not a skeleton or feature stream");
		tool_in_close(&in);
		return EXIT_DATA;
	}
	tool_in_close(&in);
	if (tpos == NULL)
		goto fail;
	if (kind == KSK_KIND_SKELETON) {
		if (o->bones != NULL) {
			if (km_take_load(&bones, o->bones) < 0)
				goto fail;
			if (!km_same_joints(&bones, &truth)) {
				tool_header_error(o->bones, "joint set differs from that of '%s'",
				    tool_name(o->truth));
				km_take_free(&bones);
				goto fail;
			}
			i = mean_bones(&bones, ref);
			km_take_free(&bones);
			if (i < 0)
				goto fail;
		} else if (mean_bones(&truth, ref) < 0)
			goto fail;
		if (o->weights.n > 0)
			tool_warn("weights apply to feature streams only");
	} else if (o->bones != NULL) {
		tool_error("--bones needs skeleton streams");
		goto fail;
	} else if (o->contact_model != NULL) {
		tool_error("--contact-model needs skeleton streams (kfeat -i rebuilds them)");
		goto fail;
	}

	if ((tb.fp = km_sink_open(&out, o->output, &refused)) == NULL) {
		status = refused ? EXIT_USAGE : EXIT_DATA;
		goto done;
	}
	open_out = 1;
	for (i = 0; i < argc; i++) {
		int rc;

		if (tool_in_open(&in, argv[i], 0) < 0)
			goto fail;
		if (ksk_header_kind(in.h) != kind) {
			tool_header_error(argv[i], "not a %s stream like '%s'",
			    kind == KSK_KIND_SKELETON ? "skeleton" : "feature",
			    tool_name(o->truth));
			tool_in_close(&in);
			goto fail;
		}
		rc = kind == KSK_KIND_SKELETON ?
		    direct_skeleton(o, &tb, &truth, tpos, ref, &in) :
		    direct_features(o, &tb, &ftruth, tpos, &in);
		tool_in_close(&in);
		if (rc < 0)
			goto fail;
	}
	open_out = 0;
	if (km_sink_commit(&out) < 0)
		status = EXIT_DATA;
	goto done;
fail:
	status = EXIT_DATA;
done:
	if (open_out)
		km_sink_discard(&out);
	free(tpos);
	km_take_free(&truth);
	feats_free(&ftruth);
	return status;
}
