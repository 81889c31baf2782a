/* test_game.c - the team game under the real dynamics (sim/sim_game.h).
 *
 * Hand-worked optima on tiny maps; value iteration against the heuristic
 * search (shipped maps and seeded random ones); the heuristic's admissibility
 * wherever the search used it; exact policy evaluation against Monte Carlo
 * within its interval; the optimal policy's regret and Nash epsilons; a bad
 * policy's regret.
 *
 * Notation of the hand-worked values: p = success_q16 / 65536 (0.8999939),
 * r = reward_step_q16 / 65536 (-0.0399933), gamma = 0.95. A "stage" in which
 * one move must succeed while every robot still away pays its step reward
 * each step (c in total a step) has the value
 *   V = c + gamma (p V_next + (1 - p) V)  =>  V = (c + gamma p V_next) / (1 - gamma (1 - p)),
 * and U_d, the single-agent value d moves from the goal, is that chain with
 * c = r: U_0 = 0, U_d = (r + gamma p U_{d-1}) / (1 - gamma (1 - p)). */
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
#include "sim_world.h"

#define GAMMA 0.95
#define TOL 1e-9

static sim_map_t map;
static sim_world_t world;
static sim_game_t game, game2;
static double P, R;

static const char *repo_path(const char *rel)
{
    static char buf[1024];
    const char *root = getenv("APQ_REPO");
    snprintf(buf, sizeof buf, "%s/%s", root ? root : ".", rel);
    return buf;
}

static void init_world(void)
{
    sim_world_params_t p;
    proc_params_world_defaults(&p);
    char why[200];
    assert_int_equal(sim_world_init(&world, &map, &p, why, sizeof why), 0);
    P = world.success_q16 / 65536.0;
    R = world.reward_step_q16 / 65536.0;
}

static void load_map(const char *rel)
{
    sim_map_error_t err;
    assert_int_equal(sim_map_load(repo_path(rel), &map, &err), SIM_MAP_OK);
    init_world();
}

/* A map from rows of '.' and '#', with the starts and goals given as cells
 * (the text format cannot put a goal on the other robot's start). */
static void make_map(const char *rows, int width, int s0, int g0, int s1, int g1)
{
    memset(&map, 0, sizeof map);
    map.width = width;
    map.height = (int)strlen(rows) / width;
    for (int c = 0; c < map.width * map.height; c++) { map.wall[c] = rows[c] == '#'; }
    map.num_robots = 2;
    map.start[0] = (uint16_t)s0;
    map.goal[0] = (uint16_t)g0;
    map.start[1] = (uint16_t)s1;
    map.goal[1] = (uint16_t)g1;
    snprintf(map.name, sizeof map.name, "made");
    init_world();
}

/* A random small map into `map`: 3-5 wide, 2 to 1 + heights high, each cell
 * a wall one time in wall_one_in, four distinct free cells (a partial
 * shuffle) for the starts and goals. 0 when fewer than four cells are free
 * (the caller draws again). */
