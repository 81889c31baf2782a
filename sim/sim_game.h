/* sim_game.h - the two-robot team game under the real dynamics: its
 * optimum V*, and the value, regret and Nash epsilons of a joint policy.
 * Two robots only: sim_game_init refuses a map of 3 or 4 with a message.
 *
 * The model (what the learning robots optimise; firmware/apq.c, sim/sim_run.c):
 *   - state: the joint state s = pos0 * cells + pos1 (sim_game_joint_state;
 *     the same numbering as apq_joint_state when the ROM is the map's);
 *   - joint action: one of N, S, W, E per robot (no stay action), 16 in all;
 *   - dynamics: sim_world_outcome, the simulator's own step. Each robot not at
 *     its goal succeeds with p = success_q16 / 65536, independently; a wall
 *     blocks; a collision holds both and costs both reward_collision; a robot
 *     at its goal stays and earns 0; the mistiming penalty when enabled.
 *     Rewards are the Q16.16 values the robots receive (reward / 65536.0);
 *   - terminal: only the joint goal (both robots at their goals), which ends a
 *     trial with APQ_FLAG_GOAL, the one state the robots' TD target treats as
 *     terminal (value 0). A robot at its own goal while the other is away is
 *     NOT terminal: it keeps playing (stays, earns 0, or a collision or
 *     mistiming reward). The trial's step cap ends a trial without
 *     APQ_FLAG_GOAL, and the robots bootstrap through it (r + gamma V(s')),
 *     so it is no part of what they optimise: the game here has no cap;
 *   - returns: robot r's is its own discounted sum sum_t gamma^t R_r(t); the
 *     team value is the sum of the two. gamma is a parameter: for what the
 *     robots learn give the ROM's, APQ_GAMMA_Q16 / 65536.0.
 *
 * The heuristic: h(s) = U_0(pos0) + U_1(pos1), each robot's single-agent
 * optimal value (heur_solve, equation 7, solved here at the game's gamma).
 * It is an upper bound on the team value and consistent (one team backup
 * never raises it) when a collision costs no less than a step
 * (reward_collision <= (1 - gamma) U_r(c), which reward_collision <=
 * reward_step implies) and mistiming costs no less than a step: the partner
 * can only cost. The search counts the backups that raised a value
 * (heuristic_raises): 0 certifies the bound on every state it used.
 *
 * Accuracy. Value iteration stops when the Bellman residual r of a sweep has
 * gamma r / (1 - gamma) <= tolerance: every value is within tolerance of V*.
 * The heuristic search (improved LAO*, Hansen & Zilberstein 2001) repeats
 * depth-first passes over the greedy solution graph from the start,
 * expanding its tips and backing up in postorder, until a pass expands
 * nothing and changes no value by more than eps = tolerance (1 - gamma) / 3.
 * Ties: a node keeps its action while it is within eps of the best, and a
 * new choice among those within eps is the one each robot alone prefers
 * (its single-agent Q order), so each robot keeps to one of the many equal
 * paths of an open grid and the greedy graph stays small (on an open 31x31
 * with crossing diagonals: 0.6% of the joint states instead of nearly all).
 * With an admissible consistent heuristic V >= V* everywhere, and on the
 * greedy graph V - T^pi V <= 3 eps, so V^pi(start) >= V(start) - tolerance:
 * V(start) is within tolerance of V*(start), from above, and its policy
 * within tolerance of optimal. Policy evaluation is iterative (Gauss-Seidel,
 * gamma r / (1 - gamma) <= tolerance / 2) over every state the policy
 * reaches: "exact" means no sampling, to that tolerance.
 *
 * Memory: tables grow on the heap (malloc) up to params.max_states states,
 * 32 bytes a state and 8 to 16 of index (an exact evaluation 97 more while
 * it runs); sim_game_free returns it. */
#ifndef SIM_GAME_H
#define SIM_GAME_H

#include <stdint.h>

#include "sim_world.h"

typedef struct {
    double gamma;            /* discount, (0, 1): the ROM's for the robots' objective */
    double tolerance;        /* bound on |V - V*| (solves) and |V - V^pi| (exact evaluation) */
    uint32_t max_states;     /* most joint states a table may hold (solve, evaluation, best response) */
    uint32_t mc_episodes;    /* Monte Carlo episodes when an evaluation exceeds max_states */
    uint64_t mc_seed;        /* the Monte Carlo's own stream (never the run's) */
} sim_game_params_t;

/* gamma 0.95, tolerance 1e-9, max_states 1,000,000, 10,000 episodes, seed 1. */
void sim_game_default_params(sim_game_params_t *p);

/* A joint policy: fill actions[0..1] (APQ_ACTION_N..E) for joint_state;
 * return 0, or nonzero when it cannot answer (the evaluation then fails). */
typedef int (*sim_game_policy_fn)(void *ctx, uint32_t joint_state, uint8_t actions[2]);

/* A table of joint states (internal): open addressing over node indices,
 * nodes appended in order, a depth-first stack of its own. */
typedef struct {
    uint32_t *slot;          /* node index + 1, 0 empty */
    uint32_t slot_mask;
    struct sim_game_node *node;
    uint32_t n, cap;
    uint32_t *stack;
    uint32_t stack_cap;
} sim_game_table_t;

