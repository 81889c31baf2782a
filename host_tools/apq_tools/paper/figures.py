"""The figures of docs/RESULTS.md. Each stands on its own: a title that
says what is compared, axes with units, the seeds and the spread in the
legend, and the paper's value drawn where the paper gives one."""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch, Rectangle  # noqa: E402
from matplotlib.ticker import FuncFormatter  # noqa: E402

from ..plots import INIT_COLORS  # the sim-run figures' colours: informed blue, uninformed orange  # noqa: E402
from . import analysis as an  # noqa: E402
from . import reference as ref  # noqa: E402
from .analysis import steps_until  # noqa: E402
from .experiments import BINS_PER_DECADE, Run  # noqa: E402
from .gridmaps import MOVES, GridMap  # noqa: E402

ROBOT_COLORS = ["tab:green", "tab:purple", "tab:orange", "tab:cyan"]  # robot 0, 1, 2, 3
PAPER_STYLE = dict(color="black", marker="*", markersize=13, linestyle="none", zorder=5)
INITS = ("informed", "uninformed")
DPI = 110
PLAIN = FuncFormatter(lambda v, _p: f"{v:,.0f}" if v >= 1 else f"{v:g}")


def _finish(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def _band(ax, curve: an.Curve, color: str, label: str):
    ax.plot(curve.x, curve.median, color=color, label=label, linewidth=1.8)
    ax.fill_between(curve.x, curve.q1, curve.q3, color=color, alpha=0.25, linewidth=0)


def _seeds(runs: list[Run]) -> str:
    seeds = sorted({r.seed for r in runs})
    return f"seeds {seeds[0]}–{seeds[-1]}" if len(seeds) > 1 else f"seed {seeds[0]}"


# ---- Fig. 3a: trial length against trials ---------------------------------------------------------------------

def plot_trial_length(runs_by_init: dict, map_name: str, trials: int, paper: dict, path: Path,
                      title_note: str = "", shortest: int | None = None) -> Path:
    """Top: median trial length per bin (IQR shaded). Bottom: share of seeds converged.
    paper: {"converged": {init: trial}} (drawn as lines), {"note": text} (written in the bottom panel).
    shortest: the map's shortest trial (steps), for the title."""
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(9, 7.5), sharex=True, gridspec_kw={"height_ratios": [3, 1.6]})
    n = len(next(iter(runs_by_init.values())))
    for init in INITS:
        runs = runs_by_init.get(init)
        if not runs:
            continue
        c = an.bin_curve(runs, "mean_steps")
        _band(ax, c, INIT_COLORS[init], f"{init}: median over {len(runs)} seeds, quartiles shaded")
        x = c.x
        bx.step(x, an.converged_fraction(runs, x), where="post", color=INIT_COLORS[init],
                label=f"{init}: converged (every later evaluation solved)")
        bx.step(x, an.converged_fraction(runs, x, "first_solved"), where="post", color=INIT_COLORS[init],
                linestyle=":", label=f"{init}: first solved evaluation")
    # the arrow of the paper's Fig. 3a: informed solved, uninformed not yet
    inf, uninf = runs_by_init.get("informed"), runs_by_init.get("uninformed")
    if inf and uninf:
        sp = an.spread([r.converged for r in inf])
        if not math.isinf(sp.median):
            t = sp.median
            k = sum(1 for r in uninf if r.converged is not None and r.converged <= t)
            c = an.bin_curve(inf, "mean_steps")
            y = float(np.interp(t, c.x, c.median))
            ax.annotate(f"informed converged (median trial {t:,.0f});\n"
                        f"uninformed: {k} of {len(uninf)} seeds converged by then",
                        xy=(t, y), xytext=(t * 3, y * 8 + 10), fontsize=9,
                        arrowprops=dict(arrowstyle="->", color="black"))
    for init, at in paper.get("converged", {}).items():
        if at is not None:
            bx.axvline(at, color=INIT_COLORS[init], linestyle="--", linewidth=1)
            bx.text(at, 1.02, f"paper: {init}\nconverged {at:,}", color=INIT_COLORS[init], fontsize=7.5,
                    ha="right" if init == "informed" else "left", va="bottom", transform=bx.get_xaxis_transform())
    if paper.get("note"):
        bx.text(0.99, 0.5, paper["note"], transform=bx.transAxes, ha="right", va="center", fontsize=8,
                bbox=dict(boxstyle="round", fc="white", ec="0.7"))
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_yticks([t for t in (5, 10, 20, 50, 100, 200, 500, 1000, 2000)
                   if t <= max(ax.get_ylim()[1], 5)])
    ax.yaxis.set_major_formatter(PLAIN)
    ax.yaxis.set_minor_formatter(FuncFormatter(lambda v, _p: ""))
    ax.set_ylabel("learning trial length (steps per trial,\nmean over a bin of trials, log scale)")
    ax.set_title(f"{map_name}: mean length of a learning trial, informed vs uninformed{title_note}\n"
                 f"({n} seeds, {trials:,} trials each"
                 + (f"; the shortest possible trial is {shortest} steps)" if shortest else ")"))
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    bx.set_ylim(-0.05, 1.05)
    bx.set_ylabel("share of seeds")
    bx.set_xlabel(f"learning trials (log scale; bins of 1/{BINS_PER_DECADE} decade)")
    bx.xaxis.set_major_formatter(PLAIN)
    bx.grid(True, which="both", alpha=0.3)
    bx.legend(loc="center left", fontsize=7.5)
    return _finish(fig, path)


