/* SPDX-License-Identifier: MIT */
/*
 * kimport-csv.c - delimited text with a header naming joint columns:
 * Kinect v1/v2 and OpenNI exports, kexport's CSV and TSV, and the Azure
 * Kinect body-tracking CSV (32 joints, confidence columns, +Y down).
 */
#include <config.h>

#include <ctype.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "kimport.h"

#define MAX_COLUMNS 4096

/* Column stems for each NiTE joint (normalized). */
static const char *const csv_alias[KSK_NITE_JOINTS][6] = {
	[KSK_J_HEAD] = { "head", NULL },
	[KSK_J_NECK] = { "neck", "shouldercenter", "spineshoulder", NULL },
	[KSK_J_L_SHOULDER] = { "lshoulder", "leftshoulder", "shoulderleft", "shoulderl", NULL },
	[KSK_J_R_SHOULDER] = { "rshoulder", "rightshoulder", "shoulderright", "shoulderr", NULL },
	[KSK_J_L_ELBOW] = { "lelbow", "leftelbow", "elbowleft", "elbowl", NULL },
	[KSK_J_R_ELBOW] = { "relbow", "rightelbow", "elbowright", "elbowr", NULL },
	[KSK_J_L_HAND] = { "lhand", "lefthand", "handleft", "handl", NULL },
	[KSK_J_R_HAND] = { "rhand", "righthand", "handright", "handr", NULL },
	[KSK_J_TORSO] = { "torso", "spine", "spinemid", NULL },
	[KSK_J_L_HIP] = { "lhip", "lefthip", "hipleft", "hipl", NULL },
	[KSK_J_R_HIP] = { "rhip", "righthip", "hipright", "hipr", NULL },
	[KSK_J_L_KNEE] = { "lknee", "leftknee", "kneeleft", "kneel", NULL },
	[KSK_J_R_KNEE] = { "rknee", "rightknee", "kneeright", "kneer", NULL },
	[KSK_J_L_FOOT] = { "lfoot", "leftfoot", "footleft", "footl", NULL },
	[KSK_J_R_FOOT] = { "rfoot", "rightfoot", "footright", "footr", NULL },
};

/* Azure Kinect Body Tracking joint names (reference/sensors.md). */
static const char *const azure_alias[KSK_NITE_JOINTS][2] = {
	[KSK_J_HEAD] = { "head" }, [KSK_J_NECK] = { "neck" },
	[KSK_J_L_SHOULDER] = { "shoulderleft" }, [KSK_J_R_SHOULDER] = { "shoulderright" },
	[KSK_J_L_ELBOW] = { "elbowleft" }, [KSK_J_R_ELBOW] = { "elbowright" },
	[KSK_J_L_HAND] = { "handleft" }, [KSK_J_R_HAND] = { "handright" },
	[KSK_J_TORSO] = { "spinenavel" },
	[KSK_J_L_HIP] = { "hipleft" }, [KSK_J_R_HIP] = { "hipright" },
	[KSK_J_L_KNEE] = { "kneeleft" }, [KSK_J_R_KNEE] = { "kneeright" },
	[KSK_J_L_FOOT] = { "footleft" }, [KSK_J_R_FOOT] = { "footright" },
};

typedef struct row {
	int n;
	const char *s[MAX_COLUMNS];
	size_t len[MAX_COLUMNS];
} row;

static void
split(const char *s, size_t len, char delim, row *r)
{
	const char *end = s + len, *b = s;

	r->n = 0;
	for (;;) {
		const char *q = b;

		while (q < end && *q != delim)
			q++;
		if (r->n < MAX_COLUMNS) {
			const char *fs = b, *fe = q;

			while (fs < fe && (*fs == ' ' || *fs == '\t') && delim != '\t')
				fs++;
			while (fe > fs && (fe[-1] == ' ' || fe[-1] == '\t') && delim != '\t')
				fe--;
			if (fe - fs >= 2 && *fs == '"' && fe[-1] == '"')
				fs++, fe--;
			r->s[r->n] = fs;
			r->len[r->n] = (size_t)(fe - fs);
		}
		r->n++;
		if (q >= end)
			return;
		b = q + 1;
	}
}

