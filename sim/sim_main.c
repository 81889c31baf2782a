/* sim_main.c - the grid simulator as a process: the world core behind LCM.
 *
 * Lockstep: publish step seq on <prefix>STEP, wait until both robots have
 * answered seq on <prefix>ACTION, re-sending every --resend-ms; advance the
 * run; publish trial and evaluation records. A robot silent for --timeout
 * seconds ends the run (exit 3) with an ABORTED record on <prefix>RUN, so the
 * log stays complete and readable. */
#define _POSIX_C_SOURCE 200809L
#include <getopt.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <lcm/lcm.h>

#include "apq_action_t.h"
#include "apq_eval_t.h"
#include "apq_robot_report_t.h"
#include "apq_run_t.h"
#include "apq_step_t.h"
#include "apq_trial_t.h"
#include "proc_fault.h"
#include "proc_util.h"
#include "sim_run.h"

static sim_map_t map;
static sim_world_t world;
static sim_run_t run;

typedef struct {
    lcm_t *lcm;
    int64_t run_id;
    int64_t seq;                 /* step being answered */
    int answered[2];
    uint8_t action[2];
    int reported[2];
    apq_robot_report_t report[2];
    int64_t resends, dropped_undecodable, dropped_foreign, dropped_stale, dropped_bad_action;
    double last_heard[2];
    double longest_wait[2];      /* longest a robot kept a step waiting, seconds */
    proc_fault_t fault_tx, fault_rx;
    char ch_step[96], ch_action[96], ch_trial[96], ch_eval[96], ch_robot[96], ch_run[96];
} sim_link_t;

static void usage(FILE *f, const char *prog)
{
    fprintf(f,
            "usage: %s --map FILE [options]\n"
            "The two-robot grid world simulator; robots talk to it over LCM.\n"
            "  --map FILE               map file (see maps/)\n"
            "  --trials N               learning trials (default 20000)\n"
            "  --seed N                 seed of the world's random stream (default 1)\n"
            "  --success P              probability that a move succeeds, (0, 1] (default 0.9)\n"
            "  --footprint F            robot footprint side in cells, (0, 1) (default 0.4)\n"
            "  --reward-step R          reward off the goal (default -0.04)\n"
            "  --reward-collision R     reward of a collision (default -0.1)\n"
            "  --mistime R              enable the mistiming penalty R (the paper: -0.15)\n"
            "  --step-cap N             steps before a learning trial fails (default 2000)\n"
            "  --eval-every K           learning trials between greedy evaluations (default 50)\n"
            "  --stop-when-converged N  stop after N solved evaluations in a row (default 0: never)\n"
            "  --run-id N               identifier every message carries (default 1)\n"
            "  --lcm-url URL            LCM provider (default %s)\n"
            "  --prefix P               channel prefix (default %s)\n"
            "  --resend-ms MS           re-send an unanswered step after MS ms (default 5)\n"
            "  --timeout S              a robot silent this long ends the run (default 5)\n"
            "  --startup-timeout S      how long to wait for the robots' first answer (default 30)\n"
            "  --progress S             progress line every S seconds, 0 for none (default 2)\n"
            "  --drop-rate P            drop each protocol message sent or received with probability P\n"
            "  --dup-rate P             deliver each protocol message twice with probability P\n"
            "  --fault-seed N           seed of the fault stream (default 1)\n"
            "SIGINT or SIGTERM ends the run cleanly: an ABORTED record, robots told to stop, exit 4.\n",
            prog, PROC_DEFAULT_LCM_URL, PROC_DEFAULT_PREFIX);
}

static void action_message(sim_link_t *s, const lcm_recv_buf_t *rbuf)
{
    apq_action_t msg;
    if (apq_action_t_decode(rbuf->data, 0, (int)rbuf->data_size, &msg) < 0) { s->dropped_undecodable++; return; }
    if (msg.run_id != s->run_id || msg.robot_id < 0 || msg.robot_id > 1) { s->dropped_foreign++; return; }
    if (msg.seq == 0) { return; } /* hello */
    if (msg.seq != s->seq) { s->dropped_stale++; return; }
    if (msg.action < 0 || msg.action > APQ_ACTION_NONE) { s->dropped_bad_action++; return; }
    s->last_heard[msg.robot_id] = proc_now();
    if (!s->answered[msg.robot_id]) {
        s->answered[msg.robot_id] = 1;
        s->action[msg.robot_id] = (uint8_t)msg.action;
    }
}

