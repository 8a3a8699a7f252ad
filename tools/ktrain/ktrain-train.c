/* SPDX-License-Identifier: MIT */
/* ktrain-train.c - ktrain's dataset, training loop, model and checkpoint files */
#include <config.h>

#include <fnmatch.h>
#include <inttypes.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common.h"
#include "posemeta.h"
#include "featmap.h"
#include "ktrain.h"
#include "metrics.h"
#include "nn.h"
#include "nn-model.h"
#include "pairing.h"

/* Values a dataset may hold in memory (1 GiB of floats). */
#define KT_MAX_VALUES (1u << 28)

void
kt_data_free(kt_data *d)
{
	if (d->h != NULL)
		ksk_header_free(d->h);
	free(d->v);
	free(d->seg);
	free(d->index);
	free(d->time);
	free(d->in_ch);
	free(d->out_ch);
	free(d->in_src);
	free(d->win);
	memset(d, 0, sizeof *d);
}

/* D's inputs and targets (pairing.h); the arrays become D's. */
static int
layout(kt_data *d)
{
	pair_layout p;
	int rc = pair_split(d->h, &p);

	if (rc == PAIR_NOMEM) {
		tool_error("out of memory");
		return -1;
	}
	d->nch = p.nch;
	d->in_ch = p.in_ch;
	d->out_ch = p.out_ch;
	d->in_src = p.in_src;
	d->nin = p.nin;
	d->nout = p.nout;
	if (rc == PAIR_NO_TARGETS) {
		tool_header_error(d->path, "no target channels (all start with 'in.')");
		return -1;
	}
	if (rc == PAIR_UNPAIRED) {
		const char *name = pair_target_of(ksk_header_channel_name(d->h,
		    p.in_ch[p.bad]));
		tool_header_error(d->path, "input channel 'in.%s' has no "
		    "target channel '%s'", name, name);
		return -1;
	}
	return 0;
}

int
kt_data_load(kt_data *d, const char *path, int steps, size_t max_bytes)
{
	tool_in in;
	ksk_frame f;
	size_t cap = 0;
	int rc, i;

	memset(d, 0, sizeof *d);
	d->path = path;
	d->steps = steps;
	if (tool_in_open(&in, path, KSK_KIND_FEATURE) < 0)
		return -1;
	if ((d->h = ksk_header_dup(in.h)) == NULL) {
		tool_error("out of memory");
		goto bad;
	}
	if (ksk_header_channels(d->h) == 0) {
		tool_header_error(path, "no channels");
		goto bad;
	}
	if (layout(d) < 0)
		goto bad;
	ksk_frame_init(&f, in.h);
	while ((rc = tool_in_next(&in, &f)) == 1) {
		if ((size_t)d->nframes >= cap) {
			size_t ncap = cap ? 2 * cap : 1024;
			float *v;
			uint32_t *s;
			int64_t *ix, *tm;
			/* What a frame costs in all (KT_FRAME_BYTES), checked
			 * before allocating, so that a deflated stream cannot
			 * make ktrain take more than --max-memory. */
			size_t per = KT_FRAME_BYTES(d->nch), most = max_bytes / per;

			if (most > KT_MAX_VALUES / (size_t)d->nch)
				most = KT_MAX_VALUES / (size_t)d->nch;
			if (ncap > most) {
				ncap = most;
				if (ncap <= cap) {
					tool_frame_error(path, d->nframes,
					    "more than %zu frames of %zu bytes; raise "
					    "--max-memory (%zu MiB)", most, per,
					    max_bytes >> 20);
					goto bad;
				}
			}
			v = realloc(d->v, ncap * d->nch * sizeof *v);
			if (v != NULL)
				d->v = v;
			s = realloc(d->seg, ncap * sizeof *s);
			if (s != NULL)
				d->seg = s;
			ix = realloc(d->index, ncap * sizeof *ix);
			if (ix != NULL)
				d->index = ix;
			tm = realloc(d->time, ncap * sizeof *tm);
			if (tm != NULL)
				d->time = tm;
			if (v == NULL || s == NULL || ix == NULL || tm == NULL) {
				tool_error("out of memory");
				goto bad;
			}
			cap = ncap;
		}
		for (i = 0; i < d->nch; i++)
			if (!isfinite(f.values[i])) {
				tool_frame_error(path, d->nframes, "channel '%s' is "
				    "not finite", ksk_header_channel_name(d->h, i));
				goto bad;
			}
		memcpy(d->v + (size_t)d->nframes * d->nch, f.values,
		    (size_t)d->nch * sizeof *d->v);
		d->index[d->nframes] = f.index;
		d->time[d->nframes] = f.device_us;
		d->seg[d->nframes++] = f.segment;
	}
	if (rc < 0)
		goto bad;
	tool_in_close(&in);
	/* Windows: STEPS input frames and the target frame, one segment. */
	d->win = malloc((size_t)(d->nframes ? d->nframes : 1) * sizeof *d->win);
	if (d->win == NULL) {
		tool_error("out of memory");
		kt_data_free(d);
		return -1;
	}
	for (i = 0; i + steps < d->nframes; i++) {
		int k;
		for (k = 1; k <= steps; k++)
			if (d->seg[i + k] != d->seg[i])
				break;
		if (k > steps)
			d->win[d->nwin++] = i;
	}
	return 0;
bad:
	tool_in_close(&in);
	kt_data_free(d);
	return -1;
}

