/* robot_lcm.c - a robot's half of the LCM run (robot_lcm.h): the step
 * decoder and filter, the answers, the hellos and the final account. */
#define _POSIX_C_SOURCE 200809L
#include "robot_lcm.h"

#include <inttypes.h>
#include <stdio.h>
#include <string.h>

#include "apq_action_t.h"
#include "apq_robot_report_t.h"
#include "proc_params.h"

_Static_assert(APQ_STEP_T_MAX_ROBOTS == APQ_MAX_ROBOTS, "a step carries the observation's robots");

/* Before its first valid step, a keyed robot that hears only steps it
 * cannot verify ends with exit 2 (robot_lcm.h): the simulator is unkeyed or
 * has another key. Once a valid step came, forgeries are only counted. */
static void note_bad_step(robot_lcm_t *l, apq_sig_verdict_t v)
{
    if (!l->got_step && l->sig.rx.accepted == 0 && l->first_bad_step == 0 &&
        (v == APQ_SIG_UNSIGNED || v == APQ_SIG_BAD_MAC)) {
        l->first_bad_step = proc_now();
    }
}

/* On the robot's clock (every wait), so that it refuses even when the
 * simulator has refused it first and gone quiet. */
static void check_sig_start(robot_lcm_t *l, double now)
{
    const apq_sig_rx_t *rx = &l->sig.rx;
    if (l->got_step || rx->accepted > 0 || l->first_bad_step == 0 || l->fatal) { return; }
    const uint32_t unsigned_n = rx->dropped[APQ_SIG_UNSIGNED], bad_n = rx->dropped[APQ_SIG_BAD_MAC];
    if (unsigned_n + bad_n < ROBOT_LCM_SIG_START_N || now - l->first_bad_step < ROBOT_LCM_SIG_START_S) { return; }
    if (bad_n == 0) {
        fprintf(stderr, "%s: the simulator's steps are unsigned (%u dropped): run the simulator with --key-file "
                        "(the run's key) or start this robot with --insecure\n", l->who, (unsigned)unsigned_n);
    } else {
        fprintf(stderr, "%s: the simulator's steps fail their MAC (%u dropped%s): wrong key? give this robot the "
                        "run's key (--key-file)\n", l->who, (unsigned)bad_n,
                unsigned_n ? ", and unsigned ones" : "");
    }
    l->fatal = 2;
}

static void on_step(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    robot_lcm_t *l = user;
    int n = proc_fault_copies(&l->fault_rx);
    if (n == 0) { return; }
    apq_sig_verdict_t v;
    if (!proc_sig_accept(&l->sig, APQ_SIG_SENDER_BIT(APQ_SIG_SENDER_SIM), channel, rbuf->data,
                         (size_t)rbuf->data_size, &v)) {
        note_bad_step(l, v);
        return;
    }
    apq_step_t msg;
    if (apq_step_t_decode(rbuf->data, 0, (int)rbuf->data_size, &msg) < 0) {
        *l->dropped_undecodable += (uint64_t)n;
        return;
    }
    /* One message per robot_lcm_handle: its copies are all taken before the next. */
    l->n_pending = l->next_pending = 0;
    for (int i = 0; i < n && i < (int)(sizeof l->pending / sizeof l->pending[0]); i++) {
        l->pending[l->n_pending++] = msg;
    }
}

int robot_lcm_open(robot_lcm_t *l, const proc_buses_t *buses, const char *prefix, const char *prog)
{
    snprintf(l->ch_step, sizeof l->ch_step, "%sSTEP", prefix);
    snprintf(l->ch_action, sizeof l->ch_action, "%sACTION", prefix);
    snprintf(l->ch_robot, sizeof l->ch_robot, "%sROBOT", prefix);
    l->last_message = proc_now();
    proc_sig_start(&l->sig, l->robot_id);
    return proc_buses_open(buses, 1u << PROC_BUS_STEP | 1u << PROC_BUS_ANSWER, l->lcm, prog);
}

