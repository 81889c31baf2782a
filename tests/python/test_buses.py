"""The run's three buses from its one URL: the host tools (apq_tools.buses)
derive what the C processes derive (proc_buses_derive, tests/unit/test_bus.c
has the same cases), and the simulator says which URLs it uses."""
from __future__ import annotations

import re
import subprocess

import pytest

from apq_tools.buses import BusError, bus_urls
from conftest import REPO, port

SIM = REPO / "build" / "bin" / "apq_sim"


@pytest.mark.parametrize("base,expected", [
    ("udpm://239.255.76.67:7667?ttl=0",
     ("udpm://239.255.76.67:7667?ttl=0", "udpm://239.255.76.67:7668?ttl=0", "udpm://239.255.76.67:7669?ttl=0")),
    ("udpm://239.1.2.3:9000?ttl=1&recv_buf_size=2097152",
     ("udpm://239.1.2.3:9000?ttl=1&recv_buf_size=2097152", "udpm://239.1.2.3:9001?ttl=1&recv_buf_size=2097152",
      "udpm://239.1.2.3:9002?ttl=1&recv_buf_size=2097152")),
    ("udpm://239.1.2.3:65533", ("udpm://239.1.2.3:65533", "udpm://239.1.2.3:65534", "udpm://239.1.2.3:65535")),
    ("udpm://?ttl=0",
     ("udpm://239.255.76.67:7667?ttl=0", "udpm://239.255.76.67:7668?ttl=0", "udpm://239.255.76.67:7669?ttl=0")),
    ("memq://", ("memq://",) * 3),
    ("tcpq://localhost:7700", ("tcpq://localhost:7700",) * 3),
])
def test_buses_of_a_url(base, expected):
    urls = bus_urls(base)
    assert (urls["step"], urls["answer"], urls["records"]) == expected


def test_overrides_replace_their_bus_only():
    urls = bus_urls("udpm://239.255.76.67:7667?ttl=0", answer="", records="udpm://239.9.9.9:5000?ttl=1")
    assert urls == {"step": "udpm://239.255.76.67:7667?ttl=0", "answer": "udpm://239.255.76.67:7668?ttl=0",
                    "records": "udpm://239.9.9.9:5000?ttl=1"}
    every = dict(step="udpm://239.0.0.1:1?ttl=1", answer="udpm://239.0.0.2:1?ttl=1", records="udpm://239.0.0.3:1")
    assert bus_urls("udpm://239.255.76.67", **every) == every  # all given: the base need not derive


@pytest.mark.parametrize("base,words", [
    ("udpm://239.255.76.67", "names no port"), ("udpm://239.255.76.67?ttl=0", "names no port"),
    ("udpm://239.255.76.67:65534?ttl=0", "P in 1..65533"), ("udpm://239.255.76.67:0", "P in 1..65533"),
    ("udpm://239.255.76.67:x7667", "port 'x7667'"), ("udpm://239.255.76.67: 7667", "port ' 7667'"),
])
def test_underivable_urls_are_refused(base, words):
    with pytest.raises(BusError, match=re.escape(words)):
        bus_urls(base)


@pytest.mark.parametrize("base,extra", [
    ("udpm://239.255.76.67:{p}?ttl=0", []),
    ("udpm://239.255.76.67:{p}?ttl=0", ["--records-url", "udpm://239.255.76.70:{p}?ttl=0"]),
    ("memq://", []),
])
def test_the_simulator_uses_the_derived_buses(base, extra):
    """Its start line names the three URLs; with nobody to answer it gives up at once (exit 3)."""
    base, extra = base.format(p=port(4)), [e.format(p=port(4)) for e in extra]
    r = subprocess.run([str(SIM), "--insecure", "--map", str(REPO / "maps" / "5x5.map"), "--lcm-url", base, *extra,
                        "--startup-timeout", "0.1", "--progress", "0"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 3, r.stderr
    m = re.search(r"APQ_STEP on (\S+), APQ_ACTION on (\S+), records on (\S+)\n", r.stderr)
    assert m, r.stderr
    records = extra[1] if extra else None
    urls = bus_urls(base, records=records)
    assert m.groups() == (urls["step"], urls["answer"], urls["records"])


def test_a_url_without_port_is_refused_by_every_process():
    robot = REPO / "build" / "maps" / "5x5" / "apq_robot"
    # --insecure: no run key needed to be refused for the URL (the key is checked first)
    for argv in ([str(SIM), "--insecure", "--map", str(REPO / "maps" / "5x5.map")],
                 [str(robot), "--insecure", "--id", "0"]):
        r = subprocess.run([*argv, "--lcm-url", "udpm://239.255.76.67?ttl=0"], capture_output=True, text=True,
                           timeout=30)
        assert r.returncode == 2 and "names no port" in r.stderr, r.stderr
