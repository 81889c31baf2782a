/* test_sim_link.c - the simulator's side of the lockstep protocol
 * (sim/sim_link.c) with a fake clock: seq numbering, re-send timing, the
 * silence timeouts (startup and normal), which answers count (first answer
 * per robot and seq; duplicates, stale and future seqs, hellos, foreign run
 * ids, unknown robot ids and bad actions do not), reports completing a
 * SHUTDOWN step, the longest wait per robot, the refusal of a robot whose
 * ROM was built for another world (its actions and hellos state it); and
 * sim_link paired with apq_link over a lossy, duplicating, reordering fake
 * network giving the run that the in-process driver gives. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "apq_action_t.h"
#include "apq_link.h"
#include "sim_drive.h"
#include "proc_params_apq.h"
#include "sim_link.h"

#define RUN 77
#define MS 1000           /* the fake clock counts microseconds */
#define S (1000 * MS)

/* The world's gamma 0.95, success 0.9 and step reward -0.04, Q16.16. */
#define GAMMA_Q16 62259
#define SUCCESS_Q16 58982
#define REWARD_STEP_Q16 (-2621)

static sim_link_t lk;
static const sim_link_params_t params = {
    .num_robots = 2, .run_id = RUN, .resend_us = 5 * MS, .timeout_us = 2 * S, .startup_timeout_us = 30 * S,
    .world = {GAMMA_Q16, SUCCESS_Q16, REWARD_STEP_Q16}, .rom_mismatch = proc_rom_mismatch};

/* A link whose step 1 was published at t0 (and, with step2, step 2 at t0 too). */
static void start(int64_t t0, int step2)
{
    sim_link_init(&lk, &params);
    assert_int_equal(sim_link_begin_step(&lk, 0, t0), 1);
    if (step2) {
        assert_int_equal(sim_link_on_action(&lk, RUN, 1, 0, APQ_ACTION_N, NULL, t0), SIM_LINK_ACCEPTED);
        assert_int_equal(sim_link_on_action(&lk, RUN, 1, 1, APQ_ACTION_N, NULL, t0), SIM_LINK_ACCEPTED);
        assert_int_equal(sim_link_begin_step(&lk, 0, t0), 2);
    }
}

static void answer_both(int64_t seq, int64_t now)
{
    for (int r = 0; r < lk.params.num_robots; r++) {
        assert_int_equal(sim_link_on_action(&lk, RUN, seq, r, APQ_ACTION_E, NULL, now), SIM_LINK_ACCEPTED);
    }
}

static void test_seq_numbering(void **state)
{
    sim_link_init(&lk, &params);
    assert_int_equal(lk.seq, SIM_LINK_SEQ_HELLO);
    assert_int_equal(SIM_LINK_SEQ_HELLO, APQ_ACTION_T_SEQ_HELLO);
    for (int64_t n = 1; n <= 5; n++) {
        assert_int_equal(sim_link_begin_step(&lk, 0, n * MS), n);
        assert_false(sim_link_step_done(&lk));
        answer_both(n, n * MS);
        assert_true(sim_link_step_done(&lk));
    }
    assert_int_equal(sim_link_begin_step(&lk, 1, 6 * MS), 6); /* a SHUTDOWN step goes on numbering */
    assert_int_equal(lk.resends, 0);
}

static void test_resend_every_interval(void **state)
{
    start(1000 * MS, 0);
    assert_int_equal(sim_link_deadline(&lk), 1005 * MS);
    assert_int_equal(sim_link_poll(&lk, 1000 * MS), SIM_LINK_WAIT);
    assert_int_equal(sim_link_poll(&lk, 1005 * MS - 1), SIM_LINK_WAIT);
    assert_int_equal(lk.resends, 0);
    assert_int_equal(sim_link_poll(&lk, 1005 * MS), SIM_LINK_RESEND);
    assert_int_equal(lk.resends, 1);
    assert_int_equal(sim_link_deadline(&lk), 1010 * MS);
    /* a late poll: the next interval counts from the re-send itself */
    assert_int_equal(sim_link_poll(&lk, 1013 * MS), SIM_LINK_RESEND);
    assert_int_equal(sim_link_deadline(&lk), 1018 * MS);
    assert_int_equal(sim_link_poll(&lk, 1017 * MS), SIM_LINK_WAIT);
    assert_int_equal(lk.resends, 2);
    /* one robot answered: the step is still re-sent for the other */
    assert_int_equal(sim_link_on_action(&lk, RUN, 1, 0, APQ_ACTION_S, NULL, 1017 * MS), SIM_LINK_ACCEPTED);
    assert_false(sim_link_step_done(&lk));
    assert_int_equal(sim_link_poll(&lk, 1018 * MS), SIM_LINK_RESEND);
    /* the next step starts a fresh interval */
    assert_int_equal(sim_link_on_action(&lk, RUN, 1, 1, APQ_ACTION_W, NULL, 1019 * MS), SIM_LINK_ACCEPTED);
    assert_true(sim_link_step_done(&lk));
    sim_link_begin_step(&lk, 0, 1020 * MS);
    assert_int_equal(sim_link_deadline(&lk), 1025 * MS);
    assert_int_equal(sim_link_poll(&lk, 1024 * MS), SIM_LINK_WAIT);
    assert_int_equal(lk.resends, 3);
}

