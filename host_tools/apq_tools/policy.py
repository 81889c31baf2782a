"""The learned policies of a run folder, drawn: fig_policy.png (the map, the
learned greedy trajectory of both robots beside one optimal joint plan),
fig_policy_arrows.png (each robot's greedy move in every cell with the other
robots at their starts), for 2 to 4 robots, a colour each and greedy.gif (the final greedy evaluation, animated).

The learned policies live in the robot processes, which keep nothing after
the run. The batch runner gives the LCM run's result bit for bit from the
same map, parameters and seed (the same cores called in the same order:
test_batch_runner_equals_the_lcm_system_trial_for_trial), so these figures
come from a replay: `apq_batch --policy-json` with the run's parameters as
its summary record states them. A replay counts only when its Q checksums
are the run's and its final evaluation arrives as the run's did; otherwise
the run is left out of the figures and its message says why (no figure at
all when no run replays). The optimal plan is `apq_joint --json`'s.

Both are read from the tools' repository (`repo`): build/maps/<map>/apq_batch
(build/maps-sparse/<map>/ for a run of sparse-store robots, whose table may
have overflowed: the dense runner would not skip those updates) and
build/bin/apq_joint."""
from __future__ import annotations

import json
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

from .params import format_value, load_params

FIGURES = ("fig_policy.png", "fig_policy_arrows.png", "greedy.gif")
REPLAY_TIMEOUT = 600.0  # s: a 20,000-trial uninformed run on 23x23 takes a few seconds
GIF_FPS = 2
GIF_HOLD_FRAMES = 3     # the last frame is shown this many times longer


@dataclass
class Replay:
    label: str
    run: dict
    policy: dict        # the batch runner's <init>_s<seed>_policy.json


def batch_binary(repo: Path, map_name: str, store: str = "dense") -> Path:
    return repo / "build" / ("maps-sparse" if store == "sparse" else "maps") / map_name / "apq_batch"


def run_store(run: dict) -> str:
    """sparse when a robot of the run had the sparse store (summary.json's store), else dense."""
    kinds = [s.get("kind") for s in run.get("store") or [] if s]
    return "sparse" if "sparse" in kinds else "dense"


def joint_binary(repo: Path) -> Path:
    return repo / "build" / "bin" / "apq_joint"


def replay_args(run: dict) -> list[str]:
    """apq_batch's options that reproduce `run`: every run parameter of the table
    that apq_batch takes, with the value the run's record says it ran with."""
    args = []
    for p in load_params().of("apq_batch"):
        if p.process or p.summary_key is None:
            continue
        value = run["params"].get(p.summary_key, run.get(p.summary_key))
        if value is None:
            continue
        if p.unset and not value:  # an option that is off unless given (--mistime: 0 when off)
            continue
        args += [p.option, format_value(value)]
    return args


def replay(repo: Path, run: dict, map_path: Path, work: Path) -> tuple[dict | None, str | None]:
    """The run's policy.json from the batch runner, or None and why not."""
    if run["status"] != "finished":
        return None, f"the run is {run['status']}: a replay cannot reproduce a run that did not finish"
    if run["init"] is None or run["map"] is None or run["seed"] is None:
        return None, "the record does not say which init, map or seed ran"
    binary = batch_binary(repo, run["map"], run_store(run))
    for path, what in ((binary, "batch runner"), (map_path, "map file")):
        if not path.is_file():
            return None, f"no {what} {path}"
    out = work / f"{run['init']}_s{run['seed']}"
    cmd = [str(binary), "--map", str(map_path), *replay_args(run), "--jobs", "1", "--out", str(out),
           "--no-trial-rows", "--policy-json"]
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=REPLAY_TIMEOUT)
    except subprocess.TimeoutExpired:
        return None, f"the batch runner's replay took over {REPLAY_TIMEOUT:.0f} s"
    if r.returncode != 0:
        last = (r.stderr.strip().splitlines() or [f"exit code {r.returncode}"])[-1]
        return None, f"the batch runner refused the replay: {last}"
    policy = json.loads((out / f"{run['init']}_s{run['seed']}_policy.json").read_text())
    if policy["q_checksums"] != run["q_checksums"]:
        return None, (f"the batch runner's replay gave Q checksums {' '.join(policy['q_checksums'])}, the run's are "
                      f"{' '.join(c or '--------' for c in run['q_checksums'])}: not the same run (other parameters "
                      "or seeds than the record states?)")
    arrival = [a if a >= 0 else None for a in policy["evaluation"]["arrival_step"]]
    final = (run.get("optimal") or {}).get("final_arrival")
    if final is not None and arrival != final:
        return None, f"the replay's final evaluation arrives at {arrival}, the run's at {final}"
    return policy, None


def optimal_plan(repo: Path, map_path: Path, footprint: float | None) -> dict | None:
    """apq_joint --json: the map's joint optimum and one optimal plan (None when it fails)."""
    cmd = [str(joint_binary(repo)), "--map", str(map_path), "--json"]
    if footprint is not None:
        cmd += ["--footprint", format_value(footprint)]
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        return json.loads(r.stdout) if r.returncode == 0 else None
    except (OSError, subprocess.TimeoutExpired, ValueError):
        return None


