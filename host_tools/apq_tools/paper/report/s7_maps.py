"""## Maps and the learned greedy joint trajectories: every map of the
report with the greedy joint trajectory of its longest run's first seed."""
from __future__ import annotations

from .. import experiments as ex
from .. import figures as fg
from .. import gridmaps
from .context import Context
from .fmt import fig


def _greedy(rb: dict) -> dict:
    """Per init, the greedy json of the lowest seed."""
    return {init: min(runs, key=lambda r: r.seed).greedy for init, runs in rb.items()}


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
    return lines
