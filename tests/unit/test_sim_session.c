/* test_sim_session.c - the simulator's lockstep loop (sim/sim_session.c)
 * over a fake in-memory transport and a fake clock: two in-process robots
 * (the real core behind apq_link) answer the published steps through a
 * FIFO network the test can script. A clean run, a lost step, answers that
 * come twice, contradict themselves or are garbage all give the run the
 * in-process driver gives (the same seq count, trials and Q checksums: every
 * step learnt exactly once); a silent robot (after the timeout, or the
 * startup timeout at step 1), a robot built for another world, a failed
 * transport, a stop request and a failed record end the run early with
 * their status, their reason and the goodbye (three SHUTDOWN steps);
 * samples and progress lines come on the session's timers. Policy queries
 * after every evaluation (sim_session_policy) get the batch oracle's
 * answers (sim_drive_greedy) in every joint state, are re-sent when lost,
 * end the run when a robot falls silent, and change no learning result. */
#include <inttypes.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <cmocka.h>

#include "apq_link.h"
#include "proc_params.h"
#include "proc_params_apq.h"
#include "rng.h"
#include "sim_drive.h"
#include "sim_policy.h"
#include "sim_session.h"

#define RUN 77
#define MS 1000           /* the fake clock counts microseconds */
#define S (1000 * MS)
#define TRIALS 40

static sim_map_t map;
static sim_world_t world;
static sim_joint_t joint;
static sim_run_t run;
static sim_session_t ses;
static apq_agent_t agents[APQ_NUM_ROBOTS];
static apq_link_t robot_link[APQ_NUM_ROBOTS];

static const sim_run_params_t rp = {.trials = TRIALS, .step_cap = 60, .eval_every = 10, .seed = 3};
static const apq_params_t ap = {.alpha0 = 32768, .alpha_decay_trials = 2000, .epsilon0 = 6554,
                                .epsilon_decay_trials = 500, .sample_len = 4, .informed = 0};

/* ---- the fake transport ----------------------------------------------------------- */

typedef enum { PKT_STEP, PKT_ACTION, PKT_REPORT, PKT_GARBAGE } packet_kind_t;

typedef struct {
    packet_kind_t kind;
    int64_t run_id, seq;
    int robot, action;
    apq_obs_t obs;
    apq_rom_values_t rom;
    int64_t at;                 /* delivered from this time on (the fake network's delay) */
} packet_t;

#define QUEUE_MAX 256
#define LOG_MAX 8
#define TRIAL_MAX (TRIALS + 1)
#define EVALS (TRIALS / 10)  /* rp.eval_every = 10 */
#define STATES 600           /* 5x5 without walls: 25 * 24 joint states on distinct cells */

typedef struct {
    int64_t now;
    packet_t queue[QUEUE_MAX]; /* FIFO, oldest at head */
    int head, count;
    /* the script */
    int64_t lose_step;          /* the first publication of this seq is lost; 0: none */
    int silent_robot;           /* this robot answers no step from silent_from on; -1: none */
    int64_t silent_from;
    int noisy;                  /* each answer twice, then once contradicted; garbage with each step */
    int wrong_rom_robot;        /* this robot states another gamma; -1: none */
    int64_t fail_wait_from;     /* wait() fails once this seq is published; 0: never */
    int64_t stop_from;          /* stop requested once this seq is published; 0: never */
    int32_t records_fail_after; /* records_failed() once this trial is recorded; 0: never */
    int64_t delay_us, jitter_us; /* each packet delivered delay + [0, jitter) later (FIFO kept) */
    uint32_t drop_permille;      /* each step and answer lost with this chance */
    int64_t robot1_up_at;        /* robot 1 hears nothing before this time, then says hello; 0: up from the start */
    int robot1_hello_sent;
    rng_t net_rng;               /* the drops' and the jitter's draws */
    /* what happened */
    int64_t publications, publications_of_lost;
    struct { int64_t seq; int flags; } last[LOG_MAX]; /* the last publications, newest at [0] */
    sim_trial_summary_t trials[TRIAL_MAX];
    int64_t trial_seq[TRIAL_MAX];   /* the link's seq when each trial was recorded (trial_t.seq) */
    int trials_n, evals_n, samples_n;
    double sample_at[64];
    /* policy queries after each evaluation (fake_after_eval) */
    int64_t lose_query;         /* lose the first publication of this query of the first evaluation (1-based); 0: none */
    int64_t silent_query;       /* robot 1 answers no step from this query of the first evaluation on; 0: none */
    int use_policy_write;       /* ask through sim_policy_write (the policy log) instead of state by state */
    int evals_queried, query_failed;
    uint32_t policy_hash[EVALS];
} fake_t;

static fake_t net;

static void net_reset(void)
{
    memset(&net, 0, sizeof net);
    net.silent_robot = net.wrong_rom_robot = -1;
}

