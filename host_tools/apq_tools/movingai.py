"""Import of a MovingAI benchmark map and scenario (Sturtevant, "Benchmarks for
Grid-Based Pathfinding", IEEE TCIAIG 4(2), 2012; movingai.com/benchmarks/mapf)
into the project's map format, with the first K agents of the scenario as
robots 0..K-1:

  python -m apq_tools import-movingai MAP.map SCEN.scen --agents K -o OUT.map [--crop X0,Y0,W,H]

MovingAI's .map: the lines `type octile`, `height H`, `width W`, `map`, then
H rows of W cells ('.' and 'G' free; '@', 'O', 'T', 'S', 'W' blocked). Its
.scen: `version 1` (or 1.0), then one agent a line, tab-separated: bucket,
map name, map width, map height, start x, start y, goal x, goal y, optimal
length (x the column, y the row from the top, both from 0).

Our format (sim/sim_map.h): '.' free, '#' wall, starts 'A'..'D' and goals
'a'..'d' of robots 0..3, ';' comment lines. The output names its sources by
file name only, so the same inputs give the same bytes (the map's hash)
wherever they are imported. Every refusal is a ToolError with exit status 2
naming the file and line (and the map's row and column); this module needs
nothing but the standard library, so it runs before `make build`."""
from __future__ import annotations

import argparse
import re
import sys
from collections import deque
from dataclasses import dataclass
from pathlib import Path

from .repo import ToolError

MIN_AGENTS, MAX_AGENTS = 2, 4  # a map has 2..4 robots (APQ_MAX_ROBOTS, firmware/apq_types.h)
MAX_SIDE = 64  # SIM_MAP_MAX_SIDE, sim/sim_map.h: the C parser's widest and tallest grid
FREE, BLOCKED = ".G", "@OTSW"
STARTS, GOALS = "ABCD", "abcd"
CREDIT = ('; Source: the MovingAI benchmarks, N. Sturtevant, "Benchmarks for Grid-Based Pathfinding",',
          "; IEEE Transactions on Computational Intelligence and AI in Games 4(2), 2012;",
          "; movingai.com/benchmarks/mapf")
MAP_NAME = re.compile(r"[A-Za-z0-9_.-]+")  # the Makefile's MAP_NAME_RE: a map's name names build/maps/<name>/


class ImportRefused(ToolError):
    """A bad input or option: exit status 2, like every bad map of the project."""
    exit_code = 2


@dataclass
class Grid:
    path: Path
    width: int
    height: int
    rows: list[str]       # MovingAI characters, rows[y][x]
    row_lines: list[int]  # the 1-based line of the file each row is on

    def where(self, x: int, y: int) -> str:
        """The cell as file:line:column (1-based, as the C parser says it) and as MovingAI's x, y."""
        return f"{self.path.name}:{self.row_lines[y]}:{x + 1} (row y={y}, column x={x})"


@dataclass
class Agent:
    line: int             # 1-based line of the scenario
    start: tuple[int, int]  # (x, y)
    goal: tuple[int, int]
    optimal: str          # the scenario's optimal length, as written (octile, 8-connected)


def _read_lines(path: Path) -> list[str]:
    try:
        text = path.read_text(encoding="ascii")
    except UnicodeDecodeError as e:
        raise ImportRefused(f"{path}: not an ASCII text file (byte {e.start})") from None
    except OSError as e:
        raise ImportRefused(f"{path}: cannot read: {e.strerror}") from None
    return [line.rstrip("\r") for line in text.split("\n")]


