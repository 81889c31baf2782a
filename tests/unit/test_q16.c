/* test_q16.c - Q16.16 fixed point: rounding (nearest, ties away from zero)
 * and saturation of every operation; the host's conversion from a double
 * and back to text (q16_double.h); FNV-1a 32 (fnv1a.h), the published
 * test vectors. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "fnv1a.h"
#include "q16.h"
#include "q16_double.h"

static void test_round_shift_ties_away(void **state)
{
    /* shift 1: x / 2 */
    assert_int_equal(q16_round_shift(1, 1), 1);    /*  0.5  -> 1  (tie, away) */
    assert_int_equal(q16_round_shift(-1, 1), -1);  /* -0.5  -> -1 (tie, away; half-up would give 0) */
    assert_int_equal(q16_round_shift(3, 1), 2);    /*  1.5  -> 2 */
    assert_int_equal(q16_round_shift(-3, 1), -2);  /* -1.5  -> -2 */
    assert_int_equal(q16_round_shift(4, 1), 2);    /*  exact */
    assert_int_equal(q16_round_shift(-4, 1), -2);
    /* shift 2: x / 4, non-ties round to nearest (a floor would fail the negatives) */
    assert_int_equal(q16_round_shift(5, 2), 1);    /*  1.25 -> 1 */
    assert_int_equal(q16_round_shift(-5, 2), -1);  /* -1.25 -> -1 (floor: -2) */
    assert_int_equal(q16_round_shift(7, 2), 2);    /*  1.75 -> 2 (truncation: 1) */
    assert_int_equal(q16_round_shift(-7, 2), -2);  /* -1.75 -> -2 */
    assert_int_equal(q16_round_shift(-3, 2), -1);  /* -0.75 -> -1 */
    assert_int_equal(q16_round_shift(-1, 2), 0);   /* -0.25 -> 0 (floor: -1) */
    /* shift 16 on a Q32.32 product: 0.5 LSB ties */
    assert_int_equal(q16_round_shift(32768, 16), 1);
    assert_int_equal(q16_round_shift(-32768, 16), -1);
    assert_int_equal(q16_round_shift(32767, 16), 0);
    assert_int_equal(q16_round_shift(-32767, 16), 0);
    assert_int_equal(q16_round_shift(98304, 16), 2);   /*  1.5 */
    assert_int_equal(q16_round_shift(-98304, 16), -2); /* -1.5 */
    /* large magnitudes keep their precision: (2^61 + 2^40) >> 41 = 2^20 + 0.5 -> 2^20 + 1 */
    int64_t big = ((int64_t)1 << 61) + ((int64_t)1 << 40);
    assert_int_equal(q16_round_shift(big, 41), (1 << 20) + 1);
    assert_int_equal(q16_round_shift(-big, 41), -((1 << 20) + 1));
}

static void test_div_round_ties_away(void **state)
{
    assert_int_equal(q16_div_round(5, 2), 3);    /*  2.5  -> 3 */
    assert_int_equal(q16_div_round(-5, 2), -3);  /* -2.5  -> -3 (C division: -2) */
    assert_int_equal(q16_div_round(1, 2), 1);    /*  0.5  -> 1 */
    assert_int_equal(q16_div_round(-1, 2), -1);  /* -0.5  -> -1 */
    assert_int_equal(q16_div_round(7, 3), 2);    /*  2.33 -> 2 */
    assert_int_equal(q16_div_round(-7, 3), -2);  /* -2.33 -> -2 */
    assert_int_equal(q16_div_round(8, 3), 3);    /*  2.67 -> 3 (C division: 2) */
    assert_int_equal(q16_div_round(-8, 3), -3);  /* -2.67 -> -3 */
    assert_int_equal(q16_div_round(-10, 4), -3); /* -2.5  -> -3 */
    assert_int_equal(q16_div_round(-9, 4), -2);  /* -2.25 -> -2 */
    assert_int_equal(q16_div_round(-11, 4), -3); /* -2.75 -> -3 */
    assert_int_equal(q16_div_round(0, 7), 0);
    assert_int_equal(q16_div_round(12, 4), 3);
    assert_int_equal(q16_div_round(-12, 4), -3);
    assert_int_equal(q16_div_round(-1, 3), 0);   /* -0.33 -> 0 */
    assert_int_equal(q16_div_round(2, 3), 1);    /*  0.67 -> 1 */
}

