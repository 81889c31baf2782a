"""apq_tools sweep's files (host_tools/apq_tools/sweep.py): the grid of cells a file makes, the refusals
(exit 2, a message naming the mistake, before anything runs), and the executor's progress line. The
sweeps on a real cluster: tests/integration/test_dask_cluster.py."""
from __future__ import annotations

import io
import subprocess
import sys
from pathlib import Path

import pytest

from apq_tools import cluster, sweep

REPO = Path(__file__).resolve().parents[2]


def _load(tmp_path, text):
    f = tmp_path / "s.toml"
    f.write_text(text)
    return sweep.load(f, REPO)


def test_a_sweep_is_maps_times_parameters_times_inits_times_seed_chunks(tmp_path):
    s = _load(tmp_path, 'maps = ["5x5", "9x9"]\ninits = ["informed", "uninformed"]\nseeds = "1-5"\n'
                        'seeds_per_cell = 2\n[parameters]\ntrials = 100\nalpha0 = [0.2, 0.4, 0.6]\nsample = 4\n')
    assert len(s.cells) == 2 * 3 * 2 * 3                   # maps x alpha0 x inits x seed chunks (1-2, 3-4, 5)
    assert {c.seeds for c in s.cells} == {(1, 2), (3, 4), (5, 5)}
    assert s.swept == {"alpha0": [0.2, 0.4, 0.6]} and s.plot == "alpha0"
    assert s.out == Path("runs/sweep-s")
    c = next(c for c in s.cells if c.map == "9x9" and c.param("alpha0") == 0.4)
    assert c.trials == 100 and c.inits in ("informed", "uninformed") and not c.greedy
    # the cache key is the command's, binary's and map's: equal cells, equal keys; another seed, another key
    from apq_tools.paper import experiments as ex
    a, b = (ex.cell_spec(REPO, x) for x in s.cells[:2])
    assert a.cache_key == ex.cell_spec(REPO, s.cells[0]).cache_key and a.cache_key != b.cache_key


def test_a_map_by_its_path(tmp_path):
    (tmp_path / "mine.map").write_text((REPO / "maps" / "5x5.map").read_text())
    s = _load(tmp_path, 'maps = ["mine.map"]\n[parameters]\ntrials = 10\n')
    assert s.cells[0].map == "mine" and s.cells[0].map_file(REPO) == (tmp_path / "mine.map").resolve()
    assert s.plot is None                                  # nothing swept: no figure


@pytest.mark.parametrize("text, message", [
    ('maps = ["5x5"]\ncolour = 3\n', "unknown key(s) colour"),
    ('maps = ["5x5"]\n[parameters]\nalpha = [0.1]\n', "unknown parameter(s) alpha"),
    ('maps = ["nowhere"]\n', "no map nowhere"),
    ('maps = ["no/such.map"]\n', "no such .map file"),
    ('maps = ["5x5"]\ninits = "smart"\n', "'smart' is not one of"),
    ('maps = ["5x5"]\nseeds = [5, 1]\n', "need 0 <= first <= last"),
    ('maps = ["5x5"]\nplot = "gamma"\n', "plot = 'gamma' is not a parameter"),
    ('maps = ["5x5"]\n[parameters]\nstore = "magic"\n', "unknown store magic"),
    ('maps = [5x5]\n', "not TOML"),
])
def test_a_bad_sweep_file_is_refused_with_exit_2(tmp_path, text, message):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    r = subprocess.run([sys.executable, "-m", "apq_tools", "sweep", str(f), "--dry-run"], cwd=REPO,
                       capture_output=True, text=True, env={"PYTHONPATH": str(REPO / "host_tools")})
    assert r.returncode == 2, r.stderr
    assert message in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_dry_run_lists_the_cells(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('maps = ["5x5"]\nseeds = [1, 2]\nseeds_per_cell = 1\n[parameters]\ntrials = 10\n')
    r = subprocess.run([sys.executable, "-m", "apq_tools", "sweep", str(f), "--dry-run"], cwd=REPO,
                       capture_output=True, text=True, env={"PYTHONPATH": str(REPO / "host_tools")})
    assert r.returncode == 0 and r.stdout.split() == ["5x5_t10_s1-1_both", "5x5_t10_s2-2_both"]


def test_the_progress_line_counts_cells_done_cached_and_left():
    out = io.StringIO()
    p = cluster.Progress(4, every=1e9, stream=out)
    p.step(was_cached=True)                                # the first line is written at once
    assert "1/4 done (1 cached), 3 left" in out.getvalue() and "estimate after a cell" in out.getvalue()
    p.step()
    p.step()
    p.step()                                               # the last line always
    last = out.getvalue().splitlines()[-1]
    assert "4/4 done (1 cached), 0 left" in last and last.endswith("done") and "[" + "#" * 24 + "]" in last


def test_an_interrupted_sweep_resumes_where_it_stopped(tmp_path):
    """In-process Dask: a finished cell is not run again; a cell whose folder is gone (never finished) or
    only half written (its .part folder, no cell.json) runs; the results equal the first run's."""
    f = tmp_path / "s.toml"
    f.write_text('maps = ["5x5"]\nseeds = [1, 3]\nseeds_per_cell = 1\ninits = "informed"\n[parameters]\ntrials = 50\n')

    def sweep_(*extra):
        return subprocess.run([sys.executable, "-m", "apq_tools", "sweep", str(f), "--out", str(tmp_path / "o"),
                               *extra], cwd=REPO, capture_output=True, text=True,
                              env={"PYTHONPATH": str(REPO / "host_tools"), "PATH": "/usr/bin:/bin"})
    first = sweep_()
    assert first.returncode == 0 and "3 cells (3 run, 0 cached)" in first.stderr, first.stderr
    results = (tmp_path / "o" / "sweep.json").read_text()
    runs = tmp_path / "o" / "runs"
    import shutil
    shutil.rmtree(runs / "5x5_t50_s2-2_informed")                       # never finished
    (runs / "5x5_t50_s3-3_informed" / "cell.json").rename(runs / "x")   # half written: no cell.json
    again = sweep_()
    assert again.returncode == 0 and "3 cells (2 run, 1 cached)" in again.stderr, again.stderr
    assert (tmp_path / "o" / "sweep.json").read_text() == results
    assert "3 cells (0 run, 3 cached)" in sweep_().stderr
    assert "3 cells (3 run, 0 cached)" in sweep_("--fresh").stderr
