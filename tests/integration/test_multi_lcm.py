"""A map of three robots over LCM (issue 17): `make sim-run MAP=...` starts one
robot process per robot of the map, the lockstep waits for all of them, the
messages carry the three robots in their fixed MAX_ROBOTS arrays, and the run
learns what the batch runner learns with the same seed: the same Q checksums,
trial rows and summary record (but for what only a transport has)."""
import csv
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from harness import KEY_ARGS, REPO, SIM, lcm_url, read_records, reaped, udp_port, wait_all

MAP = "cross3_9x9"  # maps/multi/: three robots whose shortest paths all cross
MAP_FILE = REPO / "maps" / "multi" / f"{MAP}.map"
TRIALS, SEED = 300, 3
PORT = 7946  # and 7947 for the refusal, 7948 for the resumed robots
TRANSPORT = {"runner", "run_id", "wall_seconds", "dropped", "log_events", "log", "trials_csv", "evals_csv",
             "message", "missing_trial_records", "signing"}  # signing: only a transport signs


@pytest.fixture(scope="module")
def built():
    """The map's robots and batch runner (a maps/multi/ map is built by name, by no all-maps target)."""
    r = subprocess.run(["make", "-s", "-j2", "robot", f"MAP={MAP}"], cwd=REPO, capture_output=True, text=True,
                       timeout=900)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]


def sim_run(tmp_path, port, *extra):
    env = dict(os.environ, PYTHONPATH=str(REPO / "host_tools"))
    return subprocess.run([sys.executable, "-m", "apq_tools", "sim-run", "--map", MAP, "--init", "both",
                           "--trials", str(TRIALS), "--seed", str(SEED), "--port", str(udp_port(port)),
                           "--out", str(tmp_path / "runs"), "--log-steps-max-trials", "0", *extra],
                          cwd=REPO, env=env, capture_output=True, text=True, timeout=600)


@pytest.mark.sanitize_skip(reason="test_stochastic_n.py's run over LCM has three robot processes too (and queries), "
                                  "compared with the batch runner the same way")
def test_three_robots_over_lcm_learn_what_the_batch_runner_learns(built, tmp_path):
    r = sim_run(tmp_path, PORT)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    folder = (tmp_path / "runs" / "latest").resolve()
    lcm_runs = {run["init"]: run for run in json.loads((folder / "summary.json").read_text())["runs"]}
    # one robot process per robot of the map, each with its own id
    commands = (folder / "commands.txt").read_text()
    for init in ("informed", "uninformed"):
        for k in range(3):
            assert (folder / f"{init}.robot{k}.stderr").is_file()
            assert f"--id {k} --init {init}" in commands
    assert "--id 3" not in commands

    out = tmp_path / "batch"
    subprocess.run([str(REPO / "build" / "maps" / MAP / "apq_batch"), "--map", str(MAP_FILE), "--init", "both",
                    "--seeds", str(SEED), "--trials", str(TRIALS), "--jobs", "2", "--out", str(out)],
                   check=True, capture_output=True, timeout=300)
    batch_runs = {run["init"]: run for run in json.loads((out / "summary.json").read_text())["runs"]}
    assert set(lcm_runs) == set(batch_runs) == {"informed", "uninformed"}
    for init, lr in lcm_runs.items():
        br = batch_runs[init]
        assert len(lr["q_checksums"]) == 3 and None not in lr["q_checksums"]
        assert lr["q_checksums"] == br["q_checksums"], init
        assert {k: v for k, v in lr.items() if k not in TRANSPORT} == \
               {k: v for k, v in br.items() if k not in TRANSPORT}, init
        assert len(lr["dropped"]["sim"]["longest_wait_s"]) == 3 and lr["dropped"]["robot2"] is not None
        # the per-trial table, a column per robot, row for row the batch runner's
        with open(folder / lr["trials_csv"]) as f:
            lcm_rows = list(csv.DictReader(f))
        with open(out / f"{init}_s{SEED}_trials.csv") as f:
            batch_rows = list(csv.DictReader(f))
        assert "reward_sum_2" in lcm_rows[0] and "reward_sum_3" not in lcm_rows[0]
        def values(rows):  # the numbers (the two writers format the rewards' doubles differently)
            return [{k: float(v) for k, v in row.items()} for row in rows]
        assert values(lcm_rows) == values(batch_rows), init
    # the table shows the three robots' checksums
    for init, lr in lcm_runs.items():
        assert " ".join(lr["q_checksums"]) in r.stdout


