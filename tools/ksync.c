/* SPDX-License-Identifier: MIT */
/* ksync.c - pair two single-view streams into one two-view stream */
#include <config.h>

#include <getopt.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ksk.h"
#include "common.h"
#include "options.h"
#include "posemeta.h"
#include "spool.h"
#include "spool-error.h"
#include "take.h"
#include "ksync/offset.h"

#define MAX_WINDOW (1L << 20)	/* frames of one input in the estimation window */
#define MAX_AHEAD (1L << 16)	/* tracked frames of one input held at a time */

/* A frame of a single-view input, without the unused views. */
typedef struct sframe {
	int64_t index, device_us, host_us;
	uint32_t segment;
	int8_t contact[2];
	float phase;
	ksk_view view;
} sframe;

/*
 * One input, read as the ticks need it.  Its tracked frames lo .. ncand-1
 * are held in a ring: the current one and the few after it that the next
 * tick may pair.  With an estimation window, the window's frames are
 * spooled to disk while they are measured and replayed before the rest.
 */
typedef struct stream {
	tool_in in;
	const char *path;
	int open, eof;
	long n;			/* frames read from the input */
	int64_t last_host;
	ksk_frame fr;
	struct fbuf win;	/* the window's frames */
	int have_win;
	size_t replay;		/* next window frame to replay */
	offset_frame *wc;	/* the window's tracked frames */
	long nwc, capwc;
	offset_joint *wj;	/* their joints' motion: the header's joints per tracked frame */
	long capwj;
	double *wd;		/* the window's frame steps */
	long nwd, capwd;
	sframe *ring;
	long rcap, lo, ncand;
	double last_ct;		/* clock time of the newest tracked frame */
	double period;		/* µs */
	double shift;		/* added to host times: the clock offset */
} stream;

static void
usage(FILE *fp, int status)
{
	fprintf(fp, "usage: %s [-fq] [-r HZ] [-t US | -e] [-m US] [-w S] [-o FILE] FILE0 FILE1\n",
	    progname);
	if (status == EXIT_SUCCESS)
		fputs("Pair two single-view streams into one two-view stream at a fixed rate.\n\n"
		    "  -r, --rate HZ          output rate (default 5)\n"
		    "  -t, --offset US        add US to the host times of FILE1 (default 0)\n"
		    "  -e, --estimate-offset  estimate the offset by cross-correlating joint speed\n"
		    "  -m, --max-offset US    search offsets within +-US only (with -e)\n"
		    "  -w, --window S         estimate the offset, and a rate the header lacks,\n"
		    "                         from the first S seconds of each input (default 60)\n"
		    "  -q, --quiet            do not report ticks and skips on stderr\n"
		    "  -o, --output FILE      write to FILE instead of standard output\n"
		    "  -f, --force            write binary data even to a terminal\n"
		    "  -h, --help             display this help and exit\n"
		    "  -V, --version          output version information and exit\n", fp);
	exit(status);
}

/* Opens S and checks its header against REF (stream 0's, or NULL). */
static int
open_stream(stream *s, const char *path, const ksk_header *ref)
{
	const ksk_header *h;
	int j;

	s->path = path;
	if (tool_in_open(&s->in, path, KSK_KIND_SKELETON) < 0)
		return -1;
	s->open = 1;
	h = s->in.h;
	if (ksk_header_views(h) != 1) {
		tool_header_error(tool_name(path), "has %d views; ksync needs single-view streams",
		    ksk_header_views(h));
		return -1;
	}
	if (ref != NULL) {
		if (ksk_header_joints(h) != ksk_header_joints(ref)) {
			tool_header_error(tool_name(path), "joint set differs from the first stream's (%d joints, not %d)",
			    ksk_header_joints(h), ksk_header_joints(ref));
			return -1;
		}
		for (j = 0; j < ksk_header_joints(h); j++)
			if (strcmp(ksk_header_joint_name(h, j), ksk_header_joint_name(ref, j)) != 0 ||
			    ksk_header_joint_parent(h, j) != ksk_header_joint_parent(ref, j)) {
				tool_header_error(tool_name(path), "joint set differs from the first stream's (joint %d is '%s', not '%s')",
				    j, ksk_header_joint_name(h, j), ksk_header_joint_name(ref, j));
				return -1;
			}
		if (ksk_header_space(h) != ksk_header_space(ref)) {
			tool_header_error(tool_name(path), "coordinate space differs from the first stream's");
			return -1;
		}
	}
	if (!(ksk_header_fields(h) & KSK_F_TIME)) {
		tool_header_error(tool_name(path), "no frame times; ksync pairs frames by host time");
		return -1;
	}
	ksk_frame_init(&s->fr, h);
	return 0;
}

