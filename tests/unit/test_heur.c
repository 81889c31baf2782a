/* test_heur.c - the paper's Theorem 1, checked numerically.
 *
 * heur_solve gives robot j's single-agent solution (equation 7); the robots'
 * informed Q tables copy it over every other-robot action (equation 6):
 *   Q_heur(s, <a_j, a_-j>) = Q_j(s_j, a_j).
 * Here we build the real two-robot model from sim_world_outcome (the very
 * step the simulator makes) and check that the heuristic is
 *   - admissible (Definition 2): Q_heur(s_j, a_j) >= Q_joint_j(s, a) and
 *     <= 0, and == 0 at the goal, where Q_joint_j is robot j's value when
 *     BOTH robots act to maximise j's return (max over joint actions): the
 *     most optimistic team value for j, an upper bound on j's value under
 *     any joint policy, so the check covers every policy at once;
 *   - monotonic / consistent (Definition 1, in Koenig and Simmons' form):
 *     Q_heur(s_j, a_j) >= R_j(s, a) + gamma * E[max_a' Q_heur(s'_j, a'_j)],
 *     i.e. one joint Bellman backup of the heuristic never increases it.
 *
 * Why one backup is enough on the big map: let T be the joint Bellman
 * operator for j (max over joint actions). T is monotone (Q >= Q' implies
 * TQ >= TQ') and a gamma-contraction whose fixed point is Q_joint_j. If
 * Q_heur >= T Q_heur (the consistency checked here), then
 *   Q_heur >= T Q_heur >= T^2 Q_heur >= ... -> Q_joint_j,
 * so a consistent heuristic is a fixed-point upper bound, i.e. admissible.
 * The single pass over the 23x23 map's 279,312 joint states therefore
 * certifies admissibility there without solving the joint game.
 *
 * The model is the one the robots meet, as it goes over the wire: success
 * probability p = success_q16 / 65536 and Q16.16-rounded rewards (that is
 * also what heur_solve uses). gamma 0.95, p 0.9, rewards from
 * proc_params_world_defaults: -0.04 a step, -0.1 a collision, -0.15 mistiming.
 * Each joint step has up to four outcomes (each robot not at its goal
 * succeeds or fails; probability p^k (1-p)^(2-k)); a robot at its goal never
 * draws. The joint goal state is terminal with value 0; a robot at its own
 * goal whose partner is not keeps playing (it stays and earns 0, or the
 * collision / mistiming reward). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <math.h>
#include <string.h>
#include <cmocka.h>

#include "apq.h"
#include "heur.h"
#include "proc_params.h"
#include "sim_world.h"

#define GAMMA 0.95
#define TOL 1e-9

static sim_map_t map;
static sim_world_t world;
static heur_solution_t heur[APQ_NUM_ROBOTS];

static const char *repo_path(const char *rel)
{
    static char buf[1024];
    const char *root = getenv("APQ_REPO");
    snprintf(buf, sizeof buf, "%s/%s", root ? root : ".", rel);
    return buf;
}

static void setup_world(const char *map_rel, int mistime, double footprint)
{
    sim_map_error_t err;
    if (sim_map_load(repo_path(map_rel), &map, &err) != SIM_MAP_OK) {
        char msg[600];
        sim_map_format_error(&err, msg, sizeof msg);
        print_error("%s\n", msg);
        fail();
    }
    sim_world_params_t p;
    proc_params_world_defaults(&p);
    p.mistime_enabled = mistime;
    p.footprint = footprint;
    char why[200];
    assert_int_equal(sim_world_init(&world, &map, &p, why, sizeof why), 0);
    for (int j = 0; j < APQ_NUM_ROBOTS; j++) { assert_int_equal(heur_solve(&world, j, GAMMA, &heur[j]), 0); }
}

static double U_heur(int j, int cell)
{
    double best = heur[j].q[cell][0];
    for (int a = 1; a < 4; a++) { best = fmax(best, heur[j].q[cell][a]); }
    return best;
}

/* ---- single-agent: the Bellman equation of heur.h ------------------------------ */

