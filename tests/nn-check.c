/* SPDX-License-Identifier: MIT */
/*
 * nn-check.c - checks of the ktrain engine, built in double precision
 * (NN_DOUBLE): gradients against central finite differences for every
 * cell, activation, depth and dropout setting and for the loss; Keras'
 * initialisers; dropout masks; the Adam step and the learning-rate
 * schedule against values worked out by hand; a tiny net that learns a
 * sine wave to a stated loss; same seed, same weights.  Prints TAP.
 */
#include <config.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "nn.h"
#include "tap.h"

enum { T = 3, B = 3, NIN = 3, NOUT = 2 };

static double
loss_of(nn_net *net, const double *x, const double *target, const double *w)
{
	int t, b;

	for (t = 0; t < T; t++)
		for (b = 0; b < B; b++)
			memcpy(nn_input_row(net, B, t, b), x + (t * B + b) * NIN,
			    NIN * sizeof *x);
	nn_forward(net, B);
	return nn_loss(net, B, target, w, NULL);
}

/* Largest error of the analytic gradient over all parameters, relative
 * to |numeric| + |analytic| or to 1e-3, whichever is larger. */
static double
gradcheck(const nn_config *c, unsigned seed, int nshard, int *nparam)
{
	nn_net net;
	rng_state rng;
	double x[T * B * NIN], target[B * NOUT], w[NOUT], dy[B * NOUT];
	double worst = 0, *grad;
	size_t i;

	if (nn_net_init_shards(&net, c, B, nshard) < 0)
		return INFINITY;
	rng_seed(&rng, seed);
	nn_net_init_weights(&net, &rng);
	/* Nonzero biases and larger weights, so every path carries gradient. */
	for (i = 0; i < net.nparam; i++)
		net.theta[i] += 0.3 * (2 * rng_uniform(&rng) - 1);
	for (i = 0; i < T * B * NIN; i++)
		x[i] = 2 * rng_uniform(&rng) - 1;
	for (i = 0; i < B * NOUT; i++)
		target[i] = 2 * rng_uniform(&rng) - 1;
	for (i = 0; i < NOUT; i++)
		w[i] = 0.5 + rng_uniform(&rng);
	nn_draw_masks(&net, B, &rng);
	loss_of(&net, x, target, w);
	nn_loss(&net, B, target, w, dy);
	nn_backward(&net, B, dy);
	grad = malloc(net.nparam * sizeof *grad);
	memcpy(grad, net.grad, net.nparam * sizeof *grad);
	for (i = 0; i < net.nparam; i++) {
		double keep = net.theta[i], h = 1e-6, lp, lm, num, err;
		net.theta[i] = keep + h;
		lp = loss_of(&net, x, target, w);
		net.theta[i] = keep - h;
		lm = loss_of(&net, x, target, w);
		net.theta[i] = keep;
		num = (lp - lm) / (2 * h);
		/* Relative, but absolute below 1e-3: central differences of
		 * a loss near 1 carry about 1e-10 of rounding. */
		err = fabs(num - grad[i]) / fmax(1e-3, fabs(num) + fabs(grad[i]));
		if (err > worst)
			worst = err;
	}
	*nparam = (int)net.nparam;
	free(grad);
	nn_net_free(&net);
	return worst;
}

static void
check_gradients(void)
{
	static const struct { int layers, dense; double drop, rdrop; } shape[] = {
		{ 1, 1, 0, 0 }, { 2, 2, 0.2, 0.3 }, { 2, 1, 0, 0.3 }, { 1, 2, 0.25, 0 },
	};
	int cell, act, s, n, k;

	/* Whole batches, and the batch of 3 in shards of 1 and 2 windows. */
	for (k = 1; k <= 2; k++)
		for (cell = NN_RNN; cell <= NN_GRU; cell++)
			for (act = NN_TANH; act <= NN_RELU; act++)
				for (s = 0; s < 4; s++) {
					nn_config c = { cell, act, shape[s].layers, 4,
					    shape[s].dense, 5, shape[s].drop,
					    shape[s].rdrop, T, NIN, NOUT };
					double e = gradcheck(&c, 11 + s + 4 * act + 8 * cell,
					    k, &n);
					verdict(e < 1e-6, "gradient %s %s, %d recurrent, %d "
					    "dense, dropout %g, recurrent dropout %g%s: %d "
					    "parameters, worst relative error %.2g < 1e-6",
					    nn_cell_name(cell), nn_act_name(act), c.layers,
					    c.dense_layers, c.dropout, c.rdropout,
					    k > 1 ? ", 2 shards" : "", n, e);
				}
}

