/* test_game_n.c - the team game of 3 and 4 robots (sim/sim_game.h, issue 17).
 *
 * Checked against numbers got another way:
 *   - by hand: robots in separate corridors never meet, so V* is the sum of
 *     their single-agent values, U_d = (r + gamma p U_{d-1}) / (1 - gamma (1 - p));
 *   - by brute force (this file's own code, sharing only sim_world_outcome,
 *     the model): dense value iteration over every joint state with every
 *     success draw enumerated (robots at their goals too, whose draws change
 *     nothing), for V* at every state, a fixed policy's value per robot and
 *     each robot's best response; against sim_game's value iteration, its
 *     heuristic search (the verdict's solver) and its exact evaluation;
 *   - Monte Carlo (fixed seed, so deterministic) against the exact values:
 *     the 95% intervals hold them;
 *   - the verdict with V* over the state cap: unknown, never a number, and
 *     the record says which method gave each number. */
#define _POSIX_C_SOURCE 200809L /* open_memstream */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <math.h>
#include <string.h>
#include <cmocka.h>

#include "proc_params.h"
#include "rng.h"
#include "sim_game.h"
#include "sim_summary.h"
#include "sim_verdict.h"
#include "sim_world.h"

#define GAMMA 0.95
#define TOL 1e-9

static sim_map_t map;
static sim_world_t world;
static sim_game_t game, game2;
static double P, R;

/* A map from rows of '.' and '#' with nr robots' starts and goals as cells. */
static void make_map(const char *rows, int width, int nr, const int *starts, const int *goals)
{
    memset(&map, 0, sizeof map);
    map.width = width;
    map.height = (int)strlen(rows) / width;
    for (int c = 0; c < map.width * map.height; c++) { map.wall[c] = rows[c] == '#'; }
    map.num_robots = nr;
    for (int k = 0; k < nr; k++) {
        map.start[k] = (uint16_t)starts[k];
        map.goal[k] = (uint16_t)goals[k];
    }
    snprintf(map.name, sizeof map.name, "made%d", nr);
    sim_world_params_t p;
    proc_params_world_defaults(&p);
    char why[200];
    assert_int_equal(sim_world_init(&world, &map, &p, why, sizeof why), 0);
    P = world.success_q16 / 65536.0;
    R = world.reward_step_q16 / 65536.0;
}

static void init_game(sim_game_t *g, uint32_t max_states)
{
    sim_game_params_t gp;
    sim_game_default_params(&gp);
    gp.gamma = GAMMA;
    gp.tolerance = TOL;
    gp.max_states = max_states;
    char why[200];
    sim_game_free(g);
    assert_int_equal(sim_game_init(g, &world, &gp, why, sizeof why), 0);
}

static double U(int d) { return d == 0 ? 0 : (R + GAMMA * P * U(d - 1)) / (1 - GAMMA * (1 - P)); }

/* ---- the brute force ------------------------------------------------------------------ */

typedef struct {
    int nr, cells;
    uint64_t dense;          /* cells^N */
    int n;                   /* joint states of distinct free cells */
    int *index;              /* dense joint state -> 0..n-1, -1 when not a state */
    uint64_t *key;           /* 0..n-1 -> dense joint state */
    int goal;                /* the joint goal's index */
} bf_t;

static bf_t bf;

static void bf_pos(uint64_t s, uint16_t *pos)
{
    for (int k = bf.nr; k-- > 0;) {
        pos[k] = (uint16_t)(s % (uint64_t)bf.cells);
        s /= (uint64_t)bf.cells;
    }
}

static uint64_t bf_key(const uint16_t *pos)
{
    uint64_t s = 0;
    for (int k = 0; k < bf.nr; k++) { s = s * (uint64_t)bf.cells + pos[k]; }
    return s;
}

static void bf_init(void)
{
    free(bf.index);
    free(bf.key);
    memset(&bf, 0, sizeof bf);
    bf.nr = map.num_robots;
    bf.cells = map.width * map.height;
    bf.dense = 1;
    for (int k = 0; k < bf.nr; k++) { bf.dense *= (uint64_t)bf.cells; }
    bf.index = malloc(sizeof *bf.index * bf.dense);
    bf.key = malloc(sizeof *bf.key * bf.dense);
    assert_non_null(bf.index);
    assert_non_null(bf.key);
    for (uint64_t s = 0; s < bf.dense; s++) {
        uint16_t pos[APQ_MAX_ROBOTS];
        bf_pos(s, pos);
        int ok = 1;
        for (int k = 0; k < bf.nr; k++) {
            ok &= !map.wall[pos[k]];
            for (int j = 0; j < k; j++) { ok &= pos[j] != pos[k]; }
        }
        bf.index[s] = ok ? bf.n : -1;
        if (ok) { bf.key[bf.n++] = s; }
    }
    bf.goal = bf.index[bf_key(map.goal)];
    assert_true(bf.goal >= 0);
}

