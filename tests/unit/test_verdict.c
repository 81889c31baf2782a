#define _POSIX_C_SOURCE 200809L
/* test_verdict.c - the stochastic verdict (sim/sim_verdict.h): the
 * converged_trial rule, the record's "stochastic" object (absent without
 * it), the table's defaults against the evaluator's, and the verdict of
 * the optimal policy and of a bad one on 5x5. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "apq_map_config.h"
#include "proc_params.h"
#include "sim_summary.h"
#include "sim_verdict.h"

static void test_converged_trial_is_the_first_of_the_final_streak_within(void **state)
{
    (void)state;
    sim_verdict_track_t t;
    sim_verdict_track_init(&t, 0.01);
    assert_int_equal(t.converged_trial, -1);
    /* after_trial: regret */
    assert_int_equal(sim_verdict_track_add(&t, 50, 0.5), 0);
    assert_int_equal(t.converged_trial, -1);
    assert_int_equal(sim_verdict_track_add(&t, 100, 0.01), 1); /* at the tolerance: within */
    assert_int_equal(t.converged_trial, 100);
    assert_int_equal(sim_verdict_track_add(&t, 150, -1e-12), 1); /* a hair below V*: within */
    assert_int_equal(t.converged_trial, 100);
    assert_int_equal(sim_verdict_track_add(&t, 200, 0.0100001), 0); /* one over: the streak breaks */
    assert_int_equal(t.converged_trial, -1);
    assert_int_equal(sim_verdict_track_add(&t, 250, 0.002), 1);
    assert_int_equal(t.converged_trial, 250);
    assert_int_equal(sim_verdict_track_add(&t, 300, NAN), 0); /* unknown: not within */
    assert_int_equal(t.converged_trial, -1);
    assert_int_equal(sim_verdict_track_add(&t, 350, 0.0), 1);
    assert_int_equal(t.converged_trial, 350);
    assert_int_equal(t.evaluations, 7);
    assert_int_equal(t.within, 4);
}

static void test_the_tables_defaults_are_the_evaluators(void **state)
{
    (void)state;
    sim_verdict_params_t vp;
    sim_verdict_default_params(&vp);
    proc_values_t v;
    proc_params_defaults(PROC_BATCH, &v);
    sim_verdict_params_t from_table;
    assert_int_equal(proc_params_to_verdict(&v, &from_table), 0); /* off unless given */
    assert_true(from_table.tolerance == vp.tolerance);
    assert_int_equal(from_table.max_states, vp.max_states);
    assert_int_equal(from_table.mc_episodes, vp.mc_episodes);
    assert_true(fabs(vp.tolerance - 0.04 / 4) < 1e-15); /* a quarter of the default step reward */
}

static sim_map_t map;
static sim_world_t world;

static void load_5x5(void)
{
    char path[1024];
    const char *root = getenv("APQ_REPO");
    snprintf(path, sizeof path, "%s/maps/5x5.map", root ? root : ".");
    sim_map_error_t err;
    assert_int_equal(sim_map_load(path, &map, &err), SIM_MAP_OK);
    sim_world_params_t wp;
    proc_params_world_defaults(&wp);
    char why[200];
    assert_int_equal(sim_world_init(&world, &map, &wp, why, sizeof why), 0);
}

/* Both robots always north: they never arrive (walls hold them). */
static int always_north(void *ctx, uint64_t s, uint8_t *act)
{
    (void)ctx;
    (void)s;
    act[0] = act[1] = APQ_ACTION_N;
    return 0;
}

static void test_the_optimal_policy_is_within_and_a_bad_one_is_not(void **state)
{
    (void)state;
    load_5x5();
    sim_verdict_params_t vp;
    sim_verdict_default_params(&vp);
    static sim_verdict_t v;
    char why[200];
    assert_int_equal(sim_verdict_init(&v, &world, APQ_GAMMA_Q16 / 65536.0, &vp, why, sizeof why), 0);
    assert_true(v.solve.v_start < 0 && v.solve.states_touched > 0 && v.solve.states_total == 600);

    assert_int_equal(sim_verdict_evaluate(&v, 50, sim_game_optimal_policy, &v.game, why, sizeof why), 0);
    assert_int_equal(v.last.method, SIM_GAME_EXACT);
    assert_true(fabs(v.last.regret) <= 1e-8);
    assert_true(fabs(v.last.v_sum - (v.last.v_robot[0] + v.last.v_robot[1])) < 1e-12);
    assert_int_equal(v.track.converged_trial, 50);

    assert_int_equal(sim_verdict_evaluate(&v, 100, always_north, NULL, why, sizeof why), 0);
    assert_true(v.last.regret > 0.5); /* never arriving: the step reward for ever */
    assert_true(v.last.nash_epsilon[0] > 0 && v.last.nash_epsilon[1] > 0); /* each could do better alone */
    assert_int_equal(v.track.converged_trial, -1);
    assert_int_equal(v.track.within, 1);
    assert_int_equal(sim_verdict_method_code(&v.last), 1);
    assert_string_equal(sim_verdict_method_name(&v.last), "exact");

    /* the record: the final evaluation's values */
    sim_summary_t s;
    assert_int_equal(sim_summary_init(&s, 100), 0);
    static char buf[SIM_SUMMARY_TEXT_MAX];
    assert_true(sim_summary_format(&s, buf, sizeof buf) > 0);
    assert_null(strstr(buf, "stochastic")); /* off: no key, the record as before */
    sim_verdict_t fresh = v;
    fresh.have_last = 0;
    fresh.track.converged_trial = -1;
    fresh.track.within = 0;
    sim_summary_set_stochastic(&s, &fresh);
    assert_true(sim_summary_format(&s, buf, sizeof buf) > 0);
    assert_non_null(strstr(buf, "\"solver\": \"search\", \"states_touched\": "));
    assert_non_null(strstr(buf, "\"v_policy\": null, \"regret\": null, \"nash_epsilon\": null, \"method\": null, "
                                "\"ci95\": null, \"converged_trial\": null, \"evaluations_within_tolerance\": 0, "
                                "\"methods\": {\"v_opt\": \"exact\", \"v_policy\": null, \"regret\": null, "
                                "\"nash_epsilon\": null}}"));
    sim_summary_set_stochastic(&s, &v);
    assert_true(sim_summary_format(&s, buf, sizeof buf) > 0);
    assert_non_null(strstr(buf, "\"method\": \"exact\", \"ci95\": null, \"converged_trial\": null, "
                                "\"evaluations_within_tolerance\": 1, \"methods\": {\"v_opt\": \"exact\", "
                                "\"v_policy\": \"exact\", \"regret\": \"exact\", \"nash_epsilon\": [\"exact\", \"exact\"]}}"));
    sim_summary_free(&s);

    /* the table's cells: 9 of them, NaN empty */
    v.last.nash_epsilon[1] = NAN;
    char *text = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&text, &len);
    assert_non_null(f);
    sim_verdict_csv_cells(f, &v.last);
    fclose(f);
    int commas = 0;
    for (size_t i = 0; i < len; i++) { commas += text[i] == ','; }
    assert_int_equal(commas, 9);
    assert_non_null(strstr(text, ",,exact,0,"));
    free(text);
    sim_verdict_free(&v);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_converged_trial_is_the_first_of_the_final_streak_within),
        cmocka_unit_test(test_the_tables_defaults_are_the_evaluators),
        cmocka_unit_test(test_the_optimal_policy_is_within_and_a_bad_one_is_not),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
