/* batch_out.c - what a batch run writes: the CSV tables, --bins,
 * --greedy-json, its summary.json record, and the gathered summary.json. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "batch.h"
#include "sim_json.h"

/* "name_0,name_1,...": a per-robot column for each of the map's robots (for
 * two robots the tables' columns as they always were). */
static void robot_columns(FILE *f, const char *name)
{
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) { fprintf(f, "%s_%d,", name, r); }
}

static void int_cells(FILE *f, const int32_t *v)
{
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) { fprintf(f, ",%d", (int)v[r]); }
}

FILE *batch_open_out(const char *dir, const char *init, uint64_t seed, const char *what, const char *ext,
                     char *name, size_t size)
{
    snprintf(name, size, "%s_s%" PRIu64 "_%s.%s", init, seed, what, ext);
    char path[1200];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "w");
    if (!f) { fprintf(stderr, "apq_batch: cannot write %s: %s\n", path, strerror(errno)); }
    return f;
}

/* ---- the tables: the columns of the host tools' tables decoded from LCM logs ---- */
void batch_trials_header(FILE *f)
{
    fprintf(f, "trial,steps,success,collisions,states_explored,");
    robot_columns(f, "reward_sum");
    fprintf(f, "seq\n");
}

void batch_trial_row(FILE *f, const sim_trial_summary_t *ts, int64_t seq)
{
    fprintf(f, "%d,%d,%d,%d,%d,", ts->trial, ts->steps, ts->success, ts->collisions, ts->states_explored);
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) { fprintf(f, "%.17g,", ts->reward_sum[r] / 65536.0); }
    fprintf(f, "%" PRId64 "\n", seq);
}

void batch_trace_header(FILE *f, int num_robots)
{
    fprintf(f, "trial,mode,step");
    for (int r = 0; r < num_robots; r++) { fprintf(f, ",action_%d", r); }
    for (int r = 0; r < num_robots; r++) { fprintf(f, ",pos_%d", r); }
    for (int r = 0; r < num_robots; r++) { fprintf(f, ",reward_q16_%d", r); }
    fprintf(f, ",collided\n");
}

void batch_trace_row(FILE *f, const apq_obs_t *answered, const uint8_t *action, const sim_run_t *run, int collided)
{
    const int n = run->world->map.num_robots;
    fprintf(f, "%u,%s,%u", (unsigned)answered->trial, answered->mode == APQ_MODE_LEARN ? "learn" : "eval",
            (unsigned)run->steps_in_trial);
    for (int r = 0; r < n; r++) { fprintf(f, ",%u", (unsigned)action[r]); }
    for (int r = 0; r < n; r++) { fprintf(f, ",%u", (unsigned)run->obs.pos[r]); }
    for (int r = 0; r < n; r++) { fprintf(f, ",%d", (int)run->obs.reward[r]); }
    fprintf(f, ",%d\n", collided);
}

void batch_evals_header(FILE *f, int stochastic)
{
    fprintf(f, "after_trial,solved,");
    robot_columns(f, "arrival_step");
    robot_columns(f, "shortest");
    fprintf(f, "collisions,converged_trial,solved_streak,steps,cap,arrival_sum,optimal_sum,optimal_makespan,nash");
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) { fprintf(f, ",best_response_%d", r); }
    if (stochastic) { sim_verdict_csv_header(f, APQ_NUM_ROBOTS); }
    fputc('\n', f);
}

void batch_eval_row(FILE *f, const sim_eval_summary_t *es, const sim_joint_nash_t *nash, const sim_game_eval_t *verdict)
{
    fprintf(f, "%d,%d", es->after_trial, es->solved);
    int_cells(f, es->arrival_step);
    int_cells(f, es->shortest);
    fprintf(f, ",%d,%d,%d,%d,%d,%d,%d,%d", es->collisions, es->converged_trial, es->solved_streak, es->steps,
            es->cap, es->arrival_sum, es->optimal_sum, es->optimal_makespan);
    if (nash) {
        fprintf(f, ",%d", nash->nash);
        int_cells(f, nash->best_response);
    } else {
        /* not checked (a map of more than two robots): empty cells, not a verdict */
        for (int r = 0; r <= APQ_NUM_ROBOTS; r++) { fputc(',', f); }
    }
    if (verdict) { sim_verdict_csv_cells(f, verdict); }
    fputc('\n', f);
}

