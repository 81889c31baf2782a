/* proc_lcm.c - LCM waiting with sub-millisecond timeouts (the mains only). */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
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
