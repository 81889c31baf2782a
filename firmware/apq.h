/* apq.h - Adaptive Play Q-learning (section III of the paper), one robot.
 *
 * The whole learning state of a robot is one apq_agent_t of fixed size:
 * the joint Q table Q[s][own action][other's action] for every joint state
 * s = pos0 * CELLS + pos1, the per-state history of the other robot's last
 * APQ_HISTORY_LEN actions, the RNG and a few counters. Sizes come from the
 * map at compile time (apq_map_config.h, generated per map into build/).
 * No heap, no floating point: the build checks both.
 *
 * Per observation (apq_step):
 *  1. learn (learning mode, not at a trial start): update
 *       Q(s, a) += alpha_t * (r + gamma * V(s') - Q(s, a)),  V(terminal) = 0,
 *     V(s') = max_a' sum_b Q(s', a', b) * C(b) / sum C, C = counts of the
 *     whole history of s' (uniform when empty); then push the other's
 *     action into the history of s.
 *  2. act: with probability epsilon_t a uniform action; otherwise sample
 *     sample_len entries of the history of s without replacement and play a
 *     best reply to that empirical distribution, ties broken uniformly.
 *     In evaluation mode: no exploration, no learning, the whole history,
 *     ties to the lowest action, no random draw at all.
 *  Schedules: x_t = x0 * D / (D + t), t = learning trials completed; D = 0
 *  keeps x constant. */
#ifndef APQ_H
#define APQ_H

#include <stddef.h>
#include <stdint.h>
#include "apq_map_config.h"
#include "apq_types.h"
#include "q16.h"
#include "rng.h"

#define APQ_NUM_CELLS (APQ_MAP_WIDTH * APQ_MAP_HEIGHT)
#define APQ_NUM_STATES (APQ_NUM_CELLS * APQ_NUM_CELLS)

/* p: length of the per-state history; 2 bits an action in a uint16_t. */
#ifndef APQ_HISTORY_LEN
#define APQ_HISTORY_LEN 8
#endif
_Static_assert(APQ_HISTORY_LEN >= 1 && APQ_HISTORY_LEN <= 8, "history packs into 16 bits");
_Static_assert(APQ_NUM_CELLS <= 65535, "cell index is 16 bits");

/* Width of a stored Q value. 32 (default): Q16.16, the values the robot
 * computes with. 16: Q2.13 (q16.h), half the table; every computation is
 * still in Q16.16, values are rounded when stored. Selected by the build
 * (make QBITS=16, which builds into build/maps-q16/ and build/arm-q16/). */
#ifndef APQ_Q_BITS
#define APQ_Q_BITS 32
#endif
#if APQ_Q_BITS == 32
typedef q16_16_t apq_q_t;
static inline q16_16_t apq_q_load(apq_q_t v) { return v; }
static inline apq_q_t apq_q_store(q16_16_t x) { return x; }
#elif APQ_Q_BITS == 16
typedef q2_13_t apq_q_t;
static inline q16_16_t apq_q_load(apq_q_t v) { return q16_widen_q2_13(v); }
static inline apq_q_t apq_q_store(q16_16_t x) { return q16_narrow_q2_13(x); }
#else
#error "APQ_Q_BITS must be 32 or 16"
#endif

/* Error codes are negative so that a non-negative return can carry a value. */
enum { APQ_OK = 0, APQ_ERR_PARAM = -1, APQ_ERR_OBS = -2 };

typedef struct {
    q16_16_t alpha0;               /* initial learning rate, (0, 1] */
    uint32_t alpha_decay_trials;   /* D of the alpha schedule; 0: constant */
    q16_16_t epsilon0;             /* initial exploration probability, [0, 1] */
    uint32_t epsilon_decay_trials; /* D of the epsilon schedule; 0: constant */
    uint8_t sample_len;            /* l, 1..APQ_HISTORY_LEN */
    uint8_t informed;              /* 1: equation 6 from ROM; 0: all zeros */
} apq_params_t;

typedef struct {
    uint8_t robot_id;      /* 0 .. APQ_NUM_ROBOTS - 1 */
    uint8_t have_prev;     /* prev_* describe the step being answered */
    uint8_t prev_action;
    uint8_t pad_;
    uint32_t prev_state;
    apq_params_t params;
    rng_t rng;
    uint64_t updates;              /* Q updates made */
    uint32_t action_mismatches;    /* sim echoed another own action than ours */
    uint32_t invalid_obs;          /* observations refused */
    apq_q_t q[APQ_NUM_STATES][APQ_NUM_ACTIONS][APQ_NUM_ACTIONS]; /* read with apq_q_load */
    uint16_t hist_bits[APQ_NUM_STATES];  /* newest action in the low 2 bits */
    uint8_t hist_len[APQ_NUM_STATES];
} apq_agent_t;

/* The learning state's RAM budget: the table, the histories and 128 bytes. */
#define APQ_AGENT_BUDGET_BYTES APQ_AGENT_BYTES(APQ_NUM_STATES, sizeof(apq_q_t))
_Static_assert(sizeof(apq_agent_t) <= APQ_AGENT_BUDGET_BYTES, "agent over its RAM budget");

/* Single-agent Q values of equation 7, per robot, cell and action (ROM). */
extern const q16_16_t apq_rom_single_q[APQ_NUM_ROBOTS][APQ_NUM_CELLS][APQ_NUM_ACTIONS];

int apq_params_check(const apq_params_t *params);

/* Reset the agent: Q from ROM (informed) or zeros, empty histories. */
int apq_init(apq_agent_t *agent, uint8_t robot_id, const apq_params_t *params, uint64_t seed);

/* One observation in, one action out: APQ_ACTION_N..E, APQ_ACTION_NONE for a
 * TRIAL_END or SHUTDOWN observation, APQ_ACTION_INVALID for a malformed one
 * (counted, state untouched). */
uint8_t apq_step(apq_agent_t *agent, const apq_obs_t *obs);

/* FNV-1a 32 of the Q table, values taken as little-endian int32 Q16.16
 * (a 16-bit table is widened first). */
uint32_t apq_q_checksum(const apq_agent_t *agent);

/* ---- the parts of apq_step, exposed for the unit tests ---- */
uint32_t apq_joint_state(uint16_t pos0, uint16_t pos1);
q16_16_t apq_schedule(q16_16_t x0, uint32_t decay_trials, uint32_t trial);
void apq_history_push(apq_agent_t *agent, uint32_t state, uint8_t other_action);
/* counts[b] over the whole history; uniform 1s when it is empty. Returns the total. */
uint32_t apq_history_counts(const apq_agent_t *agent, uint32_t state, uint32_t counts[APQ_NUM_ACTIONS]);
/* counts[b] over a sample of sample_len entries drawn without replacement. */
uint32_t apq_history_sample(apq_agent_t *agent, uint32_t state, uint32_t counts[APQ_NUM_ACTIONS]);
/* Best reply to counts; random ties when rng != NULL, else lowest action. */
uint8_t apq_best_reply(const apq_agent_t *agent, uint32_t state, const uint32_t counts[APQ_NUM_ACTIONS], rng_t *rng);
/* V(s): value of the best reply to the whole history of s, rounded to q16. */
q16_16_t apq_state_value(const apq_agent_t *agent, uint32_t state);
/* The Q update of one (s, a_own, a_other) with reward and next state. */
void apq_update(apq_agent_t *agent, uint32_t state, uint8_t own, uint8_t other,
                q16_16_t reward, uint32_t next_state, int terminal, q16_16_t alpha);

#endif
