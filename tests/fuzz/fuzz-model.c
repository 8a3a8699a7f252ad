/* SPDX-License-Identifier: MIT */
/*
 * fuzz-model - libFuzzer harness for the model loader that krollout,
 * ktrain --resume and kmetric use (nn_model_read() in tools/lib/nn.c): any
 * bytes, read as a model; a model that loads runs one forward pass.  Built
 * by `make fuzz` with -fsanitize=fuzzer and the structure-aware mutator
 * below (KSK_FUZZ_MUTATOR), and by `make check` with tests/fuzz/replay.c
 * (tests/fuzz/replay-model), which replays tests/fuzz/corpus/model: small
 * valid models of each cell type (ktrain's, with and without Adam's
 * moments) and what the fuzzer kept from them.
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

#ifdef KSK_FUZZ_MUTATOR
/*
 * The structure-aware mutator (make fuzz only: libFuzzer calls it instead
 * of its own byte mutations).  Random bytes almost never make a model the
 * reader takes as far as its numeric checks, so three times in four it
 * changes one thing of a model while keeping the stream valid: a tensor
 * value (to a value at or just past a bound the reader states, a special
 * value, a scaled or bit-flipped one), a whole tensor filled with one such
 * value, a configuration value in the header's metadata, the header's
 * rate, or a tensor chunk dropped or repeated; then it recomputes every
 * CRC, so that what it finds replays through the checked build as it is.
 */
#include <math.h>
#include <string.h>
#include <zlib.h>

#include "ksk-internal.h"	/* ksk__get_u32() and the like: the format's
				   own little-endian helpers */
#include "rng.h"

size_t LLVMFuzzerMutate(uint8_t *data, size_t size, size_t max_size);
size_t LLVMFuzzerCustomMutator(uint8_t *data, size_t size, size_t max_size,
    unsigned int seed);

#define MAX_CHUNKS 64

static rng_state mrng;
/* Values at the reader's bounds (nn.h: NN_MAX_WEIGHT, NN_MIN_STD,
 * NN_MAX_STD, NN_MAX_LOSS_W; layout indices) and just past them. */
static float
interesting(float old)
{
	const float v[] = { 0.0f, -0.0f, 1.0f, -1.0f, 2.0f, 0.5f,
	    NN_MAX_WEIGHT, -NN_MAX_WEIGHT, nextafterf(NN_MAX_WEIGHT, INFINITY),
	    -nextafterf(NN_MAX_WEIGHT, INFINITY), 3.4e38f, -3.4e38f,
	    NN_MIN_STD, nextafterf(NN_MIN_STD, 0.0f), 1e-45f, NN_MAX_STD,
	    nextafterf(NN_MAX_STD, INFINITY), -NN_MAX_STD, NN_MAX_LOSS_W,
	    nextafterf(NN_MAX_LOSS_W, INFINITY), 1e-3f, 88.0f, -87.0f, 1e3f,
	    4095.0f, 4096.0f, 0.999f, 1.5f, 1e30f };
	uint32_t bits;

	switch (rng_below(&mrng, 6)) {
	case 0:
		return NAN;
	case 1:
		return rng_below(&mrng, 2) ? INFINITY : -INFINITY;
	case 2:
		return old * powf(10.0f, (float)(int)rng_below(&mrng, 9) - 2.0f);
	case 3:
		memcpy(&bits, &old, 4);
		bits ^= 1u << rng_below(&mrng, 32);
		memcpy(&old, &bits, 4);
		return old;
	default:
		return v[rng_below(&mrng, sizeof v / sizeof v[0])];
	}
}

/* Configuration values to try in a model.* metadata entry; the limits of
 * nn.h and one past them are written in by meta_vals_init(): NN_MAX_STEPS,
 * NN_MAX_UNITS and half of it (a net under NN_MAX_PARAMS). */
static char lim[6][16];
static const char *meta_vals[] = { "0", "1", "2", "3", "-1", lim[0], lim[1],
    lim[2], lim[3], lim[4], lim[5], "0.5", "0.999", "1", "1e308", "nan", "inf",
    "-0", "1.0000001", "2147483648", "lstm", "gru", "rnn", "simplernn", "tanh",
    "relu", "sigmoid", "linear", "" };

static void
meta_vals_init(void)
{
	static const int at[3] = { NN_MAX_STEPS, NN_MAX_UNITS, NN_MAX_UNITS / 2 };
	int i;

	for (i = 0; i < 3; i++) {
		snprintf(lim[2 * i], sizeof lim[0], "%d", at[i]);
		snprintf(lim[2 * i + 1], sizeof lim[0], "%d", at[i] + 1);
	}
}

/* Offsets of the chunks of a stream of SIZE bytes; their count, 0 when
 * DATA is not a stream. */
static int
chunks(const uint8_t *data, size_t size, size_t *off)
{
	size_t o = 20;
	int n = 0;

	if (size < 20 || memcmp(data, "\x89KSK", 4) != 0)
		return 0;
	while (o + 12 <= size && n < MAX_CHUNKS) {
		uint32_t len = ksk__get_u32(data + o + 4);

		if (len > size - o - 12)
			break;
		off[n++] = o;
		o += 12 + (size_t)len;
	}
	return n;
}

static void
fix_crcs(uint8_t *data, size_t size)
{
	size_t off[MAX_CHUNKS];
	int n = chunks(data, size, off), i;

	if (size >= 20)
		ksk__put_u32(data + 16, (uint32_t)crc32(0, data, 16));
	for (i = 0; i < n; i++) {
		uint32_t len = ksk__get_u32(data + off[i] + 4);

		ksk__put_u32(data + off[i] + 8 + len,
		    (uint32_t)crc32(0, data + off[i], 8 + len));
	}
}

