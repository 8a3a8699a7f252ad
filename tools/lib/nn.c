/* SPDX-License-Identifier: MIT */
/* nn.c - recurrent nets: forward, backward, Adam, Keras initialisers (the
 * model file is nn-model.c) */
#include <config.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "blas.h"
#include "nn.h"
#include "nn-cell.h"

#ifdef NN_DOUBLE
#define GEMM blas_dgemm
#define RSQRT sqrt
#define BF16_WEIGHTS(net) ((void)(net))
#define BF16_CHANGED() ((void)0)
#else
#define GEMM blas_sgemm
#define RSQRT sqrtf
/* The weights, for blas-bf16.c's converted copies: named before each
 * pass, and said to have changed wherever they are written. */
#define BF16_WEIGHTS(net) blas_bf16_weights((net)->theta, (net)->nparam)
#define BF16_CHANGED() blas_bf16_changed()
#endif

const char *
nn_cell_name(int cell)
{
	return cell == NN_LSTM ? "lstm" : cell == NN_GRU ? "gru" : "rnn";
}

const char *
nn_act_name(int act)
{
	return act == NN_RELU ? "relu" : "tanh";
}

int
nn_parse_cell(const char *s)
{
	if (strcmp(s, "rnn") == 0 || strcmp(s, "simplernn") == 0)
		return NN_RNN;
	if (strcmp(s, "lstm") == 0)
		return NN_LSTM;
	if (strcmp(s, "gru") == 0)
		return NN_GRU;
	return -1;
}

int
nn_parse_act(const char *s)
{
	if (strcmp(s, "tanh") == 0)
		return NN_TANH;
	if (strcmp(s, "relu") == 0)
		return NN_RELU;
	return -1;
}

int
nn_gates(int cell)
{
	return cell == NN_LSTM ? 4 : cell == NN_GRU ? 3 : 1;
}

const char *
nn_config_check(const nn_config *c)
{
	if (c->cell < NN_RNN || c->cell > NN_GRU)
		return "unknown cell type";
	if (c->act != NN_TANH && c->act != NN_RELU)
		return "unknown activation";
	if (c->layers < 1 || c->layers > NN_MAX_REC)
		return "recurrent layers must be 1 or 2";
	if (c->dense_layers < 1 || c->dense_layers > NN_MAX_DENSE)
		return "dense layers must be 1 or 2";
	if (c->units < 1 || c->units > NN_MAX_UNITS ||
	    c->dense_units < 1 || c->dense_units > NN_MAX_UNITS)
		return "units out of range";
	if (!(c->dropout >= 0 && c->dropout < 1) ||
	    !(c->rdropout >= 0 && c->rdropout < 1))
		return "dropout must be in [0, 1)";
	if (c->steps < 1 || c->steps > NN_MAX_STEPS)
		return "window length out of range";
	if (c->nin < 1 || c->nin > KSK_MAX_CHANNELS ||
	    c->nout < 1 || c->nout > KSK_MAX_CHANNELS)
		return "feature count out of range";
	return NULL;
}

/*
 * Allocation.
 */
static nn_real *
zalloc(size_t n, int *fail)
{
	nn_real *p;

	if (n == 0)
		return NULL;
	p = calloc(n, sizeof *p);
	if (p == NULL)
		*fail = 1;
	return p;
}

static void
add_tensor(nn_net *net, const char *name, size_t *off, int ndim, int rows,
    int cols)
{
	nn_tensor *t = &net->tensor[net->ntensor++];

	snprintf(t->name, sizeof t->name, "%s", name);
	t->off = *off;
	t->ndim = ndim;
	t->rows = rows;
	t->cols = cols;
	*off += (size_t)rows * cols;
}

/* The tensors of C in NET (names, offsets, shapes) and nparam. */
static void
net_layout(nn_net *net, const nn_config *c)
{
	int l, k, G = nn_gates(c->cell), H = c->units;
	size_t off = 0;
	char name[32];

	net->c = *c;
	for (l = 0; l < c->layers; l++) {
		int in = l == 0 ? c->nin : H;
		net->rec[l].in = in;
		snprintf(name, sizeof name, "rec%d.kernel", l);
		add_tensor(net, name, &off, 2, in, G * H);
		snprintf(name, sizeof name, "rec%d.recurrent_kernel", l);
		add_tensor(net, name, &off, 2, H, G * H);
		snprintf(name, sizeof name, "rec%d.bias", l);
		if (c->cell == NN_GRU)
			add_tensor(net, name, &off, 2, 2, G * H);
		else
			add_tensor(net, name, &off, 1, 1, G * H);
	}
	for (k = 0; k <= c->dense_layers; k++) {
		int in = k == 0 ? H : c->dense_units;
		int out = k == c->dense_layers ? c->nout : c->dense_units;
		net->dense[k].in = in;
		net->dense[k].out = out;
		if (k == c->dense_layers)
			snprintf(name, sizeof name, "out.kernel");
		else
			snprintf(name, sizeof name, "dense%d.kernel", k);
		add_tensor(net, name, &off, 2, in, out);
		if (k == c->dense_layers)
			snprintf(name, sizeof name, "out.bias");
		else
			snprintf(name, sizeof name, "dense%d.bias", k);
		add_tensor(net, name, &off, 1, 1, out);
	}
	net->nparam = off;
}

