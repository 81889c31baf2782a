"""The core as Cortex-M4 firmware (firmware/arm/, firmware/README.md).

Builds the ARM core and images through make (installing the toolchain if it
is missing), checks that they are float- and heap-free, that the 23x23 image
is reported as not fitting, that `make size` reports every build, and that
the ARM build computes exactly what the host build does: the checked-in
vectors (tests/vectors/) replayed on the host and on the Cortex-M4 under
QEMU give the same transcript. Skips only when the ARM toolchain cannot be
installed."""
import re
import shutil
import subprocess

import pytest

from harness import REPO

# Left out of the sanitizer pass (tests/conftest.py): the tests of the ARM build
ARM_ONLY = pytest.mark.sanitize_skip(reason="the Cortex-M4 build and its image under QEMU: no sanitizer in either "
                                   "(the host replay beside them is the core the unit tests run)")

BANNED = re.compile(r"\s(__aeabi_[fd]\w*|__aeabi_u?[il]2[fd]|__\w+[sd]f3|__float\w*|__fix\w*|"
                    r"malloc|calloc|realloc|free|_sbrk\w*|_malloc_r)$", re.M)


def make(*targets, check=True):
    r = subprocess.run(["make", "-s", *targets], cwd=REPO, capture_output=True, text=True, timeout=300)
    if check and r.returncode != 0:
        raise AssertionError(f"make {' '.join(targets)} failed:\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}")
    return r


@pytest.fixture(scope="module")
def arm():
    r = make("arm-toolchain", check=False)
    if r.returncode != 0 or shutil.which("arm-none-eabi-gcc") is None:
        pytest.skip(f"ARM toolchain (gcc-arm-none-eabi) could not be installed: {r.stderr.strip()[-300:]}")
    make("firmware-arm")
    make("firmware-arm", "QBITS=16")
    make("size")  # also links the RAM-budget images (fit-ram64k/32k.txt) the tests read
    return REPO / "build"


def nm(path):
    return subprocess.run(["arm-none-eabi-nm", str(path)], check=True, capture_output=True, text=True).stdout


@ARM_ONLY
def test_arm_core_and_images_are_float_and_heap_free(arm):
    paths = [arm / d / m / "libapq_core.a" for d in ("arm", "arm-q16") for m in ("5x5", "23x23")]
    paths += [arm / d / "5x5" / "apq_robot.elf" for d in ("arm", "arm-q16")]
    for p in paths:
        assert p.exists(), p
        bad = BANNED.findall(nm(p))
        assert not bad, f"{p}: {bad}"
    # The check is not vacuous: the image does link the ROM and the agent.
    syms = nm(arm / "arm/5x5/apq_robot.elf")
    assert re.search(r" [Rr] apq_rom_single_q$", syms, re.M)
    assert re.search(r" [Bb] agent$", syms, re.M)


@ARM_ONLY
def test_arm_image_is_thumb_soft_float_for_cortex_m4(arm):
    out = subprocess.run(["arm-none-eabi-readelf", "-A", str(arm / "arm/5x5/apq_robot.elf")],
                         check=True, capture_output=True, text=True).stdout
    assert "Tag_CPU_arch: v7E-M" in out and "Tag_CPU_arch_profile: Microcontroller" in out  # Cortex-M4
    assert "Tag_THUMB_ISA_use: Thumb-2" in out
    assert "Tag_FP_arch" not in out  # soft float: no FPU instructions


@ARM_ONLY
def test_23x23_image_is_reported_not_fitting(arm):
    status = (arm / "arm/23x23/fit-stm32f407vg.txt").read_text()
    assert status.startswith("no region `RAM' overflowed by"), status
    assert (arm / "arm/5x5/fit-stm32f407vg.txt").read_text().strip() == "ok"
    assert (arm / "arm/5x5/fit-ram64k.txt").read_text().strip() == "ok"  # the 64 KiB-RAM budget
    assert (arm / "arm-q16/5x5/fit-ram32k.txt").read_text().strip() == "ok"  # 32 KiB with 16-bit Q


@ARM_ONLY
def test_make_size_reports_every_build(arm):
    out = make("size").stdout
    for m in ("5x5", "23x23"):
        for t in ("host", "arm"):
            for q in ("32", "16"):
                assert re.search(rf"^{m}\s+{t}\s+{q}\s", out, re.M), f"no summary row {m} {t} {q}"
    assert "agent 41,944 = Q table 40,000" in out  # 5x5, 32-bit
    assert "DOES NOT LINK" in out  # 23x23 on the part, said so


@ARM_ONLY
def test_make_size_reports_the_signing_code_of_the_serial_image(arm):
    """Issue 18: the serial image signs and verifies with the host's code
    (apq_sig.c, apq_blake2s.c); make size states its flash, RAM and stack."""
    out = make("size").stdout
    m = re.search(r"^  flash  ([\d,]+) of the image's ([\d,]+): apq_blake2s.o ([\d,]+), apq_sig.o ([\d,]+)", out, re.M)
    assert m, out[-3000:]
    total, image, blake, sig = (int(g.replace(",", "")) for g in m.groups())
    assert total == blake + sig and 0 < blake and 0 < sig and total < image
    assert re.search(r"^  RAM    signing state \d+ .* sig_rx \d+, sig_tx \d+", out, re.M), out[-3000:]
    assert re.search(r"^  stack  sign, verify \(bytes\): apq_wire_seal \d+ .*apq_wire_rx_open \d+", out, re.M)
    syms = nm(arm / "arm/5x5/apq_robot_uart.elf")
    for f in ("apq_sig_accept_short", "apq_sig_sign_short", "apq_blake2s_update", "apq_wire_rx_open"):  # version 6
        assert re.search(rf" [Tt] {f}$", syms, re.M), f
    assert not BANNED.findall(syms)


