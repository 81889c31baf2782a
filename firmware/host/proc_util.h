/* proc_util.h - small helpers shared by the process mains (not the cores):
 * strict option parsing, the monotonic clock, signal-safe stop flags. */
#ifndef PROC_UTIL_H
#define PROC_UTIL_H

#include <stdint.h>

#define PROC_DEFAULT_LCM_URL "udpm://239.255.76.67:7667?ttl=0"
#define PROC_DEFAULT_PREFIX "APQ_"

/* Each returns 1 on success, 0 (with a message on stderr naming `prog` and
 * `opt`) when the text is not a number or lies outside [lo, hi]. */
int proc_parse_double(const char *prog, const char *opt, const char *text, double lo, double hi, double *out);
int proc_parse_i64(const char *prog, const char *opt, const char *text, int64_t lo, int64_t hi, int64_t *out);
int proc_parse_u64(const char *prog, const char *opt, const char *text, uint64_t *out);

/* Wait up to `seconds` (sub-millisecond) for an LCM message and dispatch it:
 * 1 dispatched, 0 timed out or interrupted, -1 error. */
struct _lcm_t;
int proc_lcm_wait(struct _lcm_t *lcm, double seconds);

double proc_now(void);           /* monotonic seconds */
void proc_install_stop_signals(void); /* SIGINT/SIGTERM set proc_stop_requested */
extern volatile int proc_stop_requested;

#endif
