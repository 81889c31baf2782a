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
    uint64_t key;            /* joint state */
    uint32_t stamp;          /* the depth-first pass that last reached it */
    uint8_t act;             /* best joint action sum_k a_k 4^(N-1-k) (team), or own action (best response) */
    uint8_t pol[APQ_MAX_ROBOTS]; /* the policy's answer (memo, evaluation) */
    uint8_t flags;
    double v[APQ_MAX_ROBOTS]; /* team / own value in v[0]; per robot under a policy */
};

enum { MAX_OUTCOMES = 1 << APQ_MAX_ROBOTS, MAX_CHOICES = 1 << (2 * APQ_MAX_ROBOTS) };

typedef struct {
    uint64_t next;           /* joint state */
    double prob;
    double reward[APQ_MAX_ROBOTS];
    uint16_t key;            /* the move vector (the outcome cache's index) */
} outcome_t;

struct sim_game_outcome {
    uint64_t next;
    double reward[APQ_MAX_ROBOTS];
};

enum { OC_SIZE = 5 * 5 * 5 * 5 }; /* 5^APQ_MAX_ROBOTS move vectors */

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

/* Where a key is stored changes no result: nodes are numbered in the order inserted. */
static uint32_t tab_hash(uint64_t key)
{
    key ^= key >> 33;
    key *= 0xff51afd7ed558ccdull;
    key ^= key >> 33;
    return (uint32_t)key;
}

static int tab_find(const sim_game_table_t *t, uint64_t key)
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
static int tab_insert(sim_game_table_t *t, uint64_t key, uint32_t max, double v, int *is_new)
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
    for (int r = 0; r < APQ_MAX_ROBOTS; r++) { nd->v[r] = v; }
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

uint64_t sim_game_state_of(const sim_game_t *g, const uint16_t *pos)
{
    uint64_t s = 0;
    for (int k = 0; k < g->robots; k++) { s += (uint64_t)pos[k] * g->place[k]; }
    return s;
}

void sim_game_pos_of(const sim_game_t *g, uint64_t s, uint16_t *pos)
{
    for (int k = 0; k < g->robots; k++) { pos[k] = (uint16_t)(s / g->place[k] % (uint64_t)g->cells); }
}

/* The outcomes of joint action act from joint state s: 1 to 2^N (each robot
 * not at its goal succeeds or fails; robot 0 the outermost, failure first),
 * as sim_world_outcome decides them. */
static int outcomes(sim_game_t *g, uint64_t s, const uint8_t *act, outcome_t *out)
{
    const sim_world_t *w = g->world;
    const int nr = g->robots;
    const uint16_t *pos = g->oc_pos;
    const uint8_t *away = g->oc_away;
    if (s != g->oc_state || g->oc_epoch == 0) {
        g->oc_state = s;
        sim_game_pos_of(g, s, g->oc_pos);
        if (++g->oc_epoch == 0) { /* wrapped: forget every stamp */
            memset(g->oc_stamp, 0, sizeof *g->oc_stamp * OC_SIZE);
            g->oc_epoch = 1;
        }
        for (int k = 0; k < nr; k++) { g->oc_away[k] = pos[k] != w->map.goal[k]; }
        const double p = g->success;
        g->oc_nmask = 0;
        for (unsigned m = 0; m < (1u << nr); m++) { /* bit N-1-k: robot k's success */
            int skip = 0;
            double pr = 1;
            for (int k = 0; k < nr; k++) {
                const int succ = (m >> (nr - 1 - k)) & 1u;
                skip |= !away[k] && !succ; /* no draw at the goal: its one outcome is "success" */
                if (away[k]) { pr *= succ ? p : 1 - p; }
            }
            if (skip) { continue; }
            g->oc_mask[g->oc_nmask] = (uint8_t)m;
            g->oc_prob[g->oc_nmask++] = pr;
        }
    }
    int n = 0;
    for (int mi = 0; mi < g->oc_nmask; mi++) {
        const unsigned m = g->oc_mask[mi];
        uint8_t succ[APQ_MAX_ROBOTS] = {0};
        for (int k = 0; k < nr; k++) { succ[k] = (uint8_t)((m >> (nr - 1 - k)) & 1u); }
        /* the moves sim_world_outcome starts its collision rounds with */
        unsigned key = 0;
        for (int k = 0; k < nr; k++) {
            const int stays = !away[k] || act[k] > 3 || !succ[k] || g->blocked[pos[k]][act[k]];
            key = key * 5u + (stays ? 4u : act[k]);
        }
        struct sim_game_outcome *oc = &g->oc[key];
        if (g->oc_stamp[key] != g->oc_epoch) {
            sim_step_result_t res;
            sim_world_outcome(w, pos, act, succ, &res);
            oc->next = sim_game_state_of(g, res.next);
            for (int k = 0; k < nr; k++) { oc->reward[k] = res.reward[k] / 65536.0; }
            g->oc_stamp[key] = g->oc_epoch;
        }
        out[n].next = oc->next;
        out[n].prob = g->oc_prob[mi];
        for (int k = 0; k < nr; k++) { out[n].reward[k] = oc->reward[k]; }
        out[n].key = (uint16_t)key;
        n++;
    }
    return n;
}