/* Points the layers' weights and gradients into theta and grad. */
static void
net_bind(nn_net *net)
{
	const nn_config *c = &net->c;
	int l, k;

	for (l = 0, k = 0; l < c->layers; l++, k += 3) {
		nn_rec *r = &net->rec[l];
		r->W = net->theta + net->tensor[k].off;
		r->U = net->theta + net->tensor[k + 1].off;
		r->b = net->theta + net->tensor[k + 2].off;
		r->gW = net->grad + net->tensor[k].off;
		r->gU = net->grad + net->tensor[k + 1].off;
		r->gb = net->grad + net->tensor[k + 2].off;
	}
	for (k = 0; k <= c->dense_layers; k++) {
		int t = 3 * c->layers + 2 * k;
		nn_dense *d = &net->dense[k];
		d->W = net->theta + net->tensor[t].off;
		d->b = net->theta + net->tensor[t + 1].off;
		d->gW = net->grad + net->tensor[t].off;
		d->gb = net->grad + net->tensor[t + 1].off;
	}
}

/* The work buffers of forward and backward for batches of net->bmax. */
static void
net_alloc_work(nn_net *net, int *fail)
{
	const nn_config *c = &net->c;
	int l, k, G = nn_gates(c->cell), H = c->units, bmax = net->bmax;
	size_t n = (size_t)c->steps * bmax;

	for (l = 0; l < c->layers; l++) {
		nn_rec *r = &net->rec[l];
		struct nn_recwork *w = &net->rw[l];
		if (l == 0)
			w->x = zalloc(n * r->in, fail);
		if (c->dropout > 0) {
			w->xm = zalloc(G * n * r->in, fail);
			w->mx = zalloc((size_t)G * bmax * r->in, fail);
		}
		if (c->rdropout > 0) {
			w->hm = zalloc(G * n * H, fail);
			w->mh = zalloc((size_t)G * bmax * H, fail);
		}
		w->a = zalloc(n * G * H, fail);
		w->dz = zalloc(n * G * H, fail);
		if (c->cell == NN_GRU) {
			w->rz = zalloc(n * G * H, fail);
			w->drz = zalloc(n * G * H, fail);
		}
		if (c->cell == NN_LSTM)
			w->c = zalloc((n + bmax) * H, fail);
		w->h = zalloc((n + bmax) * H, fail);
		w->dhin = zalloc(n * H, fail);
		w->dh = zalloc((size_t)bmax * H, fail);
		w->dc = zalloc((size_t)bmax * H, fail);
		w->tmp = zalloc((size_t)bmax * H, fail);
	}
	for (k = 0; k <= c->dense_layers; k++) {
		nn_dense *d = &net->dense[k];
		net->z[k + 1] = zalloc((size_t)bmax * d->out, fail);
		net->dzd[k + 1] = zalloc((size_t)bmax * d->out, fail);
	}
	net->dzd[0] = zalloc((size_t)bmax * H, fail);
	net->y = net->z[c->dense_layers + 1];
}

/*
 * Shards pay while the recurrent kernel stays in the caches that both
 * shards read it from (under 4 MB): against splitting each product by
 * columns, 1.7-1.8 times the samples per second at 2 x 128 LSTM units,
 * 1.1-1.25 at 2 x 512 RNN units, about the same at 2 x 256 LSTM units,
 * and 15-18% fewer at 2 x 1024 (bench/README, "Shards").
 */
int
nn_net_shards(const nn_config *c, int bmax)
{
	double kernel = (double)nn_gates(c->cell) * c->units * c->units;
	const char *e = getenv("KSKEL_SHARDS");

	/* For measuring the choice (ktrain(1), ENVIRONMENT). */
	if (e != NULL && *e >= '1' && *e <= '9' && e[1] == '\0') {
		int n = *e - '0';
		n = n > NN_MAX_SHARDS ? NN_MAX_SHARDS : n;
		return n > bmax ? bmax : n;
	}
	return bmax >= 8 && kernel < (1 << 20) ? 2 : 1;
}

