/* test_msgs.c - the LCM messages (lcmtypes/ *.lcm files, generated C in
 * build/lcmtypes/c): encode/decode round trips of every type with every
 * field compared, and decoding of truncated or garbage buffers failing
 * cleanly (a negative return, no crash).
 *
 * Besides the explicit field comparisons, every round trip re-encodes the
 * decoded message and compares the bytes: the decoded struct starts zeroed
 * while the original is filled with a 0xA5 pattern first, so a field this
 * file does not name (one added to a .lcm file later) is covered too. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "apq_action_t.h"
#include "apq_eval_t.h"
#include "apq_robot_report_t.h"
#include "apq_run_t.h"
#include "apq_sample_t.h"
#include "apq_step_t.h"
#include "apq_trial_t.h"
#include "apq.h"
#include "apq_types.h"
#include "rng.h"

#define BUF_MAX 4096
static uint8_t buf[BUF_MAX], buf2[BUF_MAX];

/* ---- a uniform view of the generated codecs ---------------------------------------- */

typedef struct {
    const char *name;
    size_t struct_size;
    int (*enc)(void *b, int off, int max, const void *m);
    int (*dec)(const void *b, int off, int max, void *m);
    int (*size)(const void *m);
    int (*cleanup)(void *m);
    void (*fill)(void *m);       /* a sample message */
    int has_strings;
} codec_t;

#define CODEC_FUNCS(T)                                                                                     \
    static int T##_enc(void *b, int off, int max, const void *m) { return T##_encode(b, off, max, m); }    \
    static int T##_dec(const void *b, int off, int max, void *m) { return T##_decode(b, off, max, m); }    \
    static int T##_sz(const void *m) { return T##_encoded_size(m); }                                      \
    static int T##_clean(void *m) { return T##_decode_cleanup(m); }

CODEC_FUNCS(apq_action_t)
CODEC_FUNCS(apq_eval_t)
CODEC_FUNCS(apq_robot_report_t)
CODEC_FUNCS(apq_run_t)
CODEC_FUNCS(apq_sample_t)
CODEC_FUNCS(apq_step_t)
CODEC_FUNCS(apq_trial_t)

static char run_message[] = "run aborted: robot 1 timed out (\xc3\xa9t\xc3\xa9) \"quoted\"";
static char run_map_name[] = "23x23";

static void fill_action(void *m)
{
    apq_action_t *a = m;
    memset(a, 0xA5, sizeof *a);
    a->run_id = INT64_C(0x123456789abcdef0);
    a->seq = INT64_MAX;
    a->robot_id = 1;
    a->action = APQ_ACTION_T_ACTION_NONE;
    a->rom_gamma_q16 = 62259;
    a->rom_success_q16 = INT32_MAX;
    a->rom_reward_step_q16 = INT32_MIN;
}

static void fill_step(void *m)
{
    apq_step_t *s = m;
    memset(s, 0xA5, sizeof *s);
    s->run_id = -7;
    s->seq = INT64_C(1) << 40;
    s->map_hash = (int32_t)0x164a7d03;
    s->trial = 2147483647;
    s->mode = APQ_STEP_T_MODE_EVAL;
    s->flags = APQ_STEP_T_FLAG_TRIAL_END | APQ_STEP_T_FLAG_GOAL;
    s->num_robots = 4;
    s->pos[0] = 528;
    s->pos[1] = -1;
    s->pos[2] = 7;
    s->pos[3] = INT16_MAX;
    s->last_action[0] = APQ_ACTION_T_ACTION_E;
    s->last_action[1] = -128;
    s->last_action[2] = APQ_ACTION_T_ACTION_N;
    s->last_action[3] = 127;
    s->reward_q16[0] = -2621;
    s->reward_q16[1] = INT32_MIN;
    s->reward_q16[2] = -6554;
    s->reward_q16[3] = INT32_MAX;
    s->gamma_q16 = 62259;
    s->success_q16 = 0;
    s->reward_step_q16 = -2621;
}

