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
  s8_robots       ## 8. More robots: the curse of dimensionality, measured
  s9_maps         ## Maps and the learned greedy joint trajectories
  s10_runs        ## The runs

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
               s7_coordination, s8_robots, s9_maps, s10_runs)
from .context import Context
from .header import provenance

__all__ = ["SECTIONS", "SECTION_CELLS", "Context", "provenance", "render_body", "write_report", "write_section"]

# the sections below the title, in the order of RESULTS.md (and of first reading each cell's runs,
# which is the order of the cells in results.json)
SECTIONS = (s0_setup, s1_compare, s2_fig3a, s3_fig3b, s4_mistiming, s5_scale, s6_sensitivity, s7_coordination,
            s8_robots, s9_maps, s10_runs)


# The sections that can be run and rewritten on their own (`python -m apq_tools.paper run|report --section
# NAME`): name -> (module, its cells of a plan). The other sections' text and numbers stay as they are.
SECTION_CELLS = {"robots": (s8_robots, lambda plan: list(plan.robots.values()))}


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


def write_section(repo: Path, plan: ex.Plan, work: Path, docs: Path, name: str, load=ex.load_cell) -> Path:
    """Rewrite one section of docs/RESULTS.md (SECTION_CELLS) from its runs in `work`: its text between its
    heading and the next section's, its figures, and its cells' entries in results.json; the title, the
    other sections and their numbers are left as they are (the runs table of "The runs" too), so the
    section states its own commit and runs (ctx.alone)."""
    module, _ = SECTION_CELLS[name]
    path = docs / "RESULTS.md"
    if not path.is_file():
        raise RuntimeError(f"{path} is missing: write the whole report first")
    ctx = Context(repo, plan, work, docs, load=load)
    timing_path = work / f"timing-{name}.json"
    ctx.alone = {"prov": provenance(repo),
                 "timing": json.loads(timing_path.read_text()) if timing_path.is_file() else None}
    new = module.render(ctx)
    heading = new[0]
    old = path.read_text().split("\n")
    headings = [i for i, line in enumerate(old) if line.startswith("## ")]
    order = [m.render.__module__ for m in SECTIONS]
    if heading in old:
        start = old.index(heading)
        end = next((i for i in headings if i > start), len(old))
    else:  # not there yet: before the first heading of a later section
        later = [_heading_of(m) for m in SECTIONS[order.index(module.__name__) + 1:]]
        start = end = next((i for i in headings if any(old[i].startswith(h) for h in later if h)), len(old))
    body = [*new]
    while body and body[-1] == "":
        body.pop()
    text = "\n".join([*old[:start], *body, "", *old[end:]]).rstrip() + "\n"
    path.write_text(text)
    rj = ctx.figdir / "results.json"
    data = json.loads(rj.read_text()) if rj.is_file() else {"cells": {}}
    data.setdefault("cells", {}).update(_plain(ctx.data["cells"]))
    rj.write_text(json.dumps(data, indent=1) + "\n")
    return path


def _heading_of(module) -> str:
    """The start of a section's heading, from its docstring ("## 8. More robots: ..." -> "## 8. More robots")."""
    return module.__doc__.split(":")[0].strip()
