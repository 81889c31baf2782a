/* robot_main.c - one robot as a process: the APQ core behind LCM.
 *
 * Subscribes to <prefix>STEP, answers on <prefix>ACTION, and on the
 * SHUTDOWN step sends its final account on <prefix>ROBOT. All protocol
 * decisions are in apq_link.c; this file only moves bytes. The map is fixed
 * at build time: this binary refuses a simulator running another map. */
#define _POSIX_C_SOURCE 200809L
#include <getopt.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <lcm/lcm.h>

#include "apq.h"
#include "apq_link.h"
#include "apq_action_t.h"
#include "apq_robot_report_t.h"
#include "apq_step_t.h"
#include "proc_util.h"

static apq_agent_t agent; /* the robot's whole learning state: static, fixed size */

typedef struct {
    lcm_t *lcm;
    apq_link_t link;
    int64_t run_id;
    int robot_id;
    int informed;
    uint64_t seed;
    char ch_action[96], ch_robot[96];
    int64_t dropped_undecodable, dropped_foreign;
    int got_step;
    int shutdown_seen;
    double last_message;
    int fatal;
    int quiet;
} robot_t;

static void usage(FILE *f, const char *prog)
{
    fprintf(f,
            "usage: %s --id 0|1 [options]\n"
            "An Adaptive Play Q-learning robot for map '%s' (%dx%d, built in).\n"
            "  --id N              robot index, 0 or 1 (required)\n"
            "  --init MODE         informed (equation 6 from ROM) or uninformed (zeros); default informed\n"
            "  --seed N            run seed; the robot derives its own stream from it (default 1)\n"
            "  --alpha0 A          initial learning rate in (0, 1] (default 0.5)\n"
            "  --alpha-decay D     alpha_t = alpha0 * D / (D + t), t = trials done; 0 = constant (default 2000)\n"
            "  --epsilon0 E        initial exploration probability in [0, 1] (default 0.1)\n"
            "  --epsilon-decay D   same schedule for epsilon (default 500)\n"
            "  --sample L          history sample size l, 1..%d (default 4); history length p = %d\n"
            "  --run-id N          identifier every message of the run carries (default 1)\n"
            "  --lcm-url URL       LCM provider (default %s)\n"
            "  --prefix P          channel prefix (default %s)\n"
            "  --idle-timeout S    give up after S seconds without a step (default 30)\n"
            "  --quiet             no start and end lines on stderr\n"
            "gamma %.4f and the move success probability %.4f are fixed by the ROM build.\n",
            prog, APQ_MAP_NAME, APQ_MAP_WIDTH, APQ_MAP_HEIGHT, APQ_HISTORY_LEN, APQ_HISTORY_LEN,
            PROC_DEFAULT_LCM_URL, PROC_DEFAULT_PREFIX, APQ_GAMMA_Q16 / 65536.0, APQ_SUCCESS_Q16 / 65536.0);
}

static void send_action(robot_t *r, int64_t seq, uint8_t action)
{
    apq_action_t msg = {.run_id = r->run_id, .seq = seq, .robot_id = (int8_t)r->robot_id, .action = (int8_t)action};
    apq_action_t_publish(r->lcm, r->ch_action, &msg);
}

static void send_report(robot_t *r, int64_t seq)
{
    apq_robot_report_t m;
    memset(&m, 0, sizeof m);
    m.run_id = r->run_id;
    m.seq = seq;
    m.robot_id = (int8_t)r->robot_id;
    m.init = r->informed ? APQ_ROBOT_REPORT_T_INIT_INFORMED : APQ_ROBOT_REPORT_T_INIT_UNINFORMED;
    m.q_checksum = apq_q_checksum(&agent);
    m.updates = (int64_t)agent.updates;
    m.steps_answered = (int64_t)r->link.answered;
    m.duplicates = (int64_t)r->link.duplicates;
    m.dropped_undecodable = r->dropped_undecodable;
    m.dropped_foreign = r->dropped_foreign;
    m.dropped_stale = (int64_t)(r->link.dropped_stale + r->link.dropped_invalid);
    m.alpha0_q16 = agent.params.alpha0;
    m.epsilon0_q16 = agent.params.epsilon0;
    m.gamma_q16 = APQ_GAMMA_Q16;
    m.alpha_decay_trials = (int32_t)agent.params.alpha_decay_trials;
    m.epsilon_decay_trials = (int32_t)agent.params.epsilon_decay_trials;
    m.history_len = APQ_HISTORY_LEN;
    m.sample_len = agent.params.sample_len;
    m.seed = (int64_t)r->seed;
    apq_robot_report_t_publish(r->lcm, r->ch_robot, &m);
}

