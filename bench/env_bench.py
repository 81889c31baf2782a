#!/usr/bin/env python3
"""bench/env_bench.py - apq_tools.env's steps per second against the world's
own (C) step rate and the batch runner's joint steps per second, and the
Python binding's overhead per step.

usage: env_bench.py [--reps N] [--steps N] [--map FILE]   (run by bench/bench.sh)

Every repetition runs, in an order that alternates (forwards, backwards, ...)
so a change in the machine's load hits each alike:
  env      ParallelEnv.step with pre-built action dicts (uniform random
           actions, drawn before the clock starts), reset when an episode ends;
  ctypes   the actions copied in and the bare ctypes call of sim_env_step,
           as step() makes it (the FFI floor: what any ctypes binding pays);
  C        bench/env_step.c: sim_env_step in a C loop on the same actions,
           through the same library (build/lib/libapq_world.so);
  batch    apq_batch --jobs 1 on the map, uninformed: the joint steps per
           second of the in-process runner, two learning robots included.
It prints the median steps/s with [min-max] over the repetitions of each,
by wall time and by CPU time (the loop's process: less hit by the other
processes of a loaded machine; the batch runner's whole process), and the
binding's overhead per step, 1/env - 1/C (the whole Python side: the
dicts, the checks, the observation array), median [min-max] of the
per-repetition differences, with the share of the bare ctypes call."""
from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "host_tools"))

from apq_tools.env import parallel_env  # noqa: E402


def actions_for(env, steps: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 4, size=(steps, env.num_robots), dtype=np.uint8)


class Clock:
    """Wall and CPU (this process's) seconds of a loop."""
    def __enter__(self):
        self.w, self.c = time.perf_counter(), time.process_time()
        return self

    def __exit__(self, *exc):
        self.wall, self.cpu = time.perf_counter() - self.w, time.process_time() - self.c


def run_env(map_file: str, acts: np.ndarray) -> tuple[float, float]:
    env = parallel_env(map_file)
    agents = env.possible_agents
    dicts = [dict(zip(agents, map(int, row))) for row in acts]
    env.reset(seed=1)
    step, reset = env.step, env.reset
    with Clock() as c:
        for d in dicts:
            step(d)
            if not env.agents:
                reset()
    return len(dicts) / c.wall, len(dicts) / c.cpu


def run_ctypes(map_file: str, acts: np.ndarray) -> tuple[float, float]:
    """The call step() makes (the same function object and arguments), on the same actions."""
    env = parallel_env(map_file)
    env.reset(seed=1)
    raw, args, act = env._step_raw, env._step_args, env._act
    n = env.num_robots
    rows = [list(map(int, row)) for row in acts]
    with Clock() as c:
        for row in rows:
            act[0:n] = row
            raw(*args)
    return len(rows) / c.wall, len(rows) / c.cpu


def run_c(map_file: str, acts_file: Path, repeat: int) -> tuple[float, float]:
    out = subprocess.run([str(REPO / "build" / "bench" / "apq_env_step"), map_file, str(acts_file), str(repeat)],
                         check=True, capture_output=True, text=True).stdout.split()
    steps, wall, cpu = float(out[0]), float(out[1]), float(out[2])
    return steps / wall, steps / cpu


def run_batch(map_name: str, map_file: str, trials: int) -> tuple[float, float]:
    """The runner's own rate (its step loop) by wall time; by CPU time the whole process (as interleave.py)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run([str(REPO / "build" / "maps" / map_name / "apq_batch"), "--map", map_file, "--init",
                          "uninformed", "--seeds", "1", "--trials", str(trials), "--jobs", "1"],
                         check=True, capture_output=True, text=True).stdout.split()
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return float(out[8]), float(out[7]) / cpu


def fmt(xs: list[float]) -> str:
    return f"{statistics.median(xs) / 1e6:6.3f} [{min(xs) / 1e6:.3f}-{max(xs) / 1e6:.3f}]"


def us(xs: list[float]) -> str:
    return f"{statistics.median(xs):5.2f} us [{min(xs):.2f}-{max(xs):.2f}]"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--reps", type=int, default=int(os.environ.get("REPS", "5")))
    p.add_argument("--steps", type=int, default=200000, help="env steps a repetition (C: 20 times as many)")
    p.add_argument("--map", default="maps/5x5.map")
    p.add_argument("--batch-trials", type=int, default=20000)
    a = p.parse_args()
    if a.reps < 1 or a.steps < 1:
        sys.exit("env_bench.py: --reps and --steps must be at least 1")
    map_file = str(a.map)
    name = Path(map_file).stem
    acts = actions_for(parallel_env(map_file), a.steps)
    with tempfile.TemporaryDirectory() as tmp:
        acts_file = Path(tmp) / "actions.bin"
        acts_file.write_bytes(acts.tobytes())
        runs = {
            "env": lambda: run_env(map_file, acts),
            "ctypes": lambda: run_ctypes(map_file, acts),
            "C": lambda: run_c(map_file, acts_file, 20),
            "batch": lambda: run_batch(name, map_file, a.batch_trials),
        }
        wall: dict[str, list[float]] = {k: [] for k in runs}
        cpu: dict[str, list[float]] = {k: [] for k in runs}
        names = list(runs)
        for i in range(a.reps):
            for k in (names if i % 2 == 0 else names[::-1]):
                w, c = runs[k]()
                wall[k].append(w)
                cpu[k].append(c)
    print(f"apq_tools.env, {name}: {a.steps} random joint actions a repetition (C: x20), {a.reps} interleaved "
          f"repetitions, M steps/s median [min-max]; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    labels = {"env": "ParallelEnv.step (Python)", "ctypes": "the bare ctypes call step() makes",
              "C": "sim_env_step in C (same library)", "batch": f"apq_batch --jobs 1, {name} uninformed"}
    for k in names:
        print(f"  {labels[k]:<36} wall {fmt(wall[k])}   cpu {fmt(cpu[k])}")
    for what, xs in (("wall", wall), ("cpu", cpu)):
        over = [1e6 / e - 1e6 / c for e, c in zip(xs["env"], xs["C"])]
        ffi = [1e6 / f - 1e6 / c for f, c in zip(xs["ctypes"], xs["C"])]
        ratio = [e / b for e, b in zip(xs["env"], xs["batch"])]
        print(f"  {what}: binding overhead per step (1/env - 1/C) {us(over)} (goal <= 5 us), the bare call's "
              f"{us(ffi)}; env / batch runner {statistics.median(xs['env']) / statistics.median(xs['batch']):.3f}x "
              f"(paired {min(ratio):.3f}-{max(ratio):.3f}x)")


if __name__ == "__main__":
    main()
