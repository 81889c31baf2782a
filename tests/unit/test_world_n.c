/* test_world_n.c - one joint step of 3 and 4 robots: the collision rounds
 * worked by hand (a pair that collides while a third moves on, a chain a
 * collision stops round by round, a robot hit at its goal), the draws, the
 * mistiming refusal, and that two robots step exactly as they always did.
 *
 * The maps (cell = y * 5 + x, no walls):
 *   three:  c....   A 16 (1,3)  a 8    four:  c..d.   ... and D 23 (3,4)
 *           .b.a.   B 18 (3,3)  b 6           .b.a.       with goal d 3
 *           .....   C 24 (4,4)  c 0           .....
 *           .A.B.                             .A.B.
 *           ....C                             ...DC
 * Footprint 0.4: moving into a cell a robot is leaving sideways does not
 * touch, following a robot along a line does not, moving into a robot that
 * stays does (sim_collide.h; tests/unit/test_collide.c). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "apq_types.h"
#include "proc_params.h"
#include "rng.h"
#include "sim_world.h"

static sim_map_t map;
static sim_world_t world;

enum { N = APQ_ACTION_N, S = APQ_ACTION_S, Wd = APQ_ACTION_W, E = APQ_ACTION_E, NONE = APQ_ACTION_NONE };
enum { STEP = -2621, COLL = -6554 }; /* -0.04 and -0.1 in Q16.16 */

static const char *const three_map = "c....\n.b.a.\n.....\n.A.B.\n....C\n";
static const char *const four_map = "c..d.\n.b.a.\n.....\n.A.B.\n...DC\n";

static void load_text(const char *text, int mistime)
{
    sim_map_error_t err;
    assert_int_equal(sim_map_parse(text, strlen(text), "n.map", &map, &err), SIM_MAP_OK);
    sim_world_params_t p;
    proc_params_world_defaults(&p);
    p.mistime_enabled = mistime;
    char why[200];
    assert_int_equal(sim_world_init(&world, &map, &p, why, sizeof why), 0);
}

static sim_step_result_t outcome(const uint16_t *pos, const uint8_t *act)
{
    const uint8_t succ[APQ_MAX_ROBOTS] = {1, 1, 1, 1};
    sim_step_result_t r;
    memset(&r, 0xCD, sizeof r);
    sim_world_outcome(&world, pos, act, succ, &r);
    return r;
}

/* next, reward and collided_robot of robot k */
static void expect_robot(const sim_step_result_t *r, int k, int next, int reward, int collided)
{
    if (r->next[k] != next || r->reward[k] != reward || r->collided_robot[k] != collided) {
        print_error("robot %d: next %d reward %d collided %d; expected %d %d %d\n", k, r->next[k], r->reward[k],
                    r->collided_robot[k], next, reward, collided);
        fail();
    }
}

static void test_init_counts_and_mistiming_refused(void **state)
{
    load_text(three_map, 0);
    assert_int_equal(map.num_robots, 3);
    assert_int_equal(world.shortest[0], 4);
    assert_int_equal(world.shortest[1], 4);
    assert_int_equal(world.shortest[2], 8);
    assert_int_equal(world.shortest[3], 0);
    load_text(four_map, 0);
    assert_int_equal(world.shortest[3], 4);
    /* the mistiming penalty is for two robots */
    sim_world_params_t p;
    proc_params_world_defaults(&p);
    p.mistime_enabled = 1;
    char why[200] = "";
    static sim_world_t w;
    assert_int_equal(sim_world_init(&w, &map, &p, why, sizeof why), -1);
    assert_non_null(strstr(why, "mistiming penalty is defined for two robots; map n has 4"));
    /* a map struct with a robot count out of range */
    p.mistime_enabled = 0;
    static sim_map_t bad;
    bad = map;
    bad.num_robots = 5;
    assert_int_equal(sim_world_init(&w, &bad, &p, why, sizeof why), -1);
    assert_non_null(strstr(why, "has 5 robots; 2 to 4 supported"));
    bad.num_robots = 1;
    assert_int_equal(sim_world_init(&w, &bad, &p, why, sizeof why), -1);
}

