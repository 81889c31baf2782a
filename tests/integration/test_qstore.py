"""The sparse Q store (QSTORE=sparse, firmware/README.md) on whole runs.

With enough slots a sparse robot learns exactly what a dense one does: the
same actions (so the same trials) and the same Q checksums, in the batch
runner and over LCM, with 32- and 16-bit Q. With too few it fills its
table, skips and counts the updates of the states that do not fit, and runs
on, identically in the batch runner and over LCM. Checkpoints and the
journal work for sparse robots; a checkpoint of the other store, of another
capacity or of the older format is refused with exit 2.

Builds: `make build-sparse-tests` (firmware/qstore.mk). build/maps-sparse/
has the map's default capacity (512 slots, fewer than 5x5's 600 free joint
states), build/maps-sparse-s1024/ has 1024 slots (all 625 of 5x5)."""
import csv
import json
import os
import re
import signal
import subprocess
import time

import pytest

import harness
from harness import KEY_ARGS, REPO, SIM, Listener, apq, lcm_url, reaped, run_system, wait_all


@pytest.fixture(scope="module", autouse=True)
def sparse_builds():
    r = subprocess.run(["make", "-s", "-j2", "build-sparse-tests"], cwd=REPO, capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]


def batch_bin(variant, map_name):
    return REPO / "build" / variant / map_name / "apq_batch"


def batch(variant, map_name, init, seeds, trials, out=None):
    cmd = [str(batch_bin(variant, map_name)), "--map", str(REPO / "maps" / f"{map_name}.map"), "--init", init,
           "--seeds", seeds, "--trials", str(trials), "--jobs", "2"]
    if out:
        cmd += ["--out", str(out)]
    lines = subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=300).stdout.splitlines()
    # every field but steps/s (field 9), in seed order
    return sorted(tuple(l.split()[:8] + l.split()[9:]) for l in lines)


def summary_runs(out):
    runs = json.load(open(out / "summary.json"))["runs"]
    for r in runs:
        r.pop("wall_seconds", None)
        r.pop("steps_per_second", None)
    return sorted(runs, key=lambda r: (r["init"], r["seed"]))


def without_store(runs):
    """The records less their Q store accounts (which name the store), and those accounts."""
    return [{k: v for k, v in r.items() if k != "store"} for r in runs], [r["store"] for r in runs]


# ---- batch runner: sparse with enough slots == dense ------------------------------
@pytest.mark.parametrize("map_name,sparse,dense,init,trials", [
    ("5x5", "maps-sparse-s1024", "maps", "informed", 20000),
    ("5x5", "maps-sparse-s1024", "maps", "uninformed", 20000),
    ("23x23", "maps-sparse", "maps", "informed", 20000),
    ("5x5", "maps-sparse-q16-s1024", "maps-q16", "informed", 20000),
    ("5x5", "maps-sparse-q16-s1024", "maps-q16", "uninformed", 20000),
    ("23x23", "maps-sparse-q16", "maps-q16", "informed", 20000),
])
def test_sparse_batch_runner_equals_dense(tmp_path, map_name, sparse, dense, init, trials):
    a = batch(dense, map_name, init, "1-2", trials, tmp_path / "dense")
    b = batch(sparse, map_name, init, "1-2", trials, tmp_path / "sparse")
    assert a == b  # trials, states explored, convergence, mean length, Q checksums, joint steps
    for seed in (1, 2):
        for what in ("trials", "evals"):
            name = f"{init}_s{seed}_{what}.csv"
            assert (tmp_path / "dense" / name).read_text() == (tmp_path / "sparse" / name).read_text(), name
    (dense_runs, dense_stores), (sparse_runs, sparse_stores) = (without_store(summary_runs(tmp_path / d))
                                                                for d in ("dense", "sparse"))
    assert dense_runs == sparse_runs
    cells = {"5x5": 25, "23x23": 529}[map_name]
    slots = int(re.search(r"-s(\d+)$", sparse).group(1)) if re.search(r"-s\d+$", sparse) else 512
    for d, sp, run in zip(dense_stores, sparse_stores, dense_runs):
        for r in (0, 1):
            assert (d[r]["kind"], d[r]["capacity"], sp[r]["kind"], sp[r]["capacity"]) == \
                   ("dense", cells * cells, "sparse", slots)
            # the same states learned in (dense: a non-empty history; sparse: a slot), nothing skipped
            assert d[r]["used"] == sp[r]["used"] <= run["states_explored"]
            assert d[r]["skipped_updates"] == sp[r]["skipped_updates"] == 0
            # the dense agent holds every joint state's row (16 Q values and 3 bytes of history)
            assert d[r]["agent_bytes"] >= cells ** 2 * (16 * (2 if "q16" in dense else 4) + 3)
            assert sp[r]["agent_bytes"] >= slots * (4 + 16 * (2 if "q16" in sparse else 4) + 3)


