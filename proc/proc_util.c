/* proc_util.c - option parsing and clocks for the process mains. */
#define _POSIX_C_SOURCE 200809L
#include "proc_util.h"

#include <ctype.h>
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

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

int proc_check_writable(const char *prog, const char *opt, const char *path)
{
    int fd = open(path, O_WRONLY | O_CREAT | O_EXCL, 0644);
    int created = fd >= 0;
    if (fd < 0 && errno == EEXIST) { fd = open(path, O_WRONLY); }
    if (fd < 0) {
        fprintf(stderr, "%s: --%s %s: cannot write: %s\n", prog, opt, path, strerror(errno));
        return 0;
    }
    close(fd);
    if (created) { unlink(path); }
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


/* ---- buses ------------------------------------------------------------- */
const char *const proc_bus_names[PROC_NUM_BUSES] = {"step", "answer", "records"};

#define UDPM "udpm://"
#define LCM_DEFAULT_NETWORK "239.255.76.67:7667" /* what LCM's udpm provider takes for an empty address */

/* The derived URLs of `base` into out: 0, or -1 with the reason. */
static int derive(const char *base, proc_buses_t *out, char *why, size_t size)
{
    if (strlen(base) >= PROC_URL_MAX - 8) {
        snprintf(why, size, "the LCM URL is longer than %d characters", PROC_URL_MAX - 8);
        return -1;
    }
    if (strncmp(base, UDPM, strlen(UDPM)) != 0) {
        for (int k = 0; k < PROC_NUM_BUSES; k++) { snprintf(out->url[k], PROC_URL_MAX, "%s", base); }
        return 0;
    }
    const char *network = base + strlen(UDPM);
    size_t net_len = strcspn(network, "?");
    const char *args = network + net_len; /* "" or "?ttl=0..." */
    char net[PROC_URL_MAX];
    snprintf(net, sizeof net, "%.*s", (int)net_len, network);
    if (net[0] == '\0') { snprintf(net, sizeof net, "%s", LCM_DEFAULT_NETWORK); }
    char *colon = strrchr(net, ':');
    if (!colon) {
        snprintf(why, size, "the udpm URL '%s' names no port (udpm://GROUP:PORT?...), so the buses' ports "
                            "P, P+1, P+2 cannot be derived", base);
        return -1;
    }
    *colon = '\0';
    const char *port_text = colon + 1;
    char *end;
    errno = 0;
    long port = strtol(port_text, &end, 10);
    if (errno || end == port_text || *end || !isdigit((unsigned char)port_text[0]) || port < 1 ||
        port > 65535 - (PROC_NUM_BUSES - 1)) {
        snprintf(why, size, "the udpm URL '%s' has port '%s': the buses need ports P, P+1, P+2 with P in "
                            "1..%d", base, port_text, 65535 - (PROC_NUM_BUSES - 1));
        return -1;
    }
    for (int k = 0; k < PROC_NUM_BUSES; k++) {
        int n = snprintf(out->url[k], PROC_URL_MAX, "%s%s:%ld%s", UDPM, net, port + k, args);
        if (n < 0 || n >= PROC_URL_MAX) {
            snprintf(why, size, "the LCM URL is longer than %d characters", PROC_URL_MAX - 8);
            return -1;
        }
    }
    out->derived_ports = 1;
    return 0;
}

int proc_buses_derive(const char *base, const char *const override[PROC_NUM_BUSES], proc_buses_t *out, char *why,
                      size_t size)
{
    memset(out, 0, sizeof *out);
    why[0] = '\0';
    int given = 0;
    for (int k = 0; override && k < PROC_NUM_BUSES; k++) {
        if (!override[k] || !override[k][0]) { continue; }
        if (strlen(override[k]) >= PROC_URL_MAX) {
            snprintf(why, size, "the %s bus URL is longer than %d characters", proc_bus_names[k], PROC_URL_MAX - 1);
            return -1;
        }
        given++;
    }
    /* With every bus given, the base URL is not used and need not derive. */
    if (derive(base, out, why, size) != 0 && given < PROC_NUM_BUSES) { return -1; }
    why[0] = '\0';
    for (int k = 0; override && k < PROC_NUM_BUSES; k++) {
        if (override[k] && override[k][0]) { snprintf(out->url[k], PROC_URL_MAX, "%s", override[k]); }
    }
    return 0;
}
