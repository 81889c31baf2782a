/* apq.c - Adaptive Play Q-learning for one robot, integer only. */
#include "apq.h"

#include <string.h>

#include "apq_common.h"
#include "fnv1a.h"

#if !APQ_LEARNER_MULTI /* the N-robot learner is apq_multi.c */
_Static_assert(APQ_NUM_ROBOTS == 2, "a two-player game: the joint state (pos0, pos1) and the other robot");

/* ---- the store seam ------------------------------------------------------
 * The learning algorithm below sees a joint state only through these two
 * calls, so both stores share every line of it:
 *   store_read(agent, s, &tmp)  the state's Q row and history, for reading;
 *                               never inserts (tmp holds the initial values
 *                               of a state the sparse store does not hold);
 *   store_write(agent, s, &rec) the state's Q row and history, for writing;
 *                               inserts a new state; 0 when it does not fit.
 * The dense versions are plain indexing that the compiler inlines away. */
#define APQ_ROW (APQ_NUM_ACTIONS * APQ_NUM_ACTIONS)

typedef struct {           /* a state, read-only */
    const apq_q_t *q;      /* Q[own * APQ_NUM_ACTIONS + other] */
    uint16_t hist_bits;
    uint8_t hist_len;
} apq_view_t;

typedef struct {           /* a state, writable */
    apq_q_t *q;
    uint16_t *hist_bits;
    uint8_t *hist_len;
} apq_rec_t;

/* The initial Q row of joint state s: equation 6, Q(s, <a_j, a_-j>) =
 * Q_single(s_j, a_j) for every a_-j (informed), or zeros. */
static void initial_row(const apq_agent_t *agent, uint32_t s, apq_q_t row[APQ_ROW])
{
    if (!agent->params.informed) {
        for (int i = 0; i < APQ_ROW; i++) { row[i] = apq_q_store(0); }
        return;
    }
    const uint32_t own_cell = agent->robot_id == 0 ? s / APQ_NUM_CELLS : s % APQ_NUM_CELLS;
    for (int a = 0; a < APQ_NUM_ACTIONS; a++) {
        const apq_q_t v = apq_q_store(apq_rom_single_q[agent->robot_id][own_cell][a]);
        for (int b = 0; b < APQ_NUM_ACTIONS; b++) { row[a * APQ_NUM_ACTIONS + b] = v; }
    }
}

#if APQ_QSTORE_SPARSE
/* Fibonacci hashing (Knuth, multiplicative): the top APQ_SLOT_BITS bits of
 * key * 2^32/phi. Probing: triangular numbers, slot h + k(k+1)/2 at probe
 * k, which visits every slot of a power-of-two table once in APQ_SLOTS
 * probes; at most APQ_PROBE_MAX of them. */
#define APQ_PROBES (APQ_PROBE_MAX < APQ_SLOTS ? APQ_PROBE_MAX : APQ_SLOTS)

static inline uint32_t slot_home(uint32_t key)
{
    return (key * 2654435769u) >> (32 - APQ_SLOT_BITS);
}

/* The slot holding state s, or -1 with *free_slot the first free slot of
 * its probe sequence (-1 when none within the bound). */
static inline int32_t slot_find(const apq_agent_t *agent, uint32_t s, int32_t *free_slot)
{
    const uint32_t key = s + 1u;
    uint32_t i = slot_home(key);
    for (uint32_t k = 0; k < APQ_PROBES; k++) {
        const uint32_t got = agent->slot_key[i];
        if (got == key) { return (int32_t)i; }
        if (got == 0) {
            *free_slot = (int32_t)i;
            return -1;
        }
        i = (i + k + 1u) & (APQ_SLOTS - 1u);
    }
    *free_slot = -1;
    return -1;
}

static inline apq_view_t store_read(const apq_agent_t *agent, uint32_t s, apq_q_t tmp[APQ_ROW])
{
    int32_t free_slot;
    const int32_t i = slot_find(agent, s, &free_slot);
    if (i >= 0) {
        return (apq_view_t){&agent->slot_q[i][0][0], agent->slot_hist_bits[i], agent->slot_hist_len[i]};
    }
    initial_row(agent, s, tmp);
    return (apq_view_t){tmp, 0, 0};
}

