/* sim_mapf.c - N-robot joint optimum: A* with operator decomposition.
 *
 * Nodes. A joint state u (every robot's cell; which robots have arrived
 * follows from it, since an arrived robot never leaves its goal) has a cost
 * g(u) of the best path found to it. An open-list entry is (u, k, a): the
 * first k robots still away at u have chosen their actions a (k = 0: the
 * joint state itself). Popping (u, k, a) with k + 1 < away(u) pushes one
 * entry per distinct move of the next robot; when the last robot still away
 * chooses, the N actions go to sim_world_outcome once and its answer is the
 * child joint state. Moves are not decomposed into per-robot outcomes
 * (collisions couple them): an intermediate entry carries only a bound.
 *
 * Costs. Sum: a step from u costs away(u), the robots still away (each
 * adds 1 to its own arrival step). Ties in the sum are broken by the steps
 * with a collision, then by the plan's length: costs are compared as the
 * pair (sum, collisions * BIG + steps), BIG > any path length (the number of
 * stored states bounds every path in the search tree, and
 * SIM_MAPF_MAX_STATES_CAP < BIG); the heuristic of the second component is
 * 0 for the collisions and the steps' bound below, so it is consistent too
 * and A* is exact on the pair in lexicographic order. Makespan: a step
 * costs 1.
 *
 * Bounds. d_r(c): robot r's single-agent BFS distance from c to its goal. A
 * robot's trajectory in the joint game is a walk of the single-agent graph
 * with waits inserted (a bump or a collision leaves it where it is), so from
 * a joint state it needs at least d_r more steps: h_sum = sum of d_r and
 * h_len = max of d_r are lower bounds (admissible). In one step every d_r
 * falls by at most 1 and only for robots still away, so h_sum falls by at
 * most the step's sum cost and h_len by at most 1 (consistent). For an
 * entry (u, k, a): a chosen robot r ends the step at its move's cell or,
 * bumped or collided, where it is, so after the step it is at least
 * lb_r = min(d_r(c), d_r(move)) from its goal; a robot yet to choose, at
 * least d_r(c) - 1. The entry's f adds to g(u) the step's cost and these
 * bounds (sum: sum of (1 + lb_r) over the chosen, d_r(c) over the others;
 * steps: 1 + the max of the per-robot bounds). For k = 0 this is u's own
 * f, it never falls from an entry to the next one (lb_r >= d_r(c) - 1), and
 * the child's f is at least the last entry's (its robots' distances are at
 * least the bounds). So f is a consistent heuristic on the graph of joint
 * states and intermediate entries whose edges split a joint step's cost;
 * A* on it with a closed set of joint states (intermediate entries are
 * never duplicated: each comes from one expansion of its joint state) pops
 * every joint state first with its optimal cost, and the first goal popped
 * (all robots at their goals) is optimal. Every joint action from u is one
 * path through the decomposition, and actions with the same move (the
 * bumping ones: the world stays them all) give the same outcome, so keeping
 * one action per distinct move loses nothing.
 *
 * The open list is a binary heap ordered by f (the pair, for the sum), then
 * by the remaining sum bound (nearer to the goal first), which is only a tie
 * break: with a consistent heuristic any order of equal f is exact. */
#define _POSIX_C_SOURCE 200809L
#include "sim_mapf.h"

#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define BIG ((int64_t)1 << 29) /* > SIM_MAPF_MAX_STATES_CAP: no path's steps reach it */
#define NO_PARENT UINT32_MAX

typedef struct {
    uint16_t pos[APQ_MAX_ROBOTS];
    int32_t gsum, glen, gcoll; /* the path's sum, steps, steps with a collision */
    uint32_t parent; /* node index, NO_PARENT at the start */
    uint16_t acts;   /* the step from parent: 3 bits a robot */
    uint8_t closed;
    uint8_t pad;
} node_t;

