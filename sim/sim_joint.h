/* sim_joint.h - the joint optimum of a map under the evaluation's dynamics,
 * and the equilibrium check of a pair of fixed policies.
 *
 * Robot count. sim_joint_solve dispatches on the map's num_robots: two
 * robots get the exact joint search below (sim_joint_solve_pair); 3 and 4
 * go to sim_joint_solve_many, the N-agent search of sim_mapf.h (A* with
 * operator decomposition, the same game for N robots). When it hits one of
 * its limits the optimum is not known (known == 0, the reason in
 * unknown_why): no number is reported that was not computed, and an
 * evaluation then counts as solved only when every robot arrives in its
 * single-agent shortest number of moves without a collision, which is
 * optimal whatever the optimum (no robot can arrive sooner). For N > 2 a
 * collision holds only the colliding robots, so a plan of minimum sum could
 * need one as a wait; the stored plan has the fewest collisions of the plans
 * of minimum sum (sim_mapf.h). On test_mapf's random maps no minimum sum
 * needed one (a minimum makespan did, in a few). The
 * equilibrium check (sim_joint_nash) is for two robots (sim_joint_nash_supported).
 *
 * The evaluation game: both robots start at their starts, every move
 * succeeds, the world decides bumps and collisions (sim_world_outcome, the
 * simulator's own code: libccd's decisions cached in the collide table), a
 * robot at its goal stays there for good, and there is no stay action: a
 * robot waits only by bumping a wall or the border, or by a collision (which
 * holds both robots). A robot's arrival step is the first step after which
 * it is at its goal.
 *
 * Search. Since an arrived robot never leaves its goal, the joint state
 * (both cells) says who has arrived, and the sum of the arrival steps is the
 * number of (step, robot still away) pairs: each step costs 2 while both are
 * away and 1 after the first arrival. So the search is one BFS over the
 * joint states with both robots away (there every plan costs 2 a step, so
 * BFS depth is optimal), plus, for each robot r, a single-robot BFS table
 * R_r(c): the other robot's remaining steps from cell c to its goal with r
 * parked at its goal. Every complete plan leaves the both-away states by
 * exactly one transition, at depth d: one robot arrives at step d+1 and the
 * other at d+1+R (R = 0 when both arrive together), so
 *   sum = 2(d+1) + R and makespan = d+1 + R,
 * minimised over those transitions. The BFS stops at the depth past which
 * neither can improve (see sim_joint.c), or explores every reachable state
 * with SIM_JOINT_FULL. Memory: 9 bytes per joint cell pair, freed on return.
 *
 * Collisions are allowed as waits, yet no optimal plan has one: a collision
 * leaves the joint state unchanged, and the dynamics do not depend on time,
 * so deleting that step gives a valid plan in which every robot still away
 * arrives one step sooner. Hence the optimum is reachable without a
 * collision, as "solved" requires (test_joint.c checks it against the search
 * with SIM_JOINT_NO_COLLIDE). */
#ifndef SIM_JOINT_H
#define SIM_JOINT_H

#include <stddef.h>
#include <stdint.h>

#include "sim_world.h"

/* The stored optimal plan: at most this many steps (longer: truncated). */
#define SIM_JOINT_PLAN_MAX 4096
/* Plan action of a robot already at its goal (it stays whatever it does). */
#define SIM_JOINT_AT_GOAL 4

/* Per-robot arrays hold num_robots entries; the rest are 0. */
typedef struct {
    uint16_t pos[APQ_MAX_ROBOTS];   /* every robot's cell before the step */
    uint8_t act[APQ_MAX_ROBOTS];    /* APQ_ACTION_N..E, or SIM_JOINT_AT_GOAL */
} sim_joint_step_t;

