/* joint_main.c - apq_joint: the joint optimum of a map, and how long it takes.
 *
 * Loads a map, builds the world and solves its joint optimum exactly as the
 * simulator does (sim_joint.h) and prints the optimum sum of arrival
 * steps, the optimum makespan, one optimal plan, whether any joint plan
 * exists, and the search's time. With --stochastic: the optimum of the team
 * game under the real dynamics instead (sim_game.h): V*(start), each robot's
 * value under the optimal policy, the method, the states touched and the
 * time. A map of 3 or 4 robots is solved by the N-robot search instead
 * (sim_mapf.h: A* with operator decomposition, within its limits). Exit 0:
 * a joint plan exists (--stochastic: solved), 1: none, 2: bad input, 3: the
 * N-robot search hit a limit (unknown). */
#define _POSIX_C_SOURCE 200809L
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "proc_params.h"
#include "proc_util.h"
#include "sim_game.h"
#include "sim_joint.h"
#include "sim_mapf.h"
#include "sim_world.h"

static sim_map_t map;
static sim_world_t world;
static sim_joint_t joint; /* the map's joint optimum */
static sim_joint_t full; /* the same search without its early stop (--full) */

static sim_game_t game; /* --stochastic */
static sim_mapf_t mapf; /* maps of more than two robots */

static void usage(FILE *f, const char *prog)
{
    sim_game_params_t gp;
    sim_game_default_params(&gp);
    fprintf(f,
            "usage: %s --map FILE [--json] [--full] [--footprint F]\n"
            "       %s --map FILE --stochastic [--method search|vi] [--gamma G] [--success P] [--reward-step R]\n"
            "          [--reward-collision R] [--mistime R] [--footprint F] [--tolerance T] [--max-states N] [--json]\n"
            "The joint optimum of a map under the evaluation's dynamics: every move succeeds,\n"
            "the world's collision decision, a robot at its goal stays, no stay action (a robot\n"
            "waits only by bumping a wall or the border, or by a collision).\n"
            "Prints the minimum sum of the two arrival steps, the minimum makespan, one plan of\n"
            "minimum sum, whether any joint plan exists, and the search's time.\n"
            "  --json         one JSON object instead of text\n"
            "  --full         also time the search over every reachable joint state (no early\n"
            "                 stop): the worst case of the map's size\n"
            "  --footprint F  robot footprint in cells (default %g, as the simulator)\n"
            "With --stochastic: the optimum of the team game the robots learn in (sim/sim_game.h): moves\n"
            "succeed with probability P, collisions cost both, only the joint goal is terminal, no step\n"
            "cap; the sum of the two discounted returns. Prints V*(start), each robot's value under the\n"
            "optimal policy (evaluated exactly over the states it reaches), the method, the joint states\n"
            "touched and the time.\n"
            "  --method M     search: heuristic search (improved LAO*) from the start with the single-agent\n"
            "                 values as the admissible heuristic (default); vi: value iteration over all\n"
            "                 joint states\n"
            "  --gamma G, --success P, --reward-step R, --reward-collision R, --mistime R\n"
            "                 the world's parameters, as apq_batch's (defaults %g, %g, %g, %g, mistiming off)\n"
            "  --tolerance T  bound on |V - V*| (default %g)\n"
            "  --max-states N most joint states a table may hold (default %u)\n"
            "A map of 3 or 4 robots: the joint optimum of the same game for N robots by A* with operator\n"
            "decomposition (sim/sim_mapf.h), the sum and the makespan each with a status: optimal, none\n"
            "(proven) or unknown (a limit was hit: --max-states joint states a search may store, default\n"
            "%u; 1 GiB a search). --full does not apply.\n"
            "Exit status: 0 a joint plan exists (--stochastic: solved), 1 none exists, 2 bad input,\n"
            "3 unknown (the N-robot search hit a limit).\n",
            prog, prog, proc_params_table[PP_FOOTPRINT].def, proc_params_table[PP_GAMMA].def,
            proc_params_table[PP_SUCCESS].def, proc_params_table[PP_REWARD_STEP].def,
            proc_params_table[PP_REWARD_COLLISION].def, gp.tolerance, gp.max_states, SIM_MAPF_DEFAULT_MAX_STATES);
}

