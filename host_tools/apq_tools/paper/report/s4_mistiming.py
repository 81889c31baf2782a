"""## 4. The mistiming case (the paper's Fig. 2): what the robot ahead does
when the other has fallen a step behind, with and without a wall to bump,
against the penalty, and the two-distance model (mistime.chain_values)
that says when waiting pays."""
from __future__ import annotations

import math

from .. import experiments as ex
from .. import figures as fg
from .. import gridmaps, mistime
from .. import reference as ref
from .context import Context
from .fmt import fig, minus_g, table, words

# the model curve of the right panel: from the step reward down, this many points this far apart
CHAIN_POINTS, CHAIN_STEP = 61, 0.005
# penalties this close to the model's threshold are "near" it (the bump is rarely taken there)
NEAR_THRESHOLD = 0.03
# two values closer than this are "close" (the learned values' error near the threshold)
CLOSE = 0.01
# "at or near all": at least this share of the delayed states
NEARLY_ALL = 0.9


def _stats(ctx: Context, m: str, R, init: str) -> dict | None:
    """What the robot ahead does in the delayed states of one cell and init."""
    cell = ctx.plan.mistime.get((m, R))
    if cell is None:
        return None
    runs = ctx.runs(cell).get(init, [])
    if not runs:
        return None
    return mistime.delayed_stats(ctx.gmap(m), runs)


