/* sim_run.c - trials, evaluations and convergence over sim_world_step. */
#include "sim_run.h"

#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int sim_run_check_params(const sim_run_params_t *p, char *why, int why_size)
{
    if (p->trials < 1 || p->trials > 100000000u) {
        snprintf(why, (size_t)why_size, "trials must be in 1..100000000");
        return -1;
    }
    if (p->step_cap < 1 || p->step_cap > 10000000u) {
        snprintf(why, (size_t)why_size, "step cap must be in 1..10000000");
        return -1;
    }
    if (p->eval_cap > 10000000u) {
        snprintf(why, (size_t)why_size, "evaluation cap must be in 0..10000000 (0: the map's)");
        return -1;
    }
    if (p->eval_every < 1) {
        snprintf(why, (size_t)why_size, "eval-every must be at least 1");
        return -1;
    }
    return 0;
}

uint64_t sim_run_states_total(const sim_world_t *world)
{
    const uint64_t f = (uint64_t)sim_map_free_cells(&world->map);
    uint64_t total = 1;
    for (int k = 0; k < world->map.num_robots; k++) { total *= f > (uint64_t)k ? f - (uint64_t)k : 0u; }
    return total;
}

uint64_t sim_run_joint_state(const sim_world_t *world, const uint16_t *pos)
{
    const uint64_t cells = (uint64_t)sim_map_cells(&world->map);
    uint64_t s = 0;
    for (int k = 0; k < world->map.num_robots; k++) { s = s * cells + pos[k]; }
    return s;
}

#define VISITED_SET_FIRST_SLOTS (1u << 16)

/* A slot for key (state + 1) in a set of `slots` (a power of two): its own, or the empty one where it would go. */
static uint64_t set_slot(const uint64_t *set, uint64_t slots, uint64_t key)
{
    uint64_t h = key * 0x9E3779B97F4A7C15ull; /* Fibonacci hashing: the high bits, spread */
    uint64_t i = (h ^ (h >> 29)) & (slots - 1u);
    while (set[i] != 0 && set[i] != key) { i = (i + 1u) & (slots - 1u); }
    return i;
}

/* Double the set; 0, or -1 when the memory cannot be had (the old set kept). */
static int set_grow(sim_run_t *run)
{
    const uint64_t slots = run->visited_slots * 2u;
    uint64_t *set = calloc((size_t)slots, sizeof *set);
    if (!set) { return -1; }
    for (uint64_t i = 0; i < run->visited_slots; i++) {
        const uint64_t key = run->visited_set[i];
        if (key) { set[set_slot(set, slots, key)] = key; }
    }
    free(run->visited_set);
    run->visited_set = set;
    run->visited_slots = slots;
    return 0;
}

/* Count the joint state of pos the first time a learning trial is in it. */
static void visit(sim_run_t *run, const uint16_t *pos)
{
    if (run->world->map.num_robots == 2) {
        uint32_t s = (uint32_t)pos[0] * (uint32_t)sim_map_cells(&run->world->map) + pos[1];
        uint8_t bit = (uint8_t)(1u << (s & 7u));
        if (!(run->visited[s >> 3] & bit)) {
            run->visited[s >> 3] |= bit;
            run->states_explored++;
        }
        return;
    }
    const uint64_t key = sim_run_joint_state(run->world, pos) + 1u;
    uint64_t i = set_slot(run->visited_set, run->visited_slots, key);
    if (run->visited_set[i] == key) { return; }
    if (4u * ((uint64_t)run->states_explored + 1u) > 3u * run->visited_slots && !run->visited_overflow) {
        if (set_grow(run) == 0) { i = set_slot(run->visited_set, run->visited_slots, key); }
        else { run->visited_overflow = 1; }
    }
    /* no memory to grow: the last slot stays empty, so that look-ups end; count no more */
    if ((uint64_t)run->states_explored + 1u >= run->visited_slots) { return; }
    run->visited_set[i] = key;
    run->states_explored++;
}

static void begin_trial(sim_run_t *run, uint8_t mode)
{
    const sim_map_t *m = &run->world->map;
    memset(&run->obs, 0, sizeof run->obs);
    run->obs.trial = run->trials_done;
    run->obs.mode = mode;
    run->obs.flags = APQ_FLAG_TRIAL_START;
    run->steps_in_trial = 0;
    run->collisions = 0;
    for (int r = 0; r < m->num_robots; r++) {
        run->obs.pos[r] = m->start[r];
        run->reward_sum[r] = 0;
        run->arrival_step[r] = -1;
    }
    if (mode == APQ_MODE_LEARN) { visit(run, run->obs.pos); }
}

static void finish(sim_run_t *run)
{
    run->finished = 1;
    run->obs.flags = APQ_FLAG_SHUTDOWN;
}

int sim_run_start(sim_run_t *run, const sim_world_t *world, const sim_joint_t *joint,
                  const sim_run_params_t *params)
{
    free(run->visited_set); /* the previous run's, if any (zeroed before the first start) */
    memset(run, 0, offsetof(sim_run_t, visited));
    /* the bitmap only where it is used: a 3-4 robot run need not touch its 2 MiB */
    if (world->map.num_robots == 2) { memset(run->visited, 0, sizeof run->visited); }
    run->visited_set = NULL;
    run->visited_slots = 0;
    run->visited_overflow = 0;
    if (world->map.num_robots != 2) {
        run->visited_set = calloc(VISITED_SET_FIRST_SLOTS, sizeof *run->visited_set);
        if (!run->visited_set) { return -1; }
        run->visited_slots = VISITED_SET_FIRST_SLOTS;
    }
    run->world = world;
    run->joint = joint;
    run->params = *params;
    rng_seed(&run->rng, params->seed);
    run->converged_trial = -1;
    begin_trial(run, APQ_MODE_LEARN);
    return 0;
}

