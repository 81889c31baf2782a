/* sim_run.h - the run driver: trials, evaluations, convergence, counts.
 *
 * A transport-free state machine. The owner asks for the observation to send
 * (sim_run_observation), collects every robot's answer, and feeds them to
 * sim_run_advance, which steps the world and says what finished. The LCM
 * simulator main and the in-process batch runner both drive this, so they
 * produce the same runs from the same seeds.
 *
 * The map has 2 to 4 robots (map.num_robots); every per-robot array below
 * holds that many entries, the rest 0. A learning trial starts every robot
 * at its start and ends when all are at their goals (success) or after
 * step_cap steps (failure). After every
 * eval_every learning trials, and after the last one, an evaluation trial
 * runs: no exploration, no learning, every move succeeds. It ends when all
 * robots are at their goals or after the evaluation cap: 4 x the map's
 * optimal joint makespan (sim_joint_eval_cap; twice the length of any
 * optimal joint plan, so a robot that yields is still seen to arrive), or
 * params.eval_cap when set. It is solved when it is jointly optimal: every
 * robot arrives, no collision, and the sum of their arrival steps equals the
 * map's optimum sum (sim_joint.h). Where the single-agent shortest paths
 * are compatible the optimum sum is the sum of the shortest paths, and since no
 * robot arrives sooner than its shortest path, this is the same as each
 * robot arriving in exactly its shortest number of moves (which is also the
 * rule where the optimum is not known: sim_joint_is_optimal).
 *
 * States explored: the distinct joint states of the learning trials, s =
 * sum_k pos[k] * cells^(N-1-k) (sim_run_joint_state; pos0 * cells + pos1
 * for two robots). Two robots: one bit per state in the run (2 MiB, no
 * heap). 3 and 4 robots: a set of the 64-bit states on the heap, open
 * addressing, 8 bytes a slot, from 2^16 slots (512 KiB), doubled when 3/4
 * full: 11 to 22 bytes per state seen; sim_run_free returns it. */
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
    int32_t num_robots;           /* entries of the arrays */
    int64_t reward_sum[APQ_MAX_ROBOTS];
    int32_t arrival_step[APQ_MAX_ROBOTS]; /* first step at its goal, -1: never in this trial */
} sim_trial_summary_t;

typedef struct {
    int32_t after_trial;
    uint8_t solved;
    int32_t num_robots;           /* entries of the arrays */
    int32_t arrival_step[APQ_MAX_ROBOTS];
    int32_t shortest[APQ_MAX_ROBOTS];
    int32_t collisions;
    uint16_t final_pos[APQ_MAX_ROBOTS];
    int32_t converged_trial;      /* -1 when the latest eval is not solved */
    int32_t solved_streak;
    int32_t steps;                /* the evaluation's length: all at goals, or the cap */
    int32_t cap;                  /* its step cap */
    int32_t arrival_sum;          /* sum of arrival_step over the robots; -1 unless all arrived */
    int32_t makespan;             /* max of arrival_step; -1 unless all arrived */
    int32_t optimal_sum;          /* the map's optimum of that sum (the run's joint), -1: no joint plan or not known */
    int32_t optimal_makespan;     /* the map's optimum of max(arrival_step), -1: no joint plan or not known */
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
    int64_t reward_sum[APQ_MAX_ROBOTS];
    int32_t arrival_step[APQ_MAX_ROBOTS];
    /* convergence */
    int32_t converged_trial;
    int32_t solved_streak;
    /* joint states visited in learning trials (see above) */
    uint32_t states_explored;
    uint8_t visited[(SIM_MAP_MAX_CELLS * SIM_MAP_MAX_CELLS + 7) / 8]; /* two robots: one bit per state */
    uint64_t *visited_set;        /* 3-4 robots: state + 1 per used slot, 0 empty */
    uint64_t visited_slots;       /* a power of two */
    uint8_t visited_overflow;     /* 1: the set could not grow; states_explored counts those held */
} sim_run_t;

/* 0, or -1 with a message when a parameter is out of range. */
int sim_run_check_params(const sim_run_params_t *p, char *why, int why_size);
/* `joint` is world's joint optimum (sim_joint_solve): solved once by the
 * owner of the run, kept by it for the run's whole life. 0; -1 when the
 * visited set of a 3-4 robot run cannot be had. The struct must be zeroed
 * before its first start (static storage is, as every runner's is); a later
 * start frees the set of the run before, and sim_run_free the last one
 * (two-robot runs hold no heap; freeing them is a no-op). */
int sim_run_start(sim_run_t *run, const sim_world_t *world, const sim_joint_t *joint,
                  const sim_run_params_t *params);
void sim_run_free(sim_run_t *run);
/* The observation every robot must answer next. */
const apq_obs_t *sim_run_observation(const sim_run_t *run);
/* Feed the answers (map.num_robots of them); returns SIM_EVENT_* bits and
 * fills the summaries. */
int sim_run_advance(sim_run_t *run, const uint8_t *actions, sim_trial_summary_t *trial, sim_eval_summary_t *eval);
/* The step cap of this run's evaluations (params.eval_cap, or the world's). */
uint32_t sim_run_eval_cap(const sim_run_t *run);
/* Joint states with the robots on distinct free cells: f (f - 1) ... (f - N + 1)
 * for f free cells and N robots. */
uint64_t sim_run_states_total(const sim_world_t *world);
/* The joint state of the cells pos[0 .. num_robots - 1]: sum_k pos[k] *
 * cells^(N-1-k), pos0 most significant (pos0 * cells + pos1 for two). */
uint64_t sim_run_joint_state(const sim_world_t *world, const uint16_t *pos);

#endif
