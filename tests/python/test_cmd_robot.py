"""`sim-run --robotK cmd:PROGRAM` (`make sim-run ROBOT1='cmd:python my_robot.py'`): a program of the
user's as a robot, told the run in APQ_* environment variables (runner.cmd_robot_env, lcmtypes/README.md
"Any program as a robot"). The robot here is examples/random_robot.py, written from lcmtypes/README.md."""
from __future__ import annotations

import json
import shlex
import subprocess

from apq_tools.runner import RunConfig, cmd_robot_env, robot_command
from conftest import PY, REPO, port, random_run_id, tool

RANDOM_ROBOT = f"cmd:{PY} examples/random_robot.py"


def config(tmp_path, robots, values=None) -> RunConfig:
    return RunConfig(repo=REPO, map_name="5x5", map_path=REPO / "maps/5x5.map", inits=["informed"],
                     values=values or {"TRIALS": 7, "SEED": 3, "ALPHA0": 0.25}, port=7667, out=tmp_path,
                     log_steps_max_trials=0, prefix="P_", run_id=None, timeout=0, robots=robots)


def test_a_python_robot_of_its_own_plays_robot_1_to_the_end(types, tmp_path):
    run_id = random_run_id()
    trials = 12
    result = tool("sim-run", "--init", "informed", "--trials", trials, "--step-cap", 300, "--port", port(3),
                  "--out", tmp_path, "--run-id", run_id, "--robot1", RANDOM_ROBOT, timeout=120)
    assert result.returncode == 0, result.stderr
    folder = (tmp_path / "latest").resolve()
    run = json.loads((folder / "summary.json").read_text())["runs"][0]
    assert run["status"] == "finished" and run["trials"] == trials and run["run_id"] == run_id
    assert run["init"] == "informed"  # the random robot reports APQ_INIT, as robot 0 does
    rows = (folder / "informed_trials.csv").read_text().splitlines()
    assert len(rows) - 1 == trials and run["missing_trial_records"] == 0
    # robot 0 learned (a checksum of its Q table); the random robot holds no table and says so
    assert run["q_checksums"][1] == "00000000" and run["q_checksums"][0] != "00000000"
    assert run["store"][0]["kind"] == "dense" and run["store"][1] is None
    # its output goes where a robot's goes; the figures that replay the run say why they are not drawn
    assert "random_robot 1: done" in (folder / "informed.robot1.stderr").read_text()
    assert "robot 1 ran a program of your own" in run["message"] and not (folder / "fig_policy.png").exists()
    # commands.txt repeats it: what it was told, then its argv
    line = [ln for ln in (folder / "commands.txt").read_text().splitlines() if "random_robot.py" in ln][0]
    words = shlex.split(line)
    assert words[0] == "env" and f"APQ_RUN_ID={run_id}" in words and "APQ_ROBOT_ID=1" in words
    assert words[-2:] == [PY, "examples/random_robot.py"]


def test_a_robot_program_that_fails_is_reported_like_a_robot(types, tmp_path):
    prog = f"cmd:{PY} -c 'import sys; print(\"bad robot\", file=sys.stderr); sys.exit(3)'"
    result = tool("sim-run", "--init", "informed", "--trials", 5, "--port", port(3), "--out", tmp_path,
                  "--run-id", random_run_id(), "--robot0", prog, timeout=60)
    assert result.returncode == 1
    assert "robot 0 exited with code 3" in result.stderr and "bad robot" in result.stderr
    assert "simulator not started" in result.stderr
    assert "bad robot" in (tmp_path / "latest" / "informed.robot0.stderr").read_text()


def test_bad_robot_programs_exit_2_before_anything_starts(tmp_path):
    for spec, words in (("cmd:", "no program after cmd:"), ("cmd:python 'x", "No closing quotation"),
                        ("bogus", "expected host, qemu or cmd:"),
                        ("cmd:/no/such/robot --x", "no program '/no/such/robot'")):
        result = tool("sim-run", "--init", "informed", "--trials", 5, "--out", tmp_path / "runs", "--robot1", spec)
        assert result.returncode == 2, (spec, result.stderr)
        assert words in result.stderr, (spec, result.stderr)
        assert not (tmp_path / "runs").exists()


def test_what_a_robot_program_is_told(tmp_path):
    cfg = config(tmp_path, ("host", "cmd:my_robot --fast 'two words'"))
    argv, env = robot_command(cfg, 1, "informed", "udpm://239.255.76.67:7667?ttl=0", 42)
    assert argv == ["my_robot", "--fast", "two words"]  # split like a shell, run without one
    assert env["APQ_STEP_URL"] == "udpm://239.255.76.67:7667?ttl=0"
    assert env["APQ_ANSWER_URL"] == "udpm://239.255.76.67:7668?ttl=0"
    assert env["APQ_RECORDS_URL"] == "udpm://239.255.76.67:7669?ttl=0"
    assert (env["APQ_PREFIX"], env["APQ_RUN_ID"], env["APQ_ROBOT_ID"], env["APQ_NUM_ROBOTS"]) == ("P_", "42", "1", "2")
    assert env["APQ_MAP"] == str(REPO / "maps/5x5.map") and env["APQ_INIT"] == "informed"
    assert (env["APQ_TRIALS"], env["APQ_SEED"], env["APQ_ALPHA0"]) == ("7", "3", "0.25")
    from apq_tools.repo import fnv1a32
    assert int(env["APQ_MAP_HASH"]) == fnv1a32((REPO / "maps/5x5.map").read_bytes())
    assert (REPO / env["APQ_LCMTYPES_PYTHON"] / "apq" / "__init__.py").is_file()
    # robot 0 stays the project's, with its options on its command line and sim-run's environment
    argv0, env0 = robot_command(cfg, 0, "informed", "udpm://239.255.76.67:7667?ttl=0", 42)
    assert env0 is None and argv0[0].endswith("build/maps/5x5/apq_robot") and "--run-id" in argv0
    # any k: robot 0 a program too
    assert robot_command(config(tmp_path, ("cmd:a", "host")), 0, "uninformed", "udpm://:7667", 1)[0] == ["a"]
    assert cmd_robot_env(cfg, 0, "uninformed", "udpm://239.255.76.67:7667?ttl=0", 1)["APQ_INIT"] == "uninformed"


def test_make_passes_a_robot_program_as_one_word():
    """The Makefile quotes ROBOTk for the shell: sim-run gets the whole command as one argument."""
    cmd = "cmd:python my robot's.py --x"
    out = subprocess.run(["make", "-n", "-s", "sim-run", f"ROBOT1={cmd}"], cwd=REPO, capture_output=True,
                         text=True, timeout=60).stdout
    line = [ln for ln in out.splitlines() if "apq_tools sim-run" in ln][0]
    words = shlex.split(line)
    assert words[words.index("--robot1") + 1] == cmd and words[words.index("--robot0") + 1] == "host"
    bad = subprocess.run(["make", "-n", "sim-run", "ROBOT1=cmdx"], cwd=REPO, capture_output=True, text=True,
                         timeout=60)
    assert bad.returncode != 0 and "ROBOT1 must be host, qemu or cmd:PROGRAM ARGS" in bad.stderr
