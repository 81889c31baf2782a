"""## 3. The paper's Fig. 3b: the initial learning rate α0. States explored
and trials to the equilibrium against α0, and whether the paper's minimum
near α0 = 0.6 (reference.ALPHA0_BEST) with a rise above it is there."""
from __future__ import annotations

from .. import analysis as an
from .. import experiments as ex
from .. import figures as fg
from .. import reference as ref
from .context import Context
from .fmt import few, fig, minus, q, reached, table, words

# "a rise above the minimum": some later median at least this many times the lowest
RISE = 1.5
# "near the paper's alpha0": within this distance of reference.ALPHA0_BEST
NEAR = 0.1

# A traced failure: not in the runs (it needs the Q values at two evaluations of one run), so it is
# recorded here. Robot 1's expected utilities at the start (step 0 of the greedy trajectory, actions
# N S W E) after the evaluation before the failure and after the failing one, from
#   build/maps/5x5/apq_batch --map maps/5x5.map --init uninformed --seeds 1 --alpha0 0.3 \
#       --trials T --jobs 1 --out DIR --no-trial-rows --greedy-json
# with T = failed_at - eval_every and T = failed_at (evaluations do not change learning, so these are
# the plan's runs). tests/python/test_paper_report.py reruns it. The report uses it only where the
# runs fail at the same trial.
TRACE = {"map": "5x5", "init": "uninformed", "seed": 1, "alpha0": 0.3, "robot": 1, "failed_at": 382_600,
         "path_move": "N", "stale_move": "S",
         "before": {"N": -0.16616821, "S": -0.16644287}, "after": {"N": -0.16647339}}


def _traced(ctx: Context, alphas) -> str:
    a = TRACE["alpha0"]
    cell = ctx.plan.alpha.get(a)
    if cell is None or cell.map != TRACE["map"]:
        return ""
    run = next((r for r in ctx.runs(cell).get(TRACE["init"], []) if r.seed == TRACE["seed"]), None)
    stretch = an.solved_stretch(run) if run else None
    if not stretch or stretch[1] is None:
        return ""
    start, fail = stretch
    eps = cell.param("epsilon0") * cell.param("epsilon_decay") / (cell.param("epsilon_decay") + fail)
    text = (f"In the case we traced (seed {run.seed}, α0 = {a:g}, {cell.map}: solved from about trial {start:,}, "
            f"failing again at trial {fail:,})")
    if fail != TRACE["failed_at"]:
        return text + "."
    b, f = TRACE["before"], TRACE["after"]
    pm, sm = TRACE["path_move"], TRACE["stale_move"]
    return (text + f" robot {TRACE['robot']}'s expected utility of {pm} at the start, the first move of its learned "
            f"path, had crept down to {minus(b[pm], 5)} while that of {sm}, a move away from its goal that it had "
            f"not tried for a long time, stood at {minus(b[sm], 5)}; {cell.param('eval_every')} trials later {pm} "
            f"was at {minus(f[pm], 5)} and the greedy robot went {sm}. The "
            "values on the learned path approach their (lower) true values slowly from above, and by the time "
            f"they pass the stale value of an untried action, exploration has died out (ε ≈ {eps:.4f} there), so "
            "nothing corrects that value first.")


