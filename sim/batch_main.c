/* batch_main.c - the same cores in one process, no LCM: fast runs for sweeps.
 *
 * The multi-process LCM system is the reference; this drives the identical
 * sim_run and apq_step calls in the identical order, so a run here gives the
 * same per-trial results and Q checksums as over LCM with the same seeds. */
#define _POSIX_C_SOURCE 200809L
#include <getopt.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "apq.h"
#include "proc_util.h"
#include "sim_run.h"

static sim_map_t map;
static sim_world_t world;
static sim_run_t run;
static apq_agent_t agents[2];

static void usage(FILE *f, const char *prog)
{
    fprintf(f,
            "usage: %s --map FILE [options]\n"
            "Run APQ experiments in one process (robots built for map '%s').\n"
            "  --seeds A[-B]  seed or inclusive seed range (default 1)\n"
            "  --init MODE    informed or uninformed (default informed)\n"
            "  --trials-csv F write the per-trial table of the (last) run to F\n"
            "  --evals-csv F  write the evaluations of the (last) run to F\n"
            "  simulator options: --trials --success --footprint --step-cap --eval-every\n"
            "                     --stop-when-converged --mistime\n"
            "  robot options:     --alpha0 --alpha-decay --epsilon0 --epsilon-decay --sample\n"
            "Prints one line per run: seed trials states_explored/total converged_trial\n"
            "mean_trial_length q_checksum0 q_checksum1 joint_steps steps_per_second.\n",
            prog, APQ_MAP_NAME);
}

