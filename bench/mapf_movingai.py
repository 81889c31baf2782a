#!/usr/bin/env python3
"""bench/mapf_movingai.py - THE BENCHMARK of the N-robot joint search on the
MovingAI map shipped in maps/movingai/ (random-32-32-20: 32x32, 20% obstacles),
not part of the system: `make bench`'s second "4 agents on a 32x32 map with
20% obstacles" (issue 17's goal: within 10 s).

Instance i is the scenario's agents 4i .. 4i+3 (its lines 4i+2 .. 4i+5, after
the version line) as robots 0..3: those lines are written to a scenario of
their own, imported by `python -m apq_tools import-movingai --agents 4`, and
solved by `build/bin/apq_joint --map M --json` (both objectives, the default
limits). The time is the two searches' own (the JSON's seconds), not the
process start.

usage: bench/mapf_movingai.py [--groups K] [--robots N] [--out DIR]
Prints one line per instance, then the median time with [min - max]."""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
MAP = REPO / "maps" / "movingai" / "random-32-32-20.map"
SCEN = REPO / "maps" / "movingai" / "random-32-32-20-random-1.scen"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--groups", type=int, default=10, help="instances (default 10)")
    ap.add_argument("--robots", type=int, default=4, choices=(2, 3, 4), help="agents an instance (default 4)")
    ap.add_argument("--out", default=str(REPO / "build" / "bench" / "movingai"), help="where the instances go")
    a = ap.parse_args()
    lines = SCEN.read_text().splitlines()
    header, agents = lines[0], [l for l in lines[1:] if l.strip()]
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, PYTHONPATH=str(REPO / "host_tools"))
    venv = REPO / ".venv" / "bin" / "python"  # apq_tools' own dependencies (make setup)
    py = str(venv) if venv.exists() else sys.executable
    times, solved = [], 0
    for g in range(a.groups):
        chunk = agents[a.robots * g: a.robots * (g + 1)]
        if len(chunk) < a.robots:
            print(f"{SCEN.name} has only {len(agents)} agents: {g} instances", file=sys.stderr)
            break
        scen = out / f"group{g}.scen"
        scen.write_text("\n".join([header] + chunk) + "\n")
        m = out / f"group{g}.map"
        subprocess.run([py, "-m", "apq_tools", "import-movingai", str(MAP), str(scen), "--agents",
                        str(a.robots), "-o", str(m)], check=True, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        r = subprocess.run([str(REPO / "build" / "bin" / "apq_joint"), "--map", str(m), "--json"],
                           capture_output=True, text=True)
        if r.returncode not in (0, 1, 3):
            print(r.stderr, file=sys.stderr)
            return 2
        d = json.loads(r.stdout)
        t = d["sum_search"]["seconds"] + d["makespan_search"]["seconds"]
        times.append(t)
        ok = d["sum_status"] == "optimal" and d["makespan_status"] == "optimal"
        solved += ok
        print(f"agents {a.robots * g}-{a.robots * (g + 1) - 1}: sum {d['sum_status']} {d['optimal_sum']} "
              f"(solo {sum(d['shortest'])}), makespan {d['makespan_status']} {d['optimal_makespan']}; "
              f"{d['sum_search']['expanded'] + d['makespan_search']['expanded']} expanded, "
              f"{max(d['sum_search']['peak_bytes'], d['makespan_search']['peak_bytes']) / 2**20:.1f} MiB, {t:.4f} s",
              flush=True)
    if times:
        print(f"joint optimum, MovingAI {MAP.stem} ({SCEN.name}), {a.robots} agents, {len(times)} instances: "
              f"median {statistics.median(times):.4f} s [{min(times):.4f} - {max(times):.4f}], "
              f"{solved} of {len(times)} solved (both objectives)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
