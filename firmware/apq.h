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

/* Two learners share this API. The pair learner (apq.c) is the two-robot
 * one: a dense or sparse table of whole Q rows per joint state. The
 * N-robot learner (apq_multi.c), for maps of 3 or 4 robots, keeps only the
 * Q values it has learned (a row has 4^N of them) in a sparse value store;
 * built for 2 robots (make's test variant, APQ_LEARNER_MULTI=1) it learns
 * exactly what the pair learner does (tests/unit/multi/). */
#ifndef APQ_LEARNER_MULTI
#define APQ_LEARNER_MULTI (APQ_NUM_ROBOTS > 2)
#endif
_Static_assert(APQ_LEARNER_MULTI || APQ_NUM_ROBOTS == 2, "the pair learner is for two robots");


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

/* Store kinds, as reports and checkpoints name them. */
enum { APQ_STORE_DENSE = 0, APQ_STORE_SPARSE = 1, APQ_STORE_VALUES = 2 };

#if APQ_LEARNER_MULTI
#include "apq_multi.h"
#else
#define APQ_NUM_STATES (APQ_NUM_CELLS * APQ_NUM_CELLS)
/* A joint state: pos0 * APQ_NUM_CELLS + pos1. */
typedef uint32_t apq_state_t;

/* ---- the Q store: QSTORE=dense (default) or QSTORE=sparse -------------------
 * Dense (APQ_QSTORE_SPARSE 0): a row of Q values and a history for every
 * joint state, APQ_NUM_STATES of them, initialised at apq_init.
 * Sparse (APQ_QSTORE_SPARSE 1): an open-addressing table of APQ_SLOTS joint
 * states, each slot the state's key, its Q row and its history. A state is
 * stored when it is first learned in; a state that is not stored reads as
 * its initial values (equation 6 from ROM when informed, zeros otherwise)
 * and an empty history. When a new state finds no free slot within
 * APQ_PROBE_MAX probes (the table is full) its update is skipped and counted
 * (skipped_updates) and the robot keeps acting from the initial values
 * there. Hash and probing: firmware/README.md, "The sparse Q store". */
#ifndef APQ_QSTORE_SPARSE
#define APQ_QSTORE_SPARSE 0
#endif

#if APQ_QSTORE_SPARSE
/* Capacity rule (per map, overridable with make APQ_SLOTS=N): 512, the
 * smallest power of two above twice the most joint states informed robots
 * were measured to learn in (224 to 242, 5x5 to 31x31), and the largest
 * whose agent fits 64 KiB of RAM with 32-bit Q and 32 KiB with 16-bit Q;
 * fewer when the map has fewer joint states (the next power of two above
 * APQ_NUM_STATES). Uninformed robots learn in far more states: they fill
 * the table and their further new states are skipped and counted. */
#ifndef APQ_SLOTS
#if APQ_NUM_STATES <= 2
#define APQ_SLOTS 2
#elif APQ_NUM_STATES <= 4
#define APQ_SLOTS 4
#elif APQ_NUM_STATES <= 8
#define APQ_SLOTS 8
#elif APQ_NUM_STATES <= 16
#define APQ_SLOTS 16
#elif APQ_NUM_STATES <= 32
#define APQ_SLOTS 32
#elif APQ_NUM_STATES <= 64
#define APQ_SLOTS 64
#elif APQ_NUM_STATES <= 128
#define APQ_SLOTS 128
#elif APQ_NUM_STATES <= 256
#define APQ_SLOTS 256
#else
#define APQ_SLOTS 512
#endif
#endif
/* log2(APQ_SLOTS), for the hash's shift. */
#if APQ_SLOTS == 2
#define APQ_SLOT_BITS 1
#elif APQ_SLOTS == 4
#define APQ_SLOT_BITS 2
#elif APQ_SLOTS == 8
#define APQ_SLOT_BITS 3
#elif APQ_SLOTS == 16
#define APQ_SLOT_BITS 4
#elif APQ_SLOTS == 32
#define APQ_SLOT_BITS 5
#elif APQ_SLOTS == 64
#define APQ_SLOT_BITS 6
#elif APQ_SLOTS == 128
#define APQ_SLOT_BITS 7
#elif APQ_SLOTS == 256
#define APQ_SLOT_BITS 8
#elif APQ_SLOTS == 512
#define APQ_SLOT_BITS 9
#elif APQ_SLOTS == 1024
#define APQ_SLOT_BITS 10
#elif APQ_SLOTS == 2048
#define APQ_SLOT_BITS 11
#elif APQ_SLOTS == 4096
#define APQ_SLOT_BITS 12
#elif APQ_SLOTS == 8192
#define APQ_SLOT_BITS 13
#elif APQ_SLOTS == 16384
#define APQ_SLOT_BITS 14
#elif APQ_SLOTS == 32768
#define APQ_SLOT_BITS 15
#elif APQ_SLOTS == 65536
#define APQ_SLOT_BITS 16
#else
#error "APQ_SLOTS must be a power of two from 2 to 65536"
#endif
/* Probes before a new state counts as not fitting: bounds the work of a
 * step (three lookups) however full the table is. */
