/* test_params.c - the parameter table (proc/proc_params.c): its
 * consistency, the table-driven option parser's strictness, the conversions
 * to the cores' structs, and the ROM-against-world comparison. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "proc_params.h"
#include "proc_params_apq.h"

static void no_usage(FILE *f, const char *prog)
{
    fprintf(f, "usage: %s\n", prog);
}

/* Parse a NULL-terminated argument list for one program. */
static int parse(unsigned scope, proc_values_t *v, ...)
{
    char *argv[40] = {"prog"};
    int argc = 1;
    va_list ap;
    va_start(ap, v);
    for (char *a; (a = va_arg(ap, char *)) != NULL && argc < 39;) { argv[argc++] = a; }
    va_end(ap);
    static const proc_limit_t limits[] = {{PP_SAMPLE, 1, 8}};
    const proc_cli_t cli = {.scope = scope, .prog = "prog", .usage = no_usage, .limits = limits, .n_limits = 1};
    return proc_params_parse(&cli, argc, argv, v);
}

static void test_table_is_complete_and_consistent(void **state)
{
    (void)state;
    for (int i = 0; i < PP_COUNT; i++) {
        const proc_param_t *p = &proc_params_table[i];
        assert_non_null(p->name);
        assert_non_null(p->help);
        assert_true(p->scopes != 0);
        assert_non_null(proc_param_ids[i]);
        if (p->kind != PROC_FLAG) { assert_non_null(p->metavar); }
        if (p->flags & PROC_F_UNSET) { assert_non_null(p->unset_help); }
        if (p->flags & PROC_F_ROM) { assert_non_null(p->make_var); }
        if (p->kind == PROC_CHOICE) { assert_non_null(p->choices); }
        /* a default lies in its range */
        if (!(p->flags & (PROC_F_REQUIRED | PROC_F_UNSET))) {
            if (p->kind == PROC_REAL) { assert_true(p->lo <= p->def && p->def <= p->hi); }
            if (p->kind == PROC_INT) { assert_true(p->ilo <= p->idef && p->idef <= p->ihi); }
        }
        for (int j = i + 1; j < PP_COUNT; j++) {
            const proc_param_t *q = &proc_params_table[j];
            /* an option name means one thing per program; a make variable one entry */
            if (strcmp(p->name, q->name) == 0) { assert_int_equal(p->scopes & q->scopes, 0); }
            if (p->make_var && q->make_var) { assert_string_not_equal(p->make_var, q->make_var); }
        }
    }
}

static void test_defaults_are_the_experiment_of_the_readme(void **state)
{
    (void)state;
    proc_values_t v;
    assert_int_equal(parse(PROC_ROBOT, &v, "--id", "0", NULL), PROC_PARSE_OK);
    apq_params_t ap;
    proc_params_to_agent(&v, 1, &ap);
    assert_int_equal(ap.alpha0, 32768);
    assert_int_equal(ap.alpha_decay_trials, 2000);
    assert_int_equal(ap.epsilon0, 6554);
    assert_int_equal(ap.epsilon_decay_trials, 500);
    assert_int_equal(ap.sample_len, 4);
    assert_int_equal(v.v[PP_INIT_ROBOT].choice, 0); /* informed */
    assert_string_equal(v.v[PP_LCM_URL].text, "udpm://239.255.76.67:7667?ttl=0");
    assert_string_equal(v.v[PP_PREFIX].text, "APQ_");
    sim_run_params_t rp;
    proc_params_to_run(&v, &rp);
    assert_int_equal(rp.trials, 20000);
    assert_int_equal(rp.step_cap, 2000);
    assert_int_equal(rp.eval_every, 50);
    assert_int_equal(rp.stop_when_converged, 0);
    assert_int_equal(rp.seed, 1);
    assert_true(proc_params_table[PP_GAMMA].def == 0.95);
}

static void test_values_and_conversions(void **state)
{
    (void)state;
    proc_values_t v;
    assert_int_equal(parse(PROC_SIM, &v, "--map", "m.map", "--trials", "7", "--seed", "0x10", "--success", "0.8",
                           "--reward-step", "-0.05", "--mistime", "-0.2", "--eval-every", "3", NULL),
                     PROC_PARSE_OK);
    assert_string_equal(v.v[PP_MAP_FILE].text, "m.map");
    assert_true(v.v[PP_TRIALS].given && !v.v[PP_STEP_CAP].given);
    sim_world_params_t wp;
    proc_params_to_world(&v, &wp);
    assert_true(wp.success_prob == 0.8 && wp.reward_step == -0.05 && wp.footprint == 0.4);
    assert_true(wp.mistime_enabled == 1 && wp.reward_mistime == -0.2);
    sim_run_params_t rp;
    proc_params_to_run(&v, &rp);
    assert_int_equal(rp.trials, 7);
    assert_int_equal(rp.eval_every, 3);
    assert_int_equal(rp.seed, 16);
    /* without --mistime the penalty is off */
    assert_int_equal(parse(PROC_SIM, &v, "--map", "m.map", NULL), PROC_PARSE_OK);
    proc_params_to_world(&v, &wp);
    assert_int_equal(wp.mistime_enabled, 0);
    /* batch: choices, seed ranges, flags, optional values */
    assert_int_equal(parse(PROC_BATCH, &v, "--map", "m", "--init", "both", "--seeds", "3-7", "--greedy-json",
                           "--jobs", "2", NULL),
                     PROC_PARSE_OK);
    assert_int_equal(v.v[PP_INIT_BATCH].choice, 2);
    assert_int_equal(v.v[PP_SEEDS].u64, 3);
    assert_int_equal(v.v[PP_SEEDS].u64_hi, 7);
    assert_int_equal(v.v[PP_GREEDY_JSON].flag, 1);
    assert_int_equal(v.v[PP_NO_TRIAL_ROWS].flag, 0);
    assert_true(v.v[PP_JOBS].given && v.v[PP_JOBS].i64 == 2 && !v.v[PP_BINS].given);
    assert_int_equal(parse(PROC_BATCH, &v, "--map", "m", "--seeds", "9", NULL), PROC_PARSE_OK);
    assert_int_equal(v.v[PP_SEEDS].u64, 9);
    assert_int_equal(v.v[PP_SEEDS].u64_hi, 9);
}

