/* SPDX-License-Identifier: MIT */
/*
 * kpack - turn kdump's text back into a KSK stream.
 *
 * The header lines come first and are collected until the first frame or
 * tensor line, when the stream is opened.  Values are parsed strictly:
 * a field that is not a whole number is an error with its line number.
 */
#include <config.h>

#include <errno.h>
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
	fprintf(fp, "usage: %s [-fz] [-o FILE] [FILE]\n", progname);
	if (status == EXIT_SUCCESS)
		fputs("Turn kdump's text back into a KSK stream.\n\n"
		    "  -f, --force        write binary data even to a terminal\n"
		    "  -o, --output=FILE  write to FILE instead of standard output\n"
		    "  -z, --deflate      deflate the frame chunks\n"
		    "  -h, --help         display this help and exit\n"
		    "  -V, --version      output version information and exit\n", fp);
	exit(status);
}

typedef struct packer {
	const char *file;
	long line;
	ksk_header *h;
	int nj;
	const char *jnames[KSK_MAX_JOINTS];
	char jbuf[KSK_MAX_JOINTS][KSK_MAX_NAME + 1];
	char pbuf[KSK_MAX_JOINTS][KSK_MAX_NAME + 1];
	ksk_writer *w;
	tool_out *out;
	float *values;
	float *tensor;
	size_t tensor_cap;
} packer;

/* Splits LINE at tabs into at most MAX fields; returns the count. */
static int
split(char *line, char **f, int max)
{
	int n = 0;

	for (;;) {
		if (n == max)
			return max + 1;
		f[n++] = line;
		line = strchr(line, '\t');
		if (line == NULL)
			return n;
		*line++ = '\0';
	}
}

static int
bad(packer *p, const char *fmt, const char *arg)
{
	char msg[512];

	snprintf(msg, sizeof(msg), fmt, arg);
	tool_line_error(p->file, p->line, "%s", msg);
	return -1;
}

static int
header_line(packer *p, char *line)
{
	char *f[4];
	int n = split(line, f, 3), rc = KSK_OK;

	if (strcmp(f[0], "#ksk") == 0) {
		int kind;

		if (p->h != NULL)
			return bad(p, "second '#ksk' line%s", "");
		if (n != 3)
			return bad(p, "'#ksk' needs a version and a kind%s", "");
		if (strncmp(f[1], "1.", 2) != 0)
			return bad(p, "format version '%s' is not 1.x", f[1]);
		kind = kind_from_name(f[2]);
		if (kind < 0)
			return bad(p, "unknown stream kind '%s'", f[2]);
		p->h = ksk_header_new(kind);
		if (p->h == NULL)
			return bad(p, "out of memory%s", "");
		return 0;
	}
	if (p->h == NULL)
		return bad(p, "'#ksk' line expected before '%s'", f[0]);
	if (strcmp(f[0], "#columns") == 0)
		return 0;
	if (strcmp(f[0], "#space") == 0 && n == 2) {
		int s = space_from_name(f[1]);

		if (s < 0)
			return bad(p, "unknown coordinate space '%s'", f[1]);
		rc = ksk_header_set_space(p->h, s);
	} else if (strcmp(f[0], "#rate") == 0 && n == 2) {
		double r;

		if (parse_double(f[1], &r) < 0 || ksk_header_set_rate(p->h, r) != KSK_OK)
			return bad(p, "invalid rate '%s'", f[1]);
	} else if (strcmp(f[0], "#views") == 0 && n == 2) {
		long v;

		if (parse_long(f[1], &v) < 0 || v < 1 || v > KSK_MAX_VIEWS)
			return bad(p, "invalid number of views '%s'", f[1]);
		rc = ksk_header_set_views(p->h, (int)v);
	} else if (strcmp(f[0], "#fields") == 0 && n == 2) {
		unsigned fl;

		if (fields_from_text(f[1], &fl) < 0)
			return bad(p, "unknown fields '%s'", f[1]);
		rc = ksk_header_set_fields(p->h, fl);
	} else if (strcmp(f[0], "#joint") == 0 && n == 3) {
		if (p->nj == KSK_MAX_JOINTS) {
			char lim[16];

			snprintf(lim, sizeof lim, "%d", KSK_MAX_JOINTS);
			return bad(p, "more than %s joints", lim);
		}
		if (strlen(f[1]) > KSK_MAX_NAME || strlen(f[2]) > KSK_MAX_NAME)
			return bad(p, "joint name too long%s", "");
		strcpy(p->jbuf[p->nj], f[1]);
		strcpy(p->pbuf[p->nj], f[2]);
		p->jnames[p->nj] = p->jbuf[p->nj];
		p->nj++;
	} else if (strcmp(f[0], "#channel") == 0 && n == 3) {
		rc = ksk_header_add_channel(p->h, f[1], f[2]);
		if (rc >= 0)
			rc = KSK_OK;
		else
			return bad(p, "invalid or duplicate channel '%s'", f[1]);
	} else if (strcmp(f[0], "#meta") == 0 && (n == 3 || n == 2)) {
		char empty[1] = "";     /* writable: meta_unescape works in place */
		char *v = n == 3 ? f[2] : empty;

		if (meta_unescape(v) < 0)
			return bad(p, "bad escape in the value of '%s'", f[1]);
		if (ksk_header_get_meta(p->h, f[1]) != NULL)
			return bad(p, "metadata key '%s' appears twice", f[1]);
		rc = ksk_header_set_meta(p->h, f[1], v);
		if (rc != KSK_OK)
			return bad(p, "invalid metadata key '%s'", f[1]);
	} else {
		return bad(p, "unknown or malformed header line '%s'", f[0]);
	}
	if (rc != KSK_OK)
		return bad(p, "invalid header value%s", "");
	return 0;
}