int
nn_net_init(nn_net *net, const nn_config *c, int bmax)
{
	/* nn_net_init_shards() checks C and BMAX. */
	return nn_net_init_shards(net, c, bmax, nn_net_shards(c, bmax));
}

int
nn_net_init_shards(nn_net *net, const nn_config *c, int bmax, int nshard)
{
	int s, fail = 0;

	memset(net, 0, sizeof *net);
	if (nn_config_check(c) != NULL || bmax < 1 || bmax > NN_MAX_BATCH ||
	    nshard < 1 || nshard > NN_MAX_SHARDS || nshard > bmax)
		return -1;
	net->bmax = bmax;
	net_layout(net, c);
	net->theta = zalloc(net->nparam, &fail);
	net->grad = zalloc(net->nparam, &fail);
	if (fail)
		goto bad;
	net_bind(net);
	if (nshard == 1) {
		net_alloc_work(net, &fail);
		if (fail)
			goto bad;
		return 0;
	}
	/* Shards: the same net over parts of each batch, with the weights of
	 * this one, shard 0 also its gradient; this one keeps only the
	 * outputs. */
	net->shard = calloc((size_t)nshard, sizeof *net->shard);
	if (net->shard == NULL)
		goto bad;
	net->nshard = nshard;
	net->z[c->dense_layers + 1] = zalloc((size_t)bmax * c->nout, &fail);
	net->y = net->z[c->dense_layers + 1];
	for (s = 0; s < nshard && !fail; s++) {
		nn_net *sh = &net->shard[s];
		sh->bmax = (bmax + nshard - 1) / nshard;
		net_layout(sh, c);
		sh->theta = net->theta;
		sh->grad = s == 0 ? net->grad : zalloc(net->nparam, &fail);
		net_bind(sh);
		net_alloc_work(sh, &fail);
	}
	if (fail)
		goto bad;
	return 0;
bad:
	nn_net_free(net);
	return -1;
}

int
nn_net_adam_init(nn_net *net)
{
	int fail = 0;

	if (net->adam_m == NULL) {
		net->adam_m = zalloc(net->nparam, &fail);
		net->adam_v = zalloc(net->nparam, &fail);
	}
	return fail ? -1 : 0;
}

void
nn_net_free(nn_net *net)
{
	int l, k;

	BF16_CHANGED();
	for (l = 0; l < net->nshard; l++) {
		/* The weights, and shard 0's gradient, are this net's. */
		net->shard[l].theta = NULL;
		if (l == 0)
			net->shard[l].grad = NULL;
		nn_net_free(&net->shard[l]);
	}
	free(net->shard);
	free(net->theta);
	free(net->grad);
	free(net->adam_m);
	free(net->adam_v);
	for (l = 0; l < NN_MAX_REC; l++) {
		struct nn_recwork *w = &net->rw[l];
		if (l == 0)
			free(w->x);
		free(w->xm);
		free(w->mx);
		free(w->hm);
		free(w->mh);
		free(w->a);
		free(w->dz);
		free(w->rz);
		free(w->drz);
		free(w->c);
		free(w->h);
		free(w->dhin);
		free(w->dh);
		free(w->dc);
		free(w->tmp);
	}
	for (k = 1; k < NN_MAX_DENSE + 2; k++) {
		free(net->z[k]);
		free(net->dzd[k]);
	}
	free(net->dzd[0]);
	memset(net, 0, sizeof *net);
}

int
nn_find_tensor(const nn_net *net, const char *name)
{
	int i;

	for (i = 0; i < net->ntensor; i++)
		if (strcmp(net->tensor[i].name, name) == 0)
			return i;
	return -1;
}

/*
 * Initialisers.
 */
static void
glorot(nn_real *w, int rows, int cols, rng_state *rng)
{
	double lim = sqrt(6.0 / (rows + cols));
	size_t i, n = (size_t)rows * cols;

	for (i = 0; i < n; i++)
		w[i] = (nn_real)((2 * rng_uniform(rng) - 1) * lim);
}

