"""docs/RESULTS.md's prose follows the runs: no result is written into the
report's code. Each section is rendered from synthetic runs (the full plan
with every trial count divided by 100, and made-up results); rendered from
two such sets with different results, every number that stays the same in
the prose must be a parameter of the plan, a number of the paper
(paper/reference.py), a property of a map, or computed from those. A
result written in as a literal stays the same in both and fails.

Also: the recorded trace of section 3 still holds, and the report's copy
of the C unit test's counter-example agrees with it."""
from __future__ import annotations

import dataclasses
import difflib
import functools
import json
import math
import re
import subprocess
import zlib

import numpy as np
import pytest

from conftest import REPO
from apq_tools.paper import experiments as ex
from apq_tools.paper import figures as fg
from apq_tools.paper import gridmaps, mistime
from apq_tools.paper import reference as ref
from apq_tools.paper import report
from apq_tools.paper.report import (s1_compare, s2_fig3a, s3_fig3b, s4_mistiming, s5_scale, s6_sensitivity,
                                    s7_coordination, s8_robots, s9_maps)

pytestmark = pytest.mark.sanitize_skip(reason="the report's Python on synthetic runs; its one batch run (the recorded "
                                                   "trace, 5x5) is one the integration tests make")

SHRINK = 100


@functools.lru_cache(maxsize=1)
def small_plan() -> ex.Plan:
    """The full plan with every trial count divided by SHRINK (the same cells otherwise), at least
    1,000 (the 63x63 uninformed cell's 2,000: the synthetic runs want a few evaluations)."""
    full = ex.full_plan()
    c = lambda cell: dataclasses.replace(cell, trials=max(cell.trials // SHRINK, 1000))  # noqa: E731
    return ex.Plan("full", {k: c(v) for k, v in full.compare.items()}, {k: c(v) for k, v in full.alpha.items()},
                   {k: c(v) for k, v in full.alpha_fine.items()}, {k: c(v) for k, v in full.scale.items()},
                   {k: c(v) for k, v in full.mistime.items()}, [(label, c(v)) for label, v in full.sensitivity],
                   {k: c(v) for k, v in full.scale_sparse.items()}, {k: c(v) for k, v in full.scale_overflow.items()},
                   {k: c(v) for k, v in full.coordination.items()}, {k: c(v) for k, v in full.robots.items()})


# ---- synthetic runs ----------------------------------------------------------------------------------------

def _rng(*key) -> np.random.Generator:
    return np.random.default_rng(zlib.crc32(repr(key).encode()))


def synthetic_total(map_name: str, salt: int) -> int:
    """Not the map's real count, and different for each salt."""
    return gridmaps.load_map(REPO, map_name).states_total() + 7 * salt + 1


def _mistime_stats(cell: ex.Cell, init: str, salt: int) -> dict:
    """Made-up counts of the delayed states, shaped like the real ones (the robot ahead bumps more the
    larger the penalty, and only with a wall); every count moves with the salt."""
    rng = _rng("mistime", cell.key, init)
    n = 2 * cell.n_seeds
    wall = cell.map == gridmaps.MISTIME_WALL
    R = cell.mistime if cell.mistime is not None else ex.ROM_DEFAULT["reward_step"]
    share = 0.0 if not wall else min(1.0, max(0.0, (-R - 0.05) * 15))
    if wall and R == ex.PAPER_MISTIME:
        bump = n if salt == 1 else n - 2
    else:
        bump = 0 if not wall else max(salt, min(n - 6, int(share * n) - 3) + salt)
    other = 1 if wall and R < -0.15 else 0
    clear_n = n // 2 + salt
    clear_k = min(bump, clear_n, max(0, bump - n // 2 + salt)) if R < -0.1 else 0
    v = mistime.chain_values(R)
    go_eu = v["q_go"] + abs(rng.normal(0, 0.0003)) + 0.001 * salt
    bump_eu = v["q_bump"] - abs(rng.normal(0, 0.0003)) - 0.001 * salt
    return {"n": n, "bump": bump, "go": n - bump - other, "other": other, "n/a": 0,
            "clear": (clear_k, clear_n), "ongoal": (bump - clear_k, n - clear_n),
            "together": (min(n, bump + other), n), "delayed_bumps": salt - 1,
            "eu_go": go_eu, "eu_bump": bump_eu if wall else None, "eu_clear": (go_eu, bump_eu) if wall else None}


def _between(rng: np.random.Generator, lo: int, hi: int) -> int:
    return int(rng.integers(lo, hi)) if hi > lo else lo


def _late(cell: ex.Cell) -> bool:
    """Cells whose convergence comes late in the real runs: constant schedules, small alpha0 (uninformed)."""
    return cell.param("epsilon_decay") == 0 or cell.param("alpha_decay") == 0


def synthetic_store(cell: ex.Cell, states: int, learning_steps: float, salt: int) -> list[dict]:
    """Made-up Q store accounts of both robots: the dense table of every joint state, or a sparse one of
    a few hundred slots that the uninformed robots fill and overflow; every number moves with the salt."""
    m = gridmaps.load_map(REPO, cell.map)
    n = len(m.start)
    if cell.store == "values-big" or n > 2:
        # the N-robot learner's value store: a fixed table, the big one or the default one
        cap = 65536 + 1024 * salt if cell.store == "values-big" else 2048 * salt
        vcap = 16 * cap
        use = min(cap, states - salt)
        one = {"kind": "values", "capacity": cap, "used": use,
               "skipped_updates": 0 if use < cap else int(learning_steps * (0.5 + 0.01 * salt)),
               "agent_bytes": s8_robots.state_bytes(n, m.width * m.height) * cap + 8 * vcap + 88,
               "value_capacity": vcap, "values_used": min(vcap, 9 * use)}
        return [dict(one) for _ in range(n)]
    if cell.store == "dense":
        cap = (m.width * m.height) ** 2
        one = {"kind": "dense", "capacity": cap, "used": states - salt, "skipped_updates": 0,
               "agent_bytes": m.dense_agent_bytes() + 8 * salt}
    else:
        cap = 256 * (1 + salt)
        use = min(cap, states - salt)
        one = {"kind": "sparse", "capacity": cap, "used": use,
               "skipped_updates": 0 if use < cap else int(learning_steps * (0.9 + 0.01 * salt)),
               "agent_bytes": 71 * cap + 80 + 8 * salt}
    return [dict(one), dict(one)]


def synthetic_runs(cell: ex.Cell, salt: int) -> list[ex.Run]:
    """Made-up runs of a cell, shaped like the real ones so that the report takes the same branches; the
    draws depend on the cell, init and seed, and the salt moves every result (joint states, convergence,
    first solved evaluation, trial lengths), so two salts share no result."""
    total = synthetic_total(cell.map, salt)
    ev = cell.param("eval_every")
    after = np.arange(ev, cell.trials + 1, ev, dtype=float)
    if after[-1] != cell.trials:
        after = np.append(after, cell.trials)
    last = np.unique(np.round(np.logspace(0, math.log10(cell.trials), 40)))
    first = np.concatenate([[1], last[:-1] + 1])
    col = {name: i for i, name in enumerate(ex.BIN_COLUMNS)}
    side = int(cell.map.split("x")[0]) if cell.map[0].isdigit() and "mistime" not in cell.map else 0
    default = not cell.options and cell.rom_variant is None
    runs = []
    inits = ("informed", "uninformed") if cell.inits == "both" else (cell.inits,)
    for init in inits:
        for seed in range(cell.seeds[0], cell.seeds[1] + 1):
            informed = init == "informed"
            # informed runs do not depend on the grid from 9x9 on (they stay near their paths)
            rng = _rng(init, seed, cell.options, cell.rom_variant, cell.trials, side >= 9 and informed or cell.map)
            k = len(after)
            if informed:
                states = int(rng.integers(200, 260)) + 3 * salt
                if cell.param("epsilon_decay") == 0 and side >= 9:
                    states = int(rng.integers(900, 1000)) + 3 * salt
                elif cell.param("epsilon_decay") == 0:
                    states = int(total * rng.uniform(0.82, 0.9) if cell.param("epsilon0") == 0.1 else
                                 total * rng.uniform(0.95, 0.98)) + 3 * salt
                elif cell.success == 1.0:
                    states = int(rng.integers(110, 150)) + 3 * salt
                f = 0
                c = 0 if rng.random() < 0.7 and not _late(cell) else int(rng.integers(0, max(1, k // 20)))
                if _late(cell):
                    c = _between(rng, int(0.75 * k), k - 4)
            else:
                states = total - (0 if salt % 2 else 1 + seed % 3)
                f = int(rng.integers(k // 50, max(k // 50 + 1, k // 10)))
                if side and cell in small_plan().scale.values():
                    # the uninformed convergence trial levels off from 15x15 (salt 1) or 23x23 (salt 2) on
                    span = {5: 0.05, 9: 0.3, 15: 0.65 if salt % 2 else 0.35}.get(side, 0.65)
                    c = int(k * rng.uniform(span, span * 1.1))
                else:
                    c = int(rng.integers(f, max(f + 1, k // 4)))
                if _late(cell) or cell.param("alpha0") <= 0.3:
                    c = _between(rng, int(0.92 * k), k - 4)
            c = min(max(c, f), k - 4)
            base = np.ones(k)   # the evaluations of salt 0: unsolved before f, mixed up to c, then solved
            base[:f] = 0
            if c > f:
                base[f:c] = rng.random(c - f) < 0.9
                base[c - 1] = 0
            solved = np.concatenate([np.zeros(salt), base[:k - salt]])   # each salt: one evaluation later
            never = rng.random() < 0.1 * salt and (_late(cell) or not informed) and not default
            if never:
                solved[-1] = 0
            conv = None if never else int(after[min(k - 1, (c if c > f else f) + salt)])
            evals = np.zeros((k, 6))
            evals[:, 0], evals[:, 1] = after, solved
            start = float(rng.uniform(5, 7.5) if informed else rng.uniform(40, 120) * max(1, side - 4))
            start *= 1 + 0.1 * salt
            mean = 4.5 + (start - 4.5) * np.exp(-last / float(cell.trials / 20))
            count = last - first + 1
            bins = np.zeros((len(last), len(ex.BIN_COLUMNS)))
            bins[:, col["first_trial"]], bins[:, col["last_trial"]], bins[:, col["trials"]] = first, last, count
            bins[:, col["mean_steps"]] = mean
            bins[:, col["learning_steps"]] = np.cumsum(mean * count) * (1 + 0.01 * salt)
            bins[:, col["states_explored"]] = np.minimum(states, np.linspace(1, states, len(last)))
            gm = gridmaps.load_map(REPO, cell.map)
            solo = [gridmaps.distances(gm, tuple(gm.goal[r]))[tuple(gm.start[r])] for r in range(len(gm.start))]
            final = bool(solved[-1])
            optimal = {"sum": sum(solo), "makespan": max(solo), "eval_cap": 4 * max(solo), "shortest": solo,
                       "final_arrival": solo if final else [solo[0], None], "final_arrival_sum": sum(solo) if final
                       else None, "final_optimal": final}
            nash = {"checked": k, "equilibria": max(0, int(solved.sum()) - 2 * salt), "final": final,
                    "final_best_response": solo}
            summary = {"init": init, "seed": seed, "converged_trial": conv, "optimal": optimal, "nash": nash,
                       "states_explored": states, "states_total": total,
                       "final_mean_trial_length": float(mean[-1] + rng.uniform(0, 0.5) + 0.05 * salt),
                       "steps_total": int(bins[-1, col["learning_steps"]]), "q_checksums": ["0", "0"],
                       "wall_seconds": 0.1, "params": {"history_len": 8 - 2 * (salt % 2)},
                       "store": synthetic_store(cell, states, bins[-1, col["learning_steps"]], salt)}
            greedy = {"seed": seed}
            if cell.map in (gridmaps.MISTIME_OPEN, gridmaps.MISTIME_WALL):
                greedy["stats"] = _mistime_stats(cell, init, salt)
            if cell in small_plan().robots.values():
                # more robots: more states (informed), each a robot more; N q_checksums, evaluations
                nr = len(gm.start)
                if informed:
                    states = states * (5 + 2 * salt) ** (nr - 2) + salt * nr
                elif nr > 2 and (seed + salt) % 3 == 0:
                    summary["converged_trial"] = None
                summary.update(states_explored=states, q_checksums=["0"] * nr, evaluations=k,
                               evaluations_solved=int(solved.sum()),
                               store=synthetic_store(cell, states, bins[-1, col["learning_steps"]], salt))
                bins[:, col["states_explored"]] = np.minimum(states, np.linspace(1, states, len(last)))
                if nr > 2:
                    optimal.update(sum=None, makespan=None)
            runs.append(ex.Run(init, seed, summary, bins, evals, greedy))
    if cell.stochastic:
        for r in runs:
            synthetic_stochastic(cell, r, salt)
    return runs


def synthetic_stochastic(cell: ex.Cell, run: ex.Run, salt: int) -> None:
    """Made-up stochastic verdicts of a run of a map where the robots must coordinate: the joint optimum
    exceeds the solo paths; the regret is mostly within the tolerance where the evaluation is solved and
    over it where not, with a share of either kind of disagreement that moves with the salt."""
    tol = ex.REGRET_TOLERANCE
    rng = _rng("stochastic", cell.key, run.init, run.seed)
    o = run.summary["optimal"]
    o["sum"] = sum(o["shortest"]) + 2 + salt
    if not o["final_optimal"]:
        o["final_arrival"], o["final_arrival_sum"] = [o["shortest"][0], o["sum"] + salt - o["shortest"][0]], o["sum"] + salt
    solved = run.evals[:, 1] == 1
    k = len(solved)
    regret = np.where(solved, rng.uniform(0.1, 0.9, k), rng.uniform(1.5, 8, k)) * tol
    flip = rng.random(k) < 0.1 * salt
    flip[-1] = rng.random() < 0.3 * salt
    regret[flip] = np.where(solved[flip], (3 + salt) * tol, tol / (2 + salt))
    within = regret <= tol
    conv = None
    if within[-1]:
        bad = np.nonzero(~within)[0]
        conv = int(run.evals[bad[-1] + 1 if len(bad) else 0, 0])
    eps = rng.uniform(0, 2 * tol, (k, 2)) + 0.0001 * salt
    v_opt = -0.5 - 0.01 * salt - 0.001 * len(cell.map)
    run.stoch = np.column_stack([run.evals[:, 0], regret, eps, v_opt - regret])
    run.summary["stochastic"] = {
        "v_opt": v_opt, "solver": "search", "tolerance": tol, "regret": float(regret[-1]),
        "v_policy": {"per_robot": [v_opt / 2, v_opt / 2 - regret[-1]], "sum": v_opt - float(regret[-1])},
        "nash_epsilon": [float(e) for e in eps[-1]], "method": "exact", "ci95": None, "converged_trial": conv,
        "evaluations_within_tolerance": int(within.sum())}


@pytest.fixture
def no_figures(monkeypatch):
    """The sections' figures are not drawn; the delayed states come from the synthetic runs."""
    for name in dir(fg):
        if name.startswith("plot_"):
            monkeypatch.setattr(fg, name, lambda *a, **k: None)
    monkeypatch.setattr(mistime, "delayed_stats", lambda m, runs: runs[0].greedy["stats"])
    monkeypatch.setattr(mistime, "figure_run", lambda m, runs: runs[0])


def render(tmp_path, salt: int, sections=None) -> str:
    ctx = report.Context(REPO, small_plan(), tmp_path / "work", tmp_path / f"docs{salt}",
                         load=lambda work, cell: synthetic_runs(cell, salt))
    ctx.timing = {"jobs": 2, "cells": {}}
    lines = []
    for s in sections or report.SECTIONS:
        lines += s.render(ctx)
    return "\n".join(lines)


# ---- the numbers of the prose ------------------------------------------------------------------------------

_NUMBER = re.compile(r"(?<![\w.−-])[−-]?\d[\d,]*(?:\.\d+)?(?![\w])")
_TOKEN = re.compile(r"(?<![\w.−-])[−-]?\d[\d,]*(?:\.\d+)?(?![\w])|\w+|[^\w\s]")


_REFS = re.compile(r"\b(?:section|Fig\.|Theorem|inequalities) \d+(?: and \d+)?")


def _prose(text: str) -> list[str]:
    """The lines of prose: no tables, figures, headings; code spans and references to sections,
    figures and the paper's theorem and inequalities dropped."""
    return [_REFS.sub("", re.sub(r"`[^`]*`", "", line)) for line in text.splitlines()
            if line and not line.startswith(("|", "![", "#"))]


def _number(tok: str) -> tuple[float, int] | None:
    if not _NUMBER.fullmatch(tok):
        return None
    tok = tok.replace(",", "").replace("−", "-")
    return float(tok), (len(tok.split(".")[1]) if "." in tok else 0)


def fixed_numbers(a: str, b: str) -> list[tuple[float, int, str]]:
    """Numbers at the same place in the prose of two renderings (value, decimals, the line of a)."""
    out = []
    for la, lb in zip(_prose(a), _prose(b)):
        ta, tb = _TOKEN.findall(la), _TOKEN.findall(lb)
        # align the wording (numbers masked), then compare the numbers that stand at the same place
        mask = lambda toks: ["#" if _number(t) else t for t in toks]  # noqa: E731
        sm = difflib.SequenceMatcher(None, mask(ta), mask(tb), autojunk=False)
        for block in sm.get_matching_blocks():
            for i in range(block.size):
                x, y = ta[block.a + i], tb[block.b + i]
                n = _number(x)
                if n and x == y:
                    out.append((*n, la))
    return out


def allowed_numbers() -> list[float]:
    """What the prose may contain that is not a result: the plan's parameters, the paper's numbers, the
    maps, the report's own thresholds, and what the models compute from the parameters."""
    plan = small_plan()
    vals = {95}                                           # the 95% confidence interval
    vals |= {len(plan.cells()), len(plan.sensitivity), len(plan.alpha), len(plan.alpha) - 1}
    for cell in plan.cells():
        vals |= {cell.trials, *cell.seeds, cell.n_seeds, 2 * cell.n_seeds, cell.gamma, cell.success}
        vals |= {v for _, v in cell.options}
        vals.add(2 * cell.n_seeds * math.ceil(cell.trials / cell.param("eval_every")))  # a cell's evaluations
        if cell.mistime is not None:
            vals.add(cell.mistime)
        m = gridmaps.load_map(REPO, cell.map)
        vals |= {m.width, m.height, m.dense_agent_bytes()}  # what a dense robot of the map needs (apq_types.h)
    vals |= set(ex.DEFAULTS.values()) | set(ex.ROM_DEFAULT.values())
    vals |= {ex.REWARD_COLLISION, ex.REWARD_GOAL, ex.PAPER_MISTIME, ex.BINS_PER_DECADE, 100 * ex.FINAL_SHARE}
    vals |= {ex.REGRET_TOLERANCE, s8_robots.KIB64 // 1024, s8_robots.KIB64, 100 * s8_robots.SHARE_FLOOR}
    # section 8: a family's runs of one init (robot counts x seeds), how its maps' joint spaces grow
    vals |= {len(ex.ROBOT_COUNTS) * plan.robots[next(iter(plan.robots))].n_seeds}
    for fam, pattern in ex.ROBOT_FAMILIES.items():
        tot = [gridmaps.load_map(REPO, pattern.format(n=n)).states_total() for n in ex.ROBOT_COUNTS]
        vals |= {b / a for a, b in zip(tot, tot[1:])}
    vals |= set(ex.ALPHA0S) | set(ex.MISTIME_SWEEP)
    for o in ref.OUTCOMES.values():
        vals |= {o.states, o.trials, o.converged or 0}
    vals |= set(ref.JOINT_STATES.values()) | set(ref.ALPHA0_RANGE) | set(ref.REWARDS.values())
    vals |= {ref.ALPHA0_BEST, ref.ALPHA0_BEST - s3_fig3b.NEAR, ref.ALPHA0_BEST + s3_fig3b.NEAR}
    for name in {c.map for c in plan.cells()}:            # the maps: shortest paths, "at step k - 2 of k", robots
        m = gridmaps.load_map(REPO, name)
        k = max(gridmaps.distances(m, tuple(m.goal[r]))[tuple(m.start[r])] for r in range(len(m.start)))
        vals |= {k, k - 2, len(m.start)}
    vals |= {s4_mistiming.NEAR_THRESHOLD, s4_mistiming.CLOSE, s1_compare.LONG_TRIAL,
             s6_sensitivity.HEUR_COUNTEREXAMPLE}
    # computed from the parameters alone: the exploration schedule's example, the mistiming model (also
    # under the sensitivity runs' largest success and gamma), the heuristic bound
    d = ex.DEFAULTS
    vals |= {100 * d["epsilon_decay"], d["epsilon0"] * d["epsilon_decay"] / (101 * d["epsilon_decay"])}
    g, p, step = ex.ROM_DEFAULT["gamma"], ex.ROM_DEFAULT["success"], ex.ROM_DEFAULT["reward_step"]
    sens = [c for _, c in plan.sensitivity]
    vals |= {mistime.waiting_threshold(p, g, step), step + g * step,
             mistime.waiting_threshold(max(c.success for c in sens), g, step),
             mistime.waiting_threshold(p, max(c.gamma for c in sens), step)}
    vP = mistime.chain_values(ex.PAPER_MISTIME)
    vals |= {vP["q_go"], vP["q_bump"]}
    u = mistime.single_agent_values(2, p, g, step)
    vals |= {g * (u[1] - u[2]), step - g * (u[1] - u[2])}
    return sorted({float(v) for v in vals} | {abs(float(v)) for v in vals})


def is_allowed(value: float, decimals: int, allowed: list[float]) -> bool:
    return any(round(a, decimals) == value or abs(a - value) < 1e-12 for a in allowed)


def test_prose_numbers_come_from_the_runs(tmp_path, no_figures):
    a, b = render(tmp_path, 1), render(tmp_path, 2)
    assert len(_prose(a)) == len(_prose(b)) > 30
    allowed = allowed_numbers()
    fixed = [(v, line) for v, d, line in fixed_numbers(a, b) if not is_allowed(v, d, allowed)]
    assert not fixed, "numbers in the prose that do not follow the runs:\n" + "\n".join(
        f"{v:g}: {line[:300]}" for v, line in fixed)


def test_each_section_follows_its_runs(tmp_path, no_figures):
    """Numbers the synthetic runs put there: the joint-state counts, the history length, the medians."""
    plan = small_plan()
    for salt in (1, 2):
        text = render(tmp_path, salt)
        t5, t23 = synthetic_total("5x5", salt), synthetic_total("23x23", salt)
        assert f"of {t5:,} on 5x5" in text
        assert ("visit every joint state" in text) == (salt % 2 == 1)
        assert f"p = {8 - 2 * (salt % 2)} (compile time)" in text
        ctx = report.Context(REPO, plan, tmp_path / "w", tmp_path / "d", load=lambda w, c: synthetic_runs(c, salt))
        i23 = ctx.runs(plan.compare["23x23"])["informed"]
        assert f"{s1_compare.q([r.states for r in i23])} on 23x23 (paper: about 10,000)" in text
        u5 = ctx.runs(plan.compare["5x5"])["uninformed"]
        assert (f"stable convergence after {s1_compare.q([r.converged for r in u5], plan.compare['5x5'].trials)}"
                in text)
        side = max(plan.scale)
        assert f"{synthetic_total(f'{side}x{side}', salt):,} on {side}x{side}" in text
        level = 15 if salt % 2 else 23
        assert f"levels off from {level}x{level} on" in text
        # the sparse Q store: the robots' RAM and the uninformed overflow, from the runs' store accounts
        cap = 256 * (1 + salt)
        assert f"a fixed table of {cap} slots: {71 * cap + 80 + 8 * salt:,} bytes on every grid" in text
        big = max(plan.scale_overflow)
        over = ctx.runs(plan.scale_overflow[big])["uninformed"]
        assert f"{s5_scale.pct(s5_scale.med([s5_scale.not_fitted(r) for r in over]), 2)} of the states" in text
        assert t23 != gridmaps.load_map(REPO, "23x23").states_total()


def test_the_sections_are_the_headings_of_results_md(tmp_path, no_figures):
    text = render(tmp_path, 1)
    headings = [line for line in text.splitlines() if line.startswith("## ")]
    committed = [line for line in (REPO / "docs" / "RESULTS.md").read_text().splitlines() if line.startswith("## ")]
    assert headings == committed
    for module in report.SECTIONS:
        assert module.__doc__.split(":")[0].strip().startswith("##")


def test_a_literal_result_is_caught(tmp_path, no_figures, monkeypatch):
    """The check itself can fail: a section that writes a number in is found."""
    orig = s2_fig3a.render
    monkeypatch.setattr(s2_fig3a, "render", lambda ctx: orig(ctx) + ["The uninformed trials start at 1,234 steps."])
    sections = [s2_fig3a]
    a, b = render(tmp_path, 1, sections), render(tmp_path, 2, sections)
    allowed = allowed_numbers()
    assert [v for v, d, _ in fixed_numbers(a, b) if not is_allowed(v, d, allowed)] == [1234]


# ---- what the report keeps that is not in the runs -------------------------------------------------------------

def test_recorded_trace_still_holds(tmp_path):
    """Section 3's traced failure: rerun the two evaluations of TRACE with the batch runner."""
    t = s3_fig3b.TRACE
    cell = ex.full_plan().alpha[t["alpha0"]]
    ev = cell.param("eval_every")
    moves = "NSWE"
    got = {}
    for trials in (t["failed_at"] - ev, t["failed_at"]):
        out = tmp_path / str(trials)
        subprocess.run([str(REPO / "build/maps" / t["map"] / "apq_batch"),
                        "--map", str(REPO / "maps" / f"{t['map']}.map"),
                        "--init", t["init"], "--seeds", str(t["seed"]), "--alpha0", str(t["alpha0"]),
                        "--trials", str(trials), "--jobs", "1", "--out", str(out), "--no-trial-rows", "--greedy-json"],
                       check=True, capture_output=True, timeout=120)
        step = json.loads((out / f"{t['init']}_s{t['seed']}_greedy.json").read_text())["trajectories"][0]["steps"][0]
        got[trials] = (step["eu"][t["robot"]], moves[step["action"][t["robot"]]])
    before, after = got[t["failed_at"] - ev], got[t["failed_at"]]
    for move, v in t["before"].items():
        assert before[0][moves.index(move)] == pytest.approx(v, abs=1e-7)
    for move, v in t["after"].items():
        assert after[0][moves.index(move)] == pytest.approx(v, abs=1e-7)
    assert (before[1], after[1]) == (t["path_move"], t["stale_move"])


def test_heuristic_counterexample_is_the_c_tests():
    src = (REPO / "tests" / "unit" / "test_heur.c").read_text()
    body = src[src.index("test_theorem_precondition_counterexample(void"):]
    value = float(re.search(r"p\.reward_collision = (-?[0-9.]+);", body).group(1))
    assert value == s6_sensitivity.HEUR_COUNTEREXAMPLE


def test_the_plan_runs_the_papers_settings():
    """The rewards are the paper's, and the two grids run for as long as the paper reports on them."""
    assert ref.REWARDS == {"step": ex.ROM_DEFAULT["reward_step"], "goal": ex.REWARD_GOAL,
                           "collision": ex.REWARD_COLLISION, "mistime": ex.PAPER_MISTIME}
    plan = ex.full_plan()
    assert {m: plan.compare[m].trials for m in ref.GRIDS} == ref.GRID_TRIALS
    assert ref.converged_range() == (250_000, 450_000)
    assert ref.states_share("23x23", "informed", 1) == pytest.approx(0.04)


def test_the_maps_section_reports_each_maps_optimum_and_equilibria_from_the_runs(tmp_path, no_figures):
    """RESULTS.md's table of `optimal` and `nash` (section "Maps"): every map of the plan, its numbers
    those of the runs' summary records, and the sentence under it follows them."""
    plan = small_plan()
    for salt in (1, 2):
        text = render(tmp_path, salt, [s9_maps])
        ctx = report.Context(REPO, plan, tmp_path / "w", tmp_path / "d", load=lambda w, c: synthetic_runs(c, salt))
        maps = {c.map for c in [*plan.scale.values(), *plan.compare.values(), *plan.mistime.values(),
                                *plan.scale_sparse.values()]}  # 63x63: the sparse Q store's only
        rows = [line for line in text.splitlines() if line.startswith("| ") and " of " in line]
        assert {line.split(" | ")[0][2:].split(" ")[0] for line in rows} == maps
        cell = plan.compare["5x5"]
        rb = ctx.runs(cell)
        o = rb["informed"][0].summary["optimal"]
        cells = [f"5x5 | {cell.trials:,} | {o['sum']} ({o['shortest'][0]} + {o['shortest'][1]}) | {o['makespan']} | "
                 f"{o['eval_cap']}"]
        for init in ("informed", "uninformed"):
            runs = rb[init]
            share = s9_maps.med([r.summary["nash"]["equilibria"] / r.summary["nash"]["checked"] for r in runs])
            cells.append(f"{sum(r.summary['optimal']['final_optimal'] for r in runs)} of {len(runs)} | "
                         f"{sum(r.summary['nash']['final'] for r in runs)} of {len(runs)} | {s9_maps.pct(share)}")
        assert "| " + " | ".join(cells) + " |" in text
        assert "the joint optimum is the sum of the two solo shortest paths" in text

    def conflict(work, cell):  # a map whose solo paths conflict, and a final optimum that is no equilibrium
        runs = synthetic_runs(cell, 1)
        for r in runs:
            r.summary["optimal"] = dict(r.summary["optimal"], sum=r.summary["optimal"]["sum"] + 3, final_optimal=True)
            r.summary["nash"] = dict(r.summary["nash"], final=False)
        return runs
    ctx = report.Context(REPO, plan, tmp_path / "w2", tmp_path / "d2", load=conflict)
    text = "\n".join(s9_maps.render(ctx))
    assert "exceeds the sum of the solo shortest paths" in text
    assert "Not every jointly optimal final evaluation is a Nash equilibrium" in text


def test_the_coordination_section_follows_its_runs(tmp_path, no_figures):
    """Section 7: per map and init, both verdicts' converged runs, the final regret and epsilons from the
    runs' summaries, and the words on where the verdicts disagree follow the runs."""
    plan = small_plan()
    tol = ex.REGRET_TOLERANCE
    for salt in (1, 2):
        text = render(tmp_path, salt, [s7_coordination])
        ctx = report.Context(REPO, plan, tmp_path / "w", tmp_path / "d", load=lambda w, c: synthetic_runs(c, salt))
        for name, cell in plan.coordination.items():
            assert gridmaps.load_map(REPO, name)  # a generated map of maps/
            for init, runs in ctx.runs(cell).items():
                st = [r.summary["stochastic"] for r in runs]
                det = sum(r.converged is not None for r in runs)
                sto = sum(s["converged_trial"] is not None for s in st)
                row = next(line for line in text.splitlines() if line.startswith(f"| {name}:") and f"| {init} |" in line)
                cols = row.split(" | ")
                assert cols[3] == f"{st[0]['v_opt']:.4f}"
                team = ex.team_optimum(REPO, name)["nash_epsilon"]
                assert cols[4] == f"{s7_coordination._g(team[0])} and {s7_coordination._g(team[1])}"
                assert cols[5] == f"{det} of {len(runs)}" and cols[7] == f"{sto} of {len(runs)}"
                assert cols[10] == s7_coordination.med_range([s["regret"] for s in st])
                disagree = sum(r.summary["optimal"]["final_optimal"] != (s["regret"] <= tol) for r, s in zip(runs, st))
                assert cols[13] == f"{disagree} of {len(runs)} |"
        assert text.count("The deterministic verdict converges in") == len(plan.coordination)

    def agree(work, cell):  # every final policy judged alike: solved and within the tolerance
        runs = synthetic_runs(cell, 1)
        for r in runs:
            r.summary["optimal"]["final_optimal"] = True
            r.summary["stochastic"]["regret"] = tol / 2
        return runs

    def disagree(work, cell):  # the first run solved but over, the second unsolved but within
        runs = synthetic_runs(cell, 1)
        runs[0].summary["optimal"]["final_optimal"] = True
        runs[0].summary["stochastic"]["regret"] = 3 * tol
        o = runs[1].summary["optimal"]
        o.update(final_optimal=False, final_arrival_sum=o["sum"] + 1)
        runs[1].summary["stochastic"]["regret"] = tol / 2
        return runs
    text = "\n".join(s7_coordination.render(report.Context(REPO, plan, tmp_path / "w2", tmp_path / "d2", load=agree)))
    assert text.count("No final policy is judged differently") == len(plan.coordination)
    text = "\n".join(s7_coordination.render(report.Context(REPO, plan, tmp_path / "w3", tmp_path / "d3",
                                                            load=disagree)))
    assert "is jointly optimal (solved), yet the policy's regret is over the tolerance" in text
    assert "more than the joint optimum) and yet its regret is within the tolerance" in text


def test_the_more_robots_section_follows_its_runs(tmp_path, no_figures):
    """Section 8: states explored per family and robot count, the stores' counts and bytes, the 64 KiB verdict
    and the overflow words come from the runs' records; "solved" is named after what the records judge by."""
    plan = small_plan()
    for salt in (1, 2):
        text = render(tmp_path, salt, [s8_robots])
        ctx = report.Context(REPO, plan, tmp_path / "w", tmp_path / "d", load=lambda w, c: synthetic_runs(c, salt))
        for fam in ex.ROBOT_FAMILIES:
            inf = [s8_robots.med([r.states for r in ctx.runs(plan.robots[(fam, n, "values-big", "informed")])
                                  ["informed"]]) for n in ex.ROBOT_COUNTS]
            assert f"On {fam} the informed robots explore {', '.join(f'{v:,.0f}' for v in inf)} joint states" in text
            d = ctx.runs(plan.robots[(fam, 3, "dense", "informed")])["informed"][0]
            assert f"({2048 * salt:,} states, {s8_robots.agent_bytes(d):,} bytes, " \
                   f"{'within' if s8_robots.agent_bytes(d) <= 65536 else 'over'} 64 KiB)" in text
        assert f"room for {65536 + 1024 * salt:,} states and {16 * (65536 + 1024 * salt):,} values" in text
        assert "for more, as fast as the solo shortest paths" in text
        assert "The uninformed robots cannot fit even the big store" in text
        rows = [line for line in text.splitlines() if line.startswith("| ") and "x9 (" in line]
        assert len(rows) == 2 * len(ex.ROBOT_COUNTS)

    def optimum(work, cell):  # every record with a joint optimum: the verdict's words follow
        runs = synthetic_runs(cell, 1)
        for r in runs:
            r.summary["optimal"]["sum"] = sum(r.summary["optimal"]["shortest"]) + 1
        return runs
    text = "\n".join(s8_robots.render(report.Context(REPO, plan, tmp_path / "w2", tmp_path / "d2", load=optimum)))
    assert "for more, as fast as the joint optimum (the deterministic" in text
    assert "The joint optimum exceeds the sum of the solo shortest paths on " in text


def test_one_section_is_rewritten_and_nothing_else(tmp_path, no_figures):
    """`run|report --section robots` (make paper-robots): RESULTS.md keeps every other line as it was, and
    the section is put back in its place when it is missing; results.json keeps the other cells."""
    plan = small_plan()
    docs = tmp_path / "docs"
    (docs / "figures").mkdir(parents=True)
    committed = (REPO / "docs" / "RESULTS.md").read_text()
    heading = "## 8. More robots: the curse of dimensionality, measured"
    lines = committed.split("\n")
    if heading in lines:  # the committed file without the section
        i = lines.index(heading)
        j = next(k for k in range(i + 1, len(lines)) if lines[k].startswith("## "))
        lines = lines[:i] + lines[j:]
    without = "\n".join(lines)
    (docs / "RESULTS.md").write_text(without)
    (docs / "figures" / "results.json").write_text(json.dumps({"cells": {"other": {"map": "5x5"}}, "plan": "full"}))
    work = tmp_path / "work"
    work.mkdir()
    cells = list(plan.robots.values())
    (work / "timing-robots.json").write_text(json.dumps(
        {"section": "robots", "plan": plan.name, "jobs": 2, "run_seconds": 90.0, "commit": "c0ffee", "dirty": [],
         "machine": "2 cores", "cells": {c.key: {"seconds": 1.5 + i} for i, c in enumerate(cells)}}))
    for salt in (1, 2):
        report.write_section(REPO, plan, work, docs, "robots", load=lambda w, c: synthetic_runs(c, salt))
        text = (docs / "RESULTS.md").read_text()
        section = "\n".join(s8_robots.render(report.Context(REPO, plan, tmp_path / "w", tmp_path / "d",
                                                             load=lambda w, c: synthetic_runs(c, salt)))).rstrip()
        assert section in text
        # after the section as make paper writes it: its own provenance (the title's is of the whole report)
        # and the table of its runs, then the next section
        start = text.index(heading)
        end = text.index("\n## ", start + 1)
        own = text[start + len(section):end]
        assert own.startswith("\n\n*This section was rewritten on its own by `make paper-robots`.*"), own[:200]
        assert "1.5 min of runs (90 s) with `--jobs 2` on 2 cores; the runs themselves were made at commit `c0ffee`" in own
        assert "[--greedy-json]" in own
        for i, c in enumerate(cells):
            assert f"| `{c.key}` | {c.map} | {c.trials:,} |" in own and f"| {1.5 + i:.1f} |" in own
        assert text[:start] + text[end + 1:] == without.rstrip() + "\n"
        assert text.index(heading) < text.index("## Maps and the learned") and text.index(heading) > text.index("## 7.")
        data = json.loads((docs / "figures" / "results.json").read_text())
        assert data["cells"]["other"] == {"map": "5x5"} and data["plan"] == "full"
        assert {c.key for c in plan.robots.values()} <= set(data["cells"])