/* ---- --bins: the learning trials in log-spaced bins ---------------------- */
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

void bins_start(bins_t *b, FILE *f, int per_decade)
{
    memset(b, 0, sizeof *b);
    b->f = f;
    b->per_decade = per_decade;
    b->k = -1;
    bins_next(b);
    fprintf(f, "first_trial,last_trial,trials,mean_steps,max_steps,successes,collisions,states_explored,"
               "learning_steps\n");
}

void bins_flush(bins_t *b, int32_t states_explored)
{
    if (b->n == 0) { return; }
    fprintf(b->f, "%d,%d,%d,%.17g,%d,%d,%d,%d,%" PRIu64 "\n", b->first, b->first + b->n - 1, b->n,
            (double)b->steps / b->n, b->max_steps, b->successes, b->collisions, states_explored, b->learning_steps);
    bins_next(b);
}

void bins_add(bins_t *b, const sim_trial_summary_t *ts)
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
 * utility of each of its actions against that history. Reads the agent only,
 * through apq.h's accessors, so either Q store (QSTORE) serves. */
static uint8_t greedy_action(const apq_agent_t *ag, apq_state_t s, double eu[APQ_NUM_ACTIONS], uint32_t *hist_len)
{
    int64_t sum[APQ_NUM_ACTIONS];
    uint32_t total;
    const uint8_t action = apq_greedy_explain(ag, s, sum, &total, hist_len);
    for (int a = 0; a < APQ_NUM_ACTIONS; a++) { eu[a] = (double)sum[a] / total / 65536.0; }
    return action;
}

/* JSON arrays of one value per robot: "[v0, v1, ...]". */
static void json_cells(FILE *f, const uint16_t *v)
{
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) { fprintf(f, "%s%u", r ? ", " : "[", v[r]); }
    fputc(']', f);
}

static void json_bytes(FILE *f, const uint8_t *v)
{
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) { fprintf(f, "%s%u", r ? ", " : "[", v[r]); }
    fputc(']', f);
}

static void json_ints(FILE *f, const int *v)
{
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) { fprintf(f, "%s%d", r ? ", " : "[", v[r]); }
    fputc(']', f);
}

static void json_u32s(FILE *f, const uint32_t *v)
{
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) { fprintf(f, "%s%u", r ? ", " : "[", v[r]); }
    fputc(']', f);
}

/* The map's starts, goals and solo shortest paths, as the JSON files give them. */
static void json_map_robots(FILE *f, const sim_world_t *world)
{
    const sim_map_t *m = &world->map;
    fputs("\"start\": ", f);
    json_cells(f, m->start);
    fputs(", \"goal\": ", f);
    json_cells(f, m->goal);
    fputs(", \"shortest\": ", f);
    json_ints(f, world->shortest);
}

static int at_goals(const sim_map_t *m, const uint16_t pos[APQ_MAX_ROBOTS])
{
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) {
        if (pos[r] != m->goal[r]) { return 0; }
    }
    return 1;
}

/* From the starts, both robots greedy, every move succeeding except robot
 * `delayed`'s at step `fail_step` (delayed < 0: none), until both are at
 * their goals or `cap` steps. */
