"""A robot played by the Cortex-M4 image under QEMU (`make sim-run ROBOT1=qemu`).

The bridge (build/bin/apq_bridge, firmware/host/bridge_main.c) takes the
host robot's options unchanged, starts qemu-system-arm with the serial robot
image of the map and Q store (build/arm/<map>/apq_robot_uart.elf, or
build/arm-sparse/<map>/ with the sparse store) and joins the run as that
robot. This module only builds its command line and checks that the pieces
exist; the runner treats the bridge like any robot process."""
from __future__ import annotations

import shutil
from pathlib import Path

from .repo import ToolError

QEMU = "qemu-system-arm"
# The simulator's silent-robot timeout when a robot is the image: at the end
# of a run the emulated Cortex-M4 checksums its whole Q table before it
# answers, about 5 s for 63x63 (sim-run --robot-timeout overrides it).
QEMU_ROBOT_TIMEOUT_S = 30.0


def bridge_binary(repo: Path) -> Path:
    return repo / "build" / "bin" / "apq_bridge"


def uart_image(repo: Path, map_name: str, store: str = "dense") -> Path:
    """The serial robot image (32-bit Q), one per map and store like the host robot."""
    return repo / "build" / ("arm-sparse" if store == "sparse" else "arm") / map_name / "apq_robot_uart.elf"


def qemu_robot_argv(repo: Path, map_name: str, host_argv: list[str], store: str = "dense") -> list[str]:
    """The bridge's command for a robot whose host command is host_argv."""
    return [str(bridge_binary(repo)), "--image", str(uart_image(repo, map_name, store)), *host_argv[1:]]


def check_qemu_setup(repo: Path, map_name: str, store: str = "dense") -> None:
    if shutil.which(QEMU) is None:
        raise ToolError(f"{QEMU} not found in PATH; `make qemu-arm-tool` installs it (Debian package {QEMU})")
    make = f"make qemu-robot MAP={map_name}" + (" QSTORE=sparse" if store == "sparse" else "")
    for path, what in ((bridge_binary(repo), "serial bridge"), (uart_image(repo, map_name, store), "serial robot image")):
        if not path.exists():
            raise ToolError(f"{what} not found: {path} (run `{make}`)")