static void test_bad_command_lines_are_refused(void **state)
{
    (void)state;
    proc_values_t v;
    /* not a number, out of range, trailing junk, NaN */
    assert_int_equal(parse(PROC_SIM, &v, "--map", "m", "--trials", "ten", NULL), PROC_PARSE_ERROR);
    assert_int_equal(parse(PROC_SIM, &v, "--map", "m", "--trials", "-5", NULL), PROC_PARSE_ERROR);
    assert_int_equal(parse(PROC_SIM, &v, "--map", "m", "--success", "1.5", NULL), PROC_PARSE_ERROR);
    assert_int_equal(parse(PROC_SIM, &v, "--map", "m", "--footprint", "1", NULL), PROC_PARSE_ERROR);
    assert_int_equal(parse(PROC_SIM, &v, "--map", "m", "--success", "0.5x", NULL), PROC_PARSE_ERROR);
    assert_int_equal(parse(PROC_SIM, &v, "--map", "m", "--success", "nan", NULL), PROC_PARSE_ERROR);
    assert_int_equal(parse(PROC_ROBOT, &v, "--id", "0", "--seed", "-1", NULL), PROC_PARSE_ERROR);
    /* unknown, of another program, stray argument, missing value, missing required */
    assert_int_equal(parse(PROC_SIM, &v, "--map", "m", "--bogus", NULL), PROC_PARSE_ERROR);
    assert_int_equal(parse(PROC_SIM, &v, "--map", "m", "--alpha0", "0.5", NULL), PROC_PARSE_ERROR);
    assert_int_equal(parse(PROC_SIM, &v, "--map", "m", "extra", NULL), PROC_PARSE_ERROR);
    assert_int_equal(parse(PROC_SIM, &v, "--map", NULL), PROC_PARSE_ERROR);
    assert_int_equal(parse(PROC_SIM, &v, NULL), PROC_PARSE_ERROR);
    assert_int_equal(parse(PROC_ROBOT, &v, NULL), PROC_PARSE_ERROR);
    /* choices, the program's own limit, text length, seed ranges */
    assert_int_equal(parse(PROC_ROBOT, &v, "--id", "0", "--init", "both", NULL), PROC_PARSE_ERROR);
    assert_int_equal(parse(PROC_ROBOT, &v, "--id", "4", NULL), PROC_PARSE_ERROR); /* APQ_MAX_ROBOTS */
    assert_int_equal(parse(PROC_ROBOT, &v, "--id", "3", NULL), PROC_PARSE_OK);  /* the build refuses it */
    assert_int_equal(parse(PROC_ROBOT, &v, "--id", "0", "--sample", "9", NULL), PROC_PARSE_ERROR);
    assert_int_equal(parse(PROC_ROBOT, &v, "--id", "0", "--sample", "8", NULL), PROC_PARSE_OK);
    assert_int_equal(parse(PROC_ROBOT, &v, "--id", "0", "--prefix",
                           "P1234567890123456789012345678901234567890123456789012345678901", NULL),
                     PROC_PARSE_ERROR);
    assert_int_equal(parse(PROC_BATCH, &v, "--map", "m", "--seeds", "5-3", NULL), PROC_PARSE_ERROR);
    assert_int_equal(parse(PROC_BATCH, &v, "--map", "m", "--seeds", "1-100001", NULL), PROC_PARSE_ERROR);
    assert_int_equal(parse(PROC_BATCH, &v, "--map", "m", "--seeds", "1-100000", NULL), PROC_PARSE_OK);
    /* A range ending at 2^64 - 1 once looped forever past its array (issue 18): refused. */
    assert_int_equal(parse(PROC_BATCH, &v, "--map", "m", "--seeds", "18446744073709551615", NULL), PROC_PARSE_ERROR);
    assert_int_equal(parse(PROC_BATCH, &v, "--map", "m", "--seeds", "18446744073709551610-18446744073709551615",
                           NULL), PROC_PARSE_ERROR);
    assert_int_equal(parse(PROC_BATCH, &v, "--map", "m", "--seeds", "0-18446744073709551615", NULL),
                     PROC_PARSE_ERROR);
    assert_int_equal(parse(PROC_BATCH, &v, "--map", "m", "--seeds", "18446744073709551613-18446744073709551614",
                           NULL), PROC_PARSE_OK);
    assert_true(v.v[PP_SEEDS].u64_hi == UINT64_MAX - 1);
    /* --help wins where it stands */
    assert_int_equal(parse(PROC_SIM, &v, "--help", NULL), PROC_PARSE_HELP);
}

