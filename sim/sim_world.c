/* sim_world.c - one joint step of 2 to 4 robots: success draws, wall bumps,
 * collisions, rewards. */
#include "sim_world.h"

#include <stdio.h>
#include <string.h>

#include "q16_double.h"

int sim_world_init(sim_world_t *w, const sim_map_t *map, const sim_world_params_t *p, char *why, int why_size)
{
    memset(w, 0, sizeof *w);
    if (!(p->success_prob > 0.0 && p->success_prob <= 1.0)) {
        snprintf(why, (size_t)why_size, "success probability %g is outside (0, 1]", p->success_prob);
        return -1;
    }
    if (!(p->footprint > 0.0 && p->footprint < 1.0)) {
        snprintf(why, (size_t)why_size, "footprint %g is outside (0, 1) cells", p->footprint);
        return -1;
    }
    if (!(p->reward_step < 0.0 && p->reward_collision < 0.0 && p->reward_mistime < 0.0) ||
        p->reward_step < -100 || p->reward_collision < -100 || p->reward_mistime < -100) {
        snprintf(why, (size_t)why_size, "rewards must be negative (action-penalty) and above -100");
        return -1;
    }
    if (map->num_robots < 2 || map->num_robots > APQ_MAX_ROBOTS) {
        snprintf(why, (size_t)why_size, "map %s has %d robots; 2 to %d supported", map->name, map->num_robots,
                 APQ_MAX_ROBOTS);
        return -1;
    }
    if (p->mistime_enabled && map->num_robots != 2) {
        snprintf(why, (size_t)why_size, "the mistiming penalty is defined for two robots; map %s has %d",
                 map->name, map->num_robots);
        return -1;
    }
    w->map = *map;
    w->params = *p;
    sim_collide_init(&w->col, p->footprint);
    w->success_q16 = (int32_t)q16_from_double(p->success_prob);
    w->reward_step_q16 = q16_from_double(p->reward_step);
    w->reward_collision_q16 = q16_from_double(p->reward_collision);
    w->reward_mistime_q16 = q16_from_double(p->reward_mistime);
    for (int r = 0; r < map->num_robots; r++) { w->shortest[r] = sim_map_shortest(map, r); }
    return 0;
}

/* Does the swept footprint of `move` from `cell` touch a wall or the border? */
static int blocked(const sim_world_t *w, int cell, int move)
{
    const sim_map_t *m = &w->map;
    int x = cell % m->width, y = cell / m->width;
    for (int oy = -1; oy <= 1; oy++) {
        for (int ox = -1; ox <= 1; ox++) {
            if (!w->col.box[move][oy + 1][ox + 1]) { continue; }
            int nx = x + ox, ny = y + oy;
            if (nx < 0 || ny < 0 || nx >= m->width || ny >= m->height) { return 1; }
            if (m->wall[ny * m->width + nx]) { return 1; }
        }
    }
    return 0;
}

int sim_world_single_next(const sim_world_t *w, int cell, int action)
{
    if (action < 0 || action > 3 || blocked(w, cell, action)) { return cell; }
    int n = sim_map_neighbour(&w->map, cell, action);
    return n < 0 ? cell : n;
}

void sim_world_step(const sim_world_t *w, const uint16_t *pos, const uint8_t *act, rng_t *rng,
                    sim_step_result_t *out)
{
    uint8_t success[APQ_MAX_ROBOTS] = {0};
    for (int r = 0; r < w->map.num_robots; r++) {
        success[r] = 1;
        if (rng && pos[r] != w->map.goal[r]) { success[r] = (uint8_t)rng_chance_q16(rng, w->success_q16); }
    }
    sim_world_outcome(w, pos, act, success, out);
}

void sim_world_outcome(const sim_world_t *w, const uint16_t *pos, const uint8_t *act, const uint8_t *success,
                       sim_step_result_t *out)
{
    const sim_map_t *m = &w->map;
    const int n = m->num_robots;
    int move[APQ_MAX_ROBOTS], at_goal[APQ_MAX_ROBOTS], xy[APQ_MAX_ROBOTS][2]; /* xy: x, y */
    memset(out, 0, sizeof *out);
    for (int r = 0; r < n; r++) {
        at_goal[r] = pos[r] == m->goal[r];
        xy[r][0] = pos[r] % m->width;
        xy[r][1] = pos[r] / m->width;
        move[r] = SIM_MOVE_STAY;
        if (at_goal[r] || act[r] > 3) { continue; }
        if (!success[r]) { out->failed[r] = 1; continue; }
        if (blocked(w, pos[r], act[r])) { out->bumped[r] = 1; continue; }
        move[r] = act[r];
    }
    /* Collision rounds: each judges every pair on the moves the round started
     * with, stops both robots of each touching pair, and ends the settling
     * when no move changed (at most n rounds: each stops a robot that moved). */
    for (;;) {
        uint8_t hit[APQ_MAX_ROBOTS] = {0};
        for (int i = 0; i < n; i++) {
            for (int j = i + 1; j < n; j++) {
                if (sim_collide_robots(&w->col, xy[i][0], xy[i][1], move[i], xy[j][0], xy[j][1], move[j])) {
                    hit[i] = hit[j] = 1;
                }
            }
        }
        int changed = 0;
        for (int r = 0; r < n; r++) {
            if (!hit[r]) { continue; }
            out->collided = out->collided_robot[r] = 1;
            if (move[r] != SIM_MOVE_STAY) {
                move[r] = SIM_MOVE_STAY;
                changed = 1;
            }
        }
        if (!changed) { break; }
    }
    for (int r = 0; r < n; r++) {
        int dx, dy;
        sim_move_delta(move[r], &dx, &dy);
        out->next[r] = (uint16_t)((xy[r][1] + dy) * m->width + xy[r][0] + dx);
        out->reward[r] = out->collided_robot[r] ? w->reward_collision_q16 : at_goal[r] ? 0 : w->reward_step_q16;
    }
    if (w->params.mistime_enabled && !out->collided) {
        /* two robots only (sim_world_init) */
        int arrives[2] = {!at_goal[0] && out->next[0] == m->goal[0], !at_goal[1] && out->next[1] == m->goal[1]};
        int away_after[2] = {out->next[0] != m->goal[0], out->next[1] != m->goal[1]};
        if ((arrives[0] && away_after[1]) || (arrives[1] && away_after[0])) {
            out->reward[0] = out->reward[1] = w->reward_mistime_q16;
        }
    }
}
