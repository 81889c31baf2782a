/* sim_collide.c - libccd support functions for swept squares and boxes. */
#include "sim_collide.h"

#include <ccd/ccd.h>
#include <ccd/vec3.h>

#define SLAB_HALF 0.5

/* A square of half side `half` swept from c0 to c1 (c0 == c1: a box). */
typedef struct {
    double c0[2], c1[2];
    double half;
} swept_square_t;

static double sgn(double v) { return v > 0 ? 1.0 : (v < 0 ? -1.0 : 0.0); }

static void swept_support(const void *obj, const ccd_vec3_t *dir, ccd_vec3_t *out)
{
    const swept_square_t *s = obj;
    double dx = ccdVec3X(dir), dy = ccdVec3Y(dir), dz = ccdVec3Z(dir);
    const double *c = (s->c0[0] * dx + s->c0[1] * dy >= s->c1[0] * dx + s->c1[1] * dy) ? s->c0 : s->c1;
    ccdVec3Set(out, c[0] + sgn(dx) * s->half, c[1] + sgn(dy) * s->half, sgn(dz) * SLAB_HALF);
}

static int ccd_touch(const swept_square_t *a, const swept_square_t *b)
{
    ccd_t ccd;
    CCD_INIT(&ccd);
    ccd.support1 = swept_support;
    ccd.support2 = swept_support;
    ccd.max_iterations = 200;
    return ccdGJKIntersect(a, b, &ccd) ? 1 : 0;
}

int sim_ccd_robots_touch(double footprint, const double a0[2], const double a1[2],
                         const double b0[2], const double b1[2])
{
    /* Relative motion of A in B's frame: B is a static square at the origin. */
    swept_square_t a = {{a0[0] - b0[0], a0[1] - b0[1]}, {a1[0] - b1[0], a1[1] - b1[1]}, footprint / 2};
    swept_square_t b = {{0, 0}, {0, 0}, footprint / 2};
    return ccd_touch(&a, &b);
}

int sim_ccd_box_touch(double footprint, const double p0[2], const double p1[2], const double box_centre[2])
{
    swept_square_t a = {{p0[0], p0[1]}, {p1[0], p1[1]}, footprint / 2};
    swept_square_t box = {{box_centre[0], box_centre[1]}, {box_centre[0], box_centre[1]}, 0.5};
    return ccd_touch(&a, &box);
}

void sim_move_delta(int move, int *dx, int *dy)
{
    static const int d[SIM_NUM_MOVES][2] = {{0, -1}, {0, 1}, {-1, 0}, {1, 0}, {0, 0}};
    *dx = d[move][0];
    *dy = d[move][1];
}

int sim_collide_init(sim_collide_t *col, double footprint)
{
    if (!(footprint > 0.0 && footprint < 1.0)) { return -1; }
    col->footprint = footprint;
    for (int ox = -2; ox <= 2; ox++) {
        for (int oy = -2; oy <= 2; oy++) {
            for (int ma = 0; ma < SIM_NUM_MOVES; ma++) {
                for (int mb = 0; mb < SIM_NUM_MOVES; mb++) {
                    int ax, ay, bx, by;
                    sim_move_delta(ma, &ax, &ay);
                    sim_move_delta(mb, &bx, &by);
                    double a0[2] = {ox, oy}, a1[2] = {ox + ax, oy + ay};
                    double b0[2] = {0, 0}, b1[2] = {bx, by};
                    col->robots[ox + 2][oy + 2][ma][mb] =
                        (ox == 0 && oy == 0) ? 1 : (uint8_t)sim_ccd_robots_touch(footprint, a0, a1, b0, b1);
                }
            }
        }
    }
    for (int m = 0; m < SIM_NUM_MOVES; m++) {
        int mx, my;
        sim_move_delta(m, &mx, &my);
        for (int oy = -1; oy <= 1; oy++) {
            for (int ox = -1; ox <= 1; ox++) {
                double p0[2] = {0, 0}, p1[2] = {mx, my}, c[2] = {ox, oy};
                col->box[m][oy + 1][ox + 1] =
                    (ox == 0 && oy == 0) ? 0 : (uint8_t)sim_ccd_box_touch(footprint, p0, p1, c);
            }
        }
    }
    return 0;
}