def read_map(path: Path) -> Grid:
    """A MovingAI .map; ImportRefused with the line (and column) of whatever is wrong."""
    lines = _read_lines(path)
    while lines and not lines[-1].strip():  # the file's last newline, and any blank lines after the grid
        lines.pop()
    header = {}
    for i, key in enumerate(("type", "height", "width")):
        words = lines[i].split() if i < len(lines) else []
        if len(words) != 2 or words[0] != key:
            raise ImportRefused(f"{path}:{i + 1}: expected the header line `{key} ...` of a MovingAI map "
                                f"(type octile, height H, width W, map), got {lines[i] if i < len(lines) else ''!r}")
        header[key] = words[1]
    if header["type"] != "octile":
        raise ImportRefused(f"{path}:1: map type {header['type']!r}; only `type octile` maps are read")
    for i, key in ((2, "height"), (3, "width")):
        if not header[key].isdigit() or int(header[key]) < 1:
            raise ImportRefused(f"{path}:{i}: {key} {header[key]!r} is not a positive integer")
    height, width = int(header["height"]), int(header["width"])
    if len(lines) < 4 or lines[3].strip() != "map":
        raise ImportRefused(f"{path}:4: expected the line `map` before the grid")
    rows, row_lines = [], []
    for n, line in enumerate(lines[4:], start=5):
        if len(rows) == height:
            raise ImportRefused(f"{path}:{n}: a row after the {height} rows the header gives (height {height})")
        if len(line) != width:
            raise ImportRefused(f"{path}:{n}: row y={len(rows)} is {len(line)} cells wide, the header says width "
                                f"{width}")
        for x, c in enumerate(line):
            if c not in FREE and c not in BLOCKED:
                raise ImportRefused(f"{path}:{n}:{x + 1}: unexpected {c!r} at row y={len(rows)}, column x={x}; "
                                    f"a MovingAI map has {' '.join(FREE)} (free) and {' '.join(BLOCKED)} (blocked)")
        rows.append(line)
        row_lines.append(n)
    if len(rows) < height:
        raise ImportRefused(f"{path}:{len(lines)}: {len(rows)} rows, the header says height {height}")
    return Grid(path, width, height, rows, row_lines)


def read_scen(path: Path, grid: Grid, k: int) -> list[Agent]:
    """The first k agents of a MovingAI .scen, each checked against grid: its
    line well formed, the map's size, start and goal on free cells in range.
    Lines after the k-th are not read: a scenario of hundreds of agents may
    be cut short."""
    lines = _read_lines(path)
    if not lines or not re.fullmatch(r"version\s+1(\.0)?\s*", lines[0]):
        raise ImportRefused(f"{path}:1: expected `version 1` (a MovingAI scenario), got "
                            f"{(lines[0] if lines else '')!r}")
    agents: list[Agent] = []
    for n, line in enumerate(lines[1:], start=2):
        if len(agents) == k:
            break
        if not line.strip():
            continue
        f = line.split("\t")
        if len(f) != 9:
            raise ImportRefused(f"{path}:{n}: {len(f)} tab-separated fields, a scenario line has 9 (bucket, map, "
                                f"width, height, start x, start y, goal x, goal y, optimal length): {line!r}")
        if not all(v.isdigit() for v in f[2:8]):
            raise ImportRefused(f"{path}:{n}: width, height, start x, start y, goal x and goal y must be "
                                f"non-negative integers: {line!r}")
        try:
            float(f[8])
        except ValueError:
            raise ImportRefused(f"{path}:{n}: optimal length {f[8]!r} is not a number") from None
        w, h, sx, sy, gx, gy = map(int, f[2:8])
        if (w, h) != (grid.width, grid.height):
            raise ImportRefused(f"{path}:{n}: the scenario is for a {w}x{h} map ({f[1]}), {grid.path.name} is "
                                f"{grid.width}x{grid.height}")
        agent = Agent(n, (sx, sy), (gx, gy), f[8])
        for what, (x, y) in (("start", agent.start), ("goal", agent.goal)):
            if not (x < grid.width and y < grid.height):
                raise ImportRefused(f"{path}:{n}: agent {len(agents)}'s {what} x={x} y={y} is outside the "
                                    f"{grid.width}x{grid.height} map {grid.path.name} (x 0..{grid.width - 1}, "
                                    f"y 0..{grid.height - 1})")
            if grid.rows[y][x] in BLOCKED:
                raise ImportRefused(f"{path}:{n}: agent {len(agents)}'s {what} is blocked: {grid.where(x, y)} is "
                                    f"{grid.rows[y][x]!r}")
        agents.append(agent)
    if len(agents) < k:
        raise ImportRefused(f"{path}: {len(agents)} agents, --agents {k} asks for {k}")
    _check_distinct(path, agents)
    return agents