static const char *game_method_name(int m) { return m == SIM_GAME_VI ? "value-iteration" : "search"; }

/* --stochastic: solve the team game, evaluate its optimal policy, print. */
static int run_stochastic(const char *prog, const sim_world_t *w, const sim_game_params_t *gp, int use_vi, int json)
{
    char why[300];
    if (sim_game_init(&game, w, gp, why, sizeof why) != 0) {
        fprintf(stderr, "%s: %s\n", prog, why);
        return 2;
    }
    sim_game_solve_t sol;
    sim_game_eval_t ev;
    double t0 = proc_now();
    clock_t c0 = clock();
    int r = use_vi ? sim_game_solve_vi(&game, &sol, why, sizeof why) : sim_game_solve_search(&game, &sol, why, sizeof why);
    double t_solve = proc_now() - t0, c_solve = (double)(clock() - c0) / CLOCKS_PER_SEC;
    if (r != 0) {
        fprintf(stderr, "%s: %s\n", prog, why);
        sim_game_free(&game);
        return 1;
    }
    t0 = proc_now();
    r = sim_game_evaluate(&game, sim_game_optimal_policy, &game, sol.v_start, &ev, why, sizeof why);
    double t_eval = proc_now() - t0;
    if (r != 0) {
        fprintf(stderr, "%s: %s\n", prog, why);
        sim_game_free(&game);
        return 1;
    }
    const char *eval_method = ev.method == SIM_GAME_EXACT ? "exact" : "monte-carlo";
    const double share = sol.states_total ? (double)sol.states_touched / sol.states_total : 0;
    if (json) {
        printf("{\"map\": \"%s\", \"stochastic\": {\"method\": \"%s\", \"gamma\": %.17g, \"success\": %.17g, "
               "\"tolerance\": %g, \"v_opt\": %.12f, \"h_start\": %.12f, \"states_touched\": %u, "
               "\"states_total\": %llu, \"share_touched\": %.6f, \"iterations\": %u, \"backups\": %llu, "
               "\"heuristic_raises\": %u, \"seconds\": %.6f, \"cpu_seconds\": %.6f, ",
               w->map.name, game_method_name(sol.method), gp->gamma, game.success, gp->tolerance, sol.v_start,
               sol.h_start, sol.states_touched, (unsigned long long)sol.states_total, share, sol.iterations,
               (unsigned long long)sol.backups, sol.heuristic_raises, t_solve, c_solve);
        const int nr = ev.robots;
        printf("\"policy\": {\"method\": \"%s\", \"v_policy\": [", eval_method);
        for (int k = 0; k < nr; k++) { printf("%s%.12f", k ? ", " : "", ev.v_robot[k]); }
        printf("], \"v_sum\": %.12f, \"ci95\": [", ev.v_sum);
        for (int k = 0; k < nr; k++) { printf("%.3g, ", ev.ci95_robot[k]); }
        printf("%.3g], \"regret\": %.3g, \"nash_epsilon\": [", ev.ci95_sum, ev.regret);
        for (int k = 0; k < nr; k++) { /* NaN: the best response did not fit the cap */
            if (isnan(ev.nash_epsilon[k])) { printf("%snull", k ? ", " : ""); }
            else { printf("%s%.6g", k ? ", " : "", ev.nash_epsilon[k]); }
        }
        printf("], \"states\": %u, \"seconds\": %.6f}}}\n", ev.states, t_eval);
    } else {
        const int nr = ev.robots;
        printf("map %s: %dx%d, %llu joint states; gamma %.17g, success %.17g (Q16.16), tolerance %g\n", w->map.name,
               w->map.width, w->map.height, (unsigned long long)sol.states_total, gp->gamma, game.success, gp->tolerance);
        if (nr == 2) {
            printf("V*(start) %.9f (team: sum of both discounted returns), heuristic U_0 + U_1 there %.9f\n",
                   sol.v_start, sol.h_start);
        } else {
            printf("V*(start) %.9f (team: sum of the %d robots' discounted returns), heuristic sum of U_r there %.9f\n",
                   sol.v_start, nr, sol.h_start);
        }
        printf("method %s: %u joint states touched (%.2f%% of %llu), %u %s, %llu backups, %u heuristic raises, "
               "%.3f s, %.3f s CPU\n",
               game_method_name(sol.method), sol.states_touched, 100 * share, (unsigned long long)sol.states_total, sol.iterations,
               sol.method == SIM_GAME_VI ? "sweeps" : "passes", (unsigned long long)sol.backups,
               sol.heuristic_raises, t_solve, c_solve);
        printf("optimal policy, evaluated %s over %u states: ", eval_method, ev.states);
        for (int k = 0; k < nr; k++) { printf("robot %d %.9f, ", k, ev.v_robot[k]); }
        printf("sum %.9f (regret %.2g); Nash epsilon ", ev.v_sum, ev.regret);
        for (int k = 0; k < nr; k++) { printf("%s%.6g", k == 0 ? "" : k == nr - 1 ? " and " : ", ", ev.nash_epsilon[k]); }
        printf("; %.3f s\n", t_eval);
    }
    sim_game_free(&game);
    return 0;
}