static void test_mul_rounding(void **state)
{
    const q16_16_t half = Q16_ONE / 2;             /* 0.5 */
    assert_int_equal(q16_mul(Q16_ONE, Q16_ONE), Q16_ONE);
    assert_int_equal(q16_mul(half, half), Q16_ONE / 4);
    assert_int_equal(q16_mul(-half, half), -Q16_ONE / 4);
    /* 1 LSB * 0.5 = 0.5 LSB: tie, away from zero */
    assert_int_equal(q16_mul(1, half), 1);
    assert_int_equal(q16_mul(-1, half), -1);
    assert_int_equal(q16_mul(1, -half), -1);
    /* 3 LSB * 0.5 = 1.5 LSB -> 2, -1.5 -> -2 */
    assert_int_equal(q16_mul(3, half), 2);
    assert_int_equal(q16_mul(-3, half), -2);
    /* 5 LSB * 0.25 = 1.25 -> 1; -1.25 -> -1 (an arithmetic shift would give -2) */
    assert_int_equal(q16_mul(5, Q16_ONE / 4), 1);
    assert_int_equal(q16_mul(-5, Q16_ONE / 4), -1);
    /* 7 LSB * 0.25 = 1.75 -> 2; -1.75 -> -2 (truncation would give -1) */
    assert_int_equal(q16_mul(7, Q16_ONE / 4), 2);
    assert_int_equal(q16_mul(-7, Q16_ONE / 4), -2);
    /* gamma 0.95 = 62259 times -0.04 = -2621: 62259 * -2621 / 65536 = -2489.95 -> -2490 */
    assert_int_equal(q16_mul(62259, -2621), -2490);
    assert_int_equal(q16_mul(-62259, -2621), 2490);
    /* -1 * -1 = 1 */
    assert_int_equal(q16_mul(-Q16_ONE, -Q16_ONE), Q16_ONE);
}

static void test_add_sub_saturate(void **state)
{
    assert_int_equal(q16_add(Q16_MAX, 1), Q16_MAX);
    assert_int_equal(q16_add(Q16_MAX, Q16_MAX), Q16_MAX);
    assert_int_equal(q16_add(Q16_MIN, -1), Q16_MIN);
    assert_int_equal(q16_add(Q16_MIN, Q16_MIN), Q16_MIN);
    assert_int_equal(q16_add(Q16_MAX, 0), Q16_MAX);
    assert_int_equal(q16_add(Q16_MIN, 0), Q16_MIN);
    assert_int_equal(q16_add(Q16_MAX, Q16_MIN), -1);
    assert_int_equal(q16_add(Q16_MAX - 5, 5), Q16_MAX);
    assert_int_equal(q16_add(Q16_MAX - 5, 6), Q16_MAX);
    assert_int_equal(q16_add(-2621, -2621), -5242);

    assert_int_equal(q16_sub(Q16_MIN, 1), Q16_MIN);
    assert_int_equal(q16_sub(Q16_MIN, Q16_MAX), Q16_MIN);
    assert_int_equal(q16_sub(Q16_MAX, -1), Q16_MAX);
    assert_int_equal(q16_sub(Q16_MAX, Q16_MIN), Q16_MAX);
    assert_int_equal(q16_sub(0, Q16_MIN), Q16_MAX); /* -(-32768.0) does not fit */
    assert_int_equal(q16_sub(-1, Q16_MIN), Q16_MAX);
    assert_int_equal(q16_sub(Q16_MIN + 3, 3), Q16_MIN);
    assert_int_equal(q16_sub(5, 7), -2);
}

