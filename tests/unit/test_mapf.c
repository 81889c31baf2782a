/* test_mapf.c - the N-robot joint optimum (sim_mapf_solve) against
 * independent answers:
 *   N = 2: sim_joint_solve (the two-robot BFS) on every shipped two-robot
 *          map and on seeded random small maps;
 *   N = 3, 4: a brute force over every reachable joint state (Dijkstra on
 *          (sum, steps) and a BFS for the makespan), every joint action of
 *          4^away asked of sim_world_outcome, on seeded random small maps;
 * plus hand-worked maps, and limits that are hit (UNKNOWN, never a number).
 * Every plan is replayed through the world. */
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
#include "rng.h"
#include "sim_joint.h"
#include "sim_mapf.h"
#include "sim_world.h"

static sim_map_t map;
static sim_world_t world;
static sim_mapf_t mapf;
static sim_joint_t joint;

static const char *repo_path(const char *rel)
{
    static char path[1024];
    const char *root = getenv("APQ_REPO");
    snprintf(path, sizeof path, "%s/%s", root ? root : ".", rel);
    return path;
}

static void init_world(void)
{
    sim_world_params_t p;
    proc_params_world_defaults(&p);
    char why[300];
    if (sim_world_init(&world, &map, &p, why, sizeof why) != 0) { fail_msg("world: %s", why); }
}

static void solve(const sim_mapf_limits_t *lim)
{
    char why[300];
    assert_int_equal(sim_mapf_solve(&world, SIM_MAPF_BOTH, lim, &mapf, why, sizeof why), 0);
}

/* The plan replayed through the world: the stated cells, no stay action,
 * every robot at its goal at the end, arrivals summing to the optimum, as
 * long as its makespan is the plan's length. */
static void check_plan(void)
{
    const int n = map.num_robots;
    assert_int_equal(mapf.sum_status, SIM_MAPF_OPTIMAL);
    assert_false(mapf.plan_truncated);
    uint16_t pos[APQ_MAX_ROBOTS] = {0};
    int32_t arrival[APQ_MAX_ROBOTS] = {-1, -1, -1, -1}, sum = 0, last = 0;
    for (int r = 0; r < n; r++) {
        pos[r] = map.start[r];
        if (pos[r] == map.goal[r]) { arrival[r] = 0; }
    }
    for (int k = 0; k < mapf.plan_len; k++) {
        uint8_t act[APQ_MAX_ROBOTS] = {4, 4, 4, 4}, ok[APQ_MAX_ROBOTS] = {1, 1, 1, 1};
        for (int r = 0; r < n; r++) {
            assert_int_equal(mapf.plan[k].pos[r], pos[r]);
            act[r] = mapf.plan[k].act[r];
            if (pos[r] == map.goal[r]) { assert_int_equal(act[r], SIM_MAPF_AT_GOAL); }
            else { assert_true(act[r] < APQ_NUM_ACTIONS); }
        }
        sim_step_result_t res;
        sim_world_outcome(&world, pos, act, ok, &res);
        for (int r = 0; r < n; r++) {
            pos[r] = res.next[r];
            if (arrival[r] < 0 && pos[r] == map.goal[r]) { arrival[r] = k + 1; }
        }
    }
    for (int r = 0; r < n; r++) {
        assert_int_equal(pos[r], map.goal[r]);
        assert_int_equal(mapf.plan_final[r], map.goal[r]);
        assert_int_equal(arrival[r], mapf.plan_arrival[r]);
        assert_true(arrival[r] >= mapf.shortest[r]);
        sum += arrival[r];
        if (arrival[r] > last) { last = arrival[r]; }
    }
    assert_int_equal(sum, mapf.optimal_sum);
    assert_int_equal(last, mapf.plan_len);
    assert_int_equal(mapf.makespan_status, SIM_MAPF_OPTIMAL);
    assert_true(mapf.plan_len >= mapf.optimal_makespan);
}

/* ---- N = 2 against sim_joint ------------------------------------------------------ */

