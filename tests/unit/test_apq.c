/* test_apq.c - the firmware Adaptive Play Q-learning agent (section III),
 * built for the 5x5 map: APQ_NUM_CELLS 25, APQ_GAMMA_Q16 62259 (0.95),
 * ROM from build/maps/5x5/apq_rom.c.
 *
 * 5x5 cells: index y * 5 + x. Robot 0 starts at 16 (1,3), goal 8 (3,1);
 * robot 1 starts at 18 (3,3), goal 6 (1,1). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "apq.h"

static apq_agent_t agent, saved;

static apq_params_t params(uint8_t informed)
{
    apq_params_t p = {.alpha0 = 32768, .alpha_decay_trials = 0, .epsilon0 = 0, .epsilon_decay_trials = 0,
                      .sample_len = 4, .informed = informed};
    return p;
}

static void init(uint8_t robot, uint8_t informed)
{
    apq_params_t p = params(informed);
    assert_int_equal(apq_init(&agent, robot, &p, 1234), APQ_OK);
}

/* History entry k (0 = newest) as documented: newest in the low 2 bits. */
static unsigned entry(const apq_agent_t *a, uint32_t s, unsigned k)
{
    return (a->hist_bits[s] >> (2 * k)) & 3u;
}

static void set_row(uint32_t s, int a, q16_16_t b0, q16_16_t b1, q16_16_t b2, q16_16_t b3)
{
    agent.q[s][a][0] = b0;
    agent.q[s][a][1] = b1;
    agent.q[s][a][2] = b2;
    agent.q[s][a][3] = b3;
}

static apq_obs_t obs_make(uint8_t mode, uint8_t flags, uint16_t p0, uint16_t p1, uint8_t a0, uint8_t a1,
                          q16_16_t r0, q16_16_t r1, uint32_t trial)
{
    apq_obs_t o;
    memset(&o, 0, sizeof o);
    o.trial = trial;
    o.mode = mode;
    o.flags = flags;
    o.pos[0] = p0;
    o.pos[1] = p1;
    o.last_action[0] = a0;
    o.last_action[1] = a1;
    o.reward[0] = r0;
    o.reward[1] = r1;
    return o;
}

/* ---- init ---------------------------------------------------------------- */

static void test_sizes_and_config(void **state)
{
    assert_int_equal(APQ_NUM_CELLS, 25);
    assert_int_equal(APQ_NUM_STATES, 625);
    assert_int_equal(APQ_GAMMA_Q16, 62259); /* round(0.95 * 65536) = round(62259.2) */
    assert_true(sizeof(apq_agent_t) <= APQ_AGENT_BUDGET_BYTES);
    assert_int_equal(apq_joint_state(0, 0), 0);
    assert_int_equal(apq_joint_state(16, 18), 16 * 25 + 18);
    assert_int_equal(apq_joint_state(24, 24), 624);
}

static void test_init_informed_is_equation_6(void **state)
{
    for (uint8_t robot = 0; robot < APQ_NUM_ROBOTS; robot++) {
        init(robot, 1);
        assert_int_equal(agent.robot_id, robot);
        int nonzero = 0;
        for (uint16_t p0 = 0; p0 < APQ_NUM_CELLS; p0++) {
            for (uint16_t p1 = 0; p1 < APQ_NUM_CELLS; p1++) {
                uint32_t s = apq_joint_state(p0, p1);
                uint16_t own = robot == 0 ? p0 : p1;
                for (int a = 0; a < APQ_NUM_ACTIONS; a++) {
                    for (int b = 0; b < APQ_NUM_ACTIONS; b++) {
                        assert_int_equal(agent.q[s][a][b], apq_rom_single_q[robot][own][a]);
                        nonzero += agent.q[s][a][b] != 0;
                    }
                }
                assert_int_equal(agent.hist_len[s], 0);
                assert_int_equal(agent.hist_bits[s], 0);
            }
        }
        /* every cell but the goal is negative: 24 cells * 25 * 16 entries */
        assert_int_equal(nonzero, 24 * 25 * 16);
        assert_int_equal(agent.updates, 0);
        assert_int_equal(agent.have_prev, 0);
    }
    /* spot values (from the generated ROM): robot 0 at its start (cell 16)
     * heads N or E: {-10659, -14720, -14720, -10659}; robot 1 at its start
     * (18) heads N or W: {-10659, -14720, -10659, -14720}. */
    init(0, 1);
    uint32_t s = apq_joint_state(16, 18);
    assert_int_equal(agent.q[s][APQ_ACTION_N][2], -10659);
    assert_int_equal(agent.q[s][APQ_ACTION_S][0], -14720);
    init(1, 1);
    assert_int_equal(agent.q[s][APQ_ACTION_W][3], -10659);
    assert_int_equal(agent.q[s][APQ_ACTION_E][1], -14720);
    /* at its own goal a robot's Q is 0 whatever the other's cell */
    assert_int_equal(agent.q[apq_joint_state(3, 6)][APQ_ACTION_S][1], 0);
}

static void test_init_uninformed_is_zero(void **state)
{
    memset(&agent, 0x5a, sizeof agent); /* init must clear everything */
    init(1, 0);
    for (uint32_t s = 0; s < APQ_NUM_STATES; s++) {
        for (int a = 0; a < APQ_NUM_ACTIONS; a++) {
            for (int b = 0; b < APQ_NUM_ACTIONS; b++) { assert_int_equal(agent.q[s][a][b], 0); }
        }
        assert_int_equal(agent.hist_len[s], 0);
    }
    assert_int_equal(agent.updates, 0);
    assert_int_equal(agent.invalid_obs, 0);
    assert_int_equal(agent.action_mismatches, 0);
    assert_int_equal(agent.have_prev, 0);
    /* the RNG is seeded from the seed given */
    rng_t r;
    rng_seed(&r, 1234);
    assert_memory_equal(&agent.rng, &r, sizeof r);
}

