/* policy_lib.c - the robot core as a shared library (policy_lib.h). */
#include "policy_lib.h"

#include "apq.h"
#include "apq_map_config.h"
#include "rng.h"

uint32_t apq_policy_abi(void) { return APQ_POLICY_ABI; }
size_t apq_policy_agent_size(void) { return sizeof(apq_agent_t); }
int apq_policy_num_robots(void) { return APQ_NUM_ROBOTS; }
int apq_policy_width(void) { return APQ_MAP_WIDTH; }
int apq_policy_height(void) { return APQ_MAP_HEIGHT; }
uint32_t apq_policy_map_hash(void) { return APQ_MAP_HASH; }
int apq_policy_store_kind(void) { return APQ_STORE_KIND; }

void apq_policy_rom(int32_t rom[3])
{
    rom[0] = APQ_GAMMA_Q16;
    rom[1] = APQ_SUCCESS_Q16;
    rom[2] = APQ_REWARD_STEP_Q16;
}

uint64_t apq_policy_robot_seed(uint64_t run_seed, uint32_t robot_id)
{
    return rng_robot_seed(run_seed, robot_id);
}

int apq_policy_init(void *agent, uint32_t robot_id, int32_t alpha0_q16, uint32_t alpha_decay_trials,
                    int32_t epsilon0_q16, uint32_t epsilon_decay_trials, uint32_t sample_len, int informed,
                    uint64_t seed)
{
    if (robot_id >= APQ_NUM_ROBOTS || sample_len > 255u) { return APQ_ERR_PARAM; }
    const apq_params_t p = {.alpha0 = alpha0_q16, .alpha_decay_trials = alpha_decay_trials,
                            .epsilon0 = epsilon0_q16, .epsilon_decay_trials = epsilon_decay_trials,
                            .sample_len = (uint8_t)sample_len, .informed = (uint8_t)(informed != 0)};
    return apq_init(agent, (uint8_t)robot_id, &p, seed);
}

static void obs_of(apq_obs_t *obs, uint32_t trial, uint32_t mode, uint32_t flags, const uint16_t *pos,
                   const uint8_t *last_action, const int32_t *reward_q16)
{
    *obs = (apq_obs_t){.trial = trial, .mode = (uint8_t)mode, .flags = (uint8_t)flags};
    for (int r = 0; r < APQ_MAX_ROBOTS; r++) {
        obs->pos[r] = pos[r];
        obs->last_action[r] = last_action[r];
        obs->reward[r] = reward_q16[r];
    }
}

int apq_policy_step(void *agent, uint32_t trial, uint32_t mode, uint32_t flags, const uint16_t *pos,
                    const uint8_t *last_action, const int32_t *reward_q16)
{
    apq_obs_t obs;
    obs_of(&obs, trial, mode, flags, pos, last_action, reward_q16);
    return apq_step(agent, &obs);
}

void apq_policy_step_all(void *agents, uint32_t n, uint32_t trial, uint32_t mode, uint32_t flags,
                         const uint16_t *pos, const uint8_t *last_action, const int32_t *reward_q16,
                         uint8_t *actions)
{
    apq_obs_t obs;
    obs_of(&obs, trial, mode, flags, pos, last_action, reward_q16);
    apq_agent_t *a = agents;
    for (uint32_t r = 0; r < n; r++) { actions[r] = apq_step(&a[r], &obs); }
}

int apq_policy_greedy(const void *agent, const uint16_t *pos)
{
    uint16_t p[APQ_MAX_ROBOTS] = {0};
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) {
        if (pos[r] >= APQ_NUM_CELLS) { return APQ_ACTION_INVALID; }
        p[r] = pos[r];
    }
    return apq_greedy_action(agent, apq_state_of(p));
}

uint32_t apq_policy_checksum(const void *agent)
{
    return apq_q_checksum(agent);
}

void apq_policy_stats(const void *agent, uint64_t out[7])
{
    const apq_agent_t *a = agent;
    apq_store_stats_t st;
    apq_store_stats(a, &st);
    out[0] = a->updates;
    out[1] = st.kind;
    out[2] = st.capacity;
    out[3] = st.used;
    out[4] = st.skipped_updates;
    out[5] = st.value_capacity;
    out[6] = st.values_used;
}
