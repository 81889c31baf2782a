"""apq_tools.env, the C world as a PettingZoo ParallelEnv (issue 20): PettingZoo's
own API and seed tests on a two- and a three-robot map, the spaces, the
seeding, the options of the parameter table and the refusals. The
step-for-step comparison with the batch runner is
tests/integration/test_env_batch.py. Needs build/lib/libapq_world.so
(make build). Well under a second."""
from __future__ import annotations

import warnings

import numpy as np
import pytest
from gymnasium import spaces
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test

from apq_tools.env import env as aec_env
from apq_tools.env import parallel_env, world_defaults

MAPS = ["maps/5x5.map", "maps/multi/cross3_9x9.map"]


@pytest.mark.parametrize("map_file", MAPS)
def test_pettingzoo_parallel_api_test(map_file):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # PettingZoo warns about what its test finds wrong
        parallel_api_test(parallel_env(map_file), num_cycles=1000)


@pytest.mark.parametrize("map_file", MAPS)
def test_pettingzoo_parallel_seed_test(map_file):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        parallel_seed_test(lambda: parallel_env(map_file), num_cycles=500)


def test_the_aec_form_passes_pettingzoos_api_test():
    api_test(aec_env(map="maps/5x5.map"), num_cycles=200)


def test_agents_and_spaces():
    env = parallel_env("maps/multi/cross3_9x9.map")
    assert env.possible_agents == ["robot_0", "robot_1", "robot_2"]
    assert env.observation_space("robot_1") == spaces.MultiDiscrete([81, 81, 81])
    assert env.action_space("robot_2") == spaces.Discrete(4)
    assert env.action_space("robot_0") is env.action_space("robot_0") is not env.action_space("robot_1")
    assert parallel_env("maps/5x5.map", stay=True).action_space("robot_0") == spaces.Discrete(5)
    obs, infos = env.reset(seed=3)
    assert env.agents == env.possible_agents and set(infos) == set(env.agents)
    start = obs["robot_0"]
    assert list(start) == list(env.starts) and all(obs[a] is start for a in env.agents)
    assert start.dtype == np.int64
    assert list(env.state()) == list(env.starts)


def test_names_and_paths_of_maps():
    assert parallel_env("5x5").num_robots == 2
    assert parallel_env("cross4_9x9").num_robots == 4  # maps/multi/ by name
    with pytest.raises(FileNotFoundError, match="no such map file"):
        parallel_env("maps/nope.map")


def test_a_move_and_a_bump_and_the_goal_reward():
    """Every move succeeding: robot 0 of 5x5 (A, bottom left of the block) goes north; east from x=4 bumps."""
    env = parallel_env("maps/5x5.map", success=1.0)
    env.reset(seed=1)
    a0, a1 = env.possible_agents
    obs, rew, term, trunc, _ = env.step({a0: 0, a1: 3})  # N, E
    assert list(obs[a0]) == [env.starts[0] - 5, env.starts[1] + 1]
    assert rew == {a0: -2621 / 65536, a1: -2621 / 65536}  # -0.04 in Q16.16
    obs, *_ = env.step({a0: 0, a1: 3})  # robot 1 at the east border now: bumped
    assert env.outcome()["bumped"].tolist() == [False, True]
    assert not any(term.values()) and not any(trunc.values())


def test_the_episode_ends_at_the_goals_for_everyone():
    env = parallel_env("maps/5x5.map", success=1.0)
    env.reset(seed=1)
    a0, a1 = env.possible_agents
    # A at (1,3) to a at (3,1): N N E E; B at (3,3) to b at (1,1): W W N N (no collision on the way)
    plan = [(0, 2), (0, 2), (3, 0), (3, 0)]
    for k, (m0, m1) in enumerate(plan):
        obs, rew, term, trunc, _ = env.step({a0: m0, a1: m1})
        assert (term[a0], term[a1]) == ((True, True) if k == 3 else (False, False))
    assert list(obs[a0]) == list(env.goals) and env.agents == []
    with pytest.raises(RuntimeError, match="episode is over"):
        env.step({a0: 0, a1: 0})


