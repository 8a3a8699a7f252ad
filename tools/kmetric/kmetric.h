/* SPDX-License-Identifier: MIT */
/* kmetric.h - what the parts of kmetric share */
#ifndef KSKEL_KMETRIC_H
#define KSKEL_KMETRIC_H

#include <stdint.h>
#include <stdio.h>

#include "ksk.h"
#include "common.h"
#include "metrics.h"

#define KM_MAX_REFS 64
#define KM_MAX_WINDOWS 32
#define KM_MAX_RATES 8
#define KM_MAX_RULES 256
/* Frames kept in memory per stream (about 19 hours at 30 fps). */
#define KM_MAX_FRAMES (1L << 21)
/* Floats of feature values kept in memory per stream. */
#define KM_MAX_VALUES (1L << 26)
#define KM_MAX_COLS 64
/* Values printed smaller than this in magnitude are printed as 0. */
#define KM_ZERO 1e-8

/* Channel weights: GLOB=W rules, the last matching one wins, 1 when none
 * does.  A model's weights are rules of one channel name each (EXACT). */
typedef struct km_rule {
	char *glob;
	double w;
	int exact;
} km_rule;

typedef struct km_weights {
	km_rule *rule;
	int n, cap;
} km_weights;

/* Adds the rule "GLOB=W" of TEXT (leading and trailing blanks ignored).
 * Returns 0, or -1 when it is not of that form (no message when FILE is
 * NULL; otherwise "FILE: line LINE: ..." is reported). */
int km_weights_rule(km_weights *ws, const char *text, const char *file, long line);
/* Rules from a file, one per line; blank lines and '#' comments skipped. */
int km_weights_from_file(km_weights *ws, const char *path);
/* Rules from a model's 'loss.weights' tensor, one per channel of the
 * model (a model without it is an error). */
int km_weights_from_model(km_weights *ws, const char *path);
double km_weight_of(const km_weights *ws, const char *channel);
void km_weights_free(km_weights *ws);

typedef struct km_opts {
	const char *truth, *output, *name, *bones, *curve;
	const char *refs[KM_MAX_REFS];
	int nrefs;
	int lng;
	double rate;
	double windows[KM_MAX_WINDOWS];
	int nwindows;
	double foot_rates[KM_MAX_RATES];
	int nfoot_rates;
	double match_window;
	long start_frames;
	double deadlock, chaos, cover_mse;
	int scan;               /* --scan: no tree, a scan of every pose */
	double contact_height;  /* mm, NaN: contacts from the labels */
	const char *contact_model;      /* --contact-model (kmetric-contact.c) */
	km_weights weights;
	/* --recovery (kmetric-recovery.c) */
	const char *recovery;
	double push_at, pre, hold, band, band_mm2;
} km_opts;

/*
 * A skeleton stream held in memory: view 0 of every frame, NJ joints.
 */
typedef struct km_take {
	const char *path;
	int nj;
	double rate;
	int space;
	unsigned fields;
	met_skel skel;
	long n, cap;
	float *pose;            /* n x nj x 3 */
	int8_t (*contact)[2];
	uint32_t *segment;
	int64_t *index;
	unsigned char *tracked;
} km_take;

/* Reads a whole skeleton stream: from the open input IN (which stays the
 * caller's), or from PATH.  Returns 0, or -1 after a message. */
int km_take_read(km_take *t, tool_in *in);
int km_take_load(km_take *t, const char *path);
void km_take_free(km_take *t);
static inline const float (*km_pose(const km_take *t, long k))[3]
{
	return (const float (*)[3])(t->pose + (size_t)k * t->nj * 3);
}
/* Nonzero when A and B have the same joint set (joints, bones, roles). */
int km_same_joints(const km_take *a, const km_take *b);
/* The rate to use for a stream: its header's, or OPT when it has none.
 * -1 after a message when neither is known. */
double km_rate(const char *path, double header_rate, double opt);
/* "5" for 5 Hz, "29.97" for 29.97 Hz: the rate as it appears in column
 * names. */
void km_rate_name(char *buf, size_t size, double hz);

/*
 * The output table: one header line of column names, then rows.  The
 * first column is the row key.
 */
typedef struct km_table {
	FILE *fp;
	int ncols;              /* columns of the header printed, 0 before */
	char hcol[KM_MAX_COLS][48];     /* the header's columns */
	char col[KM_MAX_COLS][48];      /* the row's */
	double val[KM_MAX_COLS];
	int n;                  /* columns of the row being built */
	char key[256];
	const char *first;      /* input whose row fixed the columns */
} km_table;

/*
 * A text output that appears whole or not at all: a named file through
 * tool_out (temporary file + rename), standard output through a memory
 * buffer written out on commit.
 */
typedef struct km_sink {
	tool_out *o;
	FILE *mem;
	char *buf;
	size_t len;
} km_sink;

/* The stream to print to, or NULL after a message (*REFUSED set when the
 * output was refused rather than failed). */
FILE *km_sink_open(km_sink *s, const char *path, int *refused);
/* 0, or -1 after a message; S is closed either way. */
int km_sink_commit(km_sink *s);
void km_sink_discard(km_sink *s);

void km_row_begin(km_table *tb, const char *key);
void km_row_add(km_table *tb, const char *name, double v);
/* Prints the row (and the header line before the first).  Returns 0, or
 * -1 after a message when the columns differ from the first row's. */
int km_row_end(km_table *tb, const char *input);

/*
 * Recovery from a push at O->push_at seconds (one row of the --recovery
 * table, with its header line first when *HEADER is 0): BMEW and SMOOTH
 * are the rollout's windowed body matching error (window W frames,
 * indexed by its first frame) and energy of the last second over the
 * reference's, N frames at RATE.  0, or -1 after a message naming PATH.
 */
int km_recovery_rows(FILE *fp, int *header, const km_opts *o, const char *key,
    const char *path, const double *bmew, const double *smooth, long n, int W,
    double rate);

/* With O->contact_model, replaces T's foot contacts with the classifier's
 * (kmetric-contact.c).  0, or -1 after a message. */
int km_contact_apply(const km_opts *o, km_take *t);

int km_direct(km_opts *o, int argc, char **argv);
int km_long(km_opts *o, int argc, char **argv);

#endif
