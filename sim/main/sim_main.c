/* sim_main.c - the grid simulator as a process: the world core behind LCM.
 *
 * Lockstep (sim/sim_session.h, the loop; sim/sim_link.h, its protocol):
 * publish step seq on <prefix>STEP (the step bus), wait until every robot
 * of the map (ids 0 .. num_robots - 1) has answered seq on <prefix>ACTION (the
 * answer bus), re-sending it on the session's timer (adaptive to each robot's
 * round trip, or every --resend-ms when given); advance the run; record trials
 * and evaluations. A robot
 * silent for --timeout seconds ends the run (exit 3) with an ABORTED record
 * on <prefix>RUN, so the log stays complete and readable. A robot whose ROM
 * was built for another gamma, success probability or step reward ends the
 * run the same way (exit 2): each step states the world's values, each
 * answer and hello the ROM's. This file is the session's LCM transport and
 * records: decode and hand over, publish, wait on the answer bus with the
 * monotonic clock, encode the records. The options come from the parameter
 * table (proc_params.h).
 *
 * Records (RUN, TRIAL, EVAL, the robots' accepted ROBOT reports, SUMMARY and
 * the live view's SAMPLE) go on the records bus, and with --records-log FILE
 * first into an LCM event log written here with LCM's own writer
 * (lcm/eventlog.h), so no listener's queue can lose one. Each record is
 * flushed to the kernel (one write(2) per record) before the run goes on: a
 * killed simulator loses no record it made. The file is fsynced once, at the
 * end of the run (finished or aborted): a power cut can still lose what the
 * kernel had not written back. The buses: proc_util.h, lcmtypes/README.md.
 *
 * Signed messages (--key-file, proc/proc_key.h, firmware/apq_sig.h): every
 * step publication (re-sends too) is signed anew as the simulator (sender
 * APQ_SIG_SENDER_SIM); proc_fault's duplicates are the same bytes, replays
 * the robots drop. Every record is signed once, and the records log and the
 * records bus get the same bytes; a robot's report is relayed with its own
 * trailer. An ACTION or ROBOT message must be signed by the robot it names,
 * with a counter above that robot's last: others are dropped and counted
 * (the RUN record and summary.json's "signing"). While the first step
 * waits for its answers, a robot none of whose messages verified that sent
 * SIM_SIG_START_N unsigned or bad-MAC ones over SIM_SIG_START_S (its hellos
 * come every 0.2 s) is refused (exit 2, saying which robot and why); later
 * forgeries are only counted. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>
#include <sys/prctl.h>

#include <lcm/eventlog.h>
#include <lcm/lcm.h>

#include "apq_action_t.h"
#include "apq_eval_t.h"
#include "apq_robot_report_t.h"
#include "apq_run_t.h"
#include "apq_sample_t.h"
#include "apq_step_t.h"
#include "apq_summary_t.h"
#include "apq_trial_t.h"
#include "proc_fault.h"
#include "proc_key.h"
#include "proc_params.h"
#include "proc_util.h"
#include "sim_policy.h"
#include "sim_run.h"
#include "sim_session.h"
#include "sim_summary.h"
#include "sim_verdict.h"

_Static_assert(SIM_LINK_SEQ_HELLO == APQ_ACTION_T_SEQ_HELLO, "one hello seq");
_Static_assert(APQ_STEP_T_MAX_ROBOTS == APQ_MAX_ROBOTS && APQ_EVAL_T_MAX_ROBOTS == APQ_MAX_ROBOTS &&
                   APQ_TRIAL_T_MAX_ROBOTS == APQ_MAX_ROBOTS && APQ_RUN_T_MAX_ROBOTS == APQ_MAX_ROBOTS &&
                   APQ_SAMPLE_T_MAX_ROBOTS == APQ_MAX_ROBOTS,
               "the messages carry up to APQ_MAX_ROBOTS robots");

/* The start-phase refusal of a robot whose messages cannot be verified:
 * SIM_SIG_START_N of them, the first SIM_SIG_START_S ago, and none valid.
 * The wait keeps a forger from having a robot refused with a few datagrams
 * sent as it before the robot's own first message (a hello every 0.2 s, the
 * first answer within milliseconds); it is shorter than the robot's own
 * (ROBOT_LCM_SIG_START_S), so that the simulator refuses a robot with the
 * wrong key first and names it. */
#define SIM_SIG_START_N 3
#define SIM_SIG_START_S 0.5

static sim_map_t map;
static sim_world_t world;
static sim_joint_t joint; /* the map's joint optimum: the run's */
static sim_run_t run;

typedef struct {
    lcm_t *lcm[PROC_NUM_BUSES]; /* step, answer, records (proc_util.h); equal URLs share one */
    sim_session_t ses;          /* the lockstep loop and its link */
    int num_robots;             /* the map's (the link waits for them) */
    apq_robot_report_t report[APQ_MAX_ROBOTS]; /* the last counted report of each robot */
    uint8_t have_report[APQ_MAX_ROBOTS];
    proc_fault_t fault_tx, fault_rx;
    char ch_step[96], ch_action[96], ch_trial[96], ch_eval[96], ch_robot[96], ch_run[96], ch_summary[96],
        ch_sample[96];
    sim_summary_t summary;      /* the run's summary.json record, built as it goes */
    lcm_eventlog_t *log;        /* --records-log, or NULL */
    const char *log_path;
    int log_errno;              /* the first failed write of the log (then it is written no more) */
    int64_t sample_seq;         /* SAMPLE: the last one's number, its time (since the loop began) and step count */
    double sample_t;
    uint64_t sample_steps;
    char records_failure[800];  /* why the records log failed (sim_session_io_t.records_failed) */
    FILE *policy_log;           /* --policy-log, or NULL */
    const char *policy_log_path;
    char policy_failure[800];
    int stochastic;             /* --stochastic: the stochastic verdict, solved before the run */
    sim_verdict_t verdict;
    char verdict_failure[300];
    proc_sig_t sig;             /* --key-file, --insecure: the signer and the receiver of ACTION and ROBOT */
    uint32_t sig_bad[APQ_MAX_ROBOTS][APQ_SIG_VERDICTS]; /* per claimed robot, before it was first verified */
    uint8_t sig_verified[APQ_MAX_ROBOTS];               /* a message of the robot was accepted */
    double sig_first_bad[APQ_MAX_ROBOTS];               /* proc_now() of the first of sig_bad; 0: none yet */
} sim_lcm_t;