def test_too_few_slots_change_the_run_but_not_its_determinism():
    # 5x5 uninformed robots learn in all 600 free joint states: 512 slots are
    # too few, so the run differs from the dense one, and is repeatable.
    dense = batch("maps", "5x5", "uninformed", "1", 5000)
    small = batch("maps-sparse", "5x5", "uninformed", "1", 5000)
    assert small != dense
    assert small == batch("maps-sparse", "5x5", "uninformed", "1", 5000)
    # the informed ones learn in about 220 states: 512 are enough
    assert batch("maps", "5x5", "informed", "1", 5000) == batch("maps-sparse", "5x5", "informed", "1", 5000)


# ---- over LCM -------------------------------------------------------------------------
def with_robots(monkeypatch, variant):
    monkeypatch.setattr(harness, "robot_bin", lambda m: REPO / "build" / variant / m / "apq_robot")


def lcm_trials(res):
    return {t.trial: (t.steps, int(t.success), t.collisions, t.states_explored, t.seq) for t in res.rec.trials}


def csv_trials(path):
    return {int(r["trial"]): (int(r["steps"]), int(r["success"]), int(r["collisions"]), int(r["states_explored"]),
                              int(r["seq"])) for r in csv.DictReader(open(path))}


def same_trials(heard, want, trials):
    """Trial records are UDP datagrams to a Python listener: on a loaded
    machine a few can be lost (docs/DESIGN.md, "The records log"). Every record
    heard must be the expected one, and nearly all must be heard; the RUN
    record and the Q checksums are compared exactly by the callers."""
    assert len(want) == trials
    assert all(heard[k] == want[k] for k in heard), [(k, heard[k], want.get(k)) for k in heard if heard[k] != want.get(k)][:5]
    assert len(heard) >= 0.9 * trials, f"only {len(heard)} of {trials} trial records heard"


def same_end(a, b):
    ea, eb = a.finished[0], b.finished[0]
    assert (ea.trials_done, ea.states_explored, ea.converged_trial) == (eb.trials_done, eb.states_explored,
                                                                         eb.converged_trial)


def test_sparse_robots_over_lcm_equal_the_dense_batch_runner_23x23_informed(tmp_path, monkeypatch):
    with_robots(monkeypatch, "maps-sparse")
    res = run_system(7980, map_file="maps/23x23.map", map_name="23x23", init="informed", seed=4, trials=200)
    assert res.sim_rc == 0, res.sim_err
    assert res.robot_rcs == [0, 0], res.robot_errs
    subprocess.run([str(batch_bin("maps", "23x23")), "--map", str(REPO / "maps/23x23.map"), "--init", "informed",
                    "--seeds", "4", "--trials", "200", "--out", str(tmp_path)], check=True, capture_output=True)
    same_trials(lcm_trials(res), csv_trials(tmp_path / "informed_s4_trials.csv"), 200)
    run = json.load(open(tmp_path / "summary.json"))["runs"][0]
    assert [int(x, 16) for x in run["q_checksums"]] == res.checksums()
    end = res.finished[0]
    assert (end.trials_done, end.states_explored) == (200, run["states_explored"])
    assert end.converged_trial == (-1 if run["converged_trial"] is None else run["converged_trial"])
    for rid in (0, 1):
        rep = res.rec.reports[rid]
        assert rep.store == apq.robot_report_t.STORE_SPARSE
        assert rep.store_capacity == 512
        assert 100 < rep.store_used <= run["states_explored"]  # a state is stored when it is learned in
        assert rep.skipped_updates == 0


