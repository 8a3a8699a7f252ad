/* SPDX-License-Identifier: MIT */
/*
 * nn-real.h - the engine's number type, for nn.h and nn-cell.h: float, or
 * double when compiled with NN_DOUBLE (tests/nn-check's gradient checks).
 */
#ifndef KSKEL_NN_REAL_H
#define KSKEL_NN_REAL_H

#ifdef NN_DOUBLE
typedef double nn_real;
#else
typedef float nn_real;
#endif

#endif
