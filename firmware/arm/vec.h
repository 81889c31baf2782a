/* vec.h - the core's unit vectors: recorded observations with the actions
 * and Q values the core must produce, replayed on the host and on the ARM
 * build (firmware/arm/README in firmware/README.md, tests/vectors/).
 *
 * A set is one run of two robots fed the same observation sequence (taken
 * from the simulator by apq_vecgen): per step the observation and both
 * expected actions, Q checksums of both robots at checkpoints, and chosen Q
 * values at the end. The .vec files are C macro calls, one record a line:
 *   P(informed, seed_hi, seed_lo, alpha0, alpha_decay, epsilon0, epsilon_decay, sample)
 *   O(trial, mode, flags, pos0, pos1, last0, last1, reward0, reward1, action0, action1)
 *   C(steps_done, checksum0, checksum1)
 *   Q(robot, state, own, other, value_q16_16)            (after the last step) */
#ifndef VEC_H
#define VEC_H

#include <stddef.h>
#include <stdint.h>
#include "apq.h"

_Static_assert(APQ_NUM_ROBOTS == 2, "the O, C and Q records name two robots' fields");

typedef struct {
    uint8_t informed, sample;
    uint32_t seed_hi, seed_lo, alpha_decay, epsilon_decay;
    q16_16_t alpha0, epsilon0;
} vec_params_t;

typedef struct {
    uint32_t trial;
    q16_16_t reward[APQ_NUM_ROBOTS];
    uint16_t pos[APQ_NUM_ROBOTS];
    uint8_t mode, flags, last[APQ_NUM_ROBOTS], action[APQ_NUM_ROBOTS];
} vec_obs_t;

typedef struct {
    uint32_t steps;
    uint32_t checksum[APQ_NUM_ROBOTS];
} vec_cks_t;

typedef struct {
    uint32_t state;
    q16_16_t value;
    uint8_t robot, own, other;
} vec_q_t;

typedef struct {
    const char *name;
    const vec_params_t *params;
    const vec_obs_t *obs;
    size_t n_obs;
    const vec_cks_t *cks;
    size_t n_cks;
    const vec_q_t *q;
    size_t n_q;
} vec_set_t;

extern const vec_set_t vec_sets[];
extern const size_t vec_n_sets;

/* Replay every set, writing a transcript through out(); 1 when all match. */
int vec_run_all(void (*out)(const char *line));

#endif
