/* SPDX-License-Identifier: MIT */
/* ksmooth.c - smooth joint positions with a centred sliding window */
#include <config.h>

#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ksk.h"
#include "common.h"
#include "options.h"
#include "take.h"

#define MAX_WIDTH 255

typedef struct slot {
	ksk_frame f;
	int brk;		/* not contiguous with the frame before */
} slot;

typedef struct smoother {
	int half;		/* window half-width k: width 2k+1 */
	int median;
	int njoints;
	int nviews;
	struct take_clock clk;	/* the frame clock (take.h) */
	double max_gap;		/* µs; 0 = no upper bound on a step */
	slot *ring;		/* 2k+1 slots, frame n in ring[n % width] */
	int width;
	float *buf;		/* MAX_WIDTH values for the median */
	ksk_frame out;
} smoother;

static void
usage(FILE *fp, int status)
{
	fprintf(fp, "usage: %s [-fm] [-g US] [-o FILE] [-w WIDTH] [FILE]\n", progname);
	if (status == EXIT_SUCCESS)
		fputs("Smooth joint positions with a centred sliding window.\n\n"
		    "  -w, --width WIDTH  odd window width in frames, 1..255 (default 3)\n"
		    "  -m, --median       per-coordinate median instead of the mean\n"
		    "  -g, --max-gap US   a longer time step breaks the window\n"
		    "                     (default 1.5 frame periods of the nominal rate)\n"
		    "  -o, --output FILE  write to FILE instead of standard output\n"
		    "  -f, --force        write binary data even to a terminal\n"
		    "  -h, --help         display this help and exit\n"
		    "  -V, --version      output version information and exit\n", fp);
	exit(status);
}

static slot *
at(smoother *s, int64_t n)
{
	return &s->ring[n % s->width];
}

static int
tracked(const ksk_frame *f, int v)
{
	return f->view[v].state == KSK_STATE_TRACKED;
}

static int
cmp_float(const void *a, const void *b)
{
	float x = *(const float *)a, y = *(const float *)b;

	return x < y ? -1 : x > y;
}

/* Insertion sort for the usual small windows, qsort for wide ones. */
static void
sort_floats(float *a, int n)
{
	int i, j;

	if (n > 16) {
		qsort(a, (size_t)n, sizeof *a, cmp_float);
		return;
	}
	for (i = 1; i < n; i++) {
		float x = a[i];

		for (j = i; j > 0 && a[j - 1] > x; j--)
			a[j] = a[j - 1];
		a[j] = x;
	}
}

/* Smooths frame I of the frames 0..LAST read so far into s->out. */
static const ksk_frame *
smooth_one(smoother *s, int64_t i, int64_t last)
{
	const ksk_frame *fi = &at(s, i)->f;
	int v, j, a;
	int64_t lo, hi, k;

	s->out = *fi;
	for (v = 0; v < s->nviews; v++) {
		if (!tracked(fi, v))
			continue;
		lo = hi = i;
		while (lo > i - s->half && lo > 0 && !at(s, lo)->brk &&
		    tracked(&at(s, lo - 1)->f, v))
			lo--;
		while (hi < i + s->half && hi < last && !at(s, hi + 1)->brk &&
		    tracked(&at(s, hi + 1)->f, v))
			hi++;
		if (lo == hi)
			continue;
		for (j = 0; j < s->njoints; j++) {
			for (a = 0; a < 3; a++) {
				if (s->median) {
					int n = 0;

					for (k = lo; k <= hi; k++)
						s->buf[n++] = at(s, k)->f.view[v].joint[j][a];
					sort_floats(s->buf, n);
					s->out.view[v].joint[j][a] = n % 2 ? s->buf[n / 2] :
					    (float)(((double)s->buf[n / 2 - 1] + s->buf[n / 2]) / 2);
				} else {
					double sum = 0;

					for (k = lo; k <= hi; k++)
						sum += at(s, k)->f.view[v].joint[j][a];
					s->out.view[v].joint[j][a] = (float)(sum / (double)(hi - lo + 1));
				}
			}
		}
	}
	return &s->out;
}

static int
run(smoother *s, tool_in *in, ksk_writer *w, tool_out *o)
{
	int64_t n = 0, i = 0;
	double t, dt;
	int rc;

	for (;;) {
		slot *sl = at(s, n);

		rc = tool_in_next(in, &sl->f);
		if (rc < 0)
			return -1;
		if (rc == 0)
			break;
		sl->brk = take_clock_next(&s->clk, &sl->f, s->max_gap, &t, &dt);
		/* Frame n is in: frame n - k has its whole window. */
		if (n - s->half >= 0) {
			i = n - s->half;
			if (tool_writer_put(w, o, smooth_one(s, i, n)) < 0)
				return -1;
			i++;
		}
		n++;
	}
	for (; i < n; i++)
		if (tool_writer_put(w, o, smooth_one(s, i, n - 1)) < 0)
			return -1;
	return 0;
}

