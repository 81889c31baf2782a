"""`sim-run`: one experiment end to end over LCM.

For each initialisation: start one robot process per robot of the map (its
letters A-D: 2 to 4) and wait for their hellos on
the answer bus (so a robot that refuses its options fails in a second, not
after the simulator's 30 s first-step timeout), run the simulator with its
progress lines passed through, stop everything in order, then analyse all
logs into the run folder.

Every run is keyed (issue 18, lcmtypes/README.md "Signed messages"): a new
random key per invocation in the run folder's run.key (mode 0600 from its
creation), or the user's --key-file, linked there; every process is given
its path (--key-file; a cmd: robot APQ_KEY_FILE), never the key, and
--insecure runs unsigned. The records logs are verified with it before the
analysis (a log that does not verify fails the run, and is said).

The records log (<init>.lcmlog) is the simulator's own: it writes every
record into it with LCM's log writer (--records-log) before publishing it,
so no record can be lost to a listener's queue, and missing_trial_records is
0 by construction. The run's three buses (buses.py) keep everything else off
the step traffic: nothing but the simulator and the robots receives a step
datagram, unless the step log is asked for (runs of at most
--log-steps-max-trials trials, or --log-steps). Then an lcm-logger on the
step bus and one on the answer bus record it, each proven to record by
probes before the run and after it, and the two files are merged into
<init>.steps.lcmlog; they cost the run CPU but cannot cost it a record.

Every child runs in a process group of its own: a Ctrl-C at the terminal
reaches only this process, which then stops the simulator with SIGINT (so it
still writes and publishes its ABORTED record), shuts the rest down in order
and analyses what was recorded. Not a session of its own: with the kernel's
autogroup scheduling every session is a separate scheduling group, and on a
busy machine a logger then loses many more datagrams (measured with the
earlier records logger: about 10% of the records of a step-logged run
instead of <1%)."""
from __future__ import annotations

import collections
import os
import shlex
import shutil
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType

import lcm

from .buses import CHANNELS, bus_urls, lcm_url
from .cmd_robot import cmd_robot_argv, robot_kind
from .capture import LogCapture, channel_regex, count_channel, merge_logs
from .logs import PROBE_CHANNEL
from .params import SIM_RUN, format_value, load_params, q16, q16_text
from .qemu_robot import QEMU_ROBOT_TIMEOUT_S, check_qemu_setup, qemu_robot_argv
from .repo import (SetupError, ToolError, batch_binary, fnv1a32, fnv1a64, import_types, map_robots, robot_binary,
                   rom_dir, rom_values, sim_binary)
from .sign import KEY_ENV, KEY_FILE_NAME, KeyFileError, read_key, write_new_key
from .summary import LogInput, analyze_logs, format_table
from .verify import verify_log

LOGGER_START_TIMEOUT = 10.0  # s for a step logger to record its first probe
HELLO_TIMEOUT = 10.0         # s for every robot to say it is up
ROBOT_EXIT_GRACE = 5.0       # s; robots leave 1 s after the simulator's SHUTDOWN goes quiet
SIM_STOP_GRACE = 5.0         # s between SIGINT and SIGKILL of the simulator
FINAL_SYNC_TIMEOUT = 10.0    # s for a step logger to write the last probe
STDERR_TAIL_LINES = 5


