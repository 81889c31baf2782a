"""## Setup: the parameters of every run (experiments.py), the seeds and trial
counts of each experiment, and what the numbers of the tables mean."""
from __future__ import annotations

from .. import experiments as ex
from .. import reference as ref
from .context import Context
from .fmt import table


def _rewards_vs_paper() -> str:
    ours = {"step": ex.ROM_DEFAULT["reward_step"], "goal": ex.REWARD_GOAL, "collision": ex.REWARD_COLLISION,
            "mistime": ex.PAPER_MISTIME}
    if ours == ref.REWARDS:
        return "as in the paper"
    return "paper: " + ", ".join(f"{k} {v:g}" for k, v in ref.REWARDS.items())


def render(ctx: Context) -> list[str]:
    p = ctx.plan
    d = ex.DEFAULTS
    tol = next(e.default for e in ex._PARAMS.entries if e.name == "regret-tolerance")
    # the compile-time history length, as the robots of the first cell report it
    first = ctx.runs(p.cells()[0])
    history = next(iter(first.values()))[0].summary["params"]["history_len"]
    a_lo, a_hi = ref.ALPHA0_RANGE
    rows = [
        ["α0, learning rate at the start", f"{d['alpha0']}", f"swept {a_lo:g}–{a_hi:g} in section 3"],
        ["α schedule", f"α_t = α0 · D / (D + t), D = {d['alpha_decay']}, t = learning trials done", "paper: not given"],
        ["ε, exploration", f"ε_t = {d['epsilon0']} · D / (D + t), D = {d['epsilon_decay']}", "paper: not given"],
        ["history p, sample l", f"p = {history} (compile time), l = {d['sample']}", "paper: not given"],
        ["γ", f"{ex.ROM_DEFAULT['gamma']} (built into the ROM)", "paper: not given"],
        ["move success probability", f"{ex.ROM_DEFAULT['success']} (ROM and world)", "paper: not given"],
        ["rewards", f"step {ex.ROM_DEFAULT['reward_step']}, goal {ex.REWARD_GOAL:g}, collision {ex.REWARD_COLLISION} "
                    f"for both, mistiming {ex.PAPER_MISTIME} for both (section 4 only)", _rewards_vs_paper()],
        ["robot footprint", f"{d['footprint']} cells (libccd swept-square collisions)", "paper: grid cells"],
        ["learning trial cap", f"{d['step_cap']} steps", "paper: not given"],
        ["greedy evaluation", f"every {d['eval_every']} learning trials and after the last", "paper: not given"],
    ]
    compare_maps = " and ".join(p.compare)
    alpha_maps = ", ".join(sorted({c.map for c in p.alpha.values()}))
    seeds = []
    for name, cells in ((f"1, 2: {compare_maps}", list(p.compare.values())),
                        (f"3: α0 sweep ({alpha_maps})", list(p.alpha.values())),
                        ("3: α0 sweep, informed, every trial evaluated", list(p.alpha_fine.values())),
                        ("4: mistiming", list(p.mistime.values())),
                        ("5: scale", list(p.scale.values())),
                        ("5: scale, sparse Q store, informed", list(p.scale_sparse.values())),
                        ("5: scale, sparse Q store, uninformed", list(p.scale_overflow.values())),
                        ("6: sensitivity", [c for _, c in p.sensitivity])):
        if not cells:
            continue
        ss = sorted({f"{c.seeds[0]}–{c.seeds[1]}" for c in cells})
        ts = sorted({c.trials for c in cells})
        seeds.append([name, ", ".join(ss), ", ".join(f"{t:,}" for t in ts), str(len(cells))])
    return [
        "## Setup", "",
        "Parameters of every run unless a section says otherwise (the project's defaults, `make help`):", "",
        table(["parameter", "value", "the paper"], rows), "",
        table(["experiment", "seeds (per init)", "learning trials per run", "batch-runner invocations"], seeds), "",
        "What the numbers mean (as in docs/USAGE.md):", "",
        "- **states explored**: distinct joint states (both robots' cells) visited in learning trials, out of "
        "F·(F−1) for F free cells.",
        "- **evaluation**: a greedy trial from the starts (no exploration, no learning, every move succeeds); "
        "*solved* (the deterministic verdict) when it is jointly optimal: both robots arrive without a "
        "collision and the sum of their arrival steps equals the map's joint optimum (`sim/sim_joint.c`). "
        "On the maps of sections 1 to 6 the single-agent shortest paths are compatible, so solved means each "
        "robot in exactly its shortest number of moves: the paper's equilibrium of two optimal compatible "
        "trajectories. On the maps of section 7 they conflict, and the optimum is more than their sum.",
        "- **stochastic verdict** (section 7, `--stochastic`): the same greedy joint policy judged in the game "
        "the robots learn in (moves fail with probability 1 − success, collisions cost both, discount gamma): "
        "its exact value over every joint state it can reach, the **regret** V*(start) − V(start) against the "
        "team game's optimum V* (heuristic search), and each robot's **Nash epsilon** (what its best response "
        f"to the other's fixed policy would gain); *within tolerance* when the regret is at most {tol:g} "
        "(`--regret-tolerance`). "
        "Its converged trial follows the same rule as the deterministic one.",
        "- **converged**: the trial count of the first evaluation after which *every* later evaluation of the "
        "run was solved (the project's `converged_trial`); **first solved**: the first solved evaluation "
        "(\"the trial at which an equilibrium was found\"). A run that never converged counts as "
        "\"> N\" (N its trials): medians and quartiles include it as +∞, so a \"> N\" quartile means at "
        "least a quarter of the seeds did not converge.",
        "- **spread**: median [first quartile – third quartile] over the seeds; where all seeds reached the "
        "value, results.json also has the mean and its 95% t confidence interval. The convergence trials "
        f"are skewed and sometimes censored, so the tables give quartiles. Evaluations come every "
        f"{d['eval_every']} trials, so \"{d['eval_every']}\" means \"solved at the first evaluation\".",
        "- **mean trial length**: steps per learning trial (the figures: the mean over log-spaced bins of "
        f"trials, {ex.BINS_PER_DECADE} a decade); *final* is the mean over the last {ex.FINAL_SHARE:.0%} of "
        "the trials.",
        "",
    ]
