"""What `make paper` runs: the plan of batch-runner invocations ("cells"),
running them, and reading their outputs back.

A cell is one `apq_batch` invocation: one map and build, one set of
options, a range of seeds, usually both initialisations. Its outputs go to
WORK/runs/<cell key>/ in the batch runner's formats (summary.json,
<init>_s<seed>_evals.csv) plus the paper options' extras
(<init>_s<seed>_bins.csv, <init>_s<seed>_greedy.json; see
`apq_batch --help`). Experiments that need the same cell share it."""
from __future__ import annotations

import dataclasses
import functools
import json
import math
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..params import load_params
from . import gridmaps

_PARAMS = load_params()  # build/apq_params.json; a clear ToolError ("run make build") without it
# The options a cell may vary, by summary.json key, at the parameter table's
# defaults: what every cell runs unless it says otherwise.
CELL_OPTIONS = ("alpha0", "alpha_decay", "epsilon0", "epsilon_decay", "sample", "eval_every", "step_cap", "footprint")
DEFAULTS = {k: _PARAMS.default(k, "apq_batch") for k in CELL_OPTIONS}
ROM_DEFAULT = {p.summary_key: p.default for p in _PARAMS.entries if p.rom}
REWARD_COLLISION = _PARAMS.default("reward_collision")
# the robots' store: "dense" the default build (build/maps/: the pair learner's dense table for two robots, the
# N-robot learner's fixed value store for more), "sparse" the pair learner's sparse store (build/maps-sparse/),
# "values-big" the N-robot learner with room for 65,536 states (build/maps-values-big/, for any robot count)
STORES = ("dense", "sparse", "values-big")
BUILD_DIRS = {"dense": "maps", "sparse": "maps-sparse", "values-big": "maps-values-big"}
REWARD_GOAL = 0.0
BINS_PER_DECADE = 20
PAPER_MISTIME = -0.15
FINAL_SHARE = 0.1    # final_mean_trial_length: the mean over the last 10% of the trials (sim/main/batch_main.c)
REGRET_TOLERANCE = next(p.default for p in _PARAMS.entries if p.id == "REGRET_TOLERANCE")  # --regret-tolerance