static void check_single_agent_bellman(void)
{
    const double p = world.success_q16 / 65536.0, r = world.reward_step_q16 / 65536.0;
    for (int j = 0; j < APQ_NUM_ROBOTS; j++) {
        const heur_solution_t *h = &heur[j];
        assert_true(h->residual < 1e-12);
        const int goal = map.goal[j];
        for (int a = 0; a < 4; a++) { assert_true(h->q[goal][a] == 0.0); }
        assert_true(h->u[goal] == 0.0);
        for (int c = 0; c < sim_map_cells(&map); c++) {
            if (map.wall[c] || c == goal) { continue; }
            assert_true(fabs(h->u[c] - U_heur(j, c)) < TOL);
            for (int a = 0; a < 4; a++) {
                int n = sim_world_single_next(&world, c, a);
                double q = r + GAMMA * (p * U_heur(j, n) + (1 - p) * U_heur(j, c));
                if (fabs(q - h->q[c][a]) > TOL) {
                    print_error("robot %d cell %d action %d: Q %.15f, Bellman %.15f\n", j, c, a, h->q[c][a], q);
                    fail();
                }
                assert_true(h->q[c][a] < 0);
            }
        }
    }
}

static void test_single_agent_5x5(void **state)
{
    setup_world("maps/5x5.map", 0, 0.4);
    check_single_agent_bellman();
    /* closed form on an open map: with d the Manhattan distance to the goal,
     * U_d = r + gamma (p U_{d-1} + (1 - p) U_d), so
     * U_d = (r + gamma p U_{d-1}) / (1 - gamma (1 - p)), U_0 = 0.
     * U_1 = -0.0442, U_4 = -0.163 (-10659 in the ROM at the start: the
     * start's best Q equals U_4). */
    const double p = world.success_q16 / 65536.0, r = world.reward_step_q16 / 65536.0;
    double U[16] = {0};
    for (int d = 1; d < 16; d++) { U[d] = (r + GAMMA * p * U[d - 1]) / (1 - GAMMA * (1 - p)); }
    for (int j = 0; j < APQ_NUM_ROBOTS; j++) {
        int gx = map.goal[j] % 5, gy = map.goal[j] / 5;
        for (int c = 0; c < 25; c++) {
            int d = abs(c % 5 - gx) + abs(c / 5 - gy);
            assert_true(fabs(heur[j].u[c] - U[d]) < TOL);
        }
    }
    assert_int_equal(q16_from_double(U[4]), -10659);
}

static void test_single_agent_wall_map(void **state)
{
    setup_world("tests/maps/wall5x5.map", 0, 0.4);
    assert_int_equal(world.shortest[0], 4);
    assert_int_equal(world.shortest[1], 4);
    check_single_agent_bellman();
    /* a move into a wall is a stay: robot 0 at (1,3) going N into the wall
     * (1,2) has Q = r + gamma U(c) */
    const double r = world.reward_step_q16 / 65536.0;
    int c = 3 * 5 + 1;
    assert_true(fabs(heur[0].q[c][APQ_ACTION_N] - (r + GAMMA * heur[0].u[c])) < TOL);
    /* wall cells are left at 0 */
    assert_true(heur[0].q[2 * 5 + 1][0] == 0.0);
}

/* ---- the ROM tables ----------------------------------------------------------------- */

static void test_rom_5x5_is_rounded_q(void **state)
{
    setup_world("maps/5x5.map", 0, 0.4);
    /* the ROM the robots are built with was made with these parameters */
    assert_int_equal(APQ_GAMMA_Q16, q16_from_double(GAMMA));
    assert_int_equal(APQ_SUCCESS_Q16, world.success_q16);
    assert_int_equal(APQ_REWARD_STEP_Q16, world.reward_step_q16);
    assert_int_equal(APQ_MAP_HASH, map.hash);
    for (int j = 0; j < APQ_NUM_ROBOTS; j++) {
        for (int c = 0; c < APQ_NUM_CELLS; c++) {
            for (int a = 0; a < 4; a++) {
                assert_int_equal(apq_rom_single_q[j][c][a], q16_from_double(heur[j].q[c][a]));
            }
        }
    }
}

