/* heur.c - single-agent value iteration (Gauss-Seidel sweeps). */
#include "heur.h"

#include <math.h>
#include <string.h>

int heur_solve(const sim_world_t *w, int robot, double gamma, heur_solution_t *out)
{
    const sim_map_t *m = &w->map;
    const int cells = sim_map_cells(m);
    const double p = w->success_q16 / 65536.0;
    const double r = w->reward_step_q16 / 65536.0;
    const int goal = m->goal[robot];
    memset(out, 0, sizeof *out);
    for (int it = 1; it <= 1000000; it++) {
        double change = 0;
        for (int c = 0; c < cells; c++) {
            if (m->wall[c] || c == goal) { continue; }
            double best = -INFINITY;
            for (int a = 0; a < 4; a++) {
                int n = sim_world_single_next(w, c, a);
                double q = r + gamma * (p * out->u[n] + (1 - p) * out->u[c]);
                out->q[c][a] = q;
                if (q > best) { best = q; }
            }
            change = fmax(change, fabs(best - out->u[c]));
            out->u[c] = best;
        }
        out->iterations = it;
        out->residual = change;
        if (change < 1e-13) { return 0; }
    }
    return -1;
}
