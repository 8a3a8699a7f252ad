/* SPDX-License-Identifier: MIT */
/* kimport.c - import BVH, NTU RGB+D, Azure Kinect, CSV and NumPy motion as KSK skeleton streams */
#include <config.h>

#include <ctype.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "ksk.h"
#include "common.h"
#include "frozen.h"
#include "options.h"
#include "kimport.h"

#define MAX_INPUT ((size_t)1 << 31)

static const struct {
	const char *name;
	int format;
} formats[] = {
	{ "bvh", KIMP_BVH }, { "ntu", KIMP_NTU }, { "azure-json", KIMP_AZURE_JSON },
	{ "azure-csv", KIMP_AZURE_CSV }, { "csv", KIMP_CSV }, { "npy", KIMP_NPY }, { NULL, 0 }
};

static void
usage(FILE *fp, int status)
{
	fprintf(fp, "usage: %s [-afz] [-t TYPE] [-u UNIT] [-r HZ] [-b ID] [-m FILE] [-j JOINT=NAME]\n"
	    "       [--time-column NAME] [--time-unit UNIT] [--columns LIST] [--up AXIS]\n"
	    "       [--member NAME] [--rate-median] [--trim-frozen] [--all-joints] [-o FILE] [FILE]\n",
	    progname);
	if (status == EXIT_SUCCESS)
		fputs("Import motion as a 15-joint NiTE skeleton stream in millimetres.\n\n"
		    "  -t, --type TYPE       bvh, ntu, azure-json, azure-csv, csv or npy (default: guessed)\n"
		    "  -u, --unit UNIT       source unit: mm, cm, m, in, cmu or mm per unit\n"
		    "  -r, --rate HZ         frame rate of a source without times\n"
		    "  -b, --body ID         import the body with this id (default: the most tracked)\n"
		    "  -a, --all-bodies      one stream per body; -o FILE must contain %d\n"
		    "  -m, --map FILE        joint map, lines 'NITE_JOINT SOURCE_NAME'\n"
		    "  -j, --joint J=NAME    map NiTE joint J to the source's NAME\n"
		    "      --time-column NAME  CSV column of times ('-': none)\n"
		    "      --time-unit UNIT  unit of that column: s, ms or us\n"
		    "      --columns LIST    CSV without a header: the column names, comma-separated\n"
		    "      --up AXIS         npy: the source's up axis, y (default) or z\n"
		    "      --member NAME     npz: the array to import\n"
		    "      --rate-median     nominal rate from the median interval, not the mean\n"
		    "      --trim-frozen     drop a frozen pose at the end but its first frame\n"
		    "      --all-joints      BVH: keep every joint of the hierarchy, not the NiTE 15\n"
		    "  -o, --output FILE     write to FILE (default: standard output)\n"
		    "  -z, --deflate         compress frame chunks\n"
		    "  -f, --force           write binary data even to a terminal\n"
		    "  -h, --help            display this help and exit\n"
		    "  -V, --version         output version information and exit\n", fp);
	exit(status);
}

static double
parse_unit(const char *arg)
{
	static const struct { const char *n; double mm; } u[] = {
		{ "mm", 1 }, { "cm", 10 }, { "m", 1000 }, { "in", 25.4 },
		{ "cmu", 25.4 / 0.45 }, { NULL, 0 }
	};
	int i;

	for (i = 0; u[i].n != NULL; i++)
		if (strcmp(arg, u[i].n) == 0)
			return u[i].mm;
	return opt_double("unit", arg, 1e-6, 1e6);
}

static const char *
format_name(int f)
{
	int i;

	for (i = 0; formats[i].name != NULL; i++)
		if (formats[i].format == f)
			return formats[i].name;
	return "?";
}

