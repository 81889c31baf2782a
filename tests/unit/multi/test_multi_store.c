/* test_multi_store.c - the N-robot learner's value store (firmware/apq_multi.c)
 * on a three-robot map (tests/maps/three_5x5.map), built twice:
 * build/tests/multi/three_5x5/ with the default capacities and
 * build/tests/multi-s4/three_5x5/ with 4 state and 8 value slots, where a
 * full table is easy to reach. The learning itself is checked against the
 * pair learner for two robots in tests/integration/test_multi.py. */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <string.h>
#include <cmocka.h>

#include "apq.h"

_Static_assert(APQ_NUM_ROBOTS == 3 && APQ_LEARNER_MULTI, "built for the three-robot map");
_Static_assert(APQ_NUM_CELLS == 25, "5x5");

static const apq_params_t PARAMS = {.alpha0 = Q16_ONE / 2, .alpha_decay_trials = 0, .epsilon0 = Q16_ONE / 10,
                                    .epsilon_decay_trials = 0, .sample_len = 4, .informed = 1};

static apq_agent_t agent, other_agent;

/* An observation of the three robots at cells a, b, c. */
static apq_obs_t obs_at(uint16_t a, uint16_t b, uint16_t c, uint8_t flags, const uint8_t last[3])
{
    apq_obs_t o = {.trial = 0, .mode = APQ_MODE_LEARN, .flags = flags, .pos = {a, b, c}};
    for (int r = 0; r < 3; r++) {
        o.last_action[r] = last ? last[r] : 0;
        o.reward[r] = -2621;
    }
    return o;
}

static q16_16_t rom_init(unsigned robot, unsigned cell, unsigned a)
{
    return apq_q_load(apq_q_store(apq_rom_single_q[robot][cell][a]));
}

static void test_joint_state_numbering(void **state)
{
    (void)state;
    const uint16_t pos[APQ_MAX_ROBOTS] = {3, 17, 24};
    assert_true(apq_state_of(pos) == (apq_state_t)3 * 625 + 17 * 25 + 24);
    const uint16_t last[APQ_MAX_ROBOTS] = {24, 24, 24};
    assert_true(apq_state_of(last) == (apq_state_t)25 * 25 * 25 - 1);
    assert_int_equal(APQ_JOINT_OTHER, 16);
}

/* Equation 6 for three robots: an unlearned state's values are the robot's
 * own single-agent values, whatever the others do; its expected utilities
 * are 16 (= 4^2 joint actions of the others) times them. */
static void test_unlearned_state_reads_equation_6(void **state)
{
    (void)state;
    for (uint8_t me = 0; me < 3; me++) {
        assert_int_equal(apq_init(&agent, me, &PARAMS, 7), APQ_OK);
        const uint16_t pos[APQ_MAX_ROBOTS] = {6, 12, 18};
        int64_t eu[APQ_NUM_ACTIONS];
        uint32_t total, hist;
        const uint8_t a = apq_greedy_explain(&agent, apq_state_of(pos), eu, &total, &hist);
        assert_int_equal(total, 16);
        assert_int_equal(hist, 0);
        uint8_t best = 0;
        for (unsigned k = 0; k < APQ_NUM_ACTIONS; k++) {
            assert_true(eu[k] == 16 * (int64_t)rom_init(me, pos[me], k));
            if (rom_init(me, pos[me], k) > rom_init(me, pos[me], best)) { best = (uint8_t)k; }
        }
        assert_int_equal(a, best);
    }
}

/* One learning step stores one value and one history entry: the others'
 * joint action, packed robot by robot (robot 0 lowest bits for robot 2). */
