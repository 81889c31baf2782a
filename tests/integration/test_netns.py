"""Robots on other hosts: the simulator and each robot in a network namespace
of its own (tests/integration/netns.py: veth pairs into a bridge, a multicast
route), talking LCM over UDP multicast with ttl=1 as machines on a lab switch
do. A short 5x5 run gives the Q checksums of the batch runner (and so of the
one-host system, which the other tests hold to the batch runner) for the same
seed and parameters, on the three buses derived from one URL and again with
each bus named outright, a multicast group per bus (--step-url,
--answer-url, --records-url, as on a lab network). With ttl=0 nothing
leaves a host, which shows the namespaces really are separate hosts. Skipped where namespaces cannot be
created (not root, no `ip`, an unprivileged container)."""
from __future__ import annotations

import re
import subprocess

import pytest

import netns
from harness import KEY_ARGS, REPO, SIM, batch_run, robot_bin, udp_port

HOSTS = ["sim", "robot0", "robot1"]


@pytest.fixture
def lab():
    reason = netns.unavailable()
    if reason:
        pytest.skip(f"no network namespaces here: {reason}")
    with netns.NetnsLab(HOSTS) as lab:
        yield lab
    assert lab.leftovers() == []


def run_across_hosts(lab, url, init, seed, trials, sim_extra=(), idle_timeout=20, robot_extra=()):
    robots = [lab.popen(f"robot{i}", [str(robot_bin("5x5")), *KEY_ARGS, "--id", str(i), "--init", init, "--seed", str(seed),
                                      "--lcm-url", url, "--idle-timeout", str(idle_timeout), *robot_extra],
                        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True) for i in (0, 1)]
    sim = lab.run("sim", [str(SIM), *KEY_ARGS, "--map", str(REPO / "maps" / "5x5.map"), "--trials", str(trials),
                          "--seed", str(seed), "--lcm-url", url, "--progress", "0", *sim_extra],
                  capture_output=True, text=True, timeout=300)
    robot_errs = []
    for p in robots:
        try:
            _, err = p.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            p.kill()
            _, err = p.communicate()
        robot_errs.append(err)
    return sim, robots, robot_errs


def test_simulator_and_robots_on_three_hosts_give_the_one_host_checksums(lab):
    init, seed, trials = "uninformed", 4, 300
    sim, robots, errs = run_across_hosts(lab, lab.url(udp_port(7964)), init, seed, trials)
    assert sim.returncode == 0, sim.stderr
    assert [p.returncode for p in robots] == [0, 0], errs
    m = re.search(r"Q checksums ([0-9a-f]{8}) ([0-9a-f]{8})", sim.stderr)
    assert m, sim.stderr
    over_hosts = [int(m.group(1), 16), int(m.group(2), 16)]
    for i, err in enumerate(errs):  # each robot's own account, printed on its own host
        own = re.search(r"Q checksum ([0-9a-f]{8})", err)
        assert own and int(own.group(1), 16) == over_hosts[i], err
    _, one_host = batch_run("5x5", init, seed, trials)
    assert over_hosts == one_host
    assert f"{trials} trials" in sim.stderr


def test_a_multicast_group_per_bus_named_outright_gives_the_same_run(lab):
    init, seed, trials = "informed", 5, 300
    port = udp_port(7964)
    step, answer, records = (lab.url(port, group=f"239.255.77.{k}") for k in (1, 2, 3))
    # The base URL alone would put every bus on group 239.255.76.67: nothing would meet there.
    sim, robots, errs = run_across_hosts(lab, lab.url(port), init, seed, trials,
                                         sim_extra=("--step-url", step, "--answer-url", answer,
                                                    "--records-url", records),
                                         robot_extra=("--step-url", step, "--answer-url", answer))
    assert sim.returncode == 0, sim.stderr
    assert [p.returncode for p in robots] == [0, 0], errs
    assert f"APQ_STEP on {step}, APQ_ACTION on {answer}, records on {records}" in sim.stderr
    m = re.search(r"Q checksums ([0-9a-f]{8}) ([0-9a-f]{8})", sim.stderr)
    _, one_host = batch_run("5x5", init, seed, trials)
    assert m and [int(m.group(1), 16), int(m.group(2), 16)] == one_host


def test_ttl0_does_not_leave_a_host(lab):
    # The control: the same processes with ttl=0 (the one-host URL) never meet.
    sim, robots, _ = run_across_hosts(lab, lab.url(udp_port(7965), ttl=0), "informed", 1, 10,
                                      sim_extra=("--startup-timeout", "1"), idle_timeout=1)
    assert sim.returncode == 3, sim.stderr
    assert [p.returncode for p in robots] != [0, 0]  # they waited for steps that never came
    assert "Q checksums" not in sim.stderr


def test_the_lab_is_removed_even_when_a_test_fails():
    reason = netns.unavailable()
    if reason:
        pytest.skip(f"no network namespaces here: {reason}")
    lab = netns.NetnsLab(["a", "b"])
    with pytest.raises(RuntimeError, match="a failing test"):
        with lab:
            assert len(lab.leftovers()) == 3  # the switch and two hosts
            lab.popen("a", ["sleep", "60"])
            raise RuntimeError("a failing test")
    assert lab.leftovers() == []
    assert all(p.poll() is not None for p in lab.procs)