static void greedy_trajectory(FILE *f, const sim_world_t *world, const apq_agent_t agents[APQ_NUM_ROBOTS],
                              int delayed, int fail_step, int cap)
{
    const sim_map_t *m = &world->map;
    uint16_t pos[APQ_MAX_ROBOTS] = {0};
    int arrival[APQ_NUM_ROBOTS], t = 0, collisions = 0, bumps[APQ_NUM_ROBOTS];
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) {
        pos[r] = m->start[r];
        arrival[r] = -1;
        bumps[r] = 0;
    }
    if (delayed < 0) { fprintf(f, "    {\"delayed_robot\": null, \"failed_step\": null, \"steps\": ["); }
    else { fprintf(f, "    {\"delayed_robot\": %d, \"failed_step\": %d, \"steps\": [", delayed, fail_step); }
    for (; t < cap && !at_goals(m, pos); t++) {
        const apq_state_t s = apq_state_of(pos);
        uint8_t act[APQ_MAX_ROBOTS] = {0}, success[APQ_MAX_ROBOTS] = {0};
        double eu[APQ_NUM_ROBOTS][APQ_NUM_ACTIONS];
        uint32_t hl[APQ_NUM_ROBOTS];
        for (int r = 0; r < APQ_NUM_ROBOTS; r++) {
            act[r] = greedy_action(&agents[r], s, eu[r], &hl[r]);
            success[r] = 1;
        }
        if (delayed >= 0 && t == fail_step) { success[delayed] = 0; }
        sim_step_result_t res;
        sim_world_outcome(world, pos, act, success, &res);
        fprintf(f, "%s\n      {\"step\": %d, \"pos\": ", t ? "," : "", t);
        json_cells(f, pos);
        fputs(", \"action\": ", f);
        json_bytes(f, act);
        fputs(", \"eu\": [", f);
        for (int r = 0; r < APQ_NUM_ROBOTS; r++) {
            fprintf(f, "%s[%.8g, %.8g, %.8g, %.8g]", r ? ", " : "", eu[r][0], eu[r][1], eu[r][2], eu[r][3]);
        }
        fputs("], \"history_len\": ", f);
        json_u32s(f, hl);
        fputs(", \"next\": ", f);
        json_cells(f, res.next);
        fputs(", \"failed\": ", f);
        json_bytes(f, res.failed);
        fputs(", \"bumped\": ", f);
        json_bytes(f, res.bumped);
        fprintf(f, ", \"collided\": %u, \"reward\": [", res.collided);
        for (int r = 0; r < APQ_NUM_ROBOTS; r++) { fprintf(f, "%s%.8g", r ? ", " : "", res.reward[r] / 65536.0); }
        fputs("]}", f);
        collisions += res.collided;
        for (int r = 0; r < APQ_NUM_ROBOTS; r++) {
            bumps[r] += res.bumped[r];
            if (arrival[r] < 0 && res.next[r] == m->goal[r]) { arrival[r] = t + 1; }
            pos[r] = res.next[r];
        }
    }
    fputs("],\n     \"final_pos\": ", f);
    json_cells(f, pos);
    fputs(", \"arrival_step\": ", f);
    json_ints(f, arrival);
    fputs(", \"bumps\": ", f);
    json_ints(f, bumps);
    fprintf(f, ", \"collisions\": %d, \"at_goals\": %s}", collisions, at_goals(m, pos) ? "true" : "false");
}

int batch_write_greedy(const batch_cfg_t *cfg, const sim_world_t *world, const apq_agent_t agents[APQ_NUM_ROBOTS],
                       const char *init, uint64_t seed)
{
    const sim_map_t *m = &world->map;
    char name[300];
    FILE *f = batch_open_out(cfg->out_dir, init, seed, "greedy", "json", name, sizeof name);
    if (!f) { return 1; }
    int shortest = 0;
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) {
        if (world->shortest[r] > shortest) { shortest = world->shortest[r]; }
    }
    int cap = 2 * shortest + 8;
    fprintf(f, "{\"map\": \"%s\", \"init\": \"%s\", \"seed\": %" PRIu64 ", \"width\": %d, \"height\": %d, ",
            m->name, init, seed, m->width, m->height);
    json_map_robots(f, world);
    fprintf(f, ", \"step_cap\": %d,\n \"reward_mistime\": ", cap);
    if (cfg->world.mistime_enabled) { fprintf(f, "%.17g", cfg->world.reward_mistime); }
    else { fprintf(f, "null"); }
    fprintf(f, ",\n \"actions\": \"NSWE\",\n \"trajectories\": [\n");
    greedy_trajectory(f, world, agents, -1, -1, cap);
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) {
        for (int k = 0; k < world->shortest[r]; k++) {
            fprintf(f, ",\n");
            greedy_trajectory(f, world, agents, r, k, cap);
        }
    }
    fprintf(f, "\n]}\n");
    if (fclose(f) != 0) {
        fprintf(stderr, "apq_batch: cannot write %s/%s\n", cfg->out_dir, name);
        return 1;
    }
    return 0;
}