static void fill_eval(void *m)
{
    apq_eval_t *e = m;
    memset(e, 0xA5, sizeof *e);
    e->run_id = INT64_MIN;
    e->after_trial = 250000;
    e->solved = 1;
    e->num_robots = 3;
    e->arrival_step[0] = 4;
    e->arrival_step[1] = -1;
    e->shortest[0] = 4;
    e->shortest[1] = 6;
    e->collisions = 3;
    e->final_pos[0] = 8;
    e->final_pos[1] = 32767;
    e->converged_trial = -1;
    e->solved_streak = 12;
    e->steps = 28;
    e->cap = 28;
    e->arrival_sum = -1;
    e->optimal_sum = 13;
    e->optimal_makespan = INT32_MAX;
}

static void fill_trial(void *m)
{
    apq_trial_t *t = m;
    memset(t, 0xA5, sizeof *t);
    t->run_id = 99;
    t->trial = 1;
    t->steps = 2000;
    t->success = 0;
    t->collisions = -5;
    t->states_explored = 279312;
    t->num_robots = 2;
    t->reward_sum_q16[0] = -5242000;
    t->reward_sum_q16[1] = INT64_MIN + 1;
    t->seq = 123456789012345;
}

static void fill_report(void *m)
{
    apq_robot_report_t *r = m;
    memset(r, 0xA5, sizeof *r);
    r->run_id = 1;
    r->seq = 2;
    r->robot_id = 0;
    r->init = APQ_ROBOT_REPORT_T_INIT_INFORMED;
    r->q_checksum = 0xdeadbeefu;
    r->updates = 3;
    r->steps_answered = 4;
    r->duplicates = 5;
    r->dropped_undecodable = 6;
    r->dropped_foreign = 7;
    r->dropped_stale = 8;
    r->alpha0_q16 = 32768;
    r->epsilon0_q16 = 6554;
    r->gamma_q16 = 62259;
    r->alpha_decay_trials = 2000;
    r->epsilon_decay_trials = 500;
    r->history_len = 8;
    r->sample_len = -4;
    r->seed = INT64_C(-0x5a5a5a5a5a5a5a5a);
    r->store = APQ_ROBOT_REPORT_T_STORE_SPARSE;
    r->store_capacity = 512;
    r->store_used = 511;
    r->skipped_updates = INT64_C(0x123456789);
    r->agent_bytes = 36432;
    r->value_capacity = 65536;
    r->values_used = -1;
}

static void fill_run(void *m)
{
    apq_run_t *r = m;
    memset(r, 0xA5, sizeof *r);
    r->run_id = 42;
    r->status = APQ_RUN_T_STATUS_ABORTED;
    r->message = run_message;
    r->map_name = run_map_name;
    r->map_hash = -123;
    r->num_robots = 4;
    r->width = 23;
    r->height = 23;
    r->seed = 7;
    r->trials_requested = 400000;
    r->eval_every = 50;
    r->step_cap = 2000;
    r->stop_when_converged = 3;
    r->success_prob = 0.9;
    r->footprint = 0.4;
    r->reward_step_q16 = -2621;
    r->reward_collision_q16 = -6554;
    r->reward_mistime_q16 = -9830;
    r->trials_done = 399999;
    r->steps_total = INT64_C(123456789012);
    r->states_explored = 10000;
    r->states_total = INT64_C(78310985281); /* 529^4 */
    r->converged_trial = -1;
    r->resends = 11;
    r->dropped_undecodable = 12;
    r->dropped_foreign = 13;
    r->dropped_stale = 14;
    r->wall_seconds = 1234.5678e-3;
    for (int i = 0; i < APQ_MAX_ROBOTS; i++) {
        r->store[i] = i ? APQ_RUN_T_STORE_UNKNOWN : APQ_ROBOT_REPORT_T_STORE_DENSE;
        r->store_capacity[i] = 279841 + i;
        r->store_used[i] = 212 - i;
        r->skipped_updates[i] = INT64_C(1) << (33 + i);
    }
}

static void fill_sample(void *m)
{
    apq_sample_t *p = m;
    memset(p, 0xA5, sizeof *p);
    p->run_id = INT64_C(0x0123456789abcdef);
    p->sample_seq = 77;
    p->map_hash = (int32_t)0x9e3779b9u;
    p->trial = 19999;
    p->trials_requested = 20000;
    p->mode = APQ_STEP_T_MODE_EVAL;
    p->trial_step = 1999;
    p->num_robots = 3;
    p->pos[0] = 528;
    p->pos[1] = 0;
    p->pos[2] = 24;
    p->pos[3] = 0;
    p->steps_total = INT64_C(123456789012);
    p->states_explored = 279311;
    p->steps_per_s = 15467.25;
    p->elapsed_s = 12.5;
    p->resends = -1;
}

