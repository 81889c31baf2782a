/* sim_drive.h - two agents through one run, in one process.
 *
 * The loop the batch runner, the vector generator and the unit tests share:
 * both apq agents answer the run's observation, the run advances with their
 * actions. The calls and their order are those of the LCM system (apq_sim
 * and two apq_robot processes), and steps are numbered as apq_sim numbers
 * them (1, 2, 3, ..., the SHUTDOWN step included), so a driven run equals
 * the LCM run with the same map, parameters and seed, trial for trial.
 *
 * It touches the agents, whose size depends on the map (APQ_NUM_STATES):
 * compile it per map build, like everything that includes apq.h. */
#ifndef SIM_DRIVE_H
#define SIM_DRIVE_H

#include <stdint.h>
#include "apq.h"
#include "sim_run.h"

typedef struct {
    sim_run_t *run;
    apq_agent_t *agents;        /* APQ_NUM_ROBOTS of them, robot r at agents[r] */
    int64_t seq;                /* of the last step driven; 0 before the first */
    int64_t query_steps;        /* policy query steps numbered (sim_drive_query) */
} sim_drive_t;

/* What one step did. */
typedef struct {
    int64_t seq;                /* the step's seq, as apq_sim numbers it */
    apq_obs_t obs;              /* the observation both agents answered */
    uint8_t action[APQ_NUM_ROBOTS];
    int events;                 /* SIM_EVENT_* of the advance (0 for the SHUTDOWN step) */
    sim_trial_summary_t trial;  /* with SIM_EVENT_TRIAL */
    sim_eval_summary_t eval;    /* with SIM_EVENT_EVAL */
} sim_drive_step_t;

/* Start `run` on `world` (its joint optimum `joint`, sim_run_start) with
 * `rp` and reset the agents with `ap`, each with its seed derived from the
 * run's seed (rng_robot_seed), as the robot processes do. APQ_OK, or
 * APQ_ERR_PARAM when the agents refuse `ap`. */
int sim_drive_start(sim_drive_t *d, sim_run_t *run, const sim_world_t *world, const sim_joint_t *joint,
                    const sim_run_params_t *rp, apq_agent_t agents[APQ_NUM_ROBOTS], const apq_params_t *ap);

/* One lockstep step into *st. Returns 1 after the run advanced; 0 when the
 * step was the SHUTDOWN one (answered by the agents, as the robots answer
 * it, and not advanced): the run is over. */
int sim_drive_step(sim_drive_t *d, sim_drive_step_t *st);

/* The batch path's policy oracle (sim_policy.h; a sim_policy_fn, with
 * `drive` a sim_drive_t *): every agent's answer to an evaluation step at
 * joint state sum_k pos[k] * cells^(N-1-k) (two robots: pos0 * cells +
 * pos1), through apq_greedy_action, the code apq_step answers it with.
 * Reads the agents only. 0, or -1 for a state off the map. */
int sim_drive_greedy(void *drive, uint64_t joint_state, uint8_t *actions);

/* sim_drive_greedy numbered as apq_sim numbers a policy query step
 * (sim_session_policy): the same answers, and the step takes the next seq
 * (so the steps after it are numbered as over LCM) and counts in
 * query_steps. For a batch run that is to match, seq for seq, an LCM run
 * that queries its robots at the same points. */
int sim_drive_query(void *drive, uint64_t joint_state, uint8_t *actions);

#endif
