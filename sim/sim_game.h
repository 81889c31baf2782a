/* sim_game.h - the team game of the map's N = 2..4 robots under the real
 * dynamics: its optimum V*, and the value, regret and Nash epsilons of a
 * joint policy.
 *
 * The model (what the learning robots optimise; firmware/apq.c, sim/sim_run.c):
 *   - state: the joint state s = sum_k pos[k] * cells^(N-1-k), pos0 most
 *     significant (sim_game_state_of; for two robots pos0 * cells + pos1,
 *     sim_game_joint_state, the numbering of apq_joint_state), as uint64_t;
 *   - joint action: one of N, S, W, E per robot (no stay action), 4^N in all,
 *     numbered sum_k a_k 4^(N-1-k);
 *   - dynamics: sim_world_outcome, the simulator's own step. Each robot not at
 *     its goal succeeds with p = success_q16 / 65536, independently (up to
 *     2^N outcomes); a wall blocks; collided robots stay and cost
 *     reward_collision (sim_world.h's rounds); a robot at its goal stays and
 *     earns 0; the mistiming penalty (two robots only) when enabled.
 *     Rewards are the Q16.16 values the robots receive (reward / 65536.0);
 *   - terminal: only the joint goal (every robot at its goal), which ends a
 *     trial with APQ_FLAG_GOAL, the one state the robots' TD target treats as
 *     terminal (value 0). A robot at its own goal while the other is away is
 *     NOT terminal: it keeps playing (stays, earns 0, or a collision or
 *     mistiming reward). The trial's step cap ends a trial without
 *     APQ_FLAG_GOAL, and the robots bootstrap through it (r + gamma V(s')),
 *     so it is no part of what they optimise: the game here has no cap;
 *   - returns: robot r's is its own discounted sum sum_t gamma^t R_r(t); the
 *     team value is the sum over the robots. gamma is a parameter: for what the
 *     robots learn give the ROM's, APQ_GAMMA_Q16 / 65536.0.
 *
 * The heuristic: h(s) = sum_r U_r(pos_r), each robot's single-agent
 * optimal value (heur_solve, equation 7, solved here at the game's gamma).
 * It is an upper bound on the team value and consistent (one team backup
 * never raises it) when a collision costs no less than a step
 * (reward_collision <= (1 - gamma) U_r(c), which reward_collision <=
 * reward_step implies) and mistiming costs no less than a step: the partner
 * can only cost (for N robots as for two: a collision only holds robots). The search counts the backups that raised a value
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
 * 56 bytes a state and 8 to 16 of index (an exact evaluation 2^N x 48 + 1
 * more while it runs); sim_game_free returns it. A team backup costs 4^N x
 * (up to 2^N) world outcomes (robots at their goals: their actions are one).
 *
 * Limits: every table (the solve's, an exact evaluation's, each best
 * response's) holds at most max_states joint states. Over it: the solve
 * fails (V* unknown), an evaluation goes Monte Carlo (its interval: normal
 * approximation on the episode returns, mean +- 1.96 s / sqrt(n)), a best
 * response is unknown (NaN), never a number it did not solve. */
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

/* A joint policy: fill actions[0..N-1] (APQ_ACTION_N..E; room for
 * APQ_MAX_ROBOTS) for joint_state; return 0, or nonzero when it cannot
 * answer (the evaluation then fails). The signature of sim_policy_fn. */
typedef int (*sim_game_policy_fn)(void *ctx, uint64_t joint_state, uint8_t *actions);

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
    int robots;              /* the map's num_robots, 2..4 */
    uint64_t place[APQ_MAX_ROBOTS]; /* cells^(N-1-k): robot k's place value in a joint state */
    uint64_t start, goal;    /* joint states */
    double u[APQ_MAX_ROBOTS][SIM_MAP_MAX_CELLS]; /* single-agent values, the heuristic */
    uint8_t rank[APQ_MAX_ROBOTS][SIM_MAP_MAX_CELLS][4]; /* each action's place in the single-agent Q order, 0 best */
    uint8_t blocked[SIM_MAP_MAX_CELLS][4]; /* a move from the cell the walls or the border stop */
    /* The world's outcomes from one joint state, by the moves left after
     * failures and walls (5^N vectors; the collisions and rewards follow
     * from them alone): a backup's 4^N x 2^N outcomes need at most 5^N
     * calls of sim_world_outcome. Valid for oc_state while stamped oc_epoch. */
    struct sim_game_outcome *oc;
    uint32_t *oc_stamp, oc_epoch;
    uint64_t oc_state;
    uint16_t oc_pos[APQ_MAX_ROBOTS]; /* oc_state's positions */
    uint8_t oc_away[APQ_MAX_ROBOTS]; /* not at its goal there */
    int oc_nmask;                    /* its success draws (robots away only), in order */
    uint8_t oc_mask[1 << APQ_MAX_ROBOTS];
    double oc_prob[1 << APQ_MAX_ROBOTS];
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
    double v_start;          /* V*(start), the team's (sum of the robots' returns) */
    double h_start;          /* the heuristic there, sum_r U_r */
    uint32_t states_touched; /* joint states stored (VI: all; search: backed up) */
    uint64_t states_total;   /* joint states of the map: f (f - 1) ... (f - N + 1), f free cells */
    uint32_t iterations;     /* VI sweeps or search passes */
    uint64_t backups;        /* Bellman backups */
    uint32_t heuristic_raises; /* backups that raised a value (0: h consistent where used) */
} sim_game_solve_t;

