/* SPDX-License-Identifier: MIT */
/*
 * kcat - concatenate KSK streams of the same layout into one.  With -s each
 * input becomes its own segment, so that windows and velocities never run
 * from the end of one take into the start of the next.
 */
#include <config.h>

#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ksk.h"
#include "common.h"
#include "options.h"

static void
usage(FILE *fp, int status)
{
	fprintf(fp, "usage: %s [-fsz] [-o FILE] [FILE...]\n", progname);
	if (status == EXIT_SUCCESS)
		fputs("Concatenate skeleton or feature streams of the same layout.\n\n"
		    "  -f, --force        write binary data even to a terminal\n"
		    "  -o, --output=FILE  write to FILE instead of standard output\n"
		    "  -s, --segments     make each input a segment of its own\n"
		    "  -z, --deflate      deflate the frame chunks\n"
		    "  -h, --help         display this help and exit\n"
		    "  -V, --version      output version information and exit\n", fp);
	exit(status);
}

/* Nonzero when frames of A and B have the same layout. */
static int
same_layout(const ksk_header *a, const ksk_header *b, char *why, size_t len)
{
	int i;

	if (ksk_header_kind(a) != ksk_header_kind(b))
		return snprintf(why, len, "is a different kind of stream"), 0;
	if (ksk_header_views(a) != ksk_header_views(b))
		return snprintf(why, len, "has %d views, the first input %d",
		    ksk_header_views(b), ksk_header_views(a)), 0;
	if (ksk_header_fields(a) != ksk_header_fields(b))
		return snprintf(why, len, "has different frame fields"), 0;
	if (ksk_header_space(a) != ksk_header_space(b))
		return snprintf(why, len, "is in a different coordinate space"), 0;
	if (ksk_header_joints(a) != ksk_header_joints(b))
		return snprintf(why, len, "has %d joints, the first input %d",
		    ksk_header_joints(b), ksk_header_joints(a)), 0;
	for (i = 0; i < ksk_header_joints(a); i++)
		if (strcmp(ksk_header_joint_name(a, i), ksk_header_joint_name(b, i)) != 0 ||
		    ksk_header_joint_parent(a, i) != ksk_header_joint_parent(b, i))
			return snprintf(why, len, "has a different joint set"), 0;
	if (ksk_header_channels(a) != ksk_header_channels(b))
		return snprintf(why, len, "has %d channels, the first input %d",
		    ksk_header_channels(b), ksk_header_channels(a)), 0;
	for (i = 0; i < ksk_header_channels(a); i++)
		if (strcmp(ksk_header_channel_name(a, i), ksk_header_channel_name(b, i)) != 0)
			return snprintf(why, len, "has channel '%s' where the first input has '%s'",
			    ksk_header_channel_name(b, i), ksk_header_channel_name(a, i)), 0;
	return 1;
}

int
main(int argc, char *argv[])
{
	int ost;
	static const struct option longopts[] = {
		TOOL_LONGOPT_FORCE, TOOL_LONGOPT_OUTPUT,
		{ "segments", no_argument, NULL, 's' },
		{ "deflate", no_argument, NULL, 'z' },
		TOOL_LONGOPTS_END
	};
	static char *stdin_only[] = { "-", NULL };
	const char *outpath = NULL;
	int c, force = 0, segments = 0, rc = 0, i, n;
	unsigned flags = 0;
	uint32_t base = 0, maxseg = 0;
	tool_out *out;
	ksk_writer *w = NULL;
	char **files;
	static ksk_frame f;

	tool_init(argc, argv);
	while ((c = getopt_long(argc, argv, "fo:szhV", longopts, NULL)) != -1) {
		switch (c) {
		case 's': segments = 1; break;
		case 'z': flags |= KSK_WRITE_DEFLATE; break;
		default: tool_std_option(c, &outpath, &force, usage); break;
		}
	}
	files = optind < argc ? argv + optind : stdin_only;
	n = optind < argc ? argc - optind : 1;
	if ((ost = tool_out_create(&out, outpath, 1, force)) != 0)
		return ost;
	for (i = 0; i < n && rc == 0; i++) {
		tool_in in;
		char why[160];
		int first = 1;

		if (tool_in_open(&in, files[i], 0) < 0) {
			rc = -1;
			break;
		}
		if (ksk_header_kind(in.h) == KSK_KIND_MODEL) {
			tool_header_error(files[i], "model streams cannot be concatenated");
			rc = -1;
		} else if (w == NULL) {
			w = tool_writer_open(out, in.h, flags);
			if (w == NULL)
				rc = -1;
		} else if (!same_layout(ksk_writer_header(w), in.h, why, sizeof(why))) {
			tool_header_error(files[i], "%s", why);
			rc = -1;
		}
		while (rc == 0 && (rc = tool_in_next(&in, &f)) > 0) {
			if (segments) {
				if (f.segment > UINT32_MAX - base) {
					tool_frame_error(files[i], ksk_reader_frame(in.r) - 1,
					    "too many segments");
					rc = -1;
					break;
				}
				f.segment += base;
				if (first || f.segment > maxseg)
					maxseg = f.segment;
				first = 0;
			}
			rc = tool_writer_put(w, out, &f);
		}
		if (rc > 0)
			rc = 0;
		base = maxseg + 1;
		tool_in_close(&in);
	}
	if (rc == 0)
		return tool_writer_finish(w, out) < 0 ? EXIT_DATA : EXIT_SUCCESS;
	tool_writer_discard(w, out);	/* W is NULL if no input opened */
	return EXIT_DATA;
}
