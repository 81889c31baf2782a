"""Your own map, over LCM (issue 9): maps/examples/doorway.map, docs/USAGE.md's
example, a map on which the robots' single-agent shortest paths conflict
(both need the doorway at step 3), so that no pair of policies can give each
robot its solo shortest path. The informed robots still converge, to a
jointly optimal pair in which one robot yields, and sim-run's summary says
so; the batch runner agrees, and checks that the final pair is a Nash
equilibrium.

The map is not in maps/ (make build and make paper do not build it), so its
robot is built here: `make robot MAP=maps/examples/doorway.map`."""
import json
import os
import re
import subprocess

import pytest

from harness import PORT_OFFSET, REPO

EXAMPLE = REPO / "maps" / "examples" / "doorway.map"
NAME = "doorway"
PORT = 7940  # this file's LCM port (plus APQ_TEST_PORT_OFFSET)
SEED, TRIALS = 40, 2500  # an informed run that converges (at trial 2,200), checked with apq_batch first
TOOL_ENV = dict(os.environ, PYTHONPATH=str(REPO / "host_tools"))


def make(*args, cwd=REPO, timeout=900):
    return subprocess.run(["make", "-s", "--no-print-directory", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope="module")
def example(tmp_path_factory):
    """(repository with the example's robot and batch runner built, sim-run's --map argument)."""
    r = make("robot", f"MAP={EXAMPLE}")
    assert r.returncode == 0, f"make robot MAP={EXAMPLE} failed:\n{r.stdout[-2000:]}{r.stderr[-2000:]}"
    return REPO, str(EXAMPLE)


def batch(repo, *args):
    out = subprocess.run([str(repo / "build/maps" / NAME / "apq_batch"), "--map", str(EXAMPLE), *map(str, args)],
                         check=True, capture_output=True, text=True, timeout=300)
    return out.stdout


def test_informed_robots_converge_on_the_doorway_over_lcm(example, tmp_path):
    repo, map_arg = example
    out = tmp_path / "runs"
    r = subprocess.run([str(REPO / ".venv/bin/python"), "-m", "apq_tools", "sim-run", "--repo", str(repo),
                        "--map", map_arg, "--init", "informed", "--seed", str(SEED), "--trials", str(TRIALS),
                        "--port", str(PORT + PORT_OFFSET), "--out", str(out)],
                       capture_output=True, text=True, timeout=600, env=TOOL_ENV, cwd=REPO)
    assert r.returncode == 0, r.stderr[-3000:]
    folder = (out / "latest").resolve()
    run = json.loads((folder / "summary.json").read_text())["runs"][0]
    assert run["status"] == "finished" and run["runner"] == "lcm" and run["trials"] == TRIALS
    # the verdict: converged, to the joint optimum, not to the solo paths (6 + 6 = 12 is impossible here)
    o = run["optimal"]
    assert (o["sum"], o["makespan"], o["eval_cap"], o["shortest"]) == (15, 9, 36, [6, 6])
    assert run["converged_trial"] is not None and run["converged_trial"] < TRIALS
    assert o["final_optimal"] is True and o["final_arrival_sum"] == 15
    yielding = [i for i in (0, 1) if o["final_arrival"][i] > o["shortest"][i]]
    assert len(yielding) == 1 and o["final_arrival"][yielding[0]] == 9  # one robot yields three steps
    assert run["nash"] is None  # an LCM run cannot check it: no process holds both agents
    # the table says so too
    assert re.search(rf"converged at trial\s+{run['converged_trial']:,}\b", r.stdout)
    assert re.search(r"joint optimum \(arrival steps\)\s+sum 15, makespan 9 \(solo 6 \+ 6\)", r.stdout)
    assert re.search(r"final evaluation arrivals\s+\d \+ \d = 15 \(optimal\)", r.stdout)
    # the pictures of the learned policies, from a replay that gave the run's checksums
    assert "not in fig_policy" not in run["message"]
    for name in ("fig_policy.png", "fig_policy_arrows.png", "greedy.gif", "fig_evaluations.png"):
        assert (folder / name).stat().st_size > 10_000, name
    # the batch runner: the same run, and the final pair is a Nash equilibrium of the evaluation game
    line = batch(repo, "--init", "informed", "--seeds", SEED, "--trials", TRIALS, "--jobs", "1",
                 "--out", tmp_path / "batch").split()
    assert int(line[3]) == run["converged_trial"] and line[5:7] == run["q_checksums"]
    b = json.loads((tmp_path / "batch" / "summary.json").read_text())["runs"][0]
    assert b["optimal"] == o
    assert b["nash"]["final"] is True and b["nash"]["final_best_response"] == o["final_arrival"]


def test_the_readme_example_numbers(example):
    """docs/USAGE.md, "Your own map": `make sim-run MAP=maps/examples/doorway.map` (the defaults, seed 1)
    converges for both initialisations, each with one robot yielding, as docs/USAGE.md says."""
    repo, _ = example
    lines = {ln.split()[-1]: ln.split() for ln in batch(repo, "--init", "both", "--seeds", 1).splitlines()}
    assert lines["uninformed"][2:4] == ["110/110", "8450"]
    assert lines["informed"][2:4] == ["89/110", "9050"]
