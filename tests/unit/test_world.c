/* test_world.c - one joint step of the two-robot grid world (section V):
 * rewards, goals, collisions, the mistiming penalty, the success draws.
 *
 * 5x5 map (maps/5x5.map): cell = y * 5 + x. A starts at 16 (1,3) with goal
 * 8 (3,1); B starts at 18 (3,3) with goal 6 (1,1). No walls. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <math.h>
#include <string.h>
#include <cmocka.h>

#include "apq_types.h"
#include "proc_params.h"
#include "sim_world.h"

static sim_map_t map;
static sim_world_t world;

enum { N = APQ_ACTION_N, S = APQ_ACTION_S, Wd = APQ_ACTION_W, E = APQ_ACTION_E, NONE = APQ_ACTION_NONE };

static void load_world(int mistime)
{
    char path[1024];
    const char *root = getenv("APQ_REPO");
    snprintf(path, sizeof path, "%s/maps/5x5.map", root ? root : ".");
    sim_map_error_t err;
    assert_int_equal(sim_map_load(path, &map, &err), SIM_MAP_OK);
    sim_world_params_t p;
    proc_params_world_defaults(&p);
    p.mistime_enabled = mistime;
    char why[200];
    assert_int_equal(sim_world_init(&world, &map, &p, why, sizeof why), 0);
}

static sim_step_result_t outcome(uint16_t p0, uint16_t p1, uint8_t a0, uint8_t a1, uint8_t s0, uint8_t s1)
{
    uint16_t pos[APQ_MAX_ROBOTS] = {p0, p1};
    uint8_t act[APQ_MAX_ROBOTS] = {a0, a1};
    uint8_t succ[APQ_MAX_ROBOTS] = {s0, s1};
    sim_step_result_t r;
    memset(&r, 0xCD, sizeof r);
    sim_world_outcome(&world, pos, act, succ, &r);
    return r;
}

static void test_defaults_and_rounding(void **state)
{
    sim_world_params_t p;
    proc_params_world_defaults(&p);
    assert_true(p.success_prob == 0.9);
    assert_true(p.footprint == 0.4);
    assert_true(p.reward_step == -0.04);
    assert_true(p.reward_collision == -0.1);
    assert_int_equal(p.mistime_enabled, 0);
    assert_true(p.reward_mistime == -0.15);
    load_world(0);
    /* -0.04 * 65536 = -2621.44 -> -2621; -0.1 -> -6553.6 -> -6554;
     * -0.15 -> -9830.4 -> -9830; 0.9 -> 58982.4 -> 58982 */
    assert_int_equal(world.reward_step_q16, -2621);
    assert_int_equal(world.reward_collision_q16, -6554);
    assert_int_equal(world.reward_mistime_q16, -9830);
    assert_int_equal(world.success_q16, 58982);
    assert_int_equal(world.shortest[0], 4);
    assert_int_equal(world.shortest[1], 4);
    /* (the conversion itself: test_q16.c) */
}

static void test_init_rejects_bad_params(void **state)
{
    load_world(0);
    sim_world_params_t good, p;
    proc_params_world_defaults(&good);
    char why[200];
    static sim_world_t w;
#define REJECT(field, value, needle)                                            \
    do {                                                                        \
        p = good;                                                               \
        p.field = value;                                                        \
        why[0] = '\0';                                                          \
        assert_int_equal(sim_world_init(&w, &map, &p, why, sizeof why), -1);   \
        assert_non_null(strstr(why, needle));                                   \
    } while (0)
    REJECT(success_prob, 0.0, "success probability");
    REJECT(success_prob, -0.1, "success probability");
    REJECT(success_prob, 1.0001, "success probability");
    REJECT(success_prob, NAN, "success probability");
    REJECT(footprint, 0.0, "footprint");
    REJECT(footprint, 1.0, "footprint");
    REJECT(footprint, -0.3, "footprint");
    REJECT(footprint, NAN, "footprint");
    REJECT(reward_step, 0.0, "negative");
    REJECT(reward_step, 0.04, "negative");
    REJECT(reward_collision, 0.0, "negative");
    REJECT(reward_mistime, 0.0, "negative");
    REJECT(reward_step, -101.0, "above -100");
    REJECT(reward_collision, -1000.0, "above -100");
    REJECT(reward_step, NAN, "negative");
#undef REJECT
    p = good;
    p.success_prob = 1.0;
    assert_int_equal(sim_world_init(&w, &map, &p, why, sizeof why), 0);
    assert_int_equal(w.success_q16, 65536);
}

