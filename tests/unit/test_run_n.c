/* test_run_n.c - runs of 3 and 4 robots (sim_run with fixed actions): trial
 * ends, arrival steps, rewards, the visited set, the evaluation's verdict
 * with the joint optimum not known, and what the two-robot-only parts (the
 * equilibrium check, the stochastic verdict, the policy log) say instead of
 * a number; summary.json with arrays of length N.
 *
 * The three-robot map (cell = y * 5 + x, no walls):
 *     c.C..    A 16 (1,3) -> a 8 (3,1): N N E E (vertical first), 4 moves
 *     .b.a.    B 18 (3,3) -> b 6 (1,1): W W N N (horizontal first), 4 moves
 *     .....    C 2 (2,0)  -> c 0 (0,0): W W, 2 moves, then waits at its goal
 *     .A.B.
 *     .....
 * With every move succeeding, the three paths never touch (B follows A one
 * step behind; C is done before A reaches row 1), so a trial takes 4 steps. */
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
#include "sim_joint.h"
#include "sim_policy.h"
#include "sim_run.h"
#include "sim_summary.h"
#include "sim_verdict.h"

enum { STEP = -2621, COLL = -6554 };

static const char *const three_map = "c.C..\n.b.a.\n.....\n.A.B.\n.....\n";
/* four robots on an open 8x8, their paths crossing: A (0,3) -> a (7,4), B (7,3) -> b (0,4),
 * C (3,7) -> c (3,0), D (3,4) -> d (5,7) */
static const char *const four_map =
    "...c....\n"
    "........\n"
    "........\n"
    "A......B\n"
    "b..D...a\n"
    "........\n"
    "........\n"
    "...C.d..\n";

static sim_map_t map;
static sim_world_t world;
static sim_joint_t joint;
static sim_run_t run;

static void load(const char *text, double success)
{
    sim_map_error_t err;
    assert_int_equal(sim_map_parse(text, strlen(text), "n.map", &map, &err), SIM_MAP_OK);
    sim_world_params_t p;
    proc_params_world_defaults(&p);
    p.success_prob = success;
    char why[200];
    assert_int_equal(sim_world_init(&world, &map, &p, why, sizeof why), 0);
    assert_int_equal(sim_joint_solve(&world, 0, &joint, why, sizeof why), 0);
}

static sim_run_params_t params(uint32_t trials, uint32_t eval_every, uint32_t step_cap, uint64_t seed)
{
    sim_run_params_t p = {.trials = trials, .step_cap = step_cap, .eval_every = eval_every, .seed = seed};
    char why[200];
    assert_int_equal(sim_run_check_params(&p, why, sizeof why), 0);
    return p;
}

static uint8_t toward(int robot, uint16_t pos, int vertical_first)
{
    int w = map.width;
    int x = pos % w, y = pos / w, gx = map.goal[robot] % w, gy = map.goal[robot] / w;
    uint8_t v = y > gy ? APQ_ACTION_N : y < gy ? APQ_ACTION_S : APQ_ACTION_NONE;
    uint8_t h = x < gx ? APQ_ACTION_E : x > gx ? APQ_ACTION_W : APQ_ACTION_NONE;
    uint8_t first = vertical_first ? v : h, second = vertical_first ? h : v;
    if (first != APQ_ACTION_NONE) { return first; }
    if (second != APQ_ACTION_NONE) { return second; }
    return APQ_ACTION_N; /* at the goal: anything */
}

static void shortest_actions(const apq_obs_t *o, uint8_t act[APQ_MAX_ROBOTS])
{
    memset(act, APQ_ACTION_NONE, APQ_MAX_ROBOTS);
    for (int r = 0; r < map.num_robots; r++) { act[r] = toward(r, o->pos[r], r % 2 == 0); }
}

static void test_joint_state_and_totals(void **state)
{
    load(three_map, 1.0);
    assert_int_equal(sim_run_states_total(&world), 25u * 24u * 23u);
    const uint16_t pos[APQ_MAX_ROBOTS] = {16, 18, 2};
    assert_int_equal(sim_run_joint_state(&world, pos), (16u * 25u + 18u) * 25u + 2u);
    load(four_map, 1.0);
    assert_int_equal(map.num_robots, 4);
    assert_true(sim_run_states_total(&world) == 64ull * 63ull * 62ull * 61ull);
    const uint16_t pos4[APQ_MAX_ROBOTS] = {63, 62, 61, 60};
    assert_true(sim_run_joint_state(&world, pos4) == ((63ull * 64u + 62u) * 64u + 61u) * 64u + 60u);
    /* two robots: pos0 * cells + pos1, f (f - 1) */
    load(".....\n.b.a.\n.....\n.A.B.\n.....\n", 1.0);
    assert_int_equal(sim_run_states_total(&world), 25u * 24u);
    assert_int_equal(sim_run_joint_state(&world, pos), 16u * 25u + 18u);
}