def _check_distinct(path: Path, agents: list[Agent]) -> None:
    """No cell holds two letters: every start and goal is another cell."""
    seen: dict[tuple[int, int], str] = {}
    for i, a in enumerate(agents):
        for what, cell in (("start", a.start), ("goal", a.goal)):
            if cell in seen:
                raise ImportRefused(f"{path}:{a.line}: agent {i}'s {what} x={cell[0]} y={cell[1]} is also "
                                    f"{seen[cell]}; a cell holds one start or goal")
            seen[cell] = f"agent {i}'s {what} (line {a.line})"


def parse_crop(text: str) -> tuple[int, int, int, int]:
    """--crop X0,Y0,W,H: the columns X0..X0+W-1 and rows Y0..Y0+H-1."""
    parts = text.split(",")
    if len(parts) != 4 or not all(p.strip().isdigit() for p in parts):
        raise argparse.ArgumentTypeError(f"expected X0,Y0,W,H (four non-negative integers), got {text!r}")
    x0, y0, w, h = (int(p) for p in parts)
    if not (1 <= w <= MAX_SIDE and 1 <= h <= MAX_SIDE) or w * h < 4:
        raise argparse.ArgumentTypeError(f"crop {w}x{h}: W and H must be 1..{MAX_SIDE} with W*H >= 4 cells")
    return x0, y0, w, h


def _agents(text: str) -> int:
    if not text.isdigit() or not MIN_AGENTS <= int(text) <= MAX_AGENTS:
        raise argparse.ArgumentTypeError(f"--agents is {MIN_AGENTS}..{MAX_AGENTS} (the robots of a map), got {text!r}")
    return int(text)


def _reachable(cells: list[list[str]], start: tuple[int, int], goal: tuple[int, int]) -> bool:
    h, w = len(cells), len(cells[0])
    todo, seen = deque([start]), {start}
    while todo:
        x, y = todo.popleft()
        if (x, y) == goal:
            return True
        for nx, ny in ((x, y - 1), (x, y + 1), (x - 1, y), (x + 1, y)):
            if 0 <= nx < w and 0 <= ny < h and cells[ny][nx] != "#" and (nx, ny) not in seen:
                seen.add((nx, ny))
                todo.append((nx, ny))
    return False