/* A and B both into 17 collide; C, two cells away, moves on. */
static void test_crossing_pair_collides_third_moves(void **state)
{
    load_text(three_map, 0);
    const uint16_t pos[APQ_MAX_ROBOTS] = {16, 18, 24};
    const uint8_t act[APQ_MAX_ROBOTS] = {E, Wd, N};
    sim_step_result_t r = outcome(pos, act);
    assert_int_equal(r.collided, 1);
    expect_robot(&r, 0, 16, COLL, 1);
    expect_robot(&r, 1, 18, COLL, 1);
    /* C goes north to 19, past B's east side: a step, no collision */
    expect_robot(&r, 2, 19, STEP, 0);
    /* entries past num_robots are 0 */
    assert_int_equal(r.next[3], 0);
    assert_int_equal(r.reward[3], 0);
    assert_int_equal(r.collided_robot[3], 0);
    /* without the pair's collision nobody collides: A N to 11, B W to 17, C N */
    const uint8_t act2[APQ_MAX_ROBOTS] = {N, Wd, N};
    r = outcome(pos, act2);
    assert_int_equal(r.collided, 0);
    expect_robot(&r, 0, 11, STEP, 0);
    expect_robot(&r, 1, 17, STEP, 0);
    expect_robot(&r, 2, 19, STEP, 0);
    /* the third robot enters the pair's target from below: all three into 17 */
    const uint16_t pos3[APQ_MAX_ROBOTS] = {16, 18, 22};
    const uint8_t act3[APQ_MAX_ROBOTS] = {E, Wd, N};
    r = outcome(pos3, act3);
    expect_robot(&r, 0, 16, COLL, 1);
    expect_robot(&r, 1, 18, COLL, 1);
    expect_robot(&r, 2, 22, COLL, 1);
}

/* Round 1: A (16 E) and B (18 W) collide in 17; C (11 S) enters 16 as A
 * leaves it sideways, which does not touch. Round 2: A stays, so C moving
 * into A's cell touches A: C stops too. */
static void test_chain_second_round(void **state)
{
    load_text(three_map, 0);
    const uint16_t pos[APQ_MAX_ROBOTS] = {16, 18, 11};
    const uint8_t act[APQ_MAX_ROBOTS] = {E, Wd, S};
    sim_step_result_t r = outcome(pos, act);
    assert_int_equal(r.collided, 1);
    expect_robot(&r, 0, 16, COLL, 1);
    expect_robot(&r, 1, 18, COLL, 1);
    expect_robot(&r, 2, 11, COLL, 1);
    /* the same moves of A and C with B going north instead: C follows A into 16 */
    const uint8_t act2[APQ_MAX_ROBOTS] = {E, N, S};
    r = outcome(pos, act2);
    assert_int_equal(r.collided, 0);
    expect_robot(&r, 0, 17, STEP, 0);
    expect_robot(&r, 1, 13, STEP, 0);
    expect_robot(&r, 2, 16, STEP, 0);
}

/* Four robots, three rounds: A and B collide (round 1), C stopped by A
 * (round 2), then D, which was following C south from 6 into 11, stopped by
 * C (round 3). */
static void test_four_robots_three_rounds(void **state)
{
    load_text(four_map, 0);
    assert_int_equal(map.num_robots, 4);
    const uint16_t pos[APQ_MAX_ROBOTS] = {16, 18, 11, 6};
    const uint8_t act[APQ_MAX_ROBOTS] = {E, Wd, S, S};
    sim_step_result_t r = outcome(pos, act);
    assert_int_equal(r.collided, 1);
    expect_robot(&r, 0, 16, COLL, 1);
    expect_robot(&r, 1, 18, COLL, 1);
    expect_robot(&r, 2, 11, COLL, 1);
    expect_robot(&r, 3, 6, COLL, 1);
    /* D following C, C following A, A moving on: a train, nobody collides */
    const uint8_t act2[APQ_MAX_ROBOTS] = {S, N, S, S};
    r = outcome(pos, act2);
    assert_int_equal(r.collided, 0);
    expect_robot(&r, 0, 21, STEP, 0);
    expect_robot(&r, 1, 13, STEP, 0);
    expect_robot(&r, 2, 16, STEP, 0);
    expect_robot(&r, 3, 11, STEP, 0);
    /* two pairs: C (24) and D (23) swap places and collide; A and B move on */
    const uint16_t pos3[APQ_MAX_ROBOTS] = {16, 18, 24, 23};
    const uint8_t act3[APQ_MAX_ROBOTS] = {N, N, Wd, E};
    r = outcome(pos3, act3);
    assert_int_equal(r.collided, 1);
    expect_robot(&r, 0, 11, STEP, 0);
    expect_robot(&r, 1, 13, STEP, 0);
    expect_robot(&r, 2, 24, COLL, 1);
    expect_robot(&r, 3, 23, COLL, 1);
    /* D moving from 2 onto its goal 3 pays a step; staying at 3 earns 0 */
    const uint16_t pos4[APQ_MAX_ROBOTS] = {16, 18, 24, 2};
    const uint8_t act4[APQ_MAX_ROBOTS] = {NONE, NONE, NONE, E};
    r = outcome(pos4, act4);
    expect_robot(&r, 3, 3, STEP, 0);
    const uint16_t pos5[APQ_MAX_ROBOTS] = {16, 18, 24, 3};
    r = outcome(pos5, act4);
    expect_robot(&r, 3, 3, 0, 0);
    expect_robot(&r, 2, 24, STEP, 0);
}

