/* SPDX-License-Identifier: MIT */
/*
 * kimport-parse.c - kimp_parse(), the one entry to kimport's parsers.  It
 * sits above them, apart from kimport-util.c, which the parsers call, so
 * that calls go one way: kimport.c and the fuzz harnesses -> this file ->
 * the parsers -> kimport-util.c.
 */
#include <config.h>

#include "kimport.h"

int
kimp_parse(kimp_motion *m, int format, const char *data, size_t len, const kimp_opts *o)
{
	m->format = format;
	switch (format) {
	case KIMP_BVH:
		return kimp_parse_bvh(m, data, len, o);
	case KIMP_NTU:
		return kimp_parse_ntu(m, data, len, o);
	case KIMP_AZURE_JSON:
		return kimp_parse_azure_json(m, data, len, o);
	case KIMP_AZURE_CSV:
		return kimp_parse_azure_csv(m, data, len, o);
	case KIMP_CSV:
		return kimp_parse_csv(m, data, len, o);
	case KIMP_NPY:
		return kimp_parse_npy(m, data, len, o);
	}
	return kimp_fail(m, 0, "unknown format");
}
