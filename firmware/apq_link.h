/* apq_link.h - the robot's side of the lockstep protocol, transport-free.
 *
 * The simulator numbers its steps 1, 2, 3, ... and re-sends a step until
 * both robots have answered it, so a robot sees only the step it answered
 * last (a re-send: answer the cached action again, learn nothing) or the
 * next one (learn and act once). Anything else is stale or from the future
 * and is dropped and counted. */
#ifndef APQ_LINK_H
#define APQ_LINK_H

#include <stdint.h>
#include "apq.h"

typedef struct {
    int64_t last_seq;        /* seq of the last step answered, 0 before the first */
    uint8_t last_action;
    uint64_t answered;       /* distinct steps answered */
    uint64_t duplicates;     /* re-sends answered from the cache */
    uint64_t dropped_stale;  /* stale or future seq */
    uint64_t dropped_invalid;/* observations the agent refused */
} apq_link_t;

enum { APQ_LINK_DROP = 0, APQ_LINK_ANSWER = 1 };

void apq_link_init(apq_link_t *link);

/* Handle step `seq` with observation `obs`. Returns APQ_LINK_ANSWER with the
 * action to send in *action, or APQ_LINK_DROP. */
int apq_link_on_step(apq_link_t *link, apq_agent_t *agent, int64_t seq, const apq_obs_t *obs, uint8_t *action);

#endif
