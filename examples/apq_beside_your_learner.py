#!/usr/bin/env python3
"""APQ on robot 0 beside a learner of your own on robot 1, in the PettingZoo world of this project.

    PYTHONPATH=host_tools .venv/bin/python examples/apq_beside_your_learner.py [--trials 500] [--seed 1]

Robot 0 is the robot core itself (apq_tools.apq_policy.APQAgent, build/maps/5x5/libapq_policy.so, informed);
robot 1 is a tabular Q-learner of twenty lines that sees the joint state (every robot's cell) and ignores the
other robot's actions: replace it with yours. Prints the mean trial length of every tenth of the trials."""
from __future__ import annotations

import argparse
import random
from collections import defaultdict

from apq_tools.apq_policy import APQAgent
from apq_tools.env import parallel_env


class MyLearner:
    """Epsilon-greedy tabular Q-learning over the joint state."""

    def __init__(self, seed: int, alpha=0.2, epsilon=0.1, gamma=0.95):
        self.q = defaultdict(lambda: [0.0] * 4)
        self.rng, self.alpha, self.epsilon, self.gamma = random.Random(seed), alpha, epsilon, gamma

    def act(self, state) -> int:
        row = self.q[state]
        if self.rng.random() < self.epsilon:
            return self.rng.randrange(4)
        best = max(row)
        return self.rng.choice([a for a in range(4) if row[a] == best])

    def learn(self, state, action, reward, next_state, terminal) -> None:
        target = reward + (0.0 if terminal else self.gamma * max(self.q[next_state]))
        self.q[state][action] += self.alpha * (target - self.q[state][action])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--trials", type=int, default=500)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    env = parallel_env(map="maps/5x5.map")
    apq = APQAgent(env, "robot_0", informed=True, seed=args.seed)
    mine = MyLearner(args.seed)
    lengths = []
    for trial in range(args.trials):
        obs, _ = env.reset(seed=args.seed if trial == 0 else None)
        state = tuple(obs["robot_1"])
        a0, a1 = apq.start(obs["robot_0"]), mine.act(state)
        steps = 0
        while a0 is not None:
            actions = {"robot_0": a0, "robot_1": a1}
            obs, rewards, terms, truncs, _ = env.step(actions)
            steps += 1
            nxt = tuple(obs["robot_1"])
            mine.learn(state, a1, rewards["robot_1"], nxt, terms["robot_1"])
            a0 = apq.observe(obs, actions, rewards, terms, truncs)  # None once the trial ended
            state, a1 = nxt, mine.act(nxt)
        lengths.append(steps)
    tenth = max(1, args.trials // 10)
    for i in range(0, args.trials, tenth):
        chunk = lengths[i:i + tenth]
        print(f"trials {i + 1:5d}-{i + len(chunk):5d}: mean {sum(chunk) / len(chunk):7.1f} steps")
    print(f"APQ robot 0: Q checksum {apq.q_checksum():08x}, {apq.stats()['updates']} updates")


if __name__ == "__main__":
    main()
