/* fnv1a.h - FNV-1a, the one hash of the project. 32-bit: a map file's hash
 * (sim_map.c; apq_romgen builds it into the robot as APQ_MAP_HASH), the
 * robot's Q-table checksum (apq.c) and the vector replay's digest
 * (arm/vec_run.c). 64-bit: the checkpoint's integrity check
 * (host/robot_store.c) and sim-run's run ids. host_tools/apq_tools/repo.py
 * (fnv1a32, fnv1a64) has the Python ones; tests/unit/test_q16.c and
 * tests/python/test_facts.py check them against the published test vectors
 * and each other. Integer-only: the firmware core uses it. */
#ifndef FNV1A_H
#define FNV1A_H

#include <stddef.h>
#include <stdint.h>

#define FNV1A32_INIT 2166136261u /* the offset basis: the hash of no bytes */
#define FNV1A32_PRIME 16777619u

static inline uint32_t fnv1a32_byte(uint32_t h, uint8_t byte)
{
    return (h ^ byte) * FNV1A32_PRIME;
}

/* h continued over `len` bytes (h = FNV1A32_INIT: their hash). */
static inline uint32_t fnv1a32_bytes(uint32_t h, const void *data, size_t len)
{
    const uint8_t *p = data;
    for (size_t i = 0; i < len; i++) { h = fnv1a32_byte(h, p[i]); }
    return h;
}

/* h continued over the 4 bytes of x, least significant first (the same on
 * every target, whatever its byte order). */
static inline uint32_t fnv1a32_u32le(uint32_t h, uint32_t x)
{
    for (int k = 0; k < 4; k++) { h = fnv1a32_byte(h, (uint8_t)(x >> (8 * k))); }
    return h;
}

#define FNV1A64_INIT UINT64_C(14695981039346656037) /* 0xcbf29ce484222325 */
#define FNV1A64_PRIME UINT64_C(1099511628211)       /* 0x100000001b3 */

/* h continued over `len` bytes (h = FNV1A64_INIT: their 64-bit hash). */
static inline uint64_t fnv1a64_bytes(uint64_t h, const void *data, size_t len)
{
    const uint8_t *p = data;
    for (size_t i = 0; i < len; i++) { h = (h ^ p[i]) * FNV1A64_PRIME; }
    return h;
}

#endif