@dataclass
class RunConfig:
    repo: Path
    map_name: str        # names the robot build, build/maps/<map_name>/
    map_path: Path       # the map file: maps/<map_name>.map or anywhere
    inits: list[str]
    # The run parameters by table id (TRIALS, SEED, ALPHA0, ..., GAMMA, SUCCESS, REWARD_STEP):
    # sim-run's entries of build/apq_params.json other than the map and the init.
    values: dict
    port: int
    out: Path
    log_steps_max_trials: int
    prefix: str
    run_id: int | None
    timeout: float  # whole invocation, seconds; 0 = none
    # Per robot id: "host" process, "qemu" (the ARM image) or "cmd:PROGRAM ARGS..." (a program of the
    # user's, cmd_robot_env); entries from the map's robot count on are unused (and must be "host").
    robots: tuple[str, ...] = ("host", "host")
    store: str = "dense"  # every robot's Q store: "dense" or "sparse" (firmware/qstore.mk)
    log_steps: bool = False  # the step log whatever the trials (--log-steps)
    robot_timeout: float | None = None  # apq_sim --timeout; None: the table's, or QEMU_ROBOT_TIMEOUT_S with QEMU
    stochastic: bool = False  # apq_sim --stochastic: the stochastic verdict beside the deterministic one
    # The run's key (--key-file, make KEY_FILE=): None makes a new one per run in the run folder (run.key).
    key_file: Path | None = None
    insecure: bool = False  # --insecure (make INSECURE=1): every process accepts unsigned messages; no key unless
    # key_file. Set by sim_run: the key file every process of this invocation reads (None: insecure, no key).
    key_path: Path | None = None

    @property
    def sim_robot_timeout(self) -> float | None:
        """The simulator's silent-robot timeout, None for its own default."""
        if self.robot_timeout is not None:
            return self.robot_timeout
        return QEMU_ROBOT_TIMEOUT_S if "qemu" in self.map_robots else None

    @property
    def num_robots(self) -> int:
        """The map's robot count (its letters A-D): one robot process each."""
        return map_robots(self.map_path.read_text(errors="replace"))

    @property
    def map_robots(self) -> tuple[str, ...]:
        """host or qemu for each robot of the map."""
        return tuple(self.robots[i] if i < len(self.robots) else "host" for i in range(self.num_robots))

    @property
    def trials(self) -> int:
        return self.values["TRIALS"]

    @property
    def seed(self) -> int:
        return self.values["SEED"]


@dataclass
class Outcome:
    init: str
    log_path: Path
    failures: list[str] = field(default_factory=list)
    interrupted: bool = False


def derive_run_id(seed: int, init: str) -> int:
    """A reproducible run id per (seed, init): FNV-1a 64 of "seed/init",
    kept positive for the processes' int64 option. Different inits get
    different ids, so a straggling message of one sub-run cannot be taken
    for the next one's."""
    return (fnv1a64(f"{seed}/{init}".encode()) & 0x7FFFFFFFFFFFFFFF) or 1


def make_run_folder(out: Path, map_name: str, seed: int) -> Path:
    """runs/<YYYYmmdd-HHMMSS>-<map>-s<seed>/ (suffixed if that exists), and
    runs/latest pointing at it, replaced atomically."""
    out.mkdir(parents=True, exist_ok=True)
    base = f"{time.strftime('%Y%m%d-%H%M%S')}-{map_name}-s{seed}"
    folder, n = out / base, 2
    while True:
        try:
            folder.mkdir()
            break
        except FileExistsError:
            folder, n = out / f"{base}-{n}", n + 1
    tmp = out / f".latest.{os.getpid()}"
    tmp.unlink(missing_ok=True)
    tmp.symlink_to(folder.name)
    tmp.replace(out / "latest")
    return folder


