"""`sim-run` end to end with the real simulator and robots over LCM."""
from __future__ import annotations

import collections
import csv
import json
import os
import re
import signal
import stat
import subprocess
import time
from pathlib import Path

import lcm
import pytest

from apq_tools.repo import import_types
from apq_tools.runner import derive_run_id
from conftest import BOTH_RUN_TRIALS, HOST_TOOLS, PY, REPO, SEED, port, random_run_id, robots, tool

HEX8 = re.compile(r"[0-9a-f]{8}")
NUMBER = (int, float)
RUN_KEYS = {
    "init": str, "map": str, "seed": int, "trials": int, "states_explored": int, "states_total": int,
    "converged_trial": (int, type(None)), "mean_trial_length": NUMBER, "final_mean_trial_length": NUMBER,
    "q_checksums": list, "status": str, "message": str, "run_id": int, "steps_total": int,
    "wall_seconds": NUMBER, "evaluations": int, "evaluations_solved": int, "missing_trial_records": int,
    "dropped": dict, "params": dict, "log": str, "trials_csv": str, "evals_csv": str,
    "optimal": dict, "nash": type(None),  # nash: the batch runner's check; an LCM run cannot make it
}
PARAM_KEYS = ["alpha0", "alpha_decay", "epsilon0", "epsilon_decay", "sample", "history_len", "gamma", "success",
              "footprint", "eval_every", "step_cap"]


def channel_counts(path: Path) -> collections.Counter:
    return collections.Counter(e.channel for e in lcm.EventLog(str(path)))


def trial_records(path: Path, types, run_id: int) -> set[int]:
    """Trial numbers logged for `run_id`, read independently of apq_tools."""
    trials = (types.trial_t.decode(e.data) for e in lcm.EventLog(str(path)) if e.channel == "APQ_TRIAL")
    return {t.trial for t in trials if t.run_id == run_id}


def test_summary_json_contract(both_run):
    s = both_run.summary
    assert s["generated_by"].startswith("apq_tools")
    assert re.fullmatch(r"[0-9a-f]{40}", s["commit"])
    assert s["created"][:4].isdigit() and "T" in s["created"]
    assert [r["init"] for r in s["runs"]] == ["uninformed", "informed"]
    for run in s["runs"]:
        for key, kind in RUN_KEYS.items():
            assert isinstance(run[key], kind), (key, run[key])
        assert run["status"] == "finished" and run["map"] == "5x5" and run["seed"] == SEED
        assert run["trials"] == BOTH_RUN_TRIALS and run["states_total"] == 600
        assert 0 < run["states_explored"] <= 600
        assert len(run["q_checksums"]) == len(robots()) and all(HEX8.fullmatch(c) for c in run["q_checksums"])
        assert run["evaluations"] == BOTH_RUN_TRIALS // 50
        assert run["run_id"] == derive_run_id(SEED, run["init"])  # the reproducible default
        assert all(run["params"][k] is not None for k in PARAM_KEYS)
        assert run["params"]["alpha0"] == 0.5 and run["params"]["sample"] == 4 and run["params"]["step_cap"] == 2000
        assert run["steps_total"] >= run["mean_trial_length"] * (run["trials"] - run["missing_trial_records"])
        # each robot's Q store as it reported it: the dense 5x5 table, learned in fewer states than visited
        for store in run["store"]:
            assert (store["kind"], store["capacity"], store["skipped_updates"]) == ("dense", 625, 0)
            assert 0 < store["used"] <= run["states_explored"] and store["agent_bytes"] > 625 * 64
    uninformed, informed = s["runs"]
    assert uninformed["q_checksums"] != informed["q_checksums"]
    # The paper's claim, visible already after 300 trials: the heuristic focuses exploration.
    assert informed["states_explored"] < uninformed["states_explored"]


def test_summary_json_matches_its_schema(both_run):
    from apq_tools.summary import schema_errors
    assert schema_errors(both_run.summary) == []
    broken = json.loads(json.dumps(both_run.summary))
    del broken["runs"][0]["q_checksums"]
    broken["runs"][1]["status"] = "done"
    assert len(schema_errors(broken)) == 2  # the schema can fail


