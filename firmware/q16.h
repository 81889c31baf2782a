/* q16.h - Q16.16 signed fixed point, the robot's number format.
 *
 * A q16_16_t holds value * 65536 in an int32_t: range [-32768, 32768),
 * resolution 1/65536 (1.5e-5). The robot's values are rewards of -0.04..-0.15
 * per step and discounted sums of them, a few units at most, so 16 integer
 * bits leave a wide margin and 16 fraction bits keep the rounding of one
 * update (< 1.5e-5) far below a reward (-0.04 = -2621 LSB).
 *
 * Scaling and overflow: every operation saturates to [Q16_MIN, Q16_MAX]
 * instead of wrapping. Rounding: to nearest, ties away from zero, in every
 * function that drops bits (q16_round_shift, q16_mul, q16_div_round).
 * Everything is integer-only; no floating point, no heap. */
#ifndef Q16_H
#define Q16_H

#include <stdint.h>

typedef int32_t q16_16_t;

#define Q16_ONE ((q16_16_t)65536)
#define Q16_MAX ((q16_16_t)INT32_MAX)
#define Q16_MIN ((q16_16_t)INT32_MIN)
#define Q16_FRAC_BITS 16

/* Clamp a 64-bit intermediate to the q16 range. */
static inline q16_16_t q16_sat64(int64_t x)
{
    if (x > (int64_t)Q16_MAX) { return Q16_MAX; }
    if (x < (int64_t)Q16_MIN) { return Q16_MIN; }
    return (q16_16_t)x;
}

/* x / 2^shift rounded to nearest, ties away from zero (shift in 1..62). */
static inline int64_t q16_round_shift(int64_t x, unsigned shift)
{
    int64_t half = (int64_t)1 << (shift - 1);
    if (x >= 0) { return (x + half) >> shift; }
    return -((-x + half) >> shift);
}

/* num / den rounded to nearest, ties away from zero; den > 0. */
static inline int64_t q16_div_round(int64_t num, int64_t den)
{
    if (num >= 0) { return (num + den / 2) / den; }
    return -((-num + den / 2) / den);
}

static inline q16_16_t q16_add(q16_16_t a, q16_16_t b)
{
    return q16_sat64((int64_t)a + (int64_t)b);
}

static inline q16_16_t q16_sub(q16_16_t a, q16_16_t b)
{
    return q16_sat64((int64_t)a - (int64_t)b);
}

static inline q16_16_t q16_mul(q16_16_t a, q16_16_t b)
{
    return q16_sat64(q16_round_shift((int64_t)a * (int64_t)b, Q16_FRAC_BITS));
}

/* ---- 16-bit storage format (the APQ_Q_BITS=16 build's Q table) ----
 * Q2.13 in an int16_t: value * 8192, range [-4, 4), resolution 1.2e-4
 * (-0.04 = -328 LSB). Only storage is narrow: values are widened to Q16.16
 * for every computation and narrowed back (nearest, ties away from zero,
 * saturating) when stored. */
typedef int16_t q2_13_t;
#define Q2_13_SHIFT 3 /* Q16.16 -> Q2.13 drops 3 fraction bits */

static inline q2_13_t q16_narrow_q2_13(q16_16_t x)
{
    int64_t v = q16_round_shift((int64_t)x, Q2_13_SHIFT);
    if (v > INT16_MAX) { return (q2_13_t)INT16_MAX; }
    if (v < INT16_MIN) { return (q2_13_t)INT16_MIN; }
    return (q2_13_t)v;
}

static inline q16_16_t q16_widen_q2_13(q2_13_t v)
{
    return (q16_16_t)v * (1 << Q2_13_SHIFT);
}

#endif
