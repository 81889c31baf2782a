/* test_run.c - the run driver (sim_run): trial and evaluation sequencing,
 * step cap, solved/converged bookkeeping, explored states, determinism.
 *
 * Scripted policies stand in for the robots. On maps/5x5.map the
 * "shortest" policy moves robot 0 vertically first (N, N, E, E from 16 to
 * 8) and robot 1 horizontally first (W, W, N, N from 18 to 6); these two
 * paths never touch (the closest L-inf distance of the centres is 1), so
 * with success probability 1 every trial takes exactly 4 steps. The map's
 * joint optimum is 4 + 4 = 8 with makespan 4, so an evaluation may take up
 * to 4 x 4 = 16 steps. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "apq.h"
#include "fnv1a.h"
#include "proc_params.h"
#include "sim_drive.h"
#include "sim_joint.h"
#include "sim_run.h"

static sim_map_t map;
static sim_world_t world;
static sim_joint_t joint;  /* its joint optimum, the run's */
static sim_run_t run;

static void load_world_file(const char *text, const char *rel, double success)
{
    sim_map_error_t err;
    if (text) {
        assert_int_equal(sim_map_parse(text, strlen(text), "run.map", &map, &err), SIM_MAP_OK);
    } else {
        char path[1024];
        const char *root = getenv("APQ_REPO");
        snprintf(path, sizeof path, "%s/%s", root ? root : ".", rel);
        assert_int_equal(sim_map_load(path, &map, &err), SIM_MAP_OK);
    }
    sim_world_params_t p;
    proc_params_world_defaults(&p);
    p.success_prob = success;
    char why[200];
    assert_int_equal(sim_world_init(&world, &map, &p, why, sizeof why), 0);
    assert_int_equal(sim_joint_solve(&world, 0, &joint, why, sizeof why), 0);
}

static void load_world(const char *text, double success)
{
    load_world_file(text, "maps/5x5.map", success);
}

static sim_run_params_t run_params(uint32_t trials, uint32_t eval_every, uint32_t step_cap, uint32_t stop, uint64_t seed)
{
    sim_run_params_t p = {.trials = trials, .step_cap = step_cap, .eval_every = eval_every,
                          .stop_when_converged = stop, .seed = seed};
    char why[200];
    assert_int_equal(sim_run_check_params(&p, why, sizeof why), 0);
    return p;
}

/* ---- policies ------------------------------------------------------------------- */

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

typedef struct {
    uint64_t bad_evals;      /* bit k: in the eval after trial k, robot 0 waits its first step */
    int learn_stay;          /* learning trials: both robots answer APQ_ACTION_NONE */
    int eval_collide;        /* evals: first step both into cell 17 (5x5) */
    int eval_detour;         /* evals: robot 0 stays put, robot 1 goes N first */
    int eval_stay0;          /* evals: robot 0 never moves */
    const uint8_t *table;    /* non-NULL: both robots play table[(pos0 * cells + pos1) * 2 + r] */
} script_t;

static void policy(const script_t *sc, const apq_obs_t *o, uint32_t step_in_trial, uint8_t act[APQ_NUM_ROBOTS])
{
    if (sc->table) {
        uint32_t s = (uint32_t)o->pos[0] * (uint32_t)sim_map_cells(&map) + o->pos[1];
        act[0] = sc->table[s * 2];
        act[1] = sc->table[s * 2 + 1];
        return;
    }
    act[0] = toward(0, o->pos[0], 1);
    act[1] = toward(1, o->pos[1], 0);
    if (o->mode == APQ_MODE_LEARN) {
        if (sc->learn_stay) { act[0] = act[1] = APQ_ACTION_NONE; }
        return;
    }
    if (sc->eval_detour) {
        act[0] = APQ_ACTION_NONE;
        act[1] = toward(1, o->pos[1], 1);
    }
    if (sc->eval_stay0) { act[0] = APQ_ACTION_NONE; }
    if (step_in_trial == 0 && o->trial < 64 && (sc->bad_evals >> o->trial) & 1u) { act[0] = APQ_ACTION_NONE; }
    if (step_in_trial == 0 && sc->eval_collide) {
        act[0] = APQ_ACTION_E;
        act[1] = APQ_ACTION_W;
    }
}

/* One recorded sim_run_advance. */
typedef struct {
    apq_obs_t before;      /* the observation answered */
    uint8_t act[APQ_NUM_ROBOTS];
    int events;
    sim_trial_summary_t trial;
    sim_eval_summary_t eval;
    apq_obs_t after;       /* the next observation */
} rec_t;

#define MAX_RECS 20000
static rec_t recs[MAX_RECS];

