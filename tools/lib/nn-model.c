/* SPDX-License-Identifier: MIT */
/* nn-model.c - a net's model file: configuration metadata, tensors, read
 * into the net and written from it (see nn-model.h) */
#include <config.h>

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common.h"
#include "nn.h"
#include "nn-model.h"

#ifdef NN_DOUBLE
#define BF16_CHANGED() ((void)0)
#else
#include "blas.h"
/* The weights changed: blas-bf16.c's converted copies are stale. */
#define BF16_CHANGED() blas_bf16_changed()
#endif

int
nn_config_to_header(const nn_config *c, ksk_header *h)
{
	char buf[64];
	int rc = KSK_OK;

	/* Each setter runs only while the ones before it succeeded. */
#define SETS(key, v) (rc = rc != KSK_OK ? rc : ksk_header_set_meta(h, key, (v)))
#define SETI(key, v) (snprintf(buf, sizeof buf, "%d", (v)), SETS(key, buf))
#define SETD(key, v) (snprintf(buf, sizeof buf, "%.17g", (v)), SETS(key, buf))
	SETS("model.cell", nn_cell_name(c->cell));
	SETS("model.activation", nn_act_name(c->act));
	SETI("model.layers", c->layers);
	SETI("model.units", c->units);
	SETI("model.dense_layers", c->dense_layers);
	SETI("model.dense_units", c->dense_units);
	SETD("model.dropout", c->dropout);
	SETD("model.recurrent_dropout", c->rdropout);
	SETI("model.steps", c->steps);
	SETI("model.inputs", c->nin);
#undef SETS
#undef SETI
#undef SETD
	return rc == KSK_OK ? 0 : -1;
}

static int
meta_long(const ksk_header *h, const char *key, long min, long max, int *out,
    nn_model_err *e)
{
	const char *v = ksk_header_get_meta(h, key);
	char *end;
	long x;

	if (v == NULL) {
		nn_model_err_set(e, -1, "no '%s' in the metadata", key);
		return -1;
	}
	errno = 0;
	x = strtol(v, &end, 10);
	if (errno || end == v || *end != '\0' || x < min || x > max) {
		nn_model_err_set(e, -1, "bad '%s' value '%.40s'", key, v);
		return -1;
	}
	*out = (int)x;
	return 0;
}

static int
meta_double(const ksk_header *h, const char *key, double *out,
    nn_model_err *e)
{
	const char *v = ksk_header_get_meta(h, key);
	char *end;

	if (v == NULL) {
		nn_model_err_set(e, -1, "no '%s' in the metadata", key);
		return -1;
	}
	errno = 0;
	*out = strtod(v, &end);
	if (errno || end == v || *end != '\0' || !isfinite(*out)) {
		nn_model_err_set(e, -1, "bad '%s' value '%.40s'", key, v);
		return -1;
	}
	return 0;
}

static int
config_from_header(const ksk_header *h, nn_config *c, nn_model_err *e)
{
	const char *s;
	const char *bad;

	memset(c, 0, sizeof *c);
	if ((s = ksk_header_get_meta(h, "model.cell")) == NULL ||
	    (c->cell = nn_parse_cell(s)) < 0) {
		nn_model_err_set(e, -1, "no valid 'model.cell' in the metadata");
		return -1;
	}
	if ((s = ksk_header_get_meta(h, "model.activation")) == NULL ||
	    (c->act = nn_parse_act(s)) < 0) {
		nn_model_err_set(e, -1, "no valid 'model.activation' in the metadata");
		return -1;
	}
	if (meta_long(h, "model.layers", 1, NN_MAX_REC, &c->layers, e) < 0 ||
	    meta_long(h, "model.units", 1, NN_MAX_UNITS, &c->units, e) < 0 ||
	    meta_long(h, "model.dense_layers", 1, NN_MAX_DENSE, &c->dense_layers, e) < 0 ||
	    meta_long(h, "model.dense_units", 1, NN_MAX_UNITS, &c->dense_units, e) < 0 ||
	    meta_long(h, "model.steps", 1, NN_MAX_STEPS, &c->steps, e) < 0 ||
	    meta_long(h, "model.inputs", 1, KSK_MAX_CHANNELS, &c->nin, e) < 0 ||
	    meta_double(h, "model.dropout", &c->dropout, e) < 0 ||
	    meta_double(h, "model.recurrent_dropout", &c->rdropout, e) < 0)
		return -1;
	c->nout = ksk_header_channels(h);
	if ((bad = nn_config_check(c)) != NULL) {
		nn_model_err_set(e, -1, "bad model configuration: %s", bad);
		return -1;
	}
	return 0;
}