/* Reads the next frame of S's input into F and checks it: 1, 0 at the
 * end, -1 after a message. */
static int
read_input(stream *s, ksk_frame *f)
{
	int rc;

	if (s->eof)
		return 0;
	if ((rc = tool_in_next(&s->in, f)) <= 0) {
		if (rc == 0)
			s->eof = 1;
		return rc;
	}
	if (s->n > 0 && f->host_us < s->last_host) {
		tool_frame_error(tool_name(s->path), s->n, "host time goes backwards (%lld after %lld us)",
		    (long long)f->host_us, (long long)s->last_host);
		return -1;
	}
	s->last_host = f->host_us;
	s->n++;
	return 1;
}

/* The next frame of S into S->fr: the window's first, then the input's. */
static int
next_frame(stream *s)
{
	if (s->have_win) {
		if (s->replay < s->win.n) {
			struct fbuf_frame fb;

			if (fbuf_read(&s->win, s->replay, &fb) < 0) {
				return spool_error(SPOOL_READ);
			}
			fbuf_get(&s->win, &fb, &s->fr);
			s->replay++;
			return 1;
		}
		fbuf_free(&s->win);
		s->have_win = 0;
	}
	return read_input(s, &s->fr);
}

static void *
grow(void *p, long *cap, long need, size_t size)
{
	long ncap = *cap ? *cap : 256;
	void *q;

	while (ncap < need)
		ncap *= 2;
	if (ncap == *cap)
		return p;
	if ((q = realloc(p, (size_t)ncap * size)) != NULL)
		*cap = ncap;
	return q;
}

/*
 * Reads S's estimation window: the frames within WINDOW µs of its first
 * (and on until it holds two tracked frames), spooled for replay, with
 * their frame steps and the joint motion between tracked frames.  The
 * first frame past the window is spooled too but not measured.
 */
