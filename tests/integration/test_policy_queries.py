"""Policy queries over LCM (issue 16): the simulator asks the robots for their
greedy joint policy with policy query steps (step_t MODE_EVAL, FLAG_TRIAL_START
| FLAG_QUERY at any joint state, between trials; lcmtypes/README.md "Policy
queries"). `apq_sim --policy-log FILE` asks after every evaluation, in all 600
joint states of 5x5, and writes one line an evaluation; `apq_batch
--policy-log FILE` writes the same lines from its agents (sim_drive_query).

The two must be equal byte for byte, and asking must change no learning
result: the per-trial results and the Q checksums of a run with queries are
those of the same run without them (over LCM and in the batch runner)."""
import csv
import subprocess

from harness import REPO, batch_bin, batch_run, run_system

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