/* The integers of a generated apq_rom.c table, comments skipped. */
static int rom_text_values(const char *path, int32_t *out, int max)
{
    FILE *f = fopen(path, "rb");
    if (!f) { return -1; }
    static char text[1 << 20];
    size_t n = fread(text, 1, sizeof text - 1, f);
    fclose(f);
    text[n] = '\0';
    const char *s = strstr(text, "apq_rom_single_q[APQ_NUM_ROBOTS]");
    if (!s) { return -1; }
    s = strchr(s, '=');
    if (!s) { return -1; }
    int k = 0;
    while (*s) {
        if (s[0] == '/' && s[1] == '*') {
            const char *e = strstr(s + 2, "*/");
            if (!e) { break; }
            s = e + 2;
        } else if (*s == '-' || (*s >= '0' && *s <= '9')) {
            char *end;
            long v = strtol(s, &end, 10);
            if (end == s) { s++; continue; }
            if (k >= max) { return -1; }
            out[k++] = (int32_t)v;
            s = end;
        } else {
            s++;
        }
    }
    return k;
}

static void test_rom_23x23_text_is_rounded_q(void **state)
{
    setup_world("maps/23x23.map", 0, 0.4);
    static int32_t vals[2 * 529 * 4 + 1];
    int k = rom_text_values(repo_path("build/maps/23x23/apq_rom.c"), vals, 2 * 529 * 4 + 1);
    assert_int_equal(k, 2 * 529 * 4);
    int i = 0;
    for (int j = 0; j < APQ_NUM_ROBOTS; j++) {
        for (int c = 0; c < 529; c++) {
            for (int a = 0; a < 4; a++) { assert_int_equal(vals[i++], q16_from_double(heur[j].q[c][a])); }
        }
    }
    /* and the 5x5 text agrees with the table linked into the tests */
    setup_world("maps/5x5.map", 0, 0.4);
    k = rom_text_values(repo_path("build/maps/5x5/apq_rom.c"), vals, 2 * 25 * 4 + 1);
    assert_int_equal(k, 2 * 25 * 4);
    assert_memory_equal(vals, apq_rom_single_q, sizeof apq_rom_single_q);
}

/* ---- the joint model ------------------------------------------------------------------ */

#define MAX_CELLS 25
#define MAX_STATES (MAX_CELLS * (MAX_CELLS - 1))

typedef struct {
    int n;
    int idx[MAX_CELLS * MAX_CELLS];   /* p0 * cells + p1 -> state, -1 */
    uint16_t pos[MAX_STATES][APQ_NUM_ROBOTS];
    uint8_t terminal[MAX_STATES];
    uint8_t nout[MAX_STATES][16];
    int16_t next[MAX_STATES][16][4];
    double prob[MAX_STATES][16][4];
    double rew[MAX_STATES][16][4][APQ_NUM_ROBOTS];
} joint_t;

static joint_t jm;
static double V[APQ_NUM_ROBOTS][MAX_STATES];

/* The outcomes of joint action (a0, a1) from pos: their probabilities,
 * results; returns how many (1, 2 or 4). */
static int outcomes(const uint16_t pos[APQ_NUM_ROBOTS], int a0, int a1, double prob[4], sim_step_result_t res[4])
{
    const double p = world.success_q16 / 65536.0;
    const uint8_t act[APQ_NUM_ROBOTS] = {(uint8_t)a0, (uint8_t)a1};
    const int away[APQ_NUM_ROBOTS] = {pos[0] != map.goal[0], pos[1] != map.goal[1]};
    int n = 0;
    for (int s0 = away[0] ? 0 : 1; s0 <= 1; s0++) {
        for (int s1 = away[1] ? 0 : 1; s1 <= 1; s1++) {
            uint8_t succ[APQ_NUM_ROBOTS] = {(uint8_t)s0, (uint8_t)s1};
            double pr = 1;
            if (away[0]) { pr *= s0 ? p : 1 - p; }
            if (away[1]) { pr *= s1 ? p : 1 - p; }
            prob[n] = pr;
            sim_world_outcome(&world, pos, act, succ, &res[n]);
            n++;
        }
    }
    return n;
}

