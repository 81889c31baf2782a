/* proc_params_apq.h - the parameter table's values into the robot core's
 * structs, for the programs built per map (apq_robot, apq_batch, vecgen):
 * it needs apq.h, hence apq_map_config.h, which proc_params.c must not. */
#ifndef PROC_PARAMS_APQ_H
#define PROC_PARAMS_APQ_H

#include "apq.h"
#include "proc_params.h"

/* alpha0 and epsilon0 to Q16.16 (q16_from_double), the decays,
 * the sample size, and the initialisation. */
static inline void proc_params_to_agent(const proc_values_t *v, int informed, apq_params_t *out)
{
    *out = (apq_params_t){
        .alpha0 = q16_from_double(v->v[PP_ALPHA0].real),
        .alpha_decay_trials = (uint32_t)v->v[PP_ALPHA_DECAY].i64,
        .epsilon0 = q16_from_double(v->v[PP_EPSILON0].real),
        .epsilon_decay_trials = (uint32_t)v->v[PP_EPSILON_DECAY].i64,
        .sample_len = (uint8_t)v->v[PP_SAMPLE].i64,
        .informed = (uint8_t)informed,
    };
}

/* The world values this build's ROM was made for: a proc_rom_t initializer. */
#define PROC_ROM_OF_BUILD {APQ_GAMMA_Q16, APQ_SUCCESS_Q16, APQ_REWARD_STEP_Q16}

#endif
