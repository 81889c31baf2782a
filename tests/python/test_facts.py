"""The facts the C and Python sides must share, each with one home per
language: the double -> Q16.16 conversion and its shortest decimal
(firmware/q16_double.h and apq_tools.params) and FNV-1a 32
(firmware/fnv1a.h and apq_tools.repo). Python against the published test
vectors and against the C ones, through build/tests/facts_probe; and the
ROM values the host tools ask the build for (apq_batch --rom-values)."""
from __future__ import annotations

import random
import struct
import subprocess

import pytest

from apq_tools.params import Q16_MAX, Q16_MIN, q16, q16_text
from apq_tools.repo import ROM_VALUES_KEYS, ToolError, batch_binary, fnv1a32, fnv1a64, rom_values
from conftest import REPO

PROBE = REPO / "build" / "tests" / "facts_probe"

# The published FNV-1a 32-bit test vectors (Fowler, Noll, Vo).
FNV1A32_VECTORS = {b"": 0x811C9DC5, b"a": 0xE40C292C, b"b": 0xE70C2DE5, b"c": 0xE60C2C52,
                   b"foo": 0xA9F37ED7, b"foobar": 0xBF9CF968}


def probe(requests: list[str]) -> list[str]:
    if not PROBE.exists():
        pytest.fail(f"{PROBE} is missing: run `make build/tests/facts_probe` (make test-python does)")
    out = subprocess.run([str(PROBE)], input="".join(r + "\n" for r in requests), capture_output=True, text=True,
                         timeout=60, check=True)
    answers = out.stdout.splitlines()
    assert len(answers) == len(requests)
    return answers


def edge_values() -> list[float]:
    lsb = 1 / 65536
    below_half = struct.unpack("<d", struct.pack("<Q", struct.unpack("<Q", struct.pack("<d", 0.5))[0] - 1))[0]
    vals = [0.0, -0.0, 1.0, -1.0, 0.1, -0.1, 0.04, -0.04, 0.95, 0.9, -0.15, 1e-6, 1 / 65536,
            below_half * lsb, -below_half * lsb, 32767.99998, 32768.0, -32768.0, -32768.5,
            2147483646.5 * lsb, 2147483646.49 * lsb, -2147483647.5 * lsb, -2147483647.49 * lsb,
            1e9, -1e9, 1e300, -1e300, float("inf"), float("-inf"), 5e-324, -5e-324]
    for k in list(range(-20, 21)) + [1000, -1000, 123456789, -123456789, 2**31 - 2, -(2**31 - 1)]:
        vals += [(k + 0.5) * lsb, (k - 0.5) * lsb, (k + 0.25) * lsb, (k + 0.75) * lsb]  # ties and near-ties
    return vals


def random_values(n: int) -> list[float]:
    rng = random.Random(15)
    vals = [rng.uniform(-1.0, 1.0) for _ in range(n)]
    vals += [rng.uniform(-40000.0, 40000.0) for _ in range(n)]
    vals += [(rng.randrange(-2**31, 2**31) + 0.5) / 65536 for _ in range(n)]  # exact ties
    # any bit pattern at all (NaNs included)
    vals += [struct.unpack("<d", rng.getrandbits(64).to_bytes(8, "little"))[0] for _ in range(n)]
    return vals


def test_q16_edge_cases():
    assert q16(0.5 / 65536) == 1 and q16(-0.5 / 65536) == -1      # ties away from zero
    assert q16(2.5 / 65536) == 3 and q16(-2.5 / 65536) == -3      # not to even
    assert q16(-1.25 / 65536) == -1 and q16(1.75 / 65536) == 2    # nearest
    assert q16(0.49999999999999994 / 65536) == 0                  # int(s + 0.5) would give 1
    assert q16(-0.04) == -2621 and q16(0.95) == 62259 and q16(0.1) == 6554
    assert q16(1e9) == Q16_MAX and q16(-1e9) == Q16_MIN and q16(32768.0) == Q16_MAX and q16(-32768.0) == Q16_MIN
    assert q16(float("inf")) == Q16_MAX and q16(float("-inf")) == Q16_MIN and q16(float("nan")) == 0


def test_q16_is_the_c_one():
    vals = edge_values() + random_values(2500)
    got = probe([f"q16 {v.hex()}" if v == v else "q16 nan" for v in vals])
    bad = [(v, int(c), q16(v)) for v, c in zip(vals, got) if int(c) != q16(v)]
    assert not bad, bad[:10]


