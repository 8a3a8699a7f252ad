/* SPDX-License-Identifier: MIT */
/*
 * rng.h - the suite's one random-number generator: xoshiro256**
 * (Blackman and Vigna) seeded through splitmix64 (Steele, Lea and Flood).
 * Small, fast, and the same sequence for a seed on every machine, so a
 * seed means the same simulated take, augmentation, model or bootstrap
 * everywhere.
 */
#ifndef KSKEL_RNG_H
#define KSKEL_RNG_H

#include <stddef.h>
#include <stdint.h>

typedef struct rng_state {
	uint64_t s[4];
} rng_state;

/* splitmix64: the next value of the sequence that *X walks. */
uint64_t rng_splitmix64(uint64_t *x);
/* The generator's state from four splitmix64 draws starting at SEED. */
void rng_seed(rng_state *r, uint64_t seed);
uint64_t rng_next(rng_state *r);
/* Uniform in [0, 1), 53 bits. */
double rng_uniform(rng_state *r);
/* Standard normal by Box-Muller, always two uniforms a call. */
double rng_normal(rng_state *r);
/* Uniform in [0, N), N > 0, without modulo bias. */
size_t rng_below(rng_state *r, size_t n);

#endif