def test_batch_runner_gives_the_same_summary_records(both_run, tmp_path):
    """One producer (sim/sim_summary.c): the batch runner's records of the same
    runs validate and agree with sim-run's, but for what only a transport has."""
    from apq_tools.summary import schema_errors
    out = tmp_path / "batch"
    cmd = [str(REPO / "build/maps/5x5/apq_batch"), "--map", str(REPO / "maps/5x5.map"), "--init", "both",
           "--seeds", str(SEED), "--trials", str(BOTH_RUN_TRIALS), "--jobs", "1", "--out", str(out)]
    subprocess.run(cmd, check=True, capture_output=True, timeout=60)
    batch = json.loads((out / "summary.json").read_text())
    assert schema_errors(batch) == []
    # nash: only the batch runner holds both agents and checks the equilibrium
    transport = {"runner", "run_id", "wall_seconds", "dropped", "log_events", "log", "trials_csv", "evals_csv",
                 "message", "missing_trial_records", "nash", "signing"}
    by_init = {r["init"]: r for r in batch["runs"]}
    for lcm_run in both_run.summary["runs"]:
        b = by_init[lcm_run["init"]]
        assert set(b) | {"signing"} == set(lcm_run)  # only an LCM run signs
        assert {k: v for k, v in b.items() if k not in transport} == \
               {k: v for k, v in lcm_run.items() if k not in transport}
        assert b["runner"] == "batch" and lcm_run["runner"] == "lcm"
        assert b["dropped"] is None and lcm_run["dropped"]["sim"]["resends"] >= 0
        assert lcm_run["nash"] is None and b["nash"]["checked"] == b["evaluations"] == lcm_run["evaluations"]
        assert 0 <= b["nash"]["equilibria"] <= b["nash"]["checked"]
        assert lcm_run["optimal"]["sum"] == 8 and lcm_run["optimal"]["eval_cap"] == 16  # 5x5: 4 + 4, 4 x 4


def test_run_folder_layout(both_run):
    assert (both_run.out / "latest").is_symlink()
    assert re.fullmatch(rf"\d{{8}}-\d{{6}}-5x5-s{SEED}", both_run.folder.name)
    for init in ("uninformed", "informed"):
        for name in (".lcmlog", ".sim.stderr", ".robot0.stderr", ".robot1.stderr", "_trials.csv", "_evals.csv"):
            assert (both_run.folder / f"{init}{name}").is_file(), name
        assert "sim: done" in (both_run.folder / f"{init}.sim.stderr").read_text()
    # The simulator's progress reaches the user, labelled with the init.
    assert "[informed] sim: done" in both_run.result.stderr
    for row in ("states explored", "converged at trial", "final mean trial length", "Q checksums", "Q store used",
                "updates skipped", "steps/s"):
        assert row in both_run.result.stdout


def test_a_sim_run_is_keyed_and_its_logs_verify(both_run):
    """A new key per run in run.key (mode 0600), its path handed to every process, the key itself nowhere
    else in the folder; both records logs verify with it; the table says so."""
    key_path = both_run.folder / "run.key"
    assert stat.S_IMODE(key_path.lstat().st_mode) == 0o600 and len(key_path.read_bytes()) == 32
    key = key_path.read_bytes()
    for path in both_run.folder.iterdir():
        if path != key_path and path.is_file():
            data = path.read_bytes()
            assert key not in data and key.hex().encode() not in data, path.name
    assert key.hex() not in both_run.result.stdout + both_run.result.stderr
    commands = (both_run.folder / "commands.txt").read_text().splitlines()
    ours = [c for c in commands if c.startswith(str(REPO / "build"))]  # the sim, robots, bridges (not lcm-logger)
    assert len(ours) == 2 * (1 + len(robots())) and all(f"--key-file {key_path}" in c for c in ours), commands
    for init in ("uninformed", "informed"):
        r = tool("verify", both_run.folder / f"{init}.lcmlog")  # the key beside the log
        assert r.returncode == 0 and " events verified (robot 0: 1, robot 1: 1, simulator: " in r.stdout, r.stdout
        # the step log (300 trials: logged) too: every step, answer and report signed by its sender, no counter
        # twice (a logger can hear a sender's datagrams out of order)
        r = tool("verify", both_run.folder / f"{init}.steps.lcmlog")  # a step log: the any-order rule by itself
        assert r.returncode == 0 and " events verified (robot 0: " in r.stdout, r.stdout
        assert "counters distinct (a captured step log)" in r.stdout, r.stdout
    for run in both_run.summary["runs"]:
        signing = run["signing"]
        assert signing["keyed"] and not signing["insecure"]
        assert signing["sim"]["accepted"] > 0 and all(signing[f"robot{i}"]["keyed"] for i in robots())
    table = both_run.result.stdout
    assert re.search(r"^signing +keyed +keyed$", table, re.M), table
    assert re.search(r"^forgeries dropped +sim 0, robot0 0, robot1 0 +sim 0, robot0 0, robot1 0$", table, re.M)


