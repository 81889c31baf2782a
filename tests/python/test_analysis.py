"""Numbers of a run: what summary.json and the tables say about known records."""
from __future__ import annotations

import numpy as np
import pytest

from apq_tools.analysis import eval_rows, summarize, trial_rows
from apq_tools.logs import read_run_log
from apq_tools.plots import moving_mean
from apq_tools.runner import derive_run_id
from synth import simple_run, summary_record, write_log

pytestmark = pytest.mark.sanitize_skip(reason="Python only (the analysis on synthetic logs)")


def analyse(tmp_path, types, msgs, init_hint=None):
    log = read_run_log(write_log(tmp_path / "run.lcmlog", msgs), types)
    return log, summarize(log, types, init_hint)


def test_finished_run(tmp_path, types):
    steps = [10] * 18 + [3, 5]
    log, run = analyse(tmp_path, types, simple_run(types, steps=steps))
    assert run["status"] == "finished" and run["message"] == ""
    assert run["trials"] == 20 and run["missing_trial_records"] == 0
    assert run["mean_trial_length"] == pytest.approx(sum(steps) / 20)
    assert run["final_mean_trial_length"] == pytest.approx(4.0)  # the last 10%: trials 19 and 20
    assert run["q_checksums"] == ["deadbeef", "00001234"]
    assert run["init"] == "informed"  # from the robot reports
    assert run["converged_trial"] == 20
    assert run["evaluations"] == 2 and run["evaluations_solved"] == 1
    assert run["params"]["alpha0"] == 0.5 and run["params"]["sample"] == 4 and run["params"]["step_cap"] == 2000
    assert trial_rows(log)[0] == [1, 10, 1, 0, 1, -10 * 2621 / 65536, (-10 * 2621 - 32768) / 65536, 10]
    assert eval_rows(log)[0] == [10, 0, 4, -1, 4, 4, 0, -1, 0, 16, 16, -1, 8, 4]
    assert eval_rows(log)[1] == [20, 1, 4, 4, 4, 4, 0, 20, 1, 4, 16, 8, 8, 4]


def test_lost_trial_records_are_reported_not_hidden(tmp_path, types):
    msgs = simple_run(types)
    del msgs[5], msgs[10]  # trials 5 and 11
    _, run = analyse(tmp_path, types, msgs)
    assert run["trials"] == 20  # the simulator's record
    assert run["missing_trial_records"] == 2  # counted against the log by the host tools
    assert "2 of 20 trial records missing" in run["message"]
    assert run["mean_trial_length"] == pytest.approx(210 / 20)  # the simulator's, over every trial


def test_log_without_summary_record_is_rebuilt_from_its_records(tmp_path, types):
    """A log of processes older than the SUMMARY record still gives every key."""
    for sub in ("a", "b"):
        (tmp_path / sub).mkdir()
    _, with_summary = analyse(tmp_path / "a", types, simple_run(types))
    _, run = analyse(tmp_path / "b", types, simple_run(types, summary=False))
    assert run["status"] == "finished"
    assert "no SUMMARY record in the log" in run["message"]
    assert set(run) == set(with_summary)
    for key in ("trials", "states_explored", "converged_trial", "mean_trial_length", "q_checksums",
                "evaluations", "evaluations_solved", "init", "optimal", "nash", "store"):
        assert run[key] == with_summary[key], key  # optimal: from the last EVAL record


def test_a_rebuilt_record_without_evaluations_has_a_null_verdict(tmp_path, types):
    """No EVAL record, no SUMMARY: the optimum is not known, and the record still fits the schema."""
    from apq_tools.summary import schema_errors
    msgs = [m for m in simple_run(types, summary=False) if type(m).__name__ != "eval_t"]
    _, run = analyse(tmp_path, types, msgs)
    assert run["optimal"] == {"sum": None, "makespan": None, "eval_cap": None, "shortest": [None, None],
                              "final_arrival": [None, None], "final_arrival_sum": None, "final_optimal": None}
    assert run["nash"] is None
    assert schema_errors({"generated_by": "test", "runs": [run]}) == []


def test_run_without_end_record_is_incomplete(tmp_path, types):
    _, run = analyse(tmp_path, types, simple_run(types, finished=False)[:-2], init_hint="uninformed")
    assert run["status"] == "incomplete"
    assert run["trials"] == 20 and run["states_explored"] == 20
    assert run["q_checksums"] == [None, None]
    assert run["init"] == "uninformed"  # no reports: the caller's hint
    assert "no report from robot 0" in run["message"]


def test_aborted_run_carries_the_simulators_reason(tmp_path, types):
    msgs = simple_run(types)
    msgs[-1].status, msgs[-1].message = types.run_t.STATUS_ABORTED, "robot 1 silent for 5.0 s"
    msgs[-2] = summary_record(types, status="aborted", message="robot 1 silent for 5.0 s")
    _, run = analyse(tmp_path, types, msgs)
    assert run["status"] == "aborted" and "robot 1 silent" in run["message"]


def test_converged_trial_is_null_when_never_reached(tmp_path, types):
    msgs = simple_run(types, summary=False)
    msgs[-1].converged_trial = -1
    _, run = analyse(tmp_path, types, msgs)
    assert run["converged_trial"] is None


def test_moving_mean():
    assert moving_mean(np.array([1, 2, 3, 4, 5]), 2).tolist() == [1.5, 2.5, 3.5, 4.5]
    assert moving_mean(np.array([7]), 1).tolist() == [7.0]


def test_run_id_is_reproducible_positive_and_differs_by_init():
    ids = {derive_run_id(seed, init) for seed in (0, 1, 2**64 - 1) for init in ("informed", "uninformed")}
    assert len(ids) == 6 and all(0 < i < 2**63 for i in ids)
    assert derive_run_id(1, "informed") == derive_run_id(1, "informed")