/* Every success draw of every robot (2^N, each robot's probability p or
 * 1 - p whether or not it is at its goal): next index and rewards. */
typedef struct { int next; double prob; double reward[APQ_MAX_ROBOTS]; } bf_out_t;

static int bf_outcomes(int i, const uint8_t *act, bf_out_t *out)
{
    uint16_t pos[APQ_MAX_ROBOTS] = {0};
    bf_pos(bf.key[i], pos);
    for (int m = 0; m < (1 << bf.nr); m++) {
        uint8_t succ[APQ_MAX_ROBOTS] = {0};
        double pr = 1;
        for (int k = 0; k < bf.nr; k++) {
            succ[k] = (uint8_t)((m >> k) & 1);
            pr *= succ[k] ? P : 1 - P;
        }
        sim_step_result_t res;
        sim_world_outcome(&world, pos, act, succ, &res);
        out[m].next = bf.index[bf_key(res.next)];
        assert_true(out[m].next >= 0);
        out[m].prob = pr;
        for (int k = 0; k < bf.nr; k++) { out[m].reward[k] = res.reward[k] / 65536.0; }
    }
    return 1 << bf.nr;
}

static void bf_actions(int c, uint8_t *act)
{
    for (int k = bf.nr; k-- > 0;) {
        act[k] = (uint8_t)(c & 3);
        c >>= 2;
    }
}

/* V* at every state, Gauss-Seidel value iteration to a residual of 1e-13. */
static double *bf_team(void)
{
    const int na = 1 << (2 * bf.nr), no = 1 << bf.nr;
    /* the transitions once: next, probability, the team's reward */
    typedef struct { int next; double prob, r; } tr_t;
    tr_t *tr = malloc(sizeof *tr * (size_t)bf.n * (size_t)na * (size_t)no);
    double *v = calloc((size_t)bf.n, sizeof *v);
    assert_non_null(tr);
    assert_non_null(v);
    for (int i = 0; i < bf.n; i++) {
        for (int c = 0; c < na; c++) {
            uint8_t act[APQ_MAX_ROBOTS];
            bf_out_t o[16];
            bf_actions(c, act);
            bf_outcomes(i, act, o);
            for (int m = 0; m < no; m++) {
                tr_t *t = &tr[((size_t)i * na + (size_t)c) * no + (size_t)m];
                t->next = o[m].next;
                t->prob = o[m].prob;
                t->r = 0;
                for (int k = 0; k < bf.nr; k++) { t->r += o[m].reward[k]; }
            }
        }
    }
    for (double change = 1; change > 1e-13;) {
        change = 0;
        for (int i = 0; i < bf.n; i++) {
            if (i == bf.goal) { continue; }
            double best = -INFINITY;
            for (int c = 0; c < na; c++) {
                double q = 0;
                for (int m = 0; m < no; m++) {
                    const tr_t *t = &tr[((size_t)i * na + (size_t)c) * no + (size_t)m];
                    q += t->prob * (t->r + GAMMA * v[t->next]);
                }
                best = fmax(best, q);
            }
            change = fmax(change, fabs(best - v[i]));
            v[i] = best;
        }
    }
    free(tr);
    return v;
}

/* A policy's value per robot (vr: n x N), and each robot's best response
 * against the others' actions of it (br: n x N). */