def test_a_bad_key_file_is_refused_before_anything_starts(tmp_path):
    (tmp_path / "open.key").write_bytes(bytes(32))
    (tmp_path / "open.key").chmod(0o644)
    (tmp_path / "short.key").write_bytes(b"0123")
    (tmp_path / "short.key").chmod(0o600)
    for name, words in (("open.key", "mode 0644"), ("short.key", "64 hex digits"), ("none.key", "cannot read")):
        result = tool("sim-run", "--key-file", tmp_path / name, "--out", tmp_path / "runs")
        assert result.returncode == 2 and "--key-file" in result.stderr and words in result.stderr, result.stderr
    assert not (tmp_path / "runs").exists()


def test_an_insecure_sim_run_signs_nothing_and_is_analysed_unverified(tmp_path):
    result = tool("sim-run", "--insecure", "--init", "informed", "--trials", "20", "--port", port(3),
                  "--out", tmp_path, "--run-id", random_run_id(), timeout=60)
    assert result.returncode == 0, result.stderr
    folder = (tmp_path / "latest").resolve()
    assert not (folder / "run.key").exists() and "--insecure" in result.stderr
    assert "--insecure" in (folder / "commands.txt").read_text()
    assert re.search(r"^signing +off \(--insecure, no key\)$", result.stdout, re.M), result.stdout
    r = tool("verify", folder / "informed.lcmlog")
    assert r.returncode == 2 and "no key" in r.stderr
    assert tool("csv", folder / "informed.lcmlog", "--no-verify").returncode == 0


def test_csv_rows_match_the_logged_trial_records(both_run, types):
    for run in both_run.summary["runs"]:
        logged = trial_records(both_run.folder / run["log"], types, run["run_id"])
        with open(both_run.folder / run["trials_csv"]) as f:
            rows = list(csv.DictReader(f))
        assert [int(r["trial"]) for r in rows] == sorted(logged)
        # The simulator writes its records into the log itself: none can be missing.
        assert run["missing_trial_records"] == 0
        assert len(rows) == run["trials"]
        assert {float(r["reward_sum_0"]) for r in rows} and all(float(r["reward_sum_0"]) < 0 for r in rows)
        with open(both_run.folder / run["evals_csv"]) as f:
            assert len(list(csv.DictReader(f))) == run["evaluations"]


def test_log_is_readable_by_lcm_and_holds_the_run(both_run):
    counts = channel_counts(both_run.folder / "informed.lcmlog")
    assert counts["APQ_TRIAL"] == BOTH_RUN_TRIALS and counts["APQ_EVAL"] == BOTH_RUN_TRIALS // 50
    assert counts["APQ_RUN"] == 2 and counts["APQ_ROBOT"] >= len(robots()) and counts["APQ_SUMMARY"] == 1
    assert counts["APQ_SAMPLE"] >= 1  # the live view's snapshot, the last one at the end
    assert counts["APQ_STEP"] == 0 and counts["APQ_ACTION"] == 0  # the records log holds records only
    assert counts["APQ_PROBE"] == 0  # written by the simulator, not by a logger sim-run had to check
    # --trials 300 <= 300: every step is logged too, by the two step-bus loggers, merged into one file.
    steps = channel_counts(both_run.folder / "informed.steps.lcmlog")
    # A multicast logger may lose datagrams on a loaded machine (its receive
    # buffer, 4 MiB, full): then sim-run says so, naming the step log.
    assert steps["APQ_STEP"] > 0 and steps["APQ_ACTION"] > 0
    assert (steps["APQ_ROBOT"] >= len(robots())
            or "the step log informed.steps.lcmlog lacks" in both_run.result.stderr), both_run.result.stderr[-2000:]
    assert steps["APQ_TRIAL"] == 0 and steps["APQ_PROBE"] == 0
    assert not list(both_run.folder.glob("*.part.lcmlog"))
    times = [e.timestamp for e in lcm.EventLog(str(both_run.folder / "informed.steps.lcmlog"))]
    assert times == sorted(times)