/* The joint optimum of 3 robots comes from the N-agent search (sim_mapf):
 * known, the solo paths compatible here (sum 4 + 4 + 2 = 10, makespan 4). */
static void test_joint_of_three(void **state)
{
    load(three_map, 1.0);
    assert_int_equal(joint.num_robots, 3);
    assert_int_equal(joint.known, 1);
    assert_int_equal(joint.exists, 1);
    assert_int_equal(joint.optimal_sum, 10);
    assert_int_equal(joint.optimal_makespan, 4);
    assert_string_equal(joint.unknown_why, "");
    assert_int_equal(joint.shortest[0], 4);
    assert_int_equal(joint.shortest[1], 4);
    assert_int_equal(joint.shortest[2], 2);
    assert_int_equal(joint.eval_cap, 16);
    char why[300];
    assert_int_equal(sim_joint_plan_exists(&joint, why, sizeof why), 1);
    static sim_joint_t j2;
    assert_int_equal(sim_joint_solve_required("test", "n.map", &world, &j2), 0);
    const int32_t at_bound[APQ_MAX_ROBOTS] = {4, 4, 2}, late[APQ_MAX_ROBOTS] = {4, 6, 2},
                  missing[APQ_MAX_ROBOTS] = {4, 4, -1};
    assert_int_equal(sim_joint_is_optimal(&joint, at_bound, 0), 1);
    assert_int_equal(sim_joint_is_optimal(&joint, at_bound, 1), 0);
    assert_int_equal(sim_joint_is_optimal(&joint, late, 0), 0);
    assert_int_equal(sim_joint_is_optimal(&joint, missing, 0), 0);
    /* an optimum not known (the search hit a limit): nothing is made up, the
     * eval cap comes from the shortest paths, the mains go ahead, and an
     * evaluation is solved only at the single-agent lower bound */
    j2 = joint;
    j2.known = j2.exists = 0;
    j2.optimal_sum = j2.optimal_makespan = -1;
    snprintf(j2.unknown_why, sizeof j2.unknown_why, "the joint search of 3 robots hit a limit (test)");
    assert_int_equal(sim_joint_eval_cap(&j2), 16);
    assert_int_equal(sim_joint_plan_exists(&j2, why, sizeof why), -1);
    assert_non_null(strstr(why, "hit a limit"));
    assert_int_equal(sim_joint_is_optimal(&j2, at_bound, 0), 1);
    assert_int_equal(sim_joint_is_optimal(&j2, at_bound, 1), 0);
    assert_int_equal(sim_joint_is_optimal(&j2, late, 0), 0);
    assert_int_equal(sim_joint_is_optimal(&j2, missing, 0), 0);
    /* the pair search refuses other counts */
    assert_int_equal(sim_joint_solve_pair(&world, 0, &j2, why, sizeof why), -1);
    assert_non_null(strstr(why, "for two robots; map n has 3"));
}

