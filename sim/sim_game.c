/* sim_game.c - the team game's optimum (value iteration, improved LAO*) and
 * the evaluation of a joint policy (exact, or Monte Carlo). */
#include "sim_game.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "heur.h"
#include "rng.h"

enum { F_EXPANDED = 1, F_SOLVED = 2 };
/* What a search maximises: the team's sum, or one robot's own return
 * against the other's fixed policy (MODE_BR0 + r). */
enum { MODE_TEAM = -1, MODE_BR0 = 0 };
enum { TAB_FULL = -2 };

struct sim_game_node {
    uint32_t key;            /* joint state */
    uint32_t stamp;          /* the depth-first pass that last reached it */
    double v[2];             /* team / own value in v[0]; per robot under a policy */
    uint8_t act;             /* best joint action a0 * 4 + a1 (team), or own action (best response) */
    uint8_t pol[2];          /* the policy's answer (memo, evaluation) */
    uint8_t flags;
};

typedef struct {
    uint32_t next;           /* joint state */
    double prob;
    double reward[2];
} outcome_t;

void sim_game_default_params(sim_game_params_t *p)
{
    p->gamma = 0.95;
    p->tolerance = 1e-9;
    p->max_states = 1000000;
    p->mc_episodes = 10000;
    p->mc_seed = 1;
}

/* ---- the tables ---------------------------------------------------------------- */

static void tab_free(sim_game_table_t *t)
{
    free(t->slot);
    free(t->node);
    free(t->stack);
    memset(t, 0, sizeof *t);
}

static void tab_clear(sim_game_table_t *t)
{
    if (t->slot) { memset(t->slot, 0, sizeof *t->slot * ((size_t)t->slot_mask + 1)); }
    t->n = 0;
}

static uint32_t tab_hash(uint32_t key)
{
    key ^= key >> 16;
    key *= 0x45d9f3bu;
    key ^= key >> 16;
    return key;
}

static int tab_find(const sim_game_table_t *t, uint32_t key)
{
    if (!t->slot) { return -1; }
    for (uint32_t i = tab_hash(key) & t->slot_mask;; i = (i + 1) & t->slot_mask) {
        uint32_t e = t->slot[i];
        if (!e) { return -1; }
        if (t->node[e - 1].key == key) { return (int)(e - 1); }
    }
}

static int tab_rehash(sim_game_table_t *t, uint32_t slots)
{
    uint32_t *slot = calloc(slots, sizeof *slot);
    if (!slot) { return -1; }
    free(t->slot);
    t->slot = slot;
    t->slot_mask = slots - 1;
    for (uint32_t n = 0; n < t->n; n++) {
        uint32_t i = tab_hash(t->node[n].key) & t->slot_mask;
        while (t->slot[i]) { i = (i + 1) & t->slot_mask; }
        t->slot[i] = n + 1;
    }
    return 0;
}

/* The node of key: its index, *is_new set when inserted now (value v, no
 * flags). -1: memory; TAB_FULL: `max` nodes held already. */
static int tab_insert(sim_game_table_t *t, uint32_t key, uint32_t max, double v, int *is_new)
{
    *is_new = 0;
    int found = tab_find(t, key);
    if (found >= 0) { return found; }
    if (t->n >= max) { return TAB_FULL; }
    if (t->n >= t->cap) {
        uint32_t cap = t->cap ? t->cap * 2 : 1024;
        struct sim_game_node *node = realloc(t->node, sizeof *node * cap);
        if (!node) { return -1; }
        t->node = node;
        t->cap = cap;
    }
    if (!t->slot || (uint64_t)(t->n + 1) * 2 > (uint64_t)t->slot_mask + 1) {
        uint32_t slots = t->slot ? (t->slot_mask + 1) * 2 : 2048;
        if (tab_rehash(t, slots) != 0) { return -1; }
    }
    uint32_t i = tab_hash(key) & t->slot_mask;
    while (t->slot[i]) { i = (i + 1) & t->slot_mask; }
    struct sim_game_node *nd = &t->node[t->n];
    memset(nd, 0, sizeof *nd);
    nd->key = key;
    nd->v[0] = nd->v[1] = v;
    t->slot[i] = ++t->n;
    *is_new = 1;
    return (int)(t->n - 1);
}