static void test_one_update_stores_one_value(void **state)
{
    (void)state;
    assert_int_equal(apq_init(&agent, 2, &PARAMS, 11), APQ_OK);
    apq_obs_t o = obs_at(0, 20, 14, APQ_FLAG_TRIAL_START, NULL);
    const uint8_t mine = apq_step(&agent, &o);
    assert_true(mine < APQ_NUM_ACTIONS);
    const uint8_t last[3] = {APQ_ACTION_E, APQ_ACTION_S, mine};
    o = obs_at(1, 20, 13, 0, last);
    apq_step(&agent, &o);
    apq_store_stats_t ss;
    apq_store_stats(&agent, &ss);
    assert_int_equal(ss.kind, APQ_STORE_VALUES);
    assert_int_equal(ss.used, 1);
    assert_int_equal(ss.values_used, 1);
    assert_int_equal(ss.skipped_updates, 0);
    assert_true(agent.updates == 1);
    assert_int_equal(apq_state_check(&agent), APQ_OK);
    /* the state learned in now has one history entry: b = E + 4 * S */
    const uint16_t pos[APQ_MAX_ROBOTS] = {0, 20, 14};
    int64_t eu[APQ_NUM_ACTIONS];
    uint32_t total, hist;
    apq_greedy_explain(&agent, apq_state_of(pos), eu, &total, &hist);
    assert_int_equal(hist, 1);
    assert_int_equal(total, 1);
    int found = 0;
    for (uint32_t i = 0; i < APQ_VALUE_SLOTS; i++) {
        if (agent.value_key[i] == 0) { continue; }
        const uint32_t k = agent.value_key[i] - 1u;
        assert_int_equal(k % 16u, APQ_ACTION_E + 4u * APQ_ACTION_S);
        assert_int_equal((k / 16u) % 4u, mine);
        /* eu of the action learned is its new value, the others' their initial ones */
        assert_true(eu[mine] == apq_q_load(agent.value_q[i]));
        assert_true(apq_q_load(agent.value_q[i]) != rom_init(2, 14, mine));
        found++;
    }
    assert_int_equal(found, 1);
}

/* A run of random observations: the store's accounts stay consistent, and
 * the checksum is a function of the values learned. */
static void drive(apq_agent_t *ag, uint8_t id, uint64_t seed, int steps)
{
    rng_t world;
    rng_seed(&world, seed);
    assert_int_equal(apq_init(ag, id, &PARAMS, seed), APQ_OK);
    uint8_t last[3] = {0, 0, 0};
    for (int t = 0; t < steps; t++) {
        const uint8_t flags = t % 20 == 0 ? APQ_FLAG_TRIAL_START : 0;
        apq_obs_t o = obs_at((uint16_t)rng_below(&world, 25), (uint16_t)rng_below(&world, 25),
                             (uint16_t)rng_below(&world, 25), flags, last);
        o.trial = (uint32_t)(t / 20);
        const uint8_t a = apq_step(ag, &o);
        for (int r = 0; r < 3; r++) { last[r] = r == id ? a : (uint8_t)rng_below(&world, 4); }
    }
}

static void test_accounts_and_checksum(void **state)
{
    (void)state;
    drive(&agent, 1, 5, 1200); /* about 1,100 states: room for all of them */
    drive(&other_agent, 1, 5, 1200);
    apq_store_stats_t ss;
    apq_store_stats(&agent, &ss);
    assert_true(ss.used > 100 && ss.values_used >= ss.used);
    assert_true(ss.skipped_updates == 0);
    assert_int_equal(apq_state_check(&agent), APQ_OK);
    assert_int_equal(apq_q_checksum(&agent), apq_q_checksum(&other_agent));
    assert_memory_equal(&agent, &other_agent, sizeof agent);
    /* one value changed: another checksum; a key moved: refused by the check */
    for (uint32_t i = 0; i < APQ_VALUE_SLOTS; i++) {
        if (other_agent.value_key[i] != 0) {
            other_agent.value_q[i] = apq_q_store(apq_q_load(other_agent.value_q[i]) + 1000);
            break;
        }
    }
    assert_int_not_equal(apq_q_checksum(&agent), apq_q_checksum(&other_agent));
    other_agent = agent;
    for (uint32_t i = 0; i < APQ_STATE_SLOTS; i++) {
        if (other_agent.state_key[i] != APQ_KEY_FREE) {
            other_agent.state_key[(i + 1) % APQ_STATE_SLOTS] = other_agent.state_key[i];
            other_agent.state_key[i] = APQ_KEY_FREE;
            break;
        }
    }
    assert_int_equal(apq_state_check(&other_agent), APQ_ERR_PARAM);
    other_agent = agent;
    other_agent.values_used++;
    assert_int_equal(apq_state_check(&other_agent), APQ_ERR_PARAM);
}

