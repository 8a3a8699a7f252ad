/* SPDX-License-Identifier: MIT */
/*
 * fuzz-npy.c - libFuzzer harness for kimport's NumPy reader: the .npy
 * header parser, and the .npz (zip) directory and inflate in front of it.
 * The first byte picks the options (which member, which map), the rest is
 * the file.  Every input must be accepted or refused with a message.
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
	int rc;

	if (size < 1)
		return 0;
	memset(&o, 0, sizeof o);
	if (data[0] & 1)
		strcpy(o.member, "joints");
	if (data[0] & 2)
		strcpy(o.map.name[KSK_J_TORSO], "2");
	if (data[0] & 4)
		o.up_axis = 'z';
	kimp_motion_init(&m);
	rc = kimp_parse(&m, KIMP_NPY, (const char *)data + 1, size - 1, &o);
	if (rc < 0 && m.err[0] == '\0')
		__builtin_trap();       /* a refusal must say why */
	kimp_motion_free(&m);
	return 0;
}
