"""Command line: `sim-run`, `analyze`, `csv` and `watch`.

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
from .repo import DEFAULT_REPO, ToolError, import_types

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


def _map_name(text: str) -> str:
    if not re.fullmatch(r"[A-Za-z0-9_.-]+", text) or text.startswith("."):
        raise argparse.ArgumentTypeError(f"a map name like 5x5 (maps/NAME.map), got {text!r}")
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
    g.add_argument("--map", type=_map_name, default="5x5", metavar="NAME",
                   help="map NAME: maps/NAME.map, robot build/maps/NAME/apq_robot (default 5x5)")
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

    w = sub.add_parser(
        "watch", help="live view of a running system (or of a replay) from another terminal",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Attach to a running system and redraw, a few times a second: the map with walls, goals\n"
                    "and both robots' cells (from the simulator's SAMPLE snapshot), the trial, states explored,\n"
                    "the last evaluations, convergence and a sparkline of recent trial lengths (from the RUN,\n"
                    "TRIAL and EVAL records). Listens to those channels only, never to the step traffic.\n"
                    "Works the same on a replay: lcm-logplayer -l URL runs/latest/informed.lcmlog",
        epilog="The map is maps/<name>.map of --repo, named by the RUN record (attach before the run starts,\n"
               "or give --map FILE), drawn only when its hash is the run's. Exit status: 0; 1 when --frames or\n"
               "--until-end heard nothing or --timeout came first; 2 bad options. Ctrl-C ends it.")
    w.add_argument("--lcm-url", default=None, metavar="URL",
                   help="LCM URL of the run (default: the sim-run URL of --port)")
    w.add_argument("--port", type=_number(int, 1024, 65535, "a port number"), default=7667, metavar="PORT",
                   help="the run's port when no --lcm-url: udpm://239.255.76.67:PORT?ttl=0 (default 7667)")
    w.add_argument("--map", type=Path, default=None, metavar="FILE", dest="map_file",
                   help="the map file to draw (default: maps/<the RUN record's map_name>.map)")
    w.add_argument("--rate", type=_number(float, 0.2, 30.0, "a number"), default=4.0, metavar="HZ",
                   help="frames per second (default 4)")
    w.add_argument("--frames", type=_number(int, 1, None, "an integer"), default=None, metavar="N",
                   help="stop after N frames")
    w.add_argument("--until-end", action="store_true", help="stop after the frame that shows the run's end")
    w.add_argument("--timeout", type=_number(float, 0.0, None, "a number"), default=0.0, metavar="S",
                   help="stop after S seconds; 0 = never (default 0)")
    w.add_argument("--plain", action="store_true",
                   help="print each frame as text after a '---- frame N' line, no screen control "
                        "(the default when stdout is not a terminal)")
    w.add_argument("--ascii", action="store_true", help="ASCII only (the default when stdout is not UTF-8)")
    _common(w)
    return parser


def cmd_sim_run(args) -> int:
    from .runner import RunConfig, sim_run

    cfg = RunConfig(
        repo=args.repo.resolve(), map_name=args.map, inits=INITS[args.init], trials=args.trials, seed=args.seed,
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


def cmd_watch(args) -> int:
    from .capture import lcm_url
    from .watch import watch

    types = import_types(args.repo)
    if not hasattr(types, "sample_t"):
        raise ToolError("the generated LCM types lack sample_t (lcmtypes/apq_sample_t.lcm): run `make build`")
    plain = args.plain or not sys.stdout.isatty()
    ascii_only = args.ascii or (sys.stdout.encoding or "").lower().replace("-", "") != "utf8"
    return watch(args.lcm_url or lcm_url(args.port), args.prefix, types, args.repo.resolve(), args.map_file,
                 args.rate, args.frames, args.until_end, plain, ascii_only, args.timeout)


COMMANDS = {"sim-run": cmd_sim_run, "analyze": cmd_analyze, "csv": cmd_csv, "watch": cmd_watch}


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
