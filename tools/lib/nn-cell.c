/* SPDX-License-Identifier: MIT */
/* nn-cell.c - gate nonlinearities of a recurrent step, vectorised */
#include <config.h>

#include <math.h>
#include <string.h>

#include "nn.h"
#include "nn-cell.h"

/*
 * Each loop below is compiled for AVX-512, AVX2 and plain x86-64, and the
 * loader picks the widest the CPU runs.  libm's expf and tanhf are calls
 * the compiler cannot vectorise; at 128 units they took a third of a
 * training step, so in single precision the exponential is evaluated
 * inline (below), which vectorises.  The double-precision engine of the
 * gradient checks keeps libm.
 */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#define VECTOR __attribute__((optimize("O3", "no-math-errno"), \
    target_clones("avx512f", "avx2", "default")))
#else
#define VECTOR
#endif
#define INLINE static inline __attribute__((always_inline))
/* nn_gates(), here so that this file stands alone. */
#define GATES(cell) ((cell) == NN_LSTM ? 4 : (cell) == NN_GRU ? 3 : 1)

#ifdef NN_DOUBLE
INLINE double
sigm(double x)
{
	return 1 / (1 + exp(-x));
}

INLINE double
tanh_(double x)
{
	return tanh(x);
}
#else
/*
 * e^x for x in [-87, 88] (clamped outside, where the sigmoid and tanh
 * below are saturated anyway): x = n ln 2 + r with |r| <= ln 2 / 2, e^r by
 * Cephes' degree-7 polynomial (relative error about 1e-7), 2^n put into
 * the exponent bits.  Plain arithmetic, so the loops around it vectorise.
 */
INLINE float
exp_(float x)
{
	union { float f; int i; } s;
	float n, r, p;

	x = x < -87.0f ? -87.0f : x;
	x = x > 88.0f ? 88.0f : x;
	/* Round x / ln 2 to the nearest integer by the 1.5 * 2^23 trick. */
	n = (x * 1.44269504088896341f + 12582912.0f) - 12582912.0f;
	r = x - n * 0.693359375f;
	r = r - n * -2.12194440e-4f;
	p = 1.9875691500e-4f;
	p = p * r + 1.3981999507e-3f;
	p = p * r + 8.3334519073e-3f;
	p = p * r + 4.1665795894e-2f;
	p = p * r + 1.6666665459e-1f;
	p = p * r + 5.0000001201e-1f;
	p = p * r * r + r + 1.0f;
	/* A NaN x stays NaN through p (the loss check catches it), but must
	 * not reach the conversion and shift: n >= -126 is false for a NaN,
	 * which so becomes -126, and (n + 127) << 23 is never negative. */
	n = n >= -126.0f ? n : -126.0f;
	s.i = (int)((unsigned)((int)n + 127) << 23);
	return p * s.f;
}

INLINE float
sigm(float x)
{
	return 1.0f / (1.0f + exp_(-x));
}

/* tanh x = 1 - 2 / (e^2x + 1), which loses relative precision near 0,
 * where the odd series takes over. */
INLINE float
tanh_(float x)
{
	float big = 1.0f - 2.0f / (exp_(2.0f * x) + 1.0f);
	float t = x * x;
	float small = x + x * t * (-0.333333333f + t * (0.133333333f +
	    t * (-0.0539682540f + t * 0.0218694885f)));

	return (x < 0.25f && x > -0.25f) ? small : big;
}
#endif

INLINE nn_real
act(int a, nn_real x)
{
	return a == NN_RELU ? (x > 0 ? x : 0) : tanh_(x);
}

/* Derivative of the activation from its output Y. */
INLINE nn_real
dact_out(int a, nn_real y)
{
	return a == NN_RELU ? (y > 0 ? 1 : 0) : 1 - y * y;
}

/*
 * Forward, one row per call, with the activation a compile-time constant
 * in each instance so that the inner loops have no branches.
 */
INLINE void
lstm_row(int a, int H, nn_real *restrict ai, const nn_real *restrict cp,
    nn_real *restrict cn, nn_real *restrict hn)
{
	int j;

	for (j = 0; j < H; j++) {
		nn_real ig = sigm(ai[j]);
		nn_real fg = sigm(ai[H + j]);
		nn_real gg = act(a, ai[2 * H + j]);
		nn_real og = sigm(ai[3 * H + j]);
		nn_real cc = fg * cp[j] + ig * gg;
		ai[j] = ig;
		ai[H + j] = fg;
		ai[2 * H + j] = gg;
		ai[3 * H + j] = og;
		cn[j] = cc;
		hn[j] = og * act(a, cc);
	}
}

INLINE void
gru_row(int a, int H, nn_real *restrict ai, const nn_real *restrict ri,
    const nn_real *restrict hp, nn_real *restrict hn)
{
	int j;

	for (j = 0; j < H; j++) {
		nn_real zg = sigm(ai[j] + ri[j]);
		nn_real rg = sigm(ai[H + j] + ri[H + j]);
		nn_real hh = act(a, ai[2 * H + j] + rg * ri[2 * H + j]);
		ai[j] = zg;
		ai[H + j] = rg;
		ai[2 * H + j] = hh;
		hn[j] = zg * hp[j] + (1 - zg) * hh;
	}
}

INLINE void
rnn_row(int a, int H, nn_real *restrict ai, nn_real *restrict hn)
{
	int j;

	for (j = 0; j < H; j++)
		hn[j] = ai[j] = act(a, ai[j]);
}

