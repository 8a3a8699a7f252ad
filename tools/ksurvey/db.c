/* SPDX-License-Identifier: MIT */
/*
 * db.c - ksurvey's SQLite database.  Write-ahead log and synchronous
 * commits: an answer the server has acknowledged is on disk and survives
 * the server being killed.  One row per (participant, position,
 * question) under a primary key, so an answer can never be stored twice.
 */
#include <config.h>

#include <errno.h>
#include <inttypes.h>
#include <stdlib.h>
#include <string.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <time.h>

#include "common.h"
#include "rng.h"
#include "ksurvey.h"

static const char schema[] =
    "CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);\n"
    "CREATE TABLE participant(id INTEGER PRIMARY KEY, token TEXT NOT NULL UNIQUE,\n"
    "  seed INTEGER NOT NULL, item_order TEXT NOT NULL, created TEXT NOT NULL);\n"
    "CREATE TABLE submission(participant INTEGER NOT NULL REFERENCES participant(id),\n"
    "  pos INTEGER NOT NULL, item TEXT NOT NULL, at TEXT NOT NULL,\n"
    "  PRIMARY KEY(participant, pos)) WITHOUT ROWID;\n"
    "CREATE TABLE answer(participant INTEGER NOT NULL, pos INTEGER NOT NULL,\n"
    "  question TEXT NOT NULL, value INTEGER, text TEXT,\n"
    "  PRIMARY KEY(participant, pos, question),\n"
    "  FOREIGN KEY(participant, pos) REFERENCES submission(participant, pos)) WITHOUT ROWID;\n";

static int
dberr(sqlite3 *db, const char *path)
{
	tool_error("%s: %s", path, sqlite3_errmsg(db));
	return -1;
}

static int
exec(sqlite3 *db, const char *path, const char *sql)
{
	char *msg = NULL;

	if (sqlite3_exec(db, sql, NULL, NULL, &msg) != SQLITE_OK) {
		tool_error("%s: %s", path, msg ? msg : sqlite3_errmsg(db));
		sqlite3_free(msg);
		return -1;
	}
	return 0;
}

sqlite3 *
ks_db_open(const char *path, int create)
{
	sqlite3 *db = NULL;
	struct stat st;
	int flags = SQLITE_OPEN_READWRITE | SQLITE_OPEN_NOMUTEX;

	if (create) {
		if (stat(path, &st) == 0) {
			tool_error("%s: already exists", path);
			return NULL;
		}
		flags |= SQLITE_OPEN_CREATE;
	} else if (stat(path, &st) != 0) {
		tool_syserror("%s", path);
		return NULL;
	}
	if (sqlite3_open_v2(path, &db, flags, NULL) != SQLITE_OK) {
		tool_error("%s: %s", path, db ? sqlite3_errmsg(db) : "out of memory");
		sqlite3_close(db);
		return NULL;
	}
	sqlite3_busy_timeout(db, 10000);
	sqlite3_extended_result_codes(db, 1);
	/* synchronous=FULL: each commit is fsync'ed before it returns. */
	if (exec(db, path, "PRAGMA journal_mode=WAL; PRAGMA synchronous=FULL; "
	    "PRAGMA foreign_keys=ON;") != 0 ||
	    (!create && exec(db, path, "SELECT value FROM meta WHERE key = 'study'") != 0)) {
		if (!create)
			tool_error("%s: not a ksurvey database", path);
		sqlite3_close(db);
		return NULL;
	}
	return db;
}

void
ks_db_close(sqlite3 *db)
{
	sqlite3_close(db);
}

int
ks_db_store_study(sqlite3 *db, const char *path, const ks_study *s)
{
	sqlite3_stmt *st;
	char *text = ks_study_format(s);
	int rc;

	if (text == NULL)
		return -1;
	if (exec(db, path, "BEGIN IMMEDIATE") != 0 || exec(db, path, schema) != 0) {
		free(text);
		return -1;
	}
	if (sqlite3_prepare_v2(db, "INSERT INTO meta VALUES ('study', ?), ('format', '1')",
	    -1, &st, NULL) != SQLITE_OK) {
		free(text);
		return dberr(db, path);
	}
	sqlite3_bind_text(st, 1, text, -1, SQLITE_TRANSIENT);
	rc = sqlite3_step(st);
	sqlite3_finalize(st);
	free(text);
	if (rc != SQLITE_DONE)
		return dberr(db, path);
	return exec(db, path, "COMMIT");
}

