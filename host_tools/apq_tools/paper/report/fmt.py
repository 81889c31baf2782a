"""Markdown and wording helpers of the report: a number from the runs in
the report's formats, a table, a figure, and the words for a size ("a few
thousand") so that a qualitative phrase follows the numbers too."""
from __future__ import annotations

import math

from .. import analysis as an


def q(values, bound=None, digits=0) -> str:
    """Median [quartiles] over the seeds; a value not reached reads '> bound'."""
    return an.fmt_quartiles(an.spread(values), bound, digits)


def reached(values) -> str:
    sp = an.spread(values)
    return f"{sp.reached}/{sp.n}"


def med(values) -> float:
    return an.spread(values).median


def pct(v: float, digits: int = 1) -> str:
    return f"{100 * v:.{digits}f}%"


def num(v: float, digits: int = 0) -> str:
    return an.fmt_count(v, None, digits)


def seq(values) -> str:
    """1, 2, 3 (numbers with thousands separators)."""
    return ", ".join(an.fmt_count(v) for v in values)


def table(header: list[str], rows: list[list[str]]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def fig(name: str, alt: str) -> str:
    return f"![{alt}](figures/{name})"


# ---- sizes in words ------------------------------------------------------------------------------------------

_ORDERS = ["ones", "tens", "hundreds", "thousands", "tens of thousands", "hundreds of thousands", "millions",
           "tens of millions", "hundreds of millions"]
_FEW = ["a few", "a few tens", "a few hundred", "a few thousand", "a few tens of thousands",
        "a few hundred thousand", "a few million", "a few tens of millions", "a few hundred million"]


def _order(v: float) -> int:
    if v is None or not math.isfinite(v) or v < 1:
        return 0
    return min(int(math.floor(math.log10(v))), len(_ORDERS) - 1)


def orders(v: float) -> str:
    """The decade of v in words: 'hundreds' for 100-999, 'tens of thousands' for 10,000-99,999."""
    return _ORDERS[_order(v)]


def few(v: float) -> str:
    """'a few hundred' for 100-999, 'a few thousand' for 1,000-9,999."""
    return _FEW[_order(v)]


def minus(v: float, digits: int) -> str:
    """A signed number with a typographic minus (−0.04), as in the prose."""
    return f"{v:.{digits}f}".replace("-", "−")


def minus_g(v: float) -> str:
    return f"{v:g}".replace("-", "−")


_WORDS = ["no", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten"]


def words(n: float) -> str:
    """A small count in words ('two'), a larger one in digits."""
    if float(n).is_integer() and 0 <= n < len(_WORDS):
        return _WORDS[int(n)]
    return an.fmt_count(n)
