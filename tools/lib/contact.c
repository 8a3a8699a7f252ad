/* SPDX-License-Identifier: MIT */
/* contact.c - the foot-contact classifier's features, model and inference (see contact.h) */
#include <config.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "common.h"
#include "contact.h"
#include "stats.h"

int
cn_joints_from_skel(cn_joints *j, const met_skel *s, const char **why)
{
	int f, b;

	j->torso = s->root;
	for (f = 0; f < 2; f++) {
		j->foot[f] = s->foot[f];
		j->knee[f] = -1;
		for (b = 0; b < s->nbones; b++)
			if (s->bone[b][0] == s->foot[f])
				j->knee[f] = s->bone[b][1];
	}
	*why = NULL;
	if (j->torso < 0)
		*why = "torso";
	else if (j->foot[0] < 0 || j->foot[1] < 0)
		*why = j->foot[0] < 0 ? "l_foot" : "r_foot";
	else if (j->knee[0] < 0 || j->knee[1] < 0)
		*why = j->knee[0] < 0 ? "the left foot's parent (knee)" :
		    "the right foot's parent (knee)";
	return *why == NULL ? 0 : -1;
}

int
cn_stride(double rate, double period_ms)
{
	double s = rate * period_ms / 1000;

	/* a rate below the period's own still gives neighbouring frames */
	return s < 1.5 ? 1 : s > 1000 ? 1000 : (int)lround(s);
}

/* 0 when takes at RATE give the samples of PERIOD_MS within
 * CN_PERIOD_TOL, else -1 after a header message about PATH. */
static int
rate_check(const char *path, double rate, double period_ms)
{
	double got = cn_stride(rate, period_ms) * 1000 / rate;

	/* 30 Hz, 60 Hz and 120 Hz all make 33.3 ms exactly, 100 Hz 30 ms;
	 * 5 Hz makes 200 ms, six times what a 30 Hz model learnt from */
	if (fabs(got / period_ms - 1) <= CN_PERIOD_TOL)
		return 0;
	tool_header_error(path, "at %.4g Hz the window's samples are %.4g ms apart, "
	    "not the classifier's %.4g ms (kcontact train --period-ms %.4g makes one "
	    "for this rate)", rate, got, period_ms, got);
	return -1;
}

void
cn_data_free(cn_data *d)
{
	free(d->x);
	free(d->lo);
	free(d->hi);
	free(d->ground);
	memset(d, 0, sizeof *d);
}

static const float *
joint(const cn_motion *m, long k, int j)
{
	return m->pose + ((size_t)k * m->nj + (size_t)j) * 3;
}

/* The velocity of joint J at frame K: from STRIDE frames before K to K
 * (from K to STRIDE frames after at the start of [LO, HI], clamped to
 * it); mm/ms.  V[0] horizontal speed, V[1] vertical velocity.  Backward,
 * not central: the window's samples then hold every step's displacement
 * once, and a foot that lands at K is still from K on, where a central
 * difference would blur its landing over the samples each side (200 ms
 * at 5 Hz). */
static void
velocity(const cn_motion *m, long k, int j, long lo, long hi, int stride,
    double step, double v[2])
{
	long a = k - stride < lo ? lo : k - stride;
	long b = k;
	const float *pa = joint(m, a, j), *pb = joint(m, b, j);
	double dt;

	v[0] = v[1] = 0;
	if (a == b) {
		a = k;
		b = k + stride > hi ? hi : k + stride;
		if (a == b)
			return;
		pa = joint(m, a, j);
		pb = joint(m, b, j);
	}
	dt = ((double)m->index[b] - (double)m->index[a]) / step / m->rate * 1000;	/* any indices */
	if (!(dt > 0))
		dt = (double)(b - a) / m->rate * 1000;
	v[0] = hypot((double)pb[0] - pa[0], (double)pb[2] - pa[2]) / dt;
	v[1] = ((double)pb[1] - pa[1]) / dt;
}

static int
cmp_float(const void *a, const void *b)
{
	float x = *(const float *)a, y = *(const float *)b;

	return (x > y) - (x < y);
}

/* The index step of one frame period: the mean of the positive index
 * differences between consecutive frames of a segment, those more than
 * twice their median (gaps) left out; 1 when there are none.  A source's
 * dropped frame is then a gap of about two steps, and a take cut to every
 * k-th frame with its source's numbers kept (steps of k, at a rate of
 * 1 / k its source's) still has its frames one period apart; so does one
 * that ksync -r picks from a source whose rate is not a multiple of its
 * own (30 to 7 Hz: steps of 4 and 5, on average 30 / 7).  Returns 0, or
 * -1 out of memory. */
