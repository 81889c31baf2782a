/* sim_world.h - the grid world of section V for the map's 2 to 4 robots:
 * one joint step, all robots moving at once.
 *
 * Each robot's move succeeds with probability success_q16/65536, otherwise
 * the robot stays. A move into a wall or the border is blocked (the robot
 * stays, the normal step reward applies). A robot at its goal stays there
 * and earns 0. Collisions (libccd, see sim_collide.h) are settled in rounds:
 * every pair whose footprints touch under the moves of the round (all pairs
 * judged on the same moves, so robot order does not matter) is collided, and
 * both robots of such a pair stay; the rounds repeat until no pair touches.
 * So a robot stopped by a collision can stop a robot that was following it
 * in the next round. Collided robots stay and get reward_collision (even at
 * their goals); every other robot moves and gets reward_step, 0 when at its
 * goal before the step. For two robots this is the rule of the paper: on a
 * collision nothing moves and both get reward_collision. The mistiming
 * penalty is for two robots only (sim_world_init refuses it for more): the
 * step in which one robot reaches its goal while the other is still away
 * gives both robots reward_mistime instead. */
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
    int shortest[APQ_MAX_ROBOTS];  /* each robot's solo shortest path (map.num_robots of them) */
} sim_world_t;

/* Entries from map.num_robots on are 0. */
typedef struct {
    uint16_t next[APQ_MAX_ROBOTS];
    q16_16_t reward[APQ_MAX_ROBOTS];
    uint8_t collided;      /* any robot-robot collision in this step */
    uint8_t bumped[APQ_MAX_ROBOTS];     /* move blocked by a wall or the border */
    uint8_t failed[APQ_MAX_ROBOTS];     /* move did not succeed (stochastic) */
    uint8_t collided_robot[APQ_MAX_ROBOTS]; /* this robot collided, so stayed */
} sim_step_result_t;

/* 0, or -1 with a message in `why` when a parameter is out of range. The
 * map's joint optimum is not the world's: whoever runs the world solves it
 * (sim_joint_solve, sim_joint.h) and hands it to the run (sim_run_start). */
int sim_world_init(sim_world_t *w, const sim_map_t *map, const sim_world_params_t *p, char *why, int why_size);

/* One joint step of the map's num_robots robots from pos with actions act
 * (APQ_ACTION_N..E; anything else means stay); the arrays hold at least
 * num_robots entries. rng == NULL: every move succeeds and nothing is drawn;
 * otherwise one draw per robot not at its goal, robot 0 first. */
void sim_world_step(const sim_world_t *w, const uint16_t *pos, const uint8_t *act, rng_t *rng,
                    sim_step_result_t *out);

/* The same step with the success of each robot's move given (1: succeeds):
 * the deterministic core, used by the joint searches and value iterations. */
void sim_world_outcome(const sim_world_t *w, const uint16_t *pos, const uint8_t *act, const uint8_t *success,
                       sim_step_result_t *out);

/* Where a robot alone at `cell` ends after a successful `action`: the
 * neighbour, or `cell` when a wall or the border blocks it (single-agent model). */
int sim_world_single_next(const sim_world_t *w, int cell, int action);

#endif