def test_sparse_and_dense_robots_over_lcm_learn_the_same_5x5_uninformed(monkeypatch):
    dense = run_system(7981, init="uninformed", seed=5, trials=300)
    with_robots(monkeypatch, "maps-sparse-s1024")
    sparse = run_system(7982, init="uninformed", seed=5, trials=300)
    for res in (dense, sparse):
        assert res.sim_rc == 0, res.sim_err
        assert res.robot_rcs == [0, 0], res.robot_errs
    a, b = lcm_trials(sparse), lcm_trials(dense)
    both = a.keys() & b.keys()
    assert all(a[k] == b[k] for k in both)
    assert len(both) >= 0.8 * 300, f"only {len(both)} of 300 trial records heard in both runs"
    same_end(sparse, dense)
    assert sparse.checksums() == dense.checksums()
    for rid in (0, 1):
        d, s = dense.rec.reports[rid], sparse.rec.reports[rid]
        assert (d.store, d.store_capacity, s.store, s.store_capacity) == \
               (apq.robot_report_t.STORE_DENSE, 625, apq.robot_report_t.STORE_SPARSE, 1024)
        # the dense store counts the states learned in; the sparse one stored exactly those
        assert d.store_used == s.store_used > 300
        assert d.skipped_updates == s.skipped_updates == 0


def test_full_table_over_lcm_is_counted_and_equals_the_batch_runner(tmp_path, monkeypatch):
    # 23x23 uninformed robots visit tens of thousands of joint states: the
    # 512 slots fill in the first trial, every later new state is skipped.
    with_robots(monkeypatch, "maps-sparse")
    res = run_system(7983, map_file="maps/23x23.map", map_name="23x23", init="uninformed", seed=2, trials=8)
    assert res.sim_rc == 0, res.sim_err
    assert res.robot_rcs == [0, 0], res.robot_errs
    fields = batch("maps-sparse", "23x23", "uninformed", "2", 8, tmp_path)[0]
    learning_steps = sum(v[0] for v in csv_trials(tmp_path / "uninformed_s2_trials.csv").values())
    assert [int(x, 16) for x in fields[5:7]] == res.checksums()
    assert int(fields[1]) == res.finished[0].trials_done == 8
    batch_stores = json.load(open(tmp_path / "summary.json"))["runs"][0]["store"]
    lcm_stores = res.rec.summaries[-1]["store"]  # apq_sim's summary.json record (SUMMARY)
    end = res.finished[0]
    for rid in (0, 1):
        rep = res.rec.reports[rid]
        assert rep.store_used == rep.store_capacity == 512
        assert rep.skipped_updates > 1000
        assert rep.updates + rep.skipped_updates == learning_steps  # each learning step: one or the other
        # the skips reach the RUN record and summary.json, the same from both runners
        assert (end.store[rid], end.store_capacity[rid], end.store_used[rid], end.skipped_updates[rid]) == \
               (apq.robot_report_t.STORE_SPARSE, 512, 512, rep.skipped_updates)
        want = {"kind": "sparse", "capacity": 512, "used": 512, "skipped_updates": rep.skipped_updates,
                "agent_bytes": rep.agent_bytes}
        assert lcm_stores[rid] == batch_stores[rid] == want


# ---- checkpoints ------------------------------------------------------------------------
def robot_cmd(variant, port, rid, init, seed, extra=()):
    return [str(REPO / "build" / variant / "5x5" / "apq_robot"), *KEY_ARGS, "--id", str(rid), "--init", init, "--seed",
            str(seed), "--lcm-url", lcm_url(port), "--quiet", "--idle-timeout", "20", *extra]


def make_checkpoint(variant, path, port):
    p = subprocess.Popen(robot_cmd(variant, port, 0, "informed", 1, ["--checkpoint", str(path)]),
                         stderr=subprocess.PIPE, text=True)
    time.sleep(0.5)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=10)
    assert p.returncode == 0, err
    return path.read_bytes()


