"""The Cortex-M4 robot image in a live LCM run: under qemu-system-arm, behind
the serial bridge (firmware/host/bridge_main.c, firmware/README.md "The image
in the loop").

A run with the image as robot 1 (or both robots) gives the host-robot run's
trial records and Q checksums, also when the bridge drops, corrupts and
inserts bytes on the serial line, and with the sparse Q store on 23x23, a map
whose dense robot does not fit the part; the image's report carries its store
account as a host robot's does. The bridge refuses a missing image or QEMU
and a run it cannot serve with a clear message, a world with other ROM values
than the image's as a host robot does, and QEMU never outlives it.
The runs are keyed (--key-file, issue 18): the bridge hands the image the
key over the serial line and every frame is signed; --insecure runs the
image unsigned. Skips only when qemu-system-arm or the ARM toolchain cannot be installed.
Ports 7954-7968, 7973, 7974."""
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from harness import (KEY_ARGS, TEST_KEY, REPO, ROM_5X5, SIM, FakeSimulator, Listener, apq, batch_run, finish_run, lcm_url,
                     reaped, robot_bin, run_system, udp_port, wait_all, wait_for_hellos)

BRIDGE = REPO / "build/bin/apq_bridge"
IMAGE = REPO / "build/arm/5x5/apq_robot_uart.elf"
# The sparse store's 23x23 image (512 slots): the dense 23x23 robot needs 18.75 MB.
APQ_FRAME_MAX_WIRE = 177  # firmware/apq_frame.h: the longest frame with both delimiters (a signed REPORT)
SPARSE_IMAGE = REPO / "build/arm-sparse/23x23/apq_robot_uart.elf"


KEYED = KEY_ARGS  # harness.py's run key (mode 0600)
INSECURE = ("--insecure",)


def need_qemu():
    for target, what in (("arm-toolchain", "the ARM toolchain (gcc-arm-none-eabi)"),
                         ("qemu-arm-tool", "qemu-system-arm")):
        r = subprocess.run(["make", "-s", target], cwd=REPO, capture_output=True, text=True, timeout=600)
        if r.returncode != 0:
            pytest.skip(f"{what} could not be installed: {r.stderr.strip()[-300:]}")
    if shutil.which("qemu-system-arm") is None:
        pytest.skip("qemu-system-arm could not be installed")


def make(*args):
    r = subprocess.run(["make", "-s", *args], cwd=REPO, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]


@pytest.fixture(scope="module")
def image():
    need_qemu()
    make("qemu-robot", "MAP=5x5")
    return IMAGE


@pytest.fixture(scope="module")
def sparse_image():
    """The sparse 23x23 serial image, and the sparse host robot sim-run runs beside it."""
    need_qemu()
    make("-j2", "qemu-robot", "MAP=23x23", "QSTORE=sparse")
    make("-j2", "robot", "MAP=23x23", "QSTORE=sparse")
    return SPARSE_IMAGE


def bridge_cmd(port, rid, init, seed, extra=(), image_path=IMAGE, run_id=1, idle=20, auth=KEYED):
    return [str(BRIDGE), "--id", str(rid), "--init", init, "--seed", str(seed), "--image", str(image_path),
            "--lcm-url", lcm_url(port), "--idle-timeout", str(idle), "--run-id", str(run_id), *auth, *extra]


def host_cmd(port, rid, init, seed, run_id=1, idle=20, map_name="5x5", auth=KEYED):
    return [str(robot_bin(map_name)), "--id", str(rid), "--init", init, "--seed", str(seed),
            "--lcm-url", lcm_url(port), "--quiet", "--idle-timeout", str(idle), "--run-id", str(run_id), *auth]


def robot_cmd(kind, port, rid, init, seed, bridge_extra, run_id, map_name="5x5", image_path=IMAGE, auth=KEYED):
    if kind == "host":
        return host_cmd(port, rid, init, seed, run_id, map_name=map_name, auth=auth)
    if kind == "qemu":
        return bridge_cmd(port, rid, init, seed, bridge_extra, image_path=image_path, run_id=run_id, auth=auth)
    # a serial device: the bridge as it would serve a board
    cmd = bridge_cmd(port, rid, init, seed, bridge_extra, run_id=run_id, auth=auth)
    i = cmd.index("--image")
    return cmd[:i] + ["--device", kind] + cmd[i + 2:]


