/* serial_sig_bench.c - the host's per-message cost of signing and verifying the
 * serial link's messages (make bench; firmware/arm/sig_bench_arm.c is the
 * Cortex-M4's, in instructions under QEMU).
 *
 * The same code the bridge links (apq_wire_seal, apq_wire_rx_open over
 * firmware/apq_sig.c): for the STEP, ACTION and REPORT, REPS rounds of N
 * signs then N verifies, interleaved (sign, verify, sign, ... per round, the
 * messages in turn), CLOCK_MONOTONIC; ns per message, median and min-max
 * over the rounds. Usage: apq_serial_sig_bench [REPS [N]]. (bench/sig_bench.c:
 * the same for an LCM step_t.) */
#define _POSIX_C_SOURCE 200809L
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "apq_frame.h"
#include "apq_wire.h"

enum { MAX_REPS = 99 };

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    long reps = argc > 1 ? strtol(argv[1], NULL, 10) : 7, n = argc > 2 ? strtol(argv[2], NULL, 10) : 20000;
    if (reps < 1 || reps > MAX_REPS || n < 1 || n > 10000000) {
        fprintf(stderr, "usage: %s [REPS 1..%d [N 1..10000000]]\n", argv[0], MAX_REPS);
        return 2;
    }
    static const struct { uint8_t type; size_t len; const char *name; } msgs[] = {
        {APQ_WIRE_STEP, APQ_WIRE_STEP_LEN, "STEP"},
        {APQ_WIRE_ACTION, APQ_WIRE_ACTION_LEN, "ACTION"},
        {APQ_WIRE_REPORT, APQ_WIRE_REPORT_LEN, "REPORT"}};
    enum { M = sizeof msgs / sizeof msgs[0] };
    static double sign_ns[M][MAX_REPS], verify_ns[M][MAX_REPS];
    apq_sig_key_t key;
    for (int i = 0; i < APQ_SIG_KEY_BYTES; i++) { key.bytes[i] = (uint8_t)(0xA5 ^ i); }
    apq_sig_tx_t tx;
    apq_wire_rx_t rx;
    apq_sig_tx_init(&tx, &key, APQ_SIG_SENDER_BRIDGE, 1000);
    apq_wire_rx_init(&rx);
    apq_wire_rx_key(&rx, &key, APQ_SIG_SENDER_BIT(APQ_SIG_SENDER_BRIDGE), 1000);
    uint8_t *buf = malloc((size_t)n * APQ_FRAME_MAX_PAYLOAD);
    if (!buf) { return 1; }
    for (long r = 0; r < reps; r++) {
        for (int m = 0; m < M; m++) {
            size_t signed_len = 0;
            double t0 = now_ns();
            for (long i = 0; i < n; i++) {
                uint8_t *p = buf + (size_t)i * APQ_FRAME_MAX_PAYLOAD;
                memset(p, (int)(i & 0xFF), msgs[m].len);
                p[0] = msgs[m].type;
                signed_len = apq_wire_seal(&tx, p, msgs[m].len);
            }
            sign_ns[m][r] = (now_ns() - t0) / (double)n;
            t0 = now_ns();
            long bad = 0;
            for (long i = 0; i < n; i++) {
                size_t len;
                bad += apq_wire_rx_open(&rx, buf + (size_t)i * APQ_FRAME_MAX_PAYLOAD, signed_len, &len) != msgs[m].type;
            }
            verify_ns[m][r] = (now_ns() - t0) / (double)n;
            if (bad) {
                fprintf(stderr, "%s: %ld signed messages were not accepted\n", argv[0], bad);
                return 1;
            }
        }
    }
    for (int m = 0; m < M; m++) {
        qsort(sign_ns[m], (size_t)reps, sizeof(double), cmp);
        qsort(verify_ns[m], (size_t)reps, sizeof(double), cmp);
        printf("signing on the host, %-6s %3zu bytes: sign %.0f ns (%.0f-%.0f), verify %.0f ns (%.0f-%.0f) per message, "
               "median (min-max) of %ld rounds of %ld\n",
               msgs[m].name, msgs[m].len, sign_ns[m][reps / 2], sign_ns[m][0], sign_ns[m][reps - 1],
               verify_ns[m][reps / 2], verify_ns[m][0], verify_ns[m][reps - 1], reps, n);
    }
    free(buf);
    return 0;
}
