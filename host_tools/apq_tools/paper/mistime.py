"""The mistiming case (paper, end of section V, Fig. 2): what the learned
greedy policies do when one robot has fallen a step behind.

The delayed state: the greedy joint trajectory from the starts with the
move of robot r failing at step shortest[r] - 2, so that the other robot
("ahead") is one move from its goal and robot r two moves from its own.
Arriving now costs both robots the mistiming penalty R; the robot ahead can
only avoid it by staying put one step, which needs a wall (or the border)
next to it: a bump. `classify` reads what the robot ahead does there.

`chain_values` is the same decision in a model small enough to solve
exactly: only the two distances to the goals, every move succeeding with
probability p, the robot behind always moving on. It gives the penalty
below which waiting pays (`waiting_threshold`)."""
from __future__ import annotations

from dataclasses import dataclass

from .gridmaps import GridMap, bump_actions, distances

STEP = -0.04


@dataclass
class Delayed:
    delayed_robot: int
    ahead: int
    state: tuple[int, int] | None   # cells (robot 0, robot 1) of the delayed state; None: not reached
    verdict: str                    # bump | go | other | n/a
    action: int | None              # the robot ahead's greedy action there
    eu: list[float] | None          # its expected utility of each action there (N S W E)
    arrivals: list[int]             # arrival steps of the whole delayed trajectory
    bumps: list[int]


def _xy(m: GridMap, cell: int) -> tuple[int, int]:
    return m.cell_xy(cell)


def classify(m: GridMap, greedy: dict) -> list[Delayed]:
    """One Delayed per robot: what the robot ahead does in the delayed state."""
    goal = [tuple(g) for g in m.goal]
    dist = [distances(m, g) for g in goal]
    out = []
    for traj in greedy["trajectories"]:
        r = traj["delayed_robot"]
        if r is None or traj["failed_step"] != greedy["shortest"][r] - 2:
            continue
        ahead = 1 - r
        k = traj["failed_step"] + 1
        steps = traj["steps"]
        verdict, state, action, eu = "n/a", None, None, None
        if k < len(steps):
            st = steps[k]
            cells = [_xy(m, c) for c in st["pos"]]
            if dist[ahead].get(cells[ahead]) == 1 and dist[r].get(cells[r]) == 2:
                state = tuple(st["pos"])
                action = st["action"][ahead]
                eu = st["eu"][ahead]
                nxt = _xy(m, st["next"][ahead])
                if st["bumped"][ahead] or action in bump_actions(m, cells[ahead]):
                    verdict = "bump"
                elif nxt == goal[ahead]:
                    verdict = "go"
                else:
                    verdict = "other"
        out.append(Delayed(r, ahead, state, verdict, action, eu, traj["arrival_step"], traj["bumps"]))
    return out


def go_action(m: GridMap, cell: tuple[int, int], goal: tuple[int, int]) -> int | None:
    from .gridmaps import MOVES
    for a, (dx, dy) in MOVES.items():
        if (cell[0] + dx, cell[1] + dy) == goal:
            return a
    return None


# ---- the two-distance chain -----------------------------------------------------------------------------

def chain_values(R: float, p: float = 0.9, gamma: float = 0.95, wall: bool = True, step: float = STEP,
                 iters: int = 2000) -> dict:
    """Values for the robot ahead ("A") over states (a, b) = (A's distance,
    B's distance) in 0..2 (a ≤ 2, b ≤ 2), B always moving on. With `wall`, A
    may stay put (bump) wherever it is not at its goal. Returns Q_go and
    Q_bump at (1, 2) and A's value function."""
    states = [(a, b) for a in range(3) for b in range(3) if (a, b) != (0, 0)]
    V = {s: 0.0 for s in states}
    V[(0, 0)] = 0.0

    def outcomes(a, b, a_moves):
        pa = p if (a > 0 and a_moves) else 0.0
        pb = p if b > 0 else 0.0
        for da, qa in ((1, pa), (0, 1 - pa)):
            for db, qb in ((1, pb), (0, 1 - pb)):
                q = qa * qb
                if q > 0:
                    yield a - da, b - db, q

    def reward(a, b, a2, b2):
        if a == 0:
            return 0.0
        a_arrives, b_arrives = a2 == 0, b > 0 and b2 == 0
        if (a_arrives and b2 > 0) or (b_arrives and a2 > 0):
            return R
        return step

    def q(a, b, a_moves):
        return sum(w * (reward(a, b, a2, b2) + gamma * V[(a2, b2)]) for a2, b2, w in outcomes(a, b, a_moves))

    for _ in range(iters):
        delta = 0.0
        for (a, b) in states:
            if a == 0:
                v = 0.0
            else:
                v = q(a, b, True)
                if wall:
                    v = max(v, q(a, b, False))
            delta = max(delta, abs(v - V[(a, b)]))
            V[(a, b)] = v
        if delta < 1e-12:
            break
    return {"q_go": q(1, 2, True), "q_bump": q(1, 2, False), "V": dict(V)}