def run_mixed(port, kinds, init, seed, trials, bridge_extra=(), timeout=240, run_id=1, map_name="5x5",
              image_path=IMAGE, sim_extra=(), auth=KEYED):
    """harness.run_system with robot i a bridge+QEMU (image_path) when kinds[i] == "qemu",
    or the bridge on the serial device kinds[i] when it is a path; host robots
    are the dense build/maps/<map_name>/apq_robot. The records come from the
    simulator's records log, as there."""
    listener = Listener(port, run_id=run_id)
    tmp = tempfile.mkdtemp(prefix="apq-records-")
    log = Path(tmp) / "records.lcmlog"
    robots = [subprocess.Popen(robot_cmd(k, port, i, init, seed, bridge_extra, run_id, map_name, image_path, auth),
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
              for i, k in enumerate(kinds)]
    # the simulator waits for the first answers (--startup-timeout), QEMU boots in well under that
    sim = subprocess.Popen([str(SIM), "--map", str(REPO / "maps" / f"{map_name}.map"), "--trials", str(trials),
                            "--seed", str(seed),
                            "--lcm-url", lcm_url(port), "--progress", "0", "--run-id", str(run_id),
                            "--records-log", str(log), *auth, *sim_extra],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    res = finish_run(sim, robots, listener, log, timeout, robot_grace=20)
    shutil.rmtree(tmp, ignore_errors=True)
    return res


def trial_key(rec):
    return [(t.trial, t.steps, t.success, t.collisions, t.states_explored, tuple(t.reward_sum_q16), t.seq)
            for t in rec.trials]


def serial_counts(err):
    """(frames the image dropped, frames the bridge dropped) from the bridge's end lines.
    Each receiver may also have discarded, before it first saw a delimiter, the
    tail of a frame sent before it listened (the image's UART is switched on
    while the bridge already sends CONFIG): counted, and never more than one frame."""
    image = re.search(r"image received \d+ frames, dropped (\d+) \([^)]*\), (\d+) bytes before the first delimiter", err)
    bridge = re.search(r"bridge sent \d+ frames .*?received \d+, dropped (\d+) \([^)]*\), (\d+) bytes before", err)
    assert image and bridge, err
    assert int(image.group(2)) < APQ_FRAME_MAX_WIRE and int(bridge.group(2)) < APQ_FRAME_MAX_WIRE, err
    return int(image.group(1)), int(bridge.group(1))


def qemu_running_with(path):
    """PIDs of processes whose command line names path (a per-test copy of the image)."""
    pids = []
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            cmd = open(f"/proc/{pid}/cmdline", "rb").read().split(b"\0")
        except OSError:
            continue
        if str(path).encode() in cmd and cmd and b"qemu" in cmd[0]:
            pids.append(int(pid))
    return pids


def test_qemu_robot_gives_the_host_robots_run(image):
    """Robot 1 is the ARM image under QEMU: the same trials, record for record,
    and the same Q checksums as with two host robots (and as the batch runner)."""
    init, seed, trials = "uninformed", 3, 40
    mixed = run_mixed(7960, ("host", "qemu"), init, seed, trials)
    assert mixed.sim_rc == 0, mixed.sim_err
    assert mixed.robot_rcs == [0, 0], mixed.robot_errs
    host = run_system(7961, init=init, seed=seed, trials=trials)
    assert host.sim_rc == 0, host.sim_err
    assert len(mixed.rec.trials) == trials
    assert trial_key(mixed.rec) == trial_key(host.rec)
    assert mixed.checksums() == host.checksums()
    assert batch_run("5x5", init, seed, trials)[1] == mixed.checksums()
    # the report is the host robot's: same run id, counts and parameters
    q, h = mixed.rec.reports[1], host.rec.reports[1]
    assert (q.run_id, q.init, q.updates, q.steps_answered, q.alpha0_q16, q.epsilon0_q16, q.gamma_q16,
            q.alpha_decay_trials, q.epsilon_decay_trials, q.history_len, q.sample_len, q.seed) == \
           (h.run_id, h.init, h.updates, h.steps_answered, h.alpha0_q16, h.epsilon0_q16, h.gamma_q16,
            h.alpha_decay_trials, h.epsilon_decay_trials, h.history_len, h.sample_len, h.seed)
    # and so is its store account: the dense store, every joint state, the same states learned in
    assert (q.store, q.store_capacity, q.store_used, q.skipped_updates) == \
           (h.store, h.store_capacity, h.store_used, h.skipped_updates) == \
           (apq.robot_report_t.STORE_DENSE, 625, h.store_used, 0)
    assert q.agent_bytes == image_agent_bytes(mixed.robot_errs[1]) > 0
    assert "QEMU netduinoplus2 image" in mixed.robot_errs[1]
    assert serial_counts(mixed.robot_errs[1]) == (0, 0)  # a clean line loses nothing
    # keyed: the image took the key over the line, every frame both ways signed and taken
    image_sig, bridge_sig = sig_counts(mixed.robot_errs[1])
    assert image_sig["state"] == bridge_sig["state"] == "keyed", mixed.robot_errs[1]
    assert image_sig["accepted"] >= q.steps_answered + 1 and bridge_sig["accepted"] >= q.steps_answered + 1
    # (the image may count one signed CONFIG without a key: the one after a KEY
    # cut by its UART's switching on; the next round's KEY and CONFIG are taken)
    assert image_sig["no_key"] <= 1, mixed.robot_errs[1]
    assert not any(image_sig[k] or bridge_sig[k] for k in SIG_DROPS if k != "no_key"), mixed.robot_errs[1]
    assert bridge_sig["no_key"] == 0
    # the ROBOT record states the LCM and serial receivers' counts together
    assert (q.sig_keyed, q.sig_unsigned, q.sig_bad_mac, q.sig_unknown_sender, q.sig_replayed) == (1, 0, 0, 0, 0)
    assert q.sig_accepted - image_sig["accepted"] - bridge_sig["accepted"] >= q.steps_answered  # each step heard on LCM
    assert TEST_KEY.hex() not in mixed.robot_errs[1].lower()  # the key is never printed


SIG_DROPS = ("unsigned", "bad_mac", "unknown_sender", "replayed", "no_key")


def sig_counts(err):
    """The serial link's signature counts, the image's and the bridge's, from the bridge's end lines."""
    pat = (r"serial: {} (keyed|unkeyed), accepted (\d+) signed frames, dropped (\d+) unsigned, (\d+) bad MAC, "
           r"(\d+) unknown sender, (\d+) replayed, (\d+) without a key")
    out = []
    for who in ("image", "bridge"):
        m = re.search(pat.format(who), err)
        assert m, err
        out.append(dict(state=m.group(1), accepted=int(m.group(2)),
                        **{k: int(v) for k, v in zip(SIG_DROPS, m.groups()[2:])}))
    return out


def test_an_insecure_bridge_runs_the_image_unsigned(image):
    """--insecure everywhere: no KEY on the line, the image runs unsigned and
    learns what the batch runner learns; nothing is counted as a drop."""
    init, seed, trials = "informed", 2, 20
    res = run_mixed(7974, ("host", "qemu"), init, seed, trials, auth=INSECURE)
    assert res.sim_rc == 0, res.sim_err
    assert res.robot_rcs == [0, 0], res.robot_errs
    assert batch_run("5x5", init, seed, trials)[1] == res.checksums()
    image_sig, bridge_sig = sig_counts(res.robot_errs[1])
    assert image_sig["state"] == bridge_sig["state"] == "unkeyed"
    assert image_sig["accepted"] == bridge_sig["accepted"] == 0
    assert not any(image_sig[k] or bridge_sig[k] for k in SIG_DROPS), res.robot_errs[1]
    assert res.rec.reports[1].sig_keyed == 0


@pytest.mark.sanitize_skip(reason="the bridge relays query frames as it does steps; every frame type's codec is "
                                  "test_frame.c's")
def test_the_qemu_robot_answers_policy_queries_as_the_batch_runner(image, tmp_path):
    """Policy queries (issue 16) reach the image through the bridge like any
    step: robot 1 under QEMU answers the greedy action in all 600 joint states
    after each evaluation, and the policy log is the batch runner's, the run
    (trials, Q checksums) the one without queries."""
    init, seed, trials, every = "uninformed", 3, 40, "20"
    log, b_log = tmp_path / "lcm.policy", tmp_path / "batch.policy"
    mixed = run_mixed(7973, ("host", "qemu"), init, seed, trials,
                      sim_extra=("--eval-every", every, "--policy-log", str(log)))
    assert mixed.sim_rc == 0, mixed.sim_err
    assert mixed.robot_rcs == [0, 0], mixed.robot_errs
    out = batch_run("5x5", init, seed, trials, extra=("--eval-every", every, "--policy-log", str(b_log)))
    lines = log.read_text().splitlines()
    assert [l.split()[1] for l in lines] == ["20", "40"] and all(" states 600 " in l for l in lines)
    assert log.read_text() == b_log.read_text()
    plain = batch_run("5x5", init, seed, trials, extra=("--eval-every", every))
    assert mixed.checksums() == out[1] == plain[1]
    assert mixed.rec.reports[1].steps_answered == mixed.rec.reports[0].steps_answered == mixed.rec.reports[1].seq
    assert serial_counts(mixed.robot_errs[1]) == (0, 0)


def image_agent_bytes(err):
    """sizeof(apq_agent_t) of the image, from the bridge's start line (the image's ACK)."""
    m = re.search(r"(\d+) bytes of learning state", err)
    assert m, err
    return int(m.group(1))


@pytest.mark.sanitize_skip(reason="the sparse store's ARM image (no sanitizer) behind the bridge paths "
                                  "test_qemu_robot_gives_the_host_robots_run runs")
def test_sparse_qemu_robot_on_23x23_gives_the_host_robots_run(sparse_image):
    """With the sparse store a 23x23 informed robot fits the part: robot 1 is that
    image under QEMU, robot 0 a dense host robot, and the run is the one of two
    dense host robots and of the batch runner, trial for trial and checksum for
    checksum. The image reports its store as a host robot does: sparse, 512
    slots, the states it learned in (the dense robot's count of them)."""
    init, seed, trials = "informed", 2, 200
    mixed = run_mixed(7957, ("host", "qemu"), init, seed, trials, map_name="23x23", image_path=sparse_image)
    assert mixed.sim_rc == 0, mixed.sim_err
    assert mixed.robot_rcs == [0, 0], mixed.robot_errs
    host = run_system(7958, map_file="maps/23x23.map", map_name="23x23", init=init, seed=seed, trials=trials)
    assert host.sim_rc == 0, host.sim_err
    assert len(mixed.rec.trials) == trials
    assert trial_key(mixed.rec) == trial_key(host.rec)
    assert mixed.checksums() == host.checksums() == batch_run("23x23", init, seed, trials)[1]
    q, h = mixed.rec.reports[1], host.rec.reports[1]
    assert (q.updates, q.steps_answered, q.skipped_updates) == (h.updates, h.steps_answered, 0)
    assert (q.store, q.store_capacity) == (apq.robot_report_t.STORE_SPARSE, 512)
    assert (h.store, h.store_capacity) == (apq.robot_report_t.STORE_DENSE, 529 * 529)
    assert 100 < q.store_used == h.store_used <= mixed.finished[0].states_explored
    # the image's learning state: the sparse agent (36,432 bytes: the image fits the part); the dense one, 18.75 MB
    assert q.agent_bytes == image_agent_bytes(mixed.robot_errs[1]) < 40_000 < h.agent_bytes
    # the RUN record carries both accounts
    end = mixed.finished[0]
    # (MAX_ROBOTS entries, the map's num_robots of them used, the rest 0)
    assert end.num_robots == 2 and list(end.store[2:]) == list(end.store_used[2:]) == [0, 0]
    assert list(end.store[:2]) == [apq.robot_report_t.STORE_DENSE, apq.robot_report_t.STORE_SPARSE]
    assert list(end.store_used[:2]) == [mixed.rec.reports[0].store_used, q.store_used]
    assert f"sparse store {q.store_used}/512 states, 0 updates skipped" in mixed.robot_errs[1]
    # The line loses nothing, but a busy image (the REPORT's Q checksum passes all
    # 279,841 joint states) may fill its receive ring with re-sends: the bytes that
    # do not fit are counted as overruns, and the frames they cut are dropped.
    image_dropped, bridge_dropped = serial_counts(mixed.robot_errs[1])
    overruns = int(re.search(r"overrun (\d+)", mixed.robot_errs[1]).group(1))
    assert bridge_dropped == 0 and (image_dropped == 0 or overruns > 0), mixed.robot_errs[1]


@pytest.mark.sanitize_skip(reason="the sparse store's ARM image (no sanitizer) behind the bridge paths "
                                  "test_qemu_robot_gives_the_host_robots_run runs")
def test_sim_run_picks_the_sparse_image_with_the_sparse_store(sparse_image, tmp_path):
    """`make sim-run MAP=23x23 ROBOT1=qemu QSTORE=sparse`, through the host tools:
    robot 0 is the sparse host robot, robot 1 the sparse image, and the summary's
    checksums and store accounts are the (dense) batch runner's."""
    port = udp_port(7959)
    init, seed, trials = "informed", 3, 100
    r = subprocess.run([sys.executable, "-m", "apq_tools", "sim-run", "--map", "23x23", "--init", init,
                        "--trials", str(trials), "--seed", str(seed), "--port", str(port), "--out", str(tmp_path),
                        "--log-steps-max-trials", "0", "--robot1", "qemu", "--store", "sparse", "--timeout", "240"],
                       cwd=REPO, env={**os.environ, "PYTHONPATH": str(REPO / "host_tools")},
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    commands = (tmp_path / "latest" / "commands.txt").read_text()
    assert "build/maps-sparse/23x23/apq_robot --id 0" in commands
    assert f"apq_bridge --image {SPARSE_IMAGE} --id 1" in commands
    run = json.load(open(tmp_path / "latest" / "summary.json"))["runs"][0]
    batch_out = tmp_path / "batch"
    fields, sums = batch_run("23x23", init, seed, trials, extra=("--out", str(batch_out)))
    assert [int(x, 16) for x in run["q_checksums"]] == sums
    assert run["states_explored"] == int(fields[2].split("/")[0])
    dense = json.load(open(batch_out / "summary.json"))["runs"][0]["store"]
    for rid in (0, 1):
        got, want = run["store"][rid], dense[rid]
        assert (got["kind"], got["capacity"], got["skipped_updates"]) == ("sparse", 512, 0)
        assert got["used"] == want["used"] and want["kind"] == "dense"
    assert run["store"][0]["agent_bytes"] == run["store"][1]["agent_bytes"]  # host and ARM: the same struct
    # the policy figures replay the run with the sparse batch runner (policy.py), checksums checked
    assert (tmp_path / "latest" / "fig_policy.png").is_file(), r.stdout[-2000:]


@pytest.mark.sanitize_skip(reason="two bridges, each on the paths test_qemu_robot_gives_the_host_robots_run runs")
def test_sim_run_with_both_robots_under_qemu(image, tmp_path):
    """`make sim-run ROBOT0=qemu ROBOT1=qemu`, through the host tools: two QEMU
    images, and the summary's checksums are the batch runner's."""
    port = udp_port(7962)
    r = subprocess.run([sys.executable, "-m", "apq_tools", "sim-run", "--init", "informed", "--trials", "60",
                        "--seed", "5", "--port", str(port), "--out", str(tmp_path), "--robot0", "qemu",
                        "--robot1", "qemu", "--timeout", "240"],
                       cwd=REPO, env={**os.environ, "PYTHONPATH": str(REPO / "host_tools")},
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    run = json.load(open(tmp_path / "latest" / "summary.json"))["runs"][0]
    fields, sums = batch_run("5x5", "informed", 5, 60)
    assert [int(x, 16) for x in run["q_checksums"]] == sums
    assert run["states_explored"] == int(fields[2].split("/")[0])
    commands = (tmp_path / "latest" / "commands.txt").read_text()
    assert commands.count("apq_bridge --image") == 2


def test_faults_on_the_serial_line_change_nothing(image):
    """Bytes dropped, corrupted and inserted both ways between the bridge and
    QEMU: bad frames are dropped and counted on both ends, the re-sends make
    up for them, and the run ends with the clean run's trials and checksums."""
    init, seed, trials = "uninformed", 6, 25
    faults = ("--wire-drop-rate", "0.0015", "--wire-corrupt-rate", "0.0015", "--wire-noise-rate", "0.0015",
              "--wire-fault-seed", "11", "--serial-resend-ms", "5")
    dirty = run_mixed(7963, ("host", "qemu"), init, seed, trials, bridge_extra=faults)
    assert dirty.sim_rc == 0, dirty.sim_err
    assert dirty.robot_rcs == [0, 0], dirty.robot_errs
    clean_fields, clean_sums = batch_run("5x5", init, seed, trials)
    assert dirty.checksums() == clean_sums
    assert len(dirty.rec.trials) == trials
    assert dirty.rec.trials[-1].states_explored == int(clean_fields[2].split("/")[0])
    image_dropped, bridge_dropped = serial_counts(dirty.robot_errs[1])
    assert image_dropped > 0 and bridge_dropped > 0, dirty.robot_errs[1]
    assert dirty.rec.reports[1].duplicates > 0  # steps whose answer was lost were answered again from the cache


def test_bridge_serves_a_serial_device_as_it_would_a_board(image):
    """--device: the bridge on a tty, here the pty QEMU offers for the image's
    USART (-serial pty), as it would a USB serial adapter wired to a board."""
    qemu = subprocess.Popen(["qemu-system-arm", "-M", "netduinoplus2", "-nodefaults", "-display", "none",
                             "-serial", "pty", "-kernel", str(IMAGE)],
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        line = qemu.stdout.readline()  # "char device redirected to /dev/pts/N (label serial0)"
        m = re.search(r"(/dev/pts/\d+)", line)
        assert m, line
        init, seed, trials = "informed", 4, 50
        res = run_mixed(7968, ("host", m.group(1)), init, seed, trials)
        assert res.sim_rc == 0, res.sim_err
        assert res.robot_rcs == [0, 0], res.robot_errs
        assert "board image on /dev/pts/" in res.robot_errs[1]
        assert res.checksums() == batch_run("5x5", init, seed, trials)[1]
        assert serial_counts(res.robot_errs[1]) == (0, 0)
    finally:
        qemu.kill()
        qemu.wait()


# ---- the image's side of signing, driven directly (Python plays the bridge) ----

def _crc16(data):
    """CRC-16/IBM-3740 (firmware/apq_frame.h)."""
    crc = 0xFFFF
    for b in data:
        crc ^= b << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


def _cobs(data):
    out, block = bytearray(), bytearray()
    for b in data:
        if b == 0:
            out += bytes([len(block) + 1]) + block
            block = bytearray()
        else:
            block.append(b)
            if len(block) == 254:
                out += b"\xff" + block
                block = bytearray()
    return bytes(out + bytes([len(block) + 1]) + block)


def _uncobs(data):
    out, i = bytearray(), 0
    while i < len(data):
        code = data[i]
        out += data[i + 1:i + code]
        i += code
        if code != 0xFF and i < len(data):
            out.append(0)
    return bytes(out)


def _frame(payload):
    crc = _crc16(payload)
    return b"\0" + _cobs(payload + bytes([crc & 0xFF, crc >> 8])) + b"\0"


class _Line:
    """The image's USART on a pty: frames out, good payloads in."""

    def __init__(self, path):
        import termios
        import tty
        self.fd = os.open(path, os.O_RDWR | os.O_NOCTTY)
        tty.setraw(self.fd)
        termios.tcflush(self.fd, termios.TCIOFLUSH)
        self.buf = b""

    def send(self, payload):
        os.write(self.fd, _frame(payload))

    def receive(self, timeout=30, must=True):
        import select
        end = time.monotonic() + timeout
        while True:
            while b"\0" in self.buf:
                enc, self.buf = self.buf.split(b"\0", 1)
                raw = _uncobs(enc) if enc else b""
                if len(raw) >= 3 and _crc16(raw[:-2]) == raw[-2] | raw[-1] << 8:
                    return raw[:-2]
            left = end - time.monotonic()
            if left <= 0:
                assert not must, "no frame from the image"
                return None
            if select.select([self.fd], [], [], left)[0]:
                self.buf += os.read(self.fd, 4096)


def test_the_image_takes_only_frames_signed_with_the_key_it_was_handed(image):
    """The image on a pty, this test as its bridge, with host_tools' Python
    recipe (apq_tools/sign.py), so the C image and the Python signer agree:
    before a KEY a signed CONFIG is not taken; after it unsigned, other-key,
    other-sender frames, a replay and a forged bit are dropped; its answers
    are signed as its robot id above the key's counter base; a second key is
    refused; the REPORT counts every drop. Each drop is proved processed by
    the answer to a later good frame (the line keeps order)."""
    import struct
    from apq_tools import sign
    key, base = os.urandom(32), 1_766_000_000_000_000
    other = bytes(b ^ 0xFF for b in key)
    config = struct.pack("<cBBBBiIiIQ", b"C", 6, 1, 1, 4, 32768, 2000, 6554, 500, 7)

    def step(seq, flags):
        return struct.pack("<cqIBBB4H4B4i", b"S", seq, 1, 0, flags, 0, 16, 18, 0, 0, 4, 4, 4, 4, 0, 0, 0, 0)

    counter = [base]

    def signed(msg, channel, k=key, sender=sign.SENDER_BRIDGE):
        counter[0] += 1
        return sign.sign_short(k, sender, counter[0], channel, msg)

    def opened(channel, data, last):
        return sign.open_short(key, channel, data, last)

    qemu = subprocess.Popen(["qemu-system-arm", "-M", "netduinoplus2", "-nodefaults", "-display", "none",
                             "-serial", "pty", "-kernel", str(IMAGE)],
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        m = re.search(r"(/dev/pts/\d+)", qemu.stdout.readline())
        assert m
        line = _Line(m.group(1))
        # Until the image's UART is on, frames are lost: a CONFIG of another
        # version, re-sent until answered, finds out (refused, unsigned: no key
        # yet; it configures nothing).
        for _ in range(300):
            line.send(struct.pack("<cBBBBiIiIQ", b"C", 4, 1, 1, 4, 32768, 2000, 6554, 500, 7))
            refused = line.receive(timeout=0.1, must=False)
            if refused:
                break
        assert refused and len(refused) == 61 and refused[:2] == b"K\1", refused  # ERR_VERSION, unsigned
        while line.receive(timeout=0.3, must=False):  # the answers to re-sends still on the way
            pass
        line.send(signed(config, "serial:CONFIG"))                     # no key yet: not taken (no_key)
        line.send(struct.pack("<c32sQ", b"Y", key, base))              # the KEY
        line.send(config)                                              # unsigned: dropped
        line.send(signed(config, "serial:CONFIG", k=other))            # another key: bad MAC
        line.send(signed(config, "serial:CONFIG", sender=1))           # the robot's own id: unknown sender
        line.send(signed(config, "serial:STEP"))                       # another message's channel: bad MAC
        line.send(signed(config, "serial:CONFIG"))                     # good
        ack = line.receive()
        while ack == refused:  # a late answer to a re-sent probe
            ack = line.receive()
        o = opened("serial:ACK", ack, base)
        assert (o.verdict, o.sender, len(o.msg), o.msg[:2]) == (sign.OK, 1, 61, b"K\0"), o
        assert o.counter > base
        last = o.counter
        line.send(struct.pack("<c32sQ", b"Y", other, base + 10**9))   # a second key after the CONFIG: refused
        s1 = signed(step(1, 1), "serial:STEP")                         # TRIAL_START
        line.send(s1)
        while True:  # re-sent CONFIGs are not sent here, but skip any late ACK
            a = opened("serial:ACTION", line.receive(), last)
            if a.msg[:1] == b"A":
                break
        assert a.verdict == sign.OK and a.sender == 1 and a.counter > last, a
        seq, action = struct.unpack("<qB", a.msg[1:10])
        assert seq == 1 and action < 4
        line.send(s1)                                                  # the same frame again: a replay
        forged = bytearray(signed(step(2, 1), "serial:STEP"))
        forged[17] ^= 1                                                # robot 0's cell, CRC made right: bad MAC
        line.send(bytes(forged))
        line.send(signed(step(2, 8), "serial:STEP"))                   # SHUTDOWN: the REPORT
        r = opened("serial:REPORT", line.receive(), a.counter)
        assert r.verdict == sign.OK and r.sender == 1 and r.counter > a.counter, r
        rep = r.msg
        assert len(rep) == 147 and struct.unpack("<q", rep[1:9])[0] == 2
        accepted, unsigned, bad_mac, unknown, replayed, no_key = struct.unpack("<6I", rep[122:146])
        assert rep[146] == 1  # keyed
        assert (accepted, unsigned, bad_mac, unknown, replayed, no_key) == (3, 1, 3, 1, 1, 2), rep[122:147]
    finally:
        qemu.kill()
        qemu.wait()


def test_missing_image_or_qemu_is_a_clear_error(image, tmp_path):
    r = subprocess.run(bridge_cmd(7964, 1, "informed", 1, image_path=tmp_path / "nope.elf"),
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2
    assert "nope.elf is missing" in r.stderr and "make qemu-robot" in r.stderr
    r = subprocess.run(bridge_cmd(7964, 1, "informed", 1, extra=("--qemu", str(tmp_path / "no-qemu"))),
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2
    assert "no-qemu not found" in r.stderr and "make qemu-arm-tool" in r.stderr
    r = subprocess.run(bridge_cmd(7964, 1, "informed", 1, extra=("--qemu", "/bin/false")),
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 1
    assert "exited with code 1 before it connected" in r.stderr
    r = subprocess.run([str(BRIDGE), *KEY_ARGS, "--id", "1"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "--image ELF" in r.stderr


def test_image_refuses_parameters_it_cannot_run(image):
    # the image's history is 8 long: a sample of 9 is refused by the image itself
    r = subprocess.run(bridge_cmd(7965, 0, "informed", 1, extra=("--sample", "9")),
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2, r.stderr
    assert "refused the parameters" in r.stderr


def test_image_built_for_another_map_refuses(image):
    bridge = subprocess.Popen(bridge_cmd(7966, 1, "informed", 1), stderr=subprocess.PIPE, text=True)
    robot0 = subprocess.Popen(host_cmd(7966, 0, "informed", 1, idle=5), stderr=subprocess.DEVNULL)
    sim = subprocess.Popen([str(SIM), "--map", str(REPO / "tests/maps/wall5x5.map"), "--trials", "10",
                            "--startup-timeout", "10", "--lcm-url", lcm_url(7966), "--progress", "0", *KEYED],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        err = bridge.communicate(timeout=60)[1]
        assert bridge.returncode == 2, err
        assert "the robot image was built for a 5x5 map" in err
    finally:
        for p in (sim, robot0, bridge):
            if p.poll() is None:
                p.kill()
            p.wait()


def refusal_or_answer(cmd, port, world):
    """One robot process (cmd) facing a simulator that re-sends step 1 of the
    given world: (exit status, stderr, its answers to step 1, its hellos)."""
    fake = FakeSimulator(port, world)
    robot = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        fake.drive(robot, until=lambda f: any(a.seq == 1 for a in f.actions), timeout=40)
        if robot.poll() is None:
            robot.terminate()  # it answered: the world was its ROM's
        _, err = robot.communicate(timeout=20)
    finally:
        if robot.poll() is None:
            robot.kill()
            robot.wait()
    return (robot.returncode, err, [a for a in fake.actions if a.seq == 1],
            [a for a in fake.actions if a.seq == 0])


@pytest.mark.parametrize("world", [(62259, 52429, -2621), (64881, 58982, -2621), (62259, 58982, -3277)],
                         ids=["success", "gamma", "reward_step"])
def test_image_refuses_a_world_its_rom_was_not_built_for_as_a_host_robot_does(image, world):
    """The bridge states the image's ROM values (from its ACK) in its hellos and
    refuses a step of another world before the image learns from it: exit 2,
    with the text a host robot gives for the same world."""
    why = {}
    # FakeSimulator's steps are unsigned: --insecure robots (the image then runs unsigned)
    for kind, cmd in (("host", host_cmd(7954, 0, "informed", 1, auth=INSECURE)),
                      ("qemu", bridge_cmd(7954, 0, "informed", 1, auth=INSECURE))):
        rc, err, answers, hellos = refusal_or_answer(cmd, 7954, world)
        assert rc == 2, (kind, err)
        assert not answers, (kind, err)  # nothing answered, nothing learned
        assert hellos and all((h.rom_gamma_q16, h.rom_success_q16, h.rom_reward_step_q16) == ROM_5X5
                              for h in hellos), (kind, hellos)
        m = re.search(r"refusing the simulator's world: (.*)", err)
        assert m, (kind, err)
        why[kind] = m.group(1)
    assert why["qemu"] == why["host"]


def test_image_answers_the_world_its_rom_was_built_for_and_states_it(image):
    rc, err, answers, _ = refusal_or_answer(bridge_cmd(7955, 0, "informed", 1, auth=INSECURE), 7955, ROM_5X5)
    assert answers, err
    assert (answers[0].rom_gamma_q16, answers[0].rom_success_q16, answers[0].rom_reward_step_q16) == ROM_5X5
    assert rc == 0, err


def test_simulator_and_qemu_robots_refuse_each_other_when_the_rom_was_built_for_another_world(image):
    """apq_sim told success 0.8, both robots images built for 0.9: the simulator
    learns the images' values from the bridges' hellos (no host robot states
    them) and ends the run (exit 2); each bridge refuses its world (exit 2)."""
    port = 7956
    robots = [subprocess.Popen(bridge_cmd(port, rid, "informed", 1), stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True) for rid in (0, 1)]
    try:
        wait_for_hellos(port, robots)  # both listen: each hears the world it refuses
    except BaseException:
        for p in robots:
            p.kill()
            p.wait()
        raise
    sim = subprocess.Popen([str(SIM), "--map", str(REPO / "maps/5x5.map"), "--trials", "10", "--success", "0.8",
                            "--lcm-url", lcm_url(port), "--progress", "0", *KEYED],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    with reaped(sim, robots):
        sim_err, robot_errs = wait_all(sim, robots, 60, 40)
    assert sim.returncode == 2, sim_err
    assert "success 0.9 (Q16 58982)" in sim_err and "success 0.8 (Q16 52429)" in sim_err, sim_err
    assert [p.returncode for p in robots] == [2, 2], robot_errs
    assert all("refusing the simulator's world" in e and "success 0.8 (Q16 52429)" in e for e in robot_errs), robot_errs


def test_qemu_never_outlives_the_bridge(image, tmp_path):
    """The run's end, a SIGTERM and even a SIGKILL of the bridge all end QEMU."""
    copy = tmp_path / "robot.elf"  # a path only this test's QEMU names
    shutil.copy(IMAGE, copy)

    def wait_gone(seconds=10):
        end = time.monotonic() + seconds
        while qemu_running_with(copy) and time.monotonic() < end:
            time.sleep(0.05)
        return not qemu_running_with(copy)

    for sig in (signal.SIGTERM, signal.SIGKILL):
        b = subprocess.Popen(bridge_cmd(7967, 1, "informed", 1, image_path=copy), stderr=subprocess.PIPE, text=True)
        line = b.stderr.readline()  # the start line: QEMU is up and the image configured
        assert "listening on" in line, line
        assert qemu_running_with(copy)
        b.send_signal(sig)
        b.wait(timeout=10)
        assert wait_gone(), f"QEMU still running after {sig.name} of the bridge"
    # the normal end: idle timeout (exit 3), QEMU ended with it
    r = subprocess.run(bridge_cmd(7967, 1, "informed", 1, image_path=copy, idle=0.5),
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 3 and "no step from the simulator" in r.stderr
    assert wait_gone(2)