static int
prefetch(stream *s, double window)
{
	float prev[KSK_MAX_JOINTS][3], prevc[KSK_MAX_JOINTS];
	int64_t first = 0, prev_host = 0;
	int nj = ksk_header_joints(s->in.h), rc, j;

	if (fbuf_open(&s->win, 1, nj, SIZE_MAX) < 0) {
		return spool_error(SPOOL_CREATE);
	}
	s->have_win = 1;
	while ((rc = read_input(s, &s->fr)) > 0) {
		const ksk_frame *f = &s->fr;

		if (fbuf_add(&s->win, f) < 0) {
			return spool_error(SPOOL_WRITE);
		}
		if (s->win.n == 1)
			first = f->host_us;
		else if ((double)(f->host_us - first) > window && s->nwc >= 2)
			break;
		if ((long)s->win.n > MAX_WINDOW) {
			tool_frame_error(tool_name(s->path), s->n - 1,
			    "more than %ld frames in the estimation window (lower --window)", MAX_WINDOW);
			return -1;
		}
		if (s->win.n > 1 && f->host_us > prev_host) {
			if (s->nwd == s->capwd && !(s->wd = grow(s->wd, &s->capwd, s->nwd + 1, sizeof *s->wd))) {
				tool_error("out of memory");
				return -1;
			}
			s->wd[s->nwd++] = (double)(f->host_us - prev_host);
		}
		prev_host = f->host_us;
		if (f->view[0].state == KSK_STATE_TRACKED) {
			offset_frame *c;
			offset_joint *w;

			if (s->nwc == s->capwc && !(s->wc = grow(s->wc, &s->capwc, s->nwc + 1, sizeof *s->wc))) {
				tool_error("out of memory");
				return -1;
			}
			if ((s->nwc + 1) * nj > s->capwj &&
			    !(s->wj = grow(s->wj, &s->capwj, (s->nwc + 1) * nj, sizeof *s->wj))) {
				tool_error("out of memory");
				return -1;
			}
			c = &s->wc[s->nwc];
			w = &s->wj[s->nwc * nj];
			c->host_us = f->host_us;
			c->segment = f->segment;
			for (j = 0; j < nj; j++) {
				w[j].dist = 0;
				w[j].conf = 0;
				if (s->nwc > 0) {
					double dx = f->view[0].joint[j][0] - prev[j][0];
					double dy = f->view[0].joint[j][1] - prev[j][1];
					double dz = f->view[0].joint[j][2] - prev[j][2];

					w[j].dist = (float)sqrt(dx * dx + dy * dy + dz * dz);
					w[j].conf = fminf(prevc[j], f->view[0].conf[j]);
				}
				memcpy(prev[j], f->view[0].joint[j], sizeof prev[j]);
				prevc[j] = f->view[0].conf[j];
			}
			s->nwc++;
		}
	}
	return rc < 0 ? -1 : 0;
}

/* Appends S's next tracked frame to its ring: 1, 0 at the end, -1 error. */
static int
more(stream *s)
{
	sframe *sf;
	int rc;

	do {
		if ((rc = next_frame(s)) <= 0)
			return rc;
	} while (s->fr.view[0].state != KSK_STATE_TRACKED);
	if (s->ncand - s->lo == s->rcap) {
		long ncap = s->rcap ? s->rcap * 2 : 16, c;
		sframe *q;

		if (ncap > MAX_AHEAD) {
			tool_frame_error(tool_name(s->path), s->n - 1,
			    "more than %ld tracked frames within one tick", MAX_AHEAD);
			return -1;
		}
		if ((q = malloc((size_t)ncap * sizeof *q)) == NULL) {
			tool_error("out of memory");
			return -1;
		}
		for (c = s->lo; c < s->ncand; c++)
			q[c % ncap] = s->ring[c % s->rcap];
		free(s->ring);
		s->ring = q;
		s->rcap = ncap;
	}
	sf = &s->ring[s->ncand % s->rcap];
	sf->index = s->fr.index;
	sf->device_us = s->fr.device_us;
	sf->host_us = s->fr.host_us;
	sf->segment = s->fr.segment;
	sf->contact[0] = s->fr.contact[0];
	sf->contact[1] = s->fr.contact[1];
	sf->phase = s->fr.phase;
	sf->view = s->fr.view[0];
	s->last_ct = (double)sf->host_us + s->shift;
	s->ncand++;
	return 1;
}

/* Makes tracked frame C of S available: 1, 0 if S has no such frame,
 * -1 error. */
static int
fill(stream *s, long c)
{
	int rc;

	while (s->ncand <= c)
		if ((rc = more(s)) <= 0)
			return rc;
	return 1;
}

static const sframe *
cand(const stream *s, long c)
{
	return &s->ring[c % s->rcap];
}

static double
ctime_of(const stream *s, long c)
{
	return (double)cand(s, c)->host_us + s->shift;
}

/* Forgets the tracked frames of S before C. */
static void
drop(stream *s, long c)
{
	if (c > s->lo)
		s->lo = c < s->ncand ? c : s->ncand;
}

