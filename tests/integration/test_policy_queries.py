"""Policy queries over LCM (issue 16): the simulator asks the robots for their
greedy joint policy with policy query steps (step_t MODE_EVAL, FLAG_TRIAL_START
| FLAG_QUERY at any joint state, between trials; lcmtypes/README.md "Policy
queries"). `apq_sim --policy-log FILE` asks after every evaluation, in all 600
joint states of 5x5, and writes one line an evaluation; `apq_batch
--policy-log FILE` writes the same lines from its agents (sim_drive_query).

The two must be equal byte for byte, and asking must change no learning
result: the per-trial results and the Q checksums of a run with queries are
those of the same run without them (over LCM and in the batch runner), also
over a lossy network and with robots killed and resumed from their checkpoints."""
import csv
import os
import signal
import subprocess
import time

import pytest

from harness import KEY_ARGS, REPO, ROBOTS, SIM, batch_bin, batch_run, lcm_url, read_records, reaped, robot_bin, run_system, wait_all

SEED, TRIALS, EVAL_EVERY = 5, 300, 100


def trials_of(rec):
    return [(t.trial, t.steps, t.success, t.collisions, t.states_explored, tuple(t.reward_sum_q16))
            for t in rec.trials]


def batch_policy(tmp_path, init, extra=()):
    """The batch runner's run with --policy-log: (policy lines, trial rows with seq, checksums)."""
    log, trials = tmp_path / f"batch_{init}.policy", tmp_path / f"batch_{init}_trials.csv"
    out = subprocess.run([str(batch_bin("5x5")), "--map", str(REPO / "maps/5x5.map"), "--init", init,
                          "--seeds", str(SEED), "--trials", str(TRIALS), "--eval-every", str(EVAL_EVERY),
                          "--policy-log", str(log), "--trials-csv", str(trials), *extra],
                         check=True, capture_output=True, text=True).stdout.split()
    rows = [(int(r["trial"]), int(r["steps"]), int(r["seq"])) for r in csv.DictReader(open(trials))]
    return log.read_text(), rows, [int(out[5], 16), int(out[6], 16)]


def parse_policy(text):
    lines = text.splitlines()
    parsed = []
    for line in lines:
        w = line.split()
        assert w[0::2][:4] == ["after_trial", "states", "fnv1a", "actions"], line
        parsed.append((int(w[1]), int(w[3]), w[5], w[7]))
    return parsed


def fnv1a32(data: bytes) -> int:
    h = 2166136261
    for b in data:
        h = ((h ^ b) * 16777619) & 0xFFFFFFFF
    return h


def test_the_robots_policy_queried_over_lcm_is_the_batch_runners(tmp_path):
    for init, port, port_plain in (("informed", 7920, 7921), ("uninformed", 7922, 7923)):
        log = tmp_path / f"lcm_{init}.policy"
        res = run_system(port, init=init, seed=SEED, trials=TRIALS,
                         sim_extra=("--eval-every", str(EVAL_EVERY), "--policy-log", str(log)))
        assert res.sim_rc == 0, res.sim_err
        assert res.robot_rcs == [0, 0], res.robot_errs
        text = log.read_text()
        policy = parse_policy(text)
        # after every evaluation, every joint state of 5x5 (both robots on distinct cells)
        assert [p[0] for p in policy] == [100, 200, 300]
        assert all(p[1] == 600 and len(p[3]) == 1200 and set(p[3]) <= set("0123") for p in policy)
        assert all(int(p[2], 16) == fnv1a32(p[3].encode()) for p in policy)
        assert len({p[3] for p in policy}) > 1 or init == "uninformed"  # the policy changes as it learns
        queries = 3 * 600
        assert f"sim: {queries} policy query steps" in res.sim_err, res.sim_err

        # the batch runner's oracle: the same lines, and the same trials numbered the same
        b_text, b_rows, b_sums = batch_policy(tmp_path, init)
        assert text == b_text, "the robots' answers differ from the batch runner's oracle"
        assert [(t.trial, t.steps, t.seq) for t in res.rec.trials] == b_rows
        assert res.checksums() == b_sums
        # a robot answers each query step once: its steps are the simulator's lockstep rounds, queries included
        assert [res.rec.reports[i].steps_answered for i in (0, 1)] == [res.rec.reports[0].seq] * 2

        # and the queries changed no learning: the run without them has the same trials and tables
        plain = run_system(port_plain, init=init, seed=SEED, trials=TRIALS, sim_extra=("--eval-every", str(EVAL_EVERY)))
        assert plain.sim_rc == 0, plain.sim_err
        assert trials_of(plain.rec) == trials_of(res.rec)
        assert plain.checksums() == res.checksums()
        assert [(e.after_trial, e.solved, tuple(e.arrival_step)) for e in plain.rec.evals] == \
               [(e.after_trial, e.solved, tuple(e.arrival_step)) for e in res.rec.evals]
        assert plain.finished[0].steps_total == res.finished[0].steps_total
        assert plain.rec.reports[0].seq + queries == res.rec.reports[0].seq
        assert batch_run("5x5", init, SEED, TRIALS, extra=("--eval-every", str(EVAL_EVERY)))[1] == res.checksums()