static int stack_push(sim_game_table_t *t, uint32_t *sp, uint32_t e)
{
    if (*sp >= t->stack_cap) {
        uint32_t cap = t->stack_cap ? t->stack_cap * 2 : 1024;
        uint32_t *s = realloc(t->stack, sizeof *s * cap);
        if (!s) { return -1; }
        t->stack = s;
        t->stack_cap = cap;
    }
    t->stack[(*sp)++] = e;
    return 0;
}

/* ---- the model -------------------------------------------------------------------- */

/* The outcomes of joint action act from joint state s: 1, 2 or 4 (each robot
 * not at its goal succeeds or fails), as sim_world_outcome decides them. */
static int outcomes(const sim_game_t *g, uint32_t s, const uint8_t act[2], outcome_t out[4])
{
    const sim_world_t *w = g->world;
    const uint16_t pos[2] = {(uint16_t)(s / (uint32_t)g->cells), (uint16_t)(s % (uint32_t)g->cells)};
    const int away[2] = {pos[0] != w->map.goal[0], pos[1] != w->map.goal[1]};
    const double p = g->success;
    int n = 0;
    for (int s0 = away[0] ? 0 : 1; s0 <= 1; s0++) {
        for (int s1 = away[1] ? 0 : 1; s1 <= 1; s1++) {
            const uint8_t succ[2] = {(uint8_t)s0, (uint8_t)s1};
            sim_step_result_t res;
            sim_world_outcome(w, pos, act, succ, &res);
            double pr = 1;
            if (away[0]) { pr *= s0 ? p : 1 - p; }
            if (away[1]) { pr *= s1 ? p : 1 - p; }
            out[n].next = sim_game_joint_state(g, res.next[0], res.next[1]);
            out[n].prob = pr;
            out[n].reward[0] = res.reward[0] / 65536.0;
            out[n].reward[1] = res.reward[1] / 65536.0;
            n++;
        }
    }
    return n;
}

double sim_game_heuristic(const sim_game_t *g, uint32_t s)
{
    if (s == g->goal) { return 0; }
    return g->u[0][s / (uint32_t)g->cells] + g->u[1][s % (uint32_t)g->cells];
}

static double mode_heuristic(const sim_game_t *g, int mode, uint32_t s)
{
    if (s == g->goal) { return 0; }
    if (mode == MODE_TEAM) { return sim_game_heuristic(g, s); }
    return mode == MODE_BR0 ? g->u[0][s / (uint32_t)g->cells] : g->u[1][s % (uint32_t)g->cells];
}

static double mode_reward(int mode, const outcome_t *o)
{
    return mode == MODE_TEAM ? o->reward[0] + o->reward[1] : o->reward[mode - MODE_BR0];
}

/* The value a table holds for s: 0 at the joint goal, the heuristic where it holds none. */
static double held_value(const sim_game_t *g, const sim_game_table_t *t, int mode, uint32_t s)
{
    if (s == g->goal) { return 0; }
    int i = tab_find(t, s);
    return i >= 0 ? t->node[i].v[0] : mode_heuristic(g, mode, s);
}

/* The policy's answer at s, asked once per evaluation (g->memo). */
static int policy_at(sim_game_t *g, uint32_t s, uint8_t act[2])
{
    int i = tab_find(&g->memo, s);
    if (i >= 0) {
        act[0] = g->memo.node[i].pol[0];
        act[1] = g->memo.node[i].pol[1];
        return 0;
    }
    if (!g->policy || g->policy(g->policy_ctx, s, act) != 0) { return -1; }
    /* No cap of its own: an evaluation asks about at most the states its
     * tables hold (exact, the best responses: each <= max_states) or its
     * episodes visit (Monte Carlo: <= episodes x horizon). */
    int is_new;
    i = tab_insert(&g->memo, s, UINT32_MAX - 1, 0, &is_new);
    if (i >= 0) { /* without memory only repeated questions */
        g->memo.node[i].pol[0] = act[0];
        g->memo.node[i].pol[1] = act[1];
    }
    return 0;
}

