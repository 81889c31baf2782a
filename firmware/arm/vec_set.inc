/* vec_set.inc - turn one .vec file into the arrays of one vec_set_t.
 * Define VEC_FILE ("name.vec") and VEC_ID (a C identifier) and include. */
#define VEC_CAT_(a, b) a##b
#define VEC_CAT(a, b) VEC_CAT_(a, b)

#define P(...)
#define O(...)
#define C(...)
#define Q(...)

#undef P
#define P(inf, shi, slo, a0, ad, e0, ed, l) {.informed = inf, .seed_hi = shi, .seed_lo = slo, .alpha0 = a0, \
    .alpha_decay = ad, .epsilon0 = e0, .epsilon_decay = ed, .sample = l},
static const vec_params_t VEC_CAT(VEC_ID, _params)[] = {
#include VEC_FILE
};
#undef P
#define P(...)

#undef O
#define O(t, m, f, p0, p1, l0, l1, r0, r1, a0, a1) {t, {r0, r1}, {p0, p1}, m, f, {l0, l1}, {a0, a1}},
static const vec_obs_t VEC_CAT(VEC_ID, _obs)[] = {
#include VEC_FILE
};
#undef O
#define O(...)

#undef C
#define C(n, c0, c1) {n, {c0, c1}},
static const vec_cks_t VEC_CAT(VEC_ID, _cks)[] = {
#include VEC_FILE
};
#undef C
#define C(...)

#undef Q
#define Q(r, s, a, b, v) {s, v, r, a, b},
static const vec_q_t VEC_CAT(VEC_ID, _q)[] = {
#include VEC_FILE
};
#undef Q

#undef P
#undef O
#undef C
#undef VEC_FILE
#undef VEC_ID
