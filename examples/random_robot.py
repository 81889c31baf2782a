#!/usr/bin/env python3
"""A robot of your own, in a page of Python: it moves at random.

Written from lcmtypes/README.md alone, as a third party would: it joins a run
that `make sim-run` starts and learns nothing.

    make sim-run TRIALS=20 INIT=informed ROBOT1='cmd:python examples/random_robot.py'

sim-run tells it the run in environment variables (lcmtypes/README.md, "Any
program as a robot"): the buses, the channel prefix, the run id, its robot id,
the map. It says hello until the first step comes, answers every step (the same
answer again to a re-sent one), reports at SHUTDOWN and leaves once the
simulator has been quiet for a second."""
from __future__ import annotations

import os
import random
import sys
import time

sys.path.insert(0, os.environ["APQ_LCMTYPES_PYTHON"])  # the generated `apq` types (make build)
import apq  # noqa: E402
import lcm  # noqa: E402

IDLE_TIMEOUT = 30.0  # s without a step before giving up (exit 3), like the project's robots
QUIET_AFTER_SHUTDOWN = 1.0  # s: the simulator repeats SHUTDOWN until every report arrived


def main() -> int:
    env = os.environ
    run_id, me, n = int(env["APQ_RUN_ID"]), int(env["APQ_ROBOT_ID"]), int(env["APQ_NUM_ROBOTS"])
    prefix, map_hash = env["APQ_PREFIX"], int(env["APQ_MAP_HASH"])
    informed = env["APQ_INIT"] == "informed"
    rng = random.Random(f"{env.get('APQ_SEED', '1')}/{me}")
    steps = lcm.LCM(env["APQ_STEP_URL"])
    answers = lcm.LCM(env["APQ_ANSWER_URL"])
    state = {"last_seq": 0, "answer": None, "answered": 0, "duplicates": 0, "foreign": 0, "stale": 0,
             "heard": time.monotonic(), "shutdown": False, "exit": None}

    def action(seq: int, act: int) -> tuple[str, bytes]:
        msg = apq.action_t()
        msg.run_id, msg.seq, msg.robot_id, msg.action = run_id, seq, me, act
        return prefix + "ACTION", msg.encode()  # rom_* left 0: no ROM heuristic, nothing to compare

    def report(seq: int) -> tuple[str, bytes]:
        msg = apq.robot_report_t()
        msg.run_id, msg.seq, msg.robot_id = run_id, seq, me
        msg.init = apq.robot_report_t.INIT_INFORMED if informed else apq.robot_report_t.INIT_UNINFORMED
        msg.steps_answered, msg.duplicates = state["answered"], state["duplicates"]
        msg.dropped_foreign, msg.dropped_stale = state["foreign"], state["stale"]
        msg.store = apq.robot_report_t.STORE_UNKNOWN  # no Q table: q_checksum and the store's counts stay 0
        return prefix + "ROBOT", msg.encode()

    def on_step(_channel: str, data: bytes) -> None:
        msg = apq.step_t.decode(data)
        if msg.run_id != run_id:
            state["foreign"] += 1
            return
        if msg.map_hash & 0xFFFFFFFF != map_hash or msg.num_robots != n:
            print(f"random_robot: the simulator runs another map (hash {msg.map_hash & 0xFFFFFFFF}, "
                  f"{msg.num_robots} robots) than {env['APQ_MAP']}", file=sys.stderr)
            state["exit"] = 2
            return
        state["heard"] = time.monotonic()
        if msg.seq == state["last_seq"] and state["answer"]:  # a re-send: the same answer, learn nothing
            state["duplicates"] += 1
            answers.publish(*state["answer"])
            return
        if msg.seq != state["last_seq"] + 1:
            state["stale"] += 1
            return
        state["last_seq"] = msg.seq
        state["answered"] += 1
        if msg.flags & apq.step_t.FLAG_SHUTDOWN:
            state["shutdown"] = True
            state["answer"] = report(msg.seq)
        elif msg.flags & apq.step_t.FLAG_TRIAL_END:
            state["answer"] = action(msg.seq, apq.action_t.ACTION_NONE)
        else:  # pos[me] is my cell (y * width + x); here it does not matter where anyone is
            state["answer"] = action(msg.seq, rng.randrange(4))
        answers.publish(*state["answer"])

    steps.subscribe(prefix + "STEP", on_step)
    last_hello = 0.0
    while state["exit"] is None:
        now = time.monotonic()
        if state["last_seq"] == 0 and now - last_hello >= 0.2:  # hello until the first step
            answers.publish(*action(apq.action_t.SEQ_HELLO, apq.action_t.ACTION_NONE))
            last_hello = now
        if state["shutdown"] and now - state["heard"] > QUIET_AFTER_SHUTDOWN:
            print(f"random_robot {me}: done, {state['answered']} steps answered", file=sys.stderr)
            return 0
        if now - state["heard"] > IDLE_TIMEOUT:
            print(f"random_robot {me}: no step for {IDLE_TIMEOUT:.0f} s; giving up", file=sys.stderr)
            return 3
        steps.handle_timeout(100)
    return state["exit"]


if __name__ == "__main__":
    sys.exit(main())