static void net_send(const packet_t *p)
{
    if (net.drop_permille && rng_next(&net.net_rng) % 1000 < net.drop_permille) { return; }
    assert_true(net.count < QUEUE_MAX);
    packet_t *q = &net.queue[(net.head + net.count) % QUEUE_MAX];
    *q = *p;
    q->at = net.now + net.delay_us + (net.jitter_us ? (int64_t)(rng_next(&net.net_rng) % (uint32_t)net.jitter_us) : 0);
    if (net.count > 0) { /* FIFO: never before the one ahead */
        const packet_t *ahead = &net.queue[(net.head + net.count - 1) % QUEUE_MAX];
        if (q->at < ahead->at) { q->at = ahead->at; }
    }
    net.count++;
}

static int net_take(packet_t *p)
{
    if (net.count == 0) { return 0; }
    *p = net.queue[net.head];
    net.head = (net.head + 1) % QUEUE_MAX;
    net.count--;
    return 1;
}

static int64_t fake_now(void *ctx)
{
    return ((fake_t *)ctx)->now;
}

/* Garbage on the answer bus with step seq: none of it may count. */
static void send_garbage(int64_t seq)
{
    const apq_rom_values_t rom = PROC_ROM_OF_BUILD;
    net_send(&(packet_t){.kind = PKT_GARBAGE});
    net_send(&(packet_t){.kind = PKT_ACTION, .run_id = RUN + 1, .seq = seq, .robot = 0, .rom = rom});
    net_send(&(packet_t){.kind = PKT_ACTION, .run_id = RUN, .seq = seq, .robot = ses.link.params.num_robots, .rom = rom});
    net_send(&(packet_t){.kind = PKT_ACTION, .run_id = RUN, .seq = seq - 1, .robot = 1, .action = 2, .rom = rom});
    net_send(&(packet_t){.kind = PKT_ACTION, .run_id = RUN, .seq = seq + 1, .robot = 0, .action = 3, .rom = rom});
    net_send(&(packet_t){.kind = PKT_ACTION, .run_id = RUN, .seq = seq, .robot = 1, .action = 99, .rom = rom});
    net_send(&(packet_t){.kind = PKT_ACTION, .run_id = RUN, .seq = SIM_LINK_SEQ_HELLO, .robot = 0, .rom = rom});
}

static void fake_publish_step(void *ctx, int64_t seq, const apq_obs_t *obs)
{
    fake_t *f = ctx;
    f->publications++;
    memmove(&f->last[1], &f->last[0], sizeof f->last[0] * (LOG_MAX - 1));
    f->last[0].seq = seq;
    f->last[0].flags = obs->flags;
    if (seq == f->lose_step && f->publications_of_lost++ == 0) { return; }
    if (f->noisy) { send_garbage(seq); }
    net_send(&(packet_t){.kind = PKT_STEP, .run_id = RUN, .seq = seq, .obs = *obs});
}

/* The robots take a step as apq_robot does and answer it. */
static void robots_on_step(const packet_t *p)
{
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) {
        if (r == net.silent_robot && p->seq >= net.silent_from) { continue; }
        if (r == 1 && net.now < net.robot1_up_at) { continue; }
        uint8_t a;
        if (apq_link_on_step(&robot_link[r], &agents[r], p->seq, &p->obs, &a) != APQ_LINK_ANSWER) { continue; }
        packet_t ans = {.kind = p->obs.flags & APQ_FLAG_SHUTDOWN ? PKT_REPORT : PKT_ACTION, .run_id = RUN,
                        .seq = p->seq, .robot = r, .action = a, .rom = PROC_ROM_OF_BUILD};
        if (r == net.wrong_rom_robot) { ans.rom.gamma_q16 += 1; }
        net_send(&ans);
        if (net.noisy) {
            net_send(&ans);
            ans.action = (uint8_t)((a + 1) % APQ_ACTION_NONE); /* a second opinion: the first one stands */
            net_send(&ans);
        }
    }
}

/* One message, or the whole timeout when none is there. */
static int fake_wait(void *ctx, int64_t timeout_us, const char **why)
{
    fake_t *f = ctx;
    if (f->fail_wait_from && ses.link.seq >= f->fail_wait_from) {
        *why = "fake receive failed";
        return -1;
    }
    packet_t p;
    int64_t until = f->now + (timeout_us > 0 ? timeout_us : 0);
    if (f->robot1_up_at && !f->robot1_hello_sent && until >= f->robot1_up_at &&
        (f->count == 0 || f->queue[f->head].at > f->robot1_up_at)) { /* robot 1 comes up: its hello */
        if (f->now < f->robot1_up_at) { f->now = f->robot1_up_at; }
        f->robot1_hello_sent = 1;
        net_send(&(packet_t){.kind = PKT_ACTION, .run_id = RUN, .seq = SIM_LINK_SEQ_HELLO, .robot = 1,
                             .action = APQ_ACTION_NONE, .rom = PROC_ROM_OF_BUILD});
    }
    if (f->count == 0 || f->queue[f->head].at > until) {
        f->now = until;
        return 0;
    }
    net_take(&p);
    if (p.at > f->now) { f->now = p.at; }
    f->now += 10;
    switch (p.kind) {
    case PKT_STEP: robots_on_step(&p); break;
    case PKT_ACTION: sim_session_on_action(&ses, p.run_id, p.seq, p.robot, p.action, &p.rom); break;
    case PKT_REPORT: sim_session_on_report(&ses, p.run_id, p.seq, p.robot); break;
    case PKT_GARBAGE: sim_session_on_undecodable(&ses); break;
    }
    return 0;
}

