"""Command line of `make paper`: run, report, maps."""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from ..repo import DEFAULT_REPO, ToolError
from . import gridmaps


def build_parser() -> argparse.ArgumentParser:
    from . import experiments
    p = argparse.ArgumentParser(prog="python -m apq_tools.paper",
                                description="The paper's experiments with several seeds: runs, figures, RESULTS.md.")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def common(q, docs=True):
        q.add_argument("--plan", choices=sorted(experiments.PLANS), default="full",
                       help="full (make paper) or quick (tiny runs, for tests) (default full)")
        q.add_argument("--work", type=Path, default=Path("build/paper"), metavar="DIR",
                       help="folder of the runs (DIR/runs/<cell>/) (default build/paper)")
        if docs:
            q.add_argument("--docs", type=Path, default=Path("docs"), metavar="DIR",
                           help="where RESULTS.md and figures/ go (default docs)")
        q.add_argument("--repo", type=Path, default=DEFAULT_REPO, metavar="DIR", help="repository root")

    run = sub.add_parser("run", help="run every cell of the plan, then write the report")
    common(run)
    run.add_argument("--jobs", type=int, default=2, metavar="N", help="batch-runner worker processes (default 2)")
    run.add_argument("--fresh", action="store_true",
                     help="rerun every cell (default: keep a finished cell whose cache key, of its command, "
                          "binary and map, is unchanged: a rerun or an interrupted run resumes)")
    run.add_argument("--reuse", action="store_true", help=argparse.SUPPRESS)  # the default now; kept for old scripts
    run.add_argument("--no-report", action="store_true", help="only run")
    from .report import SECTION_CELLS
    run.add_argument("--section", choices=sorted(SECTION_CELLS), default=None,
                     help="run only this section's cells and rewrite only its part of RESULTS.md (and its "
                          "figures, its cells in results.json); the other sections stay as they are")
    rep = sub.add_parser("report", help="write RESULTS.md and the figures from the runs in --work")
    common(rep)
    rep.add_argument("--section", choices=sorted(SECTION_CELLS), default=None,
                     help="rewrite only this section's part of RESULTS.md from its runs")
    maps = sub.add_parser("maps", help="write the generated maps into maps/ (--check: only compare)")
    maps.add_argument("--check", action="store_true")
    maps.add_argument("--repo", type=Path, default=DEFAULT_REPO, metavar="DIR", help="repository root")
    return p


def _abs(repo: Path, path: Path) -> Path:
    return path if path.is_absolute() else (repo / path)


def cmd_run(args) -> int:
    from . import experiments
    repo = args.repo.resolve()
    plan = experiments.PLANS[args.plan]()
    work = _abs(repo, args.work)
    work.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    cells = plan.cells()
    if args.section:
        from .report import SECTION_CELLS
        cells = SECTION_CELLS[args.section][1](plan)
    print(f"paper: plan {plan.name}: {len(cells)} batch-runner invocations, --jobs {args.jobs}, runs in {work}/runs/",
          flush=True)
    timing = experiments.run_cells(repo, work, cells, args.jobs, fresh=args.fresh,
                                   echo=lambda m: print(m, flush=True))
    seconds = time.monotonic() - t0
    if args.section:  # the whole plan's timing.json stays; this section's cells and time beside it
        from . import report
        prov = report.provenance(repo)
        (work / f"timing-{args.section}.json").write_text(json.dumps(
            {"section": args.section, "plan": plan.name, "jobs": args.jobs, "run_seconds": seconds,
             "commit": prov["commit"], "dirty": prov["dirty"],
             "machine": experiments.machine(), "cells": timing, "finished": time.time()}, indent=1) + "\n")
        print(f"paper: the {args.section} section's runs done in {seconds:.0f} s", flush=True)
        return 0 if args.no_report else cmd_report(args)
    from . import report
    prov = report.provenance(repo)
    (work / "timing.json").write_text(json.dumps({"plan": plan.name, "jobs": args.jobs, "run_seconds": seconds,
                                                  "commit": prov["commit"], "dirty": prov["dirty"],
                                                  "machine": experiments.machine(), "cells": timing,
                                                  "finished": time.time()}, indent=1) + "\n")
    print(f"paper: all runs done in {seconds:.0f} s", flush=True)
    if args.no_report:
        return 0
    return cmd_report(args)


def cmd_report(args) -> int:
    from . import experiments, report

    repo = args.repo.resolve()
    plan = experiments.PLANS[args.plan]()
    t0 = time.monotonic()
    if getattr(args, "section", None):
        path = report.write_section(repo, plan, _abs(repo, args.work), _abs(repo, args.docs), args.section)
        print(f"paper: rewrote the {args.section} section of {path} and its figures in {time.monotonic() - t0:.0f} s")
        return 0
    path = report.write_report(repo, plan, _abs(repo, args.work), _abs(repo, args.docs))
    print(f"paper: wrote {path} and its figures in {time.monotonic() - t0:.0f} s")
    return 0


def cmd_maps(args) -> int:
    msgs = gridmaps.check_or_write(args.repo.resolve(), write=not args.check)
    for m in msgs:
        print(m)
    if args.check and msgs:
        return 1
    return 0


def main(argv: list[str] | None = None) -> int:
    try:
        parser = build_parser()  # the experiments' defaults need build/apq_params.json
    except ToolError as e:
        print(f"apq_tools.paper: error: {e}", file=sys.stderr)
        return 2
    args = parser.parse_args(argv)
    try:
        return {"run": cmd_run, "report": cmd_report, "maps": cmd_maps}[args.command](args)
    except OSError as e:  # e.g. a --docs or --work folder that cannot be written: a bad file, as a bad option
        print(f"apq_tools.paper {args.command}: error: {e}", file=sys.stderr)
        return 2
    except (RuntimeError, ValueError) as e:
        print(f"apq_tools.paper {args.command}: error: {e}", file=sys.stderr)
        return 1
