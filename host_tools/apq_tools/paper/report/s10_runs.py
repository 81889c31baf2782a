"""## The runs: every batch-runner invocation of the plan with its wall time."""
from __future__ import annotations

from .. import experiments as ex
from .context import Context
from .fmt import table


def render(ctx: Context) -> list[str]:
    return ["## The runs", "", *runs_table(ctx, ctx.plan.cells(), ctx.timing), ""]


def runs_table(ctx: Context, cells: list, timing: dict | None) -> list[str]:
    """The sentence naming the batch runner's command and the table of `cells` with their wall times
    (`timing`: a timing.json of `python -m apq_tools.paper run`)."""
    rows = []
    for cell in cells:
        t = (timing or {}).get("cells", {}).get(cell.key, {})
        rows.append([f"`{cell.key}`", cell.map, f"{cell.trials:,}", f"{cell.seeds[0]}–{cell.seeds[1]}",
                     cell.inits, cell.describe(), f"{t['seconds']:.1f}" if t else "–"])
    jobs = timing["jobs"] if timing else "J"
    cmd = (f"build/maps/<map>/apq_batch --map maps/<map>.map --init both --seeds A-B --trials N --jobs {jobs} "
           f"--out DIR --bins {ex.BINS_PER_DECADE} --no-trial-rows "
           f"{'--greedy-json' if all(c.greedy for c in cells) else '[--greedy-json]'} [--mistime R] [parameters]")
    other = {s: f"`build/{ex.BUILD_DIRS[s]}/<map>/apq_batch` for the cells with the {s} store"
             for s in ex.STORES if s != "dense" and any(c.store == s for c in cells)}
    sparse = f" ({'; '.join(other.values())})" if other else ""
    if any(c.map_file(ctx.repo).parent.name != "maps" for c in cells):
        sparse += " (a map of maps/multi/ or build/movingai/ is given by its path there)"
    return [f"Every batch-runner invocation (`{cmd}`){sparse}, with its wall time in seconds:", "",
            table(["cell (folder in build/paper/runs/)", "map", "trials", "seeds", "inits", "parameters",
                   "seconds"], rows)]
