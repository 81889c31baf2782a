"""The world as a PettingZoo ParallelEnv: the C world core itself
(sim/sim_env.h over sim_world: the map, stochastic moves, libccd
collisions, rewards, the step cap) loaded from build/lib/libapq_world.so
with ctypes, not a Python model of it.

    from apq_tools.env import parallel_env
    env = parallel_env(map="maps/5x5.map", success=0.9, step_cap=2000)
    obs, infos = env.reset(seed=1)
    obs, rewards, terminations, truncations, infos = env.step({a: 0 for a in env.agents})

Agents: "robot_0" .. "robot_{N-1}", one per robot of the map (2 to 4).
Observation (every agent the same): MultiDiscrete([cells] * N), the cell
index y * width + x of every robot in robot order, the joint state the
robots of this project observe (apq_obs_t.pos); one new int64 array a
step, the same object for every agent (copy it before changing it). Action: Discrete(4), 0..3 = N, S, W, E (the paper's
action set); with stay=True Discrete(5), 4 = stay. A robot at its goal stays
whatever it is told and earns 0 until the others arrive. The episode ends
for every agent at once: terminated when all robots are at their goals,
truncated after step_cap steps. Rewards are the world's Q16.16 values as
floats (exact: -0.04 is -2621/65536).

Seeding: reset(seed=S) seeds the world's own generator (xoshiro128++) as the
batch runner's run with seed S does; a reset without a seed goes on with
the same stream, as the run's next learning trial does; the first reset
without any seed seeds it from the OS's entropy (env.world_seed says with
what). reset(options={"deterministic": True}) starts an episode in which
every move succeeds and nothing is drawn (the runs' evaluation trials);
other option keys are ignored.

World options, names and defaults of the parameter table
(proc/proc_params.c via build/apq_params.json): success, reward_step,
reward_collision, mistime (None: off; two-robot maps only), footprint,
step_cap. Docs: docs/USAGE.md, "The world as a PettingZoo environment".
"""
from __future__ import annotations

import ctypes
import functools
import os
import secrets
from pathlib import Path

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from .params import load_params
from .repo import DEFAULT_REPO, load_c_library, map_file

MAX_ROBOTS = 4
ACTIONS = ("N", "S", "W", "E")
STAY = 4
# The world's options: keyword -> the parameter table's name (build/apq_params.json).
WORLD_OPTIONS = {
    "success": "success",
    "reward_step": "reward-step",
    "reward_collision": "reward-collision",
    "mistime": "mistime",
    "footprint": "footprint",
    "step_cap": "step-cap",
}


def library_path(repo: Path = DEFAULT_REPO) -> Path:
    """The shared library `make build` (or `make world-lib`) makes; APQ_WORLD_LIB overrides it."""
    return Path(os.environ.get("APQ_WORLD_LIB") or repo / "build" / "lib" / "libapq_world.so")


class _WorldParams(ctypes.Structure):      # sim_world_params_t
    _fields_ = [("success_prob", ctypes.c_double), ("footprint", ctypes.c_double),
                ("reward_step", ctypes.c_double), ("reward_collision", ctypes.c_double),
                ("mistime_enabled", ctypes.c_int), ("reward_mistime", ctypes.c_double)]


class _EnvParams(ctypes.Structure):        # sim_env_params_t
    _fields_ = [("world", _WorldParams), ("step_cap", ctypes.c_uint32)]


class _StepOut(ctypes.Structure):          # sim_env_step_t
    _fields_ = [("cell", ctypes.c_int64 * MAX_ROBOTS), ("pos", ctypes.c_uint16 * MAX_ROBOTS), ("reward_q16", ctypes.c_int32 * MAX_ROBOTS),
                ("reward", ctypes.c_double * MAX_ROBOTS), ("collided", ctypes.c_uint8 * MAX_ROBOTS),
                ("bumped", ctypes.c_uint8 * MAX_ROBOTS), ("failed", ctypes.c_uint8 * MAX_ROBOTS),
                ("steps", ctypes.c_uint32), ("terminated", ctypes.c_uint8), ("truncated", ctypes.c_uint8)]


