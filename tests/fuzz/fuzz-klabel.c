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
		for (f = 0; f < 64; f++) {
			double ph = klabel_phase(&lf, f);

			if (!isnan(ph) && !(ph >= 0 && ph < 6.2831853071795865))
				abort();
			(void)klabel_in_contact(&lf, 0, f);
			(void)klabel_in_contact(&lf, 1, f);
			(void)klabel_in_range(&lf, f);
		}
	}
	klabel_file_free(&lf);
	return 0;
}