int
ks_db_load_study(sqlite3 *db, const char *path, ks_study *s)
{
	sqlite3_stmt *st;
	int rc = -1;

	if (sqlite3_prepare_v2(db, "SELECT value FROM meta WHERE key = 'study'", -1, &st,
	    NULL) != SQLITE_OK)
		return dberr(db, path);
	if (sqlite3_step(st) == SQLITE_ROW) {
		const char *t = (const char *)sqlite3_column_text(st, 0);

		rc = t != NULL ? ks_study_parse(s, t, path, NULL) : -1;
		if (rc == 0 && s->nitem == 0) {
			tool_error("%s: the study has no items", path);
			ks_study_free(s);
			rc = -1;
		}
	} else
		tool_error("%s: not a ksurvey database", path);
	sqlite3_finalize(st);
	return rc;
}

static void
now_text(char *out, size_t n)
{
	struct timespec ts;
	struct tm tm;

	clock_gettime(CLOCK_REALTIME, &ts);
	gmtime_r(&ts.tv_sec, &tm);
	if (strftime(out, n, "%Y-%m-%dT%H:%M:%S", &tm) == 0)
		out[0] = '\0';
	else
		snprintf(out + strlen(out), n - strlen(out), ".%03dZ", (int)(ts.tv_nsec / 1000000));
}

static int
random_bytes(void *p, size_t n)
{
	unsigned char *b = p;

	while (n > 0) {
		ssize_t got = getrandom(b, n, 0);

		if (got < 0) {
			if (errno == EINTR)
				continue;
			tool_syserror("getrandom");
			return -1;
		}
		b += got;
		n -= (size_t)got;
	}
	return 0;
}

int
ks_make_order(const ks_study *s, uint64_t seed, int *order)
{
	unsigned char *used = calloc((size_t)s->nitem, 1);
	rng_state r;
	int i, len = s->nitem, k;

	if (used == NULL)
		return -1;
	rng_seed(&r, seed);
	for (i = 0; i < s->nitem; i++)
		order[i] = i;
	for (i = s->nitem - 1; i > 0; i--) {
		int j = (int)rng_below(&r, (size_t)i + 1), t = order[i];

		order[i] = order[j];
		order[j] = t;
	}
	/* Attention checks: an item already shown comes again later, at
	 * least two positions after its first showing when there is room. */
	for (k = 0; k < s->repeat; k++) {
		int a, at, lo;

		do
			a = (int)rng_below(&r, (size_t)s->nitem);
		while (used[order[a]]);
		used[order[a]] = 1;
		if (a == len - 1 && a > 0) {
			/* The last item: move it one earlier to make room. */
			int t = order[a];

			order[a] = order[a - 1];
			order[a - 1] = t;
			a--;
		}
		lo = a + 2 <= len ? a + 2 : a + 1;
		at = lo + (int)rng_below(&r, (size_t)(len - lo + 1));
		memmove(order + at + 1, order + at, (size_t)(len - at) * sizeof *order);
		order[at] = order[a];
		len++;
	}
	free(used);
	return 0;
}