static inline int store_write(apq_agent_t *agent, uint32_t s, apq_rec_t *rec)
{
    int32_t free_slot;
    int32_t i = slot_find(agent, s, &free_slot);
    if (i < 0) {
        if (free_slot < 0) {
            agent->skipped_updates++;
            return 0;
        }
        i = free_slot;
        agent->slot_key[i] = s + 1u;
        agent->slots_used++;
        initial_row(agent, s, &agent->slot_q[i][0][0]);
        agent->slot_hist_bits[i] = 0;
        agent->slot_hist_len[i] = 0;
    }
    *rec = (apq_rec_t){&agent->slot_q[i][0][0], &agent->slot_hist_bits[i], &agent->slot_hist_len[i]};
    return 1;
}

static void store_reset(apq_agent_t *agent)
{
    (void)agent; /* all slots free: apq_init zeroed the keys */
}
#else
static inline apq_view_t store_read(const apq_agent_t *agent, uint32_t s, apq_q_t tmp[APQ_ROW])
{
    (void)tmp;
    return (apq_view_t){&agent->q[s][0][0], agent->hist_bits[s], agent->hist_len[s]};
}

static inline int store_write(apq_agent_t *agent, uint32_t s, apq_rec_t *rec)
{
    *rec = (apq_rec_t){&agent->q[s][0][0], &agent->hist_bits[s], &agent->hist_len[s]};
    return 1;
}

static void store_reset(apq_agent_t *agent)
{
    if (!agent->params.informed) { return; } /* zeros: apq_init cleared the table */
    for (uint32_t s = 0; s < APQ_NUM_STATES; s++) { initial_row(agent, s, &agent->q[s][0][0]); }
}
#endif

/* ---- the learning algorithm (one code for both stores) ------------------ */

int apq_init(apq_agent_t *agent, uint8_t robot_id, const apq_params_t *params, uint64_t seed)
{
    if (robot_id >= APQ_NUM_ROBOTS || apq_params_check(params) != APQ_OK) { return APQ_ERR_PARAM; }
    memset(agent, 0, sizeof(*agent));
    agent->robot_id = robot_id;
    apq_params_copy(&agent->params, params);
    rng_seed(&agent->rng, seed);
    store_reset(agent);
    return APQ_OK;
}

uint32_t apq_joint_state(uint16_t pos0, uint16_t pos1)
{
    return (uint32_t)pos0 * APQ_NUM_CELLS + pos1;
}

apq_state_t apq_state_of(const uint16_t pos[APQ_MAX_ROBOTS])
{
    return apq_joint_state(pos[0], pos[1]);
}

static inline void history_push(const apq_rec_t *r, uint8_t other_action)
{
    *r->hist_bits = (uint16_t)((*r->hist_bits << 2) | (other_action & 3u));
    if (*r->hist_len < APQ_HISTORY_LEN) { (*r->hist_len)++; }
}

static uint8_t history_entry(const apq_view_t *v, unsigned k)
{
    return (uint8_t)((v->hist_bits >> (2u * k)) & 3u);
}

/* Set bits of a 16-bit word whose set bits are all at even positions. */
static inline uint32_t popcount_even16(uint32_t x)
{
    x = (x + (x >> 2)) & 0x3333u; /* pairs of entries: 0..2 in each nibble */
    x = (x + (x >> 4)) & 0x0F0Fu; /* 0..4 in each byte */
    return (x + (x >> 8)) & 0x1Fu;
}

/* counts[b] over the whole history (uniform 1s when it is empty), without
 * a loop or a branch: the entries are 2-bit fields, so among the n newest
 * the 1s, 2s and 3s are popcounts of the fields' low and high bits and the
 * 0s are the rest of n. Branch-free because the length was just loaded,
 * often from a cache miss: a mispredicted branch on it would hold back the
 * load of the Q row. */
static inline uint32_t history_counts(const apq_view_t *v, uint32_t counts[APQ_NUM_ACTIONS])
{
    const uint32_t n = v->hist_len, empty = n == 0;
    const uint32_t bits = v->hist_bits & ((1u << (2u * n)) - 1u); /* n <= 8: the shift is at most 16 */
    const uint32_t lo = bits & 0x5555u, hi = (bits >> 1) & 0x5555u;
    const uint32_t c3 = popcount_even16(lo & hi), c2 = popcount_even16(hi) - c3, c1 = popcount_even16(lo) - c3;
    counts[0] = n - c1 - c2 - c3 + empty;
    counts[1] = c1 + empty;
    counts[2] = c2 + empty;
    counts[3] = c3 + empty;
    return n + APQ_NUM_ACTIONS * empty;
}

