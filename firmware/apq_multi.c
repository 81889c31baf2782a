/* apq_multi.c - Adaptive Play Q-learning for one of N robots, integer only.
 *
 * The algorithm of apq.c (read its comments and apq.h's first) for a game
 * of N players: the joint state is the N cells, the history of a state
 * holds the others' joint actions, and the best reply is to the empirical
 * distribution of those joint actions. Random draws are made in the same
 * order as apq.c's, so that built for two robots (APQ_LEARNER_MULTI=1) the
 * two learners learn the same values step for step (tests/unit/multi/).
 *
 * Expected utilities are sums over history entries: eu(a) = sum over the
 * entries e of Q(s, a, b_e), which is the pair learner's sum_b Q(s, a, b)
 * * count(b) term for term. A state with an empty history has never been
 * learned in (a history entry is pushed with every update, and only then
 * is a value stored), so all its values are initial and the uniform
 * distribution over the 4^(N-1) joint actions gives eu(a) = 4^(N-1) x
 * Q_init(a) exactly, with no need to read 4^(N-1) values. */
#include "apq.h"

#include <string.h>

#include "apq_common.h"
#include "fnv1a.h"

#if APQ_LEARNER_MULTI

/* ---- keys and hashing ---------------------------------------------------- */

/* A joint state of the map (a function, so that a 32-bit key compares
 * without a warning on maps of exactly 2^32 states). */
static int state_in_range(uint64_t s) { return s < APQ_NUM_STATES_U64; }

/* Fibonacci hashing of a 64-bit key: the top bits of key * 2^64/phi. */
static inline uint32_t home_of(uint64_t key, uint32_t slots)
{
    const uint64_t h = key * 11400714819323198485ull;
    /* slots: a power of two known at compile time, so its log2 folds to a constant */
    return (uint32_t)(h >> (64u - (uint32_t)__builtin_ctz(slots)));
}

#define STATE_PROBES (APQ_PROBE_MAX < APQ_STATE_SLOTS ? APQ_PROBE_MAX : APQ_STATE_SLOTS)
#define VALUE_PROBES (APQ_PROBE_MAX < APQ_VALUE_SLOTS ? APQ_PROBE_MAX : APQ_VALUE_SLOTS)

/* The slot holding state s, or -1 with *free_slot the first free slot of
 * its probe sequence (-1 when none within the bound). */
static int32_t state_find(const apq_agent_t *agent, apq_state_t s, int32_t *free_slot)
{
    *free_slot = -1;
    if (s >= APQ_KEY_FREE) { return -1; } /* never stored (see apq_multi.h) */
    const apq_key_t key = (apq_key_t)s;
    uint32_t i = home_of(key, APQ_STATE_SLOTS);
    for (uint32_t k = 0; k < STATE_PROBES; k++) {
        const apq_key_t got = agent->state_key[i];
        if (got == key) { return (int32_t)i; }
        if (got == APQ_KEY_FREE) {
            *free_slot = (int32_t)i;
            return -1;
        }
        i = (i + k + 1u) & (APQ_STATE_SLOTS - 1u);
    }
    *free_slot = -1;
    return -1;
}

static inline uint32_t value_key_of(uint32_t state_slot, unsigned own, uint32_t others)
{
    return (state_slot * APQ_NUM_ACTIONS + own) * APQ_JOINT_OTHER + others + 1u;
}

static int32_t value_find(const apq_agent_t *agent, uint32_t key, int32_t *free_slot)
{
    uint32_t i = home_of(key, APQ_VALUE_SLOTS);
    for (uint32_t k = 0; k < VALUE_PROBES; k++) {
        const uint32_t got = agent->value_key[i];
        if (got == key) { return (int32_t)i; }
        if (got == 0) {
            *free_slot = (int32_t)i;
            return -1;
        }
        i = (i + k + 1u) & (APQ_VALUE_SLOTS - 1u);
    }
    *free_slot = -1;
    return -1;
}

/* ---- joint states and actions ------------------------------------------- */

