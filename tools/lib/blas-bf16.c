/* SPDX-License-Identifier: MIT */
/*
 * blas-bf16.c - matrix products in bfloat16 with float32 accumulation,
 * through oneDNN's matmul primitive, for CPUs whose instructions multiply
 * bf16 (AVX512-BF16, AMX).  Only the operands are rounded to bf16 (8
 * significant bits); the sums, the master weights and Adam stay float32.
 *
 * Each product is one single-threaded matmul: blas.c's blocks and the
 * engine's shards share the work between its own threads, as for float32
 * products, so the bits do not depend on the thread count here either.
 *
 * Weights are the same matrices call after call, so their bf16 copies are
 * kept: an operand that lies inside the range blas_bf16_weights() named is
 * converted once per generation (blas_bf16_changed(), after each update
 * of the weights) and block; any other operand (activations, gradients)
 * is converted at each call into a per-thread buffer.  Primitives are
 * made once per shape and thread.
 */
#include <config.h>

#include <pthread.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "blas.h"
#include "common.h"

#ifdef HAVE_DNNL
#include <oneapi/dnnl/dnnl.h>

/* libgomp, which Debian's oneDNN runs on: one thread per product. */
extern void omp_set_num_threads(int);

static int bf16_on;
/* The weights' range, and their generation. */
static const float *w_lo, *w_hi;
static unsigned w_gen = 1;

/* bf16 with round-to-nearest-even, NaN kept quiet: the same rounding
 * the hardware's vcvtneps2bf16 does (tests/bf16-check.c checks it). */
static inline uint16_t
to_bf16(float f)
{
	uint32_t u;

	memcpy(&u, &f, sizeof u);
	if ((u & 0x7fffffffu) > 0x7f800000u)
		return (uint16_t)((u >> 16) | 0x40);
	u += 0x7fffu + ((u >> 16) & 1);
	return (uint16_t)(u >> 16);
}

/* ROWS x COLS of SRC (leading dimension LD) into DST, packed. */
__attribute__((target_clones("avx512f", "avx2", "default")))
static void
convert(uint16_t *restrict dst, const float *restrict src, int rows, int cols,
    int ld)
{
	int i, j;

	for (i = 0; i < rows; i++) {
		const float *s = src + (size_t)i * ld;
		uint16_t *d = dst + (size_t)i * cols;
		for (j = 0; j < cols; j++)
			d[j] = to_bf16(s[j]);
	}
}

/* A kept bf16 copy of a weight block. */
typedef struct wcopy {
	pthread_mutex_t mu;	/* held while it is made */
	const float *src;
	int rows, cols, ld;
	unsigned gen;
	uint16_t *data;
} wcopy;

#define WCOPIES 256
static pthread_mutex_t w_mu = PTHREAD_MUTEX_INITIALIZER;
static wcopy wcopies[WCOPIES];
static int nwcopies;

/* The bf16 copy of weights SRC (ROWS x COLS, LD), made if stale; NULL if
 * out of memory.  Two shards read the same weights at once, so a copy is
 * made under its own lock. */
static const uint16_t *
weight_copy(const float *src, int rows, int cols, int ld)
{
	wcopy *w = NULL;
	int i;

	pthread_mutex_lock(&w_mu);
	for (i = 0; i < nwcopies; i++)
		if (wcopies[i].src == src && wcopies[i].rows == rows &&
		    wcopies[i].cols == cols && wcopies[i].ld == ld) {
			w = &wcopies[i];
			break;
		}
	if (w == NULL && nwcopies < WCOPIES) {
		w = &wcopies[nwcopies];
		w->data = malloc((size_t)rows * cols * sizeof *w->data);
		if (w->data == NULL || pthread_mutex_init(&w->mu, NULL) != 0) {
			free(w->data);
			w = NULL;
		} else {
			w->src = src;
			w->rows = rows;
			w->cols = cols;
			w->ld = ld;
			w->gen = 0;
			nwcopies++;
		}
	}
	pthread_mutex_unlock(&w_mu);
	if (w == NULL)
		return NULL;
	pthread_mutex_lock(&w->mu);
	if (w->gen != __atomic_load_n(&w_gen, __ATOMIC_ACQUIRE)) {
		convert(w->data, src, rows, cols, ld);
		w->gen = __atomic_load_n(&w_gen, __ATOMIC_ACQUIRE);
	}
	pthread_mutex_unlock(&w->mu);
	return w->data;
}

/* One thread's primitive for one shape. */
typedef struct prim {
	int ta, tb, m, n, k, ldc;
	float beta;
	dnnl_primitive_t p;
	dnnl_memory_t ma, mb, mc;
} prim;

