"""Any map, whatever it is called and wherever it lives (issue 9, the build).

- The all-maps targets (make build, size, firmware-arm, and the graphs of
  make paper and make test) work on a copy of the tree whose maps/ holds
  maps called corridor, my-map.v2, 5x5 and one over the host RAM budget,
  which they skip with a note.
- make robot / sim-run MAP=path build a map outside maps/ into
  build/maps/<name>/, refuse a map that takes the name of one in maps/, and
  refuse a map over HOST_RAM_BUDGET before anything is compiled, with its
  size and the budget.
- The sizes the Makefile reads from the map files are apq_romgen's."""
import json
import os
import re
import shutil
import subprocess
import sys

import pytest

from harness import PORT_OFFSET, REPO

SIM_RUN_PORT = 7936  # this file's LCM port (plus APQ_TEST_PORT_OFFSET)
TOOL_ENV = dict(os.environ, PYTHONPATH=str(REPO / "host_tools"))

CORRIDOR = """; a one-cell corridor with a passing bay; the robots start at opposite ends
Ab...aB
###.###
"""


def make(*args, cwd=REPO, timeout=600):
    return subprocess.run(["make", "-s", "--no-print-directory", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout)


def romgen_info(path):
    out = subprocess.run([str(REPO / "build/bin/apq_romgen"), "--map", str(path), "--info"], check=True,
                         capture_output=True, text=True).stdout
    return dict(kv.split("=", 1) for kv in out.split())


def copy_tree(dst):
    """The tracked make inputs (not docs/ and maps/), dates kept, so the copy's
    .venv (the repository's) stays up to date with host_tools/requirements.txt."""
    files = subprocess.run(["git", "ls-files"], cwd=REPO, check=True, capture_output=True, text=True).stdout.split()
    for f in files:
        if f.startswith(("docs/", "maps/", "tests/fuzz/seeds/", "tests/fuzz/regressions/")):
            continue
        (dst / f).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(REPO / f, dst / f)
    (dst / ".venv").symlink_to((REPO / ".venv").resolve())
    (dst / "maps").mkdir()


@pytest.mark.sanitize_skip(reason="the Makefile's map targets on a copy of the tree: builds, nothing of ours runs")
def test_all_map_targets_work_whatever_the_maps_are_called(tmp_path):
    tree = tmp_path / "tree"
    copy_tree(tree)
    maps = tree / "maps"
    shutil.copy(REPO / "maps/5x5.map", maps / "5x5.map")  # the tests' and the vectors' map
    (maps / "corridor.map").write_text(CORRIDOR)
    shutil.copy(REPO / "tests/maps/wall5x5.map", maps / "my-map.v2.map")
    shutil.copy(REPO / "maps/9x9.map", maps / "big-one.map")  # 439,715 bytes: over the budget below
    budget = "HOST_RAM_BUDGET=100K"
    arm = make("arm-toolchain").returncode == 0 and shutil.which("arm-none-eabi-gcc") is not None
    targets = ["build", "size", "firmware-arm"] if arm else ["build"]
    r = make("-j2", *targets, budget, cwd=tree)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert "note: skipping maps/big-one.map: its robot's dense agent needs 439715 bytes, over HOST_RAM_BUDGET=100K" \
        in r.stdout
    for m in ("5x5", "corridor", "my-map.v2"):
        assert (tree / "build/maps" / m / "apq_robot").is_file() and (tree / "build/maps" / m / "apq_batch").is_file()
    assert not (tree / "build/maps/big-one/obj").exists()  # nothing of it was compiled
    if arm:
        rows = re.findall(r"^(\S+)\s+(host|arm)\s+(32|16)\s", r.stdout, re.M)
        assert [m for m, t, q in rows if t == "host" and q == "32"] == ["5x5", "corridor", "my-map.v2"]  # in order
        assert len(rows) == 3 * 4
        assert "corridor: image for stm32f407vg: ok" in r.stdout
    # the other all-maps targets resolve (their recipes are not run)
    r = make("-n", "paper", "test", budget, cwd=tree)
    assert r.returncode == 0, r.stderr[-3000:]
    # asked for by name, the map over the budget is refused before anything runs
    r = make("robot", "MAP=big-one", budget, cwd=tree)
    assert r.returncode == 2
    assert "MAP=big-one: the robot's dense agent of this map needs 439715 bytes, over HOST_RAM_BUDGET=100K" in r.stderr
    assert not (tree / "build/maps/big-one/obj").exists()


def test_a_map_outside_maps_is_built_and_run(tmp_path):
    r = make("robot", "MAP=tests/maps/wall5x5.map")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert (REPO / "build/maps/wall5x5/apq_robot").is_file()
    cmd = [sys.executable, "-m", "apq_tools", "sim-run", "--map", "tests/maps/wall5x5.map", "--init", "informed",
           "--trials", "30", "--port", str(SIM_RUN_PORT + PORT_OFFSET), "--out", str(tmp_path), "--timeout", "60"]
    run = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=120,
                         env=TOOL_ENV)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    summary = json.loads((tmp_path / "latest" / "summary.json").read_text())
    assert [(r["map"], r["status"], r["trials"]) for r in summary["runs"]] == [("wall5x5", "finished", 30)]
    assert (tmp_path / "latest").resolve().name.split("-")[2] == "wall5x5"


