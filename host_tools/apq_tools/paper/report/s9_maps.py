"""## Maps and the learned greedy joint trajectories: every map of the
report with the greedy joint trajectory of its longest run's first seed,
and each map's joint optimum and equilibrium check (summary.json's
`optimal` and `nash`, from the batch runner)."""
from __future__ import annotations

from .. import experiments as ex
from .. import figures as fg
from .. import gridmaps
from .context import Context
from .fmt import fig, med, pct, table


def _greedy(rb: dict) -> dict:
    """Per init, the greedy json of the lowest seed."""
    return {init: min(runs, key=lambda r: r.seed).greedy for init, runs in rb.items()}


def _verdicts(ctx: Context, cells: list[tuple[str, ex.Cell]]) -> tuple[list[str], dict]:
    """The joint optimum of each map and, per init, how the final evaluations fared against it:
    jointly optimal, a Nash equilibrium, and the share of all evaluations that were equilibria.
    Returns the table's lines and what the prose needs."""
    rows, facts = [], {"compatible": True, "optimal_is_nash": True}
    for label, cell in cells:
        rb = ctx.runs(cell)
        o = next(iter(rb.values()))[0].summary["optimal"]
        facts["compatible"] &= o["sum"] == sum(o["shortest"])
        row = [label, f"{cell.trials:,}", f"{o['sum']} ({' + '.join(map(str, o['shortest']))})", str(o["makespan"]),
               str(o["eval_cap"])]
        for init in fg.INITS:
            runs = rb.get(init, [])
            if not runs:
                row += ["–"] * 3
                continue
            n = len(runs)
            optimal = [r for r in runs if r.summary["optimal"]["final_optimal"]]
            nash = [r for r in runs if r.summary["nash"]["final"]]
            facts["optimal_is_nash"] &= all(r.summary["nash"]["final"] for r in optimal)
            share = med([r.summary["nash"]["equilibria"] / r.summary["nash"]["checked"] for r in runs])
            row += [f"{len(optimal)} of {n}", f"{len(nash)} of {n}", pct(share)]
        rows.append(row)
    header = ["map", "trials", "joint optimum: sum (solo paths)", "makespan", "evaluation cap"]
    for init in fg.INITS:
        header += [f"{init}: final jointly optimal", f"{init}: final a Nash equilibrium",
                   f"{init}: evaluations that were equilibria (median)"]
    return [table(header, rows)], facts


def render(ctx: Context) -> list[str]:
    plan = ctx.plan
    names = []
    for cell in [*plan.scale.values(), *plan.compare.values(), *plan.scale_sparse.values()]:
        if cell.map not in names:
            names.append(cell.map)
    names.sort(key=lambda n: (gridmaps.load_map(ctx.repo, n).width, n))
    # a map only the sparse Q store runs (63x63): its informed cell, and the uninformed overflow cell's runs
    shown = [plan.compare.get(n) or next((c for c in plan.scale.values() if c.map == n), None)
             or next(c for c in plan.scale_sparse.values() if c.map == n) for n in names]
    mist = [plan.mistime[(m, ex.PAPER_MISTIME)] for m in (gridmaps.MISTIME_OPEN, gridmaps.MISTIME_WALL)]
    seeds = sorted({c.seeds[0] for c in shown + mist})
    seed = f"seed {seeds[0]}" if len(seeds) == 1 else "the lowest seed"
    lines = ["## Maps and the learned greedy joint trajectories", "",
             f"Each map with the greedy joint trajectory of the learned policies ({seed}, the longest run "
             "of that map above; every move succeeds, as in an evaluation). Starts are squares (A robot 0, "
             "B robot 1), goals circles (a, b).", ""]
    for name, cell in zip(names, shown):
        greedy, note = _greedy(ctx.runs(cell)), f" ({cell.trials:,} trials)"
        if cell.store != "dense":
            more = [c for c in plan.scale_overflow.values() if c.map == name]
            for c in more:
                greedy = {**_greedy(ctx.runs(c)), **greedy}
            note = f" with the sparse Q store ({', '.join(f'{c.inits} {c.trials:,}' for c in [cell, *more])} trials)"
        fg.plot_map(ctx.gmap(name), greedy, ctx.figdir / f"map_{name}.png", note)
        lines += [fig(f"map_{name}.png", f"map {name} with the greedy joint trajectories"), ""]
    for cell in mist:
        fg.plot_map(ctx.gmap(cell.map), _greedy(ctx.runs(cell)), ctx.figdir / f"map_{cell.map}.png",
                    f" with the mistiming penalty ({cell.trials:,} trials)")
        lines += [fig(f"map_{cell.map}.png", f"map {cell.map} with the greedy joint trajectories"), ""]
    verdict_cells = [(name, cell) for name, cell in zip(names, shown)]
    verdict_cells += [(f"{cell.map} (mistiming penalty)", cell) for cell in mist]
    rows, facts = _verdicts(ctx, verdict_cells)
    compat = ("On every map the joint optimum is the sum of the two solo shortest paths: the paths are compatible, "
              "so a jointly optimal evaluation is each robot on its shortest path, the paper's equilibrium."
              if facts["compatible"] else
              "On some maps the joint optimum exceeds the sum of the solo shortest paths: there a robot must yield "
              "or wait, and a solved evaluation is the best joint plan, not two solo paths.")
    nash = ("Every jointly optimal final evaluation is also a Nash equilibrium of the evaluation game."
            if facts["optimal_is_nash"] else
            "Not every jointly optimal final evaluation is a Nash equilibrium of the evaluation game: a robot "
            "could have arrived earlier against the other's fixed policy.")
    lines += ["**The joint optimum and the equilibrium check.** For each map, the joint optimum under the "
              "evaluation's dynamics (every move succeeds, the world's collisions, no stay action; "
              "`sim/sim_joint.h`), the step cap of an evaluation, and per initialisation the share of seeds "
              "whose final evaluation was jointly optimal (solved) and whose final greedy pair was a Nash "
              "equilibrium (neither robot could arrive earlier by deviating while the other keeps its policy; "
              "the batch runner checks it at every evaluation), with the median share of a run's evaluations "
              "that were equilibria (summary.json's `optimal` and `nash`).", "", *rows, "",
              f"{compat} {nash}", ""]
    ctx.data["verdicts"] = {label: {init: [{"seed": r.seed, "optimal": r.summary["optimal"], "nash": r.summary["nash"]}
                                           for r in runs] for init, runs in ctx.runs(cell).items()}
                            for label, cell in verdict_cells}
    return lines