static void bf_policy(sim_game_policy_fn policy, void *ctx, double *vr, double *br)
{
    const int no = 1 << bf.nr, nr = bf.nr;
    /* the outcomes once: slot 0 the policy's joint action, 1 + 4k + a robot k playing a instead */
    const size_t per = (size_t)(1 + 4 * nr) * (size_t)no;
    bf_out_t *o = malloc(sizeof *o * per * (size_t)bf.n);
    assert_non_null(o);
    for (int i = 0; i < bf.n; i++) {
        uint8_t a[APQ_MAX_ROBOTS] = {0};
        if (i == bf.goal) { continue; }
        assert_int_equal(policy(ctx, bf.key[i], a), 0);
        bf_outcomes(i, a, &o[per * (size_t)i]);
        for (int k = 0; k < nr; k++) {
            for (int b = 0; b < 4; b++) {
                uint8_t act[APQ_MAX_ROBOTS];
                memcpy(act, a, sizeof act);
                act[k] = (uint8_t)b;
                bf_outcomes(i, act, &o[per * (size_t)i + (size_t)(1 + 4 * k + b) * (size_t)no]);
            }
        }
    }
    memset(vr, 0, sizeof *vr * (size_t)bf.n * (size_t)nr);
    memset(br, 0, sizeof *br * (size_t)bf.n * (size_t)nr);
    for (double change = 1; change > 1e-13;) {
        change = 0;
        for (int i = 0; i < bf.n; i++) {
            if (i == bf.goal) { continue; }
            const bf_out_t *oi = &o[per * (size_t)i];
            for (int k = 0; k < nr; k++) {
                double x = 0;
                for (int m = 0; m < no; m++) { x += oi[m].prob * (oi[m].reward[k] + GAMMA * vr[oi[m].next * nr + k]); }
                change = fmax(change, fabs(x - vr[i * nr + k]));
                vr[i * nr + k] = x;
                double best = -INFINITY;
                for (int b = 0; b < 4; b++) {
                    const bf_out_t *ob = &oi[(size_t)(1 + 4 * k + b) * (size_t)no];
                    double q = 0;
                    for (int m = 0; m < no; m++) { q += ob[m].prob * (ob[m].reward[k] + GAMMA * br[ob[m].next * nr + k]); }
                    best = fmax(best, q);
                }
                change = fmax(change, fabs(best - br[i * nr + k]));
                br[i * nr + k] = best;
            }
        }
    }
    free(o);
}

/* ---- the maps ------------------------------------------------------------------------- */

/* 3x3 around a central wall: a ring of 8 cells; every robot goes half way
 * round, so their paths cross (336 joint states). */
static void ring3(void)
{
    static const int s[3] = {0, 2, 1}, g[3] = {8, 6, 7};
    make_map("....#....", 3, 3, s, g);
}

/* 2x3, four robots, two cells free at any time (360 joint states). */
static void block4(void)
{
    static const int s[4] = {0, 1, 4, 5}, g[4] = {3, 2, 1, 4};
    make_map("......", 3, 4, s, g);
}

/* The maps check_solves_with has brute-forced, with V*(start): ring3 and
 * block4 come back in the policy and Monte Carlo tests, and the same
 * deterministic comparison again would show nothing new, so there only the
 * search's V*(start) is compared with the stored one. */
static struct { sim_map_t map; int with_vi; double v0; } checked[4];
static int n_checked;

/* V* by this file's brute force, sim_game's value iteration (with_vi; in
 * `game`) and its search (in `game2`): equal at the start (and VI
 * everywhere). Returns V*(start). */
static double check_solves_with(int with_vi)
{
    char why[200];
    init_game(&game, 1000000);
    init_game(&game2, 1000000);
    sim_game_solve_t vi = {0}, se;
    if (with_vi) { assert_int_equal(sim_game_solve_vi(&game, &vi, why, sizeof why), 0); }
    assert_int_equal(sim_game_solve_search(&game2, &se, why, sizeof why), 0);
    bf_init();
    for (int c = 0; c < n_checked; c++) {
        if (checked[c].with_vi >= with_vi && memcmp(&checked[c].map, &map, sizeof map) == 0) {
            assert_true(fabs(se.v_start - checked[c].v0) <= 2 * TOL);
            return checked[c].v0;
        }
    }
    double *v = bf_team();
    const double v0 = v[bf.index[bf_key(map.start)]];
    assert_int_equal(se.states_total, (uint64_t)bf.n);
    for (int i = 0; with_vi && i < bf.n; i++) {
        if (i == bf.goal) { continue; }
        const double x = sim_game_value(&game, bf.key[i]);
        if (fabs(x - v[i]) > 2 * TOL) {
            print_error("state %d: VI %.12f, brute force %.12f\n", i, x, v[i]);
            fail();
        }
        assert_true(sim_game_heuristic(&game, bf.key[i]) >= v[i] - 1e-12); /* admissible */
    }
    if (fabs(se.v_start - v0) > 2 * TOL || se.v_start < v0 - 1e-12) {
        print_error("search %.12f, brute force %.12f\n", se.v_start, v0);
        fail();
    }
    if (with_vi) {
        assert_int_equal(vi.states_touched, (uint32_t)bf.n - 1); /* all but the joint goal */
        assert_int_equal(vi.heuristic_raises, 0);
        assert_true(se.states_touched <= vi.states_touched);
    }
    assert_int_equal(se.heuristic_raises, 0);
    free(v);
    if (n_checked < (int)(sizeof checked / sizeof checked[0])) {
        memcpy(&checked[n_checked].map, &map, sizeof map);
        checked[n_checked].with_vi = with_vi;
        checked[n_checked++].v0 = v0;
    }
    return v0;
}

