/* sim_session.c - the lockstep loop over sim_link, sim_run and injected I/O. */
#include "sim_session.h"

#include <inttypes.h>
#include <string.h>

static int64_t now(const sim_session_t *s)
{
    return s->io.now_us(s->io.ctx);
}

static int stop_requested(const sim_session_t *s)
{
    return s->io.stop_requested && s->io.stop_requested(s->io.ctx);
}

static void publish(sim_session_t *s, const apq_obs_t *obs)
{
    s->io.publish_step(s->io.ctx, s->link.seq, obs);
}

/* ---- the re-send timer (sim_session.h) ---------------------------------------- */

static int waiting(const sim_link_t *l, int r)
{
    return l->shutdown ? !l->reported[r] : !l->answered[r];
}

/* Adaptive: the step is due again when the slowest robot still waiting is. */
static void set_deadline(sim_session_t *s)
{
    if (!s->params.adaptive_resend) { return; }
    int64_t due = 0;
    for (int r = 0; r < s->link.params.num_robots; r++) {
        if (waiting(&s->link, r) && sim_rto_us(&s->rto[r]) > due) { due = sim_rto_us(&s->rto[r]); }
    }
    sim_link_set_deadline(&s->link, s->last_pub_us + (due > 0 ? due : s->rto[0].params.max_us));
}

/* sim_link_begin_step, and the timer's account of the new step. */
static void begin_step(sim_session_t *s, int shutdown)
{
    const int64_t t = now(s);
    sim_link_begin_step(&s->link, shutdown, t);
    s->last_pub_us = t;
    s->step_resent = 0;
    s->resend_for = 0;
    for (int r = 0; r < s->link.params.num_robots; r++) { sim_rto_step(&s->rto[r]); }
    set_deadline(s);
}

/* sim_link_poll said RESEND at t: the timeout of every robot still waiting. */
static void on_resend(sim_session_t *s, int64_t t)
{
    s->last_pub_us = t;
    s->step_resent = 1;
    s->resend_for = s->resend_answered = s->resend_soon = 0;
    for (int r = 0; r < s->link.params.num_robots; r++) {
        if (!waiting(&s->link, r)) { continue; }
        s->resend_for |= 1u << r;
        sim_rto_timeout(&s->rto[r]);
    }
    set_deadline(s);
}

/* Robot r's first answer to the step, at t: a sample when the step was sent
 * once (Karn), else a verdict on the latest re-send. */
static void on_answer(sim_session_t *s, int r, int64_t t)
{
    const unsigned bit = 1u << r;
    if (!s->step_resent) {
        sim_rto_sample(&s->rto[r], t - s->link.sent_us);
    } else {
        sim_rto_ambiguous(&s->rto[r], t - s->last_pub_us);
    }
    if (s->step_resent && (s->resend_for & bit)) {
        s->resend_answered |= bit;
        if (t - s->last_pub_us < s->rto[r].min_rtt_us / 2) { s->resend_soon |= bit; }
        if (s->resend_answered == s->resend_for) {
            if (s->resend_soon == s->resend_for) { s->spurious_resends++; }
            s->resend_for = 0;
        }
    }
    set_deadline(s);
}

void sim_session_timer_text(const sim_session_t *s, char *buf, size_t size)
{
    size_t n = 0;
    if (s->params.adaptive_resend) {
        n += (size_t)snprintf(buf, size, "re-send timer adaptive (RFC 6298, RTO %.2f to %.0f ms):",
                              (double)s->rto[0].params.min_us / 1e3, (double)s->rto[0].params.max_us / 1e3);
    } else {
        n += (size_t)snprintf(buf, size, "re-send timer fixed, every %.3f ms; measured:",
                              (double)s->link.params.resend_us / 1e3);
    }
    for (int r = 0; r < s->link.params.num_robots && n < size; r++) {
        const sim_rto_t *e = &s->rto[r];
        n += (size_t)snprintf(buf + n, size - n,
                              "%s robot %d SRTT %.3f ms, RTTVAR %.3f ms, RTO %.3f ms, least %.3f ms (%" PRId64
                              " samples)",
                              r ? "," : "", r, e->srtt_us / 1e3, e->rttvar_us / 1e3, (double)sim_rto_us(e) / 1e3,
                              (double)e->min_rtt_us / 1e3, e->samples);
    }
    if (n < size) {
        snprintf(buf + n, size - n, "; %" PRId64 " re-sends, %" PRId64 " spurious", s->link.resends,
                 s->spurious_resends);
    }
}

