/* sim_env.c - the world as an environment: episodes over sim_world_step. */
#include "sim_env.h"

#include <stdio.h>
#include <string.h>

size_t sim_env_size(void)
{
    return sizeof(sim_env_t);
}

size_t sim_env_step_size(void)
{
    return sizeof(sim_env_step_t);
}

int sim_env_init(sim_env_t *env, const char *text, size_t len, const char *file, const sim_env_params_t *p,
                 char *why, int why_size)
{
    static sim_map_t map; /* 8 KiB: off the caller's stack (not reentrant, as no caller needs) */
    sim_map_error_t err;
    memset(env, 0, sizeof *env);
    if (sim_map_parse(text, len, file, &map, &err) != SIM_MAP_OK) {
        char buf[600];
        sim_map_format_error(&err, buf, sizeof buf);
        snprintf(why, (size_t)why_size, "%s", buf);
        return 2;
    }
    if (p->step_cap < 1 || p->step_cap > 10000000u) {
        snprintf(why, (size_t)why_size, "step cap %u is outside 1..10000000", (unsigned)p->step_cap);
        return 2;
    }
    /* (the parser refuses a goal its robot cannot reach) */
    if (sim_world_init(&env->world, &map, &p->world, why, why_size) != 0) { return 2; }
    env->step_cap = p->step_cap;
    sim_env_seed(env, 1);
    sim_env_reset(env, 0, 0, NULL);
    return 0;
}

int sim_env_num_robots(const sim_env_t *env)
{
    return env->world.map.num_robots;
}

void sim_env_layout(const sim_env_t *env, int32_t *width, int32_t *height, uint16_t *start, uint16_t *goal,
                    uint8_t *wall)
{
    const sim_map_t *m = &env->world.map;
    if (width) { *width = m->width; }
    if (height) { *height = m->height; }
    for (int r = 0; r < m->num_robots; r++) {
        if (start) { start[r] = m->start[r]; }
        if (goal) { goal[r] = m->goal[r]; }
    }
    if (wall) { memcpy(wall, m->wall, (size_t)sim_map_cells(m)); }
}

void sim_env_seed(sim_env_t *env, uint64_t seed)
{
    rng_seed(&env->rng, seed);
}

void sim_env_reset(sim_env_t *env, int deterministic, uint32_t step_cap, uint16_t *pos)
{
    const sim_map_t *m = &env->world.map;
    env->steps = 0;
    env->episode_cap = step_cap ? step_cap : env->step_cap;
    env->deterministic = deterministic != 0;
    for (int r = 0; r < m->num_robots; r++) {
        env->pos[r] = m->start[r];
        if (pos) { pos[r] = m->start[r]; }
    }
}

void sim_env_step(sim_env_t *env, const uint8_t *act, sim_env_step_t *out)
{
    const sim_map_t *m = &env->world.map;
    sim_step_result_t res;
    /* the run driver's call: draws in a learning trial, none in an evaluation */
    sim_world_step(&env->world, env->pos, act, env->deterministic ? NULL : &env->rng, &res);
    env->steps++;
    memset(out, 0, sizeof *out);
    int at_goals = 1;
    for (int r = 0; r < m->num_robots; r++) {
        env->pos[r] = out->pos[r] = res.next[r];
        out->cell[r] = res.next[r];
        out->reward_q16[r] = res.reward[r];
        out->reward[r] = res.reward[r] / 65536.0;
        out->collided[r] = res.collided_robot[r];
        out->bumped[r] = res.bumped[r];
        out->failed[r] = res.failed[r];
        at_goals = at_goals && res.next[r] == m->goal[r];
    }
    out->steps = env->steps;
    out->terminated = (uint8_t)at_goals;
    out->truncated = (uint8_t)(!at_goals && env->steps >= env->episode_cap);
}