def check_setup(cfg: RunConfig) -> list[str]:
    """Fail early on a missing build or on robots whose ROM was built for another
    world (SetupError, exit 2); return warnings about odd but valid setups."""
    make_robot = f"run `make robot MAP={cfg.map_path}" + (" QSTORE=sparse`" if cfg.store == "sparse" else "`")
    robot = robot_binary(cfg.repo, cfg.map_name, cfg.store)
    batch = batch_binary(cfg.repo, cfg.map_name, cfg.store)
    needed = [(cfg.map_path, f"map file for --map {cfg.map_name}"),
              (sim_binary(cfg.repo), "simulator (run `make build`)"),
              (robot, f"{'sparse-store ' if cfg.store == 'sparse' else ''}robot for map {cfg.map_name} ({make_robot})"),
              (batch, f"batch runner for map {cfg.map_name} ({make_robot}; it tells what the robots' ROM "
                      f"was built for)")]
    for path, what in needed:
        if not path.exists():  # a missing map is a bad --map (exit 2), a missing build a failure (1)
            raise (SetupError if path == cfg.map_path else ToolError)(f"{what} not found: {path}")
    n = cfg.num_robots
    extra = [i for i, kind in enumerate(cfg.robots) if i >= n and kind != "host"]
    if extra:
        raise SetupError(f"ROBOT{extra[0]}={cfg.robots[extra[0]]} (--robot{extra[0]}), but map {cfg.map_name} has "
                         f"{n} robots (ids 0..{n - 1})")
    if "qemu" in cfg.map_robots:
        check_qemu_setup(cfg.repo, cfg.map_name, cfg.store)
    for i, spec in enumerate(cfg.map_robots):
        if robot_kind(spec) == "cmd":
            program = cmd_robot_argv(spec)[0]
            if shutil.which(program, path=cmd_robot_path()) is None:
                raise SetupError(f"ROBOT{i}={spec} (--robot{i}): no program {program!r} (not an executable file, "
                                 f"nor found in PATH)")
    built = rom_values(batch, make_robot)
    if built.map_hash != fnv1a32(cfg.map_path.read_bytes()):
        raise ToolError(f"{robot} was built for another {cfg.map_name}.map than "
                        f"{cfg.map_path} ({make_robot})")
    problems = []
    for p in load_params().of(SIM_RUN):
        if not p.rom:
            continue
        rom = built.q16_of(p.summary_key)
        world = q16(cfg.values[p.id])
        if rom != world:
            problems.append(f"the robots' ROM ({rom_dir(cfg.repo, cfg.map_name)}) was built for {p.summary_key} "
                            f"{q16_text(rom)} (Q16 {rom}) but the world has {p.summary_key} "
                            f"{format_value(cfg.values[p.id])} (Q16 {world}): rebuild with make "
                            f"{p.make_var}={format_value(cfg.values[p.id])} or run with {p.option} {q16_text(rom)}")
    if problems:
        raise SetupError("; ".join(problems))
    return []


def key_args(cfg: RunConfig) -> list[str]:
    """What every process (simulator, robot, bridge) is told about the key: --key-file and/or --insecure."""
    if cfg.key_path is None and not cfg.insecure:
        raise ToolError("internal: no key file chosen for a keyed run")
    return [*(["--key-file", str(cfg.key_path)] if cfg.key_path is not None else []),
            *(["--insecure"] if cfg.insecure else [])]


def key_env(cfg: RunConfig) -> dict[str, str]:
    """What a robot given as a command (cmd:) is told of the key: APQ_KEY_FILE, the key file's path, to sign
    with (lcmtypes/README.md, "Signing in a third-party robot"), and APQ_INSECURE=1 in an --insecure run,
    whose simulator takes unsigned messages."""
    return {**({KEY_ENV: str(cfg.key_path)} if cfg.key_path is not None else {}),
            **({"APQ_INSECURE": "1"} if cfg.insecure else {})}


def choose_key(cfg: RunConfig, folder: Path) -> Path | None:
    """The run's key file: the user's --key-file (checked before anything starts, as the processes check it),
    linked as folder/run.key so `verify` and `analyze` find it beside the logs; else, unless --insecure, a new
    random key written to folder/run.key (mode 0600 from its creation). None: an --insecure run without a key.
    The key itself is never printed nor logged: commands.txt and the messages name its path only."""
    if cfg.key_file is not None:
        path = cfg.key_file.resolve()
        (folder / KEY_FILE_NAME).symlink_to(path)
        return path
    if cfg.insecure:
        return None
    path = folder / KEY_FILE_NAME
    write_new_key(path)
    return path


