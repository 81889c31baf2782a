"""`make paper`'s pieces: the maps it generates, the batch runner's paper
outputs (--bins, --no-trial-rows, --greedy-json), the statistics, and the
whole pipeline on the quick plan (tiny runs) into a temporary folder."""
from __future__ import annotations

import csv
import json
import math
import subprocess

import pytest

from conftest import PY, REPO, HOST_TOOLS, robots
from apq_tools.paper import analysis as an
from apq_tools.paper import experiments as ex
from apq_tools.paper import gridmaps

BATCH = REPO / "build/maps/5x5/apq_batch"


def batch(tmp_path, *args, map_name="5x5", check=True):
    return subprocess.run([str(REPO / "build/maps" / map_name / "apq_batch"), "--map",
                           str(REPO / "maps" / f"{map_name}.map"), *map(str, args)],
                          capture_output=True, text=True, timeout=120, check=check)


# ---- maps ---------------------------------------------------------------------------------------------------

def test_committed_maps_are_what_the_generator_writes():
    assert gridmaps.check_or_write(REPO, write=False) == []


def test_scale_grids_share_the_5x5_block():
    for side in gridmaps.SCALE_SIDES:
        m = gridmaps.load_map(REPO, f"{side}x{side}")
        c = side // 2
        assert (m.width, m.height, m.walls) == (side, side, set())
        assert m.start == [(c - 1, c + 1), (c + 1, c + 1)] and m.goal == [(c + 1, c - 1), (c - 1, c - 1)]
        assert m.states_total() == side * side * (side * side - 1)


def test_dense_agent_bytes_are_apq_romgens(tmp_path):
    """The report's "a dense robot would need" (63x63: no dense robot is built) is the C build's number."""
    for name in ("5x5", "63x63"):
        info = subprocess.run([str(REPO / "build/bin/apq_romgen"), "--map", str(REPO / "maps" / f"{name}.map"),
                               "--info"], capture_output=True, text=True, check=True).stdout
        fields = dict(f.split("=", 1) for f in info.split())
        assert int(fields["agent_bytes"]) == gridmaps.load_map(REPO, name).dense_agent_bytes(), info


def test_mistime_maps_differ_only_by_walls_next_to_the_goals():
    o, w = gridmaps.load_map(REPO, gridmaps.MISTIME_OPEN), gridmaps.load_map(REPO, gridmaps.MISTIME_WALL)
    assert (o.start, o.goal) == (w.start, w.goal) and not o.walls
    for r in robots():
        # every cell one move from a goal on a shortest path has a wall next to it on the wall map only
        dist_goal, dist_start = gridmaps.distances(o, o.goal[r]), gridmaps.distances(o, o.start[r])
        cells = [c for c, d in dist_goal.items() if d == 1 and dist_start.get(c, 99) == dist_goal[o.start[r]] - 1]
        assert cells
        for c in cells:
            assert gridmaps.bump_actions(w, c) and not gridmaps.bump_actions(o, c), c
        assert gridmaps.distances(w, w.goal[r])[w.start[r]] == 4


def test_coordination_maps_make_the_robots_coordinate(tmp_path):
    """Section 7's maps: each solo path alone is shortest, together they conflict (the joint optimum exceeds
    their sum); their cells run the stochastic verdict, whose columns load_cell reads."""
    cell = ex.Cell.make("coord_bay", 200, (1, 2), stochastic=True)
    assert cell.key == "coord_bay_t200_s1-2_both_stochastic" and cell.describe() == "stochastic verdict"
    assert cell.command(REPO, tmp_path, 1)[-1] == "--stochastic"
    assert "--stochastic" not in ex.Cell.make("coord_bay", 200, (1, 2)).command(REPO, tmp_path, 1)
    assert set(ex.full_plan().coordination) == set(gridmaps.COORDINATION)
    for name in gridmaps.COORDINATION:
        cell = ex.Cell.make(name, 200, (1, 2), stochastic=True)
        ex.run_cells(REPO, tmp_path, [cell], 2, echo=lambda m: None)
        for run in ex.load_cell(tmp_path, cell):
            o, st = run.summary["optimal"], run.summary["stochastic"]
            assert o["sum"] > sum(o["shortest"]), name
            assert st["v_opt"] < 0 and len(run.stoch) == len(run.evals)
            assert (run.stoch[:, 0] == run.evals[:, 0]).all()
            assert run.stoch[-1, 1] == pytest.approx(st["regret"], abs=1e-12)
            assert list(run.stoch[-1, 2:4]) == pytest.approx(st["nash_epsilon"], abs=1e-12)