static double check_solves(void) { return check_solves_with(1); }

static void test_separate_corridors(void **state)
{
    /* never meeting: V* = the sum of U_2, the heuristic exact at the start */
    static const int s3[3] = {0, 6, 12}, g3[3] = {2, 8, 14};
    make_map("...###...###...", 3, 3, s3, g3);
    double v = check_solves();
    assert_true(fabs(v - 3 * U(2)) < 2 * TOL);
    assert_true(fabs(sim_game_heuristic(&game, game.start) - 3 * U(2)) < 1e-12);
    /* four (11,880 joint states: the search alone, the brute force would be slow) */
    static const int s4[4] = {0, 6, 12, 18}, g4[4] = {2, 7, 14, 20};
    make_map("...###...###...###...", 3, 4, s4, g4);
    init_game(&game2, 1000000);
    sim_game_solve_t se;
    char why[200];
    assert_int_equal(sim_game_solve_search(&game2, &se, why, sizeof why), 0);
    assert_true(fabs(se.v_start - (3 * U(2) + U(1))) < 2 * TOL);
    assert_int_equal(se.states_total, 11880);
    assert_int_equal(se.heuristic_raises, 0);
}

static void test_crossing_maps(void **state)
{
    ring3();
    double v = check_solves();
    assert_true(v < 3 * U(4) - 1e-3); /* meeting costs: below the sum of the solo values */
    block4();
    check_solves_with(0); /* the brute force and the search (VI's 256 choices x 360 states: slow, and no news) */
}

static void test_random_three_robot_maps(void **state)
{
    rng_t rng;
    rng_seed(&rng, 1717);
    for (int made = 0; made < 5;) { /* 3x2 to 4x3, up to 1,320 joint states */
        const int w = 3 + (int)rng_below(&rng, 2), h = 2 + (int)rng_below(&rng, 2);
        char rows[32] = "";
        int fc[16], nf = 0;
        for (int c = 0; c < w * h; c++) {
            rows[c] = rng_below(&rng, 5) == 0 ? '#' : '.';
            if (rows[c] == '.') { fc[nf++] = c; }
        }
        if (nf < 6) { continue; }
        for (int k = 0; k < 6; k++) {
            int j = k + (int)rng_below(&rng, (uint32_t)(nf - k)), t = fc[k];
            fc[k] = fc[j];
            fc[j] = t;
        }
        const int s[3] = {fc[0], fc[1], fc[2]}, g[3] = {fc[3], fc[4], fc[5]};
        make_map(rows, w, 3, s, g);
        check_solves();
        made++;
    }
}

/* ---- policies ------------------------------------------------------------------------- */

typedef struct {
    sim_game_t *g;           /* kind 0: g's optimal policy */
    int kind;                /* 1: a fixed pseudo-random one; 2: each robot its solo-optimal move (g's ranks) */
    long calls;
} pol_t;

static int test_policy(void *ctx, uint64_t s, uint8_t *act)
{
    pol_t *pc = ctx;
    pc->calls++;
    if (pc->kind == 0) { return sim_game_optimal_policy(pc->g, s, act); }
    if (pc->kind == 2) {
        uint16_t pos[APQ_MAX_ROBOTS];
        sim_game_pos_of(pc->g, s, pos);
        for (int k = 0; k < map.num_robots; k++) {
            for (int a = 0; a < 4; a++) {
                if (pc->g->rank[k][pos[k]][a] == 0) { act[k] = (uint8_t)a; }
            }
        }
        return 0;
    }
    uint64_t h = s * 0x9e3779b97f4a7c15ull;
    h ^= h >> 29;
    for (int k = 0; k < map.num_robots; k++) { act[k] = (uint8_t)((h >> (2 * k + 7)) & 3); }
    return 0;
}