void sim_session_init(sim_session_t *s, const sim_session_params_t *params, const sim_session_io_t *io,
                      sim_run_t *run, const sim_world_t *world, const sim_joint_t *joint,
                      const sim_run_params_t *rp)
{
    memset(s, 0, sizeof *s);
    s->params = *params;
    s->io = *io;
    s->run = run;
    sim_link_params_t lp = params->link;
    lp.num_robots = world->map.num_robots;
    sim_link_init(&s->link, &lp);
    const sim_rto_params_t defaults = SIM_RTO_PARAMS_DEFAULT;
    const sim_rto_params_t bounds =
        params->rto.max_us > 0 ? params->rto : sim_rto_params_for_timeout(defaults, params->link.timeout_us);
    for (int r = 0; r < APQ_MAX_ROBOTS; r++) { sim_rto_init(&s->rto[r], &bounds); }
    sim_run_start(run, world, joint, rp);
}

int sim_session_on_action(sim_session_t *s, int64_t run_id, int64_t seq, int robot_id, int action,
                          const apq_rom_values_t *rom)
{
    const int64_t t = now(s);
    const int was_waiting = robot_id >= 0 && robot_id < s->link.params.num_robots && waiting(&s->link, robot_id);
    const int verdict = sim_link_on_action(&s->link, run_id, seq, robot_id, action, rom, t);
    if (was_waiting && verdict == SIM_LINK_ACCEPTED && !waiting(&s->link, robot_id)) { on_answer(s, robot_id, t); }
    if (was_waiting && verdict == SIM_LINK_HELLO && s->params.adaptive_resend) {
        sim_rto_unback(&s->rto[robot_id]);
        set_deadline(s);
    }
    return verdict;
}

int sim_session_on_report(sim_session_t *s, int64_t run_id, int64_t seq, int robot_id)
{
    const int64_t t = now(s);
    const int was_waiting = robot_id >= 0 && robot_id < s->link.params.num_robots && waiting(&s->link, robot_id);
    const int verdict = sim_link_on_report(&s->link, run_id, seq, robot_id, t);
    if (was_waiting && verdict == SIM_LINK_ACCEPTED && !waiting(&s->link, robot_id)) { on_answer(s, robot_id, t); }
    return verdict;
}

void sim_session_on_undecodable(sim_session_t *s)
{
    sim_link_on_undecodable(&s->link);
}

/* Publish the current step until every robot has answered it. 0, or the
 * status that ends the run (its reason in s->abort_reason). */
static sim_session_status_t await_answers(sim_session_t *s, const apq_obs_t *obs)
{
    sim_link_t *l = &s->link;
    while (!sim_link_step_done(l) && !stop_requested(s)) {
        const char *why = "receive failed";
        if (s->io.wait(s->io.ctx, sim_link_deadline(l) - now(s), &why) < 0) {
            s->abort_reason = why;
            return SIM_SESSION_TRANSPORT;
        }
        int todo = sim_link_poll(l, now(s));
        if (todo == SIM_LINK_REFUSED) {
            if (l->refusal_own) {
                snprintf(s->abort_text, sizeof s->abort_text, "%s", l->refusal);
            } else {
                snprintf(s->abort_text, sizeof s->abort_text, "refusing a robot built for another world: %s",
                         l->refusal);
            }
            s->abort_reason = s->abort_text;
            return SIM_SESSION_REFUSED;
        }
        if (todo == SIM_LINK_SILENT) {
            snprintf(s->abort_text, sizeof s->abort_text,
                     "robot %d silent for %.1f s at step %" PRId64 " (trial %u); run aborted", l->silent_robot,
                     (double)l->silent_us / 1e6, l->seq, s->run->trials_done + 1);
            s->abort_reason = s->abort_text;
            return SIM_SESSION_SILENT;
        }
        if (todo == SIM_LINK_RESEND) {
            on_resend(s, now(s));
            publish(s, obs);
        }
    }
    return SIM_SESSION_FINISHED;
}

int sim_session_policy(void *session, uint64_t joint_state, uint8_t *actions)
{
    sim_session_t *s = session;
    const uint64_t cells = (uint64_t)sim_map_cells(&s->run->world->map);
    if (s->query_status != SIM_SESSION_FINISHED) { return -1; }
    apq_obs_t q = {.trial = s->run->trials_done, .mode = APQ_MODE_EVAL,
                   .flags = APQ_FLAG_TRIAL_START | APQ_FLAG_QUERY};
    uint64_t rest = joint_state; /* sum_k pos[k] cells^(N-1-k): the last robot the least significant digit */
    for (int r = s->link.params.num_robots; r-- > 0;) {
        q.pos[r] = (uint16_t)(rest % cells);
        rest /= cells;
    }
    if (rest != 0) { return -1; }
    const int64_t resends = s->link.resends;
    begin_step(s, 0);
    publish(s, &q);
    sim_session_status_t status = await_answers(s, &q);
    if (status == SIM_SESSION_FINISHED && stop_requested(s)) {
        s->abort_reason = "stopped by a signal";
        status = SIM_SESSION_STOPPED;
    }
    s->query_resends += s->link.resends - resends;
    if (status != SIM_SESSION_FINISHED) {
        s->query_status = status;
        return -1;
    }
    s->query_steps++;
    const uint8_t *a = sim_link_actions(&s->link);
    for (int r = 0; r < s->link.params.num_robots; r++) { actions[r] = a[r]; }
    return 0;
}