# ---- batch runner outputs --------------------------------------------------------------------------------

def test_bins_add_up_to_the_trials(tmp_path):
    out = tmp_path / "b"
    batch(tmp_path, "--init", "both", "--seeds", "2", "--trials", "1234", "--out", out, "--bins", "7", "--jobs", "1")
    doc = json.loads((out / "summary.json").read_text())
    for rec in doc["runs"]:
        stem = f"{rec['init']}_s2"
        with open(out / f"{stem}_trials.csv") as f:
            trials = list(csv.DictReader(f))
        bins = ex._read_table(out / f"{stem}_bins.csv", ex.BIN_COLUMNS)
        col = {c: bins[:, i] for i, c in enumerate(ex.BIN_COLUMNS)}
        assert col["first_trial"][0] == 1 and col["last_trial"][-1] == 1234
        assert (col["first_trial"][1:] == col["last_trial"][:-1] + 1).all()
        assert col["trials"].sum() == 1234
        steps = [int(t["steps"]) for t in trials]
        assert col["learning_steps"][-1] == sum(steps)
        assert col["states_explored"][-1] == rec["states_explored"]
        i = 4  # one bin, row by row
        lo, hi = int(col["first_trial"][i]), int(col["last_trial"][i])
        assert col["mean_steps"][i] == pytest.approx(sum(steps[lo - 1:hi]) / (hi - lo + 1))
        assert col["max_steps"][i] == max(steps[lo - 1:hi])


def test_paper_options_leave_the_runs_unchanged(tmp_path):
    plain, paper = tmp_path / "plain", tmp_path / "paper"
    a = batch(tmp_path, "--init", "both", "--seeds", "3", "--trials", "500", "--out", plain, "--jobs", "1")
    b = batch(tmp_path, "--init", "both", "--seeds", "3", "--trials", "500", "--out", paper, "--jobs", "1",
              "--bins", "20", "--no-trial-rows", "--greedy-json")
    key = lambda out: [line.split()[:8] for line in out.stdout.splitlines()]  # noqa: E731  (all but the speed)
    assert key(a) == key(b)
    assert not list(paper.glob("*_trials.csv"))
    runs = json.loads((paper / "summary.json").read_text())["runs"]
    assert all(r["trials_csv"] is None for r in runs)
    assert [r["q_checksums"] for r in runs] == [r["q_checksums"] for r in json.loads((plain / "summary.json").read_text())["runs"]]


def test_greedy_json_starts_with_the_final_evaluation(tmp_path):
    out = tmp_path / "g"
    batch(tmp_path, "--init", "both", "--seeds", "1-2", "--trials", "3000", "--out", out, "--no-trial-rows",
          "--greedy-json", "--jobs", "1")
    for rec in json.loads((out / "summary.json").read_text())["runs"]:
        stem = f"{rec['init']}_s{rec['seed']}"
        g = json.loads((out / f"{stem}_greedy.json").read_text())
        with open(out / f"{stem}_evals.csv") as f:
            last = list(csv.DictReader(f))[-1]
        traj = g["trajectories"][0]
        assert traj["delayed_robot"] is None
        if last["solved"] == "1":
            assert traj["arrival_step"] == [int(last["arrival_step_0"]), int(last["arrival_step_1"])]
            assert traj["collisions"] == 0
        # one delayed variant per robot and step of its shortest path, each with its forced failure
        assert len(g["trajectories"]) == 1 + sum(g["shortest"])
        for t in g["trajectories"][1:]:
            st = t["steps"][t["failed_step"]]
            assert st["failed"][t["delayed_robot"]] == 1
            assert st["next"][t["delayed_robot"]] == st["pos"][t["delayed_robot"]]
        for st in traj["steps"]:
            for r in robots():
                eu = st["eu"][r]
                assert eu[st["action"][r]] == max(eu)  # greedy: a best reply, lowest action on ties
                assert st["action"][r] == eu.index(max(eu))


def test_paper_options_need_an_output_folder(tmp_path):
    for opt in (["--bins", "5"], ["--no-trial-rows"], ["--greedy-json"]):
        r = batch(tmp_path, "--trials", "10", *opt, check=False)
        assert r.returncode == 2 and "--out" in r.stderr


