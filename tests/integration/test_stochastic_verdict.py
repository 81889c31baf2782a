"""The stochastic verdict (issue 16; sim/sim_verdict.h): with --stochastic,
apq_sim solves V* of the real team game at the run's start and, after every
evaluation, judges the robots' greedy joint policy, asked with policy query
steps; apq_batch judges its agents' through sim_drive_query, in the same
order. The two must agree field for field: the evaluations tables'
stochastic columns (the LCM run's written by the host tools from its EVAL
records), the EVAL records against the batch table, summary.json's
"stochastic" object, and the learning itself (trials with their seq numbers,
Q checksums). Without --stochastic nothing of it appears (the SAME check of
the reference results covers the batch runner's files byte for byte)."""
import csv
import io
import json
import math
import subprocess

from harness import REPO, batch_bin, run_system

from apq_tools.analysis import STOCHASTIC_COLUMNS, eval_columns, eval_rows, format_csv
from apq_tools.logs import read_run_log
from apq_tools.repo import import_types

SEED, TRIALS, EVAL_EVERY = 5, 300, 100


def batch_out(tmp_path, init, extra=()):
    out = tmp_path / f"batch_{init}"
    subprocess.run([str(batch_bin("5x5")), "--map", str(REPO / "maps/5x5.map"), "--init", init, "--seeds", str(SEED),
                    "--trials", str(TRIALS), "--eval-every", str(EVAL_EVERY), "--out", str(out), "--stochastic",
                    *extra], check=True, capture_output=True, text=True)
    evals = list(csv.DictReader(open(out / f"{init}_s{SEED}_evals.csv")))
    trials = [(int(r["trial"]), int(r["steps"]), int(r["seq"])) for r in csv.DictReader(open(out / f"{init}_s{SEED}_trials.csv"))]
    return evals, trials, json.load(open(out / "summary.json"))["runs"][0]


def lcm_tables(records):
    """The LCM run's evaluations table as sim-run writes it (analysis.py), parsed."""
    log = read_run_log(records, import_types(REPO))
    return list(csv.DictReader(io.StringIO(format_csv(eval_columns(log), eval_rows(log)))))


def same_number(a, b):
    return (math.isnan(a) and math.isnan(b)) or a == b


def check_agree(tmp_path, init, port, extra=()):
    records = tmp_path / f"{init}.lcmlog"
    res = run_system(port, init=init, seed=SEED, trials=TRIALS,
                     sim_extra=("--eval-every", str(EVAL_EVERY), "--stochastic", "--records-log", str(records), *extra))
    assert res.sim_rc == 0, res.sim_err
    assert res.robot_rcs == [0, 0], res.robot_errs
    b_evals, b_trials, b_run = batch_out(tmp_path, init, extra)

    # the learning is the batch runner's, query steps numbered alike
    assert [(t.trial, t.steps, t.seq) for t in res.rec.trials] == b_trials
    assert res.checksums() == [int(x, 16) for x in b_run["q_checksums"]]
    # the evaluations tables: the stochastic columns byte for byte
    l_evals = lcm_tables(records)
    assert len(l_evals) == len(b_evals) == TRIALS // EVAL_EVERY
    for lr, br in zip(l_evals, b_evals):
        assert [lr[c] for c in STOCHASTIC_COLUMNS] == [br[c] for c in STOCHASTIC_COLUMNS]
        assert lr["after_trial"] == br["after_trial"] and lr["solved"] == br["solved"]
    # the EVAL records field for field against the batch table
    for e, br in zip(res.rec.evals, b_evals):
        cells = [e.v_policy[0], e.v_policy[1], e.v_policy_sum, e.regret, e.nash_epsilon[0], e.nash_epsilon[1],
                 e.ci95_sum]
        cols = ["v_policy_0", "v_policy_1", "v_policy_sum", "regret", "nash_epsilon_0", "nash_epsilon_1", "ci95_sum"]
        assert all(same_number(x, float(br[c]) if br[c] else math.nan) for x, c in zip(cells, cols)), (e, br)
        assert {1: "exact", 2: "monte-carlo"}[e.stochastic_method] == br["stochastic_method"]
        assert e.policy_states == int(br["policy_states"])
    # summary.json's stochastic object
    l_run = res.rec.summaries[0]
    assert l_run["stochastic"] == b_run["stochastic"]
    assert l_run["stochastic"]["solver"] == "search" and l_run["stochastic"]["states_total"] == 600
    # the deterministic verdict stays beside it
    assert l_run["optimal"] == b_run["optimal"] and l_run["converged_trial"] == b_run["converged_trial"]
    # the robots answered every query once: their steps are the lockstep rounds
    assert [res.rec.reports[i].steps_answered for i in (0, 1)] == [res.rec.reports[0].seq] * 2
    assert "policy query steps" in res.sim_err
    return l_run["stochastic"], b_evals


def test_the_stochastic_verdict_over_lcm_is_the_batch_runners(tmp_path):
    for init, port in (("informed", 7930), ("uninformed", 7931)):
        st, evals = check_agree(tmp_path, init, port)
        assert st["method"] == "exact" and st["ci95"] is None
        assert all(r["stochastic_method"] == "exact" and int(r["policy_states"]) > 0 for r in evals)
        regret = float(evals[-1]["regret"])
        assert st["regret"] == regret and regret >= -1e-9  # V* bounds every policy's value
        within = sum(float(r["regret"]) <= 0.01 for r in evals)
        assert st["evaluations_within_tolerance"] == within


def test_monte_carlo_over_the_state_cap_agrees_too(tmp_path):
    """A cap of 50 joint states: the solve (76 on 5x5) does not fit, so the
    run refuses; with 100 the solve fits, the evaluations (and some best
    responses) of a policy reaching more are sampled, NaN epsilons are empty
    cells and null."""
    r = subprocess.run([str(batch_bin("5x5")), "--map", str(REPO / "maps/5x5.map"), "--trials", "10", "--stochastic",
                        "--stochastic-max-states", "50"], capture_output=True, text=True)
    assert r.returncode == 2 and "--stochastic" in r.stderr
    st, evals = check_agree(tmp_path, "uninformed", 7932, ("--stochastic-max-states", "100", "--stochastic-episodes",
                                                           "400"))
    methods = {r["stochastic_method"] for r in evals}
    assert methods <= {"exact", "monte-carlo"}
    for r in evals:
        if r["stochastic_method"] == "monte-carlo":
            assert r["policy_states"] == "0" and float(r["ci95_sum"]) > 0
    if st["method"] == "monte-carlo":
        assert st["ci95"]["sum"] > 0


def test_without_the_flag_nothing_of_it_appears(tmp_path):
    records = tmp_path / "plain.lcmlog"
    res = run_system(7933, init="informed", seed=SEED, trials=TRIALS,
                     sim_extra=("--eval-every", str(EVAL_EVERY), "--records-log", str(records)))
    assert res.sim_rc == 0, res.sim_err
    assert all(e.stochastic_method == 0 and e.regret == 0 and e.policy_states == 0 for e in res.rec.evals)
    assert "stochastic" not in res.rec.summaries[0]
    assert not set(STOCHASTIC_COLUMNS) & set(lcm_tables(records)[0])
    assert "policy query steps" not in res.sim_err