static inline uint32_t history_sample(const apq_view_t *v, unsigned l, rng_t *rng, uint32_t counts[APQ_NUM_ACTIONS])
{
    unsigned n = v->hist_len;
    if (n <= l) { return history_counts(v, counts); }
    /* Partial Fisher-Yates over entry indices: l draws, no replacement. */
    uint8_t idx[APQ_HISTORY_LEN];
    for (unsigned k = 0; k < n; k++) { idx[k] = (uint8_t)k; }
    for (int b = 0; b < APQ_NUM_ACTIONS; b++) { counts[b] = 0; }
    for (unsigned i = 0; i < l; i++) {
        unsigned j = i + rng_below(rng, n - i);
        uint8_t t = idx[i];
        idx[i] = idx[j];
        idx[j] = t;
        counts[history_entry(v, idx[i])]++;
    }
    return l;
}

/* Expected utility of each own action, scaled by the count total (written
 * out: the hottest loop of a step). */
_Static_assert(APQ_NUM_ACTIONS == 4, "expected_utilities is written for 4 actions");
static inline void expected_utilities(const apq_q_t *q, const uint32_t counts[APQ_NUM_ACTIONS], int64_t eu[APQ_NUM_ACTIONS])
{
    const int64_t c0 = counts[0], c1 = counts[1], c2 = counts[2], c3 = counts[3];
    for (int a = 0; a < APQ_NUM_ACTIONS; a++) {
        const apq_q_t *r = q + a * APQ_NUM_ACTIONS;
        eu[a] = apq_q_load(r[0]) * c0 + apq_q_load(r[1]) * c1 + apq_q_load(r[2]) * c2 + apq_q_load(r[3]) * c3;
    }
}

static inline uint8_t best_reply(const apq_q_t *q, const uint32_t counts[APQ_NUM_ACTIONS], rng_t *rng)
{
    int64_t eu[APQ_NUM_ACTIONS];
    expected_utilities(q, counts, eu);
    return apq_choose_best(eu, rng);
}

/* V(s) of a state; eu gets its expected utilities against the whole history. */
static inline q16_16_t state_value(const apq_view_t *v, int64_t eu[APQ_NUM_ACTIONS])
{
    uint32_t counts[APQ_NUM_ACTIONS];
    uint32_t total = history_counts(v, counts);
    expected_utilities(v->q, counts, eu);
    return apq_best_value(eu, total);
}

/* r + gamma * V(s'), V(terminal) = 0, with s' already looked up; eu as
 * state_value's (untouched when terminal). */
static inline q16_16_t td_target_of(const apq_view_t *next, q16_16_t reward, int terminal, int64_t eu[APQ_NUM_ACTIONS])
{
    if (terminal) { return reward; }
    return q16_add(reward, q16_mul(APQ_GAMMA_Q16, state_value(next, eu)));
}

static inline q16_16_t td_target(const apq_agent_t *agent, q16_16_t reward, uint32_t next_state, int terminal,
                                 int64_t eu[APQ_NUM_ACTIONS])
{
    if (terminal) { return reward; }
    apq_q_t tmp[APQ_ROW];
    const apq_view_t next = store_read(agent, next_state, tmp);
    return td_target_of(&next, reward, terminal, eu);
}

static inline void q_learn(apq_agent_t *agent, apq_q_t *q, q16_16_t target, q16_16_t alpha)
{
    *q = apq_q_store(apq_learned_value(apq_q_load(*q), target, alpha));
    agent->updates++;
}

/* ---- the exposed parts, each one store lookup around the shared code ---- */

void apq_history_push(apq_agent_t *agent, uint32_t state, uint8_t other_action)
{
    apq_rec_t r;
    if (store_write(agent, state, &r)) { history_push(&r, other_action); }
}

uint32_t apq_history_counts(const apq_agent_t *agent, uint32_t state, uint32_t counts[APQ_NUM_ACTIONS])
{
    apq_q_t tmp[APQ_ROW];
    const apq_view_t v = store_read(agent, state, tmp);
    return history_counts(&v, counts);
}

uint32_t apq_history_sample(apq_agent_t *agent, uint32_t state, uint32_t counts[APQ_NUM_ACTIONS])
{
    apq_q_t tmp[APQ_ROW];
    const apq_view_t v = store_read(agent, state, tmp);
    return history_sample(&v, agent->params.sample_len, &agent->rng, counts);
}

uint8_t apq_best_reply(const apq_agent_t *agent, uint32_t state, const uint32_t counts[APQ_NUM_ACTIONS], rng_t *rng)
{
    apq_q_t tmp[APQ_ROW];
    const apq_view_t v = store_read(agent, state, tmp);
    return best_reply(v.q, counts, rng);
}