/* What the command line asks for. */
typedef struct options {
	const char *path, *outpath;
	double max_gap;		/* µs; -1: 1.5 periods of the header's rate */
	long width;
	int median, force;
} options;

/* Reads the command line into OP.  Returns 0, or EXIT_USAGE after a
 * message (--help, --version and bad options exit here). */
static int
parse_options(int argc, char *argv[], options *op)
{
	static const struct option longopts[] = {
		{ "width",   required_argument, NULL, 'w' },
		{ "median",  no_argument,       NULL, 'm' },
		{ "max-gap", required_argument, NULL, 'g' },
		TOOL_LONGOPT_OUTPUT, TOOL_LONGOPT_FORCE,
		TOOL_LONGOPTS_END
	};
	int c;

	memset(op, 0, sizeof *op);
	op->path = op->outpath = "-";
	op->max_gap = -1;
	op->width = 3;
	while ((c = getopt_long(argc, argv, "w:mg:o:fhV", longopts, NULL)) != -1) {
		switch (c) {
		case 'w':
			op->width = opt_long("width", optarg, 1, MAX_WIDTH);
			if (op->width % 2 == 0) {
				tool_error("invalid value '%s' for --width: must be odd", optarg);
				return EXIT_USAGE;
			}
			break;
		case 'm': op->median = 1; break;
		case 'g': op->max_gap = opt_double("max-gap", optarg, 1, 1e12); break;
		default: tool_std_option(c, &op->outpath, &op->force, usage); break;
		}
	}
	if (tool_operand(argc, argv, &op->path) < 0)
		usage(stderr, EXIT_USAGE);
	return 0;
}

/* Sets S up for the stream with header H: the window, the clock and the
 * maximal step.  Returns 0, or -1 after a message. */
static int
smoother_init(smoother *s, const options *op, const ksk_header *h)
{
	memset(s, 0, sizeof *s);
	s->median = op->median;
	s->half = (int)(op->width / 2);
	s->width = (int)op->width;
	s->njoints = ksk_header_joints(h);
	s->nviews = ksk_header_views(h);
	take_clock_init(&s->clk, h, 0);
	if (op->max_gap > 0)
		s->max_gap = op->max_gap;
	else if (ksk_header_rate(h) > 0)
		s->max_gap = 1.5e6 / ksk_header_rate(h);
	s->ring = calloc((size_t)s->width, sizeof *s->ring);
	s->buf = calloc(MAX_WIDTH, sizeof *s->buf);
	if (s->ring == NULL || s->buf == NULL) {
		tool_error("out of memory");
		return -1;
	}
	return 0;
}

/* The output header: IN's with the "smooth" key.  NULL after a message. */
static ksk_header *
out_header(const ksk_header *in, const options *op)
{
	ksk_header *h = ksk_header_dup(in);
	char val[32];

	snprintf(val, sizeof val, "%s %ld", op->median ? "median" : "mean", op->width);
	if (h == NULL || ksk_header_set_meta(h, "smooth", val) != KSK_OK) {
		tool_error("out of memory");
		if (h != NULL)
			ksk_header_free(h);
		return NULL;
	}
	return h;
}

int
main(int argc, char *argv[])
{
	int ost;
	options op;
	smoother s;
	tool_in in;
	tool_out *o;
	ksk_writer *w;
	ksk_header *h = NULL;
	int status = EXIT_DATA;

	tool_init(argc, argv);
	memset(&s, 0, sizeof s);
	if (parse_options(argc, argv, &op) != 0)
		return EXIT_USAGE;
	if ((ost = tool_out_create(&o, op.outpath, 1, op.force)) != 0)
		return ost;
	if (tool_in_open(&in, op.path, KSK_KIND_SKELETON) < 0) {
		tool_out_discard(o);
		return EXIT_DATA;
	}
	if (smoother_init(&s, &op, in.h) < 0 || (h = out_header(in.h, &op)) == NULL ||
	    (w = tool_writer_open(o, h, 0)) == NULL) {
		tool_out_discard(o);	/* a failed open leaves O to us */
	} else if (run(&s, &in, w, o) < 0) {
		tool_writer_discard(w, o);
	} else if (tool_writer_finish(w, o) == 0) {
		status = EXIT_SUCCESS;
	}
	if (h != NULL)
		ksk_header_free(h);
	tool_in_close(&in);
	free(s.ring);
	free(s.buf);
	return status;
}