typedef struct {
    int64_t f, f2; /* the bound, then (sum search) the collisions-and-steps bound: smaller first */
    int32_t tie;   /* remaining sum bound: smaller first at equal f and f2 */
    uint32_t node;
    uint16_t acts; /* the k robots' chosen actions, 3 bits a robot */
    uint8_t k;     /* robots still away that have chosen */
    uint8_t pad;
} entry_t;

typedef struct {
    uint64_t key;  /* the cells, 16 bits a robot */
    uint32_t node; /* node index + 1, 0: empty */
    uint32_t pad;
} hslot_t;

typedef struct {
    const sim_world_t *w;
    int n, cells, objective;
    const int16_t *nxt;       /* [cell * 4 + action]: the single-agent move */
    const uint8_t *canon;     /* [cell]: bit a when action a is the first with its move */
    const int32_t *dist[APQ_MAX_ROBOTS];
    int64_t upper;            /* makespan: entries with f >= upper are not pushed (0: none) */
    int no_collide;           /* joint actions with a collision are left out */
    uint32_t max_states;
    uint64_t max_bytes;
    double max_seconds, t0;
    node_t *nodes;
    uint32_t nnodes, capnodes;
    hslot_t *hash;            /* open addressing, linear probing, at most half full */
    uint32_t hsize;           /* power of two */
    entry_t *heap;            /* the open list */
    size_t nheap, capheap;
    entry_t *stack;           /* entries of the current (f, f2): expanded before the heap's next */
    size_t nstack, capstack;
    int64_t cur_f, cur_f2;    /* the bound of the entry last taken from the heap */
    sim_mapf_stats_t *st;
    int failed;               /* a limit was hit */
} search_t;

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

static void fail_limit(search_t *s, const char *fmt, unsigned long long v)
{
    if (!s->failed) { snprintf(s->st->limit, sizeof s->st->limit, fmt, v); }
    s->failed = 1;
}

static uint64_t bytes_held(uint64_t capnodes, uint64_t hsize, uint64_t capentries)
{
    return capnodes * sizeof(node_t) + hsize * sizeof(hslot_t) + capentries * sizeof(entry_t);
}

enum { BUF_NODES, BUF_HEAP, BUF_STACK };

/* Grow one of the buffers to hold `want` items (doubling), within the byte
 * limit. 0, or -1 with the limit noted. */
static int reserve(search_t *s, void **buf, size_t item, uint64_t *cap, uint64_t want, int which)
{
    if (want <= *cap) { return 0; }
    uint64_t nc = *cap ? *cap : 1024;
    while (nc < want) { nc *= 2; }
    uint64_t b = bytes_held(which == BUF_NODES ? nc : s->capnodes, s->hsize,
                            (which == BUF_HEAP ? nc : s->capheap) + (which == BUF_STACK ? nc : s->capstack));
    if (b > s->max_bytes) {
        fail_limit(s, "memory: the search would hold more than %llu bytes", (unsigned long long)s->max_bytes);
        return -1;
    }
    void *p = realloc(*buf, nc * item);
    if (!p) {
        fail_limit(s, "memory: realloc of %llu bytes failed", (unsigned long long)(nc * item));
        return -1;
    }
    *buf = p;
    *cap = nc;
    if (b > s->st->peak_bytes) { s->st->peak_bytes = b; }
    return 0;
}

static uint64_t key_of(const uint16_t *pos)
{
    return (uint64_t)pos[0] | (uint64_t)pos[1] << 16 | (uint64_t)pos[2] << 32 | (uint64_t)pos[3] << 48;
}

static uint32_t hash_key(uint64_t x)
{
    x ^= x >> 33;
    x *= 0xff51afd7ed558ccdULL;
    x ^= x >> 33;
    x *= 0xc4ceb9fe1a85ec53ULL;
    x ^= x >> 33;
    return (uint32_t)x;
}

