"""Every program refuses a bad option, a bad LCM URL or a file it cannot write
at start, with exit 2 and a message naming the bad thing (issue 18: an
invalid URL and an unwritable --checkpoint used to exit 1, `apq_batch --seeds`
ending at 2^64 - 1 died with SIGSEGV). One row per (program, bad input); a
few rows check that the good path still exits 0 (sim-run's good path, whose
fresh run folders give robots no old checkpoint to refuse, is
tests/python's). Each process runs only until it fails, at start: the whole
table takes a few seconds. The bridge on /dev/null opens LCM on the default
URL before it refuses the device, at start, before any lockstep."""
import os
import subprocess
import sys

import pytest

from harness import REPO, SIM, batch_bin, robot_bin

BIN = REPO / "build" / "bin"
MAP = str(REPO / "maps" / "5x5.map")
# --insecure: the rows are about other inputs; the key's own rows come first.
ROBOT = [str(robot_bin("5x5")), "--id", "0", "--idle-timeout", "0.3", "--quiet", "--insecure"]
BATCH = [str(batch_bin("5x5")), "--map", MAP, "--trials", "3"]
SIM_ = [str(SIM), "--map", MAP, "--trials", "3", "--startup-timeout", "0.3", "--progress", "0", "--insecure"]
BRIDGE = [str(BIN / "apq_bridge"), "--id", "0", "--idle-timeout", "0.3", "--insecure"]
JOINT = [str(BIN / "apq_joint"), "--map", MAP]
PARAMS = [str(BIN / "apq_params")]
ROMGEN = [str(BIN / "apq_romgen"), "--map", MAP]
TOOLS = [sys.executable, "-m", "apq_tools"]
MAX = "18446744073709551615"  # 2^64 - 1

