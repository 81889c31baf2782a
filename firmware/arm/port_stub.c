/* port_stub.c - placeholder transport for the size image: never receives. */
#include "port.h"

__attribute__((weak)) int port_get_config(uint8_t *robot_id, apq_params_t *params, uint64_t *run_seed)
{
    /* The defaults of the paper's experiment (Makefile): alpha0 0.5 with
     * D = 2000, epsilon0 0.1 with D = 500, l = 4, informed, robot 0, seed 1. */
    *robot_id = 0;
    *params = (apq_params_t){.alpha0 = 32768, .alpha_decay_trials = 2000, .epsilon0 = 6554,
                             .epsilon_decay_trials = 500, .sample_len = 4, .informed = 1};
    *run_seed = 1;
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

__attribute__((weak)) void port_agent_ready(const apq_agent_t *agent)
{
    (void)agent;
}

__attribute__((weak)) void port_send_report(int64_t seq, const apq_agent_t *agent, const apq_link_t *link)
{
    (void)seq;
    (void)agent;
    (void)link;
}

__attribute__((weak)) void port_wait(void)
{
    __asm__ volatile("wfi");
}
