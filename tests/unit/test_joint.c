/* test_joint.c - the joint optimum (sim_joint_solve) and the equilibrium
 * check (sim_joint_nash) on small maps whose answers are worked out by hand.
 *
 * Dynamics of the evaluation: every move succeeds, a robot at its goal
 * stays, no stay action (a robot waits by bumping a wall or the border, or
 * by a collision). Footprint 0.4: two robots collide when they end in the
 * same cell or swap cells; following one another (one moves into the cell
 * the other leaves in the same step) and turning off at a right angle
 * (closest L-inf distance of the centres 0.5 > 0.4) do not collide.
 * Cells are written (x, y), y down from the top line. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "apq_types.h"
#include "proc_params.h"
#include "sim_joint.h"
#include "sim_world.h"

static sim_map_t map;
static sim_world_t world;
static sim_joint_t joint;  /* its joint optimum */
static sim_joint_t other; /* a second search of the same world */

static void load_text(const char *text)
{
    sim_map_error_t err;
    assert_int_equal(sim_map_parse(text, strlen(text), "t.map", &map, &err), SIM_MAP_OK);
    sim_world_params_t p;
    proc_params_world_defaults(&p);
    char why[300];
    assert_int_equal(sim_world_init(&world, &map, &p, why, sizeof why), 0);
    assert_int_equal(sim_joint_solve(&world, 0, &joint, why, sizeof why), 0);
}

static void load_file(const char *rel)
{
    char path[1024];
    const char *root = getenv("APQ_REPO");
    snprintf(path, sizeof path, "%s/%s", root ? root : ".", rel);
    sim_map_error_t err;
    if (sim_map_load(path, &map, &err) != SIM_MAP_OK) { fail_msg("cannot load %s: %s", path, err.message); }
    sim_world_params_t p;
    proc_params_world_defaults(&p);
    char why[300];
    assert_int_equal(sim_world_init(&world, &map, &p, why, sizeof why), 0);
    assert_int_equal(sim_joint_solve(&world, 0, &joint, why, sizeof why), 0);
}

static int cell(int x, int y) { return y * map.width + x; }

/* The stored plan, replayed through the world: the same cells, no collision,
 * both at their goals at its end, arrivals and sum as stated. */
static void check_plan(const sim_joint_t *j)
{
    assert_true(j->exists);
    assert_false(j->plan_truncated);
    uint16_t pos[2] = {map.start[0], map.start[1]};
    int32_t arrival[2] = {-1, -1};
    for (int k = 0; k < j->plan_len; k++) {
        assert_int_equal(j->plan[k].pos[0], pos[0]);
        assert_int_equal(j->plan[k].pos[1], pos[1]);
        for (int r = 0; r < 2; r++) {
            if (pos[r] == map.goal[r]) { assert_int_equal(j->plan[k].act[r], SIM_JOINT_AT_GOAL); }
            else { assert_true(j->plan[k].act[r] < APQ_NUM_ACTIONS); } /* never a stay action */
        }
        uint8_t ok[2] = {1, 1};
        sim_step_result_t res;
        sim_world_outcome(&world, pos, j->plan[k].act, ok, &res);
        assert_int_equal(res.collided, 0);
        for (int r = 0; r < 2; r++) {
            pos[r] = res.next[r];
            if (arrival[r] < 0 && pos[r] == map.goal[r]) { arrival[r] = k + 1; }
        }
    }
    assert_int_equal(pos[0], map.goal[0]);
    assert_int_equal(pos[1], map.goal[1]);
    assert_int_equal(j->plan_final[0], map.goal[0]);
    assert_int_equal(j->plan_final[1], map.goal[1]);
    assert_int_equal(arrival[0], j->plan_arrival[0]);
    assert_int_equal(arrival[1], j->plan_arrival[1]);
    assert_int_equal(arrival[0] + arrival[1], j->optimal_sum);
    assert_int_equal(j->plan_len, arrival[0] > arrival[1] ? arrival[0] : arrival[1]);
    assert_true(j->plan_len >= j->optimal_makespan);
    assert_int_equal(sim_joint_is_optimal(j, arrival, 0), 1);
}