static void test_params_check(void **state)
{
    apq_params_t p = params(1);
    assert_int_equal(apq_params_check(&p), APQ_OK);
    p.alpha0 = Q16_ONE;     assert_int_equal(apq_params_check(&p), APQ_OK);
    p.alpha0 = 1;           assert_int_equal(apq_params_check(&p), APQ_OK);
    p.alpha0 = 0;           assert_int_equal(apq_params_check(&p), APQ_ERR_PARAM);
    p.alpha0 = -1;          assert_int_equal(apq_params_check(&p), APQ_ERR_PARAM);
    p.alpha0 = Q16_ONE + 1; assert_int_equal(apq_params_check(&p), APQ_ERR_PARAM);
    p = params(1);
    p.epsilon0 = 0;           assert_int_equal(apq_params_check(&p), APQ_OK);
    p.epsilon0 = Q16_ONE;     assert_int_equal(apq_params_check(&p), APQ_OK);
    p.epsilon0 = -1;          assert_int_equal(apq_params_check(&p), APQ_ERR_PARAM);
    p.epsilon0 = Q16_ONE + 1; assert_int_equal(apq_params_check(&p), APQ_ERR_PARAM);
    p = params(1);
    p.sample_len = 1;                   assert_int_equal(apq_params_check(&p), APQ_OK);
    p.sample_len = APQ_HISTORY_LEN;     assert_int_equal(apq_params_check(&p), APQ_OK);
    p.sample_len = 0;                   assert_int_equal(apq_params_check(&p), APQ_ERR_PARAM);
    p.sample_len = APQ_HISTORY_LEN + 1; assert_int_equal(apq_params_check(&p), APQ_ERR_PARAM);
    p = params(1);
    p.informed = 0; assert_int_equal(apq_params_check(&p), APQ_OK);
    p.informed = 2; assert_int_equal(apq_params_check(&p), APQ_ERR_PARAM);
    /* apq_init refuses bad params and a robot id other than 0 and 1 */
    p = params(1);
    p.alpha0 = 0;
    assert_int_equal(apq_init(&agent, 0, &p, 1), APQ_ERR_PARAM);
    p = params(1);
    assert_int_equal(apq_init(&agent, 2, &p, 1), APQ_ERR_PARAM);
    assert_int_equal(apq_init(&agent, 1, &p, 1), APQ_OK);
}

/* ---- history ----------------------------------------------------------------- */

static void test_history_push_saturates_newest_first(void **state)
{
    init(0, 0);
    const uint32_t s = 77;
    static const uint8_t pushed[10] = {0, 1, 2, 3, 0, 1, 2, 3, 3, 2};
    for (unsigned i = 0; i < 10; i++) {
        apq_history_push(&agent, s, pushed[i]);
        unsigned expect_len = i + 1 < APQ_HISTORY_LEN ? i + 1 : APQ_HISTORY_LEN;
        assert_int_equal(agent.hist_len[s], expect_len);
        assert_int_equal(entry(&agent, s, 0), pushed[i]); /* newest first */
    }
    assert_int_equal(APQ_HISTORY_LEN, 8);
    /* newest first: the last 8 pushed, reversed: 2 3 3 2 1 0 3 2 */
    static const unsigned expect[8] = {2, 3, 3, 2, 1, 0, 3, 2};
    for (unsigned k = 0; k < 8; k++) { assert_int_equal(entry(&agent, s, k), expect[k]); }
    uint32_t c[4];
    assert_int_equal(apq_history_counts(&agent, s, c), 8);
    assert_int_equal(c[0], 1);
    assert_int_equal(c[1], 1);
    assert_int_equal(c[2], 3);
    assert_int_equal(c[3], 3);
    /* other states untouched */
    assert_int_equal(agent.hist_len[s - 1], 0);
    assert_int_equal(agent.hist_len[s + 1], 0);
    assert_int_equal(agent.hist_bits[s + 1], 0);
}

static void test_history_counts(void **state)
{
    init(0, 0);
    uint32_t c[4] = {9, 9, 9, 9};
    /* empty: uniform 1s, total 4 */
    assert_int_equal(apq_history_counts(&agent, 5, c), 4);
    for (int b = 0; b < 4; b++) { assert_int_equal(c[b], 1); }
    apq_history_push(&agent, 5, 1);
    apq_history_push(&agent, 5, 3);
    apq_history_push(&agent, 5, 1);
    assert_int_equal(apq_history_counts(&agent, 5, c), 3);
    assert_int_equal(c[0], 0);
    assert_int_equal(c[1], 2);
    assert_int_equal(c[2], 0);
    assert_int_equal(c[3], 1);
    /* one entry only: no uniform prior mixed in */
    apq_history_push(&agent, 6, 0);
    assert_int_equal(apq_history_counts(&agent, 6, c), 1);
    assert_int_equal(c[0], 1);
    assert_int_equal(c[1] + c[2] + c[3], 0);
}

static void test_history_sample_without_replacement(void **state)
{
    init(0, 0);
    agent.params.sample_len = 4;
    const uint32_t s = 100;
    /* history: one 3 and seven 0s */
    apq_history_push(&agent, s, 3);
    for (int i = 0; i < 7; i++) { apq_history_push(&agent, s, 0); }
    unsigned with_three = 0;
    const unsigned n = 4000;
    for (unsigned i = 0; i < n; i++) {
        uint32_t c[4];
        assert_int_equal(apq_history_sample(&agent, s, c), 4);
        assert_int_equal(c[0] + c[1] + c[2] + c[3], 4);
        /* distinct entries: at most the one 3 (with replacement, 2 or more 3s
         * would come up in about 8% of the samples) */
        assert_true(c[3] <= 1);
        assert_int_equal(c[1] + c[2], 0);
        with_three += c[3];
    }
    /* the single 3 is in a sample of 4 out of 8 with probability 1/2:
     * 2000 expected, sd 32 */
    assert_in_range(with_three, 1800, 2200);

    /* mixed history 0,1,2,3,0,1,2,3: every count <= its history count (2) */
    init(0, 0);
    agent.params.sample_len = 6;
    for (int i = 0; i < 8; i++) { apq_history_push(&agent, s, (uint8_t)(i & 3)); }
    for (unsigned i = 0; i < 1000; i++) {
        uint32_t c[4];
        assert_int_equal(apq_history_sample(&agent, s, c), 6);
        assert_int_equal(c[0] + c[1] + c[2] + c[3], 6);
        for (int b = 0; b < 4; b++) { assert_true(c[b] <= 2); }
    }
}

