"""`python -m apq_tools compare-learners`: APQ (the robot core through the env) and independent Q-learning, their
learning curves and table, every number from the run it makes."""
from __future__ import annotations

import csv
import statistics

from conftest import tool


def test_compare_learners_writes_the_curves_and_a_table_of_the_run(tmp_path):
    trials = 200
    r = tool("compare-learners", "--maps", "5x5,coord_doorway", "--trials", trials, "--seed", 3, "--out", tmp_path,
             timeout=120)
    assert r.returncode == 0, r.stderr
    png = (tmp_path / "fig_learners.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10000
    with open(tmp_path / "learners_trials.csv") as f:
        trial_rows = list(csv.DictReader(f))
    assert len(trial_rows) == 2 * 3 * trials
    with open(tmp_path / "learners.csv") as f:
        table = {(row["map"], row["learner"]): row for row in csv.DictReader(f)}
    assert set(table) == {(m, k) for m in ("5x5", "coord_doorway") for k in ("apq-informed", "apq-uninformed", "iql")}
    k = trials // 10
    for (m, learner), row in table.items():
        steps = [int(t["steps"]) for t in trial_rows if (t["map"], t["learner"]) == (m, learner)]
        assert float(row["first_10pct_mean_steps"]) == round(statistics.mean(steps[:k]), 1)
        assert float(row["last_10pct_mean_steps"]) == round(statistics.mean(steps[-k:]), 1)
        assert int(row["successful_trials"]) == sum(int(t["success"]) for t in trial_rows
                                                    if (t["map"], t["learner"]) == (m, learner))
        assert int(row["optimal_sum"]) == {"5x5": 8, "coord_doorway": 15}[m]
        if learner != "apq-informed":  # learning from zeros: late trials are shorter than early ones
            assert float(row["last_10pct_mean_steps"]) < float(row["first_10pct_mean_steps"]), (m, learner)
    # the informed robots start from the heuristic: on the open grid their greedy pair is already optimal
    assert table[("5x5", "apq-informed")]["greedy_arrival_sum"] == "8"
    md = (tmp_path / "learners.md").read_text()
    assert "compare-learners --maps 5x5,coord_doorway" in md and md.count("\n| ") == 1 + 6


def test_compare_learners_refuses_bad_options(tmp_path):
    for args in (["--learners", "sarsa"], ["--trials", "0"], ["--maps", "nosuchmap", "--trials", "1"]):
        r = tool("compare-learners", *args, "--out", tmp_path / "out", timeout=60)
        assert r.returncode == 2, (args, r.stderr)
        assert "error" in r.stderr
    assert not (tmp_path / "out").exists()


def test_the_joint_optimum_of_two_and_of_more_robots():
    from apq_tools.learners import joint_optimum
    assert joint_optimum({"exists": True, "optimal_sum": 15, "optimal_makespan": 9, "eval_cap": 36}) == (15, 36)
    assert joint_optimum({"exists": False, "optimal_sum": -1}) == (None, None)
    # sim_mapf's (3 and 4 robots): no eval_cap, a status; the cap is 4 x the makespan as the runs' evaluations
    assert joint_optimum({"sum_status": "optimal", "optimal_sum": 27, "optimal_makespan": 11}) == (27, 44)
    assert joint_optimum({"sum_status": "unknown", "optimal_sum": -1, "optimal_makespan": -1}) == (None, None)
    assert joint_optimum(None) == (None, None)
