/* sim_drive.c - two agents through one run, in one process. */
#include "sim_drive.h"

#include <string.h>

int sim_drive_start(sim_drive_t *d, sim_run_t *run, const sim_world_t *world, const sim_joint_t *joint,
                    const sim_run_params_t *rp, apq_agent_t agents[APQ_NUM_ROBOTS], const apq_params_t *ap)
{
    memset(d, 0, sizeof *d);
    d->run = run;
    d->agents = agents;
    for (unsigned r = 0; r < APQ_NUM_ROBOTS; r++) {
        if (apq_init(&agents[r], (uint8_t)r, ap, rng_robot_seed(rp->seed, r)) != APQ_OK) { return APQ_ERR_PARAM; }
    }
    sim_run_start(run, world, joint, rp);
    return APQ_OK;
}

/* Prefetching pays once the states the run has visited outgrow the cache:
 * each visited state costs every robot a cache line of Q row and one of
 * history. Before that (and for informed robots, which visit a few hundred
 * states on any map) the rows are in the cache and a prefetch only costs. */
static int worth_prefetching(const sim_drive_t *d)
{
    return APQ_PREFETCH_USEFUL &&
           (uint64_t)d->run->states_explored * 128u * APQ_NUM_ROBOTS >= APQ_PREFETCH_MIN_BYTES;
}

int sim_drive_step(sim_drive_t *d, sim_drive_step_t *st)
{
    st->seq = ++d->seq;
    st->obs = *sim_run_observation(d->run);
    const int prefetch = worth_prefetching(d);
    if (prefetch) {
        for (int r = 0; r < APQ_NUM_ROBOTS; r++) { apq_prefetch(&d->agents[r], st->obs.pos); }
    }
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) { st->action[r] = apq_step(&d->agents[r], &st->obs); }
    st->events = 0;
    if (st->obs.flags & APQ_FLAG_SHUTDOWN) { return 0; }
    if (prefetch && !(st->obs.flags & APQ_FLAG_TRIAL_END)) {
        /* Most steps end where both robots meant to go: start loading that
         * state's rows while the world decides. A guess only (walls are not
         * looked at: a wrong guess costs a wasted load, never a result). */
        const int width = d->run->world->map.width;
        uint16_t next[APQ_MAX_ROBOTS] = {0};
        for (int r = 0; r < APQ_NUM_ROBOTS; r++) {
            const uint8_t a = st->action[r];
            const int delta = a == APQ_ACTION_N ? -width : a == APQ_ACTION_S ? width
                            : a == APQ_ACTION_W ? -1 : a == APQ_ACTION_E ? 1 : 0;
            const int cell = (int)st->obs.pos[r] + delta;
            next[r] = cell >= 0 && cell < APQ_NUM_CELLS ? (uint16_t)cell : st->obs.pos[r];
        }
        for (int r = 0; r < APQ_NUM_ROBOTS; r++) { apq_prefetch(&d->agents[r], next); }
    }
    st->events = sim_run_advance(d->run, st->action, &st->trial, &st->eval);
    return 1;
}

int sim_drive_greedy(void *drive, uint64_t joint_state, uint8_t *actions)
{
    const sim_drive_t *d = drive;
    const uint64_t cells = (uint64_t)sim_map_cells(&d->run->world->map);
    if (cells != APQ_NUM_CELLS) { return -1; }
    uint16_t pos[APQ_MAX_ROBOTS] = {0};
    uint64_t rest = joint_state;
    for (int r = APQ_NUM_ROBOTS; r-- > 0;) { /* the last robot the least significant digit */
        pos[r] = (uint16_t)(rest % cells);
        rest /= cells;
    }
    if (rest != 0) { return -1; }
    const apq_state_t s = apq_state_of(pos);
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) { actions[r] = apq_greedy_action(&d->agents[r], s); }
    return 0;
}

int sim_drive_query(void *drive, uint64_t joint_state, uint8_t *actions)
{
    sim_drive_t *d = drive;
    if (sim_drive_greedy(d, joint_state, actions) != 0) { return -1; }
    d->seq++;
    d->query_steps++;
    return 0;
}
