/* SPDX-License-Identifier: MIT */
/* blas.c - GEMM through the configured CBLAS, and the OpenBLAS kernel check */
#include <config.h>

#include <pthread.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <time.h>
#include <unistd.h>

#include "blas.h"
#include "common.h"

#ifdef HAVE_CBLAS
#include <cblas.h>
#endif

#ifdef HAVE_OPENBLAS
extern char *openblas_get_corename(void);
extern void openblas_set_num_threads(int);
#endif

/*
 * Threads.  The engine owns them: OpenBLAS runs single-threaded, and a
 * product of at least BLAS_SPLIT_WORK multiply-adds is split by columns (or
 * rows) between the caller and the helper threads of blas_parallel(),
 * which the engine's own loops (Adam) share.  OpenBLAS' own threads would
 * spin between products and fight those loops, and other load, for the
 * cores.  Smaller products do not repay a hand-off and run on the caller
 * alone; nets made only of such products split the batch instead (the
 * shards of nn.h), one blas_parallel() per pass.
 */
#define BLAS_MAX_THREADS 16

static int threads_max = 1;
/* Nonzero on a thread running a part of blas_parallel()'s work, which
 * then runs any blas_parallel() of its own inline: the pool is busy. */
static __thread int in_part;

typedef struct pool_job {
	void (*fn)(void *arg, int part, int nparts);
	void *arg;
	int nparts;
} pool_job;

static struct {
	pthread_mutex_t mu;
	pthread_cond_t go, done;
	pthread_t tid[BLAS_MAX_THREADS];
	int started;		/* helper threads running */
	unsigned gen;		/* job generation */
	unsigned pending;	/* helpers still working on it */
	pool_job job;
} pool = { PTHREAD_MUTEX_INITIALIZER, PTHREAD_COND_INITIALIZER,
    PTHREAD_COND_INITIALIZER, { 0 }, 0, 0, 0, { NULL, NULL, 0 } };

/*
 * A training step hands work to the pool a few times per batch, with
 * microseconds in between; sleeping on the condition variable each time
 * costs a wake-up through the kernel (tens of microseconds, 5% of a batch
 * at 128 units).  So a waiter first spins this long on the lock-free
 * value it waits for, then sleeps.
 */
#define SPIN_NS 50000

static void
relax(void)
{
#if defined(__x86_64__) || defined(__i386__)
	__builtin_ia32_pause();
#endif
}

/* Spins until *P differs from V (equals V if EQUAL) or SPIN_NS pass;
 * nonzero if it did. */
static int
spin_for(const unsigned *p, unsigned v, int equal)
{
	struct timespec t0, t;
	int i;

	clock_gettime(CLOCK_MONOTONIC, &t0);
	for (;;) {
		for (i = 0; i < 64; i++) {
			if ((__atomic_load_n(p, __ATOMIC_ACQUIRE) == v) == equal)
				return 1;
			relax();
		}
		clock_gettime(CLOCK_MONOTONIC, &t);
		if ((t.tv_sec - t0.tv_sec) * 1000000000L + t.tv_nsec - t0.tv_nsec >
		    SPIN_NS)
			return 0;
	}
}

static void *
pool_main(void *arg)
{
	int part = (int)(intptr_t)arg;
	unsigned seen = 0;

	for (;;) {
		pool_job job;
		spin_for(&pool.gen, seen, 0);
		pthread_mutex_lock(&pool.mu);
		while (pool.gen == seen)
			pthread_cond_wait(&pool.go, &pool.mu);
		seen = pool.gen;
		job = pool.job;
		pthread_mutex_unlock(&pool.mu);
		in_part = 1;
		if (part < job.nparts)
			job.fn(job.arg, part, job.nparts);
		in_part = 0;
		pthread_mutex_lock(&pool.mu);
		if (__atomic_sub_fetch(&pool.pending, 1, __ATOMIC_RELEASE) == 0)
			pthread_cond_signal(&pool.done);
		pthread_mutex_unlock(&pool.mu);
	}
	return NULL;
}

int
blas_threads(void)
{
	return threads_max;
}