/* Slot of key in the hash: holding its node, or empty. */
static hslot_t *hash_slot(const search_t *s, uint64_t key)
{
    uint32_t i = hash_key(key) & (s->hsize - 1);
    for (;;) {
        hslot_t *slot = &s->hash[i];
        if (slot->node == 0 || slot->key == key) { return slot; }
        i = (i + 1) & (s->hsize - 1);
    }
}

static int hash_grow(search_t *s)
{
    uint64_t nh = (uint64_t)s->hsize * 2;
    uint64_t b = bytes_held(s->capnodes, nh, s->capheap + s->capstack);
    if (nh > UINT32_MAX || b > s->max_bytes) {
        fail_limit(s, "memory: the search would hold more than %llu bytes", (unsigned long long)s->max_bytes);
        return -1;
    }
    hslot_t *h = calloc(nh, sizeof *h), *old = s->hash;
    if (!h) {
        fail_limit(s, "memory: calloc of %llu hash slots failed", (unsigned long long)nh);
        return -1;
    }
    const uint32_t oldsize = s->hsize;
    s->hash = h;
    s->hsize = (uint32_t)nh;
    for (uint32_t k = 0; k < oldsize; k++) {
        if (old[k].node) { *hash_slot(s, old[k].key) = old[k]; }
    }
    free(old);
    if (b > s->st->peak_bytes) { s->st->peak_bytes = b; }
    return 0;
}

static int entry_less(const entry_t *a, const entry_t *b)
{
    if (a->f != b->f) { return a->f < b->f; }
    if (a->f2 != b->f2) { return a->f2 < b->f2; }
    return a->tie < b->tie;
}

static int push(search_t *s, const entry_t *e)
{
    if (s->upper > 0 && e->f >= s->upper) { return 0; }
    if (e->f == s->cur_f && e->f2 == s->cur_f2) {
        /* as small as the open list's least (the entry being expanded had
         * it): expand it next, without the heap (any order of equal f is exact) */
        uint64_t cap = s->capstack;
        if (reserve(s, (void **)&s->stack, sizeof *s->stack, &cap, s->nstack + 1, BUF_STACK) != 0) { return -1; }
        s->capstack = cap;
        s->stack[s->nstack++] = *e;
        s->st->generated++;
        return 0;
    }
    uint64_t cap = s->capheap;
    if (reserve(s, (void **)&s->heap, sizeof *s->heap, &cap, s->nheap + 1, BUF_HEAP) != 0) { return -1; }
    s->capheap = cap;
    size_t i = s->nheap++;
    while (i > 0) {
        size_t p = (i - 1) / 2;
        if (!entry_less(e, &s->heap[p])) { break; }
        s->heap[i] = s->heap[p];
        i = p;
    }
    s->heap[i] = *e;
    s->st->generated++;
    return 0;
}

static entry_t pop(search_t *s)
{
    entry_t top = s->heap[0], last = s->heap[--s->nheap];
    size_t i = 0, n = s->nheap;
    for (;;) {
        size_t c = 2 * i + 1;
        if (c >= n) { break; }
        if (c + 1 < n && entry_less(&s->heap[c + 1], &s->heap[c])) { c++; }
        if (!entry_less(&s->heap[c], &last)) { break; }
        s->heap[i] = s->heap[c];
        i = c;
    }
    if (n > 0) { s->heap[i] = last; }
    return top;
}

static int act_of(uint16_t acts, int r) { return (acts >> (3 * r)) & 7; }

/* f and tie of entry (node, k, acts): see the file comment. -1 in *tie when
 * some chosen move leads where the robot can never reach its goal. */