static int
blank(const char *s, size_t len)
{
	for (; len > 0; s++, len--)
		if (!isspace((unsigned char)*s))
			return 0;
	return 1;
}

/* Splits a normalized column name into a stem and what it holds:
 * 0..2 an axis, 3 a confidence, -1 neither. */
static int
column_kind(const char *norm, char *stem, size_t n)
{
	static const char *const suffix[] = { "confidence", "conf", "x", "y", "z", "c" };
	static const int kind[] = { 3, 3, 0, 1, 2, 3 };
	size_t len = strlen(norm), sl;
	int i;

	for (i = 0; i < 6; i++) {
		sl = strlen(suffix[i]);
		if (len > sl && strcmp(norm + len - sl, suffix[i]) == 0 && len - sl < n) {
			memcpy(stem, norm, len - sl);
			stem[len - sl] = '\0';
			return kind[i];
		}
	}
	return -1;
}

/* Where each value is: the columns of the NiTE joints' x, y, z and
 * confidence, of the time and of the body id (-1: none). */
typedef struct layout {
	int col[KSK_NITE_JOINTS][4], tcol, bcol, ncol;
	int prefix;             /* --columns: rows may have more fields, ignored */
	double tscale;          /* us per time unit */
	char delim;
} layout;

/* The delimiter the line [S, S+N) uses most: tab, semicolon or comma. */
static char
guess_delim(const char *s, size_t n)
{
	size_t semi = 0, comma = 0, tab = 0, q;

	for (q = 0; q < n; q++) {
		semi += s[q] == ';';
		comma += s[q] == ',';
		tab += s[q] == '\t';
	}
	return tab >= semi && tab >= comma && tab > 0 ? '\t' : semi > comma ? ';' : ',';
}

/* Whether every field of R is a number: a data line, not a header. */
static int
all_numbers(const row *r)
{
	double v;
	int k;

	for (k = 0; k < r->n; k++)
		if (kimp_number(r->s[k], r->len[k], &v) < 0)
			return 0;
	return r->n > 1;
}

/* Whether the column stem STEM names NiTE joint J: its --joint/--map
 * name if it has one, else one of the built-in names. */
static int
stem_is(const char *stem, int j, const kimp_opts *o, int azure)
{
	int a;

	if (o != NULL && o->map.name[j][0] != '\0') {
		char want[KSK_MAX_NAME + 1];

		kimp_normalize(o->map.name[j], strlen(o->map.name[j]), want, sizeof want);
		return strcmp(want, stem) == 0;
	}
	if (azure)
		return strcmp(azure_alias[j][0], stem) == 0;
	for (a = 0; csv_alias[j][a] != NULL; a++)
		if (strcmp(csv_alias[j][a], stem) == 0)
			return 1;
	return 0;
}

/* The time unit from --time-unit, else from the time column's name. */
static double
time_scale(const row *hdr, int tcol, const kimp_opts *o, int azure)
{
	char norm[KSK_MAX_NAME + 1];
	size_t l;

	if (o != NULL && o->time_scale > 0)
		return o->time_scale;
	if (tcol < 0)
		return 1000;
	kimp_normalize(hdr->s[tcol], hdr->len[tcol], norm, sizeof norm);
	l = strlen(norm);
	if (azure || (l > 2 && strcmp(norm + l - 2, "us") == 0))
		return 1;
	if (l > 2 && strcmp(norm + l - 2, "ms") == 0)
		return 1000;
	if (strcmp(norm, "times") == 0 || strcmp(norm, "t") == 0)
		return 1e6;
	return 1000;
}