void
blas_parallel(void (*fn)(void *arg, int part, int nparts), void *arg,
    int nparts)
{
	if (nparts > threads_max)
		nparts = threads_max;
	if (in_part) {
		fn(arg, 0, 1);
		return;
	}
	pthread_mutex_lock(&pool.mu);
	while (pool.started < nparts - 1) {
		if (pthread_create(&pool.tid[pool.started], NULL, pool_main,
		    (void *)(intptr_t)(pool.started + 1)) != 0)
			break;
		pthread_detach(pool.tid[pool.started]);
		pool.started++;
	}
	if (nparts > pool.started + 1)
		nparts = pool.started + 1;
	if (nparts <= 1) {
		pthread_mutex_unlock(&pool.mu);
		fn(arg, 0, 1);
		return;
	}
	pool.job.fn = fn;
	pool.job.arg = arg;
	pool.job.nparts = nparts;
	__atomic_store_n(&pool.pending, (unsigned)pool.started, __ATOMIC_RELAXED);
	__atomic_add_fetch(&pool.gen, 1, __ATOMIC_RELEASE);
	pthread_cond_broadcast(&pool.go);
	pthread_mutex_unlock(&pool.mu);
	in_part = 1;
	fn(arg, 0, nparts);
	in_part = 0;
	spin_for(&pool.pending, 0, 1);
	pthread_mutex_lock(&pool.mu);
	while (pool.pending > 0)
		pthread_cond_wait(&pool.done, &pool.mu);
	pthread_mutex_unlock(&pool.mu);
}

#ifdef HAVE_CBLAS
struct split {
	int dbl, ta, tb, m, n, k, lda, ldb, ldc;
	double alpha, beta;
	const void *a, *b;
	void *c;
};

static void one_sgemm(int ta, int tb, int m, int n, int k, float alpha,
    const float *a, int lda, const float *b, int ldb, float beta, float *c,
    int ldc);
static void one_dgemm(int ta, int tb, int m, int n, int k, double alpha,
    const double *a, int lda, const double *b, int ldb, double beta,
    double *c, int ldc);

/*
 * A product big enough to share is cut into blocks of columns (or of rows
 * when C is narrow) whose bounds depend on its shape alone, never on the
 * threads: each block is one single-threaded BLAS call, and the threads
 * only decide who makes which call.  With one thread, or from inside a
 * part, the same calls run one after the other.  So every element of C is
 * computed by the same kernel code over the same operands in the same
 * order, whatever the thread count and whatever kernels the BLAS picks:
 * OpenBLAS' Haswell and Zen kernels take other paths for the last few
 * columns of a call than for the others, so cutting one call in two at a
 * thread-dependent place changed bits there (issue 15), where these
 * blocks cannot.  Blocks are at least SPLIT_BLOCK_MIN wide, a multiple of
 * 16, and a power of two in number up to SPLIT_BLOCKS_MAX, so that 1, 2,
 * 4 or 8 threads share them evenly; repacking the other operand once per
 * block costs a few percent on one thread (bench/README).
 */
#define SPLIT_BLOCK_MIN 256
#define SPLIT_BLOCKS_MAX 8

/* The number of blocks a dimension of LEN is cut into (1 to 8). */
static int
split_blocks(int len)
{
	int nb = 1;

	while (nb < SPLIT_BLOCKS_MAX && len / (2 * nb) >= SPLIT_BLOCK_MIN)
		nb *= 2;
	return nb;
}

/* Block BLK of NB of a dimension of LEN: [*LO, *HI). */
static void
split_bounds(int len, int blk, int nb, int *lo, int *hi)
{
	int step = (len / nb + 15) & ~15;

	*lo = blk * step;
	*hi = blk == nb - 1 ? len : *lo + step;
	if (*lo > len)
		*lo = len;
	if (*hi > len)
		*hi = len;
}

/* Whether C is cut by columns (else by rows): columns unless rows give
 * more blocks. */
static int
split_by_cols(const struct split *s)
{
	return split_blocks(s->n) >= split_blocks(s->m);
}