static void bound(const search_t *s, const node_t *u, int k, uint16_t acts, entry_t *e)
{
    const sim_map_t *m = &s->w->map;
    int64_t S = 0, M = -1;
    int idx = 0;
    for (int r = 0; r < s->n; r++) {
        const int c = u->pos[r];
        if (c == m->goal[r]) { continue; }
        const int32_t d = s->dist[r][c];
        if (idx < k) {
            int32_t dn = s->dist[r][s->nxt[c * 4 + act_of(acts, r)]];
            int32_t lb = dn >= 0 && dn < d ? dn : d;
            S += 1 + lb;
            if (lb > M) { M = lb; }
        } else {
            S += d;
            if (d - 1 > M) { M = d - 1; }
        }
        idx++;
    }
    const int64_t L = M >= 0 ? 1 + M : 0;
    if (s->objective == SIM_MAPF_SUM) {
        e->f = (int64_t)u->gsum + S;
        e->f2 = BIG * u->gcoll + u->glen + L;
    } else {
        e->f = u->glen + L;
        e->f2 = 0;
    }
    e->tie = (int32_t)S;
}

/* The child of u under the full joint action `acts` (robots at their goals
 * hold SIM_MAPF_AT_GOAL): asked of the world, then stored or improved. */
static int child(search_t *s, uint32_t ui, uint16_t acts, int away)
{
    uint8_t act[APQ_MAX_ROBOTS] = {SIM_MAPF_AT_GOAL, SIM_MAPF_AT_GOAL, SIM_MAPF_AT_GOAL, SIM_MAPF_AT_GOAL};
    uint8_t ok[APQ_MAX_ROBOTS] = {1, 1, 1, 1};
    uint16_t pos[APQ_MAX_ROBOTS] = {0, 0, 0, 0};
    for (int r = 0; r < s->n; r++) {
        act[r] = (uint8_t)act_of(acts, r);
        pos[r] = s->nodes[ui].pos[r];
    }
    sim_step_result_t res;
    sim_world_outcome(s->w, pos, act, ok, &res);
    if (s->no_collide && res.collided) { return 0; }
    uint16_t np[APQ_MAX_ROBOTS] = {0, 0, 0, 0};
    int64_t S = 0, M = 0;
    for (int r = 0; r < s->n; r++) {
        np[r] = res.next[r];
        int32_t d = s->dist[r][np[r]];
        if (d < 0) { return 0; } /* cannot happen: moves are symmetric */
        S += d;
        if (d > M) { M = d; }
    }
    const int32_t gsum = s->nodes[ui].gsum + away, glen = s->nodes[ui].glen + 1;
    const int32_t gcoll = s->nodes[ui].gcoll + (res.collided != 0);
    if (s->upper > 0 && glen + M >= s->upper) { return 0; } /* the bound: not even stored */
    const uint64_t key = key_of(np);
    hslot_t *slot = hash_slot(s, key);
    uint32_t vi;
    if (slot->node) {
        node_t *v = &s->nodes[slot->node - 1];
        if (v->closed) { return 0; }
        int better = s->objective == SIM_MAPF_SUM
                         ? gsum < v->gsum ||
                               (gsum == v->gsum && (gcoll < v->gcoll || (gcoll == v->gcoll && glen < v->glen)))
                         : glen < v->glen;
        if (!better) { return 0; }
        vi = slot->node - 1;
    } else {
        if (s->nnodes >= s->max_states) {
            fail_limit(s, "joint states: more than %llu stored", (unsigned long long)s->max_states);
            return -1;
        }
        uint64_t cap = s->capnodes;
        if (reserve(s, (void **)&s->nodes, sizeof *s->nodes, &cap, (uint64_t)s->nnodes + 1, BUF_NODES) != 0) {
            return -1;
        }
        s->capnodes = (uint32_t)cap;
        if ((uint64_t)(s->nnodes + 1) * 2 > s->hsize) {
            if (hash_grow(s) != 0) { return -1; }
            slot = hash_slot(s, key);
        }
        vi = s->nnodes++;
        slot->key = key;
        slot->node = vi + 1;
        memset(&s->nodes[vi], 0, sizeof s->nodes[vi]);
        memcpy(s->nodes[vi].pos, np, sizeof np);
        s->st->stored = s->nnodes;
    }
    node_t *v = &s->nodes[vi];
    v->gsum = gsum;
    v->glen = glen;
    v->gcoll = gcoll;
    v->parent = ui;
    v->acts = acts;
    entry_t e = {0, 0, 0, vi, 0, 0, 0};
    if (s->objective == SIM_MAPF_SUM) {
        e.f = (int64_t)gsum + S;
        e.f2 = BIG * gcoll + glen + M;
    } else {
        e.f = glen + M;
    }
    e.tie = (int32_t)S;
    return push(s, &e);
}