/* Model-file vectors other than the net's tensors. */
enum { V_LAYOUT, V_IN_MEAN, V_IN_STD, V_OUT_MEAN, V_OUT_STD, V_LOSS, V_ADAM_M,
    V_ADAM_V, NV };
static const char *const vec_name[NV] = { "layout.inputs", "norm.in.mean",
    "norm.in.std", "norm.out.mean", "norm.out.std", NN_LOSS_WEIGHTS,
    "adam.m", "adam.v" };

void
nn_model_free(nn_model *m)
{
	nn_net_free(&m->net);
	if (m->h != NULL)
		ksk_header_free(m->h);
	free(m->in_src);
	free(m->in_mean);
	free(m->in_std);
	free(m->out_mean);
	free(m->out_std);
	free(m->loss_w);
	memset(m, 0, sizeof *m);
}

/* Copies net tensor T into NT's place in M's parameters, checking its
 * shape and values; 0, or -1 with E's reason. */
static int
net_tensor(nn_model *m, const nn_tensor *nt, const ksk_tensor *t, long at,
    nn_model_err *e)
{
	size_t size = ksk_tensor_size(t), k;
	int rows = t->ndim == 2 ? (int)t->dim[0] : 1;

	if (t->ndim != nt->ndim || size != (size_t)nt->rows * nt->cols ||
	    rows != nt->rows) {
		nn_model_err_set(e, at, "tensor '%s' has the wrong shape", t->name);
		return -1;
	}
	for (k = 0; k < size; k++) {
		if (!isfinite(t->data[k])) {
			nn_model_err_set(e, at, "tensor '%s' is not finite", t->name);
			return -1;
		}
		/* Finite but huge weights overflow the forward pass into
		 * NaNs. */
		if (fabsf(t->data[k]) > NN_MAX_WEIGHT) {
			nn_model_err_set(e, at, "tensor '%s' element %zu is %g, beyond +-%g",
			    t->name, k, (double)t->data[k], (double)NN_MAX_WEIGHT);
			return -1;
		}
		m->net.theta[nt->off + k] = t->data[k];
	}
	BF16_CHANGED();
	return 0;
}

/* Index of the model-file vector called NAME, or -1. */
static int
vec_find(const char *name)
{
	int i;

	for (i = 0; i < NV; i++)
		if (strcmp(name, vec_name[i]) == 0)
			return i;
	return -1;
}

/*
 * Tensors read before the net is allocated: a header may declare a net of
 * up to NN_MAX_PARAMS parameters (hundreds of megabytes of buffers) in a
 * file of a few kilobytes, so the net is allocated only once the stream has
 * shown as many values as it has parameters, or refused at the end marker.
 */
typedef struct held_tensors {
	ksk_tensor *t;		/* copies; their data malloc'ed */
	int n, cap, next;	/* held, room, the next one read_tensors() takes */
	int ended;		/* the end marker came after them */
} held_tensors;

static void
held_free(held_tensors *hd)
{
	int i;

	for (i = 0; i < hd->n; i++)
		free((void *)hd->t[i].data);
	free(hd->t);
	memset(hd, 0, sizeof *hd);
}

/* Reads R's tensors into HD until they hold the NPARAM values of
 * configuration C or the end marker comes; the first 'rec0.kernel' (every
 * net's first tensor: inputs x gates * units) is checked on the way.  0, or
 * -1 with E's reason ("" for the reader's own error). */