def check_key_file(cfg: RunConfig) -> None:
    """A --key-file the processes would refuse is refused here (exit 2), before the run folder exists."""
    if cfg.key_file is not None:
        try:
            read_key(cfg.key_file)
        except KeyFileError as e:
            raise SetupError(f"--key-file (make KEY_FILE=): {e}") from None


def _table_args(cfg: RunConfig, program: str) -> list[str]:
    """The run parameters sim-run hands to `program`: those both take, per the table."""
    args = []
    for p in load_params().shared(SIM_RUN, program):
        if not p.process and p.id in cfg.values:
            args += [p.option, format_value(cfg.values[p.id])]
    return args


def cmd_robot_path() -> str:
    """A cmd robot's PATH: the directory of the Python that runs sim-run first (the project's .venv, with
    lcm, numpy and the rest of host_tools/requirements.txt), so `cmd:python my_robot.py` has them."""
    return os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", os.defpath)])


def cmd_robot_env(cfg: RunConfig, robot_id: int, init: str, url: str, run_id: int) -> dict[str, str]:
    """What a cmd robot is told, as environment variables (lcmtypes/README.md, "Any program as a robot",
    documents each): besides these it inherits sim-run's environment, with cmd_robot_path's PATH."""
    buses = bus_urls(url)
    env = {
        "APQ_URL": url,                       # the run's one URL; the buses below come from it
        "APQ_STEP_URL": buses["step"],        # subscribe to <prefix>STEP here
        "APQ_ANSWER_URL": buses["answer"],    # publish <prefix>ACTION and <prefix>ROBOT here
        "APQ_RECORDS_URL": buses["records"],  # RUN, TRIAL, EVAL, ... (a robot need not listen)
        "APQ_PREFIX": cfg.prefix,
        "APQ_RUN_ID": str(run_id),
        "APQ_ROBOT_ID": str(robot_id),
        "APQ_NUM_ROBOTS": str(cfg.num_robots),
        "APQ_MAP": str(cfg.map_path.resolve()),
        "APQ_MAP_NAME": cfg.map_name,
        "APQ_MAP_HASH": str(fnv1a32(cfg.map_path.read_bytes())),  # step_t.map_hash & 0xffffffff
        "APQ_INIT": init,                     # what robot_report_t.init should say
        "APQ_TRIALS": str(cfg.trials),
        "APQ_LCMTYPES_PYTHON": str(cfg.repo / "build" / "lcmtypes" / "python"),  # the generated `apq` package
        "PATH": cmd_robot_path(),
    }
    # The run parameters the project's robots take (--seed, --alpha0, ...): APQ_SEED, APQ_ALPHA0, ...
    for p in load_params().shared(SIM_RUN, "apq_robot"):
        if not p.process and p.id in cfg.values:
            env[f"APQ_{p.id}"] = format_value(cfg.values[p.id])
    env.update(key_env(cfg))  # the run's key file (APQ_KEY_FILE), or APQ_INSECURE=1: signed messages, issue 18
    return env


def robot_command(cfg: RunConfig, robot_id: int, init: str, url: str,
                  run_id: int) -> tuple[list[str], dict[str, str] | None]:
    """Robot `robot_id`'s argv and, for a cmd robot, the environment variables it is told (None: sim-run's
    own environment, the others' options are on their command line)."""
    spec = cfg.map_robots[robot_id]
    if robot_kind(spec) == "cmd":
        return cmd_robot_argv(spec), cmd_robot_env(cfg, robot_id, init, url, run_id)
    return robot_argv(cfg, robot_id, init, url, run_id), None


def robot_argv(cfg: RunConfig, robot_id: int, init: str, url: str, run_id: int) -> list[str]:
    argv = [str(robot_binary(cfg.repo, cfg.map_name, cfg.store)), "--id", str(robot_id), "--init", init,
            *_table_args(cfg, "apq_robot"), "--lcm-url", url, "--prefix", cfg.prefix, "--run-id", str(run_id),
            *key_args(cfg)]
    if cfg.map_robots[robot_id] == "qemu":
        return qemu_robot_argv(cfg.repo, cfg.map_name, argv, cfg.store)
    return argv


