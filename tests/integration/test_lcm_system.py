"""Integration tests: real simulator and robot processes over real LCM.

Each test uses its own UDP port (79xx) so that tests running at once, or
another run on the machine, cannot hear each other."""
import struct
import subprocess
import threading
import time

import pytest

from harness import (INSECURE, KEY_ARGS, REPO, ROBOTS, SIM, apq, batch_run, kill_after, lcm_url, robot_bin, run_system,
                     start_robots)


def test_informed_5x5_reaches_equilibrium():
    res = run_system(7901, init="informed", trials=1500)
    assert res.sim_rc == 0, res.sim_err
    assert res.robot_rcs == [0, 0], res.robot_errs
    end = res.finished[0]
    assert end.trials_done == 1500
    assert end.converged_trial >= 0, "informed robots did not reach the equilibrium"
    assert res.rec.evals[-1].solved
    # every record arrived and counts add up
    assert [t.trial for t in res.rec.trials] == list(range(1, 1501))
    assert end.states_explored == res.rec.trials[-1].states_explored
    assert end.states_total == 600


@pytest.mark.sanitize_skip(reason="two longer runs of the paths test_informed_5x5_reaches_equilibrium and the "
                                  "identical runs run")
def test_informed_explores_fewer_states_than_uninformed():
    inf = run_system(7902, init="informed", seed=3, trials=2000)
    uninf = run_system(7903, init="uninformed", seed=3, trials=2000)
    assert inf.sim_rc == 0 and uninf.sim_rc == 0
    s_inf, s_uninf = inf.finished[0].states_explored, uninf.finished[0].states_explored
    assert s_inf < s_uninf, (s_inf, s_uninf)
    assert s_uninf == 600  # uninformed agents explore every joint state, as in the paper


def test_identical_runs_give_identical_trials_and_tables():
    a = run_system(7904, init="uninformed", seed=11, trials=400)
    b = run_system(7905, init="uninformed", seed=11, trials=400)
    assert a.sim_rc == 0 and b.sim_rc == 0
    key = lambda rec: [(t.trial, t.steps, t.success, t.collisions, t.states_explored,
                        tuple(t.reward_sum_q16)) for t in rec.trials]
    assert key(a.rec) == key(b.rec)
    assert a.checksums() == b.checksums()
    # and the in-process batch runner, the same cores without LCM, agrees bit for bit
    fields, sums = batch_run("5x5", "uninformed", 11, 400)
    assert sums == a.checksums()
    assert int(fields[1]) == 400
    # a different seed gives a different run
    c = run_system(7906, init="uninformed", seed=12, trials=400)
    assert key(c.rec) != key(a.rec)


@pytest.mark.parametrize("map_name,init,trials,port", [("5x5", "uninformed", 300, 7912), ("23x23", "uninformed", 15, 7913),
                                                       ("23x23", "informed", 200, 7914)])
def test_batch_runner_equals_the_lcm_system_trial_for_trial(tmp_path, map_name, init, trials, port):
    """The in-process runner and the three processes give the same records."""
    lcm_res = run_system(port, map_file=f"maps/{map_name}.map", map_name=map_name, init=init, seed=4, trials=trials)
    assert lcm_res.sim_rc == 0, lcm_res.sim_err
    out = tmp_path / "batch"
    subprocess.run([str(REPO / "build/maps" / map_name / "apq_batch"), "--map", str(REPO / "maps" / f"{map_name}.map"),
                    "--init", init, "--seeds", "4", "--trials", str(trials), "--out", str(out)],
                   check=True, capture_output=True)
    import csv
    import json
    rows = list(csv.DictReader(open(out / f"{init}_s4_trials.csv")))
    assert len(rows) == trials == len(lcm_res.rec.trials)
    for row, t in zip(rows, lcm_res.rec.trials):
        assert (int(row["trial"]), int(row["steps"]), int(row["success"]), int(row["collisions"]),
                int(row["states_explored"]), int(row["seq"])) == \
               (t.trial, t.steps, int(t.success), t.collisions, t.states_explored, t.seq)
        assert float(row["reward_sum_0"]) * 65536 == t.reward_sum_q16[0]
    # the evaluations too, with the simulator's new fields (issue 9); the batch table adds the equilibrium check
    evals = list(csv.DictReader(open(out / f"{init}_s4_evals.csv")))
    fields = ("after_trial", "solved", "arrival_step_0", "arrival_step_1", "collisions", "converged_trial", "steps",
              "cap", "arrival_sum", "optimal_sum", "optimal_makespan")
    assert [tuple(int(r[f]) for f in fields) for r in evals] == \
           [(e.after_trial, int(e.solved), *e.arrival_step[:e.num_robots], e.collisions, e.converged_trial, e.steps, e.cap,
             e.arrival_sum, e.optimal_sum, e.optimal_makespan) for e in lcm_res.rec.evals]
    assert all(r["nash"] in ("0", "1") for r in evals)
    run = json.load(open(out / "summary.json"))["runs"][0]
    assert [int(x, 16) for x in run["q_checksums"]] == lcm_res.checksums()
    assert run["states_explored"] == lcm_res.finished[0].states_explored
    assert run["converged_trial"] == (None if lcm_res.finished[0].converged_trial < 0
                                      else lcm_res.finished[0].converged_trial)


def test_killed_robot_ends_the_run_with_a_clear_error():
    res = run_system(7907, init="uninformed", trials=10**6, sim_extra=("--timeout", "1"),
                     during=kill_after(1.0, 1), timeout=60)
    assert res.sim_rc == 3
    assert "robot 1 silent" in res.sim_err
    assert res.aborted and "robot 1 silent" in res.aborted[0].message
    assert len(res.rec.trials) > 0  # what was recorded before stays readable