static void on_action(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    sim_link_t *s = user;
    for (int n = proc_fault_copies(&s->fault_rx); n > 0; n--) { action_message(s, rbuf); }
}

static void report_message(sim_link_t *s, const lcm_recv_buf_t *rbuf)
{
    apq_robot_report_t msg;
    if (apq_robot_report_t_decode(rbuf->data, 0, (int)rbuf->data_size, &msg) < 0) { s->dropped_undecodable++; return; }
    if (msg.run_id != s->run_id || msg.robot_id < 0 || msg.robot_id > 1) { s->dropped_foreign++; return; }
    if (msg.seq != s->seq) { s->dropped_stale++; return; }
    s->last_heard[msg.robot_id] = proc_now();
    s->reported[msg.robot_id] = 1;
    s->report[msg.robot_id] = msg;
}

static void on_report(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    sim_link_t *s = user;
    for (int n = proc_fault_copies(&s->fault_rx); n > 0; n--) { report_message(s, rbuf); }
}

static void publish_step(sim_link_t *s, const apq_obs_t *obs)
{
    apq_step_t m = {.run_id = s->run_id, .seq = s->seq, .map_hash = (int32_t)map.hash, .trial = (int32_t)obs->trial,
                    .mode = (int8_t)obs->mode, .flags = (int8_t)obs->flags};
    for (int i = 0; i < 2; i++) {
        m.pos[i] = (int16_t)obs->pos[i];
        m.last_action[i] = (int8_t)obs->last_action[i];
        m.reward_q16[i] = obs->reward[i];
    }
    uint8_t buf[128];
    int len = apq_step_t_encode(buf, 0, (int)sizeof buf, &m);
    for (int n = proc_fault_copies(&s->fault_tx); n > 0; n--) { lcm_publish(s->lcm, s->ch_step, buf, (unsigned)len); }
}

static void publish_run(sim_link_t *s, int8_t status, const char *message, const sim_run_params_t *rp,
                        const sim_world_params_t *wp, double wall)
{
    apq_run_t m;
    memset(&m, 0, sizeof m);
    m.run_id = s->run_id;
    m.status = status;
    m.message = (char *)message;
    m.map_name = map.name;
    m.map_hash = (int32_t)map.hash;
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
    m.states_total = (int32_t)sim_run_states_total(&world);
    m.converged_trial = run.converged_trial;
    m.resends = s->resends;
    m.dropped_undecodable = s->dropped_undecodable;
    m.dropped_foreign = s->dropped_foreign;
    m.dropped_stale = s->dropped_stale + s->dropped_bad_action;
    m.wall_seconds = wall;
    m.longest_wait_s[0] = s->longest_wait[0];
    m.longest_wait_s[1] = s->longest_wait[1];
    apq_run_t_publish(s->lcm, s->ch_run, &m);
}

