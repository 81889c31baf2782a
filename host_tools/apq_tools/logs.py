"""Reading LCM log files of an APQ run.

Two layers: `scan` splits a log file into events, and `read_run_log` decodes
one run's records with the lcm-gen types.

We frame events ourselves instead of using lcm.EventLog because a log is
evidence and its damage has to be counted, not hidden: lcm.EventLog stops at
the first corrupt region (dropping the event before it and printing to the C
library's stderr) and cannot tell a truncated last event from a clean end.
The format is LCM's documented one: per event a big-endian header (sync word
0xEDA1DA01, event number int64, timestamp int64 in microseconds, channel
length int32, data length int32), then the channel name and the data.
"""
from __future__ import annotations

import mmap
import struct
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Iterator

from .repo import SetupError, ToolError, max_robots

SYNC = b"\xed\xa1\xda\x01"
_HEADER = struct.Struct(">4sqqii")
# LCM itself allows 63 characters; be lenient with other tools' logs but keep
# a bound, which is what lets us recognise a corrupt header.
MAX_CHANNEL_LEN = 255


@dataclass
class Event:
    eventnum: int
    timestamp: int  # microseconds since the epoch, taken by the logger
    channel: str
    data: bytes


@dataclass
class FramingStats:
    """What `scan` could not turn into events."""
    events: int = 0
    skipped_bytes: int = 0         # corrupt bytes between events, resynchronised past
    truncated_tail_bytes: int = 0  # an incomplete last event
    end: int = 0                   # offset where scanning stopped (start of an incomplete tail)


def scan(buf, stats: FramingStats, start: int = 0, live: bool = False) -> Iterator[Event]:
    """Yield the events of `buf` (bytes or mmap) from offset `start`.

    With live=True the file is still being written: an incomplete event at
    the end is not damage, just not written yet, and `stats.end` says where to
    resume. Otherwise it is counted as a truncated tail. A header that does not
    make sense, or an event not followed by another sync word, is corruption:
    the bytes up to the next sync word are skipped and counted."""
    pos, size = start, len(buf)
    while pos < size:
        if size - pos < _HEADER.size:
            break
        sync, eventnum, timestamp, chan_len, data_len = _HEADER.unpack_from(buf, pos)
        end = pos + _HEADER.size + chan_len + data_len
        bad = sync != SYNC or not 0 < chan_len <= MAX_CHANNEL_LEN or data_len < 0
        if not bad and end > size:
            if live:
                break
            # Cut short, unless a later sync word shows the header itself is corrupt.
            bad = buf.find(SYNC, pos + 1) >= 0
            if not bad:
                break
        if not bad and size - end >= len(SYNC) and buf[end:end + len(SYNC)] != SYNC:
            bad = True  # the lengths are wrong; lcm.EventLog refuses such an event too
        if bad:
            nxt = buf.find(SYNC, pos + 1)
            nxt = size if nxt < 0 else nxt
            stats.skipped_bytes += nxt - pos
            pos = nxt
            continue
        chan_start = pos + _HEADER.size
        channel = bytes(buf[chan_start:chan_start + chan_len]).decode("utf-8", "replace")
        data = bytes(buf[chan_start + chan_len:end])
        stats.events += 1
        pos = end
        yield Event(eventnum, timestamp, channel, data)
    stats.end = pos
    if not live:
        stats.truncated_tail_bytes += size - pos


def iter_events(path: Path, stats: FramingStats) -> Iterator[Event]:
    """The events of a finished log file, lazily (a full step log can be
    large); the damage found is added to `stats`."""
    try:
        f = open(path, "rb")
    except OSError as e:
        raise SetupError(f"cannot read log {path}: {e.strerror or e}") from e  # a bad file argument: exit 2
    with f:
        if f.seek(0, 2) == 0:
            return
        with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as buf:
            yield from scan(buf, stats)


# ---- one run's records -------------------------------------------------------

RECORD_CHANNELS = ("RUN", "TRIAL", "EVAL", "ROBOT", "SUMMARY")  # decoded: the analysis works from these alone
# Counted, not decoded: analysis needs only the records. SAMPLE is the live
# view's low-rate snapshot (lcmtypes/apq_sample_t.lcm), which a log may hold.
TRAFFIC_CHANNELS = ("STEP", "ACTION", "SAMPLE")
PROBE_CHANNEL = "PROBE"                # written by `sim-run` to check the logger, ignored here