/* ---- --policy-json: the learned greedy policies ------------------------------ */
int batch_write_policy(const batch_cfg_t *cfg, const sim_world_t *world, const sim_joint_t *joint,
                       const apq_agent_t agents[APQ_NUM_ROBOTS], const char *init, uint64_t seed, int eval_cap)
{
    const sim_map_t *m = &world->map;
    const int cells = sim_map_cells(m);
    char name[300];
    FILE *f = batch_open_out(cfg->out_dir, init, seed, "policy", "json", name, sizeof name);
    if (!f) { return 1; }
    char map_name[200];
    sim_json_t j;
    sim_json_init(&j, map_name, sizeof map_name);
    sim_json_string(&j, m->name);
    if (sim_json_finish(&j) < 0) { snprintf(map_name, sizeof map_name, "null"); }
    fprintf(f, "{\"map\": %s, \"init\": \"%s\", \"seed\": %" PRIu64 ", \"width\": %d, \"height\": %d, ",
            map_name, init, seed, m->width, m->height);
    json_map_robots(f, world);
    fputs(",\n \"q_checksums\": [", f);
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) { fprintf(f, "%s\"%08x\"", r ? ", " : "", (unsigned)apq_q_checksum(&agents[r])); }
    fprintf(f, "],\n \"optimal\": {\"sum\": %d, \"makespan\": %d, \"eval_cap\": %d},\n"
               " \"actions\": \"NSWE\",\n \"evaluation\":\n",
            joint->optimal_sum, joint->optimal_makespan, eval_cap);
    /* the final evaluation: from the starts, no failure, the evaluation's cap */
    greedy_trajectory(f, world, agents, -1, -1, eval_cap);
    /* robot r's greedy move in every cell c with the other robots at their
     * starts; null on a wall, on another's start and on r's own goal (it stays) */
    fprintf(f, ",\n \"other_at_start\": [");
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) {
        fprintf(f, "%s\n  [", r ? "," : "");
        for (int c = 0; c < cells; c++) {
            if (c) { fputs(c % m->width ? ", " : ",\n   ", f); }
            uint16_t pos[APQ_MAX_ROBOTS] = {0};
            int taken = m->wall[c] || c == m->goal[r];
            for (int q = 0; q < APQ_NUM_ROBOTS; q++) {
                if (q == r) { continue; }
                pos[q] = m->start[q];
                taken |= c == m->start[q];
            }
            if (taken) {
                fputs("null", f);
                continue;
            }
            pos[r] = (uint16_t)c;
            double eu[APQ_NUM_ACTIONS];
            uint32_t hl;
            fprintf(f, "%u", greedy_action(&agents[r], apq_state_of(pos), eu, &hl));
        }
        fputs("]", f);
    }
    fprintf(f, "]}\n");
    if (fclose(f) != 0) {
        fprintf(stderr, "apq_batch: cannot write %s/%s\n", cfg->out_dir, name);
        return 1;
    }
    return 0;
}

/* ---- summary.json ---------------------------------------------------------- */
void batch_store_record(const apq_agent_t *agent, sim_summary_store_t *out)
{
    apq_store_stats_t ss;
    apq_store_stats(agent, &ss);
    snprintf(out->kind, sizeof out->kind, "%s",
             ss.kind == APQ_STORE_SPARSE ? "sparse" : ss.kind == APQ_STORE_VALUES ? "values" : "dense");
    out->capacity = ss.capacity;
    out->used = ss.used;
    out->skipped_updates = ss.skipped_updates;
    out->agent_bytes = sizeof *agent;
    out->value_capacity = ss.value_capacity;
    out->values_used = ss.values_used;
}

/* The one place that knows a batch run's summary.json record. */
int batch_write_part(const char *dir, size_t idx, const char *json)
{
    char path[1200];
    snprintf(path, sizeof path, "%s/.part-%06zu.json", dir, idx);
    FILE *f = fopen(path, "w");
    if (!f) { return 1; }
    fputs(json, f);
    return fclose(f) != 0;
}

int batch_write_summary(const char *dir, const char *map_name, size_t nruns)
{
    char path[1200], tmp[1200];
    snprintf(path, sizeof path, "%s/summary.json", dir);
    snprintf(tmp, sizeof tmp, "%s/summary.json.tmp", dir);
    FILE *out = fopen(tmp, "w");
    if (!out) { fprintf(stderr, "apq_batch: cannot write %s: %s\n", tmp, strerror(errno)); return 1; }
    char name[200];
    sim_json_t j;
    sim_json_init(&j, name, sizeof name);
    sim_json_string(&j, map_name);
    if (sim_json_finish(&j) < 0) { snprintf(name, sizeof name, "null"); }
    fprintf(out, "{\"generated_by\": \"apq_batch\", \"map\": %s, \"runs\": [\n", name);
    for (size_t i = 0; i < nruns; i++) {
        char part[1200], rec[BATCH_RECORD_MAX];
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