def sim_argv(cfg: RunConfig, url: str, run_id: int, records_log: Path) -> list[str]:
    timeout = cfg.sim_robot_timeout
    return [str(sim_binary(cfg.repo)), "--map", str(cfg.map_path),
            *_table_args(cfg, "apq_sim"), "--lcm-url", url, "--prefix", cfg.prefix, "--run-id", str(run_id),
            "--records-log", str(records_log), *(["--timeout", format_value(timeout)] if timeout is not None else []),
            *key_args(cfg),
            *(["--stochastic"] if cfg.stochastic else [])]


class Child:
    """A started process with its stderr saved to a file, and optionally echoed."""

    def __init__(self, name: str, argv: list[str], stderr_path: Path, echo_prefix: str | None = None,
                 env: dict[str, str] | None = None):
        """env: variables added to sim-run's environment (a cmd robot's); then its stdout goes into the
        stderr file too, since a program of the user's may print its progress there."""
        self.name, self.stderr_path = name, stderr_path
        self.tail = collections.deque(maxlen=STDERR_TAIL_LINES)
        self.stopped_by_us: str | None = None
        self._file = open(stderr_path, "w")
        self._echo_prefix = echo_prefix
        try:
            # A cmd robot's stdout and stderr share one pipe (stdout is then the pump's stream).
            self.proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL,
                                         stdout=subprocess.DEVNULL if env is None else subprocess.PIPE,
                                         stderr=subprocess.PIPE if env is None else subprocess.STDOUT,
                                         text=True, errors="replace",
                                         env=None if env is None else {**os.environ, **env},
                                         process_group=0)  # see the module docstring
        except OSError as e:
            self._file.close()
            raise ToolError(f"cannot start {name} ({argv[0]}): {e.strerror or e}") from e
        self._reader = threading.Thread(target=self._pump, name=f"{name} stderr", daemon=True)
        self._reader.start()

    def _pump(self) -> None:
        for line in self.proc.stderr or self.proc.stdout:
            self._file.write(line)
            self._file.flush()
            self.tail.append(line.rstrip("\n"))
            if self._echo_prefix is not None:
                print(f"{self._echo_prefix}{line}", end="", file=sys.stderr, flush=True)

    def wait(self, timeout: float | None) -> int | None:
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            return None

    def stop(self, sig: int, grace: float, why: str) -> None:
        """Send `sig`, then SIGKILL if it is still running after `grace` s."""
        if self.proc.poll() is not None:
            return
        self.stopped_by_us = why
        self.proc.send_signal(sig)
        if self.wait(grace) is None:
            self.proc.kill()
            self.proc.wait()

    def close(self) -> None:
        self._reader.join(timeout=5)
        self._file.close()

    def failure(self) -> str | None:
        """One line for the user when the process did not exit with 0."""
        rc = self.proc.returncode
        if rc == 0:
            return None
        how = f"killed by signal {-rc}" if rc < 0 else f"exited with code {rc}"
        why = f" ({self.stopped_by_us})" if self.stopped_by_us else ""
        last = " | ".join(self.tail)
        return f"{self.name} {how}{why}" + (f"; last stderr: {last}" if last else "")


def wait_for_hellos(url: str, prefix: str, run_id: int, types: ModuleType, robots: list[Child],
                    deadline: float) -> str | None:
    """Wait for every robot's hello (ACTION seq SEQ_HELLO) on the answer bus `url` (robots 0 .. len(robots) - 1);
    an error text if one exits or stays silent. The listener leaves before the simulator starts: no passenger on
    the run."""
    seen, everyone = set(), set(range(len(robots)))

    def on_action(_channel, data):
        try:
            msg = types.action_t.decode(data)
        except ValueError:
            return
        if msg.run_id == run_id and msg.seq == types.action_t.SEQ_HELLO:
            seen.add(msg.robot_id)

    listener = lcm.LCM(url)
    listener.subscribe(prefix + "ACTION", on_action)
    try:
        while seen != everyone:
            for robot in robots:
                if robot.proc.poll() is not None:
                    return f"{robot.name} exited before the run started"
            if time.monotonic() > deadline:
                return f"robots {sorted(everyone - seen)} did not say hello within {HELLO_TIMEOUT:.0f} s"
            listener.handle_timeout(100)
        return None
    finally:
        del listener  # closes its socket: nothing reads it during the run