static void
split_block(const struct split *s, int blk, int nb)
{
	int by_cols = split_by_cols(s), lo, hi;
	size_t es = s->dbl ? sizeof(double) : sizeof(float);
	const char *a = s->a, *b = s->b;
	char *c = s->c;

	split_bounds(by_cols ? s->n : s->m, blk, nb, &lo, &hi);
	if (lo >= hi)
		return;
	if (by_cols) {
		b += (size_t)lo * (s->tb ? (size_t)s->ldb : 1) * es;
		c += (size_t)lo * es;
	} else {
		a += (size_t)lo * (s->ta ? 1 : (size_t)s->lda) * es;
		c += (size_t)lo * s->ldc * es;
	}
	if (s->dbl)
		one_dgemm(s->ta, s->tb, by_cols ? s->m : hi - lo,
		    by_cols ? hi - lo : s->n, s->k, s->alpha, (const double *)a,
		    s->lda, (const double *)b, s->ldb, s->beta, (double *)c, s->ldc);
	else
		one_sgemm(s->ta, s->tb, by_cols ? s->m : hi - lo,
		    by_cols ? hi - lo : s->n, s->k, (float)s->alpha, (const float *)a,
		    s->lda, (const float *)b, s->ldb, (float)s->beta, (float *)c, s->ldc);
}

/* Part PART of NPARTS: blocks PART, PART + NPARTS, ... */
static void
split_run(void *arg, int part, int nparts)
{
	const struct split *s = arg;
	int nb = split_blocks(split_by_cols(s) ? s->n : s->m), blk;

	for (blk = part; blk < nb; blk += nparts)
		split_block(s, blk, nb);
}

/* Whether the product is cut into blocks: by its shape alone. */
static int
split_gemm(int dbl, int ta, int tb, int m, int n, int k, double alpha,
    const void *a, int lda, const void *b, int ldb, double beta, void *c,
    int ldc)
{
	struct split s;
	int nb;

	if ((double)m * n * k < BLAS_SPLIT_WORK)
		return 0;
	s.dbl = dbl;
	s.ta = ta;
	s.tb = tb;
	s.m = m;
	s.n = n;
	s.k = k;
	s.lda = lda;
	s.ldb = ldb;
	s.ldc = ldc;
	s.alpha = alpha;
	s.beta = beta;
	s.a = a;
	s.b = b;
	s.c = c;
	nb = split_blocks(split_by_cols(&s) ? n : m);
	if (nb < 2)
		return 0;
	/* blas_parallel() runs all blocks inline with one thread or from
	 * inside a part. */
	blas_parallel(split_run, &s, nb < threads_max ? nb : threads_max);
	return 1;
}

static void
one_sgemm(int ta, int tb, int m, int n, int k, float alpha, const float *a,
    int lda, const float *b, int ldb, float beta, float *c, int ldc)
{
	if (blas_bf16_sgemm(ta, tb, m, n, k, alpha, a, lda, b, ldb, beta, c, ldc))
		return;
	if (m == 1) {
		/* A row vector: gemv reads B once, where gemm would pack it. */
		if (tb)
			cblas_sgemv(CblasRowMajor, CblasNoTrans, n, k, alpha, b, ldb,
			    a, ta ? lda : 1, beta, c, 1);
		else
			cblas_sgemv(CblasRowMajor, CblasTrans, k, n, alpha, b, ldb,
			    a, ta ? lda : 1, beta, c, 1);
		return;
	}
	cblas_sgemm(CblasRowMajor, ta ? CblasTrans : CblasNoTrans,
	    tb ? CblasTrans : CblasNoTrans, m, n, k, alpha, a, lda, b, ldb,
	    beta, c, ldc);
}

static void
one_dgemm(int ta, int tb, int m, int n, int k, double alpha, const double *a,
    int lda, const double *b, int ldb, double beta, double *c, int ldc)
{
	if (m == 1) {
		if (tb)
			cblas_dgemv(CblasRowMajor, CblasNoTrans, n, k, alpha, b, ldb,
			    a, ta ? lda : 1, beta, c, 1);
		else
			cblas_dgemv(CblasRowMajor, CblasTrans, k, n, alpha, b, ldb,
			    a, ta ? lda : 1, beta, c, 1);
		return;
	}
	cblas_dgemm(CblasRowMajor, ta ? CblasTrans : CblasNoTrans,
	    tb ? CblasTrans : CblasNoTrans, m, n, k, alpha, a, lda, b, ldb,
	    beta, c, ldc);
}

