"""Attacks on a keyed run (issue 18), with the real processes over LCM: an
attacker that hears the run and forges steps, answers and records
(attacker.py forge), one that replays the run's own datagrams (attacker.py
replay), a robot with the wrong key and a robot without a key. Each keyed
run either ends with the Q checksums and trials of the same run without the
attacker, the forgeries dropped and counted (RUN and ROBOT records), or is
refused at once with a clear message and exit 2. An --insecure run takes an
unsigned robot, and the forger, which a keyed run shrugs off, changes an
unkeyed one (so these tests can fail). 5x5, 100 trials: about 30 s in all."""
from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from harness import REPO, ROBOTS, SIM, Listener, bus_url, finish_run, lcm_url, robot_bin

sys.path.insert(0, str(REPO / "host_tools"))
from apq_tools import sign  # noqa: E402
from apq_tools.repo import import_types  # noqa: E402
from apq_tools.verify import verify_log  # noqa: E402

ATTACKER = Path(__file__).with_name("attacker.py")
TRIALS, SEED, RUN_ID = 100, 5, 0xA77AC5
KEY, WRONG = bytes(range(32)), bytes(range(50, 82))


def key_file(folder: Path, name: str, key: bytes) -> Path:
    path = folder / name
    path.write_bytes(key)
    path.chmod(0o600)
    return path


def run(port, folder, sim_args, robot_args, attack=None, trials=TRIALS, timeout=60, grace=5, every=None):
    """The simulator and both robots of 5x5 on test port `port` (robot_args: one list per robot), with an
    attacker process (attacker.py MODE) hearing the run from before its start when `attack` is given."""
    log = folder / f"records-{port}.lcmlog"
    listener = Listener(port, run_id=RUN_ID)
    attacker = None
    if attack:
        attacker = subprocess.Popen([sys.executable, str(ATTACKER), attack, *(bus_url(port, b) for b in
                                     ("step", "answer", "records")), "APQ_",
                                     *([str(every)] if every else [])],
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert attacker.stdout.readline().strip() == "listening", attacker.stderr.read()
    robots = [subprocess.Popen([str(robot_bin("5x5")), "--id", str(i), "--init", "uninformed", "--seed", str(SEED),
                                "--lcm-url", lcm_url(port), "--quiet", "--idle-timeout", "10",
                                "--run-id", str(RUN_ID), *robot_args[i]],
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True) for i in ROBOTS]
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
    return res


@pytest.fixture(scope="module")
def keys():
    with tempfile.TemporaryDirectory(prefix="apq-attacks-") as d:
        folder = Path(d)
        yield folder, key_file(folder, "run.key", KEY), key_file(folder, "wrong.key", WRONG)


@pytest.fixture(scope="module")
def clean(keys):
    """The keyed run without an attacker."""
    folder, key, _ = keys
    res = run(7986, folder, ["--key-file", key], [["--key-file", key]] * 2)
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
    folder, key, _ = keys
    res = run(7987, folder, ["--key-file", key], [["--key-file", key]] * 2, attack="forge")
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


def test_replayed_datagrams_are_dropped_and_counted(keys, clean):
    folder, key, _ = keys
    res = run(7988, folder, ["--key-file", key], [["--key-file", key]] * 2, attack="replay")
    same_run(res, clean)
    assert "STEP replayed=" in res.attacker_sent and "ACTION replayed=" in res.attacker_sent, res.attacker_sent
    assert sig_counts(res.finished[0])["replayed"] > 0
    for rid in ROBOTS:
        assert sig_counts(res.rec.reports[rid])["replayed"] > 0, rid
    assert verify_log(res.log, KEY, import_types(REPO)).ok


@pytest.mark.parametrize("robot1,why", [
    ("wrong key", "fail their MAC"),
    ("no key, --insecure", "unsigned"),
])
def test_a_robot_that_cannot_sign_for_the_run_is_refused_at_once(keys, robot1, why):
    folder, key, wrong = keys
    args = ["--key-file", wrong] if robot1 == "wrong key" else ["--insecure"]
    start = time.monotonic()
    res = run(7989 if robot1 == "wrong key" else 7990, folder, ["--key-file", key], [["--key-file", key], args],
              timeout=30, grace=1)
    assert res.sim_rc == 2, res.sim_err
    assert "robot 1" in res.sim_err and why in res.sim_err, res.sim_err
    assert time.monotonic() - start < 15  # the startup timeout is 30 s: refused, not timed out
    assert not res.rec.trials


def test_a_robot_without_key_or_insecure_exits_2():
    r = subprocess.run([str(robot_bin("5x5")), "--id", "0", "--init", "informed", "--lcm-url", lcm_url(7991)],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "--key-file" in r.stderr and "--insecure" in r.stderr, r.stderr


def test_an_insecure_run_takes_an_unsigned_robot(keys, clean):
    """The simulator --insecure with the key: robot 0 signs, robot 1 (as a third-party robot that cannot sign)
    does not; the same run, robot 1's messages counted as unsigned."""
    folder, key, _ = keys
    res = run(7991, folder, ["--key-file", key, "--insecure"], [["--key-file", key], ["--insecure"]])
    same_run(res, clean)
    assert sig_counts(res.finished[0])["unsigned"] > 0


def test_without_a_key_the_forger_changes_the_run(keys):
    """The control: the same forger (on every step) against an unkeyed (--insecure) run has its steps taken: the
    robots run ahead of the simulator, whose steps they then drop as stale (a short run; a robot silent for
    1 s ends it), or they learn from forged steps."""
    folder, _, _ = keys
    short = ["--insecure", "--step-cap", "50", "--timeout", "1"]
    ref = run(7992, folder, short, [["--insecure"]] * 2, trials=2)
    assert ref.sim_rc == 0, ref.sim_err
    res = run(7993, folder, short, [["--insecure"]] * 2, trials=2, attack="forge", every=1, grace=2)
    checksums = [res.rec.reports[i].q_checksum if i in res.rec.reports else None for i in ROBOTS]
    assert res.sim_rc != 0 or checksums != ref.checksums() or \
        [(t.trial, t.steps) for t in res.rec.trials] != [(t.trial, t.steps) for t in ref.rec.trials]