def render(ctx: Context) -> list[str]:
    cells = ctx.plan.mistime
    P = ex.PAPER_MISTIME
    W, O = gridmaps.MISTIME_WALL, gridmaps.MISTIME_OPEN
    mcell = cells[(W, P)]
    success, gamma, step = mcell.success, mcell.gamma, ex.ROM_DEFAULT["reward_step"]
    model = lambda R, **kw: mistime.chain_values(R, **{"p": success, "gamma": gamma, "step": step, **kw})  # noqa: E731
    papers = "the paper's" if P == ref.REWARDS["mistime"] else "our"
    order = sorted(cells, key=lambda k: (k[0], -1e9 if k[1] is None else -k[1]))
    rows, sweep, learned, other = [], {}, {}, {}
    for (m, R) in order:
        for init in fg.INITS:
            st = _stats(ctx, m, R, init)
            if st is None:
                continue
            n = st["n"]
            rows.append([m, "none" if R is None else f"{R:g}", init, f"{st['bump']}/{n}", f"{st['go']}/{n}",
                         f"{st['other'] + st['n/a']}/{n}", "%d/%d" % st["clear"], "%d/%d" % st["ongoal"],
                         "%d/%d" % st["together"],
                         f"{st['eu_go']:.3f}" if st["eu_go"] is not None else "–",
                         f"{st['eu_bump']:.3f}" if st["eu_bump"] is not None else "–"])
            if m == W and R is not None:
                sweep.setdefault(R, {})[init] = {"bump": (st["bump"], n), "clear": st["clear"],
                                                 "together": st["together"]}
                other.setdefault(R, {})[init] = (st["other"], st["ongoal"])
                if init == "informed" and st["eu_clear"]:
                    learned[R] = st["eu_clear"]
    # the figure: per map the lowest seed whose delayed states all have the path clear
    fig_panels = []
    for m in (O, W):
        gm = ctx.gmap(m)
        pick = mistime.figure_run(gm, ctx.runs(cells[(m, P)])["informed"])
        fig_panels.append((gm, pick.greedy, f"seed {pick.seed}"))
    fg.plot_mistime(fig_panels, P, mcell.trials, ctx.figdir / "fig2_mistiming.png")
    try:
        threshold = mistime.waiting_threshold(success, gamma, step)
    except ValueError:
        threshold = float("nan")
    chain = {}
    for i in range(0, CHAIN_POINTS):
        R = step - i * CHAIN_STEP
        v = model(R)
        chain[R] = (v["q_go"], v["q_bump"])
    fg.plot_mistime_threshold(sweep, chain, threshold, P, learned, ctx.figdir / "mistiming_penalty.png",
                              W, success, gamma)
    det = step + gamma * step
    vP = model(P)
    ctx.data["mistime_threshold"] = threshold
    ctx.data["mistime_sweep"] = {str(R): d for R, d in sweep.items()}
    ctx.data["mistime_learned_clear_eu"] = {str(R): v for R, v in learned.items()}
    gw = ctx.gmap(W)
    robots = words(len(gw.start))
    shortest = ctx.shortest(W)
    lines = [
        "## 4. The mistiming case (the paper's Fig. 2)", "",
        f"A reward of {P:g} for both robots in the step in which one reaches its goal while the other is still "
        f"away (`--mistime`). Two maps, both the {gw.width}x{gw.height} grid with the paper's start/goal block: "
        f"`maps/{O}.map` has no wall (Fig. 2 a), `maps/{W}.map` has walls beside both goals "
        "and above the cell between them (Fig. 2 b), so that every cell one move from a goal on a shortest "
        "path has a wall next to it. There is no *wait* action; a move into a wall or the border fails and "
        "the robot stays: a **bump**, the only way to wait. On the open map no cell within a shortest path "
        "of a goal touches a wall or the border, and a detour changes a robot's distance by two, so a robot "
        "that is one step ahead cannot arrive together with the other at all.", "",
        "**The delayed state.** After learning, we take the greedy joint trajectory from the starts and make "
        f"one move of one robot fail, at step {shortest - 2} of {shortest}: the other robot (*ahead*) is then one "
        "move from its goal, the delayed one two moves from its own. Going on costs both robots the penalty; the "
        "robot ahead can avoid it only by staying one step, so that both arrive together. We read its greedy "
        "action there (evaluation policy: best reply to the whole history, lowest action on ties) and the "
        "expected utility of each of its actions, from `--greedy-json` (the batch runner writes the greedy "
        "trajectory and every delayed variant, with both robots' expected utilities at every step). Each "
        f"seed gives {robots} delayed states (either robot delayed). "
        f"{mcell.n_seeds} seeds per init, {mcell.trials:,} trials, defaults otherwise.", "",
        fig("fig2_mistiming.png", "learned greedy trajectories when one robot is delayed, without and with a wall"), "",
        f"The figure shows, per map, the lowest seed whose {robots} delayed states both have the path clear (see "
        "below); the table counts all seeds.", "",
        table(["map", "penalty", "init", "robot ahead bumps", "goes to its goal", "other", "bumps, path clear",
               "bumps, other robot on its goal", "arrive together", "median Q(go)", "median Q(best bump)"], rows), "",
        "*Path clear* / *other robot on its goal*: in some learned equilibria the delayed robot's path runs "
        "through the other's goal cell, so in the delayed state it stands on it; going on there also risks a "
        "collision (if the delayed robot's move fails, the two collide), which makes waiting attractive even "
        "without a mistiming penalty. Q values are the robot ahead's expected utilities against its whole "
        "history, in units of reward.", "",
    ]
    sw = {i: _stats(ctx, W, P, i) for i in fg.INITS}
    so = {i: _stats(ctx, O, P, i) for i in fg.INITS}
    sc = {i: _stats(ctx, W, None, i) for i in fg.INITS}
    if sw["informed"] and so["informed"]:
        wi, oi = sw["informed"], so["informed"]
        ok = wi["bump"] == wi["n"] and oi["go"] == oi["n"]
        text = (("**Reproduced.** " if ok else "**Partly reproduced.** ") +
                f"With the wall and {papers} {P:g}, the robot ahead bumps the wall in {wi['bump']}/{wi['n']} "
                f"delayed states (informed; uninformed {sw['uninformed']['bump']}/{sw['uninformed']['n']}) and "
                f"the robots arrive together in {wi['together'][0]}/{wi['n']}; without the wall it goes straight "
                f"to its goal in {oi['go']}/{oi['n']} (uninformed {so['uninformed']['go']}/{so['uninformed']['n']}) "
                f"and they arrive together in {oi['together'][0]}/{oi['n']}. The delayed robot bumps in "
                f"{wi['delayed_bumps']} of the {wi['n']} delayed trajectories on the wall map: "
                + ("it is the robot ahead that makes up the step." if wi["delayed_bumps"] < wi["bump"]
                   else "the delayed robot makes up the step as often as the robot ahead."))
        if sc["informed"]:
            ci = sc["informed"]
            text += (f" Without the penalty, on the wall map, the robot ahead goes on in {ci['go']}/{ci['n']} "
                     f"(informed) and bumps in {ci['bump']}/{ci['n']}: {ci['clear'][0]} of {ci['clear'][1]} "
                     f"path-clear states and {ci['ongoal'][0]} of {ci['ongoal'][1]} where the delayed robot stands "
                     "on its goal.")
        lines += [text, "",
                  "`tests/python/test_paper_mistime.py` checks this with the batch runner on both maps (seed "
                  f"{mcell.seeds[0]}, {mcell.trials:,} trials): in the delayed state the robot ahead's greedy action "
                  "is the wall bump on the wall map, and the move into its goal (no bump) on the open map.", ""]
    lines += _threshold(ctx, P, papers, threshold, det, vP, model, learned, success, gamma, step)
    clear_rows = []
    for R in sorted(sweep, reverse=True):
        d = sweep[R]
        cells_ = []
        for init in fg.INITS:
            e = d.get(init, {"bump": (0, 0), "clear": (0, 0), "together": (0, 0)})
            cells_ += [f"{e['bump'][0]}/{e['bump'][1]}", f"{e['clear'][0]}/{e['clear'][1]}"]
        mv = model(R)
        lq = learned.get(R)
        clear_rows.append([f"{R:g}", f"{mv['q_go']:.3f}", f"{mv['q_bump']:.3f}",
                           "bump" if mv["q_bump"] > mv["q_go"] else "go",
                           f"{lq[0]:.3f} / {lq[1]:.3f}" if lq else "–", *cells_])
    lines += [table(["penalty R", "model Q(go)", "model Q(bump)", "model says",
                     "learned Q(go) / Q(bump), informed, path clear (median)", "informed: bumps",
                     "informed: bumps, path clear", "uninformed: bumps", "uninformed: bumps, path clear"],
                    clear_rows), ""]
    switch = _switch(sweep, other, threshold, model, learned)
    if switch:
        lines += [switch, ""]
    return lines


