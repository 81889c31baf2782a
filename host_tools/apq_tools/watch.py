"""`watch`: the live view of a running system, from another terminal.

It listens to the run's records (RUN, TRIAL, EVAL, ROBOT) and to the
low-rate SAMPLE snapshot (lcmtypes/apq_sample_t.lcm) on the run's records bus
(buses.py: port P+2 of a run on port P), which carries no step traffic, so a
watcher never receives a step datagram and costs the run nothing. It
redraws a few times a second: the map with walls and goals and both robots'
cells (from the latest sample), the trial, states explored, the last
evaluations, convergence and a sparkline of recent trial lengths. A replay
(`lcm-logplayer` of a run's log) looks the same as a live run. When nothing
is heard it says so, and what to check.

The parts: `WatchState.handle` turns one LCM message into state (no LCM,
no clock: tests feed it directly), `render` turns the state into the lines
of one frame, and `watch` is the loop that listens and draws: full-screen
redraws on a terminal, or, with --plain (and whenever stdout is not a
terminal), each frame printed as text after a `---- frame N` line.

With --key FILE (the run's key; sim-run writes runs/<run>/run.key) every
record must be signed by the simulator with a counter above its last
(sign.py's Receiver, the C receivers' rule): any other is dropped and
counted on the frame, so a forger on the records bus cannot draw a run that
is not happening. Without --key nothing is checked, and the frame says so.

The map comes from the RUN record (map_name, width, height, map_hash): the
watcher reads maps/<map_name>.map of the repository, or --map FILE, and
draws it only when its FNV-1a hash is the run's map_hash (the simulator
hashes the same bytes)."""
from __future__ import annotations

import collections
import struct
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType

from . import sign
from .paper.gridmaps import GridMap, parse_map
from .repo import SetupError, ToolError, fnv1a32

SPARK_UNICODE = "▁▂▃▄▅▆▇█"
SPARK_ASCII = "_.-=+*#@"
SPARK_WIDTH = 60        # trials in the sparkline
EVALS_SHOWN = 10        # evaluations in the row of marks
SILENT_AFTER = 3.0      # s without a message before a running run is reported silent
RATE_WINDOW = 2.0       # s over which the trial rate is measured without samples


@dataclass
class MapView:
    grid: GridMap | None = None
    source: Path | None = None
    problem: str | None = None   # why the map is not drawn


def load_map_view(path: Path, want_hash: int | None, width: int | None, height: int | None) -> MapView:
    """The map at `path` if it is the run's map (same hash and size), else why not."""
    try:
        data = path.read_bytes()
    except OSError as e:
        return MapView(problem=f"cannot read {path}: {e.strerror or e}")
    if want_hash is not None and fnv1a32(data) != want_hash & 0xFFFFFFFF:
        return MapView(source=path, problem=f"{path} is not the run's map (hash {fnv1a32(data):08x}, the run's "
                                            f"{want_hash & 0xFFFFFFFF:08x}); --map FILE names the right one")
    try:
        grid = parse_map(data.decode("utf-8", "replace"), path.name)
    except ValueError as e:
        return MapView(source=path, problem=f"cannot parse {e}")
    if width is not None and (grid.width, grid.height) != (width, height):
        return MapView(source=path, problem=f"{path} is {grid.width}x{grid.height}, the run's map {width}x{height}")
    return MapView(grid=grid, source=path)