/*
 * Products of few rows.  OpenBLAS' AVX-512 kernels multiply a product of
 * at most 10^6 multiply-adds directly, without packing its operands into
 * blocks (its "small matrix" kernels; with B transposed only up to 1200
 * outputs and from 32 inner terms).  A batch shard's recurrent step, 16
 * states of 128 units through a 128 x 512 kernel, is just over that limit
 * and then spends more time packing the weights than multiplying; in
 * column blocks under it, one core multiplies it up to 1.3 times as fast,
 * and with B transposed up to 1.9 times (bench/sgemm-blocks.c, figures in
 * bench/README).  The blocks
 * depend only on the shape (products large enough to be split between
 * threads are left alone), so the bits do not depend on the threads.
 */
#define SMALL_MNK 1e6
#define SMALL_TN_OUTPUTS 1200

#ifdef HAVE_OPENBLAS
static int kernel_rank(const char *core);
#endif

static pthread_once_t small_once = PTHREAD_ONCE_INIT;
static int small_kernels;	/* OpenBLAS runs its AVX-512 kernels */

static void
small_init(void)
{
#ifdef HAVE_OPENBLAS
	const char *core = openblas_get_corename();

	small_kernels = core != NULL && kernel_rank(core) == 2;
#endif
}

/* Column block width for C = op(A) op(B) of M x N x K, or 0 for one
 * call. */
static int
small_block(int ta, int tb, int m, int n, int k)
{
	double mnk = (double)m * n * k;
	int w;

	if (m < 2 || m > 32 || mnk <= SMALL_MNK || mnk >= BLAS_SPLIT_WORK ||
	    (ta && tb))
		return 0;
	pthread_once(&small_once, small_init);
	if (!small_kernels)
		return 0;
	w = (int)(SMALL_MNK / ((double)m * k));
	if (tb) {
		if (k < 32)
			return 0;
		if (w > SMALL_TN_OUTPUTS / m)
			w = SMALL_TN_OUTPUTS / m;
	}
	w = w / 16 * 16;
	return w >= 16 && w < n ? w : 0;
}

void
blas_sgemm(int ta, int tb, int m, int n, int k, float alpha, const float *a,
    int lda, const float *b, int ldb, float beta, float *c, int ldc)
{
	int w, j;

	if (split_gemm(0, ta, tb, m, n, k, alpha, a, lda, b, ldb, beta, c, ldc))
		return;
	if ((w = small_block(ta, tb, m, n, k)) == 0) {
		one_sgemm(ta, tb, m, n, k, alpha, a, lda, b, ldb, beta, c, ldc);
		return;
	}
	for (j = 0; j < n; j += w)
		one_sgemm(ta, tb, m, n - j < w ? n - j : w, k, alpha, a, lda,
		    b + (tb ? (size_t)j * ldb : (size_t)j), ldb, beta, c + j, ldc);
}

void
blas_dgemm(int ta, int tb, int m, int n, int k, double alpha,
    const double *a, int lda, const double *b, int ldb, double beta,
    double *c, int ldc)
{
	if (!split_gemm(1, ta, tb, m, n, k, alpha, a, lda, b, ldb, beta, c, ldc))
		one_dgemm(ta, tb, m, n, k, alpha, a, lda, b, ldb, beta, c, ldc);
}
#else
#define GEMM_LOOPS(T, name)						\
void									\
name(int ta, int tb, int m, int n, int k, T alpha, const T *a, int lda,	\
    const T *b, int ldb, T beta, T *c, int ldc)				\
{									\
	int i, j, p;							\
	for (i = 0; i < m; i++) {					\
		T *ci = c + (size_t)i * ldc;				\
		for (j = 0; j < n; j++)					\
			ci[j] = beta == 0 ? 0 : beta * ci[j];		\
		for (p = 0; p < k; p++) {				\
			T av = alpha * (ta ? a[(size_t)p * lda + i] :	\
			    a[(size_t)i * lda + p]);			\
			if (av == 0)					\
				continue;				\
			if (tb)						\
				for (j = 0; j < n; j++)			\
					ci[j] += av * b[(size_t)j * ldb + p]; \
			else {						\
				const T *bp = b + (size_t)p * ldb;	\
				for (j = 0; j < n; j++)			\
					ci[j] += av * bp[j];		\
			}						\
		}							\
	}								\
}
GEMM_LOOPS(float, blas_sgemm)
GEMM_LOOPS(double, blas_dgemm)
#endif

