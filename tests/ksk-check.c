/* SPDX-License-Identifier: MIT */
/*
 * ksk-check - unit tests of libksk's API, printing TAP: header contracts,
 * limits, sticky errors, tensors, deflate, truncation at every byte, and
 * the latency of a live pipe.
 */
#include <config.h>

#include <math.h>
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
		check(ksk_writer_error(w) == KSK_E_IO || ksk_writer_close(w) == KSK_E_IO,
		    "a full disk is an i/o error");
		if (ksk_writer_error(w) == KSK_E_IO)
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
	check(ksk_reader_next_tensor(r, &u) == 1 && strcmp(u.name, "w") == 0 && u.ndim == 2 &&
	    u.dim[1] == 3 && memcmp(u.data, data, sizeof(data)) == 0, "tensor read back exactly");
	check(ksk_reader_next_tensor(r, &u) == 0, "then the end");
	ksk_reader_close(r);
	fclose(fp);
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
	printf("1..27\n");
	test_header();
	test_roundtrip();
	test_truncation();
	test_sticky();
	test_writer_checks();
	test_tensors();
	test_live_pipe();
	check(strcmp(ksk_version(), KSK_VERSION_STRING) == 0, "ksk_version");
	return 0;
}
