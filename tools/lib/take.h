/* SPDX-License-Identifier: MIT */
/*
 * take.h - the rules every tool that looks at a take as a motion in time
 * must agree on: the frame clock, when two frames are contiguous, and the
 * nominal frame period; and the take itself, spooled whole to disk for
 * the tools that need every frame before they can use the first.
 *
 * The frame clock.  A frame's time, in µs, is its device timestamp; where
 * the device clock did not move from the frame before (a source without
 * one, or a repeated stamp) it is the previous frame's time plus the step
 * of the host clock; a stream without frame times (no KSK_F_TIME) has
 * frame i at i periods.
 *
 * The contiguity rule.  A frame continues the one before unless it is the
 * first, its segment differs, or, in a timed stream, its clock step is not
 * in (0, max_gap] (max_gap <= 0: no upper bound).  Tools use 1.5 nominal
 * periods for max_gap, so that one dropped frame already breaks a run;
 * windows, differences and runs of labels never cross a break.
 *
 * The frame period.  The header's rate when it has one, else the median
 * of the take's positive clock steps, which dropped frames do not move.
 */
#ifndef KSKEL_TAKE_H
#define KSKEL_TAKE_H

#include <stddef.h>
#include <stdint.h>

#include "ksk.h"
#include "spool.h"

/* The contiguity rule above: 1 when a frame does not continue the one
 * before it, given whether its segment differs (NEW_SEGMENT), whether the
 * stream is TIMED, and its clock step DT (µs). */
int take_breaks(int new_segment, int timed, double dt, double max_gap);

/* The frame clock of one stream, read frame by frame. */
struct take_clock {
	int timed;		/* the stream carries frame times */
	double period;		/* µs a frame of an untimed stream lasts */
	long n;			/* frames seen */
	int64_t device_us, host_us;	/* the last frame's stamps */
	uint32_t segment;	/* the last frame's segment */
	double t;		/* the last frame's time, µs */
};

/* Starts the clock of a stream with header H.  PERIOD (µs) places the
 * frames of an untimed stream; it is not used when H has frame times. */
void take_clock_init(struct take_clock *c, const ksk_header *h, double period);

/* Advances C to F, the stream's next frame: sets *T to F's time and *DT
 * to its step from the frame before (0 for the first), and returns 1 when
 * F does not continue that frame under MAX_GAP (the first frame does not),
 * else 0. */
int take_clock_next(struct take_clock *c, const ksk_frame *f, double max_gap, double *t,
    double *dt);

/* The median step: of the M positive values among the N clock steps
 * STEPS, which it reorders, the element at M / 2 in order (steps <= 0 are
 * not counted); 0 when no step is positive. */
double take_median_step(double *steps, size_t n);

/* The nominal period in µs: 1e6 / H's rate when it has one, else
 * take_median_step() of the N clock steps STEPS, which it reorders.
 * Returns 0 when H has no rate and no step is positive. */
double take_period(const ksk_header *h, double *steps, size_t n);

/*
 * A whole take, its frames spooled to disk (an fbuf of spool.h: some 310
 * bytes a frame with one view of the 15 NiTE joints, none in memory) and
 * its clock in memory: 9 bytes a frame, the time and the break flag that
 * every pass over the take wants at each step.
 *
 *	take_open(), then take_add() for every frame, then take_finish()
 *	for the period and the breaks; take_read() at any time after.
 */
struct take {
	const ksk_header *h;
	struct fbuf fb;		/* the frames */
	size_t n;		/* frames added */
	size_t max;		/* frames take_add() accepts */
	int timed;		/* h has frame times */
	double period;		/* µs: h's rate, else 0 until take_finish() */
	double *t;		/* [n] times, µs */
	unsigned char *brk;	/* [n] 1: not contiguous with the frame before */
	size_t cap;		/* of t and brk */
	struct take_clock clk;
};

/* An empty take of the stream with header H (kept, not copied), which
 * refuses more than MAX frames.  Returns 0, or -1 with errno set (no
 * temporary file, out of memory); take_close() is safe either way. */
int take_open(struct take *tk, const ksk_header *h, size_t max);

/* Appends F.  Returns 0; -1 when the take holds MAX frames already; -2
 * when the temporary file cannot be written, -3 out of memory (errno
 * set in both). */
int take_add(struct take *tk, const ksk_frame *f);

/* After the last take_add(): the period (take_period over the clock
 * steps, unless H has a rate) and the breaks for a maximal step of
 * GAP_PERIODS periods.  Returns 0; -1 when there is no period (H has no
 * rate and, untimed or with times that never move forward, nothing to
 * measure one by); -2 out of memory. */
int take_finish(struct take *tk, double gap_periods);

/* Reads frame I (< n) packed (see spool.h) into FR.  Returns 0, or -1
 * after reporting "cannot read a temporary file in DIR" (or "write", when
 * buffered writes failed) on standard error. */
int take_read(struct take *tk, size_t i, struct fbuf_frame *fr);

/* Reads frame I into F, which must have been set up by ksk_frame_init()
 * for H.  Returns as take_read(). */
int take_frame(struct take *tk, size_t i, ksk_frame *f);

void take_close(struct take *tk);

#endif
