/* sim_summary.c - the run record of summary.json. */
#include "sim_summary.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sim_json.h"

int sim_summary_init(sim_summary_t *s, uint32_t trials_requested)
{
    memset(s, 0, sizeof *s);
    s->num_robots = 2;
    s->converged_trial = -1;
    snprintf(s->status, sizeof s->status, "finished");
    /* ceil(trials / divisor) covers the last tenth of any shorter run too. */
    s->tail_cap = (trials_requested + SIM_SUMMARY_FINAL_DIVISOR - 1u) / SIM_SUMMARY_FINAL_DIVISOR;
    if (s->tail_cap == 0) { s->tail_cap = 1; }
    s->tail = calloc(s->tail_cap, sizeof *s->tail);
    return s->tail ? 0 : -1;
}

void sim_summary_free(sim_summary_t *s)
{
    free(s->tail);
    s->tail = NULL;
    s->tail_cap = 0;
}

void sim_summary_add_trial(sim_summary_t *s, const sim_trial_summary_t *trial)
{
    uint32_t steps = trial->steps > 0 ? (uint32_t)trial->steps : 0u;
    s->trial_steps_sum += steps;
    if (s->tail_cap) { s->tail[s->trials_seen % s->tail_cap] = steps; }
    s->trials_seen++;
}

void sim_summary_add_eval(sim_summary_t *s, const sim_eval_summary_t *eval)
{
    s->evaluations++;
    s->evaluations_solved += eval->solved ? 1u : 0u;
    s->have_final_eval = 1;
    s->final_eval = *eval;
}

void sim_summary_add_nash(sim_summary_t *s, const sim_joint_nash_t *nash)
{
    s->have_nash = 1;
    s->nash_checked++;
    s->nash_equilibria += nash->nash ? 1u : 0u;
    s->nash_final = *nash;
}

void sim_summary_set_world(sim_summary_t *s, const sim_world_t *world, const sim_joint_t *joint,
                           const sim_run_params_t *run_params)
{
    snprintf(s->map, sizeof s->map, "%s", world->map.name);
    s->num_robots = world->map.num_robots;
    s->seed = run_params->seed;
    s->states_total = sim_run_states_total(world);
    sim_summary_params_t *p = &s->params;
    p->success = world->params.success_prob;
    p->footprint = world->params.footprint;
    p->reward_step = world->reward_step_q16 / 65536.0;
    p->reward_collision = world->reward_collision_q16 / 65536.0;
    p->reward_mistime = world->params.mistime_enabled ? world->reward_mistime_q16 / 65536.0 : 0.0;
    p->eval_every = run_params->eval_every;
    p->step_cap = run_params->step_cap;
    p->trials_requested = run_params->trials;
    p->stop_when_converged = run_params->stop_when_converged;
    s->optimal_sum = joint->exists ? joint->optimal_sum : -1;
    s->optimal_makespan = joint->exists ? joint->optimal_makespan : -1;
    s->eval_cap = run_params->eval_cap ? (int32_t)run_params->eval_cap : joint->eval_cap;
    for (int r = 0; r < world->map.num_robots; r++) { s->shortest[r] = world->shortest[r]; }
    if (!joint->known && !strstr(s->message, joint->unknown_why)) { sim_summary_note(s, joint->unknown_why); }
}

void sim_summary_set_stochastic(sim_summary_t *s, const sim_verdict_t *v)
{
    s->have_stochastic = 1;
    s->stochastic_solve = v->solve;
    s->stochastic_track = v->track;
    s->have_stochastic_eval = (uint8_t)(v->have_last != 0);
    if (v->have_last) { s->stochastic_final = v->last; }
    static const char unknown[] = "stochastic: V* unknown, its search needed more than --stochastic-max-states "
                                  "joint states (regret unknown)";
    if (v->v_opt_unknown && !strstr(s->message, unknown)) { sim_summary_note(s, unknown); }
}

void sim_summary_take_run(sim_summary_t *s, const sim_run_t *run)
{
    s->trials = run->trials_done;
    s->states_explored = run->states_explored;
    s->states_total = sim_run_states_total(run->world);
    s->converged_trial = run->converged_trial;
    s->steps_total = run->steps_total;
    static const char full[] = "states_explored is a lower bound: no memory to grow the set of visited joint states";
    if (run->visited_overflow && !strstr(s->message, full)) { sim_summary_note(s, full); }
}

