/* robot_fw.c - the robot: the core behind a transport (port.h).
 *
 * Configure, then answer numbered steps through apq_link (exactly once,
 * re-sends from the cache), and a SHUTDOWN step with the final report. The
 * same loop is the Cortex-M4 images (firmware/arm/robot_main_arm.c calls
 * it) and the host robot process (firmware/host/robot_main.c). All state is
 * static: the agent (its Q table and histories) and the link are the whole
 * RAM of an image besides the stack (and the transport's buffers). */
#include "port.h"

static apq_agent_t agent;
static apq_link_t step_link;

int robot_fw_run(void)
{
    uint8_t robot_id;
    apq_params_t params;
    uint64_t run_seed;
    int rc;
    while (port_get_config(&robot_id, &params, &run_seed) != 0) {
        if ((rc = port_wait()) != PORT_RUN) { return rc; }
    }
    if (apq_init(&agent, robot_id, &params, rng_robot_seed(run_seed, robot_id)) != APQ_OK) { return 2; }
    apq_link_init(&step_link);
    if ((rc = port_agent_ready(&agent, &step_link)) != PORT_RUN) { return rc; }
    for (;;) {
        int64_t seq;
        apq_obs_t obs;
        uint8_t action;
        if (!port_recv_step(&seq, &obs)) {
            if ((rc = port_wait()) != PORT_RUN) { return rc; }
            continue;
        }
        if (apq_link_on_step(&step_link, &agent, seq, &obs, &action) != APQ_LINK_ANSWER) { continue; }
        if (obs.flags & APQ_FLAG_SHUTDOWN) {
            port_send_report(seq, &agent, &step_link); /* again for each re-send: the simulator may have lost it */
        } else {
            port_send_action(seq, action);
        }
    }
}
