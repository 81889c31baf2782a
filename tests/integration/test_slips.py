"""The operator slips of issue 18 closed: a robot restarted on its checkpoint
without --resume refuses (exit 2) instead of overwriting it, --fresh keeps the
old file aside (resumable) instead of deleting it, and a robot that drops
steps as out of sequence says so instead of only "no step from the
simulator". One robot against the harness's fake simulator (ports 7974,
7975); each test takes about a second."""
import subprocess

from harness import KEY_ARGS, ROM_5X5, FakeSimulator, lcm_url, robot_bin

ROBOT = robot_bin("5x5")


def robot_cmd(port, *extra):
    return [str(ROBOT), "--id", "0", "--init", "informed", "--seed", "1", "--lcm-url", lcm_url(port),
            "--idle-timeout", "0.5", *KEY_ARGS, *extra]


def run_robot(port, *extra):
    r = subprocess.run(robot_cmd(port, *extra), capture_output=True, text=True, timeout=30)
    return r.returncode, r.stderr


def drive_one_step(port, *extra):
    """A robot that answers step 1 of the fake simulator, then is stopped (its checkpoint then holds step 1)."""
    fake = FakeSimulator(port, ROM_5X5)
    robot = subprocess.Popen(robot_cmd(port, *extra), stderr=subprocess.PIPE, text=True)
    try:
        fake.drive(robot, until=lambda f: any(a.seq == 1 for a in f.actions))
        robot.terminate()
        _, err = robot.communicate(timeout=10)
    finally:
        if robot.poll() is None:
            robot.kill()
            robot.wait()
    assert any(a.seq == 1 for a in fake.actions), err
    return robot.returncode, err


def folder(path):
    return {p.name: p.read_bytes() for p in path.iterdir()}


def test_an_existing_checkpoint_needs_resume_or_fresh(tmp_path):
    port = 7974
    ck = tmp_path / "r.ckpt"
    rc, err = drive_one_step(port, "--checkpoint", str(ck))
    assert rc == 0, err
    saved = folder(tmp_path)
    assert set(saved) == {"r.ckpt", "r.ckpt.journal"}

    # The slip: restarted without --resume. Refused before anything is written.
    rc, err = run_robot(port, "--checkpoint", str(ck))
    assert rc == 2, err
    assert f"--checkpoint {ck} exists" in err and "--resume" in err and "--fresh" in err, err
    assert folder(tmp_path) == saved
    # --fresh with --resume, or without --checkpoint: usage errors, nothing touched.
    rc, err = run_robot(port, "--checkpoint", str(ck), "--fresh", "--resume")
    assert rc == 2 and "--fresh and --resume exclude each other" in err, err
    rc, err = run_robot(port, "--fresh")
    assert rc == 2 and "--fresh needs --checkpoint FILE" in err, err
    assert folder(tmp_path) == saved

    # --resume continues at step 1 (it would have said "at step 0" after an overwrite).
    rc, err = run_robot(port, "--checkpoint", str(ck), "--resume")
    assert rc == 3 and f"resumed from {ck} at step 1 " in err, err
    saved = folder(tmp_path)

    # --fresh: the old checkpoint and journal kept aside, bytes unchanged, a new one in FILE.
    rc, err = run_robot(port, "--checkpoint", str(ck), "--fresh")
    assert rc == 3, err
    aside = [p for p in tmp_path.iterdir() if p.name.startswith("r.ckpt.old-") and not p.name.endswith(".journal")]
    assert len(aside) == 1, sorted(folder(tmp_path))
    kept = aside[0]
    assert f"--fresh: the old checkpoint {ck} is kept as {kept}" in err, err
    assert kept.read_bytes() == saved["r.ckpt"]
    assert (tmp_path / (kept.name + ".journal")).read_bytes() == saved["r.ckpt.journal"]
    assert ck.exists() and ck.read_bytes() != saved["r.ckpt"]  # the fresh robot's, at step 0
    # The kept file is a checkpoint like any other: resumable where it is.
    rc, err = run_robot(port, "--checkpoint", str(kept), "--resume")
    assert rc == 3 and f"resumed from {kept} at step 1 " in err, err
    # A second --fresh in the same second finds another name: nothing is overwritten.
    before = folder(tmp_path)
    rc, err = run_robot(port, "--checkpoint", str(ck), "--fresh")
    assert rc == 3, err
    after = folder(tmp_path)
    assert all(after.get(name) == data for name, data in before.items() if name != "r.ckpt"
               and not name.startswith("r.ckpt.journal")), sorted(after)
    assert len([n for n in after if n.startswith("r.ckpt.old-") and not n.endswith(".journal")]) == 2


def test_a_robot_says_it_drops_steps_out_of_sequence():
    """A fresh robot on a simulator already at step 82956 (the restart of
    issue 18) takes none of its steps; it says so with their count and range,
    and its idle message says why it heard "no step"."""
    port = 7975
    fake = FakeSimulator(port, ROM_5X5)
    robot = subprocess.Popen(robot_cmd(port, "--quiet"), stderr=subprocess.PIPE, text=True)
    sent = [82956] * 3 + list(range(12, 41))
    try:
        for seq in sent:
            fake.step.seq = seq
            fake.publish_step()
            fake.lc.handle_timeout(20)
        _, err = robot.communicate(timeout=30)  # idles out 0.5 s after the last step
    finally:
        if robot.poll() is None:
            robot.kill()
            robot.wait()
    assert robot.returncode == 3, err
    assert not [a for a in fake.actions if a.seq > 0]  # nothing answered
    lines = [ln for ln in err.splitlines() if "out of sequence (expected seq 1, got " in ln]
    assert lines, err
    assert lines[0].startswith("robot 0: dropped 1 step out of sequence (expected seq 1, got 82956; 1 in all): "
                               "is another simulator or an old run on this bus?"), err
    heard = int(lines[-1].split(" in all")[0].rsplit(" ", 1)[1])
    assert 1 < heard <= len(sent), err  # the rest summed on later lines (UDP may lose some)
    assert sum(int(ln.split("dropped ")[1].split(" ")[0]) for ln in lines) == heard, err
    assert f"no step from the simulator for 0.5 s (before that, {heard} dropped as out of sequence)" in err, err
