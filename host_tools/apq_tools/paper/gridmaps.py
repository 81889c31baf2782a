"""The maps of `make paper`: reading them for the figures, and writing the
generated ones (run once; the .map files are committed as inputs).

  python -m apq_tools.paper maps [--check]

writes maps/<N>x<N>.map for the scale sides that are not shipped (9, 15,
31, 63: the 3x3 start/goal block of 5x5.map in the centre of an open N x N
grid), the two mistiming maps of the paper's Fig. 2 and the four maps where
the robots must coordinate (maps/coord_*.map: their solo paths conflict), and
the families of section 8 ("More robots", maps/multi/): 2, 3 and 4 robots
swapping sides around a central block on one grid. With --check it writes
nothing and fails if a file differs from what it would write (the shipped
5x5.map, 23x23.map and the hand-written maps/multi/ maps of a family are
compared grid for grid).

A map is found by name in maps/, maps/multi/ or, for a MovingAI import
(<map>-k<K>), build/movingai/, imported there when missing
(`make movingai-maps` writes the same files)."""
from __future__ import annotations

import textwrap
from dataclasses import dataclass
from pathlib import Path

LEGEND = "; Legend: . free  # wall  A/B starts  a/b goals. Top line is north."
SCALE_SIDES = (5, 9, 15, 23, 31, 63)
SHIPPED = {5: "5x5", 23: "23x23"}
MISTIME_OPEN = "5x5_mistime_open"
MISTIME_WALL = "5x5_mistime_wall"

# Fig. 2 (a): the 5x5 grid with no wall. Every cell one move from a goal on
# a shortest path has four free neighbours, so a robot there cannot stay put.
_MISTIME_OPEN_GRID = [".....", ".b.a.", ".....", ".A.B.", "....."]
# Fig. 2 (b): the same grid with walls beside both goals and above the cell
# between them: every cell one move from a goal on a shortest path, (1,2),
# (2,1) and (3,2), has a wall next to it, so the robot ahead can bump it
# (stay one step) to wait for the other.
_MISTIME_WALL_GRID = ["..#..", "#b.a#", "#...#", ".A.B.", "....."]

# The maps where the solo paths conflict (section 7 of RESULTS.md): name -> (what the comment says, grid).
# Small on purpose: the stochastic verdict evaluates the learned policy exactly over its joint states.
COORDINATION = {
    "coord_bay": (["a one-cell corridor, 9 long, with one passing bay above its middle; the",
                   "robots start at opposite ends, each with its goal beyond the other's start.",
                   "One must yield into the bay while the other passes."],
                  ["####.####", "bA.....Ba"]),
    "coord_doorway": (["two rooms joined by a one-cell doorway that both robots must pass, in",
                       "opposite directions (the README's maps/examples/doorway.map): one waits."],
                      ["A...b", "##.##", "B...a"]),
    "coord_gap": (["a one-cell corridor, 11 long, whose middle widens into a passing gap of",
                   "two lanes, five cells long; the robots start at opposite ends, each with its",
                   "goal beyond the other's start. One steps aside into the gap's second lane."],
                  ["###.....###", "bA.......Ba"]),
    "coord_cross": (["an obstacle field the robots cross diagonally (A to a, B to b): the only",
                     "way from the west half to the east half is the middle row between two",
                     "wall columns, which every shortest path of both robots enters at the same",
                     "step; the dead ends between the walls are places to wait."],
                    ["A.#.#.b", "..#.#..", ".......", "..#.#..", "B.#.#.a"]),
}


@dataclass
class GridMap:
    name: str
    width: int
    height: int
    walls: set            # {(x, y)}
    start: list           # [(x, y) robot 0, (x, y) robot 1, ...]: 2 to 4 robots
    goal: list

    def free_cells(self) -> int:
        return self.width * self.height - len(self.walls)

    def states_total(self) -> int:
        """Joint states: the robots on distinct free cells (f (f - 1) ... for N robots)."""
        f, total = self.free_cells(), 1
        for k in range(len(self.start)):
            total *= f - k
        return total

    def dense_agent_bytes(self, q_bytes: int = 4) -> int:
        """A dense-store robot's learning state: APQ_AGENT_BYTES of firmware/apq_types.h, a row of
        4 x 4 Q values and a history (3 bytes) for each of the (W*H)^2 joint states, and 128 bytes
        (the Makefile's HOST_RAM_BUDGET check and apq_romgen --info compute the same)."""
        states = (self.width * self.height) ** 2
        return states * (16 * q_bytes + 3) + 128

    def cell_xy(self, cell: int) -> tuple[int, int]:
        return cell % self.width, cell // self.width

    def is_free(self, x: int, y: int) -> bool:
        return 0 <= x < self.width and 0 <= y < self.height and (x, y) not in self.walls


