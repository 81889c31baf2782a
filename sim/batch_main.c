/* batch_main.c - the same cores in one process, no LCM: fast runs for sweeps.
 *
 * The multi-process LCM system is the reference; this drives the identical
 * sim_run and apq_step calls in the identical order, so a run here gives the
 * same per-trial results and Q checksums as over LCM with the same seeds. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <getopt.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "apq.h"
#include "proc_util.h"
#include "sim_run.h"

static sim_map_t map;
static sim_world_t world;
static sim_run_t run;
static apq_agent_t agents[2];

typedef struct {
    int informed;
    uint64_t seed;
} run_spec_t;

typedef struct {
    const char *out_dir;       /* NULL: print result lines only */
    const char *trials_csv;    /* legacy single-file outputs */
    const char *evals_csv;
    int bins_per_decade;       /* > 0: DIR/<init>_s<seed>_bins.csv, log-spaced bins */
    int no_trial_rows;         /* 1: no DIR/<init>_s<seed>_trials.csv */
    int greedy_json;           /* 1: DIR/<init>_s<seed>_greedy.json after the run */
    apq_params_t robot;
    sim_run_params_t sim;
    sim_world_params_t world;
} batch_cfg_t;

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
            "  simulator options: --trials --success --footprint --step-cap --eval-every\n"
            "                     --stop-when-converged --mistime R\n"
            "  robot options:     --alpha0 --alpha-decay --epsilon0 --epsilon-decay --sample\n"
            "Prints one line per run: seed trials states_explored/total converged_trial\n"
            "mean_trial_length q_checksum0 q_checksum1 joint_steps steps_per_second init.\n"
            "A progress line goes to stderr every 2 s while runs are left.\n",
            prog, APQ_MAP_NAME);
}

static FILE *open_out_ext(const char *dir, const char *init, uint64_t seed, const char *what, const char *ext,
                          char *name, size_t size)
{
    snprintf(name, size, "%s_s%" PRIu64 "_%s.%s", init, seed, what, ext);
    char path[1200];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "w");
    if (!f) { fprintf(stderr, "apq_batch: cannot write %s: %s\n", path, strerror(errno)); }
    return f;
}

static FILE *open_out(const char *dir, const char *init, uint64_t seed, const char *what, char *name, size_t size)
{
    return open_out_ext(dir, init, seed, what, "csv", name, size);
}

/* ---- --bins: the learning trials in log-spaced bins ---------------------- */
typedef struct {
    FILE *f;
    int per_decade;
    int k;                     /* index of the current bin */
    int32_t first, last;       /* its first and last trial (1-based) */
    int32_t n, max_steps, successes, collisions;
    uint64_t steps, learning_steps;
} bins_t;

/* Bin k holds the trials from ceil(10^(k/N)) on (at least one trial a bin). */
static void bins_next(bins_t *b)
{
    b->k++;
    b->first = b->last + 1;
    int32_t next = (int32_t)ceil(pow(10.0, (double)(b->k + 1) / b->per_decade) - 1e-9);
    b->last = next > b->first ? next - 1 : b->first;
    b->n = b->max_steps = b->successes = b->collisions = 0;
    b->steps = 0;
}

static void bins_start(bins_t *b, FILE *f, int per_decade)
{
    memset(b, 0, sizeof *b);
    b->f = f;
    b->per_decade = per_decade;
    b->k = -1;
    bins_next(b);
    fprintf(f, "first_trial,last_trial,trials,mean_steps,max_steps,successes,collisions,states_explored,"
               "learning_steps\n");
}

static void bins_flush(bins_t *b, int32_t states_explored)
{
    if (b->n == 0) { return; }
    fprintf(b->f, "%d,%d,%d,%.17g,%d,%d,%d,%d,%" PRIu64 "\n", b->first, b->first + b->n - 1, b->n,
            (double)b->steps / b->n, b->max_steps, b->successes, b->collisions, states_explored, b->learning_steps);
    bins_next(b);
}

static void bins_add(bins_t *b, const sim_trial_summary_t *ts)
{
    b->n++;
    b->steps += (uint64_t)ts->steps;
    b->learning_steps += (uint64_t)ts->steps;
    if (ts->steps > b->max_steps) { b->max_steps = ts->steps; }
    b->successes += ts->success;
    b->collisions += ts->collisions;
    if (ts->trial >= b->last) { bins_flush(b, ts->states_explored); }
}

