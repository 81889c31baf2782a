/* test_collide.c - collision decisions: the cached libccd tables against
 * direct libccd calls and against closed-form geometry, and the physical
 * cases through sim_world_outcome.
 *
 * Geometry: robots are axis-aligned squares of side f moving in straight
 * lines at constant speed, so two robots touch during a step iff at some
 * t in [0, 1] their centres are within L-inf distance f. With integer start
 * offsets and unit moves the closest L-inf distance is a multiple of 0.5,
 * so footprints 0.4 and 0.7 are never borderline. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>
#include <string.h>
#include <cmocka.h>

#include "apq_types.h"
#include "proc_params.h"
#include "sim_collide.h"
#include "sim_world.h"

static sim_collide_t col;
static sim_map_t map;
static sim_world_t world;

/* 7x7, no walls but one at (5,5); goals in the top corners, far from the
 * cells the tests use. */
static const char *MAP_TEXT =
    "a.....b\n"
    ".......\n"
    ".......\n"
    ".......\n"
    ".......\n"
    ".....#.\n"
    "A.....B\n";
#define W 7
#define CELL(x, y) ((uint16_t)((y) * W + (x)))

static void world_for(double footprint)
{
    sim_map_error_t err;
    assert_int_equal(sim_map_parse(MAP_TEXT, strlen(MAP_TEXT), "collide.map", &map, &err), SIM_MAP_OK);
    sim_world_params_t p;
    proc_params_world_defaults(&p);
    p.footprint = footprint;
    char why[200];
    assert_int_equal(sim_world_init(&world, &map, &p, why, sizeof why), 0);
}

/* t-interval where |c0 + t * d| <= r, intersected with [lo, hi]. */
static int clip(double c0, double d, double r, double *lo, double *hi)
{
    if (d == 0) { return fabs(c0) <= r; }
    double t1 = (-r - c0) / d, t2 = (r - c0) / d;
    if (t1 > t2) { double t = t1; t1 = t2; t2 = t; }
    if (t1 > *lo) { *lo = t1; }
    if (t2 < *hi) { *hi = t2; }
    return *lo <= *hi;
}

/* Closed form: do squares of half sides ha, hb, A from a0 to a1 and B from
 * b0 to b1, overlap at some t in [0, 1]? */
static int geometric_touch(double ha, const double a0[2], const double a1[2], double hb, const double b0[2],
                           const double b1[2])
{
    double lo = 0, hi = 1;
    double r = ha + hb;
    double c0x = a0[0] - b0[0], c0y = a0[1] - b0[1];
    double dx = (a1[0] - a0[0]) - (b1[0] - b0[0]), dy = (a1[1] - a0[1]) - (b1[1] - b0[1]);
    return clip(c0x, dx, r, &lo, &hi) && clip(c0y, dy, r, &lo, &hi);
}

