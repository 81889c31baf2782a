"""From one run's records to numbers: the per-trial and evaluation tables and
the run's entry in summary.json.

The run's entry is the simulator's own: sim/sim_summary.c, the code that also
writes the batch runner's entries, publishes it on <prefix>SUMMARY at the end
of the run, and `summarize` copies it from the log. What only the reader of
the log knows is added here: how many trial records the log lacks
(missing_trial_records, with a note: UDP multicast can lose datagrams), the
log's events and damage (log_events), and the file names. A log without the
SUMMARY record (a simulator killed before its end, or a log of processes
older than the record) gets an entry rebuilt from its RUN, TRIAL, EVAL and
ROBOT records, with a note saying so."""
from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from types import ModuleType

from .logs import RunLog

Q16 = 65536.0
FINAL_DIVISOR = 10  # final_mean_trial_length: mean over the last 10% of the trials (at least one)

def _per_robot(name: str, n: int) -> list[str]:
    """A per-robot column for each of n robots: name_0, name_1, ..."""
    return [f"{name}_{r}" for r in range(n)]


def trial_columns(n: int = 2) -> list[str]:
    """The trial table's columns for a run of n robots."""
    return ["trial", "steps", "success", "collisions", "states_explored", *_per_robot("reward_sum", n), "seq"]


def eval_base_columns(n: int = 2) -> list[str]:
    """The batch runner's evaluation tables have these columns and then nash, best_response_0 and
    best_response_1 (its equilibrium check, which needs every agent: an LCM log has no such fields)."""
    return ["after_trial", "solved", *_per_robot("arrival_step", n), *_per_robot("shortest", n),
            "collisions", "converged_trial", "solved_streak", "steps", "cap", "arrival_sum", "optimal_sum",
            "optimal_makespan"]


TRIAL_COLUMNS = trial_columns(2)  # a two-robot run's
EVAL_COLUMNS = eval_base_columns(2)


# With apq_sim --stochastic (the EVAL records' stochastic_method not 0), both runners' tables end with
# these columns, written alike: numbers as C's %.17g, NaN as an empty cell (sim/sim_verdict.c).
def stochastic_columns(n: int = 2) -> list[str]:
    """Two robots: issue 16's columns; 3-4 also which method gave the regret and each epsilon
    (sim_verdict_csv_header)."""
    return [*_per_robot("v_policy", n), "v_policy_sum", "regret", *_per_robot("nash_epsilon", n),
            "stochastic_method", "ci95_sum", "policy_states",
            *(["regret_method", *_per_robot("nash_method", n)] if n > 2 else [])]


STOCHASTIC_COLUMNS = stochastic_columns(2)
STOCHASTIC_METHODS = {1: "exact", 2: "monte-carlo"}  # eval_t.STOCHASTIC_EXACT, STOCHASTIC_MONTE_CARLO


def has_stochastic(log: RunLog) -> bool:
    """Whether the run judged its evaluations in the stochastic game (apq_sim --stochastic)."""
    return any(getattr(e, "stochastic_method", 0) for e in log.evals)


def _g17(x: float) -> str:
    return "" if math.isnan(x) else "%.17g" % x


def eval_columns(log: RunLog) -> list[str]:
    n = log.num_robots
    return eval_base_columns(n) + (stochastic_columns(n) if has_stochastic(log) else [])


def _stochastic_cells(e, n: int) -> list:
    method = STOCHASTIC_METHODS.get(e.stochastic_method, "")
    # a number's method: the evaluation's, or unknown where it is NaN (sim_game.h: V* or a best response over the cap)
    methods = [("unknown" if math.isnan(x) else method) for x in (e.regret, *e.nash_epsilon[:n])] if n > 2 else []
    return [*(_g17(v) for v in e.v_policy[:n]), _g17(e.v_policy_sum), _g17(e.regret),
            *(_g17(v) for v in e.nash_epsilon[:n]), method, _g17(e.ci95_sum), e.policy_states, *methods]


def trial_rows(log: RunLog) -> list[list]:
    n = log.num_robots
    return [[t.trial, t.steps, int(t.success), t.collisions, t.states_explored,
             *(v / Q16 for v in t.reward_sum_q16[:n]), t.seq] for t in log.trials]


def eval_rows(log: RunLog) -> list[list]:
    stochastic, n = has_stochastic(log), log.num_robots
    return [[e.after_trial, int(e.solved), *e.arrival_step[:n], *e.shortest[:n],
             e.collisions, e.converged_trial, e.solved_streak, e.steps, e.cap, e.arrival_sum, e.optimal_sum,
             e.optimal_makespan, *(_stochastic_cells(e, n) if stochastic else [])] for e in log.evals]


def format_csv(columns: list[str], rows: list[list]) -> str:
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerows([columns, *rows])
    return out.getvalue()


