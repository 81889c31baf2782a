/* robot_main.c - one robot as a process: the APQ core behind LCM.
 *
 * Subscribes to <prefix>STEP on the step bus, answers on <prefix>ACTION on
 * the answer bus, and on the SHUTDOWN step sends its final account on
 * <prefix>ROBOT, on the answer bus too (the buses: proc_util.h). It hears
 * the steps only: nobody's answers, not even its own. All protocol
 * decisions are in apq_link.c and persistence in robot_store.c; this file
 * moves bytes. The map is fixed at build time: this binary refuses a
 * simulator running another map. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <lcm/lcm.h>

#include "apq.h"
#include "apq_action_t.h"
#include "apq_link.h"
#include "apq_robot_report_t.h"
#include "apq_step_t.h"
#include "proc_fault.h"
#include "proc_params.h"
#include "proc_params_apq.h"
#include "proc_util.h"
#include "robot_store.h"

static apq_agent_t agent; /* the robot's whole learning state: static, fixed size */

typedef struct {
    lcm_t *lcm[PROC_NUM_BUSES]; /* the step bus (subscribed) and the answer bus (publish only) */
    apq_link_t link;
    robot_counters_t counters;
    robot_identity_t id;
    int64_t run_id;
    int informed;
    char ch_action[96], ch_robot[96];
    proc_fault_t fault_tx, fault_rx;
    const char *ckpt_path;
    char journal_path[1100];
    int journal_fd;
    double ckpt_interval, last_ckpt;
    int got_step;
    int shutdown_seen;
    double last_message;
    int fatal;
    int refused_rom; /* the world differs from the ROM: say so in a hello before leaving */
    int quiet;
} robot_t;

static void usage(FILE *f, const char *prog)
{
    fprintf(f,
            "usage: %s --id 0|1 [options]\n"
            "An Adaptive Play Q-learning robot for map '%s' (%dx%d, built in); history length p = %d.\n",
            prog, APQ_MAP_NAME, APQ_MAP_WIDTH, APQ_MAP_HEIGHT, APQ_HISTORY_LEN);
    static const proc_limit_t limits[] = {{PP_SAMPLE, 1, APQ_HISTORY_LEN}};
    proc_params_help(f, &(proc_cli_t){.scope = PROC_ROBOT, .limits = limits, .n_limits = 1});
    char g[32], p[32], r[32];
    proc_q16_text(APQ_GAMMA_Q16, g, sizeof g);
    proc_q16_text(APQ_SUCCESS_Q16, p, sizeof p);
    proc_q16_text(APQ_REWARD_STEP_Q16, r, sizeof r);
    fprintf(f,
            "Built into the ROM: gamma %s, move success probability %s, step reward %s. A simulator\n"
            "whose world has other values is refused (exit 2); lcmtypes/README.md says how they are told.\n",
            g, p, r);
}

/* The world values this robot's ROM was built for (apq_map_config.h). */
static const proc_rom_t rom_values = PROC_ROM_OF_BUILD;

static robot_state_t state_of(robot_t *r)
{
    return (robot_state_t){.agent = &agent, .link = &r->link, .counters = &r->counters};
}

static void publish_faulty(robot_t *r, const char *channel, const void *data, int len)
{
    for (int n = proc_fault_copies(&r->fault_tx); n > 0; n--) {
        lcm_publish(r->lcm[PROC_BUS_ANSWER], channel, data, (unsigned)len);
    }
}

static void send_action(robot_t *r, int64_t seq, uint8_t action)
{
    apq_action_t msg = {.run_id = r->run_id, .seq = seq, .robot_id = (int8_t)r->id.robot_id, .action = (int8_t)action,
                        .rom_gamma_q16 = rom_values.gamma_q16, .rom_success_q16 = rom_values.success_q16,
                        .rom_reward_step_q16 = rom_values.reward_step_q16};
    uint8_t buf[64];
    int len = apq_action_t_encode(buf, 0, (int)sizeof buf, &msg);
    publish_faulty(r, r->ch_action, buf, len);
}

