"""docs/RESULTS.md and docs/figures/, one module per section of RESULTS.md:

  header          the title: provenance and runtime
  s0_setup        ## Setup
  s1_compare      ## 1. 5x5 and 23x23: informed against uninformed
  s2_fig3a        ## 2. The paper's Fig. 3a
  s3_fig3b        ## 3. The paper's Fig. 3b: alpha0
  s4_mistiming    ## 4. The mistiming case (Fig. 2)
  s5_scale        ## 5. Scale
  s6_sensitivity  ## 6. Which of the paper's unstated parameters moves which number
  s7_coordination ## 7. Maps where the robots must coordinate
  s8_maps         ## Maps and the learned greedy joint trajectories
  s9_runs         ## The runs

Each section's `render(ctx)` draws its figures and returns its lines.
Every number in the prose is read from the runs (ctx.runs); the paper's
numbers come from paper/reference.py, the parameters from the plan
(paper/experiments.py); statistics are in paper/analysis.py, plotting in
paper/figures.py. A claim that depends on the numbers (a minimum near
alpha0 = 0.6, the robot ahead bumping) is computed, and its words follow it."""
from __future__ import annotations

import json
import math
from pathlib import Path

from .. import experiments as ex
from . import (header, s0_setup, s1_compare, s2_fig3a, s3_fig3b, s4_mistiming, s5_scale, s6_sensitivity,
               s7_coordination, s8_maps, s9_runs)
from .context import Context
from .header import provenance

__all__ = ["SECTIONS", "Context", "provenance", "render_body", "write_report"]

# the sections below the title, in the order of RESULTS.md (and of first reading each cell's runs,
# which is the order of the cells in results.json)
SECTIONS = (s0_setup, s1_compare, s2_fig3a, s3_fig3b, s4_mistiming, s5_scale, s6_sensitivity, s7_coordination,
            s8_maps, s9_runs)


def render_body(ctx: Context) -> list[str]:
    body: list[str] = []
    for section in SECTIONS:
        body += section.render(ctx)
    return body


def write_report(repo: Path, plan: ex.Plan, work: Path, docs: Path) -> Path:
    ctx = Context(repo, plan, work, docs)
    timing_path = work / "timing.json"
    ctx.timing = json.loads(timing_path.read_text()) if timing_path.is_file() else None
    ctx.prov = provenance(repo)
    body = render_body(ctx)
    text = "\n".join(header.render(ctx) + body).rstrip() + "\n"
    path = docs / "RESULTS.md"
    path.write_text(text)
    ctx.data.update({"provenance": ctx.prov, "plan": plan.name, "timing": ctx.timing})
    (ctx.figdir / "results.json").write_text(json.dumps(_plain(ctx.data), indent=1) + "\n")
    return path


def _plain(o):
    """JSON-safe: inf and nan become null, numpy scalars numbers, tuples lists."""
    if isinstance(o, dict):
        return {str(k): _plain(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_plain(v) for v in o]
    if hasattr(o, "item"):
        o = o.item()
    if isinstance(o, float) and (math.isinf(o) or math.isnan(o)):
        return None
    return o
