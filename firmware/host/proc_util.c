/* proc_util.c - option parsing and clocks for the process mains. */
#define _POSIX_C_SOURCE 200809L
#include "proc_util.h"

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

volatile int proc_stop_requested = 0;

int proc_parse_double(const char *prog, const char *opt, const char *text, double lo, double hi, double *out)
{
    char *end;
    errno = 0;
    double v = strtod(text, &end);
    if (errno != 0 || end == text || *end != '\0' || !isfinite(v)) {
        fprintf(stderr, "%s: --%s expects a number, got '%s'\n", prog, opt, text);
        return 0;
    }
    if (v < lo || v > hi) {
        fprintf(stderr, "%s: --%s %s is out of range [%g, %g]\n", prog, opt, text, lo, hi);
        return 0;
    }
    *out = v;
    return 1;
}

int proc_parse_i64(const char *prog, const char *opt, const char *text, int64_t lo, int64_t hi, int64_t *out)
{
    char *end;
    errno = 0;
    long long v = strtoll(text, &end, 10);
    if (errno != 0 || end == text || *end != '\0') {
        fprintf(stderr, "%s: --%s expects an integer, got '%s'\n", prog, opt, text);
        return 0;
    }
    if (v < lo || v > hi) {
        fprintf(stderr, "%s: --%s %s is out of range [%" PRId64 ", %" PRId64 "]\n", prog, opt, text, lo, hi);
        return 0;
    }
    *out = v;
    return 1;
}

int proc_parse_u64(const char *prog, const char *opt, const char *text, uint64_t *out)
{
    char *end;
    errno = 0;
    if (text[0] == '-') {
        fprintf(stderr, "%s: --%s expects a non-negative integer, got '%s'\n", prog, opt, text);
        return 0;
    }
    unsigned long long v = strtoull(text, &end, 0);
    if (errno != 0 || end == text || *end != '\0') {
        fprintf(stderr, "%s: --%s expects a non-negative integer, got '%s'\n", prog, opt, text);
        return 0;
    }
    *out = v;
    return 1;
}

double proc_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

static void on_stop(int sig)
{
    (void)sig;
    proc_stop_requested = 1;
}

void proc_install_stop_signals(void)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_stop;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
}

