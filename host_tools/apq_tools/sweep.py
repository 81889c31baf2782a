"""`python -m apq_tools sweep SWEEP.toml`: a user's own grid of batch-runner cells on Dask.

The sweep is every map x every combination of the [parameters] lists x each init x the seeds (in cells of
`seeds_per_cell` seeds), run by the executor of `make paper` (apq_tools.cluster: in-process, or the cluster
of DASK_SCHEDULER). Its folder (--out, else `out` of the file, else runs/sweep-<name>/) gets what make
paper's runs have: runs/<cell>/summary.json (and the batch runner's CSVs, cell.json with the cache key) per
cell, then one table of all cells (cells.md, cells.csv), one row per run (runs.csv), the figure of the
swept parameter against the verdicts (fig_<parameter>.png), sweep.json (every run's summary, without wall
times: equal for equal sweeps, wherever they ran) and timing.json. A finished cell is not run again
(--fresh: all are): an interrupted sweep resumes. Example: docs/sweeps/alpha0.toml; docs/USAGE.md."""
from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import itertools
import json
import statistics
import sys
import time
import tomllib
from pathlib import Path

from .repo import DEFAULT_REPO, MAP_NAME, ToolError, is_map_path

TOP_KEYS = {"name", "maps", "inits", "seeds", "seeds_per_cell", "plot", "out", "parameters"}
INITS = ("uninformed", "informed", "both")


class SweepError(ToolError):
    exit_code = 2


@dataclasses.dataclass
class Sweep:
    name: str
    cells: list            # experiments.Cell
    swept: dict            # parameter -> its values (the ones with more than one)
    plot: str | None
    out: Path
    values: dict           # cell key -> {parameter: value} of that cell (all of [parameters])


def _seeds(v, where: str) -> tuple[int, int]:
    if isinstance(v, int) and not isinstance(v, bool):
        return (v, v)
    if isinstance(v, str) and "-" in v:
        a, _, b = v.partition("-")
        v = [a, b]
    try:
        a, b = (int(x) for x in v)
    except (TypeError, ValueError):
        raise SweepError(f"{where}: seeds is a seed (3), a range [first, last] or \"first-last\", got {v!r}") \
            from None
    if not 0 <= a <= b:
        raise SweepError(f"{where}: seeds [{a}, {b}]: need 0 <= first <= last")
    return (a, b)


def load(path: Path, repo: Path = DEFAULT_REPO, out: Path | None = None) -> Sweep:
    """Read and check a sweep file; every mistake is a SweepError (exit 2) before anything runs."""
    from .paper import experiments as ex
    try:
        doc = tomllib.loads(path.read_text())
    except OSError as e:
        raise SweepError(f"{path}: {e.strerror}") from None
    except tomllib.TOMLDecodeError as e:
        raise SweepError(f"{path}: not TOML: {e}") from None
    unknown = set(doc) - TOP_KEYS
    if unknown:
        raise SweepError(f"{path}: unknown key(s) {', '.join(sorted(unknown))}; a sweep has "
                         f"{', '.join(sorted(TOP_KEYS))}")
    name = str(doc.get("name", path.stem))
    maps = doc.get("maps")
    if isinstance(maps, str):
        maps = [maps]
    if not maps or not all(isinstance(m, str) for m in maps):
        raise SweepError(f"{path}: maps is a list of map names (maps/NAME.map) or .map paths")
    inits = doc.get("inits", ["both"])
    inits = [inits] if isinstance(inits, str) else inits
    for i in inits:
        if i not in INITS:
            raise SweepError(f"{path}: inits: {i!r} is not one of {', '.join(INITS)}")
    seeds = _seeds(doc.get("seeds", [1, 1]), str(path))
    per = doc.get("seeds_per_cell", seeds[1] - seeds[0] + 1)
    if not isinstance(per, int) or per < 1:
        raise SweepError(f"{path}: seeds_per_cell is a positive integer, got {per!r}")
    params = doc.get("parameters", {})
    if not isinstance(params, dict):
        raise SweepError(f"{path}: [parameters] is a table of name = value or name = [values]")
    allowed = {"trials", *ex.DEFAULTS, "gamma", "success", "mistime", "store", "stochastic"}
    bad = set(params) - allowed
    if bad:
        raise SweepError(f"{path}: unknown parameter(s) {', '.join(sorted(bad))}; a sweep may set "
                         f"{', '.join(sorted(allowed))}")
    lists = {k: (v if isinstance(v, list) else [v]) for k, v in params.items()}
    for k, v in lists.items():
        if not v:
            raise SweepError(f"{path}: parameter {k} has no values")
    if "trials" not in lists:
        lists["trials"] = [next(p.default for p in ex._PARAMS.entries if p.id == "TRIALS")]
    swept = {k: v for k, v in lists.items() if len(v) > 1}
    plot = doc.get("plot", next(iter(swept), None))
    if plot is not None and plot not in lists:
        raise SweepError(f"{path}: plot = {plot!r} is not a parameter of the sweep")
    map_specs = []
    for m in maps:
        if is_map_path(m):
            p = Path(m) if Path(m).is_absolute() else (path.parent / m)
            if not p.is_file():
                p = repo / m
            if not p.is_file() or not p.name.endswith(".map") or not MAP_NAME.fullmatch(p.name[:-4]):
                raise SweepError(f"{path}: map {m}: no such .map file (relative paths: to the sweep file or "
                                 f"the repository)")
            map_specs.append((p.name[:-4], str(p.resolve())))
        else:
            try:
                ex.gridmaps.map_path(repo, m)
            except ValueError as e:
                raise SweepError(f"{path}: {e}") from None
            map_specs.append((m, None))
    cells, values = [], {}
    keys = list(lists)
    chunks = [(a, min(a + per - 1, seeds[1])) for a in range(seeds[0], seeds[1] + 1, per)]
    for (mname, msrc), combo in itertools.product(map_specs, itertools.product(*(lists[k] for k in keys))):
        kv = dict(zip(keys, combo))
        opts = {k: kv[k] for k in ex.DEFAULTS if k in kv}
        for init in inits:
            for chunk in chunks:
                try:
                    cell = ex.Cell.make(mname, int(kv["trials"]), chunk, inits=init, gamma=kv.get("gamma"),
                                        success=kv.get("success"), mistime=kv.get("mistime"),
                                        store=kv.get("store", "dense"), stochastic=bool(kv.get("stochastic")),
                                        **opts)
                except (ValueError, TypeError) as e:
                    raise SweepError(f"{path}: {e}") from None
                cell = dataclasses.replace(cell, greedy=False, map_src=msrc)
                if cell.key in values:
                    raise SweepError(f"{path}: two cells are the same ({cell.key}): a value given twice?")
                cells.append(cell)
                values[cell.key] = {"map": mname, "init": init, **kv}
    folder = out or (Path(doc["out"]) if "out" in doc else Path("runs") / f"sweep-{name}")
    return Sweep(name, cells, swept, plot, folder, values)


