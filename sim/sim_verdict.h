/* sim_verdict.h - the stochastic verdict of a run (issue 16): the learned
 * greedy joint policy judged in the real team game, beside the
 * deterministic verdict of sim_run (every move succeeds, arrival steps
 * against the joint optimum).
 *
 * At the run's start the team optimum V*(start) is solved by heuristic
 * search (sim_game_solve_search, gamma the ROM's). After every evaluation
 * the greedy joint policy, asked state by state through a policy oracle
 * (sim_policy.h: the batch runner's sim_drive_query, apq_sim's
 * sim_session_policy), is evaluated by sim_game_evaluate: each robot's value
 * and their sum, the regret V*(start) - V^pi(start), each robot's Nash
 * epsilon; exact, or Monte Carlo over the state cap. Both runners make the
 * same calls in the same order (the evaluator asks each joint state once, in
 * an order fixed by the answers), so their query steps are numbered alike.
 *
 * The verdict's convergence follows the deterministic one's rule
 * (sim_run's converged_trial): converged_trial is the after_trial of the
 * first evaluation of the current unbroken run of evaluations with regret
 * <= tolerance, -1 when the latest evaluation's regret is over it (or not
 * known: NaN). Heap: the game's tables (sim_game.h); sim_verdict_free. */
#ifndef SIM_VERDICT_H
#define SIM_VERDICT_H

#include <stdint.h>
#include <stdio.h>

#include "sim_game.h"
#include "sim_world.h"

typedef struct {
    double tolerance;           /* regret at or below which an evaluation is optimal */
    uint32_t max_states;        /* sim_game_params_t's */
    uint32_t mc_episodes;
} sim_verdict_params_t;

/* The convergence rule alone (what a unit test can drive). */
typedef struct {
    double tolerance;
    int32_t converged_trial;    /* -1: the latest evaluation is over the tolerance (or none yet) */
    uint32_t evaluations;       /* evaluations seen */
    uint32_t within;            /* of which with regret <= tolerance */
} sim_verdict_track_t;

void sim_verdict_track_init(sim_verdict_track_t *t, double tolerance);
/* One evaluation after `after_trial` trials with `regret` (NaN: unknown, not
 * within). Returns 1 when it was within the tolerance. */
int sim_verdict_track_add(sim_verdict_track_t *t, int32_t after_trial, double regret);

typedef struct {
    sim_game_t game;
    sim_game_solve_t solve;     /* V*(start) and the search's account */
    int v_opt_unknown;          /* the solve hit max_states (3-4 robots): solve.v_start NaN */
    sim_verdict_track_t track;
    int have_last;              /* 0 before the first evaluation */
    int32_t last_after_trial;
    sim_game_eval_t last;       /* the latest evaluation */
} sim_verdict_t;

/* tolerance 0.01, and the evaluator's state cap and episodes of sim_game_default_params. */
void sim_verdict_default_params(sim_verdict_params_t *p);

/* Solve V* of `w` (which must outlive v) at discount `gamma` (the ROM's,
 * APQ_GAMMA_Q16 / 65536). 0, or -1 with `why` (and nothing to free). A
 * solve that needs more than max_states joint states: refused for two
 * robots (as issue 16 made it); for 3-4, 0 with v_opt_unknown set and the
 * reason in `why` (V* and every regret unknown). */
int sim_verdict_init(sim_verdict_t *v, const sim_world_t *w, double gamma, const sim_verdict_params_t *p, char *why,
                     int why_size);
/* The stochastic verdict is the team game's of 2 to APQ_MAX_ROBOTS robots
 * (sim_game.h): 1 for such a map, else 0 with the reason in `why`. */
int sim_verdict_supported(const sim_world_t *w, char *why, int why_size);
void sim_verdict_free(sim_verdict_t *v);

/* Judge the policy `policy` (ctx) after the evaluation of `after_trial`:
 * into v->last, and counted in v->track. 0, or -1 with `why` (the policy
 * did not answer: an LCM run that must end; memory). */
int sim_verdict_evaluate(sim_verdict_t *v, int32_t after_trial, sim_game_policy_fn policy, void *ctx, char *why,
                         int why_size);

/* The evaluation's method as the EVAL record and the tables name it:
 * 1 exact, 2 Monte Carlo (eval_t.STOCHASTIC_*), and "exact" / "monte-carlo". */
int sim_verdict_method_code(const sim_game_eval_t *e);
const char *sim_verdict_method_name(const sim_game_eval_t *e);
/* A number's method (sim_game_eval_t's regret_method, nash_method[r]):
 * "exact", "monte-carlo", "unknown". */
const char *sim_verdict_number_method(int method);
/* The robots an evaluation is of (2 for one never made). */
int sim_verdict_robots(const sim_game_eval_t *e);

/* The columns the evaluations tables gain (appended after their own), and
 * one row's cells, each with a leading comma: doubles as %.17g, NaN as an
 * empty cell (host_tools/apq_tools/analysis.py writes LCM runs' the same).
 * Two robots: SIM_VERDICT_CSV_COLUMNS, as issue 16 made them. N = 3..4
 * (sim_verdict_csv_header): v_policy_0..N-1, v_policy_sum, regret,
 * nash_epsilon_0..N-1, stochastic_method, ci95_sum, policy_states, then
 * regret_method and nash_method_0..N-1 (sim_verdict_number_method's names). */
#define SIM_VERDICT_CSV_COLUMNS                                                                                   \
    "v_policy_0,v_policy_1,v_policy_sum,regret,nash_epsilon_0,nash_epsilon_1,stochastic_method,ci95_sum,"        \
    "policy_states"
void sim_verdict_csv_header(FILE *f, int robots);
void sim_verdict_csv_cells(FILE *f, const sim_game_eval_t *e);

#endif
