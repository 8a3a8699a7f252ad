/* SPDX-License-Identifier: MIT */
/*
 * nn-cell-check.c - the single-precision gate math of tools/lib/nn-cell.c
 * (its own exponential, sigmoid and tanh, vectorised) against libm in
 * double precision, over the whole range a gate sees, and one LSTM, GRU
 * and RNN step against the same step written out in double.  TAP.
 */
#include <config.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "nn.h"
#include "nn-cell.h"
#include "tap.h"

#define H 64
#define B 3
#define N 200001	/* grid points over [-40, 40] */

static double
sigm(double x)
{
	return 1 / (1 + exp(-x));
}

/* tanh and the sigmoid through RNN and LSTM steps on a grid of inputs. */
static void
check_functions(void)
{
	static float a[N], hn[N], g[4 * N], c0[N], c1[N], h1[N];
	double worst_t = 0, worst_s = 0, worst_rel = 0;
	int i;

	for (i = 0; i < N; i++) {
		float x = (float)(-40 + 80.0 * i / (N - 1));
		a[i] = x;
		g[i] = g[N + i] = g[3 * N + i] = x;
		g[2 * N + i] = 0;
		c0[i] = 0;
	}
	/* One "row" of N units: RNN gives tanh, LSTM's i, f, o gates the
	 * sigmoid. */
	nn_cell_forward(NN_RNN, NN_TANH, 1, N, a, NULL, NULL, hn, NULL, NULL);
	nn_cell_forward(NN_LSTM, NN_TANH, 1, N, g, NULL, NULL, h1, c0, c1);
	for (i = 0; i < N; i++) {
		double x = -40 + 80.0 * i / (N - 1), t = tanh((float)x);
		double s = sigm((float)x), e;
		e = fabs(hn[i] - t);
		if (e > worst_t)
			worst_t = e;
		if (fabs(t) > 1e-30 && e / fabs(t) > worst_rel)
			worst_rel = e / fabs(t);
		e = fabs(g[i] - s);
		if (e > worst_s)
			worst_s = e;
		e = fabs(g[3 * N + i] - s);
		if (e > worst_s)
			worst_s = e;
	}
	verdict(worst_t <= 2.4e-7, "tanh over [-40, 40]: worst error %.2g "
	    "<= 2.4e-7 (2 float ulps of 1)", worst_t);
	verdict(worst_rel <= 6e-7, "tanh: worst relative error %.2g <= 6e-7 "
	    "(also near 0)", worst_rel);
	verdict(worst_s <= 1.2e-7, "sigmoid over [-40, 40]: worst error %.2g "
	    "<= 1.2e-7", worst_s);
	verdict(hn[0] == -1 && hn[N - 1] == 1 && g[0] < 1e-17 && g[N - 1] == 1,
	    "saturation: tanh(-40) = %g, tanh(40) = %g, sigmoid(-40) = %.2g, "
	    "sigmoid(40) = %g", hn[0], hn[N - 1], g[0], g[N - 1]);
}

/* One step of B rows against the same step in double. */
static void
check_steps(void)
{
	static const char *const name[] = { "rnn", "lstm", "gru" };
	int cell, act, i, j;

	srand(7);
	for (cell = NN_RNN; cell <= NN_GRU; cell++)
		for (act = NN_TANH; act <= NN_RELU; act++) {
			int G = cell == NN_LSTM ? 4 : cell == NN_GRU ? 3 : 1, GH = G * H;
			float a[B * 4 * H], rz[B * 4 * H], hp[B * H], hn[B * H];
			float cp[B * H], cn[B * H], a0[B * 4 * H];
			double worst = 0;
			for (i = 0; i < B * GH; i++) {
				a[i] = (float)(rand() / (RAND_MAX + 1.0) * 6 - 3);
				rz[i] = (float)(rand() / (RAND_MAX + 1.0) * 6 - 3);
			}
			for (i = 0; i < B * H; i++) {
				hp[i] = (float)(rand() / (RAND_MAX + 1.0) * 2 - 1);
				cp[i] = (float)(rand() / (RAND_MAX + 1.0) * 4 - 2);
			}
			for (i = 0; i < B * GH; i++)
				a0[i] = a[i];
			nn_cell_forward(cell, act, B, H, a, rz, hp, hn, cp, cn);
			for (i = 0; i < B; i++)
				for (j = 0; j < H; j++) {
					const float *ai = a0 + i * GH, *ri = rz + i * GH;
#define ACT(x) (act == NN_RELU ? ((x) > 0 ? (x) : 0) : tanh(x))
					double h, e;
					if (cell == NN_RNN)
						h = ACT((double)ai[j]);
					else if (cell == NN_LSTM) {
						double c = sigm(ai[H + j]) * cp[i * H + j] +
						    sigm(ai[j]) * ACT((double)ai[2 * H + j]);
						h = sigm(ai[3 * H + j]) * ACT(c);
						e = fabs(cn[i * H + j] - c);
						if (e > worst)
							worst = e;
					} else {
						double z = sigm((double)ai[j] + ri[j]);
						double r = sigm((double)ai[H + j] + ri[H + j]);
						double n = ACT(ai[2 * H + j] + r * ri[2 * H + j]);
						h = z * hp[i * H + j] + (1 - z) * n;
					}
					e = fabs(hn[i * H + j] - h);
					if (e > worst)
						worst = e;
				}
			verdict(worst < 2e-6, "%s %s: one step of 3 x 64 units, "
			    "worst error %.2g < 2e-6 against double", name[cell],
			    act == NN_RELU ? "relu" : "tanh", worst);
		}
}

int
main(void)
{
	printf("1..%d\n", 4 + 6);
	check_functions();
	check_steps();
	return tap_failed;
}
