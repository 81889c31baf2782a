/* sim_summary.h - a run's record in summary.json, from one producer.
 *
 * Both runners build the record here: the batch runner (apq_batch) for its
 * own summary.json, and the LCM simulator (apq_sim), which publishes it on
 * <prefix>SUMMARY at the end of a run so that it lands in the run's records
 * log, from which the host tools copy it into their summary.json. The keys
 * and their meaning are in host_tools/apq_tools/summary.schema.json.
 *
 * The caller fills the identity, parameters and accounts it knows and feeds
 * every finished learning trial and evaluation; the means are computed here,
 * the same way for both runners. Host-side code: the one allocation is the
 * ring of the last trial lengths, sized from the requested trials. */
#ifndef SIM_SUMMARY_H
#define SIM_SUMMARY_H

#include <stddef.h>
#include <stdint.h>
#include "sim_run.h"
#include "sim_verdict.h"

/* final_mean_trial_length: the mean over the last 1/SIM_SUMMARY_FINAL_DIVISOR
 * of the trials (at least one). */
#define SIM_SUMMARY_FINAL_DIVISOR 10u
#define SIM_SUMMARY_TEXT_MAX 8192

typedef struct {
    /* learning parameters, as the robots run them */
    uint8_t have_learning;      /* 0: not known (no robot reported): null */
    double alpha0, epsilon0, gamma;
    uint32_t alpha_decay, epsilon_decay, sample, history_len;
    /* world and run parameters, as the simulator runs them */
    double success, footprint, reward_step, reward_collision, reward_mistime;
    uint32_t eval_every, step_cap, trials_requested, stop_when_converged;
} sim_summary_params_t;

typedef struct {
    int64_t resends, dropped_undecodable, dropped_foreign, dropped_stale;
    double longest_wait_s[APQ_MAX_ROBOTS];
} sim_summary_sim_drops_t;

typedef struct {
    int64_t duplicates, dropped_undecodable, dropped_foreign, dropped_stale;
} sim_summary_robot_drops_t;

/* What a receiver did with signed messages (firmware/apq_sig.h): accepted,
 * and dropped by kind (unsigned: with --insecure taken unverified). */
typedef struct {
    int64_t accepted, unsigned_, bad_mac, unknown_sender, replayed;
} sim_summary_sig_counts_t;

/* A robot's Q store (apq_store_stats, robot_report_t): which store, the
 * joint states it can hold, those it holds, the updates it skipped because a
 * new state found no slot, and the bytes of its learning state; the
 * N-robot learner's value store also the values it can hold and holds. */
typedef struct {
    char kind[8];               /* "dense", "sparse" or "values" */
    uint32_t capacity, used;
    uint64_t skipped_updates, agent_bytes;
    uint32_t value_capacity, values_used; /* "values" only */
} sim_summary_store_t;