static void build_joint(void)
{
    const int cells = sim_map_cells(&map);
    assert_true(cells <= MAX_CELLS);
    memset(&jm, 0, sizeof jm);
    for (int i = 0; i < cells * cells; i++) { jm.idx[i] = -1; }
    for (int p0 = 0; p0 < cells; p0++) {
        for (int p1 = 0; p1 < cells; p1++) {
            if (p0 == p1 || map.wall[p0] || map.wall[p1]) { continue; }
            jm.idx[p0 * cells + p1] = jm.n;
            jm.pos[jm.n][0] = (uint16_t)p0;
            jm.pos[jm.n][1] = (uint16_t)p1;
            jm.terminal[jm.n] = p0 == map.goal[0] && p1 == map.goal[1];
            jm.n++;
        }
    }
    const int f = sim_map_free_cells(&map);
    assert_int_equal(jm.n, f * (f - 1));
    for (int s = 0; s < jm.n; s++) {
        if (jm.terminal[s]) { continue; }
        for (int a = 0; a < 16; a++) {
            double prob[4];
            sim_step_result_t res[4];
            int n = outcomes(jm.pos[s], a / 4, a % 4, prob, res);
            double total = 0;
            jm.nout[s][a] = (uint8_t)n;
            for (int o = 0; o < n; o++) {
                int ns = jm.idx[res[o].next[0] * cells + res[o].next[1]];
                assert_true(ns >= 0); /* on two distinct free cells */
                jm.next[s][a][o] = (int16_t)ns;
                jm.prob[s][a][o] = prob[o];
                jm.rew[s][a][o][0] = res[o].reward[0] / 65536.0;
                jm.rew[s][a][o][1] = res[o].reward[1] / 65536.0;
                total += prob[o];
            }
            assert_true(fabs(total - 1) < 1e-12);
        }
    }
}

static double q_joint(int j, int s, int a, const double *v)
{
    double q = 0;
    for (int o = 0; o < jm.nout[s][a]; o++) {
        int ns = jm.next[s][a][o];
        q += jm.prob[s][a][o] * (jm.rew[s][a][o][j] + GAMMA * (jm.terminal[ns] ? 0 : v[ns]));
    }
    return q;
}

/* Robot j's most optimistic team value: V(s) = max over joint a. */
static void solve_joint(int j)
{
    double *v = V[j];
    for (int s = 0; s < jm.n; s++) { v[s] = 0; }
    int it;
    for (it = 0; it < 100000; it++) {
        double change = 0;
        for (int s = 0; s < jm.n; s++) {
            if (jm.terminal[s]) { continue; }
            double best = -INFINITY;
            for (int a = 0; a < 16; a++) { best = fmax(best, q_joint(j, s, a, v)); }
            change = fmax(change, fabs(best - v[s]));
            v[s] = best;
        }
        if (change < 1e-14) { break; }
    }
    assert_true(it < 100000);
    /* it is a fixed point */
    for (int s = 0; s < jm.n; s++) {
        if (jm.terminal[s]) { continue; }
        double best = -INFINITY;
        for (int a = 0; a < 16; a++) { best = fmax(best, q_joint(j, s, a, v)); }
        assert_true(fabs(best - v[s]) < 1e-12);
        assert_true(v[s] <= 0);
    }
}

typedef struct {
    long admissible, monotonic, checked; /* violations of Definitions 2 and 1, pairs checked */
    double max_gap;                      /* largest U_heur(s_j) - V_joint_j(s) */
    char first[300];                     /* the first violation */
} verdict_t;

