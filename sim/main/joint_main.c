/* joint_main.c - apq_joint: the joint optimum of a map, and how long it takes.
 *
 * Loads a map, builds the world and solves its joint optimum exactly as the
 * simulator does (sim_joint.h) and prints the optimum sum of arrival
 * steps, the optimum makespan, one optimal plan, whether any joint plan
 * exists, and the search's time. Exit 0: a joint plan exists, 1: none, 2: bad
 * input. */
#define _POSIX_C_SOURCE 200809L
#include <getopt.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "proc_params.h"
#include "proc_util.h"
#include "sim_joint.h"
#include "sim_world.h"

static sim_map_t map;
static sim_world_t world;
static sim_joint_t joint; /* the map's joint optimum */
static sim_joint_t full; /* the same search without its early stop (--full) */

static void usage(FILE *f, const char *prog)
{
    fprintf(f,
            "usage: %s --map FILE [--json] [--full] [--footprint F]\n"
            "The joint optimum of a map under the evaluation's dynamics: every move succeeds,\n"
            "the world's collision decision, a robot at its goal stays, no stay action (a robot\n"
            "waits only by bumping a wall or the border, or by a collision).\n"
            "Prints the minimum sum of the two arrival steps, the minimum makespan, one plan of\n"
            "minimum sum, whether any joint plan exists, and the search's time.\n"
            "  --json         one JSON object instead of text\n"
            "  --full         also time the search over every reachable joint state (no early\n"
            "                 stop): the worst case of the map's size\n"
            "  --footprint F  robot footprint in cells (default %g, as the simulator)\n"
            "Exit status: 0 a joint plan exists, 1 none exists, 2 bad input.\n",
            prog, proc_params_table[PP_FOOTPRINT].def);
}

static char act_char(uint8_t a) { return a < 4 ? "NSWE"[a] : '-'; }

