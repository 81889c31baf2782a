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
