/* batch_main.c - the same cores in one process, no LCM: fast runs for sweeps.
 *
 * The multi-process LCM system is the reference; sim_drive makes the
 * identical sim_run and apq_step calls in the identical order, so a run here
 * gives the same per-trial results and Q checksums as over LCM with the same
 * seeds. This file runs one seed (run_one) and ties the parts together: the
 * command line (batch_opts.c), the outputs (batch_out.c), the worker
 * processes (batch_pool.c). */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "batch.h"
#include "batch_pool.h"
#include "proc_params_apq.h"
#include "proc_util.h"
#include "sim_drive.h"
#include "sim_policy.h"

static sim_map_t map;
static sim_world_t world;
static sim_joint_t joint; /* the map's joint optimum: solved once, for every run */
static sim_run_t run;
static apq_agent_t agents[APQ_NUM_ROBOTS];
static sim_verdict_t verdict; /* --stochastic: V* solved once for every run; each run counts its own evaluations */
static sim_joint_nash_ws_t nash_ws; /* the equilibrium check's buffers, kept between evaluations and runs */

/* Robot r's evaluation-mode choice in a joint state (best reply to the whole
 * history, ties to the lowest action: what apq_step answers in an
 * evaluation), for the equilibrium check. Reads the agents only. */
static uint8_t nash_policy(void *ctx, int r, uint16_t p0, uint16_t p1)
{
    (void)ctx;
    const uint16_t pos[APQ_MAX_ROBOTS] = {p0, p1};
    return apq_greedy_action(&agents[r], apq_state_of(pos));
}

/* One run; writes its tables, prints its line and, with an output folder,
 * its summary.json record into `json` (the caller's buffer). */