static void check_tables(double f)
{
    assert_int_equal(sim_collide_init(&col, f), 0);
    assert_true(col.footprint == f);
    int touching = 0;
    for (int ox = -2; ox <= 2; ox++) {
        for (int oy = -2; oy <= 2; oy++) {
            for (int ma = 0; ma < SIM_NUM_MOVES; ma++) {
                for (int mb = 0; mb < SIM_NUM_MOVES; mb++) {
                    int ax, ay, bx, by;
                    sim_move_delta(ma, &ax, &ay);
                    sim_move_delta(mb, &bx, &by);
                    double a0[2] = {ox, oy}, a1[2] = {ox + ax, oy + ay};
                    double b0[2] = {0, 0}, b1[2] = {bx, by};
                    int cached = col.robots[ox + 2][oy + 2][ma][mb];
                    int direct = sim_ccd_robots_touch(f, a0, a1, b0, b1);
                    int geo = geometric_touch(f / 2, a0, a1, f / 2, b0, b1);
                    if (cached != direct || cached != geo) {
                        print_error("f %.2f offset (%d,%d) moves %d %d: cached %d, libccd %d, geometry %d\n", f, ox,
                                    oy, ma, mb, cached, direct, geo);
                        fail();
                    }
                    /* the same pair seen from the other robot */
                    assert_int_equal(cached, col.robots[-ox + 2][-oy + 2][mb][ma]);
                    /* the look-up helper agrees, for any absolute position */
                    assert_int_equal(sim_collide_robots(&col, 10 + ox, 20 + oy, ma, 10, 20, mb), cached);
                    touching += cached;
                }
            }
        }
    }
    /* the same cell always touches */
    for (int ma = 0; ma < SIM_NUM_MOVES; ma++) {
        for (int mb = 0; mb < SIM_NUM_MOVES; mb++) { assert_int_equal(col.robots[2][2][ma][mb], 1); }
    }
    assert_true(touching > 25);
    for (int m = 0; m < SIM_NUM_MOVES; m++) {
        int mx, my;
        sim_move_delta(m, &mx, &my);
        for (int oy = -1; oy <= 1; oy++) {
            for (int ox = -1; ox <= 1; ox++) {
                double p0[2] = {0, 0}, p1[2] = {mx, my}, c[2] = {ox, oy};
                int cached = col.box[m][oy + 1][ox + 1];
                if (ox == 0 && oy == 0) {
                    assert_int_equal(cached, 0); /* the robot's own cell */
                    continue;
                }
                int direct = sim_ccd_box_touch(f, p0, p1, c);
                int geo = geometric_touch(f / 2, p0, p1, 0.5, c, c);
                if (cached != direct || cached != geo) {
                    print_error("f %.2f move %d box (%d,%d): cached %d, libccd %d, geometry %d\n", f, m, ox, oy,
                                cached, direct, geo);
                    fail();
                }
                /* for f < 1 a move touches exactly the box it moves into */
                assert_int_equal(cached, m != SIM_MOVE_STAY && ox == mx && oy == my);
            }
        }
    }
}

static void test_tables_f04(void **state) { check_tables(0.4); }
static void test_tables_f07(void **state) { check_tables(0.7); }
static void test_tables_other_footprints(void **state)
{
    check_tables(0.1);
    check_tables(0.45);
    check_tables(0.55);
    check_tables(0.95);
}

static void test_init_rejects_footprint(void **state)
{
    assert_int_equal(sim_collide_init(&col, 0.0), -1);
    assert_int_equal(sim_collide_init(&col, 1.0), -1);
    assert_int_equal(sim_collide_init(&col, -0.5), -1);
    assert_int_equal(sim_collide_init(&col, 1.5), -1);
    assert_int_equal(sim_collide_init(&col, NAN), -1);
    assert_int_equal(sim_collide_init(&col, 0.4), 0);
    /* too far to touch in one step */
    assert_int_equal(sim_collide_robots(&col, 0, 0, 3, 3, 0, 2), 0);
    assert_int_equal(sim_collide_robots(&col, 0, 0, 1, 0, 3, 0), 0);
    /* two apart, moving into the same cell */
    assert_int_equal(sim_collide_robots(&col, 0, 0, 3, 2, 0, 2), 1);
}

static void test_move_delta(void **state)
{
    int dx, dy;
    sim_move_delta(APQ_ACTION_N, &dx, &dy); assert_true(dx == 0 && dy == -1);
    sim_move_delta(APQ_ACTION_S, &dx, &dy); assert_true(dx == 0 && dy == 1);
    sim_move_delta(APQ_ACTION_W, &dx, &dy); assert_true(dx == -1 && dy == 0);
    sim_move_delta(APQ_ACTION_E, &dx, &dy); assert_true(dx == 1 && dy == 0);
    sim_move_delta(SIM_MOVE_STAY, &dx, &dy); assert_true(dx == 0 && dy == 0);
}

/* ---- physical cases through the world -------------------------------------------- */

static sim_step_result_t outcome(uint16_t pa, uint8_t aa, uint16_t pb, uint8_t ab, uint8_t sa, uint8_t sb)
{
    uint16_t pos[APQ_NUM_ROBOTS] = {pa, pb};
    uint8_t act[APQ_NUM_ROBOTS] = {aa, ab};
    uint8_t succ[APQ_NUM_ROBOTS] = {sa, sb};
    sim_step_result_t r;
    memset(&r, 0xAB, sizeof r);
    sim_world_outcome(&world, pos, act, succ, &r);
    return r;
}

