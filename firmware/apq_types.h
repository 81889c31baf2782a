/* apq_types.h - the robot's input/output contract, shared with the world.
 *
 * An observation is what the simulator tells a robot each step; the robot
 * answers with one action. The numbers equal the constants of
 * lcmtypes/apq_step_t.lcm and apq_action_t.lcm, so the process mains copy
 * fields across without translation tables. */
#ifndef APQ_TYPES_H
#define APQ_TYPES_H

#include <stdint.h>
#include "q16.h"

/* APQ_MAX_ROBOTS: the most robots a map may have (starts A-D, goals a-d),
 * and the size of every per-robot array that crosses a layer or a bus
 * (observations, world steps, messages); a map's own count is
 * sim_map_t.num_robots at run time. APQ_NUM_ROBOTS: the robots of the map a
 * robot's learner is built for. Until every layer reads the map's count,
 * it is 2 here. */
#define APQ_MAX_ROBOTS 4
#ifndef APQ_NUM_ROBOTS
#define APQ_NUM_ROBOTS 2
#endif
_Static_assert(APQ_NUM_ROBOTS >= 2 && APQ_NUM_ROBOTS <= APQ_MAX_ROBOTS, "2 to APQ_MAX_ROBOTS robots");

enum { APQ_ACTION_N = 0, APQ_ACTION_S = 1, APQ_ACTION_W = 2, APQ_ACTION_E = 3,
       APQ_ACTION_NONE = 4, APQ_ACTION_INVALID = 0xFF };
#define APQ_NUM_ACTIONS 4

/* RAM an agent may take (apq.h applies it to the build's map; apq_romgen
 * refuses a map over a host budget with it before anything is compiled):
 * the joint Q table of `states` states at `q_bytes` a value, the per-state
 * histories (2 + 1 bytes) and 128 bytes for the rest. */
#define APQ_AGENT_BYTES(states, q_bytes) \
    ((uint64_t)(states) * (APQ_NUM_ACTIONS * APQ_NUM_ACTIONS * (uint64_t)(q_bytes) + 3u) + 128u)

/* The world values a robot's ROM is built for (equation 7 depends on them),
 * or a world's own, Q16.16, as the messages state them. A 0 means "not
 * stated" (a sender that does not say) and is not compared: no valid gamma,
 * success probability or step reward is 0. */
typedef struct {
    int32_t gamma_q16, success_q16, reward_step_q16;
} apq_rom_values_t;

enum { APQ_MODE_LEARN = 0, APQ_MODE_EVAL = 1 };

enum {
    APQ_FLAG_TRIAL_START = 1, /* first observation of a trial: nothing to learn */
    APQ_FLAG_TRIAL_END = 2,   /* last observation: learn, answer APQ_ACTION_NONE */
    APQ_FLAG_GOAL = 4,        /* with TRIAL_END: joint goal reached (terminal) */
    APQ_FLAG_SHUTDOWN = 8,    /* run over */
    /* With APQ_MODE_EVAL and TRIAL_START: a policy query, one lone
     * evaluation step at any joint state between trials, asking for the
     * greedy action there (the simulator evaluating the learned policy).
     * The core needs no flag for it (an evaluation step changes nothing it
     * learns with); it tells readers of the steps that no trial starts. */
    APQ_FLAG_QUERY = 16
};

typedef struct {
    uint32_t trial;           /* learning trials completed before this one */
    uint8_t mode;             /* APQ_MODE_* */
    uint8_t flags;            /* APQ_FLAG_* */
    uint16_t pos[APQ_MAX_ROBOTS];         /* cell index y * width + x of each robot */
    uint8_t last_action[APQ_MAX_ROBOTS];  /* actions of the previous step */
    q16_16_t reward[APQ_MAX_ROBOTS];      /* rewards of the previous step */
} apq_obs_t;

#endif
