"""`verify LOG --key FILE`: is every event of an LCM log a signed message of the run?

Each event must carry the 24-byte trailer of firmware/apq_sig.h (sign.py)
with a tag that matches under the run's key, come from a sender its channel
expects (the simulator, 8, for STEP and every record; robot k, k, for the
ACTION answers and ROBOT reports with robot_id k), and have a counter above
the last one of its sender earlier in the log (log order); `sim-run`'s
PROBE events (a logger's check that it records, which analysis never reads)
are counted, not checked. A step log (<init>.steps.lcmlog) is what
lcm-logger heard, and a logger's socket can deliver one sender's datagrams
out of order: there it is enough that no counter of a sender comes twice.
By default the rule is chosen from the log itself: a log with STEP or
ACTION events among its first STEP_LOG_PEEK (the step traffic, which only
a logger captures: a step log begins with it) gets the any-order rule, any
other (a records log, which the simulator writes itself, in order) the
increasing one; `--any-order` and `--in-order` force one. A log that holds
a forged, altered, replayed or unsigned message, or damaged bytes, does not
verify; the first such event is named. The records log the simulator writes
(sim-run's <init>.lcmlog) verifies; so does a merged step log of a run no
one attacked.

`analyze` and `csv` verify the logs they read first (the key defaults to the
run folder's run.key next to the log) and refuse one that does not verify,
unless told --no-verify."""
from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType

from . import sign
from .logs import PROBE_CHANNEL, FramingStats, iter_events
from .repo import SetupError, ToolError

# Who may sign on each channel (without the prefix); None: the message's robot_id.
SENDERS = {"STEP": {sign.SENDER_SIM}, "RUN": {sign.SENDER_SIM}, "TRIAL": {sign.SENDER_SIM},
           "EVAL": {sign.SENDER_SIM}, "SUMMARY": {sign.SENDER_SIM}, "SAMPLE": {sign.SENDER_SIM},
           "ACTION": None, "ROBOT": None}


@dataclass
class BadEvent:
    number: int      # 1-based position in the file
    eventnum: int    # the logger's event number
    channel: str
    timestamp: int   # microseconds, the logger's
    why: str

    def __str__(self) -> str:
        return (f"event {self.number} (event number {self.eventnum}, channel {self.channel}, "
                f"timestamp {self.timestamp}): {self.why}")


@dataclass
class Verified:
    path: Path
    events: int = 0
    probes: int = 0  # <prefix>PROBE events: sim-run's checks that a logger records, which no analysis reads
    by_sender: dict[int, int] = field(default_factory=dict)
    bad: BadEvent | None = None
    any_order: bool = False  # the rule checked: counters distinct (a captured step log), else increasing

    @property
    def ok(self) -> bool:
        return self.bad is None

    def senders_text(self) -> str:
        def name(s):
            return "simulator" if s == sign.SENDER_SIM else f"robot {s}" if s < 8 else f"sender {s}"
        return ", ".join(f"{name(s)}: {n}" for s, n in sorted(self.by_sender.items()))


STEP_LOG_PEEK = 1000   # events read to tell a captured step log from a records log
STEP_TRAFFIC = ("STEP", "ACTION")


def holds_step_traffic(path: Path, prefix: str = "APQ_") -> bool:
    """Whether the log's first STEP_LOG_PEEK events include a STEP or ACTION event: a step log lcm-logger
    captured (the records log holds none)."""
    wanted = {prefix + k for k in STEP_TRAFFIC}
    for i, ev in enumerate(iter_events(path, FramingStats())):
        if ev.channel in wanted:
            return True
        if i + 1 >= STEP_LOG_PEEK:
            break
    return False


def _robot_decoders(types: ModuleType) -> dict:
    return {"ACTION": types.action_t, "ROBOT": types.robot_report_t}