void robot_lcm_listen(robot_lcm_t *l)
{
    lcm_subscribe(l->lcm[PROC_BUS_STEP], l->ch_step, on_step, l);
    l->last_message = proc_now();
}

void robot_lcm_close(robot_lcm_t *l)
{
    proc_buses_close(l->lcm);
}

int robot_lcm_handle(robot_lcm_t *l, int ms)
{
    if (ms < 0) { return lcm_handle(l->lcm[PROC_BUS_STEP]) != 0 ? -1 : 0; }
    return lcm_handle_timeout(l->lcm[PROC_BUS_STEP], ms) < 0 ? -1 : 0;
}

/* 1 when the step may go to the robot; 0 dropped (counted) or fatal. */
static int accept_step(robot_lcm_t *l, const apq_step_t *msg, int64_t last_seq)
{
    if (msg->run_id != l->run_id) {
        (*l->dropped_foreign)++;
        return 0;
    }
    if ((uint32_t)msg->map_hash != l->map_hash) {
        fprintf(stderr, "%s: the simulator runs a map with hash 0x%08x, %s (hash 0x%08x); %s\n", l->who,
                (unsigned)msg->map_hash, l->built_for, (unsigned)l->map_hash, l->rebuild);
        l->fatal = 2;
        return 0;
    }
    /* A new step's robot count and world must be the ones the robot was
     * built for; checked before anything is learned from it (re-sends, stale
     * and future steps are the link's to drop, so a spoofed out-of-sequence
     * step cannot make a robot leave). Before its first step a robot takes
     * any step of its run as telling the world: one that starts late may
     * first hear a simulator that is already ending the run. The map hash
     * pins the robot count of a consistent simulator; the count is checked
     * anyway, as the learner's arrays are built for it. */
    if (msg->seq == last_seq + 1 || last_seq == 0) {
        if (msg->num_robots != l->num_robots) {
            fprintf(stderr, "%s: the simulator runs %d robots; this robot can join runs of %u (its map build's "
                            "robot count); %s\n", l->who, msg->num_robots, (unsigned)l->num_robots, l->rebuild);
            l->fatal = 2;
            return 0;
        }
        const apq_rom_values_t world = {msg->gamma_q16, msg->success_q16, msg->reward_step_q16};
        char why[600];
        if (proc_rom_mismatch(&l->rom, &world, why, sizeof why)) {
            fprintf(stderr, "%s: refusing the simulator's world: %s\n", l->who, why);
            l->fatal = 2;
            l->refused_rom = 1;
            return 0;
        }
    }
    l->got_step = 1;
    l->last_message = proc_now();
    return 1;
}

#define OOS_EVERY_S 2.0

/* The out-of-sequence steps not said yet, on one line. */
static void say_out_of_sequence(robot_lcm_t *l, double now)
{
    if (!l->oos_unsaid) { return; }
    char got[64];
    if (l->oos_lo == l->oos_hi) { snprintf(got, sizeof got, "%" PRId64, l->oos_lo); }
    else { snprintf(got, sizeof got, "%" PRId64 "..%" PRId64, l->oos_lo, l->oos_hi); }
    fprintf(stderr, "%s: dropped %" PRIu64 " step%s out of sequence (expected seq %" PRId64 ", got %s; %" PRIu64
                    " in all): is another simulator or an old run on this bus?\n",
            l->who, l->oos_unsaid, l->oos_unsaid == 1 ? "" : "s", l->oos_expected, got, l->oos_total);
    l->oos_unsaid = 0;
    l->oos_said = now;
}

