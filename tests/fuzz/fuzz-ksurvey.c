/* SPDX-License-Identifier: MIT */
/*
 * fuzz-ksurvey.c - libFuzzer harness for what ksurvey reads from outside:
 * the study file and the forms participants post.  The input is a study
 * file, a form feed, and a form body (without the form feed: the body
 * alone, for the thesis' questionnaire with one item).  Every form is
 * parsed against the study and, when accepted, its answer page rendered.
 * Any crash, leak or sanitizer report is a bug; errors are expected.
 */
#include <config.h>

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "ksurvey.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int
LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	const uint8_t *ff = memchr(data, '\f', size);
	size_t slen = ff != NULL ? (size_t)(ff - data) : 0;
	const char *body = (const char *)data + (ff != NULL ? slen + 1 : 0);
	size_t blen = size - (ff != NULL ? slen + 1 : 0);
	char *text = malloc(slen + 16), err[256];
	ks_study s;
	ks_answer a;

	if (text == NULL)
		return 0;
	if (ff != NULL) {
		memcpy(text, data, slen);
		text[slen] = '\0';
	} else
		strcpy(text, "item a\n");
	/* A NUL ends the study text, as ksurvey refuses files with one. */
	if (ks_study_parse(&s, text, "fuzz", NULL) == 0) {
		if (s.nitem > 0 && ks_form_parse(&s, body, blen, &a, err, sizeof err) == 0) {
			ks_participant p = { .npos = 1 };
			int order = 0;
			ks_buf b = { 0 };

			p.order = &order;
			ks_page_item(&b, &s, &p, 0, &a);
			ks_buf_free(&b);
			ks_answer_free(&s, &a);
		}
		free(ks_study_format(&s));
		ks_study_free(&s);
	}
	free(text);
	return 0;
}