static int fake_stop_requested(void *ctx)
{
    fake_t *f = ctx;
    return f->stop_from && ses.link.seq >= f->stop_from;
}

static void fake_trial(void *ctx, const sim_trial_summary_t *ts)
{
    fake_t *f = ctx;
    assert_true(f->trials_n < TRIAL_MAX);
    f->trial_seq[f->trials_n] = ses.link.seq;
    f->trials[f->trials_n++] = *ts;
}

static void fake_eval(void *ctx, const sim_eval_summary_t *es)
{
    (void)es;
    ((fake_t *)ctx)->evals_n++;
}

static void fake_sample(void *ctx, double elapsed_s)
{
    fake_t *f = ctx;
    if (f->samples_n < 64) { f->sample_at[f->samples_n] = elapsed_s; }
    f->samples_n++;
}

static const char *fake_records_failed(void *ctx)
{
    fake_t *f = ctx;
    return f->records_fail_after && f->trials_n >= f->records_fail_after ? "the fake records failed" : NULL;
}

/* The reference for the policy queries: the driven run, and at each of its
 * evaluations both agents' greedy actions in every joint state. */
static struct {
    uint8_t policy[EVALS][STATES][APQ_NUM_ROBOTS];  /* sim_drive_greedy */
    uint32_t hash[EVALS];                           /* sim_policy_write's over sim_drive_query */
    int64_t last_seq, trial_seq[TRIAL_MAX];         /* numbered with the query steps */
    int64_t query_steps;
} oracle;

static const char *fake_after_eval(void *ctx, sim_session_t *s, const sim_eval_summary_t *es)
{
    fake_t *f = ctx;
    const int e = f->evals_queried++;
    assert_true(e < EVALS);
    if (e == 0 && f->lose_query) { f->lose_step = s->link.seq + f->lose_query; }
    if (e == 0 && f->silent_query) {
        f->silent_robot = 1;
        f->silent_from = s->link.seq + f->silent_query;
    }
    if (f->use_policy_write) {
        FILE *tmp = tmpfile();
        assert_non_null(tmp);
        const int rc = sim_policy_write(tmp, &map, es->after_trial, sim_session_policy, s, &f->policy_hash[e]);
        fclose(tmp);
        if (rc != 0) { f->query_failed = 1; return "the policy log failed"; }
        return NULL;
    }
    uint32_t st = UINT32_MAX;
    for (int i = 0; sim_policy_next_state(&map, &st); i++) {
        uint8_t a[APQ_NUM_ROBOTS] = {APQ_ACTION_INVALID, APQ_ACTION_INVALID};
        if (sim_session_policy(s, st, a) != 0) { f->query_failed = 1; return "a query failed"; }
        assert_int_equal(a[0], oracle.policy[e][i][0]);
        assert_int_equal(a[1], oracle.policy[e][i][1]);
    }
    return NULL;
}

static const sim_session_io_t fake_io = {.ctx = &net, .now_us = fake_now, .publish_step = fake_publish_step,
                                         .wait = fake_wait, .stop_requested = fake_stop_requested,
                                         .trial = fake_trial, .eval = fake_eval, .sample = fake_sample,
                                         .records_failed = fake_records_failed};

static sim_session_params_t session_params(void)
{
    return (sim_session_params_t){
        .link = {.run_id = RUN, .resend_us = 5 * MS, .timeout_us = 2 * S, .startup_timeout_us = 30 * S,
                 .world = PROC_ROM_OF_BUILD, .rom_mismatch = proc_rom_mismatch}};
}

/* A session over the fake network, its robots fresh, the clock at 1 s. */
static void start_io(const sim_session_params_t *sp, const sim_session_io_t *io)
{
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) {
        assert_int_equal(apq_init(&agents[r], (uint8_t)r, &ap, rng_robot_seed(rp.seed, (unsigned)r)), APQ_OK);
        apq_link_init(&robot_link[r]);
    }
    net.now = 1 * S;
    sim_session_init(&ses, sp, io, &run, &world, &joint, &rp);
}

static void start(const sim_session_params_t *sp)
{
    start_io(sp, &fake_io);
}

/* The same with policy queries after every evaluation. */
static void start_querying(const sim_session_params_t *sp)
{
    sim_session_io_t io = fake_io;
    io.after_eval = fake_after_eval;
    start_io(sp, &io);
}

/* ---- the reference: the same run, driven in process -------------------------------- */

static struct {
    int64_t last_seq;
    uint64_t steps_total;
    uint32_t q_checksum[APQ_NUM_ROBOTS];
    sim_trial_summary_t trials[TRIAL_MAX];
    int trials_n, evals_n;
} driven;

