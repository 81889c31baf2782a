/* sim_joint.c - joint optimum (BFS over joint states) and equilibrium check.
 *
 * Every transition is asked of sim_world_outcome with both moves
 * succeeding: walls, the border, collisions and "at its goal, stays" are the
 * world's decisions, never re-derived here. */
#include "sim_joint.h"

#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sim_mapf.h"
#include "sim_world.h"

/* One step of the two robots of a two-robot world, every move succeeding. */
static void step(const sim_world_t *w, int p0, int p1, int a0, int a1, uint16_t next[2], uint8_t *collided)
{
    static const uint8_t all_succeed[APQ_MAX_ROBOTS] = {1, 1};
    const uint16_t pos[APQ_MAX_ROBOTS] = {(uint16_t)p0, (uint16_t)p1};
    const uint8_t act[APQ_MAX_ROBOTS] = {(uint8_t)a0, (uint8_t)a1};
    sim_step_result_t res;
    sim_world_outcome(w, pos, act, all_succeed, &res);
    next[0] = res.next[0];
    next[1] = res.next[1];
    if (collided) { *collided = res.collided; }
}

/* R[c]: steps robot q = 1 - r needs from cell c to its goal while robot r
 * is parked at its goal (-1: never), by a BFS backwards from q's goal over
 * the reversed transitions (a CSR edge list). 0, or -1 without memory. */
static int parked_table(const sim_world_t *w, int r, int no_collide, int32_t *R)
{
    const sim_map_t *m = &w->map;
    const int cells = sim_map_cells(m), q = 1 - r, gr = m->goal[r], gq = m->goal[q];
    int32_t *first = calloc((size_t)cells + 1, sizeof *first); /* edges into t: src[first[t] .. first[t + 1]) */
    int32_t *fill = calloc((size_t)cells + 1, sizeof *fill);
    int32_t *src = malloc(sizeof *src * 4 * (size_t)cells);
    int32_t *dst = malloc(sizeof *dst * 4 * (size_t)cells);
    int32_t *queue = malloc(sizeof *queue * (size_t)cells);
    int ok = first && fill && src && dst && queue;
    if (ok) {
        for (int c = 0; c < cells; c++) {
            for (int a = 0; a < 4; a++) {
                dst[c * 4 + a] = -1;
                if (m->wall[c] || c == gr || c == gq) { continue; }
                uint16_t nx[2];
                uint8_t col;
                if (r == 0) { step(w, gr, c, SIM_JOINT_AT_GOAL, a, nx, &col); }
                else { step(w, c, gr, a, SIM_JOINT_AT_GOAL, nx, &col); }
                if (nx[q] != c && !(no_collide && col)) {
                    dst[c * 4 + a] = nx[q];
                    first[nx[q] + 1]++;
                }
            }
        }
        for (int t = 0; t < cells; t++) { first[t + 1] += first[t]; }
        for (int e = 0; e < 4 * cells; e++) {
            if (dst[e] >= 0) { src[first[dst[e]] + fill[dst[e]]++] = e / 4; }
        }
        for (int c = 0; c < cells; c++) { R[c] = -1; }
        int head = 0, tail = 0;
        R[gq] = 0;
        queue[tail++] = gq;
        while (head < tail) {
            int t = queue[head++];
            for (int e = first[t]; e < first[t + 1]; e++) {
                if (R[src[e]] < 0) {
                    R[src[e]] = R[t] + 1;
                    queue[tail++] = src[e];
                }
            }
        }
    }
    free(first); free(fill); free(src); free(dst); free(queue);
    return ok ? 0 : -1;
}

/* The fields every solve sets first: counts, shortest paths, nothing known yet. */
static void solve_begin(const sim_world_t *w, sim_joint_t *out)
{
    const sim_map_t *m = &w->map;
    memset(out, 0, offsetof(sim_joint_t, plan));
    out->states_expanded = out->depth_reached = 0; /* after the plan: not cleared with the rest */
    out->num_robots = m->num_robots;
    out->optimal_sum = out->optimal_makespan = -1;
    for (int r = 0; r < m->num_robots; r++) {
        out->plan_arrival[r] = -1;
        out->shortest[r] = sim_map_shortest(m, r);
    }
}

