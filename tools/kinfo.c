/* SPDX-License-Identifier: MIT */
/*
 * kinfo - describe a KSK stream: its header, how many frames it holds over
 * how long, the rate actually measured, per-joint ranges, and its history.
 */
#include <config.h>

#include <float.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ksk.h"
#include "common.h"
#include "options.h"
#include "dumpfmt.h"
#include "kinfo/check.h"

static void
usage(FILE *fp, int status)
{
	fprintf(fp, "usage: %s [-c | -H] [FILE...]\n", progname);
	if (status == EXIT_SUCCESS)
		fputs("Describe KSK streams: header, frames, duration, rate, joints, history.\n\n"
		    "  -c, --check        check that a skeleton take is plausible (frozen poses,\n"
		    "                     jumps, bone lengths, floor, tracking, rate); exit 1 if not\n"
		    "  -H, --header-only  describe the header only (do not read the frames)\n"
		    "  -h, --help         display this help and exit\n"
		    "  -V, --version      output version information and exit\n", fp);
	exit(status);
}

typedef struct stats {
	double sum[KSK_MAX_VIEWS][KSK_MAX_JOINTS][3];
	float min[KSK_MAX_VIEWS][KSK_MAX_JOINTS][3];
	float max[KSK_MAX_VIEWS][KSK_MAX_JOINTS][3];
	int64_t frames, tracked[KSK_MAX_VIEWS], segments, contacts[2];
	/* [0] the host clock, [1] the device clock: streams that tools
	 * generate (krollout, kfeat -i) carry a device time only and host
	 * time 0, so the duration falls back to the device clock. */
	int64_t first_t[2], last_t[2];
	double span[2];         /* seconds, summed over segments */
	uint32_t last_segment;
	double csum[KSK_MAX_CHANNELS];
	float cmin[KSK_MAX_CHANNELS], cmax[KSK_MAX_CHANNELS];
} stats;

static void
print_header(const char *name, const ksk_header *h)
{
	char fields[64];
	int i;

	printf("file: %s\n", tool_name(name));
	printf("kind: %s\n", kind_to_name(ksk_header_kind(h)));
	if (ksk_header_kind(h) == KSK_KIND_SKELETON) {
		fields_to_text(ksk_header_fields(h), fields, sizeof(fields));
		printf("space: %s\n", space_to_name(ksk_header_space(h)));
		printf("views: %d\n", ksk_header_views(h));
		printf("fields: %s\n", fields);
	}
	if (ksk_header_rate(h) > 0)
		printf("rate: %g Hz\n", ksk_header_rate(h));
	else
		printf("rate: unknown\n");
	if (ksk_header_joints(h) > 0) {
		printf("joints: %d:", ksk_header_joints(h));
		for (i = 0; i < ksk_header_joints(h); i++) {
			int p = ksk_header_joint_parent(h, i);

			printf(" %s%s%s", ksk_header_joint_name(h, i), p < 0 ? "" : "<",
			    p < 0 ? "" : ksk_header_joint_name(h, p));
		}
		putchar('\n');
	}
	if (ksk_header_channels(h) > 0)
		printf("channels: %d\n", ksk_header_channels(h));
	for (i = 0; i < ksk_header_meta_count(h); i++) {
		const char *k = ksk_header_meta_key(h, i);

		if (strcmp(k, "history") != 0) {
			char *v = meta_escape(ksk_header_meta_value(h, i));

			printf("meta: %s = %s\n", k, v ? v : "");
			free(v);
		}
	}
}

static void
add_frame(stats *s, const ksk_header *h, const ksk_frame *f)
{
	int v, j, k, c;
	int64_t t[2] = { ksk_header_kind(h) == KSK_KIND_FEATURE ||
	    !(ksk_header_fields(h) & KSK_F_TIME) ? f->device_us : f->host_us,
	    f->device_us };

	if (s->frames == 0 || f->segment != s->last_segment) {
		for (c = 0; c < 2; c++) {
			if (s->frames > 0)
				s->span[c] += (s->last_t[c] - s->first_t[c]) / 1e6;
			s->first_t[c] = t[c];
		}
		s->segments++;
	}
	s->last_segment = f->segment;
	for (c = 0; c < 2; c++)
		s->last_t[c] = t[c];
	for (k = 0; k < 2; k++)
		s->contacts[k] += f->contact[k] == KSK_CONTACT_YES;
	for (k = 0; k < f->nvalues; k++) {
		float x = f->values[k];

		s->csum[k] += x;
		if (s->frames == 0 || x < s->cmin[k])
			s->cmin[k] = x;
		if (s->frames == 0 || x > s->cmax[k])
			s->cmax[k] = x;
	}
	for (v = 0; v < f->nviews; v++) {
		if (f->view[v].state != KSK_STATE_TRACKED)
			continue;
		for (j = 0; j < ksk_header_joints(h); j++)
			for (k = 0; k < 3; k++) {
				float x = f->view[v].joint[j][k];

				s->sum[v][j][k] += x;
				if (s->tracked[v] == 0 || x < s->min[v][j][k])
					s->min[v][j][k] = x;
				if (s->tracked[v] == 0 || x > s->max[v][j][k])
					s->max[v][j][k] = x;
			}
		s->tracked[v]++;
	}
	s->frames++;
}