apq_state_t apq_state_of(const uint16_t pos[APQ_MAX_ROBOTS])
{
    apq_state_t s = 0;
    for (unsigned r = 0; r < APQ_NUM_ROBOTS; r++) { s = s * APQ_NUM_CELLS + pos[r]; }
    return s;
}

/* The cell of robot r in joint state s. */
static inline uint32_t cell_of(apq_state_t s, unsigned r)
{
    if (APQ_NUM_STATES_U64 <= UINT32_MAX) { /* 32-bit divisions: no __aeabi_uldivmod on the M4 */
        uint32_t s32 = (uint32_t)s;
        for (unsigned k = APQ_NUM_ROBOTS - 1u; k > r; k--) { s32 /= APQ_NUM_CELLS; }
        return s32 % APQ_NUM_CELLS;
    }
    for (unsigned k = APQ_NUM_ROBOTS - 1u; k > r; k--) { s /= APQ_NUM_CELLS; }
    return (uint32_t)(s % APQ_NUM_CELLS);
}

/* The others' joint action b of the robots' actions, from robot `me`'s side. */
static inline uint32_t others_of(unsigned me, const uint8_t actions[APQ_MAX_ROBOTS])
{
    uint32_t b = 0, shift = 0;
    for (unsigned r = 0; r < APQ_NUM_ROBOTS; r++) {
        if (r == me) { continue; }
        b |= (uint32_t)(actions[r] & 3u) << shift;
        shift += 2u;
    }
    return b;
}

/* ---- reading a state ----------------------------------------------------- */

/* A state's history, 32 or 48 bits. */
static inline uint64_t hist_of(const apq_agent_t *agent, uint32_t slot)
{
#if APQ_HIST_HIGH
    return agent->state_hist_lo[slot] | (uint64_t)agent->state_hist_hi[slot] << 32;
#else
    return agent->state_hist_lo[slot];
#endif
}

static inline void hist_set(apq_agent_t *agent, uint32_t slot, uint64_t bits)
{
    agent->state_hist_lo[slot] = (uint32_t)bits;
#if APQ_HIST_HIGH
    agent->state_hist_hi[slot] = (uint16_t)(bits >> 32);
#endif
}

typedef struct {
    apq_state_t s;
    int32_t slot;          /* state slot, -1: not stored (all values initial) */
    uint64_t hist_bits;
    uint8_t hist_len;
    q16_16_t init[APQ_NUM_ACTIONS]; /* Q_init(s, a), as stored and loaded */
} view_t;

/* State s read for robot `agent`, whose cell in s is own (the step knows it
 * from the observation; view_of decodes it from s). */
static view_t view_at(const apq_agent_t *agent, apq_state_t s, uint32_t own)
{
    view_t v = {.s = s, .slot = -1};
    int32_t free_slot;
    v.slot = state_find(agent, s, &free_slot);
    if (v.slot >= 0) {
        v.hist_bits = hist_of(agent, (uint32_t)v.slot);
        v.hist_len = agent->state_hist_len[v.slot];
    }
    for (int a = 0; a < APQ_NUM_ACTIONS; a++) {
        /* equation 6: Q(s, <a_j, a_-j>) = Q_single(s_j, a_j) */
        v.init[a] = apq_q_load(apq_q_store(agent->params.informed ? apq_rom_single_q[agent->robot_id][own][a] : 0));
    }
    return v;
}

static view_t view_of(const apq_agent_t *agent, apq_state_t s)
{
    return view_at(agent, s, cell_of(s, agent->robot_id));
}

static inline q16_16_t value_at(const apq_agent_t *agent, const view_t *v, unsigned own, uint32_t others)
{
    if (v->slot < 0) { return v->init[own]; }
    int32_t free_slot;
    const int32_t i = value_find(agent, value_key_of((uint32_t)v->slot, own, others), &free_slot);
    return i >= 0 ? apq_q_load(agent->value_q[i]) : v->init[own];
}

static inline uint32_t history_entry(const view_t *v, unsigned k)
{
    return (uint32_t)((v->hist_bits >> (APQ_HIST_ENTRY_BITS * k)) & (APQ_JOINT_OTHER - 1u));
}