/* The layout from the header row HDR (on line LINE); 0 or -1. */
static int
map_columns(kimp_motion *m, const row *hdr, long line, const kimp_opts *o, int azure, layout *L)
{
	static const char *const time_names[] = { "timestamp", "time", "timeus", "timestampus",
		"timems", "timestampms", "times", "t", NULL };
	static const char *const body_names[] = { "bodyidx", "bodyid", "body", "userid", "user", NULL };
	int i, k, j;

	L->tcol = L->bcol = -1;
	L->ncol = hdr->n;
	for (i = 0; i < KSK_NITE_JOINTS; i++)
		for (k = 0; k < 4; k++)
			L->col[i][k] = -1;
	for (k = 0; k < L->ncol; k++) {
		char norm[KSK_MAX_NAME + 1], stem[KSK_MAX_NAME + 1];
		int kind;

		kimp_normalize(hdr->s[k], hdr->len[k], norm, sizeof norm);
		if (o != NULL && o->time_column[0] != '\0') {
			char want[KSK_MAX_NAME + 1];

			kimp_normalize(o->time_column, strlen(o->time_column), want, sizeof want);
			if (L->tcol < 0 && strcmp(want, norm) == 0 && want[0] != '\0')
				L->tcol = k;
		} else {
			for (j = 0; time_names[j] != NULL; j++)
				if (L->tcol < 0 && strcmp(norm, time_names[j]) == 0)
					L->tcol = k;
		}
		for (j = 0; body_names[j] != NULL; j++)
			if (L->bcol < 0 && strcmp(norm, body_names[j]) == 0)
				L->bcol = k;
		if ((kind = column_kind(norm, stem, sizeof stem)) < 0)
			continue;
		for (j = 0; j < KSK_NITE_JOINTS; j++)
			if (L->col[j][kind] < 0 && stem_is(stem, j, o, azure))
				L->col[j][kind] = k;
	}
	if ((o == NULL || o->columns == NULL) && all_numbers(hdr))
		return kimp_fail(m, line, "the first line holds numbers, not column names; "
		    "name the columns with --columns");
	for (i = 0; i < KSK_NITE_JOINTS; i++)
		for (k = 0; k < 3; k++)
			if (L->col[i][k] < 0)
				return kimp_fail(m, line, "no column for %s.%c; use --joint %s=NAME",
				    ksk_nite_joint_name(i), "xyz"[k], ksk_nite_joint_name(i));
	L->tscale = time_scale(hdr, L->tcol, o, azure);
	if (o != NULL && o->time_column[0] == '-')
		L->tcol = -1;
	return 0;
}

/* The unit among m, cm and mm that makes row R's figure closest to 1.7 m. */
static double
row_unit(const row *r, const layout *L)
{
	static const double units[] = { 1000, 10, 1 };
	double lo[3], hi[3], ext = 0, v;
	int i, k;

	for (k = 0; k < 3; k++) {
		lo[k] = HUGE_VAL;
		hi[k] = -HUGE_VAL;
	}
	for (i = 0; i < KSK_NITE_JOINTS; i++)
		for (k = 0; k < 3; k++)
			if (kimp_number(r->s[L->col[i][k]], r->len[L->col[i][k]], &v) == 0) {
				lo[k] = fmin(lo[k], v);
				hi[k] = fmax(hi[k], v);
			}
	for (k = 0; k < 3; k++)
		if (hi[k] >= lo[k])
			ext = fmax(ext, hi[k] - lo[k]);
	return kimp_guess_unit(ext, units, 3);
}

/* The joints and confidences of data row R into FR; 0 or -1. */
static int
read_joints(kimp_motion *m, const row *r, long line, const layout *L, double unit,
    int azure, kimp_frame *fr)
{
	double v;
	int i, k;

	for (i = 0; i < KSK_NITE_JOINTS; i++) {
		for (k = 0; k < 3; k++) {
			int cc = L->col[i][k];

			if (kimp_number(r->s[cc], r->len[cc], &v) < 0 || !(fabs(v * unit) < 1e9))
				return kimp_fail(m, line, "%s.%c is not a number", ksk_nite_joint_name(i), "xyz"[k]);
			if (azure && k < 2)
				v = -v;
			fr->joint[i][k] = (float)(v * unit);
		}
		fr->conf[i] = 1;
		if (L->col[i][3] >= 0) {
			int cc = L->col[i][3];

			if (kimp_number(r->s[cc], r->len[cc], &v) < 0 || v < 0)
				return kimp_fail(m, line, "%s confidence is not a number", ksk_nite_joint_name(i));
			/* Azure: NONE 0, LOW 1, MEDIUM 2 (the highest the SDK
			 * reports), HIGH 3; elsewhere a 0..1 value. */
			fr->conf[i] = azure ? (float)(fmin(v, 2) / 2) : (float)fmin(v, 1);
		}
	}
	return 0;
}

