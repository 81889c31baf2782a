"""Hand-made LCM logs with exactly the records a test needs, written with
lcm.EventLog and the generated types (the same encoding as the C side)."""
from __future__ import annotations

import json
from pathlib import Path

import lcm

Q16 = 65536


def run_record(types, status, run_id=7, trials_done=0, **fields):
    m = types.run_t()
    m.run_id, m.status, m.message, m.map_name = run_id, status, fields.pop("message", ""), "5x5"
    m.seed, m.trials_requested, m.eval_every, m.step_cap = 3, 20, 10, 2000
    m.success_prob, m.footprint, m.states_total, m.num_robots = 0.9, 0.4, 600, 2
    m.trials_done, m.converged_trial, m.wall_seconds = trials_done, -1, 2.0
    for name, value in fields.items():
        setattr(m, name, value)
    return m


def trial_record(types, trial, steps, run_id=7, states=None):
    m = types.trial_t()
    m.run_id, m.trial, m.steps, m.success = run_id, trial, steps, True
    m.states_explored = states if states is not None else trial
    m.num_robots, m.reward_sum_q16 = 2, [-steps * 2621, -steps * 2621 - Q16 // 2, 0, 0]
    m.seq = trial * 10
    return m


def eval_record(types, after_trial, solved, converged=-1, run_id=7):
    """5x5's evaluation: solved, or robot 1 not arriving within the cap of 16 steps."""
    m = types.eval_t()
    m.run_id, m.after_trial, m.solved = run_id, after_trial, solved
    m.num_robots = 2
    m.arrival_step, m.shortest, m.final_pos = [4, 4 if solved else -1, 0, 0], [4, 4, 0, 0], [0, 0, 0, 0]
    m.converged_trial, m.solved_streak = converged, 1 if solved else 0
    m.steps, m.cap, m.arrival_sum = 4 if solved else 16, 16, 8 if solved else -1
    m.optimal_sum, m.optimal_makespan = 8, 4
    return m


def report_record(types, robot_id, checksum, init=1, run_id=7):
    m = types.robot_report_t()
    m.run_id, m.robot_id, m.init, m.q_checksum = run_id, robot_id, init, checksum
    m.alpha0_q16, m.epsilon0_q16, m.gamma_q16 = Q16 // 2, Q16 // 10, 62259
    m.alpha_decay_trials, m.epsilon_decay_trials, m.history_len, m.sample_len = 2000, 500, 8, 4
    m.store, m.store_capacity, m.store_used, m.skipped_updates, m.agent_bytes = \
        types.robot_report_t.STORE_DENSE, 625, 19, 0, 41944
    return m


def summary_record(types, run_id=7, **fields):
    """The simulator's SUMMARY record of simple_run, as sim_summary.c would
    write it (the host tools copy it; its producer is tested in C)."""
    rec = {"init": "informed", "map": "5x5", "seed": 3, "trials": 20, "states_explored": 20, "states_total": 600,
           "converged_trial": 20, "mean_trial_length": 10.5, "final_mean_trial_length": 19.5,
           "q_checksums": ["deadbeef", "00001234"],
           "store": [{"kind": "dense", "capacity": 625, "used": 19, "skipped_updates": 0, "agent_bytes": 41944}] * 2,
           "status": "finished", "message": "", "runner": "lcm",
           "run_id": run_id, "steps_total": 218, "wall_seconds": 2.0, "evaluations": 2, "evaluations_solved": 1,
           "missing_trial_records": 0,
           "dropped": {"sim": {"resends": 0, "dropped_undecodable": 0, "dropped_foreign": 0, "dropped_stale": 0,
                               "longest_wait_s": [0.0, 0.0]},
                       "robot0": {"duplicates": 0, "dropped_undecodable": 0, "dropped_foreign": 0, "dropped_stale": 0},
                       "robot1": {"duplicates": 0, "dropped_undecodable": 0, "dropped_foreign": 0, "dropped_stale": 0}},
           "log_events": None,
           "params": {"alpha0": 0.5, "alpha_decay": 2000, "epsilon0": 0.100006103515625, "epsilon_decay": 500,
                      "sample": 4, "history_len": 8, "gamma": 0.9499969482421875, "success": 0.9, "footprint": 0.4,
                      "eval_every": 10, "step_cap": 2000, "trials_requested": 20, "stop_when_converged": 0,
                      "reward_step": -0.0399932861328125, "reward_collision": -0.100006103515625,
                      "reward_mistime": 0.0},
           "log": None, "trials_csv": None, "evals_csv": None,
           "optimal": {"sum": 8, "makespan": 4, "eval_cap": 16, "shortest": [4, 4], "final_arrival": [4, 4],
                       "final_arrival_sum": 8, "final_optimal": True},
           "nash": None}
    rec.update(fields)
    m = types.summary_t()
    m.run_id, m.json = run_id, json.dumps(rec)
    return m


CHANNELS = {"run_t": "RUN", "trial_t": "TRIAL", "eval_t": "EVAL", "robot_report_t": "ROBOT",
            "summary_t": "SUMMARY"}


def write_log(path: Path, messages, prefix="APQ_") -> Path:
    """messages: generated-type instances, or (channel, bytes) pairs for raw events."""
    log = lcm.EventLog(str(path), "w", overwrite=True)
    for i, m in enumerate(messages):
        if isinstance(m, tuple):
            channel, data = m
        else:
            channel, data = prefix + CHANNELS[type(m).__name__], m.encode()
        log.write_event(1_000_000 + i * 1000, channel, data)
    log.close()
    return path


def simple_run(types, trials=20, steps=None, finished=True, run_id=7, summary=True):
    """A complete 20-trial run: trial k took `steps[k-1]` steps (default k);
    with `summary`, the simulator's SUMMARY record before its FINISHED record."""
    steps = steps or list(range(1, trials + 1))
    msgs = [run_record(types, types.run_t.STATUS_STARTED, run_id)]
    msgs += [trial_record(types, k, s, run_id) for k, s in enumerate(steps, 1)]
    msgs += [eval_record(types, 10, False, run_id=run_id), eval_record(types, 20, True, 20, run_id=run_id)]
    msgs += [report_record(types, 0, 0xDEADBEEF, run_id=run_id), report_record(types, 1, 0x1234, run_id=run_id)]
    if finished and summary:
        msgs.append(summary_record(types, run_id, trials=trials, mean_trial_length=sum(steps) / trials,
                                   final_mean_trial_length=sum(steps[-max(1, -(-trials // 10)):]) / max(1, -(-trials // 10)),
                                   steps_total=sum(steps) + 8))
    if finished:
        msgs.append(run_record(types, types.run_t.STATUS_FINISHED, run_id, trials_done=trials,
                               states_explored=trials, steps_total=sum(steps) + 8, converged_trial=20))
    return msgs