double sim_game_heuristic(const sim_game_t *g, uint64_t s)
{
    if (s == g->goal) { return 0; }
    uint16_t pos[APQ_MAX_ROBOTS];
    sim_game_pos_of(g, s, pos);
    double h = 0;
    for (int k = 0; k < g->robots; k++) { h += g->u[k][pos[k]]; }
    return h;
}

static double mode_heuristic(const sim_game_t *g, int mode, uint64_t s)
{
    if (s == g->goal) { return 0; }
    if (mode == MODE_TEAM) { return sim_game_heuristic(g, s); }
    const int r = mode - MODE_BR0;
    return g->u[r][s / g->place[r] % (uint64_t)g->cells];
}

static double mode_reward(const sim_game_t *g, int mode, const outcome_t *o)
{
    if (mode != MODE_TEAM) { return o->reward[mode - MODE_BR0]; }
    double sum = 0;
    for (int k = 0; k < g->robots; k++) { sum += o->reward[k]; }
    return sum;
}

/* The value a table holds for s: 0 at the joint goal, the heuristic where it holds none. */
static double held_value(const sim_game_t *g, const sim_game_table_t *t, int mode, uint64_t s)
{
    if (s == g->goal) { return 0; }
    int i = tab_find(t, s);
    return i >= 0 ? t->node[i].v[0] : mode_heuristic(g, mode, s);
}

/* The policy's answer at s, asked once per evaluation (g->memo). */
static int policy_at(sim_game_t *g, uint64_t s, uint8_t *act)
{
    int i = tab_find(&g->memo, s);
    if (i >= 0) {
        memcpy(act, g->memo.node[i].pol, (size_t)g->robots);
        return 0;
    }
    uint8_t a[APQ_MAX_ROBOTS] = {0};
    if (!g->policy || g->policy(g->policy_ctx, s, a) != 0) { return -1; }
    for (int k = 0; k < g->robots; k++) {
        if (a[k] >= APQ_NUM_ACTIONS) { return -1; }
    }
    memcpy(act, a, (size_t)g->robots);
    /* No cap of its own: an evaluation asks about at most the states its
     * tables hold (exact, the best responses: each <= max_states) or its
     * episodes visit (Monte Carlo: <= episodes x horizon). */
    int is_new;
    i = tab_insert(&g->memo, s, UINT32_MAX - 1, 0, &is_new);
    if (i >= 0) { memcpy(g->memo.node[i].pol, act, (size_t)g->robots); } /* without memory only repeated questions */
    return 0;
}

/* The joint action of choice c in mode: c = sum_k a_k 4^(N-1-k) (team), or
 * robot r's own action with the others' the policy's. */
