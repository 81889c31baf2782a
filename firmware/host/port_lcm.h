/* port_lcm.h - the robot loop's port (firmware/port.h) over LCM, on a host.
 *
 * The robot process is firmware/robot_fw.c's loop over this port: steps
 * come from the LCM half (robot_lcm.h), answers and the final account go
 * back through it. Its main (robot_main.c) gives the configuration from its
 * options and adds what only a host robot has through hooks: the checkpoint
 * and its journal, resume, and opening the buses. */
#ifndef PORT_LCM_H
#define PORT_LCM_H

#include "port.h"
#include "robot_lcm.h"

typedef struct port_lcm port_lcm_t;
struct port_lcm {
    robot_lcm_t lcm;          /* the LCM half: the main sets its identity, and opens it in `ready` */
    /* The run configuration (the robot's options). */
    uint8_t robot_id;
    apq_params_t params;
    uint64_t run_seed;
    double idle_timeout;
    /* The main's hooks, each 0 or the exit status that ends the robot (NULL: none). */
    int (*ready)(port_lcm_t *p);  /* the agent and link exist (p->agent, p->link): resume, open the buses */
    int (*new_step)(port_lcm_t *p, int64_t seq, const apq_obs_t *obs); /* before a new step changes anything */
    int (*tick)(port_lcm_t *p, double now); /* after each wait: the periodic checkpoint */
    void *user;
    /* The port's. */
    apq_agent_t *agent;
    apq_link_t *link;
    int waited;               /* a wait brought steps: its checks follow once they are answered */
};

/* The port the loop runs over (before robot_fw_run). */
void port_lcm_use(port_lcm_t *p);

#endif
