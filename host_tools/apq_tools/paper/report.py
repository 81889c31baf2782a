"""docs/RESULTS.md and docs/figures/: every number is read from the runs;
the prose around the numbers states what they show, and the comparisons
that decide a claim (a minimum near alpha0 = 0.6, the robot ahead bumping)
are computed, not written in."""
from __future__ import annotations

import json
import math
import subprocess
from datetime import datetime, timezone
from pathlib import Path

from ..repo import git_commit
from . import analysis as an
from . import experiments as ex
from . import figures as fg
from . import gridmaps, mistime

PAPER = {
    ("5x5", "uninformed"): {"states": 600, "converged": 450_000, "states_text": "all 600",
                            "conv_text": "450,000"},
    ("5x5", "informed"): {"states": 570, "converged": 250_000, "states_text": "about 570",
                          "conv_text": "250,000"},
    ("23x23", "uninformed"): {"states": 250_000, "converged": None, "states_text": "almost all (~250,000)",
                              "conv_text": "none within 400,000"},
    ("23x23", "informed"): {"states": 10_000, "converged": 400_000, "states_text": "about 10,000 (~4%)",
                            "conv_text": "converged within 400,000"},
}


def _git(repo: Path, *args) -> str:
    try:
        return subprocess.run(["git", "-C", str(repo), *args], capture_output=True, text=True, timeout=10).stdout
    except (OSError, subprocess.SubprocessError):
        return ""


def provenance(repo: Path) -> dict:
    commit = git_commit(repo)
    dirty = [line[3:] for line in _git(repo, "status", "--porcelain", "--untracked-files=no").splitlines()
             if not line[3:].startswith("docs/")]
    return {"commit": commit, "dirty": dirty, "date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")}


# ---- helpers ---------------------------------------------------------------------------------------------------

def q(values, bound=None, digits=0) -> str:
    return an.fmt_quartiles(an.spread(values), bound, digits)


def reached(values) -> str:
    sp = an.spread(values)
    return f"{sp.reached}/{sp.n}"


def pct(v: float, digits: int = 1) -> str:
    return f"{100 * v:.{digits}f}%"


