"""## 5. Scale: how exploration and learning grow with the grid. Open N x N
grids around the 5x5 start/goal block, one trial budget for every size;
memory per robot, dense and sparse Q store, up to 63x63 (issue 10)."""
from __future__ import annotations

from .. import analysis as an
from .. import experiments as ex
from .. import figures as fg
from .. import reference as ref
from .context import Context
from .fmt import few, fig, med, pct, q, reached, seq, table, words

# "does not grow" / "levels off": the medians stay within this share of each other
LEVEL = 0.25


def _same_runs(a: list, b: list) -> bool:
    """Two cells' runs are the same trial for trial (seed by seed: states, convergence, steps, trial lengths)."""
    key = lambda runs: sorted((r.seed, r.states, r.converged, r.summary["steps_total"],  # noqa: E731
                               r.summary["final_mean_trial_length"]) for r in runs)
    return key(a) == key(b)


# ---- the Q stores: a robot's learning state (summary.json "store", one account per robot) ----------------------

def _stores(run) -> list[dict]:
    return [s for s in run.summary.get("store") or [] if s]


def ram(run) -> int:
    """Bytes of a robot's learning state (both robots of a run are built alike)."""
    return max(s["agent_bytes"] for s in _stores(run))


def used(run) -> int:
    return max(s["used"] for s in _stores(run))


def capacity(run) -> int:
    return max(s["capacity"] for s in _stores(run))


def skipped(run) -> int:
    return sum(s["skipped_updates"] for s in _stores(run))


def not_fitted(run) -> float:
    """The share of the joint states a robot learned in (visited) that it could not store."""
    st = _stores(run)
    return sum(1 - s["used"] / run.states for s in st) / len(st)


def skipped_share(run) -> float:
    """Skipped updates per learning step and robot (each learning step is an update or a skip)."""
    st = _stores(run)
    steps = float(run.bins[-1, ex.BIN_COLUMNS.index("learning_steps")])  # cumulative: the run's learning steps
    return skipped(run) / (len(st) * steps)


def _same(dense: list, sparse: list) -> bool:
    """The sparse runs are the dense ones of the same seeds: trial for trial and the same Q functions."""
    seeds = {r.seed for r in sparse}
    dense = [r for r in dense if r.seed in seeds]
    return len(dense) == len(sparse) and _same_runs(dense, sparse) and \
        sorted((r.seed, r.summary["q_checksums"]) for r in dense) == \
        sorted((r.seed, r.summary["q_checksums"]) for r in sparse)


def _grids(sides) -> str:
    if len(sides) > 2 and sides == sorted(sides):
        return f"every grid from {sides[0]}x{sides[0]} to {sides[-1]}x{sides[-1]}"
    names = [f"{s}x{s}" for s in sides]
    return " and ".join([", ".join(names[:-1]), names[-1]] if len(names) > 1 else names)


