"""Analysing a set of logs into one results folder: per-run CSVs, the three
figures, summary.json and the side-by-side table printed to the user.

summary.json is a contract other scripts rely on, described by
summary.schema.json next to this file. Its "runs" entries are the
simulator's own records (sim/sim_summary.c, the batch runner's producer
too), completed by analysis.summarize; this module adds the file paths and
the header (who generated it, from which commit, when)."""
from __future__ import annotations

import json
import os
import sys
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from types import ModuleType

from . import __version__
from .analysis import eval_columns, eval_rows, summarize, trial_columns, trial_rows, write_csv
from .logs import RunLog, read_run_log, require_records
from .plots import PlotRun, plot_all
from .policy import draw_policy_figures
from .repo import git_commit

SUMMARY_NAME = "summary.json"
SCHEMA_PATH = Path(__file__).with_name("summary.schema.json")


def schema_errors(doc: dict) -> list[str]:
    """Where `doc` breaks summary.schema.json (empty when it does not)."""
    import jsonschema  # only here: the other commands do not need it

    validator = jsonschema.Draft202012Validator(json.loads(SCHEMA_PATH.read_text()))
    return [f"{'/'.join(map(str, e.absolute_path)) or '(document)'}: {e.message}"
            for e in sorted(validator.iter_errors(doc), key=lambda e: list(map(str, e.absolute_path)))]


@dataclass
class LogInput:
    path: Path
    init_hint: str | None = None  # used only when the log holds no robot report


def guess_init(path: Path) -> str | None:
    """`sim-run` names its logs <init>.lcmlog; hand-made logs may say it too."""
    name = path.name.lower()
    return "uninformed" if "uninformed" in name else "informed" if "informed" in name else None


def _stem(path: Path, taken: set[str]) -> str:
    base = path.name[:-len(".lcmlog")] if path.name.endswith(".lcmlog") else path.stem
    stem, n = base, 2
    while stem in taken:
        stem, n = f"{base}-{n}", n + 1
    taken.add(stem)
    return stem


def _labels(runs: list[dict]) -> list[str]:
    """The init names, made unique with the seed, then the position, if needed."""
    labels = [r["init"] or "unknown init" for r in runs]
    if len(set(labels)) < len(labels):
        labels = [f"{label} (seed {r['seed']})" for label, r in zip(labels, runs)]
    if len(set(labels)) < len(labels):
        labels = [f"{label} #{i + 1}" for i, label in enumerate(labels)]
    return labels


def analyze_logs(inputs: list[LogInput], out_dir: Path, types: ModuleType, repo: Path,
                 prefix: str = "APQ_", annotations: list[list[str]] | None = None, strict: bool = False,
                 map_path: Path | None = None, no_replay: str | None = None) -> dict:
    """Write CSVs, figures and summary.json for `inputs` into `out_dir`.

    `annotations` adds per-run notes (e.g. a process that failed during
    sim-run) to the run's message. With `strict`, a log without any record of
    a run is an error (for `analyze`: probably not an APQ log at all); sim-run
    reports such a run as incomplete instead. The learned policies' figures
    (policy.py) replay the runs with `repo`'s batch runner on `map_path`
    (default: maps/<the runs' map>.map of `repo`); `no_replay`, why they cannot (a robot that is not the
    project's: sim-run's cmd robots), noted in each run's message instead. Returns the summary document."""
    logs = [read_run_log(item.path, types, prefix) for item in inputs]
    if strict:
        for log in logs:
            require_records(log)
    out_dir.mkdir(parents=True, exist_ok=True)
    runs, taken = [], set()
    for i, (item, log) in enumerate(zip(inputs, logs)):
        run = summarize(log, types, item.init_hint)
        if annotations:
            run["message"] = "; ".join(filter(None, [*annotations[i], run["message"]]))
        stem = _stem(item.path, taken)
        trials_csv, evals_csv = out_dir / f"{stem}_trials.csv", out_dir / f"{stem}_evals.csv"
        write_csv(trials_csv, trial_columns(log.num_robots), trial_rows(log))
        write_csv(evals_csv, eval_columns(log), eval_rows(log))
        run["log"] = os.path.relpath(item.path, out_dir)
        run["trials_csv"] = trials_csv.name
        run["evals_csv"] = evals_csv.name
        runs.append(run)
    plot_all([_plot_run(label, run, log) for label, run, log in zip(_labels(runs), runs, logs)], out_dir)
    draw_policy_figures(repo, runs, _labels(runs), out_dir, map_path, no_replay)  # notes what it cannot draw
    doc = {
        "generated_by": f"apq_tools {__version__}",
        "commit": git_commit(repo),
        "created": datetime.now(timezone.utc).astimezone().isoformat(timespec="seconds"),
        "runs": runs,
    }
    for error in schema_errors(doc)[:5]:  # a bug of ours, said loudly; the document is still written
        print(f"apq_tools: warning: {SUMMARY_NAME} does not match {SCHEMA_PATH.name}: {error}", file=sys.stderr)
    tmp = out_dir / f".{SUMMARY_NAME}.tmp"
    tmp.write_text(json.dumps(doc, indent=2) + "\n")
    tmp.replace(out_dir / SUMMARY_NAME)  # readers never see a half-written contract file
    return doc