/* Drive the run to its end; returns the number of advances. */
static int drive(const script_t *sc)
{
    int n = 0;
    uint32_t step = 0;
    while (!run.finished) {
        assert_true(n < MAX_RECS);
        rec_t *r = &recs[n++];
        memset(r, 0, sizeof *r);
        r->before = *sim_run_observation(&run);
        if (r->before.flags & APQ_FLAG_TRIAL_START) { step = 0; }
        if (r->before.flags & APQ_FLAG_TRIAL_END) {
            r->act[0] = r->act[1] = APQ_ACTION_NONE;
        } else {
            policy(sc, &r->before, step, r->act);
        }
        step++;
        r->events = sim_run_advance(&run, r->act, &r->trial, &r->eval);
        r->after = *sim_run_observation(&run);
    }
    return n;
}

/* ---- tests ---------------------------------------------------------------------- */

static void test_params_and_totals(void **state)
{
    load_world(NULL, 1.0);
    assert_int_equal(sim_run_states_total(&world), 600); /* 25 * 24, the paper's 600 */
    char why[200];
    sim_run_params_t p = {.trials = 1, .step_cap = 1, .eval_every = 1};
    assert_int_equal(sim_run_check_params(&p, why, sizeof why), 0);
    p.trials = 0;
    assert_int_equal(sim_run_check_params(&p, why, sizeof why), -1);
    assert_non_null(strstr(why, "trials"));
    p.trials = 1; p.step_cap = 0;
    assert_int_equal(sim_run_check_params(&p, why, sizeof why), -1);
    assert_non_null(strstr(why, "step cap"));
    p.step_cap = 1; p.eval_every = 0;
    assert_int_equal(sim_run_check_params(&p, why, sizeof why), -1);
    assert_non_null(strstr(why, "eval-every"));
}

static void test_first_observation(void **state)
{
    load_world(NULL, 1.0);
    sim_run_params_t p = run_params(3, 2, 100, 0, 1);
    sim_run_start(&run, &world, &joint, &p);
    const apq_obs_t *o = sim_run_observation(&run);
    assert_int_equal(o->flags, APQ_FLAG_TRIAL_START);
    assert_int_equal(o->mode, APQ_MODE_LEARN);
    assert_int_equal(o->trial, 0);
    assert_int_equal(o->pos[0], 16);
    assert_int_equal(o->pos[1], 18);
    assert_int_equal(o->reward[0], 0);
    assert_int_equal(o->reward[1], 0);
    assert_int_equal(run.finished, 0);
}

static void test_full_sequence(void **state)
{
    /* 3 trials, eval every 2: L1 L2 E(2) L3 E(3) SHUTDOWN; 4 steps each, plus
     * one advance per TRIAL_END: 5 advances per trial, 25 in all */
    load_world(NULL, 1.0);
    sim_run_params_t p = run_params(3, 2, 100, 0, 1);
    sim_run_start(&run, &world, &joint, &p);
    script_t sc = {0};
    int n = drive(&sc);
    assert_int_equal(n, 25);
    static const int expect_events[5] = {SIM_EVENT_TRIAL, SIM_EVENT_TRIAL, SIM_EVENT_EVAL, SIM_EVENT_TRIAL,
                                         SIM_EVENT_EVAL | SIM_EVENT_FINISHED};
    static const uint8_t expect_next_mode[5] = {APQ_MODE_LEARN, APQ_MODE_EVAL, APQ_MODE_LEARN, APQ_MODE_EVAL, 0};
    static const uint32_t expect_next_trial[5] = {1, 2, 2, 3, 0};
    for (int k = 0; k < 5; k++) {
        for (int i = 0; i < 4; i++) {
            rec_t *r = &recs[5 * k + i];
            assert_int_equal(r->events, 0);
            assert_int_equal(r->before.flags, i == 0 ? APQ_FLAG_TRIAL_START : 0);
            assert_int_equal(r->after.flags, i == 3 ? APQ_FLAG_TRIAL_END | APQ_FLAG_GOAL : 0);
            assert_int_equal(r->after.last_action[0], r->act[0]);
            assert_int_equal(r->after.last_action[1], r->act[1]);
            assert_int_equal(r->after.reward[0], -2621);
            assert_int_equal(r->after.reward[1], -2621);
        }
        rec_t *end = &recs[5 * k + 4];
        assert_int_equal(end->before.pos[0], 8);
        assert_int_equal(end->before.pos[1], 6);
        assert_int_equal(end->events, expect_events[k]);
        if (k < 4) {
            assert_int_equal(end->after.flags, APQ_FLAG_TRIAL_START);
            assert_int_equal(end->after.mode, expect_next_mode[k]);
            assert_int_equal(end->after.trial, expect_next_trial[k]);
            assert_int_equal(end->after.pos[0], 16);
            assert_int_equal(end->after.pos[1], 18);
        } else {
            assert_int_equal(end->after.flags, APQ_FLAG_SHUTDOWN);
        }
    }
    /* learning trial summaries */
    static const int trial_recs[3] = {4, 9, 19};
    for (int k = 0; k < 3; k++) {
        const sim_trial_summary_t *t = &recs[trial_recs[k]].trial;
        assert_int_equal(t->trial, k + 1);
        assert_int_equal(t->steps, 4);
        assert_int_equal(t->success, 1);
        assert_int_equal(t->collisions, 0);
        assert_int_equal(t->states_explored, 5); /* the same 5 joint states every time */
        assert_true(t->reward_sum[0] == 4 * -2621);
        assert_true(t->reward_sum[1] == 4 * -2621);
    }
    /* evaluations */
    const sim_eval_summary_t *e = &recs[14].eval;
    assert_int_equal(e->after_trial, 2);
    assert_int_equal(e->solved, 1);
    assert_int_equal(e->arrival_step[0], 4);
    assert_int_equal(e->arrival_step[1], 4);
    assert_int_equal(e->shortest[0], 4);
    assert_int_equal(e->shortest[1], 4);
    assert_int_equal(e->collisions, 0);
    assert_int_equal(e->final_pos[0], 8);
    assert_int_equal(e->final_pos[1], 6);
    assert_int_equal(e->converged_trial, 2);
    assert_int_equal(e->solved_streak, 1);
    assert_int_equal(e->steps, 4);
    assert_int_equal(e->cap, 16);
    assert_int_equal(e->arrival_sum, 8);
    assert_int_equal(e->optimal_sum, 8);
    assert_int_equal(e->optimal_makespan, 4);
    e = &recs[24].eval;
    assert_int_equal(e->after_trial, 3);
    assert_int_equal(e->solved, 1);
    assert_int_equal(e->converged_trial, 2);
    assert_int_equal(e->solved_streak, 2);
    /* finished: further advances do nothing */
    assert_int_equal(run.trials_done, 3);
    assert_true(run.steps_total == 20);
    uint8_t act[APQ_NUM_ROBOTS] = {0, 0};
    sim_trial_summary_t t;
    sim_eval_summary_t ev;
    assert_int_equal(sim_run_advance(&run, act, &t, &ev), SIM_EVENT_FINISHED);
    assert_int_equal(sim_run_observation(&run)->flags, APQ_FLAG_SHUTDOWN);
    assert_true(run.steps_total == 20);
}