int main(int argc, char **argv)
{
    const char *prog = argv[0], *map_path = NULL, *csv_path = NULL, *evals_path = NULL;
    sim_world_params_t wp;
    sim_world_default_params(&wp);
    sim_run_params_t rp = {.trials = 20000, .step_cap = 2000, .eval_every = 50, .stop_when_converged = 0, .seed = 1};
    int64_t trials = rp.trials, step_cap = rp.step_cap, eval_every = rp.eval_every, stop_conv = 0;
    int64_t alpha_decay = 2000, epsilon_decay = 500, sample = 4;
    double alpha0 = 0.5, epsilon0 = 0.1;
    int informed = 1;
    uint64_t seed_lo = 1, seed_hi = 1;
    enum { O_MAP = 1, O_SEEDS, O_INIT, O_CSV, O_TRIALS, O_SUCCESS, O_FOOT, O_CAP, O_EVAL, O_STOP, O_MIST,
           O_ALPHA0, O_ADECAY, O_EPS0, O_EDECAY, O_SAMPLE, O_EVALS, O_HELP };
    static const struct option opts[] = {
        {"map", 1, 0, O_MAP}, {"seeds", 1, 0, O_SEEDS}, {"init", 1, 0, O_INIT}, {"trials-csv", 1, 0, O_CSV},
        {"trials", 1, 0, O_TRIALS}, {"success", 1, 0, O_SUCCESS}, {"footprint", 1, 0, O_FOOT},
        {"step-cap", 1, 0, O_CAP}, {"eval-every", 1, 0, O_EVAL}, {"stop-when-converged", 1, 0, O_STOP},
        {"mistime", 1, 0, O_MIST}, {"alpha0", 1, 0, O_ALPHA0}, {"alpha-decay", 1, 0, O_ADECAY},
        {"epsilon0", 1, 0, O_EPS0}, {"epsilon-decay", 1, 0, O_EDECAY}, {"sample", 1, 0, O_SAMPLE},
        {"evals-csv", 1, 0, O_EVALS}, {"help", 0, 0, O_HELP}, {0, 0, 0, 0}};
    int c, ok = 1;
    while (ok && (c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
        switch (c) {
        case O_MAP: map_path = optarg; break;
        case O_EVALS: evals_path = optarg; break;
        case O_SEEDS: {
            char *dash = strchr(optarg, '-');
            if (dash) {
                *dash = '\0';
                ok = proc_parse_u64(prog, "seeds", optarg, &seed_lo) && proc_parse_u64(prog, "seeds", dash + 1, &seed_hi);
                if (ok && seed_hi < seed_lo) { fprintf(stderr, "%s: --seeds range is empty\n", prog); ok = 0; }
            } else {
                ok = proc_parse_u64(prog, "seeds", optarg, &seed_lo);
                seed_hi = seed_lo;
            }
            break;
        }
        case O_INIT:
            if (strcmp(optarg, "informed") == 0) { informed = 1; }
            else if (strcmp(optarg, "uninformed") == 0) { informed = 0; }
            else { fprintf(stderr, "%s: --init expects informed or uninformed\n", prog); ok = 0; }
            break;
        case O_CSV: csv_path = optarg; break;
        case O_TRIALS: ok = proc_parse_i64(prog, "trials", optarg, 1, 100000000, &trials); break;
        case O_SUCCESS: ok = proc_parse_double(prog, "success", optarg, 1e-6, 1.0, &wp.success_prob); break;
        case O_FOOT: ok = proc_parse_double(prog, "footprint", optarg, 0.01, 0.99, &wp.footprint); break;
        case O_CAP: ok = proc_parse_i64(prog, "step-cap", optarg, 1, 10000000, &step_cap); break;
        case O_EVAL: ok = proc_parse_i64(prog, "eval-every", optarg, 1, 100000000, &eval_every); break;
        case O_STOP: ok = proc_parse_i64(prog, "stop-when-converged", optarg, 0, 1000000, &stop_conv); break;
        case O_MIST:
            ok = proc_parse_double(prog, "mistime", optarg, -100, -1e-4, &wp.reward_mistime);
            wp.mistime_enabled = 1;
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
    rp.trials = (uint32_t)trials;
    rp.step_cap = (uint32_t)step_cap;
    rp.eval_every = (uint32_t)eval_every;
    rp.stop_when_converged = (uint32_t)stop_conv;
    sim_map_error_t merr;
    if (sim_map_load(map_path, &map, &merr) != SIM_MAP_OK) {
        char msg[600];
        sim_map_format_error(&merr, msg, sizeof msg);
        fprintf(stderr, "%s: %s\n", prog, msg);
        return 2;
    }
    if (map.hash != APQ_MAP_HASH) {
        fprintf(stderr, "%s: %s is not the map these robots were built for (%s)\n", prog, map_path, APQ_MAP_NAME);
        return 2;
    }
    char why[200];
    if (sim_world_init(&world, &map, &wp, why, sizeof why) != 0 || sim_run_check_params(&rp, why, sizeof why) != 0) {
        fprintf(stderr, "%s: %s\n", prog, why);
        return 2;
    }
    apq_params_t ap = {.alpha0 = (q16_16_t)lround(alpha0 * 65536.0), .alpha_decay_trials = (uint32_t)alpha_decay,
                       .epsilon0 = (q16_16_t)lround(epsilon0 * 65536.0),
                       .epsilon_decay_trials = (uint32_t)epsilon_decay, .sample_len = (uint8_t)sample,
                       .informed = (uint8_t)informed};
    for (uint64_t seed = seed_lo; seed <= seed_hi; seed++) {
        FILE *csv = NULL, *evals = NULL;
        if (evals_path && seed == seed_hi) {
            evals = fopen(evals_path, "w");
            if (!evals) { perror(evals_path); return 1; }
            fprintf(evals, "after_trial,solved,arrival_step_0,arrival_step_1,collisions,converged_trial,solved_streak\n");
        }
        if (csv_path && seed == seed_hi) {
            csv = fopen(csv_path, "w");
            if (!csv) { perror(csv_path); return 1; }
            fprintf(csv, "trial,steps,success,collisions,states_explored,reward_sum_0,reward_sum_1\n");
        }
        rp.seed = seed;
        for (unsigned r = 0; r < 2; r++) {
            if (apq_init(&agents[r], (uint8_t)r, &ap, rng_robot_seed(seed, r)) != APQ_OK) {
                fprintf(stderr, "%s: learning parameters rejected\n", prog);
                return 2;
            }
        }
        sim_run_start(&run, &world, &rp);
        double t0 = proc_now();
        uint64_t len_sum = 0;
        for (;;) {
            const apq_obs_t *obs = sim_run_observation(&run);
            uint8_t act[2] = {apq_step(&agents[0], obs), apq_step(&agents[1], obs)};
            if (obs->flags & APQ_FLAG_SHUTDOWN) { break; }
            sim_trial_summary_t ts;
            sim_eval_summary_t es;
            int ev = sim_run_advance(&run, act, &ts, &es);
            if ((ev & SIM_EVENT_EVAL) && evals) {
                fprintf(evals, "%d,%d,%d,%d,%d,%d,%d\n", es.after_trial, es.solved, es.arrival_step[0],
                        es.arrival_step[1], es.collisions, es.converged_trial, es.solved_streak);
            }
            if (ev & SIM_EVENT_TRIAL) {
                len_sum += (uint64_t)ts.steps;
                if (csv) {
                    fprintf(csv, "%d,%d,%d,%d,%d,%.6f,%.6f\n", ts.trial, ts.steps, ts.success, ts.collisions,
                            ts.states_explored, ts.reward_sum[0] / 65536.0, ts.reward_sum[1] / 65536.0);
                }
            }
        }
        double dt = proc_now() - t0;
        if (csv) { fclose(csv); }
        if (evals) { fclose(evals); }
        printf("%" PRIu64 " %u %u/%u %d %.2f %08x %08x %" PRIu64 " %.0f\n", seed, run.trials_done,
               run.states_explored, sim_run_states_total(&world), run.converged_trial,
               (double)len_sum / run.trials_done, (unsigned)apq_q_checksum(&agents[0]),
               (unsigned)apq_q_checksum(&agents[1]), run.steps_total, (double)run.steps_total / (dt > 0 ? dt : 1e-9));
        fflush(stdout);
    }
    return 0;
}
