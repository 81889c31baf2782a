"""The layers of the C code, and which may include which.

A layer is a folder; a file may include headers of its own folder and of
the folders its row below names, and nothing else. The rows go from the
bottom up: nothing includes a row above its own, so the firmware core links
into a microcontroller image without the simulator, and the simulator's world
into a sweep without LCM. The Makefile compiles each folder with just these
include paths (LAYER_INC_*), so a reach upward fails to build; this test says
which include it is, in words.

Generated headers belong to pseudo-layers: "map" (build/maps/<map>/: the
map's configuration and ROM, written by tools/apq_romgen), "lcm" (the C
types lcm-gen writes from lcmtypes/), "vectors" (tests/vectors/: the core's
recorded test vectors).
"""
from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.sanitize_skip(reason="Python only (reads the sources' includes)")

REPO = Path(__file__).resolve().parents[2]

# folder -> the folders (and pseudo-layers) its files may include, bottom up.
LAYERS: dict[str, tuple[str, ...]] = {
    "firmware": ("firmware", "map"),
    "firmware/arm": ("firmware", "firmware/arm", "map", "vectors"),
    "sim": ("firmware", "sim"),
    "proc": ("firmware", "sim", "proc"),
    "sim/main": ("firmware", "sim", "proc", "sim/main", "lcm", "map"),
    "firmware/host": ("firmware", "sim", "proc", "firmware/host", "lcm", "map"),
    "tools": ("firmware", "sim", "proc", "tools", "map", "vectors"),
}
# Headers generated into build/: which pseudo-layer each is.
GENERATED = {
    "apq_map_config.h": "map",
    "apq_rom.h": "map",
    "vec_set.inc": "vectors",
}
LCM_TYPE = re.compile(r"apq_[a-z_]+_t\.h$")
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)


def header_homes() -> dict[str, str]:
    """Each header name of a layer folder -> that folder (names are unique)."""
    homes: dict[str, str] = {}
    for layer in LAYERS:
        for h in sorted((REPO / layer).glob("*.h")) + sorted((REPO / layer).glob("*.inc")):
            assert h.name not in homes, f"{h.name} is in both {homes[h.name]}/ and {layer}/: the include paths cannot tell them apart"
            homes[h.name] = layer
    return homes


def home_of(name: str, homes: dict[str, str]) -> str | None:
    if name in homes:
        return homes[name]
    if name in GENERATED:
        return GENERATED[name]
    if LCM_TYPE.search(name) and (REPO / "lcmtypes" / (name[:-2] + ".lcm")).exists():
        return "lcm"
    return None


def layer_violations() -> list[str]:
    homes = header_homes()
    bad = []
    for layer, allowed in LAYERS.items():
        for src in sorted((REPO / layer).glob("*.[ch]")):
            for name in INCLUDE.findall(src.read_text()):
                home = home_of(name, homes)
                rel = src.relative_to(REPO)
                if home is None:
                    bad.append(f"{rel}: includes \"{name}\", which is in no layer folder")
                elif home not in allowed:
                    bad.append(f"{rel}: includes \"{name}\" of {home}/, a layer {layer}/ may not reach "
                               f"(it may include: {', '.join(allowed)})")
    return bad


def test_every_c_file_is_in_a_layer():
    """No C source outside the layer folders, bench/ and tests/ (their harnesses may include anything)."""
    free = ("bench", "tests", "build", ".venv", "runs")
    layered = set(LAYERS)
    stray = []
    for src in REPO.rglob("*.[ch]"):
        rel = src.relative_to(REPO)
        if rel.parts[0] in free or rel.parts[0].startswith("."):
            continue
        if str(rel.parent) not in layered:
            stray.append(str(rel))
    assert not stray, f"C files in no layer of tests/python/test_layers.py: {stray}"


def test_includes_go_only_down():
    bad = layer_violations()
    assert not bad, "\n".join(bad)


def test_the_rows_have_no_cycle():
    """The table itself: following 'may include' never comes back to a layer."""
    def reach(layer: str, seen: tuple[str, ...]) -> None:
        for below in LAYERS.get(layer, ()):
            if below == layer or below not in LAYERS:
                continue
            assert below not in seen, f"cycle: {' -> '.join(seen + (below,))}"
            reach(below, seen + (below,))
    for layer in LAYERS:
        reach(layer, (layer,))


def test_the_checker_sees_a_reach_upward(tmp_path, monkeypatch):
    """A core file that includes a simulator header is named (the check can fail)."""
    fake = tmp_path / "repo"
    (fake / "firmware").mkdir(parents=True)
    (fake / "sim").mkdir()
    (fake / "lcmtypes").mkdir()
    (fake / "firmware" / "apq.h").write_text("")
    (fake / "sim" / "sim_world.h").write_text('#include "apq.h"\n')
    (fake / "firmware" / "apq.c").write_text('#include "apq.h"\n#include "sim_world.h"\n')
    monkeypatch.setattr(sys.modules[__name__], "REPO", fake)
    bad = layer_violations()
    assert bad == ['firmware/apq.c: includes "sim_world.h" of sim/, a layer firmware/ may not reach '
                   '(it may include: firmware, map)'], bad