def memory(ctx: Context, sr: dict, trials: int) -> tuple[list[str], dict, dict]:
    """The memory table and paragraph, and the figure's sparse runs and memory panel."""
    plan = ctx.plan
    sp = {s: ctx.runs(c)["informed"] for s, c in sorted(plan.scale_sparse.items())}
    ov = {s: ctx.runs(c)["uninformed"] for s, c in sorted(plan.scale_overflow.items())}
    if not sp:
        return [], {}, {}
    sides = sorted({*sr, *sp, *ov})
    dense_ram = {s: [ram(r) for init in sr[s] for r in sr[s][init]] for s in sr}
    need = {s: ctx.gmap(plan.scale_sparse[s].map).dense_agent_bytes() for s in sp if s not in sr}
    rows = []
    for s in sides:
        total = next(iter([*sp.get(s, []), *ov.get(s, []), *sr.get(s, {}).get("informed", [])])).states_total
        d = f"{max(dense_ram[s]):,}" if s in dense_ram else (f"{need[s]:,} (not built)" if s in need else "–")
        row = [f"{s}x{s}", f"{total:,}", d]
        if s in sp:
            i = sp[s]
            row += [f"{max(ram(r) for r in i):,}", q([r.states for r in i]), f"{q([used(r) for r in i])} of "
                    f"{max(capacity(r) for r in i):,}", f"{max(skipped(r) for r in i):,}",
                    q([r.converged for r in i], plan.scale_sparse[s].trials),
                    ("yes" if _same(sr[s]["informed"], i) else "no") if s in sr else "–"]
        else:
            row += ["–"] * 6
        if s in ov:
            u = ov[s]
            row += [f"{plan.scale_overflow[s].trials:,}", q([r.states for r in u]),
                    f"{q([used(r) for r in u])} of {max(capacity(r) for r in u):,}",
                    pct(med([not_fitted(r) for r in u]), 2), pct(med([skipped_share(r) for r in u]), 1)]
        else:
            row += ["–"] * 5
        rows.append(row)
    big = max(sp)
    inf, cell = sp[big], plan.scale_sparse[big]
    total = inf[0].states_total
    same = [s for s in sp if s in sr and _same(sr[s]["informed"], sp[s])]
    differ = [s for s in sp if s in sr and s not in same]
    dmax = max(dense_ram)
    ram_sp = sorted({ram(r) for s in sp for r in sp[s]})
    lines = [
        "**Memory.** A dense robot keeps a row of Q values and a history for every joint state: "
        f"{max(dense_ram[dmax]):,} bytes of learning state per robot on {dmax}x{dmax}"
        + (f", and {need[big]:,} bytes on {big}x{big}, over the host's RAM budget, so no dense robot is built "
           "for it (`HOST_RAM_BUDGET`)" if big in need else "") + ". "
        "With the sparse Q store (`QSTORE=sparse`, firmware/README.md) a robot keeps only the joint states it "
        f"learns in, in a fixed table of {words(max(capacity(r) for r in inf))} slots: "
        + (f"{ram_sp[0]:,} bytes on every grid" if len(ram_sp) == 1 else
           f"{ram_sp[0]:,} to {ram_sp[-1]:,} bytes") + ". "
        f"The informed robots learn the {big}x{big} grid with it ({cell.n_seeds} seeds, {cell.trials:,} trials): "
        f"they explore {q([r.states for r in inf])} of its {total:,} joint states, store {q([used(r) for r in inf])} "
        f"and converge after {q([r.converged for r in inf], cell.trials)} trials"
        + (", without a skipped update" if max(skipped(r) for r in inf) == 0 else
           f", skipping up to {max(skipped(r) for r in inf):,} updates") + ". "
        + (f"On {_grids(same)} their runs are the dense robots' runs trial for trial (the same states, "
           "convergence, trial lengths and Q checksums)" + (f"; on {_grids(differ)} they differ" if differ else "")
           + ". " if same else (f"On {_grids(differ)} their runs differ from the dense robots'. " if differ else "")),
    ]
    for s, u in ov.items():
        c = plan.scale_overflow[s]
        conv = [r.converged for r in u]
        lines[-1] += (
            f"The uninformed robots cannot live in so few slots: on {s}x{s} ({c.n_seeds} seeds, {c.trials:,} "
            f"trials) they visit {q([r.states for r in u])} joint states, so "
            f"{pct(med([not_fitted(r) for r in u]), 2)} of the states they learned in did not fit and "
            f"{pct(med([skipped_share(r) for r in u]), 1)} of their updates were skipped; they act from their "
            "initial values (zeros) nearly everywhere, and "
            + ("no run converges." if all(v is None for v in conv) else
               f"{reached(conv)} runs converge ({q(conv, c.trials)} trials)."))
    lines[-1] += " The last columns of the table below and the fourth panel of the figure show it."
    head = ["grid", "joint states", "dense robot: bytes", "sparse robot: bytes", "informed (sparse): states explored",
            "informed: slots used", "informed: skipped updates", "informed: converged", "informed: same runs as dense",
            "uninformed (sparse): trials", "uninformed: states explored", "uninformed: slots used",
            "uninformed: learned-in states that did not fit", "uninformed: updates skipped"]
    lines += ["", table(head, rows), ""]
    fig_sparse = {"informed": sp, "uninformed": ov,
                  "uninformed_trials": max((c.trials for c in plan.scale_overflow.values()), default=0)}
    fig_memory = {"dense": dense_ram, "dense_needed": need, "sparse": {s: [ram(r) for r in sp[s]] for s in sp}}
    return lines, fig_sparse, fig_memory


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
    mem_lines, fig_sparse, fig_memory = memory(ctx, sr, trials)
    fg.plot_scale(sr, trials, paper, ctx.figdir / "scale.png", sparse=fig_sparse, memory=fig_memory)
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
        fig("scale.png", "states explored, trials and learning steps until convergence, and memory per robot, "
            "against the grid side"), "",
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
        *mem_lines,
    ]
    return lines