static void test_history_sample_short_history(void **state)
{
    init(0, 0);
    agent.params.sample_len = 4;
    uint32_t c[4], full[4];
    /* empty: uniform 1s like the counts */
    assert_int_equal(apq_history_sample(&agent, 9, c), 4);
    for (int b = 0; b < 4; b++) { assert_int_equal(c[b], 1); }
    /* shorter than l: the whole history */
    apq_history_push(&agent, 9, 2);
    apq_history_push(&agent, 9, 2);
    apq_history_push(&agent, 9, 1);
    assert_int_equal(apq_history_sample(&agent, 9, c), 3);
    apq_history_counts(&agent, 9, full);
    assert_memory_equal(c, full, sizeof c);
    assert_int_equal(c[2], 2);
    assert_int_equal(c[1], 1);
    /* exactly l: the whole history as well */
    apq_history_push(&agent, 9, 0);
    assert_int_equal(apq_history_sample(&agent, 9, c), 4);
    apq_history_counts(&agent, 9, full);
    assert_memory_equal(c, full, sizeof c);
    /* l = APQ_HISTORY_LEN with a full history: always the full counts */
    agent.params.sample_len = APQ_HISTORY_LEN;
    for (int i = 0; i < 8; i++) { apq_history_push(&agent, 9, (uint8_t)(i % 3)); }
    apq_history_counts(&agent, 9, full);
    for (int i = 0; i < 20; i++) {
        assert_int_equal(apq_history_sample(&agent, 9, c), APQ_HISTORY_LEN);
        assert_memory_equal(c, full, sizeof c);
    }
}

/* ---- best reply and V ------------------------------------------------------- */

static void test_best_reply_max_expected_utility(void **state)
{
    init(0, 0);
    const uint32_t s = 200;
    set_row(s, 0, 0, -100, -100, -100);
    set_row(s, 1, -50, -50, -50, -50);
    set_row(s, 2, -1000, -1000, -1000, -1000);
    set_row(s, 3, -100, -100, 0, -1000);
    uint32_t c[4] = {1, 0, 0, 0};
    /* EU = 0, -50, -1000, -100 -> 0 */
    assert_int_equal(apq_best_reply(&agent, s, c, NULL), 0);
    c[0] = 0; c[1] = 1;
    /* EU = -100, -50, -1000, -100 -> 1 */
    assert_int_equal(apq_best_reply(&agent, s, c, NULL), 1);
    c[1] = 0; c[2] = 3;
    /* EU = -300, -150, -3000, 0 -> 3 */
    assert_int_equal(apq_best_reply(&agent, s, c, NULL), 3);
    c[0] = 2; c[1] = 0; c[2] = 1; c[3] = 1;
    /* EU: a0 = 0 -100 -100 = -200, a1 = -200, a2 = -4000, a3 = -200 -0 -1000 = -1200
     * tie a0/a1 -> lowest without rng */
    assert_int_equal(apq_best_reply(&agent, s, c, NULL), 0);
    /* the counts weight the values: large values do not overflow 32 bits */
    set_row(s, 0, -2000000000, 0, 0, 0);
    set_row(s, 1, -1500000000, -1500000000, 0, 0);
    c[0] = 8; c[1] = 0; c[2] = 0; c[3] = 0;
    /* EU a0 = 8 * -2e9 = -1.6e10 (beyond 32 bits), a1 = -1.2e10, a2 = -8000, a3 = -800 -> 3 */
    assert_int_equal(apq_best_reply(&agent, s, c, NULL), 3);
}

static void test_best_reply_ties(void **state)
{
    init(0, 0);
    const uint32_t s = 201;
    set_row(s, 0, -10, -10, -10, -10);
    set_row(s, 1, -3, -3, -3, -3);
    set_row(s, 2, -11, -10, -10, -10);
    set_row(s, 3, -3, -3, -3, -3);
    uint32_t c[4] = {1, 1, 1, 1};
    /* no rng: lowest of the tied 1 and 3 */
    assert_int_equal(apq_best_reply(&agent, s, c, NULL), 1);
    rng_t r;
    rng_seed(&r, 99);
    rng_t before = r;
    unsigned seen[4] = {0};
    for (int i = 0; i < 400; i++) { seen[apq_best_reply(&agent, s, c, &r)]++; }
    assert_int_equal(seen[0], 0);
    assert_int_equal(seen[2], 0);
    /* uniform over the two: 200 each expected, sd 10 */
    assert_in_range(seen[1], 150, 250);
    assert_in_range(seen[3], 150, 250);
    assert_memory_not_equal(&r, &before, sizeof r);
    /* all four tied: all seen */
    init(0, 0);
    memset(seen, 0, sizeof seen);
    for (int i = 0; i < 400; i++) { seen[apq_best_reply(&agent, s, c, &r)]++; }
    for (int a = 0; a < 4; a++) { assert_in_range(seen[a], 60, 140); }
    assert_int_equal(apq_best_reply(&agent, s, c, NULL), 0);
}