/* Definition 2 and Definition 1 on the joint model of the current world. */
static verdict_t theorem(void)
{
    verdict_t vd;
    memset(&vd, 0, sizeof vd);
    build_joint();
    for (int j = 0; j < APQ_NUM_ROBOTS; j++) {
        solve_joint(j);
        for (int s = 0; s < jm.n; s++) {
            const int cj = jm.pos[s][j];
            if (jm.terminal[s]) {
                for (int a = 0; a < 4; a++) { assert_true(heur[j].q[cj][a] == 0.0); }
                continue;
            }
            vd.max_gap = fmax(vd.max_gap, U_heur(j, cj) - V[j][s]);
            for (int a = 0; a < 16; a++) {
                const int aj = j == 0 ? a / 4 : a % 4;
                const double qh = heur[j].q[cj][aj];
                assert_true(qh <= 0);
                if (cj == map.goal[j]) { assert_true(qh == 0.0); }
                vd.checked++;
                /* Definition 2: admissible */
                double qj = q_joint(j, s, a, V[j]);
                if (qh < qj - TOL) {
                    if (!vd.admissible++ && !vd.monotonic) {
                        snprintf(vd.first, sizeof vd.first,
                                 "not admissible: robot %d, cells (%d,%d), joint action %d: heur %.12f < joint %.12f",
                                 j, jm.pos[s][0], jm.pos[s][1], a, qh, qj);
                    }
                }
                /* the ROM values too, within their rounding (half an LSB) */
                if (sim_map_cells(&map) == APQ_NUM_CELLS && map.hash == APQ_MAP_HASH) {
                    assert_true(apq_rom_single_q[j][cj][aj] / 65536.0 >= qj - 0.5 / 65536 - TOL || vd.admissible);
                }
                /* Definition 1: one backup of the heuristic does not increase it */
                double backup = 0;
                for (int o = 0; o < jm.nout[s][a]; o++) {
                    int ns = jm.next[s][a][o];
                    backup += jm.prob[s][a][o] * (jm.rew[s][a][o][j] + GAMMA * U_heur(j, jm.pos[ns][j]));
                }
                if (qh < backup - TOL) {
                    if (!vd.monotonic++ && !vd.admissible) {
                        snprintf(vd.first, sizeof vd.first,
                                 "not monotonic: robot %d, cells (%d,%d), joint action %d: heur %.12f < backup %.12f",
                                 j, jm.pos[s][0], jm.pos[s][1], a, qh, backup);
                    }
                }
            }
        }
    }
    return vd;
}

/* Both definitions hold everywhere; returns the largest gap. */
static double check_theorem(void)
{
    verdict_t vd = theorem();
    if (vd.admissible || vd.monotonic) {
        print_error("%ld admissibility and %ld monotonicity violations; first: %s\n", vd.admissible, vd.monotonic,
                    vd.first);
        fail();
    }
    /* 16 joint actions for each robot in every non-terminal joint state */
    assert_int_equal(vd.checked, 2L * 16 * (jm.n - 1));
    return vd.max_gap;
}

static void test_theorem_5x5(void **state)
{
    setup_world("maps/5x5.map", 0, 0.4);
    double gap = check_theorem();
    assert_int_equal(jm.n, 600);
    /* not a trivial bound: e.g. robot 1 parked on its goal (1,1) blocks
     * robot 0's straight path from (0,1) */
    assert_true(gap > 1e-3);
    /* where the partner cannot be in the way the bound is tight: at the
     * start, j's optimistic team value equals its single-agent value */
    int s = jm.idx[map.start[0] * 25 + map.start[1]];
    assert_true(fabs(V[0][s] - U_heur(0, map.start[0])) < 1e-9);
}

static void test_theorem_5x5_large_footprint(void **state)
{
    setup_world("maps/5x5.map", 0, 0.7);
    check_theorem();
}

static void test_theorem_wall_map(void **state)
{
    setup_world("tests/maps/wall5x5.map", 0, 0.4);
    double gap = check_theorem();
    assert_int_equal(jm.n, 22 * 21);
    assert_true(gap > 1e-3);
}

static void test_theorem_5x5_mistiming(void **state)
{
    setup_world("maps/5x5.map", 1, 0.4);
    assert_int_equal(world.reward_mistime_q16, -9830);
    double gap = check_theorem();
    assert_true(gap > 1e-3);
    /* with the penalty even the start is strictly worse than the heuristic:
     * failures desynchronise the arrivals */
    int s = jm.idx[map.start[0] * 25 + map.start[1]];
    assert_true(U_heur(0, map.start[0]) - V[0][s] > 1e-4);
    assert_true(U_heur(1, map.start[1]) - V[1][s] > 1e-4);
}

static void test_theorem_wall_map_mistiming(void **state)
{
    setup_world("tests/maps/wall5x5.map", 1, 0.4);
    check_theorem();
}

/* The checks can fail, and the theorem has a precondition the defaults meet
 * with a margin: a collision must cost more than a step by at least
 * gamma * (the largest one-step value difference), here
 * 0.95 * (U_1 - U_2) = 0.95 * 0.0418 = 0.040, i.e. collision reward below
 * about -0.080. With -0.07, robot 0 at (1,0) stepping W (away from its
 * goal) into robot 1 at (0,0) is better off bouncing back (-0.07, stays 3
 * moves away) than succeeding (-0.04, then 4 moves away), so the joint value
 * of that non-optimal action exceeds the single-agent one: assumption (5) of
 * the paper fails for non-optimal actions and so does admissibility. */
