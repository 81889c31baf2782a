/* lcm_lockstep.c - a BENCHMARK, not part of the system: the bare cost of an
 * LCM lockstep like ours, for `make bench` to compare the real processes with.
 *
 * One publisher and two answering processes: the publisher publishes a
 * step_t (our step message, same size and encoding), waits until both
 * answerers sent an action_t with the same seq, and repeats. No learning, no
 * world: what is left is LCM's cost per round (three datagrams, the receive
 * threads, the notify pipes, the wake-ups). A step unanswered for --resend-ms
 * is re-sent, as the simulator does, so a lost datagram costs a delay and
 * never a hang; the re-sends are counted.
 *
 * Two layouts, chosen by the URLs:
 *   one group/port  --steps-url U (answers on U too): every process receives
 *                   every datagram, its own and the other answerer's included
 *                   (today's layout of the system);
 *   a port per direction  --steps-url U1 --answers-url U2 (another port):
 *                   the publisher only receives answers, an answerer only steps.
 * LCM opens a receive socket only for an instance that subscribes, and binds
 * it to the group address and port, so an instance used only to publish
 * receives nothing.
 *
 *   lcm_lockstep --role answerer --id 0 --steps-url U [--answers-url U2] &
 *   lcm_lockstep --role answerer --id 1 --steps-url U [--answers-url U2] &
 *   lcm_lockstep --role publisher --rounds 30000 --steps-url U [--answers-url U2]
 *
 * The publisher prints one line:
 *   lockstep: <layout>: R rounds in T s = X rounds/s, K re-sends
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/select.h>
#include <time.h>

#include <lcm/lcm.h>

#include "apq_action_t.h"
#include "apq_step_t.h"

typedef struct {
    const char *role;
    int id;
    const char *steps_url;
    const char *answers_url; /* NULL: the steps URL */
    const char *prefix;
    long rounds;
    double resend_s;
    double timeout_s;
} opts_t;

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

/* Handle at most one message, waiting up to `seconds`: 1 handled, 0 timeout, -1 error. */
static int wait_one(lcm_t *lcm, double seconds)
{
    int fd = lcm_get_fileno(lcm);
    fd_set rd;
    FD_ZERO(&rd);
    FD_SET(fd, &rd);
    if (seconds < 0) { seconds = 0; }
    struct timeval tv = {.tv_sec = (time_t)seconds,
                         .tv_usec = (suseconds_t)((seconds - (double)(time_t)seconds) * 1e6)};
    int rc = select(fd + 1, &rd, NULL, NULL, &tv);
    if (rc < 0) { return errno == EINTR ? 0 : -1; }
    if (rc == 0) { return 0; }
    return lcm_handle(lcm) == 0 ? 1 : -1;
}

static void usage(FILE *f, const char *argv0)
{
    fprintf(f,
            "usage: %s --role publisher|answerer [options]\n"
            "A benchmark, not part of the system: a bare LCM lockstep of one publisher and two\n"
            "answering processes with messages of our sizes (step_t out, action_t back).\n"
            "  --role R            publisher (one) or answerer (two: --id 0 and --id 1)\n"
            "  --id N              the answerer's index, 0 or 1\n"
            "  --steps-url URL     LCM URL of the steps (default udpm://239.255.76.67:7667?ttl=0)\n"
            "  --answers-url URL   LCM URL of the answers (default: the steps URL, one group/port)\n"
            "  --prefix P          channel prefix (default BENCH_)\n"
            "  --rounds N          publisher: lockstep rounds (default 30000)\n"
            "  --resend-ms MS      publisher: re-send an unanswered step after MS ms (default 5)\n"
            "  --timeout S         give up after S s without a message (default 10)\n"
            "The publisher prints: lockstep: <layout>: R rounds in T s = X rounds/s, K re-sends\n",
            argv0);
}

static int parse_long(const char *text, long lo, long hi, long *out)
{
    char *end;
    errno = 0;
    long v = strtol(text, &end, 10);
    if (errno || end == text || *end || v < lo || v > hi) { return -1; }
    *out = v;
    return 0;
}

static int parse_double(const char *text, double lo, double hi, double *out)
{
    char *end;
    errno = 0;
    double v = strtod(text, &end);
    if (errno || end == text || *end || !(v >= lo && v <= hi)) { return -1; }
    *out = v;
    return 0;
}

