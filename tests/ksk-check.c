/* SPDX-License-Identifier: MIT */
/*
 * ksk-check - unit tests of libksk's API, printing TAP: header contracts,
 * out-of-range accessors, limits, the value bounds that the writer and the
 * reader both keep, sticky errors, tensors, deflate, truncation at every
 * byte, and the latency of a live pipe.
 */
#include <config.h>

#include <math.h>
#include <stddef.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "ksk.h"

static int n_test;

static void
check(int cond, const char *what)
{
	printf("%sok %d - %s\n", cond ? "" : "not ", ++n_test, what);
}

static int64_t
now_us(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

static ksk_header *
nite_header(void)
{
	ksk_header *h = ksk_header_new(KSK_KIND_SKELETON);

	ksk_header_set_nite_joints(h);
	ksk_header_set_rate(h, 30);
	ksk_header_set_views(h, 2);
	return h;
}

/* Writes N frames of H into a memory buffer; returns its length. */
static size_t
write_frames(const ksk_header *h, unsigned flags, int n, char *buf, size_t cap)
{
	FILE *fp = fmemopen(buf, cap, "wb");
	ksk_writer *w = ksk_writer_open(fp, h, flags);
	ksk_frame f;
	size_t len;
	int i, j;

	for (i = 0; i < n; i++) {
		ksk_frame_init(&f, h);
		f.index = i;
		f.host_us = i * 33333;
		for (j = 0; j < ksk_header_joints(h); j++)
			f.view[1].joint[j][2] = (float)(i * 100 + j) + 0.125f;
		ksk_writer_put(w, &f);
	}
	ksk_writer_close(w);
	len = (size_t)ftell(fp);
	fclose(fp);
	return len;
}

static void
test_header(void)
{
	ksk_header *h = nite_header(), *d;
	const char *bad[] = { "a", "a" };
	const char *cyc[] = { "a", "b" };
	int par[] = { -1, 0 }, loop[] = { 1, 0 };

	check(ksk_header_joints(h) == 15 && ksk_header_find_joint(h, "torso") == KSK_J_TORSO &&
	    ksk_header_joint_parent(h, KSK_J_L_FOOT) == KSK_J_L_KNEE &&
	    ksk_header_joint_parent(h, KSK_J_TORSO) == -1, "nite joint set and parents");
	check(ksk_header_set_joints(h, 2, bad, par) == KSK_E_USAGE, "duplicate joint name refused");
	check(ksk_header_set_joints(h, 2, cyc, loop) == KSK_E_USAGE, "joint cycle refused");
	check(ksk_header_set_views(h, KSK_MAX_VIEWS + 1) == KSK_E_LIMIT, "too many views refused");
	check(ksk_header_set_rate(h, NAN) == KSK_E_USAGE, "NaN rate refused");
	check(ksk_header_set_meta(h, "bad key", "x") == KSK_E_USAGE, "key with a space refused");
	ksk_header_add_history(h, "kfoo a");
	ksk_header_add_history(h, "kbar b");
	check(strcmp(ksk_header_get_meta(h, "history"), "kfoo a\nkbar b") == 0,
	    "history appends one line per call");
	check(ksk_header_add_history(h, "two\nlines") == KSK_E_USAGE, "history line with newline refused");
	d = ksk_header_dup(h);
	ksk_header_free(h);
	check(d != NULL && strcmp(ksk_header_get_meta(d, "history"), "kfoo a\nkbar b") == 0 &&
	    ksk_header_views(d) == 2, "dup is deep");
	ksk_header_set_meta(d, "history", NULL);
	check(ksk_header_get_meta(d, "history") == NULL, "meta removed by NULL");
	check(ksk_header_add_channel(d, "x", "mm") == 0 && ksk_header_add_channel(d, "x", "mm") == KSK_E_USAGE,
	    "channels unique");
	ksk_header_free(d);
}

/* What the accessors return for an index out of range, and what the
 * setters refuse without changing the header. */
static void
test_accessors(void)
{
	ksk_header *h = nite_header();
	const char *one[] = { "a" };
	int par[] = { 5 };

	check(ksk_header_new(0) == NULL && ksk_header_new(KSK_KIND_MODEL + 1) == NULL,
	    "no header of an unknown kind");
	check(ksk_header_joint_name(h, -1) == NULL && ksk_header_joint_name(h, 15) == NULL &&
	    strcmp(ksk_header_joint_name(h, 14), "r_foot") == 0,
	    "joint name out of range is NULL");
	check(ksk_header_joint_parent(h, -1) == -1 && ksk_header_joint_parent(h, 15) == -1 &&
	    ksk_header_joint_parent(h, KSK_J_HEAD) == KSK_J_NECK,
	    "joint parent out of range is -1");
	check(ksk_header_channel_name(h, 0) == NULL && ksk_header_channel_unit(h, -1) == NULL &&
	    ksk_header_find_channel(h, "x") == -1 && ksk_header_find_joint(h, "tail") == -1,
	    "channel out of range is NULL, unknown names -1");
	ksk_header_set_meta(h, "k", "v");
	check(ksk_header_meta_key(h, 1) == NULL && ksk_header_meta_value(h, -1) == NULL &&
	    strcmp(ksk_header_meta_value(h, 0), "v") == 0 && ksk_header_get_meta(h, "j") == NULL,
	    "metadata out of range is NULL");
	check(ksk_header_set_space(h, KSK_SPACE_ROOT + 1) == KSK_E_USAGE &&
	    ksk_header_set_fields(h, KSK_F_ALL + 1) == KSK_E_USAGE &&
	    ksk_header_set_views(h, 0) == KSK_E_LIMIT && ksk_header_set_rate(h, 2e6) == KSK_E_USAGE &&
	    ksk_header_space(h) == KSK_SPACE_CAMERA && ksk_header_fields(h) == KSK_F_ALL &&
	    ksk_header_views(h) == 2 && ksk_header_rate(h) == 30,
	    "refused settings leave the header as it was");
	check(ksk_header_set_joints(h, 1, one, par) == KSK_E_USAGE &&
	    ksk_header_set_joints(h, KSK_MAX_JOINTS + 1, NULL, NULL) == KSK_E_LIMIT &&
	    ksk_header_joints(h) == 15, "a refused joint set leaves the old one");
	check(ksk_header_set_meta(h, "k", NULL) == KSK_OK && ksk_header_set_meta(h, "k", NULL) == KSK_OK &&
	    ksk_header_meta_count(h) == 0, "removing an absent key is no error");
	ksk_header_free(h);
}

/* CRC-32 (IEEE, as zlib's crc32), bit by bit: the test's own. */
static uint32_t
crc32_of(const unsigned char *p, size_t n)
{
	uint32_t c = 0xffffffffu;
	int k;

	while (n--) {
		c ^= *p++;
		for (k = 0; k < 8; k++)
			c = c & 1 ? (c >> 1) ^ 0xedb88320u : c >> 1;
	}
	return ~c;
}

static void
put_le(unsigned char *p, uint64_t v, int bytes)
{
	int i;

	for (i = 0; i < bytes; i++)
		p[i] = (unsigned char)(v >> (8 * i));
}

/* The payload of the first chunk tagged TAG in BUF, or NULL. */
static unsigned char *
find_chunk(unsigned char *buf, size_t len, const char *tag)
{
	size_t i;

	for (i = 20; i + 8 <= len; i++)
		if (memcmp(buf + i, tag, 4) == 0)
			return buf + i + 8;
	return NULL;
}

/* Recomputes the CRC of the chunk whose payload is P (PLEN bytes). */
static void
fix_crc(unsigned char *p, size_t plen)
{
	put_le(p + plen, crc32_of(p - 8, plen + 8), 4);
}

/* One value out of its range: where it lies in ksk_frame and, by ksk(5)'s
 * layout, in the frame's bytes, and what both writer and reader say. */
struct bound_case {
	const char *what;
	size_t foff;            /* offsetof in ksk_frame */
	size_t boff;            /* byte in the encoded frame */
	char type;              /* 'f' f32, 'i' i32, 'b' i8, 'l' i64, 'v' the f32
	                           of a feature frame's first value */
	double fv;
	int64_t iv;
	const char *msg;
};

/* A skeleton header of one view, two joints 'a' and 'b', all fields: a
 * frame is index 0, segment 8, device_us 12, host_us 20, contacts 28 and
 * 29, phase 30, then the view: state 34, user 38, joints 42, conf 66,
 * avg_conf 74, floor 78, floor_conf 94 (98 bytes). */
static const struct bound_case skel_cases[] = {
	{ "a NaN joint", offsetof(ksk_frame, view[0].joint[1][0]), 54, 'f', NAN, 0,
	  "view 0 joint 'b' x is not finite" },
	{ "a joint beyond KSK_MAX_COORD", offsetof(ksk_frame, view[0].joint[0][1]), 46, 'f', -100001, 0,
	  "view 0 joint 'a' y is -100001, beyond +-100000 mm" },
	{ "a confidence over 1", offsetof(ksk_frame, view[0].conf[1]), 70, 'f', 1.5, 0,
	  "view 0 joint 'b' confidence is not in 0..1" },
	{ "a NaN confidence", offsetof(ksk_frame, view[0].conf[0]), 66, 'f', NAN, 0,
	  "view 0 joint 'a' confidence is not in 0..1" },
	{ "a negative average confidence", offsetof(ksk_frame, view[0].avg_conf), 74, 'f', -0.25, 0,
	  "view 0 average confidence is invalid" },
	{ "a floor normal component over 1.001", offsetof(ksk_frame, view[0].floor[1]), 82, 'f', 1.01, 0,
	  "view 0 floor plane is invalid" },
	{ "a floor distance beyond KSK_MAX_COORD", offsetof(ksk_frame, view[0].floor[3]), 90, 'f', 2e5, 0,
	  "view 0 floor plane is invalid" },
	{ "a floor confidence over 1", offsetof(ksk_frame, view[0].floor_conf), 94, 'f', 2, 0,
	  "view 0 floor confidence is invalid" },
	{ "an unknown tracking state", offsetof(ksk_frame, view[0].state), 34, 'i', 0, 4,
	  "view 0 tracking state is invalid" },
	{ "a contact label of 2", offsetof(ksk_frame, contact[1]), 29, 'b', 0, 2,
	  "right contact label is invalid" },
	{ "a contact label of -2", offsetof(ksk_frame, contact[0]), 28, 'b', 0, -2,
	  "left contact label is invalid" },
	{ "a phase of 2 pi", offsetof(ksk_frame, phase), 30, 'f', 6.2831855, 0,
	  "phase is invalid" },
	{ "a device time beyond KSK_MAX_TIME_US", offsetof(ksk_frame, device_us), 12, 'l', 0,
	  KSK_MAX_TIME_US + 1, "device time is invalid" },
	{ "a host time of INT64_MIN", offsetof(ksk_frame, host_us), 20, 'l', 0, INT64_MIN,
	  "host time is invalid" },
};

/* Writes C's value into frame F (the writer's side). */
static void
set_value(ksk_frame *f, const struct bound_case *c)
{
	char *p = (char *)f + c->foff;
	float fv = (float)c->fv;
	int32_t i32 = (int32_t)c->iv;
	int8_t i8 = (int8_t)c->iv;

	if (c->type == 'v')
		f->values[0] = fv;
	else if (c->type == 'f')
		memcpy(p, &fv, sizeof fv);
	else if (c->type == 'i')
		memcpy(p, &i32, sizeof i32);
	else if (c->type == 'b')
		memcpy(p, &i8, sizeof i8);
	else
		memcpy(p, &c->iv, sizeof c->iv);
}

/* Writes C's value into the encoded frame at P (the reader's side). */
static void
patch_value(unsigned char *p, const struct bound_case *c)
{
	float fv = (float)c->fv;
	uint32_t u;

	if (c->type == 'f' || c->type == 'v') {
		memcpy(&u, &fv, 4);
		put_le(p + c->boff, u, 4);
	} else if (c->type == 'i') {
		put_le(p + c->boff, (uint32_t)c->iv, 4);
	} else if (c->type == 'b') {
		p[c->boff] = (unsigned char)(int8_t)c->iv;
	} else {
		put_le(p + c->boff, (uint64_t)c->iv, 8);
	}
}

/* Puts frame F or else tensor T of header H to a writer on /dev/null:
 * returns the writer's code, its message in MSG. */
static int
put_one(const ksk_header *h, const ksk_frame *f, const ksk_tensor *t, char *msg,
    size_t n)
{
	FILE *fp = fopen("/dev/null", "wb");
	ksk_writer *w = ksk_writer_open(fp, h, 0);
	int rc = f != NULL ? ksk_writer_put(w, f) : ksk_writer_put_tensor(w, t);

	snprintf(msg, n, "%s", ksk_writer_errmsg(w));
	ksk_writer_abort(w);
	fclose(fp);
	return rc;
}

/* A stream of header H holding frame F or else tensor T, in BUF; returns
 * its length. */
static size_t
stream_of(const ksk_header *h, const ksk_frame *f, const ksk_tensor *t,
    unsigned char *buf, size_t cap)
{
	FILE *fp = fmemopen(buf, cap, "wb");
	ksk_writer *w = ksk_writer_open(fp, h, 0);
	size_t len;

	if (f != NULL)
		ksk_writer_put(w, f);
	else
		ksk_writer_put_tensor(w, t);
	ksk_writer_close(w);
	len = (size_t)ftell(fp);
	fclose(fp);
	return len;
}

/* Reads the first item of the stream in BUF and checks, as test WHAT,
 * that the writer refused it (WRC, WMSG) as KSK_E_USAGE, the reader
 * refuses it as KSK_E_CORRUPT, and both said WANT. */
static void
check_refused(const unsigned char *buf, size_t len, int wrc, const char *wmsg,
    const char *want, const char *what)
{
	FILE *fp = fmemopen((void *)buf, len, "rb");
	ksk_reader *r = ksk_reader_open(fp);
	ksk_frame f;
	ksk_tensor t;
	char name[160];
	int rrc;

	if (ksk_header_kind(ksk_reader_header(r)) == KSK_KIND_MODEL)
		rrc = ksk_reader_next_tensor(r, &t);
	else
		rrc = ksk_reader_next(r, &f);
	snprintf(name, sizeof name, "%s: the writer refuses it, the reader too, both saying so",
	    what);
	check(wrc == KSK_E_USAGE && rrc == KSK_E_CORRUPT && strcmp(wmsg, want) == 0 &&
	    strcmp(ksk_reader_errmsg(r), want) == 0, name);
	if (strcmp(wmsg, want) != 0 || strcmp(ksk_reader_errmsg(r), want) != 0)
		printf("# writer %d '%s', reader %d '%s'\n", wrc, wmsg, rrc, ksk_reader_errmsg(r));
	ksk_reader_close(r);
	fclose(fp);
}

/* Case C of header H, whose encoded frames are FSIZE bytes: the writer
 * refuses a frame with the value, and a stream carrying it is refused. */
static void
check_bound(const ksk_header *h, const struct bound_case *c, size_t fsize)
{
	static unsigned char buf[1 << 14];
	char wmsg[256];
	ksk_frame f;
	unsigned char *pl;
	size_t len;
	int wrc;
	float vals[1] = { 0.5f };

	ksk_frame_init(&f, h);
	f.values = vals;
	f.nvalues = ksk_header_kind(h) == KSK_KIND_FEATURE ? 1 : 0;
	len = stream_of(h, &f, NULL, buf, sizeof buf);
	set_value(&f, c);
	wrc = put_one(h, &f, NULL, wmsg, sizeof wmsg);
	pl = find_chunk(buf, len, "kfrm");
	if (pl != NULL) {
		patch_value(pl + 4, c);
		fix_crc(pl, 4 + fsize);
	}
	check_refused(buf, len, wrc, wmsg, c->msg, c->what);
}

/* A feature frame is index 0, segment 8, time 12, values 20. */
static const struct bound_case feat_cases[] = {
	{ "a NaN feature value", 0, 20, 'v', NAN, 0,
	  "channel 'x' is not finite" },
	{ "a feature value beyond KSK_MAX_FEATURE", 0, 20, 'v', -2e6, 0,
	  "channel 'x' is -2e+06, beyond +-1e+06" },
	{ "a feature time beyond KSK_MAX_TIME_US", offsetof(ksk_frame, device_us), 12, 'l', 0,
	  INT64_MAX, "time is invalid" },
};

static void
test_bounds(void)
{
	static const char *names[] = { "a", "b" };
	static const int parents[] = { -1, 0 };
	ksk_header *h = ksk_header_new(KSK_KIND_SKELETON);
	size_t i;

	ksk_header_set_joints(h, 2, names, parents);
	for (i = 0; i < sizeof skel_cases / sizeof skel_cases[0]; i++)
		check_bound(h, &skel_cases[i], 98);
	ksk_header_free(h);
	h = ksk_header_new(KSK_KIND_FEATURE);
	ksk_header_add_channel(h, "x", "1");
	for (i = 0; i < sizeof feat_cases / sizeof feat_cases[0]; i++)
		check_bound(h, &feat_cases[i], 24);
	ksk_header_free(h);
}

static void
test_roundtrip(void)
{
	static char a[1 << 20], b[1 << 20];
	ksk_header *h = nite_header();
	size_t la = write_frames(h, 0, 300, a, sizeof(a));
	size_t lb = write_frames(h, KSK_WRITE_DEFLATE, 300, b, sizeof(b));
	FILE *fa = fmemopen(a, la, "rb"), *fb = fmemopen(b, lb, "rb");
	ksk_reader *ra = ksk_reader_open(fa), *rb = ksk_reader_open(fb);
	ksk_frame x, y;
	int same = 1, n = 0, rc1, rc2;

	while ((rc1 = ksk_reader_next(ra, &x)) == 1 && (rc2 = ksk_reader_next(rb, &y)) == 1) {
		same &= x.index == y.index && x.view[1].joint[14][2] == y.view[1].joint[14][2] &&
		    x.view[1].joint[14][2] == (float)(n * 100 + 14) + 0.125f;
		n++;
	}
	check(same && n == 300 && rc1 == 0 && ksk_reader_next(rb, &y) == 0,
	    "300 frames read back, plain and deflated alike");
	check(lb < la / 4, "deflate shrinks a repetitive stream");
	check(ksk_reader_next(ra, &x) == 0, "end of stream stays 0");
	ksk_reader_close(ra);
	ksk_reader_close(rb);
	fclose(fa);
	fclose(fb);
	ksk_header_free(h);
}

/* Every prefix of a valid stream is reported as truncated, none crashes,
 * and the frame count at the error never exceeds the frames present. */
static void
test_truncation(void)
{
	static char a[1 << 16];
	ksk_header *h = nite_header();
	size_t la = write_frames(h, 0, 5, a, sizeof(a)), cut;
	int all_trunc = 1, counts_ok = 1;
	int64_t last = 0;

	for (cut = 0; cut < la; cut++) {
		FILE *fp = fmemopen(a, cut ? cut : 1, "rb");
		ksk_reader *r;
		ksk_frame f;
		int rc = 0;

		if (cut == 0)
			fgetc(fp);
		r = ksk_reader_open(fp);
		if (ksk_reader_error(r) == KSK_OK)
			while ((rc = ksk_reader_next(r, &f)) == 1)
				;
		if (ksk_reader_error(r) != KSK_E_TRUNCATED)
			all_trunc = 0;
		if (ksk_reader_frame(r) < last || ksk_reader_frame(r) > 5)
			counts_ok = 0;
		last = ksk_reader_frame(r);
		ksk_reader_close(r);
		fclose(fp);
	}
	check(all_trunc, "every proper prefix is reported as truncated");
	check(counts_ok, "frames before the error never decrease with the cut");
	ksk_header_free(h);
}

static void
test_sticky(void)
{
	static char a[1 << 16];
	ksk_header *h = nite_header();
	size_t la = write_frames(h, 0, 2, a, sizeof(a));
	FILE *fp;
	ksk_reader *r;
	ksk_frame f;

	a[la - 20] ^= 1;        /* inside the last frame chunk */
	fp = fmemopen(a, la, "rb");
	r = ksk_reader_open(fp);
	while (ksk_reader_next(r, &f) == 1)
		;
	check(ksk_reader_error(r) == KSK_E_CORRUPT && ksk_reader_next(r, &f) == KSK_E_CORRUPT &&
	    strstr(ksk_reader_errmsg(r), "CRC") != NULL, "CRC error is sticky and named");
	check(strcmp(ksk_strerror(KSK_E_TRUNCATED), "truncated stream") == 0 &&
	    strcmp(ksk_strerror(42), "unknown error") == 0, "strerror");
	ksk_reader_close(r);
	fclose(fp);
	ksk_header_free(h);
}

static void
test_writer_checks(void)
{
	ksk_header *h = nite_header();
	FILE *fp = fopen("/dev/null", "wb");
	ksk_writer *w = ksk_writer_open(fp, h, 0);
	ksk_frame f;

	ksk_frame_init(&f, h);
	f.view[0].joint[3][1] = INFINITY;
	check(ksk_writer_put(w, &f) == KSK_E_USAGE &&
	    strstr(ksk_writer_errmsg(w), "'r_shoulder' y is not finite") != NULL,
	    "writer refuses a non-finite joint, naming it");
	check(ksk_writer_close(w) == KSK_E_USAGE, "close reports the sticky error");
	w = ksk_writer_open(fp, h, 0);
	ksk_frame_init(&f, h);
	f.nviews = 1;
	check(ksk_writer_put(w, &f) == KSK_E_USAGE, "writer refuses a wrong number of views");
	ksk_writer_abort(w);
	fclose(fp);
	fp = fopen("/dev/full", "wb");
	if (fp != NULL) {
		w = ksk_writer_open(fp, h, 0);
		check(ksk_writer_error(w) == KSK_E_IO &&
		    strcmp(ksk_writer_errmsg(w), "write error: No space left on device") == 0,
		    "a full disk is an i/o error, 'write error' with strerror's text");
		ksk_writer_abort(w);
		fclose(fp);
	} else {
		check(1, "# SKIP no /dev/full");
	}
	ksk_header_free(h);
}

static void
test_tensors(void)
{
	static char a[1 << 16];
	ksk_header *h = ksk_header_new(KSK_KIND_MODEL);
	float data[6] = { 1, -2, 3.5f, 1e-30f, 0, 7 };
	ksk_tensor t = { "w", 2, { 2, 3, 0, 0 }, data }, u;
	FILE *fp = fmemopen(a, sizeof(a), "wb");
	ksk_writer *w = ksk_writer_open(fp, h, 0);
	ksk_reader *r;
	size_t len;
	ksk_frame f;

	ksk_writer_put_tensor(w, &t);
	check(ksk_writer_put(w, &f) == KSK_E_USAGE, "no frames in a model stream");
	ksk_writer_abort(w);
	fclose(fp);
	fp = fmemopen(a, sizeof(a), "wb");
	w = ksk_writer_open(fp, h, 0);
	ksk_writer_put_tensor(w, &t);
	ksk_writer_close(w);
	len = (size_t)ftell(fp);
	fclose(fp);
	fp = fmemopen(a, len, "rb");
	r = ksk_reader_open(fp);
	check(ksk_reader_next(r, &f) == KSK_E_USAGE && ksk_reader_error(r) == KSK_OK,
	    "frames asked of a model: a usage error that does not stick");
	check(ksk_reader_next_tensor(r, &u) == 1 && strcmp(u.name, "w") == 0 && u.ndim == 2 &&
	    u.dim[1] == 3 && memcmp(u.data, data, sizeof(data)) == 0, "tensor read back exactly");
	check(ksk_reader_next_tensor(r, &u) == 0, "then the end");
	ksk_reader_close(r);
	fclose(fp);
	ksk_header_free(h);
}

/* A tensor with a non-finite element or a bad name: the writer refuses
 * it, a stream carrying it is refused, and both say the same. */
static void
test_tensor_bounds(void)
{
	static unsigned char a[1 << 12];
	ksk_header *h = ksk_header_new(KSK_KIND_MODEL);
	float data[6] = { 1, 2, 3, 4, 5, 6 }, bad[6] = { 1, NAN, 3, 4, 5, 6 };
	ksk_tensor good = { "w", 2, { 2, 3, 0, 0 }, data };
	ksk_tensor t = { "w", 2, { 2, 3, 0, 0 }, bad }, n = { "a b", 1, { 6, 0, 0, 0 }, data };
	const char *want[2] = { "tensor 'w' element 1 is not finite", "tensor name contains byte 0x20" };
	const char *what[2] = { "a NaN tensor element", "a tensor name with a space" };
	char wmsg[256];
	float nanf = NAN;
	uint32_t nan_bits;
	int k, wrc;

	memcpy(&nan_bits, &nanf, 4);
	for (k = 0; k < 2; k++) {
		size_t len = stream_of(h, NULL, &good, a, sizeof a);
		/* payload: name "w" as str8 (2), ndim (1), dims (8), data (24) */
		unsigned char *pl = find_chunk(a, len, "ktns");

		wrc = put_one(h, NULL, k == 0 ? &t : &n, wmsg, sizeof wmsg);
		if (pl != NULL) {
			if (k == 0)
				put_le(pl + 11 + 4, nan_bits, 4);
			else
				pl[1] = ' ';
			fix_crc(pl, 35);
		}
		check_refused(a, len, wrc, wmsg, want[k], what[k]);
	}
	ksk_header_free(h);
}

/* A writer producing a frame every 50 ms through a pipe: the reader sees
 * each within 0.2 s, although the writer buffers frames into chunks. */
static void
test_live_pipe(void)
{
	int fds[2];
	pid_t pid;
	ksk_header *h = nite_header();
	int64_t worst = 0;
	int n = 0;

	if (pipe(fds) != 0) {
		check(0, "pipe");
		return;
	}
	pid = fork();
	if (pid == 0) {
		FILE *fp = fdopen(fds[1], "wb");
		ksk_writer *w;
		ksk_frame f;
		int i;

		close(fds[0]);
		w = ksk_writer_open(fp, h, 0);
		for (i = 0; i < 8; i++) {
			ksk_frame_init(&f, h);
			f.index = i;
			f.host_us = now_us();
			ksk_writer_put(w, &f);
			usleep(50000);
		}
		ksk_writer_close(w);
		fclose(fp);
		_exit(0);
	} else {
		FILE *fp = fdopen(fds[0], "rb");
		ksk_reader *r;
		ksk_frame f;

		close(fds[1]);
		r = ksk_reader_open(fp);
		while (ksk_reader_next(r, &f) == 1) {
			int64_t lag = now_us() - f.host_us;

			if (lag > worst)
				worst = lag;
			n++;
		}
		ksk_reader_close(r);
		fclose(fp);
		waitpid(pid, NULL, 0);
	}
	printf("# worst latency %lld us over %d frames\n", (long long)worst, n);
	check(n == 8 && worst < 200000, "live pipe: every frame seen within 0.2 s");
	ksk_header_free(h);
}

int
main(void)
{
	printf("1..55\n");
	test_header();
	test_accessors();
	test_bounds();
	test_roundtrip();
	test_truncation();
	test_sticky();
	test_writer_checks();
	test_tensors();
	test_tensor_bounds();
	test_live_pipe();
	check(strcmp(ksk_version(), KSK_VERSION_STRING) == 0, "ksk_version");
	return 0;
}
