/* SPDX-License-Identifier: MIT */
/* kaugment.c - scaled and noisy variants of a feature stream (thesis 6.6) */
#include <config.h>

#include <fnmatch.h>
#include <getopt.h>
#include <limits.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ksk.h"
#include "common.h"
#include "options.h"
#include "featmap.h"
#include "pairing.h"
#include "rng.h"

/* The whole input is held in memory, since every variant re-reads it. */
/* --max-memory: the bytes of input kaugment holds (4 per channel and
 * sizeof(struct rec) = 40 per frame), checked before allocating, so that
 * a small deflated stream cannot make it take gigabytes. */
static size_t max_bytes = (size_t)1 << 30;

struct rec {
	int64_t index, device_us, host_us;
	uint32_t segment, run;
	int8_t contact[2];
	float phase;
};

struct opts {
	long scales, draws, seed;
	double smin, smax, noise;
	const char *noise_list, *scale_list;
};

static void
usage(FILE *fp, int status)
{
	fprintf(fp,
	    "usage: %s [-f] [-n SCALES] [-r MIN,MAX] [-a MM] [-d DRAWS] [-s SEED]\n"
	    "                [-c LIST] [-S LIST] [-o FILE] [FILE]\n", progname);
	if (status == EXIT_SUCCESS)
		fputs("Write scaled and noisy variants of a feature stream, each its own\n"
		    "segment: channels in.NAME (noisy, what a net reads) and NAME (clean).\n\n"
		    "  -n, --scales=SCALES        number of body scales (default 10)\n"
		    "  -r, --range=MIN,MAX        smallest and largest scale (default 0.9,1.1)\n"
		    "  -a, --noise=MM             noise amplitude: uniform in [-MM, MM] (default 50)\n"
		    "  -d, --draws=DRAWS          noise draws per scale (default 2)\n"
		    "  -s, --seed=SEED            seed of the noise (default 1)\n"
		    "  -c, --noise-channels=LIST  channels that get noise (default unit:mm)\n"
		    "  -S, --scale-channels=LIST  channels that are scaled\n"
		    "                             (default unit:mm,unit:mm/ms)\n"
		    "  -o, --output=FILE          write to FILE instead of standard output\n"
		    "  -f, --force                write binary data even to a terminal\n"
		    "      --max-memory MIB       refuse input needing more (1024)\n"
		    "  -h, --help                 display this help and exit\n"
		    "  -V, --version              output version information and exit\n"
		    "\nLIST: comma-separated glob patterns on channel names, or unit:UNIT;\n"
		    "an empty LIST selects no channel.\n", fp);
	exit(status);
}

/* Nonzero when channel NAME with UNIT is selected by LIST. */
static int
selected(const char *list, const char *name, const char *unit)
{
	char item[256];
	const char *p = list, *e;
	size_t len;

	while (*p != '\0') {
		e = strchr(p, ',');
		len = e != NULL ? (size_t)(e - p) : strlen(p);
		if (len > 0 && len < sizeof item) {
			memcpy(item, p, len);
			item[len] = '\0';
			if (strncmp(item, "unit:", 5) == 0) {
				if (strcmp(item + 5, unit) == 0)
					return 1;
			} else if (fnmatch(item, name, 0) == 0)
				return 1;
		}
		p += len;
		if (*p == ',')
			p++;
	}
	return 0;
}

static void
check_list(const char *opt, const char *list)
{
	const char *p = list, *e;
	size_t len;

	while (*p != '\0') {
		e = strchr(p, ',');
		len = e != NULL ? (size_t)(e - p) : strlen(p);
		if (len >= 256 || (len == 5 && strncmp(p, "unit:", 5) == 0)) {
			tool_error("invalid value '%s' for --%s: bad item", list, opt);
			exit(EXIT_USAGE);
		}
		p += len;
		if (*p == ',')
			p++;
	}
}

/* Uniform in [-1, 1). */
static double
next_sym(uint64_t *x)
{
	return (double)(rng_splitmix64(x) >> 11) * 0x1.0p-52 - 1.0;
}

static double
scale_of(const struct opts *op, long k)
{
	if (op->scales == 1)
		return (op->smin + op->smax) / 2;
	return op->smin + (op->smax - op->smin) * (double)k / (double)(op->scales - 1);
}