/* Run the search; the goal's node index, or -1 (exhausted: s->failed says
 * whether by a limit). */
static int64_t run(search_t *s)
{
    const sim_map_t *m = &s->w->map;
    uint64_t cap = s->capnodes;
    s->hsize = 1u << 12;
    s->hash = calloc(s->hsize, sizeof *s->hash);
    if (!s->hash || reserve(s, (void **)&s->nodes, sizeof *s->nodes, &cap, 1, BUF_NODES) != 0) {
        if (!s->hash) { fail_limit(s, "memory: %llu hash slots", (unsigned long long)s->hsize); }
        return -1;
    }
    s->capnodes = (uint32_t)cap;
    const uint64_t b0 = bytes_held(s->capnodes, s->hsize, s->capheap + s->capstack);
    if (b0 > s->st->peak_bytes) { s->st->peak_bytes = b0; }
    node_t *st = &s->nodes[0];
    memset(st, 0, sizeof *st);
    for (int r = 0; r < s->n; r++) { st->pos[r] = m->start[r]; }
    st->parent = NO_PARENT;
    s->nnodes = 1;
    s->st->stored = 1;
    hslot_t *slot0 = hash_slot(s, key_of(st->pos));
    slot0->key = key_of(st->pos);
    slot0->node = 1;
    entry_t e0 = {0, 0, 0, 0, 0, 0, 0};
    bound(s, st, 0, 0, &e0);
    s->cur_f = s->cur_f2 = INT64_MIN;
    if (push(s, &e0) != 0) { return -1; }
    uint64_t pops = 0;
    while (s->nstack > 0 || s->nheap > 0) {
        if (s->max_seconds > 0 && (++pops & 1023) == 0 && now_s() - s->t0 > s->max_seconds) {
            fail_limit(s, "time: more than %llu ms", (unsigned long long)(s->max_seconds * 1000));
            return -1;
        }
        entry_t e;
        if (s->nstack > 0) { e = s->stack[--s->nstack]; }
        else {
            e = pop(s);
            s->cur_f = e.f;
            s->cur_f2 = e.f2;
        }
        node_t *u = &s->nodes[e.node];
        int away = 0, who = -1;
        for (int r = 0; r < s->n; r++) {
            if (u->pos[r] != m->goal[r]) {
                if (away == e.k) { who = r; }
                away++;
            }
        }
        if (e.k == 0) {
            if (u->closed) { continue; }
            u->closed = 1;
            s->st->expanded++;
            if (away == 0) { return e.node; }
        }
        /* robot `who` chooses: one action per distinct move */
        const unsigned canon = s->canon[u->pos[who]];
        for (int a = 0; a < 4; a++) {
            if (!(canon >> a & 1)) { continue; }
            uint16_t acts = (uint16_t)(e.acts | a << (3 * who));
            if (e.k + 1 < away) {
                entry_t c = {0, 0, 0, e.node, acts, (uint8_t)(e.k + 1), 0};
                bound(s, &s->nodes[e.node], e.k + 1, acts, &c);
                if (push(s, &c) != 0) { return -1; }
            } else {
                for (int r = 0; r < s->n; r++) { /* the arrived robots' "action" */
                    if (s->nodes[e.node].pos[r] == m->goal[r]) { acts = (uint16_t)(acts | SIM_MAPF_AT_GOAL << (3 * r)); }
                }
                if (child(s, e.node, acts, away) != 0) { return -1; }
            }
        }
    }
    return -1;
}

