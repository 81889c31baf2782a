/* test_link.c - the exactly-once step protocol (apq_link_on_step): a re-sent
 * seq is answered from the cache without learning, seq + 1 is learned and
 * answered once, anything else is dropped and counted. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "apq_link.h"

static apq_agent_t agent, saved;
static apq_link_t link_;

static void setup_agent(uint8_t robot)
{
    /* epsilon 1: every answer draws from the RNG, so a second apq_step for
     * the same observation would show in the RNG state */
    apq_params_t p = {.alpha0 = 32768, .epsilon0 = Q16_ONE, .sample_len = 4, .informed = 1};
    assert_int_equal(apq_init(&agent, robot, &p, 42), APQ_OK);
    apq_link_init(&link_);
}

static apq_obs_t start_obs(void)
{
    apq_obs_t o;
    memset(&o, 0, sizeof o);
    o.mode = APQ_MODE_LEARN;
    o.flags = APQ_FLAG_TRIAL_START;
    o.pos[0] = 16;
    o.pos[1] = 18;
    return o;
}

static apq_obs_t next_obs(uint8_t a0, uint8_t a1)
{
    apq_obs_t o;
    memset(&o, 0, sizeof o);
    o.mode = APQ_MODE_LEARN;
    o.pos[0] = 11;
    o.pos[1] = 13;
    o.last_action[0] = a0;
    o.last_action[1] = a1;
    o.reward[0] = o.reward[1] = -2621;
    return o;
}

static void test_init(void **state)
{
    memset(&link_, 0x77, sizeof link_);
    apq_link_init(&link_);
    assert_int_equal(link_.last_seq, 0);
    assert_int_equal(link_.last_action, APQ_ACTION_NONE);
    assert_int_equal(link_.answered, 0);
    assert_int_equal(link_.duplicates, 0);
    assert_int_equal(link_.dropped_stale, 0);
    assert_int_equal(link_.dropped_invalid, 0);
}

static void test_duplicate_answers_cached_action_without_learning(void **state)
{
    setup_agent(0);
    apq_obs_t o = start_obs();
    uint8_t a1 = 0xEE, again = 0xEE;
    assert_int_equal(apq_link_on_step(&link_, &agent, 1, &o, &a1), APQ_LINK_ANSWER);
    assert_true(a1 < APQ_NUM_ACTIONS);
    assert_int_equal(link_.last_seq, 1);
    assert_int_equal(link_.answered, 1);

    /* re-send of seq 1: same action, the agent is not touched at all */
    memcpy(&saved, &agent, sizeof agent);
    for (int i = 0; i < 5; i++) {
        assert_int_equal(apq_link_on_step(&link_, &agent, 1, &o, &again), APQ_LINK_ANSWER);
        assert_int_equal(again, a1);
    }
    assert_int_equal(link_.duplicates, 5);
    assert_int_equal(link_.answered, 1);
    assert_memory_equal(&agent, &saved, sizeof agent);

    /* seq 2 learns exactly once */
    o = next_obs(a1, APQ_ACTION_W);
    uint8_t a2 = 0xEE;
    assert_int_equal(apq_link_on_step(&link_, &agent, 2, &o, &a2), APQ_LINK_ANSWER);
    assert_int_equal(agent.updates, 1);
    assert_int_equal(link_.answered, 2);
    assert_int_equal(link_.last_seq, 2);
    memcpy(&saved, &agent, sizeof agent);
    /* its re-sends: same action, still one update, counted */
    for (int i = 0; i < 3; i++) {
        again = 0xEE;
        assert_int_equal(apq_link_on_step(&link_, &agent, 2, &o, &again), APQ_LINK_ANSWER);
        assert_int_equal(again, a2);
    }
    assert_int_equal(agent.updates, 1);
    assert_int_equal(link_.duplicates, 8);
    assert_memory_equal(&agent, &saved, sizeof agent);
    /* seq 3 learns again */
    apq_obs_t o3 = next_obs(a2, APQ_ACTION_N);
    o3.pos[0] = 6;
    assert_int_equal(apq_link_on_step(&link_, &agent, 3, &o3, &again), APQ_LINK_ANSWER);
    assert_int_equal(agent.updates, 2);
    assert_int_equal(link_.answered, 3);
    assert_int_equal(link_.dropped_stale, 0);
}