# ---- results ----------------------------------------------------------------------------------------------------

def _strip(run: dict) -> dict:
    return {k: v for k, v in run.items() if k != "wall_seconds"}


def verdicts(run: dict) -> dict:
    """The verdicts of one run's summary: its final greedy policy optimal (the deterministic verdict), a
    Nash equilibrium, converged (and when), states explored; the stochastic regret when there is one."""
    opt, nash = run.get("optimal") or {}, run.get("nash") or {}
    st = run.get("stochastic") or {}
    return {"final_optimal": bool(opt.get("final_optimal")), "final_nash": bool(nash.get("final")),
            "converged_trial": run.get("converged_trial"), "states_explored": run.get("states_explored"),
            "final_mean_trial_length": run.get("final_mean_trial_length"), "regret": st.get("regret")}


def _median(xs):
    xs = [x for x in xs if x is not None]
    return statistics.median(xs) if xs else None


def collect(sweep: Sweep, timing: dict) -> tuple[list[dict], list[dict]]:
    """(one row per cell, one row per run) from the cells' summary.json files."""
    cell_rows, run_rows = [], []
    for cell in sweep.cells:
        doc = json.loads((sweep.out / "runs" / cell.key / "summary.json").read_text())
        vs = [verdicts(r) for r in doc["runs"]]
        base = {"cell": cell.key, **sweep.values[cell.key], "seeds": f"{cell.seeds[0]}-{cell.seeds[1]}"}
        for r, v in zip(doc["runs"], vs):
            run_rows.append({**base, "init": r["init"], "seed": r["seed"], **v})
        n = len(vs)
        cell_rows.append({**base, "runs": n,
                          "optimal": sum(v["final_optimal"] for v in vs),
                          "nash": sum(v["final_nash"] for v in vs),
                          "converged": sum(v["converged_trial"] is not None for v in vs),
                          "median_converged_trial": _median(v["converged_trial"] for v in vs),
                          "median_states_explored": _median(v["states_explored"] for v in vs),
                          "seconds": round(timing[cell.key]["seconds"], 2),
                          "cached": timing[cell.key]["reused"]})
    return cell_rows, run_rows


