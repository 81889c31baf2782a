/* robot_main.c - one robot as a process: the robot loop behind LCM.
 *
 * The robot is firmware/robot_fw.c's loop, the one of the ARM images, over
 * the LCM port (port_lcm.c, robot_lcm.c): it subscribes to <prefix>STEP on
 * the step bus, answers on <prefix>ACTION on the answer bus, and on the
 * SHUTDOWN step sends its final account on <prefix>ROBOT, on the answer bus
 * too (the buses: proc_util.h). It hears the steps only: nobody's answers,
 * not even its own. This file adds what only a host robot has: options,
 * the checkpoint and its journal (robot_store.c), resume, fault injection
 * and the lines on stderr. The map is fixed at build time: this binary
 * refuses a simulator running another map, or a world with other ROM values. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "apq.h"
#include "apq_link.h"
#include "port_lcm.h"
#include "proc_fault.h"
#include "proc_params.h"
#include "proc_params_apq.h"
#include "proc_util.h"
#include "robot_store.h"

typedef struct {
    port_lcm_t port; /* the loop's transport, with this file's hooks */
    robot_counters_t counters;
    robot_identity_t id;
    const proc_values_t *v;
    const char *prog;
    const char *ckpt_path;
    char journal_path[1100];
    int journal_fd;
    double ckpt_interval, last_ckpt;
    int want_resume;
    int listening; /* past start-up: the run's end is summed up */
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
    q16_text(APQ_GAMMA_Q16, g, sizeof g);
    q16_text(APQ_SUCCESS_Q16, p, sizeof p);
    q16_text(APQ_REWARD_STEP_Q16, r, sizeof r);
    fprintf(f,
            "Built into the ROM: gamma %s, move success probability %s, step reward %s. A simulator\n"
            "whose world has other values is refused (exit 2); lcmtypes/README.md says how they are told.\n",
            g, p, r);
}

static robot_state_t state_of(robot_t *r)
{
    return (robot_state_t){.agent = r->port.agent, .link = r->port.link, .counters = &r->counters};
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

/* Hooks of the LCM port (port_lcm.h). A new step goes to the journal before it changes anything. */
static int on_new_step(port_lcm_t *p, int64_t seq, const apq_obs_t *obs)
{
    robot_t *r = p->user;
    if (!r->ckpt_path) { return 0; }
    if (journal_append(r, seq, obs) != 0) {
        fprintf(stderr, "robot %d: cannot write %s: %s\n", r->id.robot_id, r->journal_path, strerror(errno));
        return 1;
    }
    return 0;
}

static int on_tick(port_lcm_t *p, double now)
{
    robot_t *r = p->user;
    if (r->ckpt_path && now - r->last_ckpt >= r->ckpt_interval && checkpoint(r) != 0) { return 1; }
    return 0;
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
            apq_link_on_step(st.link, st.agent, seq, &obs, &action);
            replayed++;
            good += (long)sizeof e;
        }
        fclose(j);
    }
    r->counters.restarts++;
    /* Said even with --quiet: a restart is an event the operator must see. */
    fprintf(stderr, "robot %d: resumed from %s at step %" PRId64 " (%" PRIu64 " journaled steps replayed)\n",
            r->id.robot_id, r->ckpt_path, r->port.link->last_seq, replayed);
    /* Drop a torn tail, then fold everything into a fresh checkpoint. */
    if (truncate(r->journal_path, good) != 0 && errno != ENOENT) {
        fprintf(stderr, "robot %d: cannot trim %s: %s\n", r->id.robot_id, r->journal_path, strerror(errno));
        return 1;
    }
    return 0;
}

/* The agent and the link exist: resume, start the journal, open the buses. */
static int on_ready(port_lcm_t *p)
{
    robot_t *r = p->user;
    if (r->ckpt_path) {
        snprintf(r->journal_path, sizeof r->journal_path, "%s.journal", r->ckpt_path);
        if (r->want_resume) {
            int rc = resume(r);
            if (rc) { return rc; }
        }
        /* Unwritable at start is a bad --checkpoint (exit 2); later, a failing disk (exit 1). */
        r->journal_fd = open(r->journal_path, O_WRONLY | O_CREAT | O_APPEND, 0644);
        if (r->journal_fd < 0) {
            fprintf(stderr, "%s: --checkpoint: cannot open %s: %s\n", r->prog, r->journal_path, strerror(errno));
            return 2;
        }
        if (checkpoint(r) != 0) { return 2; }
    }
    proc_buses_t buses;
    if (proc_params_robot_buses(r->v, r->v->v[PP_LCM_URL].text, &buses, r->prog) != 0) { return 2; }
    if (robot_lcm_open(&p->lcm, &buses, r->v->v[PP_PREFIX].text, r->prog) != 0) { return 2; } /* a bad URL */
    robot_lcm_listen(&p->lcm);
    proc_install_stop_signals();
    r->listening = 1;
    if (!r->quiet) {
        fprintf(stderr, "robot %d: map %s, %s, seed %" PRIu64 ", %zu bytes of learning state (%s store, %u states), "
                        "listening on %s %s, answering on %s\n",
                r->id.robot_id, APQ_MAP_NAME, p->params.informed ? "informed" : "uninformed", r->id.seed,
                sizeof(apq_agent_t), APQ_STORE_KIND == APQ_STORE_SPARSE ? "sparse" : APQ_STORE_KIND == APQ_STORE_VALUES ? "values" : "dense",
                (unsigned)APQ_STORE_CAPACITY, p->lcm.ch_step, buses.url[PROC_BUS_STEP], buses.url[PROC_BUS_ANSWER]);
    }
    return 0;
}