/*
 * Keras' Orthogonal for a (H, GH) kernel: the QR factor of a normal
 * (GH, H) matrix with sign(diag R) folded in, transposed.  Gram-Schmidt on
 * the H vectors of length GH gives that factor (R's diagonal is positive
 * by construction); vector i becomes row i.  Blocks of 32 vectors are
 * orthogonalised against the ones before with two passes of classical
 * Gram-Schmidt through dgemm (CGS2, as accurate as modified Gram-Schmidt),
 * then among themselves by modified Gram-Schmidt, twice.
 */
static int
orthogonal(nn_real *u, int rows, int cols, rng_state *rng)
{
	enum { NB = 32 };
	double *q = malloc((size_t)rows * cols * sizeof *q);
	double *c = malloc((size_t)NB * rows * sizeof *c);
	size_t i, k, n = (size_t)cols;
	int j0, j, pass;

	if (q == NULL || c == NULL) {
		free(q);
		free(c);
		return -1;
	}
	for (i = 0; i < (size_t)rows * cols; i++)
		q[i] = rng_normal(rng);
	for (j0 = 0; j0 < rows; j0 += NB) {
		int nb = rows - j0 < NB ? rows - j0 : NB;
		double *v = q + (size_t)j0 * n;
		for (pass = 0; pass < 2 && j0 > 0; pass++) {
			blas_dgemm(0, 1, nb, j0, cols, 1, v, cols, q, cols, 0, c, j0);
			blas_dgemm(0, 0, nb, cols, j0, -1, c, j0, q, cols, 1, v, cols);
		}
		for (j = 0; j < nb; j++) {
			double *qi = v + (size_t)j * n;
			for (pass = 0; pass < 2; pass++) {
				int l;
				for (l = 0; l < j; l++) {
					const double *ql = v + (size_t)l * n;
					double d = 0;
					for (k = 0; k < n; k++)
						d += qi[k] * ql[k];
					for (k = 0; k < n; k++)
						qi[k] -= d * ql[k];
				}
			}
			{
				double norm = 0;
				for (k = 0; k < n; k++)
					norm += qi[k] * qi[k];
				norm = sqrt(norm);
				for (k = 0; k < n; k++)
					qi[k] = norm > 0 ? qi[k] / norm : 0;
			}
		}
	}
	for (i = 0; i < (size_t)rows * cols; i++)
		u[i] = (nn_real)q[i];
	free(q);
	free(c);
	return 0;
}

void
nn_net_init_weights(nn_net *net, rng_state *rng)
{
	const nn_config *c = &net->c;
	int l, k, j, G = nn_gates(c->cell), H = c->units;

	memset(net->theta, 0, net->nparam * sizeof *net->theta);
	for (l = 0; l < c->layers; l++) {
		nn_rec *r = &net->rec[l];
		glorot(r->W, r->in, G * H, rng);
		if (orthogonal(r->U, H, G * H, rng) < 0)
			glorot(r->U, H, G * H, rng);
		if (c->cell == NN_LSTM)
			for (j = 0; j < H; j++)
				r->b[H + j] = 1;
	}
	for (k = 0; k <= c->dense_layers; k++)
		glorot(net->dense[k].W, net->dense[k].in, net->dense[k].out, rng);
	BF16_CHANGED();
}

/*
 * Dropout masks: inverted (kept units scaled by 1 / (1 - p)), one per gate,
 * shape (batch, width), drawn once per batch.
 */
static void
draw(nn_real *m, size_t n, double p, rng_state *rng)
{
	nn_real keep = (nn_real)(1 / (1 - p));
	size_t i;

	for (i = 0; i < n; i++)
		m[i] = rng_uniform(rng) < p ? 0 : keep;
}

/* First window of shard S of N in a batch of B. */
static int
shard_lo(int b, int s, int n)
{
	return (int)((long)b * s / n);
}

void
nn_draw_masks(nn_net *net, int b, rng_state *rng)
{
	const nn_config *c = &net->c;
	int l, G = nn_gates(c->cell);

	if (net->nshard > 0) {
		/* In shard order, so the draws do not depend on the threads. */
		for (l = 0; l < net->nshard; l++) {
			int lo = shard_lo(b, l, net->nshard);
			int n = shard_lo(b, l + 1, net->nshard) - lo;
			if (n > 0)
				nn_draw_masks(&net->shard[l], n, rng);
		}
		return;
	}

	for (l = 0; l < c->layers; l++) {
		struct nn_recwork *w = &net->rw[l];
		w->masked_x = c->dropout > 0;
		w->masked_h = c->rdropout > 0;
		if (w->masked_x)
			draw(w->mx, (size_t)G * b * net->rec[l].in, c->dropout, rng);
		if (w->masked_h)
			draw(w->mh, (size_t)G * b * c->units, c->rdropout, rng);
	}
}

