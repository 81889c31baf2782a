"""Command line: `sim-run`, `analyze`, `csv`, `verify`, `watch`, `docs-options` and `import-movingai`.

sim-run's run parameters, their ranges and defaults come from the C
programs' parameter table (build/apq_params.json, written by `make build`),
so a bad value is an argparse error (exit 2) before any process starts,
rather than a simulator that exits 2 in the middle of a half-started run.
The commands' modules are imported only when a command runs: matplotlib
takes a second to import, and --help or a typo should not wait for it."""
from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from . import movingai, sign
from .analysis import TRIAL_COLUMNS, format_csv, summarize, trial_columns, trial_rows
from .cmd_robot import CMD_PREFIX, cmd_robot_argv
from .logs import read_run_log, require_records
from .params import SIM_RUN, Param, Params, format_value, load_params
from .qemu_robot import QEMU_ROBOT_TIMEOUT_S
from .repo import DEFAULT_REPO, MAP_NAME, MAP_STARTS, STORES, SetupError, ToolError, import_types, is_map_path
from .verify import cmd_verify, require_verified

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


def _robot(text: str) -> str:
    """--robotK: host, qemu or cmd:PROGRAM ARGS... (runner.cmd_robot_argv)."""
    if text in ("host", "qemu"):
        return text
    if not text.startswith(CMD_PREFIX):
        raise argparse.ArgumentTypeError(f"expected host, qemu or cmd:PROGRAM ARGS..., got {text!r}")
    try:
        cmd_robot_argv(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(f"{text!r}: {e}") from None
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


def _argument(p: Param):
    """argparse's type, choices and help for one entry of the table."""
    kw = {"metavar": p.metavar, "default": p.default}
    if p.type == "real":
        kw["type"] = _number(float, p.min, p.max, "a number")
    elif p.type in ("int", "u64"):
        kw["type"] = _number(int, p.min, p.max, "an integer")
    elif p.type == "choice":
        kw["choices"] = list(p.choices)
    elif p.id == "MAP_NAME":
        kw["type"] = _map
    elif p.id == "PREFIX":
        kw["type"] = _prefix
    rng = f"; [{p.min:g}, {p.max:g}]" if p.type == "real" else f"; {p.min}..{p.max}" if p.type == "int" else ""
    choices = f"; {', '.join(p.choices)}" if p.choices else ""
    rom = "; built into the robots' ROM (make " + p.make_var + "=...)" if p.rom else ""
    kw["help"] = f"{p.help}{rng}{choices}{rom} (default {p.default})".replace("%", "%%")
    return kw


def _verify_options(p) -> None:
    p.add_argument("--key", type=Path, default=None, metavar="FILE",
                   help="the run's key file, to verify the logs with (default: run.key beside each log, where "
                        "sim-run writes it)")
    p.add_argument("--no-verify", action="store_true",
                   help="read the logs without verifying their signatures (e.g. the log of an --insecure run)")


def _common(p, params: Params) -> None:
    p.add_argument("--prefix", **_argument(params["PREFIX"]))
    p.add_argument("--repo", type=Path, default=DEFAULT_REPO, metavar="DIR",
                   help="repository root with build/ and maps/ (default: %(default)s)")


def build_parser(params: Params | None = None) -> argparse.ArgumentParser:
    params = params or load_params()
    parser = argparse.ArgumentParser(
        prog="python -m apq_tools",
        description="Run and analyse the APQ two-robot grid experiment (Burkov & Chaib-draa, section V).")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = sub.add_parser(
        "sim-run", help="run the experiment over LCM and analyse it",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Run the simulator and one process per robot of the map (2 to 4) over LCM for each\n"
                    "initialisation (the simulator writes the run's records into <init>.lcmlog itself),\n"
                    "then write CSVs, figures and\n"
                    "summary.json into OUT/<YYYYmmdd-HHMMSS>-<map>-s<seed>/ and point OUT/latest at it.\n"
                    "The run uses three LCM buses from --port P: steps on P, answers on P+1, records on P+2.",
        epilog="Files per init in the run folder: <init>.lcmlog (the records), <init>.steps.lcmlog (the step log,\n"
               "when asked for), <init>_trials.csv, <init>_evals.csv and each\n"
               "process's stderr (<init>.sim.stderr, <init>.robot0.stderr, ...); commands.txt lists the\n"
               "exact commands. Exit status: 0 all processes succeeded, 1 a process failed (the run is\n"
               "still analysed), 2 bad options or robots built for another world, 130 interrupted.")
    g = run.add_argument_group("experiment (defaults: the parameter table, build/apq_params.json)")
    for p in params.of(SIM_RUN):
        if not p.process:
            g.add_argument(p.option, dest=p.dest, **_argument(p))
    g = run.add_argument_group("running")
    g.add_argument("--port", **_argument(params["PORT"]))
    g.add_argument("--out", type=Path, default=None, metavar="DIR", help="folder of run folders (default: runs/ in the repo)")
    g.add_argument("--log-steps-max-trials", type=_number(int, 0, None, "an integer"), default=300, metavar="N",
                   help="also log every step's STEP, ACTION and ROBOT traffic, into <init>.steps.lcmlog, when "
                        "--trials <= N (default 300): an lcm-logger on the step bus and one on the answer bus, "
                        "which cost the run CPU; the records (RUN, TRIAL, EVAL, ROBOT, SUMMARY, SAMPLE) always go "
                        "to <init>.lcmlog, written by the simulator itself, so no logger can cost a record")
    g.add_argument("--log-steps", action="store_true",
                   help="the step log whatever --trials and --log-steps-max-trials say")
    run_id = params["RUN_ID"]
    g.add_argument("--run-id", type=_number(int, run_id.min, run_id.max, "an integer"), default=None, metavar="N",
                   help="run id every message carries (default: derived from seed and init, reproducible)")
    g.add_argument("--timeout", type=_number(float, 0.0, None, "a number"), default=0.0, metavar="S",
                   help="seconds for the whole invocation before the simulator is stopped; 0 = none (default 0)")
    silent = params["TIMEOUT"]
    g.add_argument("--robot-timeout", type=_number(float, silent.min, silent.max, "a number"), default=None,
                   metavar="S", help=f"the simulator's --timeout: a robot silent this long ends the run (default "
                                     f"{format_value(silent.default)} s with host robots, {QEMU_ROBOT_TIMEOUT_S:g} s "
                                     f"when a robot is the QEMU image, whose checksum of a large map's Q table "
                                     f"takes seconds)")
    g.add_argument("--stochastic", action="store_true",
                   help="apq_sim --stochastic: " + params["STOCHASTIC"].help.replace("%", "%%") +
                        "; the table and fig_evaluations.png show it (default off)")
    for i in range(len(MAP_STARTS)):  # APQ_MAX_ROBOTS; a map has 2 to 4 robots
        g.add_argument(f"--robot{i}", type=_robot, default="host", metavar="host|qemu|cmd:PROGRAM",
                       help=f"robot {i}: the host process, the Cortex-M4 image under QEMU behind the serial "
                            f"bridge (make qemu-robot builds it), or cmd:PROGRAM ARGS..., a program of your own "
                            f"(split like a shell would, no shell runs it; told the run in APQ_* environment "
                            f"variables, lcmtypes/README.md)" + ("; on a map of 3 or 4 robots" if i == 2 else
                                                                "; on a map of 4 robots" if i == 3 else "") +
                            " (default host)")
    g.add_argument("--store", choices=STORES, default="dense",
                   help="every robot's Q store (firmware/README.md, \"The sparse Q store\"): dense, or sparse, "
                        "a fixed table of slots: host robots build/maps-sparse/<map>/apq_robot (make robot "
                        "QSTORE=sparse), QEMU robots build/arm-sparse/<map>/apq_robot_uart.elf (make qemu-robot "
                        "QSTORE=sparse) (default dense)")
    g.add_argument("--key-file", type=Path, default=None, metavar="FILE",
                   help="the run's key (32 raw bytes or 64 hex digits; mode 0600), handed to every process; "
                        "linked as run.key in the run folder (default: a new random key per run, written to "
                        "run.key, mode 0600)")
    g.add_argument("--insecure", action="store_true",
                   help="every process runs with --insecure and accepts unsigned messages (e.g. an unsigned "
                        "third-party robot); without --key-file no key is made and nothing is signed; the records "
                        "logs are then analysed unverified")
    _common(g, params)

    ana = sub.add_parser("analyze", help="analyse existing logs into CSVs, figures and summary.json",
                         description="Analyse LCM logs of APQ runs (any mix of inits and seeds) the way sim-run "
                                     "does, e.g. logs of processes started by hand.")
    ana.add_argument("logs", nargs="+", type=Path, metavar="LOG", help="lcm-logger file of one run")
    ana.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder for the results (created)")
    ana.add_argument("--map", type=Path, default=None, metavar="FILE", dest="map_file",
                     help="the runs' map file, for the learned policies' figures (default: maps/<map>.map of "
                          "--repo, the map the RUN record names)")
    _verify_options(ana)
    _common(ana, params)

    table = sub.add_parser("csv", help="write a log's per-trial table as CSV",
                           description="Write the per-trial table (" + ", ".join(TRIAL_COLUMNS) + ") of one log.")
    table.add_argument("log", type=Path, metavar="LOG", help="lcm-logger file of one run")
    table.add_argument("--out", type=Path, default=None, metavar="FILE", help="CSV file (default: stdout)")
    _verify_options(table)
    _common(table, params)

    v = sub.add_parser(
        "verify", help="check that every event of a log is a signed message of the run",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Check every event of an LCM log of a keyed run: signed (the 24-byte trailer of\n"
                    "lcmtypes/README.md, \"Signed messages\"), its MAC right under the key, its sender one its\n"
                    "channel expects (the simulator for STEP and the records, robot k for robot k's ACTION and\n"
                    "ROBOT) and its counter above that sender's last one in the log.",
        epilog="Exit status: 0 every event verified (their count is printed); 1 an event does not (the first\n"
               "is named: its place, channel, timestamp and why); 2 bad options, or an unreadable log or key.")
    v.add_argument("log", type=Path, metavar="LOG", help="LCM log file (e.g. runs/latest/informed.lcmlog)")
    v.add_argument("--key", type=Path, default=None, metavar="FILE",
                   help="the run's key file (default: run.key beside LOG, where sim-run writes it)")
    order = v.add_mutually_exclusive_group()
    order.add_argument("--any-order", action="store_const", const=True, dest="order", default=None,
                       help="a sender's counters need only be distinct, not increasing: the rule for a step log "
                            "(<init>.steps.lcmlog), which lcm-logger captured and which can hold a sender's "
                            "datagrams out of order (default: this rule for a log whose first 1,000 events hold "
                            "STEP or ACTION traffic, the increasing one for any other, such as a records log, "
                            "which the simulator writes in order)")
    order.add_argument("--in-order", action="store_const", const=False, dest="order",
                       help="each sender's counters must increase, whatever the log holds")
    _common(v, params)

    w = sub.add_parser(
        "watch", help="live view of a running system (or of a replay) from another terminal",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Attach to a running system and redraw, a few times a second: the map with walls, goals\n"
                    "and both robots' cells (from the simulator's SAMPLE snapshot), the trial, states explored,\n"
                    "the last evaluations, convergence and a sparkline of recent trial lengths (from the RUN,\n"
                    "TRIAL and EVAL records). Listens to the records bus only (port P+2 of the run's port P),\n"
                    "so it never receives a step datagram. Works the same on a replay of a records log onto\n"
                    "that bus: lcm-logplayer -l 'udpm://239.255.76.67:7669?ttl=0' runs/latest/informed.lcmlog\n"
                    "With --key runs/latest/run.key it draws only the records the simulator signed with the run's\n"
                    "key (a counter above its last) and counts the others: forged, replayed, unsigned.",
        epilog="The map is maps/<name>.map of --repo, named by the RUN record (attach before the run starts,\n"
               "or give --map FILE), drawn only when its hash is the run's. Exit status: 0; 1 when --frames or\n"
               "--until-end heard nothing or --timeout came first; 2 bad options or key file. Ctrl-C ends it.")
    w.add_argument("--lcm-url", default=None, metavar="URL",
                   help="LCM URL of the run, as given to its processes; the records bus is derived from it (a udpm "
                        "URL with port P: port P+2) (default: the sim-run URL of --port)")
    w.add_argument("--records-url", default=None, metavar="URL",
                   help="LCM URL of the records bus itself, when the run set it (apq_sim --records-url)")
    port = params["PORT"]
    w.add_argument("--port", type=_number(int, port.min, port.max, "a port number"), default=7667, metavar="PORT",
                   help="the run's port when no --lcm-url: udpm://239.255.76.67:PORT?ttl=0, the records on PORT+2 "
                        "(default 7667)")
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
    w.add_argument("--key", type=Path, default=None, metavar="FILE",
                   help="the run's key file (sim-run: runs/<run>/run.key): draw only records the simulator signed "
                        "with it, and count the others (default: nothing checked)")
    _common(w, params)

    d = sub.add_parser(
        "docs-options", help="rewrite the options tables of docs/USAGE.md from build/apq_params.json (make docs)",
        description="Rewrite the generated options tables of a usage file (between its marker comments) from the\n"
                    "parameter table the build exports (build/apq_params.json) and the Makefile's sim-run options.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="Exit status: 0 written (or, with --check, up to date); 1 --check found it stale; 2 bad options.")
    d.add_argument("file", nargs="?", type=Path, default=None, metavar="FILE",
                   help="the file to rewrite (default: docs/USAGE.md of --repo)")
    d.add_argument("--check", action="store_true", help="write nothing; exit 1 when FILE's tables are stale")
    d.add_argument("--repo", type=Path, default=DEFAULT_REPO, metavar="DIR",
                   help="repository root with build/ and the Makefile (default: %(default)s)")

    c = sub.add_parser("compare-learners", help="APQ against independent Q-learning in the PettingZoo world: "
                                                "learning curves and a table",
                       description=_learners_doc(), formatter_class=argparse.RawDescriptionHelpFormatter,
                       epilog="Exit status: 0 written; 2 bad options, or a map whose policy library or ROM does not "
                              "fit (make build; make robot policy-lib MAP=... for maps/multi/).")
    _add_learner_arguments(c)

    m = sub.add_parser("import-movingai", help="convert a MovingAI benchmark map and scenario into a map of 2..4 "
                                               "robots", description=movingai.DESCRIPTION, epilog=movingai.EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    movingai.add_arguments(m)
    return parser


def _learners_doc() -> str:
    return ("Train APQ (the robot core, informed and uninformed) and independent Q-learning on each map through\n"
            "the PettingZoo environment (apq_tools.env), with the same world seed, trials and schedules; write\n"
            "fig_learners.png (steps per trial against trial), learners.md and learners.csv (the table) and\n"
            "learners_trials.csv into --out.")


def _add_learner_arguments(p) -> None:
    from .learners import add_arguments  # imports numpy, the env and the policy only when asked
    add_arguments(p)


def cmd_compare_learners(args) -> int:
    from .learners import run
    return run(args)


def cmd_sim_run(args) -> int:
    from .repo import resolve_map
    from .runner import RunConfig, sim_run

    values = {p.id: getattr(args, p.dest) for p in load_params().of(SIM_RUN) if not p.process}
    repo = args.repo.resolve()
    try:
        map_name, map_path = resolve_map(repo, values.pop("MAP_NAME"))
    except ToolError as e:  # a bad --map: an option error, before anything starts
        print(f"apq_tools sim-run: error: {e}", file=sys.stderr)
        return 2
    cfg = RunConfig(
        repo=repo, map_name=map_name, map_path=map_path, inits=INITS[values.pop("INIT_RUN")],
        values=values, port=args.port, out=(args.out or args.repo / "runs").resolve(),
        log_steps_max_trials=args.log_steps_max_trials, prefix=args.prefix, run_id=args.run_id, timeout=args.timeout,
        robots=tuple(getattr(args, f"robot{i}") for i in range(len(MAP_STARTS))), store=args.store, log_steps=args.log_steps,
        robot_timeout=args.robot_timeout, stochastic=args.stochastic, key_file=args.key_file,
        insecure=args.insecure)
    return sim_run(cfg)


def cmd_analyze(args) -> int:
    from .summary import LogInput, analyze_logs, format_table, guess_init

    types = import_types(args.repo)
    if not args.no_verify:
        require_verified(args.logs, args.key, types, args.prefix)
    doc = analyze_logs([LogInput(p, guess_init(p)) for p in args.logs], args.out, types, args.repo, args.prefix,
                       strict=True, map_path=args.map_file)
    print(format_table(doc["runs"]))
    print(f"\nresults: {args.out}/ (summary.json, fig_*.png, greedy.gif, *_trials.csv, *_evals.csv)")
    return 0


def cmd_csv(args) -> int:
    types = import_types(args.repo)
    if not args.no_verify:
        require_verified([args.log], args.key, types, args.prefix)
    log = read_run_log(args.log, types, args.prefix)
    require_records(log)
    text = format_csv(trial_columns(log.num_robots), trial_rows(log))
    if args.out is None:
        sys.stdout.write(text)
    else:
        args.out.write_text(text)
        run = summarize(log, types)
        print(f"{args.out}: {len(log.trials)} trial rows ({run['missing_trial_records']} trial records missing)",
              file=sys.stderr)
    return 0


def cmd_watch(args) -> int:
    from .buses import BusError, bus_urls, lcm_url
    from .watch import watch

    types = import_types(args.repo)
    if not hasattr(types, "sample_t"):
        raise ToolError("the generated LCM types lack sample_t (lcmtypes/apq_sample_t.lcm): run `make build`")
    try:
        url = bus_urls(args.lcm_url or lcm_url(args.port), records=args.records_url)["records"]
    except BusError as e:
        raise SetupError(str(e)) from None
    key = None
    if args.key is not None:
        try:
            key = sign.read_key(args.key)
        except sign.KeyFileError as e:
            raise SetupError(str(e)) from None
    plain = args.plain or not sys.stdout.isatty()
    ascii_only = args.ascii or (sys.stdout.encoding or "").lower().replace("-", "") != "utf8"
    return watch(url, args.prefix, types, args.repo.resolve(), args.map_file,
                 args.rate, args.frames, args.until_end, plain, ascii_only, args.timeout, key=key)


def cmd_docs_options(args) -> int:
    from .docs_options import USAGE, render

    repo = args.repo.resolve()
    path = args.file or repo / USAGE
    text = path.read_text()
    new = render(repo, load_params(repo), build_parser(load_params(repo)), text)
    if args.check:
        if new != text:
            print(f"{path}: the options tables are stale: run `make docs`", file=sys.stderr)
            return 1
        return 0
    if new != text:
        path.write_text(new)
        print(f"{path}: options tables rewritten", file=sys.stderr)
    return 0


COMMANDS = {"sim-run": cmd_sim_run, "analyze": cmd_analyze, "csv": cmd_csv, "verify": cmd_verify, "watch": cmd_watch,
            "docs-options": cmd_docs_options, "import-movingai": movingai.run,
            "compare-learners": cmd_compare_learners}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["import-movingai"]:  # needs no parameter table, so it works before `make build`
        return movingai.main(argv[1:])
    if argv[:1] == ["sweep"]:  # its own parser (apq_tools/sweep.py); Dask is imported only when it runs
        from . import sweep
        return sweep.main(argv[1:])
    try:
        parser = build_parser()
    except ToolError as e:  # no build/apq_params.json: not built yet
        print(f"apq_tools: error: {e}", file=sys.stderr)
        return 2
    args = parser.parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except ToolError as e:
        print(f"apq_tools {args.command}: error: {e}", file=sys.stderr)
        return e.exit_code
    except OSError as e:  # e.g. an --out folder that cannot be written: a bad file, as a bad option
        print(f"apq_tools {args.command}: error: {e.filename or ''}: {e.strerror or e}", file=sys.stderr)
        return 2
