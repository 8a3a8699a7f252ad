/* SPDX-License-Identifier: MIT */
/*
 * kimport.h - the parsers behind kimport(1).  Each parser reads a whole
 * input held in memory and fills a kimp_motion: one track per body, each
 * a list of 15-joint NiTE frames in millimetres.  Parsers never print and
 * never exit, so a libFuzzer harness can drive them: errors are left in
 * kimp_motion.err (line and message), warnings go to a callback.
 */
#ifndef KSKEL_KIMPORT_H
#define KSKEL_KIMPORT_H

#include <stddef.h>
#include <stdint.h>

#include "ksk.h"

enum {
	KIMP_BVH = 1,
	KIMP_NTU,
	KIMP_AZURE_JSON,
	KIMP_AZURE_CSV,
	KIMP_CSV,
	KIMP_NPY
};

#define KIMP_MAX_BODIES 1024

/* One frame of one body. */
typedef struct kimp_frame {
	int64_t src;            /* frame number in the source, from 0 */
	int64_t time_us;        /* time of the frame */
	float joint[KSK_NITE_JOINTS][3];
	float conf[KSK_NITE_JOINTS];
} kimp_frame;

/* The frames of one body, in source order, only where it was seen. */
typedef struct kimp_track {
	uint64_t id;            /* the source's body id */
	int64_t n, cap;
	kimp_frame *f;
} kimp_track;

/* Source joint names for the NiTE joints, set by --map / --joint. */
typedef struct kimp_map {
	char name[KSK_NITE_JOINTS][KSK_MAX_NAME + 1];   /* "" = built-in table */
} kimp_map;

typedef struct kimp_opts {
	double unit;            /* mm per source unit; 0 = the format's default or guess */
	double rate;            /* Hz for sources without times; 0 = default */
	double time_scale;      /* us per time-column unit; 0 = from the column name, else ms */
	char time_column[KSK_MAX_NAME + 1];   /* CSV: "" = guess, "-" = none */
	const char *columns;    /* CSV: comma-separated column names of a file
	                         * without a header line; NULL = the file's own */
	kimp_map map;
	int up_axis;            /* npy: 'y' (default) or 'z', the source's up axis */
	char member[256];       /* npz: the array to read; "" = the only one */
	int all_joints;         /* BVH: every joint of the source, not the NiTE 15 */
} kimp_opts;

#define KIMP_BVH_META 192

typedef struct kimp_motion {
	int format;             /* KIMP_* */
	int space;              /* KSK_SPACE_* */
	double rate;            /* Hz (0: unknown) */
	double unit;            /* mm per source unit actually used */
	int64_t nsrc;           /* frames in the source */
	int ntracks, cap;
	kimp_track *t;
	/* --all-joints (BVH, one track): the source's own joints, parents
	 * first, and their positions (mm), NJ per source frame, in ALL; the
	 * tracks' NiTE joints are then unused.  NJ is 0 otherwise. */
	int nj;
	char (*jname)[KSK_MAX_NAME + 1];
	int *jparent;
	float (*all)[3];
	/* and each one's place in the hierarchy, metadata bvh.joint.N of
	 * kimport(1): "JOINT x y z CHANNELS..." or "End x y z" (mm). */
	char (*jbvh)[KIMP_BVH_META];
	/* The error: line (0 if none applies) and message. */
	long err_line;
	char err[256];
	/* Warnings; may be NULL. */
	void (*warn)(void *arg, long line, const char *msg);
	void *warn_arg;
} kimp_motion;

void kimp_motion_init(kimp_motion *m);
void kimp_motion_free(kimp_motion *m);

/* Each returns 0, or -1 with m->err set.  DATA need not be NUL-terminated. */
int kimp_parse_bvh(kimp_motion *m, const char *data, size_t len, const kimp_opts *o);
int kimp_parse_ntu(kimp_motion *m, const char *data, size_t len, const kimp_opts *o);
int kimp_parse_azure_json(kimp_motion *m, const char *data, size_t len, const kimp_opts *o);
int kimp_parse_azure_csv(kimp_motion *m, const char *data, size_t len, const kimp_opts *o);
int kimp_parse_csv(kimp_motion *m, const char *data, size_t len, const kimp_opts *o);
/* A NumPy .npy array (frames, joints, 3), or one member of a .npz (kimport-npy.c). */
int kimp_parse_npy(kimp_motion *m, const char *data, size_t len, const kimp_opts *o);
/* The parser of FORMAT (KIMP_*), the one entry point (kimport-parse.c). */
int kimp_parse(kimp_motion *m, int format, const char *data, size_t len, const kimp_opts *o);

/* Helpers shared by the parsers (kimport-util.c). */
/* Sets the error; always returns -1. */
int kimp_fail(kimp_motion *m, long line, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
void kimp_warn(kimp_motion *m, long line, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
/* The track of body ID, created if new; NULL (error set) when out of memory. */
kimp_track *kimp_track_get(kimp_motion *m, uint64_t id);
/* A new frame at the end of T, zeroed; NULL (error set) when out of memory. */
kimp_frame *kimp_frame_add(kimp_motion *m, kimp_track *t);
/* Lower-case alphanumerics of S (at most N-1 bytes), everything up to the
 * last ':' dropped ("mixamorig:LeftArm" -> "leftarm"). */
void kimp_normalize(const char *s, size_t len, char *out, size_t n);
/* Index of the NiTE joint called NAME ("l_shoulder"), or -1. */
int kimp_nite_index(const char *name);
/* Strict number parse of [S, S+LEN); 0 or -1. */
int kimp_number(const char *s, size_t len, double *out);
/* The unit among CAND[] (mm per unit) that makes EXTENT closest to 1.7 m. */
double kimp_guess_unit(double extent, const double *cand, int n);

/* A line cursor over a buffer: any of CR, LF, CRLF ends a line. */
typedef struct kimp_lines {
	const char *p, *end;
	long line;              /* number of the line last returned, from 1 */
} kimp_lines;
void kimp_lines_init(kimp_lines *c, const char *data, size_t len);
/* Next line (without its terminator) in *S, *LEN; 0 at the end. */
int kimp_lines_next(kimp_lines *c, const char **s, size_t *len);

#endif
