"""The three figures of a run folder, informed and uninformed side by side.

fig_trial_length.png is the paper's Fig. 3(a); the other two show what the
paper reports in the text: states explored, and when the greedy policy first
solves the game. Each function takes a list of `PlotRun`s so any mix of logs
(one init, both, several seeds) can be drawn."""
from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; no display needed (and none on a CI box)
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import FuncFormatter  # noqa: E402

INIT_COLORS = {"informed": "tab:blue", "uninformed": "tab:orange"}
SMOOTHING_POINTS = 50  # the moving window is 1/50 of the run, so long and short runs look alike


@dataclass
class PlotRun:
    label: str
    init: str | None
    trials: list          # apq.trial_t records, by trial
    evals: list           # apq.eval_t records, by after_trial
    converged_trial: int | None
    states_total: int | None
    stochastic_tolerance: float | None = None  # summary.json's stochastic.tolerance (--stochastic runs)


def _colors(runs: list[PlotRun]) -> list[str]:
    """Informed and uninformed keep their colours across figures; a second
    run of the same init (another seed) takes a colour of its own."""
    spare = itertools.cycle([c for c in plt.rcParams["axes.prop_cycle"].by_key()["color"]
                             if c not in INIT_COLORS.values()])
    colors = []
    for run in runs:
        color = INIT_COLORS.get(run.init or "")
        colors.append(next(spare) if color is None or color in colors else color)
    return colors


def moving_mean(values: np.ndarray, window: int) -> np.ndarray:
    """Mean of each `window` consecutive values (len(values) - window + 1 of them)."""
    csum = np.cumsum(np.insert(values.astype(float), 0, 0.0))
    return (csum[window:] - csum[:-window]) / window