#ifndef APQ_PROBE_MAX
#define APQ_PROBE_MAX 32
#endif
_Static_assert(APQ_PROBE_MAX >= 1, "at least one probe");
#define APQ_STORE_KIND APQ_STORE_SPARSE
#define APQ_STORE_CAPACITY ((uint32_t)APQ_SLOTS)
#else
#define APQ_STORE_KIND APQ_STORE_DENSE
#define APQ_STORE_CAPACITY ((uint32_t)APQ_NUM_STATES)
#endif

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
#if APQ_QSTORE_SPARSE
    uint64_t skipped_updates;      /* updates of states that found no slot */
    uint32_t slots_used;
    uint32_t pad2_;
    /* Struct of arrays: probing reads only the keys (APQ_SLOTS * 4 bytes). */
    uint32_t slot_key[APQ_SLOTS];  /* joint state + 1; 0: free */
    apq_q_t slot_q[APQ_SLOTS][APQ_NUM_ACTIONS][APQ_NUM_ACTIONS]; /* read with apq_q_load */
    uint16_t slot_hist_bits[APQ_SLOTS];
    uint8_t slot_hist_len[APQ_SLOTS];
#else
    apq_q_t q[APQ_NUM_STATES][APQ_NUM_ACTIONS][APQ_NUM_ACTIONS]; /* read with apq_q_load */
    uint16_t hist_bits[APQ_NUM_STATES];  /* newest action in the low 2 bits */
    uint8_t hist_len[APQ_NUM_STATES];
#endif
} apq_agent_t;

/* The learning state's RAM budget: the table, the histories and 128 bytes. */
#if APQ_QSTORE_SPARSE
/* The sparse table: per slot a 4-byte key, a Q row and a history. */
#define APQ_AGENT_BUDGET_BYTES (APQ_AGENT_BYTES(APQ_SLOTS, sizeof(apq_q_t)) + 4u * (uint64_t)APQ_SLOTS)
#else
#define APQ_AGENT_BUDGET_BYTES APQ_AGENT_BYTES(APQ_NUM_STATES, sizeof(apq_q_t))
#endif
_Static_assert(sizeof(apq_agent_t) <= APQ_AGENT_BUDGET_BYTES, "agent over its RAM budget");



#endif /* !APQ_LEARNER_MULTI: the pair learner's store */

/* How full the store is (make it part of every report). Dense: capacity
 * APQ_NUM_STATES, used = states learned in (a non-empty history), never a
 * skip. Sparse: capacity APQ_SLOTS, used = slots taken. With enough slots
 * both stores give the same `used` for the same run. */
typedef struct {
    uint8_t kind;              /* APQ_STORE_DENSE or APQ_STORE_SPARSE */
    uint32_t capacity;
    uint32_t used;
    uint64_t skipped_updates;
    /* The N-robot learner's value store (APQ_STORE_VALUES; 0 for the
     * others, which keep whole rows): its capacity and values stored. */
    uint32_t value_capacity;
    uint32_t values_used;
} apq_store_stats_t;

/* Single-agent Q values of equation 7, per robot, cell and action (ROM). */
extern const q16_16_t apq_rom_single_q[APQ_NUM_ROBOTS][APQ_NUM_CELLS][APQ_NUM_ACTIONS];

int apq_params_check(const apq_params_t *params);

/* Reset the agent: Q from ROM (informed) or zeros, empty histories. */
int apq_init(apq_agent_t *agent, uint8_t robot_id, const apq_params_t *params, uint64_t seed);

/* One observation in, one action out: APQ_ACTION_N..E, APQ_ACTION_NONE for a
 * TRIAL_END or SHUTDOWN observation, APQ_ACTION_INVALID for a malformed one
 * (counted, state untouched). */
uint8_t apq_step(apq_agent_t *agent, const apq_obs_t *obs);

/* What the agent answers an evaluation step (APQ_MODE_EVAL) in the joint
 * state `state` (pos0 * APQ_NUM_CELLS + pos1): a best reply to the whole
 * history there, ties to the lowest action, no random draw (the very code
 * apq_step runs). Read-only: it changes nothing, not even have_prev.
 * APQ_ACTION_INVALID for a state outside the table. */