static int parse_opts(int argc, char **argv, opts_t *o)
{
    *o = (opts_t){.role = NULL, .id = -1, .steps_url = "udpm://239.255.76.67:7667?ttl=0", .answers_url = NULL,
                  .prefix = "BENCH_", .rounds = 30000, .resend_s = 0.005, .timeout_s = 10};
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) { usage(stdout, argv[0]); exit(0); }
        if (i + 1 >= argc) { fprintf(stderr, "%s: %s needs a value (or unknown option)\n", argv[0], a); return -1; }
        const char *v = argv[++i];
        long n;
        double d;
        if (!strcmp(a, "--role")) {
            if (strcmp(v, "publisher") && strcmp(v, "answerer")) {
                fprintf(stderr, "%s: --role is publisher or answerer, got '%s'\n", argv[0], v);
                return -1;
            }
            o->role = v;
        } else if (!strcmp(a, "--id")) {
            if (parse_long(v, 0, 1, &n)) { fprintf(stderr, "%s: --id is 0 or 1, got '%s'\n", argv[0], v); return -1; }
            o->id = (int)n;
        } else if (!strcmp(a, "--steps-url")) {
            o->steps_url = v;
        } else if (!strcmp(a, "--answers-url")) {
            o->answers_url = v;
        } else if (!strcmp(a, "--prefix")) {
            if (strlen(v) == 0 || strlen(v) > 40) { fprintf(stderr, "%s: --prefix: 1..40 characters\n", argv[0]); return -1; }
            o->prefix = v;
        } else if (!strcmp(a, "--rounds")) {
            if (parse_long(v, 1, 1000000000L, &n)) { fprintf(stderr, "%s: --rounds: a positive integer, got '%s'\n", argv[0], v); return -1; }
            o->rounds = n;
        } else if (!strcmp(a, "--resend-ms")) {
            if (parse_double(v, 0.01, 10000, &d)) { fprintf(stderr, "%s: --resend-ms: in [0.01, 10000], got '%s'\n", argv[0], v); return -1; }
            o->resend_s = d / 1000;
        } else if (!strcmp(a, "--timeout")) {
            if (parse_double(v, 0.1, 3600, &d)) { fprintf(stderr, "%s: --timeout: in [0.1, 3600] s, got '%s'\n", argv[0], v); return -1; }
            o->timeout_s = d;
        } else {
            fprintf(stderr, "%s: unknown option %s (see --help)\n", argv[0], a);
            return -1;
        }
    }
    if (!o->role) { fprintf(stderr, "%s: --role is required (see --help)\n", argv[0]); return -1; }
    if (!strcmp(o->role, "answerer") && o->id < 0) { fprintf(stderr, "%s: an answerer needs --id 0 or 1\n", argv[0]); return -1; }
    return 0;
}

/* The two LCM instances of a process: one per URL, or one for both. */
typedef struct {
    lcm_t *steps;
    lcm_t *answers;
} links_t;

static int open_links(const opts_t *o, links_t *l)
{
    l->steps = lcm_create(o->steps_url);
    if (!l->steps) { fprintf(stderr, "lcm_lockstep: cannot open LCM on %s\n", o->steps_url); return -1; }
    if (!o->answers_url || !strcmp(o->answers_url, o->steps_url)) {
        l->answers = l->steps;
        return 0;
    }
    l->answers = lcm_create(o->answers_url);
    if (!l->answers) { fprintf(stderr, "lcm_lockstep: cannot open LCM on %s\n", o->answers_url); return -1; }
    return 0;
}

static void close_links(links_t *l)
{
    if (l->answers && l->answers != l->steps) { lcm_destroy(l->answers); }
    if (l->steps) { lcm_destroy(l->steps); }
}

/* ---- publisher ------------------------------------------------------------------------ */

typedef struct {
    int64_t seq;        /* the step being answered */
    int answered[2];
    int hello[2];
} pub_state_t;

static void on_action(const lcm_recv_buf_t *rbuf, const char *channel, const apq_action_t *msg, void *user)
{
    (void)rbuf;
    (void)channel;
    pub_state_t *s = user;
    if (msg->robot_id < 0 || msg->robot_id > 1) { return; }
    if (msg->seq == 0) { s->hello[msg->robot_id] = 1; }
    if (msg->seq == s->seq) { s->answered[msg->robot_id] = 1; }
}

