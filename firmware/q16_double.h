/* q16_double.h - Q16.16 from a double, and back to the shortest decimal:
 * the one conversion of every host program (the simulator's world, the
 * parameter table, the ROM generator, the batch runner, the serial bridge).
 * host_tools/apq_tools/params.py mirrors it (q16, q16_text); a test
 * compares the two (tests/python/test_facts.py).
 *
 * Host code only: the firmware core has no floating point (on x86-64 it is
 * compiled with -mgeneral-regs-only) and never includes this header; it
 * gets its values as integers from apq_map_config.h and its messages. */
#ifndef Q16_DOUBLE_H
#define Q16_DOUBLE_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "q16.h"

/* v * 65536 rounded to nearest, ties away from zero (as lround, and as
 * q16.h rounds), saturated to [Q16_MIN, Q16_MAX] (so +-inf too); NaN is 0.
 * Exact: the scaling is by a power of two, and the fraction s - trunc(s) of
 * an in-range s is representable, so no addition of 0.5 can round
 * 0.49999999999999994 up. No libm. */
static inline q16_16_t q16_from_double(double v)
{
    const double s = v * 65536.0;
    if (s != s) { return 0; }
    if (s >= 2147483647.0) { return Q16_MAX; }
    if (s <= -2147483648.0) { return Q16_MIN; }
    int64_t n = (int64_t)s; /* toward zero */
    const double frac = s - (double)n;
    if (frac >= 0.5) { n++; }
    else if (frac <= -0.5) { n--; }
    return (q16_16_t)n;
}

/* The shortest decimal (%g with 1 to 10 digits) that q16_from_double turns
 * back into q: "-0.04" for -2621, "0.95" for 62259. */
static inline void q16_text(q16_16_t q, char *buf, size_t size)
{
    for (int prec = 1; prec <= 10; prec++) {
        snprintf(buf, size, "%.*g", prec, q / 65536.0);
        if (q16_from_double(strtod(buf, NULL)) == q) { return; }
    }
}

#endif
