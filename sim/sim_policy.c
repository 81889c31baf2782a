/* sim_policy.c - the learned greedy joint policy, state by state (sim_policy.h). */
#include "sim_policy.h"

#include <stdlib.h>

#include "fnv1a.h"

int sim_policy_next_state(const sim_map_t *map, uint32_t *state)
{
    const uint32_t cells = (uint32_t)sim_map_cells(map), total = cells * cells;
    if (map->num_robots != 2) { return 0; }
    for (uint32_t s = *state + 1u; s < total; s++) {
        const uint32_t p0 = s / cells, p1 = s % cells;
        if (p0 != p1 && !map->wall[p0] && !map->wall[p1]) {
            *state = s;
            return 1;
        }
    }
    return 0;
}

int sim_policy_write(FILE *f, const sim_map_t *map, int32_t after_trial, sim_policy_fn policy, void *ctx,
                     uint32_t *hash)
{
    if (map->num_robots != 2) { return -3; }
    uint32_t n = 0;
    for (uint32_t s = UINT32_MAX; sim_policy_next_state(map, &s);) { n++; }
    /* Asked first, written after: a policy that fails half way leaves no half line. */
    char *digits = malloc(2u * (size_t)n + 1u);
    if (!digits) { return -2; }
    uint32_t h = FNV1A32_INIT, i = 0;
    for (uint32_t s = UINT32_MAX; sim_policy_next_state(map, &s); i++) {
        uint8_t a[APQ_MAX_ROBOTS] = {0};
        if (policy(ctx, s, a) != 0 || a[0] >= APQ_NUM_ACTIONS || a[1] >= APQ_NUM_ACTIONS) {
            free(digits);
            return -1;
        }
        for (int r = 0; r < 2; r++) {
            digits[2u * i + (unsigned)r] = (char)('0' + a[r]);
            h = fnv1a32_byte(h, (uint8_t)digits[2u * i + (unsigned)r]);
        }
    }
    digits[2u * n] = '\0';
    if (hash) { *hash = h; }
    int bad = fprintf(f, "after_trial %d states %u fnv1a %08x actions %s\n", (int)after_trial, (unsigned)n,
                      (unsigned)h, digits) < 0;
    bad |= fflush(f) != 0;
    free(digits);
    return bad ? -2 : 0;
}