static void against_joint(const char *what)
{
    char why[300];
    assert_int_equal(sim_joint_solve(&world, 0, &joint, why, sizeof why), 0);
    solve(NULL);
    if (!joint.exists) {
        assert_int_equal(mapf.sum_status, SIM_MAPF_NONE);
        assert_int_equal(mapf.makespan_status, SIM_MAPF_NONE);
        assert_int_equal(mapf.optimal_sum, -1);
        return;
    }
    if (mapf.optimal_sum != joint.optimal_sum || mapf.optimal_makespan != joint.optimal_makespan ||
        mapf.plan_len != joint.plan_len) {
        fail_msg("%s: mapf sum %d makespan %d plan %d, sim_joint %d %d %d", what, mapf.optimal_sum,
                 mapf.optimal_makespan, mapf.plan_len, joint.optimal_sum, joint.optimal_makespan, joint.plan_len);
    }
    assert_int_equal(mapf.shortest[0], joint.shortest[0]);
    assert_int_equal(mapf.shortest[1], joint.shortest[1]);
    check_plan();
}

static void test_two_robots_shipped_maps(void **state)
{
    static const char *maps[] = {"maps/5x5.map", "maps/9x9.map", "maps/15x15.map", "maps/23x23.map",
                                 "maps/31x31.map", "maps/63x63.map", "maps/5x5_mistime_open.map",
                                 "maps/5x5_mistime_wall.map", "maps/coord_bay.map", "maps/coord_cross.map",
                                 "maps/coord_doorway.map", "maps/coord_gap.map", "maps/examples/doorway.map",
                                 "tests/maps/joint_bay.map", "tests/maps/joint_doorway.map",
                                 "tests/maps/joint_headon.map", "tests/maps/joint_open.map",
                                 "tests/maps/joint_wait.map", "tests/maps/wall5x5.map"};
    for (size_t k = 0; k < sizeof maps / sizeof maps[0]; k++) {
        sim_map_error_t err;
        if (sim_map_load(repo_path(maps[k]), &map, &err) != SIM_MAP_OK) { fail_msg("%s: %s", maps[k], err.message); }
        assert_int_equal(map.num_robots, 2);
        init_world();
        against_joint(maps[k]);
    }
}

/* A random map into `map`: width x height in the given ranges, a wall one
 * cell in wall_one_in, n robots with 2n distinct free cells for the starts
 * and goals. 0 when too few cells are free (the caller draws again). */
static int random_map(rng_t *rng, int n, int wlo, int whi, int hlo, int hhi, uint32_t wall_one_in)
{
    memset(&map, 0, sizeof map);
    map.width = wlo + (int)rng_below(rng, (uint32_t)(whi - wlo + 1));
    map.height = hlo + (int)rng_below(rng, (uint32_t)(hhi - hlo + 1));
    map.num_robots = n;
    const int cells = map.width * map.height;
    int free_cells[SIM_MAP_MAX_CELLS], nf = 0;
    for (int c = 0; c < cells; c++) {
        map.wall[c] = rng_below(rng, wall_one_in) == 0;
        if (!map.wall[c]) { free_cells[nf++] = c; }
    }
    if (nf < 2 * n) { return 0; }
    for (int k = 0; k < 2 * n; k++) {
        int j = k + (int)rng_below(rng, (uint32_t)(nf - k));
        int t = free_cells[k];
        free_cells[k] = free_cells[j];
        free_cells[j] = t;
    }
    for (int r = 0; r < n; r++) {
        map.start[r] = (uint16_t)free_cells[2 * r];
        map.goal[r] = (uint16_t)free_cells[2 * r + 1];
    }
    snprintf(map.name, sizeof map.name, "random");
    return 1;
}

static void test_two_robots_random_maps(void **state)
{
    rng_t rng;
    rng_seed(&rng, 17002);
    int made = 0, none = 0;
    while (made < 300) {
        if (!random_map(&rng, 2, 2, 7, 2, 6, 4)) { continue; }
        init_world();
        char what[64];
        snprintf(what, sizeof what, "random two-robot map %d", made);
        against_joint(what);
        none += !joint.exists;
        made++;
    }
    assert_true(none > 0 && none < made); /* both kinds were seen */
}

/* ---- N = 3, 4 against the brute force ----------------------------------------------- */

typedef struct {
    int32_t sum, coll, len, makespan; /* -1: no plan */
} brute_t;

/* Joint state index s = sum pos[k] * C^(N-1-k). */
static uint32_t index_of(const uint16_t *pos, int n, int cells)
{
    uint32_t s = 0;
    for (int r = 0; r < n; r++) { s = s * (uint32_t)cells + pos[r]; }
    return s;
}

