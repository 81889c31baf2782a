"""`verify LOG --key FILE`, and analyze/csv refusing a log that does not verify
(host_tools/apq_tools/verify.py), on hand-made signed logs; the runner's key
file (runner.choose_key, sign.read_key). No process is started: a second."""
from __future__ import annotations

import os
import stat

import pytest

from apq_tools import sign
from apq_tools.runner import RunConfig, check_key_file, choose_key, key_args, key_env
from apq_tools.repo import SetupError
from conftest import tool
from synth import CHANNELS, simple_run, write_log

KEY = bytes(range(32))
OTHER = bytes(range(1, 33))


def signed_events(types, key=KEY, prefix="APQ_"):
    """simple_run's records as the simulator writes them: signed, the robots' ROBOT reports by the robots."""
    counters, events = {}, []
    for m in simple_run(types):
        channel = prefix + CHANNELS[type(m).__name__]
        sender = m.robot_id if channel.endswith("ROBOT") else sign.SENDER_SIM
        counters[sender] = counters.get(sender, 1000) + 7
        events.append((channel, sign.sign(key, sender, counters[sender], channel, m.encode())))
    return events


def key_file(path, key=KEY, mode=0o600, text=False):
    path.write_bytes(key.hex().encode() + b"\n" if text else key)
    path.chmod(mode)
    return path


def test_a_signed_log_verifies_and_is_analysed(types, tmp_path):
    log = write_log(tmp_path / "informed.lcmlog", [("APQ_PROBE", b"sim-run probe"), *signed_events(types)])
    key_file(tmp_path / "run.key")
    r = tool("verify", log)  # the key beside the log
    assert r.returncode == 0, r.stderr
    assert "27 events verified (robot 0: 1, robot 1: 1, simulator: 25); 1 PROBE events" in r.stdout
    r = tool("verify", log, "--key", key_file(tmp_path / "hex.key", text=True))
    assert r.returncode == 0, r.stderr
    assert tool("analyze", log, "--out", tmp_path / "out").returncode == 0
    assert tool("csv", log).returncode == 0


