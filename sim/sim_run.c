/* sim_run.c - trials, evaluations and convergence over sim_world_step. */
#include "sim_run.h"

#include <stdio.h>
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

uint32_t sim_run_states_total(const sim_world_t *world)
{
    uint32_t f = (uint32_t)sim_map_free_cells(&world->map);
    return f * (f - 1u);
}

/* The joint state of the two robots, pos0 * cells + pos1, one bit each. */
_Static_assert(APQ_NUM_ROBOTS == 2, "the visited bitmap holds pairs of cells");
static void visit(sim_run_t *run, const uint16_t pos[APQ_NUM_ROBOTS])
{
    uint32_t s = (uint32_t)pos[0] * (uint32_t)sim_map_cells(&run->world->map) + pos[1];
    uint8_t bit = (uint8_t)(1u << (s & 7u));
    if (!(run->visited[s >> 3] & bit)) {
        run->visited[s >> 3] |= bit;
        run->states_explored++;
    }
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
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) {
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

void sim_run_start(sim_run_t *run, const sim_world_t *world, const sim_joint_t *joint,
                   const sim_run_params_t *params)
{
    memset(run, 0, sizeof *run);
    run->world = world;
    run->joint = joint;
    run->params = *params;
    rng_seed(&run->rng, params->seed);
    run->converged_trial = -1;
    begin_trial(run, APQ_MODE_LEARN);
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
        for (int r = 0; r < APQ_NUM_ROBOTS; r++) { trial->reward_sum[r] = run->reward_sum[r]; }
        events |= SIM_EVENT_TRIAL;
        if (run->trials_done % run->params.eval_every == 0 || run->trials_done == run->params.trials) {
            begin_trial(run, APQ_MODE_EVAL);
            return events;
        }
    } else {
        for (int r = 0; r < APQ_NUM_ROBOTS; r++) {
            eval->arrival_step[r] = run->arrival_step[r];
            eval->shortest[r] = w->shortest[r];
            eval->final_pos[r] = run->obs.pos[r];
        }
        const int solved = sim_joint_is_optimal(run->joint, run->arrival_step, run->collisions);
        eval->after_trial = (int32_t)run->trials_done;
        eval->collisions = run->collisions;
        eval->solved = (uint8_t)solved;
        eval->steps = (int32_t)run->steps_in_trial;
        eval->cap = (int32_t)sim_run_eval_cap(run);
        eval->arrival_sum = run->arrival_step[0] >= 0 && run->arrival_step[1] >= 0
                                ? run->arrival_step[0] + run->arrival_step[1] : -1;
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

int sim_run_advance(sim_run_t *run, const uint8_t actions[APQ_NUM_ROBOTS], sim_trial_summary_t *trial,
                    sim_eval_summary_t *eval)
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
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) {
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
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) { at_goals = at_goals && res.next[r] == w->map.goal[r]; }
    uint32_t cap = learning ? run->params.step_cap : sim_run_eval_cap(run);
    if (at_goals) {
        run->obs.flags = APQ_FLAG_TRIAL_END | APQ_FLAG_GOAL;
    } else if (run->steps_in_trial >= cap) {
        run->obs.flags = APQ_FLAG_TRIAL_END;
    }
    return 0;
}