static void pos_of(uint32_t s, int n, int cells, uint16_t *pos)
{
    for (int r = n - 1; r >= 0; r--) {
        pos[r] = (uint16_t)(s % (uint32_t)cells);
        s /= (uint32_t)cells;
    }
}

static int all_home(const uint16_t *pos, int n)
{
    for (int r = 0; r < n; r++) {
        if (pos[r] != map.goal[r]) { return 0; }
    }
    return 1;
}

/* Every successor of joint state s: all 4^away joint actions through the
 * world, the distinct outcomes kept (cached: both searches ask again), with
 * COLL_BIT set when every joint action to it has a collision. */
#define COLL_BIT 0x80000000u
typedef struct {
    int32_t *first;  /* [s]: offset into next, -1 not yet asked */
    uint8_t *count;  /* [s]: distinct successors */
    uint32_t *next;
    size_t n, cap;
} succ_cache_t;

static int successors(succ_cache_t *sc, uint32_t s, int n, int cells, const uint32_t **next, int *away_out)
{
    uint16_t pos[APQ_MAX_ROBOTS] = {0};
    pos_of(s, n, cells, pos);
    int away[APQ_MAX_ROBOTS], na = 0;
    for (int r = 0; r < n; r++) {
        if (pos[r] != map.goal[r]) { away[na++] = r; }
    }
    *away_out = na;
    if (sc->first[s] < 0) {
        uint32_t got[256];
        int count = 0;
        for (int code = 0; code < 1 << (2 * na); code++) {
            uint8_t act[APQ_MAX_ROBOTS] = {4, 4, 4, 4}, ok[APQ_MAX_ROBOTS] = {1, 1, 1, 1};
            for (int i = 0; i < na; i++) { act[away[i]] = (uint8_t)((code >> (2 * i)) & 3); }
            sim_step_result_t res;
            sim_world_outcome(&world, pos, act, ok, &res);
            const uint32_t t = index_of(res.next, n, cells) | (res.collided ? COLL_BIT : 0);
            int seen = 0;
            for (int i = 0; i < count && !seen; i++) {
                if ((got[i] & ~COLL_BIT) == (t & ~COLL_BIT)) {
                    seen = 1;
                    got[i] &= t | ~COLL_BIT; /* without a collision when either is */
                }
            }
            if (!seen) { got[count++] = t; }
        }
        if (sc->n + (size_t)count > sc->cap) {
            sc->cap = 2 * (sc->n + (size_t)count);
            sc->next = realloc(sc->next, sizeof *sc->next * sc->cap);
            assert_non_null(sc->next);
        }
        sc->first[s] = (int32_t)sc->n;
        sc->count[s] = (uint8_t)count;
        memcpy(sc->next + sc->n, got, sizeof got[0] * (size_t)count);
        sc->n += (size_t)count;
    }
    *next = sc->next + sc->first[s];
    return sc->count[s];
}

/* Dijkstra on the cost sum * 2^40 + collision steps * 2^20 + steps (a
 * binary heap of (cost, state)), then a BFS for the makespan. */
