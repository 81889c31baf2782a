"""`compare-learners`: APQ (the robot core, apq_policy.py) against independent Q-learning (plain Python and
numpy, below) in one environment, the PettingZoo world of apq_tools.env, on maps where the robots must coordinate
or not. Every learner gets the same world seed, the same trials and the same schedules; the figure and the table
are written from what the run measured.

Writes into --out: fig_learners.png (steps per trial against trial, one panel per map, a moving average),
learners_trials.csv (every trial of every learner), learners.md and learners.csv (the table: early and late mean
trial length, successful trials, the final greedy evaluation, time).

Independent Q-learning (IQL): each robot keeps Q(joint state, own action), the joint state being every robot's
cell (what the environment shows every agent), and treats the other robots as part of the world: the update
Q(s, a) += alpha_t (r + gamma max_a' Q(s', a') - Q(s, a)) (no bootstrap from a terminal state), epsilon_t-greedy
with random ties, Q from 0. alpha_t, epsilon_t and gamma are APQ's (the parameter table's), so the two differ in
what they learn over, not in their schedules: APQ learns Q(s, own, others' joint action) and plays a best reply
to a sample of each state's history of the others' actions (adaptive play), and can start from the single-agent
heuristic (informed)."""
from __future__ import annotations

import argparse
import csv
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .apq_policy import DEFAULTS, APQTeam
from .env import parallel_env
from .policy import optimal_plan
from .repo import DEFAULT_REPO

LEARNERS = ("apq-informed", "apq-uninformed", "iql")
DEFAULT_MAPS = ("5x5", "coord_doorway")
GAMMA = 0.95  # the parameter table's; an APQ build has its own in its ROM (the learner reports it)


def schedule(x0: float, decay: int, trial: int) -> float:
    """x_t = x0 * D / (D + t) (D = 0: constant), APQ's schedule in floating point."""
    return x0 if decay == 0 else x0 * decay / (decay + trial)


class IndependentQ:
    """Independent Q-learners, one per robot of the map, with APQTeam's interface (start, observe)."""

    def __init__(self, env, seed: int = 1, gamma: float = GAMMA, alpha0: float = DEFAULTS["alpha0"],
                 alpha_decay: int = DEFAULTS["alpha_decay"], epsilon0: float = DEFAULTS["epsilon0"],
                 epsilon_decay: int = DEFAULTS["epsilon_decay"]):
        self.agents = list(env.possible_agents)
        self.n, self.cells = env.num_robots, env.cells
        self.q = np.zeros((self.n, self.cells ** self.n, 4))
        self.rng = np.random.default_rng(seed)
        self.gamma, self.alpha0, self.alpha_decay = gamma, alpha0, alpha_decay
        self.epsilon0, self.epsilon_decay = epsilon0, epsilon_decay
        self.trials_done, self.greedy = 0, False
        self._state = 0

    def joint_state(self, cells) -> int:
        s = 0
        for c in cells:
            s = s * self.cells + int(c)
        return s

    def _act(self, s: int) -> dict:
        eps = 0.0 if self.greedy else schedule(self.epsilon0, self.epsilon_decay, self.trials_done)
        out = {}
        for r, name in enumerate(self.agents):
            row = self.q[r, s]
            if self.greedy:
                out[name] = int(np.argmax(row))  # ties to the lowest action, as APQ's evaluations
            elif self.rng.random() < eps:
                out[name] = int(self.rng.integers(4))
            else:
                best = np.flatnonzero(row == row.max())
                out[name] = int(best[self.rng.integers(len(best))] if len(best) > 1 else best[0])
        return out

    def start(self, observations: dict, greedy: bool = False) -> dict:
        self.greedy = greedy
        self._state = self.joint_state(observations[self.agents[0]])
        return self._act(self._state)

    def observe(self, observations: dict, actions: dict, rewards: dict, terminated: dict, truncated: dict):
        s2 = self.joint_state(observations[self.agents[0]])
        done = any(terminated.values()) or any(truncated.values())
        if not self.greedy:
            alpha = schedule(self.alpha0, self.alpha_decay, self.trials_done)
            terminal = all(terminated.values())
            for r, name in enumerate(self.agents):
                a = int(actions[name])
                target = rewards[name] + (0.0 if terminal else self.gamma * self.q[r, s2].max())
                self.q[r, self._state, a] += alpha * (target - self.q[r, self._state, a])
        self._state = s2
        if done:
            if not self.greedy:
                self.trials_done += 1
            return None
        return self._act(s2)