/* w must outlive g. 0, or -1 with `why` (bad parameters, heur_solve failed). */
int sim_game_init(sim_game_t *g, const sim_world_t *w, const sim_game_params_t *p, char *why, int why_size);
void sim_game_free(sim_game_t *g);

/* The joint state of positions pos[0..N-1], and back. */
uint64_t sim_game_state_of(const sim_game_t *g, const uint16_t *pos);
void sim_game_pos_of(const sim_game_t *g, uint64_t joint_state, uint16_t *pos);
/* Two robots: pos0 * cells + pos1. */
static inline uint64_t sim_game_joint_state(const sim_game_t *g, int pos0, int pos1)
{
    return (uint64_t)pos0 * (uint64_t)g->cells + (uint64_t)pos1;
}
/* sum_r U_r(pos_r) (0 at the joint goal). */
double sim_game_heuristic(const sim_game_t *g, uint64_t joint_state);

/* Exact V* over all joint states by value iteration, with an optimal joint
 * action in each. 0, or -1 with `why` (more states than max_states, memory). */
int sim_game_solve_vi(sim_game_t *g, sim_game_solve_t *out, char *why, int why_size);
/* V*(start) by heuristic search over the states an optimal policy reaches.
 * 0; -2 with `why` when it needs more than max_states states (out->v_start
 * NaN, states_touched the cap, states_total set); -1 with `why` (memory). */
int sim_game_solve_search(sim_game_t *g, sim_game_solve_t *out, char *why, int why_size);

/* After a solve: V of a joint state (0 at the joint goal; NaN when not held). */
double sim_game_value(const sim_game_t *g, uint64_t joint_state);
/* The optimal joint policy as a sim_game_policy_fn (ctx: the sim_game_t).
 * After a search, a state off what the search solved is solved on demand
 * (the search continues from it), so the policy is total. */
int sim_game_optimal_policy(void *ctx, uint64_t joint_state, uint8_t *actions);

/* How a number was had: solved (to tolerance, no sampling), sampled (Monte
 * Carlo; a Nash epsilon whose best response is exact but whose policy
 * value is the sample mean, +- ci95_robot[r]), or not known (NaN). */
enum { SIM_GAME_EXACT = 0, SIM_GAME_MONTE_CARLO = 1, SIM_GAME_UNKNOWN = 2 };

typedef struct {
    int method;              /* of the policy's value: SIM_GAME_EXACT or SIM_GAME_MONTE_CARLO */
    int robots;              /* N: the entries of the per-robot arrays that count */
    double v_robot[APQ_MAX_ROBOTS]; /* V^pi_r(start): exact, or the sample means */
    double v_sum;
    double ci95_robot[APQ_MAX_ROBOTS]; /* half-widths of the 95% intervals (normal approximation on
                              * the episode returns, 1.96 s / sqrt(n)); 0 when exact */
    double ci95_sum;
    double v_opt;            /* the V*(start) given; NaN: not known */
    double regret;           /* v_opt - v_sum; NaN when v_opt is not known */
    int regret_method;       /* EXACT (both exact), MONTE_CARLO (v_sum sampled, +- ci95_sum), UNKNOWN */
    double best_response[APQ_MAX_ROBOTS]; /* robot r's best value against the others' policy, own return; NaN: did not fit */
    double nash_epsilon[APQ_MAX_ROBOTS];  /* best_response[r] - v_robot[r]; NaN when unknown */
    int nash_method[APQ_MAX_ROBOTS]; /* EXACT, MONTE_CARLO (exact best response - sampled value), UNKNOWN */
    uint32_t states;         /* exact: joint states pi reaches; MC: 0 */
    uint32_t br_states[APQ_MAX_ROBOTS]; /* states each best-response search stored */
    uint32_t policy_calls;   /* distinct joint states the policy was asked about */
    uint32_t episodes;       /* MC episodes (0 when exact) */
    uint32_t horizon;        /* MC steps an episode is cut at: gamma^H max|r| / (1 - gamma) <= tolerance */
    uint32_t heuristic_raises; /* in the best-response searches */
} sim_game_eval_t;

/* Evaluate `policy` from the start; v_opt = V*(start) (from a solve, or NaN).
 * Exact when the states pi reaches fit in max_states, else Monte Carlo
 * (mc_episodes from mc_seed, a stream of its own: a function of the
 * arguments only). Each robot's best response is a heuristic search (h =
 * U_r) over the joint states with the other robots' actions the policy's,
 * within max_states (else unknown). The policy is asked once per state per call.
 * 0, or -1 with `why` (the policy did not answer, memory). */
int sim_game_evaluate(sim_game_t *g, sim_game_policy_fn policy, void *ctx, double v_opt, sim_game_eval_t *out,
                      char *why, int why_size);

#endif