INLINE void
forward_rows(int cell, int a, int b, int H, nn_real *A, const nn_real *rz,
    const nn_real *hp, nn_real *hn, const nn_real *cp, nn_real *cn)
{
	int i, GH = GATES(cell) * H;

	for (i = 0; i < b; i++) {
		nn_real *ai = A + (size_t)i * GH;
		size_t o = (size_t)i * H;
		if (cell == NN_LSTM)
			lstm_row(a, H, ai, cp + o, cn + o, hn + o);
		else if (cell == NN_GRU)
			gru_row(a, H, ai, rz + (size_t)i * GH, hp + o, hn + o);
		else
			rnn_row(a, H, ai, hn + o);
	}
}

VECTOR void
nn_cell_forward(int cell, int act, int b, int H, nn_real *a,
    const nn_real *rz, const nn_real *hp, nn_real *hn, const nn_real *cp,
    nn_real *cn)
{
	if (act == NN_RELU)
		forward_rows(cell, NN_RELU, b, H, a, rz, hp, hn, cp, cn);
	else
		forward_rows(cell, NN_TANH, b, H, a, rz, hp, hn, cp, cn);
}

/*
 * Backward.
 */
INLINE void
lstm_back_row(int a, int H, const nn_real *restrict ai,
    const nn_real *restrict cp, const nn_real *restrict cn,
    const nn_real *restrict dhi, nn_real *restrict dci, nn_real *restrict dzi)
{
	int j;

	for (j = 0; j < H; j++) {
		nn_real ig = ai[j], fg = ai[H + j];
		nn_real gg = ai[2 * H + j], og = ai[3 * H + j];
		nn_real ac = act(a, cn[j]);
		nn_real dC = dci[j] + dhi[j] * og * dact_out(a, ac);
		nn_real dO = dhi[j] * ac;
		dzi[j] = dC * gg * ig * (1 - ig);
		dzi[H + j] = dC * cp[j] * fg * (1 - fg);
		dzi[2 * H + j] = dC * ig * dact_out(a, gg);
		dzi[3 * H + j] = dO * og * (1 - og);
		dci[j] = dC * fg;
	}
}

INLINE void
gru_back_row(int a, int H, const nn_real *restrict ai,
    const nn_real *restrict ri, const nn_real *restrict hpi,
    nn_real *restrict dhi, nn_real *restrict dzi, nn_real *restrict drzi)
{
	int j;

	for (j = 0; j < H; j++) {
		nn_real zg = ai[j], rg = ai[H + j], hh = ai[2 * H + j];
		nn_real dZ = dhi[j] * (hpi[j] - hh);
		nn_real dn = dhi[j] * (1 - zg) * dact_out(a, hh);
		nn_real dr = dn * ri[2 * H + j];
		dzi[j] = drzi[j] = dZ * zg * (1 - zg);
		dzi[H + j] = drzi[H + j] = dr * rg * (1 - rg);
		dzi[2 * H + j] = dn;
		drzi[2 * H + j] = dn * rg;
		dhi[j] *= zg;	/* the direct path z h_{t-1} */
	}
}

INLINE void
rnn_back_row(int a, int H, const nn_real *restrict hni,
    const nn_real *restrict dhi, nn_real *restrict dzi)
{
	int j;

	for (j = 0; j < H; j++)
		dzi[j] = dhi[j] * dact_out(a, hni[j]);
}

INLINE void
backward_rows(int cell, int a, int b, int H, const nn_real *A,
    const nn_real *rz, const nn_real *hp, const nn_real *hn,
    const nn_real *cp, const nn_real *cn, nn_real *dh, nn_real *dc,
    nn_real *dz, nn_real *drz)
{
	int i, GH = GATES(cell) * H;

	for (i = 0; i < b; i++) {
		const nn_real *ai = A + (size_t)i * GH;
		nn_real *dzi = dz + (size_t)i * GH;
		size_t o = (size_t)i * H;
		if (cell == NN_LSTM)
			lstm_back_row(a, H, ai, cp + o, cn + o, dh + o, dc + o, dzi);
		else if (cell == NN_GRU)
			gru_back_row(a, H, ai, rz + (size_t)i * GH, hp + o, dh + o,
			    dzi, drz + (size_t)i * GH);
		else
			rnn_back_row(a, H, hn + o, dh + o, dzi);
	}
}

VECTOR void
nn_cell_backward(int cell, int act, int b, int H, const nn_real *a,
    const nn_real *rz, const nn_real *hp, const nn_real *hn,
    const nn_real *cp, const nn_real *cn, nn_real *dh, nn_real *dc,
    nn_real *dz, nn_real *drz)
{
	if (act == NN_RELU)
		backward_rows(cell, NN_RELU, b, H, a, rz, hp, hn, cp, cn, dh, dc,
		    dz, drz);
	else
		backward_rows(cell, NN_TANH, b, H, a, rz, hp, hn, cp, cn, dh, dc,
		    dz, drz);
}

VECTOR void
nn_bias_act(nn_real *y, const nn_real *bias, int m, int n, int relu)
{
	int i, j;

	for (i = 0; i < m; i++) {
		nn_real *restrict yi = y + (size_t)i * n;
		if (relu)
			for (j = 0; j < n; j++) {
				nn_real v = yi[j] + bias[j];
				yi[j] = v < 0 ? 0 : v;
			}
		else
			for (j = 0; j < n; j++)
				yi[j] += bias[j];
	}
}

VECTOR void
nn_colsum(nn_real *acc, const nn_real *m, int rows, int cols, int ld)
{
	int i, j;

	for (j = 0; j < cols; j++)
		acc[j] = 0;
	for (i = 0; i < rows; i++) {
		const nn_real *restrict mi = m + (size_t)i * ld;
		nn_real *restrict a = acc;
		for (j = 0; j < cols; j++)
			a[j] += mi[j];
	}
}