static int setup(void **state)
{
    (void)state;
    sim_map_error_t err;
    assert_int_equal(sim_map_parse("A...a\n.....\n.....\n.....\nB...b\n", 30, "t.map", &map, &err), SIM_MAP_OK);
    sim_world_params_t wp;
    proc_params_world_defaults(&wp);
    char why[200];
    assert_int_equal(sim_world_init(&world, &map, &wp, why, sizeof why), 0);
    assert_int_equal(sim_joint_solve(&world, 0, &joint, why, sizeof why), 0);

    sim_drive_t d;
    assert_int_equal(sim_drive_start(&d, &run, &world, &joint, &rp, agents, &ap), APQ_OK);
    sim_drive_step_t st;
    while (sim_drive_step(&d, &st)) {
        if (st.events & SIM_EVENT_TRIAL) { driven.trials[driven.trials_n++] = st.trial; }
        if (st.events & SIM_EVENT_EVAL) { driven.evals_n++; }
    }
    driven.last_seq = st.seq;
    driven.steps_total = run.steps_total;
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) { driven.q_checksum[r] = apq_q_checksum(&agents[r]); }
    assert_int_equal(driven.trials_n, TRIALS);

    /* Again, with the batch oracle after each evaluation: the greedy table,
     * and the policy log's hash with the steps numbered as apq_sim numbers
     * its query steps. Nothing else may change. */
    assert_int_equal(sim_drive_start(&d, &run, &world, &joint, &rp, agents, &ap), APQ_OK);
    int e = 0, t = 0;
    while (sim_drive_step(&d, &st)) {
        if (st.events & SIM_EVENT_TRIAL) {
            assert_int_equal(st.trial.steps, driven.trials[t].steps);
            assert_int_equal(st.trial.reward_sum[0], driven.trials[t].reward_sum[0]);
            oracle.trial_seq[t++] = st.seq;
        }
        if (st.events & SIM_EVENT_EVAL) {
            assert_true(e < EVALS);
            uint32_t js = UINT32_MAX;
            int i = 0;
            for (; sim_policy_next_state(&map, &js); i++) {
                assert_true(i < STATES);
                assert_int_equal(sim_drive_greedy(&d, js, oracle.policy[e][i]), 0);
            }
            assert_int_equal(i, STATES);
            FILE *tmp = tmpfile();
            assert_non_null(tmp);
            assert_int_equal(sim_policy_write(tmp, &map, st.eval.after_trial, sim_drive_query, &d, &oracle.hash[e]), 0);
            fclose(tmp);
            e++;
        }
    }
    assert_int_equal(e, EVALS);
    /* a learned policy, not the untouched one (every action N) */
    int moves[APQ_NUM_ACTIONS] = {0};
    for (int i = 0; i < STATES; i++) { moves[oracle.policy[EVALS - 1][i][0]]++; moves[oracle.policy[EVALS - 1][i][1]]++; }
    for (int a = 0; a < APQ_NUM_ACTIONS; a++) { assert_true(moves[a] > 0); }
    oracle.last_seq = st.seq;
    oracle.query_steps = d.query_steps;
    assert_int_equal(oracle.query_steps, EVALS * STATES);
    assert_int_equal(oracle.last_seq, driven.last_seq + EVALS * STATES);
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) { assert_int_equal(apq_q_checksum(&agents[r]), driven.q_checksum[r]); }
    return 0;
}

static int reset(void **state)
{
    (void)state;
    net_reset();
    return 0;
}

/* The first n trial records are the driven run's (field by field: the struct has padding). */
static void assert_driven_trials(int n)
{
    for (int i = 0; i < n; i++) {
        const sim_trial_summary_t *a = &net.trials[i], *b = &driven.trials[i];
        assert_int_equal(a->trial, b->trial);
        assert_int_equal(a->steps, b->steps);
        assert_int_equal(a->collisions, b->collisions);
        assert_int_equal(a->states_explored, b->states_explored);
        assert_int_equal(a->success, b->success);
        for (int r = 0; r < APQ_NUM_ROBOTS; r++) { assert_int_equal(a->reward_sum[r], b->reward_sum[r]); }
    }
}

/* The session's run is the driven one: every step learnt once, in order. */
static void assert_the_driven_run(void)
{
    assert_int_equal(ses.link.seq, driven.last_seq);
    assert_int_equal(net.trials_n, driven.trials_n);
    assert_driven_trials(driven.trials_n);
    assert_int_equal(net.evals_n, driven.evals_n);
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) {
        assert_int_equal(apq_q_checksum(&agents[r]), driven.q_checksum[r]);
        assert_int_equal(robot_link[r].answered, (uint64_t)driven.last_seq);
    }
    assert_null(ses.abort_reason);
}

/* The last n publications were SHUTDOWN steps with seq `seq`. */
static void assert_goodbye(int n, int64_t seq)
{
    for (int i = 0; i < n; i++) {
        assert_int_equal(net.last[i].seq, seq);
        assert_true(net.last[i].flags & APQ_FLAG_SHUTDOWN);
    }
}

