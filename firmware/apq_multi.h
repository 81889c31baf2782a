/* apq_multi.h - the N-robot learner's store and learning state (included by
 * apq.h when APQ_LEARNER_MULTI; read apq.h first).
 *
 * For N robots a joint state is the N cells and a Q row has 4 x 4^(N-1)
 * values: the own action against every joint action of the others (256 at
 * N = 4). Most are never updated, and a value never updated equals its
 * initial one (equation 6 from ROM, informed, or 0), so the store keeps
 * only the values learned, in two open-addressing tables of fixed size:
 *   states: APQ_STATE_SLOTS joint states learned in, each its key and its
 *           history of the others' last APQ_HISTORY_LEN joint actions;
 *   values: APQ_VALUE_SLOTS Q values, each keyed by (state slot, own
 *           action, others' joint action).
 * A step reads at most APQ_HISTORY_LEN x 4 values (V(s') over the whole
 * history, the best reply over a sample), so memory grows with what is
 * learned, not with 4^N. An update that finds no free slot in either table
 * within APQ_PROBE_MAX probes is skipped whole (value and history) and
 * counted, as in the pair learner's sparse store.
 *
 * Hashing and probing as the pair learner's sparse store (Fibonacci
 * hashing, triangular probing). A state key is the joint state itself, 32
 * bits where the map's joint states fit (up to 4 robots on 256 cells, 3 on
 * 1625), and all ones marks a free slot: that number is no joint state, or
 * on a map of exactly 2^32 of them (4 robots, 256 cells) the state of every
 * robot in the last cell, which never happens (robots never share a cell)
 * and which the store refuses to hold. A value key is stored + 1, 0 free. */
#ifndef APQ_MULTI_H
#define APQ_MULTI_H

/* 4^(N-1): the others' joint actions; b = sum_j a_(j-th other) * 4^j,
 * the others taken in robot-id order. */
#define APQ_OTHERS (APQ_NUM_ROBOTS - 1)
#define APQ_JOINT_OTHER (1u << (2u * APQ_OTHERS))
#define APQ_ROW_VALUES (APQ_NUM_ACTIONS * APQ_JOINT_OTHER)

/* Joint states fit 64 bits: at most 4 robots of at most 4096 cells (sim_map.h). */
typedef uint64_t apq_state_t;
/* (no casts: #if evaluates it, in 64-bit arithmetic) */
#define APQ_NUM_STATES_PP (APQ_NUM_CELLS * APQ_NUM_CELLS * (APQ_NUM_ROBOTS > 2 ? APQ_NUM_CELLS : 1) * \
    (APQ_NUM_ROBOTS > 3 ? APQ_NUM_CELLS : 1))
#define APQ_NUM_STATES_U64 ((uint64_t)APQ_NUM_CELLS * APQ_NUM_CELLS * (APQ_NUM_ROBOTS > 2 ? APQ_NUM_CELLS : 1u) * \
    (APQ_NUM_ROBOTS > 3 ? APQ_NUM_CELLS : 1u))
#if APQ_NUM_STATES_PP <= 4294967296
typedef uint32_t apq_key_t;
#define APQ_KEY_FREE UINT32_MAX
#else
typedef uint64_t apq_key_t;
#define APQ_KEY_FREE UINT64_MAX
#endif

/* Capacities (make APQ_SLOTS=N and APQ_VALUE_SLOTS=N override them): the
 * defaults are sized for informed robots (measured in firmware/README.md,
 * "The N-robot store") and fit 64 KiB with 16-bit values. */
#ifndef APQ_SLOTS
#define APQ_SLOTS 2048
#endif
#ifndef APQ_VALUE_SLOTS
#define APQ_VALUE_SLOTS 4096
#endif
#define APQ_STATE_SLOTS APQ_SLOTS
_Static_assert(APQ_STATE_SLOTS >= 2 && APQ_STATE_SLOTS <= (1u << 22) && (APQ_STATE_SLOTS & (APQ_STATE_SLOTS - 1)) == 0,
               "APQ_SLOTS must be a power of two from 2 to 2^22");
_Static_assert(APQ_VALUE_SLOTS >= 2 && APQ_VALUE_SLOTS <= (1u << 26) && (APQ_VALUE_SLOTS & (APQ_VALUE_SLOTS - 1)) == 0,
               "APQ_VALUE_SLOTS must be a power of two");
#ifndef APQ_PROBE_MAX
#define APQ_PROBE_MAX 32
#endif
_Static_assert(APQ_PROBE_MAX >= 1, "at least one probe");

/* A history entry is one joint action of the others, 2(N-1) bits: the
 * history is 32 bits, and for four robots (48 bits) 16 more. */
#define APQ_HIST_ENTRY_BITS (2u * APQ_OTHERS)
#define APQ_HIST_HIGH (2 * (APQ_NUM_ROBOTS - 1) * APQ_HISTORY_LEN > 32)
_Static_assert(APQ_HIST_ENTRY_BITS * APQ_HISTORY_LEN <= 48, "history packs into 48 bits");

#define APQ_STORE_KIND APQ_STORE_VALUES
#define APQ_STORE_CAPACITY ((uint32_t)APQ_STATE_SLOTS)

typedef struct {
    uint8_t robot_id;      /* 0 .. APQ_NUM_ROBOTS - 1 */
    uint8_t have_prev;     /* prev_* describe the step being answered */
    uint8_t prev_action;
    uint8_t pad_[5];
    uint64_t prev_state;
    apq_params_t params;
    rng_t rng;
    uint64_t updates;              /* Q updates made */
    uint32_t action_mismatches;    /* sim echoed another own action than ours */
    uint32_t invalid_obs;          /* observations refused */
    uint64_t skipped_updates;      /* updates that found no slot */
    uint32_t states_used;
    uint32_t values_used;
    /* Struct of arrays: probing reads only the keys. */
    apq_key_t state_key[APQ_STATE_SLOTS];  /* joint state; APQ_KEY_FREE: free */
    uint32_t state_hist_lo[APQ_STATE_SLOTS]; /* the history, newest entry in the low bits */
#if APQ_HIST_HIGH
    uint16_t state_hist_hi[APQ_STATE_SLOTS]; /* its bits 32..47 */
#endif
    uint8_t state_hist_len[APQ_STATE_SLOTS];
    uint32_t value_key[APQ_VALUE_SLOTS];   /* (slot * 4 + own) * 4^(N-1) + others, + 1; 0: free */
    apq_q_t value_q[APQ_VALUE_SLOTS];      /* read with apq_q_load */
} apq_agent_t;

/* The learning state's RAM budget: the two tables and 128 bytes. */
#define APQ_STATE_BYTES (sizeof(apq_key_t) + 4u + 2u * APQ_HIST_HIGH + 1u)
#define APQ_AGENT_BUDGET_BYTES ((uint64_t)APQ_STATE_SLOTS * APQ_STATE_BYTES + \
    (uint64_t)APQ_VALUE_SLOTS * (4u + sizeof(apq_q_t)) + 128u)
_Static_assert(sizeof(apq_agent_t) <= APQ_AGENT_BUDGET_BYTES, "agent over its RAM budget");
_Static_assert((uint64_t)APQ_STATE_SLOTS * 4u * APQ_JOINT_OTHER < UINT32_MAX, "value keys fit 32 bits");

#endif
