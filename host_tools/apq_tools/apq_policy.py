"""APQ as a policy: the robot core itself (firmware/apq.c, or apq_multi.c on a map of 3 or 4 robots) as a
Python object that acts and learns through the PettingZoo environment's API (apq_tools.env), so APQ can be put
against other learners in one environment.

    from apq_tools.env import parallel_env
    from apq_tools.apq_policy import APQTeam

    env = parallel_env(map="maps/5x5.map")
    team = APQTeam(env, informed=True, seed=1)        # one APQ learner per robot of the map
    for trial in range(200):
        obs, _ = env.reset(seed=1 if trial == 0 else None)
        actions = team.start(obs)                     # the trial's first observation: actions, nothing learned
        while actions is not None:
            obs, rewards, terms, truncs, _ = env.step(actions)
            actions = team.observe(obs, actions, rewards, terms, truncs)  # learn, then act; None at the end
    team.q_checksums()                                # what the robots would report (robot_report_t.q_checksum)

Each learner is one C agent (apq_agent_t) of the map's build, build/maps/<map>/libapq_policy.so (make build, or
make policy-lib MAP=...), called with ctypes through firmware/host/policy_lib.h: the very apq_init and apq_step
of the robot processes and the batch runner. An APQAgent plays one robot (APQAgent(env, "robot_0", ...)) beside
learners of your own on the others; it needs only what the environment gives every agent: the cells, the actions
all robots took (the dict passed to env.step) and its reward.

Bit for bit: with the batch runner's parameters and seed S, a team driven through env.reset(seed=S) (the first
reset only) and one reset per learning trial learns exactly what `apq_batch --seeds S` learns (the same Q
checksums): the batch runner's evaluation trials draw nothing from the world's generator and change nothing the
agents learn with, so the learning trials alone are the same sequence of calls (sim/sim_drive.c:
every agent's apq_step on one observation, then the world's step). tests/python/test_apq_policy.py checks it.
"""
from __future__ import annotations

import ctypes
import functools
import os
from pathlib import Path

import numpy as np

from .params import q16, q16_text
from .repo import DEFAULT_REPO, load_c_library

ABI = 1
MAX_ROBOTS = 4
MODE_LEARN, MODE_EVAL = 0, 1
FLAG_TRIAL_START, FLAG_TRIAL_END, FLAG_GOAL = 1, 2, 4
ACTION_NONE = 4
STORE_KINDS = {0: "dense", 1: "sparse", 2: "values"}
# The learning parameters and their defaults: the parameter table's (proc/proc_params.c; `make help`).
DEFAULTS = {"alpha0": 0.5, "alpha_decay": 2000, "epsilon0": 0.1, "epsilon_decay": 500, "sample": 4}


def library_path(map_name: str, repo: Path = DEFAULT_REPO) -> Path:
    """The map's policy library; APQ_POLICY_LIB overrides it."""
    return Path(os.environ.get("APQ_POLICY_LIB") or repo / "build" / "maps" / map_name / "libapq_policy.so")


@functools.lru_cache(maxsize=None)
def _lib(path: str) -> ctypes.CDLL:
    lib = load_c_library(path, "the map's policy library is built by `make build` (or `make policy-lib MAP=<map>`)")
    P, U32, I32, U64 = ctypes.c_void_p, ctypes.c_uint32, ctypes.c_int32, ctypes.c_uint64
    sigs = {
        "apq_policy_abi": (U32, []), "apq_policy_agent_size": (ctypes.c_size_t, []),
        "apq_policy_num_robots": (ctypes.c_int, []), "apq_policy_width": (ctypes.c_int, []),
        "apq_policy_height": (ctypes.c_int, []), "apq_policy_map_hash": (U32, []),
        "apq_policy_rom": (None, [P]), "apq_policy_store_kind": (ctypes.c_int, []),
        "apq_policy_robot_seed": (U64, [U64, U32]),
        "apq_policy_init": (ctypes.c_int, [P, U32, I32, U32, I32, U32, U32, ctypes.c_int, U64]),
        "apq_policy_step": (ctypes.c_int, [P, U32, U32, U32, P, P, P]),
        "apq_policy_greedy": (ctypes.c_int, [P, P]),
        "apq_policy_checksum": (U32, [P]),
        "apq_policy_stats": (None, [P, P]),
    }
    for name, (res, args) in sigs.items():
        fn = getattr(lib, name)
        fn.restype, fn.argtypes = res, args
    if lib.apq_policy_abi() != ABI:
        raise RuntimeError(f"{path}: ABI {lib.apq_policy_abi()}, apq_tools.apq_policy expects {ABI}: rebuild it "
                           f"(make build)")
    return lib