/* eu[a] over the entries `idx[0..n-1]` of the history (all of it when idx
 * is NULL; the uniform distribution when the history is empty). Returns
 * the weight total. */
static uint32_t utilities(const apq_agent_t *agent, const view_t *v, const uint8_t *idx, unsigned n,
                          int64_t eu[APQ_NUM_ACTIONS])
{
    if (v->hist_len == 0) {
        for (int a = 0; a < APQ_NUM_ACTIONS; a++) { eu[a] = (int64_t)v->init[a] * APQ_JOINT_OTHER; }
        return APQ_JOINT_OTHER;
    }
    for (int a = 0; a < APQ_NUM_ACTIONS; a++) { eu[a] = 0; }
    for (unsigned k = 0; k < n; k++) {
        const uint32_t b = history_entry(v, idx ? idx[k] : k);
        for (unsigned a = 0; a < APQ_NUM_ACTIONS; a++) { eu[a] += value_at(agent, v, a, b); }
    }
    return n;
}

static uint32_t whole_history(const apq_agent_t *agent, const view_t *v, int64_t eu[APQ_NUM_ACTIONS])
{
    return utilities(agent, v, NULL, v->hist_len, eu);
}

/* eu over a sample of l entries drawn without replacement (apq.c's partial
 * Fisher-Yates, the same draws); the whole history when it has <= l. */
static void sampled_history(apq_agent_t *agent, const view_t *v, int64_t eu[APQ_NUM_ACTIONS])
{
    const unsigned n = v->hist_len, l = agent->params.sample_len;
    if (n <= l) {
        whole_history(agent, v, eu);
        return;
    }
    uint8_t idx[APQ_HISTORY_LEN];
    for (unsigned k = 0; k < n; k++) { idx[k] = (uint8_t)k; }
    for (unsigned i = 0; i < l; i++) {
        unsigned j = i + rng_below(&agent->rng, n - i);
        uint8_t t = idx[i];
        idx[i] = idx[j];
        idx[j] = t;
    }
    utilities(agent, v, idx, l, eu);
}

/* V(s): the best expected utility against the whole history, divided by
 * the total and rounded to nearest, half away from zero (apq.c's). */
static q16_16_t state_value(const apq_agent_t *agent, const view_t *v)
{
    int64_t eu[APQ_NUM_ACTIONS];
    const uint32_t total = whole_history(agent, v, eu);
    return apq_best_value(eu, total);
}

/* ---- writing ------------------------------------------------------------- */

/* The update of Q(s, own, others) towards target, and the push of `others`
 * into the history of s: both or neither (a table without room skips both,
 * counted). A state slot taken for an update that then finds no value slot
 * is given back: it is the last key inserted, so no probe sequence passes
 * through it. */
static void learn(apq_agent_t *agent, apq_state_t s, unsigned own, uint32_t others, q16_16_t target, q16_16_t alpha)
{
    int32_t free_slot;
    int32_t si = state_find(agent, s, &free_slot);
    const int new_state = si < 0;
    if (new_state) {
        if (free_slot < 0) {
            agent->skipped_updates++;
            return;
        }
        si = free_slot;
        agent->state_key[si] = (apq_key_t)s;
        hist_set(agent, (uint32_t)si, 0);
        agent->state_hist_len[si] = 0;
        agent->states_used++;
    }
    const uint32_t key = value_key_of((uint32_t)si, own, others);
    int32_t vi = value_find(agent, key, &free_slot);
    if (vi < 0) {
        if (free_slot < 0) {
            if (new_state) {
                agent->state_key[si] = APQ_KEY_FREE;
                agent->states_used--;
            }
            agent->skipped_updates++;
            return;
        }
        vi = free_slot;
        agent->value_key[vi] = key;
        const uint32_t cell = cell_of(s, agent->robot_id);
        agent->value_q[vi] = apq_q_store(agent->params.informed ? apq_rom_single_q[agent->robot_id][cell][own] : 0);
        agent->values_used++;
    }
    agent->value_q[vi] = apq_q_store(apq_learned_value(apq_q_load(agent->value_q[vi]), target, alpha));
    agent->updates++;
    hist_set(agent, (uint32_t)si, (hist_of(agent, (uint32_t)si) << APQ_HIST_ENTRY_BITS) | others);
    if (agent->state_hist_len[si] < APQ_HISTORY_LEN) { agent->state_hist_len[si]++; }
}