def test_a_map_may_not_take_the_name_of_one_in_maps(tmp_path):
    other = tmp_path / "5x5.map"
    other.write_text((REPO / "maps/5x5.map").read_text() + "; a copy of my own\n")
    r = make("robot", f"MAP={other}")
    assert r.returncode == 2 and "maps/5x5.map has the same name" in r.stderr, r.stderr
    run = subprocess.run([sys.executable, "-m", "apq_tools", "sim-run", "--map", str(other), "--out", str(tmp_path)],
                         cwd=REPO, capture_output=True, text=True, env=TOOL_ENV)
    assert run.returncode == 2 and "maps/5x5.map has the same name" in run.stderr, run.stderr
    for bad, why in (("nowhere/x.map", "no such map file"), ("../etc", "ends in .map")):
        run = subprocess.run([sys.executable, "-m", "apq_tools", "sim-run", "--map", bad], cwd=REPO,
                             capture_output=True, text=True, env=TOOL_ENV)
        assert run.returncode == 2 and why in run.stderr, run.stderr


def test_a_map_over_the_budget_is_refused_before_compiling(tmp_path):
    r = make("robot", "MAP=tests/maps/wall5x5.map", "HOST_RAM_BUDGET=10000")
    assert r.returncode == 2
    assert "needs 42003 bytes, over HOST_RAM_BUDGET=10000" in r.stderr, r.stderr
    # apq_romgen, the last line of defence (a target asked for directly), says the same and writes nothing
    gen = subprocess.run([str(REPO / "build/bin/apq_romgen"), "--map", str(REPO / "tests/maps/wall5x5.map"), "--out",
                          str(tmp_path), "--max-agent-bytes", "10000"], capture_output=True, text=True)
    assert gen.returncode == 2 and "needs 42,003 bytes" in gen.stderr and "budget of 10,000 bytes" in gen.stderr
    assert not any(tmp_path.iterdir())


def test_the_makefile_reads_the_map_sizes_apq_romgen_computes(tmp_path):
    # make map-notes with a 1-byte budget lists every map in maps/ with the
    # agent bytes the Makefile computed from the file
    r = make("map-notes", "HOST_RAM_BUDGET=1")
    noted = dict(re.findall(r"^note: skipping maps/(\S+)\.map: its robot's dense agent needs (\d+) bytes", r.stdout,
                            re.M))
    names = sorted(p.stem for p in (REPO / "maps").glob("*.map"))
    assert sorted(noted) == names
    for name in names:
        assert int(noted[name]) == int(romgen_info(REPO / "maps" / f"{name}.map")["agent_bytes"]), name
    # comments, blank lines around the grid and CRLF line ends count as in the parser
    odd = tmp_path / "odd.map"
    odd.write_bytes(b"; comment\r\n\r\n.A..b\r\n.....\r\n.B..a\r\n\r\n; trailer\r\n")
    r = make("robot", f"MAP={odd}", "HOST_RAM_BUDGET=1")
    assert f"needs {romgen_info(odd)['agent_bytes']} bytes" in r.stderr, r.stderr
