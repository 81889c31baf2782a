/* bench/env_step.c - the world's own step rate through sim_env.h, in C: the
 * floor under apq_tools.env's steps/s (bench/env_bench.py measures both and
 * calls the difference the binding's overhead).
 *
 * usage: apq_env_step MAP ACTIONS_FILE REPEAT
 * ACTIONS_FILE holds num_robots bytes a step (the actions bench/env_bench.py
 * drives the Python env with); the loop steps through it REPEAT times,
 * resetting when an episode ends, as the Python loop does. Linked against
 * build/lib/libapq_world.so, the library the binding loads. Prints
 * "steps wall_seconds cpu_seconds" of the step loop only. */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "sim_env.h"

static char *slurp(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f) { perror(path); return NULL; }
    static char buf[1 << 24];
    *len = fread(buf, 1, sizeof buf, f);
    fclose(f);
    return buf;
}

int main(int argc, char **argv)
{
    if (argc != 4) {
        fprintf(stderr, "usage: %s MAP ACTIONS_FILE REPEAT\n", argv[0]);
        return 2;
    }
    static char map_text[SIM_MAP_MAX_TEXT];
    FILE *mf = fopen(argv[1], "rb");
    if (!mf) { perror(argv[1]); return 2; }
    size_t map_len = fread(map_text, 1, sizeof map_text, mf);
    fclose(mf);
    size_t n_bytes;
    const char *acts = slurp(argv[2], &n_bytes);
    if (!acts) { return 2; }
    const long repeat = atol(argv[3]);
    static sim_env_t env;
    /* the parameter table's defaults (apq_tools.env's) */
    const sim_env_params_t p = {{0.9, 0.4, -0.04, -0.1, 0, -0.15}, 2000};
    char why[800];
    if (sim_env_init(&env, map_text, map_len, argv[1], &p, why, sizeof why) != 0) {
        fprintf(stderr, "%s: %s\n", argv[0], why);
        return 2;
    }
    const size_t n = (size_t)sim_env_num_robots(&env);
    if (n_bytes < n || repeat < 1) { fprintf(stderr, "%s: no actions or bad REPEAT\n", argv[0]); return 2; }
    const size_t steps = n_bytes / n;
    sim_env_seed(&env, 1);
    sim_env_reset(&env, 0, 0, NULL);
    sim_env_step_t out;
    uint64_t sink = 0;
    struct timespec t0, t1, c0, c1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c0);
    for (long k = 0; k < repeat; k++) {
        for (size_t s = 0; s < steps; s++) {
            sim_env_step(&env, (const uint8_t *)acts + s * n, &out);
            sink += out.pos[0];
            if (out.terminated || out.truncated) { sim_env_reset(&env, 0, 0, NULL); }
        }
    }
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c1);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    const double dt = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
    const double dc = (double)(c1.tv_sec - c0.tv_sec) + 1e-9 * (double)(c1.tv_nsec - c0.tv_nsec);
    const double total = (double)steps * (double)repeat;
    /* the sink's bit keeps the loop's results used */
    printf("%.0f %.6f %.6f %llu\n", total, dt, dc, (unsigned long long)(sink & 1u));
    return 0;
}