def convert(map_path: Path, scen_path: Path, k: int, out_name: str,
            crop: tuple[int, int, int, int] | None = None) -> str:
    """The text of our map: the first k agents of the scenario on the map (or
    its crop). ImportRefused for anything the C parser or a robot could not use."""
    if not MIN_AGENTS <= k <= MAX_AGENTS:
        raise ImportRefused(f"--agents {k}: a map has {MIN_AGENTS}..{MAX_AGENTS} robots")
    grid = read_map(map_path)
    if crop is None:
        if grid.width > MAX_SIDE or grid.height > MAX_SIDE:
            raise ImportRefused(f"{map_path}: the map is {grid.width}x{grid.height}, larger than the {MAX_SIDE}x"
                                f"{MAX_SIDE} a map may be (SIM_MAP_MAX_SIDE, sim/sim_map.h): import a part of it "
                                f"with --crop X0,Y0,W,H")
        crop = (0, 0, grid.width, grid.height)
    x0, y0, w, h = crop
    if x0 + w > grid.width or y0 + h > grid.height:
        raise ImportRefused(f"--crop {x0},{y0},{w},{h}: columns {x0}..{x0 + w - 1}, rows {y0}..{y0 + h - 1} are not "
                            f"all inside the {grid.width}x{grid.height} map {map_path.name}")
    agents = read_scen(scen_path, grid, k)
    cells = [["." if c in FREE else "#" for c in grid.rows[y][x0:x0 + w]] for y in range(y0, y0 + h)]
    for i, a in enumerate(agents):
        for what, (x, y) in (("start", a.start), ("goal", a.goal)):
            if not (x0 <= x < x0 + w and y0 <= y < y0 + h):
                raise ImportRefused(f"{scen_path}:{a.line}: agent {i}'s {what} x={x} y={y} ({grid.where(x, y)}) is "
                                    f"outside --crop {x0},{y0},{w},{h}")
        (sx, sy), (gx, gy) = a.start, a.goal
        cells[sy - y0][sx - x0] = STARTS[i]
        cells[gy - y0][gx - x0] = GOALS[i]
    for i, a in enumerate(agents):
        s, g = (a.start[0] - x0, a.start[1] - y0), (a.goal[0] - x0, a.goal[1] - y0)
        if not _reachable(cells, s, g):
            raise ImportRefused(f"{scen_path}:{a.line}: agent {i}'s goal x={a.goal[0]} y={a.goal[1]} cannot be "
                                f"reached from its start x={a.start[0]} y={a.start[1]} on the "
                                f"{'crop' if (w, h) != (grid.width, grid.height) else 'map'} (4-connected moves)")
    lines = [f"; {out_name} - imported from the MovingAI benchmarks by `python -m apq_tools import-movingai`:",
             f"; map {map_path.name} ({grid.width}x{grid.height}), scenario {scen_path.name}, its first {k} agents "
             f"(lines {', '.join(str(a.line) for a in agents)}) as robots 0..{k - 1}."]
    if (w, h) != (grid.width, grid.height):
        lines.append(f"; Cropped: columns x={x0}..{x0 + w - 1}, rows y={y0}..{y0 + h - 1} of the map "
                     f"(--crop {x0},{y0},{w},{h}).")
    for i, a in enumerate(agents):
        lines.append(f"; robot {i} ({STARTS[i]} -> {GOALS[i]}): scenario line {a.line}, start x={a.start[0]} "
                     f"y={a.start[1]}, goal x={a.goal[0]} y={a.goal[1]}, optimal length {a.optimal} (octile)")
    lines += [*CREDIT,
              f"; Legend: . free  # wall (MovingAI {BLOCKED})  {STARTS[:k]} starts  {GOALS[:k]} goals. "
              f"Top line is north."]
    lines += ["".join(row) for row in cells]
    return "\n".join(lines) + "\n"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("map", type=Path, metavar="MAP.map", help="a MovingAI map (type octile)")
    p.add_argument("scen", type=Path, metavar="SCEN.scen", help="a MovingAI scenario of that map (version 1)")
    p.add_argument("--agents", "-k", type=_agents, required=True, metavar="K",
                   help=f"take the scenario's first K agents as robots 0..K-1 ({MIN_AGENTS}..{MAX_AGENTS})")
    p.add_argument("-o", "--out", type=Path, required=True, metavar="OUT.map",
                   help="the map file to write (its name, without .map, is the map's name: A-Z a-z 0-9 _ . -)")
    p.add_argument("--crop", type=parse_crop, default=None, metavar="X0,Y0,W,H",
                   help=f"import only columns X0..X0+W-1 and rows Y0..Y0+H-1 (MovingAI's x and y, from 0); needed "
                        f"for maps larger than {MAX_SIDE}x{MAX_SIDE}")


DESCRIPTION = ("Convert a MovingAI benchmark map and scenario (movingai.com/benchmarks/mapf) into a map of this\n"
               "project: the scenario's first K agents become robots 0..K-1, starts A-D and goals a-d; '.' and\n"
               "'G' are free, '@', 'O', 'T', 'S' and 'W' walls. The output's comment lines name the source files,\n"
               "the scenario lines used and the benchmark's credit.")
EPILOG = ("Refused, with the file, line and (for a cell) the map's row and column: a malformed map or\n"
          "scenario line, a map/scenario size mismatch, a start or goal that is blocked, out of range or on\n"
          "another agent's start or goal, a goal its start cannot reach, a map over 64x64 without --crop.\n"
          "Exit status: 0 written, 2 refused or bad options.")


def run(args: argparse.Namespace) -> int:
    out: Path = args.out
    name = out.name[:-len(".map")] if out.name.endswith(".map") else ""
    if not name or not MAP_NAME.fullmatch(name):
        raise ImportRefused(f"-o {out}: a map file's name is NAME.map with NAME of A-Z a-z 0-9 _ . - "
                            f"(it names build/maps/NAME/)")
    text = convert(args.map, args.scen, args.agents, out.name, args.crop)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    print(f"{out}: {args.agents} robots from {args.scen.name} on {args.map.name}", file=sys.stderr)
    return 0


def main(argv: list[str]) -> int:
    """`python -m apq_tools import-movingai ...` without the parameter table (no build needed)."""
    p = argparse.ArgumentParser(prog="python -m apq_tools import-movingai", description=DESCRIPTION, epilog=EPILOG,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    add_arguments(p)
    args = p.parse_args(argv)
    try:
        return run(args)
    except ToolError as e:
        print(f"apq_tools import-movingai: error: {e}", file=sys.stderr)
        return e.exit_code
