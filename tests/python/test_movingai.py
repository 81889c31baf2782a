"""`python -m apq_tools import-movingai` (host_tools/apq_tools/movingai.py) and
the maps of 2..4 robots shipped in maps/movingai/ and maps/multi/ (issue 17).

An import of a shipped benchmark map puts the scenario's first K agents
where the scenario's own lines say (read here independently of the
importer); every bad input exits 2 naming the scenario line or the map's
row and column; every import and every map of maps/multi/ loads in the C
parser (apq_romgen --info, which loads a map and exits 0; two-robot
imports already did before the parser read robots C and D); the hand-made
maps of maps/multi/ are well formed, every free cell reachable by every
robot and every two robots' shortest paths meeting."""
from __future__ import annotations

import re
import subprocess
from collections import deque
from pathlib import Path

import pytest

from conftest import REPO, tool

MOVINGAI = REPO / "maps" / "movingai"
MULTI = REPO / "maps" / "multi"
SHIPPED = ["random-32-32-20", "room-32-32-4"]
ROMGEN = REPO / "build" / "bin" / "apq_romgen"
STARTS, GOALS = "ABCD", "abcd"


def grid_of(text: str) -> list[str]:
    """Our map's grid rows: the lines neither empty nor comments (sim/sim_map.h)."""
    return [line for line in text.splitlines() if line and not line.startswith(";")]


def letters(grid: list[str]) -> dict[str, list[tuple[int, int]]]:
    found: dict[str, list[tuple[int, int]]] = {}
    for y, row in enumerate(grid):
        for x, c in enumerate(row):
            if c not in ".#":
                found.setdefault(c, []).append((x, y))
    return found


def bfs(grid: list[str], start: tuple[int, int]) -> dict[tuple[int, int], int]:
    dist, todo = {start: 0}, deque([start])
    while todo:
        x, y = todo.popleft()
        for nx, ny in ((x, y - 1), (x, y + 1), (x - 1, y), (x + 1, y)):
            if 0 <= ny < len(grid) and 0 <= nx < len(grid[0]) and grid[ny][nx] != "#" and (nx, ny) not in dist:
                dist[(nx, ny)] = dist[(x, y)] + 1
                todo.append((nx, ny))
    return dist


def load_in_c(path: Path) -> subprocess.CompletedProcess:
    if not ROMGEN.exists():
        pytest.fail("build/bin/apq_romgen is missing: run `make build` first (make test-python does)")
    return subprocess.run([str(ROMGEN), "--map", str(path), "--info"], capture_output=True, text=True, timeout=60)


def import_map(tmp_path: Path, map_file, scen_file, k, *extra, out_name="out.map") -> subprocess.CompletedProcess:
    return tool("import-movingai", map_file, scen_file, "--agents", k, "-o", tmp_path / out_name, *extra)


# ---- the shipped benchmark maps ------------------------------------------------

@pytest.mark.parametrize("k", [2, 3, 4])
@pytest.mark.parametrize("name", SHIPPED)
def test_import_puts_the_first_k_agents_where_the_scenario_says(tmp_path, name, k):
    map_file, scen_file = MOVINGAI / f"{name}.map", MOVINGAI / f"{name}-random-1.scen"
    r = import_map(tmp_path, map_file, scen_file, k, out_name=f"{name}-k{k}.map")
    assert r.returncode == 0, r.stderr
    text = (tmp_path / f"{name}-k{k}.map").read_text()
    grid = grid_of(text)
    src = map_file.read_text().splitlines()
    assert src[:4] == ["type octile", "height 32", "width 32", "map"]
    src_rows = src[4:36]
    assert len(grid) == 32 and all(len(row) == 32 for row in grid)
    scen = scen_file.read_text().splitlines()
    assert scen[0] == "version 1"
    want = {}
    for i, line in enumerate(scen[1:1 + k]):
        f = line.split("\t")
        assert f[1] == f"{name}.map" and f[2:4] == ["32", "32"]
        want[STARTS[i]] = [(int(f[4]), int(f[5]))]
        want[GOALS[i]] = [(int(f[6]), int(f[7]))]
    assert letters(grid) == want  # exactly K starts and K goals, each once, where the scenario puts them
    for y, (row, src_row) in enumerate(zip(grid, src_rows)):
        for x, (c, s) in enumerate(zip(row, src_row)):
            assert (c == "#") == (s in "@OTSW"), f"row {y} column {x}: {c!r} from MovingAI {s!r}"
    # the comments name the sources, the scenario lines used and the credit, by file name only
    comments = [line for line in text.splitlines() if line.startswith(";")]
    head = "\n".join(comments)
    assert text.startswith(";") and f"map {name}.map" in head and f"scenario {name}-random-1.scen" in head
    assert f"(lines {', '.join(str(n) for n in range(2, 2 + k))})" in head
    assert "Sturtevant" in head and "movingai.com/benchmarks/mapf" in head
    assert str(tmp_path) not in text and str(REPO) not in text