void sim_summary_note(sim_summary_t *s, const char *note)
{
    size_t len = strlen(s->message);
    snprintf(s->message + len, sizeof s->message - len, "%s%s", len ? "; " : "", note);
}

double sim_summary_mean_trial_length(const sim_summary_t *s)
{
    if (s->trials_seen == 0) { return NAN; }
    return (double)s->trial_steps_sum / (double)s->trials_seen;
}

double sim_summary_final_mean_trial_length(const sim_summary_t *s)
{
    uint32_t n = s->trials_seen;
    if (n == 0 || s->tail_cap == 0) { return NAN; }
    uint32_t k = (n + SIM_SUMMARY_FINAL_DIVISOR - 1u) / SIM_SUMMARY_FINAL_DIVISOR;
    if (k > s->tail_cap) { k = s->tail_cap; } /* more trials than requested: cannot happen */
    uint64_t sum = 0;
    for (uint32_t i = 0; i < k; i++) { sum += s->tail[(n - 1u - i) % s->tail_cap]; }
    return (double)sum / (double)k;
}

static void key_double(sim_json_t *j, const char *key, double v)
{
    sim_json_key(j, key);
    sim_json_double(j, v);
}

static void key_uint(sim_json_t *j, const char *key, uint64_t v)
{
    sim_json_key(j, key);
    sim_json_uint(j, v);
}

static void key_int(sim_json_t *j, const char *key, int64_t v)
{
    sim_json_key(j, key);
    sim_json_int(j, v);
}

static void write_drops(sim_json_t *j, const sim_summary_t *s)
{
    sim_json_key(j, "dropped");
    if (!s->have_sim_drops) {
        sim_json_null(j);
        return;
    }
    sim_json_begin_object(j);
    sim_json_key(j, "sim");
    sim_json_begin_object(j);
    key_int(j, "resends", s->sim_drops.resends);
    key_int(j, "dropped_undecodable", s->sim_drops.dropped_undecodable);
    key_int(j, "dropped_foreign", s->sim_drops.dropped_foreign);
    key_int(j, "dropped_stale", s->sim_drops.dropped_stale);
    sim_json_key(j, "longest_wait_s");
    sim_json_begin_array(j);
    for (int r = 0; r < s->num_robots; r++) { sim_json_double(j, s->sim_drops.longest_wait_s[r]); }
    sim_json_end_array(j);
    sim_json_end_object(j);
    for (int r = 0; r < s->num_robots; r++) {
        char key[16];
        snprintf(key, sizeof key, "robot%d", r);
        sim_json_key(j, key);
        if (!s->have_robot_drops[r]) {
            sim_json_null(j);
            continue;
        }
        const sim_summary_robot_drops_t *d = &s->robot_drops[r];
        sim_json_begin_object(j);
        key_int(j, "duplicates", d->duplicates);
        key_int(j, "dropped_undecodable", d->dropped_undecodable);
        key_int(j, "dropped_foreign", d->dropped_foreign);
        key_int(j, "dropped_stale", d->dropped_stale);
        sim_json_end_object(j);
    }
    sim_json_end_object(j);
}

static void write_sig_counts(sim_json_t *j, const sim_summary_sig_counts_t *c)
{
    key_int(j, "accepted", c->accepted);
    key_int(j, "unsigned", c->unsigned_);
    key_int(j, "bad_mac", c->bad_mac);
    key_int(j, "unknown_sender", c->unknown_sender);
    key_int(j, "replayed", c->replayed);
}

