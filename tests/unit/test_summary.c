/* test_summary.c - the JSON writer and the run record of summary.json. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "proc_params.h"
#include "sim_json.h"
#include "sim_summary.h"

static void test_json_commas_and_nesting(void **state)
{
    (void)state;
    char buf[256];
    sim_json_t j;
    sim_json_init(&j, buf, sizeof buf);
    sim_json_begin_object(&j);
    sim_json_key(&j, "a");
    sim_json_int(&j, -3);
    sim_json_key(&j, "b");
    sim_json_begin_array(&j);
    sim_json_uint(&j, 18446744073709551615u);
    sim_json_null(&j);
    sim_json_bool(&j, 1);
    sim_json_begin_object(&j);
    sim_json_end_object(&j);
    sim_json_end_array(&j);
    sim_json_key(&j, "c");
    sim_json_string_or_null(&j, "");
    sim_json_end_object(&j);
    assert_int_equal(sim_json_finish(&j), (int)strlen(buf));
    assert_string_equal(buf, "{\"a\": -3, \"b\": [18446744073709551615, null, true, {}], \"c\": null}");
}

static void test_json_escapes_every_byte_it_must(void **state)
{
    (void)state;
    char buf[256];
    sim_json_t j;
    sim_json_init(&j, buf, sizeof buf);
    /* quote, backslash, a control character, valid 2- and 3-byte UTF-8, then
     * invalid bytes: a lone continuation, a truncated sequence, an overlong '/'. */
    sim_json_string(&j, "q\"b\\t\x01 \xc3\xa9\xe2\x82\xac \x80 \xe2\x82 \xc0\xaf");
    assert_true(sim_json_finish(&j) > 0);
    assert_string_equal(buf, "\"q\\\"b\\\\t\\u0001 \xc3\xa9\xe2\x82\xac \\ufffd \\ufffd\\ufffd \\ufffd\\ufffd\"");
}

static void test_json_doubles_read_back_exactly(void **state)
{
    (void)state;
    const double values[] = {0.1, -0.0399932861328125, 1.0 / 3.0, 1e-300, 123456789.125, 2.0};
    for (size_t i = 0; i < sizeof values / sizeof values[0]; i++) {
        char buf[64];
        sim_json_t j;
        sim_json_init(&j, buf, sizeof buf);
        sim_json_double(&j, values[i]);
        assert_true(sim_json_finish(&j) > 0);
        assert_true(strtod(buf, NULL) == values[i]);
    }
    char buf[64];
    sim_json_t j;
    sim_json_init(&j, buf, sizeof buf);
    sim_json_begin_array(&j);
    sim_json_double(&j, NAN);
    sim_json_double(&j, INFINITY);
    sim_json_double(&j, 2.0);
    sim_json_end_array(&j);
    assert_true(sim_json_finish(&j) > 0);
    assert_string_equal(buf, "[null, null, 2.0]");
}

static void test_json_overflow_and_misuse_fail(void **state)
{
    (void)state;
    char buf[8];
    sim_json_t j;
    sim_json_init(&j, buf, sizeof buf);
    sim_json_string(&j, "far too long for eight bytes");
    assert_int_equal(sim_json_finish(&j), -1);
    assert_true(strlen(buf) < sizeof buf);

    char big[64];
    sim_json_init(&j, big, sizeof big);
    sim_json_begin_object(&j);
    assert_int_equal(sim_json_finish(&j), -1); /* left open */
    sim_json_init(&j, big, sizeof big);
    sim_json_key(&j, "k"); /* a key outside an object */
    assert_int_equal(sim_json_finish(&j), -1);
    sim_json_init(&j, big, sizeof big);
    for (int d = 0; d <= SIM_JSON_MAX_DEPTH; d++) { sim_json_begin_array(&j); }
    assert_int_equal(sim_json_finish(&j), -1);
}

static void add_trials(sim_summary_t *s, const int32_t *steps, int n)
{
    for (int i = 0; i < n; i++) {
        sim_trial_summary_t t;
        memset(&t, 0, sizeof t);
        t.trial = (int32_t)(s->trials_seen + 1u);
        t.steps = steps[i];
        sim_summary_add_trial(s, &t);
    }
}