static void test_three_robot_trials(void **state)
{
    load(three_map, 1.0);
    sim_run_params_t p = params(3, 3, 100, 1);
    assert_int_equal(sim_run_start(&run, &world, &joint, &p), 0);
    int trials = 0, evals = 0;
    for (int guard = 0; guard < 100 && !run.finished; guard++) {
        const apq_obs_t *o = sim_run_observation(&run);
        uint8_t act[APQ_MAX_ROBOTS];
        shortest_actions(o, act);
        if (o->flags & APQ_FLAG_TRIAL_END) { memset(act, APQ_ACTION_NONE, sizeof act); }
        sim_trial_summary_t t;
        sim_eval_summary_t e;
        const int ev = sim_run_advance(&run, act, &t, &e);
        if (ev & SIM_EVENT_TRIAL) {
            trials++;
            assert_int_equal(t.trial, trials);
            assert_int_equal(t.num_robots, 3);
            assert_int_equal(t.steps, 4);
            assert_int_equal(t.success, 1);
            assert_int_equal(t.collisions, 0);
            /* A and B pay four steps; C two, then waits at its goal for 0 */
            assert_int_equal(t.reward_sum[0], 4 * STEP);
            assert_int_equal(t.reward_sum[1], 4 * STEP);
            assert_int_equal(t.reward_sum[2], 2 * STEP);
            assert_int_equal(t.reward_sum[3], 0);
            assert_int_equal(t.arrival_step[0], 4);
            assert_int_equal(t.arrival_step[1], 4);
            assert_int_equal(t.arrival_step[2], 2);
            /* the same 5 joint states each trial: start + one per step */
            assert_int_equal(t.states_explored, 5);
        }
        if (ev & SIM_EVENT_EVAL) {
            evals++;
            assert_int_equal(e.after_trial, 3);
            assert_int_equal(e.num_robots, 3);
            assert_int_equal(e.steps, 4);
            assert_int_equal(e.arrival_step[2], 2);
            assert_int_equal(e.arrival_sum, 10);
            assert_int_equal(e.makespan, 4);
            assert_int_equal(e.shortest[2], 2);
            assert_int_equal(e.final_pos[0], 8);
            assert_int_equal(e.final_pos[1], 6);
            assert_int_equal(e.final_pos[2], 0);
            assert_int_equal(e.cap, 16);
            /* the optimum, every robot at its lower bound: solved */
            assert_int_equal(e.optimal_sum, 10);
            assert_int_equal(e.solved, 1);
            assert_int_equal(e.converged_trial, 3);
        }
    }
    assert_int_equal(run.finished, 1);
    assert_int_equal(trials, 3);
    assert_int_equal(evals, 1);
    assert_int_equal(run.steps_total, 3 * 4 + 4);
    sim_run_free(&run);
}

/* Nobody moves: a learning trial fails at the step cap; an evaluation in
 * which A and B run into each other first counts the collision, is not solved. */
static void test_three_robot_cap_and_collision(void **state)
{
    load(three_map, 1.0);
    sim_run_params_t p = params(1, 1, 7, 1);
    assert_int_equal(sim_run_start(&run, &world, &joint, &p), 0);
    int evals = 0, trials = 0, eval_step = 0;
    for (int guard = 0; guard < 100 && !run.finished; guard++) {
        const apq_obs_t *o = sim_run_observation(&run);
        uint8_t act[APQ_MAX_ROBOTS];
        memset(act, APQ_ACTION_NONE, sizeof act);
        if (o->mode == APQ_MODE_EVAL && !(o->flags & APQ_FLAG_TRIAL_END)) {
            shortest_actions(o, act);
            if (eval_step++ == 0) {
                act[0] = APQ_ACTION_E; /* A and B both into 17 */
                act[1] = APQ_ACTION_W;
            }
        }
        sim_trial_summary_t t;
        sim_eval_summary_t e;
        const int ev = sim_run_advance(&run, act, &t, &e);
        if (ev & SIM_EVENT_TRIAL) {
            trials++;
            assert_int_equal(t.steps, 7);
            assert_int_equal(t.success, 0);
            for (int r = 0; r < 3; r++) {
                assert_int_equal(t.reward_sum[r], 7 * STEP);
                assert_int_equal(t.arrival_step[r], -1);
            }
            assert_int_equal(t.states_explored, 1);
        }
        if (ev & SIM_EVENT_EVAL) {
            evals++;
            assert_int_equal(e.collisions, 1);
            assert_int_equal(e.solved, 0);
            /* one step lost to the collision: A and B arrive at 5; C, not in it, at 2 */
            assert_int_equal(e.arrival_step[0], 5);
            assert_int_equal(e.arrival_step[1], 5);
            assert_int_equal(e.arrival_step[2], 2);
            assert_int_equal(e.arrival_sum, 12);
            assert_int_equal(e.makespan, 5);
            assert_int_equal(e.converged_trial, -1);
        }
    }
    assert_int_equal(trials, 1);
    assert_int_equal(evals, 1);
    sim_run_free(&run);
}

static int cmp_u64(const void *a, const void *b)
{
    const uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return x < y ? -1 : x > y;
}

/* Four robots playing at random (each stops at its goal, so trials end):
 * the set counts every
 * distinct joint state once, through several doublings (past 49,152 states,
 * 3/4 of the first 2^16 slots), as a sorted list of every visited state says. */
