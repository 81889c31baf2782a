/* sim_mapf.h - the joint optimum of a map with 2 to APQ_MAX_ROBOTS robots:
 * an N-agent search (A* with operator decomposition) under the world's own
 * collision rule.
 *
 * The game is sim_joint.h's evaluation game for N robots: all robots start
 * at their starts, every move succeeds, the world decides bumps and
 * collisions (sim_world_outcome with w->map.num_robots robots: every pair
 * whose swept footprints touch stays, repeated until no pair touches), a
 * robot at its goal stays there for good, and there is no stay action: a
 * robot waits only by bumping a wall or the border, or by a collision. A
 * robot's arrival step is the first step after which it is at its goal.
 * Collisions are allowed (as waits): for N > 2 a collision holds only the
 * colliding robots while the others move, so unlike N = 2 it can be part of
 * an optimal plan. Two objectives, each with its own search and status:
 *   sum       the minimum sum of the arrival steps (each step costs the
 *             number of robots still away; an arrived robot never leaves);
 *   makespan  the minimum step after which every robot is at its goal.
 *
 * Search (sim_mapf.c explains why it is exact): best-first over joint
 * states (the N cells), each joint step decomposed into one robot's move at
 * a time (Standley 2010, "operator decomposition"); the joint outcome of
 * the N chosen moves is asked of sim_world_outcome once the last robot
 * still away has chosen. Heuristic: from each robot's cell its single-agent
 * BFS distance d_r to its goal (sim_world_single_next's moves); sum of the
 * d_r for the sum, max for the makespan; admissible and consistent because
 * in the joint game every robot's path is a single-agent path with waits
 * inserted (bumps and collisions only delay). The sum search breaks ties in
 * the sum by the number of steps with a collision, then by the plan's
 * length: its plan is, of the plans of minimum sum, one with the fewest
 * collisions and of those the shortest (for two robots no optimal plan has
 * a collision, sim_joint.h, so it is as long as sim_joint's). The makespan
 * search is bounded above by that plan's length.
 *
 * Limits (sim_mapf_limits_t): joint states stored, bytes held, and optionally
 * wall-clock seconds, per search. A search that hits one reports
 * SIM_MAPF_UNKNOWN, never a number it has not proven. SIM_MAPF_NONE is
 * proven: every joint state reachable from the starts was expanded and none
 * has all robots at their goals. Memory: 28 bytes a stored joint state, 32
 * to 64 bytes of hash slots for it (at most half full), 32 bytes an
 * open-list entry (up to 4 per expansion of a robot's choice); all of it
 * counts against max_bytes, and all of it is freed on return. Time: one
 * sim_world_outcome and one hash probe per distinct joint action reached
 * through the decomposition, log(open) per heap entry. */
#ifndef SIM_MAPF_H
#define SIM_MAPF_H

#include <stdint.h>

#include "apq_types.h"
#include "sim_world.h"

/* The stored plan: at most this many steps (longer: truncated). */
#define SIM_MAPF_PLAN_MAX 4096
/* Plan action of a robot already at its goal (it stays whatever it does). */
#define SIM_MAPF_AT_GOAL 4

/* Default limits, per search: about 1 GiB at the byte limit. */
#define SIM_MAPF_DEFAULT_MAX_STATES (1u << 25)
#define SIM_MAPF_DEFAULT_MAX_BYTES ((uint64_t)1 << 30)
/* The most joint states a search may store whatever the limits say (keeps
 * the costs' arithmetic in 64 bits, see sim_mapf.c). */
#define SIM_MAPF_MAX_STATES_CAP (1u << 28)

typedef enum {
    SIM_MAPF_OPTIMAL = 0, /* the value is the optimum */
    SIM_MAPF_NONE = 1,    /* proven: no plan brings every robot to its goal */
    SIM_MAPF_UNKNOWN = 2, /* a limit was hit first: the value is unknown (-1) */
} sim_mapf_status_t;

/* Which objectives to solve; SIM_MAPF_NO_COLLIDE leaves out every joint
 * action in which some robots collide (waits by bumping only), for
 * comparing with the game where collisions are allowed as waits. */
enum { SIM_MAPF_SUM = 1, SIM_MAPF_MAKESPAN = 2, SIM_MAPF_BOTH = 3, SIM_MAPF_NO_COLLIDE = 4 };

typedef struct {
    uint32_t max_states; /* joint states a search may store; 0: SIM_MAPF_DEFAULT_MAX_STATES; capped at _CAP */
    uint64_t max_bytes;  /* bytes a search may hold; 0: SIM_MAPF_DEFAULT_MAX_BYTES */
    double max_seconds;  /* wall-clock seconds a search may take; 0: no time limit (then the result is
                          * deterministic: the same map and limits give the same answer) */
} sim_mapf_limits_t;

typedef struct {
    uint16_t pos[APQ_MAX_ROBOTS]; /* every robot's cell before the step */
    uint8_t act[APQ_MAX_ROBOTS];  /* APQ_ACTION_N..E, or SIM_MAPF_AT_GOAL */
} sim_mapf_step_t;

typedef struct {
    uint64_t expanded;   /* joint states taken from the open list and expanded */
    uint64_t generated;  /* open-list entries pushed (joint states and intermediate ones) */
    uint32_t stored;     /* joint states stored (the closed set and the frontier) */
    uint64_t peak_bytes; /* most bytes the search held */
    double seconds;      /* wall clock */
    char limit[96];      /* the limit that was hit, "" when none */
} sim_mapf_stats_t;

typedef struct {
    int num_robots;
    int32_t shortest[APQ_MAX_ROBOTS]; /* each robot alone, -1 unreachable */
    sim_mapf_status_t sum_status, makespan_status;
    int32_t optimal_sum;      /* minimum sum of the arrival steps; -1 unless sum_status is OPTIMAL */
    int32_t optimal_makespan; /* minimum makespan; -1 unless makespan_status is OPTIMAL */
    /* one plan of minimum sum, the shortest of those (when sum_status is OPTIMAL) */
    int32_t plan_len;
    int32_t plan_arrival[APQ_MAX_ROBOTS];
    int32_t plan_collisions;  /* steps of the plan in which some robots collided (as waits) */
    uint8_t plan_truncated;   /* longer than SIM_MAPF_PLAN_MAX: only its start kept */
    uint16_t plan_final[APQ_MAX_ROBOTS];
    sim_mapf_step_t plan[SIM_MAPF_PLAN_MAX];
    sim_mapf_stats_t sum_stats, makespan_stats; /* what each search did */
} sim_mapf_t;

/* Limits at their defaults. */
void sim_mapf_default_limits(sim_mapf_limits_t *lim);

/* Solve w's map (sim_world_init'ed, 2..APQ_MAX_ROBOTS robots) for the
 * objectives in `objectives`; lim == NULL: the defaults. 0, with the
 * statuses in *out (memory that cannot be had is a limit: UNKNOWN); -1 with a
 * message in `why` for a world it cannot search (robot count out of range).
 * Objectives not asked for stay UNKNOWN with -1. */
int sim_mapf_solve(const sim_world_t *w, int objectives, const sim_mapf_limits_t *lim, sim_mapf_t *out, char *why,
                   int why_size);

/* "optimal", "none" or "unknown". */
const char *sim_mapf_status_name(sim_mapf_status_t s);

#endif