static int
read_ahead(ksk_reader *r, const nn_config *c, double nparam,
    held_tensors *hd, nn_model_err *e)
{
	double total = 0;
	int rc, kernel_seen = 0;
	ksk_tensor t, *grown;
	float *copy;
	size_t size;

	while (total < nparam) {
		if ((rc = ksk_reader_next_tensor(r, &t)) < 0)
			return -1;
		if (rc == 0) {
			hd->ended = 1;
			break;
		}
		size = ksk_tensor_size(&t);
		if (!kernel_seen && strcmp(t.name, "rec0.kernel") == 0) {
			kernel_seen = 1;
			if (t.ndim != 2 || t.dim[0] != (uint32_t)c->nin ||
			    t.dim[1] != (uint32_t)(nn_gates(c->cell) * c->units)) {
				nn_model_err_set(e, hd->n, "tensor '%s' has the wrong shape",
				    t.name);
				return -1;
			}
		}
		if (hd->n == hd->cap) {	/* doubled: a file may hold many tiny tensors */
			int cap = hd->cap ? 2 * hd->cap : 16;

			if ((grown = realloc(hd->t, (size_t)cap * sizeof *grown)) == NULL) {
				nn_model_err_set(e, -1, "out of memory");
				return -1;
			}
			hd->t = grown;
			hd->cap = cap;
		}
		if ((copy = malloc((size ? size : 1) * sizeof *copy)) == NULL) {
			nn_model_err_set(e, -1, "out of memory");
			return -1;
		}
		memcpy(copy, t.data, size * sizeof *copy);
		t.data = copy;
		hd->t[hd->n++] = t;
		total += (double)size;
	}
	if (total < nparam) {
		nn_model_err_set(e, -1, "model of %.0f parameters, but its tensors "
		    "hold only %.0f values", nparam, total);
		return -1;
	}
	return 0;
}

/* The next tensor: HD's, then R's. */
static int
next_tensor(ksk_reader *r, held_tensors *hd, ksk_tensor *t)
{
	if (hd->next < hd->n) {
		*t = hd->t[hd->next++];
		return 1;
	}
	return hd->ended ? 0 : ksk_reader_next_tensor(r, t);
}

/* Reads R's tensors (HD's first) into M's net and VEC, to the end marker;
 * the index of the end marker goes to *END.  0, or -1 with E's reason (""
 * for the reader's own error). */
static int
read_tensors(nn_model *m, ksk_reader *r, held_tensors *hd, float **vec,
    const size_t *vlen, long *end, nn_model_err *e)
{
	unsigned char *seen;
	ksk_tensor t;
	long at;
	int rc = 0, i;

	if ((seen = calloc((size_t)m->net.ntensor + NV, 1)) == NULL) {
		nn_model_err_set(e, -1, "out of memory");
		return -1;
	}
	for (at = 0; (rc = next_tensor(r, hd, &t)) == 1; at++) {
		int ti = nn_find_tensor(&m->net, t.name), v = -1, slot;

		if (ti < 0 && (v = vec_find(t.name)) < 0)
			continue;	/* tensors of later versions */
		slot = ti >= 0 ? ti : m->net.ntensor + v;
		if (seen[slot]) {
			nn_model_err_set(e, at, "tensor '%s' twice", t.name);
			rc = -1;
			break;
		}
		seen[slot] = 1;
		if (ti >= 0 ? net_tensor(m, &m->net.tensor[ti], &t, at, e) < 0 :
		    nn_model_vec_copy(&t, vlen[v], &vec[v], at, e) < 0) {
			rc = -1;
			break;
		}
	}
	for (i = 0; rc == 0 && i < m->net.ntensor; i++)
		if (!seen[i]) {
			nn_model_err_set(e, at, "no tensor '%s'", m->net.tensor[i].name);
			rc = -1;
		}
	free(seen);
	*end = at;
	return rc < 0 ? -1 : 0;
}

/* Checks the vectors read (VEC, of configuration C) and moves them into
 * M; the index of the end marker, END, places the errors. */