def _save(fig, ax, path: Path, empty: bool) -> None:
    if empty:
        ax.text(0.5, 0.5, "no records in the log", transform=ax.transAxes, ha="center", va="center")
    ax.grid(True, alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="best", fontsize="small")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_trial_length(runs: list[PlotRun], path: Path) -> None:
    fig, ax = plt.subplots(figsize=(8, 5))
    for run, color in zip(runs, _colors(runs)):
        if not run.trials:
            continue
        x = np.array([t.trial for t in run.trials])
        y = np.array([t.steps for t in run.trials])
        window = max(1, len(y) // SMOOTHING_POINTS)
        ax.plot(x[window - 1:], moving_mean(y, window), color=color, label=f"{run.label} (window {window} trials)")
        _mark_convergence(ax, run, color)
    ax.set_yscale("log")
    plain = FuncFormatter(lambda value, _pos: f"{value:g}")  # 6, 20, 40 rather than 6x10^0
    ax.yaxis.set_major_formatter(plain)
    ax.yaxis.set_minor_formatter(plain)
    ax.set_xlabel("learning trials")
    ax.set_ylabel("trial length (steps per trial, moving mean)")
    ax.set_title("Mean length of a learning trial (cf. paper Fig. 3a)")
    _save(fig, ax, path, empty=not any(r.trials for r in runs))


def _mark_convergence(ax, run: PlotRun, color: str) -> None:
    if run.converged_trial is None:
        ax.plot([], [], linestyle="none", label=f"{run.label}: convergence not reached")
    else:
        ax.axvline(run.converged_trial, color=color, linestyle=":", linewidth=1.5,
                   label=f"{run.label}: converged at trial {run.converged_trial}")


def plot_states_explored(runs: list[PlotRun], path: Path) -> None:
    fig, ax = plt.subplots(figsize=(8, 5))
    for run, color in zip(runs, _colors(runs)):
        if run.trials:
            ax.plot([t.trial for t in run.trials], [t.states_explored for t in run.trials], color=color,
                    label=run.label)
    for total in sorted({r.states_total for r in runs if r.states_total}):
        ax.axhline(total, color="black", linestyle="--", linewidth=1, label=f"all joint states ({total})")
    ax.set_ylim(bottom=0)
    ax.set_xlabel("learning trials")
    ax.set_ylabel("joint states visited (count)")
    ax.set_title("Joint states explored during learning")
    _save(fig, ax, path, empty=not any(r.trials for r in runs))


def plot_evaluations(runs: list[PlotRun], path: Path) -> None:
    """Top: solved (jointly optimal) or not. Bottom: the sum of the two arrival
    steps of each evaluation against the map's joint optimum (the line); an
    evaluation in which a robot did not arrive within the cap is an x at the top.
    With the stochastic verdict (apq_sim --stochastic: EVAL records with a
    stochastic_method), a third panel: each evaluation's regret V*(start) -
    V(start) in the real game, against the tolerance."""
    stochastic = any(getattr(e, "stochastic_method", 0) for r in runs for e in r.evals)
    if stochastic:
        fig, (ax, bx, cx) = plt.subplots(3, 1, figsize=(8, 8.5), sharex=True,
                                         gridspec_kw={"height_ratios": [1, 1.4, 1.4]})
    else:
        fig, (ax, bx) = plt.subplots(2, 1, figsize=(8, 6), sharex=True, gridspec_kw={"height_ratios": [1, 1.4]})
    # A small vertical offset per run keeps coinciding markers of two runs visible.
    offsets = np.linspace(-0.08, 0.08, len(runs)) if len(runs) > 1 else [0.0]
    optima, solo, caps = set(), set(), [0]
    for run in runs:
        for e in run.evals:
            if e.optimal_sum >= 0:
                optima.add(e.optimal_sum)
            solo.add(sum(e.shortest[:e.num_robots]))
            caps.append(e.cap)
    unfinished = 2 * max(caps) if runs and max(caps) > 0 else 1
    for run, color, offset in zip(runs, _colors(runs), offsets):
        if not run.evals:
            continue
        x = [e.after_trial for e in run.evals]
        y = np.array([1.0 if e.solved else 0.0 for e in run.evals]) + offset
        ax.step(x, y, where="post", color=color, alpha=0.5, linewidth=1)
        ax.plot(x, y, "o", color=color, markersize=3, label=run.label)
        sums = [(e.after_trial, e.arrival_sum) for e in run.evals if e.arrival_sum >= 0]
        missed = [e.after_trial for e in run.evals if e.arrival_sum < 0]
        if sums:
            every = "both" if run.evals[0].num_robots == 2 else "all"
            bx.plot(*zip(*sums), "o", color=color, markersize=3, alpha=0.8, label=f"{run.label}: {every} arrived")
        if missed:
            bx.plot(missed, [unfinished] * len(missed), "x", color=color, markersize=4,
                    label=f"{run.label}: a robot did not arrive within the cap")
    for k, opt in enumerate(sorted(optima)):
        bx.axhline(opt, color="black", linestyle="--", linewidth=1.2,
                   label=f"joint optimum: sum {opt} (solved = both arrive, no collision, this sum)" if k == 0 else None)
    for k, total in enumerate(sorted(solo - optima)):
        bx.axhline(total, color="0.5", linestyle=":", linewidth=1,
                   label="sum of the solo shortest paths: no joint plan reaches it" if k == 0 else None)
    if stochastic:
        _plot_regret(cx, runs)
        bx.set_xlabel("")
    ax.set_yticks([0, 1], ["not solved", "solved"])
    ax.set_ylim(-0.4, 1.4)
    ax.set_ylabel("outcome")
    ax.set_title("Greedy evaluations: jointly optimal or not")
    (cx if stochastic else bx).set_xlabel("learning trials before the evaluation")
    bx.set_ylabel("sum of the arrival steps")
    bx.set_ylim(bottom=0)
    bx.grid(True, alpha=0.3)
    if bx.get_legend_handles_labels()[0]:
        bx.legend(loc="best", fontsize="x-small")
    _save(fig, ax, path, empty=not any(r.evals for r in runs))


def _plot_regret(cx, runs: list[PlotRun]) -> None:
    """Each evaluation's regret in the stochastic game (Monte Carlo ones with
    their 95% interval), and each run's tolerance."""
    for run, color in zip(runs, _colors(runs)):
        judged = [e for e in run.evals if getattr(e, "stochastic_method", 0)]
        if not judged:
            continue
        x = [e.after_trial for e in judged]
        y = [e.regret for e in judged]
        cx.plot(x, y, "o-", color=color, markersize=3, linewidth=0.8, alpha=0.8, label=f"{run.label}: regret")
        sampled = [e for e in judged if e.stochastic_method == 2]
        if sampled:
            cx.errorbar([e.after_trial for e in sampled], [e.regret for e in sampled],
                        yerr=[e.ci95_sum for e in sampled], fmt="none", color=color, alpha=0.5,
                        label=f"{run.label}: Monte Carlo, 95% interval")
    for k, tol in enumerate(sorted({r.stochastic_tolerance for r in runs if r.stochastic_tolerance is not None})):
        cx.axhline(tol, color="black", linestyle="--", linewidth=1.2,
                   label=f"tolerance {tol:g} (within it: optimal under the stochastic verdict)" if k == 0 else None)
    cx.set_yscale("symlog", linthresh=1e-3)
    # V* bounds every policy's value: only sampling (or the solve's 1e-9) puts a regret below 0
    lows = [e.regret - e.ci95_sum for r in runs for e in r.evals if getattr(e, "stochastic_method", 0)]
    cx.set_ylim(bottom=min([0.0, *lows]))
    cx.set_ylabel("regret V*(start) - V(start)")
    cx.set_title("The stochastic verdict: the greedy policy in the real game (moves fail, collisions cost)",
                 fontsize="small")
    cx.grid(True, alpha=0.3)
    if cx.get_legend_handles_labels()[0]:
        cx.legend(loc="best", fontsize="x-small")


FIGURES = {"fig_trial_length.png": plot_trial_length, "fig_states_explored.png": plot_states_explored,
           "fig_evaluations.png": plot_evaluations}


def plot_all(runs: list[PlotRun], out_dir: Path) -> list[Path]:
    paths = []
    for name, plot in FIGURES.items():
        plot(runs, out_dir / name)
        paths.append(out_dir / name)
    return paths
