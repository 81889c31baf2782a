"""Command line: `sim-run`, `analyze` and `csv`.

Option ranges repeat the C programs' own checks, so a bad value is an
argparse error (exit 2) before any process starts, rather than a simulator
that exits 2 in the middle of a half-started run. The commands' modules are
imported only when a command runs: matplotlib takes a second to import, and
--help or a typo should not wait for it."""
from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from .analysis import TRIAL_COLUMNS, format_csv, summarize, trial_rows
from .logs import read_run_log, require_records
from .repo import DEFAULT_REPO, MAP_NAME, ToolError, import_types, is_map_path

INITS = {"informed": ["informed"], "uninformed": ["uninformed"], "both": ["uninformed", "informed"]}


def _number(kind, lo, hi, what: str):
    """An argparse type: `kind` within [lo, hi] (hi None: unbounded)."""
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if value != value or value < lo or (hi is not None and value > hi):  # value != value: NaN
            bound = f"at least {lo}" if hi is None else f"in [{lo}, {hi}]"
            raise argparse.ArgumentTypeError(f"{text} is out of range: must be {bound}")
        return value
    return parse


def _prefix(text: str) -> str:
    if not re.fullmatch(r"[A-Za-z0-9_./-]{1,60}", text):
        raise argparse.ArgumentTypeError("a channel prefix is 1..60 of A-Z a-z 0-9 _ . / -")
    return text


def _map(text: str) -> str:
    """A map name (maps/NAME.map) or the path of a .map file elsewhere."""
    if not is_map_path(text):
        if not MAP_NAME.fullmatch(text) or text.startswith("."):
            raise argparse.ArgumentTypeError(f"a map name like 5x5 (maps/NAME.map) or the path of a .map file, "
                                             f"got {text!r}")
        return text
    path = Path(text)
    name = path.name[:-len(".map")] if path.name.endswith(".map") else ""
    if not name:
        raise argparse.ArgumentTypeError(f"{text}: a map file's name ends in .map")
    if not MAP_NAME.fullmatch(name):
        raise argparse.ArgumentTypeError(f"{text}: a map's file name may use only A-Z a-z 0-9 _ . - "
                                         f"(it names build/maps/<name>/)")
    if not path.is_file():
        raise argparse.ArgumentTypeError(f"{text}: no such map file")
    return text


def _common(p) -> None:
    p.add_argument("--prefix", type=_prefix, default="APQ_", metavar="P", help="LCM channel prefix (default APQ_)")
    p.add_argument("--repo", type=Path, default=DEFAULT_REPO, metavar="DIR",
                   help="repository root with build/ and maps/ (default: %(default)s)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m apq_tools",
        description="Run and analyse the APQ two-robot grid experiment (Burkov & Chaib-draa, section V).")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = sub.add_parser(
        "sim-run", help="run the experiment over LCM and analyse it",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Run the simulator and two robots over LCM for each initialisation, log the traffic\n"
                    "with lcm-logger, then write CSVs, figures and summary.json into\n"
                    "OUT/<YYYYmmdd-HHMMSS>-<map>-s<seed>/ and point OUT/latest at it.",
        epilog="Files per init in the run folder: <init>.lcmlog, <init>_trials.csv, <init>_evals.csv and each\n"
               "process's stderr (<init>.sim.stderr, <init>.robot0.stderr, ...); commands.txt lists the\n"
               "exact commands. Exit status: 0 all processes succeeded, 1 a process failed (the run is\n"
               "still analysed), 2 bad options, 130 interrupted.")
    g = run.add_argument_group("experiment")
    g.add_argument("--map", type=_map, default="5x5", metavar="MAP",
                   help="a map NAME, maps/NAME.map, or the path of any DIR/NAME.map; the robot is "
                        "build/maps/NAME/apq_robot (make robot MAP=... builds it) (default 5x5)")
    g.add_argument("--init", choices=sorted(INITS), default="both",
                   help="Q-value initialisation; both = uninformed then informed, same seed (default both)")
    g.add_argument("--trials", type=_number(int, 1, 100_000_000, "an integer"), default=20000, metavar="N",
                   help="learning trials (default 20000, as the Makefile and the simulator)")
    g.add_argument("--seed", type=_number(int, 0, 2**64 - 1, "an integer"), default=1, metavar="N",
                   help="seed of the world and of both robots (default 1)")
    g.add_argument("--alpha0", type=_number(float, 1 / 65536, 1.0, "a number"), default=0.5, metavar="A",
                   help="initial learning rate, (0, 1] (default 0.5)")
    g.add_argument("--alpha-decay", type=_number(int, 0, 1_000_000_000, "an integer"), default=2000, metavar="D",
                   help="alpha_t = alpha0*D/(D+t) for t trials done; 0 = constant (default 2000)")
    g.add_argument("--epsilon0", type=_number(float, 0.0, 1.0, "a number"), default=0.1, metavar="E",
                   help="initial exploration probability, [0, 1] (default 0.1)")
    g.add_argument("--epsilon-decay", type=_number(int, 0, 1_000_000_000, "an integer"), default=500, metavar="D",
                   help="same schedule for epsilon (default 500)")
    g.add_argument("--sample", type=_number(int, 1, 255, "an integer"), default=4, metavar="L",
                   help="Adaptive Play history sample size l, at most the robot's history length (default 4)")
    g.add_argument("--eval-every", type=_number(int, 1, 100_000_000, "an integer"), default=50, metavar="K",
                   help="learning trials between greedy evaluations (default 50)")
    g.add_argument("--step-cap", type=_number(int, 1, 10_000_000, "an integer"), default=2000, metavar="N",
                   help="steps before a learning trial fails (default 2000)")
    g.add_argument("--footprint", type=_number(float, 0.01, 0.99, "a number"), default=0.4, metavar="F",
                   help="robot footprint side in cells (default 0.4)")
    g.add_argument("--success", type=_number(float, 1e-6, 1.0, "a number"), default=0.9, metavar="P",
                   help="probability that a move succeeds; the robots' ROM is built for make SUCCESS (default 0.9)")
    g.add_argument("--reward-step", type=_number(float, -100.0, -1e-4, "a negative number"), default=-0.04,
                   metavar="R", help="reward of every action off the goal; the robots' ROM is built for make "
                                     "REWARD_STEP (default -0.04)")
    g.add_argument("--stop-when-converged", type=_number(int, 0, 1_000_000, "an integer"), default=0, metavar="N",
                   help="stop after N solved evaluations in a row; 0 = never (default 0)")
    g = run.add_argument_group("running")
    g.add_argument("--port", type=_number(int, 1024, 65535, "a port number"), default=7667, metavar="PORT",
                   help="UDP port: LCM URL udpm://239.255.76.67:PORT?ttl=0 (default 7667)")
    g.add_argument("--out", type=Path, default=None, metavar="DIR", help="folder of run folders (default: runs/ in the repo)")
    g.add_argument("--log-steps-max-trials", type=_number(int, 0, None, "an integer"), default=300, metavar="N",
                   help="also log every step's STEP/ACTION traffic, into <init>.steps.lcmlog, when --trials <= N "
                        "(default 300); the records (the TRIAL, EVAL, ROBOT and RUN channels) always go to <init>.lcmlog through "
                        "a logger of their own, so the step traffic, which keeps long runs' logs large and can "
                        "overflow a logger's queue, never costs a record")
    g.add_argument("--run-id", type=_number(int, 1, 2**63 - 1, "an integer"), default=None, metavar="N",
                   help="run id every message carries (default: derived from seed and init, reproducible)")
    g.add_argument("--timeout", type=_number(float, 0.0, None, "a number"), default=0.0, metavar="S",
                   help="seconds for the whole invocation before the simulator is stopped; 0 = none (default 0)")
    _common(g)

    ana = sub.add_parser("analyze", help="analyse existing logs into CSVs, figures and summary.json",
                         description="Analyse LCM logs of APQ runs (any mix of inits and seeds) the way sim-run "
                                     "does, e.g. logs of processes started by hand.")
    ana.add_argument("logs", nargs="+", type=Path, metavar="LOG", help="lcm-logger file of one run")
    ana.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder for the results (created)")
    _common(ana)

    table = sub.add_parser("csv", help="write a log's per-trial table as CSV",
                           description="Write the per-trial table (" + ", ".join(TRIAL_COLUMNS) + ") of one log.")
    table.add_argument("log", type=Path, metavar="LOG", help="lcm-logger file of one run")
    table.add_argument("--out", type=Path, default=None, metavar="FILE", help="CSV file (default: stdout)")
    _common(table)
    return parser


