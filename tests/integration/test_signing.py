"""Signed messages between the C processes (issue 18; firmware/apq_sig.h,
proc/proc_key.h): a keyed run learns what the batch runner learns and every
record of its log verifies; forged, unsigned and replayed steps and answers
published into a keyed run are dropped and counted and change nothing; a
robot with the wrong key, or with none, is refused at once (exit 2, with
what to do); --insecure lets an unsigned robot in. Small runs: seconds.
(The fuller attacker suite is tests/integration/test_attacks.py's.)"""
from __future__ import annotations

import os
import subprocess
import threading
import time

import lcm
import pytest

from harness import (INSECURE, KEY_ARGS, REPO, ROBOTS, SIM, TEST_KEY, apq, batch_run, bus_url, lcm_url, reaped,
                     robot_bin, run_system, sign, wait_all)

TRIALS, SEED, INIT = 300, 3, "informed"


def key_file(tmp_path, key=None, name="other.key"):
    path = tmp_path / name
    path.write_bytes(key if key is not None else os.urandom(32))
    path.chmod(0o600)
    return path


@pytest.fixture(scope="module")
def clean():
    """The keyed run without an attacker."""
    return run_system(7986, init=INIT, seed=SEED, trials=TRIALS)


def test_keyed_run_learns_what_the_batch_runner_learns_and_its_log_verifies(clean):
    assert clean.sim_rc == 0, clean.sim_err
    assert clean.robot_rcs == [0, 0], clean.robot_errs
    _, sums = batch_run("5x5", INIT, SEED, TRIALS)
    assert clean.checksums() == sums
    signing = clean.rec.summaries[-1]["signing"]
    assert signing["keyed"] is True and signing["insecure"] is False
    assert signing["sim"]["accepted"] > 0
    assert all(signing["sim"][k] == 0 for k in ("unsigned", "bad_mac", "unknown_sender", "replayed"))
    for rid in ROBOTS:
        rob = signing[f"robot{rid}"]
        assert rob["keyed"] is True and rob["accepted"] > 0
        assert all(rob[k] == 0 for k in ("unsigned", "bad_mac", "unknown_sender"))
    end = clean.finished[0]
    assert end.sig_keyed == 1 and end.sig_accepted == signing["sim"]["accepted"]


def test_records_log_verifies(tmp_path):
    """Every record of the log carries a valid MAC: the simulator's own
    (sender 8, counters growing), a relayed ROBOT report its robot's."""
    log = tmp_path / "records.lcmlog"
    res = run_system(7987, init="informed", seed=1, trials=50, sim_extra=("--records-log", str(log)))
    assert res.sim_rc == 0, res.sim_err
    last = -1
    events = list(lcm.EventLog(str(log), "r"))
    assert len(events) > 50
    for ev in events:
        opened = sign.open_signed(TEST_KEY, ev.channel, ev.data)
        assert opened.verdict == sign.OK, ev.channel
        if ev.channel == "APQ_ROBOT":
            assert opened.sender == apq.robot_report_t.decode(opened.msg).robot_id
        else:
            assert opened.sender == sign.SENDER_SIM and opened.counter > last
            last = opened.counter


def forger(port):
    """An attacker on the run's buses: it captures steps and, for as long as
    the simulator runs, republishes old ones (replays), and publishes steps
    and answers of the right run signed with another key or not at all."""
    other = os.urandom(32)

    def act(listener, procs):
        captured = []
        tap = lcm.LCM(bus_url(port, "step"))
        tap.subscribe("APQ_STEP", lambda ch, data: captured.append(data))

        def loop():
            counter = time.time_ns() // 1000 + 10**9  # far ahead: a forged counter must not matter
            # Until step 2 is out: the robots have verified a step, so forgeries
            # can no longer stop them at start (DESIGN.md, signed messages); no
            # sleep, which a fast run would outlast.
            while procs["sim"].poll() is None and not any(apq.step_t.decode(d).seq >= 2 for d in captured[-3:]):
                tap.handle_timeout(5)
            while procs["sim"].poll() is None:
                tap.handle_timeout(5)
                step = apq.step_t.decode(captured[-1])
                step.seq += 1  # the next step, as a forger would guess it
                step.pos = [0, 1, 0, 0]
                body = step.encode()
                counter += 1
                listener.publish("APQ_STEP", sign.sign(other, sign.SENDER_SIM, counter, "APQ_STEP", body))
                listener.publish("APQ_STEP", body)
                listener.publish("APQ_STEP", captured[0])  # a replay of the first step of the run
                act_msg = apq.action_t()
                act_msg.run_id, act_msg.seq, act_msg.robot_id, act_msg.action = 1, step.seq - 1, 0, 1
                body = act_msg.encode()
                listener.publish("APQ_ACTION", sign.sign(other, 0, counter, "APQ_ACTION", body))
                listener.publish("APQ_ACTION", body)
                time.sleep(0.01)
        threading.Thread(target=loop, daemon=True).start()
    return act


