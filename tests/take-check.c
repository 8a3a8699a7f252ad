/* SPDX-License-Identifier: MIT */
/*
 * take-check.c - tools/lib/take.c on cases worked out by hand: the
 * contiguity rule (gaps, dt == 0, steps backwards, segments, untimed
 * streams), the frame clock (device time, host time where the device
 * clock did not move), the period (header rate, median step), and a
 * spooled take read back frame for frame.  TAP.
 */
#include <config.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ksk.h"
#include "take.h"
#include "tap.h"

static ksk_header *
header(unsigned fields, double rate)
{
	ksk_header *h = ksk_header_new(KSK_KIND_SKELETON);

	if (h == NULL || ksk_header_set_nite_joints(h) != KSK_OK ||
	    ksk_header_set_fields(h, fields) != KSK_OK || ksk_header_set_rate(h, rate) != KSK_OK) {
		fprintf(stderr, "take-check: cannot make a header\n");
		exit(99);
	}
	return h;
}

static void
check_rule(void)
{
	verdict(take_breaks(1, 1, 33333, 50000) == 1, "a new segment breaks");
	verdict(take_breaks(1, 0, 0, 0) == 1, "a new segment breaks an untimed stream");
	verdict(take_breaks(0, 0, -5, 50000) == 0 && take_breaks(0, 0, 1e9, 50000) == 0,
	    "untimed frames never break on time");
	verdict(take_breaks(0, 1, 33333, 50000) == 0, "a step of one period continues");
	verdict(take_breaks(0, 1, 50000, 50000) == 0, "a step of exactly max_gap continues");
	verdict(take_breaks(0, 1, 50001, 50000) == 1, "a step over max_gap breaks");
	verdict(take_breaks(0, 1, 0, 50000) == 1, "dt == 0 breaks");
	verdict(take_breaks(0, 1, -1, 50000) == 1, "a step backwards breaks");
	verdict(take_breaks(0, 1, NAN, 50000) == 1, "a NaN step breaks");
	verdict(take_breaks(0, 1, 1e12, 0) == 0, "max_gap 0: no upper bound");
}

/* Frames as (device, host, segment); expected time, step and break. */
struct step {
	int64_t dev, host;
	uint32_t seg;
	double t, dt;
	int brk;
};

static void
run_clock(const char *what, const ksk_header *h, double period, double max_gap,
    const struct step *s, int n)
{
	struct take_clock c;
	ksk_frame f;
	int i, bad = -1;
	double t = 0, dt = 0;
	int brk = 0;

	ksk_frame_init(&f, h);
	take_clock_init(&c, h, period);
	for (i = 0; i < n && bad < 0; i++) {
		f.device_us = s[i].dev;
		f.host_us = s[i].host;
		f.segment = s[i].seg;
		brk = take_clock_next(&c, &f, max_gap, &t, &dt);
		if (t != s[i].t || dt != s[i].dt || brk != s[i].brk)
			bad = i;
	}
	if (bad < 0)
		verdict(1, "%s", what);
	else
		verdict(0, "%s: frame %d: t %.0f dt %.0f break %d, expected %.0f %.0f %d", what, bad,
		    t, dt, brk, s[bad].t, s[bad].dt, s[bad].brk);
}

static void
check_clock(void)
{
	ksk_header *timed = header(KSK_F_TIME, 30), *untimed = header(0, 30);
	/* 30 Hz, a frame dropped after the third (a 66667 µs step), a step
	 * backwards, then a new segment. */
	static const struct step gaps[] = {
		{ 0, 5, 0, 0, 0, 1 },
		{ 33333, 33338, 0, 33333, 33333, 0 },
		{ 66667, 66672, 0, 66667, 33334, 0 },
		{ 133333, 133338, 0, 133333, 66666, 1 },
		{ 166667, 166672, 0, 166667, 33334, 0 },
		{ 150000, 200005, 0, 150000, -16667, 1 },
		{ 183333, 233338, 1, 183333, 33333, 1 },
		{ 216667, 266672, 1, 216667, 33334, 0 },
	};
	/* A repeated device stamp: the host step stands in for it, so that
	 * the repeat and the frame after it continue; a repeat of both
	 * stamps is dt == 0 and breaks. */
	static const struct step repeat[] = {
		{ 1000, 500, 0, 1000, 0, 1 },
		{ 34333, 33833, 0, 34333, 33333, 0 },
		{ 34333, 67000, 0, 67500, 33167, 0 },
		{ 101000, 100500, 0, 101000, 33500, 0 },
		{ 101000, 100500, 0, 101000, 0, 1 },
		{ 134333, 133833, 0, 134333, 33333, 0 },
	};
	/* No device clock at all (stamps 0): host steps; a host gap of
	 * 100 ms breaks. */
	static const struct step hostonly[] = {
		{ 0, 1000, 0, 0, 0, 1 },
		{ 0, 34333, 0, 33333, 33333, 0 },
		{ 0, 67667, 0, 66667, 33334, 0 },
		{ 0, 167667, 0, 166667, 100000, 1 },
		{ 0, 201000, 0, 200000, 33333, 0 },
	};
	/* Untimed: frame i at i periods whatever the stamps; only segments
	 * break. */
	static const struct step notime[] = {
		{ 0, 0, 0, 0, 0, 1 },
		{ 999, 5, 0, 40000, 40000, 0 },
		{ 0, 0, 0, 80000, 40000, 0 },
		{ 0, 0, 2, 120000, 40000, 1 },
	};

	run_clock("30 Hz with a dropped frame, a step back and a new segment", timed, 0, 50000,
	    gaps, (int)(sizeof gaps / sizeof *gaps));
	run_clock("a repeated device stamp takes the host step; both repeated is dt == 0", timed, 0,
	    50000, repeat, (int)(sizeof repeat / sizeof *repeat));
	run_clock("without a device clock the host clock runs the frames", timed, 0, 50000,
	    hostonly, (int)(sizeof hostonly / sizeof *hostonly));
	run_clock("an untimed stream: i periods, breaks only at segments", untimed, 40000, 50000,
	    notime, (int)(sizeof notime / sizeof *notime));
	ksk_header_free(timed);
	ksk_header_free(untimed);
}

