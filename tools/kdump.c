/* SPDX-License-Identifier: MIT */
/*
 * kdump - print a KSK stream as text that kpack reads back exactly.
 *
 * Floats are printed with 9 significant digits, which is enough for every
 * binary32 value to read back to the same bits; the rate, a double, with 17.
 */
#include <config.h>

#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ksk.h"
#include "common.h"
#include "options.h"
#include "dumpfmt.h"

static void
usage(FILE *fp, int status)
{
	fprintf(fp, "usage: %s [-H] [-o FILE] [FILE]\n", progname);
	if (status == EXIT_SUCCESS)
		fputs("Print a KSK stream as tab-separated text (see kpack).\n\n"
		    "  -H, --header-only  print the header lines only\n"
		    "  -o, --output=FILE  write to FILE instead of standard output\n"
		    "  -h, --help         display this help and exit\n"
		    "  -V, --version      output version information and exit\n", fp);
	exit(status);
}

static void
put_float(FILE *fp, float v)
{
	if (isnan(v))
		fputs("\tnan", fp);
	else
		fprintf(fp, "\t%.9g", v);
}

static void
dump_header(FILE *fp, const ksk_header *h)
{
	char fields[64];
	int i;

	fprintf(fp, "#ksk\t%d.%d\t%s\n", KSK_FORMAT_MAJOR, KSK_FORMAT_MINOR,
	    kind_to_name(ksk_header_kind(h)));
	fprintf(fp, "#space\t%s\n", space_to_name(ksk_header_space(h)));
	fprintf(fp, "#rate\t%.17g\n", ksk_header_rate(h));
	fprintf(fp, "#views\t%d\n", ksk_header_views(h));
	fields_to_text(ksk_header_fields(h), fields, sizeof(fields));
	fprintf(fp, "#fields\t%s\n", fields);
	for (i = 0; i < ksk_header_joints(h); i++) {
		int p = ksk_header_joint_parent(h, i);

		fprintf(fp, "#joint\t%s\t%s\n", ksk_header_joint_name(h, i),
		    p < 0 ? "-" : ksk_header_joint_name(h, p));
	}
	for (i = 0; i < ksk_header_channels(h); i++)
		fprintf(fp, "#channel\t%s\t%s\n", ksk_header_channel_name(h, i),
		    ksk_header_channel_unit(h, i));
	for (i = 0; i < ksk_header_meta_count(h); i++) {
		char *v = meta_escape(ksk_header_meta_value(h, i));

		fprintf(fp, "#meta\t%s\t%s\n", ksk_header_meta_key(h, i), v ? v : "");
		free(v);
	}
}

/* The #columns line names every column of a frame line. */
static void
dump_columns(FILE *fp, const ksk_header *h)
{
	unsigned f = ksk_header_fields(h);
	static const char axes[] = "xyz";
	int v, j, k;

	fputs("#columns\tindex\tsegment", fp);
	if (ksk_header_kind(h) == KSK_KIND_FEATURE) {
		fputs("\ttime_us", fp);
		for (k = 0; k < ksk_header_channels(h); k++)
			fprintf(fp, "\t%s", ksk_header_channel_name(h, k));
		fputc('\n', fp);
		return;
	}
	if (f & KSK_F_TIME)
		fputs("\tdevice_us\thost_us", fp);
	if (f & KSK_F_LABELS)
		fputs("\tcontact_l\tcontact_r\tphase", fp);
	for (v = 0; v < ksk_header_views(h); v++) {
		if (f & KSK_F_STATE)
			fprintf(fp, "\tv%d.state\tv%d.user", v, v);
		for (j = 0; j < ksk_header_joints(h); j++)
			for (k = 0; k < 3; k++)
				fprintf(fp, "\tv%d.%s.%c", v, ksk_header_joint_name(h, j), axes[k]);
		if (f & KSK_F_CONF) {
			for (j = 0; j < ksk_header_joints(h); j++)
				fprintf(fp, "\tv%d.%s.conf", v, ksk_header_joint_name(h, j));
			fprintf(fp, "\tv%d.avg_conf", v);
		}
		if (f & KSK_F_FLOOR)
			fprintf(fp, "\tv%d.floor.a\tv%d.floor.b\tv%d.floor.c\tv%d.floor.d\tv%d.floor_conf",
			    v, v, v, v, v);
	}
	fputc('\n', fp);
}