def plan_trajectory(joint: dict) -> dict:
    """apq_joint's plan in the batch runner's trajectory format (draw_trajectory's)."""
    steps = []
    plan = joint["plan"]
    for i, st in enumerate(plan):
        nxt = plan[i + 1]["pos"] if i + 1 < len(plan) else joint["final_pos"]
        # a robot whose action is a move but which stays waited by bumping (an optimal plan never collides)
        bumped = [int(a < 4 and p == n) for a, p, n in zip(st["action"], st["pos"], nxt)]
        steps.append({"step": i, "pos": st["pos"], "action": st["action"], "next": nxt,
                      "failed": [0] * len(st["pos"]), "bumped": bumped, "collided": 0})
    bumps = [sum(s["bumped"][r] for s in steps) for r in range(len(joint["final_pos"]))]
    return {"steps": steps, "final_pos": joint["final_pos"], "arrival_step": joint["plan_arrival"],
            "bumps": bumps, "collisions": 0, "at_goals": True}


def draw_policy_figures(repo: Path, runs: list[dict], labels: list[str], out_dir: Path,
                        map_path: Path | None = None, no_replay: str | None = None) -> list[Path]:
    """Replay each finished run and draw the three figures into out_dir; a run
    that cannot be replayed (every run, with a reason `no_replay`) gets a note
    in its message. Returns the files written."""
    for name in FIGURES:
        (out_dir / name).unlink(missing_ok=True)  # never a figure of an earlier analysis
    if no_replay:
        for run in runs:
            _note(run, no_replay)
        return []
    if not runs:
        return []
    map_name = runs[0]["map"]
    map_path = map_path or (repo / "maps" / f"{map_name}.map")
    replays = []
    with tempfile.TemporaryDirectory(prefix="apq-policy-") as tmp:
        for run, label in zip(runs, labels):
            if run["map"] != map_name:
                _note(run, f"map {run['map']} is not {map_name}, the map of the first run")
                continue
            policy, why = replay(repo, run, map_path, Path(tmp))
            if policy is None:
                _note(run, why)
            else:
                replays.append(Replay(label, run, policy))
    if not replays:
        return []
    from .paper.gridmaps import parse_map  # matplotlib and the map reader, only when drawing

    gm = parse_map(map_path.read_text(), map_name)
    joint = optimal_plan(repo, map_path, replays[0].run["params"].get("footprint"))
    written = [plot_policy(gm, replays, joint, out_dir / "fig_policy.png"),
               plot_policy_arrows(gm, replays, out_dir / "fig_policy_arrows.png"),
               animate_greedy(gm, replays, out_dir / "greedy.gif")]
    return written


def _note(run: dict, why: str) -> None:
    note = f"not in {', '.join(FIGURES)}: {why}"
    run["message"] = "; ".join(filter(None, [run["message"], note]))


# ---- the figures ------------------------------------------------------------------------------------------

def _zoom(gm, trajs: list[dict]):
    """A large map is drawn around the trajectories and the starts and goals."""
    from .paper.figures import _zoom_box
    return _zoom_box(gm, trajs, margin=1) if gm.width > 12 or gm.height > 12 else None


def _aspect(gm, zoom) -> float:
    """Height over width of the drawn cells (the whole map, or the zoom box)."""
    x0, y0, x1, y1 = zoom if zoom else (0, 0, gm.width - 1, gm.height - 1)
    return (y1 - y0 + 1) / (x1 - x0 + 1)


def _summary(traj: dict) -> str:
    a = traj["arrival_step"]
    if min(a) < 0:
        return ("not both" if len(a) == 2 else "not all") + " at their goals within the cap"
    text = f"arrivals {' + '.join(map(str, a))} = {sum(a)}"
    if sum(traj["bumps"]):
        text += f", waits (bumps) {' / '.join(map(str, traj['bumps']))}"
    if traj["collisions"]:
        text += f", {traj['collisions']} collision(s)"
    return text