/*
 * Whether S's last tracked frame lies at or past tick M, i.e. whether
 * floor((t_last - T0) / PERIOD) >= M: the ticks run while both inputs
 * reach them.  Reads on only as far as it must.  1, 0, -1 error.
 */
static int
reaches(stream *s, double m, double t0, double period)
{
	int rc;

	for (;;) {
		if (s->ncand > 0 && floor((s->last_ct - t0) / period) >= m)
			return 1;
		if ((rc = more(s)) <= 0)
			return rc;
	}
}

/*
 * Estimates the offset to add to stream 1's host times from the windows
 * (ksync/offset.c): the lag that best lines up each joint's speed in the
 * two inputs, with its uncertainty and correlation.
 */
static int
estimate_offset(stream *s, double max_offset, offset_result *res)
{
	offset_track t[2];
	int v, rc;

	for (v = 0; v < 2; v++) {
		t[v].fr = s[v].wc;
		t[v].jt = s[v].wj;
		t[v].n = s[v].nwc;
		t[v].nj = ksk_header_joints(s[v].in.h);
	}
	rc = offset_estimate(t, max_offset, res);
	if (rc == OFFSET_TOO_LONG) {
		tool_error("estimation windows too long for --estimate-offset (over %.0f s together; lower --window)",
		    floor((double)(OFFSET_MAX_GRID - 2) * OFFSET_GRID_US / 1e6));
		return -1;
	}
	if (rc == OFFSET_NO_LAG) {
		tool_frame_error(tool_name(s[1].path), -1, "no offset to try against %s: "
		    "the streams overlap too little%s", tool_name(s[0].path),
		    max_offset > 0 ? " within --max-offset" : "");
		return -1;
	}
	if (rc != OFFSET_OK) {
		tool_error("out of memory");
		return -1;
	}
	return 0;
}

/* Adds S's metadata to H under the rules of ksync(1). */
static int
merge_meta(ksk_header *h, const ksk_header *src, const ksk_header *base)
{
	int i, n = ksk_header_meta_count(src);
	char key[KSK_MAX_NAME + 1];

	for (i = 0; i < n; i++) {
		const char *k = ksk_header_meta_key(src, i);
		const char *v = ksk_header_meta_value(src, i);
		const char *old = strcmp(k, "history") == 0 ? NULL : ksk_header_get_meta(base, k);

		if (strcmp(k, "history") != 0 && old == NULL) {
			if (ksk_header_set_meta(h, k, v) != KSK_OK)
				return -1;
			continue;
		}
		if (old != NULL && strcmp(old, v) == 0)
			continue;
		if ((size_t)snprintf(key, sizeof key, "view1.%s", k) >= sizeof key) {
			tool_warn("dropped metadata key '%s' of the second stream: name too long", k);
			continue;
		}
		if (ksk_header_set_meta(h, key, v) != KSK_OK)
			return -1;
	}
	return 0;
}

/* The tracked frame of S nearest to T from *J on (ties go later); -1 if
 * S has none left, -2 on error.  Frames before it are forgotten. */
static long
nearest(stream *s, long *j, double t)
{
	int rc;

	drop(s, *j);
	if ((rc = fill(s, *j)) <= 0)
		return rc < 0 ? -2 : -1;
	for (;;) {
		if ((rc = fill(s, *j + 1)) < 0)
			return -2;
		if (rc == 0 || !(fabs(ctime_of(s, *j + 1) - t) <= fabs(ctime_of(s, *j) - t)))
			break;
		(*j)++;
		drop(s, *j);
	}
	return *j;
}

/* The rate of S: its header's, else the median frame step of its window
 * (take.h), which dropped frames do not move. */
static int
find_period(stream *s)
{
	s->period = take_period(s->in.h, s->wd, (size_t)s->nwd);
	if (s->period <= 0) {
		tool_error("%s: cannot tell the frame rate (no rate, host times do not move)",
		    tool_name(s->path));
		return -1;
	}
	return 0;
}