/* The early stop and leaving collisions out change nothing (see sim_joint.h). */
static void check_variants(void)
{
    char why[300];
    assert_int_equal(sim_joint_solve(&world, SIM_JOINT_FULL, &other, why, sizeof why), 0);
    assert_int_equal(other.optimal_sum, joint.optimal_sum);
    assert_int_equal(other.optimal_makespan, joint.optimal_makespan);
    assert_true(other.states_expanded >= joint.states_expanded);
    assert_int_equal(sim_joint_solve(&world, SIM_JOINT_NO_COLLIDE, &other, why, sizeof why), 0);
    assert_int_equal(other.optimal_sum, joint.optimal_sum);
    assert_int_equal(other.optimal_makespan, joint.optimal_makespan);
}

static void expect(const char *file, int sum, int makespan)
{
    load_file(file);
    const sim_joint_t *j = &joint;
    char why[300] = "";
    assert_int_equal(sim_joint_plan_exists(j, why, sizeof why), 1);
    assert_int_equal(j->optimal_sum, sum);
    assert_int_equal(j->optimal_makespan, makespan);
    assert_int_equal(j->eval_cap, 4 * makespan);
    assert_int_equal(j->shortest[0], world.shortest[0]);
    assert_int_equal(j->shortest[1], world.shortest[1]);
    check_plan(j);
    check_variants();
}

/* ---- hand-made maps ------------------------------------------------------------- */

static void test_open_grid(void **state)
{
    /* joint_open.map, 3x3 open:   b . a
     *                             . . .
     *                             A . B
     * A (0,2) -> a (2,0) and B (2,2) -> b (0,0): 4 moves each. Robot 0
     * N N E E and robot 1 W W N N: at step 1 they are at (0,1) and (1,2),
     * step 2 (0,0) and (0,2), step 3 (1,0) and (0,1), step 4 (2,0) and
     * (0,0): never nearer than one cell diagonally, never a swap, so sum
     * 4 + 4 = 8 and makespan 4, the solo optimum. */
    expect("tests/maps/joint_open.map", 8, 4);
    assert_int_equal(joint.plan_arrival[0], 4);
    assert_int_equal(joint.plan_arrival[1], 4);

    /* joint_headon.map, 5x3 open, the middle row  A b . a B:
     * A (0,1) -> a (3,1) and B (4,1) -> b (1,1), 3 moves each along the row,
     * head-on. Staying in the row they must pass each other: impossible.
     * So one robot leaves the row: 3 horizontal + 2 vertical moves = 5, and
     * a robot arriving in 4 would need 3 horizontal moves and one bump, all
     * in the row. Best: 3 + 5 = 8 (e.g. robot 0 straight E E E; robot 1 N,
     * W, W, W, S behind it), makespan 5. */
    expect("tests/maps/joint_headon.map", 8, 5);
    assert_int_equal(world.shortest[0] + world.shortest[1], 6);
}

static void test_corridor_with_bay(void **state)
{
    /* joint_bay.map:   # # # . # # #
     *                  b A . . . B a
     * A (1,1) -> a (6,1), B (5,1) -> b (0,1): 5 moves each along the
     * corridor, head-on; the only place to pass is the bay (3,0). The robot
     * that yields needs 5 + 2 = 7 moves (up into the bay and down again).
     * The other cannot go straight: it would be at (3,1) at step 2, and the
     * yielder reaches the bay only at step 3 (two moves along, one up). So
     * it waits one step (bumping the wall above it or the border below) and
     * arrives at 6. E.g. robot 0 bumps N at step 1, robot 1 goes W W N
     * into the bay (steps 1-3), robot 0 passes E E E E E (steps 2-6) and
     * robot 1 comes out S behind it at step 4 (a right-angle turn after it,
     * no collision) and goes W W W: arrivals 6 and 7. Sum 13 (solo 10),
     * makespan 7 (the yielder's 7 moves). */
    expect("tests/maps/joint_bay.map", 13, 7);
    const sim_joint_t *j = &joint;
    assert_true((j->plan_arrival[0] == 6 && j->plan_arrival[1] == 7) ||
                (j->plan_arrival[0] == 7 && j->plan_arrival[1] == 6));
    /* the yielder's plan goes through the bay */
    int bay = 0;
    for (int k = 0; k < j->plan_len; k++) { bay |= j->plan[k].pos[0] == cell(3, 0) || j->plan[k].pos[1] == cell(3, 0); }
    assert_true(bay);
}