/* Builds the output header: in.NAME for every channel, then NAME. */
static ksk_header *
out_header(const ksk_header *h, const struct opts *op, uint32_t runs,
    const char *name)
{
	ksk_header *o = ksk_header_new(KSK_KIND_FEATURE);
	int i, g, n = ksk_header_channels(h), nj = ksk_header_joints(h);
	char buf[KSK_MAX_NAME + 8], val[64];
	char *list = NULL;
	size_t len = 0, cap = 0;

	if (o == NULL)
		return NULL;
	if (nj > 0) {
		const char *names[KSK_MAX_JOINTS];
		int parents[KSK_MAX_JOINTS];

		for (i = 0; i < nj && i < KSK_MAX_JOINTS; i++) {
			names[i] = ksk_header_joint_name(h, i);
			parents[i] = ksk_header_joint_parent(h, i);
		}
		(void)ksk_header_set_joints(o, i, names, parents);
	}
	(void)ksk_header_set_fields(o, ksk_header_fields(h));
	(void)ksk_header_set_space(o, ksk_header_space(h));
	if (ksk_header_set_rate(o, ksk_header_rate(h)) != KSK_OK || tool_copy_meta(o, h, NULL) != KSK_OK)
		goto nomem;
	for (g = 0; g < 2; g++)
		for (i = 0; i < n; i++) {
			snprintf(buf, sizeof buf, "%s%s", g == 0 ? PAIR_IN_PREFIX : "",
			    ksk_header_channel_name(h, i));
			if (ksk_header_add_channel(o, buf, ksk_header_channel_unit(h, i)) < 0) {
				tool_header_error(name, "cannot add channel '%s'", buf);
				ksk_header_free(o);
				return NULL;
			}
		}
	/* The scales, as a list; and how segments are numbered. */
	for (i = 0; i < op->scales; i++) {
		int m = snprintf(val, sizeof val, "%s%.9g", i > 0 ? " " : "", scale_of(op, i));

		if (len + (size_t)m + 1 > cap) {
			char *p;

			cap = cap * 2 + (size_t)m + 64;
			if ((p = realloc(list, cap)) == NULL)
				goto nomem;
			list = p;
		}
		memcpy(list + len, val, (size_t)m + 1);
		len += (size_t)m;
	}
	if (ksk_header_set_meta(o, "augment.scales", list) != KSK_OK)
		goto nomem;
	snprintf(val, sizeof val, "%ld", op->draws);
	if (ksk_header_set_meta(o, "augment.draws", val) != KSK_OK)
		goto nomem;
	snprintf(val, sizeof val, "%.9g", op->noise);
	if (ksk_header_set_meta(o, "augment.noise", val) != KSK_OK)
		goto nomem;
	snprintf(val, sizeof val, "%ld", op->seed);
	if (ksk_header_set_meta(o, "augment.seed", val) != KSK_OK)
		goto nomem;
	snprintf(val, sizeof val, "%lu", (unsigned long)runs);
	if (ksk_header_set_meta(o, "augment.runs", val) != KSK_OK ||
	    ksk_header_set_meta(o, "augment.segment",
	    "(scale * draws + draw) * runs + run") != KSK_OK ||
	    ksk_header_set_meta(o, "augment.noise-channels",
	    *op->noise_list != '\0' ? op->noise_list : "(none)") != KSK_OK ||
	    ksk_header_set_meta(o, "augment.scale-channels",
	    *op->scale_list != '\0' ? op->scale_list : "(none)") != KSK_OK)
		goto nomem;
	free(list);
	return o;
nomem:
	tool_error("out of memory");
	free(list);
	ksk_header_free(o);
	return NULL;
}

/* The input held in memory: each frame's record and its NCH values. */
struct take {
	struct rec *rec;
	float *val;
	size_t nframes, cap, nch;
	uint32_t runs;		/* runs of frames of one segment */
};

/* Refuses a stream that has input channels already (pairing.h) or too
 * many channels to double. */
static int
check_channels(const ksk_header *h, const char *name)
{
	pair_layout p;
	size_t nch = (size_t)ksk_header_channels(h);

	if (pair_split(h, &p) == PAIR_NOMEM) {
		tool_error("out of memory");
		return -1;
	}
	if (p.has_inputs) {
		tool_header_error(name, "already augmented (channel '%s')",
		    ksk_header_channel_name(h, p.in_ch[0]));
		pair_free(&p);
		return -1;
	}
	pair_free(&p);
	if (nch == 0 || 2 * nch > KSK_MAX_CHANNELS) {
		tool_header_error(name, "%zu channels; kaugment needs 1 to %d", nch,
		    KSK_MAX_CHANNELS / 2);
		return -1;
	}
	return 0;
}