/* The joint action of choice c in mode: c = a0 * 4 + a1 (team), or robot r's
 * own action with the other's the policy's. */
static int mode_action(sim_game_t *g, int mode, uint32_t s, int c, uint8_t act[2])
{
    if (mode == MODE_TEAM) {
        act[0] = (uint8_t)(c / 4);
        act[1] = (uint8_t)(c % 4);
        return 0;
    }
    if (policy_at(g, s, act) != 0) { return -1; }
    act[mode - MODE_BR0] = (uint8_t)c;
    return 0;
}

/* One Bellman backup of node i of t: its value and best choice. -1: the
 * policy did not answer. */
static int backup(sim_game_t *g, sim_game_table_t *t, int mode, uint32_t i)
{
    const uint32_t s = t->node[i].key;
    const int choices = mode == MODE_TEAM ? 16 : 4;
    const int c0 = (int)(s / (uint32_t)g->cells), c1 = (int)(s % (uint32_t)g->cells);
    double q[16], best = -INFINITY;
    for (int c = 0; c < choices; c++) {
        uint8_t act[2];
        outcome_t out[4];
        if (mode_action(g, mode, s, c, act) != 0) { return -1; }
        int n = outcomes(g, s, act, out);
        q[c] = 0;
        for (int o = 0; o < n; o++) {
            q[c] += out[o].prob * (mode_reward(mode, &out[o]) + g->params.gamma * held_value(g, t, mode, out[o].next));
        }
        best = fmax(best, q[c]);
    }
    /* Ties are many (every shortest path of an open grid), and rounding or a
     * remote chance of meeting the partner makes them differ by next to
     * nothing. Within the tie margin a node keeps the choice it has, and a
     * new choice is the one each robot alone prefers (its single-agent Q
     * order, g->rank), so each robot keeps to one path and the greedy graph
     * stays small. */
    struct sim_game_node *nd = &t->node[i];
    const int keep = (nd->flags & F_EXPANDED) && q[nd->act] >= best - g->tie_margin;
    int best_c = nd->act;
    for (int c = 0, best_rank = 99; !keep && c < choices; c++) {
        if (q[c] < best - g->tie_margin) { continue; }
        int rank = mode == MODE_TEAM ? g->rank[0][c0][c / 4] * 4 + g->rank[1][c1][c % 4]
                                     : g->rank[mode - MODE_BR0][mode == MODE_BR0 ? c0 : c1][c];
        if (rank < best_rank) {
            best_rank = rank;
            best_c = c;
        }
    }
    if (best > nd->v[0] + 1e-12) { g->raises++; }
    nd->v[0] = best;
    nd->act = (uint8_t)best_c;
    g->backups++;
    return 0;
}

/* Improved LAO*: depth-first passes over the greedy graph from root until
 * one expands nothing and moves no value by eps; then the greedy closure is
 * marked solved. 0, -1 (memory, policy), TAB_FULL. */
