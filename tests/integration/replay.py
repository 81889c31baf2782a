"""Replaying LCM logs in tests: the native lcm-logplayer, at a speed the bus
can carry.

The speed is chosen from the log so that the replay sends at most `burst`
events in any 10 ms: well under the 30 messages LCM queues per subscription,
so a listener (a logger, a watcher) that is not scheduled for a few
milliseconds still loses nothing. Issue 11 measured 9% of a log lost when it
was replayed at high speed."""
from __future__ import annotations

import bisect
from pathlib import Path

import lcm

PLAYER = Path(lcm.__file__).resolve().parents[1] / "bin" / "lcm-logplayer"  # the native one, as for the logger
WINDOW_US = 10_000


def replay_speed(path: Path, channels=None, burst: int = 10) -> float:
    """The fastest speed, at most 1, at which no 10 ms of the replay holds more
    than `burst` of the events on `channels` (None: every channel)."""
    times = sorted(e.timestamp for e in lcm.EventLog(str(path)) if channels is None or e.channel in channels)
    worst = 1
    for i, t in enumerate(times):  # the most events in any WINDOW_US of the log's own time
        worst = max(worst, bisect.bisect_right(times, t + WINDOW_US) - i)
    return min(1.0, burst / worst)
