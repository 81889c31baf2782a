/* batch_pool.h - run jobs 0 .. n-1 in worker processes (apq_batch --jobs).
 *
 * Worker w of `workers` runs jobs w, w + workers, w + 2 * workers, ... in
 * order and stops at the first that fails. With more than one worker the
 * jobs run in forked processes and a progress line goes to stderr every 2 s
 * while jobs are left; one worker runs them in this process. Knows nothing
 * of maps or agents. */
#ifndef BATCH_POOL_H
#define BATCH_POOL_H

#include <stddef.h>

/* Job `index`; 0 on success, else the exit code to give. */
typedef int (*batch_job_fn)(size_t index, void *ctx);

/* 0 when every job succeeded; else a job's code (one worker) or 1 after
 * "<prog>: worker W failed" (several). */
int batch_pool_run(const char *prog, size_t njobs, size_t workers, batch_job_fn job, void *ctx);

#endif