static int random_map(rng_t *rng, uint32_t heights, uint32_t wall_one_in)
{
    memset(&map, 0, sizeof map);
    map.width = 3 + (int)rng_below(rng, 3);
    map.height = 2 + (int)rng_below(rng, heights);
    const int cells = map.width * map.height;
    int free_cells[SIM_MAP_MAX_CELLS], nf = 0;
    for (int c = 0; c < cells; c++) {
        map.wall[c] = rng_below(rng, wall_one_in) == 0;
        if (!map.wall[c]) { free_cells[nf++] = c; }
    }
    if (nf < 4) { return 0; }
    for (int k = 0; k < 4; k++) {
        int j = k + (int)rng_below(rng, (uint32_t)(nf - k));
        int t = free_cells[k];
        free_cells[k] = free_cells[j];
        free_cells[j] = t;
    }
    map.num_robots = 2;
    map.start[0] = (uint16_t)free_cells[0];
    map.goal[0] = (uint16_t)free_cells[1];
    map.start[1] = (uint16_t)free_cells[2];
    map.goal[1] = (uint16_t)free_cells[3];
    return 1;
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

static double stage(double c, double v_next) { return (c + GAMMA * P * v_next) / (1 - GAMMA * (1 - P)); }
static double U(int d) { return d == 0 ? 0 : stage(R, U(d - 1)); }

/* V* by value iteration and by the search; they agree. Returns V*(start). */
static double solve_both(void)
{
    char why[200];
    sim_game_solve_t vi, se;
    init_game(&game, 1000000);
    init_game(&game2, 1000000);
    assert_int_equal(sim_game_solve_vi(&game, &vi, why, sizeof why), 0);
    assert_int_equal(sim_game_solve_search(&game2, &se, why, sizeof why), 0);
    assert_int_equal(vi.heuristic_raises, 0);
    assert_int_equal(se.heuristic_raises, 0);
    if (fabs(vi.v_start - se.v_start) > 2 * TOL) {
        print_error("VI %.12f, search %.12f\n", vi.v_start, se.v_start);
        fail();
    }
    assert_true(se.states_touched <= vi.states_touched);
    return vi.v_start;
}

/* ---- hand-worked optima ------------------------------------------------------------- */

/* 1x3 corridor, cells 0 1 2: robot 0 from 0 to its goal 1, robot 1 from 2
 * to its goal 0. Robot 1 can never pass robot 0, so the joint goal is
 * unreachable and the game never ends: robot 1 pays r every step, for good
 * (r / (1 - gamma) = -0.8), best by bumping the east border, since stepping
 * into robot 0 costs both a collision. Robot 0 walks to its goal, one stage:
 * U_1. So V* = U_1 + r / (1 - gamma) = -0.044192 - 0.799866 = -0.844057,
 * while the heuristic says U_1 + U_2 = -0.130134 (robot 1 alone would be 2
 * moves away). */
static void test_corridor_1x3(void **state)
{
    make_map("...", 3, 0, 1, 2, 0);
    double v = solve_both();
    double hand = U(1) + R / (1 - GAMMA);
    assert_true(fabs(v - hand) < 2 * TOL);
    assert_true(fabs(sim_game_heuristic(&game, game.start) - (U(1) + U(2))) < 1e-12);
}

/* The value of one option in a state whose other outcomes are known: n
 * outcomes of probability prob[o] and team reward rew[o], to the value
 * next[o], or back to the state itself when next[o] is NAN (a failure, or a
 * collision, which holds both robots):
 *   V = (sum_o prob rew + gamma sum_{o not self} prob next) / (1 - gamma sum_{o self} prob). */
static double option(int n, const double *prob, const double *rew, const double *next)
{
    double num = 0, self = 0;
    for (int o = 0; o < n; o++) {
        num += prob[o] * rew[o];
        if (isnan(next[o])) { self += prob[o]; }
        else { num += GAMMA * prob[o] * next[o]; }
    }
    return num / (1 - GAMMA * self);
}

/* One robot steps into the cell the other is leaving at a right angle: the
 * swept footprints never meet (at time t one is t along, the other 1 - t
 * away), so following costs nothing when the leader's move succeeds; when
 * it fails (1 - p) and the follower's succeeds (p), both collide (C each).
 * Outcomes in the order (leader, follower) = ss, sf, fs, ff. */
static double follow(double v_ss, double v_sf)
{
    const double C = world.reward_collision_q16 / 65536.0;
    const double prob[4] = {P * P, P * (1 - P), (1 - P) * P, (1 - P) * (1 - P)};
    const double rew[4] = {2 * R, 2 * R, 2 * C, 2 * R};
    const double next[4] = {v_ss, v_sf, NAN, NAN};
    return option(4, prob, rew, next);
}

/* 2x2: cells 0 1 / 2 3 ("AB" / "ba"): robot 0 from 0 to 3, robot 1 from 1
 * to 2, two moves each; the diagonals cross. One robot goes first (by
 * symmetry either; robot 0 down the west column, say), the other either
 * waits (bumps the border) or follows at once into the cell being left:
 *   Z = (2, 0): robot 0 E to its goal; robot 1 S into 2, waiting or following:
 *     wait   stage(2r, U_1)            follow  follow(0, U_1)
 *   Y = (2, 1): robot 0 E, robot 1 W, in different rows, at once:
 *     (p^2 -> (3,0): U_1, p(1-p) -> (3,1): U_2, (1-p)p -> Z, (1-p)^2 -> Y),
 *     or robot 1 waits: stage(2r, U_2)
 *   X = (0, 1): robot 0 S; robot 1 W waiting, stage(2r, Y), or following,
 *     follow(Z, Y).
 * V* = X, with the better option in each (VI, which tries every joint
 * action in every state, agrees to 1e-9). Numbers: Z: wait -0.130134,
 * follow -0.104496; Y: both -0.131525, wait -0.169577; X: wait -0.212642,
 * follow -0.201597 = V* (heuristic 2 U_2 = -0.171884). */
static void test_2x2(void **state)
{
    static const char text[] = "AB\nba\n";
    sim_map_error_t err;
    assert_int_equal(sim_map_parse(text, sizeof text - 1, "2x2", &map, &err), SIM_MAP_OK);
    init_world();
    double v = solve_both();
    double vz = fmax(stage(2 * R, U(1)), follow(0, U(1)));
    const double prob[4] = {P * P, P * (1 - P), (1 - P) * P, (1 - P) * (1 - P)};
    const double rew[4] = {2 * R, 2 * R, 2 * R, 2 * R};
    const double next[4] = {U(1), U(2), vz, NAN};
    double vy = fmax(option(4, prob, rew, next), stage(2 * R, U(2)));
    double vx = fmax(stage(2 * R, vy), follow(vz, vy));
    if (fabs(v - vx) > 2 * TOL) {
        print_error("V* %.12f, by hand %.12f (Y %.12f, Z %.12f)\n", v, vx, vy, vz);
        fail();
    }
    assert_true(fabs(sim_game_value(&game, sim_game_joint_state(&game, 2, 0)) - vz) < 2 * TOL);
    assert_true(fabs(sim_game_value(&game, sim_game_joint_state(&game, 2, 1)) - vy) < 2 * TOL);
    /* following pays here: it saves a stage at a (1-p)p risk of a collision */
    assert_true(follow(vz, vy) > stage(2 * R, vy));
}

/* The smallest passing place: a bay (1,0) above the middle of a 3-cell
 * corridor, cells  # 1 #  /  3 4 5. Robot 0 from 3 to 5, robot 1 from 5 to
 * 3: they must swap, one through the bay. Say robot 1 yields (by symmetry
 * either); a robot may follow the other into the cell it is leaving at a
 * right angle (follow() above) or wait:
 *   S4 = (4, 1): robot 0 E to its goal, robot 1 in the bay S into 4:
 *        wait stage(2r, U_2) (robot 1 then alone two moves from 3), or follow(U_1, U_2)
 *   S3 = (3, 1): robot 0 E into 4, robot 1 waits in the bay: stage(2r, S4)
 *   S2 = (3, 4): robot 1 N into the bay; robot 0 waits, stage(2r, S3), or
 *        follows into 4, follow(S4, S3)
 *   S1 = (3, 5): robot 1 W into 4 (robot 0 cannot move: 4 is the only way): stage(2r, S2)
 * Numbers: S4 wait -0.169577, follow -0.146015; S3 -0.226332; S2 wait
 * -0.302211, follow -0.245857; V* = S1 = -0.320657 (VI agrees; heuristic
 * 2 U_2 = -0.171884). */
static void test_bay_3x2(void **state)
{
    make_map("#.#...", 3, 3, 5, 5, 3);
    double v = solve_both();
    double s4 = fmax(stage(2 * R, U(2)), follow(U(1), U(2)));
    double s3 = stage(2 * R, s4);
    double s2 = fmax(stage(2 * R, s3), follow(s4, s3));
    double s1 = stage(2 * R, s2);
    if (fabs(v - s1) > 2 * TOL) {
        print_error("V* %.12f, by hand %.12f (S2 %.12f, S3 %.12f, S4 %.12f)\n", v, s1, s2, s3, s4);
        fail();
    }
    assert_true(fabs(sim_game_value(&game, sim_game_joint_state(&game, 4, 1)) - s4) < 2 * TOL);
}

/* ---- value iteration against the search ---------------------------------------- */

/* Every state the search holds: an upper bound on V* (it is within
 * tolerance on the states the optimal policy reaches), and h >= V* there and
 * everywhere. */
static void check_admissible(void)
{
    const sim_map_t *m = &world.map;
    const int cells = sim_map_cells(m);
    long held = 0;
    for (int p0 = 0; p0 < cells; p0++) {
        for (int p1 = 0; p1 < cells; p1++) {
            if (p0 == p1 || m->wall[p0] || m->wall[p1]) { continue; }
            uint32_t s = sim_game_joint_state(&game, p0, p1);
            double vstar = sim_game_value(&game, s);
            assert_false(isnan(vstar));
            if (sim_game_heuristic(&game, s) < vstar - 1e-12) {
                print_error("h(%d,%d) = %.12f < V* %.12f\n", p0, p1, sim_game_heuristic(&game, s), vstar);
                fail();
            }
            double vs = sim_game_value(&game2, s);
            if (!isnan(vs)) {
                held++;
                assert_true(vs >= vstar - 2 * TOL);
                assert_true(vs <= sim_game_heuristic(&game, s) + 1e-12);
            }
        }
    }
    assert_true(held > 0);
}

static void test_shipped_maps(void **state)
{
    static const char *maps[] = {"tests/maps/joint_bay.map", "tests/maps/joint_doorway.map", "tests/maps/joint_headon.map",
                                 "tests/maps/joint_wait.map", "tests/maps/joint_nopass.map", "maps/5x5.map",
                                 "tests/maps/wall5x5.map"};
    for (size_t k = 0; k < sizeof maps / sizeof maps[0]; k++) {
        load_map(maps[k]);
        solve_both();
        check_admissible();
    }
}

/* Seeded random small maps: 3..5 x 2..5, a fifth of the cells walls, starts
 * and goals on four distinct free cells (reachable or not: the game is
 * defined either way). */
static void test_random_maps(void **state)
{
    rng_t rng;
    rng_seed(&rng, 16);
    int made = 0;
    while (made < 40) {
        if (!random_map(&rng, 4, 5)) { continue; }
        snprintf(map.name, sizeof map.name, "random%d", made);
        init_world();
        solve_both();
        check_admissible();
        made++;
    }
}

/* ---- policies ------------------------------------------------------------------------- */

typedef struct {
    sim_game_t *g;
    long calls;
    int kind;                 /* 0: the optimal policy of g; 1: always N; 2: a fixed random one;
                               * 3: g's optimal one with a random action in a quarter of the states */
} policy_ctx_t;

static int test_policy(void *ctx, uint64_t s64, uint8_t *act)
{
    policy_ctx_t *pc = ctx;
    const uint32_t s = (uint32_t)s64; /* two robots: the state fits, and the hashes are 32-bit */
    pc->calls++;
    if (pc->kind == 0 || (pc->kind == 3 && (s * 2654435761u) >> 30 != 0)) {
        return sim_game_optimal_policy(pc->g, s, act);
    }
    if (pc->kind == 1) {
        act[0] = act[1] = APQ_ACTION_N;
        return 0;
    }
    uint32_t h = s * 2654435761u;
    h ^= h >> 13;
    h *= 0x5bd1e995u;
    h ^= h >> 15;
    act[0] = (uint8_t)(h & 3);
    act[1] = (uint8_t)((h >> 2) & 3);
    return 0;
}

static void evaluate(sim_game_t *g, policy_ctx_t *pc, double v_opt, sim_game_eval_t *ev)
{
    char why[200];
    pc->calls = 0;
    assert_int_equal(sim_game_evaluate(g, test_policy, pc, v_opt, ev, why, sizeof why), 0);
    assert_int_equal(pc->calls, ev->policy_calls); /* asked once per state */
}

/* Team optimal means no joint deviation improves the SUM, so neither does a
 * unilateral one: regret ~0. A robot's own return can still gain (its Nash
 * epsilon > 0): on the bay map the robot that yields pays for it, and
 * against its partner's fixed team-optimal policy it does better by not
 * yielding, the partner then yielding at its own larger cost. What holds for
 * every policy is epsilon >= 0 (its own policy is one of its responses). */
static void test_optimal_policy(void **state)
{
    static const char *maps[] = {"tests/maps/joint_bay.map", "maps/5x5.map", "tests/maps/joint_doorway.map"};
    for (size_t k = 0; k < 3; k++) {
        load_map(maps[k]);
        double vstar = solve_both();
        for (int which = 0; which < 2; which++) { /* the VI policy, the search's */
            policy_ctx_t pc = {which ? &game2 : &game, 0, 0};
            sim_game_eval_t ev;
            evaluate(&game, &pc, vstar, &ev);
            assert_int_equal(ev.method, SIM_GAME_EXACT);
            assert_true(fabs(ev.regret) < 4 * TOL);
            assert_true(fabs(ev.v_robot[0] + ev.v_robot[1] - ev.v_sum) < 1e-12);
            for (int r = 0; r < 2; r++) {
                assert_false(isnan(ev.nash_epsilon[r]));
                assert_true(ev.nash_epsilon[r] > -4 * TOL);
            }
            assert_int_equal(ev.heuristic_raises, 0);
            if (k == 0) { /* the yielding robot would rather not */
                assert_true(fmax(ev.nash_epsilon[0], ev.nash_epsilon[1]) > 1e-3);
            }
        }
    }
}

static void test_bad_policies(void **state)
{
    load_map("maps/5x5.map");
    double vstar = solve_both();
    policy_ctx_t north = {NULL, 0, 1}, rnd = {NULL, 0, 2};
    sim_game_eval_t ev;
    /* always N: the robots end at the north border, the joint goal is never
     * reached, and a robot still away pays r for good (r / (1 - gamma) = -0.8) */
    evaluate(&game, &north, vstar, &ev);
    assert_int_equal(ev.method, SIM_GAME_EXACT);
    assert_true(ev.regret > 0.3);
    assert_true(fmax(ev.nash_epsilon[0], ev.nash_epsilon[1]) > 0.1);
    for (int r = 0; r < 2; r++) { assert_true(ev.nash_epsilon[r] > -4 * TOL); }
    evaluate(&game, &rnd, vstar, &ev);
    assert_true(ev.regret > 1e-3);
    for (int r = 0; r < 2; r++) { assert_true(ev.nash_epsilon[r] > -4 * TOL); }
}

/* The same policies evaluated with a state cap too small for the exact
 * method: Monte Carlo (10,000 episodes, seed 1), whose 95% intervals hold
 * the exact values (deterministic: the seed is fixed). */
static void test_monte_carlo(void **state)
{
    load_map("tests/maps/joint_bay.map");
    double vstar = solve_both();
    for (int kind = 0; kind <= 3; kind += 3) {
        policy_ctx_t pc = {&game, 0, kind};
        sim_game_eval_t exact, mc;
        evaluate(&game, &pc, vstar, &exact);
        assert_int_equal(exact.method, SIM_GAME_EXACT);
        init_game(&game2, 1);
        evaluate(&game2, &pc, vstar, &mc);
        assert_int_equal(mc.method, SIM_GAME_MONTE_CARLO);
        assert_int_equal(mc.episodes, 10000);
        assert_true(mc.horizon > 100);
        for (int r = 0; r < 2; r++) {
            assert_true(mc.ci95_robot[r] > 0);
            if (fabs(mc.v_robot[r] - exact.v_robot[r]) > mc.ci95_robot[r]) {
                print_error("policy %d robot %d: MC %.6f +- %.6f, exact %.6f\n", kind, r, mc.v_robot[r],
                            mc.ci95_robot[r], exact.v_robot[r]);
                fail();
            }
        }
        assert_true(fabs(mc.v_sum - exact.v_sum) <= mc.ci95_sum);
        for (int r = 0; r < 2; r++) { assert_true(isnan(mc.nash_epsilon[r])); } /* no best response fits in 1 state */
        assert_true(fabs(mc.regret - (vstar - mc.v_sum)) < 1e-12);
    }
}

/* The search's policy (its tie rule included) is optimal to tolerance on
 * the random maps too, with the mistiming penalty and a wide footprint as
 * well: evaluated exactly, its regret against the VI optimum is ~0. */
static void test_random_maps_policy(void **state)
{
    rng_t rng;
    rng_seed(&rng, 1616);
    for (int made = 0; made < 30;) {
        if (!random_map(&rng, 3, 6)) { continue; }
        sim_world_params_t p;
        proc_params_world_defaults(&p);
        p.mistime_enabled = made % 3 == 1;
        p.footprint = made % 3 == 2 ? 0.7 : 0.4;
        char why[200];
        assert_int_equal(sim_world_init(&world, &map, &p, why, sizeof why), 0);
        double vstar = solve_both();
        check_admissible();
        policy_ctx_t pc = {&game2, 0, 0};
        sim_game_eval_t ev;
        evaluate(&game, &pc, vstar, &ev);
        assert_int_equal(ev.method, SIM_GAME_EXACT);
        if (fabs(ev.regret) > 4 * TOL) {
            print_error("random map %d: regret %.3g\n", made, ev.regret);
            fail();
        }
        for (int r = 0; r < 2; r++) { assert_true(ev.nash_epsilon[r] > -4 * TOL); }
        made++;
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_corridor_1x3),
        cmocka_unit_test(test_2x2),
        cmocka_unit_test(test_bay_3x2),
        cmocka_unit_test(test_shipped_maps),
        cmocka_unit_test(test_random_maps),
        cmocka_unit_test(test_optimal_policy),
        cmocka_unit_test(test_bad_policies),
        cmocka_unit_test(test_monte_carlo),
        cmocka_unit_test(test_random_maps_policy),
    };
    int failed = cmocka_run_group_tests(tests, NULL, NULL);
    sim_game_free(&game);
    sim_game_free(&game2);
    return failed;
}
