"""## 1. 5x5 and 23x23: informed against uninformed. The paper's two grids
side by side with its numbers, and which unstated parameters (measured in
the sensitivity runs of section 6) explain the differences."""
from __future__ import annotations

import math

from .. import analysis as an
from .. import figures as fg
from .. import reference as ref
from .context import Context
from .fmt import few, fig, med, orders, pct, q, reached, table

# a variant "changes little" when it moves the median by less than this share of the defaults' median
LITTLE = 0.1
# trial lengths from this many steps on are "long" (the figure's uninformed 23x23 phase)
LONG_TRIAL = 100


def states(runs) -> list[int]:
    return [r.states for r in runs]


def conv(runs) -> list:
    return [r.converged for r in runs]


def first_solved(runs) -> list:
    return [r.first_solved for r in runs]


def at_first_evaluation(cell, values) -> bool:
    """The median is the first evaluation of the cell."""
    return med(values) == cell.param("eval_every")


def render(ctx: Context) -> list[str]:
    m5, m23 = ref.GRIDS
    rows = []
    for map_name, cell in ctx.plan.compare.items():
        rb = ctx.runs(cell)
        for init in fg.INITS:
            runs = rb.get(init, [])
            if not runs:
                continue
            total = runs[0].states_total
            pap = ref.outcome(map_name, init)
            share = an.spread([r.states / total for r in runs])
            rows.append([f"{map_name} ({total:,} joint states)", init, pap.states_text if pap else "–",
                         q(states(runs)), f"{pct(share.median, 2)}",
                         pap.conv_text if pap else "–",
                         f"{q(conv(runs), cell.trials)} ({reached(conv(runs))})",
                         q(first_solved(runs), cell.trials),
                         f"{an.spread([r.summary['final_mean_trial_length'] for r in runs]).median:.2f}"])
    c5, c23 = ctx.plan.compare[m5], ctx.plan.compare[m23]
    r5, r23 = ctx.runs(c5), ctx.runs(c23)
    # figures
    panels = []
    for map_name, cell, rb in ((m5, c5, r5), (m23, c23, r23)):
        total = rb["informed"][0].states_total
        pap = {init: (ref.converged_at(map_name, init), ref.states_share(map_name, init, total),
                      ref.outcome(map_name, init).states_text)
               for init in fg.INITS if ref.outcome(map_name, init)}
        panels.append((map_name, rb, cell.trials, pap))
    fg.plot_states_explored(panels, ctx.figdir / "states_explored.png")
    p23 = {init: ref.outcome(m23, init) for init in fg.INITS}
    found = lambda o: "converged" if o.found else "found no equilibrium"  # noqa: E731
    fg.plot_trial_length(r23, m23, c23.trials,
                         {"note": f"paper, {p23['informed'].trials:,} trials: informed {found(p23['informed'])},\n"
                                  f"uninformed {found(p23['uninformed'])}"},
                         ctx.figdir / "trial_length_23x23.png", shortest=ctx.shortest(m23))
    u5, i5, u23, i23 = r5["uninformed"], r5["informed"], r23["uninformed"], r23["informed"]
    pu5, pi5, pu23, pi23 = (ref.outcome(m5, "uninformed"), ref.outcome(m5, "informed"), p23["uninformed"],
                            p23["informed"])
    conv23 = an.spread(conv(u23))
    why5 = " (the paper's uninformed convergence point)" if c5.trials == pu5.converged else ""
    why23 = " (the paper's run length there)" if c23.trials == pu23.trials else ""
    # what agrees
    every = all(med(states(u)) == u[0].states_total for u in (u5, u23))
    most = all(med(states(u)) > 0.5 * u[0].states_total for u in (u5, u23))
    visit = ("visit every joint state" if every else "visit most joint states" if most
             else "do not visit every joint state")
    small = all(med(states(i)) < 0.5 * i[0].states_total for i in (i5, i23))
    part = "a small part of them" if small else "a large part of them too"
    curve = an.bin_curve(u23, "mean_steps")
    long_ = curve.median >= LONG_TRIAL
    if long_.any():
        longer = (f"on {m23} the uninformed learning is far longer (trial lengths in the "
                  f"{orders(float(med(curve.median[long_])))} of steps for "
                  f"{orders(float(curve.x[long_][-1]))} of trials, figure above)")
    else:
        longer = f"on {m23} the uninformed trials stay below {LONG_TRIAL} steps (figure above)"
    at_once = ("solved almost at once" if at_first_evaluation(c23, first_solved(i23))
               else f"solved after {q(first_solved(i23), c23.trials)} trials")
    first5 = "converge at the first evaluations" if at_first_evaluation(c5, conv(i5)) else "converge after"
    lines = [
        f"## 1. {m5} and {m23}: informed against uninformed", "",
        f"{c5.n_seeds} seeds on {m5} for {c5.trials:,} trials{why5} and "
        f"{c23.n_seeds} seeds on {m23} for {c23.trials:,} trials{why23}; "
        "defaults otherwise. The paper's numbers are single runs with unstated parameters.", "",
        table(["grid", "init", "states explored: paper", "ours, median [quartiles]", "ours: share of joint states",
               "equilibrium: paper", "ours: converged (seeds reached)", "ours: first solved evaluation",
               "ours: final mean trial length (steps)"], rows), "",
        fig("states_explored.png", "joint states explored against trials, 5x5 and 23x23, informed and uninformed"),
        "",
        fig("trial_length_23x23.png", "mean trial length against trials on 23x23"), "",
        f"What agrees with the paper: uninformed robots {visit} "
        f"({q(states(u5))} of {u5[0].states_total:,} on {m5}, {q(states(u23))} of "
        f"{u23[0].states_total:,} on {m23}), informed ones {part}, and {longer} while the informed robots are "
        f"{at_once}. "
        "What does not: the informed robots here explore "
        f"{q(states(i5))} states on {m5} (paper: about {pi5.states:,}) and {q(states(i23))} on "
        f"{m23} (paper: about {pi23.states:,}), and {first5} ({q(conv(i5))} "
        f"trials on {m5}, paper {pi5.conv_text}). The uninformed robots converge after {q(conv(u5), c5.trials)} "
        f"trials on {m5} (paper {pu5.conv_text}) and, on {m23}, {conv23.reached} of {conv23.n} seeds converge within "
        f"{c23.trials:,} trials, after {q(conv(u23), c23.trials)} (paper: "
        f"{'converged' if pu23.found else 'no equilibrium'} within {pu23.trials:,}).", "",
        "Which parameters cause the differences, measured in section 6 (the sensitivity table):", "",
    ] + why_lines(ctx) + [""]
    return lines