#define CODEC(T, fillfn, strings) \
    {#T, sizeof(T), T##_enc, T##_dec, T##_sz, T##_clean, fillfn, strings}

static const codec_t codecs[] = {
    CODEC(apq_action_t, fill_action, 0), CODEC(apq_step_t, fill_step, 0),
    CODEC(apq_eval_t, fill_eval, 0),     CODEC(apq_trial_t, fill_trial, 0),
    CODEC(apq_robot_report_t, fill_report, 0), CODEC(apq_run_t, fill_run, 1),
    CODEC(apq_sample_t, fill_sample, 0),
};
#define NUM_CODECS (sizeof codecs / sizeof codecs[0])

static union {
    apq_action_t a; apq_step_t s; apq_eval_t e; apq_trial_t t; apq_robot_report_t r; apq_run_t u; apq_sample_t p;
} msg_in, msg_out;

/* Free what a failed run_t decode may have allocated (out starts zeroed). */
static void release_failed(const codec_t *c, void *out)
{
    if (c->has_strings) {
        apq_run_t *r = out;
        free(r->message);
        free(r->map_name);
        r->message = r->map_name = NULL;
    }
}

/* Encode c's sample into buf; returns the size. */
static int encode_sample(const codec_t *c)
{
    c->fill(&msg_in);
    int size = c->size(&msg_in);
    assert_true(size > 8 && size <= BUF_MAX);
    assert_int_equal(c->enc(buf, 0, BUF_MAX, &msg_in), size);
    return size;
}

/* Decode buf into msg_out, check the size and that re-encoding gives the
 * same bytes. The caller compares fields, then cleans up. */
static void decode_and_reencode(const codec_t *c, int size)
{
    memset(&msg_out, 0, sizeof msg_out);
    assert_int_equal(c->dec(buf, 0, size, &msg_out), size);
    assert_int_equal(c->size(&msg_out), size);
    memset(buf2, 0, sizeof buf2);
    assert_int_equal(c->enc(buf2, 0, BUF_MAX, &msg_out), size);
    assert_memory_equal(buf, buf2, (size_t)size);
}

/* ---- round trips, field by field ------------------------------------------------------ */

static void test_action_round_trip(void **state)
{
    const codec_t *c = &codecs[0];
    int size = encode_sample(c);
    assert_int_equal(size, 8 + 8 + 8 + 1 + 1 + 3 * 4); /* fingerprint + fields */
    decode_and_reencode(c, size);
    const apq_action_t *i = &msg_in.a, *o = &msg_out.a;
    assert_true(o->run_id == i->run_id);
    assert_true(o->seq == i->seq);
    assert_int_equal(o->robot_id, i->robot_id);
    assert_int_equal(o->action, i->action);
    assert_int_equal(o->rom_gamma_q16, i->rom_gamma_q16);
    assert_int_equal(o->rom_success_q16, i->rom_success_q16);
    assert_int_equal(o->rom_reward_step_q16, i->rom_reward_step_q16);
    /* the constants agree with the firmware's */
    assert_int_equal(APQ_ACTION_T_ACTION_N, APQ_ACTION_N);
    assert_int_equal(APQ_ACTION_T_ACTION_S, APQ_ACTION_S);
    assert_int_equal(APQ_ACTION_T_ACTION_W, APQ_ACTION_W);
    assert_int_equal(APQ_ACTION_T_ACTION_E, APQ_ACTION_E);
    assert_int_equal(APQ_ACTION_T_ACTION_NONE, APQ_ACTION_NONE);
    c->cleanup(&msg_out);
}

static void test_step_round_trip(void **state)
{
    const codec_t *c = &codecs[1];
    int size = encode_sample(c);
    assert_int_equal(size, 8 + 8 + 8 + 4 + 4 + 1 + 1 + 1 + 4 * 2 + 4 * 1 + 4 * 4 + 3 * 4);
    decode_and_reencode(c, size);
    const apq_step_t *i = &msg_in.s, *o = &msg_out.s;
    assert_true(o->run_id == i->run_id);
    assert_true(o->seq == i->seq);
    assert_int_equal(o->map_hash, i->map_hash);
    assert_int_equal(o->trial, i->trial);
    assert_int_equal(o->mode, i->mode);
    assert_int_equal(o->flags, i->flags);
    assert_int_equal(o->num_robots, i->num_robots);
    for (int k = 0; k < APQ_MAX_ROBOTS; k++) {
        assert_int_equal(o->pos[k], i->pos[k]);
        assert_int_equal(o->last_action[k], i->last_action[k]);
        assert_int_equal(o->reward_q16[k], i->reward_q16[k]);
    }
    assert_int_equal(o->gamma_q16, i->gamma_q16);
    assert_int_equal(o->success_q16, i->success_q16);
    assert_int_equal(o->reward_step_q16, i->reward_step_q16);
    assert_int_equal(APQ_STEP_T_MODE_LEARN, APQ_MODE_LEARN);
    assert_int_equal(APQ_STEP_T_MODE_EVAL, APQ_MODE_EVAL);
    assert_int_equal(APQ_STEP_T_FLAG_TRIAL_START, APQ_FLAG_TRIAL_START);
    assert_int_equal(APQ_STEP_T_FLAG_TRIAL_END, APQ_FLAG_TRIAL_END);
    assert_int_equal(APQ_STEP_T_FLAG_GOAL, APQ_FLAG_GOAL);
    assert_int_equal(APQ_STEP_T_FLAG_SHUTDOWN, APQ_FLAG_SHUTDOWN);
    assert_int_equal(APQ_STEP_T_FLAG_QUERY, APQ_FLAG_QUERY);
    c->cleanup(&msg_out);
    /* at an offset, with a tight maxlen */
    assert_int_equal(apq_step_t_encode(buf, 5, size, &msg_in.s), size);
    assert_true(apq_step_t_encode(buf, 5, size - 1, &msg_in.s) < 0);
    memset(&msg_out, 0, sizeof msg_out);
    assert_int_equal(apq_step_t_decode(buf, 5, size, &msg_out.s), size);
    assert_int_equal(msg_out.s.reward_q16[1], INT32_MIN);
    assert_int_equal(msg_out.s.reward_q16[3], INT32_MAX);
}

static void test_eval_round_trip(void **state)
{
    const codec_t *c = &codecs[2];
    int size = encode_sample(c);
    decode_and_reencode(c, size);
    const apq_eval_t *i = &msg_in.e, *o = &msg_out.e;
    assert_true(o->run_id == i->run_id);
    assert_int_equal(o->after_trial, i->after_trial);
    assert_int_equal(o->solved, i->solved);
    assert_int_equal(o->num_robots, i->num_robots);
    for (int k = 0; k < APQ_MAX_ROBOTS; k++) {
        assert_int_equal(o->arrival_step[k], i->arrival_step[k]);
        assert_int_equal(o->shortest[k], i->shortest[k]);
        assert_int_equal(o->final_pos[k], i->final_pos[k]);
    }
    assert_int_equal(o->collisions, i->collisions);
    assert_int_equal(o->converged_trial, i->converged_trial);
    assert_int_equal(o->solved_streak, i->solved_streak);
    assert_int_equal(o->steps, i->steps);
    assert_int_equal(o->cap, i->cap);
    assert_int_equal(o->arrival_sum, i->arrival_sum);
    assert_int_equal(o->optimal_sum, i->optimal_sum);
    assert_int_equal(o->optimal_makespan, i->optimal_makespan);
    c->cleanup(&msg_out);
}

static void test_trial_round_trip(void **state)
{
    const codec_t *c = &codecs[3];
    int size = encode_sample(c);
    decode_and_reencode(c, size);
    const apq_trial_t *i = &msg_in.t, *o = &msg_out.t;
    assert_true(o->run_id == i->run_id);
    assert_int_equal(o->trial, i->trial);
    assert_int_equal(o->steps, i->steps);
    assert_int_equal(o->success, i->success);
    assert_int_equal(o->collisions, i->collisions);
    assert_int_equal(o->states_explored, i->states_explored);
    assert_true(o->reward_sum_q16[0] == i->reward_sum_q16[0]);
    assert_true(o->reward_sum_q16[1] == i->reward_sum_q16[1]);
    assert_true(o->seq == i->seq);
    c->cleanup(&msg_out);
}

static void test_robot_report_round_trip(void **state)
{
    const codec_t *c = &codecs[4];
    int size = encode_sample(c);
    decode_and_reencode(c, size);
    const apq_robot_report_t *i = &msg_in.r, *o = &msg_out.r;
    assert_true(o->run_id == i->run_id);
    assert_true(o->seq == i->seq);
    assert_int_equal(o->robot_id, i->robot_id);
    assert_int_equal(o->init, i->init);
    assert_true(o->q_checksum == i->q_checksum);
    assert_true(o->updates == i->updates);
    assert_true(o->steps_answered == i->steps_answered);
    assert_true(o->duplicates == i->duplicates);
    assert_true(o->dropped_undecodable == i->dropped_undecodable);
    assert_true(o->dropped_foreign == i->dropped_foreign);
    assert_true(o->dropped_stale == i->dropped_stale);
    assert_int_equal(o->alpha0_q16, i->alpha0_q16);
    assert_int_equal(o->epsilon0_q16, i->epsilon0_q16);
    assert_int_equal(o->gamma_q16, i->gamma_q16);
    assert_int_equal(o->alpha_decay_trials, i->alpha_decay_trials);
    assert_int_equal(o->epsilon_decay_trials, i->epsilon_decay_trials);
    assert_int_equal(o->history_len, i->history_len);
    assert_int_equal(o->sample_len, i->sample_len);
    assert_true(o->seed == i->seed);
    assert_int_equal(o->store, i->store);
    assert_int_equal(o->store_capacity, i->store_capacity);
    assert_int_equal(o->store_used, i->store_used);
    assert_true(o->skipped_updates == i->skipped_updates);
    assert_true(o->agent_bytes == i->agent_bytes);
    assert_int_equal(o->value_capacity, i->value_capacity);
    assert_int_equal(o->values_used, i->values_used);
    assert_int_equal(APQ_ROBOT_REPORT_T_STORE_VALUES, APQ_STORE_VALUES);
    c->cleanup(&msg_out);
}

static void test_run_round_trip(void **state)
{
    const codec_t *c = &codecs[5];
    int size = encode_sample(c);
    decode_and_reencode(c, size);
    const apq_run_t *i = &msg_in.u, *o = &msg_out.u;
    assert_true(o->run_id == i->run_id);
    assert_int_equal(o->status, i->status);
    assert_non_null(o->message);
    assert_true(o->message != i->message); /* decoded into its own memory */
    assert_string_equal(o->message, i->message);
    assert_string_equal(o->map_name, i->map_name);
    assert_int_equal(o->map_hash, i->map_hash);
    assert_int_equal(o->num_robots, i->num_robots);
    assert_int_equal(o->width, i->width);
    assert_int_equal(o->height, i->height);
    assert_true(o->seed == i->seed);
    assert_int_equal(o->trials_requested, i->trials_requested);
    assert_int_equal(o->eval_every, i->eval_every);
    assert_int_equal(o->step_cap, i->step_cap);
    assert_int_equal(o->stop_when_converged, i->stop_when_converged);
    assert_memory_equal(&o->success_prob, &i->success_prob, sizeof(double));
    assert_memory_equal(&o->footprint, &i->footprint, sizeof(double));
    assert_int_equal(o->reward_step_q16, i->reward_step_q16);
    assert_int_equal(o->reward_collision_q16, i->reward_collision_q16);
    assert_int_equal(o->reward_mistime_q16, i->reward_mistime_q16);
    assert_int_equal(o->trials_done, i->trials_done);
    assert_true(o->steps_total == i->steps_total);
    assert_int_equal(o->states_explored, i->states_explored);
    assert_true(o->states_total == i->states_total);
    assert_int_equal(o->converged_trial, i->converged_trial);
    assert_true(o->resends == i->resends);
    assert_true(o->dropped_undecodable == i->dropped_undecodable);
    assert_true(o->dropped_foreign == i->dropped_foreign);
    assert_true(o->dropped_stale == i->dropped_stale);
    assert_memory_equal(&o->wall_seconds, &i->wall_seconds, sizeof(double));
    for (int r = 0; r < APQ_MAX_ROBOTS; r++) {
        assert_int_equal(o->store[r], i->store[r]);
        assert_int_equal(o->store_capacity[r], i->store_capacity[r]);
        assert_int_equal(o->store_used[r], i->store_used[r]);
        assert_true(o->skipped_updates[r] == i->skipped_updates[r]);
    }
    c->cleanup(&msg_out);
    /* empty strings round-trip too */
    fill_run(&msg_in);
    msg_in.u.message = (char *)"";
    int n = apq_run_t_encode(buf, 0, BUF_MAX, &msg_in.u);
    assert_int_equal(n, apq_run_t_encoded_size(&msg_in.u));
    memset(&msg_out, 0, sizeof msg_out);
    assert_int_equal(apq_run_t_decode(buf, 0, n, &msg_out.u), n);
    assert_string_equal(msg_out.u.message, "");
    assert_string_equal(msg_out.u.map_name, "23x23");
    apq_run_t_decode_cleanup(&msg_out.u);
}

/* ---- broken input ------------------------------------------------------------------------ */

static void test_truncated_buffers_fail(void **state)
{
    for (size_t k = 0; k < NUM_CODECS; k++) {
        const codec_t *c = &codecs[k];
        int size = encode_sample(c);
        for (int len = 0; len < size; len++) {
            memset(&msg_out, 0, sizeof msg_out);
            int r = c->dec(buf, 0, len, &msg_out);
            if (r >= 0) {
                print_error("%s: decoding %d of %d bytes returned %d\n", c->name, len, size, r);
                fail();
            }
            release_failed(c, &msg_out);
        }
        /* and encoding into a short buffer fails as well */
        for (int len = 0; len < size; len++) { assert_true(c->enc(buf2, 0, len, &msg_in) < 0); }
    }
}

static void test_wrong_fingerprint_fails(void **state)
{
    for (size_t k = 0; k < NUM_CODECS; k++) {
        const codec_t *c = &codecs[k];
        int size = encode_sample(c);
        /* any bit of the 8-byte fingerprint */
        for (int bit = 0; bit < 64; bit++) {
            buf[bit / 8] ^= (uint8_t)(1u << (bit % 8));
            memset(&msg_out, 0, sizeof msg_out);
            assert_true(c->dec(buf, 0, size, &msg_out) < 0);
            release_failed(c, &msg_out);
            buf[bit / 8] ^= (uint8_t)(1u << (bit % 8));
        }
        /* another type's message */
        for (size_t other = 0; other < NUM_CODECS; other++) {
            if (other == k) { continue; }
            int osize = encode_sample(&codecs[other]);
            memset(&msg_out, 0, sizeof msg_out);
            assert_true(c->dec(buf, 0, osize, &msg_out) < 0);
            release_failed(c, &msg_out);
        }
    }
}

static void test_random_garbage_fails(void **state)
{
    rng_t r;
    rng_seed(&r, 31337);
    for (size_t k = 0; k < NUM_CODECS; k++) {
        const codec_t *c = &codecs[k];
        for (int i = 0; i < 3000; i++) {
            int len = (int)rng_below(&r, 300);
            for (int b = 0; b < len; b++) { buf[b] = (uint8_t)rng_next(&r); }
            memset(&msg_out, 0, sizeof msg_out);
            int res = c->dec(buf, 0, len, &msg_out);
            assert_true(res < 0);
            release_failed(c, &msg_out);
        }
    }
}

static void test_garbage_after_valid_fingerprint(void **state)
{
    /* The fingerprint right, the body random: fixed-size types decode when
     * long enough (any bytes are valid integers) and fail when short;
     * run_t reads string lengths from the garbage and must fail cleanly. */
    rng_t r;
    rng_seed(&r, 4242);
    for (size_t k = 0; k < NUM_CODECS; k++) {
        const codec_t *c = &codecs[k];
        int size = encode_sample(c);
        uint8_t fingerprint[8];
        memcpy(fingerprint, buf, 8);
        int ok = 0, failed = 0;
        for (int i = 0; i < 3000; i++) {
            int len = 8 + (int)rng_below(&r, (uint32_t)size + 64);
            memcpy(buf, fingerprint, 8);
            for (int b = 8; b < len; b++) { buf[b] = (uint8_t)rng_next(&r); }
            memset(&msg_out, 0, sizeof msg_out);
            int res = c->dec(buf, 0, len, &msg_out);
            if (res >= 0) {
                assert_true(res <= len);
                if (!c->has_strings) { assert_int_equal(res, size); }
                c->cleanup(&msg_out);
                ok++;
            } else {
                if (!c->has_strings) { assert_true(len < size); }
                release_failed(c, &msg_out);
                failed++;
            }
        }
        assert_true(failed > 0);
        if (!c->has_strings) { assert_true(ok > 0); }
    }
}

static void test_run_corrupt_string_length(void **state)
{
    const codec_t *c = &codecs[5];
    int size = encode_sample(c);
    /* the message's length field follows fingerprint, run_id and status */
    const int at = 8 + 8 + 1;
    static const int32_t lengths[] = {INT32_MAX, INT32_MIN, -1, 100000, 4096};
    for (size_t i = 0; i < sizeof lengths / sizeof lengths[0]; i++) {
        encode_sample(c);
        uint32_t v = (uint32_t)lengths[i];
        buf[at] = (uint8_t)(v >> 24);
        buf[at + 1] = (uint8_t)(v >> 16);
        buf[at + 2] = (uint8_t)(v >> 8);
        buf[at + 3] = (uint8_t)v;
        memset(&msg_out, 0, sizeof msg_out);
        assert_true(c->dec(buf, 0, size, &msg_out) < 0);
        release_failed(c, &msg_out);
    }
}

/* Every robot-sized array of the messages has APQ_MAX_ROBOTS elements: the
 * .lcm files size them with their own MAX_ROBOTS constant (an .lcm file
 * cannot name a C macro), and these are the places that must agree. */
#define ROBOT_ARRAY(T, field) \
    assert_int_equal(sizeof(((T *)0)->field) / sizeof(((T *)0)->field[0]), APQ_MAX_ROBOTS)

static void test_robot_arrays_have_apq_max_robots(void **state)
{
    assert_int_equal(APQ_STEP_T_MAX_ROBOTS, APQ_MAX_ROBOTS);
    assert_int_equal(APQ_EVAL_T_MAX_ROBOTS, APQ_MAX_ROBOTS);
    assert_int_equal(APQ_TRIAL_T_MAX_ROBOTS, APQ_MAX_ROBOTS);
    assert_int_equal(APQ_RUN_T_MAX_ROBOTS, APQ_MAX_ROBOTS);
    assert_int_equal(APQ_SAMPLE_T_MAX_ROBOTS, APQ_MAX_ROBOTS);
    ROBOT_ARRAY(apq_step_t, pos);
    ROBOT_ARRAY(apq_step_t, last_action);
    ROBOT_ARRAY(apq_step_t, reward_q16);
    ROBOT_ARRAY(apq_eval_t, arrival_step);
    ROBOT_ARRAY(apq_eval_t, shortest);
    ROBOT_ARRAY(apq_eval_t, final_pos);
    ROBOT_ARRAY(apq_trial_t, reward_sum_q16);
    ROBOT_ARRAY(apq_run_t, longest_wait_s);
    ROBOT_ARRAY(apq_run_t, store);
    ROBOT_ARRAY(apq_run_t, store_capacity);
    ROBOT_ARRAY(apq_run_t, store_used);
    ROBOT_ARRAY(apq_run_t, skipped_updates);
    ROBOT_ARRAY(apq_eval_t, v_policy);
    ROBOT_ARRAY(apq_eval_t, nash_epsilon);
    ROBOT_ARRAY(apq_sample_t, pos);
    /* and the observation the robots are given */
    ROBOT_ARRAY(apq_obs_t, pos);
    ROBOT_ARRAY(apq_obs_t, last_action);
    ROBOT_ARRAY(apq_obs_t, reward);
    /* a robot id and the count fit the messages' int8_t robot_id and num_robots */
    assert_true(APQ_MAX_ROBOTS <= INT8_MAX);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_action_round_trip),
        cmocka_unit_test(test_step_round_trip),
        cmocka_unit_test(test_eval_round_trip),
        cmocka_unit_test(test_trial_round_trip),
        cmocka_unit_test(test_robot_report_round_trip),
        cmocka_unit_test(test_run_round_trip),
        cmocka_unit_test(test_truncated_buffers_fail),
        cmocka_unit_test(test_wrong_fingerprint_fails),
        cmocka_unit_test(test_random_garbage_fails),
        cmocka_unit_test(test_garbage_after_valid_fingerprint),
        cmocka_unit_test(test_run_corrupt_string_length),
        cmocka_unit_test(test_robot_arrays_have_apq_max_robots),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