static void test_step_rewards_and_moves(void **state)
{
    load_world(0);
    /* A north to 11, B west to 17 */
    sim_step_result_t r = outcome(16, 18, N, Wd, 1, 1);
    assert_int_equal(r.collided, 0);
    assert_int_equal(r.next[0], 11);
    assert_int_equal(r.next[1], 17);
    assert_int_equal(r.reward[0], -2621);
    assert_int_equal(r.reward[1], -2621);
    assert_true(!r.bumped[0] && !r.bumped[1] && !r.failed[0] && !r.failed[1]);
    /* each direction */
    r = outcome(12, 0, S, E, 1, 1);
    assert_int_equal(r.next[0], 17);
    assert_int_equal(r.next[1], 1);
    /* a failed move stays and still pays the step */
    r = outcome(16, 18, N, Wd, 0, 1);
    assert_int_equal(r.next[0], 16);
    assert_int_equal(r.failed[0], 1);
    assert_int_equal(r.reward[0], -2621);
    assert_int_equal(r.next[1], 17);
    /* an action other than N..E stays, with the step reward */
    r = outcome(16, 18, NONE, 0xFF, 1, 1);
    assert_int_equal(r.next[0], 16);
    assert_int_equal(r.next[1], 18);
    assert_int_equal(r.reward[0], -2621);
    assert_int_equal(r.collided, 0);
}

static void test_collision_no_transition(void **state)
{
    load_world(0);
    /* both into 17 */
    sim_step_result_t r = outcome(16, 18, E, Wd, 1, 1);
    assert_int_equal(r.collided, 1);
    assert_int_equal(r.next[0], 16);
    assert_int_equal(r.next[1], 18);
    assert_int_equal(r.reward[0], -6554);
    assert_int_equal(r.reward[1], -6554);
    /* a robot at its goal that is run into gets the collision reward too */
    r = outcome(8, 7, N, E, 1, 1);
    assert_int_equal(r.collided, 1);
    assert_int_equal(r.next[0], 8);
    assert_int_equal(r.next[1], 7);
    assert_int_equal(r.reward[0], -6554);
    assert_int_equal(r.reward[1], -6554);
}

static void test_robot_at_goal_stays(void **state)
{
    load_world(0);
    for (uint8_t a = 0; a <= NONE; a++) {
        for (uint8_t s = 0; s < 2; s++) {
            /* robot 0 at its goal 8; robot 1 moves north from 18 to 13 */
            sim_step_result_t r = outcome(8, 18, a, N, s, 1);
            assert_int_equal(r.next[0], 8);
            assert_int_equal(r.reward[0], 0);
            assert_int_equal(r.failed[0], 0);
            assert_int_equal(r.bumped[0], 0);
            assert_int_equal(r.next[1], 13);
            assert_int_equal(r.reward[1], -2621);
            /* robot 1 at its goal 6 */
            r = outcome(16, 6, N, a, 1, s);
            assert_int_equal(r.next[1], 6);
            assert_int_equal(r.reward[1], 0);
            assert_int_equal(r.next[0], 11);
            assert_int_equal(r.reward[0], -2621);
        }
    }
    /* both at their goals: 0 and 0 */
    sim_step_result_t r = outcome(8, 6, S, S, 1, 1);
    assert_int_equal(r.reward[0], 0);
    assert_int_equal(r.reward[1], 0);
    assert_int_equal(r.next[0], 8);
    assert_int_equal(r.next[1], 6);
    /* a robot on the other's goal is not at its own */
    r = outcome(6, 8, S, S, 1, 1);
    assert_int_equal(r.next[0], 11);
    assert_int_equal(r.next[1], 13);
    assert_int_equal(r.reward[0], -2621);
}

