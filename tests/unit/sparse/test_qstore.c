/* test_qstore.c - the sparse Q store (QSTORE=sparse), built for the 5x5 map
 * with APQ_SLOTS=16 so that a full table is easy to reach (firmware/qstore.mk:
 * build/tests/test_qstore against build/maps-sparse-s16/5x5). That the
 * sparse store learns exactly what the dense one does with enough slots is
 * tested on whole runs: tests/integration/test_qstore.py. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "apq.h"

_Static_assert(APQ_QSTORE_SPARSE == 1 && APQ_SLOTS == 16, "built as the 16-slot sparse store");

static apq_agent_t agent, other_agent;

static void init(uint8_t robot, uint8_t informed)
{
    apq_params_t p = {.alpha0 = 32768, .alpha_decay_trials = 0, .epsilon0 = 6554, .epsilon_decay_trials = 0,
                      .sample_len = 4, .informed = informed};
    assert_int_equal(apq_init(&agent, robot, &p, 99), APQ_OK);
}

/* Equation 6 as the dense store holds it (32-bit Q: the ROM value itself). */
static q16_16_t initial(uint8_t robot, uint8_t informed, uint32_t s, unsigned a)
{
    if (!informed) { return 0; }
    uint32_t own = robot == 0 ? s / APQ_NUM_CELLS : s % APQ_NUM_CELLS;
    return apq_rom_single_q[robot][own][a];
}

/* The checksum's definition, over the whole table, from apq_q_value. */
static uint32_t checksum_by_definition(const apq_agent_t *ag)
{
    uint32_t h = 2166136261u;
    for (uint32_t s = 0; s < APQ_NUM_STATES; s++) {
        for (unsigned a = 0; a < APQ_NUM_ACTIONS; a++) {
            for (unsigned b = 0; b < APQ_NUM_ACTIONS; b++) {
                uint32_t x = (uint32_t)apq_q_value(ag, s, a, b);
                for (int k = 0; k < 4; k++) {
                    h ^= (x >> (8 * k)) & 0xFFu;
                    h *= 16777619u;
                }
            }
        }
    }
    return h;
}

static void test_config_and_size(void **state)
{
    assert_int_equal(APQ_NUM_STATES, 625);
    assert_int_equal(APQ_STORE_KIND, APQ_STORE_SPARSE);
    assert_int_equal(APQ_STORE_CAPACITY, 16);
    assert_true(sizeof(apq_agent_t) <= APQ_AGENT_BUDGET_BYTES);
    /* the table is per slot: 16 x (4 key + 64 Q + 3 history) bytes */
    assert_true(sizeof agent.slot_key + sizeof agent.slot_q + sizeof agent.slot_hist_bits +
                sizeof agent.slot_hist_len == 16 * 71);
}

static void test_init_holds_nothing_and_reads_initial_values(void **state)
{
    for (uint8_t informed = 0; informed <= 1; informed++) {
        for (uint8_t robot = 0; robot <= 1; robot++) {
            memset(&agent, 0x5a, sizeof agent); /* init must clear everything */
            init(robot, informed);
            apq_store_stats_t ss;
            apq_store_stats(&agent, &ss);
            assert_int_equal(ss.kind, APQ_STORE_SPARSE);
            assert_int_equal(ss.capacity, 16);
            assert_int_equal(ss.used, 0);
            assert_int_equal(ss.skipped_updates, 0);
            for (uint32_t s = 0; s < APQ_NUM_STATES; s++) {
                assert_int_equal(apq_history_len(&agent, s), 0);
                for (unsigned a = 0; a < APQ_NUM_ACTIONS; a++) {
                    for (unsigned b = 0; b < APQ_NUM_ACTIONS; b++) {
                        assert_int_equal(apq_q_value(&agent, s, a, b), initial(robot, informed, s, a));
                    }
                }
            }
            assert_int_equal(apq_q_checksum(&agent), checksum_by_definition(&agent));
        }
    }
    /* the known dense checksums of the initial tables (5x5, informed robot 0 is the ROM) */
    init(0, 0);
    uint32_t h = 2166136261u;
    for (int i = 0; i < 625 * 16 * 4; i++) { h *= 16777619u; }
    assert_int_equal(apq_q_checksum(&agent), h);
}

