"""## 5. Scale: how exploration and learning grow with the grid. Open N x N
grids around the 5x5 start/goal block, one trial budget for every size."""
from __future__ import annotations

from .. import analysis as an
from .. import figures as fg
from .. import reference as ref
from .context import Context
from .fmt import few, fig, med, pct, q, reached, seq, table

# "does not grow" / "levels off": the medians stay within this share of each other
LEVEL = 0.25


def _same_runs(a: list, b: list) -> bool:
    """Two cells' runs are the same trial for trial (seed by seed: states, convergence, steps, trial lengths)."""
    key = lambda runs: sorted((r.seed, r.states, r.converged, r.summary["steps_total"],  # noqa: E731
                               r.summary["final_mean_trial_length"]) for r in runs)
    return key(a) == key(b)


def render(ctx: Context) -> list[str]:
    sides = sorted(ctx.plan.scale)
    sr = {s: ctx.runs(ctx.plan.scale[s]) for s in sides}
    trials = ctx.plan.scale[sides[0]].trials
    m23 = ref.GRIDS[1]
    side = lambda map_name: int(map_name.split("x")[0])  # noqa: E731
    paper = {"states": {(side(m), init): o.states for (m, init), o in ref.OUTCOMES.items()},
             "converged": {(side(m), init): o.converged or ("within" if o.found else None)
                           for (m, init), o in ref.OUTCOMES.items()},
             "trials": ref.GRID_TRIALS[m23]}
    fg.plot_scale(sr, trials, paper, ctx.figdir / "scale.png")
    rows = []
    for s in sides:
        inf, un = sr[s]["informed"], sr[s]["uninformed"]
        total = inf[0].states_total
        rows.append([f"{s}x{s}", f"{total:,}",
                     f"{q([r.states for r in inf])} ({pct(med([r.states for r in inf]) / total, 3)})",
                     f"{q([r.converged for r in inf], trials)}",
                     q([an.steps_until(r, r.converged) for r in inf]),
                     f"{q([r.states for r in un])} ({pct(med([r.states for r in un]) / total, 1)})",
                     f"{q([r.converged for r in un], trials)} ({reached([r.converged for r in un])})",
                     q([r.first_solved for r in un], trials),
                     q([an.steps_until(r, r.converged) for r in un])])
    inf_states = [med([r.states for r in sr[s]["informed"]]) for s in sides]
    un_steps = [med([an.steps_until(r, r.converged) for r in sr[s]["uninformed"]]) for s in sides]
    inf_steps = [med([an.steps_until(r, r.converged) for r in sr[s]["informed"]]) for s in sides]
    un_conv = [med([r.converged for r in sr[s]["uninformed"]]) for s in sides]
    inf_conv = [med([r.converged for r in sr[s]["informed"]]) for s in sides]
    n = ctx.plan.scale[sides[0]].n_seeds
    # the start/goal block, from the smallest grid
    gm = ctx.gmap(ctx.plan.scale[sides[0]].map)
    xs = [p[0] for p in [*gm.start, *gm.goal]]
    ys = [p[1] for p in [*gm.start, *gm.goal]]
    block = f"{max(xs) - min(xs) + 1}x{max(ys) - min(ys) + 1}"
    why = f" (the paper's {m23} run length)" if trials == ref.GRID_TRIALS[m23] else ""
    flat = max(inf_states) <= (1 + LEVEL) * min(inf_states)
    same_from = next((s for i, s in enumerate(sides[:-1])
                      if all(_same_runs(sr[s]["informed"], sr[t]["informed"]) for t in sides[i + 1:])), None)
    same = f", so beyond {same_from}x{same_from} the runs are the same trial for trial" if same_from else ""
    every = all(med([r.states for r in sr[s]["uninformed"]]) == sr[s]["uninformed"][0].states_total for s in sides)
    last = sides[-1]
    wider = un_steps[-1] / inf_steps[-1] > un_conv[-1] / inf_conv[-1]
    level = an.levels_off_from(sides, un_conv, LEVEL)
    if level is not None:
        settled = [v for s, v in zip(sides, un_conv) if s >= level]
        levels = (f"The uninformed convergence *trial* levels off from {level}x{level} on: the decaying ε and α end "
                  f"exploration after {few(float(an.spread(settled).median))} trials whatever the grid, so the trial "
                  "count is set by the schedules while the steps per trial grow with the grid.")
    else:
        levels = "The uninformed convergence *trial* grows with the grid too."
    lines = [
        "## 5. Scale: how exploration and learning grow with the grid", "",
        f"Open N x N grids with the same central {block} start/goal block "
        f"(`maps/{{{','.join(str(s) for s in sides)}}}x…map`; "
        f"{' and '.join(ref.GRIDS)} are the paper's), {n} seeds each, {trials:,} trials{why} for "
        "every size.", "",
        fig("scale.png", "states explored, trials and learning steps until convergence against the grid side"), "",
        table(["grid", "joint states", "informed: states explored (share)", "informed: converged",
               "informed: learning steps until converged", "uninformed: states explored (share)",
               "uninformed: converged (seeds)", "uninformed: first solved",
               "uninformed: learning steps until converged"],
              rows), "",
        "The paper's central claim, measured: the informed robots' exploration "
        + ("does not grow" if flat else "grows") + " with the grid "
        f"(median {', '.join(f'{v:,.0f}' for v in inf_states)} states for N = {', '.join(map(str, sides))}: "
        f"they never leave the neighbourhood of their paths{same}), while the uninformed robots "
        + (f"visit every joint state, up to {sr[last]['uninformed'][0].states_total:,}" if every else
           f"visit up to {med([r.states for r in sr[last]['uninformed']]):,.0f} of "
           f"{sr[last]['uninformed'][0].states_total:,}")
        + f" on {last}x{last}, before they settle. "
        "Measured in work rather than trials the gap is "
        + ("wider still" if wider else "no wider") + ": the uninformed robots need "
        f"{seq(un_steps)} joint steps of learning until convergence, the "
        f"informed {seq(inf_steps)}. {levels}", "",
    ]
    return lines