static void test_state_value(void **state)
{
    init(0, 0);
    /* empty history: uniform weights, total 4.
     * a0: (-1 -2 -3 -4) / 4 = -2.5 -> -3 (ties away from zero; truncation -2)
     * a1..a3: -5 */
    const uint32_t s = 300;
    set_row(s, 0, -1, -2, -3, -4);
    set_row(s, 1, -5, -5, -5, -5);
    set_row(s, 2, -5, -5, -5, -5);
    set_row(s, 3, -5, -5, -5, -5);
    assert_int_equal(apq_state_value(&agent, s), -3);
    /* history 0,0,2 -> counts {2,0,1,0}, total 3:
     * a0: 2*-3000 + -9000 = -15000 -> -5000
     * a1: 2*-4000 + -4001 = -12001 -> -4000.33 -> -4000 (a floor would give -4001)
     * a2, a3: -20000
     * (with uniform weights instead, a1 would be -2000.25 -> -2000) */
    const uint32_t t = 301;
    set_row(t, 0, -3000, -7, -9000, -7);
    set_row(t, 1, -4000, 0, -4001, 0);
    set_row(t, 2, -20000, -20000, -20000, -20000);
    set_row(t, 3, -20000, -20000, -20000, -20000);
    apq_history_push(&agent, t, 0);
    apq_history_push(&agent, t, 0);
    apq_history_push(&agent, t, 2);
    assert_int_equal(apq_state_value(&agent, t), -4000);
    /* history {1}: a1 = 0 is best */
    const uint32_t u = 302;
    set_row(u, 0, -3000, -7, -9000, -7);
    set_row(u, 1, -4000, 0, -4001, 0);
    apq_history_push(&agent, u, 1);
    assert_int_equal(apq_state_value(&agent, u), 0);
    /* informed robot 0, empty history: V = max over own actions of the ROM
     * row of its own cell; at (16, 18) that is -10659 */
    init(0, 1);
    assert_int_equal(apq_state_value(&agent, apq_joint_state(16, 18)), -10659);
    for (uint16_t p0 = 0; p0 < APQ_NUM_CELLS; p0++) {
        q16_16_t best = apq_rom_single_q[0][p0][0];
        for (int a = 1; a < 4; a++) {
            if (apq_rom_single_q[0][p0][a] > best) { best = apq_rom_single_q[0][p0][a]; }
        }
        assert_int_equal(apq_state_value(&agent, apq_joint_state(p0, 3)), best);
    }
}

/* ---- update -------------------------------------------------------------------- */

static void test_update_terminal(void **state)
{
    init(0, 0);
    /* q = 0, r = -2621, alpha 0.5: delta = round(-1310.5) = -1311 */
    apq_update(&agent, 10, 1, 2, -2621, 11, 1, 32768);
    assert_int_equal(agent.q[10][1][2], -1311);
    assert_int_equal(agent.updates, 1);
    /* again: diff = -2621 + 1311 = -1310, delta = -655 -> -1966 */
    apq_update(&agent, 10, 1, 2, -2621, 11, 1, 32768);
    assert_int_equal(agent.q[10][1][2], -1966);
    assert_int_equal(agent.updates, 2);
    /* terminal ignores V(s'): make V(11) very negative, the result is the same
     * as with V = 0 */
    for (int a = 0; a < 4; a++) { set_row(11, a, -30000, -30000, -30000, -30000); }
    agent.q[12][0][0] = 0;
    apq_update(&agent, 12, 0, 0, -2621, 11, 1, 32768);
    assert_int_equal(agent.q[12][0][0], -1311);
    /* alpha 1: the target itself; positive diff rounds too: q=-5000, r=-2621,
     * alpha 0.3 (19661): diff 2379 * 19661 / 65536 = 713.7 -> 714 -> -4286 */
    agent.q[13][3][3] = -5000;
    apq_update(&agent, 13, 3, 3, -2621, 11, 1, Q16_ONE);
    assert_int_equal(agent.q[13][3][3], -2621);
    agent.q[13][3][3] = -5000;
    apq_update(&agent, 13, 3, 3, -2621, 11, 1, 19661);
    assert_int_equal(agent.q[13][3][3], -4286);
}

static void test_update_non_terminal(void **state)
{
    init(0, 0);
    /* V(s') = -10000 (every entry -10000, uniform weights).
     * gamma * V = 62259 * -10000 / 65536 = -9499.97 -> -9500
     * target = -2621 - 9500 = -12121; q = -5000: diff -7121,
     * delta = -7121 / 2 = -3560.5 -> -3561 (away from zero); q = -8561 */
    const uint32_t s = 50, next = 51;
    for (int a = 0; a < 4; a++) { set_row(next, a, -10000, -10000, -10000, -10000); }
    agent.q[s][2][1] = -5000;
    apq_update(&agent, s, 2, 1, -2621, next, 0, 32768);
    assert_int_equal(agent.q[s][2][1], -8561);
    /* only that entry changed */
    assert_int_equal(agent.q[s][2][0], 0);
    assert_int_equal(agent.q[s][1][1], 0);
    /* V(s') from the history 0,0,2 of s' (see test_state_value): -4000.
     * gamma * V = 62259 * -4000 / 65536 = -3799.99 -> -3800; target -6421;
     * q = 0, alpha 0.3 (19661): -6421 * 19661 / 65536 = -1926.32 -> -1926 */
    const uint32_t t = 301;
    set_row(t, 0, -3000, -7, -9000, -7);
    set_row(t, 1, -4000, 0, -4001, 0);
    set_row(t, 2, -20000, -20000, -20000, -20000);
    set_row(t, 3, -20000, -20000, -20000, -20000);
    apq_history_push(&agent, t, 0);
    apq_history_push(&agent, t, 0);
    apq_history_push(&agent, t, 2);
    apq_update(&agent, 60, 0, 3, -2621, t, 0, 19661);
    assert_int_equal(agent.q[60][0][3], -1926);
    assert_int_equal(agent.updates, 2);
    /* the update saturates instead of wrapping */
    agent.q[61][0][0] = Q16_MIN + 10;
    apq_update(&agent, 61, 0, 0, Q16_MIN, 61, 1, Q16_ONE);
    assert_int_equal(agent.q[61][0][0], Q16_MIN);
}

