/* port.h - the board's transport, as the robot image sees it.
 *
 * On the host the robot process moves these bytes over LCM
 * (firmware/host/robot_main.c). On a board it would be a UART, CAN or radio
 * driver decoding apq_step_t and encoding apq_action_t; that driver is the
 * board's and is not part of the measured image: port_stub.c only provides
 * do-nothing hooks so the image links and its size is the core's. */
#ifndef PORT_H
#define PORT_H

#include <stdint.h>
#include "apq.h"

/* Run configuration (the apq_run_t message): 0 when it has arrived. */
int port_get_config(uint8_t *robot_id, apq_params_t *params, uint64_t *run_seed);
/* 1 with a step in seq and obs, 0 when none is waiting. */
int port_recv_step(int64_t *seq, apq_obs_t *obs);
void port_send_action(int64_t seq, uint8_t action);
/* Sleep until the transport has something (WFI on a board). */
void port_wait(void);

#endif