/* ---- --greedy-json: the learned greedy joint trajectories ---------------- */
/* A robot's evaluation-mode choice in joint state s (the whole history, ties
 * to the lowest action: what apq_step does in an evaluation) and the expected
 * utility of each of its actions against that history. Reads the agent only. */
static uint8_t greedy_action(const apq_agent_t *ag, uint32_t s, double eu[APQ_NUM_ACTIONS], uint32_t *hist_len)
{
    uint32_t counts[APQ_NUM_ACTIONS];
    uint32_t total = apq_history_counts(ag, s, counts);
    for (int a = 0; a < APQ_NUM_ACTIONS; a++) {
        int64_t sum = 0;
        for (int b = 0; b < APQ_NUM_ACTIONS; b++) { sum += (int64_t)apq_q_load(ag->q[s][a][b]) * counts[b]; }
        eu[a] = (double)sum / total / 65536.0;
    }
    *hist_len = ag->hist_len[s];
    return apq_best_reply(ag, s, counts, NULL);
}

/* From the starts, both robots greedy, every move succeeding except robot
 * `delayed`'s at step `fail_step` (delayed < 0: none), until both are at
 * their goals or `cap` steps. */
static void greedy_trajectory(FILE *f, int delayed, int fail_step, int cap)
{
    uint16_t pos[2] = {map.start[0], map.start[1]};
    int arrival[2] = {-1, -1}, t = 0, collisions = 0, bumps[2] = {0, 0};
    if (delayed < 0) { fprintf(f, "    {\"delayed_robot\": null, \"failed_step\": null, \"steps\": ["); }
    else { fprintf(f, "    {\"delayed_robot\": %d, \"failed_step\": %d, \"steps\": [", delayed, fail_step); }
    for (; t < cap && !(pos[0] == map.goal[0] && pos[1] == map.goal[1]); t++) {
        uint32_t s = apq_joint_state(pos[0], pos[1]);
        uint8_t act[2];
        double eu[2][APQ_NUM_ACTIONS];
        uint32_t hl[2];
        for (int r = 0; r < 2; r++) { act[r] = greedy_action(&agents[r], s, eu[r], &hl[r]); }
        uint8_t success[2] = {1, 1};
        if (delayed >= 0 && t == fail_step) { success[delayed] = 0; }
        sim_step_result_t res;
        sim_world_outcome(&world, pos, act, success, &res);
        fprintf(f, "%s\n      {\"step\": %d, \"pos\": [%u, %u], \"action\": [%u, %u], \"eu\": [", t ? "," : "", t,
                pos[0], pos[1], act[0], act[1]);
        for (int r = 0; r < 2; r++) {
            fprintf(f, "%s[%.8g, %.8g, %.8g, %.8g]", r ? ", " : "", eu[r][0], eu[r][1], eu[r][2], eu[r][3]);
        }
        fprintf(f, "], \"history_len\": [%u, %u], \"next\": [%u, %u], \"failed\": [%u, %u], \"bumped\": [%u, %u], "
                   "\"collided\": %u, \"reward\": [%.8g, %.8g]}",
                hl[0], hl[1], res.next[0], res.next[1], res.failed[0], res.failed[1], res.bumped[0], res.bumped[1],
                res.collided, res.reward[0] / 65536.0, res.reward[1] / 65536.0);
        collisions += res.collided;
        for (int r = 0; r < 2; r++) {
            bumps[r] += res.bumped[r];
            if (arrival[r] < 0 && res.next[r] == map.goal[r]) { arrival[r] = t + 1; }
            pos[r] = res.next[r];
        }
    }
    fprintf(f, "],\n     \"final_pos\": [%u, %u], \"arrival_step\": [%d, %d], \"bumps\": [%d, %d], "
               "\"collisions\": %d, \"at_goals\": %s}",
            pos[0], pos[1], arrival[0], arrival[1], bumps[0], bumps[1], collisions,
            pos[0] == map.goal[0] && pos[1] == map.goal[1] ? "true" : "false");
}