static void test_means_over_all_and_the_last_tenth(void **state)
{
    (void)state;
    sim_summary_t s;
    assert_int_equal(sim_summary_init(&s, 25), 0);
    assert_true(isnan(sim_summary_mean_trial_length(&s)));
    /* 23 trials of a 25-trial request (stopped early): the last ceil(23/10) = 3. */
    int32_t steps[23];
    for (int i = 0; i < 23; i++) { steps[i] = i + 1; }
    add_trials(&s, steps, 23);
    assert_true(sim_summary_mean_trial_length(&s) == 12.0);
    assert_true(sim_summary_final_mean_trial_length(&s) == (21.0 + 22.0 + 23.0) / 3.0);
    sim_summary_free(&s);

    /* The ring wraps many times: still the last ceil(n/10). */
    assert_int_equal(sim_summary_init(&s, 1000), 0);
    for (int i = 0; i < 1000; i++) {
        int32_t v = i < 900 ? 7 : 3;
        add_trials(&s, &v, 1);
    }
    assert_true(sim_summary_final_mean_trial_length(&s) == 3.0);
    assert_true(sim_summary_mean_trial_length(&s) == (900.0 * 7 + 100.0 * 3) / 1000.0);
    sim_summary_free(&s);
}

static void test_record_nulls_what_is_not_known(void **state)
{
    (void)state;
    sim_summary_t s;
    assert_int_equal(sim_summary_init(&s, 10), 0);
    snprintf(s.map, sizeof s.map, "odd \"name\"");
    snprintf(s.runner, sizeof s.runner, "lcm");
    s.have_checksum[1] = 1;
    s.q_checksum[1] = 0xabcdef01u;
    sim_summary_note(&s, "no report from robot 0");
    sim_summary_note(&s, "second note");
    char buf[SIM_SUMMARY_TEXT_MAX];
    int n = sim_summary_format(&s, buf, sizeof buf);
    assert_true(n > 0);
    assert_non_null(strstr(buf, "\"init\": null"));
    assert_non_null(strstr(buf, "\"map\": \"odd \\\"name\\\"\""));
    assert_non_null(strstr(buf, "\"q_checksums\": [null, \"abcdef01\"]"));
    assert_non_null(strstr(buf, "\"converged_trial\": null"));
    assert_non_null(strstr(buf, "\"mean_trial_length\": null"));
    assert_non_null(strstr(buf, "\"run_id\": null"));
    assert_non_null(strstr(buf, "\"dropped\": null"));
    assert_non_null(strstr(buf, "\"alpha0\": null"));
    assert_non_null(strstr(buf, "\"message\": \"no report from robot 0; second note\""));
    /* Too small a buffer is an error, not a truncated record. */
    assert_int_equal(sim_summary_format(&s, buf, 100), -1);
    sim_summary_free(&s);
}

static void test_record_with_everything_known(void **state)
{
    (void)state;
    sim_summary_t s;
    assert_int_equal(sim_summary_init(&s, 10), 0);
    snprintf(s.init, sizeof s.init, "informed");
    s.have_run_id = 1;
    s.run_id = 42;
    s.converged_trial = 50;
    s.have_sim_drops = 1;
    s.sim_drops.resends = 3;
    s.have_robot_drops[0] = 1;
    s.robot_drops[0].duplicates = 2;
    s.params.have_learning = 1;
    s.params.alpha0 = 0.5;
    s.params.sample = 4;
    sim_eval_summary_t e;
    memset(&e, 0, sizeof e);
    e.solved = 1;
    sim_summary_add_eval(&s, &e);
    e.solved = 0;
    sim_summary_add_eval(&s, &e);
    char buf[SIM_SUMMARY_TEXT_MAX];
    assert_true(sim_summary_format(&s, buf, sizeof buf) > 0);
    assert_non_null(strstr(buf, "\"init\": \"informed\""));
    assert_non_null(strstr(buf, "\"run_id\": 42"));
    assert_non_null(strstr(buf, "\"converged_trial\": 50"));
    assert_non_null(strstr(buf, "\"evaluations\": 2, \"evaluations_solved\": 1"));
    assert_non_null(strstr(buf, "\"sim\": {\"resends\": 3"));
    assert_non_null(strstr(buf, "\"robot0\": {\"duplicates\": 2"));
    assert_non_null(strstr(buf, "\"robot1\": null"));
    assert_non_null(strstr(buf, "\"alpha0\": 0.5, "));
    assert_non_null(strstr(buf, "\"sample\": 4, "));
    sim_summary_free(&s);
}