/* NITE=NAME into the map; 0 or -1. */
static int
set_joint(kimp_map *map, const char *spec, size_t len)
{
	const char *eq = memchr(spec, '=', len);
	char nite[KSK_MAX_NAME + 1];
	size_t nl, vl;
	int j;

	if (eq == NULL)
		return -1;
	nl = (size_t)(eq - spec);
	vl = len - nl - 1;
	if (nl == 0 || nl > KSK_MAX_NAME || vl == 0 || vl > KSK_MAX_NAME)
		return -1;
	memcpy(nite, spec, nl);
	nite[nl] = '\0';
	if ((j = kimp_nite_index(nite)) < 0)
		return -1;
	memcpy(map->name[j], eq + 1, vl);
	map->name[j][vl] = '\0';
	return 0;
}

static int
read_map(kimp_map *map, const char *path)
{
	FILE *fp = tool_fopen_in(path);
	char line[512];
	long n = 0;

	if (fp == NULL)
		exit(EXIT_DATA);
	while (fgets(line, sizeof line, fp) != NULL) {
		char a[128], b[128], extra[2], spec[300];
		int k;

		n++;
		if (strchr(line, '\n') == NULL && !feof(fp)) {
			tool_line_error(tool_name(path), n, "line too long");
			exit(EXIT_DATA);
		}
		k = sscanf(line, "%127s %127s %1s", a, b, extra);
		if (k <= 0 || a[0] == '#')
			continue;
		if (k != 2) {
			tool_line_error(tool_name(path), n, "expected 'NITE_JOINT SOURCE_NAME'");
			exit(EXIT_DATA);
		}
		snprintf(spec, sizeof spec, "%s=%s", a, b);
		if (set_joint(map, spec, strlen(spec)) < 0) {
			tool_line_error(tool_name(path), n, "unknown NiTE joint or bad name");
			exit(EXIT_DATA);
		}
	}
	if (ferror(fp)) {
		tool_syserror("%s", tool_name(path));
		exit(EXIT_DATA);
	}
	tool_fclose_in(fp);
	return 0;
}

static char *
read_all(const char *path, size_t *len)
{
	FILE *fp = tool_fopen_in(path);
	size_t cap = 1 << 16, n = 0, got;
	char *buf, *nb;

	if (fp == NULL)
		return NULL;
	if ((buf = malloc(cap)) == NULL) {
		tool_error("out of memory");
		tool_fclose_in(fp);
		return NULL;
	}
	while ((got = fread(buf + n, 1, cap - n, fp)) > 0) {
		n += got;
		if (n == cap) {
			if (cap >= MAX_INPUT) {
				tool_error("%s: input larger than %zu bytes", tool_name(path), MAX_INPUT);
				goto fail;
			}
			if ((nb = realloc(buf, cap * 2)) == NULL) {
				tool_error("out of memory");
				goto fail;
			}
			buf = nb;
			cap *= 2;
		}
	}
	if (ferror(fp)) {
		tool_syserror("%s", tool_name(path));
		goto fail;
	}
	tool_fclose_in(fp);
	*len = n;
	return buf;
fail:
	free(buf);
	tool_fclose_in(fp);
	return NULL;
}

static int
guess_format(const char *path, const char *data, size_t len)
{
	const char *ext = path != NULL ? strrchr(path, '.') : NULL;
	size_t i, n;
	int digits = 0, other = 0;

	if (ext != NULL && strchr(ext, '/') == NULL) {
		if (strcasecmp(ext, ".bvh") == 0)
			return KIMP_BVH;
		if (strcasecmp(ext, ".skeleton") == 0)
			return KIMP_NTU;
		if (strcasecmp(ext, ".json") == 0)
			return KIMP_AZURE_JSON;
		if (strcasecmp(ext, ".npy") == 0 || strcasecmp(ext, ".npz") == 0)
			return KIMP_NPY;
	}
	if ((len >= 6 && memcmp(data, "\x93NUMPY", 6) == 0) ||
	    (len >= 4 && memcmp(data, "PK\3\4", 4) == 0))
		return KIMP_NPY;
	for (i = 0; i < len && isspace((unsigned char)data[i]); i++)
		;
	if (len - i >= 9 && strncasecmp(data + i, "HIERARCHY", 9) == 0)
		return KIMP_BVH;
	if (i < len && data[i] == '{')
		return KIMP_AZURE_JSON;
	for (n = i; n < len && data[n] != '\n' && data[n] != '\r'; n++) {
		if (isdigit((unsigned char)data[n]))
			digits++;
		else if (!isspace((unsigned char)data[n]))
			other++;
	}
	if (digits > 0 && other == 0)
		return KIMP_NTU;
	{
		char head[256];
		size_t k, hl = 0;

		for (k = i; k < n && hl < sizeof head - 1; k++)
			head[hl++] = (char)toupper((unsigned char)data[k]);
		head[hl] = '\0';
		if (strstr(head, "PELVIS") != NULL && strstr(head, "(C)") != NULL)
			return KIMP_AZURE_CSV;
	}
	return KIMP_CSV;
}