@dataclass
class RunLog:
    """The records of the run a log holds; everything else only counted."""
    path: Path
    framing: FramingStats
    run_id: int | None = None
    started: object | None = None   # apq.run_t with STATUS_STARTED
    ended: object | None = None     # apq.run_t with STATUS_FINISHED or STATUS_ABORTED
    trials: list = field(default_factory=list)   # apq.trial_t, unique, by trial
    evals: list = field(default_factory=list)    # apq.eval_t, unique, by after_trial
    reports: dict = field(default_factory=dict)  # robot_id -> latest apq.robot_report_t
    summary: object | None = None   # apq.summary_t: the simulator's summary.json record of the run
    counts: Counter = field(default_factory=Counter)
    first_timestamp: int | None = None  # of this run's records, microseconds
    last_timestamp: int | None = None

    @property
    def num_robots(self) -> int:
        """The run's robot count, as its RUN, TRIAL or EVAL records state it (num_robots: the map's;
        entries of their per-robot arrays from it on are 0); 2 for a log with none of them."""
        for rec in (self.started, self.ended, *self.trials[:1], *self.evals[:1]):
            if rec is not None and 2 <= rec.num_robots <= type(rec).MAX_ROBOTS:
                return rec.num_robots
        return 2


def read_run_log(path: Path, types: ModuleType, prefix: str = "APQ_") -> RunLog:
    """Decode the run in `path`.

    The run is the one named by the first RUN STARTED record (failing that,
    by the first record of any kind: a logger started late may miss it).
    Records of other runs (another experiment on the same port) are counted
    as foreign and ignored; events on unknown channels and events that fail
    to decode are counted as well."""
    log = RunLog(path=Path(path), framing=FramingStats())
    record_types = (types.run_t, types.trial_t, types.eval_t, types.robot_report_t, types.summary_t)
    decoders = {prefix + kind: t for kind, t in zip(RECORD_CHANNELS, record_types)}
    traffic = {prefix + name for name in TRAFFIC_CHANNELS}
    decoded = []
    for ev in iter_events(path, log.framing):
        decoder = decoders.get(ev.channel)
        if decoder is None:
            if ev.channel in traffic:
                log.counts[ev.channel[len(prefix):].lower() + "_messages"] += 1
            elif ev.channel == prefix + PROBE_CHANNEL:
                log.counts["probes"] += 1
            else:
                log.counts["unknown_channel"] += 1
            continue
        try:
            msg = decoder.decode(ev.data)
        except (ValueError, struct.error):
            log.counts["undecodable"] += 1
            continue
        decoded.append((ev.timestamp, ev.channel[len(prefix):], msg))

    log.run_id = _reference_run_id(decoded, types)
    trials, evals = {}, {}
    for timestamp, kind, msg in decoded:
        if msg.run_id != log.run_id:
            log.counts["foreign_run"] += 1
            continue
        if log.first_timestamp is None:
            log.first_timestamp = timestamp
        log.last_timestamp = timestamp
        if kind == "RUN":
            if msg.status == types.run_t.STATUS_STARTED:
                if log.started is None:
                    log.started = msg
                else:
                    log.counts["duplicate_records"] += 1
            else:
                log.ended = msg
        elif kind == "TRIAL":
            if msg.trial in trials:
                log.counts["duplicate_records"] += 1
            else:
                trials[msg.trial] = msg
        elif kind == "EVAL":
            if msg.after_trial in evals:
                log.counts["duplicate_records"] += 1
            else:
                evals[msg.after_trial] = msg
        elif kind == "SUMMARY":
            if log.summary is not None:
                log.counts["duplicate_records"] += 1
            log.summary = msg
        elif 0 <= msg.robot_id < max_robots(types):
            log.reports[msg.robot_id] = msg  # re-sent while the simulator repeats SHUTDOWN
        else:
            log.counts["undecodable"] += 1
    log.trials = [trials[k] for k in sorted(trials)]
    log.evals = [evals[k] for k in sorted(evals)]
    return log


def _reference_run_id(decoded: list, types: ModuleType) -> int | None:
    for _, kind, msg in decoded:
        if kind == "RUN" and msg.status == types.run_t.STATUS_STARTED:
            return msg.run_id
    return decoded[0][2].run_id if decoded else None


def require_records(log: RunLog) -> None:
    """For commands given a log explicitly: no record at all means a wrong file or --prefix."""
    if log.run_id is None:
        f = log.framing
        raise ToolError(f"{log.path}: no APQ run records found ({f.events} LCM events, {f.skipped_bytes} unreadable "
                        f"bytes, {sum(log.counts.values())} events not records); not a log of an APQ run, "
                        "or the wrong --prefix?")