# ---- states explored over trials -----------------------------------------------------------------------------

def plot_states_explored(panels: list[tuple[str, dict, int, dict]], path: Path) -> Path:
    """panels: (map, runs_by_init, trials, paper) with paper = {init: (trial, fraction)}."""
    fig, axes = plt.subplots(1, len(panels), figsize=(6.5 * len(panels), 4.8), squeeze=False)
    for ax, (map_name, runs_by_init, trials, paper) in zip(axes[0], panels):
        total = None
        for init in INITS:
            runs = runs_by_init.get(init)
            if not runs:
                continue
            total = runs[0].states_total
            c = an.bin_curve(runs, "states_explored", 1.0 / total)
            _band(ax, c, INIT_COLORS[init], f"{init} (median of {len(runs)} seeds, quartiles shaded)")
        for init, (t, frac, text) in paper.items():
            ax.plot([t], [frac], **{**PAPER_STYLE, "color": INIT_COLORS[init]}, markeredgecolor="black")
            dy = 10 if init == "uninformed" else -18
            ax.annotate(f"paper, {init}: {text}", (t, frac), textcoords="offset points", xytext=(-12, dy),
                        ha="right", fontsize=8, color=INIT_COLORS[init])
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_ylim(top=3.0)
        ax.xaxis.set_major_formatter(PLAIN)
        ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _p: f"{100 * v:g}%"))
        ax.set_xlabel("learning trials (log scale)")
        ax.set_ylabel(f"joint states visited (share of all {total:,})")
        ax.set_title(f"{map_name}: joint states explored during learning")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(loc="lower right", fontsize=8, handles=ax.get_legend_handles_labels()[0] +
                  [Line2D([], [], **PAPER_STYLE, label="the paper's value")])
    return _finish(fig, path)


# ---- Fig. 3b: alpha0 ---------------------------------------------------------------------------------------

def _errorbar(ax, xs, spreads, color, label, bound=None, marker="o", linestyle="-", offset=0.0):
    xs = np.array(xs) + offset
    med = np.array([s.median for s in spreads])
    q1 = np.array([s.q1 for s in spreads])
    q3 = np.array([s.q3 for s in spreads])
    top = bound if bound else np.nanmax(np.where(np.isinf(q3), np.nan, q3))
    capped = lambda a: np.where(np.isinf(a), top, a)  # noqa: E731
    ax.errorbar(xs, capped(med), yerr=[capped(med) - capped(q1), capped(q3) - capped(med)], color=color,
                marker=marker, linestyle=linestyle, capsize=3, label=label)
    inf = np.isinf(med)
    if inf.any():
        ax.plot(xs[inf], [top] * inf.sum(), marker="^", color=color, markersize=10, linestyle="none")