/* ---- the tests ------------------------------------------------------------------- */

static void test_a_clean_run_is_the_driven_run(void **state)
{
    const sim_session_params_t sp = session_params();
    start(&sp);
    assert_int_equal(sim_session_run(&ses), SIM_SESSION_FINISHED);
    assert_the_driven_run();
    assert_int_equal(net.publications, driven.last_seq); /* each step once: no re-send was needed */
    assert_int_equal(ses.link.resends, 0);
    assert_goodbye(1, driven.last_seq);                  /* the SHUTDOWN step, answered by the reports */
    assert_true(ses.wall_s > 0);
    assert_int_equal(ses.t0_us, 1 * S);
}

static void test_a_lost_step_is_sent_again_and_learnt_once(void **state)
{
    net.lose_step = 5;
    const sim_session_params_t sp = session_params();
    start(&sp);
    assert_int_equal(sim_session_run(&ses), SIM_SESSION_FINISHED);
    assert_the_driven_run();
    assert_int_equal(net.publications_of_lost, 2);
    assert_int_equal(ses.link.resends, 1);
    assert_int_equal(net.publications, driven.last_seq + 1);
    assert_true(ses.link.longest_wait_us[0] >= 5 * MS); /* the re-send interval */
}

/* The adaptive timer (sim_session.h) on a loopback-like network: the run
 * stays the driven run, the round trips are measured, no re-send. */
static void test_the_adaptive_timer_measures_the_round_trips(void **state)
{
    net.delay_us = 40;
    net.jitter_us = 20;
    sim_session_params_t sp = session_params();
    sp.adaptive_resend = 1;
    start(&sp);
    assert_int_equal(sim_session_run(&ses), SIM_SESSION_FINISHED);
    assert_the_driven_run();
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) {
        /* a round trip: two delays of 40 to 60 us and the fake's 10 us per message */
        assert_true(ses.rto[r].samples > driven.last_seq / 2);
        assert_true(ses.rto[r].srtt_us >= 80 && ses.rto[r].srtt_us <= 140);
        assert_true(sim_rto_us(&ses.rto[r]) >= 150 && sim_rto_us(&ses.rto[r]) <= 400);
    }
    assert_int_equal(ses.link.resends, 0);
    char text[600];
    sim_session_timer_text(&ses, text, sizeof text);
    assert_non_null(strstr(text, "re-send timer adaptive"));
    assert_non_null(strstr(text, "; 0 re-sends, 0 spurious"));
}

/* 10% of the steps and answers lost on loopback: a lost one costs the
 * RTO (a fraction of a ms), not the fixed 5 ms; the run is the driven one. */
static void test_the_adaptive_timer_repairs_losses_within_a_few_round_trips(void **state)
{
    net.delay_us = 40;
    net.jitter_us = 20;
    net.drop_permille = 100;
    rng_seed(&net.net_rng, 11);
    sim_session_params_t sp = session_params();
    sp.adaptive_resend = 1;
    start(&sp);
    const int64_t t0 = net.now;
    assert_int_equal(sim_session_run(&ses), SIM_SESSION_FINISHED);
    assert_the_driven_run();
    assert_true(ses.link.resends > driven.last_seq / 4);
    /* every step: a round trip of ~0.1 ms, and the re-sends at ~0.15-2.4 ms each */
    const double per_step_us = (double)(net.now - t0) / (double)driven.last_seq;
    assert_true(per_step_us < 1000);
    /* the same network with the fixed 5 ms: several times slower */
    net_reset();
    net.delay_us = 40;
    net.jitter_us = 20;
    net.drop_permille = 100;
    rng_seed(&net.net_rng, 11);
    sp.adaptive_resend = 0;
    start(&sp);
    const int64_t t1 = net.now;
    assert_int_equal(sim_session_run(&ses), SIM_SESSION_FINISHED);
    assert_the_driven_run();
    assert_true((double)(net.now - t1) / (double)driven.last_seq > 3 * per_step_us);
}

/* 20 ms each way (netem's delay on loopback, which this kernel lacks), up
 * to 1 ms of jitter, 10% lost: the timer finds the 40 ms round trip from
 * its 5 ms start (Karn: no sample while every step is re-sent) and fewer
 * than 1% of the re-sends are spurious (seeds 5 to 9 of the drops and
 * jitter: 10 of 816, 2 of 848, 5 of 809, 5 of 848, 6 of 777: 0.7% of all,
 * one seed over 1%; seed 7 here). */