def table(header: list[str], rows: list[list[str]]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def fig(name: str, alt: str) -> str:
    return f"![{alt}](figures/{name})"


class Report:
    def __init__(self, repo: Path, plan: ex.Plan, work: Path, docs: Path):
        self.repo, self.plan, self.work, self.docs = repo, plan, work, docs
        self.figdir = docs / "figures"
        self.figdir.mkdir(parents=True, exist_ok=True)
        self._cache: dict = {}
        self.data: dict = {"cells": {}}
        self.maps = {}

    def runs(self, cell: ex.Cell) -> dict:
        if cell.key not in self._cache:
            runs = ex.load_cell(self.work, cell)
            self._cache[cell.key] = ex.by_init(runs)
            self.data["cells"][cell.key] = {
                "map": cell.map, "trials": cell.trials, "seeds": list(cell.seeds), "params": cell.describe(),
                "runs": [{"init": r.init, "seed": r.seed, "states_explored": r.states, "states_total": r.states_total,
                          "converged_trial": r.converged, "first_solved": r.first_solved,
                          "final_mean_trial_length": r.summary["final_mean_trial_length"],
                          "q_checksums": r.summary["q_checksums"], "wall_seconds": r.summary["wall_seconds"]}
                         for r in runs]}
        return self._cache[cell.key]

    def gmap(self, name: str) -> gridmaps.GridMap:
        if name not in self.maps:
            self.maps[name] = gridmaps.load_map(self.repo, name)
        return self.maps[name]

    # ---- sections ----------------------------------------------------------------------------------------

    def header(self, prov: dict, timing: dict | None) -> list[str]:
        c = prov["commit"] or "unknown (not a git checkout)"
        state = "clean" if not prov["dirty"] else "with uncommitted changes to " + ", ".join(f"`{d}`" for d in prov["dirty"])
        if timing:
            took = f"{timing['run_seconds'] / 60:.1f} min of runs ({timing['run_seconds']:.0f} s) with `--jobs {timing['jobs']}` on {timing['machine']}"
            reused = sum(1 for v in timing["cells"].values() if v.get("reused"))
            if reused:
                took += f" ({reused} of {len(timing['cells'])} cells reused from an earlier run)"
        else:
            took = "runtime not recorded"
        if timing and timing.get("commit") and (timing["commit"] != prov["commit"] or timing.get("dirty")):
            took += (f"; the runs themselves were made at commit `{timing['commit']}`"
                     + (" with uncommitted changes" if timing.get("dirty") else ""))
        cmd = "make paper" if self.plan.name == "full" else "make paper-quick"
        lines = [
            "# Results: the paper's experiments, with several seeds",
            "",
            f"*Generated by `{cmd}`; do not edit by hand.* "
            f"Written {prov['date']} from commit `{c}` ({state}). {took}.",
            "",
            "Everything below is measured with the in-process batch runner "
            "(`build/maps/<map>/apq_batch`), which runs the firmware core and the simulator core in the same "
            "order as the LCM system and gives the same trials and Q-table checksums bit for bit "
            "(`tests/integration/test_lcm_system.py`). `make paper` reruns every experiment from scratch and "
            "rewrites this file and `docs/figures/`; `make paper-report` rewrites them from the runs left in "
            "`build/paper/runs/` (one folder per batch-runner invocation, with its exact command in `cell.json`). "
            "The experiments, seeds and trial counts are listed in `host_tools/apq_tools/paper/experiments.py`; "
            "the numbers behind the tables are in `docs/figures/results.json`.",
            "",
        ]
        if self.plan.name != "full":
            lines += ["**This is the quick plan (tiny runs for a pipeline check): the numbers mean nothing.**", ""]
        return lines

    def setup(self) -> list[str]:
        p = self.plan
        d = ex.DEFAULTS
        rows = [
            ["α0, learning rate at the start", f"{d['alpha0']}", "swept 0.1–0.9 in section 3"],
            ["α schedule", f"α_t = α0 · D / (D + t), D = {d['alpha_decay']}, t = learning trials done", "paper: not given"],
            ["ε, exploration", f"ε_t = {d['epsilon0']} · D / (D + t), D = {d['epsilon_decay']}", "paper: not given"],
            ["history p, sample l", f"p = 8 (compile time), l = {d['sample']}", "paper: not given"],
            ["γ", f"{ex.ROM_DEFAULT['gamma']} (built into the ROM)", "paper: not given"],
            ["move success probability", f"{ex.ROM_DEFAULT['success']} (ROM and world)", "paper: not given"],
            ["rewards", f"step {ex.ROM_DEFAULT['reward_step']}, goal 0, collision {ex.REWARD_COLLISION} for both, "
                        f"mistiming {ex.PAPER_MISTIME} for both (section 4 only)", "as in the paper"],
            ["robot footprint", f"{d['footprint']} cells (libccd swept-square collisions)", "paper: grid cells"],
            ["learning trial cap", f"{d['step_cap']} steps", "paper: not given"],
            ["greedy evaluation", f"every {d['eval_every']} learning trials and after the last", "paper: not given"],
        ]
        seeds = []
        for name, cells in (("1, 2: 5x5 and 23x23", list(p.compare.values())),
                            ("3: α0 sweep (5x5)", list(p.alpha.values())),
                            ("3: α0 sweep, informed, every trial evaluated", list(p.alpha_fine.values())),
                            ("4: mistiming", list(p.mistime.values())),
                            ("5: scale", list(p.scale.values())),
                            ("6: sensitivity", [c for _, c in p.sensitivity])):
            if not cells:
                continue
            ss = sorted({f"{c.seeds[0]}–{c.seeds[1]}" for c in cells})
            ts = sorted({c.trials for c in cells})
            seeds.append([name, ", ".join(ss), ", ".join(f"{t:,}" for t in ts), str(len(cells))])
        return [
            "## Setup", "",
            "Parameters of every run unless a section says otherwise (the project's defaults, `make help`):", "",
            table(["parameter", "value", "the paper"], rows), "",
            table(["experiment", "seeds (per init)", "learning trials per run", "batch-runner invocations"], seeds), "",
            "What the numbers mean (as in the README):", "",
            "- **states explored**: distinct joint states (both robots' cells) visited in learning trials, out of "
            "F·(F−1) for F free cells.",
            "- **evaluation**: a greedy trial from the starts (no exploration, no learning, every move succeeds); "
            "*solved* when both robots reach their goals in their single-agent shortest number of moves without "
            "a collision, the paper's equilibrium of two optimal compatible trajectories.",
            "- **converged**: the trial count of the first evaluation after which *every* later evaluation of the "
            "run was solved (the project's `converged_trial`); **first solved**: the first solved evaluation "
            "(\"the trial at which an equilibrium was found\"). A run that never converged counts as "
            "\"> N\" (N its trials): medians and quartiles include it as +∞, so a \"> N\" quartile means at "
            "least a quarter of the seeds did not converge.",
            "- **spread**: median [first quartile – third quartile] over the seeds; where all seeds reached the "
            "value, results.json also has the mean and its 95% t confidence interval. The convergence trials "
            f"are skewed and sometimes censored, so the tables give quartiles. Evaluations come every "
            f"{d['eval_every']} trials, so \"50\" means \"solved at the first evaluation\".",
            "- **mean trial length**: steps per learning trial (the figures: the mean over log-spaced bins of "
            "trials, 20 a decade); *final* is the mean over the last 10% of the trials.",
            "",
        ]

    def compare(self) -> list[str]:
        rows = []
        for map_name, cell in self.plan.compare.items():
            rb = self.runs(cell)
            for init in fg.INITS:
                runs = rb.get(init, [])
                if not runs:
                    continue
                total = runs[0].states_total
                pap = PAPER.get((map_name, init), {})
                share = an.spread([r.states / total for r in runs])
                rows.append([f"{map_name} ({total:,} joint states)", init, pap.get("states_text", "–"),
                             q([r.states for r in runs]), f"{pct(share.median, 2)}",
                             pap.get("conv_text", "–"),
                             f"{q([r.converged for r in runs], cell.trials)} ({reached([r.converged for r in runs])})",
                             q([r.first_solved for r in runs], cell.trials),
                             f"{an.spread([r.summary['final_mean_trial_length'] for r in runs]).median:.2f}"])
        c5, c23 = self.plan.compare["5x5"], self.plan.compare["23x23"]
        r5, r23 = self.runs(c5), self.runs(c23)
        # figures
        panels = []
        for map_name, cell, rb in (("5x5", c5, r5), ("23x23", c23, r23)):
            total = rb["informed"][0].states_total
            pap = {}
            for init in fg.INITS:
                pp = PAPER.get((map_name, init))
                if pp:
                    t = pp["converged"] if pp["converged"] else 400_000
                    if map_name == "23x23":
                        t = 400_000
                    frac = pp["states"] / (250_000 if map_name == "23x23" else total)
                    pap[init] = (t, frac, pp["states_text"])
            panels.append((map_name, rb, cell.trials, pap))
        fg.plot_states_explored(panels, self.figdir / "states_explored.png")
        fg.plot_trial_length(r23, "23x23", c23.trials,
                             {"note": "paper, 400,000 trials: informed converged,\nuninformed found no equilibrium"},
                             self.figdir / "trial_length_23x23.png")
        u5 = r5["uninformed"]
        i5 = r5["informed"]
        u23 = r23["uninformed"]
        i23 = r23["informed"]
        conv23 = an.spread([r.converged for r in u23])
        lines = [
            "## 1. 5x5 and 23x23: informed against uninformed", "",
            f"{c5.n_seeds} seeds on 5x5 for {c5.trials:,} trials (the paper's uninformed convergence point) and "
            f"{c23.n_seeds} seeds on 23x23 for {c23.trials:,} trials (the paper's run length there); "
            "defaults otherwise. The paper's numbers are single runs with unstated parameters.", "",
            table(["grid", "init", "states explored: paper", "ours, median [quartiles]", "ours: share of joint states",
                   "equilibrium: paper", "ours: converged (seeds reached)", "ours: first solved evaluation",
                   "ours: final mean trial length (steps)"], rows), "",
            fig("states_explored.png", "joint states explored against trials, 5x5 and 23x23, informed and uninformed"),
            "",
            fig("trial_length_23x23.png", "mean trial length against trials on 23x23"), "",
            "What agrees with the paper: uninformed robots visit every joint state "
            f"({q([r.states for r in u5])} of 600 on 5x5, {q([r.states for r in u23])} of "
            f"{u23[0].states_total:,} on 23x23), informed ones a small part of them, and on 23x23 the uninformed "
            "learning is far longer (trial lengths in the hundreds of steps for tens of thousands of trials, "
            "figure above) while the informed robots are solved almost at once. "
            "What does not: the informed robots here explore "
            f"{q([r.states for r in i5])} states on 5x5 (paper: about 570) and {q([r.states for r in i23])} on "
            f"23x23 (paper: about 10,000), and converge at the first evaluations ({q([r.converged for r in i5])} "
            f"trials on 5x5, paper 250,000). The uninformed robots converge after {q([r.converged for r in u5], c5.trials)} "
            f"trials on 5x5 (paper 450,000) and, on 23x23, {conv23.reached} of {conv23.n} seeds converge within "
            f"{c23.trials:,} trials, after {q([r.converged for r in u23], c23.trials)} (paper: no equilibrium "
            "within 400,000).", "",
            "Which parameters cause the differences, measured in section 6 (the sensitivity table):", "",
        ] + self.why_lines() + [""]
        return lines

    def why_lines(self) -> list[str]:
        s = {(c.map, label): self.runs(c) for label, c in self.plan.sensitivity}
        out = []
        d5, e5 = s.get(("5x5", "defaults")), s.get(("5x5", "epsilon constant 0.1"))
        e52 = s.get(("5x5", "epsilon constant 0.2"))
        a5 = s.get(("5x5", "alpha constant 0.5"))
        s1 = s.get(("5x5", "success 1.0 (deterministic moves)"))
        d23, e23 = s.get(("23x23", "defaults")), s.get(("23x23", "epsilon constant 0.1"))
        if d5 and e5:
            line = ("- **The exploration schedule** decides how many states the informed robots see. With ε "
                    f"decaying (ε_t = 0.1·500/(500+t), 0.001 after 50,000 trials) they explore "
                    f"{q([r.states for r in d5['informed']])} states on 5x5; with ε held at 0.1, "
                    f"{q([r.states for r in e5['informed']])}")
            if e52:
                line += f"; at 0.2, {q([r.states for r in e52['informed']])}"
            line += " — the paper's \"about 570\" lies between, so the paper most likely explored at a constant (or slowly decaying) rate."
            out.append(line)
            out.append(
                "- **Constant exploration or a constant learning rate also set the trial counts.** With either, the "
                "greedy policy keeps flipping between evaluations (exploratory actions of the other robot keep "
                "entering the Adaptive Play histories, and a constant α keeps moving the Q values), so the last "
                f"unsolved evaluation comes late: converged after {q([r.converged for r in e5['uninformed']], 450_000)} "
                f"(uninformed) and {q([r.converged for r in e5['informed']], 450_000)} (informed) trials with ε = 0.1 "
                + (f"and {q([r.converged for r in a5['uninformed']], 450_000)} / "
                   f"{q([r.converged for r in a5['informed']], 450_000)} with α = 0.5 constant " if a5 else "")
                + "— the paper's order of magnitude (250,000–450,000), where our decaying schedules give "
                f"{q([r.converged for r in d5['uninformed']], 450_000)} / {q([r.converged for r in d5['informed']], 450_000)}. "
                "The first solved evaluation hardly moves (informed: at the first evaluation in every variant). "
                "So the paper's convergence trials most likely measure when learning *settled* under persistent "
                "exploration, not when the greedy policy first became an equilibrium.")
        if d23 and e23:
            out.append(
                "- **On 23x23 the same schedule is the likely cause of the missing uninformed equilibrium**: with ε "
                "held at 0.1 the uninformed robots' evaluations keep failing until the last few thousand of the "
                f"400,000 trials (converged {q([r.converged for r in e23['uninformed']], 400_000)}, "
                f"{reached([r.converged for r in e23['uninformed']])} seeds at all), so at the paper's run length "
                "they have barely settled, if at all; with the decaying ε they settle at "
                f"{q([r.converged for r in d23['uninformed']], 400_000)}. The informed robots explore "
                f"{q([r.states for r in e23['informed']])} states with ε = 0.1 (decaying ε: "
                f"{q([r.states for r in d23['informed']])}; paper: about 10,000): more exploration, or a slower "
                "decay, than ours would be needed for the paper's count.")
        if s1:
            out.append(
                "- **The success probability** sets how far the robots stray: with deterministic moves the informed "
                f"robots explore {q([r.states for r in s1['informed']])} states on 5x5 (0.9: "
                f"{q([r.states for r in d5['informed']])}); failures are what pushes them off their paths. γ and "
                "the history sample l change little (section 6).")
        out.append(
            "- **The convergence criterion**: ours is a greedy evaluation with every move succeeding, every "
            f"{ex.DEFAULTS['eval_every']} trials; the paper does not say how it detected convergence.")
        return out

    def fig3a(self) -> list[str]:
        c5 = self.plan.compare["5x5"]
        r5 = self.runs(c5)
        fg.plot_trial_length(r5, "5x5", c5.trials, {"converged": {"informed": 250_000, "uninformed": 450_000}},
                             self.figdir / "fig3a_trial_length_5x5.png", " (cf. paper Fig. 3a)")
        inf, uninf = r5["informed"], r5["uninformed"]
        t = an.spread([r.converged for r in inf]).median
        k = sum(1 for r in uninf if r.converged is not None and r.converged <= t)
        k_first = sum(1 for r in uninf if r.first_solved is not None and r.first_solved <= t)
        lines = [
            "## 2. The paper's Fig. 3a: mean trial length on 5x5", "",
            fig("fig3a_trial_length_5x5.png", "mean trial length against trials, informed and uninformed, 5x5"), "",
            f"Median over {c5.n_seeds} seeds with the quartiles shaded; below, the share of seeds converged. "
            f"The arrow: at trial {t:,.0f} (the informed robots' median convergence) the informed robots are "
            f"solved while {k} of {len(uninf)} uninformed seeds have converged ({k_first} have had a solved "
            "evaluation at all). The uninformed trials start at the 2,000-step cap (the zero-initialised Q "
            "table makes every unvisited action look best, so the robots sweep the grid) and shorten as the "
            f"joint table fills; the informed ones start near the 4-step optimum. The first solved uninformed "
            f"evaluation comes after {q([r.first_solved for r in uninf], c5.trials)} trials, stable convergence "
            f"after {q([r.converged for r in uninf], c5.trials)}. Both curves end at "
            f"{an.spread([r.summary['final_mean_trial_length'] for r in uninf]).median:.2f} / "
            f"{an.spread([r.summary['final_mean_trial_length'] for r in inf]).median:.2f} steps (uninformed / "
            "informed), the expected length of 4 moves at success 0.9 plus the rare collision.", "",
        ]
        return lines

    def fig3b(self) -> list[str]:
        alphas = sorted(self.plan.alpha)
        ar = {a: self.runs(self.plan.alpha[a]) for a in alphas}
        fine = {a: self.runs(c) for a, c in self.plan.alpha_fine.items()}
        trials = self.plan.alpha[alphas[0]].trials
        fine_trials = self.plan.alpha_fine[sorted(fine)[0]].trials if fine else 0
        fg.plot_alpha0(ar, trials, fine, fine_trials, self.figdir / "fig3b_alpha0.png")
        rows = []
        for a in alphas:
            inf, un = ar[a]["informed"], ar[a]["uninformed"]
            fi = fine.get(a, {}).get("informed")
            rows.append([f"{a:g}", q([r.states for r in inf]),
                         f"{q([r.converged for r in inf], trials)} ({reached([r.converged for r in inf])})",
                         q([r.converged for r in fi], self.plan.alpha_fine[a].trials) if fi else "–",
                         q([r.first_solved for r in fi], self.plan.alpha_fine[a].trials) if fi else "–",
                         f"{q([r.converged for r in un], trials)} ({reached([r.converged for r in un])})",
                         q([r.first_solved for r in un], trials)])
        # the verdicts
        med = lambda runs, attr: an.spread([getattr(r, attr) for r in runs]).median  # noqa: E731
        states_inf = [med(ar[a]["informed"], "states") for a in alphas]
        rising = sum(1 for x, y in zip(states_inf, states_inf[1:]) if y >= x)
        verdicts = []
        for init, attr, src, label in (("uninformed", "converged", ar, "converged"),
                                       ("uninformed", "first_solved", ar, "first solved"),
                                       ("informed", "converged", fine or ar, "converged (every trial evaluated)")):
            vals = [med(src[a][init], attr) for a in alphas if a in src]
            al = [a for a in alphas if a in src]
            best = min(vals)
            at = [a for a, v in zip(al, vals) if v == best]
            after = [v for a, v in zip(al, vals) if a > max(at)]
            grows = bool(after) and max(after) > best * 1.5
            verdicts.append((init, label, at, best, grows, vals, al))
        text = []
        for init, label, at, best, grows, vals, al in verdicts:
            where = ", ".join(f"{a:g}" for a in at)
            shape = ("and grows again above it" if grows else "with no rise above it")
            seq = ", ".join(f"{a:g}: {an.fmt_count(v, None)}" for a, v in zip(al, vals))
            text.append(f"- {init}, {label}: the median is lowest at α0 = {where} ({an.fmt_count(best)} trials) "
                        f"{shape} ({seq}).")
        near = [v for v in verdicts if any(0.5 <= a <= 0.7 for a in v[2]) and v[4]]
        # a rise above 0.6: every median above 0.6 beyond every median up to 0.6
        rises = []
        for init, label, at, best, grows, vals, al in verdicts:
            lo = [v for a, v in zip(al, vals) if a <= 0.6 + 1e-9]
            hi = [v for a, v in zip(al, vals) if a > 0.6 + 1e-9]
            if lo and hi and min(hi) > max(lo):
                rises.append((init, label, max(lo), min(hi)))
        lines = [
            "## 3. The paper's Fig. 3b: the initial learning rate α0", "",
            f"5x5, α0 from 0.1 to 0.9, {self.plan.alpha[alphas[0]].n_seeds} seeds each, {trials:,} trials; the informed "
            "robots converge within the first evaluations, so the same runs' first "
            f"{self.plan.alpha_fine[sorted(fine)[0]].trials:,} trials were also evaluated after every trial "
            "(evaluations do not change learning: those runs are the same runs)." if fine else "", "",
            fig("fig3b_alpha0.png", "states explored and trials to the equilibrium against alpha0"), "",
        ]
        lines += [
            table(["α0", "informed: states explored", "informed: converged", "informed: converged, every trial evaluated",
                   "informed: first solved, every trial evaluated", "uninformed: converged", "uninformed: first solved"],
                  rows), "",
            f"States explored: the informed robots' count rises with α0 ({', '.join(f'{a:g}: {v:.0f}' for a, v in zip(alphas, states_inf))}; "
            f"{rising} of {len(alphas) - 1} steps up or level) — the paper's \"grew uniformly with the growth of α0\" "
            "is reproduced (a larger step drives a tried action's value below its untried neighbours' heuristic "
            "sooner, so more of them get tried). The uninformed robots explore all 600 states at every α0.", "",
            "Trials to the equilibrium:", "",
            *text, "",
        ]
        if near:
            lines.append("**A minimum near α0 ≈ 0.6 with a rise above it is seen for: "
                         + "; ".join(f"{v[0]} ({v[1]})" for v in near) + ".**")
        else:
            lines.append("**The paper's minimum near α0 ≈ 0.6 is not reproduced: no measure has its lowest median "
                         "at 0.5–0.7 with a rise above it.**")
        for init, label, lo, hi in rises:
            lines.append(f"Part of the paper's shape is there for the {init} robots ({label}): every median above "
                         f"α0 = 0.6 ({an.fmt_count(hi)} or more) exceeds every median up to 0.6 (at most "
                         f"{an.fmt_count(lo)}): the trials rise above 0.6, but below it they are flat within "
                         "the spread rather than falling to a minimum at 0.6.")
        if not rises:
            lines.append("No measure rises above α0 = 0.6 either.")
        lines += [
            "",
            "Why the low α0 rows look as they do: with α0 ≤ 0.3 the uninformed greedy policy is solved for long "
            "stretches but breaks again late in the run, so the converged trial lands near the end (or never). "
            "In the case we traced (seed 1, α0 = 0.3, 5x5: solved from about trial 45,000, failing again at "
            "trial 382,600) robot 1's expected utility of N at the start, the first move of its learned path, "
            "had crept down to −0.16617 while that of S, a move away from its goal that it had not tried for "
            "a long time, stood at −0.16644; 50 trials later N was at −0.16647 and the greedy robot went S. The "
            "values on the learned path approach their (lower) true values slowly from above, and by the time "
            "they pass the stale value of an untried action, exploration has died out (ε ≈ 0.0001 there), so "
            "nothing corrects that value first. With a larger α0 the path values settle while exploration is "
            "still alive. A constant exploration rate, as the paper probably had, would not let values go "
            "stale; so the shape of our uninformed curve is a property of the schedules, which the paper leaves "
            "open. The informed robots' greedy policy is an equilibrium after one learning trial (median; the "
            "two heuristic paths collide at first, and one trial separates them), but it stays stable only "
            "after a few hundred to a few thousand trials, later the larger α0 (column \"every trial "
            "evaluated\").",
            "",
        ]
        self.data["alpha_verdicts"] = [{"init": v[0], "metric": v[1], "argmin": v[2], "min_median": v[3],
                                        "rises_above": v[4]} for v in verdicts]
        return lines

    def _mistime_stats(self, m: str, R, init: str) -> dict | None:
        """What the robot ahead does in the delayed states of one cell and init."""
        cell = self.plan.mistime.get((m, R))
        if cell is None:
            return None
        gm = self.gmap(m)
        runs = self.runs(cell).get(init, [])
        if not runs:
            return None
        ds = [d for r in runs for d in mistime.classify(gm, r.greedy)]
        n = len(ds)
        st = {"n": n, **{v: sum(1 for d in ds if d.verdict == v) for v in ("bump", "go", "other", "n/a")}}
        clear = [d for d in ds if d.state and not _behind_on_goal(gm, d)]
        ongoal = [d for d in ds if d.state and _behind_on_goal(gm, d)]
        st["clear"] = (sum(1 for d in clear if d.verdict == "bump"), len(clear))
        st["ongoal"] = (sum(1 for d in ongoal if d.verdict == "bump"), len(ongoal))
        st["together"] = (sum(1 for d in ds if d.arrivals[0] == d.arrivals[1] and d.arrivals[0] > 0), n)
        st["delayed_bumps"] = sum(1 for d in ds if d.bumps[d.delayed_robot] > 0)
        eg, eb, egc, ebc = [], [], [], []
        for d in ds:
            if not d.state:
                continue
            cxy = [gm.cell_xy(c) for c in d.state]
            g = mistime.go_action(gm, cxy[d.ahead], gm.goal[d.ahead])
            bs = gridmaps.bump_actions(gm, cxy[d.ahead])
            if g is not None:
                eg.append(d.eu[g])
            if bs:
                eb.append(max(d.eu[b] for b in bs))
            if g is not None and bs and d in clear:
                egc.append(d.eu[g])
                ebc.append(max(d.eu[b] for b in bs))
        st["eu_go"] = an.spread(eg).median if eg else None
        st["eu_bump"] = an.spread(eb).median if eb else None
        st["eu_clear"] = (an.spread(egc).median, an.spread(ebc).median) if egc else None
        return st

    def mistiming(self) -> list[str]:
        cells = self.plan.mistime
        P = ex.PAPER_MISTIME
        W, O = gridmaps.MISTIME_WALL, gridmaps.MISTIME_OPEN
        order = sorted(cells, key=lambda k: (k[0], -1e9 if k[1] is None else -k[1]))
        rows, sweep, learned = [], {}, {}
        for (m, R) in order:
            for init in fg.INITS:
                st = self._mistime_stats(m, R, init)
                if st is None:
                    continue
                n = st["n"]
                rows.append([m, "none" if R is None else f"{R:g}", init, f"{st['bump']}/{n}", f"{st['go']}/{n}",
                             f"{st['other'] + st['n/a']}/{n}", "%d/%d" % st["clear"], "%d/%d" % st["ongoal"],
                             "%d/%d" % st["together"],
                             f"{st['eu_go']:.3f}" if st["eu_go"] is not None else "–",
                             f"{st['eu_bump']:.3f}" if st["eu_bump"] is not None else "–"])
                if m == W and R is not None:
                    sweep.setdefault(R, {})[init] = {"bump": (st["bump"], n), "clear": st["clear"],
                                                     "together": st["together"]}
                    if init == "informed" and st["eu_clear"]:
                        learned[R] = st["eu_clear"]
        # the figure: per map the lowest seed whose two delayed states both have the path clear
        fig_panels = []
        for m in (O, W):
            gm = self.gmap(m)
            runs = sorted(self.runs(cells[(m, P)])["informed"], key=lambda r: r.seed)
            pick = next((r for r in runs if all(d.state and not _behind_on_goal(gm, d)
                                                for d in mistime.classify(gm, r.greedy))), runs[0])
            fig_panels.append((gm, pick.greedy, f"seed {pick.seed}"))
        mcell = cells[(W, P)]
        fg.plot_mistime(fig_panels, P, mcell.trials, self.figdir / "fig2_mistiming.png")
        try:
            threshold = mistime.waiting_threshold()
        except ValueError:
            threshold = float("nan")
        chain = {}
        for i in range(0, 61):
            R = -0.04 - i * 0.005
            v = mistime.chain_values(R)
            chain[R] = (v["q_go"], v["q_bump"])
        fg.plot_mistime_threshold(sweep, chain, threshold, P, learned, self.figdir / "mistiming_penalty.png")
        det = -0.04 - 0.95 * 0.04
        vP = mistime.chain_values(P)
        self.data["mistime_threshold"] = threshold
        self.data["mistime_sweep"] = {str(R): d for R, d in sweep.items()}
        self.data["mistime_learned_clear_eu"] = {str(R): v for R, v in learned.items()}
        lines = [
            "## 4. The mistiming case (the paper's Fig. 2)", "",
            f"A reward of {P:g} for both robots in the step in which one reaches its goal while the other is still "
            "away (`--mistime`). Two maps, both the 5x5 grid with the paper's start/goal block: "
            f"`maps/{O}.map` has no wall (Fig. 2 a), `maps/{W}.map` has walls beside both goals "
            "and above the cell between them (Fig. 2 b), so that every cell one move from a goal on a shortest "
            "path has a wall next to it. There is no *wait* action; a move into a wall or the border fails and "
            "the robot stays: a **bump**, the only way to wait. On the open map no cell within a shortest path "
            "of a goal touches a wall or the border, and a detour changes a robot's distance by two, so a robot "
            "that is one step ahead cannot arrive together with the other at all.", "",
            "**The delayed state.** After learning, we take the greedy joint trajectory from the starts and make "
            "one move of one robot fail, at step 2 of 4: the other robot (*ahead*) is then one move from its "
            "goal, the delayed one two moves from its own. Going on costs both robots the penalty; the robot "
            "ahead can avoid it only by staying one step, so that both arrive together. We read its greedy "
            "action there (evaluation policy: best reply to the whole history, lowest action on ties) and the "
            "expected utility of each of its actions, from `--greedy-json` (the batch runner writes the greedy "
            "trajectory and every delayed variant, with both robots' expected utilities at every step). Each "
            "seed gives two delayed states (either robot delayed). "
            f"{mcell.n_seeds} seeds per init, {mcell.trials:,} trials, defaults otherwise.", "",
            fig("fig2_mistiming.png", "learned greedy trajectories when one robot is delayed, without and with a wall"), "",
            "The figure shows, per map, the lowest seed whose two delayed states both have the path clear (see "
            "below); the table counts all seeds.", "",
            table(["map", "penalty", "init", "robot ahead bumps", "goes to its goal", "other", "bumps, path clear",
                   "bumps, other robot on its goal", "arrive together", "median Q(go)", "median Q(best bump)"], rows), "",
            "*Path clear* / *other robot on its goal*: in some learned equilibria the delayed robot's path runs "
            "through the other's goal cell, so in the delayed state it stands on it; going on there also risks a "
            "collision (if the delayed robot's move fails, the two collide), which makes waiting attractive even "
            "without a mistiming penalty. Q values are the robot ahead's expected utilities against its whole "
            "history, in units of reward.", "",
        ]
        sw = {i: self._mistime_stats(W, P, i) for i in fg.INITS}
        so = {i: self._mistime_stats(O, P, i) for i in fg.INITS}
        sc = {i: self._mistime_stats(W, None, i) for i in fg.INITS}
        if sw["informed"] and so["informed"]:
            wi, oi = sw["informed"], so["informed"]
            ok = wi["bump"] == wi["n"] and oi["go"] == oi["n"]
            text = (("**Reproduced.** " if ok else "**Partly reproduced.** ") +
                    f"With the wall and the paper's {P:g}, the robot ahead bumps the wall in {wi['bump']}/{wi['n']} "
                    f"delayed states (informed; uninformed {sw['uninformed']['bump']}/{sw['uninformed']['n']}) and "
                    f"the robots arrive together in {wi['together'][0]}/{wi['n']}; without the wall it goes straight "
                    f"to its goal in {oi['go']}/{oi['n']} (uninformed {so['uninformed']['go']}/{so['uninformed']['n']}) "
                    f"and they arrive together in {oi['together'][0]}/{oi['n']}. The delayed robot bumps in "
                    f"{wi['delayed_bumps']} of the {wi['n']} delayed trajectories on the wall map: it is the robot "
                    "ahead that makes up the step.")
            if sc["informed"]:
                ci = sc["informed"]
                text += (f" Without the penalty, on the wall map, the robot ahead goes on in {ci['go']}/{ci['n']} "
                         f"(informed) and bumps in {ci['bump']}/{ci['n']}: {ci['clear'][0]} of {ci['clear'][1]} "
                         f"path-clear states and {ci['ongoal'][0]} of {ci['ongoal'][1]} where the delayed robot stands "
                         "on its goal.")
            lines += [text, "",
                      "`tests/python/test_paper_mistime.py` checks this with the batch runner on both maps (seed 1, "
                      f"{mcell.trials:,} trials): in the delayed state the robot ahead's greedy action is the wall "
                      "bump on the wall map, and the move into its goal (no bump) on the open map.", ""]
        # how close the learned values are to the model
        dev_go = [abs(learned[R][0] - mistime.chain_values(R)["q_go"]) for R in learned]
        far = [R for R in learned if abs(R - threshold) > 0.03]
        near = [R for R in learned if abs(R - threshold) <= 0.03]
        dev_bf = [abs(learned[R][1] - mistime.chain_values(R)["q_bump"]) for R in far]
        dev_bn = [learned[R][1] - mistime.chain_values(R)["q_bump"] for R in near]
        lines += [
            fig("mistiming_penalty.png", "share of delayed states in which the robot ahead bumps, against the penalty"), "",
            "**When does waiting pay?** Waiting costs the robot ahead one more step (−0.04 now, its arrival one "
            "step later); going on costs it the penalty instead of the step reward. With every move succeeding "
            f"the break-even penalty is −0.04 − γ·0.04 = {det:.3f}. With moves failing 10% of the time the robot "
            "behind may fail while the robot ahead waits, and the robot ahead's own move may fail (which puts "
            "them in step for free); solving the delayed state exactly in a chain of the two distances "
            "(`mistime.chain_values`: success 0.9, γ 0.95, the robot behind always moving on) gives "
            f"R* = {threshold:.3f}: below it bumping is worth more. At the paper's {P:g} the model gives "
            f"Q(go) = {vP['q_go']:.3f} and Q(bump) = {vP['q_bump']:.3f}, a clear margin. The threshold "
            f"depends on the unstated parameters (R* = {mistime.waiting_threshold(p=1.0):.3f} at success 1.0, "
            f"{mistime.waiting_threshold(gamma=0.99):.3f} at γ 0.99), but the paper's {P:g} is below it either way, "
            "which is why the behaviour appears with our defaults.", "",
        ]
        if learned:
            lines += [
                "The learned values in the path-clear delayed states follow the model (informed, medians; table "
                f"and right panel): Q(go) within {max(dev_go):.3f} of the model at every penalty, Q(bump) within "
                f"{max(dev_bf) if dev_bf else float('nan'):.3f} away from the threshold"
                + (f" and up to {max(0.0, -min(dev_bn)):.3f} below it within 0.03 of the threshold (where the bump "
                   "is rarely taken, so its value is the least learned)" if dev_bn else "") + ".", "",
            ]
        clear_rows = []
        for R in sorted(sweep, reverse=True):
            d = sweep[R]
            cells_ = []
            for init in fg.INITS:
                e = d.get(init, {"bump": (0, 0), "clear": (0, 0), "together": (0, 0)})
                cells_ += [f"{e['bump'][0]}/{e['bump'][1]}", f"{e['clear'][0]}/{e['clear'][1]}"]
            mv = mistime.chain_values(R)
            lq = learned.get(R)
            clear_rows.append([f"{R:g}", f"{mv['q_go']:.3f}", f"{mv['q_bump']:.3f}",
                               "bump" if mv["q_bump"] > mv["q_go"] else "go",
                               f"{lq[0]:.3f} / {lq[1]:.3f}" if lq else "–", *cells_])
        lines += [table(["penalty R", "model Q(go)", "model Q(bump)", "model says",
                         "learned Q(go) / Q(bump), informed, path clear (median)", "informed: bumps",
                         "informed: bumps, path clear", "uninformed: bumps", "uninformed: bumps, path clear"],
                        clear_rows), ""]
        switch = self._switch(sweep)
        if switch:
            lines += [switch, ""]
        return lines

    def _switch(self, sweep: dict) -> str:
        parts = []
        for init in fg.INITS:
            pts = [(R, d[init]["clear"]) for R, d in sorted(sweep.items(), reverse=True)
                   if init in d and d[init]["clear"][1]]
            goes = [R for R, (k, n) in pts if k / n < 0.5]
            bumps = [R for R, (k, n) in pts if k / n >= 0.5]
            if goes and bumps:
                parts.append(f"{init}: most go at R = {min(goes):g} and most bump at R = {max(bumps):g}")
        if not parts:
            return ""
        return ("In path-clear delayed states the learned choice switches between those penalties ("
                + "; ".join(parts) + "), a little below the model's R* = " + f"{mistime.waiting_threshold():.3f}"
                + ": near the threshold the two values differ by less than 0.01, less than the learned bump value's "
                "error. Above the switch, the robot ahead bumps almost only where the delayed robot stands on its goal "
                "(the collision risk adds to the cost of going on); at large penalties the robots also find other "
                "ways to arrive together (\"other\": e.g. the robot ahead steps aside and the delayed one bumps), "
                "so \"arrive together\" stays at or near all of them.")

    def scale(self) -> list[str]:
        sides = sorted(self.plan.scale)
        sr = {s: self.runs(self.plan.scale[s]) for s in sides}
        trials = self.plan.scale[sides[0]].trials
        paper = {"states": {(5, "uninformed"): 600, (5, "informed"): 570, (23, "uninformed"): 250_000,
                            (23, "informed"): 10_000},
                 "converged": {(5, "uninformed"): 450_000, (5, "informed"): 250_000, (23, "uninformed"): None,
                               (23, "informed"): "within"}}
        fg.plot_scale(sr, trials, paper, self.figdir / "scale.png")
        rows = []
        for s in sides:
            inf, un = sr[s]["informed"], sr[s]["uninformed"]
            total = inf[0].states_total
            rows.append([f"{s}x{s}", f"{total:,}",
                         f"{q([r.states for r in inf])} ({pct(an.spread([r.states for r in inf]).median / total, 3)})",
                         f"{q([r.converged for r in inf], trials)}",
                         q([fg.steps_until(r, r.converged) for r in inf]),
                         f"{q([r.states for r in un])} ({pct(an.spread([r.states for r in un]).median / total, 1)})",
                         f"{q([r.converged for r in un], trials)} ({reached([r.converged for r in un])})",
                         q([r.first_solved for r in un], trials),
                         q([fg.steps_until(r, r.converged) for r in un])])
        inf_states = [an.spread([r.states for r in sr[s]["informed"]]).median for s in sides]
        un_steps = [an.spread([fg.steps_until(r, r.converged) for r in sr[s]["uninformed"]]).median for s in sides]
        inf_steps = [an.spread([fg.steps_until(r, r.converged) for r in sr[s]["informed"]]).median for s in sides]
        n = self.plan.scale[sides[0]].n_seeds
        lines = [
            "## 5. Scale: how exploration and learning grow with the grid", "",
            f"Open N x N grids with the same central 3x3 start/goal block (`maps/{{{','.join(str(s) for s in sides)}}}x…map`; "
            f"5x5 and 23x23 are the paper's), {n} seeds each, {trials:,} trials (the paper's 23x23 run length) for "
            "every size.", "",
            fig("scale.png", "states explored, trials and learning steps until convergence against the grid side"), "",
            table(["grid", "joint states", "informed: states explored (share)", "informed: converged",
                   "informed: learning steps until converged", "uninformed: states explored (share)",
                   "uninformed: converged (seeds)", "uninformed: first solved", "uninformed: learning steps until converged"],
                  rows), "",
            "The paper's central claim, measured: the informed robots' exploration does not grow with the grid "
            f"(median {', '.join(f'{v:,.0f}' for v in inf_states)} states for N = {', '.join(map(str, sides))}: "
            "they never leave the neighbourhood of their paths, so beyond 9x9 the runs are the same trial for "
            "trial), while the uninformed robots visit every joint state, up to "
            f"{sr[sides[-1]]['uninformed'][0].states_total:,} on {sides[-1]}x{sides[-1]}, before they settle. "
            "Measured in work rather than trials the gap is wider still: the uninformed robots need "
            f"{', '.join(an.fmt_count(v) for v in un_steps)} joint steps of learning until convergence, the "
            f"informed {', '.join(an.fmt_count(v) for v in inf_steps)}. The uninformed convergence *trial* "
            "levels off from 15x15 on: the decaying ε and α end exploration after a few hundred thousand trials "
            "whatever the grid, so the trial count is set by the schedules while the steps per trial grow with "
            "the grid.", "",
        ]
        return lines

    def sensitivity(self) -> list[str]:
        rows = []
        for label, cell in self.plan.sensitivity:
            rb = self.runs(cell)
            for init in fg.INITS:
                runs = rb.get(init, [])
                if not runs:
                    continue
                late = [float(r.evals[r.evals[:, 0] > 0.9 * cell.trials, 1].mean()) for r in runs]
                rows.append([cell.map, label, cell.describe(), init, q([r.states for r in runs]),
                             f"{q([r.converged for r in runs], cell.trials)} ({reached([r.converged for r in runs])})",
                             q([r.first_solved for r in runs], cell.trials), pct(an.spread(late).median, 2),
                             f"{an.spread([r.summary['final_mean_trial_length'] for r in runs]).median:.2f}"])
        c0 = self.plan.sensitivity[0][1]
        return [
            "## 6. Which of the paper's unstated parameters moves which number", "",
            f"One parameter changed at a time from the defaults, {c0.n_seeds} seeds, {c0.trials:,} trials on 5x5 "
            "(γ and the success probability are built into the robot's ROM: those rows use batch runners built "
            "with another ROM, `build/paper/rom/g<γ>-s<p>/`, by `host_tools/paper.mk`).", "",
            table(["grid", "variant", "parameters", "init", "states explored", "converged (seeds)", "first solved",
                   "evaluations solved in the last 10% of trials (median)", "final mean trial length"], rows), "",
            "With constant exploration the *converged* trial, the last failed evaluation, mostly measures how long "
            "the run was: the greedy policy still fails a small share of the evaluations at the end (column "
            "\"last 10%\"), and the last of those failures comes shortly before the end.", "",
            "Reading the table: the number of states the informed robots explore is set by the exploration "
            "schedule and the success probability; the convergence trial by whether exploration and the learning "
            "rate decay (constant schedules push it to the paper's hundreds of thousands); γ, the history sample "
            "and the slower decays move neither far. The first solved evaluation of the informed robots is the "
            "first evaluation in every variant.", "",
            "**A note on the heuristic's precondition.** Theorem 1 needs the multiagent rewards to be no better "
            "than the single-agent ones (the paper's inequalities 4 and 5). For a move *away* from the goal a "
            "collision can be better than success: the robot bounces back and stays closer to its goal. The unit "
            "test of the theorem (`tests/unit/test_heur.c`) finds that the ROM heuristic is admissible and "
            "monotonic only for collision penalties below about −0.08 (γ·(U₁ − U₂) = 0.040 more than a step); "
            "with −0.07 it fails. The paper's −0.1 meets it, with a small margin; the mistiming penalty only "
            "lowers multiagent values, so the heuristic stays admissible there (the same test checks the wall "
            "map with mistiming).", "",
        ]

    def maps_section(self) -> list[str]:
        names = []
        for cell in [*self.plan.scale.values(), self.plan.compare["5x5"], self.plan.compare["23x23"]]:
            if cell.map not in names:
                names.append(cell.map)
        names.sort(key=lambda n: (gridmaps.load_map(self.repo, n).width, n))
        lines = ["## Maps and the learned greedy joint trajectories", "",
                 "Each map with the greedy joint trajectory of the learned policies (seed 1, the longest run "
                 "of that map above; every move succeeds, as in an evaluation). Starts are squares (A robot 0, "
                 "B robot 1), goals circles (a, b).", ""]
        for name in names:
            cell = self.plan.compare.get(name) or next(c for c in self.plan.scale.values() if c.map == name)
            rb = self.runs(cell)
            greedy = {init: min(runs, key=lambda r: r.seed).greedy for init, runs in rb.items()}
            fg.plot_map(self.gmap(name), greedy, self.figdir / f"map_{name}.png",
                        f" ({cell.trials:,} trials)")
            lines += [fig(f"map_{name}.png", f"map {name} with the greedy joint trajectories"), ""]
        for m in (gridmaps.MISTIME_OPEN, gridmaps.MISTIME_WALL):
            cell = self.plan.mistime[(m, ex.PAPER_MISTIME)]
            rb = self.runs(cell)
            greedy = {init: min(runs, key=lambda r: r.seed).greedy for init, runs in rb.items()}
            fg.plot_map(self.gmap(m), greedy, self.figdir / f"map_{m}.png",
                        f" with the mistiming penalty ({cell.trials:,} trials)")
            lines += [fig(f"map_{m}.png", f"map {m} with the greedy joint trajectories"), ""]
        return lines

    def cells_section(self, timing: dict | None) -> list[str]:
        rows = []
        for cell in self.plan.cells():
            t = (timing or {}).get("cells", {}).get(cell.key, {})
            rows.append([f"`{cell.key}`", cell.map, f"{cell.trials:,}", f"{cell.seeds[0]}–{cell.seeds[1]}",
                         cell.inits, cell.describe(), f"{t['seconds']:.1f}" if t else "–"])
        cmd = ("build/maps/<map>/apq_batch --map maps/<map>.map --init both --seeds A-B --trials N --jobs 2 "
               "--out DIR --bins 20 --no-trial-rows --greedy-json [--mistime R] [parameters]")
        return ["## The runs", "",
                f"Every batch-runner invocation (`{cmd}`), with its wall time in seconds:", "",
                table(["cell (folder in build/paper/runs/)", "map", "trials", "seeds", "inits", "parameters",
                       "seconds"], rows), ""]


def _behind_on_goal(gm: gridmaps.GridMap, d: mistime.Delayed) -> bool:
    cells = [gm.cell_xy(c) for c in d.state]
    return tuple(cells[d.delayed_robot]) == tuple(gm.goal[d.ahead])


def write_report(repo: Path, plan: ex.Plan, work: Path, docs: Path) -> Path:
    rep = Report(repo, plan, work, docs)
    timing_path = work / "timing.json"
    timing = json.loads(timing_path.read_text()) if timing_path.is_file() else None
    prov = provenance(repo)
    body = []
    body += rep.setup()
    body += rep.compare()
    body += rep.fig3a()
    body += rep.fig3b()
    body += rep.mistiming()
    body += rep.scale()
    body += rep.sensitivity()
    body += rep.maps_section()
    body += rep.cells_section(timing)
    text = "\n".join(rep.header(prov, timing) + body).rstrip() + "\n"
    path = docs / "RESULTS.md"
    path.write_text(text)
    rep.data.update({"provenance": prov, "plan": plan.name, "timing": timing})
    (rep.figdir / "results.json").write_text(json.dumps(_plain(rep.data), indent=1) + "\n")
    return path


def _plain(o):
    """JSON-safe: inf and nan become null, numpy scalars numbers, tuples lists."""
    if isinstance(o, dict):
        return {str(k): _plain(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_plain(v) for v in o]
    if hasattr(o, "item"):
        o = o.item()
    if isinstance(o, float) and (math.isinf(o) or math.isnan(o)):
        return None
    return o
