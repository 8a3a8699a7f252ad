/* SPDX-License-Identifier: MIT */
/*
 * fuzz-model - libFuzzer harness for the model loader that krollout,
 * ktrain --resume and kmetric use (nn_model_read() in tools/lib/nn.c): any
 * bytes, read as a model; a model that loads runs one forward pass.  Built
 * by `make fuzz` with -fsanitize=fuzzer, and by `make check` with
 * tests/fuzz/replay.c (tests/fuzz/replay-model).
 */
#include <config.h>

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "ksk.h"
#include "nn.h"
#include "nn-model.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int
LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	nn_model_err err;
	ksk_reader *r;
	nn_model m;
	FILE *fp;

	if (size == 0)
		return 0;
	fp = fmemopen((void *)data, size, "rb");
	if (fp == NULL)
		return 0;
	r = ksk_reader_open(fp);
	if (r != NULL && ksk_reader_error(r) == KSK_OK &&
	    nn_model_read(&m, r, 2, &err) == 0) {
		int t, i, j;
		for (t = 0; t < m.net.c.steps; t++)
			for (i = 0; i < 2; i++)
				for (j = 0; j < m.net.c.nin; j++)
					nn_input_row(&m.net, 2, t, i)[j] = (nn_real)(j % 7) - 3;
		nn_no_masks(&m.net);
		(void)nn_forward(&m.net, 2);
		nn_model_free(&m);
	}
	ksk_reader_close(r);
	fclose(fp);
	return 0;
}