static void
check_loss(void)
{
	nn_config c = { NN_LSTM, NN_TANH, 1, 3, 1, 3, 0, 0, T, NIN, NOUT };
	nn_net net;
	double target[B * NOUT], w[NOUT] = { 2, 0.5 }, dy[B * NOUT], worst = 0, l;
	int i;

	nn_net_init(&net, &c, B);
	for (i = 0; i < B * NOUT; i++) {
		net.y[i] = 0.1 * i - 0.2;
		target[i] = 0.05 * i * i;
	}
	/* By hand: sum_b sum_j w_j (y - t)^2 / (B NOUT). */
	l = nn_loss(&net, B, target, w, dy);
	{
		double want = 0;
		for (i = 0; i < B * NOUT; i++) {
			double e = (0.1 * i - 0.2) - 0.05 * i * i;
			want += w[i % NOUT] * e * e;
		}
		want /= B * NOUT;
		verdict(fabs(l - want) < 1e-15, "weighted mse %.12g equals %.12g", l, want);
	}
	for (i = 0; i < B * NOUT; i++) {
		double keep = net.y[i], lp, lm, num;
		net.y[i] = keep + 1e-6;
		lp = nn_loss(&net, B, target, w, NULL);
		net.y[i] = keep - 1e-6;
		lm = nn_loss(&net, B, target, w, NULL);
		net.y[i] = keep;
		num = (lp - lm) / 2e-6;
		worst = fmax(worst, fabs(num - dy[i]) / fmax(1e-6, fabs(num) + fabs(dy[i])));
	}
	verdict(worst < 1e-8, "loss gradient: worst relative error %.2g < 1e-8", worst);
	nn_net_free(&net);
}

static void
check_init(void)
{
	nn_config c = { NN_LSTM, NN_TANH, 1, 6, 1, 4, 0.3, 0.2, T, NIN, NOUT };
	nn_net net, net2;
	rng_state rng;
	double worst = 0, lim = sqrt(6.0 / (NIN + 24)), big = 0, frac, keep;
	int i, j, k, bias_ok = 1, nz = 0, bad = 0;

	nn_net_init(&net, &c, B);
	rng_seed(&rng, 5);
	nn_net_init_weights(&net, &rng);
	/* Orthogonal (6, 24): the rows are orthonormal. */
	for (i = 0; i < 6; i++)
		for (j = 0; j < 6; j++) {
			double d = 0;
			for (k = 0; k < 24; k++)
				d += net.rec[0].U[i * 24 + k] * net.rec[0].U[j * 24 + k];
			worst = fmax(worst, fabs(d - (i == j)));
		}
	verdict(worst < 1e-12, "orthogonal recurrent kernel: |U U^T - I| %.2g", worst);
	for (i = 0; i < NIN * 24; i++)
		big = fmax(big, fabs(net.rec[0].W[i]));
	verdict(big <= lim && big > 0.8 * lim, "glorot-uniform kernel within "
	    "+-%.4f (largest %.4f)", lim, big);
	for (j = 0; j < 24; j++)
		if (net.rec[0].b[j] != (j >= 6 && j < 12))
			bias_ok = 0;
	verdict(bias_ok, "lstm bias zero except the forget gate's 1");
	/* Masks: values 0 or 1/(1-p), about p of them 0. */
	nn_draw_masks(&net, B, &rng);
	for (i = 0; i < 4 * B * NIN; i++) {
		double m = net.rw[0].mx[i];
		nz += m == 0;
		bad += m != 0 && fabs(m - 1 / 0.7) > 1e-12;
	}
	frac = (double)nz / (4 * B * NIN);
	verdict(bad == 0 && frac > 0.05 && frac < 0.6, "dropout masks are 0 or "
	    "1/(1-p); %d of %d zero", nz, 4 * B * NIN);
	/* Same seed, same weights. */
	nn_net_init(&net2, &c, B);
	rng_seed(&rng, 5);
	nn_net_init_weights(&net2, &rng);
	verdict(memcmp(net.theta, net2.theta, net.nparam * sizeof *net.theta) == 0,
	    "same seed gives the same %zu weights", net.nparam);
	keep = net2.theta[0];
	rng_seed(&rng, 6);
	nn_net_init_weights(&net2, &rng);
	verdict(net2.theta[0] != keep, "another seed gives other weights");
	nn_net_free(&net);
	nn_net_free(&net2);
}

static void
check_adam(void)
{
	nn_config c = { NN_RNN, NN_TANH, 1, 1, 1, 1, 0, 0, 1, 1, 1 };
	nn_adam a = { 0.1, 0.9, 0.999, 1e-7, 1, 10000 };
	nn_adam s = { 1e-4, 0.9, 0.999, 1e-7, 0.9, 10000 };
	/* By hand, Keras' rule: m = b1 m + (1-b1) g, v = b2 v + (1-b2) g^2,
	 * theta -= lr sqrt(1-b2^t)/(1-b1^t) m / (sqrt(v) + eps). */
	static const double want[3] = { 0.9000006324515321, 0.8733670792079219,
	    0.8393243524819285 };
	static const double g[3] = { 0.5, -0.25, 0.125 };
	nn_net net;
	int t;

	nn_net_init(&net, &c, 1);
	nn_net_adam_init(&net);
	memset(net.theta, 0, net.nparam * sizeof *net.theta);
	net.theta[0] = 1;
	for (t = 0; t < 3; t++) {
		memset(net.grad, 0, net.nparam * sizeof *net.grad);
		net.grad[0] = g[t];
		nn_adam_step(&net, &a, t);
		verdict(fabs(net.theta[0] - want[t]) < 1e-13, "adam step %d: %.16g "
		    "equals %.16g", t + 1, net.theta[0], want[t]);
	}
	verdict(net.theta[1] == 0, "adam leaves a zero-gradient weight alone");
	verdict(nn_adam_lr(&s, 0) == 1e-4, "learning rate of the first batch is 1e-4");
	verdict(fabs(nn_adam_lr(&s, 5000) - 9.486832980505138e-05) < 1e-18,
	    "learning rate after 5000 batches is 1e-4 * 0.9^0.5");
	verdict(fabs(nn_adam_lr(&s, 10000) - 9e-05) < 1e-18,
	    "learning rate after 10000 batches is 9e-5");
	verdict(fabs(nn_adam_lr(&s, 25000) - 7.684334714209163e-05) < 1e-18,
	    "learning rate after 25000 batches is 1e-4 * 0.9^2.5");
	nn_net_free(&net);
}

