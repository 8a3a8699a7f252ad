/* SPDX-License-Identifier: MIT */
/*
 * tap.h - one TAP line per check, for the C test programs (each includes
 * it once): verdict(ok, "what was checked, with the figures", ...).
 * tap_failed is nonzero once a check failed.
 */
#ifndef KSKEL_TAP_H
#define KSKEL_TAP_H

#include <stdarg.h>
#include <stdio.h>

static int tap_count, tap_failed;

static void verdict(int ok, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));

static void
verdict(int ok, const char *fmt, ...)
{
	va_list ap;

	printf("%s %d - ", ok ? "ok" : "not ok", ++tap_count);
	va_start(ap, fmt);
	vprintf(fmt, ap);
	va_end(ap);
	putchar('\n');
	if (!ok)
		tap_failed = 1;
}

#endif