void
nn_no_masks(nn_net *net)
{
	int l;

	for (l = 0; l < net->nshard; l++)
		nn_no_masks(&net->shard[l]);
	for (l = 0; l < NN_MAX_REC; l++)
		net->rw[l].masked_x = net->rw[l].masked_h = 0;
}

nn_real *
nn_input_row(nn_net *net, int b, int t, int w)
{
	if (net->nshard > 0) {
		int s = net->nshard - 1, lo;
		while (s > 0 && shard_lo(b, s, net->nshard) > w)
			s--;
		lo = shard_lo(b, s, net->nshard);
		return nn_input_row(&net->shard[s],
		    shard_lo(b, s + 1, net->nshard) - lo, t, w - lo);
	}
	return net->rw[0].x + ((size_t)t * b + w) * net->c.nin;
}

/*
 * Shards: forward (DY NULL) or backward of each shard's part of the
 * batch, the shards spread over blas_parallel()'s parts.
 */
struct shard_job {
	nn_net *net;
	int b;
	const nn_real *dy;
};

static void
shard_part(void *arg, int part, int nparts)
{
	const struct shard_job *j = arg;
	nn_net *net = j->net;
	size_t no = (size_t)net->c.nout;
	int s;

	for (s = part; s < net->nshard; s += nparts) {
		nn_net *sh = &net->shard[s];
		int lo = shard_lo(j->b, s, net->nshard);
		int n = shard_lo(j->b, s + 1, net->nshard) - lo;
		if (j->dy == NULL) {
			if (n > 0) {
				nn_forward(sh, n);
				memcpy(net->y + lo * no, sh->y, n * no * sizeof *sh->y);
			}
		} else if (n > 0)
			nn_backward(sh, n, j->dy + lo * no);
		else
			memset(sh->grad, 0, net->nparam * sizeof *sh->grad);
	}
}

/* grad (shard 0's) += the other shards' gradients, in shard order. */
static void
shard_sum_part(void *arg, int part, int nparts)
{
	nn_net *net = arg;
	nn_real *restrict g = net->grad;
	size_t i, lo = net->nparam / nparts * part;
	size_t hi = part == nparts - 1 ? net->nparam :
	    net->nparam / nparts * (part + 1);
	int s;

	for (s = 1; s < net->nshard; s++) {
		const nn_real *restrict o = net->shard[s].grad;
		for (i = lo; i < hi; i++)
			g[i] += o[i];
	}
}

/* Forward (DY NULL) or backward of all shards; with SUM, the gradient is
 * then added up into grad. */
static void
shard_run(nn_net *net, int b, const nn_real *dy, int sum)
{
	struct shard_job j;

	j.net = net;
	j.b = b;
	j.dy = dy;
	blas_parallel(shard_part, &j, net->nshard);
	if (dy != NULL && sum)
		blas_parallel(shard_sum_part, net, blas_threads());
}

static nn_real *
layer_input(nn_net *net, int l, int b)
{
	return l == 0 ? net->rw[0].x : net->rw[l - 1].h + (size_t)b * net->c.units;
}

