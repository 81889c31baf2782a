#!/usr/bin/env python3
"""A robot of your own, in a page of Python: it moves at random.

Written from lcmtypes/README.md alone, as a third party would: it joins a run
that `make sim-run` starts and learns nothing.

    make sim-run TRIALS=20 INIT=informed ROBOT1='cmd:python examples/random_robot.py'

sim-run tells it the run in environment variables (lcmtypes/README.md, "Any
program as a robot"): the buses, the channel prefix, the run id, its robot id,
the map, and the run's key file. It says hello until the first step comes,
answers every step (the same answer again to a re-sent one), reports at
SHUTDOWN and leaves once the simulator has been quiet for a second. It signs
what it sends and checks what it hears with hashlib alone (lcmtypes/README.md,
"Signing in a third-party robot"); in an --insecure run without a key
(APQ_INSECURE=1, no APQ_KEY_FILE) it signs nothing."""
from __future__ import annotations

import hashlib
import hmac
import os
import random
import struct
import sys
import time

sys.path.insert(0, os.environ["APQ_LCMTYPES_PYTHON"])  # the generated `apq` types (make build)
import apq  # noqa: E402
import lcm  # noqa: E402

IDLE_TIMEOUT = 30.0  # s without a step before giving up (exit 3), like the project's robots
QUIET_AFTER_SHUTDOWN = 1.0  # s: the simulator repeats SHUTDOWN until every report arrived
SIMULATOR = 8  # the simulator's sender id in the signature trailer


def apq_tag(key: bytes, channel: str, msg: bytes, head: bytes) -> bytes:
    ch = channel.encode()
    data = b"APQ-SIG1" + bytes([len(ch)]) + ch + struct.pack(">I", len(msg)) + msg + head
    return hashlib.blake2s(data, key=key, digest_size=8).digest()


def apq_sign(key: bytes, sender: int, counter: int, channel: str, msg: bytes) -> bytes:
    head = b"APQs" + bytes([sender, 1, 0, 0]) + struct.pack(">Q", counter)
    return msg + head + apq_tag(key, channel, msg, head)


def apq_open(key: bytes, channel: str, data: bytes):
    """(message, sender, counter), or None for an unsigned or forged datagram."""
    if len(data) < 24 or data[-24:-20] != b"APQs" or data[-19] != 1:
        return None
    msg, head, tag = data[:-24], data[-24:-8], data[-8:]
    if not hmac.compare_digest(apq_tag(key, channel, msg, head), tag):
        return None
    return msg, head[4], struct.unpack(">Q", head[8:16])[0]


def read_key(path: str) -> bytes:
    data = open(path, "rb").read()
    if len(data) == 32:
        return data
    return bytes.fromhex(data.decode().strip())  # 64 hex digits


def main() -> int:
    env = os.environ
    run_id, me, n = int(env["APQ_RUN_ID"]), int(env["APQ_ROBOT_ID"]), int(env["APQ_NUM_ROBOTS"])
    prefix, map_hash = env["APQ_PREFIX"], int(env["APQ_MAP_HASH"])
    informed = env["APQ_INIT"] == "informed"
    rng = random.Random(f"{env.get('APQ_SEED', '1')}/{me}")
    key = read_key(env["APQ_KEY_FILE"]) if env.get("APQ_KEY_FILE") else None
    if key is None and env.get("APQ_INSECURE") != "1":
        print("random_robot: no APQ_KEY_FILE (the run's key) and not an --insecure run", file=sys.stderr)
        return 2
    steps = lcm.LCM(env["APQ_STEP_URL"])
    answers = lcm.LCM(env["APQ_ANSWER_URL"])
    state = {"last_seq": 0, "answer": None, "answered": 0, "duplicates": 0, "foreign": 0, "stale": 0,
             "heard": time.monotonic(), "shutdown": False, "exit": None,
             "counter": time.time_ns() // 1000,  # only grows, across restarts too: the clock in microseconds
             "last_step_counter": 0, "unsigned": 0, "bad_mac": 0, "unknown_sender": 0, "replayed": 0,
             "accepted": 0}

    def send(channel: str, body: bytes) -> None:
        """Publish signed, with a new counter each time (a re-sent answer too)."""
        if key is not None:
            state["counter"] += 1
            body = apq_sign(key, me, state["counter"], channel, body)
        answers.publish(channel, body)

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
        msg.sig_keyed, msg.sig_insecure = int(key is not None), int(env.get("APQ_INSECURE") == "1")
        msg.sig_accepted, msg.sig_unsigned, msg.sig_bad_mac = state["accepted"], state["unsigned"], state["bad_mac"]
        msg.sig_unknown_sender, msg.sig_replayed = state["unknown_sender"], state["replayed"]
        return prefix + "ROBOT", msg.encode()

    def on_step(channel: str, data: bytes) -> None:
        if key is not None:  # only the simulator's steps, each counter above the last taken
            opened = apq_open(key, channel, data)
            why = ("unsigned" if len(data) < 24 or data[-24:-20] != b"APQs" else "bad_mac") if opened is None else \
                "unknown_sender" if opened[1] != SIMULATOR else \
                "replayed" if opened[2] <= state["last_step_counter"] else None
            if why:
                state[why] += 1
                return
            data, state["last_step_counter"] = opened[0], opened[2]
            state["accepted"] += 1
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
            send(*state["answer"])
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
        send(*state["answer"])

    steps.subscribe(prefix + "STEP", on_step)
    last_hello = 0.0
    while state["exit"] is None:
        now = time.monotonic()
        if state["last_seq"] == 0 and now - last_hello >= 0.2:  # hello until the first step
            send(*action(apq.action_t.SEQ_HELLO, apq.action_t.ACTION_NONE))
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