/* ---- the API --------------------------------------------------------------- */

int apq_init(apq_agent_t *agent, uint8_t robot_id, const apq_params_t *params, uint64_t seed)
{
    if (robot_id >= APQ_NUM_ROBOTS || apq_params_check(params) != APQ_OK) { return APQ_ERR_PARAM; }
    memset(agent, 0, sizeof(*agent));
    agent->robot_id = robot_id;
    apq_params_copy(&agent->params, params);
    rng_seed(&agent->rng, seed);
    for (uint32_t i = 0; i < APQ_STATE_SLOTS; i++) { agent->state_key[i] = APQ_KEY_FREE; }
    return APQ_OK;
}

uint8_t apq_greedy_action(const apq_agent_t *agent, apq_state_t state)
{
    if (!state_in_range(state)) { return APQ_ACTION_INVALID; }
    const view_t v = view_of(agent, state);
    int64_t eu[APQ_NUM_ACTIONS];
    whole_history(agent, &v, eu);
    return apq_choose_best(eu, NULL);
}

uint8_t apq_greedy_explain(const apq_agent_t *agent, apq_state_t state, int64_t eu[APQ_NUM_ACTIONS],
                           uint32_t *total, uint32_t *hist_len)
{
    const view_t v = view_of(agent, state);
    *total = whole_history(agent, &v, eu);
    *hist_len = v.hist_len;
    return apq_choose_best(eu, NULL);
}

uint8_t apq_step(apq_agent_t *agent, const apq_obs_t *obs)
{
    const int screened = apq_step_screen(agent, obs);
    if (screened >= 0) { return (uint8_t)screened; }
    const unsigned me = agent->robot_id;
    const apq_state_t state = apq_state_of(obs->pos);
    const int learning = obs->mode == APQ_MODE_LEARN;
    /* s' read once, for V(s') and to act, unless the update wrote to it. */
    view_t v;
    int have_view = 0;

    if (learning && !(obs->flags & APQ_FLAG_TRIAL_START) && agent->have_prev) {
        if (obs->last_action[me] != agent->prev_action) { agent->action_mismatches++; }
        const q16_16_t alpha = apq_schedule(agent->params.alpha0, agent->params.alpha_decay_trials, obs->trial);
        q16_16_t target = obs->reward[me];
        if (!(obs->flags & APQ_FLAG_GOAL)) {
            v = view_at(agent, state, obs->pos[me]);
            have_view = 1;
            target = q16_add(target, q16_mul(APQ_GAMMA_Q16, state_value(agent, &v)));
        }
        learn(agent, agent->prev_state, agent->prev_action, others_of(me, obs->last_action), target, alpha);
        if (agent->prev_state == state) { have_view = 0; } /* its history just grew */
    }
    agent->have_prev = 0;
    if (obs->flags & APQ_FLAG_TRIAL_END) { return APQ_ACTION_NONE; }
    if (!have_view) { v = view_at(agent, state, obs->pos[me]); }

    uint8_t action;
    int64_t eu[APQ_NUM_ACTIONS];
    if (!learning) {
        whole_history(agent, &v, eu);
        action = apq_choose_best(eu, NULL);
    } else {
        const q16_16_t eps = apq_schedule(agent->params.epsilon0, agent->params.epsilon_decay_trials, obs->trial);
        if (rng_chance_q16(&agent->rng, eps)) {
            action = (uint8_t)rng_below(&agent->rng, APQ_NUM_ACTIONS);
        } else {
            sampled_history(agent, &v, eu);
            action = apq_choose_best(eu, &agent->rng);
        }
        agent->have_prev = 1;
        agent->prev_state = state;
        agent->prev_action = action;
    }
    return action;
}

