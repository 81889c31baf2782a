/* float_baseline.c - THE BENCHMARK BASELINE, not part of the robots.
 *
 * Adaptive Play Q-learning written the plain way, for `make bench` to
 * measure the firmware core against: straightforward C with double-
 * precision values, a heap-allocated dense table, no tuning of any kind.
 * The same algorithm as firmware/apq.c (apq.h describes it): per robot a
 * joint Q table Q[s][own][other], a history of the other's last 8 actions
 * per joint state, Q updates with V(s') the best reply to the whole
 * history, epsilon-greedy best replies to a sample of 4 history entries,
 * alpha and epsilon schedules x0 * D / (D + t). It is driven by the same
 * world core (sim_run, sim_world) with the same parameters as the batch
 * runner, so it runs the same trials of the same world; its random draws
 * come from the same generator (rng.h), but its values are doubles, so its
 * runs are not bit-equal to the fixed-point robots' (nor meant to be).
 *
 * Uninformed robots only (Q starts at zero): the benchmark's case.
 *
 * usage: apq_float_baseline --map FILE [--seeds A[-B]] [--trials N]
 * Prints per seed: seed trials states_explored/total converged_trial
 *         mean_trial_length joint_steps steps_per_second uninformed
 * (the batch runner's line without the Q checksums), timing the step loop only. */
#define _POSIX_C_SOURCE 200809L
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "proc_params.h"
#include "proc_util.h"
#include "sim_run.h"

#define NA 4   /* actions */
#define HLEN 8 /* history length p */

typedef struct {
    int id;
    int cells;
    double *q;        /* [state][own][other] */
    int *hist;        /* [state][HLEN], newest first */
    int *hist_len;    /* [state] */
    rng_t rng;
    int have_prev, prev_action, prev_state;
} fagent_t;

/* The parameter table's defaults (proc/proc_params.c), set by main(). */
static double alpha0, epsilon0, gamma_;
static int alpha_decay, epsilon_decay, sample_len;
static sim_run_params_t run_defaults;

static double schedule(double x0, int decay, unsigned trial)
{
    return decay == 0 ? x0 : x0 * decay / (double)(decay + trial);
}

static void agent_init(fagent_t *a, int id, int cells, uint64_t seed)
{
    int states = cells * cells;
    a->id = id;
    a->cells = cells;
    a->q = malloc((size_t)states * NA * NA * sizeof(double));
    a->hist = malloc((size_t)states * HLEN * sizeof(int));
    a->hist_len = malloc((size_t)states * sizeof(int));
    if (!a->q || !a->hist || !a->hist_len) { fprintf(stderr, "out of memory\n"); exit(1); }
    /* Q = 0 and empty histories, written out (as apq_init does for its
     * table, so neither pays for first touching its memory in the timed loop) */
    for (int i = 0; i < states * NA * NA; i++) { a->q[i] = 0.0; }
    for (int i = 0; i < states * HLEN; i++) { a->hist[i] = 0; }
    for (int s = 0; s < states; s++) { a->hist_len[s] = 0; }
    rng_seed(&a->rng, seed);
    a->have_prev = 0;
}

static void counts_of(const fagent_t *a, int s, double counts[NA])
{
    int n = a->hist_len[s];
    for (int b = 0; b < NA; b++) { counts[b] = n == 0 ? 1.0 : 0.0; }
    for (int k = 0; k < n; k++) { counts[a->hist[s * HLEN + k]] += 1.0; }
}

static double value_of(const fagent_t *a, int s)
{
    double counts[NA], total = 0;
    counts_of(a, s, counts);
    for (int b = 0; b < NA; b++) { total += counts[b]; }
    double best = -1e300;
    for (int i = 0; i < NA; i++) {
        double eu = 0;
        for (int j = 0; j < NA; j++) { eu += a->q[(s * NA + i) * NA + j] * counts[j]; }
        if (eu > best) { best = eu; }
    }
    return best / total;
}

