/* SPDX-License-Identifier: MIT */
/*
 * blas.h - the matrix products of ktrain and krollout.  Row-major GEMM
 * through the CBLAS found by configure (HAVE_CBLAS), or a plain C loop
 * when there is none, so that the engine and the model loader build
 * everywhere (slowly without a BLAS).
 */
#ifndef KSKEL_BLAS_H
#define KSKEL_BLAS_H

#include <stddef.h>

/* C = alpha op(A) op(B) + beta C, row-major; TA/TB nonzero transpose. */
void blas_sgemm(int ta, int tb, int m, int n, int k, float alpha,
    const float *a, int lda, const float *b, int ldb, float beta, float *c,
    int ldc);
void blas_dgemm(int ta, int tb, int m, int n, int k, double alpha,
    const double *a, int lda, const double *b, int ldb, double beta,
    double *c, int ldc);

/* Products of at least this many multiply-adds are cut into column (or
 * row) blocks that the threads share; smaller ones do not repay the
 * hand-off.  The blocks depend on the shape alone, so the bits of every
 * product are the same for any thread count, whatever kernels the BLAS
 * runs. */
#define BLAS_SPLIT_WORK (1 << 22)

/* Sets the threads that share large products (and blas_parallel()'s
 * work); the BLAS itself then runs single-threaded.  1 by default. */
void blas_set_threads(int n);
int blas_threads(void);
/* Runs FN(ARG, part, nparts) for part = 0 .. nparts-1 (at most
 * blas_threads() parts), part 0 on the calling thread, the others on
 * helper threads started once; returns when all are done.  Called from
 * within a part (or with one thread), it runs FN(ARG, 0, 1) inline, and
 * products there are not split: FN must then do all the work. */
void blas_parallel(void (*fn)(void *arg, int part, int nparts), void *arg,
    int nparts);
/*
 * bf16 products (blas-bf16.c): with blas_set_bf16(1), float products of
 * at least two rows round their operands to bfloat16 and sum in float32,
 * through oneDNN, on CPUs with bf16 instructions (AVX512-BF16 or AMX).
 * blas_set_bf16(1) returns -1 where that cannot be (no such CPU, or no
 * oneDNN), and blas_bf16_supported() then says why.  Operands inside the
 * range blas_bf16_weights() names are kept converted until
 * blas_bf16_changed() says the weights changed; the engine calls both.
 */
int blas_bf16_supported(const char **why);
int blas_set_bf16(int on);
void blas_bf16_weights(const float *lo, size_t n);
void blas_bf16_changed(void);
/* The product through bf16 if that is on and possible: 1, else 0. */
int blas_bf16_sgemm(int ta, int tb, int m, int n, int k, float alpha,
    const float *a, int lda, const float *b, int ldb, float beta, float *c,
    int ldc);

/* "openblas (SkylakeX kernels)", "cblas", "built-in loops". */
const char *blas_describe(void);

/*
 * OpenBLAS on a CPU it does not recognise falls back to generic kernels
 * (Prescott), 5-7x slower than the ones the CPU can run.
 * blas_fix_kernels() is called first thing in main(): when OpenBLAS chose
 * generic kernels, the CPU has AVX-512 or AVX2 + FMA (Intel or AMD) and
 * OPENBLAS_CORETYPE is not set, it sets OPENBLAS_CORETYPE to the matching
 * kernels (SkylakeX; Haswell, or Zen on AMD) and re-executes the program
 * (OpenBLAS reads it only when it is loaded).  When the variable names
 * generic kernels it warns once on stderr with the fix, and replaces it
 * only with KSKEL_BLAS_FIX=force; KSKEL_BLAS_FIX=0 never re-executes.  A
 * fast kernel set named in OPENBLAS_CORETYPE (AVX2 ones on an AVX-512
 * CPU) is kept silently.  Does nothing for other BLAS libraries.
 */
void blas_fix_kernels(char *argv[]);

#endif
