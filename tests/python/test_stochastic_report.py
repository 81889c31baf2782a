"""The stochastic verdict in the host tools' reports (issue 16): with EVAL
records that carry it (apq_sim --stochastic) the evaluations table gains its
columns (numbers as C's %.17g, NaN an empty cell: the batch runner's
formatting), the sim-run table its rows, fig_evaluations.png a regret panel;
without it all stays as it was."""
from __future__ import annotations

import csv
import math

import pytest

from apq_tools.analysis import EVAL_COLUMNS, STOCHASTIC_COLUMNS
from apq_tools.summary import LogInput, analyze_logs, format_table
from synth import simple_run, summary_record, write_log

pytestmark = pytest.mark.sanitize_skip(reason="the report's Python; apq_batch --stochastic runs in "
                                                   "integration/test_stochastic_verdict.py and test_stochastic_n.py")

REPO = __import__("pathlib").Path(__file__).resolve().parents[2]

STOCHASTIC = {"v_opt": -0.3272, "solver": "search", "states_touched": 76, "states_total": 600, "tolerance": 0.01,
              "v_policy": {"per_robot": [-0.17, -0.16], "sum": -0.33}, "regret": 0.0028, "nash_epsilon": [0.001, None],
              "method": "exact", "ci95": None, "converged_trial": 20, "evaluations_within_tolerance": 1}


def stochastic_run(types):
    msgs = simple_run(types)
    evals = [m for m in msgs if type(m).__name__ == "eval_t"]
    for e, regret, method in zip(evals, (0.5, 0.0028), (2, 1)):
        e.stochastic_method, e.v_policy, e.v_policy_sum, e.regret = method, [-0.4, -0.4, 0.0, 0.0], -0.8, regret
        e.nash_epsilon, e.ci95_sum, e.policy_states = [0.1, math.nan, 0.0, 0.0], (0.02 if method == 2 else 0.0), 0 if method == 2 else 30
    for i, m in enumerate(msgs):
        if type(m).__name__ == "summary_t":
            msgs[i] = summary_record(types, trials=20, mean_trial_length=10.5, final_mean_trial_length=19.5,
                                     steps_total=218, stochastic=STOCHASTIC)
    return msgs


def test_a_stochastic_run_gets_its_columns_rows_and_panel(tmp_path, types):
    log = write_log(tmp_path / "informed.lcmlog", stochastic_run(types))
    doc = analyze_logs([LogInput(log, "informed")], tmp_path / "out", types, REPO)
    run = doc["runs"][0]
    assert run["stochastic"] == STOCHASTIC
    rows = list(csv.reader(open(tmp_path / "out" / run["evals_csv"])))
    assert rows[0] == EVAL_COLUMNS + STOCHASTIC_COLUMNS
    assert rows[1][len(EVAL_COLUMNS):] == ["-0.40000000000000002", "-0.40000000000000002", "-0.80000000000000004",
                                            "0.5", "0.10000000000000001", "", "monte-carlo", "0.02", "0"]
    assert rows[2][-3:] == ["exact", "0", "30"]
    table = format_table(doc["runs"])
    assert "stochastic V*(start)" in table and "-0.3272 (search: 76/600 states)" in table
    assert "0.0028 (within 0.01)" in table and "0.0010 ?" in table
    assert "stochastic converged at trial" in table
    assert (tmp_path / "out" / "fig_evaluations.png").stat().st_size > 0


def test_without_it_nothing_changes(tmp_path, types):
    log = write_log(tmp_path / "informed.lcmlog", simple_run(types))
    doc = analyze_logs([LogInput(log, "informed")], tmp_path / "out", types, REPO)
    assert "stochastic" not in doc["runs"][0]
    assert next(csv.reader(open(tmp_path / "out" / doc["runs"][0]["evals_csv"]))) == EVAL_COLUMNS
    assert "stochastic" not in format_table(doc["runs"])



def test_an_unknown_optimum_is_said_so(tmp_path):
    """3-4 robots over --stochastic-max-states: V* null (apq_batch's record)."""
    import json
    import subprocess
    subprocess.run([str(REPO / "build" / "maps" / "5x5" / "apq_batch"), "--map", str(REPO / "maps" / "5x5.map"),
                    "--trials", "5", "--seeds", "1", "--init", "informed", "--out", str(tmp_path)],
                   capture_output=True, check=True)
    run = json.loads((tmp_path / "summary.json").read_text())["runs"][0]
    run["stochastic"] = dict(STOCHASTIC, v_opt=None, regret=None, states_touched=500, states_total=21924,
                             v_policy={"per_robot": [-0.1, -0.2, -0.3], "sum": -0.6}, nash_epsilon=[None, 0.01, None],
                             method="monte-carlo", ci95={"sum": 0.02, "per_robot": [0.01, 0.01, 0.01]},
                             converged_trial=None, evaluations_within_tolerance=0)
    table = format_table([run])
    assert "unknown (search: 500/21,924 states)" in table
    assert "monte-carlo (95% +-0.0200)" in table