static void
print_stats(const stats *s, const ksk_header *h)
{
	double dur = s->span[0] + (s->last_t[0] - s->first_t[0]) / 1e6;
	int v, j, k;

	if (dur == 0)
		dur = s->span[1] + (s->last_t[1] - s->first_t[1]) / 1e6;

	printf("frames: %lld\n", (long long)s->frames);
	printf("segments: %lld\n", (long long)s->segments);
	if (s->frames > 1) {
		printf("duration: %.6f s\n", dur);
		/* Time restarts with each segment: count the intervals inside
		 * segments only. */
		if (dur > 0)
			printf("measured rate: %.3f Hz\n", (s->frames - s->segments) / dur);
	}
	if (ksk_header_kind(h) == KSK_KIND_FEATURE) {
		for (k = 0; k < ksk_header_channels(h) && s->frames > 0; k++)
			printf("channel %s (%s): mean %.6g min %.6g max %.6g\n",
			    ksk_header_channel_name(h, k), ksk_header_channel_unit(h, k),
			    s->csum[k] / s->frames, s->cmin[k], s->cmax[k]);
		return;
	}
	if (ksk_header_fields(h) & KSK_F_LABELS)
		printf("contacts: left %lld right %lld frames\n",
		    (long long)s->contacts[0], (long long)s->contacts[1]);
	for (v = 0; v < ksk_header_views(h); v++) {
		printf("view %d: %lld tracked frames\n", v, (long long)s->tracked[v]);
		if (s->tracked[v] == 0)
			continue;
		for (j = 0; j < ksk_header_joints(h); j++) {
			printf("  %-10s mean", ksk_header_joint_name(h, j));
			for (k = 0; k < 3; k++)
				printf(" %8.1f", s->sum[v][j][k] / s->tracked[v]);
			printf("  min");
			for (k = 0; k < 3; k++)
				printf(" %8.1f", s->min[v][j][k]);
			printf("  max");
			for (k = 0; k < 3; k++)
				printf(" %8.1f", s->max[v][j][k]);
			putchar('\n');
		}
	}
}

static void
print_history(const ksk_header *h)
{
	const char *hist = ksk_header_get_meta(h, "history"), *p;

	if (hist == NULL)
		return;
	printf("history:\n");
	for (p = hist; *p != '\0';) {
		const char *nl = strchr(p, '\n');
		size_t n = nl != NULL ? (size_t)(nl - p) : strlen(p);

		printf("  %.*s\n", (int)n, p);
		p += n + (nl != NULL);
	}
}

/* The frames of IN into S and, with CHECK, into the check C. */
static int
read_frames(tool_in *in, stats *s, kcheck *c)
{
	static ksk_frame f;
	int rc;

	while ((rc = tool_in_next(in, &f)) > 0) {
		add_frame(s, in->h, &f);
		if (c != NULL)
			kcheck_frame(c, &f);
	}
	return rc;
}

static void
count_tensors(tool_in *in, const char *path, int *rc)
{
	ksk_tensor t;
	size_t params = 0;
	int64_t n = 0;

	while ((*rc = ksk_reader_next_tensor(in->r, &t)) > 0) {
		n++;
		params += ksk_tensor_size(&t);
	}
	if (*rc < 0)
		tool_reader_error(path, in->r);
	else
		printf("tensors: %lld\nparameters: %zu\n", (long long)n, params);
}

/* 0, 1 when a check failed, or -1 on an error. */
static int
info_one(const char *path, int header_only, int check, int first)
{
	static stats s;
	kcheck *c = NULL;
	tool_in in;
	int rc = 0, failed = 0;

	if (tool_in_open(&in, path, 0) < 0)
		return -1;
	if (check && ksk_header_kind(in.h) != KSK_KIND_SKELETON) {
		tool_header_error(path, "--check needs a skeleton stream");
		tool_in_close(&in);
		return -1;
	}
	if (check && (c = kcheck_new(in.h)) == NULL) {
		tool_error("out of memory");
		tool_in_close(&in);
		return -1;
	}
	if (!first)
		putchar('\n');
	print_header(path, in.h);
	if (!header_only) {
		memset(&s, 0, sizeof(s));
		if (ksk_header_kind(in.h) == KSK_KIND_MODEL) {
			count_tensors(&in, path, &rc);
		} else if ((rc = read_frames(&in, &s, c)) == 0) {
			print_stats(&s, in.h);
			if (c != NULL) {
				fflush(stdout);
				failed = kcheck_finish(c, path) > 0;
			}
		}
	}
	if (rc == 0)
		print_history(in.h);
	kcheck_free(c);
	tool_in_close(&in);
	return rc < 0 ? -1 : failed;
}

int
main(int argc, char *argv[])
{
	static const struct option longopts[] = {
		{ "check", no_argument, NULL, 'c' },
		{ "header-only", no_argument, NULL, 'H' },
		TOOL_LONGOPTS_END
	};
	int c, header_only = 0, check = 0, status = EXIT_SUCCESS, i;

	tool_init(argc, argv);
	while ((c = getopt_long(argc, argv, "cHhV", longopts, NULL)) != -1) {
		switch (c) {
		case 'c': check = 1; break;
		case 'H': header_only = 1; break;
		default: tool_std_option(c, NULL, NULL, usage); break;
		}
	}
	if (check && header_only) {
		tool_error("--check and --header-only exclude each other");
		return EXIT_USAGE;
	}
	if (optind == argc && info_one("-", header_only, check, 1) != 0)
		status = EXIT_DATA;
	for (i = optind; i < argc; i++) {
		fflush(stdout);
		if (info_one(argv[i], header_only, check, i == optind) != 0)
			status = EXIT_DATA;
	}
	if (close_stdout() < 0)
		status = EXIT_DATA;
	return status;
}
