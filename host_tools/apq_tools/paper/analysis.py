"""From runs to the numbers of the report: spreads over seeds, curves over
trials. A trial count that was not reached ("not converged within N
trials") is kept as +inf, so medians and quartiles stay honest (a quartile
that falls on a run that did not converge reads "> N")."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .experiments import Run

# two-sided 95% quantiles of Student's t, by degrees of freedom
_T95 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365, 8: 2.306, 9: 2.262, 10: 2.228,
        11: 2.201, 12: 2.179, 13: 2.160, 14: 2.145, 15: 2.131, 16: 2.120, 17: 2.110, 18: 2.101, 19: 2.093,
        20: 2.086, 21: 2.080, 22: 2.074, 23: 2.069, 24: 2.064, 25: 2.060, 26: 2.056, 27: 2.052, 28: 2.048,
        29: 2.045, 30: 2.042}


def t95(df: int) -> float:
    return _T95.get(df, 1.96 if df > 30 else float("nan"))


def quantile(sorted_values: list[float], q: float) -> float:
    """Linear interpolation between order statistics (numpy's default), with
    +inf allowed: a quantile that needs an infinite value is infinite."""
    n = len(sorted_values)
    if n == 0:
        return float("nan")
    h = (n - 1) * q
    lo, hi = math.floor(h), math.ceil(h)
    a, b = sorted_values[lo], sorted_values[hi]
    if lo == hi or a == b:
        return a
    if math.isinf(b):
        return b
    return a + (h - lo) * (b - a)


@dataclass
class Spread:
    n: int
    reached: int                 # values that are not None / inf
    mean: float | None           # over all values; None when one is not reached
    ci95: float | None           # half-width of the 95% confidence interval of the mean
    median: float
    q1: float
    q3: float
    lo: float
    hi: float

    def fmt_mean(self, digits: int = 0) -> str:
        if self.mean is None:
            return "-"
        return f"{self.mean:,.{digits}f} ± {self.ci95:,.{digits}f}"


def spread(values) -> Spread:
    """values: numbers, None (not reached) allowed."""
    vals = [math.inf if v is None else float(v) for v in values]
    finite = [v for v in vals if not math.isinf(v)]
    s = sorted(vals)
    mean = ci = None
    if finite and len(finite) == len(vals):
        arr = np.array(finite)
        mean = float(arr.mean())
        ci = float(t95(len(arr) - 1) * arr.std(ddof=1) / math.sqrt(len(arr))) if len(arr) > 1 else float("nan")
    return Spread(len(vals), len(finite), mean, ci, quantile(s, 0.5), quantile(s, 0.25), quantile(s, 0.75),
                  s[0] if s else math.nan, s[-1] if s else math.nan)


def fmt_count(v: float, bound: int | None = None, digits: int = 0) -> str:
    """A trial count or state count; inf reads '> bound'."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if math.isinf(v):
        return f"> {bound:,}" if bound else "not reached"
    return f"{v:,.{digits}f}"


def fmt_quartiles(sp: Spread, bound: int | None = None, digits: int = 0) -> str:
    return f"{fmt_count(sp.median, bound, digits)} [{fmt_count(sp.q1, bound, digits)} – {fmt_count(sp.q3, bound, digits)}]"


# ---- curves over trials ------------------------------------------------------------------------------------

@dataclass
class Curve:
    x: np.ndarray        # last trial of each bin
    median: np.ndarray
    q1: np.ndarray
    q3: np.ndarray
    mean: np.ndarray


def bin_curve(runs: list[Run], column: str, scale: float = 1.0) -> Curve:
    """A bins.csv column across seeds, bin by bin (runs of one cell share their bins)."""
    from .experiments import BIN_COLUMNS
    idx = BIN_COLUMNS.index(column)
    n = min(len(r.bins) for r in runs)
    x = runs[0].bins[:n, BIN_COLUMNS.index("last_trial")]
    m = np.array([r.bins[:n, idx] for r in runs]) * scale
    return Curve(x, np.median(m, axis=0), np.percentile(m, 25, axis=0), np.percentile(m, 75, axis=0), m.mean(axis=0))


def converged_fraction(runs: list[Run], x: np.ndarray, which: str = "converged") -> np.ndarray:
    """Fraction of the runs whose (stable) convergence, or first solved
    evaluation, came at or before each x."""
    at = np.array([math.inf if getattr(r, which) is None else getattr(r, which) for r in runs])
    return (at[None, :] <= x[:, None]).mean(axis=1)


def solved_fraction(runs: list[Run], edges: np.ndarray) -> np.ndarray:
    """Share of the evaluations that were solved, per interval of after_trial
    (edges[i-1], edges[i]], pooled over the runs (nan where there was none)."""
    solved = np.zeros(len(edges) - 1)
    count = np.zeros(len(edges) - 1)
    for r in runs:
        k = np.searchsorted(edges, r.evals[:, 0], side="left") - 1
        ok = (k >= 0) & (k < len(edges) - 1)
        np.add.at(solved, k[ok], r.evals[ok, 1])
        np.add.at(count, k[ok], 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, solved / np.maximum(count, 1), np.nan)


def first_where(x: np.ndarray, mask: np.ndarray) -> float | None:
    hits = np.nonzero(mask)[0]
    return float(x[hits[0]]) if len(hits) else None


def steps_until(run: Run, trial: int | None) -> float:
    """Learning steps done by the end of `trial` (inf when None: not reached),
    from the cumulative column of the bins (exact at bin ends, interpolated inside)."""
    from .experiments import BIN_COLUMNS
    last = run.bins[:, BIN_COLUMNS.index("last_trial")]
    cum = run.bins[:, BIN_COLUMNS.index("learning_steps")]
    if trial is None:
        return math.inf
    return float(np.interp(trial, last, cum))


# ---- shapes of a measure against a parameter ----------------------------------------------------------------

def lowest(xs: list[float], vals: list[float], rise: float) -> tuple[list[float], float, bool]:
    """Where a measure is lowest: the x's of its minimum, the minimum, and
    whether some value beyond the last of them exceeds the minimum `rise` times."""
    best = min(vals)
    at = [x for x, v in zip(xs, vals) if v == best]
    after = [v for x, v in zip(xs, vals) if x > max(at)]
    return at, best, bool(after) and max(after) > best * rise


def rise_above(xs: list[float], vals: list[float], x0: float) -> tuple[float, float] | None:
    """(largest value at x <= x0, smallest value at x > x0) when every value
    beyond x0 exceeds every value up to it, else None."""
    lo = [v for x, v in zip(xs, vals) if x <= x0 + 1e-9]
    hi = [v for x, v in zip(xs, vals) if x > x0 + 1e-9]
    if lo and hi and min(hi) > max(lo):
        return max(lo), min(hi)
    return None


def steps_up(vals: list[float]) -> int:
    """How many consecutive pairs rise or stay level."""
    return sum(1 for x, y in zip(vals, vals[1:]) if y >= x)


def trend_up(xs: list[float], vals: list[float]) -> bool:
    """The values at the larger half of xs are larger on the whole (medians of the two halves)."""
    order = [v for _, v in sorted(zip(xs, vals))]
    h = len(order) // 2
    return bool(h) and float(np.median(order[-h:])) > float(np.median(order[:h]))


def levels_off_from(xs: list[float], vals: list[float], tolerance: float) -> float | None:
    """The smallest x from which every later value is within `tolerance`
    (relative) of each other; None when only the last one is."""
    for i, x in enumerate(xs[:-1]):
        rest = [v for v in vals[i:] if math.isfinite(v)]
        if len(rest) == len(vals) - i and rest and max(rest) <= (1 + tolerance) * min(rest):
            return x
    return None


def solved_stretch(run: Run) -> tuple[int, int | None] | None:
    """The longest stretch of solved evaluations of a run: (its first
    evaluation's trial, the trial of the unsolved evaluation that ends it, or
    None when it lasts to the end)."""
    ev = run.evals
    best, start, out = 0, None, None
    for i in range(len(ev) + 1):
        solved = i < len(ev) and ev[i, 1] == 1
        if solved and start is None:
            start = i
        if not solved and start is not None:
            if i - start > best:
                best = i - start
                out = (int(ev[start, 0]), int(ev[i, 0]) if i < len(ev) else None)
            start = None
    return out