/* An existing checkpoint is continued (--resume) or kept aside (--fresh), never overwritten by a
 * restart that forgot --resume: 0 to go on, or 2 after a message. Aside: FILE.old-<UTC time>[-k],
 * its journal beside it as FILE.old-<time>.journal, so `--checkpoint ASIDE --resume` continues it. */
static int checkpoint_guard(const robot_t *r, int fresh)
{
    const char *path = r->ckpt_path;
    struct stat st;
    if (stat(path, &st) != 0) {
        if (errno == ENOENT) { return 0; }
        fprintf(stderr, "%s: --checkpoint %s: %s\n", r->prog, path, strerror(errno));
        return 2;
    }
    if (!S_ISREG(st.st_mode)) {
        fprintf(stderr, "%s: --checkpoint %s is not a regular file\n", r->prog, path);
        return 2;
    }
    if (r->want_resume) { return 0; }
    if (!fresh) {
        fprintf(stderr, "%s: --checkpoint %s exists (a saved learning state): give --resume to continue from it, "
                        "or --fresh to start from the initial state (the old file is then kept as %s.old-<time>)\n",
                r->prog, path, path);
        return 2;
    }
    char stamp[32], aside[1100], journal[1100], journal_aside[1200];
    const time_t now = time(NULL);
    struct tm tm;
    strftime(stamp, sizeof stamp, "%Y%m%dT%H%M%SZ", gmtime_r(&now, &tm));
    snprintf(journal, sizeof journal, "%s.journal", path);
    for (int k = 0;; k++) {
        if (k == 100) {
            fprintf(stderr, "%s: --fresh: no free name %s.old-%s-<k> to keep %s as\n", r->prog, path, stamp, path);
            return 2;
        }
        if (k == 0) { snprintf(aside, sizeof aside, "%s.old-%s", path, stamp); }
        else { snprintf(aside, sizeof aside, "%s.old-%s-%d", path, stamp, k); }
        snprintf(journal_aside, sizeof journal_aside, "%s.journal", aside);
        if (access(aside, F_OK) != 0 && access(journal_aside, F_OK) != 0) { break; }
    }
    if (rename(path, aside) != 0) {
        fprintf(stderr, "%s: --fresh: cannot keep %s as %s: %s\n", r->prog, path, aside, strerror(errno));
        return 2;
    }
    if (rename(journal, journal_aside) != 0 && errno != ENOENT) {
        fprintf(stderr, "%s: --fresh: cannot keep %s as %s: %s\n", r->prog, journal, journal_aside, strerror(errno));
        if (rename(aside, path) != 0) { fprintf(stderr, "%s: --fresh: the checkpoint is now %s\n", r->prog, aside); }
        return 2;
    }
    /* Said even with --quiet, as a resume is. */
    fprintf(stderr, "%s: --fresh: the old checkpoint %s is kept as %s (continue it with --checkpoint %s --resume)\n",
            r->prog, path, aside, aside);
    return 0;
}

/* The loop's port and its LCM half: who this robot is on the run, the map
 * and ROM values it was built for, the faults its messages suffer. */
static void join_setup(robot_t *r, const proc_values_t *v)
{
    const int64_t id = r->id.robot_id;
    port_lcm_t *p = &r->port;
    *p = (port_lcm_t){.robot_id = r->id.robot_id, .params = r->id.params, .run_seed = r->id.seed,
                      .idle_timeout = v->v[PP_IDLE_TIMEOUT].real, .ready = on_ready, .new_step = on_new_step,
                      .tick = on_tick, .user = r};
    robot_lcm_t *l = &p->lcm;
    snprintf(l->who, sizeof l->who, "robot %d", r->id.robot_id);
    l->run_id = v->v[PP_RUN_ID].i64;
    l->robot_id = r->id.robot_id;
    l->map_hash = APQ_MAP_HASH;
    l->num_robots = APQ_NUM_ROBOTS; /* the learner's, from the map build */
    snprintf(l->built_for, sizeof l->built_for, "this robot was built for map '%s'", APQ_MAP_NAME);
    l->rebuild = "rebuild with the simulator's map";
    l->rom = (apq_rom_values_t)PROC_ROM_OF_BUILD; /* the world values this robot's ROM was built for */
    l->dropped_undecodable = &r->counters.dropped_undecodable;
    l->dropped_foreign = &r->counters.dropped_foreign;
    const double drop_rate = v->v[PP_DROP_RATE].real, dup_rate = v->v[PP_DUP_RATE].real;
    const uint64_t fault_seed = v->v[PP_FAULT_SEED].u64;
    proc_fault_init(&l->fault_tx, drop_rate, dup_rate, fault_seed * 4 + 2 * (uint64_t)id);
    proc_fault_init(&l->fault_rx, drop_rate, dup_rate, fault_seed * 4 + 2 * (uint64_t)id + 1);
}

