/* sim_world.h - the two-robot grid world of section V: one joint step.
 *
 * Each robot's move succeeds with probability success_q16/65536, otherwise
 * the robot stays. A move into a wall or the border is blocked (the robot
 * stays, the normal step reward applies). A robot at its goal stays there
 * and earns 0. If the two footprints touch during the step (libccd, see
 * sim_collide.h), no transition is made and both get reward_collision.
 * Otherwise every robot not yet at its goal gets reward_step. With the
 * mistiming penalty on, the step in which one robot reaches its goal while
 * the other is still away gives both robots reward_mistime instead. */
#ifndef SIM_WORLD_H
#define SIM_WORLD_H

#include <stdint.h>
#include "q16.h"
#include "rng.h"
#include "sim_collide.h"
#include "sim_map.h"

/* The defaults (the paper's values) are the parameter table's:
 * proc_params_world_defaults() in proc/proc_params.h. */
typedef struct {
    double success_prob;   /* (0, 1] */
    double footprint;      /* (0, 1) */
    double reward_step;    /* -0.04 in the paper */
    double reward_collision; /* -0.1 in the paper */
    int mistime_enabled;
    double reward_mistime; /* -0.15 in the paper's mistiming case */
} sim_world_params_t;

typedef struct sim_world {
    sim_map_t map;
    sim_collide_t col;
    sim_world_params_t params;
    int32_t success_q16;
    q16_16_t reward_step_q16, reward_collision_q16, reward_mistime_q16;
    int shortest[APQ_NUM_ROBOTS];
} sim_world_t;

typedef struct {
    uint16_t next[APQ_NUM_ROBOTS];
    q16_16_t reward[APQ_NUM_ROBOTS];
    uint8_t collided;      /* robot-robot collision: nothing moved */
    uint8_t bumped[APQ_NUM_ROBOTS];     /* move blocked by a wall or the border */
    uint8_t failed[APQ_NUM_ROBOTS];     /* move did not succeed (stochastic) */
} sim_step_result_t;

/* 0, or -1 with a message in `why` when a parameter is out of range. The
 * map's joint optimum is not the world's: whoever runs the world solves it
 * (sim_joint_solve, sim_joint.h) and hands it to the run (sim_run_start). */
int sim_world_init(sim_world_t *w, const sim_map_t *map, const sim_world_params_t *p, char *why, int why_size);

/* One joint step from pos with actions act (APQ_ACTION_N..E; anything else
 * means stay). rng == NULL: every move succeeds and nothing is drawn;
 * otherwise one draw per robot not at its goal, robot 0 first. */
void sim_world_step(const sim_world_t *w, const uint16_t pos[APQ_NUM_ROBOTS], const uint8_t act[APQ_NUM_ROBOTS],
                    rng_t *rng, sim_step_result_t *out);

/* The same step with the success of each robot's move given (1: succeeds):
 * the deterministic core, used by the joint value iteration in the tests. */
void sim_world_outcome(const sim_world_t *w, const uint16_t pos[APQ_NUM_ROBOTS], const uint8_t act[APQ_NUM_ROBOTS],
                       const uint8_t success[APQ_NUM_ROBOTS], sim_step_result_t *out);

/* Where a robot alone at `cell` ends after a successful `action`: the
 * neighbour, or `cell` when a wall or the border blocks it (single-agent model). */
int sim_world_single_next(const sim_world_t *w, int cell, int action);

#endif
