"""The live view's state and frames without LCM or a clock: messages fed to
WatchState.handle, frames from render (the LCM loop is tested in
tests/integration/test_watch.py)."""
from __future__ import annotations

import pytest

from apq_tools import sign
from apq_tools.repo import fnv1a32
from apq_tools.watch import SPARK_ASCII, WatchState, render, sparkline
from conftest import REPO
from synth import eval_record, report_record, run_record, trial_record

pytestmark = pytest.mark.sanitize_skip(reason="Python only (the live view's state on synthetic records)")

MAP = REPO / "maps" / "5x5.map"
HASH = fnv1a32(MAP.read_bytes())
URL = "udpm://239.255.76.67:1?ttl=0"


def signed(h: int) -> int:
    return h - (1 << 32) if h >= 1 << 31 else h  # map_hash is an int32 on the wire


def sample(types, seq, pos=(16, 18), run_id=7, trial=5, map_hash=HASH):
    s = types.sample_t()
    s.run_id, s.sample_seq, s.map_hash, s.trial, s.trials_requested = run_id, seq, signed(map_hash), trial, 20
    s.mode, s.trial_step, s.steps_total, s.states_explored = types.step_t.MODE_EVAL, 2, 99, 42
    s.num_robots, s.pos = len(pos), list(pos) + [0] * (types.sample_t.MAX_ROBOTS - len(pos))
    s.steps_per_s, s.elapsed_s, s.resends = 1500.0, 3.0, 0
    return s


def feed(st, msgs, t0=100.0):
    names = {"run_t": "RUN", "trial_t": "TRIAL", "eval_t": "EVAL", "robot_report_t": "ROBOT", "sample_t": "SAMPLE"}
    for i, m in enumerate(msgs):
        st.handle("APQ_" + names[type(m).__name__], m.encode(), t0 + i * 0.01)
    return t0 + len(msgs) * 0.01


def frame(st, now):
    return "\n".join(render(st, now, URL, 0.0, ascii_only=True))


def started(types, **kw):
    return run_record(types, types.run_t.STATUS_STARTED, map_hash=signed(kw.pop("map_hash", HASH)), width=5,
                      height=5, **kw)


def test_a_run_is_drawn_with_the_robots_of_the_latest_sample(types):
    st = WatchState(types, repo=REPO)
    now = feed(st, [started(types), *(trial_record(types, k, 10 + k) for k in range(1, 6)),
                    eval_record(types, 5, True, converged=5), sample(types, 1), sample(types, 2, pos=(8, 6))])
    text = frame(st, now)
    assert "|.1.0.|" in text and "robot 0: cell 8 (x 3, y 1)  at its goal" in text
    assert "trial 5 / 20  evaluation (step 2)   states explored 42/600 (7.0%)" in text
    assert "converged at trial 5 (1 solved evaluations in a row)" in text
    assert "evaluations (newest last): Y   after trial 5: solved" in text
    assert "running" in text and "2 samples" in text


def test_a_map_file_that_is_not_the_runs_is_not_drawn(types, tmp_path):
    other = tmp_path / "5x5.map"
    other.write_text(MAP.read_text().replace(".b.a.", ".b#a."))
    st = WatchState(types, map_file=other)
    now = feed(st, [started(types), sample(types, 1)])
    text = frame(st, now)
    assert "map not drawn:" in text and "is not the run's map" in text
    assert "robot cells: 0 at 16, 1 at 18" in text


def test_attached_mid_run_it_adopts_the_run_and_draws_the_map_given(types):
    st = WatchState(types, repo=REPO)
    now = feed(st, [trial_record(types, 7, 3), sample(types, 4)])
    text = frame(st, now)
    assert "run 7  map ?" in text and "attached after its start" in text
    assert "map not drawn" in text
    st = WatchState(types, repo=REPO, map_file=MAP)
    now = feed(st, [trial_record(types, 7, 3), sample(types, 4)])
    assert "|.....|" in frame(st, now)


def test_a_new_run_replaces_the_old_and_other_runs_are_ignored(types):
    st = WatchState(types, repo=REPO)
    feed(st, [started(types, run_id=1), *(trial_record(types, k, 5, run_id=1) for k in range(1, 10))])
    now = feed(st, [started(types, run_id=2), trial_record(types, 1, 4, run_id=2), trial_record(types, 50, 4, run_id=1)],
               t0=200.0)
    assert st.run_id == 2 and st.trials_done() == 1 and st.other_runs == 1
    assert "run 2 " in frame(st, now) and "1 of other runs ignored" in frame(st, now)


def test_lost_samples_silence_and_the_end_are_reported(types):
    st = WatchState(types, repo=REPO)
    now = feed(st, [started(types), sample(types, 1), sample(types, 5)])
    assert st.samples_lost == 3 and "(3 lost)" in frame(st, now)
    assert "SILENT for 10 s" in frame(st, now + 10)
    feed(st, [report_record(types, 0, 0xABC), report_record(types, 1, 0xDEF),
              run_record(types, types.run_t.STATUS_ABORTED, message="robot 1 timed out", trials_done=5)])
    text = frame(st, now + 10)
    assert "ABORTED: robot 1 timed out after 2.0 s" in text and "Q checksums 00000abc 00000def" in text