static void expect_collision(uint16_t pa, uint8_t aa, uint16_t pb, uint8_t ab, uint8_t sa, uint8_t sb)
{
    sim_step_result_t r = outcome(pa, aa, pb, ab, sa, sb);
    if (!r.collided) {
        print_error("f %.2f: robots at %d (%d) and %d (%d) should collide\n", world.params.footprint, pa, aa, pb, ab);
        fail();
    }
    assert_int_equal(r.next[0], pa);
    assert_int_equal(r.next[1], pb);
    assert_int_equal(r.reward[0], -6554); /* -0.1 * 65536 = -6553.6 -> -6554 */
    assert_int_equal(r.reward[1], -6554);
}

static sim_step_result_t expect_no_collision(uint16_t pa, uint8_t aa, uint16_t pb, uint8_t ab)
{
    sim_step_result_t r = outcome(pa, aa, pb, ab, 1, 1);
    if (r.collided) {
        print_error("f %.2f: robots at %d (%d) and %d (%d) should not collide\n", world.params.footprint, pa, aa, pb,
                    ab);
        fail();
    }
    assert_int_equal(r.reward[0], -2621);
    assert_int_equal(r.reward[1], -2621);
    return r;
}

static const double FOOTPRINTS[2] = {0.4, 0.7};

static void test_same_target_cell_collides(void **state)
{
    for (int k = 0; k < 2; k++) {
        world_for(FOOTPRINTS[k]);
        expect_collision(CELL(2, 3), APQ_ACTION_E, CELL(4, 3), APQ_ACTION_W, 1, 1);
        expect_collision(CELL(3, 2), APQ_ACTION_S, CELL(3, 4), APQ_ACTION_N, 1, 1);
        /* from diagonal neighbours into the same cell */
        expect_collision(CELL(2, 3), APQ_ACTION_E, CELL(3, 2), APQ_ACTION_S, 1, 1);
        expect_collision(CELL(2, 3), APQ_ACTION_N, CELL(3, 2), APQ_ACTION_W, 1, 1);
    }
}

static void test_swap_collides(void **state)
{
    for (int k = 0; k < 2; k++) {
        world_for(FOOTPRINTS[k]);
        expect_collision(CELL(2, 3), APQ_ACTION_E, CELL(3, 3), APQ_ACTION_W, 1, 1);
        expect_collision(CELL(3, 3), APQ_ACTION_W, CELL(2, 3), APQ_ACTION_E, 1, 1);
        expect_collision(CELL(3, 2), APQ_ACTION_S, CELL(3, 3), APQ_ACTION_N, 1, 1);
    }
}

static void test_following_does_not_collide(void **state)
{
    for (int k = 0; k < 2; k++) {
        world_for(FOOTPRINTS[k]);
        /* A behind B, both east: B to (4,3), A into the cell B leaves */
        sim_step_result_t r = expect_no_collision(CELL(2, 3), APQ_ACTION_E, CELL(3, 3), APQ_ACTION_E);
        assert_int_equal(r.next[0], CELL(3, 3));
        assert_int_equal(r.next[1], CELL(4, 3));
        /* B behind A, both north */
        r = expect_no_collision(CELL(3, 2), APQ_ACTION_N, CELL(3, 3), APQ_ACTION_N);
        assert_int_equal(r.next[0], CELL(3, 1));
        assert_int_equal(r.next[1], CELL(3, 2));
        /* side by side, same direction */
        r = expect_no_collision(CELL(2, 3), APQ_ACTION_N, CELL(3, 3), APQ_ACTION_N);
        assert_int_equal(r.next[0], CELL(2, 2));
        assert_int_equal(r.next[1], CELL(3, 2));
        /* moving apart */
        expect_no_collision(CELL(2, 3), APQ_ACTION_W, CELL(3, 3), APQ_ACTION_E);
        /* neighbours, one staying (APQ_ACTION_NONE), the other moving away */
        r = expect_no_collision(CELL(2, 3), APQ_ACTION_NONE, CELL(3, 3), APQ_ACTION_E);
        assert_int_equal(r.next[0], CELL(2, 3));
        assert_int_equal(r.next[1], CELL(4, 3));
    }
}