/* Data row R (source row NROW, on line LINE) as a frame; 0 or -1. */
static int
read_row(kimp_motion *m, const row *r, long line, int64_t nrow, const layout *L,
    double unit, int azure)
{
	uint64_t id = 0;
	kimp_frame *fr;
	kimp_track *t;
	double v;

	if (L->prefix ? r->n < L->ncol : r->n != L->ncol)
		return kimp_fail(m, line, "%d fields, expected %d", r->n, L->ncol);
	if (L->bcol >= 0) {
		if (kimp_number(r->s[L->bcol], r->len[L->bcol], &v) < 0 || v < 0 || v > 1e15 ||
		    v != floor(v))
			return kimp_fail(m, line, "body id is not a whole number");
		id = (uint64_t)v;
	}
	if ((t = kimp_track_get(m, id)) == NULL || (fr = kimp_frame_add(m, t)) == NULL)
		return -1;
	fr->src = nrow;
	if (L->tcol >= 0) {
		if (kimp_number(r->s[L->tcol], r->len[L->tcol], &v) < 0 ||
		    !(fabs(v * L->tscale) < 9e18))
			return kimp_fail(m, line, "time is not a number");
		fr->time_us = llround(v * L->tscale);
	} else {
		fr->time_us = llround(nrow * 1e6 / m->rate);
	}
	return read_joints(m, r, line, L, unit, azure, fr);
}

static int
parse(kimp_motion *m, const char *data, size_t len, const kimp_opts *o, int azure)
{
	double unit = 0;
	row *r = NULL;
	const char *s;
	size_t n;
	kimp_lines c;
	layout L;
	int64_t nrow = 0;
	long hline;
	int rc = -1;

	memset(&L, 0, sizeof L);
	m->space = KSK_SPACE_CAMERA;
	kimp_lines_init(&c, data, len);
	if (o != NULL && o->columns != NULL) {
		/* The header from --columns; the data's delimiter from its
		 * first line. */
		kimp_lines peek = c;

		do {
			if (!kimp_lines_next(&peek, &s, &n))
				return kimp_fail(m, peek.line + 1, "no data line");
		} while (blank(s, n));
		L.delim = guess_delim(s, n);
		s = o->columns;
		n = strlen(s);
		hline = 0;
	} else {
		do {
			if (!kimp_lines_next(&c, &s, &n))
				return kimp_fail(m, c.line + 1, "no header line");
		} while (blank(s, n));
		L.delim = guess_delim(s, n);
		hline = c.line;
	}
	if ((r = malloc(sizeof *r)) == NULL)
		return kimp_fail(m, 0, "out of memory");
	split(s, n, o != NULL && o->columns != NULL ? ',' : L.delim, r);
	if (r->n > MAX_COLUMNS) {
		kimp_fail(m, hline, "more than %d columns", MAX_COLUMNS);
		goto out;
	}
	if (map_columns(m, r, hline, o, azure, &L) < 0)
		goto out;
	L.prefix = o != NULL && o->columns != NULL;
	if (azure)
		unit = 1;
	if (o != NULL && o->unit > 0)
		unit = o->unit;
	m->rate = o != NULL && o->rate > 0 ? o->rate : L.tcol >= 0 ? 0 : 30;
	while (kimp_lines_next(&c, &s, &n)) {
		if (blank(s, n))
			continue;
		split(s, n, L.delim, r);
		if (unit <= 0 && (L.prefix ? r->n >= L.ncol : r->n == L.ncol))
			unit = row_unit(r, &L);
		if (read_row(m, r, c.line, nrow, &L, unit, azure) < 0)
			goto out;
		nrow++;
	}
	m->unit = unit > 0 ? unit : 1;
	m->nsrc = nrow;
	rc = 0;
out:
	free(r);
	return rc;
}

int
kimp_parse_csv(kimp_motion *m, const char *data, size_t len, const kimp_opts *o)
{
	return parse(m, data, len, o, 0);
}

int
kimp_parse_azure_csv(kimp_motion *m, const char *data, size_t len, const kimp_opts *o)
{
	return parse(m, data, len, o, 1);
}