/* nn_backward_adam() against nn_backward() then nn_adam_step(), whole
 * batches and in 2 shards: the same weights and moments, bit for bit. */
static void
check_backward_adam(void)
{
	nn_config c = { NN_GRU, NN_TANH, 2, 4, 1, 5, 0.2, 0.3, T, NIN, NOUT };
	nn_adam a = { 0.01, 0.9, 0.999, 1e-7, 0.9, 10 };
	double x[T * B * NIN], target[B * NOUT], w[NOUT] = { 1, 2 }, dy[B * NOUT];
	int k, i, t, b, step;

	for (k = 1; k <= 2; k++) {
		nn_net net[2];
		rng_state rng[2];
		for (i = 0; i < 2; i++) {
			nn_net_init_shards(&net[i], &c, B, k);
			nn_net_adam_init(&net[i]);
			rng_seed(&rng[i], 21);
			nn_net_init_weights(&net[i], &rng[i]);
		}
		for (step = 0; step < 3; step++)
			for (i = 0; i < 2; i++) {
				rng_state xr;
				rng_seed(&xr, 100 + step);
				for (t = 0; t < T * B * NIN; t++)
					x[t] = 2 * rng_uniform(&xr) - 1;
				for (t = 0; t < B * NOUT; t++)
					target[t] = rng_uniform(&xr);
				nn_draw_masks(&net[i], B, &rng[i]);
				for (t = 0; t < T; t++)
					for (b = 0; b < B; b++)
						memcpy(nn_input_row(&net[i], B, t, b),
						    x + (t * B + b) * NIN, NIN * sizeof *x);
				nn_forward(&net[i], B);
				nn_loss(&net[i], B, target, w, dy);
				if (i == 0) {
					nn_backward(&net[i], B, dy);
					nn_adam_step(&net[i], &a, step);
				} else
					nn_backward_adam(&net[i], B, dy, &a, step);
			}
		verdict(memcmp(net[0].theta, net[1].theta,
		    net[0].nparam * sizeof *net[0].theta) == 0 &&
		    memcmp(net[0].adam_m, net[1].adam_m,
		    net[0].nparam * sizeof *net[0].adam_m) == 0 &&
		    memcmp(net[0].adam_v, net[1].adam_v,
		    net[0].nparam * sizeof *net[0].adam_v) == 0,
		    "backward with adam fused, %d shard%s: the weights and moments "
		    "of backward then adam after 3 batches", k, k > 1 ? "s" : "");
		nn_net_free(&net[0]);
		nn_net_free(&net[1]);
	}
}

/* A one-channel sine sampled every 0.5 rad: from 5 steps, the next. */
static void
check_learning(void)
{
	nn_config c = { NN_LSTM, NN_TANH, 1, 8, 1, 8, 0, 0, 5, 1, 1 };
	nn_adam a = { 0.01, 0.9, 0.999, 1e-7, 1, 10000 };
	nn_net net;
	rng_state rng;
	double w = 1, target[16], dy[16], first = 0, last = 0, l;
	int step, b, t;

	nn_net_init(&net, &c, 16);
	nn_net_adam_init(&net);
	rng_seed(&rng, 3);
	nn_net_init_weights(&net, &rng);
	for (step = 0; step < 400; step++) {
		for (b = 0; b < 16; b++) {
			int s0 = (int)(rng_next(&rng) % 200);
			for (t = 0; t < 5; t++)
				*nn_input_row(&net, 16, t, b) = sin(0.5 * (s0 + t));
			target[b] = sin(0.5 * (s0 + 5));
		}
		nn_forward(&net, 16);
		l = nn_loss(&net, 16, target, &w, dy);
		nn_backward(&net, 16, dy);
		nn_adam_step(&net, &a, step);
		if (step < 10)
			first += l / 10;
		if (step >= 390)
			last += l / 10;
	}
	verdict(first > 0.1 && last < 2e-3, "lstm 1x8 learns a sine in 400 "
	    "batches: mse %.3g -> %.2g < 2e-3", first, last);
	nn_net_free(&net);
}

int
main(void)
{
	printf("1..%d\n", 48 + 2 + 6 + 8 + 2 + 1);
	check_gradients();
	check_loss();
	check_init();
	check_adam();
	check_backward_adam();
	check_learning();
	return tap_failed;
}