static void test_mul_saturate(void **state)
{
    const q16_16_t two_hundred = 200 * Q16_ONE;
    /* 200 * 200 = 40000 > 32768 */
    assert_int_equal(q16_mul(two_hundred, two_hundred), Q16_MAX);
    assert_int_equal(q16_mul(-two_hundred, -two_hundred), Q16_MAX);
    assert_int_equal(q16_mul(two_hundred, -two_hundred), Q16_MIN);
    assert_int_equal(q16_mul(-two_hundred, two_hundred), Q16_MIN);
    assert_int_equal(q16_mul(Q16_MIN, Q16_MIN), Q16_MAX);
    assert_int_equal(q16_mul(Q16_MAX, Q16_MAX), Q16_MAX);
    assert_int_equal(q16_mul(Q16_MIN, Q16_MAX), Q16_MIN);
    /* -32768 * -1 = +32768 is one LSB beyond the range */
    assert_int_equal(q16_mul(Q16_MIN, -Q16_ONE), Q16_MAX);
    /* the ends themselves are representable */
    assert_int_equal(q16_mul(Q16_MIN, Q16_ONE), Q16_MIN);
    assert_int_equal(q16_mul(Q16_MAX, Q16_ONE), Q16_MAX);
    /* 181 * 181 = 32761 fits; 182 * 182 = 33124 does not */
    assert_int_equal(q16_mul(181 * Q16_ONE, 181 * Q16_ONE), 32761 * Q16_ONE);
    assert_int_equal(q16_mul(182 * Q16_ONE, 182 * Q16_ONE), Q16_MAX);
    assert_int_equal(q16_mul(-182 * Q16_ONE, 182 * Q16_ONE), Q16_MIN);
}

static void test_sat64(void **state)
{
    assert_int_equal(q16_sat64((int64_t)INT32_MAX + 1), Q16_MAX);
    assert_int_equal(q16_sat64((int64_t)INT32_MIN - 1), Q16_MIN);
    assert_int_equal(q16_sat64(INT64_MAX), Q16_MAX);
    assert_int_equal(q16_sat64(INT64_MIN), Q16_MIN);
    assert_int_equal(q16_sat64(INT32_MAX), Q16_MAX);
    assert_int_equal(q16_sat64(INT32_MIN), Q16_MIN);
    assert_int_equal(q16_sat64(-12345), -12345);
}

static void test_from_double_rounds_to_nearest_ties_away(void **state)
{
    assert_int_equal(q16_from_double(0.0), 0);
    assert_int_equal(q16_from_double(-0.0), 0);
    assert_int_equal(q16_from_double(0.5 / 65536), 1);     /* ties away from zero */
    assert_int_equal(q16_from_double(-0.5 / 65536), -1);
    assert_int_equal(q16_from_double(1.5 / 65536), 2);
    assert_int_equal(q16_from_double(-1.5 / 65536), -2);
    assert_int_equal(q16_from_double(2.5 / 65536), 3);     /* not to even */
    assert_int_equal(q16_from_double(-2.5 / 65536), -3);
    assert_int_equal(q16_from_double(-1.25 / 65536), -1);  /* nearest, not floor */
    assert_int_equal(q16_from_double(1.75 / 65536), 2);    /* nearest, not truncation */
    /* the double just below a half: floor(s + 0.5) would give 1 */
    assert_int_equal(q16_from_double(0.49999999999999994 / 65536), 0);
    assert_int_equal(q16_from_double(-0.49999999999999994 / 65536), 0);
    assert_int_equal(q16_from_double(0.1), 6554);   /* 6553.6 */
    assert_int_equal(q16_from_double(-0.1), -6554);
    assert_int_equal(q16_from_double(-0.04), -2621); /* -2621.44 */
    assert_int_equal(q16_from_double(0.95), 62259);
    assert_int_equal(q16_from_double(1.0), 65536);
}

