"""The stochastic verdict for three and four robots (issue 17; sim/sim_game.h, sim/sim_verdict.h).

apq_batch --stochastic on maps/multi/doorway3 (three robots through one
doorway, 21,924 joint states): V* by the heuristic search, each evaluation's
policy judged exactly, summary.json valid against the schema with three-robot
arrays and the method of every number; with a state cap too small for the
search, V* and the regret are unknown (null, never a number), the values are
Monte Carlo with 95% intervals, and the record says so. Four robots on
cross4_9x9 over the cap. Over LCM (sim-run, a robot process each, policy
query steps of three positions) the verdict is the batch runner's."""
import csv
import json
import math
import os
import subprocess
import sys

import pytest

from harness import REPO, batch_bin, udp_port

from apq_tools.summary import schema_errors

MAP = "doorway3"
MAP_FILE = REPO / "maps" / "multi" / f"{MAP}.map"
PORT = 7977


@pytest.fixture(scope="module", autouse=True)
def doorway3_build():
    r = subprocess.run(["make", "-s", "-j2", f"build/maps/{MAP}/apq_batch", "build/maps/cross4_9x9/apq_batch"],
                       cwd=REPO, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]


def run_batch(out, *extra, map_name=MAP, trials=100):
    cmd = [str(batch_bin(map_name)), "--map", str(REPO / "maps" / "multi" / f"{map_name}.map"), "--init", "informed",
           "--seeds", "1", "--trials", str(trials), "--eval-every", "50", "--stochastic", "--out", str(out), *extra]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    doc = json.loads((out / "summary.json").read_text())
    assert schema_errors(doc) == []
    with open(out / "informed_s1_evals.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return doc["runs"][0], rows, r.stderr


def test_three_robots_exact(tmp_path):
    run, rows, _ = run_batch(tmp_path / "exact")
    st = run["stochastic"]
    assert st["solver"] == "search" and st["states_total"] == 29 * 28 * 27
    assert 0 < st["states_touched"] <= st["states_total"]
    # V* is the team's: below the sum of the solo values (all three meet at the doorway), and negative
    assert st["v_opt"] < 0
    assert len(st["v_policy"]["per_robot"]) == 3 and len(st["nash_epsilon"]) == 3
    assert st["v_policy"]["sum"] == pytest.approx(sum(st["v_policy"]["per_robot"]), abs=1e-12)
    assert st["regret"] == pytest.approx(st["v_opt"] - st["v_policy"]["sum"], abs=1e-12)
    assert st["regret"] > -1e-8  # V* is the optimum of the team
    assert all(e > -1e-8 for e in st["nash_epsilon"])  # a robot's own policy is one of its responses
    assert st["method"] == "exact" and st["ci95"] is None
    assert st["methods"] == {"v_opt": "exact", "v_policy": "exact", "regret": "exact",
                             "nash_epsilon": ["exact"] * 3}
    assert [int(r["after_trial"]) for r in rows] == [50, 100]
    for r in rows:
        assert r["stochastic_method"] == "exact" and int(r["policy_states"]) > 0
        assert r["regret_method"] == "exact" and [r[f"nash_method_{k}"] for k in range(3)] == ["exact"] * 3
        v = [float(r[f"v_policy_{k}"]) for k in range(3)]
        assert float(r["v_policy_sum"]) == pytest.approx(sum(v), abs=1e-12)
    last = rows[-1]
    assert float(last["regret"]) == st["regret"]
    assert [float(last[f"nash_epsilon_{k}"]) for k in range(3)] == st["nash_epsilon"]


def test_three_robots_over_the_cap(tmp_path):
    """500 states: the search (thousands) and the exact evaluation do not
    fit; V* unknown, Monte Carlo values with intervals, no regret, no
    epsilon that was not solved."""
    run, rows, err = run_batch(tmp_path / "mc", "--stochastic-max-states", "500", "--stochastic-episodes", "2000")
    assert "V* unknown" in err
    st = run["stochastic"]
    assert st["v_opt"] is None and st["regret"] is None
    assert st["states_touched"] == 500
    assert st["method"] == "monte-carlo"
    assert st["ci95"]["sum"] > 0 and len(st["ci95"]["per_robot"]) == 3
    assert st["methods"]["v_opt"] == "unknown" and st["methods"]["regret"] == "unknown"
    assert st["methods"]["v_policy"] == "monte-carlo"
    for eps, how in zip(st["nash_epsilon"], st["methods"]["nash_epsilon"]):
        assert (eps is None) == (how == "unknown") and how in ("unknown", "monte-carlo")
    assert st["converged_trial"] is None and st["evaluations_within_tolerance"] == 0
    assert "V* unknown" in run["message"]
    for r in rows:
        assert r["stochastic_method"] == "monte-carlo" and r["regret"] == "" and r["regret_method"] == "unknown"
        assert float(r["ci95_sum"]) > 0 and not math.isnan(float(r["v_policy_sum"]))


def test_four_robots_over_the_cap(tmp_path):
    """cross4_9x9 (24,690,960 joint states) with a cap of 20,000: V* and the
    best responses unknown, the values by Monte Carlo, four of each."""
    run, rows, err = run_batch(tmp_path / "four", "--stochastic-max-states", "20000", "--stochastic-episodes", "1000",
                               map_name="cross4_9x9", trials=50)
    st = run["stochastic"]
    assert st["states_total"] == 72 * 71 * 70 * 69 and st["states_touched"] == 20000
    assert st["v_opt"] is None and st["regret"] is None and st["method"] == "monte-carlo"
    assert len(st["v_policy"]["per_robot"]) == 4 and len(st["ci95"]["per_robot"]) == 4
    assert st["v_policy"]["sum"] == pytest.approx(sum(st["v_policy"]["per_robot"]), abs=1e-9)
    assert len(st["nash_epsilon"]) == 4 and len(st["methods"]["nash_epsilon"]) == 4
    for eps, how in zip(st["nash_epsilon"], st["methods"]["nash_epsilon"]):
        assert (eps is None) == (how == "unknown")
    assert [r["regret_method"] for r in rows] == ["unknown"]
    assert "nash_method_3" in rows[0]


def test_three_robots_over_lcm_give_the_batch_runners_verdict(tmp_path):
    """apq_sim asks its three robots with policy query steps (three positions each) what the batch
    runner asks its agents: the same stochastic record and columns, the same learning (checksums,
    trial rows with their seq numbers)."""
    r = subprocess.run(["make", "-s", "-j2", "robot", f"MAP={MAP}"], cwd=REPO, capture_output=True, text=True,
                       timeout=900)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    env = dict(os.environ, PYTHONPATH=str(REPO / "host_tools"))
    r = subprocess.run([sys.executable, "-m", "apq_tools", "sim-run", "--map", MAP, "--init", "both", "--trials", "100",
                        "--seed", "3", "--eval-every", "50", "--stochastic", "--port", str(udp_port(PORT)),
                        "--out", str(tmp_path / "runs"), "--log-steps-max-trials", "0"],
                       cwd=REPO, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    folder = (tmp_path / "runs" / "latest").resolve()
    doc = json.loads((folder / "summary.json").read_text())
    assert schema_errors(doc) == []
    lcm_runs = {run["init"]: run for run in doc["runs"]}
    out = tmp_path / "batch"
    subprocess.run([str(batch_bin(MAP)), "--map", str(MAP_FILE), "--init", "both", "--seeds", "3", "--trials", "100",
                    "--eval-every", "50", "--stochastic", "--out", str(out)], check=True, capture_output=True, timeout=600)
    batch_runs = {run["init"]: run for run in json.loads((out / "summary.json").read_text())["runs"]}
    assert set(lcm_runs) == set(batch_runs) == {"informed", "uninformed"}
    for init, lr in lcm_runs.items():
        br = batch_runs[init]
        assert lr["q_checksums"] == br["q_checksums"], init
        assert lr["stochastic"] == br["stochastic"], init
        assert len(lr["stochastic"]["nash_epsilon"]) == 3
        with open(folder / lr["evals_csv"], newline="") as f:
            lcm_rows = list(csv.DictReader(f))
        with open(out / f"{init}_s3_evals.csv", newline="") as f:
            batch_rows = list(csv.DictReader(f))
        cols = [c for c in lcm_rows[0] if c.startswith(("v_policy", "regret", "nash_", "stochastic", "ci95", "policy_"))]
        assert "nash_method_2" in cols and "regret_method" in cols
        assert [[row[c] for c in cols] for row in lcm_rows] == [[row[c] for c in cols] for row in batch_rows], init
        with open(folder / lr["trials_csv"], newline="") as f:
            lcm_trials = [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]
        with open(out / f"{init}_s3_trials.csv", newline="") as f:
            batch_trials = [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]
        assert lcm_trials == batch_trials, init  # seq numbers too: the query steps are numbered alike