@pytest.mark.parametrize("name", SHIPPED)
def test_a_two_robot_import_loads_in_the_c_parser(tmp_path, name):
    r = import_map(tmp_path, MOVINGAI / f"{name}.map", MOVINGAI / f"{name}-random-1.scen", 2, out_name=f"{name}.map")
    assert r.returncode == 0, r.stderr
    c = load_in_c(tmp_path / f"{name}.map")
    assert c.returncode == 0, c.stderr
    assert f"name={name} width=32 height=32 cells=1024" in c.stdout


def c_parser_reads(path: Path, robots: int) -> None:
    """The C parser (sim_map.c, through apq_romgen --info) loads the map of 2..4 robots."""
    c = load_in_c(path)
    assert c.returncode == 0, c.stderr
    assert f"name={path.stem} " in c.stdout


@pytest.mark.parametrize("k", [3, 4])
def test_a_three_or_four_robot_import_loads_in_the_c_parser(tmp_path, k):
    r = import_map(tmp_path, MOVINGAI / "room-32-32-4.map", MOVINGAI / "room-32-32-4-random-1.scen", k)
    assert r.returncode == 0, r.stderr
    c_parser_reads(tmp_path / "out.map", k)


def test_the_same_inputs_give_the_same_bytes(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for d in (a, b):
        d.mkdir()
        r = import_map(d, MOVINGAI / "random-32-32-20.map", MOVINGAI / "random-32-32-20-random-1.scen", 3)
        assert r.returncode == 0, r.stderr
    assert (a / "out.map").read_bytes() == (b / "out.map").read_bytes()


def test_crop_moves_the_agents_and_refuses_one_outside(tmp_path):
    # agents 0 and 1 of random-1: x 5..31, y 16..29
    r = import_map(tmp_path, MOVINGAI / "random-32-32-20.map", MOVINGAI / "random-32-32-20-random-1.scen", 2,
                   "--crop", "5,16,27,14")
    assert r.returncode == 0, r.stderr
    text = (tmp_path / "out.map").read_text()
    grid = grid_of(text)
    assert len(grid) == 14 and all(len(row) == 27 for row in grid)
    assert letters(grid) == {"A": [(0, 0)], "a": [(26, 8)], "B": [(16, 13)], "b": [(19, 6)]}
    assert "--crop 5,16,27,14" in text
    assert load_in_c(tmp_path / "out.map").returncode == 0
    r = import_map(tmp_path, MOVINGAI / "random-32-32-20.map", MOVINGAI / "random-32-32-20-random-1.scen", 2,
                   "--crop", "6,16,26,14")
    assert r.returncode == 2
    assert "random-32-32-20-random-1.scen:2: agent 0's start x=5 y=16" in r.stderr and "outside --crop" in r.stderr


# ---- refusals --------------------------------------------------------------------

MAP = ["type octile", "height 4", "width 5", "map",
       "..@..",
       ".T...",
       "..G..",
       "....."]


def scen_line(sx, sy, gx, gy, w=5, h=4, name="tiny.map"):
    return f"0\t{name}\t{w}\t{h}\t{sx}\t{sy}\t{gx}\t{gy}\t3.0"


GOOD = [scen_line(0, 0, 4, 3), scen_line(4, 0, 0, 3)]


def write(tmp_path: Path, map_lines=MAP, agent_lines=GOOD, version="version 1"):
    m, s = tmp_path / "tiny.map", tmp_path / "tiny.scen"
    m.write_text("\n".join(map_lines) + "\n")
    s.write_text("\n".join([version, *agent_lines]) + "\n")
    return m, s


def refused(tmp_path, *args, k=2, **files) -> str:
    m, s = write(tmp_path, **files)
    r = import_map(tmp_path, m, s, k, *args)
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert not (tmp_path / "out.map").exists()
    return r.stderr


def test_the_tiny_inputs_import(tmp_path):
    m, s = write(tmp_path, version="version 1.0")
    r = import_map(tmp_path, m, s, 2)
    assert r.returncode == 0, r.stderr
    assert grid_of((tmp_path / "out.map").read_text()) == ["A.#.B", ".#...", ".....", "b...a"]
    assert load_in_c(tmp_path / "out.map").returncode == 0


@pytest.mark.parametrize("cell, what", [((2, 0), "'@'"), ((1, 1), "'T'")])
def test_a_blocked_start_is_refused_with_its_line_row_and_column(tmp_path, cell, what):
    err = refused(tmp_path, agent_lines=[GOOD[0], scen_line(*cell, 0, 3)])
    x, y = cell
    assert f"tiny.scen:3: agent 1's start is blocked: tiny.map:{5 + y}:{x + 1} (row y={y}, column x={x}) is {what}" \
        in err


def test_a_blocked_goal_is_refused(tmp_path):
    err = refused(tmp_path, agent_lines=[scen_line(0, 0, 2, 0), GOOD[1]])
    assert "tiny.scen:2: agent 0's goal is blocked: tiny.map:5:3 (row y=0, column x=2)" in err


@pytest.mark.parametrize("cell", [(5, 0), (0, 4), (17, 99)])
def test_a_cell_out_of_range_is_refused(tmp_path, cell):
    err = refused(tmp_path, agent_lines=[GOOD[0], scen_line(0, 1, *cell)])
    assert f"tiny.scen:3: agent 1's goal x={cell[0]} y={cell[1]} is outside the 5x4 map tiny.map" in err


@pytest.mark.parametrize("second, says", [
    (scen_line(0, 0, 0, 3), "agent 1's start x=0 y=0 is also agent 0's start (line 2)"),
    (scen_line(3, 3, 4, 3), "agent 1's goal x=4 y=3 is also agent 0's goal (line 2)"),
    (scen_line(4, 3, 0, 3), "agent 1's start x=4 y=3 is also agent 0's goal (line 2)"),
    (scen_line(1, 0, 1, 0), "agent 1's goal x=1 y=0 is also agent 1's start (line 3)"),
])
def test_a_cell_shared_by_two_starts_or_goals_is_refused(tmp_path, second, says):
    err = refused(tmp_path, agent_lines=[GOOD[0], second])
    assert f"tiny.scen:3: {says}" in err


def test_a_size_mismatch_is_refused(tmp_path):
    err = refused(tmp_path, agent_lines=[GOOD[0], scen_line(4, 0, 0, 3, w=6)])
    assert "tiny.scen:3: the scenario is for a 6x4 map (tiny.map), tiny.map is 5x4" in err


@pytest.mark.parametrize("line, says", [
    ("hello", "1 tab-separated fields"),
    ("0\ttiny.map\t5\t4\t0\t1\t0\t3", "8 tab-separated fields"),
    ("0\ttiny.map\t5\t4\t0\tone\t0\t3\t3.0", "width, height, start x, start y, goal x and goal y must be non-negative integers"),
    ("0\ttiny.map\t5\t4\t0\t-1\t0\t3\t3.0", "width, height, start x, start y, goal x and goal y must be non-negative integers"),
    ("0\ttiny.map\t5\t4\t0\t1\t0\t3\tfar", "optimal length 'far' is not a number"),
])
def test_a_garbage_scenario_line_is_refused_with_its_line(tmp_path, line, says):
    err = refused(tmp_path, agent_lines=[GOOD[0], line])
    assert f"tiny.scen:3: {says}" in err


def test_a_scenario_without_its_version_line_is_refused(tmp_path):
    assert "tiny.scen:1: expected `version 1`" in refused(tmp_path, version="version 2")


def test_too_few_agents_are_refused(tmp_path):
    assert "tiny.scen: 2 agents, --agents 3 asks for 3" in refused(tmp_path, k=3)


@pytest.mark.parametrize("k", ["1", "5", "0", "two"])
def test_agents_out_of_range_is_refused(tmp_path, k):
    m, s = write(tmp_path)
    r = tool("import-movingai", m, s, "--agents", k, "-o", tmp_path / "out.map")
    assert r.returncode == 2 and "--agents is 2..4" in r.stderr
    assert not (tmp_path / "out.map").exists()


@pytest.mark.parametrize("rows, says", [
    (["..@..", ".X...", "..G..", "....."], "tiny.map:6:2: unexpected 'X' at row y=1, column x=1"),
    (["..@..", ".T..", "..G..", "....."], "tiny.map:6: row y=1 is 4 cells wide, the header says width 5"),
    (["..@..", ".T...", "..G.."], "3 rows, the header says height 4"),
    (["..@..", ".T...", "..G..", ".....", "....."], "tiny.map:9: a row after the 4 rows"),
])
def test_a_bad_map_is_refused_with_its_row_and_column(tmp_path, rows, says):
    assert says in refused(tmp_path, map_lines=MAP[:4] + rows)


def test_a_bad_map_header_is_refused(tmp_path):
    assert "tiny.map:1: map type 'grid'" in refused(tmp_path, map_lines=["type grid", *MAP[1:]])
    assert "tiny.map:3: expected the header line `width" in refused(tmp_path, map_lines=[*MAP[:2], "wide 5", *MAP[3:]])


def test_an_unreachable_goal_is_refused(tmp_path):
    walled = MAP[:4] + ["..@..", ".T@..", "@@@..", "....."]
    err = refused(tmp_path, map_lines=walled, agent_lines=[scen_line(0, 0, 4, 3), GOOD[1]])
    assert "tiny.scen:2: agent 0's goal x=4 y=3 cannot be reached from its start x=0 y=0" in err


def test_a_bad_output_name_is_refused(tmp_path):
    m, s = write(tmp_path)
    r = tool("import-movingai", m, s, "--agents", "2", "-o", tmp_path / "out.txt")
    assert r.returncode == 2 and "NAME.map" in r.stderr


def test_a_map_over_64_cells_wide_needs_a_crop(tmp_path):
    big = ["type octile", "height 3", "width 70", "map", "." * 70, "." * 70, "." * 70]
    err = refused(tmp_path, map_lines=big, agent_lines=[scen_line(0, 0, 69, 2, w=70, h=3),
                                                        scen_line(69, 0, 0, 2, w=70, h=3)])
    assert "the map is 70x3, larger than the 64x64" in err and "--crop" in err
    m, s = tmp_path / "tiny.map", tmp_path / "tiny.scen"
    s.write_text("version 1\n" + scen_line(10, 0, 20, 2, w=70, h=3) + "\n" + scen_line(20, 0, 10, 2, w=70, h=3) + "\n")
    r = import_map(tmp_path, m, s, 2, "--crop", "10,0,11,3")
    assert r.returncode == 0, r.stderr
    assert grid_of((tmp_path / "out.map").read_text()) == ["A.........B", "...........", "b.........a"]
    for crop in ("1,2,3", "0,0,65,3", "0,0,1,1", "60,0,11,3"):
        r = import_map(tmp_path, m, s, 2, "--crop", crop)
        assert r.returncode == 2, (crop, r.stderr)


def test_help_describes_the_command():
    r = tool("import-movingai", "--help")
    assert r.returncode == 0 and "--agents K" in r.stdout and "--crop X0,Y0,W,H" in r.stdout
    r = tool("--help")
    assert r.returncode == 0 and "import-movingai" in r.stdout


# ---- maps/multi -------------------------------------------------------------------

MULTI_MAPS = {"cross3_9x9": 3, "cross4_9x9": 4, "swap4_16x16": 4, "doorway3": 3,
              # the other maps of section 8's families (paper/gridmaps.py, SWAP_FAMILIES)
              "cross2_9x9": 2, "swap2_16x16": 2, "swap3_16x16": 3}


def test_maps_multi_holds_the_maps_named_here():
    assert sorted(p.stem for p in MULTI.glob("*.map")) == sorted(MULTI_MAPS)


@pytest.mark.parametrize("name", sorted(MULTI_MAPS))
def test_a_multi_robot_map_is_well_formed(name):
    text = (MULTI / f"{name}.map").read_text()
    lines = text.splitlines()
    assert lines[0].startswith(f"; {name}.map - ") and "Legend" in text
    grid = grid_of(text)
    first = next(i for i, line in enumerate(lines) if line and not line.startswith(";"))
    assert lines[first:] == grid, "one grid, not split by comments or blank lines"
    width = len(grid[0])
    assert all(len(row) == width for row in grid) and width <= 64 and len(grid) <= 64
    size = re.search(r"_(\d+)x(\d+)$", name)
    assert size is None or (int(size[1]), int(size[2])) == (width, len(grid)), "the name's size is the grid's"
    assert set("".join(grid)) <= set(".#ABCDabcd")
    n = MULTI_MAPS[name]
    found = letters(grid)
    assert sorted(found) == sorted(STARTS[:n] + GOALS[:n]) and all(len(v) == 1 for v in found.values())
    free = {(x, y) for y, row in enumerate(grid) for x, c in enumerate(row) if c != "#"}
    paths = []
    for i in range(n):
        start, goal = found[STARTS[i]][0], found[GOALS[i]][0]
        from_start, from_goal = bfs(grid, start), bfs(grid, goal)
        assert set(from_start) == free, f"robot {i} cannot reach every free cell"
        d = from_start[goal]
        paths.append({c for c in free if from_start[c] + from_goal[c] == d})  # the cells of its shortest paths
    for i in range(n):
        for j in range(i + 1, n):
            assert paths[i] & paths[j], f"robots {i} and {j}: their shortest paths never meet"
    c_parser_reads(MULTI / f"{name}.map", n)