void
blas_set_threads(int n)
{
	threads_max = n < 1 ? 1 : n > BLAS_MAX_THREADS ? BLAS_MAX_THREADS : n;
#ifdef HAVE_OPENBLAS
	openblas_set_num_threads(1);
#endif
}

const char *
blas_describe(void)
{
#ifdef HAVE_OPENBLAS
	static char buf[96];
	const char *core = openblas_get_corename();

	snprintf(buf, sizeof buf, "openblas (%s kernels)", core ? core : "unknown");
	return buf;
#elif defined(HAVE_CBLAS)
	return KSK_BLAS_NAME;
#else
	return "built-in loops";
#endif
}

#ifdef HAVE_OPENBLAS
/* 0 generic SSE, 1 AVX2 + FMA, 2 AVX-512: what a kernel set needs. */
static int
kernel_rank(const char *core)
{
	static const char *const avx512[] = { "skylakex", "cooperlake",
	    "sapphirerapids", NULL };
	static const char *const avx2[] = { "haswell", "skylake", "zen",
	    "zen2", "zen3", "zen4", "zen5", NULL };
	int i;

	for (i = 0; avx512[i] != NULL; i++)
		if (strcasecmp(core, avx512[i]) == 0)
			return 2;
	for (i = 0; avx2[i] != NULL; i++)
		if (strcasecmp(core, avx2[i]) == 0)
			return 1;
	return 0;
}

/* The best kernel rank this CPU executes, and the kernel set to ask for
 * it: SkylakeX for AVX-512 (on Intel and AMD alike; Cooperlake's fp32
 * kernels are the same), Zen on AMD CPUs with AVX2 only, else Haswell. */
static int
cpu_rank(const char **want)
{
	*want = NULL;
#if defined(__x86_64__) && defined(__GNUC__)
	__builtin_cpu_init();
	if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
	    __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512dq") &&
	    __builtin_cpu_supports("avx512cd")) {
		*want = "SkylakeX";
		return 2;
	}
	if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) {
		*want = __builtin_cpu_is("amd") ? "Zen" : "Haswell";
		return 1;
	}
#endif
	return 0;
}
#endif

void
blas_fix_kernels(char *argv[])
{
#ifdef HAVE_OPENBLAS
	const char *core = openblas_get_corename();
	const char *want, *set = getenv("OPENBLAS_CORETYPE");
	const char *fix = getenv("KSKEL_BLAS_FIX");
	int cpu = cpu_rank(&want), rank;

	if (core == NULL || (rank = kernel_rank(core)) >= cpu)
		return;
	/* A fast kernel set that someone chose (AVX2 ones on an AVX-512
	 * CPU, say, where a site sets OPENBLAS_CORETYPE for other software)
	 * is theirs to choose: only generic kernels are worth a word. */
	if (set != NULL && rank >= 1 && (fix == NULL || strcmp(fix, "force") != 0))
		return;
	if ((set == NULL && (fix == NULL || strcmp(fix, "0") != 0)) ||
	    (fix != NULL && strcmp(fix, "force") == 0)) {
		if (setenv("OPENBLAS_CORETYPE", want, 1) == 0 &&
		    setenv("KSKEL_BLAS_FIX", "0", 1) == 0)
			execv("/proc/self/exe", argv);
		if (set != NULL)
			setenv("OPENBLAS_CORETYPE", set, 1);
		else
			unsetenv("OPENBLAS_CORETYPE");
	}
	tool_warn("openblas runs its slow '%s' kernels on this cpu, which can "
	    "run '%s' ones several times faster; set OPENBLAS_CORETYPE=%s "
	    "(or KSKEL_BLAS_FIX=force)", core, want, want);
#else
	(void)argv;
#endif
}
