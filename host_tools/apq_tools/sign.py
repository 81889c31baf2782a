"""Signed messages, the recipe of firmware/apq_sig.h in Python (hashlib's
BLAKE2s): a message's bytes followed by a 24-byte trailer

    "APQs" | sender (1) | version 1 (1) | 0 0 | counter (8, big-endian) | tag (8)

where tag = BLAKE2s-64 keyed with the run's 32-byte key over
"APQ-SIG1" | len(channel) (1) | channel | len(msg) (4, big-endian) | msg |
the trailer's first 16 bytes. tests/python/test_facts.py checks that this
and the C code agree on random inputs."""
from __future__ import annotations

import hashlib
import hmac
import struct
from dataclasses import dataclass, field

KEY_BYTES = 32
TAG_BYTES = 8
TRAILER_BYTES = 24
VERSION = 1
MAGIC = b"APQs"
DOMAIN = b"APQ-SIG1"
MAX_SENDERS = 16
SENDER_SIM = 8
SENDER_BRIDGE = 9
SENDER_TOOL = 10

OK, UNSIGNED, BAD_MAC, UNKNOWN_SENDER, REPLAYED = "ok", "unsigned", "bad-mac", "unknown-sender", "replayed"


def tag(key: bytes, channel: str, msg: bytes, head: bytes) -> bytes:
    """The tag of `msg` on `channel` under the trailer's first 16 bytes."""
    ch = channel.encode()[:255]
    h = hashlib.blake2s(digest_size=TAG_BYTES, key=key)
    h.update(DOMAIN + bytes([len(ch)]) + ch + struct.pack(">I", len(msg)) + msg + head)
    return h.digest()


def trailer(key: bytes, sender: int, counter: int, channel: str, msg: bytes) -> bytes:
    head = MAGIC + bytes([sender, VERSION, 0, 0]) + struct.pack(">Q", counter)
    return head + tag(key, channel, msg, head)


def sign(key: bytes, sender: int, counter: int, channel: str, msg: bytes) -> bytes:
    """`msg` with its trailer appended."""
    return msg + trailer(key, sender, counter, channel, msg)


@dataclass
class Opened:
    verdict: str
    msg: bytes          # the message without its trailer (all of data when unsigned)
    sender: int = -1
    counter: int = -1


def open_signed(key: bytes, channel: str, data: bytes) -> Opened:
    """The verdict on `data` by format and tag alone (no counters)."""
    if len(data) < TRAILER_BYTES:
        return Opened(UNSIGNED, data)
    msg, t = data[:-TRAILER_BYTES], data[-TRAILER_BYTES:]
    if t[:4] != MAGIC or t[5] != VERSION:
        return Opened(UNSIGNED, data)
    sender, counter = t[4], struct.unpack(">Q", t[8:16])[0]
    ok = hmac.compare_digest(tag(key, channel, msg, t[:16]), t[16:])
    return Opened(OK if ok else BAD_MAC, msg, sender, counter)


# ---- the short trailer of the serial line (apq_sig.h, APQ_SIG_SHORT_BYTES; wire version 6) ------------
# sender (1) | the counter's low 32 bits (4, big-endian) | the full trailer's tag (8): 13 bytes.

SHORT_BYTES = 13


def sign_short(key: bytes, sender: int, counter: int, channel: str, msg: bytes) -> bytes:
    """`msg` with its short trailer: the tag is the full trailer's, over the whole counter."""
    head = MAGIC + bytes([sender, VERSION, 0, 0]) + struct.pack(">Q", counter)
    return msg + bytes([sender]) + struct.pack(">I", counter & 0xFFFFFFFF) + tag(key, channel, msg, head)


def open_short(key: bytes, channel: str, data: bytes, last: int) -> Opened:
    """The verdict on a short-signed `data` by tag alone, its counter read relative to `last` (the last
    counter accepted from its sender, or the link's base): (last's upper half | the low bits), else its
    neighbour 2^32 away on the other side of `last`, whichever the tag matches (apq_sig.h)."""
    if len(data) < SHORT_BYTES:
        return Opened(UNSIGNED, data)
    msg, t = data[:-SHORT_BYTES], data[-SHORT_BYTES:]
    sender, low = t[0], struct.unpack(">I", t[1:5])[0]
    c = (last & ~0xFFFFFFFF) | low
    for cand in (c, c + (1 << 32) if c <= last else c - (1 << 32)):
        if cand < 0:
            continue
        head = MAGIC + bytes([sender, VERSION, 0, 0]) + struct.pack(">Q", cand)
        if hmac.compare_digest(tag(key, channel, msg, head), t[5:]):
            return Opened(OK, msg, sender, cand)
    return Opened(BAD_MAC, msg, sender, -1)


@dataclass
class Receiver:
    """A receiver's state: the last counter accepted per sender, and counts."""
    last: dict[int, int] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=lambda: {OK: 0, UNSIGNED: 0, BAD_MAC: 0,
                                                            UNKNOWN_SENDER: 0, REPLAYED: 0})

    def accept(self, key: bytes, channel: str, data: bytes, allowed: set[int] | None = None) -> Opened:
        o = open_signed(key, channel, data)
        if o.verdict == OK and (o.sender >= MAX_SENDERS or (allowed is not None and o.sender not in allowed)):
            o.verdict = UNKNOWN_SENDER
        if o.verdict == OK and o.sender in self.last and o.counter <= self.last[o.sender]:
            o.verdict = REPLAYED
        if o.verdict == OK:
            self.last[o.sender] = o.counter
        self.counts[o.verdict] += 1
        return o


# ---- the run's key file ------------------------------------------------------
# The C processes' --key-file rules (proc_util.c): 32 raw bytes, or 64 hex
# digits and an optional newline; no group or other permission bits, since
# whoever reads the key can forge every message of the run.

