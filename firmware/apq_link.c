/* apq_link.c - exactly-once handling of numbered steps. */
#include "apq_link.h"

#include <string.h>

void apq_link_init(apq_link_t *link)
{
    memset(link, 0, sizeof *link);
    link->last_action = APQ_ACTION_NONE;
}

int apq_link_on_step(apq_link_t *link, apq_agent_t *agent, int64_t seq, const apq_obs_t *obs, uint8_t *action)
{
    if (seq == link->last_seq && seq > 0) {
        link->duplicates++;
        *action = link->last_action;
        return APQ_LINK_ANSWER;
    }
    if (seq != link->last_seq + 1) {
        link->dropped_stale++;
        return APQ_LINK_DROP;
    }
    uint8_t a = apq_step(agent, obs);
    if (a == APQ_ACTION_INVALID) {
        link->dropped_invalid++;
        return APQ_LINK_DROP;
    }
    link->last_seq = seq;
    link->last_action = a;
    link->answered++;
    *action = a;
    return APQ_LINK_ANSWER;
}