@dataclass
class WatchState:
    """What the watcher knows about the run it follows."""
    types: ModuleType
    prefix: str = "APQ_"
    repo: Path | None = None
    map_file: Path | None = None          # --map
    key: bytes | None = None              # --key: records must be the simulator's, signed with it
    run_id: int | None = None
    started: object | None = None         # run_t STARTED
    ended: object | None = None           # run_t FINISHED / ABORTED
    last_trial: object | None = None
    trial_lengths: collections.deque = field(default_factory=lambda: collections.deque(maxlen=SPARK_WIDTH))
    trial_times: collections.deque = field(default_factory=lambda: collections.deque(maxlen=4096))
    trials_heard: int = 0
    evals: collections.deque = field(default_factory=lambda: collections.deque(maxlen=EVALS_SHOWN))
    sample: object | None = None
    samples_heard: int = 0
    samples_lost: int = 0
    reports: dict = field(default_factory=dict)
    states_explored: int | None = None
    messages: int = 0
    other_runs: int = 0
    undecodable: int = 0
    first_heard: float | None = None
    last_heard: float | None = None
    map_view: MapView = field(default_factory=MapView)
    receiver: sign.Receiver = field(default_factory=sign.Receiver)   # the simulator's last counter; the counts
    _map_key: tuple | None = None

    def decoders(self) -> dict:
        t = self.types
        return {self.prefix + "RUN": t.run_t, self.prefix + "TRIAL": t.trial_t, self.prefix + "EVAL": t.eval_t,
                self.prefix + "ROBOT": t.robot_report_t, self.prefix + "SAMPLE": t.sample_t}

    def handle(self, channel: str, data: bytes, now: float) -> None:
        """One message heard at time `now` (seconds, any monotonic clock)."""
        kind = self.decoders().get(channel)
        if kind is None:
            return
        self.messages += 1
        self.last_heard = now
        if self.first_heard is None:
            self.first_heard = now
        if self.key is not None:
            opened = self.receiver.accept(self.key, channel, data, allowed={sign.SENDER_SIM})
            if opened.verdict != sign.OK:
                return
            data = opened.msg
        try:
            msg = kind.decode(data)
        except (ValueError, struct.error):  # a bad fingerprint, or cut short
            self.undecodable += 1
            return
        name = channel[len(self.prefix):]
        if name == "RUN" and msg.status == self.types.run_t.STATUS_STARTED and msg.run_id != self.run_id:
            self._reset(msg.run_id)  # a new run: follow it
        if self.run_id is None:
            self._reset(msg.run_id)  # attached in the middle of a run: adopt it
        if msg.run_id != self.run_id:
            self.other_runs += 1
            return
        getattr(self, "_on_" + name.lower())(msg, now)

    def _reset(self, run_id: int) -> None:
        keep = (self.messages, self.first_heard, self.last_heard, self.other_runs, self.undecodable, self.receiver)
        fresh = WatchState(self.types, self.prefix, self.repo, self.map_file, self.key)
        self.__dict__.update(fresh.__dict__)
        (self.messages, self.first_heard, self.last_heard, self.other_runs, self.undecodable,
         self.receiver) = keep  # the simulator's counters only grow, from one run to the next too
        self.run_id = run_id

    def _on_run(self, msg, now) -> None:
        if msg.status == self.types.run_t.STATUS_STARTED:
            self.started = msg
        else:
            self.ended = msg
            self.states_explored = msg.states_explored
        self._find_map(msg.map_name, msg.map_hash, msg.width, msg.height)

    def _on_trial(self, msg, now) -> None:
        if self.last_trial is None or msg.trial > self.last_trial.trial:
            self.last_trial = msg
            self.states_explored = msg.states_explored
        self.trial_lengths.append(msg.steps)
        self.trial_times.append(now)
        self.trials_heard += 1

    def _on_eval(self, msg, now) -> None:
        self.evals.append(msg)

    def _on_robot(self, msg, now) -> None:
        self.reports[msg.robot_id] = msg

    def _on_sample(self, msg, now) -> None:
        if self.sample is not None and msg.sample_seq > self.sample.sample_seq + 1:
            self.samples_lost += msg.sample_seq - self.sample.sample_seq - 1
        if self.sample is None or msg.sample_seq > self.sample.sample_seq:
            self.sample = msg
            self.states_explored = msg.states_explored
        self.samples_heard += 1
        if self.started is None and self.map_file is not None:
            self._find_map(None, msg.map_hash, None, None)

    def _find_map(self, name: str | None, map_hash: int, width: int | None, height: int | None) -> None:
        key = (name, map_hash, width, height)
        if key == self._map_key:
            return
        self._map_key = key
        if self.map_file is not None:
            path = self.map_file
        elif name and self.repo is not None:
            path = self.repo / "maps" / f"{name}.map"
        else:
            self.map_view = MapView(problem="no map file: give --map FILE")
            return
        self.map_view = load_map_view(path, map_hash, width, height)

    # ---- derived numbers for the frame ---------------------------------------------
    @property
    def num_robots(self) -> int:
        """The run's robot count (the map's), as its records or samples state it; 2 before any says."""
        for rec in (self.started, self.ended, self.sample, self.last_trial, *list(self.evals)[-1:]):
            if rec is not None and 2 <= rec.num_robots <= type(rec).MAX_ROBOTS:
                return rec.num_robots
        return 2

    def trials_done(self) -> int | None:
        candidates = [self.last_trial.trial if self.last_trial else None,
                      self.sample.trial if self.sample else None,
                      self.ended.trials_done if self.ended else None]
        known = [c for c in candidates if c is not None]
        return max(known) if known else None

    def trials_requested(self) -> int | None:
        rec = self.started or self.ended
        if rec is not None:
            return rec.trials_requested
        return self.sample.trials_requested if self.sample else None

    def trial_rate(self, now: float) -> float | None:
        recent = [t for t in self.trial_times if t >= now - RATE_WINDOW]
        if len(recent) < 2 or recent[-1] <= recent[0]:
            return None
        return (len(recent) - 1) / (recent[-1] - recent[0])