typedef struct {
    int num_robots;           /* the map's */
    int known;                /* 1: exists, the optimum and the plan were computed; 0: not known */
    char unknown_why[160];    /* when known == 0: why not ("" otherwise) */
    int exists;               /* 1: some joint plan brings every robot to its goal; 0: none, or not known */
    int32_t optimal_sum;      /* minimum sum of the arrival steps; -1 when none exists or not known */
    int32_t optimal_makespan; /* minimum of the largest arrival step; -1 when none exists or not known */
    int32_t shortest[APQ_MAX_ROBOTS]; /* each robot alone (sim_map_shortest), -1 unreachable */
    int32_t eval_cap;         /* steps an evaluation may take (see sim_joint_eval_cap) */
    /* one plan of minimum sum (the shortest of those): plan_len steps and
     * the final cells in plan_final; plan_arrival its arrival steps */
    int32_t plan_len;
    int32_t plan_arrival[APQ_MAX_ROBOTS];
    uint8_t plan_truncated;   /* the plan was longer than SIM_JOINT_PLAN_MAX: only its start kept */
    uint16_t plan_final[APQ_MAX_ROBOTS];
    sim_joint_step_t plan[SIM_JOINT_PLAN_MAX];
    /* what the search did */
    uint32_t states_expanded; /* both-away joint states taken from the queue */
    uint32_t depth_reached;   /* BFS depth of the last one */
} sim_joint_t;

/* flags: SIM_JOINT_FULL explores every reachable state (for measuring);
 * SIM_JOINT_NO_COLLIDE leaves out the collisions (waits by bumping only) */
enum { SIM_JOINT_FULL = 1, SIM_JOINT_NO_COLLIDE = 2 };

/* Solve the map of world `w` (sim_world_init'ed), dispatching on its
 * num_robots (above). 0, or -1 with a message in `why` when memory for the
 * search cannot be had. A map without any joint plan is not an error:
 * out->exists == 0; nor is an optimum not known: out->known == 0.
 * Milliseconds on the shipped maps; the runner that owns the run solves it
 * once and hands it to sim_run_start. */
int sim_joint_solve(const sim_world_t *w, int flags, sim_joint_t *out, char *why, int why_size);
/* The two-robot search (num_robots must be 2). */
int sim_joint_solve_pair(const sim_world_t *w, int flags, sim_joint_t *out, char *why, int why_size);
/* 3 or 4 robots: the N-agent search (sim_mapf_solve, default limits).
 * Fills out's robot count, shortest paths and eval cap, and when the search
 * proved its answer known = 1 with exists, the optimum and one plan;
 * otherwise known = 0 and unknown_why names the limit. SIM_JOINT_NO_COLLIDE
 * applies; SIM_JOINT_FULL has no meaning there. Same contract as
 * sim_joint_solve. */
int sim_joint_solve_many(const sim_world_t *w, int flags, sim_joint_t *out, char *why, int why_size);

/* 1 when some joint plan exists; 0 with the reason in `why` (a goal
 * unreachable alone, or robots that can never pass each other); -1 when it
 * is not known (j->known == 0), the reason in `why`. */
int sim_joint_plan_exists(const sim_joint_t *j, char *why, int why_size);

/* For the mains (apq_romgen, apq_sim, apq_batch), which refuse a map
 * without a joint plan before they build or run anything: solve w's map into
 * *out; 0 when a joint plan exists or is not known (every goal reachable
 * alone, the joint search not made: the run goes ahead with the optimum
 * unknown); otherwise -1 (the caller exits with 2) after "<prog>:
 * <map_path>: no joint plan: <why>; refused" on stderr, or "<prog>: <why>"
 * when the search finds no memory. */
int sim_joint_solve_required(const char *prog, const char *map_path, const sim_world_t *w, sim_joint_t *out);

/* The evaluation's step cap: 4 x the optimal makespan. Every plan of minimum
 * sum is at most optimal_sum <= N x optimal_makespan steps long, so for two
 * robots the cap is twice the longest optimal plan: a robot may yield and
 * still be seen to arrive. Without a joint plan, or with the optimum not
 * known: 4 x the longest single-agent shortest path. */
