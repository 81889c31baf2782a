/* sim_collide.h - collision decisions, made by libccd.
 *
 * Each robot is a square footprint of side `footprint` (< 1 cell) that moves
 * in a straight line at constant speed from its cell centre to the target
 * centre during a step. Two robots collide when their footprints touch at
 * any time of the step: in the frame of robot B, robot A sweeps its square
 * along the relative displacement, and libccd's GJK tests that swept volume
 * (a convex hull of two squares) against B's square. Walls and the border
 * are unit boxes. The 2D shapes are extruded to a slab of thickness 1, since
 * libccd works in 3D and flat shapes give degenerate directions.
 *
 * Every outcome depends only on the relative start offset and the two moves,
 * so sim_collide_init asks libccd once for each of the 5x5 offsets x 5x5
 * move pairs (and each move against each of the 3x3 neighbouring boxes) and
 * keeps the answers; a step is then a table look-up. tests/test_collide.c
 * checks the cached answers against direct libccd calls. */
#ifndef SIM_COLLIDE_H
#define SIM_COLLIDE_H

#include <stdint.h>

/* Moves: 0..3 are N, S, W, E like the actions; SIM_MOVE_STAY stays put. */
#define SIM_MOVE_STAY 4
#define SIM_NUM_MOVES 5

typedef struct {
    double footprint;
    /* robots[dx + 2][dy + 2][move_a][move_b]: A starts at B + (dx, dy). */
    uint8_t robots[5][5][SIM_NUM_MOVES][SIM_NUM_MOVES];
    /* box[move][oy + 1][ox + 1]: the swept footprint touches the unit box
     * of the cell at offset (ox, oy) from the start cell. */
    uint8_t box[SIM_NUM_MOVES][3][3];
} sim_collide_t;

/* footprint in (0, 1); returns 0, or -1 for a footprint out of range. */
int sim_collide_init(sim_collide_t *col, double footprint);

/* Move displacement in cells, x to the east, y to the south. */
void sim_move_delta(int move, int *dx, int *dy);

/* Direct libccd queries (slow; the tables above cache them). */
int sim_ccd_robots_touch(double footprint, const double a0[2], const double a1[2],
                         const double b0[2], const double b1[2]);
int sim_ccd_box_touch(double footprint, const double p0[2], const double p1[2], const double box_centre[2]);

/* Cached look-up: robots at cells (ax, ay) and (bx, by) making moves ma, mb. */
static inline int sim_collide_robots(const sim_collide_t *col, int ax, int ay, int ma, int bx, int by, int mb)
{
    int dx = ax - bx, dy = ay - by;
    if (dx < -2 || dx > 2 || dy < -2 || dy > 2) { return 0; } /* too far to touch in one step */
    return col->robots[dx + 2][dy + 2][ma][mb];
}

#endif