static brute_t brute_force(void)
{
    const int n = map.num_robots, cells = sim_map_cells(&map);
    uint32_t total = 1;
    for (int r = 0; r < n; r++) { total *= (uint32_t)cells; }
    int64_t *cost = malloc(sizeof *cost * total);
    uint8_t *done = calloc(total, 1);
    int32_t *depth = malloc(sizeof *depth * total);
    size_t hcap = 1024, hn = 0;
    uint64_t *heap = malloc(sizeof *heap * 2 * hcap); /* pairs (cost, state) */
    uint32_t *queue = malloc(sizeof *queue * total);
    succ_cache_t sc = {malloc(sizeof(int32_t) * total), malloc(total), NULL, 0, 0};
    assert_non_null(cost); assert_non_null(done); assert_non_null(depth); assert_non_null(heap); assert_non_null(queue);
    assert_non_null(sc.first); assert_non_null(sc.count);
    for (uint32_t s = 0; s < total; s++) { cost[s] = -1; depth[s] = -1; sc.first[s] = -1; }
    const int64_t B = (int64_t)1 << 20, B2 = B * B;
    uint16_t start[APQ_MAX_ROBOTS] = {0};
    for (int r = 0; r < n; r++) { start[r] = map.start[r]; }
    const uint32_t s0 = index_of(start, n, cells);
    brute_t out = {-1, -1, -1, -1};
    cost[s0] = 0;
    heap[0] = 0;
    heap[1] = s0;
    hn = 1;
    const uint32_t *next;
    while (hn > 0) {
        uint64_t c = heap[0], s = heap[1];
        hn--;
        { /* sift the last pair down from the top */
            uint64_t lc = heap[2 * hn], ls = heap[2 * hn + 1];
            size_t i = 0;
            for (;;) {
                size_t ch = 2 * i + 1;
                if (ch >= hn) { break; }
                if (ch + 1 < hn && heap[2 * (ch + 1)] < heap[2 * ch]) { ch++; }
                if (heap[2 * ch] >= lc) { break; }
                heap[2 * i] = heap[2 * ch];
                heap[2 * i + 1] = heap[2 * ch + 1];
                i = ch;
            }
            heap[2 * i] = lc;
            heap[2 * i + 1] = ls;
        }
        if (done[s]) { continue; }
        done[s] = 1;
        uint16_t pos[APQ_MAX_ROBOTS] = {0};
        pos_of((uint32_t)s, n, cells, pos);
        if (all_home(pos, n)) {
            out.sum = (int32_t)(c / (uint64_t)B2);
            out.coll = (int32_t)(c / (uint64_t)B % (uint64_t)B);
            out.len = (int32_t)(c % (uint64_t)B);
            break;
        }
        int away;
        int k = successors(&sc, (uint32_t)s, n, cells, &next, &away);
        for (int i = 0; i < k; i++) {
            const uint32_t t = next[i] & ~COLL_BIT;
            const int64_t nc = (int64_t)c + away * B2 + ((next[i] & COLL_BIT) ? B : 0) + 1;
            if (done[t] || (cost[t] >= 0 && cost[t] <= nc)) { continue; }
            cost[t] = nc;
            if (hn == hcap) {
                hcap *= 2;
                heap = realloc(heap, sizeof *heap * 2 * hcap);
                assert_non_null(heap);
            }
            size_t j = hn++;
            while (j > 0 && heap[2 * ((j - 1) / 2)] > (uint64_t)nc) {
                heap[2 * j] = heap[2 * ((j - 1) / 2)];
                heap[2 * j + 1] = heap[2 * ((j - 1) / 2) + 1];
                j = (j - 1) / 2;
            }
            heap[2 * j] = (uint64_t)nc;
            heap[2 * j + 1] = t;
        }
    }
    /* makespan: BFS by depth */
    size_t head = 0, tail = 0;
    depth[s0] = 0;
    queue[tail++] = s0;
    while (head < tail && out.makespan < 0) {
        const uint32_t s = queue[head++];
        uint16_t pos[APQ_MAX_ROBOTS] = {0};
        pos_of(s, n, cells, pos);
        if (all_home(pos, n)) {
            out.makespan = depth[s];
            break;
        }
        int away;
        int k = successors(&sc, s, n, cells, &next, &away);
        for (int i = 0; i < k; i++) {
            const uint32_t t = next[i] & ~COLL_BIT;
            if (depth[t] < 0) {
                depth[t] = depth[s] + 1;
                queue[tail++] = t;
            }
        }
    }
    free(cost); free(done); free(depth); free(heap); free(queue);
    free(sc.first); free(sc.count); free(sc.next);
    return out;
}