def _fmt(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


@dataclass(frozen=True)
class Cell:
    map: str
    trials: int
    seeds: tuple[int, int]
    inits: str = "both"
    options: tuple = ()            # (name, value) pairs that differ from DEFAULTS, sorted
    gamma: float = ROM_DEFAULT["gamma"]
    success: float = ROM_DEFAULT["success"]
    mistime: float | None = None
    greedy: bool = True
    store: str = "dense"           # the robots' Q store and build: STORES
    stochastic: bool = False       # --stochastic: the stochastic verdict beside the deterministic one
    map_src: str | None = None     # a sweep's map given by its path (apq_tools sweep); None: found by name

    @staticmethod
    def make(map_name: str, trials: int, seeds: tuple[int, int], inits: str = "both", gamma: float | None = None,
             success: float | None = None, mistime: float | None = None, store: str = "dense",
             stochastic: bool = False, **options) -> "Cell":
        for name in options:
            if name not in DEFAULTS:
                raise ValueError(f"unknown option {name}")
        if store not in STORES:
            raise ValueError(f"unknown store {store}")
        opts = tuple(sorted((k, v) for k, v in options.items() if v != DEFAULTS[k]))
        cell = Cell(map_name, trials, tuple(seeds), inits, opts,
                    ROM_DEFAULT["gamma"] if gamma is None else gamma,
                    ROM_DEFAULT["success"] if success is None else success, mistime, store=store,
                    stochastic=stochastic)
        if store != "dense" and cell.rom_variant is not None:
            raise ValueError("a sparse-store or values-big cell runs the default ROM")  # build/paper/rom/: dense only
        return cell

    def param(self, name: str):
        return dict(self.options).get(name, DEFAULTS[name])

    @property
    def rom_variant(self) -> str | None:
        """None for the default build, else the tag of build/paper/rom/<tag>/."""
        if self.gamma == ROM_DEFAULT["gamma"] and self.success == ROM_DEFAULT["success"]:
            return None
        return f"g{_fmt(self.gamma)}-s{_fmt(self.success)}"

    @property
    def key(self) -> str:
        parts = [self.map, f"t{self.trials}", f"s{self.seeds[0]}-{self.seeds[1]}", self.inits]
        parts += [f"{k}{_fmt(v)}" for k, v in self.options]
        if self.rom_variant:
            parts.append(self.rom_variant)
        if self.mistime is not None:
            parts.append(f"mistime{_fmt(self.mistime)}")
        if self.store != "dense":
            parts.append(self.store)
        if self.stochastic:
            parts.append("stochastic")
        return "_".join(parts)

    @property
    def n_seeds(self) -> int:
        return self.seeds[1] - self.seeds[0] + 1

    def binary(self, repo: Path) -> Path:
        if self.rom_variant is None:
            return repo / "build" / BUILD_DIRS[self.store] / self.map / "apq_batch"
        return repo / "build" / "paper" / "rom" / self.rom_variant / self.map / "apq_batch"

    def map_file(self, repo: Path) -> Path:
        """maps/<map>.map, maps/multi/<map>.map or a MovingAI import in build/movingai/ (gridmaps.map_path);
        a sweep's own map file by its path."""
        if self.map_src is not None:
            return Path(self.map_src) if Path(self.map_src).is_absolute() else repo / self.map_src
        return gridmaps.map_path(repo, self.map)

    def command(self, repo: Path, out: Path, jobs: int) -> list[str]:
        cmd = [str(self.binary(repo)), "--map", str(self.map_file(repo)), "--init", self.inits,
               "--seeds", f"{self.seeds[0]}-{self.seeds[1]}", "--trials", str(self.trials), "--jobs", str(jobs),
               "--out", str(out), "--bins", str(BINS_PER_DECADE), "--no-trial-rows"]
        if self.greedy:
            cmd.append("--greedy-json")
        for name in DEFAULTS:
            cmd += [f"--{name.replace('_', '-')}", _fmt(self.param(name))]
        # The ROM's world: apq_batch refuses to run a world its ROM was not built for.
        cmd += ["--success", _fmt(self.success), "--gamma", _fmt(self.gamma)]
        if self.mistime is not None:
            cmd += ["--mistime", _fmt(self.mistime)]
        if self.stochastic:
            cmd.append("--stochastic")
        return cmd

    def describe(self) -> str:
        """The cell's parameters in words, for tables: only what differs from the defaults."""
        bits = [f"{k}={_fmt(v)}" for k, v in self.options]
        if self.gamma != ROM_DEFAULT["gamma"]:
            bits.append(f"gamma={_fmt(self.gamma)}")
        if self.success != ROM_DEFAULT["success"]:
            bits.append(f"success={_fmt(self.success)}")
        if self.mistime is not None:
            bits.append(f"mistime={_fmt(self.mistime)}")
        if self.store == "values-big":
            bits.append("N-robot learner, 65,536 states")
        elif self.store != "dense":
            bits.append(f"{self.store} Q store")
        if self.stochastic:
            bits.append("stochastic verdict")
        return ", ".join(bits) or "defaults"


@dataclass
class Plan:
    """Every experiment of the report, as cells. `full` is `make paper`."""
    name: str
    compare: dict = field(default_factory=dict)      # map -> Cell (items 1 and 2)
    alpha: dict = field(default_factory=dict)        # alpha0 -> Cell (item 3)
    alpha_fine: dict = field(default_factory=dict)   # alpha0 -> Cell: informed, evaluated after every trial
    scale: dict = field(default_factory=dict)        # side -> Cell (item 5)
    mistime: dict = field(default_factory=dict)      # (map, R or None) -> Cell (item 4)
    sensitivity: list = field(default_factory=list)  # (label, Cell): which parameter moves which number
    # item 5 with the sparse Q store (issue 10): side -> Cell, informed robots on every scale grid and
    # 63x63 (no dense robot fits the host budget there), and the uninformed robots' overflow
    scale_sparse: dict = field(default_factory=dict)
    scale_overflow: dict = field(default_factory=dict)
    # section 7: the maps where the solo paths conflict (gridmaps.COORDINATION), with the stochastic verdict
    coordination: dict = field(default_factory=dict)  # map -> Cell
    # section 8, "More robots": (family, robots, store, init) -> Cell; the families of ROBOT_FAMILIES, the
    # default build ("dense") and the N-robot learner with room for 65,536 states ("values-big")
    robots: dict = field(default_factory=dict)

    def cells(self) -> list[Cell]:
        seen, out = set(), []
        groups = [*self.compare.values(), *self.alpha.values(), *self.alpha_fine.values(), *self.scale.values(),
                  *self.mistime.values(),
                  *[c for _, c in self.sensitivity], *self.scale_sparse.values(), *self.scale_overflow.values(),
                  *self.coordination.values(), *self.robots.values()]
        for c in groups:
            if c not in seen:
                seen.add(c)
                out.append(c)
        return out


ALPHA0S = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9)
MISTIME_SWEEP = (-0.05, -0.06, -0.07, -0.08, -0.09, -0.1, -0.12, -0.15, -0.2, -0.3)