static void test_the_adaptive_timer_on_a_20_ms_link_sends_few_spurious_re_sends(void **state)
{
    net.delay_us = 20 * MS;
    net.jitter_us = 1 * MS;
    net.drop_permille = 100;
    rng_seed(&net.net_rng, 7);
    sim_session_params_t sp = session_params();
    sp.adaptive_resend = 1;
    sp.link.timeout_us = 30 * S; /* a few losses in a row back the timer off to seconds */
    start(&sp);
    assert_int_equal(sim_session_run(&ses), SIM_SESSION_FINISHED);
    assert_the_driven_run();
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) {
        assert_true(ses.rto[r].srtt_us > 40 * MS && ses.rto[r].srtt_us < 42 * MS);
        assert_true(ses.rto[r].min_rtt_us >= 40 * MS);
    }
    assert_true(ses.link.resends > 50);
    assert_true(ses.spurious_resends * 100 < ses.link.resends);
    /* The fixed 5 ms interval on the same link: most of its re-sends are spurious. */
    const int64_t adaptive_resends = ses.link.resends;
    net_reset();
    net.delay_us = 20 * MS;
    net.jitter_us = 1 * MS;
    net.drop_permille = 100;
    rng_seed(&net.net_rng, 7);
    sp.adaptive_resend = 0;
    start(&sp);
    assert_int_equal(sim_session_run(&ses), SIM_SESSION_FINISHED);
    assert_the_driven_run();
    assert_true(ses.link.resends > 4 * adaptive_resends);
    assert_int_equal(ses.rto[0].samples, 0); /* every step re-sent before its answer: Karn allows no sample */
}

/* A robot that comes up 203 ms late: its hello forgets the backoff of the
 * first step, which is re-sent at once (not when the backed-off timer, 10
 * ms, is due). */
static void test_a_hello_brings_the_first_step_at_once(void **state)
{
    net.robot1_up_at = 1 * S + 203 * MS;
    sim_session_params_t sp = session_params();
    sp.adaptive_resend = 1;
    start(&sp);
    assert_int_equal(sim_session_run(&ses), SIM_SESSION_FINISHED);
    assert_the_driven_run();
    assert_true(net.robot1_hello_sent);
    /* step 1 waited for robot 1 the 203 ms and the hello's handling (10 us a message), not up to 10 ms more */
    assert_true(ses.link.longest_wait_us[1] >= 203 * MS);
    assert_true(ses.link.longest_wait_us[1] < 203 * MS + 1 * MS);
}

static void test_duplicate_contradicting_and_garbage_answers_do_not_count(void **state)
{
    net.noisy = 1;
    const sim_session_params_t sp = session_params();
    start(&sp);
    assert_int_equal(sim_session_run(&ses), SIM_SESSION_FINISHED);
    assert_the_driven_run();
    const int64_t steps = driven.last_seq;
    assert_int_equal(ses.link.dropped_undecodable, steps);
    assert_int_equal(ses.link.dropped_foreign, 2 * steps);     /* other run id, unknown robot id */
    assert_int_equal(ses.link.dropped_bad_action, steps);
    assert_true(ses.link.dropped_stale >= steps);               /* the future ones; stale ones too after step 1 */
    assert_int_equal(ses.link.resends, 0);
}

static void test_a_silent_robot_ends_the_run_after_the_timeout(void **state)
{
    net.silent_robot = 1;
    net.silent_from = 30;
    const sim_session_params_t sp = session_params();
    start(&sp);
    assert_int_equal(sim_session_run(&ses), SIM_SESSION_SILENT);
    assert_int_equal(ses.link.silent_robot, 1);
    assert_true(ses.link.silent_us > 2 * S);
    assert_true(ses.link.resends >= 2 * S / (5 * MS) - 1); /* re-sent all along */
    char expected[200];
    snprintf(expected, sizeof expected, "robot 1 silent for %.1f s at step 30 (trial %u); run aborted",
             (double)ses.link.silent_us / 1e6, run.trials_done + 1);
    assert_string_equal(ses.abort_reason, expected);
    assert_int_equal(run.steps_total, 29); /* steps 1 .. 29 learnt, 30 not */
    /* the goodbye: step 31, SHUTDOWN, three times, after step 30 */
    assert_goodbye(3, 31);
    assert_int_equal(net.last[3].seq, 30);
    assert_false(net.last[3].flags & APQ_FLAG_SHUTDOWN);
    assert_true(ses.wall_s > 2.0);
}

static void test_a_robot_that_never_comes_up_ends_the_run_after_the_startup_timeout(void **state)
{
    net.silent_robot = 0;
    net.silent_from = 1;
    const sim_session_params_t sp = session_params();
    start(&sp);
    assert_int_equal(sim_session_run(&ses), SIM_SESSION_SILENT);
    assert_int_equal(ses.link.silent_robot, 0);
    assert_true(ses.link.silent_us > 30 * S && ses.link.silent_us < 31 * S); /* the startup timeout, not 2 s */
    char expected[200];
    snprintf(expected, sizeof expected, "robot 0 silent for %.1f s at step 1 (trial 1); run aborted",
             (double)ses.link.silent_us / 1e6);
    assert_string_equal(ses.abort_reason, expected);
    assert_int_equal(run.steps_total, 0);
    assert_goodbye(3, 2);
}