/* "signing": absent unless the runner signs (the LCM simulator). */
static void write_signing(sim_json_t *j, const sim_summary_t *s)
{
    if (!s->have_signing) { return; }
    sim_json_key(j, "signing");
    sim_json_begin_object(j);
    sim_json_key(j, "keyed");
    sim_json_bool(j, s->sig_keyed);
    sim_json_key(j, "insecure");
    sim_json_bool(j, s->sig_insecure);
    sim_json_key(j, "sim");
    sim_json_begin_object(j);
    write_sig_counts(j, &s->sig_sim);
    sim_json_end_object(j);
    for (int r = 0; r < s->num_robots; r++) {
        char key[16];
        snprintf(key, sizeof key, "robot%d", r);
        sim_json_key(j, key);
        if (!s->have_robot_sig[r]) {
            sim_json_null(j);
            continue;
        }
        sim_json_begin_object(j);
        sim_json_key(j, "keyed");
        sim_json_bool(j, s->robot_sig_keyed[r]);
        sim_json_key(j, "insecure");
        sim_json_bool(j, s->robot_sig_insecure[r]);
        write_sig_counts(j, &s->robot_sig[r]);
        sim_json_end_object(j);
    }
    sim_json_end_object(j);
}

static void write_store(sim_json_t *j, const sim_summary_t *s)
{
    sim_json_key(j, "store");
    sim_json_begin_array(j);
    for (int r = 0; r < s->num_robots; r++) {
        if (!s->have_store[r]) {
            sim_json_null(j);
            continue;
        }
        const sim_summary_store_t *st = &s->store[r];
        sim_json_begin_object(j);
        sim_json_key(j, "kind");
        sim_json_string(j, st->kind);
        key_uint(j, "capacity", st->capacity);
        key_uint(j, "used", st->used);
        key_uint(j, "skipped_updates", st->skipped_updates);
        key_uint(j, "agent_bytes", st->agent_bytes);
        if (strcmp(st->kind, "values") == 0) {
            key_uint(j, "value_capacity", st->value_capacity);
            key_uint(j, "values_used", st->values_used);
        }
        sim_json_end_object(j);
    }
    sim_json_end_array(j);
}

/* A learning parameter: null when no robot said what it ran. */
static void key_learning_double(sim_json_t *j, const sim_summary_params_t *p, const char *key, double v)
{
    sim_json_key(j, key);
    if (p->have_learning) { sim_json_double(j, v); } else { sim_json_null(j); }
}

static void key_learning_uint(sim_json_t *j, const sim_summary_params_t *p, const char *key, uint32_t v)
{
    sim_json_key(j, key);
    if (p->have_learning) { sim_json_uint(j, v); } else { sim_json_null(j); }
}

static void write_params(sim_json_t *j, const sim_summary_params_t *p)
{
    sim_json_key(j, "params");
    sim_json_begin_object(j);
    key_learning_double(j, p, "alpha0", p->alpha0);
    key_learning_uint(j, p, "alpha_decay", p->alpha_decay);
    key_learning_double(j, p, "epsilon0", p->epsilon0);
    key_learning_uint(j, p, "epsilon_decay", p->epsilon_decay);
    key_learning_uint(j, p, "sample", p->sample);
    key_learning_uint(j, p, "history_len", p->history_len);
    key_learning_double(j, p, "gamma", p->gamma);
    key_double(j, "success", p->success);
    key_double(j, "footprint", p->footprint);
    key_uint(j, "eval_every", p->eval_every);
    key_uint(j, "step_cap", p->step_cap);
    key_uint(j, "trials_requested", p->trials_requested);
    key_uint(j, "stop_when_converged", p->stop_when_converged);
    key_double(j, "reward_step", p->reward_step);
    key_double(j, "reward_collision", p->reward_collision);
    key_double(j, "reward_mistime", p->reward_mistime);
    sim_json_end_object(j);
}

/* A step count, null when negative (not arrived, none within the cap). */
static void steps_or_null(sim_json_t *j, int32_t v)
{
    if (v >= 0) { sim_json_int(j, v); } else { sim_json_null(j); }
}

static void key_steps(sim_json_t *j, const char *key, int32_t v)
{
    sim_json_key(j, key);
    steps_or_null(j, v);
}

/* n robots' step counts */
static void key_robot_steps(sim_json_t *j, const char *key, const int32_t *v, int n)
{
    sim_json_key(j, key);
    sim_json_begin_array(j);
    for (int r = 0; r < n; r++) { steps_or_null(j, v[r]); }
    sim_json_end_array(j);
}