static int run_one(const batch_cfg_t *cfg, const run_spec_t *spec, int is_last, char *json, size_t json_size)
{
    const char *init = spec->informed ? "informed" : "uninformed";
    apq_params_t ap = cfg->robot;
    ap.informed = (uint8_t)spec->informed;
    sim_run_params_t rp = cfg->sim;
    rp.seed = spec->seed;
    char trials_name[300] = "", evals_name[300] = "", bins_name[300] = "";
    FILE *csv = NULL, *evals = NULL, *bins_f = NULL, *policy_log = NULL, *trace = NULL;
    bins_t bins;
    if (cfg->out_dir) {
        if (!cfg->no_trial_rows) {
            csv = batch_open_out(cfg->out_dir, init, spec->seed, "trials", "csv", trials_name, sizeof trials_name);
        }
        evals = batch_open_out(cfg->out_dir, init, spec->seed, "evals", "csv", evals_name, sizeof evals_name);
        if ((!csv && !cfg->no_trial_rows) || !evals) { return 1; }
        if (cfg->bins_per_decade > 0) {
            bins_f = batch_open_out(cfg->out_dir, init, spec->seed, "bins", "csv", bins_name, sizeof bins_name);
            if (!bins_f) { return 1; }
            bins_start(&bins, bins_f, cfg->bins_per_decade);
        }
    } else if (is_last) {
        if (cfg->trials_csv && !(csv = fopen(cfg->trials_csv, "w"))) { perror(cfg->trials_csv); return 1; }
        if (cfg->evals_csv && !(evals = fopen(cfg->evals_csv, "w"))) { perror(cfg->evals_csv); return 1; }
    }
    if (is_last && cfg->policy_log && !(policy_log = fopen(cfg->policy_log, "w"))) {
        perror(cfg->policy_log);
        return 1;
    }
    if (is_last && cfg->trace && !(trace = fopen(cfg->trace, "w"))) {
        perror(cfg->trace);
        if (policy_log) { fclose(policy_log); }
        return 1;
    }
    if (trace) { batch_trace_header(trace, world.map.num_robots); }
    if (csv) { batch_trials_header(csv); }
    if (evals) { batch_evals_header(evals, cfg->stochastic); }
    sim_drive_t drive;
    if (sim_drive_start(&drive, &run, &world, &joint, &rp, agents, &ap) != APQ_OK) {
        fprintf(stderr, "apq_batch: learning parameters rejected\n");
        return 2;
    }
    sim_summary_t sum;
    if (sim_summary_init(&sum, rp.trials) != 0) { fprintf(stderr, "apq_batch: out of memory\n"); return 1; }
    if (cfg->stochastic) {
        sim_verdict_track_init(&verdict.track, cfg->verdict.tolerance);
        verdict.have_last = 0;
        sim_summary_set_stochastic(&sum, &verdict);
    }
    double t0 = proc_now();
    sim_drive_step_t st;
    int32_t collisions_before = run.collisions;
    while (sim_drive_step(&drive, &st)) {
        /* a world step (TRIAL_END answers start the next trial instead) */
        if (trace && !(st.obs.flags & APQ_FLAG_TRIAL_END)) {
            batch_trace_row(trace, &st.obs, st.action, &run, run.collisions != collisions_before);
        }
        collisions_before = run.collisions;
        if (st.events & SIM_EVENT_EVAL) {
            /* Is the greedy pair a Nash equilibrium of the evaluation game?
             * The agents are as the evaluation left them (it changes no
             * learning), so the check replays exactly that evaluation. */
            sim_joint_nash_t nash;
            const int nash_rc = sim_joint_nash_ws(&world, &joint, &nash_ws, nash_policy, NULL,
                                                  (int32_t)sim_run_eval_cap(&run), &nash);
            if (nash_rc == -1) {
                fprintf(stderr, "apq_batch: out of memory for the equilibrium check\n");
                sim_summary_free(&sum);
                return 1;
            }
            /* The policy as apq_sim asks its robots for it: numbered as its
             * query steps, so the steps after them are numbered as there. */
            if (policy_log &&
                sim_policy_write(policy_log, &map, st.eval.after_trial, sim_drive_query, &drive, NULL) != 0) {
                fprintf(stderr, "apq_batch: cannot write the policy log %s\n", cfg->policy_log);
                sim_summary_free(&sum);
                return 1;
            }
            /* Then the stochastic verdict, asked as apq_sim asks (after its
             * policy log): the same queries, so the same seq numbers. */
            if (cfg->stochastic) {
                char why[200];
                if (sim_verdict_evaluate(&verdict, st.eval.after_trial, sim_drive_query, &drive, why, sizeof why) != 0) {
                    fprintf(stderr, "apq_batch: the stochastic verdict failed: %s\n", why);
                    sim_summary_free(&sum);
                    return 1;
                }
                sim_summary_set_stochastic(&sum, &verdict);
            }
            sim_summary_add_eval(&sum, &st.eval);
            if (nash_rc == 0) { sim_summary_add_nash(&sum, &nash); } /* -2: a map of more than two robots, not checked */
            if (evals) {
                batch_eval_row(evals, &st.eval, nash_rc == 0 ? &nash : NULL, cfg->stochastic ? &verdict.last : NULL);
            }
        }
        if (st.events & SIM_EVENT_TRIAL) {
            sim_summary_add_trial(&sum, &st.trial);
            if (bins_f) { bins_add(&bins, &st.trial); }
            if (csv) { batch_trial_row(csv, &st.trial, st.seq); }
        }
    }
    double dt = proc_now() - t0;
    int bad = 0;
    if (bins_f) {
        bins_flush(&bins, (int32_t)run.states_explored);
        bad |= fclose(bins_f) != 0;
    }
    if (cfg->out_dir && cfg->greedy_json) { bad |= batch_write_greedy(cfg, &world, agents, init, spec->seed); }
    if (cfg->out_dir && cfg->policy_json) {
        bad |= batch_write_policy(cfg, &world, &joint, agents, init, spec->seed, (int)sim_run_eval_cap(&run));
    }
    if (csv) { bad |= fclose(csv) != 0; }
    if (policy_log) { bad |= fclose(policy_log) != 0; }
    if (trace) { bad |= fclose(trace) != 0; }
    if (evals) { bad |= fclose(evals) != 0; }
    if (bad) { fprintf(stderr, "apq_batch: write error in %s\n", cfg->out_dir ? cfg->out_dir : "csv output"); }

    /* The run's record: the same producer as the LCM simulator's. */
    snprintf(sum.init, sizeof sum.init, "%s", init);
    snprintf(sum.runner, sizeof sum.runner, "batch");
    sim_summary_set_world(&sum, &world, &joint, &rp);
    sim_summary_take_run(&sum, &run);
    sum.wall_seconds = dt;
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) {
        sum.have_checksum[r] = 1;
        sum.q_checksum[r] = apq_q_checksum(&agents[r]);
        batch_store_record(&agents[r], &sum.store[r]);
        sum.have_store[r] = 1;
    }
    sim_summary_params_t *sp = &sum.params;
    sp->have_learning = 1;
    sp->alpha0 = ap.alpha0 / 65536.0;
    sp->alpha_decay = ap.alpha_decay_trials;
    sp->epsilon0 = ap.epsilon0 / 65536.0;
    sp->epsilon_decay = ap.epsilon_decay_trials;
    sp->sample = ap.sample_len;
    sp->history_len = APQ_HISTORY_LEN;
    sp->gamma = APQ_GAMMA_Q16 / 65536.0;
    if (!cfg->no_trial_rows) { snprintf(sum.trials_csv, sizeof sum.trials_csv, "%s", trials_name); }
    snprintf(sum.evals_csv, sizeof sum.evals_csv, "%s", evals_name);

    /* seed trials explored/total converged mean-length checksum-per-robot steps steps/s init */
    char line[300], sums[APQ_MAX_ROBOTS * 9 + 1] = "";
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) { snprintf(sums + 9 * r, 10, " %08x", (unsigned)sum.q_checksum[r]); }
    snprintf(line, sizeof line, "%" PRIu64 " %u %u/%" PRIu64 " %d %.2f%s %" PRIu64 " %.0f %s\n", spec->seed,
             sum.trials, sum.states_explored, sum.states_total, sum.converged_trial,
             sim_summary_mean_trial_length(&sum), sums, sum.steps_total, (double)sum.steps_total / (dt > 0 ? dt : 1e-9),
             init);
    fputs(line, stdout);
    fflush(stdout);
    if (json && sim_summary_format(&sum, json, json_size) < 0) {
        fprintf(stderr, "apq_batch: the summary record of seed %" PRIu64 " does not fit %zu bytes\n", spec->seed,
                json_size);
        bad = 1;
    }
    sim_summary_free(&sum);
    return bad;
}