class Deadline:
    """The whole invocation's --timeout (0: none)."""

    def __init__(self, seconds: float):
        self.end = time.monotonic() + seconds if seconds > 0 else None

    def remaining(self) -> float | None:
        return None if self.end is None else max(0.0, self.end - time.monotonic())


class SubRun:
    """One initialisation's processes, from the first start to the last stop."""

    def __init__(self, cfg: RunConfig, init: str, folder: Path, types: ModuleType, deadline: Deadline):
        self.cfg, self.init, self.folder, self.types, self.deadline = cfg, init, folder, types, deadline
        self.url = lcm_url(cfg.port)
        self.buses = bus_urls(self.url)
        self.run_id = cfg.run_id if cfg.run_id is not None else derive_run_id(cfg.seed, init)
        self.outcome = Outcome(init=init, log_path=folder / f"{init}.lcmlog")
        # The step log, when asked for: a logger per step bus, merged afterwards.
        self.steps_log = folder / f"{init}.steps.lcmlog"
        self.captures: list[LogCapture] = []
        if cfg.log_steps or cfg.trials <= cfg.log_steps_max_trials:
            for bus in ("step", "answer"):
                self.captures.append(LogCapture(self.buses[bus], folder / f"{init}.steps-{bus}.part.lcmlog",
                                                channel_regex(cfg.prefix, CHANNELS[bus]), cfg.prefix,
                                                folder / f"{init}.steps-{bus}-logger.stderr"))
        self.robots: list[Child] = []
        self.sim: Child | None = None

    def write_commands(self) -> None:
        """commands.txt: what ran, to repeat a run by hand."""
        argvs = [*(c.argv() for c in self.captures), sim_argv(self.cfg, self.url, self.run_id, self.outcome.log_path)]
        for i in range(self.cfg.num_robots):
            argv, env = robot_command(self.cfg, i, self.init, self.url, self.run_id)
            # a cmd robot's line sets what it is told: `env APQ_URL=... program args`
            argvs.append(argv if env is None else ["env", *(f"{k}={v}" for k, v in env.items()), *argv])
        with open(self.folder / "commands.txt", "a") as f:
            f.write(f"# {self.init} (run id {self.run_id})\n" + "".join(shlex.join(a) + "\n" for a in argvs))

    def run(self) -> Outcome:
        self.write_commands()
        try:
            try:
                for capture in self.captures:
                    capture.start(LOGGER_START_TIMEOUT)
                self._run_processes()
            except KeyboardInterrupt:
                self.outcome.interrupted = True
                self.outcome.failures.append("interrupted")
                if self.sim is not None:
                    self.sim.stop(signal.SIGINT, SIM_STOP_GRACE, "stopped: interrupted")
            self._finish()
        except BaseException:
            self._kill_all()  # in their own process groups, nothing else would stop them
            raise
        return self.outcome

    def _run_processes(self) -> None:
        """Robots first; the simulator once every robot said hello; wait for it (or --timeout)."""
        for i in range(self.cfg.num_robots):
            argv, env = robot_command(self.cfg, i, self.init, self.url, self.run_id)
            self.robots.append(Child(f"robot {i}", argv, self.folder / f"{self.init}.robot{i}.stderr", env=env))
        remaining = self.deadline.remaining()
        hello_timeout = HELLO_TIMEOUT if remaining is None else min(HELLO_TIMEOUT, remaining)
        problem = wait_for_hellos(self.buses["answer"], self.cfg.prefix, self.run_id, self.types, self.robots,
                                  time.monotonic() + hello_timeout)
        if problem:
            self.outcome.failures.append(problem + "; simulator not started")
            self.outcome.log_path.touch()  # an empty records log: the run is analysed as incomplete
            return
        self.sim = Child("simulator", sim_argv(self.cfg, self.url, self.run_id, self.outcome.log_path),
                         self.folder / f"{self.init}.sim.stderr", echo_prefix=f"[{self.init}] ")
        if self.sim.wait(self.deadline.remaining()) is None:
            self.outcome.failures.append(f"the run exceeded --timeout {self.cfg.timeout:g} s")
            self.sim.stop(signal.SIGINT, SIM_STOP_GRACE, "stopped: --timeout")

    def _finish(self) -> None:
        """Stop the robots, prove the step logs complete, stop their loggers and merge them; note every
        failure."""
        # Without a simulator no SHUTDOWN comes: the robots still waiting for a first step are stopped at once.
        grace_end = time.monotonic() + (ROBOT_EXIT_GRACE if self.sim is not None else 0.0)
        for robot in self.robots:
            if robot.wait(max(0.0, grace_end - time.monotonic())) is None:
                robot.stop(signal.SIGTERM, 2.0, f"stopped: still running {ROBOT_EXIT_GRACE:.0f} s after the simulator"
                           if self.sim is not None else "stopped: the simulator was not started")
        sim_failed = self.sim is None or self.sim.failure() is not None
        for child in ([self.sim] if self.sim else []) + self.robots:
            child.close()
            if child.failure():
                self.outcome.failures.append(child.failure())
            elif child.stopped_by_us and not sim_failed:
                # After a failed simulator a waiting robot is expected; after a good one it is a bug.
                self.outcome.failures.append(f"{child.name} was {child.stopped_by_us}")
        if self.sim is not None and not self.outcome.log_path.exists():
            self.outcome.failures.append(f"the simulator wrote no records log {self.outcome.log_path.name}")
        for capture in self.captures:
            if capture.proc is None:  # interrupted before this logger started
                continue
            if not capture.sync(FINAL_SYNC_TIMEOUT):
                self.outcome.failures.append(f"lcm-logger did not confirm the end of {capture.log_path.name} within "
                                             f"{FINAL_SYNC_TIMEOUT:.0f} s; the step log may lack its last messages")
            rc = capture.stop(timeout=5)
            if rc != 0:
                self.outcome.failures.append(f"lcm-logger exited with code {rc} (see {capture.stderr_path.name})")
        if self.captures:
            parts = [c.log_path for c in self.captures]
            merge_logs(parts, self.steps_log, drop_channels={self.cfg.prefix + PROBE_CHANNEL})
            # A multicast logger can lose datagrams (its receive buffer full on a
            # loaded machine); the robots' final reports, the last messages of a
            # run, show it. Said, not hidden: the records log is complete regardless.
            reports = count_channel(self.steps_log, self.cfg.prefix + "ROBOT")
            if self.sim is not None and reports < len(self.robots):
                print(f"sim-run: note: the step log {self.steps_log.name} lacks {len(self.robots) - reports} of the "
                      f"robots' final ROBOT reports: a logger's receive buffer overflowed (the records log "
                      f"{self.outcome.log_path.name}, written by the simulator, is complete)", file=sys.stderr)
            for part in parts:
                part.unlink(missing_ok=True)

    def _kill_all(self) -> None:
        for proc in [c.proc for c in self.robots + ([self.sim] if self.sim else []) + self.captures]:
            if proc is not None and proc.poll() is None:
                proc.kill()


