"""Integration tests: real simulator and robot processes over real LCM.

Each test uses its own UDP port (79xx) so that tests running at once, or
another run on the machine, cannot hear each other."""
import struct
import subprocess
import threading
import time

import pytest

from harness import (REPO, SIM, apq, batch_run, kill_after, lcm_url, robot_bin, run_system,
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


def test_garbage_and_foreign_traffic_is_dropped_and_counted():
    clean = run_system(7908, init="uninformed", seed=5, trials=300)

    def inject(listener, procs):
        step_foreign = apq.step_t()
        step_foreign.run_id = 999  # another run on the same network
        step_foreign.seq = 1
        act_foreign = apq.action_t()
        act_foreign.run_id = 1
        act_foreign.robot_id = 7  # unknown robot
        act_foreign.seq = 1
        for i in range(300):
            listener.publish("APQ_STEP", b"\x00garbage" * (i % 5))
            listener.publish("APQ_ACTION", struct.pack("<Q", i))
            listener.publish("APQ_STEP", step_foreign.encode())
            listener.publish("APQ_ACTION", act_foreign.encode())
            time.sleep(0.001)

    dirty = run_system(7909, init="uninformed", seed=5, trials=300, during=inject)
    assert dirty.sim_rc == 0, dirty.sim_err
    assert dirty.checksums() == clean.checksums()
    assert [t.steps for t in dirty.rec.trials] == [t.steps for t in clean.rec.trials]
    end = dirty.finished[0]
    assert end.dropped_undecodable > 0 and end.dropped_foreign > 0
    rep = dirty.rec.reports[0]
    assert rep.dropped_undecodable > 0 and rep.dropped_foreign > 0


def test_bad_map_is_refused_with_position(tmp_path):
    bad = tmp_path / "bad.map"
    bad.write_text(".....\n.A.B.\n..x..\n.a.b.\n")
    r = subprocess.run([str(SIM), "--map", str(bad), "--lcm-url", lcm_url(7910)], capture_output=True, text=True)
    assert r.returncode == 2
    assert f"{bad}:3:3:" in r.stderr and "'x'" in r.stderr


@pytest.mark.parametrize("args", [["--trials", "-5"], ["--success", "1.5"], ["--footprint", "1"],
                                  ["--bogus"], ["--trials", "ten"]])
def test_bad_simulator_options_exit_2(args):
    r = subprocess.run([str(SIM), "--map", str(REPO / "maps/5x5.map"), *args], capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.strip()


@pytest.mark.parametrize("args", [["--id", "2"], ["--init", "smart"], ["--alpha0", "0"], ["--sample", "9"], []])
def test_bad_robot_options_exit_2(args):
    r = subprocess.run([str(robot_bin("5x5")), *args], capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.strip()


def test_robot_built_for_another_map_refuses():
    robots = start_robots(7911, map_name="23x23")
    sim = subprocess.Popen([str(SIM), "--map", str(REPO / "maps/5x5.map"), "--trials", "10", "--startup-timeout", "2",
                            "--lcm-url", lcm_url(7911), "--progress", "0"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    errs = [p.communicate(timeout=30)[1] for p in robots]
    sim.communicate(timeout=60)
    assert [p.returncode for p in robots] == [2, 2]
    assert "built for map '23x23'" in errs[0]
    assert sim.returncode == 3