static void
warn_cb(void *arg, long line, const char *msg)
{
	if (line > 0)
		tool_warn("%s: line %ld: %s", (const char *)arg, line, msg);
	else
		tool_warn("%s: %s", (const char *)arg, msg);
}

static int
cmp_i64(const void *a, const void *b)
{
	int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;

	return (x > y) - (x < y);
}

/*
 * The nominal rate of T from its times: the mean interval between
 * consecutive source frames (over each run of them, first to last time
 * over frames - 1), or with MEDIAN the median one.  Jittered clocks (the
 * Kinder-Gator CSV's intervals cluster at 32 and 36 ms) make the median
 * one of the clusters, not the rate the take was recorded at.
 */
static double
track_rate(const kimp_track *t, int median)
{
	int64_t *d, n = 0, i;
	double r = 0, sum = 0;

	if (t->n < 2 || (d = malloc((size_t)t->n * sizeof *d)) == NULL)
		return 0;
	for (i = 1; i < t->n; i++)
		if (t->f[i].src == t->f[i - 1].src + 1 && t->f[i].time_us > t->f[i - 1].time_us) {
			d[n] = t->f[i].time_us - t->f[i - 1].time_us;
			sum += (double)d[n++];
		}
	if (n > 0 && median) {
		qsort(d, (size_t)n, sizeof *d, cmp_i64);
		r = 1e6 / (double)d[n / 2];
	} else if (n > 0) {
		r = 1e6 * (double)n / sum;
	}
	free(d);
	return r;
}

/* The joints of frame I of T (*NJ of them): the source's own with
 * --all-joints, else the NiTE joints. */
static const float (*
frame_joints(const kimp_motion *m, const kimp_track *t, int64_t i, int *nj))[3]
{
	*nj = m->nj > 0 ? m->nj : KSK_NITE_JOINTS;
	if (m->nj > 0)
		return (const float (*)[3])&m->all[(size_t)t->f[i].src * (size_t)m->nj];
	return (const float (*)[3])t->f[i].joint;
}

/* The first frame of T's frozen tail (frozen.h: the last frames within
 * FROZEN_MM of the last one), or T->n when there is none. */
static int64_t
frozen_tail(const kimp_motion *m, const kimp_track *t, double rate)
{
	const float (*last)[3];
	int64_t i;
	int nj;

	if (t->n < 2)
		return t->n;
	last = frame_joints(m, t, t->n - 1, &nj);
	for (i = t->n - 1; i > 0; i--) {
		const float (*f)[3] = frame_joints(m, t, i - 1, &nj);

		if (t->f[i - 1].src + 1 != t->f[i].src || !frozen_near(f, last, nj))
			break;
	}
	if (!frozen_long_enough(t->n - i, rate > 0 ? (double)(t->n - i) / rate : NAN))
		return t->n;
	return i;
}

