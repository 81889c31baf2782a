"""Cells on Dask distributed: the one executor of `make paper` and of `apq_tools sweep`.

A cell is one batch-runner invocation (`apq_batch`: a map, its options, a range of seeds, the inits). Its
result is the folder the batch runner writes (summary.json and the per-run CSV and JSON files), which is a
function of the command, the binary and the map: `CellSpec.cache_key` hashes those three, and a finished
cell's folder (WORK/runs/<cell>/ with cell.json naming its key) is not run again, so a rerun or an
interrupted sweep resumes where it stopped.

Where the cells run: with DASK_SCHEDULER unset (or `local`), an in-process LocalCluster of one thread that
runs the cells one after another, each with the batch runner's own pool of --jobs processes (the schedule
`make paper` always had). With DASK_SCHEDULER=tcp://host:8786, that cluster's workers: each cell runs in
a temporary folder on its worker and comes back to the client as file contents, so the workers need no
shared filesystem, only the same build. The task checks the sha256 of its binary and map on the worker
against the client's before it runs and refuses (CellRefused, saying which file and both hashes) when they
differ. A worker that dies mid-cell: the scheduler runs the cell again elsewhere; a cell is deterministic,
so the rerun gives the same files.

Everything the workers import is in this module and the standard library, so a worker needs the repository
(for its binaries and maps) and the pinned packages of host_tools/requirements.txt, not the client's code
on its path (Dask pickles run_cell by reference: a worker runs with PYTHONPATH=host_tools, see
docs/USAGE.md)."""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

SCHEDULER_ENV = "DASK_SCHEDULER"      # tcp://host:8786: that cluster; unset, "" or "local": in-process
REPO_ENV = "APQ_REPO"                 # on a worker: its checkout (default: the client's repo path)
CELL_JOBS_ENV = "APQ_CELL_JOBS"       # on a worker: the batch runner's --jobs (default cores / worker threads)
CELL_FORMAT = 1                       # of cell.json and the cache key; a change reruns every cell


class CellRefused(RuntimeError):
    """A worker whose build differs from the client's (or lacks it): the cell is not run there."""


class CellFailed(RuntimeError):
    """The batch runner exited non-zero."""


def sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


@dataclass(frozen=True)
class CellSpec:
    """What a worker needs to run one cell: plain data, pickled to the workers.

    `binary` and `map` are paths relative to the repository when they are inside it (so a worker's own
    checkout elsewhere works), else absolute; `args` is the batch runner's command after the binary, less
    --map, --out and --jobs."""
    key: str                       # the folder name, WORK/runs/<key>/
    binary: str
    map: str
    args: tuple
    binary_sha256: str
    map_sha256: str
    make: tuple | None = None      # (target, *make arguments) that builds `binary` when a worker lacks it
    runs: int = 1                  # batch-runner runs in the cell (seeds x inits), for the progress line

    @property
    def cache_key(self) -> str:
        doc = {"format": CELL_FORMAT, "args": list(self.args), "binary_sha256": self.binary_sha256,
               "map_sha256": self.map_sha256}
        return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()

    def meta(self) -> dict:
        return {"cache_key": self.cache_key, "command": [self.binary, "--map", self.map, *self.args],
                "binary_sha256": self.binary_sha256, "map_sha256": self.map_sha256}


def rel(repo: Path, path: Path) -> str:
    path = Path(path).resolve()
    try:
        return str(path.relative_to(repo.resolve()))
    except ValueError:
        return str(path)


# ---- on the worker ------------------------------------------------------------------------------------------

def _worker_name() -> str:
    try:
        from distributed import get_worker
        return f"worker {get_worker().address} ({socket.gethostname()})"
    except (ImportError, ValueError):
        return f"this machine ({socket.gethostname()})"


