"""Sweeps on a real Dask cluster on loopback: a `dask scheduler` and two `dask worker` processes
(host_tools/apq_tools/cluster.py). The sweep through them gives the local run's results; a worker killed
while it runs a cell has that cell rerun on the other with the same result; a rerun takes every cell from
the cache; a worker whose binary differs from the client's is refused with a message that says which.

Every process listens on 127.0.0.1 on ports the kernel picked free, so two copies of the suite never meet."""
from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
DASK = Path(sys.executable).parent / "dask"
pytest.importorskip("distributed")

# 12 cells: two maps x two learning rates x three seeds, both inits in each; a 23x23 cell runs ~0.5 s,
# long enough to be caught running
SWEEP = """
name = "t"
maps = ["5x5", "23x23"]
inits = "both"
seeds = [1, 3]
seeds_per_cell = 1
[parameters]
trials = 200
alpha0 = [0.3, 0.7]
"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _env(**extra) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "DASK_SCHEDULER"}
    return {**env, "PYTHONPATH": str(REPO / "host_tools"), **extra}


class Cluster:
    """A scheduler and its workers as processes; close() kills every one of them."""

    def __init__(self, tmp: Path):
        self.port = _free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.tmp = tmp
        self.procs: list[subprocess.Popen] = []
        self.workers: dict[str, subprocess.Popen] = {}
        self._start("scheduler", [str(DASK), "scheduler", "--host", "127.0.0.1", "--port", str(self.port),
                                  "--no-dashboard"], _env())

    def _start(self, name, cmd, env):
        log = open(self.tmp / f"{name}.log", "w")
        p = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=log, stderr=subprocess.STDOUT,
                             start_new_session=True)
        self.procs.append(p)
        return p

    def worker(self, name: str, **env) -> subprocess.Popen:
        p = self._start(name, [str(DASK), "worker", self.address, "--nthreads", "1", "--no-nanny",
                               "--no-dashboard", "--host", "127.0.0.1", "--name", name],
                        _env(APQ_CELL_JOBS="1", **env))
        self.workers[name] = p
        return p

    def wait_for(self, n: int) -> None:
        from distributed import Client
        with Client(self.address, timeout=60) as c:
            c.wait_for_workers(n, timeout=60)

    def close(self):
        for p in self.procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
            p.wait()


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    """The sweep run in-process (DASK_SCHEDULER unset): the results the cluster's must equal."""
    tmp = tmp_path_factory.mktemp("local")
    r = _sweep(tmp, "local", None)
    assert r.returncode == 0, r.stderr
    return _results(tmp, "local")


@pytest.fixture
def cluster(tmp_path):
    c = Cluster(tmp_path)
    yield c
    c.close()


def _sweep(tmp: Path, out: str, scheduler: str | None, *extra, wait=True):
    (tmp / "t.toml").write_text(SWEEP)
    env = _env(**({"DASK_SCHEDULER": scheduler} if scheduler else {}))
    cmd = [sys.executable, "-m", "apq_tools", "sweep", str(tmp / "t.toml"), "--out", str(tmp / out), *extra]
    if not wait:
        return subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=300)


def _results(tmp: Path, out: str) -> dict:
    return json.loads((tmp / out / "sweep.json").read_text())


def _workers_used(tmp: Path, out: str) -> set:
    return {t["worker"] for t in json.loads((tmp / out / "timing.json").read_text())["cells"].values()}


def _children_named(pid: int, name: str) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            comm, rest = stat[stat.index("(") + 1:stat.rindex(")")], stat[stat.rindex(")") + 2:].split()
            if comm == name and int(rest[1]) == pid:
                out.append(int(d.name))
    return out


def test_two_workers_equal_the_local_run_and_a_rerun_uses_the_cache(cluster, tmp_path, local):
    cluster.worker("w1")
    cluster.worker("w2")
    cluster.wait_for(2)
    r = _sweep(tmp_path, "remote", cluster.address)
    assert r.returncode == 0, r.stderr
    assert "cells [" in r.stderr and "12/12 done" in r.stderr          # the progress line
    assert f"cluster: Dask scheduler {cluster.address}, 2 workers" in r.stderr
    assert "dashboard" not in r.stderr                                  # --no-dashboard, and no bokeh here
    assert _results(tmp_path, "remote") == local
    assert len(_workers_used(tmp_path, "remote")) == 2                  # both workers ran cells
    stamps = {p: p.stat().st_mtime_ns for p in (tmp_path / "remote" / "runs").glob("*/cell.json")}
    again = _sweep(tmp_path, "remote", cluster.address)
    assert again.returncode == 0, again.stderr
    assert "12 cells (0 run, 12 cached)" in again.stderr
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps          # no cell was written again
    assert _results(tmp_path, "remote") == local


def test_a_worker_killed_mid_cell_has_its_cell_rerun_with_the_same_result(cluster, tmp_path, local):
    victim = cluster.worker("victim")
    cluster.worker("survivor")
    cluster.wait_for(2)
    p = _sweep(tmp_path, "remote", cluster.address, wait=False)
    killed = False
    while p.poll() is None and not killed:
        if _children_named(victim.pid, "apq_batch"):   # the victim is running a cell now
            victim.send_signal(signal.SIGKILL)
            killed = True
        time.sleep(0.005)
    out, err = p.communicate(timeout=300)
    assert killed, "the victim never ran a cell"
    assert p.returncode == 0, err
    assert _results(tmp_path, "remote") == local
    assert victim.wait() == -signal.SIGKILL


def test_a_worker_with_another_binary_is_refused(cluster, tmp_path):
    other = tmp_path / "other"                      # a checkout whose 5x5 batch runner differs by one byte
    (other / "build" / "maps" / "5x5").mkdir(parents=True)
    (other / "maps").symlink_to(REPO / "maps")
    (other / "build" / "maps" / "23x23").symlink_to(REPO / "build" / "maps" / "23x23")
    binary = other / "build" / "maps" / "5x5" / "apq_batch"
    shutil.copy2(REPO / "build" / "maps" / "5x5" / "apq_batch", binary)
    with open(binary, "ab") as f:
        f.write(b"\0")
    cluster.worker("stale", APQ_REPO=str(other))
    cluster.wait_for(1)
    r = _sweep(tmp_path, "remote", cluster.address)
    assert r.returncode == 1
    assert "worker tcp://127.0.0.1:" in r.stderr and "its binary build/maps/5x5/apq_batch differs from the " \
        "client's" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr
