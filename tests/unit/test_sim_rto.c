/* test_sim_rto.c - RFC 6298's estimator (sim/sim_rto.c) by hand-computed
 * sequences: the RTO before a sample, the first sample, steady samples down
 * to G and the floor, a jump, the doubling on timeouts (once in a step's
 * first three, then each; the ceiling), what a new step begins with after an ambiguous answer
 * (Karn: no sample from it), the hello's reset, and a 20 ms link. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "sim_rto.h"

static const sim_rto_params_t P = SIM_RTO_PARAMS_DEFAULT; /* 5 ms, 0.15 ms .. 1 s, G 50 us, 1 doubling a step */

static void test_the_rto_before_a_sample_is_the_initial_one(void **state)
{
    sim_rto_t e;
    sim_rto_init(&e, &P);
    assert_int_equal(sim_rto_us(&e), 5000);
    assert_int_equal(e.samples, 0);
    assert_int_equal(e.min_rtt_us, 0);
}

static void test_first_and_second_samples(void **state)
{
    sim_rto_t e;
    sim_rto_init(&e, &P);
    sim_rto_sample(&e, 800);  /* SRTT 800, RTTVAR 400: 800 + 4 * 400 */
    assert_true(e.srtt_us == 800 && e.rttvar_us == 400);
    assert_int_equal(sim_rto_us(&e), 2400);
    sim_rto_sample(&e, 400);  /* RTTVAR 3/4 400 + 1/4 |800 - 400| = 400, SRTT 7/8 800 + 1/8 400 = 750 */
    assert_true(e.srtt_us == 750 && e.rttvar_us == 400);
    assert_int_equal(sim_rto_us(&e), 2350);
    assert_int_equal(e.min_rtt_us, 400);
    assert_int_equal(e.last_rtt_us, 400);
}

static void test_steady_samples_come_down_to_g_and_the_floor(void **state)
{
    sim_rto_t e;
    sim_rto_init(&e, &P);
    /* 100 us each time: RTTVAR 50, 37.5, 28.125, 21.09375, 15.8203125, 11.865234375 */
    const int64_t expect[] = {300, 250, 213, 185, 164, 150};
    for (int i = 0; i < 6; i++) {
        sim_rto_sample(&e, 100);
        assert_int_equal(sim_rto_us(&e), expect[i]);
    }
    /* from here 4 RTTVAR < G: SRTT + G = 150, the floor too */
    for (int i = 0; i < 20; i++) { sim_rto_sample(&e, 100); }
    assert_int_equal(sim_rto_us(&e), 150);
    /* a steady 60 us: SRTT + G = 110 is below the floor of 0.15 ms */
    sim_rto_init(&e, &P);
    for (int i = 0; i < 40; i++) { sim_rto_sample(&e, 60); }
    assert_int_equal(sim_rto_us(&e), 150);
}

static void test_a_jump_of_the_round_trip(void **state)
{
    sim_rto_t e;
    sim_rto_init(&e, &P);
    sim_rto_sample(&e, 100);   /* SRTT 100, RTTVAR 50 */
    sim_rto_sample(&e, 20100); /* RTTVAR 37.5 + 5000 = 5037.5, SRTT 87.5 + 2512.5 = 2600 */
    assert_true(e.srtt_us == 2600 && e.rttvar_us == 5037.5);
    assert_int_equal(sim_rto_us(&e), 22750);
    sim_rto_sample(&e, 20100); /* RTTVAR 3778.125 + 4375 = 8153.125, SRTT 2275 + 2512.5 = 4787.5 */
    assert_int_equal(sim_rto_us(&e), 37400);
}

static void test_timeouts_double_the_rto_a_bounded_number_of_times_a_step(void **state)
{
    sim_rto_t e;
    sim_rto_init(&e, &P);
    sim_rto_sample(&e, 800); /* 2400 */
    sim_rto_timeout(&e);
    sim_rto_timeout(&e);
    assert_int_equal(sim_rto_us(&e), 4800); /* the default: one doubling in the first three timeouts */
    /* the answer came within twice the RTO of the latest re-send, after two timeouts: a loss repaired,
     * the next step starts at 2400 */
    sim_rto_ambiguous(&e, 4800);
    sim_rto_step(&e);
    assert_int_equal(sim_rto_us(&e), 2400);
    /* three timeouts: the next step starts backed off; from the fourth on each one doubles */
    const int64_t seq[] = {4800, 4800, 4800, 9600, 19200, 38400};
    for (int i = 0; i < 6; i++) {
        sim_rto_timeout(&e);
        assert_int_equal(sim_rto_us(&e), seq[i]);
    }
    sim_rto_ambiguous(&e, 100);
    sim_rto_step(&e);
    assert_int_equal(sim_rto_us(&e), 4800);
    sim_rto_params_t four = P;
    four.max_doublings = 4;
    sim_rto_init(&e, &four);
    sim_rto_sample(&e, 800);
    const int64_t expect[] = {4800, 9600, 19200, 38400, 76800, 153600};
    for (int i = 0; i < 6; i++) {
        sim_rto_timeout(&e);
        assert_int_equal(sim_rto_us(&e), expect[i]);
    }
    assert_int_equal(e.timeouts, 6);
    /* the ceiling */
    sim_rto_params_t low = four;
    low.max_us = 10000;
    sim_rto_init(&e, &low);
    sim_rto_sample(&e, 800);
    sim_rto_timeout(&e);
    sim_rto_timeout(&e);
    assert_int_equal(sim_rto_us(&e), 9600);
    sim_rto_timeout(&e);
    assert_int_equal(sim_rto_us(&e), 10000);
}