/* Resolves the joint parents by name, then opens the writer. */
static int
start(packer *p, int force, unsigned flags, const char *outpath)
{
	int ost;
	int parents[KSK_MAX_JOINTS], i;

	if (p->h == NULL)
		return bad(p, "no '#ksk' header line%s", "");
	for (i = 0; i < p->nj; i++) {
		if (strcmp(p->pbuf[i], "-") == 0) {
			parents[i] = -1;
			continue;
		}
		for (parents[i] = 0; parents[i] < p->nj; parents[i]++)
			if (strcmp(p->jbuf[parents[i]], p->pbuf[i]) == 0)
				break;
		if (parents[i] == p->nj)
			return bad(p, "joint parent '%s' is not a joint", p->pbuf[i]);
	}
	if (ksk_header_set_joints(p->h, p->nj, p->jnames, parents) != KSK_OK)
		return bad(p, "invalid joint set (duplicate name or a cycle)%s", "");
	p->values = calloc(ksk_header_channels(p->h) + 1, sizeof(float));
	if (p->values == NULL)
		return bad(p, "out of memory%s", "");
	if ((ost = tool_out_create(&p->out, outpath, 1, force)) != 0)
		return ost == EXIT_USAGE ? -2 : -1;
	p->w = tool_writer_open(p->out, p->h, flags);
	if (p->w == NULL) {
		tool_out_discard(p->out);
		p->out = NULL;
		return -1;
	}
	return 0;
}

static int
num_f(packer *p, char *s, float *v, const char *what)
{
	double d;

	if (strcmp(s, "nan") == 0) {
		*v = NAN;
		return 0;
	}
	if (parse_double(s, &d) < 0)
		return bad(p, "'%s' is not a number", s);
	*v = (float)d;
	if (!isfinite(*v))
		return bad(p, "'%s' is out of range for a float", s);
	(void)what;
	return 0;
}

static int
num_i(packer *p, char *s, long long *v, long long min, long long max)
{
	char *end;

	errno = 0;
	*v = strtoll(s, &end, 10);
	if (*s == '\0' || *end != '\0' || errno == ERANGE || *v < min || *v > max)
		return bad(p, "'%s' is not a valid integer here", s);
	return 0;
}

