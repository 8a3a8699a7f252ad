/* SPDX-License-Identifier: MIT */
/*
 * pairing-check - tools/lib/pairing.c on headers made here: which
 * channels are inputs, their targets, and the failures (every channel an
 * input, an input without its target, names that only look like inputs).
 */
#include <config.h>

#include <stdio.h>
#include <string.h>

#include "ksk.h"
#include "pairing.h"
#include "tap.h"

/* A feature header of the N channels NAMES (NULL if one is refused). */
static ksk_header *
header(int n, const char *const *names)
{
	ksk_header *h = ksk_header_new(KSK_KIND_FEATURE);
	int i;

	for (i = 0; h != NULL && i < n; i++)
		if (ksk_header_add_channel(h, names[i], "mm") < 0) {
			ksk_header_free(h);
			return NULL;
		}
	return h;
}

/* "a b c" of the N ints V. */
static const char *
ints(const int *v, int n)
{
	static char buf[4][256];
	static int k;
	char *b = buf[k++ % 4];
	size_t len = 0;
	int i;

	b[0] = '\0';
	for (i = 0; i < n && len < 200; i++)
		len += (size_t)snprintf(b + len, 256 - len, "%s%d", i ? " " : "", v[i]);
	return b;
}

/* Splits the N channels NAMES and checks the return value RC, and, when
 * RC is not an error, IN_CH, OUT_CH and IN_SRC ("a b c" each); with
 * PAIR_UNPAIRED, BAD in place of IN_SRC. */
static void
check(const char *what, int n, const char *const *names, int rc, int has,
    const char *in_ch, const char *out_ch, const char *in_src)
{
	ksk_header *h = header(n, names);
	pair_layout p;
	int got;

	if (h == NULL) {
		verdict(0, "%s: the header takes the names", what);
		return;
	}
	got = pair_split(h, &p);
	if (got != rc || p.has_inputs != has) {
		verdict(0, "%s: returns %d (expected %d), has_inputs %d (expected %d)",
		    what, got, rc, p.has_inputs, has);
	} else if (rc == PAIR_UNPAIRED) {
		char bad[16];
		snprintf(bad, sizeof bad, "%d", p.bad);
		verdict(strcmp(bad, in_src) == 0 && strcmp(ints(p.in_ch, p.nin), in_ch) == 0,
		    "%s: unpaired input %s (expected %s) of inputs '%s'", what, bad,
		    in_src, ints(p.in_ch, p.nin));
	} else if (rc == PAIR_NO_TARGETS) {
		verdict(p.nout == 0 && strcmp(ints(p.in_ch, p.nin), in_ch) == 0,
		    "%s: no targets, inputs '%s'", what, ints(p.in_ch, p.nin));
	} else {
		const char *gi = ints(p.in_ch, p.nin), *go = ints(p.out_ch, p.nout),
		    *gs = ints(p.in_src, p.nin);
		verdict(p.nch == n && strcmp(gi, in_ch) == 0 && strcmp(go, out_ch) == 0 &&
		    strcmp(gs, in_src) == 0,
		    "%s: inputs '%s' (expected '%s'), targets '%s' ('%s'), sources '%s' ('%s')",
		    what, gi, in_ch, go, out_ch, gs, in_src);
	}
	pair_free(&p);
	ksk_header_free(h);
}

int
main(void)
{
	static const char *const aug[] = { "in.a", "in.b", "a", "b" };
	static const char *const mixed[] = { "b", "in.a", "a", "in.b" };
	static const char *const plain[] = { "pos.x", "vel.x" };
	static const char *const allin[] = { "in.a", "in.b" };
	static const char *const orphan[] = { "in.a", "in.c", "a" };
	static const char *const lookalike[] = { "IN.a", "in", "ina", "in_a", "a" };
	static const char *const nested[] = { "in.in.a", "in.a", "a" };
	static const char *const prefix[] = { "in.", "x" };
	static const char *const partial[] = { "in.a", "a", "b" };

	printf("1..%d\n", 14);
	check("kaugment's layout", 4, aug, PAIR_OK, 1, "0 1", "2 3", "0 1");
	check("inputs and targets interleaved", 4, mixed, PAIR_OK, 1, "1 3", "0 2", "1 0");
	check("no inputs: the targets are their own inputs", 2, plain, PAIR_OK, 0,
	    "0 1", "0 1", "0 1");
	check("every channel an input", 2, allin, PAIR_NO_TARGETS, 1, "0 1", "", "");
	check("an input without its target", 3, orphan, PAIR_UNPAIRED, 1, "0 1", "", "1");
	check("IN., in, ina, in_a are targets (case and the dot matter)", 5, lookalike,
	    PAIR_OK, 0, "0 1 2 3 4", "0 1 2 3 4", "0 1 2 3 4");
	check("in.in.a copies in.a, an input, not a target", 3, nested, PAIR_UNPAIRED, 1,
	    "0 1", "", "0");
	check("'in.' alone has the empty target", 2, prefix, PAIR_UNPAIRED, 1, "0", "", "0");
	check("a target without an input is still a target", 3, partial, PAIR_OK, 1,
	    "0", "1 2", "0");
	verdict(pair_is_input("in.pos.x") && !pair_is_input("pos.x") &&
	    !pair_is_input("in") && !pair_is_input("IN.x") && pair_is_input("in."),
	    "pair_is_input: in.pos.x, in. yes; pos.x, in, IN.x no");
	verdict(strcmp(pair_target_of("in.pos.x"), "pos.x") == 0,
	    "pair_target_of(in.pos.x) is pos.x");
	verdict(pair_target_of("pos.x") == NULL && pair_target_of("in") == NULL,
	    "pair_target_of a target is NULL");
	verdict(strcmp(pair_target_of("in."), "") == 0, "pair_target_of(in.) is empty");
	{
		ksk_header *h = header(0, NULL);
		pair_layout p;
		int rc = pair_split(h, &p);
		verdict(rc == PAIR_NO_TARGETS && p.nch == 0 && p.nin == 0,
		    "no channels at all: no targets (%d)", rc);
		pair_free(&p);
		ksk_header_free(h);
	}
	return tap_failed;
}