static void test_a_robot_built_for_another_world_is_refused(void **state)
{
    net.wrong_rom_robot = 1;
    const sim_session_params_t sp = session_params();
    start(&sp);
    assert_int_equal(sim_session_run(&ses), SIM_SESSION_REFUSED);
    assert_int_equal(ses.link.refused_robot, 1);
    const char *prefix = "refusing a robot built for another world: robot 1";
    assert_memory_equal(ses.abort_reason, prefix, strlen(prefix));
    assert_int_equal(run.steps_total, 0);
    /* step 1 once more (a late robot learns the world from it), then three SHUTDOWN steps 2 */
    assert_goodbye(3, 2);
    assert_int_equal(net.last[3].seq, 1);
    assert_false(net.last[3].flags & APQ_FLAG_SHUTDOWN);
    assert_int_equal(net.last[4].seq, 1);
}

static void test_a_failed_transport_ends_the_run(void **state)
{
    net.fail_wait_from = 3;
    const sim_session_params_t sp = session_params();
    start(&sp);
    assert_int_equal(sim_session_run(&ses), SIM_SESSION_TRANSPORT);
    assert_string_equal(ses.abort_reason, "fake receive failed");
    assert_int_equal(run.steps_total, 2);
    assert_goodbye(3, 4);
}

static void test_a_stop_request_ends_the_run(void **state)
{
    net.stop_from = 4;
    const sim_session_params_t sp = session_params();
    start(&sp);
    assert_int_equal(sim_session_run(&ses), SIM_SESSION_STOPPED);
    assert_string_equal(ses.abort_reason, "stopped by a signal");
    assert_int_equal(run.steps_total, 3);
    assert_goodbye(3, 5);
}

static void test_a_failed_record_ends_the_run(void **state)
{
    net.records_fail_after = 2;
    const sim_session_params_t sp = session_params();
    start(&sp);
    assert_int_equal(sim_session_run(&ses), SIM_SESSION_RECORDS);
    assert_string_equal(ses.abort_reason, "the fake records failed");
    assert_int_equal(net.trials_n, 2);
    assert_int_equal(run.trials_done, 2);
    assert_driven_trials(2);
    assert_goodbye(3, ses.link.seq);
}

static void test_samples_and_progress_lines_come_on_their_timers(void **state)
{
    sim_session_params_t sp = session_params();
    sp.sample_us = 2 * MS;
    sp.progress_us = 10 * MS;
    sp.progress = tmpfile();
    assert_non_null(sp.progress);
    start(&sp);
    assert_int_equal(sim_session_run(&ses), SIM_SESSION_FINISHED);
    assert_the_driven_run();
    /* each step takes the fake clock 30 us (three messages) */
    assert_true(net.samples_n >= 3 && net.samples_n <= 64);
    for (int i = 1; i < net.samples_n - 1; i++) {
        assert_true(net.sample_at[i] - net.sample_at[i - 1] >= 2e-3 - 1e-9);
    }
    assert_true(net.sample_at[net.samples_n - 1] >= ses.wall_s); /* the last one at the very end */
    rewind(sp.progress);
    char line[200];
    int lines = 0;
    while (fgets(line, sizeof line, sp.progress)) {
        assert_memory_equal(line, "sim: trial ", 11);
        assert_non_null(strstr(line, " steps/s\n"));
        lines++;
    }
    fclose(sp.progress);
    assert_true(lines >= 1 && lines <= net.samples_n);
}

/* Every query answered as the batch oracle answers it, and the run the
 * driven one: the same trials and Q checksums, the queries in the link's seq
 * and the robots' answered steps only, numbered as sim_drive_query numbers them. */
static void assert_the_driven_run_with_queries(void)
{
    assert_false(net.query_failed);
    assert_int_equal(net.evals_queried, EVALS);
    assert_int_equal(ses.query_steps, EVALS * STATES);
    assert_int_equal(ses.link.seq, oracle.last_seq);
    assert_int_equal(net.trials_n, driven.trials_n);
    assert_driven_trials(driven.trials_n);
    for (int i = 0; i < net.trials_n; i++) { assert_int_equal(net.trial_seq[i], oracle.trial_seq[i]); }
    assert_int_equal(net.evals_n, driven.evals_n);
    assert_int_equal(run.steps_total, driven.steps_total); /* no query in it */
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) {
        assert_int_equal(apq_q_checksum(&agents[r]), driven.q_checksum[r]);
        assert_int_equal(robot_link[r].answered, (uint64_t)oracle.last_seq);
    }
    assert_null(ses.abort_reason);
}

static void test_policy_queries_get_the_batch_oracles_answers_and_change_no_learning(void **state)
{
    const sim_session_params_t sp = session_params();
    start_querying(&sp);
    assert_int_equal(sim_session_run(&ses), SIM_SESSION_FINISHED);
    assert_the_driven_run_with_queries();
    assert_int_equal(ses.link.resends, 0);
    assert_int_equal(ses.query_resends, 0);
    assert_goodbye(1, oracle.last_seq);
}