/* What the command line asks for. */
typedef struct options {
	const char *path[2], *outpath;
	double rate, offset, max_offset, window;
	int force, estimate, given, quiet;
} options;

/* What pairing the ticks counted. */
typedef struct counts {
	long ntick, npair, skipped, skip_v[2];
} counts;

/* Reads the command line into OP.  Returns 0, or EXIT_USAGE after a
 * message (--help, --version and bad options exit here). */
static int
parse_options(int argc, char *argv[], options *op)
{
	static const struct option longopts[] = {
		{ "rate",            required_argument, NULL, 'r' },
		{ "offset",          required_argument, NULL, 't' },
		{ "estimate-offset", no_argument,       NULL, 'e' },
		{ "max-offset",      required_argument, NULL, 'm' },
		{ "window",          required_argument, NULL, 'w' },
		{ "quiet",           no_argument,       NULL, 'q' },
		TOOL_LONGOPT_OUTPUT, TOOL_LONGOPT_FORCE,
		TOOL_LONGOPTS_END
	};
	int c;

	memset(op, 0, sizeof *op);
	op->outpath = "-";
	op->rate = 5;
	op->window = 60;
	while ((c = getopt_long(argc, argv, "r:t:em:w:qo:fhV", longopts, NULL)) != -1) {
		switch (c) {
		case 'r': op->rate = opt_double("rate", optarg, 0.001, 1000); break;
		case 't': op->offset = opt_double("offset", optarg, -1e15, 1e15); op->given = 1; break;
		case 'e': op->estimate = 1; break;
		case 'm': op->max_offset = opt_double("max-offset", optarg, 1, 1e15); break;
		case 'w': op->window = opt_double("window", optarg, 1, 1e6); break;
		case 'q': op->quiet = 1; break;
		default: tool_std_option(c, &op->outpath, &op->force, usage); break;
		}
	}
	argc -= optind;
	argv += optind;
	if (argc != 2)
		usage(stderr, EXIT_USAGE);
	op->path[0] = argv[0];
	op->path[1] = argv[1];
	if (op->given && op->estimate) {
		tool_error("--offset and --estimate-offset exclude each other");
		return EXIT_USAGE;
	}
	if (strcmp(argv[0], "-") == 0 && strcmp(argv[1], "-") == 0) {
		tool_error("only one input can be standard input");
		return EXIT_USAGE;
	}
	return 0;
}

/* The windows, where the offset or a rate must be estimated (the checks of
 * each input in the order the tool has always made them), the periods,
 * and the offset: OP's, or estimated into *OFFSET and *CORR.  Returns 0,
 * or -1 after a message. */
static int
prepare_inputs(stream *s, const options *op, double *offset, offset_result *est)
{
	int v, rc;

	*offset = op->offset;
	memset(est, 0, sizeof *est);
	est->uncertainty = NAN;
	s[1].shift = *offset;
	for (v = 0; v < 2; v++) {
		if ((op->estimate || ksk_header_rate(s[v].in.h) <= 0) && prefetch(&s[v], op->window * 1e6) < 0)
			return -1;
		rc = s[v].have_win && op->estimate ? s[v].nwc >= 2 : fill(&s[v], 1);
		if (rc < 0)
			return -1;
		if (rc == 0) {
			tool_error("%s: fewer than 2 tracked frames", tool_name(s[v].path));
			return -1;
		}
		if (find_period(&s[v]) < 0)
			return -1;
	}
	if (op->estimate) {
		if (estimate_offset(s, op->max_offset, est) < 0)
			return -1;
		*offset = est->offset;
		if (!op->quiet && isfinite(est->uncertainty))
			tool_error("estimated offset %+.0f us (uncertainty %.0f us, correlation %.3f)",
			    *offset, est->uncertainty, est->corr);
		else if (!op->quiet)
			tool_error("estimated offset %+.0f us (correlation %.3f)", *offset, est->corr);
		s[1].shift = *offset;
		if (fill(&s[0], 0) < 0 || fill(&s[1], 0) < 0)
			return -1;
	}
	for (v = 0; v < 2; v++) {
		free(s[v].wc);
		free(s[v].wj);
		free(s[v].wd);
		s[v].wc = NULL;
		s[v].wj = NULL;
		s[v].wd = NULL;
	}
	return 0;
}