static int best_reply(fagent_t *a, int s, const double counts[NA], int random_ties)
{
    double eu[NA], best = -1e300;
    for (int i = 0; i < NA; i++) {
        eu[i] = 0;
        for (int j = 0; j < NA; j++) { eu[i] += a->q[(s * NA + i) * NA + j] * counts[j]; }
        if (eu[i] > best) { best = eu[i]; }
    }
    int ties[NA], n = 0;
    for (int i = 0; i < NA; i++) {
        if (eu[i] == best) { ties[n++] = i; }
    }
    if (n == 1 || !random_ties) { return ties[0]; }
    return ties[rng_below(&a->rng, (uint32_t)n)];
}

static int agent_step(fagent_t *a, const apq_obs_t *o)
{
    if (o->flags & APQ_FLAG_SHUTDOWN) { return APQ_ACTION_NONE; }
    int me = a->id, other = 1 - me;
    int s = o->pos[0] * a->cells + o->pos[1];
    int learning = o->mode == APQ_MODE_LEARN;
    if (learning && !(o->flags & APQ_FLAG_TRIAL_START) && a->have_prev) {
        double alpha = schedule(alpha0, alpha_decay, o->trial);
        double r = o->reward[me] / 65536.0;
        double target = (o->flags & APQ_FLAG_GOAL) ? r : r + gamma_ * value_of(a, s);
        double *q = &a->q[(a->prev_state * NA + a->prev_action) * NA + o->last_action[other]];
        *q += alpha * (target - *q);
        int *h = &a->hist[a->prev_state * HLEN];
        for (int k = HLEN - 1; k > 0; k--) { h[k] = h[k - 1]; }
        h[0] = o->last_action[other];
        if (a->hist_len[a->prev_state] < HLEN) { a->hist_len[a->prev_state]++; }
    }
    a->have_prev = 0;
    if (o->flags & APQ_FLAG_TRIAL_END) { return APQ_ACTION_NONE; }
    double counts[NA];
    int action;
    if (!learning) {
        counts_of(a, s, counts);
        return best_reply(a, s, counts, 0);
    }
    double eps = schedule(epsilon0, epsilon_decay, o->trial);
    if ((rng_next(&a->rng) >> 8) / 16777216.0 < eps) {
        action = (int)rng_below(&a->rng, NA);
    } else {
        int n = a->hist_len[s];
        if (n <= sample_len) {
            counts_of(a, s, counts);
        } else { /* sample_len entries without replacement */
            int idx[HLEN];
            for (int k = 0; k < n; k++) { idx[k] = k; }
            for (int b = 0; b < NA; b++) { counts[b] = 0; }
            for (int i = 0; i < sample_len; i++) {
                int j = i + (int)rng_below(&a->rng, (uint32_t)(n - i));
                int t = idx[i];
                idx[i] = idx[j];
                idx[j] = t;
                counts[a->hist[s * HLEN + idx[i]]] += 1.0;
            }
        }
        action = best_reply(a, s, counts, 1);
    }
    a->have_prev = 1;
    a->prev_state = s;
    a->prev_action = action;
    return action;
}

static sim_map_t map;
static sim_world_t world;
static sim_joint_t joint;
static sim_run_t run;