static void send_report(robot_t *r, int64_t seq)
{
    apq_robot_report_t m;
    memset(&m, 0, sizeof m);
    m.run_id = r->run_id;
    m.seq = seq;
    m.robot_id = (int8_t)r->id.robot_id;
    m.init = r->informed ? APQ_ROBOT_REPORT_T_INIT_INFORMED : APQ_ROBOT_REPORT_T_INIT_UNINFORMED;
    m.q_checksum = apq_q_checksum(&agent);
    m.updates = (int64_t)agent.updates;
    m.steps_answered = (int64_t)r->link.answered;
    m.duplicates = (int64_t)r->link.duplicates;
    m.dropped_undecodable = (int64_t)r->counters.dropped_undecodable;
    m.dropped_foreign = (int64_t)r->counters.dropped_foreign;
    m.dropped_stale = (int64_t)(r->link.dropped_stale + r->link.dropped_invalid);
    m.alpha0_q16 = agent.params.alpha0;
    m.epsilon0_q16 = agent.params.epsilon0;
    m.gamma_q16 = APQ_GAMMA_Q16;
    m.alpha_decay_trials = (int32_t)agent.params.alpha_decay_trials;
    m.epsilon_decay_trials = (int32_t)agent.params.epsilon_decay_trials;
    m.history_len = APQ_HISTORY_LEN;
    m.sample_len = agent.params.sample_len;
    m.seed = (int64_t)r->id.seed;
    apq_store_stats_t ss;
    apq_store_stats(&agent, &ss);
    m.store = ss.kind == APQ_STORE_SPARSE ? APQ_ROBOT_REPORT_T_STORE_SPARSE : APQ_ROBOT_REPORT_T_STORE_DENSE;
    m.store_capacity = (int32_t)ss.capacity;
    m.store_used = (int32_t)ss.used;
    m.skipped_updates = (int64_t)ss.skipped_updates;
    m.agent_bytes = (int64_t)sizeof agent;
    uint8_t buf[256];
    int len = apq_robot_report_t_encode(buf, 0, (int)sizeof buf, &m);
    publish_faulty(r, r->ch_robot, buf, len);
}

static int journal_append(robot_t *r, int64_t seq, const apq_obs_t *obs)
{
    uint8_t e[STORE_JOURNAL_ENTRY];
    store_journal_encode(e, seq, obs);
    size_t off = 0;
    while (off < sizeof e) {
        ssize_t n = write(r->journal_fd, e + off, sizeof e - off);
        if (n < 0 && errno == EINTR) { continue; }
        if (n <= 0) { return -1; }
        off += (size_t)n;
    }
    return 0;
}

/* Checkpoint, then empty the journal: the checkpoint now holds it all. */
static int checkpoint(robot_t *r)
{
    if (!r->ckpt_path) { return 0; }
    char err[400];
    robot_state_t st = state_of(r);
    if (store_save(r->ckpt_path, &st, &r->id, err, sizeof err) != STORE_OK) {
        fprintf(stderr, "robot %d: checkpoint failed: %s\n", r->id.robot_id, err);
        return -1;
    }
    if (ftruncate(r->journal_fd, 0) != 0 || lseek(r->journal_fd, 0, SEEK_SET) != 0) {
        fprintf(stderr, "robot %d: cannot empty %s: %s\n", r->id.robot_id, r->journal_path, strerror(errno));
        return -1;
    }
    r->last_ckpt = proc_now();
    return 0;
}

static void on_step_message(robot_t *r, const lcm_recv_buf_t *rbuf)
{
    apq_step_t msg;
    if (apq_step_t_decode(rbuf->data, 0, (int)rbuf->data_size, &msg) < 0) {
        r->counters.dropped_undecodable++;
        return;
    }
    if (msg.run_id != r->run_id) {
        r->counters.dropped_foreign++;
        return;
    }
    if ((uint32_t)msg.map_hash != APQ_MAP_HASH) {
        fprintf(stderr, "robot %d: the simulator runs a map with hash 0x%08x, this robot was built for map '%s' "
                        "(hash 0x%08x); rebuild with the simulator's map\n",
                r->id.robot_id, (unsigned)msg.map_hash, APQ_MAP_NAME, (unsigned)APQ_MAP_HASH);
        r->fatal = 2;
        return;
    }
    /* A new step's world must be the one the ROM was built for; checked
     * before anything is learned from it (re-sends, stale and future steps
     * are the link's to drop). Before its first step a robot takes any step
     * of its run as telling the world: one that starts late may first hear
     * a simulator that is already ending the run. */
    if (msg.seq == r->link.last_seq + 1 || r->link.last_seq == 0) {
        const proc_rom_t world = {msg.gamma_q16, msg.success_q16, msg.reward_step_q16};
        char why[600];
        if (proc_rom_mismatch(&rom_values, &world, why, sizeof why)) {
            fprintf(stderr, "robot %d: refusing the simulator's world: %s\n", r->id.robot_id, why);
            r->fatal = 2;
            r->refused_rom = 1;
            return;
        }
    }
    r->got_step = 1;
    r->last_message = proc_now();
    apq_obs_t obs = {.trial = (uint32_t)msg.trial, .mode = (uint8_t)msg.mode, .flags = (uint8_t)msg.flags};
    for (int i = 0; i < APQ_NUM_ROBOTS; i++) {
        obs.pos[i] = (uint16_t)msg.pos[i];
        obs.last_action[i] = (uint8_t)msg.last_action[i];
        obs.reward[i] = msg.reward_q16[i];
    }
    /* A new step goes to the journal before it changes anything. */
    if (r->ckpt_path && msg.seq == r->link.last_seq + 1 && journal_append(r, msg.seq, &obs) != 0) {
        fprintf(stderr, "robot %d: cannot write %s: %s\n", r->id.robot_id, r->journal_path, strerror(errno));
        r->fatal = 1;
        return;
    }
    uint8_t action;
    if (apq_link_on_step(&r->link, &agent, msg.seq, &obs, &action) != APQ_LINK_ANSWER) { return; }
    if (obs.flags & APQ_FLAG_SHUTDOWN) {
        r->shutdown_seen = 1;
        send_report(r, msg.seq);
    } else {
        send_action(r, msg.seq, action);
    }
}

