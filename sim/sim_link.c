/* sim_link.c - the simulator's side of the lockstep protocol. */
#include "sim_link.h"

#include <stdio.h>
#include <string.h>

#include "apq_rom_text.h"

void sim_link_init(sim_link_t *link, const sim_link_params_t *params)
{
    memset(link, 0, sizeof *link);
    link->params = *params;
    link->silent_robot = -1;
    link->refused_robot = -1;
}

int64_t sim_link_begin_step(sim_link_t *link, int shutdown, int64_t now)
{
    link->seq++;
    link->shutdown = shutdown != 0;
    link->sent_us = now;
    link->next_resend_us = now + link->params.resend_us;
    for (int r = 0; r < link->params.num_robots; r++) {
        link->answered[r] = 0;
        link->reported[r] = 0;
        link->last_heard_us[r] = now;
    }
    return link->seq;
}

void sim_link_on_undecodable(sim_link_t *link)
{
    link->dropped_undecodable++;
}

static int foreign(const sim_link_t *link, int64_t run_id, int robot_id)
{
    return run_id != link->params.run_id || robot_id < 0 || robot_id >= link->params.num_robots;
}

/* The text without the parameter table: each differing value, no fix. */
static int plain_rom_mismatch(const apq_rom_values_t *rom, const apq_rom_values_t *world, char *why, size_t size)
{
    return apq_rom_mismatch_text(rom, world, NULL, why, size);
}

/* 1 when the ROM values `rom` states differ from the world's; the first
 * such robot and why are kept. */
static int wrong_rom(sim_link_t *link, int robot_id, const apq_rom_values_t *rom)
{
    char why[sizeof link->refusal - 16];
    int (*mismatch)(const apq_rom_values_t *, const apq_rom_values_t *, char *, size_t) =
        link->params.rom_mismatch ? link->params.rom_mismatch : plain_rom_mismatch;
    if (!rom || !mismatch(rom, &link->params.world, why, sizeof why)) { return 0; }
    if (link->refused_robot < 0) {
        link->refused_robot = robot_id;
        snprintf(link->refusal, sizeof link->refusal, "robot %d: %s", robot_id, why);
    }
    return 1;
}

void sim_link_refuse(sim_link_t *link, int robot_id, const char *why)
{
    if (link->refused_robot >= 0) { return; }
    link->refused_robot = robot_id;
    link->refusal_own = 1;
    snprintf(link->refusal, sizeof link->refusal, "robot %d: %s", robot_id, why);
}

int sim_link_on_action(sim_link_t *link, int64_t run_id, int64_t seq, int robot_id, int action,
                       const apq_rom_values_t *rom, int64_t now)
{
    if (foreign(link, run_id, robot_id)) { link->dropped_foreign++; return SIM_LINK_DROP_FOREIGN; }
    if (wrong_rom(link, robot_id, rom)) { return SIM_LINK_WRONG_ROM; }
    if (seq == SIM_LINK_SEQ_HELLO) { return SIM_LINK_HELLO; }
    if (seq != link->seq) { link->dropped_stale++; return SIM_LINK_DROP_STALE; }
    if (action < 0 || action > APQ_ACTION_NONE) { link->dropped_bad_action++; return SIM_LINK_DROP_BAD_ACTION; }
    link->last_heard_us[robot_id] = now;
    if (link->answered[robot_id]) { return SIM_LINK_DUPLICATE; }
    link->answered[robot_id] = 1;
    link->action[robot_id] = (uint8_t)action;
    return SIM_LINK_ACCEPTED;
}

int sim_link_on_report(sim_link_t *link, int64_t run_id, int64_t seq, int robot_id, int64_t now)
{
    if (foreign(link, run_id, robot_id)) { link->dropped_foreign++; return SIM_LINK_DROP_FOREIGN; }
    if (seq != link->seq) { link->dropped_stale++; return SIM_LINK_DROP_STALE; }
    link->last_heard_us[robot_id] = now;
    link->reported[robot_id] = 1;
    return SIM_LINK_ACCEPTED;
}

static int waiting(const sim_link_t *link, int r)
{
    return link->shutdown ? !link->reported[r] : !link->answered[r];
}

int sim_link_step_done(const sim_link_t *link)
{
    if (link->refused_robot >= 0) { return 0; }
    for (int r = 0; r < link->params.num_robots; r++) {
        if (waiting(link, r)) { return 0; }
    }
    return 1;
}

const uint8_t *sim_link_actions(const sim_link_t *link)
{
    return link->action;
}

int64_t sim_link_deadline(const sim_link_t *link)
{
    return link->next_resend_us;
}

int sim_link_poll(sim_link_t *link, int64_t now)
{
    if (link->refused_robot >= 0) { return SIM_LINK_REFUSED; }
    const int64_t limit = link->seq == 1 ? link->params.startup_timeout_us : link->params.timeout_us;
    int silent = 0;
    for (int r = 0; r < link->params.num_robots; r++) {
        if (!waiting(link, r)) { continue; }
        if (now - link->sent_us > link->longest_wait_us[r]) { link->longest_wait_us[r] = now - link->sent_us; }
        if (now - link->last_heard_us[r] > limit) {
            link->silent_robot = r;
            link->silent_us = now - link->last_heard_us[r];
            silent = 1;
        }
    }
    if (silent) { return SIM_LINK_SILENT; }
    /* A re-send may follow the answer that completed the step: harmless (the
     * robots answer it from their cache), and what apq_sim always did. */
    if (now >= link->next_resend_us) {
        link->resends++;
        link->next_resend_us = now + link->params.resend_us;
        return SIM_LINK_RESEND;
    }
    return SIM_LINK_WAIT;
}

void sim_link_set_deadline(sim_link_t *link, int64_t at)
{
    link->next_resend_us = at;
}