/* Room for one more frame in T, within --max-memory. */
static int
take_grow(struct take *t, const char *name)
{
	size_t per = t->nch * sizeof(float) + sizeof(struct rec);
	size_t ncap = t->cap == 0 ? 256 : 2 * t->cap;
	struct rec *nr;
	float *nv;

	if (ncap > max_bytes / per) {
		ncap = max_bytes / per;
		if (ncap <= t->cap) {
			tool_frame_error(name, (int64_t)t->nframes,
			    "more than %zu frames of %zu bytes; raise "
			    "--max-memory (%zu MiB)", ncap, per, max_bytes >> 20);
			return -1;
		}
	}
	if ((nr = realloc(t->rec, ncap * sizeof *t->rec)) == NULL) {
		tool_error("out of memory");
		return -1;
	}
	t->rec = nr;
	if ((nv = realloc(t->val, ncap * t->nch * sizeof *t->val)) == NULL) {
		tool_error("out of memory");
		return -1;
	}
	t->val = nv;
	t->cap = ncap;
	return 0;
}

/* Reads all of IN into T, numbering the runs of one segment. */
static int
take_read(tool_in *in, const char *name, struct take *t)
{
	ksk_frame f;
	int r;

	while ((r = tool_in_next(in, &f)) == 1) {
		struct rec *rc;

		if (t->nframes == t->cap && take_grow(t, name) < 0)
			return -1;
		rc = &t->rec[t->nframes];
		rc->index = f.index;
		rc->device_us = f.device_us;
		rc->host_us = f.host_us;
		rc->segment = f.segment;
		rc->contact[0] = f.contact[0];
		rc->contact[1] = f.contact[1];
		rc->phase = f.phase;
		if (t->nframes == 0 || f.segment != rc[-1].segment)
			t->runs++;
		rc->run = t->runs - 1;
		memcpy(t->val + t->nframes * t->nch, f.values, t->nch * sizeof *t->val);
		t->nframes++;
	}
	return r < 0 ? -1 : 0;
}

/* Writes every variant of T: for each scale and noise draw, each frame
 * with its channels scaled (SCALED) and the in. copies noisy (NOISY). */
static int
write_variants(ksk_writer *w, tool_out *o, const ksk_header *oh,
    const struct take *t, const unsigned char *noisy,
    const unsigned char *scaled, float *out, const struct opts *op)
{
	size_t nch = t->nch;
	uint64_t rng = (uint64_t)op->seed;
	ksk_frame g;
	long k, d;

	ksk_frame_init(&g, oh);
	g.values = out;
	g.nvalues = (int)(2 * nch);
	for (k = 0; k < op->scales; k++) {
		double s = scale_of(op, k);

		for (d = 0; d < op->draws; d++) {
			uint64_t variant = (uint64_t)k * (uint64_t)op->draws + (uint64_t)d;
			size_t i, c;

			for (i = 0; i < t->nframes; i++) {
				const float *x = t->val + i * nch;
				const struct rec *rc = &t->rec[i];

				for (c = 0; c < nch; c++) {
					double y = scaled[c] ? (double)x[c] * s : x[c];

					out[nch + c] = (float)y;
					out[c] = noisy[c] ? (float)(y + op->noise * next_sym(&rng)) :
					    (float)y;
				}
				g.index = rc->index;
				g.device_us = rc->device_us;
				g.host_us = rc->host_us;
				g.segment = (uint32_t)(variant * t->runs + rc->run);
				g.contact[0] = rc->contact[0];
				g.contact[1] = rc->contact[1];
				g.phase = rc->phase;
				if (tool_writer_put(w, o, &g) < 0)
					return -1;
			}
		}
	}
	return 0;
}