def full_plan() -> Plan:
    many, few = (1, 20), (1, 10)   # seeds: 20 where a run takes a second, 10 for the large grids
    p = Plan("full")
    # 1, 2: the paper's two grids for as many trials as the paper reports on them
    p.compare["5x5"] = Cell.make("5x5", 450_000, many)
    p.compare["23x23"] = Cell.make("23x23", 400_000, few)
    # 3: Fig. 3b on 5x5, the run length of item 1
    for a in ALPHA0S:
        p.alpha[a] = Cell.make("5x5", 450_000, many, alpha0=a)
        # the informed robots converge within the first evaluations: the same runs' first
        # 20,000 trials (evaluations never change learning), evaluated after every trial
        p.alpha_fine[a] = Cell.make("5x5", 20_000, many, inits="informed", alpha0=a, eval_every=1)
    # 5: one trial budget, the 23x23 one, for every side
    for side in (5, 9, 15, 23, 31):
        p.scale[side] = Cell.make(f"{side}x{side}", 400_000, few)
    p.scale[23] = p.compare["23x23"]
    # 5 with the sparse Q store: the informed robots on every side (their runs are the dense ones)
    # and on 63x63, whose dense robot (about 1 GB) is not built; a 63x63 informed run spends ~2 s
    # on the Q checksums of 15.7 million joint states. The uninformed ones on 63x63 fill their
    # table at once and take ~1,700 steps a trial: fewer trials (about 2 s a run).
    for side in (*p.scale, 63):
        p.scale_sparse[side] = Cell.make(f"{side}x{side}", 400_000, few, inits="informed", store="sparse")
    p.scale_overflow[63] = Cell.make("63x63", 2_000, few, inits="uninformed", store="sparse")
    # 4: Fig. 2, with the paper's -0.15, a sweep of the penalty on the wall map and a control without it
    for m in (gridmaps.MISTIME_OPEN, gridmaps.MISTIME_WALL):
        p.mistime[(m, PAPER_MISTIME)] = Cell.make(m, 100_000, many, mistime=PAPER_MISTIME)
        p.mistime[(m, None)] = Cell.make(m, 100_000, many)
    for r in MISTIME_SWEEP:
        p.mistime[(gridmaps.MISTIME_WALL, r)] = Cell.make(gridmaps.MISTIME_WALL, 100_000, many, mistime=r)
    # which of the paper's unstated parameters moves which number (5x5)
    base = dict(map_name="5x5", trials=450_000, seeds=few)
    p.sensitivity = [
        ("defaults", Cell.make(**base)),
        ("epsilon constant 0.1", Cell.make(**base, epsilon_decay=0)),
        ("epsilon constant 0.2", Cell.make(**base, epsilon_decay=0, epsilon0=0.2)),
        ("alpha constant 0.5", Cell.make(**base, alpha_decay=0)),
        ("epsilon 0.1 and alpha 0.5 constant", Cell.make(**base, epsilon_decay=0, alpha_decay=0)),
        ("slower decays (D = 20000)", Cell.make(**base, epsilon_decay=20000, alpha_decay=20000)),
        ("success 1.0 (deterministic moves)", Cell.make(**base, success=1.0)),
        ("success 0.8", Cell.make(**base, success=0.8)),
        ("gamma 0.9", Cell.make(**base, gamma=0.9)),
        ("gamma 0.99", Cell.make(**base, gamma=0.99)),
        ("sample l = 8 (whole history)", Cell.make(**base, sample=8)),
        ("defaults", p.compare["23x23"]),
        ("epsilon constant 0.1", Cell.make("23x23", 400_000, few, epsilon_decay=0)),
    ]
    # 7: the maps where the robots must coordinate, both verdicts. COORDINATION_TRIALS keeps the four
    # cells (80 runs, every evaluation also solved exactly in the stochastic game) near 3 minutes on 2 cores.
    for m in gridmaps.COORDINATION:
        p.coordination[m] = Cell.make(m, COORDINATION_TRIALS, few, stochastic=True)
    p.robots = robots_cells(ROBOT_TRIALS, few)
    return p