static void test_startup_timeout_for_the_first_step(void **state)
{
    start(0, 0);
    /* only the startup timeout applies to step 1: 2 s of silence is fine */
    assert_int_not_equal(sim_link_poll(&lk, 10 * S), SIM_LINK_SILENT);
    assert_int_equal(sim_link_on_action(&lk, RUN, 1, 0, APQ_ACTION_N, NULL, 10 * S), SIM_LINK_ACCEPTED);
    assert_int_not_equal(sim_link_poll(&lk, 30 * S), SIM_LINK_SILENT); /* exactly the limit: not yet */
    assert_int_equal(sim_link_poll(&lk, 30 * S + 1), SIM_LINK_SILENT);
    assert_int_equal(lk.silent_robot, 1);
    assert_int_equal(lk.silent_us, 30 * S + 1);
}

static void test_normal_timeout_after_the_first_step(void **state)
{
    start(100 * S, 1);
    assert_int_not_equal(sim_link_poll(&lk, 102 * S), SIM_LINK_SILENT);
    assert_int_equal(sim_link_poll(&lk, 102 * S + 1), SIM_LINK_SILENT);
    assert_int_equal(lk.silent_robot, 1); /* both silent: the highest id is named */
    assert_int_equal(lk.silent_us, 2 * S + 1);
    /* an answer restarts nothing for the other robot, which is still silent */
    start(100 * S, 1);
    assert_int_equal(sim_link_on_action(&lk, RUN, 2, 1, APQ_ACTION_N, NULL, 101 * S), SIM_LINK_ACCEPTED);
    assert_int_equal(sim_link_poll(&lk, 102 * S + 1), SIM_LINK_SILENT);
    assert_int_equal(lk.silent_robot, 0);
    /* a robot that answered is never silent */
    start(100 * S, 1);
    assert_int_equal(sim_link_on_action(&lk, RUN, 2, 0, APQ_ACTION_N, NULL, 100 * S), SIM_LINK_ACCEPTED);
    assert_int_equal(sim_link_on_action(&lk, RUN, 2, 1, APQ_ACTION_N, NULL, 100 * S), SIM_LINK_ACCEPTED);
    assert_int_not_equal(sim_link_poll(&lk, 500 * S), SIM_LINK_SILENT);
}

static void test_duplicate_answers_keep_the_first(void **state)
{
    start(0, 1);
    assert_int_equal(sim_link_on_action(&lk, RUN, 2, 0, APQ_ACTION_W, NULL, 1 * MS), SIM_LINK_ACCEPTED);
    assert_int_equal(sim_link_on_action(&lk, RUN, 2, 0, APQ_ACTION_E, NULL, 2 * MS), SIM_LINK_DUPLICATE);
    assert_int_equal(sim_link_on_action(&lk, RUN, 2, 0, APQ_ACTION_W, NULL, 3 * MS), SIM_LINK_DUPLICATE);
    assert_false(sim_link_step_done(&lk)); /* robot 0 twice is not both robots */
    assert_int_equal(sim_link_on_action(&lk, RUN, 2, 1, APQ_ACTION_S, NULL, 4 * MS), SIM_LINK_ACCEPTED);
    assert_true(sim_link_step_done(&lk));
    assert_int_equal(sim_link_actions(&lk)[0], APQ_ACTION_W);
    assert_int_equal(sim_link_actions(&lk)[1], APQ_ACTION_S);
    assert_int_equal(lk.dropped_stale + lk.dropped_foreign + lk.dropped_bad_action + lk.dropped_undecodable, 0);
}

