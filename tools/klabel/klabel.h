/* SPDX-License-Identifier: MIT */
/*
 * klabel.h - the label file of klabel(1): its parser and the lookups that
 * turn it into per-frame contacts and phase.  The parser needs nothing but
 * libc, so that the fuzz harness (tests/fuzz/fuzz-klabel.c) can build it
 * alone.
 */
#ifndef KSKEL_KLABEL_H
#define KSKEL_KLABEL_H

#include <stddef.h>
#include <stdint.h>

/* Limits: frame numbers are 0..KLABEL_MAX_FRAME; a file holds at most
 * KLABEL_MAX_ITEMS intervals and keyframes together. */
#define KLABEL_MAX_FRAME 1000000000000000LL
#define KLABEL_MAX_ITEMS 1000000
#define KLABEL_MAX_BYTES (64u << 20)

typedef struct klabel_interval {
	int64_t first, last;		/* inclusive frame indices */
} klabel_interval;

typedef struct klabel_key {
	int64_t frame;
	double phase;			/* radians, [0, 2 pi) */
} klabel_key;

typedef struct klabel_file {
	int has_foot[2];		/* a 'left' / 'right' line was seen */
	klabel_interval *iv[2];		/* per foot, sorted and merged */
	size_t niv[2], capiv[2];
	klabel_key *key;		/* phase keyframes, increasing frame */
	size_t nkey, capkey;
	int has_range;			/* a 'frames' line was seen */
	int64_t range_first, range_last;
} klabel_file;

/*
 * Parses LEN bytes of BUF (need not be NUL-terminated) into LF, which it
 * initialises.  Returns 0, or -1 with *LINE set to the 1-based line of the
 * fault and MSG (MSGSIZE bytes) to a lower-case message without a final
 * period, control characters from the input replaced by '?'.  -2 means out
 * of memory.  In all cases klabel_file_free() must be called.
 */
int klabel_parse(const char *buf, size_t len, klabel_file *lf, long *line,
    char *msg, size_t msgsize);
void klabel_file_free(klabel_file *lf);

/* 1 if FRAME lies in one of FOOT's intervals, else 0. */
int klabel_in_contact(const klabel_file *lf, int foot, int64_t frame);
/* The phase of FRAME interpolated between the keyframes around it (each
 * step goes forward, by a whole cycle when two keyframes have the same
 * phase), or NaN outside the first..last keyframe. */
double klabel_phase(const klabel_file *lf, int64_t frame);
/* 1 if FRAME is inside the file's 'frames' range (or there is none). */
int klabel_in_range(const klabel_file *lf, int64_t frame);

#endif