/* The bay of tests/maps/joint_bay.map (test_joint.c works it out): solo
 * paths 5 + 5, jointly one robot yields: optimum sum 13, makespan 7. */
static const char BAY[] = "###.###\nbA...Ba\n";

static sim_map_t bay_map;
static sim_world_t bay_world;
static sim_joint_t bay_joint;

static void load_bay(void)
{
    sim_map_error_t err;
    assert_int_equal(sim_map_parse(BAY, strlen(BAY), "bay.map", &bay_map, &err), SIM_MAP_OK);
    sim_world_params_t p;
    proc_params_world_defaults(&p);
    char why[300];
    assert_int_equal(sim_world_init(&bay_world, &bay_map, &p, why, sizeof why), 0);
    assert_int_equal(sim_joint_solve(&bay_world, 0, &bay_joint, why, sizeof why), 0);
}

static void test_optimal_is_the_maps_and_the_final_evaluations(void **state)
{
    (void)state;
    load_bay();
    sim_summary_t s;
    assert_int_equal(sim_summary_init(&s, 10), 0);
    sim_run_params_t rp = {.trials = 10, .step_cap = 100, .eval_every = 5, .seed = 1};
    sim_summary_set_world(&s, &bay_world, &bay_joint, &rp);
    char buf[SIM_SUMMARY_TEXT_MAX];
    /* before any evaluation: the optimum, nothing about a final one */
    assert_true(sim_summary_format(&s, buf, sizeof buf) > 0);
    assert_non_null(strstr(buf, "\"optimal\": {\"sum\": 13, \"makespan\": 7, \"eval_cap\": 28, "
                                "\"shortest\": [5, 5], \"final_arrival\": [null, null], "
                                "\"final_arrival_sum\": null, \"final_optimal\": null}"));
    assert_non_null(strstr(buf, "\"nash\": null"));
    /* an unfinished evaluation, then the yielding one (robot 1 in the bay: 5 + 8 = 13) */
    sim_eval_summary_t e;
    memset(&e, 0, sizeof e);
    e.arrival_step[0] = 5;
    e.arrival_step[1] = -1;
    e.arrival_sum = -1;
    sim_summary_add_eval(&s, &e);
    assert_true(sim_summary_format(&s, buf, sizeof buf) > 0);
    assert_non_null(strstr(buf, "\"final_arrival\": [5, null], \"final_arrival_sum\": null, "
                                "\"final_optimal\": false}"));
    e.arrival_step[1] = 8;
    e.arrival_sum = 13;
    e.solved = 1;
    sim_summary_add_eval(&s, &e);
    assert_true(sim_summary_format(&s, buf, sizeof buf) > 0);
    assert_non_null(strstr(buf, "\"final_arrival\": [5, 8], \"final_arrival_sum\": 13, \"final_optimal\": true}"));
    /* a run's own evaluation cap is the one it ran with */
    rp.eval_cap = 100;
    sim_summary_set_world(&s, &bay_world, &bay_joint, &rp);
    assert_true(sim_summary_format(&s, buf, sizeof buf) > 0);
    assert_non_null(strstr(buf, "\"eval_cap\": 100, "));
    sim_summary_free(&s);
}