def parse_map(text: str, name: str) -> GridMap:
    """The format of sim/sim_map.h (';' comment lines, '.#' and the robots' 'AaBbCcDd' cells)."""
    rows = [line.rstrip("\r") for line in text.splitlines()]
    rows = [r for r in rows if r and not r.startswith(";")]
    if not rows or len({len(r) for r in rows}) != 1:
        raise ValueError(f"{name}: rows missing or of different widths")
    walls, start, goal = set(), [None] * 4, [None] * 4
    for y, row in enumerate(rows):
        for x, ch in enumerate(row):
            if ch == "#":
                walls.add((x, y))
            elif ch in "ABCD":
                start["ABCD".index(ch)] = (x, y)
            elif ch in "abcd":
                goal["abcd".index(ch)] = (x, y)
            elif ch != ".":
                raise ValueError(f"{name}:{y + 1}:{x + 1}: unexpected {ch!r}")
    n = 2 + sum(1 for k in (2, 3) if start[k] is not None or goal[k] is not None)
    start, goal = start[:n], goal[:n]
    if None in start or None in goal:
        raise ValueError(f"{name}: starts or goals missing")
    return GridMap(name, len(rows[0]), len(rows), walls, start[:n], goal[:n])


def load_map(repo: Path, name: str) -> GridMap:
    return parse_map(map_path(repo, name).read_text(), name)


# MovingAI imports (maps/movingai/<map>.map with its scenario's first K agents): <map>-k<K>
MOVINGAI_DIR = "build/movingai"


def map_path(repo: Path, name: str) -> Path:
    """The file of a map by name: maps/, maps/multi/, or a MovingAI import in build/movingai/ (imported
    there, as `make movingai-maps` does, when missing)."""
    for folder in ("maps", "maps/multi"):
        path = repo / folder / f"{name}.map"
        if path.is_file():
            return path
    base, _, k = name.rpartition("-k")
    src = repo / "maps" / "movingai" / f"{base}.map"
    if base and k.isdigit() and src.is_file():
        path = repo / MOVINGAI_DIR / f"{name}.map"
        if not path.is_file():
            from .. import movingai
            text = movingai.convert(src, src.with_name(f"{base}-random-1.scen"), int(k), path.name)
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(f".tmp{id(text)}")
            tmp.write_text(text)
            tmp.replace(path)
        return path
    raise ValueError(f"no map {name} in maps/, maps/multi/ or maps/movingai/")


# ---- the "More robots" families (section 8): N = 2, 3, 4 on the same layout ------------------------------------
# side -> (block side, name pattern). Robot 0 (A) goes west to east, 1 (B) east to west, 2 (C) north to south,
# 3 (D) south to north, each one cell in from the border and ending on the far side of the central block, its
# far column or row: every shortest path goes around the block, so any two robots' shortest paths share cells.
# The 3- and 4-robot 9x9 and the 4-robot 16x16 maps were written by hand first (their comments are kept).
SWAP_FAMILIES = {9: (3, "cross{n}_9x9"), 16: (4, "swap{n}_16x16")}
SWAP_HANDWRITTEN = ("cross3_9x9", "cross4_9x9", "swap4_16x16")


def swap_grid(side: int, block: int, n: int) -> list[str]:
    if not 2 <= n <= 4 or side < block + 6:
        raise ValueError("2 to 4 robots, and a side of at least the block + 6")
    x0 = (side - block) // 2
    x1 = x0 + block - 1
    rows = [["."] * side for _ in range(side)]
    for y in range(x0, x1 + 1):
        for x in range(x0, x1 + 1):
            rows[y][x] = "#"
    far = side - 2
    cells = [("A", (1, x1)), ("a", (far, x0)), ("B", (far, x1)), ("b", (1, x0)),
             ("C", (x0, 1)), ("c", (x1, far)), ("D", (x0, far)), ("d", (x1, 1))]
    for ch, (x, y) in cells[:2 * n]:
        rows[y][x] = ch
    return ["".join(r) for r in rows]


def swap_map_text(side: int, n: int) -> str:
    block, pattern = SWAP_FAMILIES[side]
    dirs = ["robot 0 (A) goes west to east", "robot 1 (B) east to west", "robot 2 (C) north to south",
            "robot 3 (D) south to north"][:n]
    return "\n".join([
        f"; {pattern.format(n=n)}.map - {n} robots swapping sides around a central {block}x{block} block, the",
        f"; {n}-robot map of the {side}x{side} family of `make paper` section 8 (generated by",
        "; host_tools/apq_tools/paper/gridmaps.py; the same layout for 2, 3 and 4 robots):",
        *textwrap.wrap(f"{', '.join(dirs)}, each ending on the far side of the block: every shortest path "
                       "goes around it, so the robots' paths cross.", 78, initial_indent="; ",
                       subsequent_indent="; "),
        "; Legend: . free  # wall  A-D starts  a-d goals. Top line is north.",
        *swap_grid(side, block, n), ""])


def swap_maps() -> dict[str, tuple[int, int]]:
    """name -> (side, robots) of every family map."""
    return {pattern.format(n=n): (side, n) for side, (_, pattern) in SWAP_FAMILIES.items() for n in (2, 3, 4)}


def grid_rows(text: str) -> list[str]:
    return [r for r in text.splitlines() if r and not r.startswith(";")]


