"""An attacker on a run's network, for tests/integration/test_attacks.py: a
process of its own that hears the run's buses (as anyone on the multicast
group can) and, without the run's key, publishes into it until killed.

    attacker.py forge  STEP_URL ANSWER_URL RECORDS_URL PREFIX [EVERY]
    attacker.py replay STEP_URL ANSWER_URL RECORDS_URL PREFIX [EVERY]

forge: for every 5th step it hears (EVERY: every N-th) (so with the right run id and seq), the
next three steps and the same step altered, each unsigned and signed with another key
as the simulator; an ACTION answer to it for every robot (moving, before the
robot answers), unsigned and signed with another key as that robot; and on
the records bus a forged TRIAL and RUN record of the run. replay: every 5th
signed datagram it hears on the step and answer buses (and every ROBOT
report), published again, at
once and once more 20 replays later (each only twice: it hears its own).
It prints what it sent when killed (SIGTERM)."""
from __future__ import annotations

import collections
import select
import signal
import sys
from pathlib import Path

import lcm

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "build" / "lcmtypes" / "python"))
sys.path.insert(0, str(REPO / "host_tools"))
import apq  # noqa: E402
from apq_tools import sign  # noqa: E402

OTHER_KEY = bytes(range(100, 132))  # not the run's: the attacker does not have it
EVERY = 5  # acts on every 5th message it hears: enough to be counted, not so much CPU that the test is slow


def main() -> int:
    mode, step_url, answer_url, records_url, prefix = sys.argv[1:6]
    every = int(sys.argv[6]) if len(sys.argv) > 6 else EVERY
    step_bus, answer_bus, records_bus = lcm.LCM(step_url), lcm.LCM(answer_url), lcm.LCM(records_url)
    sent = collections.Counter()
    mine: set[bytes] = set()  # what it published itself, heard back
    counter = [1 << 60]
    heard = [0]

    def publish(bus, channel, data, what):
        mine.add(data)
        bus.publish(channel, data)
        sent[what] += 1

    def forged(channel, msg, sender):
        counter[0] += 1
        return [(msg, "unsigned"), (sign.sign(OTHER_KEY, sender, counter[0], channel, msg), "other key")]

    def on_step(channel, data):
        if data in mine:
            return
        if mode == "replay":
            return replay(step_bus, channel, data)
        try:
            step = apq.step_t.decode(data)
        except ValueError:
            return
        heard[0] += 1
        if step.flags & apq.step_t.FLAG_SHUTDOWN or heard[0] % every:
            return
        # Steps ahead of the run (a Python process hears each step after the robots have answered it, so only
        # a step still to come can be taken), and the step itself altered.
        forgeries = []
        for ahead in (0, 1, 2, 3):
            m = apq.step_t.decode(data)
            m.seq += ahead
            m.flags &= ~apq.step_t.FLAG_TRIAL_START
            m.pos = [(p + 1) % 25 for p in m.pos[:step.num_robots]] + [0] * (4 - step.num_robots)
            m.reward_q16 = [-65536] * 4
            forgeries.append(m)
        for m in forgeries:
            for d, how in forged(channel, m.encode(), sign.SENDER_SIM):
                publish(step_bus, channel, d, f"STEP {how}")
        for robot in range(step.num_robots):
            a = apq.action_t()
            a.run_id, a.robot_id, a.seq, a.action = step.run_id, robot, step.seq, apq.action_t.ACTION_N
            ch = prefix + "ACTION"
            for d, how in forged(ch, a.encode(), robot):
                publish(answer_bus, ch, d, f"ACTION {how}")
        if step.seq % 50 == 0:
            t = apq.trial_t()
            t.run_id, t.trial, t.steps, t.num_robots = step.run_id, step.trial + 1, 1, step.num_robots
            r = apq.run_t()
            r.run_id, r.status, r.message, r.map_name = step.run_id, apq.run_t.STATUS_ABORTED, "forged", "5x5"
            for ch, m in ((prefix + "TRIAL", t), (prefix + "RUN", r)):
                for d, how in forged(ch, m.encode(), sign.SENDER_SIM):
                    publish(records_bus, ch, d, f"record {how}")

    later: collections.deque = collections.deque()

    def replay(bus, channel, data):
        heard[0] += 1
        if data[-sign.TRAILER_BYTES:][:4] != sign.MAGIC or (heard[0] % every and not channel.endswith("ROBOT")):
            return
        publish(bus, channel, data, f"{channel[len(prefix):]} replayed")
        later.append((bus, channel, data))
        if len(later) > 20:
            publish(*later.popleft(), "replayed later")

    def on_answer(channel, data):
        if data not in mine and mode == "replay":
            replay(answer_bus, channel, data)

    step_bus.subscribe(prefix + "STEP", on_step).set_queue_capacity(100_000)
    if mode == "replay":
        for name in ("ACTION", "ROBOT"):
            answer_bus.subscribe(prefix + name, on_answer).set_queue_capacity(100_000)

    def stop(*_):
        print(" ".join(f"{k}={v}" for k, v in sorted(sent.items())), flush=True)
        sys.exit(0)

    signal.signal(signal.SIGTERM, stop)
    print("listening", flush=True)
    fds = {step_bus.fileno(): step_bus, **({answer_bus.fileno(): answer_bus} if mode == "replay" else {})}
    while True:
        ready, _, _ = select.select(list(fds), [], [], 0.5)
        for fd in ready:
            fds[fd].handle()


if __name__ == "__main__":
    sys.exit(main())
