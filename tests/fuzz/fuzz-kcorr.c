/* SPDX-License-Identifier: MIT */
/*
 * fuzz-kcorr.c - libFuzzer harness for kcorr's table parser and join.
 * The input is one table, or a metric table and a score table separated
 * by a form feed; every cell is converted and the tables are joined both
 * strictly and as an inner join; a lone table is also filtered as
 * --where does.  Any crash, leak or sanitizer report is a bug; errors are
 * expected.
 */
#include <config.h>

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "kcorr-table.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static int
parse(ktab *t, const uint8_t *data, size_t size)
{
	ktab_err e;
	char *buf = malloc(size + 1);
	size_t r, c;
	double v;

	if (buf == NULL)
		return -1;
	memcpy(buf, data, size);
	if (ktab_parse(t, buf, size, &e) < 0) {
		ktab_free(t);
		return -1;
	}
	ktab_unique_keys(t, &e);
	for (r = 0; r < t->nrows; r++)
		for (c = 0; c < t->ncols; c++)
			ktab_number(t, r, c, &v, &e);
	return 0;
}

int
LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	const uint8_t *ff = memchr(data, '\f', size);
	size_t n1 = ff != NULL ? (size_t)(ff - data) : size;
	ktab m, s;
	kjoin j;
	kjoin_err e;
	int inner;

	if (parse(&m, data, n1) < 0)
		return 0;
	if (ff == NULL) {
		if (kjoin_build(&j, &m, NULL, NULL, 0, NULL, 0, 0, &e) == 0)
			kjoin_free(&j);
		/* keep the rows equal to the first in column 2, as --where does */
		if (m.ncols > 1 && m.nrows > 0)
			ktab_filter(&m, m.name[1], ktab_cell(&m, 0, 1), &e.e);
		ktab_free(&m);
		return 0;
	}
	if (parse(&s, ff + 1, size - n1 - 1) < 0) {
		ktab_free(&m);
		return 0;
	}
	for (inner = 0; inner < 2; inner++)
		if (kjoin_build(&j, &m, &s, NULL, 0, NULL, 0, inner, &e) == 0)
			kjoin_free(&j);
	ktab_free(&m);
	ktab_free(&s);
	return 0;
}