static void test_trial_end_cached_as_none(void **state)
{
    setup_agent(1);
    apq_obs_t o = start_obs();
    uint8_t a = 0;
    apq_link_on_step(&link_, &agent, 1, &o, &a);
    apq_obs_t end = next_obs(0, a);
    end.flags = APQ_FLAG_TRIAL_END;
    assert_int_equal(apq_link_on_step(&link_, &agent, 2, &end, &a), APQ_LINK_ANSWER);
    assert_int_equal(a, APQ_ACTION_NONE);
    assert_int_equal(agent.updates, 1);
    a = 0;
    assert_int_equal(apq_link_on_step(&link_, &agent, 2, &end, &a), APQ_LINK_ANSWER);
    assert_int_equal(a, APQ_ACTION_NONE);
    assert_int_equal(agent.updates, 1);
    assert_int_equal(link_.duplicates, 1);
}

static void test_stale_future_and_zero_dropped(void **state)
{
    setup_agent(0);
    apq_obs_t o = start_obs();
    uint8_t a = 0xEE;
    /* before the first step: seq 0 (a robot's hello), negative, and a future
     * seq are dropped; 0 is not a "re-send" of last_seq 0 */
    memcpy(&saved, &agent, sizeof agent);
    assert_int_equal(apq_link_on_step(&link_, &agent, 0, &o, &a), APQ_LINK_DROP);
    assert_int_equal(apq_link_on_step(&link_, &agent, -1, &o, &a), APQ_LINK_DROP);
    assert_int_equal(apq_link_on_step(&link_, &agent, 2, &o, &a), APQ_LINK_DROP);
    assert_int_equal(a, 0xEE);
    assert_int_equal(link_.dropped_stale, 3);
    assert_int_equal(link_.duplicates, 0);
    assert_int_equal(link_.answered, 0);
    assert_int_equal(link_.last_seq, 0);
    assert_memory_equal(&agent, &saved, sizeof agent);

    assert_int_equal(apq_link_on_step(&link_, &agent, 1, &o, &a), APQ_LINK_ANSWER);
    apq_obs_t o2 = next_obs(a, 0);
    assert_int_equal(apq_link_on_step(&link_, &agent, 2, &o2, &a), APQ_LINK_ANSWER);
    const uint8_t a2 = a;
    assert_int_equal(agent.updates, 1);
    memcpy(&saved, &agent, sizeof agent);
    const uint64_t stale_before = link_.dropped_stale;
    /* stale: 1; future: 4, 1000; zero; negative */
    static const int64_t bad[] = {1, 4, 1000, 0, -5, INT64_MIN, INT64_MAX};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        a = 0xEE;
        assert_int_equal(apq_link_on_step(&link_, &agent, bad[i], &o2, &a), APQ_LINK_DROP);
        assert_int_equal(a, 0xEE);
    }
    assert_int_equal(link_.dropped_stale, stale_before + 7);
    assert_int_equal(link_.last_seq, 2);
    assert_int_equal(link_.answered, 2);
    assert_int_equal(agent.updates, 1);
    assert_memory_equal(&agent, &saved, sizeof agent);
    /* and the protocol carries on with seq 3 */
    apq_obs_t o3 = next_obs(a2, 0);
    assert_int_equal(apq_link_on_step(&link_, &agent, 3, &o3, &a), APQ_LINK_ANSWER);
    assert_int_equal(agent.updates, 2);
    assert_int_equal(agent.action_mismatches, 0);
}

static void test_invalid_observation_dropped(void **state)
{
    setup_agent(0);
    apq_obs_t o = start_obs();
    uint8_t a = 0xEE;
    apq_link_on_step(&link_, &agent, 1, &o, &a);
    uint8_t a1 = a;
    apq_obs_t bad = next_obs(a, 0);
    bad.pos[0] = 25; /* off the 5x5 map */
    a = 0xEE;
    assert_int_equal(apq_link_on_step(&link_, &agent, 2, &bad, &a), APQ_LINK_DROP);
    assert_int_equal(a, 0xEE);
    assert_int_equal(link_.dropped_invalid, 1);
    assert_int_equal(link_.last_seq, 1); /* not consumed */
    assert_int_equal(agent.updates, 0);
    /* seq 1 is still the cached one */
    assert_int_equal(apq_link_on_step(&link_, &agent, 1, &o, &a), APQ_LINK_ANSWER);
    assert_int_equal(a, a1);
    /* a valid seq 2 is then accepted */
    apq_obs_t good = next_obs(a1, 0);
    assert_int_equal(apq_link_on_step(&link_, &agent, 2, &good, &a), APQ_LINK_ANSWER);
    assert_int_equal(agent.updates, 1);
    assert_int_equal(link_.answered, 2);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_init),
        cmocka_unit_test(test_duplicate_answers_cached_action_without_learning),
        cmocka_unit_test(test_trial_end_cached_as_none),
        cmocka_unit_test(test_stale_future_and_zero_dropped),
        cmocka_unit_test(test_invalid_observation_dropped),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
