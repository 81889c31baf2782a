/* proc_fault.h - seeded fault injection for the protocol messages.
 *
 * With --drop-rate P and --dup-rate Q a process drops each protocol message
 * it sends or receives with probability P and delivers it twice with
 * probability Q, from its own seeded stream, so a faulty run is repeatable.
 * Only the lockstep messages (STEP, ACTION, ROBOT) are subject to it: the
 * records for the logs are not part of the protocol under test. */
#ifndef PROC_FAULT_H
#define PROC_FAULT_H

#include <stdint.h>
#include "rng.h"

typedef struct {
    rng_t rng;
    int32_t drop_q16, dup_q16;
    uint64_t dropped, duplicated;
} proc_fault_t;

void proc_fault_init(proc_fault_t *f, double drop_rate, double dup_rate, uint64_t seed);
/* Copies of the next message to deliver: 0 (dropped), 1, or 2 (duplicated). */
int proc_fault_copies(proc_fault_t *f);

#endif
