/* batch_opts.c - apq_batch's command line (the parameter table will replace it). */
#define _POSIX_C_SOURCE 200809L
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "batch.h"
#include "proc_util.h"

static void usage(FILE *f, const char *prog)
{
    fprintf(f,
            "usage: %s --map FILE [options]\n"
            "Run APQ experiments in one process per core, no LCM (robots built for map '%s').\n"
            "The same cores as the LCM processes, called in the same order: a run here\n"
            "equals the LCM run with the same map, parameters and seed, trial for trial.\n"
            "  --seeds A[-B]  seed or inclusive seed range (default 1)\n"
            "  --init MODE    informed, uninformed or both (default informed)\n"
            "  --jobs N       worker processes (default: the number of cores)\n"
            "  --out DIR      write DIR/<init>_s<seed>_trials.csv, _evals.csv and DIR/summary.json\n"
            "  --trials-csv F write the per-trial table of the last run to F\n"
            "  --evals-csv F  write the evaluations of the last run to F\n"
            "  --bins N       with --out: also DIR/<init>_s<seed>_bins.csv, the learning trials in\n"
            "                 log-spaced bins (N a decade): mean length, successes, states explored\n"
            "  --no-trial-rows with --out: no per-trial table (summary.json says trials_csv null)\n"
            "  --greedy-json  with --out: also DIR/<init>_s<seed>_greedy.json, the greedy joint\n"
            "                 trajectory of the learned policies from the starts (every move\n"
            "                 succeeds, as in an evaluation) and the same with one move of one\n"
            "                 robot failing, at each step; each step with both robots' expected\n"
            "                 utility of each action (Q against the whole history)\n"
            "  --policy-json  with --out: also DIR/<init>_s<seed>_policy.json, the learned greedy\n"
            "                 policies: the final evaluation as the simulator runs it (until both\n"
            "                 arrive or the evaluation cap), each robot's greedy move in every cell\n"
            "                 with the other robot at its start, the joint optimum, the Q checksums\n"
            "  simulator options: --trials --success --footprint --step-cap --eval-every\n"
            "                     --stop-when-converged --mistime R\n"
            "  robot options:     --alpha0 --alpha-decay --epsilon0 --epsilon-decay --sample\n"
            "Prints one line per run: seed trials states_explored/total converged_trial\n"
            "mean_trial_length q_checksum0 q_checksum1 joint_steps steps_per_second init.\n"
            "A progress line goes to stderr every 2 s while runs are left.\n",
            prog, APQ_MAP_NAME);
}