int
kt_data_same_layout(const kt_data *a, const kt_data *b)
{
	int i;

	if (a->nin != b->nin || a->nout != b->nout)
		goto differ;
	for (i = 0; i < a->nout; i++)
		if (strcmp(ksk_header_channel_name(a->h, a->out_ch[i]),
		    ksk_header_channel_name(b->h, b->out_ch[i])) != 0)
			goto differ;
	for (i = 0; i < a->nin; i++)
		if (a->in_src[i] != b->in_src[i])
			goto differ;
	return 0;
differ:
	tool_header_error(b->path, "channels differ from those of '%s'",
	    tool_name(a->path));
	return -1;
}

/* Thesis 8.2: the root's rotation and translation and the feet weigh
 * more; the weight 5 is ours (the thesis gives none). */
static const char *const default_weights[] = { "root.*=5", "rootvel.*=5",
    "*.l_foot.*=5", "*.r_foot.*=5" };
#define NDEFAULT (int)(sizeof default_weights / sizeof default_weights[0])

int
kt_loss_weights(const kt_opts *o, const kt_data *d, float *w)
{
	int i, j;

	for (j = 0; j < d->nout; j++)
		w[j] = 1;
	for (i = 0; i < NDEFAULT + o->nweights; i++) {
		const char *spec = i < NDEFAULT ? default_weights[i] :
		    o->weights[i - NDEFAULT];
		const char *eq = strrchr(spec, '=');
		char glob[256];
		double v;
		size_t n;

		if (eq == NULL || (n = (size_t)(eq - spec)) == 0 ||
		    n >= sizeof glob || parse_double(eq + 1, &v) < 0 || v < 0) {
			tool_error("invalid value '%s' for --weight: expected GLOB=W "
			    "with W >= 0", spec);
			return -1;
		}
		memcpy(glob, spec, n);
		glob[n] = '\0';
		for (j = 0; j < d->nout; j++)
			if (fnmatch(glob, ksk_header_channel_name(d->h, d->out_ch[j]),
			    0) == 0)
				w[j] = (float)v;
	}
	return 0;
}

void
kt_state_free(kt_state *st)
{
	free(st->history);
	free(st->log);
	memset(st, 0, sizeof *st);
}

static void
state_reset(kt_state *st, uint64_t seed)
{
	memset(st, 0, sizeof *st);
	rng_seed(&st->rng, seed);
	st->best = INFINITY;
	st->loss = st->val_loss = NAN;
}

static int
text_add(char **text, size_t *len, size_t *cap, const char *line)
{
	size_t n = strlen(line);

	if (*len + n + 2 > *cap) {
		size_t ncap = 2 * (*cap + n + 64);
		char *p = realloc(*text, ncap);
		if (p == NULL)
			return -1;
		*text = p;
		*cap = ncap;
	}
	memcpy(*text + *len, line, n);
	*len += n;
	(*text)[(*len)++] = '\n';
	(*text)[*len] = '\0';
	return 0;
}

static int
text_set(char **text, size_t *len, size_t *cap, const char *v)
{
	size_t n = strlen(v);

	if ((*text = malloc(n + 1)) == NULL)
		return -1;
	memcpy(*text, v, n + 1);
	*len = n;
	*cap = n + 1;
	return 0;
}

/*
 * The spread below which a channel counts as constant (standard deviation
 * 1): what a float's rounding or a sensor's resolution produces, not
 * motion.  Standardising such a channel would turn its noise into unit
 * variance that no net can predict.  Per unit: 0.01 mm, 0.01 mm per
 * 200 ms frame, 1e-5 rad, 1e-5 rad per 200 ms; 1e-6 otherwise; and never
 * below 1e-5 of the channel's mean magnitude.
 */
