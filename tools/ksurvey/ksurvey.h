/* SPDX-License-Identifier: MIT */
/*
 * ksurvey.h - the questionnaire server: what its parts share.
 *
 *  study.c   the study file (questions, scale, items) and the thesis'
 *            questionnaire as the default template
 *  db.c      the SQLite database: the study, participants, answers
 *  web.c     forms in, escaped HTML out (no I/O: testable on its own)
 *  serve.c   the HTTP server (libmicrohttpd)
 *  ksurvey.c the command line: init, invite, serve, export, template
 */
#ifndef KSKEL_KSURVEY_H
#define KSKEL_KSURVEY_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include <sqlite3.h>

#define KS_MAX_QUESTIONS 32
#define KS_MAX_OPTIONS 16
#define KS_MAX_ITEMS 10000
#define KS_MAX_NAME 32		/* question and option names */
#define KS_MAX_KEY 128		/* item keys */
#define KS_MAX_TEXT 1000	/* question, anchor and title texts */
#define KS_MAX_COMMENT 4000	/* bytes of one free-text answer */
#define KS_MAX_BODY 16384	/* bytes of one form submission */
#define KS_MAX_STUDY (1L << 20)	/* bytes of a study file */
#define KS_MAX_SCALE 100	/* points of one scale */

enum ks_kind { KS_SCALE, KS_CHECK, KS_TEXT };

typedef struct ks_option {
	char name[KS_MAX_NAME + 1];
	char *text;
} ks_option;

typedef struct ks_anchor {
	int value;
	char *text;
} ks_anchor;

typedef struct ks_question {
	enum ks_kind kind;
	char name[KS_MAX_NAME + 1];
	char *text;
	int lo, hi;			/* KS_SCALE */
	ks_anchor anchor[KS_MAX_SCALE + 1];
	int nanchor;
	ks_option option[KS_MAX_OPTIONS];	/* KS_CHECK */
	int noption;
} ks_question;

typedef struct ks_item {
	char key[KS_MAX_KEY + 1];
	char *media;		/* absolute path, or NULL */
} ks_item;

typedef struct ks_study {
	char *title, *intro;
	ks_question q[KS_MAX_QUESTIONS];
	int nq;
	ks_item *item;
	int nitem;
	int repeat;		/* attention-check items per participant */
} ks_study;

/* ---- study.c ---- */
/* The thesis' questionnaire (chapter 10), as a study file. */
extern const char ks_thesis_template[];
/*
 * Parses the study TEXT read from NAME (for messages).  Relative media
 * paths are taken from directory DIR (NULL: as they are, unchecked:
 * the database's copy holds absolute paths).  A study without questions
 * gets the thesis' questions.  0, or -1 after a message.
 */
int ks_study_parse(ks_study *s, const char *text, const char *name, const char *dir);
void ks_study_free(ks_study *s);
/* The study in the study-file syntax, media paths absolute (malloc'd). */
char *ks_study_format(const ks_study *s);
int ks_question_index(const ks_study *s, const char *name);

/* ---- db.c ---- */
typedef struct ks_participant {
	int64_t id;
	char token[33];
	uint64_t seed;
	int *order;		/* item indexes, one per position */
	int npos;
} ks_participant;

/* An answer to one position: VALUE per question (scales: the point;
 * checks: a bit per option; text: unused) and TEXT for text questions. */
typedef struct ks_answer {
	int value[KS_MAX_QUESTIONS];
	char *text[KS_MAX_QUESTIONS];
} ks_answer;

/* Opens (CREATE: creates, failing when it exists) the database at PATH
 * in WAL mode with synchronous commits.  NULL after a message. */
sqlite3 *ks_db_open(const char *path, int create);
void ks_db_close(sqlite3 *db);
int ks_db_store_study(sqlite3 *db, const char *path, const ks_study *s);
int ks_db_load_study(sqlite3 *db, const char *path, ks_study *s);
/* Creates N participants with fresh tokens and orders; their ids go to
 * IDS (N of them).  0 or -1 after a message. */
int ks_db_invite(sqlite3 *db, const char *path, const ks_study *s, int n, int64_t *ids);
/* Looks up a participant by token: 1 found, 0 not, -1 error. */
int ks_db_participant(sqlite3 *db, const char *token, const ks_study *s, ks_participant *p);
int ks_db_participant_by_id(sqlite3 *db, int64_t id, const ks_study *s, ks_participant *p);
void ks_participant_free(ks_participant *p);
/* Which positions P has answered: ANSWERED[pos] = 1.  0 or -1. */
int ks_db_answered(sqlite3 *db, const ks_participant *p, unsigned char *answered);
/* The stored answer of P at POS: 1 and A filled (free with
 * ks_answer_free), 0 none, -1 error. */
int ks_db_get_answer(sqlite3 *db, const ks_study *s, const ks_participant *p, int pos, ks_answer *a);
/* Stores A at POS in one committed transaction: 0 stored, 1 the same
 * answer was there already, 2 a different one was (nothing changed),
 * -1 error. */
int ks_db_put_answer(sqlite3 *db, const ks_study *s, const ks_participant *p, int pos,
    const ks_answer *a);
/* The export tables, written to FP: per-rater scores (kcorr's long
 * form), the comments, and one row per rater with its attention check. */
int ks_db_export_scores(sqlite3 *db, const char *path, const ks_study *s, FILE *fp);
int ks_db_export_comments(sqlite3 *db, const char *path, const ks_study *s, FILE *fp);
int ks_db_export_raters(sqlite3 *db, const char *path, const ks_study *s, FILE *fp);
/* Fills ORDER (s->nitem + s->repeat positions) from SEED: a shuffle of
 * the items with REPEAT of them shown again at random later positions. */
int ks_make_order(const ks_study *s, uint64_t seed, int *order);

/* ---- web.c ---- */
typedef struct ks_buf {
	char *p;
	size_t len, cap;
	int failed;		/* an allocation failed */
} ks_buf;

void ks_buf_add(ks_buf *b, const char *s, size_t n);
void ks_buf_puts(ks_buf *b, const char *s);
void ks_buf_printf(ks_buf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* S with & < > " ' as character references. */
void ks_buf_html(ks_buf *b, const char *s);
void ks_buf_free(ks_buf *b);
/*
 * Parses the urlencoded form BODY (LEN bytes) into A for study S.
 * 0, or -1 with a message for the participant in ERR (size N).
 */
int ks_form_parse(const ks_study *s, const char *body, size_t len, ks_answer *a,
    char *err, size_t n);
void ks_answer_free(const ks_study *s, ks_answer *a);
/* Nonzero when the N bytes at S are valid UTF-8 without NUL or other
 * control characters than tab, CR and LF. */
int ks_utf8_ok(const char *s, size_t n);
/* The pages. */
void ks_page_item(ks_buf *b, const ks_study *s, const ks_participant *p, int pos,
    const ks_answer *done);
void ks_page_done(ks_buf *b, const ks_study *s, const ks_participant *p, int answered);
void ks_page_error(ks_buf *b, int status, const char *msg);
extern const char ks_stylesheet[];

/* ---- serve.c ---- */
struct ks_serve_opts {
	const char *listen;	/* ADDR:PORT */
	const char *port_file;	/* written once listening */
	int threads;
};
int ks_serve(sqlite3 *db, const char *path, const ks_study *s, const struct ks_serve_opts *o);

#endif
