"""## 8. More robots: the curse of dimensionality, measured. N = 2, 3, 4
robots on the same layouts (experiments.ROBOT_FAMILIES), informed and
uninformed, each in the default build (the store a robot of the map is
built with) and in the N-robot learner with room for 65,536 states
(build/maps-values-big/: the counts nothing is skipped from). States
explored and their share of the joint space, memory per robot, skipped
updates, trials to each verdict, joint steps of learning (issue 17)."""
from __future__ import annotations

import math

from .. import analysis as an
from .. import experiments as ex
from .. import figures as fg
from . import header, s10_runs
from .context import Context
from .fmt import fig, med, pct, q, reached, table, words

KIB64 = 64 * 1024     # a 64 KiB microcontroller's RAM
VALUE_BYTES = 8       # a value slot of the N-robot store: its key (4 bytes) and a 32-bit Q value (apq_multi.h)
OVERHEAD = 128        # APQ_AGENT_BUDGET_BYTES's bytes beside the two tables
SHARE_FLOOR = 1e-5    # a share of the joint space under half of this reads "< 0.001%"
SMALL = 0.01          # a store "is too small" from this share of skipped updates on ("nearly holds" below)


def _stores(run) -> list[dict]:
    return [s for s in run.summary.get("store") or [] if s]


def robots(run) -> int:
    return len(run.summary["q_checksums"])


def agent_bytes(run) -> int:
    return max(s["agent_bytes"] for s in _stores(run))


def used(run) -> int:
    return max(s["used"] for s in _stores(run))


def capacity(run) -> int:
    return max(s["capacity"] for s in _stores(run))


def values_used(run) -> int | None:
    st = _stores(run)
    return max(s["values_used"] for s in st) if all("values_used" in s for s in st) else None


def kind(run) -> str:
    return _stores(run)[0]["kind"]


def skipped_share(run) -> float:
    """Skipped updates per learning step and robot (each robot's learning step is an update or a skip)."""
    st = _stores(run)
    steps = float(run.bins[-1, ex.BIN_COLUMNS.index("learning_steps")])
    return sum(s["skipped_updates"] for s in st) / (len(st) * steps) if steps else 0.0


def state_bytes(n: int, cells: int) -> int:
    """A state slot of the N-robot store (APQ_STATE_BYTES): its key (32 bits where the cells^N indices fit:
    all ones, the free slot's mark, is no reachable state as the robots stand on distinct cells; else 64),
    the history's low 32 bits, 16 more for four robots, and its length."""
    key = 4 if cells ** n <= 2 ** 32 else 8
    return key + 4 + (2 if 2 * (n - 1) * 8 > 32 else 0) + 1


def stored_bytes(run, cells: int) -> float:
    """The bytes of what a robot of the N-robot learner stores, its tables sized to it exactly: the states
    and values it holds times their slot sizes, and the learner's 128 bytes. NaN without the value count, or
    where the slot sizes do not add up to the record's agent_bytes (another layout than apq_multi.h's)."""
    v, st = values_used(run), _stores(run)[0]
    sb = state_bytes(robots(run), cells)
    if v is None or not 0 <= st["agent_bytes"] - st["capacity"] * sb - st["value_capacity"] * VALUE_BYTES <= OVERHEAD:
        return math.nan
    return used(run) * sb + v * VALUE_BYTES + OVERHEAD


def verdict_basis(runs: list) -> str:
    """What 'solved' was judged against in these runs: the joint optimum where the records have one."""
    sums = [r.summary["optimal"].get("sum") for r in runs]
    if all(s is not None for s in sums):
        return "the joint optimum (the deterministic sum of arrivals of an N-agent search)"
    if all(s is None for s in sums):
        return "the solo shortest paths (every robot on its own shortest path; no joint optimum in the records)"
    return "the joint optimum where the records have one, else the solo shortest paths"


def share(v: float) -> str:
    """A share of the joint space: three decimals of a percent, or under a thousandth of one."""
    return pct(v, 3) if v >= SHARE_FLOOR / 2 else f"< {pct(SHARE_FLOOR, 3)}"


def skips(run) -> bool:
    return any(x["skipped_updates"] for x in _stores(run))