static void search_free(search_t *s)
{
    free(s->nodes); free(s->hash); free(s->heap); free(s->stack);
    s->nodes = NULL;
    s->hash = NULL;
    s->heap = NULL;
    s->stack = NULL;
}

void sim_mapf_default_limits(sim_mapf_limits_t *lim)
{
    lim->max_states = SIM_MAPF_DEFAULT_MAX_STATES;
    lim->max_bytes = SIM_MAPF_DEFAULT_MAX_BYTES;
    lim->max_seconds = 0;
}

const char *sim_mapf_status_name(sim_mapf_status_t s)
{
    return s == SIM_MAPF_OPTIMAL ? "optimal" : s == SIM_MAPF_NONE ? "none" : "unknown";
}

/* The plan from the start to goal node gi, replayed through the world for
 * its arrivals and collisions. */
static void store_plan(const search_t *s, uint32_t gi, sim_mapf_t *out)
{
    const sim_map_t *m = &s->w->map;
    const int n = s->n;
    const int32_t len = s->nodes[gi].glen;
    out->plan_len = len;
    out->plan_collisions = s->nodes[gi].gcoll;
    out->plan_truncated = len > SIM_MAPF_PLAN_MAX;
    /* walk back: node at step k is written into plan[k] (pos) and its acts into plan[k - 1] */
    uint32_t v = gi;
    for (int32_t k = len; k >= 0; k--) {
        const node_t *nd = &s->nodes[v];
        if (k < SIM_MAPF_PLAN_MAX) {
            for (int r = 0; r < n; r++) { out->plan[k].pos[r] = nd->pos[r]; }
        }
        if (k > 0 && k - 1 < SIM_MAPF_PLAN_MAX) {
            for (int r = 0; r < n; r++) { out->plan[k - 1].act[r] = (uint8_t)act_of(nd->acts, r); }
        }
        if (k > 0) { v = nd->parent; }
    }
    for (int r = 0; r < n; r++) {
        out->plan_final[r] = s->nodes[gi].pos[r];
        out->plan_arrival[r] = m->start[r] == m->goal[r] ? 0 : -1;
    }
    const int32_t shown = len < SIM_MAPF_PLAN_MAX ? len : SIM_MAPF_PLAN_MAX;
    for (int32_t k = 0; k < shown; k++) {
        const sim_mapf_step_t *p = &out->plan[k];
        uint8_t ok[APQ_MAX_ROBOTS] = {1, 1, 1, 1};
        uint16_t pos[APQ_MAX_ROBOTS] = {0, 0, 0, 0};
        uint8_t act[APQ_MAX_ROBOTS] = {SIM_MAPF_AT_GOAL, SIM_MAPF_AT_GOAL, SIM_MAPF_AT_GOAL, SIM_MAPF_AT_GOAL};
        for (int r = 0; r < n; r++) {
            pos[r] = p->pos[r];
            act[r] = p->act[r];
        }
        sim_step_result_t res;
        sim_world_outcome(s->w, pos, act, ok, &res);
        for (int r = 0; r < n; r++) {
            if (out->plan_arrival[r] < 0 && res.next[r] == m->goal[r]) { out->plan_arrival[r] = k + 1; }
        }
    }
    if (out->plan_truncated) { /* the tail's arrivals: from the stored states */
        for (int r = 0; r < n; r++) {
            if (out->plan_arrival[r] >= 0) { continue; }
            uint32_t u = gi;
            int32_t k = len;
            while (s->nodes[u].parent != NO_PARENT && s->nodes[s->nodes[u].parent].pos[r] == m->goal[r]) {
                u = s->nodes[u].parent;
                k--;
            }
            out->plan_arrival[r] = k;
        }
    }
}