def render(ctx: Context) -> list[str]:
    alphas = sorted(ctx.plan.alpha)
    ar = {a: ctx.runs(ctx.plan.alpha[a]) for a in alphas}
    fine = {a: ctx.runs(c) for a, c in ctx.plan.alpha_fine.items()}
    c0 = ctx.plan.alpha[alphas[0]]
    trials = c0.trials
    fine_trials = ctx.plan.alpha_fine[sorted(fine)[0]].trials if fine else 0
    fg.plot_alpha0(ar, trials, fine, fine_trials, ctx.figdir / "fig3b_alpha0.png", c0.map, c0.param("eval_every"))
    rows = []
    for a in alphas:
        inf, un = ar[a]["informed"], ar[a]["uninformed"]
        fi = fine.get(a, {}).get("informed")
        rows.append([f"{a:g}", q([r.states for r in inf]),
                     f"{q([r.converged for r in inf], trials)} ({reached([r.converged for r in inf])})",
                     q([r.converged for r in fi], ctx.plan.alpha_fine[a].trials) if fi else "–",
                     q([r.first_solved for r in fi], ctx.plan.alpha_fine[a].trials) if fi else "–",
                     f"{q([r.converged for r in un], trials)} ({reached([r.converged for r in un])})",
                     q([r.first_solved for r in un], trials)])
    med = lambda runs, attr: an.spread([getattr(r, attr) for r in runs]).median  # noqa: E731
    states_inf = [med(ar[a]["informed"], "states") for a in alphas]
    rising = an.steps_up(states_inf)
    grew = states_inf[-1] > states_inf[0] and 2 * rising >= len(alphas) - 1
    verdicts = []
    for init, attr, src, label in (("uninformed", "converged", ar, "converged"),
                                   ("uninformed", "first_solved", ar, "first solved"),
                                   ("informed", "converged", fine or ar, "converged (every trial evaluated)")):
        al = [a for a in alphas if a in src]
        vals = [med(src[a][init], attr) for a in al]
        at, best, grows = an.lowest(al, vals, RISE)
        verdicts.append((init, label, at, best, grows, vals, al))
    text = []
    for init, label, at, best, grows, vals, al in verdicts:
        where = ", ".join(f"{a:g}" for a in at)
        shape = ("and grows again above it" if grows else "with no rise above it")
        sq = ", ".join(f"{a:g}: {an.fmt_count(v, None)}" for a, v in zip(al, vals))
        text.append(f"- {init}, {label}: the median is lowest at α0 = {where} ({an.fmt_count(best)} trials) "
                    f"{shape} ({sq}).")
    best_a = ref.ALPHA0_BEST
    near = [v for v in verdicts if any(abs(a - best_a) <= NEAR + 1e-9 for a in v[2]) and v[4]]
    rises = []
    for init, label, at, best, grows, vals, al in verdicts:
        r = an.rise_above(al, vals, best_a)
        if r:
            rises.append((init, label, *r))
    un_all = all(med(ar[a]["uninformed"], "states") == ar[a]["uninformed"][0].states_total for a in alphas)
    total = ar[alphas[0]]["uninformed"][0].states_total
    conv_first = sum(1 for a in alphas if med(ar[a]["informed"], "converged") == c0.param("eval_every"))
    why_fine = ("the informed robots converge within the first evaluations" if 2 * conv_first > len(alphas)
                else "the informed robots' convergence falls between evaluations")
    lines = [
        "## 3. The paper's Fig. 3b: the initial learning rate α0", "",
        f"{c0.map}, α0 from {alphas[0]:g} to {alphas[-1]:g}, {c0.n_seeds} seeds each, {trials:,} trials; {why_fine}, "
        f"so the same runs' first {fine_trials:,} trials were also evaluated after every trial "
        "(evaluations do not change learning: those runs are the same runs)." if fine else "", "",
        fig("fig3b_alpha0.png", "states explored and trials to the equilibrium against alpha0"), "",
    ]
    grew_text = ("rises with α0" if grew else "does not rise steadily with α0")
    lines += [
        table(["α0", "informed: states explored", "informed: converged", "informed: converged, every trial evaluated",
               "informed: first solved, every trial evaluated", "uninformed: converged", "uninformed: first solved"],
              rows), "",
        f"States explored: the informed robots' count {grew_text} "
        f"({', '.join(f'{a:g}: {v:.0f}' for a, v in zip(alphas, states_inf))}; "
        f"{rising} of {len(alphas) - 1} steps up or level) — the paper's \"grew uniformly with the growth of α0\" "
        + ("is reproduced (a larger step drives a tried action's value below its untried neighbours' heuristic "
           "sooner, so more of them get tried)." if grew else "is not reproduced.")
        + (f" The uninformed robots explore all {total:,} states at every α0." if un_all else
           " The uninformed robots explore "
           + ", ".join(f"{a:g}: {med(ar[a]['uninformed'], 'states'):,.0f}" for a in alphas) + " states."), "",
        "Trials to the equilibrium:", "",
        *text, "",
    ]
    window = f"{best_a - NEAR:g}–{best_a + NEAR:g}"
    if near:
        lines.append(f"**A minimum near α0 ≈ {best_a:g} with a rise above it is seen for: "
                     + "; ".join(f"{v[0]} ({v[1]})" for v in near) + ".**")
    else:
        lines.append(f"**The paper's minimum near α0 ≈ {best_a:g} is not reproduced: no measure has its lowest "
                     f"median at {window} with a rise above it.**")
    for init, label, lo, hi in rises:
        lines.append(f"Part of the paper's shape is there for the {init} robots ({label}): every median above "
                     f"α0 = {best_a:g} ({an.fmt_count(hi)} or more) exceeds every median up to {best_a:g} (at most "
                     f"{an.fmt_count(lo)}): the trials rise above {best_a:g}, but below it they are flat within "
                     f"the spread rather than falling to a minimum at {best_a:g}.")
    if not rises:
        lines.append(f"No measure rises above α0 = {best_a:g} either.")
    lines += ["", _low_alpha(ctx, alphas, ar, fine), ""]
    ctx.data["alpha_verdicts"] = [{"init": v[0], "metric": v[1], "argmin": v[2], "min_median": v[3],
                                   "rises_above": v[4]} for v in verdicts]
    return lines