static void test_doorway(void **state)
{
    /* joint_doorway.map:   A . b
     *                      # . #
     *                      B . a
     * A (0,0) -> a (2,2) and B (0,2) -> b (2,0), 4 moves each, both through
     * the lane (1,0) (1,1) (1,2) in opposite directions: they can be in it
     * together only head-on, which ends in a collision. The first robot
     * is in the lane at steps 1..3 and leaves it at 4; the second enters at
     * the step the first leaves (following it out, no collision) at the
     * earliest, so it is at its lane end at 6 and its goal at 7. Sum 4 + 7 =
     * 11, makespan 7. */
    expect("tests/maps/joint_doorway.map", 11, 7);
    const sim_joint_t *j = &joint;
    assert_true((j->plan_arrival[0] == 4 && j->plan_arrival[1] == 7) ||
                (j->plan_arrival[0] == 7 && j->plan_arrival[1] == 4));
}

static void test_compatible_only_by_waiting(void **state)
{
    /* joint_wait.map:   # A #
     *                   B . b
     *                   # a #
     * A (1,0) -> a (1,2) and B (0,1) -> b (2,1), 2 moves each, both through
     * the centre (1,1) at step 1: there they collide. One robot waits one
     * step by bumping (robot 0 N into the border, or robot 1 W into it), and
     * then moves into the centre as the other leaves it at a right angle
     * (no collision): 2 + 3 = 5, makespan 3. Without the bump the waiting
     * robot would have no way to wait at all (there is no detour). */
    expect("tests/maps/joint_wait.map", 5, 3);
    assert_int_equal(world.shortest[0] + world.shortest[1], 4);
    const sim_joint_t *j = &joint;
    /* the plan's first step: one robot moves into the centre, the other bumps */
    uint8_t ok[2] = {1, 1};
    sim_step_result_t res;
    sim_world_outcome(&world, j->plan[0].pos, j->plan[0].act, ok, &res);
    assert_int_equal(res.bumped[0] + res.bumped[1], 1);
}

static void test_no_joint_plan(void **state)
{
    /* joint_nopass.map:  b A . B a  (one row). A (1,0) -> a (4,0), B (3,0)
     * -> b (0,0): 3 moves each alone, but in a one-cell corridor they can
     * never pass each other. */
    load_file("tests/maps/joint_nopass.map");
    const sim_joint_t *j = &joint;
    char why[300] = "";
    assert_int_equal(sim_joint_plan_exists(j, why, sizeof why), 0);
    assert_non_null(strstr(why, "pass each other"));
    assert_int_equal(j->exists, 0);
    assert_int_equal(j->optimal_sum, -1);
    assert_int_equal(j->optimal_makespan, -1);
    assert_int_equal(j->plan_len, 0);
    assert_int_equal(j->eval_cap, 4 * 3); /* 4 x the longer solo path */
    int32_t arrival[2] = {3, 3};
    assert_int_equal(sim_joint_is_optimal(j, arrival, 0), 0);
    check_variants();

    /* a goal in the other's only way:  b a . A B  (one row). Robot 0 goes
     * (3,0) -> a (1,0), robot 1 (4,0) -> b (0,0) behind it and must cross
     * (1,0), where robot 0 stays once arrived; robot 1 can never get ahead
     * of robot 0 in the corridor. Both goals reachable alone, no joint plan. */
    load_text("ba.AB\n");
    assert_int_equal(sim_joint_plan_exists(&joint, why, sizeof why), 0);

    /* a goal unreachable alone: the parser refuses such maps, so wall one in by hand */
    load_text("A.a\n...\nB.b\n");
    map.wall[cell(1, 0)] = 1;
    map.wall[cell(2, 1)] = 1;
    sim_world_params_t p;
    proc_params_world_defaults(&p);
    assert_int_equal(sim_world_init(&world, &map, &p, why, sizeof why), 0);
    assert_int_equal(sim_joint_solve(&world, 0, &joint, why, sizeof why), 0);
    assert_int_equal(sim_joint_plan_exists(&joint, why, sizeof why), 0);
    assert_non_null(strstr(why, "robot 0's goal cannot be reached"));
}