@pytest.mark.parametrize("attack,why", [
    ("unsigned", "unsigned (no APQs trailer)"),
    ("other_key", "bad MAC (sender 8"),
    ("altered", "bad MAC (sender 8"),
    ("robot_as_sim", "sender 0 may not sign on TRIAL (expected [8])"),
    ("report_of_another_robot", "sender 0 may not sign on ROBOT (expected [1])"),
    ("replayed", "replayed: counter"),
    ("foreign_channel", "not a channel of an APQ run"),
    ("garbage", "corrupt bytes before this event"),
])
def test_the_first_bad_event_is_named(types, tmp_path, attack, why):
    events = signed_events(types)
    trial_channel, trial = events[5]
    msg = sign.open_signed(KEY, trial_channel, trial).msg
    bad = {"unsigned": (trial_channel, msg),
           "other_key": (trial_channel, sign.sign(OTHER, 8, 1 << 40, trial_channel, msg)),
           "altered": (trial_channel, trial[:3] + bytes([trial[3] ^ 1]) + trial[4:]),
           "robot_as_sim": (trial_channel, sign.sign(KEY, 0, 1 << 40, trial_channel, msg)),
           "report_of_another_robot": ("APQ_ROBOT", sign.sign(KEY, 0, 1 << 40, "APQ_ROBOT",
                                                             sign.open_signed(KEY, "APQ_ROBOT", events[-3][1]).msg)),
           "replayed": events[3],
           "foreign_channel": ("OTHER_TRIAL", sign.sign(KEY, 8, 1 << 40, "OTHER_TRIAL", msg)),
           }.get(attack)
    if bad is not None:
        events.insert(7, bad)
    log = write_log(tmp_path / "informed.lcmlog", events)
    if attack == "garbage":
        data = log.read_bytes()
        cut = data.index(b"\xed\xa1\xda\x01", len(data) // 2)
        log.write_bytes(data[:cut] + b"x" * 50 + data[cut:])
    key = key_file(tmp_path / "k")
    r = tool("verify", log, "--key", key)
    assert r.returncode == 1, r.stdout + r.stderr
    assert why in r.stdout, r.stdout
    if attack != "garbage":
        assert "event 8 (event number 7, channel " in r.stdout and "timestamp 1007000" in r.stdout
    if attack == "other_key":  # analysis refuses it (a few seconds: once)
        commands = (["analyze", log, "--out", tmp_path / "out"], ["csv", log])
        for command in commands:
            r = tool(*command, "--key", key)
            assert r.returncode == 1 and "does not verify" in r.stderr and why in r.stderr, r.stderr
            assert "--no-verify" in r.stderr and not (tmp_path / "out").exists()
        for command in commands:
            assert tool(*command, "--no-verify").returncode == 0
        assert (tmp_path / "out" / "informed_trials.csv").exists()


def test_any_order_takes_a_senders_datagrams_out_of_order_but_not_twice(types, tmp_path):
    events = signed_events(types)
    events[5], events[6] = events[6], events[5]  # two trials of the simulator, heard the other way round
    log = write_log(tmp_path / "informed.steps.lcmlog", events)
    key = key_file(tmp_path / "k")
    r = tool("verify", log, "--key", key)
    assert r.returncode == 1 and "event 7 " in r.stdout and "--any-order" in r.stdout, r.stdout
    assert tool("verify", log, "--key", key, "--any-order").returncode == 0
    log = write_log(tmp_path / "twice.lcmlog", [*events, events[3]])
    r = tool("verify", log, "--key", key, "--any-order")
    assert r.returncode == 1 and "replayed: counter" in r.stdout and "came before" in r.stdout, r.stdout


def step_events(types, n=6, key=KEY):
    """n steps of the simulator and each robot's answer, signed, in order: a step log's start."""
    events, counter = [], {0: 5000, 1: 5000, sign.SENDER_SIM: 5000}
    for seq in range(1, n + 1):
        st = types.step_t()
        st.run_id, st.seq, st.num_robots = 1, seq, 2
        counter[sign.SENDER_SIM] += 1
        events.append(("APQ_STEP", sign.sign(key, sign.SENDER_SIM, counter[sign.SENDER_SIM], "APQ_STEP",
                                             st.encode())))
        for rid in (0, 1):
            a = types.action_t()
            a.run_id, a.robot_id, a.seq, a.action = 1, rid, seq, 0
            counter[rid] += 1
            events.append(("APQ_ACTION", sign.sign(key, rid, counter[rid], "APQ_ACTION", a.encode())))
    return events


def test_a_step_log_gets_the_any_order_rule_by_itself(types, tmp_path):
    """A log whose start holds step traffic is a captured step log: a sender's datagrams out of order
    verify without --any-order (still never twice); --in-order forces the increasing rule; a records log
    out of order still fails (test above)."""
    events = step_events(types)
    events[3], events[6] = events[6], events[3]  # two steps of the simulator, heard the other way round
    log = write_log(tmp_path / "informed.steps.lcmlog", events)
    key = key_file(tmp_path / "k")
    r = tool("verify", log, "--key", key)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "18 events verified" in r.stdout and "counters distinct (a captured step log)" in r.stdout, r.stdout
    r = tool("verify", log, "--key", key, "--in-order")
    assert r.returncode == 1 and "replayed: counter" in r.stdout and "increasing" in r.stdout, r.stdout
    r = tool("verify", write_log(tmp_path / "twice.lcmlog", [*events, events[2]]), "--key", key)
    assert r.returncode == 1 and "came before" in r.stdout, r.stdout
    r = tool("verify", log, "--key", key, "--in-order", "--any-order")
    assert r.returncode == 2 and "not allowed with argument" in r.stderr


def test_an_unusable_key_or_log_exits_2(types, tmp_path):
    log = write_log(tmp_path / "informed.lcmlog", signed_events(types))
    r = tool("verify", log)
    assert r.returncode == 2 and "no key to verify it with" in r.stderr and "--no-verify" in r.stderr
    assert tool("analyze", log, "--out", tmp_path / "o").returncode == 2
    r = tool("verify", log, "--key", key_file(tmp_path / "open.key", mode=0o644))
    assert r.returncode == 2 and "mode 0644" in r.stderr and "chmod 600" in r.stderr
    (tmp_path / "short.key").write_bytes(b"abc")
    (tmp_path / "short.key").chmod(0o600)
    r = tool("verify", log, "--key", tmp_path / "short.key")
    assert r.returncode == 2 and "expected 32 raw bytes or 64 hex digits" in r.stderr
    assert KEY.hex() not in r.stderr + r.stdout
    r = tool("verify", tmp_path / "missing.lcmlog", "--key", tmp_path / "open.key")
    assert r.returncode == 2 and "cannot read log" in r.stderr
    assert tool("verify").returncode == 2
    assert tool("verify", log, "--key", key_file(tmp_path / "k")).returncode == 0


def _cfg(tmp_path, **kw):
    return RunConfig(repo=tmp_path, map_name="5x5", map_path=tmp_path / "5x5.map", inits=["informed"], values={},
                     port=7667, out=tmp_path, log_steps_max_trials=0, prefix="APQ_", run_id=None, timeout=0, **kw)


def test_a_run_gets_its_own_key_mode_0600(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    cfg = _cfg(tmp_path)
    path = choose_key(cfg, a)
    assert path == a / "run.key" and stat.S_IMODE(path.stat().st_mode) == 0o600
    assert len(path.read_bytes()) == 32 and sign.read_key(path) != sign.read_key(choose_key(cfg, b))
    cfg.key_path = path
    assert key_args(cfg) == ["--key-file", str(path)] and key_env(cfg) == {"APQ_KEY_FILE": str(path)}
    with pytest.raises(FileExistsError):  # never overwritten
        choose_key(cfg, a)


def test_a_given_key_is_checked_and_linked(tmp_path):
    (tmp_path / "run").mkdir()
    cfg = _cfg(tmp_path, key_file=key_file(tmp_path / "mine.key", text=True))
    check_key_file(cfg)
    cfg.key_path = choose_key(cfg, tmp_path / "run")
    assert cfg.key_path == (tmp_path / "mine.key").resolve()
    assert sign.read_key(tmp_path / "run" / "run.key") == KEY
    for mode in (0o640, 0o604):
        os.chmod(tmp_path / "mine.key", mode)
        with pytest.raises(SetupError, match="group and others may read"):
            check_key_file(cfg)
    insecure = _cfg(tmp_path, insecure=True)
    assert choose_key(insecure, tmp_path) is None
    assert key_args(insecure) == ["--insecure"] and key_env(insecure) == {"APQ_INSECURE": "1"}
