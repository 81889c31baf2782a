/* sim_rto.c - RFC 6298's re-send timeout estimator (sim_rto.h). */
#include "sim_rto.h"

#include <math.h>

static int64_t clamp(const sim_rto_params_t *p, int64_t us)
{
    if (us < p->min_us) { return p->min_us; }
    if (us > p->max_us) { return p->max_us; }
    return us;
}

sim_rto_params_t sim_rto_params_for_timeout(sim_rto_params_t p, int64_t timeout_us)
{
    const int64_t fiftieth = timeout_us / 50;
    if (fiftieth > 0 && fiftieth < p.max_us) { p.max_us = fiftieth > p.min_us ? fiftieth : p.min_us; }
    return p;
}

void sim_rto_init(sim_rto_t *e, const sim_rto_params_t *params)
{
    *e = (sim_rto_t){.params = *params};
    e->base_us = e->start_us = e->rto_us = clamp(params, params->initial_us);
}

void sim_rto_sample(sim_rto_t *e, int64_t rtt_us)
{
    const double r = (double)(rtt_us > 0 ? rtt_us : 0);
    if (e->samples == 0) {
        e->srtt_us = r;
        e->rttvar_us = r / 2;
    } else {
        /* RTTVAR first: it uses the SRTT before this sample (RFC 6298, 2.3). */
        e->rttvar_us = 0.75 * e->rttvar_us + 0.25 * fabs(e->srtt_us - r);
        e->srtt_us = 0.875 * e->srtt_us + 0.125 * r;
    }
    const double g = (double)e->params.granularity_us, k_var = 4 * e->rttvar_us;
    e->base_us = e->start_us = e->rto_us = clamp(&e->params, (int64_t)ceil(e->srtt_us + (k_var > g ? k_var : g)));
    e->backoffs = 0;
    e->escalate = 0;
    if (e->samples == 0 || rtt_us < e->min_rtt_us) { e->min_rtt_us = rtt_us > 0 ? rtt_us : 0; }
    e->last_rtt_us = rtt_us;
    e->samples++;
}

static int64_t doubled(const sim_rto_t *e, int64_t us)
{
    return us > e->params.max_us / 2 ? e->params.max_us : clamp(&e->params, 2 * us);
}

void sim_rto_timeout(sim_rto_t *e)
{
    e->timeouts++;
    e->backoffs++;
    if (e->backoffs <= e->params.max_doublings || e->backoffs > SIM_RTO_ESCALATE_TIMEOUTS) {
        e->rto_us = doubled(e, e->rto_us);
    }
}

void sim_rto_ambiguous(sim_rto_t *e, int64_t since_us)
{
    if (e->samples == 0 || since_us > 2 * e->base_us || e->backoffs >= SIM_RTO_ESCALATE_TIMEOUTS) { e->escalate = 1; }
}

void sim_rto_step(sim_rto_t *e)
{
    e->start_us = e->escalate ? doubled(e, e->start_us) : e->base_us;
    e->rto_us = e->start_us;
    e->backoffs = 0;
    e->escalate = 0;
}

void sim_rto_unback(sim_rto_t *e)
{
    e->start_us = e->rto_us = e->base_us;
    e->backoffs = 0;
    e->escalate = 0;
}

int64_t sim_rto_us(const sim_rto_t *e)
{
    return e->rto_us;
}