static void
forward_rec(nn_net *net, int l, int b)
{
	const nn_config *c = &net->c;
	nn_rec *r = &net->rec[l];
	struct nn_recwork *w = &net->rw[l];
	int G = nn_gates(c->cell), H = c->units, GH = G * H, T = c->steps;
	int in = r->in, n = T * b, g, t, i, j;
	const nn_real *X = layer_input(net, l, b);
	nn_real *A = w->a;

	/* Input projections of all steps, one product (per gate if masked). */
	if (w->masked_x) {
		for (g = 0; g < G; g++) {
			nn_real *xg = w->xm + (size_t)g * n * in;
			const nn_real *mg = w->mx + (size_t)g * b * in;
			for (i = 0; i < n; i++) {
				const nn_real *xi = X + (size_t)i * in;
				const nn_real *mi = mg + (size_t)(i % b) * in;
				nn_real *o = xg + (size_t)i * in;
				for (j = 0; j < in; j++)
					o[j] = xi[j] * mi[j];
			}
			GEMM(0, 0, n, H, in, 1, xg, in, r->W + g * H, GH, 0,
			    A + g * H, GH);
		}
	} else
		GEMM(0, 0, n, GH, in, 1, X, in, r->W, GH, 0, A, GH);
	nn_bias_act(A, r->b, n, GH, 0);
	memset(w->h, 0, (size_t)b * H * sizeof *w->h);
	if (w->c != NULL)
		memset(w->c, 0, (size_t)b * H * sizeof *w->c);
	for (t = 0; t < T; t++) {
		nn_real *hp = w->h + (size_t)t * b * H;
		nn_real *hn = hp + (size_t)b * H;
		nn_real *At = A + (size_t)t * b * GH;
		nn_real *dst = c->cell == NN_GRU ? w->rz + (size_t)t * b * GH : At;
		nn_real beta = c->cell == NN_GRU ? 0 : 1;

		if (w->masked_h) {
			for (g = 0; g < G; g++) {
				nn_real *hg = w->hm + ((size_t)g * T + t) * b * H;
				const nn_real *mg = w->mh + (size_t)g * b * H;
				if (t == 0) {
					memset(hg, 0, (size_t)b * H * sizeof *hg);
					continue;
				}
				for (i = 0; i < b * H; i++)
					hg[i] = hp[i] * mg[i];
				GEMM(0, 0, b, H, H, 1, hg, H, r->U + g * H, GH,
				    beta, dst + g * H, GH);
			}
		} else if (t > 0)
			GEMM(0, 0, b, GH, H, 1, hp, H, r->U, GH, beta, dst, GH);
		if (c->cell == NN_GRU) {
			if (t == 0)
				memset(dst, 0, (size_t)b * GH * sizeof *dst);
			nn_bias_act(dst, r->b + GH, b, GH, 0);
		}
		nn_cell_forward(c->cell, c->act, b, H, At, dst, hp, hn,
		    w->c != NULL ? w->c + (size_t)t * b * H : NULL,
		    w->c != NULL ? w->c + (size_t)(t + 1) * b * H : NULL);
	}
}

static void
dense_forward(int m, int in, int out, const nn_real *x, const nn_real *W,
    const nn_real *bias, nn_real *y, int relu)
{
	GEMM(0, 0, m, out, in, 1, x, in, W, out, 0, y, out);
	nn_bias_act(y, bias, m, out, relu);
}

const nn_real *
nn_forward(nn_net *net, int b)
{
	const nn_config *c = &net->c;
	int l, k;

	BF16_WEIGHTS(net);
	if (net->nshard > 0) {
		shard_run(net, b, NULL, 0);
		return net->y;
	}

	for (l = 0; l < c->layers; l++)
		forward_rec(net, l, b);
	net->z[0] = net->rw[c->layers - 1].h + (size_t)c->steps * b * c->units;
	for (k = 0; k <= c->dense_layers; k++) {
		nn_dense *d = &net->dense[k];
		dense_forward(b, d->in, d->out, net->z[k], d->W, d->b,
		    net->z[k + 1], k < c->dense_layers);
	}
	return net->y;
}

double
nn_loss(const nn_net *net, int b, const nn_real *target, const nn_real *w,
    nn_real *dy)
{
	int i, j, m = net->c.nout;
	double sum = 0, norm = 1.0 / ((double)b * m);

	for (i = 0; i < b; i++) {
		const nn_real *yi = net->y + (size_t)i * m;
		const nn_real *ti = target + (size_t)i * m;
		for (j = 0; j < m; j++) {
			double e = (double)yi[j] - ti[j];
			sum += w[j] * e * e;
			if (dy != NULL)
				dy[(size_t)i * m + j] = (nn_real)(2 * w[j] * e * norm);
		}
	}
	return sum * norm;
}