static void test_stale_and_future_answers_are_dropped(void **state)
{
    start(0, 1);
    /* seq 1 is stale now, 3 and far beyond are from the future */
    static const int64_t seqs[] = {1, 3, 4, INT64_MAX, -5};
    for (size_t i = 0; i < sizeof seqs / sizeof seqs[0]; i++) {
        assert_int_equal(sim_link_on_action(&lk, RUN, seqs[i], 0, APQ_ACTION_N, NULL, 1 * MS), SIM_LINK_DROP_STALE);
        assert_int_equal(sim_link_on_report(&lk, RUN, seqs[i], 1, 1 * MS), SIM_LINK_DROP_STALE);
    }
    assert_int_equal(lk.dropped_stale, 10);
    assert_false(lk.answered[0] || lk.answered[1] || lk.reported[0] || lk.reported[1]);
    /* they are not "heard": the silence timer keeps running */
    assert_int_equal(sim_link_poll(&lk, 2 * S + 1), SIM_LINK_SILENT);
    /* a stale seq with a bad action counts as stale (seq is checked first) */
    start(0, 1);
    assert_int_equal(sim_link_on_action(&lk, RUN, 1, 0, 77, NULL, 0), SIM_LINK_DROP_STALE);
    assert_int_equal(lk.dropped_stale, 1);
    assert_int_equal(lk.dropped_bad_action, 0);
}

static void test_hello_is_ignored(void **state)
{
    start(0, 0);
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) {
        assert_int_equal(sim_link_on_action(&lk, RUN, SIM_LINK_SEQ_HELLO, r, APQ_ACTION_NONE, NULL, 29 * S),
                         SIM_LINK_HELLO);
    }
    /* ignored: not an answer, not a drop, and not heard (the robot that only
     * says hello is still silent at the startup timeout) */
    assert_false(sim_link_step_done(&lk));
    assert_int_equal(lk.dropped_stale + lk.dropped_foreign + lk.dropped_bad_action + lk.dropped_undecodable, 0);
    assert_int_equal(sim_link_poll(&lk, 30 * S + 1), SIM_LINK_SILENT);
    /* a hello's action is not looked at; one from another run is foreign */
    start(0, 1);
    assert_int_equal(sim_link_on_action(&lk, RUN, SIM_LINK_SEQ_HELLO, 0, -3, NULL, 0), SIM_LINK_HELLO);
    assert_int_equal(sim_link_on_action(&lk, RUN + 1, SIM_LINK_SEQ_HELLO, 0, APQ_ACTION_NONE, NULL, 0),
                     SIM_LINK_DROP_FOREIGN);
    assert_int_equal(lk.dropped_foreign, 1);
}

static void test_foreign_run_id_is_dropped(void **state)
{
    start(0, 1);
    static const int64_t runs[] = {RUN + 1, RUN - 1, 0, -RUN, INT64_MAX};
    for (size_t i = 0; i < sizeof runs / sizeof runs[0]; i++) {
        assert_int_equal(sim_link_on_action(&lk, runs[i], 2, 0, APQ_ACTION_N, NULL, 0), SIM_LINK_DROP_FOREIGN);
        assert_int_equal(sim_link_on_report(&lk, runs[i], 2, 1, 0), SIM_LINK_DROP_FOREIGN);
    }
    assert_int_equal(lk.dropped_foreign, 10);
    assert_false(lk.answered[0] || lk.answered[1] || lk.reported[0] || lk.reported[1]);
    assert_int_equal(sim_link_poll(&lk, 2 * S + 1), SIM_LINK_SILENT);
}

static void test_unknown_robot_id_is_dropped(void **state)
{
    start(0, 1);
    static const int ids[] = {APQ_NUM_ROBOTS, APQ_NUM_ROBOTS + 5, -1, 127, -128};
    for (size_t i = 0; i < sizeof ids / sizeof ids[0]; i++) {
        assert_int_equal(sim_link_on_action(&lk, RUN, 2, ids[i], APQ_ACTION_N, NULL, 0), SIM_LINK_DROP_FOREIGN);
        assert_int_equal(sim_link_on_report(&lk, RUN, 2, ids[i], 0), SIM_LINK_DROP_FOREIGN);
    }
    assert_int_equal(lk.dropped_foreign, 10);
    assert_false(sim_link_step_done(&lk));
    answer_both(2, 0);
    assert_true(sim_link_step_done(&lk));
}