def make_learner(kind: str, env, seed: int):
    if kind == "iql":
        return IndependentQ(env, seed=seed)
    return APQTeam(env, informed=kind == "apq-informed", seed=seed)


@dataclass
class Result:
    map: str
    learner: str
    steps: list[int] = field(default_factory=list)
    success: list[int] = field(default_factory=list)
    eval_steps: int = 0
    eval_arrival_sum: int | None = None
    optimal_sum: int | None = None
    seconds: float = 0.0


def episode(env, learner, greedy: bool, seed=None, options=None) -> tuple[int, bool, int | None]:
    """One trial: its steps, whether every robot arrived, and the sum of their arrival steps (None unless all did)."""
    obs, _ = env.reset(seed=seed, options=options)
    actions = learner.start(obs, greedy=greedy)
    steps, arrived, arrival = 0, False, [None] * env.num_robots
    while actions is not None:
        obs, rewards, terms, truncs, _ = env.step(actions)
        steps += 1
        arrived = all(terms.values())
        cells = obs[env.possible_agents[0]]
        arrival = [a if a is not None else (steps if int(cells[r]) == env.goals[r] else None)
                   for r, a in enumerate(arrival)]
        actions = learner.observe(obs, actions, rewards, terms, truncs)
    return steps, arrived, sum(arrival) if arrived else None


def joint_optimum(joint: dict | None) -> tuple[int | None, int | None]:
    """apq_joint --json's optimal arrival sum and the evaluations' cap (4 x the optimal makespan), None when it
    found none: two robots state eval_cap and exists, 3 and 4 (sim_mapf) a sum_status."""
    if not joint or joint.get("exists") is False or joint.get("sum_status", "optimal") != "optimal":
        return None, None
    total, makespan = joint.get("optimal_sum"), joint.get("optimal_makespan")
    if not isinstance(total, int) or total < 0:
        return None, None
    cap = joint.get("eval_cap") or (4 * makespan if isinstance(makespan, int) and makespan > 0 else None)
    return total, cap


def run_one(map_name: str, kind: str, trials: int, seed: int, step_cap: int) -> Result:
    env = parallel_env(map=map_name, step_cap=step_cap)
    learner = make_learner(kind, env, seed)
    res = Result(map_name, kind)
    t0 = time.perf_counter()
    for trial in range(trials):
        steps, ok, _ = episode(env, learner, greedy=False, seed=seed if trial == 0 else None)
        res.steps.append(steps)
        res.success.append(int(ok))
    res.seconds = time.perf_counter() - t0
    # The final greedy evaluation as the runs make theirs: every move succeeds, nothing learned, capped at 4 x the
    # map's optimal makespan; its arrival sum against the joint optimum's (apq_joint).
    res.optimal_sum, cap = joint_optimum(optimal_plan(DEFAULT_REPO, env.map_path, env.options["footprint"]))
    cap = cap or step_cap
    res.eval_steps, _, res.eval_arrival_sum = episode(env, learner, greedy=True,
                                                      options={"deterministic": True, "step_cap": cap})
    return res