/* A step apq_link_on_step will drop (neither a re-send of last_seq nor last_seq + 1): counted, said. */
static void note_out_of_sequence(robot_lcm_t *l, int64_t last_seq, int64_t seq)
{
    if ((seq == last_seq && seq > 0) || seq == last_seq + 1) { return; }
    /* One line at most every OOS_EVERY_S whatever the steps: a flood of them
     * (an old run, an attacker) must not fill stderr, whose reader may be slow. */
    if (!l->oos_unsaid) { l->oos_lo = l->oos_hi = seq; }
    l->oos_expected = last_seq + 1; /* the latest expected seq */
    if (seq < l->oos_lo) { l->oos_lo = seq; }
    if (seq > l->oos_hi) { l->oos_hi = seq; }
    l->oos_total++;
    l->oos_unsaid++;
    const double now = proc_now();
    if (l->oos_total == 1 || now - l->oos_said >= OOS_EVERY_S) { say_out_of_sequence(l, now); }
}

int robot_lcm_next_step(robot_lcm_t *l, int64_t last_seq, int64_t *seq, apq_obs_t *obs)
{
    while (!l->fatal && l->next_pending < l->n_pending) {
        const apq_step_t *msg = &l->pending[l->next_pending++];
        if (!accept_step(l, msg, last_seq)) { continue; }
        note_out_of_sequence(l, last_seq, msg->seq);
        *seq = msg->seq;
        *obs = (apq_obs_t){.trial = (uint32_t)msg->trial, .mode = (uint8_t)msg->mode, .flags = (uint8_t)msg->flags};
        for (int i = 0; i < APQ_MAX_ROBOTS; i++) { /* entries from num_robots on are 0 */
            obs->pos[i] = (uint16_t)msg->pos[i];
            obs->last_action[i] = (uint8_t)msg->last_action[i];
            obs->reward[i] = msg->reward_q16[i];
        }
        return 1;
    }
    return 0;
}

/* Sign once (a copy proc_fault makes is the same bytes: a replay), then publish. */
static void publish_faulty(robot_lcm_t *l, const char *channel, uint8_t *data, int len, size_t cap)
{
    if (len < 0) { return; }
    size_t signed_len = proc_sig_sign(&l->sig, channel, data, (size_t)len, cap);
    if (signed_len == 0) { return; }
    for (int n = proc_fault_copies(&l->fault_tx); n > 0; n--) {
        lcm_publish(l->lcm[PROC_BUS_ANSWER], channel, data, (unsigned)signed_len);
    }
}

void robot_lcm_send_action(robot_lcm_t *l, int64_t seq, uint8_t action)
{
    apq_action_t msg = {.run_id = l->run_id, .seq = seq, .robot_id = (int8_t)l->robot_id, .action = (int8_t)action,
                        .rom_gamma_q16 = l->rom.gamma_q16, .rom_success_q16 = l->rom.success_q16,
                        .rom_reward_step_q16 = l->rom.reward_step_q16};
    uint8_t buf[64 + APQ_SIG_TRAILER_BYTES];
    int len = apq_action_t_encode(buf, 0, (int)sizeof buf - APQ_SIG_TRAILER_BYTES, &msg);
    publish_faulty(l, l->ch_action, buf, len, sizeof buf);
}

void robot_lcm_hello_if_due(robot_lcm_t *l, double now)
{
    check_sig_start(l, now);
    if (!l->got_step && now - l->last_hello >= 0.2) {
        robot_lcm_send_action(l, APQ_ACTION_T_SEQ_HELLO, APQ_ACTION_NONE);
        l->last_hello = now;
    }
}

int robot_lcm_check_end(robot_lcm_t *l, double now, double idle_timeout)
{
    /* After SHUTDOWN, keep answering re-sends until the simulator goes quiet. */
    if (l->oos_unsaid && (now - l->oos_said >= OOS_EVERY_S || l->shutdown_seen)) { say_out_of_sequence(l, now); }
    if (l->shutdown_seen && now - l->last_message > 1.0) { return 0; }
    if (now - l->last_message > idle_timeout) {
        say_out_of_sequence(l, now);
        if (l->oos_total) {
            fprintf(stderr, "%s: no step from the simulator for %.1f s (before that, %" PRIu64 " dropped as out of "
                            "sequence); giving up\n", l->who, idle_timeout, l->oos_total);
        } else {
            fprintf(stderr, "%s: no step from the simulator for %.1f s; giving up\n", l->who, idle_timeout);
        }
        return 3;
    }
    return -1;
}