# {tmp}: the test's folder. {bad}: a path no one can write, even root (its folder is a regular file).
# (id, command, exit status, words of stderr)
ROWS = [
    # apq_sim
    ("sim bad option", SIM_ + ["--bogus"], 2, ["unrecognized option '--bogus'"]),
    ("sim bad value", SIM_ + ["--timeout", "abc"], 2, ["--timeout expects a number, got 'abc'"]),
    ("sim without key", SIM_[:-1], 2, ["no run key", "--key-file", "--insecure"]),
    ("sim missing key file", SIM_[:-1] + ["--key-file", "{tmp}/none.key"], 2, ["--key-file", "{tmp}/none.key"]),
    ("sim missing map", [str(SIM), "--map", "{tmp}/none.map", "--insecure"], 2, ["{tmp}/none.map", "cannot open"]),
    ("sim udpm url without port", SIM_ + ["--lcm-url", "udpm://nonsense"], 2, ["'udpm://nonsense' names no port"]),
    ("sim unknown provider", SIM_ + ["--lcm-url", "bogus://x"], 2, ["cannot open LCM provider 'bogus://x'"]),
    ("sim bad step url", SIM_ + ["--step-url", "bogus://x"], 2, ["'bogus://x' (the step bus)"]),
    ("sim bad records url", SIM_ + ["--records-url", "bogus://x"], 2, ["'bogus://x' (the records bus)"]),
    ("sim unwritable records log", SIM_ + ["--records-log", "{bad}"], 2, ["records log {bad}"]),
    ("sim unwritable policy log", SIM_ + ["--policy-log", "{bad}"], 2, ["--policy-log {bad}"]),
    ("sim help", [str(SIM), "--help"], 0, []),
    # apq_robot
    ("robot without key", ROBOT[:-1], 2, ["no run key", "--key-file", "--insecure"]),
    ("robot missing key file", ROBOT[:-1] + ["--key-file", "{tmp}/none.key"], 2, ["--key-file", "{tmp}/none.key"]),
    ("robot bad option", ROBOT + ["--bogus"], 2, ["unrecognized option '--bogus'"]),
    ("robot id out of range", ROBOT + ["--id", "9"], 2, ["--id 9 is out of range"]),
    ("robot udpm url without port", ROBOT + ["--lcm-url", "udpm://nonsense"], 2, ["'udpm://nonsense' names no port"]),
    ("robot bad step url", ROBOT + ["--step-url", "bogus://x"], 2, ["'bogus://x' (the step bus)"]),
    ("robot bad answer url", ROBOT + ["--answer-url", "bogus://x"], 2, ["'bogus://x' (the answer bus)"]),
    ("robot checkpoint in a missing folder", ROBOT + ["--checkpoint", "{tmp}/no/ck"], 2,
     ["--checkpoint", "{tmp}/no/ck"]),
    ("robot unwritable checkpoint", ROBOT + ["--checkpoint", "{bad}"], 2, ["--checkpoint", "{bad}"]),
    ("robot checkpoint path too long", ROBOT + ["--checkpoint", "x" * 501], 2, ["--checkpoint is longer than 500"]),
    ("robot checkpoint a folder", ROBOT + ["--checkpoint", "{tmp}"], 2, ["--checkpoint {tmp} is not a regular file"]),
    ("robot resume without file", ROBOT + ["--checkpoint", "{tmp}/ck", "--resume"], 2,
     ["refusing to resume", "{tmp}/ck"]),
    ("robot fresh and resume", ROBOT + ["--checkpoint", "{tmp}/ck", "--fresh", "--resume"], 2,
     ["--fresh and --resume exclude each other"]),
    ("robot help", [str(robot_bin("5x5")), "--help"], 0, []),
    # apq_batch
    ("batch bad option", BATCH + ["--bogus"], 2, ["unrecognized option '--bogus'"]),
    ("batch last seed 2^64-1", BATCH + ["--seeds", MAX], 2, [f"--seeds {MAX}: the last seed may be at most"]),
    ("batch range to 2^64-1", BATCH + ["--seeds", f"18446744073709551610-{MAX}"], 2,
     ["the last seed may be at most 18446744073709551614"]),
    ("batch too many seeds", BATCH + ["--seeds", f"0-{MAX}"], 2, [f"--seeds 0-{MAX}: a range A-B must hold"]),
    ("batch range backwards", BATCH + ["--seeds", "5-3"], 2, ["--seeds 5-3: a range A-B must hold"]),
    ("batch unwritable out", BATCH + ["--out", "{bad}"], 2, ["--out {bad}"]),
    ("batch unwritable trials csv", BATCH + ["--trials-csv", "{bad}"], 2, ["--trials-csv {bad}: cannot write"]),
    ("batch unwritable evals csv", BATCH + ["--evals-csv", "{bad}"], 2, ["--evals-csv {bad}: cannot write"]),
    ("batch unwritable policy log", BATCH + ["--policy-log", "{bad}"], 2, ["--policy-log {bad}: cannot write"]),
    ("batch unwritable trace", BATCH + ["--trace", "{bad}"], 2, ["--trace {bad}: cannot write"]),
    ("batch missing map", [str(batch_bin("5x5")), "--map", "{tmp}/none.map"], 2, ["{tmp}/none.map"]),
    ("batch runs", BATCH + ["--seeds", "1-2", "--out", "{tmp}/out", "--jobs", "1"], 0, []),
    ("batch last seeds below 2^64-1", BATCH + ["--seeds", "18446744073709551613-18446744073709551614", "--jobs", "1"],
     0, []),
    # apq_bridge
    ("bridge bad option", BRIDGE + ["--bogus"], 2, ["unrecognized option '--bogus'"]),
    ("bridge missing image", BRIDGE + ["--image", "{tmp}/none.elf"], 2, ["{tmp}/none.elf"]),
    ("bridge missing device", BRIDGE + ["--device", "{tmp}/tty"], 2, ["serial device {tmp}/tty"]),
    ("bridge not a serial device", BRIDGE + ["--device", "/dev/null"], 2, ["/dev/null is not a serial device"]),
    ("bridge udpm url without port", BRIDGE + ["--device", "/dev/null", "--lcm-url", "udpm://nonsense"], 2,
     ["'udpm://nonsense' names no port"]),
    ("bridge bad step url", BRIDGE + ["--device", "/dev/null", "--step-url", "bogus://x"], 2,
     ["'bogus://x' (the step bus)"]),
    # apq_joint
    ("joint bad option", JOINT + ["--bogus"], 2, ["unrecognized option '--bogus'"]),
    ("joint bad method", JOINT + ["--stochastic", "--method", "x"], 2, ["--method", "'x'"]),
    ("joint no map", [str(BIN / "apq_joint")], 2, ["--map FILE is required"]),
    ("joint extra argument", JOINT + ["extra"], 2, ["unexpected argument 'extra'"]),
    ("joint missing map", [str(BIN / "apq_joint"), "--map", "{tmp}/none.map"], 2, ["{tmp}/none.map"]),
    ("joint solves", JOINT, 0, []),
    # apq_params
    ("params bad option", PARAMS + ["--bogus"], 2, ["'--bogus'"]),
    ("params unwritable json", PARAMS + ["--json", "{bad}"], 2, ["--json {bad}: cannot write"]),
    ("params unwritable mk", PARAMS + ["--mk", "{bad}"], 2, ["--mk {bad}: cannot write"]),
    ("params writes", PARAMS + ["--json", "{tmp}/p.json"], 0, []),
    # apq_romgen
    ("romgen bad option", ROMGEN + ["--bogus"], 2, ["unrecognized option '--bogus'"]),
    ("romgen unwritable out", ROMGEN + ["--out", "{bad}"], 2, ["--out {bad}"]),
    ("romgen missing map", [str(BIN / "apq_romgen"), "--map", "{tmp}/none.map", "--info"], 2, ["{tmp}/none.map"]),
    ("romgen info", ROMGEN + ["--info"], 0, []),
    # python -m apq_tools
    ("tools bad command", TOOLS + ["bogus"], 2, ["invalid choice: 'bogus'"]),
    ("sim-run bad option", TOOLS + ["sim-run", "--bogus"], 2, ["unrecognized arguments: --bogus"]),
    ("sim-run bad value", TOOLS + ["sim-run", "--trials", "0"], 2, ["argument --trials: 0 is out of range"]),
    ("sim-run missing map", TOOLS + ["sim-run", "--map", "nosuchmap"], 2, ["--map nosuchmap not found"]),
    ("sim-run unwritable out", TOOLS + ["sim-run", "--out", "{bad}"], 2, ["{bad}"]),
    ("analyze missing log", TOOLS + ["analyze", "{tmp}/none.lcmlog", "--out", "{tmp}/a"], 2,
     ["cannot read log {tmp}/none.lcmlog"]),
    ("csv missing log", TOOLS + ["csv", "{tmp}/none.lcmlog"], 2, ["cannot read log {tmp}/none.lcmlog"]),
    ("watch udpm url without port", TOOLS + ["watch", "--lcm-url", "udpm://nonsense", "--frames", "1"], 2,
     ["'udpm://nonsense' names no port"]),
    ("watch unknown provider", TOOLS + ["watch", "--lcm-url", "bogus://x", "--frames", "1"], 2,
     ["cannot open LCM on bogus://x"]),
    ("watch missing key file", TOOLS + ["watch", "--key", "{tmp}/none.key", "--frames", "1"], 2,
     ["{tmp}/none.key"]),
    ("paper bad option", [sys.executable, "-m", "apq_tools.paper", "report", "--bogus"], 2,
     ["unrecognized arguments: --bogus"]),
    ("paper unwritable docs", [sys.executable, "-m", "apq_tools.paper", "report", "--plan", "quick", "--work",
                               "{tmp}/work", "--docs", "{bad}"], 2, ["{bad}"]),
    ("import-movingai missing map", TOOLS + ["import-movingai", "{tmp}/m.map", "{tmp}/m.scen", "--agents", "2", "-o",
                                             "{tmp}/x.map"], 2, ["{tmp}/m.map"]),
]


@pytest.mark.parametrize("row", ROWS, ids=[r[0] for r in ROWS])
def test_exit_code_and_message(row, tmp_path):
    _, cmd, status, words = row
    (tmp_path / "file").write_text("a regular file, so that nothing can be created under it\n")
    fill = lambda s: s.replace("{tmp}", str(tmp_path)).replace("{bad}", str(tmp_path / "file" / "x"))
    env = dict(os.environ, PYTHONPATH=str(REPO / "host_tools"))
    r = subprocess.run([fill(a) for a in cmd], capture_output=True, text=True, timeout=60, cwd=REPO, env=env,
                       stdin=subprocess.DEVNULL)
    assert r.returncode == status, r.stderr
    for w in words:
        assert fill(w) in r.stderr, (fill(w), r.stderr)
    assert "Traceback" not in r.stderr, r.stderr