static int
index_step(const cn_motion *m, double *step)
{
	double *dv = malloc((size_t)(m->n > 0 ? m->n : 1) * sizeof *dv);
	long k, n = 0, used = 0;
	double sum = 0, med;

	if (dv == NULL)
		return -1;
	for (k = 1; k < m->n; k++)
		if (m->segment[k] == m->segment[k - 1] && m->index[k] > m->index[k - 1]) {
			/* unsigned: any two indices, no overflow */
			dv[n++] = (double)((uint64_t)m->index[k] - (uint64_t)m->index[k - 1]);
		}
	*step = 1;
	if (n > 0) {
		qsort(dv, (size_t)n, sizeof *dv, stats_cmp_double);
		med = dv[(n - 1) / 2];
		for (k = 0; k < n && dv[k] <= 2 * med; k++, used++)
			sum += dv[k];
		*step = sum / (double)used;
	}
	free(dv);
	return 0;
}

/* The ground level of each segment run: the lower quartile of the lower
 * foot's height.  The lower foot stands on the floor in at least half the
 * frames of any movement that is not mostly in the air, running included
 * (its flight phases, no foot down, take up to half of a stride), so the
 * quartile is a height of a planted foot, while the median of a run
 * falls in the air and makes every foot look lower than it is; unlike the
 * minimum, it ignores sensor noise and a few frames through the floor. */
static int
ground_levels(cn_data *d, const cn_motion *m, const cn_joints *j)
{
	float *h = malloc((size_t)(m->n > 0 ? m->n : 1) * sizeof *h);
	long k, q;

	if (h == NULL)
		return -1;
	for (k = 0; k < m->n; k = d->hi[k] + 1) {
		long len = d->hi[k] - k + 1;
		float g;

		for (q = 0; q < len; q++) {
			float l = joint(m, k + q, j->foot[0])[1];
			float r = joint(m, k + q, j->foot[1])[1];
			h[q] = l < r ? l : r;
			if (h[q] != h[q])	/* NaN: cn_data_make reports it */
				h[q] = 0;
		}
		qsort(h, (size_t)len, sizeof *h, cmp_float);
		g = h[(len - 1) / 4];
		for (q = k; q <= d->hi[k]; q++)
			d->ground[q] = g;
	}
	free(h);
	return 0;
}

int
cn_data_make(cn_data *d, const cn_motion *m, const cn_joints *j, int stride,
    long *bad)
{
	long k, i;
	size_t n = (size_t)(m->n > 0 ? m->n : 1);
	double step;

	memset(d, 0, sizeof *d);
	d->n = m->n;
	d->stride = stride;
	d->x = malloc(n * CN_NFEAT * sizeof *d->x);
	d->lo = malloc(n * sizeof *d->lo);
	d->hi = malloc(n * sizeof *d->hi);
	d->ground = malloc(n * sizeof *d->ground);
	if (d->x == NULL || d->lo == NULL || d->hi == NULL || d->ground == NULL) {
		cn_data_free(d);
		return -1;
	}
	/* runs of one segment */
	for (k = 0; k < m->n; k = i) {
		for (i = k + 1; i < m->n && m->segment[i] == m->segment[k]; i++)
			;
		for (long q = k; q < i; q++) {
			d->lo[q] = k;
			d->hi[q] = i - 1;
		}
	}
	if (index_step(m, &step) < 0 || ground_levels(d, m, j) < 0) {
		cn_data_free(d);
		return -1;
	}
	for (k = 0; k < m->n; k++) {
		float *x = d->x + (size_t)k * CN_NFEAT;
		float g = d->ground[k];
		double v[2];
		int f, c;

		for (f = 0; f < 2; f++) {
			const float *foot = joint(m, k, j->foot[f]);
			const float *other = joint(m, k, j->foot[1 - f]);
			const float *knee = joint(m, k, j->knee[f]);

			velocity(m, k, j->foot[f], d->lo[k], d->hi[k], stride, step, v);
			x[5 * f] = foot[1] - g;
			x[5 * f + 1] = (float)v[0];
			x[5 * f + 2] = (float)v[1];
			x[5 * f + 3] = knee[1] - foot[1];
			x[5 * f + 4] = foot[1] - other[1];
		}
		x[10] = joint(m, k, j->torso)[1] - g;
		for (c = 0; c < CN_NFEAT; c++)
			if (!isfinite(x[c])) {
				*bad = k;
				cn_data_free(d);
				return -2;
			}
	}
	return 0;
}

