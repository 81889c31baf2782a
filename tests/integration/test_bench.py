"""The benchmark's bare C LCM lockstep (bench/lcm_lockstep.c) does what
`make bench` relies on: it completes its rounds in both layouts, and with a
port per direction the answers stay off the steps' port (a listener there
hears the steps only), so the answerers never receive each other's answers.
The re-send timer's bench (bench/resend.sh) completes, every run on the same
checksums; so does the PettingZoo environment's (bench/env_bench.py). bench/isolated.sh keeps
its command's LCM traffic to itself. No speed is asserted; speeds come from `make bench` only."""
from __future__ import annotations

import os
import subprocess
import sys
import threading

import lcm
import pytest

from harness import REPO, lcm_url

BARE = REPO / "build" / "bench" / "lcm_lockstep"


@pytest.fixture(scope="module")
def bare():
    r = subprocess.run(["make", "-s", "build/bench/lcm_lockstep"], cwd=REPO, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    return BARE


def run_lockstep(bare, rounds, steps_url, answers_url=None):
    extra = ["--answers-url", answers_url] if answers_url else []
    answerers = [subprocess.Popen([str(bare), "--role", "answerer", "--id", str(i), "--steps-url", steps_url, *extra],
                                  stderr=subprocess.PIPE, text=True) for i in (0, 1)]
    try:
        pub = subprocess.run([str(bare), "--role", "publisher", "--rounds", str(rounds), "--steps-url", steps_url,
                              *extra], capture_output=True, text=True, timeout=120)
        rcs = [p.wait(timeout=30) for p in answerers]
    finally:
        for p in answerers:
            if p.poll() is None:
                p.kill()
                p.wait()
    return pub, rcs


def channels_heard(url, during):
    """Channel names a subscriber on `url` hears while `during()` runs."""
    lc = lcm.LCM(url)
    heard = set()
    lc.subscribe(".*", lambda ch, _data: heard.add(ch))
    stop = threading.Event()

    def loop():
        while not stop.is_set():
            lc.handle_timeout(50)
    t = threading.Thread(target=loop, daemon=True)
    t.start()
    try:
        result = during()
    finally:
        stop.set()
        t.join(timeout=5)
    return heard, result


@pytest.mark.parametrize("layout", ["one", "split"])
def test_bare_lockstep_completes_in_both_layouts(bare, layout):
    steps = lcm_url(7961 if layout == "one" else 7962)
    answers = lcm_url(7963) if layout == "split" else None
    heard, (pub, rcs) = channels_heard(steps, lambda: run_lockstep(bare, 500, steps, answers))
    assert pub.returncode == 0, pub.stderr
    assert rcs == [0, 0]
    assert "500 rounds in" in pub.stdout
    assert ("a port per direction" if layout == "split" else "one group/port") in pub.stdout
    # On the steps' port: the steps always, the answers only when they share it.
    assert "BENCH_STEP" in heard
    assert ("BENCH_ACTION" in heard) == (layout == "one")


def test_bare_lockstep_refuses_bad_options(bare):
    for args in (["--role", "referee"], ["--role", "answerer"], ["--role", "publisher", "--rounds", "0"]):
        r = subprocess.run([str(bare), *args], capture_output=True, text=True, timeout=10)
        assert r.returncode == 2, args
        assert r.stderr.strip()


def test_float_baseline_builds_and_learns_like_the_dense_runner():
    """`make bench` compares the dense runner with bench/float_baseline.c: it
    must build against today's cores, run the same world with the same
    defaults, and learn the same way (doubles, so not bit-equal): on 5x5 both
    explore every joint state and their mean trial lengths agree closely."""
    r = subprocess.run(["make", "-s", "build/bench/apq_float_baseline", "build/maps/5x5/apq_batch"], cwd=REPO,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    args = ["--map", "maps/5x5.map", "--seeds", "1-2", "--trials", "3000"]
    base = subprocess.run([str(REPO / "build/bench/apq_float_baseline"), *args], cwd=REPO, capture_output=True,
                          text=True, timeout=120, check=True).stdout.split("\n")
    dense = subprocess.run([str(REPO / "build/maps/5x5/apq_batch"), *args, "--init", "uninformed", "--jobs", "1"],
                           cwd=REPO, capture_output=True, text=True, timeout=120, check=True).stdout.split("\n")
    base = [line.split() for line in base if line.strip()]
    dense = [line.split() for line in dense if line.strip()]
    assert [f[:3] for f in base] == [["1", "3000", "600/600"], ["2", "3000", "600/600"]]
    assert [f[:3] for f in dense] == [f[:3] for f in base]
    for b, d in zip(base, dense):
        assert abs(float(b[4]) - float(d[4])) / float(d[4]) < 0.05, (b, d)  # mean trial length
    bad = subprocess.run([str(REPO / "build/bench/apq_float_baseline"), "--map", "maps/5x5.map", "--seeds", "2-1"],
                         capture_output=True, text=True, timeout=10)
    assert bad.returncode == 2 and "--seeds" in bad.stderr


def test_resend_bench_completes_with_every_run_on_the_same_checksums():
    """bench/resend.sh (make bench's re-send timer comparison), tiny: it
    prints the three runs and the ratios, and fails when a lossy run's Q
    checksums differ from the lossless run's."""
    env = dict(os.environ, BENCH_RESEND_REPS="1", BENCH_RESEND_TRIALS="60")
    r = subprocess.run(["bench/resend.sh", "7985"], cwd=REPO, capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "lossy / lossless, adaptive timer (goal >= 0.25)" in r.stdout
    assert "DIFFER" not in r.stdout
    assert r.stdout.count("steps/s; median") == 3
    assert "20 ms added delay" in r.stdout


def test_mapf_benches_run():
    """`make bench`'s N-robot joint search benchmarks (bench/mapf_bench.c,
    bench/mapf_movingai.py) build and run: every instance solved, the summary
    line with its median, and bad options refused with exit 2."""
    r = subprocess.run(["make", "-s", "build/bench/apq_mapf_bench", "build/bin/apq_joint"], cwd=REPO,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    b = str(REPO / "build" / "bench" / "apq_mapf_bench")
    for layout in ("random", "cross", "centre"):
        r = subprocess.run([b, "--instances", "3", "--side", "12", "--layout", layout], capture_output=True,
                           text=True, timeout=120)
        assert r.returncode == 0, r.stderr
        assert f"layout {layout}, 4 robots on 12x12 with 20% obstacles, 3 instances: median" in r.stdout
        assert "3 of 3 solved (both objectives)" in r.stdout
    for bad in (["--layout", "spiral"], ["--robots", "5"], ["--side", "x"]):
        r = subprocess.run([b, *bad], capture_output=True, text=True, timeout=60)
        assert r.returncode == 2, bad
    r = subprocess.run(["python3", str(REPO / "bench" / "mapf_movingai.py"), "--groups", "2", "--robots", "3",
                        "--out", str(REPO / "build" / "bench" / "movingai-test")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "3 agents, 2 instances: median" in r.stdout and "2 of 2 solved (both objectives)" in r.stdout


def test_env_bench_runs():
    """`make bench`'s PettingZoo environment benchmark (bench/env_bench.py over
    bench/env_step.c) builds and runs: every line, wall and CPU, and the overhead."""
    r = subprocess.run(["make", "-s", "build/bench/apq_env_step"], cwd=REPO, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    r = subprocess.run([sys.executable, str(REPO / "bench" / "env_bench.py"), "--reps", "1", "--steps", "2000",
                        "--batch-trials", "50"], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    for what in ("ParallelEnv.step (Python)", "the bare ctypes call", "sim_env_step in C", "apq_batch --jobs 1"):
        assert what in r.stdout, r.stdout
    assert r.stdout.count("binding overhead per step") == 2, r.stdout
    r = subprocess.run([str(REPO / "build" / "bench" / "apq_env_step"), "maps/5x5.map"], cwd=REPO,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "usage" in r.stderr


def test_isolated_runs_lcm_in_a_private_namespace():
    """bench/isolated.sh gives its command a loopback of its own that carries multicast: an LCM message
    published inside reaches a subscriber inside, and a subscriber outside on the same URL hears nothing."""
    url = lcm_url(7938)  # this test's port (no other file uses it)
    outside = lcm.LCM(url)
    heard = []
    outside.subscribe("ISOLATED_PROBE", lambda ch, data: heard.append(data))
    code = ("import lcm, sys\n"
            f"lc = lcm.LCM({url!r}); got = []\n"
            "lc.subscribe('ISOLATED_PROBE', lambda c, d: got.append(d))\n"
            "for _ in range(20):\n"
            "    lc.publish('ISOLATED_PROBE', b'inside')\n"
            "    lc.handle_timeout(50)\n"
            "    if got: break\n"
            "sys.exit(0 if got == [b'inside'] else 1)\n")
    r = subprocess.run([str(REPO / "bench" / "isolated.sh"), sys.executable, "-c", code], capture_output=True,
                       text=True, timeout=60, env={**os.environ, "PYTHONPATH": os.environ.get("PYTHONPATH", "")})
    assert r.returncode == 0, r.stdout + r.stderr
    for _ in range(5):
        outside.handle_timeout(20)
    assert heard == []
    r = subprocess.run([str(REPO / "bench" / "isolated.sh")], capture_output=True, text=True, timeout=10)
    assert r.returncode == 2 and "private network namespace" in r.stdout