def test_a_qemu_robot_the_map_does_not_have_is_refused(built, tmp_path):
    r = sim_run(tmp_path, PORT + 1, "--robot3", "qemu")
    assert r.returncode == 2, r.stderr
    assert f"ROBOT3=qemu (--robot3), but map {MAP} has 3 robots (ids 0..2)" in r.stderr


def test_three_robots_killed_and_resumed_lose_and_repeat_nothing(built, tmp_path):
    """Checkpoints and resume per robot on a map of three: robots 2 and 0 killed (SIGKILL) and resumed from
    their checkpoint and journal (robot_store.c: an entry holds the build's three robots); the run's Q
    checksums and trials are the batch runner's."""
    port, trials, seed, init = 7948, 3000, 5, "informed"
    robot = REPO / "build" / "maps" / MAP / "apq_robot"

    def cmd(i, *extra):
        return [str(robot), *KEY_ARGS, "--id", str(i), "--init", init, "--seed", str(seed), "--lcm-url", lcm_url(port),
                "--checkpoint", str(tmp_path / f"robot{i}.ckpt"), "--checkpoint-interval", "0.3", *extra]
    log = tmp_path / "records.lcmlog"
    robots = [subprocess.Popen(cmd(i), stderr=subprocess.PIPE, text=True) for i in range(3)]
    sim = subprocess.Popen([str(SIM), *KEY_ARGS, "--map", str(MAP_FILE), "--trials", str(trials), "--seed", str(seed),
                            "--lcm-url", lcm_url(port), "--progress", "0", "--timeout", "15", "--records-log",
                            str(log)], stderr=subprocess.PIPE, text=True)
    kills = 0
    with reaped(sim, robots):
        for victim in (2, 0):
            time.sleep(1.0)
            if sim.poll() is not None:
                break
            os.kill(robots[victim].pid, signal.SIGKILL)
            robots[victim].wait()
            kills += 1
            robots[victim] = subprocess.Popen(cmd(victim, "--resume"), stderr=subprocess.PIPE, text=True)
        sim_err, errs = wait_all(sim, robots, 300, 20)
    assert kills == 2, "the run ended before the robots could be killed; make it longer"
    assert sim.returncode == 0, sim_err
    assert sum("resumed from" in e for e in errs) == 2, errs
    line = subprocess.run([str(REPO / "build" / "maps" / MAP / "apq_batch"), "--map", str(MAP_FILE), "--init", init,
                           "--seeds", str(seed), "--trials", str(trials)],
                          check=True, capture_output=True, text=True, timeout=300).stdout.split()
    rec = read_records(log)
    assert [rec.reports[i].q_checksum for i in range(3)] == [int(c, 16) for c in line[5:8]]
    assert len(rec.trials) == trials and rec.trials[-1].num_robots == 3


def test_four_robots_over_lcm_learn_what_the_batch_runner_learns(tmp_path):
    """Four robot processes (maps/multi/cross4_9x9): the same Q checksums and
    run record as the batch runner, both initialisations."""
    m, trials = "cross4_9x9", 40
    r = subprocess.run(["make", "-s", "-j2", "robot", f"MAP={m}"], cwd=REPO, capture_output=True, text=True,
                       timeout=900)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    env = dict(os.environ, PYTHONPATH=str(REPO / "host_tools"))
    r = subprocess.run([sys.executable, "-m", "apq_tools", "sim-run", "--map", m, "--init", "both",
                        "--trials", str(trials), "--seed", "5", "--port", str(udp_port(7949)),
                        "--out", str(tmp_path / "runs"), "--log-steps-max-trials", "0"],
                       cwd=REPO, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    folder = (tmp_path / "runs" / "latest").resolve()
    lcm_runs = {run["init"]: run for run in json.loads((folder / "summary.json").read_text())["runs"]}
    assert "--id 3 --init informed" in (folder / "commands.txt").read_text()
    out = tmp_path / "batch"
    subprocess.run([str(REPO / "build" / "maps" / m / "apq_batch"), "--map", str(REPO / "maps" / "multi" / f"{m}.map"),
                    "--init", "both", "--seeds", "5", "--trials", str(trials), "--jobs", "2", "--out", str(out)],
                   check=True, capture_output=True, timeout=300)
    batch_runs = {run["init"]: run for run in json.loads((out / "summary.json").read_text())["runs"]}
    assert set(lcm_runs) == set(batch_runs) == {"informed", "uninformed"}
    for init, lr in lcm_runs.items():
        assert len(lr["q_checksums"]) == 4 and None not in lr["q_checksums"]
        assert {k: v for k, v in lr.items() if k not in TRANSPORT} == \
               {k: v for k, v in batch_runs[init].items() if k not in TRANSPORT}, init
