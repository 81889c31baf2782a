/* mapf_bench.c - THE BENCHMARK of the N-robot joint search (sim/sim_mapf.h),
 * not part of the system: `make bench`'s "4 agents on a 32x32 map with 20%
 * obstacles" (issue 17's goal: within 10 s).
 *
 * Each instance is a generated map: side x side cells, exactly
 * round(obstacles x cells) of them walls, drawn by rng.h from the instance's
 * seed; the robots' starts and goals are 2N distinct free cells of the
 * largest 4-connected free region (so every goal can be reached alone).
 * Both objectives are solved (sum, then makespan) under the limits given;
 * the time is the wall clock of the two searches together.
 *
 * usage: apq_mapf_bench [--instances K] [--seed S] [--side N] [--obstacles P] [--robots N] [--layout L]
 *                       [--max-seconds T] [--max-mib M] [--print]
 * Prints one line per instance, then the median time with [min - max] and
 * how many were solved within the limits (exit 0 either way; 2 for bad options). --print writes each map (the
 * text format, starts A-D, goals a-d) before its line. */
#define _POSIX_C_SOURCE 200809L
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "proc_params.h"
#include "proc_util.h"
#include "rng.h"
#include "sim_mapf.h"
#include "sim_world.h"

static sim_map_t map;
static sim_world_t world;
static sim_mapf_t res;

/* The largest 4-connected free region's cells into out; their count. */
static int largest_region(int *out)
{
    static int comp[SIM_MAP_MAX_CELLS], queue[SIM_MAP_MAX_CELLS];
    const int cells = sim_map_cells(&map);
    int best = -1, best_n = 0, ncomp = 0;
    for (int c = 0; c < cells; c++) { comp[c] = -1; }
    for (int c = 0; c < cells; c++) {
        if (map.wall[c] || comp[c] >= 0) { continue; }
        int head = 0, tail = 0;
        comp[c] = ncomp;
        queue[tail++] = c;
        while (head < tail) {
            int t = queue[head++];
            for (int a = 0; a < 4; a++) {
                int nb = sim_map_neighbour(&map, t, a);
                if (nb >= 0 && !map.wall[nb] && comp[nb] < 0) {
                    comp[nb] = ncomp;
                    queue[tail++] = nb;
                }
            }
        }
        if (tail > best_n) { best_n = tail; best = ncomp; }
        ncomp++;
    }
    int n = 0;
    for (int c = 0; c < cells; c++) {
        if (comp[c] == best) { out[n++] = c; }
    }
    return n;
}

enum { LAYOUT_RANDOM, LAYOUT_CROSS, LAYOUT_CENTRE };

/* The region cell nearest (Manhattan) to (x, y), among those not yet taken. */
static int nearest(const int *region, int n, const uint8_t *taken, int x, int y)
{
    int best = -1, bd = 1 << 30;
    for (int k = 0; k < n; k++) {
        const int c = region[k], d = abs(c % map.width - x) + abs(c / map.width - y);
        if (!taken[c] && d < bd) { bd = d; best = c; }
    }
    return best;
}