static void test_shipped_maps_keep_the_solo_optimum(void **state)
{
    /* On the paper's maps (and make paper's scale maps) the solo shortest
     * paths are compatible: the joint optimum is shortest[0] + shortest[1]
     * with makespan max(shortest), so "solved = jointly optimal" is the old
     * criterion "each robot in exactly its shortest number of moves", and
     * converged_trial, evaluations_solved and the Q checksums stay. */
    static const char *maps[] = {"5x5", "5x5_mistime_open", "5x5_mistime_wall", "9x9", "15x15", "23x23", "31x31"};
    for (size_t i = 0; i < sizeof maps / sizeof maps[0]; i++) {
        char rel[128];
        snprintf(rel, sizeof rel, "maps/%s.map", maps[i]);
        load_file(rel);
        const sim_joint_t *j = &joint;
        assert_true(j->exists);
        assert_int_equal(j->optimal_sum, world.shortest[0] + world.shortest[1]);
        assert_int_equal(j->optimal_makespan, world.shortest[0] > world.shortest[1] ? world.shortest[0] : world.shortest[1]);
        check_plan(j);
    }
}

/* ---- against a plain reference search on random small maps ----------------------- */

/* Dijkstra over all joint states, cost per step = robots still away, and a
 * BFS for the makespan, written without the search's decomposition. */
static void reference(int *sum_out, int *mk_out)
{
    const int cells = sim_map_cells(&map), n = cells * cells;
    static int dist[36 * 36], mk[36 * 36];
    static uint8_t done[36 * 36];
    assert_true(n <= 36 * 36);
    for (int s = 0; s < n; s++) { dist[s] = mk[s] = -1; done[s] = 0; }
    const int start = map.start[0] * cells + map.start[1], goal = map.goal[0] * cells + map.goal[1];
    dist[start] = 0;
    for (;;) {
        int s = -1;
        for (int t = 0; t < n; t++) {
            if (!done[t] && dist[t] >= 0 && (s < 0 || dist[t] < dist[s])) { s = t; }
        }
        if (s < 0 || s == goal) { break; }
        done[s] = 1;
        uint16_t pos[2] = {(uint16_t)(s / cells), (uint16_t)(s % cells)};
        int cost = (pos[0] != map.goal[0]) + (pos[1] != map.goal[1]);
        for (int a = 0; a < 16; a++) {
            uint8_t act[2] = {(uint8_t)(a / 4), (uint8_t)(a % 4)}, ok[2] = {1, 1};
            sim_step_result_t res;
            sim_world_outcome(&world, pos, act, ok, &res);
            int t = res.next[0] * cells + res.next[1];
            if (!done[t] && (dist[t] < 0 || dist[s] + cost < dist[t])) { dist[t] = dist[s] + cost; }
        }
    }
    /* makespan: plain BFS */
    static int queue[36 * 36];
    int head = 0, tail = 0;
    mk[start] = 0;
    queue[tail++] = start;
    while (head < tail) {
        int s = queue[head++];
        if (s == goal) { break; }
        uint16_t pos[2] = {(uint16_t)(s / cells), (uint16_t)(s % cells)};
        for (int a = 0; a < 16; a++) {
            uint8_t act[2] = {(uint8_t)(a / 4), (uint8_t)(a % 4)}, ok[2] = {1, 1};
            sim_step_result_t res;
            sim_world_outcome(&world, pos, act, ok, &res);
            int t = res.next[0] * cells + res.next[1];
            if (mk[t] < 0) { mk[t] = mk[s] + 1; queue[tail++] = t; }
        }
    }
    *sum_out = dist[goal];
    *mk_out = mk[goal];
}

