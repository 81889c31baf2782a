"""The records log the simulator writes itself (apq_sim --records-log, LCM's
own log writer) and the run's three buses (host_tools/apq_tools/buses.py):
- the log holds every record of the run, is what lcm.EventLog reads, and
  agrees with what a listener heard on the records bus;
- a simulator killed with SIGKILL mid-run leaves a log with every record up
  to the kill, whole (each record reaches the kernel in one write before the
  run goes on), readable without damage;
- a log that cannot be created is refused before the run (exit 2), one that
  cannot be written ends the run with an ABORTED record (exit 3);
- no passenger on the step traffic: on the step bus only steps travel, on
  the answer bus only the robots' answers and reports, on the records bus
  only records, so a process hears only what it needs.
Test ports 7940-7944."""
from __future__ import annotations

import collections
import os
import signal
import subprocess
import sys
import threading
import time

import lcm

from harness import KEY_ARGS, REPO, ROBOTS, SIM, apq, bus_url, lcm_url, run_system, start_robots

TRIALS = 600


def events(path):
    return list(lcm.EventLog(str(path)))


def test_the_records_log_holds_the_whole_run_as_heard_on_the_records_bus(tmp_path):
    log = tmp_path / "records.lcmlog"
    res = run_system(7940, init="uninformed", seed=3, trials=TRIALS, sim_extra=("--records-log", str(log)))
    assert res.sim_rc == 0, res.sim_err
    evs = events(log)
    counts = collections.Counter(e.channel for e in evs)
    assert counts["APQ_TRIAL"] == TRIALS and counts["APQ_EVAL"] == TRIALS // 50
    assert counts["APQ_RUN"] == 2 and counts["APQ_SUMMARY"] == 1 and counts["APQ_SAMPLE"] >= 1
    assert counts["APQ_ROBOT"] >= len(ROBOTS)
    assert set(counts) <= {"APQ_" + c for c in ("RUN", "TRIAL", "EVAL", "ROBOT", "SUMMARY", "SAMPLE")}
    assert [e.eventnum for e in evs] == list(range(len(evs)))  # LCM's writer numbers the events
    times = [e.timestamp for e in evs]
    assert times == sorted(times) and times[0] > 1.6e15  # microseconds since the epoch, as lcm-logger's
    trials = [apq.trial_t.decode(e.data) for e in evs if e.channel == "APQ_TRIAL"]
    assert [t.trial for t in trials] == list(range(1, TRIALS + 1))
    heard = {t.trial: t.encode() for t in res.live.trials}  # the listener on the records bus
    assert heard and all(heard[t.trial] == t.encode() for t in trials if t.trial in heard)
    assert res.live.reports and all(res.live.reports[i].q_checksum == res.checksums()[i] for i in res.live.reports)
    reports = {r.robot_id: r for r in (apq.robot_report_t.decode(e.data) for e in evs if e.channel == "APQ_ROBOT")}
    assert [reports[i].q_checksum for i in ROBOTS] == res.checksums()
    end = apq.run_t.decode([e for e in evs if e.channel == "APQ_RUN"][-1].data)
    assert end.status == apq.run_t.STATUS_FINISHED and end.trials_done == TRIALS


def test_a_killed_simulator_leaves_every_record_it_made(tmp_path):
    log = tmp_path / "records.lcmlog"
    robots = start_robots(7941, init="uninformed", seed=4)
    sim = subprocess.Popen([str(SIM), *KEY_ARGS, "--map", str(REPO / "maps/5x5.map"), "--trials", "1000000", "--seed", "4",
                            "--lcm-url", lcm_url(7941), "--progress", "0", "--records-log", str(log)],
                           stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 30
        while (not log.exists() or log.stat().st_size < 20000) and time.monotonic() < deadline:
            assert sim.poll() is None, sim.stderr.read()
            time.sleep(0.05)
        os.kill(sim.pid, signal.SIGKILL)
        sim.wait()
    finally:
        for p in [sim, *robots]:
            if p.poll() is None:
                p.kill()
            p.wait()
    data = log.read_bytes()
    evs = events(log)
    # Whole events to the last byte: the file ends where the last event ends.
    assert evs and sum(28 + len(e.channel) + len(e.data) for e in evs) == len(data)
    trials = [apq.trial_t.decode(e.data).trial for e in evs if e.channel == "APQ_TRIAL"]
    assert trials == list(range(1, len(trials) + 1)) and len(trials) > 100
    assert evs[0].channel == "APQ_RUN" and not any(e.channel == "APQ_SUMMARY" for e in evs)
    # The host tools read it as a run cut short, every trial of it there.
    env = dict(os.environ, PYTHONPATH=str(REPO / "host_tools"))
    r = subprocess.run([sys.executable, "-m", "apq_tools", "csv", str(log)], capture_output=True, text=True,
                       env=env, cwd=REPO, timeout=60)
    assert r.returncode == 0, r.stderr
    assert len(r.stdout.splitlines()) == len(trials) + 1


def test_a_records_log_that_cannot_be_written_is_refused_or_ends_the_run(tmp_path):
    r = subprocess.run([str(SIM), *KEY_ARGS, "--map", str(REPO / "maps/5x5.map"), "--lcm-url", lcm_url(7942),
                        "--records-log", str(tmp_path / "no" / "such" / "dir.lcmlog")],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "cannot create the records log" in r.stderr, r.stderr
    if not os.path.exists("/dev/full"):
        return
    # /dev/full opens but every write fails (ENOSPC): the first record aborts the run, on the bus.
    res = run_system(7943, init="informed", trials=50, sim_extra=("--records-log", "/dev/full"))
    assert res.sim_rc == 3, res.sim_err
    assert "cannot write the records log /dev/full" in res.sim_err
    assert res.aborted and "cannot write the records log" in res.aborted[0].message
    assert res.robot_rcs == [0 for _ in ROBOTS]  # told to stop, not left waiting


class BusListener:
    """Counts the channels heard on one bus (every channel)."""

    def __init__(self, url):
        self.lc = lcm.LCM(url)
        self.heard = collections.Counter()
        self.lc.subscribe(".*", lambda ch, _data: self.heard.update([ch])).set_queue_capacity(1_000_000)
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._loop, daemon=True)
        self._t.start()

    def _loop(self):
        while not self._stop.is_set():
            self.lc.handle_timeout(50)

    def close(self):
        time.sleep(0.3)
        self._stop.set()
        self._t.join(timeout=5)
        return self.heard


def test_each_bus_carries_only_its_own_traffic():
    port = 7944
    listeners = {bus: BusListener(bus_url(port, bus)) for bus in ("step", "answer", "records")}
    try:
        res = run_system(port, init="informed", seed=6, trials=200)
    finally:
        heard = {bus: lst.close() for bus, lst in listeners.items()}
    for counts in heard.values():  # LCM's own: each subscribing instance checks its socket once at start
        counts.pop("LCM_SELF_TEST", None)
    assert res.sim_rc == 0, res.sim_err
    assert set(heard["step"]) == {"APQ_STEP"}
    assert set(heard["answer"]) == {"APQ_ACTION", "APQ_ROBOT"}
    assert set(heard["records"]) == {"APQ_" + c for c in ("RUN", "TRIAL", "EVAL", "ROBOT", "SUMMARY", "SAMPLE")}
    assert heard["step"]["APQ_STEP"] >= res.finished[0].steps_total
    assert heard["answer"]["APQ_ACTION"] >= len(ROBOTS) * res.finished[0].steps_total
    assert heard["records"]["APQ_TRIAL"] == 200