static void
check_period(void)
{
	ksk_header *rated = header(KSK_F_TIME, 25), *bare = header(KSK_F_TIME, 0);
	double steps[] = { 33333, 66667, 0, 33334, -5, 33333, 100000 };
	double none[] = { 0, -1 };
	double one[] = { 40000 };
	double p;

	p = take_period(rated, steps, sizeof steps / sizeof *steps);
	verdict(p == 40000, "the header's rate (25 Hz) is 40000 us (got %.17g)", p);
	/* Positive steps in order: 33333 33333 33334 66667 100000; N / 2 = 2. */
	p = take_period(bare, steps, sizeof steps / sizeof *steps);
	verdict(p == 33334, "no rate: the median positive step, 33334 us (got %.17g)", p);
	p = take_period(bare, none, 2);
	verdict(p == 0, "no rate and no positive step: 0 (got %.17g)", p);
	p = take_period(bare, one, 1);
	verdict(p == 40000, "one step is its own median (got %.17g)", p);
	ksk_header_free(rated);
	ksk_header_free(bare);
}

/* A take of 40 frames, 30 Hz stamps but no rate in the header: frame 10
 * dropped, frame 25 repeats 24's stamps, segment 1 from frame 30.  Read
 * back, every frame must be the one added. */
static void
check_take(void)
{
	ksk_header *h = header(KSK_F_TIME | KSK_F_LABELS, 0);
	struct take tk;
	ksk_frame f, g;
	int i, k, rc, same = 1, brkok = 1;
	int64_t t = 0;

	ksk_frame_init(&f, h);
	ksk_frame_init(&g, h);
	if (take_open(&tk, h, 39) < 0) {
		verdict(0, "take_open");
		return;
	}
	for (i = 0, k = 0; k < 41; k++) {
		if (k == 10)
			continue;
		f.index = k;
		if (k != 25)
			t = (int64_t)k * 33333;
		f.device_us = t;
		f.host_us = t + 7;
		f.segment = k >= 30;
		f.contact[0] = (int8_t)(k % 3 - 1);
		f.contact[1] = (int8_t)(k % 2);
		f.phase = (float)k / 8;
		f.view[0].joint[14][1] = (float)k * 1.5f;
		f.view[0].conf[3] = 0.25f;
		rc = take_add(&tk, &f);
		if (i < 39 && rc != 0)
			same = 0;
		if (i == 39)
			verdict(rc == -1, "the 40th frame of a take of at most 39 is refused (%d)", rc);
		i++;
	}
	verdict(tk.n == 39 && same, "39 frames added (%zu)", tk.n);
	rc = take_finish(&tk, 1.5);
	verdict(rc == 0 && tk.period == 33333,
	    "no rate: the period is the median step, 33333 us (rc %d, %.17g)", rc, tk.period);
	/* Breaks: position 0; position 10 (frame 11, after the drop);
	 * position 24 (frame 25, both stamps repeated: dt == 0) and 25
	 * (frame 26, two periods after the repeated time); position 29
	 * (frame 30, the new segment). */
	for (i = 0; i < (int)tk.n; i++) {
		int want = i == 0 || i == 10 || i == 24 || i == 25 || i == 29;

		if (tk.brk[i] != want)
			brkok = 0;
	}
	verdict(brkok, "breaks at the first frame, the drop, the repeat, the step after it and the new segment");
	for (i = 0; i < (int)tk.n && same; i++) {
		k = i < 10 ? i : i + 1;
		if (take_frame(&tk, (size_t)i, &g) < 0 || g.index != k ||
		    g.device_us != (k == 25 ? 24 * 33333 : (int64_t)k * 33333) ||
		    g.segment != (uint32_t)(k >= 30) || g.contact[0] != k % 3 - 1 ||
		    g.contact[1] != k % 2 || g.phase != (float)k / 8 ||
		    g.view[0].joint[14][1] != (float)k * 1.5f || g.view[0].conf[3] != 0.25f)
			same = 0;
	}
	verdict(same, "every frame reads back as it was added");
	take_close(&tk);
	ksk_header_free(h);
}

int
main(void)
{
	printf("1..%d\n", 10 + 4 + 4 + 5);
	check_rule();
	check_clock();
	check_period();
	check_take();
	return tap_failed;
}