/* The exact evaluation and best responses against the brute force's. */
static void check_policy(pol_t *pc, double vstar)
{
    char why[200];
    sim_game_eval_t ev;
    pc->calls = 0;
    assert_int_equal(sim_game_evaluate(&game, test_policy, pc, vstar, &ev, why, sizeof why), 0);
    assert_int_equal(pc->calls, ev.policy_calls);
    assert_int_equal(ev.method, SIM_GAME_EXACT);
    assert_int_equal(ev.robots, map.num_robots);
    assert_int_equal(ev.regret_method, SIM_GAME_EXACT);
    double *vr = malloc(sizeof *vr * (size_t)bf.n * APQ_MAX_ROBOTS), *br = malloc(sizeof *br * (size_t)bf.n * APQ_MAX_ROBOTS);
    assert_non_null(vr);
    assert_non_null(br);
    bf_policy(test_policy, pc, vr, br);
    const int i0 = bf.index[bf_key(map.start)];
    double sum = 0;
    for (int k = 0; k < map.num_robots; k++) {
        sum += vr[i0 * bf.nr + k];
        if (fabs(ev.v_robot[k] - vr[i0 * bf.nr + k]) > 2 * TOL || fabs(ev.best_response[k] - br[i0 * bf.nr + k]) > 4 * TOL) {
            print_error("robot %d: value %.12f (brute %.12f), best response %.12f (brute %.12f)\n", k, ev.v_robot[k],
                        vr[i0 * bf.nr + k], ev.best_response[k], br[i0 * bf.nr + k]);
            fail();
        }
        assert_int_equal(ev.nash_method[k], SIM_GAME_EXACT);
        assert_true(ev.nash_epsilon[k] > -4 * TOL);
    }
    assert_true(fabs(ev.v_sum - sum) < 4 * TOL);
    assert_true(fabs(ev.regret - (vstar - sum)) < 4 * TOL);
    if (pc->kind == 0) { assert_true(fabs(ev.regret) < 4 * TOL); }
    for (int k = map.num_robots; k < APQ_MAX_ROBOTS; k++) { assert_int_equal(ev.nash_method[k], SIM_GAME_UNKNOWN); }
    free(vr);
    free(br);
}

static void test_policies_against_brute_force(void **state)
{
    for (int m = 0; m < 2; m++) {
        if (m == 0) { ring3(); } else { block4(); }
        const double vstar = check_solves_with(m == 0);
        pol_t opt = {&game2, 0, 0}, rnd = {NULL, 1, 0};
        check_policy(&opt, vstar);
        check_policy(&rnd, vstar);
    }
}

/* Over the cap (1 state): Monte Carlo, 10,000 episodes from seed 1; its
 * intervals hold the exact values; the best responses do not fit: unknown.
 * Twice the same numbers (the game's own stream). */
static void test_monte_carlo_covers_exact(void **state)
{
    ring3();
    const double vstar = check_solves();
    char why[200];
    for (int kind = 0; kind < 2; kind++) {
        pol_t pc = {&game, kind, 0};
        sim_game_eval_t exact, mc, again;
        assert_int_equal(sim_game_evaluate(&game, test_policy, &pc, vstar, &exact, why, sizeof why), 0);
        static sim_game_t small;
        init_game(&small, 1);
        assert_int_equal(sim_game_evaluate(&small, test_policy, &pc, vstar, &mc, why, sizeof why), 0);
        assert_int_equal(sim_game_evaluate(&small, test_policy, &pc, vstar, &again, why, sizeof why), 0);
        assert_int_equal(mc.method, SIM_GAME_MONTE_CARLO);
        assert_int_equal(mc.episodes, 10000);
        for (int k = 0; k < 3; k++) {
            assert_true(mc.ci95_robot[k] > 0);
            if (fabs(mc.v_robot[k] - exact.v_robot[k]) > mc.ci95_robot[k]) {
                print_error("policy %d robot %d: MC %.6f +- %.6f, exact %.6f\n", kind, k, mc.v_robot[k],
                            mc.ci95_robot[k], exact.v_robot[k]);
                fail();
            }
            assert_true(isnan(mc.nash_epsilon[k]));
            assert_int_equal(mc.nash_method[k], SIM_GAME_UNKNOWN);
            assert_true(mc.v_robot[k] == again.v_robot[k]);
        }
        assert_true(fabs(mc.v_sum - exact.v_sum) <= mc.ci95_sum);
        assert_int_equal(mc.regret_method, SIM_GAME_MONTE_CARLO);
        assert_true(mc.v_sum == again.v_sum && mc.ci95_sum == again.ci95_sum);
        sim_game_free(&small);
    }
}