/* One search of `objective`; the status, and the goal's cost in *value. */
static sim_mapf_status_t solve_one(search_t *s, int objective, int64_t upper, sim_mapf_stats_t *st, sim_mapf_t *out)
{
    s->objective = objective;
    s->upper = upper;
    s->st = st;
    s->failed = 0;
    s->nnodes = s->capnodes = 0;
    s->nheap = s->capheap = 0;
    s->nstack = s->capstack = 0;
    s->hsize = 0;
    s->t0 = now_s();
    int64_t gi = run(s);
    sim_mapf_status_t status;
    if (gi >= 0) {
        status = SIM_MAPF_OPTIMAL;
        if (objective == SIM_MAPF_SUM) {
            out->optimal_sum = s->nodes[gi].gsum;
            store_plan(s, (uint32_t)gi, out);
        } else {
            out->optimal_makespan = s->nodes[gi].glen;
        }
    } else if (s->failed) {
        status = SIM_MAPF_UNKNOWN;
    } else if (upper > 0) {
        /* exhausted below the sum plan's length: that plan's makespan is the optimum */
        status = SIM_MAPF_OPTIMAL;
        out->optimal_makespan = (int32_t)upper;
    } else {
        status = SIM_MAPF_NONE;
    }
    st->seconds = now_s() - s->t0;
    search_free(s);
    return status;
}

/* Reverse BFS from each robot's goal over the single-agent moves. */
static int distances(const sim_world_t *w, int n, const int16_t *nxt, int32_t *dist)
{
    const sim_map_t *m = &w->map;
    const int cells = sim_map_cells(m);
    int32_t *first = calloc((size_t)cells + 1, sizeof *first), *fill = calloc((size_t)cells, sizeof *fill);
    int32_t *src = malloc(sizeof *src * 4 * (size_t)cells), *queue = malloc(sizeof *queue * (size_t)cells);
    int ok = first && fill && src && queue;
    if (ok) {
        for (int c = 0; c < cells; c++) {
            for (int a = 0; a < 4; a++) {
                if (!m->wall[c] && nxt[c * 4 + a] != c) { first[nxt[c * 4 + a] + 1]++; }
            }
        }
        for (int t = 0; t < cells; t++) { first[t + 1] += first[t]; }
        for (int c = 0; c < cells; c++) {
            for (int a = 0; a < 4; a++) {
                const int t = nxt[c * 4 + a];
                if (!m->wall[c] && t != c) { src[first[t] + fill[t]++] = c; }
            }
        }
        for (int r = 0; r < n; r++) {
            int32_t *d = dist + (size_t)r * cells;
            for (int c = 0; c < cells; c++) { d[c] = -1; }
            int head = 0, tail = 0;
            d[m->goal[r]] = 0;
            queue[tail++] = m->goal[r];
            while (head < tail) {
                const int t = queue[head++];
                for (int e = first[t]; e < first[t + 1]; e++) {
                    if (d[src[e]] < 0) {
                        d[src[e]] = d[t] + 1;
                        queue[tail++] = src[e];
                    }
                }
            }
        }
    }
    free(first); free(fill); free(src); free(queue);
    return ok ? 0 : -1;
}

