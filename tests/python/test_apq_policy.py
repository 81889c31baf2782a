"""APQ as a policy (apq_tools.apq_policy): the robot core through build/maps/<map>/libapq_policy.so, driven
through the PettingZoo environment (apq_tools.env), learns bit for bit what the batch runner learns for the
same parameters and seed: the same Q checksums, and every learning trial the same length, outcome and rewards."""
from __future__ import annotations

import csv
import json
import subprocess

import pytest

from apq_tools.apq_policy import APQAgent, APQTeam
from apq_tools.env import parallel_env
from apq_tools.repo import map_file
from conftest import REPO, SEED


def batch_run(tmp_path, map_name: str, init: str, seed: int, trials: int, extra=()) -> tuple[list[str], list[dict]]:
    out = tmp_path / f"batch-{map_name}-{init}"
    subprocess.run([str(REPO / "build/maps" / map_name / "apq_batch"), "--map", str(map_file(REPO, map_name)),
                    "--init", init, "--seeds", str(seed), "--trials", str(trials), "--jobs", "1", "--out", str(out),
                    *extra], check=True, capture_output=True, timeout=120)
    run = json.loads((out / "summary.json").read_text())["runs"][0]
    with open(out / f"{init}_s{seed}_trials.csv") as f:
        return run["q_checksums"], list(csv.DictReader(f))


def drive(env, team, seed: int, trials: int, reseed_every_trial: bool = False) -> list[dict]:
    """The learning trials through the environment's API: one reset each (seeded once), the team's answers."""
    rows = []
    for trial in range(trials):
        obs, _ = env.reset(seed=seed if trial == 0 or reseed_every_trial else None)
        actions = team.start(obs)
        steps, sums, term = 0, [0.0] * env.num_robots, False
        while actions is not None:
            obs, rewards, terms, truncs, _ = env.step(actions)
            steps += 1
            sums = [s + rewards[a] for s, a in zip(sums, env.possible_agents)]
            term = all(terms.values())
            actions = team.observe(obs, actions, rewards, terms, truncs)
        rows.append({"steps": steps, "success": int(term), "sums": sums})
    return rows


@pytest.fixture(scope="module")
def doorway3():
    """maps/multi/doorway3.map's robot build (a map of three robots: the N-robot learner, apq_multi.c)."""
    r = subprocess.run(["make", "-s", "-j2", "robot", "policy-lib", "MAP=doorway3"], cwd=REPO, capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return "doorway3"


@pytest.mark.parametrize("map_name,init,trials", [("5x5", "informed", 200), ("5x5", "uninformed", 100),
                                                   ("coord_doorway", "uninformed", 100),
                                                   ("doorway3", "informed", 40)])
def test_the_policy_learns_what_the_batch_runner_learns(tmp_path, request, map_name, init, trials):
    if map_name == "doorway3":
        request.getfixturevalue("doorway3")
    checksums, batch_rows = batch_run(tmp_path, map_name, init, SEED, trials)
    env = parallel_env(map=map_name)
    team = APQTeam(env, informed=init == "informed", seed=SEED)
    rows = drive(env, team, SEED, trials)
    assert [f"{c:08x}" for c in team.q_checksums()] == checksums
    assert team.trials_done == trials
    for ours, theirs in zip(rows, batch_rows, strict=True):
        assert ours["steps"] == int(theirs["steps"]) and ours["success"] == int(theirs["success"])
        assert ours["sums"] == [float(theirs[f"reward_sum_{r}"]) for r in range(env.num_robots)]


def test_the_comparison_can_fail(tmp_path):
    """Reseeding the world every trial is another run: other checksums (the check above can fail)."""
    checksums, _ = batch_run(tmp_path, "5x5", "informed", SEED, 50)
    env = parallel_env(map="5x5")
    team = APQTeam(env, informed=True, seed=SEED)
    drive(env, team, SEED, 50, reseed_every_trial=True)
    assert [f"{c:08x}" for c in team.q_checksums()] != checksums
    other = APQTeam(env, informed=True, seed=SEED, alpha0=0.25)  # other parameters: another Q function
    drive(env, other, SEED, 50)
    assert other.q_checksums() != team.q_checksums()


def test_apq_beside_a_learner_of_your_own_learns_and_its_greedy_policy_is_read(tmp_path):
    """APQ plays robot 0, a uniform random policy robot 1 (any learner of the user's would be driven so)."""
    import random
    env = parallel_env(map="5x5")
    apq = APQAgent(env, "robot_0", informed=False, seed=SEED)
    rng = random.Random(SEED)
    lengths = []
    for trial in range(150):
        obs, _ = env.reset(seed=SEED if trial == 0 else None)
        a0 = apq.start(obs["robot_0"])
        steps = 0
        while a0 is not None:
            actions = {"robot_0": a0, "robot_1": rng.randrange(4)}
            obs, rewards, terms, truncs, _ = env.step(actions)
            steps += 1
            a0 = apq.observe(obs, actions, rewards, terms, truncs)
        lengths.append(steps)
    st = apq.stats()
    assert st["updates"] == sum(lengths) and st["store"] == "dense" and 0 < st["used"] <= 600
    assert apq.trials_done == 150
    # an evaluation trial: no learning, no draw (the checksum stays), the greedy action of each state
    before = apq.q_checksum()
    obs, _ = env.reset(options={"deterministic": True})
    a = apq.start(obs, greedy=True)
    assert a == apq.greedy_action(obs["robot_0"]) and 0 <= a < 4
    obs, rewards, terms, truncs, _ = env.step({"robot_0": a, "robot_1": 0})
    apq.observe(obs, {"robot_0": a, "robot_1": 0}, rewards, terms, truncs)
    assert apq.q_checksum() == before and apq.trials_done == 150 and apq.stats()["updates"] == st["updates"]


def test_bad_setups_are_refused_with_a_clear_error():
    env = parallel_env(map="5x5", success=0.8)
    with pytest.raises(ValueError, match="ROM was built for success 0.9"):
        APQAgent(env)
    env = parallel_env(map="5x5")
    with pytest.raises(TypeError, match="unknown parameter"):
        APQAgent(env, gamma=0.9)
    with pytest.raises(ValueError, match="no agent 'robot_7'"):
        APQAgent(env, "robot_7")
    with pytest.raises(ValueError, match="refuses its parameters"):
        APQAgent(env, sample=0)
    with pytest.raises(FileNotFoundError, match="make policy-lib"):
        APQAgent(parallel_env(map=REPO / "tests/maps/three_5x5.map"))


def test_the_example_of_apq_beside_your_learner_runs():
    import os
    import sys
    env = dict(os.environ, PYTHONPATH=str(REPO / "host_tools"))
    r = subprocess.run([sys.executable, "examples/apq_beside_your_learner.py", "--trials", "60"], cwd=REPO, env=env,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    means = [float(line.split("mean")[1].split()[0]) for line in r.stdout.splitlines() if "mean" in line]
    assert len(means) == 10 and means[-1] < means[0]  # both learn: later trials are shorter
