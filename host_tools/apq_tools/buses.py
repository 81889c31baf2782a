"""The run's three LCM buses, derived from its one URL as the C processes do
(proc/proc_util.c, proc_buses_derive; lcmtypes/README.md, "Buses").

    step     <prefix>STEP                      simulator -> robots
    answer   <prefix>ACTION, <prefix>ROBOT     robots -> simulator
    records  <prefix>RUN, TRIAL, EVAL, ROBOT, SUMMARY, SAMPLE
                                               simulator -> logs, live views

A udpm URL with port P gives the same group and options on the ports P, P+1
and P+2; any other provider carries all three buses on its one URL. So a
tool listening to the records (watch, a records logger, lcm-spy) never
receives a step datagram, and a robot never receives another robot's
answers."""
from __future__ import annotations

import re

BUSES = ("step", "answer", "records")
CHANNELS = {"step": ("STEP",), "answer": ("ACTION", "ROBOT"),
            "records": ("RUN", "TRIAL", "EVAL", "ROBOT", "SUMMARY", "SAMPLE")}
DEFAULT_GROUP = "239.255.76.67"
LCM_DEFAULT_NETWORK = "239.255.76.67:7667"  # what LCM's udpm provider takes for an empty address
MAX_BASE_PORT = 65535 - (len(BUSES) - 1)


class BusError(ValueError):
    """A URL whose buses cannot be derived (a udpm URL without a usable port)."""


def lcm_url(port: int, group: str = DEFAULT_GROUP, ttl: int = 0) -> str:
    """The run's URL on one host (sim-run's --port): the step bus on `port`."""
    return f"udpm://{group}:{port}?ttl={ttl}"


def bus_urls(base: str, step: str | None = None, answer: str | None = None,
             records: str | None = None) -> dict[str, str]:
    """{"step": URL, "answer": URL, "records": URL} of the run URL `base`; a
    non-empty override replaces its bus's derived URL (with all three given,
    `base` is not used)."""
    overrides = {"step": step, "answer": answer, "records": records}
    try:
        urls = _derive(base)
    except BusError:
        if not all(overrides.values()):
            raise
        urls = {}
    urls.update({bus: url for bus, url in overrides.items() if url})
    return urls


def _derive(base: str) -> dict[str, str]:
    if not base.startswith("udpm://"):
        return {bus: base for bus in BUSES}
    network, sep, args = base[len("udpm://"):].partition("?")
    network = network or LCM_DEFAULT_NETWORK
    group, colon, port_text = network.rpartition(":")
    if not colon:
        raise BusError(f"the udpm URL '{base}' names no port (udpm://GROUP:PORT?...), so the buses' ports "
                       "P, P+1, P+2 cannot be derived")
    if not re.fullmatch(r"[0-9]+", port_text) or not 1 <= int(port_text) <= MAX_BASE_PORT:
        raise BusError(f"the udpm URL '{base}' has port '{port_text}': the buses need ports P, P+1, P+2 "
                       f"with P in 1..{MAX_BASE_PORT}")
    port = int(port_text)
    return {bus: f"udpm://{group}:{port + k}{sep}{args}" for k, bus in enumerate(BUSES)}