BUSY_TRIALS = 2000


@pytest.mark.sanitize_skip(reason="both_run's C paths again, under CPU load: what it varies is the load")
def test_no_record_is_lost_while_both_cores_are_busy(tmp_path):
    """The records log is the simulator's own: with both cores kept busy by two
    other processes, and the step log on (its two loggers compete for the
    cores too), every trial record is in the log. Issue 11 lost 3 of 20,000
    records to lcm-logger under load; now missing_trial_records is 0 by
    construction, and this checks it."""
    busy = [subprocess.Popen([PY, "-c", "while True: pass"]) for _ in range(2)]
    try:
        result = tool("sim-run", "--init", "informed", "--trials", BUSY_TRIALS, "--log-steps", "--port", port(1),
                      "--out", tmp_path, "--run-id", random_run_id(), timeout=300)
    finally:
        for p in busy:
            p.kill()
            p.wait()
    assert result.returncode == 0, result.stderr
    folder = (tmp_path / "latest").resolve()
    run = json.loads((folder / "summary.json").read_text())["runs"][0]
    assert run["status"] == "finished" and run["trials"] == BUSY_TRIALS
    assert run["missing_trial_records"] == 0
    assert trial_records(folder / "informed.lcmlog", import_types(REPO), run["run_id"]) == \
        set(range(1, BUSY_TRIALS + 1))
    # The step log's lcm-loggers queue 30 messages (LCM's default): under this load
    # they may miss some step traffic, never a record.
    assert channel_counts(folder / "informed.steps.lcmlog")["APQ_STEP"] > 0