static int search(sim_game_t *g, sim_game_table_t *t, int mode, uint32_t root, uint32_t *passes)
{
    const double eps = g->params.tolerance * (1 - g->params.gamma) / 3;
    g->tie_margin = eps;
    *passes = 0;
    if (root == g->goal) { return 0; }
    for (int marking = 0;; ) {
        const uint32_t pass = ++g->pass;
        uint32_t expanded = 0, sp = 0;
        double change = 0;
        int is_new, r = tab_insert(t, root, g->params.max_states, mode_heuristic(g, mode, root), &is_new);
        if (r < 0) { return r; }
        t->node[r].stamp = pass;
        if (stack_push(t, &sp, (uint32_t)r * 2) != 0) { return -1; }
        while (sp) {
            const uint32_t e = t->stack[sp - 1], i = e >> 1;
            if (e & 1) {
                sp--;
                if (marking) { continue; }
                double old = t->node[i].v[0];
                if (backup(g, t, mode, i) != 0) { return -1; }
                change = fmax(change, fabs(t->node[i].v[0] - old));
                continue;
            }
            t->stack[sp - 1] |= 1;
            if (marking) { t->node[i].flags |= F_SOLVED; }
            else if (!(t->node[i].flags & F_EXPANDED)) {
                if (backup(g, t, mode, i) != 0) { return -1; }
                t->node[i].flags |= F_EXPANDED;
                expanded++;
            }
            uint8_t act[2];
            outcome_t out[4];
            if (mode_action(g, mode, t->node[i].key, t->node[i].act, act) != 0) { return -1; }
            int n = outcomes(g, t->node[i].key, act, out);
            for (int o = 0; o < n; o++) {
                if (out[o].next == g->goal) { continue; }
                int c = tab_insert(t, out[o].next, g->params.max_states, mode_heuristic(g, mode, out[o].next), &is_new);
                if (c < 0) { return c; }
                if (t->node[c].stamp == pass) { continue; }
                t->node[c].stamp = pass;
                if (stack_push(t, &sp, (uint32_t)c * 2) != 0) { return -1; }
            }
        }
        if (marking) { return 0; }
        (*passes)++;
        if (expanded == 0 && change <= eps) { marking = 1; }
        if (*passes > 1000000) { return -1; }
    }
}

/* ---- the game -------------------------------------------------------------------- */

int sim_game_init(sim_game_t *g, const sim_world_t *w, const sim_game_params_t *p, char *why, int why_size)
{
    memset(g, 0, sizeof *g);
    if (!(p->gamma > 0 && p->gamma < 1) || !(p->tolerance > 0) || p->max_states < 1 || p->mc_episodes < 2) {
        snprintf(why, (size_t)why_size, "game parameters: gamma in (0, 1), tolerance > 0, max_states >= 1, "
                                        "mc_episodes >= 2");
        return -1;
    }
    if (w->map.num_robots != 2) {
        snprintf(why, (size_t)why_size, "the stochastic team game is solved for two robots; map %s has %d "
                 "(no stochastic verdict for it)", w->map.name, w->map.num_robots);
        return -1;
    }
    g->world = w;
    g->params = *p;
    g->success = w->success_q16 / 65536.0;
    g->cells = sim_map_cells(&w->map);
    g->start = sim_game_joint_state(g, w->map.start[0], w->map.start[1]);
    g->goal = sim_game_joint_state(g, w->map.goal[0], w->map.goal[1]);
    heur_solution_t *h = malloc(sizeof *h);
    if (!h) {
        snprintf(why, (size_t)why_size, "no memory for the single-agent solution");
        return -1;
    }
    for (int r = 0; r < 2; r++) {
        if (heur_solve(w, r, p->gamma, h) != 0) {
            free(h);
            snprintf(why, (size_t)why_size, "the single-agent value iteration of robot %d did not converge", r);
            return -1;
        }
        memcpy(g->u[r], h->u, sizeof g->u[r]);
        for (int c = 0; c < g->cells; c++) { /* the actions in the order of h->q[c], best first */
            for (int a = 0; a < 4; a++) {
                int rank = 0;
                for (int b = 0; b < 4; b++) {
                    rank += h->q[c][b] > h->q[c][a] + 1e-12 || (fabs(h->q[c][b] - h->q[c][a]) <= 1e-12 && b < a);
                }
                g->rank[r][c][a] = (uint8_t)rank;
            }
        }
    }
    free(h);
    return 0;
}

void sim_game_free(sim_game_t *g)
{
    tab_free(&g->sol);
    tab_free(&g->memo);
    tab_free(&g->eval);
    tab_free(&g->br);
}

static uint32_t states_total(const sim_game_t *g)
{
    uint32_t f = (uint32_t)sim_map_free_cells(&g->world->map);
    return f * (f - 1);
}