static void on_step(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    robot_t *r = user;
    apq_step_t msg;
    if (apq_step_t_decode(rbuf->data, 0, (int)rbuf->data_size, &msg) < 0) {
        r->dropped_undecodable++;
        return;
    }
    if (msg.run_id != r->run_id) {
        r->dropped_foreign++;
        return;
    }
    if ((uint32_t)msg.map_hash != APQ_MAP_HASH) {
        fprintf(stderr, "robot %d: the simulator runs a map with hash 0x%08x, this robot was built for map '%s' "
                        "(hash 0x%08x); rebuild with the simulator's map\n",
                r->robot_id, (unsigned)msg.map_hash, APQ_MAP_NAME, (unsigned)APQ_MAP_HASH);
        r->fatal = 2;
        return;
    }
    r->got_step = 1;
    r->last_message = proc_now();
    apq_obs_t obs = {.trial = (uint32_t)msg.trial, .mode = (uint8_t)msg.mode, .flags = (uint8_t)msg.flags};
    for (int i = 0; i < 2; i++) {
        obs.pos[i] = (uint16_t)msg.pos[i];
        obs.last_action[i] = (uint8_t)msg.last_action[i];
        obs.reward[i] = msg.reward_q16[i];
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

int main(int argc, char **argv)
{
    const char *prog = argv[0];
    robot_t r;
    memset(&r, 0, sizeof r);
    r.robot_id = -1;
    r.informed = 1;
    r.seed = 1;
    r.run_id = 1;
    double alpha0 = 0.5, epsilon0 = 0.1, idle_timeout = 30;
    int64_t alpha_decay = 2000, epsilon_decay = 500, sample = 4, id = -1;
    const char *url = PROC_DEFAULT_LCM_URL, *prefix = PROC_DEFAULT_PREFIX;
    enum { O_ID = 1, O_INIT, O_SEED, O_ALPHA0, O_ADECAY, O_EPS0, O_EDECAY, O_SAMPLE, O_RUNID, O_URL, O_PREFIX,
           O_IDLE, O_QUIET, O_HELP };
    static const struct option opts[] = {
        {"id", 1, 0, O_ID}, {"init", 1, 0, O_INIT}, {"seed", 1, 0, O_SEED}, {"alpha0", 1, 0, O_ALPHA0},
        {"alpha-decay", 1, 0, O_ADECAY}, {"epsilon0", 1, 0, O_EPS0}, {"epsilon-decay", 1, 0, O_EDECAY},
        {"sample", 1, 0, O_SAMPLE}, {"run-id", 1, 0, O_RUNID}, {"lcm-url", 1, 0, O_URL},
        {"prefix", 1, 0, O_PREFIX}, {"idle-timeout", 1, 0, O_IDLE}, {"quiet", 0, 0, O_QUIET},
        {"help", 0, 0, O_HELP}, {0, 0, 0, 0}};
    int c, ok = 1;
    int64_t run_id = 1;
    while (ok && (c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
        switch (c) {
        case O_ID: ok = proc_parse_i64(prog, "id", optarg, 0, 1, &id); break;
        case O_INIT:
            if (strcmp(optarg, "informed") == 0) { r.informed = 1; }
            else if (strcmp(optarg, "uninformed") == 0) { r.informed = 0; }
            else { fprintf(stderr, "%s: --init expects informed or uninformed, got '%s'\n", prog, optarg); ok = 0; }
            break;
        case O_SEED: ok = proc_parse_u64(prog, "seed", optarg, &r.seed); break;
        case O_ALPHA0: ok = proc_parse_double(prog, "alpha0", optarg, 1.0 / 65536, 1.0, &alpha0); break;
        case O_ADECAY: ok = proc_parse_i64(prog, "alpha-decay", optarg, 0, 1000000000, &alpha_decay); break;
        case O_EPS0: ok = proc_parse_double(prog, "epsilon0", optarg, 0.0, 1.0, &epsilon0); break;
        case O_EDECAY: ok = proc_parse_i64(prog, "epsilon-decay", optarg, 0, 1000000000, &epsilon_decay); break;
        case O_SAMPLE: ok = proc_parse_i64(prog, "sample", optarg, 1, APQ_HISTORY_LEN, &sample); break;
        case O_RUNID: ok = proc_parse_i64(prog, "run-id", optarg, 1, INT64_MAX, &run_id); break;
        case O_URL: url = optarg; break;
        case O_PREFIX: prefix = optarg; break;
        case O_IDLE: ok = proc_parse_double(prog, "idle-timeout", optarg, 0.1, 86400, &idle_timeout); break;
        case O_QUIET: r.quiet = 1; break;
        case O_HELP: case 'h': usage(stdout, prog); return 0;
        default: ok = 0; break;
        }
    }
    if (!ok) { fprintf(stderr, "Try '%s --help'.\n", prog); return 2; }
    if (optind != argc) { fprintf(stderr, "%s: unexpected argument '%s'\n", prog, argv[optind]); return 2; }
    if (id < 0) { fprintf(stderr, "%s: --id 0|1 is required\n", prog); return 2; }
    if (strlen(prefix) > 60) { fprintf(stderr, "%s: --prefix is longer than 60 characters\n", prog); return 2; }
    r.robot_id = (int)id;
    r.run_id = run_id;

    apq_params_t params = {
        .alpha0 = (q16_16_t)lround(alpha0 * 65536.0),
        .alpha_decay_trials = (uint32_t)alpha_decay,
        .epsilon0 = (q16_16_t)lround(epsilon0 * 65536.0),
        .epsilon_decay_trials = (uint32_t)epsilon_decay,
        .sample_len = (uint8_t)sample,
        .informed = (uint8_t)r.informed,
    };
    if (apq_init(&agent, (uint8_t)r.robot_id, &params, rng_robot_seed(r.seed, (unsigned)r.robot_id)) != APQ_OK) {
        fprintf(stderr, "%s: learning parameters rejected\n", prog);
        return 2;
    }
    apq_link_init(&r.link);

    r.lcm = lcm_create(url);
    if (!r.lcm) { fprintf(stderr, "%s: cannot open LCM provider '%s'\n", prog, url); return 1; }
    char ch_step[96];
    snprintf(ch_step, sizeof ch_step, "%sSTEP", prefix);
    snprintf(r.ch_action, sizeof r.ch_action, "%sACTION", prefix);
    snprintf(r.ch_robot, sizeof r.ch_robot, "%sROBOT", prefix);
    lcm_subscribe(r.lcm, ch_step, on_step, &r);
    proc_install_stop_signals();
    if (!r.quiet) {
        fprintf(stderr, "robot %d: map %s, %s, seed %" PRIu64 ", %zu bytes of learning state, listening on %s\n",
                r.robot_id, APQ_MAP_NAME, r.informed ? "informed" : "uninformed", r.seed, sizeof agent, ch_step);
    }

    int exit_code = 0;
    double started = proc_now(), last_hello = 0;
    r.last_message = started;
    while (!proc_stop_requested && !r.fatal) {
        double now = proc_now();
        if (!r.got_step && now - last_hello >= 0.2) {
            send_action(&r, 0, APQ_ACTION_NONE); /* hello: "I am up" */
            last_hello = now;
        }
        int rc = lcm_handle_timeout(r.lcm, 100);
        if (rc < 0) { fprintf(stderr, "robot %d: LCM receive failed\n", r.robot_id); exit_code = 1; break; }
        now = proc_now();
        /* After SHUTDOWN, keep answering re-sends until the simulator goes quiet. */
        if (r.shutdown_seen && now - r.last_message > 1.0) { break; }
        if (now - r.last_message > idle_timeout) {
            fprintf(stderr, "robot %d: no step from the simulator for %.1f s; giving up\n", r.robot_id, idle_timeout);
            exit_code = 3;
            break;
        }
    }
    if (r.fatal) { exit_code = r.fatal; }
    if (!r.quiet) {
        fprintf(stderr, "robot %d: %" PRIu64 " steps answered, %" PRIu64 " re-sends, %" PRIu64 " updates, "
                        "Q checksum %08x\n",
                r.robot_id, r.link.answered, r.link.duplicates, agent.updates, (unsigned)apq_q_checksum(&agent));
    }
    lcm_destroy(r.lcm);
    return exit_code;
}
