/* SPDX-License-Identifier: MIT */
/*
 * kimport-parse.c - kimp_parse(), the one entry to kimport's parsers.  It
 * sits above them, apart from kimport-util.c, which the parsers call, so
 * that calls go one way: kimport.c and the fuzz harnesses -> this file ->
 * the parsers -> kimport-util.c.
 */
#include <config.h>

#include "kimport.h"

typedef int parser(kimp_motion *, const char *, size_t, const kimp_opts *);

static parser *const parsers[] = {
	[KIMP_BVH] = kimp_parse_bvh,
	[KIMP_NTU] = kimp_parse_ntu,
	[KIMP_AZURE_JSON] = kimp_parse_azure_json,
	[KIMP_AZURE_CSV] = kimp_parse_azure_csv,
	[KIMP_CSV] = kimp_parse_csv,
	[KIMP_NPY] = kimp_parse_npy,
};

int
kimp_parse(kimp_motion *m, int format, const char *data, size_t len, const kimp_opts *o)
{
	m->format = format;
	if (format <= 0 || (size_t)format >= sizeof parsers / sizeof parsers[0] ||
	    parsers[format] == NULL)
		return kimp_fail(m, 0, "unknown format");
	return parsers[format](m, data, len, o);
}