def _exploration(cell, d5, const) -> str:
    """The first bullet: states explored under decaying (`cell`, runs `d5`) and constant exploration."""
    eps0, dec = cell.param("epsilon0"), cell.param("epsilon_decay")
    t = 100 * dec   # "after a hundred decay constants"
    line = ("- **The exploration schedule** decides how many states the informed robots see. With ε "
            f"decaying (ε_t = {eps0:g}·{dec}/({dec}+t), {eps0 * dec / (dec + t):.1g} after {t:,} trials) they explore "
            f"{q(states(d5['informed']))} states on {cell.map}")
    vals = []
    for k, (c, rb) in enumerate(const):
        v = q(states(rb["informed"]))
        line += (f"; with ε held at {c.param('epsilon0'):g}, {v}" if k == 0 else f"; at {c.param('epsilon0'):g}, {v}")
        vals.append(med(states(rb["informed"])))
    paper = ref.outcome(cell.map, "informed")
    quoted = f"the paper's \"{paper.states_text}\""
    if min(vals) <= paper.states <= max(vals):
        line += (f" — {quoted} lies between, so the paper most likely explored at a constant (or slowly "
                 "decaying) rate.")
    elif paper.states > max(vals):
        line += f" — {quoted} is more than even the constant rates give."
    elif paper.states > med(states(d5["informed"])):
        line += (f" — {quoted} lies between the decaying and the constant rates, so the paper most likely "
                 "explored at a slowly decaying rate.")
    else:
        line += f" — {quoted} is fewer than even the decaying rate gives."
    return line


