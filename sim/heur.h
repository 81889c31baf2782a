/* heur.h - the single-agent solution of equation 7, computed at build time.
 *
 * Value iteration on one robot alone on the map, with the world's own
 * single-agent model (sim_world_single_next: the move succeeds with the
 * world's success probability, else the robot stays; walls block) and the
 * world's rewards as they go over the wire (Q16.16-rounded), so the ROM is
 * the exact solution of the model the robot will meet, less the other robot:
 *   Q(c, a) = r + gamma * (p * U(next(c, a)) + (1 - p) * U(c)),
 *   U(c) = max_a Q(c, a),  U(goal) = Q(goal, .) = 0.
 * Host-side tool code: doubles are fine here; the robot sees only the
 * rounded Q16.16 table. */
#ifndef HEUR_H
#define HEUR_H

#include "sim_world.h"

typedef struct {
    double q[SIM_MAP_MAX_CELLS][4];
    double u[SIM_MAP_MAX_CELLS];
    int iterations;
    double residual;      /* max |U_k+1 - U_k| at the last sweep */
} heur_solution_t;

/* Solve for `robot`; gamma in (0, 1]. Returns 0, or -1 if it did not converge. */
int heur_solve(const sim_world_t *w, int robot, double gamma, heur_solution_t *out);

#endif