def waiting_threshold(p: float = 0.9, gamma: float = 0.95, step: float = STEP) -> float:
    """The mistiming penalty R* at which bumping and going are worth the same
    in the delayed state (bump is better for R < R*)."""
    lo, hi = -2.0, step   # at R = step there is no reason to wait; far below, there is
    f = lambda R: chain_values(R, p, gamma, True, step)["q_bump"] - chain_values(R, p, gamma, True, step)["q_go"]
    if f(hi) > 0 or f(lo) < 0:
        raise ValueError("no threshold in range")
    for _ in range(60):
        mid = (lo + hi) / 2
        if f(mid) > 0:
            lo = mid
        else:
            hi = mid
    return (lo + hi) / 2


# ---- the delayed states of a cell, counted -------------------------------------------------------------

def behind_on_goal(m: GridMap, d: Delayed) -> bool:
    """The delayed robot stands on the other robot's goal in the delayed state."""
    cells = [m.cell_xy(c) for c in d.state]
    return tuple(cells[d.delayed_robot]) == tuple(m.goal[d.ahead])


def delayed_stats(m: GridMap, runs: list) -> dict:
    """What the robot ahead does in the delayed states of some runs (their
    greedy json): counts of each verdict, of bumps where the path is clear and
    where the delayed robot stands on the other's goal, of arriving together,
    and the median expected utilities of going on and of the best bump."""
    from . import analysis as an
    ds = [d for r in runs for d in classify(m, r.greedy)]
    n = len(ds)
    st = {"n": n, **{v: sum(1 for d in ds if d.verdict == v) for v in ("bump", "go", "other", "n/a")}}
    clear = [d for d in ds if d.state and not behind_on_goal(m, d)]
    ongoal = [d for d in ds if d.state and behind_on_goal(m, d)]
    st["clear"] = (sum(1 for d in clear if d.verdict == "bump"), len(clear))
    st["ongoal"] = (sum(1 for d in ongoal if d.verdict == "bump"), len(ongoal))
    st["together"] = (sum(1 for d in ds if d.arrivals[0] == d.arrivals[1] and d.arrivals[0] > 0), n)
    st["delayed_bumps"] = sum(1 for d in ds if d.bumps[d.delayed_robot] > 0)
    eg, eb, egc, ebc = [], [], [], []
    for d in ds:
        if not d.state:
            continue
        cxy = [m.cell_xy(c) for c in d.state]
        g = go_action(m, cxy[d.ahead], m.goal[d.ahead])
        bs = bump_actions(m, cxy[d.ahead])
        if g is not None:
            eg.append(d.eu[g])
        if bs:
            eb.append(max(d.eu[b] for b in bs))
        if g is not None and bs and d in clear:
            egc.append(d.eu[g])
            ebc.append(max(d.eu[b] for b in bs))
    st["eu_go"] = an.spread(eg).median if eg else None
    st["eu_bump"] = an.spread(eb).median if eb else None
    st["eu_clear"] = (an.spread(egc).median, an.spread(ebc).median) if egc else None
    return st


def figure_run(m: GridMap, runs: list):
    """The lowest seed whose delayed states all have the path clear (else the lowest seed)."""
    runs = sorted(runs, key=lambda r: r.seed)
    return next((r for r in runs if all(d.state and not behind_on_goal(m, d) for d in classify(m, r.greedy))),
                runs[0])


def single_agent_values(d_max: int, p: float = 0.9, gamma: float = 0.95, step: float = STEP) -> list[float]:
    """U_d, d = 0..d_max: one robot's value d moves from its goal, every move
    succeeding with probability p (the ROM heuristic on an open path)."""
    u = [0.0]
    for _ in range(d_max):
        u.append((step + gamma * p * u[-1]) / (1 - gamma * (1 - p)))
    return u