q16_16_t apq_state_value(const apq_agent_t *agent, uint32_t state)
{
    apq_q_t tmp[APQ_ROW];
    const apq_view_t v = store_read(agent, state, tmp);
    int64_t eu[APQ_NUM_ACTIONS];
    return state_value(&v, eu);
}

void apq_update(apq_agent_t *agent, uint32_t state, uint8_t own, uint8_t other,
                q16_16_t reward, uint32_t next_state, int terminal, q16_16_t alpha)
{
    int64_t eu[APQ_NUM_ACTIONS];
    const q16_16_t target = td_target(agent, reward, next_state, terminal, eu);
    apq_rec_t r;
    if (store_write(agent, state, &r)) { q_learn(agent, &r.q[own * APQ_NUM_ACTIONS + other], target, alpha); }
}

q16_16_t apq_q_value(const apq_agent_t *agent, uint32_t state, unsigned own, unsigned other)
{
    apq_q_t tmp[APQ_ROW];
    const apq_view_t v = store_read(agent, state, tmp);
    return apq_q_load(v.q[(own % APQ_NUM_ACTIONS) * APQ_NUM_ACTIONS + other % APQ_NUM_ACTIONS]);
}

unsigned apq_history_len(const apq_agent_t *agent, uint32_t state)
{
    apq_q_t tmp[APQ_ROW];
    return store_read(agent, state, tmp).hist_len;
}

/* The evaluation-mode choice: a best reply to the whole history of the
 * state, ties to the lowest action, no draw. apq_step answers an
 * evaluation step with exactly this. */
static inline uint8_t greedy_action(const apq_agent_t *agent, uint32_t state)
{
    apq_q_t tmp[APQ_ROW];
    uint32_t counts[APQ_NUM_ACTIONS];
    const apq_view_t v = store_read(agent, state, tmp);
    history_counts(&v, counts);
    return best_reply(v.q, counts, NULL);
}

uint8_t apq_greedy_explain(const apq_agent_t *agent, apq_state_t state, int64_t eu[APQ_NUM_ACTIONS],
                           uint32_t *total, uint32_t *hist_len)
{
    apq_q_t tmp[APQ_ROW];
    uint32_t counts[APQ_NUM_ACTIONS];
    const apq_view_t v = store_read(agent, state, tmp);
    *total = history_counts(&v, counts);
    *hist_len = v.hist_len;
    expected_utilities(v.q, counts, eu);
    return apq_choose_best(eu, NULL);
}

uint8_t apq_greedy_action(const apq_agent_t *agent, apq_state_t state)
{
    if (state >= APQ_NUM_STATES) { return APQ_ACTION_INVALID; }
    return greedy_action(agent, state);
}

uint8_t apq_step(apq_agent_t *agent, const apq_obs_t *obs)
{
    const int screened = apq_step_screen(agent, obs);
    if (screened >= 0) { return (uint8_t)screened; }
    const unsigned me = agent->robot_id;
    const unsigned other = (me + 1u) % APQ_NUM_ROBOTS; /* the other player */
    const uint32_t state = apq_joint_state(obs->pos[0], obs->pos[1]);
    const int learning = obs->mode == APQ_MODE_LEARN;
    /* s' is the state the robot now acts in. When the update does not touch
     * s' (it is another state), the robot acts on the s' it looked up for
     * V(s'); and when it samples the whole history of s' (which holds no
     * more than sample_len entries), on the very expected utilities V(s')
     * was taken from. */
    apq_q_t tmp_next[APQ_ROW];
    apq_view_t next;
    int64_t eu_next[APQ_NUM_ACTIONS];
    int next_valid = 0, eu_next_valid = 0;

    if (learning && !(obs->flags & APQ_FLAG_TRIAL_START) && agent->have_prev) {
        if (obs->last_action[me] != agent->prev_action) { agent->action_mismatches++; }
        q16_16_t alpha = apq_schedule(agent->params.alpha0, agent->params.alpha_decay_trials, obs->trial);
        const int terminal = (obs->flags & APQ_FLAG_GOAL) != 0;
        next = store_read(agent, state, tmp_next);
        const q16_16_t target = td_target_of(&next, obs->reward[me], terminal, eu_next);
        next_valid = agent->prev_state != state;
        eu_next_valid = next_valid && !terminal;
        apq_rec_t r; /* one write lookup for the update and the history (a full table skips both) */
        if (store_write(agent, agent->prev_state, &r)) {
            q_learn(agent, &r.q[agent->prev_action * APQ_NUM_ACTIONS + obs->last_action[other]], target, alpha);
            history_push(&r, obs->last_action[other]);
        }
    }
    agent->have_prev = 0;
    if (obs->flags & APQ_FLAG_TRIAL_END) { return APQ_ACTION_NONE; }

    uint8_t action;
    uint32_t counts[APQ_NUM_ACTIONS];
    apq_q_t tmp[APQ_ROW];
    if (!learning) {
        action = greedy_action(agent, state);
    } else {
        q16_16_t eps = apq_schedule(agent->params.epsilon0, agent->params.epsilon_decay_trials, obs->trial);
        if (rng_chance_q16(&agent->rng, eps)) {
            action = (uint8_t)rng_below(&agent->rng, APQ_NUM_ACTIONS);
        } else {
            const apq_view_t v = next_valid ? next : store_read(agent, state, tmp);
            if (eu_next_valid && v.hist_len <= agent->params.sample_len) {
                action = apq_choose_best(eu_next, &agent->rng); /* the sample is the whole history: no draw */
            } else {
                history_sample(&v, agent->params.sample_len, &agent->rng, counts);
                action = best_reply(v.q, counts, &agent->rng);
            }
        }
        agent->have_prev = 1;
        agent->prev_state = state;
        agent->prev_action = action;
    }
    return action;
}