#if APQ_NUM_ROBOTS == 2
/* Two robots: the pair learner's checksum (apq.h), every joint state and
 * value in order, so that the two learners can be compared by it. */
uint32_t apq_q_checksum(const apq_agent_t *agent)
{
    uint32_t h = FNV1A32_INIT;
    for (apq_state_t st = 0; st < APQ_NUM_STATES_U64; st++) {
        const view_t v = view_of(agent, st);
        for (unsigned a = 0; a < APQ_NUM_ACTIONS; a++) {
            for (uint32_t b = 0; b < APQ_JOINT_OTHER; b++) {
                h = fnv1a32_u32le(h, (uint32_t)value_at(agent, &v, a, b));
            }
        }
    }
    return h;
}
#else
/* N > 2 robots: the table has 4^N C^N values, too many to hash in order.
 * The checksum sums, modulo 2^32, the FNV-1a 32 of every stored value's
 * (joint state, own action, others' joint action, value) as little-endian
 * u64, u32, u32, i32: independent of where the values sit in the table.
 * A stored value that equals its initial value still counts. */
uint32_t apq_q_checksum(const apq_agent_t *agent)
{
    uint32_t sum = 0;
    for (uint32_t i = 0; i < APQ_VALUE_SLOTS; i++) {
        const uint32_t key = agent->value_key[i];
        if (key == 0) { continue; }
        const uint32_t k = key - 1u, others = k % APQ_JOINT_OTHER, own = (k / APQ_JOINT_OTHER) % APQ_NUM_ACTIONS;
        const uint32_t slot = k / APQ_ROW_VALUES;
        const uint64_t s = agent->state_key[slot];
        uint32_t h = FNV1A32_INIT;
        h = fnv1a32_u32le(h, (uint32_t)s);
        h = fnv1a32_u32le(h, (uint32_t)(s >> 32));
        h = fnv1a32_u32le(h, own);
        h = fnv1a32_u32le(h, others);
        h = fnv1a32_u32le(h, (uint32_t)apq_q_load(agent->value_q[i]));
        sum += h;
    }
    return sum;
}
#endif

void apq_store_stats(const apq_agent_t *agent, apq_store_stats_t *stats)
{
    stats->kind = APQ_STORE_KIND;
    stats->capacity = APQ_STATE_SLOTS;
    stats->used = agent->states_used;
    stats->skipped_updates = agent->skipped_updates;
    stats->value_capacity = APQ_VALUE_SLOTS;
    stats->values_used = agent->values_used;
}

int apq_state_check(const apq_agent_t *agent)
{
    uint32_t used = 0;
    for (uint32_t i = 0; i < APQ_STATE_SLOTS; i++) {
        const apq_key_t key = agent->state_key[i];
        if (agent->state_hist_len[i] > APQ_HISTORY_LEN) { return APQ_ERR_PARAM; }
        if (key == APQ_KEY_FREE) { continue; }
        int32_t free_slot;
        if (!state_in_range(key) || state_find(agent, key, &free_slot) != (int32_t)i) { return APQ_ERR_PARAM; }
        used++;
    }
    if (used != agent->states_used) { return APQ_ERR_PARAM; }
    used = 0;
    for (uint32_t i = 0; i < APQ_VALUE_SLOTS; i++) {
        const uint32_t key = agent->value_key[i];
        if (key == 0) { continue; }
        const uint32_t slot = (key - 1u) / APQ_ROW_VALUES;
        int32_t free_slot;
        if (slot >= APQ_STATE_SLOTS || agent->state_key[slot] == APQ_KEY_FREE ||
            value_find(agent, key, &free_slot) != (int32_t)i) {
            return APQ_ERR_PARAM;
        }
        used++;
    }
    if (used != agent->values_used) { return APQ_ERR_PARAM; }
    if (agent->robot_id >= APQ_NUM_ROBOTS || apq_params_check(&agent->params) != APQ_OK) { return APQ_ERR_PARAM; }
    return APQ_OK;
}

#endif /* APQ_LEARNER_MULTI */