def plot_alpha0(alpha_runs: dict, trials: int, fine: dict, fine_trials: int, path: Path, map_name: str,
                eval_every: int) -> Path:
    """alpha_runs: alpha0 -> runs_by_init (long runs, evaluations every `eval_every` trials);
    fine: alpha0 -> runs_by_init, informed only, evaluated after every trial."""
    alphas = sorted(alpha_runs)
    fig, (ax, bx, cx) = plt.subplots(1, 3, figsize=(19, 5.6))
    n = len(alpha_runs[alphas[0]]["informed"])
    col = INIT_COLORS["informed"]
    _errorbar(ax, alphas, [an.spread([r.states for r in alpha_runs[a]["informed"]]) for a in alphas], col,
              "informed: states explored at the end")
    total = alpha_runs[alphas[0]]["informed"][0].states_total
    un = sorted({r.states for a in alphas for r in alpha_runs[a]["uninformed"]})
    ax.plot([], [], color=INIT_COLORS["uninformed"], marker="o",
            label=f"uninformed: {', '.join(map(str, un))} of {total} at every α0 (off this scale)")
    ax.set_xlabel("initial learning rate α0")
    ax.set_ylabel("joint states explored (count)")
    ax.set_title(f"(a) {map_name}: states explored vs α0\n({n} seeds, {trials:,} trials; median, bars = quartiles)")
    ax.legend(fontsize=8, loc="upper left")
    for k, init in enumerate(INITS):
        c = INIT_COLORS[init]
        conv = [an.spread([r.converged for r in alpha_runs[a][init]]) for a in alphas]
        first = [an.spread([r.first_solved for r in alpha_runs[a][init]]) for a in alphas]
        _errorbar(bx, alphas, conv, c, f"{init}: converged (every later evaluation solved)", bound=trials,
                  offset=(k - 0.5) * 0.012)
        _errorbar(bx, alphas, first, c, f"{init}: first solved evaluation", bound=trials, marker="s",
                  linestyle=":", offset=(k - 0.5) * 0.012 + 0.006)
    bx.set_title(f"(b) {map_name}: trials until the equilibrium vs α0, evaluated every {eval_every} trials\n"
                 f"({n} seeds, {trials:,} trials; median, bars = quartiles; ▲ median not reached)")
    if fine:
        fa = sorted(fine)
        nf = len(fine[fa[0]]["informed"])
        _errorbar(cx, fa, [an.spread([r.converged for r in fine[a]["informed"]]) for a in fa], col,
                  "informed: converged (every later evaluation solved)", bound=fine_trials)
        _errorbar(cx, fa, [an.spread([r.first_solved for r in fine[a]["informed"]]) for a in fa], "tab:cyan",
                  "informed: first solved evaluation", bound=fine_trials, marker="s", linestyle=":", offset=0.008)
        cx.set_title(f"(c) {map_name}, informed: the same runs' first {fine_trials:,} trials,\n"
                     f"evaluated after every trial ({nf} seeds; median, bars = quartiles)")
    for a in (bx, cx):
        a.set_yscale("log")
        a.yaxis.set_major_formatter(PLAIN)
        a.set_ylabel("learning trials (log scale)")
        a.set_xlabel("initial learning rate α0")
        a.text(ref.ALPHA0_BEST, 0.98 if a is bx else 0.45,
               f" paper: fewest trials\n near α0 ≈ {ref.ALPHA0_BEST:g},\n rapid rise above",
               transform=a.get_xaxis_transform(), fontsize=8, va="top", color="0.35")
    for a in (ax, bx, cx):
        a.axvline(ref.ALPHA0_BEST, color="grey", linestyle="--", linewidth=1)
        a.grid(True, which="both", alpha=0.3)
        a.set_xticks(alphas)
    bx.legend(fontsize=7.5, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2)
    cx.legend(fontsize=7.5, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=1)
    return _finish(fig, path)


# ---- scale -----------------------------------------------------------------------------------------------------