static void test_schedule(void **state)
{
    /* D = 0: constant */
    assert_int_equal(apq_schedule(32768, 0, 0), 32768);
    assert_int_equal(apq_schedule(32768, 0, 1000000), 32768);
    /* x0 * D / (D + t) */
    assert_int_equal(apq_schedule(32768, 2000, 0), 32768);
    assert_int_equal(apq_schedule(32768, 2000, 2000), 16384);
    assert_int_equal(apq_schedule(32768, 2000, 1000), 21845); /* 21845.33 */
    assert_int_equal(apq_schedule(32768, 2000, 1), 32752);    /* 32751.62 */
    assert_int_equal(apq_schedule(6554, 500, 500), 3277);
    assert_int_equal(apq_schedule(6554, 500, 250), 4369);     /* 4369.33 */
    assert_int_equal(apq_schedule(3, 1, 1), 2);               /* 1.5 -> 2 */
    assert_int_equal(apq_schedule(Q16_ONE, 1, 65535), 1);     /* 65536 / 65536 */
    assert_int_equal(apq_schedule(Q16_ONE, 1, 131072), 0);    /* 0.49998 -> 0 */
    /* large trial counts do not overflow */
    assert_int_equal(apq_schedule(Q16_ONE, 4000000000u, 4000000000u), 32768);
    assert_int_equal(apq_schedule(0, 100, 5), 0);
}

/* ---- apq_step ---------------------------------------------------------------- */

static void test_step_trial_start_then_one_update(void **state)
{
    init(0, 0);
    uint32_t c0 = apq_q_checksum(&agent);
    apq_obs_t o = obs_make(APQ_MODE_LEARN, APQ_FLAG_TRIAL_START, 16, 18, 0xFF, 0xFF, 0, 0, 0);
    uint8_t a = apq_step(&agent, &o);
    assert_true(a < APQ_NUM_ACTIONS);
    assert_int_equal(agent.updates, 0);
    assert_int_equal(apq_q_checksum(&agent), c0);
    assert_int_equal(agent.have_prev, 1);
    assert_int_equal(agent.prev_state, apq_joint_state(16, 18));
    assert_int_equal(agent.prev_action, a);
    for (uint32_t s = 0; s < APQ_NUM_STATES; s++) { assert_int_equal(agent.hist_len[s], 0); }

    memcpy(&saved, &agent, sizeof agent);
    /* next observation: the other robot played W (2), reward -2621.
     * V(s') = 0 (uninformed), target -2621, delta round(-1310.5) = -1311 */
    o = obs_make(APQ_MODE_LEARN, 0, 11, 17, a, APQ_ACTION_W, -2621, -2621, 0);
    uint8_t a2 = apq_step(&agent, &o);
    assert_true(a2 < APQ_NUM_ACTIONS);
    assert_int_equal(agent.updates, 1);
    const uint32_t s0 = apq_joint_state(16, 18);
    assert_int_equal(agent.q[s0][a][APQ_ACTION_W], -1311);
    /* nothing else in the table changed */
    agent.q[s0][a][APQ_ACTION_W] = 0;
    assert_memory_equal(agent.q, saved.q, sizeof agent.q);
    agent.q[s0][a][APQ_ACTION_W] = -1311;
    /* the other's action went into the history of s0, nowhere else */
    assert_int_equal(agent.hist_len[s0], 1);
    assert_int_equal(entry(&agent, s0, 0), APQ_ACTION_W);
    for (uint32_t s = 0; s < APQ_NUM_STATES; s++) {
        if (s != s0) { assert_int_equal(agent.hist_len[s], 0); }
    }
    assert_int_equal(agent.action_mismatches, 0);
    assert_int_equal(agent.prev_state, apq_joint_state(11, 17));
    assert_int_equal(agent.prev_action, a2);
}

static void test_step_informed_update_robot1(void **state)
{
    /* robot 1 informed, epsilon 0: at (16, 18) its ROM row (cell 18) is
     * {-10659, -14720, -10659, -14720}: N or W. */
    init(1, 1);
    apq_obs_t o = obs_make(APQ_MODE_LEARN, APQ_FLAG_TRIAL_START, 16, 18, 0, 0, 0, 0, 0);
    uint8_t a = apq_step(&agent, &o);
    assert_true(a == APQ_ACTION_N || a == APQ_ACTION_W);
    /* force N for a fixed expectation, robot 0 played N too */
    agent.prev_action = APQ_ACTION_N;
    /* s' = (11, 13). V(s') = max of ROM row of cell 13 {-8217, -12515, -8217, -12515} = -8217.
     * gamma V = 62259 * -8217 / 65536 = -7806.12 -> -7806; target = -2621 - 7806 = -10427
     * q = -10659: diff 232, delta 116 -> -10543 */
    o = obs_make(APQ_MODE_LEARN, 0, 11, 13, APQ_ACTION_N, APQ_ACTION_N, -2621, -2621, 0);
    apq_step(&agent, &o);
    const uint32_t s0 = apq_joint_state(16, 18);
    assert_int_equal(agent.q[s0][APQ_ACTION_N][APQ_ACTION_N], -10543);
    /* robot 1's own action is the first index, robot 0's the second */
    assert_int_equal(agent.q[s0][APQ_ACTION_N][APQ_ACTION_S], -10659);
    assert_int_equal(agent.updates, 1);
    assert_int_equal(entry(&agent, s0, 0), APQ_ACTION_N);
    /* it learned from reward[1], not reward[0]: repeat with different rewards */
    init(1, 1);
    apq_step(&agent, &(apq_obs_t){.mode = APQ_MODE_LEARN, .flags = APQ_FLAG_TRIAL_START, .pos = {16, 18}});
    agent.prev_action = APQ_ACTION_N;
    o = obs_make(APQ_MODE_LEARN, 0, 11, 13, APQ_ACTION_W, APQ_ACTION_N, -6554, -2621, 0);
    apq_step(&agent, &o);
    assert_int_equal(agent.q[s0][APQ_ACTION_N][APQ_ACTION_W], -10543);
}