static double
spread_floor(const char *unit, double mean)
{
	double f = strcmp(unit, "mm") == 0 ? 1e-2 : strcmp(unit, "mm/ms") == 0 ?
	    5e-5 : strcmp(unit, "rad") == 0 ? 1e-5 : strcmp(unit, "rad/ms") == 0 ?
	    5e-8 : 1e-6;

	return fmax(f, 1e-5 * fabs(mean));
}

/* Mean and standard deviation of the marked frames' channels. */
static void
stats(const kt_data *d, const unsigned char *mark, const int *ch, int nch,
    float *mean, float *sd)
{
	int i, j;
	double n = 0;

	for (j = 0; j < nch; j++) {
		double s = 0, s2 = 0, mu, sigma;
		n = 0;
		for (i = 0; i < d->nframes; i++)
			if (mark[i]) {
				s += d->v[(size_t)i * d->nch + ch[j]];
				n++;
			}
		mu = n > 0 ? s / n : 0;
		for (i = 0; i < d->nframes; i++)
			if (mark[i]) {
				double e = d->v[(size_t)i * d->nch + ch[j]] - mu;
				s2 += e * e;
			}
		sigma = n > 0 ? sqrt(s2 / n) : 0;
		mean[j] = (float)mu;
		sd[j] = sigma > spread_floor(ksk_header_channel_unit(d->h, ch[j]), mu) ?
		    (float)sigma : 1;
	}
}

static const char *const model_keys[] = { "model.", "train.", "ckpt.", NULL };

static ksk_header *
model_header(const kt_data *d)
{
	ksk_header *h = ksk_header_new(KSK_KIND_MODEL);
	const char *names[KSK_MAX_JOINTS];
	int parents[KSK_MAX_JOINTS], i, n;

	if (h == NULL)
		return NULL;
	ksk_header_set_rate(h, ksk_header_rate(d->h));
	ksk_header_set_space(h, ksk_header_space(d->h));
	n = ksk_header_joints(d->h);
	for (i = 0; i < n; i++) {
		names[i] = ksk_header_joint_name(d->h, i);
		parents[i] = ksk_header_joint_parent(d->h, i);
	}
	if (n > 0 && ksk_header_set_joints(h, n, names, parents) < 0)
		goto bad;
	for (i = 0; i < d->nout; i++)
		if (ksk_header_add_channel(h,
		    ksk_header_channel_name(d->h, d->out_ch[i]),
		    ksk_header_channel_unit(d->h, d->out_ch[i])) < 0)
			goto bad;
	/* The model's own keys are written afresh by the caller. */
	if (tool_copy_meta(h, d->h, model_keys) != KSK_OK)
		goto bad;
	return h;
bad:
	ksk_header_free(h);
	return NULL;
}

int
kt_model_new(nn_model *m, kt_state *st, const kt_opts *o, nn_config c,
    const kt_data *d, const int32_t *tw, int ntw)
{
	unsigned char *mi = NULL, *mo = NULL;
	int i, k;

	memset(m, 0, sizeof *m);
	c.nin = d->nin;
	c.nout = d->nout;
	c.steps = d->steps;
	state_reset(st, o->seed);
	if (nn_net_init(&m->net, &c, o->batch) < 0 || nn_net_adam_init(&m->net) < 0 ||
	    (m->h = model_header(d)) == NULL ||
	    nn_config_to_header(&c, m->h) < 0)
		goto nomem;
	m->in_src = malloc((size_t)c.nin * sizeof *m->in_src);
	m->in_mean = malloc((size_t)c.nin * sizeof *m->in_mean);
	m->in_std = malloc((size_t)c.nin * sizeof *m->in_std);
	m->out_mean = malloc((size_t)c.nout * sizeof *m->out_mean);
	m->out_std = malloc((size_t)c.nout * sizeof *m->out_std);
	m->loss_w = malloc((size_t)c.nout * sizeof *m->loss_w);
	mi = calloc((size_t)d->nframes + 1, 1);
	mo = calloc((size_t)d->nframes + 1, 1);
	if (m->in_src == NULL || m->in_mean == NULL || m->in_std == NULL ||
	    m->out_mean == NULL || m->out_std == NULL || m->loss_w == NULL ||
	    mi == NULL || mo == NULL)
		goto nomem;
	memcpy(m->in_src, d->in_src, (size_t)c.nin * sizeof *m->in_src);
	for (i = 0; i < ntw; i++) {
		for (k = 0; k < d->steps; k++)
			mi[tw[i] + k] = 1;
		mo[tw[i] + d->steps] = 1;
	}
	stats(d, mi, d->in_ch, d->nin, m->in_mean, m->in_std);
	stats(d, mo, d->out_ch, d->nout, m->out_mean, m->out_std);
	free(mi);
	free(mo);
	if (kt_loss_weights(o, d, m->loss_w) < 0) {
		nn_model_free(m);
		return -1;
	}
	nn_net_init_weights(&m->net, &st->rng);
	return 0;
nomem:
	free(mi);
	free(mo);
	nn_model_free(m);
	tool_error("out of memory for the net");
	return -1;
}

