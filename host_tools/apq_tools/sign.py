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