int sim_mapf_solve(const sim_world_t *w, int objectives, const sim_mapf_limits_t *lim, sim_mapf_t *out, char *why,
                   int why_size)
{
    const sim_map_t *m = &w->map;
    const int n = m->num_robots, cells = sim_map_cells(m);
    memset(out, 0, offsetof(sim_mapf_t, plan));
    memset(&out->sum_stats, 0, sizeof out->sum_stats);
    memset(&out->makespan_stats, 0, sizeof out->makespan_stats);
    out->num_robots = n;
    out->sum_status = out->makespan_status = SIM_MAPF_UNKNOWN;
    out->optimal_sum = out->optimal_makespan = out->plan_len = -1;
    for (int r = 0; r < APQ_MAX_ROBOTS; r++) { out->shortest[r] = out->plan_arrival[r] = -1; }
    if (n < 2 || n > APQ_MAX_ROBOTS) {
        snprintf(why, (size_t)why_size, "%s has %d robots; the joint search takes 2 to %d", m->name, n,
                 APQ_MAX_ROBOTS);
        return -1;
    }
    sim_mapf_limits_t L;
    if (lim) { L = *lim; }
    else { sim_mapf_default_limits(&L); }
    if (L.max_states == 0) { L.max_states = SIM_MAPF_DEFAULT_MAX_STATES; }
    if (L.max_states > SIM_MAPF_MAX_STATES_CAP) { L.max_states = SIM_MAPF_MAX_STATES_CAP; }
    if (L.max_bytes == 0) { L.max_bytes = SIM_MAPF_DEFAULT_MAX_BYTES; }

    int16_t *nxt = malloc(sizeof *nxt * 4 * (size_t)cells);
    uint8_t *canon = malloc((size_t)cells);
    int32_t *dist = malloc(sizeof *dist * (size_t)n * cells);
    if (!nxt || !canon || !dist) {
        free(nxt); free(canon); free(dist);
        snprintf(out->sum_stats.limit, sizeof out->sum_stats.limit, "memory: the distance tables");
        snprintf(out->makespan_stats.limit, sizeof out->makespan_stats.limit, "memory: the distance tables");
        return 0;
    }
    for (int c = 0; c < cells; c++) {
        canon[c] = 0;
        for (int a = 0; a < 4; a++) {
            nxt[c * 4 + a] = (int16_t)sim_world_single_next(w, c, a);
            int first = 1;
            for (int b = 0; b < a; b++) { first &= nxt[c * 4 + b] != nxt[c * 4 + a]; }
            canon[c] = (uint8_t)(canon[c] | first << a);
        }
    }
    int ok = distances(w, n, nxt, dist) == 0;
    search_t s;
    memset(&s, 0, sizeof s);
    s.w = w;
    s.n = n;
    s.cells = cells;
    s.nxt = nxt;
    s.canon = canon;
    s.max_states = L.max_states;
    s.max_bytes = L.max_bytes;
    s.max_seconds = L.max_seconds;
    s.no_collide = (objectives & SIM_MAPF_NO_COLLIDE) != 0;
    int unreachable = 0;
    for (int r = 0; r < n; r++) {
        s.dist[r] = dist + (size_t)r * cells;
        if (ok) {
            out->shortest[r] = s.dist[r][m->start[r]];
            unreachable |= out->shortest[r] < 0;
        }
    }
    if (!ok) {
        snprintf(out->sum_stats.limit, sizeof out->sum_stats.limit, "memory: the distance tables");
        snprintf(out->makespan_stats.limit, sizeof out->makespan_stats.limit, "memory: the distance tables");
    } else if (unreachable) { /* some goal cannot be reached even alone */
        if (objectives & SIM_MAPF_SUM) { out->sum_status = SIM_MAPF_NONE; }
        if (objectives & SIM_MAPF_MAKESPAN) { out->makespan_status = SIM_MAPF_NONE; }
    } else {
        int64_t upper = 0;
        if (objectives & SIM_MAPF_SUM) {
            out->sum_status = solve_one(&s, SIM_MAPF_SUM, 0, &out->sum_stats, out);
            if (out->sum_status == SIM_MAPF_OPTIMAL) { upper = out->plan_len; }
        }
        if (objectives & SIM_MAPF_MAKESPAN) {
            if ((objectives & SIM_MAPF_SUM) && out->sum_status == SIM_MAPF_NONE) {
                out->makespan_status = SIM_MAPF_NONE; /* the same reachable states, none a goal */
            } else {
                out->makespan_status = solve_one(&s, SIM_MAPF_MAKESPAN, upper, &out->makespan_stats, out);
            }
        }
    }
    free(nxt); free(canon); free(dist);
    return 0;
}
