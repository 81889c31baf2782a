"""## 7. Maps where the robots must coordinate: the four maps of
gridmaps.COORDINATION (their solo paths conflict, so one robot must yield or
wait), informed against uninformed, judged by both verdicts: the
deterministic one (the all-succeed greedy trajectory's arrival sum against
the joint optimum) and the stochastic one (the greedy policy's regret in the
real game against V*, summary.json's `stochastic`). Where the two disagree,
on a final policy or on any evaluation, the words say which way and why."""
from __future__ import annotations

import math

import numpy as np

from .. import experiments as ex
from .. import figures as fg
from .context import Context
from .fmt import fig, med, q, table, words

# what each map is for, in the words of the table (the maps' own comments say more)
KIND = {"coord_bay": "a corridor with a passing bay", "coord_doorway": "a doorway between two rooms",
        "coord_gap": "a corridor with a passing gap", "coord_cross": "an obstacle field the robots cross"}


def _g(v: float, digits: int = 4) -> str:
    if v is None or not math.isfinite(v):
        return "–"
    return f"{0.0 if abs(v) < 1e-9 else v:.{digits}f}"  # an epsilon of -1e-12 is 0 up to the solver's tolerance


def med_range(values, digits: int = 4) -> str:
    """Median [min – max] over the seeds (NaN or None left out)."""
    vals = [v for v in values if v is not None and math.isfinite(v)]
    if not vals:
        return "–"
    return f"{_g(float(np.median(vals)), digits)} [{_g(min(vals), digits)} – {_g(max(vals), digits)}]"


def run_facts(r: ex.Run, tol: float) -> dict:
    """One run's two verdicts, on the final policy and on every evaluation."""
    st, o = r.summary["stochastic"], r.summary["optimal"]
    solved = r.evals[:, 1] == 1
    within = r.stoch[:, 1] <= tol  # NaN (unknown) is never within
    return {"solved": bool(o["final_optimal"]), "within": st["regret"] is not None and st["regret"] <= tol,
            "regret": st["regret"] if st["regret"] is not None else math.nan,
            "eps": [e if e is not None else math.nan for e in st["nash_epsilon"]],
            "arrival_sum": o["final_arrival_sum"], "optimum": o["sum"],
            "det": r.converged, "sto": st["converged_trial"],
            "evals": len(solved), "solved_over": int((solved & ~within).sum()),
            "unsolved_within": int((~solved & within).sum())}


def _count(n: int, of: int) -> str:
    return f"{'none' if n == 0 else words(n)} of {words(of)}"


def _map_words(label: str, facts: dict, tol: float) -> str:
    """What the verdicts say on one map, both inits together: where they agree, where not and why."""
    allf = [f for fs in facts.values() for f in fs]
    n = len(allf)
    agree = sum(f["solved"] == f["within"] for f in allf)
    over = [f for f in allf if f["solved"] and not f["within"]]
    under = [f for f in allf if not f["solved"] and f["within"]]
    det = sum(f["det"] is not None for f in allf)
    sto = sum(f["sto"] is not None for f in allf)
    out = [f"**{label}.** The deterministic verdict converges in {_count(det, n)} runs, the stochastic one in "
           f"{_count(sto, n)}; on the final policy they agree in {_count(agree, n)} runs."]
    if over:
        out.append(f"In {_count(len(over), n)} runs the final all-succeed trajectory is jointly optimal (solved), yet "
                   f"the policy's regret is over the tolerance (median {_g(med([f['regret'] for f in over]))}): "
                   "the all-succeed evaluation judges one trajectory, and the value is lost in what it does not see: "
                   "the states after a failed move, where a robot's policy may collide or go round.")
    if under:
        extra = med([f["arrival_sum"] - f["optimum"] for f in under if f["arrival_sum"] is not None])
        how = (f"its all-succeed arrivals sum to {_g(extra, 0)} step{'s' if extra != 1 else ''} more than the "
               "joint optimum" if math.isfinite(extra) else "a robot does not arrive in the all-succeed evaluation")
        out.append(f"In {_count(len(under), n)} runs the final policy is not solved ({how}) and yet its regret is "
                   "within the tolerance: the longer plan, a robot yielding or waiting longer than the all-succeed "
                   "optimum needs, is a margin against the partner's failed moves that the real game values "
                   "within the tolerance of the best, and the deterministic verdict calls it wrong.")
    if not over and not under:
        out.append("No final policy is judged differently by the two verdicts.")
    evals = sum(f["evals"] for f in allf)
    so, uw = sum(f["solved_over"] for f in allf), sum(f["unsolved_within"] for f in allf)
    out.append(f"Over all {evals:,} evaluations, {so:,} were solved with regret over the tolerance and {uw:,} "
               "unsolved within it.")
    return " ".join(out)


def _spent(ctx: Context, cells: dict) -> str:
    """', here 3.2 minutes with --jobs 2' (seconds under 90) from timing.json, or nothing when a cell's time is not known."""
    t = (ctx.timing or {}).get("cells", {})
    if not cells or not all(c.key in t and not t[c.key].get("reused") for c in cells.values()):
        return ""
    seconds = sum(t[c.key]["seconds"] for c in cells.values())
    spent = f"{seconds / 60:.1f} minutes" if seconds >= 90 else f"{seconds:.0f} seconds"
    return f", here {spent} with --jobs {ctx.timing['jobs']}"


