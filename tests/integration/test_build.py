"""The build's promises about the firmware core, checked on the real build
products: ROM tables in read-only data, no heap, no floating point."""
import platform
import re
import subprocess

import pytest

from harness import REPO

MAPS = ["5x5", "23x23"]


def nm(*args):
    return subprocess.run(["nm", *args], check=True, capture_output=True, text=True).stdout


def test_rom_heuristic_is_const_data_in_the_robot():
    for m in MAPS:
        syms = nm(str(REPO / "build/maps" / m / "apq_robot"))
        line = [l for l in syms.splitlines() if l.endswith(" apq_rom_single_q")]
        assert line, f"{m}: apq_rom_single_q not linked"
        assert line[0].split()[1] == "R", f"{m}: ROM table is not in read-only data: {line[0]}"


def test_firmware_core_has_no_heap_and_no_float_helpers():
    for m in MAPS:
        undefined = nm("-u", str(REPO / "build/maps" / m / "libapq_core.a"))
        bad = re.findall(r"\b(malloc|calloc|realloc|free|__\w*sf\w*|__\w*df\w*|__float\w*|__fix\w*)\b", undefined)
        assert not bad, f"{m}: core uses {bad}"


@pytest.mark.skipif(platform.machine() != "x86_64", reason="reads x86-64 prefetch instructions")
def test_the_batch_runner_prefetches_only_where_tables_outgrow_the_cache():
    # apq_prefetch is a hint the compiler may silently drop (GCC once deleted
    # it as a call without effects): the 23x23 driver, two 18 MB tables, must
    # issue prefetches; the 5x5 one (40 KB) and the sparse store must not.
    def prefetches(obj):
        dis = subprocess.run(["objdump", "-d", str(REPO / obj)], check=True, capture_output=True, text=True).stdout
        return dis.count("prefetcht0")
    r = subprocess.run(["make", "-s", "build/maps-sparse/23x23/apq_batch"], cwd=REPO, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    assert prefetches("build/maps/23x23/obj/sim_drive.o") >= 4
    assert prefetches("build/maps/5x5/obj/sim_drive.o") == 0
    assert prefetches("build/maps-sparse/23x23/obj/sim_drive.o") == 0


def test_core_flags_reject_floating_point(tmp_path):
    # The mechanism the build relies on: with -mgeneral-regs-only any float
    # arithmetic in the core is a compile error, not a review comment.
    src = tmp_path / "f.c"
    src.write_text("double half(double x) { return x * 0.5; }\n")
    r = subprocess.run(["cc", "-mgeneral-regs-only", "-c", str(src), "-o", str(tmp_path / "f.o")],
                       capture_output=True, text=True)
    assert r.returncode != 0


def test_romgen_writes_config_of_the_map(tmp_path):
    gen = REPO / "build/bin/apq_romgen"
    mp = tmp_path / "small.map"
    mp.write_text("; tiny\nA.b\n.#.\nB.a\n")
    subprocess.run([str(gen), "--map", str(mp), "--out", str(tmp_path), "--gamma", "0.9", "--success", "0.8"],
                   check=True)
    cfg = (tmp_path / "apq_map_config.h").read_text()
    assert "#define APQ_MAP_WIDTH 3" in cfg and "#define APQ_MAP_HEIGHT 3" in cfg
    assert "#define APQ_GAMMA_Q16 58982" in cfg  # round(0.9 * 65536)
    rom = (tmp_path / "apq_rom.c").read_text()
    assert "const q16_16_t apq_rom_single_q[APQ_NUM_ROBOTS][APQ_NUM_CELLS][APQ_NUM_ACTIONS]" in rom
    assert rom.count("{0, 0, 0, 0}") >= 3  # the wall and the two goal cells


def test_romgen_refuses_a_broken_map(tmp_path):
    mp = tmp_path / "broken.map"
    mp.write_text("A.b\n..\nB.a\n")
    r = subprocess.run([str(REPO / "build/bin/apq_romgen"), "--map", str(mp), "--out", str(tmp_path)],
                       capture_output=True, text=True)
    assert r.returncode == 2
    assert f"{mp}:2:" in r.stderr


NO_PLAN_MAPS = ["tests/maps/joint_nopass.map", "tests/maps/joint_goal_blocks.map"]


@pytest.mark.parametrize("map_rel", NO_PLAN_MAPS)
def test_a_map_without_a_joint_plan_is_refused_before_anything_is_built(tmp_path, map_rel):
    """Each goal reachable alone, but no joint plan: the first build step of the
    map's robot (apq_romgen) writes nothing, and the simulator and a batch
    runner refuse it at load (before any LCM or any run), each with exit 2."""
    mp = REPO / map_rel
    out = tmp_path / "rom"  # made first, as make does: romgen checks it is writable before the solve
    out.mkdir()
    runs = {"apq_romgen": [str(REPO / "build/bin/apq_romgen"), "--map", str(mp), "--out", str(out)],
            "apq_sim": [str(REPO / "build/bin/apq_sim"), "--insecure", "--map", str(mp), "--lcm-url",
                        "udpm://0.0.0.0:1?ttl=0"],
            "apq_batch": [str(REPO / "build/maps/5x5/apq_batch"), "--map", str(mp), "--out", str(tmp_path / "b")]}
    for program, cmd in runs.items():
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=30)
        assert r.returncode == 2, (program, r.stderr)
        assert f"{mp}: no joint plan: each goal can be reached alone, but the two robots can never both reach " \
               "their goals" in r.stderr, (program, r.stderr)
        assert "refused" in r.stderr and r.stdout == "", program
    assert not any(out.iterdir()) and not (tmp_path / "b").exists()  # nothing written, not even the folders


def test_maps_with_a_joint_plan_are_accepted_by_romgen(tmp_path):
    """The hand-made conflict maps whose plans need a robot to wait or yield are fine."""
    for name in ("joint_bay", "joint_doorway", "joint_headon", "joint_wait"):
        out = tmp_path / name
        out.mkdir()
        subprocess.run([str(REPO / "build/bin/apq_romgen"), "--map", str(REPO / "tests/maps" / f"{name}.map"),
                        "--out", str(out)], check=True, capture_output=True)
        assert (out / "apq_rom.c").is_file()
