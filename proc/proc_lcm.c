/* proc_lcm.c - LCM for the mains only: waiting with sub-millisecond
 * timeouts, and the run's buses (proc_util.h) opened and closed. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <sys/select.h>

#include <lcm/lcm.h>

#include "proc_util.h"

int proc_lcm_wait(lcm_t *lcm, double seconds)
{
    int fd = lcm_get_fileno(lcm);
    fd_set rd;
    FD_ZERO(&rd);
    FD_SET(fd, &rd);
    if (seconds < 0) { seconds = 0; }
    struct timeval tv = {.tv_sec = (time_t)seconds,
                         .tv_usec = (suseconds_t)((seconds - (double)(time_t)seconds) * 1e6)};
    int rc = select(fd + 1, &rd, NULL, NULL, &tv);
    if (rc < 0) { return errno == EINTR ? 0 : -1; }
    if (rc == 0) { return 0; }
    return lcm_handle(lcm) == 0 ? 1 : -1;
}

int proc_buses_open(const proc_buses_t *b, unsigned mask, lcm_t *lcm[PROC_NUM_BUSES], const char *prog)
{
    for (int k = 0; k < PROC_NUM_BUSES; k++) { lcm[k] = NULL; }
    for (int k = 0; k < PROC_NUM_BUSES; k++) {
        if (!(mask & (1u << k))) { continue; }
        for (int j = 0; j < k && !lcm[k]; j++) {
            if (lcm[j] && strcmp(b->url[j], b->url[k]) == 0) { lcm[k] = lcm[j]; }
        }
        if (lcm[k]) { continue; }
        lcm[k] = lcm_create(b->url[k]);
        if (!lcm[k]) {
            fprintf(stderr, "%s: cannot open LCM provider '%s' (the %s bus)\n", prog, b->url[k], proc_bus_names[k]);
            proc_buses_close(lcm);
            return -1;
        }
    }
    return 0;
}

void proc_buses_close(lcm_t *lcm[PROC_NUM_BUSES])
{
    for (int k = 0; k < PROC_NUM_BUSES; k++) {
        if (!lcm[k]) { continue; }
        lcm_t *one = lcm[k];
        for (int j = k; j < PROC_NUM_BUSES; j++) {
            if (lcm[j] == one) { lcm[j] = NULL; }
        }
        lcm_destroy(one);
    }
}
