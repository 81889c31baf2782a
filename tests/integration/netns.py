"""A small lab network on one machine: each "host" a Linux network namespace
with one interface, all cabled (veth pairs) into a bridge that lives in a
namespace of its own (the switch), so nothing touches the machine's own
network. For tests of processes that share an LCM bus across hosts, the way
robots on different machines do (UDP multicast, ttl=1).

    with NetnsLab(["sim", "robot0", "robot1"]) as lab:
        url = lab.url(7950)                    # udpm://239.255.76.67:7950?ttl=1
        p = lab.popen("sim", [str(SIM), "--lcm-url", url, ...])

Every host gets 10.<subnet>.0.<k+1>/24 on eth0 and a multicast route
(224.0.0.0/4 dev eth0): LCM sends to a group address, and without a route for
it the kernel has nowhere to send (LCM's connect() check fails with "Network
is unreachable"). The route covers every group and port, so a protocol on
several ports or groups (one per direction) needs nothing more: ask for one
URL per port, `lab.url(p)`. The bridge has multicast snooping off, so it
floods every group to every port like a plain switch and needs no IGMP
querier.

Clean-up is unconditional: `close()` (the context manager's exit) kills the
processes started with `popen` and deletes every namespace, and deleting a
namespace deletes its interfaces and their veth peers. Namespaces left by a
killed test run (named apqlab-<pid>-..., the pid no longer running) are
deleted when the next lab starts.

`unavailable()` says why a lab cannot be built here (not root, no `ip`,
namespaces refused, e.g. in an unprivileged container), for a pytest skip."""
from __future__ import annotations

import os
import re
import shutil
import subprocess

NAME_PREFIX = "apqlab-"
MCAST_GROUP = "239.255.76.67"


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    r = subprocess.run(["ip", *args], capture_output=True, text=True, timeout=30)
    if check and r.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)}: {r.stderr.strip() or r.returncode}")
    return r


def _namespaces() -> list[str]:
    r = _ip("netns", "list", check=False)
    return [line.split()[0] for line in r.stdout.splitlines() if line.strip()]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale() -> None:
    """Delete the namespaces of labs whose process is gone."""
    for ns in _namespaces():
        m = re.match(re.escape(NAME_PREFIX) + r"(\d+)-", ns)
        if m and not _alive(int(m.group(1))):
            _ip("netns", "del", ns, check=False)


def unavailable() -> str | None:
    """None when a lab can be built here, else the reason."""
    if shutil.which("ip") is None:
        return "the `ip` command (iproute2) is missing"
    if os.geteuid() != 0:
        return "network namespaces need root (CAP_SYS_ADMIN and CAP_NET_ADMIN)"
    probe = f"{NAME_PREFIX}{os.getpid()}-probe"
    r = _ip("netns", "add", probe, check=False)
    if r.returncode != 0:
        return f"cannot create a network namespace: {r.stderr.strip()}"
    try:
        r = _ip("-n", probe, "link", "add", "br0", "type", "bridge", check=False)
        if r.returncode != 0:
            return f"cannot create a bridge in a network namespace: {r.stderr.strip()}"
        r = _ip("-n", probe, "link", "add", "eth0", "type", "veth", "peer", "name", "eth1", check=False)
        if r.returncode != 0:
            return f"cannot create a veth pair in a network namespace: {r.stderr.strip()}"
    finally:
        _ip("netns", "del", probe, check=False)
    return None


class NetnsLab:
    def __init__(self, hosts: list[str], subnet: int | None = None):
        if not hosts or len(hosts) > 200 or len(set(hosts)) != len(hosts):
            raise ValueError("1..200 distinct host names")
        for h in hosts:
            if not re.fullmatch(r"[a-z0-9]{1,20}", h):
                raise ValueError(f"host name {h!r}: 1..20 of a-z 0-9")
        self.hosts = list(hosts)
        self.subnet = subnet if subnet is not None else 100 + os.getpid() % 100
        base = f"{NAME_PREFIX}{os.getpid()}-{id(self) % 10000}-"
        self.switch = base + "switch"
        self.ns = {h: base + h for h in hosts}
        self.procs: list[subprocess.Popen] = []
        self._created: list[str] = []

    # ---- building and tearing down -----------------------------------------------
    def __enter__(self) -> "NetnsLab":
        try:
            self.open()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _add_ns(self, name: str) -> None:
        _ip("netns", "add", name)
        self._created.append(name)
        _ip("-n", name, "link", "set", "lo", "up")

    def open(self) -> None:
        remove_stale()
        self._add_ns(self.switch)
        _ip("-n", self.switch, "link", "add", "br0", "type", "bridge", "mcast_snooping", "0")
        _ip("-n", self.switch, "link", "set", "br0", "up")
        for k, host in enumerate(self.hosts):
            ns, port = self.ns[host], f"p{k}"
            self._add_ns(ns)
            _ip("-n", ns, "link", "add", "eth0", "type", "veth", "peer", "name", port, "netns", self.switch)
            _ip("-n", self.switch, "link", "set", port, "master", "br0")
            _ip("-n", self.switch, "link", "set", port, "up")
            _ip("-n", ns, "addr", "add", self.address(host) + "/24", "dev", "eth0")
            _ip("-n", ns, "link", "set", "eth0", "up")
            _ip("-n", ns, "route", "add", "224.0.0.0/4", "dev", "eth0")

    def close(self) -> None:
        for p in self.procs:
            if p.poll() is None:
                p.kill()
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                pass
        for name in reversed(self._created):
            _ip("netns", "del", name, check=False)
        self._created.clear()

    def leftovers(self) -> list[str]:
        """This lab's namespaces that still exist (none after close())."""
        names = {self.switch, *self.ns.values()}
        return [n for n in _namespaces() if n in names]

    # ---- using it ------------------------------------------------------------------
    def address(self, host: str) -> str:
        return f"10.{self.subnet}.0.{self.hosts.index(host) + 1}"

    @staticmethod
    def url(port: int, group: str = MCAST_GROUP, ttl: int = 1, **options) -> str:
        """An LCM URL that leaves the host: ttl=1 crosses one switch, no router.
        Extra LCM options (e.g. recv_buf_size=2097152) are appended."""
        opts = "&".join([f"ttl={ttl}", *(f"{k}={v}" for k, v in options.items())])
        return f"udpm://{group}:{port}?{opts}"

    def argv(self, host: str, argv: list[str]) -> list[str]:
        return ["ip", "netns", "exec", self.ns[host], *argv]

    def run(self, host: str, argv: list[str], **kwargs) -> subprocess.CompletedProcess:
        return subprocess.run(self.argv(host, argv), **kwargs)

    def popen(self, host: str, argv: list[str], **kwargs) -> subprocess.Popen:
        p = subprocess.Popen(self.argv(host, argv), **kwargs)
        self.procs.append(p)
        return p