static int write_greedy(const batch_cfg_t *cfg, const char *init, uint64_t seed)
{
    char name[300];
    FILE *f = open_out_ext(cfg->out_dir, init, seed, "greedy", "json", name, sizeof name);
    if (!f) { return 1; }
    int shortest = world.shortest[0] > world.shortest[1] ? world.shortest[0] : world.shortest[1];
    int cap = 2 * shortest + 8;
    fprintf(f, "{\"map\": \"%s\", \"init\": \"%s\", \"seed\": %" PRIu64 ", \"width\": %d, \"height\": %d, "
               "\"start\": [%u, %u], \"goal\": [%u, %u], \"shortest\": [%d, %d], \"step_cap\": %d,\n"
               " \"reward_mistime\": ",
            map.name, init, seed, map.width, map.height, map.start[0], map.start[1], map.goal[0], map.goal[1],
            world.shortest[0], world.shortest[1], cap);
    if (cfg->world.mistime_enabled) { fprintf(f, "%.17g", cfg->world.reward_mistime); }
    else { fprintf(f, "null"); }
    fprintf(f, ",\n \"actions\": \"NSWE\",\n \"trajectories\": [\n");
    greedy_trajectory(f, -1, -1, cap);
    for (int r = 0; r < 2; r++) {
        for (int k = 0; k < world.shortest[r]; k++) {
            fprintf(f, ",\n");
            greedy_trajectory(f, r, k, cap);
        }
    }
    fprintf(f, "\n]}\n");
    if (fclose(f) != 0) {
        fprintf(stderr, "apq_batch: cannot write %s/%s\n", cfg->out_dir, name);
        return 1;
    }
    return 0;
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
    FILE *csv = NULL, *evals = NULL, *bins_f = NULL;
    bins_t bins;
    if (cfg->out_dir) {
        if (!cfg->no_trial_rows) { csv = open_out(cfg->out_dir, init, spec->seed, "trials", trials_name, sizeof trials_name); }
        evals = open_out(cfg->out_dir, init, spec->seed, "evals", evals_name, sizeof evals_name);
        if ((!csv && !cfg->no_trial_rows) || !evals) { return 1; }
        if (cfg->bins_per_decade > 0) {
            if (!(bins_f = open_out(cfg->out_dir, init, spec->seed, "bins", bins_name, sizeof bins_name))) { return 1; }
            bins_start(&bins, bins_f, cfg->bins_per_decade);
        }
    } else if (is_last) {
        if (cfg->trials_csv && !(csv = fopen(cfg->trials_csv, "w"))) { perror(cfg->trials_csv); return 1; }
        if (cfg->evals_csv && !(evals = fopen(cfg->evals_csv, "w"))) { perror(cfg->evals_csv); return 1; }
    }
    /* Same columns as the host tools' tables decoded from LCM logs. */
    if (csv) { fprintf(csv, "trial,steps,success,collisions,states_explored,reward_sum_0,reward_sum_1,seq\n"); }
    if (evals) {
        fprintf(evals, "after_trial,solved,arrival_step_0,arrival_step_1,shortest_0,shortest_1,collisions,"
                       "converged_trial,solved_streak\n");
    }
    for (unsigned r = 0; r < 2; r++) {
        if (apq_init(&agents[r], (uint8_t)r, &ap, rng_robot_seed(spec->seed, r)) != APQ_OK) {
            fprintf(stderr, "apq_batch: learning parameters rejected\n");
            return 2;
        }
    }
    uint32_t *steps = malloc(sizeof(uint32_t) * rp.trials); /* host-side bookkeeping, not the core */
    if (!steps) { fprintf(stderr, "apq_batch: out of memory\n"); return 1; }
    sim_run_start(&run, &world, &rp);
    double t0 = proc_now();
    uint64_t len_sum = 0;
    int64_t seq = 0; /* numbered exactly like the LCM simulator's steps */
    int n_evals = 0, n_solved = 0;
    for (;;) {
        const apq_obs_t *obs = sim_run_observation(&run);
        seq++;
        uint8_t act[2] = {apq_step(&agents[0], obs), apq_step(&agents[1], obs)};
        if (obs->flags & APQ_FLAG_SHUTDOWN) { break; }
        sim_trial_summary_t ts;
        sim_eval_summary_t es;
        int ev = sim_run_advance(&run, act, &ts, &es);
        if (ev & SIM_EVENT_EVAL) {
            n_evals++;
            n_solved += es.solved;
            if (evals) {
                fprintf(evals, "%d,%d,%d,%d,%d,%d,%d,%d,%d\n", es.after_trial, es.solved, es.arrival_step[0],
                        es.arrival_step[1], es.shortest[0], es.shortest[1], es.collisions, es.converged_trial,
                        es.solved_streak);
            }
        }
        if (ev & SIM_EVENT_TRIAL) {
            len_sum += (uint64_t)ts.steps;
            steps[ts.trial - 1] = (uint32_t)ts.steps;
            if (bins_f) { bins_add(&bins, &ts); }
            if (csv) {
                fprintf(csv, "%d,%d,%d,%d,%d,%.17g,%.17g,%" PRId64 "\n", ts.trial, ts.steps, ts.success,
                        ts.collisions, ts.states_explored, ts.reward_sum[0] / 65536.0, ts.reward_sum[1] / 65536.0,
                        seq);
            }
        }
    }
    double dt = proc_now() - t0;
    int bad = 0;
    if (bins_f) {
        bins_flush(&bins, (int32_t)run.states_explored);
        bad |= fclose(bins_f) != 0;
    }
    if (cfg->out_dir && cfg->greedy_json) { bad |= write_greedy(cfg, init, spec->seed); }
    if (csv) { bad |= fclose(csv) != 0; }
    if (evals) { bad |= fclose(evals) != 0; }
    if (bad) { fprintf(stderr, "apq_batch: write error in %s\n", cfg->out_dir ? cfg->out_dir : "csv output"); }
    uint32_t n = run.trials_done;
    uint32_t last_k = (n + 9) / 10; /* the last 10% of the trials, at least one */
    uint64_t tail = 0;
    for (uint32_t i = n - last_k; i < n; i++) { tail += steps[i]; }
    free(steps);
    unsigned sum0 = (unsigned)apq_q_checksum(&agents[0]), sum1 = (unsigned)apq_q_checksum(&agents[1]);
    char line[300];
    snprintf(line, sizeof line, "%" PRIu64 " %u %u/%u %d %.2f %08x %08x %" PRIu64 " %.0f %s\n", spec->seed, n,
             run.states_explored, sim_run_states_total(&world), run.converged_trial, (double)len_sum / n, sum0, sum1,
             run.steps_total, (double)run.steps_total / (dt > 0 ? dt : 1e-9), init);
    fputs(line, stdout);
    fflush(stdout);
    if (json) {
        const char *csv_q = cfg->no_trial_rows ? "" : "\"", *csv_name = cfg->no_trial_rows ? "null" : trials_name;
        char conv[24];
        if (run.converged_trial >= 0) { snprintf(conv, sizeof conv, "%d", run.converged_trial); }
        else { snprintf(conv, sizeof conv, "null"); }
        snprintf(json, json_size,
                 "{\"init\": \"%s\", \"map\": \"%s\", \"seed\": %" PRIu64 ", \"trials\": %u, "
                 "\"states_explored\": %u, \"states_total\": %u, \"converged_trial\": %s, "
                 "\"mean_trial_length\": %.17g, \"final_mean_trial_length\": %.17g, "
                 "\"q_checksums\": [\"%08x\", \"%08x\"], \"status\": \"finished\", \"message\": \"\", "
                 "\"runner\": \"batch\", \"run_id\": null, \"steps_total\": %" PRIu64 ", \"wall_seconds\": %.6f, "
                 "\"evaluations\": %d, \"evaluations_solved\": %d, \"missing_trial_records\": 0, "
                 "\"params\": {\"alpha0\": %.17g, \"alpha_decay\": %u, \"epsilon0\": %.17g, \"epsilon_decay\": %u, "
                 "\"sample\": %u, \"history_len\": %d, \"gamma\": %.17g, \"success\": %.17g, \"footprint\": %.17g, "
                 "\"eval_every\": %u, \"step_cap\": %u, \"trials_requested\": %u, \"stop_when_converged\": %u, "
                 "\"reward_step\": %.17g, \"reward_collision\": %.17g, \"reward_mistime\": %.17g}, "
                 "\"log\": null, \"trials_csv\": %s%s%s, \"evals_csv\": \"%s\"}",
                 init, map.name, spec->seed, n, run.states_explored, sim_run_states_total(&world), conv,
                 (double)len_sum / n, (double)tail / last_k, sum0, sum1, run.steps_total, dt, n_evals, n_solved,
                 ap.alpha0 / 65536.0, ap.alpha_decay_trials, ap.epsilon0 / 65536.0, ap.epsilon_decay_trials,
                 ap.sample_len, APQ_HISTORY_LEN, APQ_GAMMA_Q16 / 65536.0, cfg->world.success_prob,
                 cfg->world.footprint, rp.eval_every, rp.step_cap, rp.trials, rp.stop_when_converged,
                 world.reward_step_q16 / 65536.0, world.reward_collision_q16 / 65536.0,
                 cfg->world.mistime_enabled ? world.reward_mistime_q16 / 65536.0 : 0.0, csv_q, csv_name, csv_q,
                 evals_name);
    }
    return bad;
}