static void on_step(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    robot_t *r = user;
    for (int n = proc_fault_copies(&r->fault_rx); n > 0 && !r->fatal; n--) { on_step_message(r, rbuf); }
}

/* --resume: the checkpoint, then every journaled step after it. */
static int resume(robot_t *r)
{
    char err[600];
    robot_state_t st = state_of(r);
    int rc = store_load(r->ckpt_path, &st, &r->id, err, sizeof err);
    if (rc != STORE_OK) {
        fprintf(stderr, "robot %d: refusing to resume: %s\n", r->id.robot_id, err);
        return 2;
    }
    FILE *j = fopen(r->journal_path, "rb");
    uint64_t replayed = 0;
    long good = 0;
    if (j) {
        uint8_t e[STORE_JOURNAL_ENTRY];
        int64_t seq;
        apq_obs_t obs;
        uint8_t action;
        while (fread(e, 1, sizeof e, j) == sizeof e && store_journal_decode(e, &seq, &obs)) {
            apq_link_on_step(&r->link, &agent, seq, &obs, &action);
            replayed++;
            good += (long)sizeof e;
        }
        fclose(j);
    }
    r->counters.restarts++;
    /* Said even with --quiet: a restart is an event the operator must see. */
    fprintf(stderr, "robot %d: resumed from %s at step %" PRId64 " (%" PRIu64 " journaled steps replayed)\n",
            r->id.robot_id, r->ckpt_path, r->link.last_seq, replayed);
    /* Drop a torn tail, then fold everything into a fresh checkpoint. */
    if (truncate(r->journal_path, good) != 0 && errno != ENOENT) {
        fprintf(stderr, "robot %d: cannot trim %s: %s\n", r->id.robot_id, r->journal_path, strerror(errno));
        return 1;
    }
    return 0;
}