static void fill_solve(const sim_game_t *g, int method, uint32_t iterations, uint64_t backups0, uint32_t raises0,
                       sim_game_solve_t *out)
{
    out->method = method;
    out->v_start = sim_game_value(g, g->start);
    out->h_start = sim_game_heuristic(g, g->start);
    out->states_touched = g->sol.n;
    out->states_total = states_total(g);
    out->iterations = iterations;
    out->backups = g->backups - backups0;
    out->heuristic_raises = g->raises - raises0;
}

int sim_game_solve_vi(sim_game_t *g, sim_game_solve_t *out, char *why, int why_size)
{
    const sim_map_t *m = &g->world->map;
    memset(out, 0, sizeof *out);
    g->solved = 0;
    tab_clear(&g->sol);
    if (states_total(g) > g->params.max_states) {
        snprintf(why, (size_t)why_size, "%u joint states, more than the cap of %u", states_total(g),
                 g->params.max_states);
        return -1;
    }
    const uint64_t backups0 = g->backups;
    const uint32_t raises0 = g->raises;
    for (int p0 = 0; p0 < g->cells; p0++) {
        for (int p1 = 0; p1 < g->cells; p1++) {
            uint32_t s = sim_game_joint_state(g, p0, p1);
            if (p0 == p1 || m->wall[p0] || m->wall[p1] || s == g->goal) { continue; }
            int is_new;
            if (tab_insert(&g->sol, s, g->params.max_states, sim_game_heuristic(g, s), &is_new) < 0) {
                snprintf(why, (size_t)why_size, "no memory for %u joint states", states_total(g));
                return -1;
            }
        }
    }
    const double gamma = g->params.gamma;
    uint32_t sweeps = 0;
    for (;;) {
        double change = 0;
        for (uint32_t i = 0; i < g->sol.n; i++) {
            double old = g->sol.node[i].v[0];
            backup(g, &g->sol, MODE_TEAM, i);
            change = fmax(change, fabs(g->sol.node[i].v[0] - old));
        }
        sweeps++;
        if (gamma * change / (1 - gamma) <= g->params.tolerance) { break; }
        if (sweeps > 10000000) {
            snprintf(why, (size_t)why_size, "value iteration did not converge");
            return -1;
        }
    }
    for (uint32_t i = 0; i < g->sol.n; i++) { g->sol.node[i].flags |= F_EXPANDED | F_SOLVED; }
    g->solved = SIM_GAME_VI;
    fill_solve(g, SIM_GAME_VI, sweeps, backups0, raises0, out);
    return 0;
}

int sim_game_solve_search(sim_game_t *g, sim_game_solve_t *out, char *why, int why_size)
{
    memset(out, 0, sizeof *out);
    g->solved = 0;
    tab_clear(&g->sol);
    const uint64_t backups0 = g->backups;
    const uint32_t raises0 = g->raises;
    uint32_t passes;
    int r = search(g, &g->sol, MODE_TEAM, g->start, &passes);
    if (r != 0) {
        if (r == TAB_FULL) {
            snprintf(why, (size_t)why_size, "the search needs more than the cap of %u joint states", g->params.max_states);
        } else {
            snprintf(why, (size_t)why_size, "no memory for the search");
        }
        return -1;
    }
    g->solved = SIM_GAME_SEARCH;
    fill_solve(g, SIM_GAME_SEARCH, passes, backups0, raises0, out);
    return 0;
}

double sim_game_value(const sim_game_t *g, uint32_t s)
{
    if (s == g->goal) { return 0; }
    int i = tab_find(&g->sol, s);
    return i >= 0 ? g->sol.node[i].v[0] : NAN;
}

int sim_game_optimal_policy(void *ctx, uint32_t s, uint8_t actions[2])
{
    sim_game_t *g = ctx;
    const sim_map_t *m = &g->world->map;
    const int p0 = (int)(s / (uint32_t)g->cells), p1 = (int)(s % (uint32_t)g->cells);
    if (!g->solved || p0 >= g->cells || p0 == p1 || m->wall[p0] || m->wall[p1]) { return -1; }
    actions[0] = actions[1] = APQ_ACTION_N;
    if (s == g->goal) { return 0; }
    int i = tab_find(&g->sol, s);
    if ((i < 0 || !(g->sol.node[i].flags & F_SOLVED)) && g->solved == SIM_GAME_SEARCH) {
        uint32_t passes;
        if (search(g, &g->sol, MODE_TEAM, s, &passes) != 0) { return -1; }
        i = tab_find(&g->sol, s);
    }
    if (i < 0) { return -1; }
    actions[0] = (uint8_t)(g->sol.node[i].act / 4);
    actions[1] = (uint8_t)(g->sol.node[i].act % 4);
    return 0;
}

