/* apq_common.h - what the two learners share, inside the core only (not
 * part of apq.h's API): apq.c (two robots) and apq_multi.c (N robots) pick
 * and value actions and update a Q value with the same integer arithmetic,
 * so that the N-robot learner built for two robots learns what apq.c learns
 * (tests/integration/test_multi.py). apq_common.c has their shared exported
 * functions (apq_params_check, apq_schedule). */
#ifndef APQ_COMMON_H
#define APQ_COMMON_H

#include "apq.h"

/* The action of the best expected utility; random ties when rng != NULL,
 * else the lowest action. */
static inline uint8_t apq_choose_best(const int64_t eu[APQ_NUM_ACTIONS], rng_t *rng)
{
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

/* V(s) from the expected utilities summed over `total` history entries
 * (1 .. 4^(N-1) x APQ_HISTORY_LEN): the best divided by the total, rounded
 * to nearest, half away from zero (q16_div_round), saturated. The magnitude
 * is divided unsigned, in 32 bits when it fits (one UDIV on the Cortex-M4). */
static inline q16_16_t apq_best_value(const int64_t eu[APQ_NUM_ACTIONS], uint32_t total)
{
    int64_t best = eu[0];
    for (int a = 1; a < APQ_NUM_ACTIONS; a++) {
        if (eu[a] > best) { best = eu[a]; }
    }
    const uint64_t mag = (best >= 0 ? (uint64_t)best : -(uint64_t)best) + total / 2u;
    const uint64_t quo = mag <= UINT32_MAX ? (uint32_t)mag / total : mag / total;
    return q16_sat64(best >= 0 ? (int64_t)quo : -(int64_t)quo);
}

/* Q <- Q + alpha (target - Q): the product rounded to nearest by
 * q16_round_shift, the sum saturated to Q16.16. */
static inline q16_16_t apq_learned_value(q16_16_t old, q16_16_t target, q16_16_t alpha)
{
    const int64_t delta = q16_round_shift(((int64_t)target - old) * alpha, Q16_FRAC_BITS);
    return q16_sat64((int64_t)old + delta);
}

/* The agent's parameters, field by field, not a struct copy: the caller's
 * padding bytes would make two equal agents differ byte for byte
 * (checkpoints are bytes). */
static inline void apq_params_copy(apq_params_t *dst, const apq_params_t *src)
{
    dst->alpha0 = src->alpha0;
    dst->alpha_decay_trials = src->alpha_decay_trials;
    dst->epsilon0 = src->epsilon0;
    dst->epsilon_decay_trials = src->epsilon_decay_trials;
    dst->sample_len = src->sample_len;
    dst->informed = src->informed;
}

/* An observation the learner can take: a known mode, every robot on a cell
 * of the map and, past a trial's first step, a known last action each. */
static inline int apq_obs_valid(const apq_obs_t *obs)
{
    if (obs->mode > APQ_MODE_EVAL) { return 0; }
    for (unsigned r = 0; r < APQ_NUM_ROBOTS; r++) {
        if (obs->pos[r] >= APQ_NUM_CELLS) { return 0; }
        if (!(obs->flags & APQ_FLAG_TRIAL_START) && obs->last_action[r] >= APQ_NUM_ACTIONS) { return 0; }
    }
    return 1;
}

/* apq_step's first part in both learners: a shutdown ends the pending
 * update, an invalid observation is counted. Returns the action apq_step
 * returns for them, or -1 for an observation to learn from and act on. */
static inline int apq_step_screen(apq_agent_t *agent, const apq_obs_t *obs)
{
    if (obs->flags & APQ_FLAG_SHUTDOWN) {
        agent->have_prev = 0;
        return APQ_ACTION_NONE;
    }
    if (!apq_obs_valid(obs)) {
        agent->invalid_obs++;
        return APQ_ACTION_INVALID;
    }
    return -1;
}

#endif