void robot_lcm_farewell(robot_lcm_t *l)
{
    for (int i = 0; i < 3; i++) {
        robot_lcm_send_action(l, APQ_ACTION_T_SEQ_HELLO, APQ_ACTION_NONE);
        lcm_handle_timeout(l->lcm[PROC_BUS_STEP], 20);
    }
}

void robot_lcm_send_report(robot_lcm_t *l, const robot_lcm_account_t *a)
{
    apq_robot_report_t m;
    memset(&m, 0, sizeof m);
    m.run_id = l->run_id;
    m.seq = a->seq;
    m.robot_id = (int8_t)l->robot_id;
    m.init = a->informed ? APQ_ROBOT_REPORT_T_INIT_INFORMED : APQ_ROBOT_REPORT_T_INIT_UNINFORMED;
    m.q_checksum = (int64_t)a->q_checksum;
    m.updates = (int64_t)a->updates;
    m.steps_answered = (int64_t)a->steps_answered;
    m.duplicates = (int64_t)a->duplicates;
    m.dropped_undecodable = (int64_t)*l->dropped_undecodable;
    m.dropped_foreign = (int64_t)*l->dropped_foreign;
    m.dropped_stale = (int64_t)a->dropped_stale;
    m.alpha0_q16 = a->alpha0_q16;
    m.epsilon0_q16 = a->epsilon0_q16;
    m.gamma_q16 = a->gamma_q16;
    m.alpha_decay_trials = (int32_t)a->alpha_decay_trials;
    m.epsilon_decay_trials = (int32_t)a->epsilon_decay_trials;
    m.history_len = (int16_t)a->history_len;
    m.sample_len = (int16_t)a->sample_len;
    m.seed = (int64_t)a->seed;
    m.store = a->store;
    m.store_capacity = (int32_t)a->store_capacity;
    m.store_used = (int32_t)a->store_used;
    m.skipped_updates = (int64_t)a->skipped_updates;
    m.agent_bytes = (int64_t)a->agent_bytes;
    m.value_capacity = (int32_t)a->value_capacity;
    m.values_used = (int32_t)a->values_used;
    const apq_sig_rx_t *rx = &l->sig.rx;
    m.sig_keyed = (int8_t)l->sig.keyed;
    m.sig_insecure = (int8_t)l->sig.insecure;
    const uint32_t *ser = a->serial_sig; /* a bridge's serial link (0 for a host robot) */
    m.sig_accepted = (int32_t)(rx->accepted + ser[APQ_SIG_OK]);
    m.sig_unsigned = (int32_t)(rx->dropped[APQ_SIG_UNSIGNED] + ser[APQ_SIG_UNSIGNED]);
    m.sig_bad_mac = (int32_t)(rx->dropped[APQ_SIG_BAD_MAC] + ser[APQ_SIG_BAD_MAC]);
    m.sig_unknown_sender = (int32_t)(rx->dropped[APQ_SIG_UNKNOWN_SENDER] + ser[APQ_SIG_UNKNOWN_SENDER]);
    m.sig_replayed = (int32_t)(rx->dropped[APQ_SIG_REPLAYED] + ser[APQ_SIG_REPLAYED]);
    uint8_t buf[256 + APQ_SIG_TRAILER_BYTES];
    int len = apq_robot_report_t_encode(buf, 0, (int)sizeof buf - APQ_SIG_TRAILER_BYTES, &m);
    publish_faulty(l, l->ch_robot, buf, len, sizeof buf);
    l->shutdown_seen = 1;
}