typedef struct {
    const sim_world_t *world;
    sim_game_params_t params;
    double success;          /* success_q16 / 65536 */
    int cells;
    uint32_t start, goal;    /* joint states */
    double u[2][SIM_MAP_MAX_CELLS]; /* single-agent values, the heuristic */
    uint8_t rank[2][SIM_MAP_MAX_CELLS][4]; /* each action's place in the single-agent Q order, 0 best */
    sim_game_table_t sol;    /* V* and the best joint action, after a solve */
    int solved;              /* 0, SIM_GAME_VI or SIM_GAME_SEARCH */
    sim_game_table_t memo, eval, br; /* an evaluation's policy answers, V^pi, best response */
    sim_game_policy_fn policy; /* the policy being evaluated, and its context */
    void *policy_ctx;
    uint32_t pass;           /* depth-first pass stamp */
    double tie_margin;       /* a search keeps a node's action unless another beats it by more */
    uint64_t backups;
    uint32_t raises;
} sim_game_t;

enum { SIM_GAME_VI = 1, SIM_GAME_SEARCH = 2 };

typedef struct {
    int method;              /* SIM_GAME_VI or SIM_GAME_SEARCH */
    double v_start;          /* V*(start), the team's (sum of both returns) */
    double h_start;          /* the heuristic there, U_0 + U_1 */
    uint32_t states_touched; /* joint states stored (VI: all; search: backed up) */
    uint32_t states_total;   /* joint states of the map: free cells x (free cells - 1) */
    uint32_t iterations;     /* VI sweeps or search passes */
    uint64_t backups;        /* Bellman backups */
    uint32_t heuristic_raises; /* backups that raised a value (0: h consistent where used) */
} sim_game_solve_t;

/* w must outlive g. 0, or -1 with `why` (bad parameters, heur_solve failed,
 * a map of more than two robots: the game is the two-robot one). */
int sim_game_init(sim_game_t *g, const sim_world_t *w, const sim_game_params_t *p, char *why, int why_size);
void sim_game_free(sim_game_t *g);

static inline uint32_t sim_game_joint_state(const sim_game_t *g, int pos0, int pos1)
{
    return (uint32_t)pos0 * (uint32_t)g->cells + (uint32_t)pos1;
}
/* U_0(pos0) + U_1(pos1) (0 at the joint goal). */
double sim_game_heuristic(const sim_game_t *g, uint32_t joint_state);

/* Exact V* over all joint states by value iteration, with an optimal joint
 * action in each. 0, or -1 with `why` (more states than max_states, memory). */
int sim_game_solve_vi(sim_game_t *g, sim_game_solve_t *out, char *why, int why_size);
/* V*(start) by heuristic search over the states an optimal policy reaches. */
int sim_game_solve_search(sim_game_t *g, sim_game_solve_t *out, char *why, int why_size);

/* After a solve: V of a joint state (0 at the joint goal; NaN when not held). */
double sim_game_value(const sim_game_t *g, uint32_t joint_state);
/* The optimal joint policy as a sim_game_policy_fn (ctx: the sim_game_t).
 * After a search, a state off what the search solved is solved on demand
 * (the search continues from it), so the policy is total. */
int sim_game_optimal_policy(void *ctx, uint32_t joint_state, uint8_t actions[2]);

enum { SIM_GAME_EXACT = 0, SIM_GAME_MONTE_CARLO = 1 };

typedef struct {
    int method;              /* SIM_GAME_EXACT or SIM_GAME_MONTE_CARLO */
    double v_robot[2];       /* V^pi_r(start): exact, or the sample means */
    double v_sum;
    double ci95_robot[2];    /* half-widths of the 95% intervals (1.96 s / sqrt(n)); 0 when exact */
    double ci95_sum;
    double v_opt;            /* the V*(start) given */
    double regret;           /* v_opt - v_sum */
    double best_response[2]; /* robot r's best value against the other's policy, own return; NaN: did not fit */
    double nash_epsilon[2];  /* best_response[r] - v_robot[r]; NaN when unknown */
    uint32_t states;         /* exact: joint states pi reaches; MC: 0 */
    uint32_t br_states[2];   /* states each best-response search stored */
    uint32_t policy_calls;   /* distinct joint states the policy was asked about */
    uint32_t episodes;       /* MC episodes (0 when exact) */
    uint32_t horizon;        /* MC steps an episode is cut at: gamma^H max|r| / (1 - gamma) <= tolerance */
    uint32_t heuristic_raises; /* in the best-response searches */
} sim_game_eval_t;

/* Evaluate `policy` from the start; v_opt = V*(start) (from a solve, or NaN).
 * Exact when the states pi reaches fit in max_states, else Monte Carlo
 * (mc_episodes from mc_seed). Each robot's best response is a heuristic
 * search (h = U_r) over the joint states with the other robot's actions the
 * policy's, within max_states. The policy is asked once per state per call.
 * 0, or -1 with `why` (the policy did not answer, memory). */
int sim_game_evaluate(sim_game_t *g, sim_game_policy_fn policy, void *ctx, double v_opt, sim_game_eval_t *out,
                      char *why, int why_size);

#endif
