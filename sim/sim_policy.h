/* sim_policy.h - the learned greedy joint policy, asked state by state.
 *
 * A policy oracle answers, for a joint state s = sum_k pos[k] *
 * cells^(N-1-k) (pos0 * cells + pos1 for two robots; cells: sim_map_cells,
 * as sim_run numbers the states it visits), every robot's evaluation-mode
 * action there: what each robot answers an evaluation step
 * at s (apq_greedy_action: a best reply to the whole history of s, ties to
 * the lowest action, no draw). Two oracles give the same answers:
 *   sim_drive_greedy (sim_drive.h)    the batch path: the agents in process
 *   sim_session_policy (sim_session.h) the LCM path: a policy query step to
 *                                     the robots, over the lockstep protocol
 * Neither changes anything the robots learn with. The evaluator of the
 * learned policy (issue 16) takes either as its callback.
 *
 * sim_policy_write is the --policy-log line both runners write, so that
 * their policies can be compared byte for byte. */
#ifndef SIM_POLICY_H
#define SIM_POLICY_H

#include <stdint.h>
#include <stdio.h>

#include "apq_types.h"
#include "sim_map.h"

/* 0 with every robot's action (APQ_ACTION_N..E) in actions[0..N-1] (room
 * for APQ_MAX_ROBOTS), or -1 when there is no answer (a state off the map;
 * the LCM run ended: the session says why). joint_state: sum_k pos[k] *
 * cells^(N-1-k), pos0 * cells + pos1 for two robots; uint64_t, as four
 * robots on a large map need. The same type as sim_game_policy_fn. */
typedef int (*sim_policy_fn)(void *ctx, uint64_t joint_state, uint8_t *actions);

/* Two robots: the policy log and its joint states pos0 * cells + pos1 are
 * the two-robot ones; for a map of more robots the log is not written
 * (sim_policy_write returns -3; the caller says so) and there are no states.
 *
 * The states a policy log covers, in increasing joint state: both robots on
 * distinct free cells (sim_run_states_total of them). The next one after
 * `*state` (start with *state = UINT32_MAX): 1, or 0 after the last. */
int sim_policy_next_state(const sim_map_t *map, uint32_t *state);

/* One line: "after_trial N states K fnv1a HHHHHHHH actions D..." with, for
 * each state of sim_policy_next_state, robot 0's and robot 1's action as
 * digits 0..3 (ACTION_N..E); the hash is FNV-1a 32 of those 2K digits.
 * 0; -1 when the policy had no answer (nothing more is written); -2 when
 * the file could not be written; -3 (nothing written) for a map of more
 * than two robots. *hash (when not NULL) gets the hash. */
int sim_policy_write(FILE *f, const sim_map_t *map, int32_t after_trial, sim_policy_fn policy, void *ctx,
                     uint32_t *hash);

#endif