int
ks_db_invite(sqlite3 *db, const char *path, const ks_study *s, int n, int64_t *ids)
{
	sqlite3_stmt *st = NULL;
	int npos = s->nitem + s->repeat, i, j;
	int *order = malloc((size_t)npos * sizeof *order);
	char *text = malloc((size_t)npos * 7 + 1), when[32];

	if (order == NULL || text == NULL) {
		tool_syserror("out of memory");
		goto fail;
	}
	if (exec(db, path, "BEGIN IMMEDIATE") != 0)
		goto fail;
	if (sqlite3_prepare_v2(db, "INSERT INTO participant(token, seed, item_order, created) "
	    "VALUES (?, ?, ?, ?)", -1, &st, NULL) != SQLITE_OK) {
		dberr(db, path);
		goto rollback;
	}
	now_text(when, sizeof when);
	for (i = 0; i < n; i++) {
		unsigned char raw[16];
		char token[33];
		uint64_t seed;
		size_t off = 0;

		/* 128 bits from the kernel: a token cannot be guessed, and it
		 * is the participant's only credential. */
		if (random_bytes(raw, sizeof raw) != 0 || random_bytes(&seed, sizeof seed) != 0)
			goto rollback;
		for (j = 0; j < 16; j++)
			snprintf(token + 2 * j, 3, "%02x", raw[j]);
		/* SQLite integers are signed: keep the seed in 63 bits. */
		seed &= INT64_MAX;
		if (ks_make_order(s, seed, order) != 0) {
			tool_syserror("out of memory");
			goto rollback;
		}
		for (j = 0; j < npos; j++)
			off += (size_t)snprintf(text + off, 8, j ? ",%d" : "%d", order[j]);
		sqlite3_reset(st);
		sqlite3_bind_text(st, 1, token, -1, SQLITE_TRANSIENT);
		sqlite3_bind_int64(st, 2, (int64_t)seed);
		sqlite3_bind_text(st, 3, text, -1, SQLITE_TRANSIENT);
		sqlite3_bind_text(st, 4, when, -1, SQLITE_TRANSIENT);
		if (sqlite3_step(st) != SQLITE_DONE) {
			dberr(db, path);
			goto rollback;
		}
		ids[i] = sqlite3_last_insert_rowid(db);
	}
	sqlite3_finalize(st);
	st = NULL;
	if (exec(db, path, "COMMIT") != 0)
		goto rollback;
	free(order);
	free(text);
	return 0;
rollback:
	sqlite3_finalize(st);
	sqlite3_exec(db, "ROLLBACK", NULL, NULL, NULL);
fail:
	free(order);
	free(text);
	return -1;
}

static int
load_participant(sqlite3_stmt *st, const ks_study *s, ks_participant *p)
{
	const char *tok = (const char *)sqlite3_column_text(st, 1);
	const char *ord = (const char *)sqlite3_column_text(st, 3);
	int npos = s->nitem + s->repeat, i;

	memset(p, 0, sizeof *p);
	p->id = sqlite3_column_int64(st, 0);
	snprintf(p->token, sizeof p->token, "%s", tok ? tok : "");
	p->seed = (uint64_t)sqlite3_column_int64(st, 2);
	if ((p->order = malloc((size_t)npos * sizeof *p->order)) == NULL)
		return -1;
	for (i = 0; i < npos && ord != NULL && *ord != '\0'; i++) {
		char *end;
		long v = strtol(ord, &end, 10);

		if (end == ord || v < 0 || v >= s->nitem)
			break;
		p->order[i] = (int)v;
		ord = *end == ',' ? end + 1 : end;
	}
	if (i != npos) {
		free(p->order);
		p->order = NULL;
		return -1;
	}
	p->npos = npos;
	return 0;
}

static int
find_participant(sqlite3 *db, const char *sql, const char *token, int64_t id,
    const ks_study *s, ks_participant *p)
{
	sqlite3_stmt *st;
	int rc;

	if (sqlite3_prepare_v2(db, sql, -1, &st, NULL) != SQLITE_OK)
		return -1;
	if (token != NULL)
		sqlite3_bind_text(st, 1, token, -1, SQLITE_STATIC);
	else
		sqlite3_bind_int64(st, 1, id);
	rc = sqlite3_step(st);
	if (rc == SQLITE_ROW)
		rc = load_participant(st, s, p) == 0 ? 1 : -1;
	else
		rc = rc == SQLITE_DONE ? 0 : -1;
	sqlite3_finalize(st);
	return rc;
}

int
ks_db_participant(sqlite3 *db, const char *token, const ks_study *s, ks_participant *p)
{
	return find_participant(db, "SELECT id, token, seed, item_order FROM participant "
	    "WHERE token = ?", token, 0, s, p);
}

int
ks_db_participant_by_id(sqlite3 *db, int64_t id, const ks_study *s, ks_participant *p)
{
	return find_participant(db, "SELECT id, token, seed, item_order FROM participant "
	    "WHERE id = ?", NULL, id, s, p);
}

void
ks_participant_free(ks_participant *p)
{
	free(p->order);
	p->order = NULL;
}

