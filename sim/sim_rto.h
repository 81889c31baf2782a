/* sim_rto.h - one robot's re-send timeout, adaptive to its round trip.
 *
 * RFC 6298's estimator (section 2), one per robot (sim_session keeps one
 * for each): a round-trip sample R updates
 *     first sample:  SRTT = R, RTTVAR = R / 2
 *     later:         RTTVAR = 3/4 RTTVAR + 1/4 |SRTT - R|, then SRTT = 7/8 SRTT + 1/8 R
 * and RTO = SRTT + max(G, 4 RTTVAR), kept within [min_us, max_us]; before
 * the first sample RTO is initial_us. Each timeout doubles the RTO (up to
 * max_us: "back off the timer", 5.5). Karn's rule is the caller's: a
 * sample only from an answer that can only be to the first transmission
 * (sim_session: a step that was not re-sent before the robot answered it).
 *
 * What a new step begins with (sim_rto_step) differs from RFC 6298, which
 * keeps the whole backed-off RTO for the next packet until a sample. Here a
 * step begins with SRTT + max(G, 4 RTTVAR), unless the robot's answer to the
 * last re-sent step said the estimate is too small (sim_rto_ambiguous: no
 * sample yet; or the answer came later than twice that RTO after the
 * latest transmission, so it is not just a loss the re-send repaired, as an
 * answer to the re-send comes about SRTT after it; or the step timed out
 * SIM_RTO_ESCALATE_TIMEOUTS times, more than random loss explains, 4% of
 * the steps at --drop-rate 0.1 on every process): then with the RTO the
 * previous step began with, doubled. Why: the RFC's backoff is
 * for congestion; our losses are random (a radio, --drop-rate) and the
 * lockstep has one step in flight, so carrying the doublings of an unlucky
 * step into the next ones made a run of losses cost every following step
 * again (at --drop-rate 0.1 on every process the timer ran away to seconds
 * and the run took 80 s). The doubling from step to step still escalates
 * the timer, while the answers come late, until the round trip fits under
 * it and gives a sample, which is what Karn's rule needs (a round trip that
 * jumps from 0.1 ms to 40 ms is found in about nine steps).
 * Within one step the first SIM_RTO_ESCALATE_TIMEOUTS timeouts double the
 * RTO only max_doublings times (once: 2 x the step's start), every later
 * one doubles it (up to max_us): each try fails alike under random loss, so
 * doubling from the first timeout on makes the expected wait grow with the
 * chance of a failed try, without bound once half the tries fail (as when a
 * robot's process is not scheduled for a while on a loaded machine: waits
 * of seconds were seen); after three failed tries the robot is more likely
 * away (killed, restarting) than unlucky, and is not flooded;
 * measured interleaved at --drop-rate 0.1 on every process, 1,500 trials,
 * 5x5 informed: 2,638 and 1,966 steps/s with one doubling, 2,290 and 1,738
 * with two, 1,001 and 1,334 with four.
 *
 * Pure arithmetic, no clock of its own: times are microseconds the caller
 * measured (the session's clock). */
#ifndef SIM_RTO_H
#define SIM_RTO_H

#include <stdint.h>

typedef struct {
    int64_t initial_us;     /* the RTO before the first sample */
    int64_t min_us, max_us; /* the floor and the ceiling of every RTO, backed off or not */
    int64_t granularity_us; /* G */
    int max_doublings;      /* of the RTO within one step */
} sim_rto_params_t;

/* The bounds above. */
#define SIM_RTO_PARAMS_DEFAULT                                                                                   \
    {.initial_us = 5000, .min_us = 150, .max_us = 1000000, .granularity_us = 50, .max_doublings = 1}
/* p for a run whose robots count as silent after timeout_us: its ceiling at
 * most a fiftieth of that (not under the floor; timeout_us <= 0: p as it
 * is). A robot is asked at least 50 times before it counts as silent, so a
 * burst of losses (seen under --drop-rate on a loaded machine: a step's
 * waits of 5 s with a 1 s ceiling) cannot end a run the fixed timer
 * survives. */
sim_rto_params_t sim_rto_params_for_timeout(sim_rto_params_t p, int64_t timeout_us);
/* Timeouts in one step that make the next step begin backed off, and
 * after which each timeout doubles the RTO (above). */
#define SIM_RTO_ESCALATE_TIMEOUTS 3

typedef struct {
    sim_rto_params_t params;
    double srtt_us, rttvar_us;  /* 0 until the first sample */
    int64_t base_us;            /* SRTT + max(G, 4 RTTVAR) within the bounds (initial_us before a sample) */
    int64_t start_us;           /* the RTO the current step began with (sim_rto_step) */
    int64_t rto_us;             /* start_us backed off: the timeout in force */
    int backoffs;               /* timeouts in the current step (since it began or the last sample) */
    int escalate;               /* sim_rto_ambiguous said the estimate is too small */
    int64_t samples, timeouts;
    int64_t min_rtt_us;         /* the least sample so far; 0 before one */
    int64_t last_rtt_us;
} sim_rto_t;

void sim_rto_init(sim_rto_t *e, const sim_rto_params_t *params);
/* A round-trip sample of rtt_us (>= 0): SRTT, RTTVAR and RTO as above; the
 * backoff ends. */
void sim_rto_sample(sim_rto_t *e, int64_t rtt_us);
/* The timer expired: RTO doubles, up to max_us (the first
 * SIM_RTO_ESCALATE_TIMEOUTS of a step only max_doublings times). */
void sim_rto_timeout(sim_rto_t *e);
/* The robot answered a re-sent step (no sample: Karn's rule), since_us after
 * its latest transmission: later than twice SRTT + max(G, 4 RTTVAR), after
 * SIM_RTO_ESCALATE_TIMEOUTS timeouts, or before any sample, the next step
 * begins backed off (above). */
void sim_rto_ambiguous(sim_rto_t *e, int64_t since_us);
/* A new step: RTO = the previous step's start doubled after an ambiguous
 * answer that escalates, else SRTT + max(G, 4 RTTVAR) (above). */
void sim_rto_step(sim_rto_t *e);
/* Forget the backoff (RTO back to SRTT + max(G, 4 RTTVAR)) without a sample:
 * the robot said it is there (its hello) but has not had the step. */
void sim_rto_unback(sim_rto_t *e);
/* The timeout in force, microseconds. */
int64_t sim_rto_us(const sim_rto_t *e);

#endif