static void test_step_cap(void **state)
{
    load_world(NULL, 0.9);
    sim_run_params_t p = run_params(2, 10, 7, 0, 3);
    sim_run_start(&run, &world, &joint, &p);
    script_t sc = {.learn_stay = 1};
    int n = drive(&sc);
    /* learning: 7 steps + the TRIAL_END advance, twice; then one eval of
     * 4 steps + 1 (the eval is after the last trial) */
    assert_int_equal(n, 8 + 8 + 5);
    for (int k = 0; k < 2; k++) {
        rec_t *cap = &recs[8 * k + 6];
        assert_int_equal(cap->after.flags, APQ_FLAG_TRIAL_END); /* no GOAL */
        rec_t *end = &recs[8 * k + 7];
        assert_int_equal(end->events, SIM_EVENT_TRIAL); /* only the trial; an eval reports at its own end */
        assert_int_equal(end->trial.trial, k + 1);
        assert_int_equal(end->trial.steps, 7);
        assert_int_equal(end->trial.success, 0);
        assert_true(end->trial.reward_sum[0] == 7 * -2621);
        assert_int_equal(end->trial.states_explored, 1); /* nobody moved */
        for (int i = 0; i < 6; i++) { assert_int_equal(recs[8 * k + i].after.flags, 0); }
    }
    assert_int_equal(recs[20].events, SIM_EVENT_EVAL | SIM_EVENT_FINISHED);
    assert_int_equal(recs[20].eval.solved, 1);
}