static int run_publisher(const opts_t *o, links_t *l)
{
    char step_ch[64], action_ch[64];
    snprintf(step_ch, sizeof step_ch, "%sSTEP", o->prefix);
    snprintf(action_ch, sizeof action_ch, "%sACTION", o->prefix);
    pub_state_t s = {.seq = -1};
    apq_action_t_subscription_t *sub = apq_action_t_subscribe(l->answers, action_ch, on_action, &s);
    if (!sub) { fprintf(stderr, "lcm_lockstep: cannot subscribe to %s\n", action_ch); return 1; }

    double deadline = now_s() + o->timeout_s;
    while (!(s.hello[0] && s.hello[1])) {
        if (now_s() > deadline) { fprintf(stderr, "lcm_lockstep: no hello from both answerers\n"); return 3; }
        if (wait_one(l->answers, 0.1) < 0) { return 1; }
    }
    apq_step_t step;
    memset(&step, 0, sizeof step);
    step.run_id = 1;
    step.map_hash = 0x164a7d03;
    step.mode = APQ_STEP_T_MODE_LEARN;
    step.reward_q16[0] = step.reward_q16[1] = -2621;
    long resends = 0;
    double t0 = now_s();
    for (int64_t seq = 1; seq <= o->rounds + 1; seq++) {
        int last = seq == o->rounds + 1;
        s.seq = seq;
        s.answered[0] = s.answered[1] = 0;
        step.seq = seq;
        step.trial = (int32_t)(seq / 10);
        step.flags = last ? APQ_STEP_T_FLAG_SHUTDOWN : 0;
        step.pos[0] = (int16_t)(seq % 25);
        step.pos[1] = (int16_t)((seq + 7) % 25);
        apq_step_t_publish(l->steps, step_ch, &step);
        double sent = now_s();
        deadline = sent + o->timeout_s;
        while (!(s.answered[0] && s.answered[1])) {
            double now = now_s();
            if (now > deadline) {
                fprintf(stderr, "lcm_lockstep: step %lld unanswered for %.1f s\n", (long long)seq, o->timeout_s);
                return 3;
            }
            if (now - sent >= o->resend_s) {
                apq_step_t_publish(l->steps, step_ch, &step);
                resends++;
                sent = now;
            }
            if (wait_one(l->answers, o->resend_s - (now - sent)) < 0) { return 1; }
        }
    }
    double dt = now_s() - t0;
    int split = l->answers != l->steps;
    printf("lockstep: %s: %ld rounds in %.3f s = %.0f rounds/s, %ld re-sends\n",
           split ? "a port per direction" : "one group/port", o->rounds, dt, (double)o->rounds / dt, resends);
    apq_action_t_unsubscribe(l->answers, sub);
    return 0;
}

/* ---- answerer ------------------------------------------------------------------------- */

typedef struct {
    lcm_t *out;
    const char *action_ch;
    int id;
    int64_t steps_seen;
    int done;
} ans_state_t;

static void on_step(const lcm_recv_buf_t *rbuf, const char *channel, const apq_step_t *msg, void *user)
{
    (void)rbuf;
    (void)channel;
    ans_state_t *s = user;
    apq_action_t a = {.run_id = msg->run_id, .seq = msg->seq, .robot_id = (int8_t)s->id,
                      .action = (int8_t)((msg->seq + s->id) % 4)};
    apq_action_t_publish(s->out, s->action_ch, &a);
    s->steps_seen++;
    if (msg->flags & APQ_STEP_T_FLAG_SHUTDOWN) { s->done = 1; }
}

static int run_answerer(const opts_t *o, links_t *l)
{
    char step_ch[64], action_ch[64];
    snprintf(step_ch, sizeof step_ch, "%sSTEP", o->prefix);
    snprintf(action_ch, sizeof action_ch, "%sACTION", o->prefix);
    ans_state_t s = {.out = l->answers, .action_ch = action_ch, .id = o->id};
    apq_step_t_subscription_t *sub = apq_step_t_subscribe(l->steps, step_ch, on_step, &s);
    if (!sub) { fprintf(stderr, "lcm_lockstep: cannot subscribe to %s\n", step_ch); return 1; }
    double last = now_s();
    while (!s.done) {
        if (s.steps_seen == 0) { /* hello until the first step, like a robot */
            apq_action_t hello = {.run_id = 1, .seq = 0, .robot_id = (int8_t)o->id, .action = 0};
            apq_action_t_publish(l->answers, action_ch, &hello);
        }
        int rc = wait_one(l->steps, s.steps_seen ? 0.5 : 0.05);
        if (rc < 0) { return 1; }
        double now = now_s();
        if (rc > 0) { last = now; }
        if (now - last > o->timeout_s) {
            fprintf(stderr, "lcm_lockstep: answerer %d: no step for %.1f s\n", o->id, o->timeout_s);
            return 3;
        }
    }
    /* Linger a moment: if our answer to the last step was lost, the
     * publisher re-sends it and gets its answer here. */
    for (double end = now_s() + 0.3; now_s() < end;) {
        if (wait_one(l->steps, 0.05) < 0) { break; }
    }
    apq_step_t_unsubscribe(l->steps, sub);
    return 0;
}

int main(int argc, char **argv)
{
    opts_t o;
    if (parse_opts(argc, argv, &o)) { return 2; }
    links_t l = {0};
    if (open_links(&o, &l)) { close_links(&l); return 2; }
    int rc = !strcmp(o.role, "publisher") ? run_publisher(&o, &l) : run_answerer(&o, &l);
    close_links(&l);
    return rc;
}