/* A robot at its goal stays; one moving into it collides, and both get the
 * collision reward, the one at its goal too. The robot not involved earns 0
 * at its goal. */
static void test_robot_at_goal_hit(void **state)
{
    load_text(three_map, 0);
    /* A at its goal 8; C moves north from 13 into 8; B at its goal 6 */
    const uint16_t pos[APQ_MAX_ROBOTS] = {8, 6, 13};
    const uint8_t act[APQ_MAX_ROBOTS] = {S, E, N};
    sim_step_result_t r = outcome(pos, act);
    assert_int_equal(r.collided, 1);
    expect_robot(&r, 0, 8, COLL, 1);
    expect_robot(&r, 1, 6, 0, 0);
    expect_robot(&r, 2, 13, COLL, 1);
    /* and a robot that stays because its move failed is hit the same way */
    const uint16_t pos2[APQ_MAX_ROBOTS] = {12, 6, 13};
    const uint8_t act2[APQ_MAX_ROBOTS] = {N, E, Wd}, succ2[APQ_MAX_ROBOTS] = {0, 1, 1};
    sim_world_outcome(&world, pos2, act2, succ2, &r);
    assert_int_equal(r.failed[0], 1);
    expect_robot(&r, 0, 12, COLL, 1);
    expect_robot(&r, 2, 13, COLL, 1);
    expect_robot(&r, 1, 6, 0, 0);
}

/* The rule does not depend on the robots' order: relabelling the robots
 * relabels the outcome (robots kept off their goals, whose cells differ). */
static void test_order_independent(void **state)
{
    load_text(four_map, 0);
    static const int perms[][4] = {{1, 0, 2, 3}, {3, 2, 1, 0}, {2, 3, 0, 1}, {1, 2, 3, 0}};
    rng_t rng;
    rng_seed(&rng, 17);
    int collisions = 0, multi_round = 0;
    for (int t = 0; t < 20000; t++) {
        uint16_t pos[APQ_MAX_ROBOTS];
        uint8_t act[APQ_MAX_ROBOTS];
        for (int k = 0; k < 4; k++) {
            int again;
            do {
                /* on the middle 3x3 block and its ring: cells 6..18 without the goals */
                pos[k] = (uint16_t)rng_below(&rng, 25);
                again = pos[k] == 0 || pos[k] == 3 || pos[k] == 6 || pos[k] == 8;
                for (int j = 0; j < k; j++) { again = again || pos[j] == pos[k]; }
            } while (again);
            act[k] = (uint8_t)rng_below(&rng, 5);
        }
        sim_step_result_t r = outcome(pos, act);
        collisions += r.collided;
        int first_round = 0;
        for (int i = 0; i < 4; i++) {
            for (int j = i + 1; j < 4; j++) {
                int mi = act[i] < 4 && sim_world_single_next(&world, pos[i], act[i]) != pos[i] ? act[i] : 4;
                int mj = act[j] < 4 && sim_world_single_next(&world, pos[j], act[j]) != pos[j] ? act[j] : 4;
                first_round += sim_collide_robots(&world.col, pos[i] % 5, pos[i] / 5, mi, pos[j] % 5, pos[j] / 5, mj);
            }
        }
        int stopped = 0;
        for (int k = 0; k < 4; k++) { stopped += r.collided_robot[k]; }
        multi_round += first_round == 0 ? 0 : stopped > 2 * first_round;
        for (size_t p = 0; p < sizeof perms / sizeof perms[0]; p++) {
            uint16_t ppos[APQ_MAX_ROBOTS];
            uint8_t pact[APQ_MAX_ROBOTS];
            for (int k = 0; k < 4; k++) {
                ppos[k] = pos[perms[p][k]];
                pact[k] = act[perms[p][k]];
            }
            sim_step_result_t q = outcome(ppos, pact);
            for (int k = 0; k < 4; k++) {
                assert_int_equal(q.next[k], r.next[perms[p][k]]);
                assert_int_equal(q.reward[k], r.reward[perms[p][k]]);
                assert_int_equal(q.collided_robot[k], r.collided_robot[perms[p][k]]);
                assert_int_equal(q.bumped[k], r.bumped[perms[p][k]]);
            }
        }
        /* no two robots end in one cell */
        for (int i = 0; i < 4; i++) {
            for (int j = i + 1; j < 4; j++) { assert_int_not_equal(r.next[i], r.next[j]); }
        }
    }
    /* the draw reaches the cases it is about */
    assert_true(collisions > 1000);
    assert_true(multi_round > 10);
}