KEY_FILE_NAME = "run.key"     # sim-run writes each run's key here, in the run folder
KEY_ENV = "APQ_KEY_FILE"      # a third-party robot command (sim-run's cmd: robots) finds the key's path here


class KeyFileError(ValueError):
    """A key file that cannot be used (missing, readable by others, wrong length): exit 2."""


def read_key(path, check_mode: bool = True) -> bytes:
    """The 32-byte key in `path`; KeyFileError when it cannot be used."""
    import os
    import stat

    try:
        with open(path, "rb") as f:
            st = os.fstat(f.fileno())
            data = f.read(200)
    except OSError as e:
        raise KeyFileError(f"cannot read key file {path}: {e.strerror or e}") from None
    if not stat.S_ISREG(st.st_mode):
        raise KeyFileError(f"key file {path} is not a regular file")
    if check_mode and st.st_mode & 0o077:
        raise KeyFileError(f"key file {path} has mode {stat.S_IMODE(st.st_mode):04o}: group and others may read "
                           f"it; `chmod 600 {path}`")
    if len(data) == KEY_BYTES:
        return data
    text = data[:-1] if data.endswith(b"\n") else data
    if len(text) == 2 * KEY_BYTES:
        try:
            return bytes.fromhex(text.decode("ascii"))
        except (UnicodeDecodeError, ValueError):
            pass
    raise KeyFileError(f"key file {path}: expected {KEY_BYTES} raw bytes or {2 * KEY_BYTES} hex digits "
                       f"(and an optional newline), got {len(data)} bytes")


def write_new_key(path) -> bytes:
    """A new random key written to `path`, which must not exist; mode 0600 from
    the start (os.open's mode, not a chmod after), so no one else ever can read it."""
    import os
    import secrets

    key = secrets.token_bytes(KEY_BYTES)
    fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o600)
    try:
        os.write(fd, key)
        os.fsync(fd)
    finally:
        os.close(fd)
    return key


# ---- lcmtypes/README.md's worked example -------------------------------------
# `python -m apq_tools.sign` prints it; tests/python/test_docs.py checks the
# README's copy and runs the README's hashlib-only snippet on it.

EXAMPLE_BEGIN = "<!-- BEGIN signing example: generated by `python -m apq_tools.sign`; do not edit -->"
EXAMPLE_END = "<!-- END signing example -->"
EXAMPLE_KEY = bytes(range(KEY_BYTES))  # 00 01 02 ... 1f: a sample key, never a run's
EXAMPLE_COUNTER = 1_766_361_600_000_001  # the simulator's first counter: its clock in microseconds, + 1


def example_step(types, map_hash: int):
    """The first step of a 5x5 run with run id 42: trial 0 starts, robots at their start cells."""
    m = types.step_t()
    m.run_id, m.seq, m.map_hash, m.trial, m.mode = 42, 1, map_hash - (1 << 32) if map_hash >= 1 << 31 else map_hash, \
        0, types.step_t.MODE_LEARN
    m.flags, m.num_robots, m.pos = types.step_t.FLAG_TRIAL_START, 2, [16, 18, 0, 0]
    m.last_action, m.reward_q16 = [0] * 4, [0] * 4
    m.gamma_q16, m.success_q16, m.reward_step_q16 = 62259, 58982, -2621
    return m


def _hex_lines(data: bytes, indent: str = "    ") -> list[str]:
    return [indent + " ".join(data[i:i + 4].hex() for i in range(j, min(j + 32, len(data)), 4))
            for j in range(0, len(data), 32)]


def worked_example(types, map_hash: int) -> str:
    """The README's example, as text between its markers."""
    channel = "APQ_STEP"
    msg = example_step(types, map_hash).encode()
    t = trailer(EXAMPLE_KEY, SENDER_SIM, EXAMPLE_COUNTER, channel, msg)
    mac_input = DOMAIN + bytes([len(channel)]) + channel.encode() + struct.pack(">I", len(msg)) + msg + t[:16]
    lines = [
        "```text",
        f"key (the sample key 00 01 .. 1f, {KEY_BYTES} bytes):",
        *_hex_lines(EXAMPLE_KEY),
        f"channel: {channel}; sender 8 (the simulator); counter {EXAMPLE_COUNTER}",
        f"M: step_t, {len(msg)} bytes (its 8-byte fingerprint first): run_id 42, seq 1, map_hash {map_hash:#010x}",
        "   (maps/5x5.map), trial 0, MODE_LEARN, FLAG_TRIAL_START, num_robots 2, pos [16, 18, 0, 0],",
        "   gamma_q16 62259, success_q16 58982, reward_step_q16 -2621, the rest 0:",
        *_hex_lines(msg),
        "trailer bytes 0..15 (magic, sender, version, 0 0, counter):",
        *_hex_lines(t[:16]),
        f"BLAKE2s-64 input, {len(mac_input)} bytes: \"APQ-SIG1\" | {len(channel):02x} | \"{channel}\" | "
        f"{struct.pack('>I', len(msg)).hex()} | M | trailer bytes 0..15:",
        *_hex_lines(mac_input),
        "tag (trailer bytes 16..23):",
        *_hex_lines(t[16:]),
        f"the datagram sent: M followed by the {TRAILER_BYTES}-byte trailer, {len(msg) + TRAILER_BYTES} bytes; trailer:",
        *_hex_lines(t),
        "```",
    ]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    from .repo import DEFAULT_REPO, fnv1a32, import_types

    print(worked_example(import_types(DEFAULT_REPO), fnv1a32((DEFAULT_REPO / "maps" / "5x5.map").read_bytes())),
          end="")
