/* port_lcm.c - the robot loop's port over LCM (port_lcm.h): a host robot. */
#include "port_lcm.h"

#include <stdio.h>

#include "apq_robot_report_t.h"

static port_lcm_t *port;

void port_lcm_use(port_lcm_t *p)
{
    port = p;
}

int port_get_config(uint8_t *robot_id, apq_params_t *params, uint64_t *run_seed)
{
    *robot_id = port->robot_id;
    *params = port->params;
    *run_seed = port->run_seed;
    return 0;
}

int port_agent_ready(apq_agent_t *agent, apq_link_t *link)
{
    port->agent = agent;
    port->link = link;
    int rc = port->ready ? port->ready(port) : 0;
    return rc ? rc : PORT_RUN;
}

int port_recv_step(int64_t *seq, apq_obs_t *obs)
{
    if (!robot_lcm_next_step(&port->lcm, port->link->last_seq, seq, obs)) { return 0; }
    if (*seq == port->link->last_seq + 1 && port->new_step) {
        int rc = port->new_step(port, *seq, obs);
        if (rc) {
            port->lcm.fatal = rc;
            return 0;
        }
    }
    return 1;
}

void port_send_action(int64_t seq, uint8_t action)
{
    robot_lcm_send_action(&port->lcm, seq, action);
}

void port_send_report(int64_t seq, const apq_agent_t *agent, const apq_link_t *link)
{
    apq_store_stats_t ss;
    apq_store_stats(agent, &ss);
    const apq_params_t *p = &agent->params;
    const robot_lcm_account_t a = {
        .seq = seq, .q_checksum = apq_q_checksum(agent), .updates = agent->updates,
        .steps_answered = link->answered, .duplicates = link->duplicates,
        .dropped_stale = link->dropped_stale + link->dropped_invalid,
        .informed = p->informed, .history_len = APQ_HISTORY_LEN, .sample_len = p->sample_len,
        .alpha0_q16 = p->alpha0, .epsilon0_q16 = p->epsilon0, .gamma_q16 = APQ_GAMMA_Q16,
        .alpha_decay_trials = p->alpha_decay_trials, .epsilon_decay_trials = p->epsilon_decay_trials,
        .seed = port->run_seed,
        .store = ss.kind == APQ_STORE_SPARSE   ? APQ_ROBOT_REPORT_T_STORE_SPARSE
                 : ss.kind == APQ_STORE_VALUES ? APQ_ROBOT_REPORT_T_STORE_VALUES
                                               : APQ_ROBOT_REPORT_T_STORE_DENSE,
        .store_capacity = ss.capacity, .store_used = ss.used, .skipped_updates = ss.skipped_updates,
        .agent_bytes = sizeof *agent, .value_capacity = ss.value_capacity, .values_used = ss.values_used};
    robot_lcm_send_report(&port->lcm, &a);
}

/* The exit status: a fatal step's before any other. */
static int end(int rc)
{
    return port->lcm.fatal ? port->lcm.fatal : rc;
}

int port_wait(void)
{
    robot_lcm_t *l = &port->lcm;
    if (port->waited) {
        port->waited = 0;
        double now = proc_now();
        int rc = port->tick ? port->tick(port, now) : 0;
        if (rc) { return end(rc); }
        if ((rc = robot_lcm_check_end(l, now, port->idle_timeout)) >= 0) { return end(rc); }
    }
    if (proc_stop_requested || l->fatal) { return end(0); }
    robot_lcm_hello_if_due(l, proc_now());
    if (robot_lcm_handle(l, 100) != 0) {
        if (proc_stop_requested) { return end(0); } /* a signal interrupted the wait */
        fprintf(stderr, "%s: LCM receive failed\n", l->who);
        return end(1);
    }
    port->waited = 1;
    return PORT_RUN;
}
