/* fuzz_checkpoint.c - the checkpoint loader and the journal decoder on
 * arbitrary bytes (5x5 build): refusals never touch the robot's state. */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "robot_store.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static apq_agent_t agent, before;
static apq_link_t link_state;
static robot_counters_t counters;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    robot_state_t st = {.agent = &agent, .link = &link_state, .counters = &counters};
    robot_identity_t id = {.robot_id = 0, .seed = 1,
                           .params = {.alpha0 = 32768, .alpha_decay_trials = 2000, .epsilon0 = 6554,
                                      .epsilon_decay_trials = 500, .sample_len = 4, .informed = 1}};
    char err[300];
    memset(&agent, 0xA5, sizeof agent);
    memcpy(&before, &agent, sizeof agent);
    if (store_parse(data, size, &st, &id, err, sizeof err) != STORE_OK) {
        if (memcmp(&before, &agent, sizeof agent) != 0 || err[0] == '\0') { abort(); }
    }
    if (size >= STORE_JOURNAL_ENTRY) {
        int64_t seq;
        apq_obs_t obs;
        if (store_journal_decode(data, &seq, &obs)) {
            uint8_t again[STORE_JOURNAL_ENTRY];
            store_journal_encode(again, seq, &obs);
            if (memcmp(again, data, STORE_JOURNAL_ENTRY) != 0) { abort(); }
        }
    }
    return 0;
}