static int
take_vectors(nn_model *m, const nn_config *c, float **vec, long end,
    nn_model_err *e)
{
	int i;

	for (i = 0; i < V_ADAM_M; i++)
		if (vec[i] == NULL) {
			nn_model_err_set(e, end, "no tensor '%s'", vec_name[i]);
			return -1;
		}
	if ((m->in_src = malloc((size_t)c->nin * sizeof *m->in_src)) == NULL) {
		nn_model_err_set(e, end, "out of memory");
		return -1;
	}
	for (i = 0; i < c->nin; i++) {
		float s = vec[V_LAYOUT][i];
		if (!(s >= 0 && s < c->nout) || s != (int)s) {
			nn_model_err_set(e, end, "bad 'layout.inputs' entry %d", i);
			return -1;
		}
		m->in_src[i] = (int)s;
		if (!(vec[V_IN_STD][i] >= NN_MIN_STD && vec[V_IN_STD][i] <= NN_MAX_STD) ||
		    !(fabsf(vec[V_IN_MEAN][i]) <= NN_MAX_STD)) {
			nn_model_err_set(e, end, "bad input standardisation");
			return -1;
		}
	}
	for (i = 0; i < c->nout; i++)
		if (!(vec[V_OUT_STD][i] >= NN_MIN_STD && vec[V_OUT_STD][i] <= NN_MAX_STD) ||
		    !(fabsf(vec[V_OUT_MEAN][i]) <= NN_MAX_STD) ||
		    !nn_model_loss_ok(vec[V_LOSS] + i, 1)) {
			nn_model_err_set(e, end, "bad output standardisation or loss weights");
			return -1;
		}
	if (vec[V_ADAM_M] != NULL && vec[V_ADAM_V] != NULL) {
		size_t k;
		if (nn_net_adam_init(&m->net) < 0) {
			nn_model_err_set(e, end, "out of memory");
			return -1;
		}
		for (k = 0; k < m->net.nparam; k++) {
			if (!(vec[V_ADAM_V][k] >= 0)) {
				nn_model_err_set(e, end, "tensor '%s' element %zu is negative",
				    vec_name[V_ADAM_V], k);
				return -1;
			}
			m->net.adam_m[k] = vec[V_ADAM_M][k];
			m->net.adam_v[k] = vec[V_ADAM_V][k];
		}
		m->have_adam = 1;
	}
	m->in_mean = vec[V_IN_MEAN];
	m->in_std = vec[V_IN_STD];
	m->out_mean = vec[V_OUT_MEAN];
	m->out_std = vec[V_OUT_STD];
	m->loss_w = vec[V_LOSS];
	vec[V_IN_MEAN] = vec[V_IN_STD] = vec[V_OUT_MEAN] = vec[V_OUT_STD] =
	    vec[V_LOSS] = NULL;
	return 0;
}

int
nn_model_read(nn_model *m, ksk_reader *r, int bmax, nn_model_err *e)
{
	const ksk_header *h = ksk_reader_header(r);
	nn_config c;
	size_t vlen[NV];
	float *vec[NV] = { NULL };
	held_tensors hd = { NULL, 0, 0, 0, 0 };
	long end;
	int i, rc = -1;

	memset(m, 0, sizeof *m);
	e->why[0] = '\0';
	e->tensor = -1;
	if (h == NULL)
		return -1;
	if (ksk_header_kind(h) != KSK_KIND_MODEL) {
		nn_model_err_set(e, -1, "not a model stream");
		return -1;
	}
	if (config_from_header(h, &c, e) < 0)
		return -1;
	if (nn_config_params(&c) > NN_MAX_PARAMS) {
		nn_model_err_set(e, -1, "model of %.0f parameters is over the limit of %d",
		    nn_config_params(&c), NN_MAX_PARAMS);
		return -1;
	}
	if (read_ahead(r, &c, nn_config_params(&c), &hd, e) < 0)
		goto out;
	if ((m->h = ksk_header_dup(h)) == NULL ||
	    nn_net_init(&m->net, &c, bmax) < 0) {
		nn_model_err_set(e, -1, "out of memory");
		goto out;
	}
	vlen[V_LAYOUT] = vlen[V_IN_MEAN] = vlen[V_IN_STD] = (size_t)c.nin;
	vlen[V_OUT_MEAN] = vlen[V_OUT_STD] = vlen[V_LOSS] = (size_t)c.nout;
	vlen[V_ADAM_M] = vlen[V_ADAM_V] = m->net.nparam;
	if (read_tensors(m, r, &hd, vec, vlen, &end, e) < 0)
		goto out;
	rc = take_vectors(m, &c, vec, end, e);
out:
	held_free(&hd);
	for (i = 0; i < NV; i++)
		free(vec[i]);
	if (rc < 0)
		nn_model_free(m);
	return rc;
}