static int make_map(uint64_t seed, int side, double obstacles, int robots, int layout)
{
    rng_t rng;
    rng_seed(&rng, seed);
    memset(&map, 0, sizeof map);
    map.width = map.height = side;
    map.num_robots = robots;
    snprintf(map.name, sizeof map.name, "random%d_%llu", side, (unsigned long long)seed);
    const int cells = side * side, walls = (int)(obstacles * cells + 0.5);
    static int order[SIM_MAP_MAX_CELLS], region[SIM_MAP_MAX_CELLS];
    for (int c = 0; c < cells; c++) { order[c] = c; }
    for (int k = 0; k < walls; k++) { /* a partial shuffle: the first `walls` cells */
        int j = k + (int)rng_below(&rng, (uint32_t)(cells - k));
        int t = order[k];
        order[k] = order[j];
        order[j] = t;
        map.wall[order[k]] = 1;
    }
    int n = largest_region(region);
    if (n < 2 * robots) { return -1; }
    if (layout == LAYOUT_CROSS) { /* corner to opposite corner: every path crosses the middle */
        static uint8_t taken[SIM_MAP_MAX_CELLS];
        memset(taken, 0, sizeof taken);
        static const int corner[4][2] = {{0, 0}, {1, 1}, {1, 0}, {0, 1}}; /* x, y as 0 or side - 1 */
        for (int r = 0; r < robots; r++) {
            const int sx = corner[r][0] * (side - 1), sy = corner[r][1] * (side - 1);
            const int st = nearest(region, n, taken, sx, sy);
            if (st < 0 || st >= SIM_MAP_MAX_CELLS) { return -1; }
            taken[st] = 1;
            const int go = nearest(region, n, taken, side - 1 - sx, side - 1 - sy);
            if (go < 0 || go >= SIM_MAP_MAX_CELLS) { return -1; }
            taken[go] = 1;
            map.start[r] = (uint16_t)st;
            map.goal[r] = (uint16_t)go;
        }
        return 0;
    }
    if (layout == LAYOUT_CENTRE) { /* starts and goals drawn from the central region cells only */
        int m = 0;
        for (int k = 0; k < n; k++) {
            const int x = region[k] % side, y = region[k] / side, lo = side / 2 - 4, hi = side / 2 + 4;
            if (x >= lo && x < hi && y >= lo && y < hi) { region[m++] = region[k]; }
        }
        n = m;
        if (n < 2 * robots) { return -1; }
    }
    for (int k = 0; k < 2 * robots; k++) {
        int j = k + (int)rng_below(&rng, (uint32_t)(n - k));
        int t = region[k];
        region[k] = region[j];
        region[j] = t;
    }
    for (int r = 0; r < robots; r++) {
        map.start[r] = (uint16_t)region[2 * r];
        map.goal[r] = (uint16_t)region[2 * r + 1];
    }
    return 0;
}

