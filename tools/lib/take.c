/* SPDX-License-Identifier: MIT */
/* take.c - the frame clock, the contiguity rule, the period, the spooled take */
#include <config.h>

#include <errno.h>
#include <stdlib.h>
#include <string.h>

#include "common.h"
#include "stats.h"
#include "take.h"
#include "spool-error.h"

int
take_breaks(int new_segment, int timed, double dt, double max_gap)
{
	if (new_segment)
		return 1;
	/* An untimed stream's frames are one period apart by definition. */
	if (!timed)
		return 0;
	return !(dt > 0) || (max_gap > 0 && dt > max_gap);
}

void
take_clock_init(struct take_clock *c, const ksk_header *h, double period)
{
	memset(c, 0, sizeof *c);
	c->timed = (ksk_header_fields(h) & KSK_F_TIME) != 0;
	c->period = period;
}

int
take_clock_next(struct take_clock *c, const ksk_frame *f, double max_gap, double *t, double *dt)
{
	double prev = c->t;
	int first = c->n == 0, brk;

	if (!c->timed)
		c->t = (double)c->n * c->period;
	else if (!first && f->device_us == c->device_us)
		c->t += (double)(f->host_us - c->host_us);
	else
		c->t = (double)f->device_us;
	*dt = first ? 0 : c->t - prev;
	brk = first || take_breaks(f->segment != c->segment, c->timed, *dt, max_gap);
	c->device_us = f->device_us;
	c->host_us = f->host_us;
	c->segment = f->segment;
	c->n++;
	*t = c->t;
	return brk;
}

double
take_median_step(double *steps, size_t n)
{
	size_t i, m = 0;

	for (i = 0; i < n; i++)
		if (steps[i] > 0)
			steps[m++] = steps[i];
	if (m == 0)
		return 0;
	qsort(steps, m, sizeof *steps, stats_cmp_double);
	return steps[m / 2];
}

double
take_period(const ksk_header *h, double *steps, size_t n)
{
	if (ksk_header_rate(h) > 0)
		return 1e6 / ksk_header_rate(h);
	return take_median_step(steps, n);
}

/* Bit 1 of brk[i] while the take is read: frame i changes segment (or is
 * the first), kept until take_finish() knows the maximal step. */
#define NEW_RUN 2

int
take_open(struct take *tk, const ksk_header *h, size_t max)
{
	memset(tk, 0, sizeof *tk);
	tk->h = h;
	tk->max = max;
	tk->timed = (ksk_header_fields(h) & KSK_F_TIME) != 0;
	if (ksk_header_rate(h) > 0)
		tk->period = 1e6 / ksk_header_rate(h);
	take_clock_init(&tk->clk, h, tk->period);
	return fbuf_open(&tk->fb, ksk_header_views(h), ksk_header_joints(h), max);
}

int
take_add(struct take *tk, const ksk_frame *f)
{
	double t, dt;
	int rc, brk, newrun = tk->n == 0 || f->segment != tk->clk.segment;

	if (tk->n >= tk->max)
		return -1;
	if (tk->n == tk->cap) {
		size_t ncap = tk->cap ? tk->cap * 2 : 1024;
		double *nt;
		unsigned char *nb;

		if (ncap > tk->max)
			ncap = tk->max;
		if ((nt = realloc(tk->t, ncap * sizeof *nt)) == NULL)
			return -3;
		tk->t = nt;
		if ((nb = realloc(tk->brk, ncap)) == NULL)
			return -3;
		tk->brk = nb;
		tk->cap = ncap;
	}
	if ((rc = fbuf_add(&tk->fb, f)) < 0)
		return rc == -1 ? -1 : -2;
	/* No maximal step yet: a break here is a new segment, or a step
	 * that does not go forward. */
	brk = take_clock_next(&tk->clk, f, 0, &t, &dt);
	tk->t[tk->n] = t;
	tk->brk[tk->n] = (unsigned char)(brk | (newrun ? NEW_RUN : 0));
	tk->n++;
	return 0;
}

int
take_finish(struct take *tk, double gap_periods)
{
	size_t i;

	if (tk->period <= 0 && tk->timed) {
		double *d = malloc((tk->n + 1) * sizeof *d);

		if (d == NULL)
			return -2;
		for (i = 1; i < tk->n; i++)
			d[i - 1] = tk->t[i] - tk->t[i - 1];
		tk->period = take_period(tk->h, d, tk->n > 0 ? tk->n - 1 : 0);
		free(d);
	}
	if (tk->period <= 0)
		return -1;
	for (i = 0; i < tk->n; i++) {
		if (!tk->timed)
			tk->t[i] = (double)i * tk->period;
		tk->brk[i] = i == 0 || take_breaks((tk->brk[i] & NEW_RUN) != 0, tk->timed,
		    tk->t[i] - tk->t[i - 1], gap_periods * tk->period);
	}
	return 0;
}

int
take_read(struct take *tk, size_t i, struct fbuf_frame *fr)
{
	if (fbuf_read(&tk->fb, i, fr) < 0) {
		return spool_error(SPOOL_READ);
	}
	return 0;
}

int
take_frame(struct take *tk, size_t i, ksk_frame *f)
{
	static struct fbuf_frame fr;	/* 2 KB: not on the stack */

	if (take_read(tk, i, &fr) < 0)
		return -1;
	fbuf_get(&tk->fb, &fr, f);
	return 0;
}

void
take_close(struct take *tk)
{
	fbuf_free(&tk->fb);
	free(tk->t);
	free(tk->brk);
	memset(tk, 0, sizeof *tk);
}