/* One draw per robot not at its goal, robot 0 first; none for a robot at its goal. */
static void test_draws_three_robots(void **state)
{
    load_text(three_map, 0);
    rng_t rng, copy;
    rng_seed(&rng, 99);
    for (int i = 0; i < 500; i++) {
        /* far apart, none at its goal */
        const uint16_t pos[APQ_MAX_ROBOTS] = {20, 4, 2};
        const uint8_t act[APQ_MAX_ROBOTS] = {E, S, Wd};
        copy = rng;
        int c0 = rng_chance_q16(&copy, world.success_q16);
        int c1 = rng_chance_q16(&copy, world.success_q16);
        int c2 = rng_chance_q16(&copy, world.success_q16);
        sim_step_result_t r;
        sim_world_step(&world, pos, act, &rng, &r);
        assert_memory_equal(&rng, &copy, sizeof rng);
        assert_int_equal(r.next[0], c0 ? 21 : 20);
        assert_int_equal(r.next[1], c1 ? 9 : 4);
        assert_int_equal(r.next[2], c2 ? 1 : 2);
        assert_int_equal(r.failed[2], !c2);
    }
    /* robot 1 at its goal 6: draws for robots 0 and 2 only */
    const uint16_t pos[APQ_MAX_ROBOTS] = {20, 6, 2};
    const uint8_t act[APQ_MAX_ROBOTS] = {E, S, Wd};
    copy = rng;
    rng_next(&copy);
    rng_next(&copy);
    sim_step_result_t r;
    sim_world_step(&world, pos, act, &rng, &r);
    assert_memory_equal(&rng, &copy, sizeof rng);
}

/* Two robots: the outcome of every pair of cells, actions and successes on
 * 5x5 is the paper's rule as it was coded before N robots (a collision of
 * the pair: nothing moves, both get the collision reward). */
static void test_two_robots_unchanged(void **state)
{
    sim_map_error_t err;
    const char *text = ".....\n.b.a.\n.....\n.A.B.\n.....\n";
    assert_int_equal(sim_map_parse(text, strlen(text), "two.map", &map, &err), SIM_MAP_OK);
    assert_int_equal(map.num_robots, 2);
    sim_world_params_t p;
    proc_params_world_defaults(&p);
    char why[200];
    assert_int_equal(sim_world_init(&world, &map, &p, why, sizeof why), 0);
    int collided = 0;
    for (uint16_t p0 = 0; p0 < 25; p0++) {
        for (uint16_t p1 = 0; p1 < 25; p1++) {
            if (p0 == p1) { continue; }
            for (uint8_t a = 0; a < 25; a++) {
                for (uint8_t s = 0; s < 4; s++) {
                    const uint16_t pos[APQ_MAX_ROBOTS] = {p0, p1};
                    const uint8_t act[APQ_MAX_ROBOTS] = {(uint8_t)(a / 5), (uint8_t)(a % 5)};
                    const uint8_t succ[APQ_MAX_ROBOTS] = {(uint8_t)(s & 1), (uint8_t)(s >> 1)};
                    sim_step_result_t r;
                    sim_world_outcome(&world, pos, act, succ, &r);
                    /* the old rule */
                    int move[2];
                    for (int k = 0; k < 2; k++) {
                        int at_goal = pos[k] == map.goal[k];
                        move[k] = at_goal || act[k] > 3 || !succ[k] ? SIM_MOVE_STAY
                                  : sim_world_single_next(&world, pos[k], act[k]) == pos[k] ? SIM_MOVE_STAY
                                                                                            : act[k];
                    }
                    int hit = sim_collide_robots(&world.col, p0 % 5, p0 / 5, move[0], p1 % 5, p1 / 5, move[1]);
                    collided += hit;
                    assert_int_equal(r.collided, hit);
                    for (int k = 0; k < 2; k++) {
                        int next = hit ? pos[k] : move[k] == SIM_MOVE_STAY ? pos[k]
                                                  : sim_map_neighbour(&map, pos[k], move[k]);
                        int reward = hit ? COLL : pos[k] == map.goal[k] ? 0 : STEP;
                        assert_int_equal(r.next[k], next);
                        assert_int_equal(r.reward[k], reward);
                        assert_int_equal(r.collided_robot[k], hit);
                    }
                    for (int k = 2; k < APQ_MAX_ROBOTS; k++) {
                        assert_int_equal(r.next[k], 0);
                        assert_int_equal(r.collided_robot[k], 0);
                    }
                }
            }
        }
    }
    assert_true(collided > 1000);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_init_counts_and_mistiming_refused),
        cmocka_unit_test(test_crossing_pair_collides_third_moves),
        cmocka_unit_test(test_chain_second_round),
        cmocka_unit_test(test_four_robots_three_rounds),
        cmocka_unit_test(test_robot_at_goal_hit),
        cmocka_unit_test(test_order_independent),
        cmocka_unit_test(test_draws_three_robots),
        cmocka_unit_test(test_two_robots_unchanged),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