@functools.lru_cache(maxsize=None)
def _lib(path: str) -> ctypes.CDLL:
    lib = load_c_library(path, "the world's shared library is built by `make build` (or `make world-lib`)")
    P = ctypes.c_void_p
    lib.sim_env_size.restype = ctypes.c_size_t
    lib.sim_env_size.argtypes = []
    lib.sim_env_init.restype = ctypes.c_int
    lib.sim_env_init.argtypes = [P, ctypes.c_char_p, ctypes.c_size_t, ctypes.c_char_p, ctypes.POINTER(_EnvParams),
                                 ctypes.c_char_p, ctypes.c_int]
    lib.sim_env_num_robots.restype = ctypes.c_int
    lib.sim_env_num_robots.argtypes = [P]
    lib.sim_env_layout.restype = None
    lib.sim_env_layout.argtypes = [P, ctypes.POINTER(ctypes.c_int32), ctypes.POINTER(ctypes.c_int32),
                                   ctypes.POINTER(ctypes.c_uint16), ctypes.POINTER(ctypes.c_uint16),
                                   ctypes.POINTER(ctypes.c_uint8)]
    lib.sim_env_seed.restype = None
    lib.sim_env_seed.argtypes = [P, ctypes.c_uint64]
    lib.sim_env_reset.restype = None
    lib.sim_env_reset.argtypes = [P, ctypes.c_int, ctypes.c_uint32, P]
    lib.sim_env_step.restype = None
    lib.sim_env_step.argtypes = [P, P, P]
    # the same function without argtypes, for step(): called on arguments converted once
    lib.raw_step = ctypes.CDLL(path).sim_env_step
    lib.raw_step.restype = None
    lib.sim_env_step_size.restype = ctypes.c_size_t
    lib.sim_env_step_size.argtypes = []
    if lib.sim_env_step_size() != ctypes.sizeof(_StepOut):
        raise RuntimeError(f"{path}: its sim_env_step_t ({lib.sim_env_step_size()} bytes) is not "
                           f"apq_tools.env's ({ctypes.sizeof(_StepOut)}): rebuild it (make build)")
    return lib


def world_defaults(repo: Path = DEFAULT_REPO) -> dict:
    """The world options' defaults, from the parameter table."""
    table = load_params(repo)
    return {kw: table[_param_id(table, name)].default for kw, name in WORLD_OPTIONS.items()}


def _param_id(table, name: str) -> str:
    for p in table.entries:
        if p.name == name and "apq_batch" in p.scopes:
            return p.id
    raise KeyError(name)


def _check_options(options: dict, repo: Path) -> dict:
    unknown = sorted(set(options) - set(WORLD_OPTIONS))
    if unknown:
        raise TypeError(f"parallel_env: unknown option(s) {', '.join(unknown)}; the world's options are "
                        f"{', '.join(WORLD_OPTIONS)} (and map, stay, render_mode)")
    table = load_params(repo)
    values = {}
    for kw, name in WORLD_OPTIONS.items():
        p = table[_param_id(table, name)]
        v = options.get(kw, p.default)
        if v is None and p.unset is not None:
            values[kw] = None
            continue
        if p.type == "int":
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
                raise ValueError(f"parallel_env: {kw}={v!r}: --{name} takes an integer")
            v = int(v)
        else:
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
                raise ValueError(f"parallel_env: {kw}={v!r}: --{name} takes a number")
            v = float(v)
        if not (p.min <= v <= p.max):
            raise ValueError(f"parallel_env: {kw}={v!r} is outside --{name}'s range [{p.min}, {p.max}]")
        values[kw] = v
    return values


def _resolve_map(map: str | os.PathLike, repo: Path) -> Path:
    """A path (as given, else under the repository), or a map's name (maps/NAME.map, maps/multi/NAME.map)."""
    given = Path(map)
    for candidate in (given, repo / given):
        if candidate.is_file():
            return candidate
    if "/" not in str(map) and not str(map).endswith(".map"):
        named = map_file(repo, str(map))
        if named.is_file():
            return named
    raise FileNotFoundError(f"parallel_env: map {str(map)!r}: no such map file (a path, or a name in maps/ "
                            f"or maps/multi/)")