static void test_nash_counts_the_checks_and_keeps_the_last(void **state)
{
    (void)state;
    sim_summary_t s;
    assert_int_equal(sim_summary_init(&s, 10), 0);
    sim_joint_nash_t n;
    memset(&n, 0, sizeof n);
    n.nash = 1;
    n.best_response[0] = n.best_response[1] = 4;
    sim_summary_add_nash(&s, &n);
    n.nash = 0;
    n.best_response[0] = 5;
    n.best_response[1] = -1; /* none within the cap */
    sim_summary_add_nash(&s, &n);
    char buf[SIM_SUMMARY_TEXT_MAX];
    assert_true(sim_summary_format(&s, buf, sizeof buf) > 0);
    assert_non_null(strstr(buf, "\"nash\": {\"checked\": 2, \"equilibria\": 1, \"final\": false, "
                                "\"final_best_response\": [5, null]}"));
    n.nash = 1;
    sim_summary_add_nash(&s, &n);
    assert_true(sim_summary_format(&s, buf, sizeof buf) > 0);
    assert_non_null(strstr(buf, "\"checked\": 3, \"equilibria\": 2, \"final\": true"));
    sim_summary_free(&s);
}

/* The longest record a runner can make (every field known, the longest map
 * name and message, the largest numbers) fits the buffer both runners use. */
/* Only a runner that signs (the LCM simulator) writes "signing": a batch
 * run's record stays as it was. */
static void test_signing_only_when_signed(void **state)
{
    (void)state;
    sim_summary_t s;
    assert_int_equal(sim_summary_init(&s, 1), 0);
    static char buf[SIM_SUMMARY_TEXT_MAX];
    assert_true(sim_summary_format(&s, buf, sizeof buf) > 0);
    assert_null(strstr(buf, "signing"));
    s.have_signing = 1;
    s.sig_keyed = 1;
    s.sig_sim = (sim_summary_sig_counts_t){.accepted = 5, .unsigned_ = 1, .bad_mac = 2, .unknown_sender = 3,
                                           .replayed = 4};
    s.have_robot_sig[1] = 1;
    s.robot_sig[1] = (sim_summary_sig_counts_t){.accepted = 9};
    assert_true(sim_summary_format(&s, buf, sizeof buf) > 0);
    assert_non_null(strstr(buf, "\"signing\": {\"keyed\": true, \"insecure\": false, \"sim\": {\"accepted\": 5, "
                                "\"unsigned\": 1, \"bad_mac\": 2, \"unknown_sender\": 3, \"replayed\": 4}, "
                                "\"robot0\": null, \"robot1\": {\"keyed\": false, \"insecure\": false, "
                                "\"accepted\": 9, \"unsigned\": 0, \"bad_mac\": 0, \"unknown_sender\": 0, "
                                "\"replayed\": 0}}}"));
    sim_summary_free(&s);
}