static void test_four_robot_visited_set(void **state)
{
    load(four_map, 0.9);
    sim_run_params_t p = params(400, 1000, 2000, 7);
    assert_int_equal(sim_run_start(&run, &world, &joint, &p), 0);
    const size_t max_seen = 400u * 2001u + 16u;
    uint64_t *seen = malloc(max_seen * sizeof *seen);
    assert_non_null(seen);
    size_t n = 0;
    rng_t pick;
    rng_seed(&pick, 3);
    int trials = 0;
    uint32_t last_explored = 0;
    const apq_obs_t *o = sim_run_observation(&run);
    seen[n++] = sim_run_joint_state(&world, o->pos);
    while (!run.finished) {
        o = sim_run_observation(&run);
        const int learning = o->mode == APQ_MODE_LEARN;
        uint8_t act[APQ_MAX_ROBOTS];
        for (int r = 0; r < 4; r++) { act[r] = (uint8_t)rng_below(&pick, 4); }
        if (o->flags & APQ_FLAG_TRIAL_END) { memset(act, APQ_ACTION_NONE, sizeof act); }
        sim_trial_summary_t t;
        sim_eval_summary_t e;
        const int ev = sim_run_advance(&run, act, &t, &e);
        o = sim_run_observation(&run);
        if (learning && !(ev & (SIM_EVENT_TRIAL | SIM_EVENT_EVAL)) && !run.finished) {
            assert_true(n < max_seen);
            seen[n++] = sim_run_joint_state(&world, o->pos);
            /* no two robots share a cell, ever */
            for (int i = 0; i < 4; i++) {
                for (int j = i + 1; j < 4; j++) { assert_int_not_equal(o->pos[i], o->pos[j]); }
            }
        }
        if ((ev & SIM_EVENT_TRIAL) && !run.finished && sim_run_observation(&run)->mode == APQ_MODE_LEARN) {
            seen[n++] = sim_run_joint_state(&world, sim_run_observation(&run)->pos); /* the next trial's start */
        }
        if (ev & SIM_EVENT_TRIAL) {
            trials++;
            assert_int_equal(t.num_robots, 4);
            assert_true((uint32_t)t.states_explored >= last_explored);
            last_explored = (uint32_t)t.states_explored;
            if (t.success) {
                for (int r = 0; r < 4; r++) { assert_true(t.arrival_step[r] >= 1 && t.arrival_step[r] <= t.steps); }
            } else {
                assert_int_equal(t.steps, 2000);
            }
        }
    }
    qsort(seen, n, sizeof *seen, cmp_u64);
    size_t distinct = 0;
    for (size_t i = 0; i < n; i++) { distinct += i == 0 || seen[i] != seen[i - 1]; }
    assert_int_equal(trials, 400);
    assert_int_equal(run.states_explored, distinct);
    assert_true(distinct > 49152u); /* the set grew at least once */
    assert_true(run.visited_slots >= 2u * 65536u);
    assert_int_equal(run.visited_overflow, 0);
    free(seen);
    sim_run_free(&run);
    assert_null(run.visited_set);
}

static uint8_t never_called(void *ctx, int robot, uint16_t p0, uint16_t p1)
{
    (void)ctx; (void)robot; (void)p0; (void)p1;
    fail();
    return 0;
}

static int no_policy(void *ctx, uint64_t s, uint8_t *a)
{
    (void)ctx; (void)s; (void)a;
    fail();
    return -1;
}

/* The two-robot-only parts refuse a three-robot map with a reason, no number
 * (the stochastic verdict is for N robots now). */
static void test_two_robot_parts_refuse(void **state)
{
    load(three_map, 1.0);
    char why[300] = "";
    assert_int_equal(sim_joint_nash_supported(&world, why, sizeof why), 0);
    assert_non_null(strstr(why, "equilibrium check of the evaluation game is for two robots; map n has 3"));
    sim_joint_nash_t nash;
    assert_int_equal(sim_joint_nash(&world, &joint, never_called, NULL, 16, &nash), -2);
    /* the stochastic verdict is for N robots (test_game_n has its numbers) */
    assert_int_equal(sim_verdict_supported(&world, why, sizeof why), 1);
    static sim_verdict_t v;
    sim_verdict_params_t vp;
    sim_verdict_default_params(&vp);
    assert_int_equal(sim_verdict_init(&v, &world, 0.95, &vp, why, sizeof why), 0);
    assert_true(v.solve.v_start < 0 && !v.v_opt_unknown);
    sim_verdict_free(&v);
    uint32_t st = UINT32_MAX;
    assert_int_equal(sim_policy_next_state(&map, &st), 0);
    FILE *f = tmpfile();
    assert_non_null(f);
    assert_int_equal(sim_policy_write(f, &map, 1, no_policy, NULL, NULL), -3);
    assert_int_equal(ftell(f), 0);
    fclose(f);
    /* the same calls on two robots still work */
    load(".....\n.b.a.\n.....\n.A.B.\n.....\n", 1.0);
    assert_int_equal(sim_joint_nash_supported(&world, why, sizeof why), 1);
    assert_int_equal(sim_verdict_supported(&world, why, sizeof why), 1);
    assert_int_equal(joint.known, 1);
    assert_int_equal(joint.num_robots, 2);
    assert_int_equal(joint.optimal_sum, 8);
    assert_int_equal(sim_joint_plan_exists(&joint, why, sizeof why), 1);
}

