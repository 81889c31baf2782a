/* apq_common.c - the exported functions both learners share (apq.c and
 * apq_multi.c; one of the two is compiled into a variant's core). */
#include "apq_common.h"

int apq_params_check(const apq_params_t *p)
{
    if (p->alpha0 <= 0 || p->alpha0 > Q16_ONE) { return APQ_ERR_PARAM; }
    if (p->epsilon0 < 0 || p->epsilon0 > Q16_ONE) { return APQ_ERR_PARAM; }
    if (p->sample_len < 1 || p->sample_len > APQ_HISTORY_LEN) { return APQ_ERR_PARAM; }
    if (p->informed > 1) { return APQ_ERR_PARAM; }
    return APQ_OK;
}

/* q16_div_round(num, den) for num >= 0, den > 0, with a 32-bit division
 * when the operands fit (the schedules' always do with the default decays):
 * one UDIV on the Cortex-M4 instead of a call to __aeabi_ldivmod, and a
 * cheaper division on x86-64. Same result. */
static inline int64_t div_round_nonneg(int64_t num, int64_t den)
{
    const int64_t n = num + den / 2;
    if (n <= (int64_t)UINT32_MAX && den <= (int64_t)UINT32_MAX) { return (int64_t)((uint32_t)n / (uint32_t)den); }
    return n / den;
}

q16_16_t apq_schedule(q16_16_t x0, uint32_t decay_trials, uint32_t trial)
{
    if (decay_trials == 0) { return x0; }
    const int64_t num = (int64_t)x0 * decay_trials, den = (int64_t)decay_trials + trial;
    return (q16_16_t)(num >= 0 ? div_round_nonneg(num, den) : q16_div_round(num, den));
}