@ARM_ONLY
def test_signing_cost_on_the_cortex_m4_is_counted_in_instructions(arm):
    """make bench's ARM line (firmware/arm/sig_bench_arm.c): under QEMU -icount
    the instruction counts do not depend on the virtual clock's rate (the
    SysTick calibration cancels it), and grow with the message."""
    r = make("qemu-arm-tool", check=False)  # on a fresh machine no earlier test has installed it yet
    if r.returncode != 0 or shutil.which("qemu-system-arm") is None:
        pytest.skip("qemu-system-arm could not be installed")
    make("build/arm/5x5/apq_sig_bench.elf")
    counts = []
    for shift in (2, 4):
        r = subprocess.run(["qemu-system-arm", "-M", "netduinoplus2", "-display", "none", "-monitor", "none",
                            "-serial", "none", "-chardev", "stdio,id=semi",
                            "-semihosting-config", "enable=on,target=native,chardev=semi",
                            "-icount", f"shift={shift},sleep=off", "-kernel", str(arm / "arm/5x5/apq_sig_bench.elf")],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 0, r.stdout + r.stderr
        rows = re.findall(r"(STEP|ACTION|REPORT) (\d+) bytes: sign (\d+) instructions, verify (\d+) instructions",
                          r.stdout)
        assert [x[0] for x in rows] == ["STEP", "ACTION", "REPORT"], r.stdout
        counts.append([(int(x[2]), int(x[3])) for x in rows])
    for (s2, v2), (s4, v4) in zip(*counts):
        assert abs(s2 - s4) <= s4 // 100 and abs(v2 - v4) <= v4 // 100, counts
        assert 1000 < s4 < 100000 and 1000 < v4 < 100000, counts
    step, action, report = counts[1]
    assert action[0] < step[0] < report[0]  # BLAKE2s blocks: 64 bytes each


def run_vectors(qbits):
    make(f"build/arm-host/q{qbits}/apq_vecrun", f"build/arm{'-q16' if qbits == 16 else ''}/5x5/apq_vectors.elf")
    host = subprocess.run([str(REPO / f"build/arm-host/q{qbits}/apq_vecrun")], capture_output=True, text=True,
                          timeout=30)
    assert host.returncode == 0 and host.stdout.rstrip().endswith("PASS"), host.stdout
    return host.stdout


@ARM_ONLY
@pytest.mark.parametrize("qbits", [32, 16])
def test_host_and_arm_compute_the_same(arm, qbits):
    host_out = run_vectors(qbits)
    r = make("qemu-arm-tool", check=False)
    if r.returncode != 0 or shutil.which("qemu-system-arm") is None:
        pytest.skip("qemu-system-arm could not be installed; the host replay of the vectors passed")
    elf = REPO / f"build/arm{'-q16' if qbits == 16 else ''}/5x5/apq_vectors.elf"
    q = subprocess.run(["qemu-system-arm", "-M", "netduinoplus2", "-display", "none", "-monitor", "none",
                        "-serial", "none", "-chardev", "stdio,id=semi",
                        "-semihosting-config", "enable=on,target=native,chardev=semi", "-kernel", str(elf)],
                       stdin=subprocess.DEVNULL,
                       capture_output=True, text=True, timeout=60)
    assert q.returncode == 0, q.stdout + q.stderr
    assert q.stdout == host_out  # the same actions, checksums and Q values, line for line
    assert f"qbits {qbits}" in q.stdout and "1500/1500" in q.stdout


@ARM_ONLY
@pytest.mark.parametrize("qbits", [32, 16])
def test_checked_in_vectors_are_what_the_host_build_computes(arm, tmp_path, qbits):
    make(f"build/arm-host/q{qbits}/apq_vecgen")
    subprocess.run([str(REPO / f"build/arm-host/q{qbits}/apq_vecgen"), str(REPO / "maps/5x5.map"), str(tmp_path)],
                   check=True, timeout=30)
    for name in ("5x5_informed.vec", "5x5_uninformed.vec"):
        fresh = (tmp_path / name).read_text()
        kept = (REPO / f"tests/vectors/q{qbits}" / name).read_text()
        assert fresh == kept, f"tests/vectors/q{qbits}/{name} is stale: the core changed (make vectors QBITS={qbits})"


def test_32_bit_default_is_unchanged():
    # The 16-bit option must not move the default build by a bit: the
    # checksums of the 5x5 reference run (seed 1, informed, 20,000 trials).
    out = subprocess.run([str(REPO / "build/maps/5x5/apq_batch"), "--map", str(REPO / "maps/5x5.map"),
                          "--seeds", "1", "--init", "informed"],
                         check=True, capture_output=True, text=True, timeout=30).stdout.split()
    assert out[1:7] == ["20000", "221/600", "200", "4.90", "094e9d3a", "b41945da"], out