COORDINATION_TRIALS = 30_000

# Section 8, "More robots": family -> the name of its N-robot map (2, 3, 4 robots, the same layout): the 9x9
# and 16x16 grids of robots swapping sides around a central block (maps/multi/, gridmaps.SWAP_FAMILIES) and
# the MovingAI room map with its scenario's first N agents (imported into build/movingai/).
ROBOT_FAMILIES = {"9x9": "cross{n}_9x9", "16x16": "swap{n}_16x16", "room-32-32-4": "room-32-32-4-k{n}"}
ROBOT_COUNTS = (2, 3, 4)
# Trials, by family and init, so that the section costs about 5 minutes of `make paper` on 2 cores. The
# informed robots: 20,000 on 9x9, where four robots converge near the end of them; 5,000 on 16x16, after which
# four robots have filled nearly all of the 65,536 states of the big store (more trials would measure the
# store, not the robots); 5,000 on the room map, where they converge within the first 2,000. The uninformed
# robots: 500 trials on 9x9 and 100 on the larger maps, of up to 2,000 steps each; in these they already visit
# more joint states than the informed robots in all of theirs and fill the big store with four robots (about
# 125,000 states on 9x9): more would only cost time.
ROBOT_TRIALS = {("9x9", "informed"): 20_000, ("9x9", "uninformed"): 500,
                ("16x16", "informed"): 5_000, ("16x16", "uninformed"): 100,
                ("room-32-32-4", "informed"): 5_000, ("room-32-32-4", "uninformed"): 100}


def robots_cells(trials: dict, seeds: tuple[int, int], counts=ROBOT_COUNTS) -> dict:
    out = {}
    for fam, pattern in ROBOT_FAMILIES.items():
        for n in counts:
            for store in ("dense", "values-big"):
                for init in ("informed", "uninformed"):
                    # no --greedy-json: the section reads none, and four robots' files take a second each to read
                    out[(fam, n, store, init)] = dataclasses.replace(
                        Cell.make(pattern.format(n=n), trials[(fam, init)], seeds, inits=init, store=store),
                        greedy=False)
    return out


def quick_plan() -> Plan:
    """The same experiments, tiny: for the tests and `make paper-quick`."""
    s = (1, 3)
    p = Plan("quick")
    p.compare["5x5"] = Cell.make("5x5", 3000, s)
    p.compare["23x23"] = Cell.make("23x23", 200, s)
    for a in (0.2, 0.6):
        p.alpha[a] = Cell.make("5x5", 3000, s, alpha0=a)
    p.alpha[0.5] = p.compare["5x5"]
    for a in (0.2, 0.5, 0.6):
        p.alpha_fine[a] = Cell.make("5x5", 500, s, inits="informed", alpha0=a, eval_every=1)
    p.scale = {5: Cell.make("5x5", 200, s), 9: Cell.make("9x9", 200, s), 23: p.compare["23x23"]}
    for side in (5, 23):
        p.scale_sparse[side] = Cell.make(f"{side}x{side}", 200, s, inits="informed", store="sparse")
    p.scale_sparse[63] = Cell.make("63x63", 200, (1, 2), inits="informed", store="sparse")  # ~2 s a run
    p.scale_overflow[63] = Cell.make("63x63", 20, (1, 2), inits="uninformed", store="sparse")
    for m in (gridmaps.MISTIME_OPEN, gridmaps.MISTIME_WALL):
        p.mistime[(m, PAPER_MISTIME)] = Cell.make(m, 3000, s, mistime=PAPER_MISTIME)
        p.mistime[(m, None)] = Cell.make(m, 3000, s)
    p.mistime[(gridmaps.MISTIME_WALL, -0.08)] = Cell.make(gridmaps.MISTIME_WALL, 3000, s, mistime=-0.08)
    p.sensitivity = [("defaults", p.compare["5x5"]),
                     ("epsilon constant 0.1", Cell.make("5x5", 3000, s, epsilon_decay=0)),
                     ("success 1.0 (deterministic moves)", Cell.make("5x5", 3000, s, success=1.0))]
    for m in gridmaps.COORDINATION:
        p.coordination[m] = Cell.make(m, 1000, s, stochastic=True)
    p.robots = robots_cells({(f, i): 200 if i == "informed" else 5 for f in ROBOT_FAMILIES
                             for i in ("informed", "uninformed")}, (1, 2))
    return p


