"""Reliability over real LCM: message loss and duplication, robots killed
with SIGKILL and resumed from their checkpoint and journal, signals, and
corrupt checkpoints. The reference for "the same run" is the in-process
batch runner, which test_lcm_system.py shows equal to the LCM system."""
import os
import signal
import subprocess
import time

import pytest

from harness import (KEY_ARGS, REPO, ROBOTS, SIM, Listener, batch_run, lcm_url, read_records, reaped, robot_bin, run_system,
                     wait_all)

FAULTS = ["--drop-rate", "0.2", "--dup-rate", "0.1"]


def robot_cmd(port, rid, init, seed, extra=()):
    return [str(robot_bin("5x5")), *KEY_ARGS, "--id", str(rid), "--init", init, "--seed", str(seed), "--lcm-url", lcm_url(port),
            "--quiet", "--idle-timeout", "20", *extra]


def test_lossy_duplicating_network_gives_exactly_the_same_run():
    trials, seed = 400, 3
    res = run_system(7931, init="uninformed", seed=seed, trials=trials,
                     sim_extra=[*FAULTS, "--fault-seed", "5", "--resend-ms", "0.2"],
                     robot_extra=[*FAULTS, "--fault-seed", "9"])
    assert res.sim_rc == 0, res.sim_err
    _, sums = batch_run("5x5", "uninformed", seed, trials)
    assert res.checksums() == sums
    end = res.finished[0]
    assert end.resends > 0  # faults really happened
    assert res.rec.reports[0].duplicates > 0
    assert "re-send timer fixed, every 0.200 ms" in res.sim_err
    clean = run_system(7932, init="uninformed", seed=seed, trials=trials)
    assert [t.steps for t in res.rec.trials] == [t.steps for t in clean.rec.trials]
    assert [t.states_explored for t in res.rec.trials] == [t.states_explored for t in clean.rec.trials]


@pytest.mark.sanitize_skip(reason="the processes' loss paths run in the test above; the adaptive timer under loss is "
                                  "test_sim_session.c's")
def test_lossy_network_with_the_adaptive_re_send_timer_gives_exactly_the_same_run():
    """The same faults without --resend-ms: the adaptive timer (each robot's
    round trip measured, sim/sim_rto.h) does the re-sending."""
    trials, seed = 400, 3
    res = run_system(7928, init="uninformed", seed=seed, trials=trials, sim_extra=[*FAULTS, "--fault-seed", "5"],
                     robot_extra=[*FAULTS, "--fault-seed", "9"])
    assert res.sim_rc == 0, res.sim_err
    _, sums = batch_run("5x5", "uninformed", seed, trials)
    assert res.checksums() == sums
    assert res.finished[0].resends > 0
    assert "re-send timer adaptive (RFC 6298" in res.sim_err
    timer = next(line for line in res.sim_err.splitlines() if "re-send timer" in line)
    assert f"; {res.finished[0].resends} re-sends, " in timer
    assert "robot 0 SRTT" in timer and "robot 1 SRTT" in timer


def test_robots_killed_and_resumed_lose_and_repeat_nothing(tmp_path):
    port, trials, seed, init = 7933, 4000, 8, "uninformed"
    ckpt = [tmp_path / f"robot{i}.ckpt" for i in ROBOTS]
    extra = lambda i: ["--checkpoint", str(ckpt[i]), "--checkpoint-interval", "0.3"]
    log = tmp_path / "records.lcmlog"
    robots = [subprocess.Popen(robot_cmd(port, i, init, seed, extra(i)), stderr=subprocess.PIPE, text=True)
              for i in ROBOTS]
    sim = subprocess.Popen([str(SIM), *KEY_ARGS, "--map", str(REPO / "maps/5x5.map"), "--trials", str(trials), "--seed",
                            str(seed), "--lcm-url", lcm_url(port), "--progress", "0", "--timeout", "15",
                            "--records-log", str(log)],
                           stderr=subprocess.PIPE, text=True)
    kills = 0
    with reaped(sim, robots):
        for at, victim in ((0.8, 0), (1.6, 1), (2.4, 0), (3.0, 1)):
            time.sleep(max(0.0, at - 0.8 * kills) if kills == 0 else 0.6)
            if sim.poll() is not None:
                break
            os.kill(robots[victim].pid, signal.SIGKILL)
            robots[victim].wait()
            kills += 1
            robots[victim] = subprocess.Popen(robot_cmd(port, victim, init, seed, [*extra(victim), "--resume"]),
                                              stderr=subprocess.PIPE, text=True)
        sim_err, errs = wait_all(sim, robots, 120, 20)
    rec = read_records(log)
    assert kills >= 3, "the run ended before the robots could be killed; make it longer"
    assert sim.returncode == 0, sim_err
    assert sum("resumed from" in e for e in errs) >= 1, errs
    fields, sums = batch_run("5x5", init, seed, trials)
    assert [rec.reports[i].q_checksum for i in ROBOTS] == sums
    assert len(rec.trials) == trials
    assert rec.trials[-1].states_explored == int(fields[2].split("/")[0])


