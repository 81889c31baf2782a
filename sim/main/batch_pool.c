/* batch_pool.c - run jobs in worker processes, with a progress line. */
#define _POSIX_C_SOURCE 200809L
#include "batch_pool.h"

#include <stdio.h>
#include <stdlib.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include "proc_util.h"

/* Jobs first, first + stride, ...; a byte to progress_fd after each. */
static int run_worker(size_t njobs, size_t first, size_t stride, batch_job_fn job, void *ctx, int progress_fd)
{
    for (size_t i = first; i < njobs; i += stride) {
        int rc = job(i, ctx);
        if (rc) { return rc; }
        if (progress_fd >= 0 && write(progress_fd, "x", 1) != 1) { return 1; }
    }
    return 0;
}

int batch_pool_run(const char *prog, size_t njobs, size_t workers, batch_job_fn job, void *ctx)
{
    if (workers > njobs) { workers = njobs; }
    if (workers <= 1) { return run_worker(njobs, 0, 1, job, ctx, -1); }
    int rc = 0;
    int fds[2];
    if (pipe(fds) != 0) { perror("pipe"); return 1; }
    pid_t *pids = calloc(workers, sizeof *pids);
    fflush(stdout);
    for (size_t w = 0; w < workers; w++) {
        pids[w] = fork();
        if (pids[w] < 0) { perror("fork"); return 1; }
        if (pids[w] == 0) {
            close(fds[0]);
            _exit(run_worker(njobs, w, workers, job, ctx, fds[1]));
        }
    }
    close(fds[1]);
    double t0 = proc_now(), next = t0 + 2;
    size_t done = 0;
    char b;
    while (read(fds[0], &b, 1) == 1) {
        done++;
        double now = proc_now();
        if (now >= next && done < njobs) {
            double per = (now - t0) / (double)done;
            fprintf(stderr, "batch: %zu/%zu runs done, %zu left, %.1f s elapsed, ~%.0f s left\n", done, njobs,
                    njobs - done, now - t0, per * (double)(njobs - done));
            next = now + 2;
        }
    }
    for (size_t w = 0; w < workers; w++) {
        int st;
        if (waitpid(pids[w], &st, 0) < 0 || !WIFEXITED(st) || WEXITSTATUS(st) != 0) {
            fprintf(stderr, "%s: worker %zu failed\n", prog, w);
            rc = 1;
        }
    }
    free(pids);
    return rc;
}