int sim_joint_solve(const sim_world_t *w, int flags, sim_joint_t *out, char *why, int why_size)
{
    if (w->map.num_robots == 2) { return sim_joint_solve_pair(w, flags, out, why, why_size); }
    return sim_joint_solve_many(w, flags, out, why, why_size);
}

int sim_joint_solve_many(const sim_world_t *w, int flags, sim_joint_t *out, char *why, int why_size)
{
    _Static_assert(SIM_JOINT_PLAN_MAX == SIM_MAPF_PLAN_MAX && SIM_JOINT_AT_GOAL == SIM_MAPF_AT_GOAL,
                   "the N-robot search's plan is copied as it is");
    solve_begin(w, out);
    /* The N-agent search (sim_mapf.h) under its default limits: known when
     * both objectives are proven (or no plan is), otherwise not known, with
     * the limit it hit. SIM_JOINT_FULL has no meaning there. */
    sim_mapf_t *mf = malloc(sizeof *mf);
    if (!mf) {
        snprintf(why, (size_t)why_size, "no memory for the joint search of %s", w->map.name);
        return -1;
    }
    const int objectives = SIM_MAPF_BOTH | ((flags & SIM_JOINT_NO_COLLIDE) ? SIM_MAPF_NO_COLLIDE : 0);
    if (sim_mapf_solve(w, objectives, NULL, mf, why, why_size) != 0) {
        free(mf);
        return -1;
    }
    const int n = w->map.num_robots;
    out->states_expanded = (uint32_t)(mf->sum_stats.expanded > UINT32_MAX ? UINT32_MAX : mf->sum_stats.expanded);
    if (mf->sum_status == SIM_MAPF_NONE) {
        out->known = 1; /* proven: every reachable joint state searched */
    } else if (mf->sum_status == SIM_MAPF_OPTIMAL && mf->makespan_status == SIM_MAPF_OPTIMAL) {
        out->known = 1;
        out->exists = 1;
        out->optimal_sum = mf->optimal_sum;
        out->optimal_makespan = mf->optimal_makespan;
        out->plan_len = mf->plan_len;
        out->plan_truncated = mf->plan_truncated;
        out->depth_reached = (uint32_t)mf->plan_len;
        for (int r = 0; r < n; r++) {
            out->plan_arrival[r] = mf->plan_arrival[r];
            out->plan_final[r] = mf->plan_final[r];
        }
        const int32_t shown = mf->plan_len < SIM_JOINT_PLAN_MAX ? mf->plan_len : SIM_JOINT_PLAN_MAX;
        for (int32_t k = 0; k < shown; k++) {
            for (int r = 0; r < n; r++) {
                out->plan[k].pos[r] = mf->plan[k].pos[r];
                out->plan[k].act[r] = mf->plan[k].act[r];
            }
        }
    } else {
        const sim_mapf_stats_t *st = mf->sum_status != SIM_MAPF_OPTIMAL ? &mf->sum_stats : &mf->makespan_stats;
        snprintf(out->unknown_why, sizeof out->unknown_why, "the joint search of %d robots hit a limit (%s)", n,
                 st->limit);
    }
    out->eval_cap = sim_joint_eval_cap(out);
    free(mf);
    return 0;
}

