"""## 2. The paper's Fig. 3a: mean trial length on 5x5, informed against
uninformed, with the paper's arrow (informed solved, uninformed not yet)."""
from __future__ import annotations

from .. import analysis as an
from .. import figures as fg
from .. import reference as ref
from .context import Context
from .fmt import fig, q

# "near the optimum": a first trial at most this many times the shortest trial
NEAR_OPTIMUM = 2


def render(ctx: Context) -> list[str]:
    m5 = ref.GRIDS[0]
    c5 = ctx.plan.compare[m5]
    r5 = ctx.runs(c5)
    shortest = ctx.shortest(m5)
    fg.plot_trial_length(r5, m5, c5.trials, {"converged": {i: ref.outcome(m5, i).converged for i in fg.INITS}},
                         ctx.figdir / "fig3a_trial_length_5x5.png", " (cf. paper Fig. 3a)", shortest=shortest)
    inf, uninf = r5["informed"], r5["uninformed"]
    t = an.spread([r.converged for r in inf]).median
    k = sum(1 for r in uninf if r.converged is not None and r.converged <= t)
    k_first = sum(1 for r in uninf if r.first_solved is not None and r.first_solved <= t)
    cap = c5.param("step_cap")
    start_u = float(an.bin_curve(uninf, "mean_steps").median[0])
    start_i = float(an.bin_curve(inf, "mean_steps").median[0])
    why = ("the zero-initialised Q table makes every unvisited action look best, so the robots sweep the grid")
    if start_u >= cap:
        start = f"The uninformed trials start at the {cap:,}-step cap ({why})"
    else:
        start = (f"The uninformed trials start long ({start_u:,.0f} steps, the median of the first trial; "
                 f"{why})")
    near = (f"start near the {shortest}-step optimum" if start_i <= NEAR_OPTIMUM * shortest
            else f"start at {start_i:,.0f} steps (the optimum is {shortest})")
    final = lambda runs: an.spread([r.summary["final_mean_trial_length"] for r in runs]).median  # noqa: E731
    return [
        f"## 2. The paper's Fig. 3a: mean trial length on {m5}", "",
        fig("fig3a_trial_length_5x5.png", "mean trial length against trials, informed and uninformed, 5x5"), "",
        f"Median over {c5.n_seeds} seeds with the quartiles shaded; below, the share of seeds converged. "
        f"The arrow: at trial {t:,.0f} (the informed robots' median convergence) the informed robots are "
        f"solved while {k} of {len(uninf)} uninformed seeds have converged ({k_first} have had a solved "
        f"evaluation at all). {start} and shorten as the "
        f"joint table fills; the informed ones {near}. The first solved uninformed "
        f"evaluation comes after {q([r.first_solved for r in uninf], c5.trials)} trials, stable convergence "
        f"after {q([r.converged for r in uninf], c5.trials)}. Both curves end at "
        f"{final(uninf):.2f} / {final(inf):.2f} steps (uninformed / "
        f"informed), the expected length of {shortest} moves at success {c5.success:g} plus the rare collision.", "",
    ]