int main(int argc, char **argv)
{
    const char *prog = argv[0], *map_path = NULL;
    int json = 0, do_full = 0, ok = 1, c;
    sim_world_params_t wp;
    proc_params_world_defaults(&wp);
    const proc_param_t *foot = &proc_params_table[PP_FOOTPRINT];
    enum { O_MAP = 1, O_JSON, O_FULL, O_FOOT, O_HELP };
    static const struct option opts[] = {{"map", 1, 0, O_MAP}, {"json", 0, 0, O_JSON}, {"full", 0, 0, O_FULL},
                                         {"footprint", 1, 0, O_FOOT}, {"help", 0, 0, O_HELP}, {0, 0, 0, 0}};
    while (ok && (c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
        switch (c) {
        case O_MAP: map_path = optarg; break;
        case O_JSON: json = 1; break;
        case O_FULL: do_full = 1; break;
        case O_FOOT: ok = proc_parse_double(prog, foot->name, optarg, foot->lo, foot->hi, &wp.footprint); break;
        case O_HELP: case 'h': usage(stdout, prog); return 0;
        default: ok = 0; break;
        }
    }
    if (!ok) { fprintf(stderr, "Try '%s --help'.\n", prog); return 2; }
    if (!map_path || optind != argc) { usage(stderr, prog); return 2; }
    if (sim_map_load_or_report(prog, map_path, &map) != SIM_MAP_OK) { return 2; }
    char why[300];
    double t0 = proc_now();
    clock_t c0 = clock();
    if (sim_world_init(&world, &map, &wp, why, sizeof why) != 0 ||
        sim_joint_solve(&world, 0, &joint, why, sizeof why) != 0) {
        fprintf(stderr, "%s: %s\n", prog, why);
        return 2;
    }
    double t_init = proc_now() - t0, t_full = 0;
    double c_init = (double)(clock() - c0) / CLOCKS_PER_SEC, c_full = 0;
    if (do_full) {
        t0 = proc_now();
        c0 = clock();
        if (sim_joint_solve(&world, SIM_JOINT_FULL, &full, why, sizeof why) != 0) {
            fprintf(stderr, "%s: %s\n", prog, why);
            return 2;
        }
        t_full = proc_now() - t0;
        c_full = (double)(clock() - c0) / CLOCKS_PER_SEC;
    }
    const sim_joint_t *j = &joint;
    int exists = sim_joint_plan_exists(j, why, sizeof why);
    int free_cells = sim_map_free_cells(&map);
    long long pairs = (long long)free_cells * (free_cells - 1);
    int shown = j->plan_len < SIM_JOINT_PLAN_MAX ? j->plan_len : SIM_JOINT_PLAN_MAX;
    if (json) {
        printf("{\"map\": \"%s\", \"width\": %d, \"height\": %d, \"joint_states\": %lld, \"footprint\": %g, "
               "\"exists\": %s, \"why\": ",
               map.name, map.width, map.height, pairs, wp.footprint, exists ? "true" : "false");
        if (exists) { printf("null"); }
        else { printf("\"%s\"", why); }
        printf(", \"shortest\": [%d, %d], \"optimal_sum\": %d, \"optimal_makespan\": %d, \"eval_cap\": %d, "
               "\"plan_arrival\": [%d, %d], \"plan_truncated\": %s, \"states_expanded\": %u, \"seconds\": %.6f, \"cpu_seconds\": %.6f",
               j->shortest[0], j->shortest[1], j->optimal_sum, j->optimal_makespan, j->eval_cap, j->plan_arrival[0],
               j->plan_arrival[1], j->plan_truncated ? "true" : "false", j->states_expanded, t_init, c_init);
        if (do_full) {
            printf(", \"full\": {\"states_expanded\": %u, \"seconds\": %.6f, \"cpu_seconds\": %.6f, "
                   "\"optimal_sum\": %d, \"optimal_makespan\": %d}",
                   full.states_expanded, t_full, c_full, full.optimal_sum, full.optimal_makespan);
        }
        printf(",\n \"actions\": \"NSWE-\", \"plan\": [");
        for (int k = 0; k < shown; k++) {
            const sim_joint_step_t *s = &j->plan[k];
            printf("%s{\"pos\": [%u, %u], \"action\": [%u, %u]}", k ? ", " : "", s->pos[0], s->pos[1], s->act[0],
                   s->act[1]);
        }
        printf("], \"final_pos\": [%u, %u]}\n", j->plan_final[0], j->plan_final[1]);
    } else {
        printf("map %s: %dx%d, %d free cells, %lld joint states, footprint %g\n", map.name, map.width, map.height,
               free_cells, pairs, wp.footprint);
        printf("single-agent shortest: %d and %d (sum %d)\n", j->shortest[0], j->shortest[1],
               j->shortest[0] + j->shortest[1]);
        if (exists) {
            printf("joint optimum: sum of arrival steps %d, makespan %d; evaluation cap %d steps\n", j->optimal_sum,
                   j->optimal_makespan, j->eval_cap);
            printf("one optimal plan (arrivals %d and %d)%s; cells as (x,y), actions N S W E, '-' at its goal:\n",
                   j->plan_arrival[0], j->plan_arrival[1], j->plan_truncated ? ", truncated" : "");
            for (int k = 0; k < shown; k++) {
                const sim_joint_step_t *s = &j->plan[k];
                printf("  %3d  (%d,%d) (%d,%d)  %c %c\n", k, s->pos[0] % map.width, s->pos[0] / map.width,
                       s->pos[1] % map.width, s->pos[1] / map.width, act_char(s->act[0]), act_char(s->act[1]));
            }
            printf("  %3d  (%d,%d) (%d,%d)  at goals\n", j->plan_len, j->plan_final[0] % map.width,
                   j->plan_final[0] / map.width, j->plan_final[1] % map.width, j->plan_final[1] / map.width);
        } else {
            printf("%s\n", why);
        }
        printf("search: %u joint states expanded, depth %u, %.3f s, %.3f s CPU (world init included)\n",
               j->states_expanded, j->depth_reached, t_init, c_init);
        if (do_full) {
            printf("full search: %u joint states expanded, %.3f s, %.3f s CPU (same optimum: %s)\n",
                   full.states_expanded, t_full, c_full, full.optimal_sum == j->optimal_sum && full.optimal_makespan == j->optimal_makespan ? "yes" : "NO");
        }
    }
    return exists ? 0 : 1;
}