/* An early end: tell the robots still alive that the run is over, so they exit now. */
static void goodbye(sim_session_t *s)
{
    apq_obs_t bye = *sim_run_observation(s->run);
    const char *why;
    if (s->link.refused_robot >= 0) {
        /* The step once more first: a robot that came up after it was
         * published takes the SHUTDOWN for a future step; from this one
         * it learns the world (and refuses it, or answers and then leaves). */
        publish(s, &bye);
        s->io.wait(s->io.ctx, 20000, &why);
    }
    bye.flags = APQ_FLAG_SHUTDOWN;
    begin_step(s, 1);
    for (int i = 0; i < 3; i++) {
        publish(s, &bye);
        s->io.wait(s->io.ctx, 20000, &why);
    }
}

/* The progress line: the learning trials since the last one, the latest evaluation. */
typedef struct {
    int64_t window_steps, window_trials;
    int64_t last_eval_trial, last_eval_solved;
} progress_t;

static void progress_line(const sim_session_t *s, progress_t *p, double elapsed_s)
{
    const sim_run_t *run = s->run;
    fprintf(s->params.progress,
            "sim: trial %6u/%u  states %6u/%" PRIu64 "  mean length %7.1f  last eval %s%s  %.0f steps/s\n",
            run->trials_done, run->params.trials, run->states_explored, sim_run_states_total(run->world),
            p->window_trials ? (double)p->window_steps / (double)p->window_trials : 0.0,
            p->last_eval_trial < 0 ? "-" : (p->last_eval_solved ? "solved" : "not solved"),
            run->converged_trial >= 0 ? " (converged)" : "", (double)run->steps_total / elapsed_s);
    p->window_steps = p->window_trials = 0;
}

sim_session_status_t sim_session_run(sim_session_t *s)
{
    const sim_session_io_t *io = &s->io;
    const sim_session_params_t *pa = &s->params;
    sim_run_t *run = s->run;
    const int64_t t0 = s->t0_us = now(s);
    int64_t next_sample = t0 + pa->sample_us, next_progress = t0 + pa->progress_us;
    progress_t prog = {.last_eval_trial = -1};
    sim_session_status_t status = SIM_SESSION_FINISHED;
    s->abort_reason = NULL;
    for (;;) {
        const apq_obs_t *obs = sim_run_observation(run);
        const int shutdown = (obs->flags & APQ_FLAG_SHUTDOWN) != 0;
        begin_step(s, shutdown);
        publish(s, obs);
        status = await_answers(s, obs);
        if (status == SIM_SESSION_FINISHED && stop_requested(s)) {
            s->abort_reason = "stopped by a signal";
            status = SIM_SESSION_STOPPED;
        }
        if (status != SIM_SESSION_FINISHED || shutdown) { break; }

        sim_trial_summary_t ts;
        sim_eval_summary_t es;
        int ev = sim_run_advance(run, sim_link_actions(&s->link), &ts, &es);
        if (ev & SIM_EVENT_TRIAL) {
            if (io->trial) { io->trial(io->ctx, &ts); }
            prog.window_steps += ts.steps;
            prog.window_trials++;
        }
        if (ev & SIM_EVENT_EVAL) {
            const char *why = io->after_eval ? io->after_eval(io->ctx, s, &es) : NULL;
            if (s->query_status != SIM_SESSION_FINISHED) {
                status = s->query_status;
                break;
            }
            if (why) {
                s->abort_reason = why;
                status = SIM_SESSION_RECORDS;
                break;
            }
            if (io->eval) { io->eval(io->ctx, &es); }
            prog.last_eval_trial = es.after_trial;
            prog.last_eval_solved = es.solved;
        }
        const char *failed = io->records_failed ? io->records_failed(io->ctx) : NULL;
        if (failed) {
            s->abort_reason = failed;
            status = SIM_SESSION_RECORDS;
            break;
        }
        const int64_t t = now(s);
        if (pa->sample_us > 0 && t >= next_sample) {
            if (io->sample) { io->sample(io->ctx, (double)(t - t0) / 1e6); }
            next_sample = t + pa->sample_us;
        }
        if (pa->progress_us > 0 && pa->progress && t >= next_progress) {
            progress_line(s, &prog, (double)(t - t0) / 1e6);
            next_progress = t + pa->progress_us;
        }
    }
    s->wall_s = (double)(now(s) - t0) / 1e6;
    if (status != SIM_SESSION_FINISHED) {
        goodbye(s);
        if (s->link.refused_robot >= 0) {
            status = SIM_SESSION_REFUSED;
        } else if (stop_requested(s)) {
            status = SIM_SESSION_STOPPED;
        }
    }
    /* the last step's cells, for every watcher */
    if (pa->sample_us > 0 && io->sample) { io->sample(io->ctx, (double)(now(s) - t0) / 1e6); }
    return status;
}