int sim_joint_solve_pair(const sim_world_t *w, int flags, sim_joint_t *out, char *why, int why_size)
{
    const sim_map_t *m = &w->map;
    const uint32_t cells = (uint32_t)sim_map_cells(m);
    const size_t n = (size_t)cells * cells;
    const int g0 = m->goal[0], g1 = m->goal[1];
    if (m->num_robots != 2) {
        snprintf(why, (size_t)why_size, "the pair search is for two robots; map %s has %d", m->name, m->num_robots);
        return -1;
    }
    solve_begin(w, out);
    out->known = 1;

    uint32_t *parent = calloc(n, sizeof *parent); /* parent state + 1; 0: not reached (calloc: untouched pages stay free) */
    uint8_t *pact = malloc(n);
    uint32_t *queue = malloc(n * sizeof *queue);
    int32_t *R = malloc(sizeof(int32_t) * 2 * cells);
    const int nc = (flags & SIM_JOINT_NO_COLLIDE) != 0;
    /* R[c]: robot 0 parked, robot 1's remaining steps; R[cells + c]: robot 1 parked, robot 0's */
    if (!parent || !pact || !queue || !R || parked_table(w, 0, nc, R) != 0 || parked_table(w, 1, nc, R + cells) != 0) {
        free(parent); free(pact); free(queue); free(R);
        snprintf(why, (size_t)why_size, "no memory for the joint search of %s (%zu joint cell pairs)", m->name, n);
        return -1;
    }

    const uint32_t start = m->start[0] * cells + m->start[1];
    parent[start] = start + 1;
    size_t head = 0, tail = 0;
    queue[tail++] = start;
    /* best plan: minimum sum, then minimum makespan; its exit transition */
    int32_t best_sum = -1, best_sum_mk = -1, best_mk = -1;
    uint32_t exit_state = 0;
    int exit_a0 = 0, exit_a1 = 0, exit_depth = 0;
    uint16_t exit_next[2] = {0, 0};
    int32_t depth = 0;
    while (head < tail) {
        /* Exits taken from depth d have first arrival t1 = d + 1, makespan
         * >= t1 and sum >= 2 t1. Once t1 > best makespan, neither can be
         * matched: 2 t1 > 2 x best makespan >= the sum of that plan >= best
         * sum (so not even a tie in sum, which would have a smaller makespan). */
        const int32_t t1 = depth + 1;
        if (!(flags & SIM_JOINT_FULL) && best_mk >= 0 && t1 > best_mk) { break; }
        const size_t layer_end = tail;
        for (; head < layer_end; head++) {
            const uint32_t s = queue[head];
            const int p0 = (int)(s / cells), p1 = (int)(s % cells);
            out->states_expanded++;
            for (int a0 = 0; a0 < 4; a0++) {
                for (int a1 = 0; a1 < 4; a1++) {
                    uint16_t nx[2];
                    uint8_t col;
                    step(w, p0, p1, a0, a1, nx, &col);
                    if (nc && col) { continue; }
                    const int in0 = nx[0] == g0, in1 = nx[1] == g1;
                    if (!in0 && !in1) {
                        const uint32_t ns = nx[0] * cells + nx[1];
                        if (!parent[ns]) {
                            parent[ns] = s + 1;
                            pact[ns] = (uint8_t)(a0 * 4 + a1);
                            queue[tail++] = ns;
                        }
                        continue;
                    }
                    int32_t rest = in0 && in1 ? 0 : in0 ? R[nx[1]] : R[cells + nx[0]];
                    if (rest < 0) { continue; }
                    const int32_t sum = 2 * t1 + rest, mk = t1 + rest;
                    if (best_mk < 0 || mk < best_mk) { best_mk = mk; }
                    if (best_sum < 0 || sum < best_sum || (sum == best_sum && mk < best_sum_mk)) {
                        best_sum = sum;
                        best_sum_mk = mk;
                        exit_state = s;
                        exit_a0 = a0;
                        exit_a1 = a1;
                        exit_depth = depth;
                        exit_next[0] = nx[0];
                        exit_next[1] = nx[1];
                    }
                }
            }
        }
        out->depth_reached = (uint32_t)depth;
        depth++;
    }
    out->optimal_sum = best_sum;
    out->optimal_makespan = best_mk;
    out->exists = best_sum >= 0;

    if (out->exists) {
        /* the plan: back from the exit state to the start, then the exit
         * step, then the late robot alone down its parked table */
        const int32_t len = best_sum_mk;
        out->plan_len = len;
        out->plan_truncated = len > SIM_JOINT_PLAN_MAX;
        uint32_t s = exit_state;
        for (int32_t k = exit_depth; k >= 0; k--) {
            if (k < SIM_JOINT_PLAN_MAX) {
                out->plan[k].pos[0] = (uint16_t)(s / cells);
                out->plan[k].pos[1] = (uint16_t)(s % cells);
            }
            if (k == exit_depth) {
                if (k < SIM_JOINT_PLAN_MAX) {
                    out->plan[k].act[0] = (uint8_t)exit_a0;
                    out->plan[k].act[1] = (uint8_t)exit_a1;
                }
            }
            if (k > 0 && k - 1 < SIM_JOINT_PLAN_MAX) {
                out->plan[k - 1].act[0] = (uint8_t)(pact[s] / 4);
                out->plan[k - 1].act[1] = (uint8_t)(pact[s] % 4);
            }
            s = parent[s] - 1;
        }
        const int t1 = exit_depth + 1;
        const int in0 = exit_next[0] == g0, in1 = exit_next[1] == g1;
        out->plan_arrival[0] = out->plan_arrival[1] = t1;
        uint16_t pos[2] = {exit_next[0], exit_next[1]};
        if (!(in0 && in1)) {
            const int parked = in0 ? 0 : 1, q = 1 - parked;
            const int32_t *Rq = R + (size_t)parked * cells;
            int k = t1;
            while (pos[q] != m->goal[q]) {
                int a = 0;
                uint16_t nx[2] = {pos[0], pos[1]};
                for (; a < 4; a++) {
                    if (q == 1) { step(w, pos[0], pos[1], SIM_JOINT_AT_GOAL, a, nx, NULL); }
                    else { step(w, pos[0], pos[1], a, SIM_JOINT_AT_GOAL, nx, NULL); }
                    if (Rq[nx[q]] == Rq[pos[q]] - 1) { break; }
                }
                if (a == 4) { break; } /* cannot happen: R is a BFS distance */
                if (k < SIM_JOINT_PLAN_MAX) {
                    out->plan[k].pos[0] = pos[0];
                    out->plan[k].pos[1] = pos[1];
                    out->plan[k].act[parked] = SIM_JOINT_AT_GOAL;
                    out->plan[k].act[q] = (uint8_t)a;
                }
                pos[0] = nx[0];
                pos[1] = nx[1];
                k++;
            }
            out->plan_arrival[q] = k;
        }
        out->plan_final[0] = pos[0];
        out->plan_final[1] = pos[1];
    }
    out->eval_cap = sim_joint_eval_cap(out);
    free(parent); free(pact); free(queue); free(R);
    return 0;
}