static void test_eval_cap_and_unsolved(void **state)
{
    /* robot 0 waiting its first step arrives one step late (5): the eval goes
     * on past max(shortest) = 4 and sees it, but 5 + 4 = 9 > the optimum 8 */
    load_world(NULL, 1.0);
    sim_run_params_t p = run_params(1, 1, 100, 0, 1);
    sim_run_start(&run, &world, &joint, &p);
    assert_int_equal(sim_run_eval_cap(&run), 16);
    script_t sc = {.bad_evals = 1u << 1};
    int n = drive(&sc);
    assert_int_equal(n, 11);
    assert_int_equal(recs[9].after.flags, APQ_FLAG_TRIAL_END | APQ_FLAG_GOAL);
    const sim_eval_summary_t *e = &recs[10].eval;
    assert_int_equal(recs[10].events, SIM_EVENT_EVAL | SIM_EVENT_FINISHED);
    assert_int_equal(e->solved, 0);
    assert_int_equal(e->arrival_step[0], 5);
    assert_int_equal(e->arrival_step[1], 4);
    assert_int_equal(e->arrival_sum, 9);
    assert_int_equal(e->optimal_sum, 8);
    assert_int_equal(e->steps, 5);
    assert_int_equal(e->final_pos[0], 8);
    assert_int_equal(e->final_pos[1], 6);
    assert_int_equal(e->converged_trial, -1);
    assert_int_equal(e->solved_streak, 0);

    /* robot 0 never moving: the eval ends at its cap, 4 x makespan 4 = 16
     * (robot 1, W W N N, runs into robot 0 on its start 16 and stays stuck) */
    sim_run_start(&run, &world, &joint, &p);
    script_t stay = {.eval_stay0 = 1};
    n = drive(&stay);
    assert_int_equal(n, 5 + 16 + 1);
    assert_int_equal(recs[n - 2].after.flags, APQ_FLAG_TRIAL_END); /* cap, not goal */
    e = &recs[n - 1].eval;
    assert_int_equal(e->steps, 16);
    assert_int_equal(e->cap, 16);
    assert_int_equal(e->solved, 0);
    assert_int_equal(e->arrival_step[0], -1);
    assert_int_equal(e->arrival_step[1], -1);
    assert_int_equal(e->collisions, 15);
    assert_int_equal(e->arrival_sum, -1);
    assert_int_equal(e->final_pos[0], 16);
    assert_int_equal(e->final_pos[1], 17);

    /* params.eval_cap overrides the world's cap (4: the old max(shortest)) */
    sim_run_params_t p4 = p;
    p4.eval_cap = 4;
    char why[200];
    assert_int_equal(sim_run_check_params(&p4, why, sizeof why), 0);
    sim_run_start(&run, &world, &joint, &p4);
    assert_int_equal(sim_run_eval_cap(&run), 4);
    n = drive(&sc);
    assert_int_equal(n, 10);
    assert_int_equal(recs[8].after.flags, APQ_FLAG_TRIAL_END);
    e = &recs[9].eval;
    assert_int_equal(e->arrival_step[0], -1);
    assert_int_equal(e->final_pos[0], 7); /* one short of 8 */
    assert_int_equal(e->cap, 4);
    p4.eval_cap = 10000001;
    assert_int_equal(sim_run_check_params(&p4, why, sizeof why), -1);
    assert_non_null(strstr(why, "evaluation cap"));

    /* a collision in the eval: counted, unsolved */
    sim_run_start(&run, &world, &joint, &p);
    script_t sc2 = {.eval_collide = 1};
    n = drive(&sc2);
    const sim_eval_summary_t *e2 = &recs[n - 1].eval;
    assert_int_equal(e2->collisions, 1);
    assert_int_equal(e2->solved, 0);
}

/* Policy table from the world's optimal joint plan (its joint states are
 * all distinct); other states: N. */
static uint8_t plan_table[2 * 64 * 64];

static void table_from_plan(void)
{
    memset(plan_table, APQ_ACTION_N, sizeof plan_table);
    const sim_joint_t *j = &joint;
    int cells = sim_map_cells(&map);
    assert_true(cells * cells * 2 <= (int)sizeof plan_table);
    for (int k = 0; k < j->plan_len; k++) {
        int s = j->plan[k].pos[0] * cells + j->plan[k].pos[1];
        for (int r = 0; r < 2; r++) {
            plan_table[s * 2 + r] = j->plan[k].act[r] < APQ_NUM_ACTIONS ? j->plan[k].act[r] : APQ_ACTION_N;
        }
    }
}

static uint8_t table_policy(void *ctx, int robot, uint16_t p0, uint16_t p1)
{
    (void)ctx;
    return plan_table[((int)p0 * sim_map_cells(&map) + p1) * 2 + robot];
}

