"""`make spy`'s jar of our LCM types: built by the Makefile (lcm-gen -j,
javac), it holds a class for every type in lcmtypes/, and lcm-spy's own type
database, given the jar the way `make spy` gives it (CLASSPATH), finds each
type by its fingerprint and decodes messages the Python side encoded (the
same bytes as the C side: one lcm-gen wire format, checked for the C side by
tests/unit/test_msgs.c), unsigned and with a keyed run's signature trailer,
which the decoders do not read. lcm-spy itself is a window and is not started here."""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import lcm
import pytest

from harness import REPO, apq
from apq_tools import sign

pytestmark = pytest.mark.sanitize_skip(reason="Java (lcm-spy and the jar of our types): no C of ours")

JAR = REPO / "build" / "java" / "apq_types.jar"
LCM_JAVA = Path(lcm.__file__).resolve().parents[1] / "share" / "java"  # the wheel's lcm.jar and lcm-spy's jars
DECODER = REPO / "tests" / "integration" / "java" / "SpyDecode.java"


def lcm_types() -> list[str]:
    """(package.)struct names declared in lcmtypes/*.lcm."""
    names = []
    for path in sorted((REPO / "lcmtypes").glob("*.lcm")):
        text = path.read_text()
        package = re.search(r"^\s*package\s+(\w+)\s*;", text, re.M)
        for struct in re.findall(r"^\s*struct\s+(\w+)", text, re.M):
            names.append(f"{package.group(1)}.{struct}" if package else struct)
    return names


@pytest.fixture(scope="module")
def jar():
    if not (shutil.which("javac") or os.geteuid() == 0):
        pytest.skip("no javac and not root: `make java-types` cannot install a JDK here")
    r = subprocess.run(["make", "-s", "java-types"], cwd=REPO, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert JAR.is_file()
    return JAR


def test_jar_holds_a_class_for_every_lcm_type(jar):
    types = lcm_types()
    assert len(types) >= 7 and "apq.sample_t" in types
    classes = {n[:-len(".class")].replace("/", ".") for n in zipfile.ZipFile(jar).namelist() if n.endswith(".class")}
    assert set(types) <= classes, f"missing from the jar: {sorted(set(types) - classes)}"


def _value(kind: str, i: int):
    """A distinctive value of an lcm type, different for every field index i."""
    if kind in ("int8_t", "byte"):
        return -100 + i
    if kind == "int16_t":
        return -30000 + 7 * i
    if kind == "int32_t":
        return -2_000_000_000 + 1_000_003 * i
    if kind == "int64_t":
        return -(1 << 62) + 1_000_000_007 * i
    if kind == "double":
        return 0.5 + 0.25 * i  # exact in binary: Java and Python print it alike
    if kind == "float":
        return 1.5 + i
    if kind == "boolean":
        return i % 2 == 0
    if kind == "string":
        return f"field {i} text"
    raise AssertionError(f"no test value for {kind}")


def filled(cls):
    """An instance of a generated Python type with every field set."""
    m = cls()
    for i, (name, kind, dims) in enumerate(zip(cls.__slots__, cls.__typenames__, cls.__dimensions__)):
        if dims:
            setattr(m, name, [_value(kind, i + k) for k in range(dims[0])])
        else:
            setattr(m, name, _value(kind, i))
    return m


def java_text(v) -> str:
    if isinstance(v, list):
        return "[" + ", ".join(java_text(x) for x in v) + "]"
    if isinstance(v, bool):
        return "true" if v else "false"
    return str(v)


def test_lcm_spy_finds_and_decodes_every_type(jar, tmp_path):
    classpath = os.pathsep.join([*map(str, sorted(LCM_JAVA.glob("*.jar"))), str(tmp_path)])
    subprocess.run(["javac", "-nowarn", "-cp", classpath, "-d", str(tmp_path), str(DECODER)], check=True,
                   capture_output=True, text=True, timeout=300)
    types = lcm_types()
    expected, files = {}, []
    for name in types:
        cls = getattr(apq, name.split(".")[-1])
        m = filled(cls)
        # As sent, unsigned and signed (a keyed run's 24-byte trailer, which the decoder does not read).
        for suffix, data in (("", m.encode()), (".signed", sign.sign(bytes(range(32)), 8, 1, "APQ_X", m.encode()))):
            path = tmp_path / f"{name}{suffix}.bin"
            path.write_bytes(data)
            files.append(str(path))
            expected[str(path)] = (name, {slot: java_text(getattr(m, slot)) for slot in cls.__slots__})
    bad = tmp_path / "bad.bin"
    bad.write_bytes(b"\x00" * 8 + apq.step_t().encode()[8:])  # a fingerprint no type has
    files.append(str(bad))
    # As `make spy` runs lcm-spy: our jar on CLASSPATH, lcm-spy's jars on -cp.
    env = dict(os.environ, CLASSPATH=str(jar))
    r = subprocess.run(["java", "-Djava.awt.headless=true", "-cp", classpath, "SpyDecode", *files],
                       capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert f"Found {len(types)} LCM types" in lines  # lcm-spy's own message
    found = {ln.split(" ", 1)[1] for ln in lines if ln.startswith("type ")}
    assert found == set(types)
    decoded = {ln.split("\t")[0]: ln.split("\t")[1:] for ln in lines if "\t" in ln}
    for path, (name, fields) in expected.items():
        cols = decoded[path]
        assert cols[0] == name, cols
        assert dict(c.split("=", 1) for c in cols[1:]) == fields, name
    assert decoded[str(bad)][0] == "ERROR" and "no type with fingerprint" in decoded[str(bad)][1]