static void test_against_reference_search(void **state)
{
    uint32_t lcg = 12345;
    int tested = 0, conflicts = 0, none = 0;
    for (int it = 0; it < 400; it++) {
        int w = 3 + (int)((lcg = lcg * 1103515245u + 12345u) >> 16) % 4;
        int h = 1 + (int)((lcg = lcg * 1103515245u + 12345u) >> 16) % 5;
        if (w * h < 5) { continue; } /* room for the four marks and a free cell */
        char g[40], text[64];
        for (int c = 0; c < w * h; c++) { g[c] = ((lcg = lcg * 1103515245u + 12345u) >> 16) % 4 == 0 ? '#' : '.'; }
        for (int i = 0; i < 4; i++) {
            int c;
            do { c = (int)((lcg = lcg * 1103515245u + 12345u) >> 16) % (w * h); } while (strchr("AaBb", g[c]));
            g[c] = "AaBb"[i];
        }
        int k = 0;
        for (int y = 0; y < h; y++) {
            for (int x = 0; x < w; x++) { text[k++] = g[y * w + x]; }
            text[k++] = '\n';
        }
        text[k] = '\0';
        sim_map_error_t err;
        if (sim_map_parse(text, (size_t)k, "r.map", &map, &err) != SIM_MAP_OK) { continue; } /* a goal walled off */
        sim_world_params_t p;
        proc_params_world_defaults(&p);
        char why[300];
        assert_int_equal(sim_world_init(&world, &map, &p, why, sizeof why), 0);
        assert_int_equal(sim_joint_solve(&world, 0, &joint, why, sizeof why), 0);
        int sum, mk;
        reference(&sum, &mk);
        if (joint.optimal_sum != sum || joint.optimal_makespan != mk) {
            fail_msg("map\n%sjoint search: sum %d makespan %d; reference: sum %d makespan %d", text,
                     joint.optimal_sum, joint.optimal_makespan, sum, mk);
        }
        if (joint.exists) { check_plan(&joint); }
        check_variants();
        tested++;
        none += !joint.exists;
        conflicts += joint.exists && sum > world.shortest[0] + world.shortest[1];
    }
    /* the sample holds every kind: compatible, conflicting, impossible */
    assert_true(tested > 200);
    assert_true(none > 0);
    assert_true(conflicts > 0);
}

/* ---- equilibrium ----------------------------------------------------------------- */

typedef struct {
    int kind;             /* which hand-made policy pair */
    uint32_t calls[2][3 * 3 * 3 * 3];
} pol_ctx_t;

/* On joint_wait.map (robot 0 goes down the N-S corridor, robot 1 along W-E):
 *  kind 0: robot 0 always S; robot 1 bumps W while robot 0 is at its start
 *          (1,0), else E.
 *  kind 1: as 0, but robot 1 also waits while robot 0 is in the centre.
 *  kind 2: as 0, but robot 1 always bumps W (never arrives).
 *  kind 3: robot 0 bumps N while robot 1 is at its start (0,1), else S;
 *          robot 1 always E. */
static uint8_t wait_policy(void *vctx, int robot, uint16_t p0, uint16_t p1)
{
    pol_ctx_t *ctx = vctx;
    ctx->calls[robot][p0 * 9 + p1]++;
    const int start0 = cell(1, 0), centre = cell(1, 1), start1 = cell(0, 1);
    if (robot == 0) { return ctx->kind == 3 && p1 == start1 ? APQ_ACTION_N : APQ_ACTION_S; }
    switch (ctx->kind) {
    case 0: return p0 == start0 ? APQ_ACTION_W : APQ_ACTION_E;
    case 1: return p0 == start0 || p0 == centre ? APQ_ACTION_W : APQ_ACTION_E;
    case 2: return APQ_ACTION_W;
    default: return APQ_ACTION_E;
    }
}