#define JSON_RECORD_MAX 4096

static int write_part(const char *dir, size_t idx, const char *json)
{
    char path[1200];
    snprintf(path, sizeof path, "%s/.part-%06zu.json", dir, idx);
    FILE *f = fopen(path, "w");
    if (!f) { return 1; }
    fputs(json, f);
    return fclose(f) != 0;
}

/* Gather the workers' records, in run order, into DIR/summary.json. */
static int write_summary(const char *dir, size_t nruns)
{
    char path[1200], tmp[1200];
    snprintf(path, sizeof path, "%s/summary.json", dir);
    snprintf(tmp, sizeof tmp, "%s/summary.json.tmp", dir);
    FILE *out = fopen(tmp, "w");
    if (!out) { fprintf(stderr, "apq_batch: cannot write %s: %s\n", tmp, strerror(errno)); return 1; }
    fprintf(out, "{\"generated_by\": \"apq_batch\", \"map\": \"%s\", \"runs\": [\n", map.name);
    for (size_t i = 0; i < nruns; i++) {
        char part[1200], rec[JSON_RECORD_MAX];
        snprintf(part, sizeof part, "%s/.part-%06zu.json", dir, i);
        FILE *f = fopen(part, "r");
        size_t len = f ? fread(rec, 1, sizeof rec - 1, f) : 0;
        if (f) { fclose(f); }
        if (!f || len == 0) { fprintf(stderr, "apq_batch: run %zu left no record\n", i); fclose(out); return 1; }
        rec[len] = '\0';
        fprintf(out, "  %s%s\n", rec, i + 1 < nruns ? "," : "");
        remove(part);
    }
    fprintf(out, "]}\n");
    if (fclose(out) != 0 || rename(tmp, path) != 0) { fprintf(stderr, "apq_batch: cannot write %s\n", path); return 1; }
    return 0;
}