def _low_alpha(ctx: Context, alphas, ar, fine) -> str:
    """Why the low-alpha0 rows look as they do, and the informed robots' first and stable solutions."""
    med = lambda runs, attr: an.spread([getattr(r, attr) for r in runs]).median  # noqa: E731
    trials = ctx.plan.alpha[alphas[0]].trials
    late = [a for a in alphas if med(ar[a]["uninformed"], "converged") > (1 - ex.FINAL_SHARE) * trials]
    parts = []
    if late:
        low = (f"α0 ≤ {max(late):g}" if late == alphas[:len(late)]
               else "α0 = " + ", ".join(f"{a:g}" for a in late))
        parts.append(
            f"Why the low α0 rows look as they do: with {low} the uninformed greedy policy is solved for long "
            "stretches but breaks again late in the run, so the converged trial lands near the end (or never).")
        traced = _traced(ctx, alphas)
        if traced:
            parts.append(traced)
        parts.append(
            "With a larger α0 the path values settle while exploration is "
            "still alive. A constant exploration rate, as the paper probably had, would not let values go "
            "stale; so the shape of our uninformed curve is a property of the schedules, which the paper leaves "
            "open.")
    if fine:
        fa = sorted(fine)
        first = [med(fine[a]["informed"], "first_solved") for a in fa]
        stable = [med(fine[a]["informed"], "converged") for a in fa]
        if min(first) == max(first):
            after = f"after {words(first[0])} learning trial{'s' if first[0] != 1 else ''} (median"
            after += ("; the two heuristic paths collide at first, and one trial separates them)" if first[0] == 1
                      else ")")
        else:
            after = f"after {an.fmt_count(min(first))} to {an.fmt_count(max(first))} learning trials (median)"
        span = few(min(stable)) if few(min(stable)) == few(max(stable)) else f"{few(min(stable))} to {few(max(stable))}"
        order = ", later the larger α0" if an.trend_up(fa, stable) else ", with no clear order in α0"
        parts.append(f"The informed robots' greedy policy is an equilibrium {after}, but it stays stable only "
                     f"after {span} trials{order} (column \"every trial evaluated\").")
    return " ".join(parts)