def verify_notes(cfg: RunConfig, log: Path, types: ModuleType) -> list[str]:
    """sim-run checks its records logs as `verify` does; one that does not verify is said in the table and
    summary.json (and the run fails), but still analysed: the run just happened here."""
    if cfg.key_path is None or cfg.insecure:  # an --insecure run may hold unsigned messages on purpose
        return []
    result = verify_log(log, read_key(cfg.key_path), types, cfg.prefix)
    if result.ok:
        return []
    return [f"the records log does not verify: {result.bad}"]


def _interrupt(signum, _frame):
    raise KeyboardInterrupt(signal.Signals(signum).name)


def sim_run(cfg: RunConfig) -> int:
    """Returns the exit status: 0 when every process succeeded, 1 otherwise, 130 when interrupted.

    SIGTERM and SIGHUP (a killed make, a closed terminal) get the same orderly
    stop as Ctrl-C; SIGINT is (re)installed because a shell starts background
    jobs with it ignored, and an ignored SIGINT would orphan the children."""
    previous = {sig: signal.signal(sig, _interrupt) for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    try:
        return _sim_run(cfg)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _sim_run(cfg: RunConfig) -> int:
    for warning in check_setup(cfg):
        print(f"sim-run: warning: {warning}", file=sys.stderr)
    check_key_file(cfg)
    types = import_types(cfg.repo)
    folder = make_run_folder(cfg.out, cfg.map_name, cfg.seed)
    print(f"sim-run: results in {folder}", file=sys.stderr)
    cfg.key_path = choose_key(cfg, folder)
    if cfg.insecure:
        print("sim-run: --insecure: every process accepts unsigned messages" +
              ("" if cfg.key_path else " and signs nothing (no key)"), file=sys.stderr)
    deadline = Deadline(cfg.timeout)
    outcomes = []
    for init in cfg.inits:
        fatal = False
        try:
            outcome = SubRun(cfg, init, folder, types, deadline).run()
        except ToolError as e:  # e.g. a step logger would not start: analyse what the earlier inits left
            outcome, fatal = Outcome(init=init, log_path=folder / f"{init}.lcmlog", failures=[str(e)]), True
        except KeyboardInterrupt:  # a second interrupt while stopping: everything was killed
            print(f"sim-run: interrupted again; processes killed, nothing analysed ({folder})", file=sys.stderr)
            return 130
        outcomes.append(outcome)
        for failure in outcome.failures:
            print(f"sim-run: [{init}] error: {failure}", file=sys.stderr)
        if fatal or outcome.interrupted or deadline.remaining() == 0.0:
            break
    if len(outcomes) < len(cfg.inits):
        print(f"sim-run: not run: {', '.join(cfg.inits[len(outcomes):])}", file=sys.stderr)
    logged = [o for o in outcomes if o.log_path.exists()]
    if not logged:
        raise ToolError("nothing was logged; see the errors above and the *.stderr files in " + str(folder))
    for o in logged:
        for note in verify_notes(cfg, o.log_path, types):
            print(f"sim-run: [{o.init}] error: {note}", file=sys.stderr)
            o.failures.append(note)
    own = [i for i, spec in enumerate(cfg.map_robots) if robot_kind(spec) == "cmd"]
    # The policy figures replay the run with the project's learners: not a run with a program of the user's.
    no_replay = (f"robot{'s' if len(own) > 1 else ''} {', '.join(map(str, own))} ran a program of your own "
                 f"(cmd:), which the batch runner cannot replay") if own else None
    doc = analyze_logs([LogInput(o.log_path, o.init) for o in logged], folder, types, cfg.repo, cfg.prefix,
                       annotations=[o.failures for o in logged], map_path=cfg.map_path, no_replay=no_replay)
    print(format_table(doc["runs"]))
    print(f"\nresults: {folder}/ (summary.json, fig_*.png, greedy.gif, *_trials.csv, *_evals.csv, *.lcmlog)")
    if any(o.interrupted for o in outcomes):
        return 130
    return 1 if any(o.failures for o in outcomes) or len(outcomes) < len(cfg.inits) else 0
