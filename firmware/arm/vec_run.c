/* vec_run.c - replay the vector sets through the core; host and ARM alike.
 *
 * No printf (it would pull the heap and float formatting into the ARM
 * image): lines are built with a small decimal/hex writer. The transcript
 * is the same text on every target, so the test can compare them. */
#include "vec.h"

#include "fnv1a.h"

static apq_agent_t agents[APQ_NUM_ROBOTS];

typedef struct {
    char buf[160];
    unsigned n;
} line_t;

static void put_s(line_t *l, const char *s)
{
    while (*s && l->n + 1 < sizeof l->buf) { l->buf[l->n++] = *s++; }
    l->buf[l->n] = '\0';
}

static void put_u(line_t *l, uint32_t v)
{
    char tmp[11];
    unsigned k = 0;
    do { tmp[k++] = (char)('0' + v % 10u); v /= 10u; } while (v);
    while (k && l->n + 1 < sizeof l->buf) { l->buf[l->n++] = tmp[--k]; }
    l->buf[l->n] = '\0';
}

static void put_x(line_t *l, uint32_t v)
{
    for (int k = 7; k >= 0 && l->n + 1 < sizeof l->buf; k--) {
        l->buf[l->n++] = "0123456789abcdef"[(v >> (4 * k)) & 0xFu];
    }
    l->buf[l->n] = '\0';
}

static int run_set(const vec_set_t *set, void (*out)(const char *line))
{
    const vec_params_t *vp = set->params;
    apq_params_t p = {.alpha0 = vp->alpha0, .alpha_decay_trials = vp->alpha_decay, .epsilon0 = vp->epsilon0,
                      .epsilon_decay_trials = vp->epsilon_decay, .sample_len = vp->sample, .informed = vp->informed};
    uint64_t seed = ((uint64_t)vp->seed_hi << 32) | vp->seed_lo;
    line_t l = {.n = 0};
    for (unsigned r = 0; r < APQ_NUM_ROBOTS; r++) {
        if (apq_init(&agents[r], (uint8_t)r, &p, rng_robot_seed(seed, r)) != APQ_OK) {
            put_s(&l, set->name);
            put_s(&l, ": apq_init refused the parameters");
            out(l.buf);
            return 0;
        }
    }
    uint32_t act_ok = 0, cks_ok = 0, q_ok = 0, digest = FNV1A32_INIT;
    uint32_t first_bad = 0;
    size_t c = 0;
    for (size_t i = 0; i < set->n_obs; i++) {
        const vec_obs_t *v = &set->obs[i];
        apq_obs_t o = {.trial = v->trial, .mode = v->mode, .flags = v->flags, .pos = {v->pos[0], v->pos[1]},
                       .last_action = {v->last[0], v->last[1]}, .reward = {v->reward[0], v->reward[1]}};
        uint8_t a0 = apq_step(&agents[0], &o), a1 = apq_step(&agents[1], &o);
        digest = fnv1a32_u32le(digest, (uint32_t)a0 | (uint32_t)a1 << 8);
        if (a0 == v->action[0] && a1 == v->action[1]) {
            act_ok++;
        } else if (!first_bad) {
            first_bad = (uint32_t)i + 1;
        }
        for (; c < set->n_cks && set->cks[c].steps == i + 1; c++) {
            uint32_t k0 = apq_q_checksum(&agents[0]), k1 = apq_q_checksum(&agents[1]);
            digest = fnv1a32_u32le(fnv1a32_u32le(digest, k0), k1);
            cks_ok += k0 == set->cks[c].checksum[0] && k1 == set->cks[c].checksum[1];
        }
    }
    for (size_t i = 0; i < set->n_q; i++) {
        const vec_q_t *q = &set->q[i];
        q16_16_t got = apq_q_value(&agents[q->robot], q->state, q->own, q->other);
        digest = fnv1a32_u32le(digest, (uint32_t)got);
        q_ok += got == q->value;
    }
    int ok = act_ok == set->n_obs && cks_ok == set->n_cks && q_ok == set->n_q;
    put_s(&l, set->name);
    put_s(&l, ": actions ");
    put_u(&l, act_ok);
    put_s(&l, "/");
    put_u(&l, (uint32_t)set->n_obs);
    put_s(&l, " checksums ");
    put_u(&l, cks_ok);
    put_s(&l, "/");
    put_u(&l, (uint32_t)set->n_cks);
    put_s(&l, " q ");
    put_u(&l, q_ok);
    put_s(&l, "/");
    put_u(&l, (uint32_t)set->n_q);
    put_s(&l, " final ");
    put_x(&l, apq_q_checksum(&agents[0]));
    put_s(&l, " ");
    put_x(&l, apq_q_checksum(&agents[1]));
    put_s(&l, " digest ");
    put_x(&l, digest);
#if APQ_QSTORE_SPARSE
    /* The store's account: overflow must happen identically everywhere. */
    for (unsigned r = 0; r < APQ_NUM_ROBOTS; r++) {
        apq_store_stats_t ss;
        apq_store_stats(&agents[r], &ss);
        put_s(&l, r ? " " : " slots ");
        put_u(&l, ss.used);
        put_s(&l, "/");
        put_u(&l, ss.capacity);
        put_s(&l, " skipped ");
        put_u(&l, (uint32_t)ss.skipped_updates);
    }
#endif
    if (!ok && first_bad) {
        put_s(&l, " first_bad_step ");
        put_u(&l, first_bad);
    }
    put_s(&l, ok ? " ok" : " MISMATCH");
    out(l.buf);
    return ok;
}

int vec_run_all(void (*out)(const char *line))
{
    line_t l = {.n = 0};
    put_s(&l, "apq vectors: map " APQ_MAP_NAME " qbits ");
    put_u(&l, APQ_Q_BITS);
    put_s(&l, " agent ");
    put_u(&l, (uint32_t)sizeof(apq_agent_t));
    put_s(&l, " bytes");
#if APQ_QSTORE_SPARSE
    put_s(&l, " sparse store ");
    put_u(&l, APQ_SLOTS);
    put_s(&l, " slots");
#endif
    out(l.buf);
    int ok = 1;
    for (size_t s = 0; s < vec_n_sets; s++) { ok &= run_set(&vec_sets[s], out); }
    out(ok ? "PASS" : "FAIL");
    return ok;
}