static void test_bad_action_is_dropped(void **state)
{
    start(0, 1);
    static const int bad[] = {-1, APQ_ACTION_NONE + 1, 77, -128, 127};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        assert_int_equal(sim_link_on_action(&lk, RUN, 2, 0, bad[i], NULL, 1 * MS), SIM_LINK_DROP_BAD_ACTION);
    }
    assert_int_equal(lk.dropped_bad_action, 5);
    assert_int_equal(lk.dropped_stale, 0);
    assert_false(lk.answered[0]);
    assert_int_equal(sim_link_poll(&lk, 2 * S + 1), SIM_LINK_SILENT); /* not heard either */
    assert_int_equal(lk.silent_robot, 1);
    /* every action 0 .. NONE counts (NONE answers a TRIAL_END step) */
    for (int a = 0; a <= APQ_ACTION_NONE; a++) {
        start(0, 1);
        assert_int_equal(sim_link_on_action(&lk, RUN, 2, 1, a, NULL, 0), SIM_LINK_ACCEPTED);
        assert_int_equal(sim_link_actions(&lk)[1], a);
    }
}

static void test_undecodable_is_counted(void **state)
{
    start(0, 1);
    sim_link_on_undecodable(&lk);
    sim_link_on_undecodable(&lk);
    assert_int_equal(lk.dropped_undecodable, 2);
    assert_false(sim_link_step_done(&lk));
}

static void test_reports_complete_a_shutdown_step(void **state)
{
    start(0, 1);
    answer_both(2, 1 * MS);
    assert_int_equal(sim_link_begin_step(&lk, 1, 2 * MS), 3);
    /* actions do not complete a SHUTDOWN step, but the robot is heard */
    assert_int_equal(sim_link_on_action(&lk, RUN, 3, 0, APQ_ACTION_NONE, NULL, 1 * S), SIM_LINK_ACCEPTED);
    assert_int_equal(sim_link_on_action(&lk, RUN, 3, 1, APQ_ACTION_NONE, NULL, 1 * S), SIM_LINK_ACCEPTED);
    assert_false(sim_link_step_done(&lk));
    assert_int_not_equal(sim_link_poll(&lk, 3 * S), SIM_LINK_SILENT);
    assert_int_equal(sim_link_on_report(&lk, RUN, 3, 1, 3 * S), SIM_LINK_ACCEPTED);
    assert_false(sim_link_step_done(&lk));
    assert_int_equal(sim_link_on_report(&lk, RUN, 3, 1, 3 * S), SIM_LINK_ACCEPTED); /* a re-sent report */
    assert_false(sim_link_step_done(&lk));
    assert_int_equal(sim_link_poll(&lk, 5 * S), SIM_LINK_SILENT); /* robot 0 still owes its report */
    assert_int_equal(lk.silent_robot, 0);
    assert_int_equal(sim_link_on_report(&lk, RUN, 3, 0, 5 * S), SIM_LINK_ACCEPTED);
    assert_true(sim_link_step_done(&lk));
    /* a report does not answer an ordinary step */
    start(0, 1);
    assert_int_equal(sim_link_on_report(&lk, RUN, 2, 0, 0), SIM_LINK_ACCEPTED);
    assert_int_equal(sim_link_on_report(&lk, RUN, 2, 1, 0), SIM_LINK_ACCEPTED);
    assert_false(sim_link_step_done(&lk));
    /* nor does it count for a later SHUTDOWN step */
    answer_both(2, 0);
    sim_link_begin_step(&lk, 1, 0);
    assert_false(sim_link_step_done(&lk));
}

static void test_longest_wait_per_robot(void **state)
{
    start(0, 0);
    assert_int_equal(sim_link_poll(&lk, 5 * MS), SIM_LINK_RESEND);
    assert_int_equal(sim_link_on_action(&lk, RUN, 1, 0, APQ_ACTION_N, NULL, 7 * MS), SIM_LINK_ACCEPTED);
    assert_int_equal(sim_link_poll(&lk, 7 * MS), SIM_LINK_WAIT);
    assert_int_equal(sim_link_poll(&lk, 9 * MS), SIM_LINK_WAIT);
    assert_int_equal(sim_link_on_action(&lk, RUN, 1, 1, APQ_ACTION_N, NULL, 9 * MS), SIM_LINK_ACCEPTED);
    /* measured at the polls, while a robot was still waiting */
    assert_int_equal(lk.longest_wait_us[0], 5 * MS);
    assert_int_equal(lk.longest_wait_us[1], 9 * MS);
    /* a shorter step later keeps the longest */
    sim_link_begin_step(&lk, 0, 100 * MS);
    assert_int_equal(sim_link_poll(&lk, 101 * MS), SIM_LINK_WAIT);
    answer_both(2, 101 * MS);
    assert_int_equal(lk.longest_wait_us[0], 5 * MS);
    assert_int_equal(lk.longest_wait_us[1], 9 * MS);
    /* a longer one replaces it, for the robot that waited */
    sim_link_begin_step(&lk, 0, 200 * MS);
    assert_int_equal(sim_link_on_action(&lk, RUN, 3, 1, APQ_ACTION_N, NULL, 200 * MS), SIM_LINK_ACCEPTED);
    assert_int_equal(sim_link_poll(&lk, 230 * MS), SIM_LINK_RESEND);
    assert_int_equal(lk.longest_wait_us[0], 30 * MS);
    assert_int_equal(lk.longest_wait_us[1], 9 * MS);
}

