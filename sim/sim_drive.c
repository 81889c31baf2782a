/* sim_drive.c - two agents through one run, in one process. */
#include "sim_drive.h"

#include <string.h>

int sim_drive_start(sim_drive_t *d, sim_run_t *run, const sim_world_t *world, const sim_run_params_t *rp,
                    apq_agent_t agents[APQ_NUM_ROBOTS], const apq_params_t *ap)
{
    memset(d, 0, sizeof *d);
    d->run = run;
    d->agents = agents;
    for (unsigned r = 0; r < APQ_NUM_ROBOTS; r++) {
        if (apq_init(&agents[r], (uint8_t)r, ap, rng_robot_seed(rp->seed, r)) != APQ_OK) { return APQ_ERR_PARAM; }
    }
    sim_run_start(run, world, rp);
    return APQ_OK;
}

int sim_drive_step(sim_drive_t *d, sim_drive_step_t *st)
{
    st->seq = ++d->seq;
    st->obs = *sim_run_observation(d->run);
    if (APQ_PREFETCH_USEFUL) {
        for (int r = 0; r < APQ_NUM_ROBOTS; r++) { apq_prefetch(&d->agents[r], st->obs.pos[0], st->obs.pos[1]); }
    }
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) { st->action[r] = apq_step(&d->agents[r], &st->obs); }
    st->events = 0;
    if (st->obs.flags & APQ_FLAG_SHUTDOWN) { return 0; }
    if (APQ_PREFETCH_USEFUL && !(st->obs.flags & APQ_FLAG_TRIAL_END)) {
        /* Most steps end where both robots meant to go: start loading that
         * state's rows while the world decides (a hint only). */
        const sim_world_t *w = d->run->world;
        const int n0 = sim_world_single_next(w, st->obs.pos[0], st->action[0]);
        const int n1 = sim_world_single_next(w, st->obs.pos[1], st->action[1]);
        for (int r = 0; r < APQ_NUM_ROBOTS; r++) { apq_prefetch(&d->agents[r], (uint16_t)n0, (uint16_t)n1); }
    }
    st->events = sim_run_advance(d->run, st->action, &st->trial, &st->eval);
    return 1;
}