static void against_brute(int n, int count, int wlo, int whi, int hlo, int hhi, uint64_t seed)
{
    rng_t rng;
    rng_seed(&rng, seed);
    int made = 0, none = 0, collide = 0, delayed = 0, need_sum = 0, need_mk = 0;
    while (made < count) {
        if (!random_map(&rng, n, wlo, whi, hlo, hhi, 5)) { continue; }
        init_world();
        solve(NULL);
        brute_t b = brute_force();
        if (b.sum < 0) {
            if (mapf.sum_status != SIM_MAPF_NONE || mapf.makespan_status != SIM_MAPF_NONE) {
                fail_msg("N=%d map %d (%dx%d): brute force finds no plan, mapf says %s/%s", n, made, map.width,
                         map.height, sim_mapf_status_name(mapf.sum_status), sim_mapf_status_name(mapf.makespan_status));
            }
            assert_int_equal(b.makespan, -1);
            none++;
        } else {
            if (mapf.sum_status != SIM_MAPF_OPTIMAL || mapf.optimal_sum != b.sum || mapf.plan_len != b.len ||
                mapf.plan_collisions != b.coll || mapf.optimal_makespan != b.makespan) {
                fail_msg("N=%d map %d (%dx%d): mapf %s sum %d plan %d collisions %d makespan %d; brute force %d %d "
                         "%d %d", n, made, map.width, map.height, sim_mapf_status_name(mapf.sum_status),
                         mapf.optimal_sum, mapf.plan_len, mapf.plan_collisions, mapf.optimal_makespan, b.sum, b.len,
                         b.coll, b.makespan);
            }
            check_plan();
            collide += mapf.plan_collisions > 0;
            /* without collisions as waits: never better, and counted when worse */
            char why[300];
            const int32_t with_sum = mapf.optimal_sum, with_mk = mapf.optimal_makespan;
            assert_int_equal(sim_mapf_solve(&world, SIM_MAPF_BOTH | SIM_MAPF_NO_COLLIDE, NULL, &mapf, why, sizeof why), 0);
            if (mapf.sum_status == SIM_MAPF_OPTIMAL) {
                assert_true(mapf.optimal_sum >= with_sum);
                assert_true(mapf.optimal_makespan >= with_mk);
                assert_int_equal(mapf.plan_collisions, 0);
                need_sum += mapf.optimal_sum > with_sum;
                need_mk += mapf.optimal_makespan > with_mk;
            } else {
                assert_int_equal(mapf.sum_status, SIM_MAPF_NONE);
                need_sum++;
                need_mk++;
            }
            int32_t solo = 0;
            for (int r = 0; r < n; r++) { solo += mapf.shortest[r]; }
            delayed += b.sum > solo;
        }
        made++;
    }
    print_message("N=%d: %d random maps, %d without a plan, %d where the robots delay each other; collisions as "
                  "waits: in %d of the stored plans (fewest first), needed for the minimum sum in %d, for the "
                  "minimum makespan in %d\n", n, made, none, delayed, collide, need_sum, need_mk);
    assert_true(none > 0 && delayed > 0); /* the checks saw both kinds, and interaction */
}

/* APQ_MAPF_BRUTE_SCALE=k runs k times as many maps (a longer check by hand;
 * the default keeps the test near 5 s). */
static int scale(void)
{
    const char *e = getenv("APQ_MAPF_BRUTE_SCALE");
    int k = e ? atoi(e) : 1;
    return k > 0 ? k : 1;
}

static void test_three_robots_brute_force(void **state) { against_brute(3, 300 * scale(), 2, 5, 2, 5, 17003); }

static void test_four_robots_brute_force(void **state) { against_brute(4, 40 * scale(), 3, 4, 2, 4, 17004); }

/* ---- hand-worked ----------------------------------------------------------------- */

/* A map from rows: '.', '#', starts A-D and goals a-d (parsed here, so that
 * the test does not depend on the map parser's N-robot letters). */
static void make_map(const char *const *rows, int height)
{
    memset(&map, 0, sizeof map);
    map.width = (int)strlen(rows[0]);
    map.height = height;
    for (int y = 0; y < height; y++) {
        for (int x = 0; x < map.width; x++) {
            const char c = rows[y][x];
            const int cell = y * map.width + x;
            map.wall[cell] = c == '#';
            if (c >= 'A' && c <= 'D') {
                map.start[c - 'A'] = (uint16_t)cell;
                if (c - 'A' + 1 > map.num_robots) { map.num_robots = c - 'A' + 1; }
            }
            if (c >= 'a' && c <= 'd') { map.goal[c - 'a'] = (uint16_t)cell; }
        }
    }
    snprintf(map.name, sizeof map.name, "hand");
    init_world();
}