def summary_rows(results: list[Result]) -> list[dict]:
    rows = []
    for r in results:
        k = max(1, len(r.steps) // 10)
        rows.append({"map": r.map, "learner": r.learner, "trials": len(r.steps),
                     "first_10pct_mean_steps": round(float(np.mean(r.steps[:k])), 1),
                     "last_10pct_mean_steps": round(float(np.mean(r.steps[-k:])), 1),
                     "successful_trials": sum(r.success),
                     "greedy_eval_steps": r.eval_steps,
                     "greedy_arrival_sum": "-" if r.eval_arrival_sum is None else r.eval_arrival_sum,
                     "optimal_sum": r.optimal_sum,
                     "seconds": round(r.seconds, 2),
                     "steps_per_s": round(sum(r.steps) / r.seconds) if r.seconds > 0 else None})
    return rows


def markdown(rows: list[dict], cmd: str) -> str:
    cols = list(rows[0])
    lines = [f"Written by `{cmd}`.", "", "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(str(r[c]) for c in cols) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def plot(results: list[Result], path: Path, window: int) -> None:
    from matplotlib.ticker import ScalarFormatter

    from .plots import plt  # matplotlib with the Agg backend, only when drawing
    maps = list(dict.fromkeys(r.map for r in results))
    fig, axes = plt.subplots(1, len(maps), figsize=(5.5 * len(maps), 4), squeeze=False)
    for ax, m in zip(axes[0], maps):
        for r in (x for x in results if x.map == m):
            y = np.asarray(r.steps, dtype=float)
            w = max(1, min(window, len(y)))
            smooth = np.convolve(y, np.ones(w) / w, mode="valid")
            ax.plot(np.arange(w, len(y) + 1), smooth, label=r.learner)
        ax.set_yscale("log")
        ax.yaxis.set_major_formatter(ScalarFormatter())  # 10, 20, 50: plain numbers on the log axis
        ax.yaxis.set_minor_formatter(ScalarFormatter())
        ax.set_title(m)
        ax.set_xlabel("trial")
        ax.set_ylabel(f"steps per trial (mean of {window})")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--maps", default=",".join(DEFAULT_MAPS), metavar="M1,M2",
                   help="maps (names in maps/ or maps/multi/, built by make build or make robot policy-lib MAP=...) "
                        f"(default {','.join(DEFAULT_MAPS)}: the paper's grid and a doorway both robots must pass)")
    p.add_argument("--learners", default=",".join(LEARNERS), metavar="L1,L2",
                   help=f"any of {', '.join(LEARNERS)} (default all)")
    p.add_argument("--trials", type=int, default=2000, metavar="N", help="learning trials per learner (default 2000)")
    p.add_argument("--seed", type=int, default=1, metavar="S", help="world and learners' seed (default 1)")
    p.add_argument("--step-cap", type=int, default=2000, metavar="N",
                   help="steps after which a trial is truncated (default 2000, the parameter table's)")
    p.add_argument("--window", type=int, default=50, metavar="W", help="moving average of the figure (default 50)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder for the figure and tables (created)")


DESCRIPTION = __doc__.split("\n\n")[0].replace("`compare-learners`: ", "")


def run(args) -> int:
    import sys
    maps = [m for m in args.maps.split(",") if m]
    kinds = [k for k in args.learners.split(",") if k]
    bad = [k for k in kinds if k not in LEARNERS]
    if bad or not kinds or not maps:
        print(f"apq_tools compare-learners: error: --learners takes {', '.join(LEARNERS)}; --maps at least one map",
              file=sys.stderr)
        return 2
    if args.trials < 1 or args.step_cap < 1 or args.window < 1:
        print("apq_tools compare-learners: error: --trials, --step-cap and --window are at least 1", file=sys.stderr)
        return 2
    results = []
    for m in maps:
        for k in kinds:
            try:
                res = run_one(m, k, args.trials, args.seed, args.step_cap)
            except (FileNotFoundError, ValueError) as e:
                print(f"apq_tools compare-learners: error: {m}, {k}: {e}", file=sys.stderr)
                return 2
            print(f"compare-learners: {m} {k}: {args.trials} trials in {res.seconds:.1f} s, last mean "
                  f"{np.mean(res.steps[-max(1, args.trials // 10):]):.1f} steps", file=sys.stderr)
            results.append(res)
    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / "learners_trials.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["map", "learner", "trial", "steps", "success"])
        for r in results:
            w.writerows([r.map, r.learner, i + 1, s, ok] for i, (s, ok) in enumerate(zip(r.steps, r.success)))
    rows = summary_rows(results)
    with open(args.out / "learners.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    cmd = (f"python -m apq_tools compare-learners --maps {','.join(maps)} --learners {','.join(kinds)} "
           f"--trials {args.trials} --seed {args.seed} --step-cap {args.step_cap}")
    (args.out / "learners.md").write_text(markdown(rows, cmd))
    plot(results, args.out / "fig_learners.png", args.window)
    print(markdown(rows, cmd))
    print(f"results: {args.out}/ (fig_learners.png, learners.md, learners.csv, learners_trials.csv)")
    return 0
