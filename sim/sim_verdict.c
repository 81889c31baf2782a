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
    if (w->map.num_robots == 2) { return 1; }
    snprintf(why, (size_t)why_size, "the stochastic verdict is for two robots; map %s has %d",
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
    if (sim_game_solve_search(&v->game, &v->solve, why, why_size) != 0) {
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

static void cell(FILE *f, double x)
{
    if (isnan(x)) { fputs(",", f); } else { fprintf(f, ",%.17g", x); }
}

void sim_verdict_csv_cells(FILE *f, const sim_game_eval_t *e)
{
    cell(f, e->v_robot[0]);
    cell(f, e->v_robot[1]);
    cell(f, e->v_sum);
    cell(f, e->regret);
    cell(f, e->nash_epsilon[0]);
    cell(f, e->nash_epsilon[1]);
    fprintf(f, ",%s", sim_verdict_method_name(e));
    cell(f, e->ci95_sum);
    fprintf(f, ",%u", (unsigned)e->states);
}