/* The standardised inputs and targets of every frame of D. */
typedef struct kt_std {
	nn_real *x, *y, *w;
} kt_std;

static int
std_make(kt_std *s, const nn_model *m, const kt_data *d)
{
	size_t i;
	int j;

	s->x = malloc(((size_t)d->nframes * d->nin + 1) * sizeof *s->x);
	s->y = malloc(((size_t)d->nframes * d->nout + 1) * sizeof *s->y);
	s->w = malloc((size_t)d->nout * sizeof *s->w);
	if (s->x == NULL || s->y == NULL || s->w == NULL) {
		free(s->x);
		free(s->y);
		free(s->w);
		tool_error("out of memory");
		return -1;
	}
	for (i = 0; i < (size_t)d->nframes; i++) {
		const float *v = d->v + i * d->nch;
		for (j = 0; j < d->nin; j++)
			s->x[i * d->nin + j] = (v[d->in_ch[j]] - m->in_mean[j]) /
			    m->in_std[j];
		for (j = 0; j < d->nout; j++)
			s->y[i * d->nout + j] = (v[d->out_ch[j]] - m->out_mean[j]) /
			    m->out_std[j];
	}
	for (j = 0; j < d->nout; j++)
		s->w[j] = m->loss_w[j];
	return 0;
}

static void
std_free(kt_std *s)
{
	free(s->x);
	free(s->y);
	free(s->w);
}

/* Copies windows IDX[0..B) into the net's input and TARGET. */
static void
gather(nn_net *net, const kt_std *s, const kt_data *d, const int32_t *idx,
    int b, nn_real *target)
{
	int t, w, T = d->steps;

	for (t = 0; t < T; t++)
		for (w = 0; w < b; w++)
			memcpy(nn_input_row(net, b, t, w),
			    s->x + (size_t)(idx[w] + t) * d->nin,
			    (size_t)d->nin * sizeof *s->x);
	for (w = 0; w < b; w++)
		memcpy(target + (size_t)w * d->nout,
		    s->y + (size_t)(idx[w] + T) * d->nout,
		    (size_t)d->nout * sizeof *s->y);
}

/*
 * The direct metrics of thesis 7.1 on the validation windows, when the
 * targets are kfeat's features: each of the last input frame, the
 * prediction and the truth is rebuilt into a skeleton on its own (root
 * and yaw from the absolute channels, joints from the positions), and
 * metrics.h compares them.  Bone lengths for LLE are the validation
 * truths' average.
 */
typedef struct kt_metrics {
	int ok;
	feat_layout L;
	met_skel sk;
	double rate;
	double ref[KSK_MAX_JOINTS];
	int have_ref;
	float *pv;			/* nout: a destandardised prediction */
	ksk_frame fl, fp, ft;
	met_direct_result r;
} kt_metrics;

static void
metrics_init(kt_metrics *mt, const nn_model *m)
{
	ksk_header *sh;

	memset(mt, 0, sizeof *mt);
	mt->r.accuracy = mt->r.fse = mt->r.lle = mt->r.tbmse = mt->r.tbe = NAN;
	if (feat_layout_from_header(&mt->L, m->h, "", NULL) != FEAT_OK ||
	    (sh = feat_skeleton_header(&mt->L, 5)) == NULL)
		return;
	if (met_skel_from_header(&mt->sk, sh) == 0 &&
	    (mt->pv = malloc((size_t)m->net.c.nout * sizeof *mt->pv)) != NULL) {
		ksk_frame_init(&mt->fl, sh);
		ksk_frame_init(&mt->fp, sh);
		ksk_frame_init(&mt->ft, sh);
		mt->rate = ksk_header_rate(m->h) > 0 ? ksk_header_rate(m->h) : 5;
		mt->ok = 1;
	}
	ksk_header_free(sh);
}