/* summary.json of a three-robot run: per-robot arrays of three, the N-agent
 * search's optimum. */
static void test_summary_three_robots(void **state)
{
    load(three_map, 1.0);
    sim_run_params_t p = params(2, 2, 100, 5);
    /* a second start frees the first's set (valgrind --leak-check=full sees no leak) */
    assert_int_equal(sim_run_start(&run, &world, &joint, &p), 0);
    assert_non_null(run.visited_set);
    assert_int_equal(sim_run_start(&run, &world, &joint, &p), 0);
    static sim_summary_t s;
    assert_int_equal(sim_summary_init(&s, 2), 0);
    sim_summary_set_world(&s, &world, &joint, &p);
    sim_summary_set_world(&s, &world, &joint, &p); /* the note only once */
    while (!run.finished) {
        const apq_obs_t *o = sim_run_observation(&run);
        uint8_t act[APQ_MAX_ROBOTS];
        shortest_actions(o, act);
        sim_trial_summary_t t;
        sim_eval_summary_t e;
        const int ev = sim_run_advance(&run, act, &t, &e);
        if (ev & SIM_EVENT_TRIAL) { sim_summary_add_trial(&s, &t); }
        if (ev & SIM_EVENT_EVAL) { sim_summary_add_eval(&s, &e); }
    }
    sim_summary_take_run(&s, &run);
    for (int r = 0; r < 3; r++) {
        s.have_checksum[r] = 1;
        s.q_checksum[r] = 0x10u + (uint32_t)r;
    }
    s.have_sim_drops = 1;
    s.sim_drops.longest_wait_s[2] = 0.5;
    static char buf[SIM_SUMMARY_TEXT_MAX];
    assert_true(sim_summary_format(&s, buf, sizeof buf) > 0);
    assert_non_null(strstr(buf, "\"q_checksums\": [\"00000010\", \"00000011\", \"00000012\"]"));
    assert_non_null(strstr(buf, "\"store\": [null, null, null]"));
    assert_non_null(strstr(buf, "\"longest_wait_s\": [0.0, 0.0, 0.5]"));
    assert_non_null(strstr(buf, "\"robot2\": null"));
    assert_null(strstr(buf, "\"robot3\""));
    assert_non_null(strstr(buf, "\"states_total\": 13800"));
    assert_non_null(strstr(buf, "\"states_explored\": 5"));
    assert_non_null(strstr(buf, "\"sum\": 10"));
    assert_non_null(strstr(buf, "\"makespan\": 4"));
    assert_non_null(strstr(buf, "\"shortest\": [4, 4, 2]"));
    assert_non_null(strstr(buf, "\"final_arrival\": [4, 4, 2]"));
    assert_non_null(strstr(buf, "\"final_arrival_sum\": 10"));
    assert_non_null(strstr(buf, "\"final_optimal\": true"));
    assert_non_null(strstr(buf, "\"eval_cap\": 16"));
    assert_non_null(strstr(buf, "\"nash\": null"));
    assert_null(strstr(buf, "hit a limit"));
    sim_summary_free(&s);
    sim_run_free(&run);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_joint_state_and_totals),
        cmocka_unit_test(test_joint_of_three),
        cmocka_unit_test(test_three_robot_trials),
        cmocka_unit_test(test_three_robot_cap_and_collision),
        cmocka_unit_test(test_four_robot_visited_set),
        cmocka_unit_test(test_two_robot_parts_refuse),
        cmocka_unit_test(test_summary_three_robots),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