/* Warns of T's frozen tail; with TRIM, drops it but its first frame. */
static void
check_frozen(const kimp_motion *m, kimp_track *t, double rate, int trim, const char *name)
{
	int64_t i = frozen_tail(m, t, rate), n = t->n - i;
	double secs;

	if (n == 0)
		return;
	secs = (double)(t->f[t->n - 1].time_us - t->f[i].time_us) / 1e6;
	if (trim) {
		tool_warn("%s: frame %lld: the last %lld frames (%.3f s) are one frozen pose; "
		    "dropped all but the first", name, (long long)t->f[i].src, (long long)n, secs);
		t->n = i + 1;
	} else {
		tool_warn("%s: frame %lld: the last %lld frames (%.3f s) are one frozen pose; "
		    "--trim-frozen drops them", name, (long long)t->f[i].src, (long long)n, secs);
	}
}

/* A template with exactly one %d (flags and width allowed) and %% only. */
static int
template_ok(const char *t)
{
	int conv = 0;

	for (; *t; t++) {
		if (*t != '%')
			continue;
		if (t[1] == '%') {
			t++;
			continue;
		}
		t++;
		while (*t == '0' || *t == '-')
			t++;
		while (isdigit((unsigned char)*t))
			t++;
		if (*t != 'd')
			return 0;
		conv++;
	}
	return conv == 1;
}

/* The command line. */
typedef struct args {
	const char *out, *in, *body;
	int all, force, format, median_rate, trim_frozen;
	unsigned flags;
	kimp_opts opts;
} args;

/* The frames of T as a stream; O is left open for the caller to commit,
 * or discarded on failure. */
static int
write_frames(const kimp_motion *m, const kimp_track *t, int user, ksk_writer *w, tool_out *o)
{
	ksk_frame fr;
	uint32_t seg = 0;
	int64_t i;
	int j, nj;

	ksk_frame_init(&fr, ksk_writer_header(w));
	for (i = 0; i < t->n; i++) {
		const kimp_frame *f = &t->f[i];
		double sum = 0;

		if (i > 0 && f->src != t->f[i - 1].src + 1)
			seg++;
		fr.index = f->src;
		fr.device_us = fr.host_us = f->time_us;
		fr.segment = seg;
		fr.view[0].state = KSK_STATE_TRACKED;
		fr.view[0].user = (uint32_t)user;
		if (m->nj > 0) {
			const float (*p)[3] = frame_joints(m, t, i, &nj);

			for (j = 0; j < nj; j++) {
				memcpy(fr.view[0].joint[j], p[j], sizeof p[j]);
				fr.view[0].conf[j] = 1;
			}
			sum = nj;
		} else {
			for (j = 0; j < KSK_NITE_JOINTS; j++) {
				memcpy(fr.view[0].joint[j], f->joint[j], sizeof f->joint[j]);
				fr.view[0].conf[j] = f->conf[j];
				sum += f->conf[j];
			}
			nj = KSK_NITE_JOINTS;
		}
		fr.view[0].avg_conf = (float)(sum / nj);
		if (tool_writer_put(w, o, &fr) < 0) {
			tool_writer_discard(w, o);
			return -1;
		}
	}
	if (tool_writer_close(w, tool_out_name(o)) < 0) {
		tool_out_discard(o);
		return -1;
	}
	return 0;
}

/* Writes T to O (not yet committed); on failure O is discarded. */
static int
write_track(const kimp_motion *m, const kimp_track *t, int user,
    const ksk_header *base, tool_out *o, const args *a)
{
	ksk_header *h = ksk_header_dup(base);
	ksk_writer *w;
	char buf[64];

	if (h == NULL) {
		tool_error("out of memory");
		tool_out_discard(o);
		return -1;
	}
	if (m->format == KIMP_NTU || m->format == KIMP_AZURE_JSON || m->format == KIMP_AZURE_CSV) {
		snprintf(buf, sizeof buf, "%llu", (unsigned long long)t->id);
		if (ksk_header_set_meta(h, "import.body", buf) < 0) {
			tool_error("out of memory");
			ksk_header_free(h);
			tool_out_discard(o);
			return -1;
		}
	}
	if (ksk_header_rate(h) == 0) {
		double r = track_rate(t, a->median_rate);

		if (r > 0 && r < 1e6)
			ksk_header_set_rate(h, r);
	}
	w = tool_writer_open(o, h, a->flags);
	ksk_header_free(h);
	if (w == NULL) {
		tool_out_discard(o);
		return -1;
	}
	return write_frames(m, t, user, w, o);
}