static void test_step_alpha_follows_trial(void **state)
{
    /* alpha0 = 1, D = 1: alpha = 1 at trial 0, 0.5 at trial 1 */
    apq_params_t p = params(0);
    p.alpha0 = Q16_ONE;
    p.alpha_decay_trials = 1;
    assert_int_equal(apq_init(&agent, 0, &p, 1), APQ_OK);
    apq_obs_t o = obs_make(APQ_MODE_LEARN, APQ_FLAG_TRIAL_START, 16, 18, 0, 0, 0, 0, 0);
    uint8_t a = apq_step(&agent, &o);
    o = obs_make(APQ_MODE_LEARN, APQ_FLAG_TRIAL_END | APQ_FLAG_GOAL, 8, 6, a, 1, -2621, -2621, 0);
    assert_int_equal(apq_step(&agent, &o), APQ_ACTION_NONE);
    assert_int_equal(agent.q[apq_joint_state(16, 18)][a][1], -2621);
    o = obs_make(APQ_MODE_LEARN, APQ_FLAG_TRIAL_START, 16, 17, 0, 0, 0, 0, 1);
    a = apq_step(&agent, &o);
    o = obs_make(APQ_MODE_LEARN, APQ_FLAG_TRIAL_END | APQ_FLAG_GOAL, 8, 6, a, 1, -2621, -2621, 1);
    apq_step(&agent, &o);
    assert_int_equal(agent.q[apq_joint_state(16, 17)][a][1], -1311);
}

static void test_step_trial_end(void **state)
{
    init(0, 0);
    const uint32_t sn = apq_joint_state(8, 6);
    for (int a = 0; a < 4; a++) { set_row(sn, a, -10000, -10000, -10000, -10000); }
    /* TRIAL_END | GOAL: terminal, target = reward = -2621 -> -1311 */
    apq_obs_t o = obs_make(APQ_MODE_LEARN, APQ_FLAG_TRIAL_START, 7, 11, 0, 0, 0, 0, 0);
    uint8_t a = apq_step(&agent, &o);
    o = obs_make(APQ_MODE_LEARN, APQ_FLAG_TRIAL_END | APQ_FLAG_GOAL, 8, 6, a, APQ_ACTION_N, -2621, -2621, 0);
    assert_int_equal(apq_step(&agent, &o), APQ_ACTION_NONE);
    assert_int_equal(agent.updates, 1);
    assert_int_equal(agent.q[apq_joint_state(7, 11)][a][APQ_ACTION_N], -1311);
    assert_int_equal(agent.have_prev, 0);
    /* TRIAL_END without GOAL (step cap): not terminal, V(s') = -10000:
     * target -12121, q 0 -> round(-6060.5) = -6061 */
    o = obs_make(APQ_MODE_LEARN, APQ_FLAG_TRIAL_START, 12, 13, 0, 0, 0, 0, 0);
    a = apq_step(&agent, &o);
    o = obs_make(APQ_MODE_LEARN, APQ_FLAG_TRIAL_END, 8, 6, a, APQ_ACTION_E, -2621, -2621, 0);
    assert_int_equal(apq_step(&agent, &o), APQ_ACTION_NONE);
    assert_int_equal(agent.updates, 2);
    assert_int_equal(agent.q[apq_joint_state(12, 13)][a][APQ_ACTION_E], -6061);
    /* after TRIAL_END nothing is pending: a stray observation learns nothing */
    o = obs_make(APQ_MODE_LEARN, 0, 3, 4, 0, 0, -2621, -2621, 0);
    assert_true(apq_step(&agent, &o) < APQ_NUM_ACTIONS);
    assert_int_equal(agent.updates, 2);
    /* a TRIAL_START while a step is pending does not learn either */
    o = obs_make(APQ_MODE_LEARN, APQ_FLAG_TRIAL_START, 16, 18, 0, 0, 0, 0, 0);
    apq_step(&agent, &o);
    assert_int_equal(agent.updates, 2);
}

static void test_step_eval_no_learning_no_random(void **state)
{
    init(0, 1);
    /* one learning step pending, then evaluation observations */
    apq_obs_t o = obs_make(APQ_MODE_LEARN, APQ_FLAG_TRIAL_START, 16, 18, 0, 0, 0, 0, 0);
    apq_step(&agent, &o);
    const uint32_t se = apq_joint_state(11, 13);
    set_row(se, APQ_ACTION_E, -1, -1, -1, -1); /* the best action at (11, 13) */
    memcpy(&saved, &agent, sizeof agent);
    uint32_t c0 = apq_q_checksum(&agent);
    o = obs_make(APQ_MODE_EVAL, APQ_FLAG_TRIAL_START, 16, 18, 0, 0, 0, 0, 5);
    /* ROM row of cell 16 {-10659, -14720, -14720, -10659}: N and E tie -> N */
    for (int i = 0; i < 5; i++) { assert_int_equal(apq_step(&agent, &o), APQ_ACTION_N); }
    o = obs_make(APQ_MODE_EVAL, 0, 11, 13, APQ_ACTION_N, APQ_ACTION_N, -2621, -2621, 5);
    assert_int_equal(apq_step(&agent, &o), APQ_ACTION_E);
    o = obs_make(APQ_MODE_EVAL, APQ_FLAG_TRIAL_END | APQ_FLAG_GOAL, 8, 6, APQ_ACTION_E, APQ_ACTION_N, -2621,
                 -2621, 5);
    assert_int_equal(apq_step(&agent, &o), APQ_ACTION_NONE);
    assert_int_equal(agent.updates, 0);
    assert_int_equal(apq_q_checksum(&agent), c0);
    assert_memory_equal(&agent.rng, &saved.rng, sizeof agent.rng);
    assert_memory_equal(agent.q, saved.q, sizeof agent.q);
    assert_memory_equal(agent.hist_bits, saved.hist_bits, sizeof agent.hist_bits);
    assert_memory_equal(agent.hist_len, saved.hist_len, sizeof agent.hist_len);
    assert_int_equal(agent.have_prev, 0);
    /* eval uses the whole history: history {S, S, S} of a state whose
     * action W is best against S */
    const uint32_t sh = apq_joint_state(2, 3);
    set_row(sh, APQ_ACTION_W, -20000, -100, -20000, -20000);
    set_row(sh, APQ_ACTION_N, -200, -200, -200, -200);
    for (int i = 0; i < 3; i++) { apq_history_push(&agent, sh, APQ_ACTION_S); }
    o = obs_make(APQ_MODE_EVAL, 0, 2, 3, 0, 0, 0, 0, 5);
    assert_int_equal(apq_step(&agent, &o), APQ_ACTION_W);
    assert_memory_equal(&agent.rng, &saved.rng, sizeof agent.rng);
}