static int run_worker(const batch_cfg_t *cfg, const run_spec_t *specs, size_t nruns, size_t first, size_t stride,
                      int progress_fd)
{
    static char json[JSON_RECORD_MAX];
    for (size_t i = first; i < nruns; i += stride) {
        int rc = run_one(cfg, &specs[i], i + 1 == nruns, cfg->out_dir ? json : NULL, sizeof json);
        if (rc) { return rc; }
        if (cfg->out_dir && write_part(cfg->out_dir, i, json)) {
            fprintf(stderr, "apq_batch: cannot write a record in %s\n", cfg->out_dir);
            return 1;
        }
        if (progress_fd >= 0 && write(progress_fd, "x", 1) != 1) { return 1; }
    }
    return 0;
}

int main(int argc, char **argv)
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
           O_HELP };
    static const struct option opts[] = {
        {"map", 1, 0, O_MAP}, {"seeds", 1, 0, O_SEEDS}, {"init", 1, 0, O_INIT}, {"trials-csv", 1, 0, O_CSV},
        {"trials", 1, 0, O_TRIALS}, {"success", 1, 0, O_SUCCESS}, {"footprint", 1, 0, O_FOOT},
        {"step-cap", 1, 0, O_CAP}, {"eval-every", 1, 0, O_EVAL}, {"stop-when-converged", 1, 0, O_STOP},
        {"mistime", 1, 0, O_MIST}, {"alpha0", 1, 0, O_ALPHA0}, {"alpha-decay", 1, 0, O_ADECAY},
        {"epsilon0", 1, 0, O_EPS0}, {"epsilon-decay", 1, 0, O_EDECAY}, {"sample", 1, 0, O_SAMPLE},
        {"evals-csv", 1, 0, O_EVALS}, {"jobs", 1, 0, O_JOBS}, {"out", 1, 0, O_OUT}, {"bins", 1, 0, O_BINS},
        {"no-trial-rows", 0, 0, O_NOROWS}, {"greedy-json", 0, 0, O_GREEDY}, {"help", 0, 0, O_HELP},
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
    if (!cfg.out_dir && (cfg.bins_per_decade || cfg.no_trial_rows || cfg.greedy_json)) {
        fprintf(stderr, "%s: --bins, --no-trial-rows and --greedy-json need --out DIR\n", prog);
        return 2;
    }
    rp.trials = (uint32_t)trials;
    rp.step_cap = (uint32_t)step_cap;
    rp.eval_every = (uint32_t)eval_every;
    rp.stop_when_converged = (uint32_t)stop_conv;
    cfg.sim = rp;
    if (sim_map_load_or_report(prog, map_path, &map) != SIM_MAP_OK) { return 2; }
    if (map.hash != APQ_MAP_HASH) {
        fprintf(stderr, "%s: %s is not the map these robots were built for (%s)\n", prog, map_path, APQ_MAP_NAME);
        return 2;
    }
    char why[200];
    if (sim_world_init(&world, &map, &cfg.world, why, sizeof why) != 0 ||
        sim_run_check_params(&rp, why, sizeof why) != 0) {
        fprintf(stderr, "%s: %s\n", prog, why);
        return 2;
    }
    cfg.robot = (apq_params_t){.alpha0 = (q16_16_t)lround(alpha0 * 65536.0),
                               .alpha_decay_trials = (uint32_t)alpha_decay,
                               .epsilon0 = (q16_16_t)lround(epsilon0 * 65536.0),
                               .epsilon_decay_trials = (uint32_t)epsilon_decay, .sample_len = (uint8_t)sample,
                               .informed = 1};
    if (apq_params_check(&cfg.robot) != APQ_OK) { fprintf(stderr, "%s: learning parameters rejected\n", prog); return 2; }
    if (cfg.out_dir && mkdir(cfg.out_dir, 0777) != 0 && errno != EEXIST) {
        fprintf(stderr, "%s: cannot create %s: %s\n", prog, cfg.out_dir, strerror(errno));
        return 1;
    }

    size_t nseeds = (size_t)(seed_hi - seed_lo + 1), nruns = 0;
    run_spec_t *specs = calloc(nseeds * 2, sizeof *specs);
    if (!specs) { fprintf(stderr, "%s: out of memory\n", prog); return 1; }
    for (int informed = 0; informed <= 1; informed++) {
        if (!(init_mask & (1 << informed))) { continue; }
        for (uint64_t sd = seed_lo; sd <= seed_hi; sd++) { specs[nruns++] = (run_spec_t){informed, sd}; }
    }
    if ((size_t)jobs > nruns) { jobs = (int64_t)nruns; }
    int rc = 0;
    if (jobs <= 1) {
        rc = run_worker(&cfg, specs, nruns, 0, 1, -1);
    } else {
        int fds[2];
        if (pipe(fds) != 0) { perror("pipe"); return 1; }
        pid_t *pids = calloc((size_t)jobs, sizeof *pids);
        fflush(stdout);
        for (int64_t w = 0; w < jobs; w++) {
            pids[w] = fork();
            if (pids[w] < 0) { perror("fork"); return 1; }
            if (pids[w] == 0) {
                close(fds[0]);
                _exit(run_worker(&cfg, specs, nruns, (size_t)w, (size_t)jobs, fds[1]));
            }
        }
        close(fds[1]);
        double t0 = proc_now(), next = t0 + 2;
        size_t done = 0;
        char b;
        while (read(fds[0], &b, 1) == 1) {
            done++;
            double now = proc_now();
            if (now >= next && done < nruns) {
                double per = (now - t0) / (double)done;
                fprintf(stderr, "batch: %zu/%zu runs done, %zu left, %.1f s elapsed, ~%.0f s left\n", done, nruns,
                        nruns - done, now - t0, per * (double)(nruns - done));
                next = now + 2;
            }
        }
        for (int64_t w = 0; w < jobs; w++) {
            int st;
            if (waitpid(pids[w], &st, 0) < 0 || !WIFEXITED(st) || WEXITSTATUS(st) != 0) {
                fprintf(stderr, "%s: worker %" PRId64 " failed\n", prog, w);
                rc = 1;
            }
        }
        free(pids);
    }
    if (rc == 0 && cfg.out_dir) { rc = write_summary(cfg.out_dir, nruns); }
    free(specs);
    return rc;
}