/* ---- evaluation ------------------------------------------------------------------- */

/* V^pi per robot over the states pi reaches from the start. 0, -1 (policy,
 * memory), TAB_FULL. */
static int evaluate_exact(sim_game_t *g, sim_game_eval_t *out)
{
    sim_game_table_t *t = &g->eval;
    tab_clear(t);
    if (g->start == g->goal) { return 0; }
    int is_new;
    int r = tab_insert(t, g->start, g->params.max_states, 0, &is_new);
    if (r < 0) { return r; }
    for (uint32_t i = 0; i < t->n; i++) { /* nodes are appended: breadth first */
        uint8_t act[2];
        outcome_t o[4];
        if (policy_at(g, t->node[i].key, act) != 0) { return -1; }
        t->node[i].pol[0] = act[0];
        t->node[i].pol[1] = act[1];
        int n = outcomes(g, t->node[i].key, act, o);
        for (int k = 0; k < n; k++) {
            if (o[k].next == g->goal) { continue; }
            r = tab_insert(t, o[k].next, g->params.max_states, 0, &is_new);
            if (r < 0) { return r; }
        }
    }
    /* The closure's transitions, once: successor node (-1: the joint goal)
     * and rewards; the probabilities follow from the number of outcomes
     * (outcomes() enumerates failure before success, robot 0 outer). */
    typedef struct { int32_t next; double reward[2]; } edge_t;
    edge_t *edge = malloc(sizeof *edge * 4 * (size_t)t->n);
    uint8_t *nout = malloc(t->n);
    if (!edge || !nout) {
        free(edge);
        free(nout);
        return -1;
    }
    for (uint32_t i = 0; i < t->n; i++) {
        outcome_t o[4];
        int n = outcomes(g, t->node[i].key, t->node[i].pol, o);
        nout[i] = (uint8_t)n;
        for (int k = 0; k < n; k++) {
            edge[4 * i + k].next = o[k].next == g->goal ? -1 : tab_find(t, o[k].next);
            edge[4 * i + k].reward[0] = o[k].reward[0];
            edge[4 * i + k].reward[1] = o[k].reward[1];
        }
    }
    const double p = g->success, q = 1 - p;
    const double prob[5][4] = {{0}, {1}, {q, p}, {0}, {q * q, q * p, p * q, p * p}};
    const double gamma = g->params.gamma;
    int status = 0;
    for (uint32_t sweeps = 0;; sweeps++) {
        double change = 0;
        for (uint32_t i = t->n; i-- > 0;) { /* successors first, mostly */
            double v[2] = {0, 0};
            for (int k = 0; k < nout[i]; k++) {
                const edge_t *e = &edge[4 * i + k];
                for (int rb = 0; rb < 2; rb++) {
                    v[rb] += prob[nout[i]][k] * (e->reward[rb] + gamma * (e->next < 0 ? 0 : t->node[e->next].v[rb]));
                }
            }
            for (int rb = 0; rb < 2; rb++) {
                change = fmax(change, fabs(v[rb] - t->node[i].v[rb]));
                t->node[i].v[rb] = v[rb];
            }
        }
        if (gamma * change / (1 - gamma) <= g->params.tolerance / 2) { break; }
        if (sweeps > 10000000) {
            status = -1;
            break;
        }
    }
    free(edge);
    free(nout);
    if (status != 0) { return status; }
    out->states = t->n;
    out->v_robot[0] = t->node[0].v[0];
    out->v_robot[1] = t->node[0].v[1];
    return 0;
}