def cmd_sim_run(args) -> int:
    from .repo import resolve_map
    from .runner import RunConfig, sim_run

    repo = args.repo.resolve()
    try:
        map_name, map_path = resolve_map(repo, args.map)
    except ToolError as e:  # a bad --map: an option error, before anything starts
        print(f"apq_tools sim-run: error: {e}", file=sys.stderr)
        return 2
    cfg = RunConfig(
        repo=repo, map_name=map_name, map_path=map_path, inits=INITS[args.init], trials=args.trials, seed=args.seed,
        alpha0=args.alpha0, alpha_decay=args.alpha_decay, epsilon0=args.epsilon0, epsilon_decay=args.epsilon_decay,
        sample=args.sample, eval_every=args.eval_every, step_cap=args.step_cap, footprint=args.footprint,
        success=args.success, reward_step=args.reward_step, stop_when_converged=args.stop_when_converged,
        port=args.port,
        out=(args.out or args.repo / "runs").resolve(), log_steps_max_trials=args.log_steps_max_trials,
        prefix=args.prefix, run_id=args.run_id, timeout=args.timeout)
    return sim_run(cfg)


def cmd_analyze(args) -> int:
    from .summary import LogInput, analyze_logs, format_table, guess_init

    types = import_types(args.repo)
    doc = analyze_logs([LogInput(p, guess_init(p)) for p in args.logs], args.out, types, args.repo, args.prefix,
                       strict=True)
    print(format_table(doc["runs"]))
    print(f"\nresults: {args.out}/ (summary.json, fig_*.png, *_trials.csv, *_evals.csv)")
    return 0


def cmd_csv(args) -> int:
    types = import_types(args.repo)
    log = read_run_log(args.log, types, args.prefix)
    require_records(log)
    text = format_csv(TRIAL_COLUMNS, trial_rows(log))
    if args.out is None:
        sys.stdout.write(text)
    else:
        args.out.write_text(text)
        run = summarize(log, types)
        print(f"{args.out}: {len(log.trials)} trial rows ({run['missing_trial_records']} trial records missing)",
              file=sys.stderr)
    return 0


COMMANDS = {"sim-run": cmd_sim_run, "analyze": cmd_analyze, "csv": cmd_csv}


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except ToolError as e:
        print(f"apq_tools {args.command}: error: {e}", file=sys.stderr)
        return 1
    except OSError as e:  # e.g. an --out folder that cannot be written
        print(f"apq_tools {args.command}: error: {e.filename or ''}: {e.strerror or e}", file=sys.stderr)
        return 1