/* The output header, less the counts that only the end of the inputs
 * tells: stream 0's, two views, the sync.* keys.  NULL after a message. */
static ksk_header *
sync_header(const stream *s, const options *op, double offset, const offset_result *est, double t0)
{
	ksk_header *h = ksk_header_dup(s[0].in.h);

	if (h == NULL ||
	    ksk_header_set_views(h, 2) != KSK_OK ||
	    ksk_header_set_fields(h, ksk_header_fields(s[0].in.h) |
	    ksk_header_fields(s[1].in.h) | KSK_F_TIME) != KSK_OK ||
	    ksk_header_set_rate(h, op->rate) != KSK_OK ||
	    merge_meta(h, s[1].in.h, s[0].in.h) < 0 ||
	    meta_set_num(h, "sync.rate", "%g", op->rate) != KSK_OK ||
	    meta_set_num(h, "sync.period_us", "%.0f", 1e6 / op->rate) != KSK_OK ||
	    meta_set_num(h, "sync.start_us", "%.0f", t0) != KSK_OK ||
	    meta_set_num(h, "sync.offset_us", "%.0f", offset) != KSK_OK ||
	    ksk_header_set_meta(h, "sync.offset", op->estimate ? "estimated" : op->given ? "given" : "none") != KSK_OK ||
	    (op->estimate && meta_set_num(h, "sync.correlation", "%.3f", est->corr) != KSK_OK) ||
	    (op->estimate && isfinite(est->uncertainty) &&
	    meta_set_num(h, "sync.offset_uncertainty_us", "%.0f", est->uncertainty) != KSK_OK)) {
		tool_error("out of memory");
		if (h != NULL)
			ksk_header_free(h);
		return NULL;
	}
	return h;
}

/*
 * Neither stream has a frame near tick NTICK (frames A and B are the
 * nearest): the first tick that could reach the next unused frame of
 * either, so that a long hole costs no time; never further than the last
 * tick, never before NTICK + 1.  Returns it, or -1 after a message.
 */
static double
skip_hole(stream *s, long a, long b, long ntick, double t0, double period)
{
	double t = t0 + (double)ntick * period, next = INFINITY, jump;
	int v, rc;

	for (v = 0; v < 2; v++) {
		long j = v == 0 ? a : b;

		if ((rc = fill(&s[v], j + 1)) < 0)
			return -1;
		if (ctime_of(&s[v], j) < t && rc > 0)
			j++;
		if (ctime_of(&s[v], j) >= t)
			next = fmin(next, ctime_of(&s[v], j) - s[v].period / 2);
	}
	jump = isfinite(next) ? ceil((next - t0) / period) : HUGE_VAL;
	for (v = 0; v < 2; v++) {
		if ((rc = reaches(&s[v], jump - 1, t0, period)) < 0)
			return -1;
		if (rc == 0)
			jump = fmin(jump, floor((s[v].last_ct - t0) / period) + 1);
	}
	if (jump <= (double)ntick)
		jump = (double)ntick + 1;
	return jump;
}

/*
 * The ticks: regular, from the later first tracked frame to the earlier
 * last one.  Each pair is spooled to OB as it is decided, with a frame
 * made for header H; the inputs are read only as far as the current tick
 * needs, and then to their end, so that bad input is still an error.
 * Returns 0, or -1 after a message.
 */