static void
usage_error(const char *fmt, const char *arg)
{
	tool_error(fmt, arg);
	exit(EXIT_USAGE);
}

/* Options into A; usage errors exit. */
static void
parse_args(int argc, char *argv[], args *a)
{
	enum { OPT_TIME_COLUMN = 256, OPT_TIME_UNIT, OPT_UP, OPT_MEMBER, OPT_COLUMNS,
		OPT_MEDIAN_RATE, OPT_TRIM_FROZEN, OPT_ALL_JOINTS };
	static const struct option longopts[] = {
		{ "type", required_argument, NULL, 't' },
		{ "unit", required_argument, NULL, 'u' },
		{ "rate", required_argument, NULL, 'r' },
		{ "body", required_argument, NULL, 'b' },
		{ "all-bodies", no_argument, NULL, 'a' },
		{ "map", required_argument, NULL, 'm' },
		{ "joint", required_argument, NULL, 'j' },
		{ "time-column", required_argument, NULL, OPT_TIME_COLUMN },
		{ "time-unit", required_argument, NULL, OPT_TIME_UNIT },
		{ "columns", required_argument, NULL, OPT_COLUMNS },
		{ "up", required_argument, NULL, OPT_UP },
		{ "member", required_argument, NULL, OPT_MEMBER },
		{ "rate-median", no_argument, NULL, OPT_MEDIAN_RATE },
		{ "trim-frozen", no_argument, NULL, OPT_TRIM_FROZEN },
		{ "all-joints", no_argument, NULL, OPT_ALL_JOINTS },
		TOOL_LONGOPT_OUTPUT,
		{ "deflate", no_argument, NULL, 'z' },
		TOOL_LONGOPT_FORCE,
		TOOL_LONGOPTS_END
	};
	kimp_opts *opts = &a->opts;
	int c, i;

	memset(a, 0, sizeof *a);
	a->in = "-";
	while ((c = getopt_long(argc, argv, "t:u:r:b:am:j:o:zfhV", longopts, NULL)) != -1) {
		switch (c) {
		case 't':
			for (i = 0; formats[i].name != NULL && strcmp(formats[i].name, optarg) != 0; i++)
				;
			if (formats[i].name == NULL)
				usage_error("invalid value '%s' for --type: "
				    "not bvh, ntu, azure-json, azure-csv, csv or npy", optarg);
			a->format = formats[i].format;
			break;
		case 'u': opts->unit = parse_unit(optarg); break;
		case 'r': opts->rate = opt_double("rate", optarg, 1e-3, 1e6); break;
		case 'b': a->body = optarg; break;
		case 'a': a->all = 1; break;
		case 'm': read_map(&opts->map, optarg); break;
		case 'j':
			if (set_joint(&opts->map, optarg, strlen(optarg)) < 0)
				usage_error("invalid value '%s' for --joint: expected NITE_JOINT=NAME", optarg);
			break;
		case OPT_TIME_COLUMN:
			if (strlen(optarg) > KSK_MAX_NAME)
				usage_error("invalid value '%s' for --time-column: too long", optarg);
			strcpy(opts->time_column, optarg);
			break;
		case OPT_TIME_UNIT:
			if (strcmp(optarg, "s") == 0)
				opts->time_scale = 1e6;
			else if (strcmp(optarg, "ms") == 0)
				opts->time_scale = 1e3;
			else if (strcmp(optarg, "us") == 0)
				opts->time_scale = 1;
			else
				usage_error("invalid value '%s' for --time-unit: not s, ms or us", optarg);
			break;
		case OPT_COLUMNS:
			if (strchr(optarg, ',') == NULL)
				usage_error("invalid value '%s' for --columns: expected NAME,NAME,...", optarg);
			opts->columns = optarg;
			break;
		case OPT_UP:
			if (strcmp(optarg, "y") != 0 && strcmp(optarg, "z") != 0)
				usage_error("invalid value '%s' for --up: not y or z", optarg);
			opts->up_axis = optarg[0];
			break;
		case OPT_MEMBER:
			if (strlen(optarg) >= sizeof opts->member)
				usage_error("invalid value '%s' for --member: too long", optarg);
			strcpy(opts->member, optarg);
			break;
		case OPT_MEDIAN_RATE: a->median_rate = 1; break;
		case OPT_TRIM_FROZEN: a->trim_frozen = 1; break;
		case OPT_ALL_JOINTS: opts->all_joints = 1; break;
		case 'z': a->flags |= KSK_WRITE_DEFLATE; break;
		default: tool_std_option(c, &a->out, &a->force, usage); break;
		}
	}
	if (tool_operand(argc, argv, &a->in) < 0)
		usage(stderr, EXIT_USAGE);
	if (a->all && a->body != NULL)
		usage_error("%s", "--all-bodies and --body exclude each other");
	if (a->all && (a->out == NULL || !template_ok(a->out)))
		usage_error("%s", "--all-bodies needs -o with one '%d' for the body number");
}