def _map_of(env) -> tuple[str, Path]:
    path = Path(env.map_path)
    return path.name[:-len(".map")] if path.name.endswith(".map") else path.name, path


def _fnv1a32(data: bytes) -> int:
    h = 0x811C9DC5
    for byte in data:
        h = ((h ^ byte) * 0x01000193) & 0xFFFFFFFF
    return h


def _robot_index(env, robot) -> int:
    if isinstance(robot, str):
        if robot not in env.possible_agents:
            raise ValueError(f"APQAgent: no agent {robot!r}; the map's are {', '.join(env.possible_agents)}")
        return env.possible_agents.index(robot)
    if not 0 <= int(robot) < env.num_robots:
        raise ValueError(f"APQAgent: robot {robot!r} is not 0..{env.num_robots - 1}")
    return int(robot)


class APQAgent:
    """One robot's APQ learner (the robot core), acting through a PettingZoo ParallelEnv of this project.

    env: an apq_tools.env environment (its map names the build: build/maps/<map>/libapq_policy.so, whose ROM must
    be the world's: the map file, and gamma, success and reward_step of equation 7's heuristic). robot: the agent
    name ("robot_0") or robot id. informed: Q initialised from the ROM heuristic (equation 6) or zeros. seed: the
    run seed the agent's own generator is derived from as the robot processes derive it (rng_robot_seed), or
    agent_seed to give that generator's seed outright. The learning parameters are the robots' options
    (alpha0, alpha_decay, epsilon0, epsilon_decay, sample), parameter table defaults."""

    def __init__(self, env, robot="robot_0", informed: bool = True, seed: int = 1, agent_seed: int | None = None,
                 repo: Path = DEFAULT_REPO, **params):
        unknown = sorted(set(params) - set(DEFAULTS))
        if unknown:
            raise TypeError(f"APQAgent: unknown parameter(s) {', '.join(unknown)}; the learner's are "
                            f"{', '.join(DEFAULTS)}")
        self.params = {**DEFAULTS, **params}
        map_name, map_path = _map_of(env)
        lib = _lib(str(library_path(map_name, repo)))
        self._lib = lib
        if lib.apq_policy_map_hash() != _fnv1a32(map_path.read_bytes()):
            raise ValueError(f"APQAgent: {library_path(map_name, repo)} was built for another {map_name}.map than "
                             f"{map_path} (make build)")
        rom = (ctypes.c_int32 * 3)()
        lib.apq_policy_rom(rom)
        world = (0, q16(env.options["success"]), q16(env.options["reward_step"]))
        if rom[1] != world[1] or rom[2] != world[2]:
            raise ValueError(f"APQAgent: the core's ROM was built for success {q16_text(rom[1])} and reward_step "
                             f"{q16_text(rom[2])} (Q16 {rom[1]}, {rom[2]}), the environment has "
                             f"{env.options['success']:g} and {env.options['reward_step']:g}: rebuild with make "
                             f"SUCCESS=... REWARD_STEP=... or make the environment so")
        if lib.apq_policy_num_robots() != env.num_robots:
            raise ValueError(f"APQAgent: the core is built for {lib.apq_policy_num_robots()} robots, the map has "
                             f"{env.num_robots}")
        self.robot_id = _robot_index(env, robot)
        self.name = env.possible_agents[self.robot_id]
        self.agents = list(env.possible_agents)
        self.num_robots = env.num_robots
        self.informed = bool(informed)
        self.gamma = rom[0] / 65536
        self.seed = agent_seed if agent_seed is not None else lib.apq_policy_robot_seed(seed, self.robot_id)
        self._agent = ctypes.create_string_buffer(lib.apq_policy_agent_size())
        p = self.params
        for key in ("alpha_decay", "epsilon_decay", "sample"):
            if isinstance(p[key], bool) or not isinstance(p[key], (int, np.integer)) or p[key] < 0:
                raise ValueError(f"APQAgent: {key}={p[key]!r}: a non-negative integer")
        if lib.apq_policy_init(self._agent, self.robot_id, q16(p["alpha0"]), int(p["alpha_decay"]),
                               q16(p["epsilon0"]), int(p["epsilon_decay"]), int(p["sample"]), self.informed,
                               self.seed) != 0:
            raise ValueError(f"APQAgent: the core refuses its parameters {p} (alpha0 in (0, 1], epsilon0 in "
                             f"[0, 1], sample 1..8)")
        self.trials_done = 0        # learning trials completed: the schedules' t
        self.mode = MODE_LEARN
        self._pos = (ctypes.c_uint16 * MAX_ROBOTS)()
        self._last = (ctypes.c_uint8 * MAX_ROBOTS)()
        self._reward = (ctypes.c_int32 * MAX_ROBOTS)()

    def _call(self, flags: int, cells) -> int:
        for r in range(self.num_robots):
            self._pos[r] = int(cells[r])
        a = self._lib.apq_policy_step(self._agent, self.trials_done, self.mode, flags, self._pos, self._last,
                                      self._reward)
        if a == 255:
            raise ValueError(f"APQAgent: the core refused the observation {list(cells)} (a cell off the map?)")
        return a

    def start(self, observation, greedy: bool = False) -> int:
        """The trial's first observation (env.reset's, this agent's or any agent's: every agent sees every
        cell): the action, nothing learned. greedy: an evaluation trial (no exploration, no learning, no random
        draw; the runs' evaluations), to pair with env.reset(options={"deterministic": True})."""
        self.mode = MODE_EVAL if greedy else MODE_LEARN
        for r in range(MAX_ROBOTS):
            self._last[r] = 0
            self._reward[r] = 0
        return self._call(FLAG_TRIAL_START, _cells(observation, self.name))

    def observe(self, observation, actions: dict, rewards: dict, terminated, truncated) -> int | None:
        """After env.step(actions): learn from the step (a learning trial), then the next action; None when
        the trial ended (terminated: every robot at its goal; truncated: the step cap), when the agent learned
        from its last step. actions: what every robot did (the dict given to env.step; a stay, 4, counts as N
        as the simulator records it); rewards, terminated, truncated: env.step's dicts (or one value)."""
        for r, name in enumerate(self.agents):
            a = int(actions[name])
            self._last[r] = a if 0 <= a < 4 else 0
        for r, name in enumerate(self.agents):  # the learner reads its own; the others' as the simulator sends them
            if not isinstance(rewards, dict) or name in rewards:
                self._reward[r] = q16(_of(rewards, name))
        term, trunc = bool(_of(terminated, self.name)), bool(_of(truncated, self.name))
        flags = (FLAG_TRIAL_END | FLAG_GOAL) if term else FLAG_TRIAL_END if trunc else 0
        a = self._call(flags, _cells(observation, self.name))
        if flags:
            if self.mode == MODE_LEARN:
                self.trials_done += 1
            return None
        return a

    def greedy_action(self, cells) -> int:
        """The greedy action in the joint state of `cells` (every robot's, robot order): read-only."""
        pos = (ctypes.c_uint16 * MAX_ROBOTS)(*[int(c) for c in cells])
        return self._lib.apq_policy_greedy(self._agent, pos)

    def q_checksum(self) -> int:
        """FNV-1a 32 of the Q table, as the robot reports it (robot_report_t.q_checksum)."""
        return self._lib.apq_policy_checksum(self._agent)

    def stats(self) -> dict:
        out = (ctypes.c_uint64 * 7)()
        self._lib.apq_policy_stats(self._agent, out)
        return {"updates": out[0], "store": STORE_KINDS.get(out[1], str(out[1])), "capacity": out[2],
                "used": out[3], "skipped_updates": out[4], "value_capacity": out[5], "values_used": out[6]}


class APQTeam:
    """An APQAgent for each robot of the map (or those of `robots`), acting as one: dicts in, dicts out."""

    def __init__(self, env, robots=None, informed: bool = True, seed: int = 1, repo: Path = DEFAULT_REPO, **params):
        names = env.possible_agents if robots is None else [env.possible_agents[_robot_index(env, r)] for r in robots]
        self.members = {n: APQAgent(env, n, informed=informed, seed=seed, repo=repo, **params) for n in names}

    def start(self, observations: dict, greedy: bool = False) -> dict:
        return {n: m.start(observations[n], greedy) for n, m in self.members.items()}

    def observe(self, observations: dict, actions: dict, rewards: dict, terminated: dict, truncated: dict) -> dict | None:
        out = {n: m.observe(observations[n], actions, rewards, terminated, truncated) for n, m in self.members.items()}
        return None if any(a is None for a in out.values()) else out

    def q_checksums(self) -> list[int]:
        return [m.q_checksum() for m in self.members.values()]

    @property
    def trials_done(self) -> int:
        return next(iter(self.members.values())).trials_done


def _of(value, name: str):
    return value[name] if isinstance(value, dict) else value


def _cells(observation, name: str):
    return observation[name] if isinstance(observation, dict) else observation