static int
pair_ticks(stream *s, double t0, double period, const ksk_header *h, struct fbuf *ob, counts *n)
{
	static ksk_frame f;
	long ja = 0, jb = 0;
	int labels0 = (ksk_header_fields(s[0].in.h) & KSK_F_LABELS) != 0;
	int labels1 = (ksk_header_fields(s[1].in.h) & KSK_F_LABELS) != 0;
	int v, rc, gap = 0;
	uint32_t seg = 0, last_seg[2] = { 0, 0 };

	ksk_frame_init(&f, h);
	for (n->ntick = 0;; n->ntick++) {
		double t = t0 + (double)n->ntick * period;
		long a = nearest(&s[0], &ja, t), b = nearest(&s[1], &jb, t);
		int far0, far1, r0, r1;

		if (a == -2 || b == -2)
			return -1;
		if ((r0 = reaches(&s[0], (double)n->ntick, t0, period)) < 0 ||
		    (r1 = reaches(&s[1], (double)n->ntick, t0, period)) < 0)
			return -1;
		if (!r0 || !r1) {
			if (n->ntick == 0) {
				/* Read to the end, to report bad input first. */
				for (v = 0, rc = 0; v < 2 && rc == 0; v++)
					while ((rc = next_frame(&s[v])) > 0)
						;
				if (rc == 0)
					tool_error("the streams do not overlap in time (offset %+.0f us)", s[1].shift);
				return -1;
			}
			break;
		}
		if (a < 0 || b < 0)
			break;
		far0 = fabs(ctime_of(&s[0], a) - t) > s[0].period / 2;
		far1 = fabs(ctime_of(&s[1], b) - t) > s[1].period / 2;
		if (far0 && far1) {
			double jump = skip_hole(s, a, b, n->ntick, t0, period);

			if (jump < 0)
				return -1;
			n->skipped += (long)jump - n->ntick;
			n->skip_v[0] += (long)jump - n->ntick;
			n->skip_v[1] += (long)jump - n->ntick;
			gap = 1;
			n->ntick = (long)jump - 1;
			continue;
		}
		if (far0 || far1) {
			n->skipped++;
			n->skip_v[0] += far0;
			n->skip_v[1] += far1;
			gap = 1;
			continue;
		}
		{
			const sframe *fa = cand(&s[0], a), *fb1 = cand(&s[1], b);
			const sframe *l = labels0 || !labels1 ? fa : fb1;

			/* A new segment after skipped ticks or a change of take. */
			if (n->npair > 0 && (gap || fa->segment != last_seg[0] || fb1->segment != last_seg[1]))
				seg++;
			gap = 0;
			f.index = fa->index;
			f.device_us = fa->device_us;
			f.host_us = fa->host_us;
			f.segment = seg;
			f.contact[0] = l->contact[0];
			f.contact[1] = l->contact[1];
			f.phase = l->phase;
			f.view[0] = fa->view;
			f.view[1] = fb1->view;
			if (fbuf_add(ob, &f) < 0) {
				return spool_error(SPOOL_WRITE);
			}
			last_seg[0] = fa->segment;
			last_seg[1] = fb1->segment;
			n->npair++;
		}
		/* Never the same frame twice. */
		ja++;
		jb++;
	}
	for (v = 0; v < 2; v++) {
		while ((rc = next_frame(&s[v])) > 0)
			;
		if (rc < 0)
			return -1;
	}
	return 0;
}

/* The counts and the sensors of the views, into H.  Returns 0, or -1
 * after a message. */
static int
finish_header(ksk_header *h, const stream *s, const counts *n)
{
	char key[32], vbuf[32];
	int v;

	if (meta_set_num(h, "sync.ticks", "%.0f", (double)n->ntick) != KSK_OK ||
	    meta_set_num(h, "sync.pairs", "%.0f", (double)n->npair) != KSK_OK ||
	    meta_set_num(h, "sync.skipped", "%.0f", (double)n->skipped) != KSK_OK ||
	    meta_set_num(h, "sync.skipped.0", "%.0f", (double)n->skip_v[0]) != KSK_OK ||
	    meta_set_num(h, "sync.skipped.1", "%.0f", (double)n->skip_v[1]) != KSK_OK)
		goto nomem;
	for (v = 0; v < 2; v++) {
		long sensor = pose_meta_sensor_of(s[v].in.h);

		if (sensor < 0)
			continue;
		snprintf(key, sizeof key, "view.%d.sensor", v);
		snprintf(vbuf, sizeof vbuf, "%ld", sensor);
		if (ksk_header_set_meta(h, key, vbuf) != KSK_OK)
			goto nomem;
	}
	return 0;
nomem:
	tool_error("out of memory");
	return -1;
}

