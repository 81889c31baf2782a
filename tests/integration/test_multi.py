"""The N-robot learner (firmware/apq_multi.c) against the pair learner.

Built for a two-robot map (build/maps-multi2[-q16]/, `make build-multi-tests`)
the N-robot learner must learn exactly what the pair learner (apq.c) does:
the same actions, so the same trials and evaluations, and the same Q
checksums (apq_multi.c computes the pair learner's checksum for two robots),
with 32- and 16-bit values, both initialisations. Only the store's account
differs (a value store, not rows)."""
import json
import subprocess

import pytest

from harness import REPO


@pytest.fixture(scope="module", autouse=True)
def multi_builds():
    r = subprocess.run(["make", "-s", "-j2", "build-multi-tests"], cwd=REPO, capture_output=True, text=True,
                       timeout=900)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]


def batch(variant, map_name, init, seeds, trials, out=None):
    cmd = [str(REPO / "build" / variant / map_name / "apq_batch"), "--map", str(REPO / "maps" / f"{map_name}.map"),
           "--init", init, "--seeds", seeds, "--trials", str(trials), "--jobs", "2"]
    if out:
        cmd += ["--out", str(out)]
    lines = subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=300).stdout.splitlines()
    # every field but steps/s (field 9), in seed order
    return sorted(tuple(l.split()[:8] + l.split()[9:]) for l in lines)


def runs_without_store(out):
    runs = json.load(open(out / "summary.json"))["runs"]
    for r in runs:
        for k in ("wall_seconds", "steps_per_second"):
            r.pop(k, None)
    return sorted(({k: v for k, v in r.items() if k != "store"} for r in runs), key=lambda r: (r["init"], r["seed"])), \
        [r["store"] for r in runs]


@pytest.mark.parametrize("pair,multi", [("maps", "maps-multi2"), ("maps-q16", "maps-multi2-q16")])
def test_two_robot_builds_learn_what_the_pair_learner_learns(tmp_path, pair, multi):
    a = batch(pair, "5x5", "both", "1-3", 8000, tmp_path / "pair")
    b = batch(multi, "5x5", "both", "1-3", 8000, tmp_path / "multi")
    assert len(a) == 6
    assert a == b
    ra, _ = runs_without_store(tmp_path / "pair")
    rb, stores = runs_without_store(tmp_path / "multi")
    assert ra == rb
    robots = [s for per_run in stores for s in per_run]
    assert len(robots) == 12 and {s["kind"] for s in robots} == {"values"}
    assert all(s["skipped_updates"] == 0 for s in robots)


def test_two_robot_builds_agree_on_a_large_map_informed():
    assert batch("maps", "23x23", "informed", "1-2", 2000) == batch("maps-multi2", "23x23", "informed", "1-2", 2000)