def plot_scale(scale_runs: dict, trials: int, paper: dict, path: Path, sparse: dict | None = None,
               memory: dict | None = None) -> Path:
    """scale_runs: side -> runs_by_init. paper: {'states': {(side, init): v}, 'converged': {(side, init): v,
    None (no equilibrium within paper['trials']) or "within" (one within paper['trials'])}}.
    sparse (the sparse Q store): {'informed': {side: runs}} with the same trials, drawn where no dense run
    is, and {'uninformed': {side: runs}, 'uninformed_trials': T}, their states explored only (another
    trial budget). memory: {'dense': {side: [bytes]}, 'dense_needed': {side: bytes}, 'sparse': {side: [bytes]}},
    a robot's learning state, a fourth panel."""
    sides = sorted(scale_runs)
    sparse = sparse or {}
    s_inf = {s: r for s, r in sparse.get("informed", {}).items() if s not in scale_runs}
    s_un = sparse.get("uninformed", {})
    all_sides = sorted({*sides, *s_inf, *s_un, *(memory or {}).get("sparse", {})})
    fig, grid = plt.subplots(2, 2, figsize=(15, 12.5)) if memory else plt.subplots(1, 3, figsize=(18, 6.4))
    axes = list(np.ravel(grid))
    ax, bx, cx = axes[:3]
    n = len(scale_runs[sides[0]]["informed"])
    totals = {s: scale_runs[s]["informed"][0].states_total for s in sides}
    for s, runs in [*s_inf.items(), *s_un.items()]:
        totals.setdefault(s, runs[0].states_total)
    ax.plot(sorted(totals), [totals[s] for s in sorted(totals)], color="0.5", linestyle="-", linewidth=6, alpha=0.35,
            label="all joint states F(F-1)")
    for k, init in enumerate(INITS):
        col = INIT_COLORS[init]
        _errorbar(ax, sides, [an.spread([r.states for r in scale_runs[s][init]]) for s in sides], col, init)
        _errorbar(bx, sides, [an.spread([r.converged for r in scale_runs[s][init]]) for s in sides], col,
                  f"{init}: converged", bound=trials)
        _errorbar(bx, sides, [an.spread([r.first_solved for r in scale_runs[s][init]]) for s in sides], col,
                  f"{init}: first solved evaluation", bound=trials, marker="s", linestyle=":")
        _errorbar(cx, sides, [an.spread([steps_until(r, r.converged) for r in scale_runs[s][init]]) for s in sides],
                  col, f"{init}", bound=None)
    if s_inf:  # the informed curve goes on with the sparse robots (the dense ones' runs, where both exist)
        xs, col = sorted(s_inf), INIT_COLORS["informed"]
        label = "informed, sparse Q store (no dense robot fits)"
        _errorbar(ax, xs, [an.spread([r.states for r in s_inf[s]]) for s in xs], col, label, marker="D",
                  linestyle="none")
        _errorbar(bx, xs, [an.spread([r.converged for r in s_inf[s]]) for s in xs], col, label + ": converged",
                  bound=trials, marker="D", linestyle="none")
        _errorbar(cx, xs, [an.spread([steps_until(r, r.converged) for r in s_inf[s]]) for s in xs], col, label,
                  marker="D", linestyle="none")
    if s_un:
        xs = sorted(s_un)
        _errorbar(ax, xs, [an.spread([r.states for r in s_un[s]]) for s in xs], INIT_COLORS["uninformed"],
                  f"uninformed, sparse Q store, {sparse['uninformed_trials']:,} trials", marker="D", linestyle="none")
    for (side, init), v in paper.get("states", {}).items():
        ax.plot([side], [v], **{**PAPER_STYLE, "color": INIT_COLORS[init]}, markeredgecolor="black")
    for (side, init), v in paper.get("converged", {}).items():
        side = side + (0.35 if init == "uninformed" else -0.35)  # two marks at one side stay apart
        if v is None:
            bx.plot([side], [trials], **{**PAPER_STYLE, "color": INIT_COLORS[init], "marker": "X", "markersize": 10},
                    markeredgecolor="black")
        elif v == "within":
            bx.plot([side], [trials], **{**PAPER_STYLE, "color": INIT_COLORS[init], "marker": "v", "markersize": 10},
                    markeredgecolor="black")
        else:
            bx.plot([side], [v], **{**PAPER_STYLE, "color": INIT_COLORS[init]}, markeredgecolor="black")
    ax.set_yscale("log")
    ax.set_ylabel("joint states explored (count, log scale)")
    ax.set_title(f"States explored vs grid size ({n} seeds, {trials:,} trials)")
    bx.set_yscale("log")
    bx.set_ylabel("learning trials (log scale)")
    bx.set_title(f"Trials until the equilibrium vs grid size\n(▲ = not reached within {trials:,} trials)")
    cx.set_yscale("log")
    cx.set_ylabel("joint steps of learning until convergence (log scale)")
    cx.set_title("Learning work until convergence vs grid size\n(▲ = not converged: all steps of the run)")
    if memory:
        dx = axes[3]
        dense = memory.get("dense", {})
        xs = sorted(dense)
        dx.plot(xs, [max(dense[s]) for s in xs], color="0.3", marker="o", label="dense Q store (the runs above)")
        need = memory.get("dense_needed", {})
        if need:
            xs2 = sorted(need)
            dx.plot(xs2, [need[s] for s in xs2], color="0.3", marker="o", markerfacecolor="white", linestyle="none",
                    markersize=9, label="dense Q store, not built: over the host RAM budget")
        sp = memory.get("sparse", {})
        xs3 = sorted(sp)
        dx.plot(xs3, [max(sp[s]) for s in xs3], color="tab:green", marker="D",
                label="sparse Q store (the informed runs of every grid)")
        dx.set_yscale("log")
        dx.set_ylabel("learning state of one robot (bytes, log scale)")
        dx.set_title("Memory per robot vs grid size")
        dx.legend(loc="upper left", fontsize=8)
    for a in axes:
        a.set_xlabel("grid side N (N x N cells, the same 3x3 start/goal block)")
        a.set_xticks(all_sides)
        a.yaxis.set_major_formatter(PLAIN)
        a.grid(True, which="both", alpha=0.3)
    handles = [Line2D([], [], **PAPER_STYLE, label="the paper's value (colour: init)"),
               Line2D([], [], **{**PAPER_STYLE, "marker": "X", "markersize": 10},
                      label=f"paper: no equilibrium within {paper['trials']:,}"),
               Line2D([], [], **{**PAPER_STYLE, "marker": "v", "markersize": 10},
                      label=f"paper: converged within {paper['trials']:,}")]
    # below each panel in one row; inside them in the 2x2 layout (a legend below would cover the next row)
    below = dict(loc="upper center", bbox_to_anchor=(0.5, -0.14), fontsize=8, ncol=2) if not memory else \
        dict(loc="best", fontsize=7)
    ax.legend(handles=ax.get_legend_handles_labels()[0] + handles[:1], **below)
    bx.legend(handles=bx.get_legend_handles_labels()[0] + handles, **below)
    cx.legend(**below)
    return _finish(fig, path)