static void
backward_rec(nn_net *net, int l, int b, const nn_real *dtop)
{
	const nn_config *c = &net->c;
	nn_rec *r = &net->rec[l];
	struct nn_recwork *w = &net->rw[l];
	int G = nn_gates(c->cell), H = c->units, GH = G * H, T = c->steps;
	int in = r->in, n = T * b, g, t, i, j, top = l == c->layers - 1;
	const nn_real *X = layer_input(net, l, b);
	nn_real *dh = w->dh, *dc = w->dc;
	nn_real *RZ = c->cell == NN_GRU ? w->drz : w->dz;

	memset(dh, 0, (size_t)b * H * sizeof *dh);
	memset(dc, 0, (size_t)b * H * sizeof *dc);
	for (t = T - 1; t >= 0; t--) {
		const nn_real *At = w->a + (size_t)t * b * GH;
		nn_real *dzt = w->dz + (size_t)t * b * GH;
		nn_real *drzt = RZ + (size_t)t * b * GH;
		const nn_real *hp = w->h + (size_t)t * b * H;
		const nn_real *hn = hp + (size_t)b * H;

		if (top) {
			if (t == T - 1)
				for (i = 0; i < b * H; i++)
					dh[i] += dtop[i];
		} else {
			const nn_real *din = w->dhin + (size_t)t * b * H;
			for (i = 0; i < b * H; i++)
				dh[i] += din[i];
		}
		nn_cell_backward(c->cell, c->act, b, H, At,
		    w->rz != NULL ? w->rz + (size_t)t * b * GH : NULL, hp, hn,
		    w->c != NULL ? w->c + (size_t)t * b * H : NULL,
		    w->c != NULL ? w->c + (size_t)(t + 1) * b * H : NULL,
		    dh, dc, dzt, drzt);
		if (t == 0)
			break;
		/* Gradient at h_{t-1} through the recurrent kernel. */
		if (w->masked_h) {
			if (c->cell != NN_GRU)
				memset(dh, 0, (size_t)b * H * sizeof *dh);
			for (g = 0; g < G; g++) {
				const nn_real *mg = w->mh + (size_t)g * b * H;
				GEMM(0, 1, b, H, H, 1, drzt + g * H, GH, r->U + g * H,
				    GH, 0, w->tmp, H);
				for (i = 0; i < b * H; i++)
					dh[i] += w->tmp[i] * mg[i];
			}
		} else
			GEMM(0, 1, b, H, GH, 1, drzt, GH, r->U, GH,
			    c->cell == NN_GRU ? 1 : 0, dh, H);
	}
	/* Parameter gradients over all steps at once (each written once, so
	 * the gradient needs no clearing). */
	nn_colsum(r->gb, w->dz, n, GH, GH);
	if (c->cell == NN_GRU)
		nn_colsum(r->gb + GH, w->drz, n, GH, GH);
	if (w->masked_x) {
		for (g = 0; g < G; g++)
			GEMM(1, 0, in, H, n, 1, w->xm + (size_t)g * n * in, in,
			    w->dz + g * H, GH, 0, r->gW + g * H, GH);
	} else
		GEMM(1, 0, in, GH, n, 1, X, in, w->dz, GH, 0, r->gW, GH);
	if (w->masked_h) {
		for (g = 0; g < G; g++)
			GEMM(1, 0, H, H, n, 1, w->hm + (size_t)g * n * H, H,
			    RZ + g * H, GH, 0, r->gU + g * H, GH);
	} else
		GEMM(1, 0, H, GH, n, 1, w->h, H, RZ, GH, 0, r->gU, GH);
	/* Gradient at this layer's input: the lower layer's states. */
	if (l > 0) {
		nn_real *dx = net->rw[l - 1].dhin;
		if (w->masked_x) {
			memset(dx, 0, (size_t)n * in * sizeof *dx);
			for (g = 0; g < G; g++) {
				nn_real *tg = w->xm + (size_t)g * n * in;
				const nn_real *mg = w->mx + (size_t)g * b * in;
				GEMM(0, 1, n, in, H, 1, w->dz + g * H, GH,
				    r->W + g * H, GH, 0, tg, in);
				for (i = 0; i < n; i++) {
					const nn_real *mi = mg + (size_t)(i % b) * in;
					nn_real *ti = tg + (size_t)i * in;
					nn_real *di = dx + (size_t)i * in;
					for (j = 0; j < in; j++)
						di[j] += ti[j] * mi[j];
				}
			}
		} else
			GEMM(0, 1, n, in, GH, 1, w->dz, GH, r->W, GH, 0, dx, in);
	}
}

void
nn_backward(nn_net *net, int b, const nn_real *dy)
{
	const nn_config *c = &net->c;
	int k, l, i;

	BF16_WEIGHTS(net);
	if (net->nshard > 0) {
		shard_run(net, b, dy, 1);
		return;
	}

	memcpy(net->dzd[c->dense_layers + 1], dy,
	    (size_t)b * c->nout * sizeof *dy);
	for (k = c->dense_layers; k >= 0; k--) {
		nn_dense *d = &net->dense[k];
		nn_real *dout = net->dzd[k + 1], *din = net->dzd[k];
		GEMM(1, 0, d->in, d->out, b, 1, net->z[k], d->in, dout, d->out,
		    0, d->gW, d->out);
		nn_colsum(d->gb, dout, b, d->out, d->out);
		GEMM(0, 1, b, d->in, d->out, 1, dout, d->out, d->W, d->out, 0,
		    din, d->in);
		if (k > 0)
			for (i = 0; i < b * d->in; i++)
				if (net->z[k][i] <= 0)
					din[i] = 0;
	}
	for (l = c->layers - 1; l >= 0; l--)
		backward_rec(net, l, b, net->dzd[0]);
}