static void print_map(void)
{
    for (int y = 0; y < map.height; y++) {
        for (int x = 0; x < map.width; x++) {
            const int c = y * map.width + x;
            char ch = map.wall[c] ? '#' : '.';
            for (int r = 0; r < map.num_robots; r++) {
                if (map.start[r] == c) { ch = (char)('A' + r); }
                if (map.goal[r] == c) { ch = (char)('a' + r); }
            }
            putchar(ch);
        }
        putchar('\n');
    }
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    const char *prog = argv[0];
    double instances = 9, seed = 1, side = 32, robots = 4, obstacles = 0.2, max_seconds = 60, max_mib = 1024;
    int print = 0, ok = 1, c, layout = LAYOUT_RANDOM;
    static const char *const layouts[] = {"random", "cross", "centre"};
    enum { O_INST = 1, O_SEED, O_SIDE, O_OBST, O_ROBOTS, O_MAXS, O_MIB, O_PRINT, O_HELP, O_LAYOUT };
    static const struct option opts[] = {{"instances", 1, 0, O_INST}, {"seed", 1, 0, O_SEED},
                                         {"side", 1, 0, O_SIDE}, {"obstacles", 1, 0, O_OBST},
                                         {"robots", 1, 0, O_ROBOTS}, {"max-seconds", 1, 0, O_MAXS},
                                         {"max-mib", 1, 0, O_MIB}, {"print", 0, 0, O_PRINT},
                                         {"help", 0, 0, O_HELP}, {"layout", 1, 0, O_LAYOUT}, {0, 0, 0, 0}};
    while (ok && (c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
        switch (c) {
        case O_INST: ok = proc_parse_double(prog, "instances", optarg, 1, 10000, &instances); break;
        case O_SEED: ok = proc_parse_double(prog, "seed", optarg, 0, 1e15, &seed); break;
        case O_SIDE: ok = proc_parse_double(prog, "side", optarg, 3, SIM_MAP_MAX_SIDE, &side); break;
        case O_OBST: ok = proc_parse_double(prog, "obstacles", optarg, 0, 0.9, &obstacles); break;
        case O_ROBOTS: ok = proc_parse_double(prog, "robots", optarg, 2, APQ_MAX_ROBOTS, &robots); break;
        case O_MAXS: ok = proc_parse_double(prog, "max-seconds", optarg, 0, 1e6, &max_seconds); break;
        case O_MIB: ok = proc_parse_double(prog, "max-mib", optarg, 1, 1 << 20, &max_mib); break;
        case O_PRINT: print = 1; break;
        case O_LAYOUT:
            for (layout = 0; layout < 3 && strcmp(optarg, layouts[layout]) != 0; layout++) {}
            if (layout == 3) {
                fprintf(stderr, "%s: --layout: random, cross or centre, not '%s'\n", prog, optarg);
                ok = 0;
            }
            break;
        case O_HELP: case 'h':
            printf("usage: %s [--instances K] [--seed S] [--side N] [--obstacles P] [--robots N]\n"
                   "          [--layout random|cross|centre] [--max-seconds T] [--max-mib M] [--print]\n"
                   "The N-robot joint search (sim_mapf) on K generated maps (seeds S..S+K-1): defaults 9\n"
                   "instances, seed 1, 32x32, 20%% obstacles, 4 robots, 60 s and 1024 MiB a search.\n"
                   "Layouts: random (starts and goals anywhere in the largest free region), cross (each\n"
                   "robot from a corner to the opposite one), centre (all in the central 8x8 block).\n",
                   prog);
            return 0;
        default: ok = 0; break;
        }
    }
    if (!ok || optind != argc) {
        fprintf(stderr, "Try '%s --help'.\n", prog);
        return 2;
    }
    sim_world_params_t wp;
    proc_params_world_defaults(&wp);
    sim_mapf_limits_t lim;
    sim_mapf_default_limits(&lim);
    lim.max_seconds = max_seconds;
    lim.max_bytes = (uint64_t)(max_mib * 1024 * 1024);
    const int k_inst = (int)instances;
    double *times = calloc((size_t)k_inst, sizeof *times);
    if (!times) { return 2; }
    int solved = 0;
    printf("layout %s, %d robots, %dx%d, %.0f%% obstacles, limits %.0f s and %.0f MiB a search\n", layouts[layout], (int)robots,
           (int)side, (int)side, 100 * obstacles, max_seconds, max_mib);
    for (int k = 0; k < k_inst; k++) {
        const uint64_t s = (uint64_t)seed + (uint64_t)k;
        char why[300];
        if (make_map(s, (int)side, obstacles, (int)robots, layout) != 0) {
            fprintf(stderr, "%s: seed %llu: too few free cells\n", prog, (unsigned long long)s);
            return 2;
        }
        if (print) { print_map(); }
        if (sim_world_init(&world, &map, &wp, why, sizeof why) != 0) {
            fprintf(stderr, "%s: %s\n", prog, why);
            return 2;
        }
        double t0 = proc_now();
        if (sim_mapf_solve(&world, SIM_MAPF_BOTH, &lim, &res, why, sizeof why) != 0) {
            fprintf(stderr, "%s: %s\n", prog, why);
            return 2;
        }
        times[k] = proc_now() - t0;
        int solo = 0;
        for (int r = 0; r < (int)robots; r++) { solo += res.shortest[r]; }
        const int both = res.sum_status == SIM_MAPF_OPTIMAL && res.makespan_status == SIM_MAPF_OPTIMAL;
        solved += both;
        printf("seed %3llu: sum %s %d (solo %d), makespan %s %d, plan collisions %d; sum search %llu expanded, "
               "%u stored, %.1f MiB, %.3f s; makespan search %llu expanded, %u stored, %.3f s; total %.3f s%s%s\n",
               (unsigned long long)s, sim_mapf_status_name(res.sum_status), res.optimal_sum, solo,
               sim_mapf_status_name(res.makespan_status), res.optimal_makespan, res.plan_collisions,
               (unsigned long long)res.sum_stats.expanded, res.sum_stats.stored,
               res.sum_stats.peak_bytes / 1048576.0, res.sum_stats.seconds,
               (unsigned long long)res.makespan_stats.expanded, res.makespan_stats.stored,
               res.makespan_stats.seconds, times[k], res.sum_stats.limit[0] ? "; sum: " : "",
               res.sum_stats.limit[0] ? res.sum_stats.limit : "");
        fflush(stdout);
    }
    qsort(times, (size_t)k_inst, sizeof *times, cmp_double);
    const double median = k_inst % 2 ? times[k_inst / 2] : (times[k_inst / 2 - 1] + times[k_inst / 2]) / 2;
    printf("joint optimum, layout %s, %d robots on %dx%d with %.0f%% obstacles, %d instances: median %.4f s [%.4f - %.4f], "
           "%d of %d solved (both objectives)\n",
           layouts[layout], (int)robots, (int)side, (int)side, 100 * obstacles, k_inst, median, times[0], times[k_inst - 1], solved,
           k_inst);
    free(times);
    return 0; /* unsolved instances are a result, not an error */
}