#define PRIMS 64
static __thread struct {
	int ready;
	dnnl_engine_t eng;
	dnnl_stream_t st;
	prim prims[PRIMS];
	int nprims, next;
	uint16_t *abuf, *bbuf;
	size_t acap, bcap;
} tl;

static void
prim_free(prim *p)
{
	dnnl_memory_destroy(p->ma);
	dnnl_memory_destroy(p->mb);
	dnnl_memory_destroy(p->mc);
	dnnl_primitive_destroy(p->p);
	memset(p, 0, sizeof *p);
}

/* A strided 2-D descriptor of ROWS x COLS, element (i, j) at i S0 + j S1. */
static int
desc(dnnl_memory_desc_t *md, int rows, int cols, dnnl_dim_t s0, dnnl_dim_t s1,
    dnnl_data_type_t dt)
{
	dnnl_dims_t dims = { rows, cols }, strides = { s0, s1 };

	return dnnl_memory_desc_init_by_strides(md, 2, dims, dt, strides) ==
	    dnnl_success ? 0 : -1;
}

/* This thread's primitive for C = op(A) op(B) + beta C, A and B packed
 * bf16 (their stored rows and columns), C float32 with LDC. */
static prim *
get_prim(int ta, int tb, int m, int n, int k, float beta, int ldc)
{
	dnnl_memory_desc_t a, b, c;
	dnnl_matmul_desc_t md;
	dnnl_primitive_attr_t attr = NULL;
	dnnl_post_ops_t po = NULL;
	dnnl_primitive_desc_t pd = NULL;
	prim *p;
	int i, ok, added = 0;

	if (!tl.ready) {
		omp_set_num_threads(1);
		if (dnnl_engine_create(&tl.eng, dnnl_cpu, 0) != dnnl_success)
			return NULL;
		if (dnnl_stream_create(&tl.st, tl.eng, dnnl_stream_default_flags) !=
		    dnnl_success) {
			dnnl_engine_destroy(tl.eng);
			return NULL;
		}
		tl.ready = 1;
	}
	for (i = 0; i < tl.nprims; i++) {
		p = &tl.prims[i];
		if (p->ta == ta && p->tb == tb && p->m == m && p->n == n &&
		    p->k == k && p->ldc == ldc && p->beta == beta)
			return p;
	}
	if (tl.nprims < PRIMS) {
		p = &tl.prims[tl.nprims++];
		added = 1;
	} else {
		/* Round robin: a net has a few dozen shapes at most. */
		p = &tl.prims[tl.next];
		tl.next = (tl.next + 1) % PRIMS;
		prim_free(p);
	}
	/* op(A) is m x k: stored m x k (row i at i k), or k x m transposed. */
	ok = desc(&a, m, k, ta ? 1 : k, ta ? m : 1, dnnl_bf16) == 0 &&
	    desc(&b, k, n, tb ? 1 : n, tb ? k : 1, dnnl_bf16) == 0 &&
	    desc(&c, m, n, ldc, 1, dnnl_f32) == 0 &&
	    dnnl_matmul_desc_init(&md, &a, &b, NULL, &c) == dnnl_success &&
	    dnnl_primitive_attr_create(&attr) == dnnl_success;
	if (ok && beta != 0)
		ok = dnnl_post_ops_create(&po) == dnnl_success &&
		    dnnl_post_ops_append_sum(po, beta) == dnnl_success &&
		    dnnl_primitive_attr_set_post_ops(attr, po) == dnnl_success;
	ok = ok && dnnl_primitive_desc_create(&pd, &md, attr, tl.eng, NULL) ==
	    dnnl_success && dnnl_primitive_create(&p->p, pd) == dnnl_success &&
	    dnnl_memory_create(&p->ma, &a, tl.eng, DNNL_MEMORY_NONE) == dnnl_success &&
	    dnnl_memory_create(&p->mb, &b, tl.eng, DNNL_MEMORY_NONE) == dnnl_success &&
	    dnnl_memory_create(&p->mc, &c, tl.eng, DNNL_MEMORY_NONE) == dnnl_success;
	if (pd != NULL)
		dnnl_primitive_desc_destroy(pd);
	if (po != NULL)
		dnnl_post_ops_destroy(po);
	if (attr != NULL)
		dnnl_primitive_attr_destroy(attr);
	if (!ok) {
		/* A replaced slot was freed above: either way it is empty now,
		 * and only a slot just added may be given back. */
		prim_free(p);
		if (added)
			tl.nprims--;
		return NULL;
	}
	p->ta = ta;
	p->tb = tb;
	p->m = m;
	p->n = n;
	p->k = k;
	p->ldc = ldc;
	p->beta = beta;
	return p;
}