# ---- grids and trajectories ------------------------------------------------------------------------------------

def draw_grid(ax, m: GridMap, zoom: tuple | None = None):
    """Walls dark, starts as squares A/B, goals as circles a/b; north up."""
    ax.set_aspect("equal")
    x0, y0, x1, y1 = zoom if zoom else (0, 0, m.width - 1, m.height - 1)
    ax.set_xlim(x0 - 0.5, x1 + 0.5)
    ax.set_ylim(y1 + 0.5, y0 - 0.5)
    for x in range(x0, x1 + 2):
        ax.plot([x - 0.5, x - 0.5], [y0 - 0.5, y1 + 0.5], color="0.85", linewidth=0.6, zorder=0)
    for y in range(y0, y1 + 2):
        ax.plot([x0 - 0.5, x1 + 0.5], [y - 0.5, y - 0.5], color="0.85", linewidth=0.6, zorder=0)
    for (x, y) in m.walls:
        ax.add_patch(Rectangle((x - 0.5, y - 0.5), 1, 1, color="0.25", zorder=1))
    ax.add_patch(Rectangle((x0 - 0.5, y0 - 0.5), x1 - x0 + 1, y1 - y0 + 1, fill=False, edgecolor="0.25",
                           linewidth=2.5, zorder=1))
    fs = 13 if (x1 - x0) < 12 else 8
    for r in range(len(m.start)):
        sx, sy = m.start[r]
        gx, gy = m.goal[r]
        ax.add_patch(Rectangle((sx - 0.42, sy - 0.42), 0.84, 0.84, fill=False, edgecolor=ROBOT_COLORS[r],
                               linewidth=2, zorder=2))
        ax.text(sx, sy, "ABCD"[r], color=ROBOT_COLORS[r], ha="center", va="center", fontsize=fs, weight="bold", zorder=3)
        ax.add_patch(plt.Circle((gx, gy), 0.42, fill=False, edgecolor=ROBOT_COLORS[r], linewidth=2, zorder=2))
        ax.text(gx, gy, "abcd"[r], color=ROBOT_COLORS[r], ha="center", va="center", fontsize=fs, weight="bold", zorder=3)
    ax.set_xticks([])
    ax.set_yticks([])


def draw_trajectory(ax, m: GridMap, traj: dict, label_steps: bool = True):
    """Both robots' paths of one greedy trajectory, step numbers at the cells
    (a robot that stays has two numbers), a bump as a red bar against the wall,
    a forced failure as a black cross."""
    off = [(-0.12, -0.12), (0.12, 0.12), (0.12, -0.12), (-0.12, 0.12)]
    times = [{} for _ in range(len(m.start))]
    for r in range(len(m.start)):
        pts = [m.cell_xy(s["pos"][r]) for s in traj["steps"]]
        pts.append(m.cell_xy(traj["final_pos"][r]))
        for t, p in enumerate(pts):
            if p == tuple(m.goal[r]) and p in times[r]:
                continue  # at the goal: only the arrival
            times[r].setdefault(p, []).append(t)
        xs = [p[0] + off[r][0] for p in pts]
        ys = [p[1] + off[r][1] for p in pts]
        ax.plot(xs, ys, color=ROBOT_COLORS[r], linewidth=2.2, alpha=0.85, zorder=4)
        for i in range(len(pts) - 1):
            if pts[i] != pts[i + 1]:
                ax.annotate("", xy=(xs[i + 1], ys[i + 1]), xytext=(xs[i], ys[i]), zorder=5,
                            arrowprops=dict(arrowstyle="-|>", color=ROBOT_COLORS[r], lw=1.8, mutation_scale=14))
        for t, s in enumerate(traj["steps"]):
            x, y = m.cell_xy(s["pos"][r])
            if s["bumped"][r]:
                dx, dy = MOVES[s["action"][r]]
                ax.plot([x + 0.45 * dx - 0.3 * dy, x + 0.45 * dx + 0.3 * dy],
                        [y + 0.45 * dy - 0.3 * dx, y + 0.45 * dy + 0.3 * dx], color="red", linewidth=4, zorder=6)
                ax.annotate("", xy=(x + 0.42 * dx, y + 0.42 * dy), xytext=(x + off[r][0], y + off[r][1]), zorder=6,
                            arrowprops=dict(arrowstyle="-|>", color="red", lw=1.5))
            if s["failed"][r]:
                ax.plot([x + off[r][0]], [y + off[r][1]], marker="X", color="black", markersize=11, zorder=7)
    if label_steps:
        for r in range(len(m.start)):
            for (x, y), ts in times[r].items():
                ax.text(x + off[r][0] * 2.6, y + off[r][1] * 2.6 + (0.0 if r else 0.0), ",".join(map(str, ts)),
                        color=ROBOT_COLORS[r], fontsize=8, ha="center", va="center", zorder=8,
                        bbox=dict(boxstyle="round,pad=0.1", fc="white", ec="none", alpha=0.8))


