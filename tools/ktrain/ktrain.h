/* SPDX-License-Identifier: MIT */
/* ktrain.h - what ktrain's files share: the dataset and one training run */
#ifndef KSKEL_KTRAIN_H
#define KSKEL_KTRAIN_H

#include <stdint.h>

#include "ksk.h"
#include "nn.h"
#include "nn-model.h"

/* A feature stream in memory, with its inputs, targets and windows. */
typedef struct kt_data {
	const char *path;
	ksk_header *h;
	int nframes, nch;
	float *v;		/* nframes x nch */
	uint32_t *seg;
	int64_t *index, *time;	/* each frame's index and device time */
	int nin, nout;
	int *in_ch, *out_ch;	/* stream channel of each input / output */
	int *in_src;		/* output index of each input */
	int steps;
	int nwin;
	int32_t *win;		/* first frame of each window */
} kt_data;

/* Reads PATH; 0 or -1 after a message. */
/* Bytes ktrain holds per frame of a stream of NCH channels: the values,
 * their normalised inputs and targets (at most 2 NCH), segment, window
 * start and masks (16), index and time (16, for --predict).
 * man/ktrain.1 states it. */
#define KT_FRAME_BYTES(nch) (12 * (size_t)(nch) + 32)
/* Reads PATH; refuses more frames than MAX_BYTES / KT_FRAME_BYTES. */
int kt_data_load(kt_data *d, const char *path, int steps, size_t max_bytes);
/* 0 if B has the same inputs and outputs as A, else -1 after a message. */
int kt_data_same_layout(const kt_data *a, const kt_data *b);
void kt_data_free(kt_data *d);

typedef struct kt_opts {
	int batch, epochs, patience;
	double min_delta;
	nn_adam adam;
	uint64_t seed;
	int nweights;
	const char **weights;	/* GLOB=W, in order */
	const char *log, *checkpoint;
	int progress;
	/* --keep-every N --keep-dir DIR: the weights of every N-th epoch
	 * (and the last) as DIR/epoch-NNNN.ksm, for per-epoch curves */
	int keep_every;
	const char *keep_dir;
} kt_opts;

/* What a checkpoint keeps besides the model. */
typedef struct kt_state {
	int epoch;		/* epochs done */
	int64_t step;		/* batches done */
	rng_state rng;
	double best;		/* best epoch loss so far */
	int wait;		/* epochs since it improved */
	int stopped;		/* early stopping ended the run */
	double loss, val_loss;	/* of the last epoch */
	char *history;		/* per-epoch TSV lines, deterministic */
	size_t hlen, hcap;
	char *log;		/* the same with each epoch's seconds */
	size_t llen, lcap;
} kt_state;

/* Loss weights for D's outputs from the GLOB=W list of O into W (nout);
 * 0 or -1 after a message. */
int kt_loss_weights(const kt_opts *o, const kt_data *d, float *w);

/* A fresh model of configuration C for D (c->nin and c->nout are set
 * here), standardised on the training windows TW[NTW], weights drawn
 * from O's seed; state ST reset.  0 or -1 after a message. */
int kt_model_new(nn_model *m, kt_state *st, const kt_opts *o, nn_config c,
    const kt_data *d, const int32_t *tw, int ntw);
/* Trains M from ST's epoch to the end (O->epochs or early stopping) on
 * the windows TW of D and validates on the windows VW of VD (NULL: D;
 * NVW may be 0).  Writes a checkpoint
 * after each epoch when O->checkpoint is set.  0 or -1 after a message. */
int kt_train(nn_model *m, kt_state *st, const kt_opts *o, const kt_data *d,
    const int32_t *tw, int ntw, const kt_data *vd, const int32_t *vw,
    int nvw);
/* Writes M (with Adam state and ST when CKPT) to PATH ("-": stdout);
 * 0 or -1 after a message. */
int kt_model_save(const nn_model *m, const kt_state *st, const kt_opts *o,
    const char *path, int force, int ckpt);
/* Loads a checkpoint: M (buffers for batches of BMAX), and ST from its
 * ckpt.* metadata; 0 or -1 after a message. */
int kt_checkpoint_load(nn_model *m, kt_state *st, const char *path, int bmax);
void kt_state_free(kt_state *st);

/* Writes M's one-step predictions of the target frames of windows
 * WIN[NWIN] of D to PATH as a feature stream of M's target channels,
 * each with its target frame's index, segment and time.  0 or -1 after
 * a message; a failed run leaves no file. */
int kt_predict(nn_model *m, const kt_data *d, const int32_t *win, int nwin,
    const char *path, int force);

#endif
