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
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