def _legend_handles(bump=True, fail=True, robots=2):
    h = [*(Line2D([], [], color=ROBOT_COLORS[r], lw=2.2, label=f"robot {r}: start {'ABCD'[r]} → goal {'abcd'[r]}")
           for r in range(robots)),
         Patch(color="0.25", label="wall")]
    if bump:
        h.append(Line2D([], [], color="red", lw=4, label="bump: moves into the wall, stays (waits)"))
    if fail:
        h.append(Line2D([], [], marker="X", color="black", linestyle="none", markersize=10,
                        label="the delayed robot's move fails (forced)"))
    h.append(Line2D([], [], linestyle="none", label="numbers: the steps at which a robot is in the cell"))
    return h


def _traj_summary(traj: dict) -> str:
    a0, a1 = traj["arrival_step"]
    if a0 < 0 or a1 < 0:
        return "not both at their goals"
    text = f"arrive at steps {a0} and {a1}"
    text += ": together" if a0 == a1 else ": mistimed"
    if sum(traj["bumps"]):
        text += f"; bumps {traj['bumps'][0]} / {traj['bumps'][1]}"
    if traj["collisions"]:
        text += f"; {traj['collisions']} collision(s)"
    return text


def _zoom_box(m: GridMap, trajs: list[dict], margin: int = 2) -> tuple[int, int, int, int]:
    xs, ys = [], []
    for traj in trajs:
        for st in traj["steps"]:
            for c in st["pos"]:
                x, y = m.cell_xy(c)
                xs.append(x)
                ys.append(y)
    for r in range(len(m.start)):
        for p in (m.start[r], m.goal[r]):
            xs.append(p[0])
            ys.append(p[1])
    return (max(0, min(xs) - margin), max(0, min(ys) - margin), min(m.width - 1, max(xs) + margin),
            min(m.height - 1, max(ys) + margin))