/* The track to import: the body BODY, else the one seen in the most
 * frames (the first on a tie); -1 with a message when there is none. */
static int
select_track(const kimp_motion *m, const char *body, const char *name)
{
	int i, sel = 0;

	if (m->ntracks == 0 || m->t[0].n == 0) {
		tool_frame_error(name, -1, "no body in the input");
		return -1;
	}
	if (body == NULL) {
		for (i = 1; i < m->ntracks; i++)
			if (m->t[i].n > m->t[sel].n)
				sel = i;
		return sel;
	}
	for (i = 0; i < m->ntracks; i++) {
		char buf[32];

		snprintf(buf, sizeof buf, "%llu", (unsigned long long)m->t[i].id);
		if (strcmp(buf, body) == 0)
			return i;
	}
	tool_frame_error(name, -1, "no body with id '%s'", body);
	return -1;
}

/* --all-joints: the source's joint set in H; -1 with a message when
 * libksk refuses it (a repeated or empty name). */
static int
set_source_joints(ksk_header *h, const kimp_motion *m, const char *name)
{
	const char *names[KSK_MAX_JOINTS];
	int i;

	for (i = 0; i < m->nj; i++)
		names[i] = m->jname[i];
	if (ksk_header_set_joints(h, m->nj, names, m->jparent) < 0) {
		tool_frame_error(name, -1, "the hierarchy's joints cannot be a stream's joint set "
		    "(a repeated or empty name); import the NiTE joints without --all-joints");
		return -1;
	}
	for (i = 0; i < m->nj && m->jbvh != NULL; i++) {
		char key[32];

		snprintf(key, sizeof key, "bvh.joint.%d", i);
		if (ksk_header_set_meta(h, key, m->jbvh[i]) < 0) {
			tool_error("out of memory");
			return -1;
		}
	}
	return 0;
}

/* The header every output shares: joints, space, fields, rate, import.*. */
static ksk_header *
base_header(const kimp_motion *m, int format, const char *name)
{
	ksk_header *h = ksk_header_new(KSK_KIND_SKELETON);
	const char *base = strrchr(name, '/');
	char buf[64];

	snprintf(buf, sizeof buf, "%.9g", m->unit);
	if (h != NULL && m->nj > 0 && set_source_joints(h, m, name) < 0) {
		ksk_header_free(h);
		return NULL;
	}
	if (h == NULL ||
	    (m->nj == 0 && ksk_header_set_nite_joints(h) < 0) || ksk_header_set_space(h, m->space) < 0 ||
	    ksk_header_set_fields(h, KSK_F_TIME | KSK_F_STATE | KSK_F_CONF) < 0 ||
	    ksk_header_set_rate(h, m->rate > 0 && m->rate < 1e6 ? m->rate : 0) < 0 ||
	    ksk_header_set_meta(h, "import.format", format_name(format)) < 0 ||
	    ksk_header_set_meta(h, "import.unit_mm", buf) < 0 ||
	    ksk_header_set_meta(h, "import.source", base ? base + 1 : name) < 0) {
		tool_error("out of memory");
		ksk_header_free(h);
		return NULL;
	}
	return h;
}

