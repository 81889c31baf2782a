"""Shared fixtures for the host-tool tests.

The expensive fixture is `both_run`: one real `sim-run --init both` on 5x5
(a few seconds), shared by every test that checks its products. Each test
that starts processes uses its own run port, `port(k)`, in 7700-7999, three
UDP ports apart (a run's three buses use it and the next two; the
integration tests use 8000-8299). The block of five run ports and the seed
depend on the process id, so two copies of this suite running at once (two checkouts,
two CI jobs) almost never share a port, and if they do their run ids differ."""
from __future__ import annotations

import json
import os
import random
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
HOST_TOOLS = REPO / "host_tools"
sys.path.insert(0, str(HOST_TOOLS))

from apq_tools.repo import import_types, robot_binary, sim_binary  # noqa: E402

PY = sys.executable
_BLOCK = os.getpid() % 20
BOTH_RUN_TRIALS = 300
SEED = 100 + _BLOCK  # derived, not random: a failure can be re-run with the same seed


def port(k: int) -> int:
    """This suite's k-th UDP port, k in 0..4."""
    assert 0 <= k < 5
    return 7700 + 15 * _BLOCK + 3 * k + int(os.environ.get("APQ_TEST_PORT_OFFSET", "0"))


def tool(*args, timeout: float = 60, **kwargs) -> subprocess.CompletedProcess:
    """Run `python -m apq_tools ARGS` as the Makefile does."""
    env = dict(os.environ, PYTHONPATH=str(HOST_TOOLS))
    return subprocess.run([PY, "-m", "apq_tools", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, env=env, cwd=REPO, **kwargs)


def robots() -> range:
    """The robots' ids on the two-robot maps these tests run."""
    return range(2)


def random_run_id() -> int:
    """Tests that do not check the default run id use a random one, so two
    copies of this suite running at once cannot take each other's messages."""
    return random.randrange(1, 2**62)


@pytest.fixture(scope="session")
def types():
    if not (sim_binary(REPO).exists() and robot_binary(REPO, "5x5").exists()):
        pytest.fail("the build is missing: run `make build` first (make test-python does)")
    return import_types(REPO)


@dataclass
class Run:
    result: subprocess.CompletedProcess
    out: Path
    folder: Path
    summary: dict


@pytest.fixture(scope="session")
def both_run(tmp_path_factory, types) -> Run:
    out = tmp_path_factory.mktemp("runs")
    result = tool("sim-run", "--map", "5x5", "--init", "both", "--trials", BOTH_RUN_TRIALS, "--seed", SEED,
                  "--alpha0", "0.5", "--alpha-decay", "2000", "--epsilon0", "0.1", "--epsilon-decay", "500",
                  "--sample", "4", "--eval-every", "50", "--step-cap", "2000", "--footprint", "0.4",
                  "--success", "0.9", "--stop-when-converged", "0", "--port", port(0), "--out", out,
                  timeout=120)
    assert result.returncode == 0, result.stderr
    folder = (out / "latest").resolve()
    return Run(result, out, folder, json.loads((folder / "summary.json").read_text()))
