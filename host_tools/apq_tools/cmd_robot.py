"""`--robotK cmd:PROGRAM ARGS...` (`make sim-run ROBOT1='cmd:python my_robot.py'`): a program of the
user's as robot K. Only the parsing of the option is here, so that argparse checks it without importing the
runner; what the program is told is runner.cmd_robot_env, documented in lcmtypes/README.md ("Any program as
a robot")."""
from __future__ import annotations

import shlex

CMD_PREFIX = "cmd:"


def robot_kind(spec: str) -> str:
    """host, qemu or cmd for a --robotK value."""
    return "cmd" if spec.startswith(CMD_PREFIX) else spec


def cmd_robot_argv(spec: str) -> list[str]:
    """The argv of a "cmd:PROGRAM ARGS..." robot: split like a shell would (shlex), but no shell runs it, so
    nothing in it is expanded or redirected. ValueError when it is empty or its quotes do not close."""
    argv = shlex.split(spec[len(CMD_PREFIX):])
    if not argv:
        raise ValueError("no program after cmd:")
    return argv