def why_lines(ctx: Context) -> list[str]:
    m5, m23 = ref.GRIDS
    for _, c in ctx.plan.sensitivity:   # every variant, in the plan's order (results.json keeps it)
        ctx.runs(c)
    get = lambda c: ctx.runs(c) if c else None  # noqa: E731
    d5c, e5c, a5c = ctx.variant(m5), ctx.variant(m5, epsilon_decay=0), ctx.variant(m5, alpha_decay=0)
    held = lambda ch: set(ch) <= {"epsilon_decay", "epsilon0"} and ch.get("epsilon_decay") == 0  # noqa: E731
    const5 = sorted(ctx.variants(m5, held), key=lambda c: c.param("epsilon0"))   # epsilon held constant
    s1c = ctx.variant(m5, success=1.0)   # deterministic moves
    d23c, e23c = ctx.variant(m23), ctx.variant(m23, epsilon_decay=0)
    d5, e5, a5, s1, d23, e23 = map(get, (d5c, e5c, a5c, s1c, d23c, e23c))
    out = []
    if d5 and e5:
        out.append(_exploration(d5c, d5, [(c, ctx.runs(c)) for c in const5]))
        lo, hi = ref.converged_range()
        settled = [med(conv(rb[i])) for rb in (e5, a5) if rb for i in ("uninformed", "informed")]
        same_order = all(orders(v) == orders(lo) == orders(hi) for v in settled)
        sens_first = [(c, ctx.runs(c)["informed"]) for _, c in ctx.plan.sensitivity if "informed" in ctx.runs(c)]
        k_first = sum(1 for c, runs in sens_first if at_first_evaluation(c, first_solved(runs)))
        where = "in every variant" if k_first == len(sens_first) else f"in {k_first} of {len(sens_first)} variants"
        line = (
            "- **Constant exploration or a constant learning rate also set the trial counts.** With either, the "
            "greedy policy keeps flipping between evaluations (exploratory actions of the other robot keep "
            "entering the Adaptive Play histories, and a constant α keeps moving the Q values), so the last "
            f"unsolved evaluation comes late: converged after {q(conv(e5['uninformed']), e5c.trials)} "
            f"(uninformed) and {q(conv(e5['informed']), e5c.trials)} (informed) trials "
            f"with ε = {e5c.param('epsilon0'):g} "
            + (f"and {q(conv(a5['uninformed']), a5c.trials)} / "
               f"{q(conv(a5['informed']), a5c.trials)} with α = {a5c.param('alpha0'):g} constant " if a5 else "")
            + ("— the paper's order of magnitude" if same_order else "— not the paper's order of magnitude")
            + f" ({lo:,}–{hi:,}), where our decaying schedules give "
            f"{q(conv(d5['uninformed']), d5c.trials)} / {q(conv(d5['informed']), d5c.trials)}. "
            f"The first solved evaluation hardly moves (informed: at the first evaluation {where}).")
        if same_order:
            line += (" So the paper's convergence trials most likely measure when learning *settled* under persistent "
                     "exploration, not when the greedy policy first became an equilibrium.")
        out.append(line)
    if d23 and e23:
        p23 = ref.outcome(m23, "informed")
        left = e23c.trials - med(conv(e23["uninformed"]))
        until = (f"until the last {few(left).removeprefix('a ')} of the {e23c.trials:,} trials" if math.isfinite(left)
                 else f"to the end of the {e23c.trials:,} trials")
        run_length = ("at the paper's run length" if e23c.trials == ref.outcome(m23, "uninformed").trials
                      else f"after {e23c.trials:,} trials")
        need = ("more exploration, or a slower decay, than ours would be needed for the paper's count"
                if med(states(e23["informed"])) < p23.states else "as many as the paper's count or more")
        out.append(
            f"- **On {m23} the same schedule is the likely cause of the missing uninformed equilibrium**: with ε "
            f"held at {e23c.param('epsilon0'):g} the uninformed robots' evaluations keep failing {until} "
            f"(converged {q(conv(e23['uninformed']), e23c.trials)}, "
            f"{reached(conv(e23['uninformed']))} seeds at all), so {run_length} "
            "they have barely settled, if at all; with the decaying ε they settle at "
            f"{q(conv(d23['uninformed']), d23c.trials)}. The informed robots explore "
            f"{q(states(e23['informed']))} states with ε = {e23c.param('epsilon0'):g} (decaying ε: "
            f"{q(states(d23['informed']))}; paper: about {p23.states:,}): {need}.")
    if s1 and d5:
        base = med(states(d5["informed"]))
        fewer = med(states(s1["informed"])) < base
        others = [c for c in ctx.variants(m5, lambda ch: set(ch) <= {"gamma", "sample"} and ch)]
        little = all(abs(med(states(ctx.runs(c)["informed"])) - base) < LITTLE * base for c in others)
        out.append(
            "- **The success probability** sets how far the robots stray: with deterministic moves the informed "
            f"robots explore {q(states(s1['informed']))} states on {m5} ({d5c.success:g}: "
            f"{q(states(d5['informed']))}); "
            + ("failures are what pushes them off their paths." if fewer
               else "failures are not what pushes them off their paths.")
            + (" γ and the history sample l change little (section 6)." if little
               else " γ and the history sample l move it too (section 6)."))
    out.append(
        "- **The convergence criterion**: ours is a greedy evaluation with every move succeeding, every "
        f"{d5c.param('eval_every') if d5c else ctx.plan.cells()[0].param('eval_every')} trials; the paper does not "
        "say how it detected convergence.")
    return out
