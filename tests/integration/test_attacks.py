"""Attacks on a keyed run (issue 18), with the real processes over LCM and
the attacker a process of its own: one that hears the run and forges steps
(ahead of the run too), answers for every robot and records on the records
bus (attacker.py forge), and one that replays the run's own datagrams,
steps, answers and reports (attacker.py replay). Each keyed run ends with
the Q checksums and trials of the same run without the attacker, the
forgeries dropped and counted (RUN and ROBOT records, summary.json), its
records log verifies; the forger, which a keyed run shrugs off, changes an
unkeyed one (so these tests can fail). A robot with the wrong key or none,
refused at once (exit 2), and an --insecure run taking an unsigned robot
are tests/integration/test_signing.py's. The live view given the run's key
(`apq_tools watch --key`) draws the real run through the forged records. 5x5, 100 trials: about 13 s."""
from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from harness import (REPO, ROBOTS, SIM, TEST_KEY, Listener, bus_url, finish_run, lcm_url, robot_bin, run_system,
                     wait_for_hellos)

sys.path.insert(0, str(REPO / "host_tools"))
from apq_tools import sign  # noqa: E402
from apq_tools.repo import import_types  # noqa: E402
from apq_tools.verify import verify_log  # noqa: E402

ATTACKER = Path(__file__).with_name("attacker.py")
TRIALS, SEED, RUN_ID = 100, 5, 0xA77AC5
KEY = bytes(range(32))


def key_file(folder: Path, name: str, key: bytes) -> Path:
    path = folder / name
    path.write_bytes(key)
    path.chmod(0o600)
    return path


def start_watcher(port, *extra):
    """`apq_tools watch` on the run's records bus until the run's end, returned once it drew its first frame."""
    p = subprocess.Popen([sys.executable, "-m", "apq_tools", "watch", "--lcm-url", lcm_url(port), "--plain",
                          "--ascii", "--rate", "5", "--until-end", "--timeout", "120", *extra],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO,
                         env={**os.environ, "PYTHONPATH": str(REPO / "host_tools")})
    first = p.stdout.readline()
    assert first.startswith("---- frame 1"), first + p.stderr.read()
    return p


def last_frame(p) -> str:
    try:
        out, err = p.communicate(timeout=150)
    except subprocess.TimeoutExpired:
        p.kill()
        out, err = p.communicate()
    assert p.returncode == 0, err
    return out.rsplit("---- frame", 1)[-1]