def _worker_jobs() -> int:
    if os.environ.get(CELL_JOBS_ENV):
        return max(1, int(os.environ[CELL_JOBS_ENV]))
    threads = 1
    try:
        from distributed import get_worker
        threads = max(1, get_worker().state.nthreads)
    except (ImportError, ValueError, AttributeError):
        pass
    return max(1, (os.cpu_count() or 1) // threads)


def _build_missing(repo: Path, spec: CellSpec, binary: Path, who: str) -> None:
    """A worker with its own checkout builds a binary `make build` does not make (a ROM variant, another
    store) as the client did, under a lock: two cells of one worker may want the same target."""
    if spec.make is None:
        raise CellRefused(f"{who}: {spec.binary} is missing in {repo}: run `make build` there "
                          f"(or set {REPO_ENV} to a checkout that has it)")
    import fcntl
    (repo / "build").mkdir(exist_ok=True)
    with open(repo / "build" / ".cluster-make.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not binary.is_file():
            r = subprocess.run(["make", "-s", "--no-print-directory", *spec.make], cwd=repo,
                               capture_output=True, text=True)
            if r.returncode != 0 or not binary.is_file():
                raise CellRefused(f"{who}: {spec.binary} is missing in {repo} and `make {' '.join(spec.make)}` "
                                  f"failed there:\n{r.stdout[-1500:]}{r.stderr[-1500:]}")


def _dies_with_worker(cmd: list[str]) -> list[str]:
    """The batch runner is killed with its worker (PR_SET_PDEATHSIG, set by util-linux's setpriv): a dead
    worker's cell leaves nothing running behind it when the scheduler runs it again elsewhere. setpriv
    rather than a preexec_fn, which would make every cell's start a fork of the whole worker."""
    setpriv = shutil.which("setpriv")
    return [setpriv, "--pdeathsig", "KILL", "--", *cmd] if setpriv else cmd


_HASHES: dict = {}


def _sha256_cached(path: Path) -> str:
    """sha256_file, remembered while the file's size and mtime stay (a worker hashes each binary once)."""
    st = path.stat()
    key = (str(path), st.st_size, st.st_mtime_ns)
    if key not in _HASHES:
        _HASHES[key] = sha256_file(path)
    return _HASHES[key]


def run_cell(spec: CellSpec, client_repo: str, jobs: int | None = None) -> dict:
    """Run one cell where this is called (a Dask task): check the build, run the batch runner into a
    temporary folder, return {"files": {name: bytes}, "seconds", "worker", "jobs"}."""
    who = _worker_name()
    repo = Path(os.environ.get(REPO_ENV) or client_repo)
    binary = Path(spec.binary) if os.path.isabs(spec.binary) else repo / spec.binary
    map_file = Path(spec.map) if os.path.isabs(spec.map) else repo / spec.map
    if not binary.is_file():
        _build_missing(repo, spec, binary, who)
    if not map_file.is_file():
        raise CellRefused(f"{who}: the map {spec.map} is missing in {repo}")
    for what, path, want in (("binary", binary, spec.binary_sha256), ("map", map_file, spec.map_sha256)):
        have = _sha256_cached(path)
        if have != want:
            raise CellRefused(f"{who}: its {what} {spec.binary if what == 'binary' else spec.map} differs from "
                              f"the client's (sha256 {have[:16]} here, {want[:16]} on the client): build the "
                              f"client's commit there (make build) or share the client's build/ and maps/")
    jobs = jobs or _worker_jobs()
    with tempfile.TemporaryDirectory(prefix="apq-cell-") as tmp:
        out = Path(tmp) / "out"
        out.mkdir()
        cmd = [str(binary), "--map", str(map_file), *spec.args, "--jobs", str(jobs), "--out", str(out)]
        t0 = time.monotonic()
        with open(Path(tmp) / "stdout.txt", "w") as so, open(Path(tmp) / "stderr.txt", "w") as se:
            rc = subprocess.run(_dies_with_worker(cmd), cwd=repo, stdout=so, stderr=se).returncode
        seconds = time.monotonic() - t0
        if rc != 0:
            raise CellFailed(f"{who}: {' '.join(cmd)} exited {rc}:\n{(Path(tmp) / 'stderr.txt').read_text()[-2000:]}")
        files = {p.name: p.read_bytes() for p in sorted(out.iterdir()) if p.is_file()}
        for name in ("stdout.txt", "stderr.txt"):
            files[name] = (Path(tmp) / name).read_bytes()
    return {"files": files, "seconds": seconds, "worker": who, "jobs": jobs}


# ---- on the client --------------------------------------------------------------------------------------------

def cached(out: Path, spec: CellSpec) -> dict | None:
    """The cell.json of a finished cell with this cache key, else None."""
    try:
        meta = json.loads((out / "cell.json").read_text())
    except (OSError, ValueError):
        return None
    if meta.get("cache_key") == spec.cache_key and (out / "summary.json").is_file():
        return meta
    return None


def _store(out: Path, spec: CellSpec, result: dict) -> dict:
    """Write a cell's files into `out` whole or not at all: a folder beside it, renamed into place, with
    cell.json (the cache key) in it, so an interrupted sweep leaves no half-written cell that looks done."""
    tmp = out.with_name(out.name + ".part")
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir(parents=True)
    for name, data in result["files"].items():
        (tmp / name).write_bytes(data)
    meta = {**spec.meta(), "seconds": result["seconds"], "jobs": result["jobs"], "worker": result["worker"]}
    (tmp / "cell.json").write_text(json.dumps(meta, indent=1) + "\n")
    if out.exists():
        shutil.rmtree(out)
    tmp.rename(out)
    return meta


@dataclass
class Progress:
    """Cells done and left, elapsed and an estimate, on stderr: one line redrawn on a terminal, else a
    line at most every `every` seconds and at the end."""
    total: int
    every: float = 5.0
    stream: object = None
    done: int = 0
    cached: int = 0
    t0: float = field(default_factory=time.monotonic)
    _last: float = 0.0

    def __post_init__(self):
        self.stream = self.stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()

    def line(self) -> str:
        el = time.monotonic() - self.t0
        ran = self.done - self.cached
        left = self.total - self.done
        eta = f"~{el / ran * left:.0f} s left" if ran and left else ("done" if not left else "estimate after a cell")
        width = 24
        fill = int(width * self.done / self.total) if self.total else width
        return (f"cells [{'#' * fill}{'.' * (width - fill)}] {self.done}/{self.total} done"
                f"{f' ({self.cached} cached)' if self.cached else ''}, {left} left, {el:.0f} s elapsed, {eta}")

    def step(self, was_cached: bool = False, force: bool = False) -> None:
        self.done += 1
        self.cached += bool(was_cached)
        now = time.monotonic()
        if self.tty:
            self.stream.write("\r" + self.line() + ("\n" if self.done == self.total else ""))
        elif force or self.done in (1, self.total) or now - self._last >= self.every:
            self.stream.write(self.line() + "\n")
            self._last = now
        self.stream.flush()


def _has_bokeh() -> bool:
    import importlib.util
    return importlib.util.find_spec("bokeh") is not None


def scheduler_address() -> str | None:
    addr = os.environ.get(SCHEDULER_ENV, "").strip()
    return None if addr in ("", "local") else addr


# The in-process cluster's settings: no statistical profiler sampling the worker's thread every 10 ms, no
# work stealing (one worker), the event loops' health tick and the system monitor less often, and every
# cell sent to the worker at once rather than the next after each finishes. A cluster of your own takes
# the same as DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False etc. in its workers' environment.
LOCAL_CONFIG = {"distributed.worker.profile.enabled": False, "distributed.scheduler.work-stealing": False,
                "distributed.admin.tick.interval": "1s", "distributed.admin.system-monitor.interval": "5s",
                "distributed.scheduler.worker-saturation": "inf"}


class Executor:
    """The Dask client of one `make paper` or sweep: `Executor(jobs)` with DASK_SCHEDULER unset starts an
    in-process LocalCluster (one thread: cells in order, each with --jobs `jobs`); with it set, connects
    there and leaves --jobs to each worker (APQ_CELL_JOBS, else its cores over its threads)."""

    def __init__(self, jobs: int | None = None, address: str | None = None, echo=None):
        from distributed import Client, LocalCluster
        self.address = address if address is not None else scheduler_address()
        self.echo = echo or (lambda m: print(m, file=sys.stderr, flush=True))
        if self.address:
            self.cluster = None
            try:
                self.client = Client(self.address, timeout=10)
            except (OSError, TimeoutError) as e:
                raise RuntimeError(f"cannot reach the Dask scheduler {self.address} ({SCHEDULER_ENV}): {e}") from e
            self.jobs = None
            workers = self.client.scheduler_info().get("workers", {})
            self.echo(f"cluster: Dask scheduler {self.address}, {len(workers)} workers, "
                      f"{sum(w.get('nthreads', 0) for w in workers.values())} threads")
        else:
            # ':0': a free port for the dashboard's server (several sweeps on one machine never clash).
            # LOCAL_CONFIG: what an in-process cluster of one worker does not need, which costs a core's
            # 5% while it waits for a cell (measured: 0.5% without); no memory limit: a cell's memory is
            # its batch runner's, not the worker's.
            import dask
            with dask.config.set(LOCAL_CONFIG):
                self.cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                            dashboard_address=":0", memory_limit=0)
            self.client = Client(self.cluster)
            self.jobs = jobs
            self.echo(f"cluster: in-process Dask LocalCluster, cells one at a time with --jobs {jobs}")
        link = self.dashboard()
        if link:
            self.echo(f"cluster: dashboard {link}")

    def dashboard(self) -> str | None:
        """The dashboard's address: a scheduler's that serves one; the in-process one when bokeh (which
        draws its pages, not pinned here) is installed."""
        try:
            if "dashboard" not in self.client.scheduler_info().get("services", {}):
                return None
            # the scheduler's web server runs without bokeh too, with no dashboard in it
            # (a lambda, which Dask sends by value: a scheduler need not import this module)
            probe = lambda: __import__("importlib.util").util.find_spec("bokeh") is not None  # noqa: E731
            if not (_has_bokeh() if self.cluster is not None else self.client.run_on_scheduler(probe)):
                return None
            return self.client.dashboard_link
        except Exception:  # noqa: BLE001 - no dashboard is no error
            return None

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def run(self, repo: Path, work: Path, specs: list[CellSpec], fresh: bool = False, on_done=None,
            progress: Progress | None = None) -> dict:
        """Run every cell of `specs` not already finished under WORK/runs/<key>/ (all with `fresh`).
        `on_done(spec, meta, was_cached)` after each. Returns key -> cell.json's dict plus "reused"."""
        from distributed import as_completed
        progress = progress or Progress(len(specs))
        results, pending = {}, {}
        for spec in specs:
            out = work / "runs" / spec.key
            meta = None if fresh else cached(out, spec)
            if meta is not None:
                results[spec.key] = {**meta, "reused": True}
                progress.step(was_cached=True)
                if on_done:
                    on_done(spec, meta, True)
                continue
            fut = self.client.submit(run_cell, spec, str(repo), self.jobs, key=f"cell-{spec.cache_key[:20]}",
                                     pure=False)
            pending[fut] = spec
        try:
            for fut in as_completed(list(pending)):
                spec = pending[fut]
                try:
                    result = fut.result()
                except (CellRefused, CellFailed) as e:
                    raise type(e)(f"cell {spec.key}: {e}") from None
                except Exception as e:  # noqa: BLE001 - e.g. a worker without host_tools on its PYTHONPATH
                    raise RuntimeError(f"cell {spec.key}: {type(e).__name__}: {e}") from None
                meta = _store(work / "runs" / spec.key, spec, result)
                results[spec.key] = {**meta, "reused": False}
                progress.step()
                if on_done:
                    on_done(spec, meta, False)
        finally:
            for fut in pending:
                if not fut.done():
                    fut.cancel()
        return results