def plot_policy(gm, replays: list[Replay], joint: dict | None, path: Path) -> Path:
    import matplotlib.pyplot as plt
    from .paper.figures import DPI, _legend_handles, draw_grid, draw_trajectory

    panels = []
    if joint is not None and joint.get("exists"):
        panels.append((f"one optimal joint plan (apq_joint)\n{_summary(plan_trajectory(joint))}: the optimum",
                       plan_trajectory(joint)))
    for rp in replays:
        o = rp.run.get("optimal") or {}
        verdict = "jointly optimal" if o.get("final_optimal") else "not jointly optimal"
        panels.append((f"{rp.label}: learned greedy policies (seed {rp.run['seed']})\n"
                       f"{_summary(rp.policy['evaluation'])}: {verdict}", rp.policy["evaluation"]))
    zoom = _zoom(gm, [t for _, t in panels])
    width = max(5.6 * len(panels), 9.0)  # one panel (no joint plan known): room for the title
    fig, axes = plt.subplots(1, len(panels), figsize=(width, 5.6 * min(1.0, _aspect(gm, zoom)) + 2.2),
                             squeeze=False)
    for ax, (title, traj) in zip(axes[0], panels):
        draw_grid(ax, gm, zoom=zoom)
        draw_trajectory(ax, gm, traj)
        ax.set_title(title, fontsize=9.5)
    optimum = ""
    if joint is not None and joint.get("exists"):
        optimum = f"; joint optimum: sum {joint['optimal_sum']}, makespan {joint['optimal_makespan']}"
    fig.suptitle(f"Map {gm.name} ({gm.width}x{gm.height}): the final greedy evaluation beside an optimal joint plan "
                 f"(every move succeeds){optimum}", fontsize=10.5)
    fig.legend(handles=_legend_handles(fail=False, robots=len(gm.start)), loc="lower center", ncol=2, fontsize=8.5)
    fig.tight_layout(rect=(0, 0.16 if _aspect(gm, zoom) < 0.75 else 0.12, 1, 0.93))
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def plot_policy_arrows(gm, replays: list[Replay], path: Path) -> Path:
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle
    from .paper.figures import DPI, ROBOT_COLORS, draw_grid
    from .paper.gridmaps import MOVES

    n = len(gm.start)
    fig, axes = plt.subplots(len(replays), n, figsize=(5.2 * n, (5.2 * min(1.0, _aspect(gm, None)) + 0.8) * len(replays)
                                                        + 0.6), squeeze=False)
    length = 0.32
    for row, rp in zip(axes, replays):
        for r, ax in enumerate(row):
            others = [q for q in range(n) if q != r]
            draw_grid(ax, gm)
            for q in others:
                qx, qy = gm.start[q]
                ax.add_patch(Rectangle((qx - 0.45, qy - 0.45), 0.9, 0.9, color=ROBOT_COLORS[q], alpha=0.35, zorder=2))
            for cell, action in enumerate(rp.policy["other_at_start"][r]):
                if action is None:
                    continue
                x, y = gm.cell_xy(cell)
                dx, dy = MOVES[action]
                ax.annotate("", xy=(x + length * dx, y + length * dy), xytext=(x - length * dx, y - length * dy),
                            zorder=5, arrowprops=dict(arrowstyle="-|>", color=ROBOT_COLORS[r], lw=1.4,
                                                      mutation_scale=10))
            where = " and ".join(f"robot {q} at its start {'ABCD'[q]}" for q in others)
            ax.set_title(f"{rp.label}: robot {r}'s greedy move in each cell\n{where} (shaded)", fontsize=9.5)
    fig.suptitle(f"Map {gm.name}: the learned greedy policies (best reply to the whole history, as in an "
                 "evaluation)", fontsize=10.5)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def animate_greedy(gm, replays: list[Replay], path: Path) -> Path:
    """One frame per step of the final greedy evaluation, every run side by side."""
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter
    from .paper.figures import DPI, ROBOT_COLORS, draw_grid

    trajs = [rp.policy["evaluation"] for rp in replays]
    cells = [[[s["pos"][r] for s in t["steps"]] + [t["final_pos"][r]] for r in range(len(gm.start))] for t in trajs]
    frames = max(len(c[0]) for c in cells)
    zoom = _zoom(gm, trajs)
    fig, axes = plt.subplots(1, len(replays), figsize=(4.6 * len(replays), 4.6 * min(1.0, _aspect(gm, zoom)) + 1.0),
                             squeeze=False)
    dots, trails, titles = [], [], []
    for ax, rp in zip(axes[0], replays):
        draw_grid(ax, gm, zoom=zoom)
        titles.append(ax.set_title("", fontsize=9.5))
        dots.append([ax.plot([], [], "o", color=ROBOT_COLORS[r], markersize=14, zorder=10)[0]
                     for r in range(len(gm.start))])
        trails.append([ax.plot([], [], "-", color=ROBOT_COLORS[r], linewidth=2, alpha=0.6, zorder=9)[0]
                       for r in range(len(gm.start))])
    fig.suptitle(f"Map {gm.name}: the final greedy evaluation, step by step", fontsize=10.5)
    fig.tight_layout(rect=(0, 0, 1, 0.94))

    def draw(k):
        for i, (rp, c) in enumerate(zip(replays, cells)):
            t = min(k, len(c[0]) - 1)
            for r in range(len(gm.start)):
                xy = [gm.cell_xy(cell) for cell in c[r][:t + 1]]
                dots[i][r].set_data([xy[-1][0]], [xy[-1][1]])
                trails[i][r].set_data([p[0] for p in xy], [p[1] for p in xy])
            titles[i].set_text(f"{rp.label}: step {t} of {len(c[0]) - 1}\n{_summary(trajs[i])}")
        return [*sum(dots, []), *sum(trails, []), *titles]

    anim = FuncAnimation(fig, draw, frames=list(range(frames)) + [frames - 1] * GIF_HOLD_FRAMES, blit=False)
    anim.save(path, writer=PillowWriter(fps=GIF_FPS), dpi=min(DPI, 80))
    plt.close(fig)
    return path