def plot_map(m: GridMap, greedy_by_init: dict, path: Path, title_note: str = "") -> Path:
    """The map and, per init, the greedy joint trajectory of the learned policies;
    a large map gets an enlarged inset of the trajectory's neighbourhood."""
    inits = [i for i in INITS if i in greedy_by_init]
    big = m.width > 12
    fig, axes = plt.subplots(1, len(inits), figsize=(6.2 * len(inits), 6.8), squeeze=False)
    for ax, init in zip(axes[0], inits):
        g = greedy_by_init[init]
        draw_grid(ax, m)
        traj = g["trajectories"][0]
        draw_trajectory(ax, m, traj, label_steps=not big)
        ax.set_title(f"{init}, seed {g['seed']}: {_traj_summary(traj)}", fontsize=10)
        if big:
            box = _zoom_box(m, [traj], margin=1)
            ax.add_patch(Rectangle((box[0] - 0.5, box[1] - 0.5), box[2] - box[0] + 1, box[3] - box[1] + 1,
                                   fill=False, edgecolor="black", linestyle="--", linewidth=1, zorder=9))
            ins = ax.inset_axes([0.01, 0.61, 0.38, 0.38])
            draw_grid(ins, m, zoom=box)
            draw_trajectory(ins, m, traj)
            ins.text(0.5, 0.02, "the dashed box, enlarged", transform=ins.transAxes, ha="center", va="bottom",
                     fontsize=7.5, bbox=dict(fc="white", ec="none", alpha=0.8))
    fig.suptitle(f"Map {m.name}: {m.width}x{m.height} cells, {m.free_cells()} free, {m.states_total():,} joint states — "
                 f"greedy joint trajectory after learning{title_note}", fontsize=11)
    fig.legend(handles=_legend_handles(bump=False, fail=False), loc="lower center", ncol=2, fontsize=9)
    fig.tight_layout(rect=(0, 0.09, 1, 0.95))
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def plot_mistime(panels: list[tuple[GridMap, dict, str]], penalty: float, trials: int, path: Path) -> Path:
    """panels: (map, greedy json of one run, subtitle); per map two trajectories:
    robot 1 delayed (robot 0 ahead) and robot 0 delayed."""
    fig, axes = plt.subplots(len(panels), 2, figsize=(11, 5.6 * len(panels)), squeeze=False)
    for row, (m, g, note) in zip(axes, panels):
        for ax, delayed in zip(row, (1, 0)):
            k = g["shortest"][delayed] - 2
            traj = next(t for t in g["trajectories"] if t["delayed_robot"] == delayed and t["failed_step"] == k)
            draw_grid(ax, m)
            draw_trajectory(ax, m, traj)
            ax.set_title(f"{m.name}: robot {delayed} delayed (its move at step {k} fails)\n"
                         f"{_traj_summary(traj)} — {note}", fontsize=9.5)
    fig.suptitle(f"Mistiming case (penalty {penalty:g} for both when they arrive at different steps): the learned greedy "
                 f"policies\nafter one robot falls a step behind (informed, {trials:,} trials) — cf. paper Fig. 2 a (top) "
                 f"and b (bottom)", fontsize=11)
    fig.legend(handles=_legend_handles(), loc="lower center", ncol=2, fontsize=9)
    fig.tight_layout(rect=(0, 0.07, 1, 0.95))
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def plot_mistime_threshold(sweep: dict, chain: dict, threshold: float, paper_penalty: float, learned: dict,
                           path: Path, map_name: str, success: float, gamma: float) -> Path:
    """sweep: penalty -> {init: {"bump": (k, n), "clear": (k, n), "together": (k, n)}};
    chain: penalty -> (q_go, q_bump) of the model; learned: penalty -> (median Q(go), median Q(bump))
    of the informed robots in path-clear delayed states."""
    rs = sorted(sweep)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(14, 5.4))
    styles = {"clear": ("-", "o", "bumps, delayed states with the path clear"),
              "bump": ("--", "s", "bumps, all delayed states"),
              "together": (":", "^", "arrive together, all delayed states")}
    for init in INITS:
        for key, (ls, mk, what) in styles.items():
            pts = [(r, sweep[r][init][key]) for r in rs if init in sweep[r] and sweep[r][init][key][1]]
            if not pts:
                continue
            ax.plot([r for r, _ in pts], [k / n for _, (k, n) in pts], linestyle=ls, marker=mk,
                    color=INIT_COLORS[init], label=f"{init}: {what}")
    for a in (ax, bx):
        a.axvline(threshold, color="black", linestyle="--", linewidth=1)
        a.axvline(paper_penalty, color="grey", linestyle=":", linewidth=1.5)
        a.grid(True, alpha=0.3)
        a.set_xlabel("mistiming penalty R (reward for both robots when they arrive at different steps)")
        a.invert_xaxis()
        a.text(threshold, 0.02, f" model R* = {threshold:.3f}", transform=a.get_xaxis_transform(), fontsize=8)
        a.text(paper_penalty, 0.10, f" paper: {paper_penalty:g}", transform=a.get_xaxis_transform(), fontsize=8,
               color="0.4")
    ax.set_ylim(-0.05, 1.05)
    ax.set_ylabel("share of delayed states")
    ax.set_title(f"{map_name}: does the robot ahead wait (bump once)?\n(seeds x 2 delayed robots per point)")
    ax.legend(fontsize=7.5, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)
    cr = sorted(chain)
    bx.plot(cr, [chain[r][0] for r in cr], color="tab:red", label="model Q(go): arrive now, both take R")
    bx.plot(cr, [chain[r][1] for r in cr], color="tab:green", label="model Q(bump): stay one step, arrive together")
    lr = sorted(learned)
    bx.plot(lr, [learned[r][0] for r in lr], "o", color="tab:red", markerfacecolor="none",
            label="learned Q(go), informed (median, path-clear states)")
    bx.plot(lr, [learned[r][1] for r in lr], "s", color="tab:green", markerfacecolor="none",
            label="learned Q(bump), informed (median, path-clear states)")
    bx.set_ylabel("value for the robot ahead (expected discounted reward)")
    bx.set_title(f"The delayed state in a two-distance model (success {success:g}, γ {gamma:g})\n"
                 "and the values the robots learned")
    bx.legend(fontsize=7.5, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)
    return _finish(fig, path)


# ---- section 7: the regret of the greedy policy on the maps where the robots must coordinate ------------------