def _bytes(v: float) -> str:
    return f"{v:,.0f}" if math.isfinite(v) else "unknown"


def _steps(runs) -> str:
    """Joint steps of learning until convergence, median [quartiles]; a dash when no run converged."""
    if all(r.converged is None for r in runs):
        return "–"
    return q([an.steps_until(r, r.converged) for r in runs])


def optimum_words(R: dict, maps: dict) -> str:
    """Where the records have the joint optimum for more than two robots: whether it exceeds the sum of the
    solo shortest paths (the robots must give way to each other) on each map."""
    over, equal = [], []
    for (fam, n, _store, _init), runs in R.items():
        o = runs[0].summary["optimal"]
        if n > 2 and o.get("sum") is not None:
            (over if o["sum"] > sum(o["shortest"]) else equal).append(maps[(fam, n)].name)
    over, equal = sorted(set(over)), sorted(set(equal) - set(over))
    if not over and not equal:
        return ""
    if not over:
        return (" On every map of more than two robots the joint optimum is the sum of the solo shortest paths: "
                "the robots can keep out of each other's way without a detour.")
    return (f" The joint optimum exceeds the sum of the solo shortest paths on {', '.join(over)}"
            + (f" and equals it on {', '.join(equal)}." if equal else "."))


def _x(ratio: float) -> str:
    return f"×{ratio:,.1f}" if math.isfinite(ratio) else "–"