static void test_theorem_precondition_counterexample(void **state)
{
    sim_map_error_t err;
    assert_int_equal(sim_map_load(repo_path("maps/5x5.map"), &map, &err), SIM_MAP_OK);
    sim_world_params_t p;
    proc_params_world_defaults(&p);
    p.reward_collision = -0.07;
    char why[200];
    assert_int_equal(sim_world_init(&world, &map, &p, why, sizeof why), 0);
    for (int j = 0; j < APQ_NUM_ROBOTS; j++) { assert_int_equal(heur_solve(&world, j, GAMMA, &heur[j]), 0); }
    verdict_t vd = theorem();
    assert_true(vd.admissible > 0);
    assert_true(vd.monotonic > 0);
    /* the case above: state (1, 0), robot 0 W, robot 1 anything that stays */
    int s = jm.idx[1 * 25 + 0];
    int a = APQ_ACTION_W * 4 + APQ_ACTION_N; /* robot 1 bumps the north border */
    assert_true(q_joint(0, s, a, V[0]) > heur[0].q[1][APQ_ACTION_W] + 1e-3);
}

/* Definition 1 on the 23x23 map: one pass, no table (279,312 joint states
 * x 16 joint actions x up to 4 outcomes). */
static void test_monotonic_23x23(void **state)
{
    setup_world("maps/23x23.map", 0, 0.4);
    check_single_agent_bellman();
    const int cells = sim_map_cells(&map);
    static double U[APQ_NUM_ROBOTS][SIM_MAP_MAX_CELLS];
    for (int j = 0; j < APQ_NUM_ROBOTS; j++) {
        for (int c = 0; c < cells; c++) { U[j][c] = U_heur(j, c); }
    }
    long states = 0, checks = 0;
    double min_slack = INFINITY;
    for (int p0 = 0; p0 < cells; p0++) {
        for (int p1 = 0; p1 < cells; p1++) {
            if (p0 == p1 || map.wall[p0] || map.wall[p1]) { continue; }
            states++;
            if (p0 == map.goal[0] && p1 == map.goal[1]) { continue; } /* terminal */
            const uint16_t pos[APQ_NUM_ROBOTS] = {(uint16_t)p0, (uint16_t)p1};
            for (int a = 0; a < 16; a++) {
                double prob[4];
                sim_step_result_t res[4];
                int n = outcomes(pos, a / 4, a % 4, prob, res);
                double backup[APQ_NUM_ROBOTS] = {0, 0};
                for (int o = 0; o < n; o++) {
                    for (int j = 0; j < APQ_NUM_ROBOTS; j++) {
                        backup[j] += prob[o] * (res[o].reward[j] / 65536.0 + GAMMA * U[j][res[o].next[j]]);
                    }
                }
                for (int j = 0; j < APQ_NUM_ROBOTS; j++) {
                    const double qh = heur[j].q[pos[j]][j == 0 ? a / 4 : a % 4];
                    if (!(qh <= 0) || qh < backup[j] - TOL) {
                        print_error("robot %d at (%d,%d) joint action %d: heur %.12f, backup %.12f\n", j, p0, p1, a,
                                    qh, backup[j]);
                        fail();
                    }
                    min_slack = fmin(min_slack, qh - backup[j]);
                    checks++;
                }
            }
        }
    }
    assert_int_equal(states, 279312);
    assert_int_equal(checks, (279312L - 1) * 16 * 2);
    /* equality is reached (the partner out of the way): the bound is tight */
    assert_true(fabs(min_slack) < 1e-9);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_single_agent_5x5),
        cmocka_unit_test(test_single_agent_wall_map),
        cmocka_unit_test(test_rom_5x5_is_rounded_q),
        cmocka_unit_test(test_rom_23x23_text_is_rounded_q),
        cmocka_unit_test(test_theorem_5x5),
        cmocka_unit_test(test_theorem_5x5_large_footprint),
        cmocka_unit_test(test_theorem_wall_map),
        cmocka_unit_test(test_theorem_5x5_mistiming),
        cmocka_unit_test(test_theorem_wall_map_mistiming),
        cmocka_unit_test(test_theorem_precondition_counterexample),
        cmocka_unit_test(test_monotonic_23x23),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