def _csv(rows: list[dict]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def _md(sweep: Sweep, rows: list[dict]) -> str:
    cols = ["map", "init", *[k for k in sweep.values[sweep.cells[0].key] if k not in ("map", "init")], "seeds",
            "runs", "optimal", "nash", "converged", "median_converged_trial", "median_states_explored", "seconds"]
    fmt = lambda v: "–" if v is None else (f"{v:g}" if isinstance(v, float) else str(v))  # noqa: E731
    lines = [f"# Sweep {sweep.name}", "",
             f"{len(rows)} cells. optimal, nash, converged: runs (of `runs`) whose final greedy policy is the "
             "joint optimum, a Nash equilibrium, and that converged; medians over the runs that have one.", "",
             "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(fmt(r[c]) for c in cols) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def figure(sweep: Sweep, run_rows: list[dict], path: Path) -> None:
    """The plotted parameter against the verdicts: the share of runs whose final policy is optimal, and
    the median converged trial, one line per map, init and combination of the other swept parameters."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    p = sweep.plot
    others = [k for k in sweep.swept if k != p]
    groups: dict = {}
    for r in run_rows:
        label = ", ".join([r["map"], r["init"], *[f"{k}={r[k]}" for k in others]])
        groups.setdefault(label, {}).setdefault(r[p], []).append(r)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    for label, by_x in groups.items():
        xs = sorted(by_x)
        a1.plot(xs, [sum(r["final_optimal"] for r in by_x[x]) / len(by_x[x]) for x in xs], "o-", label=label)
        a2.plot(xs, [_median(r["converged_trial"] for r in by_x[x]) or float("nan") for x in xs], "o-",
                label=label)
    a1.set(xlabel=p, ylabel="share of runs: final policy optimal", ylim=(-0.05, 1.05))
    a2.set(xlabel=p, ylabel="median converged trial (converged runs)")
    a1.legend(fontsize=7)
    fig.suptitle(f"sweep {sweep.name}: {p}")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def write_results(sweep: Sweep, timing: dict, seconds: float) -> list[Path]:
    out = sweep.out
    cell_rows, run_rows = collect(sweep, timing)
    (out / "cells.csv").write_text(_csv(cell_rows))
    (out / "runs.csv").write_text(_csv(run_rows))
    (out / "cells.md").write_text(_md(sweep, cell_rows))
    summaries = {c.key: [_strip(r) for r in json.loads((out / "runs" / c.key / "summary.json").read_text())["runs"]]
                 for c in sweep.cells}
    (out / "sweep.json").write_text(json.dumps({"name": sweep.name, "cells": summaries}, indent=1) + "\n")
    (out / "timing.json").write_text(json.dumps({"seconds": seconds, "cells": timing}, indent=1) + "\n")
    written = [out / "cells.md", out / "cells.csv", out / "runs.csv", out / "sweep.json"]
    if sweep.plot is not None:
        fig = out / f"fig_{sweep.plot}.png"
        figure(sweep, run_rows, fig)
        written.append(fig)
    return written


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m apq_tools sweep",
                                description="Run a sweep file's grid of batch-runner cells on Dask (in-process, "
                                            "or on the cluster of DASK_SCHEDULER=tcp://host:8786).")
    p.add_argument("sweep", type=Path, metavar="SWEEP.toml", help="the sweep (docs/sweeps/alpha0.toml)")
    p.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="the sweep's folder (default: the file's `out`, else runs/sweep-<name>/)")
    p.add_argument("--jobs", type=int, default=None, metavar="N",
                   help="in-process: the batch runner's --jobs (default: the cores)")
    p.add_argument("--fresh", action="store_true", help="rerun every cell (default: keep the finished ones)")
    p.add_argument("--dry-run", action="store_true", help="list the cells and stop")
    p.add_argument("--repo", type=Path, default=DEFAULT_REPO, metavar="DIR", help="repository root")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return _run(args)
    except ToolError as e:
        print(f"apq_tools sweep: error: {e}", file=sys.stderr)
        return e.exit_code
    except (RuntimeError, OSError, ValueError) as e:
        print(f"apq_tools sweep: error: {e}", file=sys.stderr)
        return 1


def _run(args) -> int:
    import os
    repo = args.repo.resolve()
    sweep = load(args.sweep, repo, args.out)
    if args.dry_run:
        for c in sweep.cells:
            print(c.key)
        return 0
    from .paper import experiments as ex
    sweep.out.mkdir(parents=True, exist_ok=True)
    print(f"sweep {sweep.name}: {len(sweep.cells)} cells into {sweep.out}/", file=sys.stderr, flush=True)
    t0 = time.monotonic()
    # make paper's executor seam: builds checked, cells on Dask, the progress line on stderr
    timing = ex.run_cells(repo, sweep.out, sweep.cells, args.jobs or os.cpu_count() or 1, fresh=args.fresh,
                          echo=lambda m: None)
    seconds = time.monotonic() - t0
    for path in write_results(sweep, timing, seconds):
        print(f"sweep {sweep.name}: wrote {path}", file=sys.stderr)
    ran = sum(not t["reused"] for t in timing.values())
    print(f"sweep {sweep.name}: {len(timing)} cells ({ran} run, {len(timing) - ran} cached) in {seconds:.1f} s",
          file=sys.stderr)
    return 0