int
ks_db_answered(sqlite3 *db, const ks_participant *p, unsigned char *answered)
{
	sqlite3_stmt *st;
	int rc;

	memset(answered, 0, (size_t)p->npos);
	if (sqlite3_prepare_v2(db, "SELECT pos FROM submission WHERE participant = ?", -1, &st,
	    NULL) != SQLITE_OK)
		return -1;
	sqlite3_bind_int64(st, 1, p->id);
	while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
		int pos = sqlite3_column_int(st, 0);

		if (pos >= 0 && pos < p->npos)
			answered[pos] = 1;
	}
	sqlite3_finalize(st);
	return rc == SQLITE_DONE ? 0 : -1;
}

/* The rows of A: one per scale and text question, one per check option
 * ("degrade.slows", 0 or 1), so that the table reads without the study. */
static int
row_name(const ks_study *s, int q, int o, char *out, size_t n)
{
	if (s->q[q].kind == KS_CHECK)
		return snprintf(out, n, "%s.%s", s->q[q].name, s->q[q].option[o].name);
	return snprintf(out, n, "%s", s->q[q].name);
}

int
ks_db_get_answer(sqlite3 *db, const ks_study *s, const ks_participant *p, int pos, ks_answer *a)
{
	sqlite3_stmt *st;
	int rc, rows = 0;

	memset(a, 0, sizeof *a);
	if (sqlite3_prepare_v2(db, "SELECT question, value, text FROM answer "
	    "WHERE participant = ? AND pos = ?", -1, &st, NULL) != SQLITE_OK)
		return -1;
	sqlite3_bind_int64(st, 1, p->id);
	sqlite3_bind_int(st, 2, pos);
	while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
		const char *name = (const char *)sqlite3_column_text(st, 0);
		const char *dot = name ? strchr(name, '.') : NULL;
		char qn[KS_MAX_NAME + 1];
		int q, o;

		rows++;
		if (name == NULL)
			continue;
		snprintf(qn, sizeof qn, "%.*s", dot ? (int)(dot - name) : (int)strlen(name), name);
		if ((q = ks_question_index(s, qn)) < 0)
			continue;
		switch (s->q[q].kind) {
		case KS_SCALE:
			a->value[q] = sqlite3_column_int(st, 1);
			break;
		case KS_CHECK:
			for (o = 0; dot != NULL && o < s->q[q].noption; o++)
				if (strcmp(s->q[q].option[o].name, dot + 1) == 0 &&
				    sqlite3_column_int(st, 1))
					a->value[q] |= 1 << o;
			break;
		case KS_TEXT:
			if (sqlite3_column_text(st, 2) != NULL && a->text[q] == NULL &&
			    (a->text[q] = strdup((const char *)sqlite3_column_text(st, 2))) == NULL)
				rc = SQLITE_NOMEM;
			break;
		}
		if (rc == SQLITE_NOMEM)
			break;
	}
	sqlite3_finalize(st);
	if (rc != SQLITE_DONE) {
		ks_answer_free(s, a);
		return -1;
	}
	if (rows == 0) {
		/* A submission with no rows cannot happen (every study has a
		 * question); an answer is its rows. */
		return 0;
	}
	return 1;
}

static int
same_answer(const ks_study *s, const ks_answer *x, const ks_answer *y)
{
	int q;

	for (q = 0; q < s->nq; q++) {
		if (s->q[q].kind == KS_TEXT) {
			const char *a = x->text[q] ? x->text[q] : "", *b = y->text[q] ? y->text[q] : "";

			if (strcmp(a, b) != 0)
				return 0;
		} else if (x->value[q] != y->value[q])
			return 0;
	}
	return 1;
}

