"""The sparse Q store as Cortex-M4 firmware (QSTORE=sparse, firmware/README.md).

`make firmware-arm QSTORE=sparse` links the 23x23, 31x31 and 63x63 robot
images for the STM32F407VG; the 23x23 robot fits 64 KiB of RAM with 32-bit Q and 32 KiB
with 16-bit Q, stack reserve included; `make size QSTORE=sparse` reports it;
and the 23x23 sparse build computes on the Cortex-M4 under QEMU exactly what
it computes on the host (tests/vectors/sparse-q<B>/, whose uninformed robots
fill their table and skip updates). Skips only when the ARM toolchain cannot
be installed."""
import re
import shutil
import subprocess

import pytest

from harness import REPO
from test_firmware_arm import BANNED, make, nm

pytestmark = pytest.mark.sanitize_skip(reason="the sparse store's Cortex-M4 build and images under QEMU: "
                                                   "no sanitizer in either")

QEMU_CMD = ["qemu-system-arm", "-M", "netduinoplus2", "-display", "none", "-monitor", "none", "-serial", "none",
            "-chardev", "stdio,id=semi", "-semihosting-config", "enable=on,target=native,chardev=semi", "-kernel"]


@pytest.fixture(scope="module")
def arm():
    r = make("arm-toolchain", check=False)
    if r.returncode != 0 or shutil.which("arm-none-eabi-gcc") is None:
        pytest.skip(f"ARM toolchain (gcc-arm-none-eabi) could not be installed: {r.stderr.strip()[-300:]}")
    make("-j2", "firmware-arm", "QSTORE=sparse")
    make("-j2", "firmware-arm", "QSTORE=sparse", "QBITS=16")
    return REPO / "build"


@pytest.fixture(scope="module")
def size_out(arm):
    return make("-j2", "size", "QSTORE=sparse").stdout


def test_sparse_images_link_and_are_float_and_heap_free(arm):
    for d in ("arm-sparse", "arm-sparse-q16"):
        for m in ("23x23", "31x31", "63x63"):  # 63x63: 15.7 million joint states, no dense robot anywhere
            for p in (arm / d / m / "apq_robot.elf", arm / d / m / "libapq_core.a"):
                assert p.exists(), p
                assert not BANNED.findall(nm(p)), p
            syms = nm(arm / d / m / "apq_robot.elf")
            assert re.search(r" [Bb] agent$", syms, re.M) and re.search(r" [Rr] apq_rom_single_q$", syms, re.M)
            assert (arm / d / m / "fit-stm32f407vg.txt").read_text().strip() == "ok"


def test_23x23_informed_robot_fits_64k_with_32_bit_q_and_32k_with_16_bit_q(arm, size_out):
    # make size links the RAM-budget images (fit-ram64k/32k.txt)
    assert (arm / "arm-sparse/23x23/fit-ram64k.txt").read_text().strip() == "ok"
    assert (arm / "arm-sparse-q16/23x23/fit-ram32k.txt").read_text().strip() == "ok"
    # and the check has teeth: the 32-bit table does not fit 32 KiB
    assert (arm / "arm-sparse/23x23/fit-ram32k.txt").read_text().startswith("no region `RAM' overflowed")


def test_make_size_reports_the_sparse_images(size_out):
    rows = {}
    for line in size_out.splitlines():
        f = line.split()
        if len(f) >= 8 and f[1] in ("host", "arm") and f[2] in ("32", "16"):
            rows[(f[0], f[1], f[2])] = (int(f[6].replace(",", "")), line)
    for m in ("23x23", "31x31", "63x63"):
        for q in ("32", "16"):
            assert (m, "arm", q) in rows and (m, "host", q) in rows, f"no summary row {m} {q}"
    assert rows[("63x63", "arm", "32")][0] == rows[("23x23", "arm", "32")][0]  # the same RAM on any map
    ram32, line32 = rows[("23x23", "arm", "32")]
    ram16, line16 = rows[("23x23", "arm", "16")]
    assert ram32 <= 64 * 1024 and "ram64k:yes" in line32, line32  # RAM includes the stack reserve
    assert ram16 <= 32 * 1024 and "ram32k:yes" in line16, line16
    assert "sparse store, 512 slots" in size_out
    assert "512 slots x 71 (keys 2,048 + Q 32,768 + histories 1,536)" in size_out
    assert "DOES NOT LINK" not in size_out
    # the N-robot learner's images (issue 17): 3 and 4 informed robots' value
    # stores fit a 64 KiB part with either Q width, stack reserve included
    for m in ("cross3_9x9", "swap4_16x16"):
        for q in ("32", "16"):
            ram, line = rows[(m, "arm", q)]
            assert ram <= 64 * 1024 and "ram64k:yes" in line, line
    assert "value store (N robots), 2,048 states and 4,096 values" in size_out
    assert "2,048 states x 11 (keys 8,192 + histories 14,336) + 4,096 values x 6 (keys 16,384 + Q 8,192)" in size_out


def run_vectors(qbits):
    sfx = "-q16" if qbits == 16 else ""
    make(f"build/arm-host/sparse-q{qbits}/apq_vecrun", f"build/arm-sparse{sfx}/23x23/apq_vectors.elf")
    host = subprocess.run([str(REPO / f"build/arm-host/sparse-q{qbits}/apq_vecrun")], capture_output=True, text=True,
                          timeout=60)
    assert host.returncode == 0 and host.stdout.rstrip().endswith("PASS"), host.stdout
    return host.stdout, REPO / f"build/arm-sparse{sfx}/23x23/apq_vectors.elf"


@pytest.mark.parametrize("qbits", [32, 16])
def test_host_and_arm_compute_the_same_sparse_23x23(arm, qbits):
    host_out, elf = run_vectors(qbits)
    assert f"map 23x23 qbits {qbits}" in host_out and "sparse store 512 slots" in host_out
    assert "3000/3000" in host_out
    # the uninformed set fills the table and skips: the overflow path is replayed too
    unin = [l for l in host_out.splitlines() if l.startswith("23x23 uninformed")][0]
    assert re.search(r"slots 512/512 skipped [1-9]\d* 512/512 skipped [1-9]", unin), unin
    r = make("qemu-arm-tool", check=False)
    if r.returncode != 0 or shutil.which("qemu-system-arm") is None:
        pytest.skip("qemu-system-arm could not be installed; the host replay of the vectors passed")
    q = subprocess.run([*QEMU_CMD, str(elf)], stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=120)
    assert q.returncode == 0, q.stdout + q.stderr
    assert q.stdout == host_out  # line for line: actions, checksums, Q values, slots and skips


@pytest.mark.parametrize("qbits", [32, 16])
def test_checked_in_sparse_vectors_are_what_the_host_build_computes(arm, tmp_path, qbits):
    make(f"build/arm-host/sparse-q{qbits}/apq_vecgen")
    subprocess.run([str(REPO / f"build/arm-host/sparse-q{qbits}/apq_vecgen"), str(REPO / "maps/23x23.map"),
                    str(tmp_path)], check=True, timeout=60)
    for name in ("23x23_informed.vec", "23x23_uninformed.vec"):
        fresh = (tmp_path / name).read_text()
        kept = (REPO / f"tests/vectors/sparse-q{qbits}" / name).read_text()
        assert fresh == kept, (f"tests/vectors/sparse-q{qbits}/{name} is stale: the core changed "
                               f"(make vectors QSTORE=sparse QBITS={qbits})")