static int
rebuild(const feat_layout *L, const float *v, ksk_frame *f)
{
	static const feat_blend abs_blend = { 1, 1, 1 };
	feat_inv inv;

	feat_inv_init(&inv, L, &abs_blend);
	feat_inv_start(&inv, v3(0, 0, 0), 0);
	return feat_inverse(&inv, v, 0, 0, f);
}

static const float *
out_row(const kt_data *d, int frame, float *buf)
{
	int j;

	for (j = 0; j < d->nout; j++)
		buf[j] = d->v[(size_t)frame * d->nch + d->out_ch[j]];
	return buf;
}

/* Average bone lengths of the truths of windows VW. */
static void
metrics_ref(kt_metrics *mt, const kt_data *d, const int32_t *vw, int nvw)
{
	double len[KSK_MAX_JOINTS];
	int i, b, n = 0;

	memset(mt->ref, 0, sizeof mt->ref);
	for (i = 0; i < nvw; i++) {
		if (rebuild(&mt->L, out_row(d, vw[i] + d->steps, mt->pv), &mt->ft) != FEAT_OK)
			continue;
		met_bone_lengths(&mt->sk, (const float (*)[3])mt->ft.view[0].joint, len);
		for (b = 0; b < mt->sk.nbones; b++)
			mt->ref[b] += len[b];
		n++;
	}
	for (b = 0; b < mt->sk.nbones; b++)
		mt->ref[b] = n > 0 ? mt->ref[b] / n : 0;
	mt->have_ref = n > 0;
}

static double
eval_std(nn_model *m, const kt_std *s, const kt_data *d, const int32_t *vw,
    int nvw, nn_real *target, kt_metrics *mt)
{
	nn_net *net = &m->net;
	met_direct md;
	float *lastv = NULL;
	double sum = 0;
	int i, b, w, j;

	if (mt != NULL)
		mt->r.accuracy = mt->r.fse = mt->r.lle = mt->r.tbmse = mt->r.tbe = NAN;
	if (nvw == 0)
		return NAN;
	if (mt != NULL && mt->ok) {
		if (!mt->have_ref)
			metrics_ref(mt, d, vw, nvw);
		met_direct_init(&md, mt->rate);
		lastv = malloc((size_t)d->nout * sizeof *lastv);
	}
	nn_no_masks(net);
	for (i = 0; i < nvw; i += b) {
		b = nvw - i < net->bmax ? nvw - i : net->bmax;
		gather(net, s, d, vw + i, b, target);
		nn_forward(net, b);
		sum += nn_loss(net, b, target, s->w, NULL) * b;
		for (w = 0; lastv != NULL && w < b; w++) {
			const nn_real *y = net->y + (size_t)w * d->nout;
			for (j = 0; j < d->nout; j++)
				mt->pv[j] = (float)(y[j] * m->out_std[j] + m->out_mean[j]);
			if (rebuild(&mt->L, mt->pv, &mt->fp) != FEAT_OK ||
			    rebuild(&mt->L, out_row(d, vw[i + w] + d->steps - 1, lastv),
			    &mt->fl) != FEAT_OK ||
			    rebuild(&mt->L, out_row(d, vw[i + w] + d->steps, lastv),
			    &mt->ft) != FEAT_OK)
				continue;
			met_direct_add_pose(&md, &mt->sk,
			    (const float (*)[3])mt->fl.view[0].joint, mt->fl.contact,
			    (const float (*)[3])mt->fp.view[0].joint, mt->fp.contact,
			    (const float (*)[3])mt->ft.view[0].joint, mt->ft.contact,
			    mt->have_ref ? mt->ref : NULL);
		}
	}
	if (lastv != NULL) {
		met_direct_result_get(&md, &mt->r);
		free(lastv);
	}
	return sum / nvw;
}

static void
clock_text(char *buf, size_t n, double s)
{
	long t = s > 0 && s < 1e8 ? (long)(s + 0.5) : 0;

	snprintf(buf, n, "%ld:%02ld:%02ld", t / 3600, t / 60 % 60, t % 60);
}

static int
write_log(const kt_opts *o, const kt_state *st)
{
	tool_out *out = tool_out_open(o->log, 0, 1);

	if (out == NULL)
		return -1;
	fputs("epoch\tstep\tlr\tloss\tval_loss\tcontact_acc\tfse_mm2\t"
	    "lle_mm2\ttbmse_mm2\ttbe_mm2\tseconds\n", tool_out_fp(out));
	if (st->log != NULL)
		fputs(st->log, tool_out_fp(out));
	return tool_out_commit(out);
}

/* The weights only (no Adam state) of every --keep-every epoch and of
 * the last, named so that a glob lists them in order. */