RUN_ID = 0x5EC2E7

def hostile_publisher(listener, procs):
    """Another program on the same network, publishing on the run's channels
    for as long as the simulator runs: garbage, wrong types, foreign runs,
    unknown robots, stale and future sequence numbers, bad actions, floods.
    It does not know the run's identifier (RUN_ID), except for the messages
    whose sequence numbers are stale or from the future."""
    def msgs(i):
        step = apq.step_t()
        step.run_id, step.seq = 999, i  # another run
        spoof_step = apq.step_t()
        spoof_step.run_id, spoof_step.seq, spoof_step.map_hash = RUN_ID, 10**9 + i, 0x164A7D03  # future seq
        stale_step = apq.step_t()
        stale_step.run_id, stale_step.seq, stale_step.map_hash = RUN_ID, 2, 0x164A7D03
        unknown = apq.action_t()
        unknown.run_id, unknown.robot_id, unknown.seq = RUN_ID, 7, i
        spoofed = apq.action_t()
        spoofed.run_id, spoofed.robot_id, spoofed.seq, spoofed.action = 42, 0, i, 1  # right robot, wrong run
        stale_act = apq.action_t()
        stale_act.run_id, stale_act.robot_id, stale_act.seq, stale_act.action = RUN_ID, 1, 2, 2
        bad_act = apq.action_t()
        bad_act.run_id, bad_act.robot_id, bad_act.seq, bad_act.action = RUN_ID, 0, 10**9, 77
        wrong_type = apq.trial_t()
        return [("APQ_STEP", b"\x00garbage" * (i % 7)), ("APQ_ACTION", struct.pack("<Q", i)),
                ("APQ_STEP", step.encode()), ("APQ_STEP", spoof_step.encode()), ("APQ_STEP", stale_step.encode()),
                ("APQ_ACTION", unknown.encode()), ("APQ_ACTION", spoofed.encode()),
                ("APQ_ACTION", stale_act.encode()), ("APQ_ACTION", bad_act.encode()),
                ("APQ_STEP", wrong_type.encode()), ("APQ_ROBOT", b"\xff" * 40)]

    def flood():
        time.sleep(0.3)  # from here on, seq 2 is stale
        i = 0
        while procs["sim"].poll() is None:
            for ch, data in msgs(i):
                listener.publish(ch, data)
            i += 1
            if i % 10 == 0:
                time.sleep(0.002)
    threading.Thread(target=flood, daemon=True).start()


def test_hostile_traffic_is_dropped_and_counted_and_changes_nothing():
    # An unsigned run (--insecure): the filters behind the signature check
    # (run id, robot id, seq, decoding) on their own. test_signing.py floods a keyed run.
    clean = run_system(7908, init="uninformed", seed=5, trials=1500, run_id=RUN_ID)
    dirty = run_system(7909, init="uninformed", seed=5, trials=1500, during=hostile_publisher, run_id=RUN_ID,
                       key=INSECURE)
    assert dirty.sim_rc == 0, dirty.sim_err
    assert dirty.robot_rcs == [0, 0], dirty.robot_errs
    assert dirty.checksums() == clean.checksums()
    end, ref = dirty.finished[0], clean.finished[0]
    assert (end.steps_total, end.states_explored, end.converged_trial) == \
           (ref.steps_total, ref.states_explored, ref.converged_trial)
    # The records from the simulator's log: the flood cost none.
    assert [(t.trial, t.steps) for t in dirty.rec.trials] == [(t.trial, t.steps) for t in clean.rec.trials]
    assert len(dirty.rec.trials) == 1500
    assert end.dropped_undecodable > 0 and end.dropped_foreign > 0 and end.dropped_stale > 0
    for rid in ROBOTS:
        rep = dirty.rec.reports[rid]
        assert rep.dropped_undecodable > 0 and rep.dropped_foreign > 0 and rep.dropped_stale > 0


def test_bad_map_is_refused_with_position(tmp_path):
    bad = tmp_path / "bad.map"
    bad.write_text(".....\n.A.B.\n..x..\n.a.b.\n")
    r = subprocess.run([str(SIM), *KEY_ARGS, "--map", str(bad), "--lcm-url", lcm_url(7910)], capture_output=True, text=True)
    assert r.returncode == 2
    assert f"{bad}:3:3:" in r.stderr and "'x'" in r.stderr


@pytest.mark.parametrize("args", [["--trials", "-5"], ["--success", "1.5"], ["--footprint", "1"],
                                  ["--bogus"], ["--trials", "ten"]])
def test_bad_simulator_options_exit_2(args):
    r = subprocess.run([str(SIM), *KEY_ARGS, "--map", str(REPO / "maps/5x5.map"), *args], capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.strip()


@pytest.mark.parametrize("args", [["--id", "2"], ["--init", "smart"], ["--alpha0", "0"], ["--sample", "9"], []])
def test_bad_robot_options_exit_2(args):
    r = subprocess.run([str(robot_bin("5x5")), *KEY_ARGS, *args], capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.strip()


def test_robot_built_for_another_map_refuses():
    robots = start_robots(7911, map_name="23x23")
    sim = subprocess.Popen([str(SIM), *KEY_ARGS, "--map", str(REPO / "maps/5x5.map"), "--trials", "10", "--startup-timeout", "2",
                            "--lcm-url", lcm_url(7911), "--progress", "0"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    errs = [p.communicate(timeout=30)[1] for p in robots]
    sim.communicate(timeout=60)
    assert [p.returncode for p in robots] == [2, 2]
    assert "built for map '23x23'" in errs[0]
    assert sim.returncode == 3