/* The session's clock: microseconds of the monotonic clock. */
static int64_t now_us(void *ctx)
{
    (void)ctx;
    return (int64_t)(proc_now() * 1e6);
}

/* An event log's timestamp, as lcm-logger's: microseconds since the epoch. */
static int64_t wall_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

static void usage(FILE *f, const char *prog)
{
    fprintf(f, "usage: %s --map FILE [options]\n"
               "The grid world simulator (2 to 4 robots, the map's); robots talk to it over LCM.\n", prog);
    proc_params_help(f, &(proc_cli_t){.scope = PROC_SIM});
    fprintf(f, "SIGINT or SIGTERM ends the run cleanly: an ABORTED record, robots told to stop, exit 4.\n"
               "A robot whose ROM was built for another gamma, success probability or step reward\n"
               "ends the run the same way, with exit 2.\n");
}

/* The command line, from the parameter table (scope PROC_SIM). */
typedef struct {
    const char *map_path, *url, *prefix, *records_log, *policy_log;
    const char *bus_url[PROC_NUM_BUSES]; /* --step-url, --answer-url, --records-url (NULL: derived) */
    double live_hz;
    sim_world_params_t wp;
    sim_run_params_t rp;
    int32_t gamma_q16;          /* the world's discount factor: the robots' ROM check, the stochastic verdict's */
    int stochastic;             /* --stochastic, with verdict's parameters */
    sim_verdict_params_t verdict;
    int64_t run_id;
    double resend_ms, timeout, startup_timeout, progress, drop_rate, dup_rate;
    int resend_fixed;           /* --resend-ms given: a fixed interval; else the adaptive timer */
    uint64_t fault_seed;
    proc_sig_t sig;             /* --key-file, --insecure */
} sim_opts_t;

/* -1: run with *out; else the exit code (0 after --help, 2 for bad options). */
static int parse_options(int argc, char **argv, sim_opts_t *out)
{
    const proc_cli_t cli = {.scope = PROC_SIM, .prog = argv[0], .usage = usage};
    proc_values_t v;
    int rc = proc_params_parse(&cli, argc, argv, &v);
    if (rc != PROC_PARSE_OK) { return rc == PROC_PARSE_HELP ? 0 : 2; }
    *out = (sim_opts_t){.map_path = v.v[PP_MAP_FILE].text, .url = v.v[PP_LCM_URL].text,
                        .prefix = v.v[PP_PREFIX].text, .gamma_q16 = q16_from_double(v.v[PP_GAMMA].real),
                        .run_id = v.v[PP_RUN_ID].i64, .resend_ms = v.v[PP_RESEND_MS].real,
                        .resend_fixed = v.v[PP_RESEND_MS].given,
                        .timeout = v.v[PP_TIMEOUT].real, .startup_timeout = v.v[PP_STARTUP_TIMEOUT].real,
                        .progress = v.v[PP_PROGRESS].real, .drop_rate = v.v[PP_DROP_RATE].real,
                        .dup_rate = v.v[PP_DUP_RATE].real, .fault_seed = v.v[PP_FAULT_SEED].u64,
                        .records_log = v.v[PP_RECORDS_LOG].given ? v.v[PP_RECORDS_LOG].text : NULL,
                        .policy_log = v.v[PP_POLICY_LOG].given ? v.v[PP_POLICY_LOG].text : NULL,
                        .bus_url = {v.v[PP_STEP_URL].given ? v.v[PP_STEP_URL].text : NULL,
                                    v.v[PP_ANSWER_URL].given ? v.v[PP_ANSWER_URL].text : NULL,
                                    v.v[PP_RECORDS_URL].given ? v.v[PP_RECORDS_URL].text : NULL},
                        .live_hz = v.v[PP_LIVE_HZ].real};
    proc_params_to_world(&v, &out->wp);
    proc_params_to_run(&v, &out->rp);
    out->stochastic = proc_params_to_verdict(&v, &out->verdict);
    if (proc_sig_from_options(&v, argv[0], &out->sig) != 0) { return 2; }
    return -1;
}

/* One event into the records log, flushed to the kernel: one write(2), as
 * the stream's buffer holds any record whole (main). */
static void log_record(sim_lcm_t *s, const char *channel, const void *data, int len)
{
    if (!s->log || s->log_errno) { return; }
    lcm_eventlog_event_t ev = {.timestamp = wall_us(), .channellen = (int32_t)strlen(channel), .datalen = len,
                               .channel = (char *)channel, .data = (void *)data};
    errno = 0;
    if (lcm_eventlog_write_event(s->log, &ev) != 0 || fflush(s->log->f) != 0) { s->log_errno = errno ? errno : EIO; }
}

/* One record, signed once (buf has room for the trailer: cap): into the
 * records log first (the copy no listener can lose), then the same bytes
 * on the records bus for anyone listening. */
static void record(sim_lcm_t *s, const char *channel, uint8_t *buf, int len, size_t cap)
{
    if (len < 0) { return; }
    const size_t n = proc_sig_sign(&s->sig, channel, buf, (size_t)len, cap);
    if (n == 0) { return; }
    log_record(s, channel, buf, (int)n);
    lcm_publish(s->lcm[PROC_BUS_RECORDS], channel, buf, (unsigned)n);
}