def test_forged_unsigned_and_replayed_messages_are_counted_and_change_nothing(clean):
    dirty = run_system(7988, init=INIT, seed=SEED, trials=TRIALS, during=forger(7988))
    assert dirty.sim_rc == 0, dirty.sim_err
    assert dirty.robot_rcs == [0, 0], dirty.robot_errs
    assert dirty.checksums() == clean.checksums()
    assert [(t.trial, t.steps) for t in dirty.rec.trials] == [(t.trial, t.steps) for t in clean.rec.trials]
    signing = dirty.rec.summaries[-1]["signing"]
    assert signing["sim"]["bad_mac"] > 0 and signing["sim"]["unsigned"] > 0
    for rid in ROBOTS:
        rob = signing[f"robot{rid}"]
        assert rob["bad_mac"] > 0 and rob["unsigned"] > 0 and rob["replayed"] > 0, rob
        rep = dirty.rec.reports[rid]
        assert (rep.sig_bad_mac, rep.sig_unsigned, rep.sig_replayed) == (rob["bad_mac"], rob["unsigned"],
                                                                         rob["replayed"])


def test_forged_hellos_at_the_start_do_not_get_a_robot_refused(clean):
    """The start window (DESIGN.md, signed messages): a forger sending as robot 1, from before the simulator
    listens, a flood of hellos unsigned and signed with another key, cannot have robot 1 refused, since its
    own valid messages come within the simulator's wait; the run is the clean one, the forgeries counted.
    (Refusing on the first three unverifiable messages, as the simulator did, ended this run with exit 2.)"""
    other = os.urandom(32)

    def flood(listener, procs):
        hello = apq.action_t()
        hello.run_id, hello.robot_id, hello.seq, hello.action = 1, 1, apq.action_t.SEQ_HELLO, apq.action_t.ACTION_NONE
        body = hello.encode()
        counter, end = time.time_ns() // 1000 + 10**9, time.monotonic() + 1.5  # three times the wait
        sent = 0
        while time.monotonic() < end and procs["sim"].poll() is None:
            counter += 1
            listener.publish("APQ_ACTION", sign.sign(other, 1, counter, "APQ_ACTION", body))
            listener.publish("APQ_ACTION", body)
            sent += 2
            if sent % 200 == 0:
                time.sleep(0.001)  # a flood, not a busy loop that starves the run on two cores
        assert sent >= 100

    res = run_system(7992, init=INIT, seed=SEED, trials=TRIALS, during=flood)
    assert res.sim_rc == 0, res.sim_err
    assert res.robot_rcs == [0, 0], res.robot_errs
    assert res.checksums() == clean.checksums()
    end = res.finished[0]
    assert end.sig_bad_mac > 0 and end.sig_unsigned > 0, (end.sig_bad_mac, end.sig_unsigned)


def start(port, robot_keys, sim_key=KEY_ARGS, sim_extra=()):
    robots = [subprocess.Popen([str(robot_bin("5x5")), *robot_keys[i], "--id", str(i), "--lcm-url", lcm_url(port),
                                "--quiet", "--idle-timeout", "20"], stderr=subprocess.PIPE, text=True)
              for i in ROBOTS]
    sim = subprocess.Popen([str(SIM), *sim_key, "--map", str(REPO / "maps/5x5.map"), "--trials", "50",
                            "--lcm-url", lcm_url(port), "--progress", "0", "--startup-timeout", "20", *sim_extra],
                           stderr=subprocess.PIPE, text=True)
    return sim, robots


def test_robot_with_the_wrong_key_is_refused_at_once(tmp_path):
    sim, robots = start(7989, [KEY_ARGS, ("--key-file", str(key_file(tmp_path)))])
    with reaped(sim, robots):
        sim_err, errs = wait_all(sim, robots, 15, 15)  # well within the start timeout (20 s)
    assert sim.returncode == 2, sim_err
    assert "robot 1: its messages fail their MAC" in sim_err and "wrong key?" in sim_err
    assert robots[1].returncode == 2, errs[1]
    assert "the simulator's steps fail their MAC" in errs[1] and "wrong key?" in errs[1]
    assert robots[0].returncode == 0, errs[0]


def test_robot_without_a_key_in_a_keyed_run_is_refused_at_once():
    sim, robots = start(7990, [KEY_ARGS, INSECURE])
    with reaped(sim, robots):
        sim_err, errs = wait_all(sim, robots, 15, 25)
    assert sim.returncode == 2, sim_err
    assert ("robot 1: its messages are unsigned" in sim_err and "--key-file" in sim_err
            and "--insecure" in sim_err), sim_err
    # without either option a process does not start
    r = subprocess.run([str(robot_bin("5x5")), "--id", "0"], capture_output=True, text=True, timeout=10)
    assert r.returncode == 2 and "--key-file" in r.stderr and "--insecure" in r.stderr
    r = subprocess.run([str(SIM), "--map", str(REPO / "maps/5x5.map")], capture_output=True, text=True, timeout=10)
    assert r.returncode == 2 and "--key-file" in r.stderr and "--insecure" in r.stderr


def test_insecure_simulator_accepts_an_unsigned_robot():
    sim, robots = start(7991, [KEY_ARGS, INSECURE], sim_key=(*KEY_ARGS, "--insecure"))
    with reaped(sim, robots):
        sim_err, errs = wait_all(sim, robots, 60, 20)
    assert sim.returncode == 0, sim_err
    assert [p.returncode for p in robots] == [0, 0], errs
    _, sums = batch_run("5x5", "informed", 1, 50)
    assert f"Q checksums {sums[0]:08x} {sums[1]:08x}" in sim_err