def test_q16_text_is_the_c_one():
    rng = random.Random(16)
    qs = list(range(-300, 301)) + [-2621, 62259, 58982, 65536, Q16_MAX, Q16_MIN, Q16_MAX - 1, Q16_MIN + 1]
    qs += [rng.randrange(-2**31, 2**31) for _ in range(3000)] + [rng.randrange(-200000, 200000) for _ in range(3000)]
    got = probe([f"text {q}" for q in qs])
    bad = [(q, c, q16_text(q)) for q, c in zip(qs, got) if c != q16_text(q)]
    assert not bad, bad[:10]
    assert all(q16(float(q16_text(q))) == q for q in qs)


def test_fnv1a32_vectors():
    for data, h in FNV1A32_VECTORS.items():
        assert fnv1a32(data) == h, data


def test_fnv1a32_is_the_c_one():
    rng = random.Random(17)
    blobs = list(FNV1A32_VECTORS) + [bytes([b]) for b in range(256)]
    blobs += [rng.randbytes(rng.randrange(1, 300)) for _ in range(300)]
    blobs += [p.read_bytes() for p in sorted((REPO / "maps").glob("*.map"))]
    got = probe([f"fnv {b.hex() or '-'}" for b in blobs])
    assert [int(c, 16) for c in got] == [fnv1a32(b) for b in blobs]


# Published FNV-1a 64 values (the FNV reference test suite).
FNV1A64_VECTORS = {b"": 0xCBF29CE484222325, b"a": 0xAF63DC4C8601EC8C, b"foobar": 0x85944171F73967E8}


def test_fnv1a64_vectors_and_the_c_one():
    for data, h in FNV1A64_VECTORS.items():
        assert fnv1a64(data) == h, data
    rng = random.Random(64)
    blobs = list(FNV1A64_VECTORS) + [rng.randbytes(rng.randrange(1, 300)) for _ in range(200)]
    got = probe([f"fnv64 {b.hex() or '-'}" for b in blobs])
    assert [int(c, 16) for c in got] == [fnv1a64(b) for b in blobs]


def test_rom_values_of_the_build():
    """What the 5x5 robots were built for, from their batch runner: the map's
    hash as Python computes it, the table's ROM defaults in Q16.16."""
    from apq_tools.params import load_params
    batch = batch_binary(REPO, "5x5")
    if not batch.exists():
        pytest.fail(f"{batch} is missing: run `make build` first (make test-python does)")
    built = rom_values(batch, "run `make build`")
    assert built.map == "5x5"
    assert built.map_hash == fnv1a32((REPO / "maps" / "5x5.map").read_bytes())
    params = load_params()
    for p in params.entries:
        if p.rom:
            assert built.q16_of(p.summary_key) == q16(p.default), p.id
    assert set(built.values) == set(ROM_VALUES_KEYS[2:])


def test_rom_values_errors_are_clear(tmp_path):
    fake = tmp_path / "apq_batch"
    fake.write_text("#!/bin/sh\necho 'apq_batch: broken' >&2\nexit 3\n")
    fake.chmod(0o755)
    with pytest.raises(ToolError, match=r"--rom-values exited with code 3 \(apq_batch: broken\); run `make x`"):
        rom_values(fake, "run `make x`")
    fake.write_text("#!/bin/sh\necho 'map=5x5 gamma_q16=1'\n")
    with pytest.raises(ToolError, match=r"printed 'map=5x5 gamma_q16=1', not the line map=\.\.\. map_hash=\.\.\."):
        rom_values(fake, "run `make x`")
    fake.write_text("#!/bin/sh\necho 'map=5x5 map_hash=0xzz gamma_q16=1 success_q16=2 reward_step_q16=3'\n")
    with pytest.raises(ToolError, match="not the line"):
        rom_values(fake, "run `make x`")
    with pytest.raises(ToolError, match="cannot ask"):
        rom_values(tmp_path / "missing", "run `make x`")