static char act_char(uint8_t a) { return a < 4 ? "NSWE"[a] : '-'; }

static void print_status_value(const char *name, sim_mapf_status_t st, int32_t v)
{
    if (st == SIM_MAPF_OPTIMAL) { printf("\"%s\": %d", name, v); }
    else { printf("\"%s\": null", name); }
}

/* A map of 3 or 4 robots: the joint optimum by the N-robot search
 * (sim_mapf.h). Exit 0: optimal plan found, 1: proven none, 3: a limit hit
 * (unknown), 2: bad input. */
static int run_mapf(const char *prog, const sim_world_t *w, const sim_mapf_limits_t *lim, int json)
{
    char why[300];
    const sim_map_t *m = &w->map;
    const int n = m->num_robots;
    if (sim_mapf_solve(w, SIM_MAPF_BOTH, lim, &mapf, why, sizeof why) != 0) {
        fprintf(stderr, "%s: %s\n", prog, why);
        return 2;
    }
    const sim_mapf_t *j = &mapf;
    const int shown = j->plan_len < 0 ? 0 : j->plan_len < SIM_MAPF_PLAN_MAX ? j->plan_len : SIM_MAPF_PLAN_MAX;
    if (json) {
        printf("{\"map\": \"%s\", \"width\": %d, \"height\": %d, \"robots\": %d, \"footprint\": %g, "
               "\"sum_status\": \"%s\", \"makespan_status\": \"%s\", ",
               m->name, m->width, m->height, n, w->params.footprint, sim_mapf_status_name(j->sum_status),
               sim_mapf_status_name(j->makespan_status));
        print_status_value("optimal_sum", j->sum_status, j->optimal_sum);
        printf(", ");
        print_status_value("optimal_makespan", j->makespan_status, j->optimal_makespan);
        printf(", \"shortest\": [");
        for (int r = 0; r < n; r++) { printf("%s%d", r ? ", " : "", j->shortest[r]); }
        printf("], \"plan_arrival\": [");
        for (int r = 0; r < n && shown >= 0; r++) { printf("%s%d", r ? ", " : "", j->plan_arrival[r]); }
        printf("], \"plan_collisions\": %d, \"plan_truncated\": %s", j->plan_collisions,
               j->plan_truncated ? "true" : "false");
        const sim_mapf_stats_t *st[2] = {&j->sum_stats, &j->makespan_stats};
        for (int k = 0; k < 2; k++) {
            printf(", \"%s_search\": {\"expanded\": %llu, \"generated\": %llu, \"stored\": %u, \"peak_bytes\": %llu, "
                   "\"seconds\": %.6f, \"limit\": \"%s\"}",
                   k ? "makespan" : "sum", (unsigned long long)st[k]->expanded, (unsigned long long)st[k]->generated,
                   st[k]->stored, (unsigned long long)st[k]->peak_bytes, st[k]->seconds, st[k]->limit);
        }
        printf(",\n \"actions\": \"NSWE-\", \"plan\": [");
        for (int k = 0; k < shown; k++) {
            printf("%s{\"pos\": [", k ? ", " : "");
            for (int r = 0; r < n; r++) { printf("%s%u", r ? ", " : "", j->plan[k].pos[r]); }
            printf("], \"action\": [");
            for (int r = 0; r < n; r++) { printf("%s%u", r ? ", " : "", j->plan[k].act[r]); }
            printf("]}");
        }
        printf("]}\n");
    } else {
        printf("map %s: %dx%d, %d free cells, %d robots, footprint %g\n", m->name, m->width, m->height,
               sim_map_free_cells(m), n, w->params.footprint);
        int solo = 0;
        printf("single-agent shortest:");
        for (int r = 0; r < n; r++) {
            printf(" %d", j->shortest[r]);
            solo += j->shortest[r];
        }
        printf(" (sum %d)\n", solo);
        printf("joint optimum (A* with operator decomposition): sum of arrival steps ");
        if (j->sum_status == SIM_MAPF_OPTIMAL) { printf("%d", j->optimal_sum); }
        else { printf("%s", sim_mapf_status_name(j->sum_status)); }
        printf(", makespan ");
        if (j->makespan_status == SIM_MAPF_OPTIMAL) { printf("%d\n", j->optimal_makespan); }
        else { printf("%s\n", sim_mapf_status_name(j->makespan_status)); }
        if (j->sum_status == SIM_MAPF_OPTIMAL) {
            printf("one optimal plan (arrivals");
            for (int r = 0; r < n; r++) { printf(" %d", j->plan_arrival[r]); }
            printf("; %d steps with a collision)%s; cells as (x,y), actions N S W E, '-' at its goal:\n",
                   j->plan_collisions, j->plan_truncated ? ", truncated" : "");
            for (int k = 0; k < shown; k++) {
                printf("  %3d ", k);
                for (int r = 0; r < n; r++) { printf(" (%d,%d)", j->plan[k].pos[r] % m->width, j->plan[k].pos[r] / m->width); }
                printf(" ");
                for (int r = 0; r < n; r++) { printf(" %c", act_char(j->plan[k].act[r])); }
                printf("\n");
            }
            printf("  %3d ", j->plan_len);
            for (int r = 0; r < n; r++) { printf(" (%d,%d)", j->plan_final[r] % m->width, j->plan_final[r] / m->width); }
            printf("  at goals\n");
        } else if (j->sum_status == SIM_MAPF_NONE) {
            printf("no joint plan: every joint state reachable from the starts was searched, none has all robots at their goals\n");
        }
        const sim_mapf_stats_t *st[2] = {&j->sum_stats, &j->makespan_stats};
        for (int k = 0; k < 2; k++) {
            printf("%s search: %llu joint states expanded, %u stored, %.1f MiB, %.3f s%s%s\n", k ? "makespan" : "sum",
                   (unsigned long long)st[k]->expanded, st[k]->stored, st[k]->peak_bytes / 1048576.0, st[k]->seconds,
                   st[k]->limit[0] ? "; limit hit: " : "", st[k]->limit);
        }
    }
    return j->sum_status == SIM_MAPF_OPTIMAL ? 0 : j->sum_status == SIM_MAPF_NONE ? 1 : 3;
}