/* The values of the tensor chunk at O: their offset and count, or 0. */
static size_t
tensor_values(const uint8_t *data, size_t o, size_t *count)
{
	uint32_t len = ksk__get_u32(data + o + 4);
	size_t p = o + 8, end = p + len, nd, k;

	if (p >= end)
		return 0;
	p += 1 + (size_t)data[p];
	if (p >= end)
		return 0;
	nd = data[p++];
	for (k = 0; k < nd && p + 4 <= end; k++)
		p += 4;
	if (k < nd || p >= end)
		return 0;
	*count = (end - p) / 4;
	return *count > 0 ? p : 0;
}

/* Replaces a model.* metadata value, or the rate, of the header at O;
 * the new size, or 0 when there was nothing to change. */
static size_t
mutate_header(uint8_t *data, size_t size, size_t max_size, size_t o)
{
	uint32_t len = ksk__get_u32(data + o + 4);
	size_t p = o + 8, end = p + len, k, n, at[KSK_MAX_META], vlen[KSK_MAX_META];
	size_t nm = 0, keylen, pick, nl, ol;
	const char *nv;

	if (len < 24)
		return 0;
	if (rng_below(&mrng, 8) == 0) {
		static const double rates[] = { 0, 1e-3, 9e-4, 1e6, 1e6 + 1, 30, 5,
		    -1, 1e300 };
		double r = rates[rng_below(&mrng, sizeof rates / sizeof rates[0])];

		memcpy(data + p + 16, &r, 8);	/* little-endian hosts only */
		return size;
	}
	p += 24;
	if (p >= end)
		return 0;
	p += 1 + (size_t)data[p];		/* units */
	if (p + 4 > end)
		return 0;
	n = ksk__get_u32(data + p);
	p += 4;
	for (k = 0; k < n && p < end; k++)	/* joints */
		p += 1 + (size_t)data[p] + 4;
	if (p + 4 > end)
		return 0;
	n = ksk__get_u32(data + p);
	p += 4;
	for (k = 0; k < n && p < end; k++) {	/* channels */
		p += 1 + (size_t)data[p];
		if (p < end)
			p += 1 + (size_t)data[p];
	}
	if (p + 4 > end)
		return 0;
	n = ksk__get_u32(data + p);
	p += 4;
	for (k = 0; k < n && p < end && nm < KSK_MAX_META; k++) {
		keylen = data[p];
		if (p + 1 + keylen + 4 > end)
			return 0;
		ol = ksk__get_u32(data + p + 1 + keylen);
		if (keylen > 6 && memcmp(data + p + 1, "model.", 6) == 0) {
			at[nm] = p + 1 + keylen;
			vlen[nm++] = ol;
		}
		p += 1 + keylen + 4 + ol;
	}
	if (nm == 0 || p > end)
		return 0;
	pick = rng_below(&mrng, nm);
	nv = meta_vals[rng_below(&mrng, sizeof meta_vals / sizeof meta_vals[0])];
	nl = strlen(nv);
	ol = vlen[pick];
	if (size - ol + nl > max_size)
		return 0;
	memmove(data + at[pick] + 4 + nl, data + at[pick] + 4 + ol,
	    size - (at[pick] + 4 + ol));
	memcpy(data + at[pick] + 4, nv, nl);
	ksk__put_u32(data + at[pick], (uint32_t)nl);
	ksk__put_u32(data + o + 4, (uint32_t)(len - ol + nl));
	return size - ol + nl;
}

size_t
LLVMFuzzerCustomMutator(uint8_t *data, size_t size, size_t max_size,
    unsigned int seed)
{
	size_t off[MAX_CHUNKS], tn[MAX_CHUNKS], out = 0;
	int n, nt = 0, i, hdr = -1;

	if (lim[0][0] == '\0')
		meta_vals_init();
	rng_seed(&mrng, seed);
	n = chunks(data, size, off);
	for (i = 0; i < n; i++) {
		if (memcmp(data + off[i], "ktns", 4) == 0)
			tn[nt++] = (size_t)i;
		else if (memcmp(data + off[i], "khdr", 4) == 0)
			hdr = i;
	}
	if (nt == 0 || rng_below(&mrng, 4) == 0)
		return LLVMFuzzerMutate(data, size, max_size);
	switch (rng_below(&mrng, 8)) {
	case 0:	/* a configuration value or the rate */
		if (hdr >= 0)
			out = mutate_header(data, size, max_size, off[hdr]);
		break;
	case 1: {	/* a tensor chunk dropped or repeated */
		size_t o = off[tn[rng_below(&mrng, nt)]], clen = 12 + ksk__get_u32(data + o + 4);

		if (rng_below(&mrng, 2)) {
			memmove(data + o, data + o + clen, size - o - clen);
			out = size - clen;
		} else if (size + clen <= max_size) {
			memmove(data + o + clen, data + o, size - o);
			out = size + clen;
		}
		break;
	}
	case 2: {	/* a whole tensor of one value */
		size_t cnt, p = tensor_values(data, off[tn[rng_below(&mrng, nt)]], &cnt), k;
		float v = interesting(1.0f);

		if (p != 0) {
			for (k = 0; k < cnt; k++)
				ksk__put_f32(data + p + 4 * k, v);
			out = size;
		}
		break;
	}
	default: {	/* one value */
		size_t cnt, p = tensor_values(data, off[tn[rng_below(&mrng, nt)]], &cnt);

		if (p != 0) {
			p += 4 * rng_below(&mrng, cnt);
			ksk__put_f32(data + p, interesting(ksk__get_f32(data + p)));
			out = size;
		}
		break;
	}
	}
	if (out == 0)
		return LLVMFuzzerMutate(data, size, max_size);
	fix_crcs(data, out);
	return out;
}
#endif
