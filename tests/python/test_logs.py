"""The log reader: framing, damage accounting, and choosing the run's records."""
from __future__ import annotations

import lcm
import pytest

from apq_tools.logs import SYNC, FramingStats, iter_events, read_run_log, scan
from synth import eval_record, run_record, simple_run, trial_record, write_log

pytestmark = pytest.mark.sanitize_skip(reason="Python only (the log reader; the run it reads, conftest.both_run, is test_sim_run's)")


def test_framing_matches_lcm_eventlog_on_a_real_log(both_run):
    path = both_run.folder / "informed.lcmlog"
    theirs = [(e.eventnum, e.timestamp, e.channel, e.data) for e in lcm.EventLog(str(path))]
    stats = FramingStats()
    ours = [(e.eventnum, e.timestamp, e.channel, e.data) for e in iter_events(path, stats)]
    assert ours == theirs
    assert stats.events == len(theirs) > 0
    assert stats.skipped_bytes == stats.truncated_tail_bytes == 0


def test_truncated_last_event_is_counted_not_fatal(tmp_path, types):
    data = write_log(tmp_path / "full.lcmlog", simple_run(types)).read_bytes()
    cut = tmp_path / "cut.lcmlog"
    cut.write_bytes(data[:-7])
    log = read_run_log(cut, types)
    assert log.framing.truncated_tail_bytes > 7  # the whole partial event, header included
    assert log.ended is None  # the FINISHED record was the cut one
    assert len(log.trials) == 20 and len(log.reports) == log.num_robots == 2


def test_corrupt_bytes_are_skipped_and_later_events_recovered(tmp_path, types):
    data = write_log(tmp_path / "full.lcmlog", simple_run(types)).read_bytes()
    # In the middle of an event a third into the log (garbage in a sync word would cost the event before it
    # too: that one is then not followed by a sync word).
    syncs = [i for i in range(len(data)) if data.startswith(SYNC, i)]
    k = next(j for j, at in enumerate(syncs) if at >= len(data) // 3)
    start = (syncs[k] + syncs[k + 1]) // 2
    bad = tmp_path / "bad.lcmlog"
    bad.write_bytes(data[:start] + b"\x00garbage" * 40 + data[start:])
    log = read_run_log(bad, types)
    assert log.framing.skipped_bytes >= 320
    assert log.ended is not None and log.ended.trials_done == 20
    # At most the event the garbage landed in is lost.
    assert 19 <= len(log.trials) <= 20


def test_live_scan_stops_before_a_partial_event_and_resumes(tmp_path, types):
    data = write_log(tmp_path / "a.lcmlog", simple_run(types)).read_bytes()
    stats = FramingStats()
    first = list(scan(data[:1000], stats, live=True))
    assert stats.truncated_tail_bytes == 0 and 0 < stats.end <= 1000
    rest_stats = FramingStats()
    rest = list(scan(data, rest_stats, start=stats.end, live=True))
    assert len(first) + len(rest) == len(list(lcm.EventLog(str(tmp_path / "a.lcmlog"))))


def test_other_runs_unknown_channels_and_undecodable_events_are_counted(tmp_path, types):
    msgs = simple_run(types, run_id=7)
    foreign = [run_record(types, types.run_t.STATUS_STARTED, run_id=99), trial_record(types, 1, 500, run_id=99),
               eval_record(types, 10, True, 10, run_id=99)]
    noise = [("APQ_TRIAL", b"not a trial"), ("OTHER_CHANNEL", b"x"), ("APQ_STEP", b"s"), ("APQ_PROBE", b"p"),
             ("APQ_SAMPLE", b"a live view's snapshot")]
    path = write_log(tmp_path / "mixed.lcmlog", msgs[:3] + foreign + noise + msgs[3:])
    log = read_run_log(path, types)
    assert log.run_id == 7
    assert log.counts["foreign_run"] == 3
    assert log.counts["undecodable"] == 1
    assert log.counts["unknown_channel"] == 1
    assert log.counts["step_messages"] == 1 and log.counts["probes"] == 1
    assert log.counts["sample_messages"] == 1  # counted, never decoded: the analysis needs only the records
    assert [t.steps for t in log.trials] == list(range(1, 21))  # the foreign 500-step trial is not among them


def test_without_started_record_the_first_record_names_the_run(tmp_path, types):
    path = write_log(tmp_path / "late.lcmlog", simple_run(types, run_id=5)[1:])
    log = read_run_log(path, types)
    assert log.run_id == 5 and log.started is None and len(log.trials) == 20


def test_duplicate_trial_records_are_kept_once(tmp_path, types):
    msgs = simple_run(types)
    path = write_log(tmp_path / "dup.lcmlog", msgs[:5] + [trial_record(types, 2, 99)] + msgs[5:])
    log = read_run_log(path, types)
    assert [t.trial for t in log.trials] == list(range(1, 21))
    assert log.trials[1].steps == 2
    assert log.counts["duplicate_records"] == 1
