/* robot_fw.c - the robot as a Cortex-M4 image: the core behind a transport.
 *
 * The same logic as firmware/host/robot_main.c without LCM: configure,
 * then answer numbered steps through apq_link (exactly once, re-sends from
 * the cache), and a SHUTDOWN step with the final report. All state is
 * static: the agent (its Q table and histories) and the link are the whole
 * RAM of the image besides the stack (and the transport's buffers). */
#include "apq_link.h"
#include "port.h"

static apq_agent_t agent;
static apq_link_t step_link;

int main(void)
{
    uint8_t robot_id;
    apq_params_t params;
    uint64_t run_seed;
    while (port_get_config(&robot_id, &params, &run_seed) != 0) { port_wait(); }
    if (apq_init(&agent, robot_id, &params, rng_robot_seed(run_seed, robot_id)) != APQ_OK) { return 1; }
    apq_link_init(&step_link);
    port_agent_ready(&agent);
    for (;;) {
        int64_t seq;
        apq_obs_t obs;
        uint8_t action;
        if (!port_recv_step(&seq, &obs)) {
            port_wait();
            continue;
        }
        if (apq_link_on_step(&step_link, &agent, seq, &obs, &action) != APQ_LINK_ANSWER) { continue; }
        if (obs.flags & APQ_FLAG_SHUTDOWN) {
            port_send_report(seq, &agent, &step_link); /* again for each re-send, as robot_main.c */
        } else {
            port_send_action(seq, action);
        }
    }
}