def render(ctx: Context) -> list[str]:
    plan = ctx.plan
    if not plan.robots:
        return []
    fams = list(dict.fromkeys(k[0] for k in plan.robots))
    counts = sorted({k[1] for k in plan.robots})
    R = {k: ctx.runs(c)[k[3]] for k, c in plan.robots.items()}
    cell = lambda fam, n, store, init: plan.robots[(fam, n, store, init)]  # noqa: E731
    big = lambda fam, n, init: R[(fam, n, "values-big", init)]  # noqa: E731
    dflt = lambda fam, n, init: R[(fam, n, "dense", init)]  # noqa: E731
    gm = {(f, n): ctx.gmap(cell(f, n, "dense", "informed").map) for f in fams for n in counts}
    cells_of = {k: m.width * m.height for k, m in gm.items()}
    n_seeds = cell(fams[0], counts[0], "dense", "informed").n_seeds

    # ---- the tables -------------------------------------------------------------------------------------------
    rows1, rows2, head_rows = [], [], []
    fig_data = {}
    for f in fams:
        for n in counts:
            total = big(f, n, "informed")[0].states_total
            cb = {i: cell(f, n, "values-big", i) for i in ("informed", "uninformed")}
            row = [f"{f} ({cell(f, n, 'dense', 'informed').map})", str(n), f"{total:,}"]
            for init in ("informed", "uninformed"):
                rs, c = big(f, n, init), cb[init]
                vals = [values_used(r) for r in rs]
                row += [f"{c.trials:,}",
                        f"{q([r.states for r in rs])} ({share(med([r.states for r in rs]) / total)})",
                        f"{q([used(r) for r in rs])} of {capacity(rs[0]):,}",
                        q(vals) if None not in vals else "–",
                        pct(med([skipped_share(r) for r in rs]), 2),
                        f"{q([r.converged for r in rs], c.trials)} ({reached([r.converged for r in rs])})",
                        f"{q([r.first_solved for r in rs], c.trials)}",
                        _steps(rs), q([r.summary["steps_total"] for r in rs])]
            rows1.append(row)
            row = [f"{f} ({cell(f, n, 'dense', 'informed').map})", str(n)]
            d_inf, d_un = dflt(f, n, "informed"), dflt(f, n, "uninformed")
            b = agent_bytes(d_inf[0])
            row += [kind(d_inf[0]), f"{capacity(d_inf[0]):,}", f"{b:,}", "yes" if b <= KIB64 else "no"]
            for rs, c in ((d_inf, cell(f, n, "dense", "informed")), (d_un, cell(f, n, "dense", "uninformed"))):
                row += [f"{q([used(r) for r in rs])}", pct(med([skipped_share(r) for r in rs]), 2),
                        f"{q([r.converged for r in rs], c.trials)} ({reached([r.converged for r in rs])})",
                        f"{sum(r.summary['evaluations_solved'] for r in rs) / max(1, sum(r.summary['evaluations'] for r in rs)):.0%}"]
            rows2.append(row)
            hb = {}
            for init in ("informed", "uninformed"):
                rs = big(f, n, init)
                v = med([stored_bytes(r, cells_of[(f, n)]) for r in rs])
                hb[init] = (("≥ " if any(skips(r) for r in rs) else "") + _bytes(v)
                            if math.isfinite(v) else "unknown")
            st = {i: med([r.states for r in big(f, n, i)]) for i in ("informed", "uninformed")}
            head_rows.append([f, str(n), f"{total:,}", f"{st['informed']:,.0f} ({share(st['informed'] / total)})",
                              f"{st['uninformed']:,.0f} ({share(st['uninformed'] / total)})",
                              hb["informed"], hb["uninformed"],
                              f"{b:,} ({'yes' if b <= KIB64 else 'no'})"])
            for init in ("informed", "uninformed"):
                fig_data[(f, n, init)] = {
                    "states": [r.states for r in big(f, n, init)], "total": total,
                    "stored_bytes": [stored_bytes(r, cells_of[(f, n)]) for r in big(f, n, init)],
                    "full": any(skips(r) for r in big(f, n, init)),
                    "default_bytes": agent_bytes(dflt(f, n, init)[0])}
    fg.plot_robots(fig_data, fams, counts, {i: {f: cell(f, counts[0], "values-big", i).trials for f in fams}
                                            for i in ("informed", "uninformed")},
                   n_seeds, KIB64, ctx.figdir / "more_robots.png")

    # ---- the prose --------------------------------------------------------------------------------------------
    cap_big = capacity(big(fams[0], counts[-1], "informed")[0])
    vcap_big = max(s.get("value_capacity", 0) for s in _stores(big(fams[0], counts[-1], "informed")[0]))
    multi_default = [(f, n) for f in fams for n in counts if kind(dflt(f, n, "informed")[0]) == "values"]
    d0 = dflt(*multi_default[0], "informed")[0] if multi_default else None
    more_un = all(med([r.states for r in big(f, n, "uninformed")]) > med([r.states for r in big(f, n, "informed")])
                  for f in fams for n in counts)
    lines = [
        "## 8. More robots: the curse of dimensionality, measured", "",
        "The paper's abstract names the problem the heuristic addresses: the joint space grows exponentially "
        "with the number of learners. Its experiments stop at two robots; here the same layouts carry "
        f"N = {', '.join(map(str, counts))} robots: "
        + "; ".join(_family_words(f, gm[(f, counts[-1])], counts) for f in fams) + ". "
        f"{n_seeds} seeds each, informed and uninformed, each run twice: in the default build "
        "(`build/maps/<map>/`: for two robots the pair learner's dense table of every joint state, for more the "
        "N-robot learner's fixed value store"
        + (f" of {capacity(d0):,} states and {max(s.get('value_capacity', 0) for s in _stores(d0)):,} values, "
           f"{agent_bytes(d0):,} bytes a robot or more" if d0 else "") + ") and in the N-robot learner with room "
        f"for {cap_big:,} states and {vcap_big:,} values (`build/maps-values-big/`), whose counts are the unbounded "
        "ones where nothing is skipped. "
        + " ".join(f"On {f} the informed robots run {cell(f, counts[0], 'dense', 'informed').trials:,} trials and "
                   f"the uninformed {cell(f, counts[0], 'dense', 'uninformed').trials:,}." for f in fams)
        + " The uninformed robots get few trials on purpose (`ROBOT_TRIALS` in experiments.py): trials of up to "
        f"{cell(fams[0], counts[0], 'dense', 'uninformed').param('step_cap'):,} steps, "
        + ("and in these few they already visit more joint states than the informed robots meet in all of theirs, "
           "on every map and for every N; more would only cost time." if more_un else
           "too few for them to meet as many joint states as the informed robots everywhere (see the table).")
        + " An evaluation is solved when the robots' "
        "greedy policies arrive as fast as the joint optimum for two robots and, for more, as fast as "
        f"{verdict_basis([r for k, rs in R.items() if k[1] > 2 for r in rs])}." + optimum_words(R, gm), "",
        fig("more_robots.png", "states explored and memory per robot against the number of robots, informed "
            "against uninformed"), "",
        "**The figure's numbers** (medians over the seeds; a robot's bytes: what the N-robot learner with room "
        "for every state stores, its states and values times their slot sizes; '≥' where even that store skipped "
        "updates, so what the robots met took more):", "",
        table(["map", "robots", "joint states", "informed: states explored (share)",
               "uninformed: states explored (share)", "informed: bytes a robot", "uninformed: bytes a robot",
               "default build: bytes a robot (fits 64 KiB)"], head_rows), "",
        "**Exploration, and the learner with room for every state it meets** (`build/maps-values-big/`; "
        "median [quartiles] over the seeds; steps are joint steps of learning):", "",
        table(["map", "robots", "joint states",
               "informed: trials", "informed: states explored (share)", "informed: states stored",
               "informed: values stored", "informed: updates skipped", "informed: converged (seeds)",
               "informed: first solved", "informed: steps until converged", "informed: steps",
               "uninformed: trials", "uninformed: states explored (share)", "uninformed: states stored",
               "uninformed: values stored", "uninformed: updates skipped", "uninformed: converged (seeds)",
               "uninformed: first solved", "uninformed: steps until converged", "uninformed: steps"], rows1), "",
    ]
    # the growth per added robot
    para = []
    for f in fams:
        inf = [med([r.states for r in big(f, n, "informed")]) for n in counts]
        un = [med([r.states for r in big(f, n, "uninformed")]) for n in counts]
        tot = [big(f, n, "informed")[0].states_total for n in counts]
        ci, cu = cell(f, counts[0], "values-big", "informed"), cell(f, counts[0], "values-big", "uninformed")
        para.append(
            f"On {f} the informed robots explore {', '.join(f'{v:,.0f}' for v in inf)} joint states for "
            f"N = {', '.join(map(str, counts))} ({', '.join(_x(b / a) for a, b in zip(inf, inf[1:]))} a robot more, "
            f"while the joint space grows {', '.join(_x(b / a) for a, b in zip(tot, tot[1:]))}): "
            f"{', '.join(share(v / t) for v, t in zip(inf, tot))} of it. The uninformed robots visit "
            f"{', '.join(f'{v:,.0f}' for v in un)} in only {cu.trials:,} trials, "
            f"{', '.join(_x(u / i) for u, i in zip(un, inf))} the informed robots' count in {ci.trials:,}.")
    lines += [" ".join(para), ""]
    # verdicts
    vpara = []
    for f in fams:
        bits = []
        for n in counts:
            rs = big(f, n, "informed")
            c = cell(f, n, "values-big", "informed")
            conv = [r.converged for r in rs]
            bits.append(f"{reached(conv)} runs converge with {words(n)} robots"
                        + (f" (after {q(conv, c.trials)} trials, {_steps(rs)} steps)"
                           if any(v is not None for v in conv) else ""))
        un_conv = sum(r.converged is not None for n in counts for r in big(f, n, "uninformed"))
        un_all = sum(len(big(f, n, "uninformed")) for n in counts)
        bits_s = "; ".join(bits)
        vpara.append(f"On {f}, informed: {bits_s}. Uninformed: {un_conv} of {un_all} runs converge within their "
                     "trials.")
    lines += [" ".join(vpara), ""]
    # memory
    lines += ["**Memory in the default build** (the store a robot of the map is built with; the 64 KiB column: "
              "its learning state within a 64 KiB microcontroller's RAM):", "",
              table(["map", "robots", "store", "states it holds", "bytes a robot", "fits 64 KiB",
                     "informed: states stored", "informed: updates skipped", "informed: converged (seeds)",
                     "informed: evaluations solved", "uninformed: states stored", "uninformed: updates skipped",
                     "uninformed: converged (seeds)", "uninformed: evaluations solved"], rows2), ""]
    mpara = []
    dense2 = [(f, n) for f in fams for n in counts if kind(dflt(f, n, "informed")[0]) == "dense"]
    if dense2:
        mpara.append("A two-robot robot of the default build keeps the dense table of every joint state: "
                     + ", ".join(f"{agent_bytes(dflt(f, n, 'informed')[0]):,} bytes on {f}" for f, n in dense2)
                     + ", though the informed robots learn in "
                     + ", ".join(f"{med([r.states for r in dflt(f, n, 'informed')]):,.0f}" for f, n in dense2)
                     + " of its states.")
    for f, n in multi_default:
        di, du = dflt(f, n, "informed"), dflt(f, n, "uninformed")
        bi = big(f, n, "informed")
        need = med([stored_bytes(r, cells_of[(f, n)]) for r in bi])
        ski, sku = med([skipped_share(r) for r in di]), med([skipped_share(r) for r in du])
        fits = agent_bytes(di[0]) <= KIB64
        s = (f"With {words(n)} robots on {f} the default store ({capacity(di[0]):,} states, "
             f"{agent_bytes(di[0]):,} bytes, {'within' if fits else 'over'} 64 KiB) ")
        if max(sum(x["skipped_updates"] for x in _stores(r)) for r in di) == 0:
            s += "holds what the informed robots learn in, without a skipped update"
        else:
            s += (f"{'is too small for' if ski >= SMALL else 'nearly holds'} the informed robots: they meet "
                  f"{med([r.states for r in bi]):,.0f} states and {med([values_used(r) or 0 for r in bi]):,.0f} "
                  f"values (what the big learner stores of them takes {_bytes(need)} bytes a robot"
                  + ((", within 64 KiB" if need <= KIB64 else ", over 64 KiB") if math.isfinite(need) else "")
                  + f"), {pct(ski, 2)} of their "
                  f"updates are skipped, and {reached([r.converged for r in di])} runs converge "
                  f"(against {reached([r.converged for r in bi])} with room for every state)")
        s += f"; the uninformed robots skip {pct(sku, 1)} of theirs."
        mpara.append(s)
    big_inf = [(f, n) for f in fams for n in counts if max(skipped_share(r) for r in big(f, n, "informed")) > 0]
    if big_inf:
        mpara.append("Even the big store skips some of the informed robots' updates: "
                     + ", ".join(f"{words(n)} robots on {f} ({q([used(r) for r in big(f, n, 'informed')])} of "
                                 f"{capacity(big(f, n, 'informed')[0]):,} states stored, "
                                 f"{pct(med([skipped_share(r) for r in big(f, n, 'informed')]), 2)} of the updates "
                                 "skipped)" for f, n in big_inf)
                     + "; their counts there are what fitted.")
    full_un = [(f, n) for f in fams for n in counts if any(used(r) >= capacity(r) for r in big(f, n, "uninformed"))]
    if full_un:
        mpara.append("The uninformed robots cannot fit even the big store: it fills ("
                     + ", ".join(f"{words(n)} robots on {f}: {q([used(r) for r in big(f, n, 'uninformed')])} of "
                                 f"{capacity(big(f, n, 'uninformed')[0]):,} states, "
                                 f"{pct(med([skipped_share(r) for r in big(f, n, 'uninformed')]), 1)} of the updates "
                                 "skipped" for f, n in full_un)
                     + "), so their counts of states explored (the simulator's, not the store's) are all that is "
                     "left of what they met.")
    else:
        mpara.append("The big store holds what the uninformed robots meet in their trials.")
    lines += [" ".join(mpara), ""]
    if ctx.alone:  # rewritten by make paper-robots: the title's commit and "The runs" are of an older make paper
        lines += [f"*This section was rewritten on its own by `make paper-robots`.* "
                  f"{header.written(ctx.alone['prov'], ctx.alone['timing'])} The title's commit and "
                  "\"The runs\" below are those of the last whole `make paper`; this section's runs are these:", "",
                  *s10_runs.runs_table(ctx, list(plan.robots.values()), ctx.alone["timing"]), ""]
    return lines


def _family_words(fam: str, m, counts) -> str:
    if fam.startswith("room"):
        return (f"the MovingAI map {fam} ({m.width}x{m.height}, rooms joined by openings) with its scenario's "
                f"first {', '.join(map(str, counts))} agents (`build/movingai/{fam}-k<N>.map`)")
    walls = len(m.walls)
    side = int(math.isqrt(walls))
    return (f"the {m.width}x{m.height} grid where the robots swap sides around a central {side}x{side} block, "
            "so that every two robots' shortest paths cross (`maps/multi/`)")
