/* SPDX-License-Identifier: MIT */
/*
 * fuzz-kimport.c - libFuzzer harness for kimport's parsers.  The first
 * byte picks the parser (BVH, NTU, Azure JSON, Azure CSV, CSV), the rest
 * is the file.  Every input must be accepted or refused with a message,
 * never crash, hang or leak.
 */
#include <config.h>

#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "kimport.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int
LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	kimp_motion m;
	kimp_opts o;
	int format, rc;

	if (size < 1)
		return 0;
	format = KIMP_BVH + data[0] % 5;
	memset(&o, 0, sizeof o);
	kimp_motion_init(&m);
	rc = kimp_parse(&m, format, (const char *)data + 1, size - 1, &o);
	if (rc < 0 && m.err[0] == '\0')
		__builtin_trap();       /* a refusal must say why */
	kimp_motion_free(&m);
	return 0;
}
