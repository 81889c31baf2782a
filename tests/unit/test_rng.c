/* test_rng.c - xoshiro128++ seeded by splitmix64: reproducibility, pinned
 * outputs, range and uniformity of rng_below, rng_chance_q16.
 *
 * The pinned values come from this independent Python re-implementation
 * (python3, no imports); re-run it to re-derive them:
 *
 *   M64 = (1 << 64) - 1; M32 = (1 << 32) - 1
 *   def splitmix64(state):
 *       state = (state + 0x9E3779B97F4A7C15) & M64
 *       z = state
 *       z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & M64
 *       z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & M64
 *       return state, z ^ (z >> 31)
 *   def rotl(x, k): return ((x << k) | (x >> (32 - k))) & M32
 *   def seed(sd):
 *       st, a = splitmix64(sd); st, b = splitmix64(st)
 *       return [a & M32, a >> 32, b & M32, b >> 32]
 *   def nxt(s):
 *       r = (rotl((s[0] + s[3]) & M32, 7) + s[0]) & M32
 *       t = (s[1] << 9) & M32
 *       s[2] ^= s[0]; s[3] ^= s[1]; s[1] ^= s[2]; s[0] ^= s[3]; s[2] ^= t
 *       s[3] = rotl(s[3], 11)
 *       return r
 *   s = seed(1); print([hex(x) for x in s]); print([hex(nxt(s)) for _ in range(6)])
 *   s = seed(0); print([hex(nxt(s)) for _ in range(3)])
 *   def robot_seed(run, rid):
 *       return splitmix64(run ^ ((0xA5A5F00D12345678 * (rid + 1)) & M64))[1]
 *   print(hex(robot_seed(1, 0)), hex(robot_seed(1, 1)))
 *
 * Output:
 *   ['0x89025cc1', '0x910a2dec', '0x658eec67', '0xbeeb8da1']
 *   ['0x7ff78de4', '0x9a170265', '0xdac127b8', '0x9859e914', '0x4d4b41b3', '0xba2afb67']
 *   ['0x4653daa3', '0x73922b58', '0xb82b4add']
 *   0x9805d7d16c29b875 0x54e10a8921a9138e
 * (splitmix64 from state 1 gives 0x910a2dec89025cc1, the published first
 * value of the reference splitmix64.c.) */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "rng.h"

static void test_pinned_outputs_seed_1(void **state)
{
    rng_t r;
    rng_seed(&r, 1);
    assert_int_equal(r.s[0], 0x89025cc1u);
    assert_int_equal(r.s[1], 0x910a2decu);
    assert_int_equal(r.s[2], 0x658eec67u);
    assert_int_equal(r.s[3], 0xbeeb8da1u);
    static const uint32_t expect[6] = {0x7ff78de4u, 0x9a170265u, 0xdac127b8u,
                                       0x9859e914u, 0x4d4b41b3u, 0xba2afb67u};
    for (int i = 0; i < 6; i++) { assert_int_equal(rng_next(&r), expect[i]); }
}

static void test_pinned_outputs_seed_0(void **state)
{
    rng_t r;
    rng_seed(&r, 0);
    assert_int_equal(rng_next(&r), 0x4653daa3u);
    assert_int_equal(rng_next(&r), 0x73922b58u);
    assert_int_equal(rng_next(&r), 0xb82b4addu);
}

static void test_splitmix64_reference(void **state)
{
    uint64_t sm = 1;
    assert_true(rng_splitmix64(&sm) == UINT64_C(0x910a2dec89025cc1));
    assert_true(sm == 1 + UINT64_C(0x9E3779B97F4A7C15)); /* the state advanced once */
}

static void test_same_seed_same_stream(void **state)
{
    rng_t a, b;
    rng_seed(&a, 123456789);
    rng_seed(&b, 123456789);
    for (int i = 0; i < 10000; i++) { assert_int_equal(rng_next(&a), rng_next(&b)); }
    /* copying the state captures the stream */
    rng_t c = a;
    for (int i = 0; i < 100; i++) { assert_int_equal(rng_next(&a), rng_next(&c)); }
}

static void test_different_seeds_differ(void **state)
{
    /* nearby seeds give unrelated streams: no equal value at equal position */
    for (uint64_t s = 0; s < 16; s++) {
        rng_t a, b;
        rng_seed(&a, s);
        rng_seed(&b, s + 1);
        int same = 0;
        for (int i = 0; i < 64; i++) { same += rng_next(&a) == rng_next(&b); }
        assert_true(same <= 1);
    }
}

static void test_robot_seeds(void **state)
{
    assert_true(rng_robot_seed(1, 0) == UINT64_C(0x9805d7d16c29b875));
    assert_true(rng_robot_seed(1, 1) == UINT64_C(0x54e10a8921a9138e));
    for (uint64_t run = 0; run < 100; run++) {
        uint64_t s0 = rng_robot_seed(run, 0), s1 = rng_robot_seed(run, 1);
        assert_true(s0 != s1);
        assert_true(s0 != run && s1 != run);
        assert_true(rng_robot_seed(run, 0) == s0); /* deterministic */
        assert_true(rng_robot_seed(run + 1, 0) != s0);
        /* and the streams they seed differ */
        rng_t a, b;
        rng_seed(&a, s0);
        rng_seed(&b, s1);
        assert_true(rng_next(&a) != rng_next(&b) || rng_next(&a) != rng_next(&b));
    }
}