static void test_a_rom_built_for_another_world_refuses_the_link(void **state)
{
    static const proc_rom_t same = {GAMMA_Q16, SUCCESS_Q16, REWARD_STEP_Q16}, unstated = {0, 0, 0},
                            part = {GAMMA_Q16, 0, 0}, other = {GAMMA_Q16, 52429, REWARD_STEP_Q16}, /* success 0.8 */
                            other2 = {64881, SUCCESS_Q16, REWARD_STEP_Q16};                   /* gamma 0.99 */
    start(0, 1);
    /* the same world, or values not stated (0), are not refused */
    assert_int_equal(sim_link_on_action(&lk, RUN, SIM_LINK_SEQ_HELLO, 0, APQ_ACTION_NONE, &same, 0), SIM_LINK_HELLO);
    assert_int_equal(sim_link_on_action(&lk, RUN, SIM_LINK_SEQ_HELLO, 1, APQ_ACTION_NONE, &unstated, 0),
                     SIM_LINK_HELLO);
    assert_int_equal(sim_link_on_action(&lk, RUN, 2, 0, APQ_ACTION_N, &part, 0), SIM_LINK_ACCEPTED);
    assert_int_equal(sim_link_poll(&lk, 1 * MS), SIM_LINK_WAIT);
    assert_int_equal(lk.refused_robot, -1);
    /* a hello from robot 1, built for success 0.8: refused, and the step is never done */
    assert_int_equal(sim_link_on_action(&lk, RUN, SIM_LINK_SEQ_HELLO, 1, APQ_ACTION_NONE, &other, 2 * MS),
                     SIM_LINK_WRONG_ROM);
    assert_int_equal(lk.refused_robot, 1);
    assert_non_null(strstr(lk.refusal, "robot 1: "));
    assert_non_null(strstr(lk.refusal, "success 0.9 (Q16 58982)"));
    assert_non_null(strstr(lk.refusal, "success 0.8 (Q16 52429)"));
    assert_null(strstr(lk.refusal, "gamma"));
    /* its answer does not count; the other robot's does, but the step stays undone */
    assert_int_equal(sim_link_on_action(&lk, RUN, 2, 1, APQ_ACTION_S, &other, 3 * MS), SIM_LINK_WRONG_ROM);
    assert_false(lk.answered[1]);
    assert_int_equal(sim_link_on_action(&lk, RUN, 2, 1, APQ_ACTION_S, &same, 3 * MS), SIM_LINK_ACCEPTED);
    assert_false(sim_link_step_done(&lk));
    /* poll says so first: before a re-send is due and before a silence */
    assert_int_equal(sim_link_poll(&lk, 3 * MS), SIM_LINK_REFUSED);
    assert_int_equal(sim_link_poll(&lk, 100 * S), SIM_LINK_REFUSED);
    assert_int_equal(lk.resends, 0);
    /* the first refusal is the one kept */
    assert_int_equal(sim_link_on_action(&lk, RUN, SIM_LINK_SEQ_HELLO, 0, APQ_ACTION_NONE, &other2, 4 * MS),
                     SIM_LINK_WRONG_ROM);
    assert_int_equal(lk.refused_robot, 1);
    assert_null(strstr(lk.refusal, "gamma"));
    /* also a SHUTDOWN step (the robots are told to stop) is never done */
    sim_link_begin_step(&lk, 1, 5 * MS);
    assert_int_equal(sim_link_on_report(&lk, RUN, 3, 0, 5 * MS), SIM_LINK_ACCEPTED);
    assert_int_equal(sim_link_on_report(&lk, RUN, 3, 1, 5 * MS), SIM_LINK_ACCEPTED);
    assert_false(sim_link_step_done(&lk));
    assert_int_equal(sim_link_poll(&lk, 5 * MS), SIM_LINK_REFUSED);
}

