"""Where the tools find the rest of the project: binaries, maps, generated
LCM types and the git commit. Everything is relative to one repository root
so a run is reproducible from a checkout plus `make build`."""
from __future__ import annotations

import importlib
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import lcm

PACKAGE_DIR = Path(__file__).resolve().parent
DEFAULT_REPO = PACKAGE_DIR.parents[1]


class ToolError(Exception):
    """A failure the user can act on; printed as one line, never a traceback."""
    exit_code = 1


class SetupError(ToolError):
    """A setup the command refuses before it starts anything (exit 2, like a bad option)."""
    exit_code = 2


def sim_binary(repo: Path) -> Path:
    return repo / "build" / "bin" / "apq_sim"


STORES = ("dense", "sparse")


def robot_binary(repo: Path, map_name: str, store: str = "dense") -> Path:
    """The robots' maps are compiled in, so there is one binary per map (and Q
    store: build/maps-sparse/<map>/ with the sparse one, firmware/qstore.mk)."""
    return repo / "build" / ("maps-sparse" if store == "sparse" else "maps") / map_name / "apq_robot"


def map_file(repo: Path, map_name: str) -> Path:
    """maps/<name>.map, or maps/multi/<name>.map (the maps of 3 and 4 robots, which the Makefile knows by
    name too) when only that one exists."""
    own, multi = repo / "maps" / f"{map_name}.map", repo / "maps" / "multi" / f"{map_name}.map"
    return multi if not own.exists() and multi.exists() else own


# A map's name is its file name without .map: it names build/maps/<name>/
# (the Makefile accepts the same characters).
MAP_NAME = re.compile(r"[A-Za-z0-9_.-]+")


def is_map_path(text: str) -> bool:
    """--map / MAP=: a path when it has a / or ends in .map, else a name in maps/."""
    return "/" in text or text.endswith(".map")


def resolve_map(repo: Path, text: str) -> tuple[str, Path]:
    """(name, file) of --map TEXT: a name in maps/ (or maps/multi/) or the path of a .map file
    anywhere. A file elsewhere may not take the name of one in maps/: that
    name's robot, build/maps/<name>/, is built from maps/<name>.map."""
    if not is_map_path(text):
        return text, map_file(repo, text)
    path = Path(text).resolve()
    name = path.name[:-len(".map")]
    own = map_file(repo, name)
    if own.exists() and own.resolve() != path:
        raise ToolError(f"{text}: maps/{name}.map has the same name, and build/maps/{name}/ is built from it; "
                        f"rename your map file")
    return name, path


def fnv1a32(data: bytes) -> int:
    """FNV-1a 32-bit, fnv1a32_bytes of firmware/fnv1a.h: the map hash the
    simulator and the robots compare and every message carries
    (tests/python/test_facts.py checks the two against each other)."""
    h = 0x811C9DC5
    for byte in data:
        h = ((h ^ byte) * 0x01000193) & 0xFFFFFFFF
    return h


