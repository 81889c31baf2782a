/* proc_util.h - small helpers shared by the process mains (not the cores):
 * strict option parsing, the monotonic clock, signal-safe stop flags. */
#ifndef PROC_UTIL_H
#define PROC_UTIL_H

#include <stddef.h>
#include <stdint.h>

#define PROC_DEFAULT_LCM_URL "udpm://239.255.76.67:7667?ttl=0"
#define PROC_DEFAULT_PREFIX "APQ_"

/* Each returns 1 on success, 0 (with a message on stderr naming `prog` and
 * `opt`) when the text is not a number or lies outside [lo, hi]. */
int proc_parse_double(const char *prog, const char *opt, const char *text, double lo, double hi, double *out);
int proc_parse_i64(const char *prog, const char *opt, const char *text, int64_t lo, int64_t hi, int64_t *out);
int proc_parse_u64(const char *prog, const char *opt, const char *text, uint64_t *out);
/* 1 when the file `path` of option --opt can be written (created, then removed, when missing); else 0
 * after "prog: --opt path: cannot write: why". For checks at start, so that a bad path exits 2 before
 * any work, not 1 at the end. */
int proc_check_writable(const char *prog, const char *opt, const char *path);

/* Wait up to `seconds` (sub-millisecond) for an LCM message and dispatch it:
 * 1 dispatched, 0 timed out or interrupted, -1 error. */
struct _lcm_t;
int proc_lcm_wait(struct _lcm_t *lcm, double seconds);

/* ---- the run's LCM buses (lcmtypes/README.md, "Buses") ----------------
 * The protocol runs on three buses, so that nothing receives traffic it
 * does not need: the step bus (<prefix>STEP: simulator -> robots), the
 * answer bus (<prefix>ACTION and <prefix>ROBOT: robots -> simulator) and the
 * records bus (<prefix>RUN, TRIAL, EVAL, ROBOT, SUMMARY, SAMPLE: simulator
 * -> logs and live views). They come from the one --lcm-url: a udpm URL with
 * port P gives the ports P, P+1, P+2 (same group and options); any other
 * provider carries all three on its one URL. Each bus can be set outright
 * (--step-url, --answer-url, --records-url), e.g. for a lab network. */
enum { PROC_BUS_STEP = 0, PROC_BUS_ANSWER = 1, PROC_BUS_RECORDS = 2, PROC_NUM_BUSES = 3 };
#define PROC_URL_MAX 512

typedef struct {
    char url[PROC_NUM_BUSES][PROC_URL_MAX];
    int derived_ports; /* 1: a udpm URL, one port per bus; 0: the one URL for every bus */
} proc_buses_t;

extern const char *const proc_bus_names[PROC_NUM_BUSES]; /* "step", "answer", "records" */

/* The buses of `base`, then any non-NULL, non-empty override[bus] in place
 * of its derived URL. 0, or -1 with the reason in `why` (a udpm URL with no
 * or a bad port, a port above 65533, a URL too long). Pure: no LCM. */
int proc_buses_derive(const char *base, const char *const override[PROC_NUM_BUSES], proc_buses_t *out, char *why,
                      size_t size);

/* Open an lcm_t for each bus in `mask` (bits 1 << PROC_BUS_*); buses with
 * the same URL share one instance. 0, or -1 after a message naming `prog`
 * and the URL (everything opened is closed again). Only an instance that
 * subscribes opens a receive socket (LCM sets that up on the first
 * subscription), so a publish-only bus costs its process nothing to hear. */
int proc_buses_open(const proc_buses_t *b, unsigned mask, struct _lcm_t *lcm[PROC_NUM_BUSES], const char *prog);
void proc_buses_close(struct _lcm_t *lcm[PROC_NUM_BUSES]);

double proc_now(void);           /* monotonic seconds */
void proc_install_stop_signals(void); /* SIGINT/SIGTERM set proc_stop_requested */
extern volatile int proc_stop_requested;

#endif
