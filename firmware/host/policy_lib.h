/* policy_lib.h - the robot core (apq.c, or apq_multi.c on a map of 3 or 4
 * robots) as a shared library for foreign callers: build/maps/<map>/
 * libapq_policy.so, one per map like the robot (the core is compiled for
 * its map's ROM and sizes), loaded by host_tools/apq_tools/apq_policy.py
 * with ctypes.
 *
 * Plain integers and arrays only, so a caller needs no struct layout: an
 * agent is apq_policy_agent_size() bytes the caller allocates (zeroed or
 * not: apq_policy_init sets every byte it reads). The calls are the core's
 * own (apq_init, apq_step, apq_q_checksum, apq_greedy_action), so an agent
 * driven here with the observations the batch runner gives its agents
 * learns what they learn, value for value. No heap, no floating point:
 * rewards and parameters are Q16.16 as the robots receive them. */
#ifndef POLICY_LIB_H
#define POLICY_LIB_H

#include <stddef.h>
#include <stdint.h>

/* Bumped when a signature below changes; the binding checks it. */
#define APQ_POLICY_ABI 1

uint32_t apq_policy_abi(void);
size_t apq_policy_agent_size(void);
/* The map the core was built for: its robots, width, height, FNV-1a 32 of
 * the map file (APQ_MAP_HASH) and the ROM's world values (Q16.16: gamma,
 * success probability, step reward) into rom[3]. */
int apq_policy_num_robots(void);
int apq_policy_width(void);
int apq_policy_height(void);
uint32_t apq_policy_map_hash(void);
void apq_policy_rom(int32_t rom[3]);
/* APQ_STORE_DENSE, _SPARSE or _VALUES (apq.h): which store this build has. */
int apq_policy_store_kind(void);

/* Robot `robot_id`'s seed in a run of seed `run_seed`, as the robot
 * processes and the batch runner derive it (rng_robot_seed). */
uint64_t apq_policy_robot_seed(uint64_t run_seed, uint32_t robot_id);

/* apq_init with the parameters spelled out (apq_params_t): APQ_OK (0), or
 * APQ_ERR_PARAM (-1) for a robot id or a parameter out of range. */
int apq_policy_init(void *agent, uint32_t robot_id, int32_t alpha0_q16, uint32_t alpha_decay_trials,
                    int32_t epsilon0_q16, uint32_t epsilon_decay_trials, uint32_t sample_len, int informed,
                    uint64_t seed);

/* apq_step on the observation (apq_obs_t's fields; arrays of APQ_MAX_ROBOTS
 * = 4 entries, those from the map's robot count on 0): learn from it, then
 * the action (0..3), APQ_ACTION_NONE (4) after TRIAL_END or SHUTDOWN, 255
 * for an observation refused. */
int apq_policy_step(void *agent, uint32_t trial, uint32_t mode, uint32_t flags, const uint16_t *pos,
                    const uint8_t *last_action, const int32_t *reward_q16);

/* The same observation to `n` agents laid out one after the other (n *
 * apq_policy_agent_size() bytes), robot order, as the batch runner's driver
 * hands it (sim_drive_step); their actions into actions[0 .. n-1]. One call
 * a step for the whole team. */
void apq_policy_step_all(void *agents, uint32_t n, uint32_t trial, uint32_t mode, uint32_t flags,
                         const uint16_t *pos, const uint8_t *last_action, const int32_t *reward_q16,
                         uint8_t *actions);

/* The greedy action in the joint state of cells pos[] (an evaluation step's
 * answer; read-only), 255 off the map. */
int apq_policy_greedy(const void *agent, const uint16_t *pos);

/* FNV-1a 32 of the Q table, as the robots report it (q_checksum). */
uint32_t apq_policy_checksum(const void *agent);

/* The agent's account: out[0] updates, [1] store kind, [2] capacity,
 * [3] used, [4] skipped updates, [5] value capacity, [6] values used. */
void apq_policy_stats(const void *agent, uint64_t out[7]);

#endif
