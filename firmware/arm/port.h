/* port.h - the board's transport, as the robot image sees it.
 *
 * On the host the robot process moves these bytes over LCM
 * (firmware/host/robot_main.c). In the serial image (apq_robot_uart.elf)
 * port_uart.c implements it over USART1 with COBS/CRC-16 frames
 * (apq_frame.h, apq_wire.h), which the bridge (firmware/host/bridge_main.c)
 * translates to and from LCM. The size image (apq_robot.elf) links
 * port_stub.c, do-nothing hooks, so that its size is the core's. */
#ifndef PORT_H
#define PORT_H

#include <stdint.h>
#include "apq.h"
#include "apq_link.h"

/* Run configuration (the apq_run_t message): 0 when it has arrived. */
int port_get_config(uint8_t *robot_id, apq_params_t *params, uint64_t *run_seed);
/* 1 with a step in seq and obs, 0 when none is waiting. */
int port_recv_step(int64_t *seq, apq_obs_t *obs);
/* The agent is initialised from the configuration: tell the other side. */
void port_agent_ready(const apq_agent_t *agent);
void port_send_action(int64_t seq, uint8_t action);
/* The answer to a SHUTDOWN step: the robot's final account. */
void port_send_report(int64_t seq, const apq_agent_t *agent, const apq_link_t *link);
/* Sleep until the transport has something (WFI on a board). */
void port_wait(void);

#endif
