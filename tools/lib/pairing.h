/* SPDX-License-Identifier: MIT */
/*
 * pairing.h - the "in." / target channel pairing of feature streams
 * (HACKING.md, "Feature streams"): kaugment writes a noisy copy in.NAME of
 * every channel NAME; ktrain reads the in. channels and predicts the
 * others; kmetric compares only the targets.  A channel is an input when
 * its name starts with "in." (case matters), and its target is the
 * channel named by the rest of it.  A stream without input channels
 * serves as both: each target is its own input.
 */
#ifndef KSKEL_PAIRING_H
#define KSKEL_PAIRING_H

#include "ksk.h"

#define PAIR_IN_PREFIX "in."

/* Nonzero when channel NAME is an input copy ("in.NAME"). */
int pair_is_input(const char *name);
/* The target an input channel NAME copies ("pos.x" for "in.pos.x"), or
 * NULL when NAME is not an input. */
const char *pair_target_of(const char *name);

enum {
	PAIR_OK = 0,
	PAIR_NOMEM = -1,	/* out of memory; P is empty */
	PAIR_NO_TARGETS = -2,	/* every channel is an input */
	PAIR_UNPAIRED = -3	/* input in_ch[bad] has no target channel */
};

/*
 * The channels of a header, split.  in_ch[0..nin) and out_ch[0..nout)
 * are channel indices in header order; in_src[i] is the index in out_ch
 * of the target input i copies.  Without input channels (HAS_INPUTS 0),
 * nin = nout and in_ch = out_ch, in_src[i] = i.
 */
typedef struct pair_layout {
	int nch, nin, nout;
	int has_inputs;		/* some channel is an in. copy */
	int *in_ch, *out_ch, *in_src;
	int bad;		/* PAIR_UNPAIRED: the index in in_ch */
} pair_layout;

/*
 * Splits H's channels into P.  Returns PAIR_OK or one of the errors
 * above; but for PAIR_NOMEM, nch, nin, nout, in_ch and out_ch are filled
 * in even on error (kaugment only asks whether there are inputs), and
 * P must be freed with pair_free().
 */
int pair_split(const ksk_header *h, pair_layout *p);
void pair_free(pair_layout *p);

#endif
