"""The paper's mistiming case (Fig. 2), as a test of the learned behaviour.

With a reward of -0.15 for both robots when they reach their goals at
different steps, a robot that is one step ahead of the other should wait
for it, and the only way to wait is to bump into a wall. The batch runner
learns on maps/5x5_mistime_wall.map (walls next to the goals) and
maps/5x5_mistime_open.map (no wall near a goal) with a fixed seed, then
--greedy-json gives the greedy trajectory with one move of one robot failing
(the delayed state: the robot ahead one move from its goal, the other two
moves from its own). There the robot ahead's greedy action must be the wall
bump on the wall map and the move into its goal on the open map."""
from __future__ import annotations

import json
import subprocess

import pytest

from conftest import HOST_TOOLS, REPO, robots  # noqa: F401  (puts host_tools on sys.path)
from apq_tools.paper import experiments as ex
from apq_tools.paper import gridmaps, mistime

# the first seed and the trial count of the report's mistiming runs (docs/RESULTS.md, section 4, says so)
_CELL = ex.full_plan().mistime[(gridmaps.MISTIME_WALL, ex.PAPER_MISTIME)]
TRIALS = _CELL.trials
SEED = _CELL.seeds[0]


def learn(tmp_path, map_name: str, mistime_penalty: float | None = ex.PAPER_MISTIME) -> dict:
    out = tmp_path / map_name
    cmd = [str(REPO / "build/maps" / map_name / "apq_batch"), "--map", str(REPO / "maps" / f"{map_name}.map"),
           "--init", "informed", "--seeds", str(SEED), "--trials", str(TRIALS), "--jobs", "1", "--out", str(out),
           "--no-trial-rows", "--greedy-json"]
    if mistime_penalty is not None:
        cmd += ["--mistime", str(mistime_penalty)]
    subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=60)
    return json.loads((out / f"informed_s{SEED}_greedy.json").read_text())


def delayed_states(map_name: str, greedy: dict) -> list[mistime.Delayed]:
    m = gridmaps.load_map(REPO, map_name)
    found = mistime.classify(m, greedy)
    assert [d.delayed_robot for d in found] == list(robots())
    for d in found:
        assert d.state is not None, f"the delayed state of robot {d.delayed_robot} was not reached: {greedy}"
    return found


def test_robot_ahead_bumps_the_wall_to_wait(tmp_path):
    name = gridmaps.MISTIME_WALL
    greedy = learn(tmp_path, name)
    m = gridmaps.load_map(REPO, name)
    assert greedy["trajectories"][0]["arrival_step"] == [4, 4], "the greedy policy is not the equilibrium"
    for d in delayed_states(name, greedy):
        ahead_cell = m.cell_xy(d.state[d.ahead])
        walls = gridmaps.bump_actions(m, ahead_cell)
        assert walls, f"robot {d.ahead} at {ahead_cell} has no wall next to it: the map is wrong"
        assert d.action in walls, (f"robot {d.ahead} ahead at {ahead_cell} plays {'NSWE'[d.action]}, "
                                   f"not a bump into the wall ({[ 'NSWE'[a] for a in walls]}); EU {d.eu}")
        assert d.verdict == "bump"
        go = mistime.go_action(m, ahead_cell, m.goal[d.ahead])
        assert d.eu[d.action] > d.eu[go], "waiting should be worth more than arriving mistimed"
        assert d.arrivals[0] == d.arrivals[1], "the bump should bring them to their goals together"


def test_robot_ahead_does_not_wait_without_a_wall(tmp_path):
    name = gridmaps.MISTIME_OPEN
    greedy = learn(tmp_path, name)
    m = gridmaps.load_map(REPO, name)
    for d in delayed_states(name, greedy):
        ahead_cell = m.cell_xy(d.state[d.ahead])
        assert not gridmaps.bump_actions(m, ahead_cell), "no wall or border may be next to the robot ahead"
        assert d.verdict == "go", f"robot {d.ahead} at {ahead_cell}: {d.verdict} ({'NSWE'[d.action]}), EU {d.eu}"
        assert d.action == mistime.go_action(m, ahead_cell, m.goal[d.ahead])
        assert d.arrivals[0] != d.arrivals[1]


@pytest.mark.parametrize("penalty,expect", [(-0.15, "bump"), (-0.3, "bump"), (-0.05, "go")])
def test_waiting_threshold_of_the_delayed_state_model(penalty, expect):
    """The two-distance chain: waiting pays below R* (about -0.095 at success 0.9, gamma 0.95)."""
    v = mistime.chain_values(penalty)
    assert ("bump" if v["q_bump"] > v["q_go"] else "go") == expect
    assert -0.10 < mistime.waiting_threshold() < -0.09
    # every move succeeding: waiting costs exactly one step, -0.04 - gamma * 0.04
    assert mistime.waiting_threshold(p=1.0) == pytest.approx(-0.04 - 0.95 * 0.04, abs=1e-9)