static int
keep_epoch(const nn_model *m, const kt_state *st, const kt_opts *o)
{
	char path[4096];

	if (o->keep_every <= 0 || (st->epoch % o->keep_every != 0 &&
	    st->epoch < o->epochs && !st->stopped))
		return 0;
	if (snprintf(path, sizeof path, "%s/epoch-%04d.ksm", o->keep_dir,
	    st->epoch) >= (int)sizeof path) {
		tool_error("%s: --keep-dir path too long", o->keep_dir);
		return -1;
	}
	return kt_model_save(m, st, o, path, 1, 0);
}

int
kt_train(nn_model *m, kt_state *st, const kt_opts *o, const kt_data *d,
    const int32_t *tw, int ntw, const kt_data *vd, const int32_t *vw, int nvw)
{
	nn_net *net = &m->net;
	int32_t *perm = NULL;
	nn_real *target = NULL, *dy = NULL;
	kt_std s, vs;
	kt_metrics mt;
	int rc = -1, i, b, nb;
	double t0, tlast = 0;
	int64_t done = 0;

	if (ntw == 0) {
		tool_error("%s: no training windows", tool_name(d->path));
		return -1;
	}
	metrics_init(&mt, m);
	if (std_make(&s, m, d) < 0) {
		free(mt.pv);
		return -1;
	}
	if (vd != NULL && vd != d && std_make(&vs, m, vd) < 0) {
		std_free(&s);
		return -1;
	}
	perm = malloc((size_t)ntw * sizeof *perm);
	target = malloc((size_t)net->bmax * d->nout * sizeof *target);
	dy = malloc((size_t)net->bmax * d->nout * sizeof *dy);
	if (perm == NULL || target == NULL || dy == NULL) {
		tool_error("out of memory");
		goto out;
	}
	nb = (ntw + net->bmax - 1) / net->bmax;
	t0 = tool_now();
	while (st->epoch < o->epochs && !st->stopped) {
		double sum = 0, e0 = tool_now();
		char line[256], lline[300];

		for (i = 0; i < ntw; i++)
			perm[i] = tw[i];
		for (i = ntw - 1; i > 0; i--) {
			int j = (int)(rng_next(&st->rng) % (uint64_t)(i + 1));
			int32_t tmp = perm[i];
			perm[i] = perm[j];
			perm[j] = tmp;
		}
		for (i = 0; i < ntw; i += b) {
			double l;
			b = ntw - i < net->bmax ? ntw - i : net->bmax;
			nn_draw_masks(net, b, &st->rng);
			gather(net, &s, d, perm + i, b, target);
			nn_forward(net, b);
			l = nn_loss(net, b, target, s.w, dy);
			nn_backward_adam(net, b, dy, &o->adam, st->step);
			st->step++;
			sum += l * b;
			done += b;
			if (o->progress && tool_now() - tlast > 0.5) {
				double el = tool_now() - t0, rate = done / (el > 0 ? el : 1);
				double left = ((double)(o->epochs - st->epoch) * ntw -
				    (i + b)) / rate;
				char eta[32];
				clock_text(eta, sizeof eta, left);
				fprintf(stderr, "\r%s: epoch %d/%d batch %d/%d loss %.5g "
				    "%.0f samples/s eta %s  ", progname, st->epoch + 1,
				    o->epochs, i / net->bmax + 1, nb, sum / (i + b),
				    rate, eta);
				tlast = tool_now();
			}
		}
		st->loss = sum / ntw;
		if (vd != NULL && vd != d)
			st->val_loss = eval_std(m, &vs, vd, vw, nvw, target, &mt);
		else
			st->val_loss = eval_std(m, &s, d, vw, nvw, target, &mt);
		if (!isfinite(st->loss)) {
			if (o->progress)
				fputc('\n', stderr);
			tool_error("%s: epoch %d: the loss is not finite (%g); lower "
			    "--lr", tool_name(d->path), st->epoch + 1, st->loss);
			goto out;
		}
		st->epoch++;
		snprintf(line, sizeof line, "%d\t%" PRId64 "\t%.9g\t%.9g\t%.9g"
		    "\t%.6g\t%.6g\t%.6g\t%.6g\t%.6g", st->epoch, st->step,
		    nn_adam_lr(&o->adam, st->step - 1), st->loss, st->val_loss,
		    mt.r.accuracy, mt.r.fse, mt.r.lle, mt.r.tbmse, mt.r.tbe);
		snprintf(lline, sizeof lline, "%s\t%.3f", line, tool_now() - e0);
		if (text_add(&st->history, &st->hlen, &st->hcap, line) < 0 ||
		    text_add(&st->log, &st->llen, &st->lcap, lline) < 0) {
			tool_error("out of memory");
			goto out;
		}
		/* EarlyStopping on the training loss, Keras' rule. */
		if (st->loss < st->best - o->min_delta) {
			st->best = st->loss;
			st->wait = 0;
		} else if (++st->wait >= o->patience)
			st->stopped = 1;
		if (o->log != NULL && write_log(o, st) < 0)
			goto out;
		if (o->checkpoint != NULL &&
		    kt_model_save(m, st, o, o->checkpoint, 1, 1) < 0)
			goto out;
		if (keep_epoch(m, st, o) < 0)
			goto out;
	}
	rc = 0;
out:
	if (o->progress && done > 0)
		fputc('\n', stderr);
	std_free(&s);
	if (vd != NULL && vd != d)
		std_free(&vs);
	free(mt.pv);
	free(perm);
	free(target);
	free(dy);
	return rc;
}