static void test_moving_into_a_robot_that_did_not_move(void **state)
{
    for (int k = 0; k < 2; k++) {
        world_for(FOOTPRINTS[k]);
        /* B's move failed: A runs into it */
        expect_collision(CELL(2, 3), APQ_ACTION_E, CELL(3, 3), APQ_ACTION_E, 1, 0);
        sim_step_result_t r = outcome(CELL(2, 3), APQ_ACTION_E, CELL(3, 3), APQ_ACTION_E, 1, 0);
        assert_int_equal(r.failed[1], 1);
        assert_int_equal(r.failed[0], 0);
        /* A's move failed: B (behind, moving west into A) runs into it */
        expect_collision(CELL(2, 3), APQ_ACTION_W, CELL(3, 3), APQ_ACTION_W, 0, 1);
        /* both failed: nobody moves, no collision */
        r = outcome(CELL(2, 3), APQ_ACTION_E, CELL(3, 3), APQ_ACTION_E, 0, 0);
        assert_int_equal(r.collided, 0);
        assert_int_equal(r.next[0], CELL(2, 3));
        assert_int_equal(r.next[1], CELL(3, 3));
        assert_int_equal(r.reward[0], -2621);
        assert_true(r.failed[0] && r.failed[1]);
        /* B bumps into the east border: it stays, and A runs into it */
        expect_collision(CELL(5, 3), APQ_ACTION_E, CELL(6, 3), APQ_ACTION_E, 1, 1);
        /* B at its goal (6,0) stays whatever it does: A runs into it */
        expect_collision(CELL(5, 0), APQ_ACTION_E, CELL(6, 0), APQ_ACTION_W, 1, 1);
        /* B just stays (no action) */
        expect_collision(CELL(3, 4), APQ_ACTION_N, CELL(3, 3), APQ_ACTION_NONE, 1, 1);
    }
}

static void test_perpendicular_corner_cutting(void **state)
{
    /* A (2,3) east into (3,3) while B leaves (3,3) to the north: the
     * relative centre goes from (-1, 0) to (0, 1); at mid-step it is at
     * (-0.5, 0.5), L-inf distance 0.5: footprint 0.7 touches, 0.4 does not. */
    world_for(0.7);
    expect_collision(CELL(2, 3), APQ_ACTION_E, CELL(3, 3), APQ_ACTION_N, 1, 1);
    expect_collision(CELL(3, 4), APQ_ACTION_N, CELL(3, 3), APQ_ACTION_W, 1, 1);
    expect_collision(CELL(3, 2), APQ_ACTION_S, CELL(3, 3), APQ_ACTION_E, 1, 1);
    /* robot 1 cutting the corner into the cell robot 0 leaves */
    expect_collision(CELL(3, 3), APQ_ACTION_S, CELL(2, 3), APQ_ACTION_E, 1, 1);
    /* straight-line following is still fine at 0.7 */
    expect_no_collision(CELL(3, 3), APQ_ACTION_W, CELL(4, 3), APQ_ACTION_W);
}

static void test_perpendicular_corner_cutting_small(void **state)
{
    world_for(0.4);
    sim_step_result_t r = expect_no_collision(CELL(2, 3), APQ_ACTION_E, CELL(3, 3), APQ_ACTION_N);
    assert_int_equal(r.next[0], CELL(3, 3));
    assert_int_equal(r.next[1], CELL(3, 2));
    r = expect_no_collision(CELL(3, 4), APQ_ACTION_N, CELL(3, 3), APQ_ACTION_W);
    assert_int_equal(r.next[0], CELL(3, 3));
    assert_int_equal(r.next[1], CELL(2, 3));
    expect_no_collision(CELL(3, 2), APQ_ACTION_S, CELL(3, 3), APQ_ACTION_E);
    expect_no_collision(CELL(3, 3), APQ_ACTION_S, CELL(2, 3), APQ_ACTION_E);
}