static void test_hand_worked(void **state)
{
    /* Four robots in four rows, each 3 moves east along its own row:
     *   A . . a
     *   B . . b
     *   C . . c
     *   D . . d
     * Moving side by side in parallel rows never touches (footprint 0.4,
     * one cell apart), so the solo paths are compatible: sum 4 x 3 = 12,
     * makespan 3, no collision. */
    static const char *const rows4[] = {"A..a", "B..b", "C..c", "D..d"};
    make_map(rows4, 4);
    solve(NULL);
    assert_int_equal(mapf.optimal_sum, 12);
    assert_int_equal(mapf.optimal_makespan, 3);
    assert_int_equal(mapf.plan_collisions, 0);
    check_plan();

    /* test_joint's corridor with one bay, two robots (worked out there):
     *   # # # . # # #
     *   b A . . . B a
     * sum 13 (6 + 7: one robot yields into the bay), makespan 7. */
    static const char *const bay[] = {"###.###", "bA...Ba"};
    make_map(bay, 2);
    solve(NULL);
    assert_int_equal(mapf.optimal_sum, 13);
    assert_int_equal(mapf.optimal_makespan, 7);
    check_plan();

    /* One row, A . b . a B . C . c: robots 0 and 1 must pass each other in
     * a corridor one cell wide, which only a swap (a collision) could do;
     * robot 2 alone could arrive in 2. Proven: no plan for all three. */
    static const char *const blocked[] = {"A.b.aB.C.c"};
    make_map(blocked, 1);
    solve(NULL);
    assert_int_equal(mapf.sum_status, SIM_MAPF_NONE);
    assert_int_equal(mapf.makespan_status, SIM_MAPF_NONE);
    assert_int_equal(mapf.optimal_sum, -1);
    assert_int_equal(mapf.optimal_makespan, -1);
    assert_string_equal(mapf.sum_stats.limit, "");
    assert_int_equal(mapf.shortest[2], 2);
}

/* A map where the minimum makespan needs a collision as a wait (found among
 * the random four-robot maps; the numbers are the brute force's, checked
 * here again):
 *   D B .      A (0,1) -> a (0,2)   B (1,0) -> b (1,2)
 *   A c .      C (2,3) -> c (1,1)   D (0,0) -> d (0,3)
 *   a b #
 *   d . C
 * D's shortest way, down column 0, runs through A's start and A's goal, so
 * A must get out of its way first. The minimum sum (15) has a plan without
 * a collision; the minimum makespan is 4 with collisions allowed as waits
 * and 5 without (SIM_MAPF_NO_COLLIDE). */
static void test_collision_needed(void **state)
{
    static const char *const rows[] = {"DB.", "Ac.", "ab#", "d.C"};
    make_map(rows, 4);
    solve(NULL);
    check_plan();
    assert_int_equal(mapf.optimal_sum, 15);
    assert_int_equal(mapf.optimal_makespan, 4);
    assert_int_equal(mapf.plan_collisions, 0);
    const brute_t b = brute_force();
    assert_int_equal(b.sum, 15);
    assert_int_equal(b.makespan, 4);
    char why[300];
    assert_int_equal(sim_mapf_solve(&world, SIM_MAPF_BOTH | SIM_MAPF_NO_COLLIDE, NULL, &mapf, why, sizeof why), 0);
    assert_int_equal(mapf.sum_status, SIM_MAPF_OPTIMAL);
    assert_int_equal(mapf.optimal_sum, 15);
    assert_int_equal(mapf.optimal_makespan, 5);
}

/* ---- limits ------------------------------------------------------------------------- */

