/* port_stub.c - placeholder transport for the size image: never receives. */
#include "port.h"

__attribute__((weak)) int port_get_config(uint8_t *robot_id, apq_params_t *params, uint64_t *run_seed)
{
    /* The parameter table's defaults (proc/proc_params.c), which
     * apq_romgen writes into apq_map_config.h as integers: informed, robot 0. */
    *robot_id = 0;
    *params = (apq_params_t){.alpha0 = APQ_DEFAULT_ALPHA0_Q16, .alpha_decay_trials = APQ_DEFAULT_ALPHA_DECAY,
                             .epsilon0 = APQ_DEFAULT_EPSILON0_Q16, .epsilon_decay_trials = APQ_DEFAULT_EPSILON_DECAY,
                             .sample_len = APQ_DEFAULT_SAMPLE, .informed = 1};
    *run_seed = APQ_DEFAULT_SEED;
    return 0;
}

__attribute__((weak)) int port_recv_step(int64_t *seq, apq_obs_t *obs)
{
    (void)seq;
    (void)obs;
    return 0;
}

__attribute__((weak)) void port_send_action(int64_t seq, uint8_t action)
{
    (void)seq;
    (void)action;
}

__attribute__((weak)) int port_agent_ready(apq_agent_t *agent, apq_link_t *link)
{
    (void)agent;
    (void)link;
    return PORT_RUN;
}

__attribute__((weak)) void port_send_report(int64_t seq, const apq_agent_t *agent, const apq_link_t *link)
{
    (void)seq;
    (void)agent;
    (void)link;
}

__attribute__((weak)) int port_wait(void)
{
    __asm__ volatile("wfi");
    return PORT_RUN;
}
