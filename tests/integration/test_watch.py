"""`python -m apq_tools watch`, the live view, driven for real over LCM in
its non-interactive mode (--plain: every frame printed as text):
- on a replayed log (lcm-logplayer, onto the records bus) of a real run's
  records, its SAMPLE events replaced by ones of this test's (known cells at
  known moments), it draws the map with the robots at the last sample's
  cells, the run's end, trials, states explored, the last evaluations,
  convergence, the sparkline of the last trial lengths and the checksums,
  all as the log says;
- attached to a live run it draws the robots' cells of the simulator's own
  last SAMPLE and the run's totals at its end, having heard nothing but the
  records bus;
- on a URL where nothing is sent it says so, and exits 1;
- its map hash is the simulator's (the RUN record's map_hash)."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import lcm
import pytest

from harness import REPO, apq, bus_url, lcm_url, run_system
from replay import PLAYER, replay_speed

sys.path.insert(0, str(REPO / "host_tools"))
from apq_tools.repo import fnv1a32  # noqa: E402
from apq_tools.watch import SPARK_UNICODE  # noqa: E402

pytestmark = pytest.mark.sanitize_skip(reason="the live view is Python; the runs it watches are the C paths "
                                                   "test_lcm_system.py runs")

PY = sys.executable
TRIALS = 300
LAST_POS = (8, 6)  # the last sample: robot 0 on (3, 1), its goal a; robot 1 on (1, 1), its goal b


def watch_cmd(url, *extra):
    return [PY, "-m", "apq_tools", "watch", "--lcm-url", url, "--plain", "--rate", "5", *extra]


def start_watch(url, *extra):
    """A watcher, returned once it drew its first frame (so it is subscribed)."""
    env = dict(os.environ, PYTHONPATH=str(REPO / "host_tools"), PYTHONIOENCODING="utf-8")
    p = subprocess.Popen(watch_cmd(url, *extra), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         encoding="utf-8", env=env, cwd=REPO)
    first = p.stdout.readline()
    assert first.startswith("---- frame 1"), first + p.stderr.read()
    return p


def frames(text: str) -> list[list[str]]:
    parts = re.split(r"^---- frame \d+\n", text, flags=re.M)
    return [part.splitlines() for part in parts if part.strip()]


def line_with(frame: list[str], start: str) -> str:
    hits = [ln for ln in frame if ln.startswith(start)]
    assert hits, f"no line starting {start!r} in:\n" + "\n".join(frame)
    return hits[0]


def finish(p, timeout=120):
    try:
        out, err = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        p.kill()
        out, err = p.communicate()
    return p.returncode, out, err


# ---- a records log of a real run, with SAMPLE events of our own ----------------------------

def record_run(port: int, log: Path, trials: int, seed: int) -> None:
    res = run_system(port, init="uninformed", seed=seed, trials=trials, sim_extra=("--records-log", str(log)))
    assert res.sim_rc == 0, res.sim_err


def sample_msg(seq, trial_rec, pos, run_id, map_hash):
    s = apq.sample_t()
    s.run_id, s.sample_seq, s.map_hash = run_id, seq, map_hash
    s.trial, s.trials_requested, s.mode, s.trial_step = trial_rec.trial, TRIALS, apq.step_t.MODE_LEARN, 3
    s.num_robots, s.pos = len(pos), list(pos) + [0] * (apq.sample_t.MAX_ROBOTS - len(pos))
    s.steps_total, s.states_explored = trial_rec.seq, trial_rec.states_explored
    s.steps_per_s, s.elapsed_s, s.resends = 12345.0, 1.0, 7
    return s


def with_samples(src: Path, dst: Path, every: int) -> dict:
    """Copy `src` without the simulator's SAMPLE events, adding one of ours
    after every `every`-th TRIAL record and one after the last; returns what
    the log says (for the checks)."""
    events = list(lcm.EventLog(str(src)))
    run = next(apq.run_t.decode(e.data) for e in events if e.channel == "APQ_RUN")
    trials = [apq.trial_t.decode(e.data) for e in events if e.channel == "APQ_TRIAL"]
    evals = [apq.eval_t.decode(e.data) for e in events if e.channel == "APQ_EVAL"]
    ended = [apq.run_t.decode(e.data) for e in events if e.channel == "APQ_RUN"][-1]
    reports = {}
    for e in events:
        if e.channel == "APQ_ROBOT":
            r = apq.robot_report_t.decode(e.data)
            reports[r.robot_id] = r
    out = lcm.EventLog(str(dst), "w", overwrite=True)
    seq = 0
    free = [c for c in range(25) if c not in LAST_POS]
    for e in events:
        if e.channel == "APQ_SAMPLE":
            continue
        out.write_event(e.timestamp, e.channel, e.data)
        if e.channel == "APQ_TRIAL":
            t = apq.trial_t.decode(e.data)
            if t.trial % every == 0 or t.trial == trials[-1].trial:
                seq += 1
                last = t.trial == trials[-1].trial
                pos = LAST_POS if last else (free[seq % len(free)], free[(seq + 5) % len(free)])
                out.write_event(e.timestamp + 1, "APQ_SAMPLE", sample_msg(seq, t, pos, run.run_id, run.map_hash).encode())
    out.close()
    return {"run": run, "ended": ended, "trials": trials, "evals": evals, "reports": reports, "samples": seq}


@pytest.fixture(scope="module")
def sampled_log(tmp_path_factory):
    d = tmp_path_factory.mktemp("watch")
    record_run(7972, d / "records.lcmlog", TRIALS, seed=21)
    info = with_samples(d / "records.lcmlog", d / "sampled.lcmlog", every=25)
    assert len(info["trials"]) == TRIALS  # the recording itself lost nothing
    return d / "sampled.lcmlog", info


def test_watch_draws_a_replayed_run_with_samples(sampled_log):
    log, info = sampled_log
    p = start_watch(lcm_url(7969), "--until-end", "--timeout", "120")
    try:
        speed = f"{replay_speed(log):.4f}"
        r = subprocess.run([str(PLAYER), "-s", speed, "-l", bus_url(7969, "records"), str(log)],
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        rc, out, err = finish(p)
    finally:
        if p.poll() is None:
            p.kill()
    assert rc == 0, err
    shown = frames(out)
    last = shown[-1]
    ended, evals, trials = info["ended"], info["evals"], info["trials"]

    assert "FINISHED" in line_with(last, "run ")
    assert "map 5x5 (5x5)" in line_with(last, "run ") and "uninformed" in line_with(last, "run ")
    assert line_with(last, "trial ").startswith(f"trial {TRIALS:,} / {TRIALS:,}")
    assert f"states explored {ended.states_explored}/600" in line_with(last, "trial ")
    assert f"{info['samples']} samples" in line_with(last, "steps ")
    # The map: walls none, goals a b, the robots at the last sample's cells (on their goals).
    grid = [ln.split()[0] for ln in last if ln.startswith("|")]
    assert grid == ["|.....|", "|.1.0.|", "|.....|", "|.....|", "|.....|"]
    assert "robot 0: cell 8 (x 3, y 1)  at its goal" in out.split("---- frame")[-1]
    # The last ten evaluations, newest last, and the latest one's detail.
    marks = "".join("✓" if e.solved else "✗" for e in evals[-10:])
    evals_line = line_with(last, "evaluations ")
    assert f": {marks}   after trial {evals[-1].after_trial:,}: " in evals_line
    conv = line_with(last, "convergence: ")
    if ended.converged_trial >= 0:
        assert f"converged at trial {ended.converged_trial:,}" in conv
    else:
        assert "not converged" in conv
    lengths = [t.steps for t in trials[-60:]]
    spark = line_with(last, "trial lengths, last 60 trials")
    assert f"(max {max(lengths):,} steps)" in spark
    bars = spark.rsplit(" ", 1)[1]
    assert len(bars) == 60 and set(bars) <= set(SPARK_UNICODE)
    assert bars[lengths.index(max(lengths))] == SPARK_UNICODE[-1]
    sums = " ".join(f"{info['reports'][i].q_checksum & 0xFFFFFFFF:08x}" for i in (0, 1))
    assert line_with(last, "Q checksums") == f"Q checksums {sums}"
    # Frame after frame the trial count never goes back.
    counts = [int(m.group(1).replace(",", "")) for f in shown for ln in f
              if (m := re.match(r"trial ([0-9,]+) / ", ln))]
    assert counts == sorted(counts) and counts[-1] == TRIALS


def test_watch_on_a_live_run_draws_the_robots_and_its_totals(tmp_path):
    """The simulator's own SAMPLEs (a few a second, the last at the end of the
    run) give the robots' cells; the watcher draws those of the last one."""
    port, log = 7968, tmp_path / "records.lcmlog"
    p = start_watch(lcm_url(port), "--until-end", "--timeout", "120")
    try:
        res = run_system(port, init="uninformed", seed=2, trials=1500,
                         sim_extra=("--records-log", str(log), "--live-hz", "10"))
        rc, out, err = finish(p)
    finally:
        if p.poll() is None:
            p.kill()
    assert res.sim_rc == 0 and rc == 0, err
    end = res.finished[0]
    samples = [apq.sample_t.decode(e.data) for e in lcm.EventLog(str(log)) if e.channel == "APQ_SAMPLE"]
    assert [s.sample_seq for s in samples] == list(range(1, len(samples) + 1))
    final = samples[-1]
    assert (final.trial, final.steps_total) == (end.trials_done, end.steps_total)
    shown = frames(out)
    last = shown[-1]
    assert "FINISHED" in line_with(last, "run ")
    assert f"trial {end.trials_done:,} / 1,500" in line_with(last, "trial ")
    assert f"states explored {end.states_explored}/600" in line_with(last, "trial ")
    steps = line_with(last, "steps ")
    assert steps.startswith(f"steps {end.steps_total:,} ") and f"{len(samples):,} samples" in steps
    # Both robots drawn on the map at the last sample's cells, and named beside it.
    grid = [ln.split()[0][1:-1] for ln in last if ln.startswith("|")]
    assert len(grid) == 5
    for i, cell in enumerate(final.pos[:final.num_robots]):
        assert grid[cell // 5][cell % 5] == str(i), (i, cell, grid)
        assert f"robot {i}: cell {cell} (x {cell % 5}, y {cell // 5})" in "\n".join(last)
    assert sum(row.count("0") + row.count("1") for row in grid) == 2
    # Frames drawn during the run (not only the last) show robots from samples.
    assert sum(1 for f in shown if any("robot 0: cell" in ln for ln in f)) >= 2
    assert line_with(last, "Q checksums") == "Q checksums " + " ".join(f"{c & 0xFFFFFFFF:08x}" for c in res.checksums())


def test_watch_says_when_nothing_is_heard():
    env = dict(os.environ, PYTHONPATH=str(REPO / "host_tools"))
    r = subprocess.run(watch_cmd(lcm_url(7971), "--frames", "3"), capture_output=True, text=True, timeout=60,
                       env=env, cwd=REPO)
    assert r.returncode == 1
    shown = frames(r.stdout)
    assert len(shown) == 3
    # It listens on the run's records bus, and says so.
    assert all(any(ln.startswith(f"nothing heard yet on {bus_url(7971, 'records')}") for ln in f) for f in shown)


def test_map_hash_is_the_simulators():
    res = run_system(7970, init="informed", trials=3)
    assert res.sim_rc == 0, res.sim_err
    run = res.rec.runs[0]
    assert fnv1a32((REPO / "maps" / "5x5.map").read_bytes()) == run.map_hash & 0xFFFFFFFF