typedef struct {
    /* identity */
    char init[16];              /* "informed", "uninformed"; "" unknown (null) */
    char map[64];
    uint64_t seed;
    char runner[8];             /* "batch" or "lcm" */
    uint8_t have_run_id;        /* 0: null (the batch runner has none) */
    int64_t run_id;
    char status[16];            /* "finished", "aborted" */
    char message[600];          /* why it was aborted, notes; "" when none */
    /* results */
    int num_robots;             /* the map's (sim_summary_set_world; 2 until then): the length of
                                 * every per-robot array of the record */
    uint32_t trials, states_explored;
    uint64_t states_total;
    int32_t converged_trial;    /* -1: null */
    uint64_t steps_total;
    double wall_seconds;
    uint32_t evaluations, evaluations_solved;
    uint8_t have_checksum[APQ_MAX_ROBOTS];
    uint32_t q_checksum[APQ_MAX_ROBOTS];
    uint8_t have_store[APQ_MAX_ROBOTS];       /* 0: null (the robot did not say) */
    sim_summary_store_t store[APQ_MAX_ROBOTS];
    /* transport accounts: LCM runs only (null in batch runs) */
    uint8_t have_sim_drops;
    sim_summary_sim_drops_t sim_drops;
    uint8_t have_robot_drops[APQ_MAX_ROBOTS];
    sim_summary_robot_drops_t robot_drops[APQ_MAX_ROBOTS];
    sim_summary_params_t params;
    /* "optimal": the map's joint optimum (sim_joint_t) and the final
     * evaluation judged against it */
    int32_t optimal_sum, optimal_makespan; /* -1: no joint plan, or not known (null) */
    int32_t eval_cap;
    int32_t shortest[APQ_MAX_ROBOTS];
    uint8_t have_final_eval;    /* 0: no evaluation yet (null) */
    sim_eval_summary_t final_eval;
    /* "nash": the equilibrium check of each evaluation (sim_joint_nash);
     * only a runner that holds both agents can make it (the batch runner),
     * for two robots; null otherwise */
    uint8_t have_nash;
    uint32_t nash_checked, nash_equilibria;
    sim_joint_nash_t nash_final;
    /* "stochastic": the stochastic verdict (sim_verdict.h), with --stochastic
     * only (two robots): without it the key is absent, so the record is as before */
    uint8_t have_stochastic;
    sim_game_solve_t stochastic_solve;
    sim_verdict_track_t stochastic_track;
    uint8_t have_stochastic_eval; /* 0: no evaluation yet (its values null) */
    sim_game_eval_t stochastic_final;
    /* "signing": the run's signed messages (LCM runs only; absent in batch
     * runs, so their record is as before): whether the simulator had a key
     * and --insecure, its counts, each reporting robot's */
    uint8_t have_signing;
    uint8_t sig_keyed, sig_insecure;
    sim_summary_sig_counts_t sig_sim;
    uint8_t have_robot_sig[APQ_MAX_ROBOTS];
    uint8_t robot_sig_keyed[APQ_MAX_ROBOTS], robot_sig_insecure[APQ_MAX_ROBOTS];
    sim_summary_sig_counts_t robot_sig[APQ_MAX_ROBOTS];
    /* output files the runner wrote next to summary.json; "" = null */
    char trials_csv[256], evals_csv[256];
    /* accumulated from the trials */
    uint64_t trial_steps_sum;
    uint32_t trials_seen;
    uint32_t *tail;             /* ring of the last tail_cap trial lengths */
    uint32_t tail_cap;
} sim_summary_t;

/* Zero the record and size the ring for `trials_requested`; -1 when out of memory. */
int sim_summary_init(sim_summary_t *s, uint32_t trials_requested);
void sim_summary_free(sim_summary_t *s);
void sim_summary_add_trial(sim_summary_t *s, const sim_trial_summary_t *trial);
void sim_summary_add_eval(sim_summary_t *s, const sim_eval_summary_t *eval);
/* The equilibrium check of the evaluation just added (batch runner). */
void sim_summary_add_nash(sim_summary_t *s, const sim_joint_nash_t *nash);
/* The map (its robot count too), seed, world and run parameters as the
 * world runs them (rewards as their Q16.16 values, the mistiming penalty 0
 * when it is off), and the map's joint optimum with the run's evaluation
 * cap; an optimum not known is null, and the message says why. */
void sim_summary_set_world(sim_summary_t *s, const sim_world_t *world, const sim_joint_t *joint,
                           const sim_run_params_t *run_params);
/* The stochastic verdict as it stands (after its solve, and after each
 * evaluation): the record gains "stochastic". */
void sim_summary_set_stochastic(sim_summary_t *s, const sim_verdict_t *v);
/* The run's totals (trials, states, convergence, steps) from the driver; a
 * note when the visited set could not grow (states_explored then a lower bound). */
void sim_summary_take_run(sim_summary_t *s, const sim_run_t *run);
/* Append a note to the message ("; " between notes). */
void sim_summary_note(sim_summary_t *s, const char *note);

double sim_summary_mean_trial_length(const sim_summary_t *s);       /* NaN before any trial */
double sim_summary_final_mean_trial_length(const sim_summary_t *s); /* NaN before any trial */

/* The record as one JSON object; returns its length, or -1 when it does not
 * fit in `size` bytes. */
int sim_summary_format(const sim_summary_t *s, char *buf, size_t size);

#endif