def test_step_cap_truncates():
    env = parallel_env("maps/5x5.map", step_cap=3)
    env.reset(seed=5)
    for k in range(3):
        _, _, term, trunc, _ = env.step({a: 1 for a in env.agents})  # south: away from the goals
    assert all(trunc.values()) and not any(term.values()) and env.agents == []
    env.reset(options={"step_cap": 1})  # an episode's own cap
    _, _, _, trunc, _ = env.step({a: 1 for a in env.agents})
    assert all(trunc.values())


def trajectory(env, seed, steps=200, reseed=True):
    rng = np.random.default_rng(0)
    out = []
    if reseed:
        env.reset(seed=seed)
    else:
        env.reset()
    for _ in range(steps):
        if not env.agents:
            env.reset()
        obs, rew, *_ = env.step({a: int(rng.integers(4)) for a in env.agents})
        out.append((tuple(obs[env.possible_agents[0]]), tuple(rew.values())))
    return out


def test_seeding_is_the_worlds_generator():
    env = parallel_env("maps/5x5.map", step_cap=30)
    a = trajectory(env, 7)
    assert trajectory(env, 7) == a  # reset(seed) starts the stream again
    assert trajectory(env, 8) != a
    assert env.world_seed == 8
    # deterministic episodes draw nothing: the stream after one is where it was
    env.reset(seed=9)
    env.reset(options={"deterministic": True})
    for _ in range(5):
        env.step({x: 1 for x in env.agents})
    after_det = trajectory(env, None, reseed=False)
    assert after_det == trajectory(env, 9)
    unseeded = parallel_env("maps/5x5.map")
    unseeded.reset()
    assert isinstance(unseeded.world_seed, int)  # from the OS's entropy, and told


def test_defaults_are_the_parameter_tables():
    d = world_defaults()
    assert d == {"success": 0.9, "reward_step": -0.04, "reward_collision": -0.1, "mistime": None,
                 "footprint": 0.4, "step_cap": 2000}
    assert parallel_env("maps/5x5.map").options == d


def test_collision_reward_and_footprint_options():
    """Both robots of 5x5 step into the centre cell at once: a collision, the option's reward, nobody moves."""
    env = parallel_env("maps/5x5.map", success=1.0, reward_collision=-0.5)
    env.reset(seed=1)
    a0, a1 = env.possible_agents
    env.step({a0: 0, a1: 0})   # both north: A (1,2), B (3,2)
    obs, rew, *_ = env.step({a0: 3, a1: 2})  # A east, B west: both into (2,2)
    assert env.outcome()["collided"].tolist() == [True, True]
    assert rew[a0] == rew[a1] == -32768 / 65536
    assert list(obs[a0]) == [11, 13]


@pytest.mark.parametrize("options,message", [
    ({"success": 0.0}, "outside --success's range"),
    ({"footprint": 1.5}, "outside --footprint's range"),
    ({"reward_step": 0.1}, "outside --reward-step's range"),
    ({"step_cap": 0}, "outside --step-cap's range"),
    ({"step_cap": 2.5}, "takes an integer"),
    ({"success": "high"}, "takes a number"),
])
def test_bad_options_are_refused_with_their_names(options, message):
    with pytest.raises(ValueError, match=message):
        parallel_env("maps/5x5.map", **options)


def test_unknown_option_and_bad_actions():
    with pytest.raises(TypeError, match="unknown option.*speed"):
        parallel_env("maps/5x5.map", speed=2)
    with pytest.raises(ValueError, match="mistiming penalty is defined for two robots"):
        parallel_env("maps/multi/cross3_9x9.map", mistime=-0.15)
    env = parallel_env("maps/5x5.map")
    env.reset(seed=1)
    with pytest.raises(KeyError, match="no action for robot_1"):
        env.step({"robot_0": 0})
    with pytest.raises(ValueError, match="outside Discrete"):
        env.step({"robot_0": 0, "robot_1": 4})
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=-1)


def test_a_bad_map_is_refused_with_its_line(tmp_path):
    bad = tmp_path / "bad.map"
    bad.write_text(".A.\n.X.\n.a.\n")
    with pytest.raises(ValueError, match=r"bad\.map:2:"):
        parallel_env(bad)


def test_render_ansi():
    env = parallel_env("maps/5x5.map", render_mode="ansi")
    env.reset(seed=1)
    assert env.render().splitlines()[3] == ".A.B."
    assert parallel_env("maps/5x5.map").render() is None