/* The settings and the history of the run (train.*), and with CKPT the
 * state a resumed run needs (ckpt.*), in H; the first failure is
 * returned and the settings after it are skipped. */
static int
save_meta(ksk_header *h, const kt_state *st, const kt_opts *o, int ckpt)
{
	char wbuf[4096];
	size_t wl = 0;
	int rc = KSK_OK, i;

#define SET(call) (rc = rc != KSK_OK ? rc : (call))
	/* A resumed run's header still has the checkpoint's state. */
	for (i = ksk_header_meta_count(h) - 1; i >= 0; i--) {
		char key[KSK_MAX_NAME + 1];
		snprintf(key, sizeof key, "%s", ksk_header_meta_key(h, i));
		if (strncmp(key, "ckpt.", 5) == 0)
			SET(ksk_header_set_meta(h, key, NULL));
	}
	SET(meta_set_fmt(h, "train.batch", "%d", o->batch));
	SET(meta_set_fmt(h, "train.epochs", "%d", o->epochs));
	SET(meta_set_fmt(h, "train.patience", "%d", o->patience));
	SET(meta_set_fmt(h, "train.min_delta", "%.17g", o->min_delta));
	SET(meta_set_fmt(h, "train.lr", "%.17g", o->adam.lr));
	SET(meta_set_fmt(h, "train.decay_rate", "%.17g", o->adam.decay_rate));
	SET(meta_set_fmt(h, "train.decay_steps", "%.17g", o->adam.decay_steps));
	SET(meta_set_fmt(h, "train.beta1", "%.17g", o->adam.beta1));
	SET(meta_set_fmt(h, "train.beta2", "%.17g", o->adam.beta2));
	SET(meta_set_fmt(h, "train.epsilon", "%.17g", o->adam.eps));
	SET(meta_set_fmt(h, "train.seed", "%" PRIu64, o->seed));
	SET(meta_set_fmt(h, "train.epochs_run", "%d", st->epoch));
	SET(meta_set_fmt(h, "train.steps_run", "%" PRId64, st->step));
	SET(meta_set_fmt(h, "train.loss", "%.9g", st->loss));
	SET(meta_set_fmt(h, "train.val_loss", "%.9g", st->val_loss));
	SET(meta_set_fmt(h, "train.early_stopped", "%d", st->stopped));
	for (i = 0; i < o->nweights; i++) {
		int n = snprintf(wbuf + wl, sizeof wbuf - wl, "%s%s",
		    i ? " " : "", o->weights[i]);
		if (n < 0 || (size_t)n >= sizeof wbuf - wl)
			break;
		wl += (size_t)n;
	}
	wbuf[wl] = '\0';
	/* The --weight options as given; the weights themselves are the
	 * loss.weights tensor. */
	SET(ksk_header_set_meta(h, "train.weights", wbuf));
	SET(ksk_header_set_meta(h, "train.history", st->history ? st->history : ""));
	if (ckpt) {
		SET(ksk_header_set_meta(h, "ckpt.log", st->log ? st->log : ""));
		SET(meta_set_fmt(h, "ckpt.epoch", "%d", st->epoch));
		SET(meta_set_fmt(h, "ckpt.step", "%" PRId64, st->step));
		SET(meta_set_fmt(h, "ckpt.rng", "%016" PRIx64 " %016" PRIx64
		    " %016" PRIx64 " %016" PRIx64, st->rng.s[0], st->rng.s[1],
		    st->rng.s[2], st->rng.s[3]));
		SET(meta_set_fmt(h, "ckpt.best", "%a", st->best));
		SET(meta_set_fmt(h, "ckpt.wait", "%d", st->wait));
		SET(meta_set_fmt(h, "ckpt.stopped", "%d", st->stopped));
		SET(meta_set_fmt(h, "ckpt.loss", "%a", st->loss));
		SET(meta_set_fmt(h, "ckpt.val_loss", "%a", st->val_loss));
	}
#undef SET
	return rc;
}