/* Encode a message of lcm-gen type T into a buffer and record it. */
#define RECORD(s, T, channel, msg)                                                                               \
    do {                                                                                                         \
        static uint8_t buf_[SIM_SUMMARY_TEXT_MAX + 1024 + APQ_SIG_TRAILER_BYTES];                                \
        const int cap_ = (int)sizeof buf_ - APQ_SIG_TRAILER_BYTES;                                               \
        if (T##_encoded_size(msg) > cap_) {                                                                      \
            fprintf(stderr, "sim: error: a %s record of %d bytes does not fit; not recorded\n", #T,             \
                    T##_encoded_size(msg));                                                                      \
            break;                                                                                               \
        }                                                                                                        \
        record(s, channel, buf_, T##_encode(buf_, 0, cap_, msg), sizeof buf_);                                   \
    } while (0)

/* Before the first step is answered: a robot none of whose messages
 * verified that sent SIM_SIG_START_N unsigned or bad-MAC ones, the first
 * SIM_SIG_START_S ago, is refused (exit 2), with what to do about it. */
static void sig_start_check(sim_lcm_t *s, int robot_id, apq_sig_verdict_t v)
{
    if (robot_id < 0 || robot_id >= s->num_robots || s->sig_verified[robot_id] || s->ses.link.seq > 1 ||
        (v != APQ_SIG_UNSIGNED && v != APQ_SIG_BAD_MAC)) {
        return;
    }
    uint32_t *bad = s->sig_bad[robot_id];
    bad[v]++;
    const double now = proc_now();
    if (s->sig_first_bad[robot_id] == 0) { s->sig_first_bad[robot_id] = now; }
    const uint32_t total = bad[APQ_SIG_UNSIGNED] + bad[APQ_SIG_BAD_MAC];
    if (total < SIM_SIG_START_N || now - s->sig_first_bad[robot_id] < SIM_SIG_START_S) { return; }
    char why[300];
    if (bad[APQ_SIG_BAD_MAC] == 0) {
        snprintf(why, sizeof why, "its messages are unsigned (%u dropped): start it with --key-file (the run's key) "
                                  "or run the simulator with --insecure", (unsigned)total);
    } else {
        snprintf(why, sizeof why, "its messages fail their MAC (%u dropped): wrong key? start it with --key-file "
                                  "and the run's key", (unsigned)bad[APQ_SIG_BAD_MAC]);
    }
    sim_link_refuse(&s->ses.link, robot_id, why);
}

/* The signature of a robot's message: 1 to take it. The signer must be
 * the robot the message names (robot_id: -1 when it did not decode). */
static int sig_accept(sim_lcm_t *s, const lcm_recv_buf_t *rbuf, const char *channel, int robot_id)
{
    const uint16_t allowed =
        robot_id >= 0 && robot_id < s->num_robots ? APQ_SIG_SENDER_BIT(robot_id) : 0;
    apq_sig_verdict_t v;
    if (proc_sig_accept(&s->sig, allowed, channel, rbuf->data, (size_t)rbuf->data_size, &v)) {
        if (v == APQ_SIG_OK && s->sig.keyed && allowed) { s->sig_verified[robot_id] = 1; }
        return 1;
    }
    sig_start_check(s, robot_id, v);
    return 0;
}

static void on_action(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    sim_lcm_t *s = user;
    int n = proc_fault_copies(&s->fault_rx);
    if (n == 0) { return; }
    apq_action_t msg;
    const int ok = apq_action_t_decode(rbuf->data, 0, (int)rbuf->data_size, &msg) >= 0;
    if (!sig_accept(s, rbuf, channel, ok ? msg.robot_id : -1)) { return; }
    for (; n > 0; n--) { /* proc_fault's copies of one verified datagram */
        if (!ok) {
            sim_session_on_undecodable(&s->ses);
            continue;
        }
        const proc_rom_t rom = {msg.rom_gamma_q16, msg.rom_success_q16, msg.rom_reward_step_q16};
        sim_session_on_action(&s->ses, msg.run_id, msg.seq, msg.robot_id, msg.action, &rom);
    }
}

/* relay: 0 for --dup-rate's extra copies of one datagram, which the records
 * log must not hold twice (the same counter twice would not verify). */
static void report_message(sim_lcm_t *s, const lcm_recv_buf_t *rbuf, int ok, const apq_robot_report_t *m,
                           int relay)
{
    if (!ok) {
        sim_session_on_undecodable(&s->ses);
        return;
    }
    const apq_robot_report_t msg = *m;
    if (sim_session_on_report(&s->ses, msg.run_id, msg.seq, msg.robot_id) == SIM_LINK_ACCEPTED && relay) {
        s->report[msg.robot_id] = msg;
        s->have_report[msg.robot_id] = 1;
        /* Into the records log, and onto the records bus unless that is the
         * answer bus the robot sent it on (one URL for all: listeners have it). */
        log_record(s, s->ch_robot, rbuf->data, (int)rbuf->data_size);
        if (s->lcm[PROC_BUS_RECORDS] != s->lcm[PROC_BUS_ANSWER]) {
            lcm_publish(s->lcm[PROC_BUS_RECORDS], s->ch_robot, rbuf->data, rbuf->data_size);
        }
    }
}

static void on_report(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    sim_lcm_t *s = user;
    int n = proc_fault_copies(&s->fault_rx);
    if (n == 0) { return; }
    apq_robot_report_t msg;
    const int ok = apq_robot_report_t_decode(rbuf->data, 0, (int)rbuf->data_size, &msg) >= 0;
    if (!sig_accept(s, rbuf, channel, ok ? msg.robot_id : -1)) { return; }
    for (int relay = 1; n > 0; n--, relay = 0) { report_message(s, rbuf, ok, &msg, relay); }
}

static void publish_step(void *ctx, int64_t seq, const apq_obs_t *obs)
{
    sim_lcm_t *s = ctx;
    const sim_link_params_t *lp = &s->ses.link.params;
    apq_step_t m = {.run_id = lp->run_id, .seq = seq, .map_hash = (int32_t)map.hash,
                    .trial = (int32_t)obs->trial, .mode = (int8_t)obs->mode, .flags = (int8_t)obs->flags,
                    .num_robots = (int8_t)s->num_robots, .gamma_q16 = lp->world.gamma_q16, .success_q16 = lp->world.success_q16,
                    .reward_step_q16 = lp->world.reward_step_q16};
    for (int i = 0; i < s->num_robots; i++) {
        m.pos[i] = (int16_t)obs->pos[i];
        m.last_action[i] = (int8_t)obs->last_action[i];
        m.reward_q16[i] = obs->reward[i];
    }
    uint8_t buf[128 + APQ_SIG_TRAILER_BYTES];
    int len = apq_step_t_encode(buf, 0, 128, &m);
    /* Signed anew each publication (a re-send too); proc_fault's copies are the same bytes. */
    const size_t n_bytes = len < 0 ? 0 : proc_sig_sign(&s->sig, s->ch_step, buf, (size_t)len, sizeof buf);
    for (int n = proc_fault_copies(&s->fault_tx); n > 0; n--) {
        if (n_bytes) { lcm_publish(s->lcm[PROC_BUS_STEP], s->ch_step, buf, (unsigned)n_bytes); }
    }
}

/* The session's wait: one message of the answer bus, at most timeout_us away. */
static int wait_answers(void *ctx, int64_t timeout_us, const char **why)
{
    sim_lcm_t *s = ctx;
    if (proc_lcm_wait(s->lcm[PROC_BUS_ANSWER], (double)timeout_us / 1e6) >= 0) { return 0; }
    *why = "LCM receive failed";
    return -1;
}

static int stop_requested(void *ctx)
{
    (void)ctx;
    return proc_stop_requested;
}

/* A trial ended: into the summary record, and a TRIAL record. */
static void publish_trial(void *ctx, const sim_trial_summary_t *ts)
{
    sim_lcm_t *s = ctx;
    sim_summary_add_trial(&s->summary, ts);
    apq_trial_t m = {.run_id = s->ses.link.params.run_id, .trial = ts->trial, .steps = ts->steps,
                     .success = ts->success, .collisions = ts->collisions, .states_explored = ts->states_explored,
                     .seq = s->ses.link.seq, .num_robots = (int8_t)s->num_robots};
    for (int r = 0; r < s->num_robots; r++) { m.reward_sum_q16[r] = ts->reward_sum[r]; }
    RECORD(s, apq_trial_t, s->ch_trial, &m);
}

/* An evaluation ended: into the summary record, and an EVAL record. */
static void publish_eval(void *ctx, const sim_eval_summary_t *es)
{
    sim_lcm_t *s = ctx;
    sim_summary_add_eval(&s->summary, es);
    apq_eval_t m = {.run_id = s->ses.link.params.run_id, .after_trial = es->after_trial, .solved = es->solved,
                    .collisions = es->collisions, .converged_trial = es->converged_trial,
                    .solved_streak = es->solved_streak, .steps = es->steps, .cap = es->cap,
                    .arrival_sum = es->arrival_sum, .optimal_sum = es->optimal_sum,
                    .optimal_makespan = es->optimal_makespan, .num_robots = (int8_t)s->num_robots};
    for (int r = 0; r < s->num_robots; r++) {
        m.arrival_step[r] = es->arrival_step[r];
        m.shortest[r] = es->shortest[r];
        m.final_pos[r] = (int16_t)es->final_pos[r];
    }
    /* The stochastic verdict of this evaluation (after_eval made it), or all 0. */
    const sim_verdict_t *v = &s->verdict;
    if (s->stochastic && v->have_last && v->last_after_trial == es->after_trial) {
        const sim_game_eval_t *e = &v->last;
        m.stochastic_method = (int8_t)sim_verdict_method_code(e);
        m.v_policy_sum = e->v_sum;
        m.regret = e->regret;
        m.ci95_sum = e->ci95_sum;
        m.policy_states = (int32_t)e->states;
        for (int r = 0; r < s->num_robots; r++) {
            m.v_policy[r] = e->v_robot[r];
            m.nash_epsilon[r] = e->nash_epsilon[r];
        }
    }
    RECORD(s, apq_eval_t, s->ch_eval, &m);
}

/* --policy-log: after each evaluation, the robots' greedy policy over every
 * joint state, asked with policy query steps (sim_session_policy). */
static const char *log_policy(void *ctx, sim_session_t *ses, const sim_eval_summary_t *es)
{
    sim_lcm_t *s = ctx;
    int rc = sim_policy_write(s->policy_log, &map, es->after_trial, sim_session_policy, ses, NULL);
    if (rc == -1) { return ses->abort_reason ? ses->abort_reason : "a policy query failed"; }
    if (rc != 0) {
        snprintf(s->policy_failure, sizeof s->policy_failure, "cannot write the policy log %s: %s",
                 s->policy_log_path, strerror(errno));
        return s->policy_failure;
    }
    return NULL;
}

/* --stochastic: after each evaluation (and after the policy log, as the
 * batch runner asks), the greedy joint policy judged in the real game,
 * asked with policy query steps. */
static const char *judge_policy(sim_lcm_t *s, sim_session_t *ses, const sim_eval_summary_t *es)
{
    char why[200];
    if (sim_verdict_evaluate(&s->verdict, es->after_trial, sim_session_policy, ses, why, sizeof why) != 0) {
        if (ses->query_status != SIM_SESSION_FINISHED && ses->abort_reason) { return ses->abort_reason; }
        snprintf(s->verdict_failure, sizeof s->verdict_failure, "the stochastic verdict failed: %s", why);
        return s->verdict_failure;
    }
    sim_summary_set_stochastic(&s->summary, &s->verdict);
    return NULL;
}

/* The session's after_eval: the policy log, then the stochastic verdict. */
static const char *after_eval(void *ctx, sim_session_t *ses, const sim_eval_summary_t *es)
{
    sim_lcm_t *s = ctx;
    if (s->policy_log) {
        const char *why = log_policy(ctx, ses, es);
        if (why) { return why; }
    }
    return s->stochastic ? judge_policy(s, ses, es) : NULL;
}

static void publish_run(sim_lcm_t *s, int8_t status, const char *message, const sim_run_params_t *rp,
                        const sim_world_params_t *wp, double wall)
{
    apq_run_t m;
    memset(&m, 0, sizeof m);
    const sim_link_t *l = &s->ses.link;
    m.run_id = l->params.run_id;
    m.status = status;
    m.message = (char *)message;
    m.map_name = map.name;
    m.map_hash = (int32_t)map.hash;
    m.num_robots = (int8_t)s->num_robots;
    m.width = map.width;
    m.height = map.height;
    m.seed = (int64_t)rp->seed;
    m.trials_requested = (int32_t)rp->trials;
    m.eval_every = (int32_t)rp->eval_every;
    m.step_cap = (int32_t)rp->step_cap;
    m.stop_when_converged = (int32_t)rp->stop_when_converged;
    m.success_prob = wp->success_prob;
    m.footprint = wp->footprint;
    m.reward_step_q16 = world.reward_step_q16;
    m.reward_collision_q16 = world.reward_collision_q16;
    m.reward_mistime_q16 = wp->mistime_enabled ? world.reward_mistime_q16 : 0;
    m.trials_done = (int32_t)run.trials_done;
    m.steps_total = (int64_t)run.steps_total;
    m.states_explored = (int32_t)run.states_explored;
    m.states_total = (int64_t)sim_run_states_total(&world);
    m.converged_trial = run.converged_trial;
    m.resends = l->resends;
    m.dropped_undecodable = l->dropped_undecodable;
    m.dropped_foreign = l->dropped_foreign;
    m.dropped_stale = l->dropped_stale + l->dropped_bad_action;
    m.wall_seconds = wall;
    for (int r = 0; r < s->num_robots; r++) {
        m.longest_wait_s[r] = (double)l->longest_wait_us[r] / 1e6;
        /* the Q stores as the robots reported them (none yet when the run starts) */
        const apq_robot_report_t *rep = s->have_report[r] ? &s->report[r] : NULL;
        m.store[r] = rep ? rep->store : APQ_RUN_T_STORE_UNKNOWN;
        m.store_capacity[r] = rep ? rep->store_capacity : 0;
        m.store_used[r] = rep ? rep->store_used : 0;
        m.skipped_updates[r] = rep ? rep->skipped_updates : 0;
    }
    const apq_sig_rx_t *rx = &s->sig.rx;
    m.sig_keyed = (int8_t)s->sig.keyed;
    m.sig_insecure = (int8_t)s->sig.insecure;
    m.sig_accepted = (int32_t)rx->accepted;
    m.sig_unsigned = (int32_t)rx->dropped[APQ_SIG_UNSIGNED];
    m.sig_bad_mac = (int32_t)rx->dropped[APQ_SIG_BAD_MAC];
    m.sig_unknown_sender = (int32_t)rx->dropped[APQ_SIG_UNKNOWN_SENDER];
    m.sig_replayed = (int32_t)rx->dropped[APQ_SIG_REPLAYED];
    RECORD(s, apq_run_t, s->ch_run, &m);
}

/* The run's record of summary.json (sim_summary.c, the batch runner's too),
 * completed with what the robots reported, on <prefix>SUMMARY. */
static void publish_summary(sim_lcm_t *s, const char *status, const char *message, double wall)
{
    sim_summary_t *sum = &s->summary;
    const sim_link_t *l = &s->ses.link;
    sim_summary_take_run(sum, &run);
    snprintf(sum->status, sizeof sum->status, "%s", status);
    if (message && message[0]) { sim_summary_note(sum, message); }
    sum->wall_seconds = wall;
    sum->have_sim_drops = 1;
    sum->sim_drops = (sim_summary_sim_drops_t){.resends = l->resends, .dropped_undecodable = l->dropped_undecodable,
                                               .dropped_foreign = l->dropped_foreign,
                                               .dropped_stale = l->dropped_stale + l->dropped_bad_action};
    const apq_sig_rx_t *rx = &s->sig.rx;
    sum->have_signing = 1;
    sum->sig_keyed = (uint8_t)s->sig.keyed;
    sum->sig_insecure = (uint8_t)s->sig.insecure;
    sum->sig_sim = (sim_summary_sig_counts_t){.accepted = rx->accepted, .unsigned_ = rx->dropped[APQ_SIG_UNSIGNED],
                                              .bad_mac = rx->dropped[APQ_SIG_BAD_MAC],
                                              .unknown_sender = rx->dropped[APQ_SIG_UNKNOWN_SENDER],
                                              .replayed = rx->dropped[APQ_SIG_REPLAYED]};
    int init_code = -1, inits_differ = 0;
    for (int r = 0; r < s->num_robots; r++) {
        sum->sim_drops.longest_wait_s[r] = (double)l->longest_wait_us[r] / 1e6;
        if (!s->have_report[r]) {
            char note[40];
            snprintf(note, sizeof note, "no report from robot %d", r);
            sim_summary_note(sum, note);
            continue;
        }
        const apq_robot_report_t *rep = &s->report[r];
        sum->have_checksum[r] = 1;
        sum->q_checksum[r] = (uint32_t)rep->q_checksum;
        sum->have_robot_drops[r] = 1;
        sum->robot_drops[r] = (sim_summary_robot_drops_t){.duplicates = rep->duplicates,
                                                          .dropped_undecodable = rep->dropped_undecodable,
                                                          .dropped_foreign = rep->dropped_foreign,
                                                          .dropped_stale = rep->dropped_stale};
        sum->have_robot_sig[r] = 1;
        sum->robot_sig_keyed[r] = (uint8_t)(rep->sig_keyed != 0);
        sum->robot_sig_insecure[r] = (uint8_t)(rep->sig_insecure != 0);
        sum->robot_sig[r] = (sim_summary_sig_counts_t){.accepted = rep->sig_accepted, .unsigned_ = rep->sig_unsigned,
                                                       .bad_mac = rep->sig_bad_mac,
                                                       .unknown_sender = rep->sig_unknown_sender,
                                                       .replayed = rep->sig_replayed};
        if (rep->store == APQ_ROBOT_REPORT_T_STORE_DENSE || rep->store == APQ_ROBOT_REPORT_T_STORE_SPARSE ||
            rep->store == APQ_ROBOT_REPORT_T_STORE_VALUES) {
            sim_summary_store_t *st = &sum->store[r];
            sum->have_store[r] = 1;
            snprintf(st->kind, sizeof st->kind, "%s",
                     rep->store == APQ_ROBOT_REPORT_T_STORE_SPARSE   ? "sparse"
                     : rep->store == APQ_ROBOT_REPORT_T_STORE_VALUES ? "values"
                                                                     : "dense");
            st->capacity = (uint32_t)rep->store_capacity;
            st->used = (uint32_t)rep->store_used;
            st->skipped_updates = (uint64_t)rep->skipped_updates;
            st->agent_bytes = (uint64_t)rep->agent_bytes;
            st->value_capacity = (uint32_t)rep->value_capacity;
            st->values_used = (uint32_t)rep->values_used;
        }
        if (init_code >= 0 && init_code != rep->init) { inits_differ = 1; }
        if (init_code < 0) {
            init_code = rep->init;
            /* The learning parameters as the (first reporting) robot runs them. */
            sim_summary_params_t *p = &sum->params;
            p->have_learning = 1;
            p->alpha0 = rep->alpha0_q16 / 65536.0;
            p->alpha_decay = (uint32_t)rep->alpha_decay_trials;
            p->epsilon0 = rep->epsilon0_q16 / 65536.0;
            p->epsilon_decay = (uint32_t)rep->epsilon_decay_trials;
            p->sample = (uint32_t)rep->sample_len;
            p->history_len = (uint32_t)rep->history_len;
            p->gamma = rep->gamma_q16 / 65536.0;
        }
    }
    if (inits_differ) {
        sim_summary_note(sum, "the robots report different initialisations");
    } else if (init_code == APQ_ROBOT_REPORT_T_INIT_INFORMED || init_code == APQ_ROBOT_REPORT_T_INIT_UNINFORMED) {
        snprintf(sum->init, sizeof sum->init, "%s",
                 init_code == APQ_ROBOT_REPORT_T_INIT_INFORMED ? "informed" : "uninformed");
    }
    static char text[SIM_SUMMARY_TEXT_MAX];
    if (sim_summary_format(sum, text, sizeof text) < 0) {
        fprintf(stderr, "sim: error: the run's summary record does not fit %zu bytes; not published\n", sizeof text);
        return;
    }
    apq_summary_t m = {.run_id = l->params.run_id, .json = text};
    RECORD(s, apq_summary_t, s->ch_summary, &m);
}

/* The live view's snapshot (lcmtypes/apq_sample_t.lcm), on the session's timer. */
static void publish_sample(void *ctx, double now)
{
    sim_lcm_t *s = ctx;
    const apq_obs_t *obs = sim_run_observation(&run);
    double dt = now - s->sample_t;
    apq_sample_t m = {.run_id = s->ses.link.params.run_id, .sample_seq = ++s->sample_seq, .map_hash = (int32_t)map.hash,
                      .trial = (int32_t)obs->trial, .trials_requested = (int32_t)run.params.trials,
                      .mode = (int8_t)obs->mode, .trial_step = (int32_t)run.steps_in_trial,
                      .steps_total = (int64_t)run.steps_total, .states_explored = (int32_t)run.states_explored,
                      .steps_per_s = dt > 0 ? (double)(run.steps_total - s->sample_steps) / dt : 0.0,
                      .elapsed_s = now, .resends = s->ses.link.resends, .num_robots = (int8_t)s->num_robots};
    for (int i = 0; i < s->num_robots; i++) { m.pos[i] = (int16_t)obs->pos[i]; }
    s->sample_t = now;
    s->sample_steps = run.steps_total;
    RECORD(s, apq_sample_t, s->ch_sample, &m);
}

/* The session's check after each step: a failed records log ends the run. */
static const char *records_failed(void *ctx)
{
    sim_lcm_t *s = ctx;
    if (!s->log_errno) { return NULL; }
    snprintf(s->records_failure, sizeof s->records_failure, "cannot write the records log %s: %s; run aborted",
             s->log_path, strerror(s->log_errno));
    return s->records_failure;
}

/* End the records log: fsync, close. 0, or -1 after a message. */
static int close_records_log(sim_lcm_t *s)
{
    if (!s->log) { return 0; }
    int rc = 0;
    if (!s->log_errno && (fflush(s->log->f) != 0 || fsync(fileno(s->log->f)) != 0)) { s->log_errno = errno; }
    if (s->log_errno) {
        fprintf(stderr, "sim: error: cannot write the records log %s: %s\n", s->log_path, strerror(s->log_errno));
        rc = -1;
    }
    lcm_eventlog_destroy(s->log);
    s->log = NULL;
    return rc;
}

/* The map, the world and its joint optimum (the run's). 0, or the exit code after a message. */
static int load_world(const char *prog, const sim_opts_t *o)
{
    if (sim_map_load_or_report(prog, o->map_path, &map) != SIM_MAP_OK) { return 2; }
    if (o->policy_log && map.num_robots != 2) {
        fprintf(stderr, "%s: --policy-log: the policy log lists two-robot joint states; %s has %d robots\n", prog,
                o->map_path, map.num_robots);
        return 2;
    }
    char why[200];
    if (sim_world_init(&world, &map, &o->wp, why, sizeof why) != 0 ||
        sim_run_check_params(&o->rp, why, sizeof why) != 0) {
        fprintf(stderr, "%s: %s\n", prog, why);
        return 2;
    }
    return sim_joint_solve_required(prog, o->map_path, &world, &joint) != 0 ? 2 : 0;
}

/* The buses, the records log and the channels. 0, or the exit code after a message. */
static int open_lcm(const char *prog, const sim_opts_t *o, sim_lcm_t *s, proc_buses_t *buses)
{
    char why[200];
    if (proc_buses_derive(o->url, o->bus_url, buses, why, sizeof why) != 0) {
        fprintf(stderr, "%s: %s\n", prog, why);
        return 2;
    }
    if (o->records_log) {
        s->log_path = o->records_log;
        s->log = lcm_eventlog_create(o->records_log, "w");
        if (!s->log) {
            fprintf(stderr, "%s: cannot create the records log %s: %s\n", prog, o->records_log, strerror(errno));
            return 2;
        }
        /* A buffer larger than any record: each record reaches the kernel
         * whole, in the one write(2) of its fflush, never torn by a kill. */
        setvbuf(s->log->f, NULL, _IOFBF, 2 * (SIM_SUMMARY_TEXT_MAX + 1024));
    }
    if (proc_buses_open(buses, (1u << PROC_NUM_BUSES) - 1, s->lcm, prog) != 0) {
        close_records_log(s);
        return 2; /* a bad URL, as a bad option */
    }
    snprintf(s->ch_step, sizeof s->ch_step, "%sSTEP", o->prefix);
    snprintf(s->ch_action, sizeof s->ch_action, "%sACTION", o->prefix);
    snprintf(s->ch_trial, sizeof s->ch_trial, "%sTRIAL", o->prefix);
    snprintf(s->ch_eval, sizeof s->ch_eval, "%sEVAL", o->prefix);
    snprintf(s->ch_robot, sizeof s->ch_robot, "%sROBOT", o->prefix);
    snprintf(s->ch_run, sizeof s->ch_run, "%sRUN", o->prefix);
    snprintf(s->ch_summary, sizeof s->ch_summary, "%sSUMMARY", o->prefix);
    snprintf(s->ch_sample, sizeof s->ch_sample, "%sSAMPLE", o->prefix);
    return 0;
}

/* The run's end: its last records, the closing line, the exit code. */
static int finish(sim_lcm_t *s, sim_session_status_t status, const sim_opts_t *o)
{
    const sim_link_t *l = &s->ses.link;
    const double wall = s->ses.wall_s;
    if (status != SIM_SESSION_FINISHED) {
        const char *why = s->ses.abort_reason;
        publish_summary(s, "aborted", why, wall);
        publish_run(s, APQ_RUN_T_STATUS_ABORTED, why, &o->rp, &o->wp, wall);
        fprintf(stderr, "sim: error: %s\n", why);
        close_records_log(s);
        sim_summary_free(&s->summary);
        if (s->stochastic) { sim_verdict_free(&s->verdict); }
        proc_buses_close(s->lcm);
        return status == SIM_SESSION_REFUSED ? 2 : status == SIM_SESSION_STOPPED ? 4 : 3;
    }
    publish_summary(s, "finished", "", wall);
    publish_run(s, APQ_RUN_T_STATUS_FINISHED, "", &o->rp, &o->wp, wall);
    int log_rc = close_records_log(s);
    if (s->policy_log && fclose(s->policy_log) != 0) {
        fprintf(stderr, "sim: cannot write the policy log %s: %s\n", s->policy_log_path, strerror(errno));
        log_rc = 1;
    }
    if (s->ses.query_steps > 0) {
        fprintf(stderr, "sim: %" PRId64 " policy query steps (%" PRId64 " re-sent), not counted in the run's steps\n",
                s->ses.query_steps, s->ses.query_resends);
    }
    /* One number per robot, in robot order: "0.001 s / 0.002 s", "0a1b2c3d 4e5f6a7b". */
    char waits[APQ_MAX_ROBOTS * 24] = "", sums[APQ_MAX_ROBOTS * 12] = "";
    for (int r = 0, nw = 0, ns = 0; r < s->num_robots; r++) {
        nw += snprintf(waits + nw, sizeof waits - (size_t)nw, "%s%.3f s", r ? " / " : "",
                       (double)l->longest_wait_us[r] / 1e6);
        ns += snprintf(sums + ns, sizeof sums - (size_t)ns, "%s%08x", r ? " " : "", (unsigned)s->report[r].q_checksum);
    }
    fprintf(stderr, "sim: done: %u trials, %" PRIu64 " steps in %.1f s (%.0f steps/s), %" PRIu64 "/%" PRIu64
                    " states explored, converged at trial %d, %" PRId64 " re-sends (longest wait %s); "
                    "Q checksums %s; %" PRId64 " lockstep rounds (%.0f rounds/s)\n",
            run.trials_done, run.steps_total, wall, (double)run.steps_total / wall, (uint64_t)run.states_explored,
            (uint64_t)sim_run_states_total(&world), run.converged_trial, l->resends, waits, sums, l->seq,
            (double)l->seq / wall);
    char timer[600];
    sim_session_timer_text(&s->ses, timer, sizeof timer);
    fprintf(stderr, "sim: %s\n", timer);
    const apq_sig_rx_t *rx = &s->sig.rx;
    if (s->sig.keyed) {
        fprintf(stderr, "sim: signed messages%s: %" PRIu32 " accepted; dropped %" PRIu32 " unsigned, %" PRIu32
                        " bad MAC, %" PRIu32 " unknown sender, %" PRIu32 " replayed\n",
                s->sig.insecure ? " (--insecure: unsigned ones taken)" : "", rx->accepted,
                rx->dropped[APQ_SIG_UNSIGNED], rx->dropped[APQ_SIG_BAD_MAC], rx->dropped[APQ_SIG_UNKNOWN_SENDER],
                rx->dropped[APQ_SIG_REPLAYED]);
    } else {
        fprintf(stderr, "sim: an unsigned run (--insecure, no --key-file): nothing signed or checked\n");
    }
    sim_summary_free(&s->summary);
    if (s->stochastic) { sim_verdict_free(&s->verdict); }
    proc_buses_close(s->lcm);
    return log_rc == 0 ? 0 : 1;
}

int main(int argc, char **argv)
{
    const char *prog = argv[0];
    sim_opts_t o;
    int rc = parse_options(argc, argv, &o);
    if (rc >= 0) { return rc; }
    if ((rc = load_world(prog, &o)) != 0) { return rc; }

    static sim_lcm_t s;
    if (o.policy_log) {
        s.policy_log_path = o.policy_log;
        if (!(s.policy_log = fopen(o.policy_log, "w"))) {
            fprintf(stderr, "%s: --policy-log %s: cannot create: %s\n", prog, o.policy_log, strerror(errno));
            return 2;
        }
    }
    /* The stochastic verdict's V*, before any robot is waited for, at the
     * world's discount: the one the robots' ROM was built for (they refuse
     * any other). */
    if (o.stochastic) {
        char why[200];
        if (sim_verdict_init(&s.verdict, &world, o.gamma_q16 / 65536.0, &o.verdict, why, sizeof why) != 0) {
            fprintf(stderr, "%s: --stochastic: %s\n", prog, why);
            return 2;
        }
        s.stochastic = 1;
    }
    s.sig = o.sig;
    memset(&o.sig, 0, sizeof o.sig);
    proc_sig_start(&s.sig, APQ_SIG_SENDER_SIM);
    proc_fault_init(&s.fault_tx, o.drop_rate, o.dup_rate, o.fault_seed * 4 + 100);
    proc_fault_init(&s.fault_rx, o.drop_rate, o.dup_rate, o.fault_seed * 4 + 101);
    proc_buses_t buses;
    if ((rc = open_lcm(prog, &o, &s, &buses)) != 0) { return rc; }
    if (sim_summary_init(&s.summary, o.rp.trials) != 0) { fprintf(stderr, "%s: out of memory\n", prog); return 1; }
    snprintf(s.summary.runner, sizeof s.summary.runner, "lcm");
    s.summary.have_run_id = 1;
    s.summary.run_id = o.run_id;
    sim_summary_set_world(&s.summary, &world, &joint, &o.rp);
    if (s.stochastic) { sim_summary_set_stochastic(&s.summary, &s.verdict); }
    lcm_subscribe(s.lcm[PROC_BUS_ANSWER], s.ch_action, on_action, &s);
    lcm_subscribe(s.lcm[PROC_BUS_ANSWER], s.ch_robot, on_report, &s);
    proc_install_stop_signals();
    /* The re-send timer waits fractions of a millisecond in select(): without
     * the kernel's default 50 us of timer slack its wake-ups come on time. */
    prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);

    const int64_t timeout_us = llround(o.timeout * 1e6);
    const sim_rto_params_t rto_defaults = SIM_RTO_PARAMS_DEFAULT; /* their ceiling follows --timeout */
    const sim_session_params_t sp = {
        .link = {.run_id = o.run_id, .resend_us = llround(o.resend_ms * 1000.0), .timeout_us = timeout_us,
                 .startup_timeout_us = llround(o.startup_timeout * 1e6),
                 .world = {o.gamma_q16, world.success_q16, world.reward_step_q16}, .rom_mismatch = proc_rom_mismatch},
        .sample_us = o.live_hz > 0 ? llround(1e6 / o.live_hz) : 0,
        .progress_us = o.progress > 0 ? llround(o.progress * 1e6) : 0,
        .progress = stderr, .adaptive_resend = !o.resend_fixed,
        .rto = sim_rto_params_for_timeout(rto_defaults, timeout_us)};
    const sim_session_io_t io = {.ctx = &s, .now_us = now_us, .publish_step = publish_step, .wait = wait_answers,
                                 .stop_requested = stop_requested, .trial = publish_trial, .eval = publish_eval,
                                 .sample = publish_sample, .records_failed = records_failed,
                                 .after_eval = s.policy_log || s.stochastic ? after_eval : NULL};
    sim_session_init(&s.ses, &sp, &io, &run, &world, &joint, &o.rp);
    s.num_robots = s.ses.link.params.num_robots; /* the map's */
    publish_run(&s, APQ_RUN_T_STATUS_STARTED, "", &o.rp, &o.wp, 0);
    fprintf(stderr, "sim: map %s (%dx%d, %d robots, %" PRIu64 " joint states), %u trials, seed %" PRIu64 ", success %.3g; "
                    "%s on %s, %s on %s, records on %s%s%s\n",
            map.name, map.width, map.height, s.num_robots, (uint64_t)sim_run_states_total(&world), o.rp.trials, o.rp.seed,
            o.wp.success_prob, s.ch_step, buses.url[PROC_BUS_STEP], s.ch_action, buses.url[PROC_BUS_ANSWER],
            buses.url[PROC_BUS_RECORDS], s.log ? " and in " : "", s.log ? s.log_path : "");
    return finish(&s, sim_session_run(&s.ses), &o);
}