def write_csv(path: Path, columns: list[str], rows: list[list]) -> None:
    path.write_text(format_csv(columns, rows))


def checksum_hex(report) -> str | None:
    """The robot's FNV-1a 32-bit Q-table hash (carried in an int64)."""
    return None if report is None else f"{report.q_checksum & 0xFFFFFFFF:08x}"


def init_name(types: ModuleType, code: int) -> str | None:
    return {types.robot_report_t.INIT_INFORMED: "informed",
            types.robot_report_t.INIT_UNINFORMED: "uninformed"}.get(code)


def _mean(values: list[int]) -> float | None:
    return sum(values) / len(values) if values else None


def summarize(log: RunLog, types: ModuleType, init_hint: str | None = None) -> dict:
    """One entry of summary.json's "runs" (the file paths are added by the caller).

    `init_hint` is used when no robot report says which initialisation ran
    (sim-run knows it; `analyze` guesses it from the log's file name)."""
    run = None
    if log.summary is not None:
        try:
            run = json.loads(log.summary.json)
        except ValueError:
            log.counts["undecodable"] += 1
    if run is None:
        return _rebuilt_record(log, types, init_hint)
    notes = [run["message"]] if run["message"] else []
    notes += _log_notes(log)
    recorded = sum(1 for t in log.trials if t.trial <= run["trials"])
    missing = run["trials"] - recorded
    if missing:
        notes.append(_missing_note(log, missing, run["trials"]))
    if run["init"] is None:
        run["init"] = init_hint
    run["message"] = "; ".join(notes)
    run["missing_trial_records"] = missing
    run["log_events"] = _log_events(log)
    return run


def _log_notes(log: RunLog) -> list[str]:
    notes = []
    if log.framing.skipped_bytes:
        notes.append(f"log damaged: {log.framing.skipped_bytes} corrupt bytes skipped")
    if log.framing.truncated_tail_bytes:
        notes.append(f"log ends in a truncated event ({log.framing.truncated_tail_bytes} bytes)")
    return notes


def _missing_note(log: RunLog, missing: int, trials: int) -> str:
    hint = " (lost by lcm-logger, which cannot keep up with every step's traffic on a busy machine; " \
           "--log-steps-max-trials 0 logs only the records)" if log.counts["step_messages"] else ""
    return f"{missing} of {trials} trial records missing from the log{hint}"


def _log_events(log: RunLog) -> dict:
    return {"events": log.framing.events, "skipped_bytes": log.framing.skipped_bytes,
            "truncated_tail_bytes": log.framing.truncated_tail_bytes, **dict(sorted(log.counts.items()))}