int main(int argc, char **argv)
{
    const char *prog = argv[0];
    const char *map_path = NULL, *url = PROC_DEFAULT_LCM_URL, *prefix = PROC_DEFAULT_PREFIX;
    sim_world_params_t wp;
    sim_world_default_params(&wp);
    sim_run_params_t rp = {.trials = 20000, .step_cap = 2000, .eval_every = 50, .stop_when_converged = 0, .seed = 1};
    int64_t trials = rp.trials, step_cap = rp.step_cap, eval_every = rp.eval_every, stop_conv = 0, run_id = 1;
    double resend_ms = 5, timeout = 5, startup_timeout = 30, progress = 2, drop_rate = 0, dup_rate = 0;
    uint64_t fault_seed = 1;
    enum { O_MAP = 1, O_TRIALS, O_SEED, O_SUCCESS, O_FOOT, O_RSTEP, O_RCOLL, O_MIST, O_CAP, O_EVAL, O_STOP, O_RUNID,
           O_URL, O_PREFIX, O_RESEND, O_TIMEOUT, O_STARTUP, O_PROGRESS, O_DROP, O_DUP, O_FSEED, O_HELP };
    static const struct option opts[] = {
        {"map", 1, 0, O_MAP}, {"trials", 1, 0, O_TRIALS}, {"seed", 1, 0, O_SEED}, {"success", 1, 0, O_SUCCESS},
        {"footprint", 1, 0, O_FOOT}, {"reward-step", 1, 0, O_RSTEP}, {"reward-collision", 1, 0, O_RCOLL},
        {"mistime", 1, 0, O_MIST}, {"step-cap", 1, 0, O_CAP}, {"eval-every", 1, 0, O_EVAL},
        {"stop-when-converged", 1, 0, O_STOP}, {"run-id", 1, 0, O_RUNID}, {"lcm-url", 1, 0, O_URL},
        {"prefix", 1, 0, O_PREFIX}, {"resend-ms", 1, 0, O_RESEND}, {"timeout", 1, 0, O_TIMEOUT}, {"startup-timeout", 1, 0, O_STARTUP},
        {"progress", 1, 0, O_PROGRESS}, {"drop-rate", 1, 0, O_DROP}, {"dup-rate", 1, 0, O_DUP},
        {"fault-seed", 1, 0, O_FSEED}, {"help", 0, 0, O_HELP}, {0, 0, 0, 0}};
    int c, ok = 1;
    while (ok && (c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
        switch (c) {
        case O_MAP: map_path = optarg; break;
        case O_TRIALS: ok = proc_parse_i64(prog, "trials", optarg, 1, 100000000, &trials); break;
        case O_SEED: ok = proc_parse_u64(prog, "seed", optarg, &rp.seed); break;
        case O_SUCCESS: ok = proc_parse_double(prog, "success", optarg, 1e-6, 1.0, &wp.success_prob); break;
        case O_FOOT: ok = proc_parse_double(prog, "footprint", optarg, 0.01, 0.99, &wp.footprint); break;
        case O_RSTEP: ok = proc_parse_double(prog, "reward-step", optarg, -100, -1e-4, &wp.reward_step); break;
        case O_RCOLL: ok = proc_parse_double(prog, "reward-collision", optarg, -100, -1e-4, &wp.reward_collision); break;
        case O_MIST:
            ok = proc_parse_double(prog, "mistime", optarg, -100, -1e-4, &wp.reward_mistime);
            wp.mistime_enabled = 1;
            break;
        case O_CAP: ok = proc_parse_i64(prog, "step-cap", optarg, 1, 10000000, &step_cap); break;
        case O_EVAL: ok = proc_parse_i64(prog, "eval-every", optarg, 1, 100000000, &eval_every); break;
        case O_STOP: ok = proc_parse_i64(prog, "stop-when-converged", optarg, 0, 1000000, &stop_conv); break;
        case O_RUNID: ok = proc_parse_i64(prog, "run-id", optarg, 1, INT64_MAX, &run_id); break;
        case O_URL: url = optarg; break;
        case O_PREFIX: prefix = optarg; break;
        case O_RESEND: ok = proc_parse_double(prog, "resend-ms", optarg, 0.05, 60000, &resend_ms); break;
        case O_TIMEOUT: ok = proc_parse_double(prog, "timeout", optarg, 0.1, 86400, &timeout); break;
        case O_STARTUP: ok = proc_parse_double(prog, "startup-timeout", optarg, 0.1, 86400, &startup_timeout); break;
        case O_PROGRESS: ok = proc_parse_double(prog, "progress", optarg, 0, 86400, &progress); break;
        case O_DROP: ok = proc_parse_double(prog, "drop-rate", optarg, 0.0, 0.9, &drop_rate); break;
        case O_DUP: ok = proc_parse_double(prog, "dup-rate", optarg, 0.0, 0.9, &dup_rate); break;
        case O_FSEED: ok = proc_parse_u64(prog, "fault-seed", optarg, &fault_seed); break;
        case O_HELP: case 'h': usage(stdout, prog); return 0;
        default: ok = 0; break;
        }
    }
    if (!ok) { fprintf(stderr, "Try '%s --help'.\n", prog); return 2; }
    if (optind != argc) { fprintf(stderr, "%s: unexpected argument '%s'\n", prog, argv[optind]); return 2; }
    if (!map_path) { fprintf(stderr, "%s: --map FILE is required\n", prog); return 2; }
    if (strlen(prefix) > 60) { fprintf(stderr, "%s: --prefix is longer than 60 characters\n", prog); return 2; }
    rp.trials = (uint32_t)trials;
    rp.step_cap = (uint32_t)step_cap;
    rp.eval_every = (uint32_t)eval_every;
    rp.stop_when_converged = (uint32_t)stop_conv;

    if (sim_map_load_or_report(prog, map_path, &map) != SIM_MAP_OK) { return 2; }
    char why[200];
    if (sim_world_init(&world, &map, &wp, why, sizeof why) != 0 || sim_run_check_params(&rp, why, sizeof why) != 0) {
        fprintf(stderr, "%s: %s\n", prog, why);
        return 2;
    }

    static sim_link_t s;
    s.run_id = run_id;
    proc_fault_init(&s.fault_tx, drop_rate, dup_rate, fault_seed * 4 + 100);
    proc_fault_init(&s.fault_rx, drop_rate, dup_rate, fault_seed * 4 + 101);
    s.lcm = lcm_create(url);
    if (!s.lcm) { fprintf(stderr, "%s: cannot open LCM provider '%s'\n", prog, url); return 1; }
    snprintf(s.ch_step, sizeof s.ch_step, "%sSTEP", prefix);
    snprintf(s.ch_action, sizeof s.ch_action, "%sACTION", prefix);
    snprintf(s.ch_trial, sizeof s.ch_trial, "%sTRIAL", prefix);
    snprintf(s.ch_eval, sizeof s.ch_eval, "%sEVAL", prefix);
    snprintf(s.ch_robot, sizeof s.ch_robot, "%sROBOT", prefix);
    snprintf(s.ch_run, sizeof s.ch_run, "%sRUN", prefix);
    lcm_subscribe(s.lcm, s.ch_action, on_action, &s);
    lcm_subscribe(s.lcm, s.ch_robot, on_report, &s);
    proc_install_stop_signals();

    sim_run_start(&run, &world, &rp);
    publish_run(&s, APQ_RUN_T_STATUS_STARTED, "", &rp, &wp, 0);
    fprintf(stderr, "sim: map %s (%dx%d, %u joint states), %u trials, seed %" PRIu64 ", success %.3g, on %s\n",
            map.name, map.width, map.height, sim_run_states_total(&world), rp.trials, rp.seed, wp.success_prob,
            s.ch_step);

    const double t0 = proc_now();
    double next_progress = t0 + progress;
    const char *abort_reason = NULL;
    static char abort_text[300];
    int64_t last_eval_trial = -1, last_eval_solved = 0, window_steps = 0, window_trials = 0;
    for (int first = 1;; first = 0) {
        const apq_obs_t *obs = sim_run_observation(&run);
        s.seq++;
        s.answered[0] = s.answered[1] = 0;
        int shutdown = (obs->flags & APQ_FLAG_SHUTDOWN) != 0;
        const double sent = proc_now();
        double next_resend = sent + resend_ms / 1000.0;
        double limit = first ? startup_timeout : timeout;
        s.last_heard[0] = s.last_heard[1] = sent;
        publish_step(&s, obs);
        for (;;) {
            int done[2];
            for (int r = 0; r < 2; r++) { done[r] = shutdown ? s.reported[r] : s.answered[r]; }
            if ((done[0] && done[1]) || proc_stop_requested) { break; }
            double now = proc_now();
            if (proc_lcm_wait(s.lcm, next_resend - now) < 0) { abort_reason = "LCM receive failed"; break; }
            now = proc_now();
            for (int r = 0; r < 2; r++) {
                int waiting = shutdown ? !s.reported[r] : !s.answered[r];
                if (!waiting) { continue; }
                if (now - sent > s.longest_wait[r]) { s.longest_wait[r] = now - sent; }
                if (now - s.last_heard[r] > limit) {
                    snprintf(abort_text, sizeof abort_text,
                             "robot %d silent for %.1f s at step %" PRId64 " (trial %u); run aborted", r,
                             now - s.last_heard[r], s.seq, run.trials_done + 1);
                    abort_reason = abort_text;
                }
            }
            if (abort_reason) { break; }
            if (now >= next_resend) {
                publish_step(&s, obs);
                s.resends++;
                next_resend = now + resend_ms / 1000.0;
            }
        }
        if (proc_stop_requested && !abort_reason) { abort_reason = "stopped by a signal"; }
        if (abort_reason || shutdown) { break; }

        sim_trial_summary_t ts;
        sim_eval_summary_t es;
        int ev = sim_run_advance(&run, s.action, &ts, &es);
        if (ev & SIM_EVENT_TRIAL) {
            apq_trial_t m = {.run_id = s.run_id, .trial = ts.trial, .steps = ts.steps, .success = ts.success,
                             .collisions = ts.collisions, .states_explored = ts.states_explored,
                             .reward_sum_q16 = {ts.reward_sum[0], ts.reward_sum[1]}, .seq = s.seq};
            apq_trial_t_publish(s.lcm, s.ch_trial, &m);
            window_steps += ts.steps;
            window_trials++;
        }
        if (ev & SIM_EVENT_EVAL) {
            apq_eval_t m = {.run_id = s.run_id, .after_trial = es.after_trial, .solved = es.solved,
                            .arrival_step = {es.arrival_step[0], es.arrival_step[1]},
                            .shortest = {es.shortest[0], es.shortest[1]}, .collisions = es.collisions,
                            .final_pos = {(int16_t)es.final_pos[0], (int16_t)es.final_pos[1]},
                            .converged_trial = es.converged_trial, .solved_streak = es.solved_streak};
            apq_eval_t_publish(s.lcm, s.ch_eval, &m);
            last_eval_trial = es.after_trial;
            last_eval_solved = es.solved;
        }
        double now = proc_now();
        if (progress > 0 && now >= next_progress) {
            fprintf(stderr, "sim: trial %6u/%u  states %6u/%u  mean length %7.1f  last eval %s%s  %.0f steps/s\n",
                    run.trials_done, rp.trials, run.states_explored, sim_run_states_total(&world),
                    window_trials ? (double)window_steps / (double)window_trials : 0.0,
                    last_eval_trial < 0 ? "-" : (last_eval_solved ? "solved" : "not solved"),
                    run.converged_trial >= 0 ? " (converged)" : "", (double)run.steps_total / (now - t0));
            window_steps = window_trials = 0;
            next_progress = now + progress;
        }
    }
    double wall = proc_now() - t0;
    if (abort_reason) {
        /* Tell the robots still alive that the run is over, so they exit now. */
        apq_obs_t bye = *sim_run_observation(&run);
        bye.flags = APQ_FLAG_SHUTDOWN;
        s.seq++;
        for (int i = 0; i < 3; i++) {
            publish_step(&s, &bye);
            lcm_handle_timeout(s.lcm, 20);
        }
        publish_run(&s, APQ_RUN_T_STATUS_ABORTED, abort_reason, &rp, &wp, wall);
        fprintf(stderr, "sim: error: %s\n", abort_reason);
        lcm_destroy(s.lcm);
        return proc_stop_requested ? 4 : 3;
    }
    publish_run(&s, APQ_RUN_T_STATUS_FINISHED, "", &rp, &wp, wall);
    fprintf(stderr, "sim: done: %u trials, %" PRIu64 " steps in %.1f s (%.0f steps/s), %u/%u states explored, "
                    "converged at trial %d, %" PRId64 " re-sends (longest wait %.3f s / %.3f s); "
                    "Q checksums %08x %08x\n",
            run.trials_done, run.steps_total, wall, (double)run.steps_total / wall, run.states_explored,
            sim_run_states_total(&world), run.converged_trial, s.resends, s.longest_wait[0], s.longest_wait[1],
            (unsigned)s.report[0].q_checksum,
            (unsigned)s.report[1].q_checksum);
    lcm_destroy(s.lcm);
    return 0;
}