static int evaluate_mc(sim_game_t *g, sim_game_eval_t *out)
{
    const sim_world_t *w = g->world;
    const double gamma = g->params.gamma;
    const sim_world_params_t *wp = &w->params;
    double rmax = fmax(fabs(wp->reward_step), fmax(fabs(wp->reward_collision), fabs(wp->reward_mistime))) + 1e-3;
    uint32_t horizon = (uint32_t)ceil(log(g->params.tolerance * (1 - gamma) / rmax) / log(gamma));
    rng_t rng;
    rng_seed(&rng, g->params.mc_seed);
    double sum[3] = {0, 0, 0}, sq[3] = {0, 0, 0};
    const uint32_t n = g->params.mc_episodes;
    for (uint32_t e = 0; e < n; e++) {
        uint16_t pos[2] = {w->map.start[0], w->map.start[1]};
        double ret[2] = {0, 0}, disc = 1;
        for (uint32_t step = 0; step < horizon; step++) {
            if (pos[0] == w->map.goal[0] && pos[1] == w->map.goal[1]) { break; }
            uint8_t act[2];
            if (policy_at(g, sim_game_joint_state(g, pos[0], pos[1]), act) != 0) { return -1; }
            sim_step_result_t res;
            sim_world_step(w, pos, act, &rng, &res);
            for (int r = 0; r < 2; r++) {
                ret[r] += disc * res.reward[r] / 65536.0;
                pos[r] = res.next[r];
            }
            disc *= gamma;
        }
        const double x[3] = {ret[0], ret[1], ret[0] + ret[1]};
        for (int k = 0; k < 3; k++) {
            sum[k] += x[k];
            sq[k] += x[k] * x[k];
        }
    }
    double mean[3], half[3];
    for (int k = 0; k < 3; k++) {
        mean[k] = sum[k] / n;
        double var = fmax(0, (sq[k] - n * mean[k] * mean[k]) / (n - 1));
        half[k] = 1.96 * sqrt(var / n);
    }
    out->v_robot[0] = mean[0];
    out->v_robot[1] = mean[1];
    out->v_sum = mean[2];
    out->ci95_robot[0] = half[0];
    out->ci95_robot[1] = half[1];
    out->ci95_sum = half[2];
    out->episodes = n;
    out->horizon = horizon;
    return 0;
}

int sim_game_evaluate(sim_game_t *g, sim_game_policy_fn policy, void *ctx, double v_opt, sim_game_eval_t *out,
                      char *why, int why_size)
{
    memset(out, 0, sizeof *out);
    tab_clear(&g->memo);
    g->policy = policy;
    g->policy_ctx = ctx;
    int r = evaluate_exact(g, out);
    if (r == TAB_FULL) {
        out->method = SIM_GAME_MONTE_CARLO;
        out->states = 0;
        r = evaluate_mc(g, out);
    } else {
        out->method = SIM_GAME_EXACT;
        out->v_sum = out->v_robot[0] + out->v_robot[1];
    }
    if (r != 0) {
        snprintf(why, (size_t)why_size, "the policy did not answer, or no memory for its evaluation");
        g->policy = NULL;
        return -1;
    }
    out->v_opt = v_opt;
    out->regret = v_opt - out->v_sum;
    const uint32_t raises0 = g->raises;
    for (int rb = 0; rb < 2; rb++) {
        tab_clear(&g->br);
        uint32_t passes;
        r = search(g, &g->br, MODE_BR0 + rb, g->start, &passes);
        out->br_states[rb] = g->br.n;
        if (r == TAB_FULL) {
            out->best_response[rb] = out->nash_epsilon[rb] = NAN;
            continue;
        }
        if (r != 0) {
            snprintf(why, (size_t)why_size, "the policy did not answer, or no memory for a best response");
            g->policy = NULL;
            return -1;
        }
        out->best_response[rb] = held_value(g, &g->br, MODE_BR0 + rb, g->start);
        out->nash_epsilon[rb] = out->best_response[rb] - out->v_robot[rb];
    }
    out->heuristic_raises = g->raises - raises0;
    out->policy_calls = g->memo.n;
    g->policy = NULL;
    return 0;
}