def verify_log(path: Path, key: bytes, types: ModuleType, prefix: str = "APQ_",
               any_order: bool | None = False) -> Verified:
    """Check every event of `path` (the first failure stops the check); ToolError if it cannot be read.
    any_order: a sender's counters need only be distinct, not increasing (a log lcm-logger captured, which
    can hold a sender's datagrams out of order; the simulator's records log never does); None: chosen from
    the log (holds_step_traffic)."""
    if any_order is None:
        any_order = holds_step_traffic(path, prefix)
    result = Verified(Path(path), any_order=any_order)
    stats = FramingStats()
    last: dict[int, int] = {}
    seen: dict[int, set[int]] = {}
    decoders = _robot_decoders(types)
    number = 0
    for ev in iter_events(path, stats):
        number += 1

        def bad(why: str) -> Verified:
            result.bad = BadEvent(number, ev.eventnum, ev.channel, ev.timestamp, why)
            return result

        if stats.skipped_bytes:
            return bad(f"{stats.skipped_bytes} corrupt bytes before this event")
        kind = ev.channel[len(prefix):] if ev.channel.startswith(prefix) else None
        if kind == PROBE_CHANNEL:
            result.probes += 1
            continue
        if kind not in SENDERS:
            return bad(f"not a channel of an APQ run with prefix {prefix!r}")
        opened = sign.open_signed(key, ev.channel, ev.data)
        if opened.verdict == sign.UNSIGNED:
            return bad("unsigned (no APQs trailer)")
        if opened.verdict == sign.BAD_MAC:
            return bad(f"bad MAC (sender {opened.sender}, counter {opened.counter}): signed with another key, "
                       "or altered")
        allowed = SENDERS[kind]
        if allowed is None:
            try:
                robot = decoders[kind].decode(opened.msg).robot_id
            except (ValueError, struct.error):
                return bad("signed, but not a decodable message of its channel")
            allowed = {robot}
        if opened.sender not in allowed:
            return bad(f"sender {opened.sender} may not sign on {kind} (expected {sorted(allowed)})")
        if any_order:
            if opened.counter in seen.setdefault(opened.sender, set()):
                return bad(f"replayed: counter {opened.counter} of sender {opened.sender} came before")
            seen[opened.sender].add(opened.counter)
        elif opened.sender in last and opened.counter <= last[opened.sender]:
            return bad(f"replayed: counter {opened.counter} of sender {opened.sender} is not above its last, "
                       f"{last[opened.sender]} (a step log lcm-logger captured may hold datagrams out of order: "
                       f"--any-order; this log has no step traffic in its first {STEP_LOG_PEEK} events)")
        last[opened.sender] = max(opened.counter, last.get(opened.sender, 0))
        result.by_sender[opened.sender] = result.by_sender.get(opened.sender, 0) + 1
        result.events += 1
    if stats.skipped_bytes or stats.truncated_tail_bytes:
        result.bad = BadEvent(number + 1, -1, "-", -1,
                              f"log damaged after the last event ({stats.skipped_bytes} corrupt bytes, "
                              f"{stats.truncated_tail_bytes} bytes of a truncated event)")
    return result


def default_key_path(log: Path) -> Path:
    """The run folder's key beside a sim-run log."""
    return Path(log).parent / sign.KEY_FILE_NAME


def load_key(key_file: Path | None, log: Path) -> bytes:
    """The key to check `log` with: `key_file`, else run.key beside the log; SetupError (exit 2) if none."""
    path = key_file if key_file is not None else default_key_path(log)
    if not Path(log).is_file():  # the log itself first: its absence is the error to name
        raise SetupError(f"cannot read log {log}: {'not a regular file' if Path(log).exists() else 'no such file'}")
    if key_file is None and not path.exists():
        raise SetupError(f"{log}: no key to verify it with ({path} does not exist): give --key FILE, or "
                         "--no-verify to read it unverified")
    try:
        return sign.read_key(path)
    except sign.KeyFileError as e:
        raise SetupError(str(e)) from None


def require_verified(logs: list[Path], key_file: Path | None, types: ModuleType, prefix: str) -> None:
    """For the commands that read logs: refuse (ToolError, exit 1) the first log that does not verify."""
    for log in logs:
        result = verify_log(log, load_key(key_file, log), types, prefix)
        if not result.ok:
            raise ToolError(f"{log} does not verify: {result.bad}; not analysed (--no-verify reads it anyway)")


def cmd_verify(args) -> int:
    from .repo import import_types

    try:
        with open(args.log, "rb"):
            pass
    except OSError as e:
        raise SetupError(f"cannot read log {args.log}: {e.strerror or e}") from None
    types = import_types(args.repo)
    key = load_key(args.key, args.log)
    result = verify_log(args.log, key, types, args.prefix, any_order=args.order)
    rule = ("each sender's counters distinct (a captured step log)" if result.any_order
            else "each sender's counters increasing")
    if not result.ok:
        print(f"{args.log}: does not verify: {result.bad} ({result.events} events verified before it; {rule})")
        return 1
    probes = f"; {result.probes} PROBE events of a logger check not read" if result.probes else ""
    print(f"{args.log}: {result.events} events verified ({result.senders_text() or 'empty log'}){probes}; {rule}")
    return 0
