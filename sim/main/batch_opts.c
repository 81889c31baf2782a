/* batch_opts.c - apq_batch's command line, from the parameter table
 * (proc/proc_params.c, scope PROC_BATCH). */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "batch.h"
#include "proc_params.h"
#include "proc_params_apq.h"

/* --sample at most this build's history length. */
static const proc_limit_t limits[] = {{PP_SAMPLE, 1, APQ_HISTORY_LEN}};

static void usage(FILE *f, const char *prog)
{
    fprintf(f,
            "usage: %s --map FILE [options]\n"
            "Run APQ experiments in one process per core, no LCM (robots built for map '%s').\n"
            "The same cores as the LCM processes, called in the same order: a run here\n"
            "equals the LCM run with the same map, parameters and seed, trial for trial.\n",
            prog, APQ_MAP_NAME);
    proc_params_help(f, &(proc_cli_t){.scope = PROC_BATCH, .limits = limits, .n_limits = 1});
    fprintf(f,
            "Prints one line per run: seed trials states_explored/total converged_trial\n"
            "mean_trial_length q_checksum0 q_checksum1 joint_steps steps_per_second init.\n"
            "A progress line goes to stderr every 2 s while runs are left. A world whose gamma,\n"
            "success probability or step reward differs from the ROM's is refused (exit 2).\n");
}

int batch_parse_options(int argc, char **argv, batch_opts_t *out)
{
    const char *prog = argv[0];
    const proc_cli_t cli = {.scope = PROC_BATCH, .prog = prog, .usage = usage, .limits = limits, .n_limits = 1};
    proc_values_t v;
    int rc = proc_params_parse(&cli, argc, argv, &v);
    if (rc != PROC_PARSE_OK) { return rc == PROC_PARSE_HELP ? 0 : 2; }
    if (v.v[PP_ROM_VALUES].flag) {
        const proc_rom_t rom = PROC_ROM_OF_BUILD;
        printf("map=%s map_hash=0x%08x gamma_q16=%d success_q16=%d reward_step_q16=%d\n", APQ_MAP_NAME,
               (unsigned)APQ_MAP_HASH, (int)rom.gamma_q16, (int)rom.success_q16, (int)rom.reward_step_q16);
        return 0;
    }
    batch_cfg_t cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.out_dir = v.v[PP_OUT_BATCH].given ? v.v[PP_OUT_BATCH].text : NULL;
    cfg.trials_csv = v.v[PP_TRIALS_CSV].given ? v.v[PP_TRIALS_CSV].text : NULL;
    cfg.evals_csv = v.v[PP_EVALS_CSV].given ? v.v[PP_EVALS_CSV].text : NULL;
    cfg.policy_log = v.v[PP_POLICY_LOG].given ? v.v[PP_POLICY_LOG].text : NULL;
    cfg.trace = v.v[PP_TRACE].given ? v.v[PP_TRACE].text : NULL;
    cfg.bins_per_decade = v.v[PP_BINS].given ? (int)v.v[PP_BINS].i64 : 0;
    cfg.no_trial_rows = v.v[PP_NO_TRIAL_ROWS].flag;
    cfg.greedy_json = v.v[PP_GREEDY_JSON].flag;
    cfg.policy_json = v.v[PP_POLICY_JSON].flag;
    cfg.stochastic = proc_params_to_verdict(&v, &cfg.verdict);
    if (!cfg.out_dir && (cfg.bins_per_decade || cfg.no_trial_rows || cfg.greedy_json || cfg.policy_json)) {
        fprintf(stderr, "%s: --bins, --no-trial-rows, --greedy-json and --policy-json need --out DIR\n", prog);
        return 2;
    }
    proc_params_to_world(&v, &cfg.world);
    proc_params_to_run(&v, &cfg.sim); /* the seed is each run's own (run_spec_t) */
    proc_params_to_agent(&v, 1, &cfg.robot);
    static const int init_masks[] = {2, 1, 3}; /* informed|uninformed|both: bit 0 uninformed, bit 1 informed */
    *out = (batch_opts_t){.map_path = v.v[PP_MAP_FILE].text, .cfg = cfg,
                          .init_mask = init_masks[v.v[PP_INIT_BATCH].choice],
                          .seed_lo = v.v[PP_SEEDS].u64, .seed_hi = v.v[PP_SEEDS].u64_hi,
                          .jobs = v.v[PP_JOBS].given ? v.v[PP_JOBS].i64 : sysconf(_SC_NPROCESSORS_ONLN),
                          .gamma_q16 = q16_from_double(v.v[PP_GAMMA].real)};
    return -1;
}
