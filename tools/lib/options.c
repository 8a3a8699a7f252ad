/* SPDX-License-Identifier: MIT */
/*
 * options.c - the options every tool takes the same way (options.h).
 */
#include <config.h>

#include <stdlib.h>

#include "common.h"
#include "options.h"

void
tool_std_option(int c, const char **output, int *force, tool_usage_fn *usage)
{
	if (c == 'o' && output != NULL) {
		*output = optarg;
		return;
	}
	if (c == 'f' && force != NULL) {
		*force = 1;
		return;
	}
	if (c == 'V') {
		print_version();
		exit(EXIT_SUCCESS);
	}
	/* usage() exits with the status it is given; the exit() after it
	 * only tells the compiler so */
	if (c == 'h') {
		usage(stdout, EXIT_SUCCESS);
		exit(EXIT_SUCCESS);
	}
	usage(stderr, EXIT_USAGE);
	exit(EXIT_USAGE);
}