int main(int argc, char **argv)
{
    const char *prog = argv[0], *map_path = NULL;
    int json = 0, do_full = 0, ok = 1, c, stochastic = 0, use_vi = 0, max_states_given = 0;
    sim_world_params_t wp;
    proc_params_world_defaults(&wp);
    sim_game_params_t gp;
    sim_game_default_params(&gp);
    gp.gamma = proc_params_table[PP_GAMMA].def;
    const proc_param_t *tab = proc_params_table;
    enum { O_MAP = 1, O_JSON, O_FULL, O_FOOT, O_HELP, O_STOCH, O_METHOD, O_GAMMA, O_SUCCESS, O_RSTEP, O_RCOLL,
           O_MISTIME, O_TOL, O_MAXS };
    static const struct option opts[] = {{"map", 1, 0, O_MAP}, {"json", 0, 0, O_JSON}, {"full", 0, 0, O_FULL},
                                         {"footprint", 1, 0, O_FOOT}, {"help", 0, 0, O_HELP},
                                         {"stochastic", 0, 0, O_STOCH}, {"method", 1, 0, O_METHOD},
                                         {"gamma", 1, 0, O_GAMMA}, {"success", 1, 0, O_SUCCESS},
                                         {"reward-step", 1, 0, O_RSTEP}, {"reward-collision", 1, 0, O_RCOLL},
                                         {"mistime", 1, 0, O_MISTIME}, {"tolerance", 1, 0, O_TOL},
                                         {"max-states", 1, 0, O_MAXS}, {0, 0, 0, 0}};
    double max_states = gp.max_states;
    while (ok && (c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
        switch (c) {
        case O_MAP: map_path = optarg; break;
        case O_JSON: json = 1; break;
        case O_FULL: do_full = 1; break;
#define REAL_OPT(id, dst) ok = proc_parse_double(prog, tab[id].name, optarg, tab[id].lo, tab[id].hi, dst)
        case O_FOOT: REAL_OPT(PP_FOOTPRINT, &wp.footprint); break;
        case O_GAMMA: ok = proc_parse_double(prog, "gamma", optarg, tab[PP_GAMMA].lo, 1 - 1e-9, &gp.gamma); break;
        case O_SUCCESS: REAL_OPT(PP_SUCCESS, &wp.success_prob); break;
        case O_RSTEP: REAL_OPT(PP_REWARD_STEP, &wp.reward_step); break;
        case O_RCOLL: REAL_OPT(PP_REWARD_COLLISION, &wp.reward_collision); break;
        case O_MISTIME: REAL_OPT(PP_MISTIME, &wp.reward_mistime); wp.mistime_enabled = 1; break;
#undef REAL_OPT
        case O_TOL: ok = proc_parse_double(prog, "tolerance", optarg, 1e-15, 1, &gp.tolerance); break;
        case O_MAXS:
            ok = proc_parse_double(prog, "max-states", optarg, 1, 4e9, &max_states);
            max_states_given = 1;
            break;
        case O_STOCH: stochastic = 1; break;
        case O_METHOD:
            use_vi = strcmp(optarg, "vi") == 0;
            if (!use_vi && strcmp(optarg, "search") != 0) {
                fprintf(stderr, "%s: --method: search or vi, not '%s'\n", prog, optarg);
                ok = 0;
            }
            break;
        case O_HELP: case 'h': usage(stdout, prog); return 0;
        default: ok = 0; break;
        }
    }
    if (!ok) { fprintf(stderr, "Try '%s --help'.\n", prog); return 2; }
    if (optind != argc) {
        fprintf(stderr, "%s: unexpected argument '%s'\nTry '%s --help'.\n", prog, argv[optind], prog);
        return 2;
    }
    if (!map_path) {
        fprintf(stderr, "%s: --map FILE is required\nTry '%s --help'.\n", prog, prog);
        return 2;
    }
    if (sim_map_load_or_report(prog, map_path, &map) != SIM_MAP_OK) { return 2; }
    char why[300];
    if (stochastic) {
        gp.max_states = (uint32_t)max_states;
        if (sim_world_init(&world, &map, &wp, why, sizeof why) != 0) {
            fprintf(stderr, "%s: %s\n", prog, why);
            return 2;
        }
        return run_stochastic(prog, &world, &gp, use_vi, json);
    }
    if (map.num_robots > 2) {
        if (sim_world_init(&world, &map, &wp, why, sizeof why) != 0) {
            fprintf(stderr, "%s: %s\n", prog, why);
            return 2;
        }
        sim_mapf_limits_t lim;
        sim_mapf_default_limits(&lim);
        if (max_states_given) { lim.max_states = (uint32_t)max_states; }
        return run_mapf(prog, &world, &lim, json);
    }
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
    if (exists < 0) { /* 3 or 4 robots without an N-agent search: nothing to show */
        printf("map %s: %d robots; %s\n", map.name, map.num_robots, why);
        return 1;
    }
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