static void run_seed(uint64_t seed, long trials)
{
    int cells = map.width * map.height;
    static fagent_t agents[2];
    for (int r = 0; r < 2; r++) {
        agent_init(&agents[r], r, cells, rng_robot_seed(seed, (unsigned)r));
    }
    sim_run_params_t rp = run_defaults;
    rp.trials = (uint32_t)trials;
    rp.stop_when_converged = 0;
    rp.seed = seed;
    sim_run_start(&run, &world, &joint, &rp);
    double t0 = proc_now();
    uint64_t len_sum = 0;
    for (;;) {
        const apq_obs_t *obs = sim_run_observation(&run);
        uint8_t act[2] = {(uint8_t)agent_step(&agents[0], obs), (uint8_t)agent_step(&agents[1], obs)};
        if (obs->flags & APQ_FLAG_SHUTDOWN) { break; }
        sim_trial_summary_t ts;
        sim_eval_summary_t es;
        if (sim_run_advance(&run, act, &ts, &es) & SIM_EVENT_TRIAL) { len_sum += (uint64_t)ts.steps; }
    }
    double dt = proc_now() - t0;
    printf("%llu %u %u/%llu %d %.2f %llu %.0f uninformed\n", (unsigned long long)seed, run.trials_done,
           run.states_explored, (unsigned long long)sim_run_states_total(&world), run.converged_trial, (double)len_sum / run.trials_done,
           (unsigned long long)run.steps_total, (double)run.steps_total / (dt > 0 ? dt : 1e-9));
    fflush(stdout);
    for (int r = 0; r < 2; r++) {
        free(agents[r].q);
        free(agents[r].hist);
        free(agents[r].hist_len);
    }
}

int main(int argc, char **argv)
{
    const char *map_path = NULL;
    unsigned long long seed_a = 1, seed_b = 1;
    long trials = 3000;
    static const struct option opts[] = {{"map", 1, 0, 'm'}, {"seeds", 1, 0, 's'}, {"trials", 1, 0, 't'},
                                         {"help", 0, 0, 'h'}, {0, 0, 0, 0}};
    int c, n;
    char tail;
    while ((c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
        switch (c) {
        case 'm': map_path = optarg; break;
        case 's':
            n = sscanf(optarg, "%llu-%llu%c", &seed_a, &seed_b, &tail);
            if (n == 1) { seed_b = seed_a; }
            if ((n != 1 && n != 2) || seed_b < seed_a) {
                fprintf(stderr, "%s: --seeds expects A or A-B with A <= B, got '%s'\n", argv[0], optarg);
                return 2;
            }
            break;
        case 't': trials = strtol(optarg, NULL, 10); break;
        case 'h':
            printf("usage: %s --map FILE [--seeds A[-B]] [--trials N]\n"
                   "The benchmark's plain double-precision APQ baseline (bench/float_baseline.c):\n"
                   "two uninformed robots, the batch runner's world and default parameters.\n"
                   "Prints per seed: seed trials states_explored/total converged_trial\n"
                   "mean_trial_length joint_steps steps_per_second uninformed\n", argv[0]);
            return 0;
        default: fprintf(stderr, "Try '%s --help'.\n", argv[0]); return 2;
        }
    }
    if (!map_path || trials < 1 || trials > 100000000) {
        fprintf(stderr, "%s: --map FILE is required and --trials must be 1 to 100000000\n", argv[0]);
        return 2;
    }
    if (sim_map_load_or_report(argv[0], map_path, &map) != SIM_MAP_OK) { return 2; }
    proc_values_t defaults;
    proc_params_defaults(0, &defaults);
    alpha0 = defaults.v[PP_ALPHA0].real;
    epsilon0 = defaults.v[PP_EPSILON0].real;
    gamma_ = defaults.v[PP_GAMMA].real;
    alpha_decay = (int)defaults.v[PP_ALPHA_DECAY].i64;
    epsilon_decay = (int)defaults.v[PP_EPSILON_DECAY].i64;
    sample_len = (int)defaults.v[PP_SAMPLE].i64;
    proc_params_to_run(&defaults, &run_defaults);
    sim_world_params_t wp;
    proc_params_to_world(&defaults, &wp); /* the world apq_batch runs by default */
    char why[200];
    if (sim_world_init(&world, &map, &wp, why, sizeof why) != 0 ||
        sim_joint_solve(&world, 0, &joint, why, sizeof why) != 0) {
        fprintf(stderr, "%s: %s\n", argv[0], why);
        return 2;
    }
    for (unsigned long long seed = seed_a; seed <= seed_b; seed++) { run_seed(seed, trials); }
    return 0;
}