/* The verdict of three robots with V* over the cap: unknown, the regret too;
 * the evaluation goes on by Monte Carlo; the record and the table say so. */
static void test_verdict_with_unknown_optimum(void **state)
{
    ring3();
    sim_verdict_params_t vp;
    sim_verdict_default_params(&vp);
    vp.max_states = 5;
    vp.mc_episodes = 500;
    static sim_verdict_t v;
    char why[200] = "";
    assert_int_equal(sim_verdict_init(&v, &world, GAMMA, &vp, why, sizeof why), 0);
    assert_true(v.v_opt_unknown);
    assert_true(isnan(v.solve.v_start));
    assert_non_null(strstr(why, "more than the cap of 5"));
    pol_t pc = {&v.game, 2, 0};
    assert_int_equal(sim_verdict_evaluate(&v, 50, test_policy, &pc, why, sizeof why), 0);
    assert_int_equal(v.last.method, SIM_GAME_MONTE_CARLO);
    assert_true(isnan(v.last.regret));
    assert_int_equal(v.last.regret_method, SIM_GAME_UNKNOWN);
    assert_int_equal(v.track.within, 0);
    assert_int_equal(v.track.converged_trial, -1);

    static sim_summary_t s;
    assert_int_equal(sim_summary_init(&s, 100), 0);
    sim_summary_set_stochastic(&s, &v);
    static char buf[SIM_SUMMARY_TEXT_MAX];
    assert_true(sim_summary_format(&s, buf, sizeof buf) > 0);
    assert_non_null(strstr(buf, "\"stochastic\": {\"v_opt\": null, \"solver\": \"search\", \"states_touched\": 5, "
                                "\"states_total\": 336, "));
    assert_non_null(strstr(buf, "\"regret\": null, \"nash_epsilon\": [null, null, null], \"method\": \"monte-carlo\""));
    assert_non_null(strstr(buf, "\"methods\": {\"v_opt\": \"unknown\", \"v_policy\": \"monte-carlo\", "
                                "\"regret\": \"unknown\", \"nash_epsilon\": [\"unknown\", \"unknown\", \"unknown\"]}"));
    assert_non_null(strstr(buf, "V* unknown"));
    sim_summary_free(&s);

    char *text = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&text, &len);
    assert_non_null(f);
    sim_verdict_csv_header(f, 3);
    fputc('\n', f);
    sim_verdict_csv_cells(f, &v.last);
    fclose(f);
    assert_non_null(strstr(text, ",v_policy_0,v_policy_1,v_policy_2,v_policy_sum,regret,nash_epsilon_0,nash_epsilon_1,"
                                 "nash_epsilon_2,stochastic_method,ci95_sum,policy_states,regret_method,nash_method_0,"
                                 "nash_method_1,nash_method_2\n"));
    assert_non_null(strstr(text, ",,,,,monte-carlo,")); /* regret and three epsilons empty */
    assert_non_null(strstr(text, ",0,unknown,unknown,unknown,unknown"));
    free(text);
    sim_verdict_free(&v);

    /* two robots: the header is issue 16's */
    f = open_memstream(&text, &len);
    sim_verdict_csv_header(f, 2);
    fclose(f);
    assert_string_equal(text, "," SIM_VERDICT_CSV_COLUMNS);
    free(text);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_separate_corridors),
        cmocka_unit_test(test_crossing_maps),
        cmocka_unit_test(test_random_three_robot_maps),
        cmocka_unit_test(test_policies_against_brute_force),
        cmocka_unit_test(test_monte_carlo_covers_exact),
        cmocka_unit_test(test_verdict_with_unknown_optimum),
    };
    int rc = cmocka_run_group_tests(tests, NULL, NULL);
    sim_game_free(&game);
    sim_game_free(&game2);
    free(bf.index);
    free(bf.key);
    return rc;
}