def test_undecodable_messages_are_counted_not_fatal(types):
    st = WatchState(types)
    st.handle("APQ_TRIAL", b"\x00" * 5, 1.0)
    st.handle("APQ_SAMPLE", b"garbage garbage garbage", 1.0)
    assert st.undecodable == 2 and st.run_id is None
    assert "2 undecodable" in frame(st, 1.5)


def test_sparkline_scales_to_the_longest_trial():
    assert sparkline([0, 1, 2, 3, 4, 5, 6, 7], SPARK_ASCII) == SPARK_ASCII
    assert sparkline([5, 5, 5], SPARK_ASCII) == SPARK_ASCII[-1] * 3
    assert sparkline([], SPARK_ASCII) == ""
    line = sparkline([1, 100, 1], SPARK_ASCII)
    assert line[0] == line[2] == SPARK_ASCII[0] and line[1] == SPARK_ASCII[-1]




def test_three_robots_are_drawn_with_a_digit_and_a_goal_letter_each(types):
    """A map of three robots (maps/multi/cross3_9x9.map): the RUN and SAMPLE records' num_robots say how many
    of their fixed MAX_ROBOTS entries count; every robot is drawn and named, and the three checksums shown."""
    path = REPO / "maps" / "multi" / "cross3_9x9.map"
    h = fnv1a32(path.read_bytes())
    st = WatchState(types, map_file=path)
    run = run_record(types, types.run_t.STATUS_STARTED, map_hash=signed(h), width=9, height=9, num_robots=3,
                     map_name="cross3_9x9")
    reports = [report_record(types, r, 0x1000 + r) for r in range(3)]
    now = feed(st, [run, sample(types, 1, pos=(46, 52, 12), map_hash=h), *reports])
    text = frame(st, now)
    assert "cross3_9x9.map: 0 1 2 robots, a b c their goals, # wall" in text
    for r, cell in enumerate((46, 52, 12)):
        assert f"robot {r}: cell {cell} (x {cell % 9}, y {cell // 9})" in text
    assert "robot 3" not in text
    assert "Q checksums 00001000 00001001 00001002" in text
    assert "|...2.....|" in text  # robot 2 at cell 12 (x 3, y 1), its start


def test_with_the_key_only_the_simulators_signed_records_are_drawn(types):
    """--key: a record must carry the simulator's signature under the run's key with a counter above its
    last; a forger's records (unsigned, another key, another sender) and a replayed one are dropped and
    counted on the frame, and the run drawn is the real one."""
    key, other = bytes(range(32)), bytes(32)
    st = WatchState(types, repo=REPO, key=key)
    counter = [1000]

    def sim(m, chan):  # the simulator's next signed datagram
        counter[0] += 1
        return sign.sign(key, sign.SENDER_SIM, counter[0], chan, m.encode())

    real = [("APQ_RUN", started(types)), *(("APQ_TRIAL", trial_record(types, k, 10 + k)) for k in range(1, 4)),
            ("APQ_SAMPLE", sample(types, 1, pos=(8, 6)))]
    t = 100.0
    for chan, m in real:
        st.handle(chan, sim(m, chan), t)
        t += 0.01
    replayed = sim(trial_record(types, 9, 500), "APQ_TRIAL")
    forged = sample(types, 2, pos=(0, 24))
    for chan, data in [("APQ_SAMPLE", forged.encode()),                                          # unsigned
                       ("APQ_SAMPLE", sign.sign(other, sign.SENDER_SIM, 10**9, "APQ_SAMPLE", forged.encode())),
                       ("APQ_SAMPLE", sign.sign(key, 0, 10**9, "APQ_SAMPLE", forged.encode())),   # robot 0 signs
                       ("APQ_TRIAL", replayed), ("APQ_TRIAL", replayed)]:                         # the second replayed
        st.handle(chan, data, t)
        t += 0.01
    text = frame(st, t)
    assert "|.1.0.|" in text and "robot 0: cell 8" in text          # the real sample, not the forged one
    assert "trial 9 / 20" in text                                     # the one genuine copy of trial 9
    assert ("signatures: 6 verified, dropped 1 unsigned, 1 bad-mac, 1 unknown-sender, 1 replayed"
            in text), text
    # A new run (its RUN STARTED, signed) is followed, and the counters go on growing across it.
    st.handle("APQ_RUN", sim(started(types, run_id=8), "APQ_RUN"), t)
    assert st.run_id == 8 and "6 verified" not in frame(st, t) and "7 verified" in frame(st, t)


def test_without_the_key_the_frame_says_nothing_is_checked(types):
    st = WatchState(types, repo=REPO)
    now = feed(st, [started(types)])
    assert "signatures: not checked (give --key FILE" in frame(st, now)