static int
frame_line(packer *p, char *line)
{
	const ksk_header *h = p->h;
	unsigned fl = ksk_header_fields(h);
	int nj = ksk_header_joints(h), nv = ksk_header_views(h);
	int want, n, i = 0, v, j, k;
	static char *f[KSK_MAX_VIEWS * (2 + KSK_MAX_JOINTS * 4 + 6) + KSK_MAX_CHANNELS + 8];
	static ksk_frame fr;
	long long x;

	ksk_frame_init(&fr, h);
	if (ksk_header_kind(h) == KSK_KIND_FEATURE) {
		want = 3 + ksk_header_channels(h);
	} else {
		int per = 3 * nj + (fl & KSK_F_STATE ? 2 : 0) +
		    (fl & KSK_F_CONF ? nj + 1 : 0) + (fl & KSK_F_FLOOR ? 5 : 0);

		want = 2 + (fl & KSK_F_TIME ? 2 : 0) + (fl & KSK_F_LABELS ? 3 : 0) + nv * per;
	}
	n = split(line, f, want);
	if (n != want) {
		char msg[64];

		snprintf(msg, sizeof(msg), "%s%d fields, expected %d",
		    n > want ? "more than " : "", n > want ? want : n, want);
		return bad(p, "%s", msg);
	}
	if (num_i(p, f[i++], &x, INT64_MIN, INT64_MAX) < 0)
		return -1;
	fr.index = x;
	if (num_i(p, f[i++], &x, 0, UINT32_MAX) < 0)
		return -1;
	fr.segment = (uint32_t)x;
	if (ksk_header_kind(h) == KSK_KIND_FEATURE) {
		if (num_i(p, f[i++], &x, INT64_MIN, INT64_MAX) < 0)
			return -1;
		fr.device_us = x;
		fr.values = p->values;
		fr.nvalues = ksk_header_channels(h);
		for (k = 0; k < fr.nvalues; k++)
			if (num_f(p, f[i++], &fr.values[k], "value") < 0)
				return -1;
	} else {
		if (fl & KSK_F_TIME) {
			if (num_i(p, f[i++], &x, INT64_MIN, INT64_MAX) < 0)
				return -1;
			fr.device_us = x;
			if (num_i(p, f[i++], &x, INT64_MIN, INT64_MAX) < 0)
				return -1;
			fr.host_us = x;
		}
		if (fl & KSK_F_LABELS) {
			for (k = 0; k < 2; k++) {
				if (num_i(p, f[i++], &x, -1, 1) < 0)
					return -1;
				fr.contact[k] = (int8_t)x;
			}
			if (num_f(p, f[i++], &fr.phase, "phase") < 0)
				return -1;
		}
		for (v = 0; v < nv; v++) {
			ksk_view *w = &fr.view[v];

			if (fl & KSK_F_STATE) {
				if (num_i(p, f[i++], &x, 0, 3) < 0)
					return -1;
				w->state = (int32_t)x;
				if (num_i(p, f[i++], &x, 0, UINT32_MAX) < 0)
					return -1;
				w->user = (uint32_t)x;
			}
			for (j = 0; j < nj; j++)
				for (k = 0; k < 3; k++)
					if (num_f(p, f[i++], &w->joint[j][k], "joint") < 0)
						return -1;
			if (fl & KSK_F_CONF) {
				for (j = 0; j < nj; j++)
					if (num_f(p, f[i++], &w->conf[j], "conf") < 0)
						return -1;
				if (num_f(p, f[i++], &w->avg_conf, "conf") < 0)
					return -1;
			}
			if (fl & KSK_F_FLOOR) {
				for (k = 0; k < 4; k++)
					if (num_f(p, f[i++], &w->floor[k], "floor") < 0)
						return -1;
				if (num_f(p, f[i++], &w->floor_conf, "conf") < 0)
					return -1;
			}
		}
	}
	if (ksk_writer_put(p->w, &fr) != KSK_OK)
		return bad(p, "%s", ksk_writer_errmsg(p->w));
	return 0;
}