/* Evaluation steps learn nothing and draw nothing. */
static void test_evaluation_changes_nothing(void **state)
{
    (void)state;
    drive(&agent, 0, 9, 1000);
    other_agent = agent;
    const uint8_t last[3] = {1, 2, 3};
    for (uint16_t c = 0; c < 25; c++) {
        apq_obs_t o = obs_at(c, (uint16_t)(24 - c), 12, c == 0 ? APQ_FLAG_TRIAL_START : 0, last);
        o.mode = APQ_MODE_EVAL;
        const uint16_t pos[APQ_MAX_ROBOTS] = {c, (uint16_t)(24 - c), 12};
        assert_int_equal(apq_step(&agent, &o), apq_greedy_action(&other_agent, apq_state_of(pos)));
    }
    assert_memory_equal(&agent.rng, &other_agent.rng, sizeof agent.rng);
    assert_int_equal(apq_q_checksum(&agent), apq_q_checksum(&other_agent));
    assert_true(agent.updates == other_agent.updates);
}

/* 32-bit keys where the joint states fit; all ones, the free mark, is no
 * joint state of this map (on a map of exactly 2^32 joint states it is all
 * robots in the last cell, which no run reaches, and is never stored). */
static void test_keys_are_32_bits_and_the_free_mark_is_no_state(void **state)
{
    (void)state;
    assert_int_equal(sizeof(apq_key_t), 4);
    assert_true(APQ_NUM_STATES_U64 < (uint64_t)APQ_KEY_FREE);
    assert_int_equal(apq_init(&agent, 0, &PARAMS, 1), APQ_OK);
    assert_int_equal(apq_greedy_action(&agent, APQ_KEY_FREE), APQ_ACTION_INVALID);
    for (uint32_t i = 0; i < APQ_STATE_SLOTS; i++) { assert_true(agent.state_key[i] == APQ_KEY_FREE); }
    assert_int_equal(apq_state_check(&agent), APQ_OK);
}

static void test_bad_observations_are_counted(void **state)
{
    (void)state;
    assert_int_equal(apq_init(&agent, 0, &PARAMS, 1), APQ_OK);
    apq_obs_t o = obs_at(0, 4, 25, APQ_FLAG_TRIAL_START, NULL); /* robot 2 off the map */
    assert_int_equal(apq_step(&agent, &o), APQ_ACTION_INVALID);
    const uint8_t bad[3] = {0, 0, 4};
    o = obs_at(0, 4, 10, 0, bad); /* robot 2's last action out of range */
    assert_int_equal(apq_step(&agent, &o), APQ_ACTION_INVALID);
    assert_int_equal(agent.invalid_obs, 2);
    assert_int_equal(apq_init(&agent, 3, &PARAMS, 1), APQ_ERR_PARAM); /* no fourth robot */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_joint_state_numbering),
        cmocka_unit_test(test_unlearned_state_reads_equation_6),
        cmocka_unit_test(test_one_update_stores_one_value),
        cmocka_unit_test(test_accounts_and_checksum),
        cmocka_unit_test(test_evaluation_changes_nothing),
        cmocka_unit_test(test_keys_are_32_bits_and_the_free_mark_is_no_state),
        cmocka_unit_test(test_bad_observations_are_counted),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