int
ks_db_put_answer(sqlite3 *db, const ks_study *s, const ks_participant *p, int pos,
    const ks_answer *a)
{
	sqlite3_stmt *st = NULL;
	ks_answer old;
	char when[32], name[2 * KS_MAX_NAME + 2];
	int rc, q, o;

	/* IMMEDIATE: the check for an earlier answer and the insert are one
	 * unit, whatever other processes hold the database. */
	if (sqlite3_exec(db, "BEGIN IMMEDIATE", NULL, NULL, NULL) != SQLITE_OK)
		return -1;
	rc = ks_db_get_answer(db, s, p, pos, &old);
	if (rc != 0) {
		sqlite3_exec(db, "ROLLBACK", NULL, NULL, NULL);
		if (rc < 0)
			return -1;
		rc = same_answer(s, &old, a) ? 1 : 2;
		ks_answer_free(s, &old);
		return rc;
	}
	now_text(when, sizeof when);
	if (sqlite3_prepare_v2(db, "INSERT INTO submission VALUES (?, ?, ?, ?)", -1, &st,
	    NULL) != SQLITE_OK)
		goto fail;
	sqlite3_bind_int64(st, 1, p->id);
	sqlite3_bind_int(st, 2, pos);
	sqlite3_bind_text(st, 3, s->item[p->order[pos]].key, -1, SQLITE_STATIC);
	sqlite3_bind_text(st, 4, when, -1, SQLITE_STATIC);
	if (sqlite3_step(st) != SQLITE_DONE)
		goto fail;
	sqlite3_finalize(st);
	if (sqlite3_prepare_v2(db, "INSERT INTO answer VALUES (?, ?, ?, ?, ?)", -1, &st,
	    NULL) != SQLITE_OK)
		goto fail;
	for (q = 0; q < s->nq; q++) {
		int n = s->q[q].kind == KS_CHECK ? s->q[q].noption : 1;

		for (o = 0; o < n; o++) {
			row_name(s, q, o, name, sizeof name);
			sqlite3_reset(st);
			sqlite3_bind_int64(st, 1, p->id);
			sqlite3_bind_int(st, 2, pos);
			sqlite3_bind_text(st, 3, name, -1, SQLITE_TRANSIENT);
			switch (s->q[q].kind) {
			case KS_SCALE:
				sqlite3_bind_int(st, 4, a->value[q]);
				sqlite3_bind_null(st, 5);
				break;
			case KS_CHECK:
				sqlite3_bind_int(st, 4, (a->value[q] >> o) & 1);
				sqlite3_bind_null(st, 5);
				break;
			case KS_TEXT:
				sqlite3_bind_null(st, 4);
				sqlite3_bind_text(st, 5, a->text[q] ? a->text[q] : "", -1,
				    SQLITE_STATIC);
				break;
			}
			if (sqlite3_step(st) != SQLITE_DONE)
				goto fail;
		}
	}
	sqlite3_finalize(st);
	st = NULL;
	/* The reply goes out only after this returns: the answer is then
	 * in the log on disk. */
	if (sqlite3_exec(db, "COMMIT", NULL, NULL, NULL) != SQLITE_OK)
		goto fail;
	return 0;
fail:
	sqlite3_finalize(st);
	sqlite3_exec(db, "ROLLBACK", NULL, NULL, NULL);
	return -1;
}

static int
export_query(sqlite3 *db, const char *path, const char *sql, sqlite3_stmt **st)
{
	if (sqlite3_prepare_v2(db, sql, -1, st, NULL) != SQLITE_OK)
		return dberr(db, path);
	return 0;
}

/* Only the first showing of an item counts; the attention check's second
 * showing goes to the raters table. */
#define FIRST_SHOWING \
	" s.pos = (SELECT MIN(pos) FROM submission f WHERE f.participant = s.participant" \
	" AND f.item = s.item) "

int
ks_db_export_scores(sqlite3 *db, const char *path, const ks_study *s, FILE *fp)
{
	sqlite3_stmt *st;
	int rc;

	if (export_query(db, path, "SELECT s.item, a.question, a.participant, a.value "
	    "FROM submission s JOIN answer a ON a.participant = s.participant AND a.pos = s.pos "
	    "WHERE a.value IS NOT NULL AND" FIRST_SHOWING
	    "ORDER BY s.item, a.question, a.participant", &st) != 0)
		return -1;
	fprintf(fp, "# ksurvey export: one row per rating; check options are 0 or 1\n");
	fprintf(fp, "item\tquestion\trater\tscore\n");
	while ((rc = sqlite3_step(st)) == SQLITE_ROW)
		fprintf(fp, "%s\t%s\tr%" PRId64 "\t%d\n", sqlite3_column_text(st, 0),
		    sqlite3_column_text(st, 1), (int64_t)sqlite3_column_int64(st, 2),
		    sqlite3_column_int(st, 3));
	sqlite3_finalize(st);
	(void)s;
	return rc == SQLITE_DONE ? 0 : dberr(db, path);
}