static void test_reads_never_insert(void **state)
{
    init(1, 1);
    uint32_t counts[APQ_NUM_ACTIONS];
    for (uint32_t s = 0; s < APQ_NUM_STATES; s++) {
        (void)apq_state_value(&agent, s);
        apq_history_counts(&agent, s, counts);
        (void)apq_best_reply(&agent, s, counts, NULL);
        (void)apq_history_sample(&agent, s, counts);
    }
    (void)apq_q_checksum(&agent);
    assert_int_equal(agent.slots_used, 0);
    for (int i = 0; i < APQ_SLOTS; i++) { assert_int_equal(agent.slot_key[i], 0); }
}

/* The documented hash: Fibonacci hashing, the top log2(APQ_SLOTS) bits of
 * (state + 1) * 2654435769 mod 2^32; a new state in an empty table lands there. */
static void test_hash_is_the_documented_one(void **state)
{
    const uint32_t states[] = {0, 1, 2, 300, 624};
    for (size_t k = 0; k < sizeof states / sizeof states[0]; k++) {
        init(0, 1);
        uint32_t s = states[k];
        apq_history_push(&agent, s, 2);
        uint32_t home = ((s + 1u) * 2654435769u) >> (32 - 4);
        assert_int_equal(agent.slot_key[home], s + 1u);
        assert_int_equal(agent.slots_used, 1);
        assert_int_equal(apq_history_len(&agent, s), 1);
    }
}

static void test_first_write_stores_the_initial_row(void **state)
{
    init(0, 1);
    const uint32_t s = apq_joint_state(16, 18);
    /* terminal: target = reward; Q(s, N, W) moves half way from its ROM value */
    const q16_16_t rom = apq_rom_single_q[0][16][APQ_ACTION_N];
    apq_update(&agent, s, APQ_ACTION_N, APQ_ACTION_W, -6554, 0, 1, 32768);
    assert_int_equal(agent.slots_used, 1);
    assert_int_equal(agent.updates, 1);
    int64_t diff = (int64_t)-6554 - rom;
    q16_16_t want = rom + (q16_16_t)q16_round_shift(diff * 32768, 16);
    for (unsigned a = 0; a < APQ_NUM_ACTIONS; a++) {
        for (unsigned b = 0; b < APQ_NUM_ACTIONS; b++) {
            q16_16_t expect = (a == APQ_ACTION_N && b == APQ_ACTION_W) ? want : apq_rom_single_q[0][16][a];
            assert_int_equal(apq_q_value(&agent, s, a, b), expect);
        }
    }
    assert_int_equal(apq_history_len(&agent, s), 0); /* apq_update alone does not touch the history */
    assert_int_equal(apq_q_checksum(&agent), checksum_by_definition(&agent));
}

static void test_full_table_skips_and_counts(void **state)
{
    init(0, 1);
    for (uint32_t s = 0; s < 16; s++) {
        apq_update(&agent, s * 7, 0, 0, -2621, 0, 1, 32768);
        apq_history_push(&agent, s * 7, 3);
    }
    assert_int_equal(agent.slots_used, 16);
    assert_int_equal(agent.skipped_updates, 0);
    assert_int_equal(agent.updates, 16);
    const uint32_t sum = apq_q_checksum(&agent);

    /* a 17th state does not fit: update and history skipped, counted, nothing changed */
    const uint32_t s17 = 500;
    apq_update(&agent, s17, 1, 2, -2621, 0, 1, 32768);
    apq_history_push(&agent, s17, 1);
    assert_int_equal(agent.skipped_updates, 2);
    assert_int_equal(agent.updates, 16);
    assert_int_equal(agent.slots_used, 16);
    assert_int_equal(apq_history_len(&agent, s17), 0);
    for (unsigned a = 0; a < APQ_NUM_ACTIONS; a++) {
        assert_int_equal(apq_q_value(&agent, s17, a, 2), initial(0, 1, s17, a));
    }
    assert_int_equal(apq_q_checksum(&agent), sum);

    /* the stored states still learn */
    apq_update(&agent, 7, 0, 0, -2621, 0, 1, 32768);
    assert_int_equal(agent.updates, 17);
    assert_int_equal(agent.skipped_updates, 2);

    apq_store_stats_t ss;
    apq_store_stats(&agent, &ss);
    assert_int_equal(ss.capacity, 16);
    assert_int_equal(ss.used, 16);
    assert_int_equal(ss.skipped_updates, 2);
    assert_int_equal(apq_state_check(&agent), APQ_OK);
}