def plot_regret(panels: list[tuple[GridMap, dict, int]], tolerance: float, path: Path) -> Path:
    """One panel per map: the greedy policy's regret at every evaluation against trials, per init the
    median over the seeds and the range (lowest to highest); the tolerance dashed. Unknown regrets (NaN)
    are left out of a column's statistics."""
    n = len(panels)
    cols = 2 if n > 1 else 1
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(6.4 * cols, 3.9 * rows), squeeze=False)
    for ax, (m, runs_by_init, trials) in zip(axes.flat, panels):
        for init in INITS:
            runs = [r for r in runs_by_init.get(init, []) if r.stoch is not None and len(r.stoch)]
            if not runs:
                continue
            k = min(len(r.stoch) for r in runs)
            x = runs[0].stoch[:k, 0]
            reg = np.array([r.stoch[:k, 1] for r in runs])
            ok = ~np.isnan(reg).all(axis=0)
            x, reg = x[ok], reg[:, ok]
            color = INIT_COLORS[init]
            ax.plot(x, np.nanmedian(reg, axis=0), color=color, linewidth=1.6,
                    label=f"{init}: median of {len(runs)} seeds")
            ax.fill_between(x, np.nanmin(reg, axis=0), np.nanmax(reg, axis=0), color=color, alpha=0.2, linewidth=0,
                            label=f"{init}: range")
        ax.axhline(tolerance, color="black", linestyle="--", linewidth=1, label=f"tolerance {tolerance:g}")
        ax.set_yscale("symlog", linthresh=tolerance / 10)
        ax.set_ylim(bottom=0)
        ax.set_xlim(0, trials)
        ax.xaxis.set_major_formatter(PLAIN)
        ax.set_title(f"{m.name} ({m.width}x{m.height}, {m.states_total():,} joint states)", fontsize=10)
        ax.set_xlabel("learning trials")
        ax.set_ylabel("regret V*(start) − V(start)")
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=8, loc="upper right")
    fig.suptitle("Regret of the learned greedy policy in the real (stochastic) game, against trials", fontsize=11)
    return _finish(fig, path)


# ---- section 8: more robots ------------------------------------------------------------------------------------

def plot_robots(data: dict, families: list[str], counts: list[int], trials: dict, n_seeds: int, budget: int,
                path: Path) -> Path:
    """Left: states explored against the number of robots (log), informed and uninformed, one line style a
    family, with the joint space. Right: a robot's memory against the number of robots (log): the bytes of
    what the N-robot learner with room for every state stores (hollow where even that store filled: a lower
    bound), the default build's learning state, and the 64 KiB line. "full": some run skipped updates.
    data: (family, n, init) -> {"states": [..], "total", "stored_bytes": [..], "full", "default_bytes"};
    trials: init -> {family: trials}."""
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(15, 6.4))
    styles = ["-", "--", ":", "-."]
    markers = ["o", "s", "^", "D"]
    for k, fam in enumerate(families):
        ls, mk = styles[k % len(styles)], markers[k % len(markers)]
        tot = [data[(fam, n, "informed")]["total"] for n in counts]
        ax.plot(counts, tot, color="0.5", linestyle=ls, linewidth=5, alpha=0.35, label=f"{fam}: all joint states")
        for init in INITS:
            col = INIT_COLORS[init]
            sp = [an.spread(data[(fam, n, init)]["states"]) for n in counts]
            med = np.array([s.median for s in sp])
            err = np.array([[s.median - s.q1 for s in sp], [s.q3 - s.median for s in sp]])
            ax.errorbar(counts, med, yerr=err, color=col, linestyle=ls, marker=mk, capsize=4,
                        label=f"{fam}, {init} ({trials[init][fam]:,} trials)")
            b = [an.spread([v for v in data[(fam, n, init)]["stored_bytes"] if math.isfinite(v)]).median
                 if any(math.isfinite(v) for v in data[(fam, n, init)]["stored_bytes"]) else math.nan for n in counts]
            bx.plot(counts, b, color=col, linestyle=ls, linewidth=1.8, label=f"{fam}, {init}: what it stores")
            for n, v in zip(counts, b):
                full = data[(fam, n, init)]["full"]
                bx.plot([n], [v], marker=mk, color=col, markerfacecolor="white" if full else col, markersize=8)
        d = [data[(fam, n, "informed")]["default_bytes"] for n in counts]
        bx.plot(counts, d, color="black", linestyle=ls, marker=mk, markersize=5, linewidth=1,
                label=f"{fam}: the default build's robot")
    bx.axhline(budget, color="tab:red", linewidth=1.2, linestyle="--", label=f"{budget // 1024} KiB")
    for a in (ax, bx):
        a.set_yscale("log")
        a.set_xticks(counts)
        a.set_xlabel("robots N")
        a.grid(True, which="major", alpha=0.3)
    ax.set_ylabel("joint states explored (median, quartiles)")
    ax.set_title(f"States explored against the number of robots ({n_seeds} seeds)")
    ax.legend(fontsize=8, loc="upper left")
    bx.set_ylabel("bytes of a robot's learning state")
    bx.set_title("Memory per robot: what it stores (hollow: even the 65,536-state store skipped updates, "
                 "a lower bound)", fontsize=10)
    bx.legend(fontsize=8, loc="upper right")
    return _finish(fig, path)