/* apq_greedy_action is the answer to an evaluation step, a policy query
 * included, in every joint state, after learning has filled histories and
 * Q rows; it changes nothing at all (not even have_prev). */
static void test_greedy_action_is_the_eval_steps_answer(void **state)
{
    apq_params_t p = params(1);
    p.epsilon0 = Q16_ONE / 4;
    assert_int_equal(apq_init(&agent, 1, &p, 99), APQ_OK);
    uint32_t x = 12345;
    apq_obs_t o = obs_make(APQ_MODE_LEARN, APQ_FLAG_TRIAL_START, 0, 24, 0, 0, 0, 0, 0);
    for (int i = 0; i < 3000; i++) {
        const uint8_t mine = apq_step(&agent, &o);
        x = x * 1103515245u + 12345u;
        const uint8_t theirs = (uint8_t)((x >> 16) & 3u);
        o = obs_make(APQ_MODE_LEARN, 0, (uint16_t)((x >> 8) % APQ_NUM_CELLS), (uint16_t)((x >> 20) % APQ_NUM_CELLS),
                     theirs, mine, -2621, -2621, (uint32_t)i / 50);
        o.last_action[agent.robot_id] = mine;
        o.last_action[1 - agent.robot_id] = theirs;
    }
    assert_true(agent.updates > 1000);
    unsigned seen[APQ_NUM_ACTIONS] = {0};
    for (uint32_t s = 0; s < APQ_NUM_STATES; s++) {
        memcpy(&saved, &agent, sizeof agent);
        const uint8_t a = apq_greedy_action(&agent, s);
        assert_memory_equal(&agent, &saved, sizeof agent);
        assert_true(a < APQ_NUM_ACTIONS);
        seen[a]++;
        const apq_obs_t q = obs_make(APQ_MODE_EVAL, APQ_FLAG_TRIAL_START | APQ_FLAG_QUERY,
                                     (uint16_t)(s / APQ_NUM_CELLS), (uint16_t)(s % APQ_NUM_CELLS), 0, 0, 0, 0, 60);
        assert_int_equal(apq_step(&agent, &q), a);
        assert_int_equal(agent.have_prev, 0);
        agent.have_prev = saved.have_prev; /* the one thing an evaluation step touches */
        assert_memory_equal(&agent, &saved, sizeof agent);
    }
    for (int a = 0; a < APQ_NUM_ACTIONS; a++) { assert_true(seen[a] > 0); }
    assert_int_equal(apq_greedy_action(&agent, APQ_NUM_STATES), APQ_ACTION_INVALID);
}

static void test_step_exploration(void **state)
{
    /* epsilon 1: uniform random actions, even where the ROM has a strict best */
    apq_params_t p = params(1);
    p.epsilon0 = Q16_ONE;
    assert_int_equal(apq_init(&agent, 0, &p, 77), APQ_OK);
    unsigned seen[4] = {0};
    apq_obs_t o = obs_make(APQ_MODE_LEARN, APQ_FLAG_TRIAL_START, 13, 0, 0, 0, 0, 0, 0);
    for (int i = 0; i < 400; i++) { seen[apq_step(&agent, &o)]++; }
    for (int a = 0; a < 4; a++) { assert_in_range(seen[a], 60, 140); }
    /* epsilon 0: only best replies; at cell 16 the ROM ties N and E */
    init(0, 1);
    memset(seen, 0, sizeof seen);
    o = obs_make(APQ_MODE_LEARN, APQ_FLAG_TRIAL_START, 16, 18, 0, 0, 0, 0, 0);
    for (int i = 0; i < 400; i++) { seen[apq_step(&agent, &o)]++; }
    assert_int_equal(seen[APQ_ACTION_S] + seen[APQ_ACTION_W], 0);
    assert_in_range(seen[APQ_ACTION_N], 150, 250);
    assert_in_range(seen[APQ_ACTION_E], 150, 250);
}