static void test_the_largest_record_fits(void **state)
{
    (void)state;
    sim_summary_t s;
    assert_int_equal(sim_summary_init(&s, 1), 0);
    memset(s.map, '"', sizeof s.map - 1);             /* escaped: twice as long */
    memset(s.message, '\x01', sizeof s.message - 1);  /* escaped: \u0001, six times */
    memset(s.trials_csv, 'x', sizeof s.trials_csv - 1);
    memset(s.evals_csv, 'x', sizeof s.evals_csv - 1);
    snprintf(s.init, sizeof s.init, "uninformed");
    snprintf(s.runner, sizeof s.runner, "batch");
    snprintf(s.status, sizeof s.status, "finished");
    s.seed = UINT64_MAX;
    s.have_run_id = 1;
    s.run_id = INT64_MIN;
    s.steps_total = UINT64_MAX;
    s.have_sim_drops = 1;
    s.sim_drops = (sim_summary_sim_drops_t){INT64_MIN, INT64_MIN, INT64_MIN, INT64_MIN, {1.0 / 3.0, 1.0 / 3.0}};
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) {
        s.have_checksum[r] = s.have_robot_drops[r] = 1;
        s.robot_drops[r] = (sim_summary_robot_drops_t){INT64_MIN, INT64_MIN, INT64_MIN, INT64_MIN};
        s.shortest[r] = INT32_MAX;
    }
    s.params.have_learning = 1;
    s.optimal_sum = s.optimal_makespan = s.eval_cap = INT32_MAX;
    sim_eval_summary_t e;
    memset(&e, 0, sizeof e);
    e.arrival_step[0] = e.arrival_step[1] = e.arrival_sum = INT32_MAX;
    sim_summary_add_eval(&s, &e);
    sim_joint_nash_t n;
    memset(&n, 0, sizeof n);
    n.best_response[0] = n.best_response[1] = INT32_MAX;
    sim_summary_add_nash(&s, &n);
    /* the stochastic verdict, every number 17 digits long, Monte Carlo (its interval too) */
    sim_verdict_t v;
    memset(&v, 0, sizeof v);
    v.solve.v_start = -1.0 / 3.0;
    v.solve.states_touched = v.solve.states_total = UINT32_MAX;
    sim_verdict_track_init(&v.track, 1.0 / 3.0);
    v.track.converged_trial = INT32_MAX;
    v.track.within = UINT32_MAX;
    v.have_last = 1;
    v.last.method = SIM_GAME_MONTE_CARLO;
    v.last.v_robot[0] = v.last.v_robot[1] = v.last.v_sum = v.last.regret = v.last.ci95_sum = -1.0 / 3.0;
    v.last.robots = APQ_MAX_ROBOTS; /* the stochastic object's arrays at their longest */
    for (int r = 0; r < APQ_MAX_ROBOTS; r++) {
        v.last.v_robot[r] = v.last.ci95_robot[r] = v.last.nash_epsilon[r] = -1.0 / 3.0;
        v.last.nash_method[r] = SIM_GAME_MONTE_CARLO;
    }
    v.last.regret_method = SIM_GAME_MONTE_CARLO;
    sim_summary_set_stochastic(&s, &v);
    /* signing (an LCM run's), every count at its longest */
    const sim_summary_sig_counts_t big = {INT64_MIN, INT64_MIN, INT64_MIN, INT64_MIN, INT64_MIN};
    s.have_signing = s.sig_keyed = s.sig_insecure = 1;
    s.sig_sim = big;
    for (int r = 0; r < APQ_MAX_ROBOTS; r++) {
        s.have_robot_sig[r] = s.robot_sig_keyed[r] = s.robot_sig_insecure[r] = 1;
        s.robot_sig[r] = big;
    }
    static char buf[SIM_SUMMARY_TEXT_MAX];
    int len = sim_summary_format(&s, buf, sizeof buf);
    print_message("the largest record: %d of %d bytes\n", len, SIM_SUMMARY_TEXT_MAX);
    assert_true(len > 0);
    assert_non_null(strstr(buf, "\"final_best_response\": [2147483647, 2147483647]}, \"stochastic\": {"));
    assert_non_null(strstr(buf, "\"evaluations_within_tolerance\": 4294967295, \"methods\": {\"v_opt\": \"exact\", "
                                "\"v_policy\": \"monte-carlo\", \"regret\": \"monte-carlo\", \"nash_epsilon\": "
                                "[\"monte-carlo\", \"monte-carlo\", \"monte-carlo\", \"monte-carlo\"]}}, "
                                "\"signing\": {\"keyed\": true, \"insecure\": true, \"sim\": {\"accepted\": "
                                "-9223372036854775808, "));
    assert_non_null(strstr(buf, "\"robot1\": {\"keyed\": true, \"insecure\": true, \"accepted\": "
                                "-9223372036854775808, \"unsigned\": -9223372036854775808, \"bad_mac\": "
                                "-9223372036854775808, \"unknown_sender\": -9223372036854775808, \"replayed\": "
                                "-9223372036854775808}}}"));
    sim_summary_free(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_json_commas_and_nesting),
        cmocka_unit_test(test_json_escapes_every_byte_it_must),
        cmocka_unit_test(test_json_doubles_read_back_exactly),
        cmocka_unit_test(test_json_overflow_and_misuse_fail),
        cmocka_unit_test(test_means_over_all_and_the_last_tenth),
        cmocka_unit_test(test_record_nulls_what_is_not_known),
        cmocka_unit_test(test_record_with_everything_known),
        cmocka_unit_test(test_optimal_is_the_maps_and_the_final_evaluations),
        cmocka_unit_test(test_nash_counts_the_checks_and_keeps_the_last),
        cmocka_unit_test(test_signing_only_when_signed),
        cmocka_unit_test(test_the_largest_record_fits),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
