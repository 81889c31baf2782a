"""apq_tools.env against the batch runner (issue 20): the env driven with the
actions the robots took in an apq_batch run (its --trace) gives the same
cells, rewards, collisions and episode ends, step for step. The run's
learning trials draw from the world's generator seeded with the run seed
(sim_run_start), its evaluations draw nothing; the env seeded with the same
seed and reset before each trial (deterministic for the evaluations) must
make the same draws. A few hundred trials of 5x5 and of three robots on
maps/multi/cross3_9x9, with a step cap that truncates some trials and
non-default world options: a few seconds."""
from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "host_tools"))

from apq_tools.env import parallel_env  # noqa: E402


@pytest.fixture(scope="module")
def built_cross3():
    """cross3_9x9's batch runner (a maps/multi/ map is built by name, by no all-maps target)."""
    r = subprocess.run(["make", "-s", "-j2", "robot", "MAP=cross3_9x9"], cwd=REPO, capture_output=True, text=True,
                       timeout=900)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]


def batch_trace(tmp_path: Path, map_name: str, map_file: str, seed: int, *options: str) -> tuple[list[dict], int]:
    """The run's --trace rows, and its evaluations' step cap (the map's, from its evaluation table)."""
    trace, evals = tmp_path / f"{map_name}_s{seed}_trace.csv", tmp_path / f"{map_name}_s{seed}_evals.csv"
    r = subprocess.run([str(REPO / "build" / "maps" / map_name / "apq_batch"), "--map", map_file, "--seeds", str(seed),
                        "--jobs", "1", "--trace", str(trace), "--evals-csv", str(evals), *options],
                       cwd=REPO, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    with evals.open() as f:
        caps = {int(row["cap"]) for row in csv.DictReader(f)}
    assert len(caps) == 1, caps
    with trace.open() as f:
        return list(csv.DictReader(f)), caps.pop()


def episodes(rows: list[dict]) -> list[list[dict]]:
    """The trace's trials in run order (a new one where trial or mode changes)."""
    out: list[list[dict]] = []
    for row in rows:
        if not out or (row["trial"], row["mode"]) != (out[-1][0]["trial"], out[-1][0]["mode"]):
            out.append([])
        out[-1].append(row)
    return out


def replay(env, rows: list[dict], seed: int, eval_cap: int) -> dict:
    """Drive env with the trace's actions (the run's evaluations as deterministic episodes to the run's
    evaluation cap); assert every step; count what was seen."""
    n = env.num_robots
    agents = env.possible_agents
    seen = {"learn": 0, "eval": 0, "truncated": 0, "terminated": 0, "collided": 0, "steps": 0}
    env.reset(seed=seed)  # the run's first trial is a learning one
    for i, ep in enumerate(episodes(rows)):
        mode = ep[0]["mode"]
        if i:
            env.reset(options={"deterministic": True, "step_cap": eval_cap} if mode == "eval" else None)
        seen[mode] += 1
        for k, row in enumerate(ep):
            where = f"trial {row['trial']} ({mode}) step {row['step']}"
            assert int(row["step"]) == k + 1, where
            obs, rew, term, trunc, _ = env.step({agents[r]: int(row[f"action_{r}"]) for r in range(n)})
            want_pos = [int(row[f"pos_{r}"]) for r in range(n)]
            want_q16 = [int(row[f"reward_q16_{r}"]) for r in range(n)]
            assert list(obs[agents[0]]) == want_pos, where
            assert [rew[a] * 65536.0 for a in agents] == want_q16, where
            assert list(env.outcome()["reward_q16"]) == want_q16, where
            assert bool(env.outcome()["collided"].any()) == (row["collided"] == "1"), where
            last = k == len(ep) - 1
            assert (term[agents[0]] or trunc[agents[0]]) == last, where
            seen["collided"] += row["collided"] == "1"
            seen["steps"] += 1
        seen["terminated" if term[agents[0]] else "truncated"] += 1
    return seen


def test_5x5_replays_the_batch_run_step_for_step(tmp_path):
    seed = 11
    opts = ("--init", "uninformed", "--trials", "150", "--eval-every", "25", "--step-cap", "60")
    rows, eval_cap = batch_trace(tmp_path, "5x5", "maps/5x5.map", seed, *opts)
    seen = replay(parallel_env("maps/5x5.map", step_cap=60), rows, seed, eval_cap)
    # the run had every kind of step the comparison is about
    assert seen["learn"] == 150 and seen["eval"] == 6, seen
    assert seen["truncated"] > 0 and seen["terminated"] > 0 and seen["collided"] > 0, seen


def test_5x5_world_options_replay_too(tmp_path):
    """Collision reward, mistiming penalty and footprint off their defaults: the env takes them as the runner does."""
    seed = 4
    opts = ("--init", "informed", "--trials", "80", "--step-cap", "200", "--reward-collision", "-0.3",
            "--mistime", "-0.2", "--footprint", "0.7")
    rows, eval_cap = batch_trace(tmp_path, "5x5", "maps/5x5.map", seed, *opts)
    env = parallel_env("maps/5x5.map", step_cap=200, reward_collision=-0.3, mistime=-0.2, footprint=0.7)
    seen = replay(env, rows, seed, eval_cap)
    assert seen["learn"] == 80 and seen["steps"] == len(rows), seen
    # and the same trace on a default env differs: the comparison can fail
    with pytest.raises(AssertionError):
        replay(parallel_env("maps/5x5.map", step_cap=200), rows, seed, eval_cap)


def test_three_robots_replay_the_batch_run(built_cross3, tmp_path):
    seed = 2
    opts = ("--init", "informed", "--trials", "60", "--eval-every", "20", "--step-cap", "120")
    rows, eval_cap = batch_trace(tmp_path, "cross3_9x9", "maps/multi/cross3_9x9.map", seed, *opts)
    env = parallel_env("maps/multi/cross3_9x9.map", step_cap=120)
    assert env.num_robots == 3
    seen = replay(env, rows, seed, eval_cap)
    assert seen["learn"] == 60 and seen["eval"] == 3, seen


def test_another_seed_does_not_replay(tmp_path):
    """The check is sharp: the same actions under another seed's draws part within a few steps."""
    rows, eval_cap = batch_trace(tmp_path, "5x5", "maps/5x5.map", 11, "--init", "uninformed", "--trials", "20")
    with pytest.raises(AssertionError):
        replay(parallel_env("maps/5x5.map"), rows, 12, eval_cap)