int main(int argc, char **argv)
{
    const char *prog = argv[0];
    static robot_t r;
    static const proc_limit_t limits[] = {{PP_SAMPLE, 1, APQ_HISTORY_LEN}};
    const proc_cli_t cli = {.scope = PROC_ROBOT, .prog = prog, .usage = usage, .limits = limits, .n_limits = 1};
    proc_values_t v;
    int prc = proc_params_parse(&cli, argc, argv, &v);
    if (prc != PROC_PARSE_OK) { return prc == PROC_PARSE_HELP ? 0 : 2; }
    if (v.v[PP_RESUME].flag && !v.v[PP_CHECKPOINT].given) {
        fprintf(stderr, "%s: --resume needs --checkpoint FILE\n", prog);
        return 2;
    }
    const int64_t id = v.v[PP_ID].i64;
    const char *url = v.v[PP_LCM_URL].text, *prefix = v.v[PP_PREFIX].text;
    const double idle_timeout = v.v[PP_IDLE_TIMEOUT].real;
    r.informed = v.v[PP_INIT_ROBOT].choice == 0; /* informed|uninformed */
    r.id.seed = v.v[PP_SEED].u64;
    r.id.robot_id = (uint8_t)id;
    r.run_id = v.v[PP_RUN_ID].i64;
    r.journal_fd = -1;
    r.ckpt_path = v.v[PP_CHECKPOINT].given ? v.v[PP_CHECKPOINT].text : NULL;
    r.ckpt_interval = v.v[PP_CHECKPOINT_INTERVAL].real;
    r.quiet = v.v[PP_QUIET].flag;
    const int want_resume = v.v[PP_RESUME].flag;
    proc_params_to_agent(&v, r.informed, &r.id.params);
    if (apq_init(&agent, r.id.robot_id, &r.id.params, rng_robot_seed(r.id.seed, r.id.robot_id)) != APQ_OK) {
        fprintf(stderr, "%s: learning parameters rejected\n", prog);
        return 2;
    }
    apq_link_init(&r.link);
    const double drop_rate = v.v[PP_DROP_RATE].real, dup_rate = v.v[PP_DUP_RATE].real;
    const uint64_t fault_seed = v.v[PP_FAULT_SEED].u64;
    proc_fault_init(&r.fault_tx, drop_rate, dup_rate, fault_seed * 4 + 2 * (uint64_t)id);
    proc_fault_init(&r.fault_rx, drop_rate, dup_rate, fault_seed * 4 + 2 * (uint64_t)id + 1);

    if (r.ckpt_path) {
        snprintf(r.journal_path, sizeof r.journal_path, "%s.journal", r.ckpt_path);
        if (want_resume) {
            int rc = resume(&r);
            if (rc) { return rc; }
        }
        r.journal_fd = open(r.journal_path, O_WRONLY | O_CREAT | O_APPEND, 0644);
        if (r.journal_fd < 0) {
            fprintf(stderr, "%s: cannot open %s: %s\n", prog, r.journal_path, strerror(errno));
            return 1;
        }
        if (checkpoint(&r) != 0) { return 1; }
    }

    proc_buses_t buses;
    if (proc_params_robot_buses(&v, url, &buses, prog) != 0) { return 2; }
    if (proc_buses_open(&buses, 1u << PROC_BUS_STEP | 1u << PROC_BUS_ANSWER, r.lcm, prog) != 0) { return 1; }
    char ch_step[96];
    snprintf(ch_step, sizeof ch_step, "%sSTEP", prefix);
    snprintf(r.ch_action, sizeof r.ch_action, "%sACTION", prefix);
    snprintf(r.ch_robot, sizeof r.ch_robot, "%sROBOT", prefix);
    lcm_subscribe(r.lcm[PROC_BUS_STEP], ch_step, on_step, &r);
    proc_install_stop_signals();
    if (!r.quiet) {
        fprintf(stderr, "robot %d: map %s, %s, seed %" PRIu64 ", %zu bytes of learning state (%s store, %u states), "
                        "listening on %s %s, answering on %s\n",
                r.id.robot_id, APQ_MAP_NAME, r.informed ? "informed" : "uninformed", r.id.seed, sizeof agent,
                APQ_STORE_KIND == APQ_STORE_SPARSE ? "sparse" : "dense", (unsigned)APQ_STORE_CAPACITY, ch_step,
                buses.url[PROC_BUS_STEP], buses.url[PROC_BUS_ANSWER]);
    }

    int exit_code = 0;
    double last_hello = 0;
    r.last_message = proc_now();
    while (!proc_stop_requested && !r.fatal) {
        double now = proc_now();
        if (!r.got_step && now - last_hello >= 0.2) {
            send_action(&r, APQ_ACTION_T_SEQ_HELLO, APQ_ACTION_NONE); /* hello: "I am up" */
            last_hello = now;
        }
        int rc = lcm_handle_timeout(r.lcm[PROC_BUS_STEP], 100);
        if (rc < 0 && proc_stop_requested) { break; } /* a signal interrupted the wait */
        if (rc < 0) { fprintf(stderr, "robot %d: LCM receive failed\n", r.id.robot_id); exit_code = 1; break; }
        now = proc_now();
        if (r.ckpt_path && now - r.last_ckpt >= r.ckpt_interval && checkpoint(&r) != 0) { exit_code = 1; break; }
        /* After SHUTDOWN, keep answering re-sends until the simulator goes quiet. */
        if (r.shutdown_seen && now - r.last_message > 1.0) { break; }
        if (now - r.last_message > idle_timeout) {
            fprintf(stderr, "robot %d: no step from the simulator for %.1f s; giving up\n", r.id.robot_id,
                    idle_timeout);
            exit_code = 3;
            break;
        }
    }
    if (r.fatal) { exit_code = r.fatal; }
    if (r.refused_rom) {
        /* Hellos carry the ROM's values: the simulator learns why this robot
         * leaves, instead of waiting for it to time out. */
        for (int i = 0; i < 3; i++) {
            send_action(&r, 0, APQ_ACTION_NONE);
            lcm_handle_timeout(r.lcm[PROC_BUS_STEP], 20);
        }
    }
    if (r.ckpt_path && exit_code != 2 && checkpoint(&r) != 0 && exit_code == 0) { exit_code = 1; }
    if (!r.quiet) {
        apq_store_stats_t ss;
        apq_store_stats(&agent, &ss);
        fprintf(stderr, "robot %d: %s%" PRIu64 " steps answered, %" PRIu64 " re-sends, %" PRIu64 " updates, "
                        "Q checksum %08x, store %u/%u states, %" PRIu64 " updates skipped\n",
                r.id.robot_id, proc_stop_requested ? "stopped by a signal; " : "", r.link.answered,
                r.link.duplicates, agent.updates, (unsigned)apq_q_checksum(&agent), (unsigned)ss.used,
                (unsigned)ss.capacity, ss.skipped_updates);
    }
    proc_buses_close(r.lcm);
    if (r.journal_fd >= 0) { close(r.journal_fd); }
    return exit_code;
}