def render(ctx: Context) -> list[str]:
    plan = ctx.plan
    cells = plan.coordination
    if not cells:
        return []
    tol = ex.REGRET_TOLERANCE
    anycell = next(iter(cells.values()))
    seeds = f"{anycell.n_seeds} seeds ({anycell.seeds[0]}–{anycell.seeds[1]})"
    lines = ["## 7. Maps where the robots must coordinate", "",
             "On every map above the two solo shortest paths are compatible. On these four they conflict: one "
             "robot must yield or wait, and the joint optimum exceeds the sum of the solo paths. Each map runs "
             f"informed and uninformed robots for {anycell.trials:,} trials, {seeds}, with the stochastic verdict "
             "(`--stochastic`) beside the deterministic one. The deterministic verdict solves an evaluation when "
             "the greedy pair, every move succeeding, arrives without a collision in the joint optimum's sum of "
             "arrival steps; the stochastic verdict evaluates the same greedy policy exactly in the game the "
             "robots learn in (moves fail, collisions cost both, discounted returns) and calls it optimal when "
             f"its regret V*(start) − V(start) is at most {tol:g}; each converges at the first evaluation after "
             "which every evaluation passes it. A robot's Nash epsilon is what it would gain by its best response "
             f"to the other's fixed policy. The trial budget keeps the section's runs to a few minutes "
             f"of `make paper`{_spent(ctx, cells)} (the table of the runs below).", ""]
    rows, facts_by_map, regret_panels, team_eps = [], {}, [], []
    for name, cell in cells.items():
        rb = ctx.runs(cell)
        first = next(iter(rb.values()))[0].summary
        o, st = first["optimal"], first["stochastic"]
        team = ex.team_optimum(ctx.repo, name)
        team_eps.append(team["nash_epsilon"])
        facts = {init: [run_facts(r, tol) for r in runs] for init, runs in rb.items()}
        facts_by_map[name] = facts
        for init in fg.INITS:
            runs = rb.get(init, [])
            if not runs:
                continue
            fs = facts[init]
            rows.append([f"{name}: {KIND.get(name, '')}", init,
                         f"{o['sum']} ({' + '.join(map(str, o['shortest']))})", _g(st["v_opt"]),
                         " and ".join(_g(e) for e in team["nash_epsilon"]),
                         f"{sum(f['det'] is not None for f in fs)} of {len(fs)}",
                         q([f["det"] for f in fs], cell.trials),
                         f"{sum(f['sto'] is not None for f in fs)} of {len(fs)}",
                         q([f["sto"] for f in fs], cell.trials),
                         f"{q([r.states for r in runs])} of {runs[0].states_total:,}",
                         med_range([f["regret"] for f in fs]),
                         med_range([f["eps"][0] for f in fs]), med_range([f["eps"][1] for f in fs]),
                         f"{sum(f['solved'] != f['within'] for f in fs)} of {len(fs)}"])
        regret_panels.append((ctx.gmap(name), rb, cell.trials))
    header = ["map", "init", "joint optimum: sum (solo paths)", "V*(start)", "team optimum's Nash ε (robots 0 and 1)",
              "deterministic: converged",
              "trials to converge: median [quartiles]", "stochastic: converged",
              "trials to converge: median [quartiles]", "states explored: median [quartiles]",
              "final regret: median [range]", "final Nash ε robot 0", "final Nash ε robot 1",
              "final verdicts disagree"]
    lines += [table(header, rows), ""]
    fg.plot_regret(regret_panels, tol, ctx.figdir / "coordination_regret.png")
    lines += [fig("coordination_regret.png", "regret of the greedy policy over the trials on the four maps"), "",
              f"The regret of the greedy policy at every evaluation, median over the seeds with the range from "
              f"the lowest to the highest, per initialisation; the dashed line is the tolerance {tol:g} (the "
              "regret axis is logarithmic above a linear stretch near 0).", ""]
    for name, cell in cells.items():
        label = f"{name} ({KIND.get(name, 'a map')})"
        lines += [_map_words(label, facts_by_map[name], tol), ""]
    # the team optimum against the equilibrium: what the robots' own objectives pull them to
    not_eq = sum(max(e) > tol for e in team_eps)
    lines += [("The team optimum itself is " + (
        "an equilibrium within the tolerance on every map." if not not_eq else
        f"not an equilibrium on {words(not_eq)} of the {words(len(team_eps))} maps (the table's team optimum's "
        "Nash ε, from `apq_joint --stochastic`): against the other's part of the optimal policy, one robot would "
        "gain more than the tolerance by deviating alone, so robots that each maximise their own return are "
        "pulled away from V*.")), ""]
    eps = [max(f["eps"]) for fs in facts_by_map.values() for ffs in fs.values() for f in ffs
           if f["within"] and all(math.isfinite(e) for e in f["eps"])]
    if eps:
        lines += [f"Among the final policies within the tolerance, the larger of the two robots' Nash epsilons "
                  f"has median {_g(med(eps))} (largest {_g(max(eps))}): "
                  + ("the learned policies are near-equilibria as well as near the team optimum."
                     if max(eps) <= tol else
                     "in some of them a robot could gain more than the tolerance by deviating alone.")
                  , ""]
    lines += ["What the learned policies do: each map with the greedy joint trajectory (every move succeeding) "
              "of the lowest seed's final policy, per initialisation.", ""]
    for name, cell in cells.items():
        greedy = {init: min(runs, key=lambda r: r.seed).greedy for init, runs in ctx.runs(cell).items()}
        fg.plot_map(ctx.gmap(name), greedy, ctx.figdir / f"map_{name}.png", f" ({cell.trials:,} trials)")
        lines += [fig(f"map_{name}.png", f"map {name} with the greedy joint trajectories"), ""]
    ctx.data["coordination"] = {name: {init: fs for init, fs in facts.items()} for name, facts in facts_by_map.items()}
    return lines