static void test_the_policy_log_of_the_queries_is_the_batch_runners(void **state)
{
    net.use_policy_write = 1;
    const sim_session_params_t sp = session_params();
    start_querying(&sp);
    assert_int_equal(sim_session_run(&ses), SIM_SESSION_FINISHED);
    assert_the_driven_run_with_queries();
    for (int e = 0; e < EVALS; e++) { assert_int_equal(net.policy_hash[e], oracle.hash[e]); }
}

static void test_a_lost_query_step_is_sent_again_and_answered_once(void **state)
{
    net.lose_query = 7;
    net.noisy = 1;
    const sim_session_params_t sp = session_params();
    start_querying(&sp);
    assert_int_equal(sim_session_run(&ses), SIM_SESSION_FINISHED);
    assert_the_driven_run_with_queries();
    assert_int_equal(net.publications_of_lost, 2);
    assert_int_equal(ses.link.resends, 1);
    assert_int_equal(ses.query_resends, 1);
    assert_int_equal(net.publications, oracle.last_seq + 1);
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) { assert_int_equal(robot_link[r].duplicates, 0); }
}

static void test_a_robot_silent_in_a_query_ends_the_run(void **state)
{
    net.silent_query = 10;
    const sim_session_params_t sp = session_params();
    start_querying(&sp);
    assert_int_equal(sim_session_run(&ses), SIM_SESSION_SILENT);
    assert_true(net.query_failed);
    assert_int_equal(ses.query_status, SIM_SESSION_SILENT);
    assert_int_equal(ses.link.silent_robot, 1);
    assert_int_equal(ses.query_steps, 9);
    assert_int_equal(net.evals_n, 0); /* the evaluation's record is not made */
    char expected[200];
    snprintf(expected, sizeof expected, "robot 1 silent for %.1f s at step %" PRId64 " (trial %u); run aborted",
             (double)ses.link.silent_us / 1e6, net.silent_from, run.trials_done + 1);
    assert_string_equal(ses.abort_reason, expected);
    assert_goodbye(3, net.silent_from + 1);
    /* after the run ended, the oracle has no answer */
    uint8_t a[APQ_NUM_ROBOTS];
    assert_int_equal(sim_session_policy(&ses, 1, a), -1);
}

static void test_policy_states_are_the_distinct_free_cells(void **state)
{
    sim_map_t m;
    sim_map_error_t err;
    assert_int_equal(sim_map_parse("A#a\nB.b\n", 8, "w.map", &m, &err), SIM_MAP_OK);
    uint32_t js = UINT32_MAX, n = 0, prev = 0;
    while (sim_policy_next_state(&m, &js)) {
        const uint32_t p0 = js / 6, p1 = js % 6;
        assert_true(p0 != p1 && p0 != 1 && p1 != 1);
        assert_true(n == 0 || js > prev);
        prev = js;
        n++;
    }
    assert_int_equal(n, 5 * 4);
    uint32_t st = UINT32_MAX;
    n = 0;
    while (sim_policy_next_state(&map, &st)) { n++; }
    assert_int_equal(n, sim_run_states_total(&world));
    assert_int_equal(n, STATES);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_a_clean_run_is_the_driven_run, reset),
        cmocka_unit_test_setup(test_a_lost_step_is_sent_again_and_learnt_once, reset),
        cmocka_unit_test_setup(test_the_adaptive_timer_measures_the_round_trips, reset),
        cmocka_unit_test_setup(test_the_adaptive_timer_repairs_losses_within_a_few_round_trips, reset),
        cmocka_unit_test_setup(test_the_adaptive_timer_on_a_20_ms_link_sends_few_spurious_re_sends, reset),
        cmocka_unit_test_setup(test_a_hello_brings_the_first_step_at_once, reset),
        cmocka_unit_test_setup(test_duplicate_contradicting_and_garbage_answers_do_not_count, reset),
        cmocka_unit_test_setup(test_a_silent_robot_ends_the_run_after_the_timeout, reset),
        cmocka_unit_test_setup(test_a_robot_that_never_comes_up_ends_the_run_after_the_startup_timeout, reset),
        cmocka_unit_test_setup(test_a_robot_built_for_another_world_is_refused, reset),
        cmocka_unit_test_setup(test_a_failed_transport_ends_the_run, reset),
        cmocka_unit_test_setup(test_a_stop_request_ends_the_run, reset),
        cmocka_unit_test_setup(test_a_failed_record_ends_the_run, reset),
        cmocka_unit_test_setup(test_samples_and_progress_lines_come_on_their_timers, reset),
        cmocka_unit_test_setup(test_policy_queries_get_the_batch_oracles_answers_and_change_no_learning, reset),
        cmocka_unit_test_setup(test_the_policy_log_of_the_queries_is_the_batch_runners, reset),
        cmocka_unit_test_setup(test_a_lost_query_step_is_sent_again_and_answered_once, reset),
        cmocka_unit_test_setup(test_a_robot_silent_in_a_query_ends_the_run, reset),
        cmocka_unit_test_setup(test_policy_states_are_the_distinct_free_cells, reset),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
