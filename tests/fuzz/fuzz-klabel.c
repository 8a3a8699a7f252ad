/* SPDX-License-Identifier: MIT */
/*
 * fuzz-klabel.c - libFuzzer harness for klabel's label-file parser.
 * Every input must parse or fail cleanly with a line number and a message;
 * whatever parses must answer lookups without faults.
 */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "klabel.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void
probe(const klabel_file *lf, int64_t f)
{
	double ph = klabel_phase(lf, f);

	if (!isnan(ph) && !(ph >= 0 && ph < 6.2831853071795865))
		abort();
	(void)klabel_in_contact(lf, 0, f);
	(void)klabel_in_contact(lf, 1, f);
	(void)klabel_in_range(lf, f);
}

int
LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	klabel_file lf;
	char msg[160];
	long line;
	int rc;
	size_t i;

	rc = klabel_parse((const char *)data, size, &lf, &line, msg, sizeof msg);
	if (rc < 0) {
		if (line < 1 || msg[0] == '\0' || strlen(msg) >= sizeof msg)
			abort();
		for (i = 0; msg[i] != '\0'; i++)
			if ((unsigned char)msg[i] < 0x20 || (unsigned char)msg[i] >= 0x7f)
				abort();
	} else {
		int64_t f;

		for (i = 0; i < 2; i++)
			for (size_t j = 1; j < lf.niv[i]; j++)
				if (lf.iv[i][j].first <= lf.iv[i][j - 1].last + 1)
					abort();
		for (f = 0; f < 64; f++)
			probe(&lf, f);
		/* Around every keyframe and interval end, where the lookups
		 * switch. */
		for (i = 0; i < lf.nkey && i < 256; i++)
			for (f = -1; f <= 1; f++)
				probe(&lf, lf.key[i].frame + f);
		for (int foot = 0; foot < 2; foot++)
			for (i = 0; i < lf.niv[foot] && i < 256; i++) {
				if (!klabel_in_contact(&lf, foot, lf.iv[foot][i].first) ||
				    !klabel_in_contact(&lf, foot, lf.iv[foot][i].last) ||
				    klabel_in_contact(&lf, foot, lf.iv[foot][i].last + 1))
					abort();
				probe(&lf, lf.iv[foot][i].first - 1);
			}
	}
	klabel_file_free(&lf);
	return 0;
}