PLANS = {"full": full_plan, "quick": quick_plan}


# ---- running ---------------------------------------------------------------------------------------------------

def _make_args(repo: Path, cell: Cell) -> tuple[tuple, str] | None:
    """(the MAP= argument make needs, the target) of a binary `make build` does not make, else None."""
    map_file = cell.map_file(repo)
    if cell.rom_variant is None and cell.store == "dense" and map_file.parent == repo / "maps" and not cell.map_src:
        return None
    if cell.map_src is not None:
        extra = (f"MAP={map_file}",)
    else:
        extra = (f"MAP={map_file.relative_to(repo)}",) if map_file.parent.name == "movingai" else ()
    return extra, str(cell.binary(repo).relative_to(repo))


def ensure_binaries(repo: Path, cells: list[Cell], jobs: int = 1) -> None:
    """The default builds of maps/ come from `make build`; a ROM variant, another store's build and the
    builds of maps elsewhere (maps/multi/, build/movingai/: given to make as MAP=path) on demand, one make
    call for all that share their MAP= (each call reads the whole Makefile)."""
    groups: dict[tuple, list[str]] = {}
    for cell in cells:
        args = _make_args(repo, cell)
        if args is not None:
            groups.setdefault(args[0], []).append(args[1])
    for extra, targets in groups.items():
        targets = sorted(set(targets))
        r = subprocess.run(["make", "-s", "--no-print-directory", f"-j{max(1, jobs)}", *targets, *extra], cwd=repo,
                           capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(f"make {' '.join(targets)} failed:\n{r.stdout[-2000:]}{r.stderr[-2000:]}")
    for cell in cells:
        if not cell.binary(repo).is_file():
            raise RuntimeError(f"{cell.binary(repo)} is missing: run `make build` first")


def ensure_binary(repo: Path, cell: Cell) -> Path:
    ensure_binaries(repo, [cell])
    return cell.binary(repo)


def cell_dir(work: Path, cell: Cell) -> Path:
    return work / "runs" / cell.key


def cell_spec(repo: Path, cell: Cell) -> "CellSpec":
    """The cell as the executor runs it (apq_tools.cluster): the batch runner's command less the binary,
    --map, --jobs and --out, with the sha256 of the binary and the map (its cache key is made of these)."""
    from ..cluster import CellSpec, rel, sha256_file
    cmd = cell.command(repo, Path("OUT"), 1)
    for opt in ("--jobs", "--out", "--map"):
        i = cmd.index(opt)
        cmd = cmd[:i] + cmd[i + 2:]
    make = _make_args(repo, cell)
    return CellSpec(key=cell.key, binary=rel(repo, cell.binary(repo)), map=rel(repo, cell.map_file(repo)),
                    args=tuple(cmd[1:]), binary_sha256=sha256_file(cell.binary(repo)),
                    map_sha256=sha256_file(cell.map_file(repo)),
                    make=None if make is None else (make[1], *make[0]),
                    runs=cell.n_seeds * (2 if cell.inits == "both" else 1))


def run_cells(repo: Path, work: Path, cells: list[Cell], jobs: int, fresh: bool = True, echo=print,
              executor=None) -> dict:
    """Run every cell on Dask (apq_tools.cluster: in-process by default, DASK_SCHEDULER's cluster when
    set); without `fresh`, keep a finished one whose cache key (command, binary, map) is unchanged.
    Returns key -> {"seconds", "reused", "worker"}."""
    from concurrent.futures import ThreadPoolExecutor

    from ..cluster import Executor
    done = {}
    total0 = time.monotonic()
    own = executor is None
    with ThreadPoolExecutor(1) as pool:  # the cluster starts (a second or more) while make checks the builds
        starting = pool.submit(Executor, jobs) if own else None
        try:
            ensure_binaries(repo, cells, jobs)
            specs = [cell_spec(repo, c) for c in cells]
        except BaseException:
            if starting is not None:
                starting.result().close()
            raise
        if own:
            executor = starting.result()
    n = len(specs)

    def report(spec, meta, was_cached):
        done[spec.key] = {"seconds": meta["seconds"], "reused": was_cached, "worker": meta.get("worker")}
        if was_cached:
            echo(f"paper: [{len(done)}/{n}] {spec.key}: reused ({meta['seconds']:.1f} s when run)")
        else:
            echo(f"paper: [{len(done)}/{n}] {spec.key}: {spec.runs} runs in {meta['seconds']:.1f} s "
                 f"(total {time.monotonic() - total0:.0f} s)")

    try:
        executor.run(repo, work, specs, fresh=fresh, on_done=report)
    finally:
        if own:
            executor.close()
    return {s.key: done[s.key] for s in specs}


@functools.lru_cache(maxsize=None)
def team_optimum(repo: Path, map_name: str) -> dict:
    """`apq_joint --stochastic --json` of a map at the ROM's defaults: V*, and the optimal policy's value and
    Nash epsilons (its "policy" object), which the runs' summaries do not carry."""
    r = subprocess.run([str(repo / "build" / "bin" / "apq_joint"), "--map", str(repo / "maps" / f"{map_name}.map"),
                        "--stochastic", "--json"], capture_output=True, text=True, timeout=300)
    if r.returncode != 0:
        raise RuntimeError(f"apq_joint --stochastic on {map_name} failed: {r.stderr[-2000:]}")
    st = json.loads(r.stdout)["stochastic"]
    return {"v_opt": st["v_opt"], "nash_epsilon": st["policy"]["nash_epsilon"], "regret": st["policy"]["regret"]}


# ---- reading ---------------------------------------------------------------------------------------------------

@dataclass
class Run:
    """One seed of one init of a cell, as the batch runner wrote it."""
    init: str
    seed: int
    summary: dict
    bins: np.ndarray         # columns of BIN_COLUMNS, one row a bin
    evals: np.ndarray        # columns after_trial, solved, arrival_step_0, arrival_step_1, collisions, converged
    greedy: dict | None
    stoch: np.ndarray | None = None  # with --stochastic: STOCH_COLUMNS per evaluation (NaN: unknown)

    @property
    def converged(self) -> int | None:
        return self.summary["converged_trial"]

    @property
    def first_solved(self) -> int | None:
        solved = self.evals[self.evals[:, 1] == 1]
        return int(solved[0, 0]) if len(solved) else None

    @property
    def states(self) -> int:
        return self.summary["states_explored"]

    @property
    def states_total(self) -> int:
        return self.summary["states_total"]


BIN_COLUMNS = ["first_trial", "last_trial", "trials", "mean_steps", "max_steps", "successes", "collisions",
               "states_explored", "learning_steps"]


STOCH_COLUMNS = ["after_trial", "regret", "nash_epsilon_0", "nash_epsilon_1", "v_policy_sum"]


def _read_stochastic(path: Path) -> np.ndarray:
    """STOCH_COLUMNS of an evaluations CSV written with --stochastic; an empty cell (unknown) is NaN."""
    import csv
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return np.array([[float(r[c]) if r[c] != "" else math.nan for c in STOCH_COLUMNS] for r in rows],
                    dtype=float).reshape(-1, len(STOCH_COLUMNS))


def _read_table(path: Path, columns: list[str] | None = None) -> np.ndarray:
    """The named columns of a numeric CSV with a header line, as floats."""
    with open(path) as f:
        header = f.readline().strip().split(",")
        idx = [header.index(c) for c in columns] if columns else list(range(len(header)))
        import warnings
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # an empty table is a valid answer
            data = np.loadtxt(f, delimiter=",", usecols=idx, ndmin=2, dtype=float)
    return data.reshape(-1, len(idx))


def load_cell(work: Path, cell: Cell) -> list[Run]:
    out = cell_dir(work, cell)
    doc = json.loads((out / "summary.json").read_text())
    runs = []
    for rec in doc["runs"]:
        stem = f"{rec['init']}_s{rec['seed']}"
        bins = _read_table(out / f"{stem}_bins.csv", BIN_COLUMNS)
        evals = _read_table(out / rec["evals_csv"], ["after_trial", "solved", "arrival_step_0", "arrival_step_1",
                                                     "collisions", "converged_trial"])
        g = out / f"{stem}_greedy.json"
        stoch = _read_stochastic(out / rec["evals_csv"]) if cell.stochastic else None
        runs.append(Run(rec["init"], rec["seed"], rec, bins, evals, json.loads(g.read_text()) if g.is_file() else None,
                        stoch))
    return runs


def by_init(runs: list[Run]) -> dict[str, list[Run]]:
    out: dict[str, list[Run]] = {}
    for r in runs:
        out.setdefault(r.init, []).append(r)
    return out


def machine() -> str:
    model = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import os
    return f"{os.cpu_count()} cores, {model}, Python {sys.version.split()[0]}, numpy {np.__version__}"