int32_t sim_joint_eval_cap(const sim_joint_t *j);

/* Jointly optimal: every robot arrived (arrival >= 0; j->num_robots of
 * them), no collision, and the sum of the arrival steps equals the optimum.
 * With the optimum not known: every robot arrived in its single-agent
 * shortest number of moves (a lower bound, so optimal), no collision. */
int sim_joint_is_optimal(const sim_joint_t *j, const int32_t *arrival, int32_t collisions);

/* ---- equilibrium of fixed policies ---------------------------------------- */

/* The check below is for two robots: 1 when w's map has two, else 0 with
 * the reason in `why` (a caller skips the check and says so). sim_joint_nash
 * and sim_joint_nash_ws return -2 for other maps. */
int sim_joint_nash_supported(const sim_world_t *w, char *why, int why_size);

/* Robot `robot`'s action (APQ_ACTION_N..E) in joint state (pos0, pos1); a
 * value above 3 means stay. Called at most once per robot and joint state
 * per sim_joint_nash call (the answers are cached). */
typedef uint8_t (*sim_joint_policy_fn)(void *ctx, int robot, uint16_t pos0, uint16_t pos1);

typedef struct {
    int32_t arrival[APQ_MAX_ROBOTS]; /* the pair's own arrival steps, -1 when not within the cap (or not checked) */
    int32_t collisions;       /* in the pair's own trajectory */
    int32_t steps;            /* length of that trajectory (both at goals, or the cap) */
    int32_t best_response[APQ_MAX_ROBOTS]; /* each robot's earliest arrival against the other's policy, -1: none
                               * within the cap (or not checked); entries from 2 on are -1 */
    uint8_t nash;             /* 1: arrival[r] == best_response[r] for both robots */
    uint8_t optimal;          /* 1: the pair's trajectory is jointly optimal (sim_joint_is_optimal) */
} sim_joint_nash_t;

/* Two robots. Play the pair of policies from the starts for at most `cap` steps, and
 * for each robot find by BFS over joint states (the other robot's action
 * always its policy's) the earliest step at which it could be at its goal,
 * within `cap`. The pair is a Nash equilibrium of the evaluation game when
 * neither robot could arrive earlier by deviating. `j` is w's joint optimum
 * (sim_joint_solve), for `optimal`. 0, -1 when memory cannot be had, -2
 * when w's map has more than two robots (out then says nothing: every
 * arrival and best response -1, nash 0). */
int sim_joint_nash(const sim_world_t *w, const sim_joint_t *j, sim_joint_policy_fn policy, void *ctx, int32_t cap,
                   sim_joint_nash_t *out);

/* The same check with buffers kept between calls, for a runner that checks
 * every evaluation (the batch runner): the per-call cost is then the search
 * alone, not clearing buffers of the map's size (cells^2: about 9 MB on
 * 31x31). Entries are stamped with a generation instead of cleared.
 * Zero-initialise (or sim_joint_nash_ws_init), use, sim_joint_nash_ws_free. */
typedef struct {
    size_t n;               /* joint cell pairs the buffers hold */
    uint16_t *memo;         /* [s * 2 + robot]: gen << 3 | (answer + 1), current when gen == memo_gen */
    uint16_t *seen;         /* [s]: == seen_gen when reached in the current search */
    uint32_t *queue;
    uint16_t memo_gen, seen_gen;
} sim_joint_nash_ws_t;

void sim_joint_nash_ws_init(sim_joint_nash_ws_t *ws);
void sim_joint_nash_ws_free(sim_joint_nash_ws_t *ws);
int sim_joint_nash_ws(const sim_world_t *w, const sim_joint_t *j, sim_joint_nash_ws_t *ws, sim_joint_policy_fn policy,
                      void *ctx, int32_t cap, sim_joint_nash_t *out);

#endif