def test_corrupt_or_foreign_checkpoint_is_refused(tmp_path):
    ck = tmp_path / "r.ckpt"
    # a real checkpoint: start a robot with a checkpoint and stop it with SIGTERM
    p = subprocess.Popen(robot_cmd(7934, 0, "informed", 1, ["--checkpoint", str(ck)]), stderr=subprocess.PIPE,
                         text=True)
    time.sleep(0.5)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=10)
    assert p.returncode == 0, err
    good = ck.read_bytes()
    assert len(good) > 40000

    def resume(*extra, init="informed", rid=0):
        r = subprocess.run(robot_cmd(7934, rid, init, 1, ["--checkpoint", str(ck), "--resume", "--idle-timeout",
                                                           "0.5", *extra]), capture_output=True, text=True)
        return r.returncode, r.stderr

    rc, err = resume()
    assert rc == 3 and "resumed from" in err  # the intact one loads (then idles out: no simulator)
    cases = {
        "truncated": good[:len(good) // 2],
        "bit flip in the table": good[:1000] + bytes([good[1000] ^ 1]) + good[1001:],
        "bad magic": b"XXXXXXXX" + good[8:],
        "empty": b"",
    }
    for what, data in cases.items():
        ck.write_bytes(data)
        (tmp_path / "r.ckpt.journal").write_bytes(b"")
        rc, err = resume()
        assert rc == 2, what
        assert "refusing to resume" in err, what
    ck.write_bytes(good)
    rc, err = resume(init="uninformed")
    assert rc == 2 and "other learning parameters" in err
    rc, err = resume(rid=1)
    assert rc == 2 and "belongs to robot 0" in err
    ck.unlink()
    rc, err = resume()
    assert rc == 2 and "cannot open" in err


def test_sigterm_ends_every_process_cleanly(tmp_path):
    port = 7935
    listener = Listener(port)
    log = tmp_path / "records.lcmlog"
    robots = [subprocess.Popen(robot_cmd(port, i, "uninformed", 2, ["--checkpoint", str(tmp_path / f"r{i}")]),
                               stderr=subprocess.PIPE, text=True) for i in ROBOTS]
    sim = subprocess.Popen([str(SIM), *KEY_ARGS, "--map", str(REPO / "maps/5x5.map"), "--trials", "1000000", "--lcm-url",
                            lcm_url(port), "--seed", "2", "--progress", "0", "--records-log", str(log)],
                           stderr=subprocess.PIPE, text=True)
    time.sleep(1.0)
    sim.send_signal(signal.SIGTERM)
    _, sim_err = sim.communicate(timeout=10)
    errs = [p.communicate(timeout=10)[1] for p in robots]
    live, rec = listener.close(), read_records(log)
    assert sim.returncode == 4 and "stopped by a signal" in sim_err
    assert any(r.message == "stopped by a signal" for r in live.runs)  # the ABORTED record went on the bus too
    assert [p.returncode for p in robots] == [0 for _ in ROBOTS], errs
    aborted = [r for r in rec.runs if r.message == "stopped by a signal"]
    assert aborted and aborted[0].trials_done == len(rec.trials) > 0
    for i in ROBOTS:  # final checkpoints were written and are loadable
        assert (tmp_path / f"r{i}").stat().st_size > 40000
