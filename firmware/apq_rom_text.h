/* apq_rom_text.h - the one text for a robot's ROM that was built for
 * another world than the one it meets (apq_rom_values_t, apq_types.h).
 * The simulator's link (sim_link.c, which knows no parameter table) and the
 * table's proc_rom_mismatch (apq_robot, apq_batch, apq_sim), which adds how
 * to fix it, both write it here.
 *
 * Host code only: the decimals come from q16_double.h; the firmware core
 * never includes this header. */
#ifndef APQ_ROM_TEXT_H
#define APQ_ROM_TEXT_H

#include <stddef.h>
#include <stdio.h>

#include "apq_types.h"
#include "q16_double.h"

enum { APQ_ROM_NUM_VALUES = 3 };

/* The values' names, in the order of apq_rom_values_t (their summary.json
 * keys in the parameter table; test_params checks that they agree). */
static const char *const apq_rom_value_names[APQ_ROM_NUM_VALUES] = {"gamma", "success", "reward_step"};

/* How to fix one value: the make variable that rebuilds the ROM for the
 * world's value and the option (without "--") that gives the world the ROM's. */
typedef struct {
    const char *make_var, *option;
} apq_rom_fix_t;

/* 0 when `rom` and `world` agree on every value both state (0: not stated);
 * otherwise the number of differences, each described in `why` (cut to
 * `size`), joined by "; ":
 *   "the ROM was built for success 0.9 (Q16 58982) but the world has success 0.8 (Q16 52429)"
 * and with `fix` (APQ_ROM_NUM_VALUES entries, or NULL for none) followed by
 *   ": rebuild with make SUCCESS=0.8 or run with --success 0.9". */
static inline int apq_rom_mismatch_text(const apq_rom_values_t *rom, const apq_rom_values_t *world,
                                        const apq_rom_fix_t *fix, char *why, size_t size)
{
    const int32_t r[APQ_ROM_NUM_VALUES] = {rom->gamma_q16, rom->success_q16, rom->reward_step_q16};
    const int32_t w[APQ_ROM_NUM_VALUES] = {world->gamma_q16, world->success_q16, world->reward_step_q16};
    int bad = 0;
    size_t n = 0;
    why[0] = '\0';
    for (int i = 0; i < APQ_ROM_NUM_VALUES; i++) {
        if (r[i] == 0 || w[i] == 0 || r[i] == w[i]) { continue; }
        const char *name = apq_rom_value_names[i];
        char rt[32], wt[32], hint[160] = "";
        q16_text(r[i], rt, sizeof rt);
        q16_text(w[i], wt, sizeof wt);
        if (fix) {
            snprintf(hint, sizeof hint, ": rebuild with make %s=%s or run with --%s %s", fix[i].make_var, wt,
                     fix[i].option, rt);
        }
        int k = snprintf(why + n, size - n, "%sthe ROM was built for %s %s (Q16 %d) but the world has %s %s (Q16 %d)%s",
                         bad ? "; " : "", name, rt, (int)r[i], name, wt, (int)w[i], hint);
        if (k > 0) { n = (size_t)k >= size - n ? size - 1 : n + (size_t)k; }
        bad++;
    }
    return bad;
}

#endif