static void
dump_frame(FILE *fp, const ksk_header *h, const ksk_frame *fr)
{
	unsigned f = ksk_header_fields(h);
	int v, j, k;

	fprintf(fp, "%lld\t%u", (long long)fr->index, fr->segment);
	if (ksk_header_kind(h) == KSK_KIND_FEATURE) {
		fprintf(fp, "\t%lld", (long long)fr->device_us);
		for (k = 0; k < fr->nvalues; k++)
			put_float(fp, fr->values[k]);
		fputc('\n', fp);
		return;
	}
	if (f & KSK_F_TIME)
		fprintf(fp, "\t%lld\t%lld", (long long)fr->device_us, (long long)fr->host_us);
	if (f & KSK_F_LABELS) {
		fprintf(fp, "\t%d\t%d", fr->contact[0], fr->contact[1]);
		put_float(fp, fr->phase);
	}
	for (v = 0; v < fr->nviews; v++) {
		const ksk_view *w = &fr->view[v];

		if (f & KSK_F_STATE)
			fprintf(fp, "\t%d\t%u", w->state, w->user);
		for (j = 0; j < ksk_header_joints(h); j++)
			for (k = 0; k < 3; k++)
				put_float(fp, w->joint[j][k]);
		if (f & KSK_F_CONF) {
			for (j = 0; j < ksk_header_joints(h); j++)
				put_float(fp, w->conf[j]);
			put_float(fp, w->avg_conf);
		}
		if (f & KSK_F_FLOOR) {
			for (k = 0; k < 4; k++)
				put_float(fp, w->floor[k]);
			put_float(fp, w->floor_conf);
		}
	}
	fputc('\n', fp);
}

static void
dump_tensor(FILE *fp, const ksk_tensor *t)
{
	size_t i, n = ksk_tensor_size(t);
	int k;

	fprintf(fp, "tensor\t%s\t", t->name);
	for (k = 0; k < t->ndim; k++)
		fprintf(fp, "%s%u", k ? "x" : "", t->dim[k]);
	for (i = 0; i < n; i++)
		put_float(fp, t->data[i]);
	fputc('\n', fp);
}

int
main(int argc, char *argv[])
{
	static const struct option longopts[] = {
		{ "header-only", no_argument, NULL, 'H' },
		TOOL_LONGOPT_OUTPUT,
		TOOL_LONGOPTS_END
	};
	const char *outpath = NULL, *path = "-";
	int c, header_only = 0, rc;
	tool_in in;
	tool_out *out;
	FILE *fp;

	tool_init(argc, argv);
	while ((c = getopt_long(argc, argv, "Ho:hV", longopts, NULL)) != -1) {
		switch (c) {
		case 'H': header_only = 1; break;
		default: tool_std_option(c, &outpath, NULL, usage); break;
		}
	}
	if (tool_operand(argc, argv, &path) < 0)
		usage(stderr, EXIT_USAGE);
	if (tool_in_open(&in, path, 0) < 0)
		return EXIT_DATA;
	out = tool_out_open(outpath, 0, 0);
	if (out == NULL) {
		tool_in_close(&in);
		return EXIT_DATA;
	}
	fp = tool_out_fp(out);
	dump_header(fp, in.h);
	if (!header_only && ksk_header_kind(in.h) == KSK_KIND_MODEL) {
		ksk_tensor t;

		while ((rc = ksk_reader_next_tensor(in.r, &t)) > 0)
			dump_tensor(fp, &t);
		if (rc < 0)
			tool_reader_error(in.path, in.r);
	} else if (!header_only) {
		static ksk_frame fr;

		dump_columns(fp, in.h);
		while ((rc = tool_in_next(&in, &fr)) > 0)
			dump_frame(fp, in.h, &fr);
	} else {
		rc = 0;
	}
	tool_in_close(&in);
	if (rc < 0) {
		tool_out_discard(out);
		return EXIT_DATA;
	}
	return tool_out_commit(out) < 0 ? EXIT_DATA : EXIT_SUCCESS;
}
