/* SPDX-License-Identifier: MIT */
/*
 * fuzz-reader - libFuzzer harness for libksk's reader: any bytes, read as
 * a stream of any kind to the end.  Built by `make fuzz` with
 * -fsanitize=fuzzer, and by `make check` with tests/fuzz/replay.c to
 * replay the corpus.
 */
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "ksk.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int
LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	static ksk_frame f;
	ksk_tensor t;
	ksk_reader *r;
	FILE *fp;

	if (size == 0)
		return 0;
	fp = fmemopen((void *)data, size, "rb");
	if (fp == NULL)
		return 0;
	r = ksk_reader_open(fp);
	if (r != NULL && ksk_reader_error(r) == KSK_OK) {
		if (ksk_header_kind(ksk_reader_header(r)) == KSK_KIND_MODEL)
			while (ksk_reader_next_tensor(r, &t) == 1)
				;
		else
			while (ksk_reader_next(r, &f) == 1)
				;
	}
	if (r != NULL)
		(void)ksk_reader_errmsg(r);
	ksk_reader_close(r);
	fclose(fp);
	return 0;
}
