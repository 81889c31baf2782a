/* sim_verdict.c - the stochastic verdict: V* at the start, each evaluation's
 * regret and Nash epsilons, the convergence rule. */
#include "sim_verdict.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

void sim_verdict_track_init(sim_verdict_track_t *t, double tolerance)
{
    memset(t, 0, sizeof *t);
    t->tolerance = tolerance;
    t->converged_trial = -1;
}

int sim_verdict_track_add(sim_verdict_track_t *t, int32_t after_trial, double regret)
{
    const int within = regret <= t->tolerance; /* false for NaN */
    t->evaluations++;
    if (within) {
        t->within++;
        if (t->converged_trial < 0) { t->converged_trial = after_trial; }
    } else {
        t->converged_trial = -1;
    }
    return within;
}

void sim_verdict_default_params(sim_verdict_params_t *p)
{
    sim_game_params_t gp;
    sim_game_default_params(&gp);
    p->tolerance = 0.01;
    p->max_states = gp.max_states;
    p->mc_episodes = gp.mc_episodes;
}

int sim_verdict_supported(const sim_world_t *w, char *why, int why_size)
{
    if (w->map.num_robots >= 2 && w->map.num_robots <= APQ_MAX_ROBOTS) { return 1; }
    snprintf(why, (size_t)why_size, "the stochastic verdict is for 2 to %d robots; map %s has %d", APQ_MAX_ROBOTS,
             w->map.name, w->map.num_robots);
    return 0;
}

int sim_verdict_init(sim_verdict_t *v, const sim_world_t *w, double gamma, const sim_verdict_params_t *p, char *why,
                     int why_size)
{
    memset(v, 0, sizeof *v);
    if (!sim_verdict_supported(w, why, why_size)) { return -1; }
    sim_game_params_t gp;
    sim_game_default_params(&gp);
    gp.gamma = gamma;
    gp.max_states = p->max_states;
    gp.mc_episodes = p->mc_episodes;
    if (sim_game_init(&v->game, w, &gp, why, why_size) != 0) { return -1; }
    const int rc = sim_game_solve_search(&v->game, &v->solve, why, why_size);
    /* Two robots: a solve over the cap is refused, as it always was. More:
     * V* is unknown (NaN, and so every regret), the verdict goes on. */
    if (rc == -2 && w->map.num_robots > 2) {
        v->v_opt_unknown = 1;
    } else if (rc != 0) {
        sim_game_free(&v->game);
        return -1;
    }
    sim_verdict_track_init(&v->track, p->tolerance);
    return 0;
}

void sim_verdict_free(sim_verdict_t *v)
{
    sim_game_free(&v->game);
}

int sim_verdict_evaluate(sim_verdict_t *v, int32_t after_trial, sim_game_policy_fn policy, void *ctx, char *why,
                         int why_size)
{
    if (sim_game_evaluate(&v->game, policy, ctx, v->solve.v_start, &v->last, why, why_size) != 0) { return -1; }
    v->have_last = 1;
    v->last_after_trial = after_trial;
    sim_verdict_track_add(&v->track, after_trial, v->last.regret);
    return 0;
}

int sim_verdict_method_code(const sim_game_eval_t *e)
{
    return e->method == SIM_GAME_MONTE_CARLO ? 2 : 1;
}

const char *sim_verdict_method_name(const sim_game_eval_t *e)
{
    return e->method == SIM_GAME_MONTE_CARLO ? "monte-carlo" : "exact";
}

const char *sim_verdict_number_method(int method)
{
    return method == SIM_GAME_EXACT ? "exact" : method == SIM_GAME_MONTE_CARLO ? "monte-carlo" : "unknown";
}

int sim_verdict_robots(const sim_game_eval_t *e)
{
    return e->robots >= 2 && e->robots <= APQ_MAX_ROBOTS ? e->robots : 2;
}

static void cell(FILE *f, double x)
{
    if (isnan(x)) { fputs(",", f); } else { fprintf(f, ",%.17g", x); }
}

void sim_verdict_csv_header(FILE *f, int robots)
{
    if (robots <= 2) {
        fputs("," SIM_VERDICT_CSV_COLUMNS, f);
        return;
    }
    for (int r = 0; r < robots; r++) { fprintf(f, ",v_policy_%d", r); }
    fputs(",v_policy_sum,regret", f);
    for (int r = 0; r < robots; r++) { fprintf(f, ",nash_epsilon_%d", r); }
    fputs(",stochastic_method,ci95_sum,policy_states,regret_method", f);
    for (int r = 0; r < robots; r++) { fprintf(f, ",nash_method_%d", r); }
}

void sim_verdict_csv_cells(FILE *f, const sim_game_eval_t *e)
{
    const int nr = sim_verdict_robots(e);
    for (int r = 0; r < nr; r++) { cell(f, e->v_robot[r]); }
    cell(f, e->v_sum);
    cell(f, e->regret);
    for (int r = 0; r < nr; r++) { cell(f, e->nash_epsilon[r]); }
    fprintf(f, ",%s", sim_verdict_method_name(e));
    cell(f, e->ci95_sum);
    fprintf(f, ",%u", (unsigned)e->states);
    if (nr > 2) {
        fprintf(f, ",%s", sim_verdict_number_method(e->regret_method));
        for (int r = 0; r < nr; r++) { fprintf(f, ",%s", sim_verdict_number_method(e->nash_method[r])); }
    }
}