static int
tensor_line(packer *p, char *line)
{
	ksk_tensor t;
	char *f[3], *dims, *vals, *d;
	size_t n = 1, i;

	if (ksk_header_kind(p->h) != KSK_KIND_MODEL)
		return bad(p, "tensor line in a non-model stream%s", "");
	/* tensor, name, dims, then the values: split the first three only. */
	f[0] = line;
	f[1] = strchr(line, '\t');
	f[2] = f[1] != NULL ? strchr(f[1] + 1, '\t') : NULL;
	if (f[1] == NULL || f[2] == NULL)
		return bad(p, "tensor line needs a name, dimensions and values%s", "");
	*f[1]++ = '\0';
	*f[2]++ = '\0';
	if (strlen(f[1]) == 0 || strlen(f[1]) > KSK_MAX_NAME)
		return bad(p, "invalid tensor name '%s'", f[1]);
	strcpy(t.name, f[1]);
	vals = strchr(f[2], '\t');
	if (vals != NULL)
		*vals++ = '\0';
	dims = f[2];
	t.ndim = 0;
	for (d = strtok(dims, "x"); d != NULL; d = strtok(NULL, "x")) {
		long long x;

		if (t.ndim == KSK_MAX_DIMS)
			return bad(p, "tensor has more than %s dimensions", "4");
		if (num_i(p, d, &x, 0, KSK_MAX_CHUNK / 4) < 0)
			return -1;
		t.dim[t.ndim++] = (uint32_t)x;
		if (x != 0 && n > (KSK_MAX_CHUNK / 4) / (size_t)x)
			return bad(p, "tensor '%s' is too large", t.name);
		n *= (size_t)x;
	}
	if (t.ndim == 0)
		return bad(p, "tensor '%s' has no dimensions", t.name);
	if (n > p->tensor_cap) {
		float *nt = realloc(p->tensor, n * sizeof(float));

		if (nt == NULL)
			return bad(p, "out of memory%s", "");
		p->tensor = nt;
		p->tensor_cap = n;
	}
	for (i = 0; i < n; i++) {
		char *s = vals, *next;

		if (s == NULL)
			return bad(p, "tensor '%s' has too few values", t.name);
		next = strchr(s, '\t');
		if (next != NULL)
			*next++ = '\0';
		if (num_f(p, s, &p->tensor[i], "value") < 0)
			return -1;
		vals = next;
	}
	if (vals != NULL)
		return bad(p, "tensor '%s' has too many values", t.name);
	t.data = p->tensor;
	if (ksk_writer_put_tensor(p->w, &t) != KSK_OK)
		return bad(p, "%s", ksk_writer_errmsg(p->w));
	return 0;
}

int
main(int argc, char *argv[])
{
	static const struct option longopts[] = {
		TOOL_LONGOPT_FORCE, TOOL_LONGOPT_OUTPUT,
		{ "deflate", no_argument, NULL, 'z' },
		TOOL_LONGOPTS_END
	};
	const char *outpath = NULL;
	int c, force = 0, rc = 0;
	unsigned flags = 0;
	packer p;
	FILE *fp;
	char *line = NULL;
	size_t cap = 0;
	ssize_t len;

	tool_init(argc, argv);
	while ((c = getopt_long(argc, argv, "fo:zhV", longopts, NULL)) != -1) {
		switch (c) {
		case 'z': flags |= KSK_WRITE_DEFLATE; break;
		default: tool_std_option(c, &outpath, &force, usage); break;
		}
	}
	memset(&p, 0, sizeof(p));
	p.file = "-";
	if (tool_operand(argc, argv, &p.file) < 0)
		usage(stderr, EXIT_USAGE);
	fp = tool_fopen_in(p.file);
	if (fp == NULL)
		return EXIT_DATA;
	while (rc == 0 && (len = getline(&line, &cap, fp)) >= 0) {
		p.line++;
		if (len > 0 && line[len - 1] == '\n')
			line[--len] = '\0';
		if (len > 0 && line[len - 1] == '\r')
			line[--len] = '\0';
		if (strlen(line) != (size_t)len) {
			rc = bad(&p, "line contains a NUL byte%s", "");
			break;
		}
		if (line[0] == '#' && p.w == NULL)
			rc = header_line(&p, line);
		else if (line[0] == '#')
			rc = bad(&p, "header line after the first frame%s", "");
		else if (line[0] == '\0')
			rc = bad(&p, "empty line%s", "");
		else {
			if (p.w == NULL && (rc = start(&p, force, flags, outpath)) != 0)
				break;
			if (strncmp(line, "tensor\t", 7) == 0)
				rc = tensor_line(&p, line);
			else if (ksk_header_kind(p.h) == KSK_KIND_MODEL)
				rc = bad(&p, "a model stream holds tensor lines only%s", "");
			else
				rc = frame_line(&p, line);
		}
	}
	if (rc == 0 && ferror(fp)) {
		tool_syserror("%s", tool_name(p.file));
		rc = -1;
	}
	if (rc == 0 && p.w == NULL)
		rc = start(&p, force, flags, outpath);
	free(line);
	tool_fclose_in(fp);
	if (rc == 0)
		rc = tool_writer_finish(p.w, p.out);
	else if (p.w != NULL)
		tool_writer_discard(p.w, p.out);
	ksk_header_free(p.h);
	free(p.values);
	free(p.tensor);
	if (rc == -2)
		return EXIT_USAGE;
	return rc == 0 ? EXIT_SUCCESS : EXIT_DATA;
}