uint32_t apq_q_checksum(const apq_agent_t *agent)
{
    uint32_t h = FNV1A32_INIT;
#if APQ_QSTORE_SPARSE
    /* An uninformed robot's state that is not stored reads as 64 zero bytes,
     * over which FNV-1a is h *= prime^64 (xor with 0 changes nothing): one
     * multiply for each of the (mostly absent) states instead of 64. */
    uint32_t zero_row = 1u;
    for (int k = 0; k < APQ_ROW * 4; k++) { zero_row *= FNV1A32_PRIME; }
#endif
    for (uint32_t st = 0; st < APQ_NUM_STATES; st++) {
#if APQ_QSTORE_SPARSE
        int32_t free_slot;
        if (!agent->params.informed && slot_find(agent, st, &free_slot) < 0) {
            h *= zero_row;
            continue;
        }
#endif
        apq_q_t tmp[APQ_ROW];
        const apq_view_t v = store_read(agent, st, tmp);
        for (int i = 0; i < APQ_ROW; i++) {
            h = fnv1a32_u32le(h, (uint32_t)apq_q_load(v.q[i]));
        }
    }
    return h;
}

void apq_store_stats(const apq_agent_t *agent, apq_store_stats_t *stats)
{
    stats->kind = APQ_STORE_KIND;
    stats->capacity = APQ_STORE_CAPACITY;
    stats->value_capacity = 0;
    stats->values_used = 0;
#if APQ_QSTORE_SPARSE
    stats->used = agent->slots_used;
    stats->skipped_updates = agent->skipped_updates;
#else
    uint32_t used = 0;
    for (uint32_t s = 0; s < APQ_NUM_STATES; s++) { used += agent->hist_len[s] != 0; }
    stats->used = used;
    stats->skipped_updates = 0;
#endif
}

/* A history the core can run on: at most APQ_HISTORY_LEN entries. */
static int history_ok(uint16_t bits, uint8_t len)
{
    (void)bits; /* any bits: entries past the length are ignored */
    return len <= APQ_HISTORY_LEN;
}

int apq_state_check(const apq_agent_t *agent)
{
#if APQ_QSTORE_SPARSE
    uint32_t used = 0;
    for (uint32_t i = 0; i < APQ_SLOTS; i++) {
        const uint32_t key = agent->slot_key[i];
        if (!history_ok(agent->slot_hist_bits[i], agent->slot_hist_len[i])) { return APQ_ERR_PARAM; }
        if (key == 0) { continue; }
        int32_t free_slot;
        if (key > APQ_NUM_STATES || slot_find(agent, key - 1u, &free_slot) != (int32_t)i) { return APQ_ERR_PARAM; }
        used++;
    }
    if (used != agent->slots_used) { return APQ_ERR_PARAM; }
#else
    for (uint32_t s = 0; s < APQ_NUM_STATES; s++) {
        if (!history_ok(agent->hist_bits[s], agent->hist_len[s])) { return APQ_ERR_PARAM; }
    }
#endif
    if (agent->robot_id > 1 || apq_params_check(&agent->params) != APQ_OK) { return APQ_ERR_PARAM; }
    return APQ_OK;
}
#endif /* !APQ_LEARNER_MULTI */
