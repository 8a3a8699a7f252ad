/* SPDX-License-Identifier: MIT */
/* blas.c - GEMM through the configured CBLAS, and the OpenBLAS kernel check */
#include <config.h>

#include <stdlib.h>
#include <string.h>
#include <strings.h>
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
 * Threads for one product.  Sharing a product between threads costs a
 * synchronisation that small ones (a batch of 32 through 128 units) do
 * not repay: they run on one thread, products of at least BLAS_MT_WORK
 * multiply-adds on all.
 */
#define BLAS_MT_WORK (1 << 22)
static int threads_max = 1, threads_now = -1;

#ifdef HAVE_CBLAS
static void
pick_threads(double work)
{
#ifdef HAVE_OPENBLAS
	int want = work >= BLAS_MT_WORK ? threads_max : 1;

	if (want != threads_now) {
		openblas_set_num_threads(want);
		threads_now = want;
	}
#else
	(void)work;
#endif
}

void
blas_sgemm(int ta, int tb, int m, int n, int k, float alpha, const float *a,
    int lda, const float *b, int ldb, float beta, float *c, int ldc)
{
	pick_threads((double)m * n * k);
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

void
blas_dgemm(int ta, int tb, int m, int n, int k, double alpha,
    const double *a, int lda, const double *b, int ldb, double beta,
    double *c, int ldc)
{
	pick_threads((double)m * n * k);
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
	threads_max = n < 1 ? 1 : n;
	threads_now = -1;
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
/* 0 generic SSE, 1 AVX2 + FMA, 2 AVX-512. */
static int
kernel_rank(const char *core)
{
	static const char *const avx512[] = { "skylakex", "cooperlake",
	    "sapphirerapids", NULL };
	static const char *const avx2[] = { "haswell", "zen", "skylake",
	    "zen2", "zen3", NULL };
	int i;

	for (i = 0; avx512[i] != NULL; i++)
		if (strcasecmp(core, avx512[i]) == 0)
			return 2;
	for (i = 0; avx2[i] != NULL; i++)
		if (strcasecmp(core, avx2[i]) == 0)
			return 1;
	return 0;
}

static int
cpu_rank(void)
{
#if defined(__x86_64__) && defined(__GNUC__)
	__builtin_cpu_init();
	if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
	    __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512dq"))
		return 2;
	if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"))
		return 1;
#endif
	return 0;
}
#endif

void
blas_fix_kernels(char *argv[])
{
#ifdef HAVE_OPENBLAS
	const char *core = openblas_get_corename();
	const char *want, *set, *fix;
	int cpu = cpu_rank();

	if (core == NULL || kernel_rank(core) >= cpu)
		return;
	want = cpu == 2 ? "SkylakeX" : "Haswell";
	set = getenv("OPENBLAS_CORETYPE");
	fix = getenv("KSKEL_BLAS_FIX");
	if (set == NULL && (fix == NULL || strcmp(fix, "0") != 0)) {
		if (setenv("OPENBLAS_CORETYPE", want, 1) == 0 &&
		    setenv("KSKEL_BLAS_FIX", "0", 1) == 0)
			execv("/proc/self/exe", argv);
		unsetenv("OPENBLAS_CORETYPE");
	}
	tool_warn("openblas runs its slow '%s' kernels on this cpu, which can "
	    "run '%s' ones several times faster; set OPENBLAS_CORETYPE=%s",
	    core, want, want);
#else
	(void)argv;
#endif
}