static int
augment(const char *path, const char *outpath, int force, const struct opts *op)
{
	int ost;
	tool_in in;
	tool_out *o = NULL;
	ksk_writer *w = NULL;
	ksk_header *oh = NULL;
	struct take t = { NULL, NULL, 0, 0, 0, 0 };
	float *out = NULL;
	unsigned char *noisy = NULL, *scaled = NULL;
	const char *name;
	int i, status = EXIT_DATA;

	if (tool_in_open(&in, path, KSK_KIND_FEATURE) < 0)
		return EXIT_DATA;
	name = tool_name(path);
	if (check_channels(in.h, name) < 0)
		goto out;
	t.nch = (size_t)ksk_header_channels(in.h);
	if ((noisy = calloc(t.nch, 1)) == NULL || (scaled = calloc(t.nch, 1)) == NULL ||
	    (out = calloc(2 * t.nch, sizeof *out)) == NULL) {
		tool_error("out of memory");
		goto out;
	}
	for (i = 0; i < (int)t.nch; i++) {
		noisy[i] = (unsigned char)selected(op->noise_list,
		    ksk_header_channel_name(in.h, i), ksk_header_channel_unit(in.h, i));
		scaled[i] = (unsigned char)selected(op->scale_list,
		    ksk_header_channel_name(in.h, i), ksk_header_channel_unit(in.h, i));
	}
	if (take_read(&in, name, &t) < 0)
		goto out;
	if (t.runs > 0 && (uint64_t)op->scales * (uint64_t)op->draws * t.runs > (uint64_t)UINT32_MAX + 1) {
		tool_error("%s: %lu segments times %ld variants do not fit segment ids",
		    name, (unsigned long)t.runs, op->scales * op->draws);
		goto out;
	}
	if ((oh = out_header(in.h, op, t.runs, name)) == NULL)
		goto out;
	if ((ost = tool_out_create(&o, outpath, 1, force)) != 0) {
		status = ost;
		goto out;
	}
	if ((w = tool_writer_open(o, oh, 0)) == NULL) {
		tool_out_discard(o);
		goto out;
	}
	if (write_variants(w, o, oh, &t, noisy, scaled, out, op) < 0)
		goto out;
	if (tool_writer_finish(w, o) == 0)
		status = EXIT_SUCCESS;
	w = NULL;
out:
	if (w != NULL)
		tool_writer_discard(w, o);
	ksk_header_free(oh);
	free(t.rec);
	free(t.val);
	free(out);
	free(noisy);
	free(scaled);
	tool_in_close(&in);
	return status;
}

static void
parse_range(const char *arg, double *lo, double *hi)
{
	char buf[128], *comma;

	if (strlen(arg) >= sizeof buf || (comma = strchr(arg, ',')) == NULL) {
		tool_error("invalid value '%s' for --range: expected MIN,MAX", arg);
		exit(EXIT_USAGE);
	}
	strcpy(buf, arg);
	buf[comma - arg] = '\0';
	*lo = opt_double("range", buf, 1e-6, 1e6);
	*hi = opt_double("range", buf + (comma - arg) + 1, 1e-6, 1e6);
	if (*lo > *hi) {
		tool_error("invalid value '%s' for --range: MIN is above MAX", arg);
		exit(EXIT_USAGE);
	}
}

int
main(int argc, char *argv[])
{
	static const struct option longopts[] = {
		{ "scales",         required_argument, NULL, 'n' },
		{ "range",          required_argument, NULL, 'r' },
		{ "noise",          required_argument, NULL, 'a' },
		{ "draws",          required_argument, NULL, 'd' },
		{ "seed",           required_argument, NULL, 's' },
		{ "noise-channels", required_argument, NULL, 'c' },
		{ "scale-channels", required_argument, NULL, 'S' },
		TOOL_LONGOPT_OUTPUT, TOOL_LONGOPT_FORCE,
		{ "max-memory",     required_argument, NULL, 'M' },
		TOOL_LONGOPTS_END
	};
	struct opts op = { 10, 2, 1, 0.9, 1.1, 50.0, "unit:mm", "unit:mm,unit:mm/ms" };
	const char *outpath = NULL;
	int c, force = 0;

	tool_init(argc, argv);
	while ((c = getopt_long(argc, argv, "n:r:a:d:s:c:S:o:fhV", longopts, NULL)) != -1) {
		switch (c) {
		case 'n': op.scales = opt_long("scales", optarg, 1, 1000); break;
		case 'r': parse_range(optarg, &op.smin, &op.smax); break;
		case 'a': op.noise = opt_double("noise", optarg, 0, 1e6); break;
		case 'd': op.draws = opt_long("draws", optarg, 1, 1000); break;
		case 's': op.seed = opt_long("seed", optarg, 0, LONG_MAX); break;
		case 'c': check_list("noise-channels", optarg); op.noise_list = optarg; break;
		case 'S': check_list("scale-channels", optarg); op.scale_list = optarg; break;
		case 'M': max_bytes = (size_t)opt_long("max-memory", optarg, 1, 1L << 20) << 20; break;
		default: tool_std_option(c, &outpath, &force, usage); break;
		}
	}
	argc -= optind;
	argv += optind;
	if (argc > 1) {
		tool_error("too many operands");
		usage(stderr, EXIT_USAGE);
	}
	return augment(argc == 1 ? argv[0] : "-", outpath, force, &op);
}
