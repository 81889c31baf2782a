/* sim_env.h - the world as a reinforcement-learning environment: a thin,
 * handle-based API over sim_world for foreign callers (the Python binding
 * host_tools/apq_tools/env.py loads it from build/lib/libapq_world.so).
 *
 * One environment is a world (map and parameters), the robots' cells, the
 * step count of the current episode and the world's random generator. The
 * generator is seeded as the run driver seeds it (sim_run_start: rng_seed
 * with the run seed) and, like the run's, goes on across episodes until it
 * is seeded again: the episodes of an environment seeded with S, reset
 * before each and stepped with the same actions, are the learning trials
 * of the batch runner's run with seed S, draw for draw. An episode with
 * every move succeeding and nothing drawn (the run's evaluation trials) is
 * a deterministic one (sim_env_reset). Episodes end when every robot is at
 * its goal (terminated) or after step_cap steps (truncated). */
#ifndef SIM_ENV_H
#define SIM_ENV_H

#include <stddef.h>
#include <stdint.h>
#include "sim_world.h"

typedef struct {
    sim_world_params_t world;
    uint32_t step_cap;            /* steps before an episode is truncated, >= 1 */
} sim_env_params_t;

typedef struct {
    sim_world_t world;
    uint32_t step_cap;            /* the environment's */
    uint32_t episode_cap;         /* the current episode's */
    rng_t rng;
    uint16_t pos[APQ_MAX_ROBOTS];
    uint32_t steps;               /* of the current episode */
    uint8_t deterministic;        /* this episode: every move succeeds, nothing drawn */
} sim_env_t;

/* One step's outcome; entries from num_robots on are 0. */
typedef struct {
    int64_t cell[APQ_MAX_ROBOTS];     /* the cells after the step (a binding's observation, copied as is) */
    uint16_t pos[APQ_MAX_ROBOTS];     /* the same cells */
    int32_t reward_q16[APQ_MAX_ROBOTS]; /* Q16.16, as the robots receive it */
    double reward[APQ_MAX_ROBOTS];    /* the same, reward_q16 / 65536 exactly */
    uint8_t collided[APQ_MAX_ROBOTS]; /* stayed because of a robot-robot collision */
    uint8_t bumped[APQ_MAX_ROBOTS];   /* move blocked by a wall or the border */
    uint8_t failed[APQ_MAX_ROBOTS];   /* move did not succeed (stochastic) */
    uint32_t steps;                   /* of the episode, this one included */
    uint8_t terminated;               /* every robot at its goal */
    uint8_t truncated;                /* steps reached step_cap (and not terminated) */
} sim_env_step_t;

/* The sizes of sim_env_t (for a caller that allocates it) and of
 * sim_env_step_t (for a binding to check its copy of the layout). */
size_t sim_env_size(void);
size_t sim_env_step_size(void);

/* Initialise `env` from map text (`file` names it in messages and gives the
 * map its name) and parameters; the generator is seeded with 1 (the
 * parameter table's default run seed) until sim_env_seed. 0, or 2 with a
 * message in `why`: a bad map (file:line:col: message) or parameter. */
int sim_env_init(sim_env_t *env, const char *text, size_t len, const char *file, const sim_env_params_t *p,
                 char *why, int why_size);

int sim_env_num_robots(const sim_env_t *env);
/* width, height; start, goal: num_robots cells each; wall: width * height bytes (1: wall). Any may be NULL. */
void sim_env_layout(const sim_env_t *env, int32_t *width, int32_t *height, uint16_t *start, uint16_t *goal,
                    uint8_t *wall);

/* Seed the world's generator as sim_run_start does for a run's seed. */
void sim_env_seed(sim_env_t *env, uint64_t seed);

/* Start an episode: every robot at its start, the step count 0; the
 * generator goes on. deterministic: every move of the episode succeeds and
 * nothing is drawn. step_cap: this episode's, 0 for the environment's (a
 * run's evaluations have a cap of their own). The start cells into pos
 * (num_robots of them; may be NULL). */
void sim_env_reset(sim_env_t *env, int deterministic, uint32_t step_cap, uint16_t *pos);

/* One joint step with actions act[0 .. num_robots-1] (0..3: N, S, W, E;
 * anything else: stay). A stochastic episode draws once per robot not at
 * its goal, robot 0 first (sim_world_step). Stepping an episode that has
 * ended goes on from where it ended (the caller's business). */
void sim_env_step(sim_env_t *env, const uint8_t *act, sim_env_step_t *out);

#endif