static void test_rom_is_compared_for_every_message_of_a_known_robot(void **state)
{
    static const proc_rom_t other = {GAMMA_Q16, SUCCESS_Q16, -3277}; /* step reward -0.05 */
    /* stale, future and bad actions of the run's robots are compared too */
    static const int64_t seqs[] = {1, 3, INT64_MAX};
    for (size_t i = 0; i < sizeof seqs / sizeof seqs[0]; i++) {
        start(0, 1);
        assert_int_equal(sim_link_on_action(&lk, RUN, seqs[i], 0, APQ_ACTION_N, &other, 0), SIM_LINK_WRONG_ROM);
        assert_int_equal(lk.refused_robot, 0);
        assert_non_null(strstr(lk.refusal, "reward_step -0.04 (Q16 -2621)"));
        assert_non_null(strstr(lk.refusal, "reward_step -0.05 (Q16 -3277)"));
        assert_int_equal(lk.dropped_stale, 0);
    }
    start(0, 1);
    assert_int_equal(sim_link_on_action(&lk, RUN, 2, 1, 77, &other, 0), SIM_LINK_WRONG_ROM);
    assert_int_equal(lk.refused_robot, 1);
    /* not a stranger's: another run's or an unknown robot's message is foreign, not a refusal */
    start(0, 1);
    assert_int_equal(sim_link_on_action(&lk, RUN + 1, 2, 0, APQ_ACTION_N, &other, 0), SIM_LINK_DROP_FOREIGN);
    assert_int_equal(sim_link_on_action(&lk, RUN, 2, APQ_NUM_ROBOTS, APQ_ACTION_N, &other, 0),
                     SIM_LINK_DROP_FOREIGN);
    assert_int_equal(lk.refused_robot, -1);
    answer_both(2, 0);
    assert_true(sim_link_step_done(&lk));
    /* a world that states nothing refuses nothing */
    sim_link_params_t unstated = params;
    unstated.world = (apq_rom_values_t){0, 0, 0};
    sim_link_init(&lk, &unstated);
    sim_link_begin_step(&lk, 0, 0);
    assert_int_equal(sim_link_on_action(&lk, RUN, 1, 0, APQ_ACTION_N, &other, 0), SIM_LINK_ACCEPTED);
    assert_int_equal(sim_link_poll(&lk, 0), SIM_LINK_WAIT);
}

static void test_without_the_parameter_table_the_link_names_the_values_itself(void **state)
{
    /* sim_link needs no host code: with no rom_mismatch it compares alone */
    static const apq_rom_values_t other = {64881, SUCCESS_Q16, -3277}; /* gamma 0.99, step reward -0.05 */
    static const apq_rom_values_t same = {GAMMA_Q16, SUCCESS_Q16, REWARD_STEP_Q16};
    sim_link_params_t plain = params;
    plain.rom_mismatch = NULL;
    sim_link_init(&lk, &plain);
    sim_link_begin_step(&lk, 0, 0);
    assert_int_equal(sim_link_on_action(&lk, RUN, 1, 0, APQ_ACTION_N, &same, 0), SIM_LINK_ACCEPTED);
    assert_int_equal(sim_link_on_action(&lk, RUN, 1, 1, APQ_ACTION_N, &other, 0), SIM_LINK_WRONG_ROM);
    assert_int_equal(lk.refused_robot, 1);
    assert_string_equal(lk.refusal, "robot 1: the ROM was built for gamma 0.99 (Q16 64881) but the world has gamma "
                                    "0.95 (Q16 62259); the ROM was built for reward_step -0.05 (Q16 -3277) but the "
                                    "world has reward_step -0.04 (Q16 -2621)");
    assert_int_equal(sim_link_poll(&lk, 0), SIM_LINK_REFUSED);
}

/* ---- sim_link and apq_link through a hostile fake network ---------------------- */

static sim_map_t map;
static sim_world_t world;
static sim_joint_t joint;
static sim_run_t run;
static apq_agent_t agents[APQ_NUM_ROBOTS];
static apq_link_t robot_link[APQ_NUM_ROBOTS];

typedef struct {
    int kind;                  /* 0 step (to both robots), 1 action, 2 report */
    int64_t run_id, seq;
    int robot, action;
    apq_obs_t obs;
} packet_t;

