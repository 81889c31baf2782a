/* batch.h - the parts of the batch runner apq_batch (sim/main/batch_*.c).
 *
 *   batch_main.c  one run (sim_drive and the tables it fills), main
 *   batch_opts.c  the command line
 *   batch_out.c   what a run writes: CSV tables, --bins, --greedy-json,
 *                 --policy-json, its summary.json record and the gathered
 *                 summary.json
 *   batch_pool.c  the worker processes (batch_pool.h, map-independent)
 * Everything here sees the agents, so it is compiled per map. */
#ifndef BATCH_H
#define BATCH_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "apq.h"
#include "sim_run.h"
#include "sim_summary.h"
#include "sim_verdict.h"

typedef struct {
    int informed;
    uint64_t seed;
} run_spec_t;

typedef struct {
    const char *out_dir;       /* NULL: print result lines only */
    const char *trials_csv;    /* legacy single-file outputs */
    const char *evals_csv;
    const char *policy_log;    /* the last run's greedy policy after each evaluation (sim_policy_write) */
    const char *trace;         /* the last run's world steps (--trace, batch_trace_row) */
    int bins_per_decade;       /* > 0: DIR/<init>_s<seed>_bins.csv, log-spaced bins */
    int no_trial_rows;         /* 1: no DIR/<init>_s<seed>_trials.csv */
    int greedy_json;           /* 1: DIR/<init>_s<seed>_greedy.json after the run */
    int policy_json;           /* 1: DIR/<init>_s<seed>_policy.json after the run */
    int stochastic;            /* --stochastic: the stochastic verdict (sim_verdict.h) with `verdict` */
    sim_verdict_params_t verdict;
    apq_params_t robot;
    sim_run_params_t sim;
    sim_world_params_t world;
} batch_cfg_t;

/* ---- batch_opts.c ---- */
typedef struct {
    const char *map_path;
    batch_cfg_t cfg;           /* cfg.robot not yet checked (apq_params_check) */
    int init_mask;             /* bit 0: uninformed, bit 1: informed */
    uint64_t seed_lo, seed_hi;
    int64_t jobs;
    int32_t gamma_q16;         /* --gamma: the world's discount factor, for the ROM check */
} batch_opts_t;

/* -1: run with *out; else the exit code (0 after --help, 2 for bad options). */
int batch_parse_options(int argc, char **argv, batch_opts_t *out);

/* ---- batch_out.c ---- */
/* DIR/<init>_s<seed>_<what>.<ext> for writing; its file name into `name`.
 * NULL (with a message) when it cannot be opened. */
FILE *batch_open_out(const char *dir, const char *init, uint64_t seed, const char *what, const char *ext,
                     char *name, size_t size);

/* The per-trial and evaluation tables: the host tools' columns. */
void batch_trials_header(FILE *f);
void batch_trial_row(FILE *f, const sim_trial_summary_t *ts, int64_t seq);
/* The evaluations: the host tools' columns, then the equilibrium check
 * (nash, best_response_0, best_response_1), which only the batch runner
 * can make: it holds both agents. nash NULL: no check (more than two
 * robots), the cells empty. */
/* With --stochastic (`stochastic` nonzero, `verdict` not NULL) the
 * stochastic verdict's columns follow (SIM_VERDICT_CSV_COLUMNS). `nash`
 * NULL (a map of more than two robots: not checked) leaves its cells empty. */
void batch_evals_header(FILE *f, int stochastic);
void batch_eval_row(FILE *f, const sim_eval_summary_t *es, const sim_joint_nash_t *nash, const sim_game_eval_t *verdict);

/* --trace: one row per world step (not the TRIAL_END and SHUTDOWN answers,
 * which step no world): the answered observation's trial and mode, then the
 * run's state after the step. `collided`: the step had a collision. */
void batch_trace_header(FILE *f, int num_robots);
void batch_trace_row(FILE *f, const apq_obs_t *answered, const uint8_t *action, const sim_run_t *run, int collided);

/* --bins: the learning trials in log-spaced bins, N a decade. */
typedef struct {
    FILE *f;
    int per_decade;
    int k;                     /* index of the current bin */
    int32_t first, last;       /* its first and last trial (1-based) */
    int32_t n, max_steps, successes, collisions;
    uint64_t steps, learning_steps;
} bins_t;
void bins_start(bins_t *b, FILE *f, int per_decade);
void bins_add(bins_t *b, const sim_trial_summary_t *ts);
void bins_flush(bins_t *b, int32_t states_explored);

/* --greedy-json: DIR/<init>_s<seed>_greedy.json, the learned greedy joint
 * trajectories. 0, or 1 after a message. */
int batch_write_greedy(const batch_cfg_t *cfg, const sim_world_t *world, const apq_agent_t agents[APQ_NUM_ROBOTS],
                       const char *init, uint64_t seed);

/* A robot's Q store account for its summary.json record (apq_store_stats). */
void batch_store_record(const apq_agent_t *agent, sim_summary_store_t *out);

/* --policy-json: DIR/<init>_s<seed>_policy.json, the learned greedy
 * policies (the final evaluation to `eval_cap` steps, each robot's move in
 * every cell with the other at its start). 0, or 1 after a message. */
int batch_write_policy(const batch_cfg_t *cfg, const sim_world_t *world, const sim_joint_t *joint,
                       const apq_agent_t agents[APQ_NUM_ROBOTS], const char *init, uint64_t seed, int eval_cap);

/* A run's record is sim_summary's (sim/sim_summary.h): the one producer of
 * summary.json records, shared with the LCM simulator. */
#define BATCH_RECORD_MAX SIM_SUMMARY_TEXT_MAX
/* A worker's record of run `idx`, kept in DIR until the summary gathers it. */
int batch_write_part(const char *dir, size_t idx, const char *json);
/* Gather the records, in run order, into DIR/summary.json. 0, or 1 after a message. */
int batch_write_summary(const char *dir, const char *map_name, size_t nruns);

#endif
