/* SPDX-License-Identifier: MIT */
/*
 * check.h - kinfo --check: whether a skeleton take is plausible as a
 * recording of a person.  Frames are fed one at a time (constant memory);
 * at the end each check prints one "check: NAME: ..." line on standard
 * output, and each finding that fails a check one message on standard
 * error.  The thresholds are in check.c and in kinfo(1).
 */
#ifndef KSKEL_KINFO_CHECK_H
#define KSKEL_KINFO_CHECK_H

#include "ksk.h"

typedef struct kcheck kcheck;

/* A check of the stream with header H (a skeleton stream); NULL when out
 * of memory. */
kcheck *kcheck_new(const ksk_header *h);
void kcheck_frame(kcheck *c, const ksk_frame *f);
/* Prints the results; PATH names the stream in messages.  Returns the
 * number of checks that failed. */
int kcheck_finish(kcheck *c, const char *path);
void kcheck_free(kcheck *c);

#endif
