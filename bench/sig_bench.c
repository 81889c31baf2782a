/* sig_bench.c - the host cost of signing (firmware/apq_sig.h): ns per sign
 * and per verify (apq_sig_accept, a receiver's whole check) of one encoded
 * step_t, the message every lockstep round carries. BENCH_SIG_REPS (7)
 * repetitions of BENCH_SIG_N (200000) sign+verify pairs: median [min - max].
 * The benchmark's own, not part of the system. */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "apq_sig.h"
#include "apq_step_t.h"

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec / 1e9;
}

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static int env_int(const char *name, int def)
{
    const char *s = getenv(name);
    return s && atoi(s) > 0 ? atoi(s) : def;
}

int main(void)
{
    const int reps = env_int("BENCH_SIG_REPS", 7), n = env_int("BENCH_SIG_N", 200000);
    apq_sig_key_t key;
    for (int i = 0; i < APQ_SIG_KEY_BYTES; i++) { key.bytes[i] = (uint8_t)(i * 37 + 1); }
    apq_step_t m;
    memset(&m, 0, sizeof m);
    m.run_id = 1234567;
    m.map_hash = 0x164A7D03;
    m.num_robots = 2;
    uint8_t buf[128 + APQ_SIG_TRAILER_BYTES];
    const int len = apq_step_t_encode(buf, 0, 128, &m);
    if (len <= 0) { return 1; }
    double sign_ns[64], verify_ns[64];
    volatile unsigned sink = 0;
    for (int r = 0; r < reps && r < 64; r++) {
        apq_sig_tx_t tx;
        apq_sig_rx_t rx;
        apq_sig_tx_init(&tx, &key, APQ_SIG_SENDER_SIM, 1000);
        apq_sig_rx_init(&rx);
        double t_sign = 0, t_verify = 0;
        for (int i = 0; i < n; i++) {
            m.seq = i;
            apq_step_t_encode(buf, 0, 128, &m); /* not timed: what is sent anyway */
            double t0 = now_s();
            size_t sl = apq_sig_sign(&tx, "APQ_STEP", buf, (size_t)len, sizeof buf);
            double t1 = now_s();
            apq_sig_verdict_t v = apq_sig_accept(&rx, &key, APQ_SIG_SENDER_BIT(APQ_SIG_SENDER_SIM), "APQ_STEP", buf, sl,
                                                 NULL, NULL);
            double t2 = now_s();
            sink += (unsigned)v;
            t_sign += t1 - t0;
            t_verify += t2 - t1;
        }
        if (sink != 0) { fprintf(stderr, "sig_bench: a verify failed\n"); return 1; }
        sign_ns[r] = t_sign / n * 1e9;
        verify_ns[r] = t_verify / n * 1e9;
    }
    double both[64];
    for (int r = 0; r < reps; r++) { both[r] = sign_ns[r] + verify_ns[r]; }
    qsort(sign_ns, (size_t)reps, sizeof(double), cmp_double);
    qsort(verify_ns, (size_t)reps, sizeof(double), cmp_double);
    qsort(both, (size_t)reps, sizeof(double), cmp_double);
    printf("signing, host: a %d-byte step_t + 24-byte trailer (BLAKE2s-64), %d x %d: sign %.0f ns [%.0f - %.0f], "
           "verify %.0f ns [%.0f - %.0f], sign+verify %.0f ns [%.0f - %.0f] (median [min - max], incl. ~20 ns clock reads)\n",
           len, reps, n, sign_ns[reps / 2], sign_ns[0], sign_ns[reps - 1], verify_ns[reps / 2], verify_ns[0],
           verify_ns[reps - 1], both[reps / 2], both[0], both[reps - 1]);
    return 0;
}
