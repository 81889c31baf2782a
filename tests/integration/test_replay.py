"""Replay, tested: the records log of a real `sim-run` (<init>.lcmlog, which
the simulator writes itself with LCM's log writer), played with
`lcm-logplayer` onto a fresh records bus into a fresh `lcm-logger` (proven to
record by probes before the replay starts and after it ends), gives the same
tables from the host tools: every CSV byte for byte, summary.json equal
except what names the file or the moment (`created`, `log`) and the logger's
own probes, which the original log does not have (`log_events`: the events
that are not probes must be the same number).

The speed is one the bus can carry, chosen from the log (replay.py)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from harness import REPO, bus_url, udp_port
from replay import PLAYER, replay_speed

sys.path.insert(0, str(REPO / "host_tools"))
from apq_tools.buses import CHANNELS  # noqa: E402
from apq_tools.capture import LogCapture, channel_regex  # noqa: E402

pytestmark = pytest.mark.sanitize_skip(reason="Python and lcm-logplayer on a sim-run's log; the sim-run is the C paths test_lcm_system.py runs")

PY = sys.executable
RECORDS = "APQ_(" + "|".join(CHANNELS["records"]) + ")"
TRIALS = 400


def tool(*args, timeout=180):
    env = dict(os.environ, PYTHONPATH=str(REPO / "host_tools"))
    return subprocess.run([PY, "-m", "apq_tools", *map(str, args)], capture_output=True, text=True, cwd=REPO,
                          env=env, timeout=timeout)


def replay(log: Path, out: Path, port: int) -> float:
    """Play `log`'s records into a fresh logger writing `out`; returns the speed used."""
    url = bus_url(port, "records")
    # At most 3 events in any 10 ms: a logger (30 queued messages) descheduled
    # for 100 ms on this busy machine still loses none.
    speed = replay_speed(log, {"APQ_" + k for k in CHANNELS["records"]}, burst=3)
    capture = LogCapture(url, out, channel_regex("APQ_", CHANNELS["records"]), "APQ_",
                         out.with_suffix(".logger.stderr"))
    capture.start(10)
    try:
        r = subprocess.run([str(PLAYER), "-s", f"{speed:.4f}", "-e", RECORDS, "-l", url, str(log)],
                           capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stderr
        assert capture.sync(10), "the logger did not confirm the end of the replay"
    finally:
        assert capture.stop(5) == 0
    return speed


def without_probes(log_events: dict) -> dict:
    d = dict(log_events)
    d["events"] -= d.pop("probes", 0)
    return d


@pytest.fixture(scope="module")
def original(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs")
    r = tool("sim-run", "--map", "5x5", "--init", "both", "--trials", TRIALS, "--seed", 9,
             "--log-steps-max-trials", 0, "--port", udp_port(7966), "--out", out)
    assert r.returncode == 0, r.stderr
    return (out / "latest").resolve()


def test_replayed_records_give_the_same_tables(original, tmp_path):
    logs = [original / "uninformed.lcmlog", original / "informed.lcmlog"]
    replayed = tmp_path / "replayed"
    replayed.mkdir()
    speeds = [replay(log, replayed / log.name, 7967) for log in logs]
    assert all(0 < s <= 1 for s in speeds)

    a, b = tmp_path / "a", tmp_path / "b"
    for logs_, out in ((logs, a), ([replayed / log.name for log in logs], b)):
        r = tool("analyze", *logs_, "--out", out, "--key", original / "run.key")  # the replay's bytes are signed
        assert r.returncode == 0, r.stderr
    csvs = sorted(p.name for p in a.glob("*.csv"))
    assert csvs == ["informed_evals.csv", "informed_trials.csv", "uninformed_evals.csv", "uninformed_trials.csv"]
    for name in csvs:
        assert (b / name).read_bytes() == (a / name).read_bytes(), name
    assert len((a / "informed_trials.csv").read_text().splitlines()) == TRIALS + 1  # nothing was lost originally

    sa, sb = (json.loads((d / "summary.json").read_text()) for d in (a, b))
    for s in (sa, sb):
        del s["created"]
    for ra, rb in zip(sa["runs"], sb["runs"]):
        assert ra["missing_trial_records"] == rb["missing_trial_records"] == 0
        assert ra["status"] == "finished"
        assert "probes" not in ra["log_events"] and ra["log_events"]["sample_messages"] > 0
        assert rb["log_events"]["probes"] > 0 and "unknown_channel" not in rb["log_events"]
        assert without_probes(rb.pop("log_events")) == without_probes(ra.pop("log_events"))
        assert ra.pop("log") != rb.pop("log")
    assert sa == sb
    assert len(sa["runs"]) == 2