def fnv1a64(data: bytes) -> int:
    """FNV-1a 64-bit, fnv1a64_bytes of firmware/fnv1a.h (the checkpoint's
    check; sim-run's run ids)."""
    h = 0xCBF29CE484222325
    for byte in data:
        h = ((h ^ byte) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def rom_dir(repo: Path, map_name: str) -> Path:
    """Where a map's ROM is built (apq_romgen), for the dense and sparse robots alike."""
    return repo / "build" / "maps" / map_name


def batch_binary(repo: Path, map_name: str, store: str = "dense") -> Path:
    """The batch runner built next to the robot, from the same ROM."""
    return robot_binary(repo, map_name, store).with_name("apq_batch")


@dataclass(frozen=True)
class RomValues:
    """What a map's robots' ROM was built for, as `apq_batch --rom-values` prints it."""
    map: str
    map_hash: int
    values: dict  # "<summary key>_q16" -> the Q16.16 integer, e.g. "gamma_q16" -> 62259

    def q16_of(self, summary_key: str) -> int:
        try:
            return self.values[f"{summary_key}_q16"]
        except KeyError:
            raise ToolError(f"apq_batch --rom-values does not tell the ROM's {summary_key}") from None


ROM_VALUES_KEYS = ("map", "map_hash", "gamma_q16", "success_q16", "reward_step_q16")


def rom_values(binary: Path, fix: str) -> RomValues:
    """Ask the build what a map's robots were built for: their batch runner
    `binary` (batch_binary: the same ROM and map) prints it with
    --rom-values. A ToolError, ending in `fix` (what to run), when it cannot."""
    try:
        out = subprocess.run([str(binary), "--rom-values"], capture_output=True, text=True, timeout=30, check=False)
    except (OSError, subprocess.SubprocessError) as e:
        raise ToolError(f"cannot ask {binary} what the robots' ROM was built for: {e}") from None
    if out.returncode != 0:
        last = out.stderr.strip().splitlines()[-1:] or ["no message"]
        raise ToolError(f"{binary} --rom-values exited with code {out.returncode} ({last[0]}); {fix}")
    fields = dict(word.partition("=")[::2] for word in out.stdout.split())
    try:
        if set(fields) != set(ROM_VALUES_KEYS):
            raise ValueError("other keys")
        return RomValues(map=fields["map"], map_hash=int(fields["map_hash"], 16),
                         values={k: int(fields[k]) for k in ROM_VALUES_KEYS[2:]})
    except ValueError:
        raise ToolError(f"{binary} --rom-values printed {out.stdout.strip()!r}, not the line "
                        f"{' '.join(k + '=...' for k in ROM_VALUES_KEYS)}; {fix}") from None


def logger_binary() -> Path:
    """The native lcm-logger shipped in the lcm wheel.

    .venv/bin/lcm-logger is a Python shim that runs this binary with
    subprocess.call: a SIGINT to the shim makes it SIGKILL the real logger
    0.25 s later, which can lose the unflushed tail of the log. Running the
    binary itself lets SIGINT reach the process that owns the file."""
    return Path(lcm.__file__).resolve().parent.parent / "bin" / "lcm-logger"


def import_types(repo: Path) -> ModuleType:
    """Import the lcm-gen Python package `apq` generated by `make build`."""
    gen = repo / "build" / "lcmtypes" / "python"
    if not (gen / "apq" / "__init__.py").is_file():
        raise ToolError(f"generated LCM types not found in {gen}; run `make build` first")
    if str(gen) not in sys.path:
        sys.path.insert(0, str(gen))
    return importlib.import_module("apq")


def max_robots(types: ModuleType | None = None) -> int:
    """The most robots a map may have, APQ_MAX_ROBOTS of firmware/apq_types.h:
    the MAX_ROBOTS constant of the generated LCM types (`types`, by default
    this checkout's), the size of every per-robot array of the messages. How
    many of a run's entries count is the records' num_robots (the map's)."""
    return (types if types is not None else import_types(DEFAULT_REPO)).step_t.MAX_ROBOTS


MAP_STARTS = "ABCD"  # robot k's start; its goal is the lower-case letter (sim/sim_map.h)


def map_robots(text: str) -> int:
    """The robot count of a map file's text: how many of the starts A, B, C, D
    it has (sim/sim_map.h; the simulator refuses a map whose letters are not
    A B, A B C or A B C D, each once with its goal)."""
    grid = "".join(line for line in text.splitlines() if not line.startswith(";"))
    return sum(1 for letter in MAP_STARTS if letter in grid)


def git_commit(repo: Path) -> str | None:
    """HEAD of the repository, or None outside a git checkout."""
    try:
        out = subprocess.run(["git", "-C", str(repo), "rev-parse", "HEAD"], capture_output=True, text=True,
                             timeout=10, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    commit = out.stdout.strip()
    return commit if out.returncode == 0 and commit else None


def load_c_library(path: str, built_by: str):
    """A shared library of ours (the world, a map's policy) by ctypes, or
    FileNotFoundError saying which make target builds it."""
    import ctypes
    if not Path(path).exists():
        raise FileNotFoundError(f"{path} not found: {built_by}")
    return ctypes.CDLL(path)
