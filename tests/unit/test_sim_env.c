/* test_sim_env.c - the environment API (sim/sim_env.h): its episodes are
 * the run's trials, draw for draw. sim_run driven with random actions (a
 * stream of its own) and a sim_env seeded with the run's seed, reset before
 * each trial (deterministic for the evaluations, to the run's evaluation
 * cap) and stepped with the same actions, agree on every cell, reward and
 * episode end, on 5x5 and on three and four robots; and the refusals. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "proc_params.h"
#include "rng.h"
#include "sim_env.h"
#include "sim_joint.h"
#include "sim_run.h"

static const char *const map_5x5 = ".....\n.b.a.\n.....\n.A.B.\n.....\n";
static const char *const map_three = "c.C..\n.b.a.\n.....\n.A.B.\n.....\n";
static const char *const map_four =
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
static sim_env_t env;

static sim_env_params_t env_params(uint32_t step_cap)
{
    sim_env_params_t p;
    proc_params_world_defaults(&p.world);
    p.step_cap = step_cap;
    return p;
}

/* Drive both through `trials` learning trials (and their evaluations);
 * returns the world steps compared. */
static long compare(const char *text, uint32_t trials, uint32_t step_cap, uint64_t seed)
{
    sim_map_error_t err;
    char why[300];
    assert_int_equal(sim_map_parse(text, strlen(text), "t.map", &map, &err), SIM_MAP_OK);
    sim_env_params_t ep = env_params(step_cap);
    assert_int_equal(sim_world_init(&world, &map, &ep.world, why, sizeof why), 0);
    assert_int_equal(sim_joint_solve(&world, 0, &joint, why, sizeof why), 0);
    const sim_run_params_t rp = {.trials = trials, .step_cap = step_cap, .eval_every = 5, .seed = seed};
    assert_int_equal(sim_run_start(&run, &world, &joint, &rp), 0);
    assert_int_equal(sim_env_init(&env, text, strlen(text), "t.map", &ep, why, sizeof why), 0);
    sim_env_seed(&env, seed);
    rng_t acts;
    rng_seed(&acts, 99);
    const int n = map.num_robots;
    long steps = 0;
    int in_episode = 0, events = 0, truncations = 0;
    sim_trial_summary_t ts;
    sim_eval_summary_t es;
    while (!(events & SIM_EVENT_FINISHED)) {
        const apq_obs_t *obs = sim_run_observation(&run);
        uint8_t a[APQ_MAX_ROBOTS] = {0};
        if (obs->flags & APQ_FLAG_TRIAL_END) {
            in_episode = 0;
            events = sim_run_advance(&run, a, &ts, &es);
            continue;
        }
        if (!in_episode) {
            const int eval = obs->mode == APQ_MODE_EVAL;
            uint16_t start[APQ_MAX_ROBOTS];
            sim_env_reset(&env, eval, eval ? sim_run_eval_cap(&run) : 0, start);
            for (int r = 0; r < n; r++) { assert_int_equal(start[r], obs->pos[r]); }
            in_episode = 1;
        }
        for (int r = 0; r < n; r++) { a[r] = (uint8_t)rng_below(&acts, 4); }
        sim_env_step_t out;
        sim_env_step(&env, a, &out);
        events = sim_run_advance(&run, a, &ts, &es);
        const apq_obs_t *after = sim_run_observation(&run);
        for (int r = 0; r < n; r++) {
            assert_int_equal(out.pos[r], after->pos[r]);
            assert_int_equal(out.cell[r], after->pos[r]);
            assert_int_equal(out.reward_q16[r], after->reward[r]);
            assert_true(out.reward[r] == after->reward[r] / 65536.0);
        }
        const int ended = (after->flags & APQ_FLAG_TRIAL_END) != 0;
        assert_int_equal(out.terminated || out.truncated, ended);
        assert_int_equal(out.terminated, (after->flags & APQ_FLAG_GOAL) != 0);
        truncations += out.truncated;
        steps++;
    }
    assert_true(truncations > 0); /* the step cap was reached: the comparison covers it */
    sim_run_free(&run);
    return steps;
}

static void test_two_robots_episodes_are_the_runs_trials(void **state)
{
    (void)state;
    assert_true(compare(map_5x5, 60, 40, 7) > 1000);
}

static void test_three_and_four_robots_too(void **state)
{
    (void)state;
    assert_true(compare(map_three, 40, 30, 3) > 500);
    assert_true(compare(map_four, 20, 60, 5) > 500);
}

static void test_another_seed_draws_otherwise(void **state)
{
    (void)state;
    char why[300];
    sim_env_params_t ep = env_params(2000);
    static sim_env_t other;
    assert_int_equal(sim_env_init(&env, map_5x5, strlen(map_5x5), "t.map", &ep, why, sizeof why), 0);
    assert_int_equal(sim_env_init(&other, map_5x5, strlen(map_5x5), "t.map", &ep, why, sizeof why), 0);
    sim_env_seed(&env, 1);
    sim_env_seed(&other, 2);
    int differ = 0;
    const uint8_t still[2] = {APQ_ACTION_S, APQ_ACTION_S};
    for (int k = 0; k < 50 && !differ; k++) {
        sim_env_step_t a, b;
        sim_env_reset(&env, 0, 0, NULL);
        sim_env_reset(&other, 0, 0, NULL);
        sim_env_step(&env, still, &a);
        sim_env_step(&other, still, &b);
        differ = a.failed[0] != b.failed[0] || a.failed[1] != b.failed[1];
    }
    assert_true(differ);
    /* a deterministic episode draws nothing: every move succeeds */
    sim_env_reset(&env, 1, 0, NULL);
    for (int k = 0; k < 100; k++) {
        sim_env_step_t a;
        sim_env_step(&env, still, &a);
        assert_int_equal(a.failed[0] | a.failed[1], 0);
    }
}

static void test_refusals_say_why(void **state)
{
    (void)state;
    char why[300];
    sim_env_params_t ep = env_params(2000);
    assert_int_equal(sim_env_init(&env, ".A.\n.X.\n.a.\n", 12, "bad.map", &ep, why, sizeof why), 2);
    assert_non_null(strstr(why, "bad.map:2:"));
    assert_int_equal(sim_env_init(&env, "A#a\n###\nB#b\n", 12, "walled.map", &ep, why, sizeof why), 2);
    assert_non_null(strstr(why, "cannot be reached"));
    ep.step_cap = 0;
    assert_int_equal(sim_env_init(&env, map_5x5, strlen(map_5x5), "t.map", &ep, why, sizeof why), 2);
    assert_non_null(strstr(why, "step cap"));
    ep = env_params(2000);
    ep.world.footprint = 1.0;
    assert_int_equal(sim_env_init(&env, map_5x5, strlen(map_5x5), "t.map", &ep, why, sizeof why), 2);
    assert_non_null(strstr(why, "footprint"));
    assert_int_equal(sim_env_step_size(), sizeof(sim_env_step_t));
    assert_int_equal(sim_env_size(), sizeof(sim_env_t));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_two_robots_episodes_are_the_runs_trials),
        cmocka_unit_test(test_three_and_four_robots_too),
        cmocka_unit_test(test_another_seed_draws_otherwise),
        cmocka_unit_test(test_refusals_say_why),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
