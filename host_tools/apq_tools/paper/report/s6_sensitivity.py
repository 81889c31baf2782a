"""## 6. Which of the paper's unstated parameters moves which number: one
parameter changed at a time (experiments.Plan.sensitivity), and the
precondition of the paper's Theorem 1 for the collision penalty."""
from __future__ import annotations

from .. import experiments as ex
from .. import figures as fg
from .. import mistime
from .. import reference as ref
from .context import Context
from .fmt import med, minus, minus_g, orders, pct, q, reached, table

# the collision reward of the counter-example in tests/unit/test_heur.c
# (test_theorem_precondition_counterexample; tests/python/test_paper_report.py checks they agree)
HEUR_COUNTEREXAMPLE = -0.07
# "a small share": evaluations solved at the end at least this share
SMALL_SHARE = 0.9


def late_solved(cell: ex.Cell, runs) -> list[float]:
    """Per run, the share of solved evaluations in the last FINAL_SHARE of the trials."""
    return [float(r.evals[r.evals[:, 0] > (1 - ex.FINAL_SHARE) * cell.trials, 1].mean()) for r in runs]


def constant(cell: ex.Cell) -> bool:
    """Exploration or the learning rate held constant."""
    return cell.param("epsilon_decay") == 0 or cell.param("alpha_decay") == 0


def first_at_first_evaluation(ctx: Context) -> tuple[int, int]:
    """In how many sensitivity variants (of how many) the informed robots' first solved
    evaluation is, in the median, the first evaluation."""
    cells = [c for _, c in ctx.plan.sensitivity if "informed" in ctx.runs(c)]
    k = sum(1 for c in cells if med([r.first_solved for r in ctx.runs(c)["informed"]]) == c.param("eval_every"))
    return k, len(cells)


def in_every(k: int, n: int) -> str:
    return "in every variant" if k == n else f"in {k} of {n} variants"


def render(ctx: Context) -> list[str]:
    rows = []
    for label, cell in ctx.plan.sensitivity:
        rb = ctx.runs(cell)
        for init in fg.INITS:
            runs = rb.get(init, [])
            if not runs:
                continue
            rows.append([cell.map, label, cell.describe(), init, q([r.states for r in runs]),
                         f"{q([r.converged for r in runs], cell.trials)} ({reached([r.converged for r in runs])})",
                         q([r.first_solved for r in runs], cell.trials), pct(med(late_solved(cell, runs)), 2),
                         f"{med([r.summary['final_mean_trial_length'] for r in runs]):.2f}"])
    c0 = ctx.plan.sensitivity[0][1]
    last = f"{ex.FINAL_SHARE:.0%}"
    # constant schedules: do the greedy policies still fail at the end, and how late is "converged"?
    const = [(c, ctx.runs(c)[i]) for _, c in ctx.plan.sensitivity if constant(c) for i in fg.INITS
             if i in ctx.runs(c)]
    lates = [med(late_solved(c, runs)) for c, runs in const]
    if const and 2 * sum(1 for v in lates if v < 1) >= len(lates) and min(lates) >= SMALL_SHARE:
        const_text = ("With constant exploration the *converged* trial, the last failed evaluation, mostly measures "
                      "how long the run was: the greedy policy still fails a small share of the evaluations at the "
                      f"end (column \"last {last}\"), and the last of those failures comes shortly before the end.")
    elif const:
        const_text = ("With constant exploration the greedy policy is solved in "
                      + ("nearly every evaluation" if min(lates) >= SMALL_SHARE else "fewer of the evaluations")
                      + f" at the end (column \"last {last}\").")
    else:
        const_text = ""
    lo, hi = ref.converged_range()
    settled = [med([r.converged for r in runs]) for c, runs in const]
    paper_order = orders(lo) if orders(lo) == orders(hi) else f"{orders(lo)} to {orders(hi)}"
    push = (f"constant schedules push it to the paper's {paper_order}"
            if settled and all(orders(v) in (orders(lo), orders(hi)) for v in settled)
            else f"constant schedules push it up, short of the paper's {paper_order}")
    k, n = first_at_first_evaluation(ctx)
    return [
        "## 6. Which of the paper's unstated parameters moves which number", "",
        f"One parameter changed at a time from the defaults, {c0.n_seeds} seeds, {c0.trials:,} trials on {c0.map} "
        "(γ and the success probability are built into the robot's ROM: those rows use batch runners built "
        "with another ROM, `build/paper/rom/g<γ>-s<p>/`, by `host_tools/paper.mk`).", "",
        table(["grid", "variant", "parameters", "init", "states explored", "converged (seeds)", "first solved",
               f"evaluations solved in the last {last} of trials (median)", "final mean trial length"], rows), "",
        *([const_text, ""] if const_text else []),
        "Reading the table: the number of states the informed robots explore is set by the exploration "
        "schedule and the success probability; the convergence trial by whether exploration and the learning "
        f"rate decay ({push}); γ, the history sample "
        "and the slower decays move neither far. The first solved evaluation of the informed robots is the "
        f"first evaluation {in_every(k, n)}.", "",
        heuristic_note(), "",
    ]


def heuristic_note() -> str:
    """Theorem 1's precondition for the collision penalty, from the single-agent values of the ROM."""
    step, gamma, p = ex.ROM_DEFAULT["reward_step"], ex.ROM_DEFAULT["gamma"], ex.ROM_DEFAULT["success"]
    u = mistime.single_agent_values(2, p, gamma, step)
    margin = gamma * (u[1] - u[2])
    bound = step - margin
    paper = ref.REWARDS["collision"]
    if paper < bound:
        meets = "meets it, with a small margin" if bound - paper < abs(step) else "meets it, with a wide margin"
    else:
        meets = "does not meet it"
    return (
        "**A note on the heuristic's precondition.** Theorem 1 needs the multiagent rewards to be no better "
        "than the single-agent ones (the paper's inequalities 4 and 5). For a move *away* from the goal a "
        "collision can be better than success: the robot bounces back and stays closer to its goal. The unit "
        "test of the theorem (`tests/unit/test_heur.c`) finds that the ROM heuristic is admissible and "
        f"monotonic only for collision penalties below about {minus(bound, 2)} (γ·(U₁ − U₂) = {margin:.3f} more "
        f"than a step); with {minus_g(HEUR_COUNTEREXAMPLE)} it fails. The paper's {minus_g(paper)} {meets}; the "
        "mistiming penalty only lowers multiagent values, so the heuristic stays admissible there (the same test "
        "checks the wall map with mistiming).")