def _plot_run(label: str, run: dict, log: RunLog) -> PlotRun:
    stochastic = run.get("stochastic") or {}
    return PlotRun(label=label, init=run["init"], trials=log.trials, evals=log.evals,
                   converged_trial=run["converged_trial"], states_total=run["states_total"],
                   stochastic_tolerance=stochastic.get("tolerance"))


def _fmt_number(value, digits: int = 1) -> str:
    return "-" if value is None else f"{value:,.{digits}f}"


def format_table(runs: list[dict]) -> str:
    """The side-by-side comparison printed at the end of sim-run and analyze."""
    def explored(r):
        if not r["states_total"]:
            return f"{r['states_explored']}/?"
        return f"{r['states_explored']}/{r['states_total']} ({100.0 * r['states_explored'] / r['states_total']:.1f}%)"

    def rate(r):
        return _fmt_number(r["steps_total"] / r["wall_seconds"], 0) if r["wall_seconds"] else "-"

    def stores(r, cell):  # each robot's Q store, "-" for one that did not say
        return " ".join("-" if s is None else cell(s) for s in r.get("store") or [None, None])

    def optimum(r):
        o = r.get("optimal") or {}
        if o.get("sum") is None:
            return "-"
        return f"sum {o['sum']}, makespan {o['makespan']} (solo {' + '.join(map(str, o['shortest']))})"

    def final_eval(r):
        o = r.get("optimal") or {}
        if o.get("final_optimal") is None:
            return "-"
        arrivals = " + ".join("-" if a is None else str(a) for a in o["final_arrival"])
        missing = " (not both arrived)" if len(o["final_arrival"]) == 2 else " (not all arrived)"
        total = f" = {o['final_arrival_sum']}" if o["final_arrival_sum"] is not None else missing
        return f"{arrivals}{total}" + (" (optimal)" if o["final_optimal"] else " (not optimal)")

    def stochastic(cell):  # a row of the stochastic verdict: "-" for a run without it
        return lambda r: cell(r["stochastic"]) if r.get("stochastic") else "-"

    def known(value, digits=4):
        return "?" if value is None else f"{value:.{digits}f}"

    def regret(st):
        if st["regret"] is None:
            return "-"
        return f"{st['regret']:.4f} ({'within' if st['regret'] <= st['tolerance'] else 'over'} {st['tolerance']:g})"

    def method(st):
        if st["method"] is None:
            return "-"
        return st["method"] + (f" (95% +-{st['ci95']['sum']:.4f})" if st.get("ci95") else "")

    def stochastic_converged(st):
        return "not reached" if st["converged_trial"] is None else f"{st['converged_trial']:,}"

    stochastic_rows = [
        ("stochastic V*(start)", stochastic(lambda st: ("unknown" if st["v_opt"] is None else f"{st['v_opt']:.4f}")
                                                      + f" (search: {st['states_touched']:,}/"
                                                      f"{st['states_total']:,} states)")),
        ("stochastic final V(start)", stochastic(lambda st: "-" if st["v_policy"] is None else
                                                  f"{st['v_policy']['sum']:.4f}")),
        ("stochastic final regret", stochastic(regret)),
        ("stochastic Nash epsilons", stochastic(lambda st: "-" if st["nash_epsilon"] is None else
                                                 " ".join(known(e) for e in st["nash_epsilon"]))),
        ("stochastic method", stochastic(method)),
        ("stochastic converged at trial", stochastic(stochastic_converged)),
        ("evaluations within tolerance", stochastic(lambda st: f"{st['evaluations_within_tolerance']}")),
    ] if any(r.get("stochastic") for r in runs) else []

    rows = [
        ("status", lambda r: r["status"]),
        ("trials", lambda r: f"{r['trials']:,}"),
        ("states explored", explored),
        ("converged at trial", lambda r: "not reached" if r["converged_trial"] is None else f"{r['converged_trial']:,}"),
        ("mean trial length", lambda r: _fmt_number(r["mean_trial_length"]) + " steps"),
        ("final mean trial length", lambda r: _fmt_number(r["final_mean_trial_length"]) + " steps"),
        ("evaluations solved", lambda r: f"{r['evaluations_solved']}/{r['evaluations']}"),
        ("joint optimum (arrival steps)", optimum),
        ("final evaluation arrivals", final_eval),
        *stochastic_rows,
        ("Q checksums", lambda r: " ".join(c or "--------" for c in r["q_checksums"])),
        ("Q store used", lambda r: stores(r, lambda s: f"{s['kind']} {s['used']:,}/{s['capacity']:,}")),
        ("updates skipped", lambda r: stores(r, lambda s: f"{s['skipped_updates']:,}")),
        ("wall time", lambda r: _fmt_number(r["wall_seconds"]) + " s"),
        ("steps/s", rate),
        ("missing trial records", lambda r: str(r["missing_trial_records"])),
    ]
    header = ["", *_labels(runs)]
    table = [header, *[[name, *[cell(r) for r in runs]] for name, cell in rows]]
    widths = [max(len(row[i]) for row in table) for i in range(len(header))]
    lines = ["  ".join(cell.ljust(w) if i == 0 else cell.rjust(w) for i, (cell, w) in enumerate(zip(row, widths)))
             for row in table]
    lines.insert(1, "  ".join("-" * w for w in widths))
    notes = [f"{label}: {r['message']}" for label, r in zip(header[1:], runs) if r["message"]]
    return "\n".join(lines + notes)