def resume(variant, path, port):
    r = subprocess.run(robot_cmd(variant, port, 0, "informed", 1, ["--checkpoint", str(path), "--resume",
                                                                    "--idle-timeout", "0.5"]),
                       capture_output=True, text=True, timeout=30)
    return r.returncode, r.stderr


def test_checkpoints_of_the_other_store_or_format_are_refused(tmp_path):
    port = 7984
    sparse_ck, dense_ck = tmp_path / "sparse.ckpt", tmp_path / "dense.ckpt"
    sparse = make_checkpoint("maps-sparse", sparse_ck, port)
    dense = make_checkpoint("maps", dense_ck, port)
    assert 36000 < len(sparse) < 40000 < len(dense)  # 512 slots of 71 bytes, against 625 states of 67

    rc, err = resume("maps-sparse", sparse_ck, port)
    assert rc == 3 and "resumed from" in err  # its own store loads (then idles out: no simulator)

    rc, err = resume("maps", sparse_ck, port)
    assert rc == 2 and "refusing to resume" in err and "sparse Q store with 512 slots" in err, err
    assert "this robot has the dense Q store" in err
    rc, err = resume("maps-sparse", dense_ck, port)
    assert rc == 2 and "dense Q store (625 states)" in err and "QSTORE=sparse" in err, err
    sparse_ck.write_bytes(sparse)
    rc, err = resume("maps-sparse-s1024", sparse_ck, port)
    assert rc == 2 and "512 slots" in err and "1024 slots" in err, err

    # an older format: version 1 (before QSTORE), whatever follows
    old = bytearray(dense)
    old[8:12] = (1).to_bytes(4, "little")
    for variant, path in (("maps", dense_ck), ("maps-sparse", sparse_ck)):
        path.write_bytes(bytes(old))
        rc, err = resume(variant, path, port)
        assert rc == 2 and "format version 1, this robot reads version 2" in err and "older build" in err, err


def test_sparse_robots_killed_and_resumed_lose_and_repeat_nothing(tmp_path):
    # 5x5 uninformed with the default 512 slots: the table fills and updates
    # are skipped while the robots are killed and resumed from checkpoint +
    # journal; the run equals the sparse batch runner's, checksum for checksum.
    port, trials, seed, init = 7985, 4000, 8, "uninformed"
    ckpt = [tmp_path / f"robot{i}.ckpt" for i in (0, 1)]
    extra = lambda i: ["--checkpoint", str(ckpt[i]), "--checkpoint-interval", "0.3"]
    listener = Listener(port)
    robots = [subprocess.Popen(robot_cmd("maps-sparse", port, i, init, seed, extra(i)), stderr=subprocess.PIPE,
                               text=True) for i in (0, 1)]
    sim = subprocess.Popen([str(SIM), *KEY_ARGS, "--map", str(REPO / "maps/5x5.map"), "--trials", str(trials), "--seed",
                            str(seed), "--lcm-url", lcm_url(port), "--progress", "0", "--timeout", "15"],
                           stderr=subprocess.PIPE, text=True)
    kills = 0
    with reaped(sim, robots):
        for victim in (0, 1, 0):
            time.sleep(0.8)
            if sim.poll() is not None:
                break
            os.kill(robots[victim].pid, signal.SIGKILL)
            robots[victim].wait()
            kills += 1
            robots[victim] = subprocess.Popen(
                robot_cmd("maps-sparse", port, victim, init, seed, [*extra(victim), "--resume"]),
                stderr=subprocess.PIPE, text=True)
        sim_err, errs = wait_all(sim, robots, 120, 20)
    rec = listener.close()
    assert kills >= 2, "the run ended before the robots could be killed; make it longer"
    assert sim.returncode == 0, sim_err
    assert sum("resumed from" in e for e in errs) >= 1, errs
    fields = batch("maps-sparse", "5x5", init, str(seed), trials)[0]
    assert [rec.reports[i].q_checksum for i in (0, 1)] == [int(x, 16) for x in fields[5:7]]
    end = [r for r in rec.runs if r.status == apq.run_t.STATUS_FINISHED][0]
    assert end.trials_done == trials and end.states_explored == int(fields[2].split("/")[0])
    for i in (0, 1):
        assert rec.reports[i].store_used == 512 and rec.reports[i].skipped_updates > 0