/* The options and the identity, then the LCM half (join_setup), before the loop
 * runs: PORT_RUN to go on, or the exit status (0 after --help; a refusal
 * said already). */
static int robot_setup(robot_t *r, proc_values_t *v, int argc, char **argv)
{
    const char *prog = argv[0];
    static const proc_limit_t limits[] = {{PP_SAMPLE, 1, APQ_HISTORY_LEN}};
    const proc_cli_t cli = {.scope = PROC_ROBOT, .prog = prog, .usage = usage, .limits = limits, .n_limits = 1};
    int prc = proc_params_parse(&cli, argc, argv, v);
    if (prc != PROC_PARSE_OK) { return prc == PROC_PARSE_HELP ? 0 : 2; }
    if (v->v[PP_RESUME].flag && !v->v[PP_CHECKPOINT].given) {
        fprintf(stderr, "%s: --resume needs --checkpoint FILE\n", prog);
        return 2;
    }
    if (v->v[PP_FRESH].flag && (v->v[PP_RESUME].flag || !v->v[PP_CHECKPOINT].given)) {
        fprintf(stderr, "%s: --fresh %s\n", prog, v->v[PP_RESUME].flag
                ? "and --resume exclude each other (--resume continues the checkpoint, --fresh starts anew)"
                : "needs --checkpoint FILE");
        return 2;
    }
    const int64_t id = v->v[PP_ID].i64;
    if (id >= APQ_NUM_ROBOTS) {
        fprintf(stderr, "%s: --id %" PRId64 ": this robot was built for map '%s', which has %d robots (ids 0..%d)\n",
                prog, id, APQ_MAP_NAME, APQ_NUM_ROBOTS, APQ_NUM_ROBOTS - 1);
        return 2;
    }
    const int informed = v->v[PP_INIT_ROBOT].choice == 0; /* informed|uninformed */
    r->v = v;
    r->prog = prog;
    r->id.seed = v->v[PP_SEED].u64;
    r->id.robot_id = (uint8_t)id;
    r->journal_fd = -1;
    r->ckpt_path = v->v[PP_CHECKPOINT].given ? v->v[PP_CHECKPOINT].text : NULL;
    r->ckpt_interval = v->v[PP_CHECKPOINT_INTERVAL].real;
    r->quiet = v->v[PP_QUIET].flag;
    r->want_resume = v->v[PP_RESUME].flag;
    proc_params_to_agent(v, informed, &r->id.params);
    if (apq_params_check(&r->id.params) != APQ_OK) {
        fprintf(stderr, "%s: learning parameters rejected\n", prog);
        return 2;
    }
    if (r->ckpt_path && checkpoint_guard(r, v->v[PP_FRESH].flag) != 0) { return 2; }
    proc_sig_t sig; /* --key-file / --insecure (proc_key.h) */
    if (proc_sig_from_options(v, prog, &sig) != 0) { return 2; }
    join_setup(r, v);
    r->port.lcm.sig = sig;
    memset(&sig, 0, sizeof sig);
    return PORT_RUN;
}

/* After the loop: the farewell of a refused world, the last checkpoint, the
 * account on stderr; the exit status. */
static int robot_finish(robot_t *r, int exit_code)
{
    port_lcm_t *p = &r->port;
    if (p->lcm.refused_rom) { robot_lcm_farewell(&p->lcm); }
    if (r->ckpt_path && exit_code != 2 && checkpoint(r) != 0 && exit_code == 0) { exit_code = 1; }
    if (!r->quiet) {
        const apq_agent_t *agent = p->agent;
        apq_store_stats_t ss;
        apq_store_stats(agent, &ss);
        fprintf(stderr, "robot %d: %s%" PRIu64 " steps answered, %" PRIu64 " re-sends, %" PRIu64 " updates, "
                        "Q checksum %08x, store %u/%u states, %" PRIu64 " updates skipped\n",
                r->id.robot_id, proc_stop_requested ? "stopped by a signal; " : "", p->link->answered,
                p->link->duplicates, agent->updates, (unsigned)apq_q_checksum(agent), (unsigned)ss.used,
                (unsigned)ss.capacity, ss.skipped_updates);
    }
    robot_lcm_close(&p->lcm);
    if (r->journal_fd >= 0) { close(r->journal_fd); }
    return exit_code;
}

int main(int argc, char **argv)
{
    static robot_t r;
    static proc_values_t v;
    int rc = robot_setup(&r, &v, argc, argv);
    if (rc != PORT_RUN) { return rc; }
    port_lcm_use(&r.port);
    rc = robot_fw_run();
    if (!r.listening) { return rc; } /* refused at start-up: said so already */
    return robot_finish(&r, rc);
}