def _threshold(ctx, P, papers, threshold, det, vP, model, learned, success, gamma, step) -> list[str]:
    """When does waiting pay: the model's threshold, and how close the learned values come to the model."""
    # how close the learned values are to the model
    dev_go = [abs(learned[R][0] - model(R)["q_go"]) for R in learned]
    far = [R for R in learned if abs(R - threshold) > NEAR_THRESHOLD]
    near = [R for R in learned if abs(R - threshold) <= NEAR_THRESHOLD]
    dev_bf = [abs(learned[R][1] - model(R)["q_bump"]) for R in far]
    dev_bn = [learned[R][1] - model(R)["q_bump"] for R in near]
    gap = vP["q_bump"] - vP["q_go"]
    margin = ("a clear margin" if gap >= CLOSE else "a narrow margin" if gap > 0 else "going is worth more")
    # the threshold under the unstated parameters the sensitivity runs vary
    sens = [c for _, c in ctx.plan.sensitivity]
    alts = []
    succ = max((c.success for c in sens if c.success != success), default=None)
    if succ is not None:
        alts.append((mistime.waiting_threshold(succ, gamma, step), f"success {succ}"))
    gam = max((c.gamma for c in sens if c.gamma != gamma), default=None)
    if gam is not None:
        alts.append((mistime.waiting_threshold(success, gam, step), f"γ {gam}"))
    below = all(P < t for t in [threshold] + [t for t, _ in alts])
    depends = ""
    if alts:
        depends = (" The threshold depends on the unstated parameters (R* = "
                   + ", ".join(f"{t:.3f} at {what}" for t, what in alts) + "), "
                   + (f"but {papers} {P:g} is below it either way, which is why the behaviour appears with our "
                      "defaults." if below else f"and {papers} {P:g} is not below it in every case."))
    lines = [
        fig("mistiming_penalty.png", "share of delayed states in which the robot ahead bumps, against the penalty"), "",
        "**When does waiting pay?** Waiting costs the robot ahead one more step "
        f"({minus_g(step)} now, its arrival one step later); going on costs it the penalty instead of the step "
        f"reward. With every move succeeding the break-even penalty is {minus_g(step)} − γ·{abs(step):g} = "
        f"{det:.3f}. With moves failing {1 - success:.0%} of the time the robot "
        "behind may fail while the robot ahead waits, and the robot ahead's own move may fail (which puts "
        "them in step for free); solving the delayed state exactly in a chain of the two distances "
        f"(`mistime.chain_values`: success {success:g}, γ {gamma:g}, the robot behind always moving on) gives "
        f"R* = {threshold:.3f}: below it bumping is worth more. At {papers} {P:g} the model gives "
        f"Q(go) = {vP['q_go']:.3f} and Q(bump) = {vP['q_bump']:.3f}, {margin}.{depends}", "",
    ]
    if learned:
        follow = "follow" if max(dev_go + dev_bf) < CLOSE else "depart from"
        lines += [
            f"The learned values in the path-clear delayed states {follow} the model (informed, medians; table "
            f"and right panel): Q(go) within {max(dev_go):.3f} of the model at every penalty, Q(bump) within "
            f"{max(dev_bf) if dev_bf else float('nan'):.3f} away from the threshold"
            + (f" and up to {max(0.0, -min(dev_bn)):.3f} below it within {NEAR_THRESHOLD:g} of the threshold (where "
               "the bump is rarely taken, so its value is the least learned)" if dev_bn else "") + ".", "",
        ]
    return lines