#define NET_MAX 64
static packet_t net[NET_MAX];
static int net_n;
static rng_t net_rng;

/* Send through the network: lost with 1/4, doubled with 1/8. */
static void net_send(const packet_t *p)
{
    int copies = rng_below(&net_rng, 8) < 2 ? 0 : rng_below(&net_rng, 8) == 0 ? 2 : 1;
    for (int k = 0; k < copies && net_n < NET_MAX; k++) { net[net_n++] = *p; }
}

/* Deliver one packet, taken in random order. */
static int net_take(packet_t *p)
{
    if (net_n == 0) { return 0; }
    int i = (int)rng_below(&net_rng, (uint32_t)net_n);
    *p = net[i];
    net[i] = net[--net_n];
    return 1;
}

static uint32_t lossy_run(const sim_run_params_t *rp, const apq_params_t *ap, uint32_t sums[APQ_NUM_ROBOTS])
{
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) {
        assert_int_equal(apq_init(&agents[r], (uint8_t)r, ap, rng_robot_seed(rp->seed, (unsigned)r)), APQ_OK);
        apq_link_init(&robot_link[r]);
    }
    sim_run_start(&run, &world, &joint, rp);
    rng_seed(&net_rng, 99);
    net_n = 0;
    sim_link_init(&lk, &params);
    int64_t now = 0;
    uint32_t trials = 0;
    for (;;) {
        const apq_obs_t *obs = sim_run_observation(&run);
        int shutdown = (obs->flags & APQ_FLAG_SHUTDOWN) != 0;
        packet_t step = {.kind = 0, .run_id = RUN, .seq = sim_link_begin_step(&lk, shutdown, now), .obs = *obs};
        net_send(&step);
        /* a stranger on the network */
        net_send(&(packet_t){.kind = 1, .run_id = RUN, .seq = lk.seq, .robot = params.num_robots, .action = 0});
        while (!sim_link_step_done(&lk)) {
            packet_t p;
            if (!net_take(&p)) {
                now = sim_link_deadline(&lk);
                assert_int_equal(sim_link_poll(&lk, now), SIM_LINK_RESEND);
                net_send(&step);
                continue;
            }
            now += 10;
            if (p.kind == 0) {
                for (int r = 0; r < APQ_NUM_ROBOTS; r++) {
                    uint8_t a;
                    if (apq_link_on_step(&robot_link[r], &agents[r], p.seq, &p.obs, &a) != APQ_LINK_ANSWER) {
                        continue;
                    }
                    packet_t ans = {.kind = p.obs.flags & APQ_FLAG_SHUTDOWN ? 2 : 1, .run_id = RUN, .seq = p.seq,
                                    .robot = r, .action = a};
                    net_send(&ans);
                }
            } else if (p.kind == 1) {
                static const proc_rom_t rom = PROC_ROM_OF_BUILD; /* as apq_robot states it */
                assert_int_not_equal(sim_link_on_action(&lk, p.run_id, p.seq, p.robot, p.action, &rom, now),
                                     SIM_LINK_WRONG_ROM);
            } else {
                sim_link_on_report(&lk, p.run_id, p.seq, p.robot, now);
            }
            int todo = sim_link_poll(&lk, now);
            assert_int_not_equal(todo, SIM_LINK_SILENT);
            if (todo == SIM_LINK_RESEND) { net_send(&step); }
        }
        if (shutdown) { break; }
        sim_trial_summary_t ts;
        sim_eval_summary_t es;
        if (sim_run_advance(&run, sim_link_actions(&lk), &ts, &es) & SIM_EVENT_TRIAL) { trials++; }
    }
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) { sums[r] = apq_q_checksum(&agents[r]); }
    assert_true(lk.resends > 0);
    assert_true(lk.dropped_foreign > 0);
    assert_true(lk.dropped_stale > 0);
    return trials;
}

