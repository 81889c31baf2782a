/* rng.h - the seeded random generator every random draw comes from.
 *
 * xoshiro128++ (Blackman and Vigna): 128 bits of state, 32-bit operations
 * only, so it costs the same on a Cortex-M4 as on the host. Seeded through
 * splitmix64 so that nearby seeds give unrelated streams. The state is a
 * plain struct: copying it (or saving it) captures the stream exactly. */
#ifndef RNG_H
#define RNG_H

#include <stdint.h>

typedef struct {
    uint32_t s[4];
} rng_t;

/* Seed the stream; any 64-bit seed is valid (the all-zero state cannot arise). */
void rng_seed(rng_t *rng, uint64_t seed);

/* Next 32 uniform bits. */
uint32_t rng_next(rng_t *rng);

/* Uniform integer in [0, bound), bound >= 1, without modulo bias
 * (Lemire's multiply-shift with rejection). */
uint32_t rng_below(rng_t *rng, uint32_t bound);

/* True with probability p_q16 / 65536 (p_q16 in 0..65536): one draw always. */
int rng_chance_q16(rng_t *rng, int32_t p_q16);

/* splitmix64 step, also used to derive per-robot seeds from a run seed. */
uint64_t rng_splitmix64(uint64_t *state);

/* Seed of robot `robot_id` (0 or 1) in a run with seed `run_seed`. */
uint64_t rng_robot_seed(uint64_t run_seed, unsigned robot_id);

#endif