static void test_mistiming(void **state)
{
    /* without the penalty: robot 0 arrives (13 -> 8), robot 1 away */
    load_world(0);
    sim_step_result_t r = outcome(13, 18, N, Wd, 1, 1);
    assert_int_equal(r.next[0], 8);
    assert_int_equal(r.reward[0], -2621);
    assert_int_equal(r.reward[1], -2621);

    load_world(1);
    /* robot 0 arrives while robot 1 stays away: both -0.15 = -9830 */
    r = outcome(13, 18, N, Wd, 1, 1);
    assert_int_equal(r.next[0], 8);
    assert_int_equal(r.next[1], 17);
    assert_int_equal(r.reward[0], -9830);
    assert_int_equal(r.reward[1], -9830);
    /* robot 1 arrives (7 -> 6) while robot 0 is away */
    r = outcome(16, 7, N, Wd, 1, 1);
    assert_int_equal(r.next[1], 6);
    assert_int_equal(r.reward[0], -9830);
    assert_int_equal(r.reward[1], -9830);
    /* robot 0 arrives and robot 1's move to its goal fails: mistimed */
    r = outcome(13, 7, N, Wd, 1, 0);
    assert_int_equal(r.next[0], 8);
    assert_int_equal(r.next[1], 7);
    assert_int_equal(r.reward[0], -9830);
    assert_int_equal(r.reward[1], -9830);
    /* both arrive in the same step: no penalty */
    r = outcome(13, 7, N, Wd, 1, 1);
    assert_int_equal(r.next[0], 8);
    assert_int_equal(r.next[1], 6);
    assert_int_equal(r.reward[0], -2621);
    assert_int_equal(r.reward[1], -2621);
    /* robot 0 already waiting at its goal, robot 1 arrives: synchronised */
    r = outcome(8, 7, S, Wd, 1, 1);
    assert_int_equal(r.next[1], 6);
    assert_int_equal(r.reward[0], 0);
    assert_int_equal(r.reward[1], -2621);
    /* robot 0 waiting, robot 1 not arriving: nobody arrives, no penalty */
    r = outcome(8, 18, S, N, 1, 1);
    assert_int_equal(r.reward[0], 0);
    assert_int_equal(r.reward[1], -2621);
    /* nobody arrives */
    r = outcome(16, 18, N, Wd, 1, 1);
    assert_int_equal(r.reward[0], -2621);
    assert_int_equal(r.reward[1], -2621);
    /* a collision on the way into the goal: collision reward only */
    r = outcome(13, 3, N, S, 1, 1);
    assert_int_equal(r.collided, 1);
    assert_int_equal(r.reward[0], -6554);
    assert_int_equal(r.reward[1], -6554);
}