def _switch(sweep: dict, other: dict, threshold: float, model, learned: dict) -> str:
    """Where the learned choice in path-clear delayed states switches from going on to bumping."""
    parts, bounds = [], []
    for init in fg.INITS:
        pts = [(R, d[init]["clear"]) for R, d in sorted(sweep.items(), reverse=True)
               if init in d and d[init]["clear"][1]]
        goes = [R for R, (k, n) in pts if k / n < 0.5]
        bumps = [R for R, (k, n) in pts if k / n >= 0.5]
        if goes and bumps:
            parts.append(f"{init}: most go at R = {min(goes):g} and most bump at R = {max(bumps):g}")
            bounds.append((min(goes), max(bumps), goes, bumps, init))
    if not parts:
        return ""
    hi = max(b[0] for b in bounds)     # the switch lies below the least negative "go" of any init ...
    lo = min(b[1] for b in bounds)     # ... and above the most negative "bump"
    if hi < threshold:
        where = ("a little below" if threshold - hi <= NEAR_THRESHOLD else "below")
    elif lo > threshold:
        where = ("a little above" if lo - threshold <= NEAR_THRESHOLD else "above")
    else:
        where = "at"
    # the model's values at the swept penalties either side of the threshold
    side = [min((R for R in sweep if R > threshold), default=None),
            max((R for R in sweep if R < threshold), default=None)]
    gaps = [abs(model(R)["q_go"] - model(R)["q_bump"]) for R in side if R is not None]
    errs = [model(R)["q_bump"] - learned[R][1] for R in learned if abs(R - threshold) <= NEAR_THRESHOLD]
    text = ("In path-clear delayed states the learned choice switches between those penalties ("
            + "; ".join(parts) + f"), {where} the model's R* = {threshold:.3f}")
    if gaps:
        bound = math.ceil(max(gaps) * 100) / 100
        text += f": near the threshold the two values differ by less than {bound:.2f}"
        if errs and max(gaps) < max(errs):
            text += ", less than the learned bump value's error"
    text += "."
    # above the switch (the "go" penalties), are the bumps where the delayed robot stands on the goal?
    go_pen = sorted({R for b in bounds for R in b[2]})
    bump_pen = sorted({R for b in bounds for R in b[3]})
    bumps_go = sum(sweep[R][i]["bump"][0] for R in go_pen for i in sweep[R])
    clear_go = sum(sweep[R][i]["clear"][0] for R in go_pen for i in sweep[R])
    if bumps_go and clear_go <= (1 - NEARLY_ALL) * bumps_go:
        text += (" Above the switch, the robot ahead bumps almost only where the delayed robot stands on its goal "
                 "(the collision risk adds to the cost of going on)")
    else:
        text += " Above the switch, the robot ahead bumps where the path is clear too"
    others = sum(other[R][i][0] for R in bump_pen for i in other.get(R, {}))
    together = [sweep[R][i]["together"] for R in bump_pen for i in sweep[R]]
    all_together = all(k >= NEARLY_ALL * n for k, n in together)
    if others:
        text += ("; at large penalties the robots also find other ways to arrive together (\"other\": e.g. the "
                 "robot ahead steps aside and the delayed one bumps)")
    text += (", so \"arrive together\" stays at or near all of them." if all_together
             else "; \"arrive together\" does not reach all of them.")
    return text