static void test_yielding_robot_is_solved(void **state)
{
    /* tests/maps/joint_bay.map: a corridor with a passing bay, solo paths of
     * 5 moves that conflict (see test_joint.c): the best joint plan has one
     * robot yield into the bay, arrivals 6 and 7, sum 13. An eval playing
     * it is solved; under the old rule (each robot in exactly its shortest
     * number of moves, within max(shortest) = 5 steps) nothing could be. */
    load_world_file(NULL, "tests/maps/joint_bay.map", 1.0);
    assert_int_equal(joint.optimal_sum, 13);
    table_from_plan();
    sim_run_params_t p = run_params(2, 1, 100, 0, 1);
    sim_run_start(&run, &world, &joint, &p);
    assert_int_equal(sim_run_eval_cap(&run), 28);
    script_t sc = {.table = plan_table};
    int n = drive(&sc);
    int evals = 0;
    sim_eval_summary_t last;
    for (int i = 0; i < n; i++) {
        if (!(recs[i].events & SIM_EVENT_EVAL)) { continue; }
        last = recs[i].eval;
        evals++;
        assert_int_equal(last.solved, 1);
        assert_int_equal(last.collisions, 0);
        assert_int_equal(last.arrival_sum, 13);
        assert_int_equal(last.optimal_sum, 13);
        assert_int_equal(last.optimal_makespan, 7);
        assert_int_equal(last.steps, 7);
        assert_int_equal(last.arrival_step[0], joint.plan_arrival[0]);
        assert_int_equal(last.arrival_step[1], joint.plan_arrival[1]);
        assert_int_equal(last.shortest[0], 5); /* still the single-agent shortest */
    }
    assert_int_equal(evals, 2);
    assert_int_equal(run.converged_trial, 1);

    /* the same pair judged by sim_joint_nash: the same arrivals as the eval */
    sim_joint_nash_t nash;
    assert_int_equal(sim_joint_nash(&world, &joint, table_policy, NULL, (int32_t)sim_run_eval_cap(&run), &nash), 0);
    assert_int_equal(nash.arrival[0], last.arrival_step[0]);
    assert_int_equal(nash.arrival[1], last.arrival_step[1]);
    assert_int_equal(nash.collisions, last.collisions);
    assert_int_equal(nash.steps, last.steps);
    assert_int_equal(nash.optimal, 1);
    for (int r = 0; r < 2; r++) { assert_true(nash.best_response[r] <= nash.arrival[r]); }

    /* both robots straight down the corridor: they meet head-on, collide
     * and stay stuck until the cap */
    sim_run_start(&run, &world, &joint, &p);
    memset(plan_table, APQ_ACTION_E, sizeof plan_table);
    for (size_t s = 0; s < sizeof plan_table / 2; s++) { plan_table[s * 2 + 1] = APQ_ACTION_W; }
    n = drive(&sc);
    const sim_eval_summary_t *e = &recs[n - 1].eval;
    assert_int_equal(recs[n - 1].events & SIM_EVENT_EVAL, SIM_EVENT_EVAL);
    assert_int_equal(e->solved, 0);
    assert_true(e->collisions > 0);
    assert_int_equal(e->steps, 28);
    assert_int_equal(e->arrival_sum, -1);
}

static void test_solved_needs_exact_arrival(void **state)
{
    /* robot 0 needs 2 moves (A (4,2) -> a (4,0)), robot 1 needs 3
     * (B (0,3) -> b (0,0)); joint optimum 2 + 3 = 5, makespan 3, eval cap
     * 12. Robot 0 waiting one step arrives at step 3: sum 6, not optimal. */
    load_world("b...a\n.....\n....A\nB....\n", 1.0);
    assert_int_equal(world.shortest[0], 2);
    assert_int_equal(world.shortest[1], 3);
    sim_run_params_t p = run_params(2, 1, 100, 0, 1);
    sim_run_start(&run, &world, &joint, &p);
    script_t sc = {.bad_evals = 1u << 1};
    int n = drive(&sc);
    int evals = 0;
    for (int i = 0; i < n; i++) {
        if (!(recs[i].events & SIM_EVENT_EVAL)) { continue; }
        const sim_eval_summary_t *e = &recs[i].eval;
        evals++;
        if (e->after_trial == 1) {
            assert_int_equal(e->arrival_step[0], 3);
            assert_int_equal(e->arrival_step[1], 3);
            assert_int_equal(e->collisions, 0);
            assert_int_equal(e->solved, 0);
            assert_int_equal(e->converged_trial, -1);
        } else {
            assert_int_equal(e->after_trial, 2);
            assert_int_equal(e->arrival_step[0], 2);
            assert_int_equal(e->arrival_step[1], 3);
            assert_int_equal(e->solved, 1);
            assert_int_equal(e->converged_trial, 2);
        }
    }
    assert_int_equal(evals, 2);
}

/* after_trial of every eval in recs[0..n). */
static int eval_list(int n, int32_t *after, int32_t *converged, int32_t *streak)
{
    int k = 0;
    for (int i = 0; i < n; i++) {
        if (recs[i].events & SIM_EVENT_EVAL) {
            after[k] = recs[i].eval.after_trial;
            converged[k] = recs[i].eval.converged_trial;
            streak[k] = recs[i].eval.solved_streak;
            k++;
        }
    }
    return k;
}