def sparkline(values, ramp: str) -> str:
    values = list(values)
    if not values:
        return ""
    top = max(values)
    if top <= 0:
        return ramp[0] * len(values)
    steps = len(ramp) - 1  # 0 .. top onto the ramp, rounded: the longest trial gets the full bar
    return "".join(ramp[(max(0, v) * steps * 2 + top) // (2 * top)] for v in values)


def _n(v) -> str:
    return "-" if v is None else f"{v:,}"


def render(st: WatchState, now: float, url: str, started_at: float, ascii_only: bool = False) -> list[str]:
    """The lines of one frame."""
    ramp = SPARK_ASCII if ascii_only else SPARK_UNICODE
    yes, no = ("Y", "n") if ascii_only else ("✓", "✗")
    lines = [f"APQ watch  {url}  prefix {st.prefix}"]
    if st.messages == 0:
        waited = now - started_at
        lines += ["", f"nothing heard yet on {url} (prefix {st.prefix}), after {waited:.1f} s.",
                  "Is a run going? Is this its records bus (a run on port P has its records on P+2: make sim-run",
                  "PORT=..., --lcm-url, or --records-url) and prefix (--prefix)? A run on another host needs",
                  "ttl=1 and a multicast route (docs/multicast.md)."]
        return lines
    since = now - st.last_heard
    heard = f"{st.messages:,} messages heard, the last {since:.1f} s ago"
    if st.other_runs:
        heard += f", {st.other_runs:,} of other runs ignored"
    if st.undecodable:
        heard += f", {st.undecodable:,} undecodable"
    lines.append(heard)
    lines.append(signature_line(st))

    rec = st.started or st.ended
    if st.ended is not None:
        status = "FINISHED" if st.ended.status == st.types.run_t.STATUS_FINISHED else "ABORTED"
        if st.ended.message:
            status += f": {st.ended.message}"
        status += f" after {st.ended.wall_seconds:.1f} s"
    elif since > SILENT_AFTER:
        status = f"SILENT for {since:.0f} s (stalled, or ended without its RUN record?)"
    else:
        status = "running" if st.started is not None else "running (attached after its start)"
    inits = sorted({r.init for r in st.reports.values()})
    init = ""
    if len(inits) == 1:
        init = "  informed" if inits[0] == st.types.robot_report_t.INIT_INFORMED else "  uninformed"
    where = f"map {rec.map_name} ({rec.width}x{rec.height}), seed {rec.seed}" if rec else "map ?"
    lines.append(f"run {st.run_id}  {where}{init}  {status}")

    mode = ""
    if st.sample is not None:
        mode = "  evaluation" if st.sample.mode == st.types.step_t.MODE_EVAL else "  learning"
        mode += f" (step {st.sample.trial_step:,})"
    total = st.started.states_total if st.started else (st.ended.states_total if st.ended else None)
    explored = _n(st.states_explored)
    if total and st.states_explored is not None:
        explored += f"/{total:,} ({100.0 * st.states_explored / total:.1f}%)"
    lines.append(f"trial {_n(st.trials_done())} / {_n(st.trials_requested())}{mode}   states explored {explored}")
    if st.sample is not None:
        lines.append(f"steps {st.sample.steps_total:,}   {st.sample.steps_per_s:,.0f} steps/s   "
                     f"re-sends {st.sample.resends:,}   {st.samples_heard:,} samples"
                     + (f" ({st.samples_lost:,} lost)" if st.samples_lost else ""))
    elif st.ended is not None:
        rate = st.ended.steps_total / st.ended.wall_seconds if st.ended.wall_seconds > 0 else 0
        lines.append(f"steps {st.ended.steps_total:,}   {rate:,.0f} steps/s over the run")
    else:
        rate = st.trial_rate(now)
        lines.append(f"{rate:,.0f} trials/s (from the TRIAL records)" if rate else "trials/s: -")

    lines.append("")
    lines += _map_lines(st)
    lines.append("")

    marks = "".join(yes if e.solved else no for e in st.evals)
    if st.evals:
        e = st.evals[-1]
        n = st.num_robots
        detail = (f"after trial {e.after_trial:,}: " + ("solved" if e.solved else "not solved") +
                  f", arrival {'/'.join(map(str, e.arrival_step[:n]))} (shortest {'/'.join(map(str, e.shortest[:n]))})"
                  f", collisions {e.collisions}")
        lines.append(f"evaluations (newest last): {marks}   {detail}")
    else:
        lines.append("evaluations: none heard yet")
    converged = st.ended.converged_trial if st.ended else (st.evals[-1].converged_trial if st.evals else None)
    if converged is None:
        lines.append("convergence: -")
    elif converged >= 0:
        streak = f" ({st.evals[-1].solved_streak} solved evaluations in a row)" if st.evals else ""
        lines.append(f"convergence: converged at trial {converged:,}{streak}")
    else:
        lines.append("convergence: not converged (the latest evaluation was not solved)")
    lengths = list(st.trial_lengths)
    if lengths:
        lines.append(f"trial lengths, last {len(lengths)} trials (max {max(lengths):,} steps): "
                     f"{sparkline(lengths, ramp)}")
    else:
        lines.append("trial lengths: no TRIAL record heard yet")
    if len(st.reports) == st.num_robots and all(i in st.reports for i in range(st.num_robots)):
        lines.append("Q checksums " + " ".join(f"{st.reports[i].q_checksum & 0xFFFFFFFF:08x}"
                                               for i in range(st.num_robots)))
    return lines


def signature_line(st: WatchState) -> str:
    """Whether the records were checked, and what was dropped."""
    if st.key is None:
        return "signatures: not checked (give --key FILE, the run's key, to drop forged records)"
    c = st.receiver.counts
    dropped = [f"{c[v]:,} {v}" for v in (sign.UNSIGNED, sign.BAD_MAC, sign.UNKNOWN_SENDER, sign.REPLAYED) if c[v]]
    return (f"signatures: {c[sign.OK]:,} verified, "
            + (f"dropped {', '.join(dropped)}" if dropped else "none dropped"))


def _map_lines(st: WatchState) -> list[str]:
    grid = st.map_view.grid
    pos = list(st.sample.pos[:st.num_robots]) if st.sample is not None else None
    if grid is None:
        out = [f"map not drawn: {st.map_view.problem or 'the RUN record names it; not heard yet'}"]
        if pos is not None:
            out.append("robot cells: " + ", ".join(f"{i} at {cell}" for i, cell in enumerate(pos)))
        return out
    cells = [["#" if (x, y) in grid.walls else "." for x in range(grid.width)] for y in range(grid.height)]
    for i, (gx, gy) in enumerate(grid.goal):
        cells[gy][gx] = "abcd"[i]
    robots = []
    if pos is not None:
        for i, cell in enumerate(pos):
            if 0 <= cell < grid.width * grid.height:
                x, y = cell % grid.width, cell // grid.width
                cells[y][x] = str(i)
                robots.append(f"robot {i}: cell {cell} (x {x}, y {y})" + ("  at its goal" if (x, y) == grid.goal[i]
                                                                          else ""))
            else:
                robots.append(f"robot {i}: cell {cell} is off the map")
    else:
        robots.append("robots: no SAMPLE heard (the simulator's few-a-second snapshot gives their cells)")
    border = "+" + "-" * grid.width + "+"
    rows = [border, *("|" + "".join(r) + "|" for r in cells), border]
    n = len(grid.goal)
    side = [f"{st.map_view.source.name}: {' '.join(map(str, range(n)))} robots, {' '.join('abcd'[:n])} their goals, "
            "# wall", *robots]
    width = len(border)
    return [(row.ljust(width) + "   " + (side[i] if i < len(side) else "")).rstrip() for i, row in enumerate(rows)] + \
        [" " * (width + 3) + s for s in side[len(rows):]]


# ---- the loop ---------------------------------------------------------------------------

def watch(url: str, prefix: str, types: ModuleType, repo: Path, map_file: Path | None, rate: float,
          frames: int | None, until_end: bool, plain: bool, ascii_only: bool, timeout: float,
          out=sys.stdout, key: bytes | None = None) -> int:
    """Listen on `url` and draw. Returns 0, or 1 when a bounded watch (--frames,
    --until-end) heard nothing or timed out before the run's end."""
    import lcm  # only here: the module is usable (render, tests) without LCM

    try:
        lc = lcm.LCM(url)
    except (OSError, RuntimeError) as e:
        raise SetupError(f"cannot open LCM on {url} (a bad --lcm-url or --records-url?): {e}") from e
    st = WatchState(types, prefix, repo, map_file, key)
    clock = time.monotonic
    for name in ("RUN", "TRIAL", "EVAL", "ROBOT", "SAMPLE"):
        # LCM queues 30 messages per subscription by default; a Python loop
        # drawing a frame can fall further behind than that on a busy machine.
        sub = lc.subscribe(prefix + name, lambda ch, data: st.handle(ch, data, clock()))
        sub.set_queue_capacity(100_000)
    start = clock()
    period = 1.0 / rate
    next_frame = start
    n = 0
    try:
        while True:
            now = clock()
            while now < next_frame:
                lc.handle_timeout(max(1, int((next_frame - now) * 1000)))
                now = clock()
            next_frame += period
            if next_frame < now:  # fell behind (a slow terminal): no burst of frames
                next_frame = now + period
            n += 1
            lines = render(st, now, url, start, ascii_only)
            if plain:
                out.write(f"---- frame {n}\n" + "\n".join(lines) + "\n")
            else:
                out.write("\x1b[H\x1b[2J" + "\n".join(lines) + "\n")
            out.flush()
            if until_end and st.ended is not None:
                return 0
            if frames is not None and n >= frames:
                return 0 if st.messages else 1
            if timeout and now - start >= timeout:
                if plain:
                    out.write(f"watch: --timeout {timeout:g} s reached\n")
                return 1
    except KeyboardInterrupt:
        return 0