static void test_step_invalid_observations(void **state)
{
    init(0, 1);
    apq_obs_t o = obs_make(APQ_MODE_LEARN, APQ_FLAG_TRIAL_START, 16, 18, 0, 0, 0, 0, 0);
    uint8_t a = apq_step(&agent, &o);
    apq_obs_t bad[6];
    bad[0] = obs_make(2, 0, 11, 13, a, 0, -2621, -2621, 0);                     /* mode */
    bad[1] = obs_make(APQ_MODE_LEARN, 0, 25, 13, a, 0, -2621, -2621, 0);        /* pos0 off the map */
    bad[2] = obs_make(APQ_MODE_LEARN, 0, 11, 25, a, 0, -2621, -2621, 0);        /* pos1 off the map */
    bad[3] = obs_make(APQ_MODE_LEARN, 0, 11, 13, 4, 0, -2621, -2621, 0);        /* own last action */
    bad[4] = obs_make(APQ_MODE_LEARN, 0, 11, 13, a, 0xFF, -2621, -2621, 0);     /* other's last action */
    bad[5] = obs_make(APQ_MODE_EVAL, APQ_FLAG_TRIAL_START, 65535, 0, 0, 0, 0, 0, 0);
    for (unsigned i = 0; i < 6; i++) {
        memcpy(&saved, &agent, sizeof agent);
        assert_int_equal(apq_step(&agent, &bad[i]), APQ_ACTION_INVALID);
        assert_int_equal(agent.invalid_obs, saved.invalid_obs + 1);
        saved.invalid_obs++;
        assert_memory_equal(&agent, &saved, sizeof agent);
    }
    /* the pending step survived: the next valid observation learns it */
    o = obs_make(APQ_MODE_LEARN, 0, 11, 13, a, APQ_ACTION_S, -2621, -2621, 0);
    assert_true(apq_step(&agent, &o) < APQ_NUM_ACTIONS);
    assert_int_equal(agent.updates, 1);
    assert_int_equal(agent.invalid_obs, 6);
}

static void test_step_shutdown_and_mismatch(void **state)
{
    init(0, 0);
    apq_obs_t o = obs_make(APQ_MODE_LEARN, APQ_FLAG_TRIAL_START, 16, 18, 0, 0, 0, 0, 0);
    uint8_t a = apq_step(&agent, &o);
    /* the simulator echoes another own action: counted; the update is for
     * the action the agent chose */
    uint8_t echoed = (uint8_t)((a + 1) & 3);
    o = obs_make(APQ_MODE_LEARN, 0, 11, 13, echoed, APQ_ACTION_S, -2621, -2621, 0);
    apq_step(&agent, &o);
    assert_int_equal(agent.action_mismatches, 1);
    assert_int_equal(agent.q[apq_joint_state(16, 18)][a][APQ_ACTION_S], -1311);
    assert_int_equal(agent.q[apq_joint_state(16, 18)][echoed][APQ_ACTION_S], 0);
    /* SHUTDOWN: NONE, nothing learned, nothing pending */
    assert_int_equal(agent.have_prev, 1);
    o = obs_make(APQ_MODE_LEARN, APQ_FLAG_SHUTDOWN, 0, 0, 0, 0, 0, 0, 0);
    assert_int_equal(apq_step(&agent, &o), APQ_ACTION_NONE);
    assert_int_equal(agent.updates, 1);
    assert_int_equal(agent.have_prev, 0);
}

/* ---- checksum ------------------------------------------------------------------ */

static uint32_t fnv_le(const apq_agent_t *a)
{
    uint32_t h = 2166136261u;
    for (uint32_t s = 0; s < APQ_NUM_STATES; s++) {
        for (int i = 0; i < 4; i++) {
            for (int j = 0; j < 4; j++) {
                uint32_t v = (uint32_t)a->q[s][i][j];
                uint8_t bytes[4] = {(uint8_t)v, (uint8_t)(v >> 8), (uint8_t)(v >> 16), (uint8_t)(v >> 24)};
                for (int k = 0; k < 4; k++) {
                    h ^= bytes[k];
                    h *= 16777619u;
                }
            }
        }
    }
    return h;
}

static void test_checksum(void **state)
{
    init(0, 1);
    uint32_t c0 = apq_q_checksum(&agent);
    assert_int_equal(c0, fnv_le(&agent));
    agent.q[123][2][1] += 1;
    uint32_t c1 = apq_q_checksum(&agent);
    assert_int_not_equal(c1, c0);
    assert_int_equal(c1, fnv_le(&agent));
    agent.q[123][2][1] -= 1;
    assert_int_equal(apq_q_checksum(&agent), c0);
    /* a high byte matters too */
    agent.q[624][3][3] ^= 0x01000000;
    assert_int_not_equal(apq_q_checksum(&agent), c0);
    agent.q[624][3][3] ^= 0x01000000;
    /* the histories and counters are not part of it */
    apq_history_push(&agent, 5, 3);
    agent.updates = 99;
    assert_int_equal(apq_q_checksum(&agent), c0);
    /* the two robots' informed tables differ */
    init(1, 1);
    assert_int_not_equal(apq_q_checksum(&agent), c0);
    /* all zeros: FNV-1a of 40000 zero bytes, independently */
    init(1, 0);
    assert_int_equal(apq_q_checksum(&agent), fnv_le(&agent));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sizes_and_config),
        cmocka_unit_test(test_init_informed_is_equation_6),
        cmocka_unit_test(test_init_uninformed_is_zero),
        cmocka_unit_test(test_params_check),
        cmocka_unit_test(test_history_push_saturates_newest_first),
        cmocka_unit_test(test_history_counts),
        cmocka_unit_test(test_history_sample_without_replacement),
        cmocka_unit_test(test_history_sample_short_history),
        cmocka_unit_test(test_best_reply_max_expected_utility),
        cmocka_unit_test(test_best_reply_ties),
        cmocka_unit_test(test_state_value),
        cmocka_unit_test(test_update_terminal),
        cmocka_unit_test(test_update_non_terminal),
        cmocka_unit_test(test_schedule),
        cmocka_unit_test(test_step_trial_start_then_one_update),
        cmocka_unit_test(test_step_informed_update_robot1),
        cmocka_unit_test(test_step_alpha_follows_trial),
        cmocka_unit_test(test_step_trial_end),
        cmocka_unit_test(test_step_eval_no_learning_no_random),
        cmocka_unit_test(test_greedy_action_is_the_eval_steps_answer),
        cmocka_unit_test(test_step_exploration),
        cmocka_unit_test(test_step_invalid_observations),
        cmocka_unit_test(test_step_shutdown_and_mismatch),
        cmocka_unit_test(test_checksum),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
