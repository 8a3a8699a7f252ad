/* SPDX-License-Identifier: MIT */
/*
 * options.h - the options every tool takes the same way, declared and
 * parsed in one place, so that -o, -f, -h and -V mean one thing suite-wide:
 *
 *	-o, --output FILE  write to FILE (the tool's own default otherwise)
 *	-f, --force        write binary data even to a terminal
 *	-h, --help         the usage and the help text on stdout, exit 0
 *	-V, --version      "TOOL (kskel) VERSION" and libksk's, exit 0
 *
 * and any option getopt_long() rejects (it has printed why) is the usage
 * on stderr and exit 2 (EXIT_USAGE).
 *
 * A tool's table ends with the standard entries it takes, then the help,
 * version and terminator entries:
 *
 *	static const struct option longopts[] = {
 *		{ "deflate", no_argument, NULL, 'z' },
 *		TOOL_LONGOPT_OUTPUT, TOOL_LONGOPT_FORCE,
 *		TOOL_LONGOPTS_END
 *	};
 *
 * and its switch hands every case it does not handle itself to
 * tool_std_option(), with its short options string naming "o:", "f", "h"
 * and "V" as it takes them:
 *
 *	while ((c = getopt_long(argc, argv, "zo:fhV", longopts, NULL)) != -1) {
 *		switch (c) {
 *		case 'z': flags |= KSK_WRITE_DEFLATE; break;
 *		default: tool_std_option(c, &outpath, &force, usage); break;
 *		}
 *	}
 */
#ifndef KSKEL_OPTIONS_H
#define KSKEL_OPTIONS_H

#include <getopt.h>
#include <stdio.h>

#define TOOL_LONGOPT_OUTPUT	{ "output", required_argument, NULL, 'o' }
#define TOOL_LONGOPT_FORCE	{ "force", no_argument, NULL, 'f' }
/* --help, --version and the table's terminator. */
#define TOOL_LONGOPTS_END \
	{ "help", no_argument, NULL, 'h' }, \
	{ "version", no_argument, NULL, 'V' }, \
	{ NULL, 0, NULL, 0 }

/* A tool's usage(): prints the usage (and with EXIT_SUCCESS the help) on
 * FP and exits with STATUS. */
typedef void tool_usage_fn(FILE *fp, int status);

/*
 * The standard options, for the default case of a getopt_long() switch:
 * 'o' stores optarg in *OUTPUT and 'f' sets *FORCE to 1, then it returns;
 * 'h' calls USAGE(stdout, EXIT_SUCCESS); 'V' prints the version and exits
 * 0; anything else (getopt_long()'s '?' or ':') calls USAGE(stderr,
 * EXIT_USAGE).  OUTPUT or FORCE NULL: the tool takes no such option, and
 * that letter is an unknown one.
 */
void tool_std_option(int c, const char **output, int *force, tool_usage_fn *usage);

#endif
