/* SPDX-License-Identifier: MIT */
/*
 * nn.h - the recurrent-net engine of ktrain and krollout (the model file
 * that holds a net is nn-model.h).
 *
 * The net (Keras semantics, see ktrain(1)): 1-2 recurrent layers of one
 * type (SimpleRNN, LSTM, GRU with reset_after), activation tanh or relu,
 * sigmoid gates, the last one returning only its final state; 1-2 dense
 * relu layers; a linear output layer.  Dropout masks the input of each
 * recurrent layer and recurrent dropout its previous state, one inverted
 * mask per gate, drawn once per batch and kept over the time steps.
 *
 * Layouts are Keras': a kernel is (inputs, gates * units) row-major with
 * gate blocks [i f c o] (LSTM), [z r h] (GRU); a GRU bias is (2, 3 units),
 * input bias then recurrent bias.
 *
 * Compiled with NN_DOUBLE defined, nn_real is double and the products use
 * dgemm: tests/nn-check builds it that way for its gradient checks.
 */
#ifndef KSKEL_NN_H
#define KSKEL_NN_H

#include <stddef.h>
#include <stdint.h>

#include "ksk.h"
#include "rng.h"

#include "nn-real.h"

enum { NN_RNN, NN_LSTM, NN_GRU };
enum { NN_TANH, NN_RELU };

#define NN_MAX_REC 2
#define NN_MAX_DENSE 2
#define NN_MAX_UNITS 8192
#define NN_MAX_STEPS 64
#define NN_MAX_BATCH 4096
/*
 * What a model reader accepts (nn_model_read, nn-model.h): |weight| <= NN_MAX_WEIGHT;
 * standard deviations in [NN_MIN_STD, NN_MAX_STD]; |mean| <= NN_MAX_STD;
 * loss weights in [0, NN_MAX_LOSS_W]; Adam's second moments >= 0.  A net
 * trained on kfeat's features stays orders of magnitude inside them.
 */
#define NN_MAX_WEIGHT 1e4f
#define NN_MIN_STD 1e-9f
#define NN_MAX_STD 1e7f
#define NN_MAX_LOSS_W 1e6f

typedef struct nn_config {
	int cell;		/* NN_RNN, NN_LSTM, NN_GRU */
	int act;		/* NN_TANH, NN_RELU */
	int layers;		/* recurrent layers, 1..NN_MAX_REC */
	int units;		/* units of each recurrent layer */
	int dense_layers;	/* 1..NN_MAX_DENSE */
	int dense_units;	/* units of each dense layer */
	double dropout;		/* on each recurrent layer's input, [0, 1) */
	double rdropout;	/* on its previous state, [0, 1) */
	int steps;		/* window length (5) */
	int nin, nout;		/* input and output features */
} nn_config;

/* "lstm", "gru", "rnn" / "tanh", "relu"; parse: index or -1. */
const char *nn_cell_name(int cell);
const char *nn_act_name(int act);
int nn_parse_cell(const char *s);
int nn_parse_act(const char *s);
/* Gates of a cell: 1, 4, 3. */
int nn_gates(int cell);
/* NULL if C is a valid configuration, otherwise why not. */
const char *nn_config_check(const nn_config *c);

/* One named parameter tensor: a view into the flat parameter vector. */
typedef struct nn_tensor {
	char name[32];
	size_t off;
	int rows, cols;		/* rows 1 and ndim 1 for vectors */
	int ndim;
} nn_tensor;

#define NN_MAX_TENSORS 16

typedef struct nn_rec {
	int in;			/* input width */
	nn_real *W, *U, *b;	/* b: G*H, or 2*3H for GRU (b then rb) */
	nn_real *gW, *gU, *gb;
} nn_rec;

typedef struct nn_dense {
	int in, out;
	nn_real *W, *b, *gW, *gb;
} nn_dense;

/*
 * A net with its buffers for batches of up to bmax windows.  All memory is
 * allocated by nn_net_init(); forward, backward and Adam allocate nothing.
 */
