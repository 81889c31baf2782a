"""What the paper reports (Burkov & Chaib-draa, section V and Figs. 2-3), in
one place: every number of the paper that docs/RESULTS.md or its figures
compare with. Nothing here is measured by us; the report's own numbers
come from the runs, its parameters from experiments.py.

The paper's numbers are single runs with unstated parameters (exploration
schedule, learning-rate decay, gamma, success probability)."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Outcome:
    """One of the paper's grid x initialisation results (section V)."""
    states: int                 # joint states explored (the paper's figure; approximate where it says "about")
    states_text: str            # the paper's own words
    converged: int | None       # trial of the equilibrium; None: no trial given
    found: bool                 # an equilibrium was found within `trials`
    conv_text: str
    trials: int                 # the run length the paper reports it at


# "in the 5x5 environment, uninformed agents explored all possible 600 states and converged to an
# equilibrium solution after 450,000 trials, while informed agents explored about of 570 states and
# converged ... after 250,000 trials"; "23x23 cells: after 400,000 trials, uninformed agents explored
# almost all possible states (~250,000) and did not find any equilibrium solution, while informed agents
# were able to converge ... after this number of learning trials and explored merely about of 10,000
# states (~4%)".
GRID_TRIALS = {"5x5": 450_000, "23x23": 400_000}
OUTCOMES = {
    ("5x5", "uninformed"): Outcome(600, "all 600", 450_000, True, "450,000", GRID_TRIALS["5x5"]),
    ("5x5", "informed"): Outcome(570, "about 570", 250_000, True, "250,000", GRID_TRIALS["5x5"]),
    ("23x23", "uninformed"): Outcome(250_000, "almost all (~250,000)", None, False,
                                     f"none within {GRID_TRIALS['23x23']:,}", GRID_TRIALS["23x23"]),
    ("23x23", "informed"): Outcome(10_000, "about 10,000 (~4%)", None, True,
                                   f"converged within {GRID_TRIALS['23x23']:,}", GRID_TRIALS["23x23"]),
}
# the paper's count of all joint states on 23x23 ("almost all possible states (~250,000)"): its 10,000
# informed states are "~4%" of it
JOINT_STATES = {"23x23": 250_000}
GRIDS = tuple(GRID_TRIALS)

# Fig. 3b: alpha0 swept over [0.1, 0.9]; states explored "grew uniformly with the growth of alpha0";
# trials to a solution "decreased to some minimum value up to alpha0 ~ 0.6, and started to grow rapidly
# thereupon".
ALPHA0_RANGE = (0.1, 0.9)
ALPHA0_BEST = 0.6

# The rewards: -0.04 an action, 0 at the goal, -0.1 for both in a collision; the mistiming case: -0.15
# for both when they reach their goals at different steps.
REWARDS = {"step": -0.04, "goal": 0.0, "collision": -0.1, "mistime": -0.15}



def outcome(map_name: str, init: str) -> Outcome | None:
    return OUTCOMES.get((map_name, init))


def states_share(map_name: str, init: str, states_total: int) -> float:
    """The paper's states explored as a share of all joint states (its own count where it gives one)."""
    o = OUTCOMES[(map_name, init)]
    return o.states / JOINT_STATES.get(map_name, states_total)


def converged_at(map_name: str, init: str) -> int:
    """Where the paper's convergence is drawn: its trial, else its run length."""
    o = OUTCOMES[(map_name, init)]
    return o.converged or o.trials


def converged_range() -> tuple[int, int]:
    """The paper's convergence trials on 5x5 (the only grid where it gives both)."""
    vals = [o.converged for (m, _), o in OUTCOMES.items() if m == "5x5" and o.converged]
    return min(vals), max(vals)