static void test_eval_schedule(void **state)
{
    load_world(NULL, 1.0);
    int32_t after[64], conv[64], streak[64];
    script_t sc = {0};
    /* 5 trials, every 2: after 2, 4 and the last, 5 */
    sim_run_params_t p = run_params(5, 2, 100, 0, 1);
    sim_run_start(&run, &world, &joint, &p);
    int k = eval_list(drive(&sc), after, conv, streak);
    assert_int_equal(k, 3);
    assert_int_equal(after[0], 2);
    assert_int_equal(after[1], 4);
    assert_int_equal(after[2], 5);
    /* 4 trials, every 2: after 2 and 4, not twice after 4 */
    p = run_params(4, 2, 100, 0, 1);
    sim_run_start(&run, &world, &joint, &p);
    k = eval_list(drive(&sc), after, conv, streak);
    assert_int_equal(k, 2);
    assert_int_equal(after[1], 4);
    /* eval_every larger than trials: only after the last */
    p = run_params(3, 10, 100, 0, 1);
    sim_run_start(&run, &world, &joint, &p);
    k = eval_list(drive(&sc), after, conv, streak);
    assert_int_equal(k, 1);
    assert_int_equal(after[0], 3);
}

static void test_converged_trial_resets(void **state)
{
    load_world(NULL, 1.0);
    int32_t after[64], conv[64], streak[64];
    /* evals after 1..6, the one after 3 unsolved */
    sim_run_params_t p = run_params(6, 1, 100, 0, 1);
    sim_run_start(&run, &world, &joint, &p);
    script_t sc = {.bad_evals = 1u << 3};
    int k = eval_list(drive(&sc), after, conv, streak);
    assert_int_equal(k, 6);
    static const int32_t expect_conv[6] = {1, 1, -1, 4, 4, 4};
    static const int32_t expect_streak[6] = {1, 2, 0, 1, 2, 3};
    for (int i = 0; i < 6; i++) {
        assert_int_equal(after[i], i + 1);
        assert_int_equal(conv[i], expect_conv[i]);
        assert_int_equal(streak[i], expect_streak[i]);
    }
    /* the final eval unsolved: -1 at the end */
    sim_run_start(&run, &world, &joint, &p);
    script_t sc2 = {.bad_evals = 1u << 6};
    k = eval_list(drive(&sc2), after, conv, streak);
    assert_int_equal(conv[4], 1);
    assert_int_equal(conv[5], -1);
    assert_int_equal(run.converged_trial, -1);
}

static void test_stop_when_converged(void **state)
{
    load_world(NULL, 1.0);
    int32_t after[64], conv[64], streak[64];
    /* stop after 2 solved evals in a row; the eval after 2 fails:
     * solved(1) unsolved(2) solved(3) solved(4) -> stop after trial 4 */
    sim_run_params_t p = run_params(100, 1, 100, 2, 1);
    sim_run_start(&run, &world, &joint, &p);
    script_t sc = {.bad_evals = 1u << 2};
    int n = drive(&sc);
    int k = eval_list(n, after, conv, streak);
    assert_int_equal(k, 4);
    assert_int_equal(after[3], 4);
    assert_int_equal(conv[3], 3);
    assert_int_equal(streak[3], 2);
    assert_int_equal(recs[n - 1].events, SIM_EVENT_EVAL | SIM_EVENT_FINISHED);
    assert_int_equal(recs[n - 1].after.flags, APQ_FLAG_SHUTDOWN);
    assert_int_equal(run.trials_done, 4);
    /* 0 never stops early */
    p = run_params(7, 1, 100, 0, 1);
    sim_run_start(&run, &world, &joint, &p);
    script_t sc0 = {0};
    k = eval_list(drive(&sc0), after, conv, streak);
    assert_int_equal(k, 7);
    assert_int_equal(run.trials_done, 7);
}

/* Joint states seen in learning observations, counted independently. */
static uint8_t seen[25 * 25];

static void test_states_explored_learning_only(void **state)
{
    load_world(NULL, 0.9);
    sim_run_params_t p = run_params(40, 3, 60, 0, 11);
    sim_run_start(&run, &world, &joint, &p);
    script_t sc = {.eval_detour = 1};
    int n = drive(&sc);
    memset(seen, 0, sizeof seen);
    int count = 0, eval_only = 0, trials = 0;
    for (int i = 0; i < n; i++) {
        const apq_obs_t *o = &recs[i].before;
        uint32_t s = (uint32_t)o->pos[0] * 25u + o->pos[1];
        if (o->mode == APQ_MODE_LEARN && !(o->flags & APQ_FLAG_SHUTDOWN)) {
            if (!(seen[s] & 1)) { count++; }
            seen[s] |= 1;
        } else if (o->mode == APQ_MODE_EVAL) {
            seen[s] |= 2;
        }
        if (recs[i].events & SIM_EVENT_TRIAL) {
            assert_int_equal(recs[i].trial.states_explored, count);
            trials++;
        }
    }
    assert_int_equal(trials, 40);
    for (int s = 0; s < 625; s++) { eval_only += seen[s] == 2; }
    assert_true(eval_only > 0); /* the detour evals went where learning did not */
    assert_int_equal(run.states_explored, (uint32_t)count);
    assert_true(count > 5); /* failed moves spread the learning trials */
    assert_true(count <= 600);
}

static uint64_t fnv64(uint64_t h, const void *data, size_t len) { return fnv1a64_bytes(h, data, len); }