int sim_joint_plan_exists(const sim_joint_t *j, char *why, int why_size)
{
    if (!j->known) {
        snprintf(why, (size_t)why_size, "%s", j->unknown_why);
        return -1;
    }
    if (j->exists) { return 1; }
    for (int r = 0; r < j->num_robots; r++) {
        if (j->shortest[r] < 0) {
            snprintf(why, (size_t)why_size, "no joint plan: robot %d's goal cannot be reached from its start", r);
            return 0;
        }
    }
    if (j->num_robots == 2) {
        snprintf(why, (size_t)why_size,
                 "no joint plan: each goal can be reached alone, but the two robots can never both reach "
                 "their goals (they cannot pass each other, or one's goal blocks the other's way)");
    } else {
        snprintf(why, (size_t)why_size,
                 "no joint plan: each goal can be reached alone, but the %d robots can never all reach "
                 "their goals (they cannot pass each other, or one's goal blocks another's way)", j->num_robots);
    }
    return 0;
}

int sim_joint_solve_required(const char *prog, const char *map_path, const sim_world_t *w, sim_joint_t *out)
{
    char why[300];
    if (sim_joint_solve(w, 0, out, why, sizeof why) != 0) {
        fprintf(stderr, "%s: %s\n", prog, why);
        return -1;
    }
    if (sim_joint_plan_exists(out, why, sizeof why) != 0) { return 0; } /* exists, or not known */
    fprintf(stderr,
            "%s: %s: %s; refused: an evaluation could never be solved on this map "
            "(build/bin/apq_joint --map %s explains the joint search)\n",
            prog, map_path, why, map_path);
    return -1;
}