def test_policy_queries_over_a_lossy_duplicating_network_get_the_same_answers(tmp_path):
    """20% of the protocol messages dropped and 10% doubled each way: lost
    query steps and answers are re-sent, and the answers are the same."""
    faults = ["--drop-rate", "0.2", "--dup-rate", "0.1"]
    log = tmp_path / "lossy.policy"
    res = run_system(7926, init="informed", seed=SEED, trials=TRIALS,
                     sim_extra=["--eval-every", str(EVAL_EVERY), "--policy-log", str(log), *faults,
                                "--fault-seed", "5", "--resend-ms", "0.3"],
                     robot_extra=[*faults, "--fault-seed", "9"])
    assert res.sim_rc == 0, res.sim_err
    resent = [l for l in res.sim_err.splitlines() if "policy query steps" in l]
    assert resent and int(resent[0].split("(")[1].split()[0]) > 0, res.sim_err  # faults hit the queries
    b_text, b_rows, b_sums = batch_policy(tmp_path, "informed")
    assert log.read_text() == b_text
    assert [(t.trial, t.steps, t.seq) for t in res.rec.trials] == b_rows
    assert res.checksums() == b_sums


@pytest.mark.sanitize_skip(reason="kill and resume (test_reliability.py) and queries (the other tests here) each run "
                                  "in the pass")
def test_robots_killed_and_resumed_amid_queries_answer_as_the_batch_runner(tmp_path):
    """Robots with checkpoints, killed (SIGKILL) four times in a run that asks
    600 queries after every evaluation (a large share of its lockstep rounds), and
    resumed from checkpoint and journal: the journal replays the query steps
    like any step, and the policy log and the Q checksums are the batch runner's."""
    port, trials, seed, init, every = 7927, 2000, 8, "uninformed", 50
    ckpt = [tmp_path / f"robot{i}.ckpt" for i in ROBOTS]
    log, records = tmp_path / "lcm.policy", tmp_path / "records.lcmlog"

    def robot(i, *extra):
        return subprocess.Popen([str(robot_bin("5x5")), *KEY_ARGS, "--id", str(i), "--init", init, "--seed", str(seed),
                                 "--lcm-url", lcm_url(port), "--quiet", "--idle-timeout", "20",
                                 "--checkpoint", str(ckpt[i]), "--checkpoint-interval", "0.3", *extra],
                                stderr=subprocess.PIPE, text=True)

    robots = [robot(i) for i in ROBOTS]
    sim = subprocess.Popen([str(SIM), *KEY_ARGS, "--map", str(REPO / "maps/5x5.map"), "--trials", str(trials), "--seed", str(seed),
                            "--eval-every", str(every), "--lcm-url", lcm_url(port), "--progress", "0",
                            "--timeout", "15", "--records-log", str(records), "--policy-log", str(log)],
                           stderr=subprocess.PIPE, text=True)
    kills = 0
    with reaped(sim, robots):
        for victim in (0, 1, 0, 1):
            time.sleep(0.8 if kills == 0 else 0.6)
            if sim.poll() is not None:
                break
            os.kill(robots[victim].pid, signal.SIGKILL)
            robots[victim].wait()
            kills += 1
            robots[victim] = robot(victim, "--resume")
        sim_err, errs = wait_all(sim, robots, 120, 20)
    assert kills >= 3, "the run ended before the robots could be killed; make it longer"
    assert sim.returncode == 0, sim_err
    assert sum("resumed from" in e for e in errs) >= 1, errs
    b_log = tmp_path / "batch.policy"
    _, sums = batch_run("5x5", init, seed, trials, extra=("--eval-every", str(every), "--policy-log", str(b_log)))
    rec = read_records(records)
    assert [rec.reports[i].q_checksum for i in ROBOTS] == sums
    assert log.read_text() == b_log.read_text()
    assert len(log.read_text().splitlines()) == trials // every