double
nn_adam_lr(const nn_adam *a, int64_t step)
{
	if (a->decay_steps <= 0 || a->decay_rate == 1)
		return a->lr;
	return a->lr * pow(a->decay_rate, (double)step / a->decay_steps);
}

/* The Adam update, split in parts over blas_parallel()'s threads. */
struct adam_job {
	nn_real *th, *g, *m, *v;
	const nn_real *g1;	/* non-NULL: the gradient is g + g1 (shards) */
	size_t n;
	nn_real b1, b2, c1, c2, lr, eps;
};

/* Vectorised for the widest unit the CPU has (chosen when loaded). */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
__attribute__((optimize("O3", "no-math-errno"),
    target_clones("avx512f", "avx2", "default")))
#endif
static void
adam_part(void *arg, int part, int nparts)
{
	const struct adam_job *p = arg;
	nn_real *restrict th = p->th, *restrict m = p->m, *restrict v = p->v;
	const nn_real *restrict g = p->g, *restrict g1 = p->g1;
	size_t i, lo = p->n / nparts * part;
	size_t hi = part == nparts - 1 ? p->n : p->n / nparts * (part + 1);

	/* Two loops rather than a test per element, so that each vectorises
	 * (and g + 0 would turn a -0 gradient into +0). */
	if (g1 != NULL)
		for (i = lo; i < hi; i++) {
			/* The sum nn_backward() would have stored. */
			nn_real gi = g[i] + g1[i];
			nn_real mi = p->b1 * m[i] + p->c1 * gi;
			nn_real vi = p->b2 * v[i] + p->c2 * gi * gi;
			m[i] = mi;
			v[i] = vi;
			th[i] -= p->lr * mi / (RSQRT(vi) + p->eps);
		}
	else
		for (i = lo; i < hi; i++) {
			nn_real gi = g[i];
			nn_real mi = p->b1 * m[i] + p->c1 * gi;
			nn_real vi = p->b2 * v[i] + p->c2 * gi * gi;
			m[i] = mi;
			v[i] = vi;
			th[i] -= p->lr * mi / (RSQRT(vi) + p->eps);
		}
}

static void
adam_run(nn_net *net, const nn_adam *a, int64_t step, const nn_real *g1)
{
	double t = (double)step + 1;
	double lrt = nn_adam_lr(a, step) * sqrt(1 - pow(a->beta2, t)) /
	    (1 - pow(a->beta1, t));
	struct adam_job j;

	j.th = net->theta;
	j.g = net->grad;
	j.g1 = g1;
	j.m = net->adam_m;
	j.v = net->adam_v;
	j.n = net->nparam;
	j.b1 = (nn_real)a->beta1;
	j.b2 = (nn_real)a->beta2;
	j.c1 = (nn_real)(1 - a->beta1);
	j.c2 = (nn_real)(1 - a->beta2);
	j.lr = (nn_real)lrt;
	j.eps = (nn_real)a->eps;
	/* Below 64 K parameters a hand-off costs more than it saves. */
	if (net->nparam < (1u << 16))
		adam_part(&j, 0, 1);
	else
		blas_parallel(adam_part, &j, blas_threads());
	BF16_CHANGED();
}

void
nn_adam_step(nn_net *net, const nn_adam *a, int64_t step)
{
	adam_run(net, a, step, NULL);
}

void
nn_backward_adam(nn_net *net, int b, const nn_real *dy, const nn_adam *a,
    int64_t step)
{
	if (net->nshard != 2) {
		nn_backward(net, b, dy);
		adam_run(net, a, step, NULL);
		return;
	}
	/* Two shards: their gradients are added inside Adam's pass instead
	 * of in a pass of their own. */
	shard_run(net, b, dy, 0);
	adam_run(net, a, step, net->shard[1].grad);
}

double
nn_config_params(const nn_config *c)
{
	double n = 0, G = nn_gates(c->cell), H = c->units, D = c->dense_units;
	int l, k;

	for (l = 0; l < c->layers; l++)
		n += G * H * ((l == 0 ? c->nin : H) + H + (c->cell == NN_GRU ? 2 : 1));
	for (k = 0; k <= c->dense_layers; k++) {
		double in = k == 0 ? H : D, out = k == c->dense_layers ? c->nout : D;
		n += (in + 1) * out;
	}
	return n;
}