/* Writes the spooled pairs OB to O under header H; O is closed or
 * discarded either way.  Returns 0, or -1 after a message. */
static int
write_pairs(struct fbuf *ob, tool_out *o, const ksk_header *h)
{
	static ksk_frame f;
	static struct fbuf_frame fb;
	ksk_writer *w;

	if ((w = tool_writer_open(o, h, 0)) == NULL) {
		tool_out_discard(o);	/* a failed open leaves O to us */
		return -1;
	}
	ksk_frame_init(&f, ksk_writer_header(w));
	for (size_t i = 0; i < ob->n; i++) {
		if (fbuf_read(ob, i, &fb) < 0) {
			spool_error(SPOOL_READ);
			tool_writer_discard(w, o);
			return -1;
		}
		fbuf_get(ob, &fb, &f);
		if (tool_writer_put(w, o, &f) < 0) {
			tool_writer_discard(w, o);
			return -1;
		}
	}
	return tool_writer_finish(w, o) < 0 ? -1 : 0;
}

int
main(int argc, char *argv[])
{
	int ost;
	static stream s[2];
	options op;
	counts n;
	struct fbuf ob;
	tool_out *o = NULL;
	ksk_header *h = NULL;
	double offset, period, t0;
	offset_result est;
	int status = EXIT_DATA, v;

	tool_init(argc, argv);
	memset(&ob, 0, sizeof ob);
	memset(&n, 0, sizeof n);
	if (parse_options(argc, argv, &op) != 0)
		return EXIT_USAGE;
	if ((ost = tool_out_create(&o, op.outpath, 1, op.force)) != 0)
		return ost;
	if (open_stream(&s[0], op.path[0], NULL) < 0 || open_stream(&s[1], op.path[1], s[0].in.h) < 0 ||
	    prepare_inputs(s, &op, &offset, &est) < 0)
		goto out;
	period = 1e6 / op.rate;
	t0 = fmax(ctime_of(&s[0], 0), ctime_of(&s[1], 0));
	if ((h = sync_header(s, &op, offset, &est, t0)) == NULL)
		goto out;
	if (fbuf_open(&ob, 2, ksk_header_joints(h), SIZE_MAX) < 0) {
		spool_error(SPOOL_CREATE);
		goto out;
	}
	if (pair_ticks(s, t0, period, h, &ob, &n) < 0 || finish_header(h, s, &n) < 0)
		goto out;
	status = write_pairs(&ob, o, h) < 0 ? EXIT_DATA : EXIT_SUCCESS;
	o = NULL;
	if (status == EXIT_SUCCESS && !op.quiet)
		tool_error("%ld ticks at %g Hz: %ld pairs, %ld skipped (view 0: %ld, view 1: %ld)",
		    n.ntick, op.rate, n.npair, n.skipped, n.skip_v[0], n.skip_v[1]);
out:
	if (o != NULL)
		tool_out_discard(o);
	if (h != NULL)
		ksk_header_free(h);
	fbuf_free(&ob);
	for (v = 0; v < 2; v++) {
		if (s[v].open)
			tool_in_close(&s[v].in);
		if (s[v].have_win)
			fbuf_free(&s[v].win);
		free(s[v].wc);
		free(s[v].wj);
		free(s[v].wd);
		free(s[v].ring);
	}
	return status;
}