def run(port, folder, sim_args, robot_args, attack=None, trials=TRIALS, timeout=60, grace=5, every=None,
        init="informed", ahead=None, watchers=()):
    """The simulator and both robots of 5x5 on test port `port` (robot_args: one list per robot), with an
    attacker process (attacker.py MODE) hearing the run from before its start when `attack` is given, and
    a live view (`apq_tools watch`) for each list of its options in `watchers` (their last frames:
    res.watched)."""
    log = folder / f"records-{port}.lcmlog"
    listener = Listener(port, run_id=RUN_ID)
    views = [start_watcher(port, *w) for w in watchers]
    attacker = None
    if attack:
        attacker = subprocess.Popen([sys.executable, str(ATTACKER), attack, *(bus_url(port, b) for b in
                                     ("step", "answer", "records")), "APQ_",
                                     *([str(every or 5)] if every or ahead else []),
                                     *([str(ahead)] if ahead else [])],
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert attacker.stdout.readline().strip() == "listening", attacker.stderr.read()
    robots = [subprocess.Popen([str(robot_bin("5x5")), "--id", str(i), "--init", init, "--seed", str(SEED),
                                "--lcm-url", lcm_url(port), "--quiet", "--idle-timeout", "10",
                                "--run-id", str(RUN_ID), *robot_args[i]],
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True) for i in ROBOTS]
    # As sim-run does: the simulator starts once every robot listens. A robot
    # still starting when step 1 goes out would hear only the attacker's steps
    # (forged ahead of the run) until the re-send, and refuse them as a keyed
    # robot without a valid step must (the start window, docs/DESIGN.md).
    wait_for_hellos(port, robots, run_id=RUN_ID)
    sim = subprocess.Popen([str(SIM), "--map", str(REPO / "maps" / "5x5.map"), "--trials", str(trials),
                            "--seed", str(SEED), "--lcm-url", lcm_url(port), "--progress", "0",
                            "--run-id", str(RUN_ID), "--records-log", str(log), *sim_args],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        res = finish_run(sim, robots, listener, log, timeout, robot_grace=grace)
    finally:
        sent = ""
        if attacker is not None:
            attacker.terminate()
            sent = attacker.communicate(timeout=10)[0].strip()
    res.attacker_sent = sent
    res.log = log
    res.watched = [last_frame(v) for v in views]
    return res


@pytest.fixture(scope="module")
def keys():
    with tempfile.TemporaryDirectory(prefix="apq-attacks-") as d:
        folder = Path(d)
        yield folder, key_file(folder, "run.key", KEY)


@pytest.fixture(scope="module")
def clean(keys):
    """The keyed run without an attacker."""
    folder, key = keys
    res = run(7915, folder, ["--key-file", key], [["--key-file", key]] * 2)
    assert res.sim_rc == 0, res.sim_err
    assert res.robot_rcs == [0, 0], res.robot_errs
    assert len(res.rec.trials) == TRIALS
    return res


def same_run(res, clean):
    assert res.sim_rc == 0, res.sim_err
    assert res.robot_rcs == [0, 0], res.robot_errs
    assert res.checksums() == clean.checksums()
    assert [(t.trial, t.steps) for t in res.rec.trials] == [(t.trial, t.steps) for t in clean.rec.trials]


def sig_counts(m) -> dict:
    return {k: getattr(m, "sig_" + k) for k in ("accepted", "unsigned", "bad_mac", "unknown_sender", "replayed")}


def test_forged_steps_answers_and_records_are_dropped_and_counted(keys, clean):
    folder, key = keys
    res = run(7916, folder, ["--key-file", key], [["--key-file", key]] * 2, attack="forge", every=1, ahead=20,
              watchers=[["--key", str(key)]])
    same_run(res, clean)
    assert "STEP unsigned=" in res.attacker_sent and "ACTION other key=" in res.attacker_sent, res.attacker_sent
    assert "record unsigned=" in res.attacker_sent
    end = sig_counts(res.finished[0])
    assert end["unsigned"] > 0 and end["bad_mac"] > 0, end  # the forged answers
    for rid in ROBOTS:
        rep = sig_counts(res.rec.reports[rid])
        assert rep["unsigned"] > 0 and rep["bad_mac"] > 0, (rid, rep)  # the forged steps
    summary = res.rec.summaries[0]["signing"]
    assert summary["sim"]["bad_mac"] == end["bad_mac"] and summary["robot0"]["unsigned"] > 0
    # The simulator's records log holds none of the forged records; the records bus, heard live, did carry them.
    assert verify_log(res.log, KEY, import_types(REPO)).ok
    assert any(r.message == "forged" for r in res.live.runs)
    assert not any(r.message == "forged" for r in res.rec.runs)
    # The live view given the key draws the real run to its end, not the forged ABORTED record it would end
    # on otherwise, and counts the forged records it dropped (without the key: test_watch_state.py).
    keyed, = res.watched
    assert "FINISHED" in keyed and "forged" not in keyed, keyed
    assert f"trial {TRIALS} / {TRIALS}" in keyed, keyed
    dropped = re.search(r"signatures: (\d+) verified, dropped (\d+) unsigned, (\d+) bad-mac", keyed)
    assert dropped and int(dropped.group(2)) > 0 and int(dropped.group(3)) > 0, keyed


def test_replayed_datagrams_are_dropped_and_counted(keys, clean):
    folder, key = keys
    res = run(7917, folder, ["--key-file", key], [["--key-file", key]] * 2, attack="replay")
    same_run(res, clean)
    assert "STEP replayed=" in res.attacker_sent and "ACTION replayed=" in res.attacker_sent, res.attacker_sent
    assert sig_counts(res.finished[0])["replayed"] > 0
    for rid in ROBOTS:
        assert sig_counts(res.rec.reports[rid])["replayed"] > 0, rid
    assert verify_log(res.log, KEY, import_types(REPO)).ok


def test_without_a_key_the_forger_changes_the_run(keys):
    """The control: the forger (on every step, 20 steps ahead: a Python process hears a step after the robots)
    against an unkeyed (--insecure) run has its steps taken: the robots run ahead of the simulator, whose
    steps they then drop as stale, until a robot silent for 1 s ends
    the run (exit 3; the robots, still waiting for their next step, are killed), or they learn from forged
    steps (other checksums)."""
    folder, _ = keys
    short = ["--insecure", "--step-cap", "10", "--timeout", "1"]
    ref = run(7918, folder, short, [["--insecure"]] * 2, trials=20, init="uninformed")
    assert ref.sim_rc == 0, ref.sim_err
    res = run(7919, folder, short, [["--insecure"]] * 2, trials=20, attack="forge", every=1, ahead=20,
              grace=0.5, init="uninformed")
    checksums = [res.rec.reports[i].q_checksum if i in res.rec.reports else None for i in ROBOTS]
    assert res.sim_rc != 0 or checksums != ref.checksums() or \
        [(t.trial, t.steps) for t in res.rec.trials] != [(t.trial, t.steps) for t in ref.rec.trials]


def test_a_duplicating_network_still_gives_a_records_log_that_verifies(tmp_path):
    """The simulator's --dup-rate receives some datagrams twice: a robot's report, taken twice, is relayed into
    the records log once (the same counter twice would be a replay)."""
    log = tmp_path / "records.lcmlog"
    res = run_system(7994, trials=50, seed=2, sim_extra=["--dup-rate", "0.5", "--fault-seed", "2",
                                                         "--records-log", str(log)])
    assert res.sim_rc == 0, res.sim_err
    result = verify_log(log, TEST_KEY, import_types(REPO))
    assert result.ok, result.bad
    assert result.by_sender[0] >= 1 and result.by_sender[1] >= 1