static void test_from_double_saturates(void **state)
{
    assert_int_equal(q16_from_double(32767.99998), Q16_MAX);            /* 2147483646.69 -> 2^31 - 1 */
    assert_int_equal(q16_from_double(2147483646.5 / 65536), Q16_MAX);   /* rounds up to the top */
    assert_int_equal(q16_from_double(2147483646.49 / 65536), Q16_MAX - 1);
    assert_int_equal(q16_from_double(32768.0), Q16_MAX);                /* 2^31: one over */
    assert_int_equal(q16_from_double(-32768.0), Q16_MIN);               /* exactly the bottom */
    assert_int_equal(q16_from_double(-2147483647.5 / 65536), Q16_MIN);  /* a tie onto the bottom */
    assert_int_equal(q16_from_double(-2147483647.49 / 65536), Q16_MIN + 1);
    assert_int_equal(q16_from_double(-32768.5), Q16_MIN);
    assert_int_equal(q16_from_double(1e9), Q16_MAX);
    assert_int_equal(q16_from_double(-1e9), Q16_MIN);
    assert_int_equal(q16_from_double(1e300), Q16_MAX);
    assert_int_equal(q16_from_double(-1e300), Q16_MIN);
    assert_int_equal(q16_from_double(__builtin_inf()), Q16_MAX);
    assert_int_equal(q16_from_double(-__builtin_inf()), Q16_MIN);
    assert_int_equal(q16_from_double(__builtin_nan("")), 0);
}

static void test_text_is_the_shortest_that_reads_back(void **state)
{
    char b[40];
    q16_text(-2621, b, sizeof b);
    assert_string_equal(b, "-0.04");
    q16_text(62259, b, sizeof b);
    assert_string_equal(b, "0.95");
    q16_text(65536, b, sizeof b);
    assert_string_equal(b, "1");
    q16_text(1, b, sizeof b);
    assert_string_equal(b, "2e-05");
    q16_text(0, b, sizeof b);
    assert_string_equal(b, "0");
    for (int32_t q = -70000; q <= 70000; q += 7) {
        q16_text(q, b, sizeof b);
        assert_int_equal(q16_from_double(strtod(b, NULL)), q);
    }
}

/* The published FNV-1a 32-bit test vectors (Fowler, Noll, Vo). */
static void test_fnv1a32_vectors(void **state)
{
    static const struct { const char *text; uint32_t hash; } v[] = {
        {"", 0x811c9dc5u}, {"a", 0xe40c292cu}, {"b", 0xe70c2de5u}, {"c", 0xe60c2c52u},
        {"foo", 0xa9f37ed7u}, {"foobar", 0xbf9cf968u},
    };
    for (size_t i = 0; i < sizeof v / sizeof v[0]; i++) {
        assert_int_equal(fnv1a32_bytes(FNV1A32_INIT, v[i].text, strlen(v[i].text)), v[i].hash);
    }
    assert_int_equal(FNV1A32_INIT, 0x811c9dc5u);
    /* continuing a hash is hashing the concatenation */
    assert_int_equal(fnv1a32_bytes(fnv1a32_bytes(FNV1A32_INIT, "foo", 3), "bar", 3), 0xbf9cf968u);
    assert_int_equal(fnv1a32_byte(FNV1A32_INIT, 'a'), 0xe40c292cu);
}

static void test_fnv1a32_u32le_is_the_bytes_low_first(void **state)
{
    const uint32_t x = 0x04030201u;
    const uint8_t bytes[4] = {1, 2, 3, 4};
    assert_int_equal(fnv1a32_u32le(FNV1A32_INIT, x), fnv1a32_bytes(FNV1A32_INIT, bytes, 4));
    /* "foob" as the word 0x626f6f66 */
    assert_int_equal(fnv1a32_u32le(FNV1A32_INIT, 0x626f6f66u), fnv1a32_bytes(FNV1A32_INIT, "foob", 4));
    assert_int_not_equal(fnv1a32_u32le(FNV1A32_INIT, 0x01020304u), fnv1a32_u32le(FNV1A32_INIT, x));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_round_shift_ties_away),
        cmocka_unit_test(test_div_round_ties_away),
        cmocka_unit_test(test_mul_rounding),
        cmocka_unit_test(test_add_sub_saturate),
        cmocka_unit_test(test_mul_saturate),
        cmocka_unit_test(test_sat64),
        cmocka_unit_test(test_from_double_rounds_to_nearest_ties_away),
        cmocka_unit_test(test_from_double_saturates),
        cmocka_unit_test(test_text_is_the_shortest_that_reads_back),
        cmocka_unit_test(test_fnv1a32_vectors),
        cmocka_unit_test(test_fnv1a32_u32le_is_the_bytes_low_first),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