typedef struct {
    const batch_cfg_t *cfg;
    const run_spec_t *specs;
    size_t nruns;
} batch_jobs_t;

/* Job i of the pool: run i, and its record into the output folder. */
static int run_job(size_t i, void *ctx)
{
    const batch_jobs_t *jobs = ctx;
    const batch_cfg_t *cfg = jobs->cfg;
    static char json[BATCH_RECORD_MAX];
    int rc = run_one(cfg, &jobs->specs[i], i + 1 == jobs->nruns, cfg->out_dir ? json : NULL, sizeof json);
    if (rc) { return rc; }
    if (cfg->out_dir && batch_write_part(cfg->out_dir, i, json)) {
        fprintf(stderr, "apq_batch: cannot write a record in %s\n", cfg->out_dir);
        return 1;
    }
    return 0;
}

int main(int argc, char **argv)
{
    const char *prog = argv[0];
    static batch_opts_t o;
    int rc = batch_parse_options(argc, argv, &o);
    if (rc >= 0) { return rc; }
    const batch_cfg_t *cfg = &o.cfg;
    if (sim_map_load_or_report(prog, o.map_path, &map) != SIM_MAP_OK) { return 2; }
    char why[800];
    if (sim_world_init(&world, &map, &cfg->world, why, sizeof why) != 0 ||
        sim_run_check_params(&cfg->sim, why, sizeof why) != 0) {
        fprintf(stderr, "%s: %s\n", prog, why);
        return 2;
    }
    /* before the build check: no build can run a map without a joint plan */
    if (sim_joint_solve_required(prog, o.map_path, &world, &joint) != 0) { return 2; }
    if (map.hash != APQ_MAP_HASH) {
        fprintf(stderr, "%s: %s is not the map these robots were built for (%s)\n", prog, o.map_path, APQ_MAP_NAME);
        return 2;
    }
    /* The agents' ROM (equation 7's heuristic) was built for one world. */
    const proc_rom_t rom = PROC_ROM_OF_BUILD;
    const proc_rom_t world_rom = {o.gamma_q16, world.success_q16, world.reward_step_q16};
    if (proc_rom_mismatch(&rom, &world_rom, why, sizeof why)) {
        fprintf(stderr, "%s: refusing a world this build's ROM was not made for: %s\n", prog, why);
        return 2;
    }
    if (apq_params_check(&cfg->robot) != APQ_OK) {
        fprintf(stderr, "%s: learning parameters rejected\n", prog);
        return 2;
    }
    if (cfg->policy_log && map.num_robots != 2) {
        fprintf(stderr, "%s: --policy-log: the policy log is for two-robot maps; %s has %d robots\n", prog, map.name,
                map.num_robots);
        return 2;
    }
    /* The stochastic verdict's V*, at the ROM's discount (the robots' objective). */
    if (cfg->stochastic &&
        sim_verdict_init(&verdict, &world, APQ_GAMMA_Q16 / 65536.0, &cfg->verdict, why, sizeof why) != 0) {
        fprintf(stderr, "%s: --stochastic: %s\n", prog, why);
        return 2;
    }
    if (cfg->stochastic && verdict.v_opt_unknown) { /* 3-4 robots: the verdict goes on, V* and regret unknown */
        fprintf(stderr, "%s: --stochastic: V* unknown: %s\n", prog, why);
    }
    if (cfg->out_dir && mkdir(cfg->out_dir, 0777) != 0 && errno != EEXIST) {
        fprintf(stderr, "%s: --out %s: cannot create: %s\n", prog, cfg->out_dir, strerror(errno));
        return 2;
    }
    /* The files the runs write, checked before any run (exit 2, as a bad option). */
    if ((cfg->trials_csv && !proc_check_writable(prog, "trials-csv", cfg->trials_csv)) ||
        (cfg->evals_csv && !proc_check_writable(prog, "evals-csv", cfg->evals_csv)) ||
        (cfg->policy_log && !proc_check_writable(prog, "policy-log", cfg->policy_log)) ||
        (cfg->trace && !proc_check_writable(prog, "trace", cfg->trace))) {
        return 2;
    }
    if (cfg->out_dir) {
        char probe[1100];
        snprintf(probe, sizeof probe, "%s/summary.json", cfg->out_dir);
        if (!proc_check_writable(prog, "out", probe)) { return 2; }
    }

    size_t nseeds = (size_t)(o.seed_hi - o.seed_lo + 1), nruns = 0;
    run_spec_t *specs = calloc(nseeds * 2, sizeof *specs);
    if (!specs) { fprintf(stderr, "%s: out of memory\n", prog); return 1; }
    for (int informed = 0; informed <= 1; informed++) {
        if (!(o.init_mask & (1 << informed))) { continue; }
        /* Counted, not "sd <= seed_hi": that never ends at a seed_hi of 2^64 - 1. */
        for (size_t k = 0; k < nseeds; k++) { specs[nruns++] = (run_spec_t){informed, o.seed_lo + k}; }
    }
    batch_jobs_t jobs = {.cfg = cfg, .specs = specs, .nruns = nruns};
    rc = batch_pool_run(prog, nruns, (size_t)o.jobs, run_job, &jobs);
    if (rc == 0 && cfg->out_dir) { rc = batch_write_summary(cfg->out_dir, map.name, nruns); }
    free(specs);
    if (cfg->stochastic) { sim_verdict_free(&verdict); }
    return rc;
}