static void test_nash_hand_made_policies(void **state)
{
    load_file("tests/maps/joint_wait.map");
    const int32_t cap = joint.eval_cap;
    sim_joint_nash_t out;
    pol_ctx_t ctx;

    /* kind 0: step 1 robot 0 S to the centre, robot 1 bumps; step 2 robot 0
     * S to its goal (arrives at 2), robot 1 E into the centre behind it;
     * step 3 robot 1 E to its goal (3). Robot 0 cannot beat its shortest
     * path, 2. Robot 1 moving E at step 1 meets robot 0 in the centre: a
     * collision, nobody moves, and the same state repeats, so 3 is its
     * best. An equilibrium, and jointly optimal (2 + 3 = 5). */
    memset(&ctx, 0, sizeof ctx);
    assert_int_equal(sim_joint_nash(&world, &joint, wait_policy, &ctx, cap, &out), 0);
    assert_int_equal(out.arrival[0], 2);
    assert_int_equal(out.arrival[1], 3);
    assert_int_equal(out.collisions, 0);
    assert_int_equal(out.steps, 3);
    assert_int_equal(out.best_response[0], 2);
    assert_int_equal(out.best_response[1], 3);
    assert_int_equal(out.nash, 1);
    assert_int_equal(out.optimal, 1);
    for (int r = 0; r < 2; r++) {
        for (int s = 0; s < 81; s++) { assert_true(ctx.calls[r][s] <= 1); } /* answers cached */
    }

    /* kind 1: robot 1 also waits while robot 0 is in the centre, so it moves
     * at step 3 and arrives at 4. Moving E at step 2 (as robot 0 leaves the
     * centre downwards) it would arrive at 3: not an equilibrium. */
    memset(&ctx, 0, sizeof ctx);
    ctx.kind = 1;
    assert_int_equal(sim_joint_nash(&world, &joint, wait_policy, &ctx, cap, &out), 0);
    assert_int_equal(out.arrival[0], 2);
    assert_int_equal(out.arrival[1], 4);
    assert_int_equal(out.best_response[0], 2);
    assert_int_equal(out.best_response[1], 3);
    assert_int_equal(out.nash, 0);
    assert_int_equal(out.optimal, 0);

    /* kind 2: robot 1 never arrives within the cap; it could at 3 */
    memset(&ctx, 0, sizeof ctx);
    ctx.kind = 2;
    assert_int_equal(sim_joint_nash(&world, &joint, wait_policy, &ctx, cap, &out), 0);
    assert_int_equal(out.arrival[1], -1);
    assert_int_equal(out.steps, cap);
    assert_int_equal(out.best_response[1], 3);
    assert_int_equal(out.nash, 0);

    /* kind 3: the mirror of kind 0, robot 0 yields: arrivals 3 and 2. Robot
     * 0 moving S at step 1 collides with robot 1 in the centre; its best is
     * 3. Robot 1: 2. Also an equilibrium, also optimal. */
    memset(&ctx, 0, sizeof ctx);
    ctx.kind = 3;
    assert_int_equal(sim_joint_nash(&world, &joint, wait_policy, &ctx, cap, &out), 0);
    assert_int_equal(out.arrival[0], 3);
    assert_int_equal(out.arrival[1], 2);
    assert_int_equal(out.best_response[0], 3);
    assert_int_equal(out.best_response[1], 2);
    assert_int_equal(out.nash, 1);
    assert_int_equal(out.optimal, 1);

    /* a cap shorter than the pair's arrivals: nobody within it, and no better
     * deviation within it either: equal (-1 = -1), and not optimal */
    memset(&ctx, 0, sizeof ctx);
    assert_int_equal(sim_joint_nash(&world, &joint, wait_policy, &ctx, 1, &out), 0);
    assert_int_equal(out.arrival[0], -1);
    assert_int_equal(out.best_response[0], -1);
    assert_int_equal(out.nash, 1);
    assert_int_equal(out.optimal, 0);
}

/* Both robots head for their goals, robot 0 vertical moves first and robot 1
 * horizontal first (the paths of tests/unit/test_run.c on 5x5.map). */
static uint8_t toward_policy(void *ctx, int robot, uint16_t p0, uint16_t p1)
{
    (void)ctx;
    int pos = robot == 0 ? p0 : p1, w = map.width;
    int x = pos % w, y = pos / w, gx = map.goal[robot] % w, gy = map.goal[robot] / w;
    int v = y > gy ? APQ_ACTION_N : y < gy ? APQ_ACTION_S : -1;
    int h = x < gx ? APQ_ACTION_E : x > gx ? APQ_ACTION_W : -1;
    int first = robot == 0 ? v : h, second = robot == 0 ? h : v;
    return (uint8_t)(first >= 0 ? first : second >= 0 ? second : APQ_ACTION_N);
}

static void test_nash_on_paper_map(void **state)
{
    load_file("maps/5x5.map");
    sim_joint_nash_t out;
    assert_int_equal(sim_joint_nash(&world, &joint, toward_policy, NULL, joint.eval_cap, &out), 0);
    assert_int_equal(out.arrival[0], 4);
    assert_int_equal(out.arrival[1], 4);
    assert_int_equal(out.best_response[0], 4);
    assert_int_equal(out.best_response[1], 4);
    assert_int_equal(out.nash, 1);
    assert_int_equal(out.optimal, 1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_open_grid),
        cmocka_unit_test(test_corridor_with_bay),
        cmocka_unit_test(test_doorway),
        cmocka_unit_test(test_compatible_only_by_waiting),
        cmocka_unit_test(test_no_joint_plan),
        cmocka_unit_test(test_shipped_maps_keep_the_solo_optimum),
        cmocka_unit_test(test_against_reference_search),
        cmocka_unit_test(test_nash_hand_made_policies),
        cmocka_unit_test(test_nash_on_paper_map),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