static void test_step_success_rate_and_draws(void **state)
{
    load_world(0);
    rng_t rng, copy;
    rng_seed(&rng, 2024);
    unsigned ok[APQ_MAX_ROBOTS] = {0, 0};
    const unsigned steps = 20000;
    for (unsigned i = 0; i < steps; i++) {
        /* corners 0 and 24: far apart, no bumps (E and W are open) */
        uint16_t pos[APQ_MAX_ROBOTS] = {0, 24};
        uint8_t act[APQ_MAX_ROBOTS] = {E, Wd};
        copy = rng;
        int c0 = rng_chance_q16(&copy, world.success_q16);
        int c1 = rng_chance_q16(&copy, world.success_q16);
        sim_step_result_t r;
        sim_world_step(&world, pos, act, &rng, &r);
        /* exactly two draws, robot 0 first */
        assert_memory_equal(&rng, &copy, sizeof rng);
        assert_int_equal(r.failed[0], !c0);
        assert_int_equal(r.failed[1], !c1);
        assert_int_equal(r.next[0], c0 ? 1 : 0);
        assert_int_equal(r.next[1], c1 ? 23 : 24);
        ok[0] += !r.failed[0];
        ok[1] += !r.failed[1];
    }
    /* p = 58982 / 65536 = 0.89999: 18000 expected, sd 42 */
    assert_in_range(ok[0], 17700, 18300);
    assert_in_range(ok[1], 17700, 18300);

    /* robot 0 at its goal: one draw, for robot 1 */
    for (int i = 0; i < 200; i++) {
        uint16_t pos[APQ_MAX_ROBOTS] = {8, 24};
        uint8_t act[APQ_MAX_ROBOTS] = {N, Wd};
        copy = rng;
        int c1 = rng_chance_q16(&copy, world.success_q16);
        sim_step_result_t r;
        sim_world_step(&world, pos, act, &rng, &r);
        assert_memory_equal(&rng, &copy, sizeof rng);
        assert_int_equal(r.failed[1], !c1);
        assert_int_equal(r.failed[0], 0);
    }
    /* robot 1 at its goal: one draw, for robot 0 */
    for (int i = 0; i < 200; i++) {
        uint16_t pos[APQ_MAX_ROBOTS] = {0, 6};
        uint8_t act[APQ_MAX_ROBOTS] = {E, Wd};
        copy = rng;
        int c0 = rng_chance_q16(&copy, world.success_q16);
        sim_step_result_t r;
        sim_world_step(&world, pos, act, &rng, &r);
        assert_memory_equal(&rng, &copy, sizeof rng);
        assert_int_equal(r.failed[0], !c0);
    }
    /* both at their goals: no draw */
    copy = rng;
    uint16_t pos[APQ_MAX_ROBOTS] = {8, 6};
    uint8_t act[APQ_MAX_ROBOTS] = {N, N};
    sim_step_result_t r;
    sim_world_step(&world, pos, act, &rng, &r);
    assert_memory_equal(&rng, &copy, sizeof rng);
    /* a robot that answers no action still draws (it is not at its goal) */
    uint16_t pos2[APQ_MAX_ROBOTS] = {0, 24};
    uint8_t act2[APQ_MAX_ROBOTS] = {NONE, NONE};
    copy = rng;
    rng_next(&copy);
    rng_next(&copy);
    sim_world_step(&world, pos2, act2, &rng, &r);
    assert_memory_equal(&rng, &copy, sizeof rng);
}

static void test_step_without_rng_always_succeeds(void **state)
{
    load_world(0);
    for (uint16_t p0 = 0; p0 < 25; p0++) {
        for (uint8_t a = 0; a < 4; a++) {
            uint16_t pos[APQ_MAX_ROBOTS] = {p0, (uint16_t)(p0 == 24 ? 0 : 24)};
            uint8_t act[APQ_MAX_ROBOTS] = {a, N};
            sim_step_result_t r;
            sim_world_step(&world, pos, act, NULL, &r);
            assert_int_equal(r.failed[0], 0);
            assert_int_equal(r.failed[1], 0);
            if (!r.collided && !r.bumped[0] && p0 != map.goal[0]) {
                assert_int_equal(r.next[0], sim_world_single_next(&world, p0, a));
                assert_int_not_equal(r.next[0], p0);
            }
        }
    }
    /* the same as sim_world_outcome with both successes */
    uint16_t pos[APQ_MAX_ROBOTS] = {16, 18};
    uint8_t act[APQ_MAX_ROBOTS] = {N, Wd}, succ[APQ_MAX_ROBOTS] = {1, 1};
    sim_step_result_t a, b;
    sim_world_step(&world, pos, act, NULL, &a);
    sim_world_outcome(&world, pos, act, succ, &b);
    assert_memory_equal(&a, &b, sizeof a);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_defaults_and_rounding),
        cmocka_unit_test(test_init_rejects_bad_params),
        cmocka_unit_test(test_step_rewards_and_moves),
        cmocka_unit_test(test_collision_no_transition),
        cmocka_unit_test(test_robot_at_goal_stays),
        cmocka_unit_test(test_mistiming),
        cmocka_unit_test(test_step_success_rate_and_draws),
        cmocka_unit_test(test_step_without_rng_always_succeeds),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