/* The rate the frozen-tail test measures seconds with. */
static double
nominal_rate(const kimp_motion *m, const kimp_track *t, const args *a)
{
	return m->rate > 0 ? m->rate : track_rate(t, a->median_rate);
}

/* Track SEL to one output. */
static int
write_one(kimp_motion *m, int sel, const ksk_header *h, const args *a, const char *name)
{
	int ost;
	tool_out *o;

	check_frozen(m, &m->t[sel], nominal_rate(m, &m->t[sel], a), a->trim_frozen, name);
	if ((ost = tool_out_create(&o, a->out, 1, a->force)) != 0)
		return ost;
	if (write_track(m, &m->t[sel], 1, h, o, a) < 0 || tool_out_commit(o) < 0)
		return EXIT_DATA;
	return EXIT_SUCCESS;
}

/* Every body to its own output: all are complete before any is renamed
 * into place. */
static int
write_all(kimp_motion *m, const ksk_header *h, const args *a, const char *name)
{
	int ost;
	tool_out **outs = calloc((size_t)m->ntracks, sizeof *outs);
	int i, status = EXIT_DATA;

	if (outs == NULL) {
		tool_error("out of memory");
		return EXIT_DATA;
	}
	for (i = 0; i < m->ntracks; i++) {
		char path[4096];

		if (snprintf(path, sizeof path, a->out, i + 1) >= (int)sizeof path) {
			tool_error("output name too long");
			goto fail;
		}
		check_frozen(m, &m->t[i], nominal_rate(m, &m->t[i], a), a->trim_frozen, name);
		if ((ost = tool_out_create(&outs[i], path, 1, a->force)) != 0) {
			status = ost;
			goto fail;
		}
		if (write_track(m, &m->t[i], i + 1, h, outs[i], a) < 0) {
			outs[i] = NULL;
			goto fail;
		}
	}
	status = EXIT_SUCCESS;
	for (i = 0; i < m->ntracks; i++) {
		if (tool_out_commit(outs[i]) < 0)
			status = EXIT_DATA;
		outs[i] = NULL;
	}
	free(outs);
	return status;
fail:
	for (i = 0; i < m->ntracks; i++)
		if (outs[i] != NULL)
			tool_out_discard(outs[i]);
	free(outs);
	return status;
}

int
main(int argc, char *argv[])
{
	int status = EXIT_DATA, sel, format;
	const char *name;
	ksk_header *h = NULL;
	kimp_motion m;
	char *data;
	size_t len = 0;
	args a;

	tool_init(argc, argv);
	parse_args(argc, argv, &a);
	name = tool_name(a.in);
	if ((data = read_all(a.in, &len)) == NULL)
		return EXIT_DATA;
	format = a.format != 0 ? a.format
	    : guess_format(strcmp(a.in, "-") == 0 ? NULL : a.in, data, len);
	if (a.opts.all_joints && format != KIMP_BVH) {
		tool_error("--all-joints needs BVH input");
		free(data);
		return EXIT_USAGE;
	}
	kimp_motion_init(&m);
	m.warn = warn_cb;
	m.warn_arg = (void *)name;
	if (kimp_parse(&m, format, data, len, &a.opts) < 0) {
		if (m.err_line > 0)
			tool_line_error(name, m.err_line, "%s", m.err);
		else
			tool_frame_error(name, -1, "%s", m.err);
	} else if ((sel = select_track(&m, a.body, name)) >= 0 &&
	    (h = base_header(&m, format, name)) != NULL) {
		status = a.all ? write_all(&m, h, &a, name) : write_one(&m, sel, h, &a, name);
	}
	ksk_header_free(h);
	kimp_motion_free(&m);
	free(data);
	return status;
}
