/* SPDX-License-Identifier: MIT */
/*
 * nn-model.h - the model file (.ksm) that ktrain writes and krollout and
 * kmetric read; the net it holds is nn.h's.
 *
 * A model stream (KSK_KIND_MODEL) has as channels the output features
 * (names and units, the target layout), metadata model.* with the
 * configuration and train.* with the training settings and per-epoch
 * history, and tensors: the net's (rec0.kernel, ..., out.bias),
 * layout.inputs (for each input, the index of the output channel it is a
 * noisy copy of), norm.in.mean, norm.in.std, norm.out.mean, norm.out.std
 * (standardisation: the net sees (x - mean) / std) and loss.weights (one
 * per output channel, the weight of its squared error in the loss; the
 * only copy of them, which kmetric --model reads).  A checkpoint adds
 * adam.m, adam.v and metadata ckpt.*.  Tensors of other names are
 * skipped, for later versions.
 */
#ifndef KSKEL_NN_MODEL_H
#define KSKEL_NN_MODEL_H

#include <stddef.h>

#include "ksk.h"
#include "nn.h"

typedef struct nn_model {
	nn_net net;
	ksk_header *h;		/* channels = outputs; all metadata */
	int *in_src;		/* nin: output channel of each input */
	float *in_mean, *in_std, *out_mean, *out_std, *loss_w;
	int have_adam;
} nn_model;

/*
 * Why a model could not be read: WHY, lower case ("" when the reader
 * itself failed: its error is then in the reader), and where: TENSOR is
 * -1 for the header (the model.* metadata), otherwise the tensor's index
 * in the stream from 0, as the reader counts them (the index of the end
 * marker when a tensor is missing).
 */
typedef struct nn_model_err {
	char why[256];
	long tensor;
} nn_model_err;

/* The loss weights' tensor. */
#define NN_LOSS_WEIGHTS "loss.weights"

/* Reads a model from R (header already read).  Returns 0, or -1 with E
 * filled in.  BMAX sizes the net's buffers. */
int nn_model_read(nn_model *m, ksk_reader *r, int bmax, nn_model_err *e);
/* Prints E as "tool: PATH: header: why" or "tool: PATH: tensor N: why",
 * or R's own error when E has no reason. */
void nn_model_error(const char *path, const ksk_reader *r, const nn_model_err *e);
/* Writes M's tensors (and the Adam moments when ADAM) to W; KSK_OK or
 * the writer's error. */
int nn_model_write_tensors(const nn_model *m, ksk_writer *w, int adam);
/* Fills H's model.* metadata from C; 0 or -1. */
int nn_config_to_header(const nn_config *c, ksk_header *h);
void nn_model_free(nn_model *m);

/*
 * Only the loss weights of the model in R (header already read), without
 * the net: *W gets a malloc'ed vector of one weight per channel of R's
 * header, each in [0, NN_MAX_LOSS_W].  The tensors are read to the end
 * marker, so that a damaged model is refused.  Returns 0, or -1 with E
 * filled in as by nn_model_read().
 */
int nn_model_read_loss_weights(ksk_reader *r, float **w, nn_model_err *e);

/*
 * The readers' parts (nn-model-file.c, which needs no net: kmetric links
 * it without the engine).  nn_model_err_set() fills E; nn_model_vec_copy()
 * gives a malloc'ed copy of vector tensor T, which must have N elements
 * (0, or -1 with E at tensor AT); nn_model_loss_ok() is nonzero when the
 * N loss weights W are all in [0, NN_MAX_LOSS_W].
 */
void nn_model_err_set(nn_model_err *e, long at, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
int nn_model_vec_copy(const ksk_tensor *t, size_t n, float **out, long at,
    nn_model_err *e);
int nn_model_loss_ok(const float *w, int n);

#endif