/* A digest of every observation, action, event and summary field. */
static uint64_t run_digest(uint64_t seed, int *n_out, int *long_trials, int *evals_solved, int *evals)
{
    sim_run_params_t p = run_params(30, 5, 40, 0, seed);
    sim_run_start(&run, &world, &joint, &p);
    script_t sc = {0};
    int n = drive(&sc);
    uint64_t h = FNV1A64_INIT;
    *long_trials = *evals_solved = *evals = 0;
    for (int i = 0; i < n; i++) {
        const rec_t *r = &recs[i];
        const apq_obs_t *o = &r->after;
        int32_t f[] = {(int32_t)o->trial, o->mode, o->flags, o->pos[0], o->pos[1], o->last_action[0],
                       o->last_action[1], o->reward[0], o->reward[1], r->events};
        h = fnv64(h, f, sizeof f);
        if (r->events & SIM_EVENT_TRIAL) {
            const sim_trial_summary_t *t = &r->trial;
            int64_t g[] = {t->trial, t->steps, t->collisions, t->states_explored, t->success, t->reward_sum[0],
                           t->reward_sum[1]};
            h = fnv64(h, g, sizeof g);
            *long_trials += t->steps > 4;
        }
        if (r->events & SIM_EVENT_EVAL) {
            const sim_eval_summary_t *e = &r->eval;
            int32_t g[] = {e->after_trial, e->solved, e->arrival_step[0], e->arrival_step[1], e->collisions,
                           e->final_pos[0], e->final_pos[1], e->converged_trial, e->solved_streak};
            h = fnv64(h, g, sizeof g);
            *evals_solved += e->solved;
            (*evals)++;
        }
    }
    *n_out = n;
    return h;
}

static void test_same_seed_same_run(void **state)
{
    load_world(NULL, 0.9);
    int n1, n2, n3, l1, l2, l3, s1, s2, s3, e1, e2, e3;
    uint64_t h1 = run_digest(77, &n1, &l1, &s1, &e1);
    uint64_t h2 = run_digest(77, &n2, &l2, &s2, &e2);
    uint64_t h3 = run_digest(78, &n3, &l3, &s3, &e3);
    assert_true(h1 == h2);
    assert_int_equal(n1, n2);
    assert_true(h1 != h3);
    /* the seed matters: some learning moves failed (trials longer than 4) */
    assert_true(l1 > 0);
    /* evaluations never fail a move: the scripted shortest paths always solve */
    assert_int_equal(e1, 6);
    assert_int_equal(s1, 6);
    assert_int_equal(s3, e3);
}

/* Two real APQ agents driving the run in-process (sim_drive): runs, is
 * reproducible, numbers its steps like apq_sim. */
static apq_agent_t agents[APQ_NUM_ROBOTS];

static uint64_t agents_digest(uint64_t seed)
{
    apq_params_t ap = {.alpha0 = 32768, .alpha_decay_trials = 2000, .epsilon0 = 6554, .epsilon_decay_trials = 500,
                       .sample_len = 4, .informed = 1};
    sim_run_params_t p = run_params(60, 20, 200, 0, seed);
    sim_drive_t d;
    assert_int_equal(sim_drive_start(&d, &run, &world, &joint, &p, agents, &ap), APQ_OK);
    uint64_t h = FNV1A64_INIT;
    int guard = 0;
    sim_drive_step_t st;
    while (sim_drive_step(&d, &st)) {
        assert_true(guard++ < 60 * 210 + 1000);
        assert_int_equal(st.seq, guard);
        for (int r = 0; r < APQ_NUM_ROBOTS; r++) {
            assert_true(st.action[r] < APQ_NUM_ACTIONS || st.action[r] == APQ_ACTION_NONE);
            assert_int_equal(st.action[r] == APQ_ACTION_NONE, (st.obs.flags & APQ_FLAG_TRIAL_END) != 0);
        }
        h = fnv64(h, st.action, sizeof st.action);
        h = fnv64(h, &st.events, sizeof st.events);
    }
    /* the SHUTDOWN step: answered, numbered, not advanced */
    assert_true(run.finished);
    assert_int_equal(st.seq, guard + 1);
    assert_int_equal(st.obs.flags, APQ_FLAG_SHUTDOWN);
    assert_int_equal(st.events, 0);
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) { assert_int_equal(st.action[r], APQ_ACTION_NONE); }
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) {
        assert_true(agents[r].updates > 0);
        assert_int_equal(agents[r].invalid_obs, 0);
        assert_int_equal(agents[r].action_mismatches, 0);
        uint32_t c = apq_q_checksum(&agents[r]);
        h = fnv64(h, &c, sizeof c);
    }
    return h;
}

