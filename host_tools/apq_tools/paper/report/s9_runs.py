"""## The runs: every batch-runner invocation of the plan with its wall time."""
from __future__ import annotations

from .. import experiments as ex
from .context import Context
from .fmt import table


def render(ctx: Context) -> list[str]:
    timing = ctx.timing
    rows = []
    for cell in ctx.plan.cells():
        t = (timing or {}).get("cells", {}).get(cell.key, {})
        rows.append([f"`{cell.key}`", cell.map, f"{cell.trials:,}", f"{cell.seeds[0]}–{cell.seeds[1]}",
                     cell.inits, cell.describe(), f"{t['seconds']:.1f}" if t else "–"])
    jobs = timing["jobs"] if timing else "J"
    cmd = (f"build/maps/<map>/apq_batch --map maps/<map>.map --init both --seeds A-B --trials N --jobs {jobs} "
           f"--out DIR --bins {ex.BINS_PER_DECADE} --no-trial-rows --greedy-json [--mistime R] [parameters]")
    sparse = " (`build/maps-sparse/<map>/apq_batch` for the cells with the sparse Q store)" \
        if any(c.store == "sparse" for c in ctx.plan.cells()) else ""
    return ["## The runs", "",
            f"Every batch-runner invocation (`{cmd}`){sparse}, with its wall time in seconds:", "",
            table(["cell (folder in build/paper/runs/)", "map", "trials", "seeds", "inits", "parameters",
                   "seconds"], rows), ""]
