/* sim_session.h - one lockstep run of the simulator, transport-free.
 *
 * The loop apq_sim runs: publish step seq, wait until every robot has
 * answered it (re-sending it while one has not, on the re-send timer
 * below), advance the run (sim_run),
 * hand out its records; after the SHUTDOWN step (the robots' reports
 * complete it) the run is finished. Every protocol decision is sim_link's
 * (sim_link.h). A robot silent for the timeout, a robot whose ROM was built
 * for another world, a failed transport, a failed record or a stop request
 * end the run early: the session tells the robots still alive that it is
 * over (three SHUTDOWN steps, after one more publication of the current step
 * when a robot was refused) and says why.
 *
 * The transport, the clock and the records are the owner's, injected as a
 * struct of function pointers with a context pointer (sim_session_io_t): the
 * LCM main (sim_main.c) passes its buses and the monotonic clock, a test a
 * fake network of in-process robots and a fake clock. The owner hands every
 * message its wait() receives to sim_session_on_*, and makes the records
 * that need the transport's own types (robot reports, the RUN and SUMMARY
 * records) itself, before and after sim_session_run.
 *
 * The re-send timer: a fixed interval (link.resend_us after each
 * publication), or adaptive (params.adaptive_resend): one RFC 6298
 * estimator per robot (sim_rto.h), fed with the time from a step's
 * publication to the robot's first answer, but only when the step had not
 * been re-sent before that answer (Karn's rule: the answer may be to any
 * transmission, as a robot answers every copy). Each robot still waiting is
 * due at the step's latest publication + its RTO; the step is re-sent when
 * the slowest of them is due (a re-send reaches every robot), and that
 * timeout backs off the RTO of each robot still waiting. A robot's hello
 * (it is up and has had no step yet) forgets its backoff, so the first
 * step reaches robots that start late soon after they say so. Both modes
 * measure the round trips (rto[]) and count the spurious re-sends: a
 * re-send is spurious when each robot it waited for answered sooner than
 * half its least measured round trip after it, too soon for an answer to
 * it, so the answer was to an earlier transmission (a lower bound: a late
 * answer to the first transmission that comes later than that is not told
 * from an answer to the re-send). */
#ifndef SIM_SESSION_H
#define SIM_SESSION_H

#include <stdint.h>
#include <stdio.h>

#include "apq_types.h"
#include "sim_link.h"
#include "sim_rto.h"
#include "sim_run.h"

typedef struct sim_session sim_session_t;

typedef struct {
    void *ctx;                  /* handed to every call */
    /* A monotonic clock in microseconds (sim_link's). */
    int64_t (*now_us)(void *ctx);
    /* Publish step `seq` (sim_link's) with observation `obs`. */
    void (*publish_step)(void *ctx, int64_t seq, const apq_obs_t *obs);
    /* Wait at most timeout_us (<= 0: only look) for a message and hand what
     * came to sim_session_on_*. 0, or -1 with what failed in *why when the
     * transport cannot receive any more (the run ends). */
    int (*wait)(void *ctx, int64_t timeout_us, const char **why);
    /* Nonzero once the run should end (a signal); NULL: never. */
    int (*stop_requested)(void *ctx);
    /* The records the session makes, each NULL for none: a learning trial
     * ended, an evaluation ended, the live view's snapshot (elapsed_s since
     * sim_session_run began). */
    void (*trial)(void *ctx, const sim_trial_summary_t *ts);
    void (*eval)(void *ctx, const sim_eval_summary_t *es);
    void (*sample)(void *ctx, double elapsed_s);
    /* Why the records cannot be kept any more (the run ends), or NULL. */
    const char *(*records_failed)(void *ctx);
    /* After each evaluation, before its record (eval): the robots are as
     * the evaluation left them, and the owner may ask them for their greedy
     * policy here with sim_session_policy (the learned policy's evaluation,
     * a policy log). NULL, or a NULL return: the run goes on; else why it
     * must end, as a failed record ends it (SIM_SESSION_RECORDS), unless a
     * failed query has ended it already: its status and reason stand. */
    const char *(*after_eval)(void *ctx, sim_session_t *s, const sim_eval_summary_t *es);
} sim_session_io_t;

typedef struct {
    sim_link_params_t link;     /* num_robots: any, the map's goes into s->link.params (read there only) */
    int64_t sample_us;          /* a sample() every this long, and one at the end; 0: none */
    int64_t progress_us;        /* a progress line on `progress` every this long; 0: none */
    FILE *progress;
    /* 0: re-send every link.resend_us; 1: the adaptive timer (above). */
    int adaptive_resend;
    /* its bounds; all 0: sim_rto_params_for_timeout(SIM_RTO_PARAMS_DEFAULT, link.timeout_us) */
    sim_rto_params_t rto;
} sim_session_params_t;

