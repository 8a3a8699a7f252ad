/* SPDX-License-Identifier: MIT */
/*
 * nn-cell.h - the elementwise part of one recurrent step (gate
 * nonlinearities, cell and state update, and their derivatives, biases
 * and their gradients), for the engine in nn.c.  The matrix products are the caller's; these loops run
 * over b rows of H units each, on the widest vector unit the CPU has.
 *
 * Layouts: a row of gate values holds G blocks of H ([i f c o] LSTM,
 * [z r h] GRU); states and LSTM cells are rows of H.
 */
#ifndef KSKEL_NN_CELL_H
#define KSKEL_NN_CELL_H

#include "nn-real.h"

/*
 * Forward.  A (b x GH): the input projections plus bias, and for LSTM and
 * RNN also the recurrent product, in; the gate values out (for RNN the new
 * state).  RZ (GRU only, b x GH): h_{t-1} U + recurrent bias.  HP, HN
 * (b x H): previous and new states; CP, CN (LSTM only): cells.
 */
void nn_cell_forward(int cell, int act, int b, int H, nn_real *a,
    const nn_real *rz, const nn_real *hp, nn_real *hn, const nn_real *cp,
    nn_real *cn);

/*
 * Backward of the same step.  DH (b x H): d loss / d h_t in; for GRU it
 * is left holding the direct path's part of d loss / d h_{t-1} (z dh).
 * DC (LSTM, b x H): d loss / d c_t in, d loss / d c_{t-1} out.  DZ
 * (b x GH): the gradient at the gate pre-activations on the input side;
 * DRZ (GRU, b x GH): on the recurrent side.
 */
void nn_cell_backward(int cell, int act, int b, int H, const nn_real *a,
    const nn_real *rz, const nn_real *hp, const nn_real *hn,
    const nn_real *cp, const nn_real *cn, nn_real *dh, nn_real *dc,
    nn_real *dz, nn_real *drz);

/* Y[i] = act(Y[i] + bias[i mod n]) over m rows of n, act relu or none. */
void nn_bias_act(nn_real *y, const nn_real *bias, int m, int n, int relu);

/* ACC = the column sums of M (ROWS x COLS, row stride LD), each summed
 * from row 0 down, so the bits do not depend on the vector width: the
 * bias gradients. */
void nn_colsum(nn_real *acc, const nn_real *m, int rows, int cols, int ld);

#endif