static void test_agents_in_the_loop_reproducible(void **state)
{
    load_world(NULL, 0.9);
    uint64_t a = agents_digest(5);
    uint64_t b = agents_digest(5);
    assert_true(a == b);
    assert_true(agents_digest(6) != a);
}

/* What the batch runner gives sim_joint_nash: robot r's evaluation-mode
 * choice in a joint state (best reply to the whole history, ties to the
 * lowest action, exactly what apq_step answers in an evaluation). */
static uint8_t greedy_policy(void *ctx, int robot, uint16_t p0, uint16_t p1)
{
    (void)ctx;
    uint32_t counts[APQ_NUM_ACTIONS], s = apq_joint_state(p0, p1);
    apq_history_counts(&agents[robot], s, counts);
    return apq_best_reply(&agents[robot], s, counts, NULL);
}

static void test_nash_of_the_agents_matches_their_eval(void **state)
{
    /* learning agents; at every eval, the pair's trajectory replayed by
     * sim_joint_nash from their greedy choices equals the eval sim_run ran */
    load_world(NULL, 0.9);
    int evals = 0, solved = 0, unsolved = 0;
    /* the batch runner's kept buffers give the same answers as fresh ones,
     * across the wrap of both generation stamps (set close to it here) */
    sim_joint_nash_ws_t ws;
    sim_joint_nash_ws_init(&ws);
    ws.memo_gen = 0x1fff - 7;
    ws.seen_gen = UINT16_MAX - 13;
    for (uint64_t seed = 1; seed <= 3; seed++) {
        apq_params_t ap = {.alpha0 = 32768, .alpha_decay_trials = 2000, .epsilon0 = 6554, .epsilon_decay_trials = 500,
                           .sample_len = 4, .informed = (uint8_t)(seed != 1)};
        for (uint8_t r = 0; r < 2; r++) {
            assert_int_equal(apq_init(&agents[r], r, &ap, rng_robot_seed(seed, r)), APQ_OK);
        }
        sim_run_params_t p = run_params(200, 10, 200, 0, seed);
        sim_run_start(&run, &world, &joint, &p);
        while (!run.finished) {
            const apq_obs_t *o = sim_run_observation(&run);
            uint8_t act[2] = {apq_step(&agents[0], o), apq_step(&agents[1], o)};
            sim_trial_summary_t t;
            sim_eval_summary_t e;
            if (!(sim_run_advance(&run, act, &t, &e) & SIM_EVENT_EVAL)) { continue; }
            sim_joint_nash_t nash;
            assert_int_equal(sim_joint_nash(&world, &joint, greedy_policy, NULL, (int32_t)sim_run_eval_cap(&run), &nash), 0);
            sim_joint_nash_t kept;
            assert_int_equal(sim_joint_nash_ws(&world, &joint, &ws, greedy_policy, NULL, (int32_t)sim_run_eval_cap(&run), &kept),
                             0);
            assert_memory_equal(&kept, &nash, sizeof nash);
            assert_int_equal(nash.arrival[0], e.arrival_step[0]);
            assert_int_equal(nash.arrival[1], e.arrival_step[1]);
            assert_int_equal(nash.collisions, e.collisions);
            assert_int_equal(nash.steps, e.steps);
            assert_int_equal(nash.optimal, e.solved);
            if (e.solved) { assert_int_equal(nash.nash, 1); } /* both on shortest paths: nobody can do better */
            for (int r = 0; r < 2; r++) {
                if (nash.arrival[r] >= 0) { assert_true(nash.best_response[r] <= nash.arrival[r]); }
                if (nash.best_response[r] >= 0) { assert_true(nash.best_response[r] >= world.shortest[r]); }
            }
            evals++;
            solved += e.solved;
            unsolved += !e.solved;
        }
    }
    assert_int_equal(evals, 60);
    assert_true(ws.memo_gen < 0x1fff - 7 && ws.seen_gen < UINT16_MAX - 13); /* both wrapped */
    sim_joint_nash_ws_free(&ws);
    assert_true(solved > 0);
    assert_true(unsolved > 0); /* the uninformed seed starts unsolved */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_params_and_totals),
        cmocka_unit_test(test_first_observation),
        cmocka_unit_test(test_full_sequence),
        cmocka_unit_test(test_step_cap),
        cmocka_unit_test(test_eval_cap_and_unsolved),
        cmocka_unit_test(test_solved_needs_exact_arrival),
        cmocka_unit_test(test_yielding_robot_is_solved),
        cmocka_unit_test(test_eval_schedule),
        cmocka_unit_test(test_converged_trial_resets),
        cmocka_unit_test(test_stop_when_converged),
        cmocka_unit_test(test_states_explored_learning_only),
        cmocka_unit_test(test_same_seed_same_run),
        cmocka_unit_test(test_agents_in_the_loop_reproducible),
        cmocka_unit_test(test_nash_of_the_agents_matches_their_eval),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
