/* sim_run.h - the run driver: trials, evaluations, convergence, counts.
 *
 * A transport-free state machine. The owner asks for the observation to send
 * (sim_run_observation), collects both robots' answers, and feeds them to
 * sim_run_advance, which steps the world and says what finished. The LCM
 * simulator main and the in-process batch runner both drive this, so they
 * produce the same runs from the same seeds.
 *
 * A learning trial starts both robots at their starts and ends when both are
 * at their goals (success) or after step_cap steps (failure). After every
 * eval_every learning trials, and after the last one, an evaluation trial
 * runs: no exploration, no learning, every move succeeds. It ends when both
 * robots are at their goals or after the evaluation cap: 4 x the map's
 * optimal joint makespan (sim_joint_eval_cap; twice the length of any
 * optimal joint plan, so a robot that yields is still seen to arrive), or
 * params.eval_cap when set. It is solved when it is jointly optimal: both
 * robots arrive, no collision, and the sum of their arrival steps equals the
 * map's optimum sum (sim_joint.h). Where the two single-agent shortest paths
 * are compatible the optimum sum is shortest[0] + shortest[1], and since no
 * robot arrives sooner than its shortest path, this is the same as each
 * robot arriving in exactly its shortest number of moves. */
#ifndef SIM_RUN_H
#define SIM_RUN_H

#include <stdint.h>
#include "apq_types.h"
#include "rng.h"
#include "sim_joint.h"
#include "sim_world.h"

typedef struct {
    uint32_t trials;              /* learning trials to run */
    uint32_t step_cap;            /* steps before a learning trial fails */
    uint32_t eval_every;          /* learning trials between evaluations, >= 1 */
    uint32_t stop_when_converged; /* end after this many solved evals in a row; 0: never */
    uint32_t eval_cap;            /* steps before an evaluation ends unfinished; 0: the world's cap */
    uint64_t seed;                /* the world's random stream */
} sim_run_params_t;

typedef struct {
    int32_t trial;                /* 1-based */
    int32_t steps;
    int32_t collisions;
    int32_t states_explored;
    uint8_t success;
    int64_t reward_sum[APQ_NUM_ROBOTS];
} sim_trial_summary_t;

typedef struct {
    int32_t after_trial;
    uint8_t solved;
    int32_t arrival_step[APQ_NUM_ROBOTS];
    int32_t shortest[APQ_NUM_ROBOTS];
    int32_t collisions;
    uint16_t final_pos[APQ_NUM_ROBOTS];
    int32_t converged_trial;      /* -1 when the latest eval is not solved */
    int32_t solved_streak;
    int32_t steps;                /* the evaluation's length: both at goals, or the cap */
    int32_t cap;                  /* its step cap */
    int32_t arrival_sum;          /* arrival_step[0] + arrival_step[1]; -1 unless both arrived */
    int32_t optimal_sum;          /* the map's optimum of that sum (the run's joint), -1: no joint plan */
    int32_t optimal_makespan;     /* the map's optimum of max(arrival_step), -1: no joint plan */
} sim_eval_summary_t;

enum { SIM_EVENT_TRIAL = 1, SIM_EVENT_EVAL = 2, SIM_EVENT_FINISHED = 4 };

typedef struct {
    const sim_world_t *world;
    const sim_joint_t *joint;     /* the world's joint optimum, the owner's (sim_run_start) */
    sim_run_params_t params;
    rng_t rng;
    /* the observation being answered */
    apq_obs_t obs;
    int finished;
    uint32_t trials_done;
    uint32_t steps_in_trial;
    uint64_t steps_total;
    /* current trial's running totals */
    int32_t collisions;
    int64_t reward_sum[APQ_NUM_ROBOTS];
    int32_t arrival_step[APQ_NUM_ROBOTS];
    /* convergence */
    int32_t converged_trial;
    int32_t solved_streak;
    /* joint states visited in learning trials: one bit per pos0 * cells + pos1 */
    uint32_t states_explored;
    uint8_t visited[(SIM_MAP_MAX_CELLS * SIM_MAP_MAX_CELLS + 7) / 8];
} sim_run_t;

/* 0, or -1 with a message when a parameter is out of range. */
int sim_run_check_params(const sim_run_params_t *p, char *why, int why_size);
/* `joint` is world's joint optimum (sim_joint_solve): solved once by the
 * owner of the run, kept by it for the run's whole life. */
void sim_run_start(sim_run_t *run, const sim_world_t *world, const sim_joint_t *joint,
                   const sim_run_params_t *params);
/* The observation both robots must answer next. */
const apq_obs_t *sim_run_observation(const sim_run_t *run);
/* Feed both answers; returns SIM_EVENT_* bits and fills the summaries. */
int sim_run_advance(sim_run_t *run, const uint8_t actions[APQ_NUM_ROBOTS], sim_trial_summary_t *trial,
                    sim_eval_summary_t *eval);
/* The step cap of this run's evaluations (params.eval_cap, or the world's). */
uint32_t sim_run_eval_cap(const sim_run_t *run);
/* Joint states with the robots on two distinct free cells. */
uint32_t sim_run_states_total(const sim_world_t *world);

#endif