int
cn_features(cn_data *d, const char *path, const cn_motion *m, const cn_joints *j,
    double period_ms)
{
	long bad = -1;
	int rc;

	memset(d, 0, sizeof *d);
	if (rate_check(path, m->rate, period_ms) < 0)
		return -1;
	rc = cn_data_make(d, m, j, cn_stride(m->rate, period_ms), &bad);
	if (rc == -1)
		tool_error("out of memory");
	else if (rc == -2)
		tool_frame_error(path, bad, "a joint is not finite, or too large for its speed");
	return rc < 0 ? -1 : 0;
}

long
cn_window_frame(const cn_data *d, long k, int s, int half)
{
	long q = k + (long)(s - half) * d->stride;

	return q < d->lo[k] ? d->lo[k] : q > d->hi[k] ? d->hi[k] : q;
}

void
cn_model_free(cn_model *c)
{
	nn_model_free(&c->m);
	memset(c, 0, sizeof *c);
}

int
cn_model_load(cn_model *c, const char *path, int bmax)
{
	nn_model_err err;
	const char *task, *v;
	tool_in in;
	long half;
	double period;

	memset(c, 0, sizeof *c);
	if (tool_in_open(&in, path, KSK_KIND_MODEL) < 0)
		return -1;
	task = ksk_header_get_meta(in.h, "model.task");
	if (task == NULL || strcmp(task, CN_TASK) != 0) {
		tool_header_error(path, "not a foot-contact model (kcontact train makes one)");
		tool_in_close(&in);
		return -1;
	}
	if (nn_model_read(&c->m, in.r, bmax, &err) < 0) {
		nn_model_error(path, in.r, &err);
		tool_in_close(&in);
		return -1;
	}
	tool_in_close(&in);
	if ((v = ksk_header_get_meta(c->m.h, "contact.half")) == NULL ||
	    parse_long(v, &half) < 0 || half < 0 || half > CN_MAX_HALF) {
		tool_header_error(path, "bad or missing 'contact.half' (0 to %d)", CN_MAX_HALF);
		goto bad;
	}
	if ((v = ksk_header_get_meta(c->m.h, "contact.period_ms")) == NULL ||
	    parse_double(v, &period) < 0 || !(period >= 1 && period <= 1e4)) {
		tool_header_error(path, "bad or missing 'contact.period_ms' (1 to 10000)");
		goto bad;
	}
	if (c->m.net.c.nin != CN_NFEAT || c->m.net.c.nout != 1 ||
	    c->m.net.c.steps != 2 * half + 1) {
		tool_header_error(path, "the net reads %d features in %d steps and gives %d "
		    "outputs, not %d in %ld and 1", c->m.net.c.nin, c->m.net.c.steps,
		    c->m.net.c.nout, CN_NFEAT, 2 * half + 1);
		goto bad;
	}
	if (strcmp(ksk_header_channel_name(c->m.h, 0), CN_OUTPUT) != 0) {
		tool_header_error(path, "the output is '%s', not '%s'",
		    ksk_header_channel_name(c->m.h, 0), CN_OUTPUT);
		goto bad;
	}
	c->half = (int)half;
	c->period_ms = period;
	return 0;
bad:
	cn_model_free(c);
	return -1;
}

void
cn_predict(cn_model *c, const cn_data *d, int8_t (*contact)[2], float *prob)
{
	nn_net *net = &c->m.net;
	int T = net->c.steps, bmax = net->bmax;
	long w0, nw = 2 * d->n;

	/* window w: frame w / 2, seen from foot w % 2 (the right mirrored) */
	nn_no_masks(net);
	for (w0 = 0; w0 < nw; w0 += bmax) {
		int b = nw - w0 < bmax ? (int)(nw - w0) : bmax, w, t, i;
		const nn_real *y;

		for (t = 0; t < T; t++)
			for (w = 0; w < b; w++) {
				long k = (w0 + w) / 2;
				int foot = (int)((w0 + w) % 2);
				nn_real *row = nn_input_row(net, b, t, w);
				const float *x = d->x + (size_t)cn_window_frame(d, k, t,
				    c->half) * CN_NFEAT;
				for (i = 0; i < CN_NFEAT; i++) {
					int src = foot ? cn_mirror(i) : i;
					row[i] = (x[src] - c->m.in_mean[i]) / c->m.in_std[i];
				}
			}
		y = nn_forward(net, b);
		for (w = 0; w < b; w++) {
			long k = (w0 + w) / 2;
			int foot = (int)((w0 + w) % 2);
			double p = 1 / (1 + exp(-(double)y[w]));
			contact[k][foot] = p > 0.5 ? KSK_CONTACT_YES : KSK_CONTACT_NO;
			if (prob != NULL)
				prob[2 * k + foot] = (float)p;
		}
	}
}