static int mode_action(sim_game_t *g, int mode, uint64_t s, int c, uint8_t *act)
{
    if (mode == MODE_TEAM) {
        for (int k = 0; k < g->robots; k++) { act[k] = (uint8_t)((c >> (2 * (g->robots - 1 - k))) & 3); }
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
    const uint64_t s = t->node[i].key;
    const int nr = g->robots;
    const int choices = mode == MODE_TEAM ? 1 << (2 * nr) : 4;
    uint16_t pos[APQ_MAX_ROBOTS];
    sim_game_pos_of(g, s, pos);
    /* A robot at its goal stays whatever it chooses: in the team's choices
     * its action digit is immaterial, so a choice with a nonzero digit there
     * has the value of the same choice with that digit 0 (computed before). */
    int at_goal_mask = 0;
    for (int k = 0; mode == MODE_TEAM && k < nr; k++) {
        if (pos[k] == g->world->map.goal[k]) { at_goal_mask |= 3 << (2 * (nr - 1 - k)); }
    }
    double q[MAX_CHOICES], best = -INFINITY;
    /* r + gamma V(next) of each move vector, once a backup (the values are
     * read, not written, until the backup ends): at most 5^N table lookups */
    double val[OC_SIZE];
    uint8_t have[OC_SIZE];
    memset(have, 0, sizeof have);
    for (int c = 0; c < choices; c++) {
        if (c & at_goal_mask) {
            q[c] = q[c & ~at_goal_mask];
            best = fmax(best, q[c]);
            continue;
        }
        uint8_t act[APQ_MAX_ROBOTS] = {0};
        outcome_t out[MAX_OUTCOMES];
        if (mode_action(g, mode, s, c, act) != 0) { return -1; }
        int n = outcomes(g, s, act, out);
        q[c] = 0;
        for (int o = 0; o < n; o++) {
            const unsigned key = out[o].key;
            if (!have[key]) {
                val[key] = mode_reward(g, mode, &out[o]) + g->params.gamma * held_value(g, t, mode, out[o].next);
                have[key] = 1;
            }
            q[c] += out[o].prob * val[key];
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
    for (int c = 0, best_rank = INT32_MAX; !keep && c < choices; c++) {
        if (q[c] < best - g->tie_margin) { continue; }
        int rank = 0;
        if (mode == MODE_TEAM) {
            for (int k = 0; k < nr; k++) { rank = rank * 4 + g->rank[k][pos[k]][(c >> (2 * (nr - 1 - k))) & 3]; }
        } else {
            rank = g->rank[mode - MODE_BR0][pos[mode - MODE_BR0]][c];
        }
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
static int search(sim_game_t *g, sim_game_table_t *t, int mode, uint64_t root, uint32_t *passes)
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
            uint8_t act[APQ_MAX_ROBOTS] = {0};
            outcome_t out[MAX_OUTCOMES];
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
    if (w->map.num_robots < 2 || w->map.num_robots > APQ_MAX_ROBOTS) {
        snprintf(why, (size_t)why_size, "the team game is for 2 to %d robots; map %s has %d", APQ_MAX_ROBOTS,
                 w->map.name, w->map.num_robots);
        return -1;
    }
    g->world = w;
    g->params = *p;
    g->success = w->success_q16 / 65536.0;
    g->cells = sim_map_cells(&w->map);
    g->robots = w->map.num_robots;
    for (int k = g->robots; k-- > 0;) {
        g->place[k] = k == g->robots - 1 ? 1 : g->place[k + 1] * (uint64_t)g->cells;
    }
    g->start = sim_game_state_of(g, w->map.start);
    g->goal = sim_game_state_of(g, w->map.goal);
    for (int c = 0; c < g->cells; c++) {
        for (int a = 0; a < 4; a++) { g->blocked[c][a] = (uint8_t)(sim_world_single_next(w, c, a) == c); }
    }
    g->oc = malloc(sizeof *g->oc * OC_SIZE);
    g->oc_stamp = calloc(OC_SIZE, sizeof *g->oc_stamp);
    if (!g->oc || !g->oc_stamp) {
        sim_game_free(g);
        snprintf(why, (size_t)why_size, "no memory for the outcome cache");
        return -1;
    }
    heur_solution_t *h = malloc(sizeof *h);
    if (!h) {
        sim_game_free(g);
        snprintf(why, (size_t)why_size, "no memory for the single-agent solution");
        return -1;
    }
    for (int r = 0; r < g->robots; r++) {
        if (heur_solve(w, r, p->gamma, h) != 0) {
            free(h);
            sim_game_free(g);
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
    free(g->oc);
    free(g->oc_stamp);
    g->oc = NULL;
    g->oc_stamp = NULL;
    tab_free(&g->sol);
    tab_free(&g->memo);
    tab_free(&g->eval);
    tab_free(&g->br);
}

static uint64_t states_total(const sim_game_t *g)
{
    const uint64_t f = (uint64_t)sim_map_free_cells(&g->world->map);
    uint64_t n = 1;
    for (int k = 0; k < g->robots; k++) { n *= f > (uint64_t)k ? f - (uint64_t)k : 0; }
    return n;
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
        snprintf(why, (size_t)why_size, "%llu joint states, more than the cap of %u",
                 (unsigned long long)states_total(g), g->params.max_states);
        return -1;
    }
    const uint64_t backups0 = g->backups;
    const uint32_t raises0 = g->raises;
    /* Every joint state of distinct free cells, in increasing order (an
     * odometer over the free cells, robot 0 the most significant digit). */
    static uint16_t free_cell[SIM_MAP_MAX_CELLS];
    int nfree = 0;
    for (int c = 0; c < g->cells; c++) {
        if (!m->wall[c]) { free_cell[nfree++] = (uint16_t)c; }
    }
    const int nr = g->robots;
    int digit[APQ_MAX_ROBOTS] = {0};
    for (int done = nfree == 0; !done;) {
        uint16_t pos[APQ_MAX_ROBOTS];
        int distinct = 1;
        for (int k = 0; k < nr; k++) {
            pos[k] = free_cell[digit[k]];
            for (int j = 0; j < k; j++) { distinct &= pos[j] != pos[k]; }
        }
        const uint64_t s = sim_game_state_of(g, pos);
        int is_new;
        if (distinct && s != g->goal &&
            tab_insert(&g->sol, s, g->params.max_states, sim_game_heuristic(g, s), &is_new) < 0) {
            snprintf(why, (size_t)why_size, "no memory for %llu joint states", (unsigned long long)states_total(g));
            return -1;
        }
        int k = nr - 1;
        while (k >= 0 && ++digit[k] == nfree) { digit[k--] = 0; }
        done = k < 0;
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
            out->states_touched = g->sol.n;
            out->states_total = states_total(g);
            out->v_start = NAN;
            return -2;
        }
        snprintf(why, (size_t)why_size, "no memory for the search");
        return -1;
    }
    g->solved = SIM_GAME_SEARCH;
    fill_solve(g, SIM_GAME_SEARCH, passes, backups0, raises0, out);
    return 0;
}

double sim_game_value(const sim_game_t *g, uint64_t s)
{
    if (s == g->goal) { return 0; }
    int i = tab_find(&g->sol, s);
    return i >= 0 ? g->sol.node[i].v[0] : NAN;
}

int sim_game_optimal_policy(void *ctx, uint64_t s, uint8_t *actions)
{
    sim_game_t *g = ctx;
    const sim_map_t *m = &g->world->map;
    const int nr = g->robots;
    if (!g->solved || s / g->place[0] >= (uint64_t)g->cells) { return -1; }
    uint16_t pos[APQ_MAX_ROBOTS];
    sim_game_pos_of(g, s, pos);
    for (int k = 0; k < nr; k++) {
        if (m->wall[pos[k]]) { return -1; }
        for (int j = 0; j < k; j++) {
            if (pos[j] == pos[k]) { return -1; }
        }
        actions[k] = APQ_ACTION_N;
    }
    if (s == g->goal) { return 0; }
    int i = tab_find(&g->sol, s);
    if ((i < 0 || !(g->sol.node[i].flags & F_SOLVED)) && g->solved == SIM_GAME_SEARCH) {
        uint32_t passes;
        if (search(g, &g->sol, MODE_TEAM, s, &passes) != 0) { return -1; }
        i = tab_find(&g->sol, s);
    }
    if (i < 0) { return -1; }
    for (int k = 0; k < nr; k++) { actions[k] = (uint8_t)((g->sol.node[i].act >> (2 * (nr - 1 - k))) & 3); }
    return 0;
}

/* ---- evaluation ------------------------------------------------------------------- */

/* V^pi per robot over the states pi reaches from the start. 0, -1 (policy,
 * memory), TAB_FULL. */
static int evaluate_exact(sim_game_t *g, sim_game_eval_t *out)
{
    sim_game_table_t *t = &g->eval;
    const int nr = g->robots;
    tab_clear(t);
    if (g->start == g->goal) { return 0; }
    int is_new;
    int r = tab_insert(t, g->start, g->params.max_states, 0, &is_new);
    if (r < 0) { return r; }
    for (uint32_t i = 0; i < t->n; i++) { /* nodes are appended: breadth first */
        uint8_t act[APQ_MAX_ROBOTS] = {0};
        outcome_t o[MAX_OUTCOMES];
        if (policy_at(g, t->node[i].key, act) != 0) { return -1; }
        memcpy(t->node[i].pol, act, sizeof act);
        int n = outcomes(g, t->node[i].key, act, o);
        for (int k = 0; k < n; k++) {
            if (o[k].next == g->goal) { continue; }
            r = tab_insert(t, o[k].next, g->params.max_states, 0, &is_new);
            if (r < 0) { return r; }
        }
    }
    /* The closure's transitions, once: successor node (-1: the joint goal),
     * probability and rewards. */
    typedef struct { int32_t next; double prob; double reward[APQ_MAX_ROBOTS]; } edge_t;
    const size_t per = (size_t)1 << nr;
    edge_t *edge = malloc(sizeof *edge * per * (size_t)t->n);
    uint8_t *nout = malloc(t->n);
    if (!edge || !nout) {
        free(edge);
        free(nout);
        return -1;
    }
    for (uint32_t i = 0; i < t->n; i++) {
        outcome_t o[MAX_OUTCOMES];
        int n = outcomes(g, t->node[i].key, t->node[i].pol, o);
        nout[i] = (uint8_t)n;
        for (int k = 0; k < n; k++) {
            edge_t *e = &edge[per * i + (size_t)k];
            e->next = o[k].next == g->goal ? -1 : tab_find(t, o[k].next);
            e->prob = o[k].prob;
            memcpy(e->reward, o[k].reward, sizeof e->reward);
        }
    }
    const double gamma = g->params.gamma;
    int status = 0;
    for (uint32_t sweeps = 0;; sweeps++) {
        double change = 0;
        for (uint32_t i = t->n; i-- > 0;) { /* successors first, mostly */
            double v[APQ_MAX_ROBOTS] = {0};
            for (int k = 0; k < nout[i]; k++) {
                const edge_t *e = &edge[per * i + (size_t)k];
                for (int rb = 0; rb < nr; rb++) {
                    v[rb] += e->prob * (e->reward[rb] + gamma * (e->next < 0 ? 0 : t->node[e->next].v[rb]));
                }
            }
            for (int rb = 0; rb < nr; rb++) {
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
    for (int rb = 0; rb < nr; rb++) { out->v_robot[rb] = t->node[0].v[rb]; }
    return 0;
}

/* V^pi per robot and their sum as the means of mc_episodes episodes from the
 * start (the game's own stream, seeded mc_seed at every evaluation), each cut
 * at a horizon past which no return can change by the tolerance; the 95%
 * intervals by the normal approximation on the episode returns. */
static int evaluate_mc(sim_game_t *g, sim_game_eval_t *out)
{
    const sim_world_t *w = g->world;
    const int nr = g->robots;
    const double gamma = g->params.gamma;
    const sim_world_params_t *wp = &w->params;
    double rmax = fmax(fabs(wp->reward_step), fmax(fabs(wp->reward_collision), fabs(wp->reward_mistime))) + 1e-3;
    uint32_t horizon = (uint32_t)ceil(log(g->params.tolerance * (1 - gamma) / rmax) / log(gamma));
    rng_t rng;
    rng_seed(&rng, g->params.mc_seed);
    double sum[APQ_MAX_ROBOTS + 1] = {0}, sq[APQ_MAX_ROBOTS + 1] = {0};
    const uint32_t n = g->params.mc_episodes;
    for (uint32_t e = 0; e < n; e++) {
        uint16_t pos[APQ_MAX_ROBOTS] = {0};
        double ret[APQ_MAX_ROBOTS] = {0}, disc = 1;
        memcpy(pos, w->map.start, sizeof pos);
        for (uint32_t step = 0; step < horizon; step++) {
            if (sim_game_state_of(g, pos) == g->goal) { break; }
            uint8_t act[APQ_MAX_ROBOTS] = {0};
            if (policy_at(g, sim_game_state_of(g, pos), act) != 0) { return -1; }
            sim_step_result_t res;
            sim_world_step(w, pos, act, &rng, &res);
            for (int r = 0; r < nr; r++) {
                ret[r] += disc * res.reward[r] / 65536.0;
                pos[r] = res.next[r];
            }
            disc *= gamma;
        }
        double x[APQ_MAX_ROBOTS + 1] = {0};
        for (int r = 0; r < nr; r++) {
            x[r] = ret[r];
            x[nr] += ret[r];
        }
        for (int k = 0; k <= nr; k++) {
            sum[k] += x[k];
            sq[k] += x[k] * x[k];
        }
    }
    double mean[APQ_MAX_ROBOTS + 1], half[APQ_MAX_ROBOTS + 1];
    for (int k = 0; k <= nr; k++) {
        mean[k] = sum[k] / n;
        double var = fmax(0, (sq[k] - n * mean[k] * mean[k]) / (n - 1));
        half[k] = 1.96 * sqrt(var / n);
    }
    for (int r = 0; r < nr; r++) {
        out->v_robot[r] = mean[r];
        out->ci95_robot[r] = half[r];
    }
    out->v_sum = mean[nr];
    out->ci95_sum = half[nr];
    out->episodes = n;
    out->horizon = horizon;
    return 0;
}

int sim_game_evaluate(sim_game_t *g, sim_game_policy_fn policy, void *ctx, double v_opt, sim_game_eval_t *out,
                      char *why, int why_size)
{
    const int nr = g->robots;
    memset(out, 0, sizeof *out);
    out->robots = nr;
    for (int rb = nr; rb < APQ_MAX_ROBOTS; rb++) {
        out->best_response[rb] = out->nash_epsilon[rb] = NAN;
        out->nash_method[rb] = SIM_GAME_UNKNOWN;
    }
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
        out->v_sum = 0;
        for (int rb = 0; rb < nr; rb++) { out->v_sum += out->v_robot[rb]; }
    }
    if (r != 0) {
        snprintf(why, (size_t)why_size, "the policy did not answer, or no memory for its evaluation");
        g->policy = NULL;
        return -1;
    }
    out->v_opt = v_opt;
    out->regret = v_opt - out->v_sum;
    out->regret_method = isnan(v_opt) ? SIM_GAME_UNKNOWN : out->method;
    const uint32_t raises0 = g->raises;
    for (int rb = 0; rb < nr; rb++) {
        tab_clear(&g->br);
        uint32_t passes;
        r = search(g, &g->br, MODE_BR0 + rb, g->start, &passes);
        out->br_states[rb] = g->br.n;
        if (r == TAB_FULL) {
            out->best_response[rb] = out->nash_epsilon[rb] = NAN;
            out->nash_method[rb] = SIM_GAME_UNKNOWN;
            continue;
        }
        if (r != 0) {
            snprintf(why, (size_t)why_size, "the policy did not answer, or no memory for a best response");
            g->policy = NULL;
            return -1;
        }
        out->best_response[rb] = held_value(g, &g->br, MODE_BR0 + rb, g->start);
        out->nash_epsilon[rb] = out->best_response[rb] - out->v_robot[rb];
        out->nash_method[rb] = out->method;
    }
    out->heuristic_raises = g->raises - raises0;
    out->policy_calls = g->memo.n;
    g->policy = NULL;
    return 0;
}