/* The ceiling for a silence timeout (apq_sim --timeout, 5 s by default):
 * a fiftieth of it when that is below the default's, never under the floor. */
static void test_the_ceiling_is_a_fiftieth_of_the_silence_timeout(void **state)
{
    assert_int_equal(sim_rto_params_for_timeout(P, 5000000).max_us, 100000);
    assert_int_equal(sim_rto_params_for_timeout(P, 2000000).max_us, 40000);
    assert_int_equal(sim_rto_params_for_timeout(P, 100000000).max_us, 1000000); /* never above p's */
    assert_int_equal(sim_rto_params_for_timeout(P, 1000).max_us, 150);          /* nor under the floor */
    assert_int_equal(sim_rto_params_for_timeout(P, 0).max_us, 1000000);         /* no timeout: p's */
    const sim_rto_params_t q = sim_rto_params_for_timeout(P, 5000000);
    assert_int_equal(q.initial_us, P.initial_us);
    assert_int_equal(q.min_us, P.min_us);
    assert_int_equal(q.granularity_us, P.granularity_us);
    assert_int_equal(q.max_doublings, P.max_doublings);
    /* an estimator with those bounds backs off to the fiftieth and no further */
    sim_rto_t e;
    sim_rto_init(&e, &q);
    for (int i = 0; i < 40; i++) { sim_rto_timeout(&e); }
    assert_int_equal(sim_rto_us(&e), 100000);
}

static void test_late_ambiguous_answers_escalate_the_next_steps_until_a_sample(void **state)
{
    sim_rto_t e;
    sim_rto_init(&e, &P);
    sim_rto_sample(&e, 100);
    sim_rto_sample(&e, 100); /* 250 */
    /* the round trip is now longer: each step re-sent, answered 1 ms after the latest re-send (Karn: no sample) */
    const int64_t starts[] = {500, 1000, 2000, 4000};
    for (int i = 0; i < 4; i++) {
        sim_rto_timeout(&e);
        sim_rto_ambiguous(&e, 1000);
        sim_rto_step(&e);
        assert_int_equal(sim_rto_us(&e), starts[i]);
    }
    assert_int_equal(e.samples, 2);
    /* a step answered before its re-send: a sample, and the backoff is over */
    sim_rto_sample(&e, 3000); /* RTTVAR 3/4 * 37.5 + 1/4 * 2900 = 753.125, SRTT 87.5 + 375 = 462.5 */
    assert_int_equal(sim_rto_us(&e), 3475);
    sim_rto_step(&e);
    assert_int_equal(sim_rto_us(&e), 3475);
    /* before any sample every ambiguous answer escalates (the initial RTO may be too short) */
    sim_rto_init(&e, &P);
    sim_rto_timeout(&e);
    sim_rto_ambiguous(&e, 10);
    sim_rto_step(&e);
    assert_int_equal(sim_rto_us(&e), 10000);
    /* a hello forgets the backoff */
    sim_rto_timeout(&e);
    assert_int_equal(sim_rto_us(&e), 20000);
    sim_rto_unback(&e);
    assert_int_equal(sim_rto_us(&e), 5000);
}

/* A 40 ms round trip (20 ms each way) with up to 2 ms of jitter: from the
 * 5 ms start, the steps re-sent and answered late escalate the timer until
 * a sample (step 5: 80 ms); after that the RTO stays above the round trips
 * (but for rare jitter peaks: under 1% of the steps) and within a few ms of it. */
static void test_a_20_ms_link(void **state)
{
    sim_rto_t e;
    sim_rto_init(&e, &P);
    uint32_t x = 12345;
    int steps_to_sample = 0, spurious = 0;
    for (int step = 0; step < 2000; step++) {
        x = x * 1103515245u + 12345u;
        const int64_t rtt = 40000 + (int64_t)((x >> 8) % 2000);
        int64_t sent = 0, t = 0;
        /* the re-sends before the answer comes */
        while (t + sim_rto_us(&e) < rtt) {
            t += sim_rto_us(&e);
            sent = t;
            sim_rto_timeout(&e);
        }
        if (sent == 0) {
            sim_rto_sample(&e, rtt);
            if (steps_to_sample == 0) { steps_to_sample = step + 1; }
        } else {
            if (e.samples > 0) { spurious++; }
            sim_rto_ambiguous(&e, rtt - sent);
        }
        sim_rto_step(&e);
    }
    assert_int_equal(steps_to_sample, 5); /* starts 5, 10, 20, 40 ms re-sent; 80 ms not */
    assert_true(spurious * 100 < 2000); /* fewer than 1% of the steps: 1 in this sequence */
    assert_true(e.srtt_us > 40000 && e.srtt_us < 42000);
    assert_true(sim_rto_us(&e) > 42000 && sim_rto_us(&e) < 46000);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_the_rto_before_a_sample_is_the_initial_one),
        cmocka_unit_test(test_first_and_second_samples),
        cmocka_unit_test(test_steady_samples_come_down_to_g_and_the_floor),
        cmocka_unit_test(test_a_jump_of_the_round_trip),
        cmocka_unit_test(test_timeouts_double_the_rto_a_bounded_number_of_times_a_step),
        cmocka_unit_test(test_the_ceiling_is_a_fiftieth_of_the_silence_timeout),
        cmocka_unit_test(test_late_ambiguous_answers_escalate_the_next_steps_until_a_sample),
        cmocka_unit_test(test_a_20_ms_link),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
