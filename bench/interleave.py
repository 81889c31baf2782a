#!/usr/bin/env python3
"""bench/interleave.py - compare two programs' joint steps per second fairly.

usage: interleave.py --reps N --label TEXT NAME_A CMD_A NAME_B CMD_B

Runs A and B alternately (A B, B A, A B, ...) N times each, so that a change
in the machine's load hits both alike, and prints per program the median
rate with its spread (min-max over the repetitions), by wall time (what the
runner itself reports, its step loop only) and by CPU time (the process's
user + system time, which other processes' load affects less), and the
ratio A/B: of the medians, and the min-max of the paired per-repetition
ratios. A command's output lines are the batch runner's (10 fields: joint
steps in field 8, steps/s in field 9) or the float baseline's (8 fields:
fields 6 and 7); a command may print several lines (several seeds)."""
import argparse
import os
import resource
import shlex
import statistics
import subprocess
import sys


def run_once(cmd):
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run(shlex.split(cmd), check=True, capture_output=True, text=True).stdout
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    steps = wall = 0.0
    for line in out.splitlines():
        f = line.split()
        if len(f) == 10:
            n, rate = float(f[7]), float(f[8])
        elif len(f) == 8:
            n, rate = float(f[5]), float(f[6])
        else:
            continue
        steps += n
        wall += n / rate
    if steps == 0:
        sys.exit(f"interleave.py: no result lines from: {cmd}\n{out}")
    return steps / wall, steps / cpu


def fmt(xs):
    return f"{statistics.median(xs) / 1e6:6.3f} M/s [{min(xs) / 1e6:.3f}-{max(xs) / 1e6:.3f}]"


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--reps", type=int, default=int(os.environ.get("REPS", "5")))
    p.add_argument("--label", required=True)
    p.add_argument("progs", nargs=4, metavar="NAME_A CMD_A NAME_B CMD_B")
    a = p.parse_args()
    if a.reps < 1:
        sys.exit("interleave.py: --reps must be at least 1")
    names, cmds = [a.progs[0], a.progs[2]], [a.progs[1], a.progs[3]]
    wall = [[], []]
    cpu = [[], []]
    for i in range(a.reps):
        order = (0, 1) if i % 2 == 0 else (1, 0)
        for k in order:
            w, c = run_once(cmds[k])
            wall[k].append(w)
            cpu[k].append(c)
    print(f"{a.label}: {a.reps} interleaved repetitions, median [min-max]")
    width = max(len(n) for n in names)
    for k in (0, 1):
        print(f"  {names[k]:<{width}}  wall {fmt(wall[k])}   cpu {fmt(cpu[k])}")
    for what, xs in (("wall", wall), ("cpu", cpu)):
        pairs = [x / y for x, y in zip(xs[0], xs[1])]
        print(f"  {names[0]} / {names[1]} ({what}): {statistics.median(xs[0]) / statistics.median(xs[1]):.2f}x"
              f" of the medians, paired {min(pairs):.2f}-{max(pairs):.2f}x")


if __name__ == "__main__":
    main()