/* How a run ended, in the order the end is decided: a refused robot stands
 * over a stop request, which stands over the first reason the loop met. */
typedef enum {
    SIM_SESSION_FINISHED = 0,   /* the SHUTDOWN step was answered */
    SIM_SESSION_REFUSED,        /* a robot's ROM was built for another world */
    SIM_SESSION_STOPPED,        /* stop_requested */
    SIM_SESSION_SILENT,         /* a robot was silent for the timeout */
    SIM_SESSION_TRANSPORT,      /* wait() failed */
    SIM_SESSION_RECORDS         /* records_failed() */
} sim_session_status_t;

struct sim_session {
    sim_session_params_t params;
    sim_session_io_t io;
    sim_link_t link;
    sim_run_t *run;
    int64_t t0_us;              /* when sim_session_run began */
    double wall_s;              /* how long its loop ran (before any goodbye) */
    const char *abort_reason;   /* after an early end: why (the RUN record's message), else NULL */
    char abort_text[800];
    /* Policy queries (sim_session_policy): steps of the link's seq, but no
     * step of the run (not in run->steps_total nor any trial). */
    int64_t query_steps;        /* query steps both robots answered */
    int64_t query_resends;      /* re-sends of query steps (also in link.resends) */
    sim_session_status_t query_status; /* FINISHED, or how a query ended the run */
    /* The re-send timer (above): each robot's estimator, and the current step's account. */
    sim_rto_t rto[APQ_MAX_ROBOTS];
    int64_t last_pub_us;        /* the step's latest publication */
    int step_resent;            /* it has been re-sent: its answers are no samples */
    unsigned resend_for;        /* bit r: robot r was waiting at its latest re-send (0: judged, or none) */
    unsigned resend_answered;   /* bit r: ... and has answered since */
    unsigned resend_soon;       /* bit r: ... too soon to answer that re-send */
    int64_t spurious_resends;   /* re-sends judged spurious (above); also in link.resends */
};

/* Start `run` (the caller's, sim_run_start) and the link; nothing is sent.
 * The link waits for the world's robots (its map's count, whatever
 * params->link.num_robots says). */
void sim_session_init(sim_session_t *s, const sim_session_params_t *params, const sim_session_io_t *io,
                      sim_run_t *run, const sim_world_t *world, const sim_joint_t *joint,
                      const sim_run_params_t *rp);

/* Run the lockstep loop to its end (see above). */
sim_session_status_t sim_session_run(sim_session_t *s);

/* The LCM path's policy oracle (a sim_policy_fn of sim_policy.h, with
 * `session` a sim_session_t *), for the owner's after_eval: every robot's
 * greedy action at joint state sum_k pos[k] * cells^(N-1-k) (pos0 * cells +
 * pos1 for two; cells: sim_map_cells) into actions[0..N-1].
 * One policy query step: seq the link's next, MODE_EVAL, flags TRIAL_START
 * | QUERY, the N positions, trial the learning trials done; published,
 * re-sent and timed out as every step, and answered by each robot as an
 * evaluation step (apq_greedy_action), which changes nothing it learns
 * with. Counted in query_steps, not in the run's steps. 0; -1 for a state
 * off the map, or when the run must end (a silent or refused robot, a
 * failed transport, a stop request: query_status and abort_reason say
 * which, and sim_session_run ends with it once after_eval returns). */
int sim_session_policy(void *session, uint64_t joint_state, uint8_t *actions);

/* The re-send timer's account for the closing lines: the mode, each robot's
 * SRTT, RTTVAR, RTO, least round trip and samples, the re-sends and the
 * spurious ones, in `buf` (one line, no newline). */
void sim_session_timer_text(const sim_session_t *s, char *buf, size_t size);

/* Incoming messages, from the owner's wait(): sim_link's verdicts
 * (SIM_LINK_ACCEPTED .. SIM_LINK_WRONG_ROM), stamped with the session's clock. */
int sim_session_on_action(sim_session_t *s, int64_t run_id, int64_t seq, int robot_id, int action,
                          const apq_rom_values_t *rom);
int sim_session_on_report(sim_session_t *s, int64_t run_id, int64_t seq, int robot_id);
void sim_session_on_undecodable(sim_session_t *s);

#endif