def scale_grid(side: int) -> list[str]:
    """The 5x5 block (b . a / . . . / A . B) centred in an open side x side grid."""
    if side < 5 or side % 2 == 0:
        raise ValueError("the side must be odd and at least 5")
    c = side // 2
    rows = [["."] * side for _ in range(side)]
    rows[c - 1][c - 1], rows[c - 1][c + 1] = "b", "a"
    rows[c + 1][c - 1], rows[c + 1][c + 1] = "A", "B"
    return ["".join(r) for r in rows]


def scale_map_text(side: int) -> str:
    free = side * side
    return "\n".join([
        f"; {side}x{side} two-robot grid world for the scale experiment of `make paper`",
        "; (generated by host_tools/apq_tools/paper/gridmaps.py): the 3x3 start/goal",
        f"; block of 5x5.map in the centre of an open {side}x{side} grid ({free} cells,",
        f"; {free * (free - 1)} joint states).",
        LEGEND,
        *scale_grid(side), ""])


def mistime_map_text(name: str) -> str:
    if name == MISTIME_OPEN:
        head = ["; Mistiming case, no wall near a goal (the paper's Fig. 2 a), generated by",
                "; host_tools/apq_tools/paper/gridmaps.py: the grid of 5x5.map. A robot one",
                "; move from its goal on a shortest path has free cells all round: it cannot",
                "; stay put, so it cannot wait for a robot that fell one step behind."]
        grid = _MISTIME_OPEN_GRID
    elif name == MISTIME_WALL:
        head = ["; Mistiming case, a wall next to a goal (the paper's Fig. 2 b), generated by",
                "; host_tools/apq_tools/paper/gridmaps.py: 5x5.map with walls beside both goals",
                "; and above the cell between them, so every cell one move from a goal on a",
                "; shortest path has a wall next to it: a robot there can bump it to wait."]
        grid = _MISTIME_WALL_GRID
    else:
        raise ValueError(name)
    return "\n".join([*head, LEGEND, *grid, ""])


def coordination_map_text(name: str) -> str:
    about, grid = COORDINATION[name]
    head = [f"; {name}.map - a map where the robots must coordinate (section 7 of `make paper`),",
            "; generated by host_tools/apq_tools/paper/gridmaps.py:", *[f"; {line}" for line in about]]
    return "\n".join([*head, LEGEND, *grid, ""])


def generated_maps() -> dict[str, str]:
    """name -> file text of every map this module owns (not 5x5, 23x23)."""
    out = {f"{s}x{s}": scale_map_text(s) for s in SCALE_SIDES if s not in SHIPPED}
    out.update({name: coordination_map_text(name) for name in COORDINATION})
    out[MISTIME_OPEN] = mistime_map_text(MISTIME_OPEN)
    out[MISTIME_WALL] = mistime_map_text(MISTIME_WALL)
    return out


def check_or_write(repo: Path, write: bool) -> list[str]:
    """Problems found (check) or files written (write)."""
    msgs = []
    for side, name in SHIPPED.items():
        shipped = grid_rows((repo / "maps" / f"{name}.map").read_text())
        if shipped != scale_grid(side):
            msgs.append(f"maps/{name}.map is not the {side}x{side} scale grid")
    for name, (side, n) in swap_maps().items():
        path = repo / "maps" / "multi" / f"{name}.map"
        if name in SWAP_HANDWRITTEN:
            if not path.is_file() or grid_rows(path.read_text()) != swap_grid(side, SWAP_FAMILIES[side][0], n):
                msgs.append(f"maps/multi/{name}.map is not the {n}-robot map of the {side}x{side} family")
        elif write:
            if not path.exists() or path.read_text() != swap_map_text(side, n):
                path.write_text(swap_map_text(side, n))
                msgs.append(f"wrote {path.relative_to(repo)}")
        elif not path.exists() or path.read_text() != swap_map_text(side, n):
            msgs.append(f"maps/multi/{name}.map differs from what gridmaps.py generates")
    for name, text in generated_maps().items():
        path = repo / "maps" / f"{name}.map"
        if write:
            if not path.exists() or path.read_text() != text:
                path.write_text(text)
                msgs.append(f"wrote {path.relative_to(repo)}")
        elif not path.exists() or path.read_text() != text:
            msgs.append(f"maps/{name}.map differs from what gridmaps.py generates")
    return msgs


MOVES = {0: (0, -1), 1: (0, 1), 2: (-1, 0), 3: (1, 0)}  # N S W E, y grows southwards


def distances(m: GridMap, target: tuple[int, int]) -> dict[tuple[int, int], int]:
    """Moves from every free cell to `target` (BFS; the other robot ignored)."""
    dist = {target: 0}
    frontier = [target]
    while frontier:
        nxt = []
        for (x, y) in frontier:
            for dx, dy in MOVES.values():
                c = (x + dx, y + dy)
                if m.is_free(*c) and c not in dist:
                    dist[c] = dist[(x, y)] + 1
                    nxt.append(c)
        frontier = nxt
    return dist


def bump_actions(m: GridMap, cell: tuple[int, int]) -> list[int]:
    """Actions that run into a wall or the border from `cell` (the robot stays)."""
    return [a for a, (dx, dy) in MOVES.items() if not m.is_free(cell[0] + dx, cell[1] + dy)]