/* A robot walking the whole 5x5 grid, as apq_step sees it: the table fills,
 * every later new state is skipped, and it keeps answering. */
static uint64_t walk(apq_agent_t *ag, int steps, uint64_t *learn_steps)
{
    rng_t w;
    rng_seed(&w, 7);
    uint16_t pos[2] = {16, 18};
    uint8_t last[2] = {0, 0};
    uint64_t digest = 1469598103934665603ull;
    *learn_steps = 0;
    for (int i = 0; i < steps; i++) {
        apq_obs_t o;
        memset(&o, 0, sizeof o);
        o.trial = (uint32_t)(i / 40);
        o.mode = APQ_MODE_LEARN;
        o.flags = i % 40 == 0 ? APQ_FLAG_TRIAL_START : 0;
        o.pos[0] = pos[0];
        o.pos[1] = pos[1];
        o.last_action[0] = last[0];
        o.last_action[1] = last[1];
        o.reward[0] = o.reward[1] = -2621;
        if (!(o.flags & APQ_FLAG_TRIAL_START)) { (*learn_steps)++; }
        uint8_t a = apq_step(ag, &o);
        assert_true(a < APQ_NUM_ACTIONS);
        digest = (digest ^ a) * 1099511628211ull;
        last[0] = a;
        last[1] = (uint8_t)rng_below(&w, 4);
        pos[0] = (uint16_t)rng_below(&w, APQ_NUM_CELLS);
        pos[1] = (uint16_t)rng_below(&w, APQ_NUM_CELLS);
    }
    return digest;
}

static void test_full_table_keeps_acting(void **state)
{
    for (uint8_t informed = 0; informed <= 1; informed++) {
        init(0, informed);
        uint64_t learn_steps;
        uint64_t d1 = walk(&agent, 4000, &learn_steps);
        assert_int_equal(agent.slots_used, 16);
        assert_true(agent.skipped_updates > learn_steps / 2); /* almost every state is new and does not fit */
        assert_int_equal(agent.updates + agent.skipped_updates, learn_steps); /* each step: one or the other */
        assert_int_equal(apq_state_check(&agent), APQ_OK);
        assert_int_equal(apq_q_checksum(&agent), checksum_by_definition(&agent));
        /* deterministic: the same inputs give the same bytes */
        memcpy(&other_agent, &agent, sizeof agent);
        init(0, informed);
        uint64_t d2 = walk(&agent, 4000, &learn_steps);
        assert_true(d1 == d2);
        assert_memory_equal(&agent, &other_agent, sizeof agent);
    }
}

static void test_state_check_refuses_inconsistent_tables(void **state)
{
    init(1, 1);
    uint64_t learn_steps;
    walk(&agent, 500, &learn_steps);
    assert_int_equal(apq_state_check(&agent), APQ_OK);
    memcpy(&other_agent, &agent, sizeof agent);

    other_agent.slots_used--;
    assert_int_equal(apq_state_check(&other_agent), APQ_ERR_PARAM);
    memcpy(&other_agent, &agent, sizeof agent);
    other_agent.slot_key[3] = APQ_NUM_STATES + 1; /* not a joint state */
    assert_int_equal(apq_state_check(&other_agent), APQ_ERR_PARAM);
    memcpy(&other_agent, &agent, sizeof agent);
    other_agent.slot_key[5] = other_agent.slot_key[4]; /* a duplicate: only one can be where its probes find it */
    assert_int_equal(apq_state_check(&other_agent), APQ_ERR_PARAM);
    memcpy(&other_agent, &agent, sizeof agent);
    other_agent.slot_hist_len[2] = APQ_HISTORY_LEN + 1;
    assert_int_equal(apq_state_check(&other_agent), APQ_ERR_PARAM);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_config_and_size),
        cmocka_unit_test(test_init_holds_nothing_and_reads_initial_values),
        cmocka_unit_test(test_reads_never_insert),
        cmocka_unit_test(test_hash_is_the_documented_one),
        cmocka_unit_test(test_first_write_stores_the_initial_row),
        cmocka_unit_test(test_full_table_skips_and_counts),
        cmocka_unit_test(test_full_table_keeps_acting),
        cmocka_unit_test(test_state_check_refuses_inconsistent_tables),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