def _rebuilt_record(log: RunLog, types: ModuleType, init_hint: str | None) -> dict:
    """The entry of a log without the simulator's SUMMARY record, from the
    records it does hold (same keys; the schema checks both kinds)."""
    rec = log.ended or log.started  # the STARTED record still names the map and parameters
    notes = []
    if log.ended is None:
        status = "incomplete"
        notes.append("no APQ records in the log" if log.run_id is None else
                     "no RUN FINISHED/ABORTED record: the simulator did not finish or the log is cut short")
    elif log.ended.status == types.run_t.STATUS_FINISHED:
        status = "finished"
    else:
        status = "aborted"
        notes.append(log.ended.message or "aborted")
    if log.run_id is not None:
        notes.append("no SUMMARY record in the log: this entry is rebuilt from the log's other records")
    notes += _log_notes(log)

    trials = log.ended.trials_done if log.ended else (log.trials[-1].trial if log.trials else 0)
    recorded = sum(1 for t in log.trials if t.trial <= trials)
    missing = trials - recorded
    if missing:
        notes.append(_missing_note(log, missing, trials))
    steps = [t.steps for t in log.trials]
    last_k = max(1, -(-trials // FINAL_DIVISOR))  # ceil(trials / 10) in integers
    final_steps = [t.steps for t in log.trials if t.trial > trials - last_k]

    if log.ended:
        states_explored, converged = log.ended.states_explored, log.ended.converged_trial
        steps_total, wall = log.ended.steps_total, log.ended.wall_seconds
    else:
        states_explored = log.trials[-1].states_explored if log.trials else 0
        converged = log.evals[-1].converged_trial if log.evals else -1
        steps_total = sum(steps)
        wall = ((log.last_timestamp - log.first_timestamp) / 1e6) if log.first_timestamp is not None else 0.0

    reports = [log.reports.get(r) for r in range(log.num_robots)]
    inits = {init_name(types, r.init) for r in reports if r is not None}
    if len(inits) > 1:
        notes.append("the robots report different initialisations")
    init = inits.pop() if len(inits) == 1 else init_hint
    if log.run_id is not None:
        notes += [f"no report from robot {i}" for i, r in enumerate(reports) if r is None]

    return {
        "init": init,
        "map": _field(rec, "map_name"),
        "seed": _field(rec, "seed"),
        "trials": trials,
        "states_explored": states_explored,
        "states_total": _field(rec, "states_total"),
        "converged_trial": converged if converged is not None and converged >= 0 else None,
        "mean_trial_length": _mean(steps),
        "final_mean_trial_length": _mean(final_steps),
        "q_checksums": [checksum_hex(r) for r in reports],
        "store": [_store(types, r) for r in reports],
        "status": status,
        "runner": "lcm",
        "message": "; ".join(notes),
        "run_id": log.run_id,
        "steps_total": steps_total,
        "wall_seconds": wall,
        "evaluations": len(log.evals),
        "evaluations_solved": sum(1 for e in log.evals if e.solved),
        "missing_trial_records": missing,
        "dropped": _dropped(log, reports),
        "log_events": _log_events(log),
        "params": _params(rec, reports),
        "log": None, "trials_csv": None, "evals_csv": None,  # the caller's files
        "optimal": _optimal(log, types),
        "nash": None,  # only a runner holding both agents checks it (the batch runner)
    }


def _store(types: ModuleType, report) -> dict | None:
    """A robot's Q store account as it reported it; None when it did not (or could not tell)."""
    kinds = {types.robot_report_t.STORE_DENSE: "dense", types.robot_report_t.STORE_SPARSE: "sparse",
             types.robot_report_t.STORE_VALUES: "values"}
    if report is None or report.store not in kinds:
        return None
    store = {"kind": kinds[report.store], "capacity": report.store_capacity, "used": report.store_used,
             "skipped_updates": report.skipped_updates, "agent_bytes": report.agent_bytes}
    if report.store == types.robot_report_t.STORE_VALUES:  # as sim_summary.c writes it
        store.update(value_capacity=report.value_capacity, values_used=report.values_used)
    return store


def _steps(v: int) -> int | None:
    return v if v >= 0 else None


def _optimal(log: RunLog, types: ModuleType) -> dict:
    """The map's joint optimum and the final evaluation, as the EVAL records carry them
    (sim_summary.c's "optimal"; null where the log holds no evaluation)."""
    last = log.evals[-1] if log.evals else None
    if last is None:
        none = [None] * log.num_robots
        return {"sum": None, "makespan": None, "eval_cap": None, "shortest": none, "final_arrival": none,
                "final_arrival_sum": None, "final_optimal": None}
    return {"sum": _steps(last.optimal_sum), "makespan": _steps(last.optimal_makespan), "eval_cap": _steps(last.cap),
            "shortest": [_steps(v) for v in last.shortest[:log.num_robots]],
            "final_arrival": [_steps(v) for v in last.arrival_step[:log.num_robots]],
            "final_arrival_sum": _steps(last.arrival_sum), "final_optimal": bool(last.solved)}


def _dropped(log: RunLog, reports: list) -> dict:
    """Messages the processes themselves dropped or re-sent, as they reported."""
    sim = None
    if log.ended is not None:
        sim = {k: getattr(log.ended, k) for k in ("resends", "dropped_undecodable", "dropped_foreign", "dropped_stale")}
        sim["longest_wait_s"] = list(log.ended.longest_wait_s[:log.num_robots])  # how long each robot kept a step waiting
    out = {"sim": sim}
    for i, r in enumerate(reports):
        out[f"robot{i}"] = None if r is None else {
            k: getattr(r, k) for k in ("duplicates", "dropped_undecodable", "dropped_foreign", "dropped_stale")}
    return out


def _field(record, name: str, scale: float | None = None):
    if record is None:
        return None
    value = getattr(record, name)
    return value / scale if scale else value


def _params(rec, reports: list) -> dict:
    """Learning parameters as the robots report them, world parameters as the
    simulator does: what actually ran, not what was asked for."""
    robot = next((r for r in reports if r is not None), None)
    return {
        "alpha0": _field(robot, "alpha0_q16", Q16), "alpha_decay": _field(robot, "alpha_decay_trials"),
        "epsilon0": _field(robot, "epsilon0_q16", Q16), "epsilon_decay": _field(robot, "epsilon_decay_trials"),
        "sample": _field(robot, "sample_len"), "history_len": _field(robot, "history_len"),
        "gamma": _field(robot, "gamma_q16", Q16),
        "success": _field(rec, "success_prob"), "footprint": _field(rec, "footprint"),
        "eval_every": _field(rec, "eval_every"), "step_cap": _field(rec, "step_cap"),
        "trials_requested": _field(rec, "trials_requested"),
        "stop_when_converged": _field(rec, "stop_when_converged"),
        "reward_step": _field(rec, "reward_step_q16", Q16),
        "reward_collision": _field(rec, "reward_collision_q16", Q16),
        "reward_mistime": _field(rec, "reward_mistime_q16", Q16),
    }