int32_t sim_joint_eval_cap(const sim_joint_t *j)
{
    if (j->known && j->exists) { return 4 * (j->optimal_makespan > 0 ? j->optimal_makespan : 1); }
    int32_t s = 0;
    for (int r = 0; r < j->num_robots; r++) { s = j->shortest[r] > s ? j->shortest[r] : s; }
    return 4 * (s > 0 ? s : 1);
}

int sim_joint_is_optimal(const sim_joint_t *j, const int32_t *arrival, int32_t collisions)
{
    if (collisions != 0 || (j->known && !j->exists)) { return 0; }
    int32_t sum = 0;
    int at_shortest = 1;
    for (int r = 0; r < j->num_robots; r++) {
        if (arrival[r] < 0) { return 0; }
        sum += arrival[r];
        at_shortest = at_shortest && arrival[r] == j->shortest[r];
    }
    return j->known ? sum == j->optimal_sum : at_shortest;
}

int sim_joint_nash_supported(const sim_world_t *w, char *why, int why_size)
{
    if (w->map.num_robots == 2) { return 1; }
    snprintf(why, (size_t)why_size, "the equilibrium check of the evaluation game is for two robots; map %s has %d",
             w->map.name, w->map.num_robots);
    return 0;
}

/* ---- equilibrium ----------------------------------------------------------- */

#define MEMO_GEN_MAX 0x1fffu /* 13 bits of a memo entry; the low 3 hold answer + 1 (1..5) */

typedef struct {
    sim_joint_policy_fn fn;
    void *ctx;
    sim_joint_nash_ws_t *ws;
    uint32_t cells;
    const sim_map_t *map;
} policy_cache_t;

static int ask(policy_cache_t *pc, int r, int p0, int p1)
{
    if ((r == 0 ? p0 : p1) == pc->map->goal[r]) { return SIM_JOINT_AT_GOAL; } /* stays whatever it says */
    sim_joint_nash_ws_t *ws = pc->ws;
    size_t k = ((size_t)p0 * pc->cells + (size_t)p1) * 2 + (size_t)r;
    if ((ws->memo[k] >> 3) != ws->memo_gen) {
        uint8_t a = pc->fn(pc->ctx, r, (uint16_t)p0, (uint16_t)p1);
        ws->memo[k] = (uint16_t)((unsigned)ws->memo_gen << 3 | (unsigned)((a > 3 ? SIM_JOINT_AT_GOAL : a) + 1));
    }
    return (ws->memo[k] & 7) - 1;
}

/* A new search: every `seen` entry of an older one is stale. */
static void next_search(sim_joint_nash_ws_t *ws)
{
    if (ws->seen_gen == UINT16_MAX) {
        memset(ws->seen, 0, ws->n * sizeof *ws->seen);
        ws->seen_gen = 0;
    }
    ws->seen_gen++;
}

/* Earliest arrival of robot r within cap, the other robot following its policy. */
static int32_t best_response(const sim_world_t *w, policy_cache_t *pc, int r, int32_t cap)
{
    const sim_map_t *m = &w->map;
    sim_joint_nash_ws_t *ws = pc->ws;
    uint16_t *seen = ws->seen, gen;
    uint32_t *queue = ws->queue;
    const uint32_t cells = pc->cells;
    const int q = 1 - r;
    const uint32_t start = m->start[0] * cells + m->start[1];
    next_search(ws);
    gen = ws->seen_gen;
    size_t head = 0, tail = 0;
    seen[start] = gen;
    queue[tail++] = start;
    for (int32_t depth = 0; depth < cap && head < tail; depth++) {
        const size_t layer_end = tail;
        for (; head < layer_end; head++) {
            const uint32_t s = queue[head];
            const int p[2] = {(int)(s / cells), (int)(s % cells)};
            const int other = ask(pc, q, p[0], p[1]);
            for (int a = 0; a < 4; a++) {
                uint16_t nx[2];
                if (r == 0) { step(w, p[0], p[1], a, other, nx, NULL); }
                else { step(w, p[0], p[1], other, a, nx, NULL); }
                if (nx[r] == m->goal[r]) { return depth + 1; }
                const uint32_t ns = nx[0] * cells + nx[1];
                if (seen[ns] != gen) {
                    seen[ns] = gen;
                    queue[tail++] = ns;
                }
            }
        }
    }
    return -1;
}

