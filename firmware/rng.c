/* rng.c - xoshiro128++ seeded by splitmix64. */
#include "rng.h"

uint64_t rng_splitmix64(uint64_t *state)
{
    uint64_t z = (*state += UINT64_C(0x9E3779B97F4A7C15));
    z = (z ^ (z >> 30)) * UINT64_C(0xBF58476D1CE4E5B9);
    z = (z ^ (z >> 27)) * UINT64_C(0x94D049BB133111EB);
    return z ^ (z >> 31);
}

void rng_seed(rng_t *rng, uint64_t seed)
{
    uint64_t sm = seed;
    uint64_t a = rng_splitmix64(&sm);
    uint64_t b = rng_splitmix64(&sm);
    rng->s[0] = (uint32_t)a;
    rng->s[1] = (uint32_t)(a >> 32);
    rng->s[2] = (uint32_t)b;
    rng->s[3] = (uint32_t)(b >> 32);
    if ((rng->s[0] | rng->s[1] | rng->s[2] | rng->s[3]) == 0u) {
        rng->s[0] = 1u; /* xoshiro must not start from all zeros */
    }
}

static inline uint32_t rotl32(uint32_t x, int k)
{
    return (x << k) | (x >> (32 - k));
}

uint32_t rng_next(rng_t *rng)
{
    uint32_t *s = rng->s;
    uint32_t result = rotl32(s[0] + s[3], 7) + s[0];
    uint32_t t = s[1] << 9;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl32(s[3], 11);
    return result;
}

uint32_t rng_below(rng_t *rng, uint32_t bound)
{
    uint64_t m = (uint64_t)rng_next(rng) * bound;
    uint32_t low = (uint32_t)m;
    if (low < bound) {
        uint32_t threshold = (uint32_t)(-bound) % bound;
        while (low < threshold) {
            m = (uint64_t)rng_next(rng) * bound;
            low = (uint32_t)m;
        }
    }
    return (uint32_t)(m >> 32);
}

int rng_chance_q16(rng_t *rng, int32_t p_q16)
{
    return (int32_t)(rng_next(rng) >> 16) < p_q16;
}

uint64_t rng_robot_seed(uint64_t run_seed, unsigned robot_id)
{
    uint64_t sm = run_seed ^ (UINT64_C(0xA5A5F00D12345678) * (uint64_t)(robot_id + 1u));
    return rng_splitmix64(&sm);
}
