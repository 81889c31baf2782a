/* apq.c - Adaptive Play Q-learning for one robot, integer only. */
#include "apq.h"

#include <string.h>

_Static_assert(APQ_NUM_ROBOTS == 2, "a two-player game: the joint state (pos0, pos1) and the other robot");

int apq_params_check(const apq_params_t *p)
{
    if (p->alpha0 <= 0 || p->alpha0 > Q16_ONE) { return APQ_ERR_PARAM; }
    if (p->epsilon0 < 0 || p->epsilon0 > Q16_ONE) { return APQ_ERR_PARAM; }
    if (p->sample_len < 1 || p->sample_len > APQ_HISTORY_LEN) { return APQ_ERR_PARAM; }
    if (p->informed > 1) { return APQ_ERR_PARAM; }
    return APQ_OK;
}

int apq_init(apq_agent_t *agent, uint8_t robot_id, const apq_params_t *params, uint64_t seed)
{
    if (robot_id >= APQ_NUM_ROBOTS || apq_params_check(params) != APQ_OK) { return APQ_ERR_PARAM; }
    memset(agent, 0, sizeof(*agent));
    agent->robot_id = robot_id;
    agent->params = *params;
    rng_seed(&agent->rng, seed);
    if (params->informed) {
        /* Equation 6: Q(s, <a_j, a_-j>) = Q_single(s_j, a_j) for every a_-j. */
        for (uint32_t p0 = 0; p0 < APQ_NUM_CELLS; p0++) {
            for (uint32_t p1 = 0; p1 < APQ_NUM_CELLS; p1++) {
                uint32_t own_cell = robot_id == 0 ? p0 : p1;
                uint32_t s = apq_joint_state((uint16_t)p0, (uint16_t)p1);
                for (int a = 0; a < APQ_NUM_ACTIONS; a++) {
                    for (int b = 0; b < APQ_NUM_ACTIONS; b++) {
                        agent->q[s][a][b] = apq_q_store(apq_rom_single_q[robot_id][own_cell][a]);
                    }
                }
            }
        }
    }
    return APQ_OK;
}

uint32_t apq_joint_state(uint16_t pos0, uint16_t pos1)
{
    return (uint32_t)pos0 * APQ_NUM_CELLS + pos1;
}

q16_16_t apq_schedule(q16_16_t x0, uint32_t decay_trials, uint32_t trial)
{
    if (decay_trials == 0) { return x0; }
    return (q16_16_t)q16_div_round((int64_t)x0 * decay_trials, (int64_t)decay_trials + trial);
}

void apq_history_push(apq_agent_t *agent, uint32_t state, uint8_t other_action)
{
    agent->hist_bits[state] = (uint16_t)((agent->hist_bits[state] << 2) | (other_action & 3u));
    if (agent->hist_len[state] < APQ_HISTORY_LEN) { agent->hist_len[state]++; }
}

static uint8_t history_entry(const apq_agent_t *agent, uint32_t state, unsigned k)
{
    return (uint8_t)((agent->hist_bits[state] >> (2u * k)) & 3u);
}

uint32_t apq_history_counts(const apq_agent_t *agent, uint32_t state, uint32_t counts[APQ_NUM_ACTIONS])
{
    unsigned n = agent->hist_len[state];
    for (int b = 0; b < APQ_NUM_ACTIONS; b++) { counts[b] = n == 0 ? 1u : 0u; }
    for (unsigned k = 0; k < n; k++) { counts[history_entry(agent, state, k)]++; }
    return n == 0 ? APQ_NUM_ACTIONS : n;
}

uint32_t apq_history_sample(apq_agent_t *agent, uint32_t state, uint32_t counts[APQ_NUM_ACTIONS])
{
    unsigned n = agent->hist_len[state];
    unsigned l = agent->params.sample_len;
    if (n <= l) { return apq_history_counts(agent, state, counts); }
    /* Partial Fisher-Yates over entry indices: l draws, no replacement. */
    uint8_t idx[APQ_HISTORY_LEN];
    for (unsigned k = 0; k < n; k++) { idx[k] = (uint8_t)k; }
    for (int b = 0; b < APQ_NUM_ACTIONS; b++) { counts[b] = 0; }
    for (unsigned i = 0; i < l; i++) {
        unsigned j = i + rng_below(&agent->rng, n - i);
        uint8_t t = idx[i];
        idx[i] = idx[j];
        idx[j] = t;
        counts[history_entry(agent, state, idx[i])]++;
    }
    return l;
}

/* Expected utility of each own action, scaled by the count total. */
static void expected_utilities(const apq_agent_t *agent, uint32_t state,
                               const uint32_t counts[APQ_NUM_ACTIONS], int64_t eu[APQ_NUM_ACTIONS])
{
    for (int a = 0; a < APQ_NUM_ACTIONS; a++) {
        int64_t sum = 0;
        for (int b = 0; b < APQ_NUM_ACTIONS; b++) {
            sum += (int64_t)apq_q_load(agent->q[state][a][b]) * counts[b];
        }
        eu[a] = sum;
    }
}