static void key_bool_or_null(sim_json_t *j, const char *key, int have, int v)
{
    sim_json_key(j, key);
    if (have) { sim_json_bool(j, v); } else { sim_json_null(j); }
}

/* "optimal": the map's joint optimum and the final evaluation against it. */
static void write_optimal(sim_json_t *j, const sim_summary_t *s)
{
    static const int32_t none[APQ_MAX_ROBOTS] = {-1, -1, -1, -1};
    const sim_eval_summary_t *e = &s->final_eval;
    sim_json_key(j, "optimal");
    sim_json_begin_object(j);
    key_steps(j, "sum", s->optimal_sum);
    key_steps(j, "makespan", s->optimal_makespan);
    key_steps(j, "eval_cap", s->eval_cap);
    key_robot_steps(j, "shortest", s->shortest, s->num_robots);
    key_robot_steps(j, "final_arrival", s->have_final_eval ? e->arrival_step : none, s->num_robots);
    key_steps(j, "final_arrival_sum", s->have_final_eval ? e->arrival_sum : -1);
    key_bool_or_null(j, "final_optimal", s->have_final_eval, e->solved);
    sim_json_end_object(j);
}

/* "nash": the equilibrium checks (null when the runner could not make them). */
static void write_nash(sim_json_t *j, const sim_summary_t *s)
{
    sim_json_key(j, "nash");
    if (!s->have_nash) {
        sim_json_null(j);
        return;
    }
    sim_json_begin_object(j);
    key_uint(j, "checked", s->nash_checked);
    key_uint(j, "equilibria", s->nash_equilibria);
    key_bool_or_null(j, "final", 1, s->nash_final.nash);
    key_robot_steps(j, "final_best_response", s->nash_final.best_response, 2); /* a two-robot check */
    sim_json_end_object(j);
}

/* A number, or null when it is not known (no evaluation yet; NaN). */
static void key_known_double(sim_json_t *j, const char *key, int have, double v)
{
    sim_json_key(j, key);
    if (have) { sim_json_double(j, v); } else { sim_json_null(j); }
}

/* "stochastic": the stochastic verdict, the final evaluation's values;
 * absent without --stochastic (the record stays as it was). */
static void write_stochastic(sim_json_t *j, const sim_summary_t *s)
{
    if (!s->have_stochastic) { return; }
    const sim_game_eval_t *e = &s->stochastic_final;
    const int have = s->have_stochastic_eval;
    const int nr = sim_verdict_robots(e);
    sim_json_key(j, "stochastic");
    sim_json_begin_object(j);
    key_double(j, "v_opt", s->stochastic_solve.v_start); /* NaN (over the state cap, 3-4 robots): null */
    sim_json_key(j, "solver");
    sim_json_string(j, "search");
    key_uint(j, "states_touched", s->stochastic_solve.states_touched);
    key_uint(j, "states_total", s->stochastic_solve.states_total);
    key_double(j, "tolerance", s->stochastic_track.tolerance);
    sim_json_key(j, "v_policy");
    if (have) {
        sim_json_begin_object(j);
        sim_json_key(j, "per_robot");
        sim_json_begin_array(j);
        for (int r = 0; r < nr; r++) { sim_json_double(j, e->v_robot[r]); }
        sim_json_end_array(j);
        key_double(j, "sum", e->v_sum);
        sim_json_end_object(j);
    } else {
        sim_json_null(j);
    }
    key_known_double(j, "regret", have, e->regret);
    sim_json_key(j, "nash_epsilon");
    if (have) {
        sim_json_begin_array(j);
        for (int r = 0; r < nr; r++) { sim_json_double(j, e->nash_epsilon[r]); } /* NaN: null */
        sim_json_end_array(j);
    } else {
        sim_json_null(j);
    }
    sim_json_key(j, "method");
    if (have) { sim_json_string(j, sim_verdict_method_name(e)); } else { sim_json_null(j); }
    sim_json_key(j, "ci95");
    if (have && e->method == SIM_GAME_MONTE_CARLO) {
        sim_json_begin_object(j);
        key_double(j, "sum", e->ci95_sum);
        sim_json_key(j, "per_robot");
        sim_json_begin_array(j);
        for (int r = 0; r < nr; r++) { sim_json_double(j, e->ci95_robot[r]); }
        sim_json_end_array(j);
        sim_json_end_object(j);
    } else {
        sim_json_null(j);
    }
    sim_json_key(j, "converged_trial");
    if (s->stochastic_track.converged_trial >= 0) {
        sim_json_int(j, s->stochastic_track.converged_trial);
    } else {
        sim_json_null(j);
    }
    key_uint(j, "evaluations_within_tolerance", s->stochastic_track.within);
    /* Which method gave each number (sim_verdict_number_method). */
    sim_json_key(j, "methods");
    sim_json_begin_object(j);
    sim_json_key(j, "v_opt");
    sim_json_string(j, isnan(s->stochastic_solve.v_start) ? "unknown" : "exact");
    sim_json_key(j, "v_policy");
    if (have) { sim_json_string(j, sim_verdict_method_name(e)); } else { sim_json_null(j); }
    sim_json_key(j, "regret");
    if (have) { sim_json_string(j, sim_verdict_number_method(e->regret_method)); } else { sim_json_null(j); }
    sim_json_key(j, "nash_epsilon");
    if (have) {
        sim_json_begin_array(j);
        for (int r = 0; r < nr; r++) { sim_json_string(j, sim_verdict_number_method(e->nash_method[r])); }
        sim_json_end_array(j);
    } else {
        sim_json_null(j);
    }
    sim_json_end_object(j);
    sim_json_end_object(j);
}