# ---- statistics -----------------------------------------------------------------------------------------

def test_spread_keeps_runs_that_did_not_converge():
    sp = an.spread([100, 200, None, 300])
    assert sp.n == 4 and sp.reached == 3 and sp.mean is None
    assert sp.median == 250 and sp.q1 == 175 and math.isinf(sp.q3)
    assert an.fmt_quartiles(sp, 1000) == "250 [175 – > 1,000]"
    sp = an.spread([1, 2, 3, 4, 5])
    assert sp.mean == 3 and sp.ci95 == pytest.approx(2.776 * math.sqrt(2.5) / math.sqrt(5))
    assert an.spread([None, None]).median == math.inf


def test_cells_name_what_they_run():
    c = ex.Cell.make("5x5", 100, (1, 3), alpha0=0.6, success=1.0)
    assert c.key == "5x5_t100_s1-3_both_alpha00.6_g0.95-s1"
    assert c.describe() == "alpha0=0.6, success=1"
    assert c.binary(REPO) == REPO / "build/paper/rom/g0.95-s1/5x5/apq_batch"
    assert ex.Cell.make("5x5", 100, (1, 3), alpha0=0.5) == ex.Cell.make("5x5", 100, (1, 3))  # defaults drop out
    cmd = c.command(REPO, REPO / "x", 2)
    assert cmd[cmd.index("--alpha0") + 1] == "0.6" and cmd[cmd.index("--success") + 1] == "1"
    assert cmd[cmd.index("--gamma") + 1] == "0.95"  # the ROM's world, which apq_batch checks
    g = ex.Cell.make("5x5", 100, (1, 3), gamma=0.99)
    gcmd = g.command(REPO, REPO / "x", 2)
    assert gcmd[0] == str(REPO / "build/paper/rom/g0.99-s0.9/5x5/apq_batch")
    assert gcmd[gcmd.index("--gamma") + 1] == "0.99"
    full = ex.full_plan()
    assert all(c.n_seeds >= 10 for c in full.cells())  # at least ten seeds behind every number
    assert len(full.cells()) == len(set(full.cells()))


# ---- the pipeline ---------------------------------------------------------------------------------------

@pytest.mark.sanitize_skip(reason="the pipeline's Python driving the batch runners of the quick plan, whose C "
                                  "paths the integration tests run (the ROM and store variants: test_qstore, test_multi)")
def test_quick_plan_end_to_end(tmp_path):
    """`make paper-quick`: every cell of the quick plan, the figures and RESULTS.md."""
    work, docs = tmp_path / "work", tmp_path / "docs"
    env = {"PYTHONPATH": str(HOST_TOOLS), "PATH": "/usr/bin:/bin:/usr/local/bin", "HOME": str(tmp_path)}
    r = subprocess.run([PY, "-m", "apq_tools.paper", "run", "--plan", "quick", "--work", str(work), "--docs",
                        str(docs), "--jobs", "2"], cwd=REPO, capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    text = (docs / "RESULTS.md").read_text()
    commit = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
    assert commit and commit in text
    assert "quick plan" in text and "make paper-quick" in text
    for name in ("fig3a_trial_length_5x5.png", "fig3b_alpha0.png", "fig2_mistiming.png", "mistiming_penalty.png",
                 "scale.png", "states_explored.png", "trial_length_23x23.png", "map_5x5.png", "map_5x5_mistime_wall.png",
                 "coordination_regret.png", "more_robots.png", *(f"map_{m}.png" for m in gridmaps.COORDINATION)):
        path = docs / "figures" / name
        assert path.is_file() and path.stat().st_size > 10_000, name
        assert f"figures/{name}" in text
    data = json.loads((docs / "figures" / "results.json").read_text())
    assert data["provenance"]["commit"] == commit
    assert len(data["cells"]) == len(ex.quick_plan().cells())
    # report again from the same runs: the same tables
    r2 = subprocess.run([PY, "-m", "apq_tools.paper", "report", "--plan", "quick", "--work", str(work), "--docs",
                         str(tmp_path / "docs2")], cwd=REPO, capture_output=True, text=True, timeout=300, env=env)
    assert r2.returncode == 0, r2.stderr
    body = lambda t: t.split("## Setup", 1)[1]  # noqa: E731  (the header has the time)
    assert body((tmp_path / "docs2" / "RESULTS.md").read_text()) == body(text)