static void test_wall_and_border_bumps(void **state)
{
    for (int k = 0; k < 2; k++) {
        world_for(FOOTPRINTS[k]);
        /* A at (4,5) east into the wall at (5,5) */
        sim_step_result_t r = outcome(CELL(4, 5), APQ_ACTION_E, CELL(1, 1), APQ_ACTION_N, 1, 1);
        assert_int_equal(r.bumped[0], 1);
        assert_int_equal(r.bumped[1], 0);
        assert_int_equal(r.collided, 0);
        assert_int_equal(r.next[0], CELL(4, 5));
        assert_int_equal(r.next[1], CELL(1, 0));
        assert_int_equal(r.reward[0], -2621);
        assert_int_equal(r.reward[1], -2621);
        /* the border on every side */
        r = outcome(CELL(0, 3), APQ_ACTION_W, CELL(3, 0), APQ_ACTION_N, 1, 1);
        assert_true(r.bumped[0] && r.bumped[1] && !r.collided);
        assert_int_equal(r.next[0], CELL(0, 3));
        assert_int_equal(r.next[1], CELL(3, 0));
        r = outcome(CELL(6, 3), APQ_ACTION_E, CELL(3, 6), APQ_ACTION_S, 1, 1);
        assert_true(r.bumped[0] && r.bumped[1] && !r.collided);
        assert_int_equal(r.reward[0], -2621);
        /* moving along the wall is fine: (4,4) east to (5,4), the wall (5,5) is diagonal to the start */
        r = outcome(CELL(4, 4), APQ_ACTION_E, CELL(1, 1), APQ_ACTION_N, 1, 1);
        assert_int_equal(r.bumped[0], 0);
        assert_int_equal(r.next[0], CELL(5, 4));
        /* a failed move is not a bump */
        r = outcome(CELL(4, 5), APQ_ACTION_E, CELL(1, 1), APQ_ACTION_N, 0, 1);
        assert_int_equal(r.bumped[0], 0);
        assert_int_equal(r.failed[0], 1);
        /* the single-agent model agrees */
        assert_int_equal(sim_world_single_next(&world, CELL(4, 5), APQ_ACTION_E), CELL(4, 5));
        assert_int_equal(sim_world_single_next(&world, CELL(0, 3), APQ_ACTION_W), CELL(0, 3));
        assert_int_equal(sim_world_single_next(&world, CELL(4, 4), APQ_ACTION_E), CELL(5, 4));
        assert_int_equal(sim_world_single_next(&world, CELL(5, 4), APQ_ACTION_S), CELL(5, 4));
        assert_int_equal(sim_world_single_next(&world, CELL(4, 4), APQ_ACTION_NONE), CELL(4, 4));
    }
}

static void test_diagonal_neighbours(void **state)
{
    for (int k = 0; k < 2; k++) {
        world_for(FOOTPRINTS[k]);
        /* A (2,3), B (3,2) diagonal; parallel moves keep L-inf distance 1 */
        static const uint8_t dirs[4] = {APQ_ACTION_N, APQ_ACTION_S, APQ_ACTION_W, APQ_ACTION_E};
        for (int d = 0; d < 4; d++) {
            sim_step_result_t r = expect_no_collision(CELL(2, 3), dirs[d], CELL(3, 2), dirs[d]);
            int dx, dy;
            sim_move_delta(dirs[d], &dx, &dy);
            assert_int_equal(r.next[0], CELL(2 + dx, 3 + dy));
            assert_int_equal(r.next[1], CELL(3 + dx, 2 + dy));
        }
        /* crossing the diagonal into each other's row/column: the relative
         * centre passes (-1, 0) or (0, 1), L-inf 1, no touch */
        expect_no_collision(CELL(2, 3), APQ_ACTION_N, CELL(3, 2), APQ_ACTION_S);
        expect_no_collision(CELL(2, 3), APQ_ACTION_E, CELL(3, 2), APQ_ACTION_W);
        /* one diagonal neighbour stays */
        expect_no_collision(CELL(2, 3), APQ_ACTION_NONE, CELL(3, 2), APQ_ACTION_E);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_tables_f04),
        cmocka_unit_test(test_tables_f07),
        cmocka_unit_test(test_tables_other_footprints),
        cmocka_unit_test(test_init_rejects_footprint),
        cmocka_unit_test(test_move_delta),
        cmocka_unit_test(test_same_target_cell_collides),
        cmocka_unit_test(test_swap_collides),
        cmocka_unit_test(test_following_does_not_collide),
        cmocka_unit_test(test_moving_into_a_robot_that_did_not_move),
        cmocka_unit_test(test_perpendicular_corner_cutting),
        cmocka_unit_test(test_perpendicular_corner_cutting_small),
        cmocka_unit_test(test_wall_and_border_bumps),
        cmocka_unit_test(test_diagonal_neighbours),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
