/* test_multi_full.c - the N-robot learner's value store when it is full
 * (build/tests/multi-s4/three_5x5/: 4 state slots, 8 value slots).
 * An update that finds no room is skipped whole (value and history) and
 * counted; a state slot taken for an update whose value then found no room
 * is given back; the robot acts on from the initial values. */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include "apq.h"

_Static_assert(APQ_NUM_ROBOTS == 3 && APQ_STATE_SLOTS == 4 && APQ_VALUE_SLOTS == 8, "the small store");

static apq_agent_t agent;

static void test_full_store_skips_and_counts(void **state)
{
    (void)state;
    const apq_params_t p = {.alpha0 = Q16_ONE / 2, .epsilon0 = Q16_ONE / 5, .sample_len = 4, .informed = 1};
    assert_int_equal(apq_init(&agent, 1, &p, 3), APQ_OK);
    rng_t world;
    rng_seed(&world, 3);
    uint8_t last[APQ_MAX_ROBOTS] = {0};
    uint64_t learning_steps = 0;
    for (int t = 0; t < 3000; t++) {
        apq_obs_t o = {.trial = (uint32_t)(t / 10), .mode = APQ_MODE_LEARN, .flags = t % 10 == 0 ? APQ_FLAG_TRIAL_START : 0};
        for (int r = 0; r < 3; r++) {
            /* few cells, so that states repeat and some values are updated again */
            o.pos[r] = (uint16_t)rng_below(&world, 3);
            o.last_action[r] = last[r];
            o.reward[r] = -2621;
        }
        learning_steps += !(o.flags & APQ_FLAG_TRIAL_START) && agent.have_prev;
        const uint8_t a = apq_step(&agent, &o);
        assert_true(a < APQ_NUM_ACTIONS);
        for (int r = 0; r < 3; r++) { last[r] = r == 1 ? a : (uint8_t)rng_below(&world, 4); }
    }
    apq_store_stats_t ss;
    apq_store_stats(&agent, &ss);
    assert_int_equal(ss.capacity, 4);
    assert_int_equal(ss.value_capacity, 8);
    assert_true(ss.used <= 4 && ss.values_used <= 8);
    assert_int_equal(ss.values_used, 8); /* it filled up */
    assert_true(ss.skipped_updates > 0);
    /* every learning step either updated a value or was skipped */
    assert_true(agent.updates + ss.skipped_updates == learning_steps);
    assert_int_equal(apq_state_check(&agent), APQ_OK);
    /* no state slot without a value: the slots given back are free again */
    for (uint32_t s = 0; s < APQ_STATE_SLOTS; s++) {
        if (agent.state_key[s] == APQ_KEY_FREE) { continue; }
        int has_value = 0;
        for (uint32_t i = 0; i < APQ_VALUE_SLOTS; i++) {
            has_value |= agent.value_key[i] != 0 && (agent.value_key[i] - 1u) / APQ_ROW_VALUES == s;
        }
        assert_true(has_value);
        assert_true(agent.state_hist_len[s] >= 1);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_full_store_skips_and_counts)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
