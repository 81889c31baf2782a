"""An lcm-logger process recording one bus of a run, with proof that it records.

sim-run uses it only for the step log (when asked for: short runs,
--log-steps), one logger on the step bus and one on the answer bus, merged
into one file at the end (`merge_logs`). The records never go through a
logger: the simulator writes them into their log itself (--records-log).

UDP multicast gives no delivery feedback, so we check the logger end to end:
we publish probe messages on <prefix>PROBE and read the log file until one
shows up. A probe seen before the run starts proves the logger is subscribed;
a probe published after every process has exited and then seen in the file
proves everything sent before it has been written (the logger writes events
in arrival order, and on loopback a datagram is queued at the receiver when
it is sent). Only then is the logger stopped."""
from __future__ import annotations

import os
import re
import signal
import subprocess
import time
import uuid
from pathlib import Path

import lcm

from .buses import lcm_url  # noqa: F401  (re-exported: the tools' one-host URL of a port)
from .logs import PROBE_CHANNEL, FramingStats, scan
from .repo import ToolError, logger_binary

PROBE_INTERVAL = 0.1  # the logger flushes every 100 ms
# The loggers' socket receive buffer (LCM's recv_buf_size; the kernel grants
# at most net.core.rmem_max). With the default (~208 KB, a few hundred
# datagrams) a logger that a loaded machine leaves unscheduled for a moment
# loses the datagrams that overflow it: seen as a step log without the
# robots' final reports. 4 MiB holds thousands.
LOGGER_RECV_BUF = 4 * 1024 * 1024


def with_recv_buf(url: str, size: int = LOGGER_RECV_BUF) -> str:
    """url with recv_buf_size=size, unless it names one already."""
    if "recv_buf_size=" in url:
        return url
    return url + ("&" if "?" in url else "?") + f"recv_buf_size={size}"


def count_channel(path: Path, channel: str) -> int:
    """Events of `channel` in the LCM log `path` (0 when there is none)."""
    if not path.exists():
        return 0
    return sum(1 for ev in scan(path.read_bytes(), FramingStats()) if ev.channel == channel)


def channel_regex(prefix: str, kinds) -> str:
    """What one logger subscribes to: the channels `kinds` (e.g. the step
    bus's buses.CHANNELS["step"]) and our probes."""
    return re.escape(prefix) + "(" + "|".join((*kinds, PROBE_CHANNEL)) + ")"


def merge_logs(parts: list[Path], out: Path, drop_channels=()) -> int:
    """Write the events of the logs `parts` into one LCM log `out` (LCM's own
    writer, lcm.EventLog), in timestamp order (ties: the order of `parts`,
    then of the file), leaving out `drop_channels`; returns the events
    written. Damaged parts give what can be read (logs.scan)."""
    events = []
    for k, part in enumerate(parts):
        if not part.exists():
            continue
        stats = FramingStats()
        data = part.read_bytes()
        events += [(ev.timestamp, k, i, ev.channel, ev.data) for i, ev in enumerate(scan(data, stats))
                   if ev.channel not in drop_channels]
    events.sort()
    log = lcm.EventLog(str(out), "w", overwrite=True)
    try:
        for timestamp, _, _, channel, data in events:
            log.write_event(timestamp, channel, data)
    finally:
        log.close()
    return len(events)


class LogCapture:
    def __init__(self, url: str, log_path: Path, regex: str, prefix: str, stderr_path: Path):
        self.url, self.log_path, self.regex, self.stderr_path = url, log_path, regex, stderr_path
        self.probe_channel = prefix + PROBE_CHANNEL
        self.token = uuid.uuid4().hex.encode()  # tells our probes from another capture's on the same port
        self.probes_sent = 0
        self.offset = 0  # how far the log file has been read
        self.proc: subprocess.Popen | None = None
        try:
            self.lc = lcm.LCM(url)
        except (OSError, RuntimeError) as e:
            raise ToolError(f"cannot open LCM on {url}: {e}") from e

    def argv(self) -> list[str]:
        return [str(logger_binary()), "-f", "-q", "-l", with_recv_buf(self.url), "-c", self.regex, str(self.log_path)]

    def start(self, timeout: float) -> None:
        """Start the logger and return once it demonstrably records."""
        with open(self.stderr_path, "wb") as err:
            # Own process group: a Ctrl-C meant for sim-run must not stop the logger early
            # (not a session of its own: see the runner module docstring).
            self.proc = subprocess.Popen(self.argv(), stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                         stderr=err, process_group=0)
        if not self.sync(timeout):
            self.stop(timeout=2)
            raise ToolError(f"lcm-logger did not record a probe within {timeout:.0f} s on {self.url}"
                            f"{self._stderr_tail()}")

    def sync(self, timeout: float) -> bool:
        """Publish probes until one published by this call appears in the log."""
        first = self.probes_sent
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                return False
            self.lc.publish(self.probe_channel, self.token + b" %d" % self.probes_sent)
            self.probes_sent += 1
            time.sleep(PROBE_INTERVAL)
            if self._seen_probe(first):
                return True
        return False

    def _seen_probe(self, first: int) -> bool:
        """Read the new part of the log; a partly written last event is left for next time."""
        try:
            with open(self.log_path, "rb") as f:
                f.seek(self.offset)
                buf = f.read()
        except FileNotFoundError:
            return False
        stats = FramingStats()
        found = False
        for ev in scan(buf, stats, live=True):
            if ev.channel == self.probe_channel and ev.data.startswith(self.token + b" "):
                found = found or int(ev.data.split()[1]) >= first
        self.offset += stats.end
        return found

    def stop(self, timeout: float) -> int:
        """SIGINT (the logger closes its file cleanly on it); SIGKILL as a last resort."""
        if self.proc.poll() is None:
            os.kill(self.proc.pid, signal.SIGINT)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        return self.proc.returncode

    def _stderr_tail(self) -> str:
        text = self.stderr_path.read_text(errors="replace").strip() if self.stderr_path.exists() else ""
        return f"; lcm-logger said: {text[-500:]}" if text else ""
