/* port.h - the robot's transport, as the robot loop (robot_fw.c) sees it.
 *
 * One loop, several ports. The host robot process (build/maps/<map>/apq_robot)
 * links firmware/host/port_lcm.c: LCM steps in, LCM answers out, its main
 * (firmware/host/robot_main.c) adding checkpoints and resume through the
 * port's hooks. The serial image (apq_robot_uart.elf) links
 * firmware/arm/port_uart.c: USART1 with COBS/CRC-16 frames (apq_frame.h,
 * apq_wire.h), which the bridge (firmware/host/bridge_main.c) translates to
 * and from LCM. The size image (apq_robot.elf) links firmware/arm/port_stub.c,
 * do-nothing hooks, so that its size is the core's. */
#ifndef PORT_H
#define PORT_H

#include <stdint.h>
#include "apq.h"
#include "apq_link.h"

/* What port_agent_ready and port_wait return to let the loop go on; any
 * other value ends robot_fw_run with it as the exit status (a board's port
 * never ends it). */
#define PORT_RUN (-1)

/* Run configuration (the apq_run_t message): 0 when it has arrived. */
int port_get_config(uint8_t *robot_id, apq_params_t *params, uint64_t *run_seed);
/* The agent and the link are initialised from the configuration: tell the
 * other side (a host robot may first load them from its checkpoint). */
int port_agent_ready(apq_agent_t *agent, apq_link_t *link);
/* 1 with a step in seq and obs, 0 when none is waiting. */
int port_recv_step(int64_t *seq, apq_obs_t *obs);
void port_send_action(int64_t seq, uint8_t action);
/* The answer to a SHUTDOWN step: the robot's final account. */
void port_send_report(int64_t seq, const apq_agent_t *agent, const apq_link_t *link);
/* Sleep until the transport has something (WFI on a board; on the host a
 * bounded wait that also keeps the port's timers). */
int port_wait(void);

/* The robot: configure, then answer numbered steps through apq_link until
 * the port ends the run (robot_fw.c). 2 when the core refuses the
 * configuration. */
int robot_fw_run(void);

#endif