/* A per-thread buffer of N bf16 values. */
static uint16_t *
scratch(uint16_t **buf, size_t *cap, size_t n)
{
	if (n > *cap) {
		uint16_t *nb = realloc(*buf, n * sizeof *nb);
		if (nb == NULL)
			return NULL;
		*buf = nb;
		*cap = n;
	}
	return *buf;
}

/* The packed bf16 copy of a stored ROWS x COLS operand X (LD): kept for
 * weights, made in BUF for anything else. */
static const uint16_t *
operand(const float *x, int rows, int cols, int ld, uint16_t **buf, size_t *cap)
{
	uint16_t *d;

	if ((uintptr_t)x >= (uintptr_t)w_lo && (uintptr_t)x < (uintptr_t)w_hi)
		return weight_copy(x, rows, cols, ld);
	if ((d = scratch(buf, cap, (size_t)rows * cols)) != NULL)
		convert(d, x, rows, cols, ld);
	return d;
}

int
blas_bf16_sgemm(int ta, int tb, int m, int n, int k, float alpha,
    const float *a, int lda, const float *b, int ldb, float beta, float *c,
    int ldc)
{
	const uint16_t *ab, *bb;
	dnnl_exec_arg_t args[3];
	prim *p;

	if (!bf16_on || alpha != 1 || m < 2)
		return 0;
	ab = ta ? operand(a, k, m, lda, &tl.abuf, &tl.acap) :
	    operand(a, m, k, lda, &tl.abuf, &tl.acap);
	bb = tb ? operand(b, n, k, ldb, &tl.bbuf, &tl.bcap) :
	    operand(b, k, n, ldb, &tl.bbuf, &tl.bcap);
	if (ab == NULL || bb == NULL || (p = get_prim(ta, tb, m, n, k, beta, ldc)) == NULL)
		return 0;
	if (dnnl_memory_set_data_handle(p->ma, (void *)ab) != dnnl_success ||
	    dnnl_memory_set_data_handle(p->mb, (void *)bb) != dnnl_success ||
	    dnnl_memory_set_data_handle(p->mc, c) != dnnl_success)
		return 0;
	args[0].arg = DNNL_ARG_SRC;
	args[0].memory = p->ma;
	args[1].arg = DNNL_ARG_WEIGHTS;
	args[1].memory = p->mb;
	args[2].arg = DNNL_ARG_DST;
	args[2].memory = p->mc;
	/* A primitive that was made runs unless memory runs out; then the
	 * float32 product is made instead (C is only written at the end). */
	return dnnl_primitive_execute(p->p, tl.st, 3, args) == dnnl_success &&
	    dnnl_stream_wait(tl.st) == dnnl_success;
}

int
blas_bf16_supported(const char **why)
{
	dnnl_cpu_isa_t isa = dnnl_get_effective_cpu_isa();

	/* oneDNN's own test of the CPU: the bf16 instructions (AVX512-BF16,
	 * or AMX, which implies them). */
	if ((isa & dnnl_cpu_isa_avx512_core_bf16) != dnnl_cpu_isa_avx512_core_bf16) {
		*why = "this cpu has no bf16 instructions (AVX512-BF16 or AMX)";
		return 0;
	}
	*why = NULL;
	return 1;
}

int
blas_set_bf16(int on)
{
	const char *why;

	if (on && !blas_bf16_supported(&why))
		return -1;
	bf16_on = on;
	return 0;
}

void
blas_bf16_weights(const float *lo, size_t n)
{
	if (lo != w_lo || lo + n != w_hi) {
		w_lo = lo;
		w_hi = lo + n;
		blas_bf16_changed();
	}
}

void
blas_bf16_changed(void)
{
	__atomic_add_fetch(&w_gen, 1, __ATOMIC_RELEASE);
}
#else
int
blas_bf16_sgemm(int ta, int tb, int m, int n, int k, float alpha,
    const float *a, int lda, const float *b, int ldb, float beta, float *c,
    int ldc)
{
	return 0;
}

int
blas_bf16_supported(const char **why)
{
	*why = "kskel was built without oneDNN (libdnnl-dev), which its bf16 "
	    "products need";
	return 0;
}

int
blas_set_bf16(int on)
{
	return on ? -1 : 0;
}

void
blas_bf16_weights(const float *lo, size_t n)
{
	(void)lo;
	(void)n;
}

void
blas_bf16_changed(void)
{
}
#endif