class ApqWorldEnv(ParallelEnv):
    """The C world of this project as a PettingZoo ParallelEnv (see the module's docstring)."""

    metadata = {"name": "apq_world_v0", "render_modes": ["ansi", "human"], "is_parallelizable": True}

    def __init__(self, map: str | os.PathLike = "maps/5x5.map", stay: bool = False, render_mode: str | None = None,
                 repo: Path = DEFAULT_REPO, **world_options):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"parallel_env: render_mode={render_mode!r}; one of {self.metadata['render_modes']} "
                             f"or None")
        self.render_mode = render_mode
        self.options = _check_options(world_options, repo)
        self.map_path = _resolve_map(map, repo)
        lib = _lib(str(library_path(repo)))
        self._lib = lib
        self._env = ctypes.create_string_buffer(lib.sim_env_size())
        o = self.options
        params = _EnvParams(_WorldParams(o["success"], o["footprint"], o["reward_step"], o["reward_collision"],
                                         o["mistime"] is not None,
                                         # off: unused, but sim_world_init wants every reward negative
                                         o["mistime"] if o["mistime"] is not None else -0.15), o["step_cap"])
        text = self.map_path.read_bytes()
        why = ctypes.create_string_buffer(800)
        if lib.sim_env_init(self._env, text, len(text), str(self.map_path).encode(), ctypes.byref(params), why,
                            len(why)) != 0:
            raise ValueError(f"parallel_env: {why.value.decode(errors='replace')}")
        n = lib.sim_env_num_robots(self._env)
        self.num_robots = n
        w, h = ctypes.c_int32(), ctypes.c_int32()
        start, goal = (ctypes.c_uint16 * MAX_ROBOTS)(), (ctypes.c_uint16 * MAX_ROBOTS)()
        lib.sim_env_layout(self._env, ctypes.byref(w), ctypes.byref(h), start, goal, None)
        self.width, self.height = w.value, h.value
        self.cells = self.width * self.height
        wall = (ctypes.c_uint8 * self.cells)()
        lib.sim_env_layout(self._env, None, None, None, None, wall)
        self.walls = np.frombuffer(wall, dtype=np.uint8).astype(bool)
        self.starts = tuple(start[:n])
        self.goals = tuple(goal[:n])
        self.step_cap = o["step_cap"]
        self.stay = bool(stay)
        self.possible_agents = [f"robot_{r}" for r in range(n)]
        self.agents = []
        # One space object per agent, the same one on every call: seeding one agent's leaves the others'.
        self._obs_spaces = {a: spaces.MultiDiscrete([self.cells] * n) for a in self.possible_agents}
        self._act_spaces = {a: spaces.Discrete(5 if self.stay else 4) for a in self.possible_agents}
        self.state_space = spaces.MultiDiscrete([self.cells] * n)
        self._n_actions = 5 if self.stay else 4
        self.world_seed = None
        self.deterministic = False
        self.episode_cap = self.step_cap
        # What step() hands to C, and views of what C writes back (no copies per field). The step
        # function is called without argtypes on arguments converted once (0.6 us a call against 1.5 us
        # with argtypes through functools.partial, measured on this machine under load).
        self._act = (ctypes.c_uint8 * MAX_ROBOTS)()
        self._out = _StepOut()
        self._cell_view = np.frombuffer(self._out.cell, dtype=np.int64)[:n]
        self._reward_view = np.frombuffer(self._out.reward, dtype=np.float64)[:n]
        self._step_args = (ctypes.c_void_p(ctypes.addressof(self._env)), ctypes.c_void_p(ctypes.addressof(self._act)),
                           ctypes.c_void_p(ctypes.addressof(self._out)))
        self._step_raw = lib.raw_step
        self._pos = np.array(self.starts, dtype=np.int64)

    # -- spaces: the same object every call (PettingZoo's API test checks it)
    def observation_space(self, agent):
        return self._obs_spaces[agent]

    def action_space(self, agent):
        return self._act_spaces[agent]

    def state(self) -> np.ndarray:
        """The global state: every robot's cell (the agents' observation)."""
        return self._pos

    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self._seed(seed)
        elif self.world_seed is None:
            self._seed(secrets.randbits(64))
        options = options or {}
        self.deterministic = bool(options.get("deterministic", False))
        cap = options.get("step_cap")
        if cap is not None and (isinstance(cap, bool) or not isinstance(cap, (int, np.integer)) or
                                not 1 <= cap <= 10000000):
            raise ValueError(f"reset: options step_cap={cap!r}: an integer in 1..10000000")
        self.episode_cap = int(cap) if cap is not None else self.step_cap
        self._lib.sim_env_reset(self._env, self.deterministic, self.episode_cap, None)
        self.agents = self.possible_agents[:]
        self._pos = obs = np.array(self.starts, dtype=np.int64)
        return dict.fromkeys(self.agents, obs), {a: {} for a in self.agents}

    def _seed(self, seed) -> None:
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= int(seed) < 2**64:
            raise ValueError(f"reset: seed={seed!r}: an integer in 0..2**64-1")
        self.world_seed = int(seed)
        self._lib.sim_env_seed(self._env, self.world_seed)

    def step(self, actions: dict):
        agents = self.agents
        if not agents:
            raise RuntimeError("step: the episode is over (every agent terminated or truncated); call reset()")
        act, n_act = self._act, self._n_actions
        r = 0
        for a in agents:
            try:
                v = actions[a]
            except KeyError:
                raise KeyError(f"step: no action for {a}; every live agent acts ({', '.join(agents)})") from None
            if not 0 <= v < n_act:
                raise ValueError(f"step: {a}'s action {v!r} is outside Discrete({n_act})")
            act[r] = v
            r += 1
        self._step_raw(*self._step_args)
        out = self._out
        self._pos = obs = self._cell_view.copy()
        rewards = dict(zip(agents, self._reward_view.tolist()))
        term, trunc = out.terminated != 0, out.truncated != 0
        obs_d = dict.fromkeys(agents, obs)
        terms = dict.fromkeys(agents, term)
        truncs = dict.fromkeys(agents, trunc)
        infos = {a: {} for a in agents}
        if term or trunc:
            self.agents = []
        if self.render_mode == "human":
            print(self.render())
        return obs_d, rewards, terms, truncs, infos

    def outcome(self) -> dict:
        """The last step in full (numpy arrays, robot order): reward_q16 (the Q16.16 rewards), collided (stayed
        because of a robot-robot collision), bumped (a wall or the border blocked the move), failed (the move
        did not succeed), steps (of the episode)."""
        n, out = self.num_robots, self._out
        return {"reward_q16": np.frombuffer(out.reward_q16, dtype=np.int32)[:n].copy(),
                "collided": np.frombuffer(out.collided, dtype=np.uint8)[:n].astype(bool),
                "bumped": np.frombuffer(out.bumped, dtype=np.uint8)[:n].astype(bool),
                "failed": np.frombuffer(out.failed, dtype=np.uint8)[:n].astype(bool),
                "steps": int(out.steps)}

    def render(self):
        """The grid as text: # wall, A-D robots, a-d their goals (free goals only), . free."""
        if self.render_mode is None:
            return None
        grid = ["#" if w else "." for w in self.walls]
        for r, g in enumerate(self.goals):
            grid[g] = chr(ord("a") + r)
        for r, p in enumerate(self._pos):
            grid[int(p)] = chr(ord("A") + r)
        return "\n".join("".join(grid[y * self.width:(y + 1) * self.width]) for y in range(self.height))

    def close(self):
        pass


def parallel_env(map: str | os.PathLike = "maps/5x5.map", **options) -> ApqWorldEnv:
    """The world on `map` (a path, or a name in maps/ or maps/multi/) with the world's options (see the module)."""
    return ApqWorldEnv(map=map, **options)


def env(**kwargs):
    """PettingZoo's AEC form of the same environment (pettingzoo.utils.parallel_to_aec)."""
    from pettingzoo.utils.conversions import parallel_to_aec
    return parallel_to_aec(parallel_env(**kwargs))
