"""The parameter table of the C programs (proc/proc_params.c), as
`make build` exports it to build/apq_params.json: every option's name, type,
range, default, help, which programs take it, its make variable and its
summary.json key. The tools read their defaults and ranges from here instead
of keeping their own."""
from __future__ import annotations

import json
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from .repo import DEFAULT_REPO, ToolError

SIM_RUN = "sim-run"


@dataclass(frozen=True)
class Param:
    id: str
    name: str
    type: str           # real, int, u64, text, choice, flag, seeds
    min: float | int | None
    max: float | int | None
    default: object
    choices: tuple | None
    max_len: int | None
    metavar: str | None
    rom: bool
    required: bool
    process: bool
    unset: str | None
    scopes: tuple
    make_var: str | None
    summary_key: str | None
    help: str

    @property
    def option(self) -> str:
        return "--" + self.name

    @property
    def dest(self) -> str:
        """The argparse attribute of the option: alpha-decay -> alpha_decay."""
        return self.name.replace("-", "_")


class Params:
    def __init__(self, entries: list[Param]):
        self.entries = entries
        self._by_id = {p.id: p for p in entries}

    def __getitem__(self, param_id: str) -> Param:
        return self._by_id[param_id]

    def of(self, scope: str) -> list[Param]:
        """The entries a program takes, in the table's order."""
        return [p for p in self.entries if scope in p.scopes]

    def shared(self, *scopes: str) -> list[Param]:
        """The entries every one of `scopes` takes (e.g. what sim-run hands to apq_sim)."""
        return [p for p in self.entries if all(s in p.scopes for s in scopes)]

    def by_summary_key(self, key: str, scope: str | None = None) -> Param:
        for p in self.entries:
            if p.summary_key == key and (scope is None or scope in p.scopes):
                return p
        raise KeyError(key)

    def default(self, key: str, scope: str | None = None):
        """The default of the entry with summary.json key `key`."""
        return self.by_summary_key(key, scope).default


def params_path(repo: Path = DEFAULT_REPO) -> Path:
    return repo / "build" / "apq_params.json"


@lru_cache(maxsize=None)
def _load(path: Path) -> Params:
    try:
        doc = json.loads(path.read_text())
    except FileNotFoundError:
        raise ToolError(f"{path} not found: the parameter table is exported by the build; run `make build`") from None
    except (OSError, ValueError) as e:
        raise ToolError(f"{path} is unreadable ({e}); run `make build`") from None
    entries = []
    for e in doc["params"]:
        entries.append(Param(
            id=e["id"], name=e["name"], type=e["type"], min=e["min"], max=e["max"], default=e["default"],
            choices=tuple(e["choices"]) if e["choices"] is not None else None, max_len=e["max_len"],
            metavar=e["metavar"], rom=e["rom"], required=e["required"], process=e["process"], unset=e["unset"],
            scopes=tuple(e["scopes"]), make_var=e["make_var"], summary_key=e["summary_key"], help=e["help"]))
    return Params(entries)


def load_params(repo: Path = DEFAULT_REPO) -> Params:
    """The table of the repository the tools come from (ToolError when it is missing)."""
    return _load(params_path(repo).resolve())


Q16_MAX = 2**31 - 1
Q16_MIN = -2**31


def q16(value: float) -> int:
    """Q16.16 as the ROM and the world store it, q16_from_double of
    firmware/q16_double.h: value * 65536 to nearest, ties away from zero,
    saturated to [Q16_MIN, Q16_MAX]; NaN is 0 (tests/python/test_facts.py
    compares the two)."""
    scaled = value * 65536.0
    if scaled != scaled:
        return 0
    if scaled >= 2147483647.0:
        return Q16_MAX
    if scaled <= -2147483648.0:
        return Q16_MIN
    n = int(scaled)              # toward zero
    frac = scaled - n            # exact, so no half is rounded up by adding 0.5
    if frac >= 0.5:
        n += 1
    elif frac <= -0.5:
        n -= 1
    return n


def q16_text(q: int) -> str:
    """The shortest decimal with the same Q16.16 value (-2621 -> -0.04), q16_text of firmware/q16_double.h."""
    for digits in range(1, 11):
        text = f"{q / 65536.0:.{digits}g}"
        if q16(float(text)) == q:
            return text
    return repr(q / 65536.0)


def format_value(value) -> str:
    """A value as a command-line word: repr for floats (exact), str otherwise."""
    return repr(value) if isinstance(value, float) else str(value)