static void test_number_texts(void **state)
{
    (void)state;
    char b[40];
    proc_params_real_text(30, b, sizeof b);
    assert_string_equal(b, "30");
    proc_params_real_text(0.1, b, sizeof b);
    assert_string_equal(b, "0.1");
    proc_params_real_text(-0.04, b, sizeof b);
    assert_string_equal(b, "-0.04");
    proc_params_real_text(1.0 / 65536, b, sizeof b);
    assert_string_equal(b, "1.52587890625e-05");
    q16_text(-2621, b, sizeof b);
    assert_string_equal(b, "-0.04");
    q16_text(62259, b, sizeof b);
    assert_string_equal(b, "0.95");
    assert_int_equal(q16_from_double(0.1), 6554);   /* 6553.6 */
    assert_int_equal(q16_from_double(-0.1), -6554); /* ties and halves away from zero */
}

static void test_rom_mismatch_names_both_values(void **state)
{
    (void)state;
    const proc_rom_t rom = {62259, 58982, -2621}; /* 0.95, 0.9, -0.04 */
    char why[800];
    proc_rom_t world = rom;
    assert_int_equal(proc_rom_mismatch(&rom, &world, why, sizeof why), 0);
    world.success_q16 = q16_from_double(0.8);
    assert_int_equal(proc_rom_mismatch(&rom, &world, why, sizeof why), 1);
    assert_non_null(strstr(why, "success 0.9 (Q16 58982)"));
    assert_non_null(strstr(why, "success 0.8 (Q16 52429)"));
    assert_non_null(strstr(why, "make SUCCESS=0.8"));
    assert_non_null(strstr(why, "--success 0.9"));
    world = (proc_rom_t){q16_from_double(0.99), q16_from_double(0.8), q16_from_double(-0.05)};
    assert_int_equal(proc_rom_mismatch(&rom, &world, why, sizeof why), 3);
    assert_non_null(strstr(why, "gamma 0.99"));
    assert_non_null(strstr(why, "reward_step -0.05"));
    /* 0 is "not stated": not compared */
    world = (proc_rom_t){0, 0, 0};
    assert_int_equal(proc_rom_mismatch(&rom, &world, why, sizeof why), 0);
    /* a short buffer is cut, never overrun */
    world = (proc_rom_t){q16_from_double(0.99), q16_from_double(0.8), q16_from_double(-0.05)};
    char tiny[16];
    assert_int_equal(proc_rom_mismatch(&rom, &world, tiny, sizeof tiny), 3);
    assert_true(strlen(tiny) < sizeof tiny);
}

/* The table's text is the one of apq_rom_text.h (sim_link's) with the fix
 * appended; its names are the table's summary keys of its ROM entries. */
static void test_rom_mismatch_is_the_one_text_with_the_fix(void **state)
{
    (void)state;
    int rom_entries = 0;
    for (int i = 0; i < PP_COUNT; i++) { rom_entries += (proc_params_table[i].flags & PROC_F_ROM) != 0; }
    assert_int_equal(rom_entries, APQ_ROM_NUM_VALUES);
    for (int i = 0; i < APQ_ROM_NUM_VALUES; i++) {
        const proc_param_t *p = &proc_params_table[proc_rom_params[i]];
        assert_true(p->flags & PROC_F_ROM);
        assert_string_equal(p->summary_key, apq_rom_value_names[i]);
    }
    const proc_rom_t rom = {62259, 58982, -2621}, world = {62259, 52429, -2621};
    char table[400], plain[400];
    assert_int_equal(proc_rom_mismatch(&rom, &world, table, sizeof table), 1);
    assert_int_equal(apq_rom_mismatch_text(&rom, &world, NULL, plain, sizeof plain), 1);
    assert_string_equal(plain, "the ROM was built for success 0.9 (Q16 58982) but the world has success 0.8 (Q16 52429)");
    assert_string_equal(table, "the ROM was built for success 0.9 (Q16 58982) but the world has success 0.8 (Q16 52429)"
                               ": rebuild with make SUCCESS=0.8 or run with --success 0.9");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_table_is_complete_and_consistent),
        cmocka_unit_test(test_defaults_are_the_experiment_of_the_readme),
        cmocka_unit_test(test_values_and_conversions),
        cmocka_unit_test(test_bad_command_lines_are_refused),
        cmocka_unit_test(test_number_texts),
        cmocka_unit_test(test_rom_mismatch_names_both_values),
        cmocka_unit_test(test_rom_mismatch_is_the_one_text_with_the_fix),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