int
kt_model_save(const nn_model *m, const kt_state *st, const kt_opts *o,
    const char *path, int force, int ckpt)
{
	ksk_header *h = ksk_header_dup(m->h);
	tool_out *out;
	ksk_writer *w;

	if (h == NULL) {
		tool_error("out of memory");
		return -1;
	}
	if (save_meta(h, st, o, ckpt) != KSK_OK) {
		ksk_header_free(h);
		tool_error("cannot set the model's metadata");
		return -1;
	}
	if ((out = tool_out_open(path, 1, force)) == NULL) {
		ksk_header_free(h);
		return -1;
	}
	if ((w = tool_writer_open(out, h, 0)) == NULL) {
		ksk_header_free(h);
		tool_out_discard(out);
		return -1;
	}
	ksk_header_free(h);
	if (nn_model_write_tensors(m, w, ckpt) != KSK_OK) {
		tool_writer_error(tool_out_name(out), w);
		tool_writer_discard(w, out);
		return -1;
	}
	return tool_writer_finish(w, out);
}

static int
ckpt_meta(const ksk_header *h, const char *key, const char **v,
    const char *path)
{
	if ((*v = ksk_header_get_meta(h, key)) == NULL) {
		tool_header_error(path, "not a checkpoint: no '%s'", key);
		return -1;
	}
	return 0;
}

int
kt_checkpoint_load(nn_model *m, kt_state *st, const char *path, int bmax)
{
	tool_in in;
	nn_model_err err;
	const char *v;
	const ksk_header *h;
	long x;
	char *end;

	memset(st, 0, sizeof *st);
	if (tool_in_open(&in, path, KSK_KIND_MODEL) < 0)
		return -1;
	h = in.h;
	if (ckpt_meta(h, "ckpt.epoch", &v, path) < 0)
		goto bad;
	if (parse_long(v, &x) < 0 || x < 0 || x > 1000000)
		goto badval;
	st->epoch = (int)x;
	if (ckpt_meta(h, "ckpt.step", &v, path) < 0)
		goto bad;
	if (parse_long(v, &x) < 0 || x < 0)
		goto badval;
	st->step = x;
	if (ckpt_meta(h, "ckpt.wait", &v, path) < 0)
		goto bad;
	if (parse_long(v, &x) < 0 || x < 0)
		goto badval;
	st->wait = (int)x;
	if (ckpt_meta(h, "ckpt.stopped", &v, path) < 0)
		goto bad;
	st->stopped = strcmp(v, "1") == 0;
	if (ckpt_meta(h, "ckpt.rng", &v, path) < 0)
		goto bad;
	if (sscanf(v, "%" SCNx64 " %" SCNx64 " %" SCNx64 " %" SCNx64,
	    &st->rng.s[0], &st->rng.s[1], &st->rng.s[2], &st->rng.s[3]) != 4)
		goto badval;
	if (ckpt_meta(h, "ckpt.best", &v, path) < 0)
		goto bad;
	st->best = strtod(v, &end);
	if (end == v)
		goto badval;
	if ((v = ksk_header_get_meta(h, "ckpt.loss")) != NULL)
		st->loss = strtod(v, NULL);
	if ((v = ksk_header_get_meta(h, "ckpt.val_loss")) != NULL)
		st->val_loss = strtod(v, NULL);
	if (((v = ksk_header_get_meta(h, "train.history")) != NULL &&
	    text_set(&st->history, &st->hlen, &st->hcap, v) < 0) ||
	    ((v = ksk_header_get_meta(h, "ckpt.log")) != NULL &&
	    text_set(&st->log, &st->llen, &st->lcap, v) < 0)) {
		tool_error("out of memory");
		goto bad;
	}
	if (nn_model_read(m, in.r, bmax, &err) < 0) {
		nn_model_error(path, in.r, &err);
		goto bad;
	}
	if (!m->have_adam) {
		tool_header_error(path, "not a checkpoint: no adam state");
		nn_model_free(m);
		goto bad;
	}
	tool_in_close(&in);
	return 0;
badval:
	tool_header_error(path, "bad checkpoint value '%.40s'", v);
bad:
	tool_in_close(&in);
	kt_state_free(st);
	return -1;
}