def test_blake2s_agrees_with_hashlib_on_random_inputs():
    """firmware/apq_blake2s.c against hashlib.blake2s: random digest and key
    lengths (0 = unkeyed) and messages of 0..300 bytes (block edges included)."""
    import hashlib
    rng = random.Random(18)
    cases = []
    for n in list(range(0, 130)) + [rng.randrange(130, 300) for _ in range(60)]:
        out_len, key_len = rng.randrange(1, 33), rng.choice([0, 1, 16, 31, 32, rng.randrange(0, 33)])
        cases.append((out_len, rng.randbytes(key_len), rng.randbytes(n)))
    answers = probe([f"b2s {o} {k.hex() or '-'} {m.hex() or '-'}" for o, k, m in cases])
    for (o, k, m), got in zip(cases, answers):
        assert got == hashlib.blake2s(m, key=k, digest_size=o).hexdigest(), (o, k.hex(), m.hex())
    assert probe(["b2s 33 - -", "b2s 0 - -"]) == ["refused", "refused"]


def test_short_trailer_agrees_with_the_c_recipe():
    """The serial line's short trailer (wire version 6): apq_tools.sign's is apq_sig_sign_short's, byte for
    byte; it opens relative to a last counter below it, across a 2^32 boundary too, and a replay opens to
    its own counter (for the receiver to call a replay); a flipped bit is a bad MAC."""
    from apq_tools import sign
    rng = random.Random(20)
    cases = [(rng.randbytes(32), rng.randrange(16), rng.randrange(1, 1 << 63),
              rng.choice(["serial:STEP", "serial:ACTION", "serial:REPORT"]), rng.randbytes(rng.randrange(0, 150)))
             for _ in range(60)]
    cases.append((bytes(32), 9, (5 << 32) + 3, "serial:STEP", b"S"))  # just past a boundary
    answers = probe([f"sigshort {k.hex()} {s} {c} {ch} {m.hex() or '-'}" for k, s, c, ch, m in cases])
    for (k, s, c, ch, m), got in zip(cases, answers):
        t = sign.sign_short(k, s, c, ch, m)[len(m):]
        assert got == t.hex() and len(t) == sign.SHORT_BYTES
        assert t[5:] == sign.trailer(k, s, c, ch, m)[16:]  # the full trailer's tag
        for last in (c - 1, c - rng.randrange(1, 1 << 31), c + rng.randrange(0, 1 << 31)):
            o = sign.open_short(k, ch, m + t, max(last, 0))
            assert (o.verdict, o.msg, o.sender, o.counter) == (sign.OK, m, s, c), (c, last)
        data = bytearray(m + t)  # any one bit flipped (message, sender, counter or tag): a bad MAC
        data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
        assert sign.open_short(k, ch, bytes(data), c - 1).verdict == sign.BAD_MAC


def test_signing_trailer_agrees_with_the_c_recipe():
    """apq_tools.sign's trailer is apq_sig_trailer's, byte for byte, and opens;
    one flipped bit anywhere in message or trailer tag is a bad MAC."""
    from apq_tools import sign
    rng = random.Random(19)
    cases = [(rng.randbytes(32), rng.randrange(16), rng.getrandbits(64),
              rng.choice(["APQ_STEP", "APQ_ACTION", "run7_ROBOT", "X" * 63]), rng.randbytes(rng.randrange(0, 200)))
             for _ in range(80)]
    answers = probe([f"sig {k.hex()} {s} {c} {ch} {m.hex() or '-'}" for k, s, c, ch, m in cases])
    for (k, s, c, ch, m), got in zip(cases, answers):
        t = sign.trailer(k, s, c, ch, m)
        assert got == t.hex()
        o = sign.open_signed(k, ch, m + t)
        assert (o.verdict, o.msg, o.sender, o.counter) == (sign.OK, m, s, c)
        bit = rng.randrange(8 * (len(m) + 8)) if m else rng.randrange(64)
        data = bytearray(m + t)
        pos = bit // 8 if bit // 8 < len(m) else len(m) + 16 + (bit // 8 - len(m)) % 8
        data[pos] ^= 1 << (bit % 8)
        assert sign.open_signed(k, ch, bytes(data)).verdict == sign.BAD_MAC
    r = sign.Receiver()
    k = bytes(32)
    a, b = sign.sign(k, 8, 5, "C", b"m"), sign.sign(k, 8, 6, "C", b"m")
    assert [r.accept(k, "C", d, {8}).verdict for d in (a, b, a, b"m", sign.sign(k, 1, 9, "C", b"m"))] == \
        [sign.OK, sign.OK, sign.REPLAYED, sign.UNSIGNED, sign.UNKNOWN_SENDER]