/* A free text in one TSV field: backslash, tab, CR and LF escaped. */
static void
put_escaped(FILE *fp, const char *t)
{
	for (; *t != '\0'; t++)
		switch (*t) {
		case '\\': fputs("\\\\", fp); break;
		case '\t': fputs("\\t", fp); break;
		case '\n': fputs("\\n", fp); break;
		case '\r': fputs("\\r", fp); break;
		default: fputc(*t, fp);
		}
}

int
ks_db_export_comments(sqlite3 *db, const char *path, const ks_study *s, FILE *fp)
{
	sqlite3_stmt *st;
	int rc;

	if (export_query(db, path, "SELECT s.item, a.question, a.participant, s.pos, a.text "
	    "FROM submission s JOIN answer a ON a.participant = s.participant AND a.pos = s.pos "
	    "WHERE a.text IS NOT NULL AND a.text <> '' "
	    "ORDER BY s.item, a.question, a.participant, s.pos", &st) != 0)
		return -1;
	fprintf(fp, "# ksurvey comments: \\t \\n \\r \\\\ stand for tab, newline, return, backslash\n");
	fprintf(fp, "item\tquestion\trater\tposition\ttext\n");
	while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
		fprintf(fp, "%s\t%s\tr%" PRId64 "\t%d\t", sqlite3_column_text(st, 0),
		    sqlite3_column_text(st, 1), (int64_t)sqlite3_column_int64(st, 2),
		    sqlite3_column_int(st, 3) + 1);
		put_escaped(fp, (const char *)sqlite3_column_text(st, 4));
		fputc('\n', fp);
	}
	sqlite3_finalize(st);
	(void)s;
	return rc == SQLITE_DONE ? 0 : dberr(db, path);
}

int
ks_db_export_raters(sqlite3 *db, const char *path, const ks_study *s, FILE *fp)
{
	sqlite3_stmt *st;
	int rc;

	/* attention_mad: the mean absolute difference, over the scale
	 * questions of the repeated items, between a rater's two answers. */
	if (export_query(db, path, "SELECT p.id, p.seed, "
	    "(SELECT COUNT(*) FROM submission x WHERE x.participant = p.id), "
	    "(SELECT AVG(ABS(a1.value - a2.value)) FROM submission s1 "
	    "  JOIN submission s2 ON s2.participant = s1.participant AND s2.item = s1.item "
	    "   AND s2.pos > s1.pos "
	    "  JOIN answer a1 ON a1.participant = s1.participant AND a1.pos = s1.pos "
	    "  JOIN answer a2 ON a2.participant = s2.participant AND a2.pos = s2.pos "
	    "   AND a2.question = a1.question "
	    "  WHERE s1.participant = p.id AND instr(a1.question, '.') = 0 "
	    "   AND a1.value IS NOT NULL), "
	    "p.created FROM participant p ORDER BY p.id", &st) != 0)
		return -1;
	fprintf(fp, "# ksurvey raters: attention_mad is the mean absolute difference between"
	    " the two answers to the repeated item\n");
	fprintf(fp, "rater\tanswered\tpositions\tcomplete\tattention_mad\tseed\tinvited\n");
	while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
		int answered = sqlite3_column_int(st, 2), npos = s->nitem + s->repeat;

		fprintf(fp, "r%" PRId64 "\t%d\t%d\t%d\t", (int64_t)sqlite3_column_int64(st, 0),
		    answered, npos, answered == npos);
		if (sqlite3_column_type(st, 3) == SQLITE_NULL)
			fputs("-", fp);
		else
			fprintf(fp, "%.4g", sqlite3_column_double(st, 3));
		fprintf(fp, "\t%" PRIu64 "\t%s\n", (uint64_t)sqlite3_column_int64(st, 1),
		    sqlite3_column_text(st, 4));
	}
	sqlite3_finalize(st);
	return rc == SQLITE_DONE ? 0 : dberr(db, path);
}