void sim_joint_nash_ws_init(sim_joint_nash_ws_t *ws)
{
    memset(ws, 0, sizeof *ws);
}

void sim_joint_nash_ws_free(sim_joint_nash_ws_t *ws)
{
    free(ws->memo); free(ws->seen); free(ws->queue);
    sim_joint_nash_ws_init(ws);
}

/* Buffers for n joint cell pairs (kept when they already fit); 0 or -1. */
static int ws_reserve(sim_joint_nash_ws_t *ws, size_t n)
{
    if (ws->memo && ws->n >= n) { return 0; }
    sim_joint_nash_ws_free(ws);
    ws->memo = calloc(n * 2, sizeof *ws->memo);
    ws->seen = calloc(n, sizeof *ws->seen);
    ws->queue = malloc(n * sizeof *ws->queue);
    if (!ws->memo || !ws->seen || !ws->queue) {
        sim_joint_nash_ws_free(ws);
        return -1;
    }
    ws->n = n;
    return 0;
}

int sim_joint_nash_ws(const sim_world_t *w, const sim_joint_t *j, sim_joint_nash_ws_t *ws, sim_joint_policy_fn policy,
                      void *ctx, int32_t cap, sim_joint_nash_t *out)
{
    const sim_map_t *m = &w->map;
    const uint32_t cells = (uint32_t)sim_map_cells(m);
    memset(out, 0, sizeof *out);
    for (int r = 0; r < APQ_MAX_ROBOTS; r++) { out->arrival[r] = out->best_response[r] = -1; }
    if (m->num_robots != 2) { return -2; }
    if (ws_reserve(ws, (size_t)cells * cells) != 0) { return -1; }
    /* a new call: the policies may have changed since the last one */
    if (ws->memo_gen == MEMO_GEN_MAX) {
        memset(ws->memo, 0, ws->n * 2 * sizeof *ws->memo);
        ws->memo_gen = 0;
    }
    ws->memo_gen++;
    policy_cache_t pc = {policy, ctx, ws, cells, m};
    /* the pair's own evaluation trajectory */
    int p[2] = {m->start[0], m->start[1]};
    out->arrival[0] = out->arrival[1] = -1;
    int32_t t = 0;
    for (; t < cap && !(p[0] == m->goal[0] && p[1] == m->goal[1]); t++) {
        uint16_t nx[2];
        uint8_t collided;
        step(w, p[0], p[1], ask(&pc, 0, p[0], p[1]), ask(&pc, 1, p[0], p[1]), nx, &collided);
        out->collisions += collided;
        for (int r = 0; r < 2; r++) {
            if (out->arrival[r] < 0 && nx[r] == m->goal[r]) { out->arrival[r] = t + 1; }
            p[r] = nx[r];
        }
    }
    out->steps = t;
    for (int r = 0; r < 2; r++) {
        /* No robot arrives before its single-agent shortest path (the other
         * can only hold it up), so a pair's arrival in that many steps is
         * already the best response. Otherwise the pair's own trajectory is
         * one of the searched paths: a search to depth arrival[r] finds the
         * same earliest arrival as one to the cap. */
        const int32_t own = out->arrival[r];
        if (own >= 0 && own == j->shortest[r]) { out->best_response[r] = own; }
        else { out->best_response[r] = best_response(w, &pc, r, own >= 0 ? own : cap); }
    }
    out->nash = out->arrival[0] == out->best_response[0] && out->arrival[1] == out->best_response[1];
    out->optimal = (uint8_t)sim_joint_is_optimal(j, out->arrival, out->collisions);
    return 0;
}

int sim_joint_nash(const sim_world_t *w, const sim_joint_t *j, sim_joint_policy_fn policy, void *ctx, int32_t cap,
                   sim_joint_nash_t *out)
{
    sim_joint_nash_ws_t ws;
    sim_joint_nash_ws_init(&ws);
    int rc = sim_joint_nash_ws(w, j, &ws, policy, ctx, cap, out);
    sim_joint_nash_ws_free(&ws);
    return rc;
}
