#!/usr/bin/env python3
"""bench/dask_bench.py - the cells on Dask (host_tools/apq_tools/cluster.py): what a cluster buys and costs.

usage: PYTHONPATH=host_tools .venv/bin/python bench/dask_bench.py [--reps N]   (make bench, make bench-dask)

1. A sweep's wall time (`python -m apq_tools sweep --fresh`, the whole command) on a loopback cluster of
   one `dask worker` and on one of two (each one thread, APQ_CELL_JOBS=1: a worker is one core), run
   alternately (1, 2, 2, 1, ...) N times each: medians with min-max, and the ratio one/two (of the
   medians; min-max of the paired ratios).
2. The per-cell overhead of the Dask path: the same tiny cells (a few ms of batch runner each) run by the
   plain loop `make paper` had before Dask (one subprocess a cell, in order), by the in-process
   LocalCluster and by the one-worker loopback cluster, interleaved; (Dask - plain) / cells per
   repetition, medians with min-max.
Both clusters listen on 127.0.0.1 on free ports and are killed at the end."""
from __future__ import annotations

import argparse
import dataclasses
import os
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DASK = Path(sys.executable).parent / "dask"
SWEEP = """name = "bench"
maps = ["23x23"]
inits = "both"
seeds = [1, 8]
seeds_per_cell = 1
[parameters]
trials = 200
"""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def env(**extra) -> dict:
    e = {k: v for k, v in os.environ.items() if k != "DASK_SCHEDULER"}
    return {**e, "PYTHONPATH": str(REPO / "host_tools"), **extra}


class Cluster:
    def __init__(self, workers: int, logdir: Path):
        self.address = f"tcp://127.0.0.1:{free_port()}"
        self.procs = []
        port = self.address.rsplit(":", 1)[1]
        self._start(logdir / f"s{port}.log", [str(DASK), "scheduler", "--host", "127.0.0.1", "--port", port,
                                              "--no-dashboard"])
        for k in range(workers):
            self._start(logdir / f"w{port}-{k}.log", [str(DASK), "worker", self.address, "--nthreads", "1",
                                                      "--no-nanny", "--no-dashboard", "--host", "127.0.0.1"])
        from distributed import Client
        with Client(self.address, timeout=60) as c:
            c.wait_for_workers(workers, timeout=60)

    def _start(self, log: Path, cmd):
        self.procs.append(subprocess.Popen(cmd, cwd=REPO, env=env(APQ_CELL_JOBS="1",
                                                                DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED="False"),
                                           stdout=open(log, "w"),
                                           stderr=subprocess.STDOUT, start_new_session=True))

    def close(self):
        for p in self.procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
            p.wait()


def spread(xs) -> str:
    return f"{statistics.median(xs):7.3f} (min {min(xs):.3f}, max {max(xs):.3f})"


def sweep_wall(tmp: Path, cluster: Cluster, out: str) -> float:
    t0 = time.monotonic()
    subprocess.run([sys.executable, "-m", "apq_tools", "sweep", str(tmp / "bench.toml"), "--out", str(tmp / out),
                    "--fresh"], cwd=REPO, env=env(DASK_SCHEDULER=cluster.address), check=True,
                   capture_output=True)
    return time.monotonic() - t0


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=int(os.environ.get("REPS", "5")))
    ap.add_argument("--cells", type=int, default=40, help="tiny cells of part 2")
    args = ap.parse_args()
    sys.path.insert(0, str(REPO / "host_tools"))
    from apq_tools import cluster as cl
    from apq_tools.paper import experiments as ex
    tmp = Path(tempfile.mkdtemp(prefix="apq-dask-bench-"))
    (tmp / "bench.toml").write_text(SWEEP)
    one = two = None
    try:
        one, two = Cluster(1, tmp), Cluster(2, tmp)
        # 1. one worker against two
        walls = {1: [], 2: []}
        for rep in range(args.reps):
            for n in ((1, 2) if rep % 2 == 0 else (2, 1)):
                walls[n].append(sweep_wall(tmp, one if n == 1 else two, f"w{n}"))
        ratios = [a / b for a, b in zip(walls[1], walls[2])]
        cells = len(list((tmp / "w1" / "runs").glob("*/cell.json")))
        print(f"sweep of {cells} cells (23x23, 200 trials, both inits, a seed each), wall s, {args.reps} reps:")
        print(f"  one worker   {spread(walls[1])}")
        print(f"  two workers  {spread(walls[2])}")
        print(f"  one/two      {statistics.median(walls[1]) / statistics.median(walls[2]):.2f} "
              f"(paired min {min(ratios):.2f}, max {max(ratios):.2f})")
        # 2. per-cell overhead: the plain loop against the two Dask paths
        tiny = [ex.Cell.make("5x5", 20, (s, s), inits="informed") for s in range(1, args.cells + 1)]
        tiny = [dataclasses.replace(c, greedy=False) for c in tiny]
        ex.ensure_binaries(REPO, tiny)
        specs = [ex.cell_spec(REPO, c) for c in tiny]

        def plain(work: Path):  # the loop make paper had: one subprocess a cell, into its folder
            for s in specs:
                out = work / "runs" / s.key
                out.mkdir(parents=True, exist_ok=True)
                with open(out / "stdout.txt", "w") as so, open(out / "stderr.txt", "w") as se:
                    subprocess.run([str(REPO / s.binary), "--map", str(REPO / s.map), *s.args, "--jobs", "1",
                                    "--out", str(out)], cwd=REPO, stdout=so, stderr=se, check=True)

        quiet = cl.Progress(len(specs), stream=open(os.devnull, "w"))
        times = {"plain": [], "local": [], "remote": []}
        for rep in range(args.reps):
            order = ("plain", "local", "remote") if rep % 2 == 0 else ("remote", "local", "plain")
            for what in order:
                work = tmp / f"tiny-{what}"
                shutil.rmtree(work, ignore_errors=True)
                # one client at a time in this process (two would share its GIL); its start is not timed
                executor = None if what == "plain" else \
                    cl.Executor(1, address="" if what == "local" else one.address, echo=lambda m: None)
                t0 = time.monotonic()
                if executor is None:
                    plain(work)
                else:
                    quiet.done = quiet.cached = 0
                    executor.run(REPO, work, specs, fresh=True, progress=quiet)
                times[what].append(time.monotonic() - t0)
                if executor is not None:
                    executor.close()
        n = len(specs)
        print(f"{n} tiny cells (5x5, 20 trials, one run each), wall s, {args.reps} reps interleaved:")
        for what, label in (("plain", "plain loop (before Dask)"), ("local", "in-process LocalCluster"),
                            ("remote", "loopback cluster, 1 worker")):
            print(f"  {label:28s} {spread(times[what])}")
        for what in ("local", "remote"):
            per = [1000 * (t - p) / n for t, p in zip(times[what], times["plain"])]
            print(f"  overhead per cell, {what:6s}   {statistics.median(per):6.1f} ms "
                  f"(paired min {min(per):.1f}, max {max(per):.1f})")
    finally:
        for c in (one, two):
            if c is not None:
                c.close()
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