int sim_summary_format(const sim_summary_t *s, char *buf, size_t size)
{
    sim_json_t j;
    sim_json_init(&j, buf, size);
    sim_json_begin_object(&j);
    sim_json_key(&j, "init");
    sim_json_string_or_null(&j, s->init);
    sim_json_key(&j, "map");
    sim_json_string(&j, s->map);
    key_uint(&j, "seed", s->seed);
    key_uint(&j, "trials", s->trials);
    key_uint(&j, "states_explored", s->states_explored);
    key_uint(&j, "states_total", s->states_total);
    sim_json_key(&j, "converged_trial");
    if (s->converged_trial >= 0) { sim_json_int(&j, s->converged_trial); } else { sim_json_null(&j); }
    key_double(&j, "mean_trial_length", sim_summary_mean_trial_length(s));
    key_double(&j, "final_mean_trial_length", sim_summary_final_mean_trial_length(s));
    sim_json_key(&j, "q_checksums");
    sim_json_begin_array(&j);
    for (int r = 0; r < s->num_robots; r++) {
        char hex[12];
        snprintf(hex, sizeof hex, "%08x", (unsigned)s->q_checksum[r]);
        if (s->have_checksum[r]) { sim_json_string(&j, hex); } else { sim_json_null(&j); }
    }
    sim_json_end_array(&j);
    write_store(&j, s);
    sim_json_key(&j, "status");
    sim_json_string(&j, s->status);
    sim_json_key(&j, "message");
    sim_json_string(&j, s->message);
    sim_json_key(&j, "runner");
    sim_json_string(&j, s->runner);
    sim_json_key(&j, "run_id");
    if (s->have_run_id) { sim_json_int(&j, s->run_id); } else { sim_json_null(&j); }
    key_uint(&j, "steps_total", s->steps_total);
    key_double(&j, "wall_seconds", s->wall_seconds);
    key_uint(&j, "evaluations", s->evaluations);
    key_uint(&j, "evaluations_solved", s->evaluations_solved);
    /* Trials the runner finished but did not record: 0 here by construction;
     * the host tools recount it against the log they read. */
    key_uint(&j, "missing_trial_records", 0);
    write_drops(&j, s);
    sim_json_key(&j, "log_events");
    sim_json_null(&j);
    write_params(&j, &s->params);
    sim_json_key(&j, "log");
    sim_json_null(&j);
    sim_json_key(&j, "trials_csv");
    sim_json_string_or_null(&j, s->trials_csv);
    sim_json_key(&j, "evals_csv");
    sim_json_string_or_null(&j, s->evals_csv);
    write_optimal(&j, s);
    write_nash(&j, s);
    write_stochastic(&j, s);
    write_signing(&j, s);
    sim_json_end_object(&j);
    return sim_json_finish(&j);
}