def test_figures_are_real_pngs(both_run):
    for name in ("fig_trial_length.png", "fig_states_explored.png", "fig_evaluations.png"):
        data = (both_run.folder / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n", name
        width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
        assert width >= 600 and height >= 300 and len(data) > 15_000, name


def gif_frames(path: Path) -> tuple[list[int], tuple[int, int]]:
    """Each frame's duration (ms) and the size of a GIF."""
    from PIL import Image
    with Image.open(path) as im:
        assert im.format == "GIF"
        durations = []
        for k in range(im.n_frames):
            im.seek(k)
            durations.append(im.info["duration"])
        return durations, im.size


def test_policy_figures_are_sane_images(both_run):
    """fig_policy.png, fig_policy_arrows.png and greedy.gif, from the batch runner's replay of
    each run: drawn for both runs (no note), the GIF one frame per step of the longer final
    evaluation (as the evaluation tables say), the last one held longer."""
    from apq_tools.policy import GIF_FPS, GIF_HOLD_FRAMES
    for name in ("fig_policy.png", "fig_policy_arrows.png"):
        data = (both_run.folder / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n", name
        width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
        assert width >= 1000 and height >= 500 and len(data) > 30_000, name
    steps = []
    for run in both_run.summary["runs"]:
        assert "not in fig_policy" not in run["message"]
        with open(both_run.folder / run["evals_csv"]) as f:
            steps.append(int(list(csv.DictReader(f))[-1]["steps"]))
    durations, (width, height) = gif_frames(both_run.folder / "greedy.gif")
    frame_ms = 1000 // GIF_FPS
    assert durations == [frame_ms] * max(steps) + [frame_ms * (1 + GIF_HOLD_FRAMES)]
    assert width >= 600 and height >= 300


def test_policy_figures_need_the_runs_own_checksums(both_run, tmp_path):
    """The figures come from a replay by the batch runner, used only when its Q checksums are
    the run's: a run whose record does not replay (here: one that claims another learning
    rate, or other checksums) is left out with a note; with no run left, no figure."""
    import copy
    from apq_tools.policy import FIGURES, draw_policy_figures
    runs = copy.deepcopy(both_run.summary["runs"])
    runs[0]["params"]["alpha0"] /= 2
    written = draw_policy_figures(REPO, runs, ["uninformed", "informed"], tmp_path)
    assert [p.name for p in written] == list(FIGURES)
    assert "not in fig_policy.png, fig_policy_arrows.png, greedy.gif: the batch runner's replay gave Q checksums" \
        in runs[0]["message"] and "not in fig_policy" not in runs[1]["message"]
    runs[1]["q_checksums"] = ["00000000", "00000000"]
    assert draw_policy_figures(REPO, runs, ["uninformed", "informed"], tmp_path) == []
    assert not any((tmp_path / name).exists() for name in FIGURES)  # the earlier ones removed too
    assert "the run's are 00000000 00000000" in runs[1]["message"]


def test_analyze_reproduces_the_summary(both_run, tmp_path):
    logs = [both_run.folder / r["log"] for r in both_run.summary["runs"]]
    result = tool("analyze", *logs, "--out", tmp_path / "again")
    assert result.returncode == 0, result.stderr
    again = json.loads((tmp_path / "again" / "summary.json").read_text())
    ignore = {"log", "message"}  # the path is relative to the new folder; sim-run adds process notes
    for before, after in zip(both_run.summary["runs"], again["runs"]):
        assert {k: v for k, v in before.items() if k not in ignore} == {k: v for k, v in after.items() if k not in ignore}
        assert (tmp_path / "again" / after["log"]).resolve() == (both_run.folder / before["log"]).resolve()
    assert (tmp_path / "again" / "fig_trial_length.png").stat().st_size > 15_000
    assert (tmp_path / "again" / "greedy.gif").stat().st_size > 10_000  # the replay needs no sim-run
    assert "not reached" in result.stdout or "converged at trial" in result.stdout


def test_csv_command(both_run, tmp_path):
    log = both_run.folder / "uninformed.lcmlog"
    out = tmp_path / "t.csv"
    result = tool("csv", log, "--out", out)
    assert result.returncode == 0, result.stderr
    assert out.read_text() == (both_run.folder / "uninformed_trials.csv").read_text()
    to_stdout = tool("csv", log)
    assert to_stdout.returncode == 0 and to_stdout.stdout == out.read_text()


def test_bad_options_exit_2_before_starting_anything(tmp_path):
    for args in (["--trials", "0"], ["--init", "half"], ["--alpha0", "1.5"], ["--port", "80"], ["--gamma", "0"],
                 ["--prefix", "bad prefix"], ["--map", "../etc"], ["--no-such-option"], ["--robot-timeout", "0"]):
        result = tool("sim-run", "--out", tmp_path, *args)
        assert result.returncode == 2, args
        assert "error:" in result.stderr and "Traceback" not in result.stderr, args
    assert not any(tmp_path.iterdir())  # no run folder was made
    assert tool("analyze", "--out", tmp_path).returncode == 2  # LOG is required


@pytest.mark.parametrize("args,words", [
    (["--success", "0.8"], ["success 0.9 (Q16 58982)", "success 0.8 (Q16 52429)", "make SUCCESS=0.8"]),
    (["--reward-step", "-0.05"], ["reward_step -0.04 (Q16 -2621)", "reward_step -0.05", "--reward-step -0.04"]),
    (["--gamma", "0.9"], ["gamma 0.95 (Q16 62259)", "gamma 0.9 (Q16 58982)", "make GAMMA=0.9"]),
])
def test_robots_built_for_another_world_are_refused_before_anything_starts(tmp_path, args, words):
    result = tool("sim-run", "--out", tmp_path, "--port", port(4), *args)
    assert result.returncode == 2, result.stderr
    for w in words:
        assert w in result.stderr, (w, result.stderr)
    assert not any(tmp_path.iterdir())  # no run folder, no process


def test_the_parameter_table_is_required_with_a_clear_error(tmp_path):
    from apq_tools.params import _load
    from apq_tools.repo import ToolError
    with pytest.raises(ToolError, match="run `make build`"):
        _load(tmp_path / "apq_params.json")


def test_sim_run_defaults_and_ranges_are_the_tables():
    from apq_tools.cli import build_parser
    from apq_tools.params import load_params
    params = load_params()
    args = build_parser(params).parse_args(["sim-run"])
    for p in params.of("sim-run"):
        assert getattr(args, p.dest) == p.default, p.name
    assert args.trials == 20000 and args.alpha0 == 0.5 and args.init == "both" and args.port == 7667


def test_the_simulators_robot_timeout_follows_the_robots(tmp_path):
    # A QEMU robot checksums its whole table before its last answer (about
    # 5 s on 63x63): sim-run gives the simulator a longer silence timeout
    # then, and --robot-timeout sets it for any run.
    from apq_tools.cli import build_parser
    from apq_tools.params import load_params
    from apq_tools.qemu_robot import QEMU_ROBOT_TIMEOUT_S
    from apq_tools.runner import RunConfig, sim_argv

    def timeout_of(robots, given):
        cfg = RunConfig(repo=REPO, map_name="5x5", map_path=REPO / "maps/5x5.map", inits=["informed"], values={},
                        port=7667, out=tmp_path, log_steps_max_trials=0, prefix="APQ_", run_id=1, timeout=0,
                        robots=robots, robot_timeout=given, key_path=tmp_path / "run.key")
        argv = sim_argv(cfg, "udpm://239.255.76.67:7667?ttl=0", 1, tmp_path / "x.lcmlog")
        return argv[argv.index("--timeout") + 1] if "--timeout" in argv else None
    assert timeout_of(("host", "host"), None) is None  # the simulator's own default (the table's 5 s)
    assert float(timeout_of(("host", "qemu"), None)) == QEMU_ROBOT_TIMEOUT_S == 30
    assert float(timeout_of(("qemu", "host"), 2.5)) == 2.5 and float(timeout_of(("host", "host"), 12)) == 12
    assert build_parser(load_params()).parse_args(["sim-run", "--robot-timeout", "9"]).robot_timeout == 9.0


def test_help_documents_the_options():
    result = tool("sim-run", "--help")
    assert result.returncode == 0
    text = " ".join(result.stdout.split())
    for option in ("--map", "--init", "--trials", "--seed", "--alpha0", "--alpha-decay", "--epsilon0",
                   "--epsilon-decay", "--sample", "--eval-every", "--step-cap", "--footprint", "--success",
                   "--stop-when-converged", "--port", "--out", "--log-steps-max-trials", "--prefix", "--run-id",
                   "--repo", "--timeout", "--robot-timeout", "--robot0", "--robot1", "--store"):
        assert option in text, option
    assert "--log-steps " in text and "RUN, TRIAL, EVAL, ROBOT, SUMMARY, SAMPLE" in text
    assert "written by the simulator itself" in text


def test_a_robot_failing_at_startup_is_reported_without_starting_the_simulator(tmp_path):
    result = tool("sim-run", "--init", "informed", "--trials", "50", "--sample", "200", "--port", port(1),
                  "--out", tmp_path, "--run-id", random_run_id())
    # Noticed while waiting for the robots' hellos: no simulator waits 30 s for a first answer.
    assert "simulator not started" in result.stderr
    assert not (tmp_path / "latest" / "informed.sim.stderr").exists()
    assert result.returncode == 1
    assert "robot 0 exited with code 2" in result.stderr and "--sample 200 is out of range" in result.stderr
    run = json.loads((tmp_path / "latest" / "summary.json").read_text())["runs"][0]
    assert run["status"] == "incomplete" and "robot 0 exited with code 2" in run["message"]


def fake_repo(tmp_path: Path, robot_script: str) -> Path:
    """A repository whose 5x5 robot is `robot_script` around the real one."""
    repo = tmp_path / "repo"
    (repo / "build" / "bin").mkdir(parents=True)
    (repo / "build" / "maps" / "5x5").mkdir(parents=True)
    (repo / "maps").symlink_to(REPO / "maps")
    (repo / "build" / "lcmtypes").symlink_to(REPO / "build" / "lcmtypes")
    (repo / "build" / "bin" / "apq_sim").symlink_to(REPO / "build" / "bin" / "apq_sim")
    # The batch runner tells sim-run what the robots' ROM was built for.
    (repo / "build" / "maps" / "5x5" / "apq_batch").symlink_to(REPO / "build" / "maps" / "5x5" / "apq_batch")
    robot = repo / "build" / "maps" / "5x5" / "apq_robot"
    robot.write_text("#!/bin/bash\nREAL=" + str(REPO / "build" / "maps" / "5x5" / "apq_robot") + "\n" + robot_script)
    robot.chmod(0o755)
    return repo


def test_the_sparse_store_names_its_own_robots_and_images(tmp_path):
    # --store sparse runs build/maps-sparse/<map>/apq_robot (and a QEMU robot's
    # build/arm-sparse/<map>/ image): missing, they are named with the make
    # command that builds them, before anything starts.
    repo = fake_repo(tmp_path, 'exec "$REAL" "$@"\n')
    result = tool("sim-run", "--repo", repo, "--init", "informed", "--trials", "5", "--port", port(2),
                  "--out", tmp_path / "runs", "--store", "sparse")
    assert result.returncode == 1, result.stderr
    assert f"{repo}/build/maps-sparse/5x5/apq_robot" in result.stderr
    assert "QSTORE=sparse" in result.stderr and "make robot MAP=" in result.stderr
    assert not (tmp_path / "runs").exists()
    from apq_tools.qemu_robot import qemu_robot_argv
    from apq_tools.repo import robot_binary
    assert robot_binary(repo, "23x23", "sparse") == repo / "build/maps-sparse/23x23/apq_robot"
    argv = qemu_robot_argv(repo, "23x23", ["apq_robot", "--id", "1"], "sparse")
    assert argv[1:4] == ["--image", str(repo / "build/arm-sparse/23x23/apq_robot_uart.elf"), "--id"]
    assert qemu_robot_argv(repo, "5x5", ["apq_robot"])[2] == str(repo / "build/arm/5x5/apq_robot_uart.elf")


def test_a_robot_dying_mid_run_fails_the_command_but_the_run_is_analysed(tmp_path):
    # Robot 1 is SIGKILLed 0.5 s into a long run and its wrapper exits 7.
    repo = fake_repo(tmp_path, 'if [ "$2" = 1 ]; then "$REAL" "$@" & pid=$!; sleep 0.5; kill -KILL $pid; '
                               'wait $pid; exit 7; fi\nexec "$REAL" "$@"\n')
    result = tool("sim-run", "--repo", repo, "--init", "uninformed", "--trials", "100000", "--port", port(2),
                  "--out", tmp_path / "runs", "--run-id", random_run_id(), timeout=60)
    assert result.returncode == 1
    assert "robot 1 exited with code 7" in result.stderr
    assert "simulator exited with code 3" in result.stderr
    doc = json.loads((tmp_path / "runs" / "latest" / "summary.json").read_text())
    assert doc["commit"] is None  # the fake repository is no git checkout
    run = doc["runs"][0]
    assert run["status"] == "aborted" and "robot 1 silent" in run["message"]
    assert "robot 1 exited with code 7" in run["message"]
    assert 0 < run["trials"] < 100000
    rows = (tmp_path / "runs" / "latest" / "uninformed_trials.csv").read_text().splitlines()
    assert len(rows) - 1 == run["trials"] and run["missing_trial_records"] == 0
    counts = channel_counts(tmp_path / "runs" / "latest" / "uninformed.lcmlog")
    assert counts["APQ_STEP"] == 0  # 100000 trials > 300: only the record channels are logged


def test_timeout_stops_the_run_cleanly(tmp_path):
    # 10,000,000 trials would take hours: only --timeout ends this run (timeout=60 guards a hang).
    result = tool("sim-run", "--init", "informed", "--trials", "10000000", "--timeout", "2", "--port", port(3),
                  "--out", tmp_path, "--run-id", random_run_id(), timeout=60)
    assert result.returncode == 1 and "exceeded --timeout 2 s" in result.stderr
    run = json.loads((tmp_path / "latest" / "summary.json").read_text())["runs"][0]
    assert run["status"] == "aborted" and run["trials"] > 0
    assert "stopped by a signal" in run["message"]


def test_sigterm_stops_everything_and_leaves_no_process_behind(tmp_path):
    run_id = random_run_id()
    env = dict(os.environ, PYTHONPATH=str(HOST_TOOLS))
    proc = subprocess.Popen([PY, "-m", "apq_tools", "sim-run", "--init", "both", "--trials", "10000000",
                             "--port", str(port(4)), "--out", str(tmp_path), "--run-id", str(run_id)],
                            cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 20
        while not any(p.name.endswith("sim.stderr") for p in tmp_path.glob("*/*")):
            assert proc.poll() is None, "sim-run ended early: " + proc.communicate()[1]
            assert time.monotonic() < deadline, "the simulator never started"
            time.sleep(0.1)
        time.sleep(0.5)
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    runs = json.loads((tmp_path / "latest" / "summary.json").read_text())["runs"]
    assert [r["init"] for r in runs] == ["uninformed"]  # informed never started
    assert runs[0]["status"] == "aborted"
    assert not processes_with(str(run_id)), "children survived sim-run"


def processes_with(text: str) -> list[int]:
    """Processes whose command line contains `text` (read-only look at /proc)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if text.encode() in (entry / "cmdline").read_bytes():
                    found.append(int(entry.name))
            except OSError:
                continue
    return found


@pytest.mark.sanitize_skip(reason="Python only (the log reader on damaged copies of both_run's log)")
@pytest.mark.parametrize("damage", ["truncated", "garbage_inside", "not_a_log", "empty", "missing"])
def test_damaged_logs_give_a_clear_error_or_a_counted_partial_result(both_run, tmp_path, damage):
    data = (both_run.folder / "uninformed.lcmlog").read_bytes()
    log = tmp_path / f"{damage}.lcmlog"
    if damage == "truncated":  # cut inside the header of an event two thirds in
        reader, ends = lcm.EventLog(str(both_run.folder / "uninformed.lcmlog")), []
        while reader.read_next_event() is not None:
            ends.append(reader.tell())
        log.write_bytes(data[: ends[len(ends) * 2 // 3] + 10])
    elif damage == "garbage_inside":
        log.write_bytes(data[: len(data) // 2] + os.urandom(3000) + data[len(data) // 2:])
    elif damage == "not_a_log":
        log.write_bytes(os.urandom(5000))
    elif damage == "empty":
        log.write_bytes(b"")
    key = both_run.folder / "run.key"
    for command in (["analyze", log, "--out", tmp_path / "out"], ["csv", log]):
        result = tool(*command, "--key", key)
        assert "Traceback" not in result.stderr, result.stderr
        if damage == "missing":  # a file argument that does not open: exit 2, as a bad option
            assert result.returncode == 2 and f"cannot read log {log}" in result.stderr, result.stderr
            continue
        assert result.returncode == 1 and "error:" in result.stderr
        if damage in ("truncated", "garbage_inside"):  # the signatures say it is damaged; read anyway, it counts
            assert "does not verify" in result.stderr and "--no-verify" in result.stderr
            result = tool(*command, "--no-verify")
            assert result.returncode == 0, result.stderr
    if damage in ("truncated", "garbage_inside"):
        run = json.loads((tmp_path / "out" / "summary.json").read_text())["runs"][0]
        if damage == "truncated":
            assert run["status"] == "incomplete" and run["log_events"]["truncated_tail_bytes"] > 0
            assert 0 < run["trials"] < BOTH_RUN_TRIALS
        else:
            assert run["status"] == "finished" and run["log_events"]["skipped_bytes"] >= 3000
            assert run["trials"] == BOTH_RUN_TRIALS and run["missing_trial_records"] >= 0
        assert "log" in run["message"]


def test_robots_built_for_another_world_are_refused_before_anything_starts(tmp_path):
    # sim-run asks the build what the robots' ROM was made for (apq_batch
    # --rom-values) and names each value that differs with both fixes.
    result = tool("sim-run", "--init", "informed", "--trials", "5", "--port", port(2), "--out", tmp_path / "runs",
                  "--gamma", "0.9", "--reward-step", "-0.05")
    assert result.returncode == 2, result.stderr
    rom = REPO / "build" / "maps" / "5x5"
    assert (f"the robots' ROM ({rom}) was built for gamma 0.95 (Q16 62259) but the world has gamma 0.9 (Q16 58982): "
            "rebuild with make GAMMA=0.9 or run with --gamma 0.95; the robots' ROM") in result.stderr
    assert "reward_step -0.04 (Q16 -2621) but the world has reward_step -0.05 (Q16 -3277)" in result.stderr
    assert not (tmp_path / "runs").exists()
    # and a robot built for another file of the same name
    repo = fake_repo(tmp_path, 'exec "$REAL" "$@"\n')
    (repo / "maps").unlink()
    (repo / "maps").mkdir()
    (repo / "maps" / "5x5.map").write_bytes((REPO / "maps" / "5x5.map").read_bytes() + b"\n")
    result = tool("sim-run", "--repo", repo, "--init", "informed", "--trials", "5", "--port", port(2),
                  "--out", tmp_path / "runs")
    assert result.returncode == 1, result.stderr
    assert f"was built for another 5x5.map than {repo}/maps/5x5.map" in result.stderr
    assert not (tmp_path / "runs").exists()