typedef struct nn_net {
	nn_config c;
	int bmax;
	size_t nparam;
	nn_real *theta, *grad, *adam_m, *adam_v;
	int ntensor;
	nn_tensor tensor[NN_MAX_TENSORS];
	nn_rec rec[NN_MAX_REC];
	nn_dense dense[NN_MAX_DENSE + 1];	/* the last is the output layer */
	/* Work buffers (see nn.c). */
	struct nn_recwork {
		nn_real *x;	/* input sequence T x B x in (layer 0: the batch) */
		nn_real *xm;	/* masked input copies, G x T x B x in */
		nn_real *mx;	/* input masks, G x B x in */
		nn_real *mh;	/* recurrent masks, G x B x H */
		nn_real *hm;	/* masked previous states, G x T x B x H */
		nn_real *a;	/* gate values, T x B x GH */
		nn_real *rz;	/* GRU: h U + rb per step, T x B x GH */
		nn_real *c;	/* LSTM cells, (T+1) x B x H */
		nn_real *h;	/* states, (T+1) x B x H; row block 0 is 0 */
		nn_real *dz;	/* input-side gradient, T x B x GH */
		nn_real *drz;	/* GRU recurrent-side gradient, T x B x GH */
		nn_real *dhin;	/* gradient arriving at each h_t, T x B x H */
		nn_real *dh, *dc, *tmp;	/* B x H each; tmp B x H */
		int masked_x, masked_h;
	} rw[NN_MAX_REC];
	nn_real *z[NN_MAX_DENSE + 2];	/* dense inputs/outputs, B x width */
	nn_real *dzd[NN_MAX_DENSE + 2];
	nn_real *y;			/* outputs, B x nout */
	/* Data-parallel shards (nn_net_init_shards()), or none. */
	int nshard;
	struct nn_net *shard;
} nn_net;

/* Allocates NET for configuration C and batches of up to BMAX, in
 * nn_net_shards(C, BMAX) shards.  Returns 0 or -1 (out of memory or bad
 * configuration; NET is then empty). */
int nn_net_init(nn_net *net, const nn_config *c, int bmax);

/*
 * Shards.  A net whose products are too small to split well between
 * threads (a batch of 32 through 256 LSTM units) splits each batch: shard
 * s runs windows [b s / n, b (s + 1) / n) through forward and backward
 * with its own buffers and the same weights, the shards run in parallel
 * on blas_parallel()'s threads, and the gradient is the sum of theirs, in
 * shard order.  The number of shards depends only on the net and BMAX,
 * never on the threads, so a model is the same for any thread count.
 * Callers see one net: inputs through nn_input_row(), outputs in y,
 * gradient in grad.  nn_net_shards() is the default: 2 when a recurrent
 * kernel has fewer than 2^20 weights and BMAX is at least 8, otherwise 1.
 */
#define NN_MAX_SHARDS 8
int nn_net_shards(const nn_config *c, int bmax);
int nn_net_init_shards(nn_net *net, const nn_config *c, int bmax,
    int nshard);
void nn_net_free(nn_net *net);
/* Allocates the Adam moments (zero); 0 or -1. */
int nn_net_adam_init(nn_net *net);
/* Keras initialisers: Glorot-uniform kernels, orthogonal recurrent
 * kernels, zero biases, LSTM forget bias 1. */
void nn_net_init_weights(nn_net *net, rng_state *rng);
/* Index of the tensor called NAME, or -1. */
int nn_find_tensor(const nn_net *net, const char *name);

/* Draws fresh dropout masks for a batch of B (training); nn_no_masks()
 * turns dropout off (inference). */
void nn_draw_masks(nn_net *net, int b, rng_state *rng);
void nn_no_masks(nn_net *net);

/* Input of window w at step t: a row of c.nin in net->rw[0].x. */
nn_real *nn_input_row(nn_net *net, int b, int t, int w);
/* Forward pass over a batch of B windows already in nn_input_row()s;
 * returns the outputs (B x nout, owned by NET). */
const nn_real *nn_forward(nn_net *net, int b);
/* Weighted MSE of the last forward against TARGET (B x nout), weights W
 * per output: sum_b sum_j w_j (y - t)^2 / (B nout).  With DY non-NULL,
 * stores d loss / d y there (B x nout). */
double nn_loss(const nn_net *net, int b, const nn_real *target,
    const nn_real *w, nn_real *dy);
/* Backward pass of the last forward from DY; sets net->grad. */
void nn_backward(nn_net *net, int b, const nn_real *dy);

/* Keras' Adam.  STEP counts the batches before this one (0 first). */
typedef struct nn_adam {
	double lr, beta1, beta2, eps;
	double decay_rate;	/* ExponentialDecay: lr * rate^(step / steps) */
	double decay_steps;
} nn_adam;
/* Learning rate for batch STEP (0 = the first batch). */
double nn_adam_lr(const nn_adam *a, int64_t step);
void nn_adam_step(nn_net *net, const nn_adam *a, int64_t step);
/* nn_backward() and then nn_adam_step(), bit for bit, with one pass over
 * the parameters less for a net of two shards (their gradients are added
 * inside Adam's pass); net->grad is then left with shard 0's part. */
void nn_backward_adam(nn_net *net, int b, const nn_real *dy,
    const nn_adam *a, int64_t step);

/* Parameters of a net of configuration C; models over NN_MAX_PARAMS are
 * refused (the thesis' largest net has 14 million). */
#define NN_MAX_PARAMS (1 << 26)
double nn_config_params(const nn_config *c);

#endif