void sim_run_free(sim_run_t *run)
{
    free(run->visited_set);
    run->visited_set = NULL;
    run->visited_slots = 0;
}

const apq_obs_t *sim_run_observation(const sim_run_t *run)
{
    return &run->obs;
}

uint32_t sim_run_eval_cap(const sim_run_t *run)
{
    return run->params.eval_cap ? run->params.eval_cap : (uint32_t)run->joint->eval_cap;
}

/* The trial in run->obs has ended (its TRIAL_END was answered): report it and
 * start what comes next. */
static int next_trial(sim_run_t *run, sim_trial_summary_t *trial, sim_eval_summary_t *eval)
{
    const sim_world_t *w = run->world;
    int events = 0;
    if (run->obs.mode == APQ_MODE_LEARN) {
        run->trials_done++;
        trial->trial = (int32_t)run->trials_done;
        trial->steps = (int32_t)run->steps_in_trial;
        trial->collisions = run->collisions;
        trial->states_explored = (int32_t)run->states_explored;
        trial->success = (run->obs.flags & APQ_FLAG_GOAL) != 0;
        trial->num_robots = w->map.num_robots;
        for (int r = 0; r < APQ_MAX_ROBOTS; r++) {
            trial->reward_sum[r] = r < w->map.num_robots ? run->reward_sum[r] : 0;
            trial->arrival_step[r] = r < w->map.num_robots ? run->arrival_step[r] : 0;
        }
        events |= SIM_EVENT_TRIAL;
        if (run->trials_done % run->params.eval_every == 0 || run->trials_done == run->params.trials) {
            begin_trial(run, APQ_MODE_EVAL);
            return events;
        }
    } else {
        const int n = w->map.num_robots;
        int32_t sum = 0, makespan = 0;
        eval->num_robots = n;
        for (int r = 0; r < APQ_MAX_ROBOTS; r++) {
            eval->arrival_step[r] = r < n ? run->arrival_step[r] : 0;
            eval->shortest[r] = r < n ? w->shortest[r] : 0;
            eval->final_pos[r] = r < n ? run->obs.pos[r] : 0;
            if (r >= n) { continue; }
            if (run->arrival_step[r] < 0 || sum < 0) { sum = -1; }
            else { sum += run->arrival_step[r]; }
            makespan = run->arrival_step[r] > makespan ? run->arrival_step[r] : makespan;
        }
        const int solved = sim_joint_is_optimal(run->joint, run->arrival_step, run->collisions);
        eval->after_trial = (int32_t)run->trials_done;
        eval->collisions = run->collisions;
        eval->solved = (uint8_t)solved;
        eval->steps = (int32_t)run->steps_in_trial;
        eval->cap = (int32_t)sim_run_eval_cap(run);
        eval->arrival_sum = sum;
        eval->makespan = sum >= 0 ? makespan : -1;
        eval->optimal_sum = run->joint->optimal_sum;
        eval->optimal_makespan = run->joint->optimal_makespan;
        if (solved) {
            if (run->solved_streak == 0) { run->converged_trial = (int32_t)run->trials_done; }
            run->solved_streak++;
        } else {
            run->solved_streak = 0;
            run->converged_trial = -1;
        }
        eval->converged_trial = run->converged_trial;
        eval->solved_streak = run->solved_streak;
        events |= SIM_EVENT_EVAL;
        if (run->params.stop_when_converged && (uint32_t)run->solved_streak >= run->params.stop_when_converged) {
            finish(run);
            return events | SIM_EVENT_FINISHED;
        }
    }
    if (run->trials_done >= run->params.trials) {
        finish(run);
        return events | SIM_EVENT_FINISHED;
    }
    begin_trial(run, APQ_MODE_LEARN);
    return events;
}

int sim_run_advance(sim_run_t *run, const uint8_t *actions, sim_trial_summary_t *trial, sim_eval_summary_t *eval)
{
    if (run->finished) { return SIM_EVENT_FINISHED; }
    if (run->obs.flags & APQ_FLAG_TRIAL_END) { return next_trial(run, trial, eval); }

    const sim_world_t *w = run->world;
    const int learning = run->obs.mode == APQ_MODE_LEARN;
    sim_step_result_t res;
    sim_world_step(w, run->obs.pos, actions, learning ? &run->rng : NULL, &res);
    run->steps_in_trial++;
    run->steps_total++;
    run->collisions += res.collided;
    run->obs.flags = 0;
    for (int r = 0; r < w->map.num_robots; r++) {
        run->obs.pos[r] = res.next[r];
        run->obs.last_action[r] = actions[r] < APQ_NUM_ACTIONS ? actions[r] : APQ_ACTION_N;
        run->obs.reward[r] = res.reward[r];
        run->reward_sum[r] += res.reward[r];
        if (run->arrival_step[r] < 0 && res.next[r] == w->map.goal[r]) {
            run->arrival_step[r] = (int32_t)run->steps_in_trial;
        }
    }
    if (learning) { visit(run, run->obs.pos); }
    int at_goals = 1;
    for (int r = 0; r < w->map.num_robots; r++) { at_goals = at_goals && res.next[r] == w->map.goal[r]; }
    uint32_t cap = learning ? run->params.step_cap : sim_run_eval_cap(run);
    if (at_goals) {
        run->obs.flags = APQ_FLAG_TRIAL_END | APQ_FLAG_GOAL;
    } else if (run->steps_in_trial >= cap) {
        run->obs.flags = APQ_FLAG_TRIAL_END;
    }
    return 0;
}
