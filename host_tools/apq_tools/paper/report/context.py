"""What every section of the report reads: the plan, the runs of a cell
(loaded once), the maps, where the figures go, and the numbers collected
for docs/figures/results.json."""
from __future__ import annotations

from pathlib import Path
from typing import Callable

from .. import experiments as ex
from .. import gridmaps


class Context:
    """`load` reads a cell's runs (experiments.load_cell; a test passes
    synthetic runs instead)."""

    def __init__(self, repo: Path, plan: ex.Plan, work: Path, docs: Path,
                 load: Callable[[Path, ex.Cell], list] = ex.load_cell):
        self.repo, self.plan, self.work, self.docs = repo, plan, work, docs
        self.figdir = docs / "figures"
        self.figdir.mkdir(parents=True, exist_ok=True)
        self._load = load
        self._cache: dict = {}
        self.data: dict = {"cells": {}}
        self.maps: dict = {}
        self.timing: dict | None = None
        self.prov: dict = {}
        # set when one section is rewritten on its own (report.write_section): its own provenance and
        # timing, which the title's do not cover
        self.alone: dict | None = None

    def runs(self, cell: ex.Cell) -> dict:
        """init -> runs of the cell (seed order)."""
        if cell.key not in self._cache:
            runs = self._load(self.work, cell)
            self._cache[cell.key] = ex.by_init(runs)
            self.data["cells"][cell.key] = {
                "map": cell.map, "trials": cell.trials, "seeds": list(cell.seeds), "params": cell.describe(),
                "runs": [{"init": r.init, "seed": r.seed, "states_explored": r.states, "states_total": r.states_total,
                          "converged_trial": r.converged, "first_solved": r.first_solved,
                          "final_mean_trial_length": r.summary["final_mean_trial_length"],
                          "q_checksums": r.summary["q_checksums"], "wall_seconds": r.summary["wall_seconds"],
                          "store": r.summary.get("store")}
                         for r in runs]}
        return self._cache[cell.key]

    def gmap(self, name: str) -> gridmaps.GridMap:
        if name not in self.maps:
            self.maps[name] = gridmaps.load_map(self.repo, name)
        return self.maps[name]

    def shortest(self, map_name: str) -> int:
        """The longer of the two robots' single-agent shortest paths on a map (moves)."""
        m = self.gmap(map_name)
        return max(gridmaps.distances(m, tuple(m.goal[r]))[tuple(m.start[r])] for r in range(len(m.start)))

    # ---- the sensitivity variants, found by what they change ------------------------------------------------

    def variant(self, map_name: str, **changes) -> ex.Cell | None:
        """The sensitivity cell on `map_name` that differs from the defaults in
        exactly `changes` (option names of experiments.DEFAULTS, gamma, success)."""
        for _, cell in self.plan.sensitivity:
            if cell.map == map_name and variant_changes(cell) == changes:
                return cell
        return None

    def variants(self, map_name: str, keep: Callable[[dict], bool]) -> list[ex.Cell]:
        return [c for _, c in self.plan.sensitivity if c.map == map_name and keep(variant_changes(c))]


def variant_changes(cell: ex.Cell) -> dict:
    """What a cell changes from the defaults: its options, and gamma and success when they differ."""
    out = dict(cell.options)
    if cell.gamma != ex.ROM_DEFAULT["gamma"]:
        out["gamma"] = cell.gamma
    if cell.success != ex.ROM_DEFAULT["success"]:
        out["success"] = cell.success
    return out