/* Chi-square statistic of `draws` values of rng_below(bound) put in `bins`
 * equal-width bins (value * bins / bound). Also checks the range. */
static double chi_square_below(uint64_t seed, uint32_t bound, unsigned bins, unsigned draws)
{
    rng_t r;
    rng_seed(&r, seed);
    unsigned count[16] = {0};
    assert_true(bins <= 16);
    for (unsigned i = 0; i < draws; i++) {
        uint32_t v = rng_below(&r, bound);
        assert_true(v < bound);
        count[(uint64_t)v * bins / bound]++;
    }
    double expect = (double)draws / bins, chi = 0;
    for (unsigned b = 0; b < bins; b++) {
        double d = count[b] - expect;
        chi += d * d / expect;
    }
    return chi;
}

static void test_below_range_and_uniformity(void **state)
{
    /* bound 1: always 0 */
    rng_t r;
    rng_seed(&r, 42);
    for (int i = 0; i < 1000; i++) { assert_int_equal(rng_below(&r, 1), 0); }
    /* Loose bounds, far above the 99.99% quantiles of chi-square with
     * bins - 1 degrees of freedom (15.1, 18.4, 27.9, 42.3); a broken
     * reduction (e.g. 32-bit product, or only a few bits used) is off by
     * thousands. Fixed seeds: deterministic. */
    assert_true(chi_square_below(7, 2, 2, 100000) < 25.0);
    assert_true(chi_square_below(8, 3, 3, 100000) < 30.0);
    assert_true(chi_square_below(9, 7, 7, 100000) < 40.0);
    /* 2^31 + 1: about half the raw draws are rejected; 16 value bins */
    assert_true(chi_square_below(10, UINT32_C(0x80000001), 16, 100000) < 60.0);
    /* a large bound uses the high half of the product: values near its top
     * appear (>= 0x7f000000 is 1/128 of the range: 78 of 10000 expected)
     * and half of them lie at or above 2^30 */
    rng_seed(&r, 11);
    unsigned top = 0, upper = 0;
    for (int i = 0; i < 10000; i++) {
        uint32_t v = rng_below(&r, UINT32_C(0x80000001));
        top += v >= UINT32_C(0x7f000000);
        upper += v >= UINT32_C(0x40000000);
    }
    assert_in_range(top, 40, 120);
    assert_in_range(upper, 4700, 5300);
}

static void test_below_small_bounds_each_value(void **state)
{
    /* every value of [0, bound) appears, none outside */
    static const uint32_t bounds[] = {2, 3, 7};
    for (size_t k = 0; k < sizeof bounds / sizeof bounds[0]; k++) {
        rng_t r;
        rng_seed(&r, 1000 + k);
        unsigned seen[7] = {0};
        for (int i = 0; i < 1000; i++) {
            uint32_t v = rng_below(&r, bounds[k]);
            assert_true(v < bounds[k]);
            seen[v]++;
        }
        for (uint32_t v = 0; v < bounds[k]; v++) { assert_true(seen[v] > 0); }
    }
}

static void test_chance_q16(void **state)
{
    rng_t r, copy;
    rng_seed(&r, 5);
    for (int i = 0; i < 20000; i++) { assert_false(rng_chance_q16(&r, 0)); }
    for (int i = 0; i < 20000; i++) { assert_true(rng_chance_q16(&r, 65536)); }
    unsigned hits = 0;
    for (int i = 0; i < 100000; i++) { hits += (unsigned)rng_chance_q16(&r, 32768); }
    /* 50000 expected, sd 158 */
    assert_in_range(hits, 49000, 51000);
    hits = 0;
    for (int i = 0; i < 100000; i++) { hits += (unsigned)rng_chance_q16(&r, 58982); } /* 0.9 */
    /* 89999 expected, sd 95 */
    assert_in_range(hits, 89500, 90500);
    /* exactly one draw per call, whatever p */
    static const int32_t ps[] = {0, 1, 32768, 65535, 65536};
    for (size_t k = 0; k < sizeof ps / sizeof ps[0]; k++) {
        copy = r;
        uint32_t raw = rng_next(&copy);
        int got = rng_chance_q16(&r, ps[k]);
        assert_memory_equal(&r, &copy, sizeof r);
        assert_int_equal(got, (int32_t)(raw >> 16) < ps[k]);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_pinned_outputs_seed_1),
        cmocka_unit_test(test_pinned_outputs_seed_0),
        cmocka_unit_test(test_splitmix64_reference),
        cmocka_unit_test(test_same_seed_same_stream),
        cmocka_unit_test(test_different_seeds_differ),
        cmocka_unit_test(test_robot_seeds),
        cmocka_unit_test(test_below_range_and_uniformity),
        cmocka_unit_test(test_below_small_bounds_each_value),
        cmocka_unit_test(test_chance_q16),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