static int
put_vec(ksk_writer *w, const char *name, const float *data, size_t n)
{
	ksk_tensor t;

	memset(&t, 0, sizeof t);
	snprintf(t.name, sizeof t.name, "%s", name);
	t.ndim = 1;
	t.dim[0] = (uint32_t)n;
	t.data = data;
	return ksk_writer_put_tensor(w, &t);
}

/* A float copy of N reals (the data itself in single precision). */
static const float *
as_float(const nn_real *x, size_t n, float **tmp)
{
#ifdef NN_DOUBLE
	size_t i;

	free(*tmp);
	if ((*tmp = malloc((n ? n : 1) * sizeof **tmp)) == NULL)
		return NULL;
	for (i = 0; i < n; i++)
		(*tmp)[i] = (float)x[i];
	return *tmp;
#else
	(void)tmp;
	(void)n;
	return x;
#endif
}

int
nn_model_write_tensors(const nn_model *m, ksk_writer *w, int adam)
{
	const nn_net *net = &m->net;
	float *tmp = NULL, *layout;
	const float *d;
	ksk_tensor t;
	int i, rc = KSK_OK;

	for (i = 0; i < net->ntensor && rc == KSK_OK; i++) {
		const nn_tensor *nt = &net->tensor[i];
		memset(&t, 0, sizeof t);
		snprintf(t.name, sizeof t.name, "%s", nt->name);
		t.ndim = nt->ndim;
		if (nt->ndim == 2) {
			t.dim[0] = (uint32_t)nt->rows;
			t.dim[1] = (uint32_t)nt->cols;
		} else
			t.dim[0] = (uint32_t)nt->cols;
		d = as_float(net->theta + nt->off, (size_t)nt->rows * nt->cols, &tmp);
		if (d == NULL) {
			rc = KSK_E_NOMEM;
			break;
		}
		t.data = d;
		rc = ksk_writer_put_tensor(w, &t);
	}
	if (rc != KSK_OK) {
		free(tmp);
		return rc;
	}
	if ((layout = malloc((size_t)net->c.nin * sizeof *layout)) == NULL) {
		free(tmp);
		return KSK_E_NOMEM;
	}
	for (i = 0; i < net->c.nin; i++)
		layout[i] = (float)m->in_src[i];
	rc = put_vec(w, "layout.inputs", layout, (size_t)net->c.nin);
	free(layout);
	if (rc == KSK_OK)
		rc = put_vec(w, "norm.in.mean", m->in_mean, (size_t)net->c.nin);
	if (rc == KSK_OK)
		rc = put_vec(w, "norm.in.std", m->in_std, (size_t)net->c.nin);
	if (rc == KSK_OK)
		rc = put_vec(w, "norm.out.mean", m->out_mean, (size_t)net->c.nout);
	if (rc == KSK_OK)
		rc = put_vec(w, "norm.out.std", m->out_std, (size_t)net->c.nout);
	if (rc == KSK_OK)
		rc = put_vec(w, NN_LOSS_WEIGHTS, m->loss_w, (size_t)net->c.nout);
	if (rc == KSK_OK && adam && net->adam_m != NULL) {
		if ((d = as_float(net->adam_m, net->nparam, &tmp)) == NULL)
			rc = KSK_E_NOMEM;
		else
			rc = put_vec(w, "adam.m", d, net->nparam);
		if (rc == KSK_OK) {
			if ((d = as_float(net->adam_v, net->nparam, &tmp)) == NULL)
				rc = KSK_E_NOMEM;
			else
				rc = put_vec(w, "adam.v", d, net->nparam);
		}
	}
	free(tmp);
	return rc;
}