static void test_lossy_network_gives_the_driven_run(void **state)
{
    sim_map_error_t err;
    assert_int_equal(sim_map_parse("A...a\n.....\n.....\n.....\nB...b\n", 30, "t.map", &map, &err), SIM_MAP_OK);
    sim_world_params_t wp;
    proc_params_world_defaults(&wp);
    char why[200];
    assert_int_equal(sim_world_init(&world, &map, &wp, why, sizeof why), 0);
    assert_int_equal(sim_joint_solve(&world, 0, &joint, why, sizeof why), 0);
    const sim_run_params_t rp = {.trials = 40, .step_cap = 60, .eval_every = 10, .seed = 3};
    const apq_params_t ap = {.alpha0 = 32768, .alpha_decay_trials = 2000, .epsilon0 = 6554,
                             .epsilon_decay_trials = 500, .sample_len = 4, .informed = 0};
    uint32_t lossy[APQ_NUM_ROBOTS];
    assert_int_equal(lossy_run(&rp, &ap, lossy), 40);
    int64_t lossy_seq = lk.seq;

    sim_drive_t d;
    assert_int_equal(sim_drive_start(&d, &run, &world, &joint, &rp, agents, &ap), APQ_OK);
    sim_drive_step_t st;
    while (sim_drive_step(&d, &st)) {}
    assert_int_equal(st.seq, lossy_seq); /* the SHUTDOWN step has the same seq */
    for (int r = 0; r < APQ_NUM_ROBOTS; r++) {
        assert_int_equal(apq_q_checksum(&agents[r]), lossy[r]);
        assert_true(robot_link[r].duplicates > 0);
    }
}

/* A map of 3 or 4 robots: every step waits for all of them, ids from the
 * count on are foreign, the silent one is named, a SHUTDOWN step needs
 * every report. */
static void test_every_robot_of_the_map_is_waited_for(void **state)
{
    for (int n = 3; n <= APQ_MAX_ROBOTS; n++) {
        sim_link_params_t pn = params;
        pn.num_robots = n;
        sim_link_init(&lk, &pn);
        assert_int_equal(sim_link_begin_step(&lk, 0, 0), 1);
        for (int r = 0; r < n - 1; r++) {
            assert_int_equal(sim_link_on_action(&lk, RUN, 1, r, r, NULL, 10), SIM_LINK_ACCEPTED);
            assert_false(sim_link_step_done(&lk));
        }
        assert_int_equal(sim_link_on_action(&lk, RUN, 1, n, APQ_ACTION_N, NULL, 10), SIM_LINK_DROP_FOREIGN);
        assert_int_equal(lk.dropped_foreign, 1);
        assert_false(sim_link_step_done(&lk));
        /* the last robot is the one still waited for: silent past the startup timeout */
        assert_int_equal(sim_link_poll(&lk, 30 * S + 1), SIM_LINK_SILENT);
        assert_int_equal(lk.silent_robot, n - 1);
        assert_int_equal(sim_link_on_action(&lk, RUN, 1, n - 1, APQ_ACTION_W, NULL, 30 * S + 2), SIM_LINK_ACCEPTED);
        assert_true(sim_link_step_done(&lk));
        for (int r = 0; r < n - 1; r++) { assert_int_equal(sim_link_actions(&lk)[r], r); }
        assert_int_equal(sim_link_actions(&lk)[n - 1], APQ_ACTION_W);
        assert_true(lk.longest_wait_us[n - 1] >= 30 * S + 1);
        /* SHUTDOWN: every robot's report */
        sim_link_begin_step(&lk, 1, 31 * S);
        for (int r = n - 1; r >= 0; r--) {
            assert_false(sim_link_step_done(&lk));
            assert_int_equal(sim_link_on_report(&lk, RUN, 2, r, 31 * S), SIM_LINK_ACCEPTED);
        }
        assert_true(sim_link_step_done(&lk));
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_seq_numbering),
        cmocka_unit_test(test_resend_every_interval),
        cmocka_unit_test(test_startup_timeout_for_the_first_step),
        cmocka_unit_test(test_normal_timeout_after_the_first_step),
        cmocka_unit_test(test_duplicate_answers_keep_the_first),
        cmocka_unit_test(test_stale_and_future_answers_are_dropped),
        cmocka_unit_test(test_hello_is_ignored),
        cmocka_unit_test(test_foreign_run_id_is_dropped),
        cmocka_unit_test(test_unknown_robot_id_is_dropped),
        cmocka_unit_test(test_bad_action_is_dropped),
        cmocka_unit_test(test_undecodable_is_counted),
        cmocka_unit_test(test_reports_complete_a_shutdown_step),
        cmocka_unit_test(test_longest_wait_per_robot),
        cmocka_unit_test(test_a_rom_built_for_another_world_refuses_the_link),
        cmocka_unit_test(test_rom_is_compared_for_every_message_of_a_known_robot),
        cmocka_unit_test(test_without_the_parameter_table_the_link_names_the_values_itself),
        cmocka_unit_test(test_lossy_network_gives_the_driven_run),
        cmocka_unit_test(test_every_robot_of_the_map_is_waited_for),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