int batch_parse_options(int argc, char **argv, batch_opts_t *out)
{
    const char *prog = argv[0], *map_path = NULL;
    batch_cfg_t cfg;
    memset(&cfg, 0, sizeof cfg);
    sim_world_default_params(&cfg.world);
    sim_run_params_t rp = {.trials = 20000, .step_cap = 2000, .eval_every = 50, .stop_when_converged = 0, .seed = 1};
    int64_t trials = rp.trials, step_cap = rp.step_cap, eval_every = rp.eval_every, stop_conv = 0;
    int64_t alpha_decay = 2000, epsilon_decay = 500, sample = 4, jobs = sysconf(_SC_NPROCESSORS_ONLN);
    double alpha0 = 0.5, epsilon0 = 0.1;
    int init_mask = 2; /* bit 0: uninformed, bit 1: informed */
    uint64_t seed_lo = 1, seed_hi = 1;
    enum { O_MAP = 1, O_SEEDS, O_INIT, O_CSV, O_TRIALS, O_SUCCESS, O_FOOT, O_CAP, O_EVAL, O_STOP, O_MIST,
           O_ALPHA0, O_ADECAY, O_EPS0, O_EDECAY, O_SAMPLE, O_EVALS, O_JOBS, O_OUT, O_BINS, O_NOROWS, O_GREEDY,
           O_POLICY, O_HELP };
    static const struct option opts[] = {
        {"map", 1, 0, O_MAP}, {"seeds", 1, 0, O_SEEDS}, {"init", 1, 0, O_INIT}, {"trials-csv", 1, 0, O_CSV},
        {"trials", 1, 0, O_TRIALS}, {"success", 1, 0, O_SUCCESS}, {"footprint", 1, 0, O_FOOT},
        {"step-cap", 1, 0, O_CAP}, {"eval-every", 1, 0, O_EVAL}, {"stop-when-converged", 1, 0, O_STOP},
        {"mistime", 1, 0, O_MIST}, {"alpha0", 1, 0, O_ALPHA0}, {"alpha-decay", 1, 0, O_ADECAY},
        {"epsilon0", 1, 0, O_EPS0}, {"epsilon-decay", 1, 0, O_EDECAY}, {"sample", 1, 0, O_SAMPLE},
        {"evals-csv", 1, 0, O_EVALS}, {"jobs", 1, 0, O_JOBS}, {"out", 1, 0, O_OUT}, {"bins", 1, 0, O_BINS},
        {"no-trial-rows", 0, 0, O_NOROWS}, {"greedy-json", 0, 0, O_GREEDY}, {"policy-json", 0, 0, O_POLICY},
        {"help", 0, 0, O_HELP},
        {0, 0, 0, 0}};
    int c, ok = 1;
    while (ok && (c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
        switch (c) {
        case O_MAP: map_path = optarg; break;
        case O_EVALS: cfg.evals_csv = optarg; break;
        case O_CSV: cfg.trials_csv = optarg; break;
        case O_OUT: cfg.out_dir = optarg; break;
        case O_BINS: {
            int64_t nb = 0;
            ok = proc_parse_i64(prog, "bins", optarg, 1, 1000, &nb);
            cfg.bins_per_decade = (int)nb;
            break;
        }
        case O_NOROWS: cfg.no_trial_rows = 1; break;
        case O_GREEDY: cfg.greedy_json = 1; break;
        case O_POLICY: cfg.policy_json = 1; break;
        case O_JOBS: ok = proc_parse_i64(prog, "jobs", optarg, 1, 256, &jobs); break;
        case O_SEEDS: {
            char *dash = strchr(optarg, '-');
            if (dash) {
                *dash = '\0';
                ok = proc_parse_u64(prog, "seeds", optarg, &seed_lo) && proc_parse_u64(prog, "seeds", dash + 1, &seed_hi);
                if (ok && (seed_hi < seed_lo || seed_hi - seed_lo >= 100000)) {
                    fprintf(stderr, "%s: --seeds range must hold 1..100000 seeds\n", prog);
                    ok = 0;
                }
            } else {
                ok = proc_parse_u64(prog, "seeds", optarg, &seed_lo);
                seed_hi = seed_lo;
            }
            break;
        }
        case O_INIT:
            if (strcmp(optarg, "informed") == 0) { init_mask = 2; }
            else if (strcmp(optarg, "uninformed") == 0) { init_mask = 1; }
            else if (strcmp(optarg, "both") == 0) { init_mask = 3; }
            else { fprintf(stderr, "%s: --init expects informed, uninformed or both\n", prog); ok = 0; }
            break;
        case O_TRIALS: ok = proc_parse_i64(prog, "trials", optarg, 1, 100000000, &trials); break;
        case O_SUCCESS: ok = proc_parse_double(prog, "success", optarg, 1e-6, 1.0, &cfg.world.success_prob); break;
        case O_FOOT: ok = proc_parse_double(prog, "footprint", optarg, 0.01, 0.99, &cfg.world.footprint); break;
        case O_CAP: ok = proc_parse_i64(prog, "step-cap", optarg, 1, 10000000, &step_cap); break;
        case O_EVAL: ok = proc_parse_i64(prog, "eval-every", optarg, 1, 100000000, &eval_every); break;
        case O_STOP: ok = proc_parse_i64(prog, "stop-when-converged", optarg, 0, 1000000, &stop_conv); break;
        case O_MIST:
            ok = proc_parse_double(prog, "mistime", optarg, -100, -1e-4, &cfg.world.reward_mistime);
            cfg.world.mistime_enabled = 1;
            break;
        case O_ALPHA0: ok = proc_parse_double(prog, "alpha0", optarg, 1.0 / 65536, 1.0, &alpha0); break;
        case O_ADECAY: ok = proc_parse_i64(prog, "alpha-decay", optarg, 0, 1000000000, &alpha_decay); break;
        case O_EPS0: ok = proc_parse_double(prog, "epsilon0", optarg, 0.0, 1.0, &epsilon0); break;
        case O_EDECAY: ok = proc_parse_i64(prog, "epsilon-decay", optarg, 0, 1000000000, &epsilon_decay); break;
        case O_SAMPLE: ok = proc_parse_i64(prog, "sample", optarg, 1, APQ_HISTORY_LEN, &sample); break;
        case O_HELP: case 'h': usage(stdout, prog); return 0;
        default: ok = 0; break;
        }
    }
    if (!ok) { fprintf(stderr, "Try '%s --help'.\n", prog); return 2; }
    if (!map_path || optind != argc) { usage(stderr, prog); return 2; }
    if (!cfg.out_dir && (cfg.bins_per_decade || cfg.no_trial_rows || cfg.greedy_json || cfg.policy_json)) {
        fprintf(stderr, "%s: --bins, --no-trial-rows, --greedy-json and --policy-json need --out DIR\n", prog);
        return 2;
    }
    rp.trials = (uint32_t)trials;
    rp.step_cap = (uint32_t)step_cap;
    rp.eval_every = (uint32_t)eval_every;
    rp.stop_when_converged = (uint32_t)stop_conv;
    cfg.sim = rp;
    cfg.robot = (apq_params_t){.alpha0 = (q16_16_t)lround(alpha0 * 65536.0),
                               .alpha_decay_trials = (uint32_t)alpha_decay,
                               .epsilon0 = (q16_16_t)lround(epsilon0 * 65536.0),
                               .epsilon_decay_trials = (uint32_t)epsilon_decay, .sample_len = (uint8_t)sample,
                               .informed = 1};
    *out = (batch_opts_t){.map_path = map_path, .cfg = cfg, .init_mask = init_mask, .seed_lo = seed_lo,
                          .seed_hi = seed_hi, .jobs = jobs};
    return -1;
}