uint8_t apq_greedy_action(const apq_agent_t *agent, apq_state_t state);

/* apq_greedy_action's choice and what it rests on: eu[a], the expected
 * utility of each own action against the whole history times the history's
 * weight total (*total; the uniform distribution's when the history is
 * empty), and the state's history length. Read-only. */
uint8_t apq_greedy_explain(const apq_agent_t *agent, apq_state_t state, int64_t eu[APQ_NUM_ACTIONS],
                           uint32_t *total, uint32_t *hist_len);

/* The joint state of the robots' cells pos[0..APQ_NUM_ROBOTS-1]:
 * sum_k pos[k] * APQ_NUM_CELLS^(N-1-k), robot 0 most significant (for two
 * robots pos0 * APQ_NUM_CELLS + pos1). */
apq_state_t apq_state_of(const uint16_t pos[APQ_MAX_ROBOTS]);

/* FNV-1a 32 of the whole Q table, every joint state in order, values taken
 * as little-endian int32 Q16.16 (a 16-bit table is widened first). A state
 * the sparse store does not hold counts with its initial values, so both
 * stores give the same checksum for the same Q function. */
uint32_t apq_q_checksum(const apq_agent_t *agent);

/* A hint that the agent will soon act in the joint state (pos0, pos1): start
 * loading its Q row and history into the cache. A driver of several agents
 * in one process (sim_drive) calls it for all of them, early, so that their
 * cache misses overlap each other and the world's step; in a dense table of
 * many megabytes those misses are about half of a step. Changes nothing the
 * agent computes. Only where it pays: a dense table of at least
 * APQ_PREFETCH_MIN_BYTES (smaller ones stay in the cache, and the sparse
 * store's few KiB do); elsewhere, and on compilers without the builtin, it
 * is nothing. */
#define APQ_PREFETCH_MIN_BYTES (1u << 20)
#if APQ_LEARNER_MULTI || APQ_QSTORE_SPARSE
#define APQ_PREFETCH_USEFUL 0
#else
#define APQ_PREFETCH_USEFUL \
    ((uint64_t)APQ_NUM_STATES * APQ_NUM_ACTIONS * APQ_NUM_ACTIONS * sizeof(apq_q_t) >= APQ_PREFETCH_MIN_BYTES)
#endif
#if defined(__GNUC__)
/* Always inlined: a separate function holding only prefetches counts for GCC
 * as one without effects, and its calls are then deleted as dead code. */
__attribute__((always_inline))
#endif
static inline void apq_prefetch(const apq_agent_t *agent, const uint16_t pos[APQ_MAX_ROBOTS])
{
#if !APQ_LEARNER_MULTI && !APQ_QSTORE_SPARSE && defined(__GNUC__)
    const uint16_t pos0 = pos[0], pos1 = pos[1];
    if (!APQ_PREFETCH_USEFUL || pos0 >= APQ_NUM_CELLS || pos1 >= APQ_NUM_CELLS) { return; }
    const uint32_t s = (uint32_t)pos0 * APQ_NUM_CELLS + pos1;
    const char *row = (const char *)&agent->q[s][0][0];
    __builtin_prefetch(row);
    __builtin_prefetch(row + sizeof agent->q[s] - 1); /* a row may span two cache lines */
    __builtin_prefetch(&agent->hist_bits[s]);
    __builtin_prefetch(&agent->hist_len[s]);
#else
    (void)agent; (void)pos;
#endif
}

void apq_store_stats(const apq_agent_t *agent, apq_store_stats_t *stats);

/* Consistency of a learning state read from outside (a checkpoint): 0 when
 * every history length is in range and every stored key is where its probe
 * sequence finds it, and the used counts count them. */
int apq_state_check(const apq_agent_t *agent);

q16_16_t apq_schedule(q16_16_t x0, uint32_t decay_trials, uint32_t trial);

#if !APQ_LEARNER_MULTI
/* Q(state, own, other) in Q16.16 and the history length of a state, from
 * either store (initial values for a state not stored). Read-only. */
q16_16_t apq_q_value(const apq_agent_t *agent, uint32_t state, unsigned own, unsigned other);
unsigned apq_history_len(const apq_agent_t *agent, uint32_t state);

/* ---- the parts of apq_step, exposed for the unit tests ---- */
uint32_t apq_joint_state(uint16_t pos0, uint16_t pos1);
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
#endif /* !APQ_LEARNER_MULTI */

#endif