uint8_t apq_best_reply(const apq_agent_t *agent, uint32_t state, const uint32_t counts[APQ_NUM_ACTIONS], rng_t *rng)
{
    int64_t eu[APQ_NUM_ACTIONS];
    expected_utilities(agent, state, counts, eu);
    int64_t best = eu[0];
    for (int a = 1; a < APQ_NUM_ACTIONS; a++) {
        if (eu[a] > best) { best = eu[a]; }
    }
    uint8_t ties[APQ_NUM_ACTIONS];
    uint32_t nties = 0;
    for (int a = 0; a < APQ_NUM_ACTIONS; a++) {
        if (eu[a] == best) { ties[nties++] = (uint8_t)a; }
    }
    if (nties == 1 || rng == NULL) { return ties[0]; }
    return ties[rng_below(rng, nties)];
}

q16_16_t apq_state_value(const apq_agent_t *agent, uint32_t state)
{
    uint32_t counts[APQ_NUM_ACTIONS];
    uint32_t total = apq_history_counts(agent, state, counts);
    int64_t eu[APQ_NUM_ACTIONS];
    expected_utilities(agent, state, counts, eu);
    int64_t best = eu[0];
    for (int a = 1; a < APQ_NUM_ACTIONS; a++) {
        if (eu[a] > best) { best = eu[a]; }
    }
    return q16_sat64(q16_div_round(best, total));
}

void apq_update(apq_agent_t *agent, uint32_t state, uint8_t own, uint8_t other,
                q16_16_t reward, uint32_t next_state, int terminal, q16_16_t alpha)
{
    q16_16_t target = reward;
    if (!terminal) {
        target = q16_add(reward, q16_mul(APQ_GAMMA_Q16, apq_state_value(agent, next_state)));
    }
    apq_q_t *q = &agent->q[state][own][other];
    const q16_16_t old = apq_q_load(*q);
    int64_t diff = (int64_t)target - old;
    int64_t delta = q16_round_shift(diff * alpha, Q16_FRAC_BITS);
    *q = apq_q_store(q16_sat64((int64_t)old + delta));
    agent->updates++;
}

static int obs_valid(const apq_obs_t *obs)
{
    if (obs->mode > APQ_MODE_EVAL) { return 0; }
    if (obs->pos[0] >= APQ_NUM_CELLS || obs->pos[1] >= APQ_NUM_CELLS) { return 0; }
    if (!(obs->flags & APQ_FLAG_TRIAL_START) &&
        (obs->last_action[0] >= APQ_NUM_ACTIONS || obs->last_action[1] >= APQ_NUM_ACTIONS)) {
        return 0;
    }
    return 1;
}

uint8_t apq_step(apq_agent_t *agent, const apq_obs_t *obs)
{
    if (obs->flags & APQ_FLAG_SHUTDOWN) {
        agent->have_prev = 0;
        return APQ_ACTION_NONE;
    }
    if (!obs_valid(obs)) {
        agent->invalid_obs++;
        return APQ_ACTION_INVALID;
    }
    const unsigned me = agent->robot_id;
    const unsigned other = (me + 1u) % APQ_NUM_ROBOTS; /* the other player */
    const uint32_t state = apq_joint_state(obs->pos[0], obs->pos[1]);
    const int learning = obs->mode == APQ_MODE_LEARN;

    if (learning && !(obs->flags & APQ_FLAG_TRIAL_START) && agent->have_prev) {
        if (obs->last_action[me] != agent->prev_action) { agent->action_mismatches++; }
        q16_16_t alpha = apq_schedule(agent->params.alpha0, agent->params.alpha_decay_trials, obs->trial);
        apq_update(agent, agent->prev_state, agent->prev_action, obs->last_action[other],
                   obs->reward[me], state, (obs->flags & APQ_FLAG_GOAL) != 0, alpha);
        apq_history_push(agent, agent->prev_state, obs->last_action[other]);
    }
    agent->have_prev = 0;
    if (obs->flags & APQ_FLAG_TRIAL_END) { return APQ_ACTION_NONE; }

    uint8_t action;
    uint32_t counts[APQ_NUM_ACTIONS];
    if (!learning) {
        apq_history_counts(agent, state, counts);
        action = apq_best_reply(agent, state, counts, NULL);
    } else {
        q16_16_t eps = apq_schedule(agent->params.epsilon0, agent->params.epsilon_decay_trials, obs->trial);
        if (rng_chance_q16(&agent->rng, eps)) {
            action = (uint8_t)rng_below(&agent->rng, APQ_NUM_ACTIONS);
        } else {
            apq_history_sample(agent, state, counts);
            action = apq_best_reply(agent, state, counts, &agent->rng);
        }
        agent->have_prev = 1;
        agent->prev_state = state;
        agent->prev_action = action;
    }
    return action;
}

uint32_t apq_q_checksum(const apq_agent_t *agent)
{
    uint32_t h = 2166136261u;
    const apq_q_t *v = &agent->q[0][0][0];
    size_t n = sizeof(agent->q) / sizeof(agent->q[0][0][0]);
    for (size_t i = 0; i < n; i++) {
        uint32_t x = (uint32_t)apq_q_load(v[i]);
        for (int k = 0; k < 4; k++) {
            h ^= (x >> (8 * k)) & 0xFFu;
            h *= 16777619u;
        }
    }
    return h;
}