static void test_limits_say_unknown(void **state)
{
    /* four robots crossing an open 8x8 grid corner to corner */
    static const char *const rows[] = {"A......b", "........", "..C..d..", "........",
                                       "........", "..D..c..", "........", "B......a"};
    make_map(rows, 8);
    solve(NULL);
    assert_int_equal(mapf.sum_status, SIM_MAPF_OPTIMAL);
    const int32_t sum = mapf.optimal_sum;
    const uint32_t stored = mapf.sum_stats.stored;
    assert_true(stored > 10);
    check_plan();

    sim_mapf_limits_t lim;
    sim_mapf_default_limits(&lim);
    lim.max_states = 10; /* fewer joint states than the search stores */
    solve(&lim);
    assert_int_equal(mapf.sum_status, SIM_MAPF_UNKNOWN);
    assert_int_equal(mapf.makespan_status, SIM_MAPF_UNKNOWN);
    assert_int_equal(mapf.optimal_sum, -1);
    assert_int_equal(mapf.optimal_makespan, -1);
    assert_int_equal(mapf.plan_len, -1);
    assert_non_null(strstr(mapf.sum_stats.limit, "joint states"));
    assert_true(mapf.sum_stats.stored <= 10);

    sim_mapf_default_limits(&lim);
    lim.max_bytes = 4096; /* below the first buffers */
    solve(&lim);
    assert_int_equal(mapf.sum_status, SIM_MAPF_UNKNOWN);
    assert_int_equal(mapf.optimal_sum, -1);
    assert_non_null(strstr(mapf.sum_stats.limit, "memory"));

    /* exactly enough: the same optimum */
    sim_mapf_default_limits(&lim);
    lim.max_states = stored;
    solve(&lim);
    assert_int_equal(mapf.sum_status, SIM_MAPF_OPTIMAL);
    assert_int_equal(mapf.optimal_sum, sum);

    /* a map without a plan whose reachable states exceed the limit: unknown, not none */
    static const char *const stuck[] = {"A.b.aB#.....", "#######.....", "C....c#....d", "......#D...."};
    make_map(stuck, 4);
    sim_mapf_default_limits(&lim);
    lim.max_states = 50;
    solve(&lim);
    assert_int_equal(mapf.sum_status, SIM_MAPF_UNKNOWN);
    assert_int_equal(mapf.makespan_status, SIM_MAPF_UNKNOWN);
}

/* sim_joint_solve hands 3 and 4 robots to the N-robot search: the same
 * optimum and plan, known; a proven "none" is known too; a verdict of N
 * arrivals against it. */
static void test_sim_joint_uses_it(void **state)
{
    static const char *const rows[] = {"A......b", "........", "..C..d..", "........",
                                       "........", "..D..c..", "........", "B......a"};
    make_map(rows, 8);
    char why[300];
    solve(NULL);
    assert_int_equal(sim_joint_solve(&world, 0, &joint, why, sizeof why), 0);
    assert_int_equal(joint.num_robots, 4);
    assert_int_equal(joint.known, 1);
    assert_int_equal(joint.exists, 1);
    assert_int_equal(sim_joint_plan_exists(&joint, why, sizeof why), 1);
    assert_int_equal(joint.optimal_sum, mapf.optimal_sum);
    assert_int_equal(joint.optimal_makespan, mapf.optimal_makespan);
    assert_int_equal(joint.plan_len, mapf.plan_len);
    assert_int_equal(joint.eval_cap, 4 * mapf.optimal_makespan);
    for (int k = 0; k < joint.plan_len; k++) {
        for (int r = 0; r < 4; r++) {
            assert_int_equal(joint.plan[k].pos[r], mapf.plan[k].pos[r]);
            assert_int_equal(joint.plan[k].act[r], mapf.plan[k].act[r]);
        }
    }
    assert_int_equal(sim_joint_is_optimal(&joint, mapf.plan_arrival, 0), mapf.plan_collisions == 0);
    int32_t late[APQ_MAX_ROBOTS];
    memcpy(late, mapf.plan_arrival, sizeof late);
    late[3]++;
    assert_int_equal(sim_joint_is_optimal(&joint, late, 0), 0);

    static const char *const blocked[] = {"A.b.aB.C.c"};
    make_map(blocked, 1);
    assert_int_equal(sim_joint_solve(&world, 0, &joint, why, sizeof why), 0);
    assert_int_equal(joint.known, 1);
    assert_int_equal(joint.exists, 0);
    assert_int_equal(sim_joint_plan_exists(&joint, why, sizeof why), 0);
}

static void test_bad_robot_count(void **state)
{
    static const char *const rows[] = {"A.Ba", "..b."};
    make_map(rows, 2);
    world.map.num_robots = 1; /* a world sim_world_init would refuse */
    char why[300] = "";
    assert_int_equal(sim_mapf_solve(&world, SIM_MAPF_BOTH, NULL, &mapf, why, sizeof why), -1);
    assert_non_null(strstr(why, "2 to 4"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_two_robots_shipped_maps),
        cmocka_unit_test(test_two_robots_random_maps),
        cmocka_unit_test(test_three_robots_brute_force),
        cmocka_unit_test(test_four_robots_brute_force),
        cmocka_unit_test(test_hand_worked),
        cmocka_unit_test(test_collision_needed),
        cmocka_unit_test(test_limits_say_unknown),
        cmocka_unit_test(test_sim_joint_uses_it),
        cmocka_unit_test(test_bad_robot_count),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
